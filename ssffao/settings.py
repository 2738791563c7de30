"""The one validated settings object of ssffao."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field

from . import validation as V
from .falloff import RATIONAL, Falloff, make_falloff

__all__ = ["Settings", "METHODS"]

METHODS = ("ssffao", "mipmap", "sparse", "dense")


@dataclass(frozen=True)
class Settings:
    """Settings of every AO method (invalid values raise ``ValueError``/``TypeError``
    naming the field).

    Parameters
    ----------
    directions : int
        N, the number of screen half-directions over the full circle (even; each sweep
        orientation serves both ways along its lines, so N = 16 is the paper's
        "K = 8 x 2").
    b0 : int
        Proxy bin length in pixel steps at LOD 0 (the paper's B0). The default is 5, half
        the paper's 10: the coarser levels hold the same maxima either way (a level-1 bin
        of 10 steps is the paper's level-0 bin), but the far field's first bins, the near
        field's end and the split at depth jumps (which descends to level 0) are twice as
        fine. Measured in docs/benchmarks.md ("The defaults of 2026-12-25").
    views : {1, 2}
        Proxy projections per bin: 1 = highest point, 2 = two support lines tilted by
        ``view_tilt_deg`` whose intersection is the end point S_n.
    view_tilt_deg : float
        Tilt of the two multi-view projections (degrees, 0 < beta < 60).
    lod : bool
        Use coarser proxy levels (bins of ``b0 * 2**l`` steps) farther from the receiver.
    far_spacing : float
        Far-field sample spacing relative to the sector width ``2 pi r / N`` at screen
        distance ``r``: a bin of level ``l`` is sampled once its length is at most
        ``far_spacing * 2 pi r / N``. The default 0.8 takes each coarser level a little
        later than the sector's width allows (1); measured with ``b0`` in
        docs/benchmarks.md ("The defaults of 2026-12-25").
    sector_scale : float
        Sector window across lines relative to ``2 pi r / N``; 0 uses the receiver's line
        alone (no sector averaging). The default is 0.125, an eighth of the sector's
        width, chosen from the measurements in docs/accuracy.md ("The sector window's
        width").
    lod_split : float
        With LOD, a coarse far-field bin is sampled as its two halves (and each half in
        turn, down to level 0) where the halves' sector-averaged depths differ by more
        than this factor: a bin must not span a large depth jump, such as a column in
        front of a distant wall, which its highest point would otherwise turn into one
        block. 0 never splits. The default 1.2 was measured on the benchmark scenes
        (docs/accuracy.md, "The over-occlusion behind columns").
    near_radius : float
        Dense near-field radius in pixels; the far field starts at the first bin boundary
        past it.
    near_step : float
        Step of the dense march (near field and dense method) beyond ``near_radius``,
        pixels.
    near_exact : bool
        Within ``near_radius``, sample the dense march exactly where the receiver's screen
        line crosses the sheet's triangle edges (the sheet is traced exactly); otherwise
        step uniformly by ``near_step`` there too.
    far_only : bool
        Drop the near-field contribution (the paper's timings are for the far field).
    falloff : str or callable or Falloff
        A name from :data:`ssffao.falloff.FALLOFF_NAMES` or a user function of distance.
    radius : float or None
        The falloff radius R, in view-space units. None (default): chosen per G-buffer
        by :func:`ssffao.api.default_radius` when the AO is computed (the radius stored
        with the G-buffer, else a quarter of its median finite depth); the stage
        functions need a number.
    quadrature : int
        Nodes (a power of 2) of the composite midpoint rule per piece of a raised horizon
        interval, for the falloff integral (pieces narrower than 0.05 rad take one node);
        not used by the rational falloff in closed form.
    piece_integral : {"closed_form", "midpoint"}
        How a wide piece of a raised interval is integrated: for the rational falloff,
        exactly in closed form (default; one ``atan2`` and one ``log1p`` a piece), or by
        the midpoint rule with ``quadrature`` nodes (every other falloff always uses the
        midpoint rule). The two differ by the midpoint rule's error; docs/performance.md
        gives that difference and the time of each.
    falloff_distance : {"segment", "endpoint"}
        Distance at which a raised horizon interval evaluates the falloff: exact
        distance along each ray to the segment between the previous and the new sample,
        clipped to the new sample's footprint (default), or the distance to the new sample
        (the cruder estimator of earlier work, kept for comparison).
    guard : (int, int) or None
        Override of the G-buffer's guard band ``(gx, gy)``.
    skip_sky, skip_unreachable, skip_converged : bool
        Work skips of the fast path: proxy steps over sky (sky pixels are never
        receivers); with a finite-support falloff, far-field samples, LOD levels and
        proxy steps beyond the support (the march's end is computed once per receiver
        and direction, not tested per sample). None changes the result (to rounding).
        ``skip_converged`` is accepted and has no effect (a convergence bound cost more
        than it saved; docs/performance.md); it stays so that saved settings load.
    """

    directions: int = 16
    b0: int = 5
    views: int = 1
    view_tilt_deg: float = 15.0
    lod: bool = True
    far_spacing: float = 0.8
    sector_scale: float = 0.125
    lod_split: float = 1.2
    near_radius: float = 16.0
    near_step: float = 1.0
    near_exact: bool = True
    far_only: bool = False
    falloff: object = "rational"
    radius: float | None = None
    quadrature: int = 4
    piece_integral: str = "closed_form"
    falloff_distance: str = "segment"
    guard: tuple | None = None
    skip_sky: bool = True
    skip_unreachable: bool = True
    skip_converged: bool = True
    _falloff: Falloff = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        s = object.__setattr__
        d = V.integer(self.directions, "directions", lo=4, hi=1024)
        if d % 2:
            raise ValueError(f"directions must be even (each orientation serves both ways), "
                             f"got {d}")
        s(self, "directions", d)
        s(self, "b0", V.integer(self.b0, "b0", lo=1, hi=512))
        s(self, "views", V.integer(self.views, "views", lo=1, hi=2))
        s(self, "view_tilt_deg", V.positive(self.view_tilt_deg, "view_tilt_deg", hi=60.0,
                                            hi_open=True))
        s(self, "far_spacing", V.positive(self.far_spacing, "far_spacing", hi=64.0))
        s(self, "sector_scale", V.real(self.sector_scale, "sector_scale", lo=0.0, hi=64.0))
        s(self, "lod_split", V.real(self.lod_split, "lod_split", lo=0.0, hi=1e6))
        s(self, "near_radius", V.real(self.near_radius, "near_radius", lo=0.0, hi=1e6))
        s(self, "near_step", V.positive(self.near_step, "near_step", hi=64.0))
        if self.radius is not None:
            s(self, "radius", V.positive(self.radius, "radius", hi=1e300))
        q = V.integer(self.quadrature, "quadrature", lo=1, hi=64)
        if q & (q - 1):
            raise ValueError(f"quadrature must be a power of 2 (1, 2, 4, ...), got {q}")
        s(self, "quadrature", q)
        V.choice(self.falloff_distance, "falloff_distance", ("segment", "endpoint"))
        V.choice(self.piece_integral, "piece_integral", ("midpoint", "closed_form"))
        for name in ("lod", "far_only", "near_exact", "skip_sky", "skip_unreachable",
                     "skip_converged"):
            s(self, name, V.boolean(getattr(self, name), name))
        if self.guard is not None:
            g = tuple(self.guard)
            if len(g) != 2:
                raise ValueError(f"guard must be (gx, gy), got {self.guard!r}")
            s(self, "guard", (V.integer(g[0], "guard gx", lo=0, hi=1 << 20),
                              V.integer(g[1], "guard gy", lo=0, hi=1 << 20)))
        if isinstance(self.falloff, Falloff):
            # a Falloff object carries its radius: it fills radius=None, and a radius given
            # beside it (or by replace(radius=...)) rebuilds it at that radius, so that
            # radius, digest and the falloff used always agree
            f = self.falloff
            if self.radius is None:
                s(self, "radius", f.radius)
            elif self.radius != f.radius:
                s(self, "falloff", f.with_radius(self.radius))
        if self.radius is None and not isinstance(self.falloff, Falloff):
            make_falloff(self.falloff, 1.0)  # the name or function is checked now
        else:
            s(self, "_falloff", make_falloff(self.falloff, self.radius))

    @property
    def falloff_fn(self) -> Falloff:
        """The :class:`~ssffao.falloff.Falloff` for ``falloff`` and ``radius``."""
        if self._falloff is None:
            raise ValueError("Settings.radius is None (automatic): it is chosen per G-buffer "
                             "when the AO is computed (ssffao.compute_ao, "
                             "ssffao.api.default_radius); give radius= to call a stage "
                             "directly")
        return self._falloff

    @property
    def closed_form(self) -> bool:
        """Whether wide pieces are integrated in closed form: ``piece_integral`` asks for
        it and the falloff has one (the rational falloff)."""
        f = self.falloff
        rational = (f == "rational" if isinstance(f, str)
                    else isinstance(f, Falloff) and f.code == RATIONAL)
        return self.piece_integral == "closed_form" and rational

    @property
    def orientations(self) -> int:
        """Sweep orientations K = N / 2."""
        return self.directions // 2

    def replace(self, **changes) -> "Settings":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        f = self.falloff
        out["falloff"] = f if isinstance(f, str) else self.falloff_fn.name
        if out["guard"] is not None:
            out["guard"] = list(out["guard"])
        return out

    def digest(self, method: str = "ssffao", impl: str = "fast") -> str:
        """A short stable hash of these settings (and method) for manifests and caches."""
        d = self.to_dict()
        d["method"], d["impl"] = method, impl
        if not isinstance(self.falloff, str) and self.falloff_fn._func is not None:
            d["falloff_table"] = self.falloff_fn.table_digest()
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
