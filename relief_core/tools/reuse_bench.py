"""``relief bench reuse``: keeping pre-warps across frames (warp_reuse) on slow orbits — the
courtyard seen from afar, and the bundled scene from 1, 2 and 4 times its starting
distance — for each tolerance (none: every frame re-warps; 0: only an unmoved eye keeps):
the CPU side a frame (face views + pre-warp + upload), the share of faces kept, the
flicker (the mean change of a pixel from one frame to the next) and the colour PSNR
against the `mesh` truth, beside the mesh's own flicker on the same orbit."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from relief_core.camera import default_camera_spec, default_light
from relief_core.metrics import compare
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    render_frame,
)
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.sweep import ORBIT_DEGREES_A_FRAME, flicker_orbit, frames_flicker

# (label, RenderSettings.reuse_pixels: pixels a kept warp may be off)
TOLERANCES: tuple[tuple[str, float | None], ...] = (
    ("none", None),
    ("0", 0.0),
    ("0.25", 0.25),
    ("0.5", 0.5),
    ("1", 1.0),
)
SIZE = (640, 360)
FRAMES = 24
# (label, scene file, distance from its camera's target in units of its own)
PATHS: tuple[tuple[str, str, float], ...] = (
    ("courtyard ×3", "courtyard", 3.0),
    ("default ×1", "default", 1.0),
    ("default ×2", "default", 2.0),
    ("default ×4", "default", 4.0),
)


@dataclasses.dataclass
class ReuseRow:
    path: str
    tolerance: str
    cpu_ms: float  # views + pre-warp + upload, median over the orbit's frames after the first
    kept: float  # share of the faces drawn that kept their warp, over those frames
    flicker: float  # mean |change| of a pixel from frame to frame, of 255
    psnr_mesh: float  # colour against the mesh, mean over the frames, dB
    mesh_flicker: float  # the mesh's own on the same orbit

    def as_json(self) -> dict[str, object]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(self).items()}  # fmt: skip


def bench_reuse(
    frames: int = FRAMES,
    size: tuple[int, int] = SIZE,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[list[ReuseRow], str]:

    ctx = create_context()
    gl = str(ctx.info["GL_RENDERER"])
    target = OffscreenTarget(ctx, *size)
    rows: list[ReuseRow] = []
    for step, (label, name, distance) in enumerate(PATHS):
        scene = load_scene(paths.SCENES[name])
        light = default_light(scene)
        cams = flicker_orbit(scene, frames, size, default_camera_spec(scene), distance)

        def run(settings: RenderSettings, scene=scene, light=light, cams=cams) -> list:
            # A fresh renderer: nothing kept from another tolerance. (Its first frame, which
            # makes the pre-warpers, is left out of the figures of cost.)
            renderer = Renderer(ctx)
            renderer.set_scene(scene)
            out = [
                render_frame(renderer, target, c, light, settings, scene.background) for c in cams
            ]
            renderer.release()
            return out

        truth = run(RenderSettings(mode="color", method="mesh"))
        mesh_flicker = frames_flicker(truth)
        for tol_label, tol in TOLERANCES:
            seq = run(RenderSettings(mode="color", method="offset", reuse_pixels=tol))
            later = [f.stats for f in seq[1:]]
            drawn = sum(s.faces for s in later)
            rows.append(
                ReuseRow(
                    path=label,
                    tolerance=tol_label,
                    cpu_ms=float(
                        np.median([s.setup_ms + s.prewarp_ms + s.upload_ms for s in later])
                    ),
                    kept=sum(s.kept for s in later) / max(drawn, 1),
                    flicker=frames_flicker(seq),
                    psnr_mesh=float(
                        np.mean(
                            [
                                compare(f.color, f.eye_depth, t.color, t.eye_depth).psnr
                                for f, t in zip(seq, truth, strict=True)
                            ]
                        )
                    ),
                    mesh_flicker=mesh_flicker,
                )
            )
        if progress is not None:
            progress(step + 1, len(PATHS), label)
    target.release()
    ctx.release()
    return rows, gl


def reuse_table(rows: list[ReuseRow], frames: int, size: tuple[int, int], gl: str) -> list[str]:
    w, h = size
    lines = [
        f"warps kept across frames, slow orbits ({ORBIT_DEGREES_A_FRAME}° a frame, {frames} "
        f"frames, {w}x{h}, {gl}): CPU = face views + pre-warp + upload (median a frame); "
        "kept = share of the faces drawn; flicker = mean |change| of a pixel frame to frame "
        "(of 255); PSNR against the mesh (mean over the frames)",
        f"  {'orbit':<14}{'within px':>10}{'CPU ms':>8}{'kept %':>8}{'flicker':>8}{'mesh fl.':>9}"
        f"{'PSNR':>7}",
    ]
    for r in rows:
        lines.append(
            f"  {r.path:<14}{r.tolerance:>10}{r.cpu_ms:8.2f}{100 * r.kept:8.1f}{r.flicker:8.2f}"
            f"{r.mesh_flicker:9.2f}{r.psnr_mesh:7.2f}"
        )
    return lines
