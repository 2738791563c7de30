"""Stage 6 in Numba: near + far field per half-direction, weighted over the circle.

Mirrors :func:`ssffao.reference.combine.ambient_obscurance`. The work decomposition is a
GPU's: per orientation the proxy is built (one ``prange`` iteration per sweep line, then
per bin column), then every receiver-direction is one iteration of the sampling kernel
(receivers in blocks of 256 per ``prange`` step, so the scratch state is allocated once per
block).

Skips (SPEC 7), each switchable in :class:`~ssffao.settings.Settings`:

* ``skip_sky``: sky pixels are never receivers (they have no position; the reference
  does the same, and they are counted), and with the switch on, the proxy samples only the
  steps of each sweep line that can touch non-sky pixels;
* ``skip_unreachable``: with a finite-support falloff, the far field of a receiver stops
  at the first bin whose near-edge view ray lies farther than the support from it (no
  occluder on or beyond that ray can be within reach); proxy LOD levels that no such
  sample can use, and sweep-line steps farther than any receiver's reach (rounded out to
  whole coarsest bins), are not built.

The run's ``stats`` count receivers, sky pixels, near and far samples, horizon raises, far
fields stopped by reach or by convergence, LOD levels and proxy steps built and skipped,
and the wall time of each stage (``seconds``: setup, proxy generation incl. receiver
ordering, sampling kernels, slice weights and output).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from .config import PARALLEL
from ..gbuffer import GBuffer
from ..reference.dense import march_samples
from ..reference.slices import directions, orientation_of
from ..settings import METHODS, Settings
from .farfield import far_march
from .mipmap import depth_pyramid, pack_pyramid, point_far_march
from .nearfield import march, march_stencil
from .proxy import bound_table, build_proxy, n_levels, pack_proxy, sweep_grid
from .receivers import packed, receivers
from .schedule import near_end_int
from .sheet import sheet_param
from .slices import (ST_INT, ST_SIZE, camera_args, quadrature_levels, init_state, ray_xy,
                     rho_kappa, slice_weights, t_hat)

__all__ = ["ObscuranceResult", "ambient_obscurance"]

_BLOCK = 256
M_SSFFAO, M_MIPMAP, M_SPARSE, M_DENSE = range(4)
_STAT_NAMES = ("near_samples", "far_samples", "raises", "stopped_by_reach",
               "stopped_converged")


@dataclass
class ObscuranceResult:
    """Inner-image ``obscurance``, ``far`` part, ``sky`` mask, and ``stats``."""

    obscurance: np.ndarray
    far: np.ndarray
    sky: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def visibility(self):
        return 1.0 - self.obscurance


@numba.njit(**PARALLEL)
def _direction_kernel(method, q, persp, fx, fy, sx, sy, cx, cy, alpha_j, alpha_k, sigma,
                      line0, n_lines, rows, cols, us, vs, ds, nrm, near_t, sdr, sdc, swt,
                      near_radius, b0, far_only,
                      n_lev, ratio, sector_scale, n_dirs, sums, counts, off, nbs, k0s,
                      p_values, p_valid, p_off, p_h, p_w, endpoint, code, radius, table,
                      support, levels, reach, btab, top_size, top_k0, m_start, m_end, converge,
                      q0_line, order,
                      out_total, out_far, stats):
    n = us.shape[0]
    nblk = (n + _BLOCK - 1) // _BLOCK
    thx, thy, tlen = t_hat(persp, fx, fy, sx, sy, alpha_j)
    ca_j, sa_j = math.cos(alpha_j), math.sin(alpha_j)
    ca_k, sa_k = math.cos(alpha_k), math.sin(alpha_k)
    for blk in numba.prange(nblk):
        st = np.empty(ST_SIZE)
        for o in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            i = order[o]
            u0, v0 = us[i], vs[i]
            init_state(st, persp, fx, fy, sx, sy, cx, cy, alpha_j, u0, v0, ds[i], nrm[i, 0],
                       nrm[i, 1], nrm[i, 2], method == M_DENSE or not far_only)
            rx, ry = ray_xy(persp, fx, fy, sx, sy, cx, cy, u0, v0)
            rho0, kappa = rho_kappa(persp, rx, ry, thx, thy)
            s_p = u0 * ca_k + v0 * sa_k
            x0 = near_end_int(s_p, sigma, near_radius, b0)
            nn = 0
            r1 = 0
            if method == M_DENSE or not far_only:
                limit = math.inf if method == M_DENSE else abs(x0 - s_p)
                nn, r1 = march(st, q, persp, rows[i], cols[i], u0, v0, ca_j, sa_j, rho0, tlen,
                               kappa, near_t, sdr, sdc, swt, limit, endpoint, code, radius,
                               table, support, levels)
            near_int = st[ST_INT]
            nf = 0
            r2 = 0
            stop = 0
            if method == M_SSFFAO:
                i_p = -u0 * sa_k + v0 * ca_k
                line = int(math.floor(i_p)) - line0
                s_end = m_end if sigma > 0 else m_start
                nf, r2, stop = far_march(st, persp, fx, fy, sx, sy, cx, cy, thx, thy, ca_k,
                                         sa_k, u0, v0, s_p, line, sigma, x0, n_lev, b0, ratio,
                                         sector_scale, n_dirs, sums, counts, off, nbs, k0s,
                                         n_lines, endpoint, code, radius, table, support,
                                         levels, reach, btab, top_size, top_k0, s_end,
                                         converge, line0, q0_line)
            elif method == M_MIPMAP or method == M_SPARSE:
                nf, r2 = point_far_march(st, q, persp, fx, fy, sx, sy, cx, cy, thx, thy, ca_k,
                                         sa_k, u0, v0, s_p, sigma, x0, n_lev, b0, ratio,
                                         method == M_MIPMAP, p_values, p_valid, p_off, p_h,
                                         p_w, endpoint, code, radius, table, support, levels)
            out_total[i] = st[ST_INT]
            out_far[i] = st[ST_INT] - near_int
            stats[i, 0] += nn
            stats[i, 1] += nf
            stats[i, 2] += r1 + r2
            if stop == 1:
                stats[i, 3] += 1
            elif stop == 2:
                stats[i, 4] += 1


def _reach_levels(gbuffer, rec, settings, reach):
    """Highest LOD level any far-field sample within ``reach`` can use, and the largest
    screen distance (pixels) from a receiver to the far end of such a sample's bin.

    Under perspective a view ray at angle ``gamma`` from the receiver's own passes
    ``|P| sin(gamma)`` from it, so nothing beyond ``gamma_max = asin(reach / |P|)`` is
    within reach; screen distance per radian is at most ``(f^2 + rho^2) / f`` at the
    buffer's farthest corner ``rho`` from the principal point."""
    if not math.isfinite(reach):
        return None, math.inf
    cam = gbuffer.camera
    h, w = gbuffer.shape
    if cam.is_perspective:
        dist = np.linalg.norm(gbuffer.positions()[rec.rows, rec.cols], axis=-1)
        if np.any(dist <= reach):
            return None, math.inf
        gamma = float(np.arcsin(reach / dist).max())
        f = min(cam.fx, cam.fy)
        corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], float)
        rho2 = float(np.max((corners[:, 0] - cam.cx) ** 2 + (corners[:, 1] - cam.cy) ** 2))
        r_edge = gamma * (f * f + rho2) / f
    else:
        r_edge = reach / min(cam.sx, cam.sy)
    r_edge = min(r_edge, math.hypot(h, w) + 1)
    ratio = settings.far_spacing * 2 * math.pi / settings.directions
    # A sample's level grows while the next bin size still fits its spacing; with
    # far_spacing * 2 pi / N >= 2 it always fits, so the cap is the levels that exist.
    top = n_levels(gbuffer.shape, settings.b0) - 1
    level = 0
    while level < top and settings.b0 * 2 ** (level + 1) <= ratio * (r_edge + settings.b0 * 2 ** level):
        level += 1
    r_screen = r_edge + settings.b0 * 2 ** level + settings.near_radius + settings.b0
    return level, r_screen


def _kappa_min_line(camera, grid):
    """The sweep line whose plane has the smallest ``kappa`` (``q = 0``): the line
    through the principal point's perpendicular foot."""
    if not camera.is_perspective:
        return 0
    _, i_c = grid.coords(np.array([camera.cx]), np.array([camera.cy]))
    return int(np.floor(i_c[0])) - grid.line0


def _sky_ranges(grid, depth):
    """Per sweep line, the steps that can touch geometry: the span of the non-sky pixel
    centres within one line of it, widened by a step (every sheet triangle a step samples
    has a vertex within one line). Sky-only lines get an empty range."""
    h, w = depth.shape
    rows, cols = np.nonzero(np.isfinite(depth))
    lo = np.full(grid.n_lines, np.iinfo(np.int64).max, np.int64)
    hi = np.full(grid.n_lines, np.iinfo(np.int64).min, np.int64)
    if len(rows):
        s_pix, i_pix = grid.coords(cols + 0.5, rows + 0.5)
        base = np.floor(i_pix).astype(np.int64) - grid.line0
        m = np.floor(s_pix).astype(np.int64)
        for off in (-1, 0, 1):
            ln = base + off
            ok = (ln >= 0) & (ln < grid.n_lines)
            np.minimum.at(lo, ln[ok], m[ok] - 1)
            np.maximum.at(hi, ln[ok], m[ok] + 2)
    none = lo > hi
    lo = np.where(none, 0, np.maximum(lo, grid.m0))
    hi = np.where(none, 0, np.minimum(hi, grid.m0 + grid.n_steps))
    return lo, hi


def _step_ranges(grid, rec, r_screen, settings, coarsest):
    """Per sweep line, the steps within ``r_screen`` of some receiver whose sector window
    can reach the line (rounded out to whole bins of the coarsest level)."""
    s_p, i_p = grid.coords(rec.u, rec.v)
    lines = np.floor(i_p).astype(np.int64) - grid.line0
    lo = np.full(grid.n_lines, np.inf)
    hi = np.full(grid.n_lines, -np.inf)
    np.minimum.at(lo, lines, s_p)
    np.maximum.at(hi, lines, s_p)
    hw = int(math.ceil(settings.sector_scale * math.pi * r_screen / settings.directions)) + 1
    from scipy.ndimage import maximum_filter1d, minimum_filter1d
    big = 1e300
    lo = minimum_filter1d(np.where(np.isfinite(lo), lo, big), 2 * hw + 1, mode="constant",
                          cval=big)
    hi = maximum_filter1d(np.where(np.isfinite(hi), hi, -big), 2 * hw + 1, mode="constant",
                          cval=-big)
    none = lo > hi
    unit = settings.b0 * 2 ** coarsest
    m_lo = np.floor((lo - r_screen) / unit) * unit
    m_hi = np.ceil((hi + r_screen) / unit) * unit
    m_lo = np.where(none, 0, np.maximum(m_lo, grid.m0)).astype(np.int64)
    m_hi = np.where(none, 0, np.minimum(m_hi, grid.m0 + grid.n_steps)).astype(np.int64)
    return m_lo, m_hi


def ambient_obscurance(gbuffer: GBuffer, settings: Settings | None = None, *,
                       method: str = "ssffao", progress=None) -> ObscuranceResult:
    """Same as :func:`ssffao.reference.combine.ambient_obscurance`, in Numba, with
    ``stats``. ``progress(done, total)``, if given, is called after each sweep
    orientation (``total = N / 2``)."""
    settings = settings or Settings()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    mcode = {"ssffao": M_SSFFAO, "mipmap": M_MIPMAP, "sparse": M_SPARSE, "dense": M_DENSE}[method]
    clock = {"setup": 0.0, "proxy": 0.0, "sampling": 0.0, "weights": 0.0}
    t0 = time.perf_counter()
    rec = receivers(gbuffer)
    us, vs, ds, nrm = packed(rec)
    rows = np.ascontiguousarray(rec.rows, np.int64)
    cols = np.ascontiguousarray(rec.cols, np.int64)
    n = settings.directions
    cam = camera_args(gbuffer.camera)
    q = sheet_param(gbuffer.depth, cam[0])
    h, w = gbuffer.shape
    longest = math.hypot(h, w) + 1
    f = settings.falloff_fn
    code, radius, table, support = f.kernel_args
    levels = quadrature_levels(settings.quadrature)
    endpoint = settings.falloff_distance == "endpoint"
    # two-view end points can sit beside their bins, so only one view gets reach skips
    reach = (support if (settings.skip_unreachable and f.finite_support and settings.views == 1)
             else math.inf)
    levels_all = n_levels(gbuffer.shape, settings.b0) if settings.lod else 1
    max_level, r_screen = _reach_levels(gbuffer, rec, settings, reach) if len(rec) else (None, math.inf)
    n_lev = levels_all if max_level is None else min(levels_all, max_level + 1)
    ratio = settings.far_spacing * 2 * math.pi / n
    stats = np.zeros((len(rec), len(_STAT_NAMES)), np.int64)
    total = np.zeros((n, len(rec)))
    far = np.zeros((n, len(rec)))
    empty2 = np.zeros((1, 2))
    empty_i = np.zeros(1, np.int32)
    empty_l = np.zeros(1, np.int64)
    empty_tab = np.zeros((2, 1, 1, 1, 3))
    if method == "mipmap":
        pv, pvalid, poff, ph, pw = pack_pyramid(depth_pyramid(gbuffer.depth))
    else:
        pv, pvalid, poff, ph, pw = np.zeros(1), np.zeros(1, bool), empty_l, empty_l, empty_l
    steps_built = 0
    steps_total = 0
    clock["setup"] += time.perf_counter() - t0
    for k in range(n // 2):
        t0 = time.perf_counter()
        alpha_k = directions(n)[k]
        grid = sweep_grid(gbuffer.shape, alpha_k)
        if method == "ssffao":
            m_range = None
            if max_level is not None:
                m_range = _step_ranges(grid, rec, r_screen, settings, n_lev - 1)
            if settings.skip_sky:
                lo, hi = _sky_ranges(grid, gbuffer.depth)
                if m_range is not None:
                    lo, hi = np.maximum(lo, m_range[0]), np.minimum(hi, m_range[1])
                m_range = (lo, hi)
            if m_range is not None:
                steps_built += int(np.maximum(m_range[1] - m_range[0], 0).sum())
            else:
                steps_built += grid.n_lines * grid.n_steps
            steps_total += grid.n_lines * grid.n_steps
            proxy = build_proxy(gbuffer, settings, alpha_k, max_level=n_lev - 1, m_range=m_range)
            pk = pack_proxy(proxy)
            sums, counts, off, nbs, k0s = pk.sums, pk.counts, pk.off, pk.nb, pk.k0
            lev = pk.n_levels
            if settings.skip_converged:
                btab, top_size, top_k0 = bound_table(proxy)
            else:
                btab, top_size, top_k0 = empty_tab, 1, 0
        else:
            sums, counts, off, nbs, k0s = empty2, empty_i, empty_l, empty_l, empty_l
            lev = n_lev
            btab, top_size, top_k0 = empty_tab, 1, 0
        # receivers in sweep-line order: neighbours in the loop read neighbouring proxy
        # bins (a stable radix sort on the line index; within a line, raster order is
        # already monotonic along it)
        _, i_p = grid.coords(rec.u, rec.v)
        line_of = (np.floor(i_p).astype(np.int64) - grid.line0).astype(np.int32)
        order = np.ascontiguousarray(np.argsort(line_of, kind="stable"), dtype=np.int64)
        clock["proxy"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        for j in (k, k + n // 2):
            _, sigma = orientation_of(j, n)
            alpha_j = directions(n)[j]
            limit = longest if method == "dense" else settings.near_radius + settings.b0 + 2
            near_t, kinds = march_samples(alpha_j, limit, settings)
            near_t = np.ascontiguousarray(near_t)
            sdr, sdc, swt = march_stencil(alpha_j, near_t, kinds)
            _direction_kernel(mcode, q, *cam, alpha_j, alpha_k, sigma, grid.line0, grid.n_lines,
                              rows, cols, us, vs, ds, nrm, near_t, sdr, sdc, swt,
                              settings.near_radius, settings.b0,
                              settings.far_only, lev, ratio, settings.sector_scale, n,
                              sums, counts, off, nbs, k0s, pv, pvalid, poff, ph, pw, endpoint,
                              code, radius, table, float(support), levels, reach, btab,
                              top_size, top_k0, grid.m0, grid.m0 + grid.n_steps,
                              settings.skip_converged and method == "ssffao",
                              _kappa_min_line(gbuffer.camera, grid), order,
                              total[j], far[j], stats)
        clock["sampling"] += time.perf_counter() - t0
        if progress is not None:
            progress(k + 1, n // 2)
    t0 = time.perf_counter()
    weights = slice_weights(gbuffer.camera, rec.u, rec.v, n)
    from ..reference.slices import obscurance
    a = rec.scatter(obscurance(total, weights), gbuffer)
    a_far = rec.scatter(obscurance(far, weights), gbuffer)
    sky = ~np.isfinite(gbuffer.depth[gbuffer.inner])
    clock["weights"] += time.perf_counter() - t0
    out = {name: int(stats[:, i].sum()) for i, name in enumerate(_STAT_NAMES)}
    out.update(receivers=len(rec), sky_pixels_skipped=int(sky.sum()),
               lod_levels_built=int(n_lev if method == "ssffao" else 0),
               lod_levels_skipped=int(levels_all - n_lev) if method == "ssffao" else 0,
               proxy_steps_built=steps_built,
               proxy_steps_skipped=steps_total - steps_built,
               seconds={k: round(v, 4) for k, v in clock.items()})
    return ObscuranceResult(a, a_far, sky, out)
