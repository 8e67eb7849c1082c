"""Object faces drawn as their height fields' meshes where no plane holds their samples —
the eye inside the box, or a warp plane much nearer the eye than the samples
(height_field.py says why; renderer._squeezed): one static mesh per relief's maps and join
threshold, made the first time it is needed, read and shaded as the pre-warped faces are."""

from __future__ import annotations

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.height_field import (
    HeightFieldMesh,
    height_field_mesh,
    held_elsewhere,
    nearest_distance,
)
from relief_core.normals import tangent_frame
from relief_core.render import constants
from relief_core.render.programs import program, set_uniform
from relief_core.render.relief_gpu import ReliefGPU
from relief_core.render.textures import filtered
from relief_core.scene import Relief


@dataclass(frozen=True)
class MeshedFace:
    """One of an object's reliefs (a face or a layer) that a frame draws as its mesh: which,
    its GPU side, the relief at the frame's depth scale, and the join threshold in force."""

    index: int
    gpu: ReliefGPU
    relief: Relief
    threshold: float
    # The object's reliefs on its other faces (at the same depth scale), which may hold the
    # surfaces this one sees steeply (height_field.held_elsewhere), and which of them the
    # frame draws.
    others: tuple[Relief, ...] = ()
    drawn: tuple[bool, ...] = ()


# Save across a valley (MESH_RIDGE_BEND) and where no other face drawn holds the surface,
# a mesh joins neighbours at most this many texel widths of depth apart (72°), steeper
# than the faces' own join rule allows only where that is stricter. A surface steeper than
# this in one face is less steep than 55° in another (a box's faces are at right angles),
# which holds it better (where it does: height_field.held_elsewhere asks, of the faces the
# frame draws); joined in both, the steep face's chamfer
# between a flat top's last texel and a wall's first cut the top's rim into a saw of texel
# teeth close up. Over the bundled scene's 32 eyes just outside the objects' boxes, pixels
# off the mesh with the faces' own rule (12 texels), 6, 4, 3 and 2: 11 596, 11 232,
# 10 728, 10 457 and 11 047; the 24 inside them 22 583, 22 249, 21 648, 21 244 and 21 365.
MESH_JOIN_SLOPE = 3.0
# Where a steeper step's depth profile bends toward the face by more than this many texel
# widths of depth at one end and away from it by no more at either (a valley: a crease
# that both faces see steeply, the figure's neck into its shoulder), a step up to the
# faces' own threshold is joined (height_field._joins); a ridge or a straight steep slope
# stays open.
MESH_RIDGE_BEND = 1.0


class HeightFieldGPU:
    """One relief's height-field mesh in buffers, with its vertex array for the pass."""

    def __init__(self, ctx: moderngl.Context, prog: moderngl.Program, mesh: HeightFieldMesh):
        self.mesh = mesh
        self.count = 3 * len(mesh.triangles)
        data = np.column_stack([mesh.vertices, mesh.reads, mesh.edges]).astype("f4")
        self.vbo = ctx.buffer(data.tobytes() or b"\0" * 20)
        self.ibo = ctx.buffer(mesh.triangles.astype("i4").tobytes() or b"\0" * 12)
        self.vao = ctx.vertex_array(
            prog,
            [(self.vbo, "3f 2f 1f", "in_std", "in_read", "in_edge")],
            index_buffer=self.ibo,
            index_element_size=4,
        )

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo):
            o.release()


class ReliefMeshPass:
    """Draws faces as their height fields' meshes into the bound framebuffer."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = program(ctx, "relief_mesh.vert.glsl", "relief_mesh.frag.glsl")
        # By the relief's maps (shared by its placed copies), the join threshold and which
        # of its open steep samples a face drawn beside it holds (``mesh``).
        self._meshes: dict[tuple[int, float, bytes], HeightFieldGPU] = {}
        # By maps and threshold: (samples asked about, the object's other reliefs) whether
        # each holds it; None where none was asked about.
        self._holders: dict[tuple[int, float], np.ndarray | None] = {}

    def mesh(self, face: MeshedFace) -> HeightFieldGPU:
        """The face's mesh at full resolution, made once per maps, threshold and which of
        the steep samples the ridge rule leaves open the object's faces drawn beside it
        hold: joined by the threshold, at a ridge by MESH_JOIN_SLOPE too where another
        face drawn holds the surface; its sheets ending where their flat ends are known
        (``flat_reach``). Which faces hold each such sample is found once per maps (the
        first build asks ``held_elsewhere``; the later ones read its answer)."""
        r = face.gpu.relief
        base = (id(face.gpu.maps), face.threshold)
        drawn = np.array(face.drawn, bool)

        def key(holders: np.ndarray | None) -> tuple[int, float, bytes]:
            return (*base, b"" if holders is None else holders[:, drawn].any(axis=1).tobytes())

        if base in self._holders and key(self._holders[base]) in self._meshes:
            return self._meshes[key(self._holders[base])]
        asked: list[np.ndarray] = []

        def held(std: np.ndarray) -> np.ndarray:
            found = self._holders.get(base)
            asked.append(held_elsewhere(r, face.others)(std) if found is None else found)
            return asked[-1][:, drawn].any(axis=1)

        ridge = (MESH_JOIN_SLOPE * r.texel_depth, MESH_RIDGE_BEND * r.texel_depth)
        reach = face.gpu.flat_reach()
        made = height_field_mesh(
            r.depth, r.mask, face.threshold, r.contour, reach, ridge, held if face.others else None
        )
        self._holders.setdefault(base, asked[0] if asked else None)
        made_key = key(self._holders[base])
        self._meshes[made_key] = HeightFieldGPU(self.ctx, self.prog, made)
        return self._meshes[made_key]

    def nearest(self, face: MeshedFace, eye: np.ndarray) -> float:
        """A lower bound on the eye's distance to the face's mesh (for the near plane)."""
        r = face.relief
        frame = np.column_stack([r.u_axis, r.v_axis, r.depth_axis])
        return nearest_distance(self.mesh(face).mesh.tiles, r.origin, frame, eye)

    def draw(
        self,
        faces: list[MeshedFace],
        camera: Camera,
        proj: np.ndarray,
        depth_scale: float,
        mipmaps: bool,
        anisotropy: float,
    ) -> None:
        """Each face's mesh; the caller has set the shading uniforms."""
        prog = self.prog
        prog["u_proj"].write(proj.T.astype("f4").tobytes())
        set_uniform(prog, "u_depth_scale", depth_scale)
        rot = camera.view()[:3, :3]
        for face in faces:
            mesh = self.mesh(face)
            if mesh.count == 0:
                continue
            self._face_uniforms(face, camera, rot)
            gpu = face.gpu
            filtered(gpu.color, mipmaps, anisotropy).use(constants.UNIT_COLOR)
            set_uniform(prog, "u_color", constants.UNIT_COLOR)
            filtered(gpu.normal_texture(), mipmaps, anisotropy).use(constants.UNIT_NORMAL)
            set_uniform(prog, "u_normal", constants.UNIT_NORMAL)
            gpu.depth_texture().use(constants.UNIT_REFINE_DEPTH)
            set_uniform(prog, "u_depth", constants.UNIT_REFINE_DEPTH)
            # (Within a texel's diagonal of a joined neighbour: twice the join.)
            set_uniform(prog, "u_sheet_join", 2.0 * face.threshold)
            mesh.vao.render(moderngl.TRIANGLES, vertices=mesh.count)

    def _face_uniforms(self, face: MeshedFace, camera: Camera, rot: np.ndarray) -> None:
        """What renderer._face_geometry sets for a pre-warped face, of what the mesh reads:
        the frame in eye space (float64, relative to the eye), the tie, the maps' kinds."""
        prog = self.prog
        r = face.relief
        u, v, d = rot @ r.u_axis, rot @ r.v_axis, rot @ r.depth_axis
        to_eye = np.column_stack([u, v, d])
        prog["u_tex_to_eye"].write(to_eye.T.astype("f4").tobytes())
        set_uniform(prog, "u_origin_eye", tuple(rot @ (r.origin - camera.eye)))
        n = rot @ r.plane_normal
        n = -n * math.copysign(1.0, float(np.dot(n, d))) / np.linalg.norm(n)
        set_uniform(prog, "u_normal_eye", tuple(n))
        w, h = r.size
        texel = min(np.linalg.norm(r.u_axis) / w, np.linalg.norm(r.v_axis) / h)
        set_uniform(prog, "u_tie_bias", float(texel))
        set_uniform(prog, "u_color_linear", r.color_is_linear)
        set_uniform(prog, "u_lit_by_normal", True)
        set_uniform(prog, "u_normals_level0", r.geometry_normals)
        set_uniform(prog, "u_colors_level0", r.geometry_colors)
        set_uniform(prog, "u_two_sided", r.two_sided)
        prog["u_tangent_eye"].write((rot @ tangent_frame(r)).T.astype("f4").tobytes())

    def forget_scene(self) -> None:
        for m in self._meshes.values():
            m.release()
        self._meshes = {}
        self._holders = {}

    def release(self) -> None:
        self.forget_scene()
        self.prog.release()
