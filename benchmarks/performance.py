"""Measure the fast path at inner 1280x720 (+128x72 guard) and write docs/performance.md.

    python benchmarks/performance.py                       # Sponza if present, else courtyard
    python benchmarks/performance.py --scene courtyard --repeats 3

Everything in one process and one run, so that the ratios hold on a noisy machine:

1. Numba compile time: the first call with an empty kernel cache (a temporary
   ``NUMBA_CACHE_DIR``, in a child process) minus a warm call; and the first call of a
   process that finds the cache filled (what a user sees after the first run).
2. Per-stage times of ours N=16 (setup, proxy, sampling, weights; ``stats["seconds"]``),
   the sample counts per receiver and direction, and where the time goes.
3. Ours N=16, ours N=32 and mipmap N=16, interleaved rounds, medians; ratios.
4. One Numba thread against all (``numba.set_num_threads``), same process.
5. The NumPy reference (one run, by default at 320x180: at 720p it takes many minutes),
   the ratio to the fast path on the same frame in the same run.
6. The whole command ``ssffao ao G.npz --out AO.npy`` end to end, in a child process with
   the warm kernel cache (imports, load, compute, write).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from ssffao.bench import machine_info, machine_line
from ssffao.evaluation import scene_gbuffer, scene_names
from ssffao.fast.combine import ambient_obscurance as fast_ao
from ssffao.gbuffer import save_gbuffer
from ssffao.settings import Settings

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import sys, time, json
t0 = time.perf_counter()
from ssffao.gbuffer import load_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
t1 = time.perf_counter()
g = load_gbuffer(sys.argv[1]); s = Settings(radius=float(sys.argv[2]))
t2 = time.perf_counter(); ambient_obscurance(g, s)
t3 = time.perf_counter(); ambient_obscurance(g, s)
t4 = time.perf_counter()
print(json.dumps(dict(imports=t1 - t0, first=t3 - t2, second=t4 - t3)))
"""


def _child(gpath, radius, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(gpath), repr(radius)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _timed(g, s, method="ssffao"):
    t = time.perf_counter()
    res = fast_ao(g, s, method=method)
    return time.perf_counter() - t, res


def main(argv=None):
    if argv is None and sys.argv[1:2] == ["--rewrite"]:
        # re-render the Markdown from the JSON of the last run (after editing the analysis)
        r = json.loads(Path(ROOT / "docs" / "performance.json").read_text())
        Path(ROOT / "docs" / "performance.md").write_text(markdown(r))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-reference", action="store_true", help="skip the NumPy reference")
    ap.add_argument("--reference-size", default="320x180",
                    help="inner size at which the NumPy reference is timed against the fast "
                         "path (default 320x180; the frame size takes many minutes)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"))
    ap.add_argument("--json", default=str(ROOT / "docs" / "performance.json"))
    args = ap.parse_args(argv)

    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    w, h = (int(x) for x in args.size.split("x"))
    info0 = machine_info()
    g = scene_gbuffer(scene, size=(w, h))
    s16 = Settings(radius=g.radius, directions=16)
    s32 = s16.replace(directions=32)
    log = lambda *a: print(*a, flush=True)  # noqa: E731
    log(f"{scene} {w}x{h} (+{g.gx}x{g.gy} guard), R={g.radius:g}, {numba.get_num_threads()} threads")
    res: dict = dict(scene=scene, size=[w, h], guard=[g.gx, g.gy], radius=g.radius)

    with tempfile.TemporaryDirectory() as tmp:
        gpath = Path(tmp) / "g.npz"
        save_gbuffer(gpath, g)
        # 1. compile time: an empty kernel cache, then a filled one
        cold = _child(gpath, g.radius, Path(tmp) / "numba-cold")
        warm = _child(gpath, g.radius, Path(tmp) / "numba-cold")
        res["compile"] = dict(
            cold_first_s=cold["first"], cold_second_s=cold["second"],
            compile_s=cold["first"] - cold["second"],
            cached_first_s=warm["first"], cached_load_s=warm["first"] - warm["second"],
            imports_s=warm["imports"])
        log("compile", res["compile"])

        # warm up this process
        fast_ao(g, s16); fast_ao(g, s32); fast_ao(g, s16, method="mipmap")

        # 2 + 3. interleaved rounds of ours 16, ours 32, mipmap 16
        cases = [("ours N=16", s16, "ssffao"), ("ours N=32", s32, "ssffao"),
                 ("mipmap N=16", s16, "mipmap")]
        times = {name: [] for name, *_ in cases}
        stages = []
        stats = {}
        for r in range(args.repeats):
            for k in range(len(cases)):
                name, s, m = cases[(k + r) % len(cases)]
                dt, out = _timed(g, s, m)
                times[name].append(dt)
                stats[name] = out.stats
                if name == "ours N=16":
                    stages.append(out.stats["seconds"])
                log(f"  {name}: {dt:.2f} s")
        med = {k: statistics.median(v) for k, v in times.items()}
        res["methods"] = {k: dict(median_s=med[k], runs_s=times[k], stats=stats[k]) for k in med}
        res["stages"] = {k: statistics.median(st[k] for st in stages) for k in stages[0]}

        # 4. threads
        n_all = numba.get_num_threads()
        thr = {}
        for n in sorted({1, n_all}):
            numba.set_num_threads(n)
            thr[n] = statistics.median(_timed(g, s16)[0] for _ in range(max(2, args.repeats - 1)))
            log(f"  {n} thread(s): {thr[n]:.2f} s")
        numba.set_num_threads(n_all)
        res["threads"] = {str(k): v for k, v in thr.items()}

        # 6. the command end to end (warm kernel cache of this process's configuration)
        t = time.perf_counter()
        subprocess.run(["ssffao", "ao", str(gpath), "--out", str(Path(tmp) / "ao.npy"),
                        "--radius", repr(g.radius)], check=True, capture_output=True)
        res["command_s"] = time.perf_counter() - t
        log(f"  ssffao ao: {res['command_s']:.2f} s")

    # 5. the NumPy reference, once (at --reference-size: at 720p it takes many minutes)
    if not args.no_reference:
        from ssffao.reference.combine import ambient_obscurance as ref_ao
        rw, rh = (int(x) for x in args.reference_size.split("x"))
        gr = g if (rw, rh) == (w, h) else scene_gbuffer(scene, size=(rw, rh))
        res["reference_size"] = [rw, rh]
        _timed(gr, s16)
        t = time.perf_counter()
        ref = ref_ao(gr, s16)
        res["reference_s"] = time.perf_counter() - t
        dt, out = _timed(gr, s16)
        res["reference_fast_s"] = dt
        res["reference_maxdiff"] = float(np.nanmax(np.abs(ref.obscurance - out.obscurance)))
        log(f"  reference {res['reference_s']:.1f} s vs fast {dt:.2f} s, max |diff| "
            f"{res['reference_maxdiff']:.2e}")

    res["machine"] = dict(machine_info(), date=info0["date"], loadavg=info0["loadavg"],
                          loadavg_end=machine_info()["loadavg"])
    Path(args.json).write_text(json.dumps(res, indent=1, default=float))
    Path(args.out).write_text(markdown(res))
    log(f"wrote {args.out}")


def _per(st, key, n):
    return st[key] / (st["receivers"] * n)


def markdown(r) -> str:
    m = r["methods"]
    o16, o32, mm = m["ours N=16"], m["ours N=32"], m["mipmap N=16"]
    st = o16["stats"]
    c = r["compile"]
    w, h = r["size"]
    thr = r["threads"]
    t1 = thr.get("1")
    tn_key = max(thr, key=int)
    lines = [
        "# Performance of the fast path",
        "",
        "Generated by `python benchmarks/performance.py` (all figures below from one run).",
        f"Scene **{r['scene']}**, inner {w}x{h} (+{r['guard'][0]}x{r['guard'][1]} guard per side, "
        f"so {w + 2 * r['guard'][0]}x{h + 2 * r['guard'][1]} pixels), rational falloff, "
        f"R = {r['radius']:g}, B0 = 10, one view, LOD, near radius 16 px.",
        "",
        f"Machine: {machine_line(r['machine'])}.",
        "",
        "## Per frame (warm: kernels compiled and cached)",
        "",
        "| configuration | median s | runs s | x ours N=16 | x mipmap N=16 |",
        "|---|---|---|---|---|",
    ]
    for name, v in m.items():
        lines.append(f"| {name} | {v['median_s']:.2f} | "
                     + ", ".join(f"{x:.2f}" for x in v["runs_s"])
                     + f" | {v['median_s'] / o16['median_s']:.2f} | {v['median_s'] / mm['median_s']:.2f} |")
    lines += [
        "",
        "## Where the time goes (ours N=16)",
        "",
        "| stage | s (median) | share |",
        "|---|---|---|",
    ]
    tot = sum(r["stages"].values())
    for k, v in r["stages"].items():
        lines.append(f"| {k} | {v:.2f} | {100 * v / tot:.0f}% |")
    lines += [
        "",
        f"Per receiver and direction: {_per(st, 'near_samples', 16):.1f} near-field samples, "
        f"{_per(st, 'far_samples', 16):.1f} far-field samples, {_per(st, 'raises', 16):.1f} "
        f"horizon raises; {st['receivers']:,} receivers; marches stopped by reach "
        f"{st['stopped_by_reach']:,}, by convergence {st['stopped_converged']:,}; proxy steps "
        f"built {st['proxy_steps_built']:,}, skipped {st['proxy_steps_skipped']:,}.",
        "",
        "## Threads, reference, command, compile",
        "",
        "| measurement | value |",
        "|---|---|",
    ]
    if t1 is not None and tn_key != "1":
        lines.append(f"| ours N=16, 1 thread | {t1:.2f} s |")
        lines.append(f"| ours N=16, {tn_key} threads | {thr[tn_key]:.2f} s ({t1 / thr[tn_key]:.2f}x faster) |")
    if "reference_s" in r:
        rw, rh = r.get("reference_size", r["size"])
        lines.append(f"| NumPy reference, ours N=16, at {rw}x{rh} | {r['reference_s']:.0f} s "
                     f"({r['reference_s'] / r['reference_fast_s']:.0f}x the fast path's "
                     f"{r['reference_fast_s']:.2f} s in the same run; max abs difference "
                     f"{r['reference_maxdiff']:.1e}) |")
    lines += [
        f"| `ssffao ao G.npz --out AO.npy` end to end (warm cache) | {r['command_s']:.2f} s |",
        f"| Numba compile (empty cache: first call {c['cold_first_s']:.1f} s minus second "
        f"{c['cold_second_s']:.1f} s) | {c['compile_s']:.1f} s |",
        f"| first call of a process with the cache filled (load + run) | "
        f"{c['cached_first_s']:.2f} s (load about {max(c['cached_load_s'], 0):.2f} s) |",
        f"| `import ssffao` and its kernels | {c['imports_s']:.2f} s |",
        "",
    ]
    analysis = Path(__file__).with_name("performance_analysis.md")
    if analysis.exists():
        lines += [analysis.read_text().rstrip(), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
