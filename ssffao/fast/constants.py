"""The per-frame constant records of the kernels, built once from ``(GBuffer, Settings)``.

Numba kernels take these named tuples instead of dozens of positional arguments (the way
XeGTAO derives one constants struct from its settings); each record groups what one
stage needs:

=============  ========================================================================
record         fields
=============  ========================================================================
``CameraC``    ``persp`` (bool), ``fx, fy`` (pixels, perspective), ``sx, sy`` (view units
               per pixel, orthographic), ``cx, cy`` (principal point, pixels)
``FalloffC``   ``code`` (:mod:`ssffao.falloff` code), ``radius`` (R), ``table`` (float64,
               user falloffs), ``support`` (distance beyond which F = 0; ``inf``)
``MarchC``     the sampling settings shared by every direction (see :func:`march_constants`)
``DirC``       one half-direction: its angles, in-plane axis and near-field stencil
=============  ========================================================================

Units: screen quantities in pixels, view-space quantities in the G-buffer's units,
angles in radians. Every float is float64.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

__all__ = ["CameraC", "FalloffC", "MarchC", "DirC", "GridC", "camera_constants",
           "falloff_constants", "march_constants", "direction_constants", "grid_constants",
           "M_SSFFAO", "M_MIPMAP", "M_SPARSE", "M_DENSE", "METHOD_CODES"]

M_SSFFAO, M_MIPMAP, M_SPARSE, M_DENSE = range(4)
METHOD_CODES = {"ssffao": M_SSFFAO, "mipmap": M_MIPMAP, "sparse": M_SPARSE, "dense": M_DENSE}

CameraC = namedtuple("CameraC", "persp fx fy sx sy cx cy")
FalloffC = namedtuple("FalloffC", "code radius table support")
MarchC = namedtuple("MarchC", [
    "method",       # M_SSFFAO, M_MIPMAP, M_SPARSE or M_DENSE
    "b0",           # bin length of LOD level 0 (steps)
    "n_levels",     # LOD levels the far field may use (1 without LOD)
    "ratio",        # far_spacing * 2 pi / N: a bin of B steps is taken once B <= ratio * r
    "hw_scale",     # sector_scale * 2 pi / N: the sector window spans hw_scale * r lines
    "near_radius",  # pixels
    "levels",       # bisection levels of the falloff quadrature (nodes = 2 ** levels)
    "endpoint",     # falloff at the sample (True) or at the segment (False)
    "far_only",     # no near field
    "reach",        # the falloff's support when the reach skip is on, else inf
    "converge",     # the convergence skip is on
])
DirC = namedtuple("DirC", [
    "sigma",        # +1 along the orientation's screen direction, -1 against it
    "ca", "sa",     # screen direction of this half-direction (cos, sin of alpha_j)
    "ca_k", "sa_k",  # screen direction of the sweep orientation (alpha_k)
    "thx", "thy",   # unit in-plane axis T^ of alpha_j (view-space x, y)
    "tlen",         # |T|: change of rho per pixel along the screen direction
    "near_t",       # (n,) float64: near-field sample distances (pixels, increasing)
    "near_w",       # (n, 3) float64: stencil weights of each sample
    "near_dr",      # (n, 3) int64: stencil row offsets
    "near_dc",      # (n, 3) int64: stencil column offsets
    "near_off",     # (n, 3) int64: the same as offsets in the row-major buffer
    "near_reach",   # largest |row|, |column| offset of any stencil vertex (pixels)
])
GridC = namedtuple("GridC", "line0 n_lines m0 m_end")


def camera_constants(camera) -> CameraC:
    """``CameraC`` of a :class:`~ssffao.camera.PerspectiveCamera` or
    :class:`~ssffao.camera.OrthographicCamera` (the unused pair is 1)."""
    if camera.is_perspective:
        return CameraC(True, float(camera.fx), float(camera.fy), 1.0, 1.0, float(camera.cx),
                       float(camera.cy))
    return CameraC(False, 1.0, 1.0, float(camera.sx), float(camera.sy), float(camera.cx),
                   float(camera.cy))


def falloff_constants(falloff) -> FalloffC:
    """``FalloffC`` of a :class:`~ssffao.falloff.Falloff`."""
    code, radius, table, support = falloff.kernel_args
    return FalloffC(int(code), float(radius), np.ascontiguousarray(table, np.float64),
                    float(support))


def march_constants(settings, method_code: int, n_levels: int, reach: float,
                    converge: bool) -> MarchC:
    """``MarchC`` of ``settings`` for one method: ``n_levels`` LOD levels in use, ``reach``
    the support of the reach skip (``inf``: off), ``converge`` the convergence skip."""
    from .slices import quadrature_levels
    n = settings.directions
    return MarchC(int(method_code), int(settings.b0), int(n_levels),
                  settings.far_spacing * 2 * math.pi / n,
                  settings.sector_scale * 2 * math.pi / n, float(settings.near_radius),
                  quadrature_levels(settings.quadrature),
                  settings.falloff_distance == "endpoint", bool(settings.far_only),
                  float(reach), bool(converge))


def direction_constants(camera, settings, j: int, limit: float, width: int) -> DirC:
    """``DirC`` of half-direction ``j`` with its near-field stencil up to ``limit`` pixels
    (see :func:`ssffao.reference.dense.march_samples` and
    :func:`~ssffao.reference.dense.march_stencil`) for a buffer ``width`` pixels wide."""
    from ..reference.dense import march_samples, march_stencil
    from ..reference.slices import directions, orientation_of, t_axis
    n = settings.directions
    k, sigma = orientation_of(j, n)
    alpha = directions(n)[j]
    alpha_k = directions(n)[k]
    thx, thy, tlen = t_axis(camera, alpha)
    t, kinds = march_samples(alpha, limit, settings)
    dr, dc, w = march_stencil(alpha, t, kinds)
    reach = int(max(np.abs(dr).max(initial=0), np.abs(dc).max(initial=0)))
    return DirC(int(sigma), math.cos(alpha), math.sin(alpha), math.cos(alpha_k),
                math.sin(alpha_k), float(thx), float(thy), float(tlen),
                np.ascontiguousarray(t, np.float64), np.ascontiguousarray(w, np.float64),
                np.ascontiguousarray(dr, np.int64), np.ascontiguousarray(dc, np.int64),
                np.ascontiguousarray(dr * int(width) + dc, np.int64), reach)


def grid_constants(grid) -> GridC:
    """``GridC`` of a :class:`~ssffao.reference.proxy.SweepGrid`."""
    return GridC(int(grid.line0), int(grid.n_lines), int(grid.m0),
                 int(grid.m0 + grid.n_steps))
