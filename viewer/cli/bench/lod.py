"""``relief bench lod``: levels of detail, their cost and error as the view moves away."""

from __future__ import annotations

import argparse
from typing import Any

from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "lod",
        help="levels of detail: cost and error as the view moves away, per choice",
        description="The courtyard and the bundled figure and blob from 1, 2, 4 and 8 times "
        "their starting distance at --size, with each level-of-detail choice (no levels; the "
        "'sheet' rule at 1, 2 and 4 canvas texels a pixel, the 'any' rule at 1 and 4): "
        "the CPU side (pre-warp + upload, median of --runs), colour PSNR against the "
        "full-resolution warp and against the mesh, the silhouette against the mesh, and "
        "the flicker of a pixel on a slow orbit. Then a 2048² height field seen obliquely "
        "(about 120 k pixels of 1280x720): at full resolution, with --lod at 4, 1, 0.5 and "
        "0.25 canvas texels a pixel, and its images resized to 1024² and 256², each against "
        "its 2048² mesh.",
    )
    option_groups.size_option(p, (1280, 720), "view")
    p.add_argument("--runs", type=arg_types.runs, default=3, help="timed frames each (default 3)")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.lod_bench import bench_big, bench_lod, big_table, lod_table

    c.json_folder(args)
    rows, gl = bench_lod(args.runs, args.size, progress=outputs.Progress("views"))
    print("\n".join(lod_table(rows, args.size, gl)))
    big, _ = bench_big(args.runs, args.size)
    print("\n".join(big_table(big, args.size, gl)))
    if args.json is not None:
        c.write_rows(args.json, gl, rows, size=list(args.size), big=[r.as_json() for r in big])
    return 0
