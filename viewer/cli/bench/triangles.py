"""``relief bench triangles``: does an object's frame depend on its model's size?"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "triangles",
        help="does a relief object's frame depend on its model's size? offset against mesh",
        description="The checker body (a textured lathe, 1024² map) made at each --counts "
        "size, written as GLB and baked with the defaults: the bake's time and peak memory, "
        "then frames of offset and mesh at --size (medians of --runs, CPU pre-warp + upload + "
        "draw) and each one's colour PSNR and depth RMSE against the largest mesh.",
    )
    p.add_argument(
        "--counts",
        type=c.triangle_counts,
        default="10k,100k,1M,4M",
        metavar="N,...",
        help="triangle counts, 10k / 1M style (default 10k,100k,1M,4M)",
    )
    option_groups.size_option(p, (1280, 720), "view")
    p.add_argument("--runs", type=arg_types.runs, default=5, help="timed frames each (default 5)")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import tempfile

    from relief_core.tools.triangles import bench_triangles, triangles_table

    c.json_folder(args)
    with tempfile.TemporaryDirectory() as tmp:
        rows, gl = bench_triangles(Path(tmp), args.counts, args.size, args.runs, outputs.Progress())
    print("\n".join(triangles_table(rows, args.size, gl)))
    if args.json is not None:
        c.write_rows(args.json, gl, rows, size=list(args.size))
    return 0
