"""Pictures of the pre-warp of one relief in the last frame: its offset map, the colour
read through it, or the software method's pre-warped image — drawn on the GPU from the
textures the frame used, so looking costs no extra CPU warp."""

from __future__ import annotations

import moderngl

from relief_core.render.programs import program, set_uniform
from relief_core.render.renderer import Renderer


def _pictures(method: str, maps: tuple[str, ...]) -> list[tuple[str, int, str]]:
    """(label, kind, source) of each picture: kind as in method_view.frag.glsl; source
    "plane0"/"plane1" (a pre-warped texture) or a source map read through the offset map."""
    if method == "offset":
        out = [("offset map (u, v, d)", 0, "plane0")]
        out += [("colour through it", 1, "color")] if "color" in maps else []
        out += [("normals through it", 1, "normal")] if "normal" in maps else []
        return out
    first = "pre-warped normals" if maps == ("normal",) else "pre-warped colour"
    out = [(first, 2, "plane0")]
    if len(maps) == 2:
        out.append(("pre-warped normals", 4, "plane1"))
    return [*out, ("pre-warped depth", 3, "plane1")]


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
        if warp is None or gpu.last_key is None:
            return out
        fw, warped = warp
        size = (fw.canvas.width, fw.canvas.height)
        method, maps = gpu.last_key[0], gpu.last_maps
        planes = gpu.planes[gpu.last_key]
        for n, (label, kind, source_name) in enumerate(_pictures(method, maps)):
            tex = self._target(n, size)
            fbo = self._targets[n][1]
            fbo.use()
            self.ctx.viewport = (0, 0, *size)
            self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
            source = planes[1 if source_name == "plane1" else 0].texture
            assert source is not None
            source.use(0)
            (gpu.normal_texture() if source_name == "normal" else gpu.color).use(1)
            for name, value in (
                ("u_map", 0),
                ("u_color", 1),
                ("u_transposed", warped.transposed),
                ("u_kind", kind),
                ("u_depth_channel", 3 if len(maps) == 2 else 0),
            ):
                set_uniform(self.prog, name, value)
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
