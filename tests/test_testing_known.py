"""The kit's checks with a known answer pass for the reference and the fast path and
reject an AO that is wrong (positive controls).

Measured against the oracle (:func:`ssffao.testing.slice_obscurance`), largest
``|A - A_exact|`` over the floor receivers of the step profile, fast and reference alike:

* composite midpoint rule (``piece_integral="midpoint"``; falloffs other than the
  rational one), falling as ``1 / nodes^2``: orthographic 4.0e-4 with 8 nodes, 1.0e-4
  with 16, 2.5e-5 with 32 (exponential falloff: 2.8e-4 with 8); perspective (60 degrees)
  2.9e-4, 7.2e-5, 1.8e-5 (exponential: 2.1e-4 with 8). ``STEP_PROFILE_ERROR = 0.06``
  bounds ``0.06 / nodes^2``: 2.3 (orthographic) and 3.2 (perspective) times the error.
* the rational falloff in closed form: 5e-16 on the default profile (no narrow piece),
  7.9e-7 with 16 directions (orthographic), 7.4e-7 (perspective), 1.1e-6 with the
  normal (-0.6, -0.5, 1) and 16 directions (orthographic), 4.4e-7 with that normal in a
  13 px perspective of 90 degrees; ``STEP_PROFILE_RATIONAL_ERROR = 2e-6``.
* the pit (``F = 1``): 1.6e-15 or less, either camera; ``PIT_TOLERANCE = AO_ATOL``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssffao import testing as T
from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings


def _bumpy(cam_kind):
    if cam_kind == "perspective":
        cam = PerspectiveCamera(14.0, 12.0, 10.5, 9.0)
    else:
        cam = OrthographicCamera(0.05, 0.06, 10.5, 9.0)
    r, c = np.mgrid[0:18, 0:22]
    d = 0.8 + 0.15 * np.sin(c / 2.5) * np.cos(r / 3.0)
    d[3:7, 12:16] = 0.5
    d[14, 4] = np.inf
    return GBuffer(d, cam, 2, 2)


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("profile", [{}, {"directions": 16},
                                     {"piece_integral": "midpoint"},
                                     {"piece_integral": "midpoint", "quadrature": 16},
                                     {"normal": (-0.3, 0.2, 1.0)},
                                     {"falloff": "exponential", "radius": 0.2},
                                     {"height": 0.1, "column": 8},
                                     {"camera": "perspective"},
                                     {"camera": "perspective", "piece_integral": "midpoint",
                                      "quadrature": 16, "size": 13, "column": 8},
                                     {"camera": "perspective", "fov": 90.0, "directions": 16,
                                      "normal": (-0.6, -0.5, 1.0), "size": 13,
                                      "column": 8}])
def test_the_step_profile_has_its_known_answer(impl, profile):
    ao = T.reference_ao() if impl == "reference" else T.fast_ao()
    err = T.check_step_profile(ao, **profile)
    assert err <= T.step_profile_tolerance(T.step_profile(**profile)[1])


def test_the_step_profile_tolerance_follows_the_integrator():
    # in closed form the rational falloff's wide pieces are exact: the bound does not
    # depend on the nodes; the midpoint rule's falls with their square
    closed = T.step_profile(quadrature=2)[1]
    assert T.step_profile_tolerance(closed) == T.STEP_PROFILE_RATIONAL_ERROR < 1e-5
    mid = T.step_profile(quadrature=2, piece_integral="midpoint")[1]
    assert T.step_profile_tolerance(mid) == 0.06 / 4
    assert T.step_profile_tolerance(T.step_profile(falloff="exponential",
                                                   quadrature=2,
                                                   piece_integral="closed_form")[1]) == 0.06 / 4


def test_the_step_profile_answer_is_not_trivial():
    g, s = T.step_profile()
    exact = T.step_profile_obscurance(g, s, 11)
    assert np.nanmax(exact) > 0.3 and np.nanmin(exact) > 0.03


def test_the_step_profile_rejects_a_zero_ao_and_the_endpoint_estimator():
    with pytest.raises(AssertionError, match="exact answer"):
        T.check_step_profile(lambda g, s: np.zeros(g.inner_shape))
    ref = T.reference_ao()
    with pytest.raises(AssertionError, match="exact answer"):
        T.check_step_profile(lambda g, s: ref(g, s.replace(falloff_distance="endpoint")))
    with pytest.raises(ValueError, match="segment"):
        T.check_step_profile(ref, falloff_distance="endpoint")


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("extra", [{}, {"falloff_distance": "endpoint", "quadrature": 2},
                                   {"falloff": "linear", "quadrature": 1}])
def test_unit_bins_equal_dense(impl, cam_kind, extra):
    mk = T.reference_ao if impl == "reference" else T.fast_ao
    s = Settings(radius=0.4, **extra)
    assert T.check_unit_bins(mk("ssffao"), mk("dense"), _bumpy(cam_kind), s) < 1e-9


def test_unit_bins_reject_wider_bins():
    ref = T.reference_ao()
    with pytest.raises(AssertionError, match="unit bins"):
        T.check_unit_bins(lambda g, s: ref(g, s.replace(b0=2)), T.reference_ao("dense"),
                          _bumpy("perspective"), Settings(radius=0.4))


def test_the_step_profile_answer_is_not_trivial_in_perspective():
    g, s = T.step_profile(camera="perspective")
    exact = T.step_profile_obscurance(g, s, 11)
    assert np.nanmax(exact) > 0.3 and np.nanmin(exact) > 0.01


def test_the_perspective_step_rejects_the_orthographic_answer():
    # the same depths seen orthographically give a different answer: the oracle follows
    # the camera, and a port that ignored the perspective would fail
    g, s = T.step_profile(camera="perspective")
    go, _ = T.step_profile()
    ortho = T.step_profile_obscurance(go, s, 11)
    with pytest.raises(AssertionError, match="perspective"):
        T.check_step_profile(lambda g, s: np.nan_to_num(ortho), camera="perspective")


@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_the_oracle_sees_no_occlusion_on_a_plane_with_its_own_normals(cam_kind):
    # rays above a plane never meet it; rays below it start inside (not occluded: the
    # tangent plane is the plane)
    if cam_kind == "perspective":
        cam = PerspectiveCamera(14.0, 12.0, 7.5, 6.0)
    else:
        cam = OrthographicCamera(0.05, 0.06, 7.5, 6.0)
    d = T.plane_depth(cam, (12, 15), np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9]))
    g = GBuffer(d, cam, 2, 2)
    a = T.slice_obscurance(g, Settings(directions=8, radius=0.5))
    assert np.all(np.isfinite(a)) and np.max(a) < 1e-12


def test_the_oracle_refuses_sky_and_the_endpoint_distance():
    g, s = T.step_profile()
    d = g.depth.copy()
    d[3, 3] = np.inf
    with pytest.raises(ValueError, match="sky"):
        T.slice_obscurance(GBuffer(d, g.camera), s)
    with pytest.raises(ValueError, match="segment"):
        T.slice_obscurance(g, s.replace(falloff_distance="endpoint"))


def _pit_closed_form(n_dirs, pit_depth):
    """Orthographic pit with the normal V and F = 1: in half-slice j the rim's first
    crossing lies t_j = min(1/|cos|, 1/|sin|, 1/|cos - sin|) px away, the horizon at
    theta_j = atan(t_j / pit_depth) from V, and I_j = (1 - sin^2 theta_j) / 2 (the
    weights are 2 pi / N)."""
    total = 0.0
    for j in range(n_dirs):
        a = 2 * math.pi * j / n_dirs
        rates = [abs(math.cos(a)), abs(math.sin(a)), abs(math.cos(a) - math.sin(a))]
        t = min(1 / r for r in rates if r > 1e-12)
        total += math.cos(math.atan(t / pit_depth)) ** 2 / 2
    return total / (n_dirs / 2)


@pytest.mark.parametrize("n_dirs, pit_depth", [(8, 10.0), (16, 10.0), (12, 3.0)])
def test_the_pit_answer_has_its_closed_form(n_dirs, pit_depth):
    g, s = T.pit_profile(directions=n_dirs, pit_depth=pit_depth)
    exact = T.pit_obscurance(g, s, 4, 4)
    assert exact == pytest.approx(_pit_closed_form(n_dirs, pit_depth), abs=1e-13)
    assert exact > 0.85


PITS = [{}, {"camera": "perspective"}, {"directions": 16, "normal": (0.4, -0.3, 1.0)},
        {"camera": "perspective", "row": 2, "col": 6, "normal": (-0.3, 0.5, 1.0)},
        {"camera": "perspective", "fov": 90.0, "row": 1, "col": 1, "directions": 16},
        {"normal": (1.0, 0.0, 0.05)}, {"pit_depth": 3.0, "camera": "perspective"}]


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("profile", PITS)
def test_the_pit_has_its_known_answer(impl, profile):
    ao = T.reference_ao() if impl == "reference" else T.fast_ao()
    assert T.check_pit(ao, **profile) <= T.PIT_TOLERANCE
    g, s = T.pit_profile(**profile)
    h, w = g.shape
    assert T.pit_obscurance(g, s, profile.get("row", h // 2), profile.get("col", w // 2)) > 0.85


def test_the_pit_rejects_wrong_answers():
    ref = T.reference_ao()
    tilted = {"camera": "perspective", "row": 2, "col": 6, "normal": (-0.3, 0.5, 1.0)}
    wrong = {
        "zero": lambda g, s: np.zeros(g.inner_shape),
        "one (no sky at all)": lambda g, s: np.ones(g.inner_shape),
        "divided by N instead of N / 2": lambda g, s: ref(g, s) / 2,
        "the directions ignored": lambda g, s: ref(g, s.replace(directions=4)),
        "the given normals ignored": lambda g, s: ref(GBuffer(g.depth, g.camera), s),
    }
    for name, ao in wrong.items():
        with pytest.raises(AssertionError, match="floor of a pit"):
            T.check_pit(ao, **tilted)
