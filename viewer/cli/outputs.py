"""What a command writes: output paths checked before any work, JSON, and a progress bar
on stderr."""

from __future__ import annotations

import json
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from relief_core.errors import InputError


def folder_of(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} {path}", f"the folder {parent} does not exist")


def check_output(path: Path, option: str) -> None:
    """An image output: not a folder, in a folder that exists, a suffix OIIO can write."""
    import OpenImageIO as oiio

    if path.is_dir():
        raise InputError(f"{option} {path}", "is a folder, not a file")
    folder_of(path, option)
    if oiio.ImageOutput.create(str(path)) is None:
        oiio.geterror()  # consumed: OIIO would print it again at exit
        raise InputError(f"{option} {path}", f"cannot write images with suffix {path.suffix!r}")


def write_json(path: Path, data: dict[str, object]) -> None:
    from relief_core.imageio import write_text

    write_text(path, json.dumps(data, indent=2) + "\n")


class Progress:
    """A tqdm bar on stderr fed by the tools' ``(done, total[, label])`` callbacks; quiet
    when stderr is not a terminal (CI logs stay clean)."""

    def __init__(self, what: str = "") -> None:
        self.what = what
        self._bar: Any = None

    def __call__(self, done: int, total: int, label: str = "") -> None:
        from tqdm import tqdm

        if self._bar is None or self._bar.total != total:
            self.close()
            self._bar = tqdm(
                total=total,
                desc=self.what,
                file=sys.stderr,
                disable=not sys.stderr.isatty(),
                leave=False,
                dynamic_ncols=True,
            )
        self._bar.update(done - self._bar.n)
        if label:
            self._bar.set_postfix_str(label[:40], refresh=False)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


# What the first frame does that takes long: numba compiles the pre-warp kernels for this
# machine the first time they run after an install (about a minute on 2 cores; cached
# after), and a silent minute looks like a hang.
FIRST_FRAME_NOTICE = (
    "compiles the pre-warp kernels for this machine (after an install or an update: about a "
    "minute, once; cached after)"
)


@contextmanager
def slow_first_frame(command: str, after_s: float = 3.0) -> Iterator[None]:
    """Say on stderr why, once the block has run ``after_s`` seconds (then it is not a warm
    start); nothing when it ends sooner."""
    timer = threading.Timer(
        after_s,
        lambda: print(
            f"{command}: the first frame {FIRST_FRAME_NOTICE}…", file=sys.stderr, flush=True
        ),
    )
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
