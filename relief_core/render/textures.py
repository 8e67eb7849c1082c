"""GPU textures that are rewritten every frame with a size that changes every frame.

Reallocating a texture per frame churns GL objects; instead each one keeps a capacity
(rounded up) and the frame writes its sub-rectangle. Shaders read the used size from
a uniform, never from textureSize().
"""

from __future__ import annotations

import moderngl
import numpy as np

_ROUND = 64


# How a pre-warped map may be stored (the offset map's precision against its bandwidth):
# moderngl dtype, and the conversion from the kernel's float32 (values in [0, 1]).
STORAGES = {
    "f32": ("f4", None),
    "f16": ("f2", np.float16),
    "u16": ("nu2", np.uint16),  # 16-bit normalised integers
    "u8": ("f1", np.uint8),  # the paper's 8-bit positions
}


def _converted(data: np.ndarray, storage: str) -> np.ndarray:
    kind = STORAGES[storage][1]
    if kind is None:
        return data
    if kind is np.float16:
        return data.astype(np.float16)
    top = float(np.iinfo(kind).max)
    return np.round(np.clip(data, 0.0, 1.0) * top).astype(kind)


class StreamTexture:
    def __init__(self, ctx: moderngl.Context, components: int) -> None:
        self.ctx = ctx
        self.components = components
        self.texture: moderngl.Texture | None = None
        self.size = (0, 0)
        self.storage = "f32"

    def ensure(self, w: int, h: int, storage: str = "f32") -> None:
        """Make room for a (w, h) canvas stored as ``storage``: the texture grows (rounded
        up) when it is too small, and is remade when the storage changes. Used alone by
        offset-gpu, whose compute shader writes the texture itself."""
        cap = self.texture.size if self.texture is not None else (0, 0)
        if storage != self.storage and self.texture is not None:
            self.texture.release()
            self.texture, cap = None, (0, 0)
        self.storage = storage
        if w > cap[0] or h > cap[1]:
            if self.texture is not None:
                self.texture.release()
            new = (
                (max(w, cap[0]) + _ROUND - 1) // _ROUND * _ROUND,
                (max(h, cap[1]) + _ROUND - 1) // _ROUND * _ROUND,
            )
            self.texture = self.ctx.texture(new, self.components, dtype=STORAGES[storage][0])
            self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self.texture.repeat_x = self.texture.repeat_y = False
        self.size = (w, h)

    def write(self, data: np.ndarray, storage: str = "f32") -> None:
        """Upload an (H, W, C) float32 C-contiguous array to the texture's top-left corner,
        stored as ``storage`` (STORAGES; anything but f32 needs values in [0, 1])."""
        h, w = data.shape[:2]
        self.ensure(w, h, storage)
        assert self.texture is not None
        self.texture.write(np.ascontiguousarray(_converted(data, storage)), viewport=(0, 0, w, h))

    def release(self) -> None:
        if self.texture is not None:
            self.texture.release()
            self.texture = None


# Anisotropic filtering where the driver does it well; moderngl clamps to the driver's
# limit. llvmpipe offers it but filters each 2×2 block of pixels from its pixels'
# coordinates, whatever gradients textureGrad is given: where a block's pixels read
# different sheets or faces, or one is off the surface, it blurs across them (the lone
# wrong pixels on the figure over 50 directions: 283 unfiltered, 2996 anisotropic), and its
# reads on a fold's branch made the courtyard's frame 161 ms against 28 trilinear. The
# software rasterizers get trilinear filtering by default (docs/reconstruction.md).
MAX_ANISOTROPY = 16.0
SOFTWARE_RASTERIZERS = ("llvmpipe", "softpipe", "swrast")


def default_anisotropy(ctx: moderngl.Context) -> float:
    """The anisotropy of the maps' filtered reads on this context's driver."""
    renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
    return 1.0 if any(k in renderer for k in SOFTWARE_RASTERIZERS) else MAX_ANISOTROPY


def filtered(tex: moderngl.Texture, mipmaps: bool, anisotropy: float = 1.0) -> moderngl.Texture:
    """Set a source map's minification filter: trilinear over its mip-maps, anisotropic up
    to ``anisotropy``, or (``mipmaps`` False) bilinear on the full map alone, as before
    mip-maps existed."""
    if mipmaps:
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        tex.anisotropy = anisotropy
    else:
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.anisotropy = 1.0
    return tex
