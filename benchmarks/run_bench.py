"""Accuracy per millisecond: every method timed against its error (see benchmarks/README.md).

    python benchmarks/run_bench.py --quick                      # a few minutes
    python benchmarks/run_bench.py --full --out bench-full      # hours
    python benchmarks/run_bench.py --full --scenes sponza,terrain --sizes 1280x720 \\
        --methods "ours N=16*,mipmap N=16,dense N=32,ray-traced 64 rpp" --repeats 3

The same as ``ssffao bench``; the library is :mod:`ssffao.bench`.
"""

from __future__ import annotations

import argparse
import sys

from ssffao.bench import FULL_METHODS, QUICK_METHODS, config_from_options, run_benchmark


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:6]))
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--quick", dest="mode", action="store_const", const="quick",
                      help="procedural scenes at 320x180, six methods, 2 repeats (default)")
    mode.add_argument("--full", dest="mode", action="store_const", const="full",
                      help="the whole grid, real scenes, 1280x720 and 1920x1080")
    ap.set_defaults(mode="quick")
    ap.add_argument("--scenes", default=None, help="comma-separated, or 'all' (default: the "
                    "mode's)")
    ap.add_argument("--sizes", default=None, help="inner sizes WxH[,WxH...]")
    ap.add_argument("--falloffs", default=None, help="comma-separated falloff names")
    ap.add_argument("--methods", default=None, help="comma-separated method names; 'ours*' "
                    "patterns allowed (see --list-methods)")
    ap.add_argument("--out", default="bench-out", help="output folder (default bench-out)")
    ap.add_argument("--repeats", type=int, default=None, help="timed runs after the warm-up")
    ap.add_argument("--truth-rays", type=int, default=None,
                    help="rays per receiver and seed of the ground truth")
    ap.add_argument("--tracer-timed-rays", type=int, default=None,
                    help="rays the ray tracer's rate is measured on, at least")
    ap.add_argument("--cache", default=None, help="G-buffer and reference cache folder")
    ap.add_argument("--no-scaling", action="store_true", help="skip the scaling checks")
    ap.add_argument("--list-methods", action="store_true", help="print the grid and exit")
    args = ap.parse_args(argv)
    if args.list_methods:
        quick = {m.name for m in QUICK_METHODS}
        for m in FULL_METHODS:
            print(m.name + ("  (quick)" if m.name in quick else ""))
        return 0
    try:
        config = config_from_options(args.mode, scenes=args.scenes, sizes=args.sizes,
                                     falloffs=args.falloffs, methods=args.methods,
                                     repeats=args.repeats, cache=args.cache,
                                     scaling=not args.no_scaling, truth_rays=args.truth_rays,
                                     tracer_timed_rays=args.tracer_timed_rays)
    except (TypeError, ValueError) as exc:
        ap.error(str(exc))
    run_benchmark(config, args.out, log=lambda line: print(line, flush=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
