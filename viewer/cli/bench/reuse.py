"""``relief bench reuse``: pre-warps kept across frames, per tolerance."""

from __future__ import annotations

import argparse
from typing import Any

from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "reuse",
        help="pre-warps kept across frames: cost, flicker and error per tolerance",
        description="Slow orbits (a quarter of a degree a frame) of the courtyard from afar "
        "and of the bundled scene from 1, 2 and 4 times its starting distance, with each "
        "tolerance of reuse (none, 0, 0.25, 0.5 and 1 pixel): the CPU side a frame "
        "(face views + pre-warp + upload, median), the share of faces that kept their warp, "
        "the flicker of a pixel from frame to frame beside the mesh's own, and colour PSNR "
        "against the mesh.",
    )
    option_groups.size_option(p, (640, 360), "view")
    p.add_argument(
        "--frames",
        type=arg_types.frames,
        default=24,
        metavar="N",
        help="frames an orbit (default 24)",
    )
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.reuse_bench import bench_reuse, reuse_table

    c.json_folder(args)
    rows, gl = bench_reuse(args.frames, args.size, progress=outputs.Progress("orbits"))
    print("\n".join(reuse_table(rows, args.frames, args.size, gl)))
    if args.json is not None:
        c.write_rows(args.json, gl, rows, size=list(args.size), frames=args.frames)
    return 0
