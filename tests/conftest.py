"""Shared fixtures. GL comes from Mesa llvmpipe through EGL, pinned for reproducible pixels."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")

import numpy as np
import pytest

from relief_core.scene import Relief
from relief_core.tools import paths

IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}
COURTYARD = paths.SCENES["courtyard"]


@pytest.fixture(scope="session")
def gl_ctx():  # type: ignore[no-untyped-def]
    from relief_core.render import NoGLError, create_context

    try:
        ctx = create_context()
    except NoGLError as e:
        if IN_CI:
            raise
        pytest.skip(f"no headless OpenGL here: {e}")
    yield ctx
    ctx.release()


def make_relief(
    depth: np.ndarray,
    *,
    color: np.ndarray | None = None,
    origin=(-1.0, -1.0, 0.0),
    u=(2.0, 0.0, 0.0),
    v=(0.0, 2.0, 0.0),
    d=(0.0, 0.0, -0.3),
    thr: float = np.inf,
) -> Relief:  # type: ignore[no-untyped-def]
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


def dilate(m: np.ndarray, r: int) -> np.ndarray:
    """A boolean image grown by r pixels in every direction (a (2r+1)² square), no wrap."""
    h, w = m.shape
    padded = np.pad(m, r)
    out = np.zeros_like(m)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= padded[dy : dy + h, dx : dx + w]
    return out


def need_tool(tool: str) -> None:
    """Skip without a tool outside CI; in CI (.ci/run installs it) its absence fails."""
    if shutil.which(tool) is None:
        if IN_CI:
            pytest.fail(f"{tool} is required in CI (.ci/run installs it)")
        pytest.skip(f"{tool} is not installed (Debian: apt-get install {tool.lower()})")


@pytest.fixture(scope="session")
def display() -> Iterator[str]:
    """An Xvfb server of its own on a free display number."""
    need_tool("Xvfb")
    n = next(
        n
        for n in range(91, 400)
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists()
    )
    proc = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 15
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if time.time() > deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail(f"Xvfb :{n} did not start")
        time.sleep(0.05)
    yield f":{n}"
    proc.terminate()
    proc.wait(10)
