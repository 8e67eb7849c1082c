"""The per-frame CPU kernel: Oliveira's occlusion-compatible two-pass 1-D forward warp.

Pass 1 moves every sample of a row horizontally to its pre-warped column; pass 2
moves every sample of a canvas column vertically to its pre-warped row. Between
neighbours that are *joined* (both valid, |Δd| ≤ threshold) the integer positions
are filled by linear interpolation, so stretched regions have no holes; a sample
joined to neither neighbour is splatted to its nearest position. Each line is
walked from far to near the epipole (two sheets per line, four in all), and a
later write wins, which resolves visibility without a z-buffer.

The attributes carried are generic: (u_s, v_s, d) for the offset map, (r, g, b, d)
for the software method — one kernel, so both have the same quality. The numpy
reference of the same warp is ``kernels_ref``; the tests compare the two.

Pass 1 decides from its own axis alone, and on an object's faces — which fold over at
every silhouette — it loses samples that pass 2 would have moved apart: those a later
sample of the walk lands on (a fold) and those squeezed between two integer positions
while their neighbours lie apart along the other axis (Catmull and Smith's bottleneck).
Such a sample, if its surface faces the eye, is listed (``_overrun``) and drawn after
pass 2 at its nearest texel where the two passes left that uncovered, nearest first
(``rescue_lost``). A ball's silhouettes: up to 1.8 % mismatch without, 0.8 % with; the tests
check it against a z-buffered splat.

This module holds the numba kernels alone; they take arrays, numbers and the named tuples
below. ``cpu_prewarp`` drives them from a face's ``WarpPlan``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

# nogil: a frame's faces are warped on several threads at once (render/face_threads.py).
_JIT = {
    "cache": True,
    "error_model": "numpy",
    "fastmath": {"contract", "arcp", "nsz"},
    "nogil": True,
}
_JIT_NO_NRT = {**_JIT, "_nrt": False}


def _cached_as(fn, name: str, parallel: bool = False, nrt: bool = True):
    """``njit`` a function made by a factory under a name of its own. Numba keys its disk
    cache by qualified name (plus closure contents, which for a closed-over dispatcher is
    little more than its name): with a name per variant each walker and pass has its own
    cache files, and one channel count's compiled kernel cannot be served for another's."""
    fn.__qualname__ = f"{fn.__qualname__.rsplit('.', 1)[0]}.{name}"
    fn.__name__ = name
    return njit(parallel=parallel, _nrt=nrt, **_JIT)(fn)


class LineWarp(NamedTuple):
    """Equations 1–2 of one face along pass 1's lines, for the kernels: sample a of source
    line j lands at ``_on_canvas(xs[a], ax[a], r, ox, inv_pitch) - sx`` along the line and
    at ``_on_canvas(ys[j], ay[j], r, oy, inv_pitch)`` across it, r = ``_depth_ratio(d, k3,
    base, min_den, table, ...)``. (xs, ax, ox) belong to pass 1's axis, (ys, ay, oy) to pass
    2's; ``sx`` is where the view-cut canvas starts, in whole texels; ``table`` the
    quantised-depth table, or empty."""

    xs: np.ndarray
    ys: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    k3: float
    base: float
    min_den: float
    ox: float
    oy: float
    inv_pitch: float
    sx: float
    table: np.ndarray
    # (lines, samples, 2): how far each sample stands off its grid position, along the line
    # and across it — a contour sample's ±½ (``Contour``), 0 elsewhere. Equations 1–2 move
    # it from there: x + δx, ax − k3·δx (ax is linear in x).
    moved: np.ndarray


class CrossLines(NamedTuple):
    """A face warped onto an adjacent face's plane (``prewarp.CrossPlane``): sample a of line
    j goes to lines[j, 0]·xs[a] + lines[j, 1], its carried position is lines[j, 2]·d +
    lines[j, 3], and samples at d ≤ d_min are dropped. No lines: the face's own plane."""

    lines: np.ndarray
    d_min: float


class Layout(NamedTuple):
    """Where pass 2 writes, texture-ready: channel ch (coverage last) of canvas texel p goes
    to dst[off[ch] + p·n[ch] + c[ch]] — n the channel count of its plane, c its place in it."""

    dst: np.ndarray
    off: np.ndarray
    n: np.ndarray
    c: np.ndarray


class Line(NamedTuple):
    """One line's samples for a walk (``walk_line``): target positions, whether valid, the
    joining key (depth), the channels (n, ≥ k), which ran on to the next line in pass 1
    (pass 2's RUNS_ACROSS; zeros in pass 1), and the number of the line's first sample
    (its segments are numbered from it in the coverage codes)."""

    pos: np.ndarray
    ok: np.ndarray
    dkey: np.ndarray
    vals: np.ndarray
    runs: np.ndarray
    first: int


class Sheets(NamedTuple):
    """How a line is walked: ``split`` samples before the epipole (the first sheet),
    ``reverse`` (k3 < 0: the eye behind the plane, the walk runs backwards), and the
    joining threshold ``thr`` on |Δd| between neighbours."""

    split: int
    reverse: bool
    thr: float


class Scratch(NamedTuple):
    """A walk's per-sample scratch: the links (JOINED | LONE) and each segment's 1/span."""

    links: np.ndarray
    inv: np.ndarray


class SourceLines(NamedTuple):
    """What pass 1 walks: ``samples`` (lines, n, C + 1 — the last channel a slot for the
    target row, which pass 1 fills), each line's [lo, hi) of valid samples (``spans``), the
    channel of d, the joining threshold and the sheets' split along the lines."""

    samples: np.ndarray
    spans: np.ndarray
    dch: int
    thr: float
    split: int


class Walked(NamedTuple):
    """A source line as pass 1 walked it, for ``_overrun``: its samples' positions, validity
    and links — meaningful only within its span [first, end) (outside it they hold another
    line's)."""

    pos: np.ndarray
    ok: np.ndarray
    links: np.ndarray
    first: int
    end: int


class NextLine(NamedTuple):
    """The source line after the one ``_overrun`` lists, as pass 1 walked it: its samples'
    positions, validity and target rows (float64, before they are stored as float32),
    meaningful within [first, end) — empty ([0, 0)) where it was not walked yet (another
    thread's), and then ``_overrun`` works them out itself."""

    pos: np.ndarray
    ok: np.ndarray
    row: np.ndarray
    first: int
    end: int


class Lost(NamedTuple):
    """Pass 1's lost samples (``_overrun``): line j's listed[j] entries (attributes…,
    position, target row) in entries[j]. Empty (one line of none): no rescue."""

    entries: np.ndarray
    listed: np.ndarray  # (not ``count``: numba would read the tuple's method)


class CanvasLines(NamedTuple):
    """Pass 2's output: ``lines`` canvas lines of ``length`` texels each, the cut canvas'
    shift along them (whole texels) and the channel of d."""

    length: int
    lines: int
    shift: float
    dch: int


class Marks(NamedTuple):
    """The rescue's depth per canvas texel, valid where ``stamp`` equals ``frame`` (a number
    new for each run, so that neither needs clearing); −frame where ``close_pinholes``
    filled the texel. ``drawn``: the texels the rescue drew, each once, in the order it
    first drew them (as many as the canvas has texels, at most)."""

    best: np.ndarray
    stamp: np.ndarray
    frame: int
    drawn: np.ndarray


JOINED, LONE = np.uint8(1), np.uint8(2)  # a sample's links (see walk_line)

# What a walk writes as a position's coverage: 0 where nothing reached it, else a code
# ``_code(w, bits)`` — w the segment that wrote it (its lower sample, counted from the
# line's first; −1: a lone sample's splat), bits RUNS_ALONG (it shows one sheet with the
# next position) | RUNS_ACROSS (pass 2: both samples it lies between ran on in pass 1).
# Integers below 2²⁴, exact in float32; every code is > ½, what the passes read as covered.
RUNS_ALONG, RUNS_ACROSS = 1, 2


@njit(inline="always", **_JIT)
def _code(w, bits):
    """The integer code (stored as float32, exactly) of segment w with link ``bits``."""
    return 4 * (w + 2) + bits


@njit(inline="always", **_JIT)
def _writer(cov):
    """The segment a coverage code names; < 0: none (uncovered or a splat)."""
    return int(cov) // 4 - 2


@njit(inline="always", **_JIT)
def _walk_state(length):
    """A walk's record of what it has written (``fill``): the positions' extent [wlo, whi],
    and the previous write's segment (−1: a splat), its first and last position and the
    code it left at the last."""
    return length, -1, -1, length, -1, 0


@njit(inline="always", **_JIT)
def _one_sheet(pos, links, wa, wb, i):
    """Whether positions i and i + 1, written by segments wa and wb, show one sheet: wa and
    wb belong to one joined chain of samples and the samples between them all land within
    [i, i + 1]. Compressed surface passes (its samples are squeezed between the two
    positions); a fold does not (the samples between them — hidden there — land elsewhere),
    nor a tear (a link in the chain is missing)."""
    u = np.uint64
    for s in range(min(wa, wb) + 1, max(wa, wb) + 1):
        p = pos[u(s)]
        if (links[u(s - 1)] & JOINED) == 0 or p < i or p > i + 1:
            return False
    return True


@njit(inline="always", **_JIT)
def _after_previous(pos, links, wa, wb, i):
    """``_one_sheet`` for positions i and i + 1 where one is the previous write's end: then
    a write by the chain's next (or previous) segment runs on to it by construction — their
    shared sample lies between the two positions (the one ends at the floor, the other
    starts at the ceiling of where they meet) — and the loop is asked only otherwise. That
    is most fills of a stretched line."""
    return wa - wb == 1 or wb - wa == 1 or _one_sheet(pos, links, wa, wb, i)


def _walker(k: int):  # noqa: C901, PLR0915 (a factory: mccabe counts the kernels it makes)
    """``walk_line`` for lines carrying k interpolated channels (then coverage); k = 0:
    any number, read from ``out``. With k a compile-time constant numba unrolls the
    per-texel channel loops into vector loads and stores."""

    # Indices are cast to unsigned where the walk reads and writes: with a signed index
    # numba adds a wrap-around test for negative ones to every access (docs/speed.md).
    @njit(inline="always", **_JIT)
    def fill(line, out, a, b, inv, links, state):
        """Write positions ceil(min)..floor(max) of [pos[a], pos[b]], interpolating the k
        channels; inv = 1/(pos[b] - pos[a]) (0 where they coincide). Coverage: the segment's
        code (``_code``), each position running on to the next within the segment; the
        positions at either end run on to their neighbours where ``_one_sheet`` says so of
        the writers there — decided as the write is made, and again by any later write
        beside them, so that the final codes say what the final writers do.

        ``state`` (``_walk_state``) is what the walk has written so far: a neighbour outside
        it has no writer, and one the previous write ended on is known without reading it
        back (a load of what the last fill's vector store just wrote stalls). The ends are
        settled before the loop: a store after it made every fill three times slower."""
        wlo, whi, pseg, pi0, pi1, pcode = state
        pos, vals, runs, first = line.pos, line.vals, line.runs, line.first
        length = out.shape[0]
        kk = k if k else out.shape[1] - 1
        ua, ub = np.uint64(a), np.uint64(b)
        pa, pb = pos[ua], pos[ub]
        lo = min(pa, pb)
        hi = max(pa, pb)
        if hi < 0.0 or lo > length - 1.0:
            return state
        i0 = int(math.ceil(lo)) if lo > 0.0 else 0
        i1 = int(math.floor(hi)) if hi < length - 1.0 else length - 1
        if i1 < i0:
            return state
        s = min(a, b)
        su = np.uint64(s)
        across = RUNS_ACROSS if (runs[su] & runs[su + np.uint64(1)]) != 0 else 0
        on = _code(first + s, RUNS_ALONG | across)
        end = on - RUNS_ALONG
        # (Where the neighbour is the previous write's end: ``_after_previous``.)
        if i1 + 1 <= whi:  # the next position has a writer: does this segment run on to it?
            if i1 + 1 == pi0:
                if pseg >= 0 and _after_previous(pos, links, s, pseg, i1):
                    end = on
            else:
                w = _writer(out[np.uint64(i1 + 1), kk]) - first
                if w >= 0 and _one_sheet(pos, links, s, w, i1):
                    end = on
        if i0 - 1 >= wlo:  # the position before has one: does it run on to this segment?
            if i0 - 1 == pi1:
                q = pcode
                joined = pseg >= 0 and _after_previous(pos, links, pseg, s, i0 - 1)
            else:
                q = int(out[np.uint64(i0 - 1), kk])
                w = _writer(q) - first
                joined = q > 0 and w >= 0 and _one_sheet(pos, links, w, s, i0 - 1)
            if q > 0:
                code = (q & ~RUNS_ALONG) | (RUNS_ALONG if joined else 0)
                out[np.uint64(i0 - 1), kk] = np.float32(code)
        f_on, f_end = np.float32(on), np.float32(end)
        for i in range(i0, i1 + 1):
            # The channels are float32: interpolated in float64 each was converted there
            # and back.
            t = np.float32((i - pa) * inv)
            ui = np.uint64(i)
            for c in range(kk):
                va = vals[ua, c]
                out[ui, c] = va + t * (vals[ub, c] - va)
            out[ui, kk] = f_on if i != i1 else f_end
        return min(wlo, i0), max(whi, i1), s, i0, i1, end

    @njit(inline="always", **_JIT)
    def splat(line, out, a, state):
        """Write sample a to its nearest position (a sample joined to neither neighbour):
        coverage a splat's code, which runs on to nothing — nor does the position before
        it any more. ``state`` as in ``fill``."""
        wlo, whi, _, _, pi1, pcode = state
        pos, vals = line.pos, line.vals
        ua = np.uint64(a)
        p = pos[ua]
        if p < -0.5 or p >= out.shape[0] - 0.5:
            return state
        i = int(math.floor(p + 0.5))
        ui = np.uint64(i)
        kk = k if k else out.shape[1] - 1
        if i - 1 >= wlo:
            q = pcode if i - 1 == pi1 else int(out[ui - np.uint64(1), kk])
            if q > 0:
                out[ui - np.uint64(1), kk] = np.float32(q & ~RUNS_ALONG)
        lone = _code(-1, 0)
        for c in range(kk):
            out[ui, c] = vals[ua, c]
        out[ui, kk] = np.float32(lone)
        return min(wlo, i), max(whi, i), -1, i, i, lone

    def walk_line(line, out, sheets, scratch):
        """One 1-D forward warp of n samples into ``out`` (L positions × (k+1): k channels,
        coverage).

        ``line`` (``Line``): the n samples, their first k channels interpolated; ``scratch``
        (n,): links written as JOINED (sample a is joined to a + 1) | LONE (valid, joined to
        neither neighbour: splatted). ``sheets`` (``Sheets``): the walk is
        occlusion-compatible — the left sheet (samples 0..split−1) from sample 0 toward the
        epipole, the right sheet (split..n−1) from n−1 toward it, then the segment
        straddling the epipole; a later write wins.
        ``reverse`` (k3 < 0, eye behind the plane) runs the same walk backwards. Coverage
        is written as codes (``_code``, ``fill``). ``out`` must arrive uncovered.

        Returns the positions written, [first, last + 1) ([L, L) where none): outside them
        the line is as it came.
        """
        pos, ok, dkey = line.pos, line.ok, line.dkey
        split, reverse, thr = sheets
        links, inv = scratch
        n = pos.shape[0]
        for a in range(n - 1):
            links[a] = ok[a] & ok[a + 1] & (abs(dkey[a] - dkey[a + 1]) <= thr)
        links[n - 1] = 0
        # Every segment's reciprocal span at once: this loop vectorises, a division per
        # fill would not.
        for a in range(n - 1):
            span = pos[a + 1] - pos[a]
            inv[a] = 1.0 / span if span != 0.0 else 0.0
        # The lone samples marked once, so that the walk tests one flag per sample.
        before = np.uint8(0)
        for a in range(n):
            after = links[a]
            lone = ok[a] & (after == 0) & (before == 0)
            links[a] = after | (LONE if lone else np.uint8(0))
            before = after
        straddle = 1 <= split <= n - 1 and (links[split - 1] & JOINED) != 0
        one = np.uint64(1)
        state = _walk_state(out.shape[0])
        if not reverse:
            for a in range(split):
                ua = np.uint64(a)
                if links[ua] & LONE:
                    state = splat(line, out, a, state)
                if a + 1 < split and links[ua] & JOINED:
                    state = fill(line, out, a, a + 1, inv[ua], links, state)
            for a in range(n - 1, split - 1, -1):
                ua = np.uint64(a)
                if links[ua] & LONE:
                    state = splat(line, out, a, state)
                if a - 1 >= split and links[ua - one] & JOINED:
                    state = fill(line, out, a, a - 1, -inv[ua - one], links, state)
            if straddle:
                state = fill(line, out, split - 1, split, inv[split - 1], links, state)
        else:
            if straddle:
                state = fill(line, out, split - 1, split, inv[split - 1], links, state)
            for a in range(split, n):
                ua = np.uint64(a)
                if a - 1 >= split and links[ua - one] & JOINED:
                    state = fill(line, out, a, a - 1, -inv[ua - one], links, state)
                if links[ua] & LONE:
                    state = splat(line, out, a, state)
            for a in range(split - 1, -1, -1):
                ua = np.uint64(a)
                if a + 1 < split and links[ua] & JOINED:
                    state = fill(line, out, a, a + 1, inv[ua], links, state)
                if links[ua] & LONE:
                    state = splat(line, out, a, state)
        return min(state[0], out.shape[0]), max(state[1] + 1, min(state[0], out.shape[0]))

    return _cached_as(walk_line, f"walk_line_k{k}", nrt=False)


# The channel counts the renderer warps — the offset map (u_s, v_s, d) and the software
# method's pre-warped maps (colour or normals, + d; both + d) — each with the target row
# in pass 1. Each pass picks its walker by a closure constant (``passes``), so numba
# compiles only that one, not all of them behind a run-time branch (docs/speed.md).
_WALK3, _WALK4, _WALK5, _WALK7, _WALK8, _WALK_ANY = (_walker(k) for k in (3, 4, 5, 7, 8, 0))


@njit(inline="always", **_JIT)
def _depth_ratio(d, k3, base, min_den, table, levels):
    """r(d) = (d − base)/(1 + k3·(d − base)) — from the quantised-depth table when there is
    one (levels ≥ 0) — by which a sample at depth d moves (prewarp.Coefficients.ratio);
    NaN where there is no point: an empty texel, or a dropped sample."""
    if d < 0.0:
        return math.nan  # an empty texel (an object face's background): no surface
    if levels >= 0:
        return table[int(d * levels + 0.5)]
    dd = d - base
    den = 1.0 + k3 * dd
    return dd / den if den > min_den else math.nan


@njit(inline="always", **_JIT)
def _on_canvas(p, disp, r, origin, inv_pitch):
    """Equations 1–2 in displacement form along one axis: where a sample at source
    position p, moved by disp·r(d), lands, in texels of the drawn canvas."""
    return (p + disp * r - origin) * inv_pitch


@njit(inline="always", **_JIT)
def _unrepresented(pos, links, vals, a, first, end, ry):
    """Whether sample a is compressed so much that no integer position lies nearer to it
    than to a neighbour, so that pass 1 writes nothing of it (Catmull and Smith's
    bottleneck: it can be needed where pass 2 stretches the line out again) — and that
    matters: its joined neighbours lie apart along pass 2's axis (channel ry, else the one
    that is written stands for it). Branch-free: it is asked of every sample."""
    ua = np.uint64(a)
    am, ap = np.uint64(max(a - 1, first)), np.uint64(min(a + 1, end - 1))
    jl = (a > first) & ((links[am] & JOINED) != 0)
    jr = (links[ua] & JOINED) != 0
    pa, ya = pos[ua], vals[ua, ry]
    lo = 0.5 * (pos[am] + pa) if jl else pa
    hi = 0.5 * (pa + pos[ap]) if jr else pa
    spread = max(abs(vals[am, ry] - ya) if jl else 0.0, abs(vals[ap, ry] - ya) if jr else 0.0)
    return (math.ceil(min(lo, hi)) > math.floor(max(lo, hi))) & (spread >= 0.5)


@njit(**_JIT_NO_NRT)
def _on_grid(moved, j, a):
    """Whether sample a of line j stands at its grid position (not a contour sample)."""
    return moved[j, a, 0] == 0.0 and moved[j, a, 1] == 0.0


@njit(**_JIT_NO_NRT)
def _overrun(src, j, lw, walked, nxt, cand, out):
    """Samples of source line j that pass 1 loses though pass 2 could need them: those a
    later sample of the walk lands on or behind (the surface folds over along this axis),
    and those ``_unrepresented``. Only those whose surface faces the eye are kept — the
    warp keeps the orientation of the source grid there (a positive Jacobian: the eye and
    the capture direction see the same side); a sample seen from behind is hidden on a
    closed object. Contour samples are not listed. Each is listed in ``out`` as
    (attributes…, position, target row); returns how many. ``src``: the lines pass 1 walks
    (``SourceLines``), ``walked``: line j as it walked it, ``nxt`` (``NextLine``) line j + 1.
    ``cand``: scratch for the candidates' indices — found first by a branch-free sweep (most
    samples are none), then tested."""
    samples, dch, split = src.samples, src.dch, src.split
    pos, ok, links, first, end = walked
    vals = samples[j]
    c = vals.shape[1]
    h2 = samples.shape[0]
    levels = lw.table.shape[0] - 1
    split = min(max(split, first), end)
    # Candidates, each sheet swept from its last-walked sample back: a sample is overrun
    # when one walked after it lands on it or back past it. The left sheet is walked
    # first → split−1 (later = higher index), the right one end−1 → split (later = lower
    # index, positions mirrored so that one test serves both).
    n = 0
    for sheet in range(2):
        a0, a1, step, mirror = (
            (split - 1, first - 1, -1, 1.0) if sheet == 0 else (split, end, 1, -1.0)
        )
        extreme = math.inf
        for a in range(a0, a1, step):
            ua = np.uint64(a)
            pa, good = mirror * pos[ua], ok[ua]
            overrun = extreme <= pa
            extreme = min(extreme, pa) if good else extreme
            cand[n] = a
            n += good & (overrun | _unrepresented(pos, links, vals, a, first, end, c - 1))
    m = 0
    for q in range(n):
        a = cand[q]
        if not _on_grid(lw.moved, j, a):
            # A contour sample (``Contour``) is not rescued: its half-texel rim is flat, so
            # it faces the eye even where it borders the far side of an object. (Nor does
            # one tell a sample's orientation below.)
            continue
        # The warped grid's orientation at sample a, from a neighbour along the line and
        # one across it: the next line as pass 1 walked it (the same arithmetic: a sample
        # on the grid moves by nothing), worked out again where that line is another
        # thread's, or for the line before.
        up = a + 1 < end and ok[a + 1] and _on_grid(lw.moved, j, a + 1)
        b, sb = (a + 1, 1.0) if up else (a - 1, -1.0)
        if b < first or not ok[b] or not _on_grid(lw.moved, j, b):
            b = -1
        found = False
        jn, sj, xn, yn = j, 1.0, 0.0, 0.0
        for side in range(2):  # the next line, else the previous one
            jn, sj = (j + 1, 1.0) if side == 0 else (j - 1, -1.0)
            if side == 0 and nxt.first < nxt.end:
                # (Outside its span the line holds no sample: no point there.)
                if nxt.first <= a < nxt.end and nxt.ok[a] and _on_grid(lw.moved, jn, a):
                    found, xn, yn = True, nxt.pos[a], nxt.row[a]
            elif 0 <= jn < h2 and _on_grid(lw.moved, jn, a):
                r = _depth_ratio(samples[jn, a, dch], lw.k3, lw.base, lw.min_den, lw.table, levels)
                if r == r:  # (not NaN: a point there)
                    found = True
                    xn = _on_canvas(lw.xs[a], lw.ax[a], r, lw.ox, lw.inv_pitch) - lw.sx
                    yn = _on_canvas(lw.ys[jn], lw.ay[jn], r, lw.oy, lw.inv_pitch)
            if found:
                break
        if b >= 0 and found:
            ya = vals[a, c - 1]
            det = (pos[b] - pos[a]) * (yn - ya) - (vals[b, c - 1] - ya) * (xn - pos[a])
            if det * sb * sj <= 0.0:
                continue  # seen from behind
        for ch in range(c - 1):
            out[m, ch] = vals[a, ch]
        out[m, c - 1] = pos[a]
        out[m, c] = vals[a, c - 1]
        m += 1
    return m


# The coverage of a covered texel that runs on to nothing (``link_coverage(False, False)``):
# what the rescue and the pinholes write, after pass 2 has encoded its lines' links.
ALONE = 0.625


@njit(**_JIT_NO_NRT)
def rescue_lost(lost, canvas, out, marks):
    """After pass 2: draw the samples pass 1 lost, each at its nearest canvas texel (wc
    lines of hc), where the two passes left the texel uncovered; the nearest (smallest d)
    wins among them. Returns how many texels it drew (listed in ``marks.drawn``).

    ``lost`` (``Lost``): each line's entries (attributes…, position, target row); ``canvas``
    (``CanvasLines``) the canvas they are drawn on; ``marks`` (``Marks``) the depth rescued
    at each texel this run. It runs on one thread: every thread would still read every
    entry (docs/speed.md has the alternatives measured).
    """
    hc, wc, shift, dch = canvas
    best, stamp, frame, drawn = marks
    n = 0
    c = lost.entries.shape[2] - 2
    dst, dst_off, dst_n, dst_c = out
    # Unsigned indices, as in the walk: numba tests every signed one for wrap-around.
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    for j in range(lost.entries.shape[0]):
        entries = lost.entries[j]
        for m in range(lost.listed[j]):
            e = entries[u(m)]
            x = int(math.floor(e[c] + 0.5))
            y = int(math.floor(e[c + 1] - shift + 0.5))
            if x < 0 or x >= wc or y < 0 or y >= hc:
                continue
            p = u(x * hc + y)
            rescued = stamp[p] == frame
            if not rescued and dst[cov + p * u(dst_n[c])] > 0.5:
                continue  # the two passes covered it
            d = e[dch]
            if rescued and best[p] <= d:
                continue  # a nearer lost sample is there
            for ch in range(c):
                dst[u(dst_off[ch] + dst_c[ch]) + p * u(dst_n[ch])] = e[ch]
            dst[cov + p * u(dst_n[c])] = ALONE  # (from no chain: it runs on to nothing)
            if not rescued:
                drawn[n] = p
                n += 1
            stamp[p] = frame
            best[p] = d
    return n


@njit(**_JIT_NO_NRT)
def close_pinholes(drawn, canvas, out, thr, marks):
    """After the rescue: fill the pinholes it left where it drew a region of lost samples
    one texel each. An uncovered texel next to a rescued one is filled with the mean of its
    two neighbours along a canvas axis when both are covered, joined (|Δd| ≤ thr) and one
    of them was rescued — along the axis whose pair differs less in depth; it runs on to
    nothing (``ALONE``) and is stamped −frame (``Marks``): covered for the shaders, but never
    itself a neighbour that lets another texel be filled, so the result does not depend on
    the order the texels are visited in (the GPU visits them all at once). Only the
    neighbours of the texels the rescue
    drew are looked at: ``drawn``, what ``rescue_lost`` listed (reading every lost sample
    again instead, seven in eight of them not drawn, cost 4 % of the bundled scene's
    pre-warp). The other arguments as ``rescue_lost``'s, and the joining threshold."""
    hc, wc, _, dch = canvas
    stamp, frame = marks.stamp, marks.frame
    dst, dst_off, dst_n, dst_c = out
    c = dst_n.shape[0] - 1
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    dd = u(dst_off[dch] + dst_c[dch])
    step_c, step_d = u(dst_n[c]), u(dst_n[dch])
    for m in range(drawn.shape[0]):  # (each once: a texel's neighbours are visited once)
        x0, y0 = drawn[m] // hc, drawn[m] % hc
        for k in range(4):
            x = x0 + (1 if k == 0 else (-1 if k == 1 else 0))
            y = y0 + (1 if k == 2 else (-1 if k == 3 else 0))
            if x < 0 or x >= wc or y < 0 or y >= hc:
                continue
            p = u(x * hc + y)
            if dst[cov + p * step_c] > 0.5:
                continue  # covered (or filled already)
            best, a, b = math.inf, u(0), u(0)
            for axis in range(2):  # along the line first, as the GPU does
                if axis == 0 and not 0 < y < hc - 1:
                    continue
                if axis == 1 and not 0 < x < wc - 1:
                    continue
                step = u(1) if axis == 0 else u(hc)
                pa, pb = p - step, p + step
                # (both drawn by the passes or the rescue, neither filled here)
                if dst[cov + pa * step_c] <= 0.5 or dst[cov + pb * step_c] <= 0.5:
                    continue
                if stamp[pa] == -frame or stamp[pb] == -frame:
                    continue
                if stamp[pa] != frame and stamp[pb] != frame:
                    continue
                gap = abs(dst[dd + pa * step_d] - dst[dd + pb * step_d])
                if gap <= thr and gap < best:
                    best, a, b = gap, pa, pb
            if best == math.inf:
                continue
            for ch in range(c):
                base = u(dst_off[ch] + dst_c[ch])
                n = u(dst_n[ch])
                dst[base + p * n] = 0.5 * (dst[base + a * n] + dst[base + b * n])
            dst[cov + p * step_c] = ALONE
            stamp[p] = -frame


@njit(inline="always", **_JIT_NO_NRT)
def widen_line(written, x, lo, hi):
    """Widen canvas line x's covered texels (``written[x]``, [first, last + 1); empty where
    first >= last) to hold [lo, hi)."""
    if written[x, 0] < written[x, 1]:
        lo, hi = min(lo, written[x, 0]), max(hi, written[x, 1])
    written[x, 0], written[x, 1] = lo, hi


@njit(**_JIT_NO_NRT)
def widen_written(drawn, hc, written):
    """Widen each canvas line's covered texels (``written``, [first, last + 1)) to hold
    what the rescue drew (``drawn``, texels x·hc + y) and the pinholes ``close_pinholes``
    may fill beside them: (x, y ± 1) and (x ± 1, y)."""
    wc = written.shape[0]
    for m in range(drawn.shape[0]):
        x0, y = drawn[m] // hc, drawn[m] % hc
        for x in range(max(x0 - 1, 0), min(x0 + 2, wc)):
            lo, hi = (max(y - 1, 0), min(y + 2, hc)) if x == x0 else (y, y + 1)
            widen_line(written, x, lo, hi)


@njit(inline="always", **_JIT)
def link_coverage(along, across):
    """A covered texel's coverage: ½ + (1 + along + 2·across)/8 — above ½ like any covered
    texel's (0 where there is none), with the two link bits in eighths, which f16, u16 and
    u8 offset maps all keep (reconstruct.glsl reads them back)."""
    return 0.5 + (1.0 + (1.0 if along else 0.0) + (2.0 if across else 0.0)) / 8.0


@njit(inline="always", **_JIT)
def encode_line(canvas, out, x, seam, from_seam, written):
    """Turn canvas line x's coverage codes (``_code``, as pass 2 left them) into
    ``link_coverage``: which of its neighbours each texel shows one sheet of surface with.
    Along — the next texel of its pass-2 line, the texture's next column — where the walk's
    chain ran on (RUNS_ALONG); across — the same position of the next line, the texture's
    next row — where both samples pass 2 placed it between ran on to the next line in pass 1
    (RUNS_ACROSS) and the next line's texel came from the same or an adjacent pair. Line
    x + 1 must still hold its codes: in ``out``, or with ``from_seam`` in ``seam`` (a copy,
    where another thread may already be rewriting it). ``canvas``: ``CanvasLines``;
    ``written``: the line's [first, last + 1) covered texels (``walk_line``'s), outside
    which it is all zero — an object face's canvas is mostly empty (the figure's top face
    from the bundled camera covers 7 % of its 334 k texels)."""
    hc, wc = canvas.length, canvas.lines
    dst, dst_off, dst_n, dst_c = out
    c = dst_n.shape[0] - 1
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    step = u(dst_n[c])
    for y in range(written[0], written[1]):
        p = u(x * hc + y)
        q = dst[cov + p * step]
        if q <= 0.5:
            continue  # (uncovered: 0 already, as pass 2 cleared the line)
        w = _writer(q)
        bits = int(q) & (RUNS_ALONG | RUNS_ACROSS) if w >= 0 else 0
        along = (bits & RUNS_ALONG) != 0 and y + 1 < hc and dst[cov + (p + u(1)) * step] > 0.5
        across = False
        if (bits & RUNS_ACROSS) != 0 and x + 1 < wc:
            nq = seam[u(y)] if from_seam else dst[cov + (p + u(hc)) * step]
            wn = _writer(nq)
            across = wn >= 0 and abs(wn - w) <= 1
        dst[cov + p * step] = link_coverage(along, across)


@njit(inline="always", **_JIT)
def encode_behind(canvas, out, x, x0, seam, written):
    """Once pass 2 has written line x of a block that starts at line x0: line x − 1's links
    written down while both lines are in cache (a sweep over the canvas after the pass read
    it all back: 8 % of the bundled scene's pre-warp). The block's first line is copied to
    ``seam`` instead: the block before reads it across when it encodes its own last line,
    after the parallel loop, by when this block has rewritten it. ``written``: each line's
    covered texels (``encode_line``)."""
    if x == x0:
        dst, dst_off, dst_n, dst_c = out
        c = dst_n.shape[0] - 1
        cov, step, hc = dst_off[c] + dst_c[c], dst_n[c], canvas.length
        for i in range(hc):
            seam[i] = dst[cov + (x * hc + i) * step]
    else:
        encode_line(canvas, out, x - 1, seam, False, written[x - 1])


@functools.cache
def passes(c: int):  # noqa: C901, PLR0915 (a factory: the counts are its kernels')
    """The two passes for samples of c channels, (pass_rows, pass_columns), each calling
    the walker for its channel count (c + 1 in pass 1: the target row rides along). The
    counts are closure constants: numba prunes the other branches and caches the result."""
    k1, k2 = c + 1, c

    def pass_rows(src, lw, cross, inter, lost, nt):
        """Pass 1: each padded source row j → line j of the intermediate image, stored
        line-major: inter[x, j] = (attributes…, target canvas row, coverage), so that
        pass 2 reads each canvas column contiguously. (Writes of neighbouring rows share
        cache lines, and each thread takes a contiguous block of rows: written this way
        round it is faster than a transpose between the passes.) ``inter`` must arrive all
        zero — what pass 1 does not write is uncovered — and pass 2 leaves it so, zeroing each
        line once it has walked it, while the line is in cache: a separate clearing sweep
        cost 5 % of the pre-warp, and the scratch is all zero from allocation on.

        Positions are in texels of the drawn canvas (origin lw.ox, lw.oy), then shifted by
        the whole texels lw.sx where the view-cut canvas starts: an exact shift in float64, so a
        cut canvas holds bit for bit what the whole one holds there. The carried target
        row stays in the drawn canvas' texels (float32 rounding is not shift-invariant);
        pass 2 shifts it. The target row is carried as one more interpolated channel, and
        pass 2 moves the sample there: ``samples`` has one channel more than the attributes,
        which this pass fills, and each row is walked in place — only from its first valid
        sample to its last (``spans[j]``, [lo, hi)): empty texels never write, and an
        object face's rows are a fifth to two fifths empty. With a non-empty ``lost``
        (objects' faces) each line's samples that pass 1 lost are listed (``Lost``,
        ``_overrun``).

        With ``cross`` lines the face is warped onto an adjacent face's plane (CrossLines),
        and equations 1–2 are not used.
        """
        samples, spans, dch, thr, split = src
        h2, w2, c1 = samples.shape
        c = c1 - 1  # the last channel: a slot for the target row, written here
        xs, ys, ax, ay, k3, base, min_den, ox, oy, inv_pitch, sx, table, moved = lw
        lines, d_min = cross
        # (Unpacked outside the prange: numba's parallel loop drops a store made through
        # a tuple's field, lost.listed[j] = …, without a word.)
        lost_entries, lost_listed = lost
        levels = table.shape[0] - 1  # −1: no table (see _depth_ratio)
        reverse = k3 < 0.0
        onto_neighbour = lines.shape[0] > 0
        listing = lost_entries.shape[0] > 0
        for t in prange(nt):
            # Scratch once per thread, not per row (an allocation per line cost ~0.1 ms):
            # two of each that a row's listing reads, which waits for the next row (below).
            pos2 = np.empty((2, w2))
            ok2 = np.empty((2, w2), np.bool_)
            links2 = np.empty((2, w2), np.uint8)
            row2 = np.empty((2, w2))
            inv = np.empty(w2)
            cand = np.empty(w2, np.int64)
            norun = np.zeros(w2, np.uint8)  # (pass 1 has no earlier pass to run on from)
            none = NextLine(pos2[0], ok2[0], row2[0], 0, 0)
            # A row's lost samples are listed once the next row is walked: the test of which
            # way its surface faces reads the next row's positions, just worked out here
            # (worked out again by the listing, from samples not yet in cache, it cost 8 %
            # of pass 1). ``pending``: the row walked last, not listed yet (−1: none).
            pending, p_lo, p_hi = -1, 0, 0
            j0, j1 = t * h2 // nt, (t + 1) * h2 // nt
            for j in range(j0, j1 + 1):
                lo, hi = (spans[j, 0], spans[j, 1]) if j < j1 else (0, 0)
                s = j & 1
                pos, ok, links, row = pos2[s], ok2[s], links2[s], row2[s]
                walks = hi > lo  # (a row without surface, or the block's end, walks nothing)
                if walks:
                    line = inter[:, j, :]
                    vals = samples[j]
                    ayj = ay[j]
                    if onto_neighbour:
                        la, lb, lc, ld = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3]
                        for a in range(lo, hi):
                            d = samples[j, a, dch]
                            ok[a] = (d >= 0.0) & (d > d_min)
                            pos[a] = la * (xs[a] + moved[j, a, 0]) + lb - sx
                            samples[j, a, c] = lc * d + ld
                    for a in range(lo, hi):
                        if onto_neighbour:
                            break
                        dr = _depth_ratio(samples[j, a, dch], k3, base, min_den, table, levels)
                        good = dr == dr  # (not NaN)
                        dr = dr if good else 0.0
                        ok[a] = good
                        dx, dy = moved[j, a, 0], moved[j, a, 1]
                        pos[a] = _on_canvas(xs[a] + dx, ax[a] - k3 * dx, dr, ox, inv_pitch) - sx
                        # (the target row: pass 2 shifts it)
                        row[a] = _on_canvas(ys[j] + dy, ayj - k3 * dy, dr, oy, inv_pitch)
                        samples[j, a, c] = row[a]
                    # The walk sees the span alone; outside it nothing is valid, so nothing is
                    # joined across its ends and the sheets' split just clamps to it.
                    args1 = (
                        Line(pos[lo:hi], ok[lo:hi], samples[j, lo:hi, dch], vals[lo:hi], norun, 0),
                        line,
                        Sheets(min(max(split - lo, 0), hi - lo), reverse, thr),
                        Scratch(links[lo:hi], inv[lo:hi]),
                    )
                    if k1 == 4:
                        _WALK4(*args1)
                    elif k1 == 5:
                        _WALK5(*args1)
                    elif k1 == 8:
                        _WALK8(*args1)
                    else:
                        _WALK_ANY(*args1)
                if pending >= 0:  # the row before this one
                    q = pending & 1
                    walked = Walked(pos2[q], ok2[q], links2[q], p_lo, p_hi)
                    # (Onto a neighbour's plane the positions are not equations 1–2's.)
                    nxt = NextLine(pos, ok, row, lo, hi) if walks and not onto_neighbour else none
                    lost_listed[pending] = _overrun(
                        src, pending, lw, walked, nxt, cand, lost_entries[pending]
                    )
                pending, p_lo, p_hi = (j, lo, hi) if walks and listing else (-1, 0, 0)

    def pass_columns(inter, canvas, sheets, layout, written, nt):
        """Pass 2: each line x of the intermediate image → line x of the canvas, written as
        it comes (line-major) into texture-ready planes (``layout``: texel i of line x is
        canvas texel x*hc + i). The offset map, one plane of (attributes, coverage), is
        walked straight into place. ``written`` (wc, 2) receives each canvas line's
        [first, last + 1) covered texels, for the passes after it to look only there.
        """
        dst, dst_off, dst_n, dst_c = layout
        hc, _, shift, dch = canvas
        split, reverse, thr = sheets
        wc, h2, c2 = inter.shape
        c = c2 - 2  # attributes, then target row and coverage
        single_plane = dst_n[0] == c + 1
        for ch in range(c + 1):
            single_plane = (
                single_plane and dst_n[ch] == c + 1 and dst_c[ch] == ch and dst_off[ch] == 0
            )
        # Each block's first line's codes (``encode_behind``), and after it none. No block
        # may be empty: the one before it would read across from the wrong seam.
        nt = max(1, min(nt, wc))
        seams = np.zeros((nt + 1, hc), np.float32)
        for t in prange(nt):
            pos = np.empty(h2)
            ok = np.empty(h2, np.bool_)
            links = np.empty(h2, np.uint8)
            inv = np.empty(h2)
            res = np.empty((hc, c + 1), np.float32)
            runs = np.empty(h2, np.uint8)
            x0 = t * wc // nt
            for x in range(x0, (t + 1) * wc // nt):
                src = inter[x]
                for i in range(h2):
                    pos[i] = src[i, c] - shift  # float64: exact
                    ok[i] = src[i, c + 1] > 0.5
                    runs[i] = np.uint8(int(src[i, c + 1]) & RUNS_ALONG)
                lo, hi = 0, h2  # the covered span of this line: all pass 1 wrote
                while lo < h2 and not ok[lo]:
                    lo += 1
                while hi > lo and not ok[hi - 1]:
                    hi -= 1
                if single_plane:
                    out = dst[x * hc * (c + 1) : (x + 1) * hc * (c + 1)].reshape((hc, c + 1))
                else:
                    out = res
                out[:, :] = 0.0
                if hi <= lo:
                    lo, hi = 0, 1  # nothing reached this line: one uncovered sample, a no-op
                args2 = (
                    Line(pos[lo:hi], ok[lo:hi], src[lo:hi, dch], src[lo:hi], runs[lo:hi], lo),
                    out,
                    Sheets(min(max(split - lo, 0), hi - lo), reverse, thr),
                    Scratch(links[lo:hi], inv[lo:hi]),
                )
                if k2 == 3:
                    first, end = _WALK3(*args2)
                elif k2 == 4:
                    first, end = _WALK4(*args2)
                elif k2 == 7:
                    first, end = _WALK7(*args2)
                else:
                    first, end = _WALK_ANY(*args2)
                written[x, 0], written[x, 1] = first, end
                src[lo:hi, :] = 0.0  # leave the scratch all zero for pass 1 (its doc says why)
                if not single_plane:
                    for i in range(hc):
                        p = x * hc + i
                        for ch in range(c + 1):
                            dst[dst_off[ch] + p * dst_n[ch] + dst_c[ch]] = res[i, ch]
                encode_behind(canvas, layout, x, x0, seams[t], written)
        for t in range(nt):  # each block's last line, across to the next block's first
            x0, x1 = t * wc // nt, (t + 1) * wc // nt
            if x1 > x0:
                encode_line(canvas, layout, x1 - 1, seams[t + 1], True, written[x1 - 1])

    return (
        _cached_as(pass_rows, f"pass_rows_c{c}", parallel=True),
        _cached_as(pass_columns, f"pass_columns_c{c}", parallel=True),
    )


# --- the canvas' bounds, for the face views ----------------------------------------------------


@njit(cache=True, error_model="numpy")  # (no fastmath: the bounds must be numpy's to the bit)
def reach_bounds(pos, disp, d_lo, d_hi, nearest, base, k3, min_den, slack):
    """``prewarp.line_reach`` over all lines of one axis, reduced: the least of the lines'
    low ends and the greatest of their high ends (NaN ends skipped), and whether any low
    end is finite. The same float64 operations in the same order as the numpy form
    (``kernels_ref.exact_warp_bounds``) in a fraction of its time: the face views call it
    twice per face per frame."""
    lo_min, hi_max, finite = math.inf, -math.inf, False
    floor = max(min_den, 1e-6)
    for i in range(pos.size):
        lo = math.nan
        if not math.isnan(d_lo[i]):
            lo = min(max(max(d_lo[i], nearest) - slack, 0.0), 1.0)
        hi = math.nan
        if d_hi[i] >= nearest:
            hi = min(max(d_hi[i] + slack, 0.0), 1.0)
        a = pos[i] + disp[i] * _bounded(lo, base, k3, floor)
        b = pos[i] + disp[i] * _bounded(hi, base, k3, floor)
        if math.isnan(a):
            a = b
        elif math.isnan(b):
            b = a
        if math.isnan(a):
            continue  # (a line without kept samples)
        low, high = min(a, b), max(a, b)
        finite = finite or math.isfinite(low)
        lo_min, hi_max = min(lo_min, low), max(hi_max, high)
    return lo_min, hi_max, finite


@njit(inline="always", cache=True, error_model="numpy")
def _bounded(d, base, k3, floor):
    """``prewarp._bounded_ratio`` of one depth (NaN stays NaN)."""
    dd = d - base
    den = 1.0 + k3 * dd
    if math.isnan(den):
        return math.nan
    return dd / max(den, floor)
