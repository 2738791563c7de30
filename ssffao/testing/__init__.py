"""Property-testing kit for ssffao and its ports: Hypothesis strategies for random cameras,
depth buffers, G-buffers and settings, and plain invariant checks that any implementation
can be run through.

How a port uses it
------------------
A port (GPU, C++, another language binding...) wraps its AO entry point as a callable

    ao_fn(gbuffer: ssffao.GBuffer, settings: ssffao.Settings) -> ndarray (H', W')

returning the obscurance ``A`` of the inner image (sky pixels 0), then calls the checks
from its own tests, with scenes drawn by the strategies::

    from hypothesis import given, strategies as st
    from ssffao import testing as T

    def my_ao(gbuffer, settings):
        return my_port.obscurance(gbuffer.depth, gbuffer.camera, ...)

    @given(g=T.gbuffers(kinds=("plane",), dtypes=("float64",)), data=st.data())
    def test_plane(g, data):
        s = data.draw(T.settings(scale=T.scene_scale(g), far_only=False,
                                 near_radius=st.floats(8.0, 16.0)))
        T.check_plane_unoccluded(my_ao, g, s, tol=T.PLANE_TOLERANCE["ssffao", 1])

    @given(case=T.ao_cases(), data=st.data())
    def test_matches_reference(case, data):
        g, s = case
        T.check_close(my_ao(g, s), T.reference_ao("ssffao")(g, s),
                      atol=1e-6, what="AO vs the NumPy reference")

    def test_known_invariants():
        T.check_known_invariants(my_ao)

The invariant checks (a plane, scale, monotonicity, transposition) compare an AO with
itself or with 0, so an AO of 0 passes them all; :func:`check_known_invariants` runs each
of them on a step with a known, positive answer and fails it. Every draw of
:func:`ao_cases` carries a stamped occluder (:func:`occluded_cases`), so that the examples
have an answer that a wrong port can miss.

Every ``check_*`` raises :class:`AssertionError` with a message naming the worst pixel
(or bin) and the numbers, and returns the measured worst deviation so that a sweep can
record it. Stage checks (:func:`check_proxy_conservative`, :func:`check_running_sums`,
:func:`check_sector_average`, :func:`check_slice_weights`) take duck-typed containers
with the attributes of :class:`ssffao.reference.proxy.ProxyLevel` / ``Proxy`` (``points``,
``valid``, ``support``, ``k0``, ``size``, ``sums``, ``counts``; ``grid.m0``), so a port
copies its buffers into NumPy arrays of those shapes.

Strategies keep buffers small (inner 12..40 px per side by default) so that the NumPy
reference runs in a fraction of a second per example. Per-pixel randomness (noise, sky
holes) comes from a drawn seed, so Hypothesis shrinks the parameters of a scene (its kind,
size, camera, depth scale) rather than thousands of pixel values.

Tolerances
----------
:data:`AO_ATOL` (1e-9) is the agreement asked of a port against the reference for the
dense and sparse methods. The proxy methods (ssffao, mipmap) keep a bin's highest point,
and where samples tie exactly one rounding can pick another of them: the property suite
holds the fast path to 1e-6 against the reference there
(:data:`ssffao.testing.tolerances.PROXY_AO_ATOL`). A port in float32 is held to
percentiles instead, with :func:`check_close_float32` (measured bounds:
docs/ALGORITHM.md, "Precision").
:data:`PLANE_TOLERANCE` holds the false occlusion measured on planes per method and view
count (``tests/property/plane_sweep.py`` measures them; ``tests/property/README.md``): the dense
estimator is exact to rounding; a conservative proxy sits *above* a tilted plane (the
highest point of a bin, averaged over a sector's lines, lies on the plane only
approximately, and two views' support-line intersection lies above the plane by a
tilt-dependent amount), so the proxy methods report a small false occlusion.

Hypothesis is only needed for the strategies; the checks need NumPy alone.

Modules
-------
:mod:`~ssffao.testing.tolerances` (agreement and plane bounds),
:mod:`~ssffao.testing.scenes` (planes, scaling, transposition, ``reference_ao`` /
``fast_ao``), :mod:`~ssffao.testing.checks` (whole-image invariants),
:mod:`~ssffao.testing.stages` (proxy, running sums, sector average, slice weights),
:mod:`~ssffao.testing.known` (checks with a positive known answer: every half-slice
integrated exactly on a sky-free buffer, a step and a pit seen by either camera, the
unit-bins identity), :mod:`~ssffao.testing.known_invariants` (the invariant checks on
the step profile), :mod:`~ssffao.testing.profiles` (the continuous answer by quadrature
over the hemisphere for profiles extruded along the rows, either camera, any normal) and
:mod:`~ssffao.testing.strategies` (Hypothesis). Every public name is re-exported here.
"""

from __future__ import annotations

from .checks import (check_close, check_close_float32, check_monotone_heightfield,
                     check_plane_unoccluded, check_rejects, check_scale_invariance,
                     check_transpose)
from .known_invariants import check_known_invariants
from .known import (PIT_TOLERANCE, STEP_PROFILE_ERROR, STEP_PROFILE_RATIONAL_ERROR, check_pit,
                    check_step_profile, check_unit_bins, pit_obscurance, pit_profile,
                    slice_obscurance, step_profile, step_profile_obscurance,
                    step_profile_tolerance, unit_bins_settings)
from .profiles import (column_profile, column_profile_obscurance, cosine_grid, ortho_profile,
                       polyline_hits, profile_obscurance)
from .scenes import (fast_ao, plane_depth, plane_normal_visible, reference_ao, scaled_gbuffer,
                     scaled_settings, scene_scale, transposed_gbuffer, unit_falloff_settings,
                     with_normals)
from .stages import (check_proxy_conservative, check_running_sums, check_sector_average,
                     check_slice_weights)
from .strategies import (CAMERA_KINDS, DEPTH_KINDS, SKY_KINDS, ao_cases, bad_depths, cameras,
                         depth_buffers, gbuffers, raised_depths, settings)
from .strategies import (FAR_ONLY_REACH, OCCLUDED_RADIUS_REL, OCCLUDER_KINDS, occluded_cases,
                         with_occluder)
from .tolerances import AO_ATOL, PLANE_TOLERANCE, PLANE_TOLERANCE_DEFAULT

__all__ = [
    # constants
    "AO_ATOL", "PLANE_TOLERANCE", "PLANE_TOLERANCE_DEFAULT", "DEPTH_KINDS", "SKY_KINDS", "CAMERA_KINDS",
    "OCCLUDER_KINDS", "OCCLUDED_RADIUS_REL", "FAR_ONLY_REACH",
    # scene helpers
    "plane_depth", "plane_normal_visible", "scene_scale", "scaled_gbuffer",
    "scaled_settings", "transposed_gbuffer", "with_normals", "unit_falloff_settings",
    "reference_ao", "fast_ao",
    # checks
    "check_close", "check_close_float32", "check_plane_unoccluded", "check_scale_invariance",
    "check_monotone_heightfield", "check_transpose", "check_proxy_conservative",
    "check_running_sums", "check_sector_average", "check_slice_weights",
    "check_rejects", "check_step_profile", "check_pit", "check_unit_bins",
    "check_known_invariants",
    # known answers
    "STEP_PROFILE_ERROR", "STEP_PROFILE_RATIONAL_ERROR", "PIT_TOLERANCE", "slice_obscurance",
    "step_profile", "step_profile_obscurance", "step_profile_tolerance", "pit_profile",
    "pit_obscurance", "unit_bins_settings",
    # quadrature over the hemisphere (extruded profiles)
    "ortho_profile", "column_profile", "column_profile_obscurance", "profile_obscurance",
    "polyline_hits", "cosine_grid",
    # strategies
    "cameras", "depth_buffers", "gbuffers", "settings", "ao_cases", "raised_depths",
    "bad_depths", "with_occluder", "occluded_cases",
]
