"""Textured models made deterministically, written as the files a user would bring (OBJ +
MTL + PNG, GLB, PLY), to bake and measure against their own `mesh` truth (`relief bench
sphere`, the tests). None is tuned to pass: each is what its name says.

- ``checker-body``: a lathed body (a vase) UV-mapped around its axis, with a 1024² map of
  sharp 64-texel checks in six colours (OBJ + MTL).
- ``crate-and-ball``: glTF (Y-up) with two materials and three nodes: a crate with a
  brick texture and its tangent-space normal map, turned and scaled by its node, and a
  red ball on it, moved by its own (GLB).
- ``leaf-card``: two crossed quads with a leaf texture whose alpha cuts the leaves out,
  alphaMode MASK, double-sided (GLB): what foliage cards are.
- ``open-bowl``: a bowl that is one sheet of surface, open at the top, coloured by height;
  from above its inside is its back side (PLY).
- ``three-materials``: one OBJ with three materials: a striped texture, a plain Kd colour
  and a checker texture (OBJ + MTL + PNG).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from relief_core.bake import bake
from relief_core.imageio import write_image
from relief_core.models import default_up, linear_to_srgb, load_model, srgb_to_linear

PALETTE = np.array(
    [
        [0.85, 0.20, 0.15],
        [0.95, 0.80, 0.20],
        [0.20, 0.55, 0.85],
        [0.15, 0.65, 0.30],
        [0.92, 0.92, 0.88],
        [0.30, 0.20, 0.45],
    ]
)


def checks(size: int, cell: int, seed_shift: int = 0) -> np.ndarray:
    """RGB checks of ``cell`` texels from PALETTE, sharp-edged (sRGB values in [0, 1])."""
    i, j = np.mgrid[0:size, 0:size] // cell
    return PALETTE[(i * 7 + j * 3 + seed_shift) % len(PALETTE)]


def _lathe(profile: np.ndarray, sections: int):
    """A surface of revolution about z from ``profile`` (r, z) rows, top first, UV-mapped (u
    around, v along the profile from the top of the image), as (vertices, faces, uv). The
    seam column is duplicated so that u runs 0..1; a profile whose ends lie on the axis
    closes the surface there."""
    rows = len(profile)
    az = np.linspace(0.0, 2.0 * np.pi, sections + 1)
    r, z = profile[:, 0], profile[:, 1]
    x = r[:, None] * np.cos(az)[None, :]
    y = r[:, None] * np.sin(az)[None, :]
    zz = np.repeat(z[:, None], sections + 1, axis=1)
    verts = np.stack([x, y, zz], -1).reshape(-1, 3)
    length = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
    v = length / length[-1]
    uu, vv = np.meshgrid(np.linspace(0.0, 1.0, sections + 1), v)
    uv = np.stack([uu.ravel(), vv.ravel()], -1)
    idx = np.arange(rows * (sections + 1)).reshape(rows, sections + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    return verts, faces, uv


def _write_obj(path: Path, parts: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], mtl: str):
    """An OBJ of parts (material name, vertices, faces, uv with v from the image's top) and
    its MTL text, written beside it."""
    lines = [f"mtllib {path.stem}.mtl"]
    base = 1
    for name, v, f, uv in parts:
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
        lines += [f"vt {s:.6f} {1.0 - t:.6f}" for s, t in uv]  # OBJ's v runs up
        lines.append(f"usemtl {name}")
        lines += [
            f"f {a + base}/{a + base} {b + base}/{b + base} {c + base}/{c + base}" for a, b, c in f
        ]
        base += len(v)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (path.parent / f"{path.stem}.mtl").write_text(mtl, encoding="utf-8")


def vase_profile(rows: int = 48) -> np.ndarray:
    """A closed body of revolution, 1 tall: a foot, a belly, a neck, a lip."""
    t = np.linspace(0.0, 1.0, rows)
    z = t
    r = 0.22 + 0.12 * np.sin(np.pi * t * 1.6 + 0.2) - 0.06 * np.sin(np.pi * t * 4.0)
    r = np.clip(r, 0.05, None)
    # Close both ends on the axis.
    profile = np.column_stack([r, z])
    return np.concatenate([[[0.0, 0.0]], profile, [[0.0, 1.0]]])[::-1]  # top first


def checker_body(folder: Path, sections: int = 96, texels: int = 1024) -> Path:
    """``sections`` around (and half as many rows), a map of ``texels``² in 16² checks."""
    verts, faces, uv = _lathe(vase_profile(sections // 2), sections)
    write_image(folder / "checks.png", checks(texels, texels // 16), dtype="uint8")
    path = folder / "checker-body.obj"
    _write_obj(path, [("checks", verts, faces, uv)], "newmtl checks\nKd 1 1 1\nmap_Kd checks.png\n")
    return path


def _bricks(n: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """A brick texture and its tangent-space normal map (mortar grooves), n²."""
    y, x = np.mgrid[0:n, 0:n] + 0.5
    row = (y // 32).astype(int)
    bx = (x + 32 * (row % 2)) % 64
    by = y % 32
    mortar_d = np.minimum(np.minimum(bx, 64 - bx), np.minimum(by, 32 - by))
    height = np.clip(mortar_d / 4.0, 0.0, 1.0)
    color = np.where(height[..., None] < 1.0, [0.75, 0.72, 0.66], [0.62, 0.25, 0.18])
    color = color * (0.9 + 0.1 * ((row * 37 + (x + 32 * (row % 2)) // 64 * 11) % 5)[..., None] / 4)
    gy, gx = np.gradient(height * 3.0)
    # Tangent space: x right, y up the image (rows run down), z out of the surface.
    normal = np.stack([-gx, gy, np.ones_like(gx)], -1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return np.clip(color, 0, 1), 0.5 * normal + 0.5


def crate_and_ball(folder: Path) -> Path:

    color, normal = _bricks()
    crate = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    # Per-face UVs: every face of the box the whole texture.
    crate.unmerge_vertices()
    v = crate.vertices
    n = crate.face_normals.repeat(3, axis=0)
    axis = np.abs(n).argmax(axis=1)
    uvs = np.zeros((len(v), 2))
    for k, (i, j) in enumerate(((1, 2), (0, 2), (0, 1))):
        sel = axis == k
        uvs[sel] = v[sel][:, [i, j]] + 0.5
    crate.visual = trimesh.visual.TextureVisuals(
        uv=uvs,
        material=trimesh.visual.material.PBRMaterial(
            name="bricks",
            baseColorTexture=Image.fromarray(np.round(color * 255).astype(np.uint8)),
            normalTexture=Image.fromarray(np.round(normal * 255).astype(np.uint8)),
        ),
    )
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    ball.visual = trimesh.visual.TextureVisuals(
        uv=np.zeros((len(ball.vertices), 2)),
        material=trimesh.visual.material.PBRMaterial(
            name="red", baseColorFactor=[0.8, 0.08, 0.05, 1.0]
        ),
    )
    scene = trimesh.Scene()
    tf = trimesh.transformations
    # glTF is Y-up: the crate stands on y = 0, turned 30° about y and flattened; the ball on it.
    turn = tf.rotation_matrix(np.radians(30), [0, 1, 0]) @ np.diag([1.0, 0.6, 0.8, 1.0])
    scene.add_geometry(
        crate, node_name="crate", transform=tf.translation_matrix([0, 0.3, 0]) @ turn
    )
    scene.add_geometry(ball, node_name="ball", transform=tf.translation_matrix([0.1, 0.9, 0.05]))
    path = folder / "crate-and-ball.glb"
    path.write_bytes(scene.export(file_type="glb"))
    return path


def _leaves(n: int = 256) -> np.ndarray:
    """RGBA: leaf-shaped blobs on transparent ground (alpha 0 between them)."""
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n
    rgba = np.zeros((n, n, 4))
    rng = np.random.default_rng(7)
    for _ in range(14):
        cx, cy = rng.uniform(0.15, 0.85, 2)
        a = rng.uniform(0, np.pi)
        dx, dy = x - cx, y - cy
        u = dx * np.cos(a) + dy * np.sin(a)
        w = -dx * np.sin(a) + dy * np.cos(a)
        inside = (u / 0.16) ** 2 + (w / 0.07) ** 2 < 1.0
        green = np.array([0.2, 0.5 + 0.3 * rng.random(), 0.15])
        rgba[inside, :3] = green * (0.8 + 0.2 * np.cos(u[inside] * 40))[:, None]
        rgba[inside, 3] = 1.0
    stem = (np.abs(x - 0.5) < 0.015) & (y > 0.1)
    rgba[stem] = [0.35, 0.25, 0.1, 1.0]
    return rgba


def leaf_card(folder: Path) -> Path:

    rgba = _leaves()
    image = Image.fromarray(np.round(rgba * 255).astype(np.uint8), "RGBA")
    material = trimesh.visual.material.PBRMaterial(
        name="leaves", baseColorTexture=image, alphaMode="MASK", alphaCutoff=0.5, doubleSided=True
    )
    scene = trimesh.Scene()
    for k, angle in enumerate((0.0, 90.0)):
        # A unit quad standing in the x-y plane (glTF: y up), turned about y.
        v = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0.5, 1, 0], [-0.5, 1, 0]], float)
        quad = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
        quad.visual = trimesh.visual.TextureVisuals(
            uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), material=material
        )
        turn = trimesh.transformations.rotation_matrix(np.radians(angle), [0, 1, 0])
        scene.add_geometry(quad, node_name=f"card{k}", transform=turn)
    path = folder / "leaf-card.glb"
    path.write_bytes(scene.export(file_type="glb"))
    return path


def open_bowl(folder: Path) -> Path:

    rows, sections = 24, 64
    t = np.linspace(0.0, np.pi / 2 * 0.95, rows)  # from the bottom to near the rim
    profile = np.column_stack([0.5 * np.sin(t), 0.5 - 0.5 * np.cos(t)])[::-1]
    profile = np.concatenate([profile, [[0.0, 0.0]]])  # closed at the bottom only
    verts, faces, _ = _lathe(profile, sections)
    # One sheet: weld the seam (u = 0 and u = 1 are one column here).
    cols = sections + 1
    idx = np.arange(len(verts)).reshape(-1, cols)
    remap = idx.copy()
    remap[:, -1] = idx[:, 0]
    faces = remap.ravel()[faces]
    keep = np.ones(len(verts), bool)
    keep[idx[:, -1]] = False
    new = np.cumsum(keep) - 1
    verts, faces = verts[keep], new[faces]
    bands = np.floor(verts[:, 2] * 10).astype(int) % 3
    colors = PALETTE[[0, 2, 4]][bands]
    mesh = trimesh.Trimesh(verts, faces, process=False)
    mesh.visual.vertex_colors = np.column_stack(
        [np.round(colors * 255), np.full(len(verts), 255)]
    ).astype(np.uint8)
    path = folder / "open-bowl.ply"
    mesh.export(path)
    return path


def three_materials(folder: Path) -> Path:
    n = 256
    x = np.mgrid[0:n, 0:n][1]
    stripes = np.where(((x // 16) % 2)[..., None] == 0, [0.55, 0.35, 0.2], [0.8, 0.6, 0.35])
    write_image(folder / "stripes.png", stripes, dtype="uint8")
    write_image(folder / "small-checks.png", checks(n, 32, 2), dtype="uint8")
    # A block, a pillar and a cone side by side, each its own material.
    block_v, block_f, block_uv = _lathe(
        np.array([[0.0, 0.3], [0.28, 0.3], [0.28, 0.0], [0.0, 0.0]]), 4
    )
    block_v = block_v + np.array([-0.45, 0.0, 0.0])
    pillar_v, pillar_f, pillar_uv = _lathe(
        np.array([[0.0, 0.8], [0.12, 0.8], [0.12, 0.0], [0.0, 0.0]]), 24
    )
    cone_v, cone_f, cone_uv = _lathe(np.array([[0.0, 0.6], [0.25, 0.0], [0.0, 0.0]]), 32)
    cone_v = cone_v + np.array([0.45, 0.0, 0.0])
    path = folder / "three-materials.obj"
    _write_obj(
        path,
        [
            ("stripes", block_v, block_f, block_uv * [4, 1]),
            ("plain", pillar_v, pillar_f, pillar_uv),
            ("checks", cone_v, cone_f, cone_uv * [2, 1]),
        ],
        "newmtl stripes\nKd 1 1 1\nmap_Kd stripes.png\n\n"
        "newmtl plain\nKd 0.2 0.45 0.7\n\n"
        "newmtl checks\nKd 1 1 1\nmap_Kd small-checks.png\n",
    )
    return path


# The textured models, by name: each writes its files into a folder and returns the model.
MODELS: dict[str, Callable[[Path], Path]] = {
    "checker-body": checker_body,
    "crate-and-ball": crate_and_ball,
    "leaf-card": leaf_card,
    "open-bowl": open_bowl,
    "three-materials": three_materials,
}


def vertex_colored_bake(model: Path, out: Path, ctx=None, layers: int | None = None) -> Path:
    """The model's bake from one colour per vertex — its base colour texture read at each
    vertex (trimesh's uv_to_color, what the bake used before it read textures texel by
    texel) — with the textured model as its `mesh` truth, so that the two are measured
    against the same surface."""

    mesh = load_model(model, default_up(model))
    colors = mesh.colors[:, :3].astype(np.float64)
    for part in mesh.part_list():
        m = mesh.materials[part.material]
        v = np.unique(mesh.faces[part.first : part.first + part.count])
        rgb = colors[v] * m.base_color[:3]
        if m.base_texture is not None and mesh.uv is not None:
            image = Image.fromarray(m.base_texture.pixels)
            uv_up = np.column_stack([mesh.uv[v, 0], 1.0 - mesh.uv[v, 1]])  # trimesh's v runs up
            texel = trimesh.visual.color.uv_to_color(uv_up, image)[:, :3] / 255.0
            rgb *= srgb_to_linear(texel)
        colors[v] = rgb
    out.mkdir(parents=True, exist_ok=True)
    ply = out / f"{model.stem}-per-vertex.ply"
    srgb = np.round(linear_to_srgb(colors) * 255).astype(np.uint8)
    alpha = np.full((len(srgb), 1), 255, np.uint8)
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, vertex_colors=np.hstack([srgb, alpha]),
                         process=False)  # fmt: skip
    tm.export(ply)
    toml = bake(ply, out / "baked", 256, ctx=ctx, layers=layers, up="z")
    text = toml.read_text(encoding="utf-8")
    rel = Path(os.path.relpath(model.resolve(), toml.parent.resolve())).as_posix()
    text = re.sub(r'^mesh = "[^"]*"', f'mesh = "{rel}"', text, flags=re.MULTILINE)
    text = re.sub(r'^mesh_up = "[^"]*"', f'mesh_up = "{default_up(model)}"', text, flags=re.M)
    toml.write_text(text, encoding="utf-8")
    return toml
