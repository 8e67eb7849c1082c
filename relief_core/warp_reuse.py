"""Whether a face's last pre-warp can stand for this frame's eye (issue: reuse across frames).

A face's offset map holds, at each canvas texel, the source texel seen there. For another
eye every sample lands elsewhere on the canvas — by equations 1–2, sample (x, y) at depth
d lands at (x + ax(x)·r(d), y + ay(y)·r(d)) — and the map a new warp would make differs
from the kept one only where samples moved. ``canvas_motion`` bounds that move exactly:
the farthest any point of the face's slab lands from where the kept warp put it, in
canvas texels along either axis. A map is kept while that stays within a tolerance, and
while the canvas the view needs lies within the kept one; drawing it is self-consistent
whatever the eye (the fragment shader rebuilds each point from the source coordinates and
depth the map holds), so a kept map is at worst a fraction of a texel late, never torn.
"""

from __future__ import annotations

import math

import numpy as np

from relief_core.prewarp import Canvas, FaceWarp
from relief_core.scene import SurfaceExtent


def canvas_motion(old: FaceWarp, new: FaceWarp, extent: SurfaceExtent) -> float:
    """The largest distance, in canvas texels along either axis, between where ``old`` and
    ``new`` put any point of the slab ``extent`` (source rectangle × depth range); inf where
    the two warps are not onto one plane on one grid, or a point of the slab is dropped by
    either (at or behind the eye's plane).

    Along x the move is Δ(x, d) = ax'(x)·r'(d) − ax(x)·r(d) — x itself cancels — with ax
    linear in x, so for each d the largest |Δ| is at an end of [x0, x1]; along d each end's
    Δ is a difference of two ratios e/(1 + k e) (e = d − base), whose stationary points
    solve a linear equation (``_largest_difference``). Likewise along y."""
    if old.cross is not None or new.cross is not None:
        # A neighbour's plane (prewarp.CrossPlane): kept only for the same lines, where the
        # eye has not moved.
        same = (
            old.cross is not None
            and new.cross is not None
            and np.array_equal(old.cross.lines, new.cross.lines)
            and np.array_equal(old.cross.corners, new.cross.corners)
        )
        return 0.0 if same else math.inf
    a, b = old.coeffs, new.coeffs
    if (a.base, a.min_den, old.canvas.pitch) != (b.base, b.min_den, new.canvas.pitch):
        return math.inf
    e0, e1 = extent.d0 - a.base, extent.d1 - a.base
    for k in (a.k3, b.k3):
        if min(1.0 + k * e0, 1.0 + k * e1) <= a.min_den:
            return math.inf
    w, h = old.width, old.height
    worst = 0.0
    # ax(x) = w·k1 − k3·(x + ½), ay(y) = h·(k3 − k2) − k3·(y + ½) (prewarp.face_warp).
    for x in (extent.x0, extent.x1):
        da, db = w * a.k1 - a.k3 * (x + 0.5), w * b.k1 - b.k3 * (x + 0.5)
        worst = max(worst, _largest_difference(db, b.k3, da, a.k3, e0, e1))
    for y in (extent.y0, extent.y1):
        da, db = h * (a.k3 - a.k2) - a.k3 * (y + 0.5), h * (b.k3 - b.k2) - b.k3 * (y + 0.5)
        worst = max(worst, _largest_difference(db, b.k3, da, a.k3, e0, e1))
    return worst / old.canvas.pitch


def _largest_difference(p: float, kp: float, q: float, kq: float, e0: float, e1: float) -> float:
    """max |p·e/(1 + kp·e) − q·e/(1 + kq·e)| over e in [e0, e1], both denominators positive
    there. The derivative p/(1 + kp·e)² − q/(1 + kq·e)² vanishes where
    √(p/q)·(1 + kq·e) = ±(1 + kp·e) (p·q > 0): at most two points, each linear in e."""

    def f(e: float) -> float:
        return abs(p * e / (1.0 + kp * e) - q * e / (1.0 + kq * e))

    best = max(f(e0), f(e1))
    if p * q > 0.0:
        s = math.sqrt(p / q)
        for sign in (1.0, -1.0):
            den = s * kq - sign * kp
            if den != 0.0:
                e = (sign - s) / den
                if e0 < e < e1:
                    best = max(best, f(e))
    return best


def _within(inner: Canvas, outer: Canvas) -> bool:
    """Whether canvas ``inner`` lies within ``outer`` (both on one pitch)."""
    a, b = inner.extent(), outer.extent()
    slack = 1e-9 * max(1.0, *map(abs, b))
    return (
        a[0] >= b[0] - slack
        and a[1] >= b[1] - slack
        and a[2] <= b[2] + slack
        and a[3] <= b[3] + slack
    )


def still_serves(kept: FaceWarp, new: FaceWarp, extent: SurfaceExtent, tolerance: float) -> bool:
    """Whether the offset map warped for ``kept`` can be drawn for the eye of ``new``: onto
    the same plane, every point of the slab within ``tolerance`` canvas texels of where it
    was warped to (0: the eye has not moved), and the canvas — drawn and view-cut — that
    the new view needs inside the kept one."""
    if canvas_motion(kept, new, extent) > tolerance:
        return False
    return _within(new.drawn_canvas, kept.drawn_canvas) and _within(new.canvas, kept.canvas)
