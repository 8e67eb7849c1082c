"""Image files through OpenImageIO: reading any format it knows, writing atomically.

Reading returns float32 H×W×C arrays (top row first) and whether the stored
format was floating point (float colour is linear light, integer colour is sRGB).
Writing goes to a temporary file beside the target and is renamed into place, so
a failed run never leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from relief_core.errors import InputError

_FLOAT_TYPES = {"half", "float", "double"}


@dataclass(frozen=True)
class Image:
    pixels: np.ndarray  # float32, H×W×C; integer formats normalised to [0, 1]
    is_float: bool  # stored as floating point (linear), not integer (sRGB-encoded)
    bits: int  # bits per channel as stored


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """The C libraries' own stderr (libpng prints "libpng error: ..." before OIIO returns
    the same message) silenced: the error reaches the user once, in our one line."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # (no real stderr: nothing to silence)
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def read_image(path: str | os.PathLike[str]) -> Image:
    """Read an image; raise InputError naming the file if it cannot be read."""
    p = Path(path)
    if not p.is_file():
        raise InputError(str(p), "no such file")
    with _quiet_stderr():
        inp = oiio.ImageInput.open(str(p))
        if inp is None:
            raise InputError(str(p), f"not a readable image ({_oiio_error()})")
        try:
            spec = inp.spec()
            if spec.width <= 0 or spec.height <= 0 or spec.nchannels <= 0:
                raise InputError(str(p), f"empty image ({spec.width}x{spec.height})")
            fmt = str(spec.format)
            pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
            if pixels is None:
                raise InputError(str(p), f"truncated or corrupt image ({_oiio_error(inp)})")
        finally:
            inp.close()
    arr = np.ascontiguousarray(np.asarray(pixels, dtype=np.float32))
    if arr.ndim == 2:
        arr = arr[:, :, None]
    return Image(pixels=arr, is_float=fmt in _FLOAT_TYPES, bits=spec.format.size() * 8)


def _oiio_error(obj: object | None = None) -> str:
    msg = ""
    if obj is not None and hasattr(obj, "geterror"):
        msg = obj.geterror()
    msg = msg or oiio.geterror()
    return " ".join(msg.split()) or "unknown format"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_image(path: str | os.PathLike[str], pixels: np.ndarray, *, dtype: str = "auto") -> None:
    """Write H×W×C (or H×W) pixels, top row first, atomically.

    ``dtype``: "uint8", "uint16", "float" or "auto" (float for .exr, else uint8).
    Values are clipped to [0, 1] for integer formats.
    """
    p = Path(path)
    arr = np.asarray(pixels)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    h, w, c = arr.shape
    if dtype == "auto":
        dtype = "float" if p.suffix.lower() in {".exr", ".hdr"} else "uint8"
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(str(p), "the folder does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(str(p), "the folder is not writable")
    if dtype == "float":
        data = np.ascontiguousarray(arr, dtype=np.float32)
    else:
        scale = 255.0 if dtype == "uint8" else 65535.0
        np_type = np.uint8 if dtype == "uint8" else np.uint16
        data = np.ascontiguousarray(np.round(np.clip(arr, 0.0, 1.0) * scale).astype(np_type))
    spec = oiio.ImageSpec(w, h, c, dtype)
    if c == 1:
        spec.channelnames = ("Y",)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=p.suffix, dir=parent)
    os.close(fd)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise InputError(str(p), f"cannot write this image format ({_oiio_error()})")
        ok = out.open(tmp, spec) and out.write_image(data)
        out.close()
        if not ok:
            raise InputError(str(p), f"cannot write ({_oiio_error(out)})")
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | os.PathLike[str], text: str | bytes) -> None:
    """Write an output (JSON, CSV, an encoded plot) atomically, like the images: all of it
    or nothing."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=p.suffix, dir=parent)
    data = text.encode("utf-8") if isinstance(text, str) else text
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
