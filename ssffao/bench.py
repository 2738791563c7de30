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
   process, and extrapolates to the full frame (see :func:`time_raytrace`).

:func:`run_benchmark` writes ``results.csv``, ``results.md`` (tables in the paper's form),
Pareto plots of time against ``e_A``, error images of one scene, and the scaling checks
(time against AO radius, resolution and threads; what the skips save). Every output
names the machine (:func:`machine_info`).

>>> from ssffao.bench import quick_config, run_benchmark          # doctest: +SKIP
>>> result = run_benchmark(quick_config(), "bench-out")           # doctest: +SKIP
>>> result.rows[0]["e_A"], result.rows[0]["ms"]                   # doctest: +SKIP
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import math
import os
import platform
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .evaluation import PROCEDURAL_SCENES, cached_reference, scene_gbuffer, scene_names
from .falloff import Falloff, make_falloff
from .gbuffer import GBuffer
from .metrics import error_summary
from .settings import Settings

__all__ = ["BenchMethod", "BenchConfig", "BenchResult", "GroundTruth", "FULL_METHODS",
           "QUICK_METHODS", "FULL_SCENES", "method_grid", "select_methods", "quick_config",
           "full_config", "config_from_options", "parse_sizes", "machine_info",
           "machine_line", "truth_pixels", "ground_truth", "time_raytrace", "check_targets",
           "run_benchmark"]

BASELINE = "ours N=16"
SECOND_BASELINE = "mipmap N=16"
#: the real scenes the issue names, used by the full mode when present
FULL_SCENES = PROCEDURAL_SCENES + ("sponza", "sibenik", "conference", "srtm-terrain")
#: statistics of the fast path copied into the CSV (missing ones are left empty)
STAT_COLUMNS = ("receivers", "sky_pixels_skipped", "near_samples", "far_samples", "raises",
                "stopped_by_reach", "stopped_converged", "lod_levels_built",
                "lod_levels_skipped", "proxy_steps_built", "proxy_steps_skipped")


# -- the method grid ---------------------------------------------------------------------

@dataclass(frozen=True)
class BenchMethod:
    """One named configuration of the benchmark.

    Parameters
    ----------
    name : str
        The label in every table and plot (e.g. ``"ours N=16, 2 views"``).
    kind : {"ssffao", "mipmap", "sparse", "dense", "raytrace"}
        A method of :func:`ssffao.fast.combine.ambient_obscurance`, or the screen-space
        ray tracer.
    options : tuple of (str, value)
        :class:`~ssffao.settings.Settings` fields (falloff and radius come from the
        benchmark case), or ``(("rays", n),)`` for the ray tracer.
    """

    name: str
    kind: str
    options: tuple = ()

    @property
    def family(self) -> str:
        """``"ours"``, ``"mipmap"``, ``"sparse"``, ``"dense"`` or ``"ray-traced"``."""
        return {"ssffao": "ours", "raytrace": "ray-traced"}.get(self.kind, self.kind)

    @property
    def slug(self) -> str:
        """The name as a file-name fragment (``ours-n-16-2-views``)."""
        s = "".join(ch if ch.isalnum() else "-" for ch in self.name.lower())
        while "--" in s:
            s = s.replace("--", "-")
        return s.strip("-")

    def settings(self, falloff: str, radius: float) -> Settings:
        """The :class:`~ssffao.settings.Settings` of this configuration."""
        if self.kind == "raytrace":
            raise ValueError(f"{self.name} is the ray tracer; it has no Settings")
        return Settings(falloff=falloff, radius=radius, **dict(self.options))

    @property
    def rays(self) -> int:
        """Rays per pixel of a ray-traced method."""
        return int(dict(self.options)["rays"])


def _ours(n, b0=10, views=1, lod=True):
    parts = [f"ours N={n}"]
    if b0 != 10:
        parts.append(f"B0={b0}")
    if views == 2:
        parts.append("2 views")
    if not lod:
        parts.append("no LOD")
    return BenchMethod(", ".join(parts), "ssffao",
                       (("directions", n), ("b0", b0), ("views", views), ("lod", lod)))


def _ray_traced(rays):
    return BenchMethod(f"ray-traced {rays} rpp", "raytrace", (("rays", rays),))


def method_grid(mode: str = "full") -> tuple:
    """The named configurations of ``mode``.

    ``"full"``: ours at N in {8, 16, 32} x B0 in {5, 10, 20} x 1 or 2 views x LOD on or
    off; mipmap N in {16, 32, 64}; sparse N = 16; dense N = 16 and 32; the ray tracer at
    16, 64 and 256 rays per pixel (45 in all). ``"quick"``: ours N = 16 and 32, mipmap,
    sparse and dense N = 16, the ray tracer at 64 rays per pixel.
    """
    if mode == "quick":
        return (_ours(16), _ours(32), BenchMethod("mipmap N=16", "mipmap", (("directions", 16),)),
                BenchMethod("sparse N=16", "sparse", (("directions", 16),)),
                BenchMethod("dense N=16", "dense", (("directions", 16),)), _ray_traced(64))
    if mode != "full":
        raise ValueError(f"mode must be 'quick' or 'full', got {mode!r}")
    ours = [_ours(n, b0, views, lod) for n in (8, 16, 32) for b0 in (10, 5, 20)
            for views in (1, 2) for lod in (True, False)]
    return tuple(ours + [BenchMethod(f"mipmap N={n}", "mipmap", (("directions", n),))
                         for n in (16, 32, 64)]
                 + [BenchMethod("sparse N=16", "sparse", (("directions", 16),))]
                 + [BenchMethod(f"dense N={n}", "dense", (("directions", n),)) for n in (16, 32)]
                 + [_ray_traced(r) for r in (16, 64, 256)])


FULL_METHODS = method_grid("full")
QUICK_METHODS = method_grid("quick")


def select_methods(names, grid=FULL_METHODS) -> tuple:
    """Methods of ``grid`` by exact name (or all whose name starts with an entry ending
    in ``*``, e.g. ``"ours N=16*"``), in grid order. Unknown names raise ``ValueError``."""
    picked = set()
    for want in names:
        want = want.strip()
        if want.endswith("*"):
            hits = [m.name for m in grid if m.name.startswith(want[:-1])]
        else:
            hits = [m.name for m in grid if m.name == want]
        if not hits:
            raise ValueError(f"no benchmark method matches {want!r}; known: "
                             + ", ".join(m.name for m in grid))
        picked.update(hits)
    return tuple(m for m in grid if m.name in picked)


# -- configuration -------------------------------------------------------------------

@dataclass(frozen=True)
class BenchConfig:
    """Everything a benchmark run depends on.

    Parameters
    ----------
    mode : str
        ``"quick"`` or ``"full"`` (a label in the outputs).
    scenes : tuple of str
        Names known to :func:`ssffao.evaluation.scene_gbuffer`.
    sizes : tuple of (int, int)
        Inner image sizes ``(W, H)``; the guard band is ``guard`` per side on top.
    falloffs : tuple of str
        Falloff names; the radius is each scene's own.
    methods : tuple of BenchMethod
    repeats : int
        Timed runs per method after the warm-up run (the median is reported).
    truth_rays : int
        Rays per receiver and seed of the ground truth.
    truth_receivers : int
        Size of the fixed subset of inner non-sky receivers the ground truth, and every
        error, is evaluated on (all receivers if the image has fewer).
    truth_seeds : tuple of int
        Seeds of the ground truth (its value is their mean).
    guard : float
        Guard band per side as a fraction of the inner size.
    image_scene : str or None
        Scene whose error images are written (first size and falloff); None for none.
    scaling : bool
        Run the scaling checks.
    scaling_scene : str
        Scene of the scaling checks (one with sky, so the sky skip has work to save).
    scaling_size : (int, int)
        Size of the radius, thread and skip checks.
    radius_factors : tuple of float
        Multiples of the scene's radius for the radius check.
    resolutions : tuple of (int, int)
        Sizes of the resolution check.
    threads : tuple of int or None
        Numba thread counts of the thread check (default 1, 2, 4, ... up to all).
    scaling_methods : tuple of str
        Method names (of :data:`FULL_METHODS`) of the radius, resolution and thread checks.
    scaling_repeats : int
    cache : str or None
        Cache folder of G-buffers and references (default ``$SSFFAO_CACHE`` or
        ``~/.cache/ssffao``).
    processes : int or None
        Worker processes of the ground-truth tracer (default: all cores).
    """

    mode: str = "quick"
    scenes: tuple = PROCEDURAL_SCENES
    sizes: tuple = ((320, 180),)
    falloffs: tuple = ("rational",)
    methods: tuple = QUICK_METHODS
    repeats: int = 2
    truth_rays: int = 512
    truth_receivers: int = 4096
    truth_seeds: tuple = (0, 1)
    guard: float = 0.1
    image_scene: str | None = "courtyard"
    scaling: bool = True
    scaling_scene: str = "terrain"
    scaling_size: tuple = (160, 90)
    radius_factors: tuple = (0.25, 1.0, 4.0)
    resolutions: tuple = ((160, 90), (320, 180), (640, 360))
    threads: tuple | None = None
    scaling_methods: tuple = (BASELINE, SECOND_BASELINE)
    scaling_repeats: int = 1
    cache: str | None = None
    processes: int | None = None

    def __post_init__(self):
        if self.repeats < 0 or self.scaling_repeats < 1:
            raise ValueError("repeats must be at least 0 (0: the warm-up run is the timing)")
        if len(self.truth_seeds) != 2:
            raise ValueError("the ground truth needs exactly two seeds (its noise is "
                             "measured between them)")
        if not self.methods:
            raise ValueError("no methods to benchmark")
        for name in self.falloffs:
            make_falloff(name, 1.0)

    def replace(self, **changes) -> "BenchConfig":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def quick_config(**overrides) -> BenchConfig:
    """A few minutes on two cores, ground truth included: the procedural scenes at
    320x180, the quick method subset, 2 repeats, rational falloff, 512-ray ground truth
    on 4096 receivers, small scaling checks."""
    return BenchConfig().replace(**overrides)


def full_config(**overrides) -> BenchConfig:
    """The issue's benchmark: procedural and real scenes (those found) at 1280x720 and
    1920x1080, rational and linear falloff, the full method grid, 3 repeats, 4096-ray
    ground truth (x 2 seeds) on 4096 receivers, scaling checks at 1280x720 over radii
    R/8 .. 8R, 320x180 .. 1920x1080 and 1 .. all threads. Days on two cores (see
    benchmarks/README.md for the estimate and for cheaper subsets)."""
    found = set(scene_names())
    scenes = tuple(s for s in FULL_SCENES if s in found)
    # error images of a procedural scene: the real scenes' licences (CC BY-NC and the
    # like) do not cover committing renderings of them into the project
    image = "courtyard" if "courtyard" in scenes else scenes[0]
    return BenchConfig(
        mode="full", scenes=scenes, sizes=((1280, 720), (1920, 1080)),
        falloffs=("rational", "linear"), methods=FULL_METHODS, repeats=3, truth_rays=4096,
        image_scene=image, scaling_size=(1280, 720),
        radius_factors=(1 / 8, 1 / 4, 1 / 2, 1.0, 2.0, 4.0, 8.0),
        resolutions=((320, 180), (640, 360), (1280, 720), (1920, 1080)),
        scaling_repeats=3).replace(**overrides)


def parse_sizes(text: str) -> tuple:
    """``"320x180,640x360"`` -> ``((320, 180), (640, 360))``."""
    sizes = []
    for part in text.split(","):
        try:
            w, h = (int(x) for x in part.strip().lower().split("x"))
        except ValueError:
            raise ValueError(f"sizes must be WxH[,WxH...] (e.g. 320x180), got {part!r}") from None
        if w < 8 or h < 8:
            raise ValueError(f"sizes must be at least 8x8, got {part!r}")
        sizes.append((w, h))
    return tuple(sizes)


def config_from_options(mode: str = "quick", *, scenes=None, sizes=None, falloffs=None,
                        methods=None, repeats=None, cache=None, scaling=None,
                        truth_rays=None) -> BenchConfig:
    """A :class:`BenchConfig` from command-line style options (comma-separated strings
    or sequences; None keeps the mode's default). ``scenes="all"`` takes every scene
    found; ``methods`` are names of :data:`FULL_METHODS` (``"ours*"`` patterns allowed).
    """
    if mode not in ("quick", "full"):
        raise ValueError(f"mode must be 'quick' or 'full', got {mode!r}")
    base = full_config() if mode == "full" else quick_config()
    split = (lambda v: [x.strip() for x in v.split(",") if x.strip()]
             if isinstance(v, str) else list(v))
    changes = {}
    if scenes is not None:
        names = scene_names() if scenes == "all" else split(scenes)
        known = set(PROCEDURAL_SCENES) | set(scene_names())
        unknown = [s for s in names if s not in known]
        if unknown:
            raise ValueError(f"unknown or absent scene(s) {', '.join(unknown)}; found: "
                             + ", ".join(sorted(known)))
        changes["scenes"] = tuple(names)
        if base.image_scene not in names:
            changes["image_scene"] = names[0]
        if base.scaling_scene not in names and mode == "quick":
            changes["scaling_scene"] = names[0]
    if sizes is not None:
        changes["sizes"] = parse_sizes(sizes) if isinstance(sizes, str) else tuple(sizes)
    if falloffs is not None:
        changes["falloffs"] = tuple(split(falloffs))
    if methods is not None:
        # names like "ours N=16, 2 views" hold commas: separate such names with ";"
        if isinstance(methods, str) and ";" in methods:
            methods = [x.strip() for x in methods.split(";") if x.strip()]
        changes["methods"] = select_methods(split(methods), FULL_METHODS)
    if repeats is not None:
        changes["repeats"] = int(repeats)
    if cache is not None:
        changes["cache"] = str(cache)
    if scaling is not None:
        changes["scaling"] = bool(scaling)
    if truth_rays is not None:
        changes["truth_rays"] = int(truth_rays)
    return base.replace(**changes)


# -- the machine ---------------------------------------------------------------------

def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def machine_info() -> dict:
    """What the times were measured on: processor, cores, Numba threads, versions, date
    and the load average (a loaded machine is a noisy one)."""
    import numba
    try:
        load = tuple(round(x, 2) for x in os.getloadavg())
    except (OSError, AttributeError):
        load = None
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet
        layer = None
    return {"processor": platform.processor() or platform.machine(),
            "cpu_model": _cpu_model(), "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(), "threading_layer": layer,
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
            "system": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "loadavg": load}


def machine_line(info: dict) -> str:
    """One line naming the machine, for every output."""
    cpu = info.get("cpu_model") or info.get("processor") or "unknown CPU"
    load = info.get("loadavg")
    load = f", load average {load[0]:g}" if load else ""
    end = info.get("loadavg_end")
    load += f" at the start, {end[0]:g} at the end" if end and load else ""
    layer = info.get("threading_layer")
    layer = f" ({layer})" if layer else ""
    if info.get("omp_wait_policy"):
        layer += f", OMP_WAIT_POLICY={info['omp_wait_policy']}"
    return (f"{cpu} ({info.get('processor')}), {info.get('cpu_count')} cores, "
            f"{info.get('numba_threads')} Numba threads{layer}, Python {info.get('python')}, "
            f"Numba {info.get('numba')}, {info.get('date')}{load}")


# -- ground truth --------------------------------------------------------------------

@dataclass
class GroundTruth:
    """The ground truth of one scene, size and falloff on a receiver subset.

    Attributes
    ----------
    rows, cols : ndarray of int
        Inner-image coordinates of the receivers.
    values : ndarray
        Obscurance ``A``, the mean of the two seeds.
    noise : float
        Half the mean ``|seed0 - seed1|``: the expected ``e_A`` of ``values`` against the
        exact obscurance.
    rays : int
        Rays per receiver and seed.
    receivers : int
        Inner non-sky receivers of the full frame.
    seconds : float
        Wall time to obtain it (near 0 when cached).
    """

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray
    noise: float
    rays: int
    receivers: int
    seconds: float = 0.0


def truth_pixels(gbuffer: GBuffer, count: int = 4096, seed: int = 0):
    """A fixed, seeded subset of ``count`` inner non-sky pixels (all if fewer), sorted in
    raster order: ``(rows, cols)`` in inner-image coordinates.

    Drawn uniformly without replacement with ``np.random.default_rng(seed)``, so errors on
    it estimate the full frame's, and the same G-buffer always gives the same subset.
    """
    rs, cs = gbuffer.inner
    rows, cols = np.nonzero(np.isfinite(gbuffer.depth[rs, cs]))
    if len(rows) > count:
        pick = np.sort(np.random.default_rng(seed).choice(len(rows), count, replace=False))
        rows, cols = rows[pick], cols[pick]
    return rows.astype(np.int64), cols.astype(np.int64)


def ground_truth(gbuffer: GBuffer, falloff: Falloff, *, rays: int = 4096,
                 receivers: int = 4096, seeds=(0, 1), cache=None,
                 processes=None) -> GroundTruth:
    """Ray-traced ground truth on :func:`truth_pixels`: the mean of two seeds of
    :func:`~ssffao.evaluation.cached_reference` with ``rays`` rays each (cached on disk)."""
    t0 = time.perf_counter()
    rows, cols = truth_pixels(gbuffer, receivers)
    if len(rows) == 0:
        raise ValueError("the image has no non-sky receivers")
    a0, a1 = (cached_reference(gbuffer, falloff, rays=rays, seed=s, pixels=(rows, cols),
                               cache=cache, processes=processes) for s in seeds)
    return GroundTruth(rows, cols, (a0 + a1) / 2, float(np.mean(np.abs(a0 - a1)) / 2), rays,
                       int(np.isfinite(gbuffer.depth[gbuffer.inner]).sum()),
                       time.perf_counter() - t0)


# -- running one method ----------------------------------------------------------------

@dataclass
class _Run:
    values: np.ndarray          # obscurance at the truth subset
    seconds: float              # (extrapolated) full-frame wall time
    stats: dict
    frame: np.ndarray | None = None  # full inner obscurance (fast methods)


def time_raytrace(gbuffer: GBuffer, falloff: Falloff, rays: int, rows, cols, *,
                  seed: int = 1000):
    """Time the screen-space ray tracer on a subset and extrapolate to the full frame.

    The tracer runs in one process on the subset and on every fourth receiver of it; a line
    ``t = a + b n`` through both times separates the per-frame cost ``a`` (sheet mesh and
    BVH) from the per-receiver cost ``b``. The full-frame estimate is
    ``a + b N / cores`` for the frame's ``N`` receivers: perfect scaling over all cores
    is assumed, which favours the ray tracer.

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
    from .raytrace import screen_space_reference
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
    seconds = a + b * full / (os.cpu_count() or 1)
    return values, seconds, {"rays_per_second": rays / b, "fixed_seconds": a,
                             "receivers_timed": n, "receivers": full}


def _execute(method: BenchMethod, gbuffer, falloff: Falloff, truth: GroundTruth,
             keep_frame=False) -> _Run:
    if method.kind == "raytrace":
        values, seconds, stats = time_raytrace(gbuffer, falloff, method.rays, truth.rows,
                                               truth.cols, seed=1000 + method.rays)
        return _Run(values, seconds, stats)
    from .fast.combine import ambient_obscurance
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


# -- one benchmark case ----------------------------------------------------------------

def _bench_case(gbuffer, falloff, truth, methods, repeats, *, log, images=None):
    """Warm-up run of every method (errors), then ``repeats`` interleaved timed rounds.
    Returns one row dict per method."""
    rows = {}
    runs = {}
    for m in methods:
        run = _execute(m, gbuffer, falloff, truth, keep_frame=images is not None)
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
            runs[m.name].append(_execute(m, gbuffer, falloff, truth).seconds)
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


def _size_label(size):
    return f"{size[0]}x{size[1]}"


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
                                     images=images):
                    rows.append(dict(scene=scene, size=_size_label(size), falloff=fname,
                                     radius=radius, **r))
    targets = check_targets(rows)
    scaling = _scaling(config, log) if config.scaling else []
    end = machine_info()
    machine.update(threading_layer=end["threading_layer"], loadavg_end=end["loadavg"])
    result = BenchResult(rows, truths, scaling, targets, machine, config)
    result.files = _write_outputs(result, out)
    result.seconds = time.perf_counter() - t_start
    # the run time is only known now: append it to the table
    with open(out / "results.md", "a") as fh:
        fh.write(f"\nThis run took {result.seconds / 60:.1f} min of wall time.\n")
    log(f"wrote {len(result.files)} files to {out} in {result.seconds / 60:.1f} min")
    return result


# -- targets ---------------------------------------------------------------------------

def check_targets(rows) -> list:
    """The issue's targets, per scene, size and falloff, where both methods were run.

    Each entry: ``target``, ``scene``, ``size``, ``falloff``, ``value`` (what was
    measured), ``goal`` (the bound), ``passed``, ``detail`` (a sentence with the margin).
    """
    cases = {}
    for r in rows:
        cases.setdefault((r["scene"], r["size"], r["falloff"]), {})[r["method"]] = r
    out = []

    def add(target, key, value, goal, passed, detail):
        out.append(dict(target=target, scene=key[0], size=key[1], falloff=key[2],
                        value=value, goal=goal, passed=bool(passed), detail=detail))

    for key, m in cases.items():
        o16, o32, mm16 = m.get("ours N=16"), m.get("ours N=32"), m.get("mipmap N=16")
        d32, rt64 = m.get("dense N=32"), m.get("ray-traced 64 rpp")
        if o16 and mm16:
            x = o16["ms"] / mm16["ms"]
            add("ours16 time <= 1.3 x mipmap16", key, x, 1.3, x <= 1.3,
                f"{x:.2f}x mipmap16's time" + ("" if x <= 1.3 else
                                               f" ({x / 1.3 - 1:+.1%} over the bound)"))
            d = 100 * (o16["e_A"] - mm16["e_A"])
            add("ours16 e_A < mipmap16 e_A", key, d, 0.0, d < 0,
                f"e_A {100 * o16['e_A']:.3f}% vs {100 * mm16['e_A']:.3f}% ({d:+.3f} points)")
        if o32 and d32:
            x = d32["ms"] / o32["ms"]
            add("ours32 >= 20x faster than dense32", key, x, 20.0, x >= 20,
                f"{x:.1f}x faster" + ("" if x >= 20 else f" (short by {20 / x:.1f}x)"))
            d = 100 * (o32["e_A"] - d32["e_A"])
            add("ours32 e_A within 0.2 points of dense32", key, d, 0.2, d <= 0.2,
                f"e_A {100 * o32['e_A']:.3f}% vs {100 * d32['e_A']:.3f}% ({d:+.3f} points)")
        if o16 and rt64:
            x = rt64["ms"] / o16["ms"]
            add("ours16 >= 20x faster than ray-traced 64 rpp", key, x, 20.0, x >= 20,
                f"{x:.1f}x faster" + ("" if x >= 20 else f" (short by {20 / x:.1f}x)"))
            d = 100 * (o16["e_A"] - rt64["e_A"])
            add("ours16 e_A < ray-traced 64 rpp e_A", key, d, 0.0, d < 0,
                f"e_A {100 * o16['e_A']:.3f}% vs the tracer's own {100 * rt64['e_A']:.3f}% "
                f"({d:+.3f} points)")
        for r, name, goal in ((o16, "ours16", 1.0), (o32, "ours32", 0.8)):
            if r:
                v = 100 * r["e_A"]
                add(f"{name} e_A <= {goal}%", key, v, goal, v <= goal,
                    f"{v:.3f}%" + ("" if v <= goal else f" ({v - goal:+.3f} points over)"))
                v = 100 * r["e_5"]
                add(f"{name} e<5% >= 99%", key, v, 99.0, v >= 99,
                    f"{v:.2f}%" + ("" if v >= 99 else f" ({v - 99:+.2f} points short)"))
    return out


# -- error images ----------------------------------------------------------------------

def _image_writer(folder: Path, scene, gbuffer, truth, machine):
    """A callback writing ``errors/<scene>-<method>.png``: the method's AO (left) and its
    "error x 5" on the ground-truth receivers (right: a sparse scatter of the very errors
    that enter ``e_A``; white = no error, black = 0.2 or more, on a blue-grey ground)."""
    folder.mkdir(parents=True, exist_ok=True)
    h, w = gbuffer.inner_shape
    _scatter_figure(folder / f"{scene}-truth.png", None, truth, 1 - truth.values,
                    f"{scene}: ground truth AO at {len(truth.rows)} receivers "
                    f"({truth.rays} rays x 2, noise {100 * truth.noise:.2f}%)", (h, w),
                    machine, cmap="gray", ground="#c9a0a0", label="AO")

    def write(method, run, err):
        err_img = np.clip(1 - 5 * np.abs(run.values - truth.values), 0, 1)
        title = (f"{scene} {w}x{h}, {method.name}: e_A {100 * err['e_A']:.2f}%, "
                 f"e<5% {100 * err['e_5']:.1f}%")
        left = None if run.frame is None else 1 - run.frame
        _scatter_figure(folder / f"{scene}-{method.slug}.png", left, truth, err_img, title,
                        (h, w), machine, cmap="gray", ground="#b8c8dc", label="error x 5")
    return write


def _scatter_figure(path, ao, truth, values, title, shape, machine, *, cmap, ground, label):
    h, w = shape
    panels = 1 if ao is None else 2
    fig, axes = _figure(5.2 * panels, 5.2 * h / w + 0.9, machine, panels)
    # a marker of about one pixel at this figure size, at least a visible dot
    px = 5.2 * 72 / w
    size = max(2.0, (1.6 * px) ** 2)
    if ao is not None:
        axes[0].imshow(ao, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
        axes[0].set_title("AO (full frame)", fontsize=8)
    ax = axes[-1]
    ax.set_facecolor(ground)
    sc = ax.scatter(truth.cols + 0.5, truth.rows + 0.5, c=values, cmap=cmap, vmin=0, vmax=1,
                    s=size, marker="s", linewidths=0)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_title(f"{label} at the ground-truth receivers", fontsize=8)
    fig.colorbar(sc, ax=ax, fraction=0.03, pad=0.02)
    for a in axes:
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(title, fontsize=9)
    fig.savefig(path)


# -- scaling checks ----------------------------------------------------------------------

def _time_fast(gbuffer, method, settings, repeats):
    """Median ms (after one warm-up run) and the stats of a fast-path method."""
    from .fast.combine import ambient_obscurance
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
    from .fast.combine import ambient_obscurance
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
    variants = {"all skips": {}, "no sky skip": dict(skip_sky=False),
                "no reach skip": dict(skip_unreachable=False),
                "no convergence skip": dict(skip_converged=False),
                "no skips": dict(skip_sky=False, skip_unreachable=False, skip_converged=False)}
    cases = [((fo, label), g, base, base.settings(fo, radius).replace(**kw))
             for fo in ("rational", "linear") for label, kw in variants.items()]
    for (fo, label), (ms, st) in _time_interleaved(cases, config.scaling_repeats).items():
        record("skips", "skips", label, size, fo, base, ms, st,
               sky=float(np.mean(~np.isfinite(g.depth[g.inner]))))
    return rows


# -- writing -------------------------------------------------------------------------

def _fmt_ms(ms):
    if ms is None or not math.isfinite(ms):
        return "-"
    return f"{ms:.0f}" if ms >= 100 else f"{ms:.1f}" if ms >= 10 else f"{ms:.2f}"


def _write_csv(path, rows, machine):
    if not rows:
        path.write_text("")
        return
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    cols += ["machine"]
    line = machine_line(machine)
    with open(path, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=cols)
        wr.writeheader()
        for r in rows:
            wr.writerow({**{k: ("" if v is None else v) for k, v in r.items()}, "machine": line})


def _write_outputs(result: BenchResult, out: Path) -> list:
    files = []
    _write_csv(out / "results.csv", result.rows, result.machine)
    _write_csv(out / "truth.csv", result.truths, result.machine)
    files += [out / "results.csv", out / "truth.csv"]
    if result.scaling:
        _write_csv(out / "scaling.csv", result.scaling, result.machine)
        files.append(out / "scaling.csv")
    files += _pareto_plots(result, out)
    files += _scaling_plots(result, out)
    if (out / "errors").is_dir():
        files += sorted((out / "errors").glob("*.png"))
    (out / "results.md").write_text(_markdown(result, out))
    files.append(out / "results.md")
    return files


_COLORS = {"ours": "#d62728", "mipmap": "#1f77b4", "sparse": "#2ca02c", "dense": "#9467bd",
           "ray-traced": "#7f7f7f"}


def _pareto_front(points):
    """Indices of the points no other point beats in both time and error."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _pareto_plots(result, out):
    files = []
    cases = {}
    for r in result.rows:
        cases.setdefault((r["scene"], r["size"], r["falloff"]), []).append(r)
    noise = {(t["scene"], t["size"], t["falloff"]): t["noise"] for t in result.truths}
    for (scene, size, falloff), rs in cases.items():
        fig, (ax,) = _figure(7.5, 5, result.machine)
        pts = [(r["ms"], 100 * r["e_A"]) for r in rs]
        for r, (x, y) in zip(rs, pts):
            ax.scatter([x], [y], color=_COLORS.get(r["family"], "k"), s=18,
                       marker="^" if r["extrapolated"] else "o", zorder=3)
            ax.annotate(r["method"], (x, y), fontsize=5.5, xytext=(3, 2),
                        textcoords="offset points")
        front = _pareto_front(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], color="0.6", lw=0.8,
                zorder=1, label="Pareto front")
        n = noise.get((scene, size, falloff))
        if n is not None:
            ax.axhline(100 * n, color="0.6", ls=":", lw=0.8,
                       label=f"ground-truth noise {100 * n:.2f}%")
        for fam, c in _COLORS.items():
            if any(r["family"] == fam for r in rs):
                ax.scatter([], [], color=c, s=18, label=fam,
                           marker="^" if fam == "ray-traced" else "o")
        ax.set_xscale("log")
        ax.set_xlabel("ms per frame (median; ray-traced: extrapolated, triangles)")
        ax.set_ylabel("e_A (%)")
        ax.set_ylim(bottom=0)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
        ax.set_title(f"{scene} {size}, {falloff} falloff: time against error", fontsize=9)
        path = out / f"pareto-{scene}-{size}-{falloff}.png"
        fig.savefig(path)
        files.append(path)
    return files


def _figure(width, height, machine, panels=1):
    """A figure with ``panels`` axes side by side and the machine named in its footer."""
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine
    fig = Figure(figsize=(width, height), dpi=110,
                 layout=ConstrainedLayoutEngine(rect=(0, 0.04, 1, 0.96)))
    fig.text(0.01, 0.008, machine_line(machine), fontsize=5, color="0.4")
    return fig, fig.subplots(1, panels, squeeze=False)[0]


def _work(r):
    """Samples taken (near + far field), in millions: a noise-free measure of work."""
    return ((r.get("near_samples") or 0) + (r.get("far_samples") or 0)) / 1e6


def _scaling_plots(result, out):
    if not result.scaling:
        return []
    files = []
    by = {}
    for r in result.scaling:
        by.setdefault(r["check"], []).append(r)

    def line_plot(check, title, xlabel, ylabel="ms per frame (median)", fn=None,
                  work=False):
        rs = by.get(check, [])
        if not rs:
            return
        fig, axes = _figure(10 if work else 6.5, 4.2, result.machine, 2 if work else 1)
        series = {}
        for r in rs:
            series.setdefault((r["method"], r["falloff"]), []).append(r)
        panels = [(axes[0], fn or (lambda r: r["ms"]), ylabel)]
        if work:
            panels.append((axes[1], _work, "samples taken, millions (near + far)"))
        for ax, y_of, label in panels:
            for (m, fo), pts in series.items():
                pts.sort(key=lambda r: r["value"])
                fam = "ours" if m.startswith("ours") else m.split()[0]
                ax.plot([r["value"] for r in pts], [y_of(r) for r in pts], marker="o",
                        color=_COLORS.get(fam, "k"), ls="-" if fo == "rational" else "--",
                        label=f"{m}, {fo}")
            ax.set_xscale("log", base=2)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(label)
            ax.set_ylim(bottom=0)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(title, fontsize=9)
        path = out / f"scaling-{check}.png"
        fig.savefig(path)
        files.append(path)

    r0 = result.scaling[0]
    line_plot("radius", f"time against AO radius ({r0['scene']} {r0['size']})",
              "AO radius / the scene's R", work=True)
    line_plot("resolution", f"time per megapixel against resolution ({r0['scene']})",
              "inner megapixels", "ms per inner megapixel", fn=lambda r: r["ms"] / r["value"])
    line_plot("threads", f"time against Numba threads ({r0['scene']} {r0['size']})",
              "threads")
    rs = by.get("skips", [])
    if rs:
        fig, axes = _figure(10, 4.2, result.machine, 2)
        labels = list(dict.fromkeys(r["value"] for r in rs))
        falloffs = list(dict.fromkeys(r["falloff"] for r in rs))
        width = 0.8 / len(falloffs)
        x = np.arange(len(labels))
        for ax, y_of, ylabel in ((axes[0], lambda r: r["ms"], "ms per frame (median)"),
                                 (axes[1], lambda r: (r.get("far_samples") or 0) / 1e6,
                                  "far-field samples, millions")):
            for j, fo in enumerate(falloffs):
                ys = [next(y_of(r) for r in rs if r["value"] == lab and r["falloff"] == fo)
                      for lab in labels]
                ax.bar(x + j * width, ys, width, label=f"{fo} falloff")
            ax.set_xticks(x + width * (len(falloffs) - 1) / 2)
            ax.set_xticklabels(labels, fontsize=6.5, rotation=20)
            ax.set_ylabel(ylabel)
            ax.set_ylim(0, 1.2 * max(ax.get_ylim()[1], 1e-9))
            ax.legend(fontsize=7, ncols=len(falloffs), loc="upper center")
        fig.suptitle(f"what the skips save: {rs[0]['method']}, {rs[0]['scene']} "
                     f"{rs[0]['size']} ({100 * rs[0]['sky']:.0f}% sky)", fontsize=9)
        path = out / "skips.png"
        fig.savefig(path)
        files.append(path)
    return files


def _markdown(result: BenchResult, out: Path) -> str:
    cfg = result.config
    rows = result.rows
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    lines = [
        f"# Accuracy per millisecond ({cfg.mode} run)", "",
        f"Machine: {machine_line(result.machine)}.", "",
        "Errors against the screen-space ray-traced ground truth on a fixed subset of "
        f"{cfg.truth_receivers} inner non-sky receivers per frame (seeded; the mean of two "
        f"seeds of {cfg.truth_rays} rays each; its own noise, half the mean |seed0 - "
        "seed1|, is listed below). `e_A` = mean |A - A_true| (%), `e<5%` = share of "
        "receivers with error below 0.05 (%), ms = median wall time per frame of "
        f"{cfg.repeats} interleaved runs after a warm-up run (inner size plus "
        f"{cfg.guard:g} guard band per side). Ratios are to ours N=16 and mipmap N=16 of the "
        "same run.", "",
        "Every error is measured against a truth with that noise, so an e_A near it is "
        "inflated by up to about the noise. The CSV also has the bias (mean of AO - AO_true "
        "in visibility; negative = too dark), the largest error, and e_A's standard error "
        "over the subset.", "",
        "Ray-traced rows: timed in one process on the subset (and on every fourth receiver "
        "of it, to separate the per-frame mesh/BVH cost), extrapolated to the frame's "
        "receivers and divided by the core count (perfect scaling assumed, favouring the "
        "tracer); their error is measured on the subset against the ground truth, with a "
        "seed of their own.", "",
    ]
    lines += ["## Ground truth", "",
              "| scene | size | falloff | R | sky | receivers | subset | rays x seeds | "
              "noise (e_A) | seconds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in result.truths:
        lines.append(f"| {t['scene']} | {t['size']} | {t['falloff']} | {t['radius']:g} | "
                     f"{100 * t['sky']:.1f}% | {t['receivers']} | {t['subset']} | "
                     f"{t['rays']} x 2 | {100 * t['noise']:.3f}% | {t['seconds']:.1f} |")
    keys = list(dict.fromkeys((r["size"], r["falloff"]) for r in rows))
    for size, falloff in keys:
        sel = {(r["scene"], r["method"]): r for r in rows
               if r["size"] == size and r["falloff"] == falloff}
        here = [s for s in scenes if any(k[0] == s for k in sel)]
        methods = list(dict.fromkeys(r["method"] for r in rows
                                     if r["size"] == size and r["falloff"] == falloff))
        lines += ["", f"## {size}, {falloff} falloff", "",
                  "| method | " + " | ".join(f"{s} e_A | e<5% | ms" for s in here) + " |",
                  "|---|" + "---|---|---|" * len(here)]
        for m in methods:
            cells = []
            for s in here:
                r = sel.get((s, m))
                cells += (["-"] * 3 if r is None else
                          [f"{100 * r['e_A']:.2f}", f"{100 * r['e_5']:.1f}",
                           _fmt_ms(r["ms"]) + ("*" if r["extrapolated"] else "")])
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines += ["", "\\* extrapolated from the subset.", "",
                  f"Time ratios ({size}, {falloff}): ms / ms of ours N=16 and of mipmap N=16 "
                  "in the same run, and their geometric means over the scenes.", "",
                  "| method | " + " | ".join(here) + " | geo. mean x ours16 | "
                  "geo. mean x mipmap16 |", "|---|" + "---|" * (len(here) + 2)]
        for m in methods:
            rs = [sel.get((s, m)) for s in here]
            cells = [("-" if r is None or r["x_ours16"] is None else f"{r['x_ours16']:.2f}")
                     for r in rs]

            def geo(col):
                v = [r[col] for r in rs if r is not None and r[col]]
                return f"{math.exp(np.mean(np.log(v))):.2f}" if v else "-"
            lines.append(f"| {m} | " + " | ".join(cells)
                         + f" | {geo('x_ours16')} | {geo('x_mipmap16')} |")
    lines += ["", "## Targets", ""]
    if result.targets:
        lines += ["| target | passed | cases | misses (by how much) |", "|---|---|---|---|"]
        for target in dict.fromkeys(t["target"] for t in result.targets):
            ts = [t for t in result.targets if t["target"] == target]
            bad = [t for t in ts if not t["passed"]]
            miss = "; ".join(f"{t['scene']} {t['size']} {t['falloff']}: {t['detail']}"
                             for t in bad) or "none"
            lines.append(f"| {target} | {len(ts) - len(bad)}/{len(ts)} | {len(ts)} | {miss} |")
        lines += ["", "All cases:", "", "| target | case | measured | passed |",
                  "|---|---|---|---|"]
        for t in result.targets:
            lines.append(f"| {t['target']} | {t['scene']} {t['size']} {t['falloff']} | "
                         f"{t['detail']} | {'yes' if t['passed'] else '**no**'} |")
    else:
        lines.append("No target could be checked (it needs ours N=16/32 with mipmap N=16, "
                     "dense N=32 or ray-traced 64 rpp in the same run).")
    pareto = sorted(out.glob("pareto-*.png"))
    if pareto:
        lines += ["", "## Time against error", ""]
        lines += [f"![{p.stem}]({p.name})" for p in pareto]
    errs = sorted((out / "errors").glob("*.png")) if (out / "errors").is_dir() else []
    if errs:
        lines += ["", f"## Error images ({cfg.image_scene})", "",
                  "Left: the method's AO over the full frame. Right: \"error x 5\" at the "
                  "ground-truth receivers, a sparse scatter of exactly the errors that enter "
                  "e_A (white = no error, black = 0.2 or more; no second, noisier full-frame "
                  "reference is involved).", ""]
        lines += [f"![{p.stem}](errors/{p.name})" for p in errs]
    if result.scaling:
        lines += ["", "## Scaling", ""]
        sc = result.scaling
        lines += [f"Scene {sc[0]['scene']}, {cfg.scaling_repeats} timed run(s) after a "
                  "warm-up, medians in ms.", ""]
        for check, title in (("radius", "Time against AO radius (R x factor)"),
                             ("resolution", "Time against resolution"),
                             ("threads", "Time against Numba threads")):
            rs = [r for r in sc if r["check"] == check]
            if not rs:
                continue
            values = list(dict.fromkeys(r["value"] for r in rs))
            series = list(dict.fromkeys((r["method"], r["falloff"]) for r in rs))
            if check == "resolution":
                heads = [next(r["size"] for r in rs if r["value"] == v) for v in values]
            else:
                heads = [f"{v:g}" for v in values]

            def table(cell_of, what):
                out_lines = [f"{what}:", "", "| method | falloff "
                             + "".join(f"| {h} " for h in heads) + "|",
                             "|---|---|" + "---|" * len(values)]
                for m, fo in series:
                    cells = []
                    for v in values:
                        r = next((r for r in rs if r["value"] == v and r["method"] == m
                                  and r["falloff"] == fo), None)
                        cells.append("-" if r is None else cell_of(r))
                    out_lines.append(f"| {m} | {fo} | " + " | ".join(cells) + " |")
                return out_lines

            lines += [f"### {title}", ""] + table(lambda r: _fmt_ms(r["ms"]), "ms per frame")
            if check == "resolution":
                lines += [""] + table(lambda r: _fmt_ms(r["ms"] / r["value"]),
                                      "ms per inner megapixel")
            if check == "radius":
                lines += [""] + table(lambda r: f"{_work(r):.3f}",
                                      "samples taken (near + far field, millions): the "
                                      "work, free of timing noise")
            lines += ["", f"![scaling-{check}](scaling-{check}.png)", ""]
        rs = [r for r in sc if r["check"] == "skips"]
        if rs:
            lines += ["### What the skips save", "",
                      f"{rs[0]['method']}, {rs[0]['scene']} {rs[0]['size']} "
                      f"({100 * rs[0]['sky']:.0f}% sky).", "",
                      "| falloff | skips | ms | receivers | far samples | stopped by reach | "
                      "stopped converged | proxy steps built | skipped | LOD levels skipped |",
                      "|---|---|---|---|---|---|---|---|---|---|"]
            for r in rs:
                def c(k):
                    v = r.get(k)
                    return "-" if v is None else f"{v:,}"
                lines.append(f"| {r['falloff']} | {r['value']} | {_fmt_ms(r['ms'])} | "
                             f"{c('receivers')} | {c('far_samples')} | {c('stopped_by_reach')} "
                             f"| {c('stopped_converged')} | {c('proxy_steps_built')} | "
                             f"{c('proxy_steps_skipped')} | {c('lod_levels_skipped')} |")
            lines += ["", "![skips](skips.png)"]
    lines += ["", "Files: `results.csv` (one row per scene, size, falloff and method), "
              "`truth.csv`, `scaling.csv`; every row names the machine."]
    return "\n".join(lines) + "\n"
