"""The benchmark's files: the CSVs, the Markdown tables and the figures they show."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.atomic import atomic_write_text
from .machine import machine_line
from .plots import _pareto_plots, _scaling_plots
from .scaling import _work

if TYPE_CHECKING:  # the run imports this module
    from .run import BenchResult


def _fmt_ms(ms):
    if ms is None or not math.isfinite(ms):
        return "-"
    return f"{ms:.0f}" if ms >= 100 else f"{ms:.1f}" if ms >= 10 else f"{ms:.2f}"


def _write_csv(path, rows, machine):
    """``rows`` as CSV at ``path``, written atomically (a reader never sees half a file)."""
    if not rows:
        atomic_write_text(path, "")
        return
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    cols += ["machine"]
    line = machine_line(machine)
    buf = io.StringIO(newline="")
    wr = csv.DictWriter(buf, fieldnames=cols)
    wr.writeheader()
    for r in rows:
        wr.writerow({**{k: ("" if v is None else v) for k, v in r.items()}, "machine": line})
    atomic_write_text(path, buf.getvalue())


def _write_outputs(result: BenchResult, out: Path) -> list:
    files = []
    _write_csv(out / "results.csv", result.rows, result.machine)
    _write_csv(out / "truth.csv", result.truths, result.machine)
    files += [out / "results.csv", out / "truth.csv"]
    if result.scaling:
        _write_csv(out / "scaling.csv", result.scaling, result.machine)
        files.append(out / "scaling.csv")
    files += _pareto_plots(result, out)
    files += _scaling_plots(result, out)
    if (out / "errors").is_dir():
        files += sorted((out / "errors").glob("*.png"))
    atomic_write_text(out / "results.md", _markdown(result, out))
    files.append(out / "results.md")
    return files



def _markdown(result: BenchResult, out: Path) -> str:
    cfg = result.config
    rows = result.rows
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    lines = [
        f"# Accuracy per millisecond ({cfg.mode} run)", "",
        f"Machine: {machine_line(result.machine)}.", "",
        "Errors against the screen-space ray-traced ground truth on a fixed subset of "
        f"{cfg.truth_receivers} inner non-sky receivers per frame (seeded; the mean of two "
        f"seeds of {cfg.truth_rays} rays each; its own noise, half the mean |seed0 - "
        "seed1|, is listed below). `e_A` = mean |A - A_true| (%), `e<5%` = share of "
        "receivers with error below 0.05 (%), ms = median wall time per frame of "
        f"{cfg.repeats} interleaved runs after a warm-up run (inner size plus "
        f"{cfg.guard:g} guard band per side). Ratios are to ours N=16 and mipmap N=16 of the "
        "same run.", "",
        "Every error is measured against a truth with that noise, so an e_A near it is "
        "inflated by up to about the noise. The CSV also has the bias (mean of AO - AO_true "
        "in visibility; negative = too dark), the largest error, and e_A's standard error "
        "over the subset.", "",
        "Ray-traced rows: the tracer's rate is measured in one process on the subset, "
        f"traced again until at least {cfg.tracer_timed_rays} rays, with its per-frame "
        "cost (sheet mesh, normals, BVH) timed apart; the full frame is that cost plus the "
        "frame's receivers times the rays at that rate, divided by the core count (perfect "
        "scaling assumed, favouring the tracer). The CSV has the rate and the per-frame "
        "cost. Their error is measured on the subset against the ground truth, with a "
        "seed of their own.", "",
    ]
    lines += ["## Ground truth", "",
              "| scene | size | falloff | R | sky | receivers | subset | rays x seeds | "
              "noise (e_A) | seconds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in result.truths:
        lines.append(f"| {t['scene']} | {t['size']} | {t['falloff']} | {t['radius']:g} | "
                     f"{100 * t['sky']:.1f}% | {t['receivers']} | {t['subset']} | "
                     f"{t['rays']} x 2 | {100 * t['noise']:.3f}% | {t['seconds']:.1f} |")
    keys = list(dict.fromkeys((r["size"], r["falloff"]) for r in rows))
    for size, falloff in keys:
        sel = {(r["scene"], r["method"]): r for r in rows
               if r["size"] == size and r["falloff"] == falloff}
        here = [s for s in scenes if any(k[0] == s for k in sel)]
        methods = list(dict.fromkeys(r["method"] for r in rows
                                     if r["size"] == size and r["falloff"] == falloff))
        lines += ["", f"## {size}, {falloff} falloff", "",
                  "| method | " + " | ".join(f"{s} e_A | e<5% | ms" for s in here) + " |",
                  "|---|" + "---|---|---|" * len(here)]
        for m in methods:
            cells = []
            for s in here:
                r = sel.get((s, m))
                cells += (["-"] * 3 if r is None else
                          [f"{100 * r['e_A']:.2f}", f"{100 * r['e_5']:.1f}",
                           _fmt_ms(r["ms"]) + ("*" if r["extrapolated"] else "")])
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines += ["", "\\* from the tracer's measured rate (see above).", "",
                  f"Time ratios ({size}, {falloff}): ms / ms of ours N=16 and of mipmap N=16 "
                  "in the same run, and their geometric means over the scenes.", "",
                  "| method | " + " | ".join(here) + " | geo. mean x ours16 | "
                  "geo. mean x mipmap16 |", "|---|" + "---|" * (len(here) + 2)]
        for m in methods:
            rs = [sel.get((s, m)) for s in here]
            cells = [("-" if r is None or r["x_ours16"] is None else f"{r['x_ours16']:.2f}")
                     for r in rs]

            def geo(col):
                v = [r[col] for r in rs if r is not None and r[col]]
                return f"{math.exp(np.mean(np.log(v))):.2f}" if v else "-"
            lines.append(f"| {m} | " + " | ".join(cells)
                         + f" | {geo('x_ours16')} | {geo('x_mipmap16')} |")
    lines += ["", "## Targets", ""]
    if result.targets:
        lines += ["| target | passed | cases | misses (by how much) |", "|---|---|---|---|"]
        for target in dict.fromkeys(t["target"] for t in result.targets):
            ts = [t for t in result.targets if t["target"] == target]
            bad = [t for t in ts if not t["passed"]]
            miss = "; ".join(f"{t['scene']} {t['size']} {t['falloff']}: {t['detail']}"
                             for t in bad) or "none"
            lines.append(f"| {target} | {len(ts) - len(bad)}/{len(ts)} | {len(ts)} | {miss} |")
        lines += ["", "All cases:", "", "| target | case | measured | passed |",
                  "|---|---|---|---|"]
        for t in result.targets:
            lines.append(f"| {t['target']} | {t['scene']} {t['size']} {t['falloff']} | "
                         f"{t['detail']} | {'yes' if t['passed'] else '**no**'} |")
    else:
        lines.append("No target could be checked (it needs ours N=16/32 with mipmap N=16, "
                     "dense N=32 or ray-traced 64 rpp in the same run).")
    pareto = sorted(out.glob("pareto-*.png"))
    if pareto:
        lines += ["", "## Time against error", ""]
        lines += [f"![{p.stem}]({p.name})" for p in pareto]
    errs = sorted((out / "errors").glob("*.png")) if (out / "errors").is_dir() else []
    if errs:
        lines += ["", f"## Error images ({cfg.image_scene})", "",
                  "Left: the method's AO over the full frame. Right: \"error x 5\" at the "
                  "ground-truth receivers, a sparse scatter of exactly the errors that enter "
                  "e_A (white = no error, black = 0.2 or more; no second, noisier full-frame "
                  "reference is involved).", ""]
        lines += [f"![{p.stem}](errors/{p.name})" for p in errs]
    if result.scaling:
        lines += ["", "## Scaling", ""]
        sc = result.scaling
        lines += [f"Scene {sc[0]['scene']}, {cfg.scaling_repeats} timed run(s) after a "
                  "warm-up, medians in ms.", ""]
        for check, title in (("radius", "Time against AO radius (R x factor)"),
                             ("resolution", "Time against resolution"),
                             ("threads", "Time against Numba threads")):
            rs = [r for r in sc if r["check"] == check]
            if not rs:
                continue
            values = list(dict.fromkeys(r["value"] for r in rs))
            series = list(dict.fromkeys((r["method"], r["falloff"]) for r in rs))
            if check == "resolution":
                heads = [next(r["size"] for r in rs if r["value"] == v) for v in values]
            else:
                heads = [f"{v:g}" for v in values]

            def table(cell_of, what):
                out_lines = [f"{what}:", "", "| method | falloff "
                             + "".join(f"| {h} " for h in heads) + "|",
                             "|---|---|" + "---|" * len(values)]
                for m, fo in series:
                    cells = []
                    for v in values:
                        r = next((r for r in rs if r["value"] == v and r["method"] == m
                                  and r["falloff"] == fo), None)
                        cells.append("-" if r is None else cell_of(r))
                    out_lines.append(f"| {m} | {fo} | " + " | ".join(cells) + " |")
                return out_lines

            lines += [f"### {title}", ""] + table(lambda r: _fmt_ms(r["ms"]), "ms per frame")
            if check == "resolution":
                lines += [""] + table(lambda r: _fmt_ms(r["ms"] / r["value"]),
                                      "ms per inner megapixel")
            if check == "radius":
                lines += [""] + table(lambda r: f"{_work(r):.3f}",
                                      "samples taken (near + far field, millions): the "
                                      "work, free of timing noise")
            lines += ["", f"![scaling-{check}](scaling-{check}.png)", ""]
        rs = [r for r in sc if r["check"] == "skips"]
        if rs:
            lines += ["### What the skips save", "",
                      f"{rs[0]['method']}, {rs[0]['scene']} {rs[0]['size']} "
                      f"({100 * rs[0]['sky']:.0f}% sky).", "",
                      "| falloff | skips | ms | receivers | far samples | stopped by reach | "
                      "proxy steps built | skipped | LOD levels skipped |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for r in rs:
                def c(k):
                    v = r.get(k)
                    return "-" if v is None else f"{v:,}"
                lines.append(f"| {r['falloff']} | {r['value']} | {_fmt_ms(r['ms'])} | "
                             f"{c('receivers')} | {c('far_samples')} | {c('stopped_by_reach')} "
                             f"| {c('proxy_steps_built')} | "
                             f"{c('proxy_steps_skipped')} | {c('lod_levels_skipped')} |")
            lines += ["", "![skips](skips.png)"]
    lines += ["", "Files: `results.csv` (one row per scene, size, falloff and method), "
              "`truth.csv`, `scaling.csv`; every row names the machine."]
    return "\n".join(lines) + "\n"
