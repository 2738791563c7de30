"""A plane facing the camera receives A = 0.

Planes of any orientation seen at least 5 degrees above grazing at every pixel (so no
pixel is sky), perspective (any intrinsics) or orthographic, float64 depth (float32
rounding makes a plane bumpy at the 1e-7 level, which an exact estimator sees).

* dense (both implementations) and the screen-space ray-traced reference: exact to
  rounding, ``A < 1e-9``;
* sparse: also ``A < 1e-9`` -- its far-field samples are points of the sheet itself;
* ssffao (1 and 2 views) and mipmap, with a near field of at least 8 px: within the
  measured :data:`T.PLANE_TOLERANCE`; with the default settings within
  :data:`T.PLANE_TOLERANCE_DEFAULT` (the near field is part of the method: without one
  the proxy covers the receiver's own neighbourhood, see ``plane_sweep.py``).

Why a conservative proxy sits above a tilted plane: one view stores the highest point of
each bin; the receiver samples the *average* of those points over the lines of a sector
(and its own sweep line runs up to half a pixel beside it), and where the plane slopes
across the lines the averaged point lies on the plane only approximately -- above it by
up to the height change across the window. Two views store support lines tilted by
+-beta; on a slope steeper than beta both lines touch the bin's highest end and their
intersection lies above the plane by up to ``B tan(slope - beta)``-like amounts, so the
error grows with the bin length and with the difference between the plane's in-slice
slope and the tilts. The mipmap baseline averages depth over texels whose footprints are
cut by the buffer's edge (odd sizes), which puts its samples off the plane.
"""

import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.falloff import make_falloff
from ssffao.raytrace import screen_space_reference
from ssffao.settings import Settings

MIN_GRAZING_DEG = 5.0
planes = T.gbuffers(kinds=("plane",), dtypes=("float64",), min_grazing_deg=MIN_GRAZING_DEG)
small_planes = T.gbuffers(inner=(8, 16), guard=(0, 3), kinds=("plane",),
                          dtypes=("float64",), min_grazing_deg=MIN_GRAZING_DEG)


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("method", ["dense", "sparse"])
@given(g=planes, data=st.data())
def test_point_samplers_see_no_occlusion_on_a_plane(impl, method, g, data):
    """Dense marching and sparse far-field points sample the sheet itself."""
    s = data.draw(T.settings(scale=T.scene_scale(g)))
    ao = T.reference_ao(method) if impl == "reference" else T.fast_ao(method)
    T.check_plane_unoccluded(ao, g, s, tol=1e-9)


@given(g=small_planes, falloff=st.sampled_from(["rational", "linear", "constant"]),
       rel=st.floats(0.05, 3.0))
def test_ray_traced_reference_sees_no_occlusion_on_a_plane(g, falloff, rel):
    f = make_falloff(falloff, rel * T.scene_scale(g))

    def ao(gbuffer, settings):
        return screen_space_reference(gbuffer, f, rays=16, processes=1)

    T.check_plane_unoccluded(ao, g, None, tol=1e-9)


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("method, views", [("ssffao", 1), ("ssffao", 2), ("mipmap", 1)])
@given(g=planes, data=st.data())
def test_proxy_methods_stay_near_zero_on_a_plane(impl, method, views, g, data):
    s = data.draw(T.settings(scale=T.scene_scale(g), views=views, far_only=False,
                             near_radius=st.floats(8.0, 16.0)))
    ao = T.reference_ao(method) if impl == "reference" else T.fast_ao(method)
    T.check_plane_unoccluded(ao, g, s, tol=T.PLANE_TOLERANCE[method, views])


@pytest.mark.parametrize("method, views", [("ssffao", 1), ("ssffao", 2), ("mipmap", 1)])
@given(g=planes, rel=st.floats(0.05, 3.0))
def test_proxy_methods_with_default_settings_on_a_plane(method, views, g, rel):
    s = Settings(radius=rel * T.scene_scale(g), views=views)
    T.check_plane_unoccluded(T.fast_ao(method), g, s,
                             tol=T.PLANE_TOLERANCE_DEFAULT[method, views])
