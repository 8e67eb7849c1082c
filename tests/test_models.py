"""A user's own model: its materials (textures, alpha masks, normal maps, several per
model), its formats (OBJ + MTL, glTF/GLB with node transforms, PLY, STL), both sides of
open surfaces, the up axis, the default layers, and opening a model directly (the
cache). The textured truth and the bake are measured against an independent ray caster
(raycast.py)."""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest
from helpers import BLACK, ENV, IN_CI, LIGHT, relief
from raycast import render as raycast

from relief_core import model_scene
from relief_core.bake import BakeOptions, bake
from relief_core.camera import make_camera
from relief_core.errors import InputError
from relief_core.imageio import read_image
from relief_core.models import ModelWarning, load_model
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec
from relief_core.scene_file import load_scene
from relief_core.tools import paths, shapes, textured


def _camera(mesh, direction, n=112, fov=40.0):
    lo, hi = mesh.bounds()
    c, r = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    up = np.array([0, 0, 1.0]) if abs(d[2]) < 0.9 else np.array([0, 1.0, 0])
    return make_camera(CameraSpec(eye=c + d * r * 2.6, target=c, up=up, fov=fov), n, n)


def _frame(ctx, scene, camera, method, mode="color"):
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, camera.width, camera.height)
    try:
        return render_frame(r, t, camera, LIGHT, RenderSettings(mode=mode, method=method), BLACK)
    finally:
        t.release()
        r.release()


def _against(color, depth, ref_color, ref_depth):
    """(PSNR where both cover, dB; coverage mismatch, % of the union)."""
    a, b = np.isfinite(depth), np.isfinite(ref_depth)
    both = a & b
    mse = float(np.mean((color[both].astype(float) - ref_color[both]) ** 2))
    return 10 * np.log10(255.0**2 / max(mse, 1e-9)), 100.0 * np.sum(a ^ b) / np.sum(a | b)


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    """The checker body at test size (48 around, a 256² map of 16-texel checks), baked."""
    d = tmp_path_factory.mktemp("body")
    path = textured.checker_body(d, sections=48, texels=256)
    return path, bake(path, d / "baked", 256)


@pytest.mark.parametrize("view", [(0.8, -1.0, 0.6)])
def test_the_textured_truth_and_the_bake_match_a_ray_caster(gl_ctx, body, view) -> None:
    """Against the ray caster (3×3 rays a pixel), where both cover: the `mesh` truth within
    27 dB (measured 27.9, and 28.1 from a low view: trilinear against a box filter) and 1 %
    of the silhouette (0.0); `offset` through the bake within 22.5 dB (23.6; 24.3) and 2 %
    (1.4; 0.9). One colour per vertex — what the bake and the truth drew before — stays
    under 20 dB."""
    path, toml = body
    mesh = load_model(path)
    cam = _camera(mesh, view)
    ref = raycast(mesh, cam, samples=3)
    scene = load_scene(toml)
    truth = _frame(gl_ctx, scene, cam, "mesh")
    psnr, sil = _against(truth.color, truth.eye_depth, *ref)
    assert psnr >= 27.0 and sil <= 1.0, (psnr, sil)
    relief_frame = _frame(gl_ctx, scene, cam, "offset")
    psnr, sil = _against(relief_frame.color, relief_frame.eye_depth, *ref)
    assert psnr >= 22.5 and sil <= 2.0, (psnr, sil)
    # The same mesh with the texture read once per vertex: far from the textured surface.
    flat = _vertex_colored(mesh)
    per_vertex = raycast(flat, cam, samples=1)
    psnr_v, _ = _against(per_vertex[0], per_vertex[1], *ref)
    assert psnr_v < 20.0, psnr_v


def _vertex_colored(mesh):
    import dataclasses

    from raycast import bilinear

    tex = mesh.materials[0].base_texture
    colors = bilinear(tex.pixels, True, mesh.uv.astype(float), tex.wrap)
    m = dataclasses.replace(mesh.materials[0], base_texture=None)
    return dataclasses.replace(mesh, colors=colors.astype(np.float32), materials=[m])


def test_several_materials_each_read_as_their_mtl_says(gl_ctx, tmp_path) -> None:
    """One OBJ, three materials: a striped map, a plain Kd, a checker map. Each part's
    colour in the truth is the ray caster's (27 dB where both cover)."""
    path = textured.three_materials(tmp_path)
    mesh = load_model(path)
    assert [m.name for m in mesh.materials] == ["checks", "plain", "stripes"]
    plain = mesh.materials[1]
    assert plain.base_texture is None and np.allclose(plain.base_color[:3], [0.2, 0.45, 0.7])
    scene = load_scene(bake(path, tmp_path / "baked", 128))
    cam = _camera(mesh, (0.3, -1.0, 0.5), n=128)
    truth = _frame(gl_ctx, scene, cam, "mesh")
    psnr, sil = _against(truth.color, truth.eye_depth, *raycast(mesh, cam, samples=4))
    assert psnr >= 27.0 and sil <= 1.5, (psnr, sil)


def test_gltf_nodes_are_flattened_and_turned_z_up(tmp_path) -> None:
    """crate-and-ball.glb (Y-up): the ball's node moves it to (0.1, 0.9, 0.05); read with
    its default up axis it is a ball of radius 0.3 about (0.1, −0.05, 0.9), the crate's
    node flattens it to 0.6 tall on the ground, and the materials are the file's."""
    path = textured.crate_and_ball(tmp_path)
    mesh = load_model(path, up="y")
    names = [m.name for m in mesh.materials]
    ball = mesh.materials[names.index("red")]
    crate = mesh.materials[names.index("bricks")]
    raw = path.read_bytes()
    header = json.loads(raw[20 : 20 + struct.unpack_from("<I", raw, 12)[0]])
    red = next(m for m in header["materials"] if m["name"] == "red")
    assert np.allclose(ball.base_color, red["pbrMetallicRoughness"]["baseColorFactor"])
    assert crate.base_texture is not None and crate.normal_texture is not None
    part = next(p for p in mesh.part_list() if mesh.materials[p.material] is ball)
    v = mesh.vertices[np.unique(mesh.faces[part.first : part.first + part.count])]
    assert np.allclose(np.linalg.norm(v - [0.1, -0.05, 0.9], axis=1), 0.3, atol=1e-6)
    lo, hi = mesh.bounds()
    assert lo[2] == pytest.approx(0.0, abs=1e-9) and hi[2] == pytest.approx(1.2, abs=1e-6)
    assert mesh.tangents is not None  # derived from the UVs: the file has none


def _quad_glb(path: Path, normal_rgb, tangent=None, uv_scale=1.0, wrap=10497) -> Path:
    """A unit quad in the x-y plane facing +z (glTF's frame, so up = z keeps it), UVs
    along x and down y, with a 4×4 normal map of one value; TANGENT written if given."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    nrm = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32) * uv_scale
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    import io

    from PIL import Image

    img = io.BytesIO()
    Image.fromarray(np.tile(np.asarray(normal_rgb, np.uint8), (4, 4, 1))).save(img, "PNG")
    base = io.BytesIO()
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(base, "PNG")
    blobs = [
        idx.tobytes(),
        pos.tobytes(),
        nrm.tobytes(),
        uv.tobytes(),
        img.getvalue(),
        base.getvalue(),
    ]
    if tangent is not None:
        blobs.append(np.tile(np.asarray(tangent, np.float32), (4, 1)).tobytes())
    views, data = [], b""
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(b)})
        data += b + b"\0" * (-len(b) % 4)
    acc = [
        {"bufferView": 0, "componentType": 5123, "count": 6, "type": "SCALAR"},
        {
            "bufferView": 1,
            "componentType": 5126,
            "count": 4,
            "type": "VEC3",
            "min": [0, 0, 0],
            "max": [1, 1, 0],
        },
        {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3"},
        {"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"},
    ]
    attrs = {"POSITION": 1, "NORMAL": 2, "TEXCOORD_0": 3}
    if tangent is not None:
        acc.append({"bufferView": 6, "componentType": 5126, "count": 4, "type": "VEC4"})
        attrs["TANGENT"] = 4
    header = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": attrs, "indices": 0, "material": 0}]}],
        "materials": [
            {
                "name": "tilted",
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}},
                "normalTexture": {"index": 0},
            }
        ],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}],
        "samplers": [{"wrapS": wrap, "wrapT": wrap}],
        "images": [
            {"bufferView": 4, "mimeType": "image/png"},
            {"bufferView": 5, "mimeType": "image/png"},
        ],
        "accessors": acc,
        "bufferViews": views,
        "buffers": [{"byteLength": len(data)}],
    }
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<I4s", len(text), b"JSON") + text
    body += struct.pack("<I4s", len(data), b"BIN\0") + data
    path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
    return path


def _baked_normal(tmp_path: Path, glb: Path) -> np.ndarray:
    """The pz face's baked normal (tangent space, z toward the face) at its centre texel."""
    toml = bake(glb, tmp_path / glb.stem, 32, up="z")
    n = read_image(toml.parent / "pz_normal.png").pixels[16, 16, :3] * 2.0 - 1.0
    return n / np.linalg.norm(n)


def test_a_normal_map_is_baked_in_the_frame_of_its_tangents(tmp_path) -> None:
    """The quad's normal map tilts every normal toward +u (tangent space (0.6, 0, 0.8)).
    With tangents derived from the UVs (+u along world +x) the baked normal leans to +x;
    with TANGENT in the file along world +y it leans to +y instead. The pz face's frame is
    world x, y, z (u along +x, v along +y)."""
    tilt = np.round((np.array([0.6, 0.0, 0.8]) * 0.5 + 0.5) * 255).astype(np.uint8)
    derived = _baked_normal(tmp_path, _quad_glb(tmp_path / "derived.glb", tilt))
    assert np.allclose(derived, [0.6, 0.0, 0.8], atol=0.02), derived
    given = _quad_glb(tmp_path / "given.glb", tilt, tangent=(0.0, 1.0, 0.0, 1.0))
    assert np.allclose(_baked_normal(tmp_path, given), [0.0, 0.6, 0.8], atol=0.02)


def test_uvs_outside_the_texture_wrap_as_the_sampler_says(gl_ctx, tmp_path) -> None:
    """UVs in [0, 3] with REPEAT and MIRRORED_REPEAT read the map as the ray caster's wrap
    does (the quad's colour map is one grey, so the normal map is what varies: seen in
    `normal` mode the truth differs from a flat quad). Not an error either way."""
    for wrap in (10497, 33648):
        path = _quad_glb(tmp_path / f"wrap{wrap}.glb", (128, 128, 255), uv_scale=3.0, wrap=wrap)
        mesh = load_model(path, up="z")
        assert (
            mesh.materials[0].base_texture.wrap == ({10497: "repeat", 33648: "mirror"}[wrap],) * 2
        )
        cam = _camera(mesh, (0.2, -0.3, 1.0), n=64)
        scene = load_scene(bake(path, tmp_path / f"b{wrap}", 32, up="z"))
        truth = _frame(gl_ctx, scene, cam, "mesh")
        psnr, sil = _against(truth.color, truth.eye_depth, *raycast(mesh, cam, samples=2))
        assert psnr >= 35.0 and sil <= 2.0, (wrap, psnr, sil)


def test_an_alpha_mask_cuts_the_card_exactly(tmp_path) -> None:
    """leaf-card.glb: alphaMode MASK, double-sided. Every side face's mask is the leaf
    texture's alpha ≥ ½ texel for texel (mirrored as the face sees it); the faces that
    see the cards edge-on hold nothing; both sides are baked."""
    path = textured.leaf_card(tmp_path)
    toml = bake(path, tmp_path / "baked", 256)
    alpha = textured._leaves()[:, :, 3] >= 0.5
    for face in ("px", "nx", "py", "ny"):
        mask = read_image(toml.parent / f"{face}_color.png").pixels[:, :, 3] > 0.5
        assert any(np.array_equal(mask, alpha[:, ::s]) for s in (1, -1)), face
    for face in ("pz", "nz"):
        assert not (read_image(toml.parent / f"{face}_color.png").pixels[:, :, 3] > 0.5).any()
    assert "two_sided = true" in toml.read_text()


def test_an_open_bowl_is_seen_inside_from_above(gl_ctx, tmp_path, monkeypatch) -> None:
    """open-bowl.ply is one open sheet: from above, its inside is its back side. Baked by
    default, both sides are baked (the far wall's inside in a side face's second layer) and
    a sample shows only the side that faces the eye: `offset` against the mesh in `normal`
    mode, 128² views, within 27 dB (measured 28.6–36.5) and 2 % of the silhouette (0.3–1.3,
    contours a texel wide). Taken for closed — front faces peeled only, as before — the
    outside shows through the inside: 23.9 dB from above."""
    path = textured.open_bowl(tmp_path)
    mesh = load_model(path)
    views = ((0.8, -0.6, 1.0), (0.1, 0.1, 1.0), (-1.0, 0.2, 0.4), (1.0, 0.0, 0.3))

    def worst(scene):
        out = []
        for view in views:
            cam = _camera(mesh, view, n=128)
            a, b = (_frame(gl_ctx, scene, cam, m, "normal") for m in ("offset", "mesh"))
            out.append(_against(a.color, a.eye_depth, b.color, b.eye_depth))
        return min(p for p, _ in out), max(s for _, s in out)

    toml = bake(path, tmp_path / "baked", 256)
    obj = load_scene(toml).objects[0]
    assert obj.layer_count >= 2 and all(r.two_sided for r in obj.faces)
    psnr, sil = worst(load_scene(toml))
    assert psnr >= 27.0 and sil <= 2.0, (psnr, sil)
    monkeypatch.setattr("relief_core.models.is_closed", lambda v, f, welded=None: True)
    psnr, _ = worst(load_scene(bake(path, tmp_path / "one-sided", 256)))
    assert psnr < 26.0, psnr


def test_an_inside_out_model_bakes_as_its_outward_twin(tmp_path) -> None:
    """A closed model whose triangles all wind inward (an exporter's flipped handedness) is
    turned outward when read: a later layer is the next surface facing the box face, told by
    the winding, so two boxes one behind the other along x must give the +x face's second
    layer the far box's near side (x = -0.3, d = 1/1.4) — inside out it held the near
    box's back (x = 0.3, d = 0.4/1.4)."""
    import trimesh

    near = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
    near.apply_translation((0.5, 0.0, 0.2))
    far = near.copy()
    far.apply_translation((-1.0, 0.0, 0.0))
    both = trimesh.util.concatenate([near, far])
    for name, faces in (("outward", both.faces), ("inside-out", both.faces[:, ::-1])):
        path = tmp_path / f"{name}.obj"
        trimesh.Trimesh(both.vertices, faces, process=False).export(path)
        mesh = load_model(path)
        a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
        assert np.einsum("ij,ij->", a, np.cross(b, c)) > 0.0, name  # six times its volume
        obj = load_scene(bake(path, tmp_path / name, 32, layers=2)).objects[0]
        second = next(r for r in obj.layers if r.name.endswith("px_layer2"))
        centre = second.depth[8:24, 4:12][second.mask[8:24, 4:12]]  # the far box's rows
        assert centre.size > 0 and np.allclose(centre, 1.0 / 1.4, atol=0.5 / 32), (name, centre)


def _held_points(quad) -> np.ndarray:
    """The surface points a relief's texels hold (texel centres at their depths), world."""
    j, i = np.nonzero(quad.mask if quad.mask is not None else np.ones(quad.depth.shape))
    h, w = quad.depth.shape
    s, t, d = (i + 0.5) / w, 1.0 - (j + 0.5) / h, quad.depth[j, i].astype(np.float64)
    return (
        np.asarray(quad.origin)
        + s[:, None] * np.asarray(quad.u_axis)
        + t[:, None] * np.asarray(quad.v_axis)
        + d[:, None] * np.asarray(quad.depth_axis)
    )


def test_a_part_that_runs_through_another_bakes_none_of_its_inside(tmp_path) -> None:
    """A rod through a block (two closed parts of one mesh): the rod's surface inside the
    block can be seen from nowhere outside, so no layer may hold it — analytically, no
    texel's point strictly inside the block. Peeling alone gave the +z face's second layer
    the rod's top inside it (where the figure's arms run through its body, that surface won
    pixels at the mesh's depth with the arm's colour). The rod's ends outside still show."""
    import trimesh

    block = trimesh.creation.box(extents=(0.6, 0.6, 0.6))
    rod = trimesh.creation.cylinder(radius=0.1, height=1.4, sections=24)
    rod.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    path = tmp_path / "rod-through-block.ply"
    trimesh.util.concatenate([block, rod]).export(path)
    obj = load_scene(bake(path, tmp_path / "baked", 64, layers=3)).objects[0]
    texel = 1.4 / 64
    for quad in obj.faces + obj.layers:
        p = _held_points(quad)
        inside = np.all(np.abs(p) < 0.3 - texel, axis=1)
        assert not inside.any(), (quad.name, int(inside.sum()), p[inside][:3])
    top = _held_points(next(r for r in obj.faces if r.name.endswith("pz")))
    rod = top[np.abs(top[:, 0]) > 0.3 + texel]  # beyond the block: the rod's top
    assert len(rod) >= 2 * 17 * 10, len(rod)  # half of 17 columns x 21 rows, each side
    assert np.all((rod[:, 2] > 0.0) & (rod[:, 2] <= 0.1 + 0.01)), rod[:, 2]


def test_only_surfaces_that_bound_volumes_say_what_is_inside(tmp_path) -> None:
    """The bake counts the surfaces a line has entered and left only where the one-sided
    parts close volumes wound one way: a box does; with one triangle turned, or one
    missing (a hole), it does not, and an open bowl (two-sided when read) has no such part:
    its layers are peeled as before, every surface the line meets."""
    import trimesh

    from relief_core.bake import solid_parts
    from relief_core.models import bounds_volume, is_closed

    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    assert bounds_volume(v, f)
    turned = f.copy()
    turned[0] = turned[0, ::-1]
    assert is_closed(v, turned) and not bounds_volume(v, turned)
    assert not bounds_volume(v, f[1:])
    box.export(tmp_path / "box.ply")
    assert solid_parts(load_model(tmp_path / "box.ply"))
    assert solid_parts(load_model(textured.open_bowl(tmp_path))) == []


def test_auto_layers_peel_until_nothing_new(tmp_path) -> None:
    """--layers auto (the default): a ball needs one layer per face; the ring on a post
    needs more (the ring's inside and the post under it are in no face's first layer),
    and object.toml records how many."""
    import trimesh

    ball = tmp_path / "ball.ply"
    trimesh.creation.icosphere(4).export(ball)
    assert load_scene(bake(ball, tmp_path / "ball", 128)).objects[0].layer_count == 1
    ring = tmp_path / "ring.ply"
    shapes.ring_on_post().export(ring)
    toml = bake(ring, tmp_path / "ring", 128)
    count = load_scene(toml).objects[0].layer_count
    assert count >= 2 and f"layers = {count}" in toml.read_text()
    assert "--layers auto" in toml.read_text()
    assert 'normals = "geometry"' in toml.read_text()  # no normal texture went in
    assert 'colors = "geometry"' in toml.read_text()  # nor a colour texture
    assert load_scene(toml).objects[0].faces[0].geometry_colors


def test_auto_layers_keep_what_an_eye_level_view_needs(gl_ctx, body) -> None:
    """The checker body's shoulder under its bulb is in the top face's second layer; its
    side faces see it at 45°, but from an eye level with their slab (azimuth 180°, 45° up)
    neither is drawn, so --layers auto keeps that layer: against the mesh, that view misses
    at most 0.3 % of its pixels (0.64 % with one layer)."""
    from relief_core.tools.viewsphere import sphere_camera, sphere_directions

    _, toml = body
    scene = load_scene(toml)
    assert scene.objects[0].layer_count >= 2
    view = next(d for d in sphere_directions(50) if d.label == "az 180.0 el +45.0")
    cam = sphere_camera(scene, view, (256, 256))
    a, b = (_frame(gl_ctx, scene, cam, m) for m in ("offset", "mesh"))
    has, truth = np.isfinite(a.eye_depth), np.isfinite(b.eye_depth)
    missing = 100.0 * np.sum(truth & ~has) / np.sum(truth | has)
    assert missing <= 0.3, missing


def test_a_y_up_model_and_its_truth_stand_up_together(gl_ctx, tmp_path) -> None:
    """crate-and-ball.glb bakes turned Z-up (its default), object.toml records it, and
    the `mesh` truth is turned the same way: the two cover the same pixels (1 %). Baked
    with --up z it lies on its side: the box is 1.2 deep in y, not z."""
    path = textured.crate_and_ball(tmp_path)
    toml = bake(path, tmp_path / "up", 128)
    assert 'mesh_up = "y"' in toml.read_text()
    assert 'normals = "texture"' in toml.read_text()  # its bricks' normal map went in
    assert 'colors = "texture"' in toml.read_text()  # and their colour texture
    scene = load_scene(toml)
    assert not scene.objects[0].faces[0].geometry_normals
    assert not scene.objects[0].faces[0].geometry_colors
    assert scene.objects[0].size[2] == pytest.approx(1.2, abs=1e-6)
    cam = _camera(load_model(path, "y"), (0.7, -1.0, 0.5), n=128)
    a, b = (_frame(gl_ctx, scene, cam, m) for m in ("offset", "mesh"))
    assert _against(a.color, a.eye_depth, b.color, b.eye_depth)[1] <= 3.0  # measured 1.8
    scene.objects[0].source_up = "z"  # a truth not turned as the bake was
    c = _frame(gl_ctx, scene, cam, "mesh")
    assert _against(a.color, a.eye_depth, c.color, c.eye_depth)[1] >= 20.0
    side = load_scene(bake(path, tmp_path / "side", 64, up="z")).objects[0]
    assert side.size[1] == pytest.approx(1.2, abs=1e-6)


def test_a_model_opens_from_the_cache_the_second_time(tmp_path, monkeypatch) -> None:
    """model_scene bakes into the user's cache once; the same content (even moved)
    opens again without baking, and a changed texture is a new bake."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    calls = []
    real = model_scene.bake_with
    monkeypatch.setattr(model_scene, "bake_with", lambda *a, **k: calls.append(1) or real(*a, **k))
    folder = tmp_path / "m"
    folder.mkdir()
    path = textured.three_materials(folder)
    small = BakeOptions(size=48)
    first = model_scene.model_scene(path, small)
    scene = load_scene(first)
    assert len(scene.objects) == 1 and len(scene.meshes) == 1 and scene.camera is not None
    assert scene.objects[0].source_mesh == path.resolve()
    assert model_scene.model_scene(path, small) == first and len(calls) == 1
    moved = tmp_path / "moved"
    folder.rename(moved)
    again = model_scene.model_scene(moved / path.name, small)
    assert again == first and len(calls) == 1
    assert load_scene(again).objects[0].source_mesh == (moved / path.name).resolve()
    img = read_image(moved / "stripes.png").pixels
    from relief_core.imageio import write_image

    write_image(moved / "stripes.png", 1.0 - img[:, :, :3], dtype="uint8")
    assert model_scene.model_scene(moved / path.name, small) != first and len(calls) == 2
    assert model_scene.model_scene(moved / path.name, BakeOptions(size=32)) != first


def test_render_and_view_open_a_model_file(tmp_path) -> None:
    """`relief render MODEL` bakes (cached) and draws it on a floor; --no-cache leaves the
    cache as it was."""
    path = textured.crate_and_ball(tmp_path)
    cache = tmp_path / "cache"
    out = tmp_path / "crate.png"
    env = {"XDG_CACHE_HOME": str(cache)}
    size = ("--size", "96x96")
    r = relief("render", str(path), "--out", str(out), *size, "--bake-size", "64", env=env)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and len(list((cache / "relief-viewer" / "bakes").iterdir())) == 1
    r = relief(
        "render", str(path), "--out", str(out), *size, "--bake-size", "32", "--no-cache", env=env
    )
    assert r.returncode == 0, r.stderr
    assert len(list((cache / "relief-viewer" / "bakes").iterdir())) == 1
    img = read_image(out).pixels
    assert img[48, 48].max() > 0.1  # the model is in the middle of the frame


def test_what_cannot_be_drawn_is_one_line(tmp_path) -> None:
    """A missing texture is a warning naming the file, and the bake goes on with the
    material's factor; a corrupt one likewise. A glTF whose buffer is missing, one that
    needs Draco, and a file with no triangles are errors: one line, exit 2, nothing
    written."""
    path = textured.three_materials(tmp_path)
    (tmp_path / "stripes.png").unlink()
    (tmp_path / "small-checks.png").write_bytes(b"not a png")
    r = relief("bake", str(path), "--out", str(tmp_path / "out"), "--size", "32")
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 2 and all("relief: warning:" in w for w in warnings), r.stderr
    assert any("stripes.png" in w for w in warnings)
    assert any("small-checks.png" in w for w in warnings)
    assert (tmp_path / "out" / "object.toml").is_file()

    gltf = tmp_path / "quad.gltf"
    gltf.write_text(
        json.dumps(
            {
                "asset": {"version": "2.0"},
                "buffers": [{"uri": "gone.bin", "byteLength": 8}],
            }
        )
    )
    draco = tmp_path / "draco.gltf"
    draco.write_text(
        json.dumps(
            {
                "asset": {"version": "2.0"},
                "extensionsUsed": ["KHR_draco_mesh_compression"],
                "extensionsRequired": ["KHR_draco_mesh_compression"],
            }
        )
    )
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\nv 1 0 0\n")
    for bad, words in (
        (gltf, "gone.bin"),
        (draco, "KHR_draco_mesh_compression"),
        (empty, "no triangles"),
    ):
        out = tmp_path / f"out-{bad.stem}"
        r = relief("bake", str(bad), "--out", str(out))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert words in r.stderr and "Traceback" not in r.stderr
        assert not out.exists()


def test_a_missing_image_is_a_warning_in_the_library_too(tmp_path) -> None:
    path = textured.checker_body(tmp_path, sections=16, texels=64)
    (tmp_path / "checks.png").unlink()
    with pytest.warns(ModelWarning, match="checks.png"):
        mesh = load_model(path)
    assert mesh.materials[0].base_texture is None
    with pytest.raises(InputError, match="no such mesh file"):
        load_model(tmp_path / "nothing.obj")


def test_stl_and_ply_models_bake(tmp_path) -> None:
    """STL has no colour (the default grey); PLY keeps its vertex colours, decoded from
    sRGB to linear light and written back as they were."""
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    box.export(tmp_path / "box.stl")
    obj = load_scene(bake(tmp_path / "box.stl", tmp_path / "stl", 32)).objects[0]
    assert np.allclose(obj.faces[0].color, [0.72, 0.72, 0.70], atol=1 / 255)
    box.visual.vertex_colors = np.tile([200, 100, 50, 255], (len(box.vertices), 1))
    box.export(tmp_path / "box.ply")
    obj = load_scene(bake(tmp_path / "box.ply", tmp_path / "ply", 32)).objects[0]
    assert np.allclose(obj.faces[0].color, np.array([200, 100, 50]) / 255, atol=0.6 / 255)


@pytest.mark.skipif(
    not (IN_CI or os.environ.get("RELIEF_TEST_PLAIN_INSTALL")),
    reason="a fresh virtual environment (~30 s); CI runs it, or RELIEF_TEST_PLAIN_INSTALL=1",
)
@pytest.mark.xdist_group("install")  # (pip builds in the checkout: one install at a time)
def test_a_plain_install_bakes_textured_models(tmp_path) -> None:
    """`pip install .` with no extras (no matplotlib, so nothing else brings Pillow) bakes a
    textured OBJ and a GLB, and the colour baked is the texture's, not a default grey."""
    import subprocess
    import sys

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = subprocess.run(
        [str(venv / "bin" / "pip"), "install", "--quiet", str(paths.ROOT)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert pip.returncode == 0, pip.stderr[-2000:]
    probe = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import matplotlib"], capture_output=True, text=True
    )
    assert probe.returncode != 0  # the plots extra is not there
    models = [
        textured.checker_body(tmp_path, sections=24, texels=64),
        textured.crate_and_ball(tmp_path),
    ]
    for model in models:
        out = tmp_path / f"baked-{model.stem}"
        r = subprocess.run(
            [str(venv / "bin" / "relief"), "bake", str(model), "--out", str(out), "--size", "32"],
            capture_output=True,
            text=True,
            timeout=300,
            env=ENV,
            cwd=tmp_path,
        )
        assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
        colors = np.concatenate(
            [read_image(out / f"{f}_color.png").pixels.reshape(-1, 4) for f in ("px", "py", "pz")]
        )
        seen = colors[colors[:, 3] > 0.5, :3]
        assert seen.std(axis=0).max() > 0.1  # checks and bricks, not one grey
