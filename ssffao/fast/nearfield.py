"""Stage 3 in Numba: the near field, the dense march of one receiver-direction up to its
far field's first bin (see :mod:`ssffao.reference.nearfield`).

Every receiver sits on a pixel centre, so the ``k``-th march sample lies at the same
offset within the grid of pixel centres for all receivers of a direction
(:func:`ssffao.reference.dense.march_stencil`, computed once per direction); the kernel
reads three ``q`` values per sample and blends them -- no floor, no triangle test. A
sample whose stencil reaches outside the buffer (its last row or column) falls back to
the general sampler, as in the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT
from ..reference.dense import march_stencil  # noqa: F401 (the stencil is shared)
from .sheet import on_hull, sample_sheet
from .slices import (PREV_POINT, PREV_SKIRT, ST_COT, ST_KIND, ST_PA, ST_PB, ST_QA, ST_QB,
                     ST_TA, ST_TB, ST_VA, ST_VB, plane_point, raise_interval)

__all__ = ["march_stencil", "march"]


@numba.njit(inline="always", **JIT)
def march(st, q, persp, row, col, u0, v0, ca, sa, rho0, drho, kappa, dists, dr, dc, wgt,
          limit, endpoint, code, radius, table, support, levels):
    """Dense samples at ``dists`` (< ``limit``) along ``(ca, sa)`` from pixel
    ``(row, col)`` (centre ``(u0, v0)``), on the receiver's own line:
    ``rho = rho0 + t drho``, ``kappa`` constant. Returns ``(samples, raises)``.

    The raise test runs on local copies of the state (they stay in registers); the state
    array is synchronised only around :func:`~ssffao.fast.slices.raise_interval`."""
    h, w = q.shape
    pa, pb = st[ST_PA], st[ST_PB]
    va, vb, ta, tb = st[ST_VA], st[ST_VB], st[ST_TA], st[ST_TB]
    cot = st[ST_COT]
    qa_, qb_, kind = st[ST_QA], st[ST_QB], st[ST_KIND]
    n = 0
    raises = 0
    for i in range(dists.shape[0]):
        t = dists[i]
        if t >= limit:
            break
        u = u0 + t * ca
        v = v0 + t * sa
        if not on_hull(u, v, h, w):
            break
        n += 1
        r_a, c_a = row + dr[i, 0], col + dc[i, 0]
        r_b, c_b = row + dr[i, 1], col + dc[i, 1]
        r_c, c_c = row + dr[i, 2], col + dc[i, 2]
        # every vertex: an edge stencil repeats its first vertex as the third
        if (min(r_a, r_b, r_c) >= 0 and min(c_a, c_b, c_c) >= 0 and max(r_a, r_b, r_c) < h
                and max(c_a, c_b, c_c) < w):
            q1, q2, q3 = q[r_a, c_a], q[r_b, c_b], q[r_c, c_c]
            if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0):
                kind = PREV_SKIRT
                continue
            qs = wgt[i, 0] * q1 + wgt[i, 1] * q2 + wgt[i, 2] * q3
            d = 1.0 / qs if persp else qs
        else:
            d = sample_sheet(q, persp, u, v)
            if not (d < math.inf):
                kind = PREV_SKIRT
                continue
        a, b = plane_point(persp, rho0 + t * drho, kappa, d)
        wa, wb = a - pa, b - pb
        wt = wa * ta + wb * tb
        wv = wa * va + wb * vb
        if wt > 0.0 and wv > cot * wt:
            st[ST_QA], st[ST_QB], st[ST_KIND] = qa_, qb_, kind
            raise_interval(st, a, b, wa, wb, wv, wt, persp, endpoint, False, 0.0, 0.0, code,
                           radius, table, support, levels)
            cot = st[ST_COT]
            raises += 1
        qa_, qb_, kind = a, b, PREV_POINT
    st[ST_QA], st[ST_QB], st[ST_KIND] = qa_, qb_, kind
    return n, raises
