"""Pre-warping only what the view needs: the canvas cut to the view frustum's footprint on
each face's plane, and only the source lines that can land on it. It must never change a
pixel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import BLACK, cam, draw, make_relief

from relief_core.camera import make_camera
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec, Light
from relief_core.scene_file import load_scene
from relief_core.tools.paths import DEFAULT_SCENE

LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))


def _path(n: int = 10):
    """Low over the floor, grazing the wall, then in among the objects and into a box."""
    cams = []
    for i in range(n):
        f = i / (n - 1)
        eye = np.array([2.5 - 3.2 * f, -2.5 + 3.4 * f, 0.12 + 1.2 * math.sin(3 * f)])
        target = eye + np.array([-0.3 + 0.5 * f, 1.0, -0.25])
        cams.append(make_camera(CameraSpec(eye, target, np.array([0.0, 0.0, 1.0]), 60.0), 160, 120))
    return cams


@pytest.mark.parametrize("method", ["offset", "software", "offset-gpu"])
def test_cutting_to_the_view_changes_no_pixel(gl_ctx, method) -> None:
    scene = load_scene(DEFAULT_SCENE)
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    whole = cut = 0
    for camera in _path():
        frames = [
            render_frame(
                r,
                target,
                camera,
                LIGHT,
                RenderSettings(mode="normal", method=method, view_limited=v),
                scene.background,
            )
            for v in (False, True)
        ]
        a, b = frames
        assert np.array_equal(a.color, b.color)
        assert np.array_equal(np.isfinite(a.eye_depth), np.isfinite(b.eye_depth))
        whole += a.stats.canvas_texels
        cut += b.stats.canvas_texels
    assert cut < 0.9 * whole  # and the path does look past some of the canvases
    target.release()
    r.release()


def test_a_close_up_prewarps_in_proportion_to_what_it_sees(gl_ctx, tmp_path) -> None:
    from relief_core.tools.bench import close_up_wall

    scene, camera = close_up_wall(tmp_path, 512)
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    target = OffscreenTarget(gl_ctx, camera.width, camera.height)
    a = render_frame(r, target, camera, LIGHT, RenderSettings(view_limited=False), scene.background)
    b = render_frame(r, target, camera, LIGHT, RenderSettings(view_limited=True), scene.background)
    assert np.array_equal(a.color, b.color)
    assert b.stats.canvas_texels < 0.25 * a.stats.canvas_texels
    target.release()
    r.release()


def test_the_adaptive_grid_lowers_the_error_of_a_close_up(gl_ctx, tmp_path) -> None:
    """Twice as fine a canvas where a texel covers two pixels or more: closer to the mesh
    (measured at 512²: 49.5 → 50.6 dB, depth RMSE 0.0022 → 0.0019)."""
    from relief_core.metrics import compare
    from relief_core.tools.bench import close_up_wall

    scene, camera = close_up_wall(tmp_path, 256)
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    target = OffscreenTarget(gl_ctx, camera.width, camera.height)

    def frame(**kw):
        return render_frame(
            r, target, camera, LIGHT, RenderSettings(mode="color", **kw), scene.background
        )

    truth = frame(method="mesh")
    for method in ("offset", "software"):
        fixed, adaptive = frame(method=method), frame(method=method, adaptive_grid=True)
        assert adaptive.stats.canvas_texels > 3 * fixed.stats.canvas_texels  # ½-texel grid
        a = compare(fixed.color, fixed.eye_depth, truth.color, truth.eye_depth)
        b = compare(adaptive.color, adaptive.eye_depth, truth.color, truth.eye_depth)
        assert b.psnr > a.psnr + 0.5 and b.depth_rmse < a.depth_rmse
    target.release()
    r.release()


def test_the_fine_grid_keeps_zero_depth_plain_texture_mapping(gl_ctx) -> None:
    """On a ½ grid the canvas cells' edges still fall on the quad's edges: no rim of extra
    coverage (a quarter texel wide before the fix), the interior exact."""

    from relief_core.reference import render_plain_quad

    relief = make_relief(np.zeros((48, 64)))
    for eye in [(0.4, -2.2, 1.6), (-1.5, 0.8, 0.6)]:
        camera = cam(eye)
        # (Unfiltered, as the plain quad reads: test_render has the mip-mapped comparison.)
        frame = draw(gl_ctx, [relief], camera, method="offset", adaptive_grid=True, mipmaps=False)
        assert frame.stats.canvas_texels > 3 * 50 * 66  # the ½ grid is in use
        target = OffscreenTarget(gl_ctx, camera.width, camera.height)
        target.begin(BLACK)
        render_plain_quad(gl_ctx, relief, camera, 0.01, 100.0)
        ref = target.read_color()
        target.release()
        assert np.abs(frame.color.astype(int) - ref.astype(int)).max() <= 1
