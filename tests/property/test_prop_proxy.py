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


def _level(seed=3):
    """A level of a small drawn-free G-buffer (bumps, a box, a sky hole), its lines
    partly without data."""
    from ssffao.camera import PerspectiveCamera
    from ssffao.gbuffer import GBuffer
    rng = np.random.default_rng(seed)
    h, w = 18, 24
    d = 3.0 + 0.3 * rng.random((h, w))
    d[5:9, 8:14] = 2.0
    d[12:15, 2:6] = np.inf
    g = GBuffer(d, PerspectiveCamera(20.0, 20.0, w / 2, h / 2), 2, 2)
    return _proxy("reference", g, 0.4, 2, 1, 15.0).levels[0]


@pytest.mark.parametrize("wrong", ["sum", "count", "start"])
def test_running_sums_check_rejects_wrong_sums(wrong):
    """The checker itself: a sum off by a little in one bin, a count off by one, and sums
    that do not start at 0 each fail; the level as built passes."""
    lv = _level()
    T.check_running_sums(lv)
    i = lv.sums.shape[0] // 2
    k = int(np.argmax(lv.counts[i]))
    if wrong == "sum":
        lv.sums[i, k, 1] += 1e-6 * max(abs(lv.sums[i, k, 1]), 1.0)
    elif wrong == "count":
        lv.counts[i:, k] += 1
    else:
        lv.sums[0] += 1.0
    with pytest.raises(AssertionError):
        T.check_running_sums(lv)


@pytest.mark.parametrize("wrong", ["off by one line", "never shrinks", "ok everywhere"])
def test_sector_average_check_rejects_wrong_windows(wrong):
    """The checker itself: a window one line too low, a window that does not shrink where
    a line has no data, and an ``ok`` for bins without data each fail; the reference's
    own sector average passes."""
    lv = _level()
    nl, nb = lv.valid.shape
    lines, bins = np.meshgrid(np.arange(-1, nl + 1), np.arange(-1, nb + 1), indexing="ij")
    lines, bins, hws = lines.ravel(), bins.ravel(), np.full(lines.size, 3)
    T.check_sector_average(rproxy.sector_average, lv, lines, bins, hws)

    def planted(level, li, kb, hw):
        if wrong == "off by one line":
            return rproxy.sector_average(level, np.maximum(li - 1, 0), kb, hw)
        if wrong == "never shrinks":
            pts, ok = rproxy.sector_average(level, li, kb, np.zeros_like(hw))
            return pts, ok
        pts, ok = rproxy.sector_average(level, li, kb, hw)
        return pts, np.ones_like(ok)
    with pytest.raises(AssertionError):
        T.check_sector_average(planted, lv, lines, bins, hws)


def test_slice_weights_and_rejects_checks_reject_what_they_are_for():
    """``check_slice_weights`` passes the reference's weights and fails a dropped or a
    negative weight; ``check_rejects`` passes a named error and fails a wrong message, a
    wrong exception type and no exception at all."""
    from ssffao.camera import PerspectiveCamera
    from ssffao.reference.slices import slice_weights
    cam = PerspectiveCamera(20.0, 18.0, 11.0, 8.0)
    u, v = np.meshgrid(np.arange(0.5, 22), np.arange(0.5, 16))
    w = slice_weights(cam, u, v, 8)
    T.check_slice_weights(w)
    with pytest.raises(AssertionError, match="2 pi"):
        T.check_slice_weights(w[1:])
    bad = w.copy()
    bad[3, 2, 2] = -bad[3, 2, 2]
    with pytest.raises(AssertionError, match="positive"):
        T.check_slice_weights(bad)

    def refuse():
        Settings(directions=7)
    assert "directions" in T.check_rejects(refuse, "directions")
    with pytest.raises(AssertionError, match="does not mention"):
        T.check_rejects(refuse, "radius")
    with pytest.raises(AssertionError, match="got ZeroDivisionError"):
        T.check_rejects(lambda: 1 / 0, "x")
    with pytest.raises(AssertionError, match="nothing was raised"):
        T.check_rejects(lambda: None, "x")
