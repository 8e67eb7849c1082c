"""The maths of the pre-warp (paper §3, equations 1–2) for one relief and one eye.

Coordinates. A relief of W×H texels is addressed in *texel units*: ``x = s*W - 0.5``
(column, from the left) and ``y = (1 - t)*H - 0.5`` (row, from the top), so texel
(i, j) has its centre at (x, y) = (i, j) and the surface spans [-0.5, W-0.5] ×
[-0.5, H-0.5]. The pre-warp moves the sample at (x, y) with depth d to where the
eye ray through its 3-D point crosses the capture plane (d = 0):

    u_i = (u_s + k1 d) / (1 + k3 d),   v_i = (v_s + k2 d) / (1 + k3 d)      (1), (2)

in the relief's (s, t) coordinates. In texel units we use the equivalent
*displacement* form, exact at d = 0 and stable for any eye distance:

    x_i = x + d·ax(x) / (1 + k3 d),   ax(x) = W·k1 − k3·(x + 0.5)
    y_i = y + d·ay(y) / (1 + k3 d),   ay(y) = H·(k3 − k2) − k3·(y + 0.5)

It is a radial scaling about the epipole e = (W k1/k3 − 0.5, H(1 − k2/k3) − 0.5):
x_i − e_x = (x − e_x)/(1 + k3 d). ``ax`` changes sign exactly at e_x, which is
how the occlusion-compatible sheets are split without dividing by k3.

Everything is computed in float64 relative to the relief's origin.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from relief_core.camera import vector_length as _length
from relief_core.kernels import reach_bounds
from relief_core.scene import Relief, SurfaceExtent

# The pre-warped canvas never grows past this many texels per axis (nor past
# CANVAS_SCALE_CAP times the texture); beyond, its texels grow instead. Views
# with the eye almost on the capture plane would otherwise ask for unbounded canvases.
CANVAS_SCALE_CAP = 4
CANVAS_MAX_TEXELS = 4096
# Textures smaller than this on a side are pre-warped into finer canvas texels.
MIN_CANVAS_TEXELS = 16


# A sample whose 1 + k3·(d − base) is at most this is at or behind the eye's plane: dropped.
DENOMINATOR_EPS = 1e-12


@dataclass(frozen=True)
class Coefficients:
    """k1, k2, k3 of equations 1–2 for one relief and one eye (None when culled).

    The warp is onto the relief's plane at depth ``base`` (0: the capture plane), so a
    sample at depth d has the signed depth d − base there; an object's face seen from
    inside its slab is warped onto a plane beyond the eye (see ``warp_plane``). Samples
    where 1 + k3·(d − base) ≤ ``min_den`` are dropped: behind the eye's plane at the
    default, or seen so near edge-on that they would land further than 1/min_den times
    their distance from the epipole.
    """

    k1: float
    k2: float
    k3: float
    base: float = 0.0
    min_den: float = DENOMINATOR_EPS

    def ratio(self, d: np.ndarray) -> np.ndarray:
        """r(d) = (d − base)/(1 + k3 (d − base)), by which a sample at depth d moves
        (x_i = x + ax·r); NaN where the sample is dropped. float64."""
        dd = np.asarray(d, np.float64) - self.base
        den = 1.0 + self.k3 * dd
        with np.errstate(all="ignore"):
            return np.where(den > self.min_den, dd / den, np.nan)

    @property
    def nearest_depth(self) -> float:
        """The smallest d a kept sample can have (where 1 + k3 (d − base) = min_den)."""
        return self.base + (self.min_den - 1.0) / self.k3 if self.k3 > 0.0 else -math.inf


def coefficients(
    relief: Relief,
    eye: np.ndarray,
    cull: bool = True,
    base: float = 0.0,
    min_den: float = DENOMINATOR_EPS,
) -> Coefficients | None:
    """k1..k3 for the relief's plane at depth ``base``, or None when the eye does not see
    that plane's capture side (docs/design.md's culling rule, for base 0).

    With c = origin + base·depth_axis − eye decomposed on (u_axis, v_axis, n = u×v) as
    (c_u, c_v, c_n) and depth_axis as (f_u, f_v, f_n): k3 = f_n / c_n, k1 = f_u − c_u k3,
    k2 = f_v − c_v k3 — the paper's triple-product ratios, written so no triple product is
    recomputed.
    """
    f = relief.depth_axis
    c = relief.origin + base * f - np.asarray(eye, dtype=np.float64)
    rhs = np.empty((3, 2))
    rhs[:, 0], rhs[:, 1] = c, f
    (cu, fu), (cv, fv), (cn, fn) = np.linalg.solve(relief.plane_frame, rhs)
    # Visible iff dot(eye - origin, n) and dot(depth_axis, n) have opposite signs,
    # i.e. c_n and f_n have the same sign. On the plane (c_n == 0) it is culled.
    # cull=False (tests of the kernels' robustness) keeps the far side, k3 < 0.
    with np.errstate(over="ignore", divide="ignore"):  # the eye a hair off the plane
        k3 = fn / cn
    if cn == 0.0 or (cull and not cn * fn > 0.0) or not math.isfinite(k3):
        return None
    return Coefficients(k1=fu - cu * k3, k2=fv - cv * k3, k3=k3, base=base, min_den=min_den)


def eye_depth(relief: Relief, eye: np.ndarray) -> float:
    """The eye's own depth coordinate d along the relief (negative on the capture side)."""
    n = relief.plane_normal
    return float((np.asarray(eye, np.float64) - relief.origin) @ n) / float(relief.depth_axis @ n)


# An object's face seen from inside its box (the eye outside no neighbouring face, whose
# plane it could go onto) keeps the samples that land at most this many times their
# distance from the epipole on its parallel warp plane: the rest are seen nearly edge-on
# along the face's axis, where the box's other faces see them better, and would spread the
# canvas over many times the texture (at 8, an eye inside a ball's box warped 2.1 M texels).
MAX_MAGNIFICATION = 2.0


def warp_plane(relief: Relief, eye: np.ndarray) -> tuple[float, float] | str | None:
    """Where an object's face is warped for this eye: (base, min_den) of a plane parallel
    to it, "cross" for an adjacent face's plane (``cross_warp``), or None when none of its
    samples lies in front of the eye's parallel plane.

    From the capture side it is the capture plane. From inside the slab (the eye deeper
    than the capture plane, docs/design.md's objects rule) — or so near the capture plane that
    it is seen edge-on — the face still shows every sample deeper than the eye. They go
    onto the plane of a neighbouring face that the eye sees from outside, which holds them
    at about the density they have (an eye-level view: the box's side). Only from inside
    the box, where the eye is outside no neighbour, they are warped onto the parallel plane
    through the deepest sample, on which every kept sample lands farther from the epipole
    than it lies (1 + k3·(d − base) ≤ 1: magnified, never squeezed, so the first pass loses
    nothing to compression) — equations 1–2 unchanged with the signed depth d − base.
    """
    de = eye_depth(relief, eye)
    if de < 0.0 and not seen_edge_on(relief, eye, relief.origin):
        return 0.0, DENOMINATOR_EPS
    deepest = relief.extent.d1
    if not de < deepest:
        return None
    if _neighbour_plane(relief, eye) is not None:
        return "cross"
    return deepest, 1.0 / MAX_MAGNIFICATION


def _neighbour_plane(relief: Relief, eye: np.ndarray) -> tuple[int, float] | None:
    """The adjacent face of the relief's box that the eye sees most frontally from
    outside, as (axis, side): axis 0 its normal along u_axis, 1 along v_axis; side 0 or 1
    where along that axis it lies. None when the eye is outside no neighbour."""
    a, b, f = relief.u_axis, relief.v_axis, relief.depth_axis
    st = np.linalg.solve(np.column_stack([a, b, f]), np.asarray(eye, np.float64) - relief.origin)
    to_eye = np.asarray(eye, np.float64) - (relief.origin + 0.5 * (a + b + f))
    best, best_cos = None, -math.inf
    for axis, vec in ((0, a), (1, b)):
        for side in (0.0, 1.0):
            if not (st[axis] > 1.0 if side else st[axis] < 0.0):
                continue
            outward = vec / _length(vec) * (1.0 if side else -1.0)
            cos = float(to_eye @ outward)
            if cos > best_cos:
                best, best_cos = (axis, side), cos
    return best


def cross_warp(relief: Relief, eye: np.ndarray) -> FaceWarp | None:
    """The face warped onto its neighbour's plane (``CrossPlane``); None without one."""
    found = _neighbour_plane(relief, eye)
    if found is None:
        return None
    axis, side = found
    eye = np.asarray(eye, np.float64)
    a, b, f = relief.u_axis, relief.v_axis, relief.depth_axis
    w, h = relief.size
    xs, ys = padded_positions(w), padded_positions(h)
    c = relief.origin - eye  # Q = c + s·a + t·b + d·f: a surface point relative to the eye
    f_len = _length(f)
    f_hat = f / f_len
    columns_first = axis == 0  # the plane's normal along u: λ is constant down each column
    normal = (a if columns_first else b) / _length(a if columns_first else b)
    normal = normal * (1.0 if side else -1.0)
    plane_point = relief.origin + side * (a if columns_first else b)
    dist = float((plane_point - eye) @ normal)  # < 0: the eye is outside, beyond the plane
    if columns_first:  # lines: padded columns; in-line: y (t = 1 − (y + ½)/H), x along −v
        line_param = (xs + 0.5) / w
        qn = float(c @ normal) + line_param * float(a @ normal)
        b_len = _length(b)
        tau = b_len / h
        in_hat = -b / b_len
        kappa = 0.5 - h + float(c @ (b / b_len)) * -1.0 / tau
        other = xs
    else:  # lines: padded rows (t = 1 − (y + ½)/H); in-line: x (s = (x + ½)/W), x along u
        line_param = 1.0 - (ys + 0.5) / h
        qn = float(c @ normal) + line_param * float(b @ normal)
        a_len = _length(a)
        tau = a_len / w
        in_hat = a / a_len
        kappa = float(c @ in_hat) / tau + 0.5
        other = ys
    lam = dist / qn  # in (0, 1]: every sample lies beyond the plane
    d_min = eye_depth(relief, eye)
    # The canvas: each line's samples land at λ(p + κ) along x and λ(c_f + d|f|)/τ along y.
    extent = relief.extent
    if extent.lines is None:
        lo_d = hi_d = None
    else:
        col_lo, col_hi, row_lo, row_hi = extent.lines
        lo_d, hi_d = (col_lo, col_hi) if columns_first else (row_lo, row_hi)
    p0, p1 = (extent.y0, extent.y1) if columns_first else (extent.x0, extent.x1)
    with np.errstate(invalid="ignore"):
        d_lo = np.full(lam.shape, max(extent.d0, d_min)) if lo_d is None else np.fmax(lo_d, d_min)
        d_hi = np.full(lam.shape, extent.d1) if hi_d is None else hi_d
        alive = d_hi > d_min
    if not alive.any():
        return None
    cf = float(c @ f_hat)
    x_lo = lam * (p0 + kappa)
    x_hi = lam * (p1 + kappa)
    y_lo = lam * (cf + d_lo * f_len) / tau
    y_hi = lam * (cf + d_hi * f_len) / tau
    bx0, bx1 = float(np.min(x_lo[alive])), float(np.max(x_hi[alive]))
    by0, by1 = float(np.min(y_lo[alive])), float(np.max(y_hi[alive]))
    pitch = max(1.0, (bx1 - bx0) / CANVAS_MAX_TEXELS, (by1 - by0) / CANVAS_MAX_TEXELS)
    ox, oy = math.floor(bx0) - 1.0, math.floor(by0) - 1.0
    cw = int(math.ceil((bx1 - ox) / pitch)) + 2
    ch = int(math.ceil((by1 - oy) / pitch)) + 2
    canvas = Canvas(ox=ox, oy=oy, pitch=pitch, width=cw, height=ch)
    lines = np.stack(
        [
            lam / pitch,
            (lam * kappa - ox) / pitch,
            lam * f_len / tau / pitch,
            (lam * cf / tau - oy) / pitch,
        ],
        axis=1,
    )
    # Pass 2 walks the source lines from far from the epipole toward it: the eye projected
    # along the depth axis onto the face, in texel units along the line axis.
    st = np.linalg.solve(np.column_stack([a, b, f]), eye - relief.origin)
    epi = st[0] * w - 0.5 if columns_first else (1.0 - st[1]) * h - 0.5
    split = int(np.count_nonzero(other < epi))
    corners = np.array(
        [
            (ox + col * pitch) * tau * in_hat + (oy + row * pitch) * tau * f_hat + dist * normal
            for col, row in ((-0.5, -0.5), (cw - 0.5, -0.5), (-0.5, ch - 0.5), (cw - 0.5, ch - 0.5))
        ]
    )
    plane = CrossPlane(
        columns_first=columns_first,
        lines=lines,
        d_min=d_min,
        split=split,
        corners=corners,
        distance=abs(dist),
        squeeze=float(np.min(lam[alive])),
    )
    zero = Coefficients(0.0, 0.0, 0.0)
    return FaceWarp(
        coeffs=zero,
        width=w,
        height=h,
        ax=np.zeros(w + 2),
        ay=np.zeros(h + 2),
        canvas=canvas,
        cross=plane,
    )


def seen_edge_on(relief: Relief, eye: np.ndarray, origin: np.ndarray) -> bool:
    """Whether the eye sees the relief's plane through ``origin`` within
    ``relief.min_view_angle`` of edge-on, from the quad's centre (an object's face there
    would show its surface through a sliver that the box's other faces see far better)."""
    if relief.min_view_angle <= 0.0:
        return False
    n = relief.plane_normal
    centre = origin + 0.5 * (relief.u_axis + relief.v_axis)
    to_eye = np.asarray(eye, np.float64) - centre
    sin_angle = abs(float(to_eye @ n)) / (_length(n) * _length(to_eye) + 1e-300)
    return sin_angle < math.sin(math.radians(relief.min_view_angle))


def coefficients_triple(relief: Relief, eye: np.ndarray) -> Coefficients:
    """The paper's literal formulas, a = u_axis, b = v_axis, f = depth_axis, c = origin − eye.

    Kept as an independent statement of equations 1–2 for the tests; it does not cull.
    """
    a, b, f = relief.u_axis, relief.v_axis, relief.depth_axis
    c = relief.origin - np.asarray(eye, dtype=np.float64)
    k1 = np.dot(f, np.cross(b, c)) / np.dot(a, np.cross(b, c))
    k2 = np.dot(f, np.cross(c, a)) / np.dot(b, np.cross(c, a))
    k3 = np.dot(f, np.cross(a, b)) / np.dot(c, np.cross(a, b))
    return Coefficients(float(k1), float(k2), float(k3))


def prewarp_st(
    k: Coefficients, s: np.ndarray, t: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Equations 1–2 as printed: pre-warped (u_i, v_i) in the relief's (s, t) coordinates
    (of its plane at depth k.base, with the signed depth d − base)."""
    dd = d - k.base
    den = 1.0 + k.k3 * dd
    return (s + k.k1 * dd) / den, (t + k.k2 * dd) / den


@dataclass(frozen=True)
class Canvas:
    """Where the pre-warped image lies on the capture plane, in source texel units.

    Canvas texel (col, row) has its centre at x = ox + col*pitch, y = oy + row*pitch.
    """

    ox: float
    oy: float
    pitch: float
    width: int
    height: int

    def extent(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1): the canvas edges in source texel units."""
        h = 0.5 * self.pitch
        return (
            self.ox - h,
            self.oy - h,
            self.ox + (self.width - 0.5) * self.pitch,
            self.oy + (self.height - 0.5) * self.pitch,
        )


@dataclass(frozen=True)
class CrossPlane:
    """An object's face warped onto the plane of an adjacent face of its box (Oliveira et
    al.'s objects): where the eye is inside the face's slab, or sees it edge-on, but
    outside a neighbouring face, whose plane it sees from the front.

    That plane is parallel to one of the face's axes and to its depth axis, so along each
    source line parallel to it (``columns_first``: columns, else rows) one ray-plane ratio
    λ holds for every sample: pass 1 moves a sample at in-line position p to λ(p + κ),
    which no depth changes — nothing folds or hides in pass 1 — and carries its position
    along the depth axis, λ(c_f + d·|f|)/τ, to which pass 2 moves it walking the source
    lines from far to near the epipole: occlusion-compatible, with every visibility
    decision taken there. Both are stored per padded source line as ``lines[j]`` =
    (α, β, γ, δ): pass 1 at α·p + β, pass 2 at γ·d + δ, in canvas texels.

    The canvas' x runs along the face's in-line axis (u, or −v for columns), its y along
    the depth axis, both in texels of τ (the face's texel along that in-line axis) times
    ``Canvas.pitch``; the canvas is stored as pass 2 wrote it, x-lines first.
    """

    columns_first: bool
    lines: np.ndarray  # float64 (padded source lines, 4)
    d_min: float  # samples at depth d ≤ d_min lie behind the eye's parallel plane: dropped
    split: int  # padded source lines before the epipole (pass 2's two sheets)
    # The drawn canvas' corners relative to the eye (world units): texel centres (−½, −½),
    # (W − ½, −½), (−½, H − ½), (W − ½, H − ½).
    corners: np.ndarray
    distance: float  # from the eye to the plane (every sample lies beyond it)
    # The smallest ray–plane ratio λ over the lines that hold samples the eye may see: a
    # canvas texel shows 1/λ of its samples' texels on screen (the plane is that much
    # nearer the eye than they are), so a small one is a coarse picture.
    squeeze: float = 1.0


@dataclass(frozen=True)
class FaceWarp:
    """Everything the kernels need for one relief in one view."""

    coeffs: Coefficients  # (a cross warp has none: zero)
    width: int  # source texels
    height: int
    ax: np.ndarray  # float64 (W+2,): x-displacement per unit d·r at the padded sample columns
    ay: np.ndarray  # float64 (H+2,)
    canvas: Canvas
    # With the canvas cut to the view (clip_canvas): the whole canvas, which is still the
    # quad drawn, so every fragment interpolates exactly what it would without the cut.
    drawn: Canvas | None = None
    cross: CrossPlane | None = None  # warped onto an adjacent face's plane instead

    @property
    def drawn_canvas(self) -> Canvas:
        return self.canvas if self.drawn is None else self.drawn

    @property
    def canvas_offset(self) -> tuple[float, float]:
        """Where the pre-warped canvas starts within the drawn one, in canvas texels."""
        d = self.drawn_canvas
        return ((self.canvas.ox - d.ox) / d.pitch, (self.canvas.oy - d.oy) / d.pitch)

    @property
    def k3(self) -> float:
        return self.coeffs.k3

    @property
    def base(self) -> float:
        """The depth of the plane the face is warped onto (0: its capture plane)."""
        return self.coeffs.base

    def plane_origin(self, relief: Relief) -> np.ndarray:
        """Where the warp plane's (s, t) = (0, 0) is, world units (a parallel warp)."""
        return relief.origin + self.coeffs.base * relief.depth_axis

    def quad_from_eye(self, relief: Relief, eye: np.ndarray, drawn: bool = True) -> np.ndarray:
        """(4, 3) float64: the drawn canvas quad's corners relative to the eye, in the order
        (−½, −½), (W − ½, −½), (−½, H − ½), (W − ½, H − ½) of its texel coordinates (with
        ``drawn`` False, the pre-warped canvas', which the view may have cut)."""
        if self.cross is not None:
            return self.cross.corners
        cv = self.drawn_canvas if drawn else self.canvas
        x0, y0, x1, y1 = cv.extent()
        o = self.plane_origin(relief) - np.asarray(eye, np.float64)
        w, h = self.width, self.height
        return np.array(
            [
                o + (x + 0.5) / w * relief.u_axis + (1.0 - (y + 0.5) / h) * relief.v_axis
                for x, y in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))
            ]
        )

    def plane_distance(self, relief: Relief, eye: np.ndarray) -> float:
        """The eye's distance to the plane the face is drawn on."""
        if self.cross is not None:
            return self.cross.distance
        n = relief.plane_normal
        return abs(float((np.asarray(eye) - self.plane_origin(relief)) @ n)) / _length(n)

    @property
    def epipole(self) -> tuple[float, float]:
        """The epipole in texel units (may be huge when k3 is tiny)."""
        k = self.coeffs
        return (self.width * k.k1 / k.k3 - 0.5, self.height * (1.0 - k.k2 / k.k3) - 0.5)


@functools.cache
def padded_positions(n: int) -> np.ndarray:
    """Sample positions along one axis: the half-texel border, every texel centre, the border.

    docs/design.md clamps the surface to the edge samples in the half-texel border, so the
    border edges are samples too (with the edge depth): the warp then covers the whole quad.
    Made once per size and read-only (the face views ask for them some fifty times a frame).
    """
    xs = np.empty(n + 2)
    xs[0], xs[1:-1], xs[-1] = -0.5, np.arange(n), n - 0.5
    xs.flags.writeable = False
    return xs


def face_warp(
    relief: Relief,
    eye: np.ndarray,
    *,
    canvas_cap: int | None = None,
    cull: bool = True,
    grid: float = 1.0,
) -> FaceWarp | None:
    """Coefficients, displacement factors and the enlarged canvas; None if culled.

    A [[relief]] is seen from its capture side only; an object's face (``relief.closed``)
    from wherever some of its samples lie in front of the eye (``warp_plane``). A relief
    with no surface at all is culled."""
    if relief.extent.empty:
        return None
    base, min_den = 0.0, DENOMINATOR_EPS
    if relief.closed and cull:
        plane = warp_plane(relief, eye)
        if plane is None:
            return None
        if plane == "cross":
            return cross_warp(relief, eye)
        base, min_den = plane
    k = coefficients(relief, eye, cull, base, min_den)
    if k is None:
        return None
    w, h = relief.size
    ax, ay = line_factors(k, w, h, padded_positions(w), padded_positions(h))
    canvas = enlarged_canvas(k, w, h, canvas_cap, relief.extent, grid, (ax, ay))
    # (The walk's order — the sheets' splits about the epipole — is the plan's:
    # warp_plan.plan_warp.)
    return FaceWarp(coeffs=k, width=w, height=h, ax=ax, ay=ay, canvas=canvas)


def line_factors(
    k: Coefficients, w: int, h: int, xs: np.ndarray, ys: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(ax, ay): how far each column at xs and each row at ys moves per unit of r(d) —
    equations 1–2's numerators, x' = x + ax·r(d), y' = y + ay·r(d) (``FaceWarp.ax``, ``.ay``
    at the padded positions)."""
    return w * k.k1 - k.k3 * (xs + 0.5), h * (k.k3 - k.k2) - k.k3 * (ys + 0.5)


def warp_bounds(
    k: Coefficients,
    w: int,
    h: int,
    extent: SurfaceExtent | None = None,
    axes: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, float, float, float]:
    """Bounds of the pre-warped surface: the extent's corners at its nearest and deepest d.

    The warp is a radial scaling about the epipole by 1/(1 + k3 d), monotone in d, so
    the image of the extent at any depth in [d0, d1] lies in the hull of those 8 points.
    (With the eye behind the plane, k3 < 0, samples near 1 + k3 d = 0 fly off to
    infinity; the bound then stops at a large finite scale and the canvas cap does the rest.)
    ``axes``: the padded lines' displacement factors (``FaceWarp.ax``, ``.ay``) when the
    caller has them already.
    """
    e = extent or SurfaceExtent.whole(w, h)
    if e.lines is not None:
        return _exact_warp_bounds(k, w, h, e.lines, axes)
    xs = np.array([e.x0, e.x1])
    ys = np.array([e.y0, e.y1])
    ax, ay = line_factors(k, w, h, xs, ys)
    px, py = [], []
    for d in _kept_depth_range(k, e.d0, e.d1):
        dr = _bounded_ratio(k, d)
        px.append(xs + ax * dr)
        py.append(ys + ay * dr)
    px_a, py_a = np.concatenate(px), np.concatenate(py)
    return float(px_a.min()), float(py_a.min()), float(px_a.max()), float(py_a.max())


def _kept_depth_range(k: Coefficients, d0: float, d1: float) -> tuple[float, float]:
    """[d0, d1] cut to the depths a kept sample can have."""
    lo = max(d0, k.nearest_depth)
    return lo, max(d1, lo)


def _bounded_ratio(k: Coefficients, d: np.ndarray | float) -> np.ndarray:
    """r(d) with its denominator held above min_den and a floor of 1e-6 (a bound, not a
    sample: with the eye behind the plane, k3 < 0, samples near 1 + k3 d = 0 fly off to
    infinity; the bound then stops at a large finite scale and the canvas cap does the rest)."""
    dd = np.asarray(d, np.float64) - k.base
    return dd / np.maximum(1.0 + k.k3 * dd, max(k.min_den, 1e-6))


# Half a level of 8-bit depth: the quantised-depth tables may move a sample by that much.
TABLE_SLACK = 0.5 / 255.0


def _exact_warp_bounds(
    k: Coefficients,
    w: int,
    h: int,
    lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    axes: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, float, float, float]:
    """The bounding box of the pre-warped samples themselves.

    A sample of padded column a lands at x = xs[a] + ax[a]·r(d), r(d) = d/(1 + k3 d)
    monotone in d: over the column's samples x is extreme at its shallowest or deepest one.
    Likewise y per row. The fills interpolate between samples, so nothing lands outside —
    for an object face about half the canvas of the slab corners' bound.
    """
    col_lo, col_hi, row_lo, row_hi = lines
    xs, ys = padded_positions(w), padded_positions(h)
    ax, ay = line_factors(k, w, h, xs, ys) if axes is None else axes
    # line_reach of every column and row, reduced (numba; kernels_ref.exact_warp_bounds is
    # the numpy form, which the tests hold it to).
    at = (float(k.nearest_depth), float(k.base), float(k.k3), float(k.min_den), TABLE_SLACK)
    x_lo, x_hi, x_any = reach_bounds(xs, ax, col_lo, col_hi, *at)
    y_lo, y_hi, y_any = reach_bounds(ys, ay, row_lo, row_hi, *at)
    if not (x_any and y_any):
        return -0.5, -0.5, -0.5, -0.5
    return float(x_lo), float(y_lo), float(x_hi), float(y_hi)


def line_reach(
    pos: np.ndarray, disp: np.ndarray, d_lo: np.ndarray, d_hi: np.ndarray, k: Coefficients
) -> tuple[np.ndarray, np.ndarray]:
    """Where each line's samples can land along one axis (source texel units, NaN for a
    line without kept samples): at pos + disp·r(d), r(d) = (d − base)/(1 + k3 (d − base))
    monotone in d, so between its shallowest kept sample's and its deepest's (widened by
    TABLE_SLACK)."""
    # (In float64 whatever the depths' type, as kernels.reach_bounds computes it.)
    d_lo, d_hi = np.asarray(d_lo, np.float64), np.asarray(d_hi, np.float64)
    with np.errstate(all="ignore"):
        lo = np.clip(np.maximum(d_lo, k.nearest_depth) - TABLE_SLACK, 0.0, 1.0)
        hi = np.where(d_hi >= k.nearest_depth, np.clip(d_hi + TABLE_SLACK, 0.0, 1.0), np.nan)
        a = pos + disp * _bounded_ratio(k, lo)
        b = pos + disp * _bounded_ratio(k, hi)
    return np.fmin(a, b), np.fmax(a, b)


def enlarged_canvas(
    k: Coefficients,
    w: int,
    h: int,
    cap: int | None = None,
    extent: SurfaceExtent | None = None,
    grid: float = 1.0,
    axes: tuple[np.ndarray, np.ndarray] | None = None,
) -> Canvas:
    """The canvas that holds the pre-warped surface.

    Normally texels of ``grid`` source texels (1; ½ in close-ups, 2 or 4 far away: see
    ``grid_for_view``) aligned to the source grid, so a view straight on is the identity.
    Tiny textures get finer texels — at least MIN_CANVAS_TEXELS across — or a surface
    warped to less than a texel would fall between texel centres and vanish; a canvas that
    would exceed the cap gets coarser ones. ``axes`` as ``warp_bounds``'.
    """
    x0, y0, x1, y1 = warp_bounds(k, w, h, extent, axes)
    if cap is None:
        cap = min(max(CANVAS_SCALE_CAP * max(w, h), 64), CANVAS_MAX_TEXELS)
    small = min(w, h)
    if small >= MIN_CANVAS_TEXELS:
        # Texel col covers [c·g − ½, (c+1)·g − ½]: cell edges fall on the quad's edges (and,
        # for g = 1, centres on the source texels), so coverage — decided by the nearest
        # texel — ends exactly at the quad's edge on any grid. Take every cell meeting [x0, x1].
        g = grid
        cx0, cx1 = math.floor((x0 + 0.5) / g), math.ceil((x1 + 0.5) / g) - 1
        cy0, cy1 = math.floor((y0 + 0.5) / g), math.ceil((y1 + 0.5) / g) - 1
        nw, nh = cx1 - cx0 + 1, cy1 - cy0 + 1
        if nw <= cap and nh <= cap:
            return Canvas(
                ox=(cx0 + 0.5) * g - 0.5,
                oy=(cy0 + 0.5) * g - 0.5,
                pitch=g,
                width=int(nw),
                height=int(nh),
            )
        pitch = max((x1 - x0) / cap, (y1 - y0) / cap)
    else:
        pitch = max(small / MIN_CANVAS_TEXELS, (x1 - x0) / cap, (y1 - y0) / cap)
    nw = max(1, min(cap, math.ceil((x1 - x0) / pitch)))
    nh = max(1, min(cap, math.ceil((y1 - y0) / pitch)))
    return Canvas(ox=x0 + 0.5 * pitch, oy=y0 + 0.5 * pitch, pitch=pitch, width=nw, height=nh)


def depth_table(k: Coefficients, levels: int = 256) -> np.ndarray:
    """The paper's constant table for quantised depth: r(d) for d = q/(levels−1).

    The paper tabulates k1 d, k2 d and 1/(1 + k3 d); with the displacement form one
    table of r(d) = d/(1 + k3 d) suffices (x_i = x + ax·table[q]; with the signed depth of
    a warp plane at ``base``, (d − base)/(1 + k3 (d − base))). Entries of dropped samples
    (behind the eye, ``Coefficients.min_den``) are NaN, which the kernel reads as "drop".
    """
    return k.ratio(np.arange(levels, dtype=np.float64) / (levels - 1))


# --- only what the view needs -----------------------------------------------------------------


def frustum_footprint(
    relief: Relief, eye: np.ndarray, corner_rays: np.ndarray, origin: np.ndarray | None = None
) -> tuple[float, float, float, float] | None:
    """Where the view frustum meets the capture plane (or the relief's parallel plane
    through ``origin``), as a box in source texel units (x right, y down, like the canvas);
    None when some edge of the frustum never meets the plane in front of the eye (the
    footprint is unbounded: nothing to clip by).

    ``corner_rays``: the frustum's four corner directions (world). The frustum is convex,
    so its section by the plane is the hull of where those four rays meet it.
    """
    n = relief.plane_normal
    w, h = relief.size
    origin = relief.origin if origin is None else origin
    o = origin - eye
    den = corner_rays @ n
    if (den == 0.0).any():
        return None
    t = float(o @ n) / den
    if not (t > 0.0).all():
        return None
    rel = t[:, None] * corner_rays - o  # (4, 3): where each ray meets the plane, from origin
    # (s, t) of the four points at once (u and v need not be orthogonal).
    st = np.linalg.lstsq(np.column_stack([relief.u_axis, relief.v_axis]), rel.T, rcond=None)[0]
    xs, ys = st[0] * w - 0.5, (1.0 - st[1]) * h - 0.5
    return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


# Canvas texels kept beyond the footprint: the reconstruction reads a texel's neighbours.
_FOOTPRINT_MARGIN = 2


def clip_canvas(cv: Canvas, box: tuple[float, float, float, float]) -> Canvas | None:
    """The canvas cut down to the texels a view of ``box`` can read (same pitch, same grid,
    so every kept texel holds what it held); None when nothing is left."""
    x0, y0, x1, y1 = box
    m = _FOOTPRINT_MARGIN
    c0 = max(0, math.floor((x0 - cv.ox) / cv.pitch) - m)
    r0 = max(0, math.floor((y0 - cv.oy) / cv.pitch) - m)
    c1 = min(cv.width - 1, math.ceil((x1 - cv.ox) / cv.pitch) + m)
    r1 = min(cv.height - 1, math.ceil((y1 - cv.oy) / cv.pitch) + m)
    if c1 < c0 or r1 < r0:
        return None
    return Canvas(
        ox=cv.ox + c0 * cv.pitch,
        oy=cv.oy + r0 * cv.pitch,
        pitch=cv.pitch,
        width=c1 - c0 + 1,
        height=r1 - r0 + 1,
    )


GRIDS = (0.5, 1.0, 2.0, 4.0)  # canvas texels per source texel the view may choose


def grid_for_view(relief: Relief, eye: np.ndarray, pixels_per_radian: float) -> float:
    """The canvas grid for this view, from the face's on-screen texel size where it is
    nearest the eye: ½ (twice as fine, interpolated) when a source texel covers 2 pixels or
    more, 1 down to ¼ pixel, then 2 and (below ⅛ pixel) 4 — a finer grid in close-ups so
    the offset map is not blocky, a coarser one for a face small on screen. (Coarser costs
    accuracy — it decimates the warped samples — so it starts only well below a pixel.)"""
    u, v = relief.u_axis, relief.v_axis
    w, h = relief.size
    st = np.linalg.lstsq(np.column_stack([u, v]), eye - relief.origin, rcond=None)[0]
    s, t = np.clip(st, 0.0, 1.0)
    nearest = relief.origin + s * u + t * v
    dist = _length(eye - nearest)
    texel = min(_length(u) / w, _length(v) / h)
    ppt = pixels_per_radian * texel / max(dist, 1e-12)
    if ppt >= 2.0:
        return 0.5
    if ppt >= 0.25:
        return 1.0
    return 2.0 if ppt >= 0.125 else 4.0
