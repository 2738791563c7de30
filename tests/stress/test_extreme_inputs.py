"""Extreme but valid inputs give finite obscurance in [0, 1], the same in both
implementations, or a clear error -- never NaN, never a crash.

Each case is one the robustness review found failing: normals perpendicular to the
view ray (once a division by zero in the fast path's start horizon), depths from 1e-6
to 1e6 in one buffer, whole scenes at 1e-150..1e150 (AO is scale invariant; both paths
scale the scene by a power of two to unit median depth first, exactly), focal lengths
outside any real camera (refused by name).
"""

import numpy as np
import pytest

from ssffao import testing as T
from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings

IMPLS = ["reference", "fast"]
FAST_TOL = 1e-9


def _both(g, s, method="ssffao"):
    ref = T.reference_ao(method)(g, s)
    fast = T.fast_ao(method)(g, s)
    for name, a in (("reference", ref), ("fast", fast)):
        assert np.all(np.isfinite(a)), f"{name}: non-finite obscurance"
        assert a.min() >= 0.0 and a.max() <= 1.0, f"{name}: outside [0, 1]"
    np.testing.assert_allclose(fast, ref, atol=FAST_TOL)
    return ref


def _bumpy(h=18, w=24, seed=0):
    rng = np.random.default_rng(seed)
    return 4.0 + rng.random((h, w))


def test_normals_perpendicular_to_the_view_ray():
    g = GBuffer(np.full((9, 16), 5.0), OrthographicCamera(1.0, 1.0, 8.0, 4.5),
                normals=np.broadcast_to([1.0, 0.0, 0.0], (9, 16, 3)).copy())
    a = _both(g, Settings(directions=8, radius=1.0))
    assert a.max() > 0.0


def test_one_far_pixel():
    g = GBuffer(np.array([[1.0, 1.0], [1e8, 1.0]]), PerspectiveCamera(1.0, 1.0, 1.0, 1.0))
    _both(g, Settings(directions=4, radius=3.0))


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse", "dense"])
def test_log_uniform_depth_over_twelve_decades(method):
    rng = np.random.default_rng(1)
    d = 10.0 ** rng.uniform(-6, 6, (27, 48))
    g = GBuffer(d, PerspectiveCamera(30.0, 30.0, 24.0, 13.5))
    _both(g, Settings(directions=8, radius=1.0), method)


@pytest.mark.parametrize("factor", [1e-150, 1e-80, 1e80, 1e150, 5e299 / 5.0])
def test_scaled_scenes_give_the_same_ao(factor):
    cam = PerspectiveCamera(20.0, 20.0, 12.0, 9.0)
    s = Settings(directions=8, radius=1.5)
    base = _both(GBuffer(_bumpy(), cam), s)
    scaled = _both(GBuffer(_bumpy() * factor, cam), s.replace(radius=1.5 * factor))
    np.testing.assert_allclose(scaled, base, atol=1e-9)


def test_scaled_orthographic_scene():
    s = Settings(directions=8, radius=1.5)
    base = _both(GBuffer(_bumpy(), OrthographicCamera(0.2, 0.2, 12.0, 9.0)), s)
    big = _both(GBuffer(_bumpy() * 1e120, OrthographicCamera(0.2e120, 0.2e120, 12.0, 9.0)),
                s.replace(radius=1.5e120))
    np.testing.assert_allclose(big, base, atol=1e-9)


def test_subnormal_depth():
    cam = PerspectiveCamera(20.0, 20.0, 12.0, 9.0)
    s = Settings(directions=8, radius=1.5)
    base = _both(GBuffer(_bumpy(), cam), s)
    tiny = _both(GBuffer(_bumpy() * 2.0 ** -1040, cam), s.replace(radius=1.5 * 2.0 ** -1040))
    # subnormal depths carry fewer bits: the same AO to what those bits can say
    np.testing.assert_allclose(tiny, base, atol=1e-6)


@pytest.mark.parametrize("kw, match", [
    (dict(fx=1e-160, fy=1e-160), "fx must be between"),
    (dict(fx=1e13, fy=1e13), "fx must be between"),
    (dict(fx=1.0, fy=1e4), "within 1000x"),
])
def test_impossible_focal_lengths_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        PerspectiveCamera(kw["fx"], kw["fy"], 0.0, 0.0)


def test_an_orthographic_pixel_far_from_the_depth_scale_is_refused():
    g = GBuffer(_bumpy(), OrthographicCamera(1e100, 1e100, 12.0, 9.0))
    for impl in IMPLS:
        ao = T.reference_ao("ssffao") if impl == "reference" else T.fast_ao("ssffao")
        with pytest.raises(ValueError, match="orthographic pixel size"):
            ao(g, Settings(directions=4, radius=1.0))
