"""A relief's height field as a triangle mesh: what an object's face is drawn as where no
plane holds its samples (render/relief_mesh.py).

Inside an object's box, every sample whose depth lies near the eye's own lands arbitrarily
far out on any plane parallel to its face — equation 1's denominator, 1 + k3 (d − base),
nears zero there — so the pre-warp onto the deepest plane (prewarp.warp_plane) magnified
them at most MAX_MAGNIFICATION times and dropped the rest; just outside the box a warp
plane that passes by the eye crowds the samples onto a few canvas texels. The surface
nearest the eye, the one that fills the view, came out torn into blocks and spikes. A
face's samples are already a height field over its texel grid, and a mesh of it is right
at every eye: each sample is a vertex, and two neighbours the pre-warp would join (both
valid, |Δd| at most the join threshold) share an edge — the same sheets, and the same
steps left open.

The samples are the warp's own (``padded_samples.offset_samples``): the texel centres, the
half-texel border ring on the quad's edge and the contour samples half a texel past a
masked surface's last centres, so the mesh ends where docs/design.md's surface does, as
the pre-warped face's does. A vertex is (s, t, d), the relief's own coordinates (s =
u_s, t = 1 − v_s), so a placed copy of the same maps shares one mesh.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from relief_core.edge_reach import FAR
from relief_core.normals import decode, normal_map
from relief_core.padded_samples import contour_of, offset_samples
from relief_core.scene import Contour, Relief

# The tiles whose boxes bound the mesh for the frame's near plane (``nearest_distance``):
# this many samples a side.
TILE = 16


@dataclass(frozen=True)
class HeightFieldMesh:
    vertices: np.ndarray  # (N, 3) float32: (s, t, d) of each sample
    triangles: np.ndarray  # (M, 3) int32, into vertices
    tiles: np.ndarray  # (K, 2, 3) float64: each tile's (s, t, d) box, low and high
    # (N, 2) float32: where each vertex reads the maps, (u_s, v_s from the top): its own
    # position, but a step's brim reads its sheet's last sample (``_step_brims``).
    reads: np.ndarray
    # (N,) float32: 1 where a vertex's sample has a neighbour off its sheet (empty, or
    # over the join apart), so that its triangles' reads may blend texels beyond the sheet
    # (render/shaders/sheet_read.glsl reads those one tap at a time); else 0.
    edges: np.ndarray


def height_field_mesh(
    depth: np.ndarray,
    mask: np.ndarray | None,
    threshold: float,
    contour: Contour | None = None,
    reach: np.ndarray | None = None,
    ridge: tuple[float, float] | None = None,
    held: Callable[[np.ndarray], np.ndarray] | None = None,
) -> HeightFieldMesh:
    """The mesh of one relief's padded samples (``offset_samples``; ``contour``: the
    mask's, when not given); ``reach``: where its flat sheets end between texel centres
    (``edge_reach.flat_reaches``, H×W×4), for the brims at steps; ``ridge``: the stricter
    joining at ridges, and ``held``: which of the (s, t, d) samples given another face
    holds, for ``grid_mesh``; a contour sample's end, where ``reach`` knows it, as
    ``_contour_to_known_ends`` places it."""
    samples = offset_samples(depth, mask, contour).astype(np.float64)
    reads = samples[..., :2].copy()
    c = contour_of(mask, contour)
    if c is not None and reach is not None:
        _contour_to_known_ends(samples, reads, c, reach)
    grid = np.stack([samples[..., 0], 1.0 - samples[..., 1], samples[..., 2]], axis=-1)
    padded = None if reach is None else np.pad(reach, ((1, 1), (1, 1), (0, 0)), constant_values=FAR)
    return grid_mesh(grid, threshold, padded, ridge, held, reads)


def held_elsewhere(face: Relief, others: Sequence[Relief]) -> Callable[[np.ndarray], np.ndarray]:
    """For (N, 3) samples of ``face`` in its (s, t, d): (N, len(others)), whether each of
    ``others`` (an object's other faces and their layers) holds the same surface there —
    its nearest texel valid, within two texel widths of depth of the point, and facing
    within 60° of the way ``face``'s nearest texel does (a wall's top row lies within a
    texel of the rim that the top face holds) — as a box face at right angles to it holds
    what it sees steeply, unless a nearer part hides that surface from it."""
    stored = {id(r): normal_map(r) for r in (face, *others)}

    def normal(r: Relief, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        return decode(r, stored[id(r)][j, i])

    def texel(r: Relief, s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        h, w = r.depth.shape
        i, j = np.floor(s * w).astype(np.int64), np.floor((1.0 - t) * h).astype(np.int64)
        inside = (i >= 0) & (i < w) & (j >= 0) & (j < h)
        i, j = np.clip(i, 0, w - 1), np.clip(j, 0, h - 1)
        return i, j, inside if r.mask is None else inside & r.mask[j, i]

    def held(std: np.ndarray) -> np.ndarray:
        i, j, _ = texel(face, std[:, 0], std[:, 1])
        facing = normal(face, i, j)
        out = np.zeros((len(std), len(others)), bool)
        for k, far in enumerate(others):
            offset = np.asarray(face.origin, np.float64) - np.asarray(far.origin, np.float64)
            p = offset + std @ np.column_stack([face.u_axis, face.v_axis, face.depth_axis]).T
            basis = np.column_stack([far.u_axis, far.v_axis, far.depth_axis]).astype(np.float64)
            s, t, d = (p @ np.linalg.inv(basis).T).T
            fi, fj, valid = texel(far, s, t)
            near = np.abs(far.depth[fj, fi] - d) <= 2.0 * far.texel_depth
            maybe = valid & near
            alike = np.einsum("ij,ij->i", normal(far, fi[maybe], fj[maybe]), facing[maybe]) >= 0.5
            out[np.nonzero(maybe)[0], k] = alike
        return out

    return held


def _contour_to_known_ends(
    samples: np.ndarray, reads: np.ndarray, contour: Contour, reach: np.ndarray
) -> None:
    """Moves each contour sample along a side (not a corner's) from half a texel past its
    source texel's centre to where that texel's sheet is known to end (``reach``, toward
    the empty texel; FAR: unknown), in place, and has it read (``reads``) its source
    texel's centre, as a brim reads its sheet's last sample: up to a texel out, its own
    position's bilinear read took the empty texel's fill (where the colour map is another
    size than the depth's, sheet_read.glsl cannot keep it to the sheet). The half-texel
    rule leaves up to half a texel of a wall unheld under a rim that another face holds
    flat (the figure's ring's inner wall, seen from beside its box, showed what is behind
    along its top edge)."""
    h, w = contour.source.shape
    sx, sy = np.sign(contour.shift[..., 0]), np.sign(contour.shift[..., 1])
    side = (contour.source >= 0) & ((sx == 0) != (sy == 0))
    # The direction from the source toward the empty texel, as reach's (+x, −x, +y, −y).
    k = np.where(sx < 0, 0, np.where(sx > 0, 1, np.where(sy < 0, 2, 3)))
    ends = reach.reshape(h * w, 4)[np.maximum(contour.source, 0), k]
    known = side & (ends < FAR)
    move = np.where(known, 0.5 - ends, 0.0)  # (the shift was ±½; it is now ±(1 − end))
    samples[1:-1, 1:-1, 0] += sx * move / w
    samples[1:-1, 1:-1, 1] += sy * move / h
    reads[1:-1, 1:-1, 0] += np.where(known, 0.5 * sx, 0.0) / w  # (½ on: the source's centre)
    reads[1:-1, 1:-1, 1] += np.where(known, 0.5 * sy, 0.0) / h


def grid_mesh(
    grid: np.ndarray,
    threshold: float,
    reach: np.ndarray | None = None,
    ridge: tuple[float, float] | None = None,
    held: Callable[[np.ndarray], np.ndarray] | None = None,
    reads: np.ndarray | None = None,
) -> HeightFieldMesh:
    """The mesh of a grid of samples, (rows, columns, 3) of (s, t, d): a vertex at every
    sample with d in [0, 1] (the others hold no surface), every 2×2 cell split along one
    diagonal, each triangle kept where its three samples are pairwise joined (``_joins``:
    |Δd| ≤ ``threshold``, and where ``ridge`` = (steep, bend) is given, at most ``steep``
    save across a valley). The diagonal is the one that keeps more of the cell (a cell
    with a corner missing keeps the triangle of the other three), then the one across the
    smaller step in depth (a ridge or a valley along the diagonal stays one). ``reach``:
    (rows, columns, 4), how far each sample's sheet goes on along +x, −x, +y (down the
    rows) and −y, in samples, FAR where unknown: where two neighbours hold different
    sheets, each known end there gets a brim (``_step_brims``).
    ``held``: which of the (N, 3) samples it is given another face holds (N bools, from
    ``held_elsewhere``); a steep step the ridge rule leaves open is joined where neither
    of its samples is held there (the samples asked about: those of such steps, in the
    grid's order). ``reads``: (rows, columns, 2), where each sample reads the maps (u_s,
    v_s from the top); its own position where not given."""
    d = grid[..., 2]
    ok = np.isfinite(d) & (d >= 0.0) & (d <= 1.0)
    index = np.full(d.shape, -1, np.int64)
    index[ok] = np.arange(int(ok.sum()))
    dz = np.where(ok, d, 0.0)
    plain = _joins(dz, ok, threshold, None)
    joins = plain if ridge is None else _joins(dz, ok, threshold, ridge)
    if ridge is not None and held is not None:
        _join_what_no_other_face_holds(joins, plain, grid, held)
    jx, jy = joins[(0, 1)], joins[(1, 0)]
    vertices = [grid[ok]]
    at = np.stack([grid[..., 0], 1.0 - grid[..., 1]], axis=-1) if reads is None else reads
    reads_of = [at[ok]]
    triangles = [_cell_triangles(index, dz, joins)]
    count = len(vertices[0])
    # The brims where neighbours along x, then along y (the grid turned), hold different
    # sheets: (H, W−1) and (W, H−1) indices of each side's brim vertex, −1 where no step.
    brims = []
    none = np.full((*ok.shape, 4), FAR)
    ends = none if reach is None else reach
    for g, o, j, e in (
        (grid, ok, jx, (ends[..., 0], ends[..., 1])),
        (grid.transpose(1, 0, 2), ok.T, jy.T, (ends[..., 2].T, ends[..., 3].T)),
    ):
        v, r, sides = _step_brims(g, o, j, count, e)
        vertices.append(v)
        reads_of.append(r)
        brims.append(sides)
        count += len(v)
    bx, by = brims[0], tuple(b.T for b in brims[1])
    triangles += [_brim_strips(index, bx, jy)]
    triangles += [_brim_strips(index.T, brims[1], jx.T)]
    triangles += [_brim_corners(index, joins, bx, by)]
    edges = np.ones(count, np.float32)  # (a brim is at a step)
    edges[: int(ok.sum())] = _at_sheet_edges(ok, plain)[ok]
    return HeightFieldMesh(
        np.concatenate(vertices).astype(np.float32),
        np.concatenate(triangles).astype(np.int32),
        _tiles(grid, ok),
        np.concatenate(reads_of).astype(np.float32),
        edges,
    )


def _at_sheet_edges(ok: np.ndarray, joins: dict[tuple[int, int], np.ndarray]) -> np.ndarray:
    """(H, W) bool: the samples any of whose eight neighbours on the grid is not joined to
    them (``joins``, as _joins gives them)."""
    return _in_any_pair(ok.shape, {k: ~joined for k, joined in joins.items()})


def _pairs(shape: tuple[int, ...], dy: int, dx: int) -> tuple[tuple[slice, slice], ...]:
    """The slices of the first and the second sample of every pair of neighbours (dy, dx)
    apart on an (H, W) grid, indexed as _joins indexes them."""
    h, w = shape[:2]
    x0, x1 = max(0, -dx), w - max(0, dx)
    return (slice(0, h - dy), slice(x0, x1)), (slice(dy, h), slice(x0 + dx, x1 + dx))


def _in_any_pair(shape: tuple[int, ...], pairs: dict[tuple[int, int], np.ndarray]) -> np.ndarray:
    """(H, W) bool: the samples of any pair ``pairs`` marks (by direction, as _joins)."""
    out = np.zeros(shape[:2], bool)
    for (dy, dx), marked in pairs.items():
        p, q = _pairs(shape, dy, dx)
        out[p] |= marked
        out[q] |= marked
    return out


def _join_what_no_other_face_holds(
    joins: dict[tuple[int, int], np.ndarray],
    plain: dict[tuple[int, int], np.ndarray],
    grid: np.ndarray,
    held: Callable[[np.ndarray], np.ndarray],
) -> None:
    """Joins, in place, each step the ridge rule left open (under the faces' own threshold)
    whose two samples no other face holds: the ridge rule's premise is that a surface this
    steep here is held less steeply by a face at right angles, which fails where a nearer
    part hides it from that face (the ring's inner wall at the side of its hole, seen by
    no layer of the faces it turns toward: it showed in slits). ``plain``: the joins by the
    threshold alone."""
    open_steps = {k: plain[k] & ~joins[k] for k in joins}
    ends = _in_any_pair(grid.shape, open_steps)
    if not ends.any():
        return
    alone = np.zeros(ends.shape, bool)
    alone[ends] = ~held(grid[ends])
    for (dy, dx), o in open_steps.items():
        p, q = _pairs(grid.shape, dy, dx)
        joins[(dy, dx)] |= o & alone[p] & alone[q]


# The four directions a sample is joined to a neighbour in: along x, along y (down the
# rows), along a cell's a–e diagonal and along its b–c one (from b, at the cell's top right).
_DIRECTIONS = ((0, 1), (1, 0), (1, 1), (1, -1))


def _joins(
    d: np.ndarray, ok: np.ndarray, threshold: float, ridge: tuple[float, float] | None
) -> dict[tuple[int, int], np.ndarray]:
    """Whether each sample and its neighbour along each of _DIRECTIONS hold one sheet:
    both valid and |Δd| ≤ ``threshold``; (H − dy, W − |dx|) each, indexed by the first
    sample's (y, x) (by the cell's for b–c). ``ridge`` = (steep, bend): a step over
    ``steep`` is joined only across a valley — along the line, d's second difference at most
    ``bend`` at each of the two samples and under −``bend`` at one. Across a ridge a
    steep face's chord cuts under the rim that another face holds flat (its teeth show past
    that face's last texel); across a valley the chord runs over the crease in front of the
    surface, and left open there neither face closes the crease (a crack where a flared
    neck meets a shoulder, each face seeing it steeply)."""
    h = d.shape[0]
    # Each sample's neighbour before it and after it along a line: NaN where empty,
    # infinite off the grid, where the line is taken to run on straight.
    pad = None if ridge is None else np.pad(np.where(ok, d, np.nan), 2, constant_values=np.inf)
    out = {}
    for dy, dx in _DIRECTIONS:
        p, q = _pairs(d.shape, dy, dx)
        step = d[q] - d[p]
        joined = ok[p] & ok[q] & (np.abs(step) <= threshold)
        if ridge is not None and pad is not None:
            steep, bend = ridge
            x0, x1 = p[1].start, p[1].stop
            before = pad[2 - dy : 2 - dy + h - dy, 2 + x0 - dx : 2 + x1 - dx]
            after = pad[2 + 2 * dy : 2 + 2 * dy + h - dy, 2 + x0 + 2 * dx : 2 + x1 + 2 * dx]
            with np.errstate(invalid="ignore"):
                into, out_of = d[p] - before, after - d[q]
                known = []
                for slope in (into, out_of):
                    off = np.isinf(slope)
                    known.append((np.abs(slope) <= threshold) | off)
                    slope[off] = step[off]
            # (An outer neighbour empty or across a step: no valley known.) A valley bends
            # at one end at least: a straight steep slope stays open, for the face that
            # sees it more frontally to hold.
            bends = (step - into, out_of - step)
            valley = known[0] & known[1] & (np.maximum(*bends) <= bend)
            valley &= np.minimum(*bends) < -bend
            joined &= (np.abs(step) <= steep) | valley
        out[(dy, dx)] = joined
    return out


def _step_brims(
    grid: np.ndarray,
    ok: np.ndarray,
    joined: np.ndarray,
    first: int,
    ends: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Where two neighbours along x hold different sheets (both valid, not ``joined``), a sheet
    whose end there is known (``ends``: each sample's along +x and along −x, in samples;
    FAR: unknown) goes on to it at its own depth, as the pre-warp's step brims take it: a
    brim vertex there, reading its sheet's last sample. Where the end is not known the
    sheet ends at its sample: the half-texel rule, applied at a smooth body's silhouette,
    made the figure's body a pixel fatter than its mesh all along its outline. New vertices
    are numbered from ``first``; returns their (s, t, d) and reads, and each side's
    (H, W−1) brim indices (−1: none)."""
    d = grid[..., 2]
    step = ok[:, :-1] & ok[:, 1:] & ~joined
    vertices, reads, sides = [], [], []
    for side, reach in enumerate((ends[0][:, :-1], ends[1][:, 1:])):  # at x, at x + 1
        ys, xs = np.nonzero(step & (reach < FAR))
        own, other = xs + side, xs + 1 - side
        toward = grid[ys, other, :2] - grid[ys, own, :2]
        at = grid[ys, own, :2] + reach[ys, xs, None] * toward
        vertices.append(np.column_stack([at, d[ys, own]]))
        reads.append(np.column_stack([grid[ys, own, 0], 1.0 - grid[ys, own, 1]]))
        brim = np.full(step.shape, -1, np.int64)
        brim[ys, xs] = first + np.arange(len(ys))
        first += len(ys)
        sides.append(brim)
    return np.concatenate(vertices), np.concatenate(reads), (sides[0], sides[1])


def _brim_strips(
    index: np.ndarray, brims: tuple[np.ndarray, np.ndarray], down: np.ndarray
) -> np.ndarray:
    """Two triangles between the brims of neighbouring rows that step at the same x, on
    each side whose samples there are joined (``down``: each sample to the next row's):
    a sheet's edge along a step, to its middle."""
    out = []
    for side, brim in enumerate(brims):
        own = index[:, side : side + brim.shape[1]]
        keep = (brim[:-1] >= 0) & (brim[1:] >= 0) & down[:, side : side + brim.shape[1]]
        qy, qx = np.nonzero(keep)
        s0, s1 = own[qy, qx], own[qy + 1, qx]
        b0, b1 = brim[qy, qx], brim[qy + 1, qx]
        out += [np.column_stack([s0, s1, b1]), np.column_stack([s0, b1, b0])]
    return np.concatenate(out)


def _brim_corners(
    index: np.ndarray,
    joins: dict[tuple[int, int], np.ndarray],
    bx: tuple[np.ndarray, np.ndarray],
    by: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """A cell's corners where the strips leave notches: a sheet that holds one corner of
    the cell, with steps to both its neighbours, ends on the line between the two steps'
    middles (a triangle); one that holds three, with steps to the fourth, ends on the same
    line (two more triangles beside the cell's triangle of the three). Along a staircase
    of texels — a curved edge in a texel grid — that closes the sheet to a polygon through
    the steps' middles instead of a saw of half-texel teeth."""
    # Per cell (y, x): corners a (y, x), b (y, x+1), c (y+1, x), e (y+1, x+1); the brims on
    # either side of its four edges.
    ia, ib, ic, ie = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
    ab_a, ab_b = bx[0][:-1, :], bx[1][:-1, :]  # a–b: the x step in row y
    ce_c, ce_e = bx[0][1:, :], bx[1][1:, :]  # c–e: in row y + 1
    ac_a, ac_c = by[0][:, :-1], by[1][:, :-1]  # a–c: the y step in column x
    be_b, be_e = by[0][:, 1:], by[1][:, 1:]  # b–e: in column x + 1
    j_ab, j_ac, j_be, j_ce, j_ae, j_bc = _cell_joins(joins)
    out = []

    def add(keep: np.ndarray, *corners: np.ndarray) -> None:
        out.append(np.column_stack([c[keep] for c in corners]))

    # One corner alone: the triangle to its two steps' middles.
    for k, m1, m2 in ((ia, ab_a, ac_a), (ib, ab_b, be_b), (ie, be_e, ce_e), (ic, ce_c, ac_c)):
        add((m1 >= 0) & (m2 >= 0), k, m1, m2)
    # Three joined, the fourth across two steps: from the three's outer corners to the
    # middles (the cell's triangle of the three is there already).
    for keep, p, mp, mn, n in (
        (j_ab & j_ac & j_bc, ib, be_b, ce_c, ic),  # a, b, c; e beyond
        (j_ab & j_be & j_ae, ia, ac_a, ce_e, ie),  # a, b, e; c beyond
        (j_be & j_ce & j_bc, ib, ab_b, ac_c, ic),  # b, e, c; a beyond
        (j_ce & j_ac & j_ae, ie, be_e, ab_a, ia),  # c, e, a; b beyond
    ):
        k = keep & (mp >= 0) & (mn >= 0)
        add(k, p, mp, mn)
        add(k, p, mn, n)
    return np.concatenate(out)


def _cell_joins(joins: dict[tuple[int, int], np.ndarray]) -> tuple[np.ndarray, ...]:
    """Each cell's six joins: a–b, a–c, b–e, c–e and the diagonals a–e and b–c."""
    jx, jy = joins[(0, 1)], joins[(1, 0)]
    return jx[:-1], jy[:, :-1], jy[:, 1:], jx[1:], joins[(1, 1)], joins[(1, -1)]


def _cell_triangles(
    index: np.ndarray, d: np.ndarray, joins: dict[tuple[int, int], np.ndarray]
) -> np.ndarray:
    # The cell's corners: a (y, x), b (y, x+1), c (y+1, x), e (y+1, x+1).
    corners = [(slice(None, -1), slice(None, -1)), (slice(None, -1), slice(1, None))]
    corners += [(slice(1, None), slice(None, -1)), (slice(1, None), slice(1, None))]
    ia, ib, ic, ie = (index[s] for s in corners)
    da, db, dc, de = (d[s] for s in corners)
    ab, ac, be, ce, ae, bc = _cell_joins(joins)  # (each join holds both samples' validity)
    # Along a–e: (a, b, e) and (a, e, c); along b–c: (a, b, c) and (b, e, c).
    t_abe = ab & be & ae
    t_aec = ae & ce & ac
    t_abc = ab & bc & ac
    t_bec = be & ce & bc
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


def _tiles(grid: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Each TILE×TILE block's box in (s, t, d) of its samples and of its neighbours' along
    +x, +y and both — every cell whose first sample lies in the block has its others there —
    for the blocks that hold any."""
    h, w = ok.shape
    by, bx = -(-h // TILE), -(-w // TILE)
    lo = np.full((by * TILE, bx * TILE, 3), np.inf)
    hi = np.full((by * TILE, bx * TILE, 3), -np.inf)
    lo[:h, :w] = np.where(ok[..., None], grid, np.inf)
    hi[:h, :w] = np.where(ok[..., None], grid, -np.inf)
    lo = lo.reshape(by, TILE, bx, TILE, 3).min(axis=(1, 3))
    hi = hi.reshape(by, TILE, bx, TILE, 3).max(axis=(1, 3))
    for dy, dx in ((0, 1), (1, 0), (1, 1)):
        ny, nx = by - dy, bx - dx
        lo[:ny, :nx] = np.minimum(lo[:ny, :nx], lo[dy:, dx:])
        hi[:ny, :nx] = np.maximum(hi[:ny, :nx], hi[dy:, dx:])
    # (Also a block with no sample of its own: a cell starting at its last sample may hold
    # a triangle of its neighbours' three.)
    keep = np.isfinite(lo[..., 0])
    return np.stack([lo[keep], hi[keep]], axis=1)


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
