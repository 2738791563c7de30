"""One benchmark run: every scene, size and falloff, every method, the targets and the
scaling checks, and the files they are written to."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..evaluation import scene_gbuffer
from ..falloff import make_falloff
from ..io.atomic import atomic_write_text
from ..metrics import error_summary
from .config import BenchConfig
from .machine import machine_info, machine_line
from .methods import BASELINE, SECOND_BASELINE
from .plots import _image_writer
from .report import _write_outputs
from .scaling import _scaling, _size_label
from .targets import check_targets
from .timing import STAT_COLUMNS, TIMED_RAYS, _execute, _median_ms, _rounds
from .truth import ground_truth


def _bench_case(gbuffer, falloff, truth, methods, repeats, *, log, images=None, cores=None,
                timed_rays=TIMED_RAYS):
    """Warm-up run of every method (errors), then ``repeats`` interleaved timed rounds.
    Returns one row dict per method."""
    rows = {}
    runs = {}
    for m in methods:
        run = _execute(m, gbuffer, falloff, truth, keep_frame=images is not None,
                       cores=cores, timed_rays=timed_rays)
        err = error_summary(1 - truth.values, 1 - run.values)
        se = float(np.std(np.abs(run.values - truth.values)) / math.sqrt(len(truth.values)))
        rows[m.name] = dict(method=m.name, family=m.family, e_A=err["e_A"], e_5=err["e_5"],
                            bias=err["bias"], e_max=err["max"], e_A_se=se,
                            warmup_ms=1e3 * run.seconds, extrapolated=m.kind == "raytrace",
                            **{k: run.stats.get(k) for k in STAT_COLUMNS},
                            rays_per_second=run.stats.get("rays_per_second"),
                            fixed_ms=(1e3 * run.stats["fixed_seconds"]
                                      if "fixed_seconds" in run.stats else None))
        runs[m.name] = []
        if images is not None:
            images(m, run, err)
        log(f"    {m.name:34s} e_A {100 * err['e_A']:6.3f}%  e<5% {100 * err['e_5']:6.2f}%  "
            f"(warm-up {run.seconds * 1e3:9.1f} ms)")
    for order in _rounds(methods, repeats):
        for m in order:
            runs[m.name].append(_execute(m, gbuffer, falloff, truth, cores=cores,
                                         timed_rays=timed_rays).seconds)
    for m in methods:
        # repeats = 0: the warm-up run is the only timing (kernels load from the on-disk
        # cache, so after the first case it is a warm run; the first case pays the load)
        t = runs[m.name] or [rows[m.name]["warmup_ms"] / 1e3]
        rows[m.name].update(ms=_median_ms(t), ms_min=1e3 * min(t), ms_max=1e3 * max(t),
                            repeats=len(t))
    for base, col in ((BASELINE, "x_ours16"), (SECOND_BASELINE, "x_mipmap16")):
        ref = rows.get(base, {}).get("ms")
        for r in rows.values():
            r[col] = r["ms"] / ref if ref else None
    return [rows[m.name] for m in methods]


# -- the whole run ---------------------------------------------------------------------

@dataclass
class BenchResult:
    """What :func:`run_benchmark` measured and wrote.

    Attributes
    ----------
    rows : list of dict
        One per scene, size, falloff and method (the CSV's rows).
    truths : list of dict
        One per scene, size and falloff: radius, receivers, noise and cost of the ground
        truth.
    scaling : list of dict
        The scaling checks' measurements (``check`` names which).
    targets : list of dict
        :func:`check_targets` of ``rows``.
    machine : dict
    files : list of Path
    seconds : float
        Wall time of the run.
    """

    rows: list
    truths: list
    scaling: list
    targets: list
    machine: dict
    config: BenchConfig
    files: list = field(default_factory=list)
    seconds: float = 0.0



def run_benchmark(config: BenchConfig, out, *, log=print) -> BenchResult:
    """Run the benchmark of ``config`` and write its outputs into folder ``out``.

    Outputs: ``results.csv``, ``results.md``, ``truth.csv``, ``scaling.csv``,
    ``pareto-<scene>-<size>-<falloff>.png``, ``errors/<scene>-<method>.png`` (and
    ``errors/<scene>-truth.png``), ``scaling-radius.png``, ``scaling-resolution.png``,
    ``scaling-threads.png``, ``skips.png``.

    Parameters
    ----------
    config : BenchConfig
    out : path
        Output folder (created).
    log : callable
        Receives one progress line at a time.
    """
    if config.run_threads is not None:
        from ..api import _with_threads
        return _with_threads(config.run_threads, _run, config, out, log)
    return _run(config, out, log)


def _run(config: BenchConfig, out, log) -> BenchResult:
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_info()
    log(f"machine: {machine_line(machine)}")
    rows, truths = [], []
    image_done = False
    for scene in config.scenes:
        for si, size in enumerate(config.sizes):
            g = scene_gbuffer(scene, size=tuple(size), guard=config.guard, cache=config.cache)
            radius = g.radius if g.radius is not None else 1.0
            for fi, fname in enumerate(config.falloffs):
                f = make_falloff(fname, radius)
                log(f"{scene} {_size_label(size)} {fname} (R={radius:g}): ground truth, "
                    f"{config.truth_rays} rays x 2 seeds on up to {config.truth_receivers} "
                    "receivers ...")
                truth = ground_truth(g, f, rays=config.truth_rays,
                                     receivers=config.truth_receivers,
                                     seeds=config.truth_seeds, cache=config.cache,
                                     processes=config.processes)
                sky = float(1 - truth.receivers / (g.inner_shape[0] * g.inner_shape[1]))
                truths.append(dict(scene=scene, size=_size_label(size), falloff=fname,
                                   radius=radius, receivers=truth.receivers,
                                   subset=len(truth.rows), sky=sky, rays=truth.rays,
                                   noise=truth.noise, seconds=truth.seconds))
                log(f"  ground truth noise {100 * truth.noise:.3f}% ({truth.seconds:.1f} s)")
                images = None
                if not image_done and scene == config.image_scene:
                    images = _image_writer(out / "errors", scene, g, truth, machine)
                    image_done = True
                for r in _bench_case(g, f, truth, config.methods, config.repeats, log=log,
                                     images=images, cores=config.run_threads,
                                     timed_rays=config.tracer_timed_rays):
                    rows.append(dict(scene=scene, size=_size_label(size), falloff=fname,
                                     radius=radius, **r))
    targets = check_targets(rows)
    scaling = _scaling(config, log) if config.scaling else []
    end = machine_info()
    machine.update(threading_layer=end["threading_layer"], loadavg_end=end["loadavg"])
    result = BenchResult(rows, truths, scaling, targets, machine, config)
    result.files = _write_outputs(result, out)
    result.seconds = time.perf_counter() - t_start
    # the run time is only known now: add it to the table (rewritten atomically)
    md = out / "results.md"
    atomic_write_text(md, md.read_text() + f"\nThis run took {result.seconds / 60:.1f} min of "
                      "wall time.\n")
    log(f"wrote {len(result.files)} files to {out} in {result.seconds / 60:.1f} min")
    return result
