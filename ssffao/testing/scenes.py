"""Scene helpers (NumPy only): planes of known depth, the scene scale, and the
transforms the invariance checks apply (scaling, transposition, explicit normals, a
unit falloff), plus the ``ao_fn`` callables of the reference and the fast path."""

from __future__ import annotations

import math

import numpy as np

from ..camera import Camera, OrthographicCamera
from ..constants import DIVISION_FLOOR
from ..gbuffer import GBuffer
from ..settings import METHODS, Settings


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
    return settings.replace(falloff="constant", radius=1e6 * max(extent, DIVISION_FLOOR))


def _ao_fn(combine, impl: str, method: str):
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}")

    def ao(gbuffer, settings):
        return combine.ambient_obscurance(gbuffer, settings, method=method).obscurance
    ao.__name__ = f"{impl}_{method}"
    return ao


def reference_ao(method: str = "ssffao"):
    """``ao_fn`` of the NumPy reference for ``method``."""
    from ..reference import combine
    return _ao_fn(combine, "reference", method)


def fast_ao(method: str = "ssffao"):
    """``ao_fn`` of the Numba fast path for ``method``."""
    from ..fast import combine
    return _ao_fn(combine, "fast", method)
