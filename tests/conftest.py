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
