"""Each stage of the NumPy reference against what it must do."""

import math

import numpy as np
import pytest

from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.falloff import make_falloff
from ssffao.gbuffer import GBuffer
from ssffao.reference import proxy as P
from ssffao.reference.combine import ambient_obscurance
from ssffao.reference.dense import march_samples, march_stencil, start_state
from ssffao.reference.mipmap import depth_pyramid, sample_pyramid
from ssffao.reference.nearfield import near_field_limit
from ssffao.reference.receivers import receivers
from ssffao.reference.schedule import FarSchedule, near_field_end, sector_half_width
from ssffao.reference.slices import (HorizonState, directions, horizon_update, obscurance,
                                     occluded_measure, receiver_frame, slice_weights,
                                     tangent_angle)
from ssffao.settings import Settings
from ssffao.testing import ortho_profile
from synthetic import plane_gbuffer

# -- stage 2: slices ------------------------------------------------------------------


@pytest.mark.parametrize("n", [4, 8, 16, 32, 64])
def test_slice_weights_sum_to_the_full_circle(n, rng):
    cam = PerspectiveCamera.from_fov(62, 320, 180, gx=32, gy=18)
    u = rng.uniform(0, 384, 200)
    v = rng.uniform(0, 216, 200)
    w = slice_weights(cam, u, v, n)
    np.testing.assert_allclose(w.sum(axis=0), 2 * np.pi, rtol=1e-12)
    assert np.all(w > 0)
    centre = slice_weights(cam, cam.cx, cam.cy, n)
    np.testing.assert_allclose(centre, 2 * np.pi / n, rtol=1e-9)


def _full_occlusion(cam, u, v, normal, n):
    """A for F = 1 with every half-slice occluded from the tangent plane up to V."""
    total = np.zeros(len(u))
    for j, alpha in enumerate(directions(n)):
        _, _, _, c, s = receiver_frame(cam, alpha, u, v, np.ones(len(u)), normal)
        total += slice_weights(cam, u, v, n)[j] * occluded_measure(0.0, tangent_angle(c, s),
                                                                   c, s)
    return total / np.pi


@pytest.mark.parametrize("n", [16, 32])
def test_a_fully_occluded_hemisphere_gives_one(n, rng):
    cam = PerspectiveCamera.from_fov(62, 320, 180)
    u = rng.uniform(0, 320, 300)
    v = rng.uniform(0, 180, 300)
    view = cam.view_dirs(u, v)
    normal = view + rng.normal(scale=0.4, size=view.shape)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    normal[np.sum(normal * view, axis=1) < 0.2] = view[np.sum(normal * view, axis=1) < 0.2]
    a = _full_occlusion(cam, u, v, normal, n)
    np.testing.assert_allclose(a, 1.0, atol=0.02 if n == 16 else 0.006)


def test_weights_by_screen_angle_alone_would_be_wrong():
    """Equal screen angles are not equal azimuths off-centre: with pi/K per
    slice, a fully occluded hemisphere at the corner of a 62-degree view is far from 1."""
    cam = PerspectiveCamera.from_fov(62, 320, 180)
    u, v = np.array([2.0]), np.array([2.0])
    n = 16
    normal = np.array([[0.0, 0.0, 1.0]])      # a wall facing the camera's axis
    exact = slice_weights(cam, u, v, n)
    uniform = np.full_like(exact, 2 * np.pi / n)
    full = []
    for weights in (exact, uniform):
        tot = 0.0
        for j, alpha in enumerate(directions(n)):
            _, _, _, c, s = receiver_frame(cam, alpha, u, v, np.ones(1), normal)
            tot += weights[j] * occluded_measure(0.0, tangent_angle(c, s), c, s)
        full.append(float(tot[0] / np.pi))
    assert abs(full[0] - 1) < 0.005          # measured 0.998
    assert abs(full[1] - 1) > 0.05           # measured 0.925


def test_open_hemisphere_and_one_raise():
    cam = PerspectiveCamera(100, 100, 50, 50)
    u, v = np.array([50.0]), np.array([50.0])
    normal = np.array([[0.0, 0.0, 1.0]])
    state = HorizonState(*receiver_frame(cam, 0.0, u, v, np.array([5.0]), normal))
    assert state.integral[0] == 0.0
    np.testing.assert_allclose(state.theta, np.pi / 2)
    # a sample straight above the tangent at 45 degrees with F = 1
    f = make_falloff("constant", 1e9)
    p = state.p[0]
    s45 = p + 1.0 * (state.v[0] + state.t[0]) / np.sqrt(2)
    horizon_update(state, s45[None], np.array([True]), f)
    np.testing.assert_allclose(state.theta, np.pi / 4)
    np.testing.assert_allclose(state.integral, occluded_measure(np.pi / 4, np.pi / 2, 1.0, 0.0))
    # a lower sample changes nothing
    before = state.integral.copy()
    horizon_update(state, (p + state.t[0])[None], np.array([True]), f)
    np.testing.assert_array_equal(state.integral, before)


# -- the dense march ------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, 0.3, np.pi / 4, 2.0, 3.5, 5.9])
def test_exact_march_samples_lie_on_triangle_edges(alpha):
    s = Settings(near_radius=16)
    t, kinds = march_samples(alpha, 30.0, s)
    assert np.all(np.diff(t) > 0) and t[-1] < 30
    x, y = t * np.cos(alpha), t * np.sin(alpha)
    exact = t <= 16
    on_edge = ((np.abs(x - np.round(x)) < 1e-9) | (np.abs(y - np.round(y)) < 1e-9)
               | (np.abs((x - y) - np.round(x - y)) < 1e-9))
    assert np.all(on_edge[exact])
    dr, dc, w = march_stencil(alpha, t, kinds)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    assert np.all(w >= -1e-12)


def test_stencil_reads_the_same_sheet_as_the_sampler(rng):
    from ssffao.geometry import sample_sheet, sheet_param
    from ssffao.reference.dense import sample_at_offsets
    cam = PerspectiveCamera(40, 40, 16, 16)
    d = rng.uniform(1, 3, (32, 32))
    q = sheet_param(d, cam)
    rows, cols = np.array([15]), np.array([14])
    for alpha in (0.2, 1.3, 4.0):
        t, kinds = march_samples(alpha, 12.0, Settings(near_radius=12))
        dr, dc, w = march_stencil(alpha, t, kinds)
        for i in range(len(t)):
            qs, valid, inside = sample_at_offsets(q, rows, cols, dr[i], dc[i], w[i])
            u = cols + 0.5 + t[i] * np.cos(alpha)
            v = rows + 0.5 + t[i] * np.sin(alpha)
            assert valid[0] and inside[0]
            np.testing.assert_allclose(1 / qs, sample_sheet(d, cam, u, v), rtol=1e-12)


# -- stage 3: near field --------------------------------------------------------------


def test_near_field_ends_at_the_first_bin_boundary_past_the_radius():
    assert near_field_end(3.5, 1, 16, 10) == 20
    assert near_field_end(3.5, -1, 16, 10) == -20
    assert near_field_end(4.0, 1, 16, 10) == 20
    assert near_field_end(24.0, 1, 16, 10) == 40
    g = plane_gbuffer((0, 0, 1), inner=(40, 30), guard=(5, 5))
    rec = receivers(g)
    lim = near_field_limit(g, rec, 0, Settings(near_radius=16))
    assert np.all((lim >= 16) & (lim < 26))


# -- stage 4: proxy -------------------------------------------------------------------


def _stepped_gbuffer(rng, sky=True):
    cam = PerspectiveCamera.from_fov(60, 48, 36, gx=6, gy=4)
    d = np.repeat(np.repeat(rng.uniform(2, 6, (11, 15)), 4, 0), 4, 1)[:44, :60]
    if sky:
        d[:6, 20:34] = np.inf
    return GBuffer(d, cam, 6, 4)


def test_sweep_grid_covers_the_buffer_and_axis_lines_hit_pixel_centres(rng):
    g = _stepped_gbuffer(rng, sky=False)
    grid = P.sweep_grid(g.shape, 0.0)
    assert grid.n_lines == 44 and grid.m0 == 0 and grid.n_steps == 60
    a, b, valid = P.line_samples(g, grid)
    # alpha = 0: line l runs through row l, step m through column m
    assert valid.all()
    np.testing.assert_allclose(b, g.depth * np.sqrt(1 + (g.camera.ray_xy(
        *g.camera.pixel_grid(*g.shape))[1]) ** 2), rtol=1e-12)
    for alpha in directions(16)[:8]:
        grid = P.sweep_grid(g.shape, alpha)
        u, v = g.camera.pixel_grid(*g.shape)
        s, i = grid.coords(u, v)
        lines = np.floor(i) - grid.line0
        assert lines.min() >= 0 and lines.max() < grid.n_lines
        assert np.floor(s).min() >= grid.m0 and np.floor(s).max() < grid.m0 + grid.n_steps


@pytest.mark.parametrize("views", [1, 2])
def test_bins_hold_the_highest_point_and_lod_maxes(views, rng):
    g = _stepped_gbuffer(rng)
    s = Settings(b0=5, views=views)
    prox = P.build_proxy(g, s, 0.4)
    a, b, valid = P.line_samples(g, prox.grid)
    lv0 = prox.levels[0]
    tilt = math.radians(s.view_tilt_deg)
    for li in range(0, prox.grid.n_lines, 7):
        for k in range(lv0.n_bins):
            m = (lv0.k0 + k) * 5 + np.arange(5) - prox.grid.m0
            m = m[(m >= 0) & (m < prox.grid.n_steps)]
            ok = valid[li, m]
            assert lv0.valid[li, k] == ok.any()
            if not ok.any():
                continue
            if views == 1:
                j = np.argmin(np.where(ok, b[li, m], np.inf))
                np.testing.assert_allclose(lv0.points[li, k], [a[li, m[j]], b[li, m[j]]])
            else:
                proj = a[li, m] * np.sin(tilt) - b[li, m] * np.cos(tilt)
                np.testing.assert_allclose(lv0.support[li, k, 0], proj[ok].max())
                # the end point is at least as high as every sample
                assert lv0.points[li, k, 1] <= b[li, m][ok].min() + 1e-9
    for fine, coarse in zip(prox.levels[:-1], prox.levels[1:]):
        for k in range(coarse.n_bins):
            kids = [2 * (coarse.k0 + k) + c - fine.k0 for c in (0, 1)]
            kids = [x for x in kids if 0 <= x < fine.n_bins]
            has = fine.valid[:, kids].any(axis=1)
            np.testing.assert_array_equal(coarse.valid[:, k], has)
            fb = np.where(fine.valid[:, kids], fine.points[:, kids, 1], np.inf).min(axis=1)
            assert np.all(coarse.points[has, k, 1] <= fb[has] + 1e-9)


@pytest.mark.parametrize("views", [1, 2])
@pytest.mark.parametrize("alpha", [0.0, 0.4, 2.0, 2.5])   # 2.0: an odd first bin at B0 = 5
def test_halving_b0_adds_a_finer_level_below_the_same_bins(rng, views, alpha):
    """Level ``l + 1`` of a proxy with ``B0 = 5`` is level ``l`` of one with ``B0 = 10``:
    the same bins hold the same maxima (one view) or supports (two views), so the default
    ``b0`` 5 changes only what lies below the paper's bins (docs/ALGORITHM.md, Settings)."""
    g = _stepped_gbuffer(rng)
    fine = P.build_proxy(g, Settings(b0=5, views=views), alpha).levels
    paper = P.build_proxy(g, Settings(b0=10, views=views), alpha).levels
    assert len(fine) >= len(paper)
    for lv, (f, p) in enumerate(zip(fine[1:], paper)):
        assert (f.size, f.k0, f.n_bins) == (p.size, p.k0, p.n_bins), lv
        np.testing.assert_array_equal(f.valid, p.valid)
        np.testing.assert_array_equal(f.points, p.points)
        if views == 2:
            np.testing.assert_array_equal(f.support, p.support)
        np.testing.assert_allclose(f.sums, p.sums, rtol=1e-12, atol=1e-12)


def test_running_sums_and_the_centred_shrinking_window(rng):
    g = _stepped_gbuffer(rng)
    prox = P.build_proxy(g, Settings(b0=4), 0.0)
    lv = prox.levels[0]
    nl = lv.valid.shape[0]
    for k in range(0, lv.n_bins, 3):
        for i0, i1 in ((0, nl), (3, 9), (10, 11)):
            if lv.valid[i0:i1, k].all():
                mean = lv.points[i0:i1, k].mean(axis=0)
                got = (lv.sums[i1, k] - lv.sums[i0, k]) / (i1 - i0)
                np.testing.assert_allclose(got, mean, rtol=1e-12)
    # sky at rows 0..5, columns 20..33: a window at row 7 must shrink to stay valid
    k = 24 // 4 - lv.k0
    pts, ok = P.sector_average(lv, np.array([7]), np.array([k]), np.array([5]))
    assert ok[0]
    np.testing.assert_allclose(pts[0], lv.points[6:9, k].mean(axis=0))   # h shrinks to 1
    _, ok = P.sector_average(lv, np.array([3]), np.array([k]), np.array([2]))
    assert not ok[0]                                                      # own line is sky
    pts, ok = P.sector_average(lv, np.array([0]), np.array([1]), np.array([4]))
    np.testing.assert_allclose(pts[0], lv.points[0, 1])                 # buffer edge: h = 0


# -- stage 5: far field ---------------------------------------------------------------


@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_far_field_with_unit_bins_reduces_to_the_dense_estimator(cam_kind, rng):
    """B0 = 1, one view, no sector averaging, no LOD, no near field, axis directions:
    the far field's bins are the sheet's own samples on the receiver's line (over random
    buffers and settings: tests/property/test_prop_known.py)."""
    if cam_kind == "perspective":
        cam = PerspectiveCamera.from_fov(60, 24, 20, gx=4, gy=4)
    else:
        cam = OrthographicCamera(0.1, 0.1, 16, 14)
    d = 3 + np.sin(np.arange(32)[None, :] / 3.0) * np.cos(np.arange(28)[:, None] / 4.0)
    d = d + rng.uniform(0, 0.3, d.shape)
    g = GBuffer(d, cam, 4, 4)
    s = Settings(directions=4, b0=1, views=1, lod=False, sector_scale=0.0, near_radius=0.0,
                 near_exact=False, radius=2.0)
    dense = ambient_obscurance(g, s, method="dense").obscurance
    ours = ambient_obscurance(g, s, method="ssffao").obscurance
    np.testing.assert_allclose(ours, dense, atol=1e-12)


def test_far_schedule_levels_rise_only_at_aligned_boundaries():
    s = Settings(directions=16, b0=10, near_radius=16)
    sched = FarSchedule(np.array([3.5, -40.2]), 1, s, 8)
    seen = []
    for _ in range(20):
        active, level, k, s_c, r, size = sched.step()
        seen.append((level.copy(), k.copy(), size.copy()))
    for rec in range(2):
        prev_end = None
        for level, k, size in seen:
            start = k[rec] * size[rec]
            if prev_end is not None:
                assert start == prev_end            # no gaps, no overlaps
            prev_end = start + size[rec]
        levels = [lv[rec] for lv, _, _ in seen]
        assert levels == sorted(levels) and levels[-1] > 0
    assert sector_half_width(0.0, s) == 0
    assert sector_half_width(100.0, s) == round((s.sector_scale * 2 * np.pi * 100 / 16 - 1) / 2)


# -- stage 6 and baselines -------------------------------------------------------------


def test_sky_is_not_a_receiver(rng):
    """The receivers are exactly the inner pixels of finite depth (a sky pixel is never
    marched from), ``sky`` marks the others, and the output there is 0 by the scatter's
    fill, not by a march's result."""
    from ssffao.reference.receivers import receivers
    g = _stepped_gbuffer(rng)
    rec = receivers(g)
    inner = g.depth[g.inner]
    assert (~np.isfinite(inner)).any()
    assert np.isfinite(g.depth[rec.rows, rec.cols]).all()
    assert (g.gy <= rec.rows).all() and (rec.rows < g.shape[0] - g.gy).all()
    assert (g.gx <= rec.cols).all() and (rec.cols < g.shape[1] - g.gx).all()
    assert len(rec) == int(np.isfinite(inner).sum())
    assert len(set(zip(rec.rows.tolist(), rec.cols.tolist()))) == len(rec)
    res = ambient_obscurance(g, Settings(radius=2.0))
    np.testing.assert_array_equal(res.sky, ~np.isfinite(inner))
    assert np.all(res.obscurance[res.sky] == 0) and np.all(np.isfinite(res.obscurance))


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse", "dense"])
def test_sky_is_not_an_occluder(method):
    """A square of sky cut out of a flat floor occludes nothing: every floor pixel keeps
    the obscurance of the whole floor (0: nothing rises above a plane seen head-on). Were
    sky read as a surface nearer than the floor (a sentinel such as 0 or -1 taken for a
    depth), the pixels around the hole would see a wall. (Planted as sky ``q = 0.01`` in
    the reference's dense march, four methods fail; ``q = +1`` does not, because the scene
    is at unit scale by then and depth 1 lies behind the floor: a pit, not a wall.)"""
    floor = ortho_profile(lambda x: np.zeros_like(x), width=41, height=41)
    d = floor.depth.copy()
    d[14:27, 14:27] = np.inf
    holed = GBuffer(d, floor.camera, floor.gx, floor.gy)
    # F = 1: an occluder counts at any distance, so a sentinel depth far off is seen too
    s = Settings(radius=8.0, falloff="constant", directions=8)
    whole = ambient_obscurance(floor, s, method=method).obscurance
    res = ambient_obscurance(holed, s, method=method)
    assert res.sky.sum() == 13 * 13
    np.testing.assert_allclose(whole, 0.0, atol=1e-12)
    np.testing.assert_allclose(res.obscurance[~res.sky], whole[~res.sky], atol=1e-12)


def test_far_only_and_near_plus_far():
    g = ortho_profile(lambda x: np.where(np.abs(x) > 12, 20.0, 0.0), width=61, height=21)
    s = Settings(radius=40.0, falloff="linear", directions=8)
    full = ambient_obscurance(g, s)
    far_only = ambient_obscurance(g, s.replace(far_only=True))
    centre = full.obscurance[10, 30]
    assert 0 < far_only.obscurance[10, 30] <= centre + 1e-12
    np.testing.assert_allclose(far_only.far, far_only.obscurance)
    assert np.all(full.far <= full.obscurance + 1e-12)


def test_mipmap_pyramid_averages_non_sky_texels():
    d = np.array([[1.0, 3.0, 5.0], [np.inf, 5.0, 7.0]])
    pyr = depth_pyramid(d)
    np.testing.assert_allclose(pyr[1][0], [[3.0, 6.0]])
    assert pyr[-1][0].shape == (1, 1)
    np.testing.assert_allclose(sample_pyramid(pyr, 0, 0.5, 0.5), 1.0)
    assert np.isinf(sample_pyramid(pyr, 0, 0.5, 1.5))
    np.testing.assert_allclose(sample_pyramid(pyr, 1, 1.0, 1.0), 3.0)


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse", "dense"])
def test_every_method_sees_a_trench(method):
    g = ortho_profile(lambda x: np.where(np.abs(x) < 5, 0.0, 10.0), width=41, height=25)
    a = ambient_obscurance(g, Settings(radius=8.0, directions=8), method=method).obscurance
    assert a[12, 20] > 0.1                      # the trench floor is occluded
    assert a[12, 2] < a[12, 20]                 # the ground beside it much less


# -- stage 5: the split of coarse bins at depth jumps -----------------------------------


def _columns_gbuffer():
    """Perspective buffer: a far wall (depth 9) with near columns (depth 2) in front."""
    cam = PerspectiveCamera.from_fov(60, 160, 90, gx=16, gy=9)
    depth = np.full((108, 192), 9.0)
    for c0 in range(20, 192, 37):
        depth[:, c0:c0 + 6] = 2.0
    return GBuffer(depth, cam, gx=16, gy=9)


@pytest.mark.parametrize("sigma_j", [0, 8])          # alpha = 0 (sigma +1) and its opposite
def test_split_bins_partition_each_bin_at_depth_jumps(sigma_j):
    from ssffao.reference.farfield import split_bins
    from ssffao.reference.slices import orientation_of
    g = _columns_gbuffer()
    s = Settings(directions=16, b0=4, near_radius=4.0, radius=3.0)
    k_or, sigma = orientation_of(sigma_j, s.directions)
    proxy = P.build_proxy(g, s, directions(s.directions)[k_or])
    rng = np.random.default_rng(1)
    n = 400
    u = rng.uniform(20, 172, n)
    v = rng.uniform(10, 98, n)
    s_p, i_p = proxy.grid.coords(u, v)
    line = np.floor(i_p).astype(np.int64) - proxy.grid.line0
    level = rng.integers(1, len(proxy.levels), n)
    size = s.b0 * 2 ** level
    # bins 2 .. 5 bins ahead of the receiver, inside the grid
    k = np.floor(s_p / size).astype(np.int64) + sigma * rng.integers(2, 6, n)
    take = np.array([0 <= kk - proxy.levels[lv].k0 < proxy.levels[lv].n_bins
                     for kk, lv in zip(k, level)])
    leaves = split_bins(proxy, line, level, k, s_p, sigma, s, take)
    parts = [[] for _ in range(n)]
    for has, lev, kt in leaves:
        assert not np.any(has & ~take)
        for i in np.nonzero(has)[0]:
            parts[i].append((lev[i], kt[i]))
    n_split = 0
    for i in np.nonzero(take)[0]:
        steps = [(kt * s.b0 * 2 ** lv, (kt + 1) * s.b0 * 2 ** lv) for lv, kt in parts[i]]
        if sigma < 0:
            steps = [(-b, -a) for a, b in steps]
        # the leaves tile the bin exactly, in march order
        lo, hi = k[i] * size[i], (k[i] + 1) * size[i]
        assert steps[0][0] == (lo if sigma > 0 else -hi)
        assert all(a[1] == b[0] for a, b in zip(steps, steps[1:]))
        assert steps[-1][1] == (hi if sigma > 0 else -lo)
        n_split += len(parts[i]) > 1
        # a coarse leaf is not split: its halves do not differ by more than lod_split
        for lv, kt in parts[i]:
            if lv == 0:
                continue
            fine = proxy.levels[lv - 1]
            half = s.b0 * 2.0 ** (lv - 1)
            d = []
            for child in (2 * kt, 2 * kt + 1):
                r = abs((child + 0.5) * half - s_p[i])
                pts, ok = P.sector_average(fine, line[i:i + 1], np.array([child - fine.k0]),
                                           sector_half_width(r, s))
                d.append(pts[0, 1] if ok[0] else np.nan)
            assert not (max(d) > s.lod_split * min(d))
    assert n_split > 20                          # the columns make bins split
    # without the split, or without LOD, every bin is its own leaf
    for off in (s.replace(lod_split=0.0), s.replace(lod=False)):
        (has, lev, kt), = split_bins(proxy, line, level, k, s_p, sigma, off, take)
        np.testing.assert_array_equal(has, take)
        np.testing.assert_array_equal(lev[take], level[take])
        np.testing.assert_array_equal(kt[take], k[take])


def test_the_split_changes_the_far_field_only_at_depth_jumps():
    """Columns in front of a wall: the split lightens the far field; on a plane (no jump
    of 1.2x between half-bins) it changes nothing."""
    g = _columns_gbuffer()
    s = Settings(directions=8, b0=4, near_radius=4.0, radius=3.0)
    on = ambient_obscurance(g, s).far
    off = ambient_obscurance(g, s.replace(lod_split=0.0)).far
    assert np.nanmax(np.abs(on - off)) > 1e-3
    plane = plane_gbuffer(np.array([0.0, 0.3, 1.0]) / math.hypot(0.3, 1.0), inner=(64, 36),
                          guard=(8, 6))
    sp = Settings(directions=8, b0=2, near_radius=2.0, radius=1.0)
    np.testing.assert_array_equal(ambient_obscurance(plane, sp).far,
                                  ambient_obscurance(plane, sp.replace(lod_split=0.0)).far)
