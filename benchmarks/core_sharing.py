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
be no better than ``2 none / frame`` measured at the same time (on a shared virtual
machine it changes with the host's load).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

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

# one frame of ours N=16 on one thread of the G-buffer file argv[1] (radius argv[2]),
# started when the parent says "go"; it warms up first on a quarter of the directions
_FRAME = r"""
import json, sys, time
import numba
numba.set_num_threads(1)
from ssffao.fast.combine import ambient_obscurance
from ssffao.gbuffer import load_gbuffer
from ssffao.settings import Settings
g = load_gbuffer(sys.argv[1])
s = Settings(radius=float(sys.argv[2]), directions=16)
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


def frames_at_once(gpath, radius: float, k: int = 1, neighbour: str = "none",
                   seconds: float = 120.0) -> list:
    """Seconds of one frame (ours N=16, one thread) in each of ``k`` processes started
    together, with ``neighbour`` (``"none"``, ``"spin"``, ``"memory"``) running beside
    them; ``performance.py`` uses it for its two-core ceiling."""
    frames = [_start(_FRAME, gpath, repr(float(radius))) for _ in range(k)]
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
    if any(p.returncode for p in frames):
        raise RuntimeError("a timing child failed")
    return out


def main(argv=None):
    from ssffao.evaluation import scene_gbuffer, scene_names
    from ssffao.gbuffer import save_gbuffer
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    w, h = (int(x) for x in args.size.split("x"))
    g = scene_gbuffer(scene, size=(w, h))
    rows = {k: [] for k in ("none", "spin", "memory", "frame")}
    with tempfile.TemporaryDirectory() as tmp:
        gpath = Path(tmp) / "g.npz"
        save_gbuffer(gpath, g)
        for _ in range(args.rounds):
            for k in rows:
                t = (max(frames_at_once(gpath, g.radius, 2)) if k == "frame"
                     else frames_at_once(gpath, g.radius, 1, k)[0])
                rows[k].append(t)
                print(k, f"{t:.2f} s", flush=True)
    best = {k: min(v) for k, v in rows.items()}
    print(f"{scene} {args.size}, ours N=16, one thread; fastest of {args.rounds} rounds:")
    for k, v in best.items():
        print(f"  beside {k:7s} {v:6.2f} s  ({v / best['none']:.2f}x alone)")
    print(f"  two frames at once give {2 * best['none'] / best['frame']:.2f}x one")


if __name__ == "__main__":
    main()
