"""Checks with a positive known answer (NumPy only): a check that an all-zero AO, or a
plausible porting bug, cannot pass.

* :func:`slice_obscurance`: the estimator's answer on a sky-free buffer with every
  half-slice integrated exactly. Along a receiver's screen line the sheet is straight
  between the line's crossings with the triangle edges (pixel-centre columns, rows and
  main diagonals), so each half-slice sees an exact polyline; its integral is evaluated
  by Gauss-Legendre quadrature between the angles where the integrand has a corner. With
  the near field covering the buffer a method's dense march traces that polyline
  exactly, so only the method's own quadrature of each raised interval separates the
  two. The oracle shares no code with the estimators: it reads the depth, the camera and
  the normals and evaluates the geometry model of docs/ALGORITHM.md (section 0) itself.
* :func:`check_step_profile`: a step seen from the front (orthographic or perspective),
  receivers on the floor with a tilted normal, a smooth falloff.
* :func:`check_pit`: a receiver at the bottom of a deep pit one pixel wide, ``F = 1``:
  everything but a narrow cone about the view vector is occluded, so ``A`` is near 1.
  For ``F = 1`` every estimator stage is exact (no quadrature), so the bound is the
  agreement asked of a port.
* :func:`check_unit_bins`: with one-step bins, one view, no sector averaging, no LOD, no
  near field and the four axis directions, the far field's bins are the sheet's own
  samples on the receiver's line, and ``ssffao`` equals the dense estimator to rounding.
  It exercises the far field (bin indices, the footprint clip) against the dense march.
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import OrthographicCamera, PerspectiveCamera
from ..constants import CROSSING_RATE_MIN, EXIT_DISTANCE_MIN, LATTICE_MERGE
from ..gbuffer import GBuffer
from ..settings import Settings
from .checks import _ao, _receivers_mask, check_close
from .scenes import unit_falloff_settings
from .tolerances import AO_ATOL

__all__ = ["slice_obscurance", "step_profile", "step_profile_obscurance",
           "check_step_profile", "pit_profile", "pit_obscurance", "check_pit",
           "unit_bins_settings", "check_unit_bins", "STEP_PROFILE_ERROR",
           "STEP_PROFILE_RATIONAL_ERROR", "PIT_TOLERANCE", "step_profile_tolerance"]

# the step profile's error bounds live with every other tolerance, in ssffao.constants
# (their values, units and reasons); importable here as before
from ..constants import STEP_PROFILE_ERROR, STEP_PROFILE_RATIONAL_ERROR  # noqa: E402

PIT_TOLERANCE = AO_ATOL
"""``|A - A_exact|`` bound of :func:`check_pit`: with ``F = 1`` the raised intervals are
integrated in closed form, so the estimator is exact to rounding."""

_GAUSS_NODES = 64
_GAUSS = []


def _gauss():
    if not _GAUSS:
        _GAUSS.append(np.polynomial.legendre.leggauss(_GAUSS_NODES))
    return _GAUSS[0]


def step_profile_tolerance(settings: Settings) -> float:
    """The tolerance :func:`check_step_profile` uses for ``settings``."""
    if settings.closed_form:
        return STEP_PROFILE_RATIONAL_ERROR
    return STEP_PROFILE_ERROR / settings.quadrature ** 2


# -- the oracle: the estimator with every half-slice integrated exactly ----------------

def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _sheet_value(q, x, y):
    """``q`` (``1/d`` or ``d``) of the sheet at grid coordinates ``x = u - 1/2``,
    ``y = v - 1/2`` (arrays) inside the hull: the quad's triangle split on its main
    diagonal (lower ``fx >= fy``). The sheet is continuous without sky, so a point that
    rounding puts a hair into the neighbouring triangle gets the same value."""
    h, w = q.shape
    c0 = np.clip(np.floor(x), 0, w - 2).astype(np.int64)
    r0 = np.clip(np.floor(y), 0, h - 2).astype(np.int64)
    fx = np.clip(x - c0, 0.0, 1.0)
    fy = np.clip(y - r0, 0.0, 1.0)
    q00, q01 = q[r0, c0], q[r0, c0 + 1]
    q10, q11 = q[r0 + 1, c0], q[r0 + 1, c0 + 1]
    return np.where(fx >= fy, q00 + fx * (q01 - q00) + fy * (q11 - q01),
                    q00 + fy * (q10 - q00) + fx * (q11 - q10))


def _hull_exit(u0, v0, ca, sa, shape):
    """Screen distance from ``(u0, v0)`` along ``(ca, sa)`` to the edge of the hull of
    pixel centres."""
    h, w = shape
    ts = [math.inf]
    for q0, dq, hi in ((u0, ca, w - 0.5), (v0, sa, h - 0.5)):
        if dq > CROSSING_RATE_MIN:
            ts.append((hi - q0) / dq)
        elif dq < -CROSSING_RATE_MIN:
            ts.append((0.5 - q0) / dq)
    return min(ts)


def _line_crossings(ca, sa, t_end):
    """Distances (px, increasing, ending at ``t_end``) at which a line from a pixel centre
    crosses the sheet's triangle edges: pixel-centre columns (``k / |cos|``), rows
    (``k / |sin|``) and main diagonals (``k / |cos - sin|``)."""
    ts = [np.array([t_end])]
    for rate in (abs(ca), abs(sa), abs(ca - sa)):
        if rate > CROSSING_RATE_MIN:
            ts.append(np.arange(1, int(math.floor(t_end * rate)) + 1) / rate)
    t = np.sort(np.concatenate(ts))
    t = t[t < t_end - LATTICE_MERGE]
    if len(t):
        t = t[np.concatenate([[True], np.diff(t) > LATTICE_MERGE])]
    return np.append(t, t_end)


def _axis(camera, alpha):
    """The 3-D direction of screen direction ``alpha`` (``v`` grows downward)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    if camera.is_perspective:
        return np.array([ca / camera.fx, -sa / camera.fy, 0.0])
    return np.array([ca * camera.sx, -sa * camera.sy, 0.0])


def _in_plane(vec, view):
    t = vec - (vec @ view) * view
    return t / np.linalg.norm(t)


def _slice_weights(camera, u, v, n_dirs):
    """Azimuthal widths about ``V`` of the ``n_dirs`` half-slices of pixel ``(u, v)``:
    the angle between the projections onto the plane normal to ``V`` of the screen axes
    half-way between neighbouring directions."""
    view = camera.view_dirs(u, v)
    edges = [_in_plane(_axis(camera, 2 * math.pi * (j - 0.5) / n_dirs), view)
             for j in range(n_dirs + 1)]
    return np.array([math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))
                     for a, b in zip(edges, edges[1:])])


def _half_slice_polyline(gbuffer, q, r, c, alpha):
    """``(c, s, points)`` of receiver ``(r, c)`` in half-direction ``alpha``: the normal's
    components along ``V`` and along the slice's tangent ``t``, and the sheet's vertices
    along the receiver's line (the crossings of :func:`_line_crossings`) as ``(w . V,
    w . t)`` rows, ``w`` from the receiver; no rows where the line leaves the hull at the
    receiver."""
    cam = gbuffer.camera
    ca, sa = math.cos(alpha), math.sin(alpha)
    u0, v0 = c + 0.5, r + 0.5
    view = cam.view_dirs(u0, v0)
    tan = _in_plane(_axis(cam, alpha), view)
    n = gbuffer.view_normals()[r, c]
    cs = (float(n @ view), float(n @ tan))
    t_end = _hull_exit(u0, v0, ca, sa, gbuffer.shape)
    if not t_end > EXIT_DISTANCE_MIN:
        return cs, np.zeros((0, 2))
    t = _line_crossings(ca, sa, t_end)
    u, v = u0 + t * ca, v0 + t * sa
    qs = _sheet_value(q, u - 0.5, v - 0.5)
    d = 1.0 / qs if cam.is_perspective else qs
    p = cam.unproject(u0, v0, gbuffer.depth[r, c])
    w = cam.unproject(u, v, d) - p
    return cs, np.stack([w @ view, w @ tan], axis=-1)


def _support_angles(points, radius):
    """Angles of the points at distance ``radius`` from the receiver on the polyline's
    segments (where a falloff with finite support has a corner)."""
    a, b = points[:-1], points[1:]
    e = b - a
    ee, ae, aa = np.sum(e * e, axis=1), np.sum(a * e, axis=1), np.sum(a * a, axis=1)
    disc = ae * ae - ee * (aa - radius * radius)
    out = []
    for k in np.nonzero((disc >= 0) & (ee > 0))[0]:
        for sign in (-1.0, 1.0):
            lam = (-ae[k] + sign * math.sqrt(disc[k])) / ee[k]
            if 0.0 <= lam <= 1.0:
                x = a[k] + lam * e[k]
                out.append(math.atan2(x[1], x[0]))
    return out


def _first_hit(theta, points, theta_first):
    """Distance from the receiver along the rays of angles ``theta`` (from ``V`` toward
    ``t``) to the polyline ``receiver, points...``: 0 for rays beyond its first segment
    (into the solid below it), else the nearest crossing of a later segment."""
    ray = np.stack([np.cos(theta), np.sin(theta)], axis=-1)[:, None, :]
    a, e = points[None, :-1], (points[1:] - points[:-1])[None]
    den = _cross(ray, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = _cross(a, e) / den
        lam = _cross(a, ray) / den
    ok = (dist > 0) & (lam >= 0) & (lam <= 1)
    best = np.min(np.where(ok, dist, np.inf), axis=1) if points.shape[0] > 1 else \
        np.full(theta.shape, np.inf)
    return np.where(theta > theta_first, 0.0, best)


def _half_slice_integral(c, s, points, falloff):
    """``I = int F(D(theta)) (c cos + s sin) sin dtheta`` over the half-slice's occluded
    angles: from the horizon (the polyline's smallest angle from ``V``) to the tangent
    angle ``atan2(c, -s)``; 0 where nothing rises above the tangent plane."""
    theta_n = math.atan2(c, -s)
    if not len(points):
        return 0.0
    ang = np.arctan2(points[:, 1], points[:, 0])
    run = np.minimum.accumulate(ang)
    theta_h = min(theta_n, float(run[-1]))
    if not theta_h < theta_n:
        return 0.0
    cuts = [float(x) for x in run] + [float(ang[0])]
    support = getattr(falloff, "support", math.inf)
    if math.isfinite(support):
        cuts += _support_angles(np.vstack([np.zeros(2), points]), support)
    breaks = sorted({theta_h, theta_n} | {x for x in cuts if theta_h < x < theta_n})
    x, wq = _gauss()
    total = 0.0
    for lo, hi in zip(breaks, breaks[1:]):
        th = (hi - lo) / 2 * x + (hi + lo) / 2
        g = (c * np.cos(th) + s * np.sin(th)) * np.sin(th)
        f = np.asarray(falloff(_first_hit(th, points, float(ang[0]))), np.float64)
        total += (hi - lo) / 2 * float(np.sum(wq * f * g))
    return total


def slice_obscurance(gbuffer: GBuffer, settings: Settings, mask=None) -> np.ndarray:
    """The estimator's ``A`` on a sky-free ``gbuffer`` for ``settings.directions``
    half-slices with every half-slice integrated exactly: an inner-image array, NaN where
    ``mask`` (inner shape; default all) is false.

    In half-slice ``j`` (screen direction ``alpha_j = 2 pi j / N``) the slice plane holds
    the receiver ``P``, ``V`` (toward the camera) and the unit tangent ``t`` (the screen
    direction's 3-D axis, made normal to ``V``); the sheet along ``P``'s line is the
    polyline through its crossings with the triangle edges, cut at the hull of pixel
    centres (off-buffer space is empty: a line that leaves the hull at ``P`` sees
    nothing). With ``c = n . V``, ``s = n . t``, rays ``w(theta) = cos(theta) V +
    sin(theta) t`` between the polyline's smallest angle ``theta_h`` and the tangent
    angle ``theta_n = atan2(c, -s)`` are occluded: beyond the first segment they enter
    the solid at ``P`` (``D = 0``), otherwise ``D`` is the distance to the nearest
    segment they cross. ``I_j = int F(D) (n . w) sin dtheta`` over ``[theta_h, theta_n]``
    (Gauss-Legendre, split where ``D`` or ``F`` has a corner) and ``A = clip((1 / pi)
    sum_j W_j I_j, 0, 1)``, ``W_j`` the azimuthal widths of the half-slices about ``V``
    (docs/ALGORITHM.md 2.4). This is the segment falloff distance's answer; the normals
    are the buffer's (given or reconstructed)."""
    if not np.all(np.isfinite(gbuffer.depth)):
        raise ValueError("slice_obscurance needs a buffer without sky")
    if settings.falloff_distance != "segment":
        raise ValueError("slice_obscurance is the answer of the segment falloff distance; "
                         "falloff_distance must be 'segment'")
    cam = gbuffer.camera
    q = 1.0 / np.asarray(gbuffer.depth, np.float64) if cam.is_perspective else \
        np.asarray(gbuffer.depth, np.float64)
    n_dirs = settings.directions
    falloff = settings.falloff_fn
    hi, wi = gbuffer.inner_shape
    sel = np.ones((hi, wi), bool) if mask is None else np.asarray(mask, bool)
    out = np.full((hi, wi), np.nan)
    for ri, ci in zip(*np.nonzero(sel)):
        r, c = ri + gbuffer.gy, ci + gbuffer.gx
        weights = _slice_weights(cam, c + 0.5, r + 0.5, n_dirs)
        acc = 0.0
        for j in range(n_dirs):
            (c_, s_), pts = _half_slice_polyline(gbuffer, q, r, c, 2 * math.pi * j / n_dirs)
            acc += weights[j] * _half_slice_integral(c_, s_, pts, falloff)
        out[ri, ci] = min(max(acc / math.pi, 0.0), 1.0)
    return out


def _camera(kind, size, pixel, fov):
    if kind == "orthographic":
        return OrthographicCamera(pixel, pixel, size / 2, size / 2)
    if kind == "perspective":
        f = (size / 2) / math.tan(math.radians(fov) / 2)
        return PerspectiveCamera(f, f, size / 2, size / 2)
    raise ValueError(f"camera must be 'orthographic' or 'perspective', got {kind!r}")


def _footprint(camera, depth):
    """View-space width of a pixel at ``depth``."""
    return camera.sx if not camera.is_perspective else depth / camera.fx


# -- the step ---------------------------------------------------------------------------

def step_profile(*, size: int = 17, pixel: float = 0.04, depth: float = 1.0,
                 height: float = 0.25, column: int = 11, normal=(0.25, -0.15, 1.0),
                 directions: int = 8, radius: float = 0.3, falloff: str = "rational",
                 quadrature: int = 8, piece_integral: str = "closed_form",
                 falloff_distance: str = "segment", camera: str = "orthographic",
                 fov: float = 60.0):
    """``(GBuffer, Settings)`` of a step seen from the front: a ``size x size`` buffer,
    floor at ``depth`` for the columns left of ``column``, a plateau ``height`` closer to
    the camera from ``column`` on (the sheet ramps between the two pixel-centre columns),
    explicit ``normal`` at every pixel; a near field that covers the buffer. ``camera``:
    ``"orthographic"`` (square pixels of ``pixel`` view units) or ``"perspective"``
    (square pixels, vertical field of view ``fov`` degrees, principal point at the
    centre); floor and plateau are planes of constant depth either way."""
    h = w = int(size)
    cam = _camera(camera, w, pixel, fov)
    d = np.full((h, w), float(depth))
    d[:, column:] = depth - height
    n = np.asarray(normal, np.float64)
    n = np.broadcast_to(n / np.linalg.norm(n), (h, w, 3)).copy()
    s = Settings(directions=directions, radius=radius, falloff=falloff,
                 quadrature=quadrature, piece_integral=piece_integral,
                 falloff_distance=falloff_distance,
                 near_radius=float(2 * size), near_exact=True)
    return GBuffer(d, cam, 0, 0, n), s


def step_profile_obscurance(gbuffer: GBuffer, settings: Settings, column: int):
    """The exact ``A`` (``(H, W)``; NaN off the floor) of the floor receivers (the columns
    left of ``column``) of :func:`step_profile`: :func:`slice_obscurance`.

    In half-slice ``j`` the sheet under ``P``'s line is the floor up to the last floor
    column's centre, a straight ramp to the first plateau column's centre, then the
    plateau, all cut at the buffer's hull. Rays between the highest point and the floor
    hit the ramp (or the plateau, which a perspective view can raise above the ramp's top),
    rays below the floor enter it at ``P`` (``D = 0``)."""
    if gbuffer.gx or gbuffer.gy:
        raise ValueError("step_profile_obscurance needs the buffer of step_profile")
    h, w = gbuffer.shape
    return slice_obscurance(gbuffer, settings, np.broadcast_to(np.arange(w) < column, (h, w)))


def check_step_profile(ao_fn, *, tol: float | None = None, **profile):
    """``ao_fn`` on :func:`step_profile` (keywords ``profile`` passed on) agrees with
    :func:`step_profile_obscurance` within ``tol`` (default ``STEP_PROFILE_ERROR /
    quadrature^2``, or ``STEP_PROFILE_RATIONAL_ERROR`` for the rational falloff in closed
    form: :func:`step_profile_tolerance`) at every floor receiver. Returns the largest
    difference. ``ao_fn`` must honour ``near_radius`` (the near field covers the buffer)
    and the settings' falloff, quadrature and falloff distance; the answer is the segment
    distance's (``falloff_distance="endpoint"`` is a different estimator and is
    refused)."""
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
                            f"slices, {s.quadrature} nodes, {s.falloff_distance} distance, "
                            f"{'perspective' if g.camera.is_perspective else 'orthographic'})")


# -- the pit ----------------------------------------------------------------------------

def pit_profile(*, size: int = 9, row: int | None = None, col: int | None = None,
                depth: float = 1.0, pit_depth: float = 10.0, pixel: float = 0.04,
                normal=(0.0, 0.0, 1.0), directions: int = 8, camera: str = "orthographic",
                fov: float = 60.0):
    """``(GBuffer, Settings)`` of a pit one pixel wide: a ``size x size`` buffer at
    ``depth`` (cameras as in :func:`step_profile`) whose pixel ``(row, col)`` (default the
    centre) lies ``pit_depth`` pixel widths (measured at ``depth``) farther from the camera;
    explicit ``normal`` at every pixel; ``F = 1`` (the constant falloff, its radius beyond
    the buffer: :func:`~ssffao.testing.unit_falloff_settings`) and a near field that
    covers the buffer. The pit's floor is its receiver: the walls up to the rim of its
    eight neighbours occlude every ray from it but those in a narrow cone about ``V``
    (seen from above, the rim's triangle edges lie ``1 / sqrt(2)`` to ``sqrt(2)`` pixels
    from the floor's centre, ``pit_depth`` pixels up)."""
    h = w = int(size)
    r = h // 2 if row is None else int(row)
    c = w // 2 if col is None else int(col)
    cam = _camera(camera, w, pixel, fov)
    d = np.full((h, w), float(depth))
    d[r, c] = depth + pit_depth * _footprint(cam, depth)
    n = np.asarray(normal, np.float64)
    n = np.broadcast_to(n / np.linalg.norm(n), (h, w, 3)).copy()
    g = GBuffer(d, cam, 0, 0, n)
    s = unit_falloff_settings(Settings(directions=directions, near_radius=float(2 * size),
                                       near_exact=True), g)
    return g, s


def pit_obscurance(gbuffer: GBuffer, settings: Settings, row: int, col: int) -> float:
    """The exact ``A`` of the receiver ``(row, col)`` (the pit's floor) of
    :func:`pit_profile`: :func:`slice_obscurance` there. With ``F = 1`` each half-slice
    adds ``G(theta_n) - G(theta_h)``, ``G`` the antiderivative of ``(n . w) sin`` and
    ``theta_h`` the angle of the rim (or of the farthest rim point, where a perspective
    view raises it)."""
    mask = np.zeros(gbuffer.inner_shape, bool)
    mask[row - gbuffer.gy, col - gbuffer.gx] = True
    return float(slice_obscurance(gbuffer, settings, mask)[row - gbuffer.gy,
                                                            col - gbuffer.gx])


def check_pit(ao_fn, *, tol: float = PIT_TOLERANCE, **profile):
    """``ao_fn`` on :func:`pit_profile` (keywords ``profile`` passed on) gives the pit's
    floor :func:`pit_obscurance` within ``tol``: ``A`` near 1 (the receiver sees only a
    narrow cone of sky), exact to rounding for ``F = 1``. ``ao_fn`` must honour
    ``near_radius`` and the constant falloff. Returns the difference."""
    g, s = pit_profile(**profile)
    h, w = g.shape
    r = h // 2 if profile.get("row") is None else int(profile["row"])
    c = w // 2 if profile.get("col") is None else int(profile["col"])
    exact = pit_obscurance(g, s, r, c)
    a = _ao(ao_fn, g, s, "pit")
    mask = np.zeros(a.shape, bool)
    mask[r, c] = True
    return check_close(a, np.full(a.shape, exact), atol=tol, mask=mask,
                       what=f"AO at the floor of a pit vs its exact answer {exact:.9f} "
                            f"({s.directions} slices, "
                            f"{'perspective' if g.camera.is_perspective else 'orthographic'})")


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
