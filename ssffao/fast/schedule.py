"""Stage 5a in Numba: the near-field end and the far-field schedule (see
:mod:`ssffao.reference.schedule`). Positions are integers (steps of the sweep grid)."""

from __future__ import annotations

import math

import numba

from .config import JIT
from ..reference.schedule import near_field_end, sector_half_width  # noqa: F401 (same API)

__all__ = ["near_field_end", "sector_half_width", "near_end_int", "half_width",
           "next_level"]

_JIT = dict(JIT, inline="always")


@numba.njit(**_JIT)
def near_end_int(s_p, sigma, near_radius, b0):
    """``x_0`` of :func:`~ssffao.reference.schedule.near_field_end`, as an integer."""
    if sigma > 0:
        return b0 * int(math.ceil((s_p + near_radius) / b0))
    return b0 * int(math.floor((s_p - near_radius) / b0))


@numba.njit(**_JIT)
def half_width(r, sector_scale, n_dirs):
    w = sector_scale * 2.0 * math.pi * r / n_dirs
    h = round((w - 1.0) / 2.0)
    return h if h > 0 else 0


@numba.njit(**_JIT)
def next_level(x, level, n_levels, b0, ratio, sigma, s_p):
    """Raise the level while ``x`` is a boundary of the next level and its bins fit."""
    while level + 1 < n_levels:
        nxt = b0 << (level + 1)
        if x % nxt != 0:
            break
        if nxt > ratio * abs(x + sigma * nxt / 2.0 - s_p):
            break
        level += 1
    return level
