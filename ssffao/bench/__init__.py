"""Accuracy per millisecond: every AO method of the fast path, and the brute-force
ray tracer a baker would otherwise use, timed and measured against one ground truth.

The benchmark answers the first question a user asks: how much accuracy does each method
buy per millisecond? For every scene, size and falloff it

1. computes a **ground truth**: the screen-space ray-traced reference
   (:func:`ssffao.raytrace.screen_space_reference`) on a fixed, seeded subset of inner
   non-sky receivers (:func:`truth_pixels`), as the mean of two seeds of many rays each,
   cached on disk by :func:`ssffao.evaluation.cached_reference` (its key covers the
   scene's depth and normals, camera, guard band, falloff, radius, rays, seed and the
   subset). Its own noise is half the mean ``|seed0 - seed1|`` on the subset, the
   expected error of the mean of two seeds;
2. runs every method once as warm-up (its full frame, indexed at the subset, gives its
   errors ``e_A``, ``e_<5%`` and bias against the ground truth), then ``repeats`` more
   times with the methods interleaved (the order rotates each round), and keeps the
   median time; ratios to "ours N=16" and "mipmap N=16" of the same run are reported
   beside the absolute times, since they survive a noisy machine better;
3. times the ray-traced alternatives (16, 64, 256 rays per pixel) on the subset, in one
   process: their full-frame time is their per-frame cost plus the frame's rays at their
   measured rate (see :func:`time_raytrace`).

:func:`run_benchmark` writes ``results.csv``, ``results.md`` (tables in the paper's form),
Pareto plots of time against ``e_A``, error images of one scene, and the scaling checks
(time against AO radius, resolution and threads; what the skips save). Every output
names the machine (:func:`machine_info`).

>>> from ssffao.bench import quick_config, run_benchmark          # doctest: +SKIP
>>> result = run_benchmark(quick_config(), "bench-out")           # doctest: +SKIP
>>> result.rows[0]["e_A"], result.rows[0]["ms"]                   # doctest: +SKIP

The package, one module per job: :mod:`~ssffao.bench.methods` (the named method grid),
:mod:`~ssffao.bench.config` (what a run depends on), :mod:`~ssffao.bench.machine`,
:mod:`~ssffao.bench.truth` (the ground truth), :mod:`~ssffao.bench.timing` (timing one
method), :mod:`~ssffao.bench.run` (the run itself), :mod:`~ssffao.bench.targets` (the
targets, as data), :mod:`~ssffao.bench.scaling` (the scaling checks),
:mod:`~ssffao.bench.report` (CSV and Markdown) and :mod:`~ssffao.bench.plots` (figures).
"""

from .config import (FULL_SCENES, BenchConfig, config_from_options, full_config, parse_sizes,
                     quick_config)
from .machine import machine_info, machine_line
from .methods import (BASELINE, FULL_METHODS, QUICK_METHODS, SECOND_BASELINE, BenchMethod,
                      method_grid, select_methods)
from .run import BenchResult, run_benchmark
from .targets import TARGETS, Target, check_targets
from .timing import STAT_COLUMNS, time_raytrace
from .truth import GroundTruth, ground_truth, truth_pixels

__all__ = ["BenchMethod", "BenchConfig", "BenchResult", "GroundTruth", "FULL_METHODS",
           "QUICK_METHODS", "FULL_SCENES", "method_grid", "select_methods", "quick_config",
           "full_config", "config_from_options", "parse_sizes", "machine_info",
           "machine_line", "truth_pixels", "ground_truth", "time_raytrace", "check_targets",
           "run_benchmark", "Target", "TARGETS", "BASELINE", "SECOND_BASELINE",
           "STAT_COLUMNS"]
