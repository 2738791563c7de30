"""The near-field radius against resolution: time against error, as a plot.

    python benchmarks/near_radius.py                 # Sponza and Sibenik, 3 sizes, 5 radii
    python benchmarks/near_radius.py --scenes sponza --sizes 320x180,1280x720

Ours N=16 with the default settings but ``near_radius`` (pixels), against the benchmark's
ground truth (``ssffao.bench.truth.ground_truth``: 4096 rays x 2 seeds on 4096
receivers, cached), e_A and the frame's CPU time (``time.process_time``, two threads,
kernels warm). Writes ``docs/img/accuracy/near-radius.png`` (left: e_A against the
radius per size; right: e_A against CPU time per size) and ``near-radius.json`` beside
it, and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


from ssffao.bench.truth import ground_truth
from ssffao.evaluation import scene_gbuffer
from ssffao.falloff import make_falloff
from ssffao.fast.combine import ambient_obscurance
from ssffao.metrics import error_summary
from ssffao.settings import Settings

RADII = (4.0, 8.0, 16.0, 24.0, 32.0)
OUT = Path(__file__).resolve().parent.parent / "docs" / "img" / "accuracy"


def measure(scenes, sizes, radii):
    rows = []
    for scene in scenes:
        for w, h in sizes:
            g = scene_gbuffer(scene, size=(w, h), guard=0.1)
            gt = ground_truth(g, make_falloff("rational", g.radius))
            ambient_obscurance(g, Settings(radius=g.radius))          # warm
            for r in radii:
                s = Settings(radius=g.radius, near_radius=r)
                t0 = time.process_time()
                res = ambient_obscurance(g, s)
                cpu = time.process_time() - t0
                e = error_summary(gt.values, res.obscurance[gt.rows, gt.cols])
                rows.append({"scene": scene, "size": f"{w}x{h}", "near_radius": r,
                             "e_A": e["e_A"], "e_5": e["e_5"], "cpu_s": cpu,
                             "truth_noise": gt.noise})
                print(f"{scene} {w}x{h} near {r:g}: e_A {100 * e['e_A']:.3f}% "
                      f"({cpu:.1f} CPU s)", flush=True)
    return rows


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = sorted({r["scene"] for r in rows})
    sizes = sorted({r["size"] for r in rows}, key=lambda s: int(s.split("x")[0]))
    fig, axes = plt.subplots(len(scenes), 2, figsize=(9, 3.2 * len(scenes)), squeeze=False)
    for i, scene in enumerate(scenes):
        for size in sizes:
            sel = [r for r in rows if r["scene"] == scene and r["size"] == size]
            rad = [r["near_radius"] for r in sel]
            err = [100 * r["e_A"] for r in sel]
            axes[i, 0].plot(rad, err, "o-", label=size)
            axes[i, 1].plot([r["cpu_s"] for r in sel], err, "o-", label=size)
            for r in sel:
                axes[i, 1].annotate(f"{r['near_radius']:g}", (r["cpu_s"], 100 * r["e_A"]),
                                    fontsize=7, xytext=(3, 3), textcoords="offset points")
        axes[i, 0].axvline(16, color="grey", lw=0.8, ls=":")
        axes[i, 0].set(title=f"{scene}: e_A against the near radius",
                       xlabel="near_radius (px)", ylabel="e_A (%)")
        axes[i, 1].set(title=f"{scene}: e_A against CPU time (labels: px)",
                       xlabel="CPU s per frame (2 threads)", ylabel="e_A (%)", xscale="log")
        axes[i, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sponza,sibenik")
    ap.add_argument("--sizes", default="320x180,1280x720,1920x1080")
    ap.add_argument("--radii", default=",".join(f"{r:g}" for r in RADII))
    args = ap.parse_args()
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    rows = measure(args.scenes.split(","), sizes, [float(r) for r in args.radii.split(",")])
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "near-radius.json").write_text(json.dumps(rows, indent=1) + "\n")
    plot(rows, OUT / "near-radius.png")
    radii = sorted({r["near_radius"] for r in rows})
    print("\n| scene, size | " + " | ".join(f"{r:g} px" for r in radii) + " |")
    print("|---|" + "---|" * len(radii))
    for key in dict.fromkeys((r["scene"], r["size"]) for r in rows):
        cells = [next(x for x in rows if (x["scene"], x["size"]) == key and
                      x["near_radius"] == r) for r in radii]
        print(f"| {key[0]} {key[1]} | " + " | ".join(
            f"{100 * c['e_A']:.3f}%, {c['cpu_s']:.1f} s" for c in cells) + " |")
    print(f"wrote {OUT / 'near-radius.png'}")


if __name__ == "__main__":
    main()
