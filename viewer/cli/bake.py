"""``relief bake``: six relief textures (and their layers) of a mesh, and the object.toml
that places them."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli import args as a


def add_parser(sub: Any) -> None:
    from relief_core.scene import MAX_LAYERS

    bk = sub.add_parser(
        "bake",
        help="make a relief object (six relief textures) from a mesh",
        description="Render six relief textures of MESH (OBJ, PLY, STL, GLB, ...) orthographically "
        "from the faces of its bounding box — colour (vertex colours, or a default material), "
        "depth and normal — and write DIR/object.toml, an [[object]] that puts the box where "
        "the mesh is (itself a scene file: relief render DIR/object.toml).",
    )
    bk.add_argument("mesh", type=Path, help="the mesh file")
    bk.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write")
    bk.add_argument(
        "--size",
        type=a.ranged(int, 1, 4096),
        default=256,
        metavar="N",
        help="texels per face side (default 256)",
    )
    bk.add_argument(
        "--depth",
        choices=["png", "exr"],
        default="png",
        help="depth as 16-bit PNG (default) or float EXR",
    )
    bk.add_argument(
        "--layers",
        type=a.ranged(int, 1, MAX_LAYERS),
        default=1,
        metavar="N",
        help="surfaces per face (default 1): layer k > 1 holds, where there is one, the next "
        "surface along the texel's line that faces the box face — undercuts such as the "
        "inside of a ring or the neck under a collar — as a masked relief texture "
        "FACE_layerK_*.png",
    )
    bk.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.bake import bake

    progress = a.Progress(f"baking {args.mesh.name}")
    target = bake(args.mesh, args.out, args.size, args.depth, progress=progress, layers=args.layers)
    layers = "" if args.layers == 1 else f" × {args.layers} layers"
    print(f"{target}: six {args.size}x{args.size} faces{layers} of {args.mesh.name}")
    return 0
