"""The far field's march, one receiver at a time against several receivers in lockstep.

The sampling kernel marches each receiver-direction on its own: a chain of dependent
loads (the running sums of a window), a data-dependent branch (the horizon test) and the
schedule's bookkeeping per sample. A GPU marches the receivers of a warp together. This
script measures what that layout buys on a CPU, in Numba, before the sampling kernel is
rewritten around it.

Every variant does the same work on the same data: the packed proxy of real sweep
orientations (:func:`ssffao.fast.proxy.build_packed`) and the receivers' slice frames and
start horizons (``combine._begin``, far-only), for both half-directions of each
orientation. Each marches the far field's schedule (the LOD levels of
:func:`ssffao.fast.schedule.level_run`), reads each bin's sector window from the running
sums as the far march does (:func:`_window`, by :func:`ssffao.fast.proxy.sector_sums`) and
tests and raises the horizon (the test's coefficients and the new horizon's unit vector).
Left out: the split tests of coarse bins, the raise integral and the reach skip. So the
figure is the march's own cost per sample, the part of the far field that even a free
integral leaves (docs/performance.md, "The far field, taken apart").

* ``scalar``: one receiver after another, as ``fast.farfield.far_march`` is written (the
  raise a branch).
* ``lanesW``: ``W`` consecutive receivers in sweep-line order (neighbours on a line, which
  read neighbouring bins) march together, their states in arrays of ``W``. Per step, every
  lane takes its next sample and tests it, the raise as selects (:func:`_raised`). Between
  runs of steps, a scalar loop raises the level of the lanes whose run at their level is
  over; a lane whose march ended idles until the group's last one ends.
* ``splitW``: the same, each step in two loops over the lanes: every lane's window
  (integer work and scalar loads), then every lane's test and raise (floating point with
  selects: the loop LLVM vectorizes, as its square roots and divisions in
  ``vsqrtpd``/``vdivpd`` show).
* ``unrolledW``: ``W`` lanes with each lane's state in local variables (registers, not
  arrays), the lanes' steps written out one after another (generated source); ``W = 1``
  is the scalar march with the raise as selects.

The helpers the kernels share take and return numbers only, never the lanes' arrays:
Numba counts the references of an array at every call of a helper that takes one, even
one it inlines, and a version of ``lanesW`` and ``splitW`` whose helpers took the lanes'
arrays ran at 134-378 ns per sample instead of 38-42.

Where the window's loads would need a gather, LLVM emits none for the CPU this project is
measured on (``znver1``, whose gathers are microcoded), so no variant loads its lanes'
sums as one vector. All variants must agree exactly: the same samples, raises and final
horizon per receiver (checked before timing). They are timed on one thread, alternated in
one process (every variant, then every variant in reverse order, per round), in process
CPU time; ``scalar/it`` is the ratio of the summed times.

    ssffao render --scene shared:sponza --size 1280x720 --out G.npz
    python benchmarks/lockstep_march.py G.npz [--orientations 2] [--rounds 3]
        [--lanes 4,8,16] [--unroll 1,2,4]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numba
import numpy as np

from ssffao.fast.memory import load_i64
from ssffao.fast.proxy import sector_sums
from ssffao.fast.schedule import half_width, level_run, near_end_int

BIG = 1 << 62


_JIT = dict(nogil=True, error_model="numpy")
_INLINE = dict(_JIT, forceinline=True)      # helpers taking no arrays (see the docstring)


@numba.njit(**_JIT)
def _x0(s_p, sigma, near_radius, b0, out):
    """Each receiver's far-field start (``fast.schedule.near_end_int``)."""
    for i in range(s_p.shape[0]):
        out[i] = near_end_int(s_p[i], sigma, near_radius, b0)


@numba.njit(**_INLINE)
def _window(data, off, nbs, k0s, n_lines, hw, sigma, level, size, idx, sp, ln):
    """The sector window of the bin at boundary ``idx`` of ``level`` (bins of ``size``
    steps): ``(sum a, sum b, n)`` as the far march reads it (``far_march``'s
    ``_bin_sums``, by :func:`ssffao.fast.proxy.sector_sums`; ``n = 0``: no data, or the
    bin is outside the level), ``a`` mirrored for ``sigma = -1``."""
    sa, sb, cnt = sector_sums(data, load_i64(off, level), load_i64(nbs, level), n_lines, ln,
                              (idx if sigma > 0 else idx - 1) - load_i64(k0s, level),
                              half_width(sigma * (idx * size - sp) + size / 2.0, hw))
    return -sa if sigma < 0 else sa, sb, cnt


@numba.njit(**_INLINE)
def _raised(sa, sb, cnt, pa, pb, va, vb, ta, tb, ga, gb, p_g, p_t, p_v, hc, hs):
    """The horizon test of the window ``(sa, sb, cnt)`` and its raise as selects:
    ``(up, ga, gb, p_g, hc, hs)``, the test's coefficients and the horizon changed only
    where it passes. A window without data (``cnt = 0``, sums 0) fails the first test."""
    nt = sa * ta + sb * tb - cnt * p_t
    up = nt > 0.0 and sa * ga + sb * gb > cnt * p_g
    nv = sa * va + sb * vb - cnt * p_v
    r = math.sqrt(nv * nv + nt * nt)
    ga = nt * va - nv * ta if up else ga
    gb = nt * vb - nv * tb if up else gb
    hc = nv / r if up else hc
    hs = nt / r if up else hs
    return up, ga, gb, pa * ga + pb * gb, hc, hs


@numba.njit(**_JIT)
def march_scalar(data, off, nbs, k0s, n_lines, n_lev, b0, ratio, hw, sigma,
                 fr, s_p, line, x0, out_n, out_r, out_h):
    """One receiver after another (``far_march`` without splits, integral or reach).

    ``fr``: (n, 8) float64 rows ``(pa, pb, va, vb, ta, tb, hc, hs)``; ``out_n``,
    ``out_r``: samples and raises per receiver; ``out_h``: (n, 2) final horizon."""
    for i in range(s_p.shape[0]):
        pa, pb, va, vb, ta, tb, hc, hs = (fr[i, 0], fr[i, 1], fr[i, 2], fr[i, 3],
                                          fr[i, 4], fr[i, 5], fr[i, 6], fr[i, 7])
        sp = s_p[i]
        ln = line[i]
        ga, gb = hs * va - hc * ta, hs * vb - hc * tb
        p_g = pa * ga + pb * gb
        p_t = pa * ta + pb * tb
        p_v = pa * va + pb * vb
        level = 0
        size = b0
        idx = x0[i] // b0
        n = 0
        raises = 0
        done = False
        while not done:
            run = level_run(idx, size, sigma, sp, ratio) if level + 1 < n_lev else BIG
            k0 = load_i64(k0s, level)
            nb = load_i64(nbs, level)
            for j in range(run):
                kk = (idx if sigma > 0 else idx - 1) - k0
                if kk < 0 or kk >= nb:
                    done = True
                    break
                sa, sb, cnt = _window(data, off, nbs, k0s, n_lines, hw, sigma, level, size,
                                      idx, sp, ln)
                n += 1
                idx += sigma
                if sa * ta + sb * tb > cnt * p_t and sa * ga + sb * gb > cnt * p_g:
                    nv = sa * va + sb * vb - cnt * p_v
                    nt = sa * ta + sb * tb - cnt * p_t
                    ga, gb = nt * va - nv * ta, nt * vb - nv * tb
                    p_g = pa * ga + pb * gb
                    r = math.sqrt(nv * nv + nt * nt)
                    hc, hs = nv / r, nt / r
                    raises += 1
            if not done:
                level += 1
                size <<= 1
                idx >>= 1
        out_n[i] = n
        out_r[i] = raises
        out_h[i, 0] = hc
        out_h[i, 1] = hs


@numba.njit(**_JIT)
def march_lanes(data, off, nbs, k0s, n_lines, n_lev, b0, ratio, hw, sigma,
                fr, s_p, line, x0, out_n, out_r, out_h, W, two_loops):
    """``W`` receivers in lockstep, their states in arrays of ``W``, the raise as selects.

    Same arguments and results as :func:`march_scalar`; ``W``: lanes. Each step is one
    loop over the lanes (each lane's window, then its test and raise) or, with
    ``two_loops``, two: every lane's window (integer work and scalar loads), then every
    lane's test and raise (floating point with selects, which LLVM vectorizes)."""
    n_rec = s_p.shape[0]
    pa = np.zeros(W)
    pb = np.zeros(W)
    va = np.zeros(W)
    vb = np.zeros(W)
    ta = np.zeros(W)
    tb = np.zeros(W)
    hc = np.zeros(W)
    hs = np.zeros(W)
    ga = np.zeros(W)
    gb = np.zeros(W)
    p_g = np.zeros(W)
    p_t = np.zeros(W)
    p_v = np.zeros(W)
    sp = np.zeros(W)
    ln = np.zeros(W, np.int64)
    act = np.zeros(W, np.bool_)
    level = np.zeros(W, np.int64)
    size = np.zeros(W, np.int64)
    idx = np.zeros(W, np.int64)
    run = np.zeros(W, np.int64)
    nb = np.zeros(W, np.int64)
    k0 = np.zeros(W, np.int64)
    cnt_n = np.zeros(W, np.int64)
    cnt_r = np.zeros(W)             # raises (floating point: the vectorized loop adds them)
    wa = np.zeros(W)                # two_loops: each lane's window sums and count
    wb = np.zeros(W)
    wn = np.zeros(W)
    for g in range(0, n_rec, W):
        m = min(W, n_rec - g)
        for j in range(W):
            i = g + j if j < m else g
            pa[j], pb[j], va[j], vb[j] = fr[i, 0], fr[i, 1], fr[i, 2], fr[i, 3]
            ta[j], tb[j], hc[j], hs[j] = fr[i, 4], fr[i, 5], fr[i, 6], fr[i, 7]
            ga[j] = hs[j] * va[j] - hc[j] * ta[j]
            gb[j] = hs[j] * vb[j] - hc[j] * tb[j]
            p_g[j] = pa[j] * ga[j] + pb[j] * gb[j]
            p_t[j] = pa[j] * ta[j] + pb[j] * tb[j]
            p_v[j] = pa[j] * va[j] + pb[j] * vb[j]
            sp[j] = s_p[i]
            ln[j] = line[i]
            act[j] = j < m
            level[j] = 0
            size[j] = b0
            idx[j] = x0[i] // b0
            run[j] = level_run(idx[j], b0, sigma, sp[j], ratio) if n_lev > 1 else BIG
            nb[j] = load_i64(nbs, 0)
            k0[j] = load_i64(k0s, 0)
            cnt_n[j] = 0
            cnt_r[j] = 0.0
        while True:
            # between runs: lanes whose level's run is over rise (scalar)
            steps = BIG
            n_act = 0
            for j in range(W):
                if not act[j]:
                    continue
                while run[j] == 0:
                    level[j] += 1
                    size[j] <<= 1
                    idx[j] >>= 1
                    run[j] = (level_run(idx[j], size[j], sigma, sp[j], ratio)
                              if level[j] + 1 < n_lev else BIG)
                    nb[j] = load_i64(nbs, level[j])
                    k0[j] = load_i64(k0s, level[j])
                steps = min(steps, run[j])
                n_act += 1
            if n_act == 0:
                break
            for t in range(steps):
                alive = 0
                for j in range(W):
                    kk = (idx[j] if sigma > 0 else idx[j] - 1) - k0[j]
                    act[j] = act[j] and kk >= 0 and kk < nb[j]
                    # an ended lane stays at the bin outside its level where it ended: its
                    # window has no data (n = 0, sums 0), which raises nothing
                    sa, sb, cnt = _window(data, off, nbs, k0s, n_lines, hw, sigma, level[j],
                                          size[j], idx[j], sp[j], ln[j])
                    if two_loops:
                        wa[j], wb[j], wn[j] = sa, sb, cnt
                    else:
                        up, ga[j], gb[j], p_g[j], hc[j], hs[j] = _raised(
                            sa, sb, cnt, pa[j], pb[j], va[j], vb[j], ta[j], tb[j], ga[j],
                            gb[j], p_g[j], p_t[j], p_v[j], hc[j], hs[j])
                        cnt_r[j] += 1.0 if up else 0.0
                    cnt_n[j] += 1 if act[j] else 0
                    idx[j] += sigma if act[j] else 0
                    run[j] -= 1
                    alive += 1 if act[j] else 0
                if two_loops:
                    for j in range(W):
                        up, ga[j], gb[j], p_g[j], hc[j], hs[j] = _raised(
                            wa[j], wb[j], wn[j], pa[j], pb[j], va[j], vb[j], ta[j], tb[j],
                            ga[j], gb[j], p_g[j], p_t[j], p_v[j], hc[j], hs[j])
                        cnt_r[j] += 1.0 if up else 0.0
                if alive == 0:
                    break
        for j in range(m):
            out_n[g + j] = cnt_n[j]
            out_r[g + j] = int(cnt_r[j])
            out_h[g + j, 0] = hc[j]
            out_h[g + j, 1] = hs[j]


def _unrolled_source(W):
    """Source of :func:`march_unrolled` for ``W`` lanes: each lane's state in local
    variables (``pa_0``, ``pa_1``, ...), the lanes' steps written out one after another."""
    def lane(j, text):
        return "\n".join(line.replace("@", f"_{j}") for line in text.strip("\n").split("\n"))

    init = """
        i@ = g + {j} if {j} < m else g
        pa@, pb@, va@, vb@ = fr[i@, 0], fr[i@, 1], fr[i@, 2], fr[i@, 3]
        ta@, tb@, hc@, hs@ = fr[i@, 4], fr[i@, 5], fr[i@, 6], fr[i@, 7]
        ga@ = hs@ * va@ - hc@ * ta@
        gb@ = hs@ * vb@ - hc@ * tb@
        p_g@ = pa@ * ga@ + pb@ * gb@
        p_t@ = pa@ * ta@ + pb@ * tb@
        p_v@ = pa@ * va@ + pb@ * vb@
        sp@ = s_p[i@]
        ln@ = line[i@]
        act@ = {j} < m
        level@ = 0
        size@ = b0
        idx@ = x0[i@] // b0
        run@ = level_run(idx@, b0, sigma, sp@, ratio) if n_lev > 1 else BIG
        nb@ = load_i64(nbs, 0)
        k0@ = load_i64(k0s, 0)
        cn@ = 0
        cr@ = 0"""
    rise = """
            if act@:
                while run@ == 0:
                    level@ += 1
                    size@ <<= 1
                    idx@ >>= 1
                    run@ = (level_run(idx@, size@, sigma, sp@, ratio)
                            if level@ + 1 < n_lev else BIG)
                    nb@ = load_i64(nbs, level@)
                    k0@ = load_i64(k0s, level@)
                steps = min(steps, run@)
                n_act += 1"""
    step = """
                kk@ = (idx@ if sigma > 0 else idx@ - 1) - k0@
                act@ = act@ and kk@ >= 0 and kk@ < nb@
                sa@, sb@, cnt@ = _window(data, off, nbs, k0s, n_lines, hw, sigma, level@,
                                         size@, idx@, sp@, ln@)
                up@, ga@, gb@, p_g@, hc@, hs@ = _raised(
                    sa@, sb@, cnt@, pa@, pb@, va@, vb@, ta@, tb@, ga@, gb@, p_g@, p_t@, p_v@,
                    hc@, hs@)
                cn@ += 1 if act@ else 0
                cr@ += 1 if up@ else 0
                idx@ += sigma if act@ else 0
                run@ -= 1"""
    out = ["def march_unrolled(data, off, nbs, k0s, n_lines, n_lev, b0, ratio, hw, sigma,",
           "                   fr, s_p, line, x0, out_n, out_r, out_h):",
           "    n_rec = s_p.shape[0]",
           f"    for g in range(0, n_rec, {W}):",
           f"        m = min({W}, n_rec - g)"]
    out += [lane(j, init.replace("{j}", str(j))) for j in range(W)]
    out += ["        while True:", "            steps = BIG", "            n_act = 0"]
    out += [lane(j, rise) for j in range(W)]
    out += ["            if n_act == 0:", "                break",
            "            for t in range(steps):"]
    out += [lane(j, step) for j in range(W)]
    out += ["                if not (" + " or ".join(f"act_{j}" for j in range(W)) + "):",
            "                    break"]
    for j in range(W):
        out += [f"        if {j} < m:",
                f"            out_n[g + {j}] = cn_{j}",
                f"            out_r[g + {j}] = cr_{j}",
                f"            out_h[g + {j}, 0] = hc_{j}",
                f"            out_h[g + {j}, 1] = hs_{j}"]
    return "\n".join(out) + "\n"


def march_unrolled(W):
    """The lockstep march of ``W`` lanes with each lane's state in local variables
    (registers, not arrays), compiled from :func:`_unrolled_source`."""
    ns = dict(globals())
    exec(compile(_unrolled_source(W), f"<march_unrolled {W}>", "exec"), ns)
    return numba.njit(**_JIT)(ns["march_unrolled"])


def inputs(gbuffer, settings, n_orient):
    """Per half-direction of ``n_orient`` sweep orientations spread over the half circle:
    the packed proxy's arrays and the receivers' frames, start horizons, ``s_p``, lines
    and far-field starts, as the arguments of the marches (``keep``: what they point
    into)."""
    from ssffao.fast.combine import STATE, _begin, _line_order, frame_constants
    from ssffao.fast.constants import direction_constants, orientation_constants
    from ssffao.fast.proxy import build_packed, sweep_grid
    from ssffao.fast.receivers import receivers
    from ssffao.fast.skips import proxy_ranges
    from ssffao.gbuffer import unit_scale
    from ssffao.reference.slices import directions

    gbuffer, settings = unit_scale(gbuffer, settings)
    rec = receivers(gbuffer)
    rows = np.ascontiguousarray(rec.rows, np.int64)
    cols = np.ascontiguousarray(rec.cols, np.int64)
    ds = np.ascontiguousarray(rec.depth, np.float64)
    nrm = np.ascontiguousarray(rec.normal, np.float64)
    fc = frame_constants(gbuffer, settings, "ssffao")
    mc = fc.mc
    n = settings.directions
    alphas = directions(n)
    order = np.empty(len(rec), np.int64)
    line_of = np.empty(len(rec), np.int64)
    cases = []
    # spread over the half circle, off the axes (k = 0 and N/4 sweep rows and columns)
    for k in sorted({(2 * i + 1) * (n // 2) // (2 * n_orient) for i in range(n_orient)}):
        grid = sweep_grid(gbuffer.shape, alphas[k])
        oc = orientation_constants(gbuffer.camera, mc, alphas[k], grid)
        _line_order(oc.sa_k, oc.ca_k, rows, cols, oc.line0, oc.n_lines, order, line_of)
        mck, m_range = proxy_ranges(fc.cam, mc, oc, grid, gbuffer.depth, rows, cols, ds, nrm,
                                    line_of, settings.skip_sky)
        px, keep = build_packed(gbuffer, settings, grid, mck.n_levels, m_range=m_range, q=fc.q)
        st = np.empty(len(rec), STATE)
        for sense in range(2):
            d, d_keep = direction_constants(gbuffer.camera, settings, k + sense * n // 2,
                                            fc.near_limit, gbuffer.shape[1])
            _begin(mck, fc.cam, d, sense, rows, cols, ds, nrm, order, 0, st, oc)
            fr = np.ascontiguousarray(np.stack(
                [st[f] for f in ("pa", "pb", "va", "vb", "ta", "tb", "hc", "hs")], axis=1))
            s_p = st["s_p"].copy()
            line = st["line"].copy()
            x0 = np.empty(len(rec), np.int64)
            _x0(s_p, d.sigma, mck.near_radius, mck.b0, x0)
            cases.append(dict(
                args=(px.data, px.off, px.nb, px.k0, px.n_lines, px.n_levels, mck.b0,
                      mck.ratio, mck.hw_scale, d.sigma, fr, s_p, line, x0),
                keep=(keep, d_keep)))
    return cases


def run(cases, kernel, extra=()):
    """Process CPU time of ``kernel`` over every case, its outputs per case and the
    number of receiver-directions."""
    n = sum(c["args"][11].shape[0] for c in cases)
    outs = []
    t0 = time.process_time()
    for c in cases:
        m = c["args"][11].shape[0]
        out_n = np.zeros(m, np.int64)
        out_r = np.zeros(m, np.int64)
        out_h = np.zeros((m, 2))
        kernel(*c["args"], out_n, out_r, out_h, *extra)
        outs.append((out_n, out_r, out_h))
    return time.process_time() - t0, outs, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gbuffer", help="a G-buffer .npz (ssffao render)")
    ap.add_argument("--orientations", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3, help="0: check only")
    ap.add_argument("--lanes", default="4,8,16")
    ap.add_argument("--unroll", default="2,4")
    a = ap.parse_args(argv)
    from ssffao.api import default_radius
    from ssffao.gbuffer import load_gbuffer
    from ssffao.settings import Settings

    numba.set_num_threads(1)
    gb = load_gbuffer(a.gbuffer)
    cases = inputs(gb, Settings(far_only=True, radius=default_radius(gb)), a.orientations)
    variants = {"scalar": (march_scalar, ())}
    for W in (int(v) for v in a.lanes.split(",")):
        variants[f"lanes{W}"] = (march_lanes, (W, False))
        variants[f"split{W}"] = (march_lanes, (W, True))
    for W in (int(v) for v in a.unroll.split(",")):
        variants[f"unrolled{W}"] = (march_unrolled(W), ())
    # compile, and check that every variant does exactly the scalar march's work
    _, ref, n_rd = run(cases, march_scalar)
    for name, (kern, extra) in variants.items():
        _, got, _ = run(cases, kern, extra)
        for (rn, rr, rh), (gn, gr, gh) in zip(ref, got):
            assert np.array_equal(rn, gn), f"{name}: samples differ"
            assert np.array_equal(rr, gr), f"{name}: raises differ"
            assert np.array_equal(rh, gh), f"{name}: horizons differ"
    samples = int(sum(o[0].sum() for o in ref))
    raises = int(sum(o[1].sum() for o in ref))
    cpu = numba.config.CPU_NAME or __import__("llvmlite.binding").binding.get_host_cpu_name()
    print(f"{platform.machine()} ({cpu}), {os.cpu_count()} cores, numba {numba.__version__}, "
          "one thread")
    print(f"{a.gbuffer}: {gb.inner_shape[1]}x{gb.inner_shape[0]}, {a.orientations} "
          f"orientations x 2 senses, {n_rd} receiver-directions, {samples} far-field samples "
          f"({samples / n_rd:.1f} each), {raises} raises; every variant's samples, raises and "
          "horizons equal scalar's")
    if a.rounds < 1:
        return
    tot = dict.fromkeys(variants, 0.0)
    best = dict.fromkeys(variants, math.inf)
    for _ in range(a.rounds):
        for name in list(variants) + list(variants)[::-1]:
            kern, extra = variants[name]
            t, _, _ = run(cases, kern, extra)
            tot[name] += t
            best[name] = min(best[name], t)
    print(f"{'variant':10s} {'mean s':>7s} {'best s':>7s} {'ns/sample':>9s} {'scalar/it':>9s}")
    for name in variants:
        print(f"{name:10s} {tot[name] / (2 * a.rounds):7.3f} {best[name]:7.3f} "
              f"{1e9 * best[name] / samples:9.1f} {tot['scalar'] / tot[name]:8.2f}x")


if __name__ == "__main__":
    main()
