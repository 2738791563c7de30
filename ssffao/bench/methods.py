"""The named method configurations of the benchmark: the grid and how to pick from it."""

from __future__ import annotations

from dataclasses import dataclass

from ..settings import Settings

#: the method every time ratio is taken against, and the second one
BASELINE = "ours N=16"
SECOND_BASELINE = "mipmap N=16"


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


def _ours(n, b0=Settings.b0, views=1, lod=True):
    parts = [f"ours N={n}"]
    if b0 != Settings.b0:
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
    ours = [_ours(n, b0, views, lod) for n in (8, 16, 32) for b0 in (5, 10, 20)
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
