"""One relief's GPU side: its source maps as textures, and the per-method things a frame
keeps from one frame to the next (pre-warpers, upload textures, the padded samples)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import moderngl
import numpy as np

from relief_core import lod
from relief_core.cpu_prewarp import Prewarper
from relief_core.edge_reach import flat_reaches, packed
from relief_core.normals import depth_slopes, normal_map
from relief_core.prewarp import FaceWarp
from relief_core.render.textures import StreamTexture
from relief_core.scene import Relief
from relief_core.step_brims import BrimSource, source_table
from relief_core.warp_plan import WarpPlan, plan_warp

# Which upload textures of a relief hold a method's pre-warp: (family, maps warped).
PlaneKey = tuple[str, tuple[str, ...]]
Level = tuple[int, str]  # a pyramid level and the rule it was made by; (0, "") the relief


def maps_key(relief: Relief) -> tuple[object, ...]:
    """What a relief's ``SourceMaps`` depend on: its arrays (the same objects, as an object's
    copies share them), how they are stored, and the shape of its axes (lengths and angles,
    which its derived normals and slopes follow), not where it stands or how it is turned."""
    axes = np.array([relief.u_axis, relief.v_axis, relief.depth_axis], np.float64)
    gram = tuple(np.round(axes @ axes.T, 12).ravel())
    arrays = (relief.color, relief.depth, relief.mask, relief.normal, relief.edge_reach)
    flags = (relief.color_bits, relief.color_is_linear, relief.normal_bits, relief.closed)
    return (*(id(a) for a in arrays), *flags, *gram)


class SourceMaps:
    """A relief's maps on the GPU and its level-0 pre-warpers: what depends on its texels
    alone, made once for every relief placed from the same maps (a crowd's copies of an
    object held every copy's own: 17.9 GB resident at 256 objects)."""

    def __init__(self, ctx: moderngl.Context, relief: Relief) -> None:
        self.ctx = ctx
        self.relief = relief
        self.color = _rgba_texture(
            ctx, relief.color, relief.color_bits <= 8 and not relief.color_is_linear
        )
        self.normal: moderngl.Texture | None = None  # made when a mode first needs it
        self.depth: moderngl.Texture | None = None
        self.edge_reaches = False  # (whether depth's A holds where flat sheets end)
        self.flat_reach: np.ndarray | None = None  # (those ends: edge_reach.flat_reaches)
        self.brim_source: BrimSource | None = None  # (step_brims.source_table)
        self.normal_map: np.ndarray | None = None
        self.prewarpers: dict[PlaneKey, Prewarper] = {}
        self.samples_buffers: dict[Level, moderngl.Buffer] = {}

    def release(self) -> None:
        self.color.release()
        for t in (self.normal, self.depth, *self.samples_buffers.values()):
            if t is not None:
                t.release()


class ReliefGPU:
    """One relief's textures and pre-warpers (each made on first use by a method); those of
    its maps alone (``maps``) it shares with every relief placed from the same ones."""

    def __init__(
        self, ctx: moderngl.Context, relief: Relief, maps: SourceMaps | None = None
    ) -> None:
        self.ctx = ctx
        self.relief = relief
        self.maps = SourceMaps(ctx, relief) if maps is None else maps
        self._owns_maps = maps is None
        self.color = self.maps.color
        # By plane key and level of detail, (level, rule), beyond level 0 (the maps').
        self._prewarpers: dict[tuple[PlaneKey, Level], Prewarper] = {}
        self._samples_buffers: dict[Level, moderngl.Buffer] = {}
        # The pyramid (lod.py), made a level at a time as views need them: level 0 is the
        # relief with its stored normal map, each next one ``lod.coarser``.
        self._pyramids: dict[str, list[Relief]] = {}  # by rule
        self._levels_scaled: dict[tuple[int, float, str], Relief] = {}
        self.top_level = lod.levels(relief)
        # What the last frame drew: its planes' key and the maps its mode read.
        self.last_key: PlaneKey | None = None
        self.last_maps: tuple[str, ...] = ()
        self.planes: dict[PlaneKey, list[StreamTexture]] = {}
        # The warp its upload textures hold now, for frames that may keep it (warp_reuse).
        self.kept: KeptWarp | None = None
        # A face draws one method per frame, so its methods share upload textures by
        # (plane, components): each grows to the largest canvas once, not once per method.
        self._streams: dict[tuple[int, int], StreamTexture] = {}
        self._scaled: tuple[float, Relief] | None = None

    def at_depth_scale(self, scale: float) -> Relief:
        """The relief with its depth scaled (Relief.with_depth_scale), made once per scale."""
        if self._scaled is None or self._scaled[0] != scale:
            self._scaled = (scale, self.relief.with_depth_scale(scale))
        return self._scaled[1]

    def level(self, k: int, scale: float, rule: str = "sheet") -> Relief:
        """Level k of the relief's pyramid (0: the relief) made by ``rule`` (lod.coarser),
        at depth scale ``scale``; each made once."""
        if k == 0:
            return self.at_depth_scale(scale)
        pyramid = self._pyramids.setdefault(rule, [])
        if not pyramid:
            pyramid.append(dataclasses.replace(self.relief, normal=self.normal_map()))
        while len(pyramid) <= k:
            pyramid.append(lod.coarser(pyramid[-1], rule))
        if (k, scale, rule) not in self._levels_scaled:
            if len(self._levels_scaled) > 4 * (lod.MAX_LEVEL + 1):
                self._levels_scaled.clear()  # (the depth scale is being dragged)
            self._levels_scaled[k, scale, rule] = pyramid[k].with_depth_scale(scale)
        return self._levels_scaled[k, scale, rule]

    def normal_map_at(self, k: int, rule: str = "sheet") -> np.ndarray:
        """The stored normal map of level k (level 0: ``normal_map``)."""
        if k == 0:
            return self.normal_map()
        normal = self.level(k, 1.0, rule).normal
        assert normal is not None  # (the pyramid is made from the stored map)
        return normal

    def depth_texture(self) -> moderngl.Texture:
        """The depth as a filtered texture, for the ray-marching peers and the refinement
        (8 where empty: deeper than the slab, so a ray never meets it); an object's face's
        also holds its tangent planes' slopes (``normals.depth_slopes``), in G and B, which
        its contour pixels tilt lone texels' sheets by, and in A where its sheets end between
        texel centres (``edge_reach.packed``; sheet_refine.glsl)."""
        m = self.maps
        if m.depth is None:
            r = self.relief
            h, w = r.depth.shape
            d = r.depth if r.mask is None else np.where(r.mask, r.depth, 8.0)
            data = d[:, :, None]
            if r.closed:
                slopes = depth_slopes(r, self.normal_map())
                data = np.concatenate([data, slopes], axis=2)
                reach = flat_reaches(r, slopes)
                m.flat_reach = reach
                m.edge_reaches = reach is not None
                if reach is not None:
                    data = np.concatenate([data, packed(reach)[:, :, None]], axis=2)
            data = np.ascontiguousarray(data, "f4")
            m.depth = self.ctx.texture((w, h), data.shape[2], data, dtype="f4")
            m.depth.filter = (moderngl.LINEAR, moderngl.LINEAR)
            m.depth.repeat_x = m.depth.repeat_y = False
        return m.depth

    def brim_source(self) -> BrimSource:
        """The source texels' depths and flat sheet ends, as the step brims read them
        (``step_brims.source_table``; an object's face)."""
        m = self.maps
        if m.brim_source is None:
            self.depth_texture()
            r = self.relief
            m.brim_source = source_table(r.depth, r.mask, m.flat_reach)
        return m.brim_source

    def flat_reach(self) -> np.ndarray | None:
        """Where its flat sheets end between texel centres (``edge_reach.flat_reaches``: H×W×4
        texels along +x, −x, +y, −y, FAR where unknown); None where none is known."""
        self.depth_texture()
        return self.maps.flat_reach

    def edge_reaches(self) -> bool:
        """Whether the depth texture says where its flat sheets end (edge_reach.py): none
        where no sheet is flat at its edge (a smooth body's), and its draw skips them."""
        self.depth_texture()
        return self.maps.edge_reaches

    def normal_map(self) -> np.ndarray:
        """The stored (tangent-space) normal map: the file's, or derived from depth."""
        if self.maps.normal_map is None:
            self.maps.normal_map = normal_map(self.relief)
        return self.maps.normal_map

    def normal_texture(self) -> moderngl.Texture:
        m = self.maps
        if m.normal is None:
            # 8-bit normals (an image's, or derived ones, quantised): RGBA8 holds them
            # exactly, and is filtered faster than floats; 16-bit or float ones keep floats.
            r = self.relief
            m.normal = _rgba_texture(
                self.ctx, self.normal_map(), r.normal is None or r.normal_bits <= 8
            )
        return m.normal

    def stream(self, plane: int, components: int) -> StreamTexture:
        if (plane, components) not in self._streams:
            self._streams[(plane, components)] = StreamTexture(self.ctx, components)
        return self._streams[(plane, components)]

    def samples_buffer(self, level: Level, make: Callable[[], np.ndarray]) -> moderngl.Buffer:
        """A storage buffer of ``make()``'s samples of a level, made once (offset-gpu's)."""
        buffers = self.maps.samples_buffers if level == (0, "") else self._samples_buffers
        if level not in buffers:
            buffers[level] = self.ctx.buffer(make().tobytes())
        return buffers[level]

    def prewarper(self, key: PlaneKey, level: Level, make: Callable[[], Prewarper]) -> Prewarper:
        """The CPU pre-warper for ``key`` at a level of the pyramid, made once; the upload
        textures, one per plane, are the key's at every level (a face draws one a frame)."""
        # (Level 0's is the maps' alone: a run keeps nothing of one relief for the next.)
        if level == (0, ""):
            if key not in self.maps.prewarpers:
                self.maps.prewarpers[key] = make()
            pw = self.maps.prewarpers[key]
        else:
            if (key, level) not in self._prewarpers:
                self._prewarpers[key, level] = make()
            pw = self._prewarpers[key, level]
        if key not in self.planes:
            self.planes[key] = [self.stream(i, len(p)) for i, p in enumerate(pw.planes)]
        return pw

    def release(self) -> None:
        """Its own textures; the shared maps too if it made them (else their maker's)."""
        if self._owns_maps:
            self.maps.release()
        for t in self._samples_buffers.values():
            t.release()
        for t in self._streams.values():
            t.release()


@dataclass(frozen=True)
class KeptWarp:
    """What a relief's upload textures hold: the warp made for ``fw`` under ``key`` (the
    method, its planes, the level and every setting that shapes a warp), stored
    ``transposed`` or not."""

    key: tuple[object, ...]
    fw: FaceWarp
    transposed: bool


@dataclass(frozen=True)
class Face:
    """One relief as this frame's eye sees it (a face view, made once per face per frame
    by Renderer._view_face): which, its GPU side, the relief at the frame's depth scale and
    the level of detail it is pre-warped from, its pre-warp for this eye, the eye, and the
    maps the mode reads of it. The eye-relative geometry every stage asks for is worked
    out once, on first use."""

    index: int
    gpu: ReliefGPU
    relief: Relief  # the pyramid's level ``level``: what the pre-warp and its canvas use
    fw: FaceWarp
    eye: np.ndarray
    maps: tuple[str, ...]  # the source maps the frame's mode reads (settings.maps_for)
    level: int = 0
    rule: str = "sheet"  # how that level was made (lod.coarser)

    @cached_property
    def plane_origin(self) -> np.ndarray:
        """Where the plane it is warped onto has (s, t) = (0, 0), world units."""
        return self.fw.plane_origin(self.relief)

    @cached_property
    def quad(self) -> np.ndarray:
        """(4, 3): the drawn canvas quad's corners relative to the eye (FaceWarp.
        quad_from_eye's order)."""
        return self.fw.quad_from_eye(self.relief, self.eye)

    @cached_property
    def cut_quad(self) -> np.ndarray:
        """(4, 3): the pre-warped canvas' corners (the view may have cut it), eye-relative."""
        return self.fw.quad_from_eye(self.relief, self.eye, drawn=False)

    @cached_property
    def plane_distance(self) -> float:
        """The eye's distance to the plane it is drawn on."""
        return self.fw.plane_distance(self.relief, self.eye)

    @property
    def level_key(self) -> Level:
        """Which of the relief's pre-warpers and sample buffers serve this level."""
        return (self.level, self.rule) if self.level else (0, "")

    @cached_property
    def plan(self) -> WarpPlan:
        """How its pre-warp goes this frame, decided once for whichever executor runs it
        (the CPU's or the GPU's)."""
        return plan_warp(self.fw, "auto", self.relief.extent.lines)


def _rgba_texture(ctx: moderngl.Context, rgb: np.ndarray, eight_bit: bool) -> moderngl.Texture:
    """An RGB map as a mip-mapped, clamped RGBA texture (RGBA8 when 8 bits hold it)."""
    h, w = rgb.shape[:2]
    rgba = np.ones((h, w, 4), np.float32)
    rgba[:, :, :3] = rgb
    if eight_bit:
        tex = ctx.texture((w, h), 4, np.round(rgba * 255.0).astype(np.uint8), dtype="f1")
    else:
        tex = ctx.texture((w, h), 4, rgba, dtype="f4")
    tex.repeat_x = tex.repeat_y = False
    tex.build_mipmaps()
    return tex
