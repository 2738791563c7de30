"""Timing one method: a fast-path run, the ray tracer's extrapolated full-frame time,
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
    seconds: float              # (extrapolated) full-frame wall time
    stats: dict
    frame: np.ndarray | None = None  # full inner obscurance (fast methods)


def time_raytrace(gbuffer: GBuffer, falloff: Falloff, rays: int, rows, cols, *,
                  seed: int = 1000, cores: int | None = None):
    """Time the screen-space ray tracer on a subset and extrapolate to the full frame.

    The tracer runs in one process on the subset and on every fourth receiver of it; a line
    ``t = a + b n`` through both times separates the per-frame cost ``a`` (sheet mesh and
    BVH) from the per-receiver cost ``b``. The full-frame estimate is
    ``a + b N / cores`` for the frame's ``N`` receivers (``cores``: all of them unless
    given): perfect scaling over the cores is assumed, which favours the ray tracer.

    Returns
    -------
    values : ndarray
        Obscurance at the subset (seed ``seed``, distinct from the ground truth's).
    seconds : float
        Extrapolated full-frame time.
    stats : dict
        ``rays_per_second`` (one process), ``fixed_seconds`` (``a``), ``receivers_timed``
        and ``receivers`` (``N``).
    """
    from ..raytrace import screen_space_reference
    rows, cols = np.asarray(rows), np.asarray(cols)
    n = len(rows)
    t0 = time.perf_counter()
    values = screen_space_reference(gbuffer, falloff, rays=rays, seed=seed,
                                    pixels=(rows, cols), processes=1)
    t_all = time.perf_counter() - t0
    q = len(rows[::4])
    a, b = 0.0, t_all / n
    if q >= 16:
        t0 = time.perf_counter()
        screen_space_reference(gbuffer, falloff, rays=rays, seed=seed,
                               pixels=(rows[::4], cols[::4]), processes=1)
        t_q = time.perf_counter() - t0
        if t_all > t_q:
            b = (t_all - t_q) / (n - q)
            a = max(0.0, t_all - b * n)
    full = int(np.isfinite(gbuffer.depth[gbuffer.inner]).sum())
    seconds = a + b * full / (cores or os.cpu_count() or 1)
    return values, seconds, {"rays_per_second": rays / b, "fixed_seconds": a,
                             "receivers_timed": n, "receivers": full}


def _execute(method: BenchMethod, gbuffer, falloff: Falloff, truth: GroundTruth,
             keep_frame=False, cores=None) -> _Run:
    if method.kind == "raytrace":
        values, seconds, stats = time_raytrace(gbuffer, falloff, method.rays, truth.rows,
                                               truth.cols, seed=1000 + method.rays,
                                               cores=cores)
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
