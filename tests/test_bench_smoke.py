"""The benchmark writes its outputs (a smoke test: no timing is checked)."""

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
