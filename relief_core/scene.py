"""Scene data (docs/design.md, "Scene file"): reliefs, objects, meshes, camera, light,
environment — what a frame needs and nothing more, each value already checked by the
loader (scene_file.py). Plain data over numpy; nothing here reads a file.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

Vec3 = np.ndarray  # float64, shape (3,)


@dataclass(frozen=True)
class SurfaceExtent:
    """Where a relief's surface can be: a rectangle of the source (texel units, the
    half-texel border included) and a depth range. The whole quad and [0, 1] always do;
    an object face's coverage and depths are usually far smaller.

    ``lines``, when known, holds each padded sample column's and row's depth range over its
    valid samples — (col_lo, col_hi, row_lo, row_hi), NaN where a line has none — from
    which the pre-warped samples' bounding box follows exactly (see ``warp_bounds``).
    """

    x0: float
    y0: float
    x1: float
    y1: float
    d0: float
    d1: float
    lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, compare=False
    )

    @property
    def empty(self) -> bool:
        """No texel holds surface (an object's face that sees its model only edge-on)."""
        return self.x1 <= self.x0 or self.y1 <= self.y0

    @staticmethod
    def whole(w: int, h: int) -> SurfaceExtent:
        return SurfaceExtent(-0.5, -0.5, w - 0.5, h - 0.5, 0.0, 1.0)


# Relief's cached properties that its depth scale leaves as they are (with_depth_scale).
_SCALE_FREE = ("extent", "contour", "plane_normal")


@dataclass(frozen=True)
class Contour:
    """Where a masked surface ends: half a texel beyond its last texel centres (as the quad's
    surface ends at its border, half a texel beyond its edge texels). Each empty texel next
    to surface holds a *contour sample* there: the values of the texel it borders
    (``source``, a flat index), moved toward it by ``shift`` texels (x right, y down the
    rows; ±½ or 0 each) — along a side, or diagonally at a corner. An empty texel between
    two sides (a one-texel gap) holds none: it cannot stand at both."""

    source: np.ndarray  # (H, W) int64: the texel a contour sample copies; −1: none
    shift: np.ndarray  # (H, W, 2) float32: its position's offset from the texel centre

    @staticmethod
    def of(mask: np.ndarray) -> Contour:
        h, w = mask.shape
        source = np.full((h, w), -1, np.int64)
        shift = np.zeros((h, w, 2), np.float32)
        m = np.pad(mask, 1)  # (a border of no surface)

        def at(dy: int, dx: int) -> np.ndarray:  # the neighbour at (+dy, +dx) holds surface
            return m[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]

        empty = ~mask
        # Along a side: one neighbour across it holds surface, the opposite one none.
        sx = np.where(at(0, -1) & ~at(0, 1), -1, np.where(at(0, 1) & ~at(0, -1), 1, 0))
        sy = np.where(at(-1, 0) & ~at(1, 0), -1, np.where(at(1, 0) & ~at(-1, 0), 1, 0))
        gap = (at(0, -1) & at(0, 1)) | (at(-1, 0) & at(1, 0))
        # At a corner: no neighbour across a side, a diagonal one holds surface.
        alone = empty & (sx == 0) & (sy == 0) & ~gap
        for dy, dx in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            take = alone & at(dy, dx)
            sx = np.where(take, dx, sx)
            sy = np.where(take, dy, sy)
            alone &= ~take
        yy, xx = np.mgrid[0:h, 0:w]
        # Across two sides (inside an L): the corner texel between them if it holds surface,
        # else the one across x.
        ty, tx = yy + sy, xx + sx
        corner = (sx != 0) & (sy != 0)
        ok = mask[np.clip(ty, 0, h - 1), np.clip(tx, 0, w - 1)]
        ty = np.where(corner & ~ok, yy, ty)
        take = empty & ~gap & ((sx != 0) | (sy != 0))
        source[take] = (ty * w + tx)[take]
        shift[..., 0] = np.where(take, 0.5 * sx, 0.0)
        shift[..., 1] = np.where(take, 0.5 * sy, 0.0)
        return Contour(source, shift)

    def apply(self, image: np.ndarray) -> np.ndarray:
        """A per-texel image (H, W[, C]) with each contour sample holding its source's value."""
        flat = image.reshape(image.shape[0] * image.shape[1], *image.shape[2:])
        out = image.copy()
        has = self.source >= 0
        out[has] = flat[self.source[has]]
        return out

    @property
    def holds(self) -> np.ndarray:
        """(H, W) bool: the texels that hold a contour sample."""
        return self.source >= 0


def surface_extent(
    depth: np.ndarray, mask: np.ndarray | None = None, contour: Contour | None = None
) -> SurfaceExtent:
    """The tightest SurfaceExtent of a relief's valid samples (computed once per relief),
    its contour samples (``Contour``, the mask's when not given) included."""
    h, w = depth.shape
    valid = np.ones_like(depth, bool) if mask is None else mask
    if not valid.any():
        return SurfaceExtent(-0.5, -0.5, -0.5, -0.5, 0.0, 0.0)
    rows, cols = np.nonzero(valid.any(axis=1))[0], np.nonzero(valid.any(axis=0))[0]
    # The padded samples the kernel warps: the border ones carry the edge texels' depth
    # (not a contour sample's), the others their own or their contour's.
    dp = np.where(np.pad(valid, 1, mode="edge"), np.pad(depth, 1, mode="edge"), np.nan)
    if mask is not None:
        contour = contour or Contour.of(mask)
        inner = np.where(contour.holds, contour.apply(depth), np.where(valid, depth, np.nan))
        dp[1:-1, 1:-1] = inner
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN lines: no samples there
        lines = (
            np.nanmin(dp, axis=0),
            np.nanmax(dp, axis=0),
            np.nanmin(dp, axis=1),
            np.nanmax(dp, axis=1),
        )
    # A valid texel's surface reaches half a texel beyond its centre (to the next
    # centre, or the quad's clamped border).
    d = depth[valid]
    return SurfaceExtent(
        max(cols[0] - 1.0, -0.5),
        max(rows[0] - 1.0, -0.5),
        min(cols[-1] + 1.0, w - 0.5),
        min(rows[-1] + 1.0, h - 0.5),
        float(d.min()),
        float(d.max()),
        lines,
    )


WRAPS = ("repeat", "mirror", "clamp")  # how a texture coordinate outside [0, 1] reads
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")


@dataclass(frozen=True)
class Texture:
    """An image a material reads, as stored, top row first.

    ``pixels``: uint8 (H, W, 4), or float32 (H, W, 4). ``srgb``: the values are sRGB-encoded
    colour (a base-colour texture); False: linear data (a normal map, a float image).
    ``wrap``: per axis (s, t), one of WRAPS. ``name`` says where it came from, for messages.
    """

    pixels: np.ndarray
    srgb: bool = True
    wrap: tuple[str, str] = ("repeat", "repeat")
    name: str = ""

    @property
    def size(self) -> tuple[int, int]:
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])


@dataclass
class Material:
    """What a mesh's surface looks like, after glTF 2.0's metallic-roughness material (the
    parts this viewer shades): base colour = factor × texture × vertex colour, in linear
    light; alpha the same product's fourth channel; an optional tangent-space normal map."""

    name: str = "default"
    base_color: np.ndarray = field(default_factory=lambda: np.ones(4))  # linear RGBA factor
    base_texture: Texture | None = None
    normal_texture: Texture | None = None
    normal_scale: float = 1.0  # the normal map's x and y are scaled by this
    alpha_mode: str = "OPAQUE"  # ALPHA_MODES; BLEND is drawn as MASK (docs/objects.md)
    alpha_cutoff: float = 0.5
    double_sided: bool = False  # both sides are surface (also: an open part of the mesh)


@dataclass(frozen=True)
class Part:
    """A run of a mesh's triangles with one material: faces[first : first + count]."""

    first: int
    count: int
    material: int  # index into Mesh.materials


@dataclass
class Mesh:
    vertices: np.ndarray  # float64 (N, 3), world units
    faces: np.ndarray  # int32 (M, 3), grouped by part
    normals: np.ndarray  # float32 (N, 3)
    colors: np.ndarray  # float32 (N, 3) or (N, 4): linear light, multiplies the material
    uv: np.ndarray | None = None  # float32 (N, 2), (0, 0) the texture's top-left corner
    tangents: np.ndarray | None = None  # float32 (N, 4): xyz along +u, w the bitangent's sign
    materials: list[Material] = field(default_factory=lambda: [Material()])
    parts: list[Part] | None = None  # None: every face, with materials[0]
    name: str = "mesh"

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def part_list(self) -> list[Part]:
        return self.parts if self.parts is not None else [Part(0, len(self.faces), 0)]

    def transformed(self, matrix: np.ndarray, offset: np.ndarray) -> Mesh:
        """v → matrix·v + offset; normals by the inverse transpose and tangents by the
        matrix, kept unit; a mirroring matrix reverses the winding and the bitangents."""
        n = self.normals @ np.linalg.inv(matrix)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        mirror = float(np.linalg.det(matrix)) < 0
        tangents = None
        if self.tangents is not None:
            t = self.tangents[:, :3] @ matrix.T
            t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-30)
            w = -self.tangents[:, 3:] if mirror else self.tangents[:, 3:]
            tangents = np.concatenate([t, w], axis=1).astype(np.float32)
        return dataclasses.replace(
            self,
            vertices=self.vertices @ matrix.T + offset,
            faces=self.faces[:, ::-1].copy() if mirror else self.faces,
            normals=n.astype(np.float32),
            tangents=tangents,
        )


@dataclass
class CubeMap:
    faces: np.ndarray  # (6, N, N, 3) float32, linear

    @property
    def size(self) -> int:
        return int(self.faces.shape[1])


@dataclass
class Relief:
    """A relief texture placed in the world (docs/design.md, "Geometry conventions")."""

    color: np.ndarray  # float32 H×W×3, as stored (sRGB-encoded unless color_is_linear)
    depth: np.ndarray  # float32 H×W in [0, 1]
    origin: Vec3
    u_axis: Vec3
    v_axis: Vec3
    depth_axis: Vec3
    normal: np.ndarray | None = None  # float32 H×W×3 tangent-space, 0.5*n+0.5
    normal_bits: int = 32  # 8: the normal map came from an 8-bit image (RGBA8 is exact)
    color_is_linear: bool = False
    color_bits: int = 8
    depth_bits: int = 32  # 8 means the quantised-depth tables are exact
    join_threshold: float = math.inf  # |Δd| beyond which neighbours are not joined
    name: str = "relief"
    mask: np.ndarray | None = None  # H×W bool: False where a texel holds no surface
    # An object's face seen within this angle of edge-on is skipped: it would show its
    # surface through a sliver that the box's other faces see far better (a quad, with
    # no other faces, is never skipped).
    min_view_angle: float = 0.0  # degrees
    # A face of an object's box (its surface is closed, and other faces see it too).
    closed: bool = False
    # Which of its face's layers an object's relief is (1: the first, the outermost surfaces).
    layer: int = 1
    # An object's face that may hold both sides of a surface (an open or double-sided
    # one): which side a sample shows is told by its normal, read in every mode.
    two_sided: bool = False
    # An object's face whose normals are its mesh's own (no normal texture went into the
    # bake): they are geometry, read at full resolution however far (surface.glsl).
    geometry_normals: bool = False
    # An object's face whose colours are the mesh's own (no colour texture went into the
    # bake): a contour pixel reads them at full resolution (sheet_refine.glsl).
    geometry_colors: bool = False
    # An object's face: H×W×4, texels from each texel centre to where its sheet ends along
    # +x, -x, +y, -y (x right, y down), read from the object's other faces
    # (edge_reach.exit_reaches); None on a relief quad.
    edge_reach: np.ndarray | None = None

    @cached_property
    def extent(self) -> SurfaceExtent:
        """Where the surface can be, computed once."""
        return surface_extent(self.depth, self.mask, self.contour)

    @cached_property
    def texel_depth(self) -> float:
        """A texel's width (the smaller side) in depth units: how far its tangent plane may
        tilt across a texel for its sheet to count as flat there (sheet_refine.glsl's
        u_texel_depth; the sheet ends edge_reach.flat_reaches keeps)."""
        h, w = self.depth.shape
        texel = min(np.linalg.norm(self.u_axis) / w, np.linalg.norm(self.v_axis) / h)
        return float(texel / np.linalg.norm(self.depth_axis))

    @cached_property
    def plane_normal(self) -> np.ndarray:
        """u_axis × v_axis (not unit length), computed once: every frame asks for it."""
        return np.cross(self.u_axis, self.v_axis)

    @cached_property
    def plane_frame(self) -> np.ndarray:
        """(u_axis, v_axis, plane_normal) as the columns of a 3×3 matrix, made once: each
        frame solves against it (``prewarp.coefficients``)."""
        return np.column_stack([self.u_axis, self.v_axis, self.plane_normal])

    @cached_property
    def contour(self) -> Contour | None:
        """Where its mask ends the surface (None without a mask), computed once."""
        return None if self.mask is None else Contour.of(self.mask)

    def with_depth_scale(self, scale: float) -> Relief:
        """The relief with its depth_axis scaled (a viewer control). At 0 it is flat, but
        still seen only from its capture side: a vanishing depth keeps the axis'
        direction."""
        if scale == 1.0:
            return self
        # (Its sheets' ends were read from the walls of the unscaled box: dropped.)
        scaled = dataclasses.replace(
            self, depth_axis=self.depth_axis * max(scale, 1e-9), edge_reach=None
        )
        # What the maps alone decide carries over: its contour and extent (in texels and
        # depth units) and the plane's normal. Worked out again, a drag of the depth scale
        # cost every face 10 ms of Contour.of a frame.
        for name in _SCALE_FREE:
            scaled.__dict__[name] = getattr(self, name)  # (worked out once, on this one)
        return scaled

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in texels."""
        return int(self.depth.shape[1]), int(self.depth.shape[0])

    def corners(self) -> np.ndarray:
        """The 8 corners of the relief's slab (capture plane d=0 and d=1), world space
        (read-only: made once, every frame's clip planes ask for them)."""
        return self._corners

    @cached_property
    def _corners(self) -> np.ndarray:
        out = []
        for d in (0.0, 1.0):
            for s, t in ((0, 0), (1, 0), (1, 1), (0, 1)):
                out.append(self.origin + s * self.u_axis + t * self.v_axis + d * self.depth_axis)
        pts = np.array(out)
        pts.flags.writeable = False
        return pts


@dataclass
class CameraSpec:
    eye: Vec3
    target: Vec3
    up: Vec3
    fov: float = 45.0


@dataclass
class Light:
    direction: Vec3  # toward the light, unit length
    color: Vec3 = field(default_factory=lambda: np.ones(3))
    ambient: float = 0.15


# The faces of a box object, in this order; each file set is FACE_color/_depth/_normal.
FACES = ("px", "nx", "py", "ny", "pz", "nz")
MAX_LAYERS = 8  # surfaces per face an object folder may hold (relief bake --layers)


def layer_stem(face: str, layer: int) -> str:
    """The file-name stem of one layer of a face: ``px`` for the first (as before layers
    existed), ``px_layer2`` for the second, and so on."""
    return face if layer == 1 else f"{face}_layer{layer}"


def box_face_axes(center: Vec3, size: Vec3, face: str) -> tuple[Vec3, Vec3, Vec3, Vec3]:
    """(origin, u_axis, v_axis, depth_axis) of one face of an axis-aligned box.

    The capture plane is the box's face; depth runs inward to the opposite face; seen from
    outside, u points right and v up (up = +z for the sides, +y for the top and bottom),
    so u × v is the outward normal and docs/design.md's culling rule shows only faces turned
    toward the eye."""
    c, (sx, sy, sz) = np.asarray(center, float), np.asarray(size, float)
    hx, hy, hz = sx / 2, sy / 2, sz / 2
    ex, ey, ez = np.eye(3)
    table = {
        "px": (c + np.array([hx, -hy, -hz]), ey * sy, ez * sz, -ex * sx),
        "nx": (c + np.array([-hx, hy, -hz]), -ey * sy, ez * sz, ex * sx),
        "py": (c + np.array([hx, hy, -hz]), -ex * sx, ez * sz, -ey * sy),
        "ny": (c + np.array([-hx, -hy, -hz]), ex * sx, ez * sz, ey * sy),
        "pz": (c + np.array([-hx, -hy, hz]), ex * sx, ey * sy, -ez * sz),
        "nz": (c + np.array([hx, -hy, -hz]), -ex * sx, ey * sy, ez * sz),
    }
    o, u, v, d = table[face]
    return np.asarray(o, float), u, v, d


@dataclass
class BoxObject:
    """A box of six relief textures (the paper's Figure 3), each face with its later layers:
    the surfaces behind its first one, masked relief textures of the same face."""

    name: str
    center: Vec3
    size: Vec3
    faces: list[Relief]  # in FACES order: each face's first layer
    layers: list[Relief] = field(default_factory=list)  # layers 2.. of every face that has them
    layer_count: int = 1  # layers per face in the folder (those without surface not loaded)
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))  # box → world, about center
    source_mesh: Path | None = None  # what it was baked from: the `mesh` ground truth
    source_up: str = "z"  # that file's up axis: "y" turns it into Z-up as the bake did
    baked_center: Vec3 | None = None  # where that mesh's box was when baked
    baked_size: Vec3 | None = None


@dataclass
class MeshItem:
    path: Path
    mesh: Mesh
    up: str = "z"  # the file's up axis, turned into Z-up when loaded


@dataclass
class LightMapSpec:
    """``[lightmap]``: how the light map of mode ``lightmap`` is made (paper §4.5)."""

    source: str = "light"  # "light": from [light]; "environment": convolved from it
    size: int = 32  # texels per cube face side
    exponent: float = 32.0  # the specular lobe's Phong exponent
    specular: Vec3 | None = None  # the highlights' colour; None: the light's colour


LIGHTMAP_SOURCES = ("light", "environment")


@dataclass
class Scene:
    reliefs: list[Relief]
    camera: CameraSpec | None = None  # None: frame the scene
    light: Light | None = None  # None: from the upper left of the starting view
    background: Vec3 = field(default_factory=lambda: np.zeros(3))
    path: Path | None = None
    objects: list[BoxObject] = field(default_factory=list)
    meshes: list[MeshItem] = field(default_factory=list)
    environment: CubeMap | None = None  # None: the built-in procedural sky
    environment_name: str = "procedural sky"
    lightmap: LightMapSpec = field(default_factory=LightMapSpec)

    def all_reliefs(self) -> list[Relief]:
        """Every relief texture drawn: the [[relief]] quads, then each object's six faces."""
        return self.reliefs + [f for o in self.objects for f in o.faces + o.layers]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pts = [r.corners() for r in self.all_reliefs()]
        pts += [np.array(m.mesh.bounds()) for m in self.meshes]
        allp = np.concatenate(pts)
        return allp.min(axis=0), allp.max(axis=0)
