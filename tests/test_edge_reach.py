"""Where an object face's sheets end between texel centres (edge_reach.py), read from the
box's other faces: against a cylinder's analytic edge (a flat top's, and a floor's where the
cylinder stands on it), and in the picture against its mesh."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from relief_core.bake import bake
from relief_core.edge_reach import FAR, exit_reaches, packed
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import Light
from relief_core.scene_file import load_scene
from relief_core.tools.viewsphere import Direction, sphere_camera

RADIUS, HEIGHT = 0.37, 0.5
LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    """A flat-topped cylinder, its top's round edge sharp, baked at 64² (a texel is 1.2 % of
    its width: where between texel centres its sheets end shows)."""
    root = tmp_path_factory.mktemp("cylinder")
    trimesh.creation.cylinder(radius=RADIUS, height=HEIGHT, sections=256).export(root / "c.ply")
    return bake(root / "c.ply", root / "baked", 64, layers=1)


def test_a_flat_tops_round_edge_is_read_where_it_is(cylinder) -> None:
    """The top face's texels at the edge of its disc: the distance from each centre to the
    edge, along each axis, is the circle's (x² + y² = r²), to a few hundredths of a texel —
    read from the side faces, which hold the wall's depth."""
    scene = load_scene(cylinder)
    (obj,) = scene.objects
    group = obj.faces + obj.layers
    (top,) = (r for r in obj.faces if r.name.endswith(".pz"))
    reach = exit_reaches(top, group)
    h, w = top.depth.shape
    texel_u, texel_v = np.linalg.norm(top.u_axis) / w, np.linalg.norm(top.v_axis) / h
    jj, ii = np.mgrid[0:h, 0:w]
    centre = top.origin[:2, None, None] + np.stack(
        [(ii + 0.5) / w * top.u_axis[0], (1 - (jj + 0.5) / h) * top.v_axis[1]]
    )
    x, y = centre
    span_x = np.sqrt(np.maximum(RADIUS**2 - y**2, 0.0))  # the disc's half-width on this row
    span_y = np.sqrt(np.maximum(RADIUS**2 - x**2, 0.0))
    truth = np.stack(
        [
            (span_x - x) / texel_u,
            (span_x + x) / texel_u,
            (span_y + y) / texel_v,
            (span_y - y) / texel_v,
        ],
        axis=2,
    )  # +x, -x, +y (down: -v), -y
    ends = (reach < FAR) & top.mask[..., None]
    assert ends.sum() >= 4 * 20, int(ends.sum())  # the edge texels all round, each way
    # Near where the circle runs along an axis its depth changes fastest across texels;
    # measured there too (a texel is 1/64 of the box), so the tolerance is a twentieth.
    err = np.abs(reach - truth)[ends]
    assert np.percentile(err, 95) <= 0.05 and err.max() <= 0.15, (np.percentile(err, 95), err.max())
    # And packed as the shaders read it, 6 bits a distance.
    code = packed(reach).astype(np.int64)
    back = np.stack([(code >> (6 * k)) & 63 for k in range(4)], axis=2) * (FAR / 63)
    assert np.abs(back - reach).max() <= FAR / 126 + 1e-6


@pytest.fixture(scope="module")
def post_on_floor(tmp_path_factory):
    """A cylinder standing on a square slab, baked at 64²: seen from above, the slab's top
    runs into the cylinder's wall, a nearer part (a concave end)."""
    root = tmp_path_factory.mktemp("post")
    slab = trimesh.creation.box(extents=(1.0, 1.0, 0.1))
    post = trimesh.creation.cylinder(radius=RADIUS, height=HEIGHT, sections=256)
    post.apply_translation([0.0, 0.0, 0.05 + HEIGHT / 2])
    trimesh.util.concatenate([slab, post]).export(root / "p.ply")
    return bake(root / "p.ply", root / "baked", 64, layers=1)


def test_a_floor_ends_where_it_runs_into_a_nearer_part(post_on_floor) -> None:
    """The top face's texels of the slab beside the cylinder, whose neighbour toward it
    holds the cylinder's top: the distance from each centre, along each axis, to where the
    slab's top meets the wall is the circle's — read from the side faces that look along
    that axis, which hold the wall. With only the solid's exits read (a convex end), the
    slab ran on to half a texel past its last centre, under the cylinder's top."""
    scene = load_scene(post_on_floor)
    (obj,) = scene.objects
    (top,) = (r for r in obj.faces if r.name.endswith(".pz"))
    reach = exit_reaches(top, obj.faces + obj.layers)
    h, w = top.depth.shape
    texel_u, texel_v = np.linalg.norm(top.u_axis) / w, np.linalg.norm(top.v_axis) / h
    jj, ii = np.mgrid[0:h, 0:w]
    x = top.origin[0] + (ii + 0.5) / w * top.u_axis[0]
    y = top.origin[1] + (1 - (jj + 0.5) / h) * top.v_axis[1]
    span_x = np.sqrt(np.maximum(RADIUS**2 - y**2, 0.0))
    span_y = np.sqrt(np.maximum(RADIUS**2 - x**2, 0.0))
    truth = np.stack(
        [
            (-span_x - x) / texel_u,
            (x - span_x) / texel_u,
            (y - span_y) / texel_v,
            (-span_y - y) / texel_v,
        ],
        axis=2,
    )  # +x, -x, +y (down: -v), -y: toward the circle from outside it
    floor = top.depth > top.depth.min() + 0.5 * HEIGHT / float(np.linalg.norm(top.depth_axis))
    beside = np.zeros_like(reach, bool)  # the slab's texels whose neighbour that way is the post's
    for k, (oy, ox) in enumerate(((0, 1), (0, -1), (1, 0), (-1, 0))):
        nearer = np.roll(~floor, (-oy, -ox), (0, 1))
        beside[..., k] = floor & nearer & (truth[..., k] >= 0) & (truth[..., k] < 1)
    assert beside.sum() >= 4 * 20, int(beside.sum())
    err = np.abs(reach - truth)[beside]
    assert np.percentile(err, 95) <= 0.05 and err.max() <= 0.15, (np.percentile(err, 95), err.max())


def _views(scene, elevation):
    for azimuth in (20.0, 65.0, 110.0):
        e, a = math.radians(elevation), math.radians(azimuth)
        v = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        yield sphere_camera(scene, Direction(v, azimuth, elevation), (256, 256))


def _top(frame, cam) -> np.ndarray:
    """Pixels whose point lies on the cylinder's top (within a hundredth of its height)."""
    dirs, eye = cam.pixel_rays()
    with np.errstate(invalid="ignore"):
        z = eye[2] + frame.eye_depth / (dirs @ cam.forward()) * dirs[..., 2]
        return np.abs(z - HEIGHT / 2) < 0.01 * HEIGHT


def _top_off_mesh(ctx, scene, elevation) -> int:
    """Pixels that `offset` draws on the cylinder's top and the mesh does not, or the other
    way round, over three views from ``elevation``."""
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, 256, 256)
    bad = 0
    try:
        for cam in _views(scene, elevation):
            o, m = (
                render_frame(r, t, cam, LIGHT, RenderSettings(mode="color", method=k), np.zeros(3))
                for k in ("offset", "mesh")
            )
            bad += int((_top(o, cam) ^ _top(m, cam)).sum())
    finally:
        t.release()
        r.release()
    return bad


@pytest.mark.parametrize("elevation", [35.0, 55.0])
def test_a_flat_tops_edge_ends_where_the_mesh_does(gl_ctx, cylinder, elevation) -> None:
    """The cylinder from 35° and 55° above: its top's edge ends where the mesh's does, not
    half a texel past the last texel centre (a staircase of texel squares round the circle:
    the wall or nothing where the mesh has the top, the top where it has the wall).
    Measured, pixels on the top in one picture and not the other, over three views: 139
    and 288 with the ends read from the side faces, 224 and 502 without."""
    scene = load_scene(cylinder)
    now = _top_off_mesh(gl_ctx, scene, elevation)
    for r in scene.all_reliefs():
        r.edge_reach = None
    before = _top_off_mesh(gl_ctx, scene, elevation)
    assert now <= 0.7 * before, (now, before)
