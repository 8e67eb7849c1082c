"""``relief bench crowd``: N copies of the bundled objects (the figure and the blob, in turn)
at seeded positions and turns on a floor, flown through on a fixed path: per frame the CPU
side (face views + pre-warp + upload) and the draw of ``offset`` (with and without levels
of detail, and keeping warps within half a pixel) beside the ``mesh`` method on the same
path, and the pixels the objects cover — so that the cost can be read against N and
against the pixels."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numba
import numpy as np

from relief_core.camera import default_light, make_camera
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    render_frame,
)
from relief_core.scene import BoxObject, CameraSpec, Mesh, MeshItem, Relief, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths

COUNTS = (1, 8, 64, 256)
SIZE = (1280, 720)
FRAMES = 8  # along the path
SPACING = 1.6  # floor area per object: SPACING² (the objects are about 0.8 across)
# (label, method, RenderSettings fields)
CHOICES: tuple[tuple[str, str, dict[str, object]], ...] = (
    ("offset", "offset", {}),
    ("offset, no occlusion", "offset", {"occlusion_culling": False}),  # (every group drawn)
    ("offset --lod", "offset", {"lod": True}),
    ("offset reuse", "offset", {"reuse_pixels": 0.5}),  # (warps kept within half a pixel)
    ("mesh", "mesh", {}),
)


@dataclasses.dataclass
class CrowdRow:
    count: int
    choice: str
    threads: int
    cpu_median_ms: float  # face views + pre-warp + upload + occlusion queries, median
    cpu_worst_ms: float
    draw_median_ms: float
    draw_worst_ms: float
    faces: float  # pre-warped and drawn a frame, median
    pixels: float  # covered by the objects a frame, median

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def _placed(relief: Relief, center: np.ndarray, rot: np.ndarray, home: np.ndarray) -> Relief:
    """A relief of a box moved from ``home`` to ``center`` and turned by ``rot`` (its maps
    shared, not copied)."""
    return dataclasses.replace(
        relief,
        origin=center + rot @ (relief.origin - home),
        u_axis=rot @ relief.u_axis,
        v_axis=rot @ relief.v_axis,
        depth_axis=rot @ relief.depth_axis,
    )


def _copy(obj: BoxObject, center: np.ndarray, turn: float) -> BoxObject:
    c, s = math.cos(turn), math.sin(turn)
    spin = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    home = np.asarray(obj.center, float)
    return dataclasses.replace(
        obj,
        center=center,
        rotation=spin @ obj.rotation,
        faces=[_placed(f, center, spin, home) for f in obj.faces],
        layers=[_placed(f, center, spin, home) for f in obj.layers],
    )


def _floor(half: float) -> MeshItem:
    v = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    mesh = Mesh(
        vertices=v,
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
        normals=np.tile(np.float32([0.0, 0.0, 1.0]), (4, 1)),
        colors=np.full((4, 3), 0.35, np.float32),
        name="floor",
    )
    return MeshItem(paths.SCENES["default"], mesh)


def crowd_scene(count: int, seed: int = 0) -> Scene:
    """``count`` objects, the figure and the blob in turn, standing on a square floor at
    seeded positions (jittered cells of a grid) and turns about the vertical."""

    kinds = [load_scene(paths.OBJECTS[k]).objects[0] for k in ("figure", "blob")]
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(count))
    half = 0.5 * side * SPACING
    objects = []
    for k in range(count):
        obj = kinds[k % 2]
        i, j = k % side, k // side
        x, y = (np.array([i, j]) + 0.25 + 0.5 * rng.random(2)) * SPACING - half
        z = 0.5 * float(obj.size[2])  # standing on the floor
        objects.append(_copy(obj, np.array([x, y, z]), float(rng.uniform(0, 2 * math.pi))))
    return Scene(reliefs=[], objects=objects, meshes=[_floor(half + 1.0)])


EYE_LEVEL = 0.45  # m: below the objects' tops (0.8 and 1.05 m), where they hide each other


def flight(count: int, frames: int = FRAMES, eye_level: bool = False) -> list[CameraSpec]:
    """The fixed path: from outside one corner of the crowd, at head height, along its
    diagonal toward the middle, looking ahead and a little down (over the objects). Or,
    ``eye_level``: along the crowd's front edge a metre outside it, at EYE_LEVEL, looking
    level into it (the front rows hide the rows behind; the eye never enters an object,
    which a path through a crowd at this height would)."""
    half = 0.5 * math.ceil(math.sqrt(count)) * SPACING
    if eye_level:
        start = np.array([-half, -half - 1.0, EYE_LEVEL])
        end = np.array([0.0, -half - 1.0, EYE_LEVEL])
        look = np.array([0.3, 1.0, 0.0])
    else:
        start = np.array([-half - 1.5, -half - 1.5, 1.2])
        end = np.array([0.0, 0.0, 1.2]) if count > 1 else np.array([-1.0, -1.0, 1.0])
        look = np.array([1.0, 1.0, -0.45])
    specs = []
    for f in range(frames):
        eye = start + (end - start) * f / max(frames - 1, 1)
        specs.append(CameraSpec(eye, eye + look, np.array([0.0, 0.0, 1.0]), 60.0))
    return specs


def bench_crowd(
    counts: tuple[int, ...] = COUNTS,
    size: tuple[int, int] = SIZE,
    frames: int = FRAMES,
    progress: Callable[[int, int, str], None] | None = None,
    eye_level: bool = False,
) -> tuple[list[CrowdRow], str]:
    """Each count, each choice, flown once to warm (the pre-warpers and meshes are made on
    first use) and once timed."""

    ctx = create_context()
    gl = str(ctx.info["GL_RENDERER"])
    rows: list[CrowdRow] = []
    threads = numba.get_num_threads()
    for step, count in enumerate(counts):
        scene = crowd_scene(count)
        light = default_light(scene)
        renderer = Renderer(ctx)
        renderer.set_scene(scene)
        target = OffscreenTarget(ctx, *size)
        cams = [make_camera(s, *size, scene) for s in flight(count, frames, eye_level)]
        try:
            for label, method, choice in CHOICES:
                settings = RenderSettings(mode="normal", method=method, **choice)
                per = []
                for timed in (False, True):
                    for cam in cams:
                        f = render_frame(renderer, target, cam, light, settings, scene.background)
                        if timed:
                            per.append((f.stats, float(_object_pixels(cam, f.eye_depth).sum())))
                cpu = [s.setup_ms + s.prewarp_ms + s.upload_ms + s.occlusion_ms for s, _ in per]
                draw = [s.draw_ms for s, _ in per]
                rows.append(
                    CrowdRow(
                        count,
                        label,
                        threads,
                        float(np.median(cpu)),
                        float(np.max(cpu)),
                        float(np.median(draw)),
                        float(np.max(draw)),
                        float(np.median([s.faces for s, _ in per])),
                        float(np.median([p for _, p in per])),
                    )
                )
        finally:
            target.release()
            renderer.release()
        if progress is not None:
            progress(step + 1, len(counts), f"{count} objects")
    ctx.release()
    return rows, gl


def _object_pixels(camera, eye_depth: np.ndarray) -> np.ndarray:
    """The pixels that show an object: surface, and not at the floor's depth (the plane z = 0,
    met analytically by each pixel's ray)."""
    dirs, eye = camera.pixel_rays()
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -eye[2] / dirs[..., 2]
        floor = np.where(lam > 0, lam * (dirs @ camera.forward()), np.inf)
        return np.isfinite(eye_depth) & ~(np.abs(eye_depth - floor) <= 1e-3 * floor)


def crowd_table(rows: list[CrowdRow], size: tuple[int, int], gl: str) -> list[str]:
    lines = [
        f"a crowd of relief objects flown through, {size[0]}x{size[1]}, normal mode ({gl}); "
        "per frame over the path: CPU = face views + pre-warp + upload + occlusion queries, "
        "median / worst ms; "
        "draw median / worst ms; faces drawn and the objects' pixels, medians; CPU per "
        "thousand of them",
        f"  {'N':>4} {'method':<20} {'thr':>3} {'CPU ms':>15} {'draw ms':>15} "
        f"{'faces':>6} {'pixels':>8} {'CPU µs/kpx':>10}",
    ]
    for r in rows:
        per_kpx = 1e3 * r.cpu_median_ms / max(r.pixels / 1e3, 1e-9)
        lines.append(
            f"  {r.count:>4} {r.choice:<20} {r.threads:>3} "
            f"{r.cpu_median_ms:>7.1f} /{r.cpu_worst_ms:>7.1f} "
            f"{r.draw_median_ms:>7.1f} /{r.draw_worst_ms:>7.1f} "
            f"{r.faces:>6.0f} {r.pixels:>8.0f} {per_kpx:>10.1f}"
        )
    return lines


def slope(rows: list[CrowdRow], choice: str) -> float:
    """The CPU side's growth with N: the least-squares slope of log(ms) against log(N) (1:
    in proportion to N, 0: independent of it)."""
    pts = [(math.log(r.count), math.log(max(r.cpu_median_ms, 1e-6))) for r in rows
           if r.choice == choice and r.count > 0]  # fmt: skip
    if len(pts) < 2:
        return float("nan")
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])
