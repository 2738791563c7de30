"""The raise integral in closed form (rational falloff) against adaptive quadrature, the
fast path's scalar form against the reference, and the closed form as the limit of the
composite midpoint rule that it replaces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import ssffao
from ssffao.falloff import make_falloff
from ssffao.fast import slices as FS
from ssffao.reference import slices as RS
from ssffao.reference.combine import ambient_obscurance as ref_ao
from ssffao.settings import Settings


def _unit(theta):
    return np.array([math.cos(theta), math.sin(theta)])


def _brute(t0, t1, c, s, x, e, radius, halfline=False):
    """``integral g F(D)`` by adaptive quadrature, ``D`` the distance along the ray to the
    line ``x + mu e`` (to the half-line ``mu >= 0`` where ``halfline``: 0 where missed)."""
    def f(th):
        om = _unit(th)
        cr = om[0] * e[1] - om[1] * e[0]
        d = (x[0] * e[1] - x[1] * e[0]) / cr
        mu = (x[0] * om[1] - x[1] * om[0]) / cr
        if halfline and not (d >= 0 and mu >= 0):
            return 0.0
        return (c * om[0] + s * om[1]) * om[1] / (1.0 + (d / radius) ** 2)
    return quad(f, t0, t1, epsabs=1e-15, epsrel=1e-13, limit=400)[0]


def _cases(n, seed, widths=(-6.0, 0.0), radii=(-4.0, 4.0)):
    """Random pieces ``[t0, t0 + w]`` and a segment that every ray of the piece meets
    (its ends on the piece's two end rays, at random distances)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        t0 = rng.uniform(0.01, 2.5)
        w = (3.1 - t0) * 10 ** rng.uniform(*widths)
        a = rng.uniform(-1.2, 1.2)
        d0, d1 = np.exp(rng.uniform(-3, 3, 2))
        p0, p1 = _unit(t0) * d0, _unit(t0 + w) * d1
        x, e = (p1, p0 - p1) if rng.random() < 0.5 else (p0, p1 - p0)
        yield t0, w, math.cos(a), math.sin(a), x, e, 10 ** rng.uniform(*radii)


def _ref(t0, w, c, s, x, e, radius):
    one = np.ones(1)
    return float(RS.line_integral_rational(_unit(t0)[None], _unit(t0 + w)[None], w * one,
                                           c * one, s * one, x[None], e[None], radius)[0])


def _scale(t0, w, c, s):
    """The integral of ``|g|`` over the piece: the size the error is measured against."""
    return quad(lambda th: abs((c * math.cos(th) + s * math.sin(th)) * math.sin(th)),
                t0, t0 + w)[0]


def test_closed_form_equals_adaptive_quadrature():
    # every piece to 1e-12 of its own size, above an absolute floor of 1e-15: the ends'
    # functions are O(1) numbers whose differences the formula takes (measured: at most
    # 3.5e-16 absolute, 1.1e-10 relative on pieces narrower than 1e-5 rad)
    for t0, w, c, s, x, e, radius in _cases(400, 1):
        err = abs(_ref(t0, w, c, s, x, e, radius) - _brute(t0, t0 + w, c, s, x, e, radius))
        assert err <= 1e-12 * _scale(t0, w, c, s) + 1e-15, (t0, w, radius, err)


@pytest.mark.parametrize("radii", [(-12.0, -6.0), (6.0, 12.0)])
def test_closed_form_holds_at_extreme_distances(radii):
    # (h / R)^2 from 1e-24 to 1e24: the two evaluations of J and the log1p keep the
    # absolute error at the rounding level of the piece's size
    for t0, w, c, s, x, e, radius in _cases(150, 2, widths=(-3.0, 0.0), radii=radii):
        err = abs(_ref(t0, w, c, s, x, e, radius) - _brute(t0, t0 + w, c, s, x, e, radius))
        assert err <= 1e-12 * _scale(t0, w, c, s) + 1e-15, (t0, w, radius, err)


def test_a_line_through_the_receiver_is_constant_falloff():
    # h = 0: D = 0 on every ray, F = 1: the integral is the piece's measure G(b) - G(a)
    t0, w, c, s = 0.4, 1.1, 0.8, 0.6
    x, e = _unit(0.2) * 0.0, _unit(2.0)
    got = _ref(t0, w, c, s, x, e, 0.3)
    g = RS.occluded_measure(t0, t0 + w, c, s)
    assert abs(got - g) < 1e-15


def test_fast_scalar_form_equals_reference():
    for t0, w, c, s, x, e, radius in _cases(300, 3, radii=(-8.0, 8.0)):
        ua, ub = _unit(t0), _unit(t0 + w)
        fast = FS._rational_line(c, s, ua[0], ua[1], ub[0], ub[1], w, x[0], x[1], e[0], e[1],
                                 1.0 / radius)
        ref = _ref(t0, w, c, s, x, e, radius)
        # the same formula; atan2 and log1p differ from the C library by a few ulp
        assert abs(fast - ref) <= 1e-13 * _scale(t0, w, c, s) + 1e-16, (fast, ref)


@pytest.mark.parametrize("t1", [1.2, 2.9])
def test_a_half_line_is_reached_only_up_to_its_direction(t1):
    # a skirt from a point on the ray t0 down the direction of angle 2.1: rays beyond 2.1
    # pass it (F = 0); the piece ends before (t1 = 1.2) or beyond (t1 = 2.9) that angle
    t0, c, s, radius = 0.5, 0.3, 0.95, 0.7
    x, e = _unit(t0) * 1.3, _unit(2.1) * 0.4
    one = np.ones(1)
    ua, ub = _unit(t0)[None], _unit(t1)[None]
    got, measure = RS._exact_on_line(ua, ub, (t1 - t0) * one, c * one, s * one, x[None],
                                     e[None], radius, np.ones(1, bool))
    want = _brute(t0, t1, c, s, x, e, radius, halfline=True)
    assert abs(got[0] - want) < 1e-12
    assert abs(measure[0] - RS.occluded_measure(t0, t1, c, s)) < 1e-15
    fast, fmeasure = FS._exact_piece(c, s, ua[0, 0], ua[0, 1], ub[0, 0], ub[0, 1], t1 - t0,
                                     x[0], x[1], e[0], e[1], False, 1.0 / radius)
    assert abs(fast - got[0]) < 1e-15 and abs(fmeasure - measure[0]) < 1e-15
    # a half-line that points back above the piece is reached by none of its rays
    none, _ = RS._exact_on_line(ua, ub, (t1 - t0) * one, c * one, s * one, x[None],
                                -e[None], radius, np.ones(1, bool))
    assert none[0] == 0.0


def test_closed_form_is_the_limit_of_the_midpoint_rule():
    # the same falloff as a user function is integrated by the composite midpoint rule:
    # its error against the closed form falls as 1 / nodes^2 (measured: 2.2e-3, 9.9e-5,
    # 5.8e-6 at 4, 16, 64 nodes on this buffer), so the closed form is its limit
    g = ssffao.demo_gbuffer(size=(24, 14))
    radius = 3.0
    exact = ref_ao(g, Settings(radius=radius, piece_integral="closed_form")).obscurance
    user = make_falloff(lambda d: 1.0 / (1.0 + (d / radius) ** 2), radius)
    errs = []
    for nodes in (4, 32):
        a = ref_ao(g, Settings(radius=radius, falloff=user, quadrature=nodes)).obscurance
        errs.append(float(np.nanmax(np.abs(a - exact))))
    assert errs[0] > 1e-5                      # the buffer has wide raises
    assert errs[1] < errs[0] / 30 and errs[1] < 1e-4, errs


def test_closed_form_is_asked_for():
    # the closed form is the default; it exists for the rational falloff only
    assert Settings(radius=1.0).closed_form
    assert not Settings(radius=1.0, piece_integral="midpoint").closed_form
    assert not Settings(radius=1.0, falloff="linear", piece_integral="closed_form").closed_form
    with pytest.raises(ValueError, match="piece_integral"):
        Settings(radius=1.0, piece_integral="gauss")


def test_fast_closed_form_equals_reference_end_to_end():
    from ssffao.fast.combine import ambient_obscurance as fast_ao
    g = ssffao.demo_gbuffer(size=(32, 18))
    for method in ("ssffao", "mipmap", "dense"):
        s = Settings(radius=3.0, piece_integral="closed_form")
        a = fast_ao(g, s, method=method).obscurance
        b = ref_ao(g, s, method=method).obscurance
        mid = ref_ao(g, s.replace(piece_integral="midpoint"), method=method).obscurance
        assert np.nanmax(np.abs(a - b)) < 1e-12
        assert np.nanmax(np.abs(mid - b)) > 1e-5        # the closed form ran


def _clipped_raise(delta, *, fast, far=3.0, radius=1.0, scalar=False):
    """One far-field raise whose sample ``S`` (``far`` from the receiver, up the wall of a
    step) lies ``delta`` rad beyond (``delta < 0``: before) its bin's near-edge view ray;
    the previous point ``Q`` lies before the ray, near the receiver. Returns the
    integral's increment (``delta = None``: the raise without a near edge); ``scalar``: by
    the one-receiver reference."""
    from ssffao.camera import PerspectiveCamera
    from ssffao.fast.constants import falloff_constants
    cam = PerspectiveCamera(100, 100, 50, 50)
    state = RS.HorizonState(*RS.receiver_frame(cam, 0.0, np.array([50.0]), np.array([50.0]),
                                               np.array([5.0]), np.array([[0.0, 0.0, 1.0]])))
    p, v, t = state.p[0], state.v[0], state.t[0]
    q = p + 0.1 * t + 0.03 * v
    s = p + far * (t + v)
    ang = math.atan2(s[1], s[0]) + (delta or 0.0)    # beyond the ray: a smaller angle
    edge = np.array([math.cos(ang), math.sin(ang)])
    f = make_falloff("rational", radius)
    if fast:
        fo, _keep = falloff_constants(f)
        w = s - p
        fr = (p[0], p[1], v[0], v[1], t[0], t[1], state.c[0], state.s[0])
        return FS.raise_interval(fr, state.h[0, 0], state.h[0, 1], s[0], s[1], w @ v, w @ t,
                                 RS.PREV_POINT, q[0], q[1], delta is not None, edge[0],
                                 edge[1], True, False, fo, -1)[0]
    if scalar:
        from ssffao.reference import one_receiver as O
        hz = O.Horizon(tuple(p), tuple(v), tuple(t), float(state.c[0]), float(state.s[0]),
                       tuple(state.h[0]), tuple(q), RS.PREV_POINT)
        O.raise_interval(hz, tuple(s), True, f, closed_form=True,
                         near_edge=None if delta is None else tuple(edge))
        return hz.integral
    state.prev[0] = q
    state.prev_kind[0] = RS.PREV_POINT
    RS.horizon_update(state, s[None], np.array([True]), f, closed_form=True,
                      near_edge=None if delta is None else edge[None])
    return float(state.integral[0])


@pytest.mark.parametrize("far", [3.0, 3e6])
def test_a_sample_on_its_near_edge_ray_is_not_clipped(far):
    # a bin's first sample as its sample (one line, the first sample the highest) lies on
    # the near-edge view ray, and rounding puts it a hair to either side; far from a
    # receiver whose previous point is near, the clip's lam is then 1 - 1e-8 or so, and a
    # clip decided by lam alone jumped from the whole segment to almost none of it (fast and
    # reference differed by 8e-4 in A on a buffer of twelve decades of depth)
    radius = far
    whole = _clipped_raise(0.0, fast=False, far=far, radius=radius)
    assert whole > 1e-3
    # on the ray the wall below Q still counts: at most what no clip gives
    assert 0.5 < whole / _clipped_raise(None, fast=False, far=far, radius=radius) <= 1.0
    for delta in (0.0, 1e-15, -1e-15, 1e-13, -1e-13, 1e-11, -1e-11):
        ref = _clipped_raise(delta, fast=False, far=far, radius=radius)
        fast = _clipped_raise(delta, fast=True, far=far, radius=radius)
        one = _clipped_raise(delta, fast=False, far=far, radius=radius, scalar=True)
        assert abs(fast - ref) < 1e-13 * whole
        assert abs(one - ref) < 1e-13 * whole
        assert abs(ref - whole) < 1e-6 * whole, (delta, ref, whole)
    # beyond the ray, only the segment past it is exposed: less occlusion
    clipped = _clipped_raise(1e-3, fast=False, far=far, radius=radius)
    assert clipped < 0.9 * whole
    assert abs(_clipped_raise(1e-3, fast=True, far=far, radius=radius) - clipped) < 1e-13


@pytest.mark.parametrize("offset", [1e-18, 1e-12, 1e-6])
def test_closed_form_where_a_piece_ends_along_the_line(offset):
    # a piece ending along its occluder's line (the rays turn from V to -e), the line
    # passing within ``offset`` of P (the case of a buffer of sixty decades of depth):
    # S_b = sin^2 psi_b is 0 but for rounding and Delta S cancels S_a in
    # log((S_b + k^2) / (S_a + k^2)); 1 + y rounded to 0 or below gave nan (both paths)
    e = np.array([0.03683657095725274, -0.002744355649993615])
    n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
    x = -e + offset * n
    ua = np.array([1.0, 3.472262251531484e-10])
    ub = -e / np.linalg.norm(e)
    t0, t1 = math.atan2(ua[1], ua[0]), math.atan2(ub[1], ub[0])
    w = t1 - t0
    c, s, radius = 0.04670993664975759, 0.6269719071604355, 512.0
    one = np.ones(1)
    ref = float(RS.line_integral_rational(ua[None], ub[None], w * one, c * one, s * one,
                                          x[None], e[None], radius)[0])
    fast = FS._rational_line(c, s, ua[0], ua[1], ub[0], ub[1], w, x[0], x[1], e[0], e[1],
                             1.0 / radius)
    want = _brute(t0, t1, c, s, x, e, radius)
    assert math.isfinite(ref) and math.isfinite(fast), (ref, fast)
    assert abs(ref - want) < 1e-9 * _scale(t0, w, c, s), (ref, want)
    assert abs(fast - ref) < 1e-12 * _scale(t0, w, c, s)
