"""Stage 5a in Numba: where the near field ends, the sector's width and when the far
field's level rises (see :mod:`ssffao.reference.schedule`). Positions are integers
(steps of the sweep grid)."""

from __future__ import annotations

import math

import numba

from ..constants import LEVEL_RUN_TIE
from .config import IR_INLINE, JIT

__all__ = ["near_end_int", "half_width", "level_run"]


@numba.njit(**JIT)
def near_end_int(s_p, sigma, near_radius, b0):
    """``x_0`` of :func:`ssffao.reference.schedule.near_field_end`, as an integer."""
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
    ``x`` the level may rise to bins of ``nxt`` steps."""
    return not (nxt > ratio * abs(x + sigma * nxt / 2.0 - s_p))


@numba.njit(**IR_INLINE)
def level_run(idx, size, sigma, s_p, ratio):
    """How many bins of ``size`` steps the schedule takes from boundary ``idx * size``
    before the level rises: the first ``j >= 0`` with ``idx + sigma j`` even (a boundary of
    the next level) where the rule holds. The rule is monotone in the distance ahead:
    ``j`` comes from the threshold distance, and the rule itself is evaluated only when a
    boundary lies within rounding of the threshold."""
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
