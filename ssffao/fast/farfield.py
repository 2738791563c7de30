"""Stage 5 in Numba: far-field sampling of the packed proxy by one receiver-direction
(see :mod:`ssffao.reference.farfield` for the estimator)."""

from __future__ import annotations

import math

import numba

from .config import JIT
from .proxy import sector_average_packed, window_box
from .schedule import half_width, next_level
from .slices import (PREV_POINT, ST_COT, ST_KIND, ST_PA, ST_PB, ST_QA, ST_QB, ST_TA, ST_TB,
                     ST_VA, ST_VB, horizon_sample, ray_xy, rho_kappa)

__all__ = ["far_march", "edge_ray", "out_of_reach", "window_out_of_reach", "cannot_rise"]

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
    """True when every point on or beyond the view ray ``(ea, eb)`` is farther than
    ``support`` from the receiver ``(pa, pb)``: the ray (perspective: through the origin
    with direction ``(ea, eb)``; orthographic: the line ``a = ea``) passes farther away."""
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


@numba.njit(inline="always", **_JIT)
def window_out_of_reach(persp, fx, fy, sx, sy, cx, cy, thx, thy, ca, sa, pa, pb, qa, qb,
                        q_is_point, s_near, line0, line, h, n_lines, q0_line, support):
    """True when no sector average from ``s_near`` on can be within ``support``: every
    line of the widest window ``line -+ h`` keeps its points beyond its own view ray at
    ``s_near``, so all of them lie beyond the ray of the smallest angle ``atan2(a, b)``
    among those lines' rays -- found at a window end or at the line ``q0_line`` where
    ``kappa`` is smallest. The previous sample ``Q`` must lie beyond that ray too: the
    next raised interval's segment starts there. (``(ca, sa)``: the orientation's screen
    direction.)"""
    lo = max(0, line - h)
    hi = min(n_lines - 1, line + h)
    best_a, best_b = 0.0, 1.0
    best = math.inf
    for cand in (lo, hi, min(max(q0_line, lo), hi)):
        i_off = line0 + cand + 0.5
        u = s_near * ca - i_off * sa
        v = s_near * sa + i_off * ca
        ea, eb = edge_ray(persp, fx, fy, sx, sy, cx, cy, thx, thy, u, v)
        ang = math.atan2(ea, eb) if persp else ea
        if ang < best:
            best, best_a, best_b = ang, ea, eb
    if persp:
        if math.atan2(pa, pb) >= best:
            return False
        if q_is_point and math.atan2(qa, qb) < best:
            return False
    else:
        if pa >= best_a:
            return False
        if q_is_point and qa < best_a:
            return False
    return out_of_reach(persp, pa, pb, best_a, best_b, support)


@numba.njit(inline="always", **_JIT)
def cannot_rise(st, btab, top_size, top_k0, sigma, x, line, n_lines, s_p, s_end,
                sector_scale, n_dirs):
    """True when no end point still ahead can raise the horizon: every sector average
    from boundary ``x`` on lies in the box ``a in [a_lo, a_hi], b >= b_min`` of the
    coarsest level over the widest window still possible, and the raise test
    ``(S - P) . (V - cot t) > 0`` is linear in ``S``, so its maximum over the box is at a
    corner (or unbounded when it grows with ``b``)."""
    nb_top = btab.shape[3]
    if sigma > 0:
        k = x // top_size - top_k0
        sense = 0
    else:
        k = (x - 1) // top_size - top_k0
        sense = 1
    if k < 0 or k >= nb_top:
        return True
    # the widest window: a sector is as wide as the distance to its bin's centre, which
    # lies at most half a (coarsest) bin beyond the line's end
    h = half_width(abs(s_end - s_p) + top_size, sector_scale, n_dirs)
    lo = max(0, line - h)
    hi = min(n_lines - 1, line + h)
    if lo > hi:
        return True
    b_min, a_lo, a_hi = window_box(btab, sense, lo, hi, k)
    if not (b_min < math.inf):
        return True
    if sigma < 0:
        a_lo, a_hi = -a_hi, -a_lo
    cot = st[ST_COT]
    al = st[ST_VA] - cot * st[ST_TA]
    be = st[ST_VB] - cot * st[ST_TB]
    if be > 0.0:
        return False
    base = -(st[ST_PA] * al + st[ST_PB] * be) + be * b_min
    return max(al * a_lo, al * a_hi) + base <= 0.0


@numba.njit(**_JIT)
def far_march(st, persp, fx, fy, sx, sy, cx, cy, thx, thy, ca, sa, u0, v0, s_p, line, sigma,
              x, n_levels, b0, ratio, sector_scale, n_dirs, sums, counts, off, nbs, k0s,
              n_lines, endpoint, code, radius, table, support, levels, reach, btab, top_size,
              top_k0, s_end, converge, line0, q0_line):
    """March the proxy from boundary ``x``. Returns ``(samples, raises, stop)`` with
    ``stop`` 1 when the far field stopped because nothing ahead was within ``reach``,
    2 when nothing ahead could raise the horizon (``converge``), else 0.

    ``(thx, thy)``: the half-direction's in-plane axis; ``(ca, sa)``: the orientation's
    screen direction; ``reach``: stop once the next bin is beyond this distance (inf: no
    skip); ``btab, top_size, top_k0``: :func:`~ssffao.fast.proxy.bound_table`;
    ``s_end``: where the receiver's line leaves the buffer. The bound is checked at the
    start and whenever the level rises."""
    level = 0
    n = 0
    raises = 0
    check = converge
    while True:
        new_level = next_level(x, level, n_levels, b0, ratio, sigma, s_p)
        if converge and (check or new_level != level):
            if cannot_rise(st, btab, top_size, top_k0, sigma, x, line, n_lines, s_p, s_end,
                           sector_scale, n_dirs):
                return n, raises, 2
            check = False
        level = new_level
        size = b0 << level
        if sigma > 0:
            k = x // size
        else:
            k = x // size - 1
        kk = k - k0s[level]
        if kk < 0 or kk >= nbs[level]:
            return n, raises, 0
        s_c = x + sigma * size / 2.0
        s_near = x + sigma * 0.5     # the bin's first sample (see the reference)
        un = u0 + (s_near - s_p) * ca
        vn = v0 + (s_near - s_p) * sa
        ea, eb = edge_ray(persp, fx, fy, sx, sy, cx, cy, thx, thy, un, vn)
        if reach < math.inf and window_out_of_reach(
                persp, fx, fy, sx, sy, cx, cy, thx, thy, ca, sa, st[ST_PA], st[ST_PB],
                st[ST_QA], st[ST_QB], st[ST_KIND] == PREV_POINT, s_near, line0, line,
                half_width(abs(s_end - s_p) + (b0 << (n_levels - 1)), sector_scale, n_dirs),
                n_lines, q0_line, reach):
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
