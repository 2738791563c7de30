"""What the first run compiles: Numba compile time per kernel and specialisation.

Runs the jobs a new user's first hour runs -- the default AO (ours, fast path), then the
other methods and the common variants -- in a fresh process with an empty kernel cache
(a temporary ``NUMBA_CACHE_DIR``), and records every Numba compilation
(``numba.core.event``): per kernel (dispatcher) and signature, its CPU time
(``time.process_time``) and wall time, exclusive of the kernels it compiled inside
itself. A second process then runs the default job again from the filled cache (what
every later run pays to load the kernels).

    python benchmarks/compile_time.py [--size 160x90] [--jobs ours,mipmap,...] [--markdown]
    python benchmarks/compile_time.py --tree OLD_CHECKOUT --json old.json
    python benchmarks/compile_time.py --before old.json --markdown

Prints the table; ``--tree`` measures another checkout of the package, ``--before`` puts
an earlier run's ``--json`` beside this one, and ``--markdown`` also writes the table into
docs/performance.md (between the ``compile-time`` markers). Timing only: nothing here is
a pass/fail check (tests/test_compile_signatures.py checks the signatures).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (name, method, settings overrides): the default first, then what a first hour adds
JOBS = {
    "ours": ("ssffao", {}),
    "mipmap": ("mipmap", {}),
    "sparse": ("sparse", {}),
    "dense": ("dense", {}),
    "ours-linear": ("ssffao", {"falloff": "linear"}),
    "ours-views2": ("ssffao", {"views": 2}),
}
BEGIN = "<!-- compile-time:begin -->"
END = "<!-- compile-time:end -->"


def _child(size, jobs):
    """Runs in the measured process: every job in turn, every compilation recorded."""
    import numba
    from numba.core import event as ev

    import ssffao
    from ssffao.evaluation import scene_gbuffer

    records = []
    stack = []

    class Recorder(ev.Listener):
        def on_start(self, event):
            stack.append([time.process_time(), time.perf_counter(), 0.0, 0.0])

        def on_end(self, event):
            c0, w0, child_c, child_w = stack.pop()
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            if stack:                       # the parent's exclusive time excludes this one
                stack[-1][2] += cpu
                stack[-1][3] += wall
            d = event.data["dispatcher"]
            py = d.py_func
            records.append(dict(
                job=current[0], kernel=f"{py.__module__.removeprefix('ssffao.')}.{py.__name__}",
                sig=", ".join(str(a) for a in event.data["args"]),
                cpu=cpu - child_c, wall=wall - child_w, depth=len(stack),
                parallel=bool(d.targetoptions.get("parallel"))))

    current = [None]
    g = scene_gbuffer("courtyard", size=size, guard=0.1)
    jobs_out = []
    with ev.install_listener("numba:compile", Recorder()):
        for name in jobs:
            method, over = JOBS[name]
            current[0] = name
            c0, w0 = time.process_time(), time.perf_counter()
            ssffao.compute_ao(g, method=method, **over)
            c1, w1 = time.process_time(), time.perf_counter()
            ssffao.compute_ao(g, method=method, **over)       # warm: what the job costs
            c2, w2 = time.process_time(), time.perf_counter()
            jobs_out.append(dict(job=name, first_cpu=c1 - c0, first_wall=w1 - w0,
                                 warm_cpu=c2 - c1, warm_wall=w2 - w1))
    print(json.dumps(dict(records=records, jobs=jobs_out, numba=numba.__version__,
                          threads=numba.get_num_threads())))


def _run(size, jobs, cache, tree):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(tree))
    cmd = [sys.executable, __file__, "--child", "--size", f"{size[0]}x{size[1]}",
           "--jobs", ",".join(jobs)]
    run = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(f"the measured process failed:\n{run.stderr[-4000:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def _per_kernel(records):
    """``{kernel: {sigs: [(sig, cpu, wall)], cpu, wall, job, parallel}}``; Numba's own
    library functions (``np.empty``, ``max`` ...) are summed as one row."""
    per = {}
    for r in records:
        key = r["kernel"]
        if not key.startswith("fast.") and key.split(".")[0] == "numba":
            key = "(Numba's library: np.empty, np.zeros, min, max ...)"
        e = per.setdefault(key, dict(sigs=[], cpu=0.0, wall=0.0, job=r["job"],
                                     parallel=r["parallel"]))
        e["sigs"].append((r["sig"], r["cpu"], r["wall"]))
        e["cpu"] += r["cpu"]
        e["wall"] += r["wall"]
    return per


def table(cold, warm, before=None) -> str:
    """The Markdown tables of one measurement (``cold``, ``warm``: :func:`_run`'s
    results), beside an earlier one (``before``: the same pair) if given."""
    jobs = [j["job"] for j in cold["jobs"]]
    per = _per_kernel(cold["records"])
    old = _per_kernel(before[0]["records"]) if before else {}
    keys = sorted(set(per) | set(old), key=lambda k: (
        jobs.index((per.get(k) or old[k])["job"]) if (per.get(k) or old[k])["job"] in jobs
        else len(jobs), -max(per.get(k, {}).get("cpu", 0.0), old.get(k, {}).get("cpu", 0.0))))
    lines = []
    if before:
        lines.append("| kernel | first compiled by | specialisations before | after | "
                     "CPU s before | after | wall s before | after |")
        lines.append("|---|---|---|---|---|---|---|---|")
    else:
        lines.append("| kernel | first compiled by | specialisations | CPU s | wall s |")
        lines.append("|---|---|---|---|---|")
    none = dict(sigs=[], cpu=0.0, wall=0.0)
    for key in keys:
        e, o = per.get(key, none), old.get(key, none)
        ref = per.get(key) or old[key]
        name = (f"`{key}`" if key.startswith("fast.") else key) + (
            " (parallel)" if ref["parallel"] else "")
        if before:
            lines.append(f"| {name} | {ref['job']} | {len(o['sigs'])} | {len(e['sigs'])} | "
                         f"{o['cpu']:.2f} | {e['cpu']:.2f} | {o['wall']:.2f} | "
                         f"{e['wall']:.2f} |")
        else:
            lines.append(f"| {name} | {ref['job']} | {len(e['sigs'])} | {e['cpu']:.2f} | "
                         f"{e['wall']:.2f} |")

    def total(p, field):
        return sum(e[field] for e in p.values())

    n_new = sum(len(e["sigs"]) for e in per.values())
    if before:
        n_old = sum(len(e["sigs"]) for e in old.values())
        lines.append(f"| **all kernels** | | {n_old} | {n_new} | **{total(old, 'cpu'):.2f}** | "
                     f"**{total(per, 'cpu'):.2f}** | {total(old, 'wall'):.2f} | "
                     f"{total(per, 'wall'):.2f} |")
    else:
        lines.append(f"| **all kernels** | | {n_new} | **{total(per, 'cpu'):.2f}** | "
                     f"**{total(per, 'wall'):.2f}** |")
    lines.append("")

    def job_rows(run, next_run, label):
        rows = []
        for j in run["jobs"]:
            n = sum(1 for r in run["records"] if r["job"] == j["job"])
            rows.append((f"{j['job']}{label}", n, j["first_cpu"], j["first_wall"],
                         j["warm_wall"]))
        w = next_run["jobs"][0]
        rows.append((f"{w['job']}, next process (cache filled){label}",
                     len(next_run["records"]), w["first_cpu"], w["first_wall"],
                     w["warm_wall"]))
        return rows

    lines.append("| job (in this order, one process) | kernels compiled | first call CPU s | "
                 "first call wall s | second call wall s |")
    lines.append("|---|---|---|---|---|")
    rows = job_rows(cold, warm, "")
    if before:
        rows = [r for pair in zip(job_rows(before[0], before[1], " (before)"), rows)
                for r in pair]
    for name, n, c, w, w2 in rows:
        lines.append(f"| {name} | {n} | {c:.2f} | {w:.2f} | {w2:.2f} |")
    multi = {k: e["sigs"] for k, e in per.items() if len(e["sigs"]) > 1
             and k.startswith("fast.")}
    if multi:
        lines.append("")
        lines.append("Kernels compiled more than once (CPU s of each specialisation):")
        lines.append("")
        for k, sigs in multi.items():
            lines.append(f"- `{k}`: " + "; ".join(
                f"{cpu:.2f} s for `({_short(sig)})`" for sig, cpu, _ in sigs))
    return "\n".join(lines)


def _short(sig: str) -> str:
    """A signature with the records' field types left out (they are long and equal)."""
    import re
    return re.sub(r"(\w+C)\([^()]*\)", r"\1", sig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="160x90")
    ap.add_argument("--jobs", default=",".join(JOBS))
    ap.add_argument("--markdown", action="store_true",
                    help="write the table into docs/performance.md")
    ap.add_argument("--json", default=None, help="also write the raw records here")
    ap.add_argument("--tree", default=str(ROOT),
                    help="the checkout to measure (default: this one)")
    ap.add_argument("--before", default=None,
                    help="the --json of an earlier run, shown beside this one")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    size = tuple(int(x) for x in args.size.split("x"))
    jobs = args.jobs.split(",")
    unknown = [j for j in jobs if j not in JOBS]
    if unknown:
        ap.error(f"unknown jobs {unknown}; choose from {', '.join(JOBS)}")
    if args.child:
        _child(size, jobs)
        return
    with tempfile.TemporaryDirectory(prefix="ssffao-numba-") as cache:
        cold = _run(size, jobs, cache, args.tree)
        warm = _run(size, jobs[:1], cache, args.tree)
    before = None
    if args.before:
        b = json.loads(Path(args.before).read_text())
        before = (b["cold"], b["warm"])
    text = table(cold, warm, before)
    head = (f"Inner {size[0]}x{size[1]} courtyard (+10% guard), Numba {cold['numba']}, "
            f"{cold['threads']} threads, {os.cpu_count()} cores; CPU and wall time of each "
            "compilation, exclusive of the kernels compiled inside it.\n\n")
    print(head + text)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(cold=cold, warm=warm), indent=1))
    if args.markdown:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from _docs import replace_section
        doc = ROOT / "docs" / "performance.md"
        section = f"{BEGIN}\n{head}{text}\n{END}"
        if BEGIN not in doc.read_text(encoding="utf-8"):
            # a freshly generated docs/performance.md: the section goes at its end
            with open(doc, "a", encoding="utf-8") as f:
                f.write(f"\n## Cold compile (generated by benchmarks/compile_time.py)\n\n"
                        f"{BEGIN}\n{END}\n")
        replace_section(doc, BEGIN, END, section)


if __name__ == "__main__":
    main()
