"""The command line: renders, options and help (bad input: test_bad_input.py; the
benchmarks: test_bench.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from helpers import relief

from relief_core.imageio import read_image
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


def test_help_explains(tmp_path: Path) -> None:
    r = relief("render", "--help")
    assert r.returncode == 0
    for word in ("--depth-out", "--method", "offset", "software", "gouraud", "WxH"):
        assert word in r.stdout


def test_a_slow_first_frame_says_why_and_a_quick_one_says_nothing(capsys) -> None:
    """The line comes once the block has run past its delay (a fresh install compiling the
    kernels), and not at all for a block that ends before (its timer is cancelled)."""
    import time

    from viewer.cli.outputs import slow_first_frame

    with slow_first_frame("relief view", after_s=0.05):
        time.sleep(1.0)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("relief view: the first frame compiles")
    with slow_first_frame("relief view", after_s=0.3):
        pass
    time.sleep(0.6)  # past the delay: a timer left running would have spoken by now
    assert capsys.readouterr().err == ""
