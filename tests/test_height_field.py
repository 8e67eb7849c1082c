"""The height-field mesh an object's face is drawn as from inside its box
(relief_core/height_field.py), against brute-force truths."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.height_field import TILE, height_field_mesh, nearest_distance, valid_texels


def _edges(triangles: np.ndarray) -> set[tuple[int, int]]:
    out = set()
    for a, b, c in triangles:
        for p, q in ((a, b), (b, c), (c, a)):
            out.add((min(p, q), max(p, q)))
    return out


def test_a_full_plane_is_two_triangles_a_cell_at_its_samples() -> None:
    h, w = 5, 7
    y, x = np.mgrid[0:h, 0:w]
    depth = (0.1 + 0.02 * x + 0.01 * y).astype(np.float32)
    m = height_field_mesh(depth, None, 0.05)
    assert len(m.vertices) == h * w and len(m.triangles) == 2 * (h - 1) * (w - 1)
    # Each vertex is its texel's sample in (s, t, d): s = (x + ½)/W, t = 1 − (y + ½)/H.
    s, t, d = m.vertices.T
    xs, ys = np.round(s * w - 0.5).astype(int), np.round((1.0 - t) * h - 0.5).astype(int)
    assert np.allclose(s, (xs + 0.5) / w) and np.allclose(d, depth[ys, xs])
    # The triangles tile the grid's rectangle once: their areas in (s, t) sum to it.
    p = m.vertices[m.triangles][:, :, :2].astype(np.float64)
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    assert np.isclose(area.sum(), (w - 1) / w * (h - 1) / h)


def test_no_triangle_crosses_a_step_or_touches_an_empty_texel() -> None:
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.0, 1.0, (24, 20)).astype(np.float32)
    depth[rng.uniform(size=depth.shape) < 0.1] = 1.5  # beyond the slab: no sample
    mask = rng.uniform(size=depth.shape) > 0.15
    thr = 0.3
    m = height_field_mesh(depth, mask, thr)
    ok = valid_texels(depth, mask)
    assert len(m.vertices) == ok.sum()
    d = m.vertices[:, 2]
    for a, b in _edges(m.triangles):
        assert abs(d[a] - d[b]) <= thr + 1e-6  # every edge joins what the warp would join
    # And every joined pair of axis neighbours that some cell keeps a triangle over is an
    # edge: brute force over the cells with all four texels joined, which must keep both.
    index = -np.ones(depth.shape, int)
    index[ok] = np.arange(ok.sum())
    edges = _edges(m.triangles)
    for y, x in itertools.product(range(depth.shape[0] - 1), range(depth.shape[1] - 1)):
        cell = [(y, x), (y, x + 1), (y + 1, x), (y + 1, x + 1)]
        if not all(ok[p] for p in cell):
            continue
        ds = [float(depth[p]) for p in cell]
        if max(ds) - min(ds) <= thr:  # every pair joined: the whole cell is surface
            i = [index[p] for p in cell]
            for p, q in ((0, 1), (0, 2), (1, 3), (2, 3)):
                assert (min(i[p], i[q]), max(i[p], i[q])) in edges


def test_a_cell_missing_a_corner_keeps_the_triangle_of_the_other_three() -> None:
    depth = np.full((2, 2), 0.5, np.float32)
    for missing in range(4):
        mask = np.ones((2, 2), bool)
        mask.flat[missing] = False
        m = height_field_mesh(depth, mask, 0.1)
        assert len(m.triangles) == 1 and len(m.vertices) == 3


def test_the_diagonal_follows_a_ridge() -> None:
    # A ridge along the a–e diagonal: a and e near each other, b and c far below. Split
    # along a–e the ridge stays one edge; along b–c the cell would be folded across it.
    for (a, e), (b, c) in (((0.2, 0.3), (0.6, 0.9)), ((0.7, 0.8), (0.1, 0.4))):
        depth = np.array([[a, b], [c, e]], np.float32)
        edges = _edges(height_field_mesh(depth, None, 1.0).triangles)
        assert (0, 3) in edges and (1, 2) not in edges
        edges = _edges(height_field_mesh(depth.T[::-1].copy(), None, 1.0).triangles)
        assert (1, 2) in edges and (0, 3) not in edges


def _nearest_point(m, origin: np.ndarray, frame: np.ndarray, eye: np.ndarray) -> float:
    """Brute force: the eye's distance to the mesh's vertices and to points spread over
    each triangle (its centroid, its edges' midpoints and points between them)."""
    v = m.vertices.astype(np.float64)
    pts = [v]
    if len(m.triangles):
        a, b, c = (v[m.triangles[:, k]] for k in range(3))
        for wa, wb in itertools.product(np.linspace(0.0, 1.0, 7), repeat=2):
            if wa + wb <= 1.0:
                pts.append(wa * a + wb * b + (1.0 - wa - wb) * c)
    world = origin + np.concatenate(pts) @ frame.T
    return float(np.min(np.linalg.norm(world - eye, axis=1)))


def test_the_near_bound_holds_a_triangle_of_three_tiles() -> None:
    # A cell on a tile's corner whose own first texel is empty: its one triangle has its
    # three texels in the three tiles beyond (right, below, diagonal).
    n = 2 * TILE
    depth = np.full((n, n), 0.5, np.float32)
    mask = np.zeros((n, n), bool)
    mask[TILE - 1, TILE] = mask[TILE, TILE - 1] = mask[TILE, TILE] = True
    m = height_field_mesh(depth, mask, 0.1)
    assert len(m.triangles) == 1
    origin, frame = np.zeros(3), np.eye(3)
    centre = m.vertices.astype(np.float64).mean(axis=0)
    for lift in (0.0, 1e-3, 0.05):
        eye = centre + np.array([0.0, 0.0, lift])
        assert nearest_distance(m.tiles, origin, frame, eye) <= lift + 1e-9


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 3 * TILE),
    st.integers(1, 3 * TILE),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-1.0, 2.0),
    st.booleans(),
    st.integers(0, 2**31 - 1),
)
def test_the_near_bound_is_never_farther_than_a_vertex(w, h, ex, ey, ez, shear, seed) -> None:
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.0, 1.0, (h, w)).astype(np.float32)
    mask = rng.uniform(size=(h, w)) > 0.3
    m = height_field_mesh(depth, mask, 0.2)
    origin = np.array([0.3, -0.2, 0.1])
    frame = np.diag([1.5, 0.8, -0.6])
    if shear:
        frame[0, 1] = 0.4
    eye = np.array([ex, ey, ez])
    bound = nearest_distance(m.tiles, origin, frame, eye)
    if len(m.vertices) == 0:
        assert bound == np.inf
        return
    truth = _nearest_point(m, origin, frame, eye)
    assert bound <= truth + 1e-9
    if not shear:  # orthogonal axes: the bound is a tile box's, within a tile of the truth
        tile = np.linalg.norm(frame @ np.array([TILE / w, TILE / h, 1.0]))
        assert bound >= truth - tile
