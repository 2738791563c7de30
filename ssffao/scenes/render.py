"""G-buffer renderer: linear depth and view-space normals of a mesh, guard band included,
traced with Embree (embreex).

One primary ray per pixel centre. Depth is the linear depth ``d = -z_view`` of the first
hit (``inf`` where the ray misses: sky); the normal is the hit triangle's geometric normal
in view space, turned to face the camera (meshes are treated as double-sided).
"""

from __future__ import annotations


import numpy as np

from .. import validation as V
from ..camera import OrthographicCamera, PerspectiveCamera, look_at
from ..gbuffer import GBuffer

__all__ = ["mesh_arrays", "mesh_to_view", "render_gbuffer", "render_camera", "render_scene",
           "guard_from_fraction", "MAX_PIXELS"]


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
    fraction = V.real(fraction, "guard fraction", lo=0.0, hi=1.0)
    return int(round(width * fraction)), int(round(height * fraction))


def render_scene(scene, *, size=(320, 180), guard=0.1, progress=None) -> GBuffer:
    """Render a :class:`~ssffao.scenes.spec.SceneSpec` from its own camera."""
    return render_gbuffer(scene.mesh, scene.eye, scene.target, vfov_deg=scene.vfov_deg,
                          size=size, guard=guard, up=scene.up, radius=scene.radius,
                          progress=progress)


# the largest buffer rendered (16384 x 16384): beyond it the G-buffer alone needs tens of
# GB, and a typo in --size should be an error, not an out-of-memory crash
MAX_PIXELS = 1 << 28
# rays traced per Embree call: small enough for a responsive progress bar and bounded
# memory, large enough that the per-call overhead does not matter
_RAYS_PER_CALL = 1 << 16


def render_gbuffer(mesh, eye, target, *, vfov_deg: float = 60.0, size=(320, 180),
                   guard=0.1, up=(0.0, 1.0, 0.0), orthographic_height: float | None = None,
                   radius: float | None = None, return_view: bool = False, progress=None):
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
    progress : callable, optional
        ``progress(done, total)`` in rows, as rays are traced.

    Returns
    -------
    GBuffer (and the 4x4 view matrix with ``return_view``)
    """
    width, height = (int(s) for s in size)
    if width < 2 or height < 2:
        raise ValueError(f"image size must be at least 2 x 2, got {size}")
    if isinstance(guard, (tuple, list)):
        if len(guard) != 2:
            raise ValueError(f"guard band must be (gx, gy), got {guard}")
        gx, gy = (V.integer(g, f"guard band {n}", lo=0) for g, n in zip(guard, ("gx", "gy")))
    else:
        gx, gy = guard_from_fraction(width, height, guard)
    view = look_at(eye, target, up)
    if orthographic_height is None:
        camera = PerspectiveCamera.from_fov(vfov_deg, width, height, gx=gx, gy=gy)
    else:
        camera = OrthographicCamera.from_extent(orthographic_height, width, height, gx=gx, gy=gy)
    gb = render_camera(mesh, view, camera, (width + 2 * gx, height + 2 * gy), gx=gx, gy=gy,
                       radius=radius, progress=progress)
    return (gb, view) if return_view else gb


def render_camera(mesh, view_matrix, camera, size, *, gx: int = 0, gy: int = 0,
                  radius: float | None = None, progress=None) -> GBuffer:
    """Render ``mesh`` through any camera: ``view_matrix`` (world to view, 4x4) and
    ``camera`` (intrinsics of the whole ``size = (W, H)`` buffer, guard band ``gx``,
    ``gy`` included). ``progress(done, total)`` counts rows."""
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    w_total, h_total = (int(s) for s in size)
    if w_total * h_total > MAX_PIXELS:
        raise ValueError(f"a {w_total} x {h_total} buffer is too large to render "
                         f"({w_total * h_total:,} pixels; at most {MAX_PIXELS:,})")
    view = np.asarray(view_matrix, float)
    verts, faces = mesh_to_view(mesh, view)
    try:
        depth = np.full((h_total, w_total), np.inf)
        n = np.zeros((h_total, w_total, 3))
    except MemoryError:
        raise ValueError(f"not enough memory for a {w_total} x {h_total} G-buffer") from None
    z0 = float(verts[:, 2].max()) + 1.0  # orthographic rays start in front of everything
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, verts.astype(np.float32), faces.astype(np.int32))
    rows_per_call = max(1, _RAYS_PER_CALL // w_total)
    for r0 in range(0, h_total, rows_per_call):
        r1 = min(h_total, r0 + rows_per_call)
        _trace_rows(scene, camera, verts, faces, w_total, r0, r1, z0, depth, n)
        if progress is not None:
            progress(r1, h_total)
    return GBuffer(depth, camera, gx, gy, n, view, radius)


def _trace_rows(scene, camera, verts, faces, width, r0, r1, z0, depth, normals):
    """Trace one primary ray per pixel centre of rows ``r0 .. r1``; fill ``depth`` (linear,
    inf for a miss) and ``normals`` (the hit triangle's, facing the camera)."""
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(r0, r1) + 0.5)
    rx, ry = camera.ray_xy(u, v)
    if camera.is_perspective:
        dirs = np.stack([rx, ry, -np.ones_like(rx)], axis=-1)
        norm = np.linalg.norm(dirs, axis=-1)
        dirs = dirs / norm[..., None]
        # start the rays at the origin: everything in front of the camera is visible
        origins = np.zeros_like(dirs)
    else:
        origins = np.stack([rx, ry, np.full_like(rx, z0)], axis=-1)
        dirs = np.zeros_like(origins)
        dirs[..., 2] = -1.0
    res = scene.run(origins.reshape(-1, 3).astype(np.float32),
                    dirs.reshape(-1, 3).astype(np.float32), output=1)
    shape = u.shape
    prim = res["primID"].reshape(shape)
    tfar = res["tfar"].astype(np.float64).reshape(shape)
    hit = prim >= 0
    if camera.is_perspective:
        d = np.where(hit, tfar / norm, np.inf)
    else:
        d = np.where(hit, tfar - z0, np.inf)
        if np.any(hit & ~(d > 0)):
            raise ValueError("orthographic camera: geometry lies behind the camera plane")
    tri = verts[faces[np.maximum(prim, 0)]]
    nn = np.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :])
    length = np.linalg.norm(nn, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        nn = nn / length
    view_dirs = camera.view_dirs(u, v)
    flip = np.sum(nn * view_dirs, axis=-1) < 0
    nn[flip] *= -1
    bad = hit & ~(length[..., 0] > 0)
    nn[bad] = view_dirs[bad]
    nn[~hit] = 0.0
    depth[r0:r1] = d
    normals[r0:r1] = nn
