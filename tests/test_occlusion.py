"""Occlusion culling (render/occlusion.py): a group that nearer surface hides is skipped,
and skipping must never change a pixel. The truth is the same frame drawn with culling off
(every group pre-warped and drawn), and a wall placed by hand in front of some objects."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import make_relief
from hypothesis import given, settings
from hypothesis import strategies as st

from relief_core.camera import default_light, make_camera, perspective
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.render.occlusion import FIRST, OcclusionQueries, batches, hull, outside_view
from relief_core.scene import CameraSpec, Mesh, MeshItem, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.crowd_bench import _copy

EYE = np.array([-4.0, 0.0, 0.5])


def _wall(y0: float, y1: float) -> MeshItem:
    """A polygon wall across the view at x = -2, from y0 to y1 and z = -1 to 2."""
    v = np.array([[-2.0, y0, -1.0], [-2.0, y1, -1.0], [-2.0, y1, 2.0], [-2.0, y0, 2.0]])
    mesh = Mesh(
        vertices=v,
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
        normals=np.tile(np.float32([-1.0, 0.0, 0.0]), (4, 1)),
        colors=np.full((4, 3), 0.5, np.float32),
        name="wall",
    )
    return MeshItem(paths.SCENES["default"], mesh)


def _scene(places: list[tuple[float, float]]) -> Scene:
    """Blobs standing at (x, y), centre height 0.5, behind or beside the wall."""
    blob = load_scene(paths.OBJECTS["blob"]).objects[0]
    objs = [_copy(blob, np.array([x, y, 0.5]), 0.3 * k) for k, (x, y) in enumerate(places)]
    return Scene(reliefs=[], objects=objs, meshes=[_wall(-1.0, 1.0)])


def _frames(gl_ctx, scene: Scene, eye=EYE, target=(4.0, 0.0, 0.5)):
    camera = make_camera(CameraSpec(eye, np.array(target), np.array([0.0, 0.0, 1.0]), 50.0),
                         160, 120, scene)  # fmt: skip
    r = Renderer(gl_ctx)
    r.set_scene(scene)
    t = OffscreenTarget(gl_ctx, 160, 120)
    out = []
    try:
        for occlusion in (False, True):
            s = RenderSettings(mode="normal", occlusion_culling=occlusion)
            f = render_frame(r, t, camera, default_light(scene), s, np.zeros(3))
            out.append((f.color.copy(), f.stats, {i for i, _, _ in r.last_warps}))
    finally:
        t.release()
        r.release()
    return out


def _group_faces(scene: Scene, k: int) -> set[int]:
    start = sum(len(o.faces) + len(o.layers) for o in scene.objects[:k])
    return set(range(start, start + len(scene.objects[k].faces) + len(scene.objects[k].layers)))


def test_objects_behind_a_wall_are_skipped_and_the_picture_is_the_same(gl_ctx) -> None:
    # Two blobs beside the wall and four behind it; the nearest FIRST groups are drawn
    # without a query, so the two farthest behind the wall are the ones to skip.
    places = [(0.0, 1.9), (0.0, -1.9), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.0, 0.0)]
    scene = _scene(places)
    (full, s_full, drawn_full), (culled, s_culled, drawn_culled) = _frames(gl_ctx, scene)
    hidden = (_group_faces(scene, 4) | _group_faces(scene, 5)) & drawn_full
    assert FIRST == 4 and hidden
    assert drawn_culled == drawn_full - hidden
    assert s_culled.occluded == len(hidden) and s_full.occluded == 0
    assert s_culled.faces == s_full.faces - len(hidden)
    assert np.array_equal(full, culled)
    # The two beside the wall are in the picture: the truth is not an empty frame.
    assert (np.abs(full[..., :3].astype(int) - full[0, 0, :3]).max(-1) > 8).mean() > 0.02


def test_an_object_that_peeks_past_the_wall_is_drawn(gl_ctx) -> None:
    # The farthest blob stands where the wall's edge (y = 1) cuts its line of sight
    # (y = 4 at x = 4, seen from x = -4 across the wall at x = -2): half of it is seen.
    places = [(0.0, 1.9), (0.0, -1.9), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.0, 4.0)]
    scene = _scene(places)
    (full, _, drawn_full), (culled, s, drawn_culled) = _frames(gl_ctx, scene)
    assert _group_faces(scene, 5) & drawn_full <= drawn_culled
    assert drawn_culled == drawn_full - _group_faces(scene, 4) and s.occluded > 0
    assert np.array_equal(full, culled)


def test_a_crowd_at_eye_level_is_the_same_picture(gl_ctx) -> None:
    # The bench's crowd of 16 seen at eye level from its front edge, where the front rows
    # hide some of the objects behind them: those are skipped, and no pixel changes.
    from relief_core.tools.crowd_bench import crowd_scene, flight

    scene = crowd_scene(16, seed=1)
    spec = flight(16, 3, eye_level=True)[1]
    (full, s_full, _), (culled, s, _) = _frames(gl_ctx, scene, spec.eye, spec.target)
    assert s.occluded > 0 and s.faces == s_full.faces - s.occluded
    assert np.array_equal(full, culled)


def test_a_hull_about_the_eye_counts_as_seen(gl_ctx) -> None:
    # Nothing drawn, a box around the eye: its faces all lie behind the near plane or
    # inside out; the query must not be asked (a clipped hull could pass none).
    q = OcclusionQueries(gl_ctx)
    t = OffscreenTarget(gl_ctx, 32, 32)
    try:
        t.fbo.use()
        t.fbo.clear(depth=0.0)  # (every query would fail against depth 0)
        gl_ctx.enable(gl_ctx.DEPTH_TEST)
        box = np.array(
            [[x, y, z] for z in (-1, 1) for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        )
        proj = perspective(50.0, 1.0, 0.1, 100.0)
        rot = np.eye(3)
        far_box = box + np.array([0.0, 0.0, -10.0])
        assert q.visible([box, far_box], np.zeros(3), rot, proj, 0.1) == [True, False]
    finally:
        t.release()
        q.release()


def test_batches_double_and_keep_the_order() -> None:
    for n in (0, 1, 3, 4, 5, 17, 100):
        groups = [[k] for k in range(n)]
        out = list(batches(groups))  # type: ignore[arg-type]
        assert [g for b in out for g in b] == groups
        sizes = [len(b) for b in out]
        assert all(s == FIRST * 2 ** max(0, k - 1) for k, s in enumerate(sizes[:-1]))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-3.0, 3.0), min_size=9, max_size=9),
    st.floats(0.05, 2.0),
)
def test_a_hull_holds_every_slab_of_its_group(m: list[float], scale: float) -> None:
    # Any parallelepiped frame (the first relief's), and a second relief of the group with
    # another depth: every slab corner lies inside the hull.
    basis = np.array(m).reshape(3, 3) + 2.0 * np.eye(3)
    if abs(np.linalg.det(basis)) < 0.3:
        return
    a = make_relief(np.full((4, 4), 0.5), origin=(0.3, -0.2, 1.0), u=basis[:, 0],
                    v=basis[:, 1], d=basis[:, 2])  # fmt: skip
    b = dataclasses.replace(a, depth_axis=basis[:, 2] * scale)
    h = hull([a, b])
    o = h[0]
    frame = np.column_stack([h[1] - o, h[3] - o, h[4] - o])
    for r in (a, b):
        s = np.linalg.solve(frame, (r.corners() - o).T)
        assert np.all(s > 0.0) and np.all(s < 1.0)


def test_culling_off_draws_every_group(gl_ctx) -> None:
    # Six blobs in a row behind the wall: all hidden, but culling off draws every one.
    places = [(1.0 + k, 0.0) for k in range(6)]
    (_, s_full, drawn_full), (_, s_culled, drawn_culled) = _frames(gl_ctx, _scene(places))
    assert s_full.occluded == 0 and s_full.occlusion_ms == 0.0
    assert s_culled.occluded > 0 and len(drawn_culled) < len(drawn_full)


def test_the_command_line_turns_culling_off() -> None:
    from viewer.cli.main import build_parser
    from viewer.cli.option_groups import shading_settings

    render = ["render", "s.toml", "--out", "x.png"]
    on = build_parser().parse_args(render)
    off = build_parser().parse_args([*render, "--no-occlusion-culling"])
    assert "occlusion_culling" not in shading_settings(on) and RenderSettings().occlusion_culling
    assert shading_settings(off)["occlusion_culling"] is False


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(*[st.floats(-6.0, 6.0)] * 3),
    st.tuples(*[st.floats(0.05, 2.0)] * 3),
    st.floats(10.0, 120.0),
)
def test_a_box_outside_the_view_has_no_point_in_it(centre, size, fov) -> None:
    # Brute force: a box the test calls outside has none of a dense grid of its points in
    # the frustum; one it calls inside is either seen or straddles the frustum's planes.
    camera = make_camera(CameraSpec(np.array([0.3, -0.2, 0.4]), np.array([2.0, 1.0, 0.0]),
                                    np.array([0.0, 0.0, 1.0]), fov), 160, 90)  # fmt: skip
    lo, hi = np.array(centre) - np.array(size) / 2, np.array(centre) + np.array(size) / 2
    ring = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    box = np.array([[x, y, z] for z in (lo[2], hi[2]) for x, y in ring])
    g = np.linspace(0.0, 1.0, 9)
    pts = lo + np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3) * (hi - lo)
    p = (pts - camera.eye) @ camera.view()[:3, :3].T
    depth = -p[:, 2]
    ty = np.tan(np.radians(fov) / 2)
    seen = (
        (depth > 0)
        & (np.abs(p[:, 0]) <= ty * camera.aspect * depth)
        & (np.abs(p[:, 1]) <= ty * depth)
    )
    if outside_view(box, camera):
        assert not seen.any()
    # (A box called in view may still show no point: the test takes one plane at a time.)


def test_boxes_ahead_and_behind() -> None:
    camera = make_camera(CameraSpec(np.zeros(3), np.array([1.0, 0.0, 0.0]),
                                    np.array([0.0, 0.0, 1.0]), 60.0), 160, 90)  # fmt: skip
    unit = np.array([[x, y, z] for z in (-0.5, 0.5) for x, y in
                     ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))])  # fmt: skip
    assert not outside_view(unit + np.array([5.0, 0.0, 0.0]), camera)  # ahead
    assert outside_view(unit + np.array([-5.0, 0.0, 0.0]), camera)  # behind
    assert outside_view(unit + np.array([1.0, 9.0, 0.0]), camera)  # far to the left
    assert not outside_view(unit * 4.0, camera)  # about the eye


@pytest.mark.parametrize("n", [4, 16, 256])
def test_a_hull_holds_the_cross_plane_bound(n: int) -> None:
    # A point drawn onto a neighbour's plane stays within two texel diagonals of its
    # sample's source point (relief_offset.frag.glsl): pushed that far out of the slab,
    # past any corner along any axis, it is still inside the hull — on a tiny texture too.
    r = make_relief(np.full((n, n), 0.5), origin=(0.0, 0.0, 0.0), u=(1, 0, 0), v=(0, 1, 0),
                    d=(0, 0, -1))  # fmt: skip
    h = hull([r])
    o = h[0]
    frame = np.column_stack([h[1] - o, h[3] - o, h[4] - o])
    reach = 2.0 * np.hypot(1.0 / n, 1.0 / n)
    centre = r.corners().mean(axis=0)
    for c in r.corners():
        out = np.sign(c - centre) * reach  # (away from the slab on every axis at once)
        s = np.linalg.solve(frame, c + out - o)
        assert np.all((s > 0.0) & (s < 1.0))


def _copied(a):
    return None if a is None else a.copy()


def _own_arrays(r):
    """The relief with copies of its arrays: placed from maps no other relief shares."""
    return dataclasses.replace(
        r,
        color=r.color.copy(),
        depth=r.depth.copy(),
        mask=_copied(r.mask),
        normal=_copied(r.normal),
    )


@pytest.mark.parametrize("method", ["offset", "software"])
def test_copies_of_an_object_share_its_maps_and_draw_the_same(gl_ctx, method) -> None:
    """A crowd's copies of an object are placed from one set of maps: they share its
    textures and level-0 pre-warpers (at 256 objects the resident memory went 19.9 → 10.5
    GB), and draw exactly what copies with their own arrays draw."""
    from relief_core.tools.crowd_bench import crowd_scene, flight

    scene = crowd_scene(4, seed=2)
    own = dataclasses.replace(
        scene,
        objects=[
            dataclasses.replace(
                o,
                faces=[_own_arrays(f) for f in o.faces],
                layers=[_own_arrays(f) for f in o.layers],
            )
            for o in scene.objects
        ],
    )
    spec = flight(4, 3)[1]
    camera = make_camera(spec, 160, 120, scene)
    pictures, shared = [], []
    for s in (scene, own):
        r = Renderer(gl_ctx)
        r.set_scene(s)
        t = OffscreenTarget(gl_ctx, 160, 120)
        try:
            settings = RenderSettings(mode="normal", method=method)
            f = render_frame(r, t, camera, default_light(s), settings, np.zeros(3))
            pictures.append((f.color.copy(), f.eye_depth.copy()))
            shared.append(len({id(g.maps) for g in r._reliefs}))
        finally:
            t.release()
            r.release()
    faces = sum(len(o.faces) + len(o.layers) for o in scene.objects)
    figure = load_scene(paths.OBJECTS["figure"]).objects[0]
    blob = load_scene(paths.OBJECTS["blob"]).objects[0]
    assert shared == [
        len(figure.faces) + len(figure.layers) + len(blob.faces) + len(blob.layers),
        faces,
    ]
    assert np.array_equal(pictures[0][0], pictures[1][0])
    assert np.array_equal(pictures[0][1], pictures[1][1], equal_nan=True)
