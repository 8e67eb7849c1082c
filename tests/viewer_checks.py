"""Checks of the Viewer object on a real window, each run in a fresh process by
test_viewer.py: a GLX window must not share a process with the suite's EGL context.

Usage: python tests/viewer_checks.py CHECK TMPDIR   (exit 0 when the check holds)
"""

from __future__ import annotations

import sys
from argparse import Namespace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from relief_core.imageio import read_image  # noqa: E402
from viewer.app import Viewer  # noqa: E402
from viewer.cli import DEFAULT_SCENE  # noqa: E402


def _frames(v: Viewer, n: int = 2) -> None:
    for i in range(n):
        v.frame(1 / 60, float(i))


def failed_load_keeps_the_scene(v: Viewer, tmp: Path) -> None:
    _frames(v)
    before = v.state.scene
    bad = tmp / "broken.toml"
    bad.write_text("[[relief]]\ncolor = 'nope.png'\n", encoding="utf-8")
    v._dropped.append(str(bad))  # as the drop callback does
    _frames(v)
    assert v.state.scene is before
    assert "broken.toml" in v.state.error and "depth" in v.state.error, v.state.error
    v.load(tmp / "missing.toml")
    assert v.state.scene is before and "missing.toml" in v.state.error
    # A good scene then loads, replacing it, and the error clears.
    courtyard = ROOT / "assets" / "courtyard" / "scene.toml"
    v._dropped.append(str(courtyard))
    _frames(v)
    assert v.state.scene is not before and v.state.error == ""
    assert v.state.scene_path == courtyard and len(v.renderer.last_warps) == 2


def minimised_window_waits(v: Viewer, tmp: Path) -> None:
    import viewer.app as app

    calls = {"frame": 0, "wait": 0, "size": 0}

    def size(_w: object) -> tuple[int, int]:
        calls["size"] += 1
        if calls["size"] > 5:
            v._quit = True
        return (0, 0)

    def wait(timeout: float) -> None:
        assert timeout >= 0.05  # sleeps in the event queue instead of spinning
        calls["wait"] += 1

    app.glfw.get_framebuffer_size = size
    app.glfw.wait_events_timeout = wait
    real = v.frame
    v.frame = lambda *a: (calls.__setitem__("frame", calls["frame"] + 1), real(*a))  # type: ignore[method-assign]
    assert v.run() == 0
    assert calls["frame"] == 0 and calls["wait"] >= 5, calls


def screenshot_is_the_window(v: Viewer, tmp: Path) -> None:
    v.state.settings.mode = "color"
    _frames(v)
    path = v.save_screenshot()
    assert path is not None and path.parent == tmp
    assert path.name.startswith("default-color-offset-"), path.name
    img = read_image(path).pixels
    assert img.shape == (240, 320, 3) and img.std() > 0.05
    assert str(path) in v.state.message
    np.testing.assert_allclose(img, v.read_screen())


CHECKS = {
    f.__name__: f
    for f in (failed_load_keeps_the_scene, minimised_window_waits, screenshot_is_the_window)
}

if __name__ == "__main__":
    check, tmp = CHECKS[sys.argv[1]], Path(sys.argv[2])
    args = Namespace(
        size=(320, 240),
        mode=None,
        method=None,
        eye=None,
        target=None,
        up=None,
        fov=None,
        hide_panel=False,
        no_vsync=True,
        screenshot_dir=tmp,
    )
    viewer = Viewer(DEFAULT_SCENE, args)
    try:
        check(viewer, tmp)
    finally:
        viewer.close()
    print("ok")
