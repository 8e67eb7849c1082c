"""Polygon meshes on the GPU, drawn into the same depth buffer as the reliefs."""

from __future__ import annotations

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.render.material_gpu import MaterialGPU
from relief_core.render.programs import program, set_uniform
from relief_core.scene import Mesh

# Per vertex: position, normal, linear RGBA colour, texture coordinates, tangent.
VERTEX_FORMAT = ("3f 3f 4f 2f 4f", "in_pos", "in_normal", "in_color", "in_uv", "in_tangent")


def vertex_data(mesh: Mesh, anchor: np.ndarray) -> np.ndarray:
    """The interleaved float32 vertices of VERTEX_FORMAT, positions relative to ``anchor``."""
    n = len(mesh.vertices)
    colors = (
        mesh.colors if mesh.colors.shape[1] == 4 else np.column_stack([mesh.colors, np.ones(n)])
    )
    uv = mesh.uv if mesh.uv is not None else np.zeros((n, 2), np.float32)
    tangents = mesh.tangents if mesh.tangents is not None else np.zeros((n, 4), np.float32)
    return np.concatenate(
        [(mesh.vertices - anchor).astype(np.float32), mesh.normals, colors, uv, tangents],
        axis=1,
    ).astype("f4")


class MeshGPU:
    """One mesh's buffers and materials. Positions are stored relative to the mesh's
    centre so float32 keeps their precision far from the origin; the per-frame transform
    is float64."""

    def __init__(
        self, ctx: moderngl.Context, prog: moderngl.Program, mesh: Mesh, color_linear: bool = False
    ) -> None:
        self.mesh = mesh
        self.color_linear = color_linear
        lo, hi = mesh.bounds()
        self.anchor = (lo + hi) / 2.0
        self.vbo = ctx.buffer(vertex_data(mesh, self.anchor).tobytes())
        self.ibo = ctx.buffer(mesh.faces.astype("i4").tobytes())
        self.vao = ctx.vertex_array(
            prog, [(self.vbo, *VERTEX_FORMAT)], index_buffer=self.ibo, index_element_size=4
        )
        self.materials = [MaterialGPU(ctx, m) for m in mesh.materials]
        self.parts = mesh.part_list()

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo):
            o.release()
        for m in self.materials:
            m.release()


class MeshPass:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = program(ctx, "mesh.vert.glsl", "mesh.frag.glsl")

    def upload(self, mesh: Mesh, color_linear: bool = False) -> MeshGPU:
        return MeshGPU(self.ctx, self.prog, mesh, color_linear)

    def draw(
        self,
        meshes: list[MeshGPU],
        camera: Camera,
        proj: np.ndarray,
        mipmaps: bool = True,
        anisotropy: float = 1.0,
    ) -> None:
        """Draw into the bound framebuffer; the caller has set the shading uniforms.
        ``mipmaps``, ``anisotropy``: textured meshes filtered like the reliefs' maps
        (textures.filtered)."""
        p = self.prog
        p["u_proj"].write(proj.T.astype("f4").tobytes())
        view = camera.view()
        for m in meshes:
            mv = np.eye(4)
            mv[:3, :3] = view[:3, :3]
            mv[:3, 3] = view[:3, :3] @ (m.anchor - camera.eye)  # float64, relative to the eye
            p["u_model_view"].write(mv.T.astype("f4").tobytes())
            set_uniform(p, "u_color_linear", m.color_linear)
            for part in m.parts:
                material = m.materials[part.material]
                material.bind(p, footprint=False, mipmaps=mipmaps, anisotropy=anisotropy)
                # Gouraud cannot show a normal map between vertices: such a surface is lit
                # per pixel by its perturbed normal, as its bake stores it.
                set_uniform(p, "u_lit_by_normal", material.has_normal_map)
                m.vao.render(moderngl.TRIANGLES, vertices=3 * part.count, first=3 * part.first)

    def release(self) -> None:
        self.prog.release()
