"""What the commands share: the parser that makes a usage error one line, the argument
types (with their range checks), the option groups several commands take, and the small
output helpers (JSON, a progress bar, output paths checked before any work)."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from relief_core.errors import InputError

MAX_SIZE = 8192
VECTOR_OPTIONS = ("--eye", "--target", "--up")


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        m = re.match(r"argument ([^:]+): (.*)", message)
        if m:  # "argument --size: ..." → "--size: ..."
            raise InputError(m.group(1).split("/")[-1], m.group(2))
        raise InputError(self.prog, message)


def join_negative_vectors(argv: list[str]) -> list[str]:
    """Let ``--eye -1,2,3`` work: argparse would take -1,2,3 for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in VECTOR_OPTIONS and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


# --- argument types --------------------------------------------------------------------------


def ranged(
    kind: type[int] | type[float], lo: float, hi: float, *, open_ends: bool = False
) -> Callable[[str], Any]:
    """An argument type: a whole number (``int``) or a number (``float``) in [lo, hi]
    (strictly between them with ``open_ends``; ``math.inf`` for no upper bound)."""
    what = "a whole number" if kind is int else "a number"
    if open_ends:
        where = f"strictly between {lo:g} and {hi:g}"
    elif hi == math.inf:
        where = f">= {lo:g}"
    else:
        where = f"in {lo:g}..{hi:g}" if kind is int else f"in [{lo:g}, {hi:g}]"

    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        inside = lo < v < hi if open_ends else lo <= v <= hi
        if not inside:
            raise argparse.ArgumentTypeError(f"must be {where}, got {text!r}")
        return v

    parse.__name__ = f"{kind.__name__} {where}"  # argparse names the type in some errors
    return parse


def vec3(text: str) -> np.ndarray:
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


def size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 512x512, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"each side must lie in 1..{MAX_SIZE}, got {text!r}")
    return w, h


def samples(text: str) -> int:
    from relief_core.render.offscreen import MAX_SAMPLES

    v = ranged(int, 1, 16)(text)
    if v not in (1, 2, 4, 8, 16) or v > MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"expected 1, 2, 4, 8 or 16, got {text!r}")
    return int(v)


def layers(text: str) -> int | None:
    """``auto`` (None) or a whole number of layers per face."""
    from relief_core.scene import MAX_LAYERS

    if text.strip().lower() == "auto":
        return None
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected auto or a whole number, got {text!r}") from None
    if not 1 <= v <= MAX_LAYERS:
        raise argparse.ArgumentTypeError(f"must be auto or in 1..{MAX_LAYERS}, got {text!r}")
    return v


def reuse(text: str) -> float | str:
    """``off``, or how far (pixels) a face's points may be drawn from where a fresh warp
    would draw them before it re-warps."""
    if text.strip().lower() == "off":
        return "off"
    return ranged(float, 0.0, 64.0)(text)


fov = ranged(float, 0.0, 180.0, open_ends=True)
runs = ranged(int, 1, 1_000_000)
frames = ranged(int, 1, 100_000_000)


# --- option groups ---------------------------------------------------------------------------


def view_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--eye", type=vec3, metavar="X,Y,Z", help="eye position (default: scene's)")
    p.add_argument("--target", type=vec3, metavar="X,Y,Z", help="look-at point")
    p.add_argument("--up", type=vec3, metavar="X,Y,Z", help="up vector")
    p.add_argument("--fov", type=fov, metavar="DEG", help="vertical field of view in degrees")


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
        "--no-rescue",
        action="store_true",
        help="objects: do not draw what the first pass of the warp loses (folds, squeezed "
        "samples) into the holes it leaves (for comparison: silhouettes open up)",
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
        help="level of detail: pre-warp a face that is small on screen from a coarser level of "
        "its pyramid (cheaper far away, but thin parts and contours suffer: docs/speed.md)",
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


def scene_file(args: argparse.Namespace) -> Path:
    """The scene file that SCENE names: itself, or for a model file the cached bake's
    scene (baked first when the cache has none, with a progress bar)."""
    from relief_core.model_scene import is_model, model_scene

    path = args.scene
    if not is_model(path):
        return path
    if not path.is_file():
        raise InputError(str(path), "no such model file")
    options = bake_options_of(args, path)
    return model_scene(path, options, not args.no_cache, Progress(f"baking {path.name}"))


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
    ):
        if getattr(args, arg, None) is not None:
            out[key] = getattr(args, arg)
    for flag, key, value in (
        ("whole_canvas", "view_limited", False),
        ("adaptive_grid", "adaptive_grid", True),
        ("no_rescue", "rescue", False),
        ("lod", "lod", True),
        ("span_rule", "span_rule", True),
        ("no_mipmaps", "mipmaps", False),
    ):
        if getattr(args, flag, False):
            out[key] = value
    return out


# --- inputs and outputs ----------------------------------------------------------------------


def print_model_warnings() -> None:
    """Print every ModelWarning (an unreadable image, an ignored extension) as one line
    on stderr: the command line, and a process it starts."""
    from relief_core.models import ModelWarning

    show = warnings.showwarning

    def one_line(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, ModelWarning):
            print(f"relief: warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    warnings.simplefilter("always", ModelWarning)
    warnings.showwarning = one_line


def camera_error(key: str, what: str) -> InputError:
    return InputError(f"--{key}", what)


def scene_and_camera(args: argparse.Namespace) -> tuple[Any, Any]:
    """The scene, and the camera its [camera] (or the default) gives with the --eye,
    --target, --up and --fov that were given, at --size."""
    from relief_core.camera import default_camera_spec, make_camera
    from relief_core.scene import CameraSpec
    from relief_core.scene_file import check_camera, load_scene

    scene = load_scene(scene_file(args))
    spec = default_camera_spec(scene)
    spec = CameraSpec(
        eye=spec.eye if args.eye is None else args.eye,
        target=spec.target if args.target is None else args.target,
        up=spec.up if args.up is None else args.up,
        fov=spec.fov if args.fov is None else args.fov,
    )
    check_camera(spec.eye, spec.target, spec.up, camera_error)
    return scene, make_camera(spec, *args.size)


def folder_of(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} {path}", f"the folder {parent} does not exist")


def check_output(path: Path, option: str) -> None:
    """An image output: not a folder, in a folder that exists, a suffix OIIO can write."""
    import OpenImageIO as oiio

    if path.is_dir():
        raise InputError(f"{option} {path}", "is a folder, not a file")
    folder_of(path, option)
    if oiio.ImageOutput.create(str(path)) is None:
        oiio.geterror()  # consumed: OIIO would print it again at exit
        raise InputError(f"{option} {path}", f"cannot write images with suffix {path.suffix!r}")


def write_json(path: Path, data: dict[str, object]) -> None:
    from relief_core.imageio import write_text

    write_text(path, json.dumps(data, indent=2) + "\n")


class Progress:
    """A tqdm bar on stderr fed by the tools' ``(done, total[, label])`` callbacks; quiet
    when stderr is not a terminal (CI logs stay clean)."""

    def __init__(self, what: str = "") -> None:
        self.what = what
        self._bar: Any = None

    def __call__(self, done: int, total: int, label: str = "") -> None:
        from tqdm import tqdm

        if self._bar is None or self._bar.total != total:
            self.close()
            self._bar = tqdm(
                total=total,
                desc=self.what,
                file=sys.stderr,
                disable=not sys.stderr.isatty(),
                leave=False,
                dynamic_ncols=True,
            )
        self._bar.update(done - self._bar.n)
        if label:
            self._bar.set_postfix_str(label[:40], refresh=False)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def sphere_count(text: str) -> int:
    """Directions of a view sphere: at least the view cube's 26, which come first."""
    from relief_core.tools.viewsphere import CUBE_DIRECTIONS

    v = ranged(int, 1, 1000)(text)
    if v < CUBE_DIRECTIONS:
        raise argparse.ArgumentTypeError(
            f"must lie in {CUBE_DIRECTIONS}..1000 (the view cube's directions come first), "
            f"got {text!r}"
        )
    return int(v)


def mode_and_method_help() -> tuple[str, str]:
    """The modes' and methods' one-line descriptions, for --help."""
    from relief_core.render import registry
    from relief_core.render.shading import MODE_HELP

    return (
        "; ".join(f"{k}: {v}" for k, v in MODE_HELP.items()),
        "; ".join(f"{k}: {v}" for k, v in registry.method_help().items()),
    )
