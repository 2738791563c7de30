"""The scalar, one-receiver form of the method (``ssffao.reference.one_receiver``) gives
the vectorised reference's obscurance at every pixel it is asked for.

Both are the same arithmetic in the same order; they differ by a libm ulp at most
(``math.hypot`` against ``np.hypot``), which a near-tie of the horizon test or of a clip
can turn into a step. Measured differences are below 1e-15; the tolerance is
``T.AO_ATOL``.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from ssffao import testing as T
from ssffao.falloff import make_falloff
from ssffao.reference import one_receiver as O
from ssffao.reference.combine import ambient_obscurance
from ssffao.reference.slices import HorizonState, horizon_update
from ssffao.settings import Settings
from ssffao.gbuffer import GBuffer
from ssffao.testing import ortho_profile
from synthetic import perspective, plane_depth


def _pixels(g, a, n, rng):
    """``n`` inner pixels of ``g`` (buffer indices): the most occluded by ``a`` (the
    vectorised result), where the march does the most, and random ones (sky included)."""
    order = np.argsort(a, axis=None)[::-1]
    pick = list(order[: n - n // 2]) + list(rng.choice(a.size, size=n // 2, replace=False))
    w = a.shape[1]
    return [(int(i // w) + g.gy, int(i % w) + g.gx) for i in dict.fromkeys(pick)]


def _check_pixels(g, s, method, n_pixels, seed):
    """The scalar ``(A, A_far)`` and bent normal against the vectorised ones at
    ``n_pixels`` pixels; returns the largest A checked."""
    ref = ambient_obscurance(g, s, method=method, bent_normals=True)
    proxies = O.proxies_for(g, s) if method == "ssffao" else None
    rng = np.random.default_rng(seed)
    top = 0.0
    for row, col in _pixels(g, ref.obscurance, n_pixels, rng):
        a, a_far, bent = O.receiver_obscurance(g, s, row=row, col=col, method=method,
                                               proxies=proxies, bent_normal=True)
        r, c = row - g.gy, col - g.gx
        np.testing.assert_allclose(bent, ref.bent[r, c], rtol=0, atol=T.AO_ATOL,
                                   err_msg=f"bent normal at ({row}, {col})")
        assert abs(a - ref.obscurance[r, c]) <= T.AO_ATOL, (
            f"A at ({row}, {col}): scalar {a!r}, vectorised {ref.obscurance[r, c]!r}")
        assert abs(a_far - ref.far[r, c]) <= T.AO_ATOL, (
            f"A_far at ({row}, {col}): scalar {a_far!r}, vectorised {ref.far[r, c]!r}")
        top = max(top, a)
    return top


@hsettings(max_examples=12)
@given(data=st.data())
def test_one_receiver_equals_the_vectorised_reference(data):
    g = data.draw(T.gbuffers(inner=(8, 16), guard=(0, 4)))
    s = data.draw(T.settings(scale=T.scene_scale(g), radius_rel=(0.05, 2.0),
                             directions=(4, 8)))
    _check_pixels(g, s, "ssffao", 3, data.draw(st.integers(0, 2**31)))


@hsettings(max_examples=6)
@given(data=st.data())
def test_one_receiver_dense_equals_the_vectorised_reference(data):
    g = data.draw(T.gbuffers(inner=(8, 14), guard=(0, 3)))
    s = data.draw(T.settings(scale=T.scene_scale(g), radius_rel=(0.05, 2.0),
                             directions=(4,)))
    _check_pixels(g, s, "dense", 2, data.draw(st.integers(0, 2**31)))


def _step_with_sky():
    """A tilted floor with a raised block and a band of sky above the horizon."""
    cam = perspective(40, 24, 4, 3)
    shape = (30, 48)
    d = plane_depth((0.0, 1.0, 0.35), cam, shape, offset=1.5)
    d[8:20, 14:26] *= 0.7                                # the block stands out of the floor
    d[:5] = np.inf                                       # sky
    return GBuffer(d, cam, 4, 3)


@pytest.mark.parametrize("case", [
    dict(),                                                  # the defaults
    dict(piece_integral="midpoint", quadrature=8),
    dict(falloff="linear", lod_split=1.1, sector_scale=1.0),
    dict(views=2, b0=2, near_radius=3.0),
    dict(far_only=True, falloff_distance="endpoint", b0=2, near_radius=2.0),
    dict(lod=False, b0=1, near_radius=1.0),
])
def test_one_receiver_on_a_step_with_sky(case):
    """A step profile with a band of sky behind it: the far field sees bins, jumps,
    skirts and the sky; every setting that changes a branch of the march."""
    g = _step_with_sky()
    s = Settings(directions=8, radius=2.0, **case)
    assert _check_pixels(g, s, "ssffao", 6, 7) > 0.1


def test_one_receiver_orthographic_profile():
    """A trench 8 px wide between walls 6 px high, seen from above."""
    g = ortho_profile(lambda x: np.where(np.abs(x) > 4, 6.0, 0.0), width=32, height=8)
    s = Settings(directions=8, radius=4.0, b0=2)
    assert _check_pixels(g, s, "ssffao", 5, 11) > 0.05


def test_a_sky_pixel_is_no_receiver_and_bad_calls_are_refused():
    g = _step_with_sky()
    sky = np.argwhere(~np.isfinite(g.depth[g.inner]))
    assert len(sky), "the case must have sky"
    r, c = (int(x) for x in sky[0])
    assert O.receiver_obscurance(g, Settings(directions=4), row=r + g.gy,
                                 col=c + g.gx) == (0.0, 0.0)
    assert O.receiver_obscurance(g, Settings(directions=4), row=r + g.gy, col=c + g.gx,
                                 bent_normal=True)[2] == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="no scalar form"):
        O.receiver_obscurance(g, Settings(directions=4), row=5, col=5, method="mipmap")
    with pytest.raises(ValueError, match="outside"):
        O.receiver_obscurance(g, Settings(directions=4), row=-1, col=5)


@pytest.mark.parametrize("closed_form", [False, True])
@pytest.mark.parametrize("with_edge", [False, True])
@pytest.mark.parametrize("persp", [True, False])
def test_raise_interval_equals_horizon_update(closed_form, with_edge, persp):
    """One update at a time, on random states and samples: every kind of previous sample,
    samples above and below the horizon, with and without a near-edge clip."""
    rng = np.random.default_rng(5 + 2 * closed_form + with_edge)
    n = 400
    falloff = make_falloff("rational", 0.7)
    p = np.stack([rng.uniform(-1, 1, n), rng.uniform(1.0, 3.0, n)], -1)
    if persp:
        vv = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    else:
        vv = np.tile([0.0, -1.0], (n, 1))
    t = np.stack([-vv[:, 1], vv[:, 0]], -1)
    th = rng.uniform(0.2, math.pi - 0.2, n)
    c, s = np.cos(th), np.sin(th)
    state = HorizonState(p, vv, t, c, s)
    # a first sample sets a horizon and a previous point; then random kinds
    kinds = rng.integers(0, 3, n)
    state.prev = p + rng.normal(scale=0.3, size=p.shape) * np.array([1.0, 0.2])
    state.prev[:, 0] = np.abs(state.prev[:, 0] - p[:, 0]) * np.sign(t[:, 0] + 1e-300) + p[:, 0]
    state.prev_kind = kinds.astype(np.int8)
    ang = rng.uniform(0.3, math.pi - 0.3, n)
    state.h = np.stack([np.cos(ang), np.sin(ang)], -1)
    sample = p + rng.uniform(0.05, 2.0, (n, 1)) * (
        rng.normal(size=(n, 2)) * 0.3 + t * 1.0)
    valid = rng.random(n) > 0.1
    edge = None
    if with_edge:
        edge = sample + rng.normal(scale=0.2, size=(n, 2))
        edge = edge / edge[:, 1:] if persp else edge
    scalars = [O.Horizon(tuple(p[i]), tuple(vv[i]), tuple(t[i]), float(c[i]), float(s[i]),
                         tuple(state.h[i]), tuple(state.prev[i]), int(kinds[i]))
               for i in range(n)]
    horizon_update(state, sample, valid, falloff, camera_perspective=persp, nodes=4,
                   closed_form=closed_form, near_edge=edge)
    raised = 0
    for i, hz in enumerate(scalars):
        before = hz.h
        O.raise_interval(hz, tuple(sample[i]), bool(valid[i]), falloff, perspective=persp,
                         nodes=4, closed_form=closed_form,
                         near_edge=None if edge is None else tuple(edge[i]))
        raised += hz.h != before
        assert abs(hz.integral - state.integral[i]) <= 1e-14, i
        np.testing.assert_allclose(hz.moment, state.moment[i], rtol=0, atol=1e-14)
        np.testing.assert_allclose(hz.h, state.h[i], rtol=0, atol=1e-15)
        assert hz.prev_kind == state.prev_kind[i]
        np.testing.assert_allclose(hz.prev, state.prev[i], rtol=0, atol=0)
    assert raised > n // 10, "the draw must raise the horizon often"


def test_a_normal_perpendicular_to_the_slice_plane():
    """An orthographic wall whose normals are (0, 1, 0): in the slices of alpha = 0 and
    pi the normal is perpendicular to the slice plane (c = s = 0). The scalar receiver
    once divided by |(c, s)| = 0 (ZeroDivisionError) and the vectorised reference started
    that half-slice from a NaN horizon; both start it at (1, 0), as the fast path does,
    and all three agree."""
    from ssffao.camera import OrthographicCamera
    from ssffao.fast.combine import ambient_obscurance as fast_ao
    d = np.full((9, 16), 5.0)
    d[3:6, 9:12] = 4.7
    n = np.zeros((9, 16, 3))
    n[..., 1] = 1.0
    g = GBuffer(d, OrthographicCamera(0.1, 0.1, 8.0, 4.5), 1, 1, n)
    s = Settings(directions=8, radius=1.0)
    with np.errstate(all="raise"):
        ref = ambient_obscurance(g, s).obscurance
    fast = fast_ao(g, s).obscurance
    np.testing.assert_allclose(ref, fast, atol=1e-12)
    assert ref.max() > 0.01
    for r, c in [(4, 8), (4, 12), (2, 3)]:
        a, _ = O.receiver_obscurance(g, s, row=r + g.gy, col=c + g.gx)
        assert abs(a - ref[r, c]) < 1e-12, (r, c, a, ref[r, c])
