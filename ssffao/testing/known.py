"""Checks with a positive known answer (NumPy only): a check that an all-zero AO, or a
plausible porting bug, cannot pass.

* :func:`check_step_profile`: an orthographic step seen from above, receivers on the
  floor with a tilted normal, a smooth falloff; the answer of every half-slice is an
  integral over the exact polyline of the slice (:func:`step_profile_obscurance`),
  evaluated here by Gauss-Legendre quadrature. With the near field covering the buffer
  the method's march traces that polyline exactly, so only the method's own quadrature
  of each raised interval (``quadrature`` nodes) separates the two.
* :func:`check_unit_bins`: with one-step bins, one view, no sector averaging, no LOD, no
  near field and the four axis directions, the far field's bins are the sheet's own
  samples on the receiver's line, and ``ssffao`` equals the dense estimator to rounding.
  It exercises the far field (bin indices, the footprint clip) against the dense march.
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import OrthographicCamera
from ..constants import CROSSING_RATE_MIN, EXIT_DISTANCE_MIN
from ..gbuffer import GBuffer
from ..settings import Settings
from .checks import _ao, _receivers_mask, check_close
from .tolerances import AO_ATOL

__all__ = ["step_profile", "step_profile_obscurance", "check_step_profile",
           "unit_bins_settings", "check_unit_bins", "STEP_PROFILE_ERROR",
           "STEP_PROFILE_RATIONAL_ERROR", "step_profile_tolerance"]

STEP_PROFILE_ERROR = 0.06
"""``|A - A_exact| <= STEP_PROFILE_ERROR / nodes^2`` in :func:`check_step_profile` for a
falloff integrated by the composite midpoint rule: its error on the raised intervals falls
as ``1 / nodes^2`` (measured on the default profile with the exponential falloff: 4.0e-4
with 8 nodes, 1.0e-4 with 16, 2.5e-5 with 32)."""

STEP_PROFILE_RATIONAL_ERROR = 2e-6
"""``|A - A_exact|`` bound with ``piece_integral="closed_form"`` (the rational falloff's
wide pieces integrated exactly): what is left is the single node of pieces narrower than
``NARROW_INTERVAL`` (measured: 5e-16 on the default profile, which has none; 7.9e-7 with
16 directions)."""


def step_profile_tolerance(settings: Settings) -> float:
    """The tolerance :func:`check_step_profile` uses for ``settings``."""
    if settings.closed_form:
        return STEP_PROFILE_RATIONAL_ERROR
    return STEP_PROFILE_ERROR / settings.quadrature ** 2


def step_profile(*, size: int = 17, pixel: float = 0.04, depth: float = 1.0,
                 height: float = 0.25, column: int = 11, normal=(0.25, -0.15, 1.0),
                 directions: int = 8, radius: float = 0.3, falloff: str = "rational",
                 quadrature: int = 8, piece_integral: str = "closed_form",
                 falloff_distance: str = "segment"):
    """``(GBuffer, Settings)`` of an orthographic step: a ``size x size`` buffer of
    square pixels (``pixel`` view units), floor at ``depth`` for the columns left of
    ``column``, a plateau ``height`` closer to the camera from ``column`` on (the sheet
    ramps between the two pixel-centre columns), explicit ``normal`` at every pixel; a
    near field that covers the buffer."""
    h = w = int(size)
    cam = OrthographicCamera(pixel, pixel, w / 2, h / 2)
    d = np.full((h, w), float(depth))
    d[:, column:] = depth - height
    n = np.asarray(normal, np.float64)
    n = np.broadcast_to(n / np.linalg.norm(n), (h, w, 3)).copy()
    s = Settings(directions=directions, radius=radius, falloff=falloff,
                 quadrature=quadrature, piece_integral=piece_integral,
                 falloff_distance=falloff_distance,
                 near_radius=float(2 * size), near_exact=True)
    return GBuffer(d, cam, 0, 0, n), s


def _at_receiver(theta):
    return np.zeros_like(theta)


def _ramp_distance(ax, cx, cz):
    """``D(theta)`` along the ray ``(sin theta, cos theta)`` (horizontal, up) from ``P`` to
    the line through the ramp's ends ``(ax, 0)`` and ``(cx, cz)``."""
    ex, ez = cx - ax, cz

    def dist(theta):
        return (ax * ez) / (np.sin(theta) * ez - np.cos(theta) * ex)
    return dist


def _slice_integral(c, s, theta_n, theta_top, dist, falloff, nodes=64):
    """``int_{theta_top}^{theta_n} F(D(theta)) (c cos + s sin) sin dtheta`` (0 if empty),
    with ``D = 0`` below the horizontal (``theta >= pi / 2``)."""
    if not theta_top < theta_n:
        return 0.0
    x, wq = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for lo, hi in ((theta_top, min(theta_n, math.pi / 2)), (math.pi / 2, theta_n)):
        if not lo < hi:
            continue
        th = (hi - lo) / 2 * x + (hi + lo) / 2
        g = (c * np.cos(th) + s * np.sin(th)) * np.sin(th)
        f = falloff(dist(th)) if lo < math.pi / 2 else np.ones_like(th)
        total += (hi - lo) / 2 * float(np.sum(wq * f * g))
    return total


def step_profile_obscurance(gbuffer: GBuffer, settings: Settings, column: int):
    """The exact ``A`` (``(H, W)``; NaN off the floor) of the floor receivers of
    :func:`step_profile` for ``settings.directions`` half-slices.

    In half-slice ``j`` (screen direction ``e_j``) the sheet under ``P``'s line is the
    floor up to the last floor column's centre ``A``, a straight ramp to the first plateau
    column's centre ``C``, then the plateau, all cut at the buffer's hull; the horizon
    is the ramp's highest point within the hull, at elevation ``beta``. Rays between it
    and the horizontal hit the ramp (``D = 0`` when the ramp starts at ``P``), rays
    below the horizontal hit the floor at ``P`` (``D = 0``); a line that leaves the
    buffer at ``P`` sees nothing (off-buffer space is empty). With ``c = n . V``,
    ``s = n . t``, ``theta_n = atan2(c, -s)``: ``I_j = int F(D) (n . w) sin dtheta`` over
    ``[pi/2 - beta, theta_n]`` and ``A = clip(sum_j I_j / (N / 2), 0, 1)`` (the slice
    weights of square orthographic pixels are ``2 pi / N``)."""
    cam = gbuffer.camera
    if cam.is_perspective or cam.sx != cam.sy or gbuffer.gx or gbuffer.gy:
        raise ValueError("step_profile_obscurance needs the buffer of step_profile")
    d = gbuffer.depth
    hgt = float(d[0, 0] - d[0, column])
    p = float(cam.sx)
    h, w = d.shape
    n_dirs = settings.directions
    f = settings.falloff_fn
    nrm = gbuffer.view_normals()
    out = np.full((h, w), np.nan)
    lo_u, hi_u, lo_v, hi_v = 0.5, w - 0.5, 0.5, h - 0.5
    for r in range(h):
        for col in range(column):
            u0, v0 = col + 0.5, r + 0.5
            n = nrm[r, col]
            acc = 0.0
            for j in range(n_dirs):
                a = 2 * math.pi * j / n_dirs
                ca, sa = math.cos(a), math.sin(a)
                t3 = np.array([ca, -sa, 0.0])         # the slice's direction in view space
                c_, s_ = float(n[2]), float(n @ t3)
                theta_n = math.atan2(c_, -s_)
                # where the line leaves the hull
                ts = [math.inf]
                for q0, dq, lo, hi in ((u0, ca, lo_u, hi_u), (v0, sa, lo_v, hi_v)):
                    if dq > CROSSING_RATE_MIN:
                        ts.append((hi - q0) / dq)
                    elif dq < -CROSSING_RATE_MIN:
                        ts.append((lo - q0) / dq)
                t_end = min(ts)
                if not t_end > EXIT_DISTANCE_MIN:
                    continue                          # the line leaves the buffer at P
                beta, dist = 0.0, _at_receiver
                if ca > CROSSING_RATE_MIN:
                    t_a = (column - 0.5 - u0) / ca
                    t_c = (column + 0.5 - u0) / ca
                    if t_a < t_end:
                        t_top = min(t_c, t_end)
                        z_top = hgt * (t_top - t_a) / (t_c - t_a)
                        beta = math.atan2(z_top, t_top * p)
                        ax, cx_, cz = t_a * p, t_top * p, z_top

                        if ax > 0.0:
                            dist = _ramp_distance(ax, cx_, cz)
                acc += _slice_integral(c_, s_, theta_n, math.pi / 2 - beta, dist, f)
            out[r, col] = min(max(acc / (n_dirs / 2), 0.0), 1.0)
    return out


def check_step_profile(ao_fn, *, tol: float | None = None, **profile):
    """``ao_fn`` on :func:`step_profile` (keywords ``profile`` passed on) agrees with
    :func:`step_profile_obscurance` within ``tol`` (default ``STEP_PROFILE_ERROR /
    quadrature^2``, or ``STEP_PROFILE_RATIONAL_ERROR`` for the rational falloff in closed
    form: :func:`step_profile_tolerance`) at every floor receiver. Returns the largest difference. ``ao_fn``
    must honour ``near_radius`` (the near field covers the buffer) and the settings'
    falloff, quadrature and falloff distance; the answer is the segment distance's
    (``falloff_distance="endpoint"`` is a different estimator and is refused)."""
    if profile.get("falloff_distance", "segment") != "segment":
        raise ValueError("check_step_profile compares with the segment falloff distance's "
                         "answer; falloff_distance must be 'segment'")
    g, s = step_profile(**profile)
    column = profile.get("column", 11)
    if tol is None:
        tol = step_profile_tolerance(s)
    exact = step_profile_obscurance(g, s, column)
    a = _ao(ao_fn, g, s, "step profile")
    floor = np.isfinite(exact)
    return check_close(a, np.nan_to_num(exact), atol=tol, mask=floor,
                       what=f"AO of the step profile vs its exact answer ({s.directions} "
                            f"slices, {s.quadrature} nodes, {s.falloff_distance} distance)")


def unit_bins_settings(settings: Settings) -> Settings:
    """``settings`` with one-step bins, one view, no sector averaging, no LOD, no near
    field (the far field from the receiver: ``far_only`` off), one-pixel steps and the
    four axis directions."""
    return settings.replace(directions=4, b0=1, views=1, lod=False, sector_scale=0.0,
                            near_radius=0.0, near_exact=False, near_step=1.0,
                            far_only=False)


def check_unit_bins(ssffao_fn, dense_fn, gbuffer: GBuffer, settings: Settings, *,
                    tol: float = AO_ATOL):
    """``ssffao_fn`` with :func:`unit_bins_settings` equals ``dense_fn`` with the same
    settings within ``tol`` at every receiver: the far field's bins are then the sheet's
    own samples on the receiver's line, its footprint clip is a no-op, and its estimator
    is the dense one. Returns the largest difference."""
    s = unit_bins_settings(settings)
    a = _ao(ssffao_fn, gbuffer, s, "ssffao, unit bins")
    b = _ao(dense_fn, gbuffer, s, "dense")
    return check_close(a, b, atol=tol, mask=_receivers_mask(gbuffer),
                       what="ssffao with unit bins vs the dense estimator")
