"""How much the cores of this machine share: one frame on one thread, alone and beside a
neighbour process on another core.

    python benchmarks/core_sharing.py                  # Sponza if present, else courtyard
    python benchmarks/core_sharing.py --size 640x360 --rounds 2

Neighbours, each a plain Python process pinned to nothing (the scheduler places it):

* ``none``: the frame alone;
* ``spin``: a loop of dependent square roots (no memory traffic at all);
* ``memory``: dependent random reads over 64 MB (cache misses, little arithmetic);
* ``frame``: the same frame, one thread, started at the same time (what two worker
  processes of a bake do).

On separate, unshared cores every row takes the time of ``none``. A slower row says
which resource the cores share; a frame slowed by a neighbour that only computes
square roots points at shared execution units (two hardware threads of one core) or a
clock that drops with load, not at memory. The two-thread speed-up of the fast path can
be no better than ``2 none / frame``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

_SPIN = r"""
import math, sys, time
import numba
@numba.njit
def spin(n):
    x = 0.0
    for k in range(n):
        x = math.sqrt(x + k)
    return x
spin(10)
print("ready", flush=True)
t = time.time()
while time.time() - t < float(sys.argv[1]):
    spin(5_000_000)
"""

_MEMORY = r"""
import sys, time
import numba
import numpy as np
@numba.njit
def walk(buf, n):
    j = 1
    s = 0.0
    for _ in range(n):
        j = (j * 1103515245 + 12345) & (buf.shape[0] - 1)
        s += buf[j]
    return s
buf = np.random.default_rng(0).random(1 << 23)
walk(buf, 10)
print("ready", flush=True)
t = time.time()
while time.time() - t < float(sys.argv[1]):
    walk(buf, 1_000_000)
"""

_FRAME = r"""
import json, sys, time
import numba
numba.set_num_threads(1)
from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.settings import Settings
w, h = (int(x) for x in sys.argv[2].split("x"))
g = scene_gbuffer(sys.argv[1], size=(w, h))
s = Settings(radius=g.radius, directions=16)
ambient_obscurance(g, s.replace(directions=4))
print("ready", flush=True)
sys.stdin.readline()
t = time.perf_counter(); ambient_obscurance(g, s)
print(json.dumps(dict(seconds=time.perf_counter() - t)), flush=True)
"""


def _start(code, *args):
    p = subprocess.Popen([sys.executable, "-c", code, *map(str, args)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    if p.stdout.readline().strip() != "ready":
        raise RuntimeError("a child process failed to start")
    return p


def _frame_beside(scene, size, neighbour, seconds):
    """Seconds of one frame (its own process) with ``neighbour`` running."""
    frames = [_start(_FRAME, scene, size) for _ in range(2 if neighbour == "frame" else 1)]
    other = None
    if neighbour in ("spin", "memory"):
        other = _start(_SPIN if neighbour == "spin" else _MEMORY, seconds)
    for p in frames:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = [json.loads(p.communicate()[0].strip().splitlines()[-1])["seconds"] for p in frames]
    if other is not None:
        other.kill()
        other.wait()
    return max(out)


def main(argv=None):
    from ssffao.evaluation import scene_names
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    rows = {k: [] for k in ("none", "spin", "memory", "frame")}
    for _ in range(args.rounds):
        for k in rows:
            rows[k].append(_frame_beside(scene, args.size, k, seconds=120))
            print(k, f"{rows[k][-1]:.2f} s", flush=True)
    best = {k: min(v) for k, v in rows.items()}
    print(f"{scene} {args.size}, ours N=16, one thread; fastest of {args.rounds} rounds:")
    for k, v in best.items():
        print(f"  beside {k:7s} {v:6.2f} s  ({v / best['none']:.2f}x alone)")
    print(f"  two frames at once give {2 * best['none'] / best['frame']:.2f}x one")


if __name__ == "__main__":
    main()
