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

from .config import IR_INLINE, JIT
from .memory import load_f64, load_i64
from .sheet import on_hull, sample_sheet
from .slices import PREV_POINT, PREV_SKIRT, bent_moment, near_raise

__all__ = ["near_march"]


@numba.njit(**JIT)
def _test_coefficients(fr, hc, hs, rho0, tlen, kappa):
    """``(C_0, C_1, K)`` of the raise test for the horizon direction ``(hc, hs)`` (any
    length: the test is homogeneous in it).

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring of
        :mod:`ssffao.fast.slices`; ``P`` in view units); ``c, s`` are not read.
    hc, hs : float
        The horizon's direction in the ``(V, t)`` frame, any length (the unit horizon, or
        ``q_S (S - P)`` of the sample that raised it).
    rho0 : float
        ``rho`` of the receiver's in-plane ray (per unit depth; :func:`near_march` uses the
        coefficients under perspective only).
    tlen : float
        ``|T|``, the change of ``rho`` per pixel along the half-direction.
    kappa : float
        ``kappa`` of the receiver's in-plane ray (:func:`~ssffao.fast.slices.receiver_frame`).

    Returns
    -------
    c0 : float
        ``C_0 = (rho0, kappa) . g``, ``g = hs V - hc t`` (scales with ``(hc, hs)``).
    c1 : float
        ``C_1 = |T| g_a``: the change of ``C_0`` per pixel of sample distance ``t``.
    k : float
        ``K = P . g`` (view units times the scale of ``(hc, hs)``); a sample at ``t`` pixels
        with sheet value ``q_S`` passes the test's second part iff ``C_0 + t C_1 > q_S K``.
    """
    pa, pb, va, vb, ta, tb, c, s = fr
    ga, gb = hs * va - hc * ta, hs * vb - hc * tb
    return rho0 * ga + kappa * gb, tlen * ga, pa * ga + pb * gb


@numba.njit(**IR_INLINE)
def near_march(fr, hc, hs, qa, qb, kind, sh, row, col, dirc, rho0, kappa, limit, t_reach,
               endpoint, fo, quad_depth, bent):
    """Dense samples ``t_i < limit`` of ``dirc``'s stencil along the half-direction from
    pixel ``(row, col)``, from the horizon ``(hc, hs)`` and previous sample ``(qa, qb)`` of
    ``kind``; the march takes the first sample at or beyond ``t_reach`` (pixels; the
    reach skip) and stops after it.

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring of
        :mod:`ssffao.fast.slices`; ``P`` in view units).
    hc, hs : float
        The horizon's unit vector ``(cos theta_h, sin theta_h)`` in the ``(V, t)`` frame.
    qa, qb : float
        The previous sample in the slice plane (view units), of kind ``kind``.
    kind : int
        ``PREV_NONE``, ``PREV_POINT`` or ``PREV_SKIRT``: what ``(qa, qb)`` stands for.
    sh : SheetC
        The sheet ``q`` of the whole buffer (:func:`~ssffao.fast.sheet.sheet_constants`).
    row, col : int
        The receiver's buffer pixel.
    dirc : DirC
        The half-direction (:func:`~ssffao.fast.constants.direction_constants`): its screen
        direction, ``|T|`` and near-field stencil (``near_tw``, ``near_off``, ``near_rc``:
        addresses of ``(n_near, 4)`` float64, ``(n_near, 3)`` and ``(n_near, 6)`` int64).
    rho0, kappa : float
        The receiver's in-plane ray (:func:`~ssffao.fast.slices.receiver_frame`): the
        sample ``t`` pixels ahead lies on the ray ``(rho0 + t |T|, kappa)`` (per unit
        depth; orthographic: ``rho`` in view units, ``kappa = 1``).
    limit : float
        Only samples with ``t < limit`` are taken (pixels: the distance to the far field's
        first bin boundary; ``inf`` for the dense method).
    t_reach : float
        The reach skip's distance (pixels; :func:`~ssffao.fast.skips.reach_own`; ``inf``:
        off).
    endpoint : bool
        Falloff at the sample, ``F(|S - P|)``, instead of at the segment
        (``MarchC.endpoint``).
    fo : FalloffC
        The falloff (:func:`~ssffao.fast.constants.falloff_constants`).
    quad_depth : int
        Bisections of the falloff quadrature (``2 ** quad_depth`` nodes per piece); ``-1``:
        the closed form.
    bent : bool
        Also sum the raises' moment for the bent normal (:func:`bent_moment`).

    Returns
    -------
    hc, hs : float
        The horizon after the march.
    qa, qb : float
        The previous sample for the next stage (slice plane, view units).
    kind : int
        Its kind (``PREV_*``).
    dI : float
        The march's part of the half-slice integral ``I`` (the raised intervals'
        obscurance).
    samples : int
        Samples read (sky ones included).
    raises : int
        Horizon raises.
    wide : int
        Raises whose quadrature used more than one node (or the closed form).
    reached : bool
        The reach skip ended the march.
    m_v, m_t : float
        The raises' moment for the bent normal, along ``V`` and ``t`` (0 without ``bent``).
    """
    h, w = sh.h, sh.w
    q = sh.q
    persp = sh.persp
    base = row * w + col
    tlen = dirc.tlen
    tw, off, rc = dirc.near_tw, dirc.near_off, dirc.near_rc
    ext = dirc.near_reach
    # every stencil vertex inside the buffer: no bounds tests in the loop
    safe = row - ext >= 0 and col - ext >= 0 and row + ext < h and col + ext < w
    u0, v0 = col + 0.5, row + 0.5
    pa, pb, va, vb, ta, tb, c, s = fr
    c0, c1, kk = _test_coefficients(fr, hc, hs, rho0, tlen, kappa)
    r0, r1 = rho0 * ta + kappa * tb, tlen * ta          # rho_t(t) = r0 + t r1
    p_v, p_t = pa * va + pb * vb, pa * ta + pb * tb
    d_int = 0.0
    m_v = m_t = 0.0
    n = 0
    raises = 0
    wide = 0
    reached = False
    # the previous sample is kept as (t, q_S) and turned into a point only when needed
    lazy = False
    t_prev = 0.0
    q_prev = 1.0
    for i in range(dirc.n_near):
        t = load_f64(tw, 4 * i)
        if t >= limit:
            break
        qs = -1.0
        if safe:
            q1 = load_f64(q, base + load_i64(off, 3 * i))
            q2 = load_f64(q, base + load_i64(off, 3 * i + 1))
            q3 = load_f64(q, base + load_i64(off, 3 * i + 2))
            if min(q1, min(q2, q3)) > 0.0:
                qs = (load_f64(tw, 4 * i + 1) * q1 + load_f64(tw, 4 * i + 2) * q2
                      + load_f64(tw, 4 * i + 3) * q3)
        else:
            u = u0 + t * dirc.ca
            v = v0 + t * dirc.sa
            if not on_hull(u, v, h, w):
                break
            r_a, r_b, r_c = (row + load_i64(rc, 6 * i), row + load_i64(rc, 6 * i + 1),
                             row + load_i64(rc, 6 * i + 2))
            c_a, c_b, c_c = (col + load_i64(rc, 6 * i + 3), col + load_i64(rc, 6 * i + 4),
                             col + load_i64(rc, 6 * i + 5))
            if (min(r_a, r_b, r_c) >= 0 and min(c_a, c_b, c_c) >= 0
                    and max(r_a, r_b, r_c) < h and max(c_a, c_b, c_c) < w):
                q1 = load_f64(q, r_a * w + c_a)
                q2 = load_f64(q, r_b * w + c_b)
                q3 = load_f64(q, r_c * w + c_c)
                if q1 > 0.0 and q2 > 0.0 and q3 > 0.0:
                    qs = (load_f64(tw, 4 * i + 1) * q1 + load_f64(tw, 4 * i + 2) * q2
                          + load_f64(tw, 4 * i + 3) * q3)
            else:
                # a stencil leaving the buffer (its last row or column): the general sampler
                d = sample_sheet(sh, u, v)
                if d < math.inf:
                    qs = 1.0 / d if persp else d
        n += 1
        if not (qs > 0.0):
            kind = PREV_SKIRT
            lazy = False
            if t >= t_reach:
                reached = True
                break
            continue
        rho = rho0 + t * tlen
        if persp:
            up = r0 + t * r1 > 0.0 and c0 + t * c1 > qs * kk
        else:
            wv = (rho - pa) * va + (qs - pb) * vb
            wt = (rho - pa) * ta + (qs - pb) * tb
            up = wt > 0.0 and wv * hs > hc * wt
        if up:
            # the next tests need only the new horizon's direction, q_S (S - P) (no
            # division); the integral below is off their path
            if persp:
                c0, c1, kk = _test_coefficients(fr, rho * va + kappa * vb - qs * p_v,
                                                rho * ta + kappa * tb - qs * p_t, rho0, tlen,
                                                kappa)
                d = 1.0 / qs
                sample_a, sample_b = d * rho, d * kappa
            else:
                sample_a, sample_b = rho, qs
            wa, wb = sample_a - pa, sample_b - pb
            if lazy:
                if persp:
                    dq = 1.0 / q_prev
                    qa, qb = dq * (rho0 + t_prev * tlen), dq * kappa
                else:
                    qa, qb = rho0 + t_prev * tlen, q_prev
            xa, xb = qa - pa, qb - pb
            hc0, hs0 = hc, hs
            di, hc, hs, wd, meas = near_raise(fr, hc, hs, wa * va + wb * vb, wa * ta + wb * tb,
                                              kind, xa * va + xb * vb, xa * ta + xb * tb,
                                              sample_a, sample_b, persp, endpoint, fo, quad_depth)
            d_int += di
            if bent and meas > 0.0:
                gc, gs = bent_moment(c, s, hc0, hs0, hc, hs)
                m_v += di / meas * gc
                m_t += di / meas * gs
            raises += 1
            wide += wd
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
    return hc, hs, qa, qb, kind, d_int, n, raises, wide, reached, m_v, m_t
