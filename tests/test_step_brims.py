"""A sheet's half-texel brim at a step (step_brims.py): the kernel against its numpy
reference on real canvases, and the figure's pictures against its mesh."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relief_core.edge_reach import FAR
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import Light
from relief_core.scene_file import load_scene
from relief_core.step_brims import LONE_COVERAGE, BrimWriter, brims_ref, source_table
from relief_core.tools import paths
from relief_core.tools.viewsphere import Direction, scene_texel, speckles, sphere_camera

LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))
DIAGONAL = math.degrees(math.atan(1 / math.sqrt(2)))  # 35.26°: the view sphere's cube corners


def _camera(scene, azimuth: float, elevation: float):
    e, a = math.radians(elevation), math.radians(azimuth)
    v = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    return sphere_camera(scene, Direction(v, azimuth, elevation), (256, 256))


@pytest.fixture(scope="module")
def figure():
    return load_scene(paths.OBJECTS["figure"])


def test_the_kernel_writes_what_the_reference_does(gl_ctx, figure, monkeypatch) -> None:
    """Every offset map the figure's faces get from 35° above, with the brims written by the
    numba kernel and by the numpy reference (float64, texel by texel): the same texels, the
    same links dropped, the same points — the kernel looking only within each line's
    covered texels as the warp reported them, the reference at every texel."""
    seen = []
    kernel = BrimWriter.__call__

    def both(self, plane, src, thr, written):
        ref = plane.copy()
        n_ref = brims_ref(ref, src.table, thr)  # (every texel: none of the warp's extents)
        n = kernel(self, plane, src, thr, written)
        seen.append((n, n_ref, plane.copy(), ref))
        return n

    monkeypatch.setattr(BrimWriter, "__call__", both)
    r = Renderer(gl_ctx)
    r.set_scene(figure)
    t = OffscreenTarget(gl_ctx, 256, 256)
    try:
        for az in (45.0, 160.0):
            render_frame(r, t, _camera(figure, az, DIAGONAL), LIGHT, RenderSettings(), np.zeros(3))
    finally:
        t.release()
        r.release()
    assert len(seen) >= 6
    assert sum(n for n, *_ in seen) >= 50  # the case writes brims
    for n, n_ref, got, ref in seen:
        assert n == n_ref
        assert np.array_equal(got[..., 3], ref[..., 3])
        assert np.abs(got[..., :3] - ref[..., :3]).max() <= 1e-6
        assert (got[..., 3] == LONE_COVERAGE).sum() >= n


def _against_mesh(ctx, scene, views, brims: bool) -> dict[str, int]:
    """Over the views: lone pixels, pixels drawn behind the mesh's surface (by over two
    texels) and in front of it, and the mesh's pixels left empty."""
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, 256, 256)
    texel = scene_texel(scene)
    got = dict(lone=0, behind=0, front=0, missing=0)
    try:
        for az, el in views:
            cam = _camera(scene, az, el)
            s = RenderSettings(mode="color", method="offset", step_brims=brims)
            o = render_frame(r, t, cam, LIGHT, s, np.zeros(3))
            m = render_frame(
                r, t, cam, LIGHT, RenderSettings(mode="color", method="mesh"), np.zeros(3)
            )
            drawn, truth = np.isfinite(o.eye_depth), np.isfinite(m.eye_depth)
            both = drawn & truth
            got["lone"] += int(speckles(o.color, m.color, both).sum())
            with np.errstate(invalid="ignore"):
                gap = np.where(both, o.eye_depth - m.eye_depth, 0.0)
            got["behind"] += int((gap > 2 * texel).sum())
            got["front"] += int((gap < -2 * texel).sum())
            got["missing"] += int((truth & ~drawn).sum())
    finally:
        t.release()
        r.release()
    return got


def _sheet_ending_in_empty_canvas(end: float):
    """A flat sheet of 4 source columns (8×8 texels, the rest empty) whose last column's
    end along +x is ``end`` texels from its centre, warped onto a canvas of half-texel
    steps: its last sample (source column 3) at canvas position 6, nothing past it."""
    h = w = 8
    depth = np.full((h, w), 0.5, np.float32)
    mask = np.zeros((h, w), bool)
    mask[:, :4] = True
    reach = np.full((h, w, 4), FAR, np.float32)
    reach[:, 3, 0] = end
    lines, length = h, 12
    plane = np.zeros((lines, length, 4), np.float32)
    for y in range(lines):
        for x in range(7):
            along, across = x < 6, y < lines - 1
            plane[y, x] = (
                (0.5 * x + 0.5) / w,
                (y + 0.5) / h,
                0.5,
                0.5 + (1 + along + 2 * across) / 8,
            )
    written = np.tile(np.array([[0, 7]], np.int64), (lines, 1))
    return plane, source_table(depth, mask, reach), written


@pytest.mark.parametrize(("end", "brim"), [(0.8, True), (0.4, False), (FAR, False)])
def test_an_empty_canvas_texel_past_a_sheets_last_sample_takes_its_end(end, brim) -> None:
    """The canvas texel past the sheet's last sample shows source column 3.5: past the
    half-texel line, so the texel it is nearest (column 4) is empty and the point is the
    last column's. Where that column's known end reaches 0.5 texels, the empty texel takes
    the point (joined to nothing, and the line's covered texels widened to hold it); where
    the end is short of it or unknown, it stays empty — in the kernel and the reference."""
    plane, src, written = _sheet_ending_in_empty_canvas(end)
    ref = plane.copy()
    n_ref = brims_ref(ref, src.table, 0.01)
    n = BrimWriter()(plane, src, 0.01, written)
    assert n == n_ref == (plane.shape[0] if brim else 0)
    assert np.array_equal(plane, ref)
    if brim:
        assert np.all(plane[:, 7, 3] == LONE_COVERAGE)
        assert np.allclose(plane[:, 7, 0] * 8 - 0.5, 3.5) and np.allclose(plane[:, 7, 2], 0.5)
        assert np.all(np.isin(plane[:, 6, 3], (0.625, 0.875)))  # (not linked along to it)
        assert np.all(written == [0, 8])
    assert np.all(plane[:, 8:, 3] == 0)


def test_a_sheets_end_at_a_step_is_not_dotted_with_what_is_behind(gl_ctx, figure) -> None:
    """The figure from the view sphere's four corners above (35°): along the ring's outer
    edge, where its wall ends under the body behind, the canvas texels past the wall's last
    sample held the body and drew it — dots of brown on the grey ring, eight or nine a view,
    on every other pixel row. Measured: lone pixels 35 without the brims, 5 with; pixels
    behind the mesh's surface 55 → 9; in front 67 both. With the brim that a contour ray
    meets from outside found by bisection (sheet_refine.glsl's entry_brim), which closes
    some of them without the brims too: lone 16 → 0, behind 40 → 8, in front 60 both."""
    views = [(az, DIAGONAL) for az in (45.0, 135.0, 225.0, 315.0)]
    now = _against_mesh(gl_ctx, figure, views, True)
    before = _against_mesh(gl_ctx, figure, views, False)
    assert before["lone"] >= 12, (now, before)  # the case shows the defect without the brims
    assert now["lone"] <= 0.3 * before["lone"], (now, before)
    assert now["behind"] <= 0.3 * before["behind"], (now, before)
    assert now["front"] <= before["front"] + 4, (now, before)
    assert now["missing"] <= before["missing"], (now, before)


def test_a_round_end_keeps_its_silhouette(gl_ctx, figure) -> None:
    """Straight above, the rods' sides are round: their last texel is not flat across them,
    its end unknown, and the half-texel rule would stand in front of the true silhouette. A
    brim is written only where the end is known, so the rods are not drawn a pixel wider
    (measured: 22 pixels in front of the mesh's surface, 20 without the brims; with a brim
    at every end, 136 pixels at a wrong depth straight above against 48)."""
    views = [(0.0, 90.0), (0.0, 70.0)]
    now = _against_mesh(gl_ctx, figure, views, True)
    before = _against_mesh(gl_ctx, figure, views, False)
    assert now["front"] <= before["front"] + 6, (now, before)
    assert now["missing"] <= before["missing"], (now, before)


def test_a_folded_sheet_is_not_extended(gl_ctx, figure) -> None:
    """From below (35°), the body's surface folds out of sight over the base: in its source
    it goes on, in the canvas its image ends. A point extrapolated past that end is not on
    it, and taken as a brim it hid the base's sample that the pixel's ray needed there: a
    dotted crack along the body over the base, 4 pixels a view. Measured now: no pixel of
    the mesh's left empty that was drawn without the brims, over the four corners below."""
    views = [(az, -DIAGONAL) for az in (45.0, 135.0, 225.0, 315.0)]
    now = _against_mesh(gl_ctx, figure, views, True)
    before = _against_mesh(gl_ctx, figure, views, False)
    assert now["missing"] <= before["missing"], (now, before)
    assert now["behind"] <= before["behind"], (now, before)


def test_the_command_line_turns_them_off() -> None:
    """``--no-step-brims`` (for comparison) reaches the settings; they are on by default."""
    from viewer.cli.main import build_parser
    from viewer.cli.option_groups import shading_settings

    parse = build_parser().parse_args
    assert shading_settings(parse(["render", "s.toml", "--out", "x.png"])).get("step_brims", True)
    args = parse(["render", "s.toml", "--out", "x.png", "--no-step-brims"])
    assert shading_settings(args)["step_brims"] is False
    assert RenderSettings().step_brims


def test_faces_meeting_at_a_sharp_edge_close_it(gl_ctx, figure) -> None:
    """At eye level the figure's ring shows its top as a sliver: the top face's sheet ends
    at the ring's outer edge, the side face's wall at its top edge, both where the box's
    other faces put them — and a pixel's ray passing just over the corner went between
    them to the body behind, a line of brown dots along the ring's top. Its ray meets the
    wall's depth over the empty square beyond the wall's last texel, within the wall's end:
    a brim met from outside (sheet_refine.glsl). Measured over eight eye-level azimuths:
    lone pixels 23 before, 11 now; pixels behind the mesh's surface 104 → 86; in front 130
    → 138 (the wall's top drawn over the ring's top a pixel high, where the ring's edge is
    rounded: its end is read a texel under the surface)."""
    views = [(az, 0.0) for az in (30.0, 45.0, 135.0, 150.0, 210.0, 225.0, 315.0, 330.0)]
    got = _against_mesh(gl_ctx, figure, views, True)
    assert got["lone"] <= 15, got
    assert got["behind"] <= 95, got
    assert got["front"] <= 145, got
