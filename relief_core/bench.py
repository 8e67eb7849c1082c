"""Benchmarks: figures, never pass/fail. ``relief bench prewarp`` lives here."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from relief_core.kernels import COVERAGE, Prewarper, offset_samples
from relief_core.prewarp import depth_table, face_warp
from relief_core.scene import Relief


def median_ms(fn: Callable[[], object], runs: int, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def synthetic_face(n: int) -> Relief:
    """An n² bumpy relief (smooth bumps and a few steps), 2 × 2 units, 0.3 deep."""
    y, x = np.mgrid[0:n, 0:n] / n
    depth = 0.5 + 0.35 * np.sin(x * 12.0) * np.cos(y * 9.0) + 0.15 * ((x * 5 + y * 3) % 1.0 > 0.8)
    return Relief(
        color=np.zeros((n, n, 3), np.float32),
        depth=np.clip(depth, 0, 1).astype(np.float32),
        origin=np.array([-1.0, -1.0, 0.0]),
        u_axis=np.array([2.0, 0.0, 0.0]),
        v_axis=np.array([0.0, 2.0, 0.0]),
        depth_axis=np.array([0.0, 0.0, -0.3]),
    )


# An oblique view of the synthetic face: the epipole falls outside the texture and the
# canvas grows by about a tenth, as in a typical viewer frame.
BENCH_EYE = np.array([0.5, -2.5, 1.5])


@dataclass
class PrewarpResult:
    size: int
    ms: float
    copy_ms: float
    ratio: float
    tables_ms: float
    canvas: tuple[int, int]

    def as_json(self) -> dict[str, object]:
        return {
            "size": self.size,
            "ms": self.ms,
            "copy_ms": self.copy_ms,
            "ratio": self.ratio,
            "tables_ms": self.tables_ms,
            "canvas": list(self.canvas),
        }


def bench_prewarp(size: int = 256, runs: int = 50) -> PrewarpResult:
    """Median time to pre-warp one size² face into its offset map (both passes), against
    one plain copy of an array the size of its output."""
    relief = synthetic_face(size)
    fw = face_warp(relief, BENCH_EYE)
    assert fw is not None
    pw = Prewarper(offset_samples(relief.depth), 2, [[0, 1, 2, COVERAGE]])
    ms = median_ms(lambda: pw.run(fw, np.inf), runs)
    table = depth_table(fw.k3)
    tables_ms = median_ms(lambda: pw.run(fw, np.inf, table), runs)
    src = np.random.default_rng(0).random((fw.canvas.height, fw.canvas.width, 4), dtype=np.float32)
    dst = np.empty_like(src)
    copy_ms = median_ms(lambda: np.copyto(dst, src), runs)
    return PrewarpResult(
        size=size,
        ms=ms,
        copy_ms=copy_ms,
        ratio=ms / copy_ms,
        tables_ms=tables_ms,
        canvas=(fw.canvas.width, fw.canvas.height),
    )
