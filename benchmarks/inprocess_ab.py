"""The speed of this checkout against another tree, frames alternated in one process.

    python benchmarks/inprocess_ab.py G.npz RADIUS BASE_TREE [--far-only] [--rounds 2]
    python benchmarks/inprocess_ab.py G.npz 3 ../base --method mipmap --directions 32

``BASE_TREE`` is a git worktree of the commit to compare against. Both trees' ``ssffao``
packages are copied under two package names (``ssffao_now``, ``ssffao_base``) into
``--work`` (default: a temporary folder) and imported into this one process, so that
their kernels compile and cache apart. After a warm-up frame of each, frames alternate
in turn (now, base, then base, now: ``_baseline.in_turn``), ``--rounds`` times four
frames, and each frame's process CPU time is summed per tree.

Fresh processes in turn (``baseline_ab.py``) compare whole runs minutes apart. On a
shared host whose speed drifts by tens of percent in minutes, two such alternations of
the same two codes have disagreed by 1.5x, where frames seconds apart in one process gave
1.00x (docs/performance.md, "The raises deferred"). Both trees must import with relative
imports only, as ``ssffao`` does (the copies are checked to be what was imported), and
need only ``load_gbuffer``, ``Settings`` and ``ssffao.fast.combine.ambient_obscurance``.
The obscurance of the two is compared too: equal bit for bit, or its largest difference.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _baseline import in_turn  # benchmarks/, the script's folder

ROOT = Path(__file__).resolve().parents[1]


def copy_package(tree: Path, name: str, work: Path) -> None:
    """``tree/ssffao`` copied to ``work/name`` (an existing copy is replaced)."""
    dst = work / name
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(tree / "ssffao", dst, ignore=shutil.ignore_patterns("__pycache__"))


def load(name: str, work: Path):
    """``(package, combine module, gbuffer module)`` of the copy ``work/name``."""
    pkg = importlib.import_module(name)
    if not Path(pkg.__file__).resolve().is_relative_to(work.resolve()):
        sys.exit(f"{name} was imported from {pkg.__file__}, not from its copy in {work}")
    return (pkg, importlib.import_module(f"{name}.fast.combine"),
            importlib.import_module(f"{name}.gbuffer"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gbuffer", help="the G-buffer (.npz) to time")
    ap.add_argument("radius", type=float, help="the falloff radius")
    ap.add_argument("base_tree", help="a git worktree of the commit to compare against")
    ap.add_argument("--rounds", type=int, default=2,
                    help="rounds of four frames (now, base, base, now)")
    ap.add_argument("--far-only", action="store_true")
    ap.add_argument("--method", default="ssffao")
    ap.add_argument("--directions", type=int, default=16)
    ap.add_argument("--work", default=None,
                    help="folder for the two copies and their kernels (kept: a second run "
                         "finds them compiled)")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        sys.exit("--rounds must be at least 1")
    tmp = None if args.work else tempfile.TemporaryDirectory(prefix="ssffao-ab-")
    work = Path(args.work or tmp.name).resolve()
    work.mkdir(parents=True, exist_ok=True)
    trees = {"now": ROOT, "base": Path(args.base_tree).resolve()}
    for key, tree in trees.items():
        copy_package(tree, f"ssffao_{key}", work)
    sys.path.insert(0, str(work))
    frames, settings, run = {}, {}, {}
    for key in trees:
        pkg, combine, gbm = load(f"ssffao_{key}", work)
        frames[key] = gbm.load_gbuffer(args.gbuffer)
        settings[key] = pkg.Settings(radius=args.radius, directions=args.directions,
                                     far_only=args.far_only)
        run[key] = combine.ambient_obscurance
    a = {}
    for key in trees:
        t0 = time.perf_counter()
        a[key] = run[key](frames[key], settings[key], method=args.method).obscurance
        print(f"warm-up {key}: {time.perf_counter() - t0:.1f} s (with compiling or "
              "loading its kernels)", file=sys.stderr, flush=True)
    cpu = {key: [] for key in trees}
    for key in in_turn(trees, 2 * args.rounds):
        c0 = time.process_time()
        run[key](frames[key], settings[key], method=args.method)
        cpu[key].append(time.process_time() - c0)
        print(f"{key}: {cpu[key][-1]:.2f} s CPU", file=sys.stderr, flush=True)
    diff = float(np.nanmax(np.abs(a["now"] - a["base"])))
    same = bool(np.array_equal(a["now"], a["base"], equal_nan=True))
    kind = "far-only" if args.far_only else "full"
    print(f"{args.method} N={args.directions} {kind}, {2 * args.rounds} frames each, "
          f"process CPU time:")
    for key in trees:
        print(f"  {key}: sum {sum(cpu[key]):.2f} s ({', '.join(f'{c:.2f}' for c in cpu[key])})")
    print(f"  base / now: {sum(cpu['base']) / sum(cpu['now']):.3f}x; A "
          + ("identical" if same else f"differs by at most {diff:.2e}"))
    if tmp:
        tmp.cleanup()


if __name__ == "__main__":
    main()
