"""Shading modes (paper §4.3–4.5) against independent truths: analytic normals, the exact
reflection vector under a six-colour environment, analytic Lambert, the mesh ground truth,
and the two relief methods against each other."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import (
    BLACK,
    LIGHT,
    SHADED_MODES,
    cam,
    make_relief,
    psnr,
    render_lit,
    smooth_relief,
    texel_grid,
)

from relief_core.envmap import (
    CUBE_FACES,
    CubeMap,
    face_directions,
    latlong_directions,
    lightmap_from_environment,
    sample_cube,
    srgb_to_linear,
    texel_solid_angles,
)
from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.normals import (
    MAX_DEPTH_SLOPE,
    decode,
    depth_slopes,
    encode,
    world_normals_from_depth,
)
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import Light, LightMapSpec, Scene
from relief_core.scene_file import load_scene


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


# --- normals from depth -----------------------------------------------------------------------


def test_derived_normals_of_a_sphere_cap_are_analytic() -> None:
    n = 128
    x, y = texel_grid(n)
    radius, top = 1.6, 0.3  # depth_axis (0, 0, −0.3): the surface is z = −0.3·d
    z_sphere = np.sqrt(np.maximum(radius**2 - x**2 - y**2, 0.0)) - radius  # cap top at z = 0
    depth = np.clip(-z_sphere / top, 0.0, 1.0)
    relief = make_relief(depth.astype(np.float32), d=(0.0, 0.0, -top))
    got = world_normals_from_depth(relief)
    truth = np.stack([x, y, z_sphere + radius], -1)  # from the sphere's centre
    inside = (np.hypot(x, y) < 0.85) & (depth < 1.0)
    inside[:2] = inside[-2:] = inside[:, :2] = inside[:, -2:] = False
    assert _angle_deg(got, truth)[inside].max() <= 2.0


def test_derived_normals_of_a_cosine_field_are_analytic() -> None:
    n = 128
    x, y = texel_grid(n)
    a, k = 0.5, 2.0  # d = a(1 + cos kx cos ky)/2·…, surface z = −0.3·d
    depth = 0.5 + 0.5 * a * np.cos(k * x) * np.cos(k * y)
    relief = make_relief(depth.astype(np.float32), d=(0.0, 0.0, -0.3))
    got = world_normals_from_depth(relief)
    # z = −0.3·d(x, y): n ∝ (−∂z/∂x, −∂z/∂y, 1).
    dzdx = 0.3 * 0.5 * a * k * np.sin(k * x) * np.cos(k * y)
    dzdy = 0.3 * 0.5 * a * k * np.cos(k * x) * np.sin(k * y)
    truth = np.stack([-dzdx, -dzdy, np.ones_like(x)], -1)
    away = np.zeros_like(x, bool)
    away[2:-2, 2:-2] = True
    assert _angle_deg(got, truth)[away].max() <= 2.0


def test_tangent_space_round_trip_with_skewed_axes() -> None:
    relief = make_relief(np.zeros((4, 4)), u=(2.0, 0.3, 0.1), v=(0.4, 1.5, 0.0), d=(0.2, 0.1, -0.5))
    rng = np.random.default_rng(3)
    world = rng.normal(size=(4, 4, 3))
    side = np.cross(relief.u_axis, relief.v_axis)
    world *= np.where(world @ side < 0, -1.0, 1.0)[..., None]  # on the viewer side
    back = decode(relief, encode(relief, world))
    assert _angle_deg(back, world).max() < 0.01


def test_depth_slopes_are_the_planes_own() -> None:
    """A tilted plane's tangent planes (normals.depth_slopes, which an object's contour
    pixels tilt lone texels' sheets by) are the plane itself: its depth's change per texel
    along x and y, whatever the face's axes — from normals made from the plane's own
    tangents, not from its depth map."""
    h, w, b, c = 6, 8, 0.013, -0.021  # d per texel along x (columns) and y (rows, down)
    relief = make_relief(np.zeros((h, w)), u=(2.0, 0.3, 0.1), v=(0.4, 1.5, 0.0), d=(0.2, 0.1, -0.5))
    u, v, d = (np.asarray(a, float) for a in (relief.u_axis, relief.v_axis, relief.depth_axis))
    # A step of one texel along x is u/W + b·d; along y (down the rows) −v/H + c·d.
    n = np.cross(u / w + b * d, -v / h + c * d)
    world = np.broadcast_to(n / np.linalg.norm(n), (h, w, 3))
    world = world * np.where(world @ np.cross(u, v) < 0, -1.0, 1.0)[..., None]
    slopes = depth_slopes(relief, encode(relief, world))
    assert np.allclose(slopes[..., 0], b, atol=1e-5) and np.allclose(slopes[..., 1], c, atol=1e-5)
    # Seen edge on (the normal in the plane's own directions) the slope is bounded.
    edge = np.broadcast_to(u / np.linalg.norm(u), (h, w, 3))
    assert np.all(np.abs(depth_slopes(relief, encode(relief, edge))) <= MAX_DEPTH_SLOPE)


# --- cube maps --------------------------------------------------------------------------------


def _smooth_env(dirs: np.ndarray) -> np.ndarray:
    x, y, z = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    return np.stack([0.5 + 0.4 * x, 0.5 + 0.3 * np.sin(2 * y + z), 0.6 + 0.35 * z * x], -1).astype(
        np.float32
    )


def test_latlong_and_six_faces_give_the_same_cube(tmp_path: Path) -> None:
    n = 64
    write_image(tmp_path / "sky.exr", _smooth_env(latlong_directions(4 * n, 2 * n)), dtype="float")
    faces = _smooth_env(face_directions(n))
    names = []
    for i, name in enumerate(CUBE_FACES):
        f = f"face{name.replace('+', 'p').replace('-', 'n')}.exr"
        write_image(tmp_path / f, faces[i], dtype="float")
        names.append(f)
    objects = "[[relief]]\ncolor='c.png'\ndepth='d.png'\norigin=[0,0,0]\nu_axis=[1,0,0]\n"
    objects += "v_axis=[0,1,0]\ndepth_axis=[0,0,-1]\n"
    write_image(tmp_path / "c.png", np.ones((2, 2, 3)), dtype="uint8")
    write_image(tmp_path / "d.png", np.zeros((2, 2, 1)), dtype="uint8")
    (tmp_path / "a.toml").write_text("[environment]\nlatlong = 'sky.exr'\n" + objects)
    (tmp_path / "b.toml").write_text(f"[environment]\nfaces = {names!r}\n" + objects)
    a, b = load_scene(tmp_path / "a.toml").environment, load_scene(tmp_path / "b.toml").environment
    assert a is not None and b is not None and a.faces.shape == b.faces.shape
    rms = np.sqrt(np.mean((a.faces - b.faces) ** 2)) / np.sqrt(np.mean(b.faces**2))
    assert rms <= 0.01
    # And both are the function itself (the face orientation is GL's).
    assert np.sqrt(np.mean((b.faces - faces) ** 2)) < 1e-6


def test_latlong_hdr_reads_like_exr(tmp_path: Path) -> None:
    """Radiance (RGBE) files are float images too: the same cube as from an EXR, within
    RGBE's 8-bit mantissa."""
    from relief_core.envmap import load_latlong

    sky = _smooth_env(latlong_directions(128, 64)) * 4.0
    write_image(tmp_path / "sky.exr", sky, dtype="float")
    write_image(tmp_path / "sky.hdr", sky, dtype="float")
    a = load_latlong(tmp_path / "sky.exr", "exr").faces
    b = load_latlong(tmp_path / "sky.hdr", "hdr").faces
    assert np.abs(a - b).max() <= 0.01 * a.max()


def test_cube_texel_solid_angles_cover_the_sphere() -> None:
    assert abs(6 * texel_solid_angles(32).sum() - 4 * math.pi) < 1e-3


def test_environment_light_map_diffuse_is_lambert() -> None:
    """A small bright disc stands in for a directional light: the convolved irradiance is
    its power times cos, within 1 % wherever the disc is well above the horizon."""
    n = 64
    dirs = face_directions(n)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    disc = (dirs @ light > math.cos(math.radians(4.0))).astype(np.float32)
    env = CubeMap(np.repeat(disc[..., None], 3, -1) * 100.0)
    power = 100.0 * float((disc * texel_solid_angles(n)).sum())
    lm = lightmap_from_environment(env, exponent=8.0, size=16, env_size=64)
    out = face_directions(16)
    cos = out @ light
    truth = power * cos / math.pi
    lit = cos > 0.2
    err = np.abs(lm.diffuse.faces[..., 0] - truth)[lit] / truth[lit]
    assert err.max() <= 0.01


# --- rendering --------------------------------------------------------------------------------

SIX = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1]], float)


def _six_colour_environment(tmp_path: Path) -> CubeMap:
    scene = tmp_path / "env.toml"
    names = []
    for i in range(len(CUBE_FACES)):
        f = f"f{i}.png"
        write_image(tmp_path / f, np.ones((64, 64, 3)) * SIX[i], dtype="uint8")
        names.append(f)
    write_image(tmp_path / "c.png", np.ones((2, 2, 3)), dtype="uint8")
    write_image(tmp_path / "d.png", np.zeros((2, 2, 1)), dtype="uint8")
    scene.write_text(
        f"[environment]\nfaces = {names!r}\n[[relief]]\ncolor='c.png'\ndepth='d.png'\n"
        "origin=[0,0,0]\nu_axis=[1,0,0]\nv_axis=[0,1,0]\ndepth_axis=[0,0,-1]\n"
    )
    env = load_scene(scene).environment
    assert env is not None
    return env


def _face_of(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which cube face each direction hits, and whether it is clear of the cube's edges."""
    a = np.abs(dirs)
    ax = np.argmax(a, axis=-1)
    face = 2 * ax + (np.take_along_axis(dirs, ax[..., None], -1)[..., 0] < 0)
    top2 = np.sort(a, axis=-1)
    return face, top2[..., 1] < 0.9 * top2[..., 2]


@pytest.mark.parametrize("method", ["offset", "software", "mesh"])
def test_flat_mirror_reflects_the_exact_per_pixel_vector(gl_ctx, tmp_path, method) -> None:
    env = _six_colour_environment(tmp_path)
    relief = make_relief(np.zeros((16, 16)), color=np.ones((16, 16, 3)))
    camera = cam((0.4, -1.6, 1.1), target=(0.0, 0.2, 0.0), w=160, h=120, fov=70.0)
    frame = render_lit(gl_ctx, [relief], camera, LIGHT, env, mode="reflection", method=method)
    rays, eye = camera.pixel_rays()
    hit_t = -eye[2] / rays[..., 2]
    hit = eye + hit_t[..., None] * rays
    on_quad = (hit_t > 0) & (np.abs(hit[..., 0]) < 0.97) & (np.abs(hit[..., 1]) < 0.97)
    refl = rays * np.array([1.0, 1.0, -1.0])  # about the plane z = 0
    face, clear = _face_of(refl)
    check = on_quad & clear
    assert check.sum() > 2000
    expected = SIX[face] * 255.0
    got = frame.color.astype(float)
    assert np.abs(got - expected)[check].max() <= 2.0
    # The constant eye: one reflection vector, the one the view's centre sees.
    const = render_lit(
        gl_ctx,
        [relief],
        camera,
        LIGHT,
        env,
        mode="reflection",
        method=method,
        eye_model="constant",
    ).color.astype(float)
    fwd = camera.forward()
    r_const = fwd * np.array([1.0, 1.0, -1.0])
    c_face, c_clear = _face_of(r_const[None])
    assert c_clear[0]
    cy, cx = camera.height // 2, camera.width // 2
    assert face[cy, cx] == c_face[0]  # the centre agrees with the per-pixel model
    assert np.abs(const - SIX[c_face[0]] * 255.0)[on_quad].max() <= 2.0
    # …and the corners of the quad differ, where the exact vector hits another face.
    differ = check & (face != c_face[0])
    assert differ.sum() > 500
    assert np.abs(const - got)[differ].max() > 100


def test_lightmap_diffuse_of_a_directional_light_is_lambert(gl_ctx) -> None:
    """One renderer while the light moves: each frame's light map is rebuilt for its light."""
    relief = make_relief(np.zeros((8, 8)), color=np.ones((8, 8, 3)))
    camera = cam((0.0, -0.5, 2.5), target=(0.0, 0.0, 0.0), w=64, h=64, fov=40.0)
    spec = LightMapSpec(source="light", specular=np.zeros(3))
    r = Renderer(gl_ctx)
    r.set_scene(Scene(reliefs=[relief], lightmap=spec))
    target = OffscreenTarget(gl_ctx, 64, 64)
    for tilt in (0.0, 30.0, 60.0, 80.0):
        t = math.radians(tilt)
        light = Light(direction=np.array([math.sin(t), 0.0, math.cos(t)]), ambient=0.1)
        frame = render_frame(r, target, camera, light, RenderSettings(mode="lightmap"), BLACK)
        assert frame.stats.lightmap_ms > 0.0  # rebuilt, not the last light's
        # (timed before the draw, as its own stage: the rebuild is not draw time)
        assert frame.stats.prepare_ms >= frame.stats.lightmap_ms
        covered = frame.eye_depth < np.inf
        got = srgb_to_linear(frame.color[covered].astype(float) / 255.0)
        truth = 0.1 + 0.9 * math.cos(t)
        assert np.abs(got - truth).max() <= 0.01 * truth + 0.5 / 255  # 1 %, 8-bit output
    frame = render_frame(r, target, camera, light, RenderSettings(mode="lightmap"), BLACK)
    assert frame.stats.lightmap_ms == 0.0  # the same light: reused
    target.release()
    r.release()


@pytest.mark.parametrize("mode", SHADED_MODES)
def test_offset_software_and_mesh_agree_in_every_mode(gl_ctx, mode) -> None:
    relief = smooth_relief()
    camera = cam((0.6, -2.2, 1.6), target=(0.0, 0.0, -0.1), w=200, h=160)
    frames = {
        m: render_lit(gl_ctx, [relief], camera, LIGHT, mode=mode, method=m)
        for m in ("offset", "software", "mesh")
    }
    both = (frames["offset"].eye_depth < np.inf) & (frames["software"].eye_depth < np.inf)
    assert both.sum() > 10000
    sw = psnr(frames["offset"].color[both], frames["software"].color[both])
    truth = both & (frames["mesh"].eye_depth < np.inf)
    gt = psnr(frames["offset"].color[truth], frames["mesh"].color[truth])
    assert sw >= 38.0, (mode, sw)
    assert gt >= 30.0, (mode, gt)


def test_normal_mode_follows_the_light(gl_ctx) -> None:
    """Per-pixel Blinn-Phong on a flat relief: the diffuse level is Lambert of the plane's
    normal (no highlight in view when the light grazes away from the eye)."""
    relief = make_relief(np.zeros((8, 8)), color=np.ones((8, 8, 3)) * 0.5)
    camera = cam((0.0, -0.5, 2.5), w=64, h=64, fov=30.0)
    light = Light(direction=np.array([0.0, 0.8, 0.6]), ambient=0.2)
    frame = render_lit(gl_ctx, [relief], camera, light, mode="normal", specular=0.0)
    covered = frame.eye_depth < np.inf
    got = srgb_to_linear(frame.color[covered].astype(float) / 255.0)
    albedo = float(srgb_to_linear(np.array(0.5)))
    truth = albedo * (0.2 + 0.8 * 0.6)
    assert np.abs(got - truth).max() <= 0.01 * truth + 0.5 / 255


# --- the scene file -------------------------------------------------------------------------


def _scene_with(tmp_path: Path, extra: str) -> Path:
    write_image(tmp_path / "c.png", np.ones((2, 2, 3)), dtype="uint8")
    write_image(tmp_path / "d.png", np.zeros((2, 2, 1)), dtype="uint8")
    p = tmp_path / "s.toml"
    p.write_text(
        extra + "\n[[relief]]\ncolor='c.png'\ndepth='d.png'\norigin=[0,0,0]\nu_axis=[1,0,0]\n"
        "v_axis=[0,1,0]\ndepth_axis=[0,0,-1]\n"
    )
    return p


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ("[environment]\nlatlong='no.exr'", "environment.latlong"),
        ("[environment]\nlatlong='c.png'\nfaces=[]", "exactly one"),
        ("[environment]\nfaces=['c.png']", "6 image files"),
        ("[environment]\nfaces=['c.png','c.png','c.png','c.png','c.png','missing.png']", "(-z)"),
        ("[environment]\nlatlng='c.png'", "did you mean 'latlong'"),
        ("[lightmap]\nsource='sun'", "lightmap.source"),
        ("[lightmap]\nsize=3", "lightmap.size"),
        ("[lightmap]\nexponent=0.5", "lightmap.exponent"),
        ("[lightmap]\nspecular=[1,-1,0]", "lightmap.specular"),
    ],
)
def test_bad_environment_and_lightmap_tables(tmp_path: Path, extra: str, needle: str) -> None:
    with pytest.raises(InputError) as e:
        load_scene(_scene_with(tmp_path, extra))
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_non_square_cube_face_is_refused(tmp_path: Path) -> None:
    write_image(tmp_path / "wide.png", np.ones((2, 4, 3)), dtype="uint8")
    faces = ["wide.png"] * 6
    with pytest.raises(InputError, match="must be square"):
        load_scene(_scene_with(tmp_path, f"[environment]\nfaces={faces!r}"))


def test_sample_cube_reads_the_face_each_direction_hits() -> None:
    cube = CubeMap(np.repeat(SIX[:, None, None, :], 4, 1).repeat(4, 2).astype(np.float32))
    dirs = np.array([[1, 0.2, -0.1], [-1, 0.3, 0.2], [0.1, 1, 0], [0, -1, 0.4], [0.2, 0.1, 1]])
    assert np.array_equal(sample_cube(cube, dirs), SIX[:5])
