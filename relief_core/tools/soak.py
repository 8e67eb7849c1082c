"""``relief soak``: many headless frames with a moving camera through every mode and method,
watching for leaks (resident memory, GL objects) and NaNs."""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import moderngl
import numpy as np

from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.render import (
    MODES,
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    registry,
    render_frame,
)
from relief_core.scene import CameraSpec, Light
from relief_core.scene_file import load_scene

RSS_GROWTH_LIMIT = 0.05  # after warm-up
WARMUP_FRAMES = 800
# Resident memory is read every few frames: the verdict compares the medians of the first
# and last quarters of the readings, which need several each to mean anything: read every
# 25 frames, the suite's soak of 100 compared two single readings (alone it reads +0.1 to
# +0.6 %; once, on a fresh clone beside the suite's other process, +5.8 %).
RSS_EVERY = 5


def resident_mb() -> float:
    """This process's resident set size in MiB (Linux /proc)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def measure_live_memory() -> None:
    """Make resident memory track what is live, not the allocator's high-water mark.

    glibc raises its mmap threshold each time a large block is freed, after which large
    arrays (canvases change size every frame) come from the heap and its fragments stay
    resident: measured, +15–20 % over 1,000 frames that plateaued, not a leak. A fixed
    threshold returns every large array to the system when it is freed.
    """

    name = ctypes.util.find_library("c")
    if name is None:
        return
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(name).mallopt(-3, 128 * 1024)  # M_MMAP_THRESHOLD


def _forget_released(ctx) -> None:
    """context_gc queues released objects too (as InvalidObject, holding nothing) and only
    ctx.gc() would empty the queue — which would also release, and so hide, real leaks.
    Drop just the empty entries, or the queue itself grows by one per released object."""
    queue = ctx.objects
    keep = [o for o in queue if type(o).__name__ != "InvalidObject"]
    queue.clear()
    queue.extend(keep)


def live_gl_objects(ctx) -> dict[str, int]:
    """The context's live GL objects by kind: moderngl objects not yet released, plus any
    dropped without release (with gc_mode "context_gc" moderngl queues those in
    ctx.objects instead of losing them). GL itself has no count, and this driver never
    reuses object names, so names cannot tell either."""

    kinds = {
        "texture": (moderngl.Texture, moderngl.TextureCube, moderngl.Texture3D),
        "buffer": (moderngl.Buffer,),
        "framebuffer": (moderngl.Framebuffer, moderngl.Renderbuffer),
        "vertex array": (moderngl.VertexArray,),
        "program": (moderngl.Program,),
    }
    gc.collect()
    out = {}
    for name, types in kinds.items():
        out[name] = sum(
            1
            for o in gc.get_objects()
            # (by type(o), not isinstance: isinstance asks a weak proxy whose object is gone
            # for its class, which raises ReferenceError; no proxy is a GL object)
            if issubclass(type(o), types)
            and getattr(o, "ctx", None) is ctx
            and type(o.mglo).__name__ != "InvalidObject"
        )
    # (moderngl queues released objects too, as InvalidObject: those hold nothing.)
    out["dropped unreleased"] = sum(1 for o in ctx.objects if type(o).__name__ != "InvalidObject")
    return out


@dataclass
class SoakResult:
    frames: int
    configurations: int
    rss_after_warmup_mb: float  # median over the first quarter of the run
    rss_end_mb: float  # median over the last quarter
    objects_after_warmup: dict[str, int]
    objects_end: dict[str, int]
    nan_frames: int
    problems: list[str] = field(default_factory=list)

    @property
    def growth(self) -> float:
        return self.rss_end_mb / self.rss_after_warmup_mb - 1.0

    def line(self, scene: object) -> str:
        return (
            f"soak {scene}: {self.frames} frames after a warm-up of {self.configurations} "
            f"configurations; resident {self.rss_after_warmup_mb:.0f} → {self.rss_end_mb:.0f} "
            f"MiB ({100 * self.growth:+.1f} %); live GL objects {self.objects_after_warmup} → "
            f"{self.objects_end}; {self.nan_frames} frame(s) with NaN"
        )

    def as_json(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "configurations": self.configurations,
            "rss_after_warmup_mb": self.rss_after_warmup_mb,
            "rss_end_mb": self.rss_end_mb,
            "rss_growth": self.growth,
            "gl_objects_after_warmup": self.objects_after_warmup,
            "gl_objects_end": self.objects_end,
            "nan_frames": self.nan_frames,
            "problems": self.problems,
        }


def _problems(result: SoakResult) -> list[str]:
    """What the soak found wrong: memory that grew, GL objects that leaked, NaN frames."""
    out = []
    if result.growth > RSS_GROWTH_LIMIT:
        out.append(
            f"resident memory grew {100 * result.growth:.1f} % after warm-up (medians of the "
            "first and last quarters: "
            f"{result.rss_after_warmup_mb:.0f} → {result.rss_end_mb:.0f} MiB)"
        )
    if result.objects_end != result.objects_after_warmup:
        out.append(f"GL objects leak: {result.objects_after_warmup} → {result.objects_end}")
    if result.nan_frames:
        out.append(f"{result.nan_frames} frame(s) held NaN")
    return out


def run_soak(
    scene_path: Path,
    frames: int = 10_000,
    size: tuple[int, int] = (160, 120),
    progress: Callable[[int, int], None] | None = None,
    warmup: int = WARMUP_FRAMES,
) -> SoakResult:
    """Orbit the scene's camera, switch mode and method every few frames (all of them),
    swing the light (light maps rebuild) and the depth scale; after one warm-up round of
    every configuration, resident memory may grow at most RSS_GROWTH_LIMIT and the GL
    names must not climb; no frame may hold a NaN in its pre-warped maps or depth.
    ``warmup``: the path's frames before measuring (fewer than WARMUP_FRAMES measure
    memory before its plateau)."""

    measure_live_memory()
    scene = load_scene(scene_path)
    ctx = create_context()
    ctx.gc_mode = "context_gc"  # objects dropped without release are kept count of
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, *size)
    spec = default_camera_spec(scene)
    light0 = default_light(scene)
    configs = [(mode, method) for method in registry.names() for mode in MODES]
    offset = spec.eye - spec.target
    radius, base = float(np.linalg.norm(offset)), math.atan2(offset[1], offset[0])

    def frame_at(i: int, mode: str, method: str):
        """Frame i of the path: the camera orbits, the light swings, the depth breathes."""
        a = base + 0.6 * math.sin(i * 0.013)
        el = math.radians(15.0 + 40.0 * (0.5 + 0.5 * math.sin(i * 0.007)))
        eye = spec.target + radius * np.array(
            [math.cos(el) * math.cos(a), math.cos(el) * math.sin(a), math.sin(el)]
        )
        camera = make_camera(CameraSpec(eye, spec.target, spec.up, spec.fov), *size)
        az = i * 0.02
        light = Light(
            direction=np.array([math.cos(az) * 0.6, math.sin(az) * 0.6, 0.8]),
            color=light0.color,
            ambient=light0.ambient,
        )
        settings = RenderSettings(
            mode=mode, method=method, depth_scale=1.0 + 0.3 * math.sin(i * 0.05)
        )
        return render_frame(renderer, target, camera, light, settings, scene.background)

    per_config = 4

    def run(start: int, count: int, rss: list[float] | None) -> int:
        """Frames start..start+count of the path, cycling the configurations; NaN count."""
        bad_frames = 0
        for i in range(start, start + count):
            if rss is not None and i % RSS_EVERY == 0:
                rss.append(resident_mb())
            if i % 100 == 0:
                _forget_released(ctx)
            mode, method = configs[(i // per_config) % len(configs)]
            frame = frame_at(i, mode, method)
            bad = bool(np.isnan(frame.eye_depth).any())
            for _, _, warped in renderer.last_warps:
                bad = bad or any(not np.isfinite(p).all() for p in warped.planes)
            bad_frames += bad
            done = i - start + 1
            if progress is not None and rss is not None and (done % 50 == 0 or done == count):
                progress(done, count)
        return bad_frames

    # Warm-up: every configuration at spread-out points of the path, so every face that the
    # path ever shows has had its textures and pre-warpers made (they are made on first use);
    # then the path itself for WARMUP_FRAMES, over which resident memory climbs to a plateau
    # (measured: +7 % over the first 750 frames, flat over the next 2,250).
    for mode, method in configs:
        for i in range(0, 1800, 150):
            frame_at(i, mode, method)
    nan_frames = run(0, warmup, None)
    objects0 = live_gl_objects(ctx)
    rss: list[float] = []
    nan_frames += run(warmup, frames, rss)
    rss.append(resident_mb())
    # Resident memory swings ±5 % with the canvases' sizes along the path: compare the
    # medians of the first and last quarters of the samples, not two single readings.
    quarter = max(len(rss) // 4, 1)
    result = SoakResult(
        frames=frames,
        configurations=len(configs),
        rss_after_warmup_mb=float(np.median(rss[:quarter])),
        rss_end_mb=float(np.median(rss[-quarter:])),
        objects_after_warmup=objects0,
        objects_end=live_gl_objects(ctx),
        nan_frames=nan_frames,
    )
    result.problems += _problems(result)
    target.release()
    renderer.release()
    ctx.release()
    return result
