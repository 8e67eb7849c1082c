"""Levels of detail (lod.py): a coarser level against the analytic surface, the level a
footprint needs against its arithmetic, and a far relief drawn from a coarse level against
the full-resolution one."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from helpers import cam, draw, make_relief
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.lod import coarser, level_for, levels


def _plane_depth(w: int, h: int) -> tuple[np.ndarray, Callable]:
    """A tilted plane sampled at the texel centres, and the plane itself in (s, t)."""

    def f(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        return 0.2 + 0.5 * s + 0.25 * t

    s = (np.arange(w) + 0.5) / w
    t = 1.0 - (np.arange(h) + 0.5) / h
    return f(s[None, :], t[:, None]).astype(np.float32), f


@pytest.mark.parametrize("rule", ["sheet", "bilinear"])
@pytest.mark.parametrize("size", [(64, 48), (33, 17)])
def test_a_coarser_plane_lies_on_the_plane(rule: str, size: tuple[int, int]) -> None:
    """Each coarse texel's depth is the plane's at the coarse texel's centre (the same quad,
    ⌈W/2⌉ × ⌈H/2⌉ texels), wherever its taps are interior."""
    w, h = size
    depth, plane = _plane_depth(w, h)
    r = coarser(make_relief(depth, thr=1.0), rule)
    h2, w2 = r.depth.shape
    assert (w2, h2) == ((w + 1) // 2, (h + 1) // 2)
    s = (np.arange(w2) + 0.5) / w2
    t = 1.0 - (np.arange(h2) + 0.5) / h2
    truth = plane(s[None, :], t[:, None])
    # (The outermost coarse centres of an odd size fall in the fine half-texel border, where
    # the surface is clamped, not extrapolated: compare inside.)
    inner = (slice(1, -1), slice(1, -1))
    np.testing.assert_allclose(r.depth[inner], truth[inner], atol=1e-5)


def test_a_coarse_texel_never_floats_between_two_sheets() -> None:
    """A step deeper than the joining threshold: every coarse depth of the "sheet" rule is
    one of the two sheets' (the bilinear rule's average across the step is what it avoids)."""
    depth = np.full((32, 32), 0.2, np.float32)
    depth[:, 15:] = 0.8  # the step falls between the taps of the coarse column 7
    relief = make_relief(depth, thr=0.1)
    sheet = coarser(relief, "sheet").depth
    assert np.all(np.isclose(sheet, 0.2) | np.isclose(sheet, 0.8))
    blended = coarser(relief, "bilinear").depth
    assert np.any(~(np.isclose(blended, 0.2) | np.isclose(blended, 0.8)))


def test_a_coarser_mask_holds_surface_where_all_four_of_its_texels_do() -> None:
    depth = np.full((16, 16), 0.5, np.float32)
    mask = np.zeros((16, 16), bool)
    mask[4:12, 2:9] = True
    relief = dataclasses.replace(make_relief(depth, thr=0.1), mask=mask)
    r = coarser(relief)
    # Coarse texel (i, j) spans fine texels 2i, 2i + 1 and 2j, 2j + 1: rows 4..11 are whole
    # blocks 2..5; columns 2..8 hold blocks 1..3 whole, and only half of block 4 (8, 9).
    want = np.zeros((8, 8), bool)
    want[2:6, 1:4] = True
    np.testing.assert_array_equal(r.mask, want)
    assert r.join_threshold == pytest.approx(0.15)  # lod.THRESHOLD_GROWTH


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 12).map(lambda k: 2 * k),  # (a pyramid's sides above its top are even)
    st.integers(2, 12).map(lambda k: 2 * k),
    st.integers(0, 2**32 - 1),
    st.floats(0.2, 0.8),
)
def test_a_coarser_surface_never_reaches_past_the_finer_ones(w, h, seed, fill) -> None:
    """Wherever a coarse texel holds surface, so does every fine texel it spans: a surface's
    edge at a coarser level errs inward, where the contour rays find it in the full
    resolution (a pixel whose canvas texels are all covered casts none)."""
    rng = np.random.default_rng(seed)
    mask = rng.random((h, w)) < fill
    relief = dataclasses.replace(make_relief(np.full((h, w), 0.5, np.float32), thr=0.1), mask=mask)
    coarse = coarser(relief).mask
    assert coarse is not None
    for i, j in zip(*np.nonzero(coarse), strict=True):
        assert mask[2 * i : 2 * i + 2, 2 * j : 2 * j + 2].all(), (i, j)


@pytest.mark.parametrize(
    "texels,pixels,top,density,want",
    [
        (1000.0, 1000.0, 5, 1.0, 0),  # one a pixel already
        (4000.0, 1000.0, 5, 1.0, 1),  # a quarter keeps one a pixel
        (15999.0, 1000.0, 5, 1.0, 1),  # just short of level 2's
        (16000.0, 1000.0, 5, 1.0, 2),
        (16000.0, 1000.0, 5, 4.0, 1),  # keep four a pixel
        (1e9, 1.0, 3, 1.0, 3),  # at most the pyramid's top
        (1000.0, 0.0, 5, 1.0, 0),  # off screen or reaching the eye: full resolution
    ],
)
def test_the_level_keeps_the_density_asked_for(texels, pixels, top, density, want) -> None:
    assert level_for(texels, pixels, top, density) == want


def test_the_pyramid_stops_at_eight_texels() -> None:
    assert levels(make_relief(np.zeros((256, 64), np.float32))) == 3  # 64 → 32 → 16 → 8
    assert levels(make_relief(np.zeros((8, 8), np.float32))) == 0


def test_a_far_relief_from_a_coarse_level_draws_the_same_surface(gl_ctx) -> None:
    """A smooth relief seen from far away: pre-warped from a coarser level (lod on), it warps
    a fraction of the texels, and its coverage and depth match the full-resolution warp's,
    which test_render holds to the analytic surface."""
    n = 256
    yy, xx = np.mgrid[0:n, 0:n] / n
    depth = (0.5 + 0.25 * np.sin(6.0 * xx) * np.cos(5.0 * yy)).astype(np.float32)
    relief = make_relief(depth, thr=0.05)
    camera = cam((0.6, -2.0, 9.0), w=96, h=96, fov=20.0)
    full = draw(gl_ctx, [relief], camera, lod=False)
    coarse = draw(gl_ctx, [relief], camera, lod=True, lod_texels_per_pixel=1.0)
    assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 3.5
    got_f, got_c = np.isfinite(full.eye_depth), np.isfinite(coarse.eye_depth)
    assert got_f.sum() > 2000
    assert (got_f != got_c).sum() <= 0.02 * got_f.sum()
    both = got_f & got_c
    rel = np.abs(full.eye_depth[both] - coarse.eye_depth[both]) / full.eye_depth[both]
    assert np.percentile(rel, 99) < 2e-3


# Turns of an object's starting view about its up axis (the figure repeats every 90°).
_TURNS = (0.0, 20.0, 45.0, 70.0)


def _bundled_far(
    ctx, name: str, size: tuple[int, int], distance: float, density: float, turn: float = 0.0
):
    """The bundled object ``name`` from ``distance`` times its starting distance, turned
    ``turn`` degrees about its up axis (z): its mesh, its full-resolution warp and its warp
    with levels of detail at ``density``."""
    from relief_core.camera import default_camera_spec, default_light, make_camera
    from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
    from relief_core.scene import CameraSpec
    from relief_core.scene_file import load_scene
    from relief_core.tools import paths

    scene = load_scene(paths.OBJECTS[name])
    home = default_camera_spec(scene)
    a = np.radians(turn)
    turned = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1]])
    eye = home.target + turned @ (home.eye - home.target) * distance
    camera = make_camera(CameraSpec(eye, home.target, home.up, home.fov), *size)
    r = Renderer(ctx)
    r.set_scene(scene)
    target = OffscreenTarget(ctx, *size)
    try:

        def frame(method: str, **kw: object):
            s = RenderSettings(mode="color", method=method, **kw)
            return render_frame(r, target, camera, default_light(scene), s, scene.background)

        mesh, full = frame("mesh"), frame("offset")
        return mesh, full, frame("offset", lod=True, lod_texels_per_pixel=density)
    finally:
        target.release()
        r.release()


def test_an_objects_faces_and_layers_are_coarsened_together(gl_ctx) -> None:
    """The bundled figure at eight times its distance, with levels of detail (a quarter of
    the texels warped): its faces and layers are pre-warped from one level, so where they
    meet their surfaces still close. Against the mesh, over four turns of the view (the
    figure repeats every 90°), its silhouette stays within a quarter of a percent of the
    full resolution's (0.28 against 0.19 %) and its colour, pooled, within 3 dB (2.5). Each
    face at the level its own canvas needs (as before 2026-12-24), the cracks between them
    took the first view to 1.48 % of the silhouette and 25.6 dB (the full resolution's 0.42
    % and 29.8 then); with coarse surfaces reaching a fine texel past their ends (before
    2026-12-25) the colour was 5.6 dB below."""
    from relief_core.metrics import compare

    full_err, level_err, full_px, level_px, full_sil, level_sil = 0.0, 0.0, 0, 0, [], []
    for turn in _TURNS:
        mesh, full, coarse = _bundled_far(gl_ctx, "figure", (1280, 720), 8.0, 4.0, turn)
        assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 3
        at_full = compare(full.color, full.eye_depth, mesh.color, mesh.eye_depth)
        at_level = compare(coarse.color, coarse.eye_depth, mesh.color, mesh.eye_depth)
        full_err += at_full.color_rmse**2 * at_full.pixels
        level_err += at_level.color_rmse**2 * at_level.pixels
        full_px += at_full.pixels
        level_px += at_level.pixels
        full_sil.append(at_full.silhouette)
        level_sil.append(at_level.silhouette)
    assert np.mean(level_sil) <= np.mean(full_sil) + 0.0025
    # (PSNR over the four views pooled: the ratio of their mean squared errors, in dB.)
    assert 10.0 * np.log10((level_err / level_px) / (full_err / full_px)) <= 3.0


def test_a_coarse_level_draws_the_figure_no_wider_than_the_full_resolution(gl_ctx) -> None:
    """The bundled figure at twice its distance from level 1 (a quarter of the texels): it
    draws hardly a pixel more beyond the mesh's silhouette than the full resolution does (6
    there, 7 here), and its colour stays within 2 dB of it. With each coarse texel holding
    surface where its nearest fine one did, the surfaces reached up to a fine texel past
    their ends with no contour ray cast there: 25 pixels beyond, 3.9 dB below."""
    from relief_core.metrics import compare

    mesh, full, coarse = _bundled_far(gl_ctx, "figure", (1280, 720), 2.0, 0.25)
    assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 3
    truth = np.isfinite(mesh.eye_depth)
    beyond_full = (np.isfinite(full.eye_depth) & ~truth).sum()
    beyond_coarse = (np.isfinite(coarse.eye_depth) & ~truth).sum()
    assert beyond_coarse <= beyond_full + 4
    at_full = compare(full.color, full.eye_depth, mesh.color, mesh.eye_depth)
    at_level = compare(coarse.color, coarse.eye_depth, mesh.color, mesh.eye_depth)
    assert at_level.silhouette <= at_full.silhouette + 0.0006
    assert at_level.psnr >= at_full.psnr - 2.5


def test_the_command_line_asks_for_a_level_of_detail_density() -> None:
    from viewer.cli.main import build_parser
    from viewer.cli.option_groups import shading_settings

    render = ["render", "s.toml", "--out", "x.png"]
    plain = shading_settings(build_parser().parse_args(render))
    dense = shading_settings(build_parser().parse_args([*render, "--lod-texels-per-pixel", "0.5"]))
    assert "lod" not in plain and "lod_texels_per_pixel" not in plain
    assert dense["lod"] is True and dense["lod_texels_per_pixel"] == 0.5


def test_a_big_relief_from_a_coarse_level_beats_its_resized_images() -> None:
    """`relief bench lod`'s big relief, at 512² in a small view: from the level that warps as
    many texels as its images resized to 64², it is drawn closer to its own mesh than they
    are — the offset map reads the full maps, and the refinement the full height field."""
    from relief_core.tools.lod_bench import bench_big

    rows, _ = bench_big(1, (320, 180), side=512, resamples=(64,))
    by = {r.relief: r for r in rows}
    small, coarse = by["64²"], by["512², --lod 0.25"]
    assert coarse.canvas_texels == small.canvas_texels < by["512²"].canvas_texels / 16
    assert coarse.psnr_mesh >= small.psnr_mesh + 1.0
    assert coarse.silhouette_mesh <= small.silhouette_mesh


def test_a_coarse_levels_contours_reach_as_far_as_its_samples_are_spaced(gl_ctx) -> None:
    """The bundled blob small on screen, from a coarser level: its contour pixels search
    the full-resolution depth for their sheet within four of the coarse level's texels
    (sheet_refine.glsl's u_reach). Within four of the full resolution's, a ring of its
    silhouette was lost: 34 of its 6 k pixels here, against the mesh."""
    mesh, full, coarse = _bundled_far(gl_ctx, "blob", (320, 180), 1.0, 0.25)
    assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 3
    truth, got = np.isfinite(mesh.eye_depth), np.isfinite(coarse.eye_depth)
    assert (truth & ~got).sum() <= 0.002 * truth.sum()


def test_a_coarse_levels_contour_walk_is_as_long_as_its_reach(gl_ctx) -> None:
    """The bundled blob small on screen from level 2 (a sixteenth of the texels): its contour
    rays search a reach four times the full resolution's, and each window's walk may cross
    four times as many squares (sheet_refine.glsl's u_max_pieces). With the full
    resolution's 64, the walk stopped short of the crossing and a ring of the silhouette was
    lost: 150 of its 5.8 k pixels here, against the mesh (the full resolution: none)."""
    mesh, full, coarse = _bundled_far(gl_ctx, "blob", (640, 360), 2.0, 0.25, 30.0)
    assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 12
    truth, got = np.isfinite(mesh.eye_depth), np.isfinite(coarse.eye_depth)
    assert (truth & ~got).sum() <= 0.002 * truth.sum()


def test_a_coarse_levels_sheets_keep_their_brims_at_steps(gl_ctx) -> None:
    """The bundled figure at four times its distance from level 1, over four turns: where a
    nearer sheet ends at a step its offset map gets its brim (step_brims.py) as at the full
    resolution, so it shows the surface behind (over two texels deeper than the mesh's)
    hardly more often than the full resolution does: 48 pixels there, 64 here; without the
    brims at coarser levels (before 2026-12-25), 81."""
    from relief_core.scene_file import load_scene
    from relief_core.tools import paths
    from relief_core.tools.viewsphere import scene_texel

    texel = scene_texel(load_scene(paths.OBJECTS["figure"]))
    behind = {"full": 0, "level": 0}
    for turn in _TURNS:
        mesh, full, coarse = _bundled_far(gl_ctx, "figure", (1280, 720), 4.0, 1.0, turn)
        assert coarse.stats.canvas_texels <= full.stats.canvas_texels / 3
        for key, f in (("full", full), ("level", coarse)):
            both = np.isfinite(f.eye_depth) & np.isfinite(mesh.eye_depth)
            deeper = np.zeros_like(f.eye_depth)
            np.subtract(f.eye_depth, mesh.eye_depth, out=deeper, where=both)
            behind[key] += int((deeper > 2.0 * texel).sum())
    assert behind["level"] <= behind["full"] + 20
