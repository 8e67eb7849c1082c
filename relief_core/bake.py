"""``relief bake``: six relief textures of a mesh, by orthographic GPU rendering from the
faces of its axis-aligned bounding box (Oliveira's object representation).

Each face's texel (i, j) samples the mesh along the line through the texel centre,
perpendicular to the face: colour (the material: factor × vertex colour × texture, filtered
over the texel's footprint in linear light, written sRGB-encoded), depth (distance from the
face, 0 at the face, 1 at the opposite one), the tangent-space normal (normal maps
applied), and alpha 0 where the line misses the mesh or crosses it only where an alpha
mask cuts it away. Later layers hold the surfaces behind the first one (undercuts: the
inside of a ring, the neck under a collar), each the next surface along the line that
faces the box face — or either side of an open or double-sided surface (depth peeling) —
as a masked relief texture of its own, and none inside another closed part (an arm's
surface where it runs through the body: no eye outside sees it). ``layers="auto"`` peels
until a layer adds less new surface than AUTO_NEW_SURFACE. ``object.toml`` beside them is
an [[object]] that puts the box exactly where the mesh is, records the layers and the
model's up axis, and is itself a valid scene file.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import moderngl
import numpy as np

from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.models import UP_AXES, bounds_volume, default_up, linear_to_srgb, load_model
from relief_core.render.material_gpu import MaterialGPU
from relief_core.render.mesh_pass import VERTEX_FORMAT, vertex_data
from relief_core.render.offscreen import create_context
from relief_core.render.programs import program, set_uniform
from relief_core.scene import FACES, MAX_LAYERS, Mesh, Part, box_face_axes, layer_stem
from relief_core.scene_file import DEFAULT_JOIN_SLOPE

# A later layer lies at least this much deeper than the one before it (d units): the same
# triangle rasterised again at the same texel gives the same depth, so this only has to
# part two sheets of surface, not absorb rounding.
_PEEL_GAP = 1e-5
# --layers auto keeps a face's next layer while it adds at least this share of new surface
# (texels that the other faces' layers do not hold from every side it is seen from, over all
# the first layers' texels: ``new_surface``). Measured: docs/objects.md, "Layers by default".
AUTO_NEW_SURFACE = 0.003
# A later layer's texel whose surface lies inside a closed volume is peeled again, behind
# it, at most this many times (then left empty): the surfaces of parts that run into one
# another (an arm through the body), none of which an eye outside can see.
_MAX_INSIDE = 16
# A surface counts as seen by another face where that face holds it within this many of its
# texels in depth, at most this far from facing it (|cos| of the angle to its axis).
_SEEN_DEPTH_TEXELS = 2.0
_SEEN_COS = 0.5
# A normal's component along an axis that counts toward the directions it is seen from.
_SEEN_FREE = 0.1

Layer = dict[str, np.ndarray]  # "color" RGBA linear (alpha: coverage), "depth", "normal"


@dataclass(frozen=True)
class BakeOptions:
    """What a bake is asked for: texels per face side, layers per face (None: auto), the
    model's up axis, whether every surface is two-sided, the depth files' format."""

    size: int = 256
    layers: int | None = None
    up: str = "z"
    two_sided: bool = False
    depth_format: str = "png"

    def check(self) -> None:
        if self.depth_format not in ("png", "exr"):
            raise InputError(
                "--depth", f"must be png (16-bit) or exr (float), got {self.depth_format!r}"
            )
        if self.layers is not None and not 1 <= self.layers <= MAX_LAYERS:
            raise InputError(
                "--layers", f"must be auto or lie in 1..{MAX_LAYERS}, got {self.layers}"
            )
        if self.up not in UP_AXES:
            raise InputError("--up", f"must be one of {', '.join(UP_AXES)}, got {self.up!r}")


def bake_box(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's bounding box as (center, size), no side thinner than a millionth of the
    largest (a flat mesh still gets a box)."""
    lo, hi = mesh.bounds()
    size = hi - lo
    size = np.maximum(size, max(float(size.max()), 1e-9) * 1e-6)
    return (lo + hi) / 2.0, size


class FaceRenderer:
    """The mesh on the GPU once, rendered orthographically from any face of its box, one
    layer at a time. A later layer holds only surface that an eye outside the mesh could
    see: where the mesh's closed parts bound volumes, none inside one of them."""

    def __init__(
        self, ctx: moderngl.Context, mesh: Mesh, center: np.ndarray, size: np.ndarray, n: int
    ):
        self.ctx, self.mesh, self.center, self.size, self.n = ctx, mesh, center, size, n
        self.prog = program(ctx, "bake.vert.glsl", "bake.frag.glsl")
        self.vbo = ctx.buffer(vertex_data(mesh, center).tobytes())
        self.ibo = ctx.buffer(mesh.faces.astype("i4").tobytes())
        self.vao = ctx.vertex_array(
            self.prog, [(self.vbo, *VERTEX_FORMAT)], index_buffer=self.ibo, index_element_size=4
        )
        self.materials = [MaterialGPU(ctx, m) for m in mesh.materials]
        self.color = ctx.texture((n, n), 4, dtype="f4")
        self.depth = ctx.texture((n, n), 1, dtype="f4")
        self.normal = ctx.texture((n, n), 4, dtype="f4")
        self.previous = ctx.texture((n, n), 1, dtype="f4")
        self.previous.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.zbuf = ctx.depth_texture((n, n))
        self.fbo = ctx.framebuffer([self.color, self.depth, self.normal], self.zbuf)
        self.solid = solid_parts(mesh)
        self.winding_prog = program(ctx, "bake.vert.glsl", "bake_winding.frag.glsl")
        self.winding_vao = ctx.vertex_array(
            self.winding_prog,
            [(self.vbo, "3f 12x 16x 8x 16x", "in_pos")],  # VERTEX_FORMAT's position only
            index_buffer=self.ibo,
            index_element_size=4,
        )
        self.winding = ctx.texture((n, n), 1, dtype="f4")
        self.winding_fbo = ctx.framebuffer([self.winding])

    def layer(self, face: str, before: Layer | None) -> Layer:
        """The first surface along each texel's line from ``face`` (``before`` None), or the
        next one behind ``before``, the layer before it, that lies inside no closed volume
        of the mesh: where one is inside, the line is peeled again behind it."""
        if before is None:
            return self._peel(face, None)
        img = self._peel(face, np.where(before["color"][:, :, 3] > 0.5, before["depth"], 2.0))
        if not self.solid:
            return img
        for k in range(_MAX_INSIDE + 1):
            inside = (img["color"][:, :, 3] > 0.5) & (self._winding(face, img["depth"]) > 0.5)
            if not inside.any():
                break
            behind = (
                _empty_layer(self.n)
                if k == _MAX_INSIDE
                else self._peel(face, np.where(inside, img["depth"], 2.0))
            )
            for key in ("color", "depth", "normal"):
                img[key][inside] = behind[key][inside]
        return img

    def _face_uniforms(self, p: moderngl.Program, face: str) -> None:
        """The orthographic view from ``face`` (bake.vert.glsl's uniforms)."""
        o, u, v, d = box_face_axes(np.zeros(3), self.size, face)
        p["u_to_face"].write(
            np.stack([u / (u @ u), v / (v @ v), d / (d @ d)]).T.astype("f4").tobytes()
        )
        if "u_tangent" in p:  # the winding pass has no normals
            p["u_tangent"].write(
                np.stack([u / np.linalg.norm(u), v / np.linalg.norm(v), -d / np.linalg.norm(d)])
                .T.astype("f4")
                .tobytes()
            )  # GLSL is column-major
        set_uniform(p, "u_face_origin", tuple(float(x) for x in o))
        set_uniform(p, "u_gap", _PEEL_GAP)

    def _winding(self, face: str, depth: np.ndarray) -> np.ndarray:
        """Per texel, how many closed volumes of the mesh its line is inside just before
        ``depth`` (entered minus left; bake_winding.frag.glsl), top row first."""
        p = self.winding_prog
        self._face_uniforms(p, face)
        self.previous.write(np.ascontiguousarray(depth[::-1], np.float32))  # GL: bottom-up
        self.previous.use(0)
        set_uniform(p, "u_layer", 0)
        self.winding_fbo.use()
        self.ctx.viewport = (0, 0, self.n, self.n)
        self.winding_fbo.clear(0.0, 0.0, 0.0, 0.0)
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.ONE, moderngl.ONE
        for part in self.solid:
            self.winding_vao.render(
                moderngl.TRIANGLES, vertices=3 * part.count, first=3 * part.first
            )
        self.ctx.disable(moderngl.BLEND)
        self.ctx.finish()
        a = np.frombuffer(self.winding.read(), np.float32).reshape(self.n, self.n)
        return a[::-1].copy()

    def _peel(self, face: str, previous: np.ndarray | None) -> Layer:
        """The first surface along each texel's line, or (``previous``: d per texel, 2
        where nothing is to be found) the first one deeper than ``previous`` that faces the
        box face (bake.frag.glsl)."""
        p = self.prog
        self._face_uniforms(p, face)
        set_uniform(p, "u_peel", previous is not None)
        if previous is not None:
            self.previous.write(np.ascontiguousarray(previous[::-1], np.float32))  # bottom-up
            self.previous.use(0)
            set_uniform(p, "u_previous", 0)
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.n, self.n)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        for part in self.mesh.part_list():
            material = self.materials[part.material]
            material.bind(p, footprint=True)
            set_uniform(p, "u_double_sided", bool(material.material.double_sided))
            self.vao.render(moderngl.TRIANGLES, vertices=3 * part.count, first=3 * part.first)
        self.ctx.finish()
        return _read_layer(self.color, self.depth, self.normal, self.n)

    def release(self) -> None:
        for obj in (self.fbo, self.color, self.depth, self.normal, self.previous, self.zbuf):
            obj.release()
        for obj in (self.winding_fbo, self.winding, self.winding_vao, self.winding_prog):
            obj.release()
        for obj in (self.vao, self.vbo, self.ibo, self.prog):
            obj.release()
        for m in self.materials:
            m.release()


def solid_parts(mesh: Mesh) -> list[Part]:
    """The mesh's one-sided, opaque parts (the loader makes an open piece two-sided and
    winds a closed one outward), if together they bound volumes (``models.bounds_volume``);
    else none. Only then does a line's count of the surfaces it entered minus those it left
    say whether a point is inside."""
    parts = [
        p
        for p in mesh.part_list()
        if not mesh.materials[p.material].double_sided
        and mesh.materials[p.material].alpha_mode == "OPAQUE"
    ]
    if not parts:
        return []
    faces = np.concatenate([mesh.faces[p.first : p.first + p.count] for p in parts])
    return parts if bounds_volume(mesh.vertices, faces) else []


def render_faces(
    ctx: moderngl.Context,
    mesh: Mesh,
    center: np.ndarray,
    size: np.ndarray,
    n: int,
    progress: Callable[[int, int, str], None] | None = None,
    layers: int | None = 1,
) -> dict[str, list[Layer]]:
    """Colour (RGBA, alpha = coverage), depth and normal images of each face's layers, top
    row first: out[face][k] is layer k + 1. ``layers`` None: as many as add new surface
    (AUTO_NEW_SURFACE), up to MAX_LAYERS; every face gets the same count, those that
    stopped earlier empty layers. ``progress`` is told (layers done, at most, what)."""
    faces = FaceRenderer(ctx, mesh, center, size, n)
    limit = layers or MAX_LAYERS
    try:
        out = {f: [faces.layer(f, None)] for f in FACES}
        if progress is not None:
            progress(1, limit, "layer 1")
        first = sum(int(np.sum(s[0]["color"][:, :, 3] > 0.5)) for s in out.values())
        active = list(FACES)
        for k in range(2, limit + 1):
            for f in list(active):
                img = faces.layer(f, out[f][-1])
                covered = img["color"][:, :, 3] > 0.5
                new = covered.any() and (
                    layers is not None
                    or new_surface(img, f, out, center, size) >= AUTO_NEW_SURFACE * max(first, 1)
                )
                if new:
                    out[f].append(img)
                else:
                    active.remove(f)
            if progress is not None:
                progress(limit if not active else k, limit, f"layer {k}")
            if not active:
                break
    finally:
        faces.release()
    count = layers or max(len(s) for s in out.values())
    for stack in out.values():
        while len(stack) < count:
            stack.append(_empty_layer(n))
    return out


def new_surface(
    img: Layer, face: str, stacks: dict[str, list[Layer]], center: np.ndarray, size: np.ndarray
) -> int:
    """How many of ``img``'s texels (a later layer of ``face``) hold surface that the other
    faces' layers so far do not hold for every direction it is seen from.

    A face holds a texel's surface where one of its layers has it on the same side (normals
    agreeing), at most _SEEN_DEPTH_TEXELS away in that face's depth, within arccos(_SEEN_COS)
    of its axis; it draws it only from its own side of the box. So a surface under the
    checker body's bulb that its side faces see at 45° is still new to the top face's second
    layer: from an eye level with the side faces' slab (all of a 0° azimuth's views) neither
    side face is drawn. (Counting it held by any face that sees it frontally left that
    body one layer and 0.64 % of a view missing.)"""
    covered = img["color"][:, :, 3] > 0.5
    if not covered.any():
        return 0
    n = covered.shape[0]
    o, u, v, d = box_face_axes(center, size, face)
    j, i = np.nonzero(covered)
    s, t = (i + 0.5) / n, 1.0 - (j + 0.5) / n
    dep = img["depth"][j, i].astype(np.float64)
    points = o + s[:, None] * u + t[:, None] * v + dep[:, None] * d
    normals = _world_normals(img["normal"][j, i], u, v, d)
    # Per axis, whether a face on its + side / its − side holds the texel's surface.
    held_from = np.zeros((len(points), 3, 2), bool)
    for g, stack in stacks.items():
        if g == face:
            continue
        go, gu, gv, gd = box_face_axes(center, size, g)
        rel = points - go
        gs, gt, gdep = rel @ gu / (gu @ gu), rel @ gv / (gv @ gv), rel @ gd / (gd @ gd)
        gi = np.clip((gs * n).astype(int), 0, n - 1)
        gj = np.clip(((1.0 - gt) * n).astype(int), 0, n - 1)
        facing = np.abs(normals @ (gd / np.linalg.norm(gd))) >= _SEEN_COS
        texel = max(np.linalg.norm(gu), np.linalg.norm(gv)) / n / np.linalg.norm(gd)
        outward = -gd / np.linalg.norm(gd)
        axis = int(np.argmax(np.abs(outward)))
        for layer in stack:
            held = layer["color"][gj, gi, 3] > 0.5
            near = np.abs(layer["depth"][gj, gi] - gdep) <= _SEEN_DEPTH_TEXELS * texel
            side = np.einsum(
                "ij,ij->i", _world_normals(layer["normal"][gj, gi], gu, gv, gd), normals
            )
            held_from[:, axis, int(outward[axis] < 0.0)] |= held & near & facing & (side > 0.0)
    # The surface is seen from the directions w with w·n > 0; a face draws it only from its
    # own side of the box (w·outward > 0: an eye level with a side face's slab sees neither
    # side face). It is held already where no such direction is left to this layer: along no
    # axis can w·n be made positive while every face that holds it is turned away.
    plus, minus = held_from[:, :, 0], held_from[:, :, 1]
    free = ~plus & ~minus
    open_ = (free & (np.abs(normals) > _SEEN_FREE)) | (plus & ~minus & (normals < -_SEEN_FREE))
    open_ |= minus & ~plus & (normals > _SEEN_FREE)
    return int(np.sum(open_.any(axis=1)))


def _world_normals(stored: np.ndarray, u: np.ndarray, v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """A face's stored tangent-space normals (0.5 n + 0.5) in world space."""
    frame = np.stack([u / np.linalg.norm(u), v / np.linalg.norm(v), -d / np.linalg.norm(d)])
    return (stored.astype(np.float64) * 2.0 - 1.0) @ frame


def _empty_layer(n: int) -> Layer:
    return {
        "color": np.zeros((n, n, 4), np.float32),
        "depth": np.ones((n, n), np.float32),
        "normal": np.tile(np.array([0.5, 0.5, 1.0], np.float32), (n, n, 1)),
    }


def overlap_layers(images: dict[str, list[Layer]], join_threshold: dict[str, float]) -> None:
    """Where a surface runs on from one layer of a face into a later one (under the edge of
    what hid it), the later layer also holds the earlier one's texel across that boundary,
    so that the reconstruction has both samples of the step between them and leaves no
    crack along it. Where the later layer had another (deeper) surface at that texel, it
    moves one layer down with everything after it (the last layer's is dropped if full).
    In place; ``join_threshold``: each face's, in its d units."""
    for face, stack in images.items():
        for k in range(1, len(stack)):
            _take_boundary(stack, k, join_threshold[face])


def _join_threshold(center: np.ndarray, box: np.ndarray, face: str, n: int) -> float:
    """The joining threshold the loader gives the face (scene.DEFAULT_JOIN_SLOPE)."""
    _, u, v, d = box_face_axes(center, box, face)
    return DEFAULT_JOIN_SLOPE * min(np.linalg.norm(u), np.linalg.norm(v)) / n / np.linalg.norm(d)


def _take_boundary(stack: list[Layer], k: int, thr: float) -> None:
    """Give layer ``k`` the texels next to its surface where an earlier layer holds the
    same surface running on (depths within the joining threshold ``thr``) and layer k does
    not, inserting them there (``overlap_layers``)."""
    later = stack[k]
    surface = later["color"][:, :, 3] > 0.5
    depth = later["depth"].copy()
    h, w = surface.shape
    source = np.full((h, w), -1)  # which earlier layer's texel layer k takes
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        # The neighbour at (+dy, +dx) of each texel, and whether it holds surface.
        nb_mask = np.zeros_like(surface)
        nb_depth = np.zeros_like(depth)
        ys = slice(max(dy, 0), h + min(dy, 0))
        yt = slice(max(-dy, 0), h + min(-dy, 0))
        xs = slice(max(dx, 0), w + min(dx, 0))
        xt = slice(max(-dx, 0), w + min(-dx, 0))
        nb_mask[yt, xt] = surface[ys, xs]
        nb_depth[yt, xt] = depth[ys, xs]
        # Layer k already runs on there: nothing to take.
        joined = surface & (np.abs(depth - nb_depth) <= thr)
        for j, img in enumerate(stack[:k]):
            have = img["color"][:, :, 3] > 0.5
            take = (
                (source < 0) & nb_mask & ~joined & have & (np.abs(img["depth"] - nb_depth) <= thr)
            )
            source[take] = j
    for j in range(k):
        take = source == j
        if not take.any():
            continue
        for m in range(len(stack) - 1, k, -1):  # what layer k had moves down, and so on
            for key in ("color", "depth", "normal"):
                stack[m][key][take] = stack[m - 1][key][take]
        for key in ("color", "depth", "normal"):
            later[key][take] = stack[j][key][take]


def _read_layer(
    color: moderngl.Texture, depth: moderngl.Texture, normal: moderngl.Texture, n: int
) -> Layer:
    def read(tex: moderngl.Texture, comps: int) -> np.ndarray:
        a = np.frombuffer(tex.read(), np.float32).reshape(n, n, comps)
        return a[::-1].copy()  # GL rows come bottom-up

    rgba = read(color, 4)
    covered = rgba[:, :, 3] > 0.5
    dep = np.where(covered, np.clip(read(depth, 1)[:, :, 0], 0.0, 1.0), 1.0)
    nrm = read(normal, 4)[:, :, :3]
    nrm = np.where(covered[:, :, None], nrm, [0.0, 0.0, 1.0])
    return {"color": rgba, "depth": dep, "normal": 0.5 * nrm + 0.5}


def bake(
    mesh_path: Path,
    out_dir: Path,
    size: int = 256,
    depth_format: str = "png",
    ctx: moderngl.Context | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    layers: int | None = None,
    up: str | None = None,
    two_sided: bool = False,
) -> Path:
    """Bake MESH into OUT_DIR; returns the path of OUT_DIR/object.toml. ``layers`` None:
    auto. ``up`` None: the format's convention (models.default_up). ``progress`` is told
    (steps done, steps, what) as the faces' layers are rendered."""
    options = BakeOptions(
        size=size,
        layers=layers,
        up=up or default_up(mesh_path),
        two_sided=two_sided,
        depth_format=depth_format,
    )
    return bake_with(mesh_path, out_dir, options, ctx, progress)


def bake_with(
    mesh_path: Path,
    out_dir: Path,
    options: BakeOptions,
    ctx: moderngl.Context | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> Path:
    options.check()
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(str(out_dir), "exists and is not a folder")
    mesh = load_model(mesh_path, options.up, options.two_sided)
    center, box = bake_box(mesh)
    own_ctx = ctx is None
    if ctx is None:
        ctx = create_context()
    try:
        images = render_faces(ctx, mesh, center, box, options.size, progress, options.layers)
    finally:
        if own_ctx:
            ctx.release()
    overlap_layers(images, {f: _join_threshold(center, box, f, options.size) for f in FACES})
    _write(out_dir, images, options)
    two_sided = any(m.double_sided for m in mesh.materials)
    geometry = not any(m.normal_texture is not None for m in mesh.materials)
    plain_colors = not any(m.base_texture is not None for m in mesh.materials)
    return _write_toml(
        mesh_path,
        out_dir,
        center,
        box,
        options,
        len(images[FACES[0]]),
        two_sided,
        geometry,
        plain_colors,
    )


def _write(out_dir: Path, images: dict[str, list[Layer]], options: BakeOptions) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("*_layer*_*.*"):
        old.unlink()  # a bake with fewer layers than the last one
    for face, stack in images.items():
        for k, img in enumerate(stack):
            stem = layer_stem(face, k + 1)
            rgba = img["color"].copy()
            rgba[:, :, :3] = linear_to_srgb(rgba[:, :, :3])  # the bake filtered in linear light
            write_image(out_dir / f"{stem}_color.png", rgba, dtype="uint8")
            dtype = "uint16" if options.depth_format == "png" else "float"
            write_image(out_dir / f"{stem}_depth.{options.depth_format}", img["depth"], dtype=dtype)
            write_image(out_dir / f"{stem}_normal.png", img["normal"], dtype="uint16")


def _write_toml(
    mesh_path: Path,
    out_dir: Path,
    center: np.ndarray,
    box: np.ndarray,
    options: BakeOptions,
    layers: int,
    two_sided: bool,
    geometry_normals: bool,
    geometry_colors: bool,
) -> Path:
    rel_mesh = os.path.relpath(mesh_path.resolve(), out_dir.resolve())
    what = "six" if layers == 1 else f"six faces × {layers} layers of"
    chosen = "--layers auto" if options.layers is None else f"--layers {options.layers}"
    n = options.size
    toml = (
        f"# Made by relief bake from {mesh_path.name}: {what} {n}x{n} relief textures.\n"
        "# A scene file on its own (relief render object.toml), or an [[object]] to copy\n"
        "# into another scene (textures = the folder).\n\n"
        "[[object]]\n"
        'textures = "."\n'
        f"center = [{', '.join(repr(float(x)) for x in center)}]\n"
        f"size = [{', '.join(repr(float(x)) for x in box)}]\n"
        f'mesh = "{Path(rel_mesh).as_posix()}"   # the source: the `mesh` method\'s ground truth\n'
        f'mesh_up = "{options.up}"   # its up axis ("y": turned to Z-up, (x, y, z) → (x, -z, y))\n'
        f"layers = {layers}   # surfaces per face ({chosen}): FACE_color.png, then "
        "FACE_layerK_color.png\n"
    )
    if two_sided:
        toml += "two_sided = true   # open or double-sided surfaces: both sides are baked\n"
    if geometry_normals:
        toml += 'normals = "geometry"   # the mesh\'s own normals (no normal texture)\n'
    else:
        toml += 'normals = "texture"   # a normal texture went into them\n'
    if geometry_colors:
        toml += 'colors = "geometry"   # the mesh\'s own colours (no colour texture)\n'
    else:
        toml += 'colors = "texture"   # a colour texture went into them\n'
    target = out_dir / "object.toml"
    tmp = out_dir / ".object.toml.tmp"
    tmp.write_text(toml, encoding="utf-8")
    os.replace(tmp, target)
    return target
