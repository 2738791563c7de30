"""Timing one method: a fast-path run, the ray tracer's full-frame time from its rate,
interleaved rounds and their median."""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from ..falloff import Falloff
from ..gbuffer import GBuffer
from .methods import BenchMethod
from .truth import GroundTruth

#: statistics of the fast path copied into the CSV (missing ones are left empty)
STAT_COLUMNS = ("receivers", "sky_pixels_skipped", "near_samples", "far_samples", "raises",
                "stopped_by_reach", "stopped_converged", "lod_levels_built",
                "lod_levels_skipped", "proxy_steps_built", "proxy_steps_skipped")



@dataclass
class _Run:
    values: np.ndarray          # obscurance at the truth subset
    seconds: float              # full-frame wall time (ray tracer: from its rate)
    stats: dict
    frame: np.ndarray | None = None  # full inner obscurance (fast methods)


#: rays the tracer's rate is measured on, at least (the subset is traced again until then)
TIMED_RAYS = 1 << 22


def time_raytrace(gbuffer: GBuffer, falloff: Falloff, rays: int, rows, cols, *,
                  seed: int = 1000, cores: int | None = None, timed_rays: int = TIMED_RAYS):
    """Time the screen-space ray tracer and estimate its full-frame time from its measured
    rate.

    The tracer runs in one process on the subset (its obscurance there is the method's
    values), then on the subset repeated (the same receivers, other ray streams) until at
    least ``timed_rays`` rays have been traced in all. Each run's clock separates its
    per-frame cost (the sheet mesh, the normals, the Embree scene and its BVH: everything
    but the rays) from its rays (:class:`~ssffao.raytrace.TraceStats`). The full-frame
    estimate is

        seconds = a + N rays / (r cores)

    with ``a`` the smaller per-frame cost of the runs (the mesh is the whole frame's in
    each run), ``r`` the rays per second over all timed rays, ``N`` the frame's receivers
    and ``cores`` all of them unless given: perfect scaling over the cores is assumed,
    which favours the tracer.

    Returns
    -------
    values : ndarray
        Obscurance at the subset (seed ``seed``, distinct from the ground truth's).
    seconds : float
        Estimated full-frame time.
    stats : dict
        ``rays_per_second`` (one process), ``fixed_seconds`` (``a``), ``rays_timed``,
        ``receivers_timed`` (of the first run) and ``receivers`` (``N``).
    """
    from ..raytrace import screen_space_reference
    rows, cols = np.asarray(rows), np.asarray(cols)
    n = len(rows)

    def traced(r, c, s):
        t0 = time.perf_counter()
        v, st = screen_space_reference(gbuffer, falloff, rays=rays, seed=s, pixels=(r, c),
                                       processes=1, return_stats=True)
        return v, time.perf_counter() - t0 - st.trace_seconds, st

    values, fixed, st = traced(rows, cols, seed)
    rays_timed, trace_s = st.rays, st.trace_seconds
    if 0 < rays_timed < timed_rays:
        k = -(-(timed_rays - rays_timed) // rays_timed)
        _, fixed_k, st = traced(np.tile(rows, k), np.tile(cols, k), seed + 1)
        fixed = min(fixed, fixed_k)
        rays_timed += st.rays
        trace_s += st.trace_seconds
    rate = rays_timed / trace_s if trace_s > 0 else float("inf")
    full = int(np.isfinite(gbuffer.depth[gbuffer.inner]).sum())
    seconds = fixed + full * rays / (rate * (cores or os.cpu_count() or 1))
    return values, seconds, {"rays_per_second": rate, "fixed_seconds": fixed,
                             "rays_timed": rays_timed, "receivers_timed": n,
                             "receivers": full}


def _execute(method: BenchMethod, gbuffer, falloff: Falloff, truth: GroundTruth,
             keep_frame=False, cores=None, timed_rays=TIMED_RAYS) -> _Run:
    if method.kind == "raytrace":
        values, seconds, stats = time_raytrace(gbuffer, falloff, method.rays, truth.rows,
                                               truth.cols, seed=1000 + method.rays,
                                               cores=cores, timed_rays=timed_rays)
        return _Run(values, seconds, stats)
    from ..fast.combine import ambient_obscurance
    s = method.settings(falloff.name, falloff.radius)
    t0 = time.perf_counter()
    res = ambient_obscurance(gbuffer, s, method=method.kind)
    seconds = time.perf_counter() - t0
    a = np.clip(res.obscurance, 0, 1)  # what compute_ao returns
    return _Run(a[truth.rows, truth.cols], seconds, dict(res.stats),
                a if keep_frame else None)


def _median_ms(seconds):
    return 1e3 * statistics.median(seconds)


def _rounds(items, repeats):
    """``repeats`` rounds over ``items``, each starting one later (interleaved, so no
    method always runs first after another)."""
    items = list(items)
    for r in range(repeats):
        k = r % len(items)
        yield items[k:] + items[:k]



def _time_fast(gbuffer, method, settings, repeats):
    """Median ms (after one warm-up run) and the stats of a fast-path method."""
    from ..fast.combine import ambient_obscurance
    res = ambient_obscurance(gbuffer, settings, method=method.kind)
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ambient_obscurance(gbuffer, settings, method=method.kind)
        t.append(time.perf_counter() - t0)
    return _median_ms(t), dict(res.stats)


def _time_interleaved(cases, repeats):
    """``cases``: list of ``(key, gbuffer, method, settings)``. One warm-up run each, then
    ``repeats`` interleaved rounds. Returns ``{key: (median ms, stats)}``."""
    from ..fast.combine import ambient_obscurance
    stats, times = {}, {}
    for key, g, m, s in cases:
        stats[key] = dict(ambient_obscurance(g, s, method=m.kind).stats)
        times[key] = []
    for order in _rounds(cases, repeats):
        for key, g, m, s in order:
            t0 = time.perf_counter()
            ambient_obscurance(g, s, method=m.kind)
            times[key].append(time.perf_counter() - t0)
    return {k: (_median_ms(times[k]), stats[k]) for k in times}
