"""Baseline in Numba: the mipmap method (see :mod:`ssffao.reference.mipmap`). The
average-depth pyramid is built by the reference code (NumPy; it is a few 2x2 means) and
flattened for the kernel; sampling is a device function."""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT
from ..reference.mipmap import depth_pyramid, mip_level  # noqa: F401 (same API)
from .schedule import next_level
from .sheet import on_hull, sample_sheet
from .slices import horizon_sample, plane_point, ray_xy, rho_kappa

__all__ = ["depth_pyramid", "mip_level", "pack_pyramid", "sample_pyramid", "point_far_march"]

_JIT = JIT


def pack_pyramid(pyramid):
    """``(values, valid, off, heights, widths)``: levels flattened row-major."""
    shapes = np.array([lv[0].shape for lv in pyramid], np.int64)
    sizes = shapes[:, 0] * shapes[:, 1]
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    values = np.ascontiguousarray(np.concatenate([lv[0].ravel() for lv in pyramid]))
    valid = np.ascontiguousarray(np.concatenate([lv[1].ravel() for lv in pyramid]))
    return values, valid, off, np.ascontiguousarray(shapes[:, 0]), np.ascontiguousarray(shapes[:, 1])


@numba.njit(**_JIT)
def sample_pyramid(values, valid, off, hs, ws_, level, u, v):
    """Bilinear, sky-aware depth of ``level`` at ``(u, v)`` (``inf`` if no texel)."""
    h, w = hs[level], ws_[level]
    scale = float(1 << level)
    x = u / scale - 0.5
    y = v / scale - 0.5
    c0 = int(math.floor(x))
    r0 = int(math.floor(y))
    fx = x - c0
    fy = y - r0
    num = 0.0
    den = 0.0
    for dr in range(2):
        for dc in range(2):
            wgt = (fx if dc else 1.0 - fx) * (fy if dr else 1.0 - fy)
            r, c = r0 + dr, c0 + dc
            if wgt > 0.0 and r >= 0 and r < h and c >= 0 and c < w:
                idx = off[level] + r * w + c
                if valid[idx]:
                    num += wgt * values[idx]
                    den += wgt
    if den > 0.0:
        return num / den
    return math.inf


@numba.njit(**_JIT)
def point_far_march(st, q, persp, fx, fy, sx, sy, cx, cy, thx, thy, ca, sa, u0, v0, s_p,
                    sigma, x, n_levels, b0, ratio, mip, values, valid, off, hs, ws_,
                    endpoint, code, radius, table, support, levels):
    """Far field of the mipmap (``mip``) or sparse baseline on the receiver's own line.
    Returns ``(samples, raises)``."""
    h, w = q.shape
    level = 0
    n = 0
    raises = 0
    n_mips = hs.shape[0]
    while True:
        level = next_level(x, level, n_levels, b0, ratio, sigma, s_p)
        size = b0 << level
        s_c = x + sigma * size / 2.0
        u = u0 + (s_c - s_p) * ca
        v = v0 + (s_c - s_p) * sa
        if not on_hull(u, v, h, w):
            return n, raises
        if mip:
            m = int(round(math.log2(size)))
            if m > n_mips - 1:
                m = n_mips - 1
            d = sample_pyramid(values, valid, off, hs, ws_, m, u, v)
        else:
            d = sample_sheet(q, persp, u, v)
        ok = d < math.inf
        rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v)
        rho, kappa = rho_kappa(persp, rx, ry, thx, thy)
        a, b = plane_point(persp, rho, kappa, d if ok else 1.0)
        raises += horizon_sample(st, a, b, ok, persp, endpoint, False, 0.0, 0.0, code, radius,
                                 table, support, levels)
        n += 1
        x += sigma * size
