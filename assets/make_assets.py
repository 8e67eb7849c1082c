"""Make the bundled scenes, deterministically (no downloads, no randomness beyond fixed
seeds). Run: python assets/make_assets.py — it rewrites assets/courtyard/, assets/objects/
and assets/default/.

- courtyard: a cobblestone floor and a brick wall, two relief quads: parallax, deep
  grooves (self-occlusion at low views) and smooth bevels.
- objects: two procedural meshes with vertex colours — a figure with concavities and thin
  parts, and a smooth blob — each baked into six 256² relief textures.
- default: the two objects on a polygon floor beside a brick relief wall.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from relief_core.imageio import write_image

HERE = Path(__file__).resolve().parent


def _value_noise(shape: tuple[int, int], cells: int, rng: np.random.Generator) -> np.ndarray:
    """Smooth periodic noise in [0, 1]: bicubic-eased interpolation of a random lattice."""
    h, w = shape
    lattice = rng.random((cells, cells))
    y = np.arange(h) / h * cells
    x = np.arange(w) / w * cells
    y0, x0 = np.floor(y).astype(int), np.floor(x).astype(int)
    fy, fx = y - y0, x - x0
    fy, fx = fy * fy * (3 - 2 * fy), fx * fx * (3 - 2 * fx)
    a = lattice[np.ix_(y0 % cells, x0 % cells)]
    b = lattice[np.ix_(y0 % cells, (x0 + 1) % cells)]
    c = lattice[np.ix_((y0 + 1) % cells, x0 % cells)]
    d = lattice[np.ix_((y0 + 1) % cells, (x0 + 1) % cells)]
    top = a + (b - a) * fx[None, :]
    bot = c + (d - c) * fx[None, :]
    return top + (bot - top) * fy[:, None]


def bricks(n: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """A running-bond brick wall: colour and depth (0 = brick face, 1 = deep mortar)."""
    rng = np.random.default_rng(7)
    bh, bw, mortar = n // 8, n // 4, max(2, n // 64)
    y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
    row = np.floor(y / bh).astype(int)
    xs = x + (row % 2) * (bw / 2)
    col = np.floor(xs / bw).astype(int)
    # Distance to the nearest mortar line, in pixels.
    dy = np.minimum(y - row * bh, (row + 1) * bh - y)
    dx = np.minimum(xs - col * bw, (col + 1) * bw - xs)
    edge = np.minimum(dx, dy) - mortar / 2
    bevel = np.clip(edge / (mortar * 1.5), 0.0, 1.0)
    bevel = np.sin(bevel * np.pi / 2)  # rounded brick edges
    noise = _value_noise((n, n), 32, rng)
    depth = np.where(edge > 0, 0.55 * (1 - bevel) + 0.06 * noise, 0.9 + 0.05 * noise)
    tint = rng.random((16, 16))[row % 16, col % 16]
    brick = np.stack([0.55 + 0.2 * tint, 0.22 + 0.08 * tint, 0.16 + 0.05 * tint], -1)
    brick *= (0.85 + 0.3 * noise)[:, :, None]
    grout = np.array([0.62, 0.6, 0.56]) * (0.8 + 0.3 * noise)[:, :, None]
    color = np.where((edge > 0)[:, :, None], brick, grout)
    return np.clip(color, 0, 1), np.clip(depth, 0, 1)


def cobbles(n: int = 256, stones: int = 36) -> tuple[np.ndarray, np.ndarray]:
    """Rounded stones in sand (a periodic Voronoi pattern): colour and depth."""
    rng = np.random.default_rng(11)
    seeds = rng.random((stones, 2)) * n
    y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
    # Periodic distances to every seed (3×3 tiling), nearest two.
    dist = np.full((stones * 9, n, n), np.inf)
    k = 0
    for oy in (-n, 0, n):
        for ox in (-n, 0, n):
            for s in seeds:
                dist[k] = np.hypot(x - s[0] - ox, y - s[1] - oy)
                k += 1
    part = np.partition(dist, 1, axis=0)
    d1, d2 = part[0], part[1]
    nearest = np.argmin(dist, axis=0) % stones
    gap = (d2 - d1) / 2  # distance to the cell border
    dome = np.clip(gap / (n / 14), 0.0, 1.0)
    height = np.sqrt(1 - (1 - dome) ** 2)  # a rounded profile
    noise = _value_noise((n, n), 16, rng)
    depth = 1.0 - 0.85 * height + 0.05 * noise
    shade = rng.random(stones)[nearest]
    warmth = rng.random(stones)[nearest] - 0.5  # some stones bluish, some brownish
    grey = 0.35 + 0.35 * shade
    stone = np.stack([grey + 0.08 * warmth, grey + 0.02 * warmth, grey - 0.08 * warmth], -1)
    stone *= (0.75 + 0.4 * noise)[:, :, None] * (0.75 + 0.25 * height)[:, :, None]
    sand = np.array([0.50, 0.40, 0.26]) * (0.8 + 0.3 * noise)[:, :, None]
    t = np.clip(height * 3, 0, 1)[:, :, None]
    color = sand * (1 - t) + stone * t
    return np.clip(color, 0, 1), np.clip(depth, 0, 1)


SCENE = """\
# The courtyard: a cobblestone floor and a brick wall behind it, two relief quads.
# Made by assets/make_assets.py.

[camera]
eye = [0.9, -2.6, 1.5]
target = [0.0, 0.1, 0.25]
up = [0.0, 0.0, 1.0]
fov = 45.0

[light]
direction = [-0.5, -0.6, 1.0]
color = [1.0, 0.97, 0.9]
ambient = 0.2

[render]
background = [0.05, 0.06, 0.08]

[[relief]]                      # the floor: capture plane z = 0, stones sink to z = -0.12
name = "cobbles"
color = "cobbles_color.png"
depth = "cobbles_depth.png"     # 16-bit
origin = [-1.0, -1.0, 0.0]
u_axis = [2.0, 0.0, 0.0]
v_axis = [0.0, 2.0, 0.0]
depth_axis = [0.0, 0.0, -0.12]

[[relief]]                      # the wall: capture plane y = 0.88, mortar 0.12 deep
name = "bricks"
color = "bricks_color.png"
depth = "bricks_depth.png"      # 16-bit
origin = [-1.0, 0.88, -0.12]
u_axis = [2.0, 0.0, 0.0]
v_axis = [0.0, 0.0, 1.2]
depth_axis = [0.0, 0.12, 0.0]
"""


def figure():
    """A chess-piece-like figure: a lathed body with a concave waist, a thin neck, a collar
    and a ball head, two thin arms through the collar, and a hole through the base."""
    import trimesh

    profile = np.array(
        [
            [0.0, 0.0],
            [0.34, 0.0],
            [0.34, 0.06],
            [0.27, 0.1],
            [0.16, 0.2],
            [0.12, 0.34],
            [0.11, 0.5],
            [0.2, 0.56],
            [0.2, 0.6],
            [0.07, 0.64],
            [0.06, 0.72],
            [0.09, 0.76],
            [0.15, 0.85],
            [0.15, 0.93],
            [0.09, 1.02],
            [0.0, 1.05],
        ]
    )
    body = trimesh.creation.revolve(profile, sections=96)
    arm = trimesh.creation.cylinder(radius=0.028, height=0.72, sections=24)
    arm.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    arm.apply_translation([0.0, 0.0, 0.58])
    arm2 = arm.copy()
    arm2.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1]))
    ring = trimesh.creation.annulus(r_min=0.22, r_max=0.3, height=0.05, sections=64)
    ring.apply_translation([0.0, 0.0, 0.26])
    parts = [body, arm, arm2, ring]
    colors = []
    for k, p in enumerate(parts):
        z = p.vertices[:, 2]
        base = np.array([[0.55, 0.3, 0.15], [0.2, 0.45, 0.7], [0.75, 0.6, 0.15], [0.8, 0.8, 0.75]])[
            k
        ]
        stripe = 0.85 + 0.15 * np.sign(np.sin(z * 40.0))
        shade = (0.7 + 0.3 * z / 1.05)[:, None] * stripe[:, None]
        colors.append(np.clip(base * shade, 0, 1))
    mesh = trimesh.util.concatenate(parts)
    mesh.visual.vertex_colors = np.round(np.concatenate(colors) * 255).astype(np.uint8)
    return mesh


def blob():
    """A smooth lumpy sphere, coloured by its normal."""
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    v = m.vertices
    theta, phi = np.arccos(np.clip(v[:, 2], -1, 1)), np.arctan2(v[:, 1], v[:, 0])
    r = 0.4 * (1.0 + 0.12 * np.sin(3 * theta) * np.cos(2 * phi) + 0.08 * np.cos(4 * theta))
    m.vertices = v * r[:, None] * np.array([1.0, 0.85, 0.9])
    from relief_core.meshes import _vertex_normals

    n = _vertex_normals(np.asarray(m.vertices), np.asarray(m.faces))
    c = 0.45 + 0.4 * np.abs(n) * np.array([1.0, 0.7, 0.4]) + 0.1
    m.visual.vertex_colors = np.round(np.clip(c, 0, 1) * 255).astype(np.uint8)
    return m


def checker_floor(size: float = 4.0, cells: int = 8):
    """A flat polygon floor at z = 0: checker squares, each with its own four vertices."""
    import trimesh

    verts, faces, cols = [], [], []
    step = size / cells
    for i in range(cells):
        for j in range(cells):
            x0, y0 = -size / 2 + i * step, -size / 2 + j * step
            k = len(verts)
            verts += [
                [x0, y0, 0],
                [x0 + step, y0, 0],
                [x0 + step, y0 + step, 0],
                [x0, y0 + step, 0],
            ]
            faces += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
            c = [0.62, 0.6, 0.55] if (i + j) % 2 else [0.32, 0.33, 0.35]
            cols += [c] * 4
    mesh = trimesh.Trimesh(vertices=verts, faces=faces, process=False)
    mesh.visual.vertex_colors = np.round(np.array(cols) * 255).astype(np.uint8)
    return mesh


DEFAULT_SCENE = """\
# The bundled default scene: two relief objects (each a box of six relief textures baked
# from a mesh) on a polygon floor, beside a brick relief wall. Made by assets/make_assets.py.

[camera]
eye = [1.1, -3.0, 1.6]
target = [0.0, 0.2, 0.45]
up = [0.0, 0.0, 1.0]
fov = 45.0

[light]
direction = [-0.5, -0.7, 1.0]
color = [1.0, 0.97, 0.9]
ambient = 0.25

[render]
background = [0.05, 0.06, 0.08]

[[mesh]]                        # the floor: polygons in the same depth buffer
file = "floor.ply"

[[relief]]                      # the wall: capture plane y = 1.2, mortar 0.12 deep
name = "bricks"
color = "../courtyard/bricks_color.png"
depth = "../courtyard/bricks_depth.png"
origin = [-1.5, 1.2, 0.0]
u_axis = [3.0, 0.0, 0.0]
v_axis = [0.0, 0.0, 1.5]
depth_axis = [0.0, 0.12, 0.0]

[[object]]                      # a figure: concavities, thin arms, a ring
name = "figure"
textures = "../objects/figure"
center = [{fc}]
size = [{fs}]

[[object]]                      # a smooth blob
name = "blob"
textures = "../objects/blob"
center = [{bc}]
size = [{bs}]
"""


HIGHLIGHTS_SCENE = """\
# The paper's Figure 12: light mapping with green highlights. The courtyard's two relief
# textures (the paper's Table 1 scene: two 256² reliefs) lit by a light map whose specular
# lobe is green. `relief render assets/highlights/scene.toml --mode lightmap --out x.png`.
# Made by assets/make_assets.py.

[camera]
eye = [0.9, -2.6, 1.5]
target = [0.0, 0.1, 0.25]
up = [0.0, 0.0, 1.0]
fov = 45.0

[light]
direction = [0.3, 0.9, 0.7]     # from behind the wall: highlights face the viewer
color = [1.0, 0.97, 0.9]
ambient = 0.25

[lightmap]
source = "light"
exponent = 24.0
specular = [0.15, 0.9, 0.2]     # green highlights

[render]
background = [0.05, 0.06, 0.08]

[[relief]]
name = "cobbles"
color = "../courtyard/cobbles_color.png"
depth = "../courtyard/cobbles_depth.png"
origin = [-1.0, -1.0, 0.0]
u_axis = [2.0, 0.0, 0.0]
v_axis = [0.0, 2.0, 0.0]
depth_axis = [0.0, 0.0, -0.12]

[[relief]]
name = "bricks"
color = "../courtyard/bricks_color.png"
depth = "../courtyard/bricks_depth.png"
origin = [-1.0, 0.88, -0.12]
u_axis = [2.0, 0.0, 0.0]
v_axis = [0.0, 0.0, 1.2]
depth_axis = [0.0, 0.12, 0.0]
"""


def main() -> None:
    courtyard = HERE / "courtyard"
    courtyard.mkdir(exist_ok=True)
    for name, (color, depth) in (("bricks", bricks()), ("cobbles", cobbles())):
        write_image(courtyard / f"{name}_color.png", color, dtype="uint8")
        write_image(courtyard / f"{name}_depth.png", depth, dtype="uint16")
    (courtyard / "scene.toml").write_text(SCENE, encoding="utf-8")
    print(f"wrote {courtyard}")
    highlights = HERE / "highlights"
    highlights.mkdir(exist_ok=True)
    (highlights / "scene.toml").write_text(HIGHLIGHTS_SCENE, encoding="utf-8")
    print(f"wrote {highlights}")

    from relief_core.bake import bake
    from relief_core.scene_file import load_scene

    objects = HERE / "objects"
    objects.mkdir(exist_ok=True)
    placed = {}
    # Baked with the defaults (--layers auto: the figure gets three layers per face, the
    # blob one), as a user's own model would be.
    for name, make, where in (
        ("figure", figure, (-0.6, 0.15)),
        ("blob", blob, (0.75, -0.25)),
    ):
        make().export(objects / f"{name}.ply")
        toml = bake(objects / f"{name}.ply", objects / name, 256)
        obj = load_scene(toml).objects[0]
        centre = [where[0], where[1], float(obj.size[2]) / 2]  # standing on the floor
        placed[name] = (
            ", ".join(f"{x:.4f}" for x in centre),
            ", ".join(f"{x:.4f}" for x in obj.size),
        )
        print(f"baked {toml}")
    default = HERE / "default"
    default.mkdir(exist_ok=True)
    checker_floor().export(default / "floor.ply")
    (default / "scene.toml").write_text(
        DEFAULT_SCENE.format(
            fc=placed["figure"][0],
            fs=placed["figure"][1],
            bc=placed["blob"][0],
            bs=placed["blob"][1],
        ),
        encoding="utf-8",
    )
    print(f"wrote {default}")


if __name__ == "__main__":
    main()
