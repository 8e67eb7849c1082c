"""``relief render``: one frame, headless (EGL), to an image file; per-stage timings."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from relief_core.errors import InputError
from viewer.cli import arg_types, inputs, option_groups, outputs


def add_parser(sub: Any) -> None:
    from relief_core.render import registry
    from relief_core.render.shading import MODES

    modes, methods = option_groups.mode_and_method_help()
    r = sub.add_parser(
        "render",
        help="render one frame headless (EGL) to an image file",
        description="Render one frame without a window and print per-stage timings (the "
        "medians of three warm frames after the first, which loads kernels and shaders).",
    )
    r.add_argument(
        "scene",
        type=Path,
        help="scene file (TOML, see docs/design.md), or a model (OBJ, glTF/GLB, PLY, STL): "
        "baked (cached) and shown on a floor",
    )
    r.add_argument("--out", type=Path, required=True, help="output image (PNG, EXR, TIFF, ...)")
    option_groups.size_option(r, (512, 512), "image size")
    r.add_argument(
        "--mode",
        choices=list(MODES),
        default="gouraud",
        help=f"shading mode (default gouraud). {modes}",
    )
    r.add_argument(
        "--method",
        choices=list(registry.names()),
        default=registry.default(),
        help=f"rendering method (default {registry.default()}). {methods}",
    )
    option_groups.view_options(r)
    option_groups.samples_option(r)
    option_groups.shading_options(r)
    option_groups.method_options(r)
    option_groups.model_options(r)
    r.add_argument(
        "--depth-out",
        type=Path,
        metavar="FILE.exr",
        help="also write eye-space depth (float32 EXR, +inf where empty)",
    )
    r.add_argument(
        "--threshold",
        type=arg_types.ranged(float, 0.0, float("inf")),
        metavar="DEPTH",
        help="join neighbours only when |Δd| is at most this (default: each relief's)",
    )
    r.add_argument(
        "--tables",
        action="store_true",
        help="use the paper's quantised-depth tables (exact for 8-bit depth)",
    )
    r.set_defaults(func=run)


WARM = 3  # frames timed after the first


def run(args: argparse.Namespace) -> int:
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

    outputs.check_output(args.out, "--out")
    if args.depth_out is not None:
        outputs.check_output(args.depth_out, "--depth-out")
        if args.depth_out.suffix.lower() != ".exr":
            raise InputError(f"--depth-out {args.depth_out}", "must be an .exr file (float32)")
    scene, camera = inputs.scene_and_camera(args)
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
        **option_groups.shading_settings(args),
    )
    light = default_light(scene)
    # The first frame loads the compiled kernels and compiles shaders, and the next still
    # touches new memory: the figures are the medians of the WARM frames after it.
    t0 = time.perf_counter()
    with outputs.slow_first_frame("relief render"):
        render_frame(renderer, target, camera, light, settings, scene.background, want_depth=False)
    first_ms = (time.perf_counter() - t0) * 1e3
    frames = [
        render_frame(
            renderer,
            target,
            camera,
            light,
            settings,
            scene.background,
            want_depth=k == WARM - 1 and args.depth_out is not None,
        )
        for k in range(WARM)
    ]
    frame = frames[-1]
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

    def ms(key: str) -> float:
        return float(np.median([getattr(f.stats, key) for f in frames]))

    # (Faces of an object that nearer surface hides, and the queries that found it.)
    occluded = f", {s.occluded} hidden ({ms('occlusion_ms'):.2f} ms)" if s.occluded else ""
    # (An object's reliefs that no plane holds: drawn as their height fields' meshes.)
    meshed = f", {s.meshed} as height-field meshes" if s.meshed else ""
    print(
        f"{args.out}: {width}x{height} {args.mode}/{args.method}, {s.faces} face(s) drawn{meshed}, "
        f"{s.culled} culled{occluded}; views {ms('setup_ms'):.2f} ms, "
        f"pre-warp {ms('prewarp_ms'):.2f} ms, "
        f"upload {ms('upload_ms'):.2f} ms, prepare {ms('prepare_ms'):.2f} ms, "
        f"draw {ms('draw_ms'):.2f} ms, "
        f"read {float(np.median([f.read_ms for f in frames])):.2f} ms, write {write_ms:.1f} ms "
        f"(medians of {WARM} warm frames; the first, with kernel loading and shader compiles, "
        f"{first_ms:.0f} ms) [{ctx.info['GL_RENDERER']}]"
    )
    return 0
