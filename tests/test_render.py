"""Rendered images and depth against independent truths: plain texture mapping, the
analytic depth of planes, a ray-cast height field, and each other."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import (
    BLACK,
    COURTYARD,
    LIGHT,
    bumpy_depth,
    cam,
    draw,
    interior,
    make_relief,
    psnr,
)

from relief_core.camera import Camera
from relief_core.reference import raycast, render_plain_quad
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene_file import load_scene


@pytest.mark.parametrize(
    ("method", "mipmaps"), [("offset", False), ("software", False), ("offset", True)]
)
@pytest.mark.parametrize("eye", [(0.4, -2.2, 1.6), (-1.5, 0.8, 0.6), (0.1, 0.2, 2.5)])
def test_zero_depth_is_plain_texture_mapping(gl_ctx, method, eye, mipmaps) -> None:
    """A flat relief is its quad, plain texture mapped — with mip-maps too (offset: the
    software method's pre-warped image has none): the gradients the offset map gives its
    filtered reads are the plane's own, the hardware's on the plain quad. Along the edge
    llvmpipe's anisotropic filter, which works per 2×2 block from its pixels' coordinates,
    sees the warp's coordinates clamped at the last texel centre where the plain quad's run
    on past it (measured: up to 41/255 on this noise texture, two pixels deep); inside the
    quad it must match."""
    relief = make_relief(np.zeros((48, 64)))
    camera = cam(eye)
    frame = draw(gl_ctx, [relief], camera, method=method, mipmaps=mipmaps)
    target = OffscreenTarget(gl_ctx, camera.width, camera.height)
    target.begin(BLACK)
    render_plain_quad(gl_ctx, relief, camera, 0.01, 100.0, mipmaps)
    ref = target.read_color()
    target.release()
    diff = np.abs(frame.color.astype(int) - ref.astype(int))
    assert (ref.sum(axis=2) > 0).mean() > 0.2
    if mipmaps:
        inside = interior(ref.sum(axis=2) > 0, 2)
        assert diff[inside].max() <= 3, f"max difference {diff[inside].max()}/255 inside"
        assert diff.mean() <= 0.5, diff.mean()
    else:
        assert diff.max() <= 1, f"max difference {diff.max()}/255"


VIEWS = [(0.9, -2.6, 1.5), (-1.5, -2.0, 0.4), (2.2, 0.3, 0.8), (0.0, -0.5, 2.0), (-2.5, -1.2, 0.25)]


@pytest.fixture(scope="module")
def default_scene():

    return load_scene(COURTYARD)  # two relief quads, |depth_axis| = 0.12


@pytest.mark.parametrize("mode", ["color", "gouraud"])
@pytest.mark.parametrize("eye", VIEWS)
def test_software_and_offset_agree(gl_ctx, default_scene, mode, eye) -> None:
    # The two warps as the paper has them: unrefined (refined, offset reads at each ray's
    # own hit, software keeps what the CPU warped) and unfiltered (the software method's
    # pre-warped image has no mip-maps to read).
    camera = cam(eye, target=(0, 0.1, 0.2), w=256, h=192)
    paper = {"mipmaps": False, "offset_refine": 0}
    a = draw(gl_ctx, default_scene.reliefs, camera, mode=mode, method="offset", **paper)
    b = draw(gl_ctx, default_scene.reliefs, camera, mode=mode, method="software", **paper)
    assert psnr(a.color, b.color) >= 40.0
    ha, hb = np.isfinite(a.eye_depth), np.isfinite(b.eye_depth)
    assert np.mean(ha == hb) >= 0.999
    both = ha & hb
    diff = np.abs(a.eye_depth[both] - b.eye_depth[both])
    assert np.median(diff / a.eye_depth[both]) <= 1e-5
    # Steep groove walls: a twentieth of a texel is percents of depth there (both methods
    # are as close to the ray-cast truth: see the low-view test).
    assert np.mean(diff <= 0.005 * 0.12) >= 0.9


@pytest.mark.parametrize("method", ["offset", "software"])
@pytest.mark.parametrize(
    "eye", [(0.3, -2.4, 0.45), (2.3, 0.6, 0.35), (-1.8, -1.6, 0.3), (0.2, -2.0, 0.9)]
)
def test_low_oblique_views_show_all_the_surface(gl_ctx, method, eye) -> None:
    """Against a ray-cast height field: coverage agrees on ≥ 99 % of pixels away from the
    silhouette, and the median depth error is below 0.5 % of |depth_axis|."""
    relief = make_relief(bumpy_depth(64, 64), d=(0, 0, -0.3))
    camera = cam(eye, w=160, h=120)
    frame = draw(gl_ctx, [relief], camera, method=method)
    truth = raycast(relief, camera)
    got = np.isfinite(frame.eye_depth)
    away = interior(truth.hit) | interior(~truth.hit)
    assert truth.hit.mean() > 0.1
    assert np.mean(got[away] == truth.hit[away]) >= 0.99
    both = got & truth.hit & away
    err = np.abs(frame.eye_depth[both] - truth.eye_depth[both])
    assert np.median(err) < 0.005 * 0.3


def _plane_hit(camera: Camera, p0: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eye-space depth and world point where each pixel's ray meets a plane."""
    dirs, eye = camera.pixel_rays()
    lam = ((p0 - eye) @ n) / (dirs @ n)
    return lam * (dirs @ camera.forward()), eye + lam[..., None] * dirs


@pytest.mark.parametrize("method", ["offset", "software"])
@pytest.mark.parametrize("eye", [(0.4, -2.2, 1.6), (1.9, 0.5, 0.5), (0.0, -0.01, 2.0)])
def test_flat_and_tilted_planes_have_analytic_depth(gl_ctx, method, eye) -> None:
    w = h = 64
    s = (np.arange(w) + 0.5) / w
    for name, depth in (("flat", np.full((h, w), 0.5)), ("tilted", np.tile(s, (h, 1)))):
        relief = make_relief(depth, d=(0, 0, -0.4))
        camera = cam(eye)
        frame = draw(gl_ctx, [relief], camera, method=method)
        o, u, v, dax = relief.origin, relief.u_axis, relief.v_axis, relief.depth_axis
        if name == "flat":
            p0, n = o + 0.5 * dax, np.cross(u, v)
        else:  # d = s at texel centres, bilinear between: the plane o + s(u + d) + t v
            p0, n = o, np.cross(u + dax, v)
        truth, hit = _plane_hit(camera, p0, n)
        # The plane is the surface only between the outer texel centres: in the half-texel
        # border docs/design.md clamps depth to the edge samples (a flat strip for "tilted"), and
        # reconstruction reaches about a texel either way: keep 2 texels from the edges.
        st = (hit - o) @ np.linalg.inv(np.column_stack([u, v, dax])).T
        on_plane = np.all((st[..., :2] > 2.0 / w) & (st[..., :2] < 1 - 2.0 / w), axis=-1)
        got = np.isfinite(frame.eye_depth)
        inner = interior(got) & on_plane
        assert inner.mean() > 0.05
        rel = np.abs(frame.eye_depth[inner] - truth[inner]) / truth[inner]
        assert rel.max() <= 1e-4, f"{name}: {rel.max():.2e}"


def test_eye_on_or_behind_the_plane_draws_nothing(gl_ctx) -> None:
    relief = make_relief(bumpy_depth(32, 32))
    for eye in [(3.0, 0.0, 0.0), (0.2, 0.1, -1.5), (0.05, 0.0, -0.1)]:
        frame = draw(gl_ctx, [relief], cam(eye, target=(0, 0, 0.01)))
        assert frame.stats.faces == 0 and frame.stats.culled == 1
        assert np.isinf(frame.eye_depth).all()
        assert frame.color.max() == 0


@pytest.mark.parametrize("method", ["offset", "software"])
def test_method_view_shows_the_frames_prewarp(gl_ctx, default_scene, method) -> None:
    """The viewer's pictures of the pre-warp are the frame's own maps, texel for texel."""
    from relief_core.render.method_view import MethodView

    r = Renderer(gl_ctx)
    r.set_scene(default_scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    camera = cam((-1.5, -2.0, 0.6), target=(0, 0.3, 0.1))
    render_frame(r, target, camera, LIGHT, RenderSettings(mode="color", method=method), BLACK)
    mv = MethodView(gl_ctx)
    for index in (0, 1):
        pictures = mv.update(r, index)
        assert next(p[0] for p in pictures) == "source colour" and len(pictures) == 3
        _, warped = next((fw, w) for i, fw, w in r.last_warps if i == index)
        _label, tex, (w, h) = pictures[1]
        got = np.frombuffer(tex.read(), np.uint8).reshape(h, w, 4)[:, :, :3] / 255.0
        plane = warped.plane(0)
        cov = plane[:, :, 3] > 0.5
        assert got.shape[:2] == plane.shape[:2]
        # Covered texels show the map's first three channels, uncovered ones a dark grey.
        assert np.abs(got[cov] - np.clip(plane[:, :, :3][cov], 0, 1)).max() <= 1.0 / 255 + 1e-6
        assert np.allclose(got[~cov], [0.08, 0.08, 0.1], atol=1.0 / 255)
    mv.release()
    target.release()
    r.release()


def test_depth_scale_is_a_deeper_relief(gl_ctx) -> None:
    """The viewer's depth-scale control renders what a relief with a scaled depth_axis does."""
    base = make_relief(bumpy_depth(48, 40), d=(0, 0, -0.15))
    deeper = make_relief(bumpy_depth(48, 40), d=(0, 0, -0.3))
    camera = cam((0.6, -2.0, 0.9))
    a = draw(gl_ctx, [base], camera, depth_scale=2.0)
    b = draw(gl_ctx, [deeper], camera)
    c = draw(gl_ctx, [base], camera)
    assert np.array_equal(a.color, b.color)
    assert np.array_equal(np.isfinite(a.eye_depth), np.isfinite(b.eye_depth))
    assert psnr(a.color, c.color) < 35  # and it does change the picture


@pytest.mark.parametrize("method", ["offset", "software"])
def test_far_from_the_origin_renders_the_same(gl_ctx, method) -> None:
    """Everything is computed in float64 relative to the eye before it becomes float32, so a
    scene moved 1e6 units away renders the picture it renders at the origin."""
    far = np.array([1e6, -2e6, 5e5])
    eye, target = np.array([0.5, -2.0, 1.2]), np.zeros(3)
    here = make_relief(bumpy_depth(64, 48))
    there = make_relief(bumpy_depth(64, 48), origin=tuple(np.array([-1.0, -1.0, 0.0]) + far))
    a = draw(gl_ctx, [here], cam(eye, target), method=method)
    b = draw(gl_ctx, [there], cam(eye + far, target + far), method=method)
    assert psnr(a.color, b.color) >= 45.0
    both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
    assert np.mean(np.isfinite(a.eye_depth) == np.isfinite(b.eye_depth)) >= 0.999
    assert np.max(np.abs(a.eye_depth[both] - b.eye_depth[both])) <= 1e-4


@pytest.mark.parametrize("lod", [False, True])
def test_a_face_is_seen_once_a_frame(gl_ctx, monkeypatch, lod) -> None:
    """The face view (Renderer._view_face) is made once per face and frame: the maps the
    mode reads are asked once a relief, and the eye-relative quad once a face for the drawn
    canvas and once for the cut one — not again by each stage that needs them. (Before the
    face view, the maps were asked five times a face.)"""
    from relief_core.camera import default_camera_spec, default_light, make_camera
    from relief_core.prewarp import FaceWarp
    from relief_core.render.settings import RenderSettings as Settings
    from relief_core.tools.paths import DEFAULT_SCENE

    counts = {"maps": 0, "quad": 0}
    maps_for, quad_from_eye = Settings.maps_for, FaceWarp.quad_from_eye

    def counted_maps(self, relief):
        counts["maps"] += 1
        return maps_for(self, relief)

    def counted_quad(self, relief, eye, drawn=True):
        counts["quad"] += 1
        return quad_from_eye(self, relief, eye, drawn)

    scene = load_scene(DEFAULT_SCENE)  # objects' faces and layers, and two quads
    camera = make_camera(default_camera_spec(scene), 160, 120)
    renderer = Renderer(gl_ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(gl_ctx, 160, 120)
    settings = RenderSettings(mode="normal", lod=lod)
    monkeypatch.setattr(Settings, "maps_for", counted_maps)
    monkeypatch.setattr(FaceWarp, "quad_from_eye", counted_quad)
    frame = render_frame(renderer, target, camera, default_light(scene), settings, scene.background)
    faces, reliefs = frame.stats.faces, len(scene.all_reliefs())
    target.release()
    renderer.release()
    assert faces > 0
    assert counts["maps"] <= reliefs
    # (With levels of detail a face's quad is asked once more: its full level's cut canvas
    # on screen decides the level whose face is then drawn.)
    assert counts["quad"] <= (3 if lod else 2) * faces
