"""The ray-marching peers the paper is compared with: no pre-warp and no upload; every
pixel marches its own ray through the height field (relief_march.frag.glsl)."""

from __future__ import annotations

from typing import ClassVar

import moderngl

from relief_core.render import constants
from relief_core.render.methods.base import Method, bind_texture
from relief_core.render.programs import set_uniform
from relief_core.render.registry import Control
from relief_core.render.relief_gpu import Face
from relief_core.render.settings import RenderSettings
from relief_core.render.textures import filtered


class March(Method):
    fragment = "relief_march.frag.glsl"
    canvas = False
    peer: ClassVar[int]  # the march's variant in relief_march.frag.glsl
    controls = (Control("search steps", "march_steps", 2, 256),)

    def steps_along_rays(self, face: Face, settings: RenderSettings) -> bool:
        return True

    def uniforms(self, prog: moderngl.Program, settings: RenderSettings) -> None:
        set_uniform(prog, "u_peer", self.peer)
        set_uniform(prog, "u_steps", settings.march_steps)
        set_uniform(prog, "u_min_steps", min(settings.march_min_steps, settings.march_steps))
        set_uniform(prog, "u_binary_steps", settings.binary_steps)

    def bind(
        self, prog: moderngl.Program, face: Face, settings: RenderSettings, anisotropy: float
    ) -> None:
        gpu, fw = face.gpu, face.fw
        set_uniform(prog, "u_from_eye", fw.base > 0.0 or fw.cross is not None)
        bind_texture(prog, "u_depth", gpu.depth_texture(), constants.UNIT_WARPED)
        color = filtered(gpu.color, settings.mipmaps, anisotropy)
        bind_texture(prog, "u_color", color, constants.UNIT_COLOR)
        if "normal" in face.maps:
            normal = filtered(gpu.normal_texture(), settings.mipmaps, anisotropy)
            bind_texture(prog, "u_normal", normal, constants.UNIT_NORMAL)


class ReliefMapping(March):
    name = "relief-mapping"
    help = (
        "peer: per-pixel linear + binary search of the height field "
        "(Policarpo, Oliveira & Comba 2005)"
    )
    peer = constants.PEER_RELIEF_MAPPING
    controls = (*March.controls, Control("binary steps", "binary_steps", 0, 16))


class Pom(March):
    name = "pom"
    help = "peer: parallax occlusion mapping, steps by N·V, linear intersection (Tatarchuk 2006)"
    peer = constants.PEER_POM
