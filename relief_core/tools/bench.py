"""Benchmarks: figures, never pass/fail. ``relief bench prewarp`` lives here."""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from relief_core.bake import bake
from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.cpu_prewarp import COVERAGE, Prewarper
from relief_core.imageio import write_image
from relief_core.padded_samples import offset_samples
from relief_core.prewarp import depth_table, face_warp
from relief_core.render import (
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    registry,
)
from relief_core.render import render_frame as frame_of
from relief_core.scene import CameraSpec, Light, Relief
from relief_core.scene_file import load_scene
from relief_core.tools.shapes import SHAPES
from relief_core.tools.sweep import COURTYARD
from relief_core.tools.textured import MODELS, vertex_colored_bake
from relief_core.tools.viewsphere import measure_sphere, sphere_directions


def median_ms(fn: Callable[[], object], runs: int, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def synthetic_face(n: int) -> Relief:
    """An n² bumpy relief (smooth bumps and a few steps), 2 × 2 units, 0.3 deep."""
    y, x = np.mgrid[0:n, 0:n] / n
    depth = 0.5 + 0.35 * np.sin(x * 12.0) * np.cos(y * 9.0) + 0.15 * ((x * 5 + y * 3) % 1.0 > 0.8)
    return Relief(
        color=np.zeros((n, n, 3), np.float32),
        depth=np.clip(depth, 0, 1).astype(np.float32),
        origin=np.array([-1.0, -1.0, 0.0]),
        u_axis=np.array([2.0, 0.0, 0.0]),
        v_axis=np.array([0.0, 2.0, 0.0]),
        depth_axis=np.array([0.0, 0.0, -0.3]),
    )


# An oblique view of the synthetic face: the epipole falls outside the texture and the
# canvas grows by about a tenth, as in a typical viewer frame.
BENCH_EYE = np.array([0.5, -2.5, 1.5])


@dataclass
class PrewarpResult:
    size: int
    ms: float
    copy_ms: float
    ratio: float
    tables_ms: float
    canvas: tuple[int, int]
    # Medians over the same runs of the two passes (pass 2 with the links' encoding).
    stages_ms: tuple[float, float] = (0.0, 0.0)

    def as_json(self) -> dict[str, object]:
        return {
            "size": self.size,
            "ms": self.ms,
            "pass1_ms": self.stages_ms[0],
            "pass2_ms": self.stages_ms[1],
            "copy_ms": self.copy_ms,
            "ratio": self.ratio,
            "tables_ms": self.tables_ms,
            "canvas": list(self.canvas),
        }


def bench_prewarp(size: int = 256, runs: int = 50) -> PrewarpResult:
    """Median time to pre-warp one size² face into its offset map (both passes), against
    one plain copy of an array the size of its output."""
    relief = synthetic_face(size)
    fw = face_warp(relief, BENCH_EYE)
    assert fw is not None
    pw = Prewarper(offset_samples(relief.depth), 2, [[0, 1, 2, COVERAGE]])
    stages: list[tuple[float, float, float]] = []
    ms = median_ms(lambda: stages.append(pw.run(fw, np.inf).stage_ms), runs)
    table = depth_table(fw.coeffs)
    tables_ms = median_ms(lambda: pw.run(fw, np.inf, table), runs)
    src = np.random.default_rng(0).random((fw.canvas.height, fw.canvas.width, 4), dtype=np.float32)
    dst = np.empty_like(src)
    copy_ms = median_ms(lambda: np.copyto(dst, src), runs)
    return PrewarpResult(
        size=size,
        ms=ms,
        copy_ms=copy_ms,
        ratio=ms / copy_ms,
        tables_ms=tables_ms,
        canvas=(fw.canvas.width, fw.canvas.height),
        stages_ms=(
            float(np.median([st[0] for st in stages[-runs:]])),  # (not the warm-up's)
            float(np.median([st[1] for st in stages[-runs:]])),
        ),
    )


@dataclass
class ObjectResult:
    faces: int
    ms: float  # pre-warp + upload of every visible face, median
    prewarp_ms: float
    upload_ms: float
    canvas_texels: int
    texture_texels: int
    no_rescue_ms: float  # the same without the rescue of what pass 1 loses
    # Medians of the pre-warp's stages over the faces (FrameStats): with the rescue, pass 1
    # (listing what it loses), pass 2, the rescue's drawing; without it, the two passes.
    stages_ms: tuple[float, float, float]
    no_rescue_stages_ms: tuple[float, float]

    def as_json(self) -> dict[str, object]:
        return {
            "faces": self.faces,
            "ms": self.ms,
            "prewarp_ms": self.prewarp_ms,
            "upload_ms": self.upload_ms,
            "no_rescue_ms": self.no_rescue_ms,
            "pass1_ms": self.stages_ms[0],
            "pass2_ms": self.stages_ms[1],
            "rescue_ms": self.stages_ms[2],
            "no_rescue_pass1_ms": self.no_rescue_stages_ms[0],
            "no_rescue_pass2_ms": self.no_rescue_stages_ms[1],
            "canvas_texels": self.canvas_texels,
            "texture_texels": self.texture_texels,
            "canvas_over_texture": self.canvas_texels / max(self.texture_texels, 1),
        }


def bench_object(scene_path, runs: int = 30) -> ObjectResult:
    """Pre-warp + upload of a bundled object seen from a corner direction (three faces)."""

    scene = load_scene(scene_path)
    lo, hi = scene.bounds()
    c = (lo + hi) / 2
    eye = c + np.array([1.0, -1.0, 0.9]) / np.linalg.norm([1.0, -1.0, 0.9]) * 2.2 * np.linalg.norm(
        hi - lo
    )
    ctx = create_context()
    r = Renderer(ctx)
    r.set_scene(scene)
    target = OffscreenTarget(ctx, 512, 512)
    cam = make_camera(
        CameraSpec(eye=eye, target=c, up=np.array([0.0, 0.0, 1.0]), fov=35.0), 512, 512
    )
    light = Light(direction=np.array([0.0, 0.0, 1.0]))
    with_rescue, without = interleaved_frames(
        r,
        target,
        cam,
        light,
        np.zeros(3),
        [RenderSettings(mode="color"), RenderSettings(mode="color", rescue=False)],
        runs,
        3,
    )
    stats = [st for _, st in with_rescue]
    bare = [st for _, st in without]

    def med(rows: list, key: str) -> float:
        return float(np.median([getattr(st, key) for st in rows]))

    def med_cpu(rows: list) -> float:  # pre-warp + upload, per frame
        return float(np.median([st.prewarp_ms + st.upload_ms for st in rows]))

    tex = sum(f.size[0] * f.size[1] for o in scene.objects for f in o.faces) // 2
    return ObjectResult(
        faces=stats[-1].faces,
        ms=med_cpu(stats),
        prewarp_ms=med(stats, "prewarp_ms"),
        upload_ms=med(stats, "upload_ms"),
        canvas_texels=stats[-1].canvas_texels,
        texture_texels=tex,
        no_rescue_ms=med_cpu(bare),
        stages_ms=(med(stats, "pass1_ms"), med(stats, "pass2_ms"), med(stats, "rescue_ms")),
        no_rescue_stages_ms=(med(bare, "pass1_ms"), med(bare, "pass2_ms")),
    )


def interleaved_frames(
    renderer,
    target,
    camera,
    light,
    background: np.ndarray,
    settings: list,
    runs: int,
    warmup: int,
    progress: Callable[[int, int], None] | None = None,
) -> list[list]:
    """(ms, FrameStats) of ``runs`` frames per settings, in rounds of one frame of each, so
    the machine's noise hits all alike; ``warmup`` rounds first, not kept."""
    out: list[list] = [[] for _ in settings]
    for rnd in range(-warmup, runs):
        for kept, s in zip(out, settings, strict=True):
            target.begin(background)
            t0 = time.perf_counter()
            stats = renderer.render(camera, light, s)
            if rnd >= 0:
                kept.append(((time.perf_counter() - t0) * 1e3, stats))
        if progress is not None and rnd >= 0:
            progress(rnd + 1, runs)
    return out


def median_stages(frames: list) -> tuple[float, float, float, float]:
    """Medians of the whole frame, the pre-warp, the upload and the draw (ms)."""
    return (
        float(np.median([t for t, _ in frames])),
        float(np.median([s.prewarp_ms for _, s in frames])),
        float(np.median([s.upload_ms for _, s in frames])),
        float(np.median([s.draw_ms for _, s in frames])),
    )


# --- the paper's Table 1 ----------------------------------------------------------------------

# Fujita & Kanai, Table 1: two 256² relief textures, Pentium III 1 GHz + GeForce3 (fps).
PAPER_TABLE1 = {
    ("gouraud", "software"): 14.0,
    ("gouraud", "offset"): 13.0,
    ("reflection", "software"): 8.3,
    ("reflection", "offset"): 10.4,
}
# The rows measured: (label, mode, reflect_mix). "reflection" shows the environment alone,
# so `software` warps the normals instead of the colour — the same cost as gouraud;
# "reflection+colour" mixes in the lit colour, so `software` warps both maps, which is
# where the offset map saves a whole map's warp and upload.
TABLE1_ROWS = (
    ("gouraud", "gouraud", 1.0),
    ("reflection", "reflection", 1.0),
    ("reflection+colour", "reflection", 0.5),
)


@dataclass
class Table1Row:
    mode: str  # a TABLE1_ROWS label
    method: str
    ms: float  # median whole frame: pre-warp + upload + draw (GPU finished)
    prewarp_ms: float
    upload_ms: float
    draw_ms: float

    @property
    def fps(self) -> float:
        return 1000.0 / self.ms

    def as_json(self) -> dict[str, object]:
        return {
            "mode": self.mode,
            "method": self.method,
            "fps": self.fps,
            "ms": self.ms,
            "prewarp_ms": self.prewarp_ms,
            "upload_ms": self.upload_ms,
            "draw_ms": self.draw_ms,
            "paper_fps": PAPER_TABLE1.get((self.mode, self.method)),
        }


def bench_table1(
    scene_path,
    runs: int = 30,
    size: tuple[int, int] = (512, 512),
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[Table1Row], str]:
    """software vs offset × gouraud vs reflection on one scene, all four in one run: each
    round renders one frame of every configuration, so the machine's noise hits all alike.
    Returns the rows and the GL renderer's name."""

    scene = load_scene(scene_path)
    ctx = create_context()
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, *size)
    camera = make_camera(default_camera_spec(scene), *size)
    light = default_light(scene)
    methods = dict.fromkeys(m for _, m in PAPER_TABLE1)  # (the paper's two)
    configs = [(row, method) for row in TABLE1_ROWS for method in methods]
    settings = [
        RenderSettings(mode=mode, method=method, reflect_mix=mix)
        for (_, mode, mix), method in configs
    ]
    # Three warm-up rounds: kernels, shaders, cube maps.
    frames = interleaved_frames(
        renderer, target, camera, light, scene.background, settings, runs, 3, progress
    )
    rows = [
        Table1Row(row[0], method, *median_stages(f))
        for (row, method), f in zip(configs, frames, strict=True)
    ]
    gl = str(ctx.info["GL_RENDERER"])
    target.release()
    renderer.release()
    ctx.release()
    return rows, gl


# --- GPU pre-warp and view-limited pre-warp ---------------------------------------------------


def close_up_wall(folder, n: int = 1024):
    """A scene of one n² bumpy wall (2 × 2 units, written into ``folder``) and a close-up
    camera that sees about a tenth of it."""

    face = synthetic_face(n)
    y, x = np.mgrid[0:n, 0:n] / n
    color = np.stack([0.5 + 0.4 * np.sin(40 * x), 0.5 + 0.4 * np.cos(30 * y), 0.5 + 0 * x], -1)
    write_image(folder / "wall_color.png", color, dtype="uint8")
    write_image(folder / "wall_depth.exr", face.depth, dtype="float")
    (folder / "wall.toml").write_text(
        '[[relief]]\ncolor = "wall_color.png"\ndepth = "wall_depth.exr"\n'
        "origin = [-1.0, -1.0, 0.0]\nu_axis = [2.0, 0.0, 0.0]\nv_axis = [0.0, 2.0, 0.0]\n"
        "depth_axis = [0.0, 0.0, -0.3]\n",
        encoding="utf-8",
    )
    scene = load_scene(folder / "wall.toml")
    spec = CameraSpec(
        eye=np.array([0.25, -0.35, 0.45]),
        target=np.array([0.3, -0.2, -0.1]),
        up=np.array([0.0, 1.0, 0.0]),
        fov=40.0,
    )
    return scene, make_camera(spec, 512, 384)


@dataclass
class GpuRow:
    what: str
    method: str
    ms: float
    prewarp_ms: float
    upload_ms: float
    draw_ms: float
    canvas_texels: int

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def bench_gpu(runs: int = 20) -> tuple[list[GpuRow], str]:
    """In one run: CPU offset vs offset-gpu on the Table 1 scene and on a 1024² wall, and
    the wall's close-up with and without view-limited pre-warping."""

    ctx = create_context()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        wall, close = close_up_wall(Path(tmp), 1024)
        courtyard = load_scene(COURTYARD)
        wall_far = make_camera(default_camera_spec(wall), 512, 384)
        cases = [
            ("Table 1 scene", courtyard, make_camera(default_camera_spec(courtyard), 512, 512)),
            ("1024² wall", wall, wall_far),
            ("1024² wall, close-up", wall, close),
        ]
        for what, scene, camera in cases:
            r = Renderer(ctx)
            r.set_scene(scene)
            target = OffscreenTarget(ctx, camera.width, camera.height)
            light = default_light(scene)
            configs = [("offset", True), ("offset-gpu", True)]
            if "close-up" in what:
                configs = [
                    ("offset", False),
                    ("offset", True),
                    ("offset-gpu", False),
                    ("offset-gpu", True),
                ]
            settings = [RenderSettings(method=m, view_limited=lim) for m, lim in configs]
            frames = interleaved_frames(
                r, target, camera, light, scene.background, settings, runs, 2
            )
            for (method, limited), f in zip(configs, frames, strict=True):
                label = what + (
                    ""
                    if "close-up" not in what
                    else (", view-limited" if limited else ", whole canvas")
                )
                rows.append(GpuRow(label, method, *median_stages(f), f[-1][1].canvas_texels))
            target.release()
            r.release()
    gl = str(ctx.info["GL_RENDERER"])
    ctx.release()
    return rows, gl


@dataclass
class SphereRow:
    """One object by one method over the view sphere (``viewsphere``), against its mesh."""

    object: str
    layers: int
    method: str
    summary: dict[str, float]
    ms: float  # median frame time (pre-warp, upload and draw) over the directions

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def bench_sphere(
    objects: list[tuple[str, object]],
    count: int = 50,
    size: int = 256,
    layers: int | None = None,
    methods: tuple[str, ...] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[list[SphereRow], str]:
    """Every object of ``objects`` ((name, object.toml)), every mesh of ``shapes.SHAPES``
    and every textured model of ``textured.MODELS`` (baked here, 256² faces, ``layers`` per
    face: None, the default, auto) measured from ``count`` directions
    (``viewsphere.sphere_directions``) at size² pixels by each method against its mesh;
    each textured model also baked from one colour per vertex (its texture read at the
    vertices, as the bake did before it read textures), against the textured truth.
    ``methods`` None: every relief method."""

    methods = registry.names(relief=True) if methods is None else methods
    ctx = create_context()
    rows: list[SphereRow] = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        todo = [(name, Path(str(path))) for name, path in objects]
        for name, make in SHAPES.items():
            mesh = root / f"{name}.ply"
            make().export(mesh)
            todo.append((name, bake(mesh, root / name, 256, ctx=ctx, layers=layers)))
        for name, write in MODELS.items():
            folder = root / name
            folder.mkdir()
            model = write(folder)
            todo.append((name, bake(model, folder / "baked", 256, ctx=ctx, layers=layers)))
            vertex = vertex_colored_bake(model, folder / "per-vertex", ctx, layers)
            todo.append((f"{name} (vertex colours)", vertex))
        for k, (name, toml) in enumerate(todo):

            def step(done: int, total: int, label: str, k: int = k, name: str = name) -> None:
                if progress is not None:
                    progress(k * total + done, len(todo) * total, f"{name} {label}")

            rows += _sphere_rows(ctx, name, toml, count, size, methods, step)
    gl = str(ctx.info["GL_RENDERER"])
    ctx.release()
    return rows, gl


def _sphere_rows(
    ctx: object,
    name: str,
    toml: object,
    count: int,
    size: int,
    methods: tuple[str, ...],
    progress: Callable[[int, int, str], None],
) -> list[SphereRow]:
    """One object's rows of ``bench_sphere``."""

    scene = load_scene(toml)
    renderer = Renderer(ctx)
    renderer.set_scene(scene)
    target = OffscreenTarget(ctx, size, size)
    light = default_light(scene)
    times: dict[str, list[float]] = {m: [] for m in methods}

    def frame(camera, method):
        settings = RenderSettings(mode="color", method=method)
        f = frame_of(renderer, target, camera, light, settings, scene.background)
        if method in times:
            times[method].append(f.stats.prewarp_ms + f.stats.upload_ms + f.stats.draw_ms)
        return f.color, f.eye_depth

    try:
        results = measure_sphere(
            scene, sphere_directions(count), (size, size), frame, methods, progress=progress
        )
    finally:
        target.release()
        renderer.release()
    layers = max((o.layer_count for o in scene.objects), default=1)
    return [
        SphereRow(name, layers, m, results[m].summary(), float(np.median(times[m])))
        for m in methods
    ]


# --- the tables the command line prints ------------------------------------------------------


def prewarp_line(r: PrewarpResult, runs: int) -> str:
    return (
        f"pre-warp {r.size}² face → {r.canvas[0]}x{r.canvas[1]} offset map: "
        f"{r.ms:.3f} ms median of {runs} (pass 1 {r.stages_ms[0]:.3f}, pass 2 "
        f"{r.stages_ms[1]:.3f}; quantised-depth tables {r.tables_ms:.3f} ms); "
        f"plain copy of the output {r.copy_ms:.3f} ms; ratio {r.ratio:.1f}"
    )


def object_lines(o: ObjectResult, scene: object, runs: int) -> list[str]:
    p1, p2, rescue = o.stages_ms
    return [
        f"object {scene}: {o.faces} faces, pre-warp + upload {o.ms:.3f} ms median of "
        f"{runs} (pre-warp {o.prewarp_ms:.3f}, upload {o.upload_ms:.3f}); canvases "
        f"{o.canvas_texels} texels = {o.canvas_texels / o.texture_texels:.2f}x the three "
        f"faces' textures; without the rescue of what pass 1 loses {o.no_rescue_ms:.3f} ms",
        f"  stages, summed over the faces (medians, ms): pass 1 {p1:.3f} (with the listing "
        f"of what it loses), pass 2 {p2:.3f}, rescue {rescue:.3f}; without the rescue: "
        f"pass 1 {o.no_rescue_stages_ms[0]:.3f}, pass 2 {o.no_rescue_stages_ms[1]:.3f}",
    ]


def gpu_table(rows: list[GpuRow], runs: int, gl: str) -> list[str]:
    lines = [
        f"offset vs offset-gpu, view-limited pre-warp (median of {runs}, {gl}):",
        f"  {'what':<36}{'method':<12}{'ms':>8}{'pre-warp':>10}{'upload':>8}{'draw':>8}"
        f"{'canvas texels':>15}",
    ]
    for r in rows:
        lines.append(
            f"  {r.what:<36}{r.method:<12}{r.ms:8.2f}{r.prewarp_ms:10.2f}"
            f"{r.upload_ms:8.2f}{r.draw_ms:8.2f}{r.canvas_texels:15d}"
        )
    return lines


def table1_ratios(rows: list[Table1Row]) -> dict[str, float]:
    """offset's speed over software's per Table 1 row, measured in the same run."""
    by = {(r.mode, r.method): r for r in rows}
    return {
        label: by[(label, "offset")].fps / by[(label, "software")].fps
        for label, _, _ in TABLE1_ROWS
    }


def table1_lines(rows: list[Table1Row], header: str) -> list[str]:
    lines = [
        header,
        f"  {'mode':<19}{'method':<10}{'fps':>7}{'ms':>8}  pre-warp  upload    draw  paper fps",
    ]
    for r in rows:
        paper_fps = PAPER_TABLE1.get((r.mode, r.method))
        lines.append(
            f"  {r.mode:<19}{r.method:<10}{r.fps:7.1f}{r.ms:8.2f}{r.prewarp_ms:10.2f}"
            f"{r.upload_ms:8.2f}{r.draw_ms:8.2f}{'' if paper_fps is None else paper_fps:>11}"
        )
    for label, ours in table1_ratios(rows).items():
        mode = label.split("+")[0]
        paper = PAPER_TABLE1[(mode, "offset")] / PAPER_TABLE1[(mode, "software")]
        lines.append(f"  {label}: offset/software speed {ours:.2f}x (paper's {mode}: {paper:.2f}x)")
    return lines


def sphere_table(rows: list[SphereRow], count: int, size: int, gl: str) -> list[str]:
    lines = [
        f"objects against their meshes from {count} directions, {size}² views "
        f"({gl}); % of the pixels either covers, mean / worst; colour PSNR mean over the "
        "union / where both cover, dB:",
        f"  {'object':<34}{'L':>2} {'method':<16}{'missing':>13}{'extra':>13}"
        f"{'depth':>13}{'speckles':>9}{'PSNR':>12}{'ms':>7}",
    ]
    for r in rows:
        s = r.summary
        cells = "".join(
            f"{100 * s[k + '_mean']:6.2f} /{100 * s[k + '_worst']:5.2f}"
            for k in ("missing", "extra", "wrong_depth")
        )
        psnr = f"{s['psnr_mean']:5.1f} /{s['psnr_both_mean']:5.1f}"
        lines.append(
            f"  {r.object:<34}{r.layers:>2} {r.method:<16}{cells}{int(s['speckles']):9d}"
            f"{psnr:>12}{r.ms:7.1f}"
        )
    return lines
