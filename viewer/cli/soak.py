"""``relief soak``: many headless frames through every mode and method, watching for
leaks and NaNs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from viewer.cli import arg_types, option_groups, outputs


def add_parser(sub: Any) -> None:
    sk = sub.add_parser(
        "soak",
        help="render many headless frames, watching for leaks and NaNs",
        description="Render N headless frames of a moving camera through every mode and "
        "method (the light and the depth scale moving too). After one warm-up round of every "
        "configuration, resident memory may grow at most 5 %, the GL objects must not "
        "accumulate, and no frame may hold a NaN; exit status 1 if any fails.",
    )
    sk.add_argument(
        "scene", type=Path, nargs="?", default=None, help="scene (default: the bundled one)"
    )
    sk.add_argument(
        "--frames", type=arg_types.frames, default=10_000, help="frames after warm-up (10000)"
    )
    sk.add_argument(
        "--warmup",
        type=arg_types.ranged(int, 0, 100_000),
        default=None,
        metavar="N",
        help="frames of the path before measuring (default 800: resident memory has reached "
        "its plateau by then)",
    )
    option_groups.size_option(sk, (160, 120), "image size")
    sk.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    sk.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.scene_file import load_scene
    from relief_core.tools import paths
    from relief_core.tools.soak import WARMUP_FRAMES, run_soak

    if args.json is not None:
        outputs.folder_of(args.json, "--json")
    scene = args.scene or paths.DEFAULT_SCENE
    load_scene(scene)  # bad input: one line before any GL work
    warmup = WARMUP_FRAMES if args.warmup is None else args.warmup
    r = run_soak(scene, args.frames, args.size, outputs.Progress("frames"), warmup)
    print(r.line(scene))
    if args.json is not None:
        outputs.write_json(args.json, r.as_json())
    for p in r.problems:
        print(f"relief soak: {p}", file=sys.stderr)
    return 1 if r.problems else 0
