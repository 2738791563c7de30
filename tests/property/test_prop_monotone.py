"""With F = 1, raising the height field (moving pixels toward the camera) never lowers A.

``F = 1`` is the ``constant`` falloff with a radius a million times the scene's extent
(:func:`T.unit_falloff_settings`; ``F(0) = 1``, non-increasing). Raised pixels keep their
sky status and are lowered in depth by a factor in ``[0.05, 0.99]``; both buffers carry the
original normals, and only receivers whose own depth is unchanged are compared (a
receiver that moves, or whose normal turns, may legitimately see less). Then the solid
behind the sheet only grows, and with it the occluded part of every hemisphere.

* dense (both implementations), tolerance 1e-9: the horizon of each slice is a maximum
  over the march's samples, and every sample only rises;
* the screen-space ray-traced reference (16 rays, same seed: the same rays), 1e-9: every
  ray's hit can only come closer;
* the proxy methods: a bin keeps its highest point, so raising some other sample of the
  bin leaves the bin unchanged -- but raising a sample *above* the current highest
  point moves the stored point along the bin (the highest point jumps to a new
  position), and the averaged sector point, the clipped segment and the footprint's
  near-edge wall all move with it; two views' support lines pivot; mipmap texels
  average. None of these is monotone in the samples, so A of a single pixel can drop
  (by up to 0.05 in the CI searches); the test bounds the mean drop
  (:data:`PROXY_MEAN_DROP`).
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.falloff import make_falloff
from ssffao.raytrace import screen_space_reference

TOL = 1e-9
SIZES = {"reference": dict(inner=(8, 24), guard=(0, 4)), "fast": dict(inner=(12, 40))}


def _ao(impl, method):
    return T.reference_ao(method) if impl == "reference" else T.fast_ao(method)


def _case(data, impl, **settings_kw):
    g = data.draw(T.gbuffers(**SIZES[impl]))
    s = data.draw(T.settings(scale=T.scene_scale(g), **settings_kw))
    s = T.unit_falloff_settings(s, g)
    raised = data.draw(T.raised_depths(g))
    return g, s, raised


@pytest.mark.parametrize("impl", ["reference", "fast"])
@given(data=st.data())
def test_dense_is_monotone(impl, data):
    g, s, raised = _case(data, impl)
    T.check_monotone_heightfield(_ao(impl, "dense"), g, s, raised, tol=TOL)


@given(g=T.gbuffers(inner=(6, 14), guard=(0, 3)), data=st.data())
def test_ray_traced_reference_is_monotone(g, data):
    raised = data.draw(T.raised_depths(g))
    s = T.unit_falloff_settings(data.draw(T.settings()), g)
    f = make_falloff("constant", s.radius)

    def ao(gbuffer, settings):
        return screen_space_reference(gbuffer, f, rays=16, processes=1, seed=7)

    T.check_monotone_heightfield(ao, g, s, raised, tol=TOL)


# Single pixels can drop a lot: CI searches found 0.05 (ssffao, two views: 0.490 -> 0.439
# with 108 pixels raised) and 9.2e-3 (one view). What holds is the average: over the
# receivers whose depth is unchanged, mean A does not drop by more than PROXY_MEAN_DROP.
PROXY_MEAN_DROP = 2e-3


@pytest.mark.parametrize("method, views", [("ssffao", 1), ("ssffao", 2), ("mipmap", 1),
                                           ("sparse", 1)])
@given(data=st.data())
def test_proxy_methods_monotone_on_average(method, views, data):
    g, s, raised = _case(data, "fast", views=views)
    normals = g.view_normals()
    ao = _ao("fast", method)
    a0 = ao(T.with_normals(g, normals=normals), s)
    a1 = ao(T.with_normals(g, depth=raised, normals=normals), s)
    d0 = np.asarray(g.depth, np.float64)[g.inner]
    d1 = np.asarray(raised, np.float64)[g.inner]
    same = np.isfinite(d0) & (d0 == d1)
    if not same.any():
        return
    drop = float(np.mean((a0 - a1)[same]))
    worst = float(np.max((a0 - a1)[same]))
    assert drop <= PROXY_MEAN_DROP, (
        f"{method} ({views} views): raising the height field lowered mean A by {drop:.3g} "
        f"over {int(same.sum())} unchanged receivers (worst pixel {worst:.3g}); settings {s}")
