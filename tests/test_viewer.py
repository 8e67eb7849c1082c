"""The Viewer object in this process, on a real window under Xvfb: scene loading from the
panel or a dropped file, and a minimised (0×0) window."""

from __future__ import annotations

import os
from argparse import Namespace
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from viewer.cli import DEFAULT_SCENE

pytestmark = pytest.mark.window


@pytest.fixture
def viewer(display: str, tmp_path: Path) -> Iterator[object]:  # type: ignore[no-untyped-def]
    os.environ["DISPLAY"] = display
    os.environ.pop("WAYLAND_DISPLAY", None)
    from viewer.app import Viewer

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
        screenshot_dir=tmp_path,
    )
    v = Viewer(DEFAULT_SCENE, args)
    yield v
    v.close()


def _frames(v, n: int = 2) -> None:  # type: ignore[no-untyped-def]
    for i in range(n):
        v.frame(1 / 60, float(i))


def test_failed_load_keeps_the_scene_and_says_why(viewer, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    v = viewer
    _frames(v)
    before = v.state.scene
    bad = tmp_path / "broken.toml"
    bad.write_text("[[relief]]\ncolor = 'nope.png'\n", encoding="utf-8")
    v._dropped.append(str(bad))  # as the drop callback does
    _frames(v)
    assert v.state.scene is before
    assert "broken.toml" in v.state.error and "depth" in v.state.error
    v.load(tmp_path / "missing.toml")
    assert v.state.scene is before and "missing.toml" in v.state.error
    # A good scene then loads, replacing it, and the error clears.
    v._dropped.append(str(DEFAULT_SCENE))
    _frames(v)
    assert v.state.scene is not before and v.state.error == ""
    assert len(v.renderer.last_warps) == 2


def test_minimised_window_neither_renders_nor_spins(viewer, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import viewer.app as app

    v = viewer
    calls = {"frame": 0, "wait": 0, "size": 0}
    real_frame = v.frame

    def size(_w):  # type: ignore[no-untyped-def]
        calls["size"] += 1
        if calls["size"] > 5:
            v._quit = True
        return (0, 0)

    def wait(timeout):  # type: ignore[no-untyped-def]
        assert timeout >= 0.05  # sleeps in the event queue instead of spinning
        calls["wait"] += 1

    monkeypatch.setattr(app.glfw, "get_framebuffer_size", size)
    monkeypatch.setattr(app.glfw, "wait_events_timeout", wait)
    monkeypatch.setattr(
        v, "frame", lambda *a: (calls.__setitem__("frame", calls["frame"] + 1), real_frame(*a))
    )
    assert v.run() == 0
    assert calls["frame"] == 0 and calls["wait"] >= 5


def test_screenshot_is_the_window_and_named_after_what_it_shows(viewer, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from relief_core.imageio import read_image

    v = viewer
    v.state.settings.mode = "color"
    _frames(v)
    path = v.save_screenshot()
    assert path is not None and path.parent == tmp_path
    assert path.name.startswith("default-color-offset-")
    img = read_image(path).pixels
    assert img.shape == (240, 320, 3) and img.std() > 0.05
    assert str(path) in v.state.message
    np.testing.assert_allclose(img, v.read_screen())
