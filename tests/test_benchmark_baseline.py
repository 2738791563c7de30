"""benchmarks/_baseline.py, the child process that times another tree: it imports that
tree's ssffao (not the one on the parent's path or in its working directory), runs the
cases, and reports its own peak memory. The tree here is a stub package (no kernels), so
nothing is timed for real."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("_baseline", ROOT / "benchmarks" / "_baseline.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["_baseline"] = mod          # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


B = _load()

_STUB = {
    "ssffao/__init__.py": "",
    "ssffao/gbuffer.py": """
        import numpy as np
        def load_gbuffer(path):
            return np.load(path)["depth"]
    """,
    "ssffao/settings.py": """
        class Settings:
            def __init__(self, radius, directions=16, far_only=False):
                self.radius, self.directions, self.far_only = radius, directions, far_only
    """,
    "ssffao/fast/__init__.py": "",
    "ssffao/fast/combine.py": """
        import types
        import numpy as np
        def ambient_obscurance(g, s, method="ssffao"):
            if method == "broken":
                raise ValueError("stub: no such method")
            a = s.directions / 100 + (0.5 if s.far_only else 0.0) + (0.1 if method == "mipmap" else 0.0)
            if method == "mipmap":          # a tree whose result has no stage clocks
                return types.SimpleNamespace(obscurance=np.full(g.shape, a))
            CALLS.append(1)
            seconds = {"setup": 0.01 * len(CALLS), "sampling": 1.0 / len(CALLS)}
            return types.SimpleNamespace(obscurance=np.full(g.shape, a),
                                         stats={"seconds": seconds})
        CALLS = []
    """,
}


@pytest.fixture
def stub_tree(tmp_path):
    tree = tmp_path / "tree"
    for rel, text in _STUB.items():
        (tree / rel).parent.mkdir(parents=True, exist_ok=True)
        (tree / rel).write_text(textwrap.dedent(text))
    np.savez(tmp_path / "g.npz", depth=np.ones((3, 4)))
    return tree


def test_the_child_times_the_given_tree(stub_tree, tmp_path, monkeypatch):
    # the parent's working directory holds the real ssffao: a child run there (python -c
    # puts the working directory first on sys.path) would import it instead of the stub
    monkeypatch.chdir(ROOT)
    cases = [B.Case("ours", {"directions": 16}, "ssffao", 3),
             B.Case("far", {"directions": 8, "far_only": True}),
             B.Case("mip", {"directions": 16}, "mipmap")]
    out = B.time_tree(stub_tree, tmp_path / "g.npz", 2.0, cases, cache_dir=tmp_path / "c",
                      save_ao={"far": tmp_path / "far.npy"})
    assert Path(out["module"]) == (stub_tree / "ssffao" / "__init__.py").resolve()
    assert list(out["cases"]) == ["ours", "far", "mip"]
    assert len(out["cases"]["ours"]["runs_s"]) == 3 and len(out["cases"]["far"]["runs_s"]) == 1
    assert out["cases"]["ours"]["median_s"] == sorted(out["cases"]["ours"]["runs_s"])[1]
    assert out["cases"]["ours"]["mean_a"] == pytest.approx(0.16)
    assert out["cases"]["far"]["mean_a"] == pytest.approx(0.58)
    assert out["cases"]["mip"]["mean_a"] == pytest.approx(0.26)
    np.testing.assert_array_equal(np.load(tmp_path / "far.npy"), np.full((3, 4), 0.58))
    # the stage clocks: medians of the timed runs (calls 2-4 of ours: the first warms up)
    assert out["cases"]["ours"]["stages"] == pytest.approx({"setup": 0.03, "sampling": 1 / 3})
    assert out["cases"]["far"]["stages"] == pytest.approx({"setup": 0.06, "sampling": 1 / 6})
    assert "stages" not in out["cases"]["mip"]


def test_peak_memory_is_the_childs_own(stub_tree, tmp_path):
    # ru_maxrss of a child starts from its parent's peak; VmHWM is the child's own
    ballast = np.ones(256 * 2 ** 20 // 8)
    out = B.time_tree(stub_tree, tmp_path / "g.npz", 1.0, [B.Case("ours")])
    assert 0 < out["peak_rss_mb"] < 200, out["peak_rss_mb"]
    del ballast


def test_errors_name_the_tree(stub_tree, tmp_path):
    with pytest.raises(RuntimeError, match="no ssffao package"):
        B.time_tree(tmp_path, tmp_path / "g.npz", 1.0, [B.Case("ours")])
    with pytest.raises(RuntimeError, match="stub: no such method"):
        B.time_tree(stub_tree, tmp_path / "g.npz", 1.0, [B.Case("x", {}, "broken")])
    with pytest.raises(RuntimeError, match="not a git checkout"):
        B.commit_of(stub_tree)
