"""The height-field mesh an object's face is drawn as from inside its box
(relief_core/height_field.py), against brute-force truths."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.edge_reach import FAR
from relief_core.height_field import TILE, grid_mesh, height_field_mesh, nearest_distance
from relief_core.padded_samples import offset_samples


def _edges(triangles: np.ndarray) -> set[tuple[int, int]]:
    out = set()
    for a, b, c in triangles:
        for p, q in ((a, b), (b, c), (c, a)):
            out.add((min(p, q), max(p, q)))
    return out


def test_a_full_plane_is_its_samples_to_the_quads_edge() -> None:
    h, w = 5, 7
    y, x = np.mgrid[0:h, 0:w]
    depth = (0.1 + 0.02 * x + 0.01 * y).astype(np.float32)
    m = height_field_mesh(depth, None, 0.05)
    # Every texel centre and the half-texel border ring on the quad's edge (clamped depth).
    assert len(m.vertices) == (h + 2) * (w + 2) and len(m.triangles) == 2 * (h + 1) * (w + 1)
    s, t, d = m.vertices.astype(np.float64).T
    inner = (s > 0.0) & (s < 1.0) & (t > 0.0) & (t < 1.0)
    xs, ys = np.round(s[inner] * w - 0.5).astype(int), np.round((1.0 - t[inner]) * h - 0.5)
    ys = ys.astype(int)
    assert inner.sum() == h * w and np.allclose(s[inner], (xs + 0.5) / w)
    assert np.allclose(d[inner], depth[ys, xs])
    # The triangles tile the quad once: their areas in (s, t) sum to it.
    p = m.vertices[m.triangles][:, :, :2].astype(np.float64)
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    assert np.isclose(area.sum(), 1.0)


def _area_texels(m, n: int) -> float:
    p = m.vertices[m.triangles][:, :, :2].astype(np.float64)
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return float(0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum() * n * n)


def test_a_masked_disc_ends_half_a_texel_past_its_last_centres() -> None:
    # The mesh's surface is the warp's (docs/design.md): a masked surface ends at its
    # contour samples, half a texel past its last texel centres. A disc of radius r texels:
    # the mesh of its centres alone falls short by about half a texel all round; with the
    # contour samples it holds the disc's area, π r².
    n, r = 40, 14.0
    y, x = np.mgrid[0:n, 0:n]
    mask = (x + 0.5 - n / 2) ** 2 + (y + 0.5 - n / 2) ** 2 < r**2
    depth = np.full((n, n), 0.5, np.float32)
    disc = np.pi * r**2
    with_contour = _area_texels(height_field_mesh(depth, mask, 0.1), n)
    grid = np.stack([(x + 0.5) / n, 1.0 - (y + 0.5) / n, np.where(mask, 0.5, -1.0)], axis=-1)
    centres_only = _area_texels(grid_mesh(grid, 0.1), n)
    assert abs(with_contour - disc) <= 0.04 * disc
    assert abs(with_contour - disc) < 0.6 * abs(centres_only - disc)  # (+3.3 % against −6.3 %)


def test_no_triangle_crosses_a_step_or_touches_an_empty_sample() -> None:
    rng = np.random.default_rng(3)
    grid = np.zeros((24, 20, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid(np.arange(20) / 20, np.arange(24) / 24)
    grid[..., 2] = rng.uniform(0.0, 1.0, (24, 20))
    grid[rng.uniform(size=(24, 20)) < 0.1, 2] = 1.5  # beyond the slab: no sample
    grid[rng.uniform(size=(24, 20)) < 0.1, 2] = -1.0  # empty
    thr = 0.3
    m = grid_mesh(grid, thr)
    d = grid[..., 2]
    ok = (d >= 0.0) & (d <= 1.0)
    assert len(m.vertices) == ok.sum()  # (no sheet's end known: no brims)
    # With every end known, two brims a step between neighbours, one for either sheet.
    steps = sum(
        int((o[:, :-1] & o[:, 1:] & (np.abs(dd[:, :-1] - dd[:, 1:]) > thr)).sum())
        for o, dd in ((ok, d), (ok.T, d.T))
    )
    m = grid_mesh(grid, thr, np.full((*d.shape, 4), 0.5))
    assert steps > 0 and len(m.vertices) == ok.sum() + 2 * steps
    dv = m.vertices[:, 2]
    for a, b in _edges(m.triangles):
        assert abs(dv[a] - dv[b]) <= thr + 1e-6
    dv = m.vertices[:, 2]
    for a, b in _edges(m.triangles):
        assert abs(dv[a] - dv[b]) <= thr + 1e-6  # every edge joins what the warp would join
    # Every cell whose four samples are pairwise joined is whole: its four sides are edges.
    index = -np.ones(d.shape, int)
    index[ok] = np.arange(ok.sum())
    edges = _edges(m.triangles)
    for y, x in itertools.product(range(d.shape[0] - 1), range(d.shape[1] - 1)):
        cell = [(y, x), (y, x + 1), (y + 1, x), (y + 1, x + 1)]
        if not all(ok[p] for p in cell):
            continue
        ds = [float(d[p]) for p in cell]
        if max(ds) - min(ds) <= thr:
            i = [index[p] for p in cell]
            for p, q in ((0, 1), (0, 2), (1, 3), (2, 3)):
                assert (min(i[p], i[q]), max(i[p], i[q])) in edges


def test_a_step_ends_each_sheet_where_its_end_is_known() -> None:
    # Two flat sheets side by side, a step between columns 3 and 4: each goes on to its
    # known end at its own depth (the near one 0.3 of a texel past its last sample, the
    # far one 0.6 back), reading its own last sample; with no end known, neither does.
    h, w = 6, 8
    grid = np.zeros((h, w, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid((np.arange(w) + 0.5) / w, 1 - (np.arange(h) + 0.5) / h)
    grid[..., 2] = np.where(np.arange(w) < 4, 0.2, 0.7)[None, :]
    reach = np.full((h, w, 4), FAR)
    reach[:, 3, 0], reach[:, 4, 1] = 0.3, 0.6  # (+x of column 3, −x of column 4)
    bare = grid_mesh(grid, 0.1)
    assert np.isclose(bare.vertices[:, 0].max(), 7.5 / w) and len(bare.vertices) == h * w
    m = grid_mesh(grid, 0.1, reach)
    for depth, lo, hi in ((0.2, 0.5 / w, 3.8 / w), (0.7, 3.9 / w, 7.5 / w)):
        sheet = np.isclose(m.vertices[:, 2], depth)
        assert np.isclose(m.vertices[sheet, 0].min(), lo) and np.isclose(
            m.vertices[sheet, 0].max(), hi
        )
        # Its area: the sheet's width to the step's middle, between the first and last rows.
        tri = m.triangles[np.all(sheet[m.triangles], axis=1)]
        p = m.vertices[tri][:, :, :2].astype(np.float64)
        u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
        assert np.isclose(area, (hi - lo) * (h - 1) / h)
    brims = np.isclose(m.vertices[:, 0], 3.8 / w) | np.isclose(m.vertices[:, 0], 3.9 / w)
    # A brim reads its own sheet's last sample, not where it ends.
    reads = m.reads[brims, 0]
    assert np.allclose(np.sort(np.unique(np.round(reads * w - 0.5))), [3.0, 4.0])


def test_a_staircase_of_steps_ends_on_the_line_through_their_middles() -> None:
    # A nearer sheet where x + y < n, a deeper one elsewhere: a diagonal edge, a staircase
    # in the texel grid, each sheet's end known half-way to the other. The two sheets tile
    # the grid's square with no hole and no overlap, and the nearer one ends on the
    # straight line through the steps' middles, x + y = n − ½ — no saw of half-texel teeth.
    n = 12
    y, x = np.mgrid[0:n, 0:n]
    grid = np.stack([x * 1.0, y * 1.0, np.where(x + y < n, 0.2, 0.7)], axis=-1)
    m = grid_mesh(grid, 0.1, np.full((n, n, 4), 0.5))  # (every end half-way)
    near = np.isclose(m.vertices[:, 2], 0.2)

    def area(tri: np.ndarray) -> float:
        p = m.vertices[tri][:, :, :2].astype(np.float64)
        u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return float(0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum())

    a_near = area(m.triangles[np.all(near[m.triangles], axis=1)])
    a_far = area(m.triangles[np.all(~near[m.triangles], axis=1)])
    assert np.isclose(a_near + a_far, (n - 1) ** 2)
    # The square [0, n−1]² below the line x + y = n − ½: all of it but the corner triangle
    # beyond, whose legs are n − 1.5.
    assert np.isclose(a_near, (n - 1) ** 2 - 0.5 * (n - 1.5) ** 2, atol=0.05)


def _cell(a: float, b: float, c: float, e: float) -> np.ndarray:
    grid = np.zeros((2, 2, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid([0.0, 1.0], [1.0, 0.0])
    grid[..., 2] = [[a, b], [c, e]]
    return grid


def test_a_cell_missing_a_corner_keeps_the_triangle_of_the_other_three() -> None:
    for missing in range(4):
        depths = [0.5] * 4
        depths[missing] = -1.0
        m = grid_mesh(_cell(*depths), 0.1)
        assert len(m.triangles) == 1 and len(m.vertices) == 3


def test_the_diagonal_follows_a_ridge() -> None:
    # A ridge along the a–e diagonal: a and e near each other, b and c far apart. Split
    # along a–e the ridge stays one edge; along b–c the cell would be folded across it.
    for (a, e), (b, c) in (((0.2, 0.3), (0.6, 0.9)), ((0.7, 0.8), (0.1, 0.4))):
        edges = _edges(grid_mesh(_cell(a, b, c, e), 1.0).triangles)
        assert (0, 3) in edges and (1, 2) not in edges
        edges = _edges(grid_mesh(_cell(b, e, a, c), 1.0).triangles)  # (turned a quarter)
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
    grid = np.zeros((n, n, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid(np.arange(n) / n, 1.0 - np.arange(n) / n)
    grid[..., 2] = -1.0
    grid[TILE - 1, TILE, 2] = grid[TILE, TILE - 1, 2] = grid[TILE, TILE, 2] = 0.5
    m = grid_mesh(grid, 0.1)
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


def _profile_grid(profile: list[float], rows: int = 4) -> np.ndarray:
    """Rows of one depth profile along x, texel centres on a unit square."""
    w = len(profile)
    grid = np.zeros((rows, w, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid(
        (np.arange(w) + 0.5) / w, (np.arange(rows) + 0.5) / rows
    )
    grid[..., 2] = profile
    return grid


def _joined(m, p: float, q: float) -> bool:
    """Whether any edge of the mesh joins a sample of depth p to one of depth q."""
    d = m.vertices[:, 2].astype(np.float64)
    return any(
        {round(d[a], 6), round(d[b], 6)} == {round(p, 6), round(q, 6)}
        for a, b in _edges(m.triangles)
    )


def test_a_steep_step_is_joined_across_a_valley_not_across_a_ridge() -> None:
    # A face sees a flat floor run into a wall that flares up toward it (a neck into a
    # shoulder, seen from the top face): the profile bends toward the face, the chord across
    # the crease runs in front of the surface, and the cell must be kept — left open, the
    # other face, which sees the crease steeply too, does not close it either. The same
    # steps the other way round (a flat top falling away at a rim) bend away from the face:
    # the chord would cut under the rim that another face holds flat, so the rim's cell is
    # left open; so is a straight steep slope, which another face sees more frontally.
    # Steps of 0.06 against a steep limit of 0.05, a bend of 0.02 and a join of 0.1.
    rule, thr = (0.05, 0.02), 0.1
    w, rows = 8, 4
    column = (rows - 1) / rows / w  # one column of cells, in (s, t)
    full = (w - 1) / w * (rows - 1) / rows
    valley = _profile_grid([0.5, 0.5, 0.5, 0.5, 0.44, 0.38, 0.32, 0.26], rows)
    ridge = _profile_grid([0.5, 0.5, 0.5, 0.5, 0.56, 0.62, 0.68, 0.74], rows)

    def area(grid: np.ndarray, ridge_rule: tuple[float, float] | None) -> float:
        return _area_texels(grid_mesh(grid, thr, None, ridge_rule), 1)

    # Without the rule every step under the join is a sheet. With it the valley keeps its
    # crease's column (bending by −0.06 there) and drops the three of its straight flare;
    # the ridge drops all four.
    assert np.isclose(area(valley, None), full) and np.isclose(area(ridge, None), full)
    assert np.isclose(area(valley, rule), full - 3 * column)
    assert np.isclose(area(ridge, rule), full - 4 * column)
    assert _joined(grid_mesh(valley, thr, None, rule), 0.5, 0.44)
    assert not _joined(grid_mesh(ridge, thr, None, rule), 0.5, 0.56)
    # Off the grid the line runs on straight (the diagonals of the first and last rows),
    # but beside an empty sample no valley is known.
    cut = _profile_grid([-1.0, 0.5, 0.44, 0.38, 0.32, 0.26, 0.2, 0.14], rows)
    assert not _joined(grid_mesh(cut, thr, None, rule), 0.5, 0.44)


def test_a_masked_sheet_ends_where_its_end_is_known() -> None:
    # A plateau of 10 columns, empty beyond: its contour samples stand half a texel past
    # the last centres, unless the sheet's end is known (edge_reach: a wall's top, which
    # another face holds flat). Each row's mesh then reaches its own end: where the
    # triangles of the row's centre line end, in texels.
    h, w = 6, 14
    mask = np.zeros((h, w), bool)
    mask[:, :10] = True
    depth = np.full((h, w), 0.4, np.float32)
    reach = np.full((h, w, 4), FAR, np.float32)

    def row_ends(m) -> np.ndarray:
        used = np.unique(m.triangles)
        x = m.vertices[used, 0].astype(np.float64) * w - 0.5
        row = (1.0 - m.vertices[used, 1].astype(np.float64)) * h - 0.5
        return np.array([x[np.isclose(row, y, atol=1e-4)].max() for y in range(h)])

    assert np.allclose(row_ends(height_field_mesh(depth, mask, 0.1, None, reach)), 9.5)
    ends = np.linspace(0.2, 0.95, h)
    reach[:, 9, 0] = ends
    assert np.allclose(row_ends(height_field_mesh(depth, mask, 0.1, None, reach)), 9.0 + ends)
    # A corner's diagonal contour sample stays where it was, half a texel out both ways:
    # rows 3..5 end at column 8, and (3, 9) borders (2, 9) and (3, 8).
    corner = mask.copy()
    corner[3:, 9] = False
    m = height_field_mesh(depth, corner, 0.1, None, np.full((h, w, 4), 0.8, np.float32))
    assert np.allclose(row_ends(m)[:2], 9.8) and np.allclose(row_ends(m)[4:], 8.8)
    at = m.vertices[:, :2].astype(np.float64) * [w, -h] + [-0.5, h - 0.5]
    assert np.isclose(np.abs(at - [8.5, 2.5]).sum(axis=1), 0.0, atol=1e-4).any()


def test_edge_flags_mark_the_samples_beside_another_sheet() -> None:
    # Brute force: a sample is flagged where any of its eight neighbours on the padded grid
    # is empty or over the join apart; the brims (at steps) are flagged too.
    rng = np.random.default_rng(5)
    n = 12
    depth = np.where(rng.uniform(size=(n, n)) < 0.2, 0.8, 0.3).astype(np.float32)
    mask = rng.uniform(size=(n, n)) > 0.1
    m = height_field_mesh(depth, mask, 0.1, None, np.full((n, n, 4), 0.5, np.float32))
    grid = offset_samples(depth, mask)
    d = grid[..., 2]
    ok = (d >= 0.0) & (d <= 1.0)
    ys, xs = np.nonzero(ok)
    expect = []
    for y, x in zip(ys, xs, strict=True):
        off = False
        for dy, dx in itertools.product((-1, 0, 1), repeat=2):
            q = (y + dy, x + dx)
            if (dy, dx) == (0, 0) or not (0 <= q[0] < n + 2 and 0 <= q[1] < n + 2):
                continue
            off |= not ok[q] or abs(float(d[q]) - float(d[y, x])) > 0.1
        expect.append(off)
    assert np.array_equal(m.edges[: len(expect)] > 0, np.array(expect))
    assert np.all(m.edges[len(expect) :] == 1.0) and len(m.edges) > len(expect)


def test_a_steep_slope_no_other_face_holds_is_joined() -> None:
    # The ridge rule leaves a straight steep slope open for the face at right angles, which
    # sees it more frontally; where that face does not hold it (a nearer part hides it
    # there, or the frame does not draw that face), the slope is joined after all.
    rows, w = 4, 8
    slope = _profile_grid([0.1, 0.16, 0.22, 0.28, 0.34, 0.4, 0.46, 0.52], rows)
    full = (w - 1) / w * (rows - 1) / rows
    rule = (0.05, 0.02)
    asked = []

    def nowhere(std: np.ndarray) -> np.ndarray:
        asked.append(len(std))
        return np.zeros(len(std), bool)

    assert np.isclose(_area_texels(grid_mesh(slope, 0.1, None, rule), 1), 0.0)
    everywhere = grid_mesh(slope, 0.1, None, rule, lambda std: np.ones(len(std), bool))
    assert np.isclose(_area_texels(everywhere, 1), 0.0)
    assert np.isclose(_area_texels(grid_mesh(slope, 0.1, None, rule, nowhere), 1), full)
    assert asked == [rows * w]  # (only the samples of open steps are asked about)
    # Over the faces' own threshold a step stays open whoever holds it.
    cliff = _profile_grid([0.1, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3], rows)
    half = 3 / w * (rows - 1) / rows
    assert np.isclose(_area_texels(grid_mesh(cliff, 0.1, None, rule, nowhere), 1), 2 * half)
