"""The kit's checks with a known answer pass for the reference and the fast path and
reject an AO that is wrong (positive controls)."""

from __future__ import annotations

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
@pytest.mark.parametrize("profile", [{}, {"quadrature": 16}, {"directions": 16},
                                     {"piece_integral": "closed_form"},
                                     {"piece_integral": "closed_form", "directions": 16},
                                     {"normal": (-0.3, 0.2, 1.0)},
                                     {"falloff": "exponential", "radius": 0.2},
                                     {"height": 0.1, "column": 8}])
def test_the_step_profile_has_its_known_answer(impl, profile):
    ao = T.reference_ao() if impl == "reference" else T.fast_ao()
    err = T.check_step_profile(ao, **profile)
    assert err <= T.step_profile_tolerance(T.step_profile(**profile)[1])


def test_the_step_profile_tolerance_follows_the_integrator():
    # in closed form the rational falloff's wide pieces are exact: the bound does not
    # depend on the nodes; the midpoint rule's falls with their square
    closed = T.step_profile(quadrature=2, piece_integral="closed_form")[1]
    assert T.step_profile_tolerance(closed) == T.STEP_PROFILE_RATIONAL_ERROR < 1e-5
    assert T.step_profile_tolerance(T.step_profile(quadrature=2)[1]) == 0.06 / 4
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
