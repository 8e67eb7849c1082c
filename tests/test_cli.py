"""The command line: renders, options, and bad input (exit 2, one line, no output file)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from helpers import RELIEF, relief

from relief_core.imageio import read_image, write_image
from relief_core.tools.paths import DEFAULT_SCENE


def test_render_default_scene_with_depth(tmp_path: Path) -> None:
    out, dep = tmp_path / "a.png", tmp_path / "a.exr"
    r = relief(
        "render",
        str(DEFAULT_SCENE),
        "--out",
        str(out),
        "--depth-out",
        str(dep),
        "--size",
        "160x120",
    )
    assert r.returncode == 0, r.stderr
    assert "pre-warp" in r.stdout and "upload" in r.stdout and "draw" in r.stdout
    img = read_image(out)
    assert img.pixels.shape == (120, 160, 3)
    d = oiio.ImageInput.open(str(dep))
    spec = d.spec()
    assert spec.nchannels == 1 and str(spec.format) == "float"
    depth = d.read_image(0, 0, 0, 1, "float")[:, :, 0]
    d.close()
    hit = np.isfinite(depth)
    assert 0.2 < hit.mean() < 1.0 and np.isposinf(depth[~hit]).all() and (depth[hit] > 0).all()
    # Where the depth says "nothing", the colour is the scene's background.
    bg = np.round(np.array([0.05, 0.06, 0.08]) * 255) / 255
    assert np.abs(img.pixels[~hit] - bg).max() < 1.5 / 255


@pytest.mark.parametrize("style", ["equals", "separate"])
def test_negative_coordinates(tmp_path: Path, style: str) -> None:
    out = tmp_path / "n.png"
    eye = ["--eye=-1.5,-2,0.6"] if style == "equals" else ["--eye", "-1.5,-2,0.6"]
    r = relief(
        "render",
        str(DEFAULT_SCENE),
        "--out",
        str(out),
        "--size",
        "64x48",
        "--target",
        "-0.1,0,0.1",
        *eye,
    )
    assert r.returncode == 0, r.stderr
    assert out.is_file()


def test_eye_changes_the_picture(tmp_path: Path) -> None:
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for path, eye in ((a, "0.9,-2.6,1.5"), (b, "-1.5,-2,0.4")):
        assert (
            relief(
                "render", str(DEFAULT_SCENE), "--out", str(path), "--size", "64x48", "--eye", eye
            ).returncode
            == 0
        )
    assert np.abs(read_image(a).pixels - read_image(b).pixels).mean() > 0.02


def _scene(tmp: Path, body: str, images: dict[str, np.ndarray] | None = None) -> Path:
    for name, px in (images or {}).items():
        write_image(tmp / name, px, dtype="float" if name.endswith(".exr") else "uint8")
    p = tmp / "scene.toml"
    p.write_text(body, encoding="utf-8")
    return p


def _good(
    tmp: Path,
    depth_name: str = "d.png",
    depth: np.ndarray | None = None,
    daxis: str = "[0.0, 0.0, -0.2]",
    extra: str = "",
    color_shape=(8, 8, 3),
    prefix: str = "",
) -> Path:
    imgs = {"c.png": np.full(color_shape, 0.5)}
    imgs[depth_name] = np.full((8, 8), 0.3) if depth is None else depth
    return _scene(tmp, prefix + RELIEF.format(depth=depth_name, daxis=daxis, extra=extra), imgs)


def _bad_cases(tmp: Path) -> list[tuple[str, list[str], str]]:
    """(name, argv, a word the one-line error must contain)."""
    s = _good(tmp)
    (tmp / "missing").mkdir()
    miss = _scene(
        tmp / "missing",
        RELIEF.format(depth="nope.png", daxis="[0,0,-0.2]", extra=""),
        {"c.png": np.full((8, 8, 3), 0.5)},
    )
    (tmp / "size").mkdir()
    size = _good(tmp / "size", color_shape=(8, 9, 3))
    (tmp / "range").mkdir()
    rng_ = _good(tmp / "range", "d.exr", np.full((8, 8), 1.5))
    (tmp / "nan").mkdir()
    nan = _good(tmp / "nan", "d.exr", np.where(np.eye(8) > 0, np.nan, 0.2))
    (tmp / "key").mkdir()
    key = _good(tmp / "key", extra="orign = [0.0, 0.0, 0.0]")
    (tmp / "coplanar").mkdir()
    cop = _good(tmp / "coplanar", daxis="[1.0, 1.0, 0.0]")
    (tmp / "truncated").mkdir()
    trunc = _good(tmp / "truncated", color_shape=(64, 64, 3))
    whole = (tmp / "truncated" / "c.png").read_bytes()
    (tmp / "truncated" / "c.png").write_bytes(whole[: len(whole) // 2])  # libpng complains too
    (tmp / "env").mkdir()
    env = _good(tmp / "env", extra="")
    env.write_text("[environment]\nlatlong = 'sky.exr'\n" + env.read_text())
    return [
        ("missing image", ["render", str(miss), "--out", "OUT"], "nope.png"),
        ("truncated image", ["render", str(trunc), "--out", "OUT"], "c.png"),
        ("size mismatch", ["render", str(size), "--out", "OUT"], "must match"),
        ("depth out of range", ["render", str(rng_), "--out", "OUT"], "[0, 1]"),
        ("depth NaN", ["render", str(nan), "--out", "OUT"], "NaN"),
        ("unknown key", ["render", str(key), "--out", "OUT"], "origin"),
        ("coplanar axes", ["render", str(cop), "--out", "OUT"], "coplanar"),
        ("malformed size", ["render", str(s), "--out", "OUT", "--size", "12by7"], "--size"),
        ("malformed eye", ["render", str(s), "--out", "OUT", "--eye", "1,2"], "--eye"),
        (
            "eye is target",
            ["render", str(s), "--out", "OUT", "--eye", "0,0,0", "--target", "0,0,0"],
            "target",
        ),
        ("absurd size", ["render", str(s), "--out", "OUT", "--size", "100000x2"], "--size"),
        ("missing scene", ["render", str(tmp / "none.toml"), "--out", "OUT"], "none.toml"),
        ("missing environment", ["render", str(env), "--out", "OUT"], "sky.exr"),
        ("reflect mix", ["render", str(s), "--out", "OUT", "--reflect-mix", "1.5"], "[0, 1]"),
        ("eye model", ["render", str(s), "--out", "OUT", "--eye-model", "x"], "--eye-model"),
        ("exponent", ["render", str(s), "--out", "OUT", "--exponent", "0"], "--exponent"),
        (
            "unwritable folder",
            ["render", str(s), "--out", str(tmp / "no" / "such" / "x.png")],
            "does not exist",
        ),
    ]


def test_bake_and_compare_bad_input(tmp_path: Path) -> None:
    (tmp_path / "junk.obj").write_text("not a mesh\n", encoding="utf-8")
    (tmp_path / "file").write_text("", encoding="utf-8")
    cases = [
        (["bake", str(tmp_path / "none.ply"), "--out", str(tmp_path / "o1")], "none.ply"),
        (["bake", str(tmp_path / "junk.obj"), "--out", str(tmp_path / "o2")], "junk.obj"),
        (
            ["bake", str(tmp_path / "junk.obj"), "--out", str(tmp_path / "o3"), "--size", "0"],
            "--size",
        ),
        (["bake", str(tmp_path / "junk.obj"), "--out", str(tmp_path / "file")], "file"),
        (
            ["bake", str(tmp_path / "junk.obj"), "--out", str(tmp_path / "o4"), "--layers", "0"],
            "--layers",
        ),
        (
            ["bake", str(tmp_path / "junk.obj"), "--out", str(tmp_path / "o5"), "--layers", "9"],
            "--layers",
        ),
        (["bench", "sphere", "--size", "4"], "--size"),
        (["bench", "sphere", "--methods", "mesh"], "--methods"),
        (["compare", str(DEFAULT_SCENE), "--vs", "nothing"], "--vs"),
        (
            ["compare", str(DEFAULT_SCENE), "--out", str(tmp_path / "no" / "h.png")],
            "does not exist",
        ),
    ]
    for argv, word in cases:
        r = relief(*argv)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and word in lines[0], (argv, r.stderr)
    assert not any((tmp_path / d).exists() for d in ("o1", "o2", "o3", "o4", "o5"))


def test_bad_input_is_one_line_exit_2_no_output(tmp_path: Path) -> None:
    cases = _bad_cases(tmp_path)
    for name, argv, word in cases:
        out = tmp_path / f"out-{name.replace(' ', '-')}.png"
        argv = [str(out) if a == "OUT" else a for a in argv]
        r = relief(*argv)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2, (name, r.returncode, r.stderr)
        assert len(lines) == 1, (name, r.stderr)
        assert "Traceback" not in r.stderr
        assert word in lines[0], (name, lines[0])
        assert not out.exists(), name
    # Nothing half-written either: no temporary files were left next to the outputs.
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_failed_run_keeps_an_existing_output(tmp_path: Path) -> None:
    """A failing run neither truncates nor replaces an output that was there before."""
    out = tmp_path / "keep.png"
    write_image(out, np.full((4, 4, 3), 0.25))
    before = out.read_bytes()
    r = relief("render", str(tmp_path / "missing.toml"), "--out", str(out))
    assert r.returncode == 2 and out.read_bytes() == before


def test_help_explains(tmp_path: Path) -> None:
    r = relief("render", "--help")
    assert r.returncode == 0
    for word in ("--depth-out", "--method", "offset", "software", "gouraud", "WxH"):
        assert word in r.stdout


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
