"""The dense horizon estimator (SPEC 5.3): every pixel along each direction, no proxy.

From receiver ``P`` at screen point ``X_P`` the march samples the sheet
(:func:`ssffao.geometry.sample_sheet`) at ``X_P + t e_j`` for the distances ``t`` of
:func:`march_distances`, carries each sample into the slice plane
(:func:`~ssffao.reference.slices.plane_coords`; the points of ``P``'s own screen line lie
in ``P``'s slice plane exactly) and updates the horizon
(:func:`~ssffao.reference.slices.horizon_update`). It stops at the buffer's edge, or at a
per-receiver distance ``limit`` (the near field uses that).

Within ``near_radius`` the samples are exactly the points where ``P``'s screen line crosses
the sheet's triangle edges (the pixel-centre columns ``u in Z + 1/2``, rows
``v in Z + 1/2`` and diagonals ``u - v in Z``). Since ``P`` is a pixel centre, these
distances are the same for every receiver: ``k / |cos a|``, ``k / |sin a|`` and
``k / |cos a - sin a|``. The sheet is straight between consecutive crossings, so there the
march traces the slice's polyline exactly: the horizon is exact and so is the segment
distance of the falloff. Beyond ``near_radius`` it steps uniformly by ``near_step``.

The result, ``A = (1/pi) sum_j W_j I_j``, differs from the ray-traced reference on the same
sheet only by the azimuthal discretisation (N slices) and, beyond ``near_radius``, the
uniform sampling.
"""

from __future__ import annotations

import numpy as np

from ..geometry import sample_sheet
from ..gbuffer import GBuffer
from ..settings import Settings
from .receivers import Receivers, receivers
from .slices import (HorizonState, directions, horizon_update, obscurance, plane_coords,
                     receiver_frame, slice_weights)

__all__ = ["march_distances", "dense_march", "start_state", "dense_ao"]


def march_distances(alpha: float, limit: float, settings: Settings) -> np.ndarray:
    """Sample distances (pixels, increasing) of the dense march along ``alpha`` up to
    ``limit``: every triangle-edge crossing within ``near_radius`` (when
    ``settings.near_exact``), then multiples of ``near_step``."""
    step = settings.near_step
    exact = settings.near_radius if settings.near_exact else 0.0
    exact = min(exact, limit)
    c, s = np.cos(alpha), np.sin(alpha)
    parts = []
    for rate in (abs(c), abs(s), abs(c - s)):
        if rate > 1e-12:
            parts.append(np.arange(1, int(np.floor(exact * rate)) + 1) / rate)
    t = np.sort(np.concatenate(parts)) if parts else np.zeros(0)
    if len(t):
        t = t[np.concatenate([[True], np.diff(t) > 1e-9])]
    if np.isfinite(limit):
        k = np.arange(int(np.floor(exact / step)) + 1, int(np.ceil(limit / step)) + 1)
        t = np.concatenate([t, k * step])
    return t[t < limit] if np.isfinite(limit) else t


def start_state(gbuffer: GBuffer, rec: Receivers, alpha: float, *,
                from_receiver: bool = True) -> HorizonState:
    """The horizon state of every receiver for half-direction ``alpha``: horizon at the
    tangent plane, nothing integrated, the receiver itself as the previous sample (or no
    previous sample, ``from_receiver=False``, for the far field alone)."""
    return HorizonState(*receiver_frame(gbuffer.camera, alpha, rec.u, rec.v, rec.depth,
                                        rec.normal), from_receiver=from_receiver)


def dense_march(gbuffer: GBuffer, rec: Receivers, alpha: float, state: HorizonState,
                settings: Settings, *, limit=np.inf) -> HorizonState:
    """March along ``alpha`` from every receiver, updating ``state`` in place.

    Samples at the :func:`march_distances` ``t`` while ``t < limit`` (array or scalar,
    pixels) and the sample lies on the buffer's sheet.
    """
    h, w = gbuffer.shape
    e = np.array([np.cos(alpha), np.sin(alpha)])
    limit = np.broadcast_to(np.asarray(limit, float), rec.u.shape)
    falloff = settings.falloff_fn
    longest = float(np.hypot(h, w)) + 1
    far = min(float(limit.max()) if limit.size else 0.0, longest)
    for dist in march_distances(alpha, far, settings):
        uk = rec.u + dist * e[0]
        vk = rec.v + dist * e[1]
        on = (uk >= 0.5) & (uk <= w - 0.5) & (vk >= 0.5) & (vk <= h - 0.5)
        active = on & (dist < limit)
        if not active.any():
            if dist > settings.near_radius:
                return state
            continue
        d = sample_sheet(gbuffer.depth, gbuffer.camera, uk, vk)
        valid = np.isfinite(d)
        a, b = plane_coords(gbuffer.camera, alpha, uk, vk, np.where(valid, d, 1.0))
        horizon_update(state, np.stack([a, b], axis=-1), valid, falloff,
                       camera_perspective=gbuffer.camera.is_perspective,
                       nodes=settings.quadrature, mode=settings.falloff_distance, active=active)
    return state


def dense_ao(gbuffer: GBuffer, settings: Settings) -> np.ndarray:
    """Obscurance ``A`` of every inner pixel by the dense estimator, ``(H', W')``
    (sky pixels: 0)."""
    rec = receivers(gbuffer)
    n = settings.directions
    integrals = np.zeros((n, len(rec)))
    for j, alpha in enumerate(directions(n)):
        state = dense_march(gbuffer, rec, alpha, start_state(gbuffer, rec, alpha), settings)
        integrals[j] = state.integral
    weights = slice_weights(gbuffer.camera, rec.u, rec.v, n)
    return rec.scatter(obscurance(integrals, weights), gbuffer)
