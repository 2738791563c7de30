"""Stage 2: azimuthal decomposition, slice geometry, and the horizon integral.

Directions
----------
``N`` screen half-directions ``alpha_j = 2 pi j / N`` (screen vector
``e_j = (cos alpha_j, sin alpha_j)`` in ``(u, v)`` pixels, ``v`` down, so the angle turns
from ``+u`` toward ``+v``; view-space ``y`` points up, hence the ``-sin`` in ``T`` below). Orientation
``k = j mod K`` with ``K = N / 2`` sweeps both ways: ``alpha_{j+K} = alpha_j + pi``.

Slice planes and plane coordinates
----------------------------------
A screen line of direction ``alpha`` back-projects to a plane through the camera. Every
line of one orientation contains the 3-D direction ``T = (cos a / fx, -sin a / fy, 0)``
(orthographic: ``(cos a sx, -sin a sy, 0)``). With ``r = ((u-cx)/fx, -(v-cy)/fy)``,
``T^ = T / |T|``, ``rho = r . T^`` and ``q = |r - rho T^|`` (constant along a line), a
point at depth ``d`` has orthonormal in-plane coordinates

    a = d rho,   b = d sqrt(1 + q^2)          (perspective)
    a = rho,     b = d                        (orthographic)

``a`` runs along ``T``, ``b`` is the depth in the plane's own frame: within one line,
"highest" (smallest ``b``) is exactly "smallest depth". Rotating about the ``T`` axis keeps
``(a, b)``, so points of neighbouring lines are carried into a receiver's plane with their
``(a, b)`` unchanged.

For a receiver ``P = (a_P, b_P)``, ``V = -P / |P|`` (orthographic ``(0, -1)``) points to
the camera and ``t = (-V_b, V_a)`` along the half-direction. A direction in the half-slice
is ``w(theta) = cos(theta) V + sin(theta) t``, ``theta`` in ``[0, pi]`` measured from ``V``.

The integral
------------
With ``dw = sin(theta) dtheta dphi`` (``phi`` the azimuth around ``V``),

    A = (1/pi) sum_j  W_j  integral F(D(theta)) (n . w(theta)) sin(theta) dtheta

over the occluded ``theta`` of half-slice ``j``. ``n . w = c cos(theta) + s sin(theta)``
with ``c = n . V``, ``s = n . t``; the normal hemisphere ends at the tangent angle
``theta_n = atan2(c, -s)``. For ``F = 1`` the integral has the antiderivative

    G(theta) = c sin^2(theta) / 2 + s (theta / 2 - sin(2 theta) / 4).

``W_j`` is the azimuthal width of half-slice ``j`` around ``V``: the angle between the
in-slice tangents ``t(alpha_j - pi/N)`` and ``t(alpha_j + pi/N)``. Under perspective,
equal screen angles are not equal azimuths around an off-centre view vector; these
widths sum to ``2 pi`` for every pixel, so a fully occluded hemisphere gives ``A = 1``.

Horizon update
--------------
Marching outward, a sample ``S`` with angle ``theta_S`` below the current horizon
``theta_h`` (i.e. higher) raises it. The rays of ``[theta_S, theta_h]`` first hit the
height field between the previous sample ``Q`` and ``S``; ``D(theta)`` is the exact distance
along ``w(theta)`` to the segment ``QS`` (docs/ALGORITHM.md, the falloff distance). With no previous
sample ``D = |S - P|``; after a gap (sky, no data) the previous surface is ``S``'s skirt,
the view ray behind ``S``. The interval adds ``integral g F(D(theta)) dtheta``,
``g = (n . w) sin(theta)``, over ``[theta_S, theta_h]``:

* for the rational falloff (``piece_integral="closed_form"``, the default), exactly
  (:func:`line_integral_rational`: one ``atan2`` and one ``log1p`` per piece;
  docs/ALGORITHM.md derives it);
* for any other falloff, or with ``piece_integral="midpoint"``, as
  ``(G(theta_h) - G(theta_S)) * sum_i w_i g_i F(D(theta_i)) /
  sum_i w_i g_i`` with the composite midpoint rule in the angle: the interval is cut into
  ``quadrature`` (a power of 2, default 4) equal cells by repeated bisection of the two
  unit directions, and each cell's centre direction is a node (no trigonometry): exact
  for constant ``F``;
* for a piece narrower than ``NARROW_INTERVAL`` = 0.05 rad, by one node (its bisector),
  whatever the falloff.

The integrand is smooth within a piece; where the distance model changes inside an
interval (below a clipped start, see below) the interval is split there into two pieces,
each integrated as above and weighted by its angular width. The horizon is kept
as the unit vector ``(cos theta_h, sin theta_h)``; a sample raises it iff
``(w . V) sin(theta_h) > cos(theta_h) (w . t)`` and ``w . t > 0`` (the test
``w . V > cot(theta_h) (w . t)`` without its division: the horizon may lie along ``V``).
A far-field proxy sample stands for a bin of the receiver's line whose value is a
maximum: rays of the raised interval cleared every earlier bin, so ``Q`` is first moved
along ``QS`` to ``Q'`` on the view ray through the bin's near edge, and rays passing below
``Q'`` hit that view ray below ``Q'`` (the surface is taken to rise at the bin's near
edge, the most occluding shape the bin's maximum allows).
``falloff_distance="endpoint"`` uses ``F(|S - P|)`` instead (the cruder estimator).
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import Camera
from ..constants import (BENT_MOMENT_MIN, CLIP_EPS, EDGE_EPS, K2_NEGLIGIBLE,  # noqa: F401
                         NARROW_INTERVAL, NARROW_SIN)
from ..falloff import RATIONAL

__all__ = [
    "directions", "orientation_of", "plane_coords", "receiver_frame", "slice_weights",
    "tangent_angle", "occluded_measure", "HorizonState", "horizon_update",
    "line_integral_rational", "halfline_end", "obscurance", "bent_moment",
    "unoccluded_moment", "slice_axes", "bent_normal", "quadrature_depth",
]

PREV_NONE, PREV_POINT, PREV_SKIRT = 0, 1, 2


def directions(n: int) -> np.ndarray:
    """Screen angles ``alpha_j = 2 pi j / N`` of the ``N`` half-directions."""
    return 2 * np.pi * np.arange(n) / n


def orientation_of(j: int, n: int):
    """Sweep orientation ``k`` and sense ``sigma`` (+1 / -1) of half-direction ``j``."""
    k = n // 2
    return j % k, (1 if j < k else -1)


def t_axis(camera: Camera, alpha: float):
    """``(thx, thy, |T|)``: the unit in-plane axis ``T^ = T / |T|`` shared by every screen
    line of direction ``alpha``, ``T = (cos a / fx, -sin a / fy)`` (orthographic:
    ``(cos a sx, -sin a sy)``), and ``|T|``, the change of ``rho`` per pixel along the line."""
    if camera.is_perspective:
        tx, ty = math.cos(alpha) / camera.fx, -math.sin(alpha) / camera.fy
    else:
        tx, ty = math.cos(alpha) * camera.sx, -math.sin(alpha) * camera.sy
    n = math.sqrt(tx * tx + ty * ty)
    return tx / n, ty / n, n


def _t_hat(camera: Camera, alpha):
    thx, thy, _ = t_axis(camera, alpha)
    return np.array([thx, thy])


def plane_coords(camera: Camera, alpha: float, u, v, d):
    """In-plane coordinates ``(a, b)`` of screen points ``(u, v)`` at depth ``d`` for
    sweep direction ``alpha`` (see the module docstring)."""
    th = _t_hat(camera, alpha)
    rx, ry = camera.ray_xy(u, v)
    rho = rx * th[0] + ry * th[1]
    if camera.is_perspective:
        qx, qy = rx - rho * th[0], ry - rho * th[1]
        with np.errstate(invalid="ignore"):
            return d * rho, d * np.sqrt(1.0 + qx * qx + qy * qy)
    return np.broadcast_to(rho, np.shape(d)).astype(float), np.asarray(d, float)


def line_ray(camera: Camera, alpha: float, line):
    """The in-plane ray of the sweep line whose centre is ``line`` pixels across
    (``line = l + 1/2``): ``(rho_0, kappa)`` at its point ``s = 0``.

    Along a line the plane is fixed, so ``kappa = sqrt(1 + q^2)`` (``q = T^ x r``, the
    same for every point of the line) is constant and ``rho`` grows linearly:
    ``rho(s) = rho_0 + s |T|``. A sample at depth ``d`` and coordinate ``s`` has
    ``(a, b) = (d rho(s), d kappa)`` (orthographic: ``(rho(s), d)``). The proxy computes its
    samples this way (no square root per sample); :func:`plane_coords` gives the same
    values to rounding."""
    thx, thy, _ = t_axis(camera, alpha)
    ca, sa = math.cos(alpha), math.sin(alpha)
    line = np.asarray(line, float)
    rx, ry = camera.ray_xy(-line * sa, line * ca)
    rho = rx * thx + ry * thy
    if not camera.is_perspective:
        return rho, np.ones_like(rho)
    q = thx * ry - thy * rx
    return rho, np.sqrt(1.0 + q * q)


def _plane_axes(camera: Camera, alpha: float, u, v):
    """The pieces of the slice plane's 3-D basis at pixels ``(u, v)``: ``(T^, q_x, q_y,
    kappa)`` with ``(q_x, q_y) = r - rho T^`` the view ray's component across ``T^`` and
    ``kappa = sqrt(1 + q_x^2 + q_y^2)``, so that ``e_a = (T^, 0)`` and ``e_b = (q_x, q_y,
    -1) / kappa``. Orthographic: ``q = 0``, ``kappa = 1`` (``e_b = (0, 0, -1)``)."""
    th = _t_hat(camera, alpha)
    if not camera.is_perspective:
        return th, 0.0, 0.0, 1.0
    rx, ry = camera.ray_xy(u, v)
    rho = rx * th[0] + ry * th[1]
    qx, qy = rx - rho * th[0], ry - rho * th[1]
    return th, qx, qy, np.sqrt(1.0 + qx * qx + qy * qy)


def receiver_frame(camera: Camera, alpha: float, u, v, d, normal):
    """Slice frame of receivers at ``(u, v)`` with depth ``d`` and view-space ``normal``
    ``(..., 3)`` for half-direction ``alpha``.

    The plane's 3-D basis is ``e_a = (T^, 0)`` and ``e_b = (q_x, q_y, -1) / kappa``
    (:func:`_plane_axes`; the same axes as :func:`slice_axes`), so the normal's
    in-plane components are ``n_a = n . e_a``, ``n_b = n . e_b`` and ``c = n . V``,
    ``s = n . t`` follow in the ``(a, b)`` frame. Normals reach here facing the viewer
    (``c >= 0``: ``GBuffer.view_normals`` bends those that face away; docs/ALGORITHM.md,
    the normal contract).

    Returns ``P (…, 2), V (…, 2), t (…, 2), c = n.V, s = n.t``.
    """
    th, qx, qy, kappa = _plane_axes(camera, alpha, u, v)
    a, b = plane_coords(camera, alpha, u, v, d)
    p = np.stack([a, b], axis=-1)
    n_a = normal[..., 0] * th[0] + normal[..., 1] * th[1]
    if camera.is_perspective:
        vv = -p / np.linalg.norm(p, axis=-1, keepdims=True)
        n_b = (normal[..., 0] * qx + normal[..., 1] * qy - normal[..., 2]) / kappa
    else:
        vv = np.zeros_like(p)
        vv[..., 1] = -1.0
        n_b = -normal[..., 2]
    t = np.stack([-vv[..., 1], vv[..., 0]], axis=-1)
    c = n_a * vv[..., 0] + n_b * vv[..., 1]
    s = n_a * t[..., 0] + n_b * t[..., 1]
    return p, vv, t, c, s


def slice_weights(camera: Camera, u, v, n: int) -> np.ndarray:
    """Azimuthal widths ``W_j`` (radians) of the ``n`` half-slices around each pixel's
    view vector, shape ``(n,) + u.shape``; they sum to ``2 pi``.

    ``W_j`` is the angle between the projections onto the plane normal to ``V`` of the
    3-D screen directions ``T(alpha_j -+ pi / n)``.
    """
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    view = camera.view_dirs(u, v)
    edges = directions(n) - np.pi / n

    def tangent(alpha):
        th = _t_hat(camera, alpha)
        t3 = np.array([th[0], th[1], 0.0])
        t = t3 - (view @ t3)[..., None] * view
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    ts = [tangent(a) for a in edges]
    out = np.empty((n,) + u.shape)
    for j in range(n):
        t0, t1 = ts[j], ts[(j + 1) % n]
        cross = np.linalg.norm(np.cross(t0, t1), axis=-1)
        out[j] = np.arctan2(cross, np.sum(t0 * t1, axis=-1))
    return out


def tangent_angle(c, s):
    """``theta_n = atan2(c, -s)``: where the normal hemisphere ends in the half-slice."""
    return np.arctan2(c, -s)


def occluded_measure(theta_lo, theta_hi, c, s):
    """``G(theta_hi) - G(theta_lo)``: the cosine-weighted measure of
    ``[theta_lo, theta_hi]`` in a half-slice (``F = 1``)."""
    def g(th):
        return c * np.sin(th) ** 2 / 2 + s * (th / 2 - np.sin(2 * th) / 4)
    return g(theta_hi) - g(theta_lo)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _ray_segment_distance(p, w, q0, q1):
    """Distance from ``p`` along unit ``w`` to segment ``q0 q1`` (clamped to it)."""
    e = q1 - q0
    denom = _cross(w, e)
    rel = q0 - p
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = _cross(rel, w) / denom
    lam = np.where(np.isfinite(lam), np.clip(lam, 0.0, 1.0), 0.0)
    hit = q0 + lam[..., None] * e
    return np.linalg.norm(hit - p, axis=-1)


def _ray_skirt_distance(p, w, s, down):
    """Distance from ``p`` along ``w`` to the half-line ``s + mu down`` (``mu >= 0``),
    ``inf`` if the ray does not reach it."""
    denom = _cross(w, down)
    rel = s - p
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = _cross(rel, down) / denom
        mu = _cross(rel, w) / denom
    ok = np.isfinite(dist) & (dist >= 0) & (mu >= 0)
    return np.where(ok, dist, np.inf)


class HorizonState:
    """Per receiver-direction march state: horizon angle, previous sample, integral.

    ``theta``: current horizon (starts at the tangent angle); ``prev``, ``prev_kind``:
    the previous sample and whether it is a point, a skirt (after a gap) or none;
    ``integral``: accumulated ``integral F (n.w) sin(theta) dtheta``; ``moment``: the same
    integrand times ``(cos theta, sin theta)`` (for the bent normal, :func:`bent_moment`).

    A march that starts at the receiver (dense, near field) starts with ``P`` itself as
    the previous sample: the sheet is continuous from ``P``, so rays below the first
    sample's horizon hit it at once (``D = 0``). The far field alone starts with no
    previous sample and uses ``D = |S - P|`` for its first raise.
    """

    def __init__(self, p, vv, t, c, s, *, from_receiver: bool = True):
        self.p, self.v, self.t, self.c, self.s = p, vv, t, c, s
        # the horizon as the unit vector (cos theta_h, sin theta_h) in the (V, t) frame;
        # it starts at the tangent direction (-s, c) / |(c, s)|, i.e. theta_n; a normal
        # perpendicular to the slice plane (c = s = 0, cosine weight 0 everywhere) gets
        # (1, 0), where nothing rises above it
        norm = np.hypot(c, s)
        safe = np.where(norm > 0, norm, 1.0)
        self.h = np.where((norm > 0)[..., None], np.stack([-s / safe, c / safe], axis=-1),
                          np.array([1.0, 0.0]))
        shape = c.shape
        self.prev = p.copy() if from_receiver else np.zeros(shape + (2,))
        self.prev_kind = np.full(shape, PREV_POINT if from_receiver else PREV_NONE, np.int8)
        self.integral = np.zeros(shape)
        # integral F(D) g (cos theta, sin theta) dtheta: the occluded part of the bent
        # normal's moment (bent_moment)
        self.moment = np.zeros(shape + (2,))

    @property
    def theta(self):
        """The horizon angle ``theta_h`` from ``V``."""
        return np.arctan2(self.h[..., 1], self.h[..., 0])

    @property
    def cot(self):
        """``cot(theta_h)``: a sample with ``w . t > 0`` raises the horizon iff
        ``w . V > cot(theta_h) (w . t)``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.h[..., 0] / self.h[..., 1]


def _clip_to_footprint(q0, s, edge, kind, perspective):
    """Move ``q0`` along the segment ``q0 -> s`` to where it meets the view ray ``edge``.

    A sample ``s`` on the ray (within ``EDGE_EPS``: the angle between them, perspective;
    the fraction of ``a``, orthographic) is the bin's first sample itself, and is not
    clipped: its ``lam`` is 1 but for rounding, which must not decide (docs/ALGORITHM.md
    2.6)."""
    e = s - q0
    with np.errstate(divide="ignore", invalid="ignore"):
        if perspective:
            lam = -_cross(q0, edge) / _cross(e, edge)
            off = np.abs(_cross(s, edge)) > EDGE_EPS * np.sqrt(
                np.sum(s * s, -1) * np.sum(edge * edge, -1))
        else:
            lam = (edge[:, 0] - q0[:, 0]) / e[:, 0]
            off = np.abs(s[:, 0] - edge[:, 0]) > EDGE_EPS * (np.abs(s[:, 0]) +
                                                             np.abs(edge[:, 0]))
    clip = ((kind == PREV_POINT) & off & np.isfinite(lam) & (lam > CLIP_EPS)
            & (lam < 1 - CLIP_EPS))
    out = q0.copy()
    out[clip] = q0[clip] + lam[clip, None] * e[clip]
    return out


def _bisect(a, b):
    """Unit bisector of unit vectors ``a`` and ``b`` (less than pi apart)."""
    m = a + b
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def _angle(sin_p, cos_p):
    """``atan2(sin_p, cos_p)``, by the arcsine series where the angle is below
    ``NARROW_INTERVAL`` (error < 1e-12; the fast path avoids ``atan2`` there)."""
    s2 = sin_p * sin_p
    series = sin_p * (1 + s2 * (1 / 6 + s2 * (3 / 40 + s2 * (5 / 112))))
    return np.where((cos_p > 0) & (sin_p < NARROW_SIN), series, np.arctan2(sin_p, cos_p))


def _piece_measure(ua, ub, width, c, s):
    """``G(theta_b) - G(theta_a)`` from the unit vectors ``ua``, ``ub`` and the angle
    ``width`` between them: the integral of ``g`` over the piece."""
    return (c / 2 * (ub[:, 1] ** 2 - ua[:, 1] ** 2) + s / 2 * width
            - s / 2 * (ub[:, 1] * ub[:, 0] - ua[:, 1] * ua[:, 0]))


def line_integral_rational(ua, ub, width, c, s, x, e, radius):
    """The exact integral of ``g F(D)`` over the directions from ``ua`` to ``ub``, for the
    rational falloff ``F = 1 / (1 + (D / R)^2)`` and an occluder on the line ``x + mu e``.

    ``ua``, ``ub``: unit vectors (``(cos, sin)`` in the ``(V, t)`` frame) with ``ua x ub > 0``,
    ``width`` the angle between them; ``x``, ``e``: a point of the line relative to ``P`` and
    its direction (any length), in the same frame. Every ray of the piece is taken to hit
    the line (the caller restricts the piece to the rays that do).

    Derivation (docs/ALGORITHM.md, "The raise integral in closed form"): with ``phi`` the
    angle of ``e`` and ``psi = theta - phi``, the ray of angle ``theta`` meets the line at
    ``D = |h| / |sin psi|``, ``h = x x e / |e|``, so with ``k^2 = (h / R)^2`` and
    ``S = sin^2 psi``

        F = S / (S + k^2),     g = a0 + a1 cos 2 psi + b1 sin 2 psi,

    ``a0 = s / 2``, ``a1 = (c sin 2 phi - s cos 2 phi) / 2``,
    ``b1 = (c cos 2 phi + s sin 2 phi) / 2``. Then

        integral g F = a0 J + a1 ((1 + 2 k^2) J - 2 integral S)
                       + b1 (Delta S - k^2 log((S_b + k^2) / (S_a + k^2)))

    with ``J = integral S / (S + k^2) dpsi = Delta psi - Delta Phi / r``,
    ``r = sqrt(1 + 1 / k^2)``, ``Phi = arg(cos psi + i r sin psi)``. For ``k^2 > 1``, ``J`` is
    evaluated as ``(epsilon Delta psi - Delta delta) / r`` with ``epsilon = r - 1`` and
    ``delta = Phi - psi = arg(cos^2 psi + r sin^2 psi + i epsilon sin psi cos psi)``, which
    keeps its relative precision when ``k`` is large (``J ~ integral S / k^2``). Every
    difference of a function at the two ends is formed from products with ``sin(width)``
    (``Delta S = sin(width) sin(psi_a + psi_b)``), so narrow pieces lose nothing either.
    Beyond ``k^2 = 1e32`` (``F < 1e-32``) the integral is taken as 0.
    """
    n2 = e[:, 0] ** 2 + e[:, 1] ** 2
    ie2 = 1.0 / n2
    k2 = (_cross(x, e) / radius) ** 2 * ie2
    # cos psi and sin psi at both ends, times |e| (only their products are needed)
    ca = ua[:, 0] * e[:, 0] + ua[:, 1] * e[:, 1]
    sa = e[:, 0] * ua[:, 1] - e[:, 1] * ua[:, 0]
    cb = ub[:, 0] * e[:, 0] + ub[:, 1] * e[:, 1]
    sb = e[:, 0] * ub[:, 1] - e[:, 1] * ub[:, 0]
    sw = _cross(ua, ub)                               # sin(width) = sin(psi_b - psi_a)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        small = k2 <= 1.0
        ir = np.sqrt(k2 / (1.0 + k2))                  # 1 / r
        j_small = width - ir * np.arctan2(ir * sw * n2, ir * ir * (ca * cb) + sa * sb)
        r = np.sqrt(1.0 + 1.0 / k2)
        eps = (1.0 / k2) / (r + 1.0)                   # r - 1
        xa, xb = ca * ca + r * (sa * sa), cb * cb + r * (sb * sb)
        pa, pb = sa * ca, sb * cb
        j_large = (eps * width - np.arctan2(eps * (pb * xa - pa * xb),
                                            xa * xb + eps * eps * (pa * pb))) / r
        j = np.where(small, j_small, j_large)
        int_s = (width - (ca * cb - sa * sb) * ie2 * sw) / 2
        d_s = sw * ((sa * cb + ca * sb) * ie2)
        i_cos = (1.0 + 2.0 * k2) * j - 2.0 * int_s
        # log((S_b + k^2) / (S_a + k^2)) as log1p of Delta S / (S_a + k^2), which keeps a
        # narrow piece's precision; where that ratio is small (S_b near 0: a piece ending
        # along the line, where Delta S cancels S_a) from S_b itself (1 + y rounded to 0
        # or below gave inf or nan)
        sa2, sb2 = sa * sa * ie2, sb * sb * ie2
        y = d_s / (sa2 + k2)
        lg = np.where(y > -0.5, np.log1p(y), np.log((sb2 + k2) / (sa2 + k2)))
        i_sin = np.where(k2 > 0.0, d_s - k2 * lg, d_s)
    cos2p = (e[:, 0] * e[:, 0] - e[:, 1] * e[:, 1]) * ie2
    sin2p = 2.0 * e[:, 0] * e[:, 1] * ie2
    a1 = (c * sin2p - s * cos2p) / 2
    b1 = (c * cos2p + s * sin2p) / 2
    out = s / 2 * j + a1 * i_cos + b1 * i_sin
    return np.where(k2 > K2_NEGLIGIBLE, 0.0, out)


def halfline_end(ua, ub, e):
    """The rays of the piece ``ua .. ub`` that reach a half-line starting at or above
    ``ua`` with direction ``e``: those up to ``e``'s own direction (the half-line's point
    at infinity). Returns ``(u_end, hit)``: the end of the rays that hit (``ub`` or
    ``e / |e|``) and whether any ray does (``ua x e > 0``)."""
    ln = np.hypot(e[:, 0], e[:, 1])
    eh = e / np.where(ln > 0, ln, 1.0)[:, None]
    hit = _cross(ua, eh) > 0
    before = _cross(eh, ub) > 0                    # e's direction comes before ub
    return np.where(before[:, None], eh, ub), hit


def _exact_on_line(ua, ub, width, c, s, x, e, radius, halfline):
    """``(integral of g F, integral of g)`` over the piece ``ua .. ub`` whose occluder is the
    line ``x + mu e``: all of it (a segment that every ray of the piece meets) or, where
    ``halfline``, the rays up to ``e``'s direction (:func:`halfline_end`; the others
    reach nothing, ``F = 0``)."""
    u_end, hit = halfline_end(ua, ub, e)
    u_end = np.where(halfline[:, None], u_end, ub)
    hit = hit | ~halfline
    w_end = np.where(halfline, _angle(_cross(ua, u_end), np.sum(ua * u_end, -1)), width)
    part = line_integral_rational(ua, u_end, w_end, c, s, x, e, radius)
    return np.where(hit, part, 0.0), _piece_measure(ua, ub, width, c, s)


def quadrature_depth(nodes: int) -> int:
    """Halvings of a composite midpoint rule with ``nodes`` nodes (a power of 2)."""
    depth = int(nodes).bit_length() - 1
    if 1 << depth != nodes:
        raise ValueError(f"quadrature nodes must be a power of 2, got {nodes}")
    return depth


def _piece(ua, ub, width, vv, t, c, s, dist, falloff, nodes, exact=None):
    """The integral of ``F(D) g`` over the angles from unit vectors ``ua`` to ``ub``
    (``(cos, sin)`` in the (V, t) frame, ``width`` apart), with ``g = (n . w)(w . t)``.

    Pieces narrower than ``NARROW_INTERVAL`` get a single node (the bisector of ``ua`` and
    ``ub``). A wider piece is integrated by ``exact(ua, ub, width, sel)`` where given
    (the rational falloff: :func:`line_integral_rational`), otherwise by the composite
    midpoint rule: the piece is cut into ``nodes`` equal angular cells by repeated
    bisection (no trigonometry); each cell's centre (the bisector of its ends) is one node.

    Returns per receiver ``(num, den, scale)``: for the quadrature ``num = sum_i g_i F(D_i)``
    and ``den = sum_i g_i``, and ``scale`` (the cell width) turns them into the piece's
    integrals of ``g F`` and ``g``; an exact piece returns those integrals with
    ``scale = 1``. ``dist(omega)`` gives ``D``.
    """
    sin_p = _cross(ua, ub)
    cos_p = np.sum(ua * ub, axis=-1)
    empty = ~(sin_p > 0)
    narrow = (cos_p > 0) & (sin_p < NARROW_SIN)
    num = np.zeros(len(c))
    den = np.zeros(len(c))
    scale = np.ones(len(c))
    quad_depth = quadrature_depth(nodes)
    wide = ~narrow & ~empty
    if exact is not None:
        if wide.any():
            num[wide], den[wide] = exact(ua[wide], ub[wide], width[wide], wide)
        wide = np.zeros_like(wide)
    for depth, use in ((0, narrow & ~empty), (quad_depth, wide)):
        if not use.any():
            continue
        bounds = [ua[use], ub[use]]
        for _ in range(depth):
            refined = [bounds[0]]
            for lo, hi in zip(bounds[:-1], bounds[1:]):
                refined += [_bisect(lo, hi), hi]
            bounds = refined
        cc, ss = c[use], s[use]
        nu, de = np.zeros(use.sum()), np.zeros(use.sum())
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            om = _bisect(lo, hi)
            omega = om[:, :1] * vv[use] + om[:, 1:] * t[use]
            g = np.maximum((cc * om[:, 0] + ss * om[:, 1]) * om[:, 1], 0.0)
            nu += g * falloff(dist(omega, use))
            de += g
        num[use], den[use] = nu, de
        scale[use] = width[use] / (1 << depth)
    return num, den, scale


def horizon_update(state: HorizonState, sample, valid, falloff, *, camera_perspective=True,
                   nodes: int = 4, closed_form: bool = False, mode: str = "segment",
                   active=None, near_edge=None):
    """Update ``state`` with one sample per receiver.

    The same update for one receiver, in scalars and step by step, is
    :func:`ssffao.reference.one_receiver.raise_interval` (tested equal to this one; in
    the fast path :func:`ssffao.fast.slices.raise_interval`). docs/ALGORITHM.md gives it
    as pseudo-code, with the weighting of the two pieces of a split interval.

    Parameters
    ----------
    state : HorizonState
    sample : ndarray (…, 2)
        In-plane coordinates ``(a, b)`` of the sample ``S``.
    valid : ndarray of bool (…)
        False where there is no geometry (sky, no data): the next sample's previous
        surface becomes a skirt.
    falloff : Falloff
    camera_perspective : bool
        Skirts run along view rays: from the origin through ``S`` (perspective) or
        along ``+b`` (orthographic).
    nodes : int
        Nodes (a power of 2) of the composite midpoint rule per piece of a raised interval.
    closed_form : bool
        Integrate wide pieces exactly (:func:`line_integral_rational`; the falloff must be
        the rational one) instead of by the midpoint rule.
    mode : {"segment", "endpoint"}
        Falloff distance: exact distance to the segment, or ``|S - P|``.
    active : ndarray of bool (…), optional
        Receivers to update (others untouched).
    near_edge : ndarray (…, 2), optional
        For a sparse sample standing for a footprint (a proxy bin, a MIP texel): the
        direction (perspective) or position (orthographic, ``a``) of the view ray through
        the footprint's near edge. The segment from the previous sample is clipped to start
        on that ray (rays of the raised interval cleared every earlier footprint, so they
        cannot hit the part of the segment over them), and rays passing below the clipped
        start hit the near-edge view ray below it.
    """
    if active is None:
        active = np.ones(state.c.shape, bool)
    w = sample - state.p
    wt = np.sum(w * state.t, axis=-1)
    wv = np.sum(w * state.v, axis=-1)
    # w . V > cot(theta_h) (w . t), multiplied by sin(theta_h) >= 0 (no division: the
    # horizon may lie along V, sin = 0)
    raise_ = active & valid & (wt > 0) & (wv * state.h[..., 1] > state.h[..., 0] * wt)
    if np.any(raise_):
        idx = np.nonzero(raise_)
        p, vv, t = state.p[idx], state.v[idx], state.t[idx]
        c, s = state.c[idx], state.s[idx]
        sp = sample[idx]
        # unit horizon vectors (cos, sin) of the new sample S and of the old horizon H
        us_ = np.stack([wv[idx], wt[idx]], axis=-1) / np.hypot(wv[idx], wt[idx])[:, None]
        uh = state.h[idx]
        sin_d = uh[:, 1] * us_[:, 0] - uh[:, 0] * us_[:, 1]
        cos_d = uh[:, 0] * us_[:, 0] + uh[:, 1] * us_[:, 1]
        delta = _angle(sin_d, cos_d)              # theta_h - theta_S > 0
        measure = _piece_measure(us_, uh, delta, c, s)
        d_end = np.linalg.norm(sp - p, axis=-1)
        if mode not in ("segment", "endpoint"):
            raise ValueError(f"falloff distance mode must be 'segment' or 'endpoint', got "
                             f"{mode!r}")
        kind = state.prev_kind[idx]
        fmean = falloff(d_end)
        if mode == "segment":
            q0 = state.prev[idx].copy()
            u_mid = uh.copy()            # where the segment piece ends and the wall begins
            wall = np.zeros_like(sp)
            wall[:, 1] = 1.0
            if near_edge is not None:
                ne = near_edge[idx]
                q0 = _clip_to_footprint(q0, sp, ne, kind, camera_perspective)
                if camera_perspective:
                    wall = ne / np.linalg.norm(ne, axis=-1, keepdims=True)
                # split the interval at the angle of the clipped start Q'
                xq = q0 - p
                uq = np.stack([np.sum(xq * vv, -1), np.sum(xq * t, -1)], axis=-1)
                lq = np.linalg.norm(uq, axis=-1)
                ok = (kind == PREV_POINT) & (lq > 0)
                uq = np.where(ok[:, None], uq / np.where(lq > 0, lq, 1.0)[:, None], uh)
                below_s = _cross(us_, uq) <= 0           # theta_Q' <= theta_S: all wall
                inside = _cross(uq, uh) > 0              # theta_Q' < theta_h: split there
                u_mid = np.where((ok & below_s)[:, None], us_,
                                 np.where((ok & inside)[:, None], uq, uh))
            if camera_perspective:
                down = sp / np.linalg.norm(sp, axis=-1, keepdims=True)
            else:
                down = np.zeros_like(sp)
                down[:, 1] = 1.0
            point = kind == PREV_POINT
            skirt = kind == PREV_SKIRT

            def dist_segment(omega, sel):
                d_seg = _ray_segment_distance(p[sel], omega, q0[sel], sp[sel])
                d_skirt = _ray_skirt_distance(p[sel], omega, sp[sel], down[sel])
                return np.where(point[sel], d_seg, np.where(skirt[sel], d_skirt, d_end[sel]))

            def dist_wall(omega, sel):
                return _ray_skirt_distance(p[sel], omega, q0[sel], wall[sel])

            if closed_form and getattr(falloff, "code", None) != RATIONAL:
                raise ValueError("closed_form needs the rational falloff")

            # the piece's occluder in the (V, t) frame: a point x (relative to P) and a
            # direction e of its line
            def frame(vec, sel):
                return np.stack([np.sum(vec * vv[sel], -1), np.sum(vec * t[sel], -1)], -1)

            def exact_segment(ua, ub, width, sel):
                # a segment: every ray of the piece meets it; a skirt: rays up to the
                # view ray's direction
                x = frame(np.where(point[sel, None], q0[sel], sp[sel]) - p[sel], sel)
                e = frame(np.where(point[sel, None], sp[sel] - q0[sel], down[sel]), sel)
                return _exact_on_line(ua, ub, width, c[sel], s[sel], x, e,
                                      falloff.radius, halfline=~point[sel])

            def exact_wall(ua, ub, width, sel):
                x = frame(q0[sel] - p[sel], sel)
                e = frame(wall[sel], sel)
                return _exact_on_line(ua, ub, width, c[sel], s[sel], x, e,
                                      falloff.radius, halfline=np.ones(len(x), bool))

            w1 = _angle(_cross(us_, u_mid), np.sum(us_ * u_mid, axis=-1))
            w2 = delta - w1
            num1, den1, f1 = _piece(us_, u_mid, w1, vv, t, c, s, dist_segment, falloff, nodes,
                                    exact_segment if closed_form else None)
            num2, den2, f2 = _piece(u_mid, uh, w2, vv, t, c, s, dist_wall, falloff, nodes,
                                    exact_wall if closed_form else None)
            # where both pieces count, each one's sums become integrals (times its scale)
            both = (den1 > 0) & (den2 > 0)
            f1 = np.where(both, f1, 1.0)
            f2 = np.where(both, f2, 1.0)
            num, den = num1 * f1 + num2 * f2, den1 * f1 + den2 * f2
            with np.errstate(invalid="ignore", divide="ignore"):
                fmean = np.where((kind != PREV_NONE) & (den > 0), num / den, fmean)
        state.integral[idx] += measure * fmean
        state.moment[idx] += fmean[:, None] * (bent_moment(uh, c, s) - bent_moment(us_, c, s))
        state.h[idx] = us_
    # previous sample: the new point where valid, a skirt marker after a gap
    upd = active & valid
    state.prev[upd] = sample[upd]
    state.prev_kind[upd] = PREV_POINT
    state.prev_kind[active & ~valid] = PREV_SKIRT


def bent_moment(u, c, s):
    """``(G_c, G_s)`` at unit vectors ``u = (cos theta, sin theta)``: antiderivatives of
    ``g cos(theta)`` and ``g sin(theta)``, ``g = (c cos(theta) + s sin(theta)) sin(theta)``,

        G_c = (s sin^3 - c cos^3) / 3,     G_s = c sin^3 / 3 + s (cos^3 / 3 - cos).

    A raised interval ``[theta_S, theta_h]`` with mean falloff ``F`` adds
    ``F (G(theta_h) - G(theta_S))`` to the occluded moment (exact where ``F`` is constant
    over the interval; the mean is the one the obscurance uses)."""
    u0, u1 = u[..., 0], u[..., 1]
    return np.stack([(s * u1 ** 3 - c * u0 ** 3) / 3,
                     c * u1 ** 3 / 3 + s * (u0 ** 3 / 3 - u0)], axis=-1)


def unoccluded_moment(c, s):
    """``integral g (cos theta, sin theta) dtheta`` over the half-slice's whole hemisphere,
    ``theta`` from 0 (``V``) to the tangent angle ``theta_n``: the moment with nothing
    occluded."""
    norm = np.hypot(c, s)
    u_n = np.stack([-s / norm, c / norm], axis=-1)
    u_0 = np.stack([np.ones_like(c), np.zeros_like(c)], axis=-1)
    return bent_moment(u_n, c, s) - bent_moment(u_0, c, s)


def slice_axes(camera: Camera, alpha: float, u, v):
    """View-space 3-D axes ``e_a, e_b`` (``(..., 3)`` each) of the slice planes of half-
    direction ``alpha`` through pixels ``(u, v)``: ``e_a = (T^, 0)``,
    ``e_b = (q_x, q_y, -1) / kappa`` (orthographic ``(0, 0, -1)``), so that the in-plane
    point ``(a, b)`` is ``a e_a + b e_b`` (see :func:`receiver_frame`)."""
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    th, qx, qy, kappa = _plane_axes(camera, alpha, u, v)
    e_a = np.zeros(u.shape + (3,))
    e_a[..., 0], e_a[..., 1] = th[0], th[1]
    e_b = np.zeros(u.shape + (3,))
    if camera.is_perspective:
        e_b[..., 0], e_b[..., 1], e_b[..., 2] = qx / kappa, qy / kappa, -1.0 / kappa
    else:
        e_b[..., 2] = -1.0
    return e_a, e_b


def bent_normal(moments, weights, normals) -> np.ndarray:
    """The bent normal: the cosine-weighted mean unoccluded direction,

        B ~ sum_j W_j (M_j^full - M_j^occ) . (V_3, t_3),

    normalised; ``moments`` ``(N, n, 3)`` are each half-slice's unoccluded moment
    (:func:`unoccluded_moment` minus the occluded one) already in view space,
    ``weights`` ``(N, n)`` the slice weights. Where (almost) nothing is visible the
    direction is undefined and the normal is returned."""
    m = np.sum(np.asarray(weights)[..., None] * np.asarray(moments), axis=0)
    norm = np.linalg.norm(m, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = m / norm
    return np.where(norm > BENT_MOMENT_MIN * (2 * np.pi / 3), b, normals)


def obscurance(integrals, weights) -> np.ndarray:
    """``A = (1/pi) sum_j W_j I_j`` clipped to ``[0, 1]``."""
    return np.clip(np.sum(np.asarray(weights) * np.asarray(integrals), axis=0) / np.pi, 0, 1)
