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
(``edge_reach``). So does an empty canvas texel past a sheet's last sample: a pixel whose
four canvas texels are all empty searches only along its ray's path (the halo), and where
a sheet's end runs along that path — a post's wall where a rod comes out of it, seen
across the rod's top — the pixels between its last sample and its end showed what is
behind. The end may lie up to a texel past the last centre (a concave end, where the sheet
runs into a nearer part: ``edge_reach``), so a point past the half-texel line is the sheet's
last texel's when the texel it is nearest holds another sheet or none. The end must be
known:

- along the axis the point moves most, the sheet's texel it lies on must be the sheet's
  last that way. Where the sheet goes on in its source but its canvas image ends, it has folded over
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
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from relief_core.edge_reach import FAR, STEPS, quantised
from relief_core.kernels import widen_line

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


class BrimSource(NamedTuple):
    """What the brims read of a face's source texels (``source_table``)."""

    table: np.ndarray  # H×W×5 float32: depth (8 where empty), ends +x, -x, +y, -y (FAR: none)
    # H×W uint8: bit k where end k is known. Read first: 1/20 of the table's bytes, so it
    # stays in cache where the table does not (most candidate brims are refused by it;
    # the bundled frame's brims 0.76–0.81× in one process).
    ends: np.ndarray


def source_table(
    depth: np.ndarray, mask: np.ndarray | None, reach: np.ndarray | None
) -> BrimSource:
    """Each source texel's depth and its four flat sheet ends (+x, -x, +y, -y; FAR where
    none is known), quantised as the depth texture holds them (edge_reach.packed), so that
    the CPU and the GPU pre-warp decide alike."""
    h, w = depth.shape
    table = np.empty((h, w, 5), np.float32)
    table[:, :, 0] = depth if mask is None else np.where(mask, depth, 8.0)
    if reach is None:
        table[:, :, 1:] = FAR
    else:
        table[:, :, 1:] = quantised(reach) * (FAR / STEPS)
    ends = np.zeros((h, w), np.uint8)
    for k in range(4):
        ends |= (table[:, :, 1 + k] < FAR - 1e-3).astype(np.uint8) << k
    return BrimSource(table, ends)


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
def _on_sheet(src, ni, nj, de, thr):
    h, w = src.shape[0], src.shape[1]
    if not (0 <= ni < w and 0 <= nj < h):
        return False
    dn = src[nj, ni, 0]
    return dn <= EMPTY_DEPTH and abs(dn - de) <= thr


@njit(**_HELPER)
def _two_texels(ie, je, gi, gj, lead_x):
    """The source texels a point (ie, je), reached moving (gi, gj), may be on: the one it
    is nearest, and the one before that along the axis it moves most (past the half-texel
    line, where the nearest holds another sheet or none)."""
    ni, nj = int(math.floor(ie + 0.5)), int(math.floor(je + 0.5))
    if lead_x:
        return ni, nj, ni - (1 if gi >= 0.0 else -1), nj
    return ni, nj, ni, nj - (1 if gj >= 0.0 else -1)


@njit(**_HELPER)
def _sheet_texel(src, ni, nj, pi, pj, de, thr):
    """Of ``_two_texels``, the one that holds the sheet at depth de, nearest first; (-1, -1)
    where neither does."""
    if _on_sheet(src, ni, nj, de, thr):
        return ni, nj
    if _on_sheet(src, pi, pj, de, thr):
        return pi, pj
    return -1, -1


@njit(**_HELPER)
def _scan_range(written, y, length):
    """The positions of line y a brim may be written at: its covered texels and one beyond
    either end (a sheet's end along the line), and those of the lines either side (its end
    across them); written: each line's [first, last + 1) covered texels."""
    lo, hi = length, 0
    for yy in range(max(y - 1, 0), min(y + 2, written.shape[0])):
        a, b = written[yy, 0], written[yy, 1]
        if a < b:
            if yy == y:
                a, b = a - 1, b + 1
            lo, hi = min(lo, a), max(hi, b)
    return max(lo, 0), min(hi, length)


@njit(**_HELPER)
def _may_end(ends, ni, nj, pi, pj, gi, gj, lead_x):
    """Whether either of ``_two_texels`` of a point reached moving (gi, gj) has a known end
    that way along the axis it moves most (``BrimSource.ends``): else neither is a sheet's
    texel whose end the point can lie before (``_known_end``)."""
    h, w = ends.shape[0], ends.shape[1]
    g = gi if lead_x else gj
    if abs(g) <= STILL:
        return False
    bit = (1 if g >= 0.0 else 2) if lead_x else (4 if g >= 0.0 else 8)
    if 0 <= ni < w and 0 <= nj < h and ends[nj, ni] & bit:
        return True
    return 0 <= pi < w and 0 <= pj < h and (ends[pj, pi] & bit) != 0


@njit(**_HELPER)
def _brim_of(plane, src, ends, y, x, thr, joined):
    """The nearest sheet's point that canvas texel (y, x), covered by a deeper one or by
    none, shows past an end beside it: (i, j, d) in source texels and depth, with d = inf
    where there is none. ``joined`` (``_joined``): which of its neighbours it is linked to;
    ``src``, ``ends``: ``BrimSource``'s table and bits."""
    lines, length = plane.shape[0], plane.shape[1]
    h, w = src.shape[0], src.shape[1]
    best = (0.0, 0.0, math.inf)
    db = plane[y, x, 2] if plane[y, x, 3] > 0.5 else math.inf  # (empty: behind any sheet)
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
        lead_x = abs(ie - ia) >= abs(je - ja)
        ni, nj, pi, pj = _two_texels(ie, je, ie - ia, je - ja, lead_x)
        if not _may_end(ends, ni, nj, pi, pj, ie - ia, je - ja, lead_x):
            continue
        ni, nj = _sheet_texel(src, ni, nj, pi, pj, de, thr)
        if ni < 0:
            continue
        if not _known_end(src, ni, nj, ie - ni, ie - ia, 0, thr, lead_x):
            continue
        if not _known_end(src, ni, nj, je - nj, je - ja, 1, thr, not lead_x):
            continue
        best = (ie, je, de)
    return best


@njit(**_HELPER)
def _beside_covered(plane, y, x):
    """Whether a neighbour of texel (y, x) along a canvas axis is covered, and the one past it
    that way too: the two texels a brim is extrapolated from."""
    lines, length = plane.shape[0], plane.shape[1]
    return (
        (y >= 2 and plane[y - 1, x, 3] > 0.5 and plane[y - 2, x, 3] > 0.5)
        or (y + 2 < lines and plane[y + 1, x, 3] > 0.5 and plane[y + 2, x, 3] > 0.5)
        or (x >= 2 and plane[y, x - 1, 3] > 0.5 and plane[y, x - 2, 3] > 0.5)
        or (x + 2 < length and plane[y, x + 1, 3] > 0.5 and plane[y, x + 2, 3] > 0.5)
    )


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
def brims(plane, src, ends, thr, found, count, written):
    """Write the brims into ``plane`` (the offset map as stored: lines × positions × (u_s,
    v_s, d, coverage)); ``src``, ``ends``: ``source_table``'s; ``written``: each line's
    [first, last + 1) covered texels (``cpu_prewarp.Warped.written``): those and the texels
    beside them are the only ones looked at (``_scan_range``), and it is widened to hold the
    brims. Scratch: ``found`` (lines·positions × 4 at least: line y's brims from row
    y·positions on, each its position and point) and ``count`` (lines). The lines are
    decided in parallel on the warp's canvas, the brims written after. Returns the texels
    written."""
    lines, length = plane.shape[0], plane.shape[1]
    h, w = src.shape[0], src.shape[1]
    for y in prange(lines):
        n = y * length
        first, end = _scan_range(written, y, length)
        for x in range(first, end):
            if plane[y, x, 3] > 0.5:
                joined = _joined(plane, y, x)
                if joined == 15:
                    continue  # (most texels: inside a sheet, linked all round)
            elif _beside_covered(plane, y, x):
                joined = 0
            else:
                continue  # (an empty texel's brim is a covered neighbour's sheet's)
            ie, je, de = _brim_of(plane, src, ends, y, x, thr, joined)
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
            widen_line(written, y, x, x + 1)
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

    def __call__(self, plane: np.ndarray, src: BrimSource, thr: float, written: np.ndarray) -> int:
        """Write the brims into an offset map; the texels written. ``written``: each line's
        covered texels (``brims``)."""
        texels = plane.shape[0] * plane.shape[1]
        mine = self._scratch
        if getattr(mine, "found", None) is None or mine.found.shape[0] < texels:
            mine.found = np.empty((texels, 4), np.float64)
        if getattr(mine, "count", None) is None or mine.count.shape[0] < plane.shape[0]:
            mine.count = np.empty(plane.shape[0], np.int64)
        return int(brims(plane, src.table, src.ends, float(thr), mine.found, mine.count, written))


def brims_ref(plane: np.ndarray, src: np.ndarray, thr: float) -> int:
    """The reference: the same rule in plain numpy and float64, texel by texel, from the
    table alone (``BrimSource.table``)."""
    p = plane.astype(np.float64)
    lines, length = p.shape[:2]
    written = []
    for y in range(lines):
        for x in range(length):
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
    covered = p[y, x, 3] > 0.5
    here = p[y, x, 2] if covered else np.inf  # (an empty texel lies behind any sheet)
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        if not (0 <= y - 2 * dy < lines and 0 <= x - 2 * dx < length):
            continue
        # linked to the texel before it that way (the link kept by the one first along the axis)
        first = p[y - 1, x, 3] if dy == 1 else (p[y, x - 1, 3] if dx == 1 else p[y, x, 3])
        if covered and _bits_ref(first) & (2 if dy else 1):
            continue
        ta, tb = p[y - dy, x - dx], p[y - 2 * dy, x - 2 * dx]
        if ta[3] <= 0.5 or not here > ta[2] + thr:  # a step: deeper by over the threshold
            continue
        if tb[3] <= 0.5 or abs(ta[2] - tb[2]) > thr:
            continue
        de = 2 * ta[2] - tb[2]
        if not here > de + thr or (best is not None and de >= best[2]):
            continue
        ia, ja = ta[0] * w - 0.5, ta[1] * h - 0.5
        ie, je = 2 * ia - (tb[0] * w - 0.5), 2 * ja - (tb[1] * h - 0.5)
        lead_x = abs(ie - ia) >= abs(je - ja)
        # The texel it is nearest, or past the half-texel line the one before it that way.
        ni, nj = int(np.floor(ie + 0.5)), int(np.floor(je + 0.5))
        if not _on_sheet_ref(src, ni, nj, de, thr):
            ni, nj = (
                (ni - (1 if ie >= ia else -1), nj) if lead_x else (ni, nj - (1 if je >= ja else -1))
            )
            if not _on_sheet_ref(src, ni, nj, de, thr):
                continue
        if _end_ref(src, ni, nj, ie - ni, ie - ia, 0, thr, lead_x) and _end_ref(
            src, ni, nj, je - nj, je - ja, 1, thr, not lead_x
        ):
            best = (ie, je, de)
    return best


def _on_sheet_ref(src: np.ndarray, ni: int, nj: int, de: float, thr: float) -> bool:
    h, w = src.shape[:2]
    return (
        0 <= ni < w
        and 0 <= nj < h
        and src[nj, ni, 0] <= EMPTY_DEPTH
        and abs(src[nj, ni, 0] - de) <= thr
    )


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
