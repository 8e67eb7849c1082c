"""Cube maps (paper §4.4–4.5): the environment for reflection mapping and light maps.

A cube map is six square faces in GL's order and orientation (+x, −x, +y, −y, +z, −z; row 0
of each face is its t = 0 row, as GL uploads it), holding linear RGB. World directions are
the scene's: +z up, as docs/design.md's cameras are.

Sources: a built-in procedural sky (the default), a lat-long image (columns: azimuth, from
−x at the left edge through +y, +x at the centre, −y; rows: from the zenith at the top to
the nadir at the bottom, as seen from inside), or six face images. Light maps are cube
maps of light intensity: a diffuse one looked up by the normal, a specular lobe looked up
by the reflection vector — from the scene's light or convolved from the environment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from relief_core.errors import InputError
from relief_core.imageio import read_image
from relief_core.scene import CubeMap

CUBE_FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
DEFAULT_SUN = np.array([0.4, -0.5, 1.0]) / np.linalg.norm([0.4, -0.5, 1.0])


def _face_coords(n: int) -> tuple[np.ndarray, np.ndarray]:
    """sc (along a row) and tc (down the rows) of each texel centre, in (−1, 1)."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    sc, tc = np.meshgrid(c, c)
    return sc, tc


def face_directions(n: int) -> np.ndarray:
    """(6, n, n, 3) unit directions of the texel centres (the GL cube-map table inverted)."""
    sc, tc = _face_coords(n)
    one = np.ones_like(sc)
    dirs = np.stack(
        [
            np.stack([one, -tc, -sc], -1),
            np.stack([-one, -tc, sc], -1),
            np.stack([sc, one, tc], -1),
            np.stack([sc, -one, -tc], -1),
            np.stack([sc, -tc, one], -1),
            np.stack([-sc, -tc, -one], -1),
        ]
    )
    return dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)


def texel_solid_angles(n: int) -> np.ndarray:
    """(n, n) exact solid angle of each texel of a face (the same on all six)."""

    def corner(x: np.ndarray, y: np.ndarray) -> np.ndarray:  # the area from the face's centre
        return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))

    e = np.linspace(-1.0, 1.0, n + 1)
    x0, y0 = np.meshgrid(e[:-1], e[:-1])
    x1, y1 = np.meshgrid(e[1:], e[1:])
    return corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)


def sample_cube(cube: CubeMap, dirs: np.ndarray) -> np.ndarray:
    """Nearest-texel lookup of directions (…, 3): the reference for the GPU's lookups."""
    d = dirs.reshape(-1, 3)
    ax = np.argmax(np.abs(d), axis=1)
    m = np.abs(d[np.arange(len(d)), ax])
    x, y, z = d[:, 0] / m, d[:, 1] / m, d[:, 2] / m
    pos = d[np.arange(len(d)), ax] > 0
    face = 2 * ax + (~pos)
    sc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4], [-z, z, x, x, x], -x)
    tc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4], [-y, -y, z, -z, -y], -y)
    n = cube.size
    i = np.clip(((sc + 1) / 2 * n).astype(int), 0, n - 1)
    j = np.clip(((tc + 1) / 2 * n).astype(int), 0, n - 1)
    return cube.faces[face, j, i].reshape(*dirs.shape[:-1], 3)


# --- sources ----------------------------------------------------------------------------------


def latlong_coords(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) in [0, 1] of unit directions in a lat-long image (see the module's docstring)."""
    u = 0.5 * (1.0 - np.arctan2(dirs[..., 1], dirs[..., 0]) / math.pi)
    v = np.arccos(np.clip(dirs[..., 2], -1.0, 1.0)) / math.pi
    return u, v


def latlong_directions(width: int, height: int) -> np.ndarray:
    """(height, width, 3) directions of a lat-long image's texel centres."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    phi, theta = math.pi * (1.0 - 2.0 * uu), math.pi * vv
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)


def sample_latlong(image: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Bilinear lookup in a lat-long image, wrapping in azimuth."""
    h, w = image.shape[:2]
    u, v = latlong_coords(dirs)
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x).astype(int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2) if h > 1 else np.zeros_like(x0)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    y1 = np.minimum(y0 + 1, h - 1)
    xa, xb = x0 % w, (x0 + 1) % w
    top = image[y0, xa] * (1 - fx) + image[y0, xb] * fx
    bottom = image[y1, xa] * (1 - fx) + image[y1, xb] * fx
    return top * (1 - fy) + bottom * fy


def cube_from_latlong(image: np.ndarray, size: int | None = None) -> CubeMap:
    """Resample a lat-long image into a cube map (OpenImageIO has no such conversion)."""
    if size is None:
        size = int(np.clip(2 ** round(math.log2(max(image.shape[1] / 4, 1))), 16, 512))
    faces = sample_latlong(image.astype(np.float64), face_directions(size))
    return CubeMap(faces.astype(np.float32))


def procedural_sky(size: int = 128, sun: np.ndarray = DEFAULT_SUN) -> CubeMap:
    """The default environment: a blue sky fading to a pale horizon, a sun, and a checkered
    ground (something a mirror visibly reflects), in linear light."""
    d = face_directions(size)
    z = d[..., 2:3]
    zenith, horizon = np.array([0.18, 0.35, 0.85]), np.array([0.8, 0.87, 0.95])
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(z, 0.0, 1.0))
    # The ground plane one unit below, in unit squares, fading to its mean at the horizon
    # where the squares would alias.
    with np.errstate(divide="ignore", invalid="ignore"):
        gx, gy = d[..., 0] / -d[..., 2], d[..., 1] / -d[..., 2]
        check = ((np.floor(gx) + np.floor(gy)) % 2.0)[..., None]
    check = np.nan_to_num(check)
    fade = np.clip(-z * 4.0, 0.0, 1.0)
    light_sq, dark_sq = np.array([0.42, 0.36, 0.28]), np.array([0.14, 0.12, 0.1])
    ground = (light_sq + dark_sq) / 2 + fade * (check - 0.5) * (light_sq - dark_sq)
    t = np.clip(z / 0.01 * 0.5 + 0.5, 0.0, 1.0)  # a soft horizon line
    env = ground + (sky - ground) * t
    cos_sun = d @ sun
    rim = math.cos(math.radians(2.5))
    disc = np.clip((cos_sun - rim) / (1.0 - rim) * 4.0, 0.0, 1.0)  # soft-edged, 2.5° wide
    glow = np.clip(cos_sun, 0.0, 1.0) ** 200
    sun_light = disc[..., None] * np.array([30.0, 27.0, 22.0]) + 1.5 * glow[..., None]
    env += sun_light * (z > 0)
    return CubeMap(env.astype(np.float32))


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _linear_rgb(path: Path, where: str) -> np.ndarray:
    """An environment image as linear RGB (integer images are sRGB-encoded)."""
    img = read_image(path)
    px = img.pixels
    if px.shape[2] < 3:
        px = np.repeat(px[:, :, :1], 3, axis=2)
    rgb = px[:, :, :3].astype(np.float64)
    if not np.all(np.isfinite(rgb)) or rgb.min() < 0.0:
        raise InputError(f"{where} {path}", "environment radiance must be finite and >= 0")
    return rgb if img.is_float else srgb_to_linear(rgb)


def load_latlong(path: Path, where: str) -> CubeMap:
    rgb = _linear_rgb(path, where)
    h, w = rgb.shape[:2]
    if w < 2 or h < 1:
        raise InputError(
            f"{where} {path}", f"a lat-long image needs at least 2x1 texels, got {w}x{h}"
        )
    return cube_from_latlong(rgb)


def load_faces(paths: list[Path], where: str) -> CubeMap:
    faces = []
    for name, path in zip(CUBE_FACES, paths, strict=True):
        rgb = _linear_rgb(path, f"{where} ({name})")
        h, w = rgb.shape[:2]
        if h != w:
            raise InputError(f"{where} ({name}) {path}", f"a cube face must be square, got {w}x{h}")
        if faces and faces[0].shape != rgb.shape:
            n0 = faces[0].shape[0]
            raise InputError(
                f"{where} ({name}) {path}",
                f"is {w}x{h} but the +x face is {n0}x{n0}: all six must match",
            )
        faces.append(rgb)
    return CubeMap(np.stack(faces).astype(np.float32))


# --- light maps -------------------------------------------------------------------------------


@dataclass
class LightMap:
    """Light intensity by direction (paper §4.5): ``diffuse`` looked up by the normal (times
    the albedo), ``specular`` by the reflection vector (added)."""

    diffuse: CubeMap
    specular: CubeMap


def lightmap_from_light(
    direction: np.ndarray,
    color: np.ndarray,
    ambient: float,
    specular: np.ndarray,
    exponent: float,
    size: int = 32,
) -> LightMap:
    """One directional light: the diffuse map is exactly the Gouraud/normal modes' lighting,
    ambient + (1 − ambient)·color·max(n·l, 0); the specular lobe is specular·max(r·l, 0)^e."""
    d = face_directions(size)
    cos = d @ (direction / np.linalg.norm(direction))
    diffuse = ambient + (1.0 - ambient) * np.clip(cos, 0.0, None)[..., None] * color
    lobe = np.clip(cos, 0.0, None)[..., None] ** exponent * specular
    return LightMap(CubeMap(diffuse.astype(np.float32)), CubeMap(lobe.astype(np.float32)))


def _downsampled(cube: CubeMap, size: int) -> CubeMap:
    n = cube.size
    if n <= size or n % size:
        return cube
    k = n // size
    f = cube.faces.reshape(6, size, k, size, k, 3).mean(axis=(2, 4))
    return CubeMap(f)


def _convolve(src: CubeMap, size: int, exponent: float) -> np.ndarray:
    """∫ L(ω) max(n·ω, 0)^e dω for every texel direction n of a size² cube, (6·size², 3)."""
    w_dirs = face_directions(src.size).reshape(-1, 3).astype(np.float32)
    weights = np.tile(texel_solid_angles(src.size).ravel(), 6)
    weighted = (src.faces.reshape(-1, 3) * weights[:, None]).astype(np.float32)
    out_dirs = face_directions(size).reshape(-1, 3).astype(np.float32)
    out = np.empty((len(out_dirs), 3), np.float32)
    for a in range(0, len(out_dirs), 1024):
        cos = np.maximum(out_dirs[a : a + 1024] @ w_dirs.T, np.float32(0.0))
        if exponent != 1.0:
            cos **= np.float32(exponent)
        out[a : a + 1024] = cos @ weighted
    return out.astype(np.float64)


def lightmap_from_environment(
    env: CubeMap, exponent: float, size: int = 32, env_size: int = 32
) -> LightMap:
    """Convolve the environment: cosine-weighted irradiance E(n)/π (a white Lambertian
    surface's radiance) and the normalised Phong lobe (e+1)/2π ∫ L max(r·ω, 0)^e dω."""
    src = _downsampled(env, env_size)
    diffuse = _convolve(src, size, 1.0) / math.pi
    lobe = _convolve(src, size, exponent) * (exponent + 1) / (2 * math.pi)
    shape = (6, size, size, 3)
    return LightMap(
        CubeMap(diffuse.reshape(shape).astype(np.float32)),
        CubeMap(lobe.reshape(shape).astype(np.float32)),
    )
