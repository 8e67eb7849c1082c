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

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the maths needs no scene loader, and meshes.py imports this module
    from relief_core.scene import Relief

# The pre-warped canvas never grows past this many texels per axis (nor past
# CANVAS_SCALE_CAP times the texture); beyond, its texels grow instead. Views
# with the eye almost on the capture plane would otherwise ask for unbounded canvases.
CANVAS_SCALE_CAP = 4
CANVAS_MAX_TEXELS = 4096
# Textures smaller than this on a side are pre-warped into finer canvas texels.
MIN_CANVAS_TEXELS = 16


@dataclass(frozen=True)
class Coefficients:
    """k1, k2, k3 of equations 1–2 for one relief and one eye (None when culled)."""

    k1: float
    k2: float
    k3: float


def coefficients(relief: Relief, eye: np.ndarray, cull: bool = True) -> Coefficients | None:
    """k1..k3, or None when the eye does not see the capture side (DESIGN.md's culling rule).

    With c = origin − eye decomposed on (u_axis, v_axis, n = u×v) as (c_u, c_v, c_n) and
    depth_axis as (f_u, f_v, f_n): k3 = f_n / c_n, k1 = f_u − c_u k3, k2 = f_v − c_v k3 —
    the paper's triple-product ratios, written so no triple product is recomputed.
    """
    a, b, f = relief.u_axis, relief.v_axis, relief.depth_axis
    n = np.cross(a, b)
    c = relief.origin - np.asarray(eye, dtype=np.float64)
    basis = np.column_stack([a, b, n])
    cu, cv, cn = np.linalg.solve(basis, c)
    fu, fv, fn = np.linalg.solve(basis, f)
    # Visible iff dot(eye - origin, n) and dot(depth_axis, n) have opposite signs,
    # i.e. c_n and f_n have the same sign. On the plane (c_n == 0) it is culled.
    # cull=False (tests of the kernels' robustness) keeps the far side, k3 < 0.
    with np.errstate(over="ignore", divide="ignore"):  # the eye a hair off the plane
        k3 = fn / cn
    if cn == 0.0 or (cull and not cn * fn > 0.0) or not math.isfinite(k3):
        return None
    return Coefficients(k1=fu - cu * k3, k2=fv - cv * k3, k3=k3)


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
    """Equations 1–2 as printed: pre-warped (u_i, v_i) in the relief's (s, t) coordinates."""
    den = 1.0 + k.k3 * d
    return (s + k.k1 * d) / den, (t + k.k2 * d) / den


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
class FaceWarp:
    """Everything the kernels need for one relief in one view."""

    coeffs: Coefficients
    width: int  # source texels
    height: int
    ax: np.ndarray  # float64 (W+2,): x-displacement per unit d·r at the padded sample columns
    ay: np.ndarray  # float64 (H+2,)
    canvas: Canvas
    split_x: int  # number of padded columns left of the epipole (walked left → right)
    split_y: int  # number of padded rows above the epipole (walked top → down)
    # With the canvas cut to the view (clip_canvas): the whole canvas, which is still the
    # quad drawn, so every fragment interpolates exactly what it would without the cut.
    drawn: Canvas | None = None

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
    def epipole(self) -> tuple[float, float]:
        """The epipole in texel units (may be huge when k3 is tiny)."""
        k = self.coeffs
        return (self.width * k.k1 / k.k3 - 0.5, self.height * (1.0 - k.k2 / k.k3) - 0.5)


def padded_positions(n: int) -> np.ndarray:
    """Sample positions along one axis: the half-texel border, every texel centre, the border.

    DESIGN.md clamps the surface to the edge samples in the half-texel border, so the
    border edges are samples too (with the edge depth): the warp then covers the whole quad.
    """
    xs = np.empty(n + 2)
    xs[0], xs[1:-1], xs[-1] = -0.5, np.arange(n), n - 0.5
    return xs


def face_warp(
    relief: Relief,
    eye: np.ndarray,
    *,
    canvas_cap: int | None = None,
    cull: bool = True,
    grid: float = 1.0,
) -> FaceWarp | None:
    """Coefficients, displacement factors, sheet splits and the enlarged canvas; None if culled."""
    k = coefficients(relief, eye, cull)
    if k is None:
        return None
    w, h = relief.size
    xs, ys = padded_positions(w), padded_positions(h)
    ax = w * k.k1 - k.k3 * (xs + 0.5)
    ay = h * (k.k3 - k.k2) - k.k3 * (ys + 0.5)
    canvas = enlarged_canvas(k, w, h, canvas_cap, relief.extent(), grid)
    # Occlusion-compatible order: samples far from the epipole first. Left of e_x,
    # ax·k3 > 0 (displacement toward +x); the walk flips for k3 < 0 in the kernel.
    sx = int(np.count_nonzero(ax * np.sign(k.k3) > 0.0))
    sy = int(np.count_nonzero(ay * np.sign(k.k3) > 0.0))
    return FaceWarp(
        coeffs=k, width=w, height=h, ax=ax, ay=ay, canvas=canvas, split_x=sx, split_y=sy
    )


@dataclass(frozen=True)
class SurfaceExtent:
    """Where a relief's surface can be: a rectangle of the source (texel units, the
    half-texel border included) and a depth range. The whole quad and [0, 1] always do;
    an object face's coverage and depths are usually far smaller.

    ``lines``, when known, holds each padded sample column's and row's depth range over its
    valid samples — (col_lo, col_hi, row_lo, row_hi), NaN where a line has none — from
    which the pre-warped samples' bounding box follows exactly (see ``warp_bounds``).
    """

    x0: float
    y0: float
    x1: float
    y1: float
    d0: float
    d1: float
    lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, compare=False
    )

    @staticmethod
    def whole(w: int, h: int) -> SurfaceExtent:
        return SurfaceExtent(-0.5, -0.5, w - 0.5, h - 0.5, 0.0, 1.0)


def surface_extent(depth: np.ndarray, mask: np.ndarray | None = None) -> SurfaceExtent:
    """The tightest SurfaceExtent of a relief's valid samples (computed once per relief)."""
    h, w = depth.shape
    valid = np.ones_like(depth, bool) if mask is None else mask
    if not valid.any():
        return SurfaceExtent(-0.5, -0.5, -0.5, -0.5, 0.0, 0.0)
    rows, cols = np.nonzero(valid.any(axis=1))[0], np.nonzero(valid.any(axis=0))[0]
    # The padded samples the kernel warps: the border ones carry the edge texels' depth.
    dp = np.where(np.pad(valid, 1, mode="edge"), np.pad(depth, 1, mode="edge"), np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN lines: no samples there
        lines = (
            np.nanmin(dp, axis=0),
            np.nanmax(dp, axis=0),
            np.nanmin(dp, axis=1),
            np.nanmax(dp, axis=1),
        )
    # A valid texel's surface reaches half a texel beyond its centre (to the next
    # centre, or the quad's clamped border).
    d = depth[valid]
    return SurfaceExtent(
        max(cols[0] - 1.0, -0.5),
        max(rows[0] - 1.0, -0.5),
        min(cols[-1] + 1.0, w - 0.5),
        min(rows[-1] + 1.0, h - 0.5),
        float(d.min()),
        float(d.max()),
        lines,
    )


def warp_bounds(
    k: Coefficients, w: int, h: int, extent: SurfaceExtent | None = None
) -> tuple[float, float, float, float]:
    """Bounds of the pre-warped surface: the extent's corners at its nearest and deepest d.

    The warp is a radial scaling about the epipole by 1/(1 + k3 d), monotone in d, so
    the image of the extent at any depth in [d0, d1] lies in the hull of those 8 points.
    (With the eye behind the plane, k3 < 0, samples near 1 + k3 d = 0 fly off to
    infinity; the bound then stops at a large finite scale and the canvas cap does the rest.)
    """
    e = extent or SurfaceExtent.whole(w, h)
    if e.lines is not None:
        return _exact_warp_bounds(k, w, h, e.lines)
    xs = np.array([e.x0, e.x1])
    ys = np.array([e.y0, e.y1])
    ax = w * k.k1 - k.k3 * (xs + 0.5)
    ay = h * (k.k3 - k.k2) - k.k3 * (ys + 0.5)
    px, py = [], []
    for d in (e.d0, e.d1):
        dr = d / max(1.0 + k.k3 * d, 1e-6)
        px.append(xs + ax * dr)
        py.append(ys + ay * dr)
    px_a, py_a = np.concatenate(px), np.concatenate(py)
    return float(px_a.min()), float(py_a.min()), float(px_a.max()), float(py_a.max())


# Half a level of 8-bit depth: the quantised-depth tables may move a sample by that much.
_TABLE_SLACK = 0.5 / 255.0


def _exact_warp_bounds(
    k: Coefficients, w: int, h: int, lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
) -> tuple[float, float, float, float]:
    """The bounding box of the pre-warped samples themselves.

    A sample of padded column a lands at x = xs[a] + ax[a]·r(d), r(d) = d/(1 + k3 d)
    monotone in d: over the column's samples x is extreme at its shallowest or deepest one.
    Likewise y per row. The fills interpolate between samples, so nothing lands outside —
    for an object face about half the canvas of the slab corners' bound.
    """
    col_lo, col_hi, row_lo, row_hi = lines
    xs, ys = padded_positions(w), padded_positions(h)
    ax = w * k.k1 - k.k3 * (xs + 0.5)
    ay = h * (k.k3 - k.k2) - k.k3 * (ys + 0.5)
    x_lo, x_hi = line_reach(xs, ax, col_lo, col_hi, k.k3)
    y_lo, y_hi = line_reach(ys, ay, row_lo, row_hi, k.k3)
    if not (np.isfinite(x_lo).any() and np.isfinite(y_lo).any()):
        return -0.5, -0.5, -0.5, -0.5
    return (
        float(np.nanmin(x_lo)),
        float(np.nanmin(y_lo)),
        float(np.nanmax(x_hi)),
        float(np.nanmax(y_hi)),
    )


def line_reach(
    pos: np.ndarray, disp: np.ndarray, d_lo: np.ndarray, d_hi: np.ndarray, k3: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where each line's samples can land along one axis (source texel units, NaN for a
    line without samples): at pos + disp·r(d), r(d) = d/(1 + k3 d) monotone in d, so
    between its shallowest sample's and its deepest's (widened by _TABLE_SLACK)."""
    with np.errstate(all="ignore"):
        r_lo = np.clip(d_lo - _TABLE_SLACK, 0.0, 1.0)
        r_hi = np.clip(d_hi + _TABLE_SLACK, 0.0, 1.0)
        a = pos + disp * (r_lo / np.maximum(1.0 + k3 * r_lo, 1e-6))
        b = pos + disp * (r_hi / np.maximum(1.0 + k3 * r_hi, 1e-6))
    return np.fmin(a, b), np.fmax(a, b)


def enlarged_canvas(
    k: Coefficients,
    w: int,
    h: int,
    cap: int | None = None,
    extent: SurfaceExtent | None = None,
    grid: float = 1.0,
) -> Canvas:
    """The canvas that holds the pre-warped surface.

    Normally texels of ``grid`` source texels (1; ½ in close-ups, 2 or 4 far away: see
    ``grid_for_view``) aligned to the source grid, so a view straight on is the identity.
    Tiny textures get finer texels — at least MIN_CANVAS_TEXELS across — or a surface
    warped to less than a texel would fall between texel centres and vanish; a canvas that
    would exceed the cap gets coarser ones.
    """
    x0, y0, x1, y1 = warp_bounds(k, w, h, extent)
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


def depth_table(k3: float, levels: int = 256) -> np.ndarray:
    """The paper's constant table for quantised depth: d/(1 + k3 d) for d = q/(levels−1).

    The paper tabulates k1 d, k2 d and 1/(1 + k3 d); with the displacement form one
    table of d·r suffices (x_i = x + ax·table[q]). Entries where 1 + k3 d ≤ 0 (the
    sample is behind the eye) are −1, which the kernel reads as "drop this sample".
    """
    d = np.arange(levels, dtype=np.float64) / (levels - 1)
    den = 1.0 + k3 * d
    out = np.full(levels, -1.0)
    ok = den > DENOMINATOR_EPS
    out[ok] = d[ok] / den[ok]
    return out


# A sample whose 1 + k3·d is at most this is at or behind the eye's plane: dropped.
DENOMINATOR_EPS = 1e-12


# --- only what the view needs -----------------------------------------------------------------


def frustum_footprint(
    relief: Relief, eye: np.ndarray, corner_rays: np.ndarray
) -> tuple[float, float, float, float] | None:
    """Where the view frustum meets the capture plane, as a box in source texel units
    (x right, y down, like the canvas); None when some edge of the frustum never meets the
    plane in front of the eye (the footprint is unbounded: nothing to clip by).

    ``corner_rays``: the frustum's four corner directions (world). The frustum is convex,
    so its section by the plane is the hull of where those four rays meet it.
    """
    u, v = relief.u_axis, relief.v_axis
    n = np.cross(u, v)
    w, h = relief.size
    o = relief.origin - eye
    pts = []
    for ray in corner_rays:
        den = float(ray @ n)
        if den == 0.0:
            return None
        t = float(o @ n) / den
        if not t > 0.0:
            return None
        rel = eye + t * ray - relief.origin
        s, tt = np.linalg.lstsq(np.column_stack([u, v]), rel, rcond=None)[0]
        pts.append((s * w - 0.5, (1.0 - tt) * h - 0.5))
    xs, ys = zip(*pts, strict=True)
    return min(xs), min(ys), max(xs), max(ys)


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
    dist = float(np.linalg.norm(eye - nearest))
    texel = min(float(np.linalg.norm(u)) / w, float(np.linalg.norm(v)) / h)
    ppt = pixels_per_radian * texel / max(dist, 1e-12)
    if ppt >= 2.0:
        return 0.5
    if ppt >= 0.25:
        return 1.0
    return 2.0 if ppt >= 0.125 else 4.0
