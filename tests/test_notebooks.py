"""The notebooks in ``notebooks/``: each runs on small inputs through the executor that
stores their outputs (``benchmarks/notebooks.py``: the code cells in order in one
namespace, no Jupyter kernel, matplotlib on Agg, every figure rendered), so an assertion
that fails in a notebook fails here; and the stored copies are complete runs of their
current code, with their figures, under 1 MB each."""

import copy
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("notebook_runner",
                                               ROOT / "benchmarks" / "notebooks.py")
runner = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(runner)

NOTEBOOKS = runner.notebook_paths()
IDS = [p.name for p in NOTEBOOKS]
SMALL = {"SIZE": (48, 27)}          # inner image size of the scenes the notebooks render
MAX_BYTES = 1_000_000


def _images(nb):
    return sum("image/png" in o.get("data", {}) for c in nb["cells"]
               for o in c.get("outputs", []))


def test_the_notebooks_are_there():
    assert {"01_stages.ipynb", "02_one_receiver.ipynb",
            "03_time_vs_error.ipynb"} <= set(IDS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_runs(path):
    nb = runner.execute(path, SMALL, dpi=20)
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1))
    assert _images(nb) >= 2


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_stored_with_current_outputs(path):
    problems = runner.stale(path)
    assert not problems, (f"{path.name}: {'; '.join(problems)}; regenerate with "
                          f"{runner.REGENERATE}")
    nb = json.loads(path.read_text())
    assert _images(nb) >= 2
    assert path.stat().st_size < MAX_BYTES, f"{path.name}: {path.stat().st_size} bytes"


def test_a_failing_assertion_stops_the_run(tmp_path):
    nb = {"cells": [{"cell_type": "code", "metadata": {}, "source": ["x = 1\n"]},
                    {"cell_type": "code", "metadata": {}, "source": ["assert x == 2, 'planted'\n"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path = tmp_path / "planted.ipynb"
    path.write_text(json.dumps(nb))
    with pytest.raises(runner.CellError) as exc:
        runner.execute(path)
    assert exc.value.cell == 1 and "planted" in exc.value.text
    assert runner.main([str(path)]) == 1
    assert json.loads(path.read_text()) == nb            # nothing written


def test_outputs_are_recorded_and_stale_copies_are_found(tmp_path):
    nb = {"cells": [{"cell_type": "markdown", "metadata": {}, "source": ["# t\n"]},
                    {"cell_type": "code", "metadata": {},
                     "source": ["import matplotlib.pyplot as plt\n", "print('hello')\n",
                                "plt.plot([0, 1])\n", "6 * 7"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path = tmp_path / "small.ipynb"
    path.write_text(json.dumps(nb))
    assert runner.main([str(path)]) == 0
    stored = json.loads(path.read_text())
    kinds = [o["output_type"] for o in stored["cells"][1]["outputs"]]
    assert kinds == ["stream", "display_data", "execute_result"]
    assert stored["cells"][1]["outputs"][2]["data"]["text/plain"] == ["42"]
    assert runner.stale(path) == []
    edited = copy.deepcopy(stored)
    edited["cells"][1]["source"][-1] = "6 * 9"
    path.write_text(json.dumps(edited))
    assert runner.stale(path) == ["its code changed since its outputs were stored"]
    assert runner.main(["--check", str(path)]) == 1
