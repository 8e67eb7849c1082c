"""``relief bake``: six relief textures of a mesh, by orthographic GPU rendering from the
faces of its axis-aligned bounding box (Oliveira's object representation).

Each face's texel (i, j) samples the mesh along the line through the texel centre,
perpendicular to the face: colour (vertex colours or the default material, unlit), depth
(distance from the face, 0 at the face, 1 at the opposite one), the tangent-space normal,
and alpha 0 where the line misses the mesh. ``object.toml`` beside them is an [[object]]
that puts the box exactly where the mesh is, and is itself a valid scene file.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import moderngl
import numpy as np

from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.meshes import Mesh, load_mesh
from relief_core.render.programs import program
from relief_core.scene import FACES, box_face_axes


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
) -> dict[str, dict[str, np.ndarray]]:
    """Colour (RGBA, alpha = coverage), depth and normal images of each face, top row first."""
    prog = program(ctx, "bake.vert.glsl", "bake.frag.glsl")
    color = ctx.texture((n, n), 4, dtype="f4")
    depth = ctx.texture((n, n), 1, dtype="f4")
    normal = ctx.texture((n, n), 4, dtype="f4")
    zbuf = ctx.depth_texture((n, n))
    fbo = ctx.framebuffer([color, depth, normal], zbuf)
    out: dict[str, dict[str, np.ndarray]] = {}
    try:
        for k, face in enumerate(FACES):
            o, u, v, d = box_face_axes(center, size, face)
            rel = (mesh.vertices - o).astype(np.float32)
            data = np.concatenate([rel, mesh.normals, mesh.colors], axis=1).astype("f4")
            vbo = ctx.buffer(data.tobytes())
            ibo = ctx.buffer(mesh.faces.astype("i4").tobytes())
            vao = ctx.vertex_array(
                prog,
                [(vbo, "3f 3f 3f", "in_pos", "in_normal", "in_color")],
                index_buffer=ibo,
                index_element_size=4,
            )
            to_face = np.stack([u / (u @ u), v / (v @ v), d / (d @ d)])
            tangent = np.stack(
                [u / np.linalg.norm(u), v / np.linalg.norm(v), -d / np.linalg.norm(d)]
            )
            prog["u_to_face"].write(to_face.T.astype("f4").tobytes())  # GLSL is column-major
            prog["u_tangent"].write(tangent.T.astype("f4").tobytes())
            fbo.use()
            ctx.viewport = (0, 0, n, n)
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
            vao.render(moderngl.TRIANGLES)
            ctx.finish()

            def read(tex: moderngl.Texture, comps: int) -> np.ndarray:
                a = np.frombuffer(tex.read(), np.float32).reshape(n, n, comps)
                return a[::-1].copy()  # GL rows come bottom-up

            rgba = read(color, 4)
            covered = rgba[:, :, 3] > 0.5
            dep = np.where(covered, np.clip(read(depth, 1)[:, :, 0], 0.0, 1.0), 1.0)
            nrm = read(normal, 4)[:, :, :3]
            nrm = np.where(covered[:, :, None], nrm, [0.0, 0.0, 1.0])
            out[face] = {"color": rgba, "depth": dep, "normal": 0.5 * nrm + 0.5}
            for obj in (vao, vbo, ibo):
                obj.release()
            if progress is not None:
                progress(k + 1, face)
    finally:
        for obj in (fbo, color, depth, normal, zbuf, prog):
            obj.release()
    return out


def bake(
    mesh_path: Path,
    out_dir: Path,
    size: int = 256,
    depth_format: str = "png",
    ctx: moderngl.Context | None = None,
    progress: bool = True,
) -> Path:
    """Bake MESH into OUT_DIR; returns the path of OUT_DIR/object.toml."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(str(out_dir), "exists and is not a folder")
    if depth_format not in ("png", "exr"):
        raise InputError("--depth", f"must be png (16-bit) or exr (float), got {depth_format!r}")
    mesh = load_mesh(mesh_path)
    center, box = bake_box(mesh)
    own_ctx = ctx is None
    if ctx is None:
        from relief_core.render.offscreen import create_context

        ctx = create_context()

    def report(done: int, face: str) -> None:
        if progress:
            bar = "#" * (done * 4) + "." * ((6 - done) * 4)
            print(
                f"\rbaking {mesh_path.name}: [{bar}] {done}/6 faces ({face})",
                end="",
                file=sys.stderr,
                flush=True,
            )

    try:
        images = render_faces(ctx, mesh, center, box, size, report)
    finally:
        if own_ctx:
            ctx.release()
    if progress:
        print(file=sys.stderr)
    out_dir.mkdir(parents=True, exist_ok=True)
    for face, img in images.items():
        write_image(out_dir / f"{face}_color.png", img["color"], dtype="uint8")
        dtype = "uint16" if depth_format == "png" else "float"
        write_image(out_dir / f"{face}_depth.{depth_format}", img["depth"], dtype=dtype)
        write_image(out_dir / f"{face}_normal.png", img["normal"], dtype="uint8")
    rel_mesh = os.path.relpath(mesh_path.resolve(), out_dir.resolve())
    toml = (
        f"# Made by relief bake from {mesh_path.name}: six {size}x{size} relief textures.\n"
        "# A scene file on its own (relief render object.toml), or an [[object]] to copy\n"
        "# into another scene (textures = the folder).\n\n"
        "[[object]]\n"
        'textures = "."\n'
        f"center = [{', '.join(repr(float(x)) for x in center)}]\n"
        f"size = [{', '.join(repr(float(x)) for x in box)}]\n"
        f'mesh = "{rel_mesh}"   # the source: the `mesh` method\'s ground truth\n'
    )
    target = out_dir / "object.toml"
    tmp = out_dir / ".object.toml.tmp"
    tmp.write_text(toml, encoding="utf-8")
    os.replace(tmp, target)
    return target
