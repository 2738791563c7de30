"""The invariant checks on a scene with a known, positive answer (NumPy only).

:func:`~ssffao.testing.check_plane_unoccluded`, :func:`~ssffao.testing.check_scale_invariance`,
:func:`~ssffao.testing.check_monotone_heightfield` and :func:`~ssffao.testing.check_transpose`
compare an AO with itself (or with 0), so an AO that is 0 everywhere passes all four.
:func:`check_known_invariants` runs each of them on the step profile of
:func:`~ssffao.testing.step_profile`, where :func:`~ssffao.testing.step_profile_obscurance`
gives the exact answer and that answer is positive at every floor receiver, and
requires the AO to match it: run it once per ``ao_fn`` together with the invariant
checks, and a port that returns 0, a constant, a mirrored image or an AO that ignores
the scene's scale fails the kit.
"""

from __future__ import annotations

import functools

import numpy as np

from .checks import (_ao, check_close, check_monotone_heightfield, check_plane_unoccluded,
                     check_scale_invariance, check_transpose)
from .known import step_profile, step_profile_obscurance, step_profile_tolerance

__all__ = ["check_known_invariants"]

KNOWN_STEP_COLUMN = 11
"""The first plateau column of the default :func:`~ssffao.testing.step_profile`."""


@functools.lru_cache(maxsize=1)
def _exact_step_profile():
    """The exact answer of the default :func:`~ssffao.testing.step_profile`, computed once
    per process (its quadrature is the slow part of the check), read-only."""
    g, s = step_profile()
    exact = step_profile_obscurance(g, s, KNOWN_STEP_COLUMN)
    exact.setflags(write=False)
    return exact


def _memoized(ao_fn):
    """``ao_fn`` computing each distinct ``(gbuffer, settings)`` once (the checks below
    share buffers: the profile itself is the unscaled, untransposed and unraised case)."""
    seen = {}

    def ao(gbuffer, settings):
        n = gbuffer.normals
        key = (gbuffer.depth.dtype.str, gbuffer.depth.shape, gbuffer.depth.tobytes(),
               None if n is None else np.asarray(n).tobytes(), repr(gbuffer.camera),
               gbuffer.gx, gbuffer.gy, repr(settings))
        if key not in seen:
            seen[key] = np.array(ao_fn(gbuffer, settings), copy=True)
        return seen[key].copy()
    return ao


def check_known_invariants(ao_fn, *, factor: float = 2.0 ** -3, raise_by: float = 0.15,
                           tol: float | None = None):
    """The four invariant checks on the step profile, each anchored to its exact answer.

    With ``g, s = step_profile()`` (an orthographic step, receivers on the floor, a
    near field covering the buffer; the answer is positive at every floor receiver):

    * ``ao_fn(g, s)`` matches :func:`~ssffao.testing.step_profile_obscurance` (as in
      :func:`~ssffao.testing.check_step_profile`): an AO of 0, or any constant, fails
      here;
    * the floor alone with its normal facing the camera is a plane:
      :func:`~ssffao.testing.check_plane_unoccluded` (exact answer 0);
    * :func:`~ssffao.testing.check_scale_invariance` with ``factor``: the scaled scene has
      the same exact answer, so an AO that ignores the scale (a radius or bias in fixed
      units) fails;
    * :func:`~ssffao.testing.check_transpose`: the transposed step's exact answer is the
      transpose, so an AO mirrored or flipped on output fails;
    * :func:`~ssffao.testing.check_monotone_heightfield` with the plateau ``raise_by``
      closer to the camera: the floor receivers lie below the whole sheet, so every ray
      of their (unchanged) hemispheres meets the raised sheet no farther away than the
      original one, and their A cannot fall for any non-increasing falloff (the exact
      answer rises by far more than ``tol``); an AO that falls as the occluder rises
      (``1 - A``, a visibility for an obscurance) fails.

    ``tol`` (default :func:`~ssffao.testing.step_profile_tolerance`) bounds every
    comparison. ``ao_fn`` must honour the settings'
    ``near_radius``, falloff, radius and quadrature (any method does: the near field
    covers the buffer). Returns the largest difference from an exact answer.
    """
    ao_fn = _memoized(ao_fn)
    g, s = step_profile()
    t = step_profile_tolerance(s) if tol is None else tol
    exact = _exact_step_profile()
    floor = np.isfinite(exact)
    worst = check_close(_ao(ao_fn, g, s, "step profile"), np.nan_to_num(exact), atol=t,
                        mask=floor, what="AO of the step profile vs its exact answer")

    flat, s_flat = step_profile(height=0.0, normal=(0.0, 0.0, 1.0))
    worst = max(worst, check_plane_unoccluded(ao_fn, flat, s_flat, tol=t))
    check_scale_invariance(ao_fn, g, s, factor, tol=t)
    check_transpose(ao_fn, g, s, tol=t)

    raised = np.array(g.depth, np.float64)
    raised[:, KNOWN_STEP_COLUMN:] -= raise_by
    check_monotone_heightfield(ao_fn, g, s, raised, tol=t)
    return worst
