"""The offset map at its limit: the links the warp records (one sheet or a fold), the
refinement along each pixel's ray, filtered reads and multisampling — each against the
float64 ray caster, analytic geometry or the polygon ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import BLACK, LIGHT, bumpy_depth, cam, dilate, draw, make_relief

from relief_core.reference import _bilinear_taps, raycast
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import Relief, Scene


def _checker(n: int, cells: int) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n] / n
    on = ((np.floor(x * cells) + np.floor(y * cells)) % 2).astype(np.float32)
    rgb = np.stack([0.1 + 0.8 * on, 0.2 + 0.6 * (1 - on), 0.3 + 0.2 * on], -1)
    return np.round(rgb * 255) / 255


def _raycast_color(relief, truth) -> np.ndarray:
    """The colour at each hit, bilinear between texel centres (docs/design.md), as 0..255."""
    s = np.where(truth.hit, truth.st[..., 0], 0.5)
    t = np.where(truth.hit, truth.st[..., 1], 0.5)
    _, _, taps = _bilinear_taps(relief.color.shape, s, t)
    c = sum(relief.color[yy, xx] * w[..., None] for yy, xx, w in taps)
    return np.round(np.clip(c, 0, 1) * 255)


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(float) - b) ** 2))
    return 10 * math.log10(255.0**2 / max(mse, 1e-12))


def _smooth_striped():
    n = 96
    y, x = np.mgrid[0:n, 0:n] / n
    depth = (0.5 + 0.3 * np.sin(x * 6.0 + 0.5) * np.cos(y * 5.0)).astype(np.float32)
    return make_relief(depth, color=_checker(n, 12), d=(0, 0, -0.25))


@pytest.mark.parametrize("eye", [(0.5, -2.4, 1.3), (1.6, -1.8, 0.9)])
def test_the_links_interpolate_compressed_surface_that_the_span_rule_reads_per_texel(
    gl_ctx, eye
) -> None:
    """A smooth height field under a high-contrast checker, seen obliquely: where the warp
    joined canvas neighbours their coordinates are interpolated however far apart they are
    — exact texture mapping of the compressed surface (measured 58.4 and 51.8 dB against
    the ray caster); telling folds by coordinate spacing read per texel there and blended,
    a box filter that staircases the checker's edges (36.3, 32.3 dB). Full maps, no
    mip-maps: the ray caster point-samples. Unrefined: refined, every pixel reads at its
    ray's own hit whichever rule (measured 63.0 and 60.6 dB)."""
    relief = _smooth_striped()
    camera = cam(eye, target=(0, 0, -0.1), w=320, h=240)
    truth = raycast(relief, camera)
    want = _raycast_color(relief, truth)
    psnr = {}
    for rule in (False, True, "refined"):
        kw = {"offset_refine": 4} if rule == "refined" else {"span_rule": rule, "offset_refine": 0}
        f = draw(gl_ctx, [relief], camera, mode="color", mipmaps=False, **kw)
        both = np.isfinite(f.eye_depth) & truth.hit
        psnr[rule] = _psnr(f.color[both], want[both])
    assert psnr[False] >= 45.0 > psnr[True], psnr
    assert psnr["refined"] >= 55.0, psnr


def _step_relief():
    """A raised box on a plane: depth 0.15 inside a square, 0.95 around it."""
    n = 64
    d = np.full((n, n), 0.95, np.float32)
    d[20:44, 20:44] = 0.15
    return make_relief(d, color=_checker(n, 8), d=(0, 0, -0.3))


def _contour_rows(depth: np.ndarray) -> np.ndarray:
    """Per column, the first row (from the top) with surface: the box's far top edge, or
    the plane's, against the background behind; −1 where none."""
    seen = np.isfinite(depth)
    return np.where(seen.any(axis=0), np.argmax(seen, axis=0), -1)


def test_refinement_puts_a_step_edge_where_the_surface_is(gl_ctx) -> None:
    """The box from the side and a little above: the contour of its top against the
    background — in the image, the row where each column's pixels start seeing surface —
    lies where the ray caster's does (within half a pixel: the same row) with the
    refinement; the warp alone places it to within about a texel."""
    relief = _step_relief()
    camera = cam((0.0, -2.6, 0.45), target=(0.0, 0.0, -0.15), w=256, h=192, fov=40.0)
    truth = raycast(relief, camera)
    want = _contour_rows(truth.eye_depth)
    cols = want >= 0
    assert cols.sum() > 60
    off = {}
    for steps in (0, 4):
        f = draw(gl_ctx, [relief], camera, mode="color", offset_refine=steps)
        got = _contour_rows(f.eye_depth)
        off[steps] = np.abs(got[cols] - want[cols])
    assert np.mean(off[4] == 0) >= 0.95 and off[4].max() <= 1, np.bincount(off[4])
    assert np.mean(off[0] != 0) >= 0.1, np.bincount(off[0])


@pytest.mark.parametrize("angle", [89.0, 89.9])
def test_refinement_fixes_the_depth_at_grazing_angles(gl_ctx, angle: float) -> None:
    """Seen 1° and 0.1° off its plane, one canvas texel of the pre-warp holds a long
    stretch of the surface: the warp's depth is off by 12 % and 66 % of the relief's depth
    (median, measured); refined along each pixel's ray it is under 1 % (measured: 0.0 %)."""
    relief = make_relief(bumpy_depth(32, 32), d=(0.0, 0.0, -0.1))
    a = math.radians(angle)
    camera = cam((0.0, -3.0 * math.sin(a), 3.0 * math.cos(a)), w=128, h=96)
    truth = raycast(relief, camera)
    err = {}
    for steps in (0, 4):
        f = draw(gl_ctx, [relief], camera, mode="color", offset_refine=steps)
        both = np.isfinite(f.eye_depth) & truth.hit
        assert both.sum() > 50
        err[steps] = float(np.median(np.abs(f.eye_depth[both] - truth.eye_depth[both]))) / 0.1
    assert err[4] <= 0.01 < 0.05 <= err[0], err


def test_mip_maps_give_a_minified_checker_its_mean(gl_ctx) -> None:
    """A flat checkerboard relief at about eight texels a pixel, seen straight on: with
    mip-maps each pixel is the checker's mean colour within 2/255; read from the full map it
    aliases — pixels of either colour."""
    n = 1024
    relief = make_relief(np.zeros((n, n), np.float32), color=_checker(n, n // 2))
    # 2 × 2 units at 1024² texels, 128² pixels across it: 8 texels a pixel.
    camera = cam((0.0, 0.0, 2.4), target=(0.0, 0.0, 0.0), w=128, h=128, fov=45.0)
    camera.up = np.array([0.0, 1.0, 0.0])
    mean = np.round(_checker(n, n // 2).reshape(-1, 3).mean(axis=0) * 255)
    for mipmaps in (True, False):
        f = draw(gl_ctx, [relief], camera, mode="color", mipmaps=mipmaps)
        inside = np.isfinite(f.eye_depth)
        inside[:4], inside[-4:], inside[:, :4], inside[:, -4:] = False, False, False, False
        dev = np.abs(f.color[inside].astype(float) - mean).max(axis=1)
        if mipmaps:
            assert inside.sum() > 10000 and dev.max() <= 2.0, dev.max()
        else:
            assert np.mean(dev > 20) > 0.2, np.mean(dev > 20)


def test_multisampling_smooths_polygon_edges_and_leaves_interiors(gl_ctx, tmp_path) -> None:
    """A flat quad seen at an angle: with 4 samples its edge pixels take intermediate values
    between the quad's colour and the background's, which one sample never gives; pixels
    well inside and well outside are the same; the depth output is one sample's exact depth."""
    relief = make_relief(np.zeros((8, 8), np.float32), color=np.full((8, 8, 3), 1.0))
    scene = Scene(reliefs=[relief])
    camera = cam((0.7, -2.2, 1.4), target=(0.1, 0.0, 0.0), w=160, h=120)
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    frames = {}
    try:
        for n in (1, 4):
            t = OffscreenTarget(gl_ctx, 160, 120, samples=n)
            frames[n] = render_frame(r, t, camera, LIGHT, RenderSettings(mode="color"), BLACK)
            t.release()
    finally:
        r.release()
    one, four = frames[1].color[..., 0].astype(int), frames[4].color[..., 0].astype(int)
    assert set(np.unique(one)) <= {0, 255}
    middle = (four > 10) & (four < 245)
    assert middle.sum() > 50

    edge = dilate(one == 255, 1) & dilate(one == 0, 1)
    assert np.all(edge[middle])  # only along the edge
    assert np.array_equal(one[~edge], four[~edge])  # interiors and background unchanged
    d1, d4 = frames[1].eye_depth, frames[4].eye_depth
    both = np.isfinite(d1) & np.isfinite(d4) & ~edge
    assert np.allclose(d1[both], d4[both], rtol=1e-6)


def _bumps() -> Relief:
    """Bumps over the whole quad, up to its edges (128²)."""
    n = 128
    yy, xx = np.mgrid[0:n, 0:n] / n
    return make_relief(
        (0.5 + 0.45 * np.sin(xx * 25.0) * np.cos(yy * 25.0)).astype(np.float32), thr=0.2
    )


def _coverage_against_raycast(ctx, relief: Relief, cameras) -> tuple[int, int, int]:
    """Over the views: the pixels the float64 ray caster hits that `offset` misses, those it
    draws where the ray caster hits nothing, and the ray caster's hits."""
    missed = extra = total = 0
    for camera in cameras:
        truth = raycast(relief, camera)
        got = np.isfinite(draw(ctx, [relief], camera, mode="color").eye_depth)
        missed += int((truth.hit & ~got).sum())
        extra += int((got & ~truth.hit).sum())
        total += int(truth.hit.sum())
    return missed, extra, total


def test_a_quads_silhouette_reaches_past_the_warps_coverage(gl_ctx) -> None:
    """Bumps seen from low and to the side: where a bump's far side turns away, its last
    samples land more than a canvas texel short of the silhouette its surface makes, so
    the pixels' rays are refined from a covered texel up to two texels out (covered_near).
    Against the float64 ray caster, the pixels missed over three views: from the four
    nearest canvas texels alone 0.34 % (measured), now 0.23 %; and no more drawn where the
    ray caster finds nothing than from the four (0.16 %)."""
    eyes = [(0.5, -1.6, 0.6), (0.5, -1.2, 0.35), (-0.8, -0.8, 0.5)]
    cameras = [cam(eye, w=160, h=120, fov=50.0) for eye in eyes]
    missed, extra, total = _coverage_against_raycast(gl_ctx, _bumps(), cameras)
    assert total > 30_000
    assert missed <= 0.0028 * total, (missed, total)
    assert extra <= 0.002 * total, (extra, total)


def test_a_quads_edge_seen_from_its_side_is_met_where_the_ray_comes_onto_it(gl_ctx) -> None:
    """Bumps up to the quad's edges, seen from outside a side, low: a pixel's ray comes onto
    the quad through its side (it has no side walls) and meets a bump near the edge. The
    refinement's steps span only the part of the ray over the quad (refine.glsl's on_quad);
    a coarse step from off the quad to under the surface had stepped over that crossing.
    Against the float64 ray caster over four such views: 747 of its 33.6 k pixels missed
    before, 280 now, and no more drawn where it finds nothing (54 both)."""
    views = [
        ((-2.2, 0.3, 0.25), (0.0, 0.0, -0.1)),
        ((-1.8, -1.2, 0.2), (0.0, 0.0, -0.1)),
        ((-2.5, 0.0, 0.12), (-0.5, 0.0, -0.1)),
        ((0.3, -2.4, 0.15), (0.0, -0.4, -0.1)),
    ]
    cameras = [cam(eye, target, w=200, h=150, fov=40.0) for eye, target in views]
    missed, extra, total = _coverage_against_raycast(gl_ctx, _bumps(), cameras)
    assert total > 30_000
    assert missed <= 0.012 * total, (missed, total)
    assert extra <= 60, extra
