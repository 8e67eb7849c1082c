"""A frame's faces warped a face a thread (render/face_threads.py): the same pictures as
each face split over the threads, faces that share a pre-warper kept on one thread in
order, and the schedule's arithmetic."""

from __future__ import annotations

import itertools
import threading
import time

import numba
import numpy as np
import pytest
from helpers import relief

import relief_core.render.face_threads as face_threads
from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.render.face_threads import FaceThreads, Job, balance, groups_by_cost, schedule
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.crowd_bench import crowd_scene, flight

needs_two = pytest.mark.skipif(
    numba.config.NUMBA_NUM_THREADS < 2, reason="one numba thread: the frame warps in order"
)


def _pictures(gl_ctx, scene, cameras, settings, threads: bool, monkeypatch) -> list:
    """Color and depth of each camera's frame from a fresh renderer (its first frame makes
    every GL object the warps read), with faces a thread on or off; and how often the
    frames went a face a thread."""
    monkeypatch.setattr(face_threads, "BALANCE", np.inf if threads else 0.0)
    spread = []
    run = FaceThreads.run

    def counted(self, threads, faces, groups, warp):
        # Faces whose warps write one pre-warper (its samples' target rows, its rescue's
        # lists) must be warped by one thread, in turn: in one group.
        method = r._method(settings.method)
        owner = {i: g for g, group in enumerate(groups) for i in group}
        by_prewarper: dict[int, set[int]] = {}
        for i, face in enumerate(faces):
            by_prewarper.setdefault(id(method._prewarper(face)), set()).add(owner[i])
        assert all(len(gs) == 1 for gs in by_prewarper.values())
        spread.append((len(faces), len(faces) - len(by_prewarper)))
        return run(self, threads, faces, groups, warp)

    monkeypatch.setattr(FaceThreads, "run", counted)
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    w, h = 200, 150
    t = OffscreenTarget(gl_ctx, w, h)
    out = []
    try:
        for spec in cameras:
            f = render_frame(
                r, t, make_camera(spec, w, h, scene), default_light(scene), settings, np.zeros(3)
            )
            out.append((f.color.copy(), f.eye_depth.copy()))
    finally:
        t.release()
        r.release()
    return out, spread


@needs_two
@pytest.mark.parametrize("method", ["offset", "software"])
def test_faces_on_threads_draw_what_split_faces_draw(gl_ctx, method, monkeypatch) -> None:
    """The bundled scene (the wall, the figure's faces and layers, the blob's) from its
    camera and two more, a face a thread against each face split over the threads: the
    same bits, colour and depth. The first frame is a fresh renderer's (its depth textures
    and pre-warpers are made before the threads start)."""
    scene = load_scene(paths.DEFAULT_SCENE)
    spec = default_camera_spec(scene)
    cameras = [spec] + [
        type(spec)(spec.eye + np.array(d), spec.target, spec.up, spec.fov)
        for d in ((1.5, 0.5, -0.4), (-2.0, 1.0, 0.8))
    ]
    s = RenderSettings(mode="normal", method=method)
    threaded, spread = _pictures(gl_ctx, scene, cameras, s, True, monkeypatch)
    split, none = _pictures(gl_ctx, scene, cameras, s, False, monkeypatch)
    assert len(spread) == 3 and min(n for n, _ in spread) >= 10 and not none  # (each path)
    for (c1, d1), (c2, d2) in zip(threaded, split, strict=True):
        assert (c1 != 0).any()
        assert np.array_equal(c1, c2)
        assert np.array_equal(d1, d2, equal_nan=True)


@needs_two
def test_a_crowds_copies_share_their_pre_warpers_and_draw_the_same(gl_ctx, monkeypatch) -> None:
    """Eight objects, four copies each of the figure and the blob, share their faces'
    pre-warpers (relief_gpu.SourceMaps), which a warp writes into (each sample's target
    row): they go to one thread in turn, and the pictures are those of the faces split."""
    scene = crowd_scene(8)
    cameras = flight(8, frames=2)
    s = RenderSettings(mode="color")
    threaded, spread = _pictures(gl_ctx, scene, cameras, s, True, monkeypatch)
    split, _ = _pictures(gl_ctx, scene, cameras, s, False, monkeypatch)
    # (a run per batch of groups: occlusion.py)
    assert len(spread) >= 2 and sum(n for n, _ in spread) >= 40
    assert sum(shared for _, shared in spread) >= 5  # faces that share a pre-warper
    for (c1, _), (c2, _) in zip(threaded, split, strict=True):
        assert np.array_equal(c1, c2)


def test_numbas_own_threading_layer_keeps_faces_split(tmp_path) -> None:
    """Numba's workqueue layer aborts the process when two threads launch at once: with it
    the frame splits each face over the threads, as before, and the render succeeds."""
    out = tmp_path / "f.png"
    env = {"NUMBA_THREADING_LAYER": "workqueue", "NUMBA_NUM_THREADS": "2"}
    done = relief(
        "render", str(paths.DEFAULT_SCENE), "--size", "160x90", "--out", str(out), env=env
    )
    assert done.returncode == 0, done.stderr
    assert out.exists()


def test_faces_of_one_owner_go_together_costliest_group_first() -> None:
    jobs = [Job("a", 10), Job("b", 50), Job("a", 30), Job("c", 5), Job("b", 1)]
    costs = [10.0, 50.0, 30.0, 5.0, 1.0]
    assert groups_by_cost(jobs, costs) == [[1, 4], [0, 2], [3]]


def test_the_schedule_splits_faces_where_threads_would_not_pay() -> None:
    big, small = Job("a", 60_000), Job("b", 50_000)
    many = [Job(k, 40_000) for k in range(8)]
    assert schedule(many, [50_000] * 8, 2) == [[k] for k in range(8)]  # (equal: in order)
    assert schedule(many, [50_000] * 8, 1) == []  # one thread
    assert schedule([big], [50_000], 2) == []  # one face
    assert schedule([big, small, None], [1, 1, 1], 2) == []  # one must stay on this thread
    assert schedule([big, small, Job("c", 55_000)], [0, 0, 0], 2) == []  # 2 of 3 on one


def test_balance_is_the_longest_threads_share_of_an_even_split() -> None:
    # Three equal faces on two threads: one thread warps two, 2/3 of the work against 1/2.
    assert balance([[0], [1], [2]], [1.0, 1.0, 1.0], 2) == pytest.approx(4 / 3)
    # Largest first, each to the least loaded thread: 5 | 3 + 2 is even.
    assert balance([[0], [1], [2]], [5.0, 3.0, 2.0], 2) == pytest.approx(1.0)
    # One face can be no better than itself.
    assert balance([[0]], [4.0], 2) == pytest.approx(2.0)


def test_the_threads_keep_each_groups_order_and_return_in_the_faces_order() -> None:
    """Each group's faces run one after another on one thread, in order; the results
    come back in the faces' order, whichever thread made them; an error is raised here."""
    pool = FaceThreads()
    log: list[tuple[int, str, float, float]] = []
    lock = threading.Lock()

    def warp(face: int, ws) -> int:
        t0 = time.perf_counter()
        time.sleep(0.002 * (1 + face % 3))
        with lock:
            log.append((face, threading.current_thread().name, t0, time.perf_counter()))
        assert numba.get_num_threads() == 1  # (this thread's launches: one block each)
        return 10 * face

    try:
        groups = [[0, 3, 5], [1, 2], [4]]
        assert pool.run(2, list(range(6)), groups, warp) == [0, 10, 20, 30, 40, 50]
        by_face = {f: (name, t0, t1) for f, name, t0, t1 in log}
        for g in groups:
            assert len({by_face[f][0] for f in g}) == 1  # one thread
            for a, b in itertools.pairwise(g):
                assert by_face[a][2] <= by_face[b][1]  # one after another, in order
        assert len({name for _, name, _, _ in log}) == 2  # (and both threads worked)

        def fails(face: int, ws) -> int:
            raise ValueError(f"face {face}")

        with pytest.raises(ValueError, match="face"):
            pool.run(2, [0, 1], [[0], [1]], fails)
    finally:
        pool.release()
