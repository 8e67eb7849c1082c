"""``relief bench prewarp``: the CPU pre-warp of one N² face, beside a plain copy."""

from __future__ import annotations

import argparse
from typing import Any

from viewer.cli import arg_types, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "prewarp",
        help="time the CPU pre-warp of one N² face",
        description="Median time to pre-warp one N² face into its offset map "
        "(both passes), beside one plain copy of an array of its output's size.",
    )
    p.add_argument(
        "--size",
        type=arg_types.ranged(int, 1, 8192),
        default=256,
        metavar="N",
        help="face size (256)",
    )
    p.add_argument("--runs", type=arg_types.runs, default=50, help="timed runs (default 50)")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_prewarp, prewarp_line

    c.json_folder(args)
    r = bench_prewarp(args.size, args.runs)
    print(prewarp_line(r, args.runs))
    if args.json is not None:
        outputs.write_json(args.json, r.as_json())
    return 0
