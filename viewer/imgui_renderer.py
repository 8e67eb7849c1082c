"""Draws Dear ImGui's draw data with moderngl (imgui-bundle ≥ 1.92 texture protocol).

moderngl-window's renderer (3.1.1) fails on imgui-bundle ≥ 1.92 — its ``ImFontAtlas`` has
no ``get_tex_data_as_rgba32`` any more — so this is ours:
the renderer owns ImGui's textures (``renderer_has_textures``: create, update, destroy on
request), and leaves ``renderer_has_vtx_offset`` unset since moderngl has no base-vertex
draw. Each command is drawn with ``first=idx_offset, vertices=elem_count`` under its
scissor, y flipped and scaled to the framebuffer.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import moderngl
import numpy as np
from imgui_bundle import imgui

_SHADERS = Path(__file__).parent / "shaders"
_VERT_SIZE = imgui.VERTEX_SIZE  # ImDrawVert: pos 2f, uv 2f, col 4 bytes (20)
_IDX_SIZE = imgui.INDEX_SIZE  # ImDrawIdx: imgui-bundle builds it 32-bit (4)


class ImGuiRenderer:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = ctx.program(
            vertex_shader=(_SHADERS / "imgui.vert.glsl").read_text(),
            fragment_shader=(_SHADERS / "imgui.frag.glsl").read_text(),
        )
        self.vbo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self.ibo = ctx.buffer(reserve=1 << 15, dynamic=True)
        self.vao = ctx.vertex_array(
            self.prog,
            [(self.vbo, "2f 2f 4f1", "in_pos", "in_uv", "in_color")],
            index_buffer=self.ibo,
            index_element_size=_IDX_SIZE,
        )
        self._textures: dict[int, moderngl.Texture] = {}  # GL name → texture (ImGui's and users')
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures

    def register(self, texture: moderngl.Texture) -> imgui.ImTextureRef:
        """Make a moderngl texture usable in imgui.image()."""
        self._textures[texture.glo] = texture
        return imgui.ImTextureRef(texture.glo)

    def unregister(self, texture: moderngl.Texture) -> None:
        self._textures.pop(texture.glo, None)

    def _service_textures(self, draw_data: imgui.ImDrawData) -> None:
        for tex in draw_data.textures:
            status = tex.status
            if status in (imgui.ImTextureStatus.want_create, imgui.ImTextureStatus.want_updates):
                pixels = np.asarray(tex.get_pixels_array(), dtype=np.uint8)
                comps = 4 if tex.format == imgui.ImTextureFormat.rgba32 else 1
                size = (tex.width, tex.height)
                old = self._textures.get(tex.get_tex_id())
                if old is None or old.size != size:
                    if old is not None:
                        self._textures.pop(old.glo, None)
                        old.release()
                    gl_tex = self.ctx.texture(size, comps, pixels.tobytes())
                    if comps == 1:
                        gl_tex.swizzle = "111R"  # alpha-only atlas: white with alpha
                    gl_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
                    self._textures[gl_tex.glo] = gl_tex
                    tex.set_tex_id(gl_tex.glo)
                else:
                    old.write(pixels.tobytes())
                tex.set_status(imgui.ImTextureStatus.ok)
            elif status == imgui.ImTextureStatus.want_destroy and tex.unused_frames > 0:
                gl_tex = self._textures.pop(tex.get_tex_id(), None)
                if gl_tex is not None:
                    gl_tex.release()
                tex.set_tex_id(0)
                tex.set_status(imgui.ImTextureStatus.destroyed)

    def render(self, draw_data: imgui.ImDrawData, framebuffer: moderngl.Framebuffer) -> None:
        self._service_textures(draw_data)
        io = imgui.get_io()
        dw, dh = io.display_size
        sx, sy = io.display_framebuffer_scale
        fw, fh = int(dw * sx), int(dh * sy)
        if fw == 0 or fh == 0:
            return
        framebuffer.viewport = (0, 0, fw, fh)
        framebuffer.use()
        ctx = self.ctx
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = (
            moderngl.SRC_ALPHA,
            moderngl.ONE_MINUS_SRC_ALPHA,
            moderngl.ONE,
            moderngl.ONE_MINUS_SRC_ALPHA,
        )
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        proj = np.array([[2 / dw, 0, 0, -1], [0, -2 / dh, 0, 1], [0, 0, -1, 0], [0, 0, 0, 1]], "f4")
        self.prog["u_proj"].write(proj.T.tobytes())
        self.prog["u_texture"].value = 0
        for dl in draw_data.cmd_lists:
            vb, ib = dl.vtx_buffer, dl.idx_buffer
            vbytes = ctypes.string_at(vb.data_address(), vb.size() * _VERT_SIZE)
            ibytes = ctypes.string_at(ib.data_address(), ib.size() * _IDX_SIZE)
            if len(vbytes) > self.vbo.size:
                self.vbo.orphan(len(vbytes) * 2)
            if len(ibytes) > self.ibo.size:
                self.ibo.orphan(len(ibytes) * 2)
            self.vbo.write(vbytes)
            self.ibo.write(ibytes)
            for cmd in dl.cmd_buffer:
                x0, y0, x1, y1 = cmd.clip_rect.x, cmd.clip_rect.y, cmd.clip_rect.z, cmd.clip_rect.w
                if x1 <= x0 or y1 <= y0:
                    continue
                tex = self._textures.get(cmd.get_tex_id())
                if tex is None:
                    continue
                tex.use(0)
                ctx.scissor = (
                    int(x0 * sx),
                    int(fh - y1 * sy),
                    int((x1 - x0) * sx),
                    int((y1 - y0) * sy),
                )
                self.vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset)
        ctx.scissor = None
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for t in self._textures.values():
            t.release()
        self._textures.clear()
        for o in (self.vao, self.vbo, self.ibo, self.prog):
            o.release()
