"""``relief``: the parser, made of one module per command (each adds its options and names
its handler with ``set_defaults``), and the entry point.

Exit status: 0 done; 2 bad input (one line on stderr, no traceback, no output file);
1 anything else.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from relief_core.errors import InputError
from viewer.cli import bake, bench, compare, inputs, render, screenshots, soak, view
from viewer.cli.args import Parser, join_negative_vectors

COMMANDS = (render, compare, bake, bench, screenshots, soak, view)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="relief",
        description="Relief texture mapping after Fujita & Kanai: the CPU pre-warps each "
        "visible relief texture into an offset map, the GPU applies it by dependent reads.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args_list = join_negative_vectors(list(sys.argv[1:] if argv is None else argv))
    inputs.print_model_warnings()
    try:
        args = build_parser().parse_args(args_list)
        return int(args.func(args))
    except InputError as e:
        print(f"relief: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `relief ... | head`: the reader left, nothing is wrong
        sys.stderr.close()
        return 0
