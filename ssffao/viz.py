"""Pictures of G-buffers for people: depth and normals as images in [0, 1]."""

from __future__ import annotations

import numpy as np

__all__ = ["depth_image", "normals_image"]


def depth_image(depth) -> np.ndarray:
    """Near = light, far = dark (inverse depth, normalised), sky black."""
    d = np.asarray(depth, np.float64)
    finite = np.isfinite(d)
    out = np.zeros(d.shape)
    if finite.any():
        inv = 1.0 / d[finite]
        lo, hi = inv.min(), inv.max()
        out[finite] = 0.1 + 0.9 * (inv - lo) / (hi - lo) if hi > lo else 1.0
    return out


def normals_image(normals) -> np.ndarray:
    """View-space normals mapped from [-1, 1] to [0, 1] (RGB = xyz); sky black."""
    n = np.asarray(normals, np.float64)
    out = (n + 1) / 2
    out[~np.any(n != 0, axis=-1)] = 0.0
    return out
