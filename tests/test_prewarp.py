"""Equations 1–2 against the exact ray–plane projection of the 3-D point."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers import bumpy_depth, make_relief
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from relief_core.cpu_prewarp import COVERAGE, Prewarper, offset_prewarper
from relief_core.padded_samples import offset_samples
from relief_core.prewarp import (
    coefficients,
    coefficients_triple,
    depth_table,
    face_warp,
    padded_positions,
    prewarp_st,
    warp_bounds,
)
from relief_core.warp_plan import plan_warp

coord = st.floats(-3.0, 3.0, allow_nan=False)
vec = st.tuples(coord, coord, coord).map(np.array)


def _frame(u, v, d):
    """Skip degenerate axes: keep them well-conditioned (volume vs lengths)."""
    n = np.cross(u, v)
    vol = abs(np.dot(n, d))
    scale = np.linalg.norm(u) * np.linalg.norm(v) * np.linalg.norm(d)
    assume(scale > 1e-3 and vol > 0.05 * scale)


def exact_projection(relief, eye, s, t, d):
    """Where the eye ray through O + sU + tV + dD meets the capture plane, by linear algebra."""
    p = relief.origin + s * relief.u_axis + t * relief.v_axis + d * relief.depth_axis
    # eye + lam (p - eye) = origin + si U + ti V  →  [U V -(p-eye)] (si, ti, lam) = eye - origin
    m = np.column_stack([relief.u_axis, relief.v_axis, -(p - eye)])
    si, ti, _ = np.linalg.solve(m, eye - relief.origin)
    return si, ti


@settings(max_examples=300, deadline=None)
@given(
    origin=vec,
    u=vec,
    v=vec,
    dax=vec,
    eye=vec,
    s=st.floats(0, 1),
    t=st.floats(0, 1),
    d=st.floats(0, 1),
)
def test_equations_match_ray_plane_projection(origin, u, v, dax, eye, s, t, d):
    _frame(u, v, dax)
    relief = make_relief(np.zeros((2, 2)), origin=origin, u=u, v=v, d=dax)
    k = coefficients(relief, eye)
    assume(k is not None)
    n = np.cross(u, v)
    dist = abs(np.dot(eye - origin, n)) / np.linalg.norm(n)
    assume(dist > 1e-2 * np.linalg.norm(dax))  # the eye not (almost) on the capture plane
    si, ti = prewarp_st(k, np.float64(s), np.float64(t), np.float64(d))
    es, et = exact_projection(relief, eye, s, t, d)
    scale = 1.0 + abs(es) + abs(et)
    assert abs(si - es) <= 1e-9 * scale
    assert abs(ti - et) <= 1e-9 * scale
    # The paper's literal triple-product formulas give the same k1..k3.
    kt = coefficients_triple(relief, eye)
    for a, b in ((k.k1, kt.k1), (k.k2, kt.k2), (k.k3, kt.k3)):
        assert abs(a - b) <= 1e-9 * (1.0 + abs(a))


@settings(max_examples=150, deadline=None)
@given(
    origin=vec,
    u=vec,
    v=vec,
    dax=vec,
    eye=vec,
    x=st.floats(-0.5, 63.5),
    y=st.floats(-0.5, 47.5),
    d=st.floats(0, 1),
)
def test_texel_displacement_form_is_equation_1_2(origin, u, v, dax, eye, x, y, d):
    """The kernel's form x + d·ax/(1 + k3 d) is equations 1–2 in texel units."""
    _frame(u, v, dax)
    relief = make_relief(np.zeros((48, 64)), origin=origin, u=u, v=v, d=dax)
    fw = face_warp(relief, eye)
    assume(fw is not None)
    k = fw.coeffs
    w, h = 64, 48
    si, ti = prewarp_st(k, np.float64((x + 0.5) / w), np.float64(1 - (y + 0.5) / h), np.float64(d))
    r = 1.0 / (1.0 + k.k3 * d)
    xi = x + d * (w * k.k1 - k.k3 * (x + 0.5)) * r
    yi = y + d * (h * (k.k3 - k.k2) - k.k3 * (y + 0.5)) * r
    assert abs(xi - (si * w - 0.5)) <= 1e-9 * (1 + abs(xi)) * w
    assert abs(yi - ((1 - ti) * h - 0.5)) <= 1e-9 * (1 + abs(yi)) * h


@settings(max_examples=60, deadline=None)
@given(
    eye=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.3, 4)).map(np.array),
    d0=st.floats(0.0, 1.0),
    w=st.integers(1, 40),
    h=st.integers(1, 40),
)
def test_float32_kernel_inverts_a_constant_depth_warp(eye, d0, w, h):
    """At constant depth the warp is a scaling about the epipole, so the offset map at canvas
    texel c must hold exactly x_s = e + (c − e)(1 + k3 d): ≤ 1e-4 texel in float32."""
    relief = make_relief(np.full((h, w), d0))
    fw = face_warp(relief, eye)
    assume(fw is not None)
    out = Prewarper(offset_samples(relief.depth), 2, [[0, 1, 2, COVERAGE]]).run(fw, np.inf).plane(0)
    cv = fw.canvas
    cov = out[:, :, 3] > 0.5
    assert cov.any()
    cols, rows = np.meshgrid(
        cv.ox + np.arange(cv.width) * cv.pitch, cv.oy + np.arange(cv.height) * cv.pitch
    )
    k = fw.coeffs
    scale = 1.0 + k.k3 * d0
    # Inverse of x_i = x + d·ax(x)/(1 + k3 d), solved for x:
    xs = (cols + 0.5) * scale - d0 * w * k.k1 - 0.5
    ys = (rows + 0.5) * scale - d0 * h * (k.k3 - k.k2) - 0.5
    got_x = out[:, :, 0].astype(np.float64) * w - 0.5
    got_y = out[:, :, 1].astype(np.float64) * h - 0.5
    assert np.max(np.abs(got_x - xs)[cov]) <= 1e-4
    assert np.max(np.abs(got_y - ys)[cov]) <= 1e-4
    # And coverage is exactly the canvas texels whose centres map back into the quad.
    inside = (
        (xs >= -0.5 - 1e-6) & (xs <= w - 0.5 + 1e-6) & (ys >= -0.5 - 1e-6) & (ys <= h - 0.5 + 1e-6)
    )
    assert not np.any(cov & ~inside)
    strictly = (
        (xs > -0.5 + 1e-3) & (xs < w - 0.5 - 1e-3) & (ys > -0.5 + 1e-3) & (ys < h - 0.5 - 1e-3)
    )
    assert np.all(cov[strictly])


def test_canvas_bounds_hold_every_prewarped_sample() -> None:
    rng = np.random.default_rng(3)
    relief = make_relief(bumpy_depth(50, 30))
    for _ in range(40):
        eye = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.05, 3)])
        fw = face_warp(relief, eye)
        assert fw is not None
        x0, y0, x1, y1 = warp_bounds(fw.coeffs, 50, 30)
        xs, ys = padded_positions(50), padded_positions(30)
        x, y = np.meshgrid(xs, ys)
        d = np.pad(relief.depth, 1, mode="edge").astype(np.float64)
        r = 1.0 / (1.0 + fw.k3 * d)
        xi = x + d * fw.ax[None, :] * r
        yi = y + d * fw.ay[:, None] * r
        assert xi.min() >= x0 - 1e-9 and xi.max() <= x1 + 1e-9
        assert yi.min() >= y0 - 1e-9 and yi.max() <= y1 + 1e-9


@settings(max_examples=150, deadline=None)
@given(vec, st.integers(0, 5), st.integers(0, 2))
def test_the_numba_bounds_are_the_numpy_reference_s_to_the_bit(eye, face, layer) -> None:
    # The bundled figure's faces and layers (masked, NaN lines, warp planes at base != 0
    # and min_den > eps for a closed face) from any eye: kernels.reach_bounds reduces
    # line_reach exactly as kernels_ref.exact_warp_bounds does — canvases, and with them
    # the 300 screenshot references, hang on these bounds.
    from relief_core.kernels_ref import exact_warp_bounds
    from relief_core.prewarp import _exact_warp_bounds

    relief = _figure_faces()[layer * 6 + face]
    fw = face_warp(relief, relief.origin + 0.4 * eye, cull=True)
    assume(fw is not None and fw.cross is None)
    w, h = relief.size
    lines = relief.extent.lines
    assert _exact_warp_bounds(fw.coeffs, w, h, lines) == exact_warp_bounds(fw.coeffs, w, h, lines)


@functools.cache
def _figure_faces():
    from relief_core.scene_file import load_scene
    from relief_core.tools.paths import OBJECTS

    obj = load_scene(OBJECTS["figure"]).objects[0]
    return obj.faces + obj.layers


@pytest.mark.parametrize(
    "eye,visible",
    [
        ((0, 0, 2), True),
        ((0, 0, -2), False),
        ((0, 0, 0), False),
        ((5, 5, 1e-9), True),
        ((5, 5, -1e-9), False),
    ],
)
def test_culling_follows_design(eye, visible) -> None:
    """Visible only where dot(eye − origin, n) and dot(depth_axis, n) have opposite signs."""
    relief = make_relief(np.zeros((4, 4)), origin=(-1, -1, 0))
    assert (face_warp(relief, np.array(eye, float)) is not None) == visible


def test_tight_canvas_of_a_masked_relief_loses_no_sample() -> None:
    """The canvas bounded by the warped samples (each column's and row's depth range) holds
    exactly what the whole-quad canvas does: the same covered texels with the same values."""
    from relief_core.prewarp import enlarged_canvas
    from relief_core.scene import SurfaceExtent, surface_extent

    depth = bumpy_depth(60, 40) * 0.5 + 0.2
    mask = np.zeros_like(depth, bool)
    mask[8:30, 15:41] = True
    relief = make_relief(depth)
    relief.mask = mask
    ext = surface_extent(depth, mask)
    assert (ext.x0, ext.x1, ext.y0, ext.y1) == (14.0, 41.0, 7.0, 30.0)
    assert ext.d0 >= 0.2 - 1e-6 and ext.d1 <= 0.7 + 1e-6
    rng = np.random.default_rng(5)
    for _ in range(12):
        eye = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.3, 2.5)])
        tight = face_warp(relief, eye)
        assert tight is not None
        whole_canvas = enlarged_canvas(tight.coeffs, 60, 40, None, SurfaceExtent.whole(60, 40))
        whole = type(tight)(**{**tight.__dict__, "canvas": whole_canvas})
        assert tight.canvas.width * tight.canvas.height <= whole_canvas.width * whole_canvas.height
        pw = offset_prewarper(relief.depth, mask)
        # Both pass orders, and the quantised-depth tables (which move samples slightly).
        for order, table in (
            ("rows", None),
            ("columns", None),
            ("rows", depth_table(tight.coeffs)),
        ):
            a = pw.run(tight, np.inf, table, order=order).plane(0).copy()
            b = pw.run(whole, np.inf, table, order=order).plane(0).copy()
            dx = int(tight.canvas.ox - whole_canvas.ox)
            dy = int(tight.canvas.oy - whole_canvas.oy)
            inner = b[dy : dy + a.shape[0], dx : dx + a.shape[1]]
            assert b[:, :, 3].sum() == a[:, :, 3].sum() == inner[:, :, 3].sum()
            assert np.allclose(inner, a, atol=1e-6)


@pytest.mark.parametrize("height", [1.4, -1.4])  # the capture side (k3 > 0), behind (k3 < 0)
@pytest.mark.parametrize("order", ["rows", "columns"])
def test_the_plan_splits_each_pass_at_the_epipole_below_the_eye(height, order) -> None:
    """The sheets' splits (warp_plan, which the CPU, GPU and reference pre-warps all follow)
    against the epipole found from the geometry alone: the relief's depth axis is vertical,
    so the epipole is the point under the eye; each pass's first sheet holds the padded
    samples before it, whichever side the eye is on. An uncut canvas walks every line."""
    w, h = 40, 36
    relief = make_relief(bumpy_depth(w, h))  # the quad (−1, −1)–(1, 1) at z = 0
    eye = np.array([0.23, -0.41, height])
    fw = face_warp(relief, eye, cull=False)
    assert fw is not None
    plan = plan_warp(fw, order)
    ex = (eye[0] + 1.0) / 2.0 * w - 0.5  # texel columns, rows from the top
    ey = (1.0 - (eye[1] + 1.0) / 2.0) * h - 0.5
    before_x = int(np.count_nonzero(padded_positions(w) < ex))
    before_y = int(np.count_nonzero(padded_positions(h) < ey))
    assert 5 < before_x < w - 5 and 5 < before_y < h - 5  # (four sheets)
    along, across = (before_y, before_x) if order == "columns" else (before_x, before_y)
    assert (plan.split1, plan.split2) == (along, across)
    assert plan.reverse == (height < 0.0)
    assert plan.lines == (0, (w if order == "columns" else h) + 2)
