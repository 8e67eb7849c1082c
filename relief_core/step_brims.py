"""Where a sheet ends at a step, its half-texel brim in the offset map (an object's face).

The walk fills a canvas line only between joined samples, so at a step — a nearer sheet's
last sample beside a deeper one it is not joined to — the nearer sheet's coverage stops at
that sample, not half a texel beyond it as the geometry conventions say. The canvas texels
just past it hold the deeper sheet; where they are one sheet with their neighbours, the
pixels there are drawn from them with no ray cast (relief_offset.frag.glsl), and where they
are not, the pixel's ray is searched near their samples only. Either way the nearer sheet's
end showed as dots of the surface behind: the figure's ring seen from 35° above, eight or
nine a view on every other pixel row.

So after the warp, a canvas texel whose source point, extrapolated from the two texels
before it along a canvas axis (one sheet: their depths within the joining threshold), lies
past a nearer sheet's last texel but before where that sheet ends takes that point, joined
to nothing: its quads then go to the contour rays, which place the end where it is
(``edge_reach``). The end must be known:

- along the axis the point moves most, the texel nearest it must be the sheet's last that
  way. Where the sheet goes on in its source but its canvas image ends, it has folded over
  out of sight (a silhouette) and the point is not on it: taken as a brim, it hid the
  deeper surface's sample that the rays needed there (a dotted crack along the figure's
  body over its base, seen from below);
- that texel must be flat there, its end (``edge_reach.flat_reaches``) reaching the point.
  At a round end (a rod's side seen from above) the half-texel rule stands in front of the
  true silhouette, and a brim there drew the rods a pixel wider.

``brims`` is the numba kernel, ``brims_ref`` the plain numpy reference the tests compare it
with, and ``prewarp_brims.comp.glsl`` the GPU pre-warp's. Each reads the canvas as the warp
left it (every texel's neighbours before any brim is written).
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit, prange

from relief_core.edge_reach import FAR, STEPS, quantised

# Compiled without numba's reference counting, the helpers inlined: a helper that takes an
# array pays an atomic increment and decrement per call (docs/speed.md, "What the links
# cost"), here per canvas texel — the pass took 1.4 ms on a 280×344 canvas with them. No
# fastmath: the decisions must be the numpy reference's to the bit.
_KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False, "nogil": True}
_HELPER = {**_KERNEL, "inline": "always"}

# A covered texel joined to neither neighbour (kernels.link_coverage with no links).
LONE_COVERAGE = 0.625
EMPTY_DEPTH = 4.0  # a source depth above this holds no surface (the depth texture's 8)
# An extrapolation that moves less than this (texels) along an axis does not go past a
# texel along it.
STILL = 0.1


def source_table(
    depth: np.ndarray, mask: np.ndarray | None, reach: np.ndarray | None
) -> np.ndarray:
    """H×W×5 float32: each source texel's depth (8 where empty) and its four flat sheet
    ends (+x, -x, +y, -y; FAR where none is known), quantised as the depth texture holds
    them (edge_reach.packed), so that the CPU and the GPU pre-warp decide alike."""
    h, w = depth.shape
    out = np.empty((h, w, 5), np.float32)
    out[:, :, 0] = depth if mask is None else np.where(mask, depth, 8.0)
    if reach is None:
        out[:, :, 1:] = FAR
    else:
        out[:, :, 1:] = quantised(reach) * (FAR / STEPS)
    return out


@njit(**_HELPER)
def _known_end(src, ni, nj, o, g, axis, thr, leading):
    """Whether a point o texels from texel (ni, nj)'s centre along ``axis``, reached moving
    g along it, lies on that texel's sheet before its end. Along the axis it moves most
    (``leading``) the texel must be the sheet's last that way, its end known and reaching
    the point; along the other, the sheet may also go on (the point moves along an edge)."""
    if abs(g) <= STILL:
        return not leading
    h, w = src.shape[0], src.shape[1]
    side = 1 if g >= 0.0 else -1
    si, sj = (ni + side, nj) if axis == 0 else (ni, nj + side)
    if 0 <= si < w and 0 <= sj < h:
        dn = src[sj, si, 0]
        if dn <= EMPTY_DEPTH and abs(dn - src[nj, ni, 0]) <= thr:
            return not leading  # the sheet goes on that way
    k = (0 if side > 0 else 1) if axis == 0 else (2 if side > 0 else 3)
    end = src[nj, ni, 1 + k]
    return end < FAR - 1e-3 and max(o * side, 0.0) <= end


@njit(**_HELPER)
def _brim_of(plane, src, y, x, thr, joined):
    """The nearest sheet's point that canvas texel (y, x) shows past an end beside it:
    (i, j, d) in source texels and depth, with d = inf where there is none. ``joined``
    (``_joined``): which of its neighbours it is linked to."""
    lines, length = plane.shape[0], plane.shape[1]
    h, w = src.shape[0], src.shape[1]
    best = (0.0, 0.0, math.inf)
    db = plane[y, x, 2]
    for k in range(4):  # from the line before, the line after, the position before, after
        if (joined >> k) & 1:
            continue  # one sheet with the texel before it that way: not past its end
        dy = 1 if k == 0 else (-1 if k == 1 else 0)
        dx = 1 if k == 2 else (-1 if k == 3 else 0)
        ay, ax, by, bx = y - dy, x - dx, y - 2 * dy, x - 2 * dx
        if not (0 <= by < lines and 0 <= bx < length):
            continue
        # A step: deeper than the texel before by more than the joining threshold.
        if plane[ay, ax, 3] <= 0.5 or not (db > plane[ay, ax, 2] + thr) or plane[by, bx, 3] <= 0.5:
            continue
        da, da2 = plane[ay, ax, 2], plane[by, bx, 2]
        if abs(da - da2) > thr:
            continue
        de = 2.0 * da - da2
        if not (db > de + thr) or de >= best[2]:
            continue
        ia, ja = plane[ay, ax, 0] * w - 0.5, plane[ay, ax, 1] * h - 0.5
        ie = 2.0 * ia - (plane[by, bx, 0] * w - 0.5)
        je = 2.0 * ja - (plane[by, bx, 1] * h - 0.5)
        ni, nj = int(math.floor(ie + 0.5)), int(math.floor(je + 0.5))
        if not (0 <= ni < w and 0 <= nj < h):
            continue
        dn = src[nj, ni, 0]
        if dn > EMPTY_DEPTH or abs(dn - de) > thr:
            continue
        lead_x = abs(ie - ia) >= abs(je - ja)
        if not _known_end(src, ni, nj, ie - ni, ie - ia, 0, thr, lead_x):
            continue
        if not _known_end(src, ni, nj, je - nj, je - ja, 1, thr, not lead_x):
            continue
        best = (ie, je, de)
    return best


@njit(**_HELPER)
def _links(c):
    """A covered texel's two link bits (kernels.link_coverage): 1 along, 2 across."""
    return int(math.floor((c - 0.5) * 8.0 + 0.5)) - 1 if c > 0.5 else 0


@njit(**_HELPER)
def _joined(plane, y, x):
    """Which neighbours covered texel (y, x) is linked to, as bits in ``_brim_of``'s order
    of the texel before it: 1 the line before, 2 the line after, 4 the position before, 8
    the position after (the links the warp recorded, kernels.link_coverage)."""
    # (by value: link_coverage is 0.625 with no link, 0.75 along, 0.875 across, 1 both)
    c = plane[y, x, 3]
    up = y > 0 and plane[y - 1, x, 3] >= 0.8
    left = x > 0 and (plane[y, x - 1, 3] == 0.75 or plane[y, x - 1, 3] == 1.0)
    along = c == 0.75 or c == 1.0
    return (1 if up else 0) | (2 if c >= 0.8 else 0) | (4 if left else 0) | (8 if along else 0)


@njit(**_HELPER)
def _drop_link(plane, y, x, bit):
    if plane[y, x, 3] > 0.5:
        plane[y, x, 3] = 0.5 + (1 + (_links(plane[y, x, 3]) & ~bit)) / 8.0


@njit(**_KERNEL, parallel=True)
def brims(plane, src, thr, found, count, written):
    """Write the brims into ``plane`` (the offset map as stored: lines × positions × (u_s,
    v_s, d, coverage)); ``src``: ``source_table``; ``written``: each line's [first, last +
    1) covered texels (``cpu_prewarp.Warped.written``), the only ones looked at. Scratch:
    ``found`` (lines·positions × 4 at least: line y's brims from row y·positions on, each
    its position and point) and ``count`` (lines). The lines are decided in parallel on the
    warp's canvas, the brims written after. Returns the texels written."""
    lines, length = plane.shape[0], plane.shape[1]
    h, w = src.shape[0], src.shape[1]
    for y in prange(lines):
        n = y * length
        for x in range(max(written[y, 0], 0), min(written[y, 1], length)):
            c = plane[y, x, 3]
            if c <= 0.5:
                continue
            joined = _joined(plane, y, x)
            if joined == 15:
                continue  # (most texels: inside a sheet, linked all round)
            ie, je, de = _brim_of(plane, src, y, x, thr, joined)
            if de < math.inf:
                found[n, 0] = x
                found[n, 1], found[n, 2], found[n, 3] = (ie + 0.5) / w, (je + 0.5) / h, de
                n += 1
        count[y] = n - y * length
    total = 0
    for y in range(lines):
        for m in range(y * length, y * length + count[y]):
            x = int(found[m, 0])
            plane[y, x, 0], plane[y, x, 1], plane[y, x, 2] = found[m, 1], found[m, 2], found[m, 3]
            plane[y, x, 3] = LONE_COVERAGE
        total += count[y]
    # The links into them: the position before's along bit, the line before's across bit.
    for y in range(lines):
        for m in range(y * length, y * length + count[y]):
            x = int(found[m, 0])
            if x > 0:
                _drop_link(plane, y, x - 1, 1)
            if y > 0:
                _drop_link(plane, y - 1, x, 2)
    return total


class BrimWriter:
    """``brims`` with its scratch, kept from one face to the next (grown when a canvas
    needs more): one per renderer method, the scratch one per thread that calls it (a
    frame's faces may go a face a thread: render/face_threads.py)."""

    def __init__(self) -> None:
        self._scratch = threading.local()

    def __call__(self, plane: np.ndarray, src: np.ndarray, thr: float, written: np.ndarray) -> int:
        """Write the brims into an offset map; the texels written. ``written``: each line's
        covered texels (``brims``)."""
        texels = plane.shape[0] * plane.shape[1]
        mine = self._scratch
        if getattr(mine, "found", None) is None or mine.found.shape[0] < texels:
            mine.found = np.empty((texels, 4), np.float64)
        if getattr(mine, "count", None) is None or mine.count.shape[0] < plane.shape[0]:
            mine.count = np.empty(plane.shape[0], np.int64)
        return int(brims(plane, src, float(thr), mine.found, mine.count, written))


def brims_ref(plane: np.ndarray, src: np.ndarray, thr: float) -> int:
    """The reference: the same rule in plain numpy and float64, texel by texel."""
    p = plane.astype(np.float64)
    lines, length = p.shape[:2]
    written = []
    for y in range(lines):
        for x in range(length):
            if p[y, x, 3] > 0.5:
                found = _brim_ref(p, src, y, x, thr)
                if found is not None:
                    written.append((y, x, found))
    h, w = src.shape[:2]
    for y, x, (ie, je, de) in written:
        plane[y, x, :3] = ((ie + 0.5) / w, (je + 0.5) / h, de)
        plane[y, x, 3] = LONE_COVERAGE
    for y, x, _ in written:
        for yy, xx, bit in ((y, x - 1, 1), (y - 1, x, 2)):
            if yy >= 0 and xx >= 0 and plane[yy, xx, 3] > 0.5:
                plane[yy, xx, 3] = 0.5 + (1 + (_bits_ref(plane[yy, xx, 3]) & ~bit)) / 8
    return len(written)


def _brim_ref(
    p: np.ndarray, src: np.ndarray, y: int, x: int, thr: float
) -> tuple[float, float, float] | None:
    lines, length = p.shape[:2]
    h, w = src.shape[:2]
    best = None
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        if not (0 <= y - 2 * dy < lines and 0 <= x - 2 * dx < length):
            continue
        # linked to the texel before it that way (the link kept by the one first along the axis)
        first = p[y - 1, x, 3] if dy == 1 else (p[y, x - 1, 3] if dx == 1 else p[y, x, 3])
        if _bits_ref(first) & (2 if dy else 1):
            continue
        ta, tb = p[y - dy, x - dx], p[y - 2 * dy, x - 2 * dx]
        if ta[3] <= 0.5 or not p[y, x, 2] > ta[2] + thr:  # a step: deeper by over the threshold
            continue
        if tb[3] <= 0.5 or abs(ta[2] - tb[2]) > thr:
            continue
        de = 2 * ta[2] - tb[2]
        if not p[y, x, 2] > de + thr or (best is not None and de >= best[2]):
            continue
        ia, ja = ta[0] * w - 0.5, ta[1] * h - 0.5
        ie, je = 2 * ia - (tb[0] * w - 0.5), 2 * ja - (tb[1] * h - 0.5)
        ni, nj = int(np.floor(ie + 0.5)), int(np.floor(je + 0.5))
        if not (0 <= ni < w and 0 <= nj < h) or src[nj, ni, 0] > EMPTY_DEPTH:
            continue
        if abs(src[nj, ni, 0] - de) > thr:
            continue
        lead_x = abs(ie - ia) >= abs(je - ja)
        if _end_ref(src, ni, nj, ie - ni, ie - ia, 0, thr, lead_x) and _end_ref(
            src, ni, nj, je - nj, je - ja, 1, thr, not lead_x
        ):
            best = (ie, je, de)
    return best


def _bits_ref(c: float) -> int:
    return int(np.floor((c - 0.5) * 8 + 0.5)) - 1 if c > 0.5 else 0


def _end_ref(
    src: np.ndarray, ni: int, nj: int, o: float, g: float, axis: int, thr: float, leading: bool
) -> bool:
    if abs(g) <= STILL:
        return not leading
    h, w = src.shape[:2]
    side = 1 if g >= 0 else -1
    si, sj = (ni + side, nj) if axis == 0 else (ni, nj + side)
    inside = 0 <= si < w and 0 <= sj < h
    if inside and src[sj, si, 0] <= EMPTY_DEPTH and abs(src[sj, si, 0] - src[nj, ni, 0]) <= thr:
        return not leading
    end = float(src[nj, ni, 1 + 2 * axis + (0 if side > 0 else 1)])
    return end < FAR - 1e-3 and max(o * side, 0.0) <= end
