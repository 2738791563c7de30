"""Stage 6 in Numba: near + far field per half-direction, weighted over the circle.

Mirrors :func:`ssffao.reference.combine.ambient_obscurance`. The work decomposition is a
GPU's. Per sweep orientation ``k``:

1. the slice weights ``W_k`` of every receiver (``W_{k+K} = W_k``), one ``prange``
   iteration per receiver;
2. the receivers in sweep-line order (a counting sort on the line), so that neighbours
   in the loop read neighbouring proxy bins;
3. the proxy (ours only): one ``prange`` iteration per sweep line for the bins of every
   level, one per bin column for the running sums;
4. sampling: one ``prange`` iteration per block of receivers; each receiver marches both
   half-directions ``k`` and ``k + K`` (near field, then far field, sharing one horizon)
   and adds ``W_k (I_k + I_{k+K})`` to its sum.

Finally ``A = clip(sum / pi, 0, 1)``. The run's ``stats`` count receivers, sky pixels,
near and far samples, horizon raises (and how many needed more than one quadrature node),
marches stopped by the reach skip, split tests of coarse bins run and skipped
(``split_tests``, ``split_tests_skipped``), LOD levels and proxy steps built and skipped, and the
wall time of each stage (``seconds``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from ..gbuffer import GBuffer, unit_scale
from ..reference.combine import ObscuranceResult
from ..reference.slices import directions
from ..settings import METHODS, Settings
from .config import JIT, PARALLEL
from .constants import (M_DENSE, M_MIPMAP, METHOD_CODES,
                        camera_constants, direction_constants, falloff_constants,
                        march_constants, orientation_constants)
from .farfield import far_march
from .mipmap import depth_pyramid, empty_pyramid, pack_pyramid, point_far_march
from .nearfield import near_march
from .proxy import build_packed, n_levels, sweep_grid
from .receivers import receivers
from .schedule import near_end_int
from .sheet import sheet_constants, kernel_sheet
from .skips import proxy_ranges, reach_own, window_reach
from .slices import (PREV_NONE, PREV_POINT, _slice_weights, bent_moment, ray_xy,
                     receiver_frame, start_horizon)

__all__ = ["ObscuranceResult", "ambient_obscurance", "frame_constants", "FrameConstants"]

_BLOCK = 128
_STATS = ("near_samples", "far_samples", "near_raises", "far_raises", "near_wide_raises",
          "far_wide_raises", "stopped_by_reach", "split_tests", "split_tests_skipped")


# the state of one receiver-direction between the phases of a block (a record per receiver)
STATE = np.dtype([
    ("pa", np.float64), ("pb", np.float64),     # P in its slice plane
    ("va", np.float64), ("vb", np.float64),     # V: to the camera
    ("ta", np.float64), ("tb", np.float64),     # t: along the half-direction
    ("c", np.float64), ("s", np.float64),       # n . V, n . t
    ("rho0", np.float64), ("kappa", np.float64),  # the receiver's in-plane ray
    ("hc", np.float64), ("hs", np.float64),     # the horizon (unit vector in the (V, t) frame)
    ("qa", np.float64), ("qb", np.float64),     # the previous sample
    ("kind", np.int64),                         # PREV_NONE, PREV_POINT or PREV_SKIRT
    ("s_p", np.float64),                        # along-coordinate of P in the sweep grid
    ("line", np.int64),                         # P's sweep line
    ("t_reach", np.float64),                    # the reach skip's distance on P's own line
    ("near", np.float64), ("far", np.float64),  # the integral's near and far parts
    ("bv", np.float64), ("bt", np.float64),     # the occluded moment (bent normal), (V, t)
    ("done", np.bool_),                         # the reach skip ended the march
])


@numba.njit(**JIT)
def _frame(st, fr, rho0, kappa):
    """Store a receiver-direction's slice frame and in-plane ray in its state record.

    Parameters
    ----------
    st : STATE record
        The receiver-direction's state (written: ``pa .. s``, ``rho0``, ``kappa``).
    fr : tuple of 8 float
        The slice frame ``(pa, pb, va, vb, ta, tb, c, s)``
        (:func:`~ssffao.fast.slices.receiver_frame`; ``P`` in view units, ``V`` and ``t``
        unit vectors of the slice plane, ``c = n . V``, ``s = n . t``).
    rho0, kappa : float
        The receiver's in-plane ray (per unit depth under perspective; orthographic:
        ``rho`` in view units and ``kappa = 1``).
    """
    st.pa, st.pb, st.va, st.vb, st.ta, st.tb, st.c, st.s = fr
    st.rho0, st.kappa = rho0, kappa


@numba.njit(**JIT)
def _begin(mc, cam, dirc, sense, rows, cols, ds, nrm, order, lo, st, oc):
    """Phase 1: the slice frame and the march's start of every receiver of the block.
    The opposite half-direction (``sense`` 1) mirrors sense 0's frames in place: ``T^``
    flips, so ``a``, ``rho`` and the ``t``-components change sign (exactly what
    :func:`receiver_frame` would compute).

    Parameters
    ----------
    mc : MarchC
        The march settings (method, ``far_only``, ``reach``).
    cam : CameraC
        The camera.
    dirc : DirC
        The half-direction of ``sense`` (its in-plane axis, ``|T|``, the orientation's
        screen direction).
    sense : int
        0: half-direction ``k`` (frames computed); 1: ``k + N/2`` (sense 0's frames
        mirrored).
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    ds : (n,) float64
        Each receiver's depth (view units).
    nrm : (n, 3) float64
        Each receiver's unit view-space normal.
    order : (n,) int64
        Receiver indices in sweep-line order (:func:`_line_order`).
    lo : int
        Position in ``order`` of the block's first receiver: ``st[j]`` is receiver
        ``order[lo + j]``.
    st : (m,) STATE
        The block's state, one record per receiver (``m <= _BLOCK``; written, with
        ``sense`` 1 after reading sense 0's frames).
    oc : OrientC
        The sweep orientation (its grid's ``line0``).
    """
    from_receiver = mc.method == M_DENSE or not mc.far_only
    for j in range(st.shape[0]):
        i = order[lo + j]
        u0, v0 = cols[i] + 0.5, rows[i] + 0.5
        e = st[j]
        if sense == 0:
            rho0, kappa, fr = receiver_frame(cam, dirc.thx, dirc.thy, u0, v0, ds[i],
                                             nrm[i, 0], nrm[i, 1], nrm[i, 2])
            _frame(e, fr, rho0, kappa)
        else:
            e.pa, e.va, e.tb, e.s, e.rho0 = -e.pa, -e.va, -e.tb, -e.s, -e.rho0
        fr = (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s)
        e.hc, e.hs = start_horizon(e.c, e.s)
        if from_receiver:
            e.qa, e.qb, e.kind = e.pa, e.pb, PREV_POINT
        else:
            e.qa, e.qb, e.kind = 0.0, 0.0, PREV_NONE
        e.s_p = u0 * dirc.ca_k + v0 * dirc.sa_k
        e.line = int(math.floor(-u0 * dirc.sa_k + v0 * dirc.ca_k)) - oc.line0
        e.t_reach = reach_own(fr, e.rho0, e.kappa, dirc.tlen, cam.persp, mc.reach)
        e.near = 0.0
        e.far = 0.0
        e.bv = 0.0
        e.bt = 0.0
        e.done = False


@numba.njit(**JIT)
def _near(mc, fo, sh, dirc, rows, cols, order, lo, st, counters):
    """Phase 2: the near field (or, for the dense method, the whole march).

    Parameters
    ----------
    mc : MarchC
        The march settings (method, near radius, ``B0``, falloff distance, quadrature,
        ``bent``).
    fo : FalloffC
        The falloff.
    sh : SheetC
        The sheet of the whole buffer.
    dirc : DirC
        The half-direction, with its near-field stencil.
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    order : (n,) int64
        Receiver indices in sweep-line order (:func:`_line_order`).
    lo : int
        Position in ``order`` of the block's first receiver: ``st[j]`` is receiver
        ``order[lo + j]``.
    st : (m,) STATE
        The block's state from :func:`_begin` (in place: horizon, previous sample,
        ``near``, ``bv, bt`` and ``done``).
    counters : (len(_STATS),) int64
        The block's work counters (in place: near samples, raises and wide raises, marches
        stopped by the reach skip).
    """
    for j in range(st.shape[0]):
        i = order[lo + j]
        e = st[j]
        x0 = near_end_int(e.s_p, dirc.sigma, mc.near_radius, mc.b0)
        limit = math.inf if mc.method == M_DENSE else abs(x0 - e.s_p)
        hc, hs, qa, qb, kind, d_int, n, raises, wide, reached, m_v, m_t = near_march(
            (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s), e.hc, e.hs, e.qa, e.qb, e.kind,
            sh, rows[i], cols[i], dirc, e.rho0, e.kappa, limit, e.t_reach, mc.endpoint, fo,
            mc.quad_depth, mc.bent)
        e.hc, e.hs, e.qa, e.qb, e.kind, e.near, e.done = hc, hs, qa, qb, kind, d_int, reached
        e.bv, e.bt = m_v, m_t
        counters[0] += n
        counters[2] += raises
        counters[4] += wide
        counters[6] += reached


@numba.njit(**JIT)
def _far(mc, fo, px, dirc, persp, st, oc, counters):
    """Phase 3 (ours): the far field from the near field's state.

    Parameters
    ----------
    mc : MarchC
        The march settings (``reach``, window scale, ``B0``, near radius, levels, ratio,
        split, falloff distance, quadrature, ``bent``).
    fo : FalloffC
        The falloff.
    px : ProxyC
        The packed proxy of the orientation (:func:`~ssffao.fast.proxy.build_packed`).
    dirc : DirC
        The half-direction (sense ``sigma``, ``|T|``, ...).
    persp : bool
        Perspective camera (``CameraC.persp``).
    st : (m,) STATE
        The block's state after the near field (in place: ``far``, and ``bv, bt`` added to;
        receivers with ``done`` are skipped).
    oc : OrientC
        The sweep orientation (its grid's extent, ``c_i``, ``slope`` and the lines' ``q``,
        for the reach skip's :func:`~ssffao.fast.skips.window_reach`; read only with a
        finite ``mc.reach``).
    counters : (len(_STATS),) int64
        The block's work counters (in place: far samples, raises and wide raises, marches
        stopped by the reach skip, split tests run and skipped).
    """
    for j in range(st.shape[0]):
        e = st[j]
        if e.done:
            continue
        fr = (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s)
        r_win = math.inf
        if mc.reach < math.inf:
            r_win = window_reach(fr, e.rho0, e.kappa, persp, mc.reach, oc,
                                 mc.hw_scale, mc.b0, e.s_p, dirc.sigma, e.line)
        x0 = near_end_int(e.s_p, dirc.sigma, mc.near_radius, mc.b0)
        (hc, hs, qa, qb, kind, d_int, n, raises, wide, stop, m_v, m_t, tests,
         skipped) = far_march(fr, e.hc, e.hs, e.qa, e.qb, e.kind, px, dirc, mc, fo, persp,
                              e.rho0, e.kappa, e.s_p, e.line, x0, r_win)
        e.far = d_int
        e.bv += m_v
        e.bt += m_t
        counters[1] += n
        counters[3] += raises
        counters[5] += wide
        counters[6] += stop
        counters[7] += tests
        counters[8] += skipped


@numba.njit(**JIT)
def _point_far(mc, fo, sh, pyr, dirc, rows, cols, order, lo, st, counters):
    """Phase 3 (mipmap, sparse): the far field of point samples on P's own line.

    Parameters
    ----------
    mc : MarchC
        The march settings (method, near radius, ``B0``, levels, ratio, ``bent``, ...).
    fo : FalloffC
        The falloff.
    sh : SheetC
        The sheet of the whole buffer (sampled by the sparse baseline).
    pyr : PyramidC
        The depth pyramid (mipmap; sparse: an empty one).
    dirc : DirC
        The half-direction.
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    order : (n,) int64
        Receiver indices in sweep-line order (:func:`_line_order`).
    lo : int
        Position in ``order`` of the block's first receiver: ``st[j]`` is receiver
        ``order[lo + j]``.
    st : (m,) STATE
        The block's state after the near field (in place: ``far``, and ``bv, bt`` added to;
        receivers with ``done`` are skipped).
    counters : (len(_STATS),) int64
        The block's work counters (in place: far samples, raises and wide raises, marches
        stopped by the reach skip).
    """
    for j in range(st.shape[0]):
        e = st[j]
        if e.done:
            continue
        i = order[lo + j]
        x0 = near_end_int(e.s_p, dirc.sigma, mc.near_radius, mc.b0)
        hc, hs, qa, qb, kind, d_int, n, raises, wide, stop, m_v, m_t = point_far_march(
            (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s), e.hc, e.hs, e.qa, e.qb, e.kind,
            sh, pyr, mc.method == M_MIPMAP, dirc, mc, fo, e.rho0, e.kappa, cols[i] + 0.5,
            rows[i] + 0.5, e.s_p, x0, e.t_reach)
        e.far = d_int
        e.bv += m_v
        e.bt += m_t
        counters[1] += n
        counters[3] += raises
        counters[5] += wide
        counters[6] += stop


@numba.njit(**PARALLEL)
def _sample_orientation(mc, cam, fo, sh, oc, rows, cols, ds, nrm, order, dir_pos, dir_neg, px,
                        pyr, weights, out_total, out_far, out_bent, stats):
    """Every receiver, both half-directions of one orientation: adds ``W (I_k + I_{k+K})``
    to ``out_total`` and the far fields' part to ``out_far`` (both ``(n,)`` float64), and
    with ``mc.bent`` the view-space moment of the bent normal to ``out_bent`` (``(n, 3)``:
    :func:`_add_bent`); ``stats[block]`` counts the work. ``order``: receivers in
    sweep-line order.

    One ``prange`` iteration is a block of receivers (neighbours on the sweep lines); per
    half-direction the block goes through the phases -- frames, near field, far field --
    with its state in a small record array, as a GPU would keep it in registers.

    The far field is ours when ``px`` is a proxy, point samples (mipmap, sparse) when
    ``pyr`` is a pyramid, and none (dense) when both are None: Numba drops the branch
    of an argument that is None before it compiles, so each method compiles only its
    own far field, the first time it runs.

    Parameters
    ----------
    mc : MarchC
        The march settings (:func:`~ssffao.fast.constants.march_constants`).
    cam : CameraC
        The camera (:func:`~ssffao.fast.constants.camera_constants`).
    fo : FalloffC
        The falloff (:func:`~ssffao.fast.constants.falloff_constants`).
    sh : SheetC
        The sheet ``q`` of the whole buffer (:func:`~ssffao.fast.sheet.sheet_constants`).
    oc : OrientC
        The sweep orientation: its grid, in-plane axis and the reach skip's quantities
        (:func:`~ssffao.fast.constants.orientation_constants`).
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    ds : (n,) float64
        Each receiver's depth (view units).
    nrm : (n, 3) float64
        Each receiver's unit view-space normal.
    order : (n,) int64
        Receiver indices in sweep-line order (:func:`_line_order`).
    dir_pos, dir_neg : DirC
        Half-directions ``k`` and ``k + N/2`` (:func:`~ssffao.fast.constants.direction_constants`).
    px : ProxyC or None
        Ours: the packed proxy of orientation ``k`` (:func:`~ssffao.fast.proxy.build_packed`).
    pyr : PyramidC or None
        Mipmap and sparse: the depth pyramid (sparse: an empty one).
    weights : (n,) float64
        ``W_k`` of each receiver (radians).
    out_total, out_far : (n,) float64
        Accumulated ``sum_k W_k (I_k + I_{k+K})`` and its far-field part (in place).
    out_bent : (n, 3) or (1, 3) float64
        The bent normals' view-space moments (in place; used with ``mc.bent``).
    stats : (n_blocks, len(_STATS)) int64
        Work counters per block (in place)."""
    n = order.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    near_field = mc.method == M_DENSE or not mc.far_only
    for block in numba.prange(n_blocks):
        lo = block * _BLOCK
        hi = min(n, lo + _BLOCK)
        st = np.empty(hi - lo, STATE)
        counters = np.zeros(stats.shape[1], np.int64)
        total = np.zeros(hi - lo)
        far = np.zeros(hi - lo)
        for sense in range(2):
            dirc = dir_pos if sense == 0 else dir_neg
            _begin(mc, cam, dirc, sense, rows, cols, ds, nrm, order, lo, st, oc)
            if near_field:
                _near(mc, fo, sh, dirc, rows, cols, order, lo, st, counters)
            if px is not None:
                _far(mc, fo, px, dirc, cam.persp, st, oc, counters)
            elif pyr is not None:
                _point_far(mc, fo, sh, pyr, dirc, rows, cols, order, lo, st, counters)
            for j in range(hi - lo):
                total[j] += st[j].near + st[j].far
                far[j] += st[j].far
            if mc.bent:
                _add_bent(cam, dirc, st, rows, cols, order, lo, weights, out_bent)
        for j in range(hi - lo):
            i = order[lo + j]
            out_total[i] += weights[i] * total[j]
            out_far[i] += weights[i] * far[j]
        for c in range(stats.shape[1]):
            stats[block, c] += counters[c]


@numba.njit(**JIT)
def _add_bent(cam, dirc, st, rows, cols, order, lo, weights, out_bent):
    """Adds ``W (M^full - M^occ) . (V_3, t_3)`` of one half-direction to each receiver's
    bent-normal moment: :func:`ssffao.reference.slices.unoccluded_moment` less the
    raises' moment, carried into view space by the slice plane's axes
    (:func:`ssffao.reference.slices.slice_axes`: ``e_a = (T^, 0)``,
    ``e_b = (q_x, q_y, -1) / kappa``).

    Parameters
    ----------
    cam : CameraC
        The camera.
    dirc : DirC
        The half-direction (its in-plane axis ``T^``).
    st : (m,) STATE
        The block's state after the march (frame, and the raises' moment ``bv, bt``).
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    order : (n,) int64
        Receiver indices in sweep-line order (:func:`_line_order`).
    lo : int
        Position in ``order`` of the block's first receiver: ``st[j]`` is receiver
        ``order[lo + j]``.
    weights : (n,) float64
        ``W_k`` of each receiver (radians).
    out_bent : (n, 3) float64
        The bent normals' view-space moments (in place).
    """
    thx, thy = dirc.thx, dirc.thy
    for j in range(st.shape[0]):
        i = order[lo + j]
        e = st[j]
        nrm = math.sqrt(e.c * e.c + e.s * e.s)
        unc, uns = -e.s / nrm, e.c / nrm             # the tangent direction theta_n
        full_v, full_t = bent_moment(e.c, e.s, unc, uns, 1.0, 0.0)
        m_v, m_t = full_v - e.bv, full_t - e.bt
        if cam.persp:
            rx, ry = ray_xy(cam, cols[i] + 0.5, rows[i] + 0.5)
            rho = rx * thx + ry * thy
            qx, qy = rx - rho * thx, ry - rho * thy
            ik = 1.0 / math.sqrt(1.0 + qx * qx + qy * qy)
            ebx, eby, ebz = qx * ik, qy * ik, -ik
        else:
            ebx, eby, ebz = 0.0, 0.0, -1.0
        # V_3 = va e_a + vb e_b, t_3 = ta e_a + tb e_b
        a_c = m_v * e.va + m_t * e.ta
        b_c = m_v * e.vb + m_t * e.tb
        w = weights[i]
        out_bent[i, 0] += w * (a_c * thx + b_c * ebx)
        out_bent[i, 1] += w * (a_c * thy + b_c * eby)
        out_bent[i, 2] += w * (b_c * ebz)


@numba.njit(**JIT)
def _line_order(sin_k, cos_k, rows, cols, line0, n_lines, order, line_of):
    """Receivers sorted by sweep line (counting sort, stable: raster order within a line).

    Parameters
    ----------
    sin_k, cos_k : float
        ``sin``, ``cos`` of the orientation's screen angle ``alpha_k``.
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    line0 : int
        Sweep-grid index of the grid's line 0 (``OrientC.line0``).
    n_lines : int
        Sweep lines of the grid.
    order : (n,) int64
        Out: receiver indices sorted by sweep line.
    line_of : (n,) int64
        Out: each receiver's sweep line (0-based in the grid).
    """
    n = rows.shape[0]
    counts = np.zeros(n_lines + 1, np.int64)
    for i in range(n):
        u, v = cols[i] + 0.5, rows[i] + 0.5
        line = int(math.floor(-u * sin_k + v * cos_k)) - line0
        line_of[i] = line
        counts[line + 1] += 1
    for line in range(n_lines):
        counts[line + 1] += counts[line]
    for i in range(n):
        line = line_of[i]
        order[counts[line]] = i
        counts[line] += 1


@dataclass(frozen=True)
class FrameConstants:
    """The records of one frame (:func:`frame_constants`) and the arrays they point into
    (kept alive with them)."""

    cam: object          # CameraC
    fo: object           # FalloffC
    mc: object           # MarchC
    sh: object           # SheetC
    pyr: object          # PyramidC (mipmap, sparse) or None
    q: np.ndarray        # the kernels' sheet buffer (kernel_sheet), also for the proxy
    near_limit: float    # how far a near-field stencil is tabled (pixels)
    keep: tuple          # arrays the records point into


def frame_constants(gbuffer: GBuffer, settings: Settings, method: str,
                    bent_normals: bool = False) -> FrameConstants:
    """Every per-frame record of the kernels, from the unit-scaled ``gbuffer`` and its
    ``settings`` (:func:`ssffao.gbuffer.unit_scale`): the camera, the falloff, the march
    settings of ``method`` (the reach skip's support where it applies, the LOD levels,
    the bent normals), the sheet and, for mipmap and sparse, the depth pyramid; the
    per-orientation record is :func:`~ssffao.fast.constants.orientation_constants`."""
    cam = camera_constants(gbuffer.camera)
    q = kernel_sheet(gbuffer.depth, cam.persp)
    sh = sheet_constants(q, cam.persp)
    h, w = gbuffer.shape
    f = settings.falloff_fn
    fo, fo_keep = falloff_constants(f)
    reach = float(f.support)
    if not (settings.skip_unreachable and f.finite_support):
        reach = math.inf
    levels_all = n_levels(gbuffer.shape, settings.b0) if settings.lod else 1
    mc = march_constants(settings, METHOD_CODES[method], levels_all, reach, bent_normals)
    # the far field's input of each method, None for the others (see _sample_orientation)
    pyr, pyr_keep = None, None
    if method == "mipmap":
        pyr, pyr_keep = pack_pyramid(depth_pyramid(gbuffer.depth))
    elif method == "sparse":
        pyr, pyr_keep = empty_pyramid()
    longest = math.hypot(h, w) + 1
    limit = longest if method == "dense" else settings.near_radius + settings.b0 + 2
    return FrameConstants(cam, fo, mc, sh, pyr, q, limit, (fo_keep, pyr_keep))


def ambient_obscurance(gbuffer: GBuffer, settings: Settings | None = None, *,
                       method: str = "ssffao", progress=None,
                       bent_normals: bool = False) -> ObscuranceResult:
    """Same as :func:`ssffao.reference.combine.ambient_obscurance`, in Numba, with
    ``stats``. ``progress(done, total)``, if given, is called after each sweep
    orientation (``total = N / 2``); ``bent_normals`` adds the bent normals."""
    settings = settings or Settings()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    clock = {"setup": 0.0, "proxy": 0.0, "sampling": 0.0, "weights": 0.0}
    t0 = time.perf_counter()
    gbuffer, settings = unit_scale(gbuffer, settings)   # exact; see gbuffer.unit_scale
    rec = receivers(gbuffer)
    rows = np.ascontiguousarray(rec.rows, np.int64)
    cols = np.ascontiguousarray(rec.cols, np.int64)
    ds = np.ascontiguousarray(rec.depth, np.float64)
    nrm = np.ascontiguousarray(rec.normal, np.float64)
    us = np.ascontiguousarray(rec.u, np.float64)       # pixel centres, for the weights
    vs = np.ascontiguousarray(rec.v, np.float64)
    n_rec = len(rec)
    n = settings.directions
    fc = frame_constants(gbuffer, settings, method, bent_normals)
    cam, fo, mc, sh, pyr, q = fc.cam, fc.fo, fc.mc, fc.sh, fc.pyr, fc.q
    levels_all, limit = mc.n_levels, fc.near_limit
    w = gbuffer.shape[1]
    total = np.zeros(n_rec)
    far = np.zeros(n_rec)
    bent = np.zeros((n_rec if bent_normals else 1, 3))
    weights = np.empty(n_rec)
    order = np.empty(n_rec, np.int64)
    line_of = np.empty(n_rec, np.int64)
    n_blocks = (n_rec + _BLOCK - 1) // _BLOCK
    stats = np.zeros((max(n_blocks, 1), len(_STATS)), np.int64)
    steps_built = steps_total = 0
    levels_built = levels_all if method == "ssffao" else 0
    clock["setup"] += time.perf_counter() - t0
    alphas = directions(n)
    for k in range(n // 2):
        t0 = time.perf_counter()
        _slice_weights(cam, us, vs, n, k, weights) if n_rec else None
        clock["weights"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        alpha_k = alphas[k]
        grid = sweep_grid(gbuffer.shape, alpha_k)
        oc = orientation_constants(gbuffer.camera, mc, alpha_k, grid)
        _line_order(oc.sa_k, oc.ca_k, rows, cols, oc.line0, oc.n_lines, order, line_of)
        mck = mc
        px = px_keep = None      # the previous orientation's proxy, freed before the next
        if method == "ssffao":
            mck, m_range = proxy_ranges(cam, mc, oc, grid, gbuffer.depth, rows, cols, ds, nrm,
                                        line_of, settings.skip_sky)
            steps_total += grid.n_lines * grid.n_steps
            steps_built += (int(np.maximum(m_range[1] - m_range[0], 0).sum())
                            if m_range is not None else grid.n_lines * grid.n_steps)
            px, px_keep = build_packed(gbuffer, settings, grid, mck.n_levels, m_range=m_range,
                                       q=q)
            levels_built = min(levels_built, mck.n_levels) if k else mck.n_levels
        else:
            px, px_keep = None, None
        clock["proxy"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        dir_pos, keep_pos = direction_constants(gbuffer.camera, settings, k, limit, w)
        dir_neg, keep_neg = direction_constants(gbuffer.camera, settings, k + n // 2, limit, w)
        if n_rec:
            # (the records point into fc's arrays, px_keep, keep_pos and keep_neg, which
            # stay alive until the kernel returns)
            _sample_orientation(mck, cam, fo, sh, oc, rows, cols, ds, nrm, order, dir_pos,
                                dir_neg, px, pyr, weights, total, far, bent, stats)
        clock["sampling"] += time.perf_counter() - t0
        if progress is not None:
            progress(k + 1, n // 2)
    t0 = time.perf_counter()
    # in place: the frame's peak memory is here, with every per-receiver array alive
    del order, line_of, weights, px, px_keep
    a = rec.scatter(np.clip(np.divide(total, np.pi, out=total), 0.0, 1.0, out=total), gbuffer)
    a_far = rec.scatter(np.clip(np.divide(far, np.pi, out=far), 0.0, 1.0, out=far), gbuffer)
    sky = ~np.isfinite(gbuffer.depth[gbuffer.inner])
    bent_img = None
    if bent_normals:
        from ..reference.slices import bent_normal
        bent_img = np.zeros(gbuffer.inner_shape + (3,))
        bent_img[rows - gbuffer.gy, cols - gbuffer.gx] = bent_normal(bent[None], np.ones((1, n_rec)),
                                                                     nrm)
    clock["setup"] += time.perf_counter() - t0
    out = {name: int(stats[:, i].sum()) for i, name in enumerate(_STATS)}
    out["raises"] = out["near_raises"] + out["far_raises"]
    out["wide_raises"] = out["near_wide_raises"] + out["far_wide_raises"]
    out.update(receivers=n_rec, sky_pixels_skipped=int(sky.sum()),
               lod_levels_built=int(levels_built),
               lod_levels_skipped=int(levels_all - levels_built) if method == "ssffao" else 0,
               proxy_steps_built=steps_built, proxy_steps_skipped=steps_total - steps_built,
               stopped_converged=0, seconds={k: round(v, 4) for k, v in clock.items()})
    return ObscuranceResult(a, a_far, sky, out, bent=bent_img)
