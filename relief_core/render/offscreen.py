"""Headless rendering through EGL: an offscreen target and one-call frame rendering."""

from __future__ import annotations

import time
from dataclasses import dataclass

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.render.programs import program
from relief_core.render.renderer import FrameStats, Renderer
from relief_core.render.settings import RenderSettings
from relief_core.scene import Light


class NoGLError(RuntimeError):
    """No OpenGL 3.3 context could be created."""


def create_context() -> moderngl.Context:
    """A standalone OpenGL context through EGL (no display needed)."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as e:  # moderngl raises plain Exception types here
        raise NoGLError(f"cannot create a headless OpenGL 3.3 context through EGL: {e}") from e


MAX_SAMPLES = 16  # what --samples accepts; a context may offer fewer (ctx.max_samples)


class OffscreenTarget:
    """Colour (RGBA8), eye-space depth (R32F) and a depth buffer of one size.

    With ``samples`` > 1 they are multisampled: the colour is resolved (averaged) when
    read; the eye depth is sample 0's — one sample's exact depth, never an average of a
    near and a far surface at an edge (``resolve_sample0.frag.glsl``)."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int = 1) -> None:
        self.ctx = ctx
        self.size = (width, height)
        self.samples = max(1, min(int(samples), ctx.max_samples))
        n = self.samples if self.samples > 1 else 0
        self.color = ctx.renderbuffer((width, height), 4, samples=n, dtype="f1")
        if n:
            self.eye_depth = ctx.texture((width, height), 1, samples=n, dtype="f4")
            self.depth = ctx.depth_texture((width, height), samples=n)
        else:
            self.eye_depth = ctx.renderbuffer((width, height), 1, dtype="f4")
            self.depth = ctx.depth_texture((width, height))
        self.fbo = ctx.framebuffer([self.color, self.eye_depth], self.depth)
        self._resolved: _Resolved | None = _Resolved(ctx, width, height) if n else None

    def begin(self, background: np.ndarray) -> None:
        self.fbo.use()
        self.ctx.viewport = (0, 0, *self.size)
        self.fbo.clear(
            float(background[0]), float(background[1]), float(background[2]), 1.0, depth=1.0
        )

    def read_color(self) -> np.ndarray:
        """H×W×3 uint8, top row first."""
        w, h = self.size
        fbo = self.fbo
        if self._resolved is not None:
            self.ctx.copy_framebuffer(self._resolved.color_fbo, self.fbo)
            fbo = self._resolved.color_fbo
        raw = fbo.read(components=3, attachment=0, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1].copy()

    def read_eye_depth(self) -> np.ndarray:
        """H×W float32 eye-space depth (distance along the view direction), +inf where empty."""
        w, h = self.size
        if self._resolved is not None:
            eye = self._resolved.sample0(self.eye_depth, self.depth)
            self.fbo.use()
            return eye
        eye = np.frombuffer(self.fbo.read(components=1, attachment=1, dtype="f4"), np.float32)
        zbuf = np.frombuffer(self.fbo.read(components=1, attachment=-1, dtype="f4"), np.float32)
        eye = eye.reshape(h, w)[::-1].copy()
        eye[zbuf.reshape(h, w)[::-1] >= 1.0] = np.inf
        return eye

    def release(self) -> None:
        for o in (self.fbo, self.color, self.eye_depth, self.depth):
            o.release()
        if self._resolved is not None:
            self._resolved.release()


class _Resolved:
    """Single-sample copies of a multisampled target: the averaged colour, and each pixel's
    sample 0 of the eye depth (+inf where sample 0's depth buffer is clear)."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int) -> None:

        self.ctx = ctx
        self.size = (width, height)
        self.color = ctx.renderbuffer((width, height), 4, dtype="f1")
        # (A second attachment for the blit, which copies attachment by attachment; the eye
        # depth it averages there is not used.)
        self._averaged = ctx.renderbuffer((width, height), 1, dtype="f4")
        self.color_fbo = ctx.framebuffer([self.color, self._averaged])
        self.eye = ctx.texture((width, height), 1, dtype="f4")
        self.eye_fbo = ctx.framebuffer([self.eye])
        self.prog = program(ctx, "fullscreen.vert.glsl", "resolve_sample0.frag.glsl")
        self.vao = ctx.vertex_array(self.prog, [])

    def sample0(self, eye_ms: moderngl.Texture, depth_ms: moderngl.Texture) -> np.ndarray:
        w, h = self.size
        self.eye_fbo.use()
        self.ctx.viewport = (0, 0, w, h)
        self.ctx.disable(moderngl.DEPTH_TEST)
        eye_ms.use(0)
        depth_ms.use(1)
        self.prog["u_eye_depth"].value = 0
        self.prog["u_depth"].value = 1
        self.vao.render(moderngl.TRIANGLES, vertices=3)
        self.ctx.enable(moderngl.DEPTH_TEST)
        raw = self.eye_fbo.read(components=1, dtype="f4")
        return np.frombuffer(raw, np.float32).reshape(h, w)[::-1].copy()

    def release(self) -> None:
        for o in (self.vao, self.prog, self.eye_fbo, self.eye, self.color_fbo, self.color):
            o.release()
        self._averaged.release()


@dataclass
class Frame:
    color: np.ndarray  # H×W×3 uint8
    eye_depth: np.ndarray | None  # H×W float32, +inf where empty
    stats: FrameStats
    read_ms: float


def render_frame(
    renderer: Renderer,
    target: OffscreenTarget,
    camera: Camera,
    light: Light,
    settings: RenderSettings,
    background: np.ndarray,
    *,
    want_depth: bool = True,
) -> Frame:
    target.begin(background)
    stats = renderer.render(camera, light, settings)
    t0 = time.perf_counter()
    color = target.read_color()
    depth = target.read_eye_depth() if want_depth else None
    return Frame(
        color=color, eye_depth=depth, stats=stats, read_ms=(time.perf_counter() - t0) * 1e3
    )
