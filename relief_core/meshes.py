"""Polygon geometry: meshes loaded with trimesh, and the dense triangle mesh of a relief's
height field (the `mesh` method's ground truth for a [[relief]])."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from relief_core.errors import InputError
from relief_core.prewarp import padded_positions
from relief_core.scene import Mesh

DEFAULT_COLOR = np.array([0.72, 0.72, 0.70], np.float32)


def load_mesh(path: Path) -> Mesh:
    """OBJ, PLY, STL, GLB, ... through trimesh; vertex colours or a default material."""
    import trimesh

    if not path.is_file():
        raise InputError(str(path), "no such mesh file")
    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds for bad files
        raise InputError(str(path), f"cannot read this mesh ({type(e).__name__}: {e})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise InputError(str(path), "holds no triangles")
    v = np.asarray(m.vertices, np.float64)
    if not np.all(np.isfinite(v)):
        raise InputError(str(path), "has NaN or infinite vertex coordinates")
    colors = np.tile(DEFAULT_COLOR, (len(v), 1))
    visual = getattr(m, "visual", None)
    if visual is not None and visual.kind == "vertex":
        colors = np.asarray(visual.vertex_colors, np.float32)[:, :3] / 255.0
    elif visual is not None and visual.kind == "texture":
        with contextlib.suppress(Exception):  # a material without a usable image: the default
            colors = np.asarray(visual.to_color().vertex_colors, np.float32)[:, :3] / 255.0
    faces = np.asarray(m.faces, np.int32)
    return _shaded(v, faces, colors.astype(np.float32), path.stem)


SMOOTH_ANGLE = 30.0  # degrees


def _shaded(v: np.ndarray, faces: np.ndarray, colors: np.ndarray, name: str) -> Mesh:
    """Smooth vertex normals where the mesh is smooth; flat faces where it is not.

    A mesh whose vertex normals lie within SMOOTH_ANGLE of their faces' normals (a sphere)
    keeps them. One whose shared vertices average normals across creases (a cube's eight
    corners) is split into separate faces with their own normals, so creases stay sharp in
    the bake and in the ground truth."""
    vn = _vertex_normals(v, faces)  # area-weighted; trimesh's would want scipy
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    agree = np.einsum("fkc,fc->fk", vn[faces], fn).min(axis=1)
    if np.mean(agree >= np.cos(np.radians(SMOOTH_ANGLE))) >= 0.99:
        return Mesh(
            vertices=v, faces=faces, normals=vn.astype(np.float32), colors=colors, name=name
        )
    flat = faces.reshape(-1)
    return Mesh(
        vertices=v[flat],
        faces=np.arange(len(flat), dtype=np.int32).reshape(-1, 3),
        normals=np.repeat(fn, 3, axis=0).astype(np.float32),
        colors=colors[flat],
        name=name,
    )


def heightfield_mesh(relief) -> Mesh:
    """docs/design.md's surface as triangles: a vertex at every texel centre and on the quad's
    edge (the half-texel border, depth clamped), textured with the relief's colour. Vertex
    normals are the relief's own normal map (the file's, or derived from depth), so the
    lit modes shade the same normals the relief methods read."""
    from relief_core.normals import decode, normal_map

    h, w = relief.depth.shape
    xs, ys = padded_positions(w), padded_positions(h)
    s = (xs + 0.5) / w
    t = 1.0 - (ys + 0.5) / h
    d = np.pad(relief.depth.astype(np.float64), 1, mode="edge")
    ss, tt = np.meshgrid(s, t)
    p = (
        relief.origin
        + ss[..., None] * relief.u_axis
        + tt[..., None] * relief.v_axis
        + d[..., None] * relief.depth_axis
    )
    idx = np.arange((h + 2) * (w + 2)).reshape(h + 2, w + 2)
    a, b, c, e = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate(
        [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, e], -1).reshape(-1, 3)]
    ).astype(np.int32)
    verts = p.reshape(-1, 3)
    world = decode(relief, normal_map(relief))
    normals = np.pad(world, ((1, 1), (1, 1), (0, 0)), mode="edge").reshape(-1, 3)
    uv = np.stack([ss.ravel(), 1.0 - tt.ravel()], -1).astype(np.float32)
    return Mesh(
        vertices=verts,
        faces=faces,
        normals=normals.astype(np.float32),
        colors=np.ones((len(verts), 3), np.float32),
        uv=uv,
        texture=relief.color,
        name=f"{relief.name} (height field)",
    )


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
