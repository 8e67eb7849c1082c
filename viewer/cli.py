"""The ``relief`` command line (DESIGN.md, "Command line").

Exit status: 0 done; 2 bad input (one line on stderr, no traceback, no output file);
1 anything else.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from relief_core.errors import InputError
from relief_core.tools import paths

DEFAULT_SCENE = paths.DEFAULT_SCENE
MAX_SIZE = 8192
_VECTOR_OPTIONS = ("--eye", "--target", "--up")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        m = re.match(r"argument ([^:]+): (.*)", message)
        if m:  # "argument --size: ..." → "--size: ..."
            raise InputError(m.group(1).split("/")[-1], m.group(2))
        raise InputError(self.prog, message)


def _vec3(text: str) -> np.ndarray:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z like 0,-3,2, got {text!r}")
    if any(abs(v) > 1e9 for v in vals):
        raise argparse.ArgumentTypeError(f"components must lie within ±1e9, got {text!r}")
    return np.array(vals, dtype=np.float64)


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 512x512, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"each side must lie in 1..{MAX_SIZE}, got {text!r}")
    return w, h


def _fov(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected degrees, got {text!r}") from None
    if not 0.0 < v < 180.0:
        raise argparse.ArgumentTypeError(f"must lie strictly between 0 and 180, got {text!r}")
    return v


def _sphere_count(text: str) -> int:
    from relief_core.tools.viewsphere import CUBE_DIRECTIONS

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not CUBE_DIRECTIONS <= v <= 1000:
        raise argparse.ArgumentTypeError(
            f"must lie in {CUBE_DIRECTIONS}..1000 (the view cube's directions come first), "
            f"got {text!r}"
        )
    return v


def _methods(text: str) -> tuple[str, ...]:
    from relief_core.render.renderer import METHODS

    names = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in names if m not in METHODS or m == "mesh"]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"expected relief methods from {', '.join(m for m in METHODS if m != 'mesh')}, "
            f"got {text!r}"
        )
    return names


def _elevations(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(p) for p in text.split(","))
    except ValueError:
        vals = ()
    if not vals or not all(-90.0 < v < 90.0 for v in vals):
        raise argparse.ArgumentTypeError(
            f"expected degrees strictly between -90 and 90 like 0,5,15, got {text!r}"
        )
    return vals


def _nonneg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _join_negative_vectors(argv: list[str]) -> list[str]:
    """Let ``--eye -1,2,3`` work: argparse would take -1,2,3 for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in _VECTOR_OPTIONS and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def build_parser() -> argparse.ArgumentParser:
    from relief_core.render.renderer import METHOD_HELP
    from relief_core.render.shading import MODE_HELP

    p = _Parser(
        prog="relief",
        description="Relief texture mapping after Fujita & Kanai: the CPU pre-warps each "
        "visible relief texture into an offset map, the GPU applies it by dependent reads.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    modes = "; ".join(f"{k}: {v}" for k, v in MODE_HELP.items())
    methods = "; ".join(f"{k}: {v}" for k, v in METHOD_HELP.items())
    r = sub.add_parser(
        "render",
        help="render one frame headless (EGL) to an image file",
        description="Render one frame without a window and print per-stage timings.",
    )
    r.add_argument("scene", type=Path, help="scene file (TOML, see DESIGN.md)")
    r.add_argument("--out", type=Path, required=True, help="output image (PNG, EXR, TIFF, ...)")
    r.add_argument(
        "--size", type=_size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    r.add_argument(
        "--mode",
        choices=list(MODE_HELP),
        default="gouraud",
        help=f"shading mode (default gouraud). {modes}",
    )
    r.add_argument(
        "--method",
        choices=list(METHOD_HELP),
        default="offset",
        help=f"rendering method (default offset). {methods}",
    )
    _view_options(r)
    _samples_option(r)
    _shading_options(r)
    _peer_options(r)
    r.add_argument(
        "--depth-out",
        type=Path,
        metavar="FILE.exr",
        help="also write eye-space depth (float32 EXR, +inf where empty)",
    )
    r.add_argument(
        "--threshold",
        type=_nonneg,
        metavar="DEPTH",
        help="join neighbours only when |Δd| is at most this (default: each relief's)",
    )
    r.add_argument(
        "--tables",
        action="store_true",
        help="use the paper's quantised-depth tables (exact for 8-bit depth)",
    )

    c = sub.add_parser(
        "compare",
        help="measure one method against another (the ground truth) in one view",
        description="Render the same view with two methods and print colour RMSE and PSNR "
        "(over the union of coverage), depth RMSE (where both have surface), silhouette "
        "mismatch (symmetric difference over union) and the hole count; optionally write a "
        "heat map of the per-pixel difference.",
    )
    c.add_argument("scene", type=Path, help="scene file")
    c.add_argument(
        "--method",
        choices=list(METHOD_HELP),
        default="offset",
        help="the method measured (default offset)",
    )
    c.add_argument(
        "--vs",
        choices=list(METHOD_HELP),
        default="mesh",
        help="the reference (default mesh, the polygon ground truth)",
    )
    c.add_argument(
        "--mode",
        choices=list(MODE_HELP),
        default="color",
        help="shading mode (default color: geometry and resampling alone)",
    )
    c.add_argument("--size", type=_size, default=(512, 512), metavar="WxH", help="image size")
    _view_options(c)
    _samples_option(c)
    _shading_options(c)
    _peer_options(c)
    c.add_argument(
        "--out",
        type=Path,
        metavar="HEATMAP.png",
        help="write a heat map: colour difference black→red→yellow→white, "
        "silhouette mismatch cyan (method only) and blue (reference only)",
    )
    c.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    c.add_argument(
        "--sphere",
        type=_sphere_count,
        metavar="N",
        help="measure from N directions around the scene instead of one view: the 26 of the "
        "view cube, then eye-level rings (--elevations); prints the missing, extra and "
        "wrong-depth (over two texels) fractions and the speckles per direction, their mean "
        "and worst; --out writes a contact sheet of the heat maps",
    )
    c.add_argument(
        "--elevations",
        type=_elevations,
        metavar="DEG,...",
        help="with --sphere: the rings' elevations above the scene's centre, degrees "
        "(default 0,5,10,15)",
    )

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
        "--size", type=int, default=256, metavar="N", help="texels per face side (default 256)"
    )
    bk.add_argument(
        "--depth",
        choices=["png", "exr"],
        default="png",
        help="depth as 16-bit PNG (default) or float EXR",
    )
    bk.add_argument(
        "--layers",
        type=int,
        default=1,
        metavar="N",
        help="surfaces per face (default 1): layer k > 1 holds, where there is one, the next "
        "surface along the texel's line that faces the box face — undercuts such as the "
        "inside of a ring or the neck under a collar — as a masked relief texture "
        "FACE_layerK_*.png",
    )

    b = sub.add_parser(
        "bench",
        help="benchmarks (speed and error)",
        description="Benchmarks report figures; they never pass or fail. Without BENCH: the "
        "whole suite — the pre-warp of one face, the paper's Table 1, the sweep of methods "
        "(offset, software, relief-mapping, pom, offset-gpu, and mesh itself with its triangle "
        "count) x shading modes x texture sizes (64..1024) x settings (refinement steps, "
        "mip-maps, tables, offset-map storage, threshold, the peers' steps, view-limited "
        "pre-warp, adaptive grid) along fixed camera paths through the courtyard and the "
        "default scene, each with its median frame time (CPU pre-warp, upload, GPU) and its "
        "error against the mesh ground truth (PSNR, depth RMSE, silhouette), and the flicker "
        "of a distant relief on a slow orbit (see bench flicker).",
    )
    b.add_argument("--quick", action="store_true", help="a sub-minute run of a few settings")
    b.add_argument(
        "--json", dest="suite_json", type=Path, metavar="FILE", help="write every figure as JSON"
    )
    b.add_argument("--csv", type=Path, metavar="FILE", help="write the sweep's rows as CSV")
    b.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write time-vs-error.png and time-vs-size.png into DIR",
    )
    bsub = b.add_subparsers(dest="bench", metavar="BENCH", parser_class=_Parser)
    bp = bsub.add_parser(
        "prewarp",
        help="time the CPU pre-warp of one N² face",
        description="Median time to pre-warp one N² face into its offset map "
        "(both passes), beside one plain copy of an array of its output's size.",
    )
    bp.add_argument("--size", type=int, default=256, metavar="N", help="face size (default 256)")
    bp.add_argument("--runs", type=int, default=50, help="timed runs (default 50)")
    bp.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    bo = bsub.add_parser(
        "object",
        help="time pre-warp + upload of a relief object",
        description="Median CPU pre-warp + upload per frame of an object seen "
        "from a corner direction (three faces), with and without the rescue of "
        "what pass 1 loses, split into its stages (pass 1, pass 2, the rescue's "
        "drawing, upload), and the enlarged canvases' size against the faces' "
        "textures.",
    )
    bo.add_argument(
        "scene",
        type=Path,
        nargs="?",
        default=None,
        help="a scene with one object (default: the bundled blob)",
    )
    bo.add_argument("--runs", type=int, default=30, help="timed frames (default 30)")
    bo.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    bf = bsub.add_parser(
        "flicker",
        help="shimmer of a distant relief on a slow orbit, per method, mip-maps on and off",
        description="The courtyard seen from three times its starting distance while the "
        "camera turns a quarter of a degree a frame: the mean absolute change of a pixel's "
        "colour from one frame to the next (of 255, where both frames have surface), per "
        "method with mip-mapped reads and without. `mesh` is what a textured polygon does.",
    )
    bf.add_argument("--frames", type=int, default=24, metavar="N", help="frames (default 24)")
    bf.add_argument(
        "--size", type=_size, default=(256, 256), metavar="WxH", help="view (default 256x256)"
    )
    bf.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    bsp = bsub.add_parser(
        "sphere",
        help="relief objects against their meshes from every direction, by every method",
        description="The bundled figure and blob and four meshes made here (a teapot, a torus "
        "through a sphere, a table, a rough blob; baked with --layers per face) rendered from "
        "--count directions around each (the 26 of the view cube and eye-level rings at 0, 5, "
        "10 and 15 degrees) by each method and by `mesh`: the mean and worst fractions of "
        "missing, extra and wrong-depth pixels (over two texels off), the speckles, and the "
        "median frame time.",
    )
    bsp.add_argument(
        "--count", type=_sphere_count, default=50, metavar="N", help="directions (default 50)"
    )
    bsp.add_argument(
        "--size", type=int, default=256, metavar="N", help="view size in pixels (default 256)"
    )
    bsp.add_argument(
        "--layers", type=int, default=3, metavar="L", help="layers to bake the meshes with (3)"
    )
    bsp.add_argument(
        "--methods",
        type=_methods,
        default=None,
        metavar="M,...",
        help="methods to measure (default offset,software,offset-gpu,relief-mapping,pom)",
    )
    bsp.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    bg = bsub.add_parser(
        "gpu",
        help="CPU offset vs offset-gpu, and view-limited pre-warping of a close-up",
        description="In one run: the CPU offset method against offset-gpu (compute-shader "
        "pre-warp) per frame on the Table 1 scene and on a 1024² wall, and a close-up of "
        "that wall with and without view-limited pre-warping (medians).",
    )
    bg.add_argument("--runs", type=int, default=20, help="timed frames per row (default 20)")
    bg.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    bt = bsub.add_parser(
        "table1",
        help="the paper's Table 1: software vs offset, gouraud vs reflection",
        description="Frames per second of the paper's Table 1 scene (two 256² relief "
        "textures: the courtyard) for software and offset (hardware-assisted) in gouraud and "
        "reflection, all four measured in the same run (medians), printed beside the paper's "
        "figures with the ratios and the per-stage breakdown.",
    )
    bt.add_argument(
        "scene", type=Path, nargs="?", default=None, help="scene (default: the courtyard)"
    )
    bt.add_argument("--runs", type=int, default=30, help="timed rounds (default 30)")
    bt.add_argument(
        "--size", type=_size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    bt.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    ss = sub.add_parser(
        "screenshots",
        help="check (or --update) the screenshot regression references",
        description="Render every bundled scene x mode x method from the named views "
        "(front, oblique, grazing, closeup) headless and compare each with its reference in "
        "screenshots/reference/ (OpenImageIO compare: fail when over 0.1 %% of pixels differ "
        "by more than 2/255 or any pixel by more than 0.1; looser — 3 %% over 8/255, none over "
        "0.5 — when the GL renderer is not the one the references were made with). Failures "
        "are written as result | reference | difference x8 into test-artifacts/screenshots/.",
    )
    ss.add_argument(
        "--update", action="store_true", help="rewrite the references and list what changed"
    )
    ss.add_argument(
        "--pictures",
        action="store_true",
        help="remake the README's pictures of the bundled scenes in screenshots/ instead",
    )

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
    sk.add_argument("--frames", type=int, default=10_000, help="frames after warm-up (10000)")
    sk.add_argument(
        "--size", type=_size, default=(160, 120), metavar="WxH", help="image size (160x120)"
    )
    sk.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    v = sub.add_parser(
        "view",
        help="open the interactive viewer window",
        description="Fly around a scene in a window and switch shading modes and methods. "
        "Keys: W/A/S/D/Q/E fly (Shift faster), right-drag look, left-drag orbit, wheel zoom, "
        "middle-drag pan, F fly/orbit, R reset, Tab panel, F12 screenshot, Ctrl+Q quit. "
        "Drop a scene file on the window to open it.",
    )
    v.add_argument(
        "scene",
        type=Path,
        nargs="?",
        default=None,
        help="scene file (default: the bundled default scene)",
    )
    v.add_argument(
        "--size",
        type=_size,
        default=(1280, 800),
        metavar="WxH",
        help="window size (default 1280x800)",
    )
    v.add_argument("--mode", choices=list(MODE_HELP), help="starting shading mode")
    v.add_argument("--method", choices=list(METHOD_HELP), help="starting method")
    _shading_options(v)
    _samples_option(v)
    _peer_options(v)
    v.add_argument("--eye", type=_vec3, metavar="X,Y,Z", help="starting eye position")
    v.add_argument("--target", type=_vec3, metavar="X,Y,Z", help="starting look-at point")
    v.add_argument("--up", type=_vec3, metavar="X,Y,Z", help="up vector")
    v.add_argument("--fov", type=_fov, metavar="DEG", help="vertical field of view")
    v.add_argument("--hide-panel", action="store_true", help="start with the panel hidden (Tab)")
    v.add_argument("--no-vsync", action="store_true", help="start with vsync off")
    v.add_argument(
        "--screenshot-dir",
        type=Path,
        metavar="DIR",
        help="where F12 writes screenshots (default: ./screenshots)",
    )
    v.add_argument(
        "--frames",
        type=int,
        metavar="N",
        help="render N frames, then exit (with --screenshot: write it first)",
    )
    v.add_argument(
        "--screenshot",
        type=Path,
        metavar="FILE",
        help="with --frames: write the window's last frame to FILE",
    )
    return p


def _unit_interval(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1], got {text!r}")
    return v


def _exponent(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 1.0 <= v <= 10000.0:
        raise argparse.ArgumentTypeError(f"must lie in [1, 10000], got {text!r}")
    return v


def _shading_options(p: argparse.ArgumentParser) -> None:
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
        type=_unit_interval,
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
        type=_exponent,
        metavar="E",
        help="lightmap mode: the specular lobe's Phong exponent (default: the scene's, else 32)",
    )


def _steps(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= v <= 1024:
        raise argparse.ArgumentTypeError(f"must lie in 1..1024, got {text!r}")
    return v


def _refine_steps(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= v <= 64:
        raise argparse.ArgumentTypeError(f"must lie in 0..64, got {text!r}")
    return v


def _peer_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--steps",
        type=_steps,
        metavar="N",
        help="relief-mapping, pom: linear search steps (default 32; pom: at grazing angles)",
    )
    p.add_argument(
        "--refine",
        type=_refine_steps,
        metavar="N",
        help="offset, offset-gpu, software's depth: steps along each pixel's ray from the offset "
        "map's guess to the height field (default 4; 0: the paper's method exactly); "
        "relief-mapping: binary search steps after the linear search (default 6)",
    )
    p.add_argument(
        "--whole-canvas",
        action="store_true",
        help="pre-warp every face's whole canvas, not only what the view sees (for comparison)",
    )
    p.add_argument(
        "--no-rescue",
        action="store_true",
        help="objects: do not draw what the first pass of the warp loses (folds, squeezed "
        "samples) into the holes it leaves (for comparison: silhouettes open up)",
    )
    p.add_argument(
        "--no-mipmaps",
        action="store_true",
        help="read the colour and normal maps bilinearly on the full map alone (no mip-maps, "
        "no anisotropic filtering): they alias when minified",
    )
    p.add_argument(
        "--span-rule",
        action="store_true",
        help="for comparison: tell a fold from one sheet of surface by how far apart the offset "
        "map's neighbouring coordinates are (the rule before the warp recorded its links)",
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


def shading_settings(args: Any) -> dict[str, Any]:
    """RenderSettings fields from the shading and method options that were given."""
    out: dict[str, Any] = {}
    for arg, key in (
        ("eye_model", "eye_model"),
        ("reflect_mix", "reflect_mix"),
        ("lightmap", "lightmap_source"),
        ("exponent", "lightmap_exponent"),
        ("steps", "march_steps"),
        ("refine", "refine_steps"),
        ("refine", "offset_refine"),
        ("storage", "offset_storage"),
    ):
        if getattr(args, arg, None) is not None:
            out[key] = getattr(args, arg)
    if getattr(args, "whole_canvas", False):
        out["view_limited"] = False
    if getattr(args, "adaptive_grid", False):
        out["adaptive_grid"] = True
    if getattr(args, "no_rescue", False):
        out["rescue"] = False
    if getattr(args, "span_rule", False):
        out["span_rule"] = True
    if getattr(args, "no_mipmaps", False):
        out["mipmaps"] = False
    return out


def _samples(text: str) -> int:
    from relief_core.render.offscreen import MAX_SAMPLES

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v not in (1, 2, 4, 8, 16) or v > MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"expected 1, 2, 4, 8 or 16, got {text!r}")
    return v


def _samples_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--samples",
        type=_samples,
        default=None,
        metavar="N",
        help="multisample anti-aliasing with N samples a pixel (default 1: none; at most what "
        "the GL context offers). Polygon edges are smoothed, a relief's contours are where its "
        "pixels keep or drop their fragment; a depth output holds sample 0's exact depth",
    )


def _view_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--eye", type=_vec3, metavar="X,Y,Z", help="eye position (default: scene's)")
    p.add_argument("--target", type=_vec3, metavar="X,Y,Z", help="look-at point")
    p.add_argument("--up", type=_vec3, metavar="X,Y,Z", help="up vector")
    p.add_argument("--fov", type=_fov, metavar="DEG", help="vertical field of view in degrees")


def main(argv: Sequence[str] | None = None) -> int:
    args_list = _join_negative_vectors(list(sys.argv[1:] if argv is None else argv))
    try:
        args = build_parser().parse_args(args_list)
        if args.command == "render":
            return cmd_render(args)
        if args.command == "bench":
            return cmd_bench(args)
        if args.command == "bake":
            return cmd_bake(args)
        if args.command == "compare":
            return cmd_compare(args)
        if args.command == "view":
            return cmd_view(args)
        if args.command == "soak":
            return cmd_soak(args)
        if args.command == "screenshots":
            return cmd_screenshots(args)
    except InputError as e:
        print(f"relief: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `relief ... | head`: the reader left, nothing is wrong
        sys.stderr.close()
        return 0
    return 1


def _check_output(path: Path, option: str) -> None:
    import OpenImageIO as oiio

    if path.is_dir():
        raise InputError(f"{option} {path}", "is a folder, not a file")
    _folder_of(path, option)
    if oiio.ImageOutput.create(str(path)) is None:
        oiio.geterror()  # consumed: OIIO would print it again at exit
        raise InputError(f"{option} {path}", f"cannot write images with suffix {path.suffix!r}")


def _scene_and_camera(args: Any):  # type: ignore[no-untyped-def]
    from relief_core.camera import default_camera_spec, make_camera
    from relief_core.scene import CameraSpec
    from relief_core.scene_file import check_camera, load_scene

    scene = load_scene(args.scene)
    spec = default_camera_spec(scene)
    spec = CameraSpec(
        eye=spec.eye if args.eye is None else args.eye,
        target=spec.target if args.target is None else args.target,
        up=spec.up if args.up is None else args.up,
        fov=spec.fov if args.fov is None else args.fov,
    )
    check_camera(spec.eye, spec.target, spec.up, lambda k, w: InputError(f"--{k}", w))
    return scene, make_camera(spec, *args.size)


def cmd_compare(args: Any) -> int:
    from relief_core.camera import default_light
    from relief_core.imageio import write_image
    from relief_core.metrics import compare, heatmap
    from relief_core.render import OffscreenTarget, Renderer, RenderSettings, create_context
    from relief_core.render import render_frame as frame_of

    if args.out is not None:
        _check_output(args.out, "--out")
    if args.sphere is not None:
        return _compare_sphere(args)
    if args.elevations is not None:
        raise InputError("--elevations", "needs --sphere N")
    scene, camera = _scene_and_camera(args)
    ctx = create_context()
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, camera.width, camera.height, args.samples or 1)
    frames = [
        frame_of(
            renderer,
            target,
            camera,
            default_light(scene),
            RenderSettings(mode=args.mode, method=m, **shading_settings(args)),
            scene.background,
        )
        for m in (args.method, args.vs)
    ]
    a, b = frames
    result = compare(a.color, a.eye_depth, b.color, b.eye_depth)
    print(
        f"{args.method} vs {args.vs} ({args.mode}, {camera.width}x{camera.height}): {result.line()}"
    )
    if args.out is not None:
        write_image(args.out, heatmap(a.color, a.eye_depth, b.color, b.eye_depth))
    if args.json is not None:
        _write_json(
            args.json, {"method": args.method, "vs": args.vs, "mode": args.mode, **result.as_json()}
        )
    return 0


def _compare_sphere(args: Any) -> int:
    """`relief compare SCENE --sphere N`: the method against the reference from N directions."""
    from relief_core.camera import default_light
    from relief_core.imageio import write_image
    from relief_core.render import OffscreenTarget, Renderer, RenderSettings, create_context
    from relief_core.render import render_frame as frame_of
    from relief_core.scene_file import load_scene
    from relief_core.tools.viewsphere import (
        DEFAULT_ELEVATIONS,
        contact_sheet,
        measure_sphere,
        sphere_directions,
    )

    for option in ("eye", "target", "up", "fov"):
        if getattr(args, option) is not None:
            raise InputError(f"--{option}", "--sphere chooses its own views: leave it out")
    if args.json is not None:
        _folder_of(args.json, "--json")
    scene = load_scene(args.scene)
    elevations = DEFAULT_ELEVATIONS if args.elevations is None else args.elevations
    directions = sphere_directions(args.sphere, elevations)
    ctx = create_context()
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, *args.size, args.samples or 1)
    light = default_light(scene)

    def frame(camera: Any, method: str) -> tuple[np.ndarray, np.ndarray]:
        s = RenderSettings(mode=args.mode, method=method, **shading_settings(args))
        f = frame_of(renderer, target, camera, light, s, scene.background)
        assert f.eye_depth is not None
        return f.color, f.eye_depth

    result = measure_sphere(
        scene, directions, args.size, frame, [args.method], args.vs, _progress_bar
    )[args.method]
    w, h = args.size
    print(
        f"{args.method} vs {args.vs} ({args.mode}, {w}x{h}) from {len(directions)} directions; "
        f"% of the pixels either covers:"
    )
    print(f"  {'direction':<20}{'missing':>9}{'extra':>8}{'depth':>8}{'speckles':>10}{'PSNR':>7}")
    for v in result.views:
        print(
            f"  {v.label:<20}{100 * v.missing:9.2f}{100 * v.extra:8.2f}"
            f"{100 * v.wrong_depth:8.2f}{v.speckles:10d}{v.psnr:7.1f}"
        )
    s = result.summary()
    for what in ("mean", "worst"):
        print(
            f"  {what:<20}{100 * s[f'missing_{what}']:9.2f}{100 * s[f'extra_{what}']:8.2f}"
            f"{100 * s[f'wrong_depth_{what}']:8.2f}"
            + (f"{int(s['speckles']):10d}" if what == "mean" else "")
        )
    if args.out is not None:
        write_image(args.out, contact_sheet(result))
    if args.json is not None:
        _write_json(
            args.json,
            {
                "method": args.method,
                "vs": args.vs,
                "mode": args.mode,
                "size": [w, h],
                "elevations": list(elevations),
                "summary": s,
                "views": [v.as_json() for v in result.views],
            },
        )
    return 0


def cmd_render(args: Any) -> int:
    from relief_core.camera import default_light
    from relief_core.imageio import write_image
    from relief_core.render import (
        NoGLError,
        OffscreenTarget,
        Renderer,
        RenderSettings,
        create_context,
        render_frame,
    )

    _check_output(args.out, "--out")
    if args.depth_out is not None:
        _check_output(args.depth_out, "--depth-out")
        if args.depth_out.suffix.lower() != ".exr":
            raise InputError(f"--depth-out {args.depth_out}", "must be an .exr file (float32)")
    scene, camera = _scene_and_camera(args)
    width, height = args.size
    try:
        ctx = create_context()
    except NoGLError as e:
        print(f"relief: {e}", file=sys.stderr)
        return 1
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, width, height, args.samples or 1)
    settings = RenderSettings(
        mode=args.mode,
        method=args.method,
        join_threshold=args.threshold,
        depth_tables=args.tables,
        **shading_settings(args),
    )
    # The first frame loads the compiled kernels and compiles shaders: time a second one.
    t0 = time.perf_counter()
    render_frame(
        renderer, target, camera, default_light(scene), settings, scene.background, want_depth=False
    )
    first_ms = (time.perf_counter() - t0) * 1e3
    frame = render_frame(
        renderer,
        target,
        camera,
        default_light(scene),
        settings,
        scene.background,
        want_depth=args.depth_out is not None,
    )
    t0 = time.perf_counter()
    write_image(args.out, frame.color.astype(np.float32) / 255.0)
    if args.depth_out is not None:
        try:
            write_image(args.depth_out, frame.eye_depth, dtype="float")
        except BaseException:
            args.out.unlink(missing_ok=True)  # all outputs or none
            raise
    write_ms = (time.perf_counter() - t0) * 1e3
    s = frame.stats
    print(
        f"{args.out}: {width}x{height} {args.mode}/{args.method}, {s.faces} face(s) drawn, "
        f"{s.culled} culled; pre-warp {s.prewarp_ms:.2f} ms, upload {s.upload_ms:.2f} ms, "
        f"draw {s.draw_ms:.2f} ms, read {frame.read_ms:.2f} ms, write {write_ms:.1f} ms "
        f"(warm frame; the first, with kernel loading and shader compiles, {first_ms:.0f} ms) "
        f"[{ctx.info['GL_RENDERER']}]"
    )
    return 0


def cmd_bake(args: Any) -> int:
    from relief_core.bake import bake

    if not 1 <= args.size <= 4096:
        raise InputError("--size", f"must lie in 1..4096, got {args.size}")
    target = bake(args.mesh, args.out, args.size, args.depth, layers=args.layers)
    layers = "" if args.layers == 1 else f" × {args.layers} layers"
    print(f"{target}: six {args.size}x{args.size} faces{layers} of {args.mesh.name}")
    return 0


def cmd_bench(args: Any) -> int:
    from relief_core.tools.bench import bench_object, bench_prewarp

    if args.bench is None:
        return _bench_suite(args)
    if getattr(args, "runs", 1) < 1:
        raise InputError("--runs", f"must be at least 1, got {args.runs}")
    if args.json is not None:
        _folder_of(args.json, "--json")
    if args.bench == "table1":
        return _bench_table1(args)
    if args.bench == "gpu":
        from relief_core.tools.bench import bench_gpu

        rows, gl = bench_gpu(args.runs)
        print(f"offset vs offset-gpu, view-limited pre-warp (median of {args.runs}, {gl}):")
        print(
            f"  {'what':<36}{'method':<12}{'ms':>8}{'pre-warp':>10}{'upload':>8}{'draw':>8}"
            f"{'canvas texels':>15}"
        )
        for r in rows:
            print(
                f"  {r.what:<36}{r.method:<12}{r.ms:8.2f}{r.prewarp_ms:10.2f}"
                f"{r.upload_ms:8.2f}{r.draw_ms:8.2f}{r.canvas_texels:15d}"
            )
        if args.json is not None:
            _write_json(args.json, {"gl_renderer": gl, "rows": [r.as_json() for r in rows]})
        return 0
    if args.bench == "sphere":
        return _bench_sphere(args)
    if args.bench == "flicker":
        return _bench_flicker(args)
    if args.bench == "object":
        scene = args.scene or paths.OBJECTS["blob"]
        o = bench_object(scene, args.runs)
        p1, p2, rescue = o.stages_ms
        print(
            f"object {scene}: {o.faces} faces, pre-warp + upload {o.ms:.3f} ms median of "
            f"{args.runs} (pre-warp {o.prewarp_ms:.3f}, upload {o.upload_ms:.3f}); canvases "
            f"{o.canvas_texels} texels = {o.canvas_texels / o.texture_texels:.2f}x the three "
            f"faces' textures; without the rescue of what pass 1 loses {o.no_rescue_ms:.3f} ms\n"
            f"  stages, summed over the faces (medians, ms): pass 1 {p1:.3f} (with the listing "
            f"of what it loses), pass 2 {p2:.3f}, rescue {rescue:.3f}; without the rescue: "
            f"pass 1 {o.no_rescue_stages_ms[0]:.3f}, pass 2 {o.no_rescue_stages_ms[1]:.3f}"
        )
        if args.json is not None:
            _write_json(args.json, o.as_json())
        return 0

    if args.bench == "prewarp":
        if not 1 <= args.size <= 8192:
            raise InputError("--size", f"must lie in 1..8192, got {args.size}")
        r = bench_prewarp(args.size, args.runs)
        print(
            f"pre-warp {r.size}² face → {r.canvas[0]}x{r.canvas[1]} offset map: "
            f"{r.ms:.3f} ms median of {args.runs} (quantised-depth tables {r.tables_ms:.3f} ms); "
            f"plain copy of the output {r.copy_ms:.3f} ms; ratio {r.ratio:.1f}"
        )
        if args.json is not None:
            _write_json(args.json, r.as_json())
    return 0


def _bench_sphere(args: Any) -> int:
    from relief_core.scene import MAX_LAYERS
    from relief_core.tools.bench import SPHERE_METHODS, bench_sphere

    if not 16 <= args.size <= 2048:
        raise InputError("--size", f"must lie in 16..2048, got {args.size}")
    if not 1 <= args.layers <= MAX_LAYERS:
        raise InputError("--layers", f"must lie in 1..{MAX_LAYERS}, got {args.layers}")
    bundled = list(paths.OBJECTS.items())
    rows, gl = bench_sphere(
        bundled, args.count, args.size, args.layers, args.methods or SPHERE_METHODS, _progress_bar
    )
    print(
        f"objects against their meshes from {args.count} directions, {args.size}² views "
        f"({gl}); % of the pixels either covers, mean / worst:"
    )
    print(
        f"  {'object':<22}{'L':>2} {'method':<16}{'missing':>13}{'extra':>13}"
        f"{'depth':>13}{'speckles':>9}{'ms':>7}"
    )
    for r in rows:
        s = r.summary
        cells = "".join(
            f"{100 * s[k + '_mean']:6.2f} /{100 * s[k + '_worst']:5.2f}"
            for k in ("missing", "extra", "wrong_depth")
        )
        print(
            f"  {r.object:<22}{r.layers:>2} {r.method:<16}{cells}{int(s['speckles']):9d}{r.ms:7.1f}"
        )
    if args.json is not None:
        _write_json(args.json, {"gl_renderer": gl, "rows": [r.as_json() for r in rows]})
    return 0


def _bench_flicker(args: Any) -> int:
    from relief_core.tools.sweep import run_flicker

    if not 2 <= args.frames <= 1000:
        raise InputError("--frames", f"must lie in 2..1000, got {args.frames}")
    rows = run_flicker(args.frames, args.size)
    _print_flicker(rows)
    if args.json is not None:
        _write_json(args.json, {"flicker": [r.as_json() for r in rows]})
    return 0


def _print_flicker(rows: list[Any]) -> None:
    print(
        f"flicker on a slow orbit of the distant courtyard ({rows[0].frames} frames): mean "
        "|change| of a pixel's colour frame to frame, of 255"
    )
    print(f"  {'method':<16}{'mip-maps':>9}{'none':>7}")
    for method in dict.fromkeys(r.method for r in rows):
        on, off = (
            next(r.flicker for r in rows if r.method == method and r.mipmaps == m)
            for m in (True, False)
        )
        print(f"  {method:<16}{on:9.2f}{off:7.2f}")


def _folder_of(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} {path}", f"the folder {parent} does not exist")


def _progress_bar(done: int, total: int, label: str = "") -> None:
    """A progress bar on stderr when it is a terminal (CI logs stay clean)."""
    if sys.stderr.isatty():
        bar = "#" * (30 * done // total)
        print(f"\r[{bar:<30}] {done}/{total} {label:<50.50}", end="", file=sys.stderr, flush=True)
        if done == total:
            print(file=sys.stderr)


def _bench_suite(args: Any) -> int:
    """`relief bench`: pre-warp, Table 1, the sweep; JSON, CSV and plots."""
    from relief_core.tools import plots
    from relief_core.tools.bench import bench_prewarp, bench_table1
    from relief_core.tools.sweep import COURTYARD, plan, run_flicker, run_sweep, write_csv

    for path, option in ((args.suite_json, "--json"), (args.csv, "--csv")):
        if path is not None:
            _folder_of(path, option)
    if args.plots is not None and not args.plots.is_dir():
        raise InputError(f"--plots {args.plots}", "is not a folder")
    quick = args.quick
    pre = bench_prewarp(256, 20 if quick else 100)
    print(
        f"pre-warp of one 256² face: {pre.ms:.3f} ms median (plain copy {pre.copy_ms:.3f} ms, "
        f"ratio {pre.ratio:.1f})"
    )
    t1, _ = bench_table1(COURTYARD, 5 if quick else 30, (256, 256) if quick else (512, 512))
    for r in t1:
        print(f"Table 1: {r.mode:<18} {r.method:<9} {r.fps:7.1f} fps ({r.ms:.2f} ms)")
    sweep_plan = plan(quick)
    rows, machine = run_sweep(sweep_plan, _progress_bar)
    flicker = run_flicker(6 if quick else 24)
    print(
        f"sweep: {len(rows)} configurations, {sweep_plan.views} views each, {machine['cpu']}, "
        f"{machine['gl_renderer']}"
    )
    print(
        f"  {'method':<15}{'mode':<11}{'size':>5}  {'ms':>7} {'pre-warp':>8} {'upload':>6} "
        f"{'gpu':>6} {'PSNR':>6} {'depth':>8} {'silh.':>6}  settings"
    )
    for r in rows:
        extra = ", ".join(f"{k}={v}" for k, v in r.settings.items())
        print(
            f"  {r.method:<15}{r.mode:<11}{r.size:>5}  {r.ms:7.2f} {r.prewarp_ms:8.2f} "
            f"{r.upload_ms:6.2f} {r.gpu_ms:6.2f} {r.psnr:6.1f} {r.depth_rmse:8.5f} "
            f"{100 * r.silhouette:5.2f}%  {extra}{'' if r.scene == 'courtyard' else r.scene}"
            + (f"{r.triangles} triangles" if r.triangles else "")
        )
    _print_flicker(flicker)
    if args.suite_json is not None:
        _write_json(
            args.suite_json,
            {
                "machine": machine,
                "table1": [r.as_json() for r in t1],
                "prewarp": {k: pre.as_json()[k] for k in ("size", "ms", "copy_ms", "ratio")},
                "sweep": [r.as_json() for r in rows],
                "flicker": [r.as_json() for r in flicker],
            },
        )
    if args.csv is not None:
        write_csv(args.csv, rows)
    if args.plots is not None:
        who = f"{machine['cpu']}, {machine['gl_renderer']}"
        plots.time_against_error(rows, args.plots / "time-vs-error.png", who)
        plots.time_against_size(rows, args.plots / "time-vs-size.png", who)
        print(f"plots: {args.plots / 'time-vs-error.png'}, {args.plots / 'time-vs-size.png'}")
    return 0


def _bench_table1(args: Any) -> int:
    from relief_core.scene_file import load_scene
    from relief_core.tools.bench import PAPER_TABLE1, TABLE1_ROWS, bench_table1

    scene = args.scene or paths.SCENES["courtyard"]
    load_scene(scene)  # bad input: one line before any GL work

    rows, gl = bench_table1(scene, args.runs, args.size, _progress_bar)
    w, h = args.size
    print(f"Table 1 ({scene}, {w}x{h}, median of {args.runs} rounds, {gl}):")
    print(f"  {'mode':<19}{'method':<10}{'fps':>7}{'ms':>8}  pre-warp  upload    draw  paper fps")
    by = {(r.mode, r.method): r for r in rows}
    for r in rows:
        paper_fps = PAPER_TABLE1.get((r.mode, r.method))
        print(
            f"  {r.mode:<19}{r.method:<10}{r.fps:7.1f}{r.ms:8.2f}{r.prewarp_ms:10.2f}"
            f"{r.upload_ms:8.2f}{r.draw_ms:8.2f}{'' if paper_fps is None else paper_fps:>11}"
        )
    ratios = {}
    for label, _, _ in TABLE1_ROWS:
        ours = by[(label, "offset")].fps / by[(label, "software")].fps
        ratios[label] = ours
        mode = label.split("+")[0]
        paper = PAPER_TABLE1[(mode, "offset")] / PAPER_TABLE1[(mode, "software")]
        print(f"  {label}: offset/software speed {ours:.2f}x (paper's {mode}: {paper:.2f}x)")
    if args.json is not None:
        _write_json(
            args.json,
            {
                "scene": str(scene),
                "size": [w, h],
                "gl_renderer": gl,
                "table1": [r.as_json() for r in rows],
                "ratios": ratios,
            },
        )
    return 0


def _write_json(path: Path, data: dict[str, object]) -> None:
    from relief_core.imageio import write_text

    write_text(path, json.dumps(data, indent=2) + "\n")


def cmd_screenshots(args: Any) -> int:
    import os

    # The references are llvmpipe's; softpipe silently changes pixels (FIELD-NOTES).
    os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")
    from relief_core.tools import screenshots as shots

    if args.pictures:
        from relief_core.tools.pictures import make_all

        for path in make_all(_progress_bar):
            print(f"wrote {path}")
        return 0
    if args.update:
        changed, total = shots.update(_progress_bar)
        print(f"{len(changed)} of {total} references changed in {shots.REFERENCE_DIR}")
        for name in changed:
            print(f"  {name}")
        return 0
    failures, tol, total = shots.check(_progress_bar)
    which = "strict" if tol == shots.STRICT else "loose (another GL renderer)"
    print(f"{total - len(failures)} of {total} screenshots match ({which} tolerance)")
    for name, why in failures:
        print(f"  {name}: {why}")
    if failures:
        print(f"pictures of the failures: {shots.FAILURE_DIR}")
    return 1 if failures else 0


def cmd_soak(args: Any) -> int:
    from relief_core.scene_file import load_scene
    from relief_core.tools.soak import run_soak

    if args.frames < 1:
        raise InputError("--frames", f"must be at least 1, got {args.frames}")
    if args.json is not None:
        _folder_of(args.json, "--json")
    scene = args.scene or DEFAULT_SCENE
    load_scene(scene)  # bad input: one line before any GL work

    r = run_soak(scene, args.frames, args.size, _progress_bar)
    print(
        f"soak {scene}: {r.frames} frames after a warm-up of {r.configurations} configurations; "
        f"resident {r.rss_after_warmup_mb:.0f} → {r.rss_end_mb:.0f} MiB "
        f"({100 * r.growth:+.1f} %); live GL objects {r.objects_after_warmup} → {r.objects_end}; "
        f"{r.nan_frames} frame(s) with NaN"
    )
    if args.json is not None:
        _write_json(args.json, r.as_json())
    for p in r.problems:
        print(f"relief soak: {p}", file=sys.stderr)
    return 1 if r.problems else 0


def cmd_view(args: Any) -> int:
    from relief_core.scene_file import check_camera, load_scene

    scene_path = args.scene or DEFAULT_SCENE
    load_scene(scene_path)  # bad scenes fail here, with one line, before a window opens
    if args.frames is not None and args.frames < 1:
        raise InputError("--frames", f"must be at least 1, got {args.frames}")
    if args.screenshot is not None:
        if args.frames is None:
            raise InputError("--screenshot", "needs --frames N (the frame to capture)")
        _check_output(args.screenshot, "--screenshot")
    if args.eye is not None and args.target is not None:
        check_camera(
            args.eye,
            args.target,
            args.up if args.up is not None else np.array([0, 0, 1.0]),
            lambda k, w: InputError(f"--{k}", w),
        )
    from viewer.app import run_viewer

    return run_viewer(scene_path, args)


if __name__ == "__main__":
    sys.exit(main())
