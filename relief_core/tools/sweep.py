"""Speed against error: the benchmark sweep behind ``relief bench``.

Every configuration — a method, a shading mode, a texture size and its settings — renders
the same fixed camera path through a bundled scene; its median frame time (with the
CPU pre-warp, upload and GPU parts) is reported beside its error against the polygon
ground truth of the same textures (method ``mesh``), pooled over the path's views.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import math
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio

from relief_core.camera import Camera, default_light, make_camera
from relief_core.imageio import write_text
from relief_core.metrics import compare
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    registry,
)
from relief_core.render.offscreen import render_frame
from relief_core.scene import CameraSpec, Relief, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths

COURTYARD = paths.SCENES["courtyard"]
# The scenes the sweep walks through: the courtyard's two reliefs are resampled to every
# size; the default scene's objects are measured at their baked 256².
SCENES = {k: paths.SCENES[k] for k in ("courtyard", "default")}
SIZES = (64, 128, 256, 512, 1024)


@dataclass(frozen=True)
class Config:
    method: str
    mode: str
    size: int
    settings: tuple[tuple[str, Any], ...] = ()  # RenderSettings fields beyond the defaults
    scene: str = "courtyard"  # a SCENES key

    def settings_dict(self) -> dict[str, Any]:
        return dict(self.settings)

    def label(self) -> str:
        extra = ", ".join(f"{k}={v}" for k, v in self.settings)
        where = "" if self.scene == "courtyard" else f" [{self.scene}]"
        return f"{self.method} {self.mode} {self.size}²{where}" + (f" ({extra})" if extra else "")


@dataclass
class SweepRow:
    method: str
    mode: str
    size: int
    settings: dict[str, Any]
    ms: float  # median frame: pre-warp + upload + draw, GPU finished
    prewarp_ms: float
    upload_ms: float
    gpu_ms: float  # timer query where the driver has a real one, else the finish-timed draw
    psnr: float
    depth_rmse: float
    silhouette: float
    scene: str = "courtyard"
    triangles: int | None = None  # the mesh row's: the polygon alternative's size

    def as_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in out.items()
        }


@dataclass
class SweepPlan:
    configs: list[Config]
    views: int  # camera positions along the path
    image: tuple[int, int]
    runs: int  # timed frames per view (after one warm-up)


def plan(quick: bool) -> SweepPlan:
    """The full sweep (a few minutes here) or ``--quick`` (under a minute): every method
    the registry puts in the sweep, and its truth."""
    methods, truth = registry.names(sweep=True), registry.truth()
    configs: list[Config] = []
    if quick:
        for size in (64, 256):
            configs += [Config(m, "color", size) for m in methods]
        configs += [
            Config(truth, "color", 256),
            Config("offset", "color", 256, (("offset_refine", 0),)),
            Config("offset", "color", 256, (("offset_storage", "u8"),)),
            Config("offset", "color", 256, (("depth_tables", True),)),
            Config("relief-mapping", "color", 256, (("march_steps", 8),)),
            Config("offset-gpu", "color", 256),
            Config("offset", "color", 256, (("view_limited", False),)),
        ]
        return SweepPlan(configs, views=2, image=(192, 192), runs=2)
    for size in SIZES:
        for mode in ("color", "normal", "reflection"):
            configs += [Config(m, mode, size) for m in methods]
        for storage in ("f16", "u16", "u8"):
            configs.append(Config("offset", "color", size, (("offset_storage", storage),)))
        configs.append(Config("offset-gpu", "color", size))  # the pre-warp on the GPU
        configs.append(Config("offset", "color", size, (("adaptive_grid", True),)))
        configs.append(Config("offset", "color", size, (("view_limited", False),)))
        configs.append(Config(truth, "color", size))  # the polygon alternative itself
    # The refinement's steps (the default is 4; 0 is the paper's method exactly), and the
    # error without filtered reads (the truth filters too: the error is resampling alone).
    for steps in (0, 2, 8, 16):
        configs.append(Config("offset", "color", 256, (("offset_refine", steps),)))
    configs.append(Config("offset-gpu", "color", 256, (("offset_refine", 0),)))
    for m in methods:
        configs.append(Config(m, "color", 256, (("mipmaps", False),)))
    configs.append(Config("offset", "color", 256, (("depth_tables", True),)))
    for thr in (0.02, 0.1):
        configs.append(Config("offset", "color", 256, (("join_threshold", thr),)))
    for peer in registry.with_control("march_steps"):
        for steps in (8, 16, 64):
            configs.append(Config(peer, "color", 256, (("march_steps", steps),)))
    for mode in ("color", "normal"):  # relief objects on a polygon floor
        configs += [Config(m, mode, 256, scene="default") for m in methods]
    return SweepPlan(configs, views=6, image=(384, 384), runs=3)


def camera_path(scene: Scene, views: int, image: tuple[int, int]) -> list[Camera]:
    """Fixed views around the scene's starting camera: an orbit from low and grazing to
    high, every one of them seeing the reliefs from their capture side."""
    spec = scene.camera
    assert spec is not None
    target = spec.target
    offset = spec.eye - target
    radius = float(np.linalg.norm(offset))
    base = math.atan2(offset[1], offset[0])
    cams = []
    for i in range(views):
        f = i / max(views - 1, 1)
        azimuth = base + math.radians(-35.0 + 70.0 * f)
        elevation = math.radians(12.0 + 50.0 * ((i * 0.618) % 1.0))
        eye = target + radius * np.array(
            [
                math.cos(elevation) * math.cos(azimuth),
                math.cos(elevation) * math.sin(azimuth),
                math.sin(elevation),
            ]
        )
        cams.append(make_camera(CameraSpec(eye, target, spec.up, spec.fov), *image))
    return cams


def resized_relief(relief: Relief, n: int) -> Relief:
    """The relief with n² textures (box-filtered depth: no ringing outside [0, 1])."""

    def resize(px: np.ndarray, filt: str) -> np.ndarray:
        src = oiio.ImageBuf(np.ascontiguousarray(px, np.float32))
        dst = oiio.ImageBufAlgo.resize(
            src, filtername=filt, roi=oiio.ROI(0, n, 0, n, 0, 1, 0, px.shape[2])
        )
        return np.asarray(dst.get_pixels(oiio.FLOAT), np.float32).reshape(n, n, px.shape[2])

    color = np.clip(resize(relief.color, "lanczos3"), 0.0, 1.0)
    depth = np.clip(resize(relief.depth[:, :, None], "box")[:, :, 0], 0.0, 1.0)
    return dataclasses.replace(relief, color=color, depth=depth, normal=None, mask=None)


def scene_at(scene: Scene, n: int) -> Scene:
    """The scene with its [[relief]] quads at n² (objects keep their baked faces)."""
    return dataclasses.replace(
        scene, reliefs=[r if r.size == (n, n) else resized_relief(r, n) for r in scene.reliefs]
    )


@dataclass
class _Frames:
    colors: list[np.ndarray] = field(default_factory=list)
    depths: list[np.ndarray] = field(default_factory=list)

    def pooled(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.colors, axis=1), np.concatenate(self.depths, axis=1)


def run_sweep(
    sweep_plan: SweepPlan,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[list[SweepRow], dict[str, str]]:
    """Run every configuration; returns the rows and the machine (cpu, gl_renderer,
    gl_version)."""

    ctx = create_context()
    machine = machine_info(ctx)
    target = OffscreenTarget(ctx, *sweep_plan.image)
    rows: list[SweepRow] = []
    groups: dict[tuple[str, int], list[Config]] = {}
    for c in sweep_plan.configs:
        groups.setdefault((c.scene, c.size), []).append(c)
    done = 0
    for (scene_name, size), configs in groups.items():
        base = load_scene(SCENES[scene_name])
        cams = camera_path(base, sweep_plan.views, sweep_plan.image)
        light = default_light(base)
        renderer = Renderer(ctx)
        renderer.set_scene(scene_at(base, size))
        truths: dict[tuple[str, bool], _Frames] = {}
        for cfg in configs:
            mipmaps = bool(cfg.settings_dict().get("mipmaps", True))
            if (cfg.mode, mipmaps) not in truths:
                # The truth reads its texture as the configuration does: filtered or not.
                truth = truths[(cfg.mode, mipmaps)] = _Frames()
                for cam in cams:
                    f = render_frame(
                        renderer,
                        target,
                        cam,
                        light,
                        RenderSettings(mode=cfg.mode, method="mesh", mipmaps=mipmaps),
                        base.background,
                    )
                    truth.colors.append(f.color)
                    truth.depths.append(f.eye_depth)
            settings = RenderSettings(mode=cfg.mode, method=cfg.method, **cfg.settings_dict())
            frames, stats = _Frames(), []
            for cam in cams:
                render_frame(
                    renderer, target, cam, light, settings, base.background, want_depth=False
                )
                for _ in range(sweep_plan.runs):
                    target.begin(base.background)
                    t0 = time.perf_counter()
                    s = renderer.render(cam, light, settings)
                    stats.append(((time.perf_counter() - t0) * 1e3, s))
                frames.colors.append(target.read_color())
                frames.depths.append(target.read_eye_depth())
            result = compare(*frames.pooled(), *truths[(cfg.mode, mipmaps)].pooled())

            def med(values: list[float]) -> float:
                return float(np.median(values))

            rows.append(
                SweepRow(
                    method=cfg.method,
                    mode=cfg.mode,
                    size=size,
                    settings=cfg.settings_dict(),
                    ms=med([t for t, _ in stats]),
                    prewarp_ms=med([s.prewarp_ms for _, s in stats]),
                    upload_ms=med([s.upload_ms for _, s in stats]),
                    gpu_ms=med([s.draw_ms if s.gpu_ms is None else s.gpu_ms for _, s in stats]),
                    psnr=result.psnr,
                    depth_rmse=result.depth_rmse,
                    silhouette=result.silhouette,
                    scene=scene_name,
                    triangles=renderer.truth_triangles() if cfg.method == "mesh" else None,
                )
            )
            done += 1
            if progress is not None:
                progress(done, len(sweep_plan.configs), cfg.label())
        renderer.release()
    target.release()
    ctx.release()
    return rows, machine


def machine_info(ctx: Any) -> dict[str, str]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass

    return {
        "cpu": f"{cpu} ({os.cpu_count()} cores)",
        "gl_renderer": str(ctx.info["GL_RENDERER"]),
        "gl_version": str(ctx.info["GL_VERSION"]),
    }


CSV_FIELDS = (
    "scene",
    "method",
    "mode",
    "size",
    "settings",
    "ms",
    "prewarp_ms",
    "upload_ms",
    "gpu_ms",
    "psnr",
    "depth_rmse",
    "silhouette",
    "triangles",
)


def write_csv(path: Path, rows: list[SweepRow]) -> None:

    def settings_text(s: dict[str, Any]) -> str:
        return ";".join(f"{k}={v}" for k, v in s.items())

    lines: list[list[str]] = [list(CSV_FIELDS)]
    for r in rows:
        d = r.as_json()
        d["settings"] = settings_text(r.settings)
        lines.append(["" if d[k] is None else str(d[k]) for k in CSV_FIELDS])
    buf = io.StringIO()
    csv.writer(buf).writerows(lines)
    write_text(path, buf.getvalue())


# --- temporal flicker ------------------------------------------------------------------------


@dataclass
class FlickerRow:
    method: str
    mipmaps: bool
    flicker: float  # mean |Δ| of a pixel's colour from one frame to the next, of 255
    frames: int

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


ORBIT_DEGREES_A_FRAME = 0.25  # flicker_orbit's pace: a slow pan


def flicker_orbit(
    scene: Scene,
    frames: int,
    image: tuple[int, int],
    spec: CameraSpec | None = None,
    pull: float = 3.0,
) -> list[Camera]:
    """A slow orbit of a distant view: the scene's camera (or ``spec``) pulled back ``pull``
    times as far (its reliefs minified several times), turning a quarter of a degree a
    frame."""
    spec = spec or scene.camera
    assert spec is not None
    offset = (spec.eye - spec.target) * pull
    cams = []
    for k in range(frames):
        a = math.radians(ORBIT_DEGREES_A_FRAME * k)
        rot = np.array(
            [[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]]
        )
        eye = spec.target + rot @ offset
        cams.append(make_camera(CameraSpec(eye, spec.target, spec.up, spec.fov), *image))
    return cams


def orbit_flicker(renderer, target, cameras, light, settings, background) -> float:
    """``frames_flicker`` of the frames ``cameras`` render."""
    return frames_flicker(
        [render_frame(renderer, target, cam, light, settings, background) for cam in cameras]
    )


def frames_flicker(frames: list) -> float:
    """The mean absolute change of a pixel's colour from one frame to the next, where both
    frames have surface (0 where no two frames share any)."""
    changes = []
    for a, b in itertools.pairwise(frames):
        both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
        if both.any():
            diff = np.abs(b.color.astype(np.float64) - a.color.astype(np.float64))
            changes.append(float(diff[both].mean()))
    return float(np.mean(changes)) if changes else 0.0


def run_flicker(
    frames: int = 24,
    image: tuple[int, int] = (256, 256),
    methods: tuple[str, ...] | None = None,
) -> list[FlickerRow]:
    """Shimmer of a distant relief as the camera moves slowly: the mean absolute change of a
    pixel's colour from frame to frame (where both frames have surface), per method, with
    mip-maps and without. The mesh's own figure is what a textured polygon does.
    ``methods`` None: the sweep's and the truth."""

    if methods is None:
        methods = (*registry.names(sweep=True), registry.truth())
    ctx = create_context()
    scene = load_scene(COURTYARD)
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, *image)
    light = default_light(scene)
    cams = flicker_orbit(scene, frames, image)
    rows = []
    try:
        for method in methods:
            for mipmaps in (True, False):
                settings = RenderSettings(mode="color", method=method, mipmaps=mipmaps)
                change = orbit_flicker(renderer, target, cams, light, settings, scene.background)
                rows.append(FlickerRow(method, mipmaps, change, frames))
    finally:
        target.release()
        renderer.release()
        ctx.release()
    return rows


# --- the tables the command line prints ------------------------------------------------------


def sweep_table(rows: list[SweepRow], views: int, machine: dict[str, str]) -> list[str]:
    lines = [
        f"sweep: {len(rows)} configurations, {views} views each, {machine['cpu']}, "
        f"{machine['gl_renderer']}",
        f"  {'method':<15}{'mode':<11}{'size':>5}  {'ms':>7} {'pre-warp':>8} {'upload':>6} "
        f"{'gpu':>6} {'PSNR':>6} {'depth':>8} {'silh.':>6}  settings",
    ]
    for r in rows:
        extra = ", ".join(f"{k}={v}" for k, v in r.settings.items())
        lines.append(
            f"  {r.method:<15}{r.mode:<11}{r.size:>5}  {r.ms:7.2f} {r.prewarp_ms:8.2f} "
            f"{r.upload_ms:6.2f} {r.gpu_ms:6.2f} {r.psnr:6.1f} {r.depth_rmse:8.5f} "
            f"{100 * r.silhouette:5.2f}%  {extra}{'' if r.scene == 'courtyard' else r.scene}"
            + (f"{r.triangles} triangles" if r.triangles else "")
        )
    return lines


def flicker_table(rows: list[FlickerRow]) -> list[str]:
    lines = [
        f"flicker on a slow orbit of the distant courtyard ({rows[0].frames} frames): mean "
        "|change| of a pixel's colour frame to frame, of 255",
        f"  {'method':<16}{'mip-maps':>9}{'none':>7}",
    ]
    for method in dict.fromkeys(r.method for r in rows):
        on, off = (
            next(r.flicker for r in rows if r.method == method and r.mipmaps == m)
            for m in (True, False)
        )
        lines.append(f"  {method:<16}{on:9.2f}{off:7.2f}")
    return lines
