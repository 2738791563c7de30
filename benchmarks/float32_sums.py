"""How much the proxy's running sums lose in float32, and what an offset or a
compensated sum keeps.

    python benchmarks/float32_sums.py                 # prints the markdown section
    python benchmarks/float32_sums.py --write docs/stability.md   # replaces it there

The scene: a 64 x 2048 buffer (2048 sweep lines at the orientation alpha = 0, whose
lines are the rows) of hills, a step and noise with a relief of about 1 unit on top of a
depth offset D (1 .. 1e5 units); a perspective camera with fx = fy = 1800. Its level-0
proxy bins (B0 = 4, one view) are built by the NumPy reference in float64; then the running
sums across lines ``Sigma[i] = sum_{i' < i} S[i']`` of every bin column are taken

* ``float64``: as both implementations do;
* ``float32``: a plain float32 prefix sum (sequential, as one GPU thread per column);
* ``float32 offset``: a plain float32 prefix sum of ``S - S_ref``, ``S_ref`` the column's
  first valid point (one value per column and level, read back when averaging);
* ``float32 Kahan``: a float32 prefix sum with a float32 compensation term stored beside
  it (``Sigma = hi + lo``; twice the memory).

Against an exact sum (np.longdouble, 64-bit significand on x86), each variant's sector
averages ``(Sigma[i + h + 1] - Sigma[i - h]) / (2 h + 1)`` over every line and bin with a
full window, h in {0, 1, 4, 16, 64}: the worst error in the averaged end point's depth
coordinate ``b``, in units of a pixel's footprint at that depth (``D / fx``: what a sample
position can be trusted to); the same at D = 1000 for 512 .. 8192 lines. Then the
reference AO itself (N = 4, rational falloff of radius 2 x relief, the 64 x 48 receivers
in the middle of the 2048 lines: a 1000-row guard band above and below) with each variant
of the sums in place of the float64 ones: the worst per-pixel AO difference against
float64, for the relief of 1 and for a relief of 0.3 D (deep hills and a step: more of
the AO rests on far samples).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ssffao.camera import PerspectiveCamera
from ssffao.gbuffer import GBuffer
from ssffao.reference import combine as rcombine
from ssffao.reference import proxy as rproxy
from ssffao.settings import Settings

from _docs import replace_section  # benchmarks/, the script's folder

H, W = 2048, 64
FX = 1800.0
B0 = 4
OFFSETS = (1.0, 10.0, 1e2, 1e3, 1e4, 1e5)
LINES = (512, 2048, 8192)
RELIEF = 0.3          # the AO table's second scene: relief 0.3 D (hills, a step)
HALF_WIDTHS = (0, 1, 4, 16, 64)
VARIANTS = ("float64", "float32", "float32 offset", "float32 Kahan")
GUARD_ROWS = 1000

BEGIN = "<!-- float32_sums: begin -->"
END = "<!-- float32_sums: end -->"


def scene(offset, relief=1.0, seed=0, h=H):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:W].astype(float)
    hills = 0.4 * np.sin(x / 7.0) * np.cos(y / 23.0) + 0.2 * np.sin((x + y) / 41.0)
    step = np.where(x > 32 + 8 * np.sin(y / 50.0), 0.5, 0.0)
    return offset + relief * (hills + step + 0.1 * rng.random((h, W)))


def camera(h=H):
    return PerspectiveCamera(FX, FX, W / 2, h / 2)


def _prefix(pts, valid, variant):
    """Running sums ``(nl + 1, nb, 2)`` as float64 arrays holding what ``variant`` would
    have stored (a bin without data adds 0)."""
    p = np.where(valid[..., None], pts, 0.0)
    nl = p.shape[0]
    out = np.zeros((nl + 1,) + p.shape[1:])
    if variant == "float64":
        out[1:] = np.cumsum(p, axis=0)
    elif variant == "exact":
        out = np.zeros((nl + 1,) + p.shape[1:], np.longdouble)
        out[1:] = np.cumsum(p.astype(np.longdouble), axis=0)
    elif variant == "float32":
        out[1:] = np.cumsum(p.astype(np.float32), axis=0, dtype=np.float32)
    elif variant == "float32 offset":
        first = np.argmax(valid, axis=0)
        ref = np.take_along_axis(pts, first[None, :, None], axis=0)[0].astype(np.float32)
        q = np.where(valid[..., None], p.astype(np.float32) - ref[None], np.float32(0))
        s = np.cumsum(q, axis=0, dtype=np.float32).astype(np.float64)
        counts = np.cumsum(valid, axis=0)[..., None]
        # the average adds ref back: (s1 - s0) / n + ref, the same as these sums' difference
        out[1:] = s + counts * ref.astype(np.float64)[None]
    elif variant == "float32 Kahan":
        hi = np.zeros(p.shape[1:], np.float32)
        lo = np.zeros(p.shape[1:], np.float32)
        p32 = p.astype(np.float32)
        for i in range(nl):
            y = p32[i] - lo
            t = hi + y
            lo = (t - hi) - y
            hi = t
            out[i + 1] = hi.astype(np.float64) - lo.astype(np.float64)
    else:
        raise ValueError(variant)
    return out


def sum_errors(offset, h=H):
    """Worst error of each variant's sector averages (``b``), in pixel footprints, on a
    buffer of ``h`` rows (sweep lines)."""
    g = GBuffer(scene(offset, h=h), camera(h))
    grid = rproxy.sweep_grid(g.shape, 0.0)
    a, b, v = rproxy.line_samples(g, grid)
    lvl = rproxy.proxy_bins(a, b, v, grid, B0)
    exact = _prefix(lvl.points, lvl.valid, "exact")
    foot = offset / FX
    nl = lvl.valid.shape[0]
    out = {}
    for variant in VARIANTS:
        s = _prefix(lvl.points, lvl.valid, variant)
        worst = 0.0
        for h in HALF_WIDTHS:
            i = np.arange(h, nl - h)
            n = 2 * h + 1
            avg = (s[i + h + 1, :, 1] - s[i - h, :, 1]) / n
            ref = (exact[i + h + 1, :, 1] - exact[i - h, :, 1]) / n
            worst = max(worst, float(np.max(np.abs(avg - ref.astype(np.float64)))))
        out[variant] = worst / foot
    return out, nl


def ao_errors(offset, relief=1.0):
    """Worst per-pixel AO difference of each variant against float64 sums."""
    g = GBuffer(scene(offset, relief), camera(), 0, GUARD_ROWS)
    s = Settings(directions=4, b0=B0, near_radius=4.0, radius=2.0 * relief)
    original = rproxy.running_sums
    results = {}
    try:
        for variant in VARIANTS:
            def patched(level, variant=variant):
                level = original(level)
                level.sums = _prefix(level.points, level.valid, variant)
                return level
            rproxy.running_sums = patched
            results[variant] = rcombine.ambient_obscurance(g, s).obscurance
    finally:
        rproxy.running_sums = original
    return {v: float(np.max(np.abs(results[v] - results["float64"]))) for v in VARIANTS}


def section(quick=False):
    t0 = time.perf_counter()
    offsets = OFFSETS[::2] if quick else OFFSETS
    rows_sum = [(d, sum_errors(d)[0]) for d in offsets]
    rows_lines = [(h, sum_errors(1e3, h)[0]) for h in LINES]
    rows_ao = [(f"{d:g}", "1", ao_errors(d)) for d in offsets]
    rows_ao += [(f"{d:g}", f"{RELIEF * d:g}", ao_errors(d, RELIEF * d))
                for d in (offsets[1], offsets[-1])]
    head = "| " + " | ".join(VARIANTS) + " |"
    rule = "|---|" + "---|" * len(VARIANTS)
    lines = [BEGIN, "",
             f"Measured by `python benchmarks/float32_sums.py` ({time.perf_counter() - t0:.0f}"
             " s). Worst error of the sector averages' depth coordinate `b`, in pixel "
             "footprints at that depth (D / fx, fx = 1800), over every line, bin and "
             "half-width h in {" + ", ".join(map(str, HALF_WIDTHS)) + "}; "
             f"{H} sweep lines, relief ~1 on a depth offset D:", "",
             "| depth offset D " + head, rule]
    for d, err in rows_sum:
        lines.append(f"| {d:g} | " + " | ".join(f"{err[v]:.2g}" for v in VARIANTS) + " |")
    lines += ["", "The same against the number of sweep lines (D = 1000):", "",
              "| sweep lines " + head, rule]
    for h, err in rows_lines:
        lines.append(f"| {h} | " + " | ".join(f"{err[v]:.2g}" for v in VARIANTS) + " |")
    lines += ["", "Worst per-pixel AO difference against float64 sums (the NumPy reference "
              f"with each variant's sums in place; {H} lines, the 64 x 48 receivers "
              "mid-buffer, N = 4, rational falloff of radius 2 x relief):", "",
              "| depth offset D | relief | " + " | ".join(VARIANTS[1:]) + " |",
              "|---|---|" + "---|" * (len(VARIANTS) - 1)]
    for d, rel, err in rows_ao:
        lines.append(f"| {d} | {rel} | " + " | ".join(f"{err[v]:.2g}" for v in VARIANTS[1:])
                     + " |")
    lines += ["", END]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", metavar="MD", help="replace the section in this file")
    ap.add_argument("--quick", action="store_true", help="every other offset")
    args = ap.parse_args()
    text = section(args.quick)
    if args.write:
        replace_section(args.write, BEGIN, END, text)
    else:
        print(text)


if __name__ == "__main__":
    main()
