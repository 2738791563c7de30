"""Known answers over random scenes: with unit bins (``B0 = 1``, one view, no sector
averaging, no LOD, no near field, the four axis directions) ``ssffao``'s far field is the
dense estimator (:func:`ssffao.testing.check_unit_bins`), to ``T.AO_ATOL``.

Random buffers of every depth kind but the plane (on a plane both give 0) with every kind
of sky, both cameras, float32 and float64 depth, every falloff, both falloff distances,
1 to 16 quadrature nodes (midpoint or closed form) and every skip, for the NumPy
reference and the fast path each against itself. Measured over 300 random examples per
implementation (8 to 16 px, all depth kinds): ``|ssffao - dense|`` at most 6.3e-15
(reference) and 4.5e-13 (fast); about two thirds of the draws have ``A > 1e-3``
somewhere. Every (camera, falloff distance) pair gets its own test; each runs half the
profile's examples.

The fast path's far field forms a sample from the proxy's running sums, its dense march
from the sheet itself, so their coordinates differ by a rounding; on a buffer of eight
decades of depth (1e-2 .. 1e6, the endpoint distance) the CI search found the two
estimators 1.9e-9 apart. The fast path is held to :data:`FAST_TOL` = 1e-8.
"""

import pytest
from hypothesis import given, settings, strategies as st

from ssffao import testing as T

EXAMPLES = max(5, settings().max_examples // 2)
FAST_TOL = 1e-8
NODES = st.sampled_from((1, 2, 4, 8, 16))
small_gbuffers = {kind: T.gbuffers(inner=(8, 16), guard=(0, 3), camera_kinds=(kind,),
                                     kinds=tuple(k for k in T.DEPTH_KINDS if k != "plane"))
                  for kind in T.CAMERA_KINDS}


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("camera", T.CAMERA_KINDS)
@pytest.mark.parametrize("distance", ["segment", "endpoint"])
@settings(max_examples=EXAMPLES)
@given(data=st.data())
def test_unit_bins_reduce_ssffao_to_dense(impl, camera, distance, data):
    g = data.draw(small_gbuffers[camera], label="gbuffer")
    s = data.draw(T.settings(scale=T.scene_scale(g), falloff_distance=distance,
                             quadrature=NODES), label="settings")
    mk = T.reference_ao if impl == "reference" else T.fast_ao
    T.check_unit_bins(mk("ssffao"), mk("dense"), g, s,
                      tol=T.AO_ATOL if impl == "reference" else FAST_TOL)
