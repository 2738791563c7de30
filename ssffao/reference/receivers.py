"""Stage 1: input. The receivers of a G-buffer and their geometry.

Receivers are the inner (non-guard-band), non-sky pixels. Every pixel of the buffer,
guard band included, may occlude them; sky pixels neither receive nor occlude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gbuffer import GBuffer

__all__ = ["Receivers", "receivers"]


@dataclass
class Receivers:
    """Flattened receiver arrays (``n`` receivers).

    Attributes
    ----------
    rows, cols : ndarray of int, shape (n,)
        Pixel indices in the whole buffer.
    u, v : ndarray of float, shape (n,)
        Pixel-centre screen coordinates (``c + 0.5``, ``r + 0.5``).
    depth : ndarray of float, shape (n,)
    normal : ndarray of float, shape (n, 3)
        View-space unit normals (given or reconstructed).
    """

    rows: np.ndarray
    cols: np.ndarray
    u: np.ndarray
    v: np.ndarray
    depth: np.ndarray
    normal: np.ndarray

    def __len__(self):
        return len(self.rows)

    def scatter(self, values, gbuffer: GBuffer, fill=0.0) -> np.ndarray:
        """Place per-receiver ``values`` into an inner-size image (``fill`` elsewhere)."""
        out = np.full(gbuffer.inner_shape, fill, dtype=np.float64)
        out[self.rows - gbuffer.gy, self.cols - gbuffer.gx] = values
        return out


def receivers(gbuffer: GBuffer) -> Receivers:
    """The inner non-sky pixels of ``gbuffer`` with depth and normal."""
    rs, cs = gbuffer.inner
    mask = np.zeros(gbuffer.shape, bool)
    mask[rs, cs] = True
    mask &= np.isfinite(gbuffer.depth)
    rows, cols = np.nonzero(mask)
    normals = gbuffer.view_normals()
    return Receivers(rows, cols, cols + 0.5, rows + 0.5,
                     gbuffer.depth[rows, cols].astype(np.float64), normals[rows, cols])
