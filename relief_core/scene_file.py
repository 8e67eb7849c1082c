"""The scene file's loader (docs/design.md, "Scene file"): TOML in, scene data out.

Every value is checked here, once, so the renderer can trust it; each problem becomes one
InputError naming the file, the key and what is wrong.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from relief_core.edge_reach import exit_reaches
from relief_core.envmap import CUBE_FACES, load_faces, load_latlong
from relief_core.errors import InputError
from relief_core.imageio import Image, read_image
from relief_core.models import UP_AXES, default_up, load_model
from relief_core.scene import (
    FACES,
    LIGHTMAP_SOURCES,
    MAX_LAYERS,
    BoxObject,
    CameraSpec,
    CubeMap,
    Light,
    LightMapSpec,
    MeshItem,
    Relief,
    Scene,
    Vec3,
    box_face_axes,
    layer_stem,
)

_TOP_KEYS = {"camera", "light", "environment", "lightmap", "render", "relief", "object", "mesh"}
_ENVIRONMENT_KEYS = {"latlong", "faces"}
_LIGHTMAP_KEYS = {"source", "size", "exponent", "specular"}
_OBJECT_KEYS = {
    "textures",
    "center",
    "size",
    "rotation",
    "name",
    "mesh",
    "mesh_up",
    "two_sided",
    "normals",
    "colors",
    "join_slope",
    "layers",
}
_MESH_KEYS = {"file", "name", "up"}
# Object faces hold real discontinuities: neighbours whose depth differs by more than this
# many texel widths (a slope steeper than ~85°) are not joined. Measured on the bundled
# figure against its mesh from the 26 view-cube directions (pixels missing / at a wrong
# depth, means): slope 3: 10.5 % / 3.4 % (steep but continuous surfaces — the collar's
# and the base's tops seen from the side — fall apart into lone samples); 12: 8.0 % /
# 2.8 %; 16–24: the same; 60: skins begin (5.6 % at a wrong depth); every neighbour:
# 17 %. The ball and the blob improve too (silhouettes 0.93 → 0.78 %, 1.5 → 0.8 %).
DEFAULT_JOIN_SLOPE = 12.0
OBJECT_FACE_MIN_ANGLE = 2.0  # degrees: see Relief.min_view_angle
_CAMERA_KEYS = {"eye", "target", "up", "fov"}
_LIGHT_KEYS = {"direction", "color", "ambient"}
_RENDER_KEYS = {"background"}
_RELIEF_KEYS = {
    "color",
    "depth",
    "normal",
    "origin",
    "u_axis",
    "v_axis",
    "depth_axis",
    "join_threshold",
    "name",
}


class _Ctx:
    """Where we are in the file, for error messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def err(self, key: str, what: str) -> InputError:
        return InputError(f"{self.path}: {key}", what)

    def check_keys(self, table: dict[str, Any], allowed: set[str], where: str) -> None:
        for k in table:
            if k not in allowed:
                near = difflib.get_close_matches(k, sorted(allowed), n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else ""
                valid = ", ".join(sorted(allowed))
                raise self.err(f"{where}{k}", f"unknown key{hint}; valid keys: {valid}")


def load_scene(path: str | Path) -> Scene:
    """Load and check a scene file; raise InputError on the first problem."""
    p = Path(path)
    if not p.is_file():
        raise InputError(str(p), "no such scene file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise InputError(str(p), f"TOML syntax error: {e}") from None
    except UnicodeDecodeError:
        raise InputError(str(p), "not a text (UTF-8) file") from None
    ctx = _Ctx(p)
    ctx.check_keys(data, _TOP_KEYS, "")
    tables = {k: _array_of_tables(ctx, data, k) for k in ("relief", "object", "mesh")}
    if not any(tables.values()):
        raise InputError(
            str(p), "the scene has nothing to draw: add a [[relief]], [[object]] or [[mesh]]"
        )
    reliefs = [_relief(ctx, t, i, p.parent) for i, t in enumerate(tables["relief"])]
    scene = Scene(reliefs=reliefs, path=p)
    scene.objects = [_object(ctx, t, i, p.parent) for i, t in enumerate(tables["object"])]
    scene.meshes = [_mesh(ctx, t, i, p.parent) for i, t in enumerate(tables["mesh"])]
    if "camera" in data:
        scene.camera = _camera(ctx, _table(ctx, data, "camera"))
    if "light" in data:
        scene.light = _light(ctx, _table(ctx, data, "light"))
    if "environment" in data:
        scene.environment, scene.environment_name = _environment(
            ctx, _table(ctx, data, "environment"), p.parent
        )
    if "lightmap" in data:
        scene.lightmap = _lightmap(ctx, _table(ctx, data, "lightmap"))
    if "render" in data:
        render = _table(ctx, data, "render")
        ctx.check_keys(render, _RENDER_KEYS, "render.")
        if "background" in render:
            bg = _vec3(ctx, render["background"], "render.background")
            if np.any(bg < 0):
                raise ctx.err("render.background", "colour components must be >= 0")
            scene.background = bg
    return scene


def _array_of_tables(ctx: _Ctx, data: dict[str, Any], key: str) -> list[dict[str, Any]]:
    raw = data.get(key, [])
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise ctx.err(key, f"must be an array of tables: write [[{key}]]")
    return raw


def _string(ctx: _Ctx, t: dict[str, Any], key: str, where: str) -> str:
    v = t[key]
    if not isinstance(v, str) or not v:
        raise ctx.err(where + key, f"expected a file or folder name, got {v!r}")
    return v


def _object(ctx: _Ctx, t: dict[str, Any], i: int, base: Path) -> BoxObject:
    where = f"object[{i}]."
    ctx.check_keys(t, _OBJECT_KEYS, where)
    for k in ("textures", "center", "size"):
        if k not in t:
            raise ctx.err(where + k, "missing (required in every [[object]])")
    folder = base / _string(ctx, t, "textures", where)
    if not folder.is_dir():
        raise ctx.err(where + "textures", f"{folder} is not a folder (make one with relief bake)")
    center = _vec3(ctx, t["center"], where + "center")
    size = _vec3(ctx, t["size"], where + "size")
    if np.any(size <= 0):
        raise ctx.err(where + "size", f"every side must be > 0, got {list(size)}")
    slope = DEFAULT_JOIN_SLOPE
    if "join_slope" in t:
        slope = _number(ctx, t["join_slope"], where + "join_slope")
        if slope <= 0:
            raise ctx.err(where + "join_slope", f"must be > 0, got {slope}")
    name = t.get("name", folder.resolve().name)
    rotation = np.eye(3)
    if "rotation" in t:
        rotation = rotation_xyz(_vec3(ctx, t["rotation"], where + "rotation"))
    folder_meta = _folder_meta(folder)
    layers = _layer_count(ctx, t, where, folder_meta, folder)
    two_sided = _two_sided(ctx, t, where, folder_meta, folder)
    geometry_normals = _maps_source(ctx, t, where, folder_meta, folder, "normals") == "geometry"
    geometry_colors = _maps_source(ctx, t, where, folder_meta, folder, "colors") == "geometry"
    stack = [
        _face(folder, f, k, center, size, rotation, slope, f"{name}.{layer_stem(f, k)}")
        for k in range(1, layers + 1)
        for f in FACES
    ]
    for r in stack:
        r.two_sided = two_sided
        r.geometry_normals = geometry_normals
        r.geometry_colors = geometry_colors
    # Where each face's sheets end between texel centres, from the box's other faces: the
    # walls of a solid, so not on a two-sided surface (its faces hold either side of it).
    if not two_sided:
        held = [r for r in stack if r.mask is None or r.mask.any()]
        for r in held:
            r.edge_reach = exit_reaches(r, held)
    obj = BoxObject(
        name=str(name),
        center=center,
        size=size,
        faces=stack[: len(FACES)],
        layers=[r for r in stack[len(FACES) :] if r.mask is None or r.mask.any()],
        layer_count=layers,
        rotation=rotation,
    )
    # Where the bake put the source mesh: this table's own keys or the folder's object.toml.
    meta = t if "mesh" in t else folder_meta
    if meta is not None and "mesh" in meta:
        mesh_base = base if meta is t else folder
        obj.source_mesh = mesh_base / str(meta["mesh"])
        obj.baked_center = np.asarray(meta.get("center", center), float)
        obj.baked_size = np.asarray(meta.get("size", size), float)
        obj.source_up = _up(
            meta.get("mesh_up", "z"),
            lambda what: _object_error(ctx, where, "mesh_up", what, meta is t, folder),
        )
    return obj


def _object_error(
    ctx: _Ctx, where: str, key: str, what: str, own: bool, folder: Path
) -> InputError:
    """A bad ``key``: of this [[object]] (``own``), or of its folder's object.toml."""
    if own:
        return ctx.err(where + key, what)
    return InputError(f"{folder / 'object.toml'}: object[0].{key}", what)


def _up(value: Any, error: Any) -> str:
    """A model's up axis: "y" (glTF's) or "z" (the scenes'); ``error(what)`` otherwise."""
    if value not in UP_AXES:
        raise error(f"expected one of {', '.join(repr(u) for u in UP_AXES)}, got {value!r}")
    return str(value)


def _layer_count(
    ctx: _Ctx, t: dict[str, Any], where: str, meta: dict[str, Any] | None, folder: Path
) -> int:
    """How many layers of each face to load: the [[object]]'s ``layers`` (at most what the
    folder holds), else what the folder's object.toml records, else 1 (a folder baked
    before layers existed)."""
    recorded: Any = 1 if meta is None else meta.get("layers", 1)
    if (
        isinstance(recorded, bool)
        or not isinstance(recorded, int)
        or not 1 <= recorded <= MAX_LAYERS
    ):
        raise InputError(
            f"{folder / 'object.toml'}: object[0].layers",
            f"expected a whole number in 1..{MAX_LAYERS}, got {recorded!r}",
        )
    if "layers" not in t:
        return recorded
    asked = t["layers"]
    if isinstance(asked, bool) or not isinstance(asked, int) or not 1 <= asked <= MAX_LAYERS:
        raise ctx.err(
            where + "layers", f"expected a whole number in 1..{MAX_LAYERS}, got {asked!r}"
        )
    if asked > recorded:
        raise ctx.err(where + "layers", f"{folder} holds {recorded} layer(s) per face, not {asked}")
    return asked


def _two_sided(
    ctx: _Ctx, t: dict[str, Any], where: str, meta: dict[str, Any] | None, folder: Path
) -> bool:
    """Whether the object's faces may hold a surface's back side: the [[object]]'s
    ``two_sided``, else what the folder's object.toml records (a bake of an open or
    double-sided model), else False."""
    value, own = _own_or_recorded(t, meta, "two_sided", False)
    if not isinstance(value, bool):
        what = f"expected true or false, got {value!r}"
        raise _object_error(ctx, where, "two_sided", what, own, folder)
    return value


MAP_SOURCES = ("geometry", "texture")


def _maps_source(
    ctx: _Ctx, t: dict[str, Any], where: str, meta: dict[str, Any] | None, folder: Path, key: str
) -> str:
    """Where the faces' ``key`` maps ("normals", "colors") came from: "geometry" (the mesh's
    own normals, vertex colours and factors: read at full resolution) or "texture" (a
    texture went into them: mip-mapped, as the mesh reads it). The [[object]]'s own value,
    else what the folder's object.toml records, else "texture" (a folder baked before it was
    recorded draws as it did)."""
    value, own = _own_or_recorded(t, meta, key, "texture")
    if value not in MAP_SOURCES:
        what = f"expected one of {', '.join(repr(v) for v in MAP_SOURCES)}, got {value!r}"
        raise _object_error(ctx, where, key, what, own, folder)
    return str(value)


def _own_or_recorded(
    t: dict[str, Any], meta: dict[str, Any] | None, key: str, default: Any
) -> tuple[Any, bool]:
    """An [[object]] key's value — its own, else what its folder's object.toml records,
    else ``default`` — and whether it was its own (where an error points)."""
    own = key in t
    return (t[key] if own else (meta or {}).get(key, default)), own


def _folder_meta(folder: Path) -> dict[str, Any] | None:
    f = folder / "object.toml"
    if not f.is_file():
        return None
    try:
        objs = tomllib.loads(f.read_text(encoding="utf-8")).get("object", [])
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        raise InputError(str(f), "not a valid object.toml (bake the folder again)") from None
    return objs[0] if objs and isinstance(objs[0], dict) else None


def rotation_xyz(degrees: Vec3) -> np.ndarray:
    """Rotation about x, then y, then z (degrees), as a matrix."""
    ax, ay, az = np.radians(degrees)
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _face(
    folder: Path,
    face: str,
    layer: int,
    center: Vec3,
    size: Vec3,
    rotation: np.ndarray,
    slope: float,
    name: str,
) -> Relief:
    stem = layer_stem(face, layer)
    depth_file = next(
        (
            folder / f"{stem}_depth{ext}"
            for ext in (".png", ".exr", ".tif")
            if (folder / f"{stem}_depth{ext}").is_file()
        ),
        folder / f"{stem}_depth.png",
    )
    color_img, depth_img, depth = _read_maps(folder / f"{stem}_color.png", depth_file)
    px = color_img.pixels
    mask = px[:, :, 3] > 0.5 if px.shape[2] == 4 else None  # alpha: which texels hold surface
    if layer > 1 and mask is None:
        raise InputError(
            str(folder / f"{stem}_color.png"),
            "a later layer needs an alpha channel saying which texels hold surface",
        )
    normal, normal_bits = None, 32
    nfile = folder / f"{stem}_normal.png"
    if nfile.is_file():
        nimg = read_image(nfile)
        if nimg.pixels.shape[:2] != depth.shape or nimg.pixels.shape[2] < 3:
            raise InputError(
                str(nfile),
                f"normal map must be {depth.shape[1]}x{depth.shape[0]} with 3 channels like "
                f"its depth, got {nimg.pixels.shape[1]}x{nimg.pixels.shape[0]}x"
                f"{nimg.pixels.shape[2]}",
            )
        normal, normal_bits = np.ascontiguousarray(nimg.pixels[:, :, :3]), nimg.bits
    o, u, v, d = box_face_axes(np.zeros(3), size, face)
    o, u, v, d = center + rotation @ o, rotation @ u, rotation @ v, rotation @ d
    h, w = depth.shape
    color = _rgb(px)
    if mask is not None:  # a bilinear read at the coverage's edge must not blend in the void
        color = spread_into_empty(color, mask)
        normal = None if normal is None else spread_into_empty(normal, mask)
    texel = min(np.linalg.norm(u) / w, np.linalg.norm(v) / h)
    return Relief(
        color=color,
        depth=depth,
        origin=o,
        u_axis=u,
        v_axis=v,
        depth_axis=d,
        normal=normal,
        normal_bits=normal_bits,
        color_is_linear=color_img.is_float,
        color_bits=color_img.bits,
        depth_bits=depth_img.bits if not depth_img.is_float else 32,
        join_threshold=slope * texel / float(np.linalg.norm(d)),
        name=name,
        mask=mask,
        min_view_angle=OBJECT_FACE_MIN_ANGLE,
        closed=True,
        layer=layer,
    )


def spread_into_empty(color: np.ndarray, mask: np.ndarray, steps: int = 16) -> np.ndarray:
    """Give empty texels the mean colour (or normal) of their covered neighbours, up to
    ``steps`` texels deep, so a read at the edge of the coverage never blends in the
    background's black (or a normal of nothing): bilinear needs one texel, a mip level k
    2^k (four deep left dark dots along the blob's seams at 128×96, where its faces are
    read four levels down)."""
    out = color.copy()
    have = mask.copy()
    for _ in range(steps):
        acc = np.zeros_like(out)
        cnt = np.zeros(mask.shape, np.float32)
        for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            sh = np.roll(have, (dy, dx), axis=(0, 1))
            acc += np.roll(out, (dy, dx), axis=(0, 1)) * sh[:, :, None]
            cnt += sh
        grow = ~have & (cnt > 0)
        out[grow] = acc[grow] / cnt[grow][:, None]
        have |= grow
    return out


def _mesh(ctx: _Ctx, t: dict[str, Any], i: int, base: Path) -> MeshItem:
    where = f"mesh[{i}]."
    ctx.check_keys(t, _MESH_KEYS, where)
    if "file" not in t:
        raise ctx.err(where + "file", "missing (required in every [[mesh]])")
    path = base / _string(ctx, t, "file", where)
    up = _up(t["up"], lambda w: ctx.err(where + "up", w)) if "up" in t else default_up(path)
    mesh = load_model(path, up)
    if "name" in t:
        mesh.name = str(t["name"])
    return MeshItem(path=path, mesh=mesh, up=up)


def _table(ctx: _Ctx, data: dict[str, Any], key: str) -> dict[str, Any]:
    t = data[key]
    if not isinstance(t, dict):
        raise ctx.err(key, f"must be a table: write [{key}]")
    return t


def _number(ctx: _Ctx, value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ctx.err(key, f"expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ctx.err(key, f"must be finite, got {value!r}")
    return v


# Beyond this, float64 positions no longer resolve a texel of a unit-sized relief well, and
# products of coordinates (cross products, triple products) overflow.
MAX_COORDINATE = 1e9


def _vec3(ctx: _Ctx, value: Any, key: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise ctx.err(key, f"expected 3 numbers like [0.0, 1.0, 2.0], got {value!r}")
    v = np.array([_number(ctx, x, key) for x in value], dtype=np.float64)
    if np.any(np.abs(v) > MAX_COORDINATE):
        raise ctx.err(key, f"components must lie within ±{MAX_COORDINATE:g}, got {value!r}")
    return v


def _camera(ctx: _Ctx, t: dict[str, Any]) -> CameraSpec:
    ctx.check_keys(t, _CAMERA_KEYS, "camera.")
    for k in ("eye", "target"):
        if k not in t:
            raise ctx.err(f"camera.{k}", "missing (a [camera] needs eye and target)")
    eye = _vec3(ctx, t["eye"], "camera.eye")
    target = _vec3(ctx, t["target"], "camera.target")
    up = _vec3(ctx, t["up"], "camera.up") if "up" in t else np.array([0.0, 0.0, 1.0])
    fov = _number(ctx, t["fov"], "camera.fov") if "fov" in t else 45.0
    if not 0.0 < fov < 180.0:
        raise ctx.err("camera.fov", f"must lie strictly between 0 and 180 degrees, got {fov}")
    check_camera(eye, target, up, lambda k, w: ctx.err(f"camera.{k}", w))
    return CameraSpec(eye=eye, target=target, up=up, fov=fov)


def check_camera(eye: Vec3, target: Vec3, up: Vec3, err: Any) -> None:
    """Shared by the scene loader and the command line: a view must be well defined."""
    for name, vec in (("eye", eye), ("target", target), ("up", up)):
        if not np.all(np.abs(vec) <= MAX_COORDINATE):
            raise err(name, f"components must be finite and within ±{MAX_COORDINATE:g}")
    view = target - eye
    scale = max(np.linalg.norm(eye), np.linalg.norm(target), 1.0)
    if np.linalg.norm(view) <= 1e-12 * scale:
        raise err("target", "must differ from the eye")
    if np.linalg.norm(up) == 0.0:
        raise err("up", "must not be the zero vector")
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), up / np.linalg.norm(up))) < 1e-9:
        raise err("up", "must not be parallel to the viewing direction")


def _light(ctx: _Ctx, t: dict[str, Any]) -> Light:
    ctx.check_keys(t, _LIGHT_KEYS, "light.")
    direction = (
        _vec3(ctx, t["direction"], "light.direction")
        if "direction" in t
        else np.array([0.4, -0.5, 1.0])
    )
    n = np.linalg.norm(direction)
    if n == 0.0:
        raise ctx.err("light.direction", "must not be the zero vector")
    color = _vec3(ctx, t["color"], "light.color") if "color" in t else np.ones(3)
    if np.any(color < 0):
        raise ctx.err("light.color", "components must be >= 0")
    ambient = _number(ctx, t["ambient"], "light.ambient") if "ambient" in t else 0.15
    if not 0.0 <= ambient <= 1.0:
        raise ctx.err("light.ambient", f"must lie in [0, 1], got {ambient}")
    return Light(direction=direction / n, color=color, ambient=ambient)


def _environment(ctx: _Ctx, t: dict[str, Any], base: Path) -> tuple[CubeMap, str]:
    ctx.check_keys(t, _ENVIRONMENT_KEYS, "environment.")
    if ("latlong" in t) == ("faces" in t):
        raise ctx.err("environment", "give exactly one of latlong = FILE or faces = [6 files]")
    if "latlong" in t:
        path = base / _string(ctx, t, "latlong", "environment.")
        if not path.is_file():
            raise ctx.err("environment.latlong", f"{path}: no such image file")
        return load_latlong(path, f"{ctx.path}: environment.latlong"), path.name
    faces = t["faces"]
    if (
        not isinstance(faces, list)
        or len(faces) != 6
        or not all(isinstance(f, str) and f for f in faces)
    ):
        raise ctx.err(
            "environment.faces", f"expected 6 image files (+x, -x, +y, -y, +z, -z), got {faces!r}"
        )
    for name, f in zip(CUBE_FACES, faces, strict=True):
        if not (base / f).is_file():
            raise ctx.err(f"environment.faces ({name})", f"{base / f}: no such image file")
    return load_faces([base / f for f in faces], f"{ctx.path}: environment.faces"), "six faces"


def _lightmap(ctx: _Ctx, t: dict[str, Any]) -> LightMapSpec:
    ctx.check_keys(t, _LIGHTMAP_KEYS, "lightmap.")
    spec = LightMapSpec()
    if "source" in t:
        if t["source"] not in LIGHTMAP_SOURCES:
            raise ctx.err(
                "lightmap.source",
                f"expected one of {', '.join(LIGHTMAP_SOURCES)}, got {t['source']!r}",
            )
        spec.source = t["source"]
    if "size" in t:
        size = t["size"]
        if isinstance(size, bool) or not isinstance(size, int) or not 4 <= size <= 512:
            raise ctx.err("lightmap.size", f"expected an integer in 4..512, got {size!r}")
        spec.size = size
    if "exponent" in t:
        spec.exponent = _number(ctx, t["exponent"], "lightmap.exponent")
        if not 1.0 <= spec.exponent <= 10000.0:
            raise ctx.err("lightmap.exponent", f"must lie in [1, 10000], got {spec.exponent}")
    if "specular" in t:
        spec.specular = _vec3(ctx, t["specular"], "lightmap.specular")
        if np.any(spec.specular < 0):
            raise ctx.err("lightmap.specular", "components must be >= 0")
    return spec


def _relief(ctx: _Ctx, t: dict[str, Any], i: int, base: Path) -> Relief:
    where = f"relief[{i}]."
    ctx.check_keys(t, _RELIEF_KEYS, where)
    for k in ("color", "depth", "origin", "u_axis", "v_axis", "depth_axis"):
        if k not in t:
            raise ctx.err(f"{where}{k}", "missing (required in every [[relief]])")
    files = {}
    for k in ("color", "depth", "normal"):
        if k in t:
            if not isinstance(t[k], str) or not t[k]:
                raise ctx.err(f"{where}{k}", f"expected an image file name, got {t[k]!r}")
            files[k] = base / t[k]
    vecs = {k: _vec3(ctx, t[k], where + k) for k in ("origin", "u_axis", "v_axis", "depth_axis")}
    check_axes(
        vecs["u_axis"], vecs["v_axis"], vecs["depth_axis"], lambda k, w: ctx.err(where + k, w)
    )
    thr = math.inf
    if "join_threshold" in t:
        thr = _number(ctx, t["join_threshold"], where + "join_threshold")
        if thr < 0:
            raise ctx.err(where + "join_threshold", f"must be >= 0, got {thr}")
    name = t.get("name", Path(files["color"]).stem)
    if not isinstance(name, str):
        raise ctx.err(where + "name", f"expected a string, got {name!r}")

    color_img, depth_img, depth = _read_maps(files["color"], files["depth"])
    color = _rgb(color_img.pixels)
    normal, normal_bits = None, 32
    if "normal" in files:
        nimg = read_image(files["normal"])
        normal_bits = 32 if nimg.is_float else nimg.bits
        if nimg.pixels.shape[2] < 3:
            raise InputError(str(files["normal"]), "a normal map needs 3 channels (x, y, z)")
        if nimg.pixels.shape[:2] != depth.shape:
            raise InputError(
                str(files["normal"]),
                f"normal map is {nimg.pixels.shape[1]}x{nimg.pixels.shape[0]} but depth is "
                f"{depth.shape[1]}x{depth.shape[0]}: they must match",
            )
        normal = np.ascontiguousarray(nimg.pixels[:, :, :3])
    return Relief(
        color=color,
        depth=depth,
        normal=normal,
        normal_bits=normal_bits,
        color_is_linear=color_img.is_float,
        color_bits=color_img.bits,
        depth_bits=depth_img.bits if not depth_img.is_float else 32,
        join_threshold=thr,
        name=name,
        **vecs,
    )


def _rgb(px: np.ndarray) -> np.ndarray:
    """Grey, grey+alpha, RGB or RGBA → RGB float32 (alpha is not coverage here)."""
    c = px.shape[2]
    rgb = np.repeat(px[:, :, :1], 3, axis=2) if c < 3 else px[:, :, :3]
    return np.ascontiguousarray(rgb, dtype=np.float32)


def _read_maps(color_file: Path, depth_file: Path) -> tuple[Image, Image, np.ndarray]:
    """A relief's colour and depth images, checked: the same size, depth in [0, 1]."""
    color_img = read_image(color_file)
    depth_img = read_image(depth_file)
    depth = np.ascontiguousarray(depth_img.pixels[:, :, 0])
    ch, cw = color_img.pixels.shape[:2]
    if (ch, cw) != depth.shape:
        raise InputError(
            str(depth_file),
            f"depth is {depth.shape[1]}x{depth.shape[0]} but colour "
            f"{color_file.name} is {cw}x{ch}: they must match",
        )
    check_depth(depth, str(depth_file))
    return color_img, depth_img, depth


def check_depth(depth: np.ndarray, where: str) -> None:
    if not np.all(np.isfinite(depth)):
        n = int(np.count_nonzero(~np.isfinite(depth)))
        raise InputError(where, f"depth has {n} NaN or infinite samples; it must lie in [0, 1]")
    lo, hi = float(depth.min()), float(depth.max())
    if lo < 0.0 or hi > 1.0:
        raise InputError(where, f"depth must lie in [0, 1], found values from {lo:g} to {hi:g}")


def check_axes(u: Vec3, v: Vec3, d: Vec3, err: Any) -> None:
    """The three axes must span space: none zero, not coplanar (relative to their lengths)."""
    for name, a in (("u_axis", u), ("v_axis", v), ("depth_axis", d)):
        if np.linalg.norm(a) == 0.0:
            raise err(name, "must not be the zero vector")
    n = np.cross(u, v)
    if np.linalg.norm(n) <= 1e-9 * np.linalg.norm(u) * np.linalg.norm(v):
        raise err("v_axis", "is parallel to u_axis: the capture plane is degenerate")
    vol = abs(float(np.dot(n, d)))
    if vol <= 1e-9 * np.linalg.norm(u) * np.linalg.norm(v) * np.linalg.norm(d):
        raise err("depth_axis", "lies in the plane of u_axis and v_axis: the axes are coplanar")
