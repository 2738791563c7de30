"""Stage 2 in Numba: slice frames, the horizon update and its integral, slice weights.

Mirrors :mod:`ssffao.reference.slices`; the math is documented there. Differences that
matter for speed, not results:

* the raise test ``w . V > cot(theta_h) (w . t)`` uses the stored ``cot`` (no division),
  as in the reference;
* the state of one receiver-direction lives in a small float64 array (see ``ST_*``).

Everything is float64: the horizon angles of far, nearly grazing samples and the
running sums of the proxy need it, and on this CPU float32 is not faster in scalar code.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT, PARALLEL
from ..falloff import falloff_eval
from ..reference.slices import (CLIP_EPS, NARROW_SIN, directions,  # noqa: F401
                                orientation_of)

__all__ = ["directions", "orientation_of", "slice_weights", "quadrature_levels"]

PREV_NONE, PREV_POINT, PREV_SKIRT = 0, 1, 2

# state vector of one receiver-direction
ST_PA, ST_PB, ST_VA, ST_VB, ST_TA, ST_TB, ST_C, ST_S = range(8)
ST_COT, ST_HC, ST_HS, ST_QA, ST_QB, ST_KIND, ST_INT = range(8, 15)
ST_SIZE = 15

_JIT = JIT


def quadrature_levels(nodes: int) -> int:
    """Bisection levels of a composite midpoint rule with ``nodes`` nodes (a power of 2)."""
    levels = int(nodes).bit_length() - 1
    if 1 << levels != nodes:
        raise ValueError(f"quadrature nodes must be a power of 2, got {nodes}")
    return levels


@numba.njit(inline="always", **_JIT)
def t_hat(persp, fx, fy, sx, sy, alpha):
    if persp:
        tx, ty = math.cos(alpha) / fx, -math.sin(alpha) / fy
    else:
        tx, ty = math.cos(alpha) * sx, -math.sin(alpha) * sy
    n = math.sqrt(tx * tx + ty * ty)
    return tx / n, ty / n, n


@numba.njit(inline="always", **_JIT)
def ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v):
    if persp:
        return (u - cx) / fx, -(v - cy) / fy
    return (u - cx) * sx, -(v - cy) * sy


@numba.njit(inline="always", **_JIT)
def rho_kappa(persp, rx, ry, thx, thy):
    """``rho = r . T^`` and ``kappa = sqrt(1 + q^2)`` (1 for orthographic)."""
    rho = rx * thx + ry * thy
    if not persp:
        return rho, 1.0
    qx, qy = rx - rho * thx, ry - rho * thy
    return rho, math.sqrt(1.0 + qx * qx + qy * qy)


@numba.njit(inline="always", **_JIT)
def plane_point(persp, rho, kappa, d):
    """In-plane ``(a, b)`` of a point at depth ``d`` with ``rho``, ``kappa``."""
    if persp:
        return d * rho, d * kappa
    return rho, d


@numba.njit(**_JIT)
def init_state(st, persp, fx, fy, sx, sy, cx, cy, alpha, u, v, d, nx, ny, nz,
               from_receiver):
    """Fill ``st`` with the slice frame and the start of the march of one receiver."""
    thx, thy, _ = t_hat(persp, fx, fy, sx, sy, alpha)
    rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v)
    rho, kappa = rho_kappa(persp, rx, ry, thx, thy)
    pa, pb = plane_point(persp, rho, kappa, d)
    if persp:
        ln = math.sqrt(pa * pa + pb * pb)
        va, vb = -pa / ln, -pb / ln
        qx, qy = rx - rho * thx, ry - rho * thy
        n_a = nx * thx + ny * thy
        n_b = (nx * qx + ny * qy - nz) / kappa
    else:
        va, vb = 0.0, -1.0
        n_a = nx * thx + ny * thy
        n_b = -nz
    ta, tb = -vb, va
    c = n_a * va + n_b * vb
    s = n_a * ta + n_b * tb
    norm = math.sqrt(c * c + s * s)
    st[ST_PA], st[ST_PB], st[ST_VA], st[ST_VB] = pa, pb, va, vb
    st[ST_TA], st[ST_TB], st[ST_C], st[ST_S] = ta, tb, c, s
    st[ST_HC], st[ST_HS] = -s / norm, c / norm
    st[ST_COT] = st[ST_HC] / st[ST_HS]
    st[ST_INT] = 0.0
    if from_receiver:
        st[ST_QA], st[ST_QB], st[ST_KIND] = pa, pb, PREV_POINT
    else:
        st[ST_QA], st[ST_QB], st[ST_KIND] = 0.0, 0.0, PREV_NONE


@numba.njit(inline="always", **_JIT)
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@numba.njit(inline="always", **_JIT)
def _seg_dist(pa, pb, wa, wb, q0a, q0b, q1a, q1b):
    ea, eb = q1a - q0a, q1b - q0b
    den = _cross(wa, wb, ea, eb)
    lam = 0.0
    if den != 0.0:
        lam = _cross(q0a - pa, q0b - pb, wa, wb) / den
        if not (lam > 0.0):
            lam = 0.0
        elif lam > 1.0:
            lam = 1.0
    ha, hb = q0a + lam * ea - pa, q0b + lam * eb - pb
    return math.sqrt(ha * ha + hb * hb)


@numba.njit(inline="always", **_JIT)
def _half_line_dist(pa, pb, wa, wb, sa, sb, da, db):
    den = _cross(wa, wb, da, db)
    if den == 0.0:
        return math.inf
    ra, rb = sa - pa, sb - pb
    dist = _cross(ra, rb, da, db) / den
    mu = _cross(ra, rb, wa, wb) / den
    if dist >= 0.0 and mu >= 0.0:
        return dist
    return math.inf


D_SEGMENT, D_WALL, D_SKIRT, D_END = range(4)


@numba.njit(inline="always", **_JIT)
def _piece(c, s, pa, pb, va, vb, ta, tb, uac, uas, ubc, ubs, mode, qa, qb, da, db, d_end,
           code, radius, table, support, levels):
    """Composite midpoint rule for ``F(D) g`` over the angles from unit vector ``ua`` to
    ``ub``: ``2**levels`` nodes at the centres of equal angular cells, found by repeated
    bisection (no trigonometry). Returns ``(sum g F, sum g)`` (see the reference)."""
    sin_p = ubs * uac - ubc * uas
    if not (sin_p > 0.0):
        return 0.0, 0.0
    cos_p = ubc * uac + ubs * uas
    if cos_p > 0.0 and sin_p < NARROW_SIN:
        levels = 0
    n_nodes = 1 << levels
    num = 0.0
    den = 0.0
    # cell boundaries are bisectors of bisectors: walk them with a running pair
    for i in range(n_nodes):
        # node i of n lies at fraction (2 i + 1) / (2 n): bisect down to it
        lo_c, lo_s, hi_c, hi_s = uac, uas, ubc, ubs
        lo_i, hi_i = 0, 2 * n_nodes
        target = 2 * i + 1
        while True:
            mc, ms = lo_c + hi_c, lo_s + hi_s
            lm = math.sqrt(mc * mc + ms * ms)
            mc, ms = mc / lm, ms / lm
            mid = (lo_i + hi_i) // 2
            if mid == target:
                break
            if target < mid:
                hi_c, hi_s, hi_i = mc, ms, mid
            else:
                lo_c, lo_s, lo_i = mc, ms, mid
        oa, ob = mc * va + ms * ta, mc * vb + ms * tb
        if mode == D_SEGMENT:
            dist = _seg_dist(pa, pb, oa, ob, qa, qb, da, db)
        elif mode == D_END:
            dist = d_end
        else:
            dist = _half_line_dist(pa, pb, oa, ob, qa, qb, da, db)
        g = (c * mc + s * ms) * ms
        if g < 0.0:
            g = 0.0
        num += g * falloff_eval(code, radius, table, support, dist)
        den += g
    return num, den


@numba.njit(inline="always", **_JIT)
def _angle(sin_p, cos_p):
    """The angle ``atan2(sin_p, cos_p)`` (series below ``NARROW_INTERVAL``)."""
    if cos_p > 0.0 and sin_p < NARROW_SIN:
        s2 = sin_p * sin_p
        return sin_p * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0))))
    return math.atan2(sin_p, cos_p)


@numba.njit(**_JIT)
def raise_interval(st, sa, sb, wa, wb, wv, wt, persp, endpoint, clip, ea, eb, code, radius,
                   table, support, levels):
    """The horizon rises to ``S``: integrate the interval (see the reference) and store
    the new horizon. Kept out of line: most samples do not raise the horizon."""
    pa, pb = st[ST_PA], st[ST_PB]
    va, vb, ta, tb = st[ST_VA], st[ST_VB], st[ST_TA], st[ST_TB]
    c, s = st[ST_C], st[ST_S]
    ln = math.sqrt(wv * wv + wt * wt)
    usc, uss = wv / ln, wt / ln
    uhc, uhs = st[ST_HC], st[ST_HS]
    sin_d = uhs * usc - uhc * uss
    cos_d = uhc * usc + uhs * uss
    delta = _angle(sin_d, cos_d)
    measure = (c / 2 * (uhs * uhs - uss * uss) + s / 2 * delta
               - s / 2 * (uhs * uhc - uss * usc))
    d_end = math.sqrt(wa * wa + wb * wb)
    kind = int(st[ST_KIND])
    fmean = falloff_eval(code, radius, table, support, d_end)
    if not endpoint and kind != PREV_NONE:
        num = 0.0
        den = 0.0
        if kind == PREV_SKIRT:
            if persp:
                ls = math.sqrt(sa * sa + sb * sb)
                down_a, down_b = sa / ls, sb / ls
            else:
                down_a, down_b = 0.0, 1.0
            n1, d1 = _piece(c, s, pa, pb, va, vb, ta, tb, usc, uss, uhc, uhs, D_SKIRT, sa, sb,
                            down_a, down_b, d_end, code, radius, table, support, levels)
            num += n1
            den += d1
        else:
            q0a, q0b = st[ST_QA], st[ST_QB]
            # split at the clipped start Q': segment above it, near-edge wall below
            mqc, mqs = uhc, uhs
            wall_a, wall_b = 0.0, 1.0
            if clip:
                e0, e1 = sa - q0a, sb - q0b
                if persp:
                    dn = _cross(e0, e1, ea, eb)
                    lam = -_cross(q0a, q0b, ea, eb) / dn if dn != 0.0 else math.nan
                    le = math.sqrt(ea * ea + eb * eb)
                    wall_a, wall_b = ea / le, eb / le
                else:
                    lam = (ea - q0a) / e0 if e0 != 0.0 else math.nan
                if lam > CLIP_EPS and lam < 1.0 - CLIP_EPS:
                    q0a, q0b = q0a + lam * e0, q0b + lam * e1
                xa, xb = q0a - pa, q0b - pb
                qc = xa * va + xb * vb
                qs = xa * ta + xb * tb
                lq = math.sqrt(qc * qc + qs * qs)
                if lq > 0.0:
                    qc, qs = qc / lq, qs / lq
                    if usc * qs - uss * qc <= 0.0:      # theta_Q' <= theta_S: all wall
                        mqc, mqs = usc, uss
                    elif uhs * qc - uhc * qs > 0.0:     # theta_Q' < theta_h: split
                        mqc, mqs = qc, qs
            n1, d1 = _piece(c, s, pa, pb, va, vb, ta, tb, usc, uss, mqc, mqs, D_SEGMENT, q0a,
                            q0b, sa, sb, d_end, code, radius, table, support, levels)
            n2, d2 = _piece(c, s, pa, pb, va, vb, ta, tb, mqc, mqs, uhc, uhs, D_WALL, q0a, q0b,
                            wall_a, wall_b, d_end, code, radius, table, support, levels)
            if d1 > 0.0 and d2 > 0.0:
                # weight the two pieces by their angular widths
                w1 = _angle(mqs * usc - mqc * uss, mqc * usc + mqs * uss)
                w2 = delta - w1
                f1 = 1 << (0 if (mqc * usc + mqs * uss > 0.0 and
                                 mqs * usc - mqc * uss < NARROW_SIN) else levels)
                f2 = 1 << (0 if (uhc * mqc + uhs * mqs > 0.0 and
                                 uhs * mqc - uhc * mqs < NARROW_SIN) else levels)
                n1, d1 = n1 * w1 / f1, d1 * w1 / f1
                n2, d2 = n2 * w2 / f2, d2 * w2 / f2
            num += n1 + n2
            den += d1 + d2
        if den > 0.0:
            fmean = num / den
    st[ST_INT] += measure * fmean
    st[ST_HC], st[ST_HS] = usc, uss
    st[ST_COT] = wv / wt


@numba.njit(inline="always", **_JIT)
def horizon_sample(st, sa, sb, valid, persp, endpoint, clip, ea, eb, code, radius, table,
                   support, levels):
    """One sample ``S = (sa, sb)`` (``valid`` False: a gap): the raise test inline, the
    integration out of line. Returns 1 if the horizon rose, else 0."""
    if not valid:
        st[ST_KIND] = PREV_SKIRT
        return 0
    wa, wb = sa - st[ST_PA], sb - st[ST_PB]
    wt = wa * st[ST_TA] + wb * st[ST_TB]
    wv = wa * st[ST_VA] + wb * st[ST_VB]
    rose = 0
    if wt > 0.0 and wv > st[ST_COT] * wt:
        raise_interval(st, sa, sb, wa, wb, wv, wt, persp, endpoint, clip, ea, eb, code, radius,
                       table, support, levels)
        rose = 1
    st[ST_QA], st[ST_QB], st[ST_KIND] = sa, sb, PREV_POINT
    return rose


@numba.njit(**_JIT)
def horizon_update(st, sa, sb, valid, persp, endpoint, clip, ea, eb, code, radius, table,
                   support, levels):
    """One sample ``S = (sa, sb)`` (``valid`` False: a gap). With ``clip``, ``(ea, eb)``
    is the footprint's near-edge view ray (see the reference). Returns 1 if the horizon
    rose, else 0."""
    return horizon_sample(st, sa, sb, valid, persp, endpoint, clip, ea, eb, code, radius,
                          table, support, levels)


@numba.njit(**PARALLEL)
def _slice_weights(persp, fx, fy, sx, sy, cx, cy, us, vs, n, out):
    edges = np.empty(n)
    for j in range(n):
        edges[j] = 2 * math.pi * j / n - math.pi / n
    for i in numba.prange(us.shape[0]):
        rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, us[i], vs[i])
        if persp:
            vx, vy, vz = -rx, -ry, 1.0
            ln = math.sqrt(vx * vx + vy * vy + vz * vz)
            vx, vy, vz = vx / ln, vy / ln, vz / ln
        else:
            vx, vy, vz = 0.0, 0.0, 1.0
        ta = np.empty((n, 3))
        for j in range(n):
            thx, thy, _ = t_hat(persp, fx, fy, sx, sy, edges[j])
            dot = thx * vx + thy * vy
            t0, t1, t2 = thx - dot * vx, thy - dot * vy, -dot * vz
            ln = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
            ta[j, 0], ta[j, 1], ta[j, 2] = t0 / ln, t1 / ln, t2 / ln
        for j in range(n):
            k = (j + 1) % n
            c0 = ta[j, 1] * ta[k, 2] - ta[j, 2] * ta[k, 1]
            c1 = ta[j, 2] * ta[k, 0] - ta[j, 0] * ta[k, 2]
            c2 = ta[j, 0] * ta[k, 1] - ta[j, 1] * ta[k, 0]
            cr = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            dt = ta[j, 0] * ta[k, 0] + ta[j, 1] * ta[k, 1] + ta[j, 2] * ta[k, 2]
            out[j, i] = math.atan2(cr, dt)


def camera_args(camera):
    """``(persp, fx, fy, sx, sy, cx, cy)`` of a camera for the kernels."""
    if camera.is_perspective:
        return True, camera.fx, camera.fy, 1.0, 1.0, camera.cx, camera.cy
    return False, 1.0, 1.0, camera.sx, camera.sy, camera.cx, camera.cy


def slice_weights(camera, u, v, n: int) -> np.ndarray:
    """Azimuthal widths ``W_j`` (same as :func:`ssffao.reference.slices.slice_weights`)."""
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    shape = u.shape
    out = np.empty((n, u.size))
    _slice_weights(*camera_args(camera), np.ascontiguousarray(u.ravel()),
                   np.ascontiguousarray(v.ravel()), n, out)
    return out.reshape((n,) + shape)
