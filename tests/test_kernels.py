"""The numba two-pass warp: against its numpy reference, a z-buffered splat, and hard cases."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import EYES, bumpy_depth, dilate, hemisphere_face, make_relief
from helpers import prewarp_alone as warp

from relief_core.cpu_prewarp import COVERAGE, Prewarper, offset_prewarper
from relief_core.kernels_ref import two_pass_reference
from relief_core.padded_samples import contour_shifts, edge_padded, offset_samples
from relief_core.prewarp import depth_table, face_warp
from relief_core.reference import bilinear_depth, canvas_position, zbuffer_splat
from relief_core.scene import Relief


@pytest.mark.parametrize("eye", EYES)
@pytest.mark.parametrize("thr", [np.inf, 0.05])
@pytest.mark.parametrize("tables", [False, True])
@pytest.mark.parametrize("order", ["rows", "columns"])
def test_numba_matches_numpy_reference(eye, thr, tables, order) -> None:
    relief = make_relief(bumpy_depth(37, 29, spikes=True))
    fw, out = warp(relief, eye, thr, tables, order=order)
    ref = two_pass_reference(
        offset_samples(relief.depth), 2, fw, thr, depth_table(fw.coeffs) if tables else None, order
    )
    assert np.array_equal(out[:, :, 3] > 0.5, ref[:, :, 3] > 0.5)
    assert np.allclose(out, ref, atol=1e-5)


def test_numba_matches_reference_eye_behind_plane() -> None:
    """k3 < 0 reverses the walk; samples with 1 + k3·d ≤ 0 are dropped, never NaN."""
    relief = make_relief(bumpy_depth(31, 23))
    eye = (0.2, 0.1, -0.15)  # between the capture plane (z=0) and the deepest (z=-0.3)
    fw, out = warp(relief, eye, cull=False, order="rows")
    assert fw.k3 < 0 and (1 + fw.k3 * relief.depth.max()) < 0
    ref = two_pass_reference(offset_samples(relief.depth), 2, fw, np.inf)
    assert np.isfinite(out).all()
    assert np.array_equal(out[:, :, 3] > 0.5, ref[:, :, 3] > 0.5)
    assert np.allclose(out, ref, atol=1e-5)


def test_software_layout_matches_reference() -> None:
    """The software method's planes (r, g, b, coverage) + (d) are the same warp."""
    relief = make_relief(bumpy_depth(33, 20))
    fw = face_warp(relief, np.array([0.7, -1.9, 1.1]))
    rgbd = np.concatenate([relief.color, relief.depth[:, :, None]], axis=2)
    res = Prewarper(edge_padded(rgbd), 3, [[0, 1, 2, COVERAGE], [3]]).run(fw, np.inf, order="rows")
    img, dep = res.plane(0), res.plane(1)
    ref = two_pass_reference(edge_padded(rgbd), 3, fw, np.inf)
    assert np.allclose(img[:, :, :3], ref[:, :, :3], atol=1e-5)
    assert np.array_equal(img[:, :, 3], ref[:, :, 4])
    assert np.allclose(dep[:, :, 0], ref[:, :, 3], atol=1e-5)


@pytest.mark.parametrize("order", ["rows", "columns"])
def test_the_warp_does_not_depend_on_how_many_blocks_its_lines_go_in(order, monkeypatch) -> None:
    """Each pass cuts its lines into one block a thread, and pass 2 writes each line's links
    down behind its walk — a block's last line after the parallel loop, reading across into
    the next block's first as it was before that block rewrote it. An object's face (its
    lost samples rescued) and the software method's two planes: the same bits from 1, 2, 3,
    7 and 500 blocks (more blocks than threads run in turn; more than the canvas has lines,
    as on a many-core machine with a small face, left a block empty and the one before it
    reading across from the wrong seam)."""
    import relief_core.cpu_prewarp as cp

    ball = hemisphere_face()
    bumps = make_relief(bumpy_depth(33, 20))
    rgbd = np.concatenate([bumps.color, bumps.depth[:, :, None]], axis=2)
    cases = [
        (offset_prewarper(ball.depth, ball.mask), face_warp(ball, np.array([0.9, -1.4, 1.1]))),
        (
            Prewarper(edge_padded(rgbd), 3, [[0, 1, 2, COVERAGE], [3]]),
            face_warp(bumps, np.array([0.7, -1.9, 1.1])),
        ),
    ]
    for (pw, fw), thr in zip(cases, [ball.join_threshold, 0.05], strict=True):
        assert fw is not None
        runs = []
        for blocks in (1, 2, 3, 7, 500):
            monkeypatch.setattr(cp, "get_num_threads", lambda blocks=blocks: blocks)
            res = pw.run(fw, thr, order=order)
            runs.append([np.array(p) for p in res.planes])
        for planes in runs[1:]:
            for got, want in zip(planes, runs[0], strict=True):
                assert np.array_equal(got, want)
        covered = runs[0][0][:, :, 3] > 0.5  # (the coverage: the last of four channels)
        assert covered.mean() > 0.1  # (something was warped)


@pytest.mark.parametrize("order", ["rows", "columns"])
@pytest.mark.parametrize("eye", [(0.9, -1.4, 1.1), (-2.0, 0.6, 0.7), (0.2, 0.1, 0.9)])
def test_numba_matches_reference_with_contours(eye, order) -> None:
    """A masked face (its contour samples moved half a texel off the grid): the same warp."""
    relief = hemisphere_face()
    fw = face_warp(relief, np.array(eye, float))
    assert fw is not None
    thr = relief.join_threshold
    out = offset_prewarper(relief.depth, relief.mask).run(fw, thr, order=order, rescue=False)
    shifts = contour_shifts(relief.mask)
    assert shifts is not None and np.abs(shifts).max() == 0.5
    samples = offset_samples(relief.depth, relief.mask)
    ref = two_pass_reference(samples, 2, fw, thr, None, order, shifts)
    got = out.plane(0)
    assert np.array_equal(got[:, :, 3] > 0.5, ref[:, :, 3] > 0.5)
    assert np.allclose(got, ref, atol=1e-5)


def _flat_rectangle() -> Relief:
    relief = make_relief(np.full((32, 32), 0.3))
    relief.mask = np.zeros((32, 32), bool)
    relief.mask[8:20, 10:26] = True  # texel centres x 10…25, y 8…19
    return relief


@pytest.mark.parametrize("order", ["rows", "columns"])
@pytest.mark.parametrize("eye", [(0, 0, 2.0), (0.5, -0.3, 1.2), (1.5, 1.0, 0.8), (-2, 0.2, 0.5)])
def test_a_masked_surface_ends_half_a_texel_beyond_its_centres(eye, order) -> None:
    """As the quad's surface ends at its border, a masked one ends half a texel beyond its
    last texel centres (scene.Contour): a flat rectangle of texels covers, on a canvas twice
    as fine as the texels, exactly the canvas texels inside the rectangle's warped edges,
    which for a flat surface is the axis-aligned rectangle that equations 1–2 give in
    closed form (within 0.6 canvas texel of an edge either way)."""
    relief = _flat_rectangle()
    fw = face_warp(relief, np.array(eye, float), grid=0.5)
    assert fw is not None and fw.canvas.pitch == 0.5
    cov = offset_prewarper(relief.depth, relief.mask).run(fw, np.inf, order=order).plane(0)
    covered = cov[:, :, 3] > 0.5
    k, cv = fw.coeffs, fw.canvas
    w, h = relief.size
    dr = k.ratio(0.3)
    scale = 1.0 - k.k3 * dr  # x_canvas = x·scale + const (ax is linear in x)
    x = (np.arange(cv.width) * cv.pitch + cv.ox - (w * k.k1 - 0.5 * k.k3) * dr) / scale
    y = (np.arange(cv.height) * cv.pitch + cv.oy - (h * (k.k3 - k.k2) - 0.5 * k.k3) * dr) / scale
    margin = 0.6 * cv.pitch / scale  # in source texels

    def within(grow: float) -> np.ndarray:
        in_y = (y >= 7.5 - grow) & (y <= 19.5 + grow)
        in_x = (x >= 9.5 - grow) & (x <= 25.5 + grow)
        return in_y[:, None] & in_x[None, :]

    assert not np.any(within(-margin) & ~covered)  # the rim is there…
    assert not np.any(covered & ~within(margin))  # …and no more


# Views of a deep bumpy relief in which 2 % to 35 % of the canvas has surface hidden
# behind surface.
OCCLUDING_VIEWS = [(2.5, 0.5, 0.5), (0.3, -2.5, 0.6), (1.8, 0.4, 0.9), (-1.6, 1.4, 0.6)]


def _agreement(out, covered, src, n):
    both = covered & (out[:, :, 3] > 0.5)
    got = np.stack([out[:, :, 0] * n - 0.5, out[:, :, 1] * n - 0.5], axis=-1)
    return float(np.mean(np.max(np.abs(got - src), axis=-1)[both] <= 1.0))


@pytest.mark.parametrize("eye", OCCLUDING_VIEWS)
def test_two_pass_agrees_with_zbuffer_splat(eye) -> None:
    """≥ 99 % of pixels covered by both agree on the source texel within one texel, in views
    where the bumps hide each other (checked: a farthest-wins splat differs on ≥ 2 %).

    The splat is point-sampled (a 40×40 supersample, ±0.06 texel footprint): where the
    surface is seen edge-on a wider footprint alone moves the answer by a texel or more."""
    relief = make_relief(bumpy_depth(48, 48), d=(0, 0, -0.34))
    fw, out = warp(relief, eye)
    covered, src = zbuffer_splat(relief, fw, supersample=40, footprint=0.06)
    _, back = zbuffer_splat(relief, fw, supersample=40, footprint=0.06, nearest=False)
    hidden = np.max(np.abs(src - back), axis=-1)[covered] > 2.0
    assert hidden.mean() >= 0.02, "the view does not self-occlude"
    agree = _agreement(out, covered, src, 48)
    assert agree >= 0.99, f"only {agree:.4f} of pixels agree"
    # Coverage: the warp never covers a pixel where there is no surface; it misses a few
    # the splat covers (two-pass fold-over loss at silhouettes: 0.8–3.2 % of the union in
    # these views, measured).
    cov = out[:, :, 3] > 0.5
    assert not np.any(cov & ~covered)
    assert np.sum(covered & ~cov) <= 0.035 * np.sum(covered | cov)


def test_pass_order_matters_in_side_views() -> None:
    """Rows first loses samples that fold over horizontally in a side view; the automatic
    order (columns first there) is measurably closer to the z-buffer truth."""
    relief = make_relief(bumpy_depth(48, 48), d=(0, 0, -0.34))
    fw, rows_first = warp(relief, (2.5, 0.5, 0.5), order="rows")
    _, auto = warp(relief, (2.5, 0.5, 0.5), order="auto")
    covered, src = zbuffer_splat(relief, fw, supersample=40, footprint=0.06)
    assert _agreement(auto, covered, src, 48) > _agreement(rows_first, covered, src, 48) + 0.01


def test_reference_splat_respects_coverage() -> None:
    """The z-buffered splat of a masked relief (an object face) invents nothing where the
    mask says there is no surface, and agrees with the warp on what is there."""
    relief = make_relief(bumpy_depth(40, 40), d=(0, 0, -0.3))
    relief.mask = np.zeros((40, 40), bool)
    relief.mask[10:30, 5:25] = True
    fw = face_warp(relief, np.array([0.9, -1.4, 1.1]))
    covered, src = zbuffer_splat(relief, fw, supersample=16, footprint=0.1)
    xs, ys = src[..., 0][covered], src[..., 1][covered]
    assert covered.any()
    assert (
        xs.min() >= 5 - 0.5
        and xs.max() <= 24 + 0.5
        and ys.min() >= 10 - 0.5
        and ys.max() <= 29 + 0.5
    )
    out = offset_prewarper(relief.depth, relief.mask).run(fw, np.inf).plane(0)
    assert _agreement(out, covered, src, 40) >= 0.99


@pytest.mark.parametrize("eye", [(1.3, 1.3, 1.3), (0.0, -1.6, 1.6), (1.2, 0.3, 0.9)])
def test_the_rescue_draws_what_pass_1_lost(eye) -> None:
    """Oblique views of a ball's face, where the ball's side folds over and squeezes in
    pass 1: against a z-buffered splat of the same face (which needs no order), the two
    passes miss over 5 % of what it covers; the rescue draws a fifth of that back or more,
    nothing where the surface is not (within a texel), and only surface the eye sees: each
    rescued texel's point projects into its texel and lies at the truth's depth (a sample
    from the far side of the fold would be ≥ 0.1 off)."""
    rel = hemisphere_face()
    n = rel.size[0]
    fw = face_warp(rel, np.array(eye, float))
    assert fw is not None
    truth, src = zbuffer_splat(rel, fw, supersample=4, footprint=0.5)
    pw = offset_prewarper(rel.depth, rel.mask)
    plain = pw.run(fw, rel.join_threshold, rescue=False).plane(0).copy()
    out = pw.run(fw, rel.join_threshold).plane(0).copy()
    got0, got = plain[..., 3] > 0.5, out[..., 3] > 0.5
    miss0, miss = np.mean(~got0[truth]), np.mean(~got[truth])
    assert miss0 >= 0.05, miss0  # the case is hard for the two passes
    assert miss <= 0.8 * miss0, (miss0, miss)
    assert not np.any(got & ~dilate(truth, 1))
    assert np.array_equal(out[got0], plain[got0])  # what the two passes drew is kept
    new = got & ~got0 & truth
    assert new.sum() >= 200
    x, y, d = out[..., 0] * n - 0.5, out[..., 1] * n - 0.5, out[..., 2]
    fx, fy = canvas_position(fw, rel.size, x, y, d.astype(float))
    rows, cols = np.mgrid[0 : fx.shape[0], 0 : fx.shape[1]]
    assert np.hypot(fx - cols, fy - rows)[new].max() <= 0.75
    s, t = (src[..., 0] + 0.5) / n, 1.0 - (src[..., 1] + 0.5) / n
    d_truth = bilinear_depth(rel.depth, np.where(new, s, 0.5), np.where(new, t, 0.5), rel.mask)
    err = np.abs(d - d_truth)[new]
    assert err.max() < 0.1 and np.median(err) <= 2.0 / n, (err.max(), np.median(err))


def _covered_span(cov: np.ndarray) -> np.ndarray:
    """Each line's [first, last + 1) covered texel, by a plain scan; (L, L) where none."""
    any_ = cov.any(axis=1)
    length = cov.shape[1]
    first = np.where(any_, np.argmax(cov, axis=1), length)
    end = np.where(any_, length - np.argmax(cov[:, ::-1], axis=1), length)
    return np.stack([first, end], axis=1)


@pytest.mark.parametrize("eye", [(1.3, 1.3, 1.3), (0.0, -1.6, 1.6), (1.2, 0.3, 0.9)])
def test_each_lines_written_texels_hold_all_it_covers(eye) -> None:
    """``Warped.written``, which the passes after the warp (the links' encoding, the brims)
    look within: each stored line's covered texels, by a scan of the planes. Without the
    rescue exactly the first and last covered texel; with it every texel it and the pinhole
    closing drew lies inside too, and outside every plane is zero — on the ball's face,
    whose rescue draws outside what the two passes covered, and on a face of colour and
    depth planes (the software method's layout)."""
    rel = hemisphere_face()
    fw = face_warp(rel, np.array(eye, float))
    assert fw is not None
    pw = offset_prewarper(rel.depth, rel.mask)
    plain = pw.run(fw, rel.join_threshold, rescue=False)
    assert plain.written is not None
    cov0 = plain.planes[0][..., 3] > 0.5  # (a copy: the next run reuses the planes)
    np.testing.assert_array_equal(plain.written, _covered_span(cov0))
    out = pw.run(fw, rel.join_threshold)
    cov = out.planes[0][..., 3] > 0.5
    assert (cov & ~cov0).sum() >= 200  # the rescue drew
    span = _covered_span(cov)
    assert out.written is not None
    first, end = out.written[:, 0], out.written[:, 1]
    has = span[:, 0] < span[:, 1]
    assert np.all(first[has] <= span[has, 0]) and np.all(end[has] >= span[has, 1])
    # Rescued texels outside the two passes' span, which only the widening holds.
    assert np.any((span[:, 0] < plain.written[:, 0]) | (span[:, 1] > plain.written[:, 1]))
    at = np.arange(cov.shape[1])[None, :]
    outside = (at < first[:, None]) | (at >= end[:, None])
    assert not np.any(out.planes[0][outside])
    relief = make_relief(bumpy_depth(33, 20))
    rgbd = np.concatenate([relief.color, relief.depth[:, :, None]], axis=2)
    soft = Prewarper(edge_padded(rgbd), 3, [[0, 1, 2, COVERAGE], [3]])
    w = soft.run(face_warp(relief, np.array(eye, float)), np.inf)
    assert w.written is not None
    np.testing.assert_array_equal(w.written, _covered_span(w.planes[0][..., 3] > 0.5))
    at = np.arange(w.planes[0].shape[1])[None, :]
    outside = (at < w.written[:, :1]) | (at >= w.written[:, 1:])
    assert all(not np.any(p[outside]) for p in w.planes)


_WARP_IN_A_FRESH_PROCESS = """
import sys
import numpy as np
sys.path.insert(0, "tests")
from relief_core.cpu_prewarp import COVERAGE, Prewarper
from relief_core.padded_samples import edge_padded
from relief_core.kernels_ref import two_pass_reference
from relief_core.prewarp import face_warp
from helpers import bumpy_depth, make_relief
rel = make_relief(bumpy_depth(37, 29))
fw = face_warp(rel, np.array([0.4, -2.5, 1.5]))
c = int(sys.argv[1])
rng = np.random.default_rng(c)
data = np.concatenate([rng.random((29, 37, c - 1)), rel.depth[:, :, None]], 2)
samples = edge_padded(data.astype(np.float32))
out = Prewarper(samples, c - 1, [list(range(c)) + [COVERAGE]]).run(fw, np.inf, order="rows")
ref = two_pass_reference(samples, c - 1, fw, np.inf, None, "rows")
print(float(np.abs(out.plane(0) - ref).max()))
"""


def test_cached_kernels_for_other_channel_counts_are_not_mixed_up() -> None:
    """Kernels loaded from numba's disk cache must be the ones for that channel count: a
    fresh process warps 4 channels, a second — sharing the cache the suite's processes use
    (the first compiles what it lacks into it) — 7, each checked against the numpy
    reference. (A cache of its own would compile both from nothing: a minute here.)"""
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    for c in (4, 7):
        r = subprocess.run(
            [sys.executable, "-c", _WARP_IN_A_FRESH_PROCESS, str(c)],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert r.returncode == 0, r.stderr[-2000:]
        assert float(r.stdout.strip().splitlines()[-1]) <= 1e-5, (c, r.stdout)
