"""The command line's argument types: each parses one value and checks its range, so a
bad value is one line naming the option."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

MAX_SIZE = 8192


def ranged(
    kind: type[int] | type[float], lo: float, hi: float, *, open_ends: bool = False
) -> Callable[[str], Any]:
    """An argument type: a whole number (``int``) or a number (``float``) in [lo, hi]
    (strictly between them with ``open_ends``; ``math.inf`` for no upper bound)."""
    what = "a whole number" if kind is int else "a number"
    if open_ends:
        where = f"strictly between {lo:g} and {hi:g}"
    elif hi == math.inf:
        where = f">= {lo:g}"
    else:
        where = f"in {lo:g}..{hi:g}" if kind is int else f"in [{lo:g}, {hi:g}]"

    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        inside = lo < v < hi if open_ends else lo <= v <= hi
        if not inside:
            raise argparse.ArgumentTypeError(f"must be {where}, got {text!r}")
        return v

    parse.__name__ = f"{kind.__name__} {where}"  # argparse names the type in some errors
    return parse


def vec3(text: str) -> np.ndarray:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z like 0,-3,2, got {text!r}")
    if any(abs(v) > 1e9 for v in vals):
        raise argparse.ArgumentTypeError(f"components must lie within ±1e9, got {text!r}")
    return np.array(vals, dtype=np.float64)


def size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 512x512, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"each side must lie in 1..{MAX_SIZE}, got {text!r}")
    return w, h


def samples(text: str) -> int:
    from relief_core.render.offscreen import MAX_SAMPLES

    v = ranged(int, 1, 16)(text)
    if v not in (1, 2, 4, 8, 16) or v > MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"expected 1, 2, 4, 8 or 16, got {text!r}")
    return int(v)


def layers(text: str) -> int | None:
    """``auto`` (None) or a whole number of layers per face."""
    from relief_core.scene import MAX_LAYERS

    if text.strip().lower() == "auto":
        return None
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected auto or a whole number, got {text!r}") from None
    if not 1 <= v <= MAX_LAYERS:
        raise argparse.ArgumentTypeError(f"must be auto or in 1..{MAX_LAYERS}, got {text!r}")
    return v


def reuse(text: str) -> float | str:
    """``off``, or how far (pixels) a face's points may be drawn from where a fresh warp
    would draw them before it re-warps."""
    if text.strip().lower() == "off":
        return "off"
    return ranged(float, 0.0, 64.0)(text)


def sphere_count(text: str) -> int:
    """Directions of a view sphere: at least the view cube's 26, which come first."""
    from relief_core.tools.viewsphere import CUBE_DIRECTIONS

    v = ranged(int, 1, 1000)(text)
    if v < CUBE_DIRECTIONS:
        raise argparse.ArgumentTypeError(
            f"must lie in {CUBE_DIRECTIONS}..1000 (the view cube's directions come first), "
            f"got {text!r}"
        )
    return int(v)


fov = ranged(float, 0.0, 180.0, open_ends=True)


runs = ranged(int, 1, 1_000_000)


frames = ranged(int, 1, 100_000_000)
