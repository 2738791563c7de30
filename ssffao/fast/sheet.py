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
from ..geometry import HULL_TOL

__all__ = ["sheet_param", "sample_sheet", "on_hull"]


def sheet_param(depth, perspective: bool) -> np.ndarray:
    """The kernels' ``q`` buffer (C-contiguous float64)."""
    d = np.asarray(depth, np.float64)
    if perspective:
        q = 1.0 / d
    else:
        q = np.where(np.isfinite(d), d, -1.0)
    return np.ascontiguousarray(q)


@numba.njit(inline="always", **JIT)
def on_hull(u, v, h, w):
    """``(u, v)`` lies in the hull of the pixel centres of an ``h x w`` buffer, with the
    slack :data:`~ssffao.geometry.HULL_TOL`."""
    lo = 0.5 - HULL_TOL
    return u >= lo and v >= lo and u <= w - lo and v <= h - lo


@numba.njit(inline="always", **JIT)
def sample_sheet(q, persp, u, v):
    """Depth of the sheet at screen point ``(u, v)``, ``inf`` for sky / outside."""
    h, w = q.shape
    x = u - 0.5
    y = v - 0.5
    tol = HULL_TOL
    if not on_hull(u, v, h, w):
        return math.inf
    on_col = abs(x - round(x)) <= tol          # as in the reference: an edge point
    on_row = abs(y - round(y)) <= tol          # depends on the edge's own vertices only
    on_dia = abs((x - y) - round(x - y)) <= tol
    if on_col:
        x = float(round(x))
    if on_row:
        y = float(round(y))
    c0 = min(max(int(math.floor(x)), 0), w - 2)
    r0 = min(max(int(math.floor(y)), 0), h - 2)
    fx = x - c0
    fy = y - r0
    if on_col or on_row:
        ca = c0 + 1 if fx > 0.5 else c0        # the column / row the point is on
        ra = r0 + 1 if fy > 0.5 else r0
        if on_col and on_row:
            qs = q[ra, ca]
            if not (qs > 0.0):
                return math.inf
        elif on_col:
            qa, qb = q[r0, ca], q[r0 + 1, ca]
            if not (qa > 0.0 and qb > 0.0):
                return math.inf
            qs = (1.0 - fy) * qa + fy * qb
        else:
            qa, qb = q[ra, c0], q[ra, c0 + 1]
            if not (qa > 0.0 and qb > 0.0):
                return math.inf
            qs = (1.0 - fx) * qa + fx * qb
    elif on_dia:
        qa, qb = q[r0, c0], q[r0 + 1, c0 + 1]
        if not (qa > 0.0 and qb > 0.0):
            return math.inf
        qs = (1.0 - fy) * qa + fy * qb
    elif fx >= fy:
        q00 = q[r0, c0]
        q11 = q[r0 + 1, c0 + 1]
        q01 = q[r0, c0 + 1]
        if not (q00 > 0.0 and q01 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fx * (q01 - q00) + fy * (q11 - q01)
    else:
        q00 = q[r0, c0]
        q11 = q[r0 + 1, c0 + 1]
        q10 = q[r0 + 1, c0]
        if not (q00 > 0.0 and q10 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fy * (q10 - q00) + fx * (q11 - q10)
    if persp:
        return 1.0 / qs
    return qs
