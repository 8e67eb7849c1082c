"""The moderngl renderer: it takes any context (the window's or headless EGL)."""

from relief_core.render import methods, registry  # (methods: registers the bundled ones)
from relief_core.render.offscreen import (
    Frame,
    NoGLError,
    OffscreenTarget,
    create_context,
    render_frame,
)
from relief_core.render.renderer import FrameStats, Renderer
from relief_core.render.settings import RenderSettings
from relief_core.render.shading import EYE_MODEL_HELP, EYE_MODELS, MODE_HELP, MODES

__all__ = [
    "EYE_MODELS",
    "EYE_MODEL_HELP",
    "MODES",
    "MODE_HELP",
    "Frame",
    "FrameStats",
    "NoGLError",
    "OffscreenTarget",
    "RenderSettings",
    "Renderer",
    "create_context",
    "methods",
    "registry",
    "render_frame",
]
