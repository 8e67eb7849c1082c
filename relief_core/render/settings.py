"""What a frame is asked to draw: the method, the mode and every option of both."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from relief_core.lod import RULES
from relief_core.render import registry
from relief_core.render.shading import EYE_MODELS, MODES, ShadingOptions, maps_needed
from relief_core.render.textures import STORAGES
from relief_core.scene import LightMapSpec, Relief


@dataclass
class RenderSettings:
    mode: str = "gouraud"
    method: str = field(default_factory=registry.default)
    join_threshold: float | None = None  # None: each relief's own (a [[relief]] joins all)
    depth_tables: bool = False  # the paper's quantised-depth tables instead of exact floats
    depth_scale: float = 1.0  # scales every depth_axis (a viewer control)
    hidden: set[int] = field(default_factory=set)  # indices of reliefs not drawn
    eye_model: str = "per-pixel"  # or "constant": the paper's constant eye vector
    reflect_mix: float = 1.0  # reflection: 1 the environment alone, 0 the lit colour
    shininess: float = 32.0  # normal mode: Blinn-Phong exponent
    specular: float = 0.4  # normal mode: highlight strength
    lightmap_source: str | None = None  # None: the scene's [lightmap]
    lightmap_exponent: float | None = None
    offset_storage: str = "f32"  # the offset map's texture: f32, f16, u16 or u8 (STORAGES)
    view_limited: bool = True  # pre-warp only the canvas part the view frustum can see
    # Skip an object (or [[relief]] quad) whose hull nearer surface already hides, by
    # occlusion queries between batches of groups drawn nearest first (occlusion.py):
    # exact, so on by default; off draws every group in one batch.
    occlusion_culling: bool = True
    # Opt-in: pre-warp each object (all its faces and layers) or relief quad from the level
    # of detail its canvases need (lod.py). Off by default: it saves CPU only far away, and
    # there a relief quad's edges move with the coarser texel (the courtyard at 8x its
    # distance: 1.3 dB against the mesh; the bundled objects lose nothing, but the figure
    # flickers 4x more) (`relief bench lod`, docs/speed.md "Levels of detail").
    lod: bool = False
    lod_rule: str = "sheet"  # how a coarser level's depth is made (lod.RULES)
    # The coarsest level used keeps this many canvas texels a pixel: 4 (a canvas is
    # coarsened only where it has 16 a pixel or more at full resolution) costs least
    # accuracy against the mesh for what it saves (docs/speed.md "Levels of detail").
    lod_texels_per_pixel: float = 4.0
    adaptive_grid: bool = False  # opt-in: the canvas grid from the face's on-screen size
    # A face keeps its last pre-warp while no point of it would be drawn more than this many
    # pixels from where a fresh warp would draw it (warp_reuse.py); 0: only while the eye
    # has not moved, which changes nothing in the picture (the viewer's default). None:
    # every frame warps every face (what a benchmark of one view must time).
    reuse_pixels: float | None = None
    rescue: bool = True  # objects: draw what the first pass loses into the holes it leaves
    # For comparison: tell a fold from one sheet by how far apart neighbours' coordinates
    # are (dependent_read.glsl's span rule), not by the links the warp recorded.
    span_rule: bool = False
    # Mip-mapped reads of the colour and normal maps (False: bilinear alone), anisotropic up
    # to `anisotropy` (None: the driver's default, textures.default_anisotropy).
    mipmaps: bool = True
    anisotropy: float | None = None
    march_steps: int = 32  # the peers' linear search (POM: at grazing angles)
    march_min_steps: int = 8  # POM, looking straight down
    binary_steps: int = 6  # relief mapping's binary search
    # offset, offset-gpu, software's depth: steps along each pixel's ray from the offset
    # map's guess to the height field (refine.glsl); 0 is the paper's method exactly.
    offset_refine: int = 4
    # offset, offset-gpu: an object's face casts each contour pixel's ray against its
    # sheets in source space (sheet_refine.glsl), placing contours to the sub-texel; False:
    # contours where the warp's canvas texels leave them.
    sheet_contours: bool = True
    # offset, offset-gpu: an object's face's sheets end half a texel past their last sample
    # at a step as well (step_brims.py), written into the offset map after the warp.
    step_brims: bool = True
    # The pre-warping methods: an object whose box holds the eye, and an object's face
    # whose warp plane is much nearer the eye than its samples, are drawn as height-field
    # meshes (render/relief_mesh.py); False: pre-warped as before (for comparison).
    face_meshes: bool = True

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; modes: {', '.join(MODES)}")
        registry.method_class(self.method)  # (raises ValueError naming the methods there are)
        if not (math.isfinite(self.depth_scale) and self.depth_scale >= 0.0):
            raise ValueError(f"depth_scale must be finite and >= 0, got {self.depth_scale}")
        if self.reuse_pixels is not None and not (
            math.isfinite(self.reuse_pixels) and self.reuse_pixels >= 0.0
        ):
            raise ValueError(f"reuse_pixels must be finite and >= 0, got {self.reuse_pixels}")
        if self.offset_storage not in STORAGES:
            raise ValueError(f"unknown storage {self.offset_storage!r}: {', '.join(STORAGES)}")
        if self.lod_rule not in RULES:
            raise ValueError(f"unknown level-of-detail rule {self.lod_rule!r}: {', '.join(RULES)}")
        if self.eye_model not in EYE_MODELS:
            raise ValueError(f"unknown eye model {self.eye_model!r}: {', '.join(EYE_MODELS)}")

    def maps_for(self, relief: Relief) -> tuple[str, ...]:
        """The source maps this frame's mode reads of ``relief``: an object's face is lit by
        its normals in gouraud, and reads them in every mode — which face wins where two
        draw the surface is told by them (surface.glsl, write_depth), and a two-sided one's
        tell which side faces the eye."""
        maps = maps_needed(self.mode, self.reflect_mix, relief.closed)
        if (relief.closed or relief.two_sided) and "normal" not in maps:
            maps = (*maps, "normal")
        return maps

    def shading(self, scene_lightmap: LightMapSpec) -> ShadingOptions:
        lm = dataclasses.replace(scene_lightmap)
        if self.lightmap_source is not None:
            lm.source = self.lightmap_source
        if self.lightmap_exponent is not None:
            lm.exponent = self.lightmap_exponent
        return ShadingOptions(
            self.mode, self.eye_model, self.reflect_mix, self.shininess, self.specular, lm
        )
