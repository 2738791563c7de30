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

__all__ = ["far_field", "split_bins", "bin_samples"]


def bin_samples(proxy: Proxy, line, level, k, s_p, settings: Settings):
    """The sample of bin ``k`` of level ``level`` (arrays, one entry per receiver: its line
    and ``s_P``): the sector average over the window of the bin centre's distance
    ``r = |(k + 1/2) B_l - s_P|``. Returns ``points (n, 2)`` (unmirrored) and ``ok (n,)``."""
    pts = np.zeros((len(k), 2))
    ok = np.zeros(len(k), bool)
    for lv in np.unique(level):
        i = np.nonzero(level == lv)[0]
        lvl = proxy.levels[lv]
        r = np.abs((k[i] + 0.5) * lvl.size - s_p[i])
        pts[i], ok[i] = sector_average(lvl, line[i], k[i] - lvl.k0,
                                       sector_half_width(r, settings))
    return pts, ok


def split_bins(proxy: Proxy, line, level, k, s_p, sigma: int, settings: Settings, take):
    """The leaves of the depth-jump split of each receiver's bin, in march order.

    A bin of level ``l > 0`` (index ``k``) is sampled as its two halves, the bins ``2k``
    and ``2k + 1`` of level ``l - 1`` (the nearer first: ``2k`` for ``sigma = +1``,
    ``2k + 1`` for ``sigma = -1``), when both halves have data in their own sector
    windows (``sector_average`` at their own distance) and their mean depths
    ``b_0, b_1`` satisfy ``max(b_0, b_1) > lod_split * min(b_0, b_1)``; each half is
    split again by the same rule, down to level 0. With ``lod_split = 0`` (or without
    LOD) every bin is its own leaf.

    ``take`` marks the receivers whose bin is sampled. Returns one tuple
    ``(has, level, k)`` per leaf rank ``t = 0, 1, ...``: ``has`` marks the receivers with a
    ``t``-th leaf, ``level`` and ``k`` its level and bin index (arrays over receivers).
    """
    b0 = settings.b0
    rec = np.nonzero(take)[0]
    lv = np.asarray(level)[rec].astype(np.int64)
    kk = np.asarray(k)[rec].astype(np.int64)
    if settings.lod and settings.lod_split > 0:
        fresh = np.ones(len(rec), bool)          # leaves not tested yet
        while True:
            cand = np.nonzero(fresh & (lv > 0))[0]
            r_c = rec[cand]
            (p0, ok0), (p1, ok1) = (
                bin_samples(proxy, line[r_c], lv[cand] - 1, 2 * kk[cand] + c, s_p[r_c],
                            settings) for c in (0, 1))
            hi, lo = np.maximum(p0[:, 1], p1[:, 1]), np.minimum(p0[:, 1], p1[:, 1])
            split = ok0 & ok1 & (hi > settings.lod_split * lo)
            if not split.any():
                break
            parent = cand[split]
            near = 2 * kk[parent] + (0 if sigma > 0 else 1)
            far = 2 * kk[parent] + (1 if sigma > 0 else 0)
            keep = np.ones(len(rec), bool)
            keep[parent] = False
            rec = np.concatenate([rec[keep], rec[parent], rec[parent]])
            lv = np.concatenate([lv[keep], lv[parent] - 1, lv[parent] - 1])
            kk = np.concatenate([kk[keep], near, far])
            fresh = np.r_[np.zeros(keep.sum(), bool), np.ones(2 * len(parent), bool)]
    # march order within each receiver: by the distance of the bin's near boundary
    size = b0 * 2.0 ** lv
    ahead = sigma * ((kk + (0 if sigma > 0 else 1)) * size - s_p[rec])
    order = np.lexsort((ahead, rec))
    rec, lv, kk = rec[order], lv[order], kk[order]
    rank = np.arange(len(rec)) - np.searchsorted(rec, rec)   # position within the receiver
    n = len(take)
    leaves = []
    for t in range(int(rank.max()) + 1 if len(rank) else 0):
        sel = rank == t
        has = np.zeros(n, bool)
        has[rec[sel]] = True
        lev = np.asarray(level, np.int64).copy()
        kt = np.asarray(k, np.int64).copy()
        lev[rec[sel]] = lv[sel]
        kt[rec[sel]] = kk[sel]
        leaves.append((has, lev, kt))
    return leaves


def far_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState, proxy: Proxy,
              settings: Settings, trace: list | None = None) -> HorizonState:
    """Sample the proxy of ``j``'s orientation from every receiver (``state`` in place).

    ``trace``, if a list, receives one tuple per sampled leaf rank of each schedule step,
    in march order: ``(receivers, level, k, sample, ok, integral)`` -- the indices of the
    receivers that took a sample, the leaf's level and (absolute) bin index, the sample
    as the horizon saw it (mirrored for ``sigma = -1``), whether its window had data, and
    each receiver's integral after it (the golden vectors' per-sample arrays)."""
    _, sigma = orientation_of(j, settings.directions)
    grid = proxy.grid
    s_p, i_p = grid.coords(rec.u, rec.v)
    line = np.floor(i_p).astype(np.int64) - grid.line0
    sched = FarSchedule(s_p, sigma, settings, len(proxy.levels))
    n = len(rec)
    while not sched.done:
        active, level, k, _, _, _ = sched.step()
        # the far-field stop rule: a bin past the end of its level's bins
        beyond = np.zeros(n, bool)
        for lv in np.unique(level[active]):
            idx = np.nonzero(active & (level == lv))[0]
            b = k[idx] - proxy.levels[lv].k0
            beyond[idx] = (b < 0) | (b >= proxy.levels[lv].n_bins)
        sched.stop(beyond)
        for has, lev, kt in split_bins(proxy, line, level, k, s_p, sigma, settings,
                                       active & ~beyond):
            size = settings.b0 * 2.0 ** lev
            s_c = (kt + 0.5) * size
            sample = np.zeros((n, 2))
            ok = np.zeros(n, bool)
            idx = np.nonzero(has)[0]
            sample[idx], ok[idx] = bin_samples(proxy, line[idx], lev[idx], kt[idx], s_p[idx],
                                               settings)
            if sigma < 0:
                sample[:, 0] *= -1
            horizon_update(state, sample, ok, settings.falloff_fn,
                           camera_perspective=gbuffer.camera.is_perspective,
                           nodes=settings.quadrature, closed_form=settings.closed_form,
                           mode=settings.falloff_distance,
                           active=sched.active & has,
                           near_edge=footprint_edge(gbuffer, rec, grid, s_p, sigma, s_c,
                                                    size))
            if trace is not None:
                took = np.nonzero(sched.active & has)[0]
                trace.append((took, lev[took], kt[took], sample[took], ok[took],
                              state.integral[took].copy()))
    return state
