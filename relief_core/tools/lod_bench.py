"""``relief bench lod``: levels of detail (lod.py) measured as the view moves away — each
choice (the depth-reduction rule, the texels a pixel the level keeps, or no levels at all)
on the courtyard and on the bundled objects from 1, 2, 4 and 8 times their starting
distance: its CPU side (pre-warp + upload), its colour against the full-resolution warp
and against the `mesh` truth, its silhouette against the truth, and its flicker on a slow
orbit (sweep.flicker_orbit). And a big relief (``bench_big``): a 2048² height field seen
obliquely, at full resolution and from coarser levels, beside its 1024² and 256² resamples,
against its own 2048² mesh."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.metrics import compare
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    render_frame,
)
from relief_core.scene import CameraSpec, Light, Relief, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.bench import BENCH_EYE, synthetic_face
from relief_core.tools.sweep import flicker_orbit, orbit_flicker, resized_relief

DISTANCES = (1.0, 2.0, 4.0, 8.0)
SIZE = (1280, 720)
# (label, RenderSettings fields): the choices measured; the first is the reference.
CHOICES: tuple[tuple[str, dict[str, object]], ...] = (
    ("full resolution", {"lod": False}),
    ("sheet, 1 texel a pixel", {"lod": True, "lod_rule": "sheet", "lod_texels_per_pixel": 1.0}),
    ("sheet, 2", {"lod": True, "lod_rule": "sheet", "lod_texels_per_pixel": 2.0}),
    ("sheet, 4", {"lod": True, "lod_rule": "sheet", "lod_texels_per_pixel": 4.0}),
    ("any, 1", {"lod": True, "lod_rule": "any", "lod_texels_per_pixel": 1.0}),
    ("any, 4", {"lod": True, "lod_rule": "any", "lod_texels_per_pixel": 4.0}),
)
SCENES = {
    "courtyard": paths.SCENES["courtyard"],
    "figure": paths.OBJECTS["figure"],
    "blob": paths.OBJECTS["blob"],
}


@dataclasses.dataclass
class LodRow:
    scene: str
    distance: float
    choice: str
    cpu_ms: float  # median pre-warp + upload
    canvas_texels: int
    psnr_full: float  # colour against the full-resolution warp, dB (union of coverage)
    psnr_mesh: float  # against the mesh truth
    silhouette_mesh: float  # symmetric difference over union, against the truth
    flicker: float  # mean change of a pixel from frame to frame on the orbit, of 255

    def as_json(self) -> dict[str, object]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(self).items()}  # fmt: skip


class _View:
    """One scene drawn by every choice from one camera."""

    def __init__(self, ctx, scene, size: tuple[int, int]) -> None:

        self.ctx, self.scene = ctx, scene
        self.renderer = Renderer(ctx)
        self.renderer.set_scene(scene)
        self.target = OffscreenTarget(ctx, *size)
        self.light = default_light(scene)

    def frame(self, camera, choice: dict[str, object], method: str = "offset"):

        s = RenderSettings(mode="color", method=method, **choice)
        return render_frame(
            self.renderer, self.target, camera, self.light, s, self.scene.background
        )

    def flicker(self, cameras, choice: dict[str, object]) -> float:
        """The flicker of ``offset`` with ``choice`` on the orbit (sweep.orbit_flicker)."""

        target = OffscreenTarget(self.ctx, cameras[0].width, cameras[0].height)
        settings = RenderSettings(mode="color", method="offset", **choice)
        try:
            return orbit_flicker(
                self.renderer, target, cameras, self.light, settings, self.scene.background
            )
        finally:
            target.release()

    def release(self) -> None:
        self.target.release()
        self.renderer.release()


def bench_lod(
    runs: int = 3,
    size: tuple[int, int] = SIZE,
    frames: int = 12,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[list[LodRow], str]:

    ctx = create_context()
    gl = str(ctx.info["GL_RENDERER"])
    rows: list[LodRow] = []
    steps = len(SCENES) * len(DISTANCES)
    for name, path in SCENES.items():
        scene = load_scene(path)
        view = _View(ctx, scene, size)
        home = default_camera_spec(scene)
        for distance in DISTANCES:
            spec = CameraSpec(
                home.target + (home.eye - home.target) * distance, home.target, home.up, home.fov
            )
            camera = make_camera(spec, *size)
            orbit = flicker_orbit(scene, frames, (size[0] // 2, size[1] // 2), spec, 1.0)
            truth = view.frame(camera, {}, "mesh")
            full = None
            for label, choice in CHOICES:
                view.frame(camera, choice)  # warm: the level's pre-warper is made on first use
                times, f = [], None
                for _ in range(runs):
                    f = view.frame(camera, choice)
                    times.append(f.stats.prewarp_ms + f.stats.upload_ms)
                assert f is not None
                full = full or f
                against_full = compare(f.color, f.eye_depth, full.color, full.eye_depth)
                against_mesh = compare(f.color, f.eye_depth, truth.color, truth.eye_depth)
                rows.append(
                    LodRow(
                        scene=name,
                        distance=distance,
                        choice=label,
                        cpu_ms=float(np.median(times)),
                        canvas_texels=int(f.stats.canvas_texels),
                        psnr_full=against_full.psnr,
                        psnr_mesh=against_mesh.psnr,
                        silhouette_mesh=against_mesh.silhouette,
                        flicker=view.flicker(orbit, choice),
                    )
                )
            if progress is not None:
                progress(len(rows) // len(CHOICES), steps, f"{name} ×{distance:g}")
        view.release()
    ctx.release()
    return rows, gl


def lod_table(rows: list[LodRow], size: tuple[int, int], gl: str) -> list[str]:
    w, h = size
    lines = [
        f"levels of detail, {w}x{h} ({gl}); CPU = pre-warp + upload (median); PSNR in dB "
        "against the full-resolution warp and the mesh; silhouette against the mesh; flicker "
        "of a pixel on a slow orbit (of 255)",
        f"  {'scene':<10}{'×':>3} {'choice':<24}{'CPU ms':>8}{'texels':>9}{'vs full':>8}"
        f"{'vs mesh':>8}{'silh. %':>8}{'flicker':>8}",
    ]
    for r in rows:
        lines.append(
            f"  {r.scene:<10}{r.distance:>3g} {r.choice:<24}{r.cpu_ms:8.2f}{r.canvas_texels:9d}"
            f"{r.psnr_full:8.1f}{r.psnr_mesh:8.1f}{100 * r.silhouette_mesh:8.2f}{r.flicker:8.2f}"
        )
    return lines


# The big relief: its side, the resamples beside it, and the densities its --lod is run at.
BIG = 2048
BIG_RESAMPLES = (256, 1024)
BIG_DENSITIES = (4.0, 1.0, 0.5, 0.25)
# Seen obliquely from 1.3× the pre-warp benchmark's eye: about 120 k pixels of 1280×720.
BIG_EYE = BENCH_EYE * 1.3


@dataclasses.dataclass
class BigRow:
    relief: str  # its side, and the --lod density asked for
    cpu_ms: float  # median pre-warp + upload
    canvas_texels: int
    psnr_mesh: float  # colour against the relief's own mesh, dB (union of coverage)
    silhouette_mesh: float

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def big_relief(n: int = BIG) -> Relief:
    """The pre-warp benchmark's bumpy face at n², with a colour texture of stripes finer
    than a 256² texel (what a coarse level's offset map still reads at full resolution)."""
    y, x = np.mgrid[0:n, 0:n] / n
    color = np.stack(
        [
            0.5 + 0.5 * np.sin(x * 40.0) * np.cos(y * 31.0),
            0.5 + 0.4 * np.sin(y * 57.0 + x * 13.0),
            0.5 + 0.3 * np.cos(x * 90.0),
        ],
        axis=-1,
    )
    return dataclasses.replace(synthetic_face(n), color=np.clip(color, 0, 1).astype(np.float32))


def bench_big(
    runs: int = 3,
    size: tuple[int, int] = SIZE,
    side: int = BIG,
    resamples: tuple[int, ...] = BIG_RESAMPLES,
) -> tuple[list[BigRow], str]:
    """The big relief at full resolution and with --lod at each of BIG_DENSITIES, and its
    resamples (its images resized, as a user would: sweep.resized_relief), each against
    its own mesh (``side``²): the CPU side (median of ``runs`` frames after a first), the canvas
    texels, the colour and the silhouette."""
    ctx = create_context()
    gl = str(ctx.info["GL_RENDERER"])
    target = OffscreenTarget(ctx, *size)
    camera = make_camera(CameraSpec(BIG_EYE, np.zeros(3), np.array([0.0, 0.0, 1.0]), 45.0), *size)
    light = Light(direction=np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]))
    big = big_relief(side)

    def frames(relief: Relief, method: str, **choice: object) -> tuple[object, float]:
        renderer = Renderer(ctx)
        renderer.set_scene(Scene(reliefs=[relief]))
        settings = RenderSettings(mode="color", method=method, **choice)
        try:
            f = render_frame(renderer, target, camera, light, settings, np.zeros(3))
            times = []
            for _ in range(runs if method != "mesh" else 0):
                f = render_frame(renderer, target, camera, light, settings, np.zeros(3))
                times.append(f.stats.prewarp_ms + f.stats.upload_ms)
            return f, float(np.median(times)) if times else 0.0
        finally:
            renderer.release()

    truth, _ = frames(big, "mesh")
    choices: list[tuple[str, Relief, dict[str, object]]] = [
        (f"{n}²", resized_relief(big, n), {}) for n in resamples
    ]
    choices.append((f"{side}²", big, {}))
    choices += [
        (f"{side}², --lod {d:g}", big, {"lod": True, "lod_texels_per_pixel": d})
        for d in BIG_DENSITIES
    ]
    rows = []
    for label, relief, choice in choices:
        f, ms = frames(relief, "offset", **choice)
        against = compare(f.color, f.eye_depth, truth.color, truth.eye_depth)
        rows.append(BigRow(label, ms, int(f.stats.canvas_texels), against.psnr, against.silhouette))
    target.release()
    ctx.release()
    return rows, gl


def big_table(rows: list[BigRow], size: tuple[int, int], gl: str, side: int = BIG) -> list[str]:
    w, h = size
    lines = [
        f"a {side}² height field seen obliquely, {w}x{h} ({gl}): CPU = pre-warp + upload "
        f"(median); colour PSNR and silhouette against its {side}² mesh",
        f"  {'relief':<20}{'CPU ms':>8}{'texels':>10}{'vs mesh':>8}{'silh. %':>8}",
    ]
    for r in rows:
        lines.append(
            f"  {r.relief:<20}{r.cpu_ms:8.2f}{r.canvas_texels:10d}{r.psnr_mesh:8.1f}"
            f"{100 * r.silhouette_mesh:8.2f}"
        )
    return lines
