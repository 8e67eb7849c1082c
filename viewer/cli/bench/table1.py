"""``relief bench table1``: the paper's Table 1, software against offset."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from relief_core.tools import paths
from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "table1",
        help="the paper's Table 1: software vs offset, gouraud vs reflection",
        description="Frames per second of the paper's Table 1 scene (two 256² relief "
        "textures: the courtyard) for software and offset (hardware-assisted) in gouraud and "
        "reflection, all four measured in the same run (medians), printed beside the paper's "
        "figures with the ratios and the per-stage breakdown.",
    )
    p.add_argument(
        "scene", type=Path, nargs="?", default=None, help="scene (default: the courtyard)"
    )
    p.add_argument("--runs", type=arg_types.runs, default=30, help="timed rounds (default 30)")
    option_groups.size_option(p, (512, 512), "image size")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.scene_file import load_scene
    from relief_core.tools.bench import bench_table1, table1_lines, table1_ratios

    c.json_folder(args)
    scene = args.scene or paths.SCENES["courtyard"]
    load_scene(scene)  # bad input: one line before any GL work
    rows, gl = bench_table1(scene, args.runs, args.size, outputs.Progress("rounds"))
    w, h = args.size
    header = f"Table 1 ({scene}, {w}x{h}, median of {args.runs} rounds, {gl}):"
    print("\n".join(table1_lines(rows, header)))
    if args.json is not None:
        outputs.write_json(
            args.json,
            {
                "scene": str(scene),
                "size": [w, h],
                "gl_renderer": gl,
                "table1": [r.as_json() for r in rows],
                "ratios": table1_ratios(rows),
            },
        )
    return 0
