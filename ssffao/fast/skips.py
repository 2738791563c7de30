"""The work skips of the fast path, each a proof that the skipped work cannot change the
result (``Settings.skip_*``). The reference has no skips (it does all the work), but
states what each skip claims as a slow predicate (:mod:`ssffao.reference.skips`,
enumerating what the skipped work would read); the property suite holds these bounds to
them (``tests/property/test_prop_skip_predicates.py``) and checks skips on == skips off
to rounding. A port checks its skips the same two ways.

**Sky** (``skip_sky``): a sweep-line step whose sheet sample cannot touch a non-sky
pixel is not sampled (:func:`sky_ranges`). Sky pixels are never receivers.

**Reach** (``skip_unreachable``, finite-support falloffs, support ``rho``). In the slice
plane every view ray is a line through the camera ``O``. Let ``H`` be the half-plane
beyond the view ray ``E`` (the side the march moves into). If every point the march can
still produce -- end points, clipped segment starts ``Q'``, walls and skirts -- lies in
``H``, and ``E`` passes at least ``rho`` from ``P`` (with ``P`` outside ``H``), then every
ray of every later raised interval hits geometry at distance ``>= rho``: ``F = 0``, the
integral does not change, and the march may stop. Skirts and walls lie on view rays, so
they stay in ``H`` when their start does; end points are averages of points on view rays
at or beyond the along-coordinate of ``E``'s screen point, so they are in ``H``; the
previous sample is in ``H`` once one sample beyond ``E`` has been taken. Hence: **once a
boundary lies at or beyond the reach distance, its bin is the last one taken** (for a
dense march: the first sample at or beyond it). :func:`reach_own` gives that distance on
the receiver's own line (near field, dense, mipmap, sparse), :func:`reach_window` for the
sector windows of the far field; both are lower bounds on the in-plane angle of every view
ray ahead, valid for any camera (anisotropic focal lengths included). The proxy levels and
steps that no bin up to that distance uses are not built (:func:`reach_ranges`).

**Split test** (always on, no setting: it leaves out only tests that are false): the far
field's test for a split at a depth jump is skipped where the proxy proves it false
(:func:`ssffao.fast.proxy._split_flags`, with the windows of
:func:`ssffao.fast.schedule.split_windows`; checked in
``tests/property/test_prop_split_flags.py``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import JIT, PARALLEL
from .schedule import _rises, half_width
from .slices import receiver_frame

__all__ = ["reach_own", "reach_window", "window_slope", "sky_ranges", "reach_ranges",
           "level_cap", "proxy_ranges"]


@numba.njit(**JIT)
def _needed_tan(pa, pb, rho0, kappa, reach):
    """``tan(phi_P + gamma)`` with ``tan phi_P = rho0 / kappa`` (the receiver's in-plane
    ray) and ``sin gamma = reach / |P|``: a view ray at an in-plane angle at least this
    passes at least ``reach`` from ``P``. ``inf`` when no such ray exists in front of the
    camera (``reach >= |P|`` or ``phi_P + gamma >= pi / 2``).

    Parameters
    ----------
    pa, pb : float
        The receiver ``P`` in its slice plane (view units).
    rho0, kappa : float
        The receiver's in-plane ray (perspective, per unit depth): ``tan phi_P = rho0 /
        kappa``.
    reach : float
        The falloff's support (view units; ``MarchC.reach``).

    Returns
    -------
    float
        ``tan(phi_P + gamma)``, compared with a view ray's ``rho / kappa``; ``inf``: no such
        ray.
    """
    p2 = pa * pa + pb * pb
    r2 = reach * reach
    if not r2 < p2:
        return math.inf
    tan_gamma = reach / math.sqrt(p2 - r2)
    tan_phi = rho0 / kappa
    den = 1.0 - tan_phi * tan_gamma
    if not den > 0.0:
        return math.inf
    return (tan_phi + tan_gamma) / den


@numba.njit(**JIT)
def reach_own(fr, rho0, kappa, tlen, persp, reach):
    """Distance (pixels) along the receiver's own line from which every view ray is out
    of ``reach`` (``inf``: none, or the skip is off).

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame (:func:`~ssffao.fast.slices.receiver_frame`); only
        ``P = (pa, pb)`` is read (view units).
    rho0, kappa : float
        The receiver's in-plane ray (per unit depth; orthographic: ``rho`` in view units,
        ``kappa = 1``).
    tlen : float
        ``|T|``, the change of ``rho`` per pixel along the half-direction (``DirC.tlen``).
    persp : bool
        Perspective camera.
    reach : float
        The falloff's support (view units; ``MarchC.reach``, ``inf``: the skip is off).

    Returns
    -------
    t_reach : float
        The distance (pixels from the receiver along its line, ``>= 0``); ``inf``: none, or
        the skip is off.
    """
    if not reach < math.inf:
        return math.inf
    pa, pb = fr[0], fr[1]
    if not persp:
        return reach / tlen
    tan_needed = _needed_tan(pa, pb, rho0, kappa, reach)
    if not tan_needed < math.inf:
        return math.inf
    return max((kappa * tan_needed - rho0) / tlen, 0.0)


@numba.njit(**JIT)
def window_slope(tlen, c_i, hw_scale, ratio):
    """How fast (per pixel of boundary distance ``r``) the smallest ``rho`` over a sector
    window grows at least: ``tlen - |c_i| hw_scale mu / 2``, ``mu = 2 / (2 - ratio)`` bounding
    a bin's centre distance by ``mu r + B0 / 2``. ``c_i`` is ``d rho / d line``."""
    if not ratio < 2.0:
        return 0.0
    return tlen - abs(c_i) * hw_scale / (2.0 - ratio)


@numba.njit(**JIT)
def reach_window(fr, rho0, kappa, persp, reach, c_i, slope, hw_scale, b0, kmin, kmax):
    """Boundary distance (pixels) from which every point of every sector window ahead
    lies beyond a view ray that is out of ``reach`` (``inf``: none, or the skip is off).

    A window line's point at along-distance ``>= r`` has ``rho >= rho0 + slope r - C``
    (``C = |c_i| (hw_scale B0 / 4 + 1)``: the window's lateral extent) and its line's
    ``kappa`` in ``[kmin, kmax]``; its in-plane angle ``atan(rho / kappa)`` is then at
    least ``atan(rho / kmax)`` (``rho >= 0``) or ``atan(rho / kmin)`` (``rho < 0``).

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame (:func:`~ssffao.fast.slices.receiver_frame`); only
        ``P = (pa, pb)`` is read (view units).
    rho0, kappa : float
        The receiver's in-plane ray (per unit depth; orthographic: ``rho`` in view units,
        ``kappa = 1``).
    persp : bool
        Perspective camera.
    reach : float
        The falloff's support (view units; ``inf``: the skip is off).
    c_i : float
        ``d rho / d line`` of the orientation (``OrientC.c_i``).
    slope : float
        The least growth of ``rho`` per pixel over a sector window (``OrientC.slope``,
        :func:`window_slope`); not ``> 0``: no bound, ``inf``.
    hw_scale : float
        ``MarchC.hw_scale``: a sector window at distance ``r`` spans ``hw_scale r`` lines.
    b0 : int
        Bin length of LOD level 0 (steps).
    kmin, kmax : float
        The least and the largest ``kappa`` of the lines the windows can reach
        (:func:`kappa_range`).

    Returns
    -------
    r : float
        The boundary distance (pixels from the receiver); ``inf``: none, or the skip is off.
    """
    if not reach < math.inf or not slope > 0.0:
        return math.inf
    pa, pb = fr[0], fr[1]
    lateral = abs(c_i) * (hw_scale * b0 / 4.0 + 1.0)
    if persp:
        tan_needed = _needed_tan(pa, pb, rho0, kappa, reach)
        if not tan_needed < math.inf:
            return math.inf
        need = kmax * tan_needed if tan_needed >= 0.0 else kmin * tan_needed
    else:
        need = rho0 + reach
    return max((need - rho0 + lateral) / slope, 0.0)


def level_cap(r_max: float, b0: int, ratio: float, n_levels: int) -> int:
    """The highest LOD level the last bin of a march stopped by the reach skip can have.
    That bin starts at the first boundary at or beyond the reach distance (at most
    ``r_max``), so less than one bin of the level in use beyond it: at most
    ``r_max + B0 2^l`` ahead while the march is at level ``l``. A level ``l + 1`` is
    taken at boundary distance ``r`` only if ``B0 2^(l+1) <= ratio (r + B0 2^l)`` (the
    schedule's rule, :func:`_rises`, which grows with ``r``), so the rule is evaluated at
    ``r_max + B0 2^l`` ahead of a receiver at 0. (Evaluated at ``r_max`` alone, the cap
    could stop the level below the one the last bin takes, and the march then sampled a
    finer bin there than without the skip.)"""
    level = 0
    while level + 1 < n_levels:
        nxt = b0 << (level + 1)
        # (the rule's Python function: a compiled _rises would be a second signature,
        # with a float distance)
        if not _rises.py_func(nxt, ratio, r_max + (b0 << level), 1, 0.0):
            break
        level += 1
    return level


@numba.njit(**JIT)
def _sky_ranges(finite, ca, sa, line0, n_lines, m0, m_end, lo, hi):
    """The steps ``[lo, hi)`` of :func:`sky_ranges` per sweep line: the span of steps
    ``floor(s) - 1 .. floor(s) + 1`` over the finite pixel centres on the line or on
    either neighbour (``s``: their along-coordinate), clipped to ``[m0, m_end)``;
    ``lo = hi = 0`` for a line with none (or nothing left after the clip).

    Parameters
    ----------
    finite : (H, W) bool
        ``isfinite(depth)``: the buffer's non-sky pixels.
    ca, sa : float
        ``cos``, ``sin`` of the orientation's screen angle (``SweepGrid.alpha``).
    line0 : int
        Sweep-grid index of the grid's line 0 (``SweepGrid.line0``).
    n_lines : int
        Sweep lines of the grid.
    m0, m_end : int
        The grid's first and one-past-last step (``SweepGrid.m0``, ``m0 + n_steps``).
    lo, hi : (n_lines,) int64
        Out: per line, the first and one-past-last step to sample.
    """
    h, w = finite.shape
    for i in range(n_lines):
        lo[i] = m_end
        hi[i] = m0
    for r in range(h):
        for c in range(w):
            if not finite[r, c]:
                continue
            u, v = c + 0.5, r + 0.5
            s = u * ca + v * sa
            li = -u * sa + v * ca
            base = int(math.floor(li)) - line0
            m = int(math.floor(s))
            for off in range(-1, 2):
                line = base + off
                if 0 <= line < n_lines:
                    if m - 1 < lo[line]:
                        lo[line] = m - 1
                    if m + 2 > hi[line]:
                        hi[line] = m + 2
    for i in range(n_lines):
        if lo[i] < m0:
            lo[i] = m0
        if hi[i] > m_end:
            hi[i] = m_end
        if lo[i] >= hi[i]:
            lo[i] = 0
            hi[i] = 0


def sky_ranges(grid, depth):
    """Per sweep line, the steps ``[lo, hi)`` whose sheet sample can touch geometry: every
    triangle a step samples has a vertex within one line and two steps of it, so the span
    of the non-sky pixel centres within one line, widened by two steps, holds them all."""
    lo = np.empty(grid.n_lines, np.int64)
    hi = np.empty(grid.n_lines, np.int64)
    _sky_ranges(np.isfinite(depth), math.cos(grid.alpha), math.sin(grid.alpha), grid.line0,
                grid.n_lines, grid.m0, grid.m0 + grid.n_steps, lo, hi)
    return lo, hi


@numba.njit(**JIT)
def window_reach(fr, rho0, kappa, persp, reach, oc, hw_scale, b0, s_p, sense, line):
    """:func:`reach_window` of a receiver (slice frame ``fr, rho0, kappa``, along-line
    coordinate ``s_p``, sweep line ``line``) of the orientation ``oc`` (``OrientC``)
    marching in sense ``sense`` (``+1``: along ``T``, ``-1``: against it), over the
    ``kappa`` of the lines its sector windows can reach before the grid ends at
    ``oc.s_lo`` / ``oc.s_hi``: pixels from the receiver.

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame for the sense marched
        (:func:`~ssffao.fast.slices.receiver_frame`; ``P`` in view units).
    rho0, kappa : float
        Its in-plane ray (per unit depth; orthographic: ``rho`` in view units,
        ``kappa = 1``).
    persp : bool
        Perspective camera.
    reach : float
        The falloff's support (view units; ``MarchC.reach``, ``inf``: the skip is off).
    oc : OrientC
        The sweep orientation (:func:`~ssffao.fast.constants.orientation_constants`): its
        grid's extent, ``c_i``, ``slope`` and the lines' ``q``.
    hw_scale : float
        ``MarchC.hw_scale``: a sector window at distance ``r`` spans ``hw_scale r`` lines.
    b0 : int
        Bin length of LOD level 0 (steps).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    sense : int or float
        ``+1`` or ``-1`` (``DirC.sigma``).
    line : int
        The receiver's sweep line (0-based in the grid).

    Returns
    -------
    r : float
        The boundary distance (pixels from the receiver) of :func:`reach_window`; ``inf``:
        none, or the skip is off.
    """
    r_end = (oc.s_hi - s_p) if sense > 0 else (s_p - oc.s_lo)
    hmax = half_width(r_end + b0, hw_scale) + 1
    kmin, kmax = kappa_range(oc.q_first, oc.q_step, line - hmax, line + hmax, oc.n_lines)
    return reach_window(fr, rho0, kappa, persp, reach, oc.c_i, oc.slope, hw_scale, b0,
                        kmin, kmax)


@numba.njit(**PARALLEL)
def _receiver_reach(cam, oc, rows, cols, ds, nrm, hw_scale, b0, reach, line_of, out_r):
    """Per receiver: the larger :func:`window_reach` of its two senses (``out_r``).

    Parameters
    ----------
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    oc : OrientC
        The sweep orientation (:func:`~ssffao.fast.constants.orientation_constants`).
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    ds : (n,) float64
        Each receiver's depth (view units).
    nrm : (n, 3) float64
        Each receiver's unit view-space normal.
    hw_scale : float
        ``MarchC.hw_scale``: a sector window at distance ``r`` spans ``hw_scale r`` lines.
    b0 : int
        Bin length of LOD level 0 (steps).
    reach : float
        The falloff's support (view units; ``MarchC.reach``).
    line_of : (n,) int64
        Each receiver's sweep line (0-based in the grid;
        :func:`~ssffao.fast.combine._line_order`).
    out_r : (n,) float64
        Out: each receiver's reach distance (pixels; ``inf``: none).
    """
    for i in numba.prange(rows.shape[0]):
        u, v = cols[i] + 0.5, rows[i] + 0.5
        s_p = u * oc.ca_k + v * oc.sa_k
        best = 0.0
        for sense in (1.0, -1.0):
            rho0, kappa, fr = receiver_frame(cam, sense * oc.thx, sense * oc.thy, u, v, ds[i],
                                             nrm[i, 0], nrm[i, 1], nrm[i, 2])
            r = window_reach(fr, rho0, kappa, cam.persp, reach, oc, hw_scale, b0,
                             s_p, sense, line_of[i])
            best = max(best, r)
        out_r[i] = best


@numba.njit(**JIT)
def kappa_range(q_first, q_step, l0, l1, n_lines):
    """``(kmin, kmax)`` of ``kappa = sqrt(1 + q^2)`` over lines ``l0 .. l1`` (clipped to
    the grid), with ``q`` linear in the line index: ``q_first + l q_step``.

    Parameters
    ----------
    q_first : float
        ``q`` of line 0 of the grid (``OrientC.q_first``; 0 for orthographic).
    q_step : float
        The change of ``q`` per line (``OrientC.q_step``; 0 for orthographic).
    l0, l1 : int
        The first and the last line (0-based in the grid, inclusive; clipped to
        ``0 .. n_lines - 1``).
    n_lines : int
        Sweep lines of the grid (``OrientC.n_lines``).

    Returns
    -------
    kmin, kmax : float
        The least and the largest ``kappa`` over those lines (``kmin = 1`` where ``q`` at
        ``l0`` and at ``l1`` differ in sign or one of them is 0).
    """
    l0 = max(l0, 0)
    l1 = min(l1, n_lines - 1)
    qa = q_first + l0 * q_step
    qb = q_first + l1 * q_step
    q2max = max(qa * qa, qb * qb)
    q2min = 0.0 if qa * qb <= 0.0 else min(qa * qa, qb * qb)
    return math.sqrt(1.0 + q2min), math.sqrt(1.0 + q2max)


def reach_ranges(grid, line_of, s_p, r_win, r_cap_extra, hmax):
    """Per sweep line, the steps ``[lo, hi)`` that a bin starting within its receiver's
    reach distance ``r_win`` (plus ``r_cap_extra``: the one bin taken beyond it) can
    cover, over every line of its widest window (``hmax`` lines each side)."""
    from scipy.ndimage import maximum_filter1d, minimum_filter1d
    n = grid.n_lines
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    ok = np.isfinite(r_win)
    if not ok.all():
        return None
    np.minimum.at(lo, line_of, s_p - r_win - r_cap_extra)
    np.maximum.at(hi, line_of, s_p + r_win + r_cap_extra)
    big = 1e300
    # a window wider than the grid covers it all (and scipy's filters allocate per
    # window element: an unbounded half-width would allocate that many)
    size = 2 * int(min(hmax, n)) + 3
    lo = minimum_filter1d(np.where(np.isfinite(lo), lo, big), size, mode="constant", cval=big)
    hi = maximum_filter1d(np.where(np.isfinite(hi), hi, -big), size, mode="constant", cval=-big)
    none = lo > hi
    m_lo = np.where(none, 0, np.maximum(np.floor(lo) - 1, grid.m0)).astype(np.int64)
    m_hi = np.where(none, 0, np.minimum(np.ceil(hi) + 1, grid.m0 + grid.n_steps)).astype(np.int64)
    return m_lo, m_hi


def proxy_ranges(cam, mc, oc, grid, depth, rows, cols, ds, nrm, line_of, skip_sky: bool):
    """What the skips leave of the proxy of orientation ``oc`` (``OrientC``; its sweep
    grid ``grid``): ``(mc', m_range)``.

    With the reach skip on (``mc.reach`` finite), each receiver's sector-window reach
    (:func:`_receiver_reach`) caps the LOD levels (``mc'.n_levels``, :func:`level_cap`)
    and the steps of each line (:func:`reach_ranges`); with ``skip_sky`` the steps whose
    sheet sample touches no finite pixel are left out too (:func:`sky_ranges`).
    ``m_range`` is ``(lo, hi)``, the first and one-past-last step to build per line
    (``(n_lines,)`` int64 each), or None (build every step); ``mc'`` is ``mc`` where no
    level is capped. The receivers (``rows, cols`` pixels, depth ``ds``, normals ``nrm``,
    sweep line ``line_of``) are those the sampling kernel marches."""
    mck, m_range = mc, None
    reach = mc.reach
    n_rec = rows.shape[0]
    if reach < math.inf and n_rec:
        r_win = np.empty(n_rec)
        _receiver_reach(cam, oc, rows, cols, ds, nrm, mc.hw_scale, mc.b0, reach, line_of,
                        r_win)
        r_max = float(r_win.max())
        if math.isfinite(r_max):
            top = level_cap(r_max, mc.b0, mc.ratio, mc.n_levels)
            mck = mc._replace(n_levels=top + 1)
            extra = mc.b0 << top
            s_p = (cols + 0.5) * oc.ca_k + (rows + 0.5) * oc.sa_k
            hmax = int(math.ceil(mc.hw_scale * ((r_max + extra) * 2 / (2 - mc.ratio)
                                                + mc.b0) / 2)) + 2
            m_range = reach_ranges(grid, line_of, s_p, r_win, extra, hmax)
    if skip_sky:
        lo, hi = sky_ranges(grid, depth)
        if m_range is not None:
            lo, hi = np.maximum(lo, m_range[0]), np.minimum(hi, m_range[1])
        m_range = (lo, hi)
    return mck, m_range
