"""GPU textures that are rewritten every frame with a size that changes every frame.

Reallocating a texture per frame churns GL objects; instead each one keeps a capacity
(rounded up) and the frame writes its sub-rectangle. Shaders read the used size from
a uniform, never from textureSize().
"""

from __future__ import annotations

import moderngl
import numpy as np

_ROUND = 64


class StreamTexture:
    def __init__(self, ctx: moderngl.Context, components: int) -> None:
        self.ctx = ctx
        self.components = components
        self.texture: moderngl.Texture | None = None
        self.size = (0, 0)

    def write(self, data: np.ndarray) -> None:
        """Upload an (H, W, C) float32 C-contiguous array to the texture's top-left corner."""
        h, w = data.shape[:2]
        cap = self.texture.size if self.texture is not None else (0, 0)
        if w > cap[0] or h > cap[1]:
            if self.texture is not None:
                self.texture.release()
            new = (
                (max(w, cap[0]) + _ROUND - 1) // _ROUND * _ROUND,
                (max(h, cap[1]) + _ROUND - 1) // _ROUND * _ROUND,
            )
            self.texture = self.ctx.texture(new, self.components, dtype="f4")
            self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self.texture.repeat_x = self.texture.repeat_y = False
        assert self.texture is not None
        self.texture.write(data, viewport=(0, 0, w, h))
        self.size = (w, h)

    def release(self) -> None:
        if self.texture is not None:
            self.texture.release()
            self.texture = None
