"""The sheet sampler of :mod:`ssffao.geometry` as a Numba device function.

The buffer is the sheet parameter ``q`` of :func:`ssffao.geometry.sheet_param` (``1/d``
under perspective, ``d`` for orthographic) with sky stored as ``-1``, so "valid" is just
``q > 0`` at the vertices. The kernels receive it as a ``SheetC`` record: its address
(:mod:`ssffao.fast.memory`), shape and camera kind.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from collections import namedtuple

from ..constants import HULL_TOL
from .config import IR_INLINE, JIT
from .memory import address, load_f64

__all__ = ["SheetC", "kernel_sheet", "sheet_constants", "sample_sheet", "on_hull", "behind_sheet"]

SheetC = namedtuple("SheetC", [
    "q",         # address of the (h, w) float64 sheet parameter, row-major
    "h", "w",    # buffer shape
    "persp",     # perspective (q = 1/d) or orthographic (q = d)
])


def kernel_sheet(depth, perspective: bool) -> np.ndarray:
    """The kernels' ``q`` buffer (C-contiguous float64): ``1/d`` or ``d``, sky ``-1``.

    Finite depths give the values of :func:`ssffao.geometry.sheet_param`; sky differs on
    purpose. The reference leaves sky as ``1/inf = 0`` or ``inf`` and tests the depth
    (``isfinite``) at each vertex; a kernel reads only ``q``, and orthographic sky
    (``inf``) would pass its one-comparison test ``q > 0``, so sky gets a value below
    every valid ``q`` for both camera kinds.
    """
    d = np.asarray(depth, np.float64)
    with np.errstate(divide="ignore"):
        q = 1.0 / d if perspective else d.copy()
    q[~np.isfinite(d)] = -1.0
    return np.ascontiguousarray(q)


def sheet_constants(q: np.ndarray, perspective: bool) -> SheetC:
    """``SheetC`` of a ``q`` buffer of :func:`kernel_sheet` (keep ``q`` alive while it is
    used)."""
    h, w = q.shape
    return SheetC(address(q, np.float64), int(h), int(w), bool(perspective))


@numba.njit(**IR_INLINE)
def on_hull(u, v, h, w):
    """``(u, v)`` lies in the hull of the pixel centres of an ``h x w`` buffer, with the
    slack :data:`~ssffao.geometry.HULL_TOL`."""
    lo = 0.5 - HULL_TOL
    return u >= lo and v >= lo and u <= w - lo and v <= h - lo


@numba.njit(**JIT)
def sample_sheet(sh, u, v):
    """Depth of the sheet ``sh`` at screen point ``(u, v)``, ``inf`` for sky / outside
    (the rules of :func:`ssffao.geometry.sample_sheet`)."""
    h, w = sh.h, sh.w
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
    q = sh.q
    if on_col or on_row:
        ca = c0 + 1 if fx > 0.5 else c0        # the column / row the point is on
        ra = r0 + 1 if fy > 0.5 else r0
        if on_col and on_row:
            qs = load_f64(q, ra * w + ca)
            if not (qs > 0.0):
                return math.inf
        elif on_col:
            qa, qb = load_f64(q, r0 * w + ca), load_f64(q, (r0 + 1) * w + ca)
            if not (qa > 0.0 and qb > 0.0):
                return math.inf
            qs = (1.0 - fy) * qa + fy * qb
        else:
            qa, qb = load_f64(q, ra * w + c0), load_f64(q, ra * w + c0 + 1)
            if not (qa > 0.0 and qb > 0.0):
                return math.inf
            qs = (1.0 - fx) * qa + fx * qb
    elif on_dia:
        qa, qb = load_f64(q, r0 * w + c0), load_f64(q, (r0 + 1) * w + c0 + 1)
        if not (qa > 0.0 and qb > 0.0):
            return math.inf
        qs = (1.0 - fy) * qa + fy * qb
    elif fx >= fy:
        q00 = load_f64(q, r0 * w + c0)
        q11 = load_f64(q, (r0 + 1) * w + c0 + 1)
        q01 = load_f64(q, r0 * w + c0 + 1)
        if not (q00 > 0.0 and q01 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fx * (q01 - q00) + fy * (q11 - q01)
    else:
        q00 = load_f64(q, r0 * w + c0)
        q11 = load_f64(q, (r0 + 1) * w + c0 + 1)
        q10 = load_f64(q, (r0 + 1) * w + c0)
        if not (q00 > 0.0 and q10 > 0.0 and q11 > 0.0):
            return math.inf
        qs = q00 + fy * (q10 - q00) + fx * (q11 - q10)
    if sh.persp:
        return 1.0 / qs
    return qs


@numba.njit(**JIT)
def behind_sheet(sh, cam, points, out):
    """``out[i]``: view-space point ``points[i]`` lies behind the sheet ``sh`` (its linear
    depth beyond the sheet's at its projection; ``False`` over sky and outside the hull).

    :func:`ssffao.raytrace._inside_sheet` in Numba: the projection of
    :meth:`ssffao.camera.Camera.project` and :func:`sample_sheet`, with the same
    operations in the same order, so the answers are the same bit for bit.

    Parameters
    ----------
    sh : SheetC
        The sheet (:func:`sheet_constants` of :func:`kernel_sheet`).
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    points : (m, 3) float64
        View-space points (view units).
    out : (m,) bool
        Out: the test per point.
    """
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        d = -z
        if cam.persp:
            u = cam.cx + cam.fx * x / d
            v = cam.cy - cam.fy * y / d
        else:
            u = cam.cx + x / cam.sx
            v = cam.cy - y / cam.sy
        out[i] = d > sample_sheet(sh, u, v)
