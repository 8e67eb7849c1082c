"""A frame's CPU pre-warps spread over threads a face at a time.

Each face's two passes can split their lines over numba's threads, and a lone face (a
bench's) still does. But a frame's faces are many and unequal — the bundled scene's 13
range from 1.5 k to 334 k canvas texels — and within one face the split is uneven (an
object face's surface fills some lines and not others), each face pays its parallel
launches, and its rescue and pinhole closing run on one thread while the other waits.
So a frame gives each thread whole faces instead, on a workspace of its own, the costliest
first, each thread taking the next face when it is done. On such a thread numba runs one
thread (``numba.set_num_threads`` is per calling thread): the same kernels, their lines in
one block, which the tests hold to the bits of any other split — nothing more to compile.

Two things make that safe. Numba's threading layer must take launches from several
threads at once: OpenMP's and TBB's do, its own (workqueue) aborts the process, so with
that one the faces are split as before (``layer_takes_threads``). And faces whose warps
write the same pre-warper (a crowd's copies of an object share their maps' pre-warpers:
relief_gpu.SourceMaps) go to one thread, one after another. A warp makes no GL call
there: the method makes on the context's thread whatever its warps read from the GL side
(``Method.prepare_prewarp``).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple, TypeVar

import numba
import numpy as np
from numba import njit, prange

from relief_core.cpu_prewarp import Workspace

T = TypeVar("T")
F = TypeVar("F")

# A face's warp time, in source samples' worth (fitted to the bundled scene's 13 faces on
# two threads: about 16 µs a thousand samples walked, 5 µs a thousand canvas texels, and
# 0.5–0.7 ms a face for its plan, buffers, rescue and brims).
_PER_CANVAS_TEXEL = 0.3
_PER_FACE = 35_000.0
# Whole faces a thread only where the largest faces first leave the threads this close to
# even; else each face's passes split over the threads, as a lone face's do. (The blob's
# three like faces from a corner put two on one thread, 4/3 of an even share: in an
# earlier form of this, 6.3–6.6 ms a face a thread against 5.5 split.)
BALANCE = 1.2


class Job(NamedTuple):
    """What a face's warp needs from the scheduler (``Method.prepare_prewarp``)."""

    owner: Hashable  # what it writes besides its workspace (its pre-warper)
    samples: int  # the source samples it walks


def cost(job: Job, canvas_texels: int) -> float:
    return job.samples + _PER_CANVAS_TEXEL * canvas_texels + _PER_FACE


def groups_by_cost(jobs: Sequence[Job], costs: Sequence[float]) -> list[list[int]]:
    """The faces' indices grouped by owner (one thread warps a group in order), the
    costliest group first."""
    groups: dict[Hashable, list[int]] = {}
    for i, job in enumerate(jobs):
        groups.setdefault(job.owner, []).append(i)
    return sorted(groups.values(), key=lambda g: -sum(costs[i] for i in g))


def balance(groups: list[list[int]], costs: Sequence[float], threads: int) -> float:
    """The longest thread's share against an even split, the groups dealt largest first
    each to the thread least loaded (as the threads take them): 1 is even."""
    loads = [0.0] * threads
    for g in groups:
        k = loads.index(min(loads))
        loads[k] += sum(costs[i] for i in g)
    total = sum(loads)
    return max(loads) * threads / total if total > 0 else 1.0


@njit(parallel=True, cache=True)
def _touch(out):
    for i in prange(out.size):
        out[i] = i


@functools.cache
def layer_takes_threads() -> bool:
    """Whether numba's threading layer takes parallel launches from several threads at
    once. (Asked once, on the calling thread: a first parallel launch chooses the layer.)"""
    _touch(np.zeros(4))
    return numba.threading_layer() in ("omp", "tbb")


def schedule(jobs: Sequence[Job | None], canvases: Sequence[int], threads: int) -> list[list[int]]:
    """How a frame's faces (``jobs``, their canvases' texels) go to ``threads`` threads:
    groups of indices (``groups_by_cost``), or none where each face is to be split over
    the threads instead — one thread or one face, a face that must stay on the context's
    thread (a job of None), a threading layer that takes no launches from two threads, or
    faces too few to share out evenly (``BALANCE``)."""
    if threads < 2 or len(jobs) < 2 or any(job is None for job in jobs):
        return []
    if not layer_takes_threads():
        return []
    known = [job for job in jobs if job is not None]
    costs = [cost(job, n) for job, n in zip(known, canvases, strict=True)]
    groups = groups_by_cost(known, costs)
    return groups if balance(groups, costs, threads) <= BALANCE else []


class FaceThreads:
    """Threads and their workspaces for a renderer's frames, made when first needed."""

    def __init__(self) -> None:
        self._pool: ThreadPoolExecutor | None = None
        self._workspaces: list[Workspace] = []

    def new_frame(self) -> None:
        for ws in self._workspaces:
            ws.new_frame()  # (last frame's planes are uploaded: their memory may be reused)

    def run(
        self,
        threads: int,
        faces: Sequence[F],
        groups: list[list[int]],
        warp: Callable[[F, Workspace], T],
    ) -> list[T]:
        """``warp(face, workspace)`` of every face on up to ``threads`` threads, the results
        in the faces' order: each thread takes the next of ``groups`` (``groups_by_cost``)
        when it is done with one, and warps its faces in order."""
        n = max(1, min(threads, len(groups)))
        self._grow(n)
        results: list[T | None] = [None] * len(faces)
        lock = threading.Lock()
        pending = iter(groups)

        def work(ws: Workspace) -> None:
            numba.set_num_threads(1)  # (this thread's launches: one block of lines each)
            while True:
                with lock:
                    group = next(pending, None)
                if group is None:
                    return
                for i in group:
                    results[i] = warp(faces[i], ws)

        assert self._pool is not None
        done = [self._pool.submit(work, ws) for ws in self._workspaces[:n]]
        for future in done:
            future.result()  # (re-raises a warp's error here)
        return results  # type: ignore[return-value]  # (every slot is filled)

    def _grow(self, n: int) -> None:
        if len(self._workspaces) < n:
            if self._pool is not None:
                self._pool.shutdown()
            self._pool = ThreadPoolExecutor(n, thread_name_prefix="prewarp")
            while len(self._workspaces) < n:
                self._workspaces.append(Workspace())

    def release(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._workspaces = []
