"""Headless screenshot regression: reference PNGs of every bundled scene × mode × method
from named views, rendered through EGL on llvmpipe, and their comparison.

``relief screenshots`` checks the current code against them; ``--update`` rewrites them on
purpose and says which changed. The GL renderer and version they were made with are stored
beside them; on another renderer the comparison uses a looser tolerance instead of
skipping.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from relief_core.camera import default_camera_spec, default_light, make_camera
from relief_core.imageio import read_image, write_image, write_text
from relief_core.render import (
    MODES,
    OffscreenTarget,
    Renderer,
    RenderSettings,
    create_context,
    registry,
    render_frame,
)
from relief_core.scene import CameraSpec, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths

SCENES = {k: paths.SCENES[k] for k in ("courtyard", "default", "highlights")}
VIEWS = ("front", "oblique", "grazing", "closeup")
SIZE = (128, 96)


@dataclass(frozen=True)
class Tolerance:
    """Fail when more than ``fraction`` of pixels differ by more than ``warn`` (0..1 per
    channel), or any pixel by more than ``fail``."""

    warn: float
    fraction: float
    fail: float


# The same renderer as the references: llvmpipe was bit-identical run to run here, so
# anything beyond a hair is a change someone made.
STRICT = Tolerance(warn=2.0 / 255.0, fraction=0.001, fail=0.1)
# Another renderer (another Mesa, another GPU): rasterisation and filtering rules differ in
# the last bits, along edges by a pixel.
LOOSE = Tolerance(warn=8.0 / 255.0, fraction=0.03, fail=0.5)


@dataclass(frozen=True)
class Case:
    scene: str
    view: str
    mode: str
    method: str

    @property
    def name(self) -> str:
        return f"{self.scene}-{self.view}-{self.mode}-{self.method}.png"


def cases() -> list[Case]:

    return [
        Case(s, v, mode, method)
        for s in SCENES
        for v in VIEWS
        for mode in MODES
        for method in registry.names(screenshots=True)
    ]


def view_camera(scene: Scene, view: str) -> CameraSpec:
    """The named views, from the scene's own camera: ``oblique`` is that camera; ``front``
    looks along +y at 10° elevation; ``grazing`` keeps its azimuth at 4°; ``closeup`` moves
    it 55 % of the way to its target."""

    spec = default_camera_spec(scene)
    offset = spec.eye - spec.target
    dist = float(np.linalg.norm(offset))
    if view == "oblique":
        return spec
    if view == "closeup":
        return CameraSpec(spec.target + 0.45 * offset, spec.target, spec.up, spec.fov)
    azimuth = -math.pi / 2 if view == "front" else math.atan2(offset[1], offset[0])
    el = math.radians(10.0 if view == "front" else 4.0)
    eye = spec.target + dist * np.array(
        [math.cos(el) * math.cos(azimuth), math.cos(el) * math.sin(azimuth), math.sin(el)]
    )
    return CameraSpec(eye, spec.target, spec.up, spec.fov)


def render_all(
    selected: list[Case] | None = None, progress: Callable[[int, int], None] | None = None
) -> Iterator[tuple[Case, np.ndarray]]:
    """(case, H×W×3 uint8 image) for each case, one renderer per scene."""

    todo = selected if selected is not None else cases()
    ctx = create_context()
    target = OffscreenTarget(ctx, *SIZE)
    done = 0
    for scene_name, path in SCENES.items():
        mine = [c for c in todo if c.scene == scene_name]
        if not mine:
            continue
        scene = load_scene(path)
        renderer = Renderer(ctx)
        renderer.set_scene(scene)
        light = default_light(scene)
        for c in mine:
            camera = make_camera(view_camera(scene, c.view), *SIZE)
            settings = RenderSettings(mode=c.mode, method=c.method)
            frame = render_frame(
                renderer, target, camera, light, settings, scene.background, want_depth=False
            )
            done += 1
            if progress is not None:
                progress(done, len(todo))
            yield c, frame.color
        renderer.release()
    target.release()
    ctx.release()


def gl_identity() -> dict[str, str]:

    ctx = create_context()
    out = {"GL_RENDERER": str(ctx.info["GL_RENDERER"]), "GL_VERSION": str(ctx.info["GL_VERSION"])}
    ctx.release()
    return out


def recorded_identity() -> dict[str, str] | None:
    f = paths.REFERENCE_DIR / "renderer.json"
    return json.loads(f.read_text(encoding="utf-8")) if f.is_file() else None


@dataclass
class Verdict:
    ok: bool
    max_error: float
    fraction_over: float  # of pixels differing by more than the tolerance's ``warn``

    def line(self) -> str:
        return f"max {255 * self.max_error:.1f}/255, {100 * self.fraction_over:.3f} % over"


def compare(result: np.ndarray, reference: np.ndarray, tol: Tolerance) -> Verdict:
    """OpenImageIO's ImageBufAlgo.compare of two uint8 images, judged by ``tol``."""

    if result.shape != reference.shape:
        return Verdict(False, 1.0, 1.0)
    a = oiio.ImageBuf(np.ascontiguousarray(result.astype(np.float32) / 255.0))
    b = oiio.ImageBuf(np.ascontiguousarray(reference.astype(np.float32) / 255.0))
    c = oiio.ImageBufAlgo.compare(a, b, tol.fail, tol.warn)
    pixels = result.shape[0] * result.shape[1]
    over = (c.nwarn + c.nfail) / pixels
    ok = c.nfail == 0 and over <= tol.fraction
    return Verdict(ok, float(c.maxerror), float(over))


def failure_picture(result: np.ndarray, reference: np.ndarray, magnify: float = 8.0) -> np.ndarray:
    """Result | reference | |difference| × magnify, side by side (float 0..1)."""
    a = result.astype(np.float32) / 255.0
    b = reference.astype(np.float32) / 255.0 if reference.shape == result.shape else a * 0
    diff = np.clip(np.abs(a - b) * magnify, 0.0, 1.0)
    gap = np.ones((a.shape[0], 4, 3), np.float32)
    return np.concatenate([a, gap, b, gap, diff], axis=1)


def reference_path(case: Case) -> Path:
    return paths.REFERENCE_DIR / case.name


def read_reference(case: Case) -> np.ndarray | None:

    p = reference_path(case)
    if not p.is_file():
        return None
    return np.round(read_image(p).pixels[:, :, :3] * 255.0).astype(np.uint8)


def update(progress: Callable[[int, int], None] | None = None) -> tuple[list[str], int]:
    """Rewrite every reference; returns the names that changed (or are new) and the total."""

    paths.REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
    changed = []
    total = 0
    for case, image in render_all(progress=progress):
        total += 1
        old = read_reference(case)
        if old is None or old.shape != image.shape or not np.array_equal(old, image):
            write_image(reference_path(case), image.astype(np.float32) / 255.0)
            changed.append(case.name)

    write_text(paths.REFERENCE_DIR / "renderer.json", json.dumps(gl_identity(), indent=2) + "\n")
    write_image(GALLERY, gallery())
    return changed, total


GALLERY = paths.SCREENSHOTS / "gallery.png"
GALLERY_VIEW = ("default", "closeup")


def gallery() -> np.ndarray:
    """The README's gallery, made of the references: one object (the figure, close up) in
    every mode (rows) by every method (columns), magnified 2×."""

    scene, view = GALLERY_VIEW
    rows = []
    for mode in MODES:
        row = []
        for method in registry.names(screenshots=True):
            img = read_reference(Case(scene, view, mode, method))
            assert img is not None
            row.append(np.repeat(np.repeat(img, 2, axis=0), 2, axis=1))
        rows.append(np.concatenate(row, axis=1))
    return np.concatenate(rows, axis=0).astype(np.float32) / 255.0


def check(
    progress: Callable[[int, int], None] | None = None, out_dir: Path = paths.FAILURE_DIR
) -> tuple[list[tuple[str, str]], Tolerance, int]:
    """Compare every case with its reference; failures (name, why) — each with its picture
    written into ``out_dir`` — the tolerance used, and the number of cases."""

    recorded = recorded_identity()
    tol = STRICT if recorded == gl_identity() else LOOSE
    failures = []
    total = 0
    for case, image in render_all(progress=progress):
        total += 1
        ref = read_reference(case)
        if ref is None:
            failures.append((case.name, "no reference (run relief screenshots --update)"))
            continue
        verdict = compare(image, ref, tol)
        if not verdict.ok:
            out_dir.mkdir(parents=True, exist_ok=True)
            write_image(out_dir / case.name, failure_picture(image, ref))
            failures.append((case.name, verdict.line()))
    return failures, tol, total
