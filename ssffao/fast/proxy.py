"""Stage 4 in Numba: proxy generation, one ``prange`` iteration per sweep line (bins,
LOD levels) and per bin column (running sums).

Mirrors :mod:`ssffao.reference.proxy` (same names, same :class:`Proxy` and
:class:`ProxyLevel` containers; the math is documented there). Level 0 is built in one
pass over each line without storing the line's samples.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT, PARALLEL
from ..gbuffer import GBuffer
from ..reference.proxy import (Proxy, ProxyLevel, SweepGrid, n_levels,  # noqa: F401
                               sweep_grid)
from ..settings import Settings
from .sheet import sample_sheet, sheet_param
from .slices import camera_args, rho_kappa, ray_xy, t_hat

__all__ = ["SweepGrid", "ProxyLevel", "Proxy", "sweep_grid", "n_levels", "line_samples",
           "proxy_bins", "proxy_lod", "running_sums", "sector_average", "build_proxy",
           "PackedProxy", "pack_proxy", "bound_table", "window_box"]

_PAR = PARALLEL


@numba.njit(**_PAR)
def _line_samples(q, persp, fx, fy, sx, sy, cx, cy, alpha, line0, m0, a, b, valid):
    nl, ns = a.shape
    ca, sa_ = math.cos(alpha), math.sin(alpha)
    thx, thy, _ = t_hat(persp, fx, fy, sx, sy, alpha)
    for i in numba.prange(nl):
        li = line0 + i + 0.5
        for k in range(ns):
            s = m0 + k + 0.5
            u = s * ca - li * sa_
            v = s * sa_ + li * ca
            d = sample_sheet(q, persp, u, v)
            if d < math.inf:
                rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v)
                rho, kappa = rho_kappa(persp, rx, ry, thx, thy)
                if persp:
                    a[i, k], b[i, k] = d * rho, d * kappa
                else:
                    a[i, k], b[i, k] = rho, d
                valid[i, k] = True
            else:
                valid[i, k] = False
                a[i, k], b[i, k] = 0.0, 1.0


def line_samples(gbuffer: GBuffer, grid: SweepGrid):
    """Same as :func:`ssffao.reference.proxy.line_samples`."""
    a = np.empty((grid.n_lines, grid.n_steps))
    b = np.empty_like(a)
    valid = np.empty(a.shape, bool)
    cam = camera_args(gbuffer.camera)
    _line_samples(sheet_param(gbuffer.depth, cam[0]), *cam, grid.alpha, grid.line0, grid.m0,
                  a, b, valid)
    return a, b, valid


@numba.njit(inline="always", **JIT)
def _support_end_point(points, valid, support, i, k, sb, cb):
    """Two views: the end point of bin ``(i, k)``, where its support lines
    ``a sin(beta) - b cos(beta) = m+`` and ``-a sin(beta) - b cos(beta) = m-`` meet; an
    empty bin's support is zeroed."""
    if valid[i, k]:
        mp, mm = support[i, k, 0], support[i, k, 1]
        points[i, k, 0] = (mp - mm) / (2 * sb)
        points[i, k, 1] = -(mp + mm) / (2 * cb)
    else:
        support[i, k, 0] = 0.0
        support[i, k, 1] = 0.0


@numba.njit(**_PAR)
def _bins_level0(q, persp, fx, fy, sx, sy, cx, cy, alpha, line0, m0, n_steps, b0, k0, views,
                 tilt, m_lo, m_hi, points, valid, support):
    nl, nb = valid.shape
    ca, sa_ = math.cos(alpha), math.sin(alpha)
    thx, thy, _ = t_hat(persp, fx, fy, sx, sy, alpha)
    sb, cb = math.sin(tilt), math.cos(tilt)
    for i in numba.prange(nl):
        li = line0 + i + 0.5
        for kb in range(nb):
            valid[i, kb] = False
            points[i, kb, 0] = 0.0
            points[i, kb, 1] = 0.0
            support[i, kb, 0] = -math.inf
            support[i, kb, 1] = -math.inf
        lo = max(m0, m_lo[i])
        hi = min(m0 + n_steps, m_hi[i])
        for m in range(lo, hi):
            s = m + 0.5
            u = s * ca - li * sa_
            v = s * sa_ + li * ca
            d = sample_sheet(q, persp, u, v)
            if not (d < math.inf):
                continue
            rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u, v)
            rho, kappa = rho_kappa(persp, rx, ry, thx, thy)
            if persp:
                pa, pb = d * rho, d * kappa
            else:
                pa, pb = rho, d
            kb = m // b0 - k0
            if views == 1:
                if (not valid[i, kb]) or pb < points[i, kb, 1]:
                    points[i, kb, 0] = pa
                    points[i, kb, 1] = pb
            else:
                pp = pa * sb - pb * cb
                pm = -pa * sb - pb * cb
                if pp > support[i, kb, 0]:
                    support[i, kb, 0] = pp
                if pm > support[i, kb, 1]:
                    support[i, kb, 1] = pm
            valid[i, kb] = True
        if views == 2:
            for kb in range(nb):
                _support_end_point(points, valid, support, i, kb, sb, cb)


def proxy_bins(gbuffer: GBuffer, grid: SweepGrid, b0: int, views: int = 1,
               tilt_deg: float = 15.0, m_range=None) -> ProxyLevel:
    """Level 0 of one orientation (the reference's :func:`proxy_bins` of
    :func:`line_samples`). ``m_range = (m_lo, m_hi)`` per line restricts the steps built
    (unreachable segments are skipped)."""
    k0 = grid.m0 // b0
    nb = (grid.m0 + grid.n_steps - 1) // b0 - k0 + 1
    points = np.empty((grid.n_lines, nb, 2))
    valid = np.empty((grid.n_lines, nb), bool)
    support = np.empty((grid.n_lines, nb, 2))
    if m_range is None:
        m_lo = np.full(grid.n_lines, grid.m0, np.int64)
        m_hi = np.full(grid.n_lines, grid.m0 + grid.n_steps, np.int64)
    else:
        m_lo, m_hi = (np.ascontiguousarray(x, np.int64) for x in m_range)
    cam = camera_args(gbuffer.camera)
    _bins_level0(sheet_param(gbuffer.depth, cam[0]), *cam, grid.alpha, grid.line0, grid.m0,
                 grid.n_steps, b0, k0, views, math.radians(tilt_deg), m_lo, m_hi, points,
                 valid, support)
    return ProxyLevel(0, b0, k0, points, valid, support if views == 2 else None)


@numba.njit(**_PAR)
def _lod(fine_points, fine_valid, fine_support, off, views, tilt, points, valid, support):
    nl, nb = valid.shape
    nf = fine_valid.shape[1]
    sb, cb = math.sin(tilt), math.cos(tilt)
    for i in numba.prange(nl):
        for k in range(nb):
            valid[i, k] = False
            points[i, k, 0] = 0.0
            points[i, k, 1] = 0.0
            support[i, k, 0] = -math.inf
            support[i, k, 1] = -math.inf
            for c in range(2):
                f = 2 * k + c - off
                if f < 0 or f >= nf or not fine_valid[i, f]:
                    continue
                if views == 1:
                    if (not valid[i, k]) or fine_points[i, f, 1] < points[i, k, 1]:
                        points[i, k, 0] = fine_points[i, f, 0]
                        points[i, k, 1] = fine_points[i, f, 1]
                else:
                    support[i, k, 0] = max(support[i, k, 0], fine_support[i, f, 0])
                    support[i, k, 1] = max(support[i, k, 1], fine_support[i, f, 1])
                valid[i, k] = True
            if views == 2:
                _support_end_point(points, valid, support, i, k, sb, cb)


def proxy_lod(fine: ProxyLevel, views: int = 1, tilt_deg: float = 15.0) -> ProxyLevel:
    """Same as :func:`ssffao.reference.proxy.proxy_lod`."""
    k0 = fine.k0 // 2
    nb = (fine.k0 + fine.n_bins - 1) // 2 - k0 + 1
    nl = fine.points.shape[0]
    off = fine.k0 - 2 * k0
    points = np.empty((nl, nb, 2))
    valid = np.empty((nl, nb), bool)
    support = np.empty((nl, nb, 2))
    fs = fine.support if fine.support is not None else np.zeros((nl, fine.n_bins, 2))
    _lod(fine.points, fine.valid, fs, off, views, math.radians(tilt_deg), points, valid,
         support)
    return ProxyLevel(fine.level + 1, fine.size * 2, k0, points, valid,
                      support if views == 2 else None)


@numba.njit(**_PAR)
def _running_sums(points, valid, sums, counts):
    nl, nb = valid.shape
    for k in numba.prange(nb):
        sa = 0.0
        sb = 0.0
        cnt = 0
        sums[0, k, 0] = 0.0
        sums[0, k, 1] = 0.0
        counts[0, k] = 0
        for i in range(nl):
            if valid[i, k]:
                sa += points[i, k, 0]
                sb += points[i, k, 1]
                cnt += 1
            sums[i + 1, k, 0] = sa
            sums[i + 1, k, 1] = sb
            counts[i + 1, k] = cnt


def running_sums(level: ProxyLevel) -> ProxyLevel:
    """Same as :func:`ssffao.reference.proxy.running_sums` (float64 sums)."""
    nl, nb = level.valid.shape
    level.sums = np.empty((nl + 1, nb, 2))
    level.counts = np.empty((nl + 1, nb), np.int64)
    _running_sums(level.points, level.valid, level.sums, level.counts)
    return level


def build_proxy(gbuffer: GBuffer, settings: Settings, alpha: float, *, max_level=None,
                m_range=None) -> Proxy:
    """Same as :func:`ssffao.reference.proxy.build_proxy`; ``max_level`` caps the LOD
    levels and ``m_range`` the steps per line (skips of unreachable work)."""
    grid = sweep_grid(gbuffer.shape, alpha)
    level = proxy_bins(gbuffer, grid, settings.b0, settings.views, settings.view_tilt_deg,
                       m_range)
    levels = [running_sums(level)]
    if settings.lod:
        top = n_levels(gbuffer.shape, settings.b0)
        if max_level is not None:
            top = min(top, max_level + 1)
        for _ in range(1, top):
            level = proxy_lod(level, settings.views, settings.view_tilt_deg)
            levels.append(running_sums(level))
    return Proxy(grid, levels)


class PackedProxy:
    """The proxy's running sums flattened for the sampling kernel: entry
    ``off[l] + line * nb[l] + bin`` of ``sums`` (``(total, 2)``) and ``counts``."""

    def __init__(self, proxy: Proxy):
        self.grid = proxy.grid
        nl1 = proxy.grid.n_lines + 1
        self.nb = np.array([lv.n_bins for lv in proxy.levels], np.int64)
        self.k0 = np.array([lv.k0 for lv in proxy.levels], np.int64)
        self.off = np.concatenate([[0], np.cumsum(self.nb * nl1)[:-1]]).astype(np.int64)
        self.sums = np.ascontiguousarray(
            np.concatenate([lv.sums.reshape(-1, 2) for lv in proxy.levels]))
        self.counts = np.ascontiguousarray(
            np.concatenate([lv.counts.reshape(-1) for lv in proxy.levels]), dtype=np.int32)
        self.n_levels = len(proxy.levels)


def pack_proxy(proxy: Proxy) -> PackedProxy:
    return PackedProxy(proxy)


@numba.njit(**JIT)
def sector_average_packed(sums, counts, off, nb_l, nl, line, k, h):
    """Centred, shrinking sector average (see the reference). Returns ``(a, b, ok)``."""
    if line < 0 or line >= nl or k < 0 or k >= nb_l:
        return 0.0, 0.0, False
    base = off + k
    # the full window first: with no sky it is the only read
    hh = h
    if line - hh < 0:
        hh = line
    if line + hh + 1 > nl:
        hh = nl - line - 1
    lo_i = base + (line - hh) * nb_l
    hi_i = base + (line + hh + 1) * nb_l
    if hh < h or counts[hi_i] - counts[lo_i] != 2 * hh + 1:
        lo = -1
        hi = hh
        while lo < hi:
            mid = (lo + hi + 1) // 2
            a_i = base + (line - mid) * nb_l
            b_i = base + (line + mid + 1) * nb_l
            if counts[b_i] - counts[a_i] == 2 * mid + 1:
                lo = mid
            else:
                hi = mid - 1
        if lo < 0:
            return 0.0, 0.0, False
        hh = lo
        lo_i = base + (line - hh) * nb_l
        hi_i = base + (line + hh + 1) * nb_l
    n = 2 * hh + 1
    return ((sums[hi_i, 0] - sums[lo_i, 0]) / n, (sums[hi_i, 1] - sums[lo_i, 1]) / n, True)


def sector_average(level: ProxyLevel, line, bin_, half_width):
    """Same as :func:`ssffao.reference.proxy.sector_average`."""
    nl = level.valid.shape[0]
    nb = level.n_bins
    sums = np.ascontiguousarray(level.sums.reshape(-1, 2))
    counts = np.ascontiguousarray(level.counts.reshape(-1), dtype=np.int32)
    line = np.asarray(line, np.int64)
    bin_ = np.asarray(bin_, np.int64)
    half_width = np.broadcast_to(np.asarray(half_width, np.int64), line.shape)
    out = np.zeros(line.shape + (2,))
    ok = np.zeros(line.shape, bool)
    for i in range(line.size):
        a, b, good = sector_average_packed(sums, counts, 0, nb, nl, int(line.flat[i]),
                                           int(bin_.flat[i]), int(half_width.flat[i]))
        out.reshape(-1, 2)[i] = a, b
        ok.flat[i] = good
    return out, ok


def bound_table(proxy: Proxy):
    """For the convergence skip: per line and coarsest-level bin, the box that holds every
    end point still ahead, as a sparse table over lines (range queries in O(1)).

    ``table[sense, j, line, bin] = (min b, min a, max a)`` over lines
    ``[line, line + 2**j)``, over the end points of *every* level inside the coarsest
    level's bins from ``bin`` on (``sense = 0``, marching along ``e``) or up to ``bin``
    (``sense = 1``). A sector average is a mean of one level's end points, so it lies in
    the box (two-view end points of a coarse bin can sit above and beside its fine ones,
    hence every level). Returns ``(table, size, k0)`` of the coarsest level."""
    top = proxy.levels[-1]
    nl, nb = top.valid.shape
    top_l = top.level
    b = np.full((nl, nb), np.inf)
    a_lo = np.full((nl, nb), np.inf)
    a_hi = np.full((nl, nb), -np.inf)
    for lv in proxy.levels:
        k = lv.k0 + np.arange(lv.n_bins)
        coarse = (k >> (top_l - lv.level)) - top.k0
        pb = np.where(lv.valid, lv.points[..., 1], np.inf)
        pa = lv.points[..., 0]
        lo = np.where(lv.valid, pa, np.inf)
        hi = np.where(lv.valid, pa, -np.inf)
        for arr, vals, op in ((b, pb, np.minimum), (a_lo, lo, np.minimum), (a_hi, hi, np.maximum)):
            out = arr.T.copy()
            op.at(out, coarse, vals.T)
            arr[:] = out.T
    base = np.empty((2, nl, nb, 3))
    # sense 0: suffix over bins (bins >= k); sense 1: prefix (bins <= k)
    for sense, rev in ((0, True), (1, False)):
        sl = (slice(None), slice(None, None, -1)) if rev else (slice(None), slice(None))
        base[sense, ..., 0] = np.minimum.accumulate(b[sl], axis=1)[sl]
        base[sense, ..., 1] = np.minimum.accumulate(a_lo[sl], axis=1)[sl]
        base[sense, ..., 2] = np.maximum.accumulate(a_hi[sl], axis=1)[sl]
    n_log = max(1, int(nl).bit_length())
    table = np.empty((2, n_log, nl, nb, 3))
    table[:, 0] = base
    for j in range(1, n_log):
        half = 1 << (j - 1)
        prev = table[:, j - 1]
        cur = prev.copy()
        cur[:, :nl - half, :, 0] = np.minimum(prev[:, :nl - half, :, 0], prev[:, half:, :, 0])
        cur[:, :nl - half, :, 1] = np.minimum(prev[:, :nl - half, :, 1], prev[:, half:, :, 1])
        cur[:, :nl - half, :, 2] = np.maximum(prev[:, :nl - half, :, 2], prev[:, half:, :, 2])
        table[:, j] = cur
    return np.ascontiguousarray(table), top.size, top.k0


@numba.njit(**JIT)
def window_box(table, sense, lo, hi, k):
    """``(min b, min a, max a)`` over lines ``lo..hi`` (inclusive) at coarse bin ``k``."""
    j = 0
    while (2 << j) <= hi - lo + 1:
        j += 1
    r = hi - (1 << j) + 1
    b = min(table[sense, j, lo, k, 0], table[sense, j, r, k, 0])
    a0 = min(table[sense, j, lo, k, 1], table[sense, j, r, k, 1])
    a1 = max(table[sense, j, lo, k, 2], table[sense, j, r, k, 2])
    return b, a0, a1
