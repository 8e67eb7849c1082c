"""More bad input through the command line (in-process: the parse and the scene load come
before any GL work): exit 2, one line naming the file, key or value, no traceback, and an
output that existed before left byte for byte as it was. Mixed formats must work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_cli import RELIEF

from relief_core.imageio import write_image
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene_file import load_scene
from viewer.cli.main import main

GOOD_RELIEF = RELIEF.format(depth="d.png", daxis="[0.0, 0.0, -0.2]", extra="{extra}")


def _files(tmp: Path) -> None:
    write_image(tmp / "c.png", np.full((8, 8, 3), 0.5))
    write_image(tmp / "d.png", np.full((8, 8), 0.3))


def _case(tmp: Path, name: str) -> tuple[list[str], str]:
    """(argv with OUT for the output, a word the error line must hold)."""
    _files(tmp)
    scene = tmp / "s.toml"
    body = GOOD_RELIEF.format(extra="")
    if name == "empty colour image":
        (tmp / "c.png").write_bytes(b"")
    elif name == "normal map with two channels":
        write_image(tmp / "n.png", np.full((8, 8, 2), 0.5))
        body = GOOD_RELIEF.format(extra='normal = "n.png"')
    elif name == "normal map of another size":
        write_image(tmp / "n.png", np.full((4, 8, 3), 0.5))
        body = GOOD_RELIEF.format(extra='normal = "n.png"')
    elif name == "negative float depth":
        write_image(tmp / "d.exr", np.full((8, 8), -0.1), dtype="float")
        body = body.replace('"d.png"', '"d.exr"')
    elif name == "missing mesh":
        body += '\n[[mesh]]\nfile = "floor.obj"\n'
    elif name == "corrupt mesh":
        (tmp / "floor.obj").write_text("v 1 2\nf 1 2 9\n")
        body += '\n[[mesh]]\nfile = "floor.obj"\n'
    elif name == "fov of the wrong type":
        body = '[camera]\neye = [0, -3, 2]\ntarget = [0, 0, 0]\nfov = "wide"\n' + body
    elif name == "duplicate key":
        body = body.replace(
            "u_axis = [2.0, 0.0, 0.0]", "u_axis = [2.0, 0.0, 0.0]\nu_axis = [1, 0, 0]"
        )
    elif name == "unknown table key":
        body = body.replace("u_axis", "uaxis")
    elif name == "zero-size option":
        scene.write_text(body)
        return ["render", str(scene), "--out", "OUT", "--size", "0x10"], "--size"
    elif name == "fov option":
        scene.write_text(body)
        return ["render", str(scene), "--out", "OUT", "--fov", "0"], "--fov"
    elif name == "unwritable format":
        scene.write_text(body)
        return ["render", str(scene), "--out", str(tmp / "x.nosuchformat")], "nosuchformat"
    elif name == "depth-out not exr":
        scene.write_text(body)
        return ["render", str(scene), "--out", "OUT", "--depth-out", str(tmp / "d.png")], ".exr"
    elif name == "absurd coordinate":
        body = body.replace("origin = [-1.0, -1.0, 0.0]", "origin = [1e300, -1.0, 0.0]")
    elif name == "absurd eye option":
        scene.write_text(body)
        return ["render", str(scene), "--out", "OUT", "--eye", "1e300,0,1"], "--eye"
    elif name == "steps option":
        scene.write_text(body)
        return ["render", str(scene), "--out", "OUT", "--steps", "0"], "--steps"
    scene.write_text(body)
    return ["render", str(scene), "--out", "OUT"], {
        "empty colour image": "c.png",
        "normal map with two channels": "n.png",
        "normal map of another size": "n.png",
        "negative float depth": "d.exr",
        "missing mesh": "floor.obj",
        "corrupt mesh": "floor.obj",
        "fov of the wrong type": "camera.fov",
        "duplicate key": "line",
        "unknown table key": "u_axis",
        "absurd coordinate": "relief[0].origin",
    }[name]


CASES = [
    "empty colour image",
    "normal map with two channels",
    "normal map of another size",
    "negative float depth",
    "missing mesh",
    "corrupt mesh",
    "fov of the wrong type",
    "duplicate key",
    "unknown table key",
    "zero-size option",
    "fov option",
    "unwritable format",
    "depth-out not exr",
    "steps option",
    "absurd coordinate",
    "absurd eye option",
]


@pytest.mark.parametrize("name", CASES)
def test_bad_input_keeps_the_existing_output(tmp_path: Path, capsys, name: str) -> None:  # type: ignore[no-untyped-def]
    argv, word = _case(tmp_path, name)
    out = tmp_path / "out.png"
    write_image(out, np.full((4, 4, 3), 0.25))
    before = out.read_bytes()
    rc = main([str(out) if a == "OUT" else a for a in argv])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (name, err)
    assert len(lines) == 1 and "Traceback" not in err, (name, err)
    assert word in lines[0], (name, lines[0])
    assert out.read_bytes() == before  # neither truncated nor replaced
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files


def test_mixed_8_16_bit_and_float_inputs_work(gl_ctx, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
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
    from test_render import cam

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


def _light():  # type: ignore[no-untyped-def]
    from relief_core.scene import Light

    return Light(direction=np.array([0.0, 0.0, 1.0]))
