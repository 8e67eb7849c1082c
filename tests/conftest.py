"""Shared fixtures. GL comes from Mesa llvmpipe through EGL, pinned for reproducible pixels."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

from helpers import IN_CI, need_tool

os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")
# A uniform no shader declares is a misspelling: an error in tests (render/programs.py).
os.environ["RELIEF_STRICT_UNIFORMS"] = "1"

import pytest


@pytest.fixture(scope="session")
def gl_ctx():
    from relief_core.render import NoGLError, create_context

    try:
        ctx = create_context()
    except NoGLError as e:
        if IN_CI:
            raise
        pytest.skip(f"no headless OpenGL here: {e}")
    yield ctx
    ctx.release()


def _xvfb(screen: str, *extra: str) -> tuple[subprocess.Popen, str]:
    """An Xvfb server of its own on a free display number, started."""
    need_tool("Xvfb")
    n = next(
        n
        for n in range(91, 400)
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists()
    )
    proc = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", screen, "-nolisten", "tcp", *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 15
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if time.time() > deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail(f"Xvfb :{n} did not start")
        time.sleep(0.05)
    return proc, f":{n}"


@pytest.fixture(scope="session")
def display() -> Iterator[str]:
    """An Xvfb server of its own, at 96 dpi."""
    proc, name = _xvfb("1280x1024x24")
    yield name
    proc.terminate()
    proc.wait(10)


@pytest.fixture(scope="session")
def hidpi_display() -> Iterator[str]:
    """An Xvfb server whose screen is at 192 dpi, as a 4K laptop at 200 %: Xft.dpi merged
    into its resources (the server kept from resetting, or they go when xrdb disconnects),
    from which GLFW reports a content scale of 2."""
    need_tool("xrdb", "x11-xserver-utils")
    proc, name = _xvfb("2600x1700x24", "-noreset")
    subprocess.run(
        ["xrdb", "-merge"], input="Xft.dpi: 192\n", text=True, env={**os.environ, "DISPLAY": name},
        check=True, timeout=30,
    )  # fmt: skip
    yield name
    proc.terminate()
    proc.wait(10)
