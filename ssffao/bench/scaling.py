"""The scaling checks: time against AO radius, resolution and Numba threads, and what the
skips save."""

from __future__ import annotations

import numpy as np

from ..evaluation import scene_gbuffer
from .config import BenchConfig
from .methods import BASELINE, FULL_METHODS, select_methods
from .timing import STAT_COLUMNS, _time_fast, _time_interleaved


def _size_label(size):
    return f"{size[0]}x{size[1]}"


def _work(r):
    """Samples taken (near + far field), in millions: a noise-free measure of work."""
    return ((r.get("near_samples") or 0) + (r.get("far_samples") or 0)) / 1e6



def _scaling(config: BenchConfig, log) -> list:
    import numba
    methods = select_methods(config.scaling_methods, FULL_METHODS)
    scene, cache, guard = config.scaling_scene, config.cache, config.guard
    g = scene_gbuffer(scene, size=tuple(config.scaling_size), guard=guard, cache=cache)
    radius = g.radius if g.radius is not None else 1.0
    size = _size_label(config.scaling_size)
    rows = []

    def record(check, key, value, sz, falloff, m, ms, stats, **extra):
        rows.append(dict(check=check, scene=scene, size=sz, falloff=falloff, method=m.name,
                         parameter=key, value=value, ms=ms, **extra,
                         **{k: stats.get(k) for k in STAT_COLUMNS}))

    log(f"scaling: time against AO radius ({scene} {size})")
    cases = [((fo, fac, m.name), g, m, m.settings(fo, radius * fac))
             for fo in ("rational", "linear") for fac in config.radius_factors for m in methods]
    for (fo, fac, name), (ms, st) in _time_interleaved(cases, config.scaling_repeats).items():
        m = next(x for x in methods if x.name == name)
        record("radius", "radius / R", fac, size, fo, m, ms, st)

    log("scaling: time against resolution")
    cases = []
    for sz in config.resolutions:
        gs = scene_gbuffer(scene, size=tuple(sz), guard=guard, cache=cache)
        cases += [((tuple(sz), m.name), gs, m, m.settings("rational", radius)) for m in methods]
    for (sz, name), (ms, st) in _time_interleaved(cases, config.scaling_repeats).items():
        m = next(x for x in methods if x.name == name)
        record("resolution", "megapixels (inner)", sz[0] * sz[1] / 1e6, _size_label(sz),
               "rational", m, ms, st)

    log("scaling: time against Numba threads")
    before = numba.get_num_threads()
    counts = config.threads
    if counts is None:
        top = numba.config.NUMBA_NUM_THREADS
        counts = sorted({min(2 ** k, top) for k in range(top.bit_length() + 1)} | {top})
    try:
        for n in counts:
            numba.set_num_threads(int(n))
            for m in methods:
                ms, st = _time_fast(g, m, m.settings("rational", radius), config.scaling_repeats)
                record("threads", "threads", int(n), size, "rational", m, ms, st)
    finally:
        numba.set_num_threads(before)

    log("scaling: what the skips save")
    base = select_methods([BASELINE], FULL_METHODS)[0]
    # skip_converged has no effect any more (see Settings): no variant of its own
    variants = {"all skips": {}, "no sky skip": dict(skip_sky=False),
                "no reach skip": dict(skip_unreachable=False),
                "no skips": dict(skip_sky=False, skip_unreachable=False)}
    cases = [((fo, label), g, base, base.settings(fo, radius).replace(**kw))
             for fo in ("rational", "linear") for label, kw in variants.items()]
    for (fo, label), (ms, st) in _time_interleaved(cases, config.scaling_repeats).items():
        record("skips", "skips", label, size, fo, base, ms, st,
               sky=float(np.mean(~np.isfinite(g.depth[g.inner]))))
    return rows
