"""Stage 5a: where the far field samples -- the near-field end and the sample-distance
schedule, shared by ours, the mipmap and the sparse baselines.

Coordinates are those of the sweep grid of the receiver's orientation: ``s`` along ``e``
(pixels), bins of level ``l`` covering ``s`` in ``[k B_l, (k+1) B_l)``, ``B_l = B0 2^l``.
A receiver at ``s_P`` marching with sense ``sigma`` (+1 along ``e``, -1 against it):

* the near field runs to the first level-0 bin boundary past ``s_P + sigma r_near``:

      x_0 = B0 ceil((s_P + r_near) / B0)      (sigma = +1)
      x_0 = B0 floor((s_P - r_near) / B0)     (sigma = -1)

  so its dense samples and the far field's bins never overlap or leave a gap;
* from boundary ``x`` at level ``l`` the next bin is ``[x, x + B_l)`` (``sigma = +1``) or
  ``[x - B_l, x)``, at distance ``r = |bin centre - s_P|``; before it is taken the level
  rises (with LOD on) while ``x`` is a boundary of level ``l+1`` (bins never overlap or
  leave gaps) and ``B_{l+1} <= far_spacing * 2 pi r' / N`` (``r'``: the distance of the
  level-``l+1`` bin): bins grow with distance like the sector's width. With LOD off every
  level-0 bin is taken.
"""

from __future__ import annotations

import math

import numpy as np

from ..settings import Settings
from .slices import plane_coords

__all__ = ["near_field_end", "far_ratio", "level_rises", "FarSchedule", "sector_half_width",
           "footprint_edge"]


def near_field_end(s_p, sigma: int, near_radius: float, b0: int):
    """Boundary ``x_0`` where the near field ends and the far field begins."""
    s_p = np.asarray(s_p, float)
    if sigma > 0:
        return b0 * np.ceil((s_p + near_radius) / b0)
    return b0 * np.floor((s_p - near_radius) / b0)


def far_ratio(settings: Settings) -> float:
    """``far_spacing * 2 pi / N``: a bin of ``B`` steps is taken once ``B <= ratio r``."""
    return settings.far_spacing * 2 * math.pi / settings.directions


def level_rises(nxt, ratio: float, x, sigma: int, s_p):
    """The level-rise rule at boundary ``x`` (a boundary of the next level, whose bins
    are ``nxt`` steps): the next level's bin ``[x, x + sigma nxt)`` is no wider than
    ``ratio`` times its centre's distance from ``s_P``. Scalars or arrays."""
    return nxt <= ratio * abs(x + sigma * nxt / 2 - s_p)


def sector_half_width(r, settings: Settings):
    """Half-width ``h`` (lines) of the sector window at screen distance ``r``: the window
    of ``2h + 1`` lines spans about ``sector_scale * 2 pi r / N``;
    ``h = max(0, round((w - 1) / 2))``, rounding half to even (NumPy's and Python's
    ``round``; GLSL ``roundEven``, C ``rint``)."""
    w = settings.sector_scale * 2 * math.pi * np.asarray(r, float) / settings.directions
    return np.maximum(0, np.round((w - 1) / 2)).astype(np.int64)


class FarSchedule:
    """The far-field sample sequence of many receivers (vectorised).

    Iterate with :meth:`step`: each call returns, for every receiver still marching, the
    bin about to be sampled (``level``, bin index ``k``, centre ``s_c``, distance ``r``),
    then advances past it. Callers stop receivers with :meth:`stop`.
    """

    def __init__(self, s_p, sigma: int, settings: Settings, n_levels: int):
        self.s_p = np.asarray(s_p, float)
        self.sigma = sigma
        self.b0 = settings.b0
        self.lod = settings.lod
        self.n_levels = n_levels if settings.lod else 1
        self.ratio = far_ratio(settings)
        self.x = near_field_end(self.s_p, sigma, settings.near_radius, settings.b0)
        self.level = np.zeros(self.s_p.shape, np.int64)
        self.active = np.ones(self.s_p.shape, bool)

    def step(self):
        """``(active, level, k, s_c, r, size)`` of the next bin of every receiver: the bin
        ``[x, x + B)`` has index ``k = x / B`` (``sigma = +1``), the bin ``[x - B, x)``
        ``k = x / B - 1`` (``sigma = -1``); ``x`` is a multiple of ``B``, and the
        ``floor(... + 0.5)`` only guards its rounding."""
        if self.lod:
            while True:
                up = self.active & (self.level + 1 < self.n_levels)
                nxt = self.b0 * 2.0 ** (self.level + 1)
                up &= np.mod(self.x, nxt) == 0
                up &= level_rises(nxt, self.ratio, self.x, self.sigma, self.s_p)
                if not up.any():
                    break
                self.level = np.where(up, self.level + 1, self.level)
        size = self.b0 * 2.0 ** self.level
        if self.sigma > 0:
            k = np.floor(self.x / size + 0.5).astype(np.int64)
        else:
            k = np.floor(self.x / size + 0.5).astype(np.int64) - 1
        s_c = self.x + self.sigma * size / 2
        r = np.abs(s_c - self.s_p)
        out = (self.active.copy(), self.level.copy(), k, s_c, r, size)
        self.x = np.where(self.active, self.x + self.sigma * size, self.x)
        return out

    def stop(self, mask):
        self.active &= ~np.asarray(mask, bool)

    @property
    def done(self) -> bool:
        return not self.active.any()


def footprint_edge(gbuffer, rec, grid, s_p, sigma: int, s_c, size):
    """In-plane view ray through the near edge of each sample's footprint (the first
    sample of the bin ``[s_c - size/2, s_c + size/2]``, half a step inside it, on the
    receiver's line): its direction ``(a, b)`` at unit depth (perspective) or its point
    at unit depth (orthographic: ``a`` is what matters), shape ``(n, 2)``."""
    # the bin's first sample sits half a step inside it; with B0 = 1 the clip is then a
    # no-op and the far field reduces to the dense estimator
    s_near = s_c - sigma * (np.asarray(size, float) / 2 - 0.5)
    e = grid.e
    u = rec.u + (s_near - s_p) * e[0]
    v = rec.v + (s_near - s_p) * e[1]
    alpha = grid.alpha if sigma > 0 else grid.alpha + math.pi
    a, b = plane_coords(gbuffer.camera, alpha, u, v, np.ones_like(u))
    return np.stack([a, b], axis=-1)
