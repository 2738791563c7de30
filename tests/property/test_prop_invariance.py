"""Symmetries of AO: scaling the scene about the camera, and transposing a square buffer.

* Scale: depth and falloff radius (and an orthographic camera's pixel size) times the
  same factor leave A unchanged within ``1e-9`` (absolute; A is in [0, 1]). Every method,
  both implementations. The factor is ``10^[-3, 3]`` for dense and sparse, a power of two
  ``2^[-10, 10]`` (exact in floating point) for the proxy methods: a bin stores its
  highest point, and where two samples tie exactly (a plateau of equal depths) the
  rounding of ``depth * 10`` decides which one is highest, moves the stored point by a
  step and A by up to 2e-4 (found by the CI search, identical in both implementations).
* Transpose: a square buffer with ``fx = fy`` (``sx = sy``), ``cx = cy``, ``gx = gy`` and
  ``N`` a multiple of 4 (the directions map onto themselves) gives the transposed A
  within ``1e-9``; the transposition is the mirror ``(x, y, z) -> (-y, -x, z)`` of the
  scene and the sheet's triangulation (split along the main diagonal) is symmetric.
  This holds to ``1e-9`` for dense marching. The far-field methods (ssffao, mipmap,
  sparse) agree only on average (mean |difference| over the receivers at most
  :data:`TRANSPOSE_FAR_MEAN_TOL`; single pixels differ by up to 0.06 in the CI search):
  their proxy bins and sample schedule are laid out in steps of ``B0`` (``B0 2^l`` per
  LOD level) from the low end ``m0 = floor(min s)`` of each sweep orientation's extent,
  and the transpose maps an orientation ``alpha`` in ``(pi/2, pi)`` onto the reverse of
  orientation ``alpha + pi/2`` (mod ``pi``), whose bins start at the other end of the
  buffer; so the two buffers' bins are not mirror images unless the extent is a multiple
  of the bin size, and a receiver whose far field starts in a different bin sees
  different maxima. Anchoring every level's bins at ``s = 0`` would make the layout
  mirror-symmetric; it is not done. The tolerance is twice the largest mean the CI search
  has found (0.0051: ``N = 4``, an 8x8 inner buffer of constant rows, where one bin is an
  eighth of the extent); a mirrored direction (``+sin`` in ``T``, planted) gives a
  mean of 0.10.
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.camera import OrthographicCamera
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings

METHODS = ["ssffao", "mipmap", "sparse", "dense"]
TOL = 1e-9
TRANSPOSE_FAR_MEAN_TOL = 1e-2


def _ao(impl, method):
    return T.reference_ao(method) if impl == "reference" else T.fast_ao(method)


# the reference is ~10x slower: smaller buffers keep each example well under a second
SIZES = {"reference": dict(inner=(8, 24), guard=(0, 4)), "fast": dict(inner=(12, 40))}


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("method", METHODS)
@given(data=st.data(), log_factor=st.floats(-3.0, 3.0), power=st.integers(-10, 10))
def test_scaling_the_scene_leaves_ao_unchanged(impl, method, data, log_factor, power):
    g = data.draw(T.gbuffers(**SIZES[impl]))
    s = data.draw(T.settings(scale=T.scene_scale(g)))
    factor = 10.0 ** log_factor if method in ("dense", "sparse") else 2.0 ** power
    T.check_scale_invariance(_ao(impl, method), g, s, factor, tol=TOL)


@pytest.mark.parametrize("impl", ["reference", "fast"])
@pytest.mark.parametrize("method", METHODS)
@given(data=st.data())
def test_transposing_the_buffer_transposes_ao(impl, method, data):
    size = SIZES[impl]["inner"]
    g = data.draw(T.gbuffers(inner=size, guard=(1, 4), symmetric_camera=True))
    s = data.draw(T.settings(scale=T.scene_scale(g), directions=(4, 8, 16)))
    if method == "dense":
        T.check_transpose(_ao(impl, method), g, s, tol=TOL)
        return
    ao = _ao(impl, method)
    a = ao(g, s)
    b = ao(T.transposed_gbuffer(g), s).T
    rec = np.isfinite(g.depth[g.inner])
    if not rec.any():
        return
    diff = np.abs(a - b)[rec]
    assert diff.mean() <= TRANSPOSE_FAR_MEAN_TOL, (
        f"{method}: mean |A(transposed) - A.T| = {diff.mean():.3g} over {rec.sum()} "
        f"receivers (max {diff.max():.3g}), settings {s}")


@pytest.mark.parametrize("impl", ["reference", "fast"])
def test_edge_march_is_symmetric(impl):
    d = np.full((8, 8), 10.0)
    d[0, 0] = d[0, 7] = d[7, 0] = d[7, 7] = 7.0   # four bumps in the corners
    g = GBuffer(d, OrthographicCamera(1.0, 1.0, 4.0, 4.0))  # no guard band
    s = Settings(directions=4, falloff="constant", radius=100.0)
    a = _ao(impl, "dense")(g, s)
    # the middles of the four edges see the same two bumps
    np.testing.assert_allclose([a[3, 0], a[3, 7], a[0, 3], a[7, 3]], a[0, 3], atol=1e-9)
