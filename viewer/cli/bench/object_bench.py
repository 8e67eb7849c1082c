"""``relief bench object``: pre-warp + upload of a relief object's three faces, by stage."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from relief_core.tools import paths
from viewer.cli import arg_types, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "object",
        help="time pre-warp + upload of a relief object",
        description="Median CPU pre-warp + upload per frame of an object seen "
        "from a corner direction (three faces), with and without the rescue of "
        "what pass 1 loses, split into its stages (pass 1, pass 2, the rescue's "
        "drawing, upload), and the enlarged canvases' size against the faces' "
        "textures.",
    )
    p.add_argument(
        "scene",
        type=Path,
        nargs="?",
        default=None,
        help="a scene with one object (default: the blob)",
    )
    p.add_argument("--runs", type=arg_types.runs, default=30, help="timed frames (default 30)")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_object, object_lines

    c.json_folder(args)
    scene = args.scene or paths.OBJECTS["blob"]
    o = bench_object(scene, args.runs)
    print("\n".join(object_lines(o, scene, args.runs)))
    if args.json is not None:
        outputs.write_json(args.json, o.as_json())
    return 0
