"""What a float32 port of the receiver march gives: the scalar reference run in float32.

    python benchmarks/float32_port.py                  # prints the markdown section
    python benchmarks/float32_port.py --write docs/ALGORITHM.md   # replaces it there
    python benchmarks/float32_port.py --quick          # fewer receivers (a smoke test)

A port translates :mod:`ssffao.reference.one_receiver` line by line, and on a GPU it
runs in float32. This script makes that translation mechanically: it compiles the
module's own source again with every ``math.`` function replaced by its NumPy
counterpart and every ``float`` (``float(x)``, ``map(float, ...)``) by ``np.float32``, so
each value the march holds -- the receiver's frame, every sheet and proxy sample as it
is read, the horizon, the clip point, the piece integrals, the running integral -- is a
float32 scalar and every operation on it rounds to float32 (NumPy keeps float32 against
Python scalars).
The constants (``CLIP_EPS``, ``EDGE_EPS``, ``NARROW_SIN``, ...) are the float64 port's,
unchanged, as a literal translation keeps them. What stays float64 is what the module
takes from the vectorised reference: the proxy (its running sums, which is the float32
recipe's advice: float64 or compensated sums), the sweep grid and the slice weights; a
float32 port computing those in float32 adds their rounding (the running sums' share is
measured by ``benchmarks/float32_sums.py``). The same transformation in float64 (the
functions of ``math``, ``float``) reproduces the module's results bit for bit, which the
script checks first.

Per procedural scene (rendered at the size given, 10% guard band, its own radius;
N = 16, default settings otherwise) it runs a random sample of the inner receivers in
both precisions, and every receiver of the golden cases (``ssffao vectors``, their own
settings); it reports the largest, the 99.9th and 99th percentile
and the mean of ``|A_32 - A_64|`` per pixel, the mean difference (a bias), the share of
pixels beyond 1e-4, and the far field's largest difference.
"""

from __future__ import annotations

import argparse
import inspect
import math
import re
import sys
import time
import types

import numpy as np

from ssffao.evaluation import scene_gbuffer
from ssffao.reference import one_receiver
from ssffao.settings import Settings

from _docs import replace_section  # benchmarks/, the script's folder

BEGIN = "<!-- float32_port: begin -->"
END = "<!-- float32_port: end -->"

SCENES = (("courtyard", (160, 90)), ("boxes", (160, 90)), ("terrain", (160, 90)),
          ("colonnade", (160, 90)), ("canyon", (160, 90)))
RECEIVERS = 1500
SEED = 5


class _Float32Math:
    """``math`` for float32 scalars: NumPy's functions keep the dtype of their argument.
    ``floor`` stays ``math.floor`` (an index: an int)."""

    hypot = staticmethod(np.hypot)
    sqrt = staticmethod(np.sqrt)
    atan2 = staticmethod(np.arctan2)
    log = staticmethod(np.log)
    log1p = staticmethod(np.log1p)
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    isfinite = staticmethod(np.isfinite)
    floor = staticmethod(math.floor)
    inf = np.float32(np.inf)
    nan = np.float32(np.nan)
    pi = np.float32(np.pi)


def translated(precision: str) -> types.ModuleType:
    """:mod:`ssffao.reference.one_receiver` compiled again with ``math.`` and ``float(``
    of ``precision`` (``"float32"``; ``"float64"``: ``math`` and ``float`` themselves)."""
    src = inspect.getsource(one_receiver)
    src = re.sub(r"(?<![\w.])math\.", "_M.", src)
    src = re.sub(r"(?<![\w.])float(?!\w)", "_F", src)     # float(x), map(float, ...)
    name = f"ssffao.reference._one_receiver_{precision}"
    mod = types.ModuleType(name)
    mod.__package__ = "ssffao.reference"
    mod.__file__ = one_receiver.__file__
    if precision == "float32":
        mod._M, mod._F = _Float32Math, np.float32     # a function and a dtype
    else:
        mod._M, mod._F = math, float
    sys.modules[name] = mod              # dataclasses look their module up by name
    exec(compile(src, f"<{name}>", "exec"), mod.__dict__)
    return mod


def _receivers(g, count, rng):
    h, w = g.shape
    rows, cols = np.nonzero(np.isfinite(g.depth[g.gy:h - g.gy, g.gx:w - g.gx]))
    if count is None or count >= rows.size:
        pick = np.arange(rows.size)
    else:
        pick = rng.choice(rows.size, size=count, replace=False)
    return [(int(rows[i]) + g.gy, int(cols[i]) + g.gx) for i in pick]


def measure(label, g, s, pix):
    """Both precisions at the receivers ``pix`` of ``(g, s)``; the statistics of
    ``A_32 - A_64`` (and of the far field's)."""
    m64, m32 = translated("float64"), translated("float32")
    proxies = one_receiver.proxies_for(g, s)
    a = np.zeros((3, len(pix), 2))
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        for i, (r, c) in enumerate(pix):
            a[0, i] = one_receiver.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)
            a[1, i] = m64.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)
            a[2, i] = m32.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)
    if not np.array_equal(a[0], a[1]):
        raise SystemExit(f"{label}: the float64 translation differs from the module by "
                         f"{np.abs(a[0] - a[1]).max():.3g}: the transformation is wrong")
    d = a[2] - a[0]
    ad = np.abs(d)
    return {"label": label, "receivers": len(pix), "seconds": time.perf_counter() - t0,
            "mean_A": float(a[0, :, 0].mean()), "max": ad.max(axis=0),
            "p999": np.quantile(ad, 0.999, axis=0), "p99": np.quantile(ad, 0.99, axis=0),
            "mean_abs": ad.mean(axis=0), "bias": d.mean(axis=0),
            "over": float((ad[:, 0] > 1e-4).mean())}


def scene_rows(count, rng):
    for name, size in SCENES:
        g = scene_gbuffer(name, size)
        s = Settings(radius=g.radius)
        yield measure(f"{name} {size[0]}x{size[1]}", g, s, _receivers(g, count, rng))


def golden_rows():
    """Every receiver of every golden case."""
    from ssffao.porting import golden
    for name in golden.CASES:
        g, s = golden.case_inputs(name)
        yield measure(f"golden `{name}`", g, s, _receivers(g, None, None))


def section(quick=False) -> str:
    rng = np.random.default_rng(SEED)
    count = 150 if quick else RECEIVERS
    rows = list(scene_rows(count, rng)) + list(golden_rows())
    out = [BEGIN, "",
           f"Measured by `python benchmarks/float32_port.py` "
           f"({sum(r['seconds'] for r in rows):.0f} s): the scalar reference "
           "(`ssffao.reference.one_receiver`) translated mechanically to float32 "
           "(every value the march holds a float32 scalar, the constants unchanged, the "
           "proxy's running sums float64), against itself in float64. Procedural scenes: "
           "a random sample of inner receivers, N = 16, default settings, each scene's own "
           "radius, 10% guard band; golden cases (`ssffao vectors`): every receiver, the "
           "case's own settings.", "",
           "| input | receivers | mean A | max abs dA | 99.9% | 99% | mean abs dA "
           "| mean dA | share above 1e-4 | far field: max |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['label']} | {r['receivers']} | {r['mean_A']:.3f} "
                   f"| {r['max'][0]:.1e} | {r['p999'][0]:.1e} | {r['p99'][0]:.1e} "
                   f"| {r['mean_abs'][0]:.1e} | {r['bias'][0]:+.1e} | {100 * r['over']:.1f}% "
                   f"| {r['max'][1]:.1e} |")
    out += ["", "Worst over the inputs: "
            f"{max(r['max'][0] for r in rows):.1e} at one pixel, 99th percentile "
            f"{max(r['p99'][0] for r in rows):.1e}, mean abs "
            f"{max(r['mean_abs'][0] for r in rows):.1e}, |mean| "
            f"{max(abs(r['bias'][0]) for r in rows):.1e}.", "", END]
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", metavar="MD", help="replace the section in this file")
    ap.add_argument("--quick", action="store_true", help="150 receivers per scene")
    args = ap.parse_args()
    text = section(args.quick)
    print(text)
    if args.write:
        replace_section(args.write, BEGIN, END, text)


if __name__ == "__main__":
    main()
