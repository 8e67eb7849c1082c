"""Relief objects (six-face boxes baked from meshes), polygon meshes in the same depth
buffer, and the `mesh` ground truth."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh
from helpers import dilate

from relief_core.bake import bake
from relief_core.camera import make_camera
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import FACES, CameraSpec, Light
from relief_core.scene_file import load_scene
from relief_core.tools import paths

LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))
BLACK = np.zeros(3)


def _colored(mesh: trimesh.Trimesh, rgb: tuple[int, int, int]) -> trimesh.Trimesh:
    mesh.visual.vertex_colors = np.tile([*rgb, 255], (len(mesh.vertices), 1))
    return mesh


@pytest.fixture(scope="module")
def sphere(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sphere")
    _colored(trimesh.creation.icosphere(5, radius=0.5), (200, 80, 60)).export(d / "sphere.ply")
    return bake(d / "sphere.ply", d / "baked", 256)


def _cam(eye, target=(0, 0, 0), n=512, fov=40.0):
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = target - eye
    up = np.array([0, 0, 1.0]) if abs(f[2]) < 0.9 * np.linalg.norm(f) else np.array([0, 1.0, 0])
    return make_camera(CameraSpec(eye=eye, target=target, up=up, fov=fov), n, n)


def _frames(scene, camera, methods=("offset", "mesh"), mode="color"):
    r = Renderer(scene_ctx())
    r.set_scene(scene)
    t = OffscreenTarget(scene_ctx(), camera.width, camera.height)
    try:
        return [
            render_frame(r, t, camera, LIGHT, RenderSettings(mode=mode, method=m), BLACK)
            for m in methods
        ]
    finally:
        t.release()
        r.release()


_CTX = []


def scene_ctx():
    return _CTX[0]


@pytest.fixture(autouse=True)
def _ctx(gl_ctx):
    _CTX[:] = [gl_ctx]


def test_baking_a_cube_gives_flat_full_faces(tmp_path: Path) -> None:
    _colored(trimesh.creation.box(extents=(1.0, 0.6, 0.8)), (90, 150, 200)).export(
        tmp_path / "c.ply"
    )
    toml = bake(tmp_path / "c.ply", tmp_path / "cube", 64)
    obj = load_scene(toml).objects[0]
    assert np.allclose(obj.center, 0, atol=1e-9) and np.allclose(obj.size, [1.0, 0.6, 0.8])
    for face in obj.faces:
        assert face.mask is None or face.mask.all()  # every line through the face hits the cube
        assert face.depth.max() <= 1.5 / 65535  # the face itself: depth 0 within one step
        assert np.allclose(face.color, np.array([90, 150, 200]) / 255, atol=0.5 / 255)
        n = read_normal(toml.parent, face.name.split(".")[-1])
        assert np.allclose(n, [0, 0, 1], atol=2 / 255)


def read_normal(folder: Path, face: str) -> np.ndarray:
    from relief_core.imageio import read_image

    return read_image(folder / f"{face}_normal.png").pixels * 2 - 1


def _analytic_sphere(camera, radius=0.5):
    dirs, eye = camera.pixel_rays()
    b = dirs @ eye
    disc = b * b - (eye @ eye - radius * radius)
    hit = disc >= 0
    lam = -b - np.sqrt(np.where(hit, disc, 0))
    return hit & (lam > 0), np.where(hit, lam * (dirs @ camera.forward()), np.inf)


DIRECTIONS = [
    np.array(d, float) / np.linalg.norm(d)
    for d in itertools.product((-1, 0, 1), repeat=3)
    if any(d)
]


def test_sphere_object_against_its_mesh_and_the_analytic_sphere(sphere: Path) -> None:
    """From the 26 directions of the view cube (faces, edges, corners), 256² faces, 512² view:
    depth RMSE within one texel and colour within 28 dB of the mesh where both cover;
    silhouettes against the analytic sphere within 1 % (symmetric difference over union).

    Measured 0.41–0.78 % (depth RMSE ≤ 0.46 texel); without the rescue of what pass 1
    loses, up to 1.8 % (a crescent missing wherever the ball folds over or squeezes in a
    face's first pass)."""
    scene = load_scene(sphere)
    texel = 1.0 / 256
    worst = {"sil": 0.0, "rmse": 0.0, "psnr": 99.0}
    for d in DIRECTIONS:
        cam = _cam(d * 2.25)
        relief, mesh = _frames(scene, cam)
        truth, _ = _analytic_sphere(cam)
        got = np.isfinite(relief.eye_depth)
        sil = np.sum(got ^ truth) / np.sum(got | truth)
        both = got & np.isfinite(mesh.eye_depth)
        rmse = float(np.sqrt(np.mean((relief.eye_depth[both] - mesh.eye_depth[both]) ** 2)))
        mse = np.mean((relief.color[both].astype(float) - mesh.color[both]) ** 2)
        psnr = 10 * np.log10(255**2 / max(mse, 1e-12))
        worst = {
            "sil": max(worst["sil"], sil),
            "rmse": max(worst["rmse"], rmse),
            "psnr": min(worst["psnr"], psnr),
        }
    assert worst["rmse"] <= texel, worst
    assert worst["psnr"] >= 28.0, worst
    assert worst["sil"] <= 0.01, worst


def test_object_half_sunk_into_a_polygon_floor(sphere: Path, tmp_path: Path) -> None:
    """The curve where the object meets the floor, in the depth buffer, is the mesh's within
    a pixel: the relief's per-pixel depth meets the polygons' depth test."""
    floor = _colored(trimesh.creation.box(extents=(3.0, 3.0, 0.02)), (120, 120, 120))
    floor.apply_translation([0, 0, -0.01 + 0.1])  # top at z = 0.1: the sphere sinks below it
    floor.export(tmp_path / "floor.ply")
    rel = Path(sphere.parent.name)
    (tmp_path / "s.toml").write_text(
        f'[[object]]\ntextures = "{(sphere.parent).as_posix()}"\ncenter = [0, 0, 0]\n'
        f'size = [1, 1, 1]\n\n[[mesh]]\nfile = "floor.ply"\n',
        encoding="utf-8",
    )
    del rel
    scene = load_scene(tmp_path / "s.toml")
    for eye in ((1.6, -1.4, 0.9), (-0.4, -2.0, 0.5)):
        cam = _cam(eye, target=(0, 0, 0.1))
        a, b = _frames(scene, cam)
        # Where the sphere is seen rather than the floor: red against grey.
        sa = (a.color[:, :, 0].astype(int) - a.color[:, :, 2]) > 60
        sb = (b.color[:, :, 0].astype(int) - b.color[:, :, 2]) > 60
        curve_a = _intersection_curve(sa, a.eye_depth)
        curve_b = _intersection_curve(sb, b.eye_depth)
        assert curve_b.sum() > 50
        near = dilate(curve_b, 1)
        assert np.mean(near[curve_a]) >= 0.97
        assert np.mean(dilate(curve_a, 1)[curve_b]) >= 0.97


def _intersection_curve(obj: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Object pixels next to a floor pixel at nearly the same depth: where the two surfaces
    meet, not where the object's outline passes in front of the floor behind it."""
    depth = np.where(np.isfinite(depth), depth, 1e30)  # nothing there: never "nearly the same"
    floor = (depth < 1e30) & ~obj
    curve = np.zeros_like(obj)
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        nd = np.roll(depth, (dy, dx), axis=(0, 1))
        nf = np.roll(floor, (dy, dx), axis=(0, 1))
        curve |= obj & nf & (np.abs(nd - depth) < 0.01 * depth)
    return curve


@pytest.mark.parametrize("where", ["inside", "on a face plane", "corner direction"])
def test_eye_inside_on_a_face_or_at_a_corner(sphere: Path, where: str) -> None:
    scene = load_scene(sphere)
    eye = {
        "inside": (0.1, -0.2, 0.05),
        "on a face plane": (1.8, 0.5, 0.0 + 0.5),
        "corner direction": (1.4, 1.4, 1.4),
    }[where]
    cam = _cam(eye, target=(0.0, 0.0, 0.0) if where != "inside" else (0.3, 0.2, 0.0))
    (frame,) = _frames(scene, cam, methods=("offset",))
    assert not np.isnan(frame.eye_depth).any() and not np.isnan(frame.color).any()
    if where == "inside":
        # From inside the ball its faces are seen from behind. What a face draws there lies
        # where the ray out of the ball meets it. (The mesh draws the whole inside, 512²
        # pixels; the faces drew 11 stray samples before contours by ray, and none since:
        # the inside of a closed object is not drawn — docs/objects.md, "Close up".)
        dirs, e = cam.pixel_rays()
        b = dirs @ e
        lam = -b + np.sqrt(b * b - (e @ e - 0.25))
        drawn = np.isfinite(frame.eye_depth)
        assert frame.stats.faces + frame.stats.meshed >= 1
        off = np.abs(frame.eye_depth - lam * (dirs @ cam.forward()))[drawn]
        assert not drawn.any() or np.mean(off <= 2.0 / 256) >= 0.95
    else:
        assert frame.stats.faces >= 1 and np.isfinite(frame.eye_depth).any()
        assert frame.stats.faces + frame.stats.culled == 6


# Eyes near the ball where no plane holds its faces' samples (its box is the ball's bounds):
# in a corner of the box, outside the ball, looking at the centre, along the surface and
# back up past it; and just outside the box's +x face (2 % of the ball's size), where the
# +x face's capture plane and the other faces' neighbour plane pass by the eye.
_NEAR_VIEWS = [
    ((0.42, 0.42, 0.15), (0.0, 0.0, 0.0)),
    ((0.42, 0.42, 0.15), (0.42, -0.6, 0.0)),
    ((0.42, 0.42, 0.15), (-0.6, 0.3, 0.5)),
    ((0.52, 0.3, 0.35), (-0.2, -0.3, 0.0)),
]


@pytest.mark.parametrize(("eye", "target"), _NEAR_VIEWS)
def test_eye_where_no_plane_holds_the_samples(sphere: Path, eye, target) -> None:
    """Inside an object's box, or just outside it, the samples near the eye's own depth
    land arbitrarily far out on any plane parallel to their face, and crowd together on a
    plane the eye nearly touches (height_field.py): the faces are drawn as their height
    fields' meshes, and the ball is where the analytic sphere is, pixel for pixel — before,
    pre-warped there, the surface near the eye came out torn into blocks and spikes."""
    scene = load_scene(sphere)
    cam = _cam(eye, target=target, n=256, fov=60.0)
    (frame,) = _frames(scene, cam, methods=("offset",))
    assert frame.stats.meshed >= 1
    dirs, e = cam.pixel_rays()
    b = dirs @ e
    disc = b * b - (e @ e - 0.25)
    lam = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc > 0.0) & (lam > 0.0)
    drawn = np.isfinite(frame.eye_depth)
    assert hit.sum() > 2000
    # Every pixel whose ray meets the ball shows it, at its depth within two texels (the
    # mesh is the bake's samples: chords of the sphere); no pixel off the ball is drawn,
    # but along its outline.
    outline = dilate(hit, 1) & ~hit
    assert np.mean(drawn[hit]) >= 0.995
    assert (drawn & ~hit & ~outline).sum() <= 0.002 * hit.sum()
    truth = lam * (dirs @ cam.forward())
    off = np.abs(frame.eye_depth - truth)[hit & drawn & ~dilate(outline, 1)]
    assert np.mean(off <= 2.0 / 256) >= 0.99


def _figure_near_its_box(eye, target, n: int):
    """The bundled figure by `offset` and `mesh` from an eye given as fractions of its box's
    size from its centre (near the box: its faces drawn as meshes), and the box's size."""
    scene = load_scene(paths.OBJECTS["figure"])
    box = scene.objects[0]
    c, size = np.asarray(box.center), np.asarray(box.size)
    cam = _cam(c + np.asarray(eye) * size, target=c + np.asarray(target) * size, n=n, fov=60.0)
    a, b = _frames(scene, cam)
    assert a.stats.meshed >= 1
    return a, b, size


@pytest.mark.parametrize(
    ("eye", "target"),
    [
        ((0.306, 0.515, 0.015), (-0.069, -0.056, -0.272)),  # beside the box, down at the ring
        ((-0.436, 0.179, 0.53), (0.2375, 0.224, -0.289)),  # just over its top, down the body
        ((0.35, 0.52, -0.2), (-0.1, -0.1, 0.1)),  # beside it, up at the collar
    ],
)
def test_the_figure_from_just_outside_its_box(eye, target) -> None:
    """Eyes 1–3 % of its size outside the bundled figure's box (as fractions of the size
    from its centre): the faces' warp planes pass by the eye and would squeeze their samples
    (renderer._squeezed), so they are drawn as their height fields' meshes. Against the
    mesh, pixels drawn by one only or over two texels apart in depth, of those either draws:
    pre-warped 7–20 %, meshes 0.3–0.7 %."""
    a, b, size = _figure_near_its_box(eye, target, 256)
    da, db = np.isfinite(a.eye_depth), np.isfinite(b.eye_depth)
    apart = np.abs(np.nan_to_num(a.eye_depth) - np.nan_to_num(b.eye_depth)) > 2 * size.max() / 256
    wrong = (da != db) | (da & db & apart)
    assert wrong.sum() <= 0.015 * (da | db).sum()


@pytest.mark.parametrize(
    ("eye", "target", "most"),
    [
        # Just over the box, down at the neck: where the neck's flare meets the shoulder,
        # the side faces see the crease steeply and so does the top face's second layer
        # (over three texel widths of depth a texel, MESH_JOIN_SLOPE); with both cells open
        # a dotted ring of the ring below showed through. The crease is a valley, so its
        # chord is kept (height_field._joins): 22 pixels before, 3 with it, 1 now.
        ((-0.436, 0.179, 0.53), (0.2375, 0.224, -0.289), 8),
        # Beside the box, down at the ring: the inner wall's sheet in the side face's layer
        # ended half a texel past its last row, under the rim the top face holds flat; its
        # end there is known (edge_reach), and the contour sample now stands at it
        # (height_field._contour_to_known_ends). Where the wall turns toward a face the
        # frame does not draw, the face that sees it steeply holds it alone, and its steep
        # cells are joined (height_field.held_elsewhere): 726 pixels before, 642 with the
        # valley's chords, 171 with the known ends, 15 now.
        ((0.306, 0.515, 0.015), (-0.069, -0.056, -0.272), 60),
    ],
)
def test_inside_the_figures_surface_nothing_behind_shows(eye, target, most) -> None:
    """From just outside the figure's box (its faces drawn as height-field meshes), pixels
    inside the mesh's own surface — two pixels from any of its depth steps — that show
    surface over two texels behind it, at 512²."""
    a, b, size = _figure_near_its_box(eye, target, 512)
    tol = 2 * size.max() / 256
    truth = np.nan_to_num(b.eye_depth, nan=1e9)
    steps = np.zeros(truth.shape, bool)
    for axis in (0, 1):
        jump = np.abs(np.diff(truth, axis=axis)) > tol
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        steps[tuple(lo)] |= jump
        steps[tuple(hi)] |= jump
    inside = np.isfinite(b.eye_depth) & ~dilate(steps, 2)
    assert inside.sum() > 100_000
    behind = inside & (np.nan_to_num(a.eye_depth, nan=1e9) > truth + tol)
    assert behind.sum() <= most


def test_a_meshed_sheet_reads_no_colour_beyond_its_edge() -> None:
    """Beside the figure's box, down at its ring (its faces drawn as height-field meshes):
    along a staircase of texels at the ring's rim the hardware's bilinear read blended in
    the texel beyond it — the base's brown under the rim, in teeth along the rim close up —
    and a contour sample at its known end read the empty texel's fill. The mesh reads the
    taps of its own sheet only (sheet_read.glsl). Pixels at the mesh's depth whose colour
    is over 12 of 255 off the mesh's, at 512²: 526 before, 0 now."""
    a, b, size = _figure_near_its_box((0.306, 0.515, 0.015), (-0.069, -0.056, -0.272), 512)
    both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
    near = np.abs(np.nan_to_num(a.eye_depth) - np.nan_to_num(b.eye_depth)) <= 2 * size.max() / 256
    off = np.abs(a.color[..., :3].astype(int) - b.color[..., :3].astype(int)).max(axis=-1) > 12
    assert (both & near).sum() > 150_000
    assert (both & near & off).sum() <= 25


def test_a_faces_mesh_is_made_again_only_where_what_holds_its_steep_samples_changes() -> None:
    """A steep step the ridge rule leaves open is joined where no other face the frame
    draws holds it, so a face's mesh depends on which faces are drawn beside it — but only
    through the faces that hold any of those samples: another set of faces drawn that
    changes none of that reuses the mesh (flying by a box crosses many face planes)."""
    from dataclasses import replace

    scene = load_scene(paths.OBJECTS["figure"])
    r = Renderer(scene_ctx())
    r.set_scene(scene)
    try:
        names = [x.name for x in scene.all_reliefs()]
        index = names.index("figure.py_layer2")
        members = list(range(len(names)))
        face = r._meshed_face(index, RenderSettings(), members)
        meshes = r._face_mesh_pass()
        everything = meshes.mesh(face)
        holders = meshes._holders[(id(face.gpu.maps), face.threshold)]
        assert holders is not None and holders.any() and len(holders) > 100
        idle = [k for k in range(len(face.others)) if not holders[:, k].any()]
        assert idle, "some other face holds none of its open steep samples"
        drawn = list(face.drawn)
        drawn[idle[0]] = False
        assert meshes.mesh(replace(face, drawn=tuple(drawn))) is everything
        # With no other face drawn, every open steep step is joined: another mesh, more
        # triangles.
        alone = meshes.mesh(replace(face, drawn=(False,) * len(face.others)))
        assert alone is not everything
        assert len(alone.mesh.triangles) > len(everything.mesh.triangles)
    finally:
        r.release()


def test_faces_follow_the_culling_rule() -> None:
    """u × v is each face's outward normal and depth runs inward, so a face is drawn exactly
    when the eye is outside its plane."""
    from relief_core.prewarp import face_warp
    from relief_core.scene import Relief, box_face_axes

    c, s = np.array([0.2, -0.1, 0.3]), np.array([1.0, 2.0, 0.5])
    for face in FACES:
        o, u, v, d = box_face_axes(c, s, face)
        n = np.cross(u, v)
        axis = int(np.argmax(np.abs(n)))
        outward = np.sign(n[axis])
        assert np.isclose(abs(n[axis]), np.prod(s) / s[axis]) and np.dot(d, n) < 0
        relief = Relief(
            color=np.zeros((2, 2, 3), np.float32),
            depth=np.zeros((2, 2), np.float32),
            origin=o,
            u_axis=u,
            v_axis=v,
            depth_axis=d,
        )
        out = c.copy()
        out[axis] += outward * (s[axis] / 2 + 1.0)
        assert face_warp(relief, out) is not None
        assert face_warp(relief, c) is None  # from the centre, every face is seen from behind


def test_mesh_depth_is_analytic(tmp_path: Path) -> None:
    """A [[mesh]] writes its true eye-space depth beside the reliefs."""
    quad = trimesh.Trimesh(
        vertices=[[-1, -1, 0.2], [1, -1, 0.2], [1, 1, 0.2], [-1, 1, 0.2]],
        faces=[[0, 1, 2], [0, 2, 3]],
    )
    _colored(quad, (100, 100, 100)).export(tmp_path / "q.ply")
    (tmp_path / "s.toml").write_text('[[mesh]]\nfile = "q.ply"\n', encoding="utf-8")
    scene = load_scene(tmp_path / "s.toml")
    cam = _cam((0.5, -1.5, 1.4), target=(0, 0, 0.2), n=128)
    (frame,) = _frames(scene, cam, methods=("offset",))
    dirs, eye = cam.pixel_rays()
    lam = (0.2 - eye[2]) / dirs[:, :, 2]
    truth = lam * (dirs @ cam.forward())
    got = np.isfinite(frame.eye_depth)
    assert got.mean() > 0.3
    rel = np.abs(frame.eye_depth[got] - truth[got]) / truth[got]
    assert rel.max() <= 1e-4


def test_rotated_object_matches_its_rotated_mesh(tmp_path: Path) -> None:
    """rotation = [rx, ry, rz] turns the box and its faces about the centre; the ground-truth
    mesh is turned the same way, and the two agree (and differ from the unturned box)."""
    box = trimesh.creation.box(extents=(0.9, 0.5, 0.35))
    box.visual.vertex_colors = np.tile([70, 160, 210, 255], (len(box.vertices), 1))
    box.export(tmp_path / "b.ply")
    bake(tmp_path / "b.ply", tmp_path / "baked", 128)
    for name, rot in (("turned", "[20.0, 10.0, 35.0]"), ("straight", "[0.0, 0.0, 0.0]")):
        (tmp_path / f"{name}.toml").write_text(
            f'[[object]]\ntextures = "baked"\ncenter = [0.2, -0.1, 0.4]\nsize = [0.9, 0.5, 0.35]\n'
            f"rotation = {rot}\n",
            encoding="utf-8",
        )
    turned, straight = load_scene(tmp_path / "turned.toml"), load_scene(tmp_path / "straight.toml")
    texel = 0.9 / 128
    for eye in ((1.6, -1.2, 1.3), (-1.0, -1.5, 0.9), (0.4, 1.4, 1.8)):
        cam = _cam(eye, target=(0.2, -0.1, 0.4), n=256)
        relief, mesh = _frames(turned, cam)
        (other,) = _frames(straight, cam, methods=("offset",))
        a, b, c = (np.isfinite(f.eye_depth) for f in (relief, mesh, other))
        assert np.sum(a ^ b) / np.sum(a | b) <= 0.02
        both = a & b
        assert np.sqrt(np.mean((relief.eye_depth[both] - mesh.eye_depth[both]) ** 2)) <= texel
        assert np.sum(c ^ b) / np.sum(c | b) > 0.1  # without the turn it is another box


def test_the_rescue_closes_the_silhouette_and_can_be_turned_off(sphere: Path) -> None:
    """From a corner, the sphere's faces fold over in their first pass: without the rescue
    a crescent of the ball is missing (over 1 % of it), with it the silhouette is within
    the 1 % target — for the CPU's pre-warp and the GPU's alike, which draw the same
    pixels; `--no-rescue` reaches the renderer, and the frame's stage times say what ran."""
    from viewer.cli.main import build_parser
    from viewer.cli.option_groups import shading_settings

    scene = load_scene(sphere)
    cam = _cam(np.array([1.0, 1.0, 1.0]) / np.sqrt(3) * 2.25)
    truth, _ = _analytic_sphere(cam)
    r = Renderer(scene_ctx())
    r.set_scene(scene)
    t = OffscreenTarget(scene_ctx(), cam.width, cam.height)
    try:
        missing, drawn, stats = {}, {}, {}
        for method in ("offset", "offset-gpu"):
            for rescue in (True, False):
                s = RenderSettings(method=method, rescue=rescue)
                f = render_frame(r, t, cam, LIGHT, s, BLACK)
                drawn[method, rescue], stats[method, rescue] = np.isfinite(f.eye_depth), f.stats
                missing[method, rescue] = np.sum(truth & ~drawn[method, rescue]) / np.sum(truth)
    finally:
        t.release()
        r.release()
    for method in ("offset", "offset-gpu"):
        assert missing[method, False] > 0.01 and missing[method, True] < 0.005, missing
    assert np.mean(drawn["offset", True] != drawn["offset-gpu", True]) <= 1e-4
    # The CPU's stages are parts of its pre-warp; the rescue's only when it ran; the GPU's
    # pre-warp has none of them.
    for rescue in (True, False):
        st = stats["offset", rescue]
        assert st.pass1_ms > 0.0 and st.pass2_ms > 0.0
        assert st.pass1_ms + st.pass2_ms + st.rescue_ms <= st.prewarp_ms
        assert (st.rescue_ms > 0.0) == rescue
        gpu = stats["offset-gpu", rescue]
        assert gpu.pass1_ms == gpu.pass2_ms == gpu.rescue_ms == 0.0 < gpu.prewarp_ms
    args = build_parser().parse_args(["render", str(sphere), "--out", "x.png", "--no-rescue"])
    assert shading_settings(args)["rescue"] is False


FIGURE = paths.OBJECTS["figure"].parent


def _figure_errors(scene, settings: RenderSettings) -> tuple[float, float]:
    """Means over the 26 view-cube directions of the fraction of pixels (of the union of
    both coverages) the object misses, and of those it draws at a depth off the mesh's by
    more than 0.01 (2.4 depth texels): a skin, or a surface where another should be."""
    lo, hi = scene.bounds()
    c = (lo + hi) / 2
    r = Renderer(scene_ctx())
    r.set_scene(scene)
    t = OffscreenTarget(scene_ctx(), 256, 256)
    miss, wrong = [], []
    try:
        for d in DIRECTIONS:
            cam = _cam(c + d * 2.8, target=c, n=256)
            got, truth = (
                render_frame(r, t, cam, LIGHT, s, BLACK).eye_depth
                for s in (settings, RenderSettings(method="mesh"))
            )
            a, b = np.isfinite(got), np.isfinite(truth)
            both = a & b
            off = np.abs(np.where(both, got, 0.0) - np.where(both, truth, 0.0)) > 0.01
            union = np.sum(a | b)
            miss.append(np.sum(b & ~a) / union)
            wrong.append(np.sum(off) / union)
    finally:
        t.release()
        r.release()
    return float(np.mean(miss)), float(np.mean(wrong))


def test_the_joining_slope_keeps_steep_surfaces_and_grows_no_skins(tmp_path: Path) -> None:
    """The bundled figure (collar, ring, arms, a hole through the base; four layers) against
    its mesh, 256² views from the 26 view-cube directions: joining every neighbour grows
    skins (measured 23.5 % of pixels at a wrong depth); the default slope (12 texel widths
    per texel) grows none (1.7 %; 0.39 % with contours by ray) and keeps steep surfaces
    whole that slope 3 — the old default — breaks into lone samples (missing 0.75 → 0.98 %,
    wrong depth 1.7 → 2.2 %, in the warp's own coverage). With contours by ray the rays
    close the gaps between lone samples: missing 0.34 % at either slope when they searched
    within four texels of the samples, 0.28 and 0.26 % within eight (their reach since
    2026-12-24, which closes more of slope 3's gaps); wrong depth 0.29 → 0.39 %."""
    default = load_scene(FIGURE / "object.toml")
    toml = (FIGURE / "object.toml").read_text()
    steep = tmp_path / "object.toml"
    steep.write_text(
        toml.replace('textures = "."', f'textures = "{FIGURE.as_posix()}"\njoin_slope = 3').replace(
            'mesh = "../figure.ply"', f'mesh = "{(FIGURE.parent / "figure.ply").as_posix()}"'
        )
    )
    miss, wrong = _figure_errors(default, RenderSettings())
    _, wrong_all = _figure_errors(default, RenderSettings(join_threshold=np.inf))
    miss_3, wrong_3 = _figure_errors(load_scene(steep), RenderSettings())
    assert wrong <= 0.01 and wrong_all >= 20 * wrong, (wrong, wrong_all)
    assert wrong_3 >= 1.15 * wrong and miss <= 0.012 and miss <= miss_3 + 5e-4, (
        wrong,
        wrong_3,
        miss,
    )
    # The lone samples show most in the warp's own coverage: a contour pixel's ray meets
    # their sheets between them (with it, wrong depth 0.53 % at slope 12, 0.65 at slope 3;
    # missing 0.52 and 0.55 %).
    warp = RenderSettings(sheet_contours=False)
    miss_w, wrong_w = _figure_errors(default, warp)
    miss_3w, wrong_3w = _figure_errors(load_scene(steep), warp)
    assert miss_3w >= 1.15 * miss_w and wrong_3w >= wrong_w + 0.003, (miss_w, miss_3w, wrong_w)


@pytest.mark.parametrize("direction", [(1.0, 1.0, 1.0), (1.0, -0.6, 0.4)])
def test_overlapping_faces_do_not_flicker(sphere: Path, direction) -> None:
    """Where an object's faces overlap they rebuild the same surface within a fraction of a
    texel, and the picture must not depend on which one wins the depth test. Lit by each
    face's own plane (the paper's per-quad Gouraud) a one-colour ball was a speckle of
    its faces' colours; lit by its baked normals it is one smooth surface: within a few
    levels of the mesh's own Gouraud shading, with no pixel unlike all eight neighbours."""
    from relief_core.tools.viewsphere import speckles

    scene = load_scene(sphere)
    cam = _cam(np.array(direction) / np.linalg.norm(direction) * 2.25)
    relief, mesh = _frames(scene, cam, mode="gouraud")
    both = np.isfinite(relief.eye_depth) & np.isfinite(mesh.eye_depth)
    inside = both & ~dilate(~both, 2)
    diff = np.abs(relief.color.astype(int) - mesh.color.astype(int)).max(axis=2)[inside]
    assert np.percentile(diff, 99) <= 6 and np.mean(diff) <= 1.5, (
        np.percentile(diff, 99),
        diff.mean(),
    )
    assert not speckles(relief.color, mesh.color, both).any()
