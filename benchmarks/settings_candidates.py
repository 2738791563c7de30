"""Ours N=16 at one setting changed at a time, against the ray-traced ground truth.

    python benchmarks/settings_candidates.py sibenik linear
    python benchmarks/settings_candidates.py sponza rational --size 1280x720

For a scene (a procedural one, or ``sponza``, ``sibenik``, ... when ``../shared/scenes``
is there) and a falloff: the benchmark's ground truth (4096 rays x 2 seeds on 4096
receivers, :func:`ssffao.bench.truth.ground_truth`, cached), then ours N=16 with the
defaults and with each candidate setting of ``CANDIDATES``, and sparse N=16: e_A and
e<5% in %, the bias (mean ``A - A_true`` in points: positive = too dark) and the wall
time of the one frame (a single run: not a timing to compare on a busy machine).
docs/benchmarks.md ("Candidates for the linear falloff's two misses") has a run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ssffao.bench.truth import ground_truth
from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.settings import Settings

CANDIDATES = [("defaults", {}), ("lod_split 1.1", {"lod_split": 1.1}),
              ("lod_split 1.05", {"lod_split": 1.05}), ("near_radius 24", {"near_radius": 24.0}),
              ("far_spacing 0.8", {"far_spacing": 0.8}), ("sector_scale 0.5", {"sector_scale": 0.5})]


def _errors(g, truth, settings, method="ssffao"):
    t0 = time.perf_counter()
    res = ambient_obscurance(g, settings, method=method)
    seconds = time.perf_counter() - t0
    a = res.obscurance[truth.rows, truth.cols]
    e = np.abs(a - truth.values)
    return 100 * e.mean(), 100 * (e < 0.05).mean(), 100 * (a - truth.values).mean(), seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("falloff", choices=["rational", "linear", "smoothstep", "exponential",
                                        "constant"])
    ap.add_argument("--size", default="1280x720")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))
    g = scene_gbuffer(args.scene, size=(w, h))
    base = dict(radius=g.radius, falloff=args.falloff, directions=16)
    truth = ground_truth(g, Settings(**base).falloff_fn)
    print(f"{args.scene} {w}x{h} {args.falloff} (R={g.radius:g}); ground truth noise "
          f"{100 * truth.noise:.3f}%", flush=True)
    rows = [(name, Settings(**{**base, **kw}), "ssffao") for name, kw in CANDIDATES]
    rows.append(("sparse N=16", Settings(**base), "sparse"))
    for name, s, method in rows:
        e_a, e5, bias, sec = _errors(g, truth, s, method)
        print(f"  {name:18s} e_A {e_a:.3f}%  e<5% {e5:.2f}%  bias {bias:+.3f}  {sec:.1f} s",
              flush=True)


if __name__ == "__main__":
    main()
