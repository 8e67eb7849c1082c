"""The desktop viewer: a GLFW window, input, the loop. Thin: relief_core draws.

One frame: poll input → move the camera → build the panel → draw the scene with the
shared Renderer into the window's framebuffer → draw the panel → (screenshot) → swap.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from datetime import datetime
from pathlib import Path
from typing import Any

# imgui_bundle first: it points pyGLFW at its own GLFW library (else two copies can load).
from imgui_bundle import imgui, implot  # isort: skip
import glfw  # isort: skip
import moderngl
import numpy as np

from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.model_scene import is_model, model_scene
from relief_core.render import Renderer, RenderSettings
from relief_core.render.method_view import MethodView
from relief_core.scene import CameraSpec, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from viewer.cli.outputs import FIRST_FRAME_NOTICE, slow_first_frame
from viewer.controls import CameraControl, Keys
from viewer.imgui_renderer import ImGuiRenderer
from viewer.options import REUSE_PIXELS, ViewerOptions
from viewer.panel import ViewerState, draw_panel

_IMGUI_KEYS = {
    glfw.KEY_TAB: imgui.Key.tab,
    glfw.KEY_LEFT: imgui.Key.left_arrow,
    glfw.KEY_RIGHT: imgui.Key.right_arrow,
    glfw.KEY_UP: imgui.Key.up_arrow,
    glfw.KEY_DOWN: imgui.Key.down_arrow,
    glfw.KEY_HOME: imgui.Key.home,
    glfw.KEY_END: imgui.Key.end,
    glfw.KEY_DELETE: imgui.Key.delete,
    glfw.KEY_BACKSPACE: imgui.Key.backspace,
    glfw.KEY_ENTER: imgui.Key.enter,
    glfw.KEY_ESCAPE: imgui.Key.escape,
    glfw.KEY_A: imgui.Key.a,
    glfw.KEY_C: imgui.Key.c,
    glfw.KEY_V: imgui.Key.v,
    glfw.KEY_X: imgui.Key.x,
    glfw.KEY_Z: imgui.Key.z,
    glfw.KEY_LEFT_CONTROL: imgui.Key.left_ctrl,
    glfw.KEY_RIGHT_CONTROL: imgui.Key.right_ctrl,
    glfw.KEY_LEFT_SHIFT: imgui.Key.left_shift,
    glfw.KEY_RIGHT_SHIFT: imgui.Key.right_shift,
}


# The mode the window opens in: per-pixel lighting from the normal maps shows the bundled
# scene's relief best (the bricks' bevels, the objects' highlights); `relief render` keeps
# docs/design.md's gouraud.
START_MODE = "normal"


class NoDisplayError(RuntimeError):
    pass


def ui_scale(
    content_scale: tuple[float, float],
    window_size: tuple[int, int],
    framebuffer_size: tuple[int, int],
) -> float:
    """How much larger than at 96 dpi the panel is drawn, in window coordinates: the
    monitor's content scale, less what the framebuffer already scales (macOS: window
    coordinates are points, the framebuffer has the pixels, and ImGui's
    display_framebuffer_scale covers it)."""
    content = max(float(content_scale[0]), float(content_scale[1]), 1e-3)
    ratio = framebuffer_size[0] / window_size[0] if window_size[0] > 0 else 1.0
    return max(0.5, min(4.0, content / max(ratio, 1e-3)))


class Viewer:
    def __init__(self, scene_path: Path, options: ViewerOptions | None = None) -> None:
        self.options = options = options or ViewerOptions()
        self._glfw_error = ""
        glfw.set_error_callback(self._on_glfw_error)
        if not glfw.init():
            raise NoDisplayError(self._glfw_error or "GLFW could not start")
        width, height = options.size
        for hint, value in (
            (glfw.CONTEXT_VERSION_MAJOR, 3),
            (glfw.CONTEXT_VERSION_MINOR, 3),
            (glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE),
            (glfw.OPENGL_FORWARD_COMPAT, True),
            (glfw.RESIZABLE, True),
            (glfw.DEPTH_BITS, 24),
            # HiDPI: the window grows with the monitor's content scale (Windows, X11/Wayland);
            # on macOS the framebuffer has the extra pixels instead.
            (glfw.SCALE_TO_MONITOR, True),
        ):
            glfw.window_hint(hint, value)
        self.window = glfw.create_window(width, height, "relief viewer", None, None)
        if not self.window:
            glfw.terminate()
            raise NoDisplayError(self._glfw_error or "no window could be opened")
        glfw.make_context_current(self.window)
        self.ctx = moderngl.create_context()
        # One object for the window's framebuffer; its viewport is set wherever it is bound.
        self.screen = self.ctx.detect_framebuffer()
        imgui.create_context()
        implot.create_context()
        io = imgui.get_io()
        io.set_ini_filename(None)
        self.ui_scale = 1.0  # the panel's scale, fonts and sizes (follows the monitor)
        self._apply_ui_scale()
        self.gui = ImGuiRenderer(self.ctx)
        self.renderer = Renderer(self.ctx)
        self.method_view = MethodView(self.ctx)
        self.state: ViewerState
        self.control: CameraControl
        scene = load_scene(scene_path)
        self._install(scene, scene_path)
        s = self.state.settings
        s.mode = options.mode or s.mode
        s.method = options.method or s.method
        for key, value in options.settings.items():
            setattr(s, key, value)
        self.state.show_panel = options.show_panel
        self.state.vsync = options.vsync
        glfw.swap_interval(1 if self.state.vsync else 0)
        self.screenshot_dir = options.screenshot_dir
        self._drag: dict[int, tuple[float, float]] = {}
        self._cursor = (0.0, 0.0)
        self._want_screenshot = False
        self._dropped: list[str] = []
        self._msaa: tuple[Any, ...] | None = None  # (size and samples, fbo, colour, depth)
        self.state.samples = options.samples
        self._quit = False
        self._install_callbacks()

    def _apply_ui_scale(self) -> None:
        """Scale the panel to the monitor's content scale: fonts at that size (ImGui
        rasterises them at the framebuffer's density on its own) and every size with them."""
        scale = ui_scale(
            glfw.get_window_content_scale(self.window),
            glfw.get_window_size(self.window),
            glfw.get_framebuffer_size(self.window),
        )
        if scale != self.ui_scale:
            style = imgui.get_style()
            style.font_scale_dpi = scale
            style.scale_all_sizes(scale / self.ui_scale)
            self.ui_scale = scale
        if hasattr(self, "state"):
            self.state.ui_scale = self.ui_scale

    def _on_glfw_error(self, code: int, message: bytes | str) -> None:
        self._glfw_error = message.decode() if isinstance(message, bytes) else str(message)

    # --- scenes ----------------------------------------------------------------------------

    def _install(self, scene: Scene, path: Path) -> None:
        """Make `scene` current (only called once it loaded completely)."""
        old = getattr(self, "state", None)
        self.renderer.set_scene(scene)
        spec = default_camera_spec(scene)
        a = self.options
        if old is None and a.camera_given():
            spec = CameraSpec(
                eye=a.eye if a.eye is not None else spec.eye,
                target=a.target if a.target is not None else spec.target,
                up=a.up if a.up is not None else spec.up,
                fov=a.fov if a.fov is not None else spec.fov,
            )
        lo, hi = scene.bounds()
        self.control = CameraControl(home=spec, scene_radius=float(np.linalg.norm(hi - lo)) / 2)
        state = ViewerState(
            scene=scene,
            scene_path=path,
            settings=old.settings
            if old
            else RenderSettings(mode=START_MODE, reuse_pixels=REUSE_PIXELS),
            bundled=paths.bundled_scene_files(),
        )
        state.settings.hidden = set()
        state.set_light(default_light(scene))
        if old is not None:
            state.show_panel, state.vsync, state.message = (
                old.show_panel,
                old.vsync,
                f"loaded {path}",
            )
        state.ui_scale = self.ui_scale
        self.state = state

    def load(self, path: Path) -> None:
        """Load a scene, or bake a model (cached, with the default options) and show it; on
        failure keep the current one and say why in the panel."""
        try:
            if is_model(path):  # baked on the window's own context: no second one
                path = model_scene(path, ctx=self.ctx)
            scene = load_scene(path)
        except InputError as e:
            self.state.error = str(e)
            return
        except Exception as e:  # a broken file must not take the viewer down
            self.state.error = f"{path}: {e}"
            return
        self._install(scene, path)
        self.state.error = ""

    # --- input -----------------------------------------------------------------------------

    def _install_callbacks(self) -> None:
        w = self.window
        glfw.set_key_callback(w, self._on_key)
        glfw.set_window_content_scale_callback(w, lambda *_: self._apply_ui_scale())
        glfw.set_char_callback(w, lambda _w, c: imgui.get_io().add_input_character(c))
        glfw.set_mouse_button_callback(w, self._on_mouse_button)
        glfw.set_cursor_pos_callback(w, self._on_cursor)
        glfw.set_scroll_callback(w, self._on_scroll)
        glfw.set_window_focus_callback(w, self._on_focus)
        glfw.set_drop_callback(w, lambda _w, paths: self._dropped.extend(paths))

    def _on_key(self, _w: Any, key: int, _scancode: int, action: int, mods: int) -> None:
        io = imgui.get_io()
        down = action != glfw.RELEASE
        if key in _IMGUI_KEYS:
            io.add_key_event(_IMGUI_KEYS[key], down)
        io.add_key_event(imgui.Key.mod_ctrl, bool(mods & glfw.MOD_CONTROL))
        io.add_key_event(imgui.Key.mod_shift, bool(mods & glfw.MOD_SHIFT))
        if action != glfw.PRESS:
            return
        if key == glfw.KEY_Q and mods & glfw.MOD_CONTROL:
            self._quit = True
        elif key == glfw.KEY_F12:
            self._want_screenshot = True
        elif io.want_capture_keyboard:
            return
        elif key == glfw.KEY_R:
            self.control.reset()
        elif key == glfw.KEY_F:
            self.control.toggle_mode()
        elif key == glfw.KEY_TAB:
            self.state.show_panel = not self.state.show_panel

    def _on_mouse_button(self, _w: Any, button: int, action: int, _mods: int) -> None:
        io = imgui.get_io()
        if 0 <= button < 3:
            io.add_mouse_button_event(button, action == glfw.PRESS)
        if action == glfw.PRESS and not io.want_capture_mouse:
            self._drag[button] = self._cursor
        elif action == glfw.RELEASE:
            self._drag.pop(button, None)

    def _on_cursor(self, _w: Any, x: float, y: float) -> None:
        imgui.get_io().add_mouse_pos_event(x, y)
        dx, dy = x - self._cursor[0], y - self._cursor[1]
        self._cursor = (x, y)
        c = self.control
        if glfw.MOUSE_BUTTON_RIGHT in self._drag:
            c.look(dx, dy)
        elif glfw.MOUSE_BUTTON_LEFT in self._drag and c.mode == "orbit":
            c.orbit(dx, dy)
        elif glfw.MOUSE_BUTTON_LEFT in self._drag:
            c.look(dx, dy)  # in fly mode a left-drag looks around too
        elif glfw.MOUSE_BUTTON_MIDDLE in self._drag:
            c.pan(dx, dy, glfw.get_window_size(self.window)[1])

    def _on_scroll(self, _w: Any, xoff: float, yoff: float) -> None:
        io = imgui.get_io()
        io.add_mouse_wheel_event(xoff, yoff)
        if not io.want_capture_mouse:
            self.control.zoom(yoff)

    def _on_focus(self, _w: Any, focused: int) -> None:
        imgui.get_io().add_focus_event(bool(focused))
        if not focused:
            self._drag.clear()  # a drag that lost its window must not stick

    def _held_keys(self) -> Keys:
        if imgui.get_io().want_capture_keyboard:
            return Keys()
        k = lambda key: glfw.get_key(self.window, key) == glfw.PRESS  # noqa: E731
        return Keys(
            forward=k(glfw.KEY_W),
            back=k(glfw.KEY_S),
            left=k(glfw.KEY_A),
            right=k(glfw.KEY_D),
            down=k(glfw.KEY_Q),
            up=k(glfw.KEY_E),
            fast=k(glfw.KEY_LEFT_SHIFT) or k(glfw.KEY_RIGHT_SHIFT),
        )

    # --- the loop --------------------------------------------------------------------------

    def run(self, frames: int | None = None, screenshot: Path | None = None) -> int:
        self._show_notice(f"Preparing the first frame. It {FIRST_FRAME_NOTICE}.")
        last = time.perf_counter()
        count = 0
        while not glfw.window_should_close(self.window) and not self._quit:
            fw, fh = glfw.get_framebuffer_size(self.window)
            if fw == 0 or fh == 0:  # minimised: wait for events instead of spinning
                glfw.wait_events_timeout(0.1)
                last = time.perf_counter()
                continue
            glfw.poll_events()
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            with slow_first_frame("relief view") if count == 0 else nullcontext():
                self.frame(dt, now)
            count += 1
            if frames is not None and count >= frames:
                if screenshot is not None:
                    write_image(screenshot, self.read_screen())
                break
            glfw.swap_buffers(self.window)
        return 0

    def _show_notice(self, text: str) -> None:
        """One frame of the scene's background with a line of text in its middle: what the
        window shows while the first frame is made, which handles no events meanwhile."""
        glfw.poll_events()
        ww, wh = glfw.get_window_size(self.window)
        fw, fh = glfw.get_framebuffer_size(self.window)
        if fw == 0 or fh == 0:
            return
        io = imgui.get_io()
        io.display_size = (ww, wh)
        io.display_framebuffer_scale = (fw / max(ww, 1), fh / max(wh, 1))
        imgui.new_frame()
        # (Sized here: a window that sizes itself is hidden on its first frame.)
        wrap = 0.8 * ww
        size = imgui.calc_text_size(text, wrap_width=wrap)
        pad = imgui.get_style().window_padding
        imgui.set_next_window_pos((ww / 2, wh / 2), imgui.Cond_.always, (0.5, 0.5))
        imgui.set_next_window_size((size.x + 2 * pad.x + 1, size.y + 2 * pad.y + 1))
        flags = imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_inputs
        imgui.begin("##notice", flags=flags)
        imgui.push_text_wrap_pos(wrap + pad.x)
        imgui.text(text)
        imgui.pop_text_wrap_pos()
        imgui.end()
        imgui.render()
        self.screen.viewport = (0, 0, fw, fh)
        self.screen.use()
        bg = self.state.scene.background
        self.screen.clear(float(bg[0]), float(bg[1]), float(bg[2]), 1.0, depth=1.0)
        self.gui.render(imgui.get_draw_data(), self.screen)
        glfw.swap_buffers(self.window)

    def frame(self, dt: float, now: float) -> None:
        st = self.state
        for p in self._dropped:
            self.load(Path(p))
        self._dropped.clear()
        self.control.move(self._held_keys(), dt)
        st.camera_mode = self.control.mode
        ww, wh = glfw.get_window_size(self.window)
        fw, fh = glfw.get_framebuffer_size(self.window)
        io = imgui.get_io()
        io.display_size = (ww, wh)
        io.display_framebuffer_scale = (fw / max(ww, 1), fh / max(wh, 1))
        io.delta_time = max(dt, 1e-4)
        imgui.new_frame()
        images = []
        if st.method_view and st.show_panel:
            for label, tex, size in self.method_view.update(self.renderer, st.method_view_relief):
                images.append((label, self.gui.register(tex), size))
        act = draw_panel(st, images)
        imgui.render()
        if act.load is not None:
            self.load(act.load)
            st = self.state
        if act.reset_camera:
            self.control.reset()
        if act.toggle_camera_mode:
            self.control.toggle_mode()
        if act.vsync_changed:
            glfw.swap_interval(1 if st.vsync else 0)
        # The scene — multisampled and resolved into the window, if asked — then the panel
        # over it, in the window's framebuffer.
        screen = self.screen
        target = self._scene_target(fw, fh, st.samples)
        target.viewport = (0, 0, fw, fh)
        target.use()
        bg = st.scene.background
        target.clear(float(bg[0]), float(bg[1]), float(bg[2]), 1.0, depth=1.0)
        assert st.light is not None
        camera = make_camera(self.control.spec(), fw, fh)
        stats = self.renderer.render(camera, st.light, st.settings)
        if target is not screen:
            self.ctx.copy_framebuffer(screen, target)
        screen.viewport = (0, 0, fw, fh)
        screen.use()
        self.gui.render(imgui.get_draw_data(), screen)
        # (The faces' views, their warps, and the occlusion queries between batches.)
        cpu = stats.setup_ms + stats.prewarp_ms + stats.occlusion_ms
        st.timings.add(now, cpu, stats.upload_ms, stats.prepare_ms, stats.draw_ms, dt * 1e3)
        st.kept = (stats.kept, stats.faces)
        st.meshed = stats.meshed
        if stats.lightmap_ms > 0.0:
            st.lightmap_ms = stats.lightmap_ms
        recent = list(st.timings.frame)[-30:]  # the median of recent frames: steady, honest
        st.fps = 1000.0 / max(float(np.median(recent)), 1e-6)
        if self._want_screenshot or act.screenshot:
            self._want_screenshot = False
            self.save_screenshot()

    def _scene_target(self, fw: int, fh: int, samples: int) -> moderngl.Framebuffer:
        """The window's framebuffer, or (samples > 1) a multisampled one of its size, made
        anew when the size or the count changes."""
        samples = min(samples, self.ctx.max_samples)
        if samples <= 1:
            return self.screen
        key = (fw, fh, samples)
        if self._msaa is None or self._msaa[0] != key:
            if self._msaa is not None:
                for o in self._msaa[1:]:
                    o.release()
            color = self.ctx.renderbuffer((fw, fh), 4, samples=samples)
            depth = self.ctx.depth_renderbuffer((fw, fh), samples=samples)
            self._msaa = (key, self.ctx.framebuffer([color], depth), color, depth)
        return self._msaa[1]

    def read_screen(self) -> np.ndarray:
        """The window's framebuffer as H×W×3 floats, top row first (read before the swap)."""
        fw, fh = glfw.get_framebuffer_size(self.window)
        raw = self.screen.read(viewport=(0, 0, fw, fh), components=3, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(fh, fw, 3)[::-1].astype(np.float32) / 255.0

    def save_screenshot(self) -> Path | None:
        st = self.state
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")[:-3]
        name = f"{st.scene_path.parent.name}-{st.settings.mode}-{st.settings.method}-{stamp}.png"
        try:
            self.screenshot_dir.mkdir(parents=True, exist_ok=True)
            path = self.screenshot_dir / name
            write_image(path, self.read_screen())
        except (InputError, OSError) as e:
            st.error = f"screenshot failed: {e}"
            return None
        st.message = f"screenshot: {path}"
        print(st.message, flush=True)
        return path

    def close(self) -> None:
        self.method_view.release()
        self.gui.release()
        self.renderer.release()
        implot.destroy_context()
        imgui.destroy_context()
        glfw.destroy_window(self.window)
        glfw.terminate()


def run_viewer(scene_path: Path, options: ViewerOptions) -> int:
    try:
        viewer = Viewer(scene_path, options)
    except NoDisplayError as e:
        raise InputError(
            "relief view",
            f"no display to open a window on ({e}); "
            "for frames without a window use: relief render SCENE --out FILE",
        ) from None
    try:
        return viewer.run(options.frames, options.screenshot)
    finally:
        viewer.close()
