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
from .slices import directions, obscurance, slice_weights
from .sparse import sparse_far_field

__all__ = ["ObscuranceResult", "ambient_obscurance"]


@dataclass
class ObscuranceResult:
    """Inner-image arrays: ``obscurance`` A, ``far`` (far-field part of A), ``sky`` mask;
    ``stats``: what the fast path sampled and skipped (empty for the reference)."""

    obscurance: np.ndarray
    far: np.ndarray
    sky: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def visibility(self):
        return 1.0 - self.obscurance


def ambient_obscurance(gbuffer: GBuffer, settings: Settings | None = None, *,
                       method: str = "ssffao") -> ObscuranceResult:
    """Obscurance of every inner pixel by ``method`` (``ssffao``, ``mipmap``, ``sparse`` or
    ``dense``) in the NumPy reference."""
    settings = settings or Settings()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    gbuffer, settings = unit_scale(gbuffer, settings)   # exact; see gbuffer.unit_scale
    rec = receivers(gbuffer)
    n = settings.directions
    alphas = directions(n)
    total = np.zeros((n, len(rec)))
    far = np.zeros((n, len(rec)))
    pyramid = depth_pyramid(gbuffer.depth) if method == "mipmap" else None
    for k in range(n // 2):
        proxy = build_proxy(gbuffer, settings, alphas[k]) if method == "ssffao" else None
        for j in (k, k + n // 2):
            if method == "dense":
                state = dense_march(gbuffer, rec, alphas[j], start_state(gbuffer, rec, alphas[j]),
                                    settings)
                total[j] = state.integral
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
    weights = slice_weights(gbuffer.camera, rec.u, rec.v, n)
    a = rec.scatter(obscurance(total, weights), gbuffer)
    a_far = rec.scatter(obscurance(far, weights), gbuffer)
    sky = ~np.isfinite(gbuffer.depth[gbuffer.inner])
    return ObscuranceResult(a, a_far, sky)
