"""What the tests share: builders of reliefs and cameras, one-call renders, the command
line in a subprocess, image measures. (Fixtures live in conftest.py.)"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from relief_core.camera import Camera, make_camera
from relief_core.cpu_prewarp import COVERAGE, Prewarper
from relief_core.padded_samples import offset_samples
from relief_core.prewarp import depth_table, face_warp
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, render_frame
from relief_core.scene import CameraSpec, Light, LightMapSpec, Relief, Scene
from relief_core.tools import paths

IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}


COURTYARD = paths.SCENES["courtyard"]


ENV = {**os.environ, "GALLIUM_DRIVER": "llvmpipe"}


LIGHT = Light(direction=np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87]))


BLACK = np.zeros(3)


# A [[relief]] of an 8×8 c.png over the quad (−1, −1)…(1, 1): the scene text the
# command-line and loader tests vary ({depth} file, {daxis} depth axis, {extra} keys).
RELIEF = """
[[relief]]
color = "c.png"
depth = "{depth}"
origin = [-1.0, -1.0, 0.0]
u_axis = [2.0, 0.0, 0.0]
v_axis = [0.0, 2.0, 0.0]
depth_axis = {daxis}
{extra}
"""


SHADED_MODES = ["gouraud", "normal", "reflection", "lightmap"]


def need_tool(tool: str, package: str | None = None) -> None:
    """Skip without a tool outside CI; in CI (.ci/run installs it) its absence fails."""
    if shutil.which(tool) is None:
        if IN_CI:
            pytest.fail(f"{tool} is required in CI (.ci/run installs it)")
        pytest.skip(f"{tool} is not installed (Debian: apt-get install {package or tool.lower()})")


def relief(
    *args: str,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float = 300.0,
) -> subprocess.CompletedProcess[str]:
    """The command line in a subprocess (``env``: variables set beside the tests' own;
    ``timeout``: a guard against a hang, in seconds, not a speed check)."""
    return subprocess.run(
        [sys.executable, "-m", "viewer.cli", *args],
        capture_output=True,
        text=True,
        env={**ENV, **(env or {})},
        cwd=cwd,
        timeout=timeout,
    )


def make_relief(
    depth: np.ndarray,
    *,
    color: np.ndarray | None = None,
    origin=(-1.0, -1.0, 0.0),
    u=(2.0, 0.0, 0.0),
    v=(0.0, 2.0, 0.0),
    d=(0.0, 0.0, -0.3),
    thr: float = np.inf,
) -> Relief:
    depth = np.asarray(depth, np.float32)
    h, w = depth.shape
    if color is None:
        rng = np.random.default_rng(1)
        color = np.round(rng.random((h, w, 3)) * 255) / 255
    return Relief(
        color=np.asarray(color, np.float32),
        depth=depth,
        origin=np.array(origin, float),
        u_axis=np.array(u, float),
        v_axis=np.array(v, float),
        depth_axis=np.array(d, float),
        join_threshold=thr,
    )


def bumpy_depth(w: int, h: int, spikes: bool = False) -> np.ndarray:
    """Smooth bumps (and optionally tall thin spikes): views of it self-occlude."""
    y, x = np.mgrid[0:h, 0:w] / np.array([h, w])[:, None, None]
    d = 0.5 + 0.4 * np.sin(x * 11.0 + 0.3) * np.cos(y * 7.0)
    if spikes:
        d = np.where(((x * 8) % 1 < 0.15) & ((y * 8) % 1 < 0.15), 0.0, d)
    return np.clip(d, 0.0, 1.0).astype(np.float32)


def hemisphere_face(n: int = 128):
    """An object face seeing a ball of diameter 1 from above: a disc of depth, empty
    outside, joined like an object's faces (slope 3)."""
    yy, xx = (np.mgrid[0:n, 0:n] + 0.5) / n - 0.5
    r2 = xx**2 + yy**2
    mask = r2 < 0.25
    depth = np.where(mask, 0.5 - np.sqrt(np.maximum(0.25 - r2, 0.0)), 0.0)
    rel = make_relief(depth, origin=(-0.5, -0.5, 0.5), u=(1, 0, 0), v=(0, 1, 0), d=(0, 0, -1))
    rel.mask, rel.join_threshold = mask, 3.0 / n
    return rel


def texel_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """World x, y of the texel centres of the default 2×2 quad at origin (−1, −1)."""
    s = (np.arange(n) + 0.5) / n
    t = 1.0 - s
    x, y = np.meshgrid(-1.0 + 2.0 * s, -1.0 + 2.0 * t)
    return x, y


def smooth_relief(n: int = 96):
    x, y = texel_grid(n)
    depth = 0.5 + 0.25 * np.cos(2.2 * x) * np.cos(1.7 * y)
    color = np.stack([0.5 + 0.3 * np.sin(2 * x), 0.5 + 0.3 * np.cos(3 * y), 0.4 + 0.2 * x * y], -1)
    return make_relief(depth.astype(np.float32), color=color, d=(0.0, 0.0, -0.25))


def cam(eye, target=(0, 0, 0), w=160, h=120, fov=50.0) -> Camera:
    return make_camera(
        CameraSpec(
            eye=np.array(eye, float),
            target=np.array(target, float),
            up=np.array([0.0, 0.0, 1.0]),
            fov=fov,
        ),
        w,
        h,
    )


def draw(ctx, reliefs, camera, mode="color", method="offset", **kw):
    r = Renderer(ctx)
    r.set_reliefs(reliefs)
    target = OffscreenTarget(ctx, camera.width, camera.height)
    try:
        return render_frame(
            r, target, camera, LIGHT, RenderSettings(mode=mode, method=method, **kw), BLACK
        )
    finally:
        target.release()
        r.release()


def render_lit(ctx, reliefs, camera, light, env=None, lightmap=None, **settings):
    r = Renderer(ctx)
    r.set_scene(Scene(reliefs=reliefs, environment=env, lightmap=lightmap or LightMapSpec()))
    target = OffscreenTarget(ctx, camera.width, camera.height)
    try:
        return render_frame(r, target, camera, light, RenderSettings(**settings), BLACK)
    finally:
        target.release()
        r.release()


def render_checked(ctx, reliefs: list[Relief], camera: Camera, **settings):
    """Render, and check what every hard case must hold: no NaN or inf in any pre-warped
    map, depth +inf or finite and in front of the eye."""
    r = Renderer(ctx)
    r.set_scene(Scene(reliefs=reliefs))
    target = OffscreenTarget(ctx, camera.width, camera.height)
    try:
        frame = render_frame(r, target, camera, LIGHT, RenderSettings(**settings), BLACK)
        for _, _, warped in r.last_warps:
            for plane in warped.planes:
                assert np.isfinite(plane).all(), "a pre-warped map holds NaN or inf"
        d = frame.eye_depth
        assert not np.isnan(d).any()
        assert (d[np.isfinite(d)] > 0).all()
        return frame
    finally:
        target.release()
        r.release()


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def interior(mask: np.ndarray, r: int = 1) -> np.ndarray:
    """Pixels whose (2r+1)² neighbourhood is all inside the mask."""
    m = np.pad(mask, r)
    out = np.ones_like(mask)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out &= m[dy : dy + mask.shape[0], dx : dx + mask.shape[1]]
    return out


def dilate(m: np.ndarray, r: int) -> np.ndarray:
    """A boolean image grown by r pixels in every direction (a (2r+1)² square), no wrap."""
    h, w = m.shape
    padded = np.pad(m, r)
    out = np.zeros_like(m)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= padded[dy : dy + h, dx : dx + w]
    return out


# --- the kernel alone --------------------------------------------------------------------


# A few eyes of every kind: oblique, from above, near edge-on, low, from afar.
EYES = [(0.4, -2.5, 1.5), (0.1, 0.2, 0.8), (3.0, -0.2, 0.3), (-0.3, 0.25, 0.05), (-4, 3, 0.4)]


def prewarp_alone(relief, eye, thr=np.inf, tables=False, cull=True, order="auto"):
    """A relief's offset map by the two passes alone (no rescue of what pass 1 loses), for
    an eye: (its FaceWarp, the (Hc, Wc, 4) map)."""
    fw = face_warp(relief, np.asarray(eye, float), cull=cull)
    assert fw is not None
    table = depth_table(fw.coeffs) if tables else None
    pw = Prewarper(offset_samples(relief.depth), 2, [[0, 1, 2, COVERAGE]])
    return fw, pw.run(fw, thr, table, order, rescue=False).plane(0)
