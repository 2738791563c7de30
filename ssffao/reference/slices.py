"""Stage 2: azimuthal decomposition, slice geometry, and the horizon integral.

Directions
----------
``N`` screen half-directions ``alpha_j = 2 pi j / N`` (screen vector
``e_j = (cos alpha_j, sin alpha_j)`` in ``(u, v)`` pixels, ``v`` down). Orientation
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
along ``w(theta)`` to the segment ``QS`` (SPEC 11, "falloff distance"). With no previous
sample ``D = |S - P|``; after a gap (sky, no data) the previous surface is ``S``'s skirt,
the view ray behind ``S``. The interval adds

    (G(theta_h) - G(theta_S)) * sum_i w_i g_i F(D(theta_i)) / sum_i w_i g_i

(Gauss-Legendre nodes ``theta_i``, ``g = dG/dtheta``): exact for constant ``F``.
A far-field proxy sample stands for a bin of the receiver's line whose value is a
maximum: rays of the raised interval cleared every earlier bin, so ``Q`` is first moved
along ``QS`` to ``Q'`` on the view ray through the bin's near edge, and rays passing below
``Q'`` hit that view ray below ``Q'`` (the surface is taken to rise at the bin's near
edge, the most occluding shape the bin's maximum allows).
``falloff_distance="endpoint"`` uses ``F(|S - P|)`` instead (the cruder estimator).
"""

from __future__ import annotations

import numpy as np

from ..camera import Camera

__all__ = [
    "directions", "orientation_of", "plane_coords", "receiver_frame", "slice_weights",
    "tangent_angle", "horizon_angle", "occluded_measure", "HorizonState", "horizon_update",
    "obscurance",
]

PREV_NONE, PREV_POINT, PREV_SKIRT = 0, 1, 2


def directions(n: int) -> np.ndarray:
    """Screen angles ``alpha_j = 2 pi j / N`` of the ``N`` half-directions."""
    return 2 * np.pi * np.arange(n) / n


def orientation_of(j: int, n: int):
    """Sweep orientation ``k`` and sense ``sigma`` (+1 / -1) of half-direction ``j``."""
    k = n // 2
    return j % k, (1 if j < k else -1)


def _t_hat(camera: Camera, alpha):
    if camera.is_perspective:
        t = np.array([np.cos(alpha) / camera.fx, -np.sin(alpha) / camera.fy])
    else:
        t = np.array([np.cos(alpha) * camera.sx, -np.sin(alpha) * camera.sy])
    return t / np.linalg.norm(t)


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


def receiver_frame(camera: Camera, alpha: float, u, v, d, normal):
    """Slice frame of receivers at ``(u, v)`` with depth ``d`` and view-space ``normal``
    ``(..., 3)`` for half-direction ``alpha``.

    Returns ``P (…, 2), V (…, 2), t (…, 2), c = n.V, s = n.t``.
    """
    th = _t_hat(camera, alpha)
    a, b = plane_coords(camera, alpha, u, v, d)
    p = np.stack([a, b], axis=-1)
    if camera.is_perspective:
        vv = -p / np.linalg.norm(p, axis=-1, keepdims=True)
        rx, ry = camera.ray_xy(u, v)
        rho = rx * th[0] + ry * th[1]
        qx, qy = rx - rho * th[0], ry - rho * th[1]
        kappa = np.sqrt(1.0 + qx * qx + qy * qy)
        # 3-D axes of the plane: T^ = (th, 0), e_b = (qx, qy, -1) / kappa
        n_a = normal[..., 0] * th[0] + normal[..., 1] * th[1]
        n_b = (normal[..., 0] * qx + normal[..., 1] * qy - normal[..., 2]) / kappa
    else:
        vv = np.zeros_like(p)
        vv[..., 1] = -1.0
        n_a = normal[..., 0] * th[0] + normal[..., 1] * th[1]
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


def horizon_angle(w, vv, t):
    """Angle from ``V`` of the horizon vectors ``w`` (``(…, 2)``)."""
    return np.arctan2(np.sum(w * t, axis=-1), np.sum(w * vv, axis=-1))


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
    ``integral``: accumulated ``integral F (n.w) sin(theta) dtheta``.

    A march that starts at the receiver (dense, near field) starts with ``P`` itself as
    the previous sample: the sheet is continuous from ``P``, so rays below the first
    sample's horizon hit it at once (``D = 0``). The far field alone starts with no
    previous sample and uses ``D = |S - P|`` for its first raise.
    """

    def __init__(self, p, vv, t, c, s, *, from_receiver: bool = True):
        self.p, self.v, self.t, self.c, self.s = p, vv, t, c, s
        self.theta = tangent_angle(c, s)
        shape = self.theta.shape
        self.prev = p.copy() if from_receiver else np.zeros(shape + (2,))
        self.prev_kind = np.full(shape, PREV_POINT if from_receiver else PREV_NONE, np.int8)
        self.integral = np.zeros(shape)

    def copy(self):
        other = HorizonState.__new__(HorizonState)
        for k, val in self.__dict__.items():
            other.__dict__[k] = val.copy() if isinstance(val, np.ndarray) else val
        return other


def _gauss(nodes):
    x, wts = np.polynomial.legendre.leggauss(nodes)
    return (x + 1) / 2, wts / 2


def _clip_to_footprint(q0, s, edge, kind, perspective):
    """Move ``q0`` along the segment ``q0 -> s`` to where it meets the view ray ``edge``."""
    e = s - q0
    with np.errstate(divide="ignore", invalid="ignore"):
        if perspective:
            lam = -_cross(q0, edge) / _cross(e, edge)
        else:
            lam = (edge[:, 0] - q0[:, 0]) / e[:, 0]
    clip = (kind == PREV_POINT) & np.isfinite(lam) & (lam > 0) & (lam < 1)
    out = q0.copy()
    out[clip] = q0[clip] + lam[clip, None] * e[clip]
    return out


def horizon_update(state: HorizonState, sample, valid, falloff, *, camera_perspective=True,
                   nodes: int = 3, mode: str = "segment", active=None, near_edge=None):
    """Update ``state`` with one sample per receiver.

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
        Gauss-Legendre nodes per raised interval.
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
        active = np.ones(state.theta.shape, bool)
    w = sample - state.p
    wt = np.sum(w * state.t, axis=-1)
    ok = active & valid & (wt > 0)
    theta_s = np.where(ok, horizon_angle(np.where(ok[..., None], w, state.t), state.v,
                                          state.t), np.inf)
    raise_ = ok & (theta_s < state.theta)
    if np.any(raise_):
        idx = np.nonzero(raise_)
        p, vv, t = state.p[idx], state.v[idx], state.t[idx]
        c, s = state.c[idx], state.s[idx]
        lo, hi = theta_s[idx], state.theta[idx]
        sp = sample[idx]
        measure = occluded_measure(lo, hi, c, s)
        if mode == "endpoint":
            fmean = falloff(np.linalg.norm(sp - p, axis=-1))
        elif mode == "segment":
            xs, ws = _gauss(nodes)
            kind = state.prev_kind[idx]
            q0 = state.prev[idx].copy()
            if near_edge is not None:
                ne = near_edge[idx]
                q0 = _clip_to_footprint(q0, sp, ne, kind, camera_perspective)
                if camera_perspective:
                    wall = ne / np.linalg.norm(ne, axis=-1, keepdims=True)
                else:
                    wall = np.zeros_like(ne)
                    wall[:, 1] = 1.0
            if camera_perspective:
                down = sp / np.linalg.norm(sp, axis=-1, keepdims=True)
            else:
                down = np.zeros_like(sp)
                down[:, 1] = 1.0
            num = np.zeros(len(lo))
            den = np.zeros(len(lo))
            for xi, wi in zip(xs, ws):
                th = lo + xi * (hi - lo)
                omega = np.cos(th)[:, None] * vv + np.sin(th)[:, None] * t
                d_seg = _ray_segment_distance(p, omega, q0, sp)
                if near_edge is not None:
                    # rays passing below the clipped start hit the footprint's near-edge
                    # wall (the view ray down from there)
                    e = sp - q0
                    with np.errstate(divide="ignore", invalid="ignore"):
                        lam = _cross(q0 - p, omega) / _cross(omega, e)
                    d_wall = _ray_skirt_distance(p, omega, q0, wall)
                    use = (kind == PREV_POINT) & ~(lam >= 0) & np.isfinite(d_wall)
                    d_seg = np.where(use, d_wall, d_seg)
                d_skirt = _ray_skirt_distance(p, omega, sp, down)
                d_end = np.linalg.norm(sp - p, axis=-1)
                dist = np.where(kind == PREV_POINT, d_seg,
                                np.where(kind == PREV_SKIRT, d_skirt, d_end))
                g = (c * np.cos(th) + s * np.sin(th)) * np.sin(th)
                g = np.maximum(g, 0.0)
                num += wi * g * falloff(dist)
                den += wi * g
            with np.errstate(invalid="ignore", divide="ignore"):
                fmean = np.where(den > 0, num / den, falloff(np.linalg.norm(sp - p, axis=-1)))
        else:
            raise ValueError(f"falloff distance mode must be 'segment' or 'endpoint', got "
                             f"{mode!r}")
        state.integral[idx] += measure * fmean
        state.theta[idx] = lo
    # previous sample: the new point where valid, a skirt marker after a gap
    upd = active & valid
    state.prev[upd] = sample[upd]
    state.prev_kind[upd] = PREV_POINT
    state.prev_kind[active & ~valid] = PREV_SKIRT


def obscurance(integrals, weights) -> np.ndarray:
    """``A = (1/pi) sum_j W_j I_j`` clipped to ``[0, 1]``."""
    return np.clip(np.sum(np.asarray(weights) * np.asarray(integrals), axis=0) / np.pi, 0, 1)
