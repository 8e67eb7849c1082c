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
(``_rescue``). A ball's silhouettes: up to 1.8 % mismatch without, 0.8 % with; the tests
check it against a z-buffered splat.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import get_num_threads, njit, prange

from relief_core.prewarp import Canvas, Coefficients, FaceWarp, line_reach, padded_positions
from relief_core.scene import Contour

_JIT = {"cache": True, "error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}


def _cached_as(fn, name: str, parallel: bool = False):
    """``njit`` a function made by a factory under a name of its own. Numba keys its disk
    cache by qualified name (plus closure contents, which for a closed-over dispatcher is
    little more than its name): with a name per variant each walker and pass has its own
    cache files, and one channel count's compiled kernel cannot be served for another's."""
    fn.__qualname__ = f"{fn.__qualname__.rsplit('.', 1)[0]}.{name}"
    fn.__name__ = name
    return njit(parallel=parallel, **_JIT)(fn)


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


JOINED, LONE = np.uint8(1), np.uint8(2)  # a sample's links (see walk_line)
# What wrote an output position (walk_line's ``who``): a segment's lower sample (≥ 0), or:
NOTHING, LONE_WRITE = np.int32(-1), np.int32(-2)


@njit(inline="always", **_JIT)
def _mark_joins(line, who, pos, links, joins):
    """Pass 1, after walking a line: where its positions i and i + 1 show one sheet
    (``_line_joins``), coverage 3 instead of 1 at i (pass 2 reads > ½ as covered, > 1½ as
    "runs on to the next line"); ``who`` is left all NOTHING again. Only the span the
    line's samples can reach is looked at."""
    if pos.shape[0] == 0:
        return
    length = line.shape[0]
    cov = line.shape[1] - 1
    i0 = min(max(int(math.floor(np.min(pos))), 0), length)
    i1 = max(min(int(math.ceil(np.max(pos))) + 1, length), i0)
    _line_joins(who, pos, links, i0, i1, joins)
    for i in range(i0, i1):
        if joins[i]:
            line[i, cov] = 3.0
        who[i] = NOTHING


@njit(**_JIT)
def _line_joins(who, pos, links, i0, i1, joins):
    """After a walk: whether each output position i and i + 1 (of [i0, i1)) show one sheet —
    both written by segments of one joined chain of samples whose samples between them all
    land within [i, i + 1]. Compressed surface passes (its samples are squeezed between the
    two positions); a fold does not (the samples between them — hidden there — land
    elsewhere), nor a tear (a link in the chain is missing). joins[i]: 1 or 0."""
    for i in range(i0, i1 - 1):
        joins[i] = 0
        wa, wb = who[i], who[i + 1]
        if wa < 0 or wb < 0:
            continue
        lo, hi = min(wa, wb), max(wa, wb)
        ok = True
        for s in range(lo + 1, hi + 1):  # the samples between the two segments, and links
            p = pos[s]
            if (links[s - 1] & JOINED) == 0 or p < i or p > i + 1:
                ok = False
                break
        joins[i] = 1 if ok else 0
    if i1 > i0:
        joins[i1 - 1] = 0


def _walker(k: int):  # noqa: C901 (a factory: mccabe counts the kernels it makes)
    """``walk_line`` for lines carrying k interpolated channels (then coverage); k = 0:
    any number, read from ``out``. With k a compile-time constant numba unrolls the
    per-texel channel loops into vector loads and stores."""

    # Indices are cast to unsigned where the walk reads and writes: with a signed index
    # numba adds a wrap-around test for negative ones to every access (docs/speed.md).
    @njit(inline="always", **_JIT)
    def fill(pos, vals, out, a, b, inv, who):
        """Write positions ceil(min)..floor(max) of [pos[a], pos[b]], interpolating the k
        channels; inv = 1/(pos[b] - pos[a]) (0 where they coincide). ``who`` records the
        segment (its lower sample) that wrote each position."""
        length = out.shape[0]
        kk = k if k else out.shape[1] - 1
        ua, ub = np.uint64(a), np.uint64(b)
        pa, pb = pos[ua], pos[ub]
        lo = min(pa, pb)
        hi = max(pa, pb)
        if hi < 0.0 or lo > length - 1.0:
            return
        i0 = int(math.ceil(lo)) if lo > 0.0 else 0
        i1 = int(math.floor(hi)) if hi < length - 1.0 else length - 1
        for i in range(i0, i1 + 1):
            # The channels are float32: interpolated in float64 each was converted there
            # and back.
            t = np.float32((i - pa) * inv)
            ui = np.uint64(i)
            for c in range(kk):
                va = vals[ua, c]
                out[ui, c] = va + t * (vals[ub, c] - va)
            out[ui, kk] = 1.0
            who[ui] = min(a, b)

    @njit(inline="always", **_JIT)
    def splat(pos, vals, out, a, who):
        """Write sample a to its nearest position (a sample joined to neither neighbour);
        ``who`` there: LONE_WRITE (no segment)."""
        ua = np.uint64(a)
        p = pos[ua]
        if p < -0.5 or p >= out.shape[0] - 0.5:
            return
        i = np.uint64(int(math.floor(p + 0.5)))
        kk = k if k else out.shape[1] - 1
        for c in range(kk):
            out[i, c] = vals[ua, c]
        out[i, kk] = 1.0
        who[i] = LONE_WRITE

    def walk_line(pos, ok, dkey, vals, out, split, reverse, thr, links, inv, who):
        """One 1-D forward warp of n samples into ``out`` (L positions × (k+1): k channels,
        coverage).

        pos: target positions; ok: sample valid; dkey: depth, the joining key; vals: (n, ≥k)
        the channels interpolated (the first k); links, inv: scratch (n,), links written
        as JOINED (sample a is joined to a + 1) | LONE (valid, joined to neither
        neighbour: splatted). The walk is occlusion-compatible: the left sheet (samples
        0..split−1) from sample 0 toward the epipole, the right sheet (split..n−1) from n−1
        toward it, then the segment straddling the epipole; a later write wins.
        ``reverse`` (k3 < 0, eye behind the plane) runs the same walk backwards. ``who``
        (L,): what wrote each position (``fill``, ``splat``; the caller sets it to NOTHING).
        """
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
        if not reverse:
            for a in range(split):
                ua = np.uint64(a)
                if links[ua] & LONE:
                    splat(pos, vals, out, a, who)
                if a + 1 < split and links[ua] & JOINED:
                    fill(pos, vals, out, a, a + 1, inv[ua], who)
            for a in range(n - 1, split - 1, -1):
                ua = np.uint64(a)
                if links[ua] & LONE:
                    splat(pos, vals, out, a, who)
                if a - 1 >= split and links[ua - one] & JOINED:
                    fill(pos, vals, out, a, a - 1, -inv[ua - one], who)
            if straddle:
                fill(pos, vals, out, split - 1, split, inv[split - 1], who)
        else:
            if straddle:
                fill(pos, vals, out, split - 1, split, inv[split - 1], who)
            for a in range(split, n):
                ua = np.uint64(a)
                if a - 1 >= split and links[ua - one] & JOINED:
                    fill(pos, vals, out, a, a - 1, -inv[ua - one], who)
                if links[ua] & LONE:
                    splat(pos, vals, out, a, who)
            for a in range(split - 1, -1, -1):
                ua = np.uint64(a)
                if a + 1 < split and links[ua] & JOINED:
                    fill(pos, vals, out, a, a + 1, inv[ua], who)
                if links[ua] & LONE:
                    splat(pos, vals, out, a, who)

    return _cached_as(walk_line, f"walk_line_k{k}")


# The channel counts the renderer warps — the offset map (u_s, v_s, d) and the software
# method's pre-warped maps (colour or normals, + d; both + d) — each with the target row
# in pass 1. Each pass picks its walker by a closure constant (``_passes``), so numba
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


@njit(**_JIT)
def _on_grid(moved, j, a):
    """Whether sample a of line j stands at its grid position (not a contour sample)."""
    return moved[j, a, 0] == 0.0 and moved[j, a, 1] == 0.0


@njit(**_JIT)
def _overrun(samples, j, dch, lw, pos, ok, vals, split, links, first, end, cand, out):
    """Samples of source line j that pass 1 loses though pass 2 could need them: those a
    later sample of the walk lands on or behind (the surface folds over along this axis),
    and those ``_unrepresented``. Only those whose surface faces the eye are kept — the
    warp keeps the orientation of the source grid there (a positive Jacobian: the eye and
    the capture direction see the same side); a sample seen from behind is hidden on a
    closed object. Contour samples are not listed. Each is listed in ``out`` as
    (attributes…, position, target row); returns how many. Only the line's span [first,
    end) was walked: outside it ``pos``, ``ok`` and ``links`` hold another line's values.
    ``cand``: scratch for the candidates' indices — found first by a branch-free sweep
    (most samples are none), then tested."""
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
        # one across it (recomputed: the next line is another thread's).
        up = a + 1 < end and ok[a + 1] and _on_grid(lw.moved, j, a + 1)
        b, sb = (a + 1, 1.0) if up else (a - 1, -1.0)
        if b < first or not ok[b] or not _on_grid(lw.moved, j, b):
            b = -1
        r = math.nan
        jn, sj = j, 1.0
        for side in range(2):  # the next line, else the previous one
            jn, sj = (j + 1, 1.0) if side == 0 else (j - 1, -1.0)
            if 0 <= jn < h2 and _on_grid(lw.moved, jn, a):
                r = _depth_ratio(samples[jn, a, dch], lw.k3, lw.base, lw.min_den, lw.table, levels)
            if r == r:  # (not NaN: a point there)
                break
        if b >= 0 and r == r:
            xn = _on_canvas(lw.xs[a], lw.ax[a], r, lw.ox, lw.inv_pitch) - lw.sx
            yn = _on_canvas(lw.ys[jn], lw.ay[jn], r, lw.oy, lw.inv_pitch)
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


@njit(**_JIT)
def _rescue(lost, nlost, dch, shift, hc, wc, out, best, stamp, frame):
    """After pass 2: draw the samples pass 1 lost, each at its nearest canvas texel (wc
    lines of hc), where the two passes left the texel uncovered; the nearest (smallest d)
    wins among them.

    ``lost[j]``: line j's entries (attributes…, position, target row). ``best`` holds the
    depth rescued at a texel where ``stamp`` equals ``frame`` (a number new for each run, so
    neither needs clearing). It runs on one thread: every thread would still read every
    entry (docs/speed.md has the alternatives measured).
    """
    c = lost.shape[2] - 2
    dst, dst_off, dst_n, dst_c = out
    # Unsigned indices, as in the walk: numba tests every signed one for wrap-around.
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    for j in range(lost.shape[0]):
        entries = lost[j]
        for m in range(nlost[j]):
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
            dst[cov + p * u(dst_n[c])] = 1.0
            stamp[p] = frame
            best[p] = d


# Coverage written where _close_pinholes filled a texel: covered for the shaders (> ½), but
# never itself a neighbour that lets another texel be filled (< 1), so the result does not
# depend on the order the texels are visited in (the GPU visits them all at once).
FILLED = 0.75


@njit(**_JIT)
def _close_pinholes(lost, nlost, shift, hc, wc, out, dch, thr, stamp, frame):
    """After the rescue: fill the pinholes it left where it drew a region of lost samples
    one texel each. An uncovered texel next to a rescued one is filled with the mean of its
    two neighbours along a canvas axis when both are covered, joined (|Δd| ≤ thr) and one
    of them was rescued — along the axis whose pair differs less in depth; coverage FILLED.
    Only the rescued texels' neighbours are looked at (the lost list says where they are)."""
    dst, dst_off, dst_n, dst_c = out
    c = dst_n.shape[0] - 1
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    dd = u(dst_off[dch] + dst_c[dch])
    step_c, step_d = u(dst_n[c]), u(dst_n[dch])
    for j in range(lost.shape[0]):
        entries = lost[j]
        for m in range(nlost[j]):
            e = entries[u(m)]
            x0 = int(math.floor(e[c] + 0.5))
            y0 = int(math.floor(e[c + 1] - shift + 0.5))
            if x0 < 0 or x0 >= wc or y0 < 0 or y0 >= hc or stamp[u(x0 * hc + y0)] != frame:
                continue  # off the canvas, or not what the rescue drew there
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
                    if dst[cov + pa * step_c] != 1.0 or dst[cov + pb * step_c] != 1.0:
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
                dst[cov + p * step_c] = FILLED


@njit(inline="always", **_JIT)
def link_coverage(along, across):
    """A covered texel's coverage: ½ + (1 + along + 2·across)/8 — above ½ like any covered
    texel's (0 where there is none), with the two link bits in eighths, which f16, u16 and
    u8 offset maps all keep (reconstruct.glsl reads them back)."""
    return 0.5 + (1.0 + (1.0 if along else 0.0) + (2.0 if across else 0.0)) / 8.0


@njit(**_JIT)
def encode_links(hc, wc, out, came_from, runs_on):
    """Write into each covered texel's coverage which of its neighbours it shows one sheet of
    surface with (``link_coverage``): along — the next texel of its pass-2 line, the
    texture's next column — where the walk's chain ran on (``_line_joins``); across — the
    same position of the next line, the texture's next row — where both samples pass 2
    placed it between ran on to the next line in pass 1, and the next line's texel came
    from the same or an adjacent pair. A texel the rescue drew, or that closes a pinhole,
    came from no chain: it runs on to nothing."""
    dst, dst_off, dst_n, dst_c = out
    c = dst_n.shape[0] - 1
    u = np.uint64
    cov = u(dst_off[c] + dst_c[c])
    step = u(dst_n[c])
    for x in range(wc):
        for y in range(hc):
            p = u(x * hc + y)
            if dst[cov + p * step] <= 0.5:
                dst[cov + p * step] = 0.0
                continue
            bits = runs_on[p] if came_from[p] >= 0 else np.uint8(0)
            along = (bits & 1) != 0 and y + 1 < hc and dst[cov + (p + u(1)) * step] > 0.5
            across = False
            if (bits & 2) != 0 and x + 1 < wc:
                q = p + u(hc)
                across = dst[cov + q * step] > 0.5 and came_from[q] >= 0
                across = across and abs(came_from[q] - came_from[p]) <= 1
            dst[cov + p * step] = link_coverage(along, across)


@functools.cache
def _passes(c: int):  # noqa: C901, PLR0915 (a factory: the counts are its kernels')
    """The two passes for samples of c channels, (pass_rows, pass_columns), each calling
    the walker for its channel count (c + 1 in pass 1: the target row rides along). The
    counts are closure constants: numba prunes the other branches and caches the result."""
    k1, k2 = c + 1, c

    def pass_rows(samples, dch, lw, thr, split, spans, inter, nt, lost, nlost, cross):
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
        (objects' faces) each line's samples that pass 1 lost are listed in lost[j],
        nlost[j] of them (``_overrun``).

        With ``cross`` lines the face is warped onto an adjacent face's plane (CrossLines),
        and equations 1–2 are not used.
        """
        h2, w2, c1 = samples.shape
        c = c1 - 1  # the last channel: a slot for the target row, written here
        xs, ys, ax, ay, k3, base, min_den, ox, oy, inv_pitch, sx, table, moved = lw
        lines, d_min = cross
        levels = table.shape[0] - 1  # −1: no table (see _depth_ratio)
        reverse = k3 < 0.0
        onto_neighbour = lines.shape[0] > 0
        for t in prange(nt):
            # Scratch once per thread, not per row (an allocation per line cost ~0.1 ms).
            pos = np.empty(w2)
            ok = np.empty(w2, np.bool_)
            links = np.empty(w2, np.uint8)
            inv = np.empty(w2)
            cand = np.empty(w2, np.int64)
            who = np.full(inter.shape[0], NOTHING, np.int32)
            joins = np.empty(inter.shape[0], np.uint8)
            for j in range(t * h2 // nt, (t + 1) * h2 // nt):
                lo, hi = spans[j, 0], spans[j, 1]
                if hi <= lo:
                    continue  # a row without surface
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
                    samples[j, a, c] = _on_canvas(ys[j] + dy, ayj - k3 * dy, dr, oy, inv_pitch)
                # The walk sees the span alone; outside it nothing is valid, so nothing is
                # joined across its ends and the sheets' split just clamps to it.
                args1 = (
                    pos[lo:hi],
                    ok[lo:hi],
                    samples[j, lo:hi, dch],
                    vals[lo:hi],
                    line,
                    min(max(split - lo, 0), hi - lo),
                    reverse,
                    thr,
                    links[lo:hi],
                    inv[lo:hi],
                    who,
                )
                if k1 == 4:
                    _WALK4(*args1)
                elif k1 == 5:
                    _WALK5(*args1)
                elif k1 == 8:
                    _WALK8(*args1)
                else:
                    _WALK_ANY(*args1)
                _mark_joins(line, who, pos[lo:hi], links[lo:hi], joins)
                if lost.shape[0] > 0:
                    nlost[j] = _overrun(
                        samples, j, dch, lw, pos, ok, vals, split, links, lo, hi, cand, lost[j]
                    )

    def pass_columns(inter, dch, thr, split, reverse, hc, shift, layout, nt, came_from, runs_on):
        """Pass 2: each line x of the intermediate image → line x of the canvas, written as
        it comes (line-major) into texture-ready planes (``layout``: texel i of line x is
        canvas texel x*hc + i). The offset map, one plane of (attributes, coverage), is
        walked straight into place.
        """
        dst, dst_off, dst_n, dst_c = layout
        wc, h2, c2 = inter.shape
        c = c2 - 2  # attributes, then target row and coverage
        single_plane = dst_n[0] == c + 1
        for ch in range(c + 1):
            single_plane = (
                single_plane and dst_n[ch] == c + 1 and dst_c[ch] == ch and dst_off[ch] == 0
            )
        for t in prange(nt):
            pos = np.empty(h2)
            ok = np.empty(h2, np.bool_)
            links = np.empty(h2, np.uint8)
            inv = np.empty(h2)
            res = np.empty((hc, c + 1), np.float32)
            who = np.full(hc, NOTHING, np.int32)
            joins = np.empty(hc, np.uint8)
            for x in range(t * wc // nt, (t + 1) * wc // nt):
                src = inter[x]
                for i in range(h2):
                    pos[i] = src[i, c] - shift  # float64: exact
                    ok[i] = src[i, c + 1] > 0.5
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
                    pos[lo:hi],
                    ok[lo:hi],
                    src[lo:hi, dch],
                    src[lo:hi],
                    out,
                    min(max(split - lo, 0), hi - lo),
                    reverse,
                    thr,
                    links[lo:hi],
                    inv[lo:hi],
                    who,
                )
                if k2 == 3:
                    _WALK3(*args2)
                elif k2 == 4:
                    _WALK4(*args2)
                elif k2 == 7:
                    _WALK7(*args2)
                else:
                    _WALK_ANY(*args2)
                _line_joins(who, pos[lo:hi], links[lo:hi], 0, hc, joins)
                # What the shader needs to tell one sheet from a fold (``encode_links``): per
                # texel the chain it came from and whether it runs on along the line, and
                # across it — where both samples it lies between ran on in pass 1.
                for i in range(hc):
                    w = who[i]
                    p = x * hc + i
                    if w < 0:
                        came_from[p] = NOTHING
                        runs_on[p] = 0
                    else:
                        came_from[p] = w + lo
                        across = (src[lo + w, c + 1] > 1.5) & (src[lo + w + 1, c + 1] > 1.5)
                        runs_on[p] = joins[i] | (np.uint8(2) if across else np.uint8(0))
                    who[i] = NOTHING
                src[lo:hi, :] = 0.0  # leave the scratch all zero for pass 1 (its doc says why)
                if not single_plane:
                    for i in range(hc):
                        p = x * hc + i
                        for ch in range(c + 1):
                            dst[dst_off[ch] + p * dst_n[ch] + dst_c[ch]] = res[i, ch]

    return (
        _cached_as(pass_rows, f"pass_rows_c{c}", parallel=True),
        _cached_as(pass_columns, f"pass_columns_c{c}", parallel=True),
    )


COVERAGE = -1  # in a plane layout: the coverage channel


@dataclass
class Warped:
    """The pre-warped planes of one face, as stored for upload.

    Each plane is stored line by line as the second pass wrote it: with ``transposed``
    (the warp ran rows first, see ``Prewarper.run``, so its second pass walked canvas
    columns) as (Wc, Hc, n), else (Hc, Wc, n). The shaders swap canvas coordinates instead
    of the CPU copying.

    ``stage_ms``: how long this warp's stages took — pass 1 (with the listing of what it
    loses, when rescued), pass 2, the rescue's drawing — for the benchmarks' breakdown.
    """

    planes: list[np.ndarray]
    transposed: bool
    stage_ms: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def plane(self, i: int) -> np.ndarray:
        """Plane i as (Hc, Wc, n), rows of the canvas first (a view, no copy)."""
        p = self.planes[i]
        return p.transpose(1, 0, 2) if self.transposed else p


class Workspace:
    """Memory the pre-warps of one frame share.

    ``scratch``: the intermediate image between the passes, needed only during one warp
    (all zero between warps: pass 2 clears what pass 1 wrote):
    one grow-only buffer for every face. ``output``: each face's planes, carved one after
    another from a per-frame arena (they must live until the upload) and reused by the next
    frame, so the frame holds what its canvases need, not every pre-warper its last
    canvas' size.
    """

    def __init__(self) -> None:
        self._scratch = np.empty(0, np.float32)
        self._arena = np.empty(0, np.float32)
        self._used = 0

    def new_frame(self) -> None:
        self._used = 0  # last frame's planes may now be overwritten

    def scratch(self, shape: tuple[int, ...]) -> np.ndarray:
        n = int(np.prod(shape))
        if self._scratch.size < n:
            self._scratch = np.zeros(n, np.float32)  # zero: what pass 1 expects
        return self._scratch[:n].reshape(shape)

    def output(self, n: int) -> np.ndarray:
        if self._used + n > self._arena.size:
            # Grow; planes already handed out this frame keep the old block alive.
            self._arena = np.empty(max(2 * self._arena.size, self._used + n), np.float32)
            self._used = 0
        out = self._arena[self._used : self._used + n]
        self._used += n
        return out


class Prewarper:
    """Pre-warps one relief's attributes; owns the reusable per-relief buffers.

    ``padded``: (H+2, W+2, C) float32 samples at ``padded_positions`` (the texel centres
    and the half-texel border), ``dch`` the channel of d. ``planes`` says how the result
    is laid out for upload: one list per texture of attribute channels (COVERAGE for
    coverage), e.g. ``[[0, 1, 2, COVERAGE]]`` is the offset map (u_s, v_s, d, coverage).
    Built once per relief; per frame only canvas-sized buffers are reallocated, and only
    when the canvas changes size.
    """

    def __init__(
        self,
        padded: np.ndarray,
        dch: int,
        planes: list[list[int]],
        shifts: np.ndarray | None = None,
    ) -> None:
        h2, w2, self.channels = padded.shape
        # Only rows and columns holding a valid sample are walked: empty texels (an object
        # face's background) never write, so cropping them away changes nothing but time.
        valid = padded[:, :, dch] >= 0.0
        rows, cols = np.nonzero(valid.any(axis=1))[0], np.nonzero(valid.any(axis=0))[0]
        if rows.size == 0:
            rows = cols = np.array([0])
        self._rows = slice(int(rows[0]), int(rows[-1]) + 1)
        self._cols = slice(int(cols[0]), int(cols[-1]) + 1)
        cropped = padded[self._rows, self._cols]
        # One more channel: pass 1 writes each sample's target row there and walks the line
        # as it is (no copy of its attributes per frame).
        self.samples = np.empty((*cropped.shape[:2], self.channels + 1), np.float32)
        self.samples[:, :, : self.channels] = cropped
        dv = np.where(valid[self._rows, self._cols], self.samples[:, :, dch], np.nan)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # lines without a sample
            # Each cropped row's and column's depth range: where pass 1 can send its samples.
            self._row_d = (np.nanmin(dv, axis=1), np.nanmax(dv, axis=1))
            self._col_d = (np.nanmin(dv, axis=0), np.nanmax(dv, axis=0))
        # Each line's [first, last + 1) valid sample, rows and columns: what pass 1 walks.
        self._row_spans = _valid_spans(valid[self._rows, self._cols])
        self._col_spans = _valid_spans(valid[self._rows, self._cols].T)
        self._samples_t: np.ndarray | None = None  # columns-first copy, made when first needed
        # Each sample's offset from its grid position (``contour_shifts``; 0 without a mask).
        self._shifts = np.zeros((*cropped.shape[:2], 2), np.float32)
        if shifts is not None:
            self._shifts[:] = shifts[self._rows, self._cols]
        self._shifts_t: np.ndarray | None = None
        self.dch = dch
        self.planes = planes
        self.xs = padded_positions(w2 - 2)[self._cols]
        self.ys = padded_positions(h2 - 2)[self._rows]
        self._inter = np.empty((0, 0, 0), np.float32)
        self._lost = np.empty(0, np.float32)  # pass 1's lost samples (objects)
        # The rescue's per-texel depth and the run that wrote it (see ``_rescue``).
        self._rescued_d = np.empty(0, np.float32)
        self._rescued_at = np.zeros(0, np.int32)
        # Pass 2's record of each canvas texel (``encode_links``).
        self._came_from = np.empty(0, np.int32)
        self._runs_on = np.empty(0, np.uint8)
        self._runs = 0
        self._buf = np.empty(0, np.float32)
        counts = [len(p) for p in planes]
        self._plane_start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self._dst_n = np.zeros(self.channels + 1, np.int64)
        self._dst_c = np.zeros(self.channels + 1, np.int64)
        self._dst_plane = np.zeros(self.channels + 1, np.int64)
        seen = set()
        for pi, plane in enumerate(planes):
            for ci, ch in enumerate(plane):
                idx = self.channels if ch == COVERAGE else ch
                self._dst_n[idx], self._dst_c[idx], self._dst_plane[idx] = counts[pi], ci, pi
                seen.add(idx)
        if seen != set(range(self.channels + 1)):
            raise ValueError(
                f"planes {planes} must place each of {self.channels} channels "
                "and coverage exactly once"
            )

    def run(
        self,
        fw: FaceWarp,
        thr: float,
        table: np.ndarray | None = None,
        order: str = "auto",
        workspace: Workspace | None = None,
        rescue: bool | None = None,
    ) -> Warped:
        """Pre-warp into the view's canvas; uncovered texels are all zero.

        With a ``workspace`` the result's planes live in it until its next frame; without,
        in this pre-warper's own buffers until its next run.

        ``order``: "rows" (Oliveira's horizontal pass first), "columns", or "auto". The
        first pass decides visibility from its own axis' motion alone, so samples that fold
        over in it but move apart along the other axis are lost; "auto" runs first the pass
        along which samples move less (in a side view, columns), which loses the fewest.

        ``rescue``: draw what pass 1 still lost into the holes it left (``_overrun``,
        ``_rescue``); by default as ``rescued_by_default`` says, for faces seen from their
        capture side. (Seen from behind nothing is drawn anyway; onto a neighbour's plane
        pass 1 loses nothing: no sample moves along it with its depth.)
        """
        plan = self._plan(fw, order, table)
        if rescue is None:
            rescue = rescued_by_default(thr)
        rescue = rescue and fw.k3 > 0.0 and fw.cross is None
        buffers = self._buffers(plan, workspace, rescue)
        stage_ms = self._stages(plan, buffers, thr, fw.k3 < 0.0, rescue)
        texels = plan.lines * plan.length
        planes = []
        for pi, plane in enumerate(self.planes):
            start = int(self._plane_start[pi]) * texels
            flat = buffers.layout.dst[start : start + texels * len(plane)]
            planes.append(flat.reshape(plan.lines, plan.length, len(plane)))
        # Pass 2 writes canvas columns (rows first) or rows (columns first) as they come.
        transposed = fw.cross is not None or not plan.columns_first
        return Warped(planes=planes, transposed=transposed, stage_ms=stage_ms)

    def _plan(self, fw: FaceWarp, order: str, table: np.ndarray | None) -> _Plan:
        """Which pass goes first, and what each pass walks: the source lines (only those
        that can reach the canvas), the equations' terms along them, the canvas' size."""
        cv, drawn = fw.canvas, fw.drawn_canvas
        shift = fw.canvas_offset
        cross = fw.cross
        if cross is not None:  # onto a neighbour's plane: its lines are the ones to walk first
            columns_first = cross.columns_first
        elif order == "auto":
            columns_first = float(np.max(np.abs(fw.ax))) > float(np.max(np.abs(fw.ay)))
        else:
            columns_first = order == "columns"
        ax, ay = fw.ax[self._cols], fw.ay[self._rows]
        # The sheets' split within the crop: samples left of (above) the epipole stay a prefix.
        sign = 1.0 if fw.k3 >= 0.0 else -1.0
        split_x = int(np.count_nonzero(ax * sign > 0.0))
        split_y = int(np.count_nonzero(ay * sign > 0.0))
        if columns_first:
            if self._samples_t is None:
                self._samples_t = np.ascontiguousarray(self.samples.transpose(1, 0, 2))
                # (along the line and across it: y and x)
                self._shifts_t = np.ascontiguousarray(self._shifts.transpose(1, 0, 2)[:, :, ::-1])
            assert self._shifts_t is not None
            moved = self._shifts_t
            samples, first, second = (
                self._samples_t,
                (self.ys, ay, drawn.oy),
                (self.xs, ax, drawn.ox),
            )
            splits, lines, length = (split_y, split_x), cv.height, cv.width
            shifts, cut_origin = (shift[1], shift[0]), cv.ox
        else:
            samples, first, second = self.samples, (self.xs, ax, drawn.ox), (self.ys, ay, drawn.oy)
            moved = self._shifts
            splits, lines, length = (split_x, split_y), cv.width, cv.height
            shifts, cut_origin = shift, cv.oy
        line_coeffs = np.empty((0, 4))
        if cross is not None:
            # Pass 1 writes the canvas' x, pass 2 its y, whichever source lines went first.
            crop = self._cols if columns_first else self._rows
            line_coeffs = np.ascontiguousarray(cross.lines[crop])
            splits = (0, min(max(cross.split - crop.start, 0), line_coeffs.shape[0]))
            lines, length = cv.width, cv.height
        # Only the source lines whose samples — or the fills to their neighbours — can land
        # on the canvas lines pass 2 produces: all of them for the face's whole canvas, a few
        # when the view clipped the canvas to what it sees.
        lo, hi = 0, samples.shape[0]
        if fw.drawn is not None:  # an uncut canvas holds every sample: all lines are needed
            depth_range = self._col_d if columns_first else self._row_d
            lo, hi = needed_lines(
                second[0], second[1], cut_origin, depth_range, fw.coeffs, cv, length
            )
        lw = LineWarp(
            first[0],
            second[0][lo:hi],
            first[1],
            second[1][lo:hi],
            float(fw.k3),
            float(fw.base),
            float(fw.coeffs.min_den),
            float(first[2]),
            float(second[2]),
            1.0 / cv.pitch,
            float(shifts[0]),
            np.empty(0) if table is None else table,
            moved[lo:hi],
        )
        return _Plan(
            columns_first,
            samples[lo:hi],
            (self._col_spans if columns_first else self._row_spans)[lo:hi],
            lw,
            CrossLines(line_coeffs, cross.d_min if cross is not None else 0.0),
            (splits[0], min(max(splits[1] - lo, 0), hi - lo)),
            float(shifts[1]),
            lines,
            length,
        )

    def _buffers(self, plan: _Plan, workspace: Workspace | None, rescue: bool) -> _Buffers:
        """The passes' memory for this canvas: the workspace's, else this pre-warper's own;
        reallocated only when the canvas outgrows it."""
        n1, c = plan.samples.shape[0], self.channels
        texels = plan.lines * plan.length
        if self._came_from.size < texels:
            self._came_from = np.empty(texels, np.int32)
            self._runs_on = np.empty(texels, np.uint8)
        if workspace is not None:
            inter = workspace.scratch((plan.lines, n1, c + 2))
            buf = workspace.output(texels * (c + 1))
        else:
            if self._inter.shape[:2] != (plan.lines, n1):
                self._inter = np.zeros((plan.lines, n1, c + 2), np.float32)
            if self._buf.size != texels * (c + 1):
                self._buf = np.empty(texels * (c + 1), np.float32)
            inter, buf = self._inter, self._buf
        layout = Layout(buf, self._plane_start[self._dst_plane] * texels, self._dst_n, self._dst_c)
        if rescue:
            # (Kept between runs: a fresh 1.6 MB list every frame cost its page faults.)
            size = n1 * plan.samples.shape[1] * (c + 2)
            if self._lost.size < size:
                self._lost = np.empty(size, np.float32)
            lost = self._lost[:size].reshape((n1, plan.samples.shape[1], c + 2))
            nlost = np.zeros(n1, np.int64)
            if self._rescued_at.size < texels:
                self._rescued_d = np.empty(texels, np.float32)
                self._rescued_at = np.zeros(texels, np.int32)
                self._runs = 0
            self._runs = self._runs % (2**31 - 1) + 1  # never 0: what the stamps start as
            if self._runs == 1:
                self._rescued_at[:] = 0  # (once in 2³¹ runs: a wrapped stamp could match)
        else:
            lost = np.empty((0, 1, c + 2), np.float32)
            nlost = np.zeros(1, np.int64)
        return _Buffers(
            inter, layout, lost, nlost, self._came_from[:texels], self._runs_on[:texels]
        )

    def _stages(
        self, plan: _Plan, b: _Buffers, thr: float, reverse: bool, rescue: bool
    ) -> tuple[float, float, float]:
        """Pass 1, pass 2 (with the links it found written down), the rescue: their times
        in ms."""
        pass_rows, pass_columns = _passes(self.channels)
        dch = self.dch
        threads = get_num_threads()  # (called in a kernel it makes numba refuse to cache it)
        t0 = time.perf_counter()
        pass_rows(
            plan.samples, dch, plan.lw, thr, plan.splits[0], plan.spans, b.inter, threads,
            b.lost, b.nlost, plan.cross,
        )  # fmt: skip
        t1 = time.perf_counter()
        pass_columns(
            b.inter, dch, thr, plan.splits[1], reverse, plan.length, plan.shift, b.layout,
            threads, b.came_from, b.runs_on,
        )  # fmt: skip
        t2 = t3 = time.perf_counter()
        if rescue:
            length, lines = plan.length, plan.lines
            _rescue(
                b.lost, b.nlost, dch, plan.shift, length, lines, b.layout, self._rescued_d,
                self._rescued_at, self._runs,
            )  # fmt: skip
            _close_pinholes(
                b.lost, b.nlost, plan.shift, length, lines, b.layout, dch, thr,
                self._rescued_at, self._runs,
            )  # fmt: skip
            t3 = time.perf_counter()
        t_encode = time.perf_counter()
        encode_links(plan.length, plan.lines, b.layout, b.came_from, b.runs_on)
        encoding = time.perf_counter() - t_encode  # (pass 2's: what it found, written down)
        return ((t1 - t0) * 1e3, (t2 - t1 + encoding) * 1e3, (t3 - t2) * 1e3)


class _Plan(NamedTuple):
    """What one run walks (Prewarper._plan)."""

    columns_first: bool
    samples: np.ndarray  # the source lines pass 1 walks
    spans: np.ndarray  # each one's valid samples, [lo, hi)
    lw: LineWarp
    cross: CrossLines
    splits: tuple[int, int]  # the sheets' split along pass 1's lines and pass 2's
    shift: float  # pass 2's cut-canvas shift, whole texels
    lines: int  # pass 2's lines (canvas columns when rows go first)
    length: int  # the canvas texels along each


class _Buffers(NamedTuple):
    """One run's memory (Prewarper._buffers)."""

    inter: np.ndarray  # between the passes, all zero on arrival
    layout: Layout
    lost: np.ndarray  # pass 1's lost samples per line (empty: no rescue)
    nlost: np.ndarray
    came_from: np.ndarray  # pass 2's record per canvas texel (encode_links)
    runs_on: np.ndarray


def rescued_by_default(thr: float) -> bool:
    """Whether a face joined by threshold ``thr`` gets the rescue when none is asked for:
    a joining threshold marks an object's face, which folds over at every silhouette (a
    [[relief]] joins every neighbour, and its two passes are compared with the reference
    as they are). The CPU and the GPU pre-warp both go by it."""
    return thr < math.inf


def _valid_spans(valid: np.ndarray) -> np.ndarray:
    """(lines, 2) int64: each line's [first, last + 1) valid sample; [0, 0) if none."""
    n = valid.shape[1]
    anyv = valid.any(axis=1)
    first = np.where(anyv, np.argmax(valid, axis=1), 0)
    last = np.where(anyv, n - np.argmax(valid[:, ::-1], axis=1), 0)
    return np.ascontiguousarray(np.stack([first, last], axis=1), dtype=np.int64)


def needed_lines(
    pos: np.ndarray,
    disp: np.ndarray,
    origin: float,
    depth_range: tuple[np.ndarray, np.ndarray],
    k: Coefficients,
    cv: Canvas,
    length: int,
) -> tuple[int, int]:
    """[lo, hi) of the source lines pass 2 needs: a line's samples land, along pass 2's axis,
    at (pos + disp·r(d) − origin)/pitch with r(d) monotone in d (``line_reach``), so between its
    shallowest and deepest sample's; it is needed when that interval — or its hull with a
    neighbour's, which pass 2 fills between — meets the canvas."""
    n = len(pos)
    if n == 0:
        return 0, 0
    reach_lo, reach_hi = line_reach(pos, disp, *depth_range, k)  # NaN: a line without samples
    lo_p, hi_p = (reach_lo - origin) / cv.pitch, (reach_hi - origin) / cv.pitch
    prev_lo, prev_hi = np.r_[np.nan, lo_p[:-1]], np.r_[np.nan, hi_p[:-1]]
    next_lo, next_hi = np.r_[lo_p[1:], np.nan], np.r_[hi_p[1:], np.nan]
    top = length + 0.5
    with np.errstate(invalid="ignore"):
        hits = (np.fmax(hi_p, np.fmax(prev_hi, next_hi)) >= -1.5) & (
            np.fmin(lo_p, np.fmin(prev_lo, next_lo)) <= top
        )
        # (Conservative: the hull of a line with both neighbours.)
    idx = np.nonzero(hits)[0]
    if idx.size == 0:
        return 0, 1
    return int(idx[0]), int(idx[-1]) + 1


EMPTY = -1.0  # the depth of a sample where there is no surface (an empty texel)


def masked_depth(depth: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Depth with EMPTY where the mask says there is no surface."""
    return depth if mask is None else np.where(mask, depth, EMPTY).astype(np.float32)


def offset_samples(
    depth: np.ndarray, mask: np.ndarray | None = None, contour: Contour | None = None
) -> np.ndarray:
    """Padded (u_s, v_s, d) samples for the offset map.

    u_s, v_s are normalised texture coordinates (v from the top row) of each sample's
    *position*, so the border samples sit on the quad's edge (u = 0 or 1) while their
    depth is clamped to the edge texel's, as docs/design.md's surface says. Empty texels
    (mask False) get d = EMPTY and are never warped — but those next to surface, which
    hold its contour (``Contour``, the mask's when not given): the depth of the texel they
    border, at the position half a texel from it, where its surface ends (as the border
    samples hold the edge texels' depth; warp them with ``contour_shifts``).
    """
    h, w = depth.shape
    c = _contour_of(mask, contour)
    out = np.empty((h + 2, w + 2, 3), np.float32)
    out[:, :, 0] = ((padded_positions(w) + 0.5) / w)[None, :]
    out[:, :, 1] = ((padded_positions(h) + 0.5) / h)[:, None]
    out[:, :, 2] = contour_padded(masked_depth(depth, mask)[:, :, None], mask, c)[:, :, 0]
    if c is not None:
        inner = out[1:-1, 1:-1]
        inner[:, :, 0] += c.shift[:, :, 0] / w
        inner[:, :, 1] += c.shift[:, :, 1] / h
    return out


def offset_prewarper(
    depth: np.ndarray, mask: np.ndarray | None = None, contour: Contour | None = None
) -> Prewarper:
    """The pre-warper of a relief's offset map: (u_s, v_s, d, coverage) of ``offset_samples``,
    its contour samples warped from where they stand."""
    c = _contour_of(mask, contour)
    samples = offset_samples(depth, mask, c)
    return Prewarper(samples, 2, [[0, 1, 2, COVERAGE]], contour_shifts(mask, c))


def _contour_of(mask: np.ndarray | None, contour: Contour | None) -> Contour | None:
    """The contour given (a relief's, computed once), else the mask's; None without one."""
    return None if mask is None else (contour or Contour.of(mask))


def contour_padded(
    image: np.ndarray, mask: np.ndarray | None, contour: Contour | None = None
) -> np.ndarray:
    """``edge_padded``, each contour sample (``Contour``, the mask's when not given) holding
    the values of the texel it borders; the border ring the edge texels' own (a contour's
    ring would stand a texel out)."""
    out = edge_padded(image)
    c = _contour_of(mask, contour)
    if c is not None:
        out[1:-1, 1:-1] = c.apply(image)
    return out


def contour_shifts(mask: np.ndarray | None, contour: Contour | None = None) -> np.ndarray | None:
    """(H+2, W+2, 2) float32: each padded sample's offset from its grid position (x, y in
    texels) — ±½ for the contour samples of ``contour_padded``, 0 elsewhere; None without a
    mask."""
    c = _contour_of(mask, contour)
    if c is None:
        return None
    h, w = c.source.shape
    out = np.zeros((h + 2, w + 2, 2), np.float32)
    out[1:-1, 1:-1] = c.shift
    return out


def edge_padded(image: np.ndarray) -> np.ndarray:
    """(H, W, C) → (H+2, W+2, C), border samples clamped to the edge texels."""
    return np.ascontiguousarray(
        np.pad(image, ((1, 1), (1, 1), (0, 0)), mode="edge"), dtype=np.float32
    )
