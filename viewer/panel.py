"""The ImGui panel: controls and read-outs over a ViewerState. No window here — the panel
only reads and writes the state and returns what the user asked for, so its logic runs
in tests with a bare ImGui context and injected input.

Modes and methods come from relief_core's lists: a new one appears here by itself.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from imgui_bundle import imgui, implot

from relief_core.render import (
    EYE_MODEL_HELP,
    EYE_MODELS,
    MODE_HELP,
    MODES,
    RenderSettings,
    registry,
)
from relief_core.scene import LIGHTMAP_SOURCES, Light, Scene
from viewer.options import REUSE_PIXELS

HELP = (
    "W/A/S/D/Q/E fly (Shift faster) · right-drag look · left-drag orbit · wheel zoom · "
    "middle-drag pan · F fly/orbit · R reset · Tab panel · F12 screenshot · Ctrl+Q quit"
)
PLOT_SECONDS = 5.0
# The panel's sizes at a content scale of 1 (``ViewerState.ui_scale`` multiplies them): its
# width, the frame-time plot's height, the method view's pictures.
PANEL_WIDTH = 400.0
PLOT_HEIGHT = 150.0
PICTURE_SIZE = (370.0, 220.0)
# However large the scale, the panel takes at most this share of the window's width.
PANEL_SHARE = 0.6


@dataclass
class Timings:
    """Frame-time breakdown over the last seconds, for the plot."""

    t: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    prewarp: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    upload: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    prepare: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    draw: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    frame: deque[float] = field(default_factory=lambda: deque(maxlen=2000))

    def add(
        self, now: float, prewarp: float, upload: float, prepare: float, draw: float, frame: float
    ) -> None:
        series = (self.t, self.prewarp, self.upload, self.prepare, self.draw, self.frame)
        for q, v in zip(series, (now, prewarp, upload, prepare, draw, frame), strict=True):
            q.append(v)
        while self.t and self.t[0] < now - PLOT_SECONDS:
            for q in series:
                q.popleft()


@dataclass
class ViewerState:
    scene: Scene
    scene_path: Path
    settings: RenderSettings = field(default_factory=RenderSettings)
    light: Light | None = None
    light_azimuth: float = 0.0  # degrees, for the sliders
    light_elevation: float = 45.0
    camera_mode: str = "orbit"
    show_panel: bool = True
    vsync: bool = True
    fps: float = 0.0
    timings: Timings = field(default_factory=Timings)
    message: str = ""  # the last thing done (a screenshot written, a scene loaded)
    error: str = ""  # the last thing that failed
    bundled: list[Path] = field(default_factory=list)
    path_input: str = ""
    method_view: bool = False
    method_view_relief: int = 0
    samples: int = 1  # multisampling of the scene (1: none)
    lightmap_ms: float = 0.0  # the last light-map rebuild
    ui_scale: float = 1.0  # the monitor's content scale the panel is drawn at (app.ui_scale)
    # How far the widest item of the last frame's panel reached past its content region
    # (pixels; 0: nothing clipped), from ImGui's own record of the items' extent.
    overflow: float = 0.0
    kept: tuple[int, int] = (0, 0)  # last frame: faces drawn from a kept warp, faces drawn
    meshed: int = 0  # last frame: object reliefs drawn as height-field meshes (relief_mesh)
    rects: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)

    def set_light(self, light: Light) -> None:
        self.light = light
        d = light.direction
        self.light_azimuth = math.degrees(math.atan2(d[1], d[0]))
        self.light_elevation = math.degrees(math.asin(np.clip(d[2], -1, 1)))

    def light_from_sliders(self) -> None:
        assert self.light is not None
        az, el = math.radians(self.light_azimuth), math.radians(self.light_elevation)
        self.light.direction = np.array(
            [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
        )


@dataclass
class Actions:
    load: Path | None = None
    screenshot: bool = False
    reset_camera: bool = False
    toggle_camera_mode: bool = False
    vsync_changed: bool = False


def _remember(state: ViewerState, name: str) -> None:
    lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
    state.rects[name] = (lo.x, lo.y, hi.x, hi.y)


def draw_panel(
    state: ViewerState, method_images: list[tuple[str, object, tuple[int, int]]] | None = None
) -> Actions:
    """Build the panel for this frame (between imgui.new_frame and imgui.render)."""
    act = Actions()
    if not state.show_panel:
        return act
    imgui.set_next_window_pos((8, 8), imgui.Cond_.always)
    display = imgui.get_io().display_size
    height = max(display.y - 16, 100)
    width = min(PANEL_WIDTH * state.ui_scale, max(PANEL_SHARE * display.x, 100.0))
    imgui.set_next_window_size_constraints((width, 0), (width, height))  # scrolls when too tall
    imgui.begin("relief", flags=imgui.WindowFlags_.no_move | imgui.WindowFlags_.always_auto_resize)
    _remember(state, "window")
    imgui.text(f"{state.fps:5.1f} fps   {state.scene_path.name}")
    s = state.settings
    s.mode = _radio_group(state, "Shading mode", "mode", MODES, MODE_HELP, s.mode)
    _draw_shading_controls(state)
    s.method = _radio_group(
        state, "Method", "method", registry.names(), registry.method_help(), s.method
    )
    _draw_method_controls(state)
    _draw_relief_controls(state)
    _draw_light_controls(state)
    _draw_timings(state)
    act = _draw_scene_controls(state, act)
    if imgui.collapsing_header("See the method"):
        state.method_view = True
        _draw_method_view(state, method_images or [])
    else:
        state.method_view = False
    imgui.separator()
    imgui.text_wrapped(HELP)
    # How far the items reached (ImGui's record of their extent, clipped labels included)
    # against the room the panel gives them.
    window = imgui.internal.get_current_window()
    state.overflow = max(0.0, window.dc.cursor_max_pos.x - window.work_rect.max.x)
    imgui.end()
    return act


def _draw_method_controls(state: ViewerState) -> None:
    """The sliders the method says it has (Method.controls), over its settings."""
    s = state.settings
    for c in registry.method_class(s.method).controls:
        _, value = imgui.slider_int(c.label, getattr(s, c.setting), c.low, c.high)
        setattr(s, c.setting, value)
        _remember(state, c.setting)
        if c.tip and imgui.is_item_hovered():
            imgui.set_tooltip(c.tip)


def _radio_group(
    state: ViewerState,
    title: str,
    key: str,
    options: tuple[str, ...],
    help_text: dict[str, str],
    current: str,
) -> str:
    """Radio buttons with tooltips, three to a line; returns the choice."""
    if title:
        imgui.separator_text(title)
    for k, m in enumerate(options):
        if imgui.radio_button(m, current == m):
            current = m
        _remember(state, f"{key}:{m}")
        if imgui.is_item_hovered():
            imgui.set_tooltip(help_text[m])
        if k % 3 != 2 and k != len(options) - 1:
            imgui.same_line()
    return current


LIGHTMAP_HELP = {
    "light": "from the scene's light: rebuilt as the light moves",
    "environment": "convolved from the environment cube map (irradiance and a Phong lobe)",
}


def _draw_shading_controls(state: ViewerState) -> None:
    """The lit modes' own settings, shown only for the mode that reads them."""
    s = state.settings
    if s.mode in ("normal", "reflection", "lightmap"):
        s.eye_model = _radio_group(
            state, "Eye vector", "eye", EYE_MODELS, EYE_MODEL_HELP, s.eye_model
        )
    if s.mode == "normal":
        _, s.shininess = imgui.slider_float("shininess", s.shininess, 1.0, 256.0, "%.0f")
        _, s.specular = imgui.slider_float("highlight", s.specular, 0.0, 1.0)
    if s.mode == "reflection":
        _, s.reflect_mix = imgui.slider_float("reflection mix", s.reflect_mix, 0.0, 1.0)
        _remember(state, "reflect_mix")
        imgui.text(f"environment: {state.scene.environment_name}")
    if s.mode == "lightmap":
        spec = state.scene.lightmap
        source = s.lightmap_source or spec.source
        s.lightmap_source = _radio_group(
            state, "Light map", "lightmap", LIGHTMAP_SOURCES, LIGHTMAP_HELP, source
        )
        exponent = spec.exponent if s.lightmap_exponent is None else s.lightmap_exponent
        changed, exponent = imgui.slider_float(
            "lobe exponent", exponent, 1.0, 1000.0, "%.0f", imgui.SliderFlags_.logarithmic
        )
        if changed:
            s.lightmap_exponent = exponent
        imgui.text(f"light map: {spec.size}² faces, last built in {state.lightmap_ms:.1f} ms")


def _draw_object_controls(state: ViewerState) -> None:
    """What an object's faces do beyond the paper's warp, each to be turned off for
    comparison."""
    s = state.settings
    _, s.sheet_contours = imgui.checkbox("objects' contours by each pixel's ray", s.sheet_contours)
    if imgui.is_item_hovered():
        imgui.set_tooltip("a contour pixel's ray decides against the face's surface (sub-texel)")
    _, s.step_brims = imgui.checkbox("objects' sheets end half a texel out at steps", s.step_brims)
    if imgui.is_item_hovered():
        imgui.set_tooltip(
            "where a sheet steps over a deeper one, its half-texel brim is written "
            "into the offset map, for the contour rays to end it (step_brims.py)"
        )
    _, s.face_meshes = imgui.checkbox("objects: meshes where no plane holds a face", s.face_meshes)
    if imgui.is_item_hovered():
        imgui.set_tooltip(
            "with the eye inside an object's box, or a face's warp plane much nearer the eye "
            "than its samples, draw the face as its height field's mesh (off: pre-warp it)"
        )
    if state.meshed and s.face_meshes:
        imgui.text_wrapped(
            f"{state.meshed} object relief(s) drawn as height-field meshes, not pre-warped: "
            "the eye is inside their box, or too near their warp planes"
        )
    _, s.rescue = imgui.checkbox("objects: rescue what pass 1 loses", s.rescue)


def _draw_relief_controls(state: ViewerState) -> None:
    s = state.settings
    imgui.separator_text("Relief")
    _, s.depth_scale = imgui.slider_float("depth scale", s.depth_scale, 0.0, 2.0)
    # Checked: each face's own rule — a [[relief]] joins every neighbour, an object's
    # faces join by slope (join_slope); unchecked: one |Δd| for all, from the slider.
    own = s.join_threshold is None
    changed, own = imgui.checkbox("scene's joining rule", own)
    if imgui.is_item_hovered():
        imgui.set_tooltip("reliefs join every neighbour, objects' faces by slope (join_slope)")
    if changed:
        s.join_threshold = None if own else 0.05
    if s.join_threshold is not None:
        _, s.join_threshold = imgui.slider_float(
            "discontinuity |Δd|", s.join_threshold, 0.0, 1.0, "%.3f", imgui.SliderFlags_.logarithmic
        )
    _, s.view_limited = imgui.checkbox("pre-warp only what the view sees", s.view_limited)
    _draw_object_controls(state)
    culling = "skip objects nearer surface hides"
    _, s.occlusion_culling = imgui.checkbox(culling, s.occlusion_culling)
    if imgui.is_item_hovered():
        imgui.set_tooltip("occlusion queries of each object's box between batches, nearest first")
    reuse = s.reuse_pixels is not None
    changed, reuse = imgui.checkbox("reuse warps across frames", reuse)
    if imgui.is_item_hovered():
        imgui.set_tooltip(
            "keep a face's offset map while it is drawn less than this many pixels off"
        )
    if changed:
        s.reuse_pixels = REUSE_PIXELS if reuse else None
    if s.reuse_pixels is not None:
        _, s.reuse_pixels = imgui.slider_float("reuse within (pixels)", s.reuse_pixels, 0.0, 2.0)
        imgui.text(f"kept {state.kept[0]} of {state.kept[1]} face(s) last frame")
    _, s.lod = imgui.checkbox("level of detail (coarser far away)", s.lod)
    if imgui.is_item_hovered():
        imgui.set_tooltip(
            "pre-warp an object (all its faces) or a relief quad small on screen from a "
            "coarser level of its reliefs"
        )
    if s.lod:
        _, s.lod_texels_per_pixel = imgui.slider_float(
            "texels a pixel kept",
            s.lod_texels_per_pixel,
            0.25,
            8.0,
            "%.2f",
            imgui.SliderFlags_.logarithmic,
        )
    _, s.adaptive_grid = imgui.checkbox("adaptive grid (finer close up)", s.adaptive_grid)
    if imgui.radio_button("exact float", not s.depth_tables):
        s.depth_tables = False
    imgui.same_line()
    if imgui.radio_button("quantised-depth tables", s.depth_tables):
        s.depth_tables = True
    _, s.mipmaps = imgui.checkbox("mip-maps (filtered reads)", s.mipmaps)
    _, s.span_rule = imgui.checkbox("folds by coordinate span (old rule)", s.span_rule)
    samples = tuple(sorted({1, 2, 4, 8, state.samples}))  # (and what --samples asked for)
    changed, pick = imgui.combo(
        "multisampling",
        samples.index(state.samples),
        [f"{n}x" if n > 1 else "off" for n in samples],
    )
    if changed:
        state.samples = samples[pick]
    # One checkbox per relief quad and per object (its faces and their layers), in the
    # renderer's order: the quads, then each object's faces and layers.
    groups = [(r.name, [i]) for i, r in enumerate(state.scene.reliefs)]
    start = len(state.scene.reliefs)
    for o in state.scene.objects:
        count = len(o.faces) + len(o.layers)
        groups.append((o.name, list(range(start, start + count))))
        start += count
    for g, (name, indices) in enumerate(groups):
        shown = not set(indices) <= s.hidden
        changed, shown = imgui.checkbox(f"{name}##show{g}", shown)
        if changed:
            s.hidden = (s.hidden - set(indices)) if shown else (s.hidden | set(indices))
        if g % 3 != 2 and g != len(groups) - 1:
            imgui.same_line()


def _draw_light_controls(state: ViewerState) -> None:
    imgui.separator_text("Light")
    c1, state.light_azimuth = imgui.slider_float("azimuth", state.light_azimuth, -180.0, 180.0)
    c2, state.light_elevation = imgui.slider_float("elevation", state.light_elevation, -10.0, 90.0)
    if (c1 or c2) and state.light is not None:
        state.light_from_sliders()


def _draw_timings(state: ViewerState) -> None:
    imgui.separator_text("Frame time (ms)")
    tm = state.timings
    if tm.t and implot.begin_plot("##times", (-1, PLOT_HEIGHT * state.ui_scale)):
        t = np.array(tm.t) - tm.t[-1]
        implot.setup_axes("s", "ms", implot.AxisFlags_.no_label, implot.AxisFlags_.auto_fit)
        implot.setup_axis_limits(implot.ImAxis_.x1, -PLOT_SECONDS, 0.0, imgui.Cond_.always)
        # The legend below the plot, in rows: inside, five entries hid the curves.
        outside = implot.LegendFlags_.outside | implot.LegendFlags_.horizontal
        implot.setup_legend(implot.Location_.south, outside)
        pre = np.array(tm.prewarp)
        up = pre + np.array(tm.upload)
        prep = up + np.array(tm.prepare)
        dr = prep + np.array(tm.draw)
        implot.plot_shaded("draw", t, dr, prep)
        implot.plot_shaded("prepare", t, prep, up)
        implot.plot_shaded("upload", t, up, pre)
        implot.plot_shaded("CPU", t, pre, np.zeros_like(pre))
        implot.plot_line("frame", t, np.array(tm.frame))
        implot.end_plot()
    if tm.t:
        # CPU: the faces' views and their pre-warp; prepare: the light map, first builds.
        imgui.text(f"CPU {tm.prewarp[-1]:.2f}  upload {tm.upload[-1]:.2f}  ")
        imgui.text(
            f"prepare {tm.prepare[-1]:.2f}  draw {tm.draw[-1]:.2f}  frame {tm.frame[-1]:.1f}"
        )
        if imgui.is_item_hovered():
            imgui.set_tooltip("CPU: the faces' views, pre-warp; prepare: light map, first builds")


def _draw_scene_controls(state: ViewerState, act: Actions) -> Actions:
    imgui.separator_text("Scene and view")
    if imgui.button("Reset camera (R)"):
        act.reset_camera = True
    imgui.same_line()
    if imgui.button(f"{'Fly' if state.camera_mode == 'orbit' else 'Orbit'} (F)"):
        act.toggle_camera_mode = True
    imgui.same_line()
    changed, state.vsync = imgui.checkbox("vsync", state.vsync)
    act.vsync_changed = changed
    if imgui.button("Screenshot (F12)"):
        act.screenshot = True
    _remember(state, "screenshot")
    for p in state.bundled:
        if imgui.selectable(f"{p.parent.name}/{p.name}", p.resolve() == state.scene_path.resolve())[
            0
        ]:
            act.load = p
    _, state.path_input = imgui.input_text("##path", state.path_input)
    imgui.same_line()
    if imgui.button("Load") and state.path_input.strip():
        act.load = Path(state.path_input.strip()).expanduser()
    if state.message:
        imgui.text_wrapped(state.message)
    if state.error:
        imgui.push_style_color(imgui.Col_.text, (1.0, 0.45, 0.4, 1.0))
        imgui.text_wrapped(state.error)
        imgui.pop_style_color()
    return act


def _draw_method_view(
    state: ViewerState, images: list[tuple[str, object, tuple[int, int]]]
) -> None:
    names = [r.name for r in state.scene.all_reliefs()]
    state.method_view_relief = min(state.method_view_relief, len(names) - 1)
    _, state.method_view_relief = imgui.combo("relief", state.method_view_relief, names)
    if not images:
        imgui.text_wrapped("This relief is not pre-warped in this view (culled or hidden).")
    for label, ref, (w, h) in images:
        imgui.text(label)
        pw, ph = (v * state.ui_scale for v in PICTURE_SIZE)
        scale = min(pw / max(w, 1), ph / max(h, 1))
        imgui.image(ref, (w * scale, h * scale))
