"""The kit's strategies draw examples that can fail: nearly every draw of ``T.ao_cases()``
is occluded, every draw of ``T.occluded_cases()`` with a receiver is, a stamp moves depth
as documented, and ``occluders=()`` leaves the buffers of ``T.gbuffers`` as they are."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from ssffao import testing as T
from ssffao.testing.checks import _is_plane

DRAWS = 60
NON_TRIVIAL = 1e-3          # a largest A above this can show a wrong AO
OCCLUDED = 1e-2             # ao_cases(): a share MIN_SHARE of the draws has a largest A above
MIN_SHARE = 0.9             # this (an image of sky alone has no receiver to occlude)

_seeded = settings(max_examples=DRAWS, derandomize=True, database=None, deadline=None,
                   suppress_health_check=list(HealthCheck))


def _peak(ao, g, s):
    rec = np.isfinite(g.depth[g.inner])
    return float(ao(g, s)[rec].max()) if rec.any() else 0.0


def test_most_ao_cases_are_occluded():
    ao = T.fast_ao("ssffao")
    peaks = []

    @_seeded
    @given(case=T.ao_cases())
    def draw(case):
        peaks.append(_peak(ao, *case))

    draw()
    peaks = np.array(peaks)
    assert len(peaks) >= DRAWS
    share = float(np.mean(peaks > OCCLUDED))
    assert share >= MIN_SHARE, (f"{share:.0%} of {len(peaks)} draws of ao_cases() have a "
                                f"largest A above {OCCLUDED:g} (median {np.median(peaks):.3g})")


@pytest.mark.parametrize("kind", T.OCCLUDER_KINDS)
def test_every_occluded_case_occludes(kind):
    ao = T.fast_ao("ssffao")
    peaks = []

    @settings(_seeded, max_examples=DRAWS // 3)
    @given(case=T.occluded_cases(kinds=(kind,)))
    def draw(case):
        g, s = case
        if np.isfinite(g.depth[g.inner]).any():        # an all-sky image has no receiver
            peaks.append(_peak(ao, g, s))

    draw()
    assert len(peaks) >= DRAWS // 4
    assert min(peaks) > OCCLUDED, (f"{kind}: {int(np.sum(np.array(peaks) <= OCCLUDED))} "
                                      f"of {len(peaks)} stamped draws see no occlusion")


@pytest.mark.parametrize("falloff", ["linear", "smoothstep", "constant"])
def test_occluded_cases_reach_with_a_finite_support(falloff):
    """The hardest case for seeing the occluder: a falloff that is 0 beyond the radius,
    evaluated at the samples (endpoint distance), taken at pixel centres (no exact near
    field, one-pixel steps): a wall's first sample must be nearer than the radius (a
    far field starting beyond it can still miss it, hence a share)."""
    ao = T.fast_ao("ssffao")
    peaks = []

    @settings(_seeded, max_examples=DRAWS // 3)
    @given(case=T.occluded_cases(settings_kwargs=dict(
        falloff=falloff, falloff_distance="endpoint", near_exact=False, near_step=1.0)))
    def draw(case):
        g, s = case
        if np.isfinite(g.depth[g.inner]).any():
            peaks.append(_peak(ao, g, s))

    draw()
    assert len(peaks) >= DRAWS // 4
    share = float(np.mean(np.array(peaks) > NON_TRIVIAL))
    assert share >= MIN_SHARE, (f"{falloff}: {share:.0%} of {len(peaks)} draws have a largest "
                                f"A above {NON_TRIVIAL:g}")


@_seeded
@given(g=T.gbuffers(inner=(8, 16), guard=(0, 3)), data=st.data())
def test_a_stamp_changes_depth_only_where_it_moves_it(g, data):
    stamped = data.draw(T.with_occluder(g))
    d0 = np.asarray(g.depth, np.float64)
    d1 = np.asarray(stamped.depth, np.float64)
    assert stamped.depth.dtype == g.depth.dtype and stamped.camera is g.camera
    assert np.array_equal(np.isfinite(d0), np.isfinite(d1))          # sky stays sky
    moved = np.isfinite(d0) & (d1 != d0)
    assert moved.any() or not np.isfinite(d0[g.inner]).any()
    if not moved.any():
        return          # an all-sky inner part: nothing to stamp on (the guard may have depth)
    ratio = d1[moved] / d0[moved]
    # one factor for every moved pixel (to the dtype's rounding), at least 30% off
    tol = 8 * np.finfo(g.depth.dtype).eps
    assert np.ptp(ratio) <= tol * 4 and np.all(np.abs(ratio - 1) >= 0.3 - tol)


@_seeded
@given(case=T.ao_cases(gbuffer_kwargs=dict(kinds=("plane",), dtypes=("float64",)),
                       occluders=()))
def test_no_occluders_keeps_the_drawn_buffers(case):
    g, _ = case
    assert _is_plane(g)
