"""Stage 1 (input) for the fast path: the same receivers as the reference
(:func:`ssffao.reference.receivers.receivers`), with the given normals prepared for the
receivers only, in one parallel loop, instead of for the whole buffer in NumPy.

The preparation is :meth:`ssffao.gbuffer.GBuffer.view_normals` operation for operation
(scale by the largest component, normalise, bend a normal that faces away into view), so
the normals are the reference's to the last bit (``tests/test_fast_receivers.py``). Bad
normals (NaN, infinite or zero at a pixel of finite depth, guard band included) are
reported by the reference's own checks, which name the first pixel. Normals
reconstructed from depth (no normals given) come from the reference."""

from __future__ import annotations

import math

import numba
import numpy as np

from ..constants import BENT_NORMAL_MIN
from ..gbuffer import GBuffer
from ..reference.receivers import Receivers
from ..reference.receivers import receivers as reference_receivers
from .config import JIT, PARALLEL

__all__ = ["Receivers", "receivers"]


@numba.njit(**PARALLEL)
def _receiver_normals(normals, rows, cols, persp, ax, ay, cx, cy, out, bad):
    """``out[i]``: the normal of pixel ``(rows[i], cols[i])`` as ``view_normals`` prepares
    it; ``bad[i] = 1`` where it is not finite or zero-length (``out[i]`` is then unset).
    The view direction is ``(-rx, -ry, 1) / |.|`` with ``rx = (u - cx) / ax``,
    ``ry = -(v - cy) / ay`` (perspective: ``ax, ay = fx, fy``), or ``(0, 0, 1)``
    (orthographic).

    Parameters
    ----------
    normals : (H, W, 3) float64
        The G-buffer's normals as given (view space, any length).
    rows, cols : (n,) int64
        Buffer pixel of each receiver.
    persp : bool
        Perspective camera.
    ax, ay : float
        ``fx, fy`` (pixels) under perspective; not read orthographic (the caller passes 1).
    cx, cy : float
        The principal point (pixels).
    out : (n, 3) float64
        Out: each receiver's prepared unit normal.
    bad : (n,) uint8
        Out: 1 where the normal is not finite or zero (the caller zeroes it first).
    """
    for i in numba.prange(rows.shape[0]):
        r, c = rows[i], cols[i]
        x, y, z = normals[r, c, 0], normals[r, c, 1], normals[r, c, 2]
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            bad[i] = 1
            continue
        big = max(max(abs(x), abs(y)), abs(z))
        if not big > 0.0:
            bad[i] = 1
            continue
        x, y, z = x / big, y / big, z / big
        length = math.sqrt(x * x + y * y + z * z)
        x, y, z = x / length, y / length, z / length
        if persp:
            vx = -((c + 0.5 - cx) / ax)
            vy = -(-(r + 0.5 - cy) / ay)
            vl = math.sqrt(vx * vx + vy * vy + 1.0)
            vx, vy, vz = vx / vl, vy / vl, 1.0 / vl
        else:
            vx, vy, vz = 0.0, 0.0, 1.0
        nv = x * vx + y * vy + z * vz
        if nv < 0.0:
            bx, by, bz = x + -nv * vx, y + -nv * vy, z + -nv * vz
            bl = math.sqrt(bx * bx + by * by + bz * bz)
            if bl > BENT_NORMAL_MIN:
                x, y, z = bx / bl, by / bl, bz / bl
            else:
                x, y, z = vx, vy, vz
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = z


@numba.njit(**JIT)
def _bad_normals(depth, normals):
    """How many pixels of finite depth (guard band included, as the reference checks)
    have a normal that is not finite or is zero. Serial on purpose: the check is a small
    part of setup, and a parallel loop costs several times more to compile
    (docs/performance.md, "Cold compile")."""
    h, w = depth.shape
    count = 0
    for r in range(h):
        for c in range(w):
            if math.isfinite(depth[r, c]):
                x, y, z = normals[r, c, 0], normals[r, c, 1], normals[r, c, 2]
                if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) or (
                        x == 0.0 and y == 0.0 and z == 0.0):
                    count += 1
    return count


def receivers(gbuffer: GBuffer) -> Receivers:
    """The inner non-sky pixels of ``gbuffer`` with depth and normal, equal to
    :func:`ssffao.reference.receivers.receivers`."""
    if gbuffer.normals is None or "normals" in gbuffer._cache:
        return reference_receivers(gbuffer)
    rs, cs = gbuffer.inner
    mask = np.zeros(gbuffer.shape, bool)
    mask[rs, cs] = True
    mask &= np.isfinite(gbuffer.depth)
    rows, cols = np.nonzero(mask)
    normals = np.ascontiguousarray(gbuffer.normals, np.float64)
    depth = np.ascontiguousarray(gbuffer.depth, np.float64)
    if normals.shape != depth.shape + (3,) or _bad_normals(depth, normals):
        gbuffer.view_normals()      # raises the reference's error, naming the pixel
    cam = gbuffer.camera
    if cam.is_perspective:
        ax, ay = float(cam.fx), float(cam.fy)
    else:
        ax, ay = 1.0, 1.0
    out = np.empty((len(rows), 3))
    bad = np.zeros(len(rows), np.uint8)
    if len(rows):
        _receiver_normals(normals, rows.astype(np.int64), cols.astype(np.int64),
                          bool(cam.is_perspective), ax, ay, float(cam.cx), float(cam.cy),
                          out, bad)
    if bad.any():
        raise AssertionError("unreachable: normals checked above")
    return Receivers(rows, cols, cols + 0.5, rows + 0.5,
                     gbuffer.depth[rows, cols].astype(np.float64), out)
