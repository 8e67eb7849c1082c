"""Whether a face's last pre-warp can stand for this frame's eye (reuse across frames).

A face's offset map holds, at each canvas texel, the source texel seen there. For another
eye every sample lands elsewhere on the canvas — by equations 1–2, sample (x, y) at depth
d lands at (x + ax(x)·r(d), y + ay(y)·r(d)) — and the map a new warp would make differs
from the kept one only where samples moved. ``canvas_motion`` bounds that move exactly:
the farthest any point of the face's slab lands from where the kept warp put it, in
canvas texels along either axis; ``screen_motion`` turns it into pixels, seen from the
canvas' nearest point (a distant face's canvas texels are far below a pixel: counted in
texels, a slow orbit moves an object's deep faces 1.6 texels a frame at any distance).

A map is kept while that stays within a tolerance, and while the part of its canvas the
view needs was pre-warped (the view may have cut it). Drawing it is self-consistent
whatever the eye — the fragment shader rebuilds each point from the source coordinates
and depth the map holds — so a kept map is at worst a fraction of a pixel late, never
torn. Its canvas need not hold the new view's: every kept sample lies within it, and
every new one within the tolerance of a kept one.
"""

from __future__ import annotations

import math

import numpy as np

from relief_core.prewarp import TABLE_SLACK, FaceWarp, padded_positions
from relief_core.scene import Relief, SurfaceExtent


def canvas_motion(old: FaceWarp, new: FaceWarp, extent: SurfaceExtent) -> float:
    """The largest distance, in canvas texels along either axis, between where ``old`` and
    ``new`` put any sample of the face; inf where the two warps are not onto one plane on
    one grid, or a sample is dropped by either (at or behind the eye's plane).

    Along x the move is Δ(x, d) = ax'(x)·r'(d) − ax(x)·r(d) — x itself cancels — with ax
    linear in x: over each padded source column (its samples at x ± ½, contour samples
    included, and in its depth range, ``extent.lines``; without them, the slab: the
    extent's rectangle and depth range) the largest |Δ| is at an end of x, and at an end
    of d or where the difference of the two ratios e/(1 + k e) (e = d − base) is
    stationary, which solves a linear equation (``_largest_differences``). Likewise along
    y, row by row."""
    if _same_equations(old, new):
        return 0.0
    a, b = old.coeffs, new.coeffs
    if old.cross is not None or new.cross is not None:
        return math.inf  # (a neighbour's plane: kept only for the same lines)
    if (a.base, a.min_den, old.canvas.pitch) != (b.base, b.min_den, new.canvas.pitch):
        return math.inf
    w, h = old.width, old.height
    if extent.lines is not None:
        col_lo, col_hi, row_lo, row_hi = (np.asarray(v, np.float64) for v in extent.lines)
        xs, ys = padded_positions(w), padded_positions(h)
    else:
        col_lo = row_lo = np.array([extent.d0, extent.d0])
        col_hi = row_hi = np.array([extent.d1, extent.d1])
        xs, ys = np.array([extent.x0, extent.x1]), np.array([extent.y0, extent.y1])
    worst = 0.0
    # ax(x) = w·k1 − k3·(x + ½), ay(y) = h·(k3 − k2) − k3·(y + ½) (prewarp.face_warp).
    for pos, lo, hi, axis in ((xs, col_lo, col_hi, 0), (ys, row_lo, row_hi, 1)):
        e0 = np.clip(lo - TABLE_SLACK, 0.0, 1.0) - a.base
        e1 = np.clip(hi + TABLE_SLACK, 0.0, 1.0) - a.base
        held = np.isfinite(e0) & np.isfinite(e1)  # (lines without samples: NaN)
        e0, e1 = e0[held], e1[held]
        for k in (a.k3, b.k3):
            if np.any(np.minimum(1.0 + k * e0, 1.0 + k * e1) <= a.min_den):
                return math.inf
        for x in (pos[held] - 0.5, pos[held] + 0.5):
            if axis == 0:
                da, db = w * a.k1 - a.k3 * (x + 0.5), w * b.k1 - b.k3 * (x + 0.5)
            else:
                da = h * (a.k3 - a.k2) - a.k3 * (x + 0.5)
                db = h * (b.k3 - b.k2) - b.k3 * (x + 0.5)
            if x.size:
                worst = max(worst, float(_largest_differences(db, b.k3, da, a.k3, e0, e1).max()))
    return worst / old.canvas.pitch


def _largest_differences(
    p: np.ndarray, kp: float, q: np.ndarray, kq: float, e0: np.ndarray, e1: np.ndarray
) -> np.ndarray:
    """Per line, max |p·e/(1 + kp·e) − q·e/(1 + kq·e)| over e in [e0, e1], both denominators
    positive there. The derivative p/(1 + kp·e)² − q/(1 + kq·e)² vanishes where
    √(p/q)·(1 + kq·e) = ±(1 + kp·e) (p·q > 0): at most two points, each linear in e."""

    def f(e: np.ndarray) -> np.ndarray:
        return np.abs(p * e / (1.0 + kp * e) - q * e / (1.0 + kq * e))

    best = np.maximum(f(e0), f(e1))
    same_sign = p * q > 0.0
    with np.errstate(all="ignore"):
        s = np.sqrt(np.where(same_sign, p / q, 0.0))
        for sign in (1.0, -1.0):
            den = s * kq - sign * kp
            e = (sign - s) / den
            inside = same_sign & (den != 0.0) & (e0 < e) & (e < e1)
            best = np.where(inside, np.maximum(best, f(np.where(inside, e, e0))), best)
    return best


def _sees_only_kept(new: FaceWarp, kept: FaceWarp) -> bool:
    """Whether the part of the kept warp's canvas that the new view needs (its view-cut
    canvas, within the kept drawn one) lies within what the kept warp pre-warped. Beyond
    the kept drawn canvas nothing is needed: the kept warp's samples all lie inside it, and
    the new view's within the tolerance of them."""
    x0, y0, x1, y1 = new.canvas.extent()
    d0, e0, d1, e1 = kept.drawn_canvas.extent()
    c0, f0, c1, f1 = kept.canvas.extent()
    x0, y0, x1, y1 = max(x0, d0), max(y0, e0), min(x1, d1), min(y1, e1)
    slack = 1e-9 * max(1.0, abs(d0), abs(e0), abs(d1), abs(e1))
    if x1 <= x0 or y1 <= y0:
        return True  # (the view needs none of the kept canvas)
    return x0 >= c0 - slack and y0 >= f0 - slack and x1 <= c1 + slack and y1 <= f1 + slack


def nearest_distance(fw: FaceWarp, relief: Relief, eye: np.ndarray) -> float:
    """The eye's distance to the nearest point of the drawn canvas (a rectangle on the
    plane the face is warped onto): the plane's distance where the eye's foot on it lies
    inside, else the nearest of its four edges."""
    corners = fw.quad_from_eye(relief, eye)  # relative to the eye: (−½,−½), (W,−½), (−½,H), (W,H)
    a, b, c = corners[0], corners[1], corners[2]
    eu, ev = b - a, c - a
    # The foot of the eye (the origin here) on the plane, in the rectangle's (s, t).
    gram = np.array([[eu @ eu, eu @ ev], [eu @ ev, ev @ ev]])
    s, t = np.linalg.solve(gram, -np.array([a @ eu, a @ ev]))
    if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
        return float(np.linalg.norm(a + s * eu + t * ev))
    ring = corners[[0, 1, 3, 2]]
    best = math.inf
    for p, q in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        e = q - p
        k = min(max(-(p @ e) / (e @ e), 0.0), 1.0)
        best = min(best, float(np.linalg.norm(p + k * e)))
    return best


def screen_motion(
    kept: FaceWarp, new: FaceWarp, relief: Relief, eye: np.ndarray, gain: float
) -> float:
    """A bound, in pixels, on how far any point of the face is drawn from where a fresh warp
    would draw it when the warp made for ``kept`` is drawn for the eye of ``new``: the
    canvas motion (``canvas_motion``) as a length on the plane, seen from the canvas'
    nearest point. ``gain``: the view's pixels per radian at the frame's edge, where
    perspective magnifies most (f / cos² of the half-diagonal angle)."""
    texels = canvas_motion(kept, new, relief.extent)
    if texels == 0.0 or not math.isfinite(texels):
        return texels
    # Moved at most ``texels`` along each canvas axis: a length on the plane of at most
    # that times the two axes' texel sizes together, whatever the angle between them.
    w, h = relief.size
    texel = float(np.linalg.norm(relief.u_axis)) / w + float(np.linalg.norm(relief.v_axis)) / h
    length = texels * kept.canvas.pitch * texel
    return length * gain / max(nearest_distance(new, relief, eye), 1e-300)


def still_serves(
    kept: FaceWarp, new: FaceWarp, relief: Relief, eye: np.ndarray, gain: float, tolerance: float
) -> bool:
    """Whether the offset map warped for ``kept`` can be drawn for the eye of ``new``: onto
    the same plane, every point drawn within ``tolerance`` pixels of where a fresh warp
    would draw it (``screen_motion``; 0: the eye has not moved), and the part of the kept
    canvas the new view needs pre-warped (``_sees_only_kept``)."""
    # (With no tolerance only the same equations serve: the bound is not worked out.)
    moved = not _same_equations(kept, new) and (
        tolerance <= 0.0 or screen_motion(kept, new, relief, eye, gain) > tolerance
    )
    return not moved and _sees_only_kept(new, kept)


def _same_equations(kept: FaceWarp, new: FaceWarp) -> bool:
    """Whether the two warps put every sample at the same place: one eye — on the face's
    own plane the same coefficients, on a neighbour's (prewarp.CrossPlane) the same lines."""
    if kept.cross is not None or new.cross is not None:
        return (
            kept.cross is not None
            and new.cross is not None
            and np.array_equal(kept.cross.lines, new.cross.lines)
            and np.array_equal(kept.cross.corners, new.cross.corners)
        )
    return kept.coeffs == new.coeffs and kept.canvas.pitch == new.canvas.pitch
