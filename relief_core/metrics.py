"""Error measures between two renders of one view (a method against its ground truth)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class Comparison:
    color_rmse: float  # 0..255, over the union of coverage
    psnr: float  # dB, over the union of coverage (inf when identical)
    depth_rmse: float  # world units, where both have surface
    silhouette: float  # |A xor B| / |A ∪ B|
    holes: int  # pixels the reference covers and the method does not, inside the method's cover
    pixels: int  # the union

    def as_json(self) -> dict[str, float | int]:
        return {
            k: (None if isinstance(v, float) and not np.isfinite(v) else v)
            for k, v in asdict(self).items()
        }

    def line(self) -> str:
        return (
            f"colour RMSE {self.color_rmse:.2f}/255, PSNR {self.psnr:.1f} dB, depth RMSE "
            f"{self.depth_rmse:.5f}, silhouette mismatch {100 * self.silhouette:.2f} %, "
            f"holes {self.holes} (over {self.pixels} pixels)"
        )


def compare(
    color_a: np.ndarray, depth_a: np.ndarray, color_b: np.ndarray, depth_b: np.ndarray
) -> Comparison:
    """A (the method) against B (the reference): H×W×3 uint8 colours, H×W eye depths
    (+inf where empty)."""
    ca, cb = np.isfinite(depth_a), np.isfinite(depth_b)
    union, both = ca | cb, ca & cb
    diff = color_a.astype(np.float64) - color_b.astype(np.float64)
    mse = float(np.mean(diff[union] ** 2)) if union.any() else 0.0
    psnr = float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)
    depth_rmse = (
        float(np.sqrt(np.mean((depth_a[both] - depth_b[both]) ** 2))) if both.any() else 0.0
    )
    silhouette = float(np.sum(ca ^ cb) / max(np.sum(union), 1))
    # A hole: the reference has surface, the method has none, but all four neighbours do.
    m = np.pad(ca, 1)
    surrounded = m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    holes = int(np.sum(cb & ~ca & surrounded))
    return Comparison(
        color_rmse=float(np.sqrt(mse)),
        psnr=psnr,
        depth_rmse=depth_rmse,
        silhouette=silhouette,
        holes=holes,
        pixels=int(np.sum(union)),
    )


def heatmap(
    color_a: np.ndarray,
    depth_a: np.ndarray,
    color_b: np.ndarray,
    depth_b: np.ndarray,
    full_scale: float = 64.0,
) -> np.ndarray:
    """H×W×3 float picture of where A and B differ: the largest channel difference on a
    black → red → yellow → white scale (``full_scale``/255 is white), silhouette mismatch
    in cyan (A only) and blue (B only), surface seen by both and equal in dark grey."""
    ca, cb = np.isfinite(depth_a), np.isfinite(depth_b)
    d = np.abs(color_a.astype(np.float64) - color_b.astype(np.float64)).max(axis=2)
    x = np.clip(d / full_scale, 0.0, 1.0)[..., None]
    ramp = np.concatenate(
        [np.clip(3 * x, 0, 1), np.clip(3 * x - 1, 0, 1), np.clip(3 * x - 2, 0, 1)], axis=2
    )
    out = np.where((ca & cb)[..., None], np.maximum(ramp, 0.12), 0.0)
    out[ca & ~cb] = (0.0, 1.0, 1.0)
    out[cb & ~ca] = (0.2, 0.3, 1.0)
    return out
