"""The real GLFW window under Xvfb, driven with real X input (xdotool).

Outside CI these skip when Xvfb or xdotool is missing; with CI=true they must run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import need_tool as _need

from relief_core.imageio import read_image
from relief_core.tools.paths import DEFAULT_SCENE

pytestmark = pytest.mark.window
VIEW = [sys.executable, "-m", "viewer.cli", "view"]


def _env(display: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
    env.update(DISPLAY=display, GALLIUM_DRIVER="llvmpipe")
    return env


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(1.0 / mse)


VIEWPOINT = ["--eye=-1.5,-2,0.6", "--target", "0,0.3,0.1", "--size", "320x240"]


def _relief_on(display: str, *args: str) -> None:
    """``relief ARGS`` on the display; it must succeed."""
    r = subprocess.run(
        [sys.executable, "-m", "viewer.cli", *args],
        env=_env(display),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("mode,method", [("color", "offset"), ("gouraud", "software")])
def test_window_frame_matches_headless_render(display, tmp_path, mode, method) -> None:
    win, head = tmp_path / "win.png", tmp_path / "head.png"
    shading = ("--mode", mode, "--method", method, *VIEWPOINT)
    _relief_on(display, "view", "--frames", "3", "--screenshot", str(win), "--hide-panel", *shading)
    _relief_on(display, "render", str(DEFAULT_SCENE), "--out", str(head), *shading)
    a, b = read_image(win).pixels, read_image(head).pixels
    assert a.shape == b.shape == (240, 320, 3)
    assert psnr(a, b) >= 40.0


def _panel_rects(width: int, height: int) -> dict[str, tuple[float, float, float, float]]:
    """Where the panel puts its widgets at this window size: the same code, headless."""
    from imgui_bundle import imgui, implot

    from relief_core.camera import default_light
    from relief_core.scene_file import load_scene
    from viewer.panel import ViewerState, draw_panel

    imgui.create_context()
    implot.create_context()
    io = imgui.get_io()
    io.set_ini_filename(None)
    io.display_size = (width, height)
    io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
    scene = load_scene(DEFAULT_SCENE)
    st = ViewerState(scene=scene, scene_path=DEFAULT_SCENE)
    st.set_light(default_light(scene))
    for _ in range(3):
        io.delta_time = 1 / 60
        imgui.new_frame()
        draw_panel(st)
        imgui.render()
        for t in imgui.get_draw_data().textures:
            t.set_tex_id(1)
            t.set_status(imgui.ImTextureStatus.ok)
    implot.destroy_context()
    imgui.destroy_context()
    return st.rects


def _xdo(display: str, *args: str) -> str:
    return subprocess.run(
        ["xdotool", *args],
        env=_env(display),
        capture_output=True,
        text=True,
        timeout=30,
        check=True,
    ).stdout.strip()


def _next_shot(folder: Path, seen: set[Path], timeout: float = 20.0) -> Path:
    deadline = time.time() + timeout
    while time.time() < deadline:
        new = [p for p in folder.glob("*.png") if p not in seen and not p.name.startswith(".")]
        if new:
            time.sleep(0.2)  # written atomically, but let the process finish printing
            seen.add(new[0])
            return new[0]
        time.sleep(0.05)
    raise AssertionError("no screenshot appeared")


def test_scripted_input_moves_camera_and_panel_changes_mode(display, tmp_path) -> None:
    _need("xdotool")
    shots = tmp_path / "shots"
    proc = subprocess.Popen(
        [*VIEW, "--size", "800x600", "--screenshot-dir", str(shots)],
        env=_env(display),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wid = _xdo(
            display, "search", "--sync", "--onlyvisible", "--name", "relief viewer"
        ).splitlines()[0]
        _xdo(display, "windowfocus", "--sync", wid)
        time.sleep(1.0)
        seen: set[Path] = set()
        _xdo(display, "key", "F12")
        first = _next_shot(shots, seen)
        # A key press moves the camera: W held for a while flies forward.
        _xdo(display, "keydown", "w")
        time.sleep(0.6)
        _xdo(display, "keyup", "w")
        time.sleep(0.3)
        _xdo(display, "key", "F12")
        moved = _next_shot(shots, seen)
        a, b = read_image(first).pixels, read_image(moved).pixels
        panel = np.zeros(a.shape[:2], bool)
        panel[:, :380] = True  # compare the scene, not the panel (its fps line changes)
        assert np.abs(a - b)[~panel].mean() > 0.01, "W did not move the camera"
        # A click on the panel changes the mode.
        x0, y0, x1, y1 = _panel_rects(800, 600)["mode:color"]
        _xdo(
            display, "mousemove", "--window", wid, str(int((x0 + x1) / 2)), str(int((y0 + y1) / 2))
        )
        time.sleep(0.3)
        _xdo(display, "click", "1")
        time.sleep(0.5)
        _xdo(display, "key", "F12")
        colored = _next_shot(shots, seen)
        assert "-color-" in colored.name and "-normal-" in first.name  # viewer.app.START_MODE
        c = read_image(colored).pixels
        assert np.abs(c - b)[~panel].mean() > 0.005, "the mode change did not show"
        # A resize is followed by the framebuffer and the screenshot.
        _xdo(display, "windowsize", wid, "500", "400")
        time.sleep(1.0)
        _xdo(display, "key", "F12")
        small = _next_shot(shots, seen)
        assert read_image(small).pixels.shape == (400, 500, 3)
        _xdo(display, "key", "ctrl+q")
        assert proc.wait(20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate()
    assert "screenshot:" in out and "Traceback" not in err


def test_no_display_exits_2_pointing_to_render(tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(
        [*VIEW, "--frames", "1"], env=env, capture_output=True, text=True, timeout=120
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "relief render" in lines[0], r.stderr


def test_a_model_opens_in_the_window_as_headless_renders_it(display, tmp_path) -> None:
    """`relief view MODEL` bakes it first (in a process of its own: a headless EGL context
    made in the window's process kept its GLX context from being made current) and shows
    the model's scene: the window's frame is the headless render of the same scene."""
    from relief_core.tools.textured import crate_and_ball

    model = crate_and_ball(tmp_path)
    env = {**_env(display), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    win, head = tmp_path / "win.png", tmp_path / "head.png"
    view = ("--size", "320x240", "--bake-size", "64", "--mode", "color")
    for command in (
        ["view", str(model), "--frames", "3", "--screenshot", str(win), "--hide-panel", *view],
        ["render", str(model), "--out", str(head), *view],
    ):
        r = subprocess.run(
            [sys.executable, "-m", "viewer.cli", *command],
            env=env, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
    a, b = read_image(win).pixels, read_image(head).pixels
    assert psnr(a, b) >= 40.0
    assert (np.abs(a - a[0, 0]).max(axis=2) > 0.05).mean() > 0.2  # the model and its floor


NOTICE_SCRIPT = """
import sys
import glfw
from relief_core.imageio import write_image
from relief_core.tools.paths import DEFAULT_SCENE
from viewer.app import Viewer
from viewer.options import ViewerOptions

viewer = Viewer(DEFAULT_SCENE, ViewerOptions(size=(480, 240)))
swap, shown = glfw.swap_buffers, []

def grab(window):  # each picture the window shows, read before its swap
    shown.append(viewer.read_screen())
    swap(window)

glfw.swap_buffers = grab
viewer.run(frames=2)
write_image(sys.argv[1], shown[0])
write_image(sys.argv[2], shown[1])
viewer.close()
"""


def test_the_window_says_what_it_prepares_before_the_first_frame(display, tmp_path) -> None:
    """The first picture the window shows is the scene's background with one box of text in
    its middle (the first frame may compile the kernels for a minute, during which the
    window handles nothing); the next is the scene."""
    first, second = tmp_path / "notice.png", tmp_path / "scene.png"
    r = subprocess.run(
        [sys.executable, "-c", NOTICE_SCRIPT, str(first), str(second)],
        env=_env(display),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    notice, scene = read_image(first).pixels, read_image(second).pixels
    h, w = notice.shape[:2]
    background = np.median(notice.reshape(-1, 3), axis=0)
    differs = np.abs(notice - background).max(axis=2) > 0.1
    rows, cols = np.nonzero(differs)
    assert rows.size > 200  # text, not a blank frame
    # All of it in one box about the middle, which does not reach the edges.
    assert (
        abs((rows.min() + rows.max()) / 2 - h / 2) < 4
        and abs((cols.min() + cols.max()) / 2 - w / 2) < 4
    )
    assert rows.min() > 0.2 * h and cols.min() > 0.05 * w
    assert np.abs(scene - notice).max(axis=2).mean() > 0.05  # then the scene itself
