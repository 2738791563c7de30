"""Slow predicates for the fast path's work skips: what each skip claims, checked by brute
force on the reference's own stages.

The reference does all the work and has no skips. A skip (:mod:`ssffao.fast.skips`)
claims that the work it leaves out cannot change the result; each function here states
that claim for one receiver or one sweep line and checks it without the skip's bound, by
enumerating what the skipped work would read. The property suite
(``tests/property/test_prop_skips.py``) holds the fast skips to them, and a port can hold
its own skips to them the same way.

* **Sky**: :func:`steps_with_data` -- the sweep-line steps whose sheet sample has data.
  A sky skip may leave out only steps outside this set.
* **Reach, own line**: :func:`own_line_out_of_reach` -- every view ray through the
  receiver's own screen line from distance ``r`` on passes at least ``reach`` from ``P``
  (on the far side of ``P``): nothing the dense march, the mipmap or the sparse march
  samples there can be within reach.
* **Reach, sector windows**: :func:`windows_out_of_reach` -- every proxy end point that
  a far-field bin starting at distance ``r`` or more can average (any level of the bin,
  any line of its widest window), and every near-edge view ray such a bin clips to, lies
  beyond one view ray that passes at least ``reach`` from ``P``. A far field that takes
  the first bin starting at or beyond ``r`` and stops there then gives the same integral
  (the half-plane argument of :mod:`ssffao.fast.skips`).

Distances ``r`` are in pixels along the half-direction from the receiver's pixel centre.
All geometry is that of the buffer as given: call the predicates on the buffer the
kernels see (:func:`ssffao.gbuffer.unit_scale`).
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import SKIP_PREDICATE_RTOL
from ..gbuffer import GBuffer
from ..settings import Settings
from .proxy import Proxy, line_samples
from .schedule import FarSchedule, sector_half_width
from .slices import directions, orientation_of, plane_coords

__all__ = ["steps_with_data", "own_line_out_of_reach", "windows_out_of_reach",
           "ray_clearance"]

#: Own-line rays are checked every this many pixels (the bound is continuous in ``r``).
OWN_LINE_STEP = 0.125


def steps_with_data(gbuffer: GBuffer, grid) -> np.ndarray:
    """``(n_lines, n_steps)``: True where the sheet sample of a step of ``grid`` has data
    (not sky, on the buffer). A sky skip that leaves out a True step changes the proxy."""
    _, _, valid = line_samples(gbuffer, grid)
    return valid


def ray_clearance(p, sigma: int, rays, perspective: bool) -> float:
    """How far the view ray nearest to ``P`` among ``rays`` passes from ``P``, in the
    slice plane, with every ray on the march's side of ``P``; ``-inf`` where one is not.

    ``p``: ``(a, b)`` of ``P``; ``rays``: ``(n, 2)``, points ``(a, b)`` whose view rays are
    meant (perspective: the ray from the camera through the point; orthographic: the
    vertical line ``a = const``); ``sigma``: the march's sense along ``a``. The nearest
    ray is the one of smallest angle in the march's sense (orthographic: smallest
    ``sigma a``), and every point beyond it lies in the half-plane it bounds."""
    rays = np.asarray(rays, float).reshape(-1, 2)
    if not len(rays):
        return math.inf
    if perspective:
        ang = np.arctan2(sigma * rays[:, 0], rays[:, 1])
        first = float(ang.min())
        ang_p = math.atan2(sigma * p[0], p[1])
        if not first > ang_p:
            return -math.inf
        # P lies outside the half-plane beyond the ray (0 < angle < pi): its distance
        return math.hypot(p[0], p[1]) * math.sin(first - ang_p)
    first = float((sigma * rays[:, 0]).min())
    return first - sigma * p[0]


def _receiver(gbuffer: GBuffer, row: int, col: int, alpha: float):
    u, v = col + 0.5, row + 0.5
    d = float(gbuffer.depth[row, col])
    a, b = plane_coords(gbuffer.camera, alpha, np.float64(u), np.float64(v), np.float64(d))
    return u, v, (float(a), float(b))


def own_line_out_of_reach(gbuffer: GBuffer, settings: Settings, row: int, col: int, j: int,
                          reach: float, r: float) -> bool:
    """Every view ray through the receiver's own screen line at distance ``r`` or more
    (to the buffer's end, every :data:`OWN_LINE_STEP` pixels) passes at least ``reach``
    from ``P``, on the march's side. In the frame of orientation ``k`` (``a`` mirrored by
    ``sigma``), which gives the same distances as ``j``'s own."""
    if not math.isfinite(r):
        return True
    k, sigma = orientation_of(j, settings.directions)
    alpha = directions(settings.directions)[k]
    u, v, p = _receiver(gbuffer, row, col, alpha)
    h, w = gbuffer.shape
    e = sigma * math.cos(alpha), sigma * math.sin(alpha)
    t = np.arange(r, math.hypot(h, w) + 2.0, OWN_LINE_STEP)
    a, b = plane_coords(gbuffer.camera, alpha, u + t * e[0], v + t * e[1], np.ones_like(t))
    rays = np.stack([np.broadcast_to(a, t.shape), b], -1)
    return ray_clearance(p, sigma, rays, gbuffer.camera.is_perspective) >= reach * (1 - SKIP_PREDICATE_RTOL)


def windows_out_of_reach(gbuffer: GBuffer, settings: Settings, proxy: Proxy, row: int,
                         col: int, j: int, reach: float, r: float) -> bool:
    """Every end point and near-edge ray that a far-field bin starting ``r`` or more
    pixels from the receiver can use lies beyond one view ray passing at least ``reach``
    from ``P``.

    The bins are the schedule's (:class:`~ssffao.reference.schedule.FarSchedule`) for
    this receiver; for each bin starting at or beyond ``r``, the valid end points of
    every level at or below the bin's (its split halves' and their halves') over every
    line of the bin's window (half-width at the bin centre's distance, before any
    shrinking), and the near-edge view ray of each such sub-bin (its first step on the
    receiver's own line). ``proxy`` is :func:`~ssffao.reference.proxy.build_proxy` of
    orientation ``k`` on the same buffer, with every level."""
    if not math.isfinite(r):
        return True
    k, sigma = orientation_of(j, settings.directions)
    grid = proxy.grid
    u, v, p = _receiver(gbuffer, row, col, grid.alpha)
    s_p, i_p = (float(x) for x in grid.coords(u, v))
    line = math.floor(i_p) - grid.line0
    sched = FarSchedule(np.array([s_p]), sigma, settings, len(proxy.levels))
    points = []
    e = grid.e
    b0 = settings.b0
    while not sched.done:
        _, level, kk, s_c, dist, size = sched.step()
        level, kk, size = int(level[0]), int(kk[0]), float(size[0])
        top = proxy.levels[level]
        if not 0 <= kk - top.k0 < top.n_bins:
            break
        near_boundary = dist[0] - size / 2
        if near_boundary < r - SKIP_PREDICATE_RTOL * max(r, 1.0):
            continue
        h = int(sector_half_width(dist[0], settings))
        lines = slice(max(line - h, 0), min(line + h + 1, top.valid.shape[0]))
        for lv in range(level + 1):
            lvl = proxy.levels[lv]
            n_sub = 1 << (level - lv)
            for sub in range(kk * n_sub, (kk + 1) * n_sub):
                b = sub - lvl.k0
                if 0 <= b < lvl.n_bins:
                    ok = lvl.valid[lines, b]
                    points.append(lvl.points[lines, b][ok])
                # the sub-bin's near-edge ray: its first step, half a step inside it
                sub_size = b0 * 2.0 ** lv
                s_near = (sub + 0.5) * sub_size - sigma * (sub_size / 2 - 0.5)
                a, bb = plane_coords(gbuffer.camera, grid.alpha, u + (s_near - s_p) * e[0],
                                     v + (s_near - s_p) * e[1], 1.0)
                points.append(np.array([[float(a), float(bb)]]))
    if not points:
        return True
    rays = np.concatenate(points)
    return ray_clearance(p, sigma, rays, gbuffer.camera.is_perspective) >= reach * (1 - SKIP_PREDICATE_RTOL)
