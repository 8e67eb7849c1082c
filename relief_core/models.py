"""A user's model file as a Mesh with its materials: OBJ + MTL, glTF 2.0 (``.gltf`` with
its buffers and images, ``.glb``), PLY (vertex colours), STL, and whatever else trimesh
reads.

trimesh does the reading: the scene graph, buffers, primitives, images. What it drops and
a relief bake needs is taken from the file itself: a glTF's samplers (wrap modes), exact
factors, normal-map scale, alpha cutoff and tangents, and the names of images it could not
read (so that a missing texture is a warning that names the file, never a silent grey).
What this viewer cannot draw is said in one line: an unsupported extension is an error
(the geometry would be wrong), an unreadable image or an ignored feature a warning.

Colour: base-colour textures and 8-bit vertex colours (PLY, OBJ) are sRGB-encoded; glTF
vertex colours and factors are linear. The Mesh holds linear vertex colours and textures as
stored with their encoding (scene.Texture); decoding happens where they are filtered, on
the GPU.
"""

# trimesh takes about a second to import: it is imported where a model is read or made
# (here and in model_scene), so that loading a scene without models never pays for it.

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import re
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from relief_core.errors import InputError
from relief_core.meshes import shaded, tangents_from_uv
from relief_core.scene import Material, Mesh, Part, Texture

# The default material of a mesh without colours: a light grey (sRGB 0.72, 0.72, 0.70).
DEFAULT_SRGB = np.array([0.72, 0.72, 0.70])
MODEL_SUFFIXES = (".obj", ".gltf", ".glb", ".ply", ".stl", ".off")
GLTF_SUFFIXES = (".gltf", ".glb")
UP_AXES = ("y", "z")
# glTF extensions whose absence changes the geometry: an error, not a warning.
_GEOMETRY_EXTENSIONS = {
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_mesh_quantization",
}
# Extensions trimesh applies itself, or that only touch what this viewer does not shade
# (metallic-roughness, clearcoat, transmission, lights: the modes are its own).
_HARMLESS_PREFIXES = ("KHR_materials_", "KHR_lights_punctual", "EXT_lights")
_GL_WRAPS = {10497: "repeat", 33648: "mirror", 33071: "clamp"}


class ModelWarning(UserWarning):
    """Something in a model that is drawn differently from its file (an unreadable image,
    an ignored extension): the command line prints it as one line."""


def warn(where: str, what: str) -> None:
    warnings.warn(f"{where}: {what}", ModelWarning, stacklevel=2)


def default_up(path: Path) -> str:
    """glTF is Y-up by its specification; every other format is taken as Z-up."""
    return "y" if path.suffix.lower() in GLTF_SUFFIXES else "z"


# A Y-up model turned into the scenes' Z-up frame, as Blender imports glTF: +90° about x,
# (x, y, z) → (x, −z, y).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def load_model(path: Path, up: str = "z", two_sided: bool = False) -> Mesh:
    """The model in ``path``, turned from its ``up`` axis into Z-up; every material
    double-sided when ``two_sided``. Raises InputError on what cannot be drawn; warns
    (ModelWarning) on what is drawn differently."""
    import trimesh

    if not path.is_file():
        raise InputError(str(path), "no such mesh file")
    if up not in UP_AXES:
        raise InputError("--up", f"must be one of {', '.join(UP_AXES)}, got {up!r}")
    try:
        if path.suffix.lower() in GLTF_SUFFIXES:
            scene, info = _read_gltf(path)
        else:
            scene = trimesh.load(str(path), force="scene", process=False)
            info = _obj_info(path) if path.suffix.lower() == ".obj" else _FileInfo()
    except InputError:
        raise
    except Exception as e:  # trimesh raises many kinds for bad files
        raise InputError(str(path), f"cannot read this mesh ({type(e).__name__}: {e})") from None
    mesh = _flatten(scene, info, path)
    if up == "y":
        mesh = mesh.transformed(Y_UP_TO_Z_UP, np.zeros(3))
    if two_sided:
        for m in mesh.materials:
            m.double_sided = True
    return mesh


def model_files(path: Path) -> list[Path]:
    """The model file and the files it names (an OBJ's MTL and images, a glTF's buffers and
    images) that exist: what a bake of it depends on."""
    out = [path]
    suffix = path.suffix.lower()
    try:
        if suffix == ".gltf":
            header = json.loads(path.read_text(encoding="utf-8"))
            uris = [b.get("uri") for b in header.get("buffers", [])]
            uris += [i.get("uri") for i in header.get("images", [])]
            out += [path.parent / u for u in uris if u and not u.startswith("data:")]
        elif suffix == ".obj":
            for mtl in _mtl_files(path):
                out.append(mtl)
                maps = (m.get("map_kd") for m in _mtl_materials(mtl).values())
                out += [mtl.parent / f for f in maps if f]
    except (OSError, ValueError, UnicodeDecodeError):
        pass  # an unreadable model is reported by load_model
    return [p for p in out if p.is_file()]


# --- glTF ----------------------------------------------------------------------------------


@dataclass
class _FileInfo:
    """What the file says of its materials beyond what trimesh keeps. A glTF's, by the
    material's index (trimesh keeps a material's name, so the pre-pass names each by its
    index); an OBJ's map_Kd image and Kd colour, by material name."""

    gltf_materials: list[dict[str, Any]] = field(default_factory=list)
    obj_materials: dict[str, dict[str, Any]] = field(default_factory=dict)


_MATERIAL_TAG = "relief-material-"


def _read_gltf(path: Path) -> tuple[Any, _FileInfo]:
    import trimesh
    from trimesh.resolvers import FilePathResolver

    raw = path.read_bytes()
    glb = path.suffix.lower() == ".glb"
    if glb:
        header, binary = _glb_chunks(raw, path)
    else:
        try:
            header, binary = json.loads(raw.decode("utf-8")), b""
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise InputError(str(path), f"not a glTF file (JSON: {e})") from None
    _check_extensions(header, path)
    _check_buffers(header, path, glb)
    info = _FileInfo(gltf_materials=_material_info(header, path))
    # trimesh keeps custom vertex attributes ('_' first) and material names: expose the
    # tangents and name each material by its index.
    for mesh in header.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attrs = prim.get("attributes", {})
            if "TANGENT" in attrs:
                attrs["_TANGENT"] = attrs.pop("TANGENT")
    for i, mat in enumerate(header.get("materials", [])):
        mat["name"] = f"{_MATERIAL_TAG}{i}"
    text = json.dumps(header).encode("utf-8")
    data = _glb_pack(text, binary) if glb else text
    resolver = FilePathResolver(str(path.parent / "x"))
    scene = trimesh.load(
        io.BytesIO(data), file_type="glb" if glb else "gltf", resolver=resolver, process=False
    )
    return scene, info


def _glb_chunks(raw: bytes, path: Path) -> tuple[dict[str, Any], bytes]:
    if len(raw) < 20 or raw[:4] != b"glTF":
        raise InputError(str(path), "not a binary glTF file (no 'glTF' header)")
    version = struct.unpack_from("<I", raw, 4)[0]
    if version != 2:
        raise InputError(str(path), f"glTF version {version}: only glTF 2.0 is read")
    chunks: dict[bytes, bytes] = {}
    at = 12
    while at + 8 <= len(raw):
        length, kind = struct.unpack_from("<I4s", raw, at)
        chunks.setdefault(kind, raw[at + 8 : at + 8 + length])
        at += 8 + length
    try:
        header = json.loads(chunks[b"JSON"].decode("utf-8"))
    except (KeyError, UnicodeDecodeError, json.JSONDecodeError):
        raise InputError(str(path), "the binary glTF's JSON chunk is missing or broken") from None
    return header, chunks.get(b"BIN\x00", b"")


def _glb_pack(text: bytes, binary: bytes) -> bytes:
    text += b" " * (-len(text) % 4)
    binary += b"\x00" * (-len(binary) % 4)
    out = struct.pack("<I4s", len(text), b"JSON") + text
    if binary:
        out += struct.pack("<I4s", len(binary), b"BIN\x00") + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(out)) + out


def _check_extensions(header: dict[str, Any], path: Path) -> None:
    required = set(header.get("extensionsRequired", []))
    for ext in sorted(required & _GEOMETRY_EXTENSIONS):
        raise InputError(
            str(path),
            f"uses {ext}, which this viewer does not read: write the model without it "
            "(e.g. gltf-transform copy, or Blender's export without compression)",
        )
    for ext in sorted(set(header.get("extensionsUsed", [])) - _GEOMETRY_EXTENSIONS):
        if not ext.startswith(_HARMLESS_PREFIXES):
            warn(str(path), f"extension {ext} is not supported: drawn without it")


def _check_buffers(header: dict[str, Any], path: Path, glb: bool) -> None:
    for i, b in enumerate(header.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            if not glb:
                raise InputError(str(path), f"buffer {i} has no uri")
            continue
        if not uri.startswith("data:") and not (path.parent / uri).is_file():
            raise InputError(str(path.parent / uri), f"the glTF's buffer {i} is missing")


def _material_info(header: dict[str, Any], path: Path) -> list[dict[str, Any]]:
    textures, images, samplers = (header.get(k, []) for k in ("textures", "images", "samplers"))

    def texture(ref: dict[str, Any] | None, what: str, name: str) -> dict[str, Any] | None:
        if not isinstance(ref, dict) or "index" not in ref:
            return None
        if ref.get("texCoord", 0) != 0:
            warn(
                str(path),
                f"material {name}: {what} reads TEXCOORD_{ref['texCoord']}; drawn with TEXCOORD_0",
            )
        if "KHR_texture_transform" in ref.get("extensions", {}):
            warn(str(path), f"material {name}: {what}'s KHR_texture_transform is ignored")
        tex = textures[ref["index"]] if ref["index"] < len(textures) else {}
        sampler = samplers[tex["sampler"]] if tex.get("sampler", -1) in range(len(samplers)) else {}
        wrap = tuple(_GL_WRAPS.get(sampler.get(k, 10497), "repeat") for k in ("wrapS", "wrapT"))
        src = tex.get("source")
        image = images[src] if isinstance(src, int) and src < len(images) else {}
        label = image.get("uri") or f"embedded image {src}"
        if str(label).startswith("data:"):
            label = f"embedded image {src}"
        return {"wrap": wrap, "name": str(label), "scale": float(ref.get("scale", 1.0))}

    out = []
    for i, mat in enumerate(header.get("materials", [])):
        name = str(mat.get("name", f"#{i}"))
        pbr = mat.get("pbrMetallicRoughness", {})
        out.append(
            {
                "name": name,
                "factor": np.asarray(pbr.get("baseColorFactor", [1, 1, 1, 1]), float),
                "base": texture(pbr.get("baseColorTexture"), "baseColorTexture", name),
                "normal": texture(mat.get("normalTexture"), "normalTexture", name),
                "alpha_mode": str(mat.get("alphaMode", "OPAQUE")),
                "cutoff": float(mat.get("alphaCutoff", 0.5)),
                "double_sided": bool(mat.get("doubleSided", False)),
            }
        )
    return out


# --- OBJ -----------------------------------------------------------------------------------


def _mtl_files(obj: Path) -> list[Path]:
    names = re.findall(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", obj.read_bytes(), re.MULTILINE)
    return [obj.parent / n.decode("utf-8", "replace") for n in names]


def _mtl_materials(mtl: Path) -> dict[str, dict[str, Any]]:
    """Each material's map_Kd file and Kd colour as the MTL writes them (trimesh keeps Kd
    as 8-bit and drops the name of an image it could not read)."""
    out: dict[str, dict[str, Any]] = {}
    current: dict[str, Any] = {}
    for line in mtl.read_text(encoding="utf-8", errors="replace").splitlines():
        parts = line.strip().split(maxsplit=1)
        if len(parts) < 2:
            continue
        key = parts[0].lower()
        if key == "newmtl":
            current = out.setdefault(parts[1].strip(), {})
        elif key == "map_kd":
            current["map_kd"] = parts[1].strip()
        elif key == "kd":
            with contextlib.suppress(ValueError):  # trimesh has read what it could
                current["kd"] = [float(x) for x in parts[1].split()[:3]]
    return out


def _obj_info(path: Path) -> _FileInfo:
    """The OBJ's materials as its MTL files write them."""
    materials: dict[str, dict[str, Any]] = {}
    for mtl in _mtl_files(path):
        if not mtl.is_file():
            warn(str(mtl), "the OBJ's material library is missing: drawn in the default grey")
            continue
        for name, m in _mtl_materials(mtl).items():
            if "map_kd" in m:
                m["map_kd"] = str(mtl.parent / m["map_kd"])
            materials[name] = m
    return _FileInfo(obj_materials=materials)


# --- one Mesh from trimesh's scene ---------------------------------------------------------


def _flatten(scene: Any, info: _FileInfo, path: Path) -> Mesh:
    """Every geometry of the scene graph, moved by its node's transform, as one Mesh whose
    parts keep their materials."""
    import trimesh

    pieces: list[Mesh] = []
    materials: list[Material] = []
    keys: dict[Any, int] = {}
    for node in scene.graph.nodes_geometry:
        matrix, name = scene.graph[node]
        geom = scene.geometry.get(name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        piece, key, material = _piece(geom, info, path)
        if key not in keys:
            keys[key] = len(materials)
            materials.append(material)
        piece.parts = [Part(0, len(piece.faces), keys[key])]
        m = np.asarray(matrix, float)
        if not np.allclose(m, np.eye(4)):
            piece = piece.transformed(m[:3, :3], m[:3, 3])
        pieces.append(piece)
    if not pieces:
        raise InputError(str(path), "holds no triangles")
    mesh = _concatenate(pieces, materials, path.stem)
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError(str(path), "has NaN or infinite vertex coordinates")
    return mesh


def _piece(geom: Any, info: _FileInfo, path: Path) -> tuple[Mesh, Any, Material]:
    """One trimesh geometry as a Mesh of one part, the key of its material (shared
    materials are one) and the material."""

    v = np.asarray(geom.vertices, np.float64)
    f = np.asarray(geom.faces, np.int64)
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise InputError(str(path), "a face refers to a vertex that does not exist")
    visual = getattr(geom, "visual", None)
    kind = getattr(visual, "kind", None)
    colors = np.ones((len(v), 4), np.float32)
    uv = None
    material, key = _default_material(), "default"
    if kind == "vertex":
        colors = _srgb_colors(np.asarray(visual.vertex_colors))
        material, key = Material(name="vertex colours"), "vertex colours"
    elif kind == "face":
        # Face colours: every face its own vertices, coloured.
        fc = _srgb_colors(np.asarray(visual.face_colors))
        v, f = v[f.reshape(-1)], np.arange(f.size).reshape(-1, 3)
        colors = np.repeat(fc, 3, axis=0)
        material, key = Material(name="face colours"), "vertex colours"
    elif kind == "texture" or hasattr(visual, "material"):
        material, key = _material(visual.material, info, path)
        if getattr(visual, "uv", None) is not None and len(visual.uv) == len(v):
            uv = np.asarray(visual.uv, np.float64).copy()
            uv[:, 1] = 1.0 - uv[:, 1]  # trimesh's v runs up from the bottom row
            uv = np.where(np.isfinite(uv), uv, 0.0).astype(np.float32)
        vc = getattr(visual, "vertex_attributes", {}).get("color")
        if vc is not None and len(vc) == len(v):
            colors = _linear_colors(np.asarray(vc))
    if uv is None and (material.base_texture is not None or material.normal_texture is not None):
        warn(
            str(path),
            f"material {material.name} has a texture but its mesh no texture "
            "coordinates: drawn with its factor",
        )
        material.base_texture = material.normal_texture = None
    normals = None
    if "vertex_normals" in geom._cache:  # the file's own (trimesh's cache holds them)
        normals = np.asarray(geom.vertex_normals, np.float64)
        if normals.shape != v.shape or not np.all(np.isfinite(normals)):
            normals = None
    tangents = None
    raw_t = getattr(geom, "vertex_attributes", {}).get("_TANGENT")
    if raw_t is not None and len(raw_t) == len(v) and np.asarray(raw_t).shape[1] == 4:
        tangents = np.asarray(raw_t, np.float32)
    welded = _welded(v, f)  # (once: both questions below take it)
    closed = is_closed(v, f, welded)
    if closed:
        f, normals, tangents = _outward(v, f, normals, tangents, welded)
    mesh = shaded(v, f.astype(np.int32), colors, geom.metadata.get("name", "part"), normals, uv)
    if material.normal_texture is not None and mesh.uv is not None:
        if tangents is not None and normals is not None:
            mesh.tangents = tangents
        else:
            mesh.tangents = tangents_from_uv(mesh)
    if not closed:
        # An open surface (a scan with holes, a sheet, a cup) is seen from both sides.
        material = _copy(material)
        material.double_sided = True
        key = (key, "open")
    return mesh, key, material


Welded = tuple[np.ndarray, np.ndarray]  # what _welded gives


def is_closed(v: np.ndarray, f: np.ndarray, welded: Welded | None = None) -> bool:
    """Whether the triangles close a volume: with vertices at one position taken as one (a
    texture's seams split them), every edge is shared by exactly two triangles. ``welded``:
    ``_welded(v, f)``, where the caller has it."""
    if len(f) == 0:
        return False
    w = (welded or _welded(v, f))[0]
    edges = np.sort(np.concatenate([w[:, [0, 1]], w[:, [1, 2]], w[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def bounds_volume(v: np.ndarray, f: np.ndarray) -> bool:
    """Whether the triangles close volumes and all wind one way round them: every edge
    shared by two triangles that walk it in opposite directions (``is_closed``, and no edge
    walked the same way twice). Along any line the surfaces it enters then outnumber those
    it leaves by how many volumes it is inside (the bake's ``winding``)."""
    welded = _welded(v, f)
    return is_closed(v, f, welded) and _wound_one_way(welded[0])


def _wound_one_way(w: np.ndarray) -> bool:
    """Whether no edge of the welded triangles ``w`` is walked the same way by two of them
    (where it is, which side is out is not theirs to say)."""
    directed = np.concatenate([w[:, [0, 1]], w[:, [1, 2]], w[:, [2, 0]]])
    return len(np.unique(directed, axis=0)) == len(directed)


def _welded(v: np.ndarray, f: np.ndarray) -> Welded:
    """The triangles with vertices at one position taken as one (a texture's seams split
    them), and which of ``f`` they are: a triangle with two corners at one position (at a
    pole of a UV sphere) is no surface, and is left out."""
    _, weld = np.unique(v, axis=0, return_inverse=True)
    w = weld.reshape(-1)[f]
    real = (w[:, 0] != w[:, 1]) & (w[:, 1] != w[:, 2]) & (w[:, 2] != w[:, 0])
    return w[real], real


def _outward(
    v: np.ndarray,
    f: np.ndarray,
    normals: np.ndarray | None,
    tangents: np.ndarray | None,
    welded: Welded | None = None,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """A closed surface's triangles wound outward, and its normals and tangents (x, y, z,
    handedness) with them: reversed where they all wind inward (a model exported inside
    out, whose signed volume is negative).

    The bake's later layers are the surfaces whose triangles face the box face, so an
    inside-out model gave them its back sides: the three materials' pillar, behind the cone,
    was in none of its layers, and 2.4 % of the pixels over its view sphere were at a wrong
    depth. Triangles that wind both ways across an edge are left as they are (which way is
    out is then not theirs to say), and so are the file's normals where they already point
    out (only the winding was turned). ``welded`` as ``is_closed``'s."""
    w, real = welded or _welded(v, f)
    if not _wound_one_way(w):
        return f, normals, tangents  # some edge is walked the same way by both its triangles
    # About the centroid: the signed volume of a model far from the origin keeps its digits.
    a, b, c = (v[f[real, k]] - v.mean(axis=0) for k in range(3))
    n = np.cross(b - a, c - a)
    if np.einsum("ij,ij->", a, n) >= 0.0:  # six times the signed volume
        return f, normals, tangents
    if normals is not None and np.einsum("fkc,fc->", normals[f[real]], n) > 0.0:
        normals = -normals  # they followed the winding inward
        if tangents is not None:
            # The bitangent, handedness × (normal × tangent), stays where the surface has it.
            tangents = tangents * np.array([1.0, 1.0, 1.0, -1.0], np.float32)
    return np.ascontiguousarray(f[:, ::-1]), normals, tangents


def _default_material() -> Material:
    rgba = np.ones(4)
    rgba[:3] = srgb_to_linear(DEFAULT_SRGB)
    return Material(name="default", base_color=rgba)


def _copy(m: Material) -> Material:

    return dataclasses.replace(m, base_color=m.base_color.copy())


def _material(mat: Any, info: _FileInfo, path: Path) -> tuple[Material, Any]:
    """Our Material from trimesh's (glTF PBRMaterial or OBJ SimpleMaterial), with what the
    file itself says where trimesh dropped it."""
    name = str(getattr(mat, "name", None) or "material")
    if name.startswith(_MATERIAL_TAG):  # a glTF material: the file has the rest
        index = int(name[len(_MATERIAL_TAG) :])
        return _gltf_material(mat, info.gltf_materials[index], path), ("gltf", index)
    out = Material(name=name)
    image = getattr(mat, "image", None)
    if image is None:
        image = getattr(mat, "baseColorTexture", None)
    mtl = info.obj_materials.get(name, {})
    if image is not None:
        # OBJ: map_Kd alone when there is one (as Blender reads it), else Kd, linear.
        out.base_texture = _texture(image, True, ("repeat", "repeat"), f"{path.name}: {name}")
    elif "kd" in mtl:
        out.base_color = np.array([*mtl["kd"], 1.0])
    elif getattr(mat, "diffuse", None) is not None:
        out.base_color = np.asarray(mat.diffuse, float)[:4] / 255.0
    if mtl.get("map_kd") and image is None:
        warn(mtl["map_kd"], f"cannot read the image of material {name}: drawn with its Kd")
    return out, ("material", id(mat))


def _gltf_material(mat: Any, meta: dict[str, Any], path: Path) -> Material:
    mode = meta["alpha_mode"]
    if mode not in ("OPAQUE", "MASK", "BLEND"):
        warn(str(path), f"material {meta['name']}: alphaMode {mode!r} is not glTF's: opaque")
        mode = "OPAQUE"
    if mode == "BLEND":
        warn(
            str(path),
            f"material {meta['name']}: alphaMode BLEND is drawn as MASK at alpha 0.5 "
            "(a relief texture holds one opaque surface per texel)",
        )
    out = Material(
        name=meta["name"],
        base_color=meta["factor"],
        alpha_mode=mode,
        alpha_cutoff=meta["cutoff"] if mode == "MASK" else 0.5,
        double_sided=meta["double_sided"],
    )
    for key, attr, srgb in (("base", "baseColorTexture", True), ("normal", "normalTexture", False)):
        ref = meta[key]
        if ref is None:
            continue
        image = getattr(mat, attr, None)
        if image is None:
            fallback = "its factor" if key == "base" else "the mesh's own normals"
            warn(
                str(path.parent / ref["name"])
                if "embedded" not in ref["name"]
                else f"{path}: {ref['name']}",
                f"cannot read the {attr} of material {meta['name']}: drawn with {fallback}",
            )
            continue
        tex = _texture(image, srgb, ref["wrap"], ref["name"])
        if key == "base":
            out.base_texture = tex
        else:
            out.normal_texture, out.normal_scale = tex, ref["scale"]
    return out


def _texture(image: Any, srgb: bool, wrap: tuple[str, str], name: str) -> Texture:
    """A PIL image (what trimesh gives) as an RGBA Texture, top row first."""
    img = image.convert("RGBA") if image.mode != "RGBA" else image
    pixels = np.ascontiguousarray(np.asarray(img, np.uint8))
    return Texture(pixels=pixels, srgb=srgb, wrap=wrap, name=name)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)


def _srgb_colors(c: np.ndarray) -> np.ndarray:
    """8-bit RGB(A) colours, sRGB-encoded (PLY, OBJ) → linear RGBA float32."""
    c = np.asarray(c, np.float64)
    scale = 255.0 if c.dtype.kind in "ui" or c.max(initial=0) > 1.0 else 1.0
    out = np.ones((len(c), 4))
    out[:, :3] = srgb_to_linear(c[:, :3] / scale)
    if c.shape[1] > 3:
        out[:, 3] = c[:, 3] / scale
    return out.astype(np.float32)


def _linear_colors(c: np.ndarray) -> np.ndarray:
    """glTF COLOR_0 (linear; float, or normalised integers) → RGBA float32."""
    scale = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(c.dtype, 1.0)
    c = c.astype(np.float64) / scale
    out = np.ones((len(c), 4))
    out[:, : min(4, c.shape[1])] = c[:, :4]
    return out.astype(np.float32)


def _concatenate(pieces: list[Mesh], materials: list[Material], name: str) -> Mesh:
    """The pieces as one Mesh, faces grouped by material."""
    order = sorted(range(len(pieces)), key=lambda i: pieces[i].part_list()[0].material)
    offsets = np.cumsum([0] + [len(p.vertices) for p in pieces])
    faces, parts = [], []
    first = 0
    for i in order:
        p = pieces[i]
        faces.append(p.faces + offsets[i])
        m = p.part_list()[0].material
        if parts and parts[-1].material == m:
            parts[-1] = Part(parts[-1].first, parts[-1].count + len(p.faces), m)
        else:
            parts.append(Part(first, len(p.faces), m))
        first += len(p.faces)

    def stack(attr: str, width: int, fill: float) -> np.ndarray | None:
        arrays = [getattr(p, attr) for p in pieces]
        if all(a is None for a in arrays):
            return None
        return np.concatenate(
            [
                a if a is not None else np.full((len(p.vertices), width), fill, np.float32)
                for a, p in zip(arrays, pieces, strict=True)
            ]
        ).astype(np.float32)

    tangents = stack("tangents", 4, 0.0)
    return Mesh(
        vertices=np.concatenate([p.vertices for p in pieces]),
        faces=np.concatenate(faces).astype(np.int32),
        normals=np.concatenate([p.normals for p in pieces]).astype(np.float32),
        colors=np.concatenate([_rgba(p.colors) for p in pieces]),
        uv=stack("uv", 2, 0.0),
        tangents=tangents,
        materials=materials,
        parts=parts,
        name=name,
    )


def _rgba(c: np.ndarray) -> np.ndarray:
    if c.shape[1] == 4:
        return c.astype(np.float32)
    return np.concatenate([c, np.ones((len(c), 1))], axis=1).astype(np.float32)
