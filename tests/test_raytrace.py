"""The ray-traced references against answers known by quadrature."""

import numpy as np
import pytest

from ssffao.falloff import make_falloff
from ssffao.raytrace import (cosine_directions, object_space_reference,
                             screen_space_reference)
from ssffao.settings import Settings
from ssffao.testing import ortho_profile, profile_obscurance
from synthetic import plane_gbuffer


def test_cosine_directions_are_stratified_and_cosine_weighted(rng):
    n = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]])
    w = cosine_directions(n, 4096, rng)
    np.testing.assert_allclose(np.linalg.norm(w, axis=-1), 1, atol=1e-12)
    cos = np.sum(w * n[:, None], axis=-1)
    assert np.all(cos >= 0)
    # E[cos] = 2/3 for cosine-weighted directions; stratification makes it tight
    np.testing.assert_allclose(cos.mean(axis=1), 2 / 3, atol=2e-3)
    w2 = cosine_directions(n, 10, rng)   # non-square counts: Latin hypercube
    assert w2.shape == (2, 10, 3)


@pytest.mark.parametrize("n_rays", [64, 16, 1, 10, 7])
def test_the_tracers_directions_are_the_numpy_definition(n_rays, rng):
    """The tracer forms its rays' directions with a Numba kernel from the same random
    numbers; they must be the NumPy definition's bit for bit (square and Latin-hypercube
    strata), for normals of every sign, on the axes and in the horizontal plane (the
    tangent frame's sign switch at n_z = 0), and at the disk's centre (the concentric
    map's 0 / 0). Bit for bit where NumPy's ``cos`` and ``sin`` are the C library's,
    which the kernel calls (as on x86-64); a NumPy with vectorised float64
    trigonometry of its own (a few ulp) gets the same directions to rounding."""
    import math

    from ssffao.raytrace import _directions
    phi = rng.uniform(-np.pi / 4, 3 * np.pi / 4, 4096)          # the map's angles
    libm = all(np.array_equal(f(phi), [g(p) for p in phi])
               for f, g in ((np.cos, math.cos), (np.sin, math.sin)))
    equal = (np.testing.assert_array_equal if libm else
             lambda a, b: np.testing.assert_allclose(a, b, rtol=0, atol=2e-15))
    m = 3000
    nrm = rng.normal(size=(m, 3))
    nrm[:6] = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, 1, 0], [0, -1, 0], [-1, 0, 0]]
    nrm[6:40, 2] = 0.0                                         # n_z = +0
    nrm[40:60, 2] = -0.0
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    want = cosine_directions(nrm, n_rays, np.random.default_rng([7, n_rays]))
    got = _directions(nrm, n_rays, np.random.default_rng([7, n_rays]))
    equal(got, want.reshape(-1, 3))
    # the square's centre and corners, its edges' midpoints (the map's branches and ties)
    from ssffao.fast.rays import cosine_directions_from
    from ssffao.raytrace import _hemisphere
    xy = np.array([[[0.5, 0.5], [0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.0], [0.0, 0.5],
                    [0.25, 0.75], [0.75, 0.25], [0.5, 1.0], [1.0, 0.5]]] * 2)
    n2 = np.array([[0.0, 0.0, 1.0], [0.36, -0.48, -0.8]])
    want = _hemisphere(xy, n2)
    got = np.empty((20, 3))
    cosine_directions_from(xy, n2, got)
    equal(got, want.reshape(-1, 3))


@pytest.mark.parametrize("falloff", ["rational", "linear", "constant"])
@pytest.mark.parametrize("normal", [(0, 0, 1), (0.5, 0.3, 0.8), (-0.2, 0.9, 0.4)])
def test_a_plane_is_never_occluded(falloff, normal):
    g = plane_gbuffer(normal, inner=(24, 18), guard=(4, 3))
    a = screen_space_reference(g, make_falloff(falloff, 3.0), rays=64, processes=1)
    assert np.max(a) < 1e-4


def _trench(x):
    return np.where(np.abs(x) < 4.0, 0.0, 8.0)


def _wall(x):
    return np.where(x < 3.0, 0.0, 30.0)


def _profile_case(profile, x_r, falloff, width=41):
    g = ortho_profile(profile, width=width, height=41)
    xs = (np.arange(width) + 0.5) - width / 2
    zs = profile(xs)
    f = make_falloff(falloff, 6.0)
    col = int(round(x_r + width / 2 - 0.5))
    y_lo, y_hi = -20.0, 20.0   # the sheet spans the pixel-centre rows
    exact = profile_obscurance(xs, zs, xs[col], profile(xs[col]), f, y_lo=y_lo, y_hi=y_hi)
    return g, f, col, exact


CASES = [("trench centre", _trench, 0.0), ("beside a wall", _wall, -1.0),
         ("corner", _wall, 2.0)]


@pytest.mark.parametrize("name, profile, x_r", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("falloff", ["linear", "rational", "smoothstep"])
def test_screen_space_reference_matches_quadrature(name, profile, x_r, falloff):
    g, f, col, exact = _profile_case(profile, x_r, falloff)
    a = screen_space_reference(g, f, rays=4096, pixels=([20], [col]), processes=1)
    assert exact > 0.02
    assert a[0] == pytest.approx(exact, abs=0.01)


@pytest.mark.parametrize("name, profile, x_r", CASES, ids=[c[0] for c in CASES])
def test_dense_estimator_matches_quadrature(name, profile, x_r):
    from ssffao.reference.combine import ambient_obscurance
    g, f, col, exact = _profile_case(profile, x_r, "linear")
    s = Settings(directions=64, radius=6.0, falloff="linear")
    a = ambient_obscurance(g, s, method="dense").obscurance
    assert a[20, col] == pytest.approx(exact, abs=0.01)


def test_object_space_reference_sees_the_true_wall():
    """Object space traces the mesh's vertical wall; quadrature of the same wall."""
    import trimesh
    from ssffao.scenes.render import mesh_to_view, render_gbuffer
    # floor z in [-20, 20] (y up), wall at x >= 3 of height 30
    floor = trimesh.creation.box(extents=(200, 1, 200))
    floor.apply_translation((0, -0.5, 0))
    wall = trimesh.creation.box(extents=(50, 30, 200))
    wall.apply_translation((3 + 25, 15, 0))
    mesh = trimesh.util.concatenate([floor, wall])
    g, view = render_gbuffer(mesh, (0, 100, 0), (0, 0, 0), up=(0, 0, -1), size=(41, 41),
                             guard=0, orthographic_height=41.0, return_view=True)
    f = make_falloff("linear", 6.0)
    xs = np.array([-100.0, 3.0, 3.0, 100.0])
    zs = np.array([0.0, 0.0, 30.0, 30.0])
    col = 17   # x = -3
    exact = profile_obscurance(xs, zs, -3.0, 0.0, f)
    a = object_space_reference(g, mesh_to_view(mesh, view), f, rays=4096,
                               pixels=([20], [col]), processes=1)
    assert a[0] == pytest.approx(exact, abs=0.01)


def test_references_agree_on_a_height_field_seen_from_above():
    """Terrain seen straight from above is a height field from the camera: the
    screen-space sheet and the mesh are the same surface up to resolution."""
    from ssffao.scenes.procedural import fractal_terrain
    from ssffao.scenes.render import mesh_to_view, render_gbuffer
    spec = fractal_terrain(0, detail=0.25)
    lo, hi = spec.mesh.bounds
    centre = (lo + hi) / 2
    eye = (centre[0], hi[1] + 2000, centre[2])
    g, view = render_gbuffer(spec.mesh, eye, (centre[0], lo[1], centre[2]), up=(0, 0, -1),
                             size=(48, 48), guard=(8, 8),
                             orthographic_height=0.6 * (hi[0] - lo[0]), return_view=True)
    f = make_falloff("rational", 150.0)
    ss = screen_space_reference(g, f, rays=256, processes=1)
    os_ = object_space_reference(g, mesh_to_view(spec.mesh, view), f, rays=256, processes=1)
    assert np.mean(np.abs(ss - os_)) < 0.02
    assert np.mean(ss) > 0.02


def test_seeds_and_determinism():
    g = plane_gbuffer((0, 0, 1), inner=(8, 6), guard=(0, 0))
    g = ortho_profile(_trench, width=21, height=9)
    f = make_falloff("rational", 6.0)
    a = screen_space_reference(g, f, rays=16, seed=3, processes=1)
    b = screen_space_reference(g, f, rays=16, seed=3, processes=2)
    c = screen_space_reference(g, f, rays=16, seed=4, processes=1)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_bad_input_is_named():
    g = plane_gbuffer((0, 0, 1), inner=(8, 6), guard=(1, 1))
    f = make_falloff("rational", 1.0)
    with pytest.raises(ValueError, match="rays"):
        screen_space_reference(g, f, rays=0)
    with pytest.raises(ValueError, match="inside the inner image"):
        screen_space_reference(g, f, pixels=([100], [0]))
    with pytest.raises(ValueError, match="mesh_view"):
        object_space_reference(g, (np.zeros((3, 2)), np.zeros((1, 3))), f)


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_the_workers_inside_test_is_the_numpy_definition(kind, rng):
    """The tracer's workers test their probe points with a Numba kernel; it must answer
    exactly as the NumPy definition (projection, then the sheet sampler's rules: edges,
    vertices, sky, outside the hull) on points placed on and near those cases."""
    from ssffao.camera import OrthographicCamera, PerspectiveCamera
    from ssffao.constants import HULL_TOL
    from ssffao.geometry import sample_sheet
    from ssffao.raytrace import _SheetProbe, _inside_sheet
    h, w = 23, 31
    cam = (PerspectiveCamera(40.0, 37.0, w / 2, h / 2) if kind == "perspective"
           else OrthographicCamera(0.1, 0.12, w / 2, h / 2))
    yy, xx = np.mgrid[0:h, 0:w]
    depth = 5.0 + np.sin(xx / 3.0) + 0.5 * np.cos(yy / 2.0) + rng.uniform(0, 0.3, (h, w))
    depth[rng.uniform(size=(h, w)) < 0.08] = np.inf          # scattered sky pixels
    n = 20000
    u = rng.uniform(-1.0, w + 1.0, n)
    v = rng.uniform(-1.0, h + 1.0, n)
    lattice = rng.integers(0, 4, n)                          # 1: column, 2: row, 3: vertex
    snap = rng.choice([0.0, HULL_TOL, -HULL_TOL, 0.999 * HULL_TOL, 1.001 * HULL_TOL], n)
    u = np.where(lattice % 2 == 1, np.floor(u) + 0.5 + snap, u)
    v = np.where(lattice >= 2, np.floor(v) + 0.5 + snap[::-1], v)
    dia = rng.uniform(size=n) < 0.1                           # on a main diagonal
    v = np.where(dia, u - rng.integers(-h, w, n) + snap, v)
    d_sheet = sample_sheet(depth, cam, u, v)
    d = np.where(np.isfinite(d_sheet), d_sheet, 5.0) * rng.choice(
        [1.0, 1 - 1e-12, 1 + 1e-12, 0.9, 1.1], n)              # on, just off and off the sheet
    points = cam.unproject(u, v, d)
    want = _inside_sheet(points, depth, cam)
    got = _SheetProbe(depth, cam)(points)
    assert want.any() and not want.all()
    np.testing.assert_array_equal(got, want)
