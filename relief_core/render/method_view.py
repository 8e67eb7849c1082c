"""Pictures of the pre-warp of one relief in the last frame: its offset map, the colour
read through it, or the software method's pre-warped image — drawn on the GPU from the
textures the frame used, so looking costs no extra CPU warp."""

from __future__ import annotations

import moderngl

from relief_core.render.programs import program
from relief_core.render.renderer import Renderer

_KINDS = {
    "offset": [("offset map (u, v, d)", 0), ("pre-warped colour", 1)],
    "software": [("pre-warped image", 2), ("pre-warped depth", 3)],
}


class MethodView:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = program(ctx, "fullscreen.vert.glsl", "method_view.frag.glsl")
        self.vao = ctx.vertex_array(self.prog, [])
        self._targets: list[tuple[moderngl.Texture, moderngl.Framebuffer]] = []

    def _target(self, i: int, size: tuple[int, int]) -> moderngl.Texture:
        while len(self._targets) <= i:
            self._targets.append((None, None))  # type: ignore[arg-type]
        tex, fbo = self._targets[i]
        if tex is None or tex.size != size:
            if tex is not None:
                fbo.release()
                tex.release()
            tex = self.ctx.texture(size, 4)
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            fbo = self.ctx.framebuffer([tex])
            self._targets[i] = (tex, fbo)
        return tex

    def update(
        self, renderer: Renderer, relief_index: int, method: str
    ) -> list[tuple[str, moderngl.Texture, tuple[int, int]]]:
        """(label, texture, size) for the relief's source colour and its pre-warp pictures;
        just the source when the relief was not pre-warped this frame."""
        gpu = renderer.relief_gpu(relief_index)
        out: list[tuple[str, moderngl.Texture, tuple[int, int]]] = [
            ("source colour", gpu.color, gpu.color.size)
        ]
        warp = next(((fw, w) for i, fw, w in renderer.last_warps if i == relief_index), None)
        if warp is None or method not in gpu.planes:
            return out
        fw, warped = warp
        size = (fw.canvas.width, fw.canvas.height)
        planes = gpu.planes[method]
        for n, (label, kind) in enumerate(_KINDS[method]):
            tex = self._target(n, size)
            fbo = self._targets[n][1]
            fbo.use()
            self.ctx.viewport = (0, 0, *size)
            self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
            source = planes[1 if kind == 3 else 0].texture
            assert source is not None
            source.use(0)
            gpu.color.use(1)
            for name, value in (
                ("u_map", 0),
                ("u_color", 1),
                ("u_transposed", warped.transposed),
                ("u_kind", kind),
            ):
                if name in self.prog:  # GLSL drops uniforms a program does not use
                    self.prog[name].value = value
            self.vao.render(moderngl.TRIANGLES, vertices=3)
            out.append((label, tex, size))
        return out

    def release(self) -> None:
        for tex, fbo in self._targets:
            if tex is not None:
                fbo.release()
                tex.release()
        self.vao.release()
        self.prog.release()
