"""Keeping a face's pre-warp across frames (warp_reuse): the bound on how far its samples
move, checked against the printed equations on a dense grid, and the renderer's use of it
— a kept warp must never change the picture where the eye has not moved, must be dropped
whenever anything that shapes the warp changes, and must stay within its tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import BLACK, LIGHT, bumpy_depth, cam, make_relief, smooth_relief
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.camera import make_camera
from relief_core.prewarp import face_warp, prewarp_st
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec, Scene
from relief_core.scene_file import load_scene
from relief_core.tools.paths import DEFAULT_SCENE
from relief_core.warp_reuse import canvas_motion

RELIEF = make_relief(bumpy_depth(32, 24))


def _brute_motion(relief, a, b, depths: int = 1601) -> float:
    """The largest move along either canvas axis of any point of the slab, from the printed
    equations 1–2 (prewarp_st) on a dense grid of (s, t, d): the truth ``canvas_motion``
    must reach."""
    e = relief.extent
    w, h = relief.size
    x = np.linspace(e.x0, e.x1, 33)
    y = np.linspace(e.y0, e.y1, 33)
    d = np.linspace(e.d0, e.d1, depths)
    X, Y, D = np.meshgrid(x, y, d, indexing="ij")
    s, t = (X + 0.5) / w, 1.0 - (Y + 0.5) / h

    def canvas(fw):
        u, v = prewarp_st(fw.coeffs, s, t, D)
        return (u * w - 0.5) / fw.canvas.pitch, (h * (1.0 - v) - 0.5) / fw.canvas.pitch

    (xa, ya), (xb, yb) = canvas(a), canvas(b)
    return float(max(np.abs(xb - xa).max(), np.abs(yb - ya).max()))


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(*[st.floats(-2.5, 2.5)] * 2),
    st.floats(0.4, 4.0),
    st.tuples(*[st.floats(-0.2, 0.2)] * 3),
)
def test_canvas_motion_is_the_largest_move_of_any_point(xy, z, step) -> None:
    eye = np.array([xy[0], xy[1], z])
    a, b = face_warp(RELIEF, eye), face_warp(RELIEF, eye + np.array(step))
    if a is None or b is None:
        return
    motion = canvas_motion(a, b, RELIEF.extent)
    truth = _brute_motion(RELIEF, a, b)
    assert motion >= truth - 1e-9 * max(1.0, truth)  # a bound: nothing moves further
    assert motion <= truth * (1 + 1e-4) + 1e-9  # and a tight one


def test_canvas_motion_finds_a_largest_move_between_the_depth_ends() -> None:
    # A pair of eyes for which the two ratios' difference peaks inside the depth range
    # (found by a search): the slab's ends alone would miss a sixth of the move.
    a = face_warp(RELIEF, np.array([1.28, -1.83, 0.335]))
    b = face_warp(RELIEF, np.array([0.914, -1.29, 0.0724]))
    assert a is not None and b is not None
    truth = _brute_motion(RELIEF, a, b)
    assert truth > 1.1 * _brute_motion(RELIEF, a, b, depths=2)
    assert canvas_motion(a, b, RELIEF.extent) == pytest.approx(truth, rel=1e-4)


def test_an_unmoved_eye_moves_nothing_and_a_dropped_sample_moves_infinitely() -> None:
    eye = np.array([0.4, -0.3, 1.5])
    a, b = face_warp(RELIEF, eye), face_warp(RELIEF, eye.copy())
    assert a is not None and b is not None
    assert canvas_motion(a, b, RELIEF.extent) == 0.0
    # A grid of another pitch is another canvas: never compared.
    coarse = face_warp(RELIEF, eye, grid=2.0)
    assert coarse is not None and math.isinf(canvas_motion(a, coarse, RELIEF.extent))


def _renderer(ctx, scene: Scene) -> Renderer:
    r = Renderer(ctx)
    r.set_scene(scene)
    return r


def _frame(r: Renderer, target, camera, **kw):
    return render_frame(r, target, camera, LIGHT, RenderSettings(**kw), BLACK)


@pytest.mark.parametrize("method", ["offset", "software"])
def test_a_still_eye_keeps_every_warp_and_changes_no_pixel(gl_ctx, method) -> None:
    scene = load_scene(DEFAULT_SCENE)
    camera = make_camera(scene.camera, 200, 150)
    fresh, kept = _renderer(gl_ctx, scene), _renderer(gl_ctx, scene)
    target = OffscreenTarget(gl_ctx, 200, 150)
    try:
        truth = _frame(fresh, target, camera, mode="normal", method=method)
        first = _frame(kept, target, camera, mode="normal", method=method, reuse_texels=0.0)
        assert first.stats.kept == 0
        again = _frame(kept, target, camera, mode="normal", method=method, reuse_texels=0.0)
        assert again.stats.kept == again.stats.faces > 0
        assert again.stats.canvas_texels == 0  # nothing was warped
        assert np.array_equal(again.color, truth.color)
        assert np.array_equal(again.eye_depth, truth.eye_depth)
    finally:
        target.release()
        fresh.release()
        kept.release()


def test_turning_on_the_spot_rewarps_what_the_view_newly_needs(gl_ctx) -> None:
    # Close to the wall, looking at its left end, then at its right end: the eye has not
    # moved, but the view needs another part of the wall's canvas than the kept warp holds.
    scene = Scene(reliefs=load_scene(DEFAULT_SCENE).reliefs)  # the brick wall alone
    fresh, kept = _renderer(gl_ctx, scene), _renderer(gl_ctx, scene)
    target = OffscreenTarget(gl_ctx, 200, 150)
    eye, up = np.array([0.0, 0.7, 0.6]), np.array([0.0, 0.0, 1.0])
    try:
        counts = []
        for x in (-0.5, -0.4999, 0.45, 0.5, -0.5):
            turned = make_camera(CameraSpec(eye, np.array([x, 1.2, 0.6]), up, 40.0), 200, 150)
            a = _frame(fresh, target, turned, mode="normal")
            b = _frame(kept, target, turned, mode="normal", reuse_texels=0.0)
            assert np.array_equal(a.color, b.color)
            assert np.array_equal(a.eye_depth, b.eye_depth)
            counts.append((b.stats.kept, b.stats.faces))
        assert counts[1] == (1, 1)  # a small turn: still within the kept cut of the wall
        assert counts[2] == (0, 1)  # the other end of the wall: re-warped
    finally:
        target.release()
        fresh.release()
        kept.release()


@pytest.mark.parametrize(
    "change",
    [
        {"method": "software"},
        {"mode": "color", "method": "software"},
        {"join_threshold": 0.02},
        {"depth_scale": 0.6},
        {"rescue": False},
        {"depth_tables": True},
        {"offset_storage": "f16"},
        {"lod": True},
    ],
)
def test_a_kept_warp_is_dropped_when_what_shapes_it_changes(gl_ctx, change) -> None:
    scene = load_scene(DEFAULT_SCENE)
    # Far enough that levels of detail coarsen the faces.
    spec = CameraSpec(scene.camera.eye * 4.0, scene.camera.target, scene.camera.up, 12.0)
    camera = make_camera(spec, 160, 120)
    r, fresh = _renderer(gl_ctx, scene), _renderer(gl_ctx, scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    try:
        _frame(r, target, camera, mode="normal", reuse_texels=0.0)
        changed = {"mode": "normal", **change}
        b = _frame(r, target, camera, **changed, reuse_texels=0.0)
        a = _frame(fresh, target, camera, **changed)
        # (Levels of detail change only the faces small enough to be coarsened.)
        assert b.stats.faces > 0
        assert b.stats.kept < b.stats.faces if "lod" in change else b.stats.kept == 0
        assert np.array_equal(a.color, b.color)
        # And back: the textures now hold the changed warp, which serves the old settings
        # no better.
        c = _frame(r, target, camera, mode="normal", reuse_texels=0.0)
        d = _frame(fresh, target, camera, mode="normal")
        assert c.stats.kept < c.stats.faces if "lod" in change else c.stats.kept == 0
        assert np.array_equal(c.color, d.color)
    finally:
        target.release()
        r.release()
        fresh.release()


def test_a_moving_eye_keeps_a_warp_only_within_the_tolerance(gl_ctx) -> None:
    rel = smooth_relief(64)  # (smooth colour: a late map shows as small changes of it)
    scene = Scene(reliefs=[rel])
    r, fresh = _renderer(gl_ctx, scene), _renderer(gl_ctx, scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    try:
        start = np.array([1.2, -2.6, 2.2])
        _frame(r, target, cam(start), mode="color", reuse_texels=0.5)
        kept_frames = 0
        for k in range(1, 30):
            eye = start + np.array([0.02 * k, 0.0, 0.0])  # a slow drift
            ra = face_warp(rel, eye)
            kept_warp = r._reliefs[0].kept
            assert ra is not None and kept_warp is not None
            moved = canvas_motion(kept_warp.fw, ra, rel.extent)
            b = _frame(r, target, cam(eye), mode="color", reuse_texels=0.5)
            a = _frame(fresh, target, cam(eye), mode="color")
            if b.stats.kept:
                kept_frames += 1
                assert moved <= 0.5
                # Late by at most half a texel: the colour a little off, nowhere far off.
                change = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)
                assert change.mean() < 0.5  # (of 255)
                assert (change > 8).mean() < 0.002  # a few pixels of the quad's edge
            else:
                assert np.array_equal(a.color, b.color)  # re-warped: exactly a fresh frame
        # The drift (0.05 texel a frame) is slow enough that a kept warp serves most frames,
        # and the bound makes the face re-warp as it accumulates (every tenth frame).
        assert 20 <= kept_frames <= 27
    finally:
        target.release()
        r.release()
        fresh.release()
