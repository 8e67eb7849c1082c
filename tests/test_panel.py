"""The panel's logic without a window: a bare ImGui context, injected mouse input."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from imgui_bundle import imgui, implot

from relief_core.render import MODES, registry
from relief_core.scene_file import load_scene
from relief_core.tools.paths import DEFAULT_SCENE
from viewer.panel import Actions, ViewerState, draw_panel


@pytest.fixture
def ui() -> Iterator[None]:
    imgui.create_context()
    implot.create_context()
    io = imgui.get_io()
    io.set_ini_filename(None)
    io.display_size = (1280, 800)
    io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
    yield
    implot.destroy_context()
    imgui.destroy_context()


def frame(state: ViewerState) -> Actions:
    imgui.get_io().delta_time = 1 / 60
    imgui.new_frame()
    act = draw_panel(state)
    imgui.render()
    for tex in imgui.get_draw_data().textures:  # stand in for a renderer
        tex.set_tex_id(1)
        tex.set_status(imgui.ImTextureStatus.ok)
    return act


def click(state: ViewerState, name: str) -> Actions:
    x0, y0, x1, y1 = state.rects[name]
    io = imgui.get_io()
    io.add_mouse_pos_event((x0 + x1) / 2, (y0 + y1) / 2)
    frame(state)
    io.add_mouse_button_event(0, True)
    act = frame(state)
    io.add_mouse_button_event(0, False)
    act2 = frame(state)
    return Actions(screenshot=act.screenshot or act2.screenshot, load=act.load or act2.load)


def make_state() -> ViewerState:
    scene = load_scene(DEFAULT_SCENE)
    from relief_core.camera import default_light

    st = ViewerState(scene=scene, scene_path=DEFAULT_SCENE, bundled=[DEFAULT_SCENE])
    st.set_light(default_light(scene))
    return st


def test_every_mode_and_method_is_offered_and_clicking_selects_it(ui) -> None:
    st = make_state()
    for _ in range(2):
        frame(st)
    for m in MODES:
        assert f"mode:{m}" in st.rects
    for m in registry.names():
        assert f"method:{m}" in st.rects
    click(st, "mode:color")
    assert st.settings.mode == "color"
    click(st, "mode:gouraud")
    assert st.settings.mode == "gouraud"
    click(st, "method:software")
    assert st.settings.method == "software"


def test_screenshot_button_and_mouse_over_panel_is_captured(ui) -> None:
    st = make_state()
    for _ in range(2):
        frame(st)
    assert click(st, "screenshot").screenshot
    x0, y0, x1, _y1 = st.rects["window"]
    io = imgui.get_io()
    io.add_mouse_pos_event((x0 + x1) / 2, y0 + 30)
    frame(st)
    assert io.want_capture_mouse  # so the camera ignores it
    io.add_mouse_pos_event(1000, 700)
    frame(st)
    assert not io.want_capture_mouse


def test_hidden_panel_draws_nothing_and_errors_are_shown(ui) -> None:
    st = make_state()
    st.show_panel = False
    frame(st)
    assert imgui.get_draw_data().total_vtx_count == 0
    st.show_panel = True
    st.error = "broken.toml: relief[0].depth: missing"
    frame(st)
    frame(st)
    assert imgui.get_draw_data().total_vtx_count > 0


def test_light_sliders_round_trip(ui) -> None:
    import numpy as np

    st = make_state()
    d0 = st.light.direction.copy()
    st.light_from_sliders()
    assert np.allclose(st.light.direction, d0, atol=1e-9)


def test_lit_modes_show_their_own_controls(ui) -> None:
    st = make_state()
    for _ in range(2):
        frame(st)
    assert "eye:constant" not in st.rects  # gouraud has no eye vector to choose
    click(st, "mode:reflection")
    st.rects.clear()
    frame(st)
    assert st.settings.mode == "reflection" and "reflect_mix" in st.rects
    click(st, "eye:constant")
    assert st.settings.eye_model == "constant"
    click(st, "mode:lightmap")
    st.rects.clear()
    frame(st)
    assert "reflect_mix" not in st.rects
    click(st, "lightmap:environment")
    assert st.settings.lightmap_source == "environment"


def test_peers_show_their_step_count(ui) -> None:
    st = make_state()
    for _ in range(2):
        frame(st)
    assert "march_steps" not in st.rects
    click(st, "method:pom")
    st.rects.clear()
    frame(st)
    assert st.settings.method == "pom" and "march_steps" in st.rects


def test_ui_scale_follows_the_monitor_not_the_framebuffer() -> None:
    """At 96 dpi 1; a 2× monitor on X11 or Windows (window size = framebuffer size) 2; on
    macOS's Retina (the framebuffer twice the window, content scale 2) 1, the framebuffer
    scale doing the rest; clamped to [0.5, 4]."""
    from viewer.app import ui_scale

    assert ui_scale((1.0, 1.0), (800, 600), (800, 600)) == 1.0
    assert ui_scale((2.0, 2.0), (800, 600), (800, 600)) == 2.0
    assert ui_scale((2.0, 2.0), (800, 600), (1600, 1200)) == 1.0
    assert ui_scale((1.5, 1.5), (800, 600), (800, 600)) == 1.5
    assert ui_scale((9.0, 9.0), (800, 600), (800, 600)) == 4.0
    assert ui_scale((1.0, 1.0), (0, 0), (0, 0)) == 1.0  # minimised
