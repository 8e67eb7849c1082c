"""How one face is pre-warped this frame, decided once from its ``FaceWarp``.

The plan says which of the two 1-D passes goes first, where each pass's lines split into
their two occlusion-compatible sheets, which source lines can reach the (view-cut) canvas,
how many positions each pass writes per line and where the cut canvas starts. Every
executor follows it as it is: the CPU pre-warper (``cpu_prewarp.Prewarper``), the GPU's
(``render.gpu_prewarp.GpuPrewarp``) and the numpy reference (``kernels_ref``), so the
three cannot decide differently.

Indices are the padded source grid's (the half-texel border included); the CPU pre-warper
crops them to the lines holding surface, and clamps the splits into its crop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from relief_core.prewarp import (
    Canvas,
    Coefficients,
    CrossPlane,
    FaceWarp,
    line_reach,
    padded_positions,
)

ORDERS = ("auto", "rows", "columns")  # which pass goes first: chosen, or source rows / columns


@dataclass(frozen=True)
class WarpPlan:
    """One face's pre-warp for one frame (``plan_warp``)."""

    columns_first: bool  # pass 1 walks source columns (else source rows)
    reverse: bool  # k3 < 0 (the eye behind the plane): every walk runs backwards
    # The sheets' splits: padded samples along pass 1's lines before the epipole, and
    # padded source lines before it (pass 2 walks across them).
    split1: int
    split2: int
    lines: tuple[int, int]  # [lo, hi): the padded source lines pass 1 walks
    positions1: int  # canvas texels along pass 1's lines (and so pass 2's line count)
    positions2: int  # canvas texels along pass 2's lines
    # Where the cut canvas starts within the drawn one, whole texels, along pass 1's
    # output axis and pass 2's.
    shift1: float
    shift2: float
    origin1: float  # the drawn canvas' origin along pass 1's axis (plane units)
    origin2: float
    cross: CrossPlane | None  # warped onto an adjacent face's plane (its coefficients)

    @property
    def transposed(self) -> bool:
        """Whether the result is stored canvas columns first: pass 2 walked columns (rows
        went first), as always onto a neighbour's plane."""
        return self.cross is not None or not self.columns_first

    @property
    def walked(self) -> int:
        return self.lines[1] - self.lines[0]


def plan_warp(
    fw: FaceWarp,
    order: str = "auto",
    line_depths: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> WarpPlan:
    """The plan of ``fw``'s pre-warp. ``order``: "auto" — the pass along which samples move
    less goes second (so the first pass moves them along its own lines the most) — or
    "rows" / "columns". ``line_depths`` — each padded column's and row's depth range (col_lo,
    col_hi, row_lo, row_hi), ``SurfaceExtent.lines`` — lets pass 1 walk only the source
    lines that can reach a view-cut canvas; without it every line is walked."""
    if order not in ORDERS:
        raise ValueError(f"order {order!r}: expected one of {', '.join(ORDERS)}")
    cv, drawn = fw.canvas, fw.drawn_canvas
    shift = fw.canvas_offset
    cross = fw.cross
    if cross is not None:  # onto a neighbour's plane: its lines are the ones to walk first
        columns_first = cross.columns_first
    elif order == "auto":
        columns_first = float(np.max(np.abs(fw.ax))) > float(np.max(np.abs(fw.ay)))
    else:
        columns_first = order == "columns"
    # Occlusion-compatible order: samples far from the epipole first. Left of it ax·k3 > 0
    # (displacement toward +x); the walk flips for k3 < 0. (k3 = 0, the eye at infinity:
    # every sample moves one way, and the walk goes against it, one sheet.)
    sign = 1.0 if fw.k3 >= 0.0 else -1.0
    split_x = int(np.count_nonzero(fw.ax * sign > 0.0))
    split_y = int(np.count_nonzero(fw.ay * sign > 0.0))
    h2, w2 = fw.height + 2, fw.width + 2
    if cross is not None:  # pass 1 writes the canvas' x, pass 2 its y (prewarp.CrossPlane)
        split1, split2 = 0, cross.split
        positions1, positions2 = cv.width, cv.height
        n_lines = w2 if columns_first else h2
    elif columns_first:
        split1, split2 = split_y, split_x
        positions1, positions2 = cv.height, cv.width
        n_lines = w2
    else:
        split1, split2 = split_x, split_y
        positions1, positions2 = cv.width, cv.height
        n_lines = h2
    shift1, shift2 = (shift[1], shift[0]) if columns_first and cross is None else shift
    origin1, origin2 = (drawn.oy, drawn.ox) if columns_first else (drawn.ox, drawn.oy)
    lo, hi = 0, n_lines
    if line_depths is not None and fw.drawn is not None and cross is None:
        # (An uncut canvas holds every sample: all lines are needed.)
        if columns_first:  # the lines are source columns: where along x they land
            pos, disp, cut, ranges = padded_positions(fw.width), fw.ax, cv.ox, line_depths[:2]
        else:
            pos, disp, cut, ranges = padded_positions(fw.height), fw.ay, cv.oy, line_depths[2:]
        lo, hi = needed_lines(pos, disp, cut, (ranges[0], ranges[1]), fw.coeffs, cv, positions2)
    return WarpPlan(
        columns_first=columns_first,
        reverse=fw.k3 < 0.0,
        split1=split1,
        split2=split2,
        lines=(lo, hi),
        positions1=positions1,
        positions2=positions2,
        shift1=float(shift1),
        shift2=float(shift2),
        origin1=float(origin1),
        origin2=float(origin2),
        cross=cross,
    )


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
