"""Where ours over-occludes behind columns: the procedural colonnade, ours against the
dense march with the same directions, as numbers and as a heat map.

    python benchmarks/colonnade_bias.py [--size 320x180] [--out docs/img/accuracy]

Prints e_A and the bias (in visibility) of ours minus dense for the default settings and
the one-setting variations of docs/accuracy.md ("The over-occlusion behind columns"),
and writes the heat maps ``colonnade-ours-minus-dense.png`` (the old defaults: window 1, no
split) and ``colonnade-split-minus-dense.png`` (the defaults); red: ours darker than dense.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.metrics import error_summary, save_error_heatmap
from ssffao.settings import Settings

VARIANTS = {
    "default": {},
    "no split (lod_split 0)": {"lod_split": 0.0},
    "old defaults (window 1, no split)": {"sector_scale": 1.0, "lod_split": 0.0},
    "no LOD": {"lod": False},
    "far_spacing 0.5, no split": {"far_spacing": 0.5, "lod_split": 0.0},
}

#: the heat maps written: the old defaults (the over-occlusion) and the defaults
IMAGES = {"old defaults (window 1, no split)": "colonnade-ours-minus-dense.png",
          "default": "colonnade-split-minus-dense.png"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--directions", type=int, default=16)
    ap.add_argument("--out", default="docs/img/accuracy")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))
    g = scene_gbuffer("colonnade", size=(w, h), guard=0.1)
    dense = ambient_obscurance(g, Settings(radius=g.radius, directions=args.directions),
                               method="dense").visibility
    print(f"colonnade {w}x{h}, N={args.directions}, ours against dense (visibility)")
    for name, kw in VARIANTS.items():
        s = Settings(radius=g.radius, directions=args.directions, **kw)
        t = time.process_time()
        ours = ambient_obscurance(g, s).visibility
        cpu = time.process_time() - t
        e = error_summary(dense, ours)
        print(f"  {name:34s} e_A {100 * e['e_A']:.3f}%  bias {100 * e['bias']:+.3f}  "
              f"CPU {cpu:.1f} s")
        if name in IMAGES:
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            save_error_heatmap(out / IMAGES[name], dense, ours, limit=0.1,
                               title=f"colonnade {w}x{h}: ours N={args.directions} ({name}) "
                                     f"minus dense N={args.directions}")


if __name__ == "__main__":
    main()
