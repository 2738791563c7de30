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
                      atol=T.AO_ATOL, what="AO vs the NumPy reference")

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
:data:`AO_ATOL` (1e-9) is the agreement asked of a port against the reference (the fast
path agrees to about 1e-13; a port in float32 will need its own, looser bound).
:data:`PLANE_TOLERANCE` holds the false occlusion measured on planes per method and view
count (``tests/property/plane_sweep.py`` measures them; ``tests/property/README.md``): the dense
estimator is exact to rounding; a conservative proxy sits *above* a tilted plane (the
highest point of a bin, averaged over a sector's lines, lies on the plane only
approximately, and two views' support-line intersection lies above the plane by a
tilt-dependent amount), so the proxy methods report a small false occlusion.

Hypothesis is only needed for the strategies; the checks need NumPy alone.
"""

from __future__ import annotations

import math

import numpy as np

from .camera import Camera, OrthographicCamera, PerspectiveCamera
from .falloff import FALLOFF_NAMES, Falloff
from .gbuffer import GBuffer
from .settings import METHODS, Settings

__all__ = [
    # constants
    "AO_ATOL", "PLANE_TOLERANCE", "PLANE_TOLERANCE_DEFAULT", "DEPTH_KINDS", "SKY_KINDS", "CAMERA_KINDS",
    # scene helpers
    "plane_depth", "plane_normal_visible", "scene_scale", "scaled_gbuffer",
    "scaled_settings", "transposed_gbuffer", "with_normals", "unit_falloff_settings",
    "reference_ao", "fast_ao",
    # checks
    "check_close", "check_plane_unoccluded", "check_scale_invariance",
    "check_monotone_heightfield", "check_transpose", "check_proxy_conservative",
    "check_running_sums", "check_sector_average", "check_slice_weights",
    "check_rejects",
    # strategies
    "cameras", "depth_buffers", "gbuffers", "settings", "ao_cases", "raised_depths",
    "bad_depths",
]

AO_ATOL = 1e-9
"""Absolute AO tolerance of an implementation against the NumPy reference."""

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
    ("ssffao", 1): 1e-3,
    ("ssffao", 2): 3e-3,
    ("mipmap", 1): 1.5e-2,
}
"""The same with the default :class:`~ssffao.settings.Settings` (N = 16, B0 = 10, near
radius 16 px, tilt 15 degrees for two views): measured 2.2e-4 (one view), 1.1e-3 (two
views), 6.6e-3 (mipmap)."""

DEPTH_KINDS = ("smooth", "stepped", "noisy", "plane", "decades")
SKY_KINDS = ("none", "holes", "region")
CAMERA_KINDS = ("perspective", "orthographic")


# ---------------------------------------------------------------------------------------
# scene helpers (NumPy only)
# ---------------------------------------------------------------------------------------

def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def _corner_rays(camera: Camera, shape):
    """Unit view rays (from the camera into the scene) through the buffer's outer pixel
    centres (perspective)."""
    h, w = shape
    u = np.array([0.5, w - 0.5, 0.5, w - 0.5])
    v = np.array([0.5, 0.5, h - 0.5, h - 0.5])
    rx, ry = camera.ray_xy(u, v)
    r = np.stack([rx, ry, -np.ones(4)], axis=-1)
    return r / np.linalg.norm(r, axis=-1, keepdims=True)


def plane_normal_visible(camera: Camera, shape, normal, min_grazing_deg: float) -> bool:
    """True when the plane with unit ``normal`` (facing the camera, ``normal . V > 0``) is
    seen at every pixel centre of an ``(H, W)`` buffer at least ``min_grazing_deg`` above
    grazing."""
    n = _unit(normal)
    g = math.sin(math.radians(min_grazing_deg))
    if camera.is_perspective:
        # the angle between ray and plane is linear-fractional in the screen position;
        # its minimum over the (convex) buffer is at a corner
        return bool(np.all(-(_corner_rays(camera, shape) @ n) >= g))
    return bool(n[2] >= g)


def plane_depth(camera: Camera, shape, normal, depth: float = 1.0, *,
                horizon_deg: float = 0.5) -> np.ndarray:
    """Linear depth of a plane with unit ``normal`` facing the camera, ``(H, W)`` float64.

    Perspective: the plane ``n . p = -offset`` with ``offset`` chosen so that the ray
    through the buffer's centre meets it at depth ``depth``; pixels whose rays are within
    ``horizon_deg`` of the plane's horizon, or beyond it, are sky. Orthographic: depth is
    linear in view ``(x, y)``, shifted so that its minimum over the buffer is ``depth``.
    """
    n = _unit(normal)
    h, w = shape
    u, v = camera.pixel_grid(h, w)
    rx, ry = camera.ray_xy(u, v)
    if camera.is_perspective:
        den = n[0] * rx + n[1] * ry - n[2]                       # n . (rx, ry, -1)
        length = np.sqrt(rx * rx + ry * ry + 1.0)
        crx, cry = camera.ray_xy(w / 2, h / 2)
        den_c = n[0] * crx + n[1] * cry - n[2]
        if not den_c < 0:
            # the centre ray misses the plane: anchor at the most frontal ray instead
            den_c = float(np.min(den))
            if not den_c < 0:
                return np.full(shape, np.inf)
        offset = depth * -den_c
        ok = -den / length > math.sin(math.radians(horizon_deg))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(ok, offset / -den, np.inf)
    if not n[2] > 0:
        raise ValueError("an orthographic plane must face the camera (normal z > 0)")
    # n . (x, y, -d) = -offset  =>  d = (offset + n_x x + n_y y) / n_z
    d = (n[0] * rx + n[1] * ry) / n[2]
    return d - d.min() + depth


def scene_scale(gbuffer: GBuffer) -> float:
    """A length typical of the scene, to set the falloff radius relative to it: the median
    finite depth (perspective), or the buffer's view-space extent (orthographic).
    1.0 for an all-sky buffer."""
    cam = gbuffer.camera
    if cam.is_perspective:
        d = gbuffer.depth[np.isfinite(gbuffer.depth)]
        return float(np.median(d)) if d.size else 1.0
    h, w = gbuffer.shape
    return float(max(w * cam.sx, h * cam.sy))


def with_normals(gbuffer: GBuffer, depth=None, normals=None) -> GBuffer:
    """A copy of ``gbuffer`` with new ``depth`` (default the same) and explicit
    ``normals`` (default: the buffer's own, given or reconstructed)."""
    d = gbuffer.depth if depth is None else depth
    n = gbuffer.view_normals() if normals is None else normals
    return GBuffer(d, gbuffer.camera, gbuffer.gx, gbuffer.gy, n)


def scaled_gbuffer(gbuffer: GBuffer, factor: float) -> GBuffer:
    """The scene scaled by ``factor`` about the camera: depth times ``factor`` (in float64),
    perspective intrinsics unchanged, orthographic pixel sizes times ``factor``; normals
    are unchanged by a uniform scale, so the original buffer's (given or reconstructed)
    travel with it explicitly: reconstruction picks, per axis, the neighbour with the
    smaller depth difference, and where the two differences tie (the zero crossing of a
    sine) the rounding of ``depth * factor`` would decide which, and turn the normal."""
    cam = gbuffer.camera
    if not cam.is_perspective:
        cam = OrthographicCamera(cam.sx * factor, cam.sy * factor, cam.cx, cam.cy)
    return GBuffer(np.asarray(gbuffer.depth, np.float64) * factor, cam, gbuffer.gx,
                   gbuffer.gy, gbuffer.view_normals())


def scaled_settings(settings: Settings, factor: float) -> Settings:
    """``settings`` for the scene scaled by ``factor``: the falloff radius (and a user
    falloff's support and argument) scale with it."""
    f = settings.falloff
    if isinstance(f, str):
        return settings.replace(radius=settings.radius * factor)
    return settings.replace(falloff=settings.falloff_fn.scaled(factor),
                            radius=settings.radius * factor)


def _check_transposable(gbuffer: GBuffer, settings: Settings):
    h, w = gbuffer.shape
    cam = gbuffer.camera
    problems = []
    if h != w:
        problems.append(f"the buffer is not square ({h} x {w})")
    if gbuffer.gx != gbuffer.gy:
        problems.append(f"the guard band is not symmetric (gx={gbuffer.gx}, gy={gbuffer.gy})")
    if cam.cx != cam.cy:
        problems.append(f"cx != cy ({cam.cx} vs {cam.cy})")
    if cam.is_perspective and cam.fx != cam.fy:
        problems.append(f"fx != fy ({cam.fx} vs {cam.fy})")
    if not cam.is_perspective and cam.sx != cam.sy:
        problems.append(f"sx != sy ({cam.sx} vs {cam.sy})")
    if settings is not None and settings.directions % 4:
        problems.append(f"N = {settings.directions} is not a multiple of 4 (the directions "
                        "are not symmetric under transposition)")
    if problems:
        raise ValueError("transposition is not a symmetry here: " + "; ".join(problems))


def transposed_gbuffer(gbuffer: GBuffer) -> GBuffer:
    """The transposed buffer (pixel ``(r, c)`` -> ``(c, r)``). With a square buffer and a
    camera with ``fx = fy`` (``sx = sy``) and ``cx = cy`` this is the mirror image of the
    scene in the plane ``x = -y``: view-space ``(x, y, z) -> (-y, -x, z)`` (normals too)."""
    _check_transposable(gbuffer, None)
    n = gbuffer.normals
    if n is not None:
        n = np.stack([-n[..., 1], -n[..., 0], n[..., 2]], axis=-1).transpose(1, 0, 2)
        n = np.ascontiguousarray(n)
    return GBuffer(np.ascontiguousarray(gbuffer.depth.T), gbuffer.camera, gbuffer.gy,
                   gbuffer.gx, n)


def unit_falloff_settings(settings: Settings, gbuffer: GBuffer) -> Settings:
    """``settings`` with ``F = 1`` for every distance in the scene: the ``constant`` falloff
    with a radius far beyond the buffer's extent (``F(0) = 1``, non-increasing)."""
    pos = gbuffer.positions()
    fin = np.all(np.isfinite(pos), axis=-1)
    extent = float(np.max(np.linalg.norm(pos[fin], axis=-1))) if fin.any() else 1.0
    return settings.replace(falloff="constant", radius=1e6 * max(extent, 1e-300))


def _ao_fn(combine, impl: str, method: str):
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}")

    def ao(gbuffer, settings):
        return combine.ambient_obscurance(gbuffer, settings, method=method).obscurance
    ao.__name__ = f"{impl}_{method}"
    return ao


def reference_ao(method: str = "ssffao"):
    """``ao_fn`` of the NumPy reference for ``method``."""
    from .reference import combine
    return _ao_fn(combine, "reference", method)


def fast_ao(method: str = "ssffao"):
    """``ao_fn`` of the Numba fast path for ``method``."""
    from .fast import combine
    return _ao_fn(combine, "fast", method)


# ---------------------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------------------

def _where(mask_or_index):
    idx = np.unravel_index(int(mask_or_index[1]), mask_or_index[0])
    return tuple(int(i) for i in idx)


def check_close(actual, expected, *, atol=0.0, rtol=0.0, what="arrays", mask=None):
    """Assert ``|actual - expected| <= atol + rtol |expected|`` elementwise (``inf`` equal
    to ``inf``; shapes equal; optional boolean ``mask`` of the entries compared). Returns
    the largest absolute difference."""
    a = np.asarray(actual, np.float64)
    b = np.asarray(expected, np.float64)
    if a.shape != b.shape:
        raise AssertionError(f"{what}: shape {a.shape} != expected {b.shape}")
    m = np.ones(a.shape, bool) if mask is None else np.asarray(mask, bool)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(invalid="ignore"):
        diff = np.where(same, 0.0, np.abs(a - b))
    diff = np.where(m, np.nan_to_num(diff, nan=np.inf), 0.0)
    bound = atol + rtol * np.nan_to_num(np.abs(b), posinf=0.0)
    bad = diff > bound
    if bad.any():
        excess = np.where(bad, diff - bound, -np.inf)
        k = int(np.argmax(excess))
        at = np.unravel_index(k, a.shape)
        raise AssertionError(
            f"{what}: {int(bad.sum())} of {int(m.sum())} entries differ beyond atol={atol:g}, "
            f"rtol={rtol:g}; worst at index {tuple(int(i) for i in at)}: {a.flat[k]!r} vs "
            f"expected {b.flat[k]!r} (|diff| = {diff.flat[k]:.3g})")
    return float(diff.max()) if diff.size else 0.0


def _ao(ao_fn, gbuffer, settings, what):
    a = np.asarray(ao_fn(gbuffer, settings), np.float64)
    if a.shape != tuple(gbuffer.inner_shape):
        raise AssertionError(f"{what}: AO has shape {a.shape}, expected the inner shape "
                             f"{tuple(gbuffer.inner_shape)}")
    if not np.all(np.isfinite(a)):
        raise AssertionError(f"{what}: AO has {int((~np.isfinite(a)).sum())} non-finite "
                             "values")
    return a


def _receivers_mask(gbuffer):
    return np.isfinite(gbuffer.depth[gbuffer.inner])


def _is_plane(gbuffer, rtol=1e-9):
    pos = gbuffer.positions()
    fin = np.all(np.isfinite(pos), axis=-1)
    p = pos[fin]
    if len(p) < 3:
        return True
    c = p.mean(axis=0)
    _, sv, vt = np.linalg.svd(p - c, full_matrices=False)
    n = vt[-1]
    resid = np.abs((p - c) @ n).max()
    scale = max(np.abs(p - c).max(), 1e-300)
    return resid <= rtol * scale + 64 * np.finfo(gbuffer.depth.dtype).eps * np.abs(p).max()


def check_plane_unoccluded(ao_fn, gbuffer: GBuffer, settings: Settings, *, tol=1e-9):
    """A plane seen from a camera occludes nothing: ``A <= tol`` at every receiver.

    ``gbuffer`` must hold a plane (:func:`plane_depth`; checked to rounding, so use float64
    depth: float32 rounding makes a plane bumpy at the 1e-7 level, which a dense estimator
    sees). Returns the largest ``A``.

    Exact estimators (dense, the ray-traced reference) give 0 to rounding. A conservative
    proxy sits *above* a tilted plane: one view stores each bin's highest point, and the
    average of those points across a sector's lines lies on the plane only approximately
    (the highest points of neighbouring lines sit at different places along the bin);
    two views store support lines tilted by +-beta, whose intersection lies above the
    plane by a tilt-dependent amount wherever the plane's in-slice slope differs from the
    tilts. The proxy methods therefore need ``tol`` from :data:`PLANE_TOLERANCE`.
    """
    if not _is_plane(gbuffer):
        raise ValueError("check_plane_unoccluded needs a plane (see plane_depth); this "
                         "buffer's points are not coplanar to rounding")
    a = _ao(ao_fn, gbuffer, settings, "plane")
    rec = _receivers_mask(gbuffer)
    if not rec.any():
        return 0.0
    vals = np.where(rec, a, -np.inf)
    k = int(np.argmax(vals))
    worst = float(vals.flat[k])
    if worst > tol:
        r, c = np.unravel_index(k, a.shape)
        raise AssertionError(
            f"a plane is occluded: A = {worst:.6g} > tol {tol:g} at inner pixel ({r}, {c}) "
            f"({int((vals > tol).sum())} of {int(rec.sum())} receivers above tol); "
            f"camera {gbuffer.camera}, settings {settings}")
    return worst


def check_scale_invariance(ao_fn, gbuffer: GBuffer, settings: Settings, factor: float, *,
                           tol=1e-9):
    """Scaling the scene about the camera by ``factor`` -- depth, falloff radius and (for
    orthographic cameras) the pixel size together -- leaves ``A`` unchanged within ``tol``
    (absolute; ``A`` is in ``[0, 1]``). Returns the largest difference."""
    a0 = _ao(ao_fn, gbuffer, settings, "unscaled")
    a1 = _ao(ao_fn, scaled_gbuffer(gbuffer, factor), scaled_settings(settings, factor),
             f"scaled by {factor:g}")
    return check_close(a1, a0, atol=tol, mask=_receivers_mask(gbuffer),
                       what=f"AO of the scene scaled by {factor:g} vs unscaled")


def check_monotone_heightfield(ao_fn, gbuffer: GBuffer, settings: Settings, raised_depth, *,
                               tol=1e-9):
    """Raising the height field (moving some pixels toward the camera: ``raised_depth <=
    depth``, same sky) never lowers ``A`` of a receiver whose own depth is unchanged.

    Both buffers get the original buffer's normals (a reconstructed normal would change
    with its neighbours' depth and move the receiver's hemisphere). Meaningful for
    ``F = 1`` (see :func:`unit_falloff_settings`): then the solid behind the sheet only
    grows, and with it the occluded part of every hemisphere. Returns the most negative
    ``A_raised - A`` (0 if none is negative)."""
    d0 = np.asarray(gbuffer.depth, np.float64)
    d1 = np.asarray(raised_depth, np.float64)
    if d1.shape != d0.shape:
        raise ValueError(f"raised depth has shape {d1.shape}, expected {d0.shape}")
    fin = np.isfinite(d0)
    if not np.array_equal(fin, np.isfinite(d1)):
        raise ValueError("raising must keep the sky where it is")
    if np.any(d1[fin] > d0[fin]) or np.any(d1[fin] <= 0):
        raise ValueError("raised depth must satisfy 0 < raised <= depth")
    normals = gbuffer.view_normals()
    g0 = with_normals(gbuffer, d0, normals)
    g1 = with_normals(gbuffer, np.asarray(raised_depth), normals)
    a0 = _ao(ao_fn, g0, settings, "original")
    a1 = _ao(ao_fn, g1, settings, "raised")
    rs, cs = gbuffer.inner
    same = fin[rs, cs] & (d1[rs, cs] == d0[rs, cs])
    drop = np.where(same, a0 - a1, -np.inf)
    if not same.any():
        return 0.0
    k = int(np.argmax(drop))
    worst = float(drop.flat[k])
    if worst > tol:
        r, c = np.unravel_index(k, drop.shape)
        raise AssertionError(
            f"raising the height field lowered A by {worst:.6g} (> tol {tol:g}) at inner "
            f"pixel ({r}, {c}): {a0[r, c]:.9g} -> {a1[r, c]:.9g} "
            f"({int((drop > tol).sum())} of {int(same.sum())} unchanged receivers dropped); "
            f"{int((d1 < d0).sum())} pixels raised")
    return min(0.0, -worst)


def check_transpose(ao_fn, gbuffer: GBuffer, settings: Settings, *, tol=1e-9):
    """Transposing a square buffer with a symmetric camera (``fx = fy`` or ``sx = sy``,
    ``cx = cy``, ``gx = gy``) transposes ``A`` when the ``N`` directions are symmetric under
    transposition (``N`` a multiple of 4). Returns the largest difference."""
    _check_transposable(gbuffer, settings)
    a = _ao(ao_fn, gbuffer, settings, "original")
    at = _ao(ao_fn, transposed_gbuffer(gbuffer), settings, "transposed")
    return check_close(at, a.T, atol=tol, mask=_receivers_mask(gbuffer).T,
                       what="AO of the transposed buffer vs the transposed AO")


def _bins_of(level, m0, n_steps):
    """Bin index (array index into ``level``) of each step column."""
    steps = m0 + np.arange(n_steps)
    return steps // int(level.size) - int(level.k0)


def _scatter_extreme(values, valid, bins, n_bins, fn, fill):
    """Per line and bin, ``fn`` (np.minimum / np.maximum) over valid samples."""
    nl = values.shape[0]
    out = np.full((nl, n_bins), fill, np.float64)
    ok = (bins >= 0) & (bins < n_bins)
    if not ok.all():
        raise AssertionError(f"sample columns fall outside the level's bins "
                             f"({int((~ok).sum())} columns; k0 or n_bins wrong)")
    rows = np.broadcast_to(np.arange(nl)[:, None], values.shape)
    cols = np.broadcast_to(bins[None, :], values.shape)
    fn.at(out, (rows[valid], cols[valid]), values[valid])
    return out


def check_proxy_conservative(proxy, samples, *, tilt_deg: float = 15.0, rtol: float = 1e-12,
                             tight: bool = True):
    """The proxy is conservative: every bin of every LOD level is at least as high as
    every valid sample it covers, and each coarser bin at least as high as the finer bins
    it covers.

    ``proxy``: ``.grid.m0`` (first step) and ``.levels`` (level ``l``: ``points (n_lines,
    n_bins, 2)``, ``valid``, ``k0``, ``size`` = steps per bin, ``support`` for two views or
    None); ``samples = (a, b, valid)`` of the same grid, ``(n_lines, n_steps)`` (the
    output of ``line_samples``).

    One view: ``points[..., 1]`` (``b``, the in-plane depth: smaller is higher) is at most
    every covered sample's ``b``. Two views (``support`` present): each support value
    ``m_+-`` is at least ``+-a sin(beta) - b cos(beta)`` of every covered sample, and the
    end point is the support lines' intersection. ``valid`` is set exactly where a bin
    covers a valid sample. With ``tight`` the bounds must also be attained (the highest
    point is a sample of the bin; the support values are maxima). ``rtol`` is relative to
    the largest ``|a|, |b|``. Returns the number of bins checked.
    """
    a, b, valid = (np.asarray(x) for x in samples)
    valid = valid.astype(bool)
    m0 = int(proxy.grid.m0)
    n_steps = a.shape[1]
    scale = float(max(np.abs(a[valid]).max(initial=0.0), np.abs(b[valid]).max(initial=0.0),
                      1e-300))
    tol = rtol * scale
    beta = math.radians(tilt_deg)
    sb, cb = math.sin(beta), math.cos(beta)
    checked = 0
    prev = None
    for lv in proxy.levels:
        pts = np.asarray(lv.points, np.float64)
        vb = np.asarray(lv.valid, bool)
        nl, nb = vb.shape
        name = f"level {lv.level if hasattr(lv, 'level') else '?'} (bins of {lv.size})"
        if pts.shape != (nl, nb, 2) or nl != a.shape[0]:
            raise AssertionError(f"{name}: points shape {pts.shape}, valid {vb.shape}, "
                                 f"samples {a.shape}")
        bins = _bins_of(lv, m0, n_steps)
        any_valid = _scatter_extreme(np.ones(a.shape), valid, bins, nb, np.maximum, 0.0) > 0
        if not np.array_equal(any_valid, vb):
            bad = np.argwhere(any_valid != vb)[0]
            raise AssertionError(f"{name}: bin valid flag wrong at line {bad[0]}, bin "
                                 f"{bad[1]}: {bool(vb[tuple(bad)])}, expected "
                                 f"{bool(any_valid[tuple(bad)])}")
        if lv.support is None:
            bmin = _scatter_extreme(b, valid, bins, nb, np.minimum, np.inf)
            over = np.where(vb, pts[..., 1] - bmin, -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(
                    f"{name}: not conservative at line {i}, bin {k}: stored b = "
                    f"{pts[i, k, 1]!r} is below (lower than) the highest covered sample "
                    f"b = {bmin[i, k]!r}")
            if tight:
                # the stored point is one of the bin's samples
                hit = np.zeros((nl, nb), bool)
                for j in range(n_steps):
                    k = bins[j]
                    same = (valid[:, j] & (np.abs(a[:, j] - pts[:, k, 0]) <= tol)
                            & (np.abs(b[:, j] - pts[:, k, 1]) <= tol))
                    hit[:, k] |= same
                miss = vb & ~hit
                if miss.any():
                    i, k = np.argwhere(miss)[0]
                    raise AssertionError(
                        f"{name}: the stored point {tuple(pts[i, k])} of line {i}, bin {k} "
                        f"is not a sample of the bin (highest sample b = {bmin[i, k]!r})")
            if prev is not None and prev.support is None:
                _check_lod_pair(prev, lv, tol, name, tight)
        else:
            sup = np.asarray(lv.support, np.float64)
            for sgn, col, label in ((1.0, 0, "m+"), (-1.0, 1, "m-")):
                proj = sgn * a * sb - b * cb
                pmax = _scatter_extreme(proj, valid, bins, nb, np.maximum, -np.inf)
                under = np.where(vb, pmax - sup[..., col], -np.inf)
                if np.any(under > tol):
                    i, k = np.unravel_index(int(np.argmax(under)), under.shape)
                    raise AssertionError(
                        f"{name}: support {label} not conservative at line {i}, bin {k}: "
                        f"{sup[i, k, col]!r} < sample projection {pmax[i, k]!r}")
                if tight:
                    above = np.where(vb, sup[..., col] - pmax, -np.inf)
                    if np.any(above > tol):
                        i, k = np.unravel_index(int(np.argmax(above)), above.shape)
                        raise AssertionError(
                            f"{name}: support {label} at line {i}, bin {k} is {sup[i, k, col]!r}, "
                            f"above the largest sample projection {pmax[i, k]!r}")
            mp, mm = sup[..., 0], sup[..., 1]
            sa_ = (mp - mm) / (2 * sb)
            sb_ = -(mp + mm) / (2 * cb)
            check_close(np.where(vb, pts[..., 0], 0), np.where(vb, sa_, 0), atol=tol,
                        what=f"{name}: end point a vs the support lines' intersection")
            check_close(np.where(vb, pts[..., 1], 0), np.where(vb, sb_, 0), atol=tol,
                        what=f"{name}: end point b vs the support lines' intersection")
            bmin = _scatter_extreme(b, valid, bins, nb, np.minimum, np.inf)
            over = np.where(vb, pts[..., 1] - bmin, -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(f"{name}: end point b = {pts[i, k, 1]!r} of line {i}, "
                                     f"bin {k} is below the highest sample {bmin[i, k]!r}")
            if prev is not None and prev.support is not None:
                _check_lod_pair(prev, lv, tol, name, tight)
        checked += int(vb.sum())
        prev = lv
    return checked


def _check_lod_pair(fine, coarse, tol, name, tight):
    """A coarse bin is at least as high as the two fine bins it covers (supports >=)."""
    nl, nb = coarse.valid.shape
    nf = fine.valid.shape[1]
    off = int(fine.k0) - 2 * int(coarse.k0)
    if int(coarse.k0) != int(fine.k0) // 2 or int(coarse.size) != 2 * int(fine.size):
        raise AssertionError(f"{name}: k0 {coarse.k0} / size {coarse.size} do not halve the "
                             f"finer level's k0 {fine.k0} / size {fine.size}")
    children = [np.arange(nb) * 2 + c - off for c in range(2)]
    fv = np.asarray(fine.valid, bool)
    fp = np.asarray(fine.points, np.float64)
    cv = np.asarray(coarse.valid, bool)
    cp = np.asarray(coarse.points, np.float64)
    any_child = np.zeros((nl, nb), bool)
    for ch in children:
        inside = (ch >= 0) & (ch < nf)
        chc = np.clip(ch, 0, nf - 1)
        cvalid = fv[:, chc] & inside[None, :]
        any_child |= cvalid
        if fine.support is None:
            over = np.where(cvalid & cv, cp[..., 1] - fp[:, chc, 1], -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(f"{name}: bin {k} of line {i} (b = {cp[i, k, 1]!r}) is "
                                     f"lower than a finer bin it covers ({fp[i, chc[k], 1]!r})")
        else:
            fs = np.asarray(fine.support, np.float64)
            cs = np.asarray(coarse.support, np.float64)
            under = np.where((cvalid & cv)[..., None], fs[:, chc] - cs, -np.inf)
            if np.any(under > tol):
                i, k, s = np.unravel_index(int(np.argmax(under)), under.shape)
                raise AssertionError(f"{name}: support {s} of line {i}, bin {k} "
                                     f"({cs[i, k, s]!r}) is below a finer bin's "
                                     f"({fs[i, chc[k], s]!r})")
    if not np.array_equal(any_child, cv):
        i, k = np.argwhere(any_child != cv)[0]
        raise AssertionError(f"{name}: valid flag of line {i}, bin {k} is {bool(cv[i, k])}, "
                             f"but its finer bins say {bool(any_child[i, k])}")
    if tight and fine.support is None:
        hit = np.zeros((nl, nb), bool)
        for ch in children:
            inside = (ch >= 0) & (ch < nf)
            chc = np.clip(ch, 0, nf - 1)
            hit |= (fv[:, chc] & inside[None, :]
                    & np.all(np.abs(fp[:, chc] - cp) <= tol, axis=-1))
        miss = cv & ~hit
        if miss.any():
            i, k = np.argwhere(miss)[0]
            raise AssertionError(f"{name}: the point of line {i}, bin {k} is neither of the "
                                 "finer bins' points")


def check_running_sums(level, *, rtol: float = 1e-12):
    """The running sums of a level (``sums (n_lines + 1, n_bins, 2)``, ``counts (n_lines
    + 1, n_bins)``) give, for every window of lines ``[i0, i1)`` and every bin, the sum of
    the per-line end points (lines without data add 0) and the count of lines with data;
    where every line has data, ``(sums[i1] - sums[i0]) / (i1 - i0)`` is the mean of the
    per-line values. Tolerance: ``rtol`` times the largest partial sum of ``|value|``.
    Returns the largest error found."""
    pts = np.asarray(level.points, np.float64)
    vb = np.asarray(level.valid, bool)
    sums = np.asarray(level.sums, np.float64)
    counts = np.asarray(level.counts)
    nl, nb = vb.shape
    if sums.shape != (nl + 1, nb, 2) or counts.shape != (nl + 1, nb):
        raise AssertionError(f"running sums have shapes {sums.shape}, {counts.shape}; "
                             f"expected {(nl + 1, nb, 2)}, {(nl + 1, nb)}")
    if np.any(sums[0] != 0) or np.any(counts[0] != 0):
        raise AssertionError("running sums must start at 0 (row 0)")
    vals = np.where(vb[..., None], pts, 0.0)
    absum = np.abs(vals).sum(axis=0).max(initial=0.0)
    tol = rtol * max(absum, 1e-300) + 1e-300
    i0, i1 = np.triu_indices(nl + 1, k=1)
    csum = np.concatenate([np.zeros((1, nb, 2)), np.cumsum(vals, axis=0)])
    ccnt = np.concatenate([np.zeros((1, nb), np.int64), np.cumsum(vb, axis=0)])
    exp_cnt = ccnt[i1] - ccnt[i0]
    got_cnt = counts[i1] - counts[i0]
    if not np.array_equal(exp_cnt, got_cnt):
        w, k = np.argwhere(exp_cnt != got_cnt)[0]
        raise AssertionError(f"counts over lines [{i0[w]}, {i1[w]}) of bin {k}: "
                             f"{got_cnt[w, k]}, expected {exp_cnt[w, k]}")
    got = sums[i1] - sums[i0]
    exp = csum[i1] - csum[i0]
    worst = check_close(got, exp, atol=tol,
                        what="running-sum window sums vs the sum of the per-line values")
    full = exp_cnt == (i1 - i0)[:, None]
    if full.any():
        n = (i1 - i0)[:, None, None].astype(np.float64)
        # the mean computed directly, line by line, for the full windows
        mean_direct = np.zeros_like(got)
        for w in range(len(i0)):
            mean_direct[w] = vals[i0[w]:i1[w]].mean(axis=0)
        worst = max(worst, check_close(
            got / n, mean_direct, atol=tol, mask=np.broadcast_to(full[..., None], got.shape),
            what="running-sum average vs the mean of the per-line values"))
    return worst


def check_sector_average(sector_average, level, lines, bins, half_widths, *,
                         rtol: float = 1e-12):
    """``sector_average(level, lines, bins, half_widths) -> (points (n, 2), ok (n,))``
    against a brute-force mean: the window ``[line - h, line + h]`` with the largest
    ``h <= half_width`` that lies inside the level and whose lines all have data at the
    bin (``ok`` False when even the receiver's own line has none, or the line or bin is
    outside the level). Returns the largest error."""
    pts = np.asarray(level.points, np.float64)
    vb = np.asarray(level.valid, bool)
    nl, nb = vb.shape
    lines = np.asarray(lines, np.int64)
    bins = np.asarray(bins, np.int64)
    hws = np.broadcast_to(np.asarray(half_widths, np.int64), lines.shape)
    got, ok = sector_average(level, lines, bins, hws)
    got = np.asarray(got, np.float64)
    ok = np.asarray(ok, bool)
    exp = np.zeros((len(lines), 2))
    exp_ok = np.zeros(len(lines), bool)
    for q, (li, k, hw) in enumerate(zip(lines, bins, hws)):
        if not (0 <= li < nl and 0 <= k < nb):
            continue
        for h in range(int(hw), -1, -1):
            lo, hi = li - h, li + h + 1
            if lo >= 0 and hi <= nl and vb[lo:hi, k].all():
                exp[q] = pts[lo:hi, k].mean(axis=0)
                exp_ok[q] = True
                break
    if not np.array_equal(ok, exp_ok):
        q = int(np.argmax(ok != exp_ok))
        raise AssertionError(f"sector_average ok = {bool(ok[q])} for line {lines[q]}, bin "
                             f"{bins[q]}, half-width {hws[q]}; expected {bool(exp_ok[q])}")
    scale = max(float(np.abs(pts[vb]).max(initial=0.0)), 1e-300)
    return check_close(np.where(ok[:, None], got, 0.0), exp, atol=rtol * scale,
                       what="sector average vs the brute-force window mean")


def check_slice_weights(weights, *, atol: float = 1e-12):
    """Azimuthal widths ``W_j`` (``(N, ...)``) are positive and sum to ``2 pi`` at every
    pixel. Returns the largest deviation of the sum."""
    w = np.asarray(weights, np.float64)
    if np.any(~(w > 0)):
        raise AssertionError(f"slice weights must be positive; min {np.nanmin(w)!r}")
    return check_close(w.sum(axis=0), np.full(w.shape[1:], 2 * np.pi), atol=atol,
                       what="sum of the slice weights vs 2 pi")


def check_rejects(fn, match: str, exceptions=(ValueError,)):
    """``fn()`` raises one of ``exceptions`` whose message contains ``match``
    (case-insensitive). Returns the message."""
    try:
        fn()
    except exceptions as exc:
        msg = str(exc)
        if match.lower() not in msg.lower():
            raise AssertionError(f"the error {type(exc).__name__}({msg!r}) does not mention "
                                 f"{match!r}") from exc
        return msg
    except Exception as exc:  # noqa: BLE001 - report what came instead
        raise AssertionError(f"expected {' or '.join(e.__name__ for e in exceptions)} "
                             f"mentioning {match!r}, got {type(exc).__name__}: {exc}") from exc
    raise AssertionError(f"expected {' or '.join(e.__name__ for e in exceptions)} "
                         f"mentioning {match!r}; nothing was raised")


# ---------------------------------------------------------------------------------------
# strategies (Hypothesis)
# ---------------------------------------------------------------------------------------

def _st():
    try:
        from hypothesis import strategies
    except ImportError as exc:  # pragma: no cover
        raise ImportError("ssffao.testing strategies need hypothesis "
                          "(pip install 'ssffao[test]')") from exc
    return strategies


def _as_strategy(st, x):
    return x if isinstance(x, st.SearchStrategy) else st.just(x)


def cameras(shape=(32, 32), *, kinds=CAMERA_KINDS, scale: float = 1.0,
            symmetric: bool = False, fov_deg=(20.0, 100.0), aspect=(0.6, 1.6)):
    """Cameras for an ``(H, W)`` buffer (guard band included).

    Perspective: vertical field of view ``fov_deg`` (20..100 degrees) over the buffer,
    ``fx / fy`` in ``aspect`` (default ``[0.6, 1.6]``), principal point off-centre by up to 30% of the buffer.
    Orthographic: pixel size ``scale * 10^[-2.5, -0.5]`` with ``sx / sy`` in ``[0.6, 1.6]``
    and the same off-centre principal point. ``symmetric`` forces ``fx = fy`` (``sx = sy``)
    and ``cx = cy`` (for transposition tests; then ``H`` must equal ``W``).
    """
    st = _st()
    h, w = shape

    @st.composite
    def build(draw):
        kind = draw(st.sampled_from(tuple(kinds)))
        ratio = 1.0 if symmetric else draw(st.floats(*aspect))
        ox = draw(st.floats(-0.3, 0.3))
        oy = ox if symmetric else draw(st.floats(-0.3, 0.3))
        cx, cy = w / 2 + ox * w, h / 2 + oy * h
        if symmetric:
            cy = cx
        if kind == "perspective":
            fov = draw(st.floats(*fov_deg))
            fy = (h / 2) / math.tan(math.radians(fov) / 2)
            return PerspectiveCamera(fy * ratio, fy, cx, cy)
        px = scale * 10 ** draw(st.floats(-2.5, -0.5))
        return OrthographicCamera(px * ratio, px, cx, cy)

    return build()


def _smooth_field(rng_params, x, y):
    """Sum of low-frequency sines, roughly in [-1, 1]."""
    out = np.zeros_like(x)
    for amp, fx, fy, ph in rng_params:
        out += amp * np.sin(2 * np.pi * (fx * x + fy * y) + ph)
    total = sum(abs(p[0]) for p in rng_params) or 1.0
    return out / total


def depth_buffers(camera: Camera, shape, *, kinds=DEPTH_KINDS, sky=SKY_KINDS,
                  dtypes=("float32", "float64"), log10_depth=(-4.0, 6.0),
                  min_grazing_deg: float | None = None):
    """Linear depth buffers ``(H, W)`` for ``camera``.

    ``kinds``: ``smooth`` (a sum of 1-4 low-frequency sines, relief 0.1%-50% of the base
    depth), ``stepped`` (piecewise-constant: half-plane steps of any orientation and
    boxes, so discontinuities of every direction), ``noisy`` (smooth plus per-pixel noise
    of 0.01%-10%), ``plane`` (a plane of any orientation facing the camera; sky beyond its
    horizon; see ``min_grazing_deg``), ``decades`` (log-depth smooth, spanning up to ten
    decades inside one buffer). The base depth is ``10^log10_depth`` (default 1e-4..1e6).

    ``sky``: ``none``, ``holes`` (isolated sky pixels) or ``region`` (a sky half-plane or
    disc); a plane keeps its own horizon sky and gets no extra sky. ``dtypes``: the
    array's float type. ``min_grazing_deg`` (plane only): the plane is seen everywhere
    at least this far above grazing (orthographic: its normal within ``90 - min`` of the
    view axis), so no pixel is sky.
    """
    st = _st()
    h, w = shape

    sines = st.lists(st.tuples(st.floats(0.2, 1.0), st.floats(-2.5, 2.5), st.floats(-2.5, 2.5),
                               st.floats(0, 2 * np.pi)), min_size=1, max_size=4)

    @st.composite
    def build(draw):
        kind = draw(st.sampled_from(tuple(kinds)))
        d0 = 10.0 ** draw(st.floats(*log10_depth))
        seed = draw(st.integers(0, 2 ** 32 - 1))
        rng = np.random.default_rng(seed)
        u, v = camera.pixel_grid(h, w)
        x, y = u / w, v / h
        if kind == "smooth":
            rel = 10 ** draw(st.floats(-3.0, math.log10(0.5)))
            d = d0 * (1 + rel * _smooth_field(draw(sines), x, y))
        elif kind == "noisy":
            rel = 10 ** draw(st.floats(-3.0, math.log10(0.3)))
            noise = 10 ** draw(st.floats(-4.0, -1.0))
            d = d0 * (1 + rel * _smooth_field(draw(sines), x, y))
            d *= 1 + noise * np.clip(rng.standard_normal((h, w)), -3, 3)
        elif kind == "stepped":
            d = np.full((h, w), d0)
            for _ in range(draw(st.integers(1, 4))):
                ang = draw(st.floats(0, 2 * np.pi))
                px, py = draw(st.floats(0, 1)), draw(st.floats(0, 1))
                dh = d0 * draw(st.floats(-0.6, 0.6))
                d += np.where(np.cos(ang) * (x - px) + np.sin(ang) * (y - py) > 0, dh, 0.0)
            for _ in range(draw(st.integers(0, 3))):
                x0, y0 = draw(st.floats(0, 0.9)), draw(st.floats(0, 0.9))
                bw, bh = draw(st.floats(0.05, 0.5)), draw(st.floats(0.05, 0.5))
                inside = (x >= x0) & (x < x0 + bw) & (y >= y0) & (y < y0 + bh)
                d = np.where(inside, d0 * draw(st.floats(0.3, 1.5)), d)
            d = np.maximum(d, 0.05 * d0)
        elif kind == "decades":
            lo = draw(st.floats(log10_depth[0], log10_depth[1]))
            hi = draw(st.floats(lo, log10_depth[1]))
            d = 10.0 ** (lo + (hi - lo) * (0.5 + 0.5 * _smooth_field(draw(sines), x, y)))
        elif kind == "plane":
            d = _draw_plane(draw, st, camera, shape, d0, min_grazing_deg)
        else:
            raise ValueError(f"unknown depth kind {kind!r}")
        if kind != "plane":
            sk = draw(st.sampled_from(tuple(sky)))
            if sk == "holes":
                p = draw(st.floats(0.005, 0.2))
                d = np.where(rng.random((h, w)) < p, np.inf, d)
            elif sk == "region":
                if draw(st.booleans()):
                    ang = draw(st.floats(0, 2 * np.pi))
                    off = draw(st.floats(0.1, 0.6))
                    m = np.cos(ang) * (x - 0.5) + np.sin(ang) * (y - 0.5) > off - 0.5
                else:
                    cx_, cy_ = draw(st.floats(0, 1)), draw(st.floats(0, 1))
                    rad = draw(st.floats(0.05, 0.4))
                    m = (x - cx_) ** 2 + (y - cy_) ** 2 < rad ** 2
                d = np.where(m, np.inf, d)
        dtype = np.dtype(draw(st.sampled_from(tuple(dtypes))))
        return d.astype(dtype)

    return build()


def _draw_plane(draw, st, camera, shape, d0, min_grazing_deg):
    phi = draw(st.floats(0, 2 * np.pi))
    frac = draw(st.floats(0, 1))
    if not camera.is_perspective:
        g = 1.0 if min_grazing_deg is None else min_grazing_deg
        theta = frac * math.radians(90 - g)
        n = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                      math.cos(theta)])
        return plane_depth(camera, shape, n, d0)
    if min_grazing_deg is None:
        theta = frac * math.radians(89.0)
        n = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                      math.cos(theta)])
        return plane_depth(camera, shape, n, d0)
    # rotate away from the mean corner direction, as far as the grazing limit allows
    rays = _corner_rays(camera, shape)
    centre = _unit(-rays.sum(axis=0))
    e1 = _unit(np.cross(centre, [0.0, 1.0, 0.0] if abs(centre[1]) < 0.9 else [1.0, 0, 0]))
    e2 = np.cross(centre, e1)
    tdir = math.cos(phi) * e1 + math.sin(phi) * e2

    def normal(t):
        return _unit(centre + t * tdir)

    if not plane_normal_visible(camera, shape, centre, min_grazing_deg):
        from hypothesis import assume
        assume(False)
    lo, hi = 0.0, 1.0
    while plane_normal_visible(camera, shape, normal(hi), min_grazing_deg) and hi < 1e6:
        lo, hi = hi, 2 * hi
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if plane_normal_visible(camera, shape, normal(mid),
                                                   min_grazing_deg) else (lo, mid)
    n = normal(frac * lo)
    return plane_depth(camera, shape, n, d0, horizon_deg=0.0)


def gbuffers(*, inner=(12, 40), guard=(0, 6), square: bool = False, kinds=DEPTH_KINDS,
             camera_kinds=CAMERA_KINDS, sky=SKY_KINDS, dtypes=("float32", "float64"),
             symmetric_camera: bool = False, min_grazing_deg: float | None = None,
             log10_depth=(-4.0, 6.0), normals: bool = False, aspect=(0.6, 1.6)):
    """G-buffers: inner size ``inner`` (min, max) pixels per side, guard band ``guard``
    (min, max) per side, a camera of :func:`cameras` (``fx / fy`` in ``aspect``) for the
    whole buffer and a depth of
    :func:`depth_buffers`. ``square`` (and ``symmetric_camera``, which implies equal
    guards) for transposition tests; ``normals`` attaches the reconstructed normals
    explicitly (as a renderer would)."""
    st = _st()

    @st.composite
    def build(draw):
        iw = draw(st.integers(*inner))
        ih = iw if square or symmetric_camera else draw(st.integers(*inner))
        gx = draw(st.integers(*guard))
        gy = gx if symmetric_camera else draw(st.integers(*guard))
        shape = (ih + 2 * gy, iw + 2 * gx)
        cam = draw(cameras(shape, kinds=camera_kinds, symmetric=symmetric_camera,
                           aspect=aspect))
        if not cam.is_perspective:
            # orthographic: the scene's depth scale is relative to the pixel size
            exp = draw(st.floats(*log10_depth))
            sx_rel = cam.sx / cam.sy
            px = 10 ** exp * 10 ** draw(st.floats(-2.0, -0.5))
            cam = OrthographicCamera(px * sx_rel, px, cam.cx, cam.cy)
            depth = draw(depth_buffers(cam, shape, kinds=kinds, sky=sky, dtypes=dtypes,
                                       log10_depth=(exp, exp),
                                       min_grazing_deg=min_grazing_deg))
        else:
            depth = draw(depth_buffers(cam, shape, kinds=kinds, sky=sky, dtypes=dtypes,
                                       log10_depth=log10_depth,
                                       min_grazing_deg=min_grazing_deg))
        g = GBuffer(depth, cam, gx, gy)
        if normals:
            g = with_normals(g)
        return g

    return build()


def settings(*, scale: float = 1.0, radius_rel=(0.01, 3.0), falloffs=FALLOFF_NAMES,
             directions=(4, 8, 16), **fixed):
    """Random valid :class:`~ssffao.settings.Settings`: ``directions`` from {4, 8, 16},
    ``b0`` 1..16, 1 or 2 views (tilt 5..45 degrees), LOD on/off, ``near_radius`` 0..16,
    ``sector_scale`` 0..2, ``far_spacing`` 0.5..1.25 (see below), ``near_step`` 0.5..2, exact near field
    on/off, far-only on/off, ``falloffs`` by name, radius ``scale * 10^[log10 radius_rel]``
    (pass :func:`scene_scale` of the buffer), quadrature 1..8 nodes, segment / endpoint
    falloff distance, every skip on/off. Keyword ``fixed`` fields override (a value or a
    strategy), e.g. ``settings(views=2, falloff=st.sampled_from(["linear", "constant"]))``.

    ``far_spacing`` stays below ``4 / pi`` by default: with ``far_spacing * 2 pi / N >= 2``
    the fast path's reach computation (``_reach_levels``) never terminates for a
    finite-support falloff (OverflowError); ``tests/property/test_prop_skips.py`` keeps an
    xfail reproduction. Pass ``far_spacing=...`` to draw outside it.
    """
    st = _st()
    lo, hi = (math.log10(r) for r in radius_rel)
    base = dict(
        directions=st.sampled_from(tuple(directions)),
        b0=st.integers(1, 16),
        views=st.sampled_from((1, 2)),
        view_tilt_deg=st.floats(5.0, 45.0),
        lod=st.booleans(),
        far_spacing=st.floats(0.5, 1.25),
        sector_scale=st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 2.0)),
        near_radius=st.one_of(st.integers(0, 16).map(float), st.floats(0.0, 16.0)),
        near_step=st.sampled_from((0.5, 1.0, 1.5, 2.0)),
        near_exact=st.booleans(),
        far_only=st.booleans(),
        falloff=st.sampled_from(tuple(falloffs)),
        radius=st.floats(lo, hi).map(lambda e: scale * 10.0 ** e),
        quadrature=st.sampled_from((1, 2, 4, 8)),
        falloff_distance=st.sampled_from(("segment", "endpoint")),
        skip_sky=st.booleans(),
        skip_unreachable=st.booleans(),
        skip_converged=st.booleans(),
    )
    unknown = set(fixed) - {f for f in Settings.__dataclass_fields__ if not f.startswith("_")}
    if unknown:
        raise TypeError(f"unknown Settings fields {sorted(unknown)}")
    for k, v in fixed.items():
        base[k] = _as_strategy(st, v)
    return st.fixed_dictionaries(base).map(lambda kw: Settings(**kw))


def ao_cases(*, gbuffer_kwargs=None, settings_kwargs=None):
    """``(gbuffer, settings)`` pairs: a :func:`gbuffers` draw and :func:`settings` with
    the radius relative to that buffer's :func:`scene_scale`."""
    st = _st()
    gk = dict(gbuffer_kwargs or {})
    sk = dict(settings_kwargs or {})

    @st.composite
    def build(draw):
        g = draw(gbuffers(**gk))
        s = draw(settings(scale=scene_scale(g), **sk))
        return g, s

    return build()


def raised_depths(gbuffer: GBuffer):
    """Depths of ``gbuffer`` with some finite pixels moved toward the camera (``0 < d' <=
    d``, sky unchanged): a random set (a box, a half-plane or scattered pixels) lowered by
    a factor in ``[0.05, 1)``, in float64."""
    st = _st()
    h, w = gbuffer.shape

    @st.composite
    def build(draw):
        d = np.asarray(gbuffer.depth, np.float64)
        seed = draw(st.integers(0, 2 ** 32 - 1))
        rng = np.random.default_rng(seed)
        how = draw(st.sampled_from(("box", "halfplane", "scatter")))
        u, v = gbuffer.camera.pixel_grid(h, w)
        x, y = u / w, v / h
        if how == "box":
            x0, y0 = draw(st.floats(0, 0.9)), draw(st.floats(0, 0.9))
            bw, bh = draw(st.floats(0.05, 0.6)), draw(st.floats(0.05, 0.6))
            m = (x >= x0) & (x < x0 + bw) & (y >= y0) & (y < y0 + bh)
        elif how == "halfplane":
            ang, off = draw(st.floats(0, 2 * np.pi)), draw(st.floats(-0.4, 0.4))
            m = np.cos(ang) * (x - 0.5) + np.sin(ang) * (y - 0.5) > off
        else:
            m = rng.random((h, w)) < draw(st.floats(0.01, 0.5))
        factor = draw(st.floats(0.05, 0.99))
        jitter = draw(st.booleans())
        f = factor * (rng.uniform(0.8, 1.0, (h, w)) if jitter else 1.0)
        out = np.where(m & np.isfinite(d), d * np.minimum(f, 0.99), d)
        return out

    return build()


def bad_depths():
    """``(depth, expected_word)``: malformed depth buffers and a word the error must
    mention: NaN (``"NaN"``), zero / negative / ``-inf`` (``"positive"``), wrong number of
    dimensions (``"2-D"``), fewer than 2 x 2 pixels (``"at least 2 x 2"``)."""
    st = _st()

    @st.composite
    def build(draw):
        h, w = draw(st.integers(2, 12)), draw(st.integers(2, 12))
        d = np.full((h, w), 10 ** draw(st.floats(-3, 3)))
        dtype = draw(st.sampled_from(("float32", "float64")))
        problem = draw(st.sampled_from(("nan", "zero", "negative", "-inf", "1d", "3d",
                                        "tiny")))
        r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        if problem == "nan":
            d[r, c] = np.nan
            return d.astype(dtype), "NaN"
        if problem == "zero":
            d[r, c] = 0.0
            return d.astype(dtype), "positive"
        if problem == "negative":
            d[r, c] = -draw(st.floats(1e-6, 1e6))
            return d.astype(dtype), "positive"
        if problem == "-inf":
            d[r, c] = -np.inf
            return d.astype(dtype), "positive"
        if problem == "1d":
            return d.ravel().astype(dtype), "2-D"
        if problem == "3d":
            return d[..., None].repeat(3, axis=-1).astype(dtype), "2-D"
        return np.full((1, w), 1.0, dtype), "at least 2 x 2"

    return build()
