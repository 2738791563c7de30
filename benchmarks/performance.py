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
   the warm kernel cache (imports, load, compute, write), and its peak resident memory.
7. ``--baseline DIR``: a git worktree of an earlier commit (the one a speed-up is measured
   against), timed in a child process in the same run (ours and mipmap, full and
   far-only, and ours' stage clocks beside this commit's), so that every ratio is between
   two runs on one machine at one time. The
   child is ``benchmarks/_baseline.py``'s, which ``baseline_ab.py`` uses too.
8. Far field alone, the skips on and off, the linear falloff (each beside a run of ours
   N=16), the radius at R/4, R and 4R (in turn, ``--radius-rounds`` runs each, compared by
   CPU time), and the two-thread ceiling of the machine (a trivially parallel kernel).
9. ``--memory-sizes``: peak resident memory and time of one frame per size, each in a
   child process, and the bytes per inner pixel above ``import ssffao``.
"""

from __future__ import annotations

import argparse
import json
import math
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

# benchmarks/, the script's folder
from _baseline import VMHWM_MB, Case, commit_of, in_turn, time_tree
from core_sharing import frames_at_once  # the same folder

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


# peak resident memory is read as VmHWM of the process itself (ru_maxrss of a child
# process on Linux starts from its parent's at fork and would report the benchmark's own)
_RSS_CHILD = r"""
import atexit, json, sys, time
t = time.perf_counter()
def _report():
    print(json.dumps(dict(seconds=time.perf_counter() - t, peak_rss_mb=HWM)), file=sys.stderr)
atexit.register(_report)
sys.argv = ["ssffao"] + sys.argv[1:]
from ssffao.cli import main
main()
""".replace("HWM", VMHWM_MB)

_SIZE_CHILD = r"""
import sys, time, json
import ssffao
from ssffao.evaluation import scene_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
hwm = lambda: HWM
base = hwm()
w, h = (int(x) for x in sys.argv[2].split("x"))
g = scene_gbuffer(sys.argv[1], size=(w, h))
loaded = hwm()
t = time.perf_counter(); ambient_obscurance(g, Settings(radius=g.radius)); dt = time.perf_counter() - t
peak = hwm()
print(json.dumps(dict(size=[w, h], import_mb=base, loaded_mb=loaded, peak_mb=peak, first_call_s=dt)))
""".replace("HWM", VMHWM_MB)

def _process_ceiling(gpath, radius, n: int) -> dict:
    """The same frame (ours N=16, one thread) in one process alone, then in ``n``
    processes at once (:func:`core_sharing.frames_at_once`): the cores' throughput for
    this very kernel when nothing is shared but the machine (no threads, no common
    memory). ``ceiling = n alone / together``."""
    alone = frames_at_once(gpath, radius, 1)[0]
    together = frames_at_once(gpath, radius, n)
    return dict(alone_s=alone, together_s=together, ceiling=n * alone / max(together))


@numba.njit(parallel=True)
def _spin(n):
    out = np.empty(64)
    for i in numba.prange(64):
        x = 0.0
        for k in range(n):
            x = math.sqrt(x + k)
        out[i] = x
    return out


def _thread_ceiling():
    """1 -> all threads speed-up of a trivially parallel kernel (no shared data, no
    memory traffic): the most this machine's cores give any kernel."""
    _spin(10)
    n_all = numba.get_num_threads()
    res = {}
    for n in (1, n_all):
        numba.set_num_threads(n)
        ts = []
        for _ in range(3):
            t = time.perf_counter(); _spin(3_000_000); ts.append(time.perf_counter() - t)
        res[n] = min(ts)
    numba.set_num_threads(n_all)
    return res[1] / res[n_all]


def _save_partial(path, res):
    """Write what has been measured so far (a failure later loses nothing)."""
    Path(str(path) + ".partial").write_text(json.dumps(res, indent=1, default=float))


def _rss_of(args):
    out = subprocess.run([sys.executable, "-c", _RSS_CHILD] + args, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stderr.strip().splitlines()[-1])


def _child(gpath, radius, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(gpath), repr(radius)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def baseline_cases(repeats: int) -> list:
    """What ``--baseline`` times in the earlier tree: ours and mipmap N=16, full and
    far-only (ours N=16 ``repeats`` times, the others once)."""
    return [Case("ours N=16", {"directions": 16}, "ssffao", repeats),
            Case("ours N=16 far-only", {"directions": 16, "far_only": True}, "ssffao"),
            Case("mipmap N=16", {"directions": 16}, "mipmap"),
            Case("mipmap N=16 far-only", {"directions": 16, "far_only": True}, "mipmap")]


def baseline_result(tree, gpath, radius, now_ao, tmp, *, repeats: int, cache_dir) -> dict:
    """The earlier tree's times on the frame at ``gpath`` (a child process of
    :func:`_baseline.time_tree`) and how far its ours N=16 A is from ``now_ao``."""
    ao_path = Path(tmp) / "base_ao.npy"
    out = time_tree(tree, gpath, radius, baseline_cases(repeats), cache_dir=cache_dir,
                    save_ao={"ours N=16": ao_path})
    then = np.load(ao_path)
    return dict(commit=commit_of(tree), methods=out["cases"],
                ao_maxdiff=float(np.max(np.abs(now_ao - then))),
                ao_meandiff=float(np.mean(np.abs(now_ao - then))),
                peak_rss_mb=out["peak_rss_mb"])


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
    ap.add_argument("--baseline", default=None,
                    help="a git worktree of the commit to measure the speed-up against")
    ap.add_argument("--baseline-cache", default=None,
                    help="NUMBA_CACHE_DIR for the baseline's kernels (kept between runs)")
    ap.add_argument("--radius-rounds", type=int, default=4,
                    help="runs of each radius (R/4, R, 4R in turn, alternately forward and "
                         "backward)")
    ap.add_argument("--memory-sizes", default="320x180,1280x720,1920x1080,3840x2160",
                    help="inner sizes for the memory table ('' for none)")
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
        _save_partial(args.json, res)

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
        _save_partial(args.json, res)

        res["thread_ceiling"] = _thread_ceiling()
        log(f"  trivially parallel kernel: {res['thread_ceiling']:.2f}x on {n_all} threads")
        if n_all > 1:
            res["process_ceiling"] = _process_ceiling(gpath, g.radius, n_all)
            log(f"  {n_all} one-thread processes at once: {res['process_ceiling']}")
        _save_partial(args.json, res)

        # 8. far field alone, skips, falloffs, radius
        base16 = med["ours N=16"]
        variants = [
            ("ours N=16 far-only", s16.replace(far_only=True), "ssffao"),
            ("mipmap N=16 far-only", s16.replace(far_only=True), "mipmap"),
            ("ours N=16 skip_unreachable off", s16.replace(skip_unreachable=False), "ssffao"),
            ("ours N=16 linear", s16.replace(falloff="linear"), "ssffao"),
            ("ours N=16 linear, skip_unreachable off",
             s16.replace(falloff="linear", skip_unreachable=False), "ssffao"),
        ]
        res["variants"] = {}
        # each variant alternates with ours N=16 (two rounds), so that its ratio holds while
        # the machine drifts
        for name, s, m in variants:
            _timed(g, s, m)
            ts, refs = [], []
            for _ in range(2):
                refs.append(_timed(g, s16)[0])
                dt, out = _timed(g, s, m)
                ts.append(dt)
            res["variants"][name] = dict(median_s=statistics.median(ts), runs_s=ts,
                                         ours16_s=refs, ratio=sum(ts) / sum(refs),
                                         stats=out.stats)
            log(f"  {name}: {ts} (ours N=16 beside it {refs})")
        # the radius: R/4, R and 4R in turn, forward then backward, each round; the ratio
        # of the sums of process CPU time (the host's drift moves wall time more: two wall-clock
        # runs of the same work, 4R and R, once differed by 1.35x)
        rads = {"R/4": g.radius / 4, "R": g.radius, "4R": g.radius * 4}
        rad = {k: dict(radius=v, cpu_s=[], wall_s=[]) for k, v in rads.items()}
        for k in in_turn(rads, args.radius_rounds):
            c0 = time.process_time()
            dt, out = _timed(g, s16.replace(radius=rads[k]))
            rad[k]["cpu_s"].append(time.process_time() - c0)
            rad[k]["wall_s"].append(dt)
            rad[k]["stats"] = out.stats
        res["radius_runs"] = rad
        log("  radius: " + ", ".join(f"{k} CPU {sum(v['cpu_s']):.1f} s" for k, v in rad.items()))
        # ours N=16 once more, after the variants: the machine's drift over the run
        res["ours16_again_s"] = statistics.median(_timed(g, s16)[0] for _ in range(2))
        log(f"  ours N=16 again: {res['ours16_again_s']:.2f} s (first {base16:.2f} s)")
        _save_partial(args.json, res)

        # 6. the command end to end (warm kernel cache of this process's configuration)
        cmd = ["ao", str(gpath), "--out", str(Path(tmp) / "ao.npy"),
               "--radius", repr(g.radius), "--quiet"]
        r6 = _rss_of(cmd)
        res["command_s"] = r6["seconds"]
        res["command_peak_rss_mb"] = r6["peak_rss_mb"]
        log(f"  ssffao ao: {res['command_s']:.2f} s, peak RSS {r6['peak_rss_mb']:.0f} MB")

        # 7. the starting commit, same machine, same run
        if args.baseline:
            res["baseline"] = baseline_result(
                args.baseline, gpath, g.radius, fast_ao(g, s16).obscurance, tmp,
                repeats=max(2, args.repeats - 1),
                cache_dir=args.baseline_cache or Path(tmp) / "numba-base")
            log(f"  baseline {res['baseline']['commit']}: {res['baseline']['methods']}")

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

    # 9. memory per size, each in its own process
    res["memory"] = []
    for size in [x for x in args.memory_sizes.split(",") if x]:
        out = subprocess.run([sys.executable, "-c", _SIZE_CHILD, scene, size],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        res["memory"].append(row)
        log(f"  memory {size}: {row}")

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
        "Generated by `python benchmarks/performance.py` (all figures below from one run, "
        "except the alternating comparison with the starting commit, which says how it was "
        "measured).",
        f"Scene **{r['scene']}**, inner {w}x{h} (+{r['guard'][0]}x{r['guard'][1]} guard per side, "
        f"so {w + 2 * r['guard'][0]}x{h + 2 * r['guard'][1]} pixels), rational falloff, "
        f"R = {r['radius']:g}, the default settings (B0 = {Settings.b0}, far spacing "
        f"{Settings.far_spacing:g}, one view, LOD, near radius {Settings.near_radius:g} px).",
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
    ]
    tot = sum(r["stages"].values())
    # the starting commit's stage clocks, from the same run's child (where it has them)
    base = (r.get("baseline") or {}).get("methods", {}).get("ours N=16", {}).get("stages")
    head, rule = "| stage | s (median) | share |", "|---|---|---|"
    if base:
        head += f" starting commit `{r['baseline']['commit']}` s (same run) | speed-up |"
        rule += "---|---|"
    lines += [head, rule]
    for k, v in r["stages"].items():
        row = f"| {k} | {v:.2f} | {100 * v / tot:.0f}% |"
        if base:
            then = base.get(k)
            row += (" - | - |" if then is None else
                    f" {then:.2f} | " + (f"{then / v:.2f}x |" if v > 0 else "- |"))
        lines.append(row)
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
        pc = r.get("process_ceiling")
        if pc:
            k = len(pc["together_s"])
            lines.append(f"| ours N=16 on one thread, alone / in {k} processes at once | "
                         f"{pc['alone_s']:.2f} s / {max(pc['together_s']):.2f} s: the machine's "
                         f"{k} cores give this kernel {pc['ceiling']:.2f}x one |")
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
    lines += _more_tables(r)
    analysis = Path(__file__).with_name("performance_analysis.md")
    if analysis.exists():
        lines += [analysis.read_text().rstrip(), ""]
    return "\n".join(lines)


def _verdict(ok):
    return "met" if ok else "**missed**"


def _more_tables(r) -> list:
    m = r["methods"]
    o16 = m["ours N=16"]["median_s"]
    o32 = m["ours N=32"]["median_s"]
    mm = m["mipmap N=16"]["median_s"]
    var = r.get("variants", {})
    vt = lambda k: var[k]["median_s"] if k in var else float("nan")  # noqa: E731
    vr = lambda k: var[k]["ratio"] if k in var else float("nan")  # noqa: E731
    lines = []
    b = r.get("baseline")
    if b and r.get("baseline_alternating"):
        # the alternating measurement replaces the in-run one; its answer check stays
        lines += [f"The same answer: ours N=16 A now against the starting commit's "
                  f"`{b['commit']}`, max |difference| {b['ao_maxdiff']:.1e}, mean "
                  f"{b['ao_meandiff']:.1e} over "
                  f"{r['methods']['ours N=16']['stats']['receivers']:,} receivers.", ""]
        b = None
    if b:
        bm = b["methods"]
        lines += [
            f"## Against the starting commit `{b['commit']}` (same machine, same run: one "
            "child process, one median of its runs; a ratio of single runs is within this "
            "machine's noise of several percent, the variants table's paired rows show how "
            "much)",
            "",
            "| configuration | starting commit s | now s | speed-up |",
            "|---|---|---|---|",
        ]
        now = {"ours N=16": o16, "mipmap N=16": mm,
               "ours N=16 far-only": vt("ours N=16 far-only"),
               "mipmap N=16 far-only": vt("mipmap N=16 far-only")}
        for k, v in bm.items():
            lines.append(f"| {k} | {v['median_s']:.2f} | {now[k]:.2f} | {v['median_s'] / now[k]:.2f}x |")
        lines += ["",
                  f"The same answer: ours N=16 A now against the starting commit's, max "
                  f"|difference| {b['ao_maxdiff']:.1e}, mean {b['ao_meandiff']:.1e} over "
                  f"{r['methods']['ours N=16']['stats']['receivers']:,} receivers.", ""]
    ab = r.get("baseline_alternating")
    if ab:
        lines += [
            f"## Against the starting commit `{ab['commit']}`, alternating (base, now, now, base)",
            "",
            "Measured by `benchmarks/baseline_ab.py` after the run above, each run a fresh "
            "process with cached kernels; the ratio is of the sums, so a drift of the "
            "machine during the runs biases neither side; the last column is the spread of "
            "the ratios of a base run and the now run beside it.",
            "",
            "| configuration | starting commit s | now s | speed-up | adjacent pairs |",
            "|---|---|---|---|---|",
        ]
        for k in ("ours N=16", "ours N=16 far-only"):
            b_, n_ = [x[k] for x in ab["base"]], [x[k] for x in ab["now"]]
            # the runs in time order are base, now, now, base, ...: pair each base run with
            # the now run beside it (the machine's drift between pairs shows as their spread)
            pairs = [b_[i] / n_[i] for i in range(min(len(b_), len(n_)))]
            lines.append(f"| {k} | " + ", ".join(f"{x:.2f}" for x in b_) + " | "
                         + ", ".join(f"{x:.2f}" for x in n_) + f" | {sum(b_) / sum(n_):.2f}x | "
                         f"{min(pairs):.2f}-{max(pairs):.2f}x |")
        lines.append("")
    if var:
        lines += ["## Variants (ours N=16 unless named; two runs, each beside a run of ours N=16)", "",
                  "| configuration | s | ours N=16 beside it s | x ours N=16 | far-field samples per rec-dir | raises per rec-dir |",
                  "|---|---|---|---|---|---|"]
        for k, v in var.items():
            st = v["stats"]
            lines.append(f"| {k} | " + ", ".join(f"{x:.2f}" for x in v["runs_s"]) + " | "
                         + ", ".join(f"{x:.2f}" for x in v["ours16_s"]) + f" | {v['ratio']:.2f} | "
                         f"{_per(st, 'far_samples', 32 if 'N=32' in k else 16):.1f} | "
                         f"{_per(st, 'raises', 16):.1f} |")
        lines += ["", f"Ours N=16 timed again after the variants: {r['ours16_again_s']:.2f} s "
                  f"(first {o16:.2f} s): the drift of the machine over the run.", ""]
    rad = r.get("radius_runs")
    if rad:
        n_runs = len(rad["R"]["cpu_s"])
        lines += [f"## The radius (R/4, R, 4R in turn, forward then backward; {n_runs} runs each)",
                  "", "The ratio is of the sums of the process's CPU time, which this host's "
                  "drift moves less than wall time.", "",
                  "| radius | runs s (wall) | runs s (CPU) | CPU x R | far-field samples per "
                  "rec-dir | raises per rec-dir |", "|---|---|---|---|---|---|"]
        for k, v in rad.items():
            lines.append(f"| {k} = {v['radius']:g} | " + ", ".join(f"{x:.2f}" for x in v["wall_s"])
                         + " | " + ", ".join(f"{x:.2f}" for x in v["cpu_s"]) + " | "
                         f"{sum(v['cpu_s']) / sum(rad['R']['cpu_s']):.2f} | "
                         f"{_per(v['stats'], 'far_samples', 16):.1f} | "
                         f"{_per(v['stats'], 'raises', 16):.1f} |")
        lines.append("")
    mem = r.get("memory", [])
    if mem:
        lines += ["## Memory (one frame per process, ours N=16, first call with cached kernels)",
                  "", "| inner size | peak RSS MB | after import MB | bytes per inner pixel above import | first call s |",
                  "|---|---|---|---|---|"]
        for row in mem:
            w, h = row["size"]
            per = (row["peak_mb"] - row["import_mb"]) * 2 ** 20 / (w * h)
            lines.append(f"| {w}x{h} | {row['peak_mb']:.0f} | {row['import_mb']:.0f} | "
                         f"{per:.0f} | {row['first_call_s']:.1f} |")
        lines.append("")
    thr = r["threads"]
    t1, tn = thr.get("1"), thr[max(thr, key=int)]
    ceiling = r.get("thread_ceiling")
    peak720 = next((x["peak_mb"] for x in mem if x["size"] == [1280, 720]), None)
    lines += ["## Targets", "", "| target | measured | |", "|---|---|---|",
              f"| ours N=16 at most 2.0 s per 720p frame | {o16:.2f} s | {_verdict(o16 <= 2.0)} |",
              f"| ours N=32 at most 4.5 s | {o32:.2f} s | {_verdict(o32 <= 4.5)} |",
              f"| far-only ours N=16 at most 1.0 s | {vt('ours N=16 far-only'):.2f} s | "
              f"{_verdict(vt('ours N=16 far-only') <= 1.0)} |",
              f"| far-only ours no slower than far-only mipmap | "
              f"{vr('ours N=16 far-only') / vr('mipmap N=16 far-only'):.2f}x mipmap | "
              f"{_verdict(vr('ours N=16 far-only') <= vr('mipmap N=16 far-only'))} |",
              f"| proxy at most 0.2 s | {r['stages']['proxy']:.2f} s | {_verdict(r['stages']['proxy'] <= 0.2)} |",
              f"| slice weights at most 0.1 s | {r['stages']['weights']:.2f} s | "
              f"{_verdict(r['stages']['weights'] <= 0.1)} |",
              f"| setup at most 0.1 s | {r['stages']['setup']:.2f} s | {_verdict(r['stages']['setup'] <= 0.1)} |"]
    if peak720 is not None:
        lines.append(f"| peak RSS at 1280x720 at most 400 MB | {peak720:.0f} MB | {_verdict(peak720 <= 400)} |")
    # ratios from the paired runs (each variant beside ours N=16)
    sk = vr("ours N=16 skip_unreachable off")
    lsk = vr("ours N=16 linear, skip_unreachable off")
    lin = vr("ours N=16 linear")
    lines += [
        f"| skip_unreachable on at most 3% slower than off (rational / linear) | "
        f"{1 / sk:.2f}x / {lin / lsk:.2f}x | {_verdict(1 <= 1.03 * sk and lin <= 1.03 * lsk)} |",
        f"| linear no slower than rational | {lin:.2f}x | {_verdict(lin <= 1.03)} |"]
    if t1 is not None and ceiling:
        sp = t1 / tn
        pc = r.get("process_ceiling")
        also = (f"; the same frame in one-thread processes at once: {pc['ceiling']:.2f}x"
                if pc else "")
        lines.append(f"| two threads at least 1.8x one (or the machine's ceiling) | {sp:.2f}x "
                     f"(trivially parallel kernel: {ceiling:.2f}x{also}) | "
                     f"{_verdict(sp >= 1.8 or sp >= 0.95 * ceiling)} |")
    if rad:
        cpu = {k: sum(v["cpu_s"]) for k, v in rad.items()}
        rq, r4 = cpu["R/4"] / cpu["R"], cpu["4R"] / cpu["R"]
    else:
        rq, r4 = vr("ours N=16 R/4"), vr("ours N=16 4R")
    flat = max(abs(rq - 1), abs(r4 - 1))
    lines.append(f"| time flat in the radius (R/4, 4R within 10%) | {rq:.2f}x, {r4:.2f}x | "
                 f"{_verdict(flat <= 0.10)} |")
    lines.append("")
    return lines


if __name__ == "__main__":
    main()
