"""How wide a guard band the error budget needs.

    python benchmarks/guard_band.py > docs/guard_band.md
    python benchmarks/guard_band.py --size 320x180 --rays 1024 --scenes courtyard,sponza

For each scene (the procedural ones, and Sponza when the shared scenes are present),
rendered from its own camera at the inner size with a wide guard band (30% per side):
a screen-space ray-traced reference of the inner image on that wide buffer (its
occluders reach 30% beyond the image on every side), then the buffer cropped to smaller
guard bands, ssffao's AO of the inner image of each crop (fast path, N = 16, B0 = 10,
rational falloff with the scene's radius), and its e_A against the one reference over
the inner non-sky pixels. The "extra" columns are the e_A added by the narrower guard
band (e_A minus the e_A with the 30% band); the border's share of it is what a missing
guard band costs.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from ssffao.api import GuardBandWarning, compute_ao
from ssffao.evaluation import PROCEDURAL_SCENES, cached_reference, scene_gbuffer, scene_names
from ssffao.falloff import make_falloff
from ssffao.gbuffer import GBuffer
from ssffao.metrics import error_summary

WIDE = 0.3
FRACTIONS = (0.0, 0.025, 0.05, 0.1, 0.15, 0.2, WIDE)
# the guard band is wide enough when it adds at most this much e_A (absolute), or this
# share of the e_A with the widest band, whichever is larger
BUDGET_ABS = 0.001
BUDGET_REL = 0.1


def crop(g: GBuffer, gx: int, gy: int) -> GBuffer:
    """``g`` with its guard band cut to ``gx``, ``gy`` per side (same inner image)."""
    dx, dy = g.gx - gx, g.gy - gy
    h, w = g.shape
    rs, cs = slice(dy, h - dy), slice(dx, w - dx)
    return GBuffer(g.depth[rs, cs], g.camera.with_offset(dx, dy), gx, gy, g.normals[rs, cs],
                   g.view_matrix, g.radius)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="160x90")
    ap.add_argument("--rays", type=int, default=1024)
    ap.add_argument("--scenes", default=None)
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))
    scenes = args.scenes.split(",") if args.scenes else \
        list(PROCEDURAL_SCENES) + [s for s in ("sponza",) if s in scene_names()]
    print(__doc__.split("\n\n")[0].strip("\n"))
    print()
    print(f"Inner size {w}x{h}, reference {args.rays} rays per pixel (`python "
          f"benchmarks/guard_band.py --size {args.size} --rays {args.rays}`).")
    print()
    head = " | ".join(f"{100 * f:g}%" for f in FRACTIONS)
    print(f"| scene | e_A with guard {head} |")
    print("|---|" + "---|" * len(FRACTIONS))
    extra_rows, needed = [], []
    for name in scenes:
        wide = scene_gbuffer(name, size=(w, h), guard=WIDE)
        f = make_falloff("rational", wide.radius)
        ref = cached_reference(wide, f, rays=args.rays, seed=0)
        mask = np.isfinite(wide.depth[wide.inner])
        errs = []
        for frac in FRACTIONS:
            gx, gy = round(frac * w), round(frac * h)
            g = crop(wide, gx, gy)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", GuardBandWarning)
                res = compute_ao(g, radius=wide.radius)
            errs.append(error_summary(1 - ref, res.visibility, mask=mask)["e_A"])
        base = errs[-1]
        extra = [e - base for e in errs]
        budget = max(BUDGET_ABS, BUDGET_REL * base)
        ok = next(fr for fr, x in zip(FRACTIONS, extra) if x <= budget)
        needed.append(ok)
        extra_rows.append((name, extra, budget, ok))
        print(f"| {name} (R = {wide.radius:g}) | " +
              " | ".join(f"{100 * e:.2f}%" for e in errs) + " |", flush=True)
    print()
    print(f"Extra e_A against the {100 * WIDE:g}% guard band, and the narrowest band within "
          f"the budget (extra e_A at most {100 * BUDGET_ABS:g} percentage points or "
          f"{100 * BUDGET_REL:g}% of the widest band's e_A, whichever is larger):")
    print()
    print(f"| scene | extra e_A with guard {head} | budget | guard needed |")
    print("|---|" + "---|" * (len(FRACTIONS) + 2))
    for name, extra, budget, ok in extra_rows:
        print(f"| {name} | " + " | ".join(f"{100 * x:+.2f}" for x in extra) +
              f" | {100 * budget:.2f} | {100 * ok:g}% |")
    print()
    print(f"The widest guard band any scene needed: {100 * max(needed):g}% of the inner size "
          "per side (`ssffao.api.GUARD_FRACTION`, the guard band `ssffao render` and "
          "`ssffao.render` use by default and the one `compute_ao` warns about).")


if __name__ == "__main__":
    main()
