"""The paper's claim that a relief object's rendering time does not depend on its model's
size, measured (``relief bench triangles``): the checker body (tools/textured.py) made at
10 k, 100 k, 1 M and 4 M triangles — the same analytic surface sampled finer, the same
1024² texture — written as GLB, each baked with the defaults and drawn by ``offset`` and by
``mesh`` at 1280×720, each against the largest mesh.

The bake runs in a process of its own, so that its peak memory is its own.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from relief_core.camera import default_light, make_camera
from relief_core.model_scene import bake_box_of, framing_camera
from relief_core.models import Y_UP_TO_Z_UP
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    registry,
    render_frame,
)
from relief_core.scene_file import load_scene
from relief_core.tools.textured import _lathe, checks, vase_profile

COUNTS = (10_000, 100_000, 1_000_000, 4_000_000)
SIZE = (1280, 720)


def body_glb(folder: Path, triangles: int) -> Path:
    """The checker body with about ``triangles`` triangles, as a Y-up GLB."""

    sections = max(8, round(math.sqrt(triangles)))
    verts, faces, uv = _lathe(vase_profile(max(2, round(triangles / (2 * sections)) - 1)), sections)
    mesh = trimesh.Trimesh(verts @ Y_UP_TO_Z_UP, faces, process=False)  # Z-up → Y-up
    texture = Image.fromarray(np.round(checks(1024, 64) * 255).astype(np.uint8))
    uv_gl = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])  # trimesh's v runs up
    mesh.visual = trimesh.visual.TextureVisuals(
        uv=uv_gl, material=trimesh.visual.material.PBRMaterial(baseColorTexture=texture)
    )
    path = folder / f"body-{len(faces)}.glb"
    path.write_bytes(mesh.export(file_type="glb"))
    return path


@dataclasses.dataclass
class SizeRow:
    triangles: int
    bake_s: float
    bake_mib: float  # the baking process's peak resident memory
    layers: int
    offset_ms: float  # median frame: CPU pre-warp + upload + draw
    mesh_ms: float
    offset_psnr: float  # colour PSNR against the largest mesh, over both coverages
    mesh_psnr: float
    offset_depth_rmse: float  # eye depth, where both have surface (world units)
    mesh_depth_rmse: float

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


_BAKE = """
import json, resource, sys, time
from pathlib import Path
from relief_core.bake import bake
t0 = time.perf_counter()
toml = bake(Path(sys.argv[1]), Path(sys.argv[2]))
s = time.perf_counter() - t0
print(json.dumps({"s": s, "kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def bake_measured(model: Path, out: Path) -> tuple[float, float]:
    """(seconds, peak MiB) of baking ``model`` with the defaults, in a process of its own."""
    r = subprocess.run(
        [sys.executable, "-c", _BAKE, str(model), str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    got = json.loads(r.stdout.strip().splitlines()[-1])
    return float(got["s"]), float(got["kib"]) / 1024.0


def bench_triangles(
    folder: Path,
    counts: tuple[int, ...] = COUNTS,
    size: tuple[int, int] = SIZE,
    runs: int = 5,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[list[SizeRow], str]:
    """Every size's bake (time, memory) and frames (time, error against the largest mesh)."""

    steps = 2 * len(counts)
    baked = []
    for k, n in enumerate(counts):
        if progress is not None:
            progress(k, steps, f"baking {n} triangles")
        model = body_glb(folder, n)
        out = folder / f"{model.stem}-baked"
        seconds, mib = bake_measured(model, out)
        baked.append((model, out, seconds, mib))
    ctx = create_context()
    gl = str(ctx.info["GL_RENDERER"])
    frames = {}
    camera = None
    for k, (model, out, _, _) in enumerate(baked):
        if progress is not None:
            progress(len(counts) + k, steps, f"drawing {model.stem}")
        scene = load_scene(out / "object.toml")
        camera = camera or make_camera(framing_camera(*bake_box_of(out)), *size)
        renderer = Renderer(ctx)
        renderer.set_scene(scene)
        target = OffscreenTarget(ctx, *size)
        light = default_light(scene)
        for method in (registry.default(), registry.truth()):
            settings = RenderSettings(mode="color", method=method)
            render_frame(renderer, target, camera, light, settings, scene.background)  # warm
            times, frame = [], None
            for _ in range(runs):
                t0 = time.perf_counter()
                frame = render_frame(renderer, target, camera, light, settings, scene.background)
                times.append((time.perf_counter() - t0) * 1e3)
            frames[model, method] = (float(np.median(times)), frame)
        target.release()
        renderer.release()
    ctx.release()
    relief, truth = registry.default(), registry.truth()
    largest = frames[baked[-1][0], truth][1]
    rows = []
    for model, out, seconds, mib in baked:
        figures = {}
        for method in (relief, truth):
            ms, frame = frames[model, method]
            figures[method] = (ms, *_against(frame, largest))
        layers = load_scene(out / "object.toml").objects[0].layer_count
        rows.append(
            SizeRow(
                triangles=int(model.stem.split("-")[1]),
                bake_s=seconds,
                bake_mib=mib,
                layers=layers,
                offset_ms=figures[relief][0],
                mesh_ms=figures[truth][0],
                offset_psnr=figures[relief][1],
                mesh_psnr=figures[truth][1],
                offset_depth_rmse=figures[relief][2],
                mesh_depth_rmse=figures[truth][2],
            )
        )
    return rows, gl


def _against(frame, truth) -> tuple[float, float]:
    """(colour PSNR over the union of coverage, depth RMSE where both have surface)."""
    a, b = np.isfinite(frame.eye_depth), np.isfinite(truth.eye_depth)
    union, both = a | b, a & b
    mse = float(np.mean((frame.color[union].astype(float) - truth.color[union]) ** 2))
    depth = frame.eye_depth[both] - truth.eye_depth[both]
    psnr = math.inf if mse == 0 else 10 * math.log10(255.0**2 / mse)
    return psnr, float(np.sqrt(np.mean(depth**2))) if depth.size else math.nan


def triangles_table(rows: list[SizeRow], size: tuple[int, int], gl: str) -> list[str]:
    w, h = size
    lines = [
        f"The checker body at each size, baked with the defaults ({gl}); frames {w}x{h}, "
        "medians; error against the largest mesh",
        f"  {'triangles':>10} {'bake s':>7} {'bake MiB':>9} {'layers':>6} "
        f"{'offset ms':>10} {'mesh ms':>8} {'offset dB':>10} {'mesh dB':>8} "
        f"{'offset depth':>13} {'mesh depth':>11}",
    ]
    for r in rows:
        lines.append(
            f"  {r.triangles:>10} {r.bake_s:7.1f} {r.bake_mib:9.0f} {r.layers:6d} "
            f"{r.offset_ms:10.1f} {r.mesh_ms:8.1f} {r.offset_psnr:10.1f} {r.mesh_psnr:8.1f} "
            f"{r.offset_depth_rmse:13.5f} {r.mesh_depth_rmse:11.5f}"
        )
    return lines
