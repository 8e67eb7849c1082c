"""The parser the commands share: a usage error is one line and exit status 2, and
``--eye -1,2,3`` works (argparse would take -1,2,3 for an option)."""

from __future__ import annotations

import argparse
import re
from typing import NoReturn

from relief_core.errors import InputError

VECTOR_OPTIONS = ("--eye", "--target", "--up")


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        m = re.match(r"argument ([^:]+): (.*)", message)
        if m:  # "argument --size: ..." → "--size: ..."
            raise InputError(m.group(1).split("/")[-1], m.group(2))
        raise InputError(self.prog, message)


def join_negative_vectors(argv: list[str]) -> list[str]:
    """Let ``--eye -1,2,3`` work: argparse would take -1,2,3 for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in VECTOR_OPTIONS and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out
