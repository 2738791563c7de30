"""Stage 5: far-field sampling of the proxy.

For receiver ``P`` and half-direction ``j`` (orientation ``k``, sense ``sigma``) with sweep
coordinates ``(s_P, i_P)``, the receiver's line is ``l_P = floor(i_P)`` (the line nearest
to ``P``; ``i_P`` is negative for many pixels, so a port takes ``floor``, not a
truncating cast). The schedule (:class:`~ssffao.reference.schedule.FarSchedule`) yields bins of
growing level ``l``, each at screen distance ``r`` from ``P``. Each sample is

    S_n = sector_average(level l, lines l_P - h .. l_P + h, bin k),   h = h(r)

(:func:`~ssffao.reference.proxy.sector_average`): the average of the per-line end points
across the sector's width ``~ 2 pi r / N`` (shrunk, still centred, where lines lack data),
mirrored ``a -> -a`` for ``sigma = -1``. It updates the horizon exactly as a dense sample
does (:func:`~ssffao.reference.slices.horizon_update`): the horizon vector ``h_n = S_n - P``
raises the horizon if it is higher, and the interval between the old and the new horizon
adds ``integral F(D(theta)) (n . w) sin(theta) dtheta`` with ``D`` the distance along each
ray to the segment ``S_{n-1} S_n`` clipped to the bin: it starts on the view ray through
the bin's near edge (:func:`~ssffao.reference.schedule.footprint_edge`), and rays below that
start hit the near-edge view ray. The clipping lowers the error measurably (figures in
docs/accuracy.md, "Design measurements").

With ``B0 = 1``, one view, no sector averaging (``sector_scale = 0``), no LOD and no near
field, the samples are the sheet's own samples on the receiver's line for axis-aligned
directions, and the far field is the dense estimator (tested).
"""

from __future__ import annotations

import numpy as np

from ..gbuffer import GBuffer
from ..settings import Settings
from .proxy import Proxy, sector_average
from .receivers import Receivers
from .schedule import FarSchedule, sector_half_width
from .schedule import footprint_edge
from .slices import HorizonState, horizon_update, orientation_of

__all__ = ["far_field"]


def far_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState, proxy: Proxy,
              settings: Settings) -> HorizonState:
    """Sample the proxy of ``j``'s orientation from every receiver (``state`` in place)."""
    _, sigma = orientation_of(j, settings.directions)
    grid = proxy.grid
    s_p, i_p = grid.coords(rec.u, rec.v)
    line = np.floor(i_p).astype(np.int64) - grid.line0
    sched = FarSchedule(s_p, sigma, settings, len(proxy.levels))
    n = len(rec)
    while not sched.done:
        active, level, k, s_c, r, size = sched.step()
        sample = np.zeros((n, 2))
        ok = np.zeros(n, bool)
        for lv in np.unique(level[active]):
            lvl = proxy.levels[lv]
            idx = np.nonzero(active & (level == lv))[0]
            b = k[idx] - lvl.k0
            beyond = (b < 0) | (b >= lvl.n_bins)
            sched.stop(np.isin(np.arange(n), idx[beyond]))
            pts, good = sector_average(lvl, line[idx], b, sector_half_width(r[idx], settings))
            sample[idx], ok[idx] = pts, good & ~beyond
        if sigma < 0:
            sample[:, 0] *= -1
        horizon_update(state, sample, ok, settings.falloff_fn,
                       camera_perspective=gbuffer.camera.is_perspective,
                       nodes=settings.quadrature, closed_form=settings.closed_form,
                       mode=settings.falloff_distance,
                       active=sched.active & active,
                       near_edge=footprint_edge(gbuffer, rec, grid, s_p, sigma, s_c, size))
    return state
