"""``relief bench gpu``: the CPU offset method against offset-gpu, and a view-limited close-up."""

from __future__ import annotations

import argparse
from typing import Any

from viewer.cli import arg_types
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "gpu",
        help="CPU offset vs offset-gpu, and view-limited pre-warping of a close-up",
        description="In one run: the CPU offset method against offset-gpu (compute-shader "
        "pre-warp) per frame on the Table 1 scene and on a 1024² wall, and a close-up of "
        "that wall with and without view-limited pre-warping (medians).",
    )
    p.add_argument(
        "--runs", type=arg_types.runs, default=20, help="timed frames per row (default 20)"
    )
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_gpu, gpu_table

    c.json_folder(args)
    rows, gl = bench_gpu(args.runs)
    print("\n".join(gpu_table(rows, args.runs, gl)))
    if args.json is not None:
        c.write_rows(args.json, gl, rows)
    return 0
