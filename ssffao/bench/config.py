"""What a benchmark run depends on: :class:`BenchConfig`, the quick and full presets, and
the command-line style options that build one."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .. import validation as V
from ..evaluation import PROCEDURAL_SCENES, scene_names
from ..falloff import make_falloff
from .methods import BASELINE, FULL_METHODS, QUICK_METHODS, SECOND_BASELINE, select_methods
from .timing import TIMED_RAYS

#: the real scenes of the full benchmark, used when present
FULL_SCENES = PROCEDURAL_SCENES + ("sponza", "sibenik", "conference", "srtm-terrain")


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
        ``~/.cache/ssffao/data``).
    processes : int or None
        Worker processes of the ground-truth tracer (default: all cores).
    run_threads : int or None
        Numba threads of every timed run but the thread check (default: Numba's, all
        cores); the ray tracer's full-frame time is divided by it instead of the core
        count, so both sides get the same cores.
    tracer_timed_rays : int
        Rays the ray tracer's rate is measured on, at least
        (:func:`~ssffao.bench.timing.time_raytrace`: the subset is traced again until then).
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
    run_threads: int | None = None
    tracer_timed_rays: int = TIMED_RAYS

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
        if self.run_threads is not None:
            V.integer(self.run_threads, "run_threads", lo=1)
        V.integer(self.tracer_timed_rays, "tracer_timed_rays", lo=1)

    def replace(self, **changes) -> "BenchConfig":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def quick_config(**overrides) -> BenchConfig:
    """A few minutes on two cores, ground truth included: the procedural scenes at
    320x180, the quick method subset, 2 repeats, rational falloff, 512-ray ground truth
    on 4096 receivers, small scaling checks."""
    return BenchConfig().replace(**overrides)


def full_config(**overrides) -> BenchConfig:
    """The whole benchmark: procedural and real scenes (those found) at 1280x720 and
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
                        truth_rays=None, run_threads=None,
                        tracer_timed_rays=None) -> BenchConfig:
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
    if tracer_timed_rays is not None:
        changes["tracer_timed_rays"] = int(tracer_timed_rays)
    if truth_rays is not None:
        changes["truth_rays"] = int(truth_rays)
    if run_threads is not None:
        changes["run_threads"] = int(run_threads)
    return base.replace(**changes)
