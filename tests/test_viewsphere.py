"""The view sphere (relief compare --sphere): its directions and cameras, its measures on
pictures whose answers are known, and the command line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import relief

from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.viewsphere import (
    CUBE_DIRECTIONS,
    Direction,
    measure_view,
    speckles,
    sphere_camera,
    sphere_directions,
)

FIGURE = paths.OBJECTS["figure"]


def test_directions_are_the_view_cube_then_even_rings() -> None:
    dirs = sphere_directions(50, (0.0, 5.0, 15.0))
    assert len(dirs) == 50
    vecs = np.array([d.vector for d in dirs])
    assert np.allclose(np.linalg.norm(vecs, axis=1), 1.0)
    # The first 26: every (−1, 0, 1)³ direction but zero, each once.
    signs = np.sign(np.round(vecs[:CUBE_DIRECTIONS], 9))
    assert len({tuple(c) for c in signs.astype(int)}) == CUBE_DIRECTIONS
    assert np.allclose(vecs[:CUBE_DIRECTIONS], signs / np.linalg.norm(signs, axis=1)[:, None])
    # The rest: 24 over three rings, 8 each, evenly spaced in azimuth at their elevation.
    ring = dirs[CUBE_DIRECTIONS:]
    for el in (0.0, 5.0, 15.0):
        on = sorted(d.azimuth for d in ring if abs(d.elevation - el) < 1e-9)
        assert len(on) == 8
        assert np.allclose(np.diff(on), 45.0) and math.isclose(on[0], 22.5)
    with pytest.raises(ValueError):
        sphere_directions(25)


def test_the_camera_frames_the_scene_from_its_direction() -> None:
    scene = load_scene(FIGURE)
    lo, hi = scene.bounds()
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    for d in sphere_directions(30):
        cam = sphere_camera(scene, d, (64, 48))
        to_eye = cam.eye - (lo + hi) / 2
        assert np.allclose(to_eye / np.linalg.norm(to_eye), d.vector)
        view = cam.view()
        p = corners @ view[:3, :3].T + view[:3, 3]
        t = math.tan(math.radians(cam.fov) / 2)
        # Every corner of the bounding box is in front of the eye and inside the frustum.
        assert np.all(p[:, 2] < 0)
        assert np.all(np.abs(p[:, 1] / -p[:, 2]) <= t)
        assert np.all(np.abs(p[:, 0] / -p[:, 2]) <= t * cam.aspect)


def test_speckles_are_lone_pixels_unlike_their_neighbours_and_the_truth() -> None:
    truth = np.full((20, 20, 3), 100, np.uint8)
    color = truth.copy()
    color[5, 5] = (200, 100, 100)  # a speckle
    color[10:12, 10:12] = (200, 100, 100)  # a 2×2 blot: its pixels have like neighbours
    color[15, 2:18] = (30, 30, 30)  # a line: each pixel has two like neighbours
    covered = np.ones((20, 20), bool)
    found = speckles(color, truth, covered)
    assert found.sum() == 1 and found[5, 5]
    # Unlike its neighbours but like the truth there: not a speckle (a real detail).
    assert not speckles(color, color, covered).any()


def test_fractions_of_the_union() -> None:
    truth_depth = np.full((10, 10), np.inf)
    truth_depth[2:8, 2:8] = 1.0  # 36 pixels
    depth = np.full((10, 10), np.inf)
    depth[2:8, 3:9] = 1.0  # 36 pixels: 6 missing, 6 extra, 48 in the union
    depth[4, 4] = 1.5  # off by 0.5 = 50 texels of 0.01
    color = np.zeros((10, 10, 3), np.uint8)
    v = measure_view(color, depth, color, truth_depth, 0.01, Direction(np.ones(3), 0.0, 0.0))
    assert v.pixels == 42
    assert math.isclose(v.missing, 6 / 42) and math.isclose(v.extra, 6 / 42)
    assert math.isclose(v.wrong_depth, 1 / 42)


def test_compare_sphere_prints_every_direction_and_a_contact_sheet(tmp_path: Path) -> None:
    from relief_core.imageio import read_image

    sheet = tmp_path / "sheet.png"
    r = relief(
        "compare", str(FIGURE), "--sphere", "28", "--elevations", "5", "--size", "48x48",
        "--out", str(sheet), "--json", str(tmp_path / "s.json"),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert sum(1 for ln in lines if ln.strip().startswith("az ")) == 28
    assert any(ln.strip().startswith("mean") for ln in lines)
    assert any(ln.strip().startswith("worst") for ln in lines)
    img = read_image(sheet).pixels
    assert img.shape[1] == 8 * 160 and img.shape[0] == 4 * 190  # 28 tiles, 8 a row
    import json

    data = json.loads((tmp_path / "s.json").read_text())
    assert len(data["views"]) == 28 and data["elevations"] == [5.0]
    assert 0.0 <= data["summary"]["missing_mean"] <= data["summary"]["missing_worst"] <= 1.0


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--sphere", "10"], "--sphere"),
        (["--sphere", "many"], "--sphere"),
        (["--elevations", "0,5"], "--elevations"),
        (["--sphere", "30", "--elevations", "0,95"], "--elevations"),
        (["--sphere", "30", "--eye", "1,2,3"], "--eye"),
    ],
)
def test_compare_sphere_bad_input(extra: list[str], word: str) -> None:
    r = relief("compare", str(FIGURE), *extra)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and word in lines[0], r.stderr
