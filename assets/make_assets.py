"""Make the bundled scenes' images, deterministically (no downloads, no randomness
beyond fixed seeds). Run: python assets/make_assets.py — it rewrites assets/default/.

The default scene is a cobblestone floor and a brick wall: both show parallax, deep
grooves (self-occlusion at low views) and smooth bevels.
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
# The bundled default scene: a cobblestone floor and a brick wall behind it.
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


def main() -> None:
    out = HERE / "default"
    out.mkdir(exist_ok=True)
    for name, (color, depth) in (("bricks", bricks()), ("cobbles", cobbles())):
        write_image(out / f"{name}_color.png", color, dtype="uint8")
        write_image(out / f"{name}_depth.png", depth, dtype="uint16")
    (out / "scene.toml").write_text(SCENE, encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
