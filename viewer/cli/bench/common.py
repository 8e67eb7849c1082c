"""What the sub-benchmarks share: their argument types and their --json."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli import outputs


def methods(text: str) -> tuple[str, ...]:
    from relief_core.render import registry

    relief = registry.names(relief=True)
    names = tuple(m.strip() for m in text.split(",") if m.strip())
    if not names or any(m not in relief for m in names):
        raise argparse.ArgumentTypeError(
            f"expected relief methods from {', '.join(relief)}, got {text!r}"
        )
    return names


def crowd_counts(text: str) -> tuple[int, ...]:
    """Crowd sizes like 1,8,64: each in 1..1024, ascending."""
    try:
        out = tuple(int(p) for p in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected counts like 1,8,64, got {text!r}") from None
    if not all(1 <= n <= 1024 for n in out) or list(out) != sorted(out):
        raise argparse.ArgumentTypeError(f"counts must be ascending, each in 1..1024: {text!r}")
    return out


def triangle_counts(text: str) -> tuple[int, ...]:
    """Triangle counts like 10k,100k,1M: each in 100..20M, ascending."""
    scale = {"k": 1_000, "m": 1_000_000}
    out = []
    for part in (p.strip().lower() for p in text.split(",")):
        try:
            n = int(float(part[:-1]) * scale[part[-1]]) if part[-1:] in scale else int(part)
        except (ValueError, IndexError):
            raise argparse.ArgumentTypeError(
                f"expected counts like 10k,100k,1M, got {text!r}"
            ) from None
        if not 100 <= n <= 20_000_000:
            raise argparse.ArgumentTypeError(f"each count must lie in 100..20M, got {part!r}")
        out.append(n)
    if out != sorted(out):
        raise argparse.ArgumentTypeError(
            f"counts must ascend (the last is the truth), got {text!r}"
        )
    return tuple(out)


def json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")


def json_folder(args: argparse.Namespace) -> None:
    if args.json is not None:
        outputs.folder_of(args.json, "--json")


def write_rows(path: Path, gl: str, rows: list[Any], **extra: Any) -> None:
    """A sub-bench's --json: the GL renderer, ``extra`` and each row's figures."""
    outputs.write_json(path, {"gl_renderer": gl, **extra, "rows": [r.as_json() for r in rows]})
