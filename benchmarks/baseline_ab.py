"""The speed-up against an earlier commit, measured by alternation: A B B A.

    python benchmarks/baseline_ab.py G.npz RADIUS BASE_TREE [--rounds 2] \
        [--into docs/performance.json]

Each run is a fresh child process (kernels cached, warmed up by one call) of either the
earlier commit's tree (a git worktree) or this one, ours N=16 full and far-only, in the
order base, now, now, base (``--rounds`` times), so that a machine that drifts during the
run biases neither side. The children are those of ``performance.py --baseline``
(``benchmarks/_baseline.py``).
``--into`` adds the result to the performance benchmark's JSON (then
``python benchmarks/performance.py --rewrite`` renders it)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from _baseline import Case, commit_of, time_tree  # benchmarks/, the script's folder

ROOT = Path(__file__).resolve().parents[1]
CASES = [Case("ours N=16", {"directions": 16}),
         Case("ours N=16 far-only", {"directions": 16, "far_only": True})]
ORDER = ("base", "now", "now", "base")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gbuffer", help="the G-buffer (.npz) to time")
    ap.add_argument("radius", type=float, help="the falloff radius")
    ap.add_argument("base_tree", help="a git worktree of the commit to compare against")
    ap.add_argument("--into", default=None,
                    help="the performance JSON to add the result to (baseline_alternating)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="how many times to run the order base, now, now, base")
    ap.add_argument("--base-cache", default=None,
                    help="kernel cache of the base tree (default BASE_TREE/.numba-cache)")
    args = ap.parse_args(argv)
    base = Path(args.base_tree).resolve()
    caches = {"base": Path(args.base_cache) if args.base_cache else base / ".numba-cache",
              "now": None}
    trees = {"base": base, "now": ROOT}
    res = {"base": [], "now": []}
    for name in ORDER * max(1, args.rounds):
        out = time_tree(trees[name], args.gbuffer, args.radius, CASES, cache_dir=caches[name])
        row = {"module": out["module"]}
        row.update((k, v["runs_s"][0]) for k, v in out["cases"].items())
        row["peak_rss_mb"] = out["peak_rss_mb"]
        res[name].append(row)
        print(name, row, file=sys.stderr, flush=True)
    res["commit"] = commit_of(base)
    print(json.dumps(res))
    if args.into:
        from ssffao.io import atomic_write_text
        doc = json.loads(Path(args.into).read_text())
        doc["baseline_alternating"] = res
        atomic_write_text(args.into, json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
