"""Stage checks: the proxy, its running sums, the sector average and the slice weights
of an implementation, checked against brute-force definitions. They take duck-typed
containers with the attributes of :class:`ssffao.reference.proxy.ProxyLevel` /
``Proxy``, so a port copies its buffers into NumPy arrays of those shapes."""

from __future__ import annotations

import math

import numpy as np

from ..constants import DIVISION_FLOOR, STAGE_RTOL
from .checks import check_close


def _bins_of(level, m0, n_steps):
    """Bin index (array index into ``level``) of each step column."""
    steps = m0 + np.arange(n_steps)
    return steps // int(level.size) - int(level.k0)


def _scatter_extreme(values, valid, bins, n_bins, fn, fill):
    """Per line and bin, ``fn`` (np.minimum / np.maximum) over valid samples."""
    nl = values.shape[0]
    out = np.full((nl, n_bins), fill, np.float64)
    ok = (bins >= 0) & (bins < n_bins)
    if not ok.all():
        raise AssertionError(f"sample columns fall outside the level's bins "
                             f"({int((~ok).sum())} columns; k0 or n_bins wrong)")
    rows = np.broadcast_to(np.arange(nl)[:, None], values.shape)
    cols = np.broadcast_to(bins[None, :], values.shape)
    fn.at(out, (rows[valid], cols[valid]), values[valid])
    return out


def check_proxy_conservative(proxy, samples, *, tilt_deg: float = 15.0, rtol: float = STAGE_RTOL,
                             tight: bool = True):
    """The proxy is conservative: every bin of every LOD level is at least as high as
    every valid sample it covers, and each coarser bin at least as high as the finer bins
    it covers.

    ``proxy``: ``.grid.m0`` (first step) and ``.levels`` (level ``l``: ``points (n_lines,
    n_bins, 2)``, ``valid``, ``k0``, ``size`` = steps per bin, ``support`` for two views or
    None); ``samples = (a, b, valid)`` of the same grid, ``(n_lines, n_steps)`` (the
    output of ``line_samples``).

    One view: ``points[..., 1]`` (``b``, the in-plane depth: smaller is higher) is at most
    every covered sample's ``b``. Two views (``support`` present): each support value
    ``m_+-`` is at least ``+-a sin(beta) - b cos(beta)`` of every covered sample, and the
    end point is the support lines' intersection. ``valid`` is set exactly where a bin
    covers a valid sample. With ``tight`` the bounds must also be attained (the highest
    point is a sample of the bin; the support values are maxima). ``rtol`` is relative to
    the largest ``|a|, |b|``. Returns the number of bins checked.
    """
    a, b, valid = (np.asarray(x) for x in samples)
    valid = valid.astype(bool)
    m0 = int(proxy.grid.m0)
    n_steps = a.shape[1]
    scale = float(max(np.abs(a[valid]).max(initial=0.0), np.abs(b[valid]).max(initial=0.0),
                      DIVISION_FLOOR))
    tol = rtol * scale
    beta = math.radians(tilt_deg)
    sb, cb = math.sin(beta), math.cos(beta)
    checked = 0
    prev = None
    for lv in proxy.levels:
        pts = np.asarray(lv.points, np.float64)
        vb = np.asarray(lv.valid, bool)
        nl, nb = vb.shape
        name = f"level {lv.level if hasattr(lv, 'level') else '?'} (bins of {lv.size})"
        if pts.shape != (nl, nb, 2) or nl != a.shape[0]:
            raise AssertionError(f"{name}: points shape {pts.shape}, valid {vb.shape}, "
                                 f"samples {a.shape}")
        bins = _bins_of(lv, m0, n_steps)
        any_valid = _scatter_extreme(np.ones(a.shape), valid, bins, nb, np.maximum, 0.0) > 0
        if not np.array_equal(any_valid, vb):
            bad = np.argwhere(any_valid != vb)[0]
            raise AssertionError(f"{name}: bin valid flag wrong at line {bad[0]}, bin "
                                 f"{bad[1]}: {bool(vb[tuple(bad)])}, expected "
                                 f"{bool(any_valid[tuple(bad)])}")
        if lv.support is None:
            bmin = _scatter_extreme(b, valid, bins, nb, np.minimum, np.inf)
            over = np.where(vb, pts[..., 1] - bmin, -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(
                    f"{name}: not conservative at line {i}, bin {k}: stored b = "
                    f"{pts[i, k, 1]!r} is below (lower than) the highest covered sample "
                    f"b = {bmin[i, k]!r}")
            if tight:
                # the stored point is one of the bin's samples
                hit = np.zeros((nl, nb), bool)
                for j in range(n_steps):
                    k = bins[j]
                    same = (valid[:, j] & (np.abs(a[:, j] - pts[:, k, 0]) <= tol)
                            & (np.abs(b[:, j] - pts[:, k, 1]) <= tol))
                    hit[:, k] |= same
                miss = vb & ~hit
                if miss.any():
                    i, k = np.argwhere(miss)[0]
                    raise AssertionError(
                        f"{name}: the stored point {tuple(pts[i, k])} of line {i}, bin {k} "
                        f"is not a sample of the bin (highest sample b = {bmin[i, k]!r})")
            if prev is not None and prev.support is None:
                _check_lod_pair(prev, lv, tol, name, tight)
        else:
            sup = np.asarray(lv.support, np.float64)
            for sgn, col, label in ((1.0, 0, "m+"), (-1.0, 1, "m-")):
                proj = sgn * a * sb - b * cb
                pmax = _scatter_extreme(proj, valid, bins, nb, np.maximum, -np.inf)
                under = np.where(vb, pmax - sup[..., col], -np.inf)
                if np.any(under > tol):
                    i, k = np.unravel_index(int(np.argmax(under)), under.shape)
                    raise AssertionError(
                        f"{name}: support {label} not conservative at line {i}, bin {k}: "
                        f"{sup[i, k, col]!r} < sample projection {pmax[i, k]!r}")
                if tight:
                    above = np.where(vb, sup[..., col] - pmax, -np.inf)
                    if np.any(above > tol):
                        i, k = np.unravel_index(int(np.argmax(above)), above.shape)
                        raise AssertionError(
                            f"{name}: support {label} at line {i}, bin {k} is {sup[i, k, col]!r}, "
                            f"above the largest sample projection {pmax[i, k]!r}")
            mp, mm = sup[..., 0], sup[..., 1]
            sa_ = (mp - mm) / (2 * sb)
            sb_ = -(mp + mm) / (2 * cb)
            check_close(np.where(vb, pts[..., 0], 0), np.where(vb, sa_, 0), atol=tol,
                        what=f"{name}: end point a vs the support lines' intersection")
            check_close(np.where(vb, pts[..., 1], 0), np.where(vb, sb_, 0), atol=tol,
                        what=f"{name}: end point b vs the support lines' intersection")
            bmin = _scatter_extreme(b, valid, bins, nb, np.minimum, np.inf)
            over = np.where(vb, pts[..., 1] - bmin, -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(f"{name}: end point b = {pts[i, k, 1]!r} of line {i}, "
                                     f"bin {k} is below the highest sample {bmin[i, k]!r}")
            if prev is not None and prev.support is not None:
                _check_lod_pair(prev, lv, tol, name, tight)
        checked += int(vb.sum())
        prev = lv
    return checked


def _check_lod_pair(fine, coarse, tol, name, tight):
    """A coarse bin is at least as high as the two fine bins it covers (supports >=)."""
    nl, nb = coarse.valid.shape
    nf = fine.valid.shape[1]
    off = int(fine.k0) - 2 * int(coarse.k0)
    if int(coarse.k0) != int(fine.k0) // 2 or int(coarse.size) != 2 * int(fine.size):
        raise AssertionError(f"{name}: k0 {coarse.k0} / size {coarse.size} do not halve the "
                             f"finer level's k0 {fine.k0} / size {fine.size}")
    children = [np.arange(nb) * 2 + c - off for c in range(2)]
    fv = np.asarray(fine.valid, bool)
    fp = np.asarray(fine.points, np.float64)
    cv = np.asarray(coarse.valid, bool)
    cp = np.asarray(coarse.points, np.float64)
    any_child = np.zeros((nl, nb), bool)
    for ch in children:
        inside = (ch >= 0) & (ch < nf)
        chc = np.clip(ch, 0, nf - 1)
        cvalid = fv[:, chc] & inside[None, :]
        any_child |= cvalid
        if fine.support is None:
            over = np.where(cvalid & cv, cp[..., 1] - fp[:, chc, 1], -np.inf)
            if np.any(over > tol):
                i, k = np.unravel_index(int(np.argmax(over)), over.shape)
                raise AssertionError(f"{name}: bin {k} of line {i} (b = {cp[i, k, 1]!r}) is "
                                     f"lower than a finer bin it covers ({fp[i, chc[k], 1]!r})")
        else:
            fs = np.asarray(fine.support, np.float64)
            cs = np.asarray(coarse.support, np.float64)
            under = np.where((cvalid & cv)[..., None], fs[:, chc] - cs, -np.inf)
            if np.any(under > tol):
                i, k, s = np.unravel_index(int(np.argmax(under)), under.shape)
                raise AssertionError(f"{name}: support {s} of line {i}, bin {k} "
                                     f"({cs[i, k, s]!r}) is below a finer bin's "
                                     f"({fs[i, chc[k], s]!r})")
    if not np.array_equal(any_child, cv):
        i, k = np.argwhere(any_child != cv)[0]
        raise AssertionError(f"{name}: valid flag of line {i}, bin {k} is {bool(cv[i, k])}, "
                             f"but its finer bins say {bool(any_child[i, k])}")
    if tight and fine.support is None:
        hit = np.zeros((nl, nb), bool)
        for ch in children:
            inside = (ch >= 0) & (ch < nf)
            chc = np.clip(ch, 0, nf - 1)
            hit |= (fv[:, chc] & inside[None, :]
                    & np.all(np.abs(fp[:, chc] - cp) <= tol, axis=-1))
        miss = cv & ~hit
        if miss.any():
            i, k = np.argwhere(miss)[0]
            raise AssertionError(f"{name}: the point of line {i}, bin {k} is neither of the "
                                 "finer bins' points")


def check_running_sums(level, *, rtol: float = STAGE_RTOL):
    """The running sums of a level (``sums (n_lines + 1, n_bins, 2)``, ``counts (n_lines
    + 1, n_bins)``) give, for every window of lines ``[i0, i1)`` and every bin, the sum of
    the per-line end points (lines without data add 0) and the count of lines with data;
    where every line has data, ``(sums[i1] - sums[i0]) / (i1 - i0)`` is the mean of the
    per-line values. Tolerance: ``rtol`` times the largest partial sum of ``|value|``.
    Returns the largest error found."""
    pts = np.asarray(level.points, np.float64)
    vb = np.asarray(level.valid, bool)
    sums = np.asarray(level.sums, np.float64)
    counts = np.asarray(level.counts)
    nl, nb = vb.shape
    if sums.shape != (nl + 1, nb, 2) or counts.shape != (nl + 1, nb):
        raise AssertionError(f"running sums have shapes {sums.shape}, {counts.shape}; "
                             f"expected {(nl + 1, nb, 2)}, {(nl + 1, nb)}")
    if np.any(sums[0] != 0) or np.any(counts[0] != 0):
        raise AssertionError("running sums must start at 0 (row 0)")
    vals = np.where(vb[..., None], pts, 0.0)
    absum = np.abs(vals).sum(axis=0).max(initial=0.0)
    tol = rtol * max(absum, DIVISION_FLOOR) + DIVISION_FLOOR
    i0, i1 = np.triu_indices(nl + 1, k=1)
    csum = np.concatenate([np.zeros((1, nb, 2)), np.cumsum(vals, axis=0)])
    ccnt = np.concatenate([np.zeros((1, nb), np.int64), np.cumsum(vb, axis=0)])
    exp_cnt = ccnt[i1] - ccnt[i0]
    got_cnt = counts[i1] - counts[i0]
    if not np.array_equal(exp_cnt, got_cnt):
        w, k = np.argwhere(exp_cnt != got_cnt)[0]
        raise AssertionError(f"counts over lines [{i0[w]}, {i1[w]}) of bin {k}: "
                             f"{got_cnt[w, k]}, expected {exp_cnt[w, k]}")
    got = sums[i1] - sums[i0]
    exp = csum[i1] - csum[i0]
    worst = check_close(got, exp, atol=tol,
                        what="running-sum window sums vs the sum of the per-line values")
    full = exp_cnt == (i1 - i0)[:, None]
    if full.any():
        n = (i1 - i0)[:, None, None].astype(np.float64)
        # the mean computed directly, line by line, for the full windows
        mean_direct = np.zeros_like(got)
        for w in range(len(i0)):
            mean_direct[w] = vals[i0[w]:i1[w]].mean(axis=0)
        worst = max(worst, check_close(
            got / n, mean_direct, atol=tol, mask=np.broadcast_to(full[..., None], got.shape),
            what="running-sum average vs the mean of the per-line values"))
    return worst


def check_sector_average(sector_average, level, lines, bins, half_widths, *,
                         rtol: float = STAGE_RTOL):
    """``sector_average(level, lines, bins, half_widths) -> (points (n, 2), ok (n,))``
    against a brute-force mean: the window ``[line - h, line + h]`` with the largest
    ``h <= half_width`` that lies inside the level and whose lines all have data at the
    bin (``ok`` False when even the receiver's own line has none, or the line or bin is
    outside the level). Returns the largest error."""
    pts = np.asarray(level.points, np.float64)
    vb = np.asarray(level.valid, bool)
    nl, nb = vb.shape
    lines = np.asarray(lines, np.int64)
    bins = np.asarray(bins, np.int64)
    hws = np.broadcast_to(np.asarray(half_widths, np.int64), lines.shape)
    got, ok = sector_average(level, lines, bins, hws)
    got = np.asarray(got, np.float64)
    ok = np.asarray(ok, bool)
    exp = np.zeros((len(lines), 2))
    exp_ok = np.zeros(len(lines), bool)
    for q, (li, k, hw) in enumerate(zip(lines, bins, hws)):
        if not (0 <= li < nl and 0 <= k < nb):
            continue
        for h in range(int(hw), -1, -1):
            lo, hi = li - h, li + h + 1
            if lo >= 0 and hi <= nl and vb[lo:hi, k].all():
                exp[q] = pts[lo:hi, k].mean(axis=0)
                exp_ok[q] = True
                break
    if not np.array_equal(ok, exp_ok):
        q = int(np.argmax(ok != exp_ok))
        raise AssertionError(f"sector_average ok = {bool(ok[q])} for line {lines[q]}, bin "
                             f"{bins[q]}, half-width {hws[q]}; expected {bool(exp_ok[q])}")
    scale = max(float(np.abs(pts[vb]).max(initial=0.0)), DIVISION_FLOOR)
    return check_close(np.where(ok[:, None], got, 0.0), exp, atol=rtol * scale,
                       what="sector average vs the brute-force window mean")


def check_slice_weights(weights, *, atol: float = STAGE_RTOL):
    """Azimuthal widths ``W_j`` (``(N, ...)``) are positive and sum to ``2 pi`` at every
    pixel. Returns the largest deviation of the sum."""
    w = np.asarray(weights, np.float64)
    if np.any(~(w > 0)):
        raise AssertionError(f"slice weights must be positive; min {np.nanmin(w)!r}")
    return check_close(w.sum(axis=0), np.full(w.shape[1:], 2 * np.pi), atol=atol,
                       what="sum of the slice weights vs 2 pi")
