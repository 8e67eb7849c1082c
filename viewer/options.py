"""What the window starts with: the typed options ``relief view`` (or a test) gives it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

# The window keeps a face's offset map while none of its points would be drawn more than
# this many pixels off (RenderSettings.reuse_pixels; ``relief view --reuse``).
REUSE_PIXELS = 0.0


@dataclass
class ViewerOptions:
    size: tuple[int, int] = (1280, 800)  # the window, in screen coordinates
    mode: str | None = None  # None: the viewer's opening mode
    method: str | None = None
    settings: dict[str, Any] = field(default_factory=dict)  # RenderSettings fields given
    samples: int = 1  # multisampling of the scene
    eye: np.ndarray | None = None  # the starting camera, beside the scene's own
    target: np.ndarray | None = None
    up: np.ndarray | None = None
    fov: float | None = None
    show_panel: bool = True
    vsync: bool = True
    screenshot_dir: Path = Path("screenshots")  # where F12 writes
    frames: int | None = None  # render this many frames, then exit
    screenshot: Path | None = None  # with frames: write the last one here

    def camera_given(self) -> bool:
        return any(v is not None for v in (self.eye, self.target, self.up, self.fov))
