"""The fast path's receivers (:mod:`ssffao.fast.receivers`) are the reference's to the
last bit: the same pixels, depths and prepared normals (scaled, normalised, bent into
view where they face away), and the same errors for bad normals."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.camera import PerspectiveCamera
from ssffao.fast.receivers import receivers as fast_receivers
from ssffao.gbuffer import GBuffer
from ssffao.reference.receivers import receivers as reference_receivers


def _pair(g):
    # separate G-buffers: the reference caches its whole-buffer normals
    ref = reference_receivers(GBuffer(g.depth, g.camera, g.gx, g.gy, g.normals))
    fast = fast_receivers(GBuffer(g.depth, g.camera, g.gx, g.gy, g.normals))
    return ref, fast


@given(g=T.gbuffers(inner=(4, 24), guard=(0, 4)), seed=st.integers(0, 2**31),
       log_len=st.floats(-300.0, 300.0), dtype=st.sampled_from(["float32", "float64"]))
def test_fast_receivers_equal_the_reference_bit_for_bit(g, seed, log_len, dtype):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=g.shape + (3,))
    n[rng.random(g.shape) < 0.1] *= np.array([1.0, 1.0, -1e3])     # facing away: bent
    n[rng.random(g.shape) < 0.05] = [0.0, 0.0, -1.0]                # straight away: V
    n = (n * 10.0 ** (log_len if dtype == "float64" else np.clip(log_len, -30, 30))
         ).astype(dtype)
    n[~np.any(n != 0, axis=-1)] = [0.0, 0.0, 1.0]                   # no zero normals
    ref, fast = _pair(GBuffer(g.depth, g.camera, g.gx, g.gy, n))
    np.testing.assert_array_equal(fast.rows, ref.rows)
    np.testing.assert_array_equal(fast.cols, ref.cols)
    np.testing.assert_array_equal(fast.depth, ref.depth)
    np.testing.assert_array_equal(fast.normal, ref.normal)


@given(g=T.gbuffers(inner=(4, 20), guard=(0, 3)))
def test_without_normals_the_reconstruction_is_the_reference(g):
    ref, fast = _pair(g)
    np.testing.assert_array_equal(fast.normal, ref.normal)


@pytest.mark.parametrize("bad", [np.nan, np.inf, 0.0])
@pytest.mark.parametrize("where", ["inner", "guard"])
def test_bad_normals_give_the_reference_error(bad, where):
    depth = np.full((12, 16), 3.0)
    n = np.zeros((12, 16, 3))
    n[..., 2] = 1.0
    r, c = (6, 8) if where == "inner" else (0, 1)
    n[r, c] = [bad, 0.0, 0.0 if bad == 0.0 else 1.0]
    cam = PerspectiveCamera(10.0, 10.0, 8.0, 6.0)
    with pytest.raises(ValueError) as ref:
        reference_receivers(GBuffer(depth, cam, 2, 2, n))
    with pytest.raises(ValueError) as fast:
        fast_receivers(GBuffer(depth, cam, 2, 2, n))
    assert str(fast.value) == str(ref.value) and f"row {r}" in str(fast.value)
