"""The split-test skip: the fast far field leaves out the depth-jump split test of a bin
whose proxy entry ``no_split`` proves it false (:func:`ssffao.fast.proxy._split_flags`).
Two claims make that exact, each checked here without the skip's own arithmetic:

* ``split_windows`` bounds the sector windows the test can use at each level: the
  reference schedule (:class:`ssffao.reference.schedule.FarSchedule`) never takes a bin
  whose far half's window is wider;
* every window half-width below a bin's ``no_split`` gives a false test, computed by
  the reference's own sector averages (:func:`ssffao.reference.proxy.sector_average`) on
  the reference's proxy.

Fast == reference over the property suite checks the end result; these check the bounds
themselves on every bin, so a bound that is wrong only on scenes the suite does not draw
still fails here.
"""

import math

import numpy as np
from hypothesis import given, settings as hsettings, strategies as st

from ssffao import testing as T
from ssffao.camera import PerspectiveCamera
from ssffao.fast.constants import M_SSFFAO, march_constants
from ssffao.fast.proxy import _build, build_packed
from ssffao.gbuffer import GBuffer
from ssffao.fast.schedule import split_windows
from ssffao.reference.proxy import build_proxy, n_levels, sector_average, sweep_grid
from ssffao.reference.schedule import FarSchedule, sector_half_width
from ssffao.settings import Settings


def _windows(s: Settings, levels: int):
    """The windows the fast path's proxy uses (as ``build_packed`` computes them)."""
    mc = march_constants(s, M_SSFFAO, levels, math.inf)
    return split_windows(mc.b0, mc.near_radius, mc.ratio, mc.hw_scale, levels)


@given(b0=st.integers(1, 16), near=st.floats(0.0, 40.0), spacing=st.floats(0.25, 8.0),
       scale=st.floats(0.0, 2.0), n=st.sampled_from([4, 8, 16, 32]),
       levels=st.integers(2, 10), sigma=st.sampled_from([1, -1]),
       s_p=st.floats(-500.0, 500.0))
def test_split_windows_bound_the_schedule(b0, near, spacing, scale, n, levels, sigma, s_p):
    s = Settings(b0=b0, near_radius=near, far_spacing=spacing, sector_scale=scale,
                 directions=n)
    h_cap = _windows(s, levels)
    assert h_cap[-1] == -1 and (h_cap[:-1] >= 0).all()
    sched = FarSchedule(np.array([s_p]), sigma, s, levels)
    reach = 4 * (b0 << levels) + near + 64      # past where the last level begins
    while True:
        _, level, _, _, r, size = sched.step()
        lv = int(level[0])
        if lv == levels - 1 or r[0] > reach:
            break
        if lv > 0:
            # the far half's centre is a quarter of the bin beyond the bin's centre
            h = int(sector_half_width(r[0] + size[0] / 4, s))
            assert h <= h_cap[lv], (f"level {lv} bin at distance {r[0]:.3f}: its far half's "
                                    f"window {h} lines exceeds the bound {h_cap[lv]}")


@hsettings(max_examples=25)
@given(g=T.gbuffers(inner=(10, 36), guard=(0, 4)), alpha=st.floats(0.0, math.pi,
                                                                    exclude_max=True),
       b0=st.integers(1, 6), split=st.floats(1.01, 2.0), scale=st.floats(0.05, 1.0))
def test_no_split_entries_only_prove_false_tests(g, alpha, b0, split, scale):
    s = Settings(b0=b0, lod_split=split, sector_scale=scale, directions=8)
    levels = n_levels(g.shape, b0)
    grid = sweep_grid(g.shape, alpha)
    _, (data, data_off, nb, k0, flags) = build_packed(g, s, grid, levels)
    proxy = build_proxy(g, s, alpha)
    nl = grid.n_lines
    h_cap = _windows(s, levels)
    proven = 0
    for lv in range(1, levels):
        v = flags[data_off[lv]:data_off[lv] + nb[lv] * (nl + 1)].reshape(nl + 1, nb[lv])[:-1]
        assert v.max(initial=0) <= (254 if h_cap[lv] < 0 else h_cap[lv]) + 1
        fine = proxy.levels[lv - 1]
        for line, k in zip(*np.nonzero(v)):
            hs = np.arange(int(v[line, k]))
            proven += len(hs)
            big = 2 * (int(k) + int(k0[lv]))            # absolute index of the first half
            pts, ok = [], []
            for c in (0, 1):
                kc = big + c - fine.k0
                if not 0 <= kc < fine.valid.shape[1]:
                    break
                p, o = sector_average(fine, np.full(len(hs), line), np.full(len(hs), kc), hs)
                pts.append(p[:, 1])
                ok.append(o)
            else:
                hi, lo = np.maximum(*pts), np.minimum(*pts)
                wrong = ok[0] & ok[1] & (hi > split * lo)
                assert not wrong.any(), (
                    f"level {lv}, line {line}, bin {k}: no_split = {v[line, k]} but the "
                    f"split test is true at half-width {int(hs[wrong][0])}")
    # the skip fires on these draws (a bound that proves nothing would pass the loop)
    if g.depth[np.isfinite(g.depth)].size > 0.9 * g.depth.size and levels > 2:
        assert proven > 0


def _search_from_zero(points, valid, off, nb, k0, nl, lv, k, cap, split):
    """The docstring's definition of ``no_split``, searched from ``h = 0`` for every line
    (the kernel starts each line where the previous one stopped and reads sparse tables)."""
    u = 2.0 ** -53
    lo, hi = np.full(nl, np.inf), np.full(nl, -np.inf)
    total = 0.0
    child = 2 * (k + k0[lv]) - k0[lv - 1]
    for c in (0, 1):
        kc = child + c
        if 0 <= kc < nb[lv - 1]:
            col = off[lv - 1] + kc
            for i in range(nl):
                if valid[i, col]:
                    b = points[i, col, 1]
                    lo[i], hi[i] = min(lo[i], b), max(hi[i], b)
                    total += abs(b)
    delta = (2.1 * nl + 4.0) * u * total
    out = np.empty(nl, np.int64)
    for i in range(nl):
        v = 0
        while v <= cap:
            w = slice(max(i - v, 0), min(i + v, nl - 1) + 1)
            m, mx = lo[w].min(), hi[w].max()
            if not (m > delta and mx + delta <= split * (m - delta) * (1.0 - 4.0 * u)):
                break
            v += 1
        out[i] = v
    return out


@hsettings(max_examples=20)
@given(g=T.gbuffers(inner=(10, 40), guard=(0, 4)), alpha=st.floats(0.0, math.pi,
                                                                    exclude_max=True),
       b0=st.integers(1, 4), split=st.floats(1.01, 2.0), scale=st.floats(0.05, 2.0))
def test_no_split_is_the_search_from_zero(g, alpha, b0, split, scale):
    """Exactness: each entry is the first half-width whose window is not proven, as a
    search from 0 finds it (a kernel that proves too little passes the soundness test
    above and only loses skips; this catches it)."""
    s = Settings(b0=b0, lod_split=split, sector_scale=scale, directions=8)
    levels = n_levels(g.shape, b0)
    grid = sweep_grid(g.shape, alpha)
    _, (_, data_off, nb, k0, flags) = build_packed(g, s, grid, levels)
    off, _, _, points, valid, _ = _build(g, s, grid, levels, None)    # the same layout
    nl = grid.n_lines
    h_cap = _windows(s, levels)
    for lv in range(1, levels):
        cap = 254 if h_cap[lv] < 0 else min(int(h_cap[lv]), 254)
        v = flags[data_off[lv]:data_off[lv] + nb[lv] * (nl + 1)].reshape(nl + 1, nb[lv])[:-1]
        for k in range(nb[lv]):
            want = _search_from_zero(points, valid, off, nb, k0, nl, lv, k, cap, split)
            np.testing.assert_array_equal(v[:, k], want, err_msg=f"level {lv}, bin {k}")


def _entries(g, s, lv):
    levels = n_levels(g.shape, s.b0)
    grid = sweep_grid(g.shape, 0.0)
    _, (data, data_off, nb, k0, flags) = build_packed(g, s, grid, levels)
    nl = grid.n_lines
    rows = slice(data_off[lv], data_off[lv] + nb[lv] * (nl + 1))
    v = flags[rows].reshape(nl + 1, nb[lv])[:-1]
    has = data[rows].reshape(nl + 1, nb[lv], 4)[:-1, :, 3] >= 0
    return v, has, int(k0[lv])


def test_no_split_is_set_on_a_wall_and_not_across_a_depth_jump():
    """Positive control: on a fronto-parallel wall every window of every bin below the last
    level is proven (``b`` varies across lines by less than the split ratio); where a
    level-1 bin's halves straddle a step to twice the depth, none is."""
    cam = PerspectiveCamera(fx=40.0, fy=40.0, cx=24.0, cy=12.0)
    depth = np.full((24, 48), 4.0)
    s = Settings(b0=2, lod_split=1.2, directions=8)
    levels = n_levels(depth.shape, s.b0)
    h_cap = _windows(s, levels)
    for lv in range(1, levels - 1):
        v, has, _ = _entries(GBuffer(depth, cam), s, lv)
        assert has.any() and (v[has] == h_cap[lv] + 1).all(), lv
    depth[:, 26:] = 8.0          # the level-1 bin of columns 24-27: halves 24-25 and 26-27
    v, has, k0 = _entries(GBuffer(depth, cam), s, 1)
    assert has[:, 24 // 4 - k0].all() and (v[:, 24 // 4 - k0] == 0).all()
    assert (v[:, 20 // 4 - k0] > 0).all()        # its neighbour stays proven
