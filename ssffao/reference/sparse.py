"""Baseline: sparse point sampling (no MIPs, no proxy) -- the blocky one.

The far field takes the same sample positions as ours and the mipmap (the bin centres
of :mod:`~ssffao.reference.schedule` on the receiver's own line) and reads the sheet at
each one point (:func:`ssffao.geometry.sample_sheet`): occluders between samples are
missed or hit by chance, hence the blocky artefacts. The estimator is ours.
"""

from __future__ import annotations

from ..geometry import sample_sheet
from ..gbuffer import GBuffer
from ..settings import Settings
from .mipmap import point_far_field
from .receivers import Receivers
from .slices import HorizonState

__all__ = ["sparse_far_field"]


def sparse_far_field(gbuffer: GBuffer, rec: Receivers, j: int, state: HorizonState,
                     settings: Settings) -> HorizonState:
    """The sparse baseline's far field for half-direction ``j`` (``state`` in place)."""
    def read(u, v, size):
        return sample_sheet(gbuffer.depth, gbuffer.camera, u, v)
    return point_far_field(gbuffer, rec, j, state, settings, read)
