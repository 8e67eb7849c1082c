"""Shared fixtures. GL comes from Mesa llvmpipe through EGL, pinned for reproducible pixels."""

from __future__ import annotations

import os
import select
import subprocess
from collections.abc import Iterator

from helpers import ENV, IN_CI, need_tool
from warm_kernels import cache_is_current, warm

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


def pytest_sessionstart(session: pytest.Session) -> None:
    """In the first process, before the others start (xdist starts them after this hook):
    numba's cache filled once (warm_kernels.py), not by every process at the same time."""
    if not hasattr(session.config, "workerinput") and not cache_is_current():
        warm(ENV)


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto`` (pyproject.toml): a process a core, at most four. Each holds a GL context
    and llvmpipe's and numba's threads; more than four only contend here."""
    return max(1, min(4, os.cpu_count() or 1))


def _xvfb(screen: str, *extra: str) -> tuple[subprocess.Popen, str]:
    """An Xvfb server of its own, started; it picks a free display number itself and says
    which (-displayfd), so that the suite's parallel processes never race for one."""
    need_tool("Xvfb")
    read, write = os.pipe()
    proc = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", screen, "-nolisten", "tcp", *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(write,),
    )
    os.close(write)
    with os.fdopen(read) as said:  # (written once the server accepts connections)
        ready = select.select([said], [], [], 30)[0]
        number = said.readline().strip() if ready else ""
    if not number.isdigit():
        proc.kill()
        pytest.fail(f"Xvfb did not start (exit status {proc.wait(10)})")
    return proc, f":{number}"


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
