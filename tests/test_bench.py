"""The benchmark harness on tiny configurations: what it reports, and that its error
measures can tell a good setting from a bad one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import relief

from relief_core.tools.sweep import Config, SweepPlan, run_sweep


def test_mesh_against_itself_and_8bit_offsets_at_1024() -> None:
    fixed = ("adaptive_grid", False)  # at 128² a coarser grid would hide the storage's error
    paper = ("offset_refine", 0)  # the paper's method: the map's coordinates are the read
    # (Mip-mapped, the reads' gradients come from the map's own coordinates, which 8 bits
    # make too coarse beyond 256²: measured 26.3 against 33.7 dB refined at 1024².)
    unfiltered = ("mipmaps", False)
    configs = [
        Config("mesh", "color", 64),
        Config("offset", "color", 1024, (fixed, paper)),
        Config("offset", "color", 1024, (("offset_storage", "u8"), fixed, paper)),
        Config("offset", "color", 1024, (fixed, unfiltered)),
        Config("offset", "color", 1024, (("offset_storage", "u8"), fixed, unfiltered)),
    ]
    rows, machine = run_sweep(SweepPlan(configs, views=1, image=(128, 128), runs=1))
    assert set(machine) == {"cpu", "gl_renderer", "gl_version"}
    mesh, f32, u8, f32_refined, u8_refined = rows
    assert mesh.psnr == np.inf and mesh.depth_rmse == 0.0 and mesh.silhouette == 0.0
    # The courtyard's two 64² height fields: a vertex at each texel centre and on the edge.
    assert mesh.triangles == 2 * 2 * 65 * 65
    # 8-bit positions address 256 texels: at 1024² they point up to 2 texels off.
    assert u8.settings == {"offset_storage": "u8", "adaptive_grid": False, "offset_refine": 0}
    assert u8.psnr < f32.psnr - 1.0
    assert u8.depth_rmse > f32.depth_rmse
    # Refined, the map is only a guess: the read is at the ray's own hit, whatever the
    # storage held (measured: 34.77 against 35.08 dB; unrefined 31.11 against 33.65; before
    # the refinement's steps kept to the ray's part over the quad, 34.42 against 34.51: both
    # gained, the exact guess more, its edge pixels found).
    assert abs(u8_refined.psnr - f32_refined.psnr) < 0.4
    for r in rows:
        assert r.ms > 0 and r.ms >= r.prewarp_ms + r.upload_ms
        assert (r.triangles is not None) == (r.method == "mesh")


def test_bench_suite_writes_every_key(tmp_path: Path) -> None:
    out, csv, plots = tmp_path / "b.json", tmp_path / "b.csv", tmp_path / "plots"
    plots.mkdir()
    r = relief("bench", "--quick", "--json", str(out), "--csv", str(csv), "--plots", str(plots))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert set(data) >= {"machine", "table1", "prewarp", "sweep", "flicker"}
    assert set(data["machine"]) == {"cpu", "gl_renderer", "gl_version"}
    assert set(data["prewarp"]) == {"size", "ms", "copy_ms", "ratio"}
    assert all({"mode", "method", "fps", "ms"} <= set(row) for row in data["table1"])
    keys = {
        "scene",
        "method",
        "mode",
        "size",
        "settings",
        "ms",
        "prewarp_ms",
        "upload_ms",
        "gpu_ms",
        "psnr",
        "depth_rmse",
        "silhouette",
        "triangles",
    }
    assert data["sweep"] and all(set(row) == keys for row in data["sweep"])
    methods = {row["method"] for row in data["sweep"]}
    assert {"offset", "software", "relief-mapping", "pom", "mesh"} <= methods
    flicker = {(row["method"], row["mipmaps"]): row["flicker"] for row in data["flicker"]}
    assert {m for m, _ in flicker} == {"offset", "software", "relief-mapping", "pom", "mesh"}
    assert all(0.0 < v < 255.0 for v in flicker.values())
    lines = csv.read_text().splitlines()
    assert lines[0].split(",")[:4] == ["scene", "method", "mode", "size"]
    assert len(lines) == len(data["sweep"]) + 1
    for name in ("time-vs-error.png", "time-vs-size.png"):
        assert (plots / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_bad_output_folder_is_one_line(tmp_path: Path) -> None:
    r = relief("bench", "--quick", "--json", str(tmp_path / "no" / "x.json"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--json" in r.stderr
    r = relief("bench", "--quick", "--plots", str(tmp_path / "missing"))
    assert r.returncode == 2 and "--plots" in r.stderr


def test_a_crowd_copy_is_the_object_loaded_at_its_place() -> None:
    """Each copy's faces are where the scene loader puts an object's faces at that centre and
    turn (box_face_axes, then the rotation), and it stands on the floor."""
    from relief_core.scene import FACES, box_face_axes
    from relief_core.tools.crowd_bench import crowd_scene

    scene = crowd_scene(6, seed=3)
    assert len(scene.objects) == 6
    centres = np.array([o.center for o in scene.objects])
    gaps = np.linalg.norm(centres[:, None, :2] - centres[None, :, :2], axis=2)
    assert gaps[~np.eye(6, dtype=bool)].min() > 0.5  # one object to a cell
    for obj in scene.objects:
        rot, size = obj.rotation, np.asarray(obj.size)
        assert np.allclose(rot.T @ rot, np.eye(3)) and rot[2, 2] == pytest.approx(1.0)
        assert obj.center[2] - 0.5 * size[2] == pytest.approx(0.0)  # on the floor
        for face, f in zip(FACES, obj.faces, strict=True):
            o, u, v, d = box_face_axes(np.zeros(3), size, face)
            assert np.allclose(f.origin, obj.center + rot @ o)
            for got, want in ((f.u_axis, u), (f.v_axis, v), (f.depth_axis, d)):
                assert np.allclose(got, rot @ want)


def test_bench_crowd_reports_each_count_and_method(tmp_path: Path) -> None:
    out = tmp_path / "crowd.json"
    r = relief("bench", "crowd", "--counts", "1,2", "--size", "96x54", "--frames", "2",
               "--json", str(out))  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = json.loads(out.read_text())["rows"]
    assert {(row["count"], row["choice"]) for row in rows} == {
        (n, c)
        for n in (1, 2)
        for c in ("offset", "offset, no occlusion", "offset --lod", "offset reuse", "mesh")
    }
    for row in rows:
        assert row["pixels"] > 0 and row["draw_median_ms"] > 0
        assert (row["faces"] > 0) == (row["choice"] != "mesh")
        assert row["cpu_worst_ms"] >= row["cpu_median_ms"] >= 0
    assert "grows as N^" in r.stdout


def test_bench_reuse_reports_each_orbit_and_tolerance(tmp_path: Path) -> None:
    from relief_core.tools.reuse_bench import PATHS, TOLERANCES

    out = tmp_path / "reuse.json"
    r = relief("bench", "reuse", "--frames", "4", "--size", "96x54", "--json", str(out))
    assert r.returncode == 0, r.stderr
    rows = json.loads(out.read_text())["rows"]
    assert [(row["path"], row["tolerance"]) for row in rows] == [
        (p, t) for p, _, _ in PATHS for t, _ in TOLERANCES
    ]
    for row in rows:
        # Nothing is kept without reuse, nor by a moving eye at 0 pixels; kept or not, the
        # picture stays near the mesh's.
        if row["tolerance"] in ("none", "0"):
            assert row["kept"] == 0.0
        assert 0.0 <= row["kept"] <= 1.0 and row["cpu_ms"] > 0.0
        assert row["psnr_mesh"] > 20.0 and row["flicker"] >= 0.0
    assert "within px" in r.stdout


def test_the_eye_level_flight_looks_into_the_crowd_from_outside_it() -> None:
    # Below every object's top (the figure 1.05 m, the blob 0.8 m), looking level, and
    # never inside an object's box; the default path flies over them, looking down.
    from relief_core.tools.crowd_bench import crowd_scene, flight

    for n in (8, 64):
        objs = crowd_scene(n).objects
        tops = [o.center[2] + 0.5 * o.size[2] for o in objs]
        for spec in flight(n, 6, eye_level=True):
            assert spec.eye[2] < min(tops) and spec.target[2] == spec.eye[2]
            for o in objs:
                local = o.rotation.T @ (spec.eye - o.center)
                assert np.any(np.abs(local) > 0.5 * np.asarray(o.size) + 0.3)
        for spec in flight(n, 4):
            assert spec.eye[2] > max(tops) and spec.target[2] < spec.eye[2]


@pytest.mark.parametrize("counts", ["0", "8,1", "x"])
def test_bench_crowd_bad_counts_are_one_line(counts: str) -> None:
    r = relief("bench", "crowd", "--counts", counts)
    assert r.returncode == 2 and "--counts" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_bench_prewarp_json(tmp_path: Path) -> None:
    import json

    out = tmp_path / "b.json"
    r = relief("bench", "prewarp", "--size", "32", "--runs", "3", "--json", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert {"size", "ms", "copy_ms", "ratio"} <= data.keys() and data["size"] == 32
    assert (
        data["ms"] > 0
        and data["copy_ms"] > 0
        and abs(data["ratio"] - data["ms"] / data["copy_ms"]) < 1e-9
    )


def test_bench_table1_json(tmp_path: Path) -> None:
    import json

    out = tmp_path / "t.json"
    r = relief("bench", "table1", "--runs", "1", "--size", "64x64", "--json", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    rows = {(row["mode"], row["method"]): row for row in data["table1"]}
    for mode in ("gouraud", "reflection", "reflection+colour"):
        for method in ("software", "offset"):
            row = rows[(mode, method)]
            assert row["ms"] > 0 and abs(row["fps"] * row["ms"] - 1000.0) < 1e-6
            assert row["prewarp_ms"] + row["upload_ms"] + row["draw_ms"] <= row["ms"] + 1e-6
    assert rows[("gouraud", "offset")]["paper_fps"] == 13.0
    assert "paper" in r.stdout and "offset/software" in r.stdout
