"""Stage 4: proxy generation -- per-bin maxima along parallel sweep lines, running sums
across lines, multi-view end points, LOD levels.

Sweep grid
----------
For orientation ``alpha`` (``e = (cos a, sin a)``, ``e_perp = (-sin a, cos a)``) the screen
point of line ``l`` and step ``m`` is

    X(l, m) = (m + 1/2) e + (l + 1/2) e_perp          (pixels)

Lines are one pixel apart and cover the whole guard-banded buffer; for ``alpha = 0`` they
run through the pixel centres of each row. Every line uses the same step numbering, so
bin ``k`` of level ``l`` (steps ``m`` in ``[k B_l, (k+1) B_l)``, ``B_l = B0 2^l``) lies at
the same distance along ``e`` on every line: bins line up across lines and across levels
(a level-``l`` bin is exactly two level-``l-1`` bins).

Per-bin values
--------------
The sheet is sampled at every step (:func:`ssffao.geometry.sample_sheet`) and carried into
the line's plane, ``(a, b) = (d rho(s), d kappa)`` with the line's constant ``kappa`` and
``rho(s) = rho_0 + s |T|`` (:func:`~ssffao.reference.slices.line_ray`; the same as
:func:`~ssffao.reference.slices.plane_coords` to rounding, and the form a port should
use: one multiply per sample). Within one line "highest" is "smallest ``b``" (= smallest
depth), exactly.

* **One view**: the bin stores the highest sample's *position* ``(a, b)`` -- not just its
  height placed on the bin centre's ray, which would sit in front of tilted surfaces.
* **Two views**: the bin stores the support values of the two projections tilted by
  ``+-beta`` from the up direction ``-b``,

      m_+- = max_samples ( +-a sin(beta) - b cos(beta) ),

  and the end point ``S`` is where the two support lines meet:

      S_a = (m_+ - m_-) / (2 sin beta),   S_b = -(m_+ + m_-) / (2 cos beta).

  Both support lines lie on or above every sample of the bin, so ``S`` is at least as high
  as the highest sample.
* **LOD**: a level-``l+1`` bin takes the higher of its two children (one view) or the
  larger support values (two views).

Running sums
------------
``Sigma[i, k] = sum_{i' < i} S[i', k]`` over lines (float64; a bin without data adds 0)
and ``C[i, k]`` counts the lines with data. The sector average over lines ``[i0, i1)`` is
``(Sigma[i1] - Sigma[i0]) / (i1 - i0)`` in O(1). The window is centred on the receiver's
line and shrinks (binary search on its half-width) until every line in it has data, so
an occluder next to sky or the buffer's edge is not smeared over the whole sector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..constants import GRID_EPS
from ..geometry import sample_sheet
from ..gbuffer import GBuffer
from ..settings import Settings
from .slices import line_ray, t_axis

__all__ = ["SweepGrid", "ProxyLevel", "Proxy", "sweep_grid", "line_samples", "proxy_bins",
           "proxy_lod", "running_sums", "sector_average", "build_proxy", "n_levels"]


@dataclass(frozen=True)
class SweepGrid:
    """Sweep lines of one orientation: lines ``line0 .. line0 + n_lines - 1``, steps
    ``m0 .. m0 + n_steps - 1``."""

    alpha: float
    line0: int
    n_lines: int
    m0: int
    n_steps: int

    @property
    def e(self):
        return np.array([math.cos(self.alpha), math.sin(self.alpha)])

    @property
    def e_perp(self):
        return np.array([-math.sin(self.alpha), math.cos(self.alpha)])

    def screen(self, line, m):
        """Screen points ``(u, v)`` of lines ``line`` and steps ``m`` (broadcast)."""
        s = np.asarray(m, float) + 0.5
        i = np.asarray(line, float) + 0.5
        e, p = self.e, self.e_perp
        return s * e[0] + i * p[0], s * e[1] + i * p[1]

    def coords(self, u, v):
        """Along / across coordinates ``(s, i)`` of screen points: ``X = s e + i e_perp``."""
        e, p = self.e, self.e_perp
        return u * e[0] + v * e[1], u * p[0] + v * p[1]


def sweep_grid(shape, alpha: float) -> SweepGrid:
    """Sweep lines of orientation ``alpha`` covering an ``(H, W)`` buffer."""
    h, w = shape
    g = SweepGrid(alpha, 0, 0, 0, 0)
    corners_u = np.array([0.0, w, 0.0, w])
    corners_v = np.array([0.0, 0.0, h, h])
    s, i = g.coords(corners_u, corners_v)
    line0 = int(math.floor(i.min() + GRID_EPS))
    line1 = int(math.floor(i.max() - GRID_EPS))
    m0 = int(math.floor(s.min() + GRID_EPS))
    m1 = int(math.floor(s.max() - GRID_EPS))
    return SweepGrid(alpha, line0, line1 - line0 + 1, m0, m1 - m0 + 1)


def n_levels(shape, b0: int) -> int:
    """Number of LOD levels: up to the first whose bins are as long as the longest line."""
    h, w = shape
    longest = math.hypot(h, w) + 2
    return max(1, int(math.ceil(math.log2(max(longest / b0, 1.0)))) + 1)


def line_samples(gbuffer: GBuffer, grid: SweepGrid):
    """Sheet samples of every step of every line, in each line's plane.

    Returns ``a, b`` of shape ``(n_lines, n_steps)`` and ``valid`` (False for sky and
    off-buffer steps).
    """
    cam = gbuffer.camera
    lines = grid.line0 + np.arange(grid.n_lines)[:, None]
    steps = grid.m0 + np.arange(grid.n_steps)[None, :]
    u, v = grid.screen(lines, steps)
    d = sample_sheet(gbuffer.depth, cam, u, v)
    valid = np.isfinite(d)
    d = np.where(valid, d, 1.0)
    # along a line: kappa constant, rho(s) = rho_0 + s |T| (slices.line_ray)
    rho0, kappa = line_ray(cam, grid.alpha, lines + 0.5)
    rho = rho0 + (steps + 0.5) * t_axis(cam, grid.alpha)[2]
    if cam.is_perspective:
        return d * rho, d * kappa, valid
    return np.broadcast_to(rho, d.shape).astype(float), d, valid


@dataclass
class ProxyLevel:
    """One LOD level: bins ``k0 .. k0 + n_bins - 1`` of ``size`` steps on every line.

    ``points (n_lines, n_bins, 2)``: end point ``(a, b)`` per line and bin;
    ``valid (n_lines, n_bins)``; ``support (n_lines, n_bins, 2)`` (two views only);
    ``sums (n_lines + 1, n_bins, 2)`` and ``counts (n_lines + 1, n_bins)``: running sums.
    """

    level: int
    size: int
    k0: int
    points: np.ndarray
    valid: np.ndarray
    support: np.ndarray | None = None
    sums: np.ndarray | None = field(default=None, repr=False)
    counts: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_bins(self):
        return self.points.shape[1]


def _support_point(support, tilt):
    sin_beta, cos_beta = math.sin(tilt), math.cos(tilt)
    m_plus, m_minus = support[..., 0], support[..., 1]
    return np.stack([(m_plus - m_minus) / (2 * sin_beta), -(m_plus + m_minus) / (2 * cos_beta)],
                    axis=-1)


def proxy_bins(a, b, valid, grid: SweepGrid, b0: int, views: int = 1,
               tilt_deg: float = 15.0) -> ProxyLevel:
    """Level 0: every ``b0`` steps the highest sample (one view) or the two support values
    (two views) of each line.

    Bin ``k`` holds steps ``[k b0, (k + 1) b0)``; the first is ``k0 = m0 // b0``, a floor
    division (``m0`` is negative for most orientations: C's, GLSL's or HLSL's ``/``
    truncates toward zero and would shift every bin of such a grid)."""
    n_lines, n_steps = a.shape
    k0 = grid.m0 // b0
    k1 = (grid.m0 + n_steps - 1) // b0
    n_bins = k1 - k0 + 1
    pad_front = grid.m0 - k0 * b0
    total = n_bins * b0
    def padded(x, fill):
        out = np.full((n_lines, total), fill, dtype=x.dtype)
        out[:, pad_front:pad_front + n_steps] = x
        return out.reshape(n_lines, n_bins, b0)
    a_, b_, v_ = padded(a, 0.0), padded(b, np.inf), padded(valid, False)
    any_valid = v_.any(axis=2)
    if views == 1:
        key = np.where(v_, b_, np.inf)
        arg = np.argmin(key, axis=2)
        high_a = np.take_along_axis(a_, arg[..., None], axis=2)[..., 0]
        high_b = np.take_along_axis(b_, arg[..., None], axis=2)[..., 0]
        points = np.stack([high_a, high_b], axis=-1)
        points[~any_valid] = 0.0
        return ProxyLevel(0, b0, k0, points, any_valid)
    tilt = math.radians(tilt_deg)
    sin_beta, cos_beta = math.sin(tilt), math.cos(tilt)
    m_plus = np.where(v_, a_ * sin_beta - b_ * cos_beta, -np.inf)
    m_minus = np.where(v_, -a_ * sin_beta - b_ * cos_beta, -np.inf)
    support = np.stack([m_plus.max(axis=2), m_minus.max(axis=2)], axis=-1)
    support[~any_valid] = 0.0
    points = _support_point(support, tilt)
    return ProxyLevel(0, b0, k0, points, any_valid, support)


def proxy_lod(fine: ProxyLevel, views: int = 1, tilt_deg: float = 15.0) -> ProxyLevel:
    """The next coarser level: bin ``K`` is the maximum of fine bins ``2K`` and ``2K+1``."""
    k0 = fine.k0 // 2
    k1 = (fine.k0 + fine.n_bins - 1) // 2
    n_bins_coarse = k1 - k0 + 1
    n_lines = fine.points.shape[0]
    off = fine.k0 - 2 * k0  # 0 or 1: index of the first fine bin within the first pair
    def pairs(x, fill):
        out = np.full((n_lines, 2 * n_bins_coarse) + x.shape[2:], fill, dtype=x.dtype)
        out[:, off:off + fine.n_bins] = x
        return out.reshape((n_lines, n_bins_coarse, 2) + x.shape[2:])
    valid_pairs = pairs(fine.valid, False)
    valid = valid_pairs.any(axis=2)
    if views == 1:
        point_pairs = pairs(fine.points, 0.0)
        key = np.where(valid_pairs, point_pairs[..., 1], np.inf)
        pick = np.argmin(key, axis=2)
        points = np.take_along_axis(point_pairs, pick[..., None, None], axis=2)[:, :, 0]
        points[~valid] = 0.0
        return ProxyLevel(fine.level + 1, fine.size * 2, k0, points, valid)
    support_pairs = pairs(fine.support, -np.inf)
    support_pairs = np.where(valid_pairs[..., None], support_pairs, -np.inf)
    support = support_pairs.max(axis=2)
    support[~valid] = 0.0
    points = _support_point(support, math.radians(tilt_deg))
    return ProxyLevel(fine.level + 1, fine.size * 2, k0, points, valid, support)


def running_sums(level: ProxyLevel) -> ProxyLevel:
    """Attach the running sums across lines (float64) to ``level`` and return it."""
    pts = np.where(level.valid[..., None], level.points, 0.0).astype(np.float64)
    n_lines, n_bins = level.valid.shape
    level.sums = np.zeros((n_lines + 1, n_bins, 2))
    level.sums[1:] = np.cumsum(pts, axis=0)
    level.counts = np.zeros((n_lines + 1, n_bins), np.int64)
    level.counts[1:] = np.cumsum(level.valid, axis=0)
    return level


def sector_average(level: ProxyLevel, line, bin_, half_width):
    """Average end point over lines ``[line - h, line + h]`` at bin index ``bin_`` (array
    indices), shrinking ``h`` until every line in the window has data.

    Returns ``points (n, 2)`` and ``ok (n,)`` (False where even the receiver's own line has
    no data, or the bin is outside the level)."""
    line = np.asarray(line, np.int64)
    bin_ = np.asarray(bin_, np.int64)
    n_lines = level.valid.shape[0]
    inside = (bin_ >= 0) & (bin_ < level.n_bins) & (line >= 0) & (line < n_lines)
    bins = np.where(inside, bin_, 0)
    lines = np.where(inside, line, 0)

    def full(h):
        lo, hi = lines - h, lines + h + 1
        ok = inside & (h >= 0) & (lo >= 0) & (hi <= n_lines)
        lo_c, hi_c = np.clip(lo, 0, n_lines), np.clip(hi, 0, n_lines)
        count = level.counts[hi_c, bins] - level.counts[lo_c, bins]
        return ok & (count == 2 * h + 1)

    lo = np.full(line.shape, -1, np.int64)
    hi = np.asarray(half_width, np.int64).copy()
    while np.any(lo < hi):
        mid = (lo + hi + 1) // 2
        fits = full(mid) & (lo < hi)
        lo = np.where(fits, mid, lo)
        hi = np.where(~fits & (lo < hi), mid - 1, hi)
    ok = lo >= 0
    h = np.maximum(lo, 0)
    top, bot = np.clip(lines + h + 1, 0, n_lines), np.clip(lines - h, 0, n_lines)
    pts = (level.sums[top, bins] - level.sums[bot, bins]) / (2 * h + 1)[:, None]
    return pts, ok


@dataclass
class Proxy:
    """The proxy of one orientation: its sweep grid and LOD levels (with running sums)."""

    grid: SweepGrid
    levels: list


def build_proxy(gbuffer: GBuffer, settings: Settings, alpha: float) -> Proxy:
    """Every stage of the proxy for one orientation: samples, level-0 bins, LOD levels
    (all of them if ``settings.lod``, else level 0 only), running sums."""
    grid = sweep_grid(gbuffer.shape, alpha)
    a, b, valid = line_samples(gbuffer, grid)
    level = proxy_bins(a, b, valid, grid, settings.b0, settings.views, settings.view_tilt_deg)
    levels = [running_sums(level)]
    if settings.lod:
        for _ in range(1, n_levels(gbuffer.shape, settings.b0)):
            level = proxy_lod(level, settings.views, settings.view_tilt_deg)
            levels.append(running_sums(level))
    return Proxy(grid, levels)
