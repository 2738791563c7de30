"""Positive controls of the kit's invariant checks: each check passes the fast path and
the reference and rejects a deliberately wrong AO; an AO that no invariant can reject
(0 everywhere, a constant, a transposed image) fails :func:`T.check_known_invariants`,
which the kit runs with them."""

from __future__ import annotations

import numpy as np
import pytest

from ssffao import testing as T
from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings

IMPLS = ["reference", "fast"]


def _ao(impl, method="ssffao"):
    return T.reference_ao(method) if impl == "reference" else T.fast_ao(method)


def _zero(g, s):
    return np.zeros(g.inner_shape)


def _constant(g, s):
    return np.full(g.inner_shape, 0.2)


def _boxed(cam_kind, n=20, square=False):
    """A smooth sheet with a box closer to the camera (its surround is occluded) and a
    sky pixel; square with a symmetric camera when ``square``."""
    h, w = (n, n) if square else (n - 2, n + 2)
    if cam_kind == "perspective":
        cam = (PerspectiveCamera(14.0, 14.0, 9.5, 9.5) if square
               else PerspectiveCamera(14.0, 12.0, 10.5, 9.0))
    else:
        cam = (OrthographicCamera(0.05, 0.05, 9.5, 9.5) if square
               else OrthographicCamera(0.05, 0.06, 10.5, 9.0))
    r, c = np.mgrid[0:h, 0:w]
    d = 0.8 + 0.1 * np.sin(c / 2.5) * np.cos(r / 3.0)
    d[4:9, 11:16] = 0.5                      # off the diagonal: not transpose-symmetric
    d[14, 4] = np.inf
    return GBuffer(d, cam, 2, 2)


# --- a plane is never occluded ------------------------------------------------------

PLANE_NORMAL = (0.35, -0.25, 1.0)


def _plane():
    cam = PerspectiveCamera(16.0, 16.0, 11.0, 9.0)
    d = T.plane_depth(cam, (18, 22), np.asarray(PLANE_NORMAL) / np.linalg.norm(PLANE_NORMAL))
    return GBuffer(d, cam, 2, 2)


PLANE_SETTINGS = Settings(radius=0.5, near_radius=10.0)


def _normals_flipped_in_u(ao):
    """A port that flips the normal's in-plane ``x`` component."""
    def wrong(g, s):
        n = g.view_normals().copy()
        n[..., 0] *= -1
        return ao(T.with_normals(g, normals=n), s)
    return wrong


def _normals_ignored(ao):
    """A port that takes the view vector for the normal."""
    def wrong(g, s):
        n = np.zeros(g.shape + (3,))
        n[..., 2] = 1.0
        return ao(T.with_normals(g, normals=n), s)
    return wrong


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("method, tol", [("dense", 1e-9),
                                         ("ssffao", T.PLANE_TOLERANCE["ssffao", 1])])
def test_plane_check_passes_the_implementations(impl, method, tol):
    assert T.check_plane_unoccluded(_ao(impl, method), _plane(), PLANE_SETTINGS, tol=tol) <= tol


@pytest.mark.parametrize("wrong", [_constant, _normals_flipped_in_u(T.reference_ao()),
                                   _normals_ignored(T.reference_ao())],
                         ids=["constant", "normal_x_flipped", "normal_ignored"])
def test_plane_check_rejects_false_occlusion(wrong):
    with pytest.raises(AssertionError, match="a plane is occluded"):
        T.check_plane_unoccluded(wrong, _plane(), PLANE_SETTINGS,
                                 tol=T.PLANE_TOLERANCE["ssffao", 1])


# --- scale invariance ---------------------------------------------------------------

SCALE_SETTINGS = Settings(radius=0.4, directions=8)
FACTOR = 2.0 ** -3


def _fixed_radius(ao, radius=SCALE_SETTINGS.radius):
    """A port whose falloff radius is a constant in view units."""
    return lambda g, s: ao(g, s.replace(radius=radius))


def _depth_bias(ao, bias=0.05):
    """A port that offsets depth by a constant in view units."""
    return lambda g, s: ao(GBuffer(np.asarray(g.depth, np.float64) + bias, g.camera, g.gx,
                                   g.gy, g.normals), s)


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("method", ["ssffao", "dense"])
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_scale_check_passes_the_implementations(impl, method, cam_kind):
    assert T.check_scale_invariance(_ao(impl, method), _boxed(cam_kind), SCALE_SETTINGS,
                                    FACTOR, tol=1e-9) <= 1e-9


@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_scale_check_rejects_a_radius_in_fixed_units(cam_kind):
    with pytest.raises(AssertionError, match="scaled by"):
        T.check_scale_invariance(_fixed_radius(T.reference_ao()), _boxed(cam_kind),
                                 SCALE_SETTINGS, FACTOR, tol=1e-9)


def test_scale_check_rejects_a_depth_bias_in_fixed_units():
    with pytest.raises(AssertionError, match="scaled by"):
        T.check_scale_invariance(_depth_bias(T.reference_ao()), _boxed("perspective"),
                                 SCALE_SETTINGS, FACTOR, tol=1e-9)


# --- monotone in the height field ---------------------------------------------------

def _monotone_case(cam_kind):
    g = _boxed(cam_kind)
    raised = np.array(g.depth, np.float64)
    raised[10:15, 14:19] *= 0.7              # a second block, right of the first
    return g, T.unit_falloff_settings(Settings(directions=8), g), raised


def _visibility(ao):
    """A port that returns the visibility ``1 - A`` for the obscurance."""
    return lambda g, s: 1.0 - ao(g, s)


def _peak_normalised(ao):
    """A port that divides A by the image's largest A."""
    def wrong(g, s):
        a = ao(g, s)
        return a / max(float(a.max()), 1e-12)
    return wrong


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_monotone_check_passes_the_implementations(impl, cam_kind):
    g, s, raised = _monotone_case(cam_kind)
    assert T.check_monotone_heightfield(_ao(impl, "dense"), g, s, raised, tol=1e-9) == 0.0


@pytest.mark.parametrize("wrong", [_visibility, _peak_normalised])
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_monotone_check_rejects_an_ao_that_falls(wrong, cam_kind):
    g, s, raised = _monotone_case(cam_kind)
    with pytest.raises(AssertionError, match="lowered A"):
        T.check_monotone_heightfield(wrong(T.reference_ao("dense")), g, s, raised, tol=1e-9)


# --- transposition ------------------------------------------------------------------

TRANSPOSE_SETTINGS = Settings(radius=0.4, directions=8)


def _rows_flipped(ao):
    """A port that writes its rows bottom-up (a bottom-left origin)."""
    return lambda g, s: ao(g, s)[::-1]


def _normal_y_from_x(ao):
    """A port whose normal takes its ``y`` component from ``x``."""
    def wrong(g, s):
        n = g.view_normals().copy()
        n[..., 1] = n[..., 0]
        return ao(T.with_normals(g, normals=n), s)
    return wrong


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_transpose_check_passes_the_implementations(impl, cam_kind):
    g = _boxed(cam_kind, square=True)
    assert T.check_transpose(_ao(impl, "dense"), g, TRANSPOSE_SETTINGS, tol=1e-9) <= 1e-9


@pytest.mark.parametrize("wrong", [_rows_flipped, _normal_y_from_x])
@pytest.mark.parametrize("cam_kind", ["perspective", "orthographic"])
def test_transpose_check_rejects_a_mirrored_ao(wrong, cam_kind):
    g = _boxed(cam_kind, square=True)
    with pytest.raises(AssertionError, match="transposed"):
        T.check_transpose(wrong(T.reference_ao("dense")), g, TRANSPOSE_SETTINGS, tol=1e-9)


# --- what no invariant rejects, the known answers do ---------------------------------

def _transposed_output(g, s):
    """A port that writes its image column-major."""
    return T.reference_ao("dense")(g, s).T


def test_the_invariants_alone_pass_a_trivial_ao():
    """Why the companion exists: an AO of 0 satisfies all four invariants, a constant
    all but the plane's, an image written column-major the transposition."""
    g, s, raised = _monotone_case("orthographic")
    sq = _boxed("orthographic", square=True)
    assert T.check_plane_unoccluded(_zero, _plane(), PLANE_SETTINGS) == 0.0
    for wrong in (_zero, _constant):
        assert T.check_scale_invariance(wrong, g, s, FACTOR) == 0.0
        assert T.check_monotone_heightfield(wrong, g, s, raised) == 0.0
        assert T.check_transpose(wrong, sq, TRANSPOSE_SETTINGS) == 0.0
    assert T.check_transpose(_transposed_output, sq, TRANSPOSE_SETTINGS) <= T.AO_ATOL


@pytest.mark.parametrize("impl, method", [("fast", "ssffao"), ("fast", "mipmap"),
                                          ("fast", "sparse"), ("fast", "dense"),
                                          ("reference", "ssffao"), ("reference", "dense")])
def test_known_invariants_pass_the_implementations(impl, method):
    assert T.check_known_invariants(_ao(impl, method)) <= T.STEP_PROFILE_RATIONAL_ERROR


@pytest.mark.parametrize("wrong", [_zero, _constant, _transposed_output,
                                   _rows_flipped(T.reference_ao()),
                                   _visibility(T.reference_ao()),
                                   _fixed_radius(T.reference_ao(), T.step_profile()[1].radius)],
                         ids=["zero", "constant", "transposed_output", "rows_flipped",
                              "visibility", "fixed_radius"])
def test_known_invariants_reject_a_wrong_ao(wrong):
    with pytest.raises(AssertionError):
        T.check_known_invariants(wrong)


def _wrong_only_on(which, ao):
    """``ao`` on the step profile itself, an AO of 0 (for ``flat``: 0.01) on the one
    buffer of :func:`T.check_known_invariants` named by ``which``."""
    d0 = np.asarray(T.step_profile()[0].depth, np.float64)

    def kind(g):
        d = np.asarray(g.depth, np.float64)
        if np.ptp(d) == 0:
            return "flat"
        if np.array_equal(d, d0):
            return "profile"
        if np.array_equal(d, d0.T):
            return "transposed"
        return "scaled" if np.allclose(d / d0, d[0, 0] / d0[0, 0]) else "raised"

    def wrong(g, s):
        if kind(g) != which:
            return ao(g, s)
        return np.full(g.inner_shape, 0.01 if which == "flat" else 0.0)
    return wrong


@pytest.mark.parametrize("which, message", [("flat", "a plane is occluded"),
                                            ("scaled", "scaled by"),
                                            ("transposed", "transposed"),
                                            ("raised", "lowered A")])
def test_known_invariants_run_every_invariant(which, message):
    with pytest.raises(AssertionError, match=message):
        T.check_known_invariants(_wrong_only_on(which, T.reference_ao()))
