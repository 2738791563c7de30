"""Stage 5 in Numba: far-field sampling of the packed proxy by one receiver-direction
(see :mod:`ssffao.reference.farfield` for the estimator)."""

from __future__ import annotations

import math

import numba

from .config import JIT
from .proxy import sector_average_packed
from .schedule import half_width, next_level
from .slices import horizon_sample, ray_xy, rho_kappa, ST_PA, ST_PB

__all__ = ["far_march", "edge_ray", "out_of_reach"]

_JIT = JIT


@numba.njit(inline="always", **_JIT)
def edge_ray(persp, fx, fy, sx, sy, cx, cy, thx, thy, u, v):
    """In-plane view ray of screen point ``(u, v)`` at unit depth."""
    rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v)
    rho, kappa = rho_kappa(persp, rx, ry, thx, thy)
    if persp:
        return rho, kappa
    return rho, 1.0


@numba.njit(inline="always", **_JIT)
def out_of_reach(persp, pa, pb, ea, eb, support):
    """True when every point on or beyond the view ray ``(ea, eb)`` (the next footprint's
    near edge) is farther than ``support`` from the receiver ``(pa, pb)``: the
    perpendicular distance to the ray (perspective: through the origin) exceeds it."""
    if persp:
        ln = math.sqrt(ea * ea + eb * eb)
        along = (pa * ea + pb * eb) / ln
        if along <= 0.0:
            dist = math.sqrt(pa * pa + pb * pb)
        else:
            dist = abs(pa * eb - pb * ea) / ln
    else:
        dist = abs(ea - pa)
    return dist >= support


@numba.njit(**_JIT)
def far_march(st, persp, fx, fy, sx, sy, cx, cy, thx, thy, ca, sa, u0, v0, s_p, line, sigma,
              x, n_levels, b0, ratio, sector_scale, n_dirs, sums, counts, off, nbs, k0s,
              n_lines, endpoint, code, radius, table, support, levels, reach):
    """March the proxy from boundary ``x``. Returns ``(samples, raises, stopped_by_reach)``.

    ``(thx, thy)``: the half-direction's in-plane axis; ``(ca, sa)``: the orientation's
    screen direction; ``reach``: stop once the next bin is beyond this distance (inf: no
    skip)."""
    level = 0
    n = 0
    raises = 0
    while True:
        level = next_level(x, level, n_levels, b0, ratio, sigma, s_p)
        size = b0 << level
        if sigma > 0:
            k = x // size
        else:
            k = x // size - 1
        kk = k - k0s[level]
        if kk < 0 or kk >= nbs[level]:
            return n, raises, 0
        s_c = x + sigma * size / 2.0
        s_near = x
        un = u0 + (s_near - s_p) * ca
        vn = v0 + (s_near - s_p) * sa
        ea, eb = edge_ray(persp, fx, fy, sx, sy, cx, cy, thx, thy, un, vn)
        if reach < math.inf and out_of_reach(persp, st[ST_PA], st[ST_PB], ea, eb, reach):
            return n, raises, 1
        r = abs(s_c - s_p)
        h = half_width(r, sector_scale, n_dirs)
        a, b, ok = sector_average_packed(sums, counts, off[level], nbs[level], n_lines, line,
                                         kk, h)
        if sigma < 0:
            a = -a
        raises += horizon_sample(st, a, b, ok, persp, endpoint, True, ea, eb, code, radius,
                                 table, support, levels)
        n += 1
        x += sigma * size
