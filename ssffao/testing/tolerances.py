"""Tolerances of the kit: how closely an implementation must agree with the NumPy
reference, and the false occlusion each method shows on a plane (measured)."""

from __future__ import annotations

from ..constants import AO_ATOL  # noqa: F401  (absolute AO tolerance against the reference)
from ..constants import GOLDEN_FRAME_ATOL, STAGE_RTOL  # noqa: F401

# the test kit's own agreement tolerances live with every other tolerance, in
# ssffao.constants (their values, units and reasons); importable here as before
from ..constants import PROXY_AO_ATOL, WEIGHT_ATOL  # noqa: E402,F401

# Worst false occlusion of a plane measured over a large sweep (tests/property/README.md),
# with headroom; keys (method, views). Dense is exact to rounding.
PLANE_TOLERANCE = {
    ("dense", 1): 1e-9,
    ("sparse", 1): 1e-9,
    ("ssffao", 1): 3e-3,
    ("ssffao", 2): 1e-1,
    ("mipmap", 1): 1e-1,
}
"""Largest false occlusion ``A`` on a plane (seen >= 5 degrees above grazing) with any
settings of :func:`settings` that keep a near field of at least 8 px (``far_only`` off).
Measured by ``tests/property/plane_sweep.py`` (300 planes, fast path): ssffao one view
3.2e-4 (1.0e-3 in a later CI search: N = 16, B0 = 1), two views 6.2e-2 (a 43 degree tilt
with 14-step bins), mipmap 1.7e-2 (6.2e-2 in a later CI search: B0 = 3, N = 4), sparse and
dense 0 to rounding. Without a near field the proxy sits over the receiver's own
neighbourhood and reaches A = 0.13 (one view), 0.18 (two views), 0.35 (mipmap): the
near field is part of the method, not an option of the proxy."""

PLANE_TOLERANCE_DEFAULT = {
    ("dense", 1): 1e-9,
    ("sparse", 1): 1e-9,
    ("ssffao", 1): 3e-3,
    ("ssffao", 2): 3e-3,
    ("mipmap", 1): 1.5e-2,
}
"""The same with the default :class:`~ssffao.settings.Settings` (N = 16, B0 = 5, far
spacing 0.8, near radius 16 px, tilt 15 degrees for two views), measured by
``tests/property/plane_sweep.py 1000``: 1.2e-3 (one view), 1.0e-3 (two views), 1.7e-3
(mipmap). With the bins of B0 = 10 and far spacing 1 (the defaults until 2026-12-25) the
same sweep of 300 planes gave 2.2e-4, 1.1e-3 and 6.6e-3; the shorter first bins raise the
one-view figure (one plane of a later search: 8.2e-4 with B0 = 5, 5.4e-4 with B0 = 10).
One view's bound is that of :data:`PLANE_TOLERANCE`, whose near fields of 8-16 px include
the defaults'."""
