"""The speed-up against an earlier commit, measured by alternation: A B B A.

    python benchmarks/baseline_ab.py G.npz RADIUS BASE_TREE [--into docs/performance.json]

Each run is a fresh child process (kernels cached, warmed up by one call) of either the
earlier commit's tree (a git worktree) or this one, ours N=16 full and far-only, in the
order base, now, now, base, so that a machine that drifts during the run biases neither
side. ``--into`` adds the result to the performance benchmark's JSON (then
``python benchmarks/performance.py --rewrite`` renders it)."""
import json, os, subprocess, sys, time
CHILD = r"""
import sys, time, json
import ssffao
from ssffao.gbuffer import load_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
g = load_gbuffer(sys.argv[1])
out = {"module": ssffao.__file__}
for name, kw in [("ours N=16", {}), ("ours N=16 far-only", {"far_only": True})]:
    s = Settings(radius=float(sys.argv[2]), directions=16, **kw)
    ambient_obscurance(g, s)
    t = time.perf_counter(); ambient_obscurance(g, s); out[name] = time.perf_counter() - t
print(json.dumps(out))
"""
gpath, radius, base_tree = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3])
into = sys.argv[sys.argv.index("--into") + 1] if "--into" in sys.argv else None
here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
trees = {"base": (base_tree, os.path.join(base_tree, ".numba-cache")), "now": (here, None)}
res = {"base": [], "now": []}
for r in range(2):
    for name in (["base", "now"] if r == 0 else ["now", "base"]):
        d, cache = trees[name]
        env = dict(os.environ, PYTHONPATH=d)
        if cache:
            env.update(NUMBA_CACHE_DIR=cache, SSFFAO_KERNEL_CACHE=cache)
        out = subprocess.run([sys.executable, "-c", CHILD, gpath, radius], env=env, cwd=d,
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        assert row["module"].startswith(d), row
        res[name].append(row)
        print(name, row, file=sys.stderr, flush=True)
rev = subprocess.run(["git", "-C", base_tree, "rev-parse", "--short", "HEAD"],
                     capture_output=True, text=True).stdout.strip()
res["commit"] = rev
print(json.dumps(res))
if into:
    doc = json.load(open(into))
    doc["baseline_alternating"] = res
    json.dump(doc, open(into, "w"), indent=1)
