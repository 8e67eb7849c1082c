"""What a rendering method is, to the renderer: the small interface every family meets.

A frame (renderer.Renderer.render) asks each method, in this order:
  ``prepare_prewarp``  on the context's thread, what each face's pre-warp reads of the GL,
  ``prewarp``  each visible face's pre-warp (None: nothing to pre-warp; on the CPU, faces
               may go to threads of their own),
  ``upload``   its planes into the face's textures,
  ``meshes``   polygons of its own to draw (the ground truth),
  ``bind``     the face's textures and uniforms before its canvas quad is drawn.
The renderer itself sets what every method shares: the face's geometry, the shading.
"""

from __future__ import annotations

from typing import ClassVar

import moderngl

from relief_core.cpu_prewarp import Warped, Workspace
from relief_core.render.face_threads import Job
from relief_core.render.mesh_pass import MeshGPU, MeshPass
from relief_core.render.programs import set_uniform
from relief_core.render.registry import Control
from relief_core.render.relief_gpu import Face, PlaneKey
from relief_core.render.settings import RenderSettings
from relief_core.scene import Relief, Scene


class Method:
    """One rendering method on one context; the defaults are a method that does nothing
    at that step."""

    name: ClassVar[str]
    help: ClassVar[str]
    # What it is, for the lists that registry.names() gives: a relief method (it draws the
    # relief textures; the polygon truth does not), the truth others are measured against,
    # whether the screenshot suite and the sweep take it, and its controls on the panel.
    relief: ClassVar[bool] = True
    truth: ClassVar[bool] = False
    screenshots: ClassVar[bool] = True
    sweep: ClassVar[bool] = True
    controls: ClassVar[tuple[Control, ...]] = ()
    # The canvas quad's fragment shader (relief.vert.glsl is every method's vertex shader);
    # None: the method draws no relief faces.
    fragment: ClassVar[str | None] = None
    # Whether its quad carries canvas texel coordinates (the peers march without them).
    canvas: ClassVar[bool] = True
    # Whether an object's face that no plane holds at its samples' density (the eye inside
    # the box, or a warp plane much nearer the eye than its samples: renderer._squeezed) is
    # drawn as its height field's mesh instead of being pre-warped (render/relief_mesh.py):
    # the pre-warping family's; the peers march.
    draws_face_meshes: ClassVar[bool] = False

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx

    def plane_key(self, maps: tuple[str, ...]) -> PlaneKey:
        """Which of a relief's upload textures hold this method's pre-warp."""
        return (self.name, maps)

    def prepare_prewarp(self, face: Face, settings: RenderSettings) -> Job | None:
        """Make, on the context's thread, what the face's pre-warp needs from the GL side;
        say what the warp writes besides its workspace and how much it walks, for warps on
        other threads (render/face_threads.py), or None where it must run on this one."""
        return None

    def prewarp(self, face: Face, settings: RenderSettings, workspace: Workspace) -> Warped | None:
        return None

    def finish_prewarp(self) -> None:
        """Wait for the frame's pre-warps where they run asynchronously."""

    def upload(self, face: Face, result: Warped, settings: RenderSettings) -> None:
        key = self.plane_key(face.maps)
        if result.planes:  # (none where the GPU wrote them in place)
            for tex, data in zip(face.gpu.planes[key], result.planes, strict=True):
                tex.write(data, self.storage(settings))

    def offset_refine(self, face: Face, settings: RenderSettings) -> int:
        """Steps along each pixel's ray from the pre-warp's depth to the height field
        (refine.glsl); 0: the depth as pre-warped."""
        return 0

    def sheet_contours(self, face: Face, settings: RenderSettings) -> bool:
        """Whether an object's face casts its contour pixels' rays against its sheets
        (sheet_refine.glsl)."""
        return False

    def steps_along_rays(self, face: Face, settings: RenderSettings) -> bool:
        """Whether the shader steps along eye rays in the relief's (s, t, d) — to march,
        to refine or to place contours — and needs the frame that maps them."""
        return self.offset_refine(face, settings) > 0 or self.sheet_contours(face, settings)

    def storage(self, settings: RenderSettings) -> str:
        return "f32"

    def triangles(self) -> int:
        """The triangles of its own it draws (the polygon truth's): 0 for the others."""
        return 0

    def meshes(self, mesh_pass: MeshPass, scene: Scene | None, depth_scale: float) -> list[MeshGPU]:
        return []

    def uniforms(self, prog: moderngl.Program, settings: RenderSettings) -> None:
        """The frame's uniforms of this method, set once before its faces are drawn."""

    def bind(
        self, prog: moderngl.Program, face: Face, settings: RenderSettings, anisotropy: float
    ) -> None:
        """The face's textures and method uniforms, before its canvas quad is drawn."""

    def forget_scene(self) -> None:
        """Drop what was built for the last scene (its reliefs changed)."""

    def release(self) -> None:
        self.forget_scene()


def threshold(relief: Relief, settings: RenderSettings) -> float:
    """The joining threshold in force: the viewer's override, else the relief's own."""
    return relief.join_threshold if settings.join_threshold is None else settings.join_threshold


def bind_texture(
    prog: moderngl.Program, name: str, tex: moderngl.Texture | None, unit: int
) -> None:
    assert tex is not None, f"{name}: no texture to bind"
    tex.use(unit)
    set_uniform(prog, name, unit)
