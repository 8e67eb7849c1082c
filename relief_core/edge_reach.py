"""Where an object face's sheets end between texel centres, read from the object's other faces.

A face samples its surface at texel centres, so on its own it knows only that a sheet ends
somewhere between its last texel centre and the next one: the rule has been half a texel
past the last centre. But a flat top that ends at a sharp edge ends at a wall, and the wall
faces another face of the box, which holds its depth: the distance from the top's texel,
along the face's axis, to the wall. So for every texel of an object's face (every layer) and
each of the four directions along its axes, the distance in texels from the texel centre to
where the solid under its surface is left — walking from just under the surface toward the
box face on that side, whose layers hold the surfaces facing it — is read from that face:
the deepest of its layers' surfaces short of the point (bilinear among four of its texels on
one sheet). ``sheet_refine.glsl`` ends the sheet there (``edge_measure``) where it is flat and
the distance is under a texel, instead of half a texel past the centre: measured on the
figure over 50 directions, colour against the mesh 31.3 → 34.5 dB (docs/objects.md).

A sheet also ends where it runs into a nearer part: a post's wall where a rod comes out of
it, a floor at the foot of a wall. There the solid under it goes on, but the free space in
front of it does not: walking from just in front of the surface, the first surface met is
the nearer part's side, which faces the walk and so is held by the faces on the other side
(their depth axes point along the walk). Whichever end comes first is stored. Such an end
lies anywhere up to the next texel centre, under the nearer part as the face sees it, where
the half-texel rule left a gap between the two parts that showed what is behind.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from relief_core.scene import Relief

# The largest distance stored (texels): an end beyond a texel is its neighbour's to hold,
# and "farther than this" is what a texel with no wall near it stores.
FAR = 1.0
# Steps of the stored distance: 6 bits each, four of them in one float32 (exact to 2^24).
STEPS = 63
# The four directions, in texel space (x right, y down) as sheet_refine.glsl reads them.
DIRECTIONS = (("u", 1.0), ("u", -1.0), ("v", -1.0), ("v", 1.0))  # +x, -x, +y, -y


def exit_reaches(face: Relief, group: Sequence[Relief]) -> np.ndarray:
    """H×W×4 float32: for each texel of ``face`` and each of DIRECTIONS, the texels from its
    centre to where its sheet ends along that axis — its solid left, or a nearer part run
    into — from the faces of ``group`` (the object's faces and layers) that look across
    that axis; FAR where neither is within FAR, and wherever the neighbour that way holds
    the same sheet (the shaders read it only at a sheet's edge)."""
    h, w = face.depth.shape
    out = np.full((h, w, 4), FAR, np.float32)
    for k, (axis, sign) in enumerate(DIRECTIONS):
        jj, ii = np.nonzero(_edges(face, k))
        if len(jj):
            reach = _reach_along(face, group, axis, sign, jj, ii)
            out[jj, ii, k] = np.where(np.isfinite(reach), np.minimum(reach, FAR), FAR)
    return out


def flat_reaches(relief: Relief, slopes: np.ndarray) -> np.ndarray | None:
    """The relief's sheet ends (``Relief.edge_reach``) along the axes along which each
    texel is flat (its tangent plane, ``slopes`` as normals.depth_slopes gives them, tilts by
    at most a texel of depth a texel): the ones sheet_refine.glsl uses; None where it has
    none within a texel (a smooth body's: its draw then skips them)."""
    if relief.edge_reach is None:
        return None
    flat = np.abs(slopes) <= relief.texel_depth  # along x, y
    reach = np.where(np.repeat(flat, 2, axis=2), relief.edge_reach, FAR)
    return reach if bool((reach < 1.0).any()) else None


def quantised(reaches: np.ndarray) -> np.ndarray:
    """The distances in STEPS steps of FAR, as ``packed`` stores them (int64)."""
    return np.round(np.clip(reaches, 0.0, FAR) / FAR * STEPS).astype(np.int64)


def packed(reaches: np.ndarray) -> np.ndarray:
    """The four distances of each texel in one float32, 6 bits each (+x lowest)."""
    q = quantised(reaches)
    code = q[..., 0] + 64 * q[..., 1] + 4096 * q[..., 2] + 262144 * q[..., 3]
    return code.astype(np.float32)


def _edges(face: Relief, k: int) -> np.ndarray:
    """Texels holding surface whose neighbour in direction k (within the face) holds none or
    is not joined to it (|Δd| over the joining threshold)."""
    d = face.depth
    valid = np.ones(d.shape, bool) if face.mask is None else face.mask
    dy, dx = ((0, 1), (0, -1), (1, 0), (-1, 0))[k]
    h, w = d.shape
    here = (slice(max(-dy, 0), h - max(dy, 0)), slice(max(-dx, 0), w - max(dx, 0)))
    there = (slice(max(dy, 0), h - max(-dy, 0)), slice(max(dx, 0), w - max(-dx, 0)))
    edge = np.zeros(d.shape, bool)
    apart = ~valid[there] | (np.abs(d[there] - d[here]) > face.join_threshold)
    edge[here] = valid[here] & apart
    return edge


def _reach_along(
    face: Relief, group: Sequence[Relief], axis: str, sign: float, jj: np.ndarray, ii: np.ndarray
) -> np.ndarray:
    """For texels (jj, ii) of ``face``: texels from each centre to where its sheet ends that
    way, whichever comes first — where the solid under its surface is left (a convex edge:
    one texel of the far face's depth under the surface, to the nearest surface the faces on
    that side hold), or where the free space in front of it is (a concave one: one texel in
    front of the surface, to the nearest surface the faces on the other side hold, which
    face the walk: a post's wall runs into the rod that comes out of it); inf where
    neither."""
    h, w = face.depth.shape
    along = np.asarray(face.u_axis if axis == "u" else face.v_axis, np.float64)
    texel = float(np.linalg.norm(along)) / (w if axis == "u" else h)
    heading = sign * along / np.linalg.norm(along)
    depth_axis = np.asarray(face.depth_axis, np.float64)
    depth_len = float(np.linalg.norm(depth_axis))
    inward = depth_axis / depth_len
    s, t = (ii + 0.5) / w, 1.0 - (jj + 0.5) / h
    best = np.full(len(jj), np.inf)
    for far in group:
        far_axis = np.asarray(far.depth_axis, np.float64)
        facing = float(np.dot(far_axis, heading)) / float(np.linalg.norm(far_axis))
        # Against the heading, a face holds where the solid under the surface is left (its
        # surfaces face the walk's way); along it, the surfaces the walk in front runs into.
        if abs(facing) < 0.99:
            continue
        side = 1.0 if facing < 0 else -1.0  # under the surface, or in front of it
        fh, fw = far.depth.shape
        # One of the far face's texels along this face's depth: just off the surface, in
        # the row or column of the far face's texels that holds the wall beside an edge.
        off = max(
            abs(float(np.dot(far.u_axis, inward))) / fw, abs(float(np.dot(far.v_axis, inward))) / fh
        )
        d = face.depth[jj, ii].astype(np.float64) + side * off / depth_len
        # Relative to the far face's origin (precision at large coordinates).
        offset = np.asarray(face.origin, np.float64) - np.asarray(far.origin, np.float64)
        p = offset + s[:, None] * face.u_axis + t[:, None] * face.v_axis + d[:, None] * depth_axis
        basis = np.column_stack([far.u_axis, far.v_axis, far.depth_axis]).astype(np.float64)
        local = p @ np.linalg.inv(basis).T
        wall = _far_depth(far, local[:, 0], local[:, 1])
        dist = side * (local[:, 2] - wall) * float(np.linalg.norm(far_axis)) / texel
        # (In front of a surface on the box's face the walk starts outside the box, where
        # no face holds anything: the far face's texels there are its edge's, clamped.)
        ahead = np.isfinite(wall) & (dist >= 0.0) & (d >= 0.0)
        best = np.where(ahead, np.minimum(best, dist), best)
    return best


def _far_depth(far: Relief, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The far face's depth at (s, t): bilinear among the four texels around it where all
    four hold surface within two texels of depth of each other (one sheet), else the
    nearest texel's; nan where that holds none."""
    fh, fw = far.depth.shape
    depth = far.depth.astype(np.float64)
    mask = np.ones_like(far.depth, bool) if far.mask is None else far.mask
    i = np.clip(np.floor(s * fw).astype(np.int64), 0, fw - 1)
    j = np.clip(np.floor((1.0 - t) * fh).astype(np.int64), 0, fh - 1)
    nearest = np.where(mask[j, i], depth[j, i], np.nan)
    x = np.clip(s * fw - 0.5, 0.0, fw - 1.0)
    y = np.clip((1.0 - t) * fh - 0.5, 0.0, fh - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), max(fw - 2, 0))
    y0 = np.minimum(np.floor(y).astype(np.int64), max(fh - 2, 0))
    x1, y1 = np.minimum(x0 + 1, fw - 1), np.minimum(y0 + 1, fh - 1)
    fx, fy = x - x0, y - y0
    q = (depth[y0, x0], depth[y0, x1], depth[y1, x0], depth[y1, x1])
    valid = mask[y0, x0] & mask[y0, x1] & mask[y1, x0] & mask[y1, x1]
    texel = max(float(np.linalg.norm(far.u_axis)) / fw, float(np.linalg.norm(far.v_axis)) / fh)
    one_sheet = np.maximum.reduce(q) - np.minimum.reduce(q) <= 2.0 * texel / float(
        np.linalg.norm(far.depth_axis)
    )
    bilinear = (q[0] * (1 - fx) + q[1] * fx) * (1 - fy) + (q[2] * (1 - fx) + q[3] * fx) * fy
    return np.where(valid & one_sheet & np.isfinite(nearest), bilinear, nearest)
