"""Normal maps of relief textures (paper §4.3): the tangent frame, and normals from depth.

docs/design.md's normal maps are tangent-space — x along ``u_axis``, y along ``v_axis``, z toward
the viewer side (``-depth_axis``) — stored as ``0.5*n + 0.5``. The frame used to turn them
into world vectors is T = u/|u|, B = v/|v|, N = the capture plane's unit normal on the viewer
side; for the orthogonal axes of a box face that is exactly the bake's frame. Encoding
solves with the same (possibly non-orthogonal) frame, so a world normal survives the round
trip in direction.
"""

from __future__ import annotations

import numpy as np


def viewer_side_normal(
    u_axis: np.ndarray, v_axis: np.ndarray, depth_axis: np.ndarray
) -> np.ndarray:
    """Unit normal of the capture plane on the side the relief is seen from."""
    n = np.cross(u_axis, v_axis)
    n = n / np.linalg.norm(n)
    return -n if float(np.dot(n, depth_axis)) > 0.0 else n


def tangent_frame(relief) -> np.ndarray:
    """3×3 world matrix whose columns are T, B, N (tangent space → world)."""
    u, v, d = relief.u_axis, relief.v_axis, relief.depth_axis
    return np.stack(
        [u / np.linalg.norm(u), v / np.linalg.norm(v), viewer_side_normal(u, v, d)], axis=1
    )


def _one_sided_slope(depth: np.ndarray, valid: np.ndarray, axis: int) -> np.ndarray:
    """∂d/∂index along an axis: central differences where both neighbours hold surface,
    one-sided where one does (the border, a coverage edge), 0 where neither does."""
    pad = [(0, 0), (0, 0)]
    pad[axis] = (1, 1)
    d = np.pad(depth.astype(np.float64), pad, mode="edge")
    ok = np.pad(valid, pad, mode="constant", constant_values=False)
    n = depth.shape[axis]
    lo = [slice(None), slice(None)]
    hi = [slice(None), slice(None)]
    mid = [slice(None), slice(None)]
    lo[axis], mid[axis], hi[axis] = slice(0, n), slice(1, n + 1), slice(2, n + 2)
    d_lo, d_mid, d_hi = d[tuple(lo)], d[tuple(mid)], d[tuple(hi)]
    ok_lo, ok_hi = ok[tuple(lo)], ok[tuple(hi)]
    return np.where(
        ok_lo & ok_hi,
        (d_hi - d_lo) / 2.0,
        np.where(ok_hi, d_hi - d_mid, np.where(ok_lo, d_mid - d_lo, 0.0)),
    )


def world_normals_from_depth(relief) -> np.ndarray:
    """H×W×3 unit world normals of docs/design.md's surface, by differences of the depth.

    P(i, j) = origin + (i+½)/W·u + (1−(j+½)/H)·v + d·depth_axis, so
    ∂P/∂i = u/W + d_i·depth_axis and ∂P/∂j = −v/H + d_j·depth_axis; their cross product,
    turned to the viewer side, is the normal. Exact for any plane, second-order elsewhere.
    """
    h, w = relief.depth.shape
    valid = np.ones((h, w), bool) if relief.mask is None else relief.mask
    di = _one_sided_slope(relief.depth, valid, axis=1)[..., None]
    dj = _one_sided_slope(relief.depth, valid, axis=0)[..., None]
    u, v, dax = relief.u_axis, relief.v_axis, relief.depth_axis
    pi = u / w + di * dax
    pj = -v / h + dj * dax
    n = np.cross(pj, pi)
    side = viewer_side_normal(u, v, dax)
    n *= np.where(np.einsum("ijk,k->ij", n, side) < 0.0, -1.0, 1.0)[..., None]
    return n / np.linalg.norm(n, axis=2, keepdims=True)


def encode(relief, world: np.ndarray) -> np.ndarray:
    """World normals → the stored tangent-space map (0.5*n + 0.5), float32."""
    t = np.linalg.solve(tangent_frame(relief), world.reshape(-1, 3).T).T
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return (0.5 * t + 0.5).reshape(world.shape).astype(np.float32)


def decode(relief, stored: np.ndarray) -> np.ndarray:
    """The stored tangent-space map → unit world normals (float64)."""
    t = 2.0 * stored.astype(np.float64) - 1.0
    world = t.reshape(-1, 3) @ tangent_frame(relief).T
    world /= np.maximum(np.linalg.norm(world, axis=1, keepdims=True), 1e-30)
    return world.reshape(stored.shape)


def normal_map(relief) -> np.ndarray:
    """The relief's stored normal map, or one derived from its depth when it has none.

    A derived map is quantised to 8 bits, as a normal-map image is (the paper's RGB): every
    method then reads the same normals, each within 0.3° of the derived one, and the GPU
    filters RGBA8 faster than floats (llvmpipe: the Table 1 reflection draw 12.3 → 10.5 ms).
    """
    if relief.normal is not None:
        return relief.normal
    return np.round(encode(relief, world_normals_from_depth(relief)) * 255.0) / 255.0


# The steepest slope ``depth_slopes`` gives, in d per texel (one slab a texel): a surface
# seen edge on by its face has no finite one.
MAX_DEPTH_SLOPE = 1.0


def depth_slopes(relief, stored: np.ndarray) -> np.ndarray:
    """H×W×2 float32: how fast the depth d changes per texel along x (columns) and y (rows,
    downward) on the surface's tangent plane at each texel, from its stored normal map.

    With n the world normal, a step (ds, dt, dd) along the surface is perpendicular to it:
    (u·n) ds + (v·n) dt + (depth_axis·n) dd = 0, and a texel is ds = 1/W, dt = −1/H. An
    object face's contour pixels tilt a lone texel's sheet by them (sheet_refine.glsl)."""
    h, w = stored.shape[:2]
    n = decode(relief, stored).reshape(-1, 3)
    nu, nv, nd = (
        n @ np.asarray(a, np.float64) for a in (relief.u_axis, relief.v_axis, relief.depth_axis)
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy = -nu / (w * nd), nv / (h * nd)
    out = np.stack([sx, sy], axis=1)
    out = np.clip(
        np.nan_to_num(out, nan=0.0, posinf=MAX_DEPTH_SLOPE, neginf=-MAX_DEPTH_SLOPE),
        -MAX_DEPTH_SLOPE,
        MAX_DEPTH_SLOPE,
    )
    return out.reshape(h, w, 2).astype(np.float32)
