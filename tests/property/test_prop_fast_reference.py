"""The Numba fast path equals the NumPy reference, stage by stage and per pixel.

Tolerances: proxy stages (line samples, bins, LOD, running sums, sector averages, end
points) agree to ``STAGE_RTOL = 1e-12`` relative to the largest ``|a|, |b|`` of the scene
(observed: bit-identical or a few ulp); ``slice_weights`` to ``1e-12`` rad; per-pixel AO to
``T.AO_ATOL = 1e-9`` absolute (observed ~1e-15). Valid flags must agree exactly.

A near-tie in the horizon raise test (``w . V > cot(theta_h) (w . t)``) or in the choice of
a bin's highest point can resolve differently in the two implementations (one rounding
apart). On a plane every sample of a bin ties, and the CI search found one pixel of a
fronto-parallel plane (B0 = 1, LOD) where the two picked different points: A = 1.22e-5
against 1.15e-5. So the proxy methods (ssffao, mipmap) are held to
:data:`PROXY_AO_ATOL` = 1e-6 per pixel, dense and sparse (no maxima to choose) to
``T.AO_ATOL``.
"""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.fast import combine as fcombine
from ssffao.fast import slices as fslices
from ssffao.reference import combine as rcombine
from ssffao.reference import proxy as rproxy
from ssffao.reference import slices as rslices
from ssffao.testing.tolerances import PROXY_AO_ATOL, STAGE_RTOL, WEIGHT_ATOL

import fast_stages as fproxy

small_gbuffers = T.gbuffers(inner=(8, 24), guard=(0, 4))
alphas = st.one_of(
    st.sampled_from([4, 8, 16]).flatmap(
        lambda n: st.integers(0, n // 2 - 1).map(lambda k: float(rslices.directions(n)[k]))),
    st.floats(0.0, math.pi, exclude_max=True))


def _scale(*arrays):
    m = 0.0
    for x in arrays:
        x = np.asarray(x, float)
        x = x[np.isfinite(x)]
        if x.size:
            m = max(m, float(np.abs(x).max()))
    return max(m, 1e-300)


def _same_level(fast, ref, what, scale):
    T.check_close(fast.valid, ref.valid, what=f"{what}: valid")
    assert (fast.k0, fast.size, fast.n_bins) == (ref.k0, ref.size, ref.n_bins), what
    mask = np.broadcast_to(ref.valid[..., None], ref.points.shape)
    T.check_close(fast.points, ref.points, atol=STAGE_RTOL * scale, mask=mask,
                  what=f"{what}: points")
    assert (fast.support is None) == (ref.support is None), what
    if ref.support is not None:
        T.check_close(fast.support, ref.support, atol=STAGE_RTOL * scale, mask=mask,
                      what=f"{what}: support")


@given(g=small_gbuffers, alpha=alphas)
def test_line_samples(g, alpha):
    grid = rproxy.sweep_grid(g.shape, alpha)
    a_r, b_r, v_r = rproxy.line_samples(g, grid)
    a_f, b_f, v_f = fproxy.line_samples(g, grid)
    T.check_close(v_f, v_r, what="line sample valid flags")
    scale = _scale(a_r[v_r], b_r[v_r])
    T.check_close(a_f, a_r, atol=STAGE_RTOL * scale, mask=v_r, what="line samples a")
    T.check_close(b_f, b_r, atol=STAGE_RTOL * scale, mask=v_r, what="line samples b")


@pytest.mark.parametrize("views", [1, 2])
@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 16), tilt=st.floats(5.0, 45.0))
def test_level0_bins(views, g, alpha, b0, tilt):
    grid = rproxy.sweep_grid(g.shape, alpha)
    a, b, v = rproxy.line_samples(g, grid)
    ref = rproxy.proxy_bins(a, b, v, grid, b0, views, tilt)
    fast = fproxy.proxy_bins(g, grid, b0, views, tilt)
    _same_level(fast, ref, f"level 0 ({views} views)", _scale(a[v], b[v]))


@pytest.mark.parametrize("views", [1, 2])
@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 8), tilt=st.floats(5.0, 45.0))
def test_lod_levels(views, g, alpha, b0, tilt):
    """Each coarser level from the same finer level, and the whole chain."""
    grid = rproxy.sweep_grid(g.shape, alpha)
    a, b, v = rproxy.line_samples(g, grid)
    scale = _scale(a[v], b[v])
    ref = rproxy.proxy_bins(a, b, v, grid, b0, views, tilt)
    fast_chain = fproxy.proxy_bins(g, grid, b0, views, tilt)
    for lv in range(1, rproxy.n_levels(g.shape, b0)):
        ref_next = rproxy.proxy_lod(ref, views, tilt)
        _same_level(fproxy.proxy_lod(ref, views, tilt), ref_next,
                    f"level {lv} from the same level {lv - 1}", scale)
        fast_chain = fproxy.proxy_lod(fast_chain, views, tilt)
        _same_level(fast_chain, ref_next, f"level {lv} (chain)", scale)
        ref = ref_next


def _level_copy(level):
    return rproxy.ProxyLevel(level.level, level.size, level.k0, level.points.copy(),
                             level.valid.copy(),
                             None if level.support is None else level.support.copy())


@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 8), views=st.sampled_from([1, 2]),
       up=st.integers(0, 3))
def test_running_sums(g, alpha, b0, views, up):
    grid = rproxy.sweep_grid(g.shape, alpha)
    a, b, v = rproxy.line_samples(g, grid)
    level = rproxy.proxy_bins(a, b, v, grid, b0, views)
    for _ in range(min(up, rproxy.n_levels(g.shape, b0) - 1)):
        level = rproxy.proxy_lod(level, views)
    ref = rproxy.running_sums(_level_copy(level))
    fast = fproxy.running_sums(_level_copy(level))
    T.check_close(fast.counts, ref.counts, what="running counts")
    total = float(np.abs(np.where(level.valid[..., None], level.points, 0)).sum(axis=0).max(
        initial=0.0))
    T.check_close(fast.sums, ref.sums, atol=STAGE_RTOL * max(total, 1e-300),
                  what="running sums")


@given(g=small_gbuffers, alpha=alphas, b0=st.integers(1, 8), views=st.sampled_from([1, 2]),
       data=st.data())
def test_sector_average(g, alpha, b0, views, data):
    grid = rproxy.sweep_grid(g.shape, alpha)
    a, b, v = rproxy.line_samples(g, grid)
    level = rproxy.running_sums(rproxy.proxy_bins(a, b, v, grid, b0, views))
    nl, nb = level.valid.shape
    n = data.draw(st.integers(1, 64))
    lines = np.array(data.draw(st.lists(st.integers(-2, nl + 1), min_size=n, max_size=n)))
    bins = np.array(data.draw(st.lists(st.integers(-2, nb + 1), min_size=n, max_size=n)))
    hws = np.array(data.draw(st.lists(st.integers(0, nl), min_size=n, max_size=n)))
    pr, okr = rproxy.sector_average(level, lines, bins, hws)
    pf, okf = fproxy.sector_average(level, lines, bins, hws)
    T.check_close(okf, okr, what="sector average ok flags")
    T.check_close(pf, pr, atol=STAGE_RTOL * _scale(a[v], b[v]),
                  mask=np.broadcast_to(okr[:, None], pr.shape), what="sector averages")


@given(g=small_gbuffers, alpha=alphas, data=st.data())
def test_build_proxy_end_points(g, alpha, data):
    """The whole proxy of one orientation (every LOD level with running sums): the end
    points ``S`` (one view: highest points; two views: support-line intersections)."""
    s = data.draw(T.settings(scale=T.scene_scale(g)))
    ref = rproxy.build_proxy(g, s, alpha)
    fast = fproxy.build_proxy(g, s, alpha)
    assert len(fast.levels) == len(ref.levels)
    assert fast.grid == ref.grid
    a, b, v = rproxy.line_samples(g, ref.grid)
    scale = _scale(a[v], b[v])
    for lf, lr in zip(fast.levels, ref.levels):
        _same_level(lf, lr, f"build_proxy level {lr.level}", scale)
        T.check_close(lf.counts, lr.counts, what=f"level {lr.level} counts")
        T.check_close(lf.sums, lr.sums, atol=STAGE_RTOL * scale * (lr.valid.shape[0] + 1),
                      what=f"level {lr.level} running sums")


@given(cam_shape=st.tuples(st.integers(4, 64), st.integers(4, 64)).flatmap(
           lambda sh: st.tuples(T.cameras(sh), st.just(sh))),
       n=st.sampled_from([4, 6, 8, 12, 16, 32]), seed=st.integers(0, 2 ** 32 - 1))
def test_slice_weights(cam_shape, n, seed):
    cam, (h, w) = cam_shape
    rng = np.random.default_rng(seed)
    u = rng.uniform(-0.5 * w, 1.5 * w, 50)
    v = rng.uniform(-0.5 * h, 1.5 * h, 50)
    ref = rslices.slice_weights(cam, u, v, n)
    fast = fslices.slice_weights(cam, u, v, n)
    T.check_close(fast, ref, atol=WEIGHT_ATOL, what="slice weights")
    T.check_slice_weights(ref)
    T.check_slice_weights(fast)


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse", "dense"])
@given(case=T.ao_cases())
def test_ao_per_pixel(method, case):
    g, s = case
    ref = rcombine.ambient_obscurance(g, s, method=method)
    fast = fcombine.ambient_obscurance(g, s, method=method)
    T.check_close(fast.sky, ref.sky, what="sky mask")
    atol = PROXY_AO_ATOL if method in ("ssffao", "mipmap") else T.AO_ATOL
    T.check_close(fast.obscurance, ref.obscurance, atol=atol,
                  what=f"{method}: fast vs reference AO")
    T.check_close(fast.far, ref.far, atol=atol, what=f"{method}: fast vs reference far")
