"""Known answers by quadrature over the hemisphere for extruded profiles (NumPy only).

The geometry is a polyline ``z(x)`` in the xz-plane extruded along ``y`` (nothing beyond
its ends or beyond the extrusion's bounds: off-buffer space is empty). Seen by a camera
whose depth varies along the columns only, the sheet of docs/ALGORITHM.md is such an
extrusion under either camera: between two pixel-centre columns ``1/d`` (perspective)
or ``d`` (orthographic) is linear in ``u`` across both triangles of a quad, a plane that
contains the ``y`` axis, so the sheet is the polyline through the columns' view-space
points ``(x_k, -d_k)`` extruded along ``y`` and cut at the rows of the first and last
pixel centres. A receiver with unit normal ``n`` gets

    A = (1 / pi) int_{n . w > 0} F(D(w)) (n . w) dw
      = int_0^{2 pi} int_0^1 F(D(u, phi)) du dphi / (2 pi),   sin^2(theta) = u,

the cosine-weighted integral in the coordinates where it is uniform (``theta`` from
``n``), on a midpoint grid; ``D`` is the exact distance along the ray to the extruded
polyline. This is the continuous answer (no slices): the estimators reach it as their
number of directions grows, so the gap measures the azimuthal discretisation.
"""

from __future__ import annotations

import numpy as np

from ..camera import Camera, OrthographicCamera
from ..constants import QUADRATURE_START
from ..gbuffer import GBuffer

__all__ = ["polyline_hits", "cosine_grid", "profile_obscurance", "ortho_profile",
           "column_profile", "column_profile_obscurance"]


def polyline_hits(xs, zs, origin, dirs, *, y_range=(-np.inf, np.inf), camera=None,
                  v_range=None):
    """Distance along the rays from ``origin`` (3,) with directions ``dirs`` (..., 3) to the
    polyline through ``(xs, zs)`` extruded along ``y``; ``inf`` where they miss. A hit
    counts where its ``y`` lies in ``y_range``, or, with a ``camera``, where its screen
    ``v`` lies in ``v_range`` (the sheet's rows)."""
    xs = np.asarray(xs, np.float64)
    zs = np.asarray(zs, np.float64)
    x0, y0, z0 = (float(c) for c in origin)
    dirs = np.asarray(dirs, np.float64)
    dx, dy, dz = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    best = np.full(dx.shape, np.inf)
    for i in range(len(xs) - 1):
        ax, az = xs[i], zs[i]
        ex, ez = xs[i + 1] - ax, zs[i + 1] - az
        den = dx * ez - dz * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - x0) * ez - (az - z0) * ex) / den
            lam = ((ax - x0) * dz - (az - z0) * dx) / den
        ok = (t > 0) & (lam >= 0) & (lam <= 1) & (t < best)
        y = y0 + t * dy
        if camera is None:
            ok &= (y >= y_range[0]) & (y <= y_range[1])
        else:
            pts = np.stack([x0 + t * dx, y, z0 + t * dz], axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                _, v, _ = camera.project(pts)
            ok &= (v >= v_range[0]) & (v <= v_range[1])
        best = np.where(ok, t, best)
    return best


def cosine_grid(normal, n_u: int = 400, n_phi: int = 1600):
    """Unit directions ``(n_u * n_phi, 3)`` of the midpoint grid in ``(u, phi)`` about the
    unit ``normal`` (``sin^2 theta = u``): each carries the same share of the cosine
    weight."""
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    u = (np.arange(n_u) + 0.5) / n_u
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    uu, pp = np.meshgrid(u, phi, indexing="ij")
    s, c = np.sqrt(uu).ravel(), np.sqrt(1 - uu).ravel()
    return (s * np.cos(pp).ravel())[:, None] * e1 + (s * np.sin(pp).ravel())[:, None] * e2 \
        + c[:, None] * n


def _start(origin, toward_camera, scale):
    # like the reference, start a hair toward the camera: rays that point into the solid
    # at a crease then hit the surface at once instead of slipping along it
    return np.asarray(origin, np.float64) + QUADRATURE_START * scale * toward_camera


def profile_obscurance(xs, zs, x_r, z_r, falloff, *, normal=(0.0, 0.0, 1.0),
                       y_lo=-np.inf, y_hi=np.inf, y0=0.0, n_u=400, n_phi=1600):
    """Obscurance of a receiver at ``(x_r, y0, z_r)`` with unit ``normal`` under the
    polyline ``(xs, zs)`` extruded over ``y in [y_lo, y_hi]``, seen from straight above
    (orthographic: ``+z`` toward the camera)."""
    xs = np.asarray(xs, np.float64)
    zs = np.asarray(zs, np.float64)
    scale = max(float(np.max(np.abs(np.concatenate([xs, zs])))), abs(x_r), abs(z_r), 1.0)
    origin = _start((x_r, y0, z_r), np.array([0.0, 0.0, 1.0]), scale)
    d = polyline_hits(xs, zs, origin, cosine_grid(normal, n_u, n_phi), y_range=(y_lo, y_hi))
    return float(np.mean(falloff(d)))


def ortho_profile(profile, *, width=41, height=41, pixel=1.0, d0=100.0, guard=(0, 0),
                  normals=None):
    """Orthographic top-down view of a surface extruded along y, with height
    ``profile(x)`` (view-space ``x`` of each pixel column) above the plane at depth
    ``d0``: ``depth = d0 - profile(x)``; explicit ``normals`` (``(3,)`` for every pixel or
    ``(H, W, 3)``) when given."""
    gx, gy = guard
    h, w = height + 2 * gy, width + 2 * gx
    cam = OrthographicCamera(pixel, pixel, w / 2, h / 2)
    u, v = cam.pixel_grid(h, w)
    x, _ = cam.ray_xy(u, v)
    return GBuffer(d0 - profile(x), cam, gx, gy, _normals(normals, (h, w)))


def _normals(normals, shape):
    if normals is None:
        return None
    n = np.asarray(normals, np.float64)
    if n.shape == (3,):
        n = np.broadcast_to(n / np.linalg.norm(n), shape + (3,)).copy()
    return n


def column_profile(depths, camera: Camera, *, height: int, gx: int = 0, gy: int = 0,
                   normals=None) -> GBuffer:
    """A buffer of ``height`` rows whose depth is ``depths[c]`` all down column ``c``
    (the extruded profile of the module docstring under ``camera``); explicit ``normals``
    as in :func:`ortho_profile`."""
    row = np.asarray(depths, np.float64)
    d = np.broadcast_to(row, (int(height), len(row))).copy()
    return GBuffer(d, camera, gx, gy, _normals(normals, d.shape))


def _drop_collinear(xs, zs):
    """The polyline without the vertices inside straight runs (the same extrusion, fewer
    segments): where the two edges' cross product is exactly 0, as along a floor."""
    e = np.stack([np.diff(xs), np.diff(zs)], axis=-1)
    turn = e[:-1, 0] * e[1:, 1] - e[:-1, 1] * e[1:, 0]
    keep = np.concatenate([[True], turn != 0, [True]])
    return xs[keep], zs[keep]


def column_profile_obscurance(gbuffer: GBuffer, falloff, rows, cols, *, n_u=400,
                              n_phi=1600) -> np.ndarray:
    """The hemisphere quadrature's ``A`` of the receivers at buffer pixels ``(rows,
    cols)`` of a buffer whose depth varies along the columns only (:func:`column_profile`,
    :func:`ortho_profile`), with the buffer's normals (given or reconstructed)."""
    d = np.asarray(gbuffer.depth, np.float64)
    if not np.all(np.isfinite(d)) or not np.all(d == d[:1]):
        raise ValueError("column_profile_obscurance needs a sky-free depth that is "
                         "constant down every column")
    cam = gbuffer.camera
    h, w = d.shape
    u = np.arange(w) + 0.5
    pts = cam.unproject(u, np.full(w, 0.5), d[0])
    xs, zs = _drop_collinear(pts[:, 0], pts[:, 2])
    normals = gbuffer.view_normals()
    scale = float(np.max(np.abs(pts)))
    out = []
    for r, c in zip(np.atleast_1d(rows), np.atleast_1d(cols)):
        p = cam.unproject(c + 0.5, r + 0.5, d[r, c])
        origin = _start(p, cam.view_dirs(c + 0.5, r + 0.5), scale)
        dist = polyline_hits(xs, zs, origin, cosine_grid(normals[r, c], n_u, n_phi),
                             camera=cam, v_range=(0.5, h - 0.5))
        out.append(float(np.mean(falloff(dist))))
    return np.array(out)
