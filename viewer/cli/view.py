"""``relief view``: the interactive window on a scene (the bundled one by default)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from relief_core.errors import InputError
from viewer.cli import arg_types, inputs, option_groups, outputs
from viewer.options import REUSE_PIXELS, ViewerOptions


def add_parser(sub: Any) -> None:
    from relief_core.render import registry
    from relief_core.render.shading import MODES

    v = sub.add_parser(
        "view",
        help="open the interactive viewer window",
        description="Fly around a scene in a window and switch shading modes and methods. "
        "Keys: W/A/S/D/Q/E fly (Shift faster), right-drag look, left-drag orbit, wheel zoom, "
        "middle-drag pan, F fly/orbit, R reset, Tab panel, F12 screenshot, Ctrl+Q quit. "
        "Drop a scene file or a model on the window to open it.",
    )
    v.add_argument(
        "scene",
        type=Path,
        nargs="?",
        default=None,
        help="scene file (default: the bundled default scene, in the repository's assets/), "
        "or a model (OBJ, glTF/GLB, PLY, STL): baked (cached) and shown on a floor",
    )
    option_groups.size_option(v, (1280, 800), "window size")
    v.add_argument("--mode", choices=list(MODES), help="starting shading mode")
    v.add_argument("--method", choices=list(registry.names()), help="starting method")
    option_groups.shading_options(v)
    option_groups.samples_option(v)
    option_groups.method_options(v)
    option_groups.model_options(v)
    v.add_argument("--eye", type=arg_types.vec3, metavar="X,Y,Z", help="starting eye position")
    v.add_argument("--target", type=arg_types.vec3, metavar="X,Y,Z", help="starting look-at point")
    v.add_argument("--up", type=arg_types.vec3, metavar="X,Y,Z", help="up vector")
    v.add_argument("--fov", type=arg_types.fov, metavar="DEG", help="vertical field of view")
    v.add_argument(
        "--reuse",
        type=arg_types.reuse,
        metavar="PIXELS|off",
        help="keep a face's offset map from frame to frame while none of its points would be "
        f"drawn more than PIXELS pixels from where a fresh warp would draw it (default "
        f"{REUSE_PIXELS:g}: while the eye is still, which changes nothing in the picture); "
        "off: re-warp every face every frame",
    )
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
        type=arg_types.frames,
        metavar="N",
        help="render N frames, then exit (with --screenshot: write it first)",
    )
    v.add_argument(
        "--screenshot",
        type=Path,
        metavar="FILE",
        help="with --frames: write the window's last frame to FILE",
    )
    v.set_defaults(func=run)


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """RenderSettings fields given: the shading and method options, and --reuse."""
    out = option_groups.shading_settings(args)
    if args.reuse is not None:
        out["reuse_pixels"] = None if args.reuse == "off" else args.reuse
    return out


def options(args: argparse.Namespace) -> ViewerOptions:
    return ViewerOptions(
        size=args.size,
        mode=args.mode,
        method=args.method,
        settings=_settings(args),
        samples=args.samples or 1,
        eye=args.eye,
        target=args.target,
        up=args.up,
        fov=args.fov,
        show_panel=not args.hide_panel,
        vsync=not args.no_vsync,
        screenshot_dir=args.screenshot_dir or Path("screenshots"),
        frames=args.frames,
        screenshot=args.screenshot,
    )


def _scene_before_the_window(args: argparse.Namespace) -> Path:
    """SCENE, or a model's cached scene; a model not in the cache is baked in a process of
    its own, before the window opens: Mesa cannot make a window's GLX context current in a
    process that has made (and released) a headless EGL one (X_GLXMakeCurrent: BadAccess)."""
    import multiprocessing

    from relief_core.model_scene import cached_scene, is_model

    if not is_model(args.scene) or not args.scene.is_file():
        return inputs.scene_file(args)  # a scene file, or one line for a missing model
    if not args.no_cache:
        cached = cached_scene(args.scene, option_groups.bake_options_of(args, args.scene))
        if cached is not None:
            return cached
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(_bake_in_a_child, (args,))


def _bake_in_a_child(args: argparse.Namespace) -> Path:
    inputs.print_model_warnings()
    return inputs.scene_file(args)


def run(args: argparse.Namespace) -> int:
    from relief_core.scene_file import check_camera, load_scene
    from relief_core.tools import paths

    if args.scene is None:
        args.scene = paths.DEFAULT_SCENE
        if not args.scene.is_file():
            raise InputError("relief view", paths.missing_assets_hint())
    scene_path = _scene_before_the_window(args)
    load_scene(scene_path)  # bad scenes fail here, with one line, before a window opens
    if args.screenshot is not None:
        if args.frames is None:
            raise InputError("--screenshot", "needs --frames N (the frame to capture)")
        outputs.check_output(args.screenshot, "--screenshot")
    if args.eye is not None and args.target is not None:
        up = args.up if args.up is not None else np.array([0, 0, 1.0])
        check_camera(args.eye, args.target, up, inputs.camera_error)
    from viewer.app import run_viewer

    return run_viewer(scene_path, options(args))
