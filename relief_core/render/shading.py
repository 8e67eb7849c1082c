"""What the shading modes need on the GPU, shared by every method's programs: the mode's
uniforms, the environment cube map, and the light map — built only when a mode uses
them, and the light map rebuilt only when what it depends on changes."""

from __future__ import annotations

import time
from dataclasses import dataclass

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.envmap import (
    CubeMap,
    LightMap,
    lightmap_from_environment,
    lightmap_from_light,
    procedural_sky,
)
from relief_core.render import constants
from relief_core.render.constants import MODES
from relief_core.render.programs import set_uniform
from relief_core.scene import Light, LightMapSpec

MODE_HELP = {
    "color": "the colour texture at the surface point, unlit, as stored",
    "gouraud": "colour modulated by per-vertex lighting of the quad (the paper's Gouraud "
    "row); an object's faces by the diffuse light of its baked normals, so it looks like "
    "one surface",
    "normal": "per-pixel Blinn-Phong from the warped normal map",
    "reflection": "the environment cube map reflected about the per-pixel normal",
    "lightmap": "colour times a diffuse light cube map (by the normal) plus a specular one "
    "(by the reflection vector)",
}
EYE_MODELS = ("per-pixel", "constant")
EYE_MODEL_HELP = {
    "per-pixel": "the eye vector from the rebuilt 3-D point (exact)",
    "constant": "one eye vector for the whole view, as the paper's NV texture shader",
}
# Texture units of the cube maps, the same in every program; 2-D maps use units 0-2.


def maps_needed(mode: str, reflect_mix: float, lit_by_normal: bool = False) -> tuple[str, ...]:
    """The source maps a mode reads through the offset map (what `software` must warp);
    ``lit_by_normal``: an object's face, which gouraud lights by its normal map."""
    if mode == "color" or (mode == "gouraud" and not lit_by_normal):
        return ("color",)
    if mode == "reflection" and reflect_mix >= 1.0:
        return ("normal",)  # the environment alone: the colour is not needed at all
    return ("color", "normal")


@dataclass
class ShadingOptions:
    """The parts of RenderSettings that shading reads."""

    mode: str
    eye_model: str
    reflect_mix: float
    shininess: float
    specular: float
    lightmap: LightMapSpec


def _cube_texture(ctx: moderngl.Context, cube: CubeMap, old: moderngl.TextureCube | None):
    n = cube.size
    data = np.ascontiguousarray(cube.faces, dtype=np.float32)
    if old is not None and old.size == (n, n):
        for face in range(6):
            old.write(face, data[face].tobytes())
        return old
    if old is not None:
        old.release()
    tex = ctx.texture_cube((n, n), 3, data.tobytes(), dtype="f4")
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    return tex


class Shading:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.environment: CubeMap | None = None  # None: the procedural sky
        self._env_tex: moderngl.TextureCube | None = None
        self._light_tex: tuple[moderngl.TextureCube, moderngl.TextureCube] | None = None
        self._light_key: tuple | None = None
        self.lightmap: LightMap | None = None
        self.lightmap_ms = 0.0  # the last light-map build (0 when it was reused)

    def set_environment(self, env: CubeMap | None) -> None:
        self.environment = env
        if self._env_tex is not None:
            self._env_tex.release()
            self._env_tex = None
        self._light_key = None

    def environment_map(self) -> CubeMap:
        if self.environment is None:
            self.environment = procedural_sky()
        return self.environment

    def prepare(self, light: Light, opts: ShadingOptions) -> None:
        """Make the cube maps this frame's mode reads (once, or when their inputs change)."""
        self.lightmap_ms = 0.0
        if opts.mode == "reflection" and self._env_tex is None:
            self._env_tex = _cube_texture(self.ctx, self.environment_map(), None)
        if opts.mode == "lightmap":
            self._prepare_lightmap(light, opts.lightmap)

    def _prepare_lightmap(self, light: Light, spec: LightMapSpec) -> None:
        specular = light.color if spec.specular is None else spec.specular
        if spec.source == "light":
            key: tuple = (
                "light",
                spec.size,
                spec.exponent,
                tuple(specular),
                tuple(light.direction),
                tuple(light.color),
                light.ambient,
            )
        else:
            key = ("environment", spec.size, spec.exponent, id(self.environment_map()))
        if key == self._light_key:
            return
        t0 = time.perf_counter()
        if spec.source == "light":
            lm = lightmap_from_light(
                light.direction, light.color, light.ambient, specular, spec.exponent, spec.size
            )
        else:
            lm = lightmap_from_environment(self.environment_map(), spec.exponent, spec.size)
        old = self._light_tex or (None, None)
        self._light_tex = (
            _cube_texture(self.ctx, lm.diffuse, old[0]),
            _cube_texture(self.ctx, lm.specular, old[1]),
        )
        self.lightmap, self._light_key = lm, key
        self.lightmap_ms = (time.perf_counter() - t0) * 1e3

    def apply(self, prog: moderngl.Program, camera: Camera, light: Light, opts: ShadingOptions):
        """Set a program's shading uniforms and bind the cube maps it reads."""
        rot = camera.view()[:3, :3]
        values = {
            "u_mode": MODES.index(opts.mode),
            "u_light_eye": tuple(rot @ light.direction),
            "u_light_color": tuple(light.color),
            "u_ambient": light.ambient,
            "u_shininess": opts.shininess,
            "u_specular": opts.specular,
            "u_constant_eye": opts.eye_model == "constant",
            "u_reflect_mix": opts.reflect_mix,
            "u_environment": constants.UNIT_ENVIRONMENT,
            "u_light_diffuse": constants.UNIT_LIGHT_DIFFUSE,
            "u_light_specular": constants.UNIT_LIGHT_SPECULAR,
        }
        for name, value in values.items():
            set_uniform(prog, name, value)
        if (member := prog.get("u_eye_to_world", None)) is not None:
            # Eye → world is the view rotation's transpose; GLSL wants column-major.
            member.write(rot.astype("f4").tobytes())
        if opts.mode == "reflection" and self._env_tex is not None:
            self._env_tex.use(constants.UNIT_ENVIRONMENT)
        if opts.mode == "lightmap" and self._light_tex is not None:
            self._light_tex[0].use(constants.UNIT_LIGHT_DIFFUSE)
            self._light_tex[1].use(constants.UNIT_LIGHT_SPECULAR)

    def release(self) -> None:
        if self._env_tex is not None:
            self._env_tex.release()
        for t in self._light_tex or ():
            t.release()
        self._env_tex = self._light_tex = None
