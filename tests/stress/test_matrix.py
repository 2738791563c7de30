"""The stability matrix (tests/stress/matrix.py): every cell's cases give a finite
obscurance in [0, 1], fast == reference where the reference runs, the same AO as the
scene they rescale or re-encode, no occlusion on planes, or a clear error.

``SSFFAO_STRESS=nightly python -m pytest tests/stress/test_matrix.py`` runs the larger
profile (bigger buffers, more seeds, every method; the 4K buffer); the default profile
keeps the suite's time. docs/stability.md has the ranges and the worst deviations
measured (``python benchmarks/stability_matrix.py``).
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.falloff import FALLOFF_NAMES
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings

from . import matrix as M


@pytest.mark.parametrize("cell", list(M.CELLS))
def test_cell(cell):
    m = M.run_cell(cell)
    assert m.cases > 0
    assert 0.0 <= m.ao_min <= m.ao_max <= 1.0


def test_the_checks_can_fail():
    """The case runner catches what it is for: a deviation from the reference, a changed
    scaled result, occlusion on a plane, a missing or wrong error."""
    g = GBuffer(M.bumpy(6, 8), M.perspective(6, 8))
    s = M.small_settings()

    def run(*cases):
        m = M.Measured("planted")
        results = {}
        for c in cases:
            M.run_case(c, results, m)
        return m
    with pytest.raises(AssertionError, match="differs from 'base'"):
        run(M.Case("base", lambda: (g, s)),
            M.Case("moved", lambda: (GBuffer(g.depth * 1.01, g.camera), s), reference=False,
                   same_as="base"))
    with pytest.raises(AssertionError, match="plane receives"):
        run(M.Case("not a plane", lambda: (g, s), plane_tol=1e-9, reference=False))
    with pytest.raises(AssertionError, match="expected ValueError"):
        run(M.Case("no error", lambda: (g, s), error=(ValueError, "x")))
    with pytest.raises(AssertionError, match="without 'guard'"):
        run(M.Case("other error", lambda: (g, Settings(directions=5)),
                   error=(ValueError, "guard")))
    with pytest.raises(AssertionError, match="non-finite"):
        M._check_range(np.array([0.5, np.nan]), "planted")
    with pytest.raises(AssertionError, match=r"outside \[0, 1\]"):
        M._check_range(np.array([0.5, 1.0 + 1e-12]), "planted")


def test_profiles():
    assert M.profile() in M.PROFILES
    for name, cell in M.CELLS.items():
        assert cell("nightly"), name


@st.composite
def _extreme_cases(draw):
    """One draw from every axis of the matrix at once, on a tiny buffer."""
    h, w = draw(st.integers(2, 9)), draw(st.integers(2, 12))
    scale = 10.0 ** draw(st.floats(-30, 30))
    decades = draw(st.floats(0, 6))
    seed = draw(st.integers(0, 2 ** 16))
    rng = np.random.default_rng(seed)
    d = scale * 10.0 ** rng.uniform(0, decades, (h, w))
    sky = rng.random((h, w)) < draw(st.sampled_from([0.0, 0.0, 0.2, 0.6, 1.0]))
    d = np.where(sky, np.inf, d).astype(draw(st.sampled_from(["float64", "float32"])))
    aniso = 2.0 ** draw(st.floats(-2, 2))
    cx = draw(st.floats(-3, 4)) * w
    cy = draw(st.floats(-3, 4)) * h
    if draw(st.booleans()):
        f = 10.0 ** draw(st.floats(-3, 8))
        cam = PerspectiveCamera(f * aniso, f, cx, cy)
    else:
        sx = scale * 10.0 ** draw(st.floats(-8, 8))
        cam = OrthographicCamera(sx * aniso, sx, cx, cy)
    gx = draw(st.integers(0, (w - 1) // 2))
    gy = draw(st.integers(0, (h - 1) // 2))
    g = GBuffer(d.astype(np.float64) if d.dtype == np.float32 and draw(st.booleans()) else d,
                cam, gx, gy)
    s = Settings(directions=draw(st.sampled_from([4, 6, 8, 16, 64])),
                 b0=draw(st.integers(1, 16)), views=draw(st.sampled_from([1, 2])),
                 lod=draw(st.booleans()), near_radius=draw(st.floats(0, 8)),
                 falloff=draw(st.sampled_from(FALLOFF_NAMES)),
                 radius=scale * 10.0 ** draw(st.floats(-3, 6)))
    return g, s, draw(st.sampled_from(M.METHODS))


@settings(max_examples=M.hypothesis_examples())
@given(case=_extreme_cases())
def test_combined_extremes(case):
    """Every axis at once: finite, in [0, 1], fast == reference."""
    g, s, method = case
    m = M.Measured("combined")
    M.run_case(M.Case("drawn", lambda: (g, s), method), {}, m)


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("factor", [2.0 ** -600, 1e160, 2.0 ** 600])
def test_user_falloff_scene_far_from_unit_scale(impl, factor):
    """A user falloff is scaled with the scene (it once kept the scene as given, and a
    scene at 1e160 got A = 0 everywhere)."""
    combine = M.rcombine if impl == "reference" else M.fcombine
    h, w = 9, 12

    def ao(f):
        g = GBuffer(M.bumpy(h, w, 19) * f, M.perspective(h, w))
        s = M.small_settings(falloff=M.user_falloff(1.5 * f), radius=1.5 * f)
        return combine.ambient_obscurance(g, s).obscurance
    base = ao(1.0)
    assert base.max() > 0.1
    np.testing.assert_allclose(ao(factor), base, rtol=0, atol=1e-9)


def test_depth_beyond_one_float64_scale_is_refused():
    """At the median's scale (1e200) a depth of 1e-200 would be 0: refused by name (it
    once reached GBuffer's check as a depth of 0 the user never gave)."""
    d = np.full((4, 5), 1e200)
    d[0, 0] = 1e-200
    g = GBuffer(d, M.perspective(4, 5))
    for combine in (M.rcombine, M.fcombine):
        with pytest.raises(ValueError, match=r"depth spans 1e-200 \.\. 1e\+200"):
            combine.ambient_obscurance(g, M.small_settings())


def test_depth_ratios_beyond_float64_are_refused_by_name():
    """Depths whose farthest is more than DEPTH_RATIO_LIMIT (1e13) times their nearest are
    refused in both paths. Beyond about 1e15 a near occluder's offset from a far
    receiver's view ray is below the rounding of that receiver's depth, and fast and
    reference differed by up to 1 (1e-8 .. 1e8, seed 32: 0.30 at one receiver whose
    neighbour is 1e15.7 times nearer; 1e-30 .. 1e30: up to 1 at 73 of 140 pixels). Up to
    the limit they agree (the depth-range cell: 1e-6 .. 1e6 to 1e-10)."""
    rng = np.random.default_rng(32)
    for k in (8, 30):
        g = GBuffer(10.0 ** rng.uniform(-k, k, (10, 14)), M.perspective(10, 14))
        for combine in (M.fcombine, M.rcombine):
            with pytest.raises(ValueError, match=r"depth spans .* decades\).*sky"):
                combine.ambient_obscurance(g, M.small_settings())
    d = np.full((10, 14), 3.0)
    d[4, 5], d[6, 9] = 1e-6, 1e7                   # a ratio of exactly 1e13: computed
    g = GBuffer(d, M.perspective(10, 14))
    m = M.Measured("the ratio limit")
    M.run_case(M.Case("1e-6 .. 1e7", lambda: (g, M.small_settings())), {}, m)
    d[6, 9] = 1.001e7
    with pytest.raises(ValueError, match="a ratio of at most 1e\\+13"):
        M.fcombine.ambient_obscurance(GBuffer(d, M.perspective(10, 14)), M.small_settings())


# A bin's sample on its own near-edge view ray, put a hair to either side by rounding,
# made the clipped raise jump (fast and reference differed by 8e-4 here before the clip
# was made continuous; tests/test_raise_integral.py has the case in isolation)
@pytest.mark.parametrize("window", [0.0, 0.25])
def test_twelve_decades_with_a_narrow_window(window):
    rng = np.random.default_rng(1)
    g = GBuffer(10.0 ** rng.uniform(-6, 6, (12, 16)), M.perspective(12, 16))
    m = M.Measured("depth range, narrow window")
    M.run_case(M.Case("seed 1, perspective", lambda: (
        g, M.small_settings(radius=1.0, sector_scale=window))), {}, m)


def test_normals_facing_away_agree():
    """Normals facing away are bent into view (gbuffer._face_the_viewer) before either
    path reads them; without that the two differed by up to 0.3."""
    g = GBuffer(M.bumpy(9, 12, 20), M.perspective(9, 12))
    g = GBuffer(g.depth, g.camera, normals=-g.view_normals())
    m = M.Measured("facing away")
    M.run_case(M.Case("-n", lambda: (g, M.small_settings())), {}, m)
