"""The hard cases, each through every relief method: no crash, no NaN or inf in the offset
maps, the depth or the image, and — where a float64 ray caster gives the truth — a bounded
error against it."""

from __future__ import annotations

import math
import resource
import subprocess
import sys

import numpy as np
import pytest
from helpers import EYES, bumpy_depth, cam, interior, make_relief, render_checked
from helpers import prewarp_alone as warp

from relief_core.camera import Camera
from relief_core.cpu_prewarp import COVERAGE, Prewarper
from relief_core.kernels_ref import two_pass_reference
from relief_core.padded_samples import offset_samples
from relief_core.prewarp import face_warp
from relief_core.reference import raycast
from relief_core.scene import Relief
from relief_core.warp_plan import plan_warp

METHODS = ["offset", "software", "relief-mapping", "pom"]


def agrees_with_raycast(frame, relief: Relief, camera: Camera, coverage: float, depth: float):
    truth = raycast(relief, camera)
    got, want = np.isfinite(frame.eye_depth), np.isfinite(truth.eye_depth)
    away = interior(got, 2) | interior(~got, 2)
    if away.any():
        assert np.mean((got == want)[away]) >= coverage
    # And surface where the truth has it, away from its edges: a blank frame fails here
    # however little of the view the surface covers.
    inside = interior(want, 2)
    if inside.sum() > 10:
        assert got[inside].mean() >= coverage, got[inside].mean()
    both = got & want
    if both.sum() > 20:
        err = np.abs(frame.eye_depth[both] - truth.eye_depth[both])
        # A fraction of the relief's depth, but never below float32's own resolution.
        floor = 2e-6 * float(np.linalg.norm(camera.eye - relief.origin))
        assert np.median(err) <= max(depth * np.linalg.norm(relief.depth_axis), floor)


def _eye_over_texel(relief: Relief, x: float, y: float, height: float) -> np.ndarray:
    """An eye whose epipole is at texel coordinates (x, y): straight above it, since the
    depth axis is the plane's normal here."""
    w, h = relief.size
    s, t = (x + 0.5) / w, 1.0 - (y + 0.5) / h
    return relief.origin + s * relief.u_axis + t * relief.v_axis + np.array([0.0, 0.0, height])


# --- the eye and the plane --------------------------------------------------------------------


# A known defect, which these tests hold to: from an eye a hair above the capture plane and
# beside the quad, the ray caster sees the bumps' walls through the slab's open side, but
# every method draws on the capture plane, which that eye sees edge-on — the pre-warp
# collapses every sample into the texel under the eye (k3 ≈ 1/height), the peers' quad
# covers no pixel — and the frame is blank. Warping onto the slab's side instead (as an
# object's faces go onto a neighbour's plane) fills it, but at the wrong depth for a quad
# that joins every neighbour (median 0.15 of its depth range, at 89.9° 3×): not yet.
EDGE_ON_BESIDE = "every method draws on the capture plane, edge-on from beside: a blank frame"


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "where",
    [
        "on the plane",
        pytest.param(
            "1e-9 above, beside", marks=pytest.mark.xfail(strict=True, reason=EDGE_ON_BESIDE)
        ),
        "behind",
    ],
)
def test_eye_on_near_or_behind_the_capture_plane(gl_ctx, method, where) -> None:
    relief = make_relief(bumpy_depth(24, 24))
    eye = {"on the plane": (3.0, 0.2, 0.0), "1e-9 above, beside": (3.0, 0.2, 1e-9)}.get(
        where, (0.3, 0.2, -1.5)
    )
    camera = cam(eye, target=(0.0, 0.0, 0.0), w=96, h=72)
    frame = render_checked(gl_ctx, [relief], camera, method=method)
    if where != "1e-9 above, beside":
        assert not np.isfinite(frame.eye_depth).any()  # culled: nothing from behind
        assert (frame.color == 0).all()
    else:
        # A hair above the plane the surface is all but edge-on, yet there: the walls of the
        # bumps facing the eye, where the ray caster finds them.
        assert np.isfinite(raycast(relief, camera).eye_depth).sum() > 20
        agrees_with_raycast(frame, relief, camera, coverage=0.9, depth=0.75)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("angle", [89.0, 89.9])
def test_grazing_views(gl_ctx, method, angle) -> None:
    """Seen 1° and 0.1° off the plane the quad is a sliver a few pixels high, and along a
    view ray one pixel spans ~60× (~600×) its width in depth: the bounds are loose there
    and tight on what must hold — no NaN, and the sliver where the truth has it."""
    relief = make_relief(bumpy_depth(32, 32), d=(0.0, 0.0, -0.1))
    a = math.radians(angle)
    eye = np.array([0.0, -3.0 * math.sin(a), 3.0 * math.cos(a)])
    camera = cam(eye, target=(0.0, 0.0, 0.0), w=128, h=96)
    frame = render_checked(gl_ctx, [relief], camera, method=method)
    agrees_with_raycast(frame, relief, camera, coverage=0.9, depth=0.75)


SIN89, COS89 = math.sin(math.radians(89.0)), math.cos(math.radians(89.0))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "view",
    [
        ("grazing", (0.0, -3.0 * SIN89, 3.0 * COS89), (0.0, 0.0, 0.0)),
        ("from above, the epipole inside", (0.1, -0.2, 1.0), (0.1, -0.19, 0.0)),
        pytest.param(
            ("the eye almost on the plane, beside", (3.0, 0.5, 1e-7), (0.0, 0.0, 0.0)),
            marks=pytest.mark.xfail(strict=True, reason=EDGE_ON_BESIDE),
        ),
    ],
)  # fmt: skip
def test_hard_views_against_the_ray_caster(gl_ctx, method, view) -> None:
    """Each hard view shows the surface where the float64 ray caster finds it, at its
    depth — not merely a frame without NaN."""
    relief = make_relief(bumpy_depth(40, 30))
    _, eye, target = view
    camera = cam(eye, target, w=128, h=96)
    frame = render_checked(gl_ctx, [relief], camera, method=method)
    assert np.isfinite(raycast(relief, camera).eye_depth).sum() > 20  # (something to see)
    agrees_with_raycast(frame, relief, camera, coverage=0.9, depth=0.1)


# --- the epipole ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "where",
    [
        ("texel centre", 11.0, 7.0),
        ("on a row", -9.0, 7.0),
        ("on a column", 11.0, 40.0),
        ("at a corner", -0.5, -0.5),
        ("corner texel", 0.0, 31.0),
    ],
)
def test_epipole_on_texel_centres_rows_columns_and_corners(gl_ctx, method, where) -> None:
    relief = make_relief(bumpy_depth(32, 32), d=(0.0, 0.0, -0.3))
    _, x, y = where
    eye = _eye_over_texel(relief, x, y, 1.4)
    fw = face_warp(relief, eye)
    assert fw is not None
    ex, ey = fw.epipole
    assert abs(ex - x) < 1e-9 and abs(ey - y) < 1e-9
    camera = cam(eye, target=(0.05, -0.02, -0.3), w=128, h=96, fov=100.0)
    frame = render_checked(gl_ctx, [relief], camera, method=method)
    agrees_with_raycast(frame, relief, camera, coverage=0.97, depth=0.01)


def test_denominator_approaching_zero_from_above_and_below() -> None:
    """Seen from behind (k3 < 0; the renderer culls this, the kernel must still cope),
    1 + k3·d reaches 0⁺ at the deepest texels and goes below 0 beyond: no NaN, no inf, and a
    bounded canvas."""
    relief = make_relief(np.linspace(0.0, 1.0, 32 * 32).reshape(32, 32))
    for k3_target in (-1.0 + 1e-7, -1.0, -1.5):
        # Eye behind the plane at height h: k3 = f_n / c_n with f_n = −0.3, c_n = h.
        eye = np.array([0.2, 0.1, 0.3 / k3_target])
        fw = face_warp(relief, eye, cull=False)
        assert fw is not None and abs(fw.k3 - k3_target) < 1e-9
        assert fw.canvas.width * fw.canvas.height <= 4 * 32 * 32 * 64
        out = Prewarper(offset_samples(relief.depth), 2, [[0, 1, 2, COVERAGE]]).run(fw, np.inf)
        assert np.isfinite(out.plane(0)).all()


# --- depth and size extremes ------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scale", [0.0, 1e6])
def test_depth_scale_zero_and_huge(gl_ctx, method, scale) -> None:
    relief = make_relief(bumpy_depth(24, 24))
    camera = cam((0.4, -2.2, 1.6), w=96, h=72)
    frame = render_checked(gl_ctx, [relief], camera, method=method, depth_scale=scale)
    scaled = make_relief(relief.depth, d=tuple(relief.depth_axis * max(scale, 1e-9)))
    agrees_with_raycast(frame, scaled, camera, coverage=0.99, depth=0.01)
    if scale == 0.0:  # flat: exactly the quad, at the plane's depth
        assert np.isfinite(frame.eye_depth).mean() > 0.2


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1)])
def test_one_texel_and_one_line_textures(gl_ctx, method, shape) -> None:
    relief = make_relief(np.full(shape, 0.4), color=np.full((*shape, 3), 0.6))
    camera = cam((0.3, -1.8, 1.7), w=96, h=72)
    frame = render_checked(gl_ctx, [relief], camera, method=method, mode="color")
    agrees_with_raycast(frame, relief, camera, coverage=0.99, depth=0.01)
    # The whole quad at that depth, in that colour.
    covered = np.isfinite(frame.eye_depth)
    assert covered.mean() > 0.2
    assert np.abs(frame.color[covered].astype(int) - round(0.6 * 255)).max() <= 1


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("kind", ["constant", "single spike"])
def test_constant_and_single_spike_depth(gl_ctx, method, kind) -> None:
    # (The floor at 0.9, not 1: the ray caster clips rays to the slab, so a surface lying on
    # its bottom face would be a tie it cannot see.)
    depth = np.full((33, 33), 0.5 if kind == "constant" else 0.9)
    if kind == "single spike":
        depth[16, 16] = 0.0  # one texel reaching the capture plane: a thin pyramid
    relief = make_relief(depth, d=(0.0, 0.0, -0.4))
    camera = cam((0.5, -1.9, 1.2), target=(0.0, 0.0, -0.2), w=128, h=96)
    frame = render_checked(gl_ctx, [relief], camera, method=method)
    agrees_with_raycast(frame, relief, camera, coverage=0.98, depth=0.01)


@pytest.mark.parametrize("method", METHODS)
def test_a_scene_a_million_units_from_the_origin(gl_ctx, method) -> None:
    """Float32 on the GPU, float64 where it matters (every face relative to its origin, the
    eye relative to itself): the depth error against the float64 ray caster stays that of a
    scene at the origin."""
    far = np.array([1e6, -2e6, 5e5])
    errors = []
    for shift in (np.zeros(3), far):
        relief = make_relief(bumpy_depth(32, 32), origin=tuple(np.array([-1.0, -1.0, 0.0]) + shift))
        camera = cam(tuple(np.array([0.4, -2.2, 1.6]) + shift), target=tuple(shift), w=128, h=96)
        frame = render_checked(gl_ctx, [relief], camera, method=method)
        truth = raycast(relief, camera)
        both = np.isfinite(frame.eye_depth) & np.isfinite(truth.eye_depth)
        errors.append(float(np.median(np.abs(frame.eye_depth[both] - truth.eye_depth[both]))))
    assert errors[1] <= max(2.0 * errors[0], 1e-4), errors


def test_a_4096_texture_is_bounded_in_memory() -> None:
    """A 4096² face pre-warps within a stated memory bound: the padded samples (4098² × 3
    floats, 201 MB), the intermediate image and the offset map (each about one canvas of
    4–5 floats per texel) — measured in a fresh process, peak resident under 1.5 GB."""
    code = (
        "import numpy as np, resource\n"
        "from relief_core.tools.bench import synthetic_face, BENCH_EYE\n"
        "from relief_core.prewarp import face_warp\n"
        "from relief_core.cpu_prewarp import Prewarper, COVERAGE\n"
        "from relief_core.padded_samples import offset_samples\n"
        "r = synthetic_face(4096)\n"
        "fw = face_warp(r, BENCH_EYE)\n"
        "pw = Prewarper(offset_samples(r.depth), 2, [[0, 1, 2, COVERAGE]])\n"
        "out = pw.run(fw, np.inf).plane(0)\n"
        "assert np.isfinite(out).all() and out[:, :, 3].mean() > 0.5\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, out.shape)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    peak_kib = int(r.stdout.split()[0])
    assert peak_kib < 1.5 * 1024 * 1024, f"peak resident {peak_kib / 1024:.0f} MiB"
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss > 0  # (Linux reports KiB)


# --- the kernel alone: the offset map itself ---------------------------------------------------


def _sane(out: np.ndarray) -> None:
    assert np.isfinite(out).all()
    cov = out[:, :, 3]
    assert set(np.unique(cov)) <= {0.0, 0.625, 0.75, 0.875, 1.0}  # (uncovered, or the links)
    u, v = out[:, :, 0][cov > 0], out[:, :, 1][cov > 0]
    assert (
        (u >= -1e-6).all()
        and (u <= 1 + 1e-6).all()
        and (v >= -1e-6).all()
        and (v <= 1 + 1e-6).all()
    )


def _area_ok(out, w, h, fw, d0):
    """At constant depth the covered region is the quad scaled by 1/(1 + k3 d0); count it in
    canvas texels (pitch² source texels each), allowing a texel's width around the edge."""
    r = 1.0 / (1.0 + fw.k3 * d0)
    p = fw.canvas.pitch
    return abs(out[:, :, 3].sum() * p * p - w * h * r * r) <= (2 * (w + h) * r + 4) * p


@pytest.mark.parametrize("height", [1e-9, 1e-6, 1e-3, 0.02, 0.3])
@pytest.mark.parametrize("beside", [True, False])
def test_eye_almost_on_the_capture_plane(height, beside) -> None:
    """Near the plane every sample collapses toward the epipole (by 1/(1 + k3 d), k3 up to
    1e8): the covered area follows the analytic one down to nothing, and nothing is NaN."""
    relief = make_relief(np.full((40, 40), 0.5))
    eye = (3.0, 0.5, height) if beside else (0.2, -0.3, height)
    fw, out = warp(relief, eye)
    _sane(out)
    assert fw.canvas.width <= 4096 and fw.canvas.height <= 4096
    assert _area_ok(out, 40, 40, fw, 0.5)


def test_epipole_inside_the_texture_four_sheets() -> None:
    relief = make_relief(bumpy_depth(40, 40))
    fw, out = warp(relief, (0.1, -0.2, 1.0))
    ex, ey = fw.epipole
    assert 0 < ex < 39 and 0 < ey < 39
    plan = plan_warp(fw, "rows")
    assert 1 < plan.split1 < 41 and 1 < plan.split2 < 41  # (four sheets: both lines split)
    _sane(out)
    # Looking straight down on a relief of continuous depth, every canvas texel
    # around the epipole is covered: no cracks where the four sheets meet.
    i, j = int(round(ey - fw.canvas.oy)), int(round(ex - fw.canvas.ox))
    assert out[i - 3 : i + 4, j - 3 : j + 4, 3].all()


def test_epipole_exactly_on_a_texel_centre() -> None:
    """Eye straight above texel (10, 20) of a 40×40 relief whose depth axis is the normal."""
    w = h = 40
    relief = make_relief(bumpy_depth(w, h))
    s, t = (10 + 0.5) / w, 1 - (20 + 0.5) / h
    eye = relief.origin + s * relief.u_axis + t * relief.v_axis + np.array([0, 0, 1.3])
    fw, out = warp(relief, eye)
    ex, ey = fw.epipole
    assert abs(ex - 10) < 1e-9 and abs(ey - 20) < 1e-9
    _sane(out)
    r, c = int(20 - fw.canvas.oy), int(10 - fw.canvas.ox)
    assert out[r - 2 : r + 3, c - 2 : c + 3, 3].all()
    # The texel under the eye is seen exactly where it is.
    assert abs(out[r, c, 0] * w - 0.5 - 10) < 1e-4 and abs(out[r, c, 1] * h - 0.5 - 20) < 1e-4


def test_grazing_view_89_degrees() -> None:
    relief = make_relief(bumpy_depth(50, 50))
    ang = np.radians(89.0)
    eye = np.array([0.0, -3.0 * np.sin(ang), 3.0 * np.cos(ang)])
    _, out = warp(relief, eye)
    _sane(out)
    assert out[:, :, 3].sum() > 0


@pytest.mark.parametrize("shape", [(1, 1), (1, 17), (23, 1), (5, 64), (64, 7)])
def test_tiny_and_non_square_textures(shape) -> None:
    h, w = shape
    relief = make_relief(np.full((h, w), 0.4))
    for eye in EYES:
        fw, out = warp(relief, eye, order="rows")
        _sane(out)
        ref = two_pass_reference(offset_samples(relief.depth), 2, fw, np.inf)
        assert np.array_equal(out[:, :, 3], ref[:, :, 3])
        assert _area_ok(out, w, h, fw, 0.4)


def test_denominator_at_and_below_zero_is_dropped() -> None:
    """1 + k3·d ≤ 0 for the deepest texels: they are dropped, the rest warp, nothing is NaN."""
    relief = make_relief(np.linspace(0, 1, 32 * 32).reshape(32, 32))
    fw, out = warp(relief, (0.0, 0.0, -0.15), cull=False)  # the eye at d = 0.5
    assert abs(1 + fw.k3 * 0.5) < 1e-9
    assert np.isfinite(out).all()
    assert (out[:, :, 2][out[:, :, 3] > 0] < 0.5).all()
