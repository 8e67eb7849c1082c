"""Relief objects as a user flies around them: every face shows what the eye can see of its
surface (from inside its slab too), later layers hold the undercuts, one surface has one
look whichever face drew it — each against the mesh an object was baked from, or the
analytic geometry of a made shape."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from helpers import dilate, relief

from relief_core.bake import bake
from relief_core.camera import default_camera_spec, make_camera
from relief_core.errors import InputError
from relief_core.metrics import compare
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec, Light
from relief_core.scene_file import load_scene
from relief_core.tools import paths, shapes
from relief_core.tools.viewsphere import (
    Direction,
    measure_sphere,
    scene_texel,
    sphere_camera,
    sphere_directions,
)

LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))
BLACK = np.zeros(3)
ASSETS = paths.ASSETS / "objects"
FIGURE, BLOB = ASSETS / "figure" / "object.toml", ASSETS / "blob" / "object.toml"


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """Made shapes baked once: name → object.toml, by layer count."""
    root = tmp_path_factory.mktemp("shapes")
    out = {}
    for name, make, layers in (
        ("ledge", shapes.ledge_box, 1),
        ("ringpost", shapes.ring_on_post, 1),
        ("ringpost", shapes.ring_on_post, 3),
        ("rod", shapes.rod_on_post, 1),
        ("cup", shapes.thin_cup, 3),
        ("table", shapes.table, None),
    ):
        make().export(root / f"{name}.ply")
        out[name, layers] = bake(root / f"{name}.ply", root / f"{name}{layers}", 256, layers=layers)
    return out


def _frames(ctx, scene, camera, settings):
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, camera.width, camera.height)
    try:
        return [render_frame(r, t, camera, LIGHT, s, BLACK) for s in settings]
    finally:
        t.release()
        r.release()


def _with_mesh(ctx, scene, directions, mode, light=LIGHT, size=256):
    """`offset`'s frame and the mesh's from each of the directions (size²), in turn."""
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, size, size)
    try:
        for d in directions:
            cam = sphere_camera(scene, d, (size, size))
            yield tuple(
                render_frame(r, t, cam, light, RenderSettings(mode=mode, method=m), BLACK)
                for m in ("offset", "mesh")
            )
    finally:
        t.release()
        r.release()


def _eye_level(elevation: float, azimuth: float) -> Direction:
    e, a = math.radians(elevation), math.radians(azimuth)
    v = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    return Direction(v, azimuth, elevation)


@pytest.mark.parametrize("elevation", [0.0, 5.0, 15.0])
def test_a_ledge_seen_at_eye_level_shows_its_top(gl_ctx, baked, elevation: float) -> None:
    """A low block beside a tall one, seen from the low block's side with the eye below the
    tall block's top (at 0° and 5°; at 15° just above it): the ledge's top — captured only
    by the box's top face, which the eye is under — is drawn where the analytic ray-plane
    intersection puts it, at its depth."""
    scene = load_scene(baked["ledge", 1])
    texel = 0.8 / 256
    for azimuth in (-25.0, 0.0, 25.0):
        cam = sphere_camera(scene, _eye_level(elevation, azimuth), (256, 256))
        # Below the tall block's top (inside the top face's slab), but at 15°, just above.
        assert (cam.eye[2] < 0.8) == (elevation < 15.0)
        (frame,) = _frames(gl_ctx, scene, cam, [RenderSettings(mode="color")])
        dirs, eye = cam.pixel_rays()
        lam = (0.3 - eye[2]) / dirs[:, :, 2]  # the ledge's top: z = 0.3, x in [0, 0.4]
        hit = eye + lam[:, :, None] * dirs
        top = (lam > 0) & (hit[:, :, 0] > 0) & (hit[:, :, 0] < 0.4) & (np.abs(hit[:, :, 1]) < 0.3)
        inner = top & ~dilate(~top, 1)
        truth = lam * (dirs @ cam.forward())
        assert inner.sum() > (30 if elevation == 0.0 else 300)
        drawn = np.isfinite(frame.eye_depth) & (np.abs(frame.eye_depth - truth) <= 2 * texel)
        assert np.mean(drawn[inner]) >= 0.99, (azimuth, np.mean(drawn[inner]))


@pytest.mark.parametrize("eye", [(-0.6, -1.2, 0.435), (0.5, -1.3, 0.43), (0.9, -1.0, 0.436)])
def test_a_round_underside_at_eye_level_stays_on_its_surface(gl_ctx, baked, eye) -> None:
    """A round rod across a post, the eye a hair under the rod (inside the box's bottom
    face's slab, so that face is warped onto a neighbour's plane, whose rays the planes of
    the rod's underside nearly contain): no pixel is drawn in front of the mesh by more
    than four texels — a pixel's point stays near its own sample (it was put up to the eye
    along the grazing ray: 58–78 such pixels along the rod from these eyes; now 5–10)."""
    scene = load_scene(baked["rod", 1])
    texel = 0.8 / 256
    spec = CameraSpec(np.array(eye), np.array([0, 0, 0.47]), np.array([0, 0, 1.0]), 35.0)
    cam = make_camera(spec, 256, 256)
    offset, mesh = _frames(
        gl_ctx, scene, cam, [RenderSettings(mode="color", method=m) for m in ("offset", "mesh")]
    )
    both = np.isfinite(offset.eye_depth) & np.isfinite(mesh.eye_depth)
    assert both.sum() > 8000
    gap = np.subtract(mesh.eye_depth, offset.eye_depth, out=np.zeros(both.shape), where=both)
    front = gap > 4 * texel
    assert front.sum() <= 20, int(front.sum())


@pytest.mark.parametrize(
    ("value", "geometry"), [("geometry", True), ("texture", False), (None, False)]
)
def test_an_objects_colors_say_where_they_came_from(tmp_path, value, geometry) -> None:
    """`colors` (as the bake records it, or the [[object]]'s own): "geometry" — the mesh's
    own colours, which a contour pixel reads at level 0 — or "texture", mip-mapped as the
    mesh reads its texture there; a folder from before (no `colors`) is "texture". Any other
    value is one line naming the key."""
    folder = tmp_path / "fig"
    shutil.copytree(ASSETS / "figure", folder)
    toml = folder / "object.toml"
    text = toml.read_text().replace('"../figure.ply"', f'"{(ASSETS / "figure.ply").as_posix()}"')
    line = 'colors = "geometry"   # the mesh\'s own colours (no colour texture)\n'
    assert line in text
    toml.write_text(text.replace(line, "" if value is None else f'colors = "{value}"\n'))
    faces = load_scene(toml).objects[0].faces
    assert all(f.geometry_colors == geometry for f in faces)
    toml.write_text(text.replace(line, 'colors = "shiny"\n'))
    with pytest.raises(InputError) as e:
        load_scene(toml)
    assert "colors" in str(e.value) and "'geometry', 'texture'" in str(e.value)
    assert "\n" not in str(e.value)


def _against_mesh(ctx, scene, eye, target, texel, **settings):
    """Missing, extra and wrong-depth (over two texels off) pixels of `offset` against the
    mesh from one eye, as fractions of what either covers."""
    spec = CameraSpec(np.array(eye, float), np.array(target, float), np.array([0, 0, 1.0]), 35.0)
    offset, mesh = _frames(
        ctx,
        scene,
        make_camera(spec, 256, 256),
        [RenderSettings(mode="color", **settings), RenderSettings(mode="color", method="mesh")],
    )
    a, b = np.isfinite(offset.eye_depth), np.isfinite(mesh.eye_depth)
    both, union = a & b, max(int((a | b).sum()), 1)
    off = np.abs(np.where(both, offset.eye_depth, 0.0) - np.where(both, mesh.eye_depth, 0.0))
    return (b & ~a).sum() / union, (a & ~b).sum() / union, (both & (off > 2 * texel)).sum() / union


# Eyes a hair above the ledge's top (z = 0.3), which they see edge on, beside the tall block.
LEDGE_EDGE_ON = [(1.3, -0.8, 0.31), (1.4, -0.3, 0.32), (1.2, 0.8, 0.33), (1.5, -0.6, 0.305)]


@pytest.mark.parametrize("eye", LEDGE_EDGE_ON)
def test_a_step_seen_edge_on_ends_where_the_mesh_does(gl_ctx, baked, eye) -> None:
    """The ledge's top seen edge on, the tall block's wall rising behind it: a contour pixel's
    own ray decides against the face's sheets (sheet_refine.glsl), so the step's edge lies
    where the mesh's does — no pixel of the wall drawn over the ledge's edge, none of the
    ledge's top drawn in front of the wall. Measured, extra + wrong depth: 0.00–0.14 % of
    the pixels; with the contours where the warp's canvas texels end, 0.28–0.58 %."""
    scene = load_scene(baked["ledge", 1])
    texel = 0.8 / 256
    missing, extra, wrong = _against_mesh(gl_ctx, scene, eye, (0, 0, 0.35), texel)
    assert extra + wrong <= 0.002 and missing <= 0.004, (missing, extra, wrong)
    _, extra_w, wrong_w = _against_mesh(
        gl_ctx, scene, eye, (0, 0, 0.35), texel, sheet_contours=False
    )
    assert extra_w + wrong_w >= 0.0025, (extra_w, wrong_w)


@pytest.mark.parametrize(
    "eye", [(0.9, -0.7, 0.7), (1.0, 0.2, 0.45), (0.3, -1.0, 0.5), (0.7, -0.7, 1.0)]
)
def test_a_thin_rim_grows_no_fringe(gl_ctx, baked, eye) -> None:
    """A thin-walled cup (three layers, for its inside) from around and above: its rim and
    the wall's far side stay the mesh's width — where the warp left a contour at the edge
    of its canvas texel, a thin part grew by a pixel either side. Measured, extra / wrong
    depth: at most 0.19 / 0.12 % of the pixels; with the warp's contours up to 0.86 /
    1.19 %."""
    scene = load_scene(baked["cup", 3])
    texel = 0.56 / 256
    missing, extra, wrong = _against_mesh(gl_ctx, scene, eye, (0, 0, 0.25), texel)
    assert missing <= 0.003 and extra <= 0.003 and wrong <= 0.0025, (missing, extra, wrong)
    _, extra_w, wrong_w = _against_mesh(
        gl_ctx, scene, eye, (0, 0, 0.25), texel, sheet_contours=False
    )
    assert extra_w + wrong_w >= 0.002, (extra_w, wrong_w)


@pytest.mark.parametrize("eye", [(-0.6, -1.2, 0.435), (-0.9, -0.9, 0.3), (-1.0, -0.6, 0.7)])
def test_where_faces_meet_nothing_behind_shows_through(gl_ctx, baked, eye) -> None:
    """The rod across the post, from beside: inside the mesh's coverage (a pixel whose
    eight neighbours the mesh covers too), every pixel is drawn — where the rod's end meets
    the post's side and along the post's corners, two faces' surfaces meet and each must
    reach the edge. Measured: 30, 18 and 28 such holes from these eyes, a crescent under
    the rod's end and single pixels along the corners; with contours by ray 88, 5 and 26,
    the first a one-pixel crack down the post's two front corners, where each face's sheet
    ends half a texel beyond its last texel centres; with the sheets' skirts
    (sheet_refine.glsl) 1, 3 and 4 — a short row where the rod's top meets the post; with
    the contour samples' halo 1, 2 and 3. That row is the post's wall, seen past the rod's
    top, where it runs into the rod: it ends where it meets it (edge_reach's concave ends),
    up to a texel past its last centre, and brims written into the empty canvas texels past
    its last sample (step_brims) and met beside where the ray reaches its depth
    (sheet_refine.glsl's beside_brim) hold it there: 0, 1 and 1 (1, 2 and 5 with the ends
    alone; 0, 1 and 2 without beside_brim)."""
    scene = load_scene(baked["rod", 1])
    spec = CameraSpec(np.array(eye), np.array([0, 0, 0.3]), np.array([0, 0, 1.0]), 35.0)
    offset, mesh = _frames(
        gl_ctx,
        scene,
        make_camera(spec, 256, 256),
        [RenderSettings(mode="color", method=m) for m in ("offset", "mesh")],
    )
    drawn = np.isfinite(mesh.eye_depth)
    inside = drawn.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inside &= np.roll(drawn, (dy, dx), (0, 1))
    holes = inside & ~np.isfinite(offset.eye_depth)
    assert holes.sum() <= 1, int(holes.sum())


def test_a_sharp_edge_two_faces_share_shows_nothing_behind(gl_ctx) -> None:
    """The figure's ring, a flat top on a vertical outer wall, from eye level: the side
    faces hold the wall, the top face the top, and the edge between them lies anywhere
    between two texel centres, where each face's sheet ends half a texel beyond its last:
    both ended short, and a dotted crack along the edge showed the body behind or nothing.
    An edge's skirt reaches to the next texel centre where the sheet faces the face there
    (sheet_refine.glsl, edge_skirt). Measured, pixels inside the mesh's coverage (all eight
    neighbours covered) that the object misses, over these twelve directions: 66 with
    skirts of a texel's depth, 18 now."""
    scene = load_scene(FIGURE)
    views = [_eye_level(0.0, a) for a in (0.0, 45.0, 135.0, 180.0, 225.0, 315.0)]
    views += [_eye_level(5.0, a) for a in (30.0, 90.0, 150.0, 210.0, 270.0, 330.0)]
    holes = 0
    for offset, mesh in _with_mesh(gl_ctx, scene, views, "color"):
        inside = ~dilate(~np.isfinite(mesh.eye_depth), 1)
        holes += int((inside & ~np.isfinite(offset.eye_depth)).sum())
    assert holes <= 30, holes


@pytest.mark.parametrize("azimuth", [45.0, 135.0, 225.0, 315.0])
def test_a_slabs_edge_seen_from_its_side_has_no_dotted_gaps(gl_ctx, baked, azimuth) -> None:
    """The table from eye level, across a corner: the top's long edges are a row of pixels
    where each face's last samples of the slab land far apart in its canvas (the warp
    stretches the sheet's end along the ray), and a pixel whose four canvas texels are all
    empty was missing though its ray meets the sheet a canvas texel on: a dotted line along
    the edge. The halo of contour samples (sheet_refine.glsl's contour_samples) closes it.
    Measured, pixels the mesh has and the object misses: 0.61–0.65 % without the halo,
    0.48–0.52 % with it."""
    scene = load_scene(baked["table", None])
    (direction,) = (
        d for d in sphere_directions(50, (0.0,)) if d.elevation == 0 and d.azimuth == azimuth
    )
    offset, mesh = _frames(
        gl_ctx,
        scene,
        sphere_camera(scene, direction, (256, 256)),
        [RenderSettings(mode="color", method=m) for m in ("offset", "mesh")],
    )
    a, b = np.isfinite(offset.eye_depth), np.isfinite(mesh.eye_depth)
    missing = float((b & ~a).sum() / (a | b).sum())
    assert missing <= 0.0056, missing


@pytest.mark.parametrize("elevation", [5.0, 20.0])
def test_an_objects_own_colours_are_read_where_its_rays_land(gl_ctx, tmp_path, elevation) -> None:
    """A slab of eight bars, brown and white by turns (per-vertex colours, as the figure's),
    seen at a grazing angle: a pixel's footprint on the top face runs over many texels,
    and a mip-mapped read of the colours blended the bars, where the mesh shows each bar's
    own colour. They are read at level 0, as the bake recorded them. Measured, the largest
    channel's error where both cover, mean over the pixels: 1.1–1.9 levels of 255, 5.6–10.5
    mip-mapped."""
    bars = []
    for i in range(8):
        bar = trimesh.creation.box(extents=(0.1, 0.8, 0.1))
        bar.apply_translation([-0.35 + 0.1 * i, 0, 0])
        bars.append(bar)
    shapes._painted(
        bars, [(0.8, 0.8, 0.8) if i % 2 else (0.5, 0.2, 0.05) for i in range(8)]
    ).export(tmp_path / "bars.ply")
    scene = load_scene(bake(tmp_path / "bars.ply", tmp_path / "bars", 128, layers=1))
    offset, mesh = _frames(
        gl_ctx,
        scene,
        sphere_camera(scene, _eye_level(elevation, 30.0), (256, 256)),
        [RenderSettings(mode="color", method=m) for m in ("offset", "mesh")],
    )
    both = np.isfinite(offset.eye_depth) & np.isfinite(mesh.eye_depth)
    error = np.abs(offset.color[..., :3].astype(int) - mesh.color[..., :3].astype(int)).max(axis=2)
    assert error[both].mean() <= 3.0, error[both].mean()


@pytest.mark.parametrize("direction", [(10.0, 10.0), (-10.0, 10.0), (15.0, 5.0)])
def test_a_crease_is_one_face_or_the_other_never_between(gl_ctx, tmp_path, direction) -> None:
    """A cube turned 45° in its box, so that each box face sees two of its faces meeting
    at a vertical edge, in `normal` mode lit from the eye: the edge is a crease, where the
    mesh's normal is one face's or the other's. The bilinear normal across it turned half
    way, toward the eye and the light, and caught the highlight: a bright line down each
    edge (19–51 pixels brighter than the mesh by over 30 levels). Each pixel takes the
    normal of the texel whose tangent plane it lies on (sheet_refine.glsl, crease_at):
    0–1. The edge skirts (edge_skirt) added 5 and 7 from 10° up, none on the crease: along
    the top's front edge, where the top face's contours fall a pixel row short at that
    grazing angle, the side face's wall skirt fills what were holes with the wall's shade
    where the mesh's pixel centre meets the top."""
    azimuth, elevation = direction
    cube = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    cube.apply_transform(trimesh.transformations.rotation_matrix(math.radians(45), [0, 0, 1]))
    shapes._painted([cube], [(0.6, 0.4, 0.3)]).export(tmp_path / "cube.ply")
    scene = load_scene(bake(tmp_path / "cube.ply", tmp_path / "cube", 128, layers=1))
    view = _eye_level(elevation, azimuth)
    ((offset, mesh),) = _with_mesh(gl_ctx, scene, [view], "normal", Light(direction=view.vector))
    both = np.isfinite(offset.eye_depth) & np.isfinite(mesh.eye_depth)
    lum = [f.color[..., :3].astype(int).mean(axis=2) for f in (offset, mesh)]
    bright = int(((lum[0] - lum[1] > 30) & both).sum())
    assert bright <= 8, bright


@pytest.mark.parametrize("turned, most", [(True, 40), (False, 100)])
def test_where_two_parts_meet_a_pixel_has_one_parts_colour(gl_ctx, tmp_path, turned, most) -> None:
    """A red cube with a blue bar through its corner (per-vertex colours, one per part),
    from the 26 view-cube directions: the mesh's pixel is red or blue. Turned 30°, the bar's
    faces meet the cube's at creases; upright, the bar stands out of the cube's faces by
    less than the joining threshold, a step with the same normal either side. A bilinear read
    of the colours there drew purple; the texel of the plane the point lies on gives one
    part's colour (sheet_refine.glsl, crease_at). Measured, pixels where both cover of
    neither colour (over 40 levels off both), turned / upright: 749 / 954 before, 412 / 954
    with the creases, 194 / 22 with the steps too, 2 / 21 with each side of an edge between
    two parts' colours within a cell reading its own part's texels (parted_read)."""
    red, blue = np.array([200, 60, 40]), np.array([40, 60, 200])
    cube = trimesh.creation.box(extents=(0.6, 0.6, 0.6))
    cube.visual.vertex_colors = np.tile([*red, 255], (len(cube.vertices), 1))
    bar = trimesh.creation.box(extents=(0.2, 0.2, 0.5))
    if turned:
        bar.apply_transform(trimesh.transformations.rotation_matrix(math.radians(30), [1, 1, 0]))
    bar.apply_translation([0.25, 0.1, 0.2])
    bar.visual.vertex_colors = np.tile([*blue, 255], (len(bar.vertices), 1))
    trimesh.util.concatenate([cube, bar]).export(tmp_path / "parts.ply")
    scene = load_scene(bake(tmp_path / "parts.ply", tmp_path / "parts", 128, layers=1))
    neither = 0
    for offset, mesh in _with_mesh(gl_ctx, scene, sphere_directions(26), "color"):
        both = np.isfinite(offset.eye_depth) & np.isfinite(mesh.eye_depth)
        c = offset.color[..., :3].astype(int)
        off = (np.abs(c - red).max(axis=2) > 40) & (np.abs(c - blue).max(axis=2) > 40)
        neither += int((off & both).sum())
    assert neither <= most, neither


def _ball(tmp_path):
    """A ball (an icosphere of radius 0.5, one colour) baked with 128² faces, one layer."""
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    ball.visual.vertex_colors = np.tile([200, 120, 60, 255], (len(ball.vertices), 1))
    ball.export(tmp_path / "ball.ply")
    return load_scene(bake(tmp_path / "ball.ply", tmp_path / "ball", 128, layers=1))


def test_where_two_faces_draw_a_ball_the_more_frontal_one_wins(gl_ctx, tmp_path) -> None:
    """A ball (an icosphere, 128² faces) from the 26 view-cube directions. Seen along a box
    edge, two faces draw most of it, each seeing half of it steeply — sampled many times
    more coarsely than the other, its point that much off — so the depth test pushes each
    face's point back by 1/|cos| − 1 texels of the angle between the surface (its normal
    map) and the face. Pixels over two texels off the mesh's depth, from the 12 edge
    directions: 0.52–0.54 % when the push was at most a texel (1 − |cos|, from the points'
    screen derivatives), now 0.20–0.22 %; over all 26, 0.87 → 0.58 % mean."""
    scene = _ball(tmp_path)
    result = _sphere(gl_ctx, scene, ["offset"], count=26, size=192)["offset"]
    assert result.summary()["wrong_depth_mean"] <= 0.007, result.summary()
    edges = [
        v.wrong_depth
        for v in result.views
        if abs(round(v.elevation)) == 45
        or (round(v.elevation) == 0 and round(v.azimuth) % 90 == 45)
    ]
    assert len(edges) == 12 and max(edges) <= 0.003, edges


@pytest.mark.parametrize(
    "azimuth, elevation", [(0, 0), (90, 0), (180, 0), (270, 0), (0, 90), (0, -90)]
)
def test_a_ray_that_grazes_a_sheets_ridge_meets_it(gl_ctx, tmp_path, azimuth, elevation) -> None:
    """A ball (an icosphere, 128² faces) seen straight along a box axis: near its silhouette
    the side faces see it steeply, and a pixel's ray grazes their sheets. Within a texel's
    square the sheet is bilinear in each quarter and kinks on the lines through the texel
    centre, so a ray above it at both ends of the square may dip under it at a ridge there
    and out again. Looked for only at the two ends, such a ray went on and met the sheet
    further along, behind the mesh's point (sheet_refine.glsl, dip_crossing). Measured,
    pixels over two texels off the mesh's depth: 16 from each of these six directions
    before, 8 now."""
    scene = _ball(tmp_path)
    view = _eye_level(elevation, azimuth)
    ((offset, mesh),) = _with_mesh(gl_ctx, scene, [view], "color", size=192)
    both = np.isfinite(offset.eye_depth) & np.isfinite(mesh.eye_depth)
    off = np.abs(offset.eye_depth[both] - mesh.eye_depth[both])
    wrong = int((off > 2 * scene_texel(scene)).sum())
    assert wrong <= 12, wrong


def _sphere(ctx, scene, methods, count=50, size=256, elevations=(0.0, 5.0, 10.0, 15.0), **settings):
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, size, size)

    def frame(camera, method):
        s = RenderSettings(mode="color", method=method, **settings)
        f = render_frame(r, t, camera, LIGHT, s, BLACK)
        return f.color, f.eye_depth

    try:
        return measure_sphere(
            scene, sphere_directions(count, elevations), (size, size), frame, methods
        )
    finally:
        t.release()
        r.release()


def test_a_lone_texels_sheet_lies_on_its_tangent_plane(gl_ctx) -> None:
    """The blob from the 26 view-cube directions: where its surface turns away from a face
    (its silhouettes, seen from the side faces' slabs), the face's texels are joined to no
    neighbour, and a contour pixel's ray meets each on the surface's tangent plane there
    (normals.depth_slopes), not on a flat tread at its depth, whose edge stood out past the
    mesh's contour. Measured, extra pixels: 0.07 % of the pixels mean; 0.13 % with flat
    treads."""
    (result,) = _sphere(gl_ctx, load_scene(BLOB), ["offset"], 26).values()
    extra = float(np.mean([v.extra for v in result.views]))
    assert extra <= 0.0010, extra


def test_a_contour_pixel_reaches_the_blobs_silhouette(gl_ctx) -> None:
    """The blob from the 26 view-cube directions: a contour pixel's ray meets a sheet
    that turns away from the face a few texels from the sample the warp put there; searched
    within eight texels of its samples (sheet_refine.glsl's reach) it finds the silhouette
    the mesh has. Measured, missing pixels: 0.025 % of the pixels mean; within four texels
    (the reach before 2026-12-24) 0.045 %."""
    (result,) = _sphere(gl_ctx, load_scene(BLOB), ["offset"], 26).values()
    missing = float(np.mean([v.missing for v in result.views]))
    assert missing <= 0.00035, missing


def test_the_figure_at_eye_level_against_its_mesh(gl_ctx) -> None:
    """The bundled figure from eye-level rings (0°, 5°, 15° above its centre, 8 azimuths
    each): pixels the mesh has and the object misses (the ring's top, the base under the
    ring, the collar's top) stay under 2 % in every direction — they were 8–17 % when only
    faces seen from their capture side were drawn."""
    (result,) = _sphere(
        gl_ctx, load_scene(FIGURE), ["offset"], 26 + 24, elevations=(0.0, 5.0, 15.0)
    ).values()
    rings = [v for v in result.views[26:]]
    assert max(v.missing for v in rings) <= 0.02, [round(v.missing, 4) for v in rings]


def _world_points(frame, cam) -> np.ndarray:
    dirs, eye = cam.pixel_rays()
    along = frame.eye_depth / (dirs @ cam.forward())
    return eye + along[:, :, None] * dirs


def test_layers_hold_the_inside_of_a_ring_and_the_post_under_it(gl_ctx, baked) -> None:
    """A ring around a post, seen from above at 35°: the ring's inner wall and the post
    between the ring and the base are in no face's first layer. With three layers they are
    drawn (at the mesh's depth); with one they are missing."""
    texel = 0.7 / 256
    frac = {}
    for layers in (1, 3):
        scene = load_scene(baked["ringpost", layers])
        got, want = [], []
        for az in (20.0, 140.0, 260.0):
            cam = sphere_camera(scene, _eye_level(35.0, az), (256, 256))
            relief_f, mesh_f = _frames(
                gl_ctx,
                scene,
                cam,
                [RenderSettings(mode="color"), RenderSettings(mode="color", method="mesh")],
            )
            p = _world_points(mesh_f, cam)
            r = np.hypot(p[:, :, 0], p[:, :, 1])
            covered = np.isfinite(mesh_f.eye_depth)
            post = covered & (r < 0.085) & (p[:, :, 2] > 0.42) & (p[:, :, 2] < 0.48)
            wall = covered & (np.abs(r - 0.2) < 0.004) & (p[:, :, 2] > 0.41) & (p[:, :, 2] < 0.49)
            undercut = (post | wall) & ~dilate(~(post | wall), 1)
            with np.errstate(invalid="ignore"):  # (inf − inf where neither has surface)
                ok = np.abs(relief_f.eye_depth - mesh_f.eye_depth) <= 2 * texel
            got.append(ok[undercut])
            want.append(undercut.sum())
        assert min(want) > 50
        frac[layers] = float(np.mean(np.concatenate(got)))
    assert frac[3] >= 0.95 and frac[1] <= 0.05, frac  # measured: 0.969 and 0.012


MODES = ("color", "gouraud", "normal", "reflection", "lightmap")


def test_one_surface_drawn_by_two_faces_looks_the_same(gl_ctx, tmp_path: Path) -> None:
    """A block turned 45° about y: two of its sides are seen equally well by the box's +x
    and top faces. Drawn by one face alone and by the other alone, a pixel of such a side
    has the same colour within 1/255 in every mode — the same colour, normal and light
    whichever face drew it (gouraud too: an object is lit by its baked normals, not by each
    face's own plane, which differ by 90° here) — read from the full maps; mip-mapped, all
    but the pixels next to the block's creases."""
    block = trimesh.creation.box(extents=(0.5, 0.6, 0.5))
    block.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 1, 0]))
    block.visual.vertex_colors = np.tile([170, 120, 80, 255], (len(block.vertices), 1))
    block.export(tmp_path / "b.ply")
    scene = load_scene(bake(tmp_path / "b.ply", tmp_path / "b", 256))
    names = [r.name.split(".")[-1] for r in scene.all_reliefs()]
    only = {f: set(range(len(names))) - {names.index(f)} for f in ("px", "pz")}
    cam = make_camera(
        CameraSpec(
            eye=np.array([1.6, -1.1, 1.5]), target=np.zeros(3), up=np.array([0, 0, 1.0]), fov=40.0
        ),
        256,
        256,
    )
    for mode in MODES:
        for mipmaps in (False, True):
            a, b = _frames(
                gl_ctx,
                scene,
                cam,
                [RenderSettings(mode=mode, hidden=only[f], mipmaps=mipmaps) for f in ("px", "pz")],
            )
            both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
            both &= ~dilate(~both, 2)
            assert both.sum() > 2000, mode
            diff = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)[both]
            if not mipmaps:
                assert diff.max() <= 1, (mode, int(diff.max()), float(np.mean(diff > 1)))
            else:
                # Minified (2.5 texels a pixel here), each face's mip-maps average a crease
                # of the block over their own footprint: next to the creases the normal —
                # and the light — differ (measured: 1 % of the pixels in the lit modes).
                assert np.mean(diff <= 1) >= 0.98, (mode, float(np.mean(diff > 1)))


def test_old_object_folders_load_and_render_as_before(gl_ctx, tmp_path: Path) -> None:
    """A folder baked before layers existed — no `layers` in its object.toml, 8-bit normal
    maps — loads with one layer per face and draws the same pixels as the same folder as
    baked now, their colours within the 8-bit normals' rounding (4/255: the mip-maps of the
    8-bit map round once more) but at a few pixels where the rounded normals tell another
    face to win a depth tie (surface.glsl; one pixel in each mode, 7 and 12/255)."""
    old = tmp_path / "blob"
    shutil.copytree(ASSETS / "blob", old)
    toml = (old / "object.toml").read_text()
    (old / "object.toml").write_text(
        "\n".join(ln for ln in toml.splitlines() if not ln.startswith("layers")).replace(
            '"../blob.ply"', f'"{(ASSETS / "blob.ply").as_posix()}"'
        )
    )
    from relief_core.imageio import read_image, write_image

    for f in ("px", "nx", "py", "ny", "pz", "nz"):
        n = read_image(old / f"{f}_normal.png").pixels
        write_image(old / f"{f}_normal.png", n, dtype="uint8")
    then, now = load_scene(old / "object.toml"), load_scene(BLOB)
    assert then.objects[0].layer_count == 1 and not then.objects[0].layers
    cam = sphere_camera(now, _eye_level(20.0, 30.0), (192, 192))
    for mode, limit in (("color", 4), ("normal", 4)):
        (a,) = _frames(gl_ctx, then, cam, [RenderSettings(mode=mode)])
        (b,) = _frames(gl_ctx, now, cam, [RenderSettings(mode=mode)])
        assert np.array_equal(np.isfinite(a.eye_depth), np.isfinite(b.eye_depth))
        off = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)
        assert np.sum(off > limit) <= 10 and off.max() <= 16, (mode, np.sum(off > limit), off.max())


def test_normals_baked_from_the_mesh_are_read_at_full_resolution(gl_ctx, tmp_path) -> None:
    """The figure's faces hold its mesh's own normals (object.toml: normals = "geometry"):
    read at full resolution, not averaged over a mip level, they light it as its mesh does
    from far away too. Colour PSNR against the mesh in `normal` mode, 320×180 from four
    times the default camera's distance: 26.8 dB, and read as a normal texture
    (mip-mapped) 22.9."""
    folder = tmp_path / "fig"
    shutil.copytree(ASSETS / "figure", folder)
    toml = folder / "object.toml"
    text = toml.read_text().replace('"../figure.ply"', f'"{(ASSETS / "figure.ply").as_posix()}"')
    toml.write_text(text)
    as_texture = tmp_path / "texture.toml"
    as_texture.write_text(
        text.replace('textures = "."', f'textures = "{folder.as_posix()}"').replace(
            'normals = "geometry"', 'normals = "texture"'
        )
    )
    geometry, texture = load_scene(toml), load_scene(as_texture)
    assert all(f.geometry_normals for f in geometry.objects[0].faces)
    assert not any(f.geometry_normals for f in texture.objects[0].faces)
    home = default_camera_spec(geometry)
    spec = CameraSpec(home.target + (home.eye - home.target) * 4, home.target, home.up, home.fov)
    cam = make_camera(spec, 320, 180)
    psnr = []
    for scene in (geometry, texture):
        a, b = _frames(
            gl_ctx,
            scene,
            cam,
            [RenderSettings(mode="normal", method=m) for m in ("offset", "mesh")],
        )
        psnr.append(compare(a.color, a.eye_depth, b.color, b.eye_depth).psnr)
    assert psnr[0] >= psnr[1] + 0.5, psnr


@pytest.mark.parametrize(
    "case",
    [
        "missing layer file",
        "layer count zero",
        "layer count text",
        "no alpha",
        "more than baked",
        "normals unknown",
    ],
)
def test_bad_layer_files_are_one_line_and_exit_2(tmp_path: Path, case: str) -> None:
    folder = tmp_path / "fig"
    shutil.copytree(ASSETS / "figure", folder)
    toml = folder / "object.toml"
    text = toml.read_text().replace('"../figure.ply"', f'"{(ASSETS / "figure.ply").as_posix()}"')
    scene, word = toml, "object.toml"
    if case == "missing layer file":
        (folder / "py_layer2_depth.png").unlink()
        word = "py_layer2_depth.png"
    elif case == "layer count zero":
        text = re.sub(r"(?m)^layers = \d+", "layers = 0", text)
        word = "layers"
    elif case == "layer count text":
        text = re.sub(r"(?m)^layers = \d+", 'layers = "three"', text)
        word = "layers"
    elif case == "normals unknown":
        text = text.replace('normals = "geometry"', 'normals = "smooth"')
        word = "object[0].normals"
    elif case == "no alpha":
        from relief_core.imageio import read_image, write_image

        rgb = read_image(folder / "nz_layer3_color.png").pixels[:, :, :3]
        write_image(folder / "nz_layer3_color.png", rgb, dtype="uint8")
        word = "nz_layer3_color.png"
    else:
        scene = tmp_path / "s.toml"
        scene.write_text(
            f'[[object]]\ntextures = "{folder.as_posix()}"\ncenter = [0, 0, 0]\n'
            "size = [1, 1, 1]\nlayers = 5\n"
        )
        word = "object[0].layers"
    toml.write_text(text)
    out = tmp_path / "o.png"
    r = relief("render", str(scene), "--out", str(out), "--size", "32x32")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and word in lines[0], r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


# Over 50 directions (the view cube and rings at 0–15°), 256² views of 256² faces: the
# fractions each method reached (measured; `relief bench sphere` prints them all), with a
# little room. The targets (0.5 % missing on average, 1.5 % at worst, 0.5 % extra
# and at a wrong depth) are not all met: README, "Relief objects".
LIMITS = {
    # object, method: (missing mean, missing worst, extra mean, wrong-depth mean)
    # (The contour samples traded the figure's missing 0.87 → 0.57 % for extra 0.59 → 0.75 %.)
    # (Depth ties told by the normal maps, steep faces pushed back further: the figure's
    # wrong depth 2.45 → 2.19 %, the blob's 1.22 → 0.88 %.)
    # (Contours by each contour pixel's ray, sheet_refine.glsl: the figure's missing
    # 0.57 → 0.36 %, extra 0.75 → 0.27 %, wrong depth 2.19 → 0.74 %; the blob's extra
    # 0.74 → 0.12 %, wrong depth 0.88 → 0.07 %. software keeps the canvas texels' contours.)
    ("figure", "offset"): (0.005, 0.010, 0.0035, 0.010),
    ("blob", "offset"): (0.0015, 0.004, 0.003, 0.002),
    ("figure", "software"): (0.008, 0.012, 0.0085, 0.024),
    # (software has no normals in colour mode to tell its depth ties by: 1.07 %.)
    ("blob", "software"): (0.002, 0.005, 0.008, 0.012),
    ("blob", "relief-mapping"): (0.004, 0.007, 0.004, 0.003),
    ("blob", "pom"): (0.013, 0.03, 0.002, 0.06),
}


def test_few_lone_pixels_on_the_figure_from_any_direction(gl_ctx) -> None:
    """Lone pixels unlike their eight neighbours and the mesh (viewsphere.speckles), the
    figure in gouraud from 50 directions: where two faces tie in depth they give the same
    colour, so what is left is where no face reaches a sharp edge between two of them and
    the surface behind shows through a pixel (measured 283 over the 50 views without
    mip-maps, about three quarters of them farther than the mesh; lit by each face's own
    plane, as before: 2314). Mip-mapped (the default), 325: on the thin rods a pixel here
    and there reads the normal map a level coarser than its neighbours, brighter. Baked
    with smooth normals where the figure is smooth (every vertex was split before), 369:
    193 of them farther than the mesh, the rest mostly on the rods, whose normals now turn
    around them. With the depth ties told by the normal maps (surface.glsl), 302 (379
    before). With contours by ray, read as the sheet is at a contour (sheet_refine.glsl),
    212 (310 without). With the contour samples' halo (a pixel whose four canvas texels are
    empty searched near the next ones along its ray, sheet_refine.glsl), 182 (216
    without); lit by one side's normal at a crease and with one part's colour where two
    meet (crease_at), and the colours read at level 0, 159; 148 before skirts that reach
    the next texel centre at a sharp edge and each side of an edge between two parts
    reading its own part's colours (edge_skirt, parted_read), 128 with them; 118 with a
    ray that grazes a sheet's ridge meeting it (dip_crossing). 127 with flat sheets ending
    where the box's other faces put their edges (edge_reach.py): the ring's top from 35°
    above, where the read edge falls within a hundredth of a texel of a pixel's centre
    that the mesh has on the ring — the trade for 3 dB of colour (docs/objects.md). 73 with
    a sheet's half-texel brim at a step written into the offset map (step_brims.py) and met
    from outside by a ray that passes over a sharp edge (sheet_refine.glsl); 61 with a
    contour's point found and returned by its ray's walk, not recomputed from its depth;
    50 with a bake whose layers hold no surface inside another part (the arms' inside the
    body, which won depth ties beside where they enter it with the arm's colour)."""
    scene = load_scene(FIGURE)
    from relief_core.tools.viewsphere import speckles

    total = 0
    for a, b in _with_mesh(gl_ctx, scene, sphere_directions(50), "gouraud"):
        both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
        total += int(speckles(a.color, b.color, both).sum())
    assert total <= 54, total


@pytest.fixture(scope="module")
def figure_in_color(gl_ctx) -> list[tuple[Direction, int, int]]:
    """The figure in `color` from the sphere's 50 directions against its mesh (256²): each
    direction's lone pixels (viewsphere.speckles, as `relief bench sphere` counts them) and
    pixels over two texels from the mesh's depth. Rendered once for the tests below."""
    from relief_core.tools.viewsphere import speckles

    scene = load_scene(FIGURE)
    texel = scene_texel(scene)
    directions = sphere_directions(50)
    out = []
    for d, (a, b) in zip(directions, _with_mesh(gl_ctx, scene, directions, "color"), strict=True):
        both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
        off = np.abs(np.where(both, a.eye_depth, 0.0) - np.where(both, b.eye_depth, 0.0))
        out.append((d, int(speckles(a.color, b.color, both).sum()), int((off > 2.0 * texel).sum())))
    return out


def test_a_flat_top_seen_edge_on_is_read_where_its_ray_met_it(figure_in_color) -> None:
    """The figure from the 14 eye-level directions of the sphere, where the ring's flat top
    lies in the plane of the eye: a row of pixels whose rays cross many of the top face's
    texels within a float's rounding of depth. A contour pixel's point recomputed from its
    depth landed tenths of a texel from where the ray's walk had found the ring's edge, in
    the square of the base beyond it, and read the base's brown on the ring (lone pixels 11;
    found and returned by the walk's own parameter, sheet_refine.glsl, 4)."""
    level = [lone for d, lone, _ in figure_in_color if d.elevation == 0.0]
    assert len(level) == 14
    total = sum(level)
    assert total <= 6, total


def test_the_figures_lone_pixels_over_the_sphere_are_at_most_ten(figure_in_color) -> None:
    """Issue 25's target: lone pixels (viewsphere.speckles, as `relief bench sphere` counts
    them: `color`, 256²) over the 50 directions at most 10. Measured 41 before a contour's
    point came from its ray's walk, 28 after; 13 with a bake that holds no surface inside
    another part; 12 with a brim met from outside found by bisection; 8 with that brim
    taken wherever the ray meets a sheet there (not only one within the joining threshold
    of the depth at the crossing): all 8 behind the mesh, the body through the ring's wall
    at its top edge; 0 with the step brims written into empty canvas texels past a sheet's
    last sample too, and up to a texel past its half-texel line (step_brims)."""
    assert len(figure_in_color) == 50
    total = sum(lone for _, lone, _ in figure_in_color)
    assert total <= 10, total


def test_a_curved_walls_top_edge_is_met_above_its_last_row(figure_in_color) -> None:
    """The figure from the sphere's 20 directions at 0° and 5° up: the ring's outer wall,
    seen across a side face's rows, ends at its top edge almost a texel above its last row
    of texel centres (edge_reach.py). A ray that passes over the row's half-texel line
    already under the wall met it in that brim, but the point where, found in one step
    from the depth at the crossing, fell past the line on a curved wall (its depth changes
    along the row) — the wrong side of the texel for its end — and the pixel showed the
    body behind. Found by bisection along the row (sheet_refine.glsl, entry_brim), pixels
    at a wrong depth over these views 842 -> 790."""
    views = [wrong for d, _, wrong in figure_in_color if d.elevation in (0.0, 5.0)]
    assert len(views) == 20
    wrong = sum(views)
    assert wrong <= 815, wrong


@pytest.mark.parametrize("name", ["figure", "blob"])
def test_every_method_against_the_mesh_over_the_sphere(gl_ctx, name: str) -> None:
    """`offset` and `offset-gpu` draw the same pixels (the same warp on the CPU and in
    compute shaders), and so does `software` where `offset` leaves its contours where the
    warp's canvas texels end (`sheet_contours` off: `software`'s warped images carry no
    source coordinates to place a contour pixel's ray by); each, and the peers on the
    smooth blob (on the figure they grow skins across its gaps: they were made for height
    fields), stay within the figures measured against the mesh. `software`'s depths may
    differ a little more: a cross-warped face's point is not kept near its sample
    (relief_offset.frag.glsl), and in `color` mode (no normals warped) its depth ties are
    told by the points' screen derivatives (surface.glsl): on the figure 2.30 % at a wrong
    depth, `offset` 2.19 without its contours by ray; on the blob 1.07 and 0.88."""
    scene = load_scene(FIGURE if name == "figure" else BLOB)
    methods = ["offset", "software", "offset-gpu"] + (
        ["relief-mapping", "pom"] if name == "blob" else []
    )
    results = _sphere(gl_ctx, scene, methods)
    s = {m: results[m].summary() for m in methods}
    warp = _sphere(gl_ctx, scene, ["offset"], sheet_contours=False)["offset"].summary()
    for m, same in (("software", warp), ("offset-gpu", s["offset"])):
        for key in ("missing_mean", "extra_mean", "wrong_depth_mean"):
            tol = 3e-3 if (m, key) == ("software", "wrong_depth_mean") else 2e-4
            assert abs(s[m][key] - same[key]) <= tol, (m, key, s[m][key], same[key])
    for m in methods:
        limits = LIMITS.get((name, m), LIMITS[name, "offset"])
        got = (
            s[m]["missing_mean"],
            s[m]["missing_worst"],
            s[m]["extra_mean"],
            s[m]["wrong_depth_mean"],
        )
        assert all(g <= lim for g, lim in zip(got, limits, strict=True)), (m, got, limits)
