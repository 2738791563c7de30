"""The per-frame constant records of the kernels, built once from ``(GBuffer, Settings)``.

Numba kernels take these named tuples instead of dozens of positional arguments (the way
XeGTAO derives one constants struct from its settings); each record groups what one
stage needs:

=============  ========================================================================
record         fields
=============  ========================================================================
``CameraC``    ``persp`` (bool), ``fx, fy`` (pixels, perspective), ``sx, sy`` (view units
               per pixel, orthographic), ``cx, cy`` (principal point, pixels)
``FalloffC``   ``code`` (:mod:`ssffao.falloff` code), ``radius`` (R), ``support`` (distance
               beyond which F = 0; ``inf``), ``table``, ``table_n`` (a user falloff's table)
``MarchC``     the sampling settings shared by every direction (see :func:`march_constants`)
``DirC``       one half-direction: its angles, in-plane axis and near-field stencil
``OrientC``    one sweep orientation: its grid's extent, screen direction, in-plane axis
               and the quantities of the reach skip (see :func:`orientation_constants`)
=============  ========================================================================

Units: screen quantities in pixels, view-space quantities in the G-buffer's units,
angles in radians. Every float is float64. Records hold only scalars: an array is its
address (:mod:`ssffao.fast.memory`), and the function that builds a record returns the
arrays it points into, which the caller keeps alive while the kernels run.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

__all__ = ["CameraC", "FalloffC", "MarchC", "DirC", "OrientC", "camera_constants",
           "falloff_constants", "march_constants", "direction_constants",
           "orientation_constants",
           "M_SSFFAO", "M_MIPMAP", "M_SPARSE", "M_DENSE", "METHOD_CODES"]

M_SSFFAO, M_MIPMAP, M_SPARSE, M_DENSE = range(4)
METHOD_CODES = {"ssffao": M_SSFFAO, "mipmap": M_MIPMAP, "sparse": M_SPARSE, "dense": M_DENSE}

CameraC = namedtuple("CameraC", "persp fx fy sx sy cx cy")
FalloffC = namedtuple("FalloffC", "code radius support table table_n")
MarchC = namedtuple("MarchC", [
    "method",       # M_SSFFAO, M_MIPMAP, M_SPARSE or M_DENSE
    "b0",           # bin length of LOD level 0 (steps)
    "n_levels",     # LOD levels the far field may use (1 without LOD)
    "ratio",        # far_spacing * 2 pi / N: a bin of B steps is taken once B <= ratio * r
    "hw_scale",     # sector_scale * 2 pi / N: the sector window spans hw_scale * r lines
    "split",        # lod_split: a coarse bin whose halves' depths differ more is split (0: off)
    "near_radius",  # pixels
    "quad_depth",   # bisections of the falloff quadrature (2 ** quad_depth nodes);
                    # -1: the closed form
    "endpoint",     # falloff at the sample (True) or at the segment (False)
    "far_only",     # no near field
    "reach",        # the falloff's support when the reach skip is on, else inf
    "bent",         # sum the bent normal's moment of every raise
])
OrientC = namedtuple("OrientC", [
    "line0",        # sweep-grid index of the grid's line 0 (lines are 0 .. n_lines - 1)
    "n_lines",      # sweep lines of the grid
    "s_lo", "s_hi",  # the grid's first and one-past-last step
    "ca_k", "sa_k",  # screen direction of the orientation (cos, sin of alpha_k)
    "thx", "thy",   # unit in-plane axis T^ of alpha_k (view-space x, y)
    "tlen",         # |T| of alpha_k: change of rho per pixel along the screen direction
    "c_i",          # d rho / d line: how rho changes across lines
    "slope",        # the reach skip's bound on a sector window's rho growth per pixel
    "q_first", "q_step",  # q of line 0 and its change per line (0 for orthographic)
])
DirC = namedtuple("DirC", [
    "sigma",        # +1 along the orientation's screen direction, -1 against it
    "ca", "sa",     # screen direction of this half-direction (cos, sin of alpha_j)
    "ca_k", "sa_k",  # screen direction of the sweep orientation (alpha_k)
    "thx", "thy",   # unit in-plane axis T^ of alpha_j (view-space x, y)
    "tlen",         # |T|: change of rho per pixel along the screen direction
    "n_near",       # near-field samples
    "near_tw",      # (n, 4) float64: sample distance t (pixels, increasing), 3 weights
    "near_off",     # (n, 3) int64: stencil vertices as offsets in the row-major buffer
    "near_rc",      # (n, 6) int64: the same as (row, column) offsets
    "near_reach",   # largest |row|, |column| offset of any stencil vertex (pixels)
])


def camera_constants(camera) -> CameraC:
    """``CameraC`` of a :class:`~ssffao.camera.PerspectiveCamera` or
    :class:`~ssffao.camera.OrthographicCamera` (the unused pair is 1)."""
    if camera.is_perspective:
        return CameraC(True, float(camera.fx), float(camera.fy), 1.0, 1.0, float(camera.cx),
                       float(camera.cy))
    return CameraC(False, 1.0, 1.0, float(camera.sx), float(camera.sy), float(camera.cx),
                   float(camera.cy))


def falloff_constants(falloff):
    """``(FalloffC, arrays)`` of a :class:`~ssffao.falloff.Falloff`."""
    from .memory import address
    code, radius, table, support = falloff.kernel_args
    table = np.ascontiguousarray(table, np.float64)
    return (FalloffC(int(code), float(radius), float(support), address(table, np.float64),
                     int(table.shape[0])), (table,))


def march_constants(settings, method_code: int, n_levels: int, reach: float,
                    bent: bool = False) -> MarchC:
    """``MarchC`` of ``settings`` for one method: ``n_levels`` LOD levels in use, ``reach``
    the support of the reach skip (``inf``: off), ``bent`` whether the bent normals are
    computed."""
    from ..reference.schedule import far_ratio
    from ..reference.slices import quadrature_depth
    n = settings.directions
    return MarchC(int(method_code), int(settings.b0), int(n_levels), far_ratio(settings),
                  settings.sector_scale * 2 * math.pi / n,
                  float(settings.lod_split) if settings.lod else 0.0,
                  float(settings.near_radius),
                  -1 if settings.closed_form else quadrature_depth(settings.quadrature),
                  settings.falloff_distance == "endpoint", bool(settings.far_only),
                  float(reach), bool(bent))


def direction_constants(camera, settings, j: int, limit: float, width: int):
    """``(DirC, arrays)`` of half-direction ``j`` with its near-field stencil up to
    ``limit`` pixels (see :func:`ssffao.reference.dense.march_samples` and
    :func:`~ssffao.reference.dense.march_stencil`) for a buffer ``width`` pixels wide."""
    from .memory import address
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
    tw = np.ascontiguousarray(np.concatenate([t[:, None], w], axis=1), np.float64)
    off = np.ascontiguousarray(dr * int(width) + dc, np.int64)
    rc = np.ascontiguousarray(np.concatenate([dr, dc], axis=1), np.int64)
    return (DirC(int(sigma), math.cos(alpha), math.sin(alpha), math.cos(alpha_k),
                 math.sin(alpha_k), float(thx), float(thy), float(tlen), int(len(t)),
                 address(tw, np.float64), address(off, np.int64), address(rc, np.int64),
                 reach), (tw, off, rc))


def _line_q(camera, alpha, grid):
    """``q`` of sweep line ``0`` and its change per line (``q`` is linear in the line)."""
    from ..reference.slices import t_axis
    thx, thy, _ = t_axis(camera, alpha)
    ca, sa = math.cos(alpha), math.sin(alpha)

    def q_of(line):
        li = grid.line0 + line + 0.5
        rx, ry = camera.ray_xy(-li * sa, li * ca)
        return float(thx * ry - thy * rx)
    if not camera.is_perspective:
        return 0.0, 0.0
    return q_of(0), q_of(1) - q_of(0)


def _c_i(camera, alpha):
    """``d rho / d line``: how ``rho`` (of orientation ``alpha``) changes across lines."""
    from ..reference.slices import t_axis
    thx, thy, _ = t_axis(camera, alpha)
    ex, ey = -math.sin(alpha), math.cos(alpha)        # e_perp in screen
    if camera.is_perspective:
        ax, ay = ex / camera.fx, -ey / camera.fy
    else:
        ax, ay = ex * camera.sx, -ey * camera.sy
    return float(ax * thx + ay * thy)


def orientation_constants(camera, mc: MarchC, alpha_k: float, grid) -> OrientC:
    """``OrientC`` of sweep orientation ``alpha_k`` (its grid ``grid``,
    :func:`ssffao.reference.proxy.sweep_grid`) for ``camera`` and the march settings
    ``mc``."""
    from .skips import window_slope
    from .slices import t_axis_jit
    cam = camera_constants(camera)
    thx, thy, tlen = t_axis_jit(cam, alpha_k)
    c_i = _c_i(camera, alpha_k)
    q_first, q_step = _line_q(camera, alpha_k, grid)
    return OrientC(int(grid.line0), int(grid.n_lines), int(grid.m0),
                   int(grid.m0 + grid.n_steps), math.cos(alpha_k), math.sin(alpha_k),
                   float(thx), float(thy), float(tlen), c_i,
                   float(window_slope(tlen, c_i, mc.hw_scale, mc.ratio)), q_first, q_step)
