"""G-buffer renderer: linear depth and view-space normals of a mesh, guard band included,
traced with Embree (embreex).

One primary ray per pixel centre. Depth is the linear depth ``d = -z_view`` of the first
hit (``inf`` where the ray misses: sky); the normal is the hit triangle's geometric normal
in view space, turned to face the camera (meshes are treated as double-sided).
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import OrthographicCamera, PerspectiveCamera, look_at
from ..gbuffer import GBuffer

__all__ = ["mesh_arrays", "mesh_to_view", "render_gbuffer", "render_scene", "guard_from_fraction"]


def mesh_arrays(mesh):
    """``(vertices (V, 3) float64, faces (F, 3) int64)`` of a trimesh or a pair."""
    if isinstance(mesh, tuple) and len(mesh) == 2:
        v, f = mesh
    else:
        v, f = getattr(mesh, "vertices", None), getattr(mesh, "faces", None)
        if v is None or f is None:
            raise TypeError(f"expected a trimesh.Trimesh or (vertices, faces), got "
                            f"{type(mesh).__name__}")
    v = np.asarray(v, np.float64)
    f = np.asarray(f, np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"mesh must have vertices (V, 3) and triangle faces (F, 3), got "
                         f"{v.shape} and {f.shape}")
    if len(f) == 0:
        raise ValueError("mesh has no triangles")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError("mesh faces index vertices out of range")
    if not np.all(np.isfinite(v)):
        raise ValueError("mesh has non-finite vertices")
    return v, f


def mesh_to_view(mesh, view_matrix):
    """The mesh's vertices transformed by a world-to-view 4x4 matrix: ``(V, F)``."""
    v, f = mesh_arrays(mesh)
    m = np.asarray(view_matrix, float)
    return v @ m[:3, :3].T + m[:3, 3], f


def guard_from_fraction(width: int, height: int, fraction: float):
    """Guard band ``(gx, gy)`` of ``fraction`` of the inner size per side (rounded)."""
    if not (0 <= fraction <= 1):
        raise ValueError(f"guard fraction must be in [0, 1], got {fraction}")
    return int(round(width * fraction)), int(round(height * fraction))


def render_scene(scene, *, size=(320, 180), guard=0.1) -> GBuffer:
    """Render a :class:`~ssffao.scenes.spec.SceneSpec` from its own camera."""
    return render_gbuffer(scene.mesh, scene.eye, scene.target, vfov_deg=scene.vfov_deg,
                          size=size, guard=guard, up=scene.up, radius=scene.radius)


def render_gbuffer(mesh, eye, target, *, vfov_deg: float = 60.0, size=(320, 180),
                   guard=0.1, up=(0.0, 1.0, 0.0), orthographic_height: float | None = None,
                   radius: float | None = None, return_view: bool = False):
    """Render a G-buffer of ``mesh`` seen from ``eye`` toward ``target``.

    Parameters
    ----------
    mesh : trimesh.Trimesh or (vertices, faces)
        World-space geometry.
    eye, target, up : 3 floats
    vfov_deg : float
        Vertical field of view of the *inner* image (perspective).
    size : (int, int)
        Inner image ``(width, height)``.
    guard : float or (int, int)
        Guard band: a fraction of the inner size per side, or ``(gx, gy)`` pixels.
    orthographic_height : float, optional
        Render orthographically, the inner image spanning this many units vertically.
    radius : float, optional
        Suggested AO radius stored with the G-buffer.
    return_view : bool
        Also return the world-to-view matrix (it is stored in the G-buffer too).

    Returns
    -------
    GBuffer (and the 4x4 view matrix with ``return_view``)
    """
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    width, height = (int(s) for s in size)
    if width < 2 or height < 2:
        raise ValueError(f"image size must be at least 2 x 2, got {size}")
    if isinstance(guard, (tuple, list)):
        gx, gy = (int(g) for g in guard)
        if gx < 0 or gy < 0:
            raise ValueError(f"guard band must be >= 0, got {guard}")
    else:
        gx, gy = guard_from_fraction(width, height, float(guard))
    view = look_at(eye, target, up)
    verts, faces = mesh_to_view(mesh, view)
    w_total, h_total = width + 2 * gx, height + 2 * gy
    if orthographic_height is None:
        camera = PerspectiveCamera.from_fov(vfov_deg, width, height, gx=gx, gy=gy)
    else:
        camera = OrthographicCamera.from_extent(orthographic_height, width, height, gx=gx, gy=gy)
    u, v = camera.pixel_grid(h_total, w_total)
    rx, ry = camera.ray_xy(u, v)
    if camera.is_perspective:
        dirs = np.stack([rx, ry, -np.ones_like(rx)], axis=-1)
        norm = np.linalg.norm(dirs, axis=-1)
        dirs = dirs / norm[..., None]
        # start the rays at the origin: everything in front of the camera is visible
        origins = np.zeros_like(dirs)
    else:
        z0 = float(verts[:, 2].max()) + 1.0
        origins = np.stack([rx, ry, np.full_like(rx, z0)], axis=-1)
        dirs = np.zeros_like(origins)
        dirs[..., 2] = -1.0
        norm = None
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, verts.astype(np.float32), faces.astype(np.int32))
    res = scene.run(origins.reshape(-1, 3).astype(np.float32),
                    dirs.reshape(-1, 3).astype(np.float32), output=1)
    prim = res["primID"].reshape(h_total, w_total)
    tfar = res["tfar"].astype(np.float64).reshape(h_total, w_total)
    hit = prim >= 0
    if camera.is_perspective:
        depth = np.where(hit, tfar / norm, np.inf)
    else:
        depth = np.where(hit, tfar - z0, np.inf)
        if np.any(hit & ~(depth > 0)):
            raise ValueError("orthographic camera: geometry lies behind the camera plane")
    tri = verts[faces[np.maximum(prim, 0)]]
    n = np.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :])
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / length
    view_dirs = camera.view_dirs(u, v)
    flip = np.sum(n * view_dirs, axis=-1) < 0
    n[flip] *= -1
    bad = hit & ~(length[..., 0] > 0)
    n[bad] = view_dirs[bad]
    n[~hit] = 0.0
    gb = GBuffer(depth, camera, gx, gy, n, view, radius)
    return (gb, view) if return_view else gb
