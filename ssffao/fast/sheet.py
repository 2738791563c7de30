"""The sheet sampler of :mod:`ssffao.geometry` as a Numba device function.

The buffer is passed as ``q``: ``1/d`` under perspective, ``d`` for orthographic, and
``0`` (perspective) or ``-1`` (orthographic) for sky, so "valid" is just ``q > 0`` at the
three vertices of the triangle.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT

__all__ = ["sheet_param", "sample_sheet"]


def sheet_param(depth, perspective: bool) -> np.ndarray:
    """The kernels' ``q`` buffer (C-contiguous float64)."""
    d = np.asarray(depth, np.float64)
    if perspective:
        q = 1.0 / d
    else:
        q = np.where(np.isfinite(d), d, -1.0)
    return np.ascontiguousarray(q)


@numba.njit(inline="always", **JIT)
def sample_sheet(q, persp, u, v):
    """Depth of the sheet at screen point ``(u, v)``, ``inf`` for sky / outside."""
    h, w = q.shape
    x = u - 0.5
    y = v - 0.5
    tol = 1e-9  # as in the reference: rounding must not push edge samples out
    if not (x >= -tol and y >= -tol and x <= w - 1 + tol and y <= h - 1 + tol):
        return math.inf
    c0 = min(max(int(math.floor(x)), 0), w - 2)
    r0 = min(max(int(math.floor(y)), 0), h - 2)
    fx = x - c0
    fy = y - r0
    q00 = q[r0, c0]
    q11 = q[r0 + 1, c0 + 1]
    if fx >= fy:
        q01 = q[r0, c0 + 1]
        if not (q00 > 0.0 and q01 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fx * (q01 - q00) + fy * (q11 - q01)
    else:
        q10 = q[r0 + 1, c0]
        if not (q00 > 0.0 and q10 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fy * (q10 - q00) + fx * (q11 - q10)
    if persp:
        return 1.0 / qs
    return qs
