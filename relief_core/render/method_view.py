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

    def _target(
        self, i: int, size: tuple[int, int]
    ) -> tuple[moderngl.Texture, moderngl.Framebuffer]:
        """Picture ``i``'s texture and framebuffer, (re)made at ``size``."""
        if i < len(self._targets) and self._targets[i][0].size == size:
            return self._targets[i]
        tex = self.ctx.texture(size, 4)
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        target = (tex, self.ctx.framebuffer([tex]))
        if i < len(self._targets):
            old_tex, old_fbo = self._targets[i]
            old_fbo.release()
            old_tex.release()
            self._targets[i] = target
        else:
            self._targets.append(target)  # (pictures are asked for in order, 0 first)
        return target

    def update(
        self, renderer: Renderer, relief_index: int
    ) -> list[tuple[str, moderngl.Texture, tuple[int, int]]]:
        """(label, texture, size) for the relief's source colour and its pre-warp pictures;
        just the source when the relief was not pre-warped this frame."""
        color = renderer.source_color(relief_index)
        out: list[tuple[str, moderngl.Texture, tuple[int, int]]] = [
            ("source colour", color, color.size)
        ]
        last = renderer.last_prewarp(relief_index)
        if last is None:
            return out
        for n, (label, kind, source_name) in enumerate(_pictures(last.family, last.maps)):
            tex, fbo = self._target(n, last.canvas_size)
            fbo.use()
            self.ctx.viewport = (0, 0, *last.canvas_size)
            self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
            last.planes[1 if source_name == "plane1" else 0].use(0)
            read = last.normal if source_name == "normal" else last.color
            assert read is not None
            read.use(1)
            for name, value in (
                ("u_map", 0),
                ("u_color", 1),
                ("u_transposed", last.transposed),
                ("u_kind", kind),
                ("u_depth_channel", 3 if len(last.maps) == 2 else 0),
            ):
                set_uniform(self.prog, name, value)
            self.vao.render(moderngl.TRIANGLES, vertices=3)
            out.append((label, tex, last.canvas_size))
        return out

    def release(self) -> None:
        for tex, fbo in self._targets:
            fbo.release()
            tex.release()
        self.vao.release()
        self.prog.release()
