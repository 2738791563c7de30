"""The fast path's skips against the reference's slow predicates
(:mod:`ssffao.reference.skips`): what each skip leaves out, enumerated by brute force, is
work that cannot change the result.

Unlike skips-on == skips-off (``test_prop_skips.py``), which passes whenever the skipped
work happens not to matter on the drawn scene, these check the skip's bound itself on
every receiver: the sky ranges hold every step with data, and from the reach distances on
no view ray the march could still meet is within the falloff's support.

The own-line distance is tight (the predicate fails just short of it); the window
distance is conservative (bins are whole, and its bound covers the widest window), so
a planted bound must be well short of it to fail: 0.6 times it fails these draws.
"""

import math

import numpy as np
from hypothesis import given, settings as hsettings, strategies as st

from ssffao import testing as T
from fast_stages import reach_distances
from ssffao.fast.skips import sky_ranges
from ssffao.reference import skips as RS
from ssffao.reference.proxy import build_proxy, sweep_grid
from ssffao.reference.slices import directions

FINITE = ("constant", "linear", "smoothstep")


@given(g=T.gbuffers(inner=(8, 40), guard=(0, 6)), alpha=st.floats(0.0, math.pi,
                                                                    exclude_max=True))
def test_sky_ranges_hold_every_step_with_data(g, alpha):
    grid = sweep_grid(g.shape, alpha)
    lo, hi = sky_ranges(grid, g.depth)
    data = RS.steps_with_data(g, grid)
    m = grid.m0 + np.arange(grid.n_steps)[None, :]
    outside = (m < lo[:, None]) | (m >= hi[:, None])
    bad = np.argwhere(data & outside)
    assert not len(bad), (f"{len(bad)} steps with data left out by the sky ranges, first "
                          f"(line, step) {tuple(bad[0])}")


def _reach_cases(data, inner=(8, 28)):
    g = data.draw(T.gbuffers(inner=inner, guard=(0, 4), aspect=(0.25, 4.0)))
    s = data.draw(T.settings(scale=T.scene_scale(g), radius_rel=(0.005, 0.5),
                             falloffs=FINITE, directions=(4, 8), skip_unreachable=True))
    return g, s


def _checked(rows, cols, dist, rng, n=12):
    """Up to ``n`` receivers and senses with a finite distance (the skip fires there)."""
    i, j = np.nonzero(np.isfinite(dist))
    if len(i) > n:
        pick = rng.choice(len(i), n, replace=False)
        i, j = i[pick], j[pick]
    return [(int(rows[a]), int(cols[a]), int(b), float(dist[a, b])) for a, b in zip(i, j)]


@given(data=st.data())
def test_no_view_ray_on_the_own_line_is_in_reach_past_t_reach(data):
    g, s = _reach_cases(data)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    n = s.directions
    for k in range(n // 2):
        gs, reach, rows, cols, t_reach, _ = reach_distances(g, s, k)
        for row, col, sense, r in _checked(rows, cols, t_reach, rng):
            j = k if sense == 0 else k + n // 2
            assert RS.own_line_out_of_reach(gs, s, row, col, j, reach, r), (
                f"receiver ({row}, {col}), direction {j}: a view ray of its own line past "
                f"t_reach = {r} passes within reach {reach}")


@hsettings(max_examples=15)
@given(data=st.data())
def test_nothing_a_window_reads_is_in_reach_past_r_win(data):
    g, s = _reach_cases(data, inner=(8, 22))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    n = s.directions
    for k in range(n // 2):
        gs, reach, rows, cols, _, r_win = reach_distances(g, s, k)
        checks = _checked(rows, cols, r_win, rng, n=6)
        if not checks:
            continue
        proxy = build_proxy(gs, s, directions(n)[k])
        for row, col, sense, r in checks:
            j = k if sense == 0 else k + n // 2
            assert RS.windows_out_of_reach(gs, s, proxy, row, col, j, reach, r), (
                f"receiver ({row}, {col}), direction {j}: a point a window reads past "
                f"r_win = {r} lies within reach {reach}")


def test_the_reach_predicates_are_exercised():
    """On a scene built for it the distances are finite and the predicates are tight
    enough to fail: a distance well short of the bound does not pass."""
    from ssffao.camera import PerspectiveCamera
    from ssffao.gbuffer import GBuffer
    from ssffao.settings import Settings
    cam = PerspectiveCamera.from_fov(60, 64, 32, gx=8, gy=4)
    depth = np.full((40, 80), 10.0)
    g = GBuffer(depth, cam, 8, 4)
    s = Settings(directions=8, falloff="linear", radius=3.0, b0=2, near_radius=2.0)
    gs, reach, rows, cols, t_reach, r_win = reach_distances(g, s, 0)
    assert np.isfinite(t_reach).mean() > 0.9 and np.isfinite(r_win).mean() > 0.9
    proxy = build_proxy(gs, s, 0.0)
    i = len(rows) // 2
    row, col = int(rows[i]), int(cols[i])
    assert RS.own_line_out_of_reach(gs, s, row, col, 0, reach, t_reach[i, 0])
    assert not RS.own_line_out_of_reach(gs, s, row, col, 0, reach, 0.3 * t_reach[i, 0])
    assert RS.windows_out_of_reach(gs, s, proxy, row, col, 0, reach, r_win[i, 0])
    assert not RS.windows_out_of_reach(gs, s, proxy, row, col, 0, reach, 0.0)


def test_the_window_bound_holds_where_its_lateral_term_matters():
    """A case where the window bound's lateral extent (``C`` of
    :func:`ssffao.fast.skips.reach_window`: the window's half-width at the bin centre and
    the receiver's place within its line) is a third of the distance: on the diagonal
    orientations of an anisotropic camera with a wide window, a bound without it passes
    within reach of points that some receivers' windows read (found by hypothesis with
    the term planted out; the drawn cases above rarely come this close)."""
    from ssffao.camera import PerspectiveCamera
    from ssffao.gbuffer import GBuffer
    from ssffao.settings import Settings
    cam = PerspectiveCamera(cx=4.0, cy=4.0, fx=5.671281819617709, fy=22.685127278470837)
    g = GBuffer(np.ones((8, 8), np.float32), cam, 0, 0)
    s = Settings(directions=8, b0=6, lod=False, sector_scale=1.0, lod_split=0.0,
                 near_radius=0.0, near_exact=False, near_step=0.5, falloff="constant",
                 radius=0.1, skip_sky=False)
    checked = 0
    for k in (1, 3):
        gs, reach, rows, cols, _, r_win = reach_distances(g, s, k)
        proxy = build_proxy(gs, s, directions(s.directions)[k])
        # every receiver and sense with a finite distance (no draw: n is all of them)
        for row, col, sense, r in _checked(rows, cols, r_win, None, n=r_win.size):
            j = k if sense == 0 else k + s.directions // 2
            checked += 1
            assert RS.windows_out_of_reach(gs, s, proxy, row, col, j, reach, r), (
                f"receiver ({row}, {col}), direction {j}: a point a window reads past "
                f"r_win = {r} lies within reach {reach}")
    assert checked > 200
