"""Checks of the Viewer object on a real window, each run in a fresh process by
test_viewer.py: a GLX window must not share a process with the suite's EGL context.

Usage: python tests/viewer_checks.py CHECK TMPDIR   (exit 0 when the check holds)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from relief_core.imageio import read_image  # noqa: E402
from relief_core.tools.paths import DEFAULT_SCENE  # noqa: E402
from viewer.app import Viewer  # noqa: E402
from viewer.options import ViewerOptions  # noqa: E402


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


def a_dropped_model_is_baked_and_shown(v: Viewer, tmp: Path) -> None:
    """A model dropped on the window is baked (on the window's own context) and shown."""
    import os

    from relief_core.tools.textured import crate_and_ball

    os.environ["XDG_CACHE_HOME"] = str(tmp / "cache")
    _frames(v)
    v._dropped.append(str(crate_and_ball(tmp)))
    _frames(v, 3)
    assert v.state.error == "", v.state.error
    assert v.state.scene_path.name == "crate-and-ball.scene.toml"
    assert len(v.state.scene.objects) == 1 and len(v.state.scene.meshes) == 1
    assert len(v.renderer.last_warps) > 0
    shot = v.read_screen()
    assert (np.abs(shot - shot[0, 0]).max(axis=2) > 0.05).mean() > 0.2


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
    v.frame = lambda *a: (calls.__setitem__("frame", calls["frame"] + 1), real(*a))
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


def resize_storm(v: Viewer, tmp: Path) -> None:
    """Sixty sizes in quick succession, down to 1×1: every frame renders at the size the
    window has, and the GL objects the viewer holds do not pile up."""
    import glfw

    from relief_core.tools.soak import live_gl_objects

    rng = np.random.default_rng(7)
    sizes = [(int(w), int(h)) for w, h in rng.integers(1, 700, size=(60, 2))] + [(1, 1)]
    counts = []
    for storm in range(2):
        for w, h in [*sizes, (320, 240)]:
            glfw.set_window_size(v.window, w, h)
            glfw.poll_events()
            v.frame(1 / 60, float(storm))
            assert glfw.get_framebuffer_size(v.window) == (w, h)
        counts.append(live_gl_objects(v.ctx))
        shot = v.read_screen()
        assert shot.shape == (240, 320, 3) and np.isfinite(shot).all()
    assert counts[0] == counts[1], counts


def minimise_and_restore(v: Viewer, tmp: Path) -> None:
    """Iconify, wait, restore: the same picture as before, no error."""
    import glfw

    v.state.show_panel = False
    _frames(v, 3)
    before = v.read_screen()
    glfw.iconify_window(v.window)
    for _ in range(5):
        glfw.poll_events()
    glfw.restore_window(v.window)
    for _ in range(5):
        glfw.poll_events()
    _frames(v, 3)
    assert glfw.get_framebuffer_size(v.window) == (320, 240)
    np.testing.assert_allclose(v.read_screen(), before, atol=1.0 / 255)


def focus_loss_mid_drag(v: Viewer, tmp: Path) -> None:
    """A left-drag orbits; when the window loses focus mid-drag the drag ends — moving the
    mouse afterwards moves nothing — and a later click starts afresh."""
    import glfw

    v.state.show_panel = False  # the drag must not start over the panel
    _frames(v)
    w = v.window
    v._on_cursor(w, 200.0, 120.0)
    v._on_mouse_button(w, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    start = v.control.spec().eye.copy()
    v._on_cursor(w, 240.0, 130.0)
    moved = v.control.spec().eye.copy()
    assert np.linalg.norm(moved - start) > 1e-3  # the drag orbits
    v._on_focus(w, 0)
    v._on_cursor(w, 300.0, 160.0)
    _frames(v)
    assert np.allclose(v.control.spec().eye, moved)  # nothing sticks after focus loss
    v._on_focus(w, 1)
    v._on_mouse_button(w, glfw.MOUSE_BUTTON_LEFT, glfw.RELEASE, 0)  # a stray release
    v._on_cursor(w, 310.0, 170.0)
    assert np.allclose(v.control.spec().eye, moved)


def hidpi_scales_the_panel(v: Viewer, tmp: Path) -> None:
    """Xvfb's monitor is at scale 1; a monitor at 2 (as GLFW reports it) doubles the
    panel's fonts and sizes, and back at 1 they return to what they were."""
    import glfw
    from imgui_bundle import imgui

    _frames(v)
    style = imgui.get_style()
    assert v.ui_scale == 1.0 and style.font_scale_dpi == 1.0
    padding = tuple(style.window_padding)
    real = glfw.get_window_content_scale
    glfw.get_window_content_scale = lambda w: (2.0, 2.0)
    try:
        v._apply_ui_scale()
        _frames(v)
        assert v.ui_scale == 2.0 and style.font_scale_dpi == 2.0
        assert np.allclose(tuple(style.window_padding), [2 * p for p in padding])
    finally:
        glfw.get_window_content_scale = real
    v._apply_ui_scale()
    _frames(v)
    assert v.ui_scale == 1.0 and np.allclose(tuple(style.window_padding), padding)


def the_panel_fits_at_a_content_scale_of_2(v: Viewer, tmp: Path) -> None:
    """On a 192-dpi screen (test_viewer's hidpi display: GLFW reports a content scale of 2)
    the panel doubles with its fonts, and no item of it reaches past its content region —
    ImGui's own record of how far the items reached, clipped labels included. A panel
    kept at its 1× width would clip (checked too, so that the measure can fail)."""
    from viewer import panel

    _frames(v, 3)
    assert v.ui_scale == 2.0 and v.state.ui_scale == 2.0, v.ui_scale
    assert v.state.overflow <= 1.0, v.state.overflow
    v._want_screenshot = True  # (into tmp, to look at)
    _frames(v, 1)
    narrow = panel.PANEL_WIDTH
    panel.PANEL_WIDTH = narrow / 2  # (the 1× width, in 2× pixels)
    try:
        _frames(v, 2)
        assert v.state.overflow > 20.0, v.state.overflow
    finally:
        panel.PANEL_WIDTH = narrow
    _frames(v, 2)
    assert v.state.overflow <= 1.0


# The window a check needs, where not the default 320×240 (in screen coordinates).
SIZES = {"the_panel_fits_at_a_content_scale_of_2": (1280, 800)}


CHECKS = {
    f.__name__: f
    for f in (
        hidpi_scales_the_panel,
        failed_load_keeps_the_scene,
        a_dropped_model_is_baked_and_shown,
        minimised_window_waits,
        screenshot_is_the_window,
        resize_storm,
        minimise_and_restore,
        focus_loss_mid_drag,
        the_panel_fits_at_a_content_scale_of_2,
    )
}

if __name__ == "__main__":
    check, tmp = CHECKS[sys.argv[1]], Path(sys.argv[2])
    size = SIZES.get(sys.argv[1], (320, 240))
    options = ViewerOptions(size=size, vsync=False, screenshot_dir=tmp)
    viewer = Viewer(DEFAULT_SCENE, options)
    try:
        check(viewer, tmp)
    finally:
        viewer.close()
    print("ok")
