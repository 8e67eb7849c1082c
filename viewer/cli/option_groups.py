"""The option groups several commands take (the view, shading, the methods' settings, the
bake of a model), and what they ask for: RenderSettings fields, BakeOptions."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from viewer.cli.arg_types import fov, layers, ranged, samples, size, vec3


def view_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--eye", type=vec3, metavar="X,Y,Z", help="eye position (default: scene's)")
    p.add_argument("--target", type=vec3, metavar="X,Y,Z", help="look-at point")
    p.add_argument("--up", type=vec3, metavar="X,Y,Z", help="up vector")
    p.add_argument("--fov", type=fov, metavar="DEG", help="vertical field of view in degrees")


def size_option(p: argparse.ArgumentParser, default: tuple[int, int], what: str) -> None:
    """--size WxH: the image, view or window a command draws."""
    w, h = default
    p.add_argument(
        "--size", type=size, default=default, metavar="WxH", help=f"{what} (default {w}x{h})"
    )


def samples_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--samples",
        type=samples,
        default=None,
        metavar="N",
        help="multisample anti-aliasing with N samples a pixel (default 1: none; at most what "
        "the GL context offers). Polygon edges are smoothed, a relief's contours are where its "
        "pixels keep or drop their fragment; a depth output holds sample 0's exact depth",
    )


def shading_options(p: argparse.ArgumentParser) -> None:
    """What the lit modes read beyond the mode itself (the viewer's panel has the same)."""
    from relief_core.render.shading import EYE_MODEL_HELP, EYE_MODELS

    models = "; ".join(f"{k}: {v}" for k, v in EYE_MODEL_HELP.items())
    p.add_argument(
        "--eye-model",
        choices=list(EYE_MODELS),
        help=f"eye vector of the reflection and highlights (default per-pixel). {models}",
    )
    p.add_argument(
        "--reflect-mix",
        type=ranged(float, 0.0, 1.0),
        metavar="F",
        help="reflection mode: 1 the environment alone (default), 0 the lit colour alone",
    )
    p.add_argument(
        "--lightmap",
        choices=["light", "environment"],
        help="lightmap mode: light map from the scene's [light] or convolved from its "
        "environment (default: the scene's [lightmap], else light)",
    )
    p.add_argument(
        "--exponent",
        type=ranged(float, 1.0, 10000.0),
        metavar="E",
        help="lightmap mode: the specular lobe's Phong exponent (default: the scene's, else 32)",
    )


def method_options(p: argparse.ArgumentParser) -> None:
    """The methods' own settings: the peers' steps, the refinement, the pre-warp's canvas,
    the filtered reads, the offset map's storage."""
    p.add_argument(
        "--steps",
        type=ranged(int, 1, 1024),
        metavar="N",
        help="relief-mapping, pom: linear search steps (default 32; pom: at grazing angles)",
    )
    p.add_argument(
        "--refine",
        type=ranged(int, 0, 64),
        metavar="N",
        help="offset, offset-gpu, software's depth: steps along each pixel's ray from the offset "
        "map's guess to the height field (default 4; 0: the paper's method exactly)",
    )
    p.add_argument(
        "--binary-steps",
        type=ranged(int, 0, 64),
        metavar="N",
        help="relief-mapping: binary search steps after the linear search (default 6)",
    )
    p.add_argument(
        "--whole-canvas",
        action="store_true",
        help="pre-warp every face's whole canvas, not only what the view sees (for comparison)",
    )
    p.add_argument(
        "--no-occlusion-culling",
        action="store_true",
        help="pre-warp and draw every object in view, also those nearer surface hides "
        "(for comparison: culling changes no pixel)",
    )
    p.add_argument(
        "--no-rescue",
        action="store_true",
        help="objects: do not draw what the first pass of the warp loses (folds, squeezed "
        "samples) into the holes it leaves (for comparison: silhouettes open up)",
    )
    p.add_argument(
        "--no-sheet-contours",
        action="store_true",
        help="objects: leave contours and depth steps where the warp's canvas texels end, "
        "not where each contour pixel's own ray meets the face's surface (for comparison)",
    )
    p.add_argument(
        "--no-step-brims",
        action="store_true",
        help="objects: end a sheet at its last sample where it steps over a deeper one, not "
        "half a texel past it (for comparison: the deeper surface shows through as dots)",
    )
    p.add_argument(
        "--no-face-meshes",
        action="store_true",
        help="objects: pre-warp every face, also where no plane holds its samples (the eye "
        "inside the box, or a face's warp plane much nearer the eye than its samples), "
        "instead of drawing it as its height field's mesh (for comparison: the surface near "
        "the eye tears into blocks and spikes)",
    )
    p.add_argument(
        "--no-mipmaps",
        action="store_true",
        help="read the colour and normal maps bilinearly on the full map alone (no mip-maps): "
        "they alias when minified",
    )
    p.add_argument(
        "--span-rule",
        action="store_true",
        help="for comparison: tell a fold from one sheet of surface by how far apart the offset "
        "map's neighbouring coordinates are (the rule before the warp recorded its links)",
    )
    p.add_argument(
        "--lod",
        action="store_true",
        help="level of detail: pre-warp an object (all its faces and layers) or a relief quad "
        "that is small on screen from a coarser level of its pyramid (cheaper far away; a "
        "relief quad's edges may move by a pixel: docs/speed.md)",
    )
    p.add_argument(
        "--lod-texels-per-pixel",
        type=ranged(float, 0.05, 64.0),
        metavar="F",
        help="with --lod (implies it): the coarsest level kept has at least F canvas texels a "
        "pixel on screen (default 4). Lower is cheaper and coarser: at 0.25 a 2048² height "
        "field costs what its 256² version does, with better colour (docs/speed.md)",
    )
    p.add_argument(
        "--adaptive-grid",
        action="store_true",
        help="choose each canvas' grid from the face's on-screen size: twice as fine in "
        "close-ups, coarser far away",
    )
    p.add_argument(
        "--storage",
        choices=["f32", "f16", "u16", "u8"],
        help="offset: how the offset map is stored on the GPU (default f32; u8 is the "
        "paper's 8-bit positions, which address 256 texels)",
    )


def bake_choices(p: argparse.ArgumentParser, size_flag: str, up_flag: str) -> None:
    """The bake's choices (``relief bake``, and the commands that open a model directly,
    where the size is ``--bake-size`` and the up axis ``--model-up``: ``--up`` is the
    camera's there)."""
    p.add_argument(
        size_flag,
        dest="bake_size",
        type=ranged(int, 1, 4096),
        default=256,
        metavar="N",
        help="texels per face side of the bake (default 256)",
    )
    p.add_argument(
        "--layers",
        type=layers,
        default=None,
        metavar="N|auto",
        help="surfaces per face (default auto: as many as add new surface, up to 8). Layer "
        "k > 1 holds, where there is one, the next surface along the texel's line that faces "
        "the box face — undercuts such as the inside of a ring or the neck under a collar — "
        "as a masked relief texture FACE_layerK_*.png",
    )
    p.add_argument(
        up_flag,
        dest="model_up",
        choices=["y", "z"],
        default=None,
        help="the model's up axis (default: y for glTF/GLB, as glTF specifies; z otherwise); "
        "y turns it into the scenes' Z-up frame: (x, y, z) becomes (x, -z, y)",
    )
    p.add_argument(
        "--two-sided",
        action="store_true",
        help="take both sides of every surface (open meshes and glTF doubleSided materials "
        "are two-sided already)",
    )


def model_options(p: argparse.ArgumentParser) -> None:
    """SCENE may be a model file: how it is baked, and the cache."""
    g = p.add_argument_group(
        "a model as SCENE (OBJ, glTF/GLB, PLY, STL): baked into the user's cache, then shown "
        "on a floor"
    )
    bake_choices(g, "--bake-size", "--model-up")
    g.add_argument(
        "--no-cache",
        action="store_true",
        help="bake the model again into a temporary folder, not reading or writing the cache",
    )


def mode_and_method_help() -> tuple[str, str]:
    """The modes' and methods' one-line descriptions, for --help."""
    from relief_core.render import registry
    from relief_core.render.shading import MODE_HELP

    return (
        "; ".join(f"{k}: {v}" for k, v in MODE_HELP.items()),
        "; ".join(f"{k}: {v}" for k, v in registry.method_help().items()),
    )


def bake_options_of(args: argparse.Namespace, model: Path) -> Any:
    """The BakeOptions that bake_choices' options ask for, for ``model``."""
    from relief_core.bake import BakeOptions
    from relief_core.models import default_up

    return BakeOptions(
        size=args.bake_size,
        layers=args.layers,
        up=args.model_up or default_up(model),
        two_sided=args.two_sided,
        depth_format=getattr(args, "depth", "png"),
    )


def shading_settings(args: argparse.Namespace) -> dict[str, Any]:
    """RenderSettings fields from the shading and method options that were given."""
    out: dict[str, Any] = {}
    for arg, key in (
        ("eye_model", "eye_model"),
        ("reflect_mix", "reflect_mix"),
        ("lightmap", "lightmap_source"),
        ("exponent", "lightmap_exponent"),
        ("steps", "march_steps"),
        ("refine", "offset_refine"),
        ("binary_steps", "binary_steps"),
        ("storage", "offset_storage"),
        ("lod_texels_per_pixel", "lod_texels_per_pixel"),
    ):
        if getattr(args, arg, None) is not None:
            out[key] = getattr(args, arg)
    if getattr(args, "lod_texels_per_pixel", None) is not None:
        out["lod"] = True
    for flag, key, value in (
        ("whole_canvas", "view_limited", False),
        ("no_occlusion_culling", "occlusion_culling", False),
        ("adaptive_grid", "adaptive_grid", True),
        ("no_rescue", "rescue", False),
        ("no_sheet_contours", "sheet_contours", False),
        ("no_step_brims", "step_brims", False),
        ("no_face_meshes", "face_meshes", False),
        ("lod", "lod", True),
        ("span_rule", "span_rule", True),
        ("no_mipmaps", "mipmaps", False),
    ):
        if getattr(args, flag, False):
            out[key] = value
    return out
