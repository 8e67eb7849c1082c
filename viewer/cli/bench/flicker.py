"""``relief bench flicker``: the shimmer of a distant relief on a slow orbit, per method."""

from __future__ import annotations

import argparse
from typing import Any

from viewer.cli import arg_types, option_groups, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "flicker",
        help="shimmer of a distant relief on a slow orbit, per method, mip-maps on and off",
        description="The courtyard seen from three times its starting distance while the "
        "camera turns a quarter of a degree a frame: the mean absolute change of a pixel's "
        "colour from one frame to the next (of 255, where both frames have surface), per "
        "method with mip-mapped reads and without. `mesh` is what a textured polygon does.",
    )
    p.add_argument(
        "--frames",
        type=arg_types.ranged(int, 2, 1000),
        default=24,
        metavar="N",
        help="frames (default 24)",
    )
    option_groups.size_option(p, (256, 256), "view")
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.sweep import flicker_table, run_flicker

    c.json_folder(args)
    rows = run_flicker(args.frames, args.size)
    print("\n".join(flicker_table(rows)))
    if args.json is not None:
        outputs.write_json(args.json, {"flicker": [r.as_json() for r in rows]})
    return 0
