"""The fast path's work skips never change the result.

``skip_sky`` (no proxy steps over sky spans) and ``skip_unreachable`` (a finite-support
falloff stops the far field where nothing can be within reach, and the LOD levels and
sweep segments no sample reaches are not built) are each a proof that the skipped work
cannot change the horizon, so skips on and off must agree to rounding: ``1e-12`` absolute
here (A is in [0, 1]; measured differences are 0). ``skip_converged`` is accepted and
does nothing; it is switched with the others so that a future bound is tested at once.
The bounds themselves are held to the reference's slow predicates in
``test_prop_skip_predicates.py``.

Buffers are drawn with sky and with finite-support falloffs more often than the general
strategies do, so that the skips actually fire; :func:`test_skips_fire` checks that they
do on a scene built for it.
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ssffao import testing as T
from ssffao.camera import PerspectiveCamera
from ssffao.fast.combine import ambient_obscurance
from ssffao.gbuffer import GBuffer
from ssffao.settings import Settings

TOL = 1e-12
SKIPS = ("skip_sky", "skip_unreachable", "skip_converged")
FINITE = ("constant", "linear", "smoothstep")


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse", "dense"])
@given(data=st.data())
def test_skips_on_equal_skips_off(method, data):
    g = data.draw(T.gbuffers(inner=(12, 40)))
    falloffs = st.sampled_from(FINITE + ("rational",))
    s = data.draw(T.settings(scale=T.scene_scale(g), radius_rel=(0.01, 1.0),
                             falloff=falloffs))
    on = ambient_obscurance(g, s.replace(**{k: True for k in SKIPS}), method=method)
    off = ambient_obscurance(g, s.replace(**{k: False for k in SKIPS}), method=method)
    T.check_close(on.obscurance, off.obscurance, atol=TOL, what=f"{method} skips on vs off")


@pytest.mark.parametrize("method", ["ssffao", "mipmap", "sparse"])
@given(data=st.data())
def test_skips_exact_at_the_edges_of_their_proofs(method, data):
    """Where the reach bound is tightest and once failed: anisotropic cameras
    (``fx / fy`` 0.25..4, the larger focal length sets the pixels per radian), a near
    field of at most 1.5 px (the first raise's segment starts at the receiver), one-pixel
    bins, LOD on, finite-support falloffs whose radius spans a few pixels."""
    g = data.draw(T.gbuffers(inner=(12, 36), aspect=(0.25, 4.0)))
    s = data.draw(T.settings(
        scale=T.scene_scale(g), radius_rel=(0.005, 0.5),
        falloff=st.sampled_from(FINITE), b0=st.sampled_from((1, 2)), lod=True,
        near_radius=st.sampled_from((0.0, 0.5, 1.0, 1.5))))
    on = ambient_obscurance(g, s.replace(**{k: True for k in SKIPS}), method=method)
    off = ambient_obscurance(g, s.replace(**{k: False for k in SKIPS}), method=method)
    T.check_close(on.obscurance, off.obscurance, atol=TOL, what=f"{method} skips on vs off")


def test_skip_regression_constant_falloff_one_pixel_bins():
    """The case that once moved A by 0.35: ``B0 = 1``, a 1 px near field, LOD on, a
    constant falloff whose radius spans a few pixels, on a bumpy 32x32 buffer."""
    rng = np.random.default_rng(7)
    cam = PerspectiveCamera(30.0, 30.0, 16.0, 16.0)
    depth = 1.0 + 0.3 * rng.random((32, 32))
    g = GBuffer(depth, cam)
    for fx in (30.0, 48.0):             # square pixels and fx / fy = 1.6
        g = GBuffer(depth, PerspectiveCamera(fx, 30.0, 16.0, 16.0))
        for method in ("ssffao", "mipmap", "sparse"):
            s = Settings(directions=8, b0=1, near_radius=1.0, lod=True, falloff="constant",
                         radius=0.395)
            on = ambient_obscurance(g, s, method=method)
            off = ambient_obscurance(g, s.replace(skip_unreachable=False, skip_sky=False,
                                                  skip_converged=False), method=method)
            T.check_close(on.obscurance, off.obscurance, atol=TOL,
                          what=f"{method} fx={fx} skips on vs off")


def test_skip_regression_narrow_anisotropic_field_of_view():
    """The other case the robustness review found: a narrow field of view with
    ``fx / fy = 1.6`` (and its inverse), ``B0 = 2``, a 15 px near field and a constant or
    linear falloff. The reach bound once took the pixels per radian from ``min(fx, fy)``
    where the larger focal length sets them, and the skip moved A by 0.026."""
    h, w = 40, 48
    y, x = np.mgrid[0:h, 0:w] / w
    rng = np.random.default_rng(0)
    depth = (5 + 0.8 * np.sin(7 * x) * np.cos(5 * y) + np.where(x > 0.5, 0.5, 0)
             + 0.2 * rng.random((h, w)))
    for ratio in (1.6, 1 / 1.6):
        g = GBuffer(depth, PerspectiveCamera(800.0 * ratio, 800.0, w / 2, h / 2))
        for falloff in ("constant", "linear"):
            s = Settings(directions=8, b0=2, near_radius=15.0, falloff=falloff, radius=0.2)
            on = ambient_obscurance(g, s)
            off = ambient_obscurance(g, s.replace(**{k: False for k in SKIPS}))
            assert on.obscurance.max() > 0.01
            T.check_close(on.obscurance, off.obscurance, atol=TOL,
                          what=f"fx/fy={ratio:.3g} {falloff}: skips on vs off")


def test_skip_regression_last_bin_above_the_level_cap():
    """The reach skip's level cap once took the schedule's rule at the reach distance
    itself, but the march's last bin (the first at or beyond it) starts up to a bin later
    and can rise a level there: the capped march sampled a finer bin (A 0.070 against 0
    at pixel (5, 6) of this draw of ``test_skips_exact_at_the_edges_of_their_proofs``:
    ``B0 = 1``, no near field, N = 4, fx / fy = 0.25, a constant falloff of 0.01)."""
    depth = np.ones((12, 12), np.float32)
    depth[:6, :6] = 0.5
    g = GBuffer(depth, PerspectiveCamera(8.506922729426565, 34.02769091770626, 6.0, 6.0))
    s = Settings(directions=4, b0=1, sector_scale=0.0, lod_split=0.0, near_radius=0.0,
                 near_step=0.5, near_exact=False, falloff="constant", radius=0.01,
                 quadrature=1, piece_integral="midpoint")
    on = ambient_obscurance(g, s)
    off = ambient_obscurance(g, s.replace(**{k: False for k in SKIPS}))
    T.check_close(on.obscurance, off.obscurance, atol=TOL, what="skips on vs off")


def _sky_scene():
    """A floor under a sky with a few boxes: half the buffer is sky, the radius is short."""
    h, w = 48, 64
    cam = PerspectiveCamera.from_fov(60.0, w, h)
    rows = np.arange(h)[:, None] + 0.5
    y = (rows - cam.cy) / cam.fy                     # floor 1 below the eye
    depth = np.where(y > 0.02, 1.0 / np.maximum(y, 1e-9), np.inf) * np.ones((1, w))
    depth[30:40, 10:20] *= 0.8
    depth[34:44, 40:52] *= 0.7
    return GBuffer(depth, cam)


def test_skips_fire():
    g = _sky_scene()
    s = Settings(directions=8, falloff="linear", radius=0.5, near_radius=4)
    on = ambient_obscurance(g, s, method="ssffao")
    off = ambient_obscurance(g, s.replace(skip_sky=False, skip_unreachable=False,
                                          skip_converged=False), method="ssffao")
    T.check_close(on.obscurance, off.obscurance, atol=TOL, what="skips on vs off")
    st_on, st_off = on.stats, off.stats
    assert st_on["proxy_steps_built"] < st_off["proxy_steps_built"]
    assert st_on["stopped_by_reach"] > 0
    assert st_on["far_samples"] < st_off["far_samples"]


def test_wide_far_spacing_with_finite_falloff():
    """``far_spacing * 2 pi / N >= 2``: every bin size fits the spacing at once; the
    reach bound caps the level at the levels that exist (once an endless loop)."""
    g = _sky_scene()
    s = Settings(directions=4, far_spacing=2.0, falloff="constant", radius=0.5)
    on = ambient_obscurance(g, s, method="ssffao")
    off = ambient_obscurance(g, s.replace(skip_unreachable=False), method="ssffao")
    T.check_close(on.obscurance, off.obscurance, atol=TOL, what="reach skip on vs off")
