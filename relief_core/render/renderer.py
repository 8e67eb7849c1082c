"""The relief renderer: one frame, top to bottom, on any moderngl context.

camera → for each visible relief: k1..k3, epipole, enlarged canvas → CPU two-pass
warp → offset map (or, for ``software``, the pre-warped colour) → upload → draw the
canvas quad → fragment: fetch (u_s, v_s, d), sample the maps there, rebuild the 3-D
point, shade, write gl_FragDepth.

It draws into whatever framebuffer is bound — the window's or an offscreen one — so
the viewer and headless rendering share every line of drawing code.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from relief_core.camera import Camera, perspective
from relief_core.kernels import (
    COVERAGE,
    Prewarper,
    Warped,
    Workspace,
    edge_padded,
    masked_depth,
    offset_samples,
    rescued_by_default,
)
from relief_core.meshes import heightfield_mesh
from relief_core.normals import normal_map, tangent_frame
from relief_core.prewarp import (
    FaceWarp,
    clip_canvas,
    depth_table,
    face_warp,
    frustum_footprint,
    grid_for_view,
    seen_edge_on,
)
from relief_core.render.gpu_prewarp import GpuPrewarp, compute_supported
from relief_core.render.mesh_pass import MeshGPU, MeshPass
from relief_core.render.programs import program, set_uniform
from relief_core.render.shading import (
    EYE_MODELS,
    MODES,
    Shading,
    ShadingOptions,
    maps_needed,
)
from relief_core.render.textures import (
    STORAGES,
    StreamTexture,
    default_anisotropy,
    filtered,
)
from relief_core.scene import BoxObject, CubeMap, Light, LightMapSpec, Mesh, Relief, Scene

METHODS = ("offset", "software", "mesh", "relief-mapping", "pom", "offset-gpu")
OFFSET_METHODS = ("offset", "offset-gpu")  # the same offset map, pre-warped on CPU or GPU
PREWARPED = (*OFFSET_METHODS, "software")
PEERS = {"relief-mapping": 0, "pom": 1}  # per-pixel ray marching: no pre-warp at all
# What a user picks from: the viewer lists these, later methods add themselves here.
METHOD_HELP = {
    "offset": "hardware-assisted: CPU pre-warps an offset map, GPU dependent reads",
    "software": "CPU pre-warps the colour itself; GPU only texture-maps it",
    "mesh": "polygon ground truth: the source mesh of baked objects, a dense height-field "
    "mesh of each relief",
    "relief-mapping": "peer: per-pixel linear + binary search of the height field "
    "(Policarpo, Oliveira & Comba 2005)",
    "pom": "peer: parallax occlusion mapping, steps by N·V, linear intersection (Tatarchuk 2006)",
    "offset-gpu": "the offset map pre-warped on the GPU by compute shaders (the step the "
    "paper hoped for), nothing uploaded",
}
_BIG = 1e30  # GLSL has no portable infinity: "join everything" as a huge threshold
# The height field the refinement steps against: a unit beside the maps (0-2) and the cube
# maps (shading.ENV_UNIT and after).
REFINE_DEPTH_UNIT = 6


@dataclass
class RenderSettings:
    mode: str = "gouraud"
    method: str = "offset"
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
    adaptive_grid: bool = False  # opt-in: the canvas grid from the face's on-screen size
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
    refine_steps: int = 6  # relief mapping's binary search
    # offset, offset-gpu, software's depth: steps along each pixel's ray from the offset
    # map's guess to the height field (refine.glsl); 0 is the paper's method exactly.
    offset_refine: int = 4

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; modes: {', '.join(MODES)}")
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; methods: {', '.join(METHODS)}")
        if not (math.isfinite(self.depth_scale) and self.depth_scale >= 0.0):
            raise ValueError(f"depth_scale must be finite and >= 0, got {self.depth_scale}")
        if self.offset_storage not in STORAGES:
            raise ValueError(f"unknown storage {self.offset_storage!r}: {', '.join(STORAGES)}")
        if self.eye_model not in EYE_MODELS:
            raise ValueError(f"unknown eye model {self.eye_model!r}: {', '.join(EYE_MODELS)}")

    def maps(self, closed: bool = False) -> tuple[str, ...]:
        """The source maps this frame's mode reads (on an object's face, ``closed``)."""
        return maps_needed(self.mode, self.reflect_mix, closed)

    def shading(self, scene_lightmap: LightMapSpec) -> ShadingOptions:
        lm = dataclasses.replace(scene_lightmap)
        if self.lightmap_source is not None:
            lm.source = self.lightmap_source
        if self.lightmap_exponent is not None:
            lm.exponent = self.lightmap_exponent
        return ShadingOptions(
            self.mode, self.eye_model, self.reflect_mix, self.shininess, self.specular, lm
        )


@dataclass
class FrameStats:
    prewarp_ms: float = 0.0
    upload_ms: float = 0.0
    draw_ms: float = 0.0
    # The CPU pre-warp's stages summed over the faces (Warped.stage_ms): pass 1 (with the
    # listing of what it loses), pass 2, the rescue's drawing.
    pass1_ms: float = 0.0
    pass2_ms: float = 0.0
    rescue_ms: float = 0.0
    faces: int = 0  # pre-warped and drawn
    culled: int = 0  # seen from behind their capture plane
    canvas_texels: int = 0
    lightmap_ms: float = 0.0  # rebuilding the light map (0 when it was reused)
    gpu_ms: float | None = None  # the draw's GPU time from a timer query, where there is one


class _ReliefGPU:
    """One relief's textures and pre-warpers (built on first use by a method)."""

    def __init__(self, ctx: moderngl.Context, relief: Relief) -> None:
        self.ctx = ctx
        self.relief = relief
        h, w = relief.depth.shape
        rgba = np.ones((h, w, 4), np.float32)
        rgba[:, :, :3] = relief.color
        if relief.color_bits <= 8 and not relief.color_is_linear:
            data = np.round(rgba * 255.0).astype(np.uint8)
            self.color = ctx.texture((w, h), 4, data, dtype="f1")
        else:
            self.color = ctx.texture((w, h), 4, rgba, dtype="f4")
        self.color.repeat_x = self.color.repeat_y = False
        self.color.build_mipmaps()
        self.normal: moderngl.Texture | None = None  # made when a mode first needs it
        self._depth_tex: moderngl.Texture | None = None
        self._samples_buffer: moderngl.Buffer | None = None
        self._normal_map: np.ndarray | None = None
        self._prewarpers: dict[tuple[str, tuple[str, ...]], Prewarper] = {}
        # What the last frame drew: its planes' key and the maps its mode read.
        self.last_key: tuple[str, tuple[str, ...]] | None = None
        self.last_maps: tuple[str, ...] = ()
        self.planes: dict[tuple[str, tuple[str, ...]], list[StreamTexture]] = {}
        # A face draws one method per frame, so its methods share upload textures by
        # (plane, components): each grows to the largest canvas once, not once per method.
        self._streams: dict[tuple[int, int], StreamTexture] = {}
        self._scaled: tuple[float, Relief] | None = None

    def at_depth_scale(self, scale: float) -> Relief:
        """The relief with its depth scaled (Relief.with_depth_scale), made once per scale."""
        if self._scaled is None or self._scaled[0] != scale:
            self._scaled = (scale, self.relief.with_depth_scale(scale))
        return self._scaled[1]

    def depth_texture(self) -> moderngl.Texture:
        """The depth as a filtered texture, for the ray-marching peers (8 where empty: deeper
        than the slab, so a ray never meets it)."""
        if self._depth_tex is None:
            r = self.relief
            h, w = r.depth.shape
            d = r.depth if r.mask is None else np.where(r.mask, r.depth, 8.0)
            self._depth_tex = self.ctx.texture((w, h), 1, np.ascontiguousarray(d, "f4"), dtype="f4")
            self._depth_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._depth_tex.repeat_x = self._depth_tex.repeat_y = False
        return self._depth_tex

    def normal_map(self) -> np.ndarray:
        """The stored (tangent-space) normal map: the file's, or derived from depth."""
        if self._normal_map is None:
            self._normal_map = normal_map(self.relief)
        return self._normal_map

    def normal_texture(self) -> moderngl.Texture:
        if self.normal is None:
            h, w = self.relief.depth.shape
            rgba = np.ones((h, w, 4), np.float32)
            rgba[:, :, :3] = self.normal_map()
            if self.relief.normal is None or self.relief.normal_bits <= 8:
                # 8-bit normals (an image's, or derived ones, quantised): RGBA8 holds them
                # exactly, and is filtered faster than floats.
                data = np.round(rgba * 255.0).astype(np.uint8)
                self.normal = self.ctx.texture((w, h), 4, data, dtype="f1")
            else:  # a 16-bit or float normal map: keep its precision
                self.normal = self.ctx.texture((w, h), 4, rgba, dtype="f4")
            self.normal.repeat_x = self.normal.repeat_y = False
            self.normal.build_mipmaps()
        return self.normal

    @staticmethod
    def key(method: str, maps: tuple[str, ...]) -> tuple[str, tuple[str, ...]]:
        """The offset map serves every mode, pre-warped on the CPU or the GPU; `software`
        warps the maps the mode reads."""
        return ("offset", ()) if method in OFFSET_METHODS else (method, maps)

    def _stream(self, plane: int, components: int) -> StreamTexture:
        if (plane, components) not in self._streams:
            self._streams[(plane, components)] = StreamTexture(self.ctx, components)
        return self._streams[(plane, components)]

    def offset_samples_buffer(self) -> moderngl.Buffer:
        """The padded (u_s, v_s, d) samples as a storage buffer, for offset-gpu (made once)."""
        if self._samples_buffer is None:
            r = self.relief
            self._samples_buffer = self.ctx.buffer(offset_samples(r.depth, r.mask).tobytes())
            self.planes.setdefault(self.key("offset-gpu", ()), [self._stream(0, 4)])
        return self._samples_buffer

    def prewarper(self, method: str, maps: tuple[str, ...]) -> Prewarper:
        key = self.key(method, maps)
        if key not in self._prewarpers:
            r = self.relief
            if method == "offset":
                # (u_s, v_s, d, coverage): the offset map.
                pw = Prewarper(offset_samples(r.depth, r.mask), 2, [[0, 1, 2, COVERAGE]])
            else:
                # One warp carrying every map the mode reads, and d: pre-warped images.
                d = masked_depth(r.depth, r.mask)[:, :, None]
                parts = [r.color] if "color" in maps else []
                parts += [self.normal_map()] if "normal" in maps else []
                samples = edge_padded(np.concatenate([*parts, d], axis=2))
                dch = samples.shape[2] - 1
                planes = [[0, 1, 2, COVERAGE], [3, 4, 5, 6] if dch == 6 else [3]]
                pw = Prewarper(samples, dch, planes)
            self._prewarpers[key] = pw
            self.planes[key] = [self._stream(i, len(p)) for i, p in enumerate(pw.planes)]
        return self._prewarpers[key]

    def release(self) -> None:
        self.color.release()
        for t in (self.normal, self._depth_tex, self._samples_buffer):
            if t is not None:
                t.release()
        for t in self._streams.values():
            t.release()


class Renderer:
    """Draws a scene's reliefs with the chosen method and mode into the bound framebuffer."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs = {
            "offset": program(ctx, "relief.vert.glsl", "relief_offset.frag.glsl"),
            "software": program(ctx, "relief.vert.glsl", "relief_software.frag.glsl"),
            "march": program(ctx, "relief.vert.glsl", "relief_march.frag.glsl"),
        }
        self._gpu_prewarp: GpuPrewarp | None = None  # made when offset-gpu first draws
        self.gpu_prewarp_note = ""  # why offset-gpu fell back to the CPU, if it did
        self._vbo = ctx.buffer(reserve=4 * 5 * 4)
        self._vaos = {
            k: ctx.vertex_array(
                p,
                [(self._vbo, "3f 2f", "in_pos_eye", "in_canvas")]
                if "in_canvas" in p
                else [(self._vbo, "3f 8x", "in_pos_eye")],  # (the peers march, no canvas)
            )
            for k, p in self._programs.items()
        }
        self._reliefs: list[_ReliefGPU] = []
        self._shading = Shading(ctx)
        self._workspace = Workspace()  # the frame's pre-warp memory, shared by every face
        # GPU time of the draw, where the driver has timer queries that mean something.
        # llvmpipe's answered 0.01 ms for a 12 ms draw (its "GPU" is the CPU, working at
        # ctx.finish): there the finish-timed draw is the GPU time.
        self._timer: moderngl.Query | None = None
        renderer_name = str(ctx.info.get("GL_RENDERER", "")).lower()
        if not any(k in renderer_name for k in ("llvmpipe", "softpipe", "swrast")):
            try:
                self._timer = ctx.query(time=True)
            except Exception:  # moderngl raises plain Exception types
                self._timer = None
        self._lightmap_spec = LightMapSpec()
        self.anisotropy = default_anisotropy(ctx)
        self._mesh_pass = MeshPass(ctx)
        self._meshes: list[MeshGPU] = []  # the scene's [[mesh]] geometry, drawn by every method
        self._truth: list[MeshGPU] | None = None  # the `mesh` method's, built on first use
        self._object_truth: list[MeshGPU] | None = None
        self._truth_scale = 1.0
        self._truth_scene: Scene | None = None
        # The last frame's pre-warps, for whoever wants to look at them (the viewer).
        self.last_warps: list[tuple[int, FaceWarp, Warped]] = []

    # --- scene -------------------------------------------------------------------------------

    def set_reliefs(self, reliefs: list[Relief]) -> None:
        for r in self._reliefs:
            r.release()
        self._reliefs = [_ReliefGPU(self.ctx, r) for r in reliefs]
        self._release_truth()

    def set_scene(self, scene: Scene) -> None:
        """Reliefs (the [[relief]] quads and every object's faces), meshes, ground truth."""
        self.set_reliefs(scene.all_reliefs())
        for m in self._meshes:
            m.release()
        self._meshes = [self._mesh_pass.upload(item.mesh) for item in scene.meshes]
        self._truth_scene = scene
        self.set_lighting(scene.environment, scene.lightmap)

    def set_lighting(self, environment: CubeMap | None, lightmap: LightMapSpec) -> None:
        """The environment cube map (None: the procedural sky) and how light maps are made."""
        self._shading.set_environment(environment)
        self._lightmap_spec = lightmap

    @property
    def shading(self) -> Shading:
        """The cube maps in use (the environment, the last light map)."""
        return self._shading

    def _gpu_prewarper(self) -> GpuPrewarp | None:
        """The compute-shader pre-warp, or None (and one line saying so) without GL 4.3."""
        if self._gpu_prewarp is None and not self.gpu_prewarp_note:
            if compute_supported(self.ctx):
                self._gpu_prewarp = GpuPrewarp(self.ctx)
            else:
                self.gpu_prewarp_note = (
                    f"offset-gpu: compute shaders need OpenGL 4.3, this context has "
                    f"{self.ctx.version_code / 100:.1f}; pre-warping on the CPU instead"
                )
                print(f"relief: {self.gpu_prewarp_note}", file=sys.stderr)
        return self._gpu_prewarp

    def _prewarp_on_gpu(
        self, gpu: _ReliefGPU, relief: Relief, fw: FaceWarp, settings: RenderSettings
    ) -> Warped:
        assert self._gpu_prewarp is not None
        samples = gpu.offset_samples_buffer()
        h, w = relief.depth.shape
        target = gpu.planes[gpu.key("offset-gpu", ())][0]
        thr = _threshold(relief, settings)
        transposed = self._gpu_prewarp.run(
            samples,
            (h + 2, w + 2),
            fw,
            thr,
            target,
            line_depths=relief.extent.lines,
            rescue=settings.rescue and rescued_by_default(thr),
        )
        return Warped(planes=[], transposed=transposed)

    def _release_truth(self) -> None:
        for m in (self._truth or []) + (self._object_truth or []):
            m.release()
        self._truth = self._object_truth = None

    def _ground_truth(self, depth_scale: float) -> list[MeshGPU]:
        """The `mesh` method's geometry, built the first time that method draws. The
        reliefs' height fields scale with the depth scale and are rebuilt when it changes;
        the objects' source meshes do not, and are loaded once."""
        scene = self._truth_scene
        if self._object_truth is None:
            meshes = map(object_truth_mesh, scene.objects if scene else [])
            self._object_truth = [self._mesh_pass.upload(m) for m in meshes if m is not None]
        if self._truth is not None and self._truth_scale != depth_scale:
            for m in self._truth:
                m.release()
            self._truth = None
        if self._truth is None:
            self._truth_scale = depth_scale
            reliefs = scene.reliefs if scene else []
            self._truth = [
                self._mesh_pass.upload(
                    heightfield_mesh(r.with_depth_scale(depth_scale)), r.color_is_linear
                )
                for r in reliefs
            ]
        return self._truth + self._object_truth

    def truth_triangles(self) -> int:
        """The triangles the `mesh` method draws (0 before it first has)."""
        return sum(len(m.mesh.faces) for m in (self._truth or []) + (self._object_truth or []))

    def relief_gpu(self, index: int) -> _ReliefGPU:
        return self._reliefs[index]

    def release(self) -> None:
        self.set_reliefs([])
        for m in self._meshes:
            m.release()
        self._mesh_pass.release()
        self._shading.release()
        if self._gpu_prewarp is not None:
            self._gpu_prewarp.release()
        for v in self._vaos.values():
            v.release()
        for p in self._programs.values():
            p.release()
        self._vbo.release()

    # --- one frame ---------------------------------------------------------------------------

    def render(self, camera: Camera, light: Light, settings: RenderSettings) -> FrameStats:
        stats = FrameStats()
        view = camera.view()
        rot = view[:3, :3]

        # 1. Which reliefs face the eye, and their pre-warp for this eye.
        faces: list[tuple[int, _ReliefGPU, Relief, FaceWarp]] = []
        for i, gpu in enumerate(self._reliefs if settings.method != "mesh" else []):
            if i in settings.hidden:
                continue
            relief = gpu.at_depth_scale(settings.depth_scale)
            grid = 1.0
            if settings.adaptive_grid and settings.method in PREWARPED:
                grid = grid_for_view(relief, camera.eye, _pixels_per_radian(camera))
            fw = face_warp(relief, camera.eye, grid=grid)
            if fw is not None and settings.view_limited:
                fw = _view_limited(fw, relief, camera)
            if fw is None or (
                fw.cross is None and seen_edge_on(relief, camera.eye, fw.plane_origin(relief))
            ):
                stats.culled += 1
                continue
            faces.append((i, gpu, relief, fw))

        # 2. CPU pre-warp of each visible face into its canvas (offset map or image); the
        # ray-marching peers skip it and the upload.
        t0 = time.perf_counter()
        self._workspace.new_frame()
        warped: list[Warped | None] = []
        for _, gpu, relief, fw in faces:
            stats.canvas_texels += fw.canvas.width * fw.canvas.height
            if settings.method in PEERS:
                warped.append(None)
                continue
            if settings.method == "offset-gpu" and self._gpu_prewarper() is not None:
                warped.append(self._prewarp_on_gpu(gpu, relief, fw, settings))
                continue
            table = depth_table(fw.coeffs) if settings.depth_tables else None
            pw = gpu.prewarper(
                "offset" if settings.method in OFFSET_METHODS else settings.method,
                settings.maps(relief.closed),
            )
            warped.append(
                pw.run(
                    fw,
                    _threshold(relief, settings),
                    table,
                    workspace=self._workspace,
                    rescue=None if settings.rescue else False,
                )
            )
        if settings.method == "offset-gpu":
            self.ctx.finish()  # the GPU's pre-warp is this stage's time
        t1 = time.perf_counter()
        for result in warped:
            if result is not None:
                stats.pass1_ms += result.stage_ms[0]
                stats.pass2_ms += result.stage_ms[1]
                stats.rescue_ms += result.stage_ms[2]

        # 3. Upload (nothing for offset-gpu: the GPU wrote the offset maps in place).
        for (_, gpu, relief, _), result in zip(faces, warped, strict=True):
            if result is None:
                continue
            maps = settings.maps(relief.closed)
            gpu.last_key, gpu.last_maps = gpu.key(settings.method, maps), maps
            if not result.planes:
                continue
            storage = settings.offset_storage if settings.method in OFFSET_METHODS else "f32"
            for tex, data in zip(gpu.planes[gpu.last_key], result.planes, strict=True):
                tex.write(data, storage)
        t2 = time.perf_counter()
        self.last_warps = [
            (i, fw, w) for (i, _, _, fw), w in zip(faces, warped, strict=True) if w is not None
        ]

        # 4. Draw each face's canvas quad; the fragment shader does the rest. Polygons share
        # the depth buffer: the scene's meshes always, the ground truth for method `mesh`.
        # The cube maps the mode reads are made first (the light map when its light moved).
        shading = settings.shading(self._lightmap_spec)
        self._shading.prepare(light, shading)
        stats.lightmap_ms = self._shading.lightmap_ms
        meshes = self._meshes + (
            self._ground_truth(settings.depth_scale) if settings.method == "mesh" else []
        )
        proj = perspective(camera.fov, camera.aspect, *self._clip_planes(camera, faces, meshes))
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        with self._timer if self._timer is not None else contextlib.nullcontext():
            if meshes:
                self._shading.apply(self._mesh_pass.prog, camera, light, shading)
                self._mesh_pass.draw(
                    meshes, camera, proj, settings.mipmaps, self._anisotropy(settings)
                )
            if faces:
                prog = self._programs[_program_of(settings.method)]
                self._shading.apply(prog, camera, light, shading)
                self._draw_faces(prog, faces, warped, settings, camera, proj, rot)
        self.ctx.finish()
        t3 = time.perf_counter()
        if self._timer is not None:
            stats.gpu_ms = self._timer.elapsed / 1e6
        stats.prewarp_ms = (t1 - t0) * 1e3
        stats.upload_ms = (t2 - t1) * 1e3
        stats.draw_ms = (t3 - t2) * 1e3
        stats.faces = len(faces)
        return stats

    def _draw_faces(
        self,
        prog: moderngl.Program,
        faces: list[tuple[int, _ReliefGPU, Relief, FaceWarp]],
        warped: list[Warped | None],
        settings: RenderSettings,
        camera: Camera,
        proj: np.ndarray,
        rot: np.ndarray,
    ) -> None:
        prog["u_proj"].write(proj.T.astype("f4").tobytes())
        set_uniform(prog, "u_depth_scale", settings.depth_scale)
        set_uniform(prog, "u_span_rule", settings.span_rule)
        if settings.method in PEERS:
            set_uniform(prog, "u_peer", PEERS[settings.method])
            set_uniform(prog, "u_steps", settings.march_steps)
            set_uniform(prog, "u_min_steps", min(settings.march_min_steps, settings.march_steps))
            set_uniform(prog, "u_refine_steps", settings.refine_steps)
        for (_, gpu, relief, fw), result in zip(faces, warped, strict=True):
            if result is not None:
                set_uniform(prog, "u_transposed", result.transposed)
            self._draw_face(prog, settings, gpu, relief, fw, camera, rot)

    def _anisotropy(self, settings: RenderSettings) -> float:
        return self.anisotropy if settings.anisotropy is None else settings.anisotropy

    def _draw_face(
        self,
        prog: moderngl.Program,
        settings: RenderSettings,
        gpu: _ReliefGPU,
        relief: Relief,
        fw: FaceWarp,
        camera: Camera,
        rot: np.ndarray,
    ) -> None:
        # Eye-space geometry, computed in float64 relative to the eye: precise at large
        # coordinates. The quad drawn is the whole canvas, also when the view cut it, on the
        # plane the face was warped onto.
        aniso = self._anisotropy(settings)
        u, v, d = rot @ relief.u_axis, rot @ relief.v_axis, rot @ relief.depth_axis
        w, h = fw.width, fw.height
        cv = fw.drawn_canvas
        texel_corners = ((-0.5, -0.5), (cv.width - 0.5, -0.5), (-0.5, cv.height - 0.5))
        texel_corners += ((cv.width - 0.5, cv.height - 0.5),)
        quad = fw.quad_from_eye(relief, camera.eye) @ rot.T
        corners = [[*p, col, row] for p, (col, row) in zip(quad, texel_corners, strict=True)]
        self._vbo.write(np.array(corners, dtype="f4").tobytes())
        n = np.cross(u, v)
        n = -n * math.copysign(1.0, float(np.dot(n, d))) / np.linalg.norm(n)
        thr = _threshold(relief, settings)
        set_uniform(prog, "u_normal_eye", tuple(n))
        # Onto a neighbour's plane the point at depth d on a pixel's ray is where the ray
        # meets the face's parallel plane at d: p = q (o·n + d f·n) / (q·n).
        o = rot @ (relief.origin - camera.eye)
        set_uniform(prog, "u_cross", fw.cross is not None)
        set_uniform(prog, "u_face_plane", (float(o @ n), float(d @ n)))
        # An object's overlapping faces: the most frontal wins the depth test (surface.glsl).
        texel = min(np.linalg.norm(relief.u_axis) / w, np.linalg.norm(relief.v_axis) / h)
        set_uniform(prog, "u_tie_bias", float(texel) if relief.closed else 0.0)
        set_uniform(prog, "u_canvas_size", (fw.canvas.width, fw.canvas.height))
        set_uniform(prog, "u_canvas_offset", fw.canvas_offset)
        set_uniform(prog, "u_threshold", min(thr, _BIG))
        set_uniform(prog, "u_color_linear", relief.color_is_linear)
        maps = settings.maps(relief.closed)
        # Gouraud lights an object by its baked normals: one surface, whichever face drew it.
        set_uniform(prog, "u_lit_by_normal", relief.closed)
        set_uniform(prog, "u_k3", fw.k3)
        set_uniform(prog, "u_base", fw.base)
        if "normal" in maps:
            # Tangent space → eye space, columns T, B, N (GLSL is column-major: write M^T).
            tbn = rot @ tangent_frame(relief)
            prog["u_tangent_eye"].write(tbn.T.astype("f4").tobytes())
        # Not on an object's face: measured on the figure over the view sphere, refining
        # within one sheet raised the pixels at a wrong depth from 2.5 to 3.7 %.
        refine = settings.offset_refine if settings.method in PREWARPED and not relief.closed else 0
        set_uniform(prog, "u_refine", refine)
        if settings.method in PEERS or refine > 0:
            # The march (peers) and the refinement (offset) step along the eye ray in the
            # relief's (s, t, d), against its height field.
            to_eye = np.column_stack([u, v, d])  # (s, t, d) → eye space, about the origin
            prog["u_tex_to_eye"].write(to_eye.T.astype("f4").tobytes())
            prog["u_eye_to_tex"].write(np.linalg.inv(to_eye).T.astype("f4").tobytes())
            set_uniform(prog, "u_origin_eye", tuple(o))
            set_uniform(prog, "u_refine_sheet", relief.closed)
            set_uniform(prog, "u_depth_min", relief.extent.d0)
        if refine > 0:
            _bind(prog, "u_depth", gpu.depth_texture(), REFINE_DEPTH_UNIT)
        if settings.method in PEERS:
            set_uniform(prog, "u_from_eye", fw.base > 0.0 or fw.cross is not None)
            _bind(prog, "u_depth", gpu.depth_texture(), 0)
            _bind(prog, "u_color", filtered(gpu.color, settings.mipmaps, aniso), 1)
            if "normal" in maps:
                _bind(prog, "u_normal", filtered(gpu.normal_texture(), settings.mipmaps, aniso), 2)
            self._vaos["march"].render(moderngl.TRIANGLE_STRIP)
            return
        planes = gpu.planes[gpu.key(settings.method, maps)]
        if settings.method in OFFSET_METHODS:
            set_uniform(prog, "u_texels", (float(w), float(h)))
            _bind(prog, "u_offset", planes[0].texture, 0)
            _bind(prog, "u_color", filtered(gpu.color, settings.mipmaps, aniso), 1)
            if "normal" in maps:
                _bind(prog, "u_normal", filtered(gpu.normal_texture(), settings.mipmaps, aniso), 2)
            # One canvas texel in source coordinates (u_s, v_s), along the canvas' axes: the
            # footprint the reads fall back on across a fold.
            set_uniform(
                prog, "u_canvas_texel", (fw.drawn_canvas.pitch / w, fw.drawn_canvas.pitch / h)
            )
            c = fw.canvas
            plain = ((c.ox + 0.5) / w, (c.oy + 0.5) / h, c.pitch / w, c.pitch / h)
            set_uniform(prog, "u_canvas_source", plain)
        else:
            set_uniform(prog, "u_texels", (float(w), float(h)))
            set_uniform(
                prog, "u_layout", 1 if len(maps) == 2 else (2 if maps == ("normal",) else 0)
            )
            _bind(prog, "u_image", planes[0].texture, 0)
            _bind(prog, "u_extra", planes[1].texture, 1)
        self._vaos[_program_of(settings.method)].render(moderngl.TRIANGLE_STRIP)

    def _clip_planes(
        self,
        camera: Camera,
        faces: list[tuple[_ReliefGPU, Relief, FaceWarp]],
        meshes: list[MeshGPU] | None = None,
    ) -> tuple[float, float]:
        """Near and far planes for this frame's geometry.

        Far: beyond every slab corner and canvas corner. Near: closer than any point of a
        drawn warp plane can be seen — such a point is at least the eye's distance h to
        that plane away, at most half the frustum's diagonal angle off the view axis — and
        closer than the surface rebuilt from it, which lies at 1 + k3 (d − base) times its
        distance: at least 1 on the capture plane, at least min_den on a plane beyond.
        """
        if not faces and not meshes:
            return 0.1, 100.0
        fwd = camera.forward()
        far = 0.0
        near = math.inf
        half_diag = math.atan(
            math.tan(math.radians(camera.fov) / 2.0) * math.hypot(1.0, camera.aspect)
        )
        for _, _, relief, fw in faces:
            pts = relief.corners()
            far = max(far, float(np.max((pts - camera.eye) @ fwd)))
            far = max(far, float(np.max(fw.quad_from_eye(relief, camera.eye, False) @ fwd)))
            dist = fw.plane_distance(relief, camera.eye)
            nearer = 1.0 if fw.base == 0.0 else min(fw.coeffs.min_den, 1.0)
            near = min(near, nearer * dist * math.cos(min(half_diag, math.radians(89.0))))
        for m in meshes or []:
            # Any point of a mesh is at least as far as its bounding box from the eye.
            lo, hi = m.mesh.bounds()
            corners = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            far = max(far, float(np.max((corners - camera.eye) @ fwd)))
            dist = float(np.linalg.norm(camera.eye - np.clip(camera.eye, lo, hi)))
            near = min(near, dist * math.cos(min(half_diag, math.radians(89.0))))
        far = max(far * 1.01, 1e-6)
        near = min(max(near * 0.5, far * 1e-6), far * 0.5)
        return near, far


def _pixels_per_radian(camera: Camera) -> float:
    return camera.height / 2.0 / math.tan(math.radians(camera.fov) / 2.0)


def _view_limited(fw: FaceWarp, relief: Relief, camera: Camera) -> FaceWarp | None:
    """The face's canvas cut to what the view frustum meets on the capture plane (a pixel
    reads the canvas where its own ray crosses the plane, and its neighbours); None when the
    face's canvas is entirely out of view."""
    if fw.cross is not None:
        return fw  # (a neighbour's plane: its canvas is about the face's size, never cut)
    box = frustum_footprint(relief, camera.eye, camera.corner_rays(), fw.plane_origin(relief))
    if box is None:
        return fw
    canvas = clip_canvas(fw.canvas, box)
    if canvas == fw.canvas:
        return fw  # the view sees all of it: no cut, so no search for the lines it needs
    return None if canvas is None else dataclasses.replace(fw, canvas=canvas, drawn=fw.canvas)


def _program_of(method: str) -> str:
    if method in PEERS:
        return "march"
    return "offset" if method in OFFSET_METHODS else method


def _threshold(relief: Relief, settings: RenderSettings) -> float:
    """The joining threshold in force: the viewer's override, else the relief's own."""
    return relief.join_threshold if settings.join_threshold is None else settings.join_threshold


def _bind(prog: moderngl.Program, name: str, tex: moderngl.Texture | None, unit: int) -> None:
    assert tex is not None
    tex.use(unit)
    set_uniform(prog, name, unit)


def object_truth_mesh(obj: BoxObject) -> Mesh | None:
    """The mesh an object was baked from, moved from its baked box into the object's box."""
    if obj.source_mesh is None or not obj.source_mesh.is_file():
        return None
    from relief_core.meshes import load_mesh

    mesh = load_mesh(obj.source_mesh)
    assert obj.baked_center is not None and obj.baked_size is not None
    # Baked box → unit-free box coordinates → the object's box, turned by its rotation.
    m = obj.rotation @ np.diag(obj.size / obj.baked_size)
    return mesh.transformed(m, obj.center - m @ obj.baked_center)
