"""The benchmark writes its outputs (a smoke test: no timing is checked)."""

import json

import pytest

from ssffao.bench import quick_config, run_benchmark, select_methods


def test_bench_writes_table_csv_and_plots(tmp_path):
    cfg = quick_config(scenes=("boxes",), sizes=((64, 36),), repeats=1, truth_rays=16,
                       truth_receivers=256, methods=select_methods(["ours N=8", "mipmap N=16"]),
                       image_scene="boxes", scaling=False, cache=str(tmp_path / "cache"),
                       processes=1)
    out = tmp_path / "bench"
    result = run_benchmark(cfg, out, log=lambda line: None)
    assert (out / "results.csv").read_text().count("\n") == 3  # header + 2 methods
    md = (out / "results.md").read_text()
    assert "ours N=8" in md and "mipmap N=16" in md and "Machine:" in md
    assert (out / "pareto-boxes-64x36-rational.png").stat().st_size > 0
    assert (out / "errors" / "boxes-ours-n-8.png").exists()
    assert all(0 <= r["e_A"] < 0.5 and r["ms"] > 0 for r in result.rows)


def _bench_cli(*args):
    from click.testing import CliRunner

    from ssffao.cli import main
    return CliRunner().invoke(main, ["bench", *map(str, args)])


def test_bench_list_methods_as_json():
    r = _bench_cli("--list-methods", "--json")
    assert r.exit_code == 0, r.output
    methods = json.loads(r.stdout)["methods"]
    assert len(methods) == 45 and sum(m["quick"] for m in methods) == 6
    assert {"name": "ours N=16", "family": "ours", "quick": True} in methods


def test_bench_cli_json_quiet_and_threads(tmp_path):
    """--json: one JSON object on stdout, the progress lines on stderr; --quiet: nothing
    printed, the files written; --threads: the Numba threads of the timed runs."""
    args = ("--scenes", "boxes", "--sizes", "64x36", "--methods", "ours N=8", "--repeats", 0,
            "--truth-rays", 8, "--no-scaling", "--threads", 1, "--cache", tmp_path / "cache")
    r = _bench_cli(*args, "--out", tmp_path / "a", "--json")
    assert r.exit_code == 0, r.output
    payload = json.loads(r.stdout)
    assert [row["method"] for row in payload["rows"]] == ["ours N=8"]
    assert payload["machine"]["numba_threads"] == 1
    assert payload["results"].endswith("results.md") and payload["targets_checked"] == 0
    assert "machine:" in r.stderr and "ground truth" in r.stderr
    r = _bench_cli(*args, "--out", tmp_path / "b", "--quiet")
    assert r.exit_code == 0, r.output
    assert r.stdout == "" and r.stderr == ""
    assert (tmp_path / "b" / "results.md").exists()


def test_bench_outputs_are_written_atomically(tmp_path):
    """A write of the benchmark's CSV, Markdown or plots that fails half-way leaves the
    previous file as it was and no temporary behind (they go through atomic_target)."""
    from ssffao.bench.plots import _save
    from ssffao.bench.report import _write_csv

    class Bad:
        def __str__(self):
            raise RuntimeError("cannot format this value")

    path = tmp_path / "results.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError, match="cannot format"):
        _write_csv(path, [{"a": 1}, {"a": Bad()}], {})
    assert path.read_text() == "old\n"

    class Fig:
        def savefig(self, target, format=None):
            with open(target, "wb") as f:
                f.write(b"half a PNG")
            raise RuntimeError("the renderer failed")

    png = tmp_path / "pareto.png"
    png.write_bytes(b"old png")
    with pytest.raises(RuntimeError, match="renderer"):
        _save(Fig(), png)
    assert png.read_bytes() == b"old png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pareto.png", "results.csv"]
