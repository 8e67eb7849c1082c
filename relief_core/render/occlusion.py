"""Occlusion culling: a group of reliefs that nearer surface hides is neither pre-warped
nor drawn.

A group is what one hull bounds: an object's faces and layers (its box), or one
``[[relief]]`` quad (its slab). The frame draws the groups nearest first, in batches of
doubling size (FIRST, FIRST, 2 FIRST, … groups); before each batch after the first, every
group in it draws its hull under an occlusion query against the depth drawn so far — the
meshes and the nearer groups — with the colour and depth writes off. A group none of whose
hull's samples passes is skipped.

Why it is exact: every fragment a relief draws lies on its pixel's ray inside its slab
(the rebuilt point is kept within the slab, up to the cross-plane bound of two texel
diagonals, and a depth tie only pushes a fragment further away), so the hull's surface
on that ray is at least as near as the fragment. If the hull is behind the depth buffer
at every sample, so is each of the group's fragments. The hull is padded by ``PAD`` of
its size, and by at least three texel diagonals, for the cross-plane bound and for
rasterisation at its edges; a hull that reaches the eye or the near plane is always drawn
(its near side would be clipped).

The same hulls serve the face views: a group whose hull lies wholly outside the view
frustum (``outside_view``) gets no face view at all.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import moderngl
import numpy as np

from relief_core.camera import Camera
from relief_core.render.programs import program
from relief_core.render.relief_gpu import Face
from relief_core.scene import Relief

PAD = 0.03  # of the hull's largest side, on every side
# The nearest groups drawn without a query: they are nearly always in sight, and a round of
# queries waits for the draw before it (on llvmpipe the draw between two pre-warps also
# costs the second its caches: the bundled scene's three groups in rounds of one took
# 2 ms more pre-warp than in one batch).
FIRST = 4
# The unit cube's corners in (s, t, d), in Relief.corners' order: the ring at d = 0, then at 1.
_UNIT_CUBE = np.array([[s, t, d] for d in (0.0, 1.0) for s, t in ((0, 0), (1, 0), (1, 1), (0, 1))])
# The hexahedron's 12 triangles over its corners (Relief.corners' order: the ring at d = 0,
# then the ring at d = 1).
_TRIANGLES = np.array(
    [
        [0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6],
        [0, 4, 5], [0, 5, 1], [1, 5, 6], [1, 6, 2],
        [2, 6, 7], [2, 7, 3], [3, 7, 4], [3, 4, 0],
    ],
    np.int32,
)  # fmt: skip


def hull(reliefs: Sequence[Relief]) -> np.ndarray:
    """(8, 3): a padded parallelepiped, world units, that holds every slab of ``reliefs``
    (one group's, at the frame's depth scale): the box of their corners in the first
    relief's (u, v, depth) frame, which is an object's own box frame."""
    first = reliefs[0]
    basis = np.column_stack([first.u_axis, first.v_axis, first.depth_axis]).astype(float)
    # Every slab's corners at once: origin + (s, t, d) · (u, v, depth) for the unit cube's.
    axes = np.array([[r.u_axis, r.v_axis, r.depth_axis] for r in reliefs])
    origins = np.array([r.origin for r in reliefs], float) - first.origin
    pts = (origins[:, None, :] + _UNIT_CUBE @ axes).reshape(-1, 3)
    local = np.linalg.solve(basis, pts.T).T
    lo, hi = local.min(axis=0), local.max(axis=0)
    # Pad in world units, whatever the frame's scale: a share of the largest side, and at
    # least three texel diagonals (the cross-plane bound is two: on a small texture, more
    # than the share).
    side = np.linalg.norm(basis, axis=0)
    texel = max(
        math.hypot(np.linalg.norm(r.u_axis) / r.size[0], np.linalg.norm(r.v_axis) / r.size[1])
        for r in reliefs
    )
    world = max(PAD * float(np.max((hi - lo) * side)), 3.0 * texel)
    pad = world / np.maximum(side, 1e-30)
    return first.origin + _box(lo - pad, hi + pad) @ basis.T


def outside_view(corners: np.ndarray, camera: Camera, rot: np.ndarray | None = None) -> bool:
    """Whether a hull (world corners) lies wholly outside the view frustum: all its corners
    behind the eye, or beyond one of the four planes through the eye and the frame's
    edges. (Then nothing inside it can be drawn: its reliefs need no face views.) ``rot``:
    the view's rotation, camera.view()[:3, :3], where the caller has it."""
    rot = camera.view()[:3, :3] if rot is None else rot
    p = (corners - camera.eye) @ rot.T
    depth = -p[:, 2]
    ty = math.tan(math.radians(camera.fov) / 2.0)
    tx = ty * camera.aspect
    return bool(
        np.all(depth <= 0.0)
        or np.all(p[:, 0] > tx * depth)
        or np.all(p[:, 0] < -tx * depth)
        or np.all(p[:, 1] > ty * depth)
        or np.all(p[:, 1] < -ty * depth)
    )


def _box(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(8, 3): the box [lo, hi]'s corners in Relief.corners' order."""
    return lo + _UNIT_CUBE * (hi - lo)


def groups_nearest_first(faces: Sequence[Face], group_of: Sequence[int]) -> list[list[Face]]:
    """The frame's faces gathered by group (each in the frame's order), the groups ordered
    by the distance from the eye to their first face's slab centre (an object's box
    centre)."""
    groups: dict[int, list[Face]] = {}
    for face in faces:
        groups.setdefault(group_of[face.index], []).append(face)

    def distance(group: list[Face]) -> float:
        r = group[0].relief
        centre = r.origin + 0.5 * (r.u_axis + r.v_axis + r.depth_axis)
        return float(np.linalg.norm(centre - group[0].eye))

    return sorted(groups.values(), key=distance)


def batches(groups: list[list[Face]]) -> Iterator[list[list[Face]]]:
    """The groups in batches of FIRST, FIRST, 2 FIRST, 4 FIRST, …: each batch is tested
    against all the depth drawn before it, in about log2 of the groups' count rounds."""
    start, size = 0, FIRST
    while start < len(groups):
        yield groups[start : start + size]
        start += size
        size = start


class OcclusionQueries:
    """Occlusion queries of hulls against the bound framebuffer's depth."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._prog = program(ctx, "occluder.vert.glsl", "occluder.frag.glsl")
        self._vbo = ctx.buffer(reserve=8 * 3 * 4)
        self._ibo = ctx.buffer(_TRIANGLES.tobytes())
        self._vao = ctx.vertex_array(self._prog, [(self._vbo, "3f", "in_pos_eye")], self._ibo)
        self._queries: list[moderngl.Query] = []

    def visible(
        self,
        hulls: Sequence[np.ndarray],
        eye: np.ndarray,
        rot: np.ndarray,
        proj: np.ndarray,
        near: float,
    ) -> list[bool]:
        """Whether any sample of each hull (world corners) passes the depth test; a hull
        with a corner nearer than twice the near plane counts as seen without a query."""
        while len(self._queries) < len(hulls):
            self._queries.append(self.ctx.query(samples=True))
        fbo = self.ctx.fbo
        masks = fbo.color_mask
        fbo.color_mask = tuple((False,) * 4 for _ in masks)
        fbo.depth_mask = False
        self.ctx.depth_func = "<="
        self._prog["u_proj"].write(proj.T.astype("f4").tobytes())
        back = rot[2]  # (eye-space z of a point: minus its depth along the view)
        queried: list[moderngl.Query | None] = []
        try:
            for h, query in zip(hulls, self._queries, strict=False):
                pos = h - eye
                if float(np.max(pos @ back)) > -2.0 * near or _holds(h, eye):
                    queried.append(None)  # (reaches the eye's side of the near plane)
                    continue
                self._vbo.write((pos @ rot.T).astype("f4").tobytes())
                with query:
                    self._vao.render(moderngl.TRIANGLES)
                queried.append(query)
            return [q is None or q.samples > 0 for q in queried]
        finally:
            fbo.color_mask = masks
            fbo.depth_mask = True
            self.ctx.depth_func = "<"

    def release(self) -> None:
        self._queries = []  # (moderngl 5 has no release for a query: the context frees them)
        self._vao.release()
        self._vbo.release()
        self._ibo.release()
        self._prog.release()


def _holds(corners: np.ndarray, eye: np.ndarray) -> bool:
    """Whether the eye is inside the parallelepiped (corners in Relief.corners' order)."""
    o = corners[0]
    basis = np.column_stack([corners[1] - o, corners[3] - o, corners[4] - o])
    if abs(np.linalg.det(basis)) < 1e-30:
        return True  # (flat: no inside to trust; draw it)
    s = np.linalg.solve(basis, eye - o)
    return bool(np.all(s >= 0.0) and np.all(s <= 1.0)) or not math.isfinite(float(s.sum()))
