"""Re-execute the notebooks in ``notebooks/`` and store them with their outputs.

    python benchmarks/notebooks.py                       # every notebook, at its own sizes
    python benchmarks/notebooks.py notebooks/02_one_receiver.ipynb
    python benchmarks/notebooks.py --check               # stored outputs current? (no run)

The notebooks are executed without a Jupyter kernel: the code cells run in order in one
namespace, in the notebook's folder (as Jupyter runs them), with matplotlib on the Agg
backend. What a cell prints becomes a ``stream`` output, every figure it leaves open a PNG
``display_data`` output (then the figure is closed), and a last line that is an expression
(not ending in ``;``) an ``execute_result``, as Jupyter shows them. A cell that raises
stops the run and nothing is written: a notebook whose assertions fail is never stored.

The file is written in nbformat 4.5 with cell ids, and its metadata records a hash of the
code cells (``ssffao.source_sha256``), so that the suite (``tests/test_notebooks.py``)
can tell stored outputs that are older than the code. The suite runs the same executor
on small inputs (the notebooks read ``SIZE`` from their namespace).
"""

from __future__ import annotations

import argparse
import ast
import base64
import contextlib
import hashlib
import io
import json
import os
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
FIGURE_DPI = 80
"""Resolution of the stored figures: the notebooks stay well under 1 MB each."""

REGENERATE = "python benchmarks/notebooks.py"


class CellError(Exception):
    """A code cell raised; ``cell`` is its index in the notebook, ``text`` the traceback."""

    def __init__(self, path, cell, text):
        super().__init__(f"{Path(path).name}, cell {cell}:\n{text}")
        self.path, self.cell, self.text = path, cell, text


def notebook_paths():
    return sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def code_hash(nb) -> str:
    """SHA-256 of the code cells' sources, in order."""
    h = hashlib.sha256()
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            h.update(_source(cell).encode())
            h.update(b"\0")
    return h.hexdigest()


def _source(cell) -> str:
    src = cell["source"]
    return src if isinstance(src, str) else "".join(src)


def _lines(text: str) -> list:
    """Text as nbformat stores it: a list of lines, each but the last ending in a newline."""
    return text.splitlines(keepends=True)


def _figure_outputs(plt, dpi):
    out = []
    for num in plt.get_fignums():
        fig = plt.figure(num)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight",
                    metadata={"Software": None})
        w, h = fig.get_size_inches() * fig.dpi
        out.append({"output_type": "display_data", "metadata": {},
                    "data": {"image/png": base64.b64encode(buf.getvalue()).decode("ascii")
                             + "\n",
                             "text/plain": [f"<Figure size {w:g}x{h:g} with "
                                            f"{len(fig.axes)} Axes>"]}})
    plt.close("all")
    return out


def _run_cell(src, name, namespace):
    """Execute one cell's source; returns the value of a trailing expression (or None)."""
    tree = ast.parse(src, name)
    last = None
    if tree.body and isinstance(tree.body[-1], ast.Expr) and not src.rstrip().endswith(";"):
        last = ast.Expression(tree.body.pop().value)
    exec(compile(tree, name, "exec"), namespace)
    if last is not None:
        return eval(compile(last, name, "eval"), namespace)
    return None


def execute(path, params=None, *, dpi=FIGURE_DPI, figures=True):
    """Execute the notebook at ``path`` with ``params`` preset in its namespace; return the
    notebook (a dict) with fresh outputs. Raises :class:`CellError` if a cell raises.
    ``figures=False`` closes figures without rendering them."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    nb = json.loads(path.read_text())
    namespace = {"__name__": "__main__", **(params or {})}
    count = 0
    cwd = os.getcwd()
    plt.close("all")
    try:
        os.chdir(path.parent)
        for i, cell in enumerate(nb["cells"]):
            cell.setdefault("metadata", {})
            cell["id"] = f"cell-{i:02d}"
            if cell["cell_type"] != "code":
                cell.pop("outputs", None)
                cell.pop("execution_count", None)
                continue
            count += 1
            stdout, stderr = io.StringIO(), io.StringIO()
            try:
                with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                    value = _run_cell(_source(cell), f"{path.name}[cell {i}]", namespace)
            except Exception:
                plt.close("all")
                raise CellError(path, i, stdout.getvalue() + traceback.format_exc()) from None
            outputs = []
            for name, buf in (("stdout", stdout), ("stderr", stderr)):
                if buf.getvalue():
                    outputs.append({"output_type": "stream", "name": name,
                                    "text": _lines(buf.getvalue())})
            if figures:
                outputs += _figure_outputs(plt, dpi)
            else:
                plt.close("all")
            if value is not None:
                outputs.append({"output_type": "execute_result", "execution_count": count,
                                "metadata": {}, "data": {"text/plain": _lines(repr(value))}})
            cell["execution_count"] = count
            cell["outputs"] = outputs
    finally:
        os.chdir(cwd)
        plt.close("all")
    nb["nbformat"], nb["nbformat_minor"] = 4, 5
    meta = nb.setdefault("metadata", {})
    meta["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    meta["language_info"] = {"name": "python"}
    meta["ssffao"] = {"source_sha256": code_hash(nb), "regenerate": REGENERATE}
    return nb


def dumps(nb) -> str:
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def stale(path) -> list:
    """Why the stored notebook at ``path`` is not a current, complete run (empty if it is)."""
    nb = json.loads(Path(path).read_text())
    problems = []
    if nb.get("metadata", {}).get("ssffao", {}).get("source_sha256") != code_hash(nb):
        problems.append("its code changed since its outputs were stored")
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    if [c.get("execution_count") for c in code] != list(range(1, len(code) + 1)):
        problems.append("its code cells were not all run once, in order")
    kinds = [o.get("output_type") for c in code for o in c.get("outputs", [])]
    if "error" in kinds:
        problems.append("it stores an error")
    if not any("image/png" in o.get("data", {}) for c in code for o in c.get("outputs", [])):
        problems.append("it stores no figure")
    return problems


def _shown(path) -> str:
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="*", type=Path, help="notebooks (default: notebooks/*)")
    ap.add_argument("--check", action="store_true",
                    help="only report notebooks whose stored outputs are not current")
    args = ap.parse_args(argv)
    paths = args.paths or notebook_paths()
    if args.check:
        bad = 0
        for p in paths:
            for why in stale(p):
                print(f"{_shown(p)}: {why}; run {REGENERATE} {_shown(p)}")
                bad += 1
        return 1 if bad else 0
    for p in paths:
        t0 = time.perf_counter()
        try:
            nb = execute(p)
        except CellError as exc:
            print(f"{_shown(p)}: not written, a cell failed\n{exc}", file=sys.stderr)
            return 1
        text = dumps(nb)
        p.write_text(text)
        print(f"{_shown(p)}: {len(text) / 1e3:.0f} kB, {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
