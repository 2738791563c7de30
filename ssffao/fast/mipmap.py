"""Baselines in Numba: the mipmap method and sparse point sampling (see
:mod:`ssffao.reference.mipmap` and :mod:`ssffao.reference.sparse`). Both take the same
bins as ours and sample the receiver's own line at each bin centre: the mipmap reads an
average-depth pyramid (built by the reference code: a few 2 x 2 means, flattened here
for the kernel), the sparse baseline the sheet at one point."""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from ..reference.mipmap import depth_pyramid, mip_level  # noqa: F401 (pure setup, shared)
from .config import IR_INLINE, JIT
from .memory import address, load_f64, load_i64, load_u8
from .schedule import level_run
from .sheet import on_hull, sample_sheet
from .slices import PREV_POINT, PREV_SKIRT, above_horizon, bent_moment, raise_interval

__all__ = ["depth_pyramid", "mip_level", "PyramidC", "pack_pyramid", "sample_pyramid",
           "point_far_march"]

PyramidC = namedtuple("PyramidC", [
    "values",    # float64, every level row-major, one after the other
    "valid",     # bool, the same layout
    "off",       # (M,) int64: first texel of each level
    "heights",   # (M,) int64
    "widths",    # (M,) int64
    "n_mips",    # M
])


def pack_pyramid(pyramid):
    """``(PyramidC, arrays)`` of the pyramid of :func:`depth_pyramid`."""
    shapes = np.array([level[0].shape for level in pyramid], np.int64)
    sizes = shapes[:, 0] * shapes[:, 1]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    values = np.ascontiguousarray(np.concatenate([level[0].ravel() for level in pyramid]),
                                  np.float64)
    valid = np.ascontiguousarray(np.concatenate([level[1].ravel() for level in pyramid]), bool)
    heights = np.ascontiguousarray(shapes[:, 0])
    widths = np.ascontiguousarray(shapes[:, 1])
    return (PyramidC(address(values, np.float64), address(valid, bool),
                     address(offsets, np.int64), address(heights, np.int64),
                     address(widths, np.int64), len(pyramid)),
            (values, valid, offsets, heights, widths))


def empty_pyramid():
    """``(PyramidC, arrays)`` for the methods without a pyramid."""
    return pack_pyramid([(np.zeros((1, 1)), np.zeros((1, 1), bool))])


@numba.njit(**JIT)
def sample_pyramid(pyr, level, u, v):
    """Bilinear, sky-aware depth of ``level`` at ``(u, v)`` (``inf`` if no texel).

    Parameters
    ----------
    pyr : PyramidC
        The packed depth pyramid (:func:`pack_pyramid`): per level its texels' depths,
        valid flags and shape.
    level : int
        The pyramid level (texels of ``2^level`` pixels a side).
    u, v : float
        Screen point in pixels of the full buffer (``(0, 0)`` its top-left corner).

    Returns
    -------
    float
        The mean depth (view units) of the valid texels among the four around
        ``(u, v)`` inside the level, weighted bilinearly; ``inf`` where no valid texel has
        a positive weight.
    """
    h, w = load_i64(pyr.heights, level), load_i64(pyr.widths, level)
    scale = float(1 << level)
    x = u / scale - 0.5
    y = v / scale - 0.5
    c0 = int(math.floor(x))
    r0 = int(math.floor(y))
    fx = x - c0
    fy = y - r0
    num = 0.0
    den = 0.0
    for dr in range(2):
        for dc in range(2):
            wgt = (fx if dc else 1.0 - fx) * (fy if dr else 1.0 - fy)
            r, c = r0 + dr, c0 + dc
            if wgt > 0.0 and r >= 0 and r < h and c >= 0 and c < w:
                idx = load_i64(pyr.off, level) + r * w + c
                if load_u8(pyr.valid, idx):
                    num += wgt * load_f64(pyr.values, idx)
                    den += wgt
    if den > 0.0:
        return num / den
    return math.inf


@numba.njit(**IR_INLINE)
def point_far_march(fr, hc, hs, qa, qb, kind, sh, pyr, mip, dirc, mc, fo, rho0, kappa, u0,
                    v0, s_p, x, t_reach):
    """Far field of the mipmap (``mip``) or sparse baseline from boundary ``x``: one point
    per bin, at its centre on the receiver's own line; the first bin centre at least
    ``t_reach`` pixels away is the last sample (the reach skip).

    Parameters
    ----------
    fr : tuple of 8 float
        The receiver's slice frame ``(pa, pb, va, vb, ta, tb, c, s)`` (module docstring of
        :mod:`ssffao.fast.slices`; ``P`` in view units).
    hc, hs : float
        The horizon's unit vector in the ``(V, t)`` frame (where the near field left it).
    qa, qb : float
        The previous sample in the slice plane (view units), of kind ``kind``.
    kind : int
        ``PREV_NONE``, ``PREV_POINT`` or ``PREV_SKIRT``: what ``(qa, qb)`` stands for.
    sh : SheetC
        The sheet of the whole buffer (:func:`~ssffao.fast.sheet.sheet_constants`): its
        shape and camera kind, and the depth the sparse baseline samples.
    pyr : PyramidC
        The depth pyramid (:func:`pack_pyramid`), read with ``mip``; sparse: an empty one
        (:func:`empty_pyramid`).
    mip : bool
        Read the pyramid (mipmap) instead of the sheet (sparse).
    dirc : DirC
        The half-direction (sense ``sigma``, the orientation's screen direction
        ``ca_k, sa_k``, ``|T|``).
    mc : MarchC
        The march settings (``B0``, levels, ratio, falloff distance, quadrature, ``bent``).
    fo : FalloffC
        The falloff.
    rho0, kappa : float
        The receiver's in-plane ray (:func:`~ssffao.fast.slices.receiver_frame`): the bin
        centre ``t`` pixels ahead lies on the ray ``(rho0 + t |T|, kappa)`` (per unit
        depth; orthographic: ``rho`` in view units, ``kappa = 1``).
    u0, v0 : float
        The receiver's pixel centre (pixels).
    s_p : float
        The receiver's along-line coordinate in the sweep grid (steps).
    x : int
        The far field's first bin boundary (steps; :func:`~ssffao.fast.schedule.near_end_int`).
    t_reach : float
        The reach skip's distance (pixels; :func:`~ssffao.fast.skips.reach_own`; ``inf``:
        off).

    Returns
    -------
    hc, hs : float
        The horizon after the march.
    qa, qb : float
        The previous sample after the march (slice plane, view units).
    kind : int
        Its kind (``PREV_*``).
    dI : float
        The far field's part of the half-slice integral ``I``.
    samples : int
        Bins sampled (sky ones included).
    raises : int
        Horizon raises.
    wide : int
        Raises whose quadrature used more than one node (or the closed form).
    stop : int
        1 when the reach skip ended the march, else 0.
    m_v, m_t : float
        The raises' moment for the bent normal, along ``V`` and ``t`` (with ``mc.bent``,
        else 0).
    """
    h, w = sh.h, sh.w
    persp = sh.persp
    pa, pb, va, vb, ta, tb, c, s = fr
    sigma = dirc.sigma
    b0 = mc.b0
    level = 0
    size = b0
    idx = x // b0
    n_mips = pyr.n_mips
    d_int = 0.0
    m_v = m_t = 0.0
    n = 0
    raises = 0
    wide = 0
    while True:
        run = level_run(idx, size, sigma, s_p, mc.ratio) if level + 1 < mc.n_levels else 1 << 62
        texel_level = int(round(math.log2(size)))         # the pyramid level of this bin size
        if texel_level > n_mips - 1:
            texel_level = n_mips - 1
        for j in range(run):
            s_c = idx * size + sigma * size / 2.0             # the bin centre
            t = sigma * (s_c - s_p)                            # ... its distance ahead
            u = u0 + (s_c - s_p) * dirc.ca_k
            v = v0 + (s_c - s_p) * dirc.sa_k
            if not on_hull(u, v, h, w):
                return hc, hs, qa, qb, kind, d_int, n, raises, wide, 0, m_v, m_t
            if mip:
                d = sample_pyramid(pyr, texel_level, u, v)
            else:
                d = sample_sheet(sh, u, v)
            n += 1
            if d < math.inf:
                rho = rho0 + t * dirc.tlen
                if persp:
                    sample_a, sample_b = d * rho, d * kappa
                else:
                    sample_a, sample_b = rho, d
                wa, wb = sample_a - pa, sample_b - pb
                wv, wt = wa * va + wb * vb, wa * ta + wb * tb
                if above_horizon(wv, wt, hc, hs):
                    hc0, hs0 = hc, hs
                    d_raise, hc, hs, wide_raise, meas = raise_interval(
                        fr, hc, hs, sample_a, sample_b, wv, wt, kind, qa, qb, False, 0.0, 0.0,
                        persp, mc.endpoint, fo, mc.quad_depth)
                    d_int += d_raise
                    if mc.bent and meas > 0.0:
                        gc, gs = bent_moment(c, s, hc0, hs0, hc, hs)
                        m_v += d_raise / meas * gc
                        m_t += d_raise / meas * gs
                    raises += 1
                    wide += wide_raise
                qa, qb, kind = sample_a, sample_b, PREV_POINT
            else:
                kind = PREV_SKIRT
            if t >= t_reach:
                return hc, hs, qa, qb, kind, d_int, n, raises, wide, 1, m_v, m_t
            idx += sigma
        level += 1
        size <<= 1
        idx >>= 1
