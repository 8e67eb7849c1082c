"""The moderngl renderer: it takes any context (the window's or headless EGL)."""

from relief_core.render.offscreen import (
    Frame,
    NoGLError,
    OffscreenTarget,
    create_context,
    render_frame,
)
from relief_core.render.renderer import (
    METHOD_HELP,
    METHODS,
    MODE_HELP,
    MODES,
    FrameStats,
    Renderer,
    RenderSettings,
)

__all__ = [
    "METHODS",
    "METHOD_HELP",
    "MODES",
    "MODE_HELP",
    "Frame",
    "FrameStats",
    "NoGLError",
    "OffscreenTarget",
    "RenderSettings",
    "Renderer",
    "create_context",
    "render_frame",
]
