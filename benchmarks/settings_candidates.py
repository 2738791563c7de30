"""Ours N=16 at one setting changed at a time, against the ray-traced ground truth.

    python benchmarks/settings_candidates.py sibenik linear
    python benchmarks/settings_candidates.py sponza rational --size 1280x720

For a scene (a procedural one, or ``sponza``, ``sibenik``, ... when ``../shared/scenes``
is there) and a falloff: the benchmark's ground truth (4096 rays x 2 seeds on 4096
receivers, :func:`ssffao.bench.truth.ground_truth`, cached), then ours N=16 with the
defaults and with each candidate setting of ``CANDIDATES``, and sparse N=16: e_A and
e<5% in %, the bias (mean ``A - A_true`` in points: positive = too dark) and the wall
time of the one frame (a single run: not a timing to compare on a busy machine).
docs/benchmarks.md ("The defaults of 2026-12-25", and the candidates before them) has
runs. Mipmap and sparse share ``b0``, the near field and the level schedule with ours, so
``--baselines`` also runs sparse with each candidate that it reads, the fair comparison.
``--where PNG`` also maps the receivers where ours and sparse differ most; ``--time ROUNDS``
times the candidates in turn instead (process CPU time, no ground truth).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ssffao.bench.truth import ground_truth
from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.metrics import error_summary
from ssffao.settings import Settings

from _baseline import in_turn  # benchmarks/, the script's folder

CANDIDATES = [("defaults", {}), ("b0 10, far_spacing 1", {"b0": 10, "far_spacing": 1.0}),
              ("b0 10", {"b0": 10}), ("far_spacing 1", {"far_spacing": 1.0}),
              ("lod_split 1.1", {"lod_split": 1.1}), ("near_radius 24", {"near_radius": 24.0}),
              ("sector_scale 0.5", {"sector_scale": 0.5})]
"""Settings changed one at a time from the defaults; "b0 10, far_spacing 1" is the
defaults until 2026-12-25 (the paper's bins)."""

OURS_ONLY = {"lod_split", "sector_scale"}
"""Settings of the proxy's sector windows and splits, which sparse does not read (its A is
the same bit for bit with or without them): ``--baselines`` does not run sparse again for
a candidate that changes only these."""


def _errors(g, truth, settings, method="ssffao"):
    t0 = time.perf_counter()
    res = ambient_obscurance(g, settings, method=method)
    seconds = time.perf_counter() - t0
    a = res.obscurance[truth.rows, truth.cols]
    err = error_summary(truth.values, a)         # in A: a positive bias is too dark
    return 100 * err["e_A"], 100 * err["e_5"], 100 * err["bias"], seconds, a


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("falloff", choices=["rational", "linear", "smoothstep", "exponential",
                                        "constant"])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--where", default=None, metavar="PNG",
                    help="also write where ours (defaults) and sparse differ: the receivers "
                         "where ours is worse by more than 2 points, red if too dark, orange "
                         "if too bright; blue where it is better by as much")
    ap.add_argument("--baselines", action="store_true",
                    help="also run sparse N=16 with each candidate (not only with the "
                         "defaults): sparse shares b0, the near field and the schedule")
    ap.add_argument("--time", type=int, default=0, metavar="ROUNDS",
                    help="instead of the errors: time the defaults and each candidate in turn "
                         "(forward, then backward), ROUNDS runs each, process CPU time, with "
                         "the frame's far-field and near-field samples per receiver-direction")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))
    g = scene_gbuffer(args.scene, size=(w, h))
    base = dict(radius=g.radius, falloff=args.falloff, directions=16)
    if args.time:
        return time_candidates(g, base, args.time)
    truth = ground_truth(g, Settings(**base).falloff_fn)
    print(f"{args.scene} {w}x{h} {args.falloff} (R={g.radius:g}); ground truth noise "
          f"{100 * truth.noise:.3f}%", flush=True)
    rows = [(name, Settings(**{**base, **kw}), "ssffao") for name, kw in CANDIDATES]
    rows.append(("sparse N=16", Settings(**base), "sparse"))
    if args.baselines:
        rows += [(f"sparse, {name}", Settings(**{**base, **kw}), "sparse")
                 for name, kw in CANDIDATES[1:] if not set(kw) <= OURS_ONLY]
    sampled = {}
    for name, s, method in rows:
        e_a, e5, bias, sec, sampled[name] = _errors(g, truth, s, method)
        print(f"  {name:18s} e_A {e_a:.3f}%  e<5% {e5:.2f}%  bias {bias:+.3f}  {sec:.1f} s",
              flush=True)
    if args.where:
        where_ours_loses(g, truth, sampled["defaults"], sampled["sparse N=16"], args.where)


def time_candidates(g, base, rounds):
    """Ours N=16 with each candidate, run in turn (forward, then backward) ``rounds`` times;
    prints the sums of process CPU time against the defaults' and the work per
    receiver-direction."""
    runs = {name: [] for name, _ in CANDIDATES}
    stats = {}
    # one warm-up loads the kernels: every candidate runs the same compiled code
    ambient_obscurance(g, Settings(**base))
    for name, kw in in_turn(CANDIDATES, rounds):
        c0 = time.process_time()
        res = ambient_obscurance(g, Settings(**{**base, **kw}))
        runs[name].append(time.process_time() - c0)
        stats[name] = res.stats
    ref = sum(runs["defaults"])
    for name, _ in CANDIDATES:
        st = stats[name]
        n = st["receivers"] * base["directions"]
        print(f"  {name:18s} CPU {', '.join(f'{x:.2f}' for x in runs[name])} s: "
              f"{sum(runs[name]) / ref:.3f}x the defaults; per receiver-direction "
              f"{st['near_samples'] / n:.1f} near, {st['far_samples'] / n:.1f} far samples, "
              f"{st['raises'] / n:.2f} raises", flush=True)


def where_ours_loses(g, truth, a_ours, a_sparse, path, margin=0.02):
    """A PNG of the inner image (:func:`ssffao.viz.depth_image`: near light, sky black) with
    a square on each ground-truth receiver where ``|A_ours - A_true|`` and
    ``|A_sparse - A_true|`` differ by more than ``margin``, and the counts of each kind;
    ``a_ours``, ``a_sparse``: the two methods' A at the ground truth's receivers."""
    import imageio.v3 as iio
    from ssffao.viz import depth_image
    err = a_ours - truth.values
    diff = np.abs(err) - np.abs(a_sparse - truth.values)
    img = np.repeat(depth_image(g.depth[g.inner])[..., None], 3, axis=2)
    kinds = {"worse, too dark": ((diff > margin) & (err > 0), (1.0, 0.0, 0.0)),
             "worse, too bright": ((diff > margin) & (err <= 0), (1.0, 0.6, 0.0)),
             "better": (diff < -margin, (0.0, 0.3, 1.0))}
    for mask, colour in kinds.values():
        for r, c in zip(truth.rows[mask], truth.cols[mask]):
            img[max(r - 3, 0):r + 4, max(c - 3, 0):c + 4] = colour
    iio.imwrite(path, (255 * img).astype(np.uint8))
    worse = diff > margin
    print(f"  ours against sparse, of {len(err)} receivers (margin {100 * margin:g} points): "
          + ", ".join(f"{k} {int(m.sum())}" for k, (m, _) in kinds.items())
          + f"; where ours is worse, mean A - A_true: ours {100 * err[worse].mean():+.2f}, "
          f"sparse {100 * (a_sparse - truth.values)[worse].mean():+.2f} points; wrote {path}")


if __name__ == "__main__":
    main()
