"""Every numeric tolerance and cut-off of ssffao: its value, its unit, why it is there, and
what a float32 port should use in its place.

The modules that use a constant import it from here (and keep its old name importable where
it was: ``ssffao.geometry.HULL_TOL``, ``ssffao.reference.slices.CLIP_EPS``, ...). Both
implementations compute in float64 (docs/ALGORITHM.md, "Precision"), so every value below
is a float64 value. The last column says what a float32 port should use: a measured value
where this repository has measured one (docs/stability.md), "the same" where the constant
is a design choice rather than a guard against rounding, and otherwise "not measured" with
what is known (float32's resolution: ``eps32 = 1.2e-7``, an ulp of ``6.1e-5`` px at
1000 px). The per-frame parameter records of the Numba kernels are another module,
:mod:`ssffao.fast.constants`; the false occlusion measured on planes per method is a
measurement, kept with the test kit (:data:`ssffao.testing.PLANE_TOLERANCE`).

=================================  =================  ===================  ====================================
name                               value              unit                 float32 port
=================================  =================  ===================  ====================================
**sampling and geometry (both implementations)**
---------------------------------------------------------------------------------------------------------------
``HULL_TOL``                       ``1e-9``           px                   not measured; below float32's
                                                                           resolution: a few ulp of the
                                                                           coordinate, or the stencil's edge
                                                                           kinds (no tolerance)
``GRID_EPS``                       ``1e-9``           px                   not measured; below float32's
                                                                           resolution (as ``HULL_TOL``)
``CROSSING_RATE_MIN``              ``1e-12``          edge crossings/px    not measured; float32 ``cos(pi/2)``
                                                                           is ``-4.4e-8``: above the cut, but
                                                                           its first crossing lies beyond any
                                                                           near radius
``EXIT_DISTANCE_MIN``              ``1e-12``          px                   not measured (test kit only)
``LATTICE_MERGE``                  ``1e-9``           px                   not measured; below float32's
                                                                           resolution of ``t`` (ulp ``1.9e-6``
                                                                           at 16 px)
``CLIP_EPS``                       ``1e-9``           fraction of ``QS``   not measured; ``1 - 1e-9`` is 1 in
                                                                           float32, so the guard at the
                                                                           segment's far end vanishes
``EDGE_EPS``                       ``1e-9``           rad (persp.),        not measured; a bin's sample on its
                                                      relative (ortho.)    ray is off it by rounding: a few
                                                                           ulp, about ``1e-6`` in float32
``NARROW_INTERVAL``                ``0.05``           rad                  the same (a choice of the
                                                                           quadrature, not a guard)
``NARROW_SIN``                     ``sin(0.05)``      1                    the same, rounded to float32
``K2_NEGLIGIBLE``                  ``1e32``           1 (``(h / R)^2``)    not measured (``1e32`` itself fits
                                                                           float32, whose largest value is
                                                                           ``3.4e38``)
``LEVEL_RUN_TIE``                  ``1e-6``           bins                 not measured (fast path only: any
                                                                           value above the rounding of the
                                                                           closed form gives the same schedule)
``SPLIT_WINDOW_TIE``               ``1e-9``           relative             not measured (fast path only: the
                                                                           split-test skip's window bound adds
                                                                           it to the level-rise distance; any
                                                                           value above the rule's rounding)
``TIE_RTOL``                       ``1e-9``           relative             not measured; below ``eps32``
``BENT_NORMAL_MIN``                ``1e-12``          1 (unit vectors)     not measured
**input limits**
---------------------------------------------------------------------------------------------------------------
``FOCAL_RANGE``                    ``(1e-6, 1e12)``   px                   not measured
``ASPECT_LIMIT``                   ``1e3``            ratio                not measured
``ORTHO_PIXEL_RANGE``              ``1e12``           ratio                not measured
``DEPTH_RATIO_LIMIT``              ``1e13``           ratio                float32: not measured (its eps,
                                                                           6e-8, puts the collapse near
                                                                           1e7 instead of 1e15)
``UP_PARALLEL``                    ``1e-9``           1 (unit vectors)     not measured
**user falloff tables**
---------------------------------------------------------------------------------------------------------------
``FALLOFF_ONE_TOL``                ``1e-6``           1 (``F``)            the same (above float32's rounding
                                                                           of ``F`` near 1)
``FALLOFF_RANGE_SLACK``            ``1e-12``          1 (``F``)            not measured; below ``eps32``
``FALLOFF_RISE_SLACK``             ``1e-9``           1 (``F``)            not measured; below ``eps32``
``DIVISION_FLOOR``                 ``1e-300``         as the denominator   ``1e-300`` is 0 in float32: the
                                                                           smallest normal float32, ``1.2e-38``
**files**
---------------------------------------------------------------------------------------------------------------
``AO_SLACK``                       ``1e-6``           1 (visibility)       the same (above float32's rounding
                                                                           near 1, ``6e-8``)
``RIGID_ATOL``                     ``1e-5``           1 (``R R^T - I``)    the same: it admits a rotation
                                                                           stored in float32
``CAMERA_MATCH_TOL``               ``1e-9``           relative and abs.    not measured
**ray-traced ground truth (Embree, itself single precision)**
---------------------------------------------------------------------------------------------------------------
``ORIGIN_OFFSET``                  ``1e-4``           relative             the same: chosen for Embree's
                                                                           float32
``INSIDE_PROBE``                   ``0.05``           pixel footprints     the same: chosen for Embree's
                                                                           float32
**procedural scenes**
---------------------------------------------------------------------------------------------------------------
``DEGENERATE_AREA``                ``1e-12``          scene units^2        none (scene construction, not
                                                                           ported)
``WALL_SLACK``                     ``1e-9``           scene units          none (scene construction)
``GROUND_OFFSET``                  ``1e-4``           model sizes          none (scene construction)
**agreement (test kit, golden vectors)**
---------------------------------------------------------------------------------------------------------------
``AO_ATOL``                        ``1e-9``           1 (``A``)            measured (docs/ALGORITHM.md,
                                                                           "Precision", a float32 translation
                                                                           of the scalar reference): no
                                                                           per-pixel bound holds; use
                                                                           ``FLOAT32_AO_MEAN_ABS`` and
                                                                           ``FLOAT32_AO_WORST``; plain float32
                                                                           running sums add their own error
                                                                           (docs/stability.md)
``FLOAT32_AO_MEAN_ABS``            ``1e-3``           1 (``A``)            (float32 only) mean of
                                                                           ``|A_port - A|`` over the pixels
``FLOAT32_AO_WORST``               ``5e-2``           1 (``A``)            (float32 only) any one pixel
``PROXY_AO_ATOL``                  ``1e-6``           1 (``A``)            not measured (a port's maxima may tie
                                                                           differently, as the fast path's)
``WEIGHT_ATOL``                    ``1e-12``          rad (``W``)          not measured
``STEP_PROFILE_ERROR``             ``0.06``           1 (``A``) x nodes^2  the same (the midpoint rule's error,
                                                                           not rounding)
``STEP_PROFILE_RATIONAL_ERROR``    ``2e-6``           1 (``A``)            not measured
``GOLDEN_FRAME_ATOL``              ``1e-12``          1 (frames, ``W``)    not measured
``GOLDEN_PROXY_TOL``               ``1e-10``          view units, rel.     not measured
``STAGE_RTOL``                     ``1e-12``          relative             not measured
``PLANE_RTOL``                     ``1e-9``           relative             not measured (the check adds 64 ulp
                                                                           of the depth's own dtype)
``SKIP_PREDICATE_RTOL``            ``1e-12``          relative             not measured (test kit only)
``BENT_MOMENT_MIN``                ``1e-12``          of the full moment   not measured; a few ulp of float32
``QUADRATURE_START``               ``1e-9``           relative to the      none (the test kit's quadrature
                                                      scene's extent       answers, computed in float64)
=================================  =================  ===================  ====================================
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "HULL_TOL", "GRID_EPS", "CROSSING_RATE_MIN", "EXIT_DISTANCE_MIN", "LATTICE_MERGE", "CLIP_EPS",
    "EDGE_EPS",
    "NARROW_INTERVAL", "NARROW_SIN", "K2_NEGLIGIBLE", "LEVEL_RUN_TIE", "SPLIT_WINDOW_TIE", "TIE_RTOL", "BENT_NORMAL_MIN",
    "FOCAL_RANGE", "ASPECT_LIMIT", "ORTHO_PIXEL_RANGE", "UP_PARALLEL",
    "DEPTH_RATIO_LIMIT",
    "FALLOFF_ONE_TOL", "FALLOFF_RANGE_SLACK", "FALLOFF_RISE_SLACK", "DIVISION_FLOOR",
    "AO_SLACK", "RIGID_ATOL", "CAMERA_MATCH_TOL", "ORIGIN_OFFSET", "INSIDE_PROBE",
    "DEGENERATE_AREA", "WALL_SLACK", "GROUND_OFFSET",
    "AO_ATOL", "FLOAT32_AO_MEAN_ABS", "FLOAT32_AO_WORST", "PROXY_AO_ATOL", "WEIGHT_ATOL", "STEP_PROFILE_ERROR",
    "STEP_PROFILE_RATIONAL_ERROR", "GOLDEN_FRAME_ATOL", "GOLDEN_PROXY_TOL", "STAGE_RTOL",
    "PLANE_RTOL",
    "SKIP_PREDICATE_RTOL", "BENT_MOMENT_MIN",
    "QUADRATURE_START",
]

# -- sampling and geometry (both implementations) ---------------------------------------

#: Slack of the hull test ``1/2 <= u <= W - 1/2`` and of edge snapping (px): rounding of
#: rotated sweep and march coordinates (``cos(3 pi / 2) = -1.8e-16``) must not push an
#: edge sample out of the hull or into the wrong triangle.
HULL_TOL = 1e-9

#: Slack of the sweep grid's extent (px): a buffer corner that rounds to just past an
#: integer coordinate adds no line or step, so axis-aligned grids sit on pixel centres.
GRID_EPS = 1e-9

#: Edge crossings per pixel below which a family of edges (columns, rows, diagonals) is not
#: crossed by the dense march: the march runs along it (the known-answer oracle: a screen
#: direction component below it does not move along that axis).
CROSSING_RATE_MIN = 1e-12

#: Distance (px) from the receiver within which a slice of the known-answer oracle
#: (:mod:`ssffao.testing.known`) leaves the hull of pixel centres: it sees no occluder.
EXIT_DISTANCE_MIN = 1e-12

#: Distance (px) within which two edge crossings of the dense march are one lattice point
#: (a column, a row and a diagonal through one pixel centre), kept once.
LATTICE_MERGE = 1e-9

#: A far-field clip closer than this fraction of the segment ``QS`` to either of its ends
#: is no clip (the moved end point would coincide with an end to rounding).
CLIP_EPS = 1e-9

#: A far-field sample within this angle (rad; orthographic: this fraction of its ``a``) of
#: its bin's near-edge view ray lies on the ray, and its raise is not clipped: the sample
#: is then the bin's first sample itself (one line, the first sample the highest), and the
#: clip's ``lam`` near 1 would decide by rounding (docs/ALGORITHM.md 2.6).
EDGE_EPS = 1e-9

#: Raised intervals narrower than this (rad) get one quadrature node, and their angle
#: comes from the arcsine series (error below 1e-12) instead of ``atan2``.
NARROW_INTERVAL = 0.05

#: ``sin(NARROW_INTERVAL)``: the narrow test on the interval's sine, without an angle.
NARROW_SIN = float(np.sin(NARROW_INTERVAL))

#: ``k^2 = (h / R)^2`` (a segment's distance ``h`` from the receiver over the radius) beyond
#: which a piece of the rational falloff's closed-form integral adds 0 (``F < 1e-32``).
K2_NEGLIGIBLE = 1e32

#: Distance (bins) from the closed-form level-rise threshold within which the fast
#: schedule lets the rule itself decide (the closed form rounds; the rule is exact).
LEVEL_RUN_TIE = 1e-6

#: The split-test skip's bound on the sector windows of a level
#: (:func:`ssffao.fast.schedule.split_windows`) takes the level-rise distance this much
#: (relative) beyond the rule's threshold, so that the rule's rounding at a tie stays inside.
SPLIT_WINDOW_TIE = 1e-9

#: Normals from depth: a forward and a backward difference within this relative distance
#: of each other are a ramp, and the central difference is used.
TIE_RTOL = 1e-9

#: A normal bent into view shorter than this (it pointed straight away from the viewer)
#: is replaced by the view vector.
BENT_NORMAL_MIN = 1e-12

# -- input limits -----------------------------------------------------------------------

#: Focal lengths (px) a perspective camera may have: below 1e-6 the rays of a buffer's
#: pixels are 1e6 wide per pixel (squared, they leave float64 for buffers of any size),
#: above 1e12 the field of view is below 1e-9 radians per thousand pixels (use an
#: orthographic camera).
FOCAL_RANGE = (1e-6, 1e12)

#: ``fx / fy`` (``sx / sy``) must lie within this factor of 1: beyond it one screen axis
#: carries no geometry to float64.
ASPECT_LIMIT = 1e3

#: An orthographic pixel may be at most this many times larger or smaller than the scene's
#: median depth (beyond it the scene is flat, or a needle, to float64).
ORTHO_PIXEL_RANGE = 1e12

#: The farthest finite depth of a buffer may be at most this many times its nearest. Past
#: about 1e15 (float64's ``1 / eps``) a near occluder seen from a far receiver is lost:
#: its offset from the receiver's view ray is below the rounding of the receiver's depth,
#: so on which side of the ray it lies, and how far the horizon rises, is decided by
#: rounding, and two correct implementations differ by up to 1 in A
#: (docs/stability.md, "Depth range"). 1e13 keeps a factor of 100 from there (they
#: agreed to 1.2e-9 at 1e15); it also keeps every depth within 1e+-13 of the median after
#: the scale to a median of about 1, so squares and cross products stay far inside float64.
DEPTH_RATIO_LIMIT = 1e13

#: ``look_at``: an up vector whose cross product with the (unit) viewing direction is
#: shorter than this is parallel to it, and gives no camera frame.
UP_PARALLEL = 1e-9

# -- user falloff tables ----------------------------------------------------------------

#: A user falloff's ``|F(0) - 1|`` may be at most this (it is read from a table of calls).
FALLOFF_ONE_TOL = 1e-6

#: A user falloff's values may lie this far outside ``[0, 1]`` (rounding of the function).
FALLOFF_RANGE_SLACK = 1e-12

#: A user falloff may rise by this much between neighbouring table nodes and still count
#: as non-increasing (rounding of the function).
FALLOFF_RISE_SLACK = 1e-9

#: Floor of a denominator that may be 0 where the quotient is discarded or replaced
#: anyway: it only keeps the division quiet.
DIVISION_FLOOR = 1e-300

# -- files ------------------------------------------------------------------------------

#: AO visibility this far outside ``[0, 1]`` is accepted (and clipped) when written.
AO_SLACK = 1e-6

#: A camera JSON's rotation must have ``R R^T = I`` to this absolute tolerance (it admits
#: matrices written with float32 precision).
RIGID_ATOL = 1e-5

#: Writing a camera JSON with a projection matrix: the camera the matrix gives must equal
#: the camera written to this relative and absolute tolerance, per parameter.
CAMERA_MATCH_TOL = 1e-9

# -- ray-traced ground truth ------------------------------------------------------------

#: Ray origins sit this fraction of their distance toward the camera along each view ray
#: (a receiver's own triangle must not occlude it at Embree's single precision).
ORIGIN_OFFSET = 1e-4

#: The inside test probes at this fraction of a pixel's footprint along each ray.
INSIDE_PROBE = 0.05

# -- procedural scenes ------------------------------------------------------------------

#: Triangles of smaller area (scene units squared) are dropped as degenerate.
DEGENERATE_AREA = 1e-12

#: The canyon's wall points are those strictly between rim and floor, with this slack
#: (scene units) for the rounding of the profile's coordinates.
WALL_SLACK = 1e-9

#: A shared scene's ground plane lies this fraction of the model's size below its lowest
#: point: the model rests on it without z-fighting.
GROUND_OFFSET = 1e-4

# -- agreement (test kit, golden vectors) -----------------------------------------------

#: Absolute AO tolerance of an implementation against the NumPy reference (the fast path
#: agrees to rounding; it is also the default of the invariance checks).
AO_ATOL = 1e-9

#: A float32 port against the reference, the mean of the per-pixel ``|A_port - A|``: most
#: pixels of a float32 port agree to a few float32 roundings, up to a tenth differ where
#: a decision (a window's half-width, a bin's level, a raise one rounding from a tie)
#: flips, so a port is held to the mean and a bound on its worst pixel rather than to a
#: per-pixel tolerance. Set with a margin over what a float32 translation of the scalar
#: reference measured on procedural scenes and the golden cases (docs/ALGORITHM.md,
#: "Precision", generated by benchmarks/float32_port.py).
FLOAT32_AO_MEAN_ABS = 1e-3
#: The largest per-pixel ``|A_port - A|`` of a float32 port (see ``FLOAT32_AO_MEAN_ABS``).
FLOAT32_AO_WORST = 5e-2

#: Golden vectors: frames and slice weights, absolute (unit vectors, angles in radians).
GOLDEN_FRAME_ATOL = 1e-12

#: Per-pixel AO of the fast path against the reference for the proxy methods (ssffao,
#: mipmap): a near-tie in the horizon raise test or in the choice of a bin's highest point
#: can resolve differently in two implementations one rounding apart (on a plane every
#: sample of a bin ties; the property search found such a pixel of a fronto-parallel
#: plane, B0 = 1, LOD). Dense and sparse (no maxima to choose) are held to ``AO_ATOL``.
PROXY_AO_ATOL = 1e-6

#: Slice weights ``W_j`` of the fast path against the reference, radians.
WEIGHT_ATOL = GOLDEN_FRAME_ATOL

#: ``|A - A_exact| <= STEP_PROFILE_ERROR / nodes^2`` in the test kit's step profile for a
#: falloff integrated by the composite midpoint rule: its error on the raised intervals
#: falls as ``1 / nodes^2`` (the measured values are in ``tests/test_testing_known.py``).
STEP_PROFILE_ERROR = 0.06

#: The step profile's bound with ``piece_integral="closed_form"`` (the rational falloff's
#: wide pieces integrated exactly): what is left is the single node of pieces narrower
#: than ``NARROW_INTERVAL``.
STEP_PROFILE_RATIONAL_ERROR = 2e-6

#: Golden vectors: proxy points, supports and sums, absolute (view units) and relative.
GOLDEN_PROXY_TOL = 1e-10

#: Stage checks of the test kit (proxy, running sums, sector averages, slice weights):
#: relative to the largest value of the stage.
STAGE_RTOL = 1e-12

#: A G-buffer is a plane when its points lie within this relative distance of their
#: best-fit plane.
PLANE_RTOL = 1e-9

#: The skips' slow predicates (:mod:`ssffao.reference.skips`): a view ray passing within
#: this fraction of ``reach`` short of it, or a bin starting within this fraction of ``r``
#: (at least this many px) before it, counts as out of reach (rounding, not a skip's error).
SKIP_PREDICATE_RTOL = 1e-12

#: A bent normal's moment shorter than this fraction of the unoccluded hemisphere's
#: (``2 pi / 3``) has no direction (the receiver sees (almost) nothing): the normal is
#: used instead.
BENT_MOMENT_MIN = 1e-12

#: The hemisphere quadrature of the test kit (:mod:`ssffao.testing.profiles`) starts its
#: rays this far toward the camera (relative to the scene's extent), so that rays into
#: the solid at a crease hit the surface at once instead of slipping along it.
QUADRATURE_START = 1e-9
