"""The method for one receiver, in scalars: the sampling stages as a shader runs them.

The other reference modules update every receiver at once, with masks; this one follows a
single receiver ``P`` (one pixel) through its half-directions with plain Python floats,
one ``if`` where the vectorised code has a mask. It is the form a port translates line by
line: one GPU thread per receiver-direction runs :func:`near_march` then
:func:`far_march`, each calling :func:`raise_interval` for every sample. It is slow (pure
Python) and meant for small inputs; the suite checks that it gives the vectorised
reference's obscurance (:func:`ssffao.reference.combine.ambient_obscurance`) to rounding.

What is per buffer and not per receiver comes from the other modules unchanged: the proxy
of each orientation (:func:`~ssffao.reference.proxy.build_proxy`, one pass over the sweep
lines), the near-field sample distances and their grid stencil
(:func:`~ssffao.reference.dense.march_samples`, :func:`~ssffao.reference.dense.march_stencil`,
the same for every receiver of a direction), the slice frame and plane coordinates
(:func:`~ssffao.reference.slices.receiver_frame`, :func:`~ssffao.reference.slices.plane_coords`)
and the slice weights.

Names mirror the fast path (:mod:`ssffao.fast`): :func:`raise_interval` is
``fast.slices.raise_interval`` (with the horizon test of ``fast.slices.above_horizon``),
:func:`near_march` is ``fast.nearfield.near_march``, :func:`far_march` is
``fast.farfield.far_march``. Vectors are pairs ``(x, y)``; in the slice plane ``(a, b)``,
or ``(cos, sin)`` in the receiver's ``(V, t)`` frame.

Division by zero, which NumPy turns into ``inf`` or ``nan`` and then masks out, is an
explicit test here; each such test says which value the vectorised code would have
discarded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import CLIP_EPS, EDGE_EPS, K2_NEGLIGIBLE, NARROW_SIN
from ..falloff import RATIONAL
from ..geometry import on_hull, sample_sheet, sheet_param
from ..gbuffer import GBuffer, unit_scale
from ..settings import Settings
from .dense import march_samples, march_stencil
from .proxy import build_proxy, sweep_grid
from .schedule import far_ratio, level_rises, near_field_end
from .slices import (PREV_NONE, PREV_POINT, PREV_SKIRT, directions, orientation_of,
                     plane_coords, quadrature_depth, receiver_frame, slice_weights)

__all__ = ["Horizon", "start_horizon", "raise_interval", "near_march", "far_march",
           "bin_sample", "split_leaves", "receiver_obscurance", "proxies_for"]

SCALAR_METHODS = ("ssffao", "dense")


# --- two-vectors -------------------------------------------------------------------------

def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def _unit(a):
    n = math.hypot(a[0], a[1])
    return (a[0] / n, a[1] / n)


def _bisect(a, b):
    """Unit bisector of unit vectors ``a``, ``b`` (less than pi apart): no trigonometry."""
    m = (a[0] + b[0], a[1] + b[1])
    n = math.sqrt(m[0] * m[0] + m[1] * m[1])
    return (m[0] / n, m[1] / n)


def _angle(sin_p, cos_p):
    """The angle with sine ``sin_p`` and cosine ``cos_p``: by the arcsine series below
    ``NARROW_SIN`` (no ``atan2``, error < 1e-12), else ``atan2``."""
    if cos_p > 0 and sin_p < NARROW_SIN:
        s2 = sin_p * sin_p
        return sin_p * (1 + s2 * (1 / 6 + s2 * (3 / 40 + s2 * (5 / 112))))
    return math.atan2(sin_p, cos_p)


# --- the horizon state of one receiver-direction ------------------------------------------

@dataclass
class Horizon:
    """The march state of one receiver and half-direction.

    ``p``: the receiver ``P`` in the slice plane; ``v``, ``t``: its unit vectors ``V``
    (to the camera) and ``t`` (along the half-direction); ``c = n . V``, ``s = n . t``;
    ``h``: the horizon as the unit vector ``(cos theta_h, sin theta_h)`` in the ``(V, t)``
    frame; ``prev``, ``prev_kind``: the previous sample and whether it is a point
    (``PREV_POINT``), a skirt after a gap (``PREV_SKIRT``) or none (``PREV_NONE``);
    ``integral``: ``integral F(D) (n . w) sin(theta) dtheta`` so far; ``moment``: the
    same integrand times ``(cos theta, sin theta)``, for the bent normal
    (:func:`ssffao.reference.slices.bent_moment`).
    """

    p: tuple
    v: tuple
    t: tuple
    c: float
    s: float
    h: tuple
    prev: tuple
    prev_kind: int
    integral: float = 0.0
    moment: tuple = (0.0, 0.0)


def start_horizon(p, v, t, c, s, *, from_receiver: bool = True) -> Horizon:
    """The horizon at the tangent plane, ``(-s, c) / |(c, s)|``, nothing integrated; the
    receiver itself as the previous sample (the sheet is continuous from ``P``), or none
    for the far field alone (``from_receiver=False``). A normal perpendicular to the slice
    plane (``c = s = 0``) gets ``(1, 0)``: its cosine weight is 0 over the whole
    half-slice, so nothing can add to the integral (the fast path's rule)."""
    n = math.hypot(c, s)
    h = (-s / n, c / n) if n > 0 else (1.0, 0.0)
    return Horizon(p, v, t, c, s, h,
                   p if from_receiver else (0.0, 0.0),
                   PREV_POINT if from_receiver else PREV_NONE)


# --- distances along a ray -----------------------------------------------------------------

def _ray_segment_distance(p, w, q0, q1):
    """Distance from ``p`` along unit ``w`` to the segment ``q0 q1``, the hit clamped to
    the segment (a ray parallel to it takes ``q0``)."""
    e = _sub(q1, q0)
    rel = _sub(q0, p)
    denom = _cross(w, e)
    lam = _cross(rel, w) / denom if denom != 0 else math.nan
    lam = min(max(lam, 0.0), 1.0) if math.isfinite(lam) else 0.0
    return math.hypot(q0[0] + lam * e[0] - p[0], q0[1] + lam * e[1] - p[1])


def _ray_skirt_distance(p, w, s, down):
    """Distance from ``p`` along ``w`` to the half-line ``s + mu down`` (``mu >= 0``);
    ``inf`` where the ray does not reach it."""
    denom = _cross(w, down)
    if denom == 0:
        return math.inf
    rel = _sub(s, p)
    dist = _cross(rel, down) / denom
    mu = _cross(rel, w) / denom
    return dist if (math.isfinite(dist) and dist >= 0 and mu >= 0) else math.inf


# --- the integral over one piece ------------------------------------------------------------

def _piece_measure(ua, ub, width, c, s):
    """``G(theta_b) - G(theta_a)``: the integral of ``g = (n . w) sin(theta)`` over the
    piece from ``ua`` to ``ub`` (``width`` apart)."""
    return (c / 2 * (ub[1] ** 2 - ua[1] ** 2) + s / 2 * width
            - s / 2 * (ub[1] * ub[0] - ua[1] * ua[0]))


def _bent_moment(u, c, s):
    """``(G_c, G_s)`` at the unit vector ``u``: antiderivatives of ``g cos(theta)`` and
    ``g sin(theta)`` (:func:`ssffao.reference.slices.bent_moment`)."""
    return ((s * u[1] ** 3 - c * u[0] ** 3) / 3,
            c * u[1] ** 3 / 3 + s * (u[0] ** 3 / 3 - u[0]))


def line_integral_rational(ua, ub, width, c, s, x, e, radius):
    """The exact integral of ``g F(D)`` over the piece ``ua .. ub`` for the rational
    falloff and an occluder on the line ``x + mu e`` (``(V, t)`` frame, ``x`` relative to
    ``P``): :func:`ssffao.reference.slices.line_integral_rational` for one piece, where the
    derivation is written out."""
    n2 = e[0] ** 2 + e[1] ** 2
    ie2 = 1.0 / n2
    k2 = (_cross(x, e) / radius) ** 2 * ie2
    if k2 > K2_NEGLIGIBLE:                     # F < 1e-32 over the whole piece
        return 0.0
    ca, sa = ua[0] * e[0] + ua[1] * e[1], e[0] * ua[1] - e[1] * ua[0]
    cb, sb = ub[0] * e[0] + ub[1] * e[1], e[0] * ub[1] - e[1] * ub[0]
    sw = _cross(ua, ub)                        # sin(width)
    if k2 <= 1.0:
        ir = math.sqrt(k2 / (1.0 + k2))        # 1 / r
        j = width - ir * math.atan2(ir * sw * n2, ir * ir * (ca * cb) + sa * sb)
    else:
        r = math.sqrt(1.0 + 1.0 / k2)
        eps = (1.0 / k2) / (r + 1.0)           # r - 1, without cancellation
        xa, xb = ca * ca + r * (sa * sa), cb * cb + r * (sb * sb)
        pa, pb = sa * ca, sb * cb
        j = (eps * width - math.atan2(eps * (pb * xa - pa * xb), xa * xb + eps * eps * (pa * pb))) / r
    int_s = (width - (ca * cb - sa * sb) * ie2 * sw) / 2
    d_s = sw * ((sa * cb + ca * sb) * ie2)
    i_cos = (1.0 + 2.0 * k2) * j - 2.0 * int_s
    if k2 > 0.0:
        sa2, sb2 = sa * sa * ie2, sb * sb * ie2
        y = d_s / (sa2 + k2)
        # log((S_b + k^2) / (S_a + k^2)): log1p keeps a narrow piece's precision; where a
        # piece ends along the line (S_b near 0, y near -1) the ratio itself
        lg = math.log1p(y) if y > -0.5 else math.log((sb2 + k2) / (sa2 + k2))
        i_sin = d_s - k2 * lg
    else:
        i_sin = d_s
    cos2p = (e[0] * e[0] - e[1] * e[1]) * ie2
    sin2p = 2.0 * e[0] * e[1] * ie2
    a1 = (c * sin2p - s * cos2p) / 2
    b1 = (c * cos2p + s * sin2p) / 2
    return s / 2 * j + a1 * i_cos + b1 * i_sin


def _exact_on_line(ua, ub, width, c, s, x, e, radius, halfline):
    """``(integral of g F, integral of g)`` over the piece whose occluder is the line
    ``x + mu e``: all of it (a segment every ray of the piece meets) or, for a half-line
    (``halfline``: a skirt or a wall, starting at or above ``ua``), the rays up to ``e``'s
    own direction, the half-line's point at infinity; the others reach nothing."""
    u_end, w_end, hit = ub, width, True
    if halfline:
        ln = math.hypot(e[0], e[1])
        eh = (e[0] / ln, e[1] / ln) if ln > 0 else e
        hit = _cross(ua, eh) > 0
        u_end = eh if _cross(eh, ub) > 0 else ub
        w_end = _angle(_cross(ua, u_end), _dot(ua, u_end))
    part = line_integral_rational(ua, u_end, w_end, c, s, x, e, radius) if hit else 0.0
    return part, _piece_measure(ua, ub, width, c, s)


def _piece(ua, ub, width, hz: Horizon, dist, falloff, nodes, exact=None):
    """The integral of ``F(D) g`` over the piece from ``ua`` to ``ub``: ``(num, den,
    scale)`` with ``num * scale`` the integral of ``g F`` and ``den * scale`` that of ``g``.

    An empty piece gives zeros; one narrower than ``NARROW_INTERVAL`` one node, its
    bisector; a wider one ``exact(ua, ub, width)`` where given (``scale = 1``), otherwise
    the composite midpoint rule on ``nodes`` equal cells, made by repeated bisection of
    the two unit vectors. ``dist(omega)`` is the distance along ``omega`` (plane vector)."""
    sin_p, cos_p = _cross(ua, ub), _dot(ua, ub)
    if not sin_p > 0:
        return 0.0, 0.0, 1.0
    narrow = cos_p > 0 and sin_p < NARROW_SIN
    if not narrow and exact is not None:
        num, den = exact(ua, ub, width)
        return num, den, 1.0
    quad_depth = 0 if narrow else quadrature_depth(nodes)
    bounds = [ua, ub]
    for _ in range(quad_depth):
        refined = [bounds[0]]
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            refined += [_bisect(lo, hi), hi]
        bounds = refined
    num = den = 0.0
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        om = _bisect(lo, hi)
        omega = (om[0] * hz.v[0] + om[1] * hz.t[0], om[0] * hz.v[1] + om[1] * hz.t[1])
        g = max((hz.c * om[0] + hz.s * om[1]) * om[1], 0.0)
        num += g * float(falloff(dist(omega)))
        den += g
    return num, den, width / (1 << quad_depth)


def _clip_to_footprint(q0, s, edge, kind, perspective):
    """``q0`` moved along ``q0 -> s`` onto the view ray ``edge`` of the bin's near edge
    (its direction, perspective; its point, orthographic, where ``a`` is what counts).
    Not moved: without a previous point, for a sample on the ray itself (within
    ``EDGE_EPS``: the bin's first sample, whose ``lam`` is 1 but for rounding), or where
    the crossing is not strictly inside the segment."""
    if kind != PREV_POINT:
        return q0
    e = _sub(s, q0)
    if perspective:
        denom = _cross(e, edge)
        lam = -_cross(q0, edge) / denom if denom != 0 else math.nan
        off = abs(_cross(s, edge)) > EDGE_EPS * math.sqrt(_dot(s, s) * _dot(edge, edge))
    else:
        lam = (edge[0] - q0[0]) / e[0] if e[0] != 0 else math.nan
        off = abs(s[0] - edge[0]) > EDGE_EPS * (abs(s[0]) + abs(edge[0]))
    if off and math.isfinite(lam) and CLIP_EPS < lam < 1 - CLIP_EPS:
        return (q0[0] + lam * e[0], q0[1] + lam * e[1])
    return q0


def raise_interval(hz: Horizon, sample, valid: bool, falloff, *, perspective=True,
                   nodes: int = 4, closed_form: bool = False, mode: str = "segment",
                   near_edge=None) -> None:
    """One sample ``S`` (``sample = (a, b)``, ``valid`` False for sky or no data) updates
    ``hz`` in place: :func:`ssffao.reference.slices.horizon_update` for one receiver.

    1. **The test.** With ``w = S - P``, ``S`` raises the horizon iff ``w . t > 0`` and
       ``(w . V) sin(theta_h) > cos(theta_h) (w . t)`` (``w . V > cot(theta_h) (w . t)``
       without a division: the horizon may lie along ``V``).
    2. **The interval** ``[theta_S, theta_h]`` (``delta`` wide) has the cosine-weighted
       measure ``G(theta_h) - G(theta_S)`` and adds it times the mean falloff over it,
       ``sum F g / sum g``; with ``mode = "endpoint"`` the falloff is ``F(|S - P|)``.
    3. **The occluder** of the interval's rays (``mode = "segment"``): the segment from
       the previous point ``Q`` to ``S``; after a gap, ``S``'s skirt (the view ray behind
       ``S``); with no previous sample, ``|S - P|``.
    4. **A far-field sample** (``near_edge`` given: the view ray through its bin's near
       edge) stands for a bin whose content is a maximum: ``Q`` moves along ``QS`` to
       ``Q'`` on that ray (:func:`_clip_to_footprint`), and the interval splits at
       ``theta_Q'``: rays above ``Q'`` hit ``Q' S``, rays below hit the near-edge ray below
       ``Q'`` (the wall). Each piece is integrated (:func:`_piece`); where both pieces
       count, each sum becomes an integral (times its cell width) before they are added,
       so each piece is weighted by its angular width.
    5. The horizon becomes ``S``'s direction; ``S`` becomes the previous point (or, if not
       ``valid``, the next occluder is a skirt).
    """
    if mode not in ("segment", "endpoint"):
        raise ValueError(f"falloff distance mode must be 'segment' or 'endpoint', got {mode!r}")
    if closed_form and mode == "segment" and getattr(falloff, "code", None) != RATIONAL:
        raise ValueError("closed_form needs the rational falloff")
    p, vv, t, c, s = hz.p, hz.v, hz.t, hz.c, hz.s
    w = _sub(sample, p)
    wt, wv = _dot(w, t), _dot(w, vv)
    uh = hz.h
    if valid and wt > 0 and wv * uh[1] > uh[0] * wt:
        us = _unit((wv, wt))                          # S's direction in the (V, t) frame
        delta = _angle(uh[1] * us[0] - uh[0] * us[1], _dot(uh, us))   # theta_h - theta_S
        measure = _piece_measure(us, uh, delta, c, s)
        d_end = math.hypot(w[0], w[1])
        fmean = float(falloff(d_end))
        kind = hz.prev_kind
        if mode == "segment":
            q0, u_mid, wall = hz.prev, uh, (0.0, 1.0)
            if near_edge is not None:
                q0 = _clip_to_footprint(q0, sample, near_edge, kind, perspective)
                if perspective:
                    wall = _unit(near_edge)
                # split the interval at Q': all wall below theta_S, none above theta_h
                xq = _sub(q0, p)
                uq = (_dot(xq, vv), _dot(xq, t))
                lq = math.hypot(uq[0], uq[1])
                if kind == PREV_POINT and lq > 0:
                    uq = (uq[0] / lq, uq[1] / lq)
                    if _cross(us, uq) <= 0:
                        u_mid = us
                    elif _cross(uq, uh) > 0:
                        u_mid = uq
            down = _unit(sample) if perspective else (0.0, 1.0)

            def dist_segment(omega):
                if kind == PREV_POINT:
                    return _ray_segment_distance(p, omega, q0, sample)
                if kind == PREV_SKIRT:
                    return _ray_skirt_distance(p, omega, sample, down)
                return d_end

            def dist_wall(omega):
                return _ray_skirt_distance(p, omega, q0, wall)

            def frame(vec):                           # a plane vector in the (V, t) frame
                return (_dot(vec, vv), _dot(vec, t))

            def exact_segment(ua, ub, width):
                if kind == PREV_POINT:
                    x, e = frame(_sub(q0, p)), frame(_sub(sample, q0))
                else:
                    x, e = frame(_sub(sample, p)), frame(down)
                return _exact_on_line(ua, ub, width, c, s, x, e, falloff.radius,
                                      halfline=kind != PREV_POINT)

            def exact_wall(ua, ub, width):
                return _exact_on_line(ua, ub, width, c, s, frame(_sub(q0, p)), frame(wall),
                                      falloff.radius, halfline=True)

            w1 = _angle(_cross(us, u_mid), _dot(us, u_mid))
            num1, den1, f1 = _piece(us, u_mid, w1, hz, dist_segment, falloff, nodes,
                                    exact_segment if closed_form else None)
            num2, den2, f2 = _piece(u_mid, uh, delta - w1, hz, dist_wall, falloff, nodes,
                                    exact_wall if closed_form else None)
            if not (den1 > 0 and den2 > 0):           # one piece: its sums' ratio is the mean
                f1 = f2 = 1.0
            num, den = num1 * f1 + num2 * f2, den1 * f1 + den2 * f2
            if kind != PREV_NONE and den > 0:
                fmean = num / den
        hz.integral += measure * fmean
        # the bent normal's moment: F times G(theta_h) - G(theta_S) (slices.bent_moment)
        gh, gs_ = _bent_moment(uh, c, s), _bent_moment(us, c, s)
        hz.moment = (hz.moment[0] + fmean * (gh[0] - gs_[0]),
                     hz.moment[1] + fmean * (gh[1] - gs_[1]))
        hz.h = us
    if valid:
        hz.prev, hz.prev_kind = (float(sample[0]), float(sample[1])), PREV_POINT
    else:
        hz.prev_kind = PREV_SKIRT


# --- the marches ------------------------------------------------------------------------

def _frame(gbuffer: GBuffer, alpha, u, v, depth, normal):
    p, vv, t, c, s = receiver_frame(gbuffer.camera, alpha, np.float64(u), np.float64(v),
                                    np.float64(depth), np.asarray(normal, float))
    return (tuple(map(float, p)), tuple(map(float, vv)), tuple(map(float, t)), float(c),
            float(s))


def _plane(gbuffer, alpha, u, v, d):
    a, b = plane_coords(gbuffer.camera, alpha, np.float64(u), np.float64(v), np.float64(d))
    return (float(a), float(b))


def near_march(gbuffer: GBuffer, q, row: int, col: int, alpha: float, hz: Horizon,
               settings: Settings, limit: float = math.inf) -> None:
    """March the sheet densely from receiver ``(row, col)`` along ``alpha`` up to ``limit``
    pixels (in place): :func:`ssffao.reference.dense.dense_march` for one receiver.

    ``q`` is the sheet parameter (:func:`ssffao.geometry.sheet_param`, ``<= 0`` for sky).
    Each sample at distance ``t`` reads the sheet through the direction's stencil (the
    same vertex offsets and weights for every receiver), or through the general sampler
    where the stencil leaves the buffer, and is carried into the slice plane."""
    h, w = gbuffer.shape
    u0, v0 = col + 0.5, row + 0.5
    far = min(limit, math.hypot(h, w) + 1)
    dists, kinds = march_samples(alpha, far, settings)
    dr, dc, wgt = march_stencil(alpha, dists, kinds)
    persp = gbuffer.camera.is_perspective
    ca, sa = math.cos(alpha), math.sin(alpha)
    for i, dist in enumerate(dists):
        us, vs = u0 + dist * ca, v0 + dist * sa
        if not (on_hull(us, vs, (h, w)) and dist < limit):
            return                  # the buffer's hull is convex: the march never returns
        rows, cols = row + dr[i], col + dc[i]
        if np.all((rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)):
            vals = q[rows, cols]
            qs = 0.0
            for val, wt in zip(vals, wgt[i]):
                qs += float(val) * float(wt)
            if np.all(vals > 0):
                d = (1.0 / qs if qs != 0 else math.inf) if persp else qs
            else:
                d = math.inf
        else:
            d = float(sample_sheet(gbuffer.depth, gbuffer.camera, np.float64(us),
                                   np.float64(vs)))
        valid = math.isfinite(d)
        raise_interval(hz, _plane(gbuffer, alpha, us, vs, d if valid else 1.0), valid,
                       settings.falloff_fn, perspective=persp, nodes=settings.quadrature,
                       closed_form=settings.closed_form, mode=settings.falloff_distance)


def _sector_average(level, line: int, b: int, half_width: int):
    """The average end point of bin ``b`` over lines ``line - h .. line + h``, ``h`` the
    largest of ``0 .. half_width`` (binary search) whose window lies in the level and has
    data on every line: ``((a, b), ok)``, ``ok`` False where even the own line has none
    (:func:`ssffao.reference.proxy.sector_average` for one receiver)."""
    n_lines = level.valid.shape[0]
    if not (0 <= b < level.n_bins and 0 <= line < n_lines):
        return (0.0, 0.0), False

    def full(hw):
        lo, hi = line - hw, line + hw + 1
        return (hw >= 0 and lo >= 0 and hi <= n_lines
                and level.counts[hi, b] - level.counts[lo, b] == 2 * hw + 1)

    lo, hi = -1, int(half_width)
    while lo < hi:
        mid = (lo + hi + 1) // 2              # floor division: mid >= 0 here
        if full(mid):
            lo = mid
        else:
            hi = mid - 1
    hw = max(lo, 0)
    top, bot = line + hw + 1, line - hw
    n = 2 * hw + 1
    pt = ((level.sums[top, b, 0] - level.sums[bot, b, 0]) / n,
          (level.sums[top, b, 1] - level.sums[bot, b, 1]) / n)
    return (float(pt[0]), float(pt[1])), lo >= 0


def bin_sample(proxy, line: int, level: int, k: int, s_p: float, settings: Settings):
    """The sample of bin ``k`` of level ``level`` on the receiver's line: the sector
    average over the window of the bin centre's distance ``r = |(k + 1/2) B_l - s_P|``
    (unmirrored), and whether it has data."""
    lvl = proxy.levels[level]
    r = abs((k + 0.5) * lvl.size - s_p)
    width = settings.sector_scale * 2 * math.pi * r / settings.directions
    half = max(0, round((width - 1) / 2))     # half to even, as NumPy's round
    return _sector_average(lvl, line, k - lvl.k0, half)


def split_leaves(proxy, line: int, level: int, k: int, s_p: float, sigma: int,
                 settings: Settings):
    """The bins that stand for bin ``k`` of level ``level``, nearer first: the bin itself,
    or, across a depth jump, its two halves' leaves (the halves ``2k``, ``2k + 1`` of
    level ``level - 1``, split when both have data and their mean depths differ by more
    than ``lod_split``; :func:`ssffao.reference.farfield.split_bins` for one receiver)."""
    if settings.lod and settings.lod_split > 0 and level > 0:
        p0, ok0 = bin_sample(proxy, line, level - 1, 2 * k, s_p, settings)
        p1, ok1 = bin_sample(proxy, line, level - 1, 2 * k + 1, s_p, settings)
        if ok0 and ok1 and max(p0[1], p1[1]) > settings.lod_split * min(p0[1], p1[1]):
            near, far = (2 * k, 2 * k + 1) if sigma > 0 else (2 * k + 1, 2 * k)
            return (split_leaves(proxy, line, level - 1, near, s_p, sigma, settings)
                    + split_leaves(proxy, line, level - 1, far, s_p, sigma, settings))
    return [(level, k)]


def far_march(gbuffer: GBuffer, u: float, v: float, j: int, hz: Horizon, proxy,
              settings: Settings, trace: list | None = None) -> None:
    """Sample the proxy of half-direction ``j``'s orientation from the receiver at screen
    point ``(u, v)`` (in place): :func:`ssffao.reference.farfield.far_field` for one
    receiver.

    From the near field's end ``x`` (a level-0 bin boundary) the march takes bin after
    bin: the level rises (with LOD) while ``x`` is a boundary of the next level and that
    level's bins are no wider than ``far_spacing`` times the sector's width at their
    distance; it stops at the first bin past the end of its level. Each bin's leaves
    (:func:`split_leaves`) are sampled (:func:`bin_sample`), mirrored ``a -> -a`` for
    ``sigma = -1``, and raise the horizon with their near-edge view ray. ``trace``, if a
    list, receives ``(level, k, sample, ok, integral)`` for each sample, in march order
    (the golden vectors' per-sample arrays ``far_*``)."""
    _, sigma = orientation_of(j, settings.directions)
    grid = proxy.grid
    s_p, i_p = (float(x) for x in grid.coords(u, v))
    line = math.floor(i_p) - grid.line0
    b0 = settings.b0
    n_lev = len(proxy.levels) if settings.lod else 1
    ratio = far_ratio(settings)
    x = float(near_field_end(s_p, sigma, settings.near_radius, b0))
    level = 0
    alpha = grid.alpha if sigma > 0 else grid.alpha + math.pi
    e = grid.e
    persp = gbuffer.camera.is_perspective
    while True:
        if settings.lod:
            while level + 1 < n_lev:
                nxt = b0 * 2.0 ** (level + 1)
                if x % nxt == 0 and level_rises(nxt, ratio, x, sigma, s_p):
                    level += 1
                else:
                    break
        size = b0 * 2.0 ** level
        k = math.floor(x / size + 0.5) - (1 if sigma < 0 else 0)   # floor, not truncation
        x += sigma * size
        lvl = proxy.levels[level]
        if not 0 <= k - lvl.k0 < lvl.n_bins:      # the stop rule: past the level's end
            return
        for lev, kt in split_leaves(proxy, line, level, k, s_p, sigma, settings):
            sample, ok = bin_sample(proxy, line, lev, kt, s_p, settings)
            if sigma < 0:
                sample = (-sample[0], sample[1])
            bsize = b0 * 2.0 ** lev
            # the view ray through the bin's first sample, half a step inside its near edge
            s_near = (kt + 0.5) * bsize - sigma * (bsize / 2 - 0.5)
            edge = _plane(gbuffer, alpha, u + (s_near - s_p) * e[0],
                          v + (s_near - s_p) * e[1], 1.0)
            raise_interval(hz, sample, ok, settings.falloff_fn, perspective=persp,
                           nodes=settings.quadrature, closed_form=settings.closed_form,
                           mode=settings.falloff_distance, near_edge=edge)
            if trace is not None:
                trace.append((lev, kt, sample, ok, hz.integral))


def receiver_obscurance(gbuffer: GBuffer, settings: Settings | None = None, *, row: int,
                        col: int, method: str = "ssffao", proxies=None,
                        bent_normal: bool = False, trace: dict | None = None):
    """``(A, A_far)`` of the receiver at buffer pixel ``(row, col)``, one half-direction at
    a time in scalars; the vectorised reference's values at that pixel to rounding. With
    ``bent_normal``, ``(A, A_far, B)``: also the bent normal (a 3-tuple, view space; sky
    ``(0, 0, 0)``), :func:`_bent_normal`.

    ``A = (1/pi) sum_j W_j I_j`` with the slice weights ``W_j``; ``I_j`` is the near
    field's and then the far field's integral along half-direction ``j`` (``method =
    "ssffao"``), or the dense march to the buffer's edge (``"dense"``). A sky pixel is no
    receiver: ``(0, 0)``. ``proxies`` (one per orientation, from
    :func:`~ssffao.reference.proxy.build_proxy` on the unit-scaled buffer) may be passed in
    to share them between receivers; see :func:`proxies_for`. ``trace``, if a dict, gets
    for each half-direction ``j`` the list of its far-field samples (:func:`far_march`)."""
    settings = settings or Settings()
    if method not in SCALAR_METHODS:
        raise ValueError(f"method {method!r} has no scalar form; choose one of "
                         f"{', '.join(SCALAR_METHODS)}")
    gbuffer, settings = unit_scale(gbuffer, settings)
    h, w = gbuffer.shape
    if not (0 <= row < h and 0 <= col < w):
        raise ValueError(f"pixel ({row}, {col}) is outside the {h}x{w} buffer")
    depth = float(gbuffer.depth[row, col])
    if not math.isfinite(depth):
        return (0.0, 0.0, (0.0, 0.0, 0.0)) if bent_normal else (0.0, 0.0)
    normal = gbuffer.view_normals()[row, col]
    q = sheet_param(gbuffer.depth, gbuffer.camera)
    q = np.where(np.isfinite(gbuffer.depth), q, -1.0)
    n = settings.directions
    alphas = directions(n)
    u, v = col + 0.5, row + 0.5
    if method == "ssffao" and proxies is None:
        proxies = [build_proxy(gbuffer, settings, alphas[k]) for k in range(n // 2)]
    total, far, ends = [], [], []
    for j in range(n):
        hz = start_horizon(*_frame(gbuffer, alphas[j], u, v, depth, normal),
                           from_receiver=method == "dense" or not settings.far_only)
        ends.append(hz)
        if method == "dense":
            near_march(gbuffer, q, row, col, alphas[j], hz, settings)
            total.append(hz.integral)
            far.append(0.0)
            continue
        k, sigma = orientation_of(j, n)
        if not settings.far_only:
            s_p = float(sweep_grid(gbuffer.shape, alphas[k]).coords(u, v)[0])
            limit = abs(float(near_field_end(s_p, sigma, settings.near_radius, settings.b0))
                        - s_p)
            near_march(gbuffer, q, row, col, alphas[j], hz, settings, limit)
        near = hz.integral
        far_march(gbuffer, u, v, j, hz, proxies[k], settings,
                  None if trace is None else trace.setdefault(j, []))
        total.append(hz.integral)
        far.append(hz.integral - near)
    weights = slice_weights(gbuffer.camera, np.float64(u), np.float64(v), n)

    def obscurance(integrals):
        acc = 0.0
        for wj, ij in zip(weights, integrals):
            acc += float(wj) * ij
        return min(max(acc / math.pi, 0.0), 1.0)

    if bent_normal:
        return (obscurance(total), obscurance(far),
                _bent_normal(gbuffer, u, v, alphas, ends, weights, normal))
    return obscurance(total), obscurance(far)


def _bent_normal(gbuffer, u, v, alphas, ends, weights, normal):
    """The bent normal from the half-slices' final states: per half-slice the whole
    hemisphere's moment, ``G(u_n) - G((1, 0))`` with ``u_n = (-s, c) / |(c, s)|``, minus
    the occluded one (``hz.moment``), as ``m_V V_3 + m_t t_3`` in view space
    (``V_3 = V_a e_a + V_b e_b``, ``t_3`` alike, the slice axes ``e_a = (T^, 0)``,
    ``e_b = (q_x, q_y, -1) / kappa``); their sum weighted by ``W_j``, normalised (the
    normal where it is too short: nothing visible). See
    :func:`ssffao.reference.slices.bent_normal`."""
    from ..constants import BENT_MOMENT_MIN
    from .slices import slice_axes
    acc = [0.0, 0.0, 0.0]
    for alpha, hz, wj in zip(alphas, ends, weights):
        nrm = math.hypot(hz.c, hz.s)
        g_n = _bent_moment((-hz.s / nrm, hz.c / nrm), hz.c, hz.s)
        g_0 = _bent_moment((1.0, 0.0), hz.c, hz.s)
        m_v = (g_n[0] - g_0[0]) - hz.moment[0]
        m_t = (g_n[1] - g_0[1]) - hz.moment[1]
        e_a, e_b = (tuple(map(float, x)) for x in slice_axes(gbuffer.camera, alpha,
                                                             np.float64(u), np.float64(v)))
        for i in range(3):
            v3 = hz.v[0] * e_a[i] + hz.v[1] * e_b[i]
            t3 = hz.t[0] * e_a[i] + hz.t[1] * e_b[i]
            acc[i] += float(wj) * (m_v * v3 + m_t * t3)
    length = math.sqrt(acc[0] ** 2 + acc[1] ** 2 + acc[2] ** 2)
    if not length > BENT_MOMENT_MIN * (2 * math.pi / 3):
        return tuple(map(float, normal))
    return (acc[0] / length, acc[1] / length, acc[2] / length)


def proxies_for(gbuffer: GBuffer, settings: Settings | None = None):
    """The proxy of every orientation, for :func:`receiver_obscurance` on many pixels of
    one buffer (built on the unit-scaled buffer, as the receiver function uses it)."""
    settings = settings or Settings()
    gbuffer, settings = unit_scale(gbuffer, settings)
    alphas = directions(settings.directions)
    return [build_proxy(gbuffer, settings, alphas[k]) for k in range(settings.directions // 2)]
