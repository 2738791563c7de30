"""Throughput of ``ssffao bake`` in frames per minute: locally and on a 2-worker Dask
LocalCluster, at inner 320x180 and 1280x720 (the figures of docs/baking.md).

    python benchmarks/bake_throughput.py                    # courtyard orbit
    python benchmarks/bake_throughput.py --frames 8,3 --no-dask

Each configuration bakes an orbit of mesh frames around the procedural courtyard
(rendering included), default settings with the scene's radius, fast path, `.npy` +
`.png` outputs, after a warm-up frame (kernels compiled and cached). The cluster runs two
workers of one thread each (one frame per core); its start-up is reported, not counted.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from ssffao.bake import bake
from ssffao.bench import machine_info, machine_line
from ssffao.settings import Settings


def _run(size, frames, out, **kw):
    t = time.perf_counter()
    rows = bake(["scene:courtyard"], out, settings=Settings(), orbit={"frames": frames},
                size=size, auto_radius=True, progress=False, **kw)
    dt = time.perf_counter() - t
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"{len(bad)} frames failed: {bad[0].get('error')}")
    return 60.0 * frames / dt, dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default="8,3", help="frames at 320x180 and at 1280x720")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)
    n_small, n_large = (int(x) for x in args.frames.split(","))
    print(machine_line(machine_info()), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        _run((320, 180), 1, f"{tmp}/warm")
        for size, n in (((320, 180), n_small), ((1280, 720), n_large)):
            fpm, dt = _run(size, n, f"{tmp}/local-{size[0]}")
            print(f"local {size[0]}x{size[1]}: {fpm:.2f} frames/min ({n} frames, {dt:.1f} s)",
                  flush=True)
        if args.no_dask:
            return
        from distributed import Client, LocalCluster
        t = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address=None) as cluster, \
                Client(cluster) as client:
            print(f"cluster start: {time.perf_counter() - t:.1f} s", flush=True)
            _run((320, 180), 2, f"{tmp}/dask-warm", client=client, threads=1)
            for size, n in (((320, 180), n_small), ((1280, 720), max(n_large, 2))):
                fpm, dt = _run(size, n, f"{tmp}/dask-{size[0]}", client=client, threads=1)
                print(f"dask 2x1 {size[0]}x{size[1]}: {fpm:.2f} frames/min ({n} frames, "
                      f"{dt:.1f} s)", flush=True)
    print(machine_line(machine_info()), flush=True)


if __name__ == "__main__":
    main()
