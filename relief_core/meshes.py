"""Polygon geometry: shading normals and tangents of a mesh, and the dense triangle mesh of
a relief's height field (the `mesh` method's ground truth for a [[relief]]). Model files are
read in models.py."""

from __future__ import annotations

import numpy as np

from relief_core.normals import decode, normal_map
from relief_core.prewarp import padded_positions
from relief_core.scene import Material, Mesh, Texture

SMOOTH_ANGLE = 30.0  # degrees


def shaded(
    v: np.ndarray,
    faces: np.ndarray,
    colors: np.ndarray,
    name: str,
    normals: np.ndarray | None = None,
    uv: np.ndarray | None = None,
) -> Mesh:
    """The mesh with shading normals: the file's own where it has them; else smooth vertex
    normals where the mesh is smooth, flat faces where it is not.

    A vertex whose normal lies within SMOOTH_ANGLE of all its faces' normals keeps it (a
    sphere's, a smooth body's). At a vertex where the mesh creases (a cube's eight corners,
    the rim of a lid), each face's corner becomes a vertex of its own with the face's
    normal, so creases stay sharp in the bake and in the ground truth."""
    if normals is not None:
        n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
        return Mesh(
            vertices=v, faces=faces, normals=n.astype(np.float32), colors=colors, uv=uv, name=name
        )
    vn = _vertex_normals(v, faces)  # area-weighted; trimesh's would want scipy
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    agree = np.einsum("fkc,fc->fk", vn[faces], fn) >= np.cos(np.radians(SMOOTH_ANGLE))
    crease = np.zeros(len(v), bool)
    np.logical_or.at(crease, faces[~agree], True)
    if not crease.any():
        return Mesh(
            vertices=v,
            faces=faces,
            normals=vn.astype(np.float32),
            colors=colors,
            uv=uv,
            name=name,
        )
    # The corners at a crease vertex become vertices of their own with their face's normal.
    corner = crease[faces]
    split = np.flatnonzero(corner.reshape(-1))
    first = len(v)
    new_faces = faces.copy().reshape(-1)
    source = np.concatenate([np.arange(len(v)), faces.reshape(-1)[split]])
    new_faces[split] = first + np.arange(len(split))
    normals = np.concatenate([vn, np.repeat(fn, 3, axis=0)[split]])
    keep = np.ones(len(source), bool)
    keep[: len(v)] = ~crease  # no corner uses a crease vertex now
    remap = np.cumsum(keep) - 1
    return Mesh(
        vertices=v[source][keep],
        faces=remap[new_faces].reshape(-1, 3).astype(np.int32),
        normals=normals[keep].astype(np.float32),
        colors=colors[source][keep],
        uv=None if uv is None else uv[source][keep],
        name=name,
    )


def tangents_from_uv(mesh: Mesh) -> np.ndarray:
    """Per-vertex tangents (xyz along +u of the texture, w the sign of the bitangent along
    +v) from the texture coordinates: each triangle's, weighted by its area, summed at its
    vertices and made orthogonal to the normal (Lengyel's method; MikkTSpace, which glTF
    names, refines the same frame). A vertex with degenerate UVs gets any tangent."""
    assert mesh.uv is not None
    v, f, uv = mesh.vertices, mesh.faces, mesh.uv.astype(np.float64)
    # Our v runs down the image; the tangent frame's bitangent runs up it (as glTF's).
    uv = uv * np.array([1.0, -1.0])
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    inv = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0, 1.0, det), 0.0)[:, None]
    area = np.linalg.norm(np.cross(e1, e2), axis=1)[:, None]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * inv
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * inv
    sdir *= area / np.maximum(np.linalg.norm(sdir, axis=1, keepdims=True), 1e-30)
    tdir *= area / np.maximum(np.linalg.norm(tdir, axis=1, keepdims=True), 1e-30)
    t, b = np.zeros_like(v), np.zeros_like(v)
    for k in range(3):
        np.add.at(t, f[:, k], sdir)
        np.add.at(b, f[:, k], tdir)
    n = mesh.normals.astype(np.float64)
    t -= n * np.einsum("ij,ij->i", n, t)[:, None]
    length = np.linalg.norm(t, axis=1, keepdims=True)
    # Degenerate: any unit vector perpendicular to the normal.
    other = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(n, other)
    fallback /= np.maximum(np.linalg.norm(fallback, axis=1, keepdims=True), 1e-30)
    t = np.where(length > 1e-12, t / np.maximum(length, 1e-30), fallback)
    w = np.where(np.einsum("ij,ij->i", np.cross(n, t), b) < 0.0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1).astype(np.float32)


def heightfield_mesh(relief) -> Mesh:
    """docs/design.md's surface as triangles: a vertex at every texel centre and on the quad's
    edge (the half-texel border, depth clamped), textured with the relief's colour. Vertex
    normals are the relief's own normal map (the file's, or derived from depth), so the
    lit modes shade the same normals the relief methods read."""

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
    # The relief's colour as stored, filtered as the relief methods filter it (in its own
    # encoding), then decoded.
    rgba = np.ones((h, w, 4), np.float32)
    rgba[:, :, :3] = relief.color
    texture = Texture(
        pixels=rgba, srgb=not relief.color_is_linear, wrap=("clamp", "clamp"), name=relief.name
    )
    return Mesh(
        vertices=verts,
        faces=faces,
        normals=normals.astype(np.float32),
        colors=np.ones((len(verts), 4), np.float32),
        uv=uv,
        materials=[Material(name=relief.name, base_texture=texture)],
        name=f"{relief.name} (height field)",
    )


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
