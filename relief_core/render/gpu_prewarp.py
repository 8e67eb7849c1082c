"""Method ``offset-gpu``: the pre-warp itself on the GPU (compute shaders, OpenGL 4.3).

The paper's conclusion hoped for this and could not (no floating point on the GeForce3).
Pass 1 walks every padded source line in one invocation, pass 2 every canvas line, with
the CPU kernel's walker (``prewarp_walk.glsl`` is ``kernels._walker``'s), its interpolation
and threshold, and writes the offset map straight into the texture the fragment shader
reads: nothing is uploaded. On objects' faces pass 1 also lists what it lost
(``prewarp_lost.glsl``, the CPU's ``_overrun``) and a third shader draws it into the holes
(``prewarp_rescue.comp.glsl``, the CPU's ``_rescue``). Positions are float32 here (float64
on the CPU), which the tests bound at 1e-3 texel.
"""

from __future__ import annotations

import moderngl

from relief_core.prewarp import FaceWarp
from relief_core.render import constants
from relief_core.render.programs import compute_shader, set_uniform
from relief_core.render.textures import StreamTexture
from relief_core.warp_plan import WarpPlan

_GROUP = 64


def compute_supported(ctx: moderngl.Context) -> bool:
    return ctx.version_code >= 430


class GpuPrewarp:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.rows = compute_shader(ctx, "prewarp_rows.comp.glsl")
        self.columns = compute_shader(ctx, "prewarp_columns.comp.glsl")
        self.rescue = compute_shader(ctx, "prewarp_rescue.comp.glsl")
        self.close = compute_shader(ctx, "prewarp_close.comp.glsl")
        self.links = compute_shader(ctx, "prewarp_links.comp.glsl")
        self.brims = compute_shader(ctx, "prewarp_brims.comp.glsl")
        self._brims: moderngl.Buffer | None = None  # per canvas texel: its step brim
        self._who: moderngl.Buffer | None = None  # pass 1: what wrote each position
        self._came_from: moderngl.Buffer | None = None  # pass 2's record per texel
        self._runs_on: moderngl.Buffer | None = None
        self._inter: moderngl.Buffer | None = None
        self._lost: moderngl.Buffer | None = None  # pass 1's lost samples, 5 floats each
        self._nearest: moderngl.Buffer | None = None  # the rescue's depth per texel
        self._count = ctx.buffer(reserve=4)  # how many were lost
        self._lines: moderngl.Buffer | None = None  # a cross warp's per-line coefficients

    def _grown(self, buf: moderngl.Buffer | None, size: int) -> moderngl.Buffer:
        """``buf``, or a new buffer of at least ``size`` bytes when it is smaller."""
        if buf is None or buf.size < size:
            if buf is not None:
                buf.release()
            buf = self.ctx.buffer(reserve=max(size, 4))
        return buf

    def run(
        self,
        samples: moderngl.Buffer,
        shape: tuple[int, int],
        fw: FaceWarp,
        plan: WarpPlan,
        thr: float,
        target: StreamTexture,
        rescue: bool = False,
    ) -> bool:
        """Pre-warp one face's offset samples (an SSBO of the padded (u_s, v_s, d) grid of
        ``shape`` = (H+2, W+2)) into ``target`` as ``plan`` says — the pass order, the
        sheets' splits and the source lines that can reach the (view-cut) canvas, decided
        once for the CPU and the GPU alike (``warp_plan``); returns whether it is stored
        transposed (the texture holds pass 2's lines as its rows, as on the CPU).
        ``rescue``: draw what pass 1 lost into the holes it left (an object's face; see
        ``cpu_prewarp.Prewarper.run``)."""
        cross = fw.cross
        assert fw.k3 > 0.0 or cross is not None, "the GPU walk is for faces seen from the front"
        h2, w2 = shape
        cv = fw.canvas
        k = fw.coeffs
        kx, ky = (k.k1, k.k3), (k.k3 - k.k2, k.k3)
        columns_first = plan.columns_first
        if columns_first:  # lines are source columns, samples down them
            n, stride, texels, k_this, k_other = h2, (1, w2), (fw.height, fw.width), ky, kx
        else:
            n, stride, texels, k_this, k_other = w2, (w2, 1), (fw.width, fw.height), kx, ky
        length, length2 = plan.positions1, plan.positions2
        origin, shifts = (plan.origin1, plan.origin2), (plan.shift1, plan.shift2)
        if cross is not None:  # per source line: where its samples go (prewarp.CrossPlane)
            self._lines = self._grown(self._lines, cross.lines.size * 4)
            self._lines.write(cross.lines.astype("f4").tobytes())
            self._lines.bind_to_storage_buffer(constants.BIND_LINES)
        line0, line1 = plan.lines
        rescue = rescue and cross is None  # (onto a neighbour's plane pass 1 loses nothing)
        walked = line1 - line0
        splits = (plan.split1, min(max(plan.split2 - line0, 0), walked))
        target.ensure(length2, length)  # a texture row per pass-2 line
        inter, capacity = self._buffers(walked, n, length, length2, rescue)
        big = 1e30  # GLSL has no portable infinity: "join everything"
        r = self.rows
        for name, value in (
            ("u_lines", walked),
            ("u_line0", line0),
            ("u_n", n),
            ("u_length", length),
            ("u_stride", stride),
            ("u_texels", texels[0]),
            ("u_texels2", texels[1]),
            ("u_k", k_this),
            ("u_k2", k_other),
            ("u_origin", origin),
            ("u_inv_pitch", 1.0 / cv.pitch),
            ("u_k3", k.k3),
            ("u_base", k.base),
            ("u_min_den", k.min_den),
            ("u_threshold", min(thr, big)),
            ("u_split", splits[0]),
            ("u_shift", shifts[0]),
            ("u_along", 1 if columns_first else 0),
            ("u_rescue", bool(rescue)),
            ("u_lost_capacity", capacity),
            ("u_cross", cross is not None),
            ("u_d_min", cross.d_min if cross is not None else 0.0),
        ):
            set_uniform(r, name, value)
        samples.bind_to_storage_buffer(constants.BIND_SAMPLES)
        inter.bind_to_storage_buffer(constants.BIND_INTER)
        self._who.bind_to_storage_buffer(constants.BIND_WHO)
        if rescue:
            assert self._lost is not None
            self._lost.bind_to_storage_buffer(constants.BIND_LOST)
            self._count.bind_to_storage_buffer(constants.BIND_LOST_COUNT)
        r.run(max((walked + _GROUP - 1) // _GROUP, 1))
        self.ctx.memory_barrier()
        c = self.columns
        for name, value in (
            ("u_lines", length),
            ("u_n", walked),
            ("u_length", length2),
            ("u_threshold", min(thr, big)),
            ("u_split", splits[1]),
            ("u_shift", shifts[1]),
        ):
            set_uniform(c, name, value)
        assert target.texture is not None
        target.texture.bind_to_image(constants.IMAGE_OFFSET_MAP, read=False, write=True)
        c["u_offset_map"].value = 0
        self._came_from.bind_to_storage_buffer(constants.BIND_CAME_FROM)
        self._runs_on.bind_to_storage_buffer(constants.BIND_RUNS_ON)
        c.run((length + _GROUP - 1) // _GROUP)
        self.ctx.memory_barrier()
        if rescue:
            self._rescue(length, length2, shifts[1], capacity, target)
            self._close(length2, length, min(thr, big), target)
        self._encode_links(length2, length, target)
        # Stored transposed when pass 2 walked canvas columns (always onto a neighbour's plane).
        return cross is not None or not columns_first

    def _buffers(
        self, walked: int, n: int, length: int, length2: int, rescue: bool
    ) -> tuple[moderngl.Buffer, int]:
        """The passes' storage buffers, grown to this face: the intermediate image (returned)
        and each texel's writer, the pass-2 links' records, the lost samples' list (with
        ``rescue``; its capacity returned)."""
        self._inter = inter = self._grown(self._inter, max(walked, 1) * length * 5 * 4)
        self._who = self._grown(self._who, max(walked, 1) * length * 4)
        self._came_from = self._grown(self._came_from, length * length2 * 4)
        self._runs_on = self._grown(self._runs_on, length * length2 * 4)
        capacity = max(walked, 1) * n
        if rescue:
            self._lost = self._grown(self._lost, capacity * 5 * 4)
            self._count.clear()
        return inter, capacity

    def _rescue(
        self, lines: int, length: int, shift: float, capacity: int, target: StreamTexture
    ) -> None:
        """Draw pass 1's lost samples into the offset map's holes, nearest first."""
        self._nearest = self._grown(self._nearest, lines * length * 4)
        self._nearest.clear(lines * length * 4, chunk=b"\xff\xff\xff\xff")  # all ones
        p = self.rescue
        for name, value in (
            ("u_lines", lines),
            ("u_length", length),
            ("u_shift", shift),
            ("u_lost_capacity", capacity),
        ):
            set_uniform(p, name, value)
        assert self._lost is not None and target.texture is not None
        self._lost.bind_to_storage_buffer(constants.BIND_LOST)
        self._count.bind_to_storage_buffer(constants.BIND_LOST_COUNT)
        self._nearest.bind_to_storage_buffer(constants.BIND_NEAREST)
        target.texture.bind_to_image(constants.IMAGE_OFFSET_MAP, read=True, write=True)
        p["u_offset_map"].value = 0
        # Each invocation strides over the list (its length stays on the GPU).
        groups = min((capacity + _GROUP - 1) // _GROUP, 64)
        for stage in (0, 1):
            p["u_stage"].value = stage
            p.run(groups)
            self.ctx.memory_barrier()

    def _close(self, positions: int, lines: int, thr: float, target: StreamTexture) -> None:
        """Fill the offset map's pinholes between joined neighbours (kernels.close_pinholes)."""
        p = self.close
        set_uniform(p, "u_size", (positions, lines))
        set_uniform(p, "u_threshold", thr)
        assert target.texture is not None
        target.texture.bind_to_image(constants.IMAGE_OFFSET_MAP, read=True, write=True)
        p["u_offset_map"].value = 0
        assert self._nearest is not None
        self._nearest.bind_to_storage_buffer(constants.BIND_NEAREST)
        p.run((positions + 7) // 8, (lines + 7) // 8)
        self.ctx.memory_barrier()

    def step_brims(self, target: StreamTexture, source: moderngl.Texture, thr: float) -> None:
        """A face's sheets' brims at steps, written into the offset map ``run`` left in
        ``target`` (step_brims.brims); ``source``: its depth texture, with where its sheets
        end."""
        assert target.texture is not None
        positions, lines = target.size
        self._brims = self._grown(self._brims, positions * lines * 16)
        p = self.brims
        set_uniform(p, "u_size", (positions, lines))
        set_uniform(p, "u_threshold", min(thr, 1e30))
        target.texture.bind_to_image(constants.IMAGE_OFFSET_MAP, read=True, write=True)
        p["u_offset_map"].value = 0
        source.use(constants.UNIT_REFINE_DEPTH)
        p["u_source"].value = constants.UNIT_REFINE_DEPTH
        self._brims.bind_to_storage_buffer(constants.BIND_BRIMS)
        for stage in (0, 1):
            p["u_stage"].value = stage
            p.run((positions + 7) // 8, (lines + 7) // 8)
            self.ctx.memory_barrier()

    def _encode_links(self, positions: int, lines: int, target: StreamTexture) -> None:
        """Which neighbours each texel shows one sheet with, into its coverage
        (``kernels.encode_line``)."""
        p = self.links
        set_uniform(p, "u_size", (positions, lines))
        assert target.texture is not None and self._came_from is not None
        target.texture.bind_to_image(constants.IMAGE_OFFSET_MAP, read=True, write=True)
        p["u_offset_map"].value = 0
        self._came_from.bind_to_storage_buffer(constants.BIND_CAME_FROM)
        assert self._runs_on is not None
        self._runs_on.bind_to_storage_buffer(constants.BIND_RUNS_ON)
        p.run((positions + 7) // 8, (lines + 7) // 8)
        self.ctx.memory_barrier()

    def release(self) -> None:
        for o in (
            self.rows,
            self.columns,
            self.rescue,
            self.close,
            self.links,
            self.brims,
            self._brims,
            self._who,
            self._came_from,
            self._runs_on,
            self._inter,
            self._lost,
            self._nearest,
            self._count,
            self._lines,
        ):
            if o is not None:
                o.release()
