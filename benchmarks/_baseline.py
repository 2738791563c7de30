"""Time the fast path of another source tree (a git worktree of an earlier commit) in a
fresh child process: the one mechanism behind ``performance.py --baseline`` and
``baseline_ab.py``.

    from _baseline import Case, commit_of, time_tree      # benchmarks/, the script's folder
    out = time_tree("/path/to/worktree", "g.npz", 2.5, [Case("ours N=16", {"directions": 16})])

The child runs with both its working directory and ``PYTHONPATH`` at the tree: ``python
-c`` puts the working directory first on ``sys.path``, so a child started anywhere else
could import another checkout (or the editable install). It checks which ``ssffao`` it
imported before computing anything, and the parent checks again. Its peak resident memory
is its own ``VmHWM`` (``/proc/self/status``): on Linux ``ru_maxrss`` of a child starts
from its parent's at fork and would report the benchmark's own. The child uses only what
every earlier commit has: ``load_gbuffer``, ``Settings`` and
``ssffao.fast.combine.ambient_obscurance``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

def in_turn(items, rounds):
    """``items`` in turn, ``rounds`` times, forward in even rounds and backward in odd ones:
    a host that drifts during the run then biases no item (A B C, C B A, ...)."""
    items = list(items)
    for i in range(rounds):
        yield from (items if i % 2 == 0 else items[::-1])


#: A Python expression: this process's peak resident memory in MiB (Linux).
VMHWM_MB = "int(open('/proc/self/status').read().split('VmHWM:')[1].split()[0]) / 1024"

_CHILD = r"""
import json, statistics, sys, time
from pathlib import Path
spec = json.loads(sys.argv[1])
import ssffao
module = str(Path(ssffao.__file__).resolve())
if not Path(module).is_relative_to(spec["tree"]):
    sys.exit(f"the child imported {module}, not the ssffao of {spec['tree']}")
import numpy as np
from ssffao.gbuffer import load_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
g = load_gbuffer(spec["gbuffer"])
out = {"module": module, "cases": {}}
for case in spec["cases"]:
    s = Settings(radius=spec["radius"], **case["settings"])
    ambient_obscurance(g, s, method=case["method"])    # warm-up: kernels from the cache
    runs, stages = [], []
    for _ in range(case["repeats"]):
        t = time.perf_counter()
        res = ambient_obscurance(g, s, method=case["method"])
        runs.append(time.perf_counter() - t)
        stages.append((getattr(res, "stats", None) or {}).get("seconds"))
    out["cases"][case["name"]] = dict(median_s=statistics.median(runs), runs_s=runs,
                                      mean_a=float(res.obscurance.mean()))
    if all(isinstance(st, dict) for st in stages):
        # the stage clocks of the fast path's stats, where the tree has them
        out["cases"][case["name"]]["stages"] = {
            k: statistics.median(st[k] for st in stages) for k in stages[0]}
    if case["name"] in spec["save_ao"]:
        np.save(spec["save_ao"][case["name"]], res.obscurance)
    print(case["name"], runs, file=sys.stderr, flush=True)
out["peak_rss_mb"] = VMHWM_MB
print(json.dumps(out))
""".replace("VMHWM_MB", VMHWM_MB)


@dataclass(frozen=True)
class Case:
    """One configuration to time: ``Settings(radius=..., **settings)`` with ``method``,
    one warm-up call and then ``repeats`` timed calls."""
    name: str
    settings: dict = field(default_factory=dict)
    method: str = "ssffao"
    repeats: int = 1


def time_tree(tree, gbuffer_path, radius: float, cases, *, cache_dir=None,
              save_ao=None) -> dict:
    """Time ``cases`` on the G-buffer file ``gbuffer_path`` with the ``ssffao`` of
    ``tree``, in one fresh child process.

    ``cache_dir``: the child's Numba kernel cache (``NUMBA_CACHE_DIR`` and
    ``SSFFAO_KERNEL_CACHE``; keep one per tree between runs, so that only the first run
    compiles); None leaves the environment's. ``save_ao``: ``{case name: path}``, where
    that case's obscurance is saved (``.npy``). Returns ``{"module": the file imported,
    "peak_rss_mb": the child's VmHWM, "cases": {name: {"median_s", "runs_s", "mean_a",
    and "stages" (the median of each of ``stats["seconds"]``' stage clocks) where the
    tree's result has them}}}``; a child that fails, or imports another tree's
    ``ssffao``, raises ``RuntimeError`` with its error output."""
    tree = Path(tree).resolve()
    if not (tree / "ssffao" / "__init__.py").is_file():
        raise RuntimeError(f"{tree} has no ssffao package (give the root of a checkout)")
    spec = dict(tree=str(tree), gbuffer=str(Path(gbuffer_path).resolve()),
                radius=float(radius), cases=[asdict(c) for c in cases],
                save_ao={k: str(Path(v).resolve()) for k, v in (save_ao or {}).items()})
    env = dict(os.environ, PYTHONPATH=str(tree))
    if cache_dir is not None:
        env.update(NUMBA_CACHE_DIR=str(cache_dir), SSFFAO_KERNEL_CACHE=str(cache_dir))
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(spec)], env=env,
                          cwd=str(tree), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"the child timing {tree} failed (exit {proc.returncode}):\n"
                           + proc.stderr[-4000:])
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    if not Path(out["module"]).resolve().is_relative_to(tree):
        raise RuntimeError(f"the child imported {out['module']}, not the ssffao of {tree}")
    return out


def commit_of(tree) -> str:
    """The short hash of ``tree``'s checked-out commit (``git rev-parse``)."""
    proc = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{tree} is not a git checkout: {proc.stderr.strip()}")
    return proc.stdout.strip()
