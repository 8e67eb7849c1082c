"""A mesh's materials on the GPU (scene.Material → material.glsl's uniforms and textures),
shared by the bake and the `mesh` ground truth so that both read the same surface."""

from __future__ import annotations

import moderngl
import numpy as np

from relief_core.render import constants
from relief_core.render.programs import set_uniform
from relief_core.render.textures import filtered
from relief_core.scene import Material, Texture

_SRGB8_ALPHA8 = 0x8C43  # GL: the sampler decodes sRGB before it filters


def upload_texture(ctx: moderngl.Context, tex: Texture) -> moderngl.Texture:
    """The texture with its mip-maps: 8-bit sRGB colour decoded by the sampler (so that
    filtering averages light, not code values), anything else as stored."""
    w, h = tex.size
    px = np.ascontiguousarray(tex.pixels)
    if px.dtype == np.uint8:
        fmt = {"internal_format": _SRGB8_ALPHA8} if tex.srgb else {}
        out = ctx.texture((w, h), 4, px, dtype="f1", **fmt)
    else:
        out = ctx.texture((w, h), 4, px.astype(np.float32), dtype="f4")
    out.build_mipmaps()
    # Repeat is the sampler's; mirror folds in the shader and clamps here.
    out.repeat_x = tex.wrap[0] == "repeat"
    out.repeat_y = tex.wrap[1] == "repeat"
    return out


class MaterialGPU:
    """One material's textures and uniforms."""

    def __init__(self, ctx: moderngl.Context, material: Material) -> None:
        self.material = material
        self.base = upload_texture(ctx, material.base_texture) if material.base_texture else None
        self.normal = (
            upload_texture(ctx, material.normal_texture) if material.normal_texture else None
        )

    @property
    def has_normal_map(self) -> bool:
        return self.normal is not None

    def bind(
        self,
        prog: moderngl.Program,
        footprint: bool,
        mipmaps: bool = True,
        anisotropy: float = 1.0,
    ) -> None:
        """Set material.glsl's uniforms. ``footprint``: the shader filters each read over its
        footprint itself (the bake); else the sampler does, trilinear and anisotropic up to
        ``anisotropy``, or bilinear alone without ``mipmaps`` (the truth, like the reliefs'
        maps)."""
        m = self.material
        set_uniform(prog, "u_base_factor", tuple(float(x) for x in m.base_color[:4]))
        masked = m.alpha_mode in ("MASK", "BLEND")
        set_uniform(prog, "u_alpha_cutoff", float(m.alpha_cutoff) if masked else 0.0)
        set_uniform(prog, "u_footprint", footprint)
        set_uniform(prog, "u_normal_scale", float(m.normal_scale))
        for name, tex, unit, source in (
            ("base", self.base, constants.UNIT_MATERIAL_BASE, m.base_texture),
            ("normal", self.normal, constants.UNIT_MATERIAL_NORMAL, m.normal_texture),
        ):
            set_uniform(prog, f"u_has_{name}_texture", tex is not None)
            if tex is None or source is None:
                continue
            if not footprint:
                filtered(tex, mipmaps, anisotropy)
            else:
                tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
                tex.anisotropy = 1.0
            tex.use(unit)
            set_uniform(prog, f"u_{name}_texture", unit)
            set_uniform(prog, f"u_{name}_wrap", tuple(constants.WRAP_CODES[w] for w in source.wrap))
        decode = (
            self.base is not None
            and m.base_texture is not None
            and (m.base_texture.srgb and m.base_texture.pixels.dtype != np.uint8)
        )
        set_uniform(prog, "u_base_decode", decode)

    def release(self) -> None:
        for t in (self.base, self.normal):
            if t is not None:
                t.release()
