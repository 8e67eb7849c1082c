"""Bad input through the command line — in subprocesses, and in-process where the parse
and the scene load come before any GL work: exit 2, one line naming the file, key or
value, no traceback, no output written, and an output that existed before left byte for
byte as it was. Mixed formats must work."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from helpers import RELIEF, cam, relief

from relief_core.imageio import write_image
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene_file import load_scene
from relief_core.tools.paths import DEFAULT_SCENE
from viewer.cli.main import main

GOOD_RELIEF = RELIEF.format(depth="d.png", daxis="[0.0, 0.0, -0.2]", extra="{extra}")


def _files(tmp: Path) -> None:
    write_image(tmp / "c.png", np.full((8, 8, 3), 0.5))
    write_image(tmp / "d.png", np.full((8, 8), 0.3))


def _normal(channels: int, h: int = 8) -> Callable[[Path], None]:
    return lambda tmp: write_image(tmp / "n.png", np.full((h, 8, channels), 0.5))


def _negative_depth(tmp: Path) -> None:
    write_image(tmp / "d.exr", np.full((8, 8), -0.1), dtype="float")


def _empty_colour(tmp: Path) -> None:
    (tmp / "c.png").write_bytes(b"")


def _corrupt_mesh(tmp: Path) -> None:
    (tmp / "floor.obj").write_text("v 1 2\nf 1 2 9\n")


def _replace(old: str, new: str) -> Callable[[str], str]:
    return lambda body: body.replace(old, new)


def _no_change(body: str) -> str:
    return body


def _no_files(tmp: Path) -> None:
    pass


@dataclass(frozen=True)
class Bad:
    """One bad input: what it breaks, and a word its one error line must hold."""

    word: str
    files: Callable[[Path], None] = _no_files  # beside the good colour and depth images
    scene: Callable[[str], str] = _no_change  # the good scene text → this case's
    options: tuple[str, ...] = ()  # after `render SCENE --out OUT`; TMP/ is the test's folder


WITH_NORMAL = GOOD_RELIEF.format(extra='normal = "n.png"')
MESH = '\n[[mesh]]\nfile = "floor.obj"\n'
CASES = {
    "empty colour image": Bad("c.png", files=_empty_colour),
    "normal map with two channels": Bad("n.png", _normal(2), lambda _: WITH_NORMAL),
    "normal map of another size": Bad("n.png", _normal(3, h=4), lambda _: WITH_NORMAL),
    "negative float depth": Bad("d.exr", _negative_depth, _replace('"d.png"', '"d.exr"')),
    "missing mesh": Bad("floor.obj", scene=lambda body: body + MESH),
    "corrupt mesh": Bad("floor.obj", _corrupt_mesh, lambda body: body + MESH),
    "fov of the wrong type": Bad(
        "camera.fov",
        scene=lambda body: '[camera]\neye = [0, -3, 2]\ntarget = [0, 0, 0]\nfov = "wide"\n' + body,
    ),
    "duplicate key": Bad(
        "line",
        scene=_replace("u_axis = [2.0, 0.0, 0.0]", "u_axis = [2.0, 0.0, 0.0]\nu_axis = [1, 0, 0]"),
    ),
    "unknown table key": Bad("u_axis", scene=_replace("u_axis", "uaxis")),
    "absurd coordinate": Bad(
        "relief[0].origin",
        scene=_replace("origin = [-1.0, -1.0, 0.0]", "origin = [1e300, -1.0, 0.0]"),
    ),
    "zero-size option": Bad("--size", options=("--size", "0x10")),
    "fov option": Bad("--fov", options=("--fov", "0")),
    "unwritable format": Bad("nosuchformat", options=("--out", "TMP/x.nosuchformat")),
    "depth-out not exr": Bad(".exr", options=("--depth-out", "TMP/d.png")),
    "steps option": Bad("--steps", options=("--steps", "0")),
    "absurd eye option": Bad("--eye", options=("--eye", "1e300,0,1")),
}


@pytest.mark.parametrize("name", CASES)
def test_bad_input_keeps_the_existing_output(tmp_path: Path, capsys, name: str) -> None:
    case = CASES[name]
    _files(tmp_path)
    case.files(tmp_path)
    scene = tmp_path / "s.toml"
    scene.write_text(case.scene(GOOD_RELIEF.format(extra="")))
    out = tmp_path / "out.png"
    write_image(out, np.full((4, 4, 3), 0.25))
    before = out.read_bytes()
    options = [a.replace("TMP/", f"{tmp_path}/") for a in case.options]
    rc = main(["render", str(scene), "--out", str(out), *options])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (name, err)
    assert len(lines) == 1 and "Traceback" not in err, (name, err)
    assert case.word in lines[0], (name, lines[0])
    assert out.read_bytes() == before  # neither truncated nor replaced
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files


def test_mixed_8_16_bit_and_float_inputs_work(gl_ctx, tmp_path: Path) -> None:
    """16-bit colour, float depth, 8-bit normals in one relief, an 8-bit relief beside it:
    they load to the same numbers and render."""
    ramp = np.linspace(0.0, 1.0, 8 * 8).reshape(8, 8)
    write_image(tmp_path / "c16.png", np.stack([ramp] * 3, -1), dtype="uint16")
    write_image(tmp_path / "c8.png", np.stack([ramp] * 3, -1), dtype="uint8")
    write_image(tmp_path / "d.exr", ramp * 0.5, dtype="float")
    write_image(tmp_path / "d16.png", ramp * 0.5, dtype="uint16")
    write_image(tmp_path / "n8.png", np.tile([0.5, 0.5, 1.0], (8, 8, 1)), dtype="uint8")
    a = GOOD_RELIEF.format(extra='normal = "n8.png"').replace('"c.png"', '"c16.png"')
    a = a.replace('"d.png"', '"d.exr"')
    b = GOOD_RELIEF.format(extra="").replace('"c.png"', '"c8.png"').replace('"d.png"', '"d16.png"')
    b = b.replace("origin = [-1.0, -1.0, 0.0]", "origin = [1.2, -1.0, 0.0]")
    (tmp_path / "s.toml").write_text(a + b)
    scene = load_scene(tmp_path / "s.toml")
    r16, r8 = scene.reliefs
    assert np.abs(r16.depth - r8.depth).max() < 1e-4
    assert np.abs(r16.color - r8.color).max() <= 0.5 / 255 + 1e-6
    assert r16.color_bits == 16 and r8.color_bits == 8 and r16.normal_bits == 8

    r = Renderer(gl_ctx)
    r.set_scene(scene)
    target = OffscreenTarget(gl_ctx, 96, 72)
    for mode in ("color", "normal"):
        frame = render_frame(
            r,
            target,
            cam((0.1, -3.0, 2.5), target=(0.1, 0.0, 0.0)),
            scene.light or _light(),
            RenderSettings(mode=mode),
            np.zeros(3),
        )
        assert np.isfinite(frame.eye_depth).mean() > 0.2
    target.release()
    r.release()


def _light():
    from relief_core.scene import Light

    return Light(direction=np.array([0.0, 0.0, 1.0]))


# --- through the command line, in a subprocess ---------------------------------------------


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
            "level of detail density",
            ["render", str(s), "--out", "OUT", "--lod-texels-per-pixel", "0"],
            "--lod-texels-per-pixel",
        ),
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
