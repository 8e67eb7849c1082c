"""Headless rendering through EGL: an offscreen target and one-call frame rendering."""

from __future__ import annotations

import time
from dataclasses import dataclass

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.render.renderer import FrameStats, Renderer, RenderSettings
from relief_core.scene import Light


class NoGLError(RuntimeError):
    """No OpenGL 3.3 context could be created."""


def create_context() -> moderngl.Context:
    """A standalone OpenGL context through EGL (no display needed)."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as e:  # moderngl raises plain Exception types here
        raise NoGLError(f"cannot create a headless OpenGL 3.3 context through EGL: {e}") from e


class OffscreenTarget:
    """Colour (RGBA8), eye-space depth (R32F) and a depth buffer of one size."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int) -> None:
        self.ctx = ctx
        self.size = (width, height)
        self.color = ctx.renderbuffer((width, height), 4, dtype="f1")
        self.eye_depth = ctx.renderbuffer((width, height), 1, dtype="f4")
        self.depth = ctx.depth_texture((width, height))
        self.fbo = ctx.framebuffer([self.color, self.eye_depth], self.depth)

    def begin(self, background: np.ndarray) -> None:
        self.fbo.use()
        self.ctx.viewport = (0, 0, *self.size)
        self.fbo.clear(
            float(background[0]), float(background[1]), float(background[2]), 1.0, depth=1.0
        )

    def read_color(self) -> np.ndarray:
        """H×W×3 uint8, top row first."""
        w, h = self.size
        raw = self.fbo.read(components=3, attachment=0, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1].copy()

    def read_eye_depth(self) -> np.ndarray:
        """H×W float32 eye-space depth (distance along the view direction), +inf where empty."""
        w, h = self.size
        eye = np.frombuffer(self.fbo.read(components=1, attachment=1, dtype="f4"), np.float32)
        zbuf = np.frombuffer(self.fbo.read(components=1, attachment=-1, dtype="f4"), np.float32)
        eye = eye.reshape(h, w)[::-1].copy()
        eye[zbuf.reshape(h, w)[::-1] >= 1.0] = np.inf
        return eye

    def release(self) -> None:
        for o in (self.fbo, self.color, self.eye_depth, self.depth):
            o.release()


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
