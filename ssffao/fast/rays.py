"""Per-ray work of the ray-traced references in Numba: the cosine-weighted directions of
:func:`ssffao.raytrace.cosine_directions`, with the same operations in the same order,
so the directions are the same bit for bit where NumPy's ``cos`` and ``sin`` are the C
library's, which the kernel calls (as on x86-64; a NumPy with vectorised float64
trigonometry of its own differs from it by a few ulp: ``tests/test_raytrace.py``). The
random numbers stay NumPy's (:func:`ssffao.raytrace._strata`): the streams, and so every
reference, are unchanged.
"""

from __future__ import annotations

import math

import numba

from .config import JIT

__all__ = ["cosine_directions_from"]


@numba.njit(**JIT)
def cosine_directions_from(xy, normals, out):
    """``out[i * n + j]``: the unit direction of ray ``j`` of normal ``i`` for the point
    ``xy[i, j]`` of the unit square: the Shirley-Chiu concentric map onto the unit disk,
    lifted onto the hemisphere (``z = sqrt(1 - x^2 - y^2)``) in the tangent frame of Duff
    et al. (2017) around ``normals[i]``.

    Parameters
    ----------
    xy : (m, n, 2) float64
        Points of the unit square, ``n`` per normal (stratified:
        :func:`ssffao.raytrace._strata`).
    normals : (m, 3) float64
        Unit normals.
    out : (m n, 3) float64
        Out: the directions, the rays of each normal consecutive.
    """
    m, n = xy.shape[0], xy.shape[1]
    for i in range(m):
        n0, n1, n2 = normals[i, 0], normals[i, 1], normals[i, 2]
        # the tangents (raytrace._basis)
        sign = 1.0 if n2 >= 0 else -1.0
        a = -1.0 / (sign + n2)
        b = n0 * n1 * a
        t1x, t1y, t1z = 1 + sign * (n0 * n0) * a, sign * b, -sign * n0
        t2x, t2y, t2z = b, sign + (n1 * n1) * a, -n1
        for j in range(n):
            # the concentric map (raytrace._concentric)
            p = 2 * xy[i, j, 0] - 1
            q = 2 * xy[i, j, 1] - 1
            if abs(p) > abs(q):
                r, phi = p, (math.pi / 4) * (q / p)
            else:
                r = q
                phi = 0.0 if p == 0 and q == 0 else math.pi / 2 - (math.pi / 4) * (p / q)
            x = r * math.cos(phi)
            y = r * math.sin(phi)
            zz = 1 - x * x - y * y
            z = math.sqrt(zz if zz > 0.0 else 0.0)
            k = i * n + j
            out[k, 0] = x * t1x + y * t2x + z * n0
            out[k, 1] = x * t1y + y * t2y + z * n1
            out[k, 2] = x * t1z + y * t2z + z * n2
