"""Regenerate docs/accuracy.md: every method against the screen-space ray-traced reference.

    python benchmarks/accuracy.py                    # all scenes found, 320x180
    python benchmarks/accuracy.py --scenes sponza,courtyard --rays 1024

The reference of each scene is the mean of two seeds of the screen-space ray tracer
(cached on disk, see ssffao.evaluation); its noise is quoted as half the e_A between the
two seeds (the expected error of their mean). Methods run on the fast path, which agrees
with the NumPy reference to about 1e-13 (the property suite checks it).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from ssffao.evaluation import cached_reference, scene_gbuffer, scene_names
from ssffao.falloff import make_falloff
from ssffao.metrics import error_image, error_summary, save_png
from ssffao.settings import Settings

ROWS = [
    ("dense N=16", "dense", dict(directions=16)),
    ("dense N=32", "dense", dict(directions=32)),
    ("dense N=64", "dense", dict(directions=64)),
    ("ours N=16", "ssffao", dict(directions=16)),
    ("ours N=16, 2 views", "ssffao", dict(directions=16, views=2)),
    ("ours N=16, no LOD", "ssffao", dict(directions=16, lod=False)),
    ("ours N=16, 2 views, no LOD", "ssffao", dict(directions=16, views=2, lod=False)),
    ("ours N=32", "ssffao", dict(directions=32)),
    ("ours N=32, 2 views", "ssffao", dict(directions=32, views=2)),
    ("ours N=32, no LOD", "ssffao", dict(directions=32, lod=False)),
    ("ours N=32, 2 views, no LOD", "ssffao", dict(directions=32, views=2, lod=False)),
    ("mipmap N=16", "mipmap", dict(directions=16)),
    ("mipmap N=32", "mipmap", dict(directions=32)),
    ("sparse N=16", "sparse", dict(directions=16)),
    ("ours N=16, falloff at end point", "ssffao", dict(directions=16,
                                                       falloff_distance="endpoint")),
    ("mipmap N=16, falloff at end point", "mipmap", dict(directions=16,
                                                         falloff_distance="endpoint")),
]


def _slug(name):
    return "".join(ch if ch.isalnum() else "-" for ch in name.lower()).strip("-").replace("--", "-")


def main(argv=None):
    from ssffao.fast.combine import ambient_obscurance

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=None, help="comma-separated (default: all found)")
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--rays", type=int, default=1024, help="rays per pixel per seed")
    ap.add_argument("--cache", default=None)
    ap.add_argument("--out", default="docs/accuracy.md")
    ap.add_argument("--images", default="docs/img/accuracy")
    ap.add_argument("--image-scene", default="courtyard",
                    help="scene of the error images (procedural by default: the real "
                         "scenes' licences do not cover committing renderings of them)")
    args = ap.parse_args(argv)
    size = tuple(int(x) for x in args.size.split("x"))
    scenes = args.scenes.split(",") if args.scenes else scene_names()
    images = Path(args.images)
    images.mkdir(parents=True, exist_ok=True)
    table = {}
    notes = {}
    for name in scenes:
        g = scene_gbuffer(name, size=size, cache=args.cache)
        f = make_falloff("rational", g.radius)
        t0 = time.perf_counter()
        r0 = cached_reference(g, f, rays=args.rays, seed=0, cache=args.cache, progress=True)
        r1 = cached_reference(g, f, rays=args.rays, seed=1, cache=args.cache, progress=True)
        mask = np.isfinite(g.depth[g.inner])
        ref = (r0 + r1) / 2
        noise = float(np.mean(np.abs(r0 - r1)[mask]) / 2)
        notes[name] = dict(radius=g.radius, sky=float(1 - mask.mean()), noise=noise,
                           ref_seconds=time.perf_counter() - t0)
        print(f"{name}: R={g.radius:g}, sky {100 * (1 - mask.mean()):.1f}%, reference noise "
              f"{100 * noise:.3f}%", flush=True)
        if name == args.image_scene:
            save_png(images / f"{name}-reference.png", 1 - ref)
        for label, method, kw in ROWS:
            s = Settings(radius=g.radius, **kw)
            t = time.perf_counter()
            a = ambient_obscurance(g, s, method=method).obscurance
            dt = time.perf_counter() - t
            summary = error_summary(1 - ref, 1 - a, mask=mask)
            summary["seconds"] = dt
            table.setdefault(label, {})[name] = summary
            if name == args.image_scene:
                save_png(images / f"{name}-{_slug(label)}.png", 1 - a)
                save_png(images / f"{name}-{_slug(label)}-err5.png",
                         error_image(ref, a, mask=mask))
            print(f"  {label:38s} e_A {100 * summary['e_A']:.3f}%  "
                  f"e<5% {100 * summary['e_5']:.1f}%  bias {100 * summary['bias']:+.3f}%  "
                  f"({dt:.1f} s)", flush=True)
    write_markdown(Path(args.out), table, notes, scenes, size, args, images)
    (Path(args.out).with_suffix(".json")).write_text(json.dumps(
        {"table": table, "scenes": notes, "size": size, "rays": args.rays}, indent=1))


def write_markdown(path, table, notes, scenes, size, args, images):
    w, h = size
    lines = [
        "# Accuracy against the ray-traced reference",
        "",
        f"Inner {w}x{h} (+10% guard per side), rational falloff `1/(1+(d/R)^2)` with each "
        "scene's radius, errors over inner non-sky pixels against the screen-space "
        f"ray-traced reference (mean of two seeds of {args.rays} stratified rays per "
        "pixel). `e_A` = mean |AO - AO_ref|, `e<5%` = share of pixels with error below "
        "0.05, bias = mean(AO - AO_ref) in visibility (negative: too dark, over-occluded).",
        "Methods on the fast path (identical to the NumPy reference to ~1e-13). "
        "Regenerate with:",
        "",
        "```bash",
        f"python benchmarks/accuracy.py --size {w}x{h} --rays {args.rays}",
        "```",
        "",
        f"Machine: {platform.processor() or platform.machine()}, "
        f"{__import__('os').cpu_count()} cores; generated "
        f"{time.strftime('%Y-%m-%d')}.",
        "",
        "## Scenes and reference noise",
        "",
        "| scene | R | sky | reference noise (e_A of the mean of 2 seeds) |",
        "|---|---|---|---|",
    ]
    for s in scenes:
        n = notes[s]
        lines.append(f"| {s} | {n['radius']:g} | {100 * n['sky']:.1f}% | "
                     f"{100 * n['noise']:.3f}% |")
    for metric, title, fmt in (("e_A", "e_A (lower is better)", "{:.2f}"),
                               ("e_5", "e<5% (higher is better)", "{:.1f}"),
                               ("bias", "bias of visibility", "{:+.2f}")):
        lines += ["", f"## {title}, %", "",
                  "| method | " + " | ".join(scenes) + " | mean |",
                  "|---|" + "---|" * (len(scenes) + 1)]
        for label, _, _ in ROWS:
            vals = [100 * table[label][s][metric] for s in scenes]
            lines.append(f"| {label} | " + " | ".join(fmt.format(v) for v in vals)
                         + f" | {fmt.format(float(np.mean(vals)))} |")
    lines += ["", f"## Error images ({args.image_scene})", "",
              "\"Error x 5\": white = no error, black = error of 0.2 or more.", ""]
    rel = Path("img") / images.name
    lines.append(f"Reference: ![reference]({rel}/{args.image_scene}-reference.png)")
    lines.append("")
    lines.append("| method | AO | error x 5 |")
    lines.append("|---|---|---|")
    for label, _, _ in ROWS:
        slug = _slug(label)
        lines.append(f"| {label} | ![]({rel}/{args.image_scene}-{slug}.png) | "
                     f"![]({rel}/{args.image_scene}-{slug}-err5.png) |")
    analysis = Path(__file__).with_name("accuracy_analysis.md")
    if analysis.exists():
        lines += ["", analysis.read_text().rstrip()]
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
