"""Stage 5a in Numba: where the near field ends, the sector's width and when the far
field's level rises (see :mod:`ssffao.reference.schedule`). Positions are integers
(steps of the sweep grid)."""

from __future__ import annotations

import math

import numba
import numpy as np

from ..constants import LEVEL_RUN_TIE, SPLIT_WINDOW_TIE
from .config import IR_INLINE, JIT

__all__ = ["near_end_int", "half_width", "level_run", "split_windows"]


@numba.njit(**JIT)
def near_end_int(s_p, sigma, near_radius, b0):
    """``x_0`` of :func:`ssffao.reference.schedule.near_field_end`, as an integer: the
    first level-0 bin boundary at least ``near_radius`` from the receiver in its sense.

    Parameters
    ----------
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    sigma : int
        The sense of the march, ``+1`` or ``-1`` (``DirC.sigma``).
    near_radius : float
        The near field's radius (pixels = steps; ``Settings.near_radius``).
    b0 : int
        Bin length of LOD level 0 (steps).

    Returns
    -------
    int
        ``x_0`` (steps), a multiple of ``b0``.
    """
    if sigma > 0:
        return b0 * int(math.ceil((s_p + near_radius) / b0))
    return b0 * int(math.floor((s_p - near_radius) / b0))


@numba.njit(**JIT)
def half_width(r, hw_scale):
    """Half-width ``h`` (lines) of the sector window at screen distance ``r``: the
    ``2h + 1`` lines span about ``hw_scale r = sector_scale 2 pi r / N``."""
    h = round((hw_scale * r - 1.0) / 2.0)
    return int(h) if h > 0 else 0


@numba.njit(**IR_INLINE)
def _rises(nxt, ratio, x, sigma, s_p):
    """The schedule's rule (:class:`ssffao.reference.schedule.FarSchedule`): at boundary
    ``x`` the level may rise to bins of ``nxt`` steps.

    Parameters
    ----------
    nxt : int
        Bin length of the next level (steps, ``B0 2^(l+1)``).
    ratio : float
        ``MarchC.ratio`` (``far_spacing 2 pi / N``): a bin of ``B`` steps is taken once
        ``B <= ratio r``.
    x : int or float
        The boundary (steps; :func:`level_run` passes boundaries of the next level,
        :func:`~ssffao.fast.skips.level_cap` a distance ahead with ``s_p = 0``).
    sigma : int
        The sense of the march, ``+1`` or ``-1`` (``DirC.sigma``).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).

    Returns
    -------
    bool
        The next level's bin ``[x, x + sigma nxt)`` is no wider than ``ratio`` times its
        centre's distance from ``s_p`` (:func:`ssffao.reference.schedule.level_rises`).
    """
    return not (nxt > ratio * abs(x + sigma * nxt / 2.0 - s_p))


@numba.njit(**IR_INLINE)
def level_run(idx, size, sigma, s_p, ratio):
    """How many bins of ``size`` steps the schedule takes from boundary ``idx * size``
    before the level rises: the first ``j >= 0`` with ``idx + sigma j`` even (a boundary of
    the next level) where the rule holds. The rule is monotone in the distance ahead:
    ``j`` comes from the threshold distance, and the rule itself is evaluated only when a
    boundary lies within rounding of the threshold.

    Parameters
    ----------
    idx : int
        The current boundary in bins of this level: ``x = idx * size`` (steps).
    size : int
        Bin length of this level (steps, ``B0 2^l``).
    sigma : int
        The sense of the march, ``+1`` or ``-1`` (``DirC.sigma``).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    ratio : float
        ``MarchC.ratio`` (``far_spacing 2 pi / N``), the rule's ratio (:func:`_rises`).

    Returns
    -------
    j : int
        Bins of this level to take from ``idx`` before the level rises (``>= 0``;
        ``idx + sigma j`` is even).
    """
    nxt = size << 1
    if not ratio < 2.0:
        j = 0
        if (idx & 1) != 0:
            j = 1
        while not _rises(nxt, ratio, (idx + sigma * j) * size, sigma, s_p):
            j += 2
        return j
    need = nxt * (1.0 / ratio - 0.5)               # distance ahead where bins of nxt fit
    f = (need + sigma * s_p) / size - sigma * idx   # ... in bins of this level
    j = int(math.ceil(f))
    if j < 0:
        j = 0
    if ((idx + sigma * j) & 1) != 0:
        j += 1
    if abs(f - round(f)) < LEVEL_RUN_TIE or j < 2:
        # near a tie (or at the start): the rule itself decides
        while j >= 2 and _rises(nxt, ratio, (idx + sigma * (j - 2)) * size, sigma, s_p):
            j -= 2
        while not _rises(nxt, ratio, (idx + sigma * j) * size, sigma, s_p):
            j += 2
    return j


def split_windows(b0: int, near_radius: float, ratio: float, hw_scale: float,
                  n_levels: int) -> np.ndarray:
    """For each LOD level ``L``, the largest sector half-width (lines) with which the split
    test of a bin the schedule takes at level ``L`` reads its two halves; ``-1`` for the
    last level, whose bins run to the end of the march (no bound).

    The bound follows the schedule (:class:`ssffao.reference.schedule.FarSchedule`).
    Distances are "ahead" of the receiver, ``sigma (x - s_P)`` for a boundary ``x``. The
    far field starts at ``x_0`` (:func:`near_end_int`), less than ``r_near + B0`` ahead. At
    level ``L`` (bins of ``B = B0 2^L``) the level rises at the first boundary of level
    ``L + 1`` (a multiple of ``2B``) whose distance ``a`` satisfies the rule
    ``2B <= ratio (a + B)``, that is ``a >= need = 2B (1 / ratio - 1/2)``; if that
    boundary is before the run's start ``a_L`` the run is empty. So the run ends at a
    boundary at most ``end_L = max(a_L, need (1 + SPLIT_WINDOW_TIE)) + 2B`` ahead (the factor
    covers the rule's rounding at a tie), the next level starts there (``a_{L+1} = end_L``; a level
    that rises twice at once has an empty run and the bound carries over), and a bin taken
    at level ``L`` has its near boundary at most ``end_L - B`` ahead. The split test reads
    the bin's halves with the half-widths of their centres (:func:`half_width` at ``a +
    B/4`` and ``a + 3B/4`` for a bin whose near boundary is ``a`` ahead), below ``end_L``;
    ``half_width`` is monotone in the distance, and one line is added for its rounding.
    The reach skip and the buffer's end only stop a march earlier."""
    out = np.full(n_levels, -1, np.int64)
    start = float(near_radius) + b0
    for level in range(n_levels - 1):
        size = b0 << level
        need = 2.0 * size * (1.0 / ratio - 0.5)
        end = max(start, need * (1.0 + SPLIT_WINDOW_TIE)) + 2.0 * size
        out[level] = half_width(end, hw_scale) + 1
        start = end
    return out
