"""The fast path's proxy stages in the reference's per-stage form (``line_samples``,
``proxy_bins``, ``proxy_lod``, ``running_sums``, ``sector_average``, ``build_proxy``), so
that the property tests can hold them against :mod:`ssffao.reference.proxy` function by
function, and the reach skip's distances per receiver (``reach_distances``). Only the
tests use them; the fast path itself builds every level of a line in one pass
(:func:`ssffao.fast.proxy.build_packed`) and computes the distances inside its kernels.
"""

import math

import numba
import numpy as np

from ssffao.fast.config import JIT, PARALLEL
from ssffao.fast.constants import camera_constants
from ssffao.fast.memory import address
from ssffao.fast.proxy import (_build, _end_point, _running_sums, build_proxy, line_ray,
                               lod_step, running_sums, sector_sums)
from ssffao.fast.sheet import sample_sheet, sheet_constants, kernel_sheet
from ssffao.fast.slices import t_axis_jit
from ssffao.fast.constants import METHOD_CODES, march_constants, orientation_constants
from ssffao.fast.proxy import n_levels, sweep_grid
from ssffao.fast.receivers import receivers
from ssffao.fast.skips import reach_own, window_reach
from ssffao.fast.slices import receiver_frame
from ssffao.gbuffer import GBuffer, unit_scale
from ssffao.reference.slices import directions
from ssffao.reference.proxy import ProxyLevel, SweepGrid
from ssffao.settings import Settings

__all__ = ["line_samples", "proxy_bins", "proxy_lod", "running_sums", "sector_average",
           "build_proxy", "reach_distances"]

@numba.njit(**PARALLEL)
def _line_samples(sh, cam, alpha, line0, m0, a, b, valid):
    nl, ns = a.shape
    ca, sa = math.cos(alpha), math.sin(alpha)
    thx, thy, tlen = t_axis_jit(cam, alpha)
    for i in numba.prange(nl):
        li = line0 + i + 0.5
        rho0, kappa = line_ray(cam, thx, thy, ca, sa, li)
        for k in range(ns):
            s = m0 + k + 0.5
            d = sample_sheet(sh, s * ca - li * sa, s * sa + li * ca)
            if d < math.inf:
                rho = rho0 + s * tlen
                if cam.persp:
                    a[i, k], b[i, k] = d * rho, d * kappa
                else:
                    a[i, k], b[i, k] = rho, d
                valid[i, k] = True
            else:
                valid[i, k] = False
                a[i, k], b[i, k] = 0.0, 1.0


def line_samples(gbuffer: GBuffer, grid: SweepGrid):
    """Same as :func:`ssffao.reference.proxy.line_samples`."""
    a = np.empty((grid.n_lines, grid.n_steps))
    b = np.empty_like(a)
    valid = np.empty(a.shape, bool)
    cam = camera_constants(gbuffer.camera)
    q = kernel_sheet(gbuffer.depth, cam.persp)
    _line_samples(sheet_constants(q, cam.persp), cam, grid.alpha, grid.line0, grid.m0, a, b,
                  valid)
    return a, b, valid


def proxy_bins(gbuffer: GBuffer, grid: SweepGrid, b0: int, views: int = 1,
               tilt_deg: float = 15.0, m_range=None) -> ProxyLevel:
    """Level 0 of one orientation (the reference's :func:`proxy_bins` of
    :func:`line_samples`)."""
    s = Settings(b0=b0, views=views, view_tilt_deg=tilt_deg, lod=False)
    _, nb, k0, points, valid, support = _build(gbuffer, s, grid, 1, m_range)
    return ProxyLevel(0, b0, int(k0[0]), points, valid, support if views == 2 else None)


def proxy_lod(fine: ProxyLevel, views: int = 1, tilt_deg: float = 15.0) -> ProxyLevel:
    """Same as :func:`ssffao.reference.proxy.proxy_lod`: ``fine`` as the level-0 bins of a
    two-level layout, the coarser level built by the line kernel."""
    nl = fine.points.shape[0]
    k0 = fine.k0 // 2
    nb = (fine.k0 + fine.n_bins - 1) // 2 - k0 + 1
    nf = fine.n_bins
    # the two-level layout of the line kernel: fine bins, then the (empty) coarse ones
    points = np.zeros((nl, nf + nb, 2))
    valid = np.zeros((nl, nf + nb), bool)
    support = np.full((nl, nf + nb, 2), -np.inf)
    points[:, :nf] = fine.points
    valid[:, :nf] = fine.valid
    if fine.support is not None:
        support[:, :nf] = fine.support
    _lod(points, valid, support, nf, nb, fine.k0 - 2 * k0, views, math.radians(tilt_deg))
    return ProxyLevel(fine.level + 1, fine.size * 2, k0,
                      np.ascontiguousarray(points[:, nf:]), np.ascontiguousarray(valid[:, nf:]),
                      np.ascontiguousarray(support[:, nf:]) if views == 2 else None)


@numba.njit(**JIT)
def _lod(points, valid, support, nf, nc, shift, views, tilt):
    """The coarser level ``nf .. nf + nc - 1`` from the fine one ``0 .. nf - 1`` of the
    same arrays, by the line kernel's own step (:func:`ssffao.fast.proxy.lod_step`)."""
    sb, cb = math.sin(tilt), math.cos(tilt)
    for i in range(points.shape[0]):
        lod_step(points, valid, support, i, 0, nf, nf, nc, shift, views)
        if views == 2:
            for kb in range(nf, nf + nc):
                if valid[i, kb]:
                    points[i, kb, 0], points[i, kb, 1] = _end_point(support[i, kb, 0],
                                                                    support[i, kb, 1], sb, cb)
                else:
                    support[i, kb, 0] = 0.0
                    support[i, kb, 1] = 0.0


@numba.njit(**JIT)
def _sector_sums_at(data, nb, nl, line, k, h):
    return sector_sums(data, 0, nb, nl, line, k, h)


def sector_average(level: ProxyLevel, line, bin_, half_width):
    """Same as :func:`ssffao.reference.proxy.sector_average`."""
    nl = level.valid.shape[0]
    nb = level.n_bins
    data = np.empty(((nl + 1) * nb, 4))
    _running_sums(np.ascontiguousarray(level.points), np.ascontiguousarray(level.valid),
                  np.zeros(1, np.int64), np.array([nb], np.int64), np.zeros(1, np.int64), data)
    line = np.asarray(line, np.int64)
    bin_ = np.asarray(bin_, np.int64)
    half_width = np.broadcast_to(np.asarray(half_width, np.int64), line.shape)
    out = np.zeros(line.shape + (2,))
    ok = np.zeros(line.shape, bool)
    addr = address(data, np.float64)
    for i in range(line.size):
        sa, sb, n = _sector_sums_at(addr, nb, nl, int(line.flat[i]), int(bin_.flat[i]),
                                    int(half_width.flat[i]))
        if n > 0:
            out.reshape(-1, 2)[i] = sa / n, sb / n
            ok.flat[i] = True
    return out, ok


def reach_distances(gbuffer: GBuffer, settings: Settings, k: int):
    """The reach skip's distances for orientation ``k``, per receiver and sense, as the
    kernels compute them (:func:`ssffao.fast.combine.ambient_obscurance`'s per-orientation
    set-up), for checking the skip against the reference's slow predicates
    (:mod:`ssffao.reference.skips`).

    Returns ``(gbuffer, reach, rows, cols, t_reach, r_win)`` on the unit-scaled buffer
    (:func:`ssffao.gbuffer.unit_scale`, as the kernels see it): ``reach`` the falloff's
    support there (``inf``: the skip does not apply), receiver pixels ``rows, cols``, and
    per receiver for senses ``+1, -1`` (shape ``(n, 2)``) ``t_reach`` (own line,
    :func:`~ssffao.fast.skips.reach_own`) and ``r_win`` (sector windows,
    :func:`~ssffao.fast.skips.window_reach`), pixels from the receiver."""
    gbuffer, settings = unit_scale(gbuffer, settings)
    rec = receivers(gbuffer)
    f = settings.falloff_fn
    reach = float(f.support) if f.finite_support else math.inf
    cam = camera_constants(gbuffer.camera)
    levels_all = n_levels(gbuffer.shape, settings.b0) if settings.lod else 1
    mc = march_constants(settings, METHOD_CODES["ssffao"], levels_all, reach)
    alpha_k = directions(settings.directions)[k]
    grid = sweep_grid(gbuffer.shape, alpha_k)
    oc = orientation_constants(gbuffer.camera, mc, alpha_k, grid)
    n = len(rec)
    t_reach = np.empty((n, 2))
    r_win = np.empty((n, 2))
    for i in range(n):
        u, v = rec.cols[i] + 0.5, rec.rows[i] + 0.5
        line = int(math.floor(-u * oc.sa_k + v * oc.ca_k)) - oc.line0
        s_p = u * oc.ca_k + v * oc.sa_k
        for j, sense in enumerate((1.0, -1.0)):
            rho0, kappa, fr = receiver_frame(cam, sense * oc.thx, sense * oc.thy, u, v,
                                             float(rec.depth[i]), *map(float, rec.normal[i]))
            t_reach[i, j] = reach_own(fr, rho0, kappa, oc.tlen, cam.persp, reach)
            r_win[i, j] = window_reach(fr, rho0, kappa, cam.persp, reach, oc,
                                       mc.hw_scale, mc.b0, s_p, sense, line)
    return gbuffer, reach, rec.rows, rec.cols, t_reach, r_win
