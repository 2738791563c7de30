"""Stage 3: the near field -- the dense march up to the far field's first bin.

Along half-direction ``j`` (orientation ``k``, sense ``sigma``) the receiver marches densely
(:func:`~ssffao.reference.dense.dense_march`) from ``s_P`` to the boundary
``x_0 = near_field_end(s_P, sigma, near_radius, B0)`` (:mod:`~ssffao.reference.schedule`):
``near_radius`` pixels, rounded up to the next level-0 bin boundary of the receiver's sweep
grid. The horizon state it leaves is where the far field starts, so nothing is counted
twice.
"""

from __future__ import annotations

import numpy as np

from ..gbuffer import GBuffer
from ..settings import Settings
from .dense import dense_march
from .proxy import sweep_grid
from .receivers import Receivers
from .schedule import near_field_end
from .slices import HorizonState, directions, orientation_of

__all__ = ["near_field_limit", "near_field"]


def near_field_limit(gbuffer: GBuffer, rec: Receivers, j: int, settings: Settings):
    """Distance (pixels) from each receiver to its far field's first bin boundary."""
    k, sigma = orientation_of(j, settings.directions)
    grid = sweep_grid(gbuffer.shape, directions(settings.directions)[k])
    s_p, _ = grid.coords(rec.u, rec.v)
    return np.abs(near_field_end(s_p, sigma, settings.near_radius, settings.b0) - s_p)


def near_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState,
               settings: Settings) -> HorizonState:
    """March half-direction ``j`` densely up to the far field's first bin (in place)."""
    alpha = directions(settings.directions)[j]
    return dense_march(gbuffer, rec, alpha, state, settings,
                       limit=near_field_limit(gbuffer, rec, j, settings))
