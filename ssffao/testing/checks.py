"""Whole-image checks: an implementation's ``ao_fn(gbuffer, settings)`` run through
invariants that hold for any correct implementation (a plane occludes nothing, scale
invariance, monotonicity in the height field, transposition), plus :func:`check_close`
and :func:`check_rejects`.

The four invariants compare an AO with itself or with 0, so an AO that is 0 everywhere
passes every one of them (a constant passes all but the plane's, an image written
column-major the transposition). Run
:func:`~ssffao.testing.known_invariants.check_known_invariants` once per ``ao_fn``
with them: it runs each invariant on a step whose exact answer is known and positive,
and rejects such an AO."""

from __future__ import annotations

import numpy as np

from ..constants import (AO_ATOL, DIVISION_FLOOR, FLOAT32_AO_MEAN_ABS, FLOAT32_AO_WORST,
                         PLANE_RTOL)
from ..gbuffer import GBuffer
from ..settings import Settings
from .scenes import (_check_transposable, scaled_gbuffer, scaled_settings, transposed_gbuffer,
                     with_normals)


def check_close(actual, expected, *, atol=0.0, rtol=0.0, what="arrays", mask=None):
    """Assert ``|actual - expected| <= atol + rtol |expected|`` elementwise (``inf`` equal
    to ``inf``; shapes equal; optional boolean ``mask`` of the entries compared). Returns
    the largest absolute difference."""
    a = np.asarray(actual, np.float64)
    b = np.asarray(expected, np.float64)
    if a.shape != b.shape:
        raise AssertionError(f"{what}: shape {a.shape} != expected {b.shape}")
    m = np.ones(a.shape, bool) if mask is None else np.asarray(mask, bool)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(invalid="ignore"):
        diff = np.where(same, 0.0, np.abs(a - b))
    diff = np.where(m, np.nan_to_num(diff, nan=np.inf), 0.0)
    bound = atol + rtol * np.nan_to_num(np.abs(b), posinf=0.0)
    bad = diff > bound
    if bad.any():
        excess = np.where(bad, diff - bound, -np.inf)
        k = int(np.argmax(excess))
        at = np.unravel_index(k, a.shape)
        raise AssertionError(
            f"{what}: {int(bad.sum())} of {int(m.sum())} entries differ beyond atol={atol:g}, "
            f"rtol={rtol:g}; worst at index {tuple(int(i) for i in at)}: {a.flat[k]!r} vs "
            f"expected {b.flat[k]!r} (|diff| = {diff.flat[k]:.3g})")
    return float(diff.max()) if diff.size else 0.0


def check_close_float32(actual, expected, *, mean_abs=FLOAT32_AO_MEAN_ABS,
                        worst=FLOAT32_AO_WORST, what="float32 AO", mask=None):
    """Assert that a float32 port's AO ``actual`` is as close to the reference's
    ``expected`` as float32 allows: the mean of ``|actual - expected|`` over the pixels at
    most ``mean_abs`` and every pixel within ``worst``. Most pixels of a float32 port
    agree to a few roundings; up to a tenth differ, by up to about 1e-2, where a decision
    one rounding from a tie flips (docs/ALGORITHM.md, "Precision", measured the
    defaults), so no per-pixel tolerance of float64's kind applies. Non-finite values
    fail; ``mask`` selects the pixels compared. Returns ``(mean_abs, worst)`` measured."""
    a = np.asarray(actual, np.float64)
    b = np.asarray(expected, np.float64)
    if a.shape != b.shape:
        raise AssertionError(f"{what}: shape {a.shape} != expected {b.shape}")
    m = np.ones(a.shape, bool) if mask is None else np.asarray(mask, bool)
    if not m.any():
        return 0.0, 0.0
    if not np.all(np.isfinite(a[m])):
        raise AssertionError(f"{what}: {int((~np.isfinite(a[m])).sum())} non-finite values")
    d = np.abs(a[m] - b[m])
    got = (float(d.mean()), float(d.max()))
    k = int(np.argmax(d))
    at = tuple(int(i[k]) for i in np.nonzero(m))
    if got[0] > mean_abs:
        raise AssertionError(f"{what}: mean |diff| {got[0]:.3g} > {mean_abs:g} over {d.size} "
                             f"pixels (largest {got[1]:.3g} at {at})")
    if got[1] > worst:
        raise AssertionError(f"{what}: largest |diff| {got[1]:.3g} > {worst:g} at {at} "
                             f"({int((d > worst).sum())} of {d.size} pixels beyond)")
    return got


def _ao(ao_fn, gbuffer, settings, what):
    a = np.asarray(ao_fn(gbuffer, settings), np.float64)
    if a.shape != tuple(gbuffer.inner_shape):
        raise AssertionError(f"{what}: AO has shape {a.shape}, expected the inner shape "
                             f"{tuple(gbuffer.inner_shape)}")
    if not np.all(np.isfinite(a)):
        raise AssertionError(f"{what}: AO has {int((~np.isfinite(a)).sum())} non-finite "
                             "values")
    return a


def _receivers_mask(gbuffer):
    return np.isfinite(gbuffer.depth[gbuffer.inner])


def _is_plane(gbuffer, rtol=PLANE_RTOL):
    pos = gbuffer.positions()
    fin = np.all(np.isfinite(pos), axis=-1)
    p = pos[fin]
    if len(p) < 3:
        return True
    c = p.mean(axis=0)
    _, sv, vt = np.linalg.svd(p - c, full_matrices=False)
    n = vt[-1]
    resid = np.abs((p - c) @ n).max()
    scale = max(np.abs(p - c).max(), DIVISION_FLOOR)
    return resid <= rtol * scale + 64 * np.finfo(gbuffer.depth.dtype).eps * np.abs(p).max()


def check_plane_unoccluded(ao_fn, gbuffer: GBuffer, settings: Settings, *, tol=AO_ATOL):
    """A plane seen from a camera occludes nothing: ``A <= tol`` at every receiver.

    ``gbuffer`` must hold a plane (:func:`plane_depth`; checked to rounding, so use float64
    depth: float32 rounding makes a plane bumpy at the 1e-7 level, which a dense estimator
    sees). Returns the largest ``A``.

    Exact estimators (dense, the ray-traced reference) give 0 to rounding. A conservative
    proxy sits *above* a tilted plane: one view stores each bin's highest point, and the
    average of those points across a sector's lines lies on the plane only approximately
    (the highest points of neighbouring lines sit at different places along the bin);
    two views store support lines tilted by +-beta, whose intersection lies above the
    plane by a tilt-dependent amount wherever the plane's in-slice slope differs from the
    tilts. The proxy methods therefore need ``tol`` from :data:`PLANE_TOLERANCE`.

    An AO of 0 passes: run :func:`~ssffao.testing.check_known_invariants` with it.
    """
    if not _is_plane(gbuffer):
        raise ValueError("check_plane_unoccluded needs a plane (see plane_depth); this "
                         "buffer's points are not coplanar to rounding")
    a = _ao(ao_fn, gbuffer, settings, "plane")
    rec = _receivers_mask(gbuffer)
    if not rec.any():
        return 0.0
    vals = np.where(rec, a, -np.inf)
    k = int(np.argmax(vals))
    worst = float(vals.flat[k])
    if worst > tol:
        r, c = np.unravel_index(k, a.shape)
        raise AssertionError(
            f"a plane is occluded: A = {worst:.6g} > tol {tol:g} at inner pixel ({r}, {c}) "
            f"({int((vals > tol).sum())} of {int(rec.sum())} receivers above tol); "
            f"camera {gbuffer.camera}, settings {settings}")
    return worst


def check_scale_invariance(ao_fn, gbuffer: GBuffer, settings: Settings, factor: float, *,
                           tol=AO_ATOL):
    """Scaling the scene about the camera by ``factor`` -- depth, falloff radius and (for
    orthographic cameras) the pixel size together -- leaves ``A`` unchanged within ``tol``
    (absolute; ``A`` is in ``[0, 1]``). Returns the largest difference.

    An AO of 0, or any constant, passes: run
    :func:`~ssffao.testing.check_known_invariants` with it."""
    a0 = _ao(ao_fn, gbuffer, settings, "unscaled")
    a1 = _ao(ao_fn, scaled_gbuffer(gbuffer, factor), scaled_settings(settings, factor),
             f"scaled by {factor:g}")
    return check_close(a1, a0, atol=tol, mask=_receivers_mask(gbuffer),
                       what=f"AO of the scene scaled by {factor:g} vs unscaled")


def check_monotone_heightfield(ao_fn, gbuffer: GBuffer, settings: Settings, raised_depth, *,
                               tol=AO_ATOL):
    """Raising the height field (moving some pixels toward the camera: ``raised_depth <=
    depth``, same sky) never lowers ``A`` of a receiver whose own depth is unchanged.

    Both buffers get the original buffer's normals (a reconstructed normal would change
    with its neighbours' depth and move the receiver's hemisphere). Meaningful for
    ``F = 1`` (see :func:`unit_falloff_settings`): then the solid behind the sheet only
    grows, and with it the occluded part of every hemisphere. Returns the most negative
    ``A_raised - A`` (0 if none is negative).

    An AO of 0, or any constant, passes: run
    :func:`~ssffao.testing.check_known_invariants` with it."""
    d0 = np.asarray(gbuffer.depth, np.float64)
    d1 = np.asarray(raised_depth, np.float64)
    if d1.shape != d0.shape:
        raise ValueError(f"raised depth has shape {d1.shape}, expected {d0.shape}")
    fin = np.isfinite(d0)
    if not np.array_equal(fin, np.isfinite(d1)):
        raise ValueError("raising must keep the sky where it is")
    if np.any(d1[fin] > d0[fin]) or np.any(d1[fin] <= 0):
        raise ValueError("raised depth must satisfy 0 < raised <= depth")
    normals = gbuffer.view_normals()
    g0 = with_normals(gbuffer, d0, normals)
    g1 = with_normals(gbuffer, np.asarray(raised_depth), normals)
    a0 = _ao(ao_fn, g0, settings, "original")
    a1 = _ao(ao_fn, g1, settings, "raised")
    rs, cs = gbuffer.inner
    same = fin[rs, cs] & (d1[rs, cs] == d0[rs, cs])
    drop = np.where(same, a0 - a1, -np.inf)
    if not same.any():
        return 0.0
    k = int(np.argmax(drop))
    worst = float(drop.flat[k])
    if worst > tol:
        r, c = np.unravel_index(k, drop.shape)
        raise AssertionError(
            f"raising the height field lowered A by {worst:.6g} (> tol {tol:g}) at inner "
            f"pixel ({r}, {c}): {a0[r, c]:.9g} -> {a1[r, c]:.9g} "
            f"({int((drop > tol).sum())} of {int(same.sum())} unchanged receivers dropped); "
            f"{int((d1 < d0).sum())} pixels raised")
    return min(0.0, -worst)


def check_transpose(ao_fn, gbuffer: GBuffer, settings: Settings, *, tol=AO_ATOL):
    """Transposing a square buffer with a symmetric camera (``fx = fy`` or ``sx = sy``,
    ``cx = cy``, ``gx = gy``) transposes ``A`` when the ``N`` directions are symmetric under
    transposition (``N`` a multiple of 4). Returns the largest difference.

    Exact for the dense estimator. The proxy methods (``ssffao``, ``mipmap``, ``sparse``)
    agree only on average: a receiver's sweep line is ``floor`` of its across-coordinate,
    which does not commute with the mirror for receivers exactly between two lines
    (``tests/property/test_prop_invariance.py`` bounds their mean difference).

    An AO of 0, a constant, or an image written transposed passes: run
    :func:`~ssffao.testing.check_known_invariants` with it."""
    _check_transposable(gbuffer, settings)
    a = _ao(ao_fn, gbuffer, settings, "original")
    at = _ao(ao_fn, transposed_gbuffer(gbuffer), settings, "transposed")
    return check_close(at, a.T, atol=tol, mask=_receivers_mask(gbuffer).T,
                       what="AO of the transposed buffer vs the transposed AO")


def check_rejects(fn, match: str, exceptions=(ValueError,)):
    """``fn()`` raises one of ``exceptions`` whose message contains ``match``
    (case-insensitive). Returns the message."""
    try:
        fn()
    except exceptions as exc:
        msg = str(exc)
        if match.lower() not in msg.lower():
            raise AssertionError(f"the error {type(exc).__name__}({msg!r}) does not mention "
                                 f"{match!r}") from exc
        return msg
    except Exception as exc:  # noqa: BLE001 - report what came instead
        raise AssertionError(f"expected {' or '.join(e.__name__ for e in exceptions)} "
                             f"mentioning {match!r}, got {type(exc).__name__}: {exc}") from exc
    raise AssertionError(f"expected {' or '.join(e.__name__ for e in exceptions)} "
                         f"mentioning {match!r}; nothing was raised")
