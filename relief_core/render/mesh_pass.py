"""Polygon meshes on the GPU, drawn into the same depth buffer as the reliefs."""

from __future__ import annotations

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.render.programs import program
from relief_core.render.textures import filtered
from relief_core.scene import Mesh


class MeshGPU:
    """One mesh's buffers. Positions are stored relative to the mesh's centre so float32
    keeps their precision far from the origin; the per-frame transform is float64."""

    def __init__(
        self, ctx: moderngl.Context, prog: moderngl.Program, mesh: Mesh, color_linear: bool = False
    ) -> None:
        self.mesh = mesh
        self.color_linear = color_linear
        lo, hi = mesh.bounds()
        self.anchor = (lo + hi) / 2.0
        uv = mesh.uv if mesh.uv is not None else np.zeros((len(mesh.vertices), 2), np.float32)
        data = np.concatenate(
            [(mesh.vertices - self.anchor).astype(np.float32), mesh.normals, mesh.colors, uv],
            axis=1,
        ).astype("f4")
        self.vbo = ctx.buffer(data.tobytes())
        self.ibo = ctx.buffer(mesh.faces.astype("i4").tobytes())
        self.vao = ctx.vertex_array(
            prog,
            [(self.vbo, "3f 3f 3f 2f", "in_pos", "in_normal", "in_color", "in_uv")],
            index_buffer=self.ibo,
            index_element_size=4,
        )
        self.texture: moderngl.Texture | None = None
        if mesh.texture is not None:
            h, w = mesh.texture.shape[:2]
            rgba = np.ones((h, w, 4), np.float32)
            rgba[:, :, :3] = mesh.texture
            self.texture = ctx.texture((w, h), 4, rgba, dtype="f4")
            self.texture.repeat_x = self.texture.repeat_y = False
            self.texture.build_mipmaps()

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo, self.texture):
            if o is not None:
                o.release()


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
            if "u_color_linear" in p:
                p["u_color_linear"].value = m.color_linear
            if "u_textured" in p:
                p["u_textured"].value = m.texture is not None
            if m.texture is not None:
                filtered(m.texture, mipmaps, anisotropy).use(0)
                p["u_texture"].value = 0
            m.vao.render(moderngl.TRIANGLES)

    def release(self) -> None:
        self.prog.release()
