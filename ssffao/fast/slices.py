"""Stage 2 in Numba: slice frames, the horizon test, the raise integral, slice weights.

Mirrors :mod:`ssffao.reference.slices`, where the math is derived; the functions here
are the per-receiver forms a shader would use. A receiver-direction's march keeps its
state in scalars: the horizon unit vector ``(hc, hs) = (cos theta_h, sin theta_h)``, the
previous sample ``Q = (qa, qb)`` and its ``kind`` (``PREV_*``), and the integral.

A frame ``fr`` is the tuple ``(pa, pb, va, vb, ta, tb, c, s)``: the receiver ``P`` in its
slice plane, the unit vectors ``V`` (to the camera) and ``t`` (along the half-direction),
and the normal's components ``c = n . V``, ``s = n . t``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..falloff import RATIONAL, TABLE, falloff_named, table_position
# the constants both paths use (the reference defines them with their reasons)
from ..reference.slices import (CLIP_EPS, EDGE_EPS, K2_NEGLIGIBLE, NARROW_SIN, PREV_NONE,
                                PREV_POINT, PREV_SKIRT, quadrature_depth)
from .config import INLINE, JIT, PARALLEL
from .memory import load_f64

__all__ = ["quadrature_depth", "receiver_frame",
           "start_horizon", "above_horizon", "raise_interval", "slice_weights",
           "PREV_NONE", "PREV_POINT", "PREV_SKIRT"]


@numba.njit(**JIT)
def ray_xy(cam, u, v):
    """``(x/d, y/d)`` (perspective) or ``(x, y)`` (orthographic) of screen point ``(u, v)``."""
    if cam.persp:
        return (u - cam.cx) / cam.fx, -(v - cam.cy) / cam.fy
    return (u - cam.cx) * cam.sx, -(v - cam.cy) * cam.sy


@numba.njit(**JIT)
def receiver_frame(cam, thx, thy, u, v, d, nx, ny, nz):
    """Slice frame of a receiver at pixel centre ``(u, v)``, depth ``d``, view-space normal
    ``(nx, ny, nz)``, for the half-direction with in-plane axis ``(thx, thy)``.

    Parameters
    ----------
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    thx, thy : float
        The half-direction's unit in-plane axis ``T^`` (view-space x, y; ``DirC.thx``,
        ``DirC.thy``).
    u, v : float
        The receiver's pixel centre (pixels).
    d : float
        Its depth (view units).
    nx, ny, nz : float
        Its unit view-space normal.

    Returns
    -------
    rho : float
        ``r . T^`` of the receiver's ray ``r`` (:func:`ray_xy`: per unit depth;
        orthographic: view units).
    kappa : float
        ``sqrt(1 + q^2)``, ``q = T^ x r`` (orthographic: 1).
    fr : tuple of 8 float
        The slice frame ``(pa, pb, va, vb, ta, tb, c, s)``: ``P`` (view units), the unit
        vectors ``V`` and ``t``, ``c = n . V`` and ``s = n . t`` (module docstring).
    """
    rx, ry = ray_xy(cam, u, v)
    rho = rx * thx + ry * thy
    if cam.persp:
        q = thx * ry - thy * rx
        kappa = math.sqrt(1.0 + q * q)
        pa, pb = d * rho, d * kappa
        ln = math.sqrt(pa * pa + pb * pb)
        va, vb = -pa / ln, -pb / ln
        n_a = nx * thx + ny * thy
        n_b = (q * (ny * thx - nx * thy) - nz) / kappa
    else:
        kappa = 1.0
        pa, pb = rho, d
        va, vb = 0.0, -1.0
        n_a = nx * thx + ny * thy
        n_b = -nz
    ta, tb = -vb, va
    c = n_a * va + n_b * vb
    s = n_a * ta + n_b * tb
    return rho, kappa, (pa, pb, va, vb, ta, tb, c, s)


@numba.njit(**JIT)
def start_horizon(c, s):
    """The horizon at the tangent plane, ``(hc, hs) = (-s, c) / |(c, s)|``; a normal
    perpendicular to the slice plane (``c = s = 0``) gets ``(1, 0)``: nothing in the
    half-slice can rise above it (its cosine weight is 0 everywhere)."""
    norm = math.sqrt(c * c + s * s)
    if not norm > 0.0:
        return 1.0, 0.0
    return -s / norm, c / norm


@numba.njit(**JIT)
def above_horizon(wv, wt, hc, hs):
    """The sample ``w = S - P`` (components along ``V`` and ``t``) raises the horizon: it
    lies ahead (``w . t > 0``) and above ``u_h`` (``u_h x w < 0``, i.e.
    ``w . V sin(theta_h) > cos(theta_h) w . t``)."""
    return wt > 0.0 and wv * hs > hc * wt


# atan on [0, tan(3 pi / 8)] after Cephes' atan.c (S. L. Moshier): a rational approximation
# of degree 4 / 5 in x^2 on |x| <= tan(pi / 8), relative error below 2e-16
_AP = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
       -1.228866684490136173410e2, -6.485021904942025371773e1)
_AQ = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
       4.853903996359136964868e2, 1.945506571482613964425e2)
_T3P8 = 2.41421356237309504880           # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi / 2 - its nearest double


@numba.njit(**JIT)
def _atan_pos(x):
    """``atan(x)`` for ``x >= 0`` (within 2 ulp of the C library's)."""
    if x > _T3P8:
        y, x, extra = math.pi / 2, -1.0 / x, _MOREBITS
    elif x > 0.66:
        y, x, extra = math.pi / 4, (x - 1.0) / (x + 1.0), 0.5 * _MOREBITS
    else:
        y, extra = 0.0, 0.0
    z = x * x
    p = (((_AP[0] * z + _AP[1]) * z + _AP[2]) * z + _AP[3]) * z + _AP[4]
    q = ((((z + _AQ[0]) * z + _AQ[1]) * z + _AQ[2]) * z + _AQ[3]) * z + _AQ[4]
    return y + (x * (z * p / q) + x + extra)


@numba.njit(**INLINE)
def _atan2_upper(y, x):
    """``atan2(y, x)`` for ``y >= 0`` from :func:`_atan_pos` (within a few ulp of the C
    library's ``atan2``, and faster: no argument reduction of its own)."""
    if x > 0.0:
        return _atan_pos(y / x)
    if x < 0.0:
        return math.pi - _atan_pos(y / -x)
    return math.pi / 2 if y > 0.0 else 0.0


@numba.njit(**INLINE)
def _atan2(y, x):
    """``atan2(y, x)`` of any sign, from :func:`_atan2_upper`."""
    a = _atan2_upper(abs(y), x)
    return -a if y < 0.0 else a


@numba.njit(**INLINE)
def _log1p(y):
    """``log(1 + y)`` for ``y > -1`` from one ``log``: ``log(u) y / (u - 1)`` with
    ``u = 1 + y`` rounded corrects the rounding of ``u`` (D. Goldberg, "What every computer
    scientist should know about floating-point arithmetic", 1991, theorem 4): one ``log``
    and a division, cheaper than the C library's ``log1p``."""
    u = 1.0 + y
    if u == 1.0:
        return y
    return math.log(u) * (y / (u - 1.0))


@numba.njit(**INLINE)
def _angle(sin_p, cos_p):
    """The angle of ``(cos_p, sin_p)`` in ``[0, pi]`` (``sin_p >= 0``): by the arcsine
    series below ``NARROW_INTERVAL``, else an atan (faster than the C library's
    ``atan2``, within a few ulp of it)."""
    if cos_p > 0.0 and sin_p < NARROW_SIN:
        s2 = sin_p * sin_p
        return sin_p * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0))))
    return _atan2_upper(sin_p, cos_p)


@numba.njit(**INLINE)
def _measure(c, s, uac, uas, ubc, ubs, w):
    """``G(theta_b) - G(theta_a)`` from the unit vectors ``u_a``, ``u_b`` and the angle
    ``w`` between them: the integral of ``g`` over the piece (no trigonometry).

    Parameters
    ----------
    c, s : float
        The normal's components ``c = n . V``, ``s = n . t``.
    uac, uas : float
        ``u_a = (cos theta_a, sin theta_a)``, the piece's first direction (unit vector in
        the ``(V, t)`` frame).
    ubc, ubs : float
        ``u_b = (cos theta_b, sin theta_b)``, its last direction.
    w : float
        The angle ``theta_b - theta_a`` from ``u_a`` to ``u_b`` (radians).

    Returns
    -------
    float
        ``G(theta_b) - G(theta_a)``, ``G(theta) = c sin^2(theta) / 2 + s (theta / 2 -
        sin(2 theta) / 4)``: the piece's cosine-weighted measure (``F = 1``).
    """
    return c / 2 * (ubs * ubs - uas * uas) + s / 2 * w - s / 2 * (ubs * ubc - uas * uac)


@numba.njit(**INLINE)
def falloff_value(fo, d):
    """``F(d)`` of the falloff record ``fo`` (a user falloff reads its table)."""
    if fo.code == TABLE:
        n = fo.table_n - 1
        i, f = table_position(fo.radius, fo.support, n, d)
        if i < 0:
            return 0.0
        t0 = load_f64(fo.table, i)
        if i >= n:
            return t0
        return t0 + f * (load_f64(fo.table, i + 1) - t0)
    return falloff_named(fo.code, fo.radius, d)


@numba.njit(**INLINE)
def _falloff_at(fo, inv_r, num, den, nn):
    """``F(D)`` at the distance ``D = |num| sqrt(nn) / |den|`` (the rational falloff without
    forming ``D``: ``den^2 / (den^2 + (num / R)^2 nn)``).

    Parameters
    ----------
    fo : FalloffC
        The falloff.
    inv_r : float
        ``1 / fo.radius`` (per view unit); read by the rational falloff only.
    num : float
        The distance's numerator, ``x x e`` at the callers (the occluder's start ``x``
        relative to ``P`` crossed with its direction ``e``, ``(V, t)`` frame).
    den : float
        The distance's denominator, ``omega x e`` at the callers (the node's direction
        ``omega`` crossed with ``e``); not 0.
    nn : float
        ``|omega|^2``, the squared length of the node's direction (1: a unit vector).

    Returns
    -------
    float
        ``F(D)``, ``D = |num| sqrt(nn) / |den|`` (view units).
    """
    if fo.code == RATIONAL:
        k = num * inv_r
        d2 = den * den
        return d2 / (d2 + k * k * nn)
    return falloff_value(fo, abs(num / den) * (math.sqrt(nn) if nn != 1.0 else 1.0))


@numba.njit(**INLINE)
def _sincos_small(x):
    """``(cos x, sin x)`` for ``0 <= x <= pi / 4`` by their Taylor series to ``x^16`` and
    ``x^17`` (truncation below 1e-19)."""
    z = x * x
    sn = x * (1.0 - z / 6.0 * (1.0 - z / 20.0 * (1.0 - z / 42.0 * (1.0 - z / 72.0 * (
        1.0 - z / 110.0 * (1.0 - z / 156.0 * (1.0 - z / 210.0 * (1.0 - z / 272.0))))))))
    cs = 1.0 - z / 2.0 * (1.0 - z / 12.0 * (1.0 - z / 30.0 * (1.0 - z / 56.0 * (
        1.0 - z / 90.0 * (1.0 - z / 132.0 * (1.0 - z / 182.0 * (1.0 - z / 240.0)))))))
    return cs, sn


@numba.njit(**INLINE)
def _rational_line(c, s, uac, uas, ubc, ubs, w, xc, xs, ec, es, inv_r):
    """The exact integral of ``g F(D)`` over the directions ``u_a .. u_b`` (``w`` apart)
    for the rational falloff, the occluder on the line ``x + mu e`` (every ray of the piece
    meets it): :func:`ssffao.reference.slices.line_integral_rational`, in scalars.

    Parameters
    ----------
    c, s : float
        The normal's components ``c = n . V``, ``s = n . t``.
    uac, uas : float
        ``u_a``, the piece's first direction (unit vector in the ``(V, t)`` frame).
    ubc, ubs : float
        ``u_b``, its last direction (``u_a x u_b > 0``).
    w : float
        The angle from ``u_a`` to ``u_b`` (radians).
    xc, xs : float
        ``x``: a point of the occluder's line relative to ``P``, in the ``(V, t)`` frame
        (view units).
    ec, es : float
        ``e``: the line's direction in the same frame (any length).
    inv_r : float
        ``1 / R``, the falloff's radius ``fo.radius`` inverted (per view unit).

    Returns
    -------
    float
        The integral of ``g F(D)`` over the piece (0 where ``k^2 > K2_NEGLIGIBLE``).
    """
    n2 = ec * ec + es * es
    ie2 = 1.0 / n2
    hk = (xc * es - xs * ec) * inv_r
    k2 = hk * hk * ie2
    if k2 > K2_NEGLIGIBLE:
        return 0.0
    cos_a = uac * ec + uas * es            # cos psi, sin psi at both ends, times |e|
    sin_a = ec * uas - es * uac
    cos_b = ubc * ec + ubs * es
    sin_b = ec * ubs - es * ubc
    sw = uac * ubs - uas * ubc             # sin(w)
    if k2 <= 1.0:
        ir = math.sqrt(k2 / (1.0 + k2))
        # the first argument is >= 0 (sin w > 0)
        j = w - ir * _atan2_upper(ir * sw * n2, ir * ir * (cos_a * cos_b) + sin_a * sin_b)
    else:
        r = math.sqrt(1.0 + 1.0 / k2)
        eps = (1.0 / k2) / (r + 1.0)
        xa, xb = cos_a * cos_a + r * (sin_a * sin_a), cos_b * cos_b + r * (sin_b * sin_b)
        prod_a, prod_b = sin_a * cos_a, sin_b * cos_b
        j = (eps * w - _atan2(eps * (prod_b * xa - prod_a * xb),
                              xa * xb + eps * eps * (prod_a * prod_b))) / r
    int_s = (w - (cos_a * cos_b - sin_a * sin_b) * ie2 * sw) / 2
    d_s = sw * ((sin_a * cos_b + cos_a * sin_b) * ie2)
    i_cos = (1.0 + 2.0 * k2) * j - 2.0 * int_s
    if k2 > 1.0:
        i_sin = d_s - k2 * _log1p(d_s / (sin_a * sin_a * ie2 + k2))
    elif k2 > 0.0:
        # k^2 <= 1: the rounding of 1 + y costs at most k^2 ulp here, no correction needed;
        # where S_b is near 0 (a piece ending along the line) 1 + y = (S_b + k^2) /
        # (S_a + k^2) comes from S_b itself: Delta S cancels S_a there, and a 1 + y rounded
        # to 0 or below gave inf or nan
        y = d_s / (sin_a * sin_a * ie2 + k2)
        if y > -0.5:
            i_sin = d_s - k2 * math.log(1.0 + y)
        else:
            i_sin = d_s - k2 * math.log((sin_b * sin_b * ie2 + k2)
                                        / (sin_a * sin_a * ie2 + k2))
    else:
        i_sin = d_s
    cos2p = (ec * ec - es * es) * ie2
    sin2p = 2.0 * ec * es * ie2
    a1 = (c * sin2p - s * cos2p) / 2
    b1 = (c * cos2p + s * sin2p) / 2
    return s / 2 * j + a1 * i_cos + b1 * i_sin


@numba.njit(**JIT)
def _exact_piece(c, s, uac, uas, ubc, ubs, w, xc, xs, ec, es, segment, inv_r):
    """``(integral of g F, integral of g)`` over a wide piece for the rational falloff
    (:func:`ssffao.reference.slices._exact_on_line`): a segment that every ray of the piece
    meets, or a half-line that the rays reach up to its direction. Not inlined: the
    quadrature's callers stay small, which the midpoint rule's speed depends on.

    Parameters
    ----------
    c, s : float
        The normal's components ``c = n . V``, ``s = n . t``.
    uac, uas : float
        ``u_a``, the piece's first direction (unit vector in the ``(V, t)`` frame).
    ubc, ubs : float
        ``u_b``, its last direction (``u_a x u_b > 0``).
    w : float
        The angle from ``u_a`` to ``u_b`` (radians).
    xc, xs : float
        ``x``: the segment's start, or the half-line's, relative to ``P`` in the ``(V, t)``
        frame (view units).
    ec, es : float
        ``e``: with ``segment`` the segment's end minus its start (view units), otherwise
        the half-line's direction (any length).
    segment : bool
        The occluder is the segment ``x .. x + e`` (else the half-line ``x + mu e``,
        ``mu >= 0``).
    inv_r : float
        ``1 / R``, the falloff's radius ``fo.radius`` inverted (per view unit).

    Returns
    -------
    num : float
        The integral of ``g F`` over the piece (a half-line: over the rays that reach it).
    measure : float
        The integral of ``g`` over the whole piece, ``G(theta_b) - G(theta_a)``.
    """
    measure = _measure(c, s, uac, uas, ubc, ubs, w)
    if segment:
        return _rational_line(c, s, uac, uas, ubc, ubs, w, xc, xs, ec, es, inv_r), measure
    if not (uac * es - uas * ec > 0.0):
        return 0.0, measure
    if ec * ubs - es * ubc > 0.0:
        # the rays beyond the half-line's direction reach nothing
        ln = math.sqrt(ec * ec + es * es)
        ubc, ubs = ec / ln, es / ln
        w = _angle(uac * ubs - uas * ubc, uac * ubc + uas * ubs)
    return _rational_line(c, s, uac, uas, ubc, ubs, w, xc, xs, ec, es, inv_r), measure


@numba.njit(**INLINE)
def _piece(c, s, uac, uas, ubc, ubs, sin_p, cos_p, w, xc, xs, ec, es, segment, len1, fo,
           inv_r, quad_depth):
    """Composite midpoint rule for ``F(D) g`` over the directions from ``u_a`` to ``u_b``
    (unit vectors in the ``(V, t)`` frame, ``(cos, sin)`` of the angle between them
    ``cos_p, sin_p``), ``g = (n . w)(w . t)``.

    The occluder is a line through ``x`` (relative to ``P``, ``(V, t)`` frame) with
    direction ``e``: with ``segment`` the segment ``x .. x + e`` (a ray that misses it
    takes the nearer end point: ``|x|`` or ``len1 = |x + e|``), otherwise the half-line
    ``x + mu e, mu >= 0`` (a ray that misses it reaches nothing: F = 0).

    The piece of angle ``w`` is cut into ``n = 2**quad_depth`` equal cells (one where it is
    narrower than ``NARROW_INTERVAL``); node ``i`` is ``u_a`` rotated by ``(i + 1/2) w / n``
    (the rotation by half a cell from the series of :func:`_sincos_small`, the next ones
    by a cell each). A single node is the bisector ``m = u_a + u_b`` left unnormalised:
    ``D`` and ``F`` scale with ``|m|^2 = nn``, ``g`` by ``nn``. ``quad_depth = -1`` (the
    rational falloff with ``piece_integral="closed_form"``) integrates a wide piece
    exactly instead (:func:`_exact_piece`).

    Parameters
    ----------
    c, s : float
        The normal's components ``c = n . V``, ``s = n . t``.
    uac, uas : float
        ``u_a``, the piece's first direction (unit vector in the ``(V, t)`` frame).
    ubc, ubs : float
        ``u_b``, its last direction (``u_a x u_b = sin_p``).
    sin_p, cos_p : float
        Sine and cosine of the angle from ``u_a`` to ``u_b`` (``sin_p`` not ``> 0``: an
        empty piece, all sums 0).
    w : float
        That angle (radians).
    xc, xs : float
        ``x``: the occluder's start relative to ``P``, in the ``(V, t)`` frame (view units).
    ec, es : float
        ``e``: with ``segment`` the segment's end minus its start (view units), otherwise
        the half-line's direction (any length).
    segment : bool
        The occluder is the segment ``x .. x + e`` (else the half-line ``x + mu e``,
        ``mu >= 0``).
    len1 : float
        ``|x + e|``: the distance to the segment's end (view units; read with ``segment``).
    fo : FalloffC
        The falloff.
    inv_r : float
        ``1 / fo.radius`` (per view unit).
    quad_depth : int
        Bisections of the midpoint rule (``n = 2 ** quad_depth`` nodes); ``-1``: the closed
        form (:func:`_exact_piece`).

    Returns
    -------
    num : float
        ``sum_i g_i F_i`` (an exact piece: the integral of ``g F`` itself).
    den : float
        ``sum_i g_i`` (an exact piece: the integral of ``g`` itself).
    scale : float
        The factor ``w / (n nn)`` that turns ``num`` and ``den`` into integrals (an exact
        piece: 1).
    wide : bool
        More than one node, or exact.
    """
    if not (sin_p > 0.0):
        return 0.0, 0.0, 1.0, False
    if cos_p > 0.0 and sin_p < NARROW_SIN:
        quad_depth = 0
    elif quad_depth < 0:
        # the closed form (only asked for with the rational falloff)
        num, den = _exact_piece(c, s, uac, uas, ubc, ubs, w, xc, xs, ec, es, segment,
                                inv_r)
        return num, den, 1.0, True
    d_num = xc * es - xs * ec              # x cross e
    if quad_depth == 0:
        oc, os_ = uac + ubc, uas + ubs
        nn = oc * oc + os_ * os_
        rc = rs = 0.0
    else:
        hc, hs = _sincos_small(w / (2 << quad_depth))     # half a cell
        rc, rs = hc * hc - hs * hs, 2.0 * hc * hs      # one cell
        oc = uac * hc - uas * hs           # the first node: u_a rotated by w / (2 n)
        os_ = uas * hc + uac * hs
        nn = 1.0
    n_nodes = 1 << quad_depth
    num = 0.0
    den = 0.0
    for _ in range(n_nodes):
        cr = oc * es - os_ * ec            # omega cross e
        lam = xc * os_ - xs * oc           # x cross omega (= lambda * cr)
        if segment:
            # the ray meets the segment's line at lambda = lam / cr; off the segment it
            # takes the nearer end point (lambda clipped to [0, 1])
            if (cr > 0.0 and 0.0 <= lam <= cr) or (cr < 0.0 and cr <= lam <= 0.0):
                f = _falloff_at(fo, inv_r, d_num, cr, nn)
            elif (cr > 0.0 and lam > cr) or (cr < 0.0 and lam < cr):
                f = falloff_value(fo, len1)
            else:
                f = falloff_value(fo, math.sqrt(xc * xc + xs * xs))
        else:
            # the half-line is hit at distance d_num / cr where that and mu = lam / cr are
            # both >= 0
            f = 0.0
            if cr != 0.0 and (lam == 0.0 or (lam > 0.0) == (cr > 0.0)) and (
                    d_num == 0.0 or (d_num > 0.0) == (cr > 0.0)):
                f = _falloff_at(fo, inv_r, d_num, cr, nn)
        g = (c * oc + s * os_) * os_
        if g > 0.0:
            num += g * f
            den += g
        oc, os_ = oc * rc - os_ * rs, os_ * rc + oc * rs
    return num, den, w / (n_nodes * nn), n_nodes > 1


@numba.njit(**INLINE)
def bent_moment(c, s, hc, hs, new_hc, new_hs):
    """``G(theta_h) - G(theta_S)`` of the bent normal's moment over a raised interval, from
    the unit vectors of the old horizon ``(hc, hs)`` and the new ``(new_hc, new_hs)``:
    :func:`ssffao.reference.slices.bent_moment`, ``G_c = (s sin^3 - c cos^3) / 3``,
    ``G_s = c sin^3 / 3 + s (cos^3 / 3 - cos)``.

    Parameters
    ----------
    c, s : float
        The normal's components ``c = n . V``, ``s = n . t``.
    hc, hs : float
        The old horizon ``u_h = (cos theta_h, sin theta_h)`` (unit vector in the ``(V, t)``
        frame), the interval's upper end (:func:`~ssffao.fast.combine._add_bent`: the
        tangent direction ``u_n``).
    new_hc, new_hs : float
        The new horizon ``u_S``, the interval's lower end (``_add_bent``: ``(1, 0)``, ``V``).

    Returns
    -------
    gc : float
        ``G_c(theta_h) - G_c(theta_S)``: the moment's component along ``V``.
    gs : float
        ``G_s(theta_h) - G_s(theta_S)``: the moment's component along ``t``.
    """
    h3c, h3s = hc * hc * hc, hs * hs * hs
    n3c, n3s = new_hc * new_hc * new_hc, new_hs * new_hs * new_hs
    gc = ((s * h3s - c * h3c) - (s * n3s - c * n3c)) / 3.0
    gs = (c * h3s / 3.0 + s * (h3c / 3.0 - hc)) - (c * n3s / 3.0 + s * (n3c / 3.0 - new_hc))
    return gc, gs


@numba.njit(**INLINE)
def near_raise(fr, hc, hs, wv, wt, kind, xc, xs, sample_a, sample_b, persp, endpoint, fo,
               quad_depth):
    """:func:`raise_interval` for a dense (near-field) sample, which needs no clip: one
    piece ``[theta_S, theta_h]`` against the segment from the previous sample (``x``: it
    relative to ``P`` in the ``(V, t)`` frame) or, after a gap, against ``S``'s skirt.

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring;
        ``P`` in view units).
    hc, hs : float
        The horizon ``u_h`` before the raise (unit vector in the ``(V, t)`` frame).
    wv, wt : float
        ``w = S - P`` along ``V`` and ``t`` (view units), for a sample ``S`` that raises
        the horizon.
    kind : int
        The previous sample's kind: ``PREV_NONE`` (falloff at ``|S - P|``), ``PREV_POINT``
        (the segment from it) or ``PREV_SKIRT`` (``S``'s skirt).
    xc, xs : float
        ``x``: the previous sample relative to ``P``, in the ``(V, t)`` frame (view units;
        read with ``PREV_POINT``).
    sample_a, sample_b : float
        ``S`` in the slice plane (view units; read for a skirt under perspective).
    persp : bool
        Perspective camera (a skirt runs along the view ray through ``S``; orthographic:
        along ``+b``).
    endpoint : bool
        Falloff at the sample, ``F(|S - P|)``, instead of at the segment
        (``MarchC.endpoint``).
    fo : FalloffC
        The falloff.
    quad_depth : int
        Bisections of the quadrature per piece (``2 ** quad_depth`` nodes); ``-1``: the
        closed form.

    Returns
    -------
    dI : float
        The integral's increment: the raised interval's obscurance.
    new_hc, new_hs : float
        The new horizon, ``S``'s direction in the ``(V, t)`` frame.
    wide : bool
        The quadrature used more than one node (or the closed form).
    measure : float
        The interval's cosine-weighted measure ``G(theta_h) - G(theta_S)`` (``dI / measure``
        is its mean falloff; the bent normal's moment, :func:`bent_moment`, uses it).
    """
    pa, pb, va, vb, ta, tb, c, s = fr
    ln = math.sqrt(wv * wv + wt * wt)
    il = 1.0 / ln
    new_hc, new_hs = wv * il, wt * il
    sin_d = hs * new_hc - hc * new_hs
    cos_d = hc * new_hc + hs * new_hs
    delta = _angle(sin_d, cos_d)
    measure = _measure(c, s, new_hc, new_hs, hc, hs, delta)
    if endpoint or kind == PREV_NONE:
        return (measure * falloff_value(fo, ln), new_hc,
                new_hs, False, measure)
    inv_r = 1.0 / fo.radius
    segment = kind == PREV_POINT
    if segment:
        ec, es = wv - xc, wt - xs
    else:
        xc, xs = wv, wt
        if persp:
            # the view ray behind S
            ec, es = sample_a * va + sample_b * vb, sample_a * ta + sample_b * tb
        else:
            ec, es = vb, tb
    if cos_d > 0.0 and sin_d < NARROW_SIN:
        # one node: the bisector of u_S and u_h, unnormalised (w + |w| u_h); F alone is
        # the mean (g cancels), unless g vanishes
        oc, os_ = wv + ln * hc, wt + ln * hs
        if not ((c * oc + s * os_) * os_ > 0.0):
            return (measure * falloff_value(fo, ln),
                    new_hc, new_hs, False, measure)
        nn = (oc * oc + os_ * os_) * (il * il)
        cr = (oc * es - os_ * ec) * il
        lam = (xc * os_ - xs * oc) * il
        d_num = xc * es - xs * ec
        if segment:
            if (cr > 0.0 and 0.0 <= lam <= cr) or (cr < 0.0 and cr <= lam <= 0.0):
                f = _falloff_at(fo, inv_r, d_num, cr, nn)
            elif (cr > 0.0 and lam > cr) or (cr < 0.0 and lam < cr):
                f = falloff_value(fo, ln)
            else:
                f = falloff_value(fo, math.sqrt(xc * xc + xs * xs))
        else:
            f = 0.0
            if cr != 0.0 and (lam == 0.0 or (lam > 0.0) == (cr > 0.0)) and (
                    d_num == 0.0 or (d_num > 0.0) == (cr > 0.0)):
                f = _falloff_at(fo, inv_r, d_num, cr, nn)
        return measure * f, new_hc, new_hs, False, measure
    num, den, _, wide = _piece(c, s, new_hc, new_hs, hc, hs, sin_d, cos_d, delta, xc, xs, ec,
                               es, segment, ln, fo, inv_r, quad_depth)
    if den > 0.0:
        return measure * (num / den), new_hc, new_hs, wide, measure
    return measure * falloff_value(fo, ln), new_hc, new_hs, wide, measure


@numba.njit(**JIT)
def raise_interval(fr, hc, hs, sample_a, sample_b, wv, wt, kind, qa, qb, clip, ea, eb, persp,
                   endpoint, fo, quad_depth):
    """The horizon rises from ``u_h = (hc, hs)`` to the sample ``S = (sample_a, sample_b)``
    (``w = S - P`` has components ``wv, wt``): the obscurance of the raised interval.

    ``kind, (qa, qb)``: the previous sample; ``clip``: ``S`` stands for a proxy bin whose
    near-edge view ray is ``(ea, eb)`` (perspective: a direction; orthographic: ``ea`` is
    its ``a``). See :func:`ssffao.reference.one_receiver.raise_interval` (scalar) and
    :func:`ssffao.reference.slices.horizon_update` (vectorised) for the model.

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring;
        ``P`` in view units).
    hc, hs : float
        The horizon ``u_h`` before the raise (unit vector in the ``(V, t)`` frame).
    sample_a, sample_b : float
        The sample ``S`` in the slice plane (view units).
    wv, wt : float
        ``w = S - P`` along ``V`` and ``t`` (view units); ``S`` raises the horizon (the
        callers test it first).
    kind : int
        The previous sample's kind: ``PREV_NONE`` (falloff at ``|S - P|``), ``PREV_POINT``
        (the segment ``Q S``) or ``PREV_SKIRT`` (``S``'s skirt).
    qa, qb : float
        The previous sample ``Q`` in the slice plane (view units; read with
        ``PREV_POINT``).
    clip : bool
        ``S`` stands for a proxy bin (ours): ``Q`` is clipped to the bin's near-edge view
        ray and the rays below the clipped start hit that ray (the wall).
    ea, eb : float
        With ``clip``, the near-edge view ray: perspective, its direction ``(a, b)`` (any
        length; the far field passes the bin's first sample's ``(rho, kappa)``);
        orthographic, ``ea`` is its ``a`` (view units) and ``eb`` is not read. Not read
        without ``clip``.
    persp : bool
        Perspective camera (a skirt runs along the view ray through ``S``; orthographic:
        along ``+b``).
    endpoint : bool
        Falloff at the sample, ``F(|S - P|)``, instead of at the segment
        (``MarchC.endpoint``).
    fo : FalloffC
        The falloff.
    quad_depth : int
        Bisections of the quadrature per piece (``2 ** quad_depth`` nodes); ``-1``: the
        closed form.

    Returns
    -------
    dI : float
        The integral's increment: the raised interval's obscurance.
    new_hc, new_hs : float
        The new horizon, ``S``'s direction in the ``(V, t)`` frame.
    wide : bool
        The quadrature used more than one node (or the closed form).
    measure : float
        The interval's cosine-weighted measure ``G(theta_h) - G(theta_S)`` (``dI / measure``
        is its mean falloff; the bent normal's moment, :func:`bent_moment`, uses it).
    """
    pa, pb, va, vb, ta, tb, c, s = fr
    ln = math.sqrt(wv * wv + wt * wt)
    il = 1.0 / ln
    new_hc, new_hs = wv * il, wt * il
    sin_d = hs * new_hc - hc * new_hs
    cos_d = hc * new_hc + hs * new_hs
    delta = _angle(sin_d, cos_d)
    measure = _measure(c, s, new_hc, new_hs, hc, hs, delta)
    if endpoint or kind == PREV_NONE:
        return (measure * falloff_value(fo, ln), new_hc,
                new_hs, False, measure)
    inv_r = 1.0 / fo.radius
    # False after a gap, True otherwise: a bool rather than the constants, for which Numba
    # would compile a copy of _piece each
    segment = kind == PREV_POINT
    if kind == PREV_SKIRT:
        # after a gap: rays hit S's skirt, the view ray behind S
        if persp:
            da, db = sample_a, sample_b                        # a direction: its length cancels
        else:
            da, db = 0.0, 1.0
        num, den, _, wide = _piece(c, s, new_hc, new_hs, hc, hs, sin_d, cos_d, delta, wv, wt,
                                   da * va + db * vb, da * ta + db * tb, segment, 0.0, fo,
                                   inv_r, quad_depth)
    else:
        q0a, q0b = qa, qb
        split = False                             # a wall piece below the segment piece
        m_c, m_s = hc, hs
        wall_a, wall_b = 0.0, 1.0
        if clip:
            e0, e1 = sample_a - q0a, sample_b - q0b
            if persp:
                lam = -(q0a * eb - q0b * ea) / (e0 * eb - e1 * ea)
                wall_a, wall_b = ea, eb            # a direction: its length cancels
            else:
                lam = (ea - q0a) / e0
            if lam > CLIP_EPS and lam < 1.0 - CLIP_EPS:
                # unless S is on the ray (the bin's first sample): lam is then 1 but for
                # rounding (tested only for a clip that lam would take)
                if persp:
                    off = abs(sample_a * eb - sample_b * ea) > EDGE_EPS * math.sqrt(
                        (sample_a * sample_a + sample_b * sample_b) * (ea * ea + eb * eb))
                else:
                    off = abs(sample_a - ea) > EDGE_EPS * (abs(sample_a) + abs(ea))
                if off:
                    q0a, q0b = q0a + lam * e0, q0b + lam * e1
        xa, xb = q0a - pa, q0b - pb
        xc, xs = xa * va + xb * vb, xa * ta + xb * tb
        if clip and (xc != 0.0 or xs != 0.0):
            if new_hc * xs - new_hs * xc <= 0.0:          # theta_Q' <= theta_S: all wall
                m_c, m_s = new_hc, new_hs
                split = True
            elif xc * hs - xs * hc > 0.0:           # theta_Q' < theta_h: split there
                lq = 1.0 / math.sqrt(xc * xc + xs * xs)
                m_c, m_s = xc * lq, xs * lq
                split = True
        if not split:
            num, den, _, wide = _piece(c, s, new_hc, new_hs, hc, hs, sin_d, cos_d, delta, xc,
                                       xs, wv - xc, wt - xs, segment, ln, fo, inv_r, quad_depth)
        else:
            e2c, e2s = wall_a * va + wall_b * vb, wall_a * ta + wall_b * tb
            sin1, cos1 = new_hc * m_s - new_hs * m_c, new_hc * m_c + new_hs * m_s
            sin2, cos2 = m_c * hs - m_s * hc, m_c * hc + m_s * hs
            # the two pieces' sums (per node weights g, scaled by nn for a single node)
            n1 = d1 = n2 = d2 = 0.0
            f1 = f2 = 1.0
            w1 = _angle(sin1, cos1)
            wide = False
            for piece in range(2):
                # one call site: the quadrature is inlined once
                if piece == 0:
                    u0c, u0s, u1c, u1s, sp, cp, wp = new_hc, new_hs, m_c, m_s, sin1, cos1, w1
                    xc_, xs_, ec_, es_, seg = xc, xs, wv - xc, wt - xs, True
                else:
                    u0c, u0s, u1c, u1s, sp, cp, wp = m_c, m_s, hc, hs, sin2, cos2, delta - w1
                    xc_, xs_, ec_, es_, seg = xc, xs, e2c, e2s, False
                nk, dk, fk, wk = _piece(c, s, u0c, u0s, u1c, u1s, sp, cp, wp, xc_, xs_, ec_,
                                        es_, seg, ln, fo, inv_r, quad_depth)
                wide = wide or wk
                if piece == 0:
                    n1, d1, f1 = nk, dk, fk
                else:
                    n2, d2, f2 = nk, dk, fk
            if d1 > 0.0 and d2 > 0.0:
                # both pieces count: each weighted by its angular width per node
                num, den = n1 * f1 + n2 * f2, d1 * f1 + d2 * f2
            else:
                num, den = n1 + n2, d1 + d2
    if den > 0.0:
        return measure * (num / den), new_hc, new_hs, wide, measure
    return measure * falloff_value(fo, ln), new_hc, new_hs, wide, measure


@numba.njit(**PARALLEL)
def _slice_weights(cam, us, vs, n, k, out):
    """``out[i]`` = the azimuthal width ``W_k`` of half-slice ``k`` (equal to ``W_{k+K}``)
    at screen point ``(us[i], vs[i])``.

    Parameters
    ----------
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    us, vs : (m,) float64
        The screen points (pixels; the receivers' pixel centres at the callers).
    n : int
        ``N``, the number of half-directions.
    k : int
        The half-slice (``0 <= k < N/2`` at the callers): its edges are at screen angles
        ``2 pi k / N -+ pi / N`` (radians).
    out : (m,) float64
        Out: ``W_k`` of each point (radians).
    """
    a0 = 2 * math.pi * k / n - math.pi / n
    a1 = a0 + 2 * math.pi / n
    t0x, t0y, _ = t_axis_jit(cam, a0)
    t1x, t1y, _ = t_axis_jit(cam, a1)
    for i in numba.prange(us.shape[0]):
        if cam.persp:
            rx, ry = ray_xy(cam, us[i], vs[i])
            ln = math.sqrt(rx * rx + ry * ry + 1.0)
            vx, vy, vz = -rx / ln, -ry / ln, 1.0 / ln
        else:
            vx, vy, vz = 0.0, 0.0, 1.0
        d0 = t0x * vx + t0y * vy
        p0x, p0y, p0z = t0x - d0 * vx, t0y - d0 * vy, -d0 * vz
        d1 = t1x * vx + t1y * vy
        p1x, p1y, p1z = t1x - d1 * vx, t1y - d1 * vy, -d1 * vz
        c0 = p0y * p1z - p0z * p1y
        c1 = p0z * p1x - p0x * p1z
        c2 = p0x * p1y - p0y * p1x
        cr = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        # cr >= 0: the upper half-plane's atan2, within a few ulp of the C library's
        out[i] = _atan2_upper(cr, p0x * p1x + p0y * p1y + p0z * p1z)


@numba.njit(**JIT)
def t_axis_jit(cam, alpha):
    """``(thx, thy, |T|)`` of :func:`ssffao.reference.slices.t_axis`."""
    if cam.persp:
        tx, ty = math.cos(alpha) / cam.fx, -math.sin(alpha) / cam.fy
    else:
        tx, ty = math.cos(alpha) * cam.sx, -math.sin(alpha) * cam.sy
    n = math.sqrt(tx * tx + ty * ty)
    return tx / n, ty / n, n


def slice_weights(camera, u, v, n: int) -> np.ndarray:
    """Azimuthal widths ``W_j`` (same as :func:`ssffao.reference.slices.slice_weights`)."""
    from .constants import camera_constants
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    shape = u.shape
    cam = camera_constants(camera)
    uf = np.ascontiguousarray(u.ravel())
    vf = np.ascontiguousarray(v.ravel())
    out = np.empty((n, u.size))
    for k in range(n // 2):
        _slice_weights(cam, uf, vf, n, k, out[k])
        out[k + n // 2] = out[k]
    return out.reshape((n,) + shape)
