"""The paper's family: the CPU pre-warps each face (cpu_prewarp.Prewarper), the GPU draws the
canvas. ``offset`` warps source texel coordinates into an offset map and the fragment
shader reads every map through it (dependent_read.glsl); ``software`` warps the maps the
mode reads themselves, and the GPU only texture-maps the result."""

from __future__ import annotations

import moderngl
import numpy as np

from relief_core.cpu_prewarp import COVERAGE, Prewarper, Warped, Workspace, offset_prewarper
from relief_core.padded_samples import contour_padded, contour_shifts, masked_depth
from relief_core.prewarp import depth_table
from relief_core.render import constants
from relief_core.render.face_threads import Job
from relief_core.render.methods.base import Method, bind_texture, threshold
from relief_core.render.programs import set_uniform
from relief_core.render.registry import Control
from relief_core.render.relief_gpu import Face, PlaneKey
from relief_core.render.settings import RenderSettings
from relief_core.render.textures import filtered
from relief_core.step_brims import BrimWriter


class CpuPrewarped(Method):
    """A method whose faces the CPU pre-warps (cpu_prewarp.Prewarper), one per relief."""

    draws_face_meshes = True

    controls = (
        Control(
            "refine steps",
            "offset_refine",
            0,
            16,
            "steps along each pixel's ray from the offset map's guess to the height field; "
            "0 is the paper's method",
        ),
    )

    def make_prewarper(self, face: Face, maps: tuple[str, ...]) -> Prewarper:
        """The pre-warper of the face's relief at its level of detail."""
        raise NotImplementedError

    def prepare_prewarp(self, face: Face, settings: RenderSettings) -> Job | None:
        pw = self._prewarper(face)  # (made here, if new: its planes' upload textures too)
        return Job(pw, pw.samples_walked)

    def _prewarper(self, face: Face) -> Prewarper:
        maps = face.maps
        key = self.plane_key(maps)
        return face.gpu.prewarper(key, face.level_key, lambda: self.make_prewarper(face, maps))

    def prewarp(self, face: Face, settings: RenderSettings, workspace: Workspace) -> Warped | None:
        pw = self._prewarper(face)
        table = depth_table(face.fw.coeffs) if settings.depth_tables else None
        rescue = None if settings.rescue else False
        thr = threshold(face.relief, settings)
        return pw.run(face.fw, thr, table, workspace=workspace, rescue=rescue, plan=face.plan)

    def offset_refine(self, face: Face, settings: RenderSettings) -> int:
        # Not on an object's face: measured on the figure over the view sphere, refining
        # within one sheet raised the pixels at a wrong depth from 2.5 to 3.7 %.
        return 0 if face.relief.closed else settings.offset_refine

    def bind(
        self, prog: moderngl.Program, face: Face, settings: RenderSettings, anisotropy: float
    ) -> None:
        w, h = face.fw.width, face.fw.height
        set_uniform(prog, "u_texels", (float(w), float(h)))
        if self.steps_along_rays(face, settings):  # the refinement's or the contours' rays
            bind_texture(prog, "u_depth", face.gpu.depth_texture(), constants.UNIT_REFINE_DEPTH)


class Offset(CpuPrewarped):
    name = "offset"
    help = "hardware-assisted: CPU pre-warps an offset map, GPU dependent reads"
    fragment = "relief_offset.frag.glsl"

    def __init__(self, ctx: moderngl.Context) -> None:
        super().__init__(ctx)
        self._brims = BrimWriter()

    def plane_key(self, maps: tuple[str, ...]) -> PlaneKey:
        return ("offset", ())  # one offset map serves every mode

    def make_prewarper(self, face: Face, maps: tuple[str, ...]) -> Prewarper:
        r = face.relief
        # (u_s, v_s, d, coverage): the offset map.
        return offset_prewarper(r.depth, r.mask, r.contour)

    def prepare_prewarp(self, face: Face, settings: RenderSettings) -> Job | None:
        if self.step_brims(face, settings):  # (makes the depth texture the brims' ends are from)
            face.gpu.brim_source()
        return super().prepare_prewarp(face, settings)

    def prewarp(self, face: Face, settings: RenderSettings, workspace: Workspace) -> Warped | None:
        warped = super().prewarp(face, settings, workspace)
        if warped is not None and self.step_brims(face, settings):
            assert warped.written is not None  # (a CPU warp reports its lines' texels)
            thr = threshold(face.relief, settings)
            self._brims(warped.planes[0], face.gpu.brim_source(), thr, warped.written)
        return warped

    def step_brims(self, face: Face, settings: RenderSettings) -> bool:
        """Whether the face's offset map gets its sheets' brims at steps (step_brims.py):
        an object's face drawn with contours by ray, seen from its capture side or warped
        onto a neighbour's plane. At every level of detail: the offset map's coordinates are
        normalised, and the brims are read from the full resolution's sheet ends (from level
        1, the figure at four times its distance over six turns: pixels showing the surface
        behind 123 -> 84, colour 33.0 -> 33.8 dB against the mesh)."""
        return (
            settings.step_brims
            and self.sheet_contours(face, settings)
            and (face.fw.k3 > 0.0 or face.fw.cross is not None)
            and face.gpu.edge_reaches()
        )

    def storage(self, settings: RenderSettings) -> str:
        return settings.offset_storage

    def sheet_contours(self, face: Face, settings: RenderSettings) -> bool:
        return face.relief.closed and settings.sheet_contours

    def bind(
        self, prog: moderngl.Program, face: Face, settings: RenderSettings, anisotropy: float
    ) -> None:
        super().bind(prog, face, settings, anisotropy)
        gpu, fw = face.gpu, face.fw
        w, h = fw.width, fw.height
        bind_texture(
            prog, "u_offset", gpu.planes[self.plane_key(())][0].texture, constants.UNIT_WARPED
        )
        color = filtered(gpu.color, settings.mipmaps, anisotropy)
        bind_texture(prog, "u_color", color, constants.UNIT_COLOR)
        if "normal" in face.maps:
            normal = filtered(gpu.normal_texture(), settings.mipmaps, anisotropy)
            bind_texture(prog, "u_normal", normal, constants.UNIT_NORMAL)
        # One canvas texel in source coordinates (u_s, v_s), along the canvas' axes: the
        # footprint the reads fall back on across a fold.
        set_uniform(prog, "u_canvas_texel", (fw.drawn_canvas.pitch / w, fw.drawn_canvas.pitch / h))
        c = fw.canvas
        set_uniform(
            prog, "u_canvas_source", ((c.ox + 0.5) / w, (c.oy + 0.5) / h, c.pitch / w, c.pitch / h)
        )


class Software(CpuPrewarped):
    name = "software"
    help = "CPU pre-warps the colour itself; GPU only texture-maps it"
    fragment = "relief_software.frag.glsl"

    def make_prewarper(self, face: Face, maps: tuple[str, ...]) -> Prewarper:
        # One warp carrying every map the mode reads, and d: pre-warped images.
        r = face.relief
        d = masked_depth(r.depth, r.mask)[:, :, None]
        parts = [r.color] if "color" in maps else []
        parts += [face.gpu.normal_map_at(face.level, face.rule)] if "normal" in maps else []
        samples = contour_padded(np.concatenate([*parts, d], axis=2), r.mask, r.contour)
        dch = samples.shape[2] - 1
        planes = [[0, 1, 2, COVERAGE], [3, 4, 5, 6] if dch == 6 else [3]]
        return Prewarper(samples, dch, planes, contour_shifts(r.mask, r.contour))

    def bind(
        self, prog: moderngl.Program, face: Face, settings: RenderSettings, anisotropy: float
    ) -> None:
        super().bind(prog, face, settings, anisotropy)
        maps = face.maps
        planes = face.gpu.planes[self.plane_key(maps)]
        layout = constants.LAYOUT_NORMAL if maps == ("normal",) else constants.LAYOUT_COLOR
        set_uniform(prog, "u_layout", constants.LAYOUT_COLOR_NORMAL if len(maps) == 2 else layout)
        bind_texture(prog, "u_image", planes[0].texture, constants.UNIT_WARPED)
        bind_texture(prog, "u_extra", planes[1].texture, constants.UNIT_COLOR)
