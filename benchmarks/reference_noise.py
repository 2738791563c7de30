"""Monte Carlo noise and speed of the two ray-traced references.

    python benchmarks/reference_noise.py                    # Sponza if present, else courtyard
    python benchmarks/reference_noise.py --scene conference --rays 256,1024

For each inner size (320x180 and 1280x720, +10% guard) and rays per pixel: both
references on a fixed, seeded subset of receivers (4096 inner non-sky pixels,
``np.random.default_rng(0)``), with seeds 0 and 1. Reported: the e_A between the two
seeds (the noise of one run is that divided by about sqrt(2); the mean of the two has
half of it), the mean A, and rays per second over all worker processes (Embree traces
serially per process, so the references use one process per core).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ssffao.bench import machine_info, machine_line, truth_pixels
from ssffao.evaluation import _spec, scene_gbuffer, scene_names
from ssffao.falloff import make_falloff
from ssffao.raytrace import object_space_reference, screen_space_reference
from ssffao.scenes.render import mesh_to_view


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--sizes", default="320x180,1280x720")
    ap.add_argument("--rays", default="256,1024")
    ap.add_argument("--receivers", type=int, default=4096)
    args = ap.parse_args(argv)
    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    print(machine_line(machine_info()), flush=True)
    spec = _spec(scene)
    print("| scene | size | reference | rays/px | e_A seed 0 vs 1 | mean A | rays/s |")
    print("|---|---|---|---|---|---|---|")
    for size in args.sizes.split(","):
        w, h = (int(x) for x in size.split("x"))
        g = scene_gbuffer(scene, size=(w, h))
        f = make_falloff("rational", g.radius)
        rows, cols = truth_pixels(g, args.receivers, seed=0)
        mesh_view = mesh_to_view(spec.mesh, g.view_matrix)
        for rays in (int(x) for x in args.rays.split(",")):
            for name, fn in (("screen-space", lambda **kw: screen_space_reference(g, f, **kw)),
                             ("object-space", lambda **kw: object_space_reference(
                                 g, mesh_view, f, **kw))):
                out = []
                rate = []
                for seed in (0, 1):
                    t = time.perf_counter()
                    a, st = fn(rays=rays, seed=seed, pixels=(rows, cols), return_stats=True)
                    dt = time.perf_counter() - t
                    out.append(a)
                    rate.append(st.rays / dt)
                e = float(np.mean(np.abs(out[0] - out[1])))
                print(f"| {scene} | {w}x{h} | {name} | {rays} | {100 * e:.3f}% | "
                      f"{float(np.mean(out[0])):.4f} | {np.mean(rate) / 1e6:.2f} M |", flush=True)
    print(machine_line(machine_info()), flush=True)


if __name__ == "__main__":
    main()
