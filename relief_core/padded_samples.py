"""The padded samples a relief is pre-warped from: its texels' values at their centres and
a half-texel border ring (``prewarp.padded_positions``), with the contour samples where a
mask ends the surface (``scene.Contour``) and EMPTY depth where there is none."""

from __future__ import annotations

import numpy as np

from relief_core.prewarp import padded_positions
from relief_core.scene import Contour

EMPTY = -1.0  # the depth of a sample where there is no surface (an empty texel)


def masked_depth(depth: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Depth with EMPTY where the mask says there is no surface."""
    return depth if mask is None else np.where(mask, depth, EMPTY).astype(np.float32)


def offset_samples(
    depth: np.ndarray, mask: np.ndarray | None = None, contour: Contour | None = None
) -> np.ndarray:
    """Padded (u_s, v_s, d) samples for the offset map.

    u_s, v_s are normalised texture coordinates (v from the top row) of each sample's
    *position*, so the border samples sit on the quad's edge (u = 0 or 1) while their
    depth is clamped to the edge texel's, as docs/design.md's surface says. Empty texels
    (mask False) get d = EMPTY and are never warped — but those next to surface, which
    hold its contour (``Contour``, the mask's when not given): the depth of the texel they
    border, at the position half a texel from it, where its surface ends (as the border
    samples hold the edge texels' depth; warp them with ``contour_shifts``).
    """
    h, w = depth.shape
    c = contour_of(mask, contour)
    out = np.empty((h + 2, w + 2, 3), np.float32)
    out[:, :, 0] = ((padded_positions(w) + 0.5) / w)[None, :]
    out[:, :, 1] = ((padded_positions(h) + 0.5) / h)[:, None]
    out[:, :, 2] = contour_padded(masked_depth(depth, mask)[:, :, None], mask, c)[:, :, 0]
    if c is not None:
        inner = out[1:-1, 1:-1]
        inner[:, :, 0] += c.shift[:, :, 0] / w
        inner[:, :, 1] += c.shift[:, :, 1] / h
    return out


def contour_of(mask: np.ndarray | None, contour: Contour | None) -> Contour | None:
    """The contour given (a relief's, computed once), else the mask's; None without one."""
    return None if mask is None else (contour or Contour.of(mask))


def contour_padded(
    image: np.ndarray, mask: np.ndarray | None, contour: Contour | None = None
) -> np.ndarray:
    """``edge_padded``, each contour sample (``Contour``, the mask's when not given) holding
    the values of the texel it borders; the border ring the edge texels' own (a contour's
    ring would stand a texel out)."""
    out = edge_padded(image)
    c = contour_of(mask, contour)
    if c is not None:
        out[1:-1, 1:-1] = c.apply(image)
    return out


def contour_shifts(mask: np.ndarray | None, contour: Contour | None = None) -> np.ndarray | None:
    """(H+2, W+2, 2) float32: each padded sample's offset from its grid position (x, y in
    texels) — ±½ for the contour samples of ``contour_padded``, 0 elsewhere; None without a
    mask."""
    c = contour_of(mask, contour)
    if c is None:
        return None
    h, w = c.source.shape
    out = np.zeros((h + 2, w + 2, 2), np.float32)
    out[1:-1, 1:-1] = c.shift
    return out


def edge_padded(image: np.ndarray) -> np.ndarray:
    """(H, W, C) → (H+2, W+2, C), border samples clamped to the edge texels."""
    return np.ascontiguousarray(
        np.pad(image, ((1, 1), (1, 1), (0, 0)), mode="edge"), dtype=np.float32
    )
