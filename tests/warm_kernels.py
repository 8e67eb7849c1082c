"""The numba kernels compiled once, before the suite's processes start (conftest.py).

On a fresh clone nothing is in numba's disk cache, and each test process and each command
line a test runs would compile the same kernels side by side: about a minute of one core
each, several times over on two cores. Three small renders of the bundled scene compile
every kernel the suite runs (the offset map's warp, its rescue and step brims; the
software method's colour and colour-and-normal warps) into the cache, two at a time, and
everything after loads them. On a fresh clone here (2 cores) the suite took 10–12 minutes
without this and 9¼ with it (80 s of them compiling). A warm cache makes it a few seconds;
a cache newer than the kernels' sources makes it nothing.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import relief_core
from relief_core.tools import paths

# (method, mode): together they reach every channel count the walkers are compiled for.
RENDERS = [("offset", "normal"), ("software", "normal"), ("software", "color")]
# Each source's kernels whose cache the renders write: the passes of each channel count
# (with their walkers) and the brims.
KERNELS = {
    "kernels.py": [
        f"kernels.passes.locals.pass_{p}_c{c}-" for p in ("rows", "columns") for c in (3, 4, 7)
    ],
    "step_brims.py": ["step_brims.brims-"],
}


def cache_is_current() -> bool:
    """Each of those kernels has a cache index newer than its source (numba keys its cache
    on the source's time stamp: an older index is stale, and recompiled on first use)."""
    root = Path(relief_core.__file__).parent
    for source, kernels in KERNELS.items():
        stamp = (root / source).stat().st_mtime
        for kernel in kernels:
            indexes = (root / "__pycache__").glob(f"{kernel}*.nbi")
            if max((i.stat().st_mtime for i in indexes), default=0.0) < stamp:
                return False
    return True


def warm(env: dict[str, str]) -> None:
    """Run the renders, two at a time, the next as soon as either ends. Best effort: a
    failing render (no OpenGL here, say) leaves the kernels to compile where the tests
    first need them, and the tests say why."""
    with tempfile.TemporaryDirectory(prefix="relief-warm-") as tmp:
        waiting = [_command(method, mode, Path(tmp)) for method, mode in RENDERS]
        running: list[subprocess.Popen[bytes]] = []
        deadline = time.monotonic() + 600
        while (waiting or running) and time.monotonic() < deadline:
            running = [p for p in running if p.poll() is None]
            while waiting and len(running) < 2:
                running.append(
                    subprocess.Popen(
                        waiting.pop(0),
                        env=env,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
                )
            time.sleep(0.2)
        for proc in running:
            proc.kill()


def _command(method: str, mode: str, out: Path) -> list[str]:
    return [
        *(sys.executable, "-m", "viewer.cli", "render", str(paths.DEFAULT_SCENE)),
        *("--size", "64x48", "--method", method, "--mode", mode),
        *("--out", str(out / f"{method}-{mode}.png")),
    ]
