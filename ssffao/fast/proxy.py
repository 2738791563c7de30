"""Stage 4 in Numba: proxy generation, one ``prange`` iteration per sweep line (level-0
bins and every LOD level of that line, in one pass) and per bin column (running sums).

Mirrors :mod:`ssffao.reference.proxy` (the math is documented there). The sampling kernel
reads the running sums in one flat float64 array ``data`` of rows ``(sum a, sum b,
count, h_full)``: row ``off[l] + i * nb[l] + k`` holds the sums over lines ``0 .. i - 1``
of bin ``k`` of level ``l`` (``i = 0 .. n_lines``). The rows of one line's bins are
consecutive, so a receiver marching along its line reads memory in order (two streams, the
window's two ends, per level), which the cache's prefetcher follows; with the bins of one
column consecutive instead, every step of a march was a cache miss.
:func:`build_proxy` returns the reference's :class:`~ssffao.reference.proxy.Proxy`
(per-level points, valid flags, supports, sums and counts) for tests and porters.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from ..gbuffer import GBuffer
from ..reference.proxy import (Proxy, ProxyLevel, SweepGrid, n_levels,  # noqa: F401
                               sweep_grid)
from ..settings import Settings
from .config import IR_INLINE, JIT, PARALLEL
from .constants import M_SSFFAO, camera_constants, march_constants
from .memory import address, load_f64
from .schedule import split_windows
from .sheet import sample_sheet, sheet_constants, kernel_sheet
from .slices import ray_xy, t_axis_jit

__all__ = ["SweepGrid", "ProxyLevel", "Proxy", "ProxyC", "sweep_grid", "n_levels",
           "running_sums", "build_proxy", "build_packed", "sector_sums"]

ProxyC = namedtuple("ProxyC", [
    "data",      # (rows, 4) float64: running (sum a, sum b, count) over lines, full window
    "off",       # (L,) int64: first row of each level
    "nb",        # (L,) int64: bins per line of each level
    "k0",        # (L,) int64: index of each level's first bin
    "n_lines",   # sweep lines
    "n_levels",  # L
    "no_split",  # (rows,) uint8, one per row of data: the split test of the bin (level
                 # >= 1) on that line is false at every window half-width below this
])


@numba.njit(**JIT)
def line_ray(cam, thx, thy, ca, sa, li):
    """The in-plane ray of sweep line ``li`` (its centre coordinate across, ``l + 1/2``):
    ``(rho at s = 0, kappa)``; at along-coordinate ``s`` the ray is
    ``(rho_0 + s |T|, kappa)`` (``kappa`` is constant along a line).

    Parameters
    ----------
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    thx, thy : float
        The orientation's unit in-plane axis ``T^`` (view-space x, y;
        :func:`~ssffao.fast.slices.t_axis_jit`).
    ca, sa : float
        ``cos``, ``sin`` of the orientation's screen angle ``alpha``.
    li : float
        The line's centre coordinate across (pixels along ``e_perp``; ``line0 + i + 1/2``
        for row ``i`` of the grid).

    Returns
    -------
    rho0 : float
        ``rho`` of the line's point ``s = 0`` (per unit depth; orthographic: view units).
    kappa : float
        ``sqrt(1 + q^2)``, ``q = T^ x r`` of the line (orthographic: 1).
    """
    rx, ry = ray_xy(cam, -li * sa, li * ca)
    rho = rx * thx + ry * thy
    if not cam.persp:
        return rho, 1.0
    q = thx * ry - thy * rx
    return rho, math.sqrt(1.0 + q * q)


@numba.njit(**JIT)
def _end_point(m_plus, m_minus, sin_beta, cos_beta):
    """Two views: where the support lines ``a sin(beta) - b cos(beta) = m+`` and
    ``-a sin(beta) - b cos(beta) = m-`` meet."""
    return (m_plus - m_minus) / (2 * sin_beta), -(m_plus + m_minus) / (2 * cos_beta)


@numba.njit(**IR_INLINE)
def lod_step(points, valid, support, i, fine_off, fine_n, coarse_off, coarse_n, shift, views):
    """Line ``i``'s coarser level: bin ``coarse_off + k`` is the highest (one view) or the
    union of the supports (two views) of fine bins ``fine_off + 2k - shift`` and
    ``fine_off + 2k + 1 - shift`` (``shift = k0_fine - 2 k0_coarse``, 0 or 1) that exist
    and hold data (``fine_n`` fine and ``coarse_n`` coarse bins). The coarse bins must start
    empty (invalid, support ``-inf``); two views' end points are formed after.

    Parameters
    ----------
    points : (n_lines, n_cols, 2) float64
        The bins' end points ``(a, b)`` of every level (view units; one view), read and
        written (:func:`_build_lines`).
    valid : (n_lines, n_cols) bool
        Whether a bin has data, read and written.
    support : (n_lines, n_cols, 2) float64, or (1, 1, 2) with one view
        The bins' support values ``(m_+, m_-)`` (view units; two views), read and written.
    i : int
        The line (row of the three arrays).
    fine_off, fine_n : int
        The fine level's first column and its bins per line.
    coarse_off, coarse_n : int
        The coarse level's first column and its bins per line.
    shift : int
        ``k0_fine - 2 k0_coarse`` (0 or 1): the index of the first fine bin within the
        first coarse bin's pair.
    views : int
        1 or 2: the views of the proxy (``Settings.views``).
    """
    for k in range(coarse_n):
        dst = coarse_off + k
        for c in range(2):
            fine = 2 * k + c - shift
            src = fine_off + fine
            if fine < 0 or fine >= fine_n or not valid[i, src]:
                continue
            if views == 1:
                if (not valid[i, dst]) or points[i, src, 1] < points[i, dst, 1]:
                    points[i, dst, 0] = points[i, src, 0]
                    points[i, dst, 1] = points[i, src, 1]
            else:
                support[i, dst, 0] = max(support[i, dst, 0], support[i, src, 0])
                support[i, dst, 1] = max(support[i, dst, 1], support[i, src, 1])
            valid[i, dst] = True


@numba.njit(**PARALLEL)
def _build_lines(sh, cam, alpha, line0, m0, m_end, b0, views, tilt, m_lo, m_hi, level_off,
                 level_nb, level_k0, points, valid, support):
    """Per sweep line: level-0 bins from the sheet samples of steps ``m_lo .. m_hi - 1``,
    then every coarser level from its finer one. ``points[i, level_off[l] + k]``.

    Parameters
    ----------
    sh : SheetC
        The sheet of the whole buffer (:func:`~ssffao.fast.sheet.sheet_constants`).
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    alpha : float
        The orientation's screen angle ``alpha_k`` (radians; ``SweepGrid.alpha``).
    line0 : int
        Sweep-grid index of the grid's line 0 (``SweepGrid.line0``): row ``i`` of the
        arrays is the line whose centre is ``line0 + i + 1/2`` pixels across.
    m0, m_end : int
        The grid's first and one-past-last step (``SweepGrid.m0``, ``m0 + n_steps``).
    b0 : int
        Bin length of LOD level 0 (steps).
    views : int
        1: a bin keeps its highest sample; 2: the support values of two tilted views.
    tilt : float
        The two views' tilt ``beta`` from the up direction ``-b`` (radians;
        ``Settings.view_tilt_deg``).
    m_lo, m_hi : (n_lines,) int64
        Per line, the first and one-past-last step to sample (the skips' ``m_range``;
        clipped to ``m0 .. m_end``).
    level_off : (L,) int64
        First column of each level's bins in a line's row of ``points``.
    level_nb : (L,) int64
        Bins per line of each level.
    level_k0 : (L,) int64
        Absolute index of each level's first bin (bin ``k`` of level ``l`` holds steps
        ``[k B0 2^l, (k + 1) B0 2^l)``).
    points : (n_lines, n_cols, 2) float64
        Out: each bin's end point ``(a, b)`` in its line's plane (view units; 0 where the
        bin has no data), ``n_cols = sum(level_nb)``.
    valid : (n_lines, n_cols) bool
        Out: whether a bin has data.
    support : (n_lines, n_cols, 2) float64, or (1, 1, 2) with one view
        Out, two views: each bin's support values ``(m_+, m_-)`` (view units; 0 where the
        bin has no data). Not used with one view.
    """
    n_lines = points.shape[0]
    level_count = level_off.shape[0]
    ca, sa = math.cos(alpha), math.sin(alpha)
    thx, thy, tlen = t_axis_jit(cam, alpha)
    sin_beta, cos_beta = math.sin(tilt), math.cos(tilt)
    k0 = level_k0[0]
    for i in numba.prange(n_lines):
        li = line0 + i + 0.5
        rho0, kappa = line_ray(cam, thx, thy, ca, sa, li)
        for col in range(points.shape[1]):
            valid[i, col] = False
            points[i, col, 0] = 0.0
            points[i, col, 1] = 0.0
            if views == 2:
                support[i, col, 0] = -math.inf
                support[i, col, 1] = -math.inf
        lo = max(m0, m_lo[i])
        hi = min(m_end, m_hi[i])
        if lo < hi:
            col = lo // b0 - k0
            step_in_bin = lo - (lo // b0) * b0
            for m in range(lo, hi):
                s = m + 0.5
                d = sample_sheet(sh, s * ca - li * sa, s * sa + li * ca)
                if d < math.inf:
                    rho = rho0 + s * tlen
                    if cam.persp:
                        a, b = d * rho, d * kappa
                    else:
                        a, b = rho, d
                    if views == 1:
                        if (not valid[i, col]) or b < points[i, col, 1]:
                            points[i, col, 0] = a
                            points[i, col, 1] = b
                    else:
                        m_plus = a * sin_beta - b * cos_beta
                        m_minus = -a * sin_beta - b * cos_beta
                        if m_plus > support[i, col, 0]:
                            support[i, col, 0] = m_plus
                        if m_minus > support[i, col, 1]:
                            support[i, col, 1] = m_minus
                    valid[i, col] = True
                step_in_bin += 1
                if step_in_bin == b0:
                    step_in_bin = 0
                    col += 1
        for level in range(1, level_count):
            lod_step(points, valid, support, i, level_off[level - 1], level_nb[level - 1],
                     level_off[level], level_nb[level], level_k0[level - 1] - 2 * level_k0[level],
                     views)
        if views == 2:
            for col in range(points.shape[1]):
                if valid[i, col]:
                    points[i, col, 0], points[i, col, 1] = _end_point(
                        support[i, col, 0], support[i, col, 1], sin_beta, cos_beta)
                else:
                    support[i, col, 0] = 0.0
                    support[i, col, 1] = 0.0


@numba.njit(**PARALLEL)
def _running_sums(points, valid, level_off, level_nb, data_off, data):
    """Row ``data_off[l] + i * nb[l] + k`` of ``data`` = ``(sum a, sum b, count)``
    over lines ``< i`` of bin ``k`` of level ``l``, and in its last column the largest half-width
    ``h`` for which lines ``i - h .. i + h`` all have data (``-1``: line ``i`` has none).

    One ``prange`` iteration per bin column (a bin of one level, over all lines).

    Parameters
    ----------
    points : (n_lines, n_cols, 2) float64
        The bins' end points ``(a, b)`` of every level (view units; :func:`_build_lines`),
        ``n_cols = sum(level_nb)``; read where ``valid``.
    valid : (n_lines, n_cols) bool
        Whether a bin has data.
    level_off : (L,) int64
        First column of each level's bins in a line's row of ``points``.
    level_nb : (L,) int64
        Bins per line of each level (``nb[l]``).
    data_off : (L,) int64
        First row of each level in ``data`` (``ProxyC.off``); level ``l`` has
        ``(n_lines + 1) level_nb[l]`` rows.
    data : (n_rows, 4) float64
        Out: ``(sum a, sum b, count, h)`` per row (sums in view units, ``count`` and ``h``
        in lines, stored as float64), ``n_rows = sum((n_lines + 1) level_nb)``; the last
        row of a bin (``i = n_lines``) has ``h = -1``.
    """
    n_lines = points.shape[0]
    total = points.shape[1]
    for col in numba.prange(total):
        level = 0
        while level + 1 < level_off.shape[0] and level_off[level + 1] <= col:
            level += 1
        k = col - level_off[level]
        stride = level_nb[level]        # rows of one line are consecutive
        base = data_off[level] + k
        sum_a = 0.0
        sum_b = 0.0
        count = 0.0
        data[base, 0] = 0.0
        data[base, 1] = 0.0
        data[base, 2] = 0.0
        run = 0.0                       # valid lines ending at line i (from below)
        for i in range(n_lines):
            r = base + i * stride
            if valid[i, col]:
                sum_a += points[i, col, 0]
                sum_b += points[i, col, 1]
                count += 1.0
                run += 1.0
            else:
                run = 0.0
            data[r, 3] = run
            r_next = r + stride
            data[r_next, 0] = sum_a
            data[r_next, 1] = sum_b
            data[r_next, 2] = count
        data[base + n_lines * stride, 3] = -1.0
        run = 0.0                       # ... and from above: h = min(below, above) - 1
        for i in range(n_lines - 1, -1, -1):
            r = base + i * stride
            run = run + 1.0 if valid[i, col] else 0.0
            data[r, 3] = min(data[r, 3], run) - 1.0


@numba.njit(**PARALLEL)
def _split_flags(points, valid, level_off, level_nb, level_k0, data_off, h_cap, split, flags):
    """``flags[data_off[L] + i nb[L] + k] = v``: the split test of bin ``k`` of level
    ``L >= 1`` on line ``i`` (:func:`ssffao.fast.farfield._splits`) is false for every
    sector window of half-width below ``v`` (``0 <= v <= h_cap[L] + 1 <= 255``).

    The test compares its halves' window means of ``b`` (bins ``2K`` and ``2K + 1`` of level
    ``L - 1``, ``K`` the bin's absolute index). A window of half-width ``h`` holds only
    lines with data (it shrinks to them) within ``h`` of line ``i``, so each mean lies in
    ``[m, M]``: the least and the largest ``b`` of either half over lines ``i - h .. i +
    h``; and ``max(d_0, d_1) <= M <= split m <= split min(d_0, d_1)`` is no split. The
    means are read from running sums in float64: each is within ``delta = (2.1 n + 4) u T``
    of its exact value (``n`` lines, ``u = 2^-53``, ``T`` the sum of ``|b|`` of both halves
    over all lines; sequential sums round by at most ``1.01 n u T``), so ``h`` counts as
    proven only if ``M + delta <= split (m - delta) (1 - 4u)`` and ``m > delta``. ``v``
    is the first ``h`` not proven (the windows grow from 0), at most ``h_cap[L] + 1``:
    the schedule's largest window at that level (:func:`~ssffao.fast.schedule.split_windows`).

    A window that is proven proves every window inside it (``m`` can only grow and ``M``
    shrink, and every step of the test rounds monotonically), so line ``i + 1`` starts
    at ``h = v_i - 1``: its windows below that lie inside line ``i``'s proven window of
    half-width ``v_i - 1``. The least and largest ``b`` of a window come from sparse
    tables (minima and maxima of ``2^j`` consecutive lines), so a column costs
    ``O(n log h_cap)`` instead of ``O(n h_cap)``; ``v`` is what the search from 0 finds.

    Parameters
    ----------
    points : (n_lines, n_cols, 2) float64
        The bins' end points ``(a, b)`` of every level (view units; :func:`_build_lines`);
        only ``b`` is read.
    valid : (n_lines, n_cols) bool
        Whether a bin has data.
    level_off, level_nb, level_k0 : (L,) int64
        Per level: its first column in a line's row of ``points``, its bins per line and
        the absolute index of its first bin.
    data_off : (L,) int64
        First row of each level in the running sums ``data`` and in ``flags`` (row
        ``data_off[l] + i nb[l] + k``, ``i = 0 .. n_lines``).
    h_cap : (L,) int64
        Per level, the largest sector half-width (lines) of the schedule's split tests
        (:func:`~ssffao.fast.schedule.split_windows`; the caller puts 254, any window, for
        the last level); levels ``>= 1`` are read, capped at 254.
    split : float
        The split ratio ``MarchC.split`` (``Settings.lod_split``): a bin splits where
        ``max(d_0, d_1) > split min(d_0, d_1)``.
    flags : (n_rows,) uint8
        Out: ``v`` per row of ``data`` (``ProxyC.no_split``). The rows of level 0 and the
        last row (``i = n_lines``) of each bin are not written (the caller zeroes them).
    """
    n_lines = points.shape[0]
    n_levels = level_off.shape[0]
    u = 2.0 ** -53
    first = level_off[1] if n_levels > 1 else points.shape[1]
    for col in numba.prange(first, points.shape[1]):
        level = 1
        while level + 1 < n_levels and level_off[level + 1] <= col:
            level += 1
        cap = min(h_cap[level], 254)
        k = col - level_off[level]
        nb = level_nb[level]
        base = data_off[level] + k
        child = 2 * (k + level_k0[level]) - level_k0[level - 1]
        # row j of the tables: least / largest b over lines i .. i + 2^j - 1
        n_tab = 1
        while (1 << n_tab) <= min(2 * cap + 1, n_lines):
            n_tab += 1
        t_lo = np.full((n_tab, n_lines), np.inf)
        t_hi = np.full((n_tab, n_lines), -np.inf)
        total = 0.0
        for c in range(2):
            kc = child + c
            if kc < 0 or kc >= level_nb[level - 1]:
                continue
            cc = level_off[level - 1] + kc
            for i in range(n_lines):
                if valid[i, cc]:
                    b = points[i, cc, 1]
                    t_lo[0, i] = min(t_lo[0, i], b)
                    t_hi[0, i] = max(t_hi[0, i], b)
                    total += abs(b)
        for j in range(1, n_tab):
            half = 1 << (j - 1)
            for i in range(n_lines - (1 << j) + 1):
                t_lo[j, i] = min(t_lo[j - 1, i], t_lo[j - 1, i + half])
                t_hi[j, i] = max(t_hi[j - 1, i], t_hi[j - 1, i + half])
        delta = (2.1 * n_lines + 4.0) * u * total
        v = 0
        for i in range(n_lines):
            v = max(v - 1, 0)
            while v <= cap:
                a = max(i - v, 0)
                z = min(i + v, n_lines - 1)
                j = 0
                while (2 << j) <= z - a + 1:
                    j += 1
                m = min(t_lo[j, a], t_lo[j, z - (1 << j) + 1])
                mx = max(t_hi[j, a], t_hi[j, z - (1 << j) + 1])
                if not (m > delta and mx + delta <= split * (m - delta) * (1.0 - 4.0 * u)):
                    break
                v += 1
            flags[base + i * nb] = v


def _level_layout(grid: SweepGrid, b0: int, level_count: int):
    """``(off, nb, k0)`` of each level's bins within a line's flat bin array."""
    k0 = [grid.m0 // b0]
    nb = [(grid.m0 + grid.n_steps - 1) // b0 - k0[0] + 1]
    for _ in range(1, level_count):
        k = k0[-1] // 2
        nb.append((k0[-1] + nb[-1] - 1) // 2 - k + 1)
        k0.append(k)
    nb = np.array(nb, np.int64)
    off = np.concatenate([[0], np.cumsum(nb)[:-1]]).astype(np.int64)
    return off, nb, np.array(k0, np.int64)


def _build(gbuffer: GBuffer, settings: Settings, grid: SweepGrid, level_count: int, m_range,
           q=None):
    cam = camera_constants(gbuffer.camera)
    if q is None:
        q = kernel_sheet(gbuffer.depth, cam.persp)
    off, nb, k0 = _level_layout(grid, settings.b0, level_count)
    total = int(nb.sum())
    points = np.empty((grid.n_lines, total, 2))
    valid = np.empty((grid.n_lines, total), bool)
    support = np.empty((grid.n_lines, total, 2) if settings.views == 2 else (1, 1, 2))
    if m_range is None:
        m_lo = np.full(grid.n_lines, grid.m0, np.int64)
        m_hi = np.full(grid.n_lines, grid.m0 + grid.n_steps, np.int64)
    else:
        m_lo, m_hi = (np.ascontiguousarray(x, np.int64) for x in m_range)
    _build_lines(sheet_constants(q, cam.persp), cam, grid.alpha, grid.line0, grid.m0, grid.m0 + grid.n_steps,
                 settings.b0, settings.views, math.radians(settings.view_tilt_deg), m_lo,
                 m_hi, off, nb, k0, points, valid, support)
    return off, nb, k0, points, valid, support


def build_packed(gbuffer: GBuffer, settings: Settings, grid: SweepGrid, levels: int, *,
                 m_range=None, q=None):
    """``(ProxyC, arrays)``: the proxy of one orientation as the sampling kernel reads it,
    ``levels`` LOD levels (1 without LOD), steps ``m_range = (m_lo, m_hi)`` per line
    (default: all). With the split at depth jumps on, ``no_split`` holds per bin the
    window half-width up to which its split test is proven false (:func:`_split_flags`);
    without it every entry is 0 (nothing proven)."""
    off, nb, k0, points, valid, _ = _build(gbuffer, settings, grid, levels, m_range, q)
    data_off = np.concatenate([[0], np.cumsum(nb * (grid.n_lines + 1))[:-1]]).astype(np.int64)
    data = np.empty((int((nb * (grid.n_lines + 1)).sum()), 4))
    _running_sums(points, valid, off, nb, data_off, data)
    flags = np.zeros(data.shape[0], np.uint8)
    if settings.lod and settings.lod_split > 0 and levels > 1:
        mc = march_constants(settings, M_SSFFAO, levels, math.inf)
        h_cap = split_windows(mc.b0, mc.near_radius, mc.ratio, mc.hw_scale, levels)
        h_cap[h_cap < 0] = 254                 # the last level: any window
        _split_flags(points, valid, off, nb, k0, data_off, h_cap, mc.split, flags)
    nb = np.ascontiguousarray(nb, np.int64)
    k0 = np.ascontiguousarray(k0, np.int64)
    return (ProxyC(address(data, np.float64), address(data_off, np.int64),
                   address(nb, np.int64), address(k0, np.int64), int(grid.n_lines),
                   int(levels), address(flags, np.uint8)), (data, data_off, nb, k0, flags))


def build_proxy(gbuffer: GBuffer, settings: Settings, alpha: float, *, max_level=None,
                m_range=None) -> Proxy:
    """Same as :func:`ssffao.reference.proxy.build_proxy`; ``max_level`` caps the LOD
    levels and ``m_range`` the steps per line."""
    grid = sweep_grid(gbuffer.shape, alpha)
    top = n_levels(gbuffer.shape, settings.b0) if settings.lod else 1
    if max_level is not None:
        top = min(top, max_level + 1)
    off, nb, k0, points, valid, support = _build(gbuffer, settings, grid, top, m_range)
    levels = []
    for lv in range(top):
        sl = slice(off[lv], off[lv] + nb[lv])
        levels.append(running_sums(ProxyLevel(
            lv, settings.b0 << lv, int(k0[lv]), np.ascontiguousarray(points[:, sl]),
            np.ascontiguousarray(valid[:, sl]),
            np.ascontiguousarray(support[:, sl]) if settings.views == 2 else None)))
    return Proxy(grid, levels)


def running_sums(level: ProxyLevel) -> ProxyLevel:
    """Same as :func:`ssffao.reference.proxy.running_sums` (float64 sums)."""
    nl, nb = level.valid.shape
    data = np.empty(((nl + 1) * nb, 4))
    _running_sums(np.ascontiguousarray(level.points), np.ascontiguousarray(level.valid),
                  np.zeros(1, np.int64), np.array([nb], np.int64), np.zeros(1, np.int64), data)
    data = data.reshape(nl + 1, nb, 4)
    level.sums = np.ascontiguousarray(data[..., :2])
    level.counts = np.ascontiguousarray(data[..., 2].astype(np.int64))
    return level


@numba.njit(**IR_INLINE)
def sector_sums(data, base, nb, nl, line, k, h):
    """Sums over the centred, shrinking sector window (see
    :func:`ssffao.reference.proxy.sector_average`) of bin ``k`` of the level whose rows
    start at row ``base`` of ``data`` (an address): ``(sum a, sum b, n)``, ``n = 2 h' + 1``
    lines (0: no data).

    The shrink is exact and O(1): the largest half-width with data on every line is
    stored per line (column 3), and ``h' = min(h, that)`` is what the reference's search
    finds (a window with data everywhere stays so when it shrinks).

    Parameters
    ----------
    data : int
        Address of the running sums, ``(n_rows, 4)`` float64 rows ``(sum a, sum b, count,
        h_full)`` (``ProxyC.data``; :func:`_running_sums`, :mod:`ssffao.fast.memory`).
    base : int
        Row of ``data`` where the level's rows start (``ProxyC.off[l]``).
    nb : int
        Bins per line of the level (``ProxyC.nb[l]``).
    nl : int
        Sweep lines of the grid (``ProxyC.n_lines``).
    line : int
        The window's centre line (0-based in the grid).
    k : int
        The bin's index within the level (absolute index minus ``ProxyC.k0[l]``).
    h : int
        The window's half-width before the shrink (lines;
        :func:`~ssffao.fast.schedule.half_width`).

    Returns
    -------
    sum_a, sum_b : float
        Sums of the end points ``(a, b)`` over the window's lines (view units).
    n : int
        Lines summed, ``2 h' + 1``; 0 where ``line`` is outside the grid, ``k`` outside the
        level or line ``line`` has no data (then both sums are 0).
    """
    if line < 0 or line >= nl or k < 0 or k >= nb:
        return 0.0, 0.0, 0
    row = base + line * nb + k
    lo = 4 * (row - h * nb)
    hi = 4 * (row + (h + 1) * nb)
    if line - h < 0 or line + h >= nl or load_f64(data, hi + 2) - load_f64(data, lo + 2) != 2 * h + 1:
        h_full = int(load_f64(data, 4 * row + 3))
        if h_full < 0:
            return 0.0, 0.0, 0
        if h_full < h:
            h = h_full
        lo = 4 * (row - h * nb)
        hi = 4 * (row + (h + 1) * nb)
    return (load_f64(data, hi) - load_f64(data, lo),
            load_f64(data, hi + 1) - load_f64(data, lo + 1), 2 * h + 1)
