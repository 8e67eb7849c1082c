"""The relief renderer: one frame, top to bottom, on any moderngl context.

camera → for each visible relief: k1..k3, epipole, enlarged canvas (prewarp.face_warp) →
the method's pre-warp (methods/: the CPU's two-pass warp into an offset map, or the
pre-warped colour, or compute shaders) → upload → draw the canvas quad → fragment: fetch
(u_s, v_s, d), sample the maps there, rebuild the 3-D point, shade, write gl_FragDepth.

It draws into whatever framebuffer is bound — the window's or an offscreen one — so
the viewer and headless rendering share every line of drawing code.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import moderngl
import numpy as np
from numba import get_num_threads

from relief_core.camera import Camera, perspective
from relief_core.cpu_prewarp import Warped, Workspace
from relief_core.lod import level_for
from relief_core.normals import tangent_frame
from relief_core.prewarp import (
    FaceWarp,
    clip_canvas,
    face_warp,
    frustum_footprint,
    grid_for_view,
    seen_edge_on,
)
from relief_core.render import registry
from relief_core.render.face_threads import FaceThreads, schedule
from relief_core.render.mesh_pass import MeshGPU, MeshPass
from relief_core.render.methods import Method
from relief_core.render.methods.base import threshold
from relief_core.render.occlusion import (
    OcclusionQueries,
    batches,
    groups_nearest_first,
    hull,
    outside_view,
)
from relief_core.render.programs import program, set_uniform
from relief_core.render.relief_gpu import Face, KeptWarp, ReliefGPU, maps_key
from relief_core.render.relief_mesh import MeshedFace, ReliefMeshPass
from relief_core.render.settings import RenderSettings
from relief_core.render.shading import Shading, ShadingOptions
from relief_core.render.textures import default_anisotropy
from relief_core.scene import CubeMap, Light, LightMapSpec, Relief, Scene
from relief_core.warp_reuse import still_serves

_BIG = 1e30  # GLSL has no portable infinity: "join everything" as a huge threshold
# How far, in the samples' own texels, an object's contour pixel searches for its sheet
# (sheet_refine.glsl's u_reach, measured there).
CONTOUR_REACH_TEXELS = 8.0
# And how many squares one window of that search may walk at the full resolution: both grow
# with a coarser level's spacing (sheet_refine.glsl's u_max_pieces).
CONTOUR_PIECES = 64
# An object's face whose warp squeezes its deepest samples below this (``_squeezed``) is
# drawn as its height field's mesh: its canvas would be 1/MIN_SQUEEZE times coarser on
# screen than those samples — an eye within about a third of the box's depth of the plane.
# The view sphere's eyes (3.07 bounding radii off) squeeze the figure's faces to 0.44 at
# the least (the top face's base from a corner direction): none is meshed there, and at
# 0.5 twenty of them were.
MIN_SQUEEZE = 0.25


@dataclass
class FrameStats:
    setup_ms: float = 0.0  # which faces the eye sees, their warps' coefficients and canvases
    prewarp_ms: float = 0.0
    upload_ms: float = 0.0
    # Before the draw: the cube maps the mode reads (a light map when its light moved) and
    # what a method builds on first use (the mesh truth's buffers).
    prepare_ms: float = 0.0
    draw_ms: float = 0.0
    # The CPU pre-warp's stages summed over the faces (Warped.stage_ms): pass 1 (with the
    # listing of what it loses), pass 2, the rescue's drawing. With faces warped a face a
    # thread (face_threads.py) the sums are of every thread's time: more than prewarp_ms.
    pass1_ms: float = 0.0
    pass2_ms: float = 0.0
    rescue_ms: float = 0.0
    faces: int = 0  # pre-warped and drawn
    # An object's reliefs drawn as their height fields' meshes (relief_mesh.py): the eye
    # inside its box, or their warp plane too near the eye (renderer._squeezed).
    meshed: int = 0
    culled: int = 0  # seen from behind their capture plane
    occluded: int = 0  # in a group whose hull nearer surface hides (occlusion.py)
    occlusion_ms: float = 0.0  # ordering the groups, their hulls and queries (with the wait)
    kept: int = 0  # drawn from their last pre-warp, which still serves this eye (warp_reuse)
    canvas_texels: int = 0
    lightmap_ms: float = 0.0  # rebuilding the light map (0 when it was reused)
    gpu_ms: float | None = None  # the draw's GPU time from a timer query, where there is one


@dataclass
class LastPrewarp:
    """One relief's pre-warp in the last frame, as the GPU holds it (for pictures of it)."""

    family: str  # "offset" (an offset map) or "software" (pre-warped maps)
    maps: tuple[str, ...]  # the source maps the mode read
    canvas_size: tuple[int, int]
    transposed: bool  # stored column by column
    planes: list[moderngl.Texture]
    color: moderngl.Texture  # the source maps, for reads through an offset map
    normal: moderngl.Texture | None


class Renderer:
    """Draws a scene's reliefs with the chosen method and mode into the bound framebuffer."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        # Each method on this context (its GL objects), made the first time a frame asks.
        self._methods: dict[str, Method] = {}
        self._vbo = ctx.buffer(reserve=4 * 5 * 4)
        # The canvas quad's program and vertex array per fragment shader, made on first use.
        self._quads: dict[
            tuple[str, tuple[str, ...]], tuple[moderngl.Program, moderngl.VertexArray]
        ] = {}
        self._reliefs: list[ReliefGPU] = []
        self._group_of: list[int] = []  # each relief's group (occlusion.py)
        self._groups: dict[int, list[int]] = {}
        self._hulls: dict[tuple[int, float], np.ndarray] = {}
        # (group, depth scale) → its box's origin and inverted frame (``_box_holds``).
        self._boxes: dict[tuple[int, float], tuple[np.ndarray, np.ndarray] | None] = {}
        self._occlusion = OcclusionQueries(ctx)
        self._shading = Shading(ctx)
        self._workspace = Workspace()  # the frame's pre-warp memory, shared by every face
        self._face_threads = FaceThreads()  # (or whole faces a thread, each its own memory)
        # The last frame's view and its faces (``_faces_for``): (key, faces, the reliefs
        # drawn as meshes, culled).
        self._last_views: tuple[tuple[object, ...], list[Face], list[MeshedFace], int] | None = None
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
        self._face_meshes: ReliefMeshPass | None = None  # (made when an eye first enters a box)
        self._meshes: list[MeshGPU] = []  # the scene's [[mesh]] geometry, drawn by every method
        self._scene: Scene | None = None
        # The last frame's pre-warps, for whoever wants to look at them (the viewer).
        self.last_warps: list[tuple[int, FaceWarp, Warped]] = []

    # --- scene -------------------------------------------------------------------------------

    def set_reliefs(self, reliefs: list[Relief], groups: list[int] | None = None) -> None:
        """The reliefs to draw; ``groups``: each one's group for occlusion culling (an
        object's faces and layers share one; None: each relief its own)."""
        for r in self._reliefs:
            r.release()
        # Reliefs placed from the same maps (an object's copies) share their textures and
        # level-0 pre-warpers: the first of them makes and releases them.
        first: dict[tuple[object, ...], ReliefGPU] = {}
        self._reliefs = []
        for r in reliefs:
            key = maps_key(r)
            maker = first.get(key)
            gpu = ReliefGPU(self.ctx, r, None if maker is None else maker.maps)
            first.setdefault(key, gpu)
            self._reliefs.append(gpu)
        self._group_of = list(range(len(reliefs))) if groups is None else list(groups)
        members: dict[int, list[int]] = {}
        for i, g in enumerate(self._group_of):
            members.setdefault(g, []).append(i)
        self._groups = members  # each group's reliefs, in the reliefs' order
        self._hulls = {}  # (group, depth scale) → hull, made on first use
        self._boxes = {}
        self._last_views = None
        for m in self._methods.values():
            m.forget_scene()
        if self._face_meshes is not None:
            self._face_meshes.forget_scene()

    def set_scene(self, scene: Scene) -> None:
        """Reliefs (the [[relief]] quads and every object's faces), meshes, ground truth."""
        groups = list(range(len(scene.reliefs)))
        for k, obj in enumerate(scene.objects):
            groups += [len(scene.reliefs) + k] * (len(obj.faces) + len(obj.layers))
        self.set_reliefs(scene.all_reliefs(), groups)
        for m in self._meshes:
            m.release()
        self._meshes = [self._mesh_pass.upload(item.mesh) for item in scene.meshes]
        self._scene = scene
        self.set_lighting(scene.environment, scene.lightmap)

    def set_lighting(self, environment: CubeMap | None, lightmap: LightMapSpec) -> None:
        """The environment cube map (None: the procedural sky) and how light maps are made."""
        self._shading.set_environment(environment)
        self._lightmap_spec = lightmap

    @property
    def shading(self) -> Shading:
        """The cube maps in use (the environment, the last light map)."""
        return self._shading

    def truth_triangles(self) -> int:
        """The triangles the methods draw of their own (the `mesh` truth's; 0 before it
        first has)."""
        return sum(m.triangles() for m in self._methods.values())

    def source_color(self, index: int) -> moderngl.Texture:
        """Relief ``index``'s colour map as a texture."""
        return self._reliefs[index].color

    def last_prewarp(self, index: int) -> LastPrewarp | None:
        """Relief ``index``'s pre-warp in the last frame (None: it was not pre-warped)."""
        gpu = self._reliefs[index]
        warp = next(((fw, w) for i, fw, w in self.last_warps if i == index), None)
        if warp is None or gpu.last_key is None:
            return None
        fw, warped = warp
        textures = [t.texture for t in gpu.planes[gpu.last_key] if t.texture is not None]
        normal = gpu.normal_texture() if "normal" in gpu.last_maps else None
        return LastPrewarp(
            gpu.last_key[0],
            gpu.last_maps,
            (fw.canvas.width, fw.canvas.height),
            warped.transposed,
            textures,
            gpu.color,
            normal,
        )

    def release(self) -> None:
        self.set_reliefs([])
        for m in self._meshes:
            m.release()
        self._mesh_pass.release()
        if self._face_meshes is not None:
            self._face_meshes.release()
        self._shading.release()
        for method in self._methods.values():
            method.release()
        for prog, vao in self._quads.values():
            vao.release()
            prog.release()
        self._vbo.release()
        self._occlusion.release()
        self._face_threads.release()

    def _method(self, name: str) -> Method:
        if name not in self._methods:
            self._methods[name] = registry.method_class(name)(self.ctx)
        return self._methods[name]

    # --- one frame ---------------------------------------------------------------------------

    def render(self, camera: Camera, light: Light, settings: RenderSettings) -> FrameStats:
        stats = FrameStats()
        method = self._method(settings.method)
        rot = camera.view()[:3, :3]

        # 1. Which reliefs the eye sees, and their pre-warp geometry for this eye (the last
        # frame's, when it had the same view and asks to keep what it can). A face whose
        # textures hold a warp that still serves this eye keeps it (warp_reuse). An object
        # whose box holds the eye, and an object's face whose warp plane is too near the eye
        # for its samples, are drawn as height-field meshes instead (``meshed``,
        # relief_mesh.py).
        t = time.perf_counter()
        faces, meshed = self._faces_for(camera, settings, method, stats)
        stats.meshed = len(meshed)
        stats.setup_ms = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        keys = [self._warp_key(method, face, settings) for face in faces]
        gain = _pixels_per_radian(camera) / math.cos(_half_diagonal(camera)) ** 2
        kept = {
            face.index: old
            for face, key in zip(faces, keys, strict=True)
            if (old := self._kept_warp(face, key, settings, camera, gain)) is not None
        }
        faces = [
            dataclasses.replace(f, fw=kept[f.index].fw) if f.index in kept else f for f in faces
        ]  # (a kept warp is drawn where it was warped)
        key_of = {face.index: key for face, key in zip(faces, keys, strict=True)}
        stats.prewarp_ms += (time.perf_counter() - t) * 1e3

        # 2. Before any draw: the cube maps the mode reads (the light map when its light
        # moved), the method's own polygons, and the planes that hold every drawn point.
        t = time.perf_counter()
        shading = settings.shading(self._lightmap_spec)
        self._shading.prepare(light, shading)
        stats.lightmap_ms = self._shading.lightmap_ms
        meshes = self._meshes + method.meshes(self._mesh_pass, self._scene, settings.depth_scale)
        near, far = self._clip_planes(camera, faces, meshes, meshed)
        proj = perspective(camera.fov, camera.aspect, near, far)
        stats.prepare_ms = (time.perf_counter() - t) * 1e3
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        anisotropy = self._anisotropy(settings)
        self._workspace.new_frame()
        self._face_threads.new_frame()
        self.last_warps = []

        # 3. The reliefs by groups (an object, a [[relief]] quad), nearest first, in
        # batches; a group that the depth drawn before its batch hides is skipped
        # (occlusion.py). Each batch: pre-warp each face into its canvas (an offset map or
        # images; the ray-marching peers have none), upload (nothing for offset-gpu: the
        # GPU wrote in place), draw each face's canvas quad — the fragment shader does the
        # rest — after the polygons with the first batch: they share the depth buffer.
        rounds = [[faces]]  # (culling off: one batch, every face)
        if settings.occlusion_culling:
            t = time.perf_counter()
            rounds = list(batches(groups_nearest_first(faces, self._group_of)))
            stats.occlusion_ms += (time.perf_counter() - t) * 1e3
        for k, batch in enumerate(rounds or [[]]):  # (the polygons alone: one round)
            if k > 0:
                t = time.perf_counter()
                seen = self._occlusion.visible(
                    [self._hull(self._group_of[g[0].index], settings) for g in batch],
                    camera.eye,
                    rot,
                    proj,
                    near,
                )
                stats.occluded += sum(len(g) for g, s in zip(batch, seen, strict=True) if not s)
                batch = [g for g, s in zip(batch, seen, strict=True) if s]
                stats.occlusion_ms += (time.perf_counter() - t) * 1e3
            # (In the frame's order within a batch: uploading the bundled scene's faces
            # nearest group first cost 2.6-5x the upload on llvmpipe, 0.9 -> 2.3-5 ms.)
            drawn = sorted((face for group in batch for face in group), key=lambda f: f.index)
            warped = self._prewarp(method, drawn, kept, settings, stats)
            self._upload(method, drawn, warped, kept, key_of, settings, stats)
            t = time.perf_counter()
            with self._gpu_timed(stats):
                if k == 0 and meshes:
                    self._shading.apply(self._mesh_pass.prog, camera, light, shading)
                    self._mesh_pass.draw(meshes, camera, proj, settings.mipmaps, anisotropy)
                if k == 0 and meshed:
                    mesh_pass = self._face_mesh_pass()
                    self._shading.apply(mesh_pass.prog, camera, light, shading)
                    ds, mip = settings.depth_scale, settings.mipmaps
                    mesh_pass.draw(meshed, camera, proj, ds, mip, anisotropy)
                self._draw_faces(method, drawn, warped, settings, camera, light, shading, proj)
            self.ctx.finish()
            stats.draw_ms += (time.perf_counter() - t) * 1e3
        return stats

    def _prewarp(
        self,
        method: Method,
        faces: list[Face],
        kept: dict[int, KeptWarp],
        settings: RenderSettings,
        stats: FrameStats,
    ) -> list[Warped | None]:
        """Each face's pre-warp (an empty one where it keeps its last), timed. On the CPU
        with more than one thread, whole faces go to the threads (face_threads.py)."""
        t = time.perf_counter()
        todo = [face for face in faces if face.index not in kept]
        jobs = [method.prepare_prewarp(face, settings) for face in todo]
        canvases = [face.fw.canvas.width * face.fw.canvas.height for face in todo]
        stats.canvas_texels += sum(canvases)
        threads = get_num_threads()
        groups = schedule(jobs, canvases, threads)
        if groups:
            warp = lambda f, ws: method.prewarp(f, settings, ws)  # noqa: E731
            fresh = self._face_threads.run(threads, todo, groups, warp)
        else:
            fresh = [method.prewarp(face, settings, self._workspace) for face in todo]
        method.finish_prewarp()
        made = dict(zip((face.index for face in todo), fresh, strict=True))
        warped: list[Warped | None] = []
        for face in faces:
            if face.index in kept:
                warped.append(Warped(planes=[], transposed=kept[face.index].transposed))
                stats.kept += 1
            else:
                warped.append(made[face.index])
        stats.prewarp_ms += (time.perf_counter() - t) * 1e3
        for result in warped:
            if result is not None:
                stats.pass1_ms += result.stage_ms[0]
                stats.pass2_ms += result.stage_ms[1]
                stats.rescue_ms += result.stage_ms[2]
        stats.faces += len(faces)
        return warped

    def _upload(
        self,
        method: Method,
        faces: list[Face],
        warped: list[Warped | None],
        kept: dict[int, KeptWarp],
        key_of: dict[int, tuple[object, ...]],
        settings: RenderSettings,
        stats: FrameStats,
    ) -> None:
        """The pre-warps into the faces' textures, timed; what they hold now is recorded,
        for the next frame (warp_reuse) and for pictures of it (last_prewarp)."""
        t = time.perf_counter()
        for face, result in zip(faces, warped, strict=True):
            if result is None:
                continue
            method.upload(face, result, settings)
            key = key_of[face.index]
            face.gpu.last_key, face.gpu.last_maps = key[1], face.maps
            if face.index not in kept:
                face.gpu.kept = KeptWarp(key, face.fw, result.transposed)
            self.last_warps.append((face.index, face.fw, result))
        stats.upload_ms += (time.perf_counter() - t) * 1e3

    def _draw_faces(
        self,
        method: Method,
        faces: list[Face],
        warped: list[Warped | None],
        settings: RenderSettings,
        camera: Camera,
        light: Light,
        shading: ShadingOptions,
        proj: np.ndarray,
    ) -> None:
        """Each face's canvas quad, with the method's program."""
        if not faces:
            return
        rot = camera.view()[:3, :3]
        anisotropy = self._anisotropy(settings)
        # One program a variant of the method's shader: a face whose contour pixels cast rays
        # (objects' faces, sheet_refine.glsl) takes the one that has that code; the others
        # never pay for it (llvmpipe runs a branch no pixel takes at a fifth of the draw).
        by_variant: dict[tuple[str, ...], list[tuple[Face, Warped | None]]] = {}
        for face, result in zip(faces, warped, strict=True):
            features = ("SHEET_CONTOURS",) if method.sheet_contours(face, settings) else ()
            by_variant.setdefault(features, []).append((face, result))
        for features, drawn in by_variant.items():
            prog, vao = self._quad(method, features)
            self._shading.apply(prog, camera, light, shading)
            prog["u_proj"].write(proj.T.astype("f4").tobytes())
            set_uniform(prog, "u_depth_scale", settings.depth_scale)
            set_uniform(prog, "u_span_rule", settings.span_rule)
            method.uniforms(prog, settings)
            for face, result in drawn:
                if result is not None:
                    set_uniform(prog, "u_transposed", result.transposed)
                self._face_geometry(prog, method, face, settings, camera, rot)
                method.bind(prog, face, settings, anisotropy)
                vao.render(moderngl.TRIANGLE_STRIP)

    def _face_mesh_pass(self) -> ReliefMeshPass:
        if self._face_meshes is None:
            self._face_meshes = ReliefMeshPass(self.ctx)
        return self._face_meshes

    @contextlib.contextmanager
    def _gpu_timed(self, stats: FrameStats) -> Iterator[None]:
        """The GPU time of what is drawn inside, added to the frame's (where the driver has
        timer queries that mean something)."""
        if self._timer is None:
            yield
            return
        with self._timer:
            yield
        stats.gpu_ms = (stats.gpu_ms or 0.0) + self._timer.elapsed / 1e6

    def _faces_for(
        self, camera: Camera, settings: RenderSettings, method: Method, stats: FrameStats
    ) -> tuple[list[Face], list[MeshedFace]]:
        """``_visible_faces``, or — with reuse asked for, and the camera and everything that
        chooses the faces as in the last frame — the last frame's (3.9 ms of face views a
        frame on the bundled scene, for a still eye)."""
        key = (
            camera.eye.tobytes(),
            camera.target.tobytes(),
            camera.up.tobytes(),
            camera.fov,
            camera.width,
            camera.height,
            method.name,
            frozenset(settings.hidden),
            settings.depth_scale,
            settings.view_limited,
            settings.adaptive_grid,
            settings.lod,
            settings.lod_rule,
            settings.lod_texels_per_pixel,
            settings.face_meshes,
        )
        last = self._last_views
        if settings.reuse_pixels is not None and last is not None and last[0] == key:
            stats.culled = last[3]
            faces = [dataclasses.replace(f, maps=settings.maps_for(f.relief)) for f in last[1]]
            return faces, last[2]
        faces, meshed = self._visible_faces(camera, settings, method, stats)
        # (A copy of the list: the frame replaces the faces that keep a warp; they are frozen.)
        self._last_views = (key, list(faces), meshed, stats.culled)
        return faces, meshed

    def _visible_faces(
        self, camera: Camera, settings: RenderSettings, method: Method, stats: FrameStats
    ) -> tuple[list[Face], list[MeshedFace]]:
        """The reliefs the eye sees (the others counted as culled), each as a face view;
        and, apart, those the method draws as meshes (``Method.draws_face_meshes``): every
        relief of an object whose box holds the eye, and an object's face whose warp would
        squeeze its samples (``_squeezed``)."""
        faces: list[Face] = []
        meshed: list[MeshedFace] = []
        rays = camera.corner_rays()  # (the view frustum's edges, for every face's cut)
        rot = camera.view()[:3, :3]
        for group, members in self._groups.items() if method.fragment is not None else []:
            shown = [i for i in members if i not in settings.hidden]
            if not shown:
                continue
            # An object whose box the view misses has no face in it (a lone relief: its own
            # cut, _view_limited, finds that as cheaply).
            if len(members) > 1 and outside_view(self._hull(group, settings), camera, rot):
                stats.culled += len(shown)
                continue
            meshing = method.draws_face_meshes and settings.face_meshes
            if len(members) > 1 and meshing and self._box_holds(group, settings, camera.eye):
                meshed += [self._meshed_face(i, settings, shown) for i in shown]
                continue
            seen: list[Face] = []
            views = [
                (i, self._view_face(i, self._reliefs[i], camera, settings, method, rays))
                for i in shown
            ]
            drawn = [i for i, face in views if face is not None]
            for i, face in views:
                if face is None:
                    stats.culled += 1
                elif meshing and face.relief.closed and _squeezed(face):
                    meshed.append(self._meshed_face(i, settings, drawn))
                else:
                    seen.append(face)
            if settings.lod and method.canvas and seen:
                seen = self._at_one_level(seen, camera, settings, method, rays)
            faces.extend(seen)
        return faces, meshed

    def _box_holds(self, group: int, settings: RenderSettings, eye: np.ndarray) -> bool:
        """Whether the eye is inside the group's box (its first relief's slab, which is an
        object's box), its frame inverted once per depth scale (a frame's check: 0.12 ms
        for the bundled scene's two objects with ``occlusion.holds``)."""
        key = (group, settings.depth_scale)
        if key not in self._boxes:
            r = self._reliefs[self._groups[group][0]].at_depth_scale(settings.depth_scale)
            frame = np.column_stack([r.u_axis, r.v_axis, r.depth_axis])
            flat = abs(np.linalg.det(frame)) < 1e-30  # (no inside: never meshed whole)
            self._boxes[key] = None if flat else (r.origin, np.linalg.inv(frame))
        box = self._boxes[key]
        if box is None:
            return False
        p = box[1] @ (eye - box[0])
        return bool(np.all(p >= 0.0) and np.all(p <= 1.0))

    def _meshed_face(self, index: int, settings: RenderSettings, drawn: list[int]) -> MeshedFace:
        """The relief at ``index`` as a mesh, beside the object's reliefs on its other faces
        (a face's own layers lie on its plane) and which of them this frame draws (``drawn``:
        the culled ones hold nothing this eye sees)."""
        gpu = self._reliefs[index]
        relief = gpu.at_depth_scale(settings.depth_scale)
        axis = relief.depth_axis / np.linalg.norm(relief.depth_axis)
        others = [
            i
            for i in self._groups[self._group_of[index]]
            if i != index
            and float(np.dot(self._reliefs[i].relief.depth_axis, axis))
            < 0.5 * float(np.linalg.norm(self._reliefs[i].relief.depth_axis))
        ]
        return MeshedFace(
            index,
            gpu,
            relief,
            threshold(relief, settings),
            tuple(self._reliefs[i].at_depth_scale(settings.depth_scale) for i in others),
            tuple(i in drawn for i in others),
        )

    def _hull(self, group: int, settings: RenderSettings) -> np.ndarray:
        """The group's hull at the frame's depth scale (occlusion.hull), made once."""
        key = (group, settings.depth_scale)
        if key not in self._hulls:
            members = self._groups[group]
            reliefs = [self._reliefs[i].at_depth_scale(settings.depth_scale) for i in members]
            self._hulls[key] = hull(reliefs)
        return self._hulls[key]

    def _view_face(
        self,
        index: int,
        gpu: ReliefGPU,
        camera: Camera,
        settings: RenderSettings,
        method: Method,
        rays: np.ndarray,
    ) -> Face | None:
        """How this eye sees one relief: its warp at full resolution; None where it is out
        of view or seen edge on."""
        relief = gpu.at_depth_scale(settings.depth_scale)
        fw = self._warp(relief, camera, settings, method, rays)
        if fw is None:
            return None
        face = Face(index, gpu, relief, fw, camera.eye, settings.maps_for(relief))
        if fw.cross is None and seen_edge_on(relief, camera.eye, face.plane_origin):
            return None
        return face

    def _at_one_level(
        self,
        faces: list[Face],
        camera: Camera,
        settings: RenderSettings,
        method: Method,
        rays: np.ndarray,
    ) -> list[Face]:
        """A group's faces (an object's, or a lone quad) re-viewed from the pyramid level
        (lod.py) that the finest of their canvases needs on screen: one level for all of
        them. Faces and layers at different levels end their surfaces at different places
        where they meet, and the cracks show what is behind: the figure at 8× its distance,
        each face at its own level, 1.48 % of its silhouette wrong against the mesh, 0.50 %
        at one level (docs/speed.md, "Levels of detail")."""
        level = min(face.gpu.top_level for face in faces)
        for face in faces:
            texels = face.fw.canvas.width * face.fw.canvas.height
            pixels = _screen_area(face.cut_quad, camera)
            level = min(level, level_for(texels, pixels, level, settings.lod_texels_per_pixel))
        if level == 0:
            return faces
        out = []
        for face in faces:
            coarse = face.gpu.level(level, settings.depth_scale, settings.lod_rule)
            fw = self._warp(coarse, camera, settings, method, rays)
            if fw is None:  # (the coarser surface out of view: keep the face's own)
                out.append(face)
                continue
            out.append(
                Face(
                    face.index,
                    face.gpu,
                    coarse,
                    fw,
                    camera.eye,
                    face.maps,
                    level,
                    settings.lod_rule,
                )
            )
        return out

    @staticmethod
    def _warp_key(method: Method, face: Face, settings: RenderSettings) -> tuple[object, ...]:
        """Everything besides the eye that shapes a face's pre-warp and its upload (its
        planes' key second: what its textures hold)."""
        return (
            method.name,
            method.plane_key(face.maps),
            face.level_key,
            settings.depth_scale,
            threshold(face.relief, settings),
            settings.depth_tables,
            settings.rescue,
            method.storage(settings),
        )

    @staticmethod
    def _kept_warp(
        face: Face, key: tuple[object, ...], settings: RenderSettings, camera: Camera, gain: float
    ) -> KeptWarp | None:
        """The face's last warp, if its textures hold it and it still serves this eye
        (``gain``: the view's pixels per radian at its edge, ``warp_reuse.screen_motion``)."""
        kept = face.gpu.kept
        if settings.reuse_pixels is None or kept is None or kept.key != key:
            return None
        serves = still_serves(
            kept.fw, face.fw, face.relief, camera.eye, gain, settings.reuse_pixels
        )
        return kept if serves else None

    def _warp(
        self,
        relief: Relief,
        camera: Camera,
        settings: RenderSettings,
        method: Method,
        rays: np.ndarray,
    ) -> FaceWarp | None:
        """The face's warp for this eye, its canvas cut to what the view sees."""
        grid = 1.0
        if settings.adaptive_grid and method.canvas:
            grid = grid_for_view(relief, camera.eye, _pixels_per_radian(camera))
        fw = face_warp(relief, camera.eye, grid=grid)
        if fw is not None and settings.view_limited:
            fw = _view_limited(fw, relief, camera, rays)
        return fw

    def _quad(
        self, method: Method, features: tuple[str, ...] = ()
    ) -> tuple[moderngl.Program, moderngl.VertexArray]:
        """The method's canvas-quad program and vertex array (one per fragment shader and
        variant)."""
        assert method.fragment is not None
        key = (method.fragment, features)
        if key not in self._quads:
            prog = program(self.ctx, "relief.vert.glsl", method.fragment, features)
            layout = (
                [(self._vbo, "3f 2f", "in_pos_eye", "in_canvas")]
                if method.canvas
                else [(self._vbo, "3f 8x", "in_pos_eye")]
            )
            self._quads[key] = (prog, self.ctx.vertex_array(prog, layout))
        return self._quads[key]

    def _anisotropy(self, settings: RenderSettings) -> float:
        return self.anisotropy if settings.anisotropy is None else settings.anisotropy

    def _face_geometry(
        self,
        prog: moderngl.Program,
        method: Method,
        face: Face,
        settings: RenderSettings,
        camera: Camera,
        rot: np.ndarray,
    ) -> None:
        """The uniforms every method shares: the canvas quad and the face's frame in eye
        space, computed in float64 relative to the eye (precise at large coordinates). The
        quad drawn is the whole canvas, also when the view cut it, on the plane the face
        was warped onto."""
        relief, fw = face.relief, face.fw
        u, v, d = rot @ relief.u_axis, rot @ relief.v_axis, rot @ relief.depth_axis
        w, h = fw.width, fw.height
        cv = fw.drawn_canvas
        texel_corners = ((-0.5, -0.5), (cv.width - 0.5, -0.5), (-0.5, cv.height - 0.5))
        texel_corners += ((cv.width - 0.5, cv.height - 0.5),)
        quad = face.quad @ rot.T
        corners = [[*p, col, row] for p, (col, row) in zip(quad, texel_corners, strict=True)]
        self._vbo.write(np.array(corners, dtype="f4").tobytes())
        n = rot @ relief.plane_normal
        n = -n * math.copysign(1.0, float(np.dot(n, d))) / np.linalg.norm(n)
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
        set_uniform(prog, "u_threshold", min(threshold(relief, settings), _BIG))
        set_uniform(prog, "u_color_linear", relief.color_is_linear)
        # Gouraud lights an object by its baked normals: one surface, whichever face drew it.
        set_uniform(prog, "u_lit_by_normal", relief.closed)
        set_uniform(prog, "u_normals_level0", relief.closed and relief.geometry_normals)
        set_uniform(prog, "u_two_sided", relief.two_sided)
        set_uniform(prog, "u_k3", fw.k3)
        set_uniform(prog, "u_base", fw.base)
        if "normal" in face.maps:
            # Tangent space → eye space, columns T, B, N (GLSL is column-major: write M^T).
            tbn = rot @ tangent_frame(relief)
            prog["u_tangent_eye"].write(tbn.T.astype("f4").tobytes())
        set_uniform(prog, "u_refine", method.offset_refine(face, settings))
        if method.steps_along_rays(face, settings) or fw.cross is not None:
            # The march (peers) and the refinement (offset) step along the eye ray in the
            # relief's (s, t, d), against its height field; a cross-warped face keeps each
            # pixel's point near its sample's own (relief_offset.frag.glsl).
            to_eye = np.column_stack([u, v, d])  # (s, t, d) → eye space, about the origin
            for name, m in (("u_tex_to_eye", to_eye), ("u_eye_to_tex", np.linalg.inv(to_eye))):
                if (member := prog.get(name, None)) is not None:
                    member.write(m.T.astype("f4").tobytes())
            set_uniform(prog, "u_origin_eye", tuple(o))
            set_uniform(prog, "u_refine_sheet", relief.closed)
            set_uniform(prog, "u_depth_min", relief.extent.d0)
        set_uniform(prog, "u_sheet_threshold", min(threshold(relief, settings), _BIG))
        set_uniform(prog, "u_colors_level0", relief.closed and relief.geometry_colors)
        # Skirts close corners between a closed surface's faces, on its outermost layer: a
        # later layer's sheet ends where a deeper surface does, behind nearer ones, and a skirt
        # there could stand in front of the truth (a thin cup from above: 0.12 -> 0.28 % at a
        # wrong depth); an open surface's sheet may end where the surface does (the leaf
        # card's leaves: extra 0.51 -> 1.51 %).
        texel_depth = relief.texel_depth
        closed_surface = relief.layer == 1 and not relief.two_sided
        set_uniform(prog, "u_skirt_depth", texel_depth if closed_surface else -1.0)
        # A sheet that faces its face at a sharp edge is a wall whose edge lies up to the next
        # texel centre, on every layer (sheet_refine.glsl's edge_skirt): no crack between
        # two faces' sheets that both end short of it.
        set_uniform(prog, "u_edge_skirts", not relief.two_sided)
        # Where its sheets end between texel centres, from the box's other faces (edge_reach).
        set_uniform(prog, "u_edge_reaches", face.gpu.edge_reaches())
        set_uniform(prog, "u_texel_depth", texel_depth)
        # The contours' search reaches 8 of the samples' texels (sheet_refine.glsl): from a
        # coarser level's, spaced further apart in the full-resolution depth it steps against.
        spacing = face.gpu.relief.depth.shape[1] / relief.depth.shape[1] if face.level else 1.0
        set_uniform(prog, "u_reach", CONTOUR_REACH_TEXELS * spacing)
        set_uniform(prog, "u_max_pieces", int(round(CONTOUR_PIECES * spacing)))

    def _clip_planes(
        self,
        camera: Camera,
        faces: list[Face],
        meshes: list[MeshGPU] | None = None,
        meshed: list[MeshedFace] | None = None,
    ) -> tuple[float, float]:
        """Near and far planes for this frame's geometry.

        Far: beyond every slab corner and canvas corner. Near: closer than any point of a
        drawn warp plane can be seen — such a point is at least the eye's distance h to
        that plane away, at most half the frustum's diagonal angle off the view axis — and
        closer than the surface rebuilt from it, which lies at 1 + k3 (d − base) times its
        distance: at least 1 on the capture plane, at least min_den on a plane beyond.
        """
        if not faces and not meshes and not meshed:
            return 0.1, 100.0
        fwd = camera.forward()
        far = 0.0
        near = math.inf
        half_diag = _half_diagonal(camera)
        for face in faces:
            relief, fw = face.relief, face.fw
            pts = relief.corners()
            far = max(far, float(np.max((pts - camera.eye) @ fwd)))
            far = max(far, float(np.max(face.cut_quad @ fwd)))
            dist = face.plane_distance
            nearer = 1.0 if fw.base == 0.0 else min(fw.coeffs.min_den, 1.0)
            near = min(near, nearer * dist * math.cos(min(half_diag, math.radians(89.0))))
        for meshed_face in meshed or []:
            # A height-field mesh: no nearer than its nearest tile's box (height_field.py).
            far = max(far, float(np.max((meshed_face.relief.corners() - camera.eye) @ fwd)))
            dist = self._face_mesh_pass().nearest(meshed_face, camera.eye)
            near = min(near, dist * math.cos(min(half_diag, math.radians(89.0))))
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


def _squeezed(face: Face) -> bool:
    """Whether the face is warped onto a plane so much nearer the eye than its deepest
    samples that a canvas texel would show more than 1/MIN_SQUEEZE of their texels on
    screen: drawn as its height field's mesh instead (relief_mesh.py). On a neighbour's
    plane that is its smallest ray–plane ratio (CrossPlane.squeeze); on a parallel plane
    1 / (1 + k3 (d − base)) at its deepest sample (equation 1's denominator: the canvas is
    at the source's texel pitch, a sample at depth d lands that much nearer the epipole)."""
    fw = face.fw
    if fw.cross is not None:
        return fw.cross.squeeze < MIN_SQUEEZE
    spread = fw.k3 * (face.relief.extent.d1 - fw.base)
    return spread > 0.0 and 1.0 / (1.0 + spread) < MIN_SQUEEZE


def _half_diagonal(camera: Camera) -> float:
    """The angle between the view axis and a corner of the frame, radians."""
    return math.atan(math.tan(math.radians(camera.fov) / 2.0) * math.hypot(1.0, camera.aspect))


def _pixels_per_radian(camera: Camera) -> float:
    return camera.height / 2.0 / math.tan(math.radians(camera.fov) / 2.0)


def _screen_area(quad: np.ndarray, camera: Camera) -> float:
    """The pixels a canvas quad covers (its corners relative to the eye, in quad_from_eye's
    order); 0 when a corner is at or behind the eye (a close-up: the finest level)."""
    p = quad @ camera.view()[:3, :3].T
    depth = -p[:, 2]
    if np.any(depth <= 1e-9 * np.linalg.norm(p, axis=1)):
        return 0.0
    f = _pixels_per_radian(camera)
    x, y = f * p[:, 0] / depth, f * p[:, 1] / depth
    ring = [0, 1, 3, 2]  # the corners around the quad
    xs, ys = x[ring], y[ring]
    return 0.5 * abs(float(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1))))


def _view_limited(
    fw: FaceWarp, relief: Relief, camera: Camera, rays: np.ndarray
) -> FaceWarp | None:
    """The face's canvas cut to what the view frustum meets on the capture plane (a pixel
    reads the canvas where its own ray crosses the plane, and its neighbours); None when the
    face's canvas is entirely out of view."""
    if fw.cross is not None:
        return fw  # (a neighbour's plane: its canvas is about the face's size, never cut)
    box = frustum_footprint(relief, camera.eye, rays, fw.plane_origin(relief))
    if box is None:
        return fw
    canvas = clip_canvas(fw.canvas, box)
    if canvas == fw.canvas:
        return fw  # the view sees all of it: no cut, so no search for the lines it needs
    return None if canvas is None else dataclasses.replace(fw, canvas=canvas, drawn=fw.canvas)
