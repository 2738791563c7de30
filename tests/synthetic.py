"""Planes and a perspective camera for the tests. The profiles with a known answer (the
orthographic top-down profile, its quadrature) are in the kit: :mod:`ssffao.testing`
(:func:`~ssffao.testing.ortho_profile`, :func:`~ssffao.testing.profile_obscurance`)."""

import numpy as np

from ssffao.camera import PerspectiveCamera
from ssffao.gbuffer import GBuffer


def perspective(width=64, height=48, gx=8, gy=6, vfov=60.0):
    """A perspective camera for an inner ``width x height`` image plus guard band."""
    return PerspectiveCamera.from_fov(vfov, width, height, gx=gx, gy=gy)


def plane_depth(normal, camera, shape, offset=5.0):
    """Linear depth of the plane ``n . p = -offset`` seen by ``camera`` (sky where the
    plane is behind the camera or parallel to the view ray)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    h, w = shape
    u, v = camera.pixel_grid(h, w)
    rx, ry = camera.ray_xy(u, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        if camera.is_perspective:
            # n . d (rx, ry, -1) = -offset
            den = n[0] * rx + n[1] * ry - n[2]
            d = np.where(den < -1e-9, offset / -den, np.inf)
        else:
            # n . (rx, ry, -d) = -offset
            d = (offset + n[0] * rx + n[1] * ry) / n[2] if n[2] != 0 else np.full(rx.shape, np.inf)
            d = np.where(d > 0, d, np.inf)
    return d


def plane_gbuffer(normal, *, camera=None, inner=(64, 48), guard=(8, 6), offset=5.0):
    """G-buffer of a plane; the camera defaults to a 60-degree perspective."""
    gx, gy = guard
    w, h = inner
    cam = camera or perspective(w, h, gx, gy)
    return GBuffer(plane_depth(normal, cam, (h + 2 * gy, w + 2 * gx), offset), cam, gx, gy)
