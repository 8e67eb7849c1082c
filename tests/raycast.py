"""An independent textured reference for the tests: a numpy ray caster of a model file,
written here from the formats' own rules, sharing no code with the renderer or the bake.

Each pixel casts a few rays (a regular grid inside it); each ray takes the nearest triangle
it crosses (Möller–Trumbore), from either side. At the hit its barycentric coordinates give
the texture coordinates and vertex colour (perspective-correct, being the true 3-D hit);
the base colour is factor × vertex colour × the texture read bilinearly in linear light
(8-bit sRGB texels decoded first), wrapped as the sampler says; an alpha mask lets the ray
go on to the next triangle. The pixel is the mean of its rays' linear colours where they
hit, sRGB-encoded, where most of them hit; its eye depth the nearest of theirs.
"""

from __future__ import annotations

import numpy as np

from relief_core.camera import Camera


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def _wrap(x: np.ndarray, mode: str) -> np.ndarray:
    if mode == "repeat":
        return x - np.floor(x)
    if mode == "mirror":
        return 1.0 - np.abs(np.mod(x, 2.0) - 1.0)
    return np.clip(x, 0.0, 1.0)


def bilinear(pixels: np.ndarray, srgb: bool, uv: np.ndarray, wrap: tuple[str, str]) -> np.ndarray:
    """RGBA at texture coordinates uv ((0, 0) the image's top-left corner), linear light."""
    img = pixels.astype(np.float64) / (255.0 if pixels.dtype == np.uint8 else 1.0)
    if srgb:
        img = img.copy()
        img[..., :3] = srgb_to_linear(img[..., :3])
    h, w = img.shape[:2]
    x = _wrap(uv[:, 0], wrap[0]) * w - 0.5
    y = _wrap(uv[:, 1], wrap[1]) * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]

    def texel(xi: np.ndarray, yi: np.ndarray) -> np.ndarray:
        xi = xi % w if wrap[0] == "repeat" else np.clip(xi, 0, w - 1)
        yi = yi % h if wrap[1] == "repeat" else np.clip(yi, 0, h - 1)
        return img[yi, xi]

    return (
        texel(x0, y0) * (1 - fx) * (1 - fy)
        + texel(x0 + 1, y0) * fx * (1 - fy)
        + texel(x0, y0 + 1) * (1 - fx) * fy
        + texel(x0 + 1, y0 + 1) * fx * fy
    )


def _hits(origin: np.ndarray, dirs: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, ...]:
    """Ray parameter t (inf: no hit) and barycentrics (u, v) of every ray × triangle."""
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(dirs[:, None, :], e2[None])
    det = np.einsum("rtk,tk->rt", p, e1)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("rtk,tk->rt", p, s) * inv
    q = np.cross(s, e1)
    v = np.einsum("rk,tk->rt", dirs, q) * inv
    t = np.einsum("tk,tk->t", e2, q)[None] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
    return np.where(hit, t, np.inf), u, v


def _shade(mesh, face: np.ndarray, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear RGBA at the hits, and whether each is surface (the alpha mask)."""
    f = mesh.faces[face]
    w = np.stack([1 - u - v, u, v], -1)[:, :, None]
    colors = (
        mesh.colors
        if mesh.colors.shape[1] == 4
        else np.column_stack([mesh.colors, np.ones(len(mesh.colors))])
    )
    rgba = np.sum(colors[f] * w, axis=1)
    material_of = np.zeros(len(mesh.faces), int)
    for part in mesh.part_list():
        material_of[part.first : part.first + part.count] = part.material
    mats = material_of[face]
    keep = np.ones(len(face), bool)
    for k, m in enumerate(mesh.materials):
        sel = mats == k
        if not sel.any():
            continue
        rgba[sel] *= np.asarray(m.base_color, float)
        if m.base_texture is not None and mesh.uv is not None:
            uv = np.sum(mesh.uv[f[sel]] * w[sel], axis=1)
            t = m.base_texture
            rgba[sel] *= bilinear(t.pixels, t.srgb, uv, t.wrap)
        if m.alpha_mode in ("MASK", "BLEND"):
            cutoff = m.alpha_cutoff if m.alpha_mode == "MASK" else 0.5
            keep[sel] = rgba[sel, 3] >= cutoff
    return rgba, keep


def _screen_rows(mesh, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's span of pixel rows (any row where a corner lies behind the eye), to
    skip the triangles a band of rows cannot meet."""
    view = camera.view()
    p = (mesh.vertices - camera.eye) @ view[:3, :3].T
    z = -p[:, 2]
    tan = np.tan(np.radians(camera.fov) / 2)
    row = (1 - p[:, 1] / np.maximum(z, 1e-12) / tan) / 2 * camera.height
    rows = row[mesh.faces]
    behind = (z[mesh.faces] <= 1e-9).any(axis=1)
    lo = np.where(behind, -np.inf, rows.min(axis=1))
    hi = np.where(behind, np.inf, rows.max(axis=1))
    return lo, hi


def render(mesh, camera: Camera, samples: int = 2, band: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(colour H×W×3 uint8 sRGB, eye depth H×W with +inf where nothing is) of ``mesh``,
    ``samples``² rays a pixel, cast ``band`` rows at a time."""
    w, h = camera.width, camera.height
    tan = np.tan(np.radians(camera.fov) / 2)
    rot = camera.view()[:3, :3].T
    offsets = (np.arange(samples) + 0.5) / samples
    tri = mesh.vertices[mesh.faces]
    row_lo, row_hi = _screen_rows(mesh, camera)
    color_sum = np.zeros((h, w, 3))
    hits = np.zeros((h, w))
    depth = np.full((h, w), np.inf)
    forward = -rot[:, 2]
    for r0 in range(0, h, band):
        r1 = min(r0 + band, h)
        near = np.flatnonzero((row_hi >= r0 - 1) & (row_lo <= r1 + 1))
        if len(near) == 0:
            continue
        px, py = np.meshgrid(np.arange(w), np.arange(r0, r1))
        for oy in offsets:
            for ox in offsets:
                x = ((px.ravel() + ox) / w * 2 - 1) * tan * camera.aspect
                y = (1 - (py.ravel() + oy) / h * 2) * tan
                rays = np.stack([x, y, -np.ones_like(x)], -1) @ rot.T
                rays /= np.linalg.norm(rays, axis=1, keepdims=True)
                t_all, bu, bv = _hits(camera.eye, rays, tri[near])
                alive = np.ones(len(rays), bool)
                for _ in range(8):  # an alpha-masked hit lets the ray on, a few times at most
                    k = np.argmin(t_all, axis=1)
                    t = t_all[np.arange(len(rays)), k]
                    idx = np.flatnonzero(alive & np.isfinite(t))
                    if len(idx) == 0:
                        break
                    rgba, keep = _shade(mesh, near[k[idx]], bu[idx, k[idx]], bv[idx, k[idx]])
                    done = idx[keep]
                    yy, xx = py.ravel()[done], px.ravel()[done]
                    color_sum[yy, xx] += rgba[keep, :3]
                    hits[yy, xx] += 1
                    z = t[done] * (rays[done] @ forward)
                    depth[yy, xx] = np.minimum(depth[yy, xx], z)
                    alive[done] = False
                    t_all[idx[~keep], k[idx[~keep]]] = np.inf
    covered = hits >= samples * samples / 2  # most of the pixel's rays hit
    linear = color_sum / np.maximum(hits, 1)[..., None]
    rgb = np.round(linear_to_srgb(linear) * 255).astype(np.uint8)
    rgb[~covered] = 0
    depth[~covered] = np.inf
    return rgb, depth
