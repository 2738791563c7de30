"""Run the stability matrix and write its table of measured deviations.

    python benchmarks/stability_matrix.py                     # ci profile, prints the table
    python benchmarks/stability_matrix.py --profile nightly --write docs/stability.md

Each profile has its own table in the file (``stability_matrix`` and
``stability_matrix_nightly`` marker comments).

The cells and their checks are those of the test (tests/stress/matrix.py); this script
records, per cell, how many cases ran (how many were clear errors), the obscurance range
seen, and the worst measured deviation of each kind: fast against the NumPy reference,
against the case it rescales or re-encodes, false occlusion on planes. A cell whose check
fails is reported as FAILED with the message (the test would fail too).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from stress import matrix as M  # noqa: E402
from _docs import replace_section  # noqa: E402  (benchmarks/, the script's folder)

def markers(prof):
    """The begin and end marker comments of profile ``prof``'s table."""
    name = "stability_matrix" if prof == "ci" else f"stability_matrix_{prof}"
    return f"<!-- {name}: begin -->", f"<!-- {name}: end -->"


def _fmt(x):
    if x is None:
        return "-"
    return "0" if x == 0 else f"{x:.2g}"


def table(prof, cells=None):
    begin, end = markers(prof)
    lines = [begin, ""]
    t_all = time.perf_counter()
    rows = []
    for name in cells or M.CELLS:
        t0 = time.perf_counter()
        try:
            m = M.run_cell(name, prof)
            status = ""
        except AssertionError as exc:
            m, status = None, f"FAILED: {exc}"
        dt = time.perf_counter() - t0
        if m is None:
            rows.append(f"| {name} | {status} | | | | | {dt:.1f} |")
            continue
        rng = f"{m.ao_min:.3g} .. {m.ao_max:.3g}" if m.ao_max >= m.ao_min else "-"
        rows.append(f"| {name} | {m.cases} ({m.errors}) | {rng} | {_fmt(m.fast_ref)} | "
                    f"{_fmt(m.same)} | {_fmt(m.plane)} | {dt:.1f} |")
        print(rows[-1], file=sys.stderr)
    lines.append(f"Profile `{prof}`, measured by `python benchmarks/stability_matrix.py "
                 f"--profile {prof}` in {time.perf_counter() - t_all:.0f} s (fast path "
                 "and reference, 2 cores).")
    lines += ["", "| cell | cases (clear errors) | A seen | fast vs reference | vs the "
              "rescaled / re-encoded case | A on planes | seconds |",
              "|---|---|---|---|---|---|---|"] + rows + ["", end]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", choices=M.PROFILES, default="ci")
    ap.add_argument("--cells", help="comma-separated cell names (default: all)")
    ap.add_argument("--write", metavar="MD", help="replace the table in this file")
    args = ap.parse_args()
    cells = args.cells.split(",") if args.cells else None
    text = table(args.profile, cells)
    if args.write:
        replace_section(args.write, *markers(args.profile), text)
    else:
        print(text)


if __name__ == "__main__":
    main()
