"""The dense horizon estimator (SPEC 5.3): every pixel along each direction, no proxy.

From receiver ``P`` at screen point ``X_P`` the march samples the sheet
(:func:`ssffao.geometry.sample_sheet`) at ``X_k = X_P + k h e_j`` for ``k = 1, 2, ...``
(``h = settings.near_step`` pixels), carries each sample into the slice plane
(:func:`~ssffao.reference.slices.plane_coords`; the points of ``P``'s own screen line lie
in ``P``'s slice plane exactly) and updates the horizon
(:func:`~ssffao.reference.slices.horizon_update`). It stops at the buffer's edge, or at a
per-receiver distance ``limit`` (the near field uses that).

The result, ``A = (1/pi) sum_j W_j I_j``, differs from the ray-traced reference on the same
sheet only by the azimuthal discretisation (N slices) and the sub-pixel sampling.
"""

from __future__ import annotations

import numpy as np

from ..geometry import sample_sheet
from ..gbuffer import GBuffer
from ..settings import Settings
from .receivers import Receivers, receivers
from .slices import (HorizonState, directions, horizon_update, obscurance, plane_coords,
                     receiver_frame, slice_weights)

__all__ = ["dense_march", "start_state", "dense_ao"]


def start_state(gbuffer: GBuffer, rec: Receivers, alpha: float, *,
                from_receiver: bool = True) -> HorizonState:
    """The horizon state of every receiver for half-direction ``alpha``: horizon at the
    tangent plane, nothing integrated, the receiver itself as the previous sample (or no
    previous sample, ``from_receiver=False``, for the far field alone)."""
    return HorizonState(*receiver_frame(gbuffer.camera, alpha, rec.u, rec.v, rec.depth,
                                        rec.normal), from_receiver=from_receiver)


def dense_march(gbuffer: GBuffer, rec: Receivers, alpha: float, state: HorizonState,
                settings: Settings, *, limit=np.inf, start: int = 1) -> HorizonState:
    """March along ``alpha`` from every receiver, updating ``state`` in place.

    Samples ``k = start, start+1, ...`` at distance ``k h`` while ``k h < limit`` (array
    or scalar, pixels) and the sample lies on the buffer's sheet.
    """
    h, w = gbuffer.shape
    step = settings.near_step
    e = np.array([np.cos(alpha), np.sin(alpha)])
    limit = np.broadcast_to(np.asarray(limit, float), rec.u.shape)
    falloff = settings.falloff_fn
    k = start
    while True:
        dist = k * step
        uk = rec.u + dist * e[0]
        vk = rec.v + dist * e[1]
        on = (uk >= 0.5) & (uk <= w - 0.5) & (vk >= 0.5) & (vk <= h - 0.5)
        active = on & (dist < limit)
        if not active.any():
            return state
        d = sample_sheet(gbuffer.depth, gbuffer.camera, uk, vk)
        valid = np.isfinite(d)
        a, b = plane_coords(gbuffer.camera, alpha, uk, vk, np.where(valid, d, 1.0))
        horizon_update(state, np.stack([a, b], axis=-1), valid, falloff,
                       camera_perspective=gbuffer.camera.is_perspective,
                       nodes=settings.quadrature, mode=settings.falloff_distance, active=active)
        k += 1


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
