"""``relief bake``: six relief textures of a mesh, by orthographic GPU rendering from the
faces of its axis-aligned bounding box (Oliveira's object representation).

Each face's texel (i, j) samples the mesh along the line through the texel centre,
perpendicular to the face: colour (vertex colours or the default material, unlit), depth
(distance from the face, 0 at the face, 1 at the opposite one), the tangent-space normal,
and alpha 0 where the line misses the mesh. With ``layers`` > 1 each face also holds the
surfaces behind its first one (undercuts: the inside of a ring, the neck under a collar),
each layer the next surface along the line that faces the box face (depth peeling), as a
masked relief texture of its own. ``object.toml`` beside them is an [[object]] that puts
the box exactly where the mesh is, records the layers, and is itself a valid scene file.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import moderngl
import numpy as np

from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.meshes import load_mesh
from relief_core.render.programs import program
from relief_core.scene import FACES, MAX_LAYERS, Mesh, box_face_axes, layer_stem
from relief_core.scene_file import DEFAULT_JOIN_SLOPE

# A later layer lies at least this much deeper than the one before it (d units): the same
# triangle rasterised again at the same texel gives the same depth, so this only has to
# part two sheets of surface, not absorb rounding.
_PEEL_GAP = 1e-5


def bake_box(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's bounding box as (center, size), no side thinner than a millionth of the
    largest (a flat mesh still gets a box)."""
    lo, hi = mesh.bounds()
    size = hi - lo
    size = np.maximum(size, max(float(size.max()), 1e-9) * 1e-6)
    return (lo + hi) / 2.0, size


def render_faces(
    ctx: moderngl.Context,
    mesh: Mesh,
    center: np.ndarray,
    size: np.ndarray,
    n: int,
    progress: Callable[[int, str], None] | None = None,
    layers: int = 1,
) -> dict[str, list[dict[str, np.ndarray]]]:
    """Colour (RGBA, alpha = coverage), depth and normal images of each face's layers, top
    row first: out[face][k] is layer k + 1."""
    prog = program(ctx, "bake.vert.glsl", "bake.frag.glsl")
    color = ctx.texture((n, n), 4, dtype="f4")
    depth = ctx.texture((n, n), 1, dtype="f4")
    normal = ctx.texture((n, n), 4, dtype="f4")
    previous = ctx.texture((n, n), 1, dtype="f4")
    previous.filter = (moderngl.NEAREST, moderngl.NEAREST)
    zbuf = ctx.depth_texture((n, n))
    fbo = ctx.framebuffer([color, depth, normal], zbuf)
    # Each triangle's own vertices, so that it carries its face normal (which side is out).
    tri = mesh.faces.reshape(-1)
    e1 = mesh.vertices[mesh.faces[:, 1]] - mesh.vertices[mesh.faces[:, 0]]
    e2 = mesh.vertices[mesh.faces[:, 2]] - mesh.vertices[mesh.faces[:, 0]]
    face_normals = np.repeat(np.cross(e1, e2), 3, axis=0)
    out: dict[str, list[dict[str, np.ndarray]]] = {}
    try:
        for k, face in enumerate(FACES):
            o, u, v, d = box_face_axes(center, size, face)
            rel = mesh.vertices[tri] - o
            data = np.concatenate(
                [rel, mesh.normals[tri], mesh.colors[tri], face_normals], axis=1
            ).astype("f4")
            vbo = ctx.buffer(data.tobytes())
            vao = ctx.vertex_array(
                prog,
                [(vbo, "3f 3f 3f 3f", "in_pos", "in_normal", "in_color", "in_face_normal")],
            )
            to_face = np.stack([u / (u @ u), v / (v @ v), d / (d @ d)])
            tangent = np.stack(
                [u / np.linalg.norm(u), v / np.linalg.norm(v), -d / np.linalg.norm(d)]
            )
            prog["u_to_face"].write(to_face.T.astype("f4").tobytes())  # GLSL is column-major
            prog["u_tangent"].write(tangent.T.astype("f4").tobytes())
            prog["u_gap"].value = _PEEL_GAP
            prog["u_previous"].value = 0
            out[face] = []
            for layer in range(layers):
                prog["u_peel"].value = layer > 0
                if layer > 0:
                    before = out[face][-1]
                    seen = np.where(before["color"][:, :, 3] > 0.5, before["depth"], 2.0)
                    previous.write(np.ascontiguousarray(seen[::-1], np.float32))  # GL: bottom-up
                    previous.use(0)
                fbo.use()
                ctx.viewport = (0, 0, n, n)
                fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
                ctx.enable(moderngl.DEPTH_TEST)
                ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
                vao.render(moderngl.TRIANGLES)
                ctx.finish()
                out[face].append(_read_layer(color, depth, normal, n))
            for obj in (vao, vbo):
                obj.release()
            if progress is not None:
                progress(k + 1, face)
    finally:
        for obj in (fbo, color, depth, normal, previous, zbuf, prog):
            obj.release()
    return out


def overlap_layers(
    images: dict[str, list[dict[str, np.ndarray]]], join_threshold: dict[str, float]
) -> None:
    """Where a surface runs on from one layer of a face into a later one (under the edge of
    what hid it), the later layer also holds the earlier one's texel across that boundary,
    so that the reconstruction has both samples of the step between them and leaves no
    crack along it. Where the later layer had another (deeper) surface at that texel, it
    moves one layer down with everything after it (the last layer's is dropped if full).
    In place; ``join_threshold``: each face's, in its d units."""
    for face, stack in images.items():
        for k in range(1, len(stack)):
            _take_boundary(stack, k, join_threshold[face])


def _join_threshold(center: np.ndarray, box: np.ndarray, face: str, n: int) -> float:
    """The joining threshold the loader gives the face (scene.DEFAULT_JOIN_SLOPE)."""
    _, u, v, d = box_face_axes(center, box, face)
    return DEFAULT_JOIN_SLOPE * min(np.linalg.norm(u), np.linalg.norm(v)) / n / np.linalg.norm(d)


def _take_boundary(stack: list[dict[str, np.ndarray]], k: int, thr: float) -> None:
    """Give layer ``k`` the texels next to its surface where an earlier layer holds the
    same surface running on (depths within the joining threshold ``thr``) and layer k does
    not, inserting them there (``overlap_layers``)."""
    later = stack[k]
    surface = later["color"][:, :, 3] > 0.5
    depth = later["depth"].copy()
    h, w = surface.shape
    source = np.full((h, w), -1)  # which earlier layer's texel layer k takes
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        # The neighbour at (+dy, +dx) of each texel, and whether it holds surface.
        nb_mask = np.zeros_like(surface)
        nb_depth = np.zeros_like(depth)
        ys = slice(max(dy, 0), h + min(dy, 0))
        yt = slice(max(-dy, 0), h + min(-dy, 0))
        xs = slice(max(dx, 0), w + min(dx, 0))
        xt = slice(max(-dx, 0), w + min(-dx, 0))
        nb_mask[yt, xt] = surface[ys, xs]
        nb_depth[yt, xt] = depth[ys, xs]
        # Layer k already runs on there: nothing to take.
        joined = surface & (np.abs(depth - nb_depth) <= thr)
        for j, img in enumerate(stack[:k]):
            have = img["color"][:, :, 3] > 0.5
            take = (
                (source < 0) & nb_mask & ~joined & have & (np.abs(img["depth"] - nb_depth) <= thr)
            )
            source[take] = j
    for j in range(k):
        take = source == j
        if not take.any():
            continue
        for m in range(len(stack) - 1, k, -1):  # what layer k had moves down, and so on
            for key in ("color", "depth", "normal"):
                stack[m][key][take] = stack[m - 1][key][take]
        for key in ("color", "depth", "normal"):
            later[key][take] = stack[j][key][take]


def _read_layer(
    color: moderngl.Texture, depth: moderngl.Texture, normal: moderngl.Texture, n: int
) -> dict[str, np.ndarray]:
    def read(tex: moderngl.Texture, comps: int) -> np.ndarray:
        a = np.frombuffer(tex.read(), np.float32).reshape(n, n, comps)
        return a[::-1].copy()  # GL rows come bottom-up

    rgba = read(color, 4)
    covered = rgba[:, :, 3] > 0.5
    dep = np.where(covered, np.clip(read(depth, 1)[:, :, 0], 0.0, 1.0), 1.0)
    nrm = read(normal, 4)[:, :, :3]
    nrm = np.where(covered[:, :, None], nrm, [0.0, 0.0, 1.0])
    return {"color": rgba, "depth": dep, "normal": 0.5 * nrm + 0.5}


def bake(
    mesh_path: Path,
    out_dir: Path,
    size: int = 256,
    depth_format: str = "png",
    ctx: moderngl.Context | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    layers: int = 1,
) -> Path:
    """Bake MESH into OUT_DIR; returns the path of OUT_DIR/object.toml. ``progress`` is told
    (faces done, 6, the face) as each face's layers are rendered."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(str(out_dir), "exists and is not a folder")
    if depth_format not in ("png", "exr"):
        raise InputError("--depth", f"must be png (16-bit) or exr (float), got {depth_format!r}")
    if not 1 <= layers <= MAX_LAYERS:
        raise InputError("--layers", f"must lie in 1..{MAX_LAYERS}, got {layers}")
    mesh = load_mesh(mesh_path)
    center, box = bake_box(mesh)
    own_ctx = ctx is None
    if ctx is None:
        from relief_core.render.offscreen import create_context

        ctx = create_context()

    def report(done: int, face: str) -> None:
        if progress is not None:
            progress(done, len(FACES), face)

    try:
        images = render_faces(ctx, mesh, center, box, size, report, layers)
    finally:
        if own_ctx:
            ctx.release()
    overlap_layers(images, {f: _join_threshold(center, box, f, size) for f in FACES})
    out_dir.mkdir(parents=True, exist_ok=True)
    for face, stack in images.items():
        for k, img in enumerate(stack):
            stem = layer_stem(face, k + 1)
            write_image(out_dir / f"{stem}_color.png", img["color"], dtype="uint8")
            dtype = "uint16" if depth_format == "png" else "float"
            write_image(out_dir / f"{stem}_depth.{depth_format}", img["depth"], dtype=dtype)
            write_image(out_dir / f"{stem}_normal.png", img["normal"], dtype="uint16")
    rel_mesh = os.path.relpath(mesh_path.resolve(), out_dir.resolve())
    what = "six" if layers == 1 else f"six faces × {layers} layers of"
    toml = (
        f"# Made by relief bake from {mesh_path.name}: {what} {size}x{size} relief textures.\n"
        "# A scene file on its own (relief render object.toml), or an [[object]] to copy\n"
        "# into another scene (textures = the folder).\n\n"
        "[[object]]\n"
        'textures = "."\n'
        f"center = [{', '.join(repr(float(x)) for x in center)}]\n"
        f"size = [{', '.join(repr(float(x)) for x in box)}]\n"
        f'mesh = "{rel_mesh}"   # the source: the `mesh` method\'s ground truth\n'
        f"layers = {layers}   # surfaces per face: FACE_color.png, then FACE_layerK_color.png\n"
    )
    target = out_dir / "object.toml"
    tmp = out_dir / ".object.toml.tmp"
    tmp.write_text(toml, encoding="utf-8")
    os.replace(tmp, target)
    return target
