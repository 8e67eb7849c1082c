"""``relief bake``: six relief textures (and their layers) of a mesh, and the object.toml
that places them."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli import option_groups, outputs


def add_parser(sub: Any) -> None:
    bk = sub.add_parser(
        "bake",
        help="make a relief object (six relief textures) from a model",
        description="Render six relief textures of MESH (OBJ + MTL, glTF/GLB, PLY, STL, ...) "
        "orthographically from the faces of its bounding box — colour (the model's materials: "
        "textures, factors and vertex colours, filtered over each texel's footprint), depth "
        "and normal (normal maps applied) — and write DIR/object.toml, an [[object]] that puts "
        "the box where the model is (itself a scene file: relief render DIR/object.toml). "
        "The defaults hold on typical models.",
    )
    bk.add_argument("mesh", type=Path, help="the model file")
    bk.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write")
    option_groups.bake_choices(bk, "--size", "--up")
    bk.add_argument(
        "--depth",
        choices=["png", "exr"],
        default="png",
        help="depth as 16-bit PNG (default) or float EXR",
    )
    bk.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.bake import bake_with

    progress = outputs.Progress(f"baking {args.mesh.name}")
    target = bake_with(
        args.mesh, args.out, option_groups.bake_options_of(args, args.mesh), progress=progress
    )
    layers = _recorded_layers(target)
    n = args.bake_size
    print(f"{target}: six {n}x{n} faces × {layers} layer(s) of {args.mesh.name}")
    return 0


def _recorded_layers(toml: Path) -> int:
    import tomllib

    return int(tomllib.loads(toml.read_text(encoding="utf-8"))["object"][0]["layers"])
