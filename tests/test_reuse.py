"""Keeping a face's pre-warp across frames (warp_reuse): the bound on how far its samples
move, checked against the printed equations on a dense grid, and the renderer's use of it
— a kept warp must never change the picture where the eye has not moved, must be dropped
whenever anything that shapes the warp changes, and must stay within its tolerance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers import BLACK, LIGHT, bumpy_depth, cam, make_relief, smooth_relief
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.camera import make_camera
from relief_core.prewarp import face_warp, padded_positions, prewarp_st
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec, Scene
from relief_core.scene_file import load_scene
from relief_core.tools.paths import DEFAULT_SCENE
from relief_core.warp_reuse import canvas_motion, nearest_distance, screen_motion

RELIEF = make_relief(bumpy_depth(32, 24))


SLACK = 0.5 / 255.0  # (the quantised-depth tables' half level, which the bound allows for)


def _moves(relief, a, b, x, y, d) -> float:
    """The largest move along either canvas axis of points (x, y, d) from warp a to warp b,
    by the printed equations 1–2 (prewarp_st)."""
    w, h = relief.size
    s, t = (x + 0.5) / w, 1.0 - (y + 0.5) / h

    def canvas(fw):
        u, v = prewarp_st(fw.coeffs, s, t, d)
        return (u * w - 0.5) / fw.canvas.pitch, (h * (1.0 - v) - 0.5) / fw.canvas.pitch

    (xa, ya), (xb, yb) = canvas(a), canvas(b)
    return float(max(np.abs(xb - xa).max(), np.abs(yb - ya).max()))


def _slab_motion(relief, a, b, depths: int = 1601) -> float:
    """The truth for the slab: a dense grid of its rectangle (widened by the half texel a
    contour sample may stand off its column) and its depth range (widened by SLACK)."""
    e = relief.extent
    x = np.linspace(e.x0 - 0.5, e.x1 + 0.5, 33)
    y = np.linspace(e.y0 - 0.5, e.y1 + 0.5, 33)
    d = np.linspace(max(e.d0 - SLACK, 0.0), min(e.d1 + SLACK, 1.0), depths)
    return _moves(relief, a, b, *np.meshgrid(x, y, d, indexing="ij"))


def _sample_motion(relief, a, b) -> float:
    """The truth for the samples themselves: every padded sample at its depth."""
    w, h = relief.size
    y, x = np.meshgrid(padded_positions(h), padded_positions(w), indexing="ij")
    return _moves(relief, a, b, x, y, np.pad(relief.depth.astype(np.float64), 1, mode="edge"))


def _slab(relief):
    """The relief's extent without its lines' depth ranges: the bound over the whole slab."""
    return dataclasses.replace(relief.extent, lines=None)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(*[st.floats(-2.5, 2.5)] * 2),
    st.floats(0.4, 4.0),
    st.tuples(*[st.floats(-0.2, 0.2)] * 3),
)
def test_canvas_motion_bounds_the_move_of_every_sample(xy, z, step) -> None:
    eye = np.array([xy[0], xy[1], z])
    a, b = face_warp(RELIEF, eye), face_warp(RELIEF, eye + np.array(step))
    if a is None or b is None:
        return
    motion = canvas_motion(a, b, RELIEF.extent)
    truth = _sample_motion(RELIEF, a, b)
    assert motion >= truth - 1e-9 * max(1.0, truth)  # a bound: no sample moves further
    slab = canvas_motion(a, b, _slab(RELIEF))
    # The lines' depth ranges only tighten it — to float64's rounding of the differences of
    # moves tens of texels long, which the two bounds form in other orders (hypothesis
    # found them 1e-11 apart relative, 4e-16 texels absolute).
    assert motion <= slab * (1 + 1e-9) + 1e-12
    # The slab's bound is exact over the (widened) slab.
    assert slab == pytest.approx(_slab_motion(RELIEF, a, b), rel=1e-4, abs=1e-9)


def test_canvas_motion_finds_a_largest_move_between_the_depth_ends() -> None:
    # A pair of eyes for which the two ratios' difference peaks inside the depth range
    # (found by a search): the slab's ends alone would miss a sixth of the move.
    a = face_warp(RELIEF, np.array([1.28, -1.83, 0.335]))
    b = face_warp(RELIEF, np.array([0.914, -1.29, 0.0724]))
    assert a is not None and b is not None
    truth = _slab_motion(RELIEF, a, b)
    assert truth > 1.1 * _slab_motion(RELIEF, a, b, depths=2)
    assert canvas_motion(a, b, _slab(RELIEF)) == pytest.approx(truth, rel=1e-4)


def test_an_unmoved_eye_moves_nothing_and_a_dropped_sample_moves_infinitely() -> None:
    eye = np.array([0.4, -0.3, 1.5])
    a, b = face_warp(RELIEF, eye), face_warp(RELIEF, eye.copy())
    assert a is not None and b is not None
    assert canvas_motion(a, b, RELIEF.extent) == 0.0
    # A grid of another pitch is another canvas: never compared.
    coarse = face_warp(RELIEF, eye, grid=2.0)
    assert coarse is not None and math.isinf(canvas_motion(a, coarse, RELIEF.extent))


@pytest.mark.parametrize("seed", range(4))
def test_screen_motion_bounds_the_move_of_any_point_on_screen(seed) -> None:
    # The truth: every point of a dense grid of the slab warped by both eyes (the printed
    # equations), put on the plane and projected by the new eye's camera.
    rng = np.random.default_rng(seed)
    e = RELIEF.extent
    w, h = RELIEF.size
    for _ in range(10):
        eye = np.array([*rng.uniform(-2.0, 2.0, 2), rng.uniform(0.5, 3.0)])
        new_eye = eye + rng.normal(size=3) * 0.02
        a, b = face_warp(RELIEF, eye), face_warp(RELIEF, new_eye)
        if a is None or b is None:
            continue
        camera = cam(new_eye, target=rng.uniform(-0.5, 0.5, 3) * [1, 1, 0], fov=50.0)
        gain = camera.height / 2 / math.tan(math.radians(25.0))
        gain /= (
            math.cos(math.atan(math.tan(math.radians(25.0)) * math.hypot(1, camera.aspect))) ** 2
        )
        bound = screen_motion(a, b, RELIEF, new_eye, gain)
        x, y, d = np.meshgrid(
            np.linspace(e.x0, e.x1, 25), np.linspace(e.y0, e.y1, 25), np.linspace(e.d0, e.d1, 41)
        )
        s, t = (x + 0.5) / w, 1.0 - (y + 0.5) / h

        def pixels(fw, s=s, t=t, d=d, camera=camera, new_eye=new_eye):
            u, v = prewarp_st(fw.coeffs, s, t, d)
            p = RELIEF.origin + u[..., None] * RELIEF.u_axis + v[..., None] * RELIEF.v_axis
            q = (p - new_eye) @ camera.view()[:3, :3].T
            f = camera.height / 2 / math.tan(math.radians(camera.fov / 2))
            return f * q[..., 0] / -q[..., 2], f * q[..., 1] / -q[..., 2], -q[..., 2]

        (xa, ya, za), (xb, yb, _) = pixels(a), pixels(b)
        # What is drawn: in front of the eye and within the frame, both ways.
        seen = (za > 0.0) & (np.maximum(abs(xa), abs(xb)) <= camera.width / 2)
        seen &= np.maximum(abs(ya), abs(yb)) <= camera.height / 2
        moved = np.hypot(xb - xa, yb - ya)[seen]
        if moved.size:
            assert moved.max() <= bound * (1 + 1e-9)
            assert bound <= 16.0 * moved.max() + 1e-9  # (and not a vacuous one)


def test_nearest_distance_is_the_nearest_point_of_the_drawn_canvas() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        eye = np.array([*rng.uniform(-4.0, 4.0, 2), rng.uniform(0.2, 3.0)])
        fw = face_warp(RELIEF, eye)
        if fw is None:
            continue
        q = fw.quad_from_eye(RELIEF, eye)
        k = np.linspace(0.0, 1.0, 401)
        ss, tt = np.meshgrid(k, k)
        pts = q[0] + ss[..., None] * (q[1] - q[0]) + tt[..., None] * (q[2] - q[0])
        brute = float(np.linalg.norm(pts, axis=-1).min())
        near = nearest_distance(fw, RELIEF, eye)
        assert near <= brute + 1e-12
        assert near >= brute - 0.01 * float(np.linalg.norm(q[1] - q[0])) / 400 * 2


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
        first = _frame(kept, target, camera, mode="normal", method=method, reuse_pixels=0.0)
        assert first.stats.kept == 0
        again = _frame(kept, target, camera, mode="normal", method=method, reuse_pixels=0.0)
        assert again.stats.kept == again.stats.faces > 0
        assert again.stats.canvas_texels == 0  # nothing was warped
        assert np.array_equal(again.color, truth.color)
        assert np.array_equal(again.eye_depth, truth.eye_depth)
    finally:
        target.release()
        fresh.release()
        kept.release()


def test_a_still_eye_still_sees_what_the_settings_show(gl_ctx) -> None:
    # The last frame's faces serve a still eye (their views are not worked out again), but
    # not once a relief is hidden or shown, nor when the method changes.
    scene = load_scene(DEFAULT_SCENE)
    camera = make_camera(scene.camera, 160, 120)
    r, fresh = _renderer(gl_ctx, scene), _renderer(gl_ctx, scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    try:
        for kw in ({}, {"hidden": {0}}, {"hidden": {0, 1}}, {}, {"method": "software"}, {}):
            b = _frame(r, target, camera, mode="normal", reuse_pixels=0.0, **kw)
            a = _frame(fresh, target, camera, mode="normal", **kw)
            assert np.array_equal(a.color, b.color), kw
            assert (a.stats.faces, a.stats.culled) == (b.stats.faces, b.stats.culled)
    finally:
        target.release()
        r.release()
        fresh.release()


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
            b = _frame(kept, target, turned, mode="normal", reuse_pixels=0.0)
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
        _frame(r, target, camera, mode="normal", reuse_pixels=0.0)
        changed = {"mode": "normal", **change}
        b = _frame(r, target, camera, **changed, reuse_pixels=0.0)
        a = _frame(fresh, target, camera, **changed)
        # (Levels of detail change only the faces small enough to be coarsened.)
        assert b.stats.faces > 0
        assert b.stats.kept < b.stats.faces if "lod" in change else b.stats.kept == 0
        assert np.array_equal(a.color, b.color)
        # And back: the textures now hold the changed warp, which serves the old settings
        # no better.
        c = _frame(r, target, camera, mode="normal", reuse_pixels=0.0)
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
        _frame(r, target, cam(start), mode="color", reuse_pixels=0.5)
        kept_frames = 0
        for k in range(1, 30):
            eye = start + np.array([0.02 * k, 0.0, 0.0])  # a slow drift
            b = _frame(r, target, cam(eye), mode="color", reuse_pixels=0.5)
            a = _frame(fresh, target, cam(eye), mode="color")
            if b.stats.kept:
                kept_frames += 1
                # Late by at most half a pixel: the colour a little off, nowhere far off.
                change = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)
                assert change.mean() < 0.5  # (of 255)
                assert (change > 8).mean() < 0.002  # a few pixels of the quad's edge
            else:
                assert np.array_equal(a.color, b.color)  # re-warped: exactly a fresh frame
        # The drift (about 0.05 pixel a frame) is slow enough that a kept warp serves most
        # frames, and the bound makes the face re-warp as it accumulates.
        assert 12 <= kept_frames <= 27
    finally:
        target.release()
        r.release()
        fresh.release()
