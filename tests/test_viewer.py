"""The Viewer object on a real window under Xvfb: scene loading from the panel or a dropped
file, a minimised (0×0) window, screenshots. Each check runs in its own process
(tests/viewer_checks.py): GLX windows and the suite's EGL context must not share one."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from viewer_checks import CHECKS

pytestmark = pytest.mark.window
CHECKER = Path(__file__).with_name("viewer_checks.py")


HIDPI = {"the_panel_fits_at_a_content_scale_of_2"}  # checks on the 192-dpi display


@pytest.mark.parametrize("check", sorted(set(CHECKS) - HIDPI))
def test_viewer(display: str, tmp_path: Path, check: str) -> None:
    _run(display, tmp_path, check)


@pytest.mark.parametrize("check", sorted(HIDPI))
def test_viewer_at_a_content_scale_of_2(hidpi_display: str, tmp_path: Path, check: str) -> None:
    _run(hidpi_display, tmp_path, check)


def _run(display: str, tmp_path: Path, check: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
    env.update(DISPLAY=display, GALLIUM_DRIVER="llvmpipe")
    r = subprocess.run(
        [sys.executable, str(CHECKER), check, str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
