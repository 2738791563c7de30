"""The proxy is conservative, its running sums are exact window sums, and the sector
average is the centred, shrinking window mean -- in both implementations.

Tolerance: ``1e-12`` relative to the largest ``|a|, |b|`` of the scene (the checks are
exact comparisons up to the rounding of the stored values).
"""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.reference import proxy as rproxy
from ssffao.settings import Settings

import fast_stages as fproxy

IMPLS = {"reference": rproxy, "fast": fproxy}
alphas = st.floats(0.0, math.pi, exclude_max=True)
small_gbuffers = T.gbuffers(inner=(8, 24), guard=(0, 4))


def _proxy(impl, g, alpha, b0, views, tilt, lod=True):
    s = Settings(b0=b0, views=views, view_tilt_deg=tilt, lod=lod)
    return IMPLS[impl].build_proxy(g, s, alpha)


@pytest.mark.parametrize("impl", list(IMPLS))
@pytest.mark.parametrize("views", [1, 2])
@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 12), tilt=st.floats(5.0, 45.0))
def test_proxy_is_conservative(impl, views, g, alpha, b0, tilt):
    """Every bin of every level is at least as high as every sample it covers (one view:
    its ``b`` is the smallest; two views: each support value bounds every sample's
    projection, and the end point is the support lines' intersection, at least as high as
    the highest sample), and every coarser bin bounds the finer bins it covers. The
    bounds are attained (tight)."""
    proxy = _proxy(impl, g, alpha, b0, views, tilt)
    samples = rproxy.line_samples(g, proxy.grid)
    T.check_proxy_conservative(proxy, samples, tilt_deg=tilt)


@pytest.mark.parametrize("impl", list(IMPLS))
@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 12), views=st.sampled_from([1, 2]))
def test_running_sums_are_window_sums(impl, g, alpha, b0, views):
    """For every window of lines ``[i0, i1)`` and bin, the running-sum difference is the
    sum of the per-line end points, the counts count lines with data, and where every
    line has data the average is the mean of the per-line values."""
    proxy = _proxy(impl, g, alpha, b0, views, 15.0)
    for level in proxy.levels:
        T.check_running_sums(level)


@pytest.mark.parametrize("impl", list(IMPLS))
@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 12), views=st.sampled_from([1, 2]),
       data=st.data())
def test_sector_average_is_the_shrinking_window_mean(impl, g, alpha, b0, views, data):
    proxy = _proxy(impl, g, alpha, b0, views, 15.0)
    level = proxy.levels[data.draw(st.integers(0, len(proxy.levels) - 1))]
    nl, nb = level.valid.shape
    n = data.draw(st.integers(1, 48))
    lines = data.draw(st.lists(st.integers(-1, nl), min_size=n, max_size=n))
    bins = data.draw(st.lists(st.integers(-1, nb), min_size=n, max_size=n))
    hws = data.draw(st.lists(st.integers(0, nl), min_size=n, max_size=n))
    T.check_sector_average(IMPLS[impl].sector_average, level, lines, bins, hws)


@given(g=small_gbuffers, alpha=alphas)
def test_checker_catches_a_non_conservative_bin(g, alpha):
    """The checker itself: lowering one valid bin below its highest sample fails."""
    proxy = _proxy("reference", g, alpha, 3, 1, 15.0, lod=False)
    samples = rproxy.line_samples(g, proxy.grid)
    lv = proxy.levels[0]
    idx = np.argwhere(lv.valid)
    if len(idx) == 0:
        return
    i, k = idx[len(idx) // 2]
    lv.points[i, k, 1] += 1e-6 * max(abs(lv.points[i, k, 1]), 1.0)   # larger b: lower
    with pytest.raises(AssertionError, match="not conservative"):
        T.check_proxy_conservative(proxy, samples)
