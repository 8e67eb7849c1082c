"""The CPU pre-warp of one face: the driver around the numba kernels (``kernels``).

``Prewarper`` holds a relief's padded samples, cropped to the lines that hold surface, and
runs a face's ``WarpPlan`` (``warp_plan``) through the two passes, the rescue of what
pass 1 loses and the links' encoding, into texture-ready planes (``Warped``) carved from a
frame's ``Workspace``. The kernels themselves take only arrays, numbers and named tuples.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import get_num_threads

from relief_core.kernels import (
    CanvasLines,
    CrossLines,
    Layout,
    LineWarp,
    Lost,
    Marks,
    Sheets,
    SourceLines,
    close_pinholes,
    passes,
    rescue_lost,
    widen_written,
)
from relief_core.padded_samples import contour_of, contour_shifts, offset_samples
from relief_core.prewarp import FaceWarp, padded_positions
from relief_core.scene import Contour
from relief_core.warp_plan import WarpPlan, plan_warp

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
    ``written``: (lines, 2) each stored line's [first, last + 1) covered texels, outside
    which every plane is zero (None: not known) — all that a pass over the planes after
    the warp needs to look at (step_brims.py).
    """

    planes: list[np.ndarray]
    transposed: bool
    stage_ms: tuple[float, float, float] = (0.0, 0.0, 0.0)
    written: np.ndarray | None = None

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

    One workspace serves one thread: a frame whose faces go a face a thread gives each
    thread its own (render/face_threads.py).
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
        dv = np.where(valid, padded[:, :, dch], np.nan)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # lines without a sample
            # Each padded column's and row's depth range (as ``SurfaceExtent.lines``): where
            # pass 1 can send its samples, for the plan's lines needed.
            self.line_depths = (
                np.nanmin(dv, axis=0),
                np.nanmax(dv, axis=0),
                np.nanmin(dv, axis=1),
                np.nanmax(dv, axis=1),
            )
        # Each line's [first, last + 1) valid sample, rows and columns: what pass 1 walks.
        self._row_spans = _valid_spans(valid[self._rows, self._cols])
        self._col_spans = _valid_spans(valid[self._rows, self._cols].T)
        self.samples_walked = int(np.sum(self._row_spans[:, 1] - self._row_spans[:, 0]))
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
        self._drawn = np.empty(0, np.int64)  # the texels it drew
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
        plan: WarpPlan | None = None,
    ) -> Warped:
        """Pre-warp into the view's canvas as ``plan`` says (``warp_plan.plan_warp`` of ``fw``
        with ``order`` when none is given); uncovered texels are all zero.

        With a ``workspace`` the result's planes live in it until its next frame; without,
        in this pre-warper's own buffers until its next run.

        ``order``: "rows" (Oliveira's horizontal pass first), "columns", or "auto". The
        first pass decides visibility from its own axis' motion alone, so samples that fold
        over in it but move apart along the other axis are lost; "auto" runs first the pass
        along which samples move less (in a side view, columns), which loses the fewest.

        ``rescue``: draw what pass 1 still lost into the holes it left (``kernels._overrun``,
        ``kernels.rescue_lost``); by default as ``rescued_by_default`` says, for faces seen
        from their capture side. (Seen from behind nothing is drawn anyway; onto a
        neighbour's plane pass 1 loses nothing: no sample moves along it with its depth.)
        """
        if plan is None:
            plan = plan_warp(fw, order, self.line_depths)
        run = self._run_of(plan, fw, table)
        if rescue is None:
            rescue = rescued_by_default(thr)
        rescue = rescue and fw.k3 > 0.0 and fw.cross is None
        buffers = self._buffers(run, workspace, rescue)
        written = np.empty((run.canvas.lines, 2), np.int64)  # (the result's own: tiny)
        stage_ms = self._stages(run, buffers, thr, plan.reverse, rescue, written)
        lines, length = run.canvas.lines, run.canvas.length
        texels = lines * length
        planes = []
        for pi, plane in enumerate(self.planes):
            start = int(self._plane_start[pi]) * texels
            flat = buffers.layout.dst[start : start + texels * len(plane)]
            planes.append(flat.reshape(lines, length, len(plane)))
        # Pass 2 writes canvas columns (rows first) or rows (columns first) as they come.
        return Warped(planes=planes, transposed=plan.transposed, stage_ms=stage_ms, written=written)

    def _run_of(self, plan: WarpPlan, fw: FaceWarp, table: np.ndarray | None) -> _Run:
        """The plan on this pre-warper's crop: the source lines it walks (those the plan
        needs that hold surface), the splits clamped into the crop, the equations' terms
        along the lines."""
        columns_first = plan.columns_first
        across, along = (self._cols, self._rows) if columns_first else (self._rows, self._cols)
        if columns_first:
            if self._samples_t is None:
                self._samples_t = np.ascontiguousarray(self.samples.transpose(1, 0, 2))
                # (along the line and across it: y and x)
                self._shifts_t = np.ascontiguousarray(self._shifts.transpose(1, 0, 2)[:, :, ::-1])
            assert self._shifts_t is not None
            samples, moved = self._samples_t, self._shifts_t
            spans = self._col_spans
            first = (self.ys, fw.ay[self._rows])
            second = (self.xs, fw.ax[self._cols])
        else:
            samples, moved, spans = self.samples, self._shifts, self._row_spans
            first = (self.xs, fw.ax[self._cols])
            second = (self.ys, fw.ay[self._rows])
        n_across = across.stop - across.start
        lo = min(max(plan.lines[0] - across.start, 0), n_across)
        hi = min(max(plan.lines[1] - across.start, 0), n_across)
        if hi <= lo:
            lo, hi = 0, 1  # nothing of it reaches the canvas: one line, which writes nothing
        split1 = min(max(plan.split1 - along.start, 0), along.stop - along.start)
        split2 = min(max(plan.split2 - across.start, 0), n_across)
        cross = plan.cross
        line_coeffs = np.empty((0, 4))
        if cross is not None:
            line_coeffs = np.ascontiguousarray(cross.lines[across][lo:hi])
        lw = LineWarp(
            first[0],
            second[0][lo:hi],
            first[1],
            second[1][lo:hi],
            float(fw.k3),
            float(fw.base),
            float(fw.coeffs.min_den),
            plan.origin1,
            plan.origin2,
            1.0 / fw.canvas.pitch,
            plan.shift1,
            np.empty(0) if table is None else table,
            moved[lo:hi],
        )
        return _Run(
            samples[lo:hi],
            spans[lo:hi],
            split1,
            min(max(split2 - lo, 0), hi - lo),
            lw,
            CrossLines(line_coeffs, cross.d_min if cross is not None else 0.0),
            CanvasLines(plan.positions2, plan.positions1, plan.shift2, self.dch),
        )

    def _buffers(self, run: _Run, workspace: Workspace | None, rescue: bool) -> _Buffers:
        """The passes' memory for this canvas: the workspace's, else this pre-warper's own;
        reallocated only when the canvas outgrows it."""
        n1, n = run.samples.shape[:2]
        c = self.channels
        lines = run.canvas.lines
        texels = lines * run.canvas.length
        if workspace is not None:
            inter = workspace.scratch((lines, n1, c + 2))
            buf = workspace.output(texels * (c + 1))
        else:
            if self._inter.shape[:2] != (lines, n1):
                self._inter = np.zeros((lines, n1, c + 2), np.float32)
            if self._buf.size != texels * (c + 1):
                self._buf = np.empty(texels * (c + 1), np.float32)
            inter, buf = self._inter, self._buf
        layout = Layout(buf, self._plane_start[self._dst_plane] * texels, self._dst_n, self._dst_c)
        if rescue:
            # (Kept between runs: a fresh 1.6 MB list every frame cost its page faults.)
            size = n1 * n * (c + 2)
            if self._lost.size < size:
                self._lost = np.empty(size, np.float32)
            lost = Lost(self._lost[:size].reshape((n1, n, c + 2)), np.zeros(n1, np.int64))
            if self._rescued_at.size < texels:
                self._rescued_d = np.empty(texels, np.float32)
                self._rescued_at = np.zeros(texels, np.int32)
                self._drawn = np.empty(texels, np.int64)
                self._runs = 0
            self._runs = self._runs % (2**31 - 1) + 1  # never 0: what the stamps start as
            if self._runs == 1:
                self._rescued_at[:] = 0  # (once in 2³¹ runs: a wrapped stamp could match)
        else:
            lost = Lost(np.empty((0, 1, c + 2), np.float32), np.zeros(1, np.int64))
        return _Buffers(inter, layout, lost)

    def _stages(
        self, run: _Run, b: _Buffers, thr: float, reverse: bool, rescue: bool, written: np.ndarray
    ) -> tuple[float, float, float]:
        """Pass 1, pass 2 (with the links it found written down), the rescue: their times
        in ms. ``written`` receives each canvas line's covered texels (``Warped.written``)."""
        pass_rows, pass_columns = passes(self.channels)
        # (Numba's threads for this thread: 1 on a face thread. Called in a kernel it makes
        # numba refuse to cache it.)
        threads = get_num_threads()
        t0 = time.perf_counter()
        source = SourceLines(run.samples, run.spans, self.dch, thr, run.split1)
        pass_rows(source, run.lw, run.cross, b.inter, b.lost, threads)
        t1 = time.perf_counter()
        sheets = Sheets(run.split2, reverse, thr)
        pass_columns(b.inter, run.canvas, sheets, b.layout, written, threads)
        t2 = t3 = time.perf_counter()
        if rescue:
            marks = Marks(self._rescued_d, self._rescued_at, self._runs, self._drawn)
            drawn = rescue_lost(b.lost, run.canvas, b.layout, marks)
            close_pinholes(self._drawn[:drawn], run.canvas, b.layout, thr, marks)
            widen_written(self._drawn[:drawn], run.canvas.length, written)
            t3 = time.perf_counter()
        return ((t1 - t0) * 1e3, (t2 - t1) * 1e3, (t3 - t2) * 1e3)


class _Run(NamedTuple):
    """A plan on one pre-warper's crop (``Prewarper._run_of``)."""

    samples: np.ndarray  # the source lines pass 1 walks
    spans: np.ndarray  # each one's valid samples, [lo, hi)
    split1: int  # the sheets' split along pass 1's lines (within the crop)
    split2: int  # and along pass 2's (among the lines walked)
    lw: LineWarp
    cross: CrossLines
    canvas: CanvasLines  # pass 2's output


class _Buffers(NamedTuple):
    """One run's memory (Prewarper._buffers)."""

    inter: np.ndarray  # between the passes, all zero on arrival
    layout: Layout
    lost: Lost  # pass 1's lost samples per line (empty: no rescue)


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


def offset_prewarper(
    depth: np.ndarray, mask: np.ndarray | None = None, contour: Contour | None = None
) -> Prewarper:
    """The pre-warper of a relief's offset map: (u_s, v_s, d, coverage) of ``offset_samples``,
    its contour samples warped from where they stand."""
    c = contour_of(mask, contour)
    samples = offset_samples(depth, mask, c)
    return Prewarper(samples, 2, [[0, 1, 2, COVERAGE]], contour_shifts(mask, c))
