"""Cameras, projection, and depth adapters.

Conventions (used everywhere in ssffao):

* View space is right-handed: the camera sits at the origin looking along ``-z``,
  ``+y`` is up, ``+x`` is right.
* Linear depth ``d = -z_view > 0`` is measured along the optical axis (not along the
  ray). Sky / background is ``+inf``.
* Pixel ``(r, c)`` has its centre at ``u = c + 0.5``, ``v = r + 0.5``.
* Perspective intrinsics ``fx, fy, cx, cy`` (pixels):
  ``x = (u - cx) d / fx``, ``y = -(v - cy) d / fy``, ``z = -d``.
* Orthographic cameras: ``x = (u - cx) sx``, ``y = -(v - cy) sy``, ``z = -d``
  (``sx, sy`` are view-space units per pixel).

All intrinsics refer to the whole buffer, guard band included.

Depth adapters turn what a renderer stores (OpenGL or D3D hardware depth, reversed-Z,
infinite far plane, ray length) into linear depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import validation as V
from .constants import ASPECT_LIMIT, FOCAL_RANGE, UP_PARALLEL

__all__ = [
    "Camera",
    "PerspectiveCamera",
    "OrthographicCamera",
    "camera_from_projection",
    "perspective_projection_matrix",
    "orthographic_projection_matrix",
    "linear_depth_from_ndc",
    "ndc_from_linear_depth",
    "linear_depth_from_window",
    "window_from_linear_depth",
    "linear_depth_from_ray_length",
    "ray_length_from_linear_depth",
    "look_at",
]


def _finite_positive(name: str, value) -> float:
    return V.positive(value, f"camera parameter {name}")



def _focal(name: str, value) -> float:
    f = V.positive(value, f"camera parameter {name}")
    lo, hi = FOCAL_RANGE
    if not lo <= f <= hi:
        raise ValueError(f"camera parameter {name} must be between {lo:g} and {hi:g} "
                         f"pixels (a focal length), got {f:g}")
    return f


def _aspect(a: float, b: float, names: str) -> None:
    if not 1.0 / ASPECT_LIMIT <= a / b <= ASPECT_LIMIT:
        raise ValueError(f"camera {names} must be within {ASPECT_LIMIT:g}x of each other "
                         f"(pixels that anisotropic are not supported), got {a:g} and {b:g}")


def _finite(name: str, value) -> float:
    return V.real(value, f"camera parameter {name}")


@dataclass(frozen=True)
class Camera:
    """Common interface of the two camera kinds (do not instantiate directly)."""

    cx: float
    cy: float

    @property
    def is_perspective(self) -> bool:
        return isinstance(self, PerspectiveCamera)

    # -- ray directions -------------------------------------------------------------
    def ray_xy(self, u, v):
        """Per-unit-depth view-space offsets ``(x/d, y/d)`` (perspective) or view-space
        ``(x, y)`` (orthographic) of screen points ``(u, v)``."""
        raise NotImplementedError

    def unproject(self, u, v, depth):
        """View-space points of screen points ``(u, v)`` at linear ``depth``.

        Returns an array of shape ``broadcast(u, v, depth).shape + (3,)``.
        """
        u, v, depth = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float),
                                          np.asarray(depth, float))
        rx, ry = self.ray_xy(u, v)
        if self.is_perspective:
            return np.stack([rx * depth, ry * depth, -depth], axis=-1)
        return np.stack([rx, ry, -depth], axis=-1)

    def project(self, points):
        """Screen coordinates and linear depth ``(u, v, d)`` of view-space ``points``
        (array of shape ``(..., 3)``)."""
        raise NotImplementedError

    def view_dirs(self, u, v):
        """Unit vectors from the surface toward the camera (``V`` in the paper)
        at screen points ``(u, v)``, shape ``(..., 3)``."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        if not self.is_perspective:
            out = np.zeros(u.shape + (3,))
            out[..., 2] = 1.0
            return out
        rx, ry = self.ray_xy(u, v)
        r = np.stack([-rx, -ry, np.ones_like(rx)], axis=-1)
        return r / np.linalg.norm(r, axis=-1, keepdims=True)

    def pixel_grid(self, height: int, width: int):
        """Pixel-centre coordinates ``(u, v)`` of an ``height x width`` buffer."""
        u = np.arange(width, dtype=float) + 0.5
        v = np.arange(height, dtype=float) + 0.5
        return np.meshgrid(u, v)

    def positions(self, depth):
        """View-space positions of every pixel centre of a depth buffer, ``(H, W, 3)``.
        Sky (``inf``) pixels give non-finite positions."""
        depth = np.asarray(depth, float)
        u, v = self.pixel_grid(*depth.shape)
        with np.errstate(invalid="ignore"):
            return self.unproject(u, v, depth)

    def with_offset(self, dcol: float, drow: float) -> "Camera":
        """The same camera for a buffer whose pixel (0, 0) is this buffer's pixel
        ``(drow, dcol)`` (a crop or a guard band added)."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        raise NotImplementedError


@dataclass(frozen=True)
class PerspectiveCamera(Camera):
    """Pinhole camera from intrinsics in pixels (whole buffer, guard band included)."""

    fx: float = 1.0
    fy: float = 1.0

    def __init__(self, fx, fy, cx, cy):
        object.__setattr__(self, "fx", _focal("fx", fx))
        object.__setattr__(self, "fy", _focal("fy", fy))
        _aspect(self.fx, self.fy, "fx and fy")
        object.__setattr__(self, "cx", _finite("cx", cx))
        object.__setattr__(self, "cy", _finite("cy", cy))

    @classmethod
    def from_fov(cls, vfov_deg: float, width: int, height: int, *, gx: int = 0, gy: int = 0,
                 hfov_deg: float | None = None) -> "PerspectiveCamera":
        """Camera whose *inner* ``width x height`` image spans a vertical field of view of
        ``vfov_deg`` degrees (square pixels unless ``hfov_deg`` is given); the buffer adds
        ``gx`` columns and ``gy`` rows of guard band on each side."""
        vfov = V.positive(vfov_deg, "vfov_deg", hi=180.0, hi_open=True)
        width, height = _size("width", width), _size("height", height)
        fy = (height / 2) / math.tan(math.radians(vfov) / 2)
        if hfov_deg is None:
            fx = fy
        else:
            hfov = V.positive(hfov_deg, "hfov_deg", hi=180.0, hi_open=True)
            fx = (width / 2) / math.tan(math.radians(hfov) / 2)
        return cls(fx, fy, width / 2 + gx, height / 2 + gy)

    def ray_xy(self, u, v):
        return (np.asarray(u, float) - self.cx) / self.fx, -(np.asarray(v, float) - self.cy) / self.fy

    def project(self, points):
        p = np.asarray(points, float)
        d = -p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.cx + self.fx * p[..., 0] / d
            v = self.cy - self.fy * p[..., 1] / d
        return u, v, d

    def with_offset(self, dcol, drow):
        return PerspectiveCamera(self.fx, self.fy, self.cx - dcol, self.cy - drow)

    def to_dict(self):
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}

    def projection_matrix(self, width: int, height: int, near: float, far: float = math.inf):
        """OpenGL-style 4x4 projection matrix of this camera for a ``width x height``
        buffer (``far = inf`` gives the infinite-far-plane matrix)."""
        return perspective_projection_matrix(self.fx, self.fy, self.cx, self.cy, width, height,
                                             near, far)


@dataclass(frozen=True)
class OrthographicCamera(Camera):
    """Orthographic camera: ``sx, sy`` view-space units per pixel."""

    sx: float = 1.0
    sy: float = 1.0

    def __init__(self, sx, sy, cx, cy):
        object.__setattr__(self, "sx", _finite_positive("sx", sx))
        object.__setattr__(self, "sy", _finite_positive("sy", sy))
        _aspect(self.sx, self.sy, "sx and sy")
        object.__setattr__(self, "cx", _finite("cx", cx))
        object.__setattr__(self, "cy", _finite("cy", cy))

    @classmethod
    def from_extent(cls, view_height: float, width: int, height: int, *, gx: int = 0,
                    gy: int = 0) -> "OrthographicCamera":
        """Camera whose inner ``width x height`` image spans ``view_height`` view-space
        units vertically (square pixels)."""
        s = _finite_positive("view_height", view_height) / _size("height", height)
        width = _size("width", width)
        return cls(s, s, width / 2 + gx, height / 2 + gy)

    def ray_xy(self, u, v):
        return (np.asarray(u, float) - self.cx) * self.sx, -(np.asarray(v, float) - self.cy) * self.sy

    def project(self, points):
        p = np.asarray(points, float)
        return self.cx + p[..., 0] / self.sx, self.cy - p[..., 1] / self.sy, -p[..., 2]

    def with_offset(self, dcol, drow):
        return OrthographicCamera(self.sx, self.sy, self.cx - dcol, self.cy - drow)

    def to_dict(self):
        return {"sx": self.sx, "sy": self.sy, "cx": self.cx, "cy": self.cy}

    def projection_matrix(self, width: int, height: int, near: float, far: float):
        """OpenGL-style 4x4 orthographic projection matrix for a ``width x height`` buffer."""
        return orthographic_projection_matrix(self.sx, self.sy, self.cx, self.cy, width, height,
                                              near, far)


def _size(name, value) -> int:
    return V.integer(value, name, lo=1)


def camera_from_dict(params: dict) -> Camera:
    """Camera from a mapping with ``fx, fy, cx, cy`` (perspective) or ``sx, sy, cx, cy``
    (orthographic)."""
    keys = set(params)
    if {"fx", "fy"} <= keys and not ({"sx", "sy"} & keys):
        return PerspectiveCamera(params["fx"], params["fy"], params["cx"], params["cy"])
    if {"sx", "sy"} <= keys and not ({"fx", "fy"} & keys):
        return OrthographicCamera(params["sx"], params["sy"], params["cx"], params["cy"])
    raise ValueError("camera needs either fx, fy, cx, cy (perspective) or sx, sy, cx, cy "
                     f"(orthographic); got keys {sorted(keys)}")


# -- look-at -------------------------------------------------------------------------

def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """World-to-view 4x4 matrix of a camera at ``eye`` looking at ``target``.

    The view space follows the ssffao convention (camera looks along ``-z``)."""
    eye, target, up = (np.asarray(a, float).reshape(3) for a in (eye, target, up))
    for name, a in (("eye", eye), ("target", target), ("up", up)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite, got {a}")
    f = target - eye
    if np.linalg.norm(f) == 0:
        raise ValueError("eye and target must differ")
    f = f / np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < UP_PARALLEL:
        raise ValueError("the up vector is parallel to the viewing direction")
    s = s / np.linalg.norm(s)
    t = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, t, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


# -- projection matrices ----------------------------------------------------------------
#
# OpenGL convention: clip = P @ (x, y, z, 1); NDC = clip / w with NDC x, y, z in [-1, 1];
# u = (x_ndc + 1) / 2 * W, v = (1 - y_ndc) / 2 * H. A D3D-style matrix differs only in the
# depth row (z_ndc in [0, 1]); the depth adapters accept either through the matrix itself.

def perspective_projection_matrix(fx, fy, cx, cy, width, height, near, far=math.inf, *,
                                  convention: str = "gl", reversed_z: bool = False):
    """4x4 perspective projection of intrinsics for a ``width x height`` buffer.

    ``convention="gl"`` maps depth to NDC ``[-1, 1]``, ``"d3d"`` to ``[0, 1]``;
    ``reversed_z`` swaps near and far (near -> 1); ``far=inf`` gives the infinite
    far plane."""
    near = _finite_positive("near", near)
    if not far > near:
        raise ValueError(f"far ({far}) must exceed near ({near})")
    p = np.zeros((4, 4))
    p[0, 0] = 2 * fx / width
    p[0, 2] = 1 - 2 * cx / width
    p[1, 1] = 2 * fy / height
    p[1, 2] = 2 * cy / height - 1
    p[3, 2] = -1.0
    # z_ndc = (p22 z + p23) / (-z): choose p22, p23 so near/far map to the NDC ends.
    lo, hi = _ndc_range(convention)
    z_near, z_far = (hi, lo) if reversed_z else (lo, hi)
    # With d = -z: z_ndc = -p22 + p23 / d  =>  a + b / d with a = -p22, b = p23.
    if math.isinf(far):
        a = z_far
        b = (z_near - a) * near
    else:
        b = (z_near - z_far) / (1 / near - 1 / far)
        a = z_far - b / far
    p[2, 2] = -a
    p[2, 3] = b
    return p


def orthographic_projection_matrix(sx, sy, cx, cy, width, height, near, far, *,
                                   convention: str = "gl", reversed_z: bool = False):
    """4x4 orthographic projection for a ``width x height`` buffer."""
    if not (math.isfinite(near) and math.isfinite(far) and far > near):
        raise ValueError(f"orthographic near/far must be finite with far > near, got {near}, {far}")
    p = np.zeros((4, 4))
    p[0, 0] = 2 / (width * sx)
    p[0, 3] = 1 - 2 * cx / width
    p[1, 1] = 2 / (height * sy)
    p[1, 3] = 1 - 2 * cy / height
    p[3, 3] = 1.0
    lo, hi = _ndc_range(convention)
    z_near, z_far = (hi, lo) if reversed_z else (lo, hi)
    # z_ndc = p22 z + p23 = -p22 d + p23, linear in d.
    slope = (z_far - z_near) / (far - near)
    p[2, 2] = -slope
    p[2, 3] = z_near - slope * near
    return p


def _ndc_range(convention: str):
    if convention == "gl":
        return -1.0, 1.0
    if convention == "d3d":
        return 0.0, 1.0
    raise ValueError(f"convention must be 'gl' or 'd3d', got {convention!r}")


def camera_from_projection(projection, width: int, height: int) -> Camera:
    """Camera intrinsics from a 4x4 projection matrix (OpenGL column-vector convention,
    any depth range) for a ``width x height`` buffer."""
    p = np.asarray(projection, float)
    if p.shape != (4, 4):
        raise ValueError(f"projection must be a 4x4 matrix, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("projection matrix has non-finite entries")
    width, height = _size("width", width), _size("height", height)
    if p[3, 2] == -1 and p[3, 3] == 0:
        fx = p[0, 0] * width / 2
        fy = p[1, 1] * height / 2
        cx = (1 - p[0, 2]) * width / 2
        cy = (p[1, 2] + 1) * height / 2
        return PerspectiveCamera(fx, fy, cx, cy)
    if p[3, 2] == 0 and p[3, 3] == 1:
        sx = 2 / (p[0, 0] * width)
        sy = 2 / (p[1, 1] * height)
        cx = (1 - p[0, 3]) * width / 2
        cy = (1 - p[1, 3]) * height / 2
        return OrthographicCamera(sx, sy, cx, cy)
    raise ValueError("projection matrix is neither perspective (last row 0 0 -1 0) nor "
                     "orthographic (last row 0 0 0 1)")


# -- depth adapters ------------------------------------------------------------------

def linear_depth_from_ndc(z_ndc, projection, *, background=None):
    """Linear depth ``d = -z_view`` from NDC depth of the given projection matrix.

    Works for OpenGL ([-1, 1]) and D3D ([0, 1]) matrices, reversed-Z and infinite far
    planes alike, since it inverts the matrix's own depth row:
    perspective ``z_ndc = -p22 + p23 / d``, orthographic ``z_ndc = -p22 d + p23``.

    ``background``: the NDC value that marks sky (e.g. the far plane's value, or 0 for
    reversed-Z with an infinite far plane); those pixels become ``+inf``. By default the
    value an infinite depth would map to is treated as sky.
    """
    z = np.asarray(z_ndc)
    if not np.issubdtype(z.dtype, np.floating):
        raise TypeError(f"NDC depth must be floating point, got dtype {z.dtype}")
    if np.isnan(z).any():
        raise ValueError("NDC depth contains NaN")
    p = np.asarray(projection, float)
    if p.shape != (4, 4):
        raise ValueError(f"projection must be a 4x4 matrix, got shape {p.shape}")
    zf = z.astype(np.float64)
    if p[3, 2] == -1 and p[3, 3] == 0:
        a, b = -p[2, 2], p[2, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            d = b / (zf - a)
        sky_value = a  # z_ndc as d -> inf
    elif p[3, 2] == 0 and p[3, 3] == 1:
        d = (p[2, 3] - zf) / p[2, 2]
        sky_value = None
    else:
        raise ValueError("projection matrix is neither perspective nor orthographic")
    sky = np.zeros(z.shape, bool)
    if background is not None:
        sky |= zf == float(background)
    elif sky_value is not None:
        sky |= zf == sky_value
    d = np.where(sky, np.inf, d)
    bad = ~sky & ~(d > 0)
    if bad.any():
        raise ValueError(f"{int(bad.sum())} NDC depth values lie behind the camera or outside "
                         "the projection's depth range")
    return d


def ndc_from_linear_depth(depth, projection):
    """Inverse of :func:`linear_depth_from_ndc` (``inf`` maps to the far value)."""
    d = np.asarray(depth, float)
    p = np.asarray(projection, float)
    if p[3, 2] == -1 and p[3, 3] == 0:
        with np.errstate(divide="ignore"):
            return -p[2, 2] + p[2, 3] / d
    return -p[2, 2] * d + p[2, 3]


def linear_depth_from_window(z_window, projection, *, background=None):
    """Linear depth from OpenGL *window* depth in [0, 1] (``glReadPixels`` with the
    default ``glDepthRange(0, 1)``) for an OpenGL projection matrix."""
    z = np.asarray(z_window)
    if not np.issubdtype(z.dtype, np.floating):
        raise TypeError(f"window depth must be floating point, got dtype {z.dtype}")
    bg = None if background is None else 2 * float(background) - 1
    return linear_depth_from_ndc(2 * z.astype(np.float64) - 1, projection, background=bg)


def window_from_linear_depth(depth, projection):
    """Inverse of :func:`linear_depth_from_window`."""
    return (ndc_from_linear_depth(depth, projection) + 1) / 2


def linear_depth_from_ray_length(length, camera: Camera):
    """Linear depth from the distance camera -> surface along each pixel's ray
    (perspective: ``d = L / |(x/d, y/d, 1)|``; orthographic: unchanged)."""
    length = np.asarray(length, float)
    if length.ndim != 2:
        raise ValueError(f"ray-length buffer must be 2-D, got shape {length.shape}")
    if not camera.is_perspective:
        return length.copy()
    u, v = camera.pixel_grid(*length.shape)
    rx, ry = camera.ray_xy(u, v)
    return length / np.sqrt(1 + rx * rx + ry * ry)


def ray_length_from_linear_depth(depth, camera: Camera):
    """Inverse of :func:`linear_depth_from_ray_length`."""
    depth = np.asarray(depth, float)
    if depth.ndim != 2:
        raise ValueError(f"depth buffer must be 2-D, got shape {depth.shape}")
    if not camera.is_perspective:
        return depth.copy()
    u, v = camera.pixel_grid(*depth.shape)
    rx, ry = camera.ray_xy(u, v)
    return depth * np.sqrt(1 + rx * rx + ry * ry)
