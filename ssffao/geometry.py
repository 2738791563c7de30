"""The screen-space geometry model, defined once.

Seen from the camera, the depth buffer is a height field. ssffao gives it one precise
meaning, used by the estimators *and* the ray-traced reference so that the two agree:

* **The sheet.** The view-space points of the pixel centres are joined into triangles,
  two per quad of neighbouring centres, split along the main diagonal
  ``(r, c) - (r + 1, c + 1)``. Each triangle is planar in view space, so under perspective
  ``1/d`` (orthographic: ``d``) is linear across it in screen space:
  :func:`sample_sheet` evaluates exactly that.
* **Sky.** A triangle with a sky vertex is not part of the sheet; the screen region it
  covers is empty at every depth (sky never occludes).
* **Solid behind.** Everything behind the sheet (farther from the camera along view
  rays) is solid. Where the sheet ends at sky, the solid is closed by *skirts*: walls
  extruded from the sheet's sky-bordering edges away from the camera along view rays
  (invisible from the camera, they stop rays slipping behind silhouettes).
* **Off-buffer** space is empty.

The transposition of a square buffer maps this triangulation onto itself (the main
diagonal is symmetric), so transposing the depth transposes the geometry exactly.
"""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .constants import HULL_TOL

__all__ = ["sample_sheet", "sheet_param", "sheet_mesh", "on_hull", "HULL_TOL"]


def on_hull(u, v, shape) -> np.ndarray:
    """``(u, v)`` lies in the hull of pixel centres ``[1/2, W - 1/2] x [1/2, H - 1/2]`` of
    a buffer of ``shape = (H, W)``, with the slack :data:`HULL_TOL`."""
    h, w = shape
    lo = 0.5 - HULL_TOL
    return (u >= lo) & (u <= w - lo) & (v >= lo) & (v <= h - lo)


def sheet_param(depth, camera: Camera) -> np.ndarray:
    """The quantity that is linear across each sheet triangle in screen space:
    ``1/d`` under perspective (sky -> 0), ``d`` for orthographic (sky -> inf)."""
    depth = np.asarray(depth, np.float64)
    if camera.is_perspective:
        return 1.0 / depth
    return depth.copy()


def sample_sheet(depth, camera: Camera, u, v):
    """Linear depth of the sheet at screen points ``(u, v)``.

    ``x = u - 1/2``, ``y = v - 1/2`` are coordinates in the grid of pixel centres;
    ``(c0, r0) = floor(x, y)``, ``(fx, fy)`` the fractions. The quad's lower triangle
    (``fx >= fy``) has vertices ``(r0, c0), (r0, c0+1), (r0+1, c0+1)``, the upper one
    ``(r0, c0), (r0+1, c0), (r0+1, c0+1)``; with ``q = 1/d`` (perspective) or ``d``
    (orthographic):

        lower:  q = q00 + fx (q01 - q00) + fy (q11 - q01)
        upper:  q = q00 + fy (q10 - q00) + fx (q11 - q10)

    A point on a triangle edge (within :data:`HULL_TOL` of a pixel-centre column
    ``x = c``, row ``y = r`` or main diagonal ``x - y = m``) depends only on the edge's two
    vertices, which blend to the same value from either triangle; it is on the sheet when
    both are finite (a boundary edge belongs to the sheet), and a point on a pixel centre
    when that pixel is. So which triangle a rounding error puts an edge point into cannot
    matter (a march along ``alpha = 3 pi / 2`` has ``x = c - 1.8e-16 t``), and the sheet
    is the same for a buffer and its transpose.

    Returns ``inf`` where the (edge's or triangle's) vertices include sky and where
    ``(u, v)`` lies outside the hull of pixel centres ``[1/2, W - 1/2] x [1/2, H - 1/2]``.
    """
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    q = sheet_param(depth, camera)
    u, v = np.broadcast_arrays(np.asarray(u, np.float64), np.asarray(v, np.float64))
    x = u - 0.5
    y = v - 0.5
    tol = HULL_TOL
    inside = on_hull(u, v, (h, w))
    on_col = np.abs(x - np.round(x)) <= tol         # on a pixel-centre column
    on_row = np.abs(y - np.round(y)) <= tol         # ... row
    on_dia = np.abs((x - y) - np.round(x - y)) <= tol   # ... main diagonal
    x = np.where(on_col, np.round(x), x)            # snap: the same cell for either side
    y = np.where(on_row, np.round(y), y)
    c0 = np.clip(np.floor(x).astype(np.int64), 0, w - 2)
    r0 = np.clip(np.floor(y).astype(np.int64), 0, h - 2)
    fx = x - c0
    fy = y - r0
    d00, d01 = depth[r0, c0], depth[r0, c0 + 1]
    d10, d11 = depth[r0 + 1, c0], depth[r0 + 1, c0 + 1]
    q00, q01 = q[r0, c0], q[r0, c0 + 1]
    q10, q11 = q[r0 + 1, c0], q[r0 + 1, c0 + 1]
    lower = fx >= fy
    with np.errstate(invalid="ignore"):
        q_lower = q00 + fx * (q01 - q00) + fy * (q11 - q01)
        q_upper = q00 + fy * (q10 - q00) + fx * (q11 - q10)
    sky = np.isinf(d00) | np.isinf(d11) | np.where(lower, np.isinf(d01), np.isinf(d10))
    # edges and vertices: only their own vertices count
    right, below = fx > 0.5, fy > 0.5               # the cell side an edge point is on
    col_a = np.where(right, q01, q00)               # column edge: top and bottom vertex
    col_b = np.where(right, q11, q10)
    row_a = np.where(below, q10, q00)               # row edge: left and right vertex
    row_b = np.where(below, q11, q01)
    vertex = np.where(below, col_b, col_a)
    with np.errstate(invalid="ignore"):
        q_col = (1 - fy) * col_a + fy * col_b
        q_row = (1 - fx) * row_a + fx * row_b
        q_dia = (1 - fy) * q00 + fy * q11
    bad = (lambda q: ~(q > 0) | np.isinf(q))        # sky: 1/d = 0, or d = inf
    qs = np.where(lower, q_lower, q_upper)
    for on, q_edge, sky_edge in ((on_dia & ~on_col & ~on_row, q_dia, bad(q00) | bad(q11)),
                                 (on_row & ~on_col, q_row, bad(row_a) | bad(row_b)),
                                 (on_col & ~on_row, q_col, bad(col_a) | bad(col_b)),
                                 (on_col & on_row, vertex, bad(vertex))):
        qs = np.where(on, q_edge, qs)
        sky = np.where(on, sky_edge, sky)
    with np.errstate(divide="ignore"):
        d = 1.0 / qs if camera.is_perspective else qs
    return np.where(inside & ~sky, d, np.inf)


def _kept_triangles(depth):
    """Masks of kept lower / upper triangles per quad, ``(H-1, W-1)`` each."""
    f = np.isfinite(depth)
    lower = f[:-1, :-1] & f[:-1, 1:] & f[1:, 1:]
    upper = f[:-1, :-1] & f[1:, :-1] & f[1:, 1:]
    return lower, upper


def sheet_mesh(depth, camera: Camera, *, skirt_depth_factor: float = 16.0):
    """The sheet and its skirts as a triangle mesh in view space.

    Parameters
    ----------
    depth : ndarray of shape (H, W)
    camera : Camera
    skirt_depth_factor : float
        Skirts reach ``skirt_depth_factor`` times the largest finite depth.

    Returns
    -------
    vertices : ndarray of shape (V, 3), float64
    faces : ndarray of shape (F, 3), int64
        Sheet triangles first (lower, then upper, quads in raster order), then skirts.
    n_sheet : int
        Number of sheet triangles.
    """
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    pos = camera.positions(depth).reshape(-1, 3)
    pos[~np.isfinite(depth).reshape(-1)] = 0.0  # unreferenced; keep the vertex array finite
    idx = np.arange(h * w).reshape(h, w)
    lower, upper = _kept_triangles(depth)
    i00, i01 = idx[:-1, :-1], idx[:-1, 1:]
    i10, i11 = idx[1:, :-1], idx[1:, 1:]
    faces = [np.stack([i00[lower], i01[lower], i11[lower]], 1),
             np.stack([i00[upper], i11[upper], i10[upper]], 1)]
    n_sheet = len(faces[0]) + len(faces[1])

    # Sheet edges bordering a dropped (sky) triangle, as vertex index pairs.
    edges = []
    # horizontal edge (r, c)-(r, c+1), 1 <= r <= H-2: above = upper[r-1, c], below = lower[r, c]
    m = upper[:-1, :] ^ lower[1:, :]
    rr, cc = np.nonzero(m)
    edges.append(np.stack([idx[rr + 1, cc], idx[rr + 1, cc + 1]], 1))
    # vertical edge (r, c)-(r+1, c), 1 <= c <= W-2: left = lower[r, c-1], right = upper[r, c]
    m = lower[:, :-1] ^ upper[:, 1:]
    rr, cc = np.nonzero(m)
    edges.append(np.stack([idx[rr, cc + 1], idx[rr + 1, cc + 1]], 1))
    # diagonal edge (r, c)-(r+1, c+1): lower[r, c] vs upper[r, c]
    m = lower ^ upper
    rr, cc = np.nonzero(m)
    edges.append(np.stack([idx[rr, cc], idx[rr + 1, cc + 1]], 1))
    edges = np.concatenate(edges) if edges else np.zeros((0, 2), np.int64)

    verts = [pos]
    if len(edges):
        finite = depth[np.isfinite(depth)]
        far = skirt_depth_factor * float(finite.max())
        ends = np.unique(edges)
        p = pos[ends]
        d = -p[:, 2]
        if camera.is_perspective:
            ext = p * (far / d)[:, None]
        else:
            ext = p.copy()
            ext[:, 2] = -far
        remap = np.full(h * w, -1, np.int64)
        remap[ends] = h * w + np.arange(len(ends))
        verts.append(ext)
        a, b = edges[:, 0], edges[:, 1]
        ea, eb = remap[a], remap[b]
        faces.append(np.stack([a, b, eb], 1))
        faces.append(np.stack([a, eb, ea], 1))
    vertices = np.concatenate(verts)
    return vertices, np.concatenate(faces).astype(np.int64), n_sheet
