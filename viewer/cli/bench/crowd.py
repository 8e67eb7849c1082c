"""``relief bench crowd``: N copies of the bundled objects flown through."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "crowd",
        help="N copies of the bundled objects flown through: cost against N and pixels",
        description="N copies of the bundled figure and blob (--counts) at seeded positions "
        "and turns on a floor, flown through on a fixed path at --size in normal mode: per "
        "frame the CPU side (face views + pre-warp + upload + occlusion queries) and the "
        "draw, median and worst, of offset, offset without occlusion culling, offset with "
        "levels of detail, offset keeping warps within half a pixel and mesh, the faces "
        "drawn and the pixels covered, and "
        "how the CPU side grows with N (the slope of log ms against log N). With the plots "
        "extra, --plot writes ms against N.",
    )
    p.add_argument(
        "--counts",
        type=c.crowd_counts,
        default="1,8,64,256",
        metavar="N,...",
        help="crowd sizes (default 1,8,64,256; 256 takes minutes here)",
    )
    option_groups.size_option(p, (1280, 720), "view")
    p.add_argument(
        "--frames", type=arg_types.runs, default=5, help="frames along the path (default 5)"
    )
    p.add_argument(
        "--eye-level",
        action="store_true",
        help="fly along the crowd's front edge at 0.45 m, looking level into it (the front "
        "rows hide the rows behind), instead of over it at 1.2 m looking down",
    )
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="also plot ms against N")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.crowd_bench import bench_crowd, crowd_table, slope

    c.json_folder(args)
    rows, gl = bench_crowd(
        args.counts, args.size, args.frames, outputs.Progress("crowds"), args.eye_level
    )
    print("\n".join(crowd_table(rows, args.size, gl)))
    for choice in ("offset", "offset, no occlusion", "offset --lod", "offset reuse"):
        print(f"  {choice}: CPU side grows as N^{slope(rows, choice):.2f} (1: with N, 0: not)")
    if args.plot is not None:
        from relief_core.tools.plots import crowd_cost

        crowd_cost(rows, args.plot, gl, "at eye level" if args.eye_level else "over the crowd")
    if args.json is not None:
        c.write_rows(args.json, gl, rows, size=list(args.size))
    return 0
