"""The ground truth: the screen-space ray tracer on a fixed, seeded receiver subset."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..evaluation import cached_reference
from ..falloff import Falloff
from ..gbuffer import GBuffer


@dataclass
class GroundTruth:
    """The ground truth of one scene, size and falloff on a receiver subset.

    Attributes
    ----------
    rows, cols : ndarray of int
        Inner-image coordinates of the receivers.
    values : ndarray
        Obscurance ``A``, the mean of the two seeds.
    noise : float
        Half the mean ``|seed0 - seed1|``: the expected ``e_A`` of ``values`` against the
        exact obscurance.
    rays : int
        Rays per receiver and seed.
    receivers : int
        Inner non-sky receivers of the full frame.
    seconds : float
        Wall time to obtain it (near 0 when cached).
    """

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray
    noise: float
    rays: int
    receivers: int
    seconds: float = 0.0


def truth_pixels(gbuffer: GBuffer, count: int = 4096, seed: int = 0):
    """A fixed, seeded subset of ``count`` inner non-sky pixels (all if fewer), sorted in
    raster order: ``(rows, cols)`` in inner-image coordinates.

    Drawn uniformly without replacement with ``np.random.default_rng(seed)``, so errors on
    it estimate the full frame's, and the same G-buffer always gives the same subset.
    """
    rs, cs = gbuffer.inner
    rows, cols = np.nonzero(np.isfinite(gbuffer.depth[rs, cs]))
    if len(rows) > count:
        pick = np.sort(np.random.default_rng(seed).choice(len(rows), count, replace=False))
        rows, cols = rows[pick], cols[pick]
    return rows.astype(np.int64), cols.astype(np.int64)


def ground_truth(gbuffer: GBuffer, falloff: Falloff, *, rays: int = 4096,
                 receivers: int = 4096, seeds=(0, 1), cache=None,
                 processes=None) -> GroundTruth:
    """Ray-traced ground truth on :func:`truth_pixels`: the mean of two seeds of
    :func:`~ssffao.evaluation.cached_reference` with ``rays`` rays each (cached on disk)."""
    t0 = time.perf_counter()
    rows, cols = truth_pixels(gbuffer, receivers)
    if len(rows) == 0:
        raise ValueError("the image has no non-sky receivers")
    a0, a1 = (cached_reference(gbuffer, falloff, rays=rays, seed=s, pixels=(rows, cols),
                               cache=cache, processes=processes) for s in seeds)
    return GroundTruth(rows, cols, (a0 + a1) / 2, float(np.mean(np.abs(a0 - a1)) / 2), rays,
                       int(np.isfinite(gbuffer.depth[gbuffer.inner]).sum()),
                       time.perf_counter() - t0)
