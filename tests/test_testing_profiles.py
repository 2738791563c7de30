"""The dense estimator against the continuous answer by quadrature over the hemisphere
(:mod:`ssffao.testing.profiles`) for profiles extruded along the rows, with tilted
normals, seen orthographically and in perspective.

The gap is the estimator's azimuthal discretisation (the near field covers the buffer,
and the rational falloff is integrated in closed form within each slice), so each case
is bounded at about twice its measured gap, per direction count. Measured on 25 x 25
buffers (``A - A_exact``; fast and reference agree to the digits shown):

==================================  ======  =========  =========
case                                A       N = 64     N = 16
==================================  ======  =========  =========
trench, orthographic, tilted        0.302   -7.0e-5    +9.1e-4
trench, perspective, tilted         0.366   -2.0e-4    +2.2e-3
trench off-axis, perspective        0.477   +5.7e-4    -4.6e-3
beside a wall, perspective          0.203   +1.7e-4    +2.5e-3
corner, orthographic, normal +z     0.475   -2.2e-3    -4.1e-2
corner off-axis, perspective        0.370   -1.4e-2    -5.9e-2
==================================  ======  =========  =========

The quadrature's own error (400 x 1600 midpoint grid against 800 x 3200) is 3e-5 or
less. At a corner (a wall one pixel away) the gap falls only as about ``1 / N`` in
perspective; as ``N`` grows every case converges to the quadrature's answer (the
perspective corner: -1.8e-3 at N = 256, 1.9e-5 at N = 1024, checked with
:func:`ssffao.testing.slice_obscurance`, which the estimator equals to 1e-15).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from ssffao import testing as T
from ssffao.camera import PerspectiveCamera
from ssffao.falloff import make_falloff
from ssffao.settings import Settings

SIZE = 25
RADIUS = 4.0


def _trench(x):
    return np.where(np.abs(x) < 3.0, 0.0, 6.0)


def _wall(x):
    return np.where(x < 2.0, 0.0, 20.0)


def _scene(camera, profile, normal):
    """``profile(x)`` (pixel units) above the floor: orthographic with unit pixels, or
    in a 60-degree perspective with the floor at depth ``f`` (one unit per pixel there)."""
    if camera == "orthographic":
        return T.ortho_profile(profile, width=SIZE, height=SIZE, normals=normal)
    f = (SIZE / 2) / math.tan(math.radians(30.0))
    cam = PerspectiveCamera(f, f, SIZE / 2, SIZE / 2)
    x = np.arange(SIZE) + 0.5 - SIZE / 2
    return T.column_profile(f - profile(x), cam, height=SIZE, normals=normal)


# name: (camera, profile, normal, row, col, bound at N = 64, bound at N = 16)
CASES = {
    "trench, orthographic, tilted": ("orthographic", _trench, (0.3, 0.2, 1.0), 12, 12,
                                     1.5e-4, 2e-3),
    "trench, perspective, tilted": ("perspective", _trench, (0.3, 0.2, 1.0), 12, 12,
                                    4e-4, 5e-3),
    "trench off-axis, perspective": ("perspective", _trench, (-0.5, 0.3, 1.0), 3, 11,
                                     1.2e-3, 1e-2),
    "beside a wall, perspective": ("perspective", _wall, (0.2, -0.4, 1.0), 12, 10,
                                   4e-4, 5e-3),
    "corner, orthographic": ("orthographic", _wall, (0.0, 0.0, 1.0), 12, 13, 5e-3, 8e-2),
    "corner off-axis, perspective": ("perspective", _wall, (-0.4, 0.0, 1.0), 6, 13,
                                     3e-2, 0.12),
}


@functools.lru_cache(maxsize=None)
def _case(name):
    camera, profile, normal, row, col, _, _ = CASES[name]
    g = _scene(camera, profile, normal)
    exact = T.column_profile_obscurance(g, make_falloff("rational", RADIUS), [row], [col])[0]
    return g, row, col, exact


def _settings(n_dirs):
    return Settings(directions=n_dirs, radius=RADIUS, near_radius=4.0 * SIZE)


@pytest.mark.parametrize("name", list(CASES))
def test_fast_dense_converges_to_the_quadrature(name):
    g, row, col, exact = _case(name)
    assert 0.1 < exact < 0.9
    bound = CASES[name][5]
    a = T.fast_ao("dense")(g, _settings(64))[row, col]
    assert abs(a - exact) <= bound, (a, exact)


@pytest.mark.parametrize("name", list(CASES))
def test_reference_dense_converges_to_the_quadrature(name):
    g, row, col, exact = _case(name)
    bound = CASES[name][6]
    a = T.reference_ao("dense")(g, _settings(16))[row, col]
    assert abs(a - exact) <= bound, (a, exact)


def test_the_quadrature_follows_the_normal_and_the_camera():
    # the same depths with another normal, or seen orthographically, have other answers,
    # far beyond the bounds above
    g, row, col, exact = _case("trench, perspective, tilted")
    f = make_falloff("rational", RADIUS)
    coarse = {"n_u": 100, "n_phi": 400}
    other_normal = T.column_profile(g.depth[0], g.camera, height=SIZE, normals=(0, 0, 1))
    assert abs(T.column_profile_obscurance(other_normal, f, [row], [col], **coarse)[0]
               - exact) > 0.02
    ortho = _scene("orthographic", _trench, (0.3, 0.2, 1.0))
    assert abs(T.column_profile_obscurance(ortho, f, [row], [col], **coarse)[0] - exact) > 0.02


def test_the_quadrature_of_an_orthographic_profile_is_the_extruded_polyline():
    # column_profile_obscurance reads the sheet from the buffer; profile_obscurance takes
    # the polyline itself (heights up from the floor): the same answer
    g = T.ortho_profile(_trench, width=SIZE, height=SIZE, normals=(0.3, 0.2, 1.0))
    xs = np.arange(SIZE) + 0.5 - SIZE / 2
    f = make_falloff("linear", RADIUS)
    a = T.column_profile_obscurance(g, f, [12], [12], n_u=100, n_phi=400)[0]
    b = T.profile_obscurance(xs, _trench(xs), 0.0, 0.0, f, normal=(0.3, 0.2, 1.0),
                             y_lo=-12.0, y_hi=12.0, n_u=100, n_phi=400)
    assert a == pytest.approx(b, abs=1e-6) and a > 0.05


def test_the_quadrature_refuses_what_is_not_an_extruded_profile():
    g, _, _, _ = _case("trench, orthographic, tilted")
    d = g.depth.copy()
    d[3, 3] += 1.0
    f = make_falloff("rational", RADIUS)
    with pytest.raises(ValueError, match="constant down every column"):
        T.column_profile_obscurance(T.with_normals(g, d), f, [12], [12])


def test_a_plane_has_no_occlusion_in_the_quadrature():
    cam = PerspectiveCamera(20.0, 20.0, 12.5, 12.5)
    flat = T.column_profile(np.full(SIZE, 10.0), cam, height=SIZE, normals=(0, 0, 1))
    f = make_falloff("rational", RADIUS)
    a = T.column_profile_obscurance(flat, f, [5, 12], [5, 12], n_u=100, n_phi=400)
    assert a.max() == 0.0
