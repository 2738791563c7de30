"""Known answers by quadrature for extruded profiles seen from straight above.

The geometry is a polyline ``z(x)`` in the xz-plane extruded along ``y`` over
``y in [y_lo, y_hi]`` (nothing beyond: off-buffer space is empty). A receiver at
``(x_r, 0, z_r)`` with normal ``+z`` gets

    A = (1 / 2 pi) int_0^{2 pi} int_0^1 F(D(u, phi)) du dphi,   sin^2(theta) = u,

the cosine-weighted integral in the coordinates where it is uniform, on a midpoint grid.
``D`` is the exact distance along the ray to the extruded polyline.
"""

import numpy as np


def polyline_hits(xs, zs, origin_xz, dx, dz, dy, y0, y_lo, y_hi):
    """Distance along rays with direction (dx, dy, dz) from (x0, y0, z0) to the extruded
    polyline through (xs, zs); inf where they miss."""
    x0, z0 = origin_xz
    best = np.full(dx.shape, np.inf)
    for i in range(len(xs) - 1):
        ax, az = xs[i], zs[i]
        ex, ez = xs[i + 1] - ax, zs[i + 1] - az
        den = dx * ez - dz * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - x0) * ez - (az - z0) * ex) / den
            lam = ((ax - x0) * dz - (az - z0) * dx) / den
        y = y0 + t * dy
        ok = (t > 1e-9) & (lam >= 0) & (lam <= 1) & (y >= y_lo) & (y <= y_hi)
        best = np.where(ok & (t < best), t, best)
    return best


def profile_obscurance(xs, zs, x_r, z_r, falloff, *, y_lo=-np.inf, y_hi=np.inf, y0=0.0,
                       n_u=400, n_phi=1600):
    """Obscurance of a receiver with normal +z at (x_r, y0, z_r) under the extruded
    polyline (xs, zs)."""
    u = (np.arange(n_u) + 0.5) / n_u
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    uu, pp = np.meshgrid(u, phi, indexing="ij")
    s = np.sqrt(uu)
    dz = np.sqrt(1 - uu)
    dx = s * np.cos(pp)
    dy = s * np.sin(pp)
    # like the reference, start a hair toward the camera (+z): rays that point into the
    # solid at a crease then hit the surface at once instead of slipping along it
    d = polyline_hits(np.asarray(xs, float), np.asarray(zs, float), (x_r, z_r + 1e-7), dx, dz,
                      dy, y0, y_lo, y_hi)
    return float(np.mean(falloff(d)))
