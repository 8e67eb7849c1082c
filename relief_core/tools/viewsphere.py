"""A scene measured as a user flies around it: the same method against the ``mesh`` ground
truth from many directions on a sphere around the scene.

The directions are the 26 of the view cube (faces, edges, corners) and eye-level rings at
low elevations (0–15° above the scene's centre by default), where a box of relief
textures is hardest: the eye is inside the slab of the top and bottom faces. Per direction
it counts, as fractions of the pixels either render covers: *missing* (the mesh has
surface, the method none), *extra* (the other way round), *wrong depth* (both, but more
than two texels apart in eye depth) and *speckles* (single pixels unlike all eight
neighbours and unlike the mesh, as where two faces tie in the depth test).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import OpenImageIO as oiio

from relief_core.camera import Camera, make_camera
from relief_core.metrics import heatmap
from relief_core.render import registry
from relief_core.scene import CameraSpec, Scene

DEFAULT_ELEVATIONS = (0.0, 5.0, 10.0, 15.0)  # degrees: the eye-level rings
CUBE_DIRECTIONS = 26
SPHERE_FOV = 40.0
WRONG_DEPTH_TEXELS = 2.0
# A speckle differs from each of its eight neighbours, and from the mesh, by more than this
# (the largest channel difference, of 255).
SPECKLE_STEP = 24


@dataclass(frozen=True)
class Direction:
    """Where the eye is, seen from the scene's centre."""

    vector: np.ndarray  # unit
    azimuth: float  # degrees, from +x toward +y
    elevation: float  # degrees above the horizontal plane through the centre

    @property
    def label(self) -> str:
        return f"az {self.azimuth:5.1f} el {self.elevation:+5.1f}"


def _direction(v: np.ndarray) -> Direction:
    v = v / np.linalg.norm(v)
    az = math.degrees(math.atan2(v[1], v[0])) % 360.0
    el = math.degrees(math.asin(max(-1.0, min(1.0, float(v[2])))))
    return Direction(v, az, el)


def sphere_directions(n: int, elevations: Sequence[float] = DEFAULT_ELEVATIONS) -> list[Direction]:
    """The 26 view-cube directions, then n − 26 more on rings at ``elevations``, shared out
    as evenly as the count allows (earlier rings take the remainder), each ring's azimuths
    evenly spaced and starting half a step from +x."""
    if n < CUBE_DIRECTIONS:
        raise ValueError(f"a sphere needs at least the {CUBE_DIRECTIONS} view-cube directions")
    if n > CUBE_DIRECTIONS and not elevations:
        raise ValueError("directions beyond the view cube need at least one elevation")
    out = [
        _direction(np.array(d, float)) for d in itertools.product((-1, 0, 1), repeat=3) if any(d)
    ]
    extra = n - CUBE_DIRECTIONS
    rings = len(elevations)
    for k, el in enumerate(elevations):
        count = extra // rings + (1 if k < extra % rings else 0)
        e = math.radians(el)
        for i in range(count):
            az = 2.0 * math.pi * (i + 0.5) / count
            v = np.array([math.cos(e) * math.cos(az), math.cos(e) * math.sin(az), math.sin(e)])
            out.append(_direction(v))
    return out


def sphere_camera(scene: Scene, direction: Direction, size: tuple[int, int]) -> Camera:
    """A camera on ``direction`` looking at the scene's centre, far enough that the scene's
    bounding sphere fills the view (vertical fov 40°)."""
    lo, hi = scene.bounds()
    center = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9)
    fov = SPHERE_FOV
    dist = radius / math.sin(math.radians(fov) / 2.0) * 1.05
    v = direction.vector
    up = np.array([0.0, 0.0, 1.0]) if abs(v[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    spec = CameraSpec(eye=center + v * dist, target=center, up=up, fov=fov)
    return make_camera(spec, *size)


def scene_texel(scene: Scene) -> float:
    """The finest texel of the scene's reliefs, world units: the wrong-depth test's unit."""
    texels = [
        min(np.linalg.norm(r.u_axis) / r.size[0], np.linalg.norm(r.v_axis) / r.size[1])
        for r in scene.all_reliefs()
    ]
    return float(min(texels)) if texels else 1e-3


@dataclass
class SphereView:
    """One direction's figures (fractions of the union of both coverages)."""

    label: str
    azimuth: float
    elevation: float
    missing: float
    extra: float
    wrong_depth: float
    speckles: int
    psnr: float  # colour, over the union of both coverages (a missing pixel counts)
    psnr_both: float  # colour where both have surface: the texture alone, not the contour
    pixels: int

    def as_json(self) -> dict[str, float | int | str | None]:
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in asdict(self).items()
        }


def speckles(color: np.ndarray, truth: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """Pixels (of ``covered``, with all eight neighbours covered too) whose colour differs
    from each of the eight neighbours and from the truth's by more than SPECKLE_STEP."""
    c = color.astype(np.int32)
    h, w = covered.shape
    pad = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    cov = np.pad(covered, 1)
    lonely = covered & (np.abs(c - truth.astype(np.int32)).max(axis=2) > SPECKLE_STEP)
    for dy, dx in itertools.product((-1, 0, 1), repeat=2):
        if dy == dx == 0:
            continue
        nb = pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        lonely &= cov[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        lonely &= np.abs(c - nb).max(axis=2) > SPECKLE_STEP
    return lonely


def measure_view(
    color: np.ndarray,
    depth: np.ndarray,
    truth_color: np.ndarray,
    truth_depth: np.ndarray,
    texel: float,
    direction: Direction,
) -> SphereView:
    a, b = np.isfinite(depth), np.isfinite(truth_depth)
    union = max(int(np.sum(a | b)), 1)
    both = a & b
    off = np.abs(np.where(both, depth, 0.0) - np.where(both, truth_depth, 0.0))
    diff = color[a | b].astype(np.float64) - truth_color[a | b]
    mse = float(np.mean(diff**2)) if diff.size else 0.0
    inner = color[both].astype(np.float64) - truth_color[both]
    mse_both = float(np.mean(inner**2)) if inner.size else 0.0
    return SphereView(
        label=direction.label,
        azimuth=direction.azimuth,
        elevation=direction.elevation,
        missing=float(np.sum(b & ~a)) / union,
        extra=float(np.sum(a & ~b)) / union,
        wrong_depth=float(np.sum(off > WRONG_DEPTH_TEXELS * texel)) / union,
        speckles=int(np.sum(speckles(color, truth_color, a & b))),
        psnr=_psnr(mse),
        psnr_both=_psnr(mse_both),
        pixels=union,
    )


def _psnr(mse: float) -> float:
    return math.inf if mse == 0 else 10 * math.log10(255.0**2 / mse)


@dataclass
class SphereResult:
    views: list[SphereView]
    heatmaps: list[np.ndarray]  # one per view, H×W×3 float (metrics.heatmap)

    def summary(self) -> dict[str, float]:
        """Mean and worst of each fraction over the directions, and all speckles."""
        out: dict[str, float] = {}
        for key in ("missing", "extra", "wrong_depth"):
            vals = [getattr(v, key) for v in self.views]
            out[f"{key}_mean"] = float(np.mean(vals))
            out[f"{key}_worst"] = float(np.max(vals))
        out["speckles"] = float(sum(v.speckles for v in self.views))
        for key in ("psnr", "psnr_both"):
            vals = [min(getattr(v, key), 99.0) for v in self.views]  # identical views: 99 dB
            out[f"{key}_mean"] = float(np.mean(vals))
            out[f"{key}_worst"] = float(np.min(vals))
        return out

    def table(self) -> list[str]:
        """Per direction, then the mean and the worst: percentages, speckles, colour PSNR
        over the union of coverage and where both cover."""
        lines = [
            f"  {'direction':<20}{'missing':>9}{'extra':>8}{'depth':>8}{'speckles':>10}"
            f"{'PSNR':>7}{'inside':>7}"
        ]
        for v in self.views:
            lines.append(
                f"  {v.label:<20}{100 * v.missing:9.2f}{100 * v.extra:8.2f}"
                f"{100 * v.wrong_depth:8.2f}{v.speckles:10d}{v.psnr:7.1f}{v.psnr_both:7.1f}"
            )
        s = self.summary()
        for what in ("mean", "worst"):
            lines.append(
                f"  {what:<20}{100 * s[f'missing_{what}']:9.2f}{100 * s[f'extra_{what}']:8.2f}"
                f"{100 * s[f'wrong_depth_{what}']:8.2f}"
                + (f"{int(s['speckles']):10d}" if what == "mean" else " " * 10)
                + f"{s[f'psnr_{what}']:7.1f}{s[f'psnr_both_{what}']:7.1f}"
            )
        return lines


FrameFn = Callable[[Camera, str], tuple[np.ndarray, np.ndarray]]


def measure_sphere(
    scene: Scene,
    directions: Sequence[Direction],
    size: tuple[int, int],
    frame: FrameFn,
    methods: Sequence[str],
    reference: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> dict[str, SphereResult]:
    """Render every method and the reference from every direction (``frame(camera,
    method)`` gives (colour, eye depth)) and measure each method against the reference (None:
    the registry's truth), rendered once per direction."""
    reference = registry.truth() if reference is None else reference
    texel = scene_texel(scene)
    out = {m: SphereResult([], []) for m in methods}
    for i, d in enumerate(directions):
        cam = sphere_camera(scene, d, size)
        truth_color, truth_depth = frame(cam, reference)
        for m in methods:
            color, depth = frame(cam, m)
            out[m].views.append(measure_view(color, depth, truth_color, truth_depth, texel, d))
            out[m].heatmaps.append(heatmap(color, depth, truth_color, truth_depth))
        if progress is not None:
            progress(i + 1, len(directions), d.label)
    return out


def contact_sheet(result: SphereResult, columns: int = 8, tile: int = 160) -> np.ndarray:
    """The heat maps side by side, each under a line naming its direction and its missing /
    extra / wrong-depth percentages — framed red where one is over 1.5 % (the worst-case
    target), so the bad directions stand out at a glance."""

    n = len(result.views)
    rows = math.ceil(n / columns)
    label_h = 30
    sheet = np.full((rows * (tile + label_h), columns * tile, 3), 0.08, np.float32)
    for i, (view, hm) in enumerate(zip(result.views, result.heatmaps, strict=True)):
        r, c = divmod(i, columns)
        y0, x0 = r * (tile + label_h), c * tile
        sheet[y0 + label_h : y0 + label_h + tile, x0 : x0 + tile] = _fit(hm, tile)
        bad = max(view.missing, view.extra, view.wrong_depth) > 0.015
        if bad:
            box = sheet[y0 + label_h : y0 + label_h + tile, x0 : x0 + tile]
            for edge in (box[:2], box[-2:], box[:, :2], box[:, -2:]):
                edge[...] = (0.9, 0.1, 0.1)
    buf = oiio.ImageBuf(np.ascontiguousarray(sheet))
    for i, view in enumerate(result.views):
        r, c = divmod(i, columns)
        y0, x0 = r * (tile + label_h), c * tile
        lines = (
            f"az {view.azimuth:.0f} el {view.elevation:.0f}",
            f"{100 * view.missing:.1f} {100 * view.extra:.1f} {100 * view.wrong_depth:.1f} %",
        )
        for k, text in enumerate(lines):
            oiio.ImageBufAlgo.render_text(buf, x0 + 4, y0 + 13 + 14 * k, text, 12, "", (1, 1, 1))
    return np.asarray(buf.get_pixels(oiio.FLOAT), np.float32)


def _fit(image: np.ndarray, tile: int) -> np.ndarray:
    """``image`` scaled (box filter or nearest) into a tile² square, centred, letterboxed."""
    h, w = image.shape[:2]
    scale = tile / max(h, w)
    ys = np.minimum((np.arange(max(1, round(h * scale))) / scale).astype(int), h - 1)
    xs = np.minimum((np.arange(max(1, round(w * scale))) / scale).astype(int), w - 1)
    small = image[ys][:, xs]
    out = np.full((tile, tile, 3), 0.0, np.float32)
    oy, ox = (tile - small.shape[0]) // 2, (tile - small.shape[1]) // 2
    out[oy : oy + small.shape[0], ox : ox + small.shape[1]] = small
    return out
