"""Stage 1 (input) for the fast path: the same receivers as the reference (NumPy; no hot
loop here), packed as contiguous arrays for the kernels."""

from __future__ import annotations

import numpy as np

from ..reference.receivers import Receivers, receivers  # noqa: F401 (same API)

__all__ = ["Receivers", "receivers", "packed"]


def packed(rec: Receivers):
    """``(u, v, depth, normal)`` as C-contiguous float64 arrays."""
    return (np.ascontiguousarray(rec.u, np.float64), np.ascontiguousarray(rec.v, np.float64),
            np.ascontiguousarray(rec.depth, np.float64),
            np.ascontiguousarray(rec.normal, np.float64))
