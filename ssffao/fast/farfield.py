"""Stage 5 in Numba: far-field sampling of the packed proxy by one receiver-direction
(see :mod:`ssffao.reference.farfield` for the estimator and
:mod:`ssffao.reference.schedule` for the sample positions).

The schedule runs on integers: at level ``l`` (bins of ``B = B0 2^l`` steps) the
boundary ``x`` is ``idx * B``; ``x`` is a boundary of level ``l + 1`` exactly when
``idx`` is even, and rising halves ``idx``. The horizon test multiplies through by the
sector's line count ``n``: with ``g = hs V - hc t`` the sum ``Sigma`` of the window's end
points raises the horizon iff ``Sigma . t > n P . t`` and ``Sigma . g > n P . g``, so a
sample that does not raise the horizon costs two reads of the running sums and a few
multiplications; the end point ``S = Sigma / n`` is formed only for a raise.
"""

from __future__ import annotations

import numba
import numpy as np

from .config import INLINE, IR_INLINE
from .memory import load_i64, load_u8
from .proxy import sector_sums
from .schedule import half_width, level_run
from .slices import PREV_POINT, PREV_SKIRT, bent_moment, raise_interval

__all__ = ["far_march"]


@numba.njit(**INLINE)
def _bin_sums(px, mc, lv, bi, sigma, s_p, line):
    """Window sums ``(sum a, sum b, n)`` of the bin of level ``lv`` at boundary index
    ``bi`` (:func:`ssffao.reference.farfield.bin_samples`): the window of the bin centre's
    distance ``ahead + B_l / 2``.

    Parameters
    ----------
    px : ProxyC
        The packed proxy of the orientation (:func:`~ssffao.fast.proxy.build_packed`).
    mc : MarchC
        The march settings (``B0``, ``hw_scale``).
    lv : int
        The bin's LOD level (bins of ``B_l = B0 2^lv`` steps).
    bi : int
        The bin's near boundary, in bins of level ``lv``: ``x = bi B_l`` (steps); the bin is
        absolute bin ``bi`` (``sigma = +1``) or ``bi - 1`` (``sigma = -1``).
    sigma : int
        The sense of the march: ``+1`` along the orientation's screen direction, ``-1``
        against it (``DirC.sigma``).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    line : int
        The receiver's sweep line (0-based in the grid), the window's centre line.

    Returns
    -------
    sum_a, sum_b : float
        Sums of the window lines' end points ``(a, b)`` (view units; ``a`` not mirrored for
        ``sigma = -1``: the caller negates it).
    n : int
        Lines in the (shrunk) window, ``2 h' + 1`` (:func:`~ssffao.fast.proxy.sector_sums`);
        0: no data (or the bin is outside the level).
    """
    size = mc.b0 << lv
    ahead = sigma * (bi * size - s_p)
    return sector_sums(px.data, load_i64(px.off, lv), load_i64(px.nb, lv), px.n_lines, line,
                       (bi if sigma > 0 else bi - 1) - load_i64(px.k0, lv),
                       half_width(ahead + size / 2.0, mc.hw_scale))


@numba.njit(**INLINE)
def _splits(px, mc, lv, bi, sigma, s_p, line):
    """Whether the bin of level ``lv`` at boundary index ``bi`` is sampled as its two
    halves (:func:`ssffao.reference.farfield.split_bins`): both halves, bins of level
    ``lv - 1`` at boundary indices ``2 bi`` and ``2 bi + sigma``, have data in their own
    sector windows and their mean depths ``b`` differ by more than ``mc.split`` times.

    Parameters
    ----------
    px : ProxyC
        The packed proxy of the orientation (:func:`~ssffao.fast.proxy.build_packed`).
    mc : MarchC
        The march settings (``B0``, ``hw_scale``, ``split``).
    lv : int
        The bin's LOD level (``>= 1``; bins of ``B0 2^lv`` steps).
    bi : int
        The bin's near boundary, in bins of level ``lv`` (steps ``bi B0 2^lv``; as in
        :func:`_bin_sums`).
    sigma : int
        The sense of the march, ``+1`` or ``-1`` (``DirC.sigma``).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    line : int
        The receiver's sweep line (0-based in the grid).

    Returns
    -------
    bool
        The bin is split: both halves' windows have data and
        ``max(d_0, d_1) > mc.split min(d_0, d_1)`` for their mean ``b`` (view units).
    """
    _, b0s, n0 = _bin_sums(px, mc, lv - 1, 2 * bi, sigma, s_p, line)
    if n0 == 0:
        return False
    _, b1s, n1 = _bin_sums(px, mc, lv - 1, 2 * bi + sigma, sigma, s_p, line)
    if n1 == 0:
        return False
    d0 = b0s / n0
    d1 = b1s / n1
    return max(d0, d1) > mc.split * min(d0, d1)


@numba.njit(**IR_INLINE)
def far_march(fr, hc, hs, qa, qb, kind, px, dirc, mc, fo, persp, rho0, kappa, s_p, line,
              x, r_reach):
    """March the proxy ``px`` of the receiver's orientation from boundary ``x`` (an integer
    multiple of ``B0``) along ``dirc.sigma``, continuing the near field's state.

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring of
        :mod:`ssffao.fast.slices`).
    hc, hs : float
        The horizon's unit vector in the ``(V, t)`` frame.
    qa, qb : float
        The previous sample (slice plane), of kind ``kind`` (``PREV_*``).
    px : ProxyC
        The packed proxy of the orientation (:func:`~ssffao.fast.proxy.build_packed`).
    dirc : DirC
        The half-direction (sense ``sigma``, ``|T|``, ...).
    mc : MarchC
        The march settings (levels, ``B0``, window scale, split, quadrature).
    fo : FalloffC
        The falloff.
    persp : bool
        Perspective camera.
    rho0, kappa : float
        The receiver's in-plane ray.
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    line : int
        The receiver's sweep line (0-based in the grid).
    x : int
        The far field's first bin boundary (steps; :func:`~ssffao.fast.schedule.near_end_int`).
    r_reach : float
        The reach skip's distance (:func:`ssffao.fast.skips.window_reach`; ``inf``: off):
        the first bin starting at least this far from the receiver is the last one taken.

    Returns ``(hc, hs, qa, qb, kind, dI, samples, raises, wide, stop, m_v, m_t, tests,
    skipped)``; ``stop`` is 1 when the reach skip ended the march, else 0; ``m_v, m_t``:
    the raises' moment for the bent normal (:func:`~ssffao.fast.slices.bent_moment`; with
    ``mc.bent``, else 0); ``tests, skipped``: split tests of the schedule's coarse bins
    run and skipped (``no_split``).
    """
    pa, pb, va, vb, ta, tb, c, s = fr
    sigma = dirc.sigma
    tlen = dirc.tlen
    b0 = mc.b0
    n_lev = mc.n_levels
    ga, gb = hs * va - hc * ta, hs * vb - hc * tb
    p_g = pa * ga + pb * gb
    p_t = pa * ta + pb * tb
    p_v = pa * va + pb * vb
    level = np.int64(0)      # not a literal: _splits then compiles once
    size = b0
    idx = x // b0
    d_int = 0.0
    m_v = m_t = 0.0
    n = 0
    raises = 0
    wide = 0
    stop = 0
    tests = 0
    skipped = 0
    # the previous sample as its window sums, divided only when a raise needs it
    lazy = False
    q_a = q_b = 0.0
    q_n = 1
    done = False
    while not done:
        # the bins of this level: until the next level's bins fit (the last level: all)
        run = level_run(idx, size, sigma, s_p, mc.ratio) if level + 1 < n_lev else 1 << 62
        k0 = load_i64(px.k0, level)
        nb = load_i64(px.nb, level)
        # the split test of this level's bins, unless the proxy proves it false
        test = level > 0 and mc.split > 0.0 and 0 <= line < px.n_lines
        flags = load_i64(px.off, level) + line * nb
        for j in range(run):
            x = idx * size
            kk = (idx if sigma > 0 else idx - 1) - k0
            if kk < 0 or kk >= nb:
                done = True
                break
            ahead = sigma * (x - s_p)                  # the bin's near boundary, ahead
            # the bin, or the leaves of its split at depth jumps in march order: descend
            # to a first child while the bin splits, after a leaf climb while the node
            # was a second child (odd) and go on to its sibling; the bin itself is tested
            # unless no_split proves the test false for its halves' windows (both at
            # most half_width of the far half's centre; one line more for its rounding)
            lv, bi = level, idx
            root = test and (half_width(ahead + 0.75 * size, mc.hw_scale) + 1
                             >= load_u8(px.no_split, flags + kk))
            if root:
                tests += 1
            elif test:
                skipped += 1
            while True:
                while lv > 0 and (lv < level or root) and mc.split > 0.0 and _splits(
                        px, mc, lv, bi, sigma, s_p, line):
                    lv -= 1
                    bi = 2 * bi
                ahead_b = sigma * (bi * (b0 << lv) - s_p)
                sum_a, sum_b, cnt = _bin_sums(px, mc, lv, bi, sigma, s_p, line)
                n += 1
                if cnt == 0:
                    kind = PREV_SKIRT
                    lazy = False
                else:
                    if sigma < 0:
                        sum_a = -sum_a
                    if (sum_a * ta + sum_b * tb > cnt * p_t
                            and sum_a * ga + sum_b * gb > cnt * p_g):
                        # the next tests need only the new horizon's direction, n (S - P)
                        nv = sum_a * va + sum_b * vb - cnt * p_v
                        nt = sum_a * ta + sum_b * tb - cnt * p_t
                        ga, gb = nt * va - nv * ta, nt * vb - nv * tb
                        p_g = pa * ga + pb * gb
                        sample_a, sample_b = sum_a / cnt, sum_b / cnt
                        wa, wb = sample_a - pa, sample_b - pb
                        if lazy:
                            qa, qb = q_a / q_n, q_b / q_n
                        # the view ray through the bin's first sample (half a step inside)
                        ea = rho0 + (ahead_b + 0.5) * tlen
                        eb = kappa if persp else 1.0
                        hc0, hs0 = hc, hs
                        di, hc, hs, wd, meas = raise_interval(
                            fr, hc, hs, sample_a, sample_b, wa * va + wb * vb,
                            wa * ta + wb * tb, kind, qa, qb, True, ea, eb, persp, mc.endpoint,
                            fo, mc.quad_depth)
                        d_int += di
                        if mc.bent and meas > 0.0:
                            gc, gs = bent_moment(c, s, hc0, hs0, hc, hs)
                            m_v += di / meas * gc
                            m_t += di / meas * gs
                        raises += 1
                        wide += wd
                    kind = PREV_POINT
                    lazy = True
                    q_a, q_b, q_n = sum_a, sum_b, cnt
                while lv < level and (bi & 1) == 1:
                    lv += 1
                    bi = bi >> 1 if sigma > 0 else (bi + 1) >> 1
                if lv == level:
                    break
                bi += sigma
            idx += sigma
            if ahead >= r_reach:
                done = True
                stop = 1
                break
        if not done:
            # the level rises (possibly by more than one: the next runs are then empty)
            level += 1
            size <<= 1
            idx >>= 1
    if lazy:
        qa, qb = q_a / q_n, q_b / q_n
    return hc, hs, qa, qb, kind, d_int, n, raises, wide, stop, m_v, m_t, tests, skipped
