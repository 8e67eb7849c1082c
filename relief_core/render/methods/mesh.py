"""Method ``mesh``: the polygon ground truth every relief method is measured against —
the source mesh of each baked object, and a dense height-field mesh of each [[relief]]
quad. It draws no relief faces; its polygons share the depth buffer with the scene's
meshes."""

from __future__ import annotations

import moderngl
import numpy as np

from relief_core.meshes import heightfield_mesh
from relief_core.models import load_model
from relief_core.render.mesh_pass import MeshGPU, MeshPass
from relief_core.render.methods.base import Method
from relief_core.scene import BoxObject, Mesh, Scene


class MeshTruth(Method):
    name = "mesh"
    help = (
        "polygon ground truth: the source mesh of baked objects, a dense height-field "
        "mesh of each relief"
    )
    relief = False
    truth = True
    sweep = False  # (the sweep measures against it; it is no configuration of its own)

    def __init__(self, ctx: moderngl.Context) -> None:
        super().__init__(ctx)
        self._reliefs: list[MeshGPU] | None = None
        self._objects: list[MeshGPU] | None = None
        self._scale = 1.0

    def meshes(self, mesh_pass: MeshPass, scene: Scene | None, depth_scale: float) -> list[MeshGPU]:
        """Built the first time the method draws. The reliefs' height fields scale with the
        depth scale and are rebuilt when it changes; the objects' source meshes do not, and
        are loaded once. (A new scene's reliefs come with forget_scene first.)"""
        if self._objects is None:
            meshes = map(object_truth_mesh, scene.objects if scene else [])
            self._objects = [mesh_pass.upload(m) for m in meshes if m is not None]
        if self._reliefs is not None and self._scale != depth_scale:
            for m in self._reliefs:
                m.release()
            self._reliefs = None
        if self._reliefs is None:
            self._scale = depth_scale
            self._reliefs = [
                mesh_pass.upload(
                    heightfield_mesh(r.with_depth_scale(depth_scale)), r.color_is_linear
                )
                for r in (scene.reliefs if scene else [])
            ]
        return self._reliefs + self._objects

    def triangles(self) -> int:
        """The triangles it draws (0 before it first has)."""
        return sum(len(m.mesh.faces) for m in (self._reliefs or []) + (self._objects or []))

    def forget_scene(self) -> None:
        for m in (self._reliefs or []) + (self._objects or []):
            m.release()
        self._reliefs = self._objects = None


def object_truth_mesh(obj: BoxObject) -> Mesh | None:
    """The mesh an object was baked from, moved from its baked box into the object's box."""
    if obj.source_mesh is None or not obj.source_mesh.is_file():
        return None
    mesh = load_model(obj.source_mesh, obj.source_up)
    assert obj.baked_center is not None and obj.baked_size is not None
    # Baked box → unit-free box coordinates → the object's box, turned by its rotation.
    m = obj.rotation @ np.diag(obj.size / obj.baked_size)
    return mesh.transformed(m, obj.center - m @ obj.baked_center)
