"""Levels of detail: a relief's pyramid, and the level a view needs.

A face far away or seen small covers fewer pixels than it has texels, and the CPU pre-warp
costs its texels: each face is pre-warped from the level of its pyramid at which its
canvas has about one texel a pixel (``level_for``). Level k has ⌈W/2^k⌉ × ⌈H/2^k⌉ texels over
the same quad; only the pre-warp reads it — the offset map's coordinates are normalised,
so the dependent reads still sample the full maps (mip-mapped), and on a relief quad the
refinement still steps against the full height field, from the coarser guess.

Level k + 1 is made from level k (``coarser``): each texel is the surface of level k at
its centre — bilinear between the four nearest texels of the sheet the nearest of them is
on (those within the joining threshold of its depth, and holding surface), so that a
coarse sample never floats between two sheets across a step; it holds surface where all
four do, so that a surface's edge errs inward, where a contour ray finds it in the full
resolution. (The rules measured against it: docs/speed.md, "Levels of detail".)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from relief_core.scene import Relief

MAX_LEVEL = 5
MIN_TEXELS = 8  # no level is coarser than this many texels along its shorter side
RULES = ("sheet", "bilinear", "nearest", "min", "any")  # how a coarser level's depth is made
# The joining threshold (in d) of each next level. The same slope in texels twice as wide
# would be 2; at 2 a step between one and two thresholds deep is joined into a skin (the
# figure's collar drawn over its rod from level 1), at 1.5 a steep continuous slope still
# joins: measured on the figure and the blob from two and four times their distance.
THRESHOLD_GROWTH = 1.5


def coarser(relief: Relief, rule: str = "sheet") -> Relief:
    """The relief at half its resolution (rounded up), over the same quad. ``rule``: how a
    coarse texel's depth comes from the finer ones — "sheet" (the default: bilinear within
    the nearest texel's sheet; surface only where all four taps hold it), "bilinear"
    (across everything), "nearest" (the nearest texel), "min" (the shallowest of the four),
    "any" (the nearest tap that holds surface)."""
    h, w = relief.depth.shape
    w2, h2 = max(1, math.ceil(w / 2)), max(1, math.ceil(h / 2))
    x0, fx = _taps(w, w2)
    y0, fy = _taps(h, h2)
    xs = (x0, np.minimum(x0 + 1, w - 1))
    ys = (y0, np.minimum(y0 + 1, h - 1))
    mask = np.ones((h, w), bool) if relief.mask is None else relief.mask
    # The four taps of each coarse texel, (4, h2, w2): depth, surface, bilinear weight.
    d = np.stack([relief.depth[np.ix_(y, x)] for y in ys for x in xs])
    m = np.stack([mask[np.ix_(y, x)] for y in ys for x in xs])
    wx = (1.0 - fx, fx)
    wy = (1.0 - fy, fy)
    wts = np.stack([np.outer(wy[a], wx[b]) for a in (0, 1) for b in (0, 1)])
    near = np.argmax(wts, axis=0)  # the nearest tap (bilinear's largest weight)
    if rule == "any":  # the nearest tap holding surface, where any does
        near = np.argmax(np.where(m, wts, -1.0), axis=0)
    d_near = np.take_along_axis(d, near[None], 0)[0]
    covered = np.take_along_axis(m, near[None], 0)[0]
    if rule == "sheet":
        # Surface only where all four taps hold it: a coarse texel at a surface's edge would
        # carry it up to a fine texel past its end (its nearest tap's), and a pixel whose
        # canvas texels are all covered casts no contour ray to find the true edge in the
        # full-resolution depth; short of it, the ray does. The figure at twice its distance
        # from level 1: 373 -> 178 pixels drawn beyond the mesh's over six views, colour
        # 31.9 -> 34.2 dB (docs/speed.md, "Levels of detail").
        covered &= m.all(axis=0)
    if rule == "nearest":
        use = np.zeros_like(m)
        np.put_along_axis(use, near[None], True, 0)
    elif rule == "bilinear":
        use = m
    elif rule == "min":
        shallow = np.argmin(np.where(m, d, np.inf), axis=0)
        use = np.zeros_like(m)
        np.put_along_axis(use, shallow[None], True, 0)
    else:  # "sheet", "any"
        use = m & (np.abs(d - d_near[None]) <= relief.join_threshold)
    weights = np.where(use, wts, 0.0)
    total = weights.sum(axis=0)
    weights = weights / np.where(total > 0, total, 1.0)[None]
    depth = np.where(covered, (weights * d).sum(axis=0), 0.0).astype(np.float32)

    def resample(image: np.ndarray | None) -> np.ndarray | None:
        if image is None:
            return None
        taps = np.stack([image[np.ix_(y, x)] for y in ys for x in xs])
        return np.ascontiguousarray((weights[..., None] * taps).sum(axis=0), np.float32)

    normal = resample(relief.normal)
    if normal is not None:  # stored as 0.5 n + 0.5: renormalise the mean
        n = normal * 2.0 - 1.0
        n /= np.maximum(np.linalg.norm(n, axis=2, keepdims=True), 1e-12)
        normal = (0.5 * n + 0.5).astype(np.float32)
    return dataclasses.replace(
        relief,
        color=resample(relief.color),
        depth=np.clip(depth, 0.0, 1.0),
        normal=normal,
        mask=None if relief.mask is None else covered,
        join_threshold=relief.join_threshold * THRESHOLD_GROWTH,
        edge_reach=None,  # (in the full resolution's texels, where the contours are found)
    )


def _taps(n: int, n2: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of n2 coarse texel centres over n fine texels, the fine texel at or left of
    it (clamped) and the fraction toward the next one."""
    x = (np.arange(n2) + 0.5) * n / n2 - 0.5
    x = np.clip(x, 0.0, n - 1.0)
    x0 = np.minimum(np.floor(x).astype(int), n - 1)
    return x0, x - x0


def levels(relief: Relief) -> int:
    """How many levels below the relief's own its pyramid has (0: none)."""
    small = min(relief.size)
    return max(0, min(MAX_LEVEL, int(math.floor(math.log2(max(small, 1) / MIN_TEXELS)))))


def level_for(texels: float, pixels: float, top: int, density: float = 1.0) -> int:
    """The coarsest level whose canvas keeps at least ``density`` texels a pixel (averaged
    over the canvas): the level-0 canvas has ``texels`` over ``pixels`` on screen, and each
    level a quarter of the texels. At most ``top``; 0 where the canvas reaches the eye."""
    if pixels <= 0.0 or texels <= 0.0:
        return 0
    ratio = texels / pixels / density
    return max(0, min(top, int(math.floor(0.5 * math.log2(max(ratio, 1.0))))))
