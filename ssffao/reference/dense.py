"""The dense horizon estimator: every pixel along each direction, no proxy.

From receiver ``P`` at screen point ``X_P`` the march samples the sheet
(:func:`ssffao.geometry.sample_sheet`) at ``X_P + t e_j`` for the distances ``t`` of
:func:`march_samples`, carries each sample into the slice plane
(:func:`~ssffao.reference.slices.plane_coords`; the points of ``P``'s own screen line lie
in ``P``'s slice plane exactly) and updates the horizon
(:func:`~ssffao.reference.slices.horizon_update`). It stops at the buffer's edge, or at a
per-receiver distance ``limit`` (the near field uses that).

Within ``near_radius`` the samples are exactly the points where ``P``'s screen line crosses
the sheet's triangle edges (the pixel-centre columns ``u in Z + 1/2``, rows
``v in Z + 1/2`` and diagonals ``u - v in Z``). Since ``P`` is a pixel centre, these
distances are the same for every receiver: ``k / |cos a|``, ``k / |sin a|`` and
``k / |cos a - sin a|``, and so is each sample's place in the grid
(:func:`march_stencil`): a sample on an edge blends the edge's two vertices. The sheet is straight between consecutive crossings, so there the
march traces the slice's polyline exactly: the horizon is exact and so is the segment
distance of the falloff. Beyond ``near_radius`` it steps uniformly by ``near_step``.

The result, ``A = (1/pi) sum_j W_j I_j``, differs from the ray-traced reference on the same
sheet only by the azimuthal discretisation (N slices) and, beyond ``near_radius``, the
uniform sampling.
"""

from __future__ import annotations

import numpy as np

from ..constants import CROSSING_RATE_MIN, HULL_TOL, LATTICE_MERGE
from ..geometry import on_hull, sample_sheet, sheet_param
from ..gbuffer import GBuffer
from ..settings import Settings
from .receivers import Receivers
from .slices import HorizonState, horizon_update, plane_coords, receiver_frame

__all__ = ["march_samples", "march_stencil", "sample_at_offsets", "dense_march",
           "start_state"]


EDGE_GENERIC, EDGE_COLUMN, EDGE_ROW, EDGE_DIAGONAL = -1, 0, 1, 2


def march_samples(alpha: float, limit: float, settings: Settings):
    """Sample distances (pixels, increasing) of the dense march along ``alpha`` up to
    ``limit``, and on which kind of sheet edge each lies: every triangle-edge crossing
    within ``near_radius`` (when ``settings.near_exact``) -- a pixel-centre column
    (``EDGE_COLUMN``), row (``EDGE_ROW``) or main diagonal (``EDGE_DIAGONAL``) -- then
    multiples of ``near_step`` (``EDGE_GENERIC``)."""
    step = settings.near_step
    exact = settings.near_radius if settings.near_exact else 0.0
    exact = min(exact, limit)
    c, s = np.cos(alpha), np.sin(alpha)
    ts, kinds = [np.zeros(0)], [np.zeros(0, np.int64)]
    for kind, rate in ((EDGE_COLUMN, abs(c)), (EDGE_ROW, abs(s)), (EDGE_DIAGONAL, abs(c - s))):
        if rate > CROSSING_RATE_MIN:
            t = np.arange(1, int(np.floor(exact * rate)) + 1) / rate
            ts.append(t)
            kinds.append(np.full(len(t), kind))
    t = np.concatenate(ts)
    kind = np.concatenate(kinds)
    order = np.argsort(t, kind="stable")
    t, kind = t[order], kind[order]
    if len(t):
        keep = np.concatenate([[True], np.diff(t) > LATTICE_MERGE])   # a lattice point: keep one
        t, kind = t[keep], kind[keep]
    if np.isfinite(limit):
        k = np.arange(int(np.floor(exact / step)) + 1, int(np.ceil(limit / step)) + 1)
        t = np.concatenate([t, k * step])
        kind = np.concatenate([kind, np.full(len(k), EDGE_GENERIC)])
    sel = t < limit
    return t[sel], kind[sel]


def march_stencil(alpha: float, dists, kinds):
    """Where each march sample reads the sheet, relative to the receiver's pixel:
    ``(dr, dc, wgt)`` of shape ``(n, 3)``, vertex offsets (rows, columns) and weights.

    A receiver sits on a pixel centre, so the ``k``-th sample has the same offset within
    the grid of pixel centres for every receiver of a direction. A sample on a triangle
    edge (by its kind, or within :data:`~ssffao.geometry.HULL_TOL` of one) blends the
    edge's two vertices (the third entry repeats the first with weight 0) and is valid
    when both are: the sheet's boundary edges belong to the sheet, and the choice between
    the two triangles sharing the edge cannot depend on rounding. A sample on a pixel
    centre reads that vertex alone. Other
    samples use their triangle (lower ``fx >= fy``: ``(r0, c0), (r0, c0+1), (r0+1, c0+1)``
    with weights ``1-fx, fx-fy, fy``; upper: ``(r0, c0), (r0+1, c0), (r0+1, c0+1)`` with
    ``1-fy, fy-fx, fx``), as :func:`ssffao.geometry.sample_sheet` does."""
    dists = np.asarray(dists, float)
    kinds = np.asarray(kinds)
    x = dists * np.cos(alpha)
    y = dists * np.sin(alpha)
    c0, r0 = np.floor(x), np.floor(y)
    fx, fy = x - c0, y - r0
    n = len(dists)
    dr = np.empty((n, 3), np.int64)
    dc = np.empty((n, 3), np.int64)
    wgt = np.empty((n, 3))
    lower = fx >= fy
    dr[:, 0], dc[:, 0] = r0, c0
    dr[:, 1] = np.where(lower, r0, r0 + 1)
    dc[:, 1] = np.where(lower, c0 + 1, c0)
    dr[:, 2], dc[:, 2] = r0 + 1, c0 + 1
    wgt[:, 0] = np.where(lower, 1 - fx, 1 - fy)
    wgt[:, 1] = np.where(lower, fx - fy, fy - fx)
    wgt[:, 2] = np.where(lower, fy, fx)
    # samples on edges (by kind, or within HULL_TOL of one): the edge's two end points;
    # on a pixel centre (a lattice point): that vertex alone
    col_x, row_y, diag_m = np.round(x), np.round(y), np.round(x - y)
    on_col = (kinds == EDGE_COLUMN) | (np.abs(x - col_x) <= HULL_TOL)
    on_row = (kinds == EDGE_ROW) | (np.abs(y - row_y) <= HULL_TOL)
    on_dia = (kinds == EDGE_DIAGONAL) | (np.abs(x - y - diag_m) <= HULL_TOL)
    vertex = on_col & on_row
    col = on_col & ~vertex              # x is an integer: edge (r0, col_x) - (r0 + 1, col_x)
    row = on_row & ~vertex              # y is an integer: edge (row_y, c0) - (row_y, c0 + 1)
    dia = on_dia & ~on_col & ~on_row    # x - y is an integer: edge (r0, c0) - (r0+1, c0+1)
    diag_row = np.floor(y)
    diag_frac = y - diag_row
    zero = np.zeros_like(fx)
    for sel, (row_a, col_a, row_b, col_b, frac) in (
            (col, (r0, col_x, r0 + 1, col_x, fy)),
            (row, (row_y, c0, row_y, c0 + 1, fx)),
            (dia, (diag_row, diag_row + diag_m, diag_row + 1, diag_row + diag_m + 1, diag_frac)),
            (vertex, (row_y, col_x, row_y, col_x, zero))):
        dr[sel, 0], dc[sel, 0] = row_a[sel], col_a[sel]
        dr[sel, 1], dc[sel, 1] = row_b[sel], col_b[sel]
        dr[sel, 2], dc[sel, 2] = row_a[sel], col_a[sel]
        wgt[sel, 0], wgt[sel, 1], wgt[sel, 2] = 1 - frac[sel], frac[sel], 0.0
    return dr, dc, wgt


def sample_at_offsets(q, rows, cols, dr, dc, wgt):
    """Sheet values ``q`` (``1/d`` or ``d``; ``<= 0`` for sky) blended at the stencil of
    one sample from receivers ``(rows, cols)``; ``nan`` where a vertex is sky, ``None``
    entries (mask) where the stencil leaves the buffer."""
    h, w = q.shape
    r = rows[:, None] + dr[None, :]
    c = cols[:, None] + dc[None, :]
    inside = np.all((r >= 0) & (r < h) & (c >= 0) & (c < w), axis=1)
    rc, cc = np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)
    vals = q[rc, cc]
    valid = np.all(vals > 0, axis=1)
    return np.sum(vals * wgt[None, :], axis=1), valid, inside


def start_state(gbuffer: GBuffer, rec: Receivers, alpha: float, *,
                from_receiver: bool = True) -> HorizonState:
    """The horizon state of every receiver for half-direction ``alpha``: horizon at the
    tangent plane, nothing integrated, the receiver itself as the previous sample (or no
    previous sample, ``from_receiver=False``, for the far field alone)."""
    return HorizonState(*receiver_frame(gbuffer.camera, alpha, rec.u, rec.v, rec.depth,
                                        rec.normal), from_receiver=from_receiver)


def dense_march(gbuffer: GBuffer, rec: Receivers, alpha: float, state: HorizonState,
                settings: Settings, *, limit=np.inf) -> HorizonState:
    """March along ``alpha`` from every receiver, updating ``state`` in place.

    Samples at the :func:`march_samples` ``t`` while ``t < limit`` (array or scalar,
    pixels) and the sample lies on the buffer's sheet.
    """
    h, w = gbuffer.shape
    e = np.array([np.cos(alpha), np.sin(alpha)])
    limit = np.broadcast_to(np.asarray(limit, float), rec.u.shape)
    falloff = settings.falloff_fn
    longest = float(np.hypot(h, w)) + 1
    far = min(float(limit.max()) if limit.size else 0.0, longest)
    dists, kinds = march_samples(alpha, far, settings)
    dr, dc, wgt = march_stencil(alpha, dists, kinds)
    persp = gbuffer.camera.is_perspective
    q = sheet_param(gbuffer.depth, gbuffer.camera)
    q = np.where(np.isfinite(gbuffer.depth), q, -1.0)       # sky: q <= 0
    for i, dist in enumerate(dists):
        u_sample = rec.u + dist * e[0]
        v_sample = rec.v + dist * e[1]
        on = on_hull(u_sample, v_sample, (h, w))
        active = on & (dist < limit)
        if not active.any():
            if dist > settings.near_radius:
                return state
            continue
        qs, valid, inside = sample_at_offsets(q, rec.rows, rec.cols, dr[i], dc[i], wgt[i])
        with np.errstate(divide="ignore"):
            d = np.where(valid, 1.0 / qs if persp else qs, np.inf)
        # a stencil reaching outside the buffer (its last row or column): general sampler
        d = np.where(inside, d, sample_sheet(gbuffer.depth, gbuffer.camera, u_sample, v_sample))
        valid = np.isfinite(d)
        a, b = plane_coords(gbuffer.camera, alpha, u_sample, v_sample, np.where(valid, d, 1.0))
        horizon_update(state, np.stack([a, b], axis=-1), valid, falloff,
                       camera_perspective=gbuffer.camera.is_perspective,
                       nodes=settings.quadrature, closed_form=settings.closed_form,
                       mode=settings.falloff_distance, active=active)
    return state
