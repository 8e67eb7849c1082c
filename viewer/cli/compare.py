"""``relief compare``: one method against another (the mesh ground truth by default), in
one view or over a sphere of directions."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from relief_core.errors import InputError
from viewer.cli import arg_types, inputs, option_groups, outputs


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


def add_parser(sub: Any) -> None:
    from relief_core.render import registry
    from relief_core.render.shading import MODES

    c = sub.add_parser(
        "compare",
        help="measure one method against another (the ground truth) in one view",
        description="Render the same view with two methods and print colour RMSE and PSNR "
        "(over the union of coverage), depth RMSE (where both have surface), silhouette "
        "mismatch (symmetric difference over union) and the hole count; optionally write a "
        "heat map of the per-pixel difference.",
    )
    c.add_argument("scene", type=Path, help="scene file, or a model (baked, cached)")
    c.add_argument(
        "--method",
        choices=list(registry.names()),
        default=registry.default(),
        help=f"the method measured (default {registry.default()})",
    )
    c.add_argument(
        "--vs",
        choices=list(registry.names()),
        default=registry.truth(),
        help=f"the reference (default {registry.truth()}, the polygon ground truth)",
    )
    c.add_argument(
        "--mode",
        choices=list(MODES),
        default="color",
        help="shading mode (default color: geometry and resampling alone)",
    )
    option_groups.size_option(c, (512, 512), "image size")
    option_groups.view_options(c)
    option_groups.samples_option(c)
    option_groups.shading_options(c)
    option_groups.method_options(c)
    option_groups.model_options(c)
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
        type=arg_types.sphere_count,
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
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.out is not None:
        outputs.check_output(args.out, "--out")
    if args.json is not None:
        outputs.folder_of(args.json, "--json")
    if args.sphere is not None:
        return _sphere(args)
    if args.elevations is not None:
        raise InputError("--elevations", "needs --sphere N")
    return _one_view(args)


class _Frames:
    """The scene drawn by any method, each frame's colour and eye depth."""

    def __init__(self, args: argparse.Namespace, scene: Any, size: tuple[int, int]) -> None:
        from relief_core.camera import default_light
        from relief_core.render import OffscreenTarget, Renderer, create_context

        self.args, self.scene = args, scene
        ctx = create_context()
        self.renderer = Renderer(ctx)
        self.renderer.set_scene(scene)
        self.target = OffscreenTarget(ctx, *size, args.samples or 1)
        self.light = default_light(scene)

    def __call__(self, camera: Any, method: str) -> tuple[np.ndarray, np.ndarray]:
        from relief_core.render import RenderSettings, render_frame

        s = RenderSettings(
            mode=self.args.mode, method=method, **option_groups.shading_settings(self.args)
        )
        f = render_frame(self.renderer, self.target, camera, self.light, s, self.scene.background)
        assert f.eye_depth is not None
        return f.color, f.eye_depth


def _one_view(args: argparse.Namespace) -> int:
    from relief_core.imageio import write_image
    from relief_core.metrics import compare, heatmap

    scene, camera = inputs.scene_and_camera(args)
    frames = _Frames(args, scene, (camera.width, camera.height))
    (ca, da), (cb, db) = (frames(camera, m) for m in (args.method, args.vs))
    result = compare(ca, da, cb, db)
    print(
        f"{args.method} vs {args.vs} ({args.mode}, {camera.width}x{camera.height}): {result.line()}"
    )
    if args.out is not None:
        write_image(args.out, heatmap(ca, da, cb, db))
    if args.json is not None:
        outputs.write_json(
            args.json, {"method": args.method, "vs": args.vs, "mode": args.mode, **result.as_json()}
        )
    return 0


def _sphere(args: argparse.Namespace) -> int:
    """The method against the reference from N directions."""
    from relief_core.imageio import write_image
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
    scene = load_scene(inputs.scene_file(args))
    elevations = DEFAULT_ELEVATIONS if args.elevations is None else args.elevations
    directions = sphere_directions(args.sphere, elevations)
    frames = _Frames(args, scene, args.size)
    result = measure_sphere(
        scene, directions, args.size, frames, [args.method], args.vs, outputs.Progress("views")
    )[args.method]
    w, h = args.size
    print(
        f"{args.method} vs {args.vs} ({args.mode}, {w}x{h}) from {len(directions)} directions; "
        f"% of the pixels either covers:"
    )
    print("\n".join(result.table()))
    if args.out is not None:
        write_image(args.out, contact_sheet(result))
    if args.json is not None:
        outputs.write_json(
            args.json,
            {
                "method": args.method,
                "vs": args.vs,
                "mode": args.mode,
                "size": [w, h],
                "elevations": list(elevations),
                "summary": result.summary(),
                "views": [v.as_json() for v in result.views],
            },
        )
    return 0
