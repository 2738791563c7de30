"""Baseline: the mipmap method (the slides' "previous method").

The far field takes the same sample positions as ours (the schedule of
:mod:`~ssffao.reference.schedule`), on the receiver's own screen line, but reads an
*average-depth* pyramid instead of the proxy:

* level 0 is the depth buffer; a texel of level ``m`` is the mean depth of the non-sky
  texels among its 2 x 2 children (sky if all are sky); texel ``(r, c)`` of level ``m``
  is centred at screen ``((c + 1/2) 2^m, (r + 1/2) 2^m)``;
* a bin of ``B`` steps reads level ``m = round(log2 B)`` bilinearly at the bin centre
  (weights renormalised over non-sky texels), and the point is unprojected there.

The horizon update and the falloff integral are ours (segment distance between
consecutive samples), so the comparison isolates the geometry proxy;
``falloff_distance="endpoint"`` gives the cruder estimator. Ours also clips the segment to
the new sample's bin, which holds because a bin's value is a maximum (rays of the raised
interval cleared the earlier bins); texel averages and point samples are not maxima, and
the clipping measurably hurts both baselines (docs/accuracy.md, "Design measurements"),
so they keep the plain segment. Averaging depth flattens silhouettes, hence the method's
systematic
under-occlusion.
"""

from __future__ import annotations

import numpy as np

from ..geometry import on_hull
from ..gbuffer import GBuffer
from ..settings import Settings
from .proxy import sweep_grid, n_levels
from .receivers import Receivers
from .schedule import FarSchedule
from .slices import HorizonState, directions, horizon_update, orientation_of, plane_coords

__all__ = ["depth_pyramid", "sample_pyramid", "mip_level", "mipmap_far_field"]


def depth_pyramid(depth) -> list:
    """Average-depth pyramid ``[(depth_m, valid_m), ...]`` down to 1 x 1."""
    d = np.asarray(depth, np.float64)
    levels = [(np.where(np.isfinite(d), d, 0.0), np.isfinite(d))]
    while max(levels[-1][0].shape) > 1:
        dm, vm = levels[-1]
        h, w = dm.shape
        h2, w2 = (h + 1) // 2, (w + 1) // 2
        ds = np.zeros((2 * h2, 2 * w2))
        vs = np.zeros((2 * h2, 2 * w2), bool)
        ds[:h, :w], vs[:h, :w] = dm, vm
        ssum = (ds * vs).reshape(h2, 2, w2, 2).sum(axis=(1, 3))
        cnt = vs.reshape(h2, 2, w2, 2).sum(axis=(1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            levels.append((np.where(cnt > 0, ssum / np.maximum(cnt, 1), 0.0), cnt > 0))
    return levels


def mip_level(size, n_mips: int):
    """Pyramid level whose texel size best fits a bin of ``size`` steps."""
    return np.clip(np.round(np.log2(np.asarray(size, float))), 0, n_mips - 1).astype(np.int64)


def sample_pyramid(pyramid, level: int, u, v):
    """Bilinear, sky-aware depth of pyramid ``level`` at screen points ``(u, v)``
    (``inf`` where no non-sky texel contributes)."""
    dm, vm = pyramid[level]
    h, w = dm.shape
    scale = 2.0 ** level
    x = np.asarray(u, float) / scale - 0.5
    y = np.asarray(v, float) / scale - 0.5
    c0 = np.floor(x).astype(np.int64)
    r0 = np.floor(y).astype(np.int64)
    fx, fy = x - c0, y - r0
    num = np.zeros(np.shape(x))
    den = np.zeros(np.shape(x))
    for dr, dc, wgt in ((0, 0, (1 - fx) * (1 - fy)), (0, 1, fx * (1 - fy)),
                        (1, 0, (1 - fx) * fy), (1, 1, fx * fy)):
        r, c = r0 + dr, c0 + dc
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rc, cc = np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)
        ok = inside & vm[rc, cc] & (wgt > 0)
        num += np.where(ok, wgt * dm[rc, cc], 0.0)
        den += np.where(ok, wgt, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)


def point_far_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState,
                    settings: Settings, read_depth) -> HorizonState:
    """Far field on the receiver's own line at the schedule's bin centres, reading depth
    with ``read_depth(u, v, bin_size)`` (mipmap and sparse baselines)."""
    n_dirs = settings.directions
    k, sigma = orientation_of(j, n_dirs)
    alphas = directions(n_dirs)
    grid = sweep_grid(gbuffer.shape, alphas[k])
    e = grid.e
    s_p, _ = grid.coords(rec.u, rec.v)
    sched = FarSchedule(s_p, sigma, settings, n_levels(gbuffer.shape, settings.b0))
    h, w = gbuffer.shape
    while not sched.done:
        active, _, _, s_c, _, size = sched.step()
        u = rec.u + (s_c - s_p) * e[0]
        v = rec.v + (s_c - s_p) * e[1]
        off = ~on_hull(u, v, (h, w))
        sched.stop(off & active)
        act = active & ~off
        d = read_depth(u, v, size)
        ok = np.isfinite(d) & act
        a, b = plane_coords(gbuffer.camera, alphas[j], u, v, np.where(ok, d, 1.0))
        horizon_update(state, np.stack([a, b], axis=-1), ok, settings.falloff_fn,
                       camera_perspective=gbuffer.camera.is_perspective,
                       nodes=settings.quadrature, closed_form=settings.closed_form,
                       mode=settings.falloff_distance, active=act)
    return state


def mipmap_far_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState,
                     pyramid, settings: Settings) -> HorizonState:
    """The mipmap baseline's far field for half-direction ``j`` (``state`` in place)."""
    def read(u, v, size):
        lv = mip_level(size, len(pyramid))
        out = np.full(np.shape(u), np.inf)
        for m in np.unique(lv):
            sel = lv == m
            out[sel] = sample_pyramid(pyramid, int(m), u[sel], v[sel])
        return out
    return point_far_field(gbuffer, rec, j, state, settings, read)
