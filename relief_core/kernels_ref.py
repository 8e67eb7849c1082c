"""Plain-numpy reference of the two-pass warp in ``kernels`` — for tests, not for speed.

It states the same rules in a different way: every write of every line is listed
with its rank in the occlusion-compatible walk, and the highest rank at each
position wins. The numba kernel walks the lines and overwrites; the two must agree.
"""

from __future__ import annotations

import numpy as np

from relief_core.prewarp import Coefficients, FaceWarp, line_reach, padded_positions
from relief_core.warp_plan import WarpPlan, plan_warp


def _walk_ranks(n: int, split: int) -> tuple[np.ndarray, np.ndarray]:
    """Rank of visiting sample k, and of the segment between samples k and k+1."""
    k = np.arange(n)
    visit = np.where(k < split, 2 * k, 2 * split + 2 * (n - 1 - k))
    seg_k = np.arange(n - 1)
    seg = np.where(
        seg_k + 1 < split,
        2 * seg_k + 1,  # left sheet: k → k+1
        np.where(
            seg_k >= split, 2 * split + 2 * (n - 1 - (seg_k + 1)) + 1, 2 * n
        ),  # right; straddle
    )
    return visit, seg


def warp_lines(
    pos: np.ndarray,
    ok: np.ndarray,
    dkey: np.ndarray,
    vals: np.ndarray,
    split: int,
    reverse: bool,
    thr: float,
    length: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward-warp R lines of n samples each into R lines of ``length`` positions.

    pos, ok, dkey: (R, n); vals: (R, n, K). Returns (R, length, K+1) float32, coverage last;
    for each position the segment (its lower sample) that wrote it, −2 for a lone sample,
    −1 for none; and ``joined`` (R, n−1), sample k joined to k + 1.
    """
    r_count, n = pos.shape
    k_ch = vals.shape[2]
    out = np.zeros((r_count, length, k_ch + 1), np.float32)
    who = np.full((r_count, length), -1, np.int64)
    joined = ok[:, :-1] & ok[:, 1:] & (np.abs(dkey[:, :-1] - dkey[:, 1:]) <= thr)
    visit_rank, seg_rank = _walk_ranks(n, split)
    sign = -1 if reverse else 1

    lines, pixels, ranks, values, ids = [], [], [], [], []
    # Segments: from the sample farther from the epipole (a) to the nearer one (b).
    rr, kk = np.nonzero(joined)
    if rr.size:
        left = kk + 1 < split
        a = np.where(left | (kk == split - 1), kk, kk + 1)
        b = np.where(left | (kk == split - 1), kk + 1, kk)
        pa, pb = pos[rr, a], pos[rr, b]
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        i0 = np.ceil(np.clip(lo, 0.0, length)).astype(np.int64)
        i1 = np.floor(np.clip(hi, -1.0, length - 1.0)).astype(np.int64)
        count = np.maximum(i1 - i0 + 1, 0)
        seg = np.repeat(np.arange(rr.size), count)
        first = np.repeat(np.cumsum(count) - count, count)
        pix = i0[seg] + (np.arange(seg.size) - first)
        span = (pb - pa)[seg]
        t = np.where(span != 0.0, (pix - pa[seg]) / np.where(span != 0.0, span, 1.0), 0.0)
        va = vals[rr[seg], a[seg]]
        vb = vals[rr[seg], b[seg]]
        lines.append(rr[seg])
        pixels.append(pix)
        ranks.append(sign * seg_rank[kk[seg]])
        values.append(va + t[:, None] * (vb - va))
        ids.append(kk[seg])
    # Lone samples: joined to neither neighbour, splatted to the nearest position.
    jl = np.zeros_like(ok)
    jr = np.zeros_like(ok)
    jl[:, 1:] = joined
    jr[:, :-1] = joined
    lone = ok & ~jl & ~jr & (pos >= -0.5) & (pos < length - 0.5)
    rr, kk = np.nonzero(lone)
    if rr.size:
        lines.append(rr)
        pixels.append(np.floor(pos[rr, kk] + 0.5).astype(np.int64))
        ranks.append(sign * visit_rank[kk])
        values.append(vals[rr, kk].astype(np.float64))
        ids.append(np.full(kk.size, -2))
    if not lines:
        return out, who, joined
    line = np.concatenate(lines)
    pix = np.concatenate(pixels)
    rank = np.concatenate(ranks)
    val = np.concatenate(values)
    ident = np.concatenate(ids)
    order = np.lexsort((rank, pix, line))
    line, pix, val, ident = line[order], pix[order], val[order], ident[order]
    last = np.ones(line.size, bool)
    last[:-1] = (line[1:] != line[:-1]) | (pix[1:] != pix[:-1])
    out[line[last], pix[last], :k_ch] = val[last]
    out[line[last], pix[last], k_ch] = 1.0
    who[line[last], pix[last]] = ident[last]
    return out, who, joined


def one_sheet(who: np.ndarray, pos: np.ndarray, joined: np.ndarray) -> np.ndarray:
    """(R, length) bool: positions i and i + 1 of each line show one sheet of surface — the
    samples of the chain between the two segments that wrote them all joined and all within
    [i, i + 1] (``kernels._one_sheet``, stated over the whole picture)."""
    out = np.zeros(who.shape, bool)
    r_idx, i_idx = np.nonzero((who[:, :-1] >= 0) & (who[:, 1:] >= 0))
    for r, i in zip(r_idx, i_idx, strict=True):
        lo, hi = sorted((who[r, i], who[r, i + 1]))
        between = pos[r, lo + 1 : hi + 1]
        out[r, i] = bool(joined[r, lo:hi].all() and np.all((between >= i) & (between <= i + 1)))
    return out


def two_pass_reference(
    padded: np.ndarray,
    dch: int,
    fw: FaceWarp,
    thr: float,
    table: np.ndarray | None = None,
    order: str = "rows",
    shifts: np.ndarray | None = None,
    plan: WarpPlan | None = None,
) -> np.ndarray:
    """The whole pre-warp of one face, (Hc, Wc, C+1) with coverage last, as
    ``cpu_prewarp.Prewarper.run`` computes it: as ``plan`` says (``warp_plan.plan_warp`` of
    ``fw`` with ``order`` — "rows", "columns" or "auto" — when none is given), every source
    line walked. ``shifts``: each sample's offset from its grid position
    (``padded_samples.contour_shifts``)."""
    h2, w2 = padded.shape[:2]
    if plan is None:
        plan = plan_warp(fw, order)
    if shifts is None:
        shifts = np.zeros((h2, w2, 2))
    if plan.cross is not None:
        return _cross_reference(padded, dch, fw, plan, thr, shifts)
    if not plan.columns_first:
        return _rows_first(padded, dch, fw, plan, thr, table, shifts)
    # Columns first is rows first of the transposed problem (the plan's splits are already
    # along pass 1's lines and across them).
    swapped = FaceWarp(
        coeffs=fw.coeffs,
        width=fw.height,
        height=fw.width,
        ax=fw.ay,
        ay=fw.ax,
        canvas=type(fw.canvas)(
            ox=fw.canvas.oy,
            oy=fw.canvas.ox,
            pitch=fw.canvas.pitch,
            width=fw.canvas.height,
            height=fw.canvas.width,
        ),
    )
    shifts_t = shifts.transpose(1, 0, 2)[:, :, ::-1]
    out_t = _rows_first(padded.transpose(1, 0, 2), dch, swapped, plan, thr, table, shifts_t)
    return np.ascontiguousarray(out_t.transpose(1, 0, 2))


def _rows_first(
    padded: np.ndarray,
    dch: int,
    fw: FaceWarp,
    plan: WarpPlan,
    thr: float,
    table: np.ndarray | None,
    shifts: np.ndarray,
) -> np.ndarray:
    """Rows, then canvas columns, with the plan's splits."""
    h2, w2, c = padded.shape
    cv = fw.canvas
    xs, ys = padded_positions(w2 - 2), padded_positions(h2 - 2)
    d = padded[:, :, dch].astype(np.float64)
    present = d >= 0.0  # EMPTY texels hold no surface
    if table is None:
        dr = np.where(present, fw.coeffs.ratio(d), np.nan)
    else:
        dr = np.where(
            present, table[(np.maximum(d, 0.0) * (table.size - 1) + 0.5).astype(np.int64)], np.nan
        )
    ok = np.isfinite(dr)
    dr = np.where(ok, dr, 0.0)
    # A sample moved off its grid position by (δx, δy) moves as equations 1–2 move a point
    # there: its position x + δx, and the terms ax, ay linear in it (slope −k3).
    dx, dy = shifts[:, :, 0].astype(np.float64), shifts[:, :, 1].astype(np.float64)
    k3 = fw.coeffs.k3
    x = xs[None, :] + dx + (fw.ax[None, :] - k3 * dx) * dr
    y = ys[:, None] + dy + (fw.ay[:, None] - k3 * dy) * dr
    pos = (x - cv.ox) / cv.pitch
    target_row = ((y - cv.oy) / cv.pitch).astype(np.float32)
    vals = np.concatenate([padded, target_row[:, :, None]], axis=2)
    reverse = plan.reverse
    first = warp_lines(pos, ok, padded[:, :, dch], vals, plan.split1, reverse, thr, cv.width)
    return _second_pass(first, pos, dch, c, plan.split2, reverse, thr, cv.height)


def _second_pass(first, pos, dch, c, split, reverse, thr, length):
    """Pass 2 over pass 1's result, and the links written into the coverage
    (``kernels.encode_line``): (Hc, Wc, C+1)."""
    inter, who1, joined1 = first
    runs_on_1 = one_sheet(who1, pos, joined1)  # (source lines, Wc): x to x + 1 in pass 1
    cols = inter.transpose(1, 0, 2)  # (Wc, source lines, C+2)
    pos2 = cols[:, :, c].astype(np.float64)
    out_t, who2, joined2 = warp_lines(
        pos2, cols[:, :, c + 1] > 0.5, cols[:, :, dch], cols[:, :, :c], split, reverse, thr, length
    )
    along = one_sheet(who2, pos2, joined2) & (out_t[:, :, c] > 0.5)  # (Wc, Hc)
    along[:, :-1] &= out_t[:, 1:, c] > 0.5
    # Across: the two samples (source lines r, r + 1) pass 2 placed a texel between ran on
    # from x to x + 1 in pass 1, and the next line's texel came from r − 1, r or r + 1.
    r = np.maximum(who2, 0)
    flag = runs_on_1.T  # (Wc, source lines)
    xs = np.arange(who2.shape[0])[:, None]
    between = (who2 >= 0) & flag[xs, r] & flag[xs, np.minimum(r + 1, flag.shape[1] - 1)]
    across = np.zeros_like(along)
    covered = out_t[:, :, c] > 0.5
    near = (who2[1:] >= 0) & (np.abs(who2[1:] - who2[:-1]) <= 1)
    across[:-1] = between[:-1] & covered[1:] & near
    out_t[:, :, c] = np.where(covered, 0.5 + (1.0 + along + 2.0 * across) / 8.0, 0.0).astype(
        np.float32
    )
    return np.ascontiguousarray(out_t.transpose(1, 0, 2))


def _cross_reference(
    padded: np.ndarray, dch: int, fw: FaceWarp, plan: WarpPlan, thr: float, shifts: np.ndarray
) -> np.ndarray:
    """The pre-warp onto a neighbouring face's plane (``prewarp.CrossPlane``): each source
    line parallel to that plane moved by its own affine map (nothing hides in it), then
    each canvas column walked over the source lines from far to near the epipole."""
    cross = fw.cross
    assert cross is not None
    h2, w2, c = padded.shape
    src = padded.transpose(1, 0, 2) if cross.columns_first else padded
    # (a sample moved across its line stays on it: only the shift along is kept)
    moved = shifts[:, :, 1].T if cross.columns_first else shifts[:, :, 0]
    along = padded_positions((h2 if cross.columns_first else w2) - 2)[None, :] + moved
    d = src[:, :, dch].astype(np.float64)
    ok = (d >= 0.0) & (d > cross.d_min)
    k = cross.lines
    pos = k[:, 0:1] * along + k[:, 1:2]
    carried = (k[:, 2:3] * d + k[:, 3:4]).astype(np.float32)
    vals = np.concatenate([src, carried[:, :, None]], axis=2)
    cv = fw.canvas
    first = warp_lines(pos, ok, src[:, :, dch], vals, 0, False, thr, cv.width)
    return _second_pass(first, pos, dch, c, plan.split2, False, thr, cv.height)


def exact_warp_bounds(
    k: Coefficients, w: int, h: int, lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
) -> tuple[float, float, float, float]:
    """The numpy form of ``prewarp._exact_warp_bounds`` (which reduces with the numba
    ``kernels.reach_bounds``): every column's and row's ``line_reach``, then the box."""
    col_lo, col_hi, row_lo, row_hi = lines
    xs, ys = padded_positions(w), padded_positions(h)
    ax = w * k.k1 - k.k3 * (xs + 0.5)
    ay = h * (k.k3 - k.k2) - k.k3 * (ys + 0.5)
    x_lo, x_hi = line_reach(xs, ax, col_lo, col_hi, k)
    y_lo, y_hi = line_reach(ys, ay, row_lo, row_hi, k)
    if not (np.isfinite(x_lo).any() and np.isfinite(y_lo).any()):
        return -0.5, -0.5, -0.5, -0.5
    return (
        float(np.nanmin(x_lo)),
        float(np.nanmin(y_lo)),
        float(np.nanmax(x_hi)),
        float(np.nanmax(y_hi)),
    )
