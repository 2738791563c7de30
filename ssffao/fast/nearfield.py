"""Stage 3 in Numba: the dense march of one receiver-direction (near field and the dense
method), see :mod:`ssffao.reference.nearfield` and :mod:`ssffao.reference.dense`.

Every receiver sits on a pixel centre, so the ``i``-th march sample has the same place
in the grid of pixel centres for all receivers of a direction: the stencil of
:func:`ssffao.reference.dense.march_stencil`, computed once per direction (``DirC``). A
sample reads three values of ``q`` (``1/d``, or ``d`` for orthographic; ``<= 0`` for sky)
and blends them.

The horizon test needs no division (perspective): the sample on the receiver's own
line at distance ``t`` is ``S = (rho_0 + t |T|, kappa) / q_S``, and with ``P . t = 0`` the
test ``u_h x (S - P) < 0`` multiplied by ``q_S > 0`` is

    rho_t(t) > 0   and   C_0 + t C_1 > q_S K,

``rho_t = (rho_0 + t|T|, kappa) . t``, ``C_0 + t C_1 = (rho_0 + t|T|, kappa) . (hs V - hc t)``,
``K = hs (P . V)``: linear in ``t`` and ``q_S``, updated only when the horizon rises. ``S``
itself (a division) is formed only for a raise and for the previous sample of a raise.
"""

from __future__ import annotations

import math

import numba

from .config import INLINE, JIT
from .sheet import sample_sheet
from .slices import PREV_POINT, PREV_SKIRT, near_raise

__all__ = ["near_march"]


@numba.njit(**JIT)
def _test_coefficients(fr, hc, hs, rho0, tlen, kappa):
    pa, pb, va, vb, ta, tb, c, s = fr
    ga, gb = hs * va - hc * ta, hs * vb - hc * tb
    return (rho0 * ga + kappa * gb, tlen * ga, hs * (pa * va + pb * vb),
            rho0 * ta + kappa * tb, tlen * ta)


@numba.njit(**INLINE)
def near_march(fr, hc, hs, qa, qb, kind, q, qf, persp, row, col, dirc, rho0, kappa, limit,
               t_reach, endpoint, fo, levels):
    """Dense samples ``dirc.near_t[i] < limit`` along the half-direction from pixel
    ``(row, col)``, starting from the horizon ``(hc, hs)`` and previous sample
    ``(qa, qb)`` of ``kind``; the march takes the first sample at or beyond ``t_reach``
    (pixels; the reach skip) and stops after it.

    ``q`` is the ``(H, W)`` sheet parameter (``qf`` the same, flat); ``rho0, kappa``: the receiver's in-plane ray.
    Returns ``(hc, hs, qa, qb, kind, dI, samples, raises, wide, reached)``.
    """
    h, w = q.shape
    base = row * w + col
    tlen = dirc.tlen
    near_t, near_w, dr, dc = dirc.near_t, dirc.near_w, dirc.near_dr, dirc.near_dc
    off = dirc.near_off
    ext = dirc.near_reach
    # every stencil vertex inside the buffer: no bounds tests in the loop
    safe = row - ext >= 0 and col - ext >= 0 and row + ext < h and col + ext < w
    u0, v0 = col + 0.5, row + 0.5
    pa, pb, va, vb, ta, tb, c, s = fr
    c0, c1, kk, r0, r1 = _test_coefficients(fr, hc, hs, rho0, tlen, kappa)
    d_int = 0.0
    n = 0
    raises = 0
    wide = 0
    reached = False
    # the previous sample is kept as (t, q_S) and turned into a point only when needed
    lazy = False
    t_prev = 0.0
    q_prev = 1.0
    for i in range(near_t.shape[0]):
        t = near_t[i]
        if t >= limit:
            break
        if safe:
            q1 = qf[base + off[i, 0]]
            q2 = qf[base + off[i, 1]]
            q3 = qf[base + off[i, 2]]
            if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0):
                n += 1
                kind = PREV_SKIRT
                lazy = False
                if t >= t_reach:
                    reached = True
                    break
                continue
            qs = near_w[i, 0] * q1 + near_w[i, 1] * q2 + near_w[i, 2] * q3
        else:
            u = u0 + t * dirc.ca
            v = v0 + t * dirc.sa
            lo = 0.5 - 1e-9
            if not (u >= lo and v >= lo and u <= w - lo and v <= h - lo):
                break
            r_a, c_a = row + dr[i, 0], col + dc[i, 0]
            r_b, c_b = row + dr[i, 1], col + dc[i, 1]
            r_c, c_c = row + dr[i, 2], col + dc[i, 2]
            if (min(r_a, r_b, r_c) >= 0 and min(c_a, c_b, c_c) >= 0
                    and max(r_a, r_b, r_c) < h and max(c_a, c_b, c_c) < w):
                q1, q2, q3 = q[r_a, c_a], q[r_b, c_b], q[r_c, c_c]
                if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0):
                    n += 1
                    kind = PREV_SKIRT
                    lazy = False
                    if t >= t_reach:
                        reached = True
                        break
                    continue
                qs = near_w[i, 0] * q1 + near_w[i, 1] * q2 + near_w[i, 2] * q3
            else:
                # a stencil leaving the buffer (its last row or column): the general sampler
                d = sample_sheet(q, persp, u, v)
                if not (d < math.inf):
                    n += 1
                    kind = PREV_SKIRT
                    lazy = False
                    if t >= t_reach:
                        reached = True
                        break
                    continue
                qs = 1.0 / d if persp else d
        n += 1
        rho = rho0 + t * tlen
        if persp:
            up = r0 + t * r1 > 0.0 and c0 + t * c1 > qs * kk
        else:
            wv = (rho - pa) * va + (qs - pb) * vb
            wt = (rho - pa) * ta + (qs - pb) * tb
            up = wt > 0.0 and wv * hs > hc * wt
        if up:
            if persp:
                d = 1.0 / qs
                sa, sb = d * rho, d * kappa
            else:
                sa, sb = rho, qs
            wa, wb = sa - pa, sb - pb
            if lazy:
                if persp:
                    dq = 1.0 / q_prev
                    qa, qb = dq * (rho0 + t_prev * tlen), dq * kappa
                else:
                    qa, qb = rho0 + t_prev * tlen, q_prev
            xa, xb = qa - pa, qb - pb
            di, hc, hs, wd = near_raise(fr, hc, hs, wa * va + wb * vb, wa * ta + wb * tb, kind,
                                        xa * va + xb * vb, xa * ta + xb * tb, sa, sb, persp,
                                        endpoint, fo, levels)
            d_int += di
            raises += 1
            wide += wd
            c0, c1, kk, r0, r1 = _test_coefficients(fr, hc, hs, rho0, tlen, kappa)
        kind = PREV_POINT
        lazy = True
        t_prev = t
        q_prev = qs
        if t >= t_reach:
            reached = True
            break
    if lazy:
        if persp:
            dq = 1.0 / q_prev
            qa, qb = dq * (rho0 + t_prev * tlen), dq * kappa
        else:
            qa, qb = rho0 + t_prev * tlen, q_prev
    return hc, hs, qa, qb, kind, d_int, n, raises, wide, reached
