"""Stage 6: combination -- near field + far field per half-direction, weighted over the
circle, as obscurance images.

For each half-direction ``j`` the near field and the far field share one horizon state
(the far field continues where the near field stopped), so each direction's integral
``I_j`` counts every interval once; the far-field part ``I_j^far`` is what the far field
added. Then

    A = (1/pi) sum_j W_j I_j,      A_far = (1/pi) sum_j W_j I_j^far

with the azimuthal widths ``W_j`` of :func:`~ssffao.reference.slices.slice_weights`.
With ``far_only`` there is no near field: the far field starts at the tangent plane with
no previous sample (the paper's "far-field component"). Sky pixels are not receivers
(their obscurance is 0, visibility 1) and never occlude (they are gaps in every stage).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..gbuffer import GBuffer, unit_scale
from ..settings import METHODS, Settings
from .dense import dense_march, start_state
from .farfield import far_field
from .mipmap import depth_pyramid, mipmap_far_field
from .nearfield import near_field
from .proxy import build_proxy
from .receivers import receivers
from .slices import (bent_normal, directions, obscurance, slice_axes, slice_weights,
                     unoccluded_moment)
from .sparse import sparse_far_field

__all__ = ["ObscuranceResult", "ambient_obscurance", "view_moment"]


@dataclass
class ObscuranceResult:
    """Inner-image arrays: ``obscurance`` A, ``far`` (far-field part of A), ``sky`` mask;
    ``stats``: what the fast path sampled and skipped (empty for the reference);
    ``bent``: the bent normals ``(H', W', 3)`` in view space (sky: 0) when asked for,
    else None."""

    obscurance: np.ndarray
    far: np.ndarray
    sky: np.ndarray
    stats: dict = field(default_factory=dict)
    bent: np.ndarray | None = None

    @property
    def visibility(self):
        return 1.0 - self.obscurance


def view_moment(gbuffer: GBuffer, rec, alpha: float, state) -> np.ndarray:
    """A half-slice's unoccluded moment for the bent normal, ``(n, 3)`` in view space:
    the whole hemisphere's (:func:`~ssffao.reference.slices.unoccluded_moment`) minus what
    the march occluded (``state.moment``), carried from the ``(V, t)`` frame by the slice
    plane's axes (:func:`~ssffao.reference.slices.slice_axes`)."""
    net = unoccluded_moment(state.c, state.s) - state.moment
    e_a, e_b = slice_axes(gbuffer.camera, alpha, rec.u, rec.v)
    v3 = state.v[:, :1] * e_a + state.v[:, 1:] * e_b
    t3 = state.t[:, :1] * e_a + state.t[:, 1:] * e_b
    return net[:, :1] * v3 + net[:, 1:] * t3


def ambient_obscurance(gbuffer: GBuffer, settings: Settings | None = None, *,
                       method: str = "ssffao", bent_normals: bool = False) -> ObscuranceResult:
    """Obscurance of every inner pixel by ``method`` (``ssffao``, ``mipmap``, ``sparse`` or
    ``dense``) in the NumPy reference; with ``bent_normals``, also the bent normals
    (:func:`~ssffao.reference.slices.bent_normal`: each half-slice's unoccluded moment,
    the whole hemisphere's minus what its raised intervals occlude, weighted like A)."""
    settings = settings or Settings()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    gbuffer, settings = unit_scale(gbuffer, settings)   # exact; see gbuffer.unit_scale
    rec = receivers(gbuffer)
    n = settings.directions
    alphas = directions(n)
    total = np.zeros((n, len(rec)))
    far = np.zeros((n, len(rec)))
    moments = np.zeros((n, len(rec), 3)) if bent_normals else None

    def keep_moment(j, state):
        if moments is not None:
            moments[j] = view_moment(gbuffer, rec, alphas[j], state)

    pyramid = depth_pyramid(gbuffer.depth) if method == "mipmap" else None
    for k in range(n // 2):
        proxy = build_proxy(gbuffer, settings, alphas[k]) if method == "ssffao" else None
        for j in (k, k + n // 2):
            if method == "dense":
                state = dense_march(gbuffer, rec, alphas[j], start_state(gbuffer, rec, alphas[j]),
                                    settings)
                total[j] = state.integral
                keep_moment(j, state)
                continue
            state = start_state(gbuffer, rec, alphas[j], from_receiver=not settings.far_only)
            if not settings.far_only:
                near_field(gbuffer, rec, j, state, settings)
            near = state.integral.copy()
            if method == "ssffao":
                far_field(gbuffer, rec, j, state, proxy, settings)
            elif method == "mipmap":
                mipmap_far_field(gbuffer, rec, j, state, pyramid, settings)
            else:
                sparse_far_field(gbuffer, rec, j, state, settings)
            total[j] = state.integral
            far[j] = state.integral - near
            keep_moment(j, state)
    weights = slice_weights(gbuffer.camera, rec.u, rec.v, n)
    a = rec.scatter(obscurance(total, weights), gbuffer)
    a_far = rec.scatter(obscurance(far, weights), gbuffer)
    sky = ~np.isfinite(gbuffer.depth[gbuffer.inner])
    bent = None
    if bent_normals:
        b = bent_normal(moments, weights, rec.normal)
        bent = np.zeros(gbuffer.inner_shape + (3,))
        bent[rec.rows - gbuffer.gy, rec.cols - gbuffer.gx] = b
    return ObscuranceResult(a, a_far, sky, bent=bent)
