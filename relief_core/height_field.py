"""A relief's height field as a triangle mesh: what an object's face is drawn as from
inside its box (render/relief_mesh.py).

From inside an object's box no plane holds a face's samples at their density. Every
sample whose depth lies near the eye's own lands arbitrarily far out on any plane
parallel to the face — equation 1's denominator, 1 + k3 (d − base), nears zero there —
so the pre-warp onto the deepest plane (prewarp.warp_plane) magnifies them at most
MAX_MAGNIFICATION times and drops the rest: the surface nearest the eye, the one that
fills the view, came out torn into blocks and spikes. A face's samples are already a
height field over its texel grid, and a mesh of it is exact at every eye: each texel's
sample is a vertex, and two neighbours the pre-warp would join (both valid, |Δd| at most
the join threshold) share an edge — the same sheets, and the same steps left open.

Vertices are (s, t, d), the relief's own coordinates (docs/design.md): s = (x + ½)/W,
t = 1 − (y + ½)/H, d the stored depth, so a vertex is where the warp puts its texel's
sample, and a placed copy of the same maps shares one mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The tiles whose boxes bound the mesh for the frame's near plane (``nearest_distance``):
# this many texels a side.
TILE = 16


@dataclass(frozen=True)
class HeightFieldMesh:
    vertices: np.ndarray  # (N, 3) float32: (s, t, d) of each valid texel
    triangles: np.ndarray  # (M, 3) int32, into vertices
    tiles: np.ndarray  # (K, 2, 3) float64: each non-empty tile's (s, t, d) box, low and high


def valid_texels(depth: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Where a texel holds a sample of surface: in its mask, with a depth in [0, 1]."""
    ok = np.isfinite(depth) & (depth >= 0.0) & (depth <= 1.0)
    return ok if mask is None else ok & mask


def height_field_mesh(
    depth: np.ndarray, mask: np.ndarray | None, threshold: float
) -> HeightFieldMesh:
    """The mesh of one relief's samples: every 2×2 cell of texels split along one diagonal,
    each triangle kept where its three texels are valid and pairwise joined (|Δd| ≤
    ``threshold``). The diagonal is the one that keeps more of the cell (a cell with a
    corner missing keeps the triangle of the other three), then the one across the smaller
    step in depth (a ridge or a valley along the diagonal stays one)."""
    h, w = depth.shape
    ok = valid_texels(depth, mask)
    d = np.where(ok, depth, 0.0).astype(np.float64)
    index = np.full((h, w), -1, np.int64)
    index[ok] = np.arange(int(ok.sum()))
    ys, xs = np.nonzero(ok)
    vertices = np.column_stack(
        [(xs + 0.5) / w, 1.0 - (ys + 0.5) / h, depth[ys, xs].astype(np.float64)]
    ).astype(np.float32)
    triangles = _cell_triangles(index, ok, d, threshold)
    return HeightFieldMesh(vertices, triangles, _tiles(depth.astype(np.float64), ok))


def _cell_triangles(
    index: np.ndarray, ok: np.ndarray, d: np.ndarray, threshold: float
) -> np.ndarray:
    # The cell's corners: a (y, x), b (y, x+1), c (y+1, x), e (y+1, x+1).
    corners = [(slice(None, -1), slice(None, -1)), (slice(None, -1), slice(1, None))]
    corners += [(slice(1, None), slice(None, -1)), (slice(1, None), slice(1, None))]
    ia, ib, ic, ie = (index[s] for s in corners)
    oa, ob, oc, oe = (ok[s] for s in corners)
    da, db, dc, de = (d[s] for s in corners)

    def joined(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.abs(p - q) <= threshold

    ab, ac, be, ce = joined(da, db), joined(da, dc), joined(db, de), joined(dc, de)
    ae, bc = joined(da, de), joined(db, dc)
    # Along a–e: (a, b, e) and (a, e, c); along b–c: (a, b, c) and (b, e, c).
    t_abe = oa & ob & oe & ab & be & ae
    t_aec = oa & oe & oc & ae & ce & ac
    t_abc = oa & ob & oc & ab & bc & ac
    t_bec = ob & oe & oc & be & ce & bc
    kept_ae = t_abe.astype(np.int8) + t_aec
    kept_bc = t_abc.astype(np.int8) + t_bec
    along_ae = (kept_ae > kept_bc) | ((kept_ae == kept_bc) & (np.abs(da - de) <= np.abs(db - dc)))
    parts = [
        (t_abe & along_ae, (ia, ib, ie)),
        (t_aec & along_ae, (ia, ie, ic)),
        (t_abc & ~along_ae, (ia, ib, ic)),
        (t_bec & ~along_ae, (ib, ie, ic)),
    ]
    out = [np.column_stack([v[keep] for v in vs]) for keep, vs in parts]
    return np.concatenate(out).astype(np.int32) if out else np.zeros((0, 3), np.int32)


def _tiles(depth: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Each TILE×TILE block's box in (s, t, d): its texels' span and one texel on along x
    and y (every cell whose first texel lies in the block lies there), and the depths of its
    samples and of its neighbours' along +x, +y and both; blocks with none dropped."""
    h, w = depth.shape
    by, bx = -(-h // TILE), -(-w // TILE)
    lo = np.full((by * TILE, bx * TILE), np.inf)
    hi = np.full((by * TILE, bx * TILE), -np.inf)
    lo[:h, :w] = np.where(ok, depth, np.inf)
    hi[:h, :w] = np.where(ok, depth, -np.inf)
    lo = lo.reshape(by, TILE, bx, TILE).min(axis=(1, 3))
    hi = hi.reshape(by, TILE, bx, TILE).max(axis=(1, 3))
    for dy, dx in ((0, 1), (1, 0), (1, 1)):
        ny, nx = by - dy, bx - dx
        lo[:ny, :nx] = np.minimum(lo[:ny, :nx], lo[dy:, dx:])
        hi[:ny, :nx] = np.maximum(hi[:ny, :nx], hi[dy:, dx:])
    # (Also a block with no sample of its own: a cell starting at its last texel may hold a
    # triangle of its neighbours' three.)
    keep = np.isfinite(lo)
    ty, tx = np.nonzero(keep)
    x0, x1 = tx * TILE, np.minimum(tx * TILE + TILE, w - 1)
    y0, y1 = ty * TILE, np.minimum(ty * TILE + TILE, h - 1)
    low = np.column_stack([(x0 + 0.5) / w, 1.0 - (y1 + 0.5) / h, lo[keep]])
    high = np.column_stack([(x1 + 0.5) / w, 1.0 - (y0 + 0.5) / h, hi[keep]])
    return np.stack([low, high], axis=1)


def nearest_distance(
    tiles: np.ndarray,
    origin: np.ndarray,
    to_world: np.ndarray,
    eye: np.ndarray,
) -> float:
    """A lower bound on the distance from the eye to any point of the mesh: to the nearest
    tile's box, in world units. ``to_world``: (3, 3), columns u_axis, v_axis and depth_axis
    ((s, t, d) → world about ``origin``). The box's nearest point is found in (s, t, d),
    exact where the axes are orthogonal (an object's box); the bound is then scaled by the
    smallest singular value over the largest, which keeps it a lower bound for sheared
    axes too."""
    if len(tiles) == 0:
        return float("inf")
    p = np.linalg.solve(to_world, np.asarray(eye, np.float64) - origin)
    gap = np.clip(p, tiles[:, 0], tiles[:, 1]) - p
    dist = float(np.min(np.linalg.norm(gap @ to_world.T, axis=1)))
    sv = np.linalg.svd(to_world, compute_uv=False)
    gram = to_world.T @ to_world
    orthogonal = np.allclose(gram, np.diag(np.diag(gram)), rtol=0.0, atol=1e-9 * float(sv[0]) ** 2)
    return dist if orthogonal else dist * float(sv[-1] / sv[0])
