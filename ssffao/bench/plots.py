"""The benchmark's figures: Pareto plots of time against error, scaling plots and error
images. matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .machine import machine_line
from .scaling import _work

_COLORS = {"ours": "#d62728", "mipmap": "#1f77b4", "sparse": "#2ca02c", "dense": "#9467bd",
           "ray-traced": "#7f7f7f"}


def _save(fig, path) -> None:
    """``fig`` as ``path`` (the format by its extension), written atomically."""
    from ..io.atomic import atomic_target
    with atomic_target(path, keep_extension=True) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or None)


def _pareto_front(points):
    """Indices of the points no other point beats in both time and error."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _pareto_plots(result, out):
    files = []
    cases = {}
    for r in result.rows:
        cases.setdefault((r["scene"], r["size"], r["falloff"]), []).append(r)
    noise = {(t["scene"], t["size"], t["falloff"]): t["noise"] for t in result.truths}
    for (scene, size, falloff), rs in cases.items():
        fig, (ax,) = _figure(7.5, 5, result.machine)
        pts = [(r["ms"], 100 * r["e_A"]) for r in rs]
        for r, (x, y) in zip(rs, pts):
            ax.scatter([x], [y], color=_COLORS.get(r["family"], "k"), s=18,
                       marker="^" if r["extrapolated"] else "o", zorder=3)
            ax.annotate(r["method"], (x, y), fontsize=5.5, xytext=(3, 2),
                        textcoords="offset points")
        front = _pareto_front(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], color="0.6", lw=0.8,
                zorder=1, label="Pareto front")
        n = noise.get((scene, size, falloff))
        if n is not None:
            ax.axhline(100 * n, color="0.6", ls=":", lw=0.8,
                       label=f"ground-truth noise {100 * n:.2f}%")
        for fam, c in _COLORS.items():
            if any(r["family"] == fam for r in rs):
                ax.scatter([], [], color=c, s=18, label=fam,
                           marker="^" if fam == "ray-traced" else "o")
        ax.set_xscale("log")
        ax.set_xlabel("ms per frame (median; ray-traced: from its rate, triangles)")
        ax.set_ylabel("e_A (%)")
        ax.set_ylim(bottom=0)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
        ax.set_title(f"{scene} {size}, {falloff} falloff: time against error", fontsize=9)
        path = out / f"pareto-{scene}-{size}-{falloff}.png"
        _save(fig, path)
        files.append(path)
    return files


def _figure(width, height, machine, panels=1):
    """A figure with ``panels`` axes side by side and the machine named in its footer."""
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine
    fig = Figure(figsize=(width, height), dpi=110,
                 layout=ConstrainedLayoutEngine(rect=(0, 0.04, 1, 0.96)))
    fig.text(0.01, 0.008, machine_line(machine), fontsize=5, color="0.4")
    return fig, fig.subplots(1, panels, squeeze=False)[0]



def _scaling_plots(result, out):
    if not result.scaling:
        return []
    files = []
    by = {}
    for r in result.scaling:
        by.setdefault(r["check"], []).append(r)

    def line_plot(check, title, xlabel, ylabel="ms per frame (median)", fn=None,
                  work=False):
        rs = by.get(check, [])
        if not rs:
            return
        fig, axes = _figure(10 if work else 6.5, 4.2, result.machine, 2 if work else 1)
        series = {}
        for r in rs:
            series.setdefault((r["method"], r["falloff"]), []).append(r)
        panels = [(axes[0], fn or (lambda r: r["ms"]), ylabel)]
        if work:
            panels.append((axes[1], _work, "samples taken, millions (near + far)"))
        for ax, y_of, label in panels:
            for (m, fo), pts in series.items():
                pts.sort(key=lambda r: r["value"])
                fam = "ours" if m.startswith("ours") else m.split()[0]
                ax.plot([r["value"] for r in pts], [y_of(r) for r in pts], marker="o",
                        color=_COLORS.get(fam, "k"), ls="-" if fo == "rational" else "--",
                        label=f"{m}, {fo}")
            ax.set_xscale("log", base=2)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(label)
            ax.set_ylim(bottom=0)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(title, fontsize=9)
        path = out / f"scaling-{check}.png"
        _save(fig, path)
        files.append(path)

    r0 = result.scaling[0]
    line_plot("radius", f"time against AO radius ({r0['scene']} {r0['size']})",
              "AO radius / the scene's R", work=True)
    line_plot("resolution", f"time per megapixel against resolution ({r0['scene']})",
              "inner megapixels", "ms per inner megapixel", fn=lambda r: r["ms"] / r["value"])
    line_plot("threads", f"time against Numba threads ({r0['scene']} {r0['size']})",
              "threads")
    rs = by.get("skips", [])
    if rs:
        fig, axes = _figure(10, 4.2, result.machine, 2)
        labels = list(dict.fromkeys(r["value"] for r in rs))
        falloffs = list(dict.fromkeys(r["falloff"] for r in rs))
        width = 0.8 / len(falloffs)
        x = np.arange(len(labels))
        for ax, y_of, ylabel in ((axes[0], lambda r: r["ms"], "ms per frame (median)"),
                                 (axes[1], lambda r: (r.get("far_samples") or 0) / 1e6,
                                  "far-field samples, millions")):
            for j, fo in enumerate(falloffs):
                ys = [next(y_of(r) for r in rs if r["value"] == lab and r["falloff"] == fo)
                      for lab in labels]
                ax.bar(x + j * width, ys, width, label=f"{fo} falloff")
            ax.set_xticks(x + width * (len(falloffs) - 1) / 2)
            ax.set_xticklabels(labels, fontsize=6.5, rotation=20)
            ax.set_ylabel(ylabel)
            ax.set_ylim(0, 1.2 * max(ax.get_ylim()[1], 1e-9))
            ax.legend(fontsize=7, ncols=len(falloffs), loc="upper center")
        fig.suptitle(f"what the skips save: {rs[0]['method']}, {rs[0]['scene']} "
                     f"{rs[0]['size']} ({100 * rs[0]['sky']:.0f}% sky)", fontsize=9)
        path = out / "skips.png"
        _save(fig, path)
        files.append(path)
    return files



def _image_writer(folder: Path, scene, gbuffer, truth, machine):
    """A callback writing ``errors/<scene>-<method>.png``: the method's AO (left) and its
    "error x 5" on the ground-truth receivers (right: a sparse scatter of the very errors
    that enter ``e_A``; white = no error, black = 0.2 or more, on a blue-grey ground)."""
    folder.mkdir(parents=True, exist_ok=True)
    h, w = gbuffer.inner_shape
    _scatter_figure(folder / f"{scene}-truth.png", None, truth, 1 - truth.values,
                    f"{scene}: ground truth AO at {len(truth.rows)} receivers "
                    f"({truth.rays} rays x 2, noise {100 * truth.noise:.2f}%)", (h, w),
                    machine, cmap="gray", ground="#c9a0a0", label="AO")

    def write(method, run, err):
        err_img = np.clip(1 - 5 * np.abs(run.values - truth.values), 0, 1)
        title = (f"{scene} {w}x{h}, {method.name}: e_A {100 * err['e_A']:.2f}%, "
                 f"e<5% {100 * err['e_5']:.1f}%")
        left = None if run.frame is None else 1 - run.frame
        _scatter_figure(folder / f"{scene}-{method.slug}.png", left, truth, err_img, title,
                        (h, w), machine, cmap="gray", ground="#b8c8dc", label="error x 5")
    return write


def _scatter_figure(path, ao, truth, values, title, shape, machine, *, cmap, ground, label):
    h, w = shape
    panels = 1 if ao is None else 2
    fig, axes = _figure(5.2 * panels, 5.2 * h / w + 0.9, machine, panels)
    # a marker of about one pixel at this figure size, at least a visible dot
    px = 5.2 * 72 / w
    size = max(2.0, (1.6 * px) ** 2)
    if ao is not None:
        axes[0].imshow(ao, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
        axes[0].set_title("AO (full frame)", fontsize=8)
    ax = axes[-1]
    ax.set_facecolor(ground)
    sc = ax.scatter(truth.cols + 0.5, truth.rows + 0.5, c=values, cmap=cmap, vmin=0, vmax=1,
                    s=size, marker="s", linewidths=0)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_title(f"{label} at the ground-truth receivers", fontsize=8)
    fig.colorbar(sc, ax=ax, fraction=0.03, pad=0.02)
    for a in axes:
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(title, fontsize=9)
    _save(fig, path)
