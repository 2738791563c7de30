"""Time and error of the bake methods on mesh scenes: ours (screen space) against the
object-space tracer (the figures of docs/baking.md, "Choosing a method").

    python benchmarks/bake_methods.py                 # courtyard, and Sponza if present
    python benchmarks/bake_methods.py --scenes scene:courtyard --size 160x90

One frame per scene, seen from the scene's own camera, inner ``--size`` plus a 10% guard
band, the scene's radius, the rational falloff (``--falloff`` for another). Every method bakes that frame through
:func:`ssffao.bake.bake` (after a warm-up frame: kernels compiled and cached), so the
times are what a baker sees: ``seconds`` is the AO (or tracing) time of the frame's row,
``total`` the whole frame (rendering the G-buffer and writing the files included).

The truth is the object-space tracer with ``--truth-rays`` rays per pixel on every
``--stride``-th inner pixel in each axis, traced twice with different seeds: the
``e_A`` between the two, divided by sqrt 2, is the noise of one of them (the floor
under every error of the table). The screen-space reference (``--truth-rays`` rays per
pixel on the same pixels, :func:`ssffao.raytrace.screen_space_reference`) is measured
against the truth too: it is the model every screen-space method approximates, so its
error is what screen space as such cannot see, whatever the method. Errors are ``e_A`` (mean absolute visibility error),
``e_<5%`` (share of pixels off by less than 0.05) and the bias (mean signed error:
positive is brighter than the truth) on those pixels, non-sky only.
"""

from __future__ import annotations

import argparse
import math
import tempfile

import numpy as np

from ssffao.bake import bake, discover_frames
from ssffao.falloff import FALLOFF_NAMES
from ssffao.bench import machine_info, machine_line
from ssffao.io import load_ao
from ssffao.metrics import bias, mean_abs_error, share_below
from ssffao.raytrace import object_space_reference, screen_space_reference
from ssffao.scenes.render import mesh_to_view
from ssffao.settings import Settings

METHODS = [("ssffao", {"settings": Settings(directions=16)}, "ours, N = 16 (default)"),
           ("ssffao", {"settings": Settings(directions=32)}, "ours, N = 32"),
           ("object-space", {"rays": 64}, "object-space, 64 rays"),
           ("object-space", {"rays": 256}, "object-space, 256 rays (default)"),
           ("object-space", {"rays": 1024}, "object-space, 1024 rays")]


def _truth(frame, g, falloff, rays, stride):
    rs, cs = g.inner
    inner = g.depth[rs, cs]
    rows, cols = np.meshgrid(np.arange(stride // 2, inner.shape[0], stride),
                             np.arange(stride // 2, inner.shape[1], stride), indexing="ij")
    keep = np.isfinite(inner[rows, cols])
    rows, cols = rows[keep], cols[keep]
    mesh, _ = frame.mesh_source()
    view = mesh_to_view(mesh, g.view_matrix)
    a = [object_space_reference(g, view, falloff, rays=rays, seed=s, pixels=(rows, cols))
         for s in (101, 202)]
    return (rows, cols), 1 - a[0], mean_abs_error(1 - a[0], 1 - a[1]) / math.sqrt(2)


def _scene(scene, size, truth_rays, stride, falloff, rows, tmp):
    [frame] = discover_frames([scene], size=size)
    g = frame.load()
    radius = float(g.radius)
    truth_px, truth, noise = _truth(frame, g, Settings(falloff=falloff, radius=radius).falloff_fn,
                                    truth_rays, stride)
    sky = float(np.mean(~np.isfinite(g.depth[g.inner])))
    print(f"\n{scene}: inner {size[0]}x{size[1]} + guard {g.gx}x{g.gy}, {falloff} falloff, "
          f"radius {radius:g}, "
          f"sky {100 * sky:.0f}%; truth: object-space, {truth_rays} rays on "
          f"{truth.size} pixels (every {stride}th), its noise e_A {100 * noise:.2f}%")
    print("| method | AO s | frame s | e_A | e_<5% | bias |\n|---|---|---|---|---|---|")
    model = 1 - screen_space_reference(g, Settings(falloff=falloff, radius=radius).falloff_fn,
                                       rays=truth_rays, seed=303, pixels=truth_px)
    print(f"| screen-space reference, {truth_rays} rays (the model) | | | "
          f"{100 * mean_abs_error(truth, model):.2f}% | {100 * share_below(truth, model):.1f}% "
          f"| {100 * bias(truth, model):+.2f}% |", flush=True)
    for i, (method, kw, label) in enumerate(METHODS):
        if i not in rows:
            continue
        kw = dict(kw)
        settings = kw.pop("settings", Settings()).replace(falloff=falloff, radius=radius)
        [row] = bake([frame], f"{tmp}/{scene.replace(':', '_')}-{i}", method=method,
                     settings=settings, progress=False, **kw)
        if row["status"] != "ok":
            raise RuntimeError(f"{scene} {label}: {row.get('error')}")
        ao = load_ao(f"{tmp}/{scene.replace(':', '_')}-{i}/{row['outputs']['ao']}")[truth_px]
        print(f"| {label} | {row['seconds']:.2f} | {row['total_seconds']:.2f} | "
              f"{100 * mean_abs_error(truth, ao):.2f}% | {100 * share_below(truth, ao):.1f}% | "
              f"{100 * bias(truth, ao):+.2f}% |", flush=True)


def main(argv=None):
    from ssffao.scenes.mesh import shared_scenes_dir
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=None,
                    help="comma-separated (default: scene:courtyard, and shared:sponza "
                         "when the shared scenes are there)")
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--truth-rays", type=int, default=4096)
    ap.add_argument("--stride", type=int, default=4)
    ap.add_argument("--falloff", default="rational", choices=FALLOFF_NAMES)
    ap.add_argument("--rows", default=",".join(str(i) for i in range(len(METHODS))),
                    help="which bake rows to run: indices into "
                         + "; ".join(f"{i} {m[2]}" for i, m in enumerate(METHODS))
                         + " (empty: the references alone)")
    args = ap.parse_args(argv)
    size = tuple(int(x) for x in args.size.split("x"))
    scenes = args.scenes.split(",") if args.scenes else (
        ["scene:courtyard"] + (["shared:sponza"] if shared_scenes_dir() else []))
    print(machine_line(machine_info()), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        warm = discover_frames(["scene:courtyard"], size=(64, 36))
        bake(warm, f"{tmp}/warm", settings=Settings(directions=16), progress=False)
        bake(warm, f"{tmp}/warm32", settings=Settings(directions=32), progress=False)
        for scene in scenes:
            _scene(scene, size, args.truth_rays, args.stride, args.falloff,
                   {int(i) for i in args.rows.split(",") if i}, tmp)
    print("\n" + machine_line(machine_info()), flush=True)


if __name__ == "__main__":
    main()
