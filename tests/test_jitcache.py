"""Where compiled kernels and data are cached: two folders, each moved by its own variable."""

from pathlib import Path

from ssffao import _jitcache as jc
from ssffao import evaluation


def test_kernel_and_data_caches_are_apart(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("SSFFAO_KERNEL_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("SSFFAO_CACHE", str(tmp_path / "data"))
    kernels = jc.kernel_cache_dir()
    assert kernels.parent == tmp_path / "xdg" / "ssffao" / "numba"
    assert evaluation.cache_dir() == tmp_path / "data"
    monkeypatch.setenv("SSFFAO_KERNEL_CACHE", str(tmp_path / "k"))
    assert jc.kernel_cache_dir().parent == tmp_path / "k"
    assert jc.kernel_cache_dir().name == kernels.name  # keyed by the sources, not the place
    monkeypatch.delenv("SSFFAO_CACHE")
    assert evaluation.cache_dir() == tmp_path / "xdg" / "ssffao" / "data"
    # siblings by default: neither folder holds the other
    assert not jc.kernel_cache_dir().is_relative_to(evaluation.cache_dir())
    monkeypatch.delenv("SSFFAO_KERNEL_CACHE")
    assert not jc.kernel_cache_dir().is_relative_to(evaluation.cache_dir())
    assert not evaluation.cache_dir().is_relative_to(jc.kernel_cache_dir().parent)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert jc.kernel_cache_dir() == tmp_path / "mine"


def test_kernels_cached_looks_for_compiled_code(tmp_path, monkeypatch):
    import numba
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert not jc.kernels_cached()
    (tmp_path / "fast_x").mkdir()
    (tmp_path / "fast_x" / "k.py311.nbi").write_bytes(b"")
    assert not jc.kernels_cached()  # an index alone holds no code
    (tmp_path / "fast_x" / "k.py311.1.nbc").write_bytes(b"")
    assert jc.kernels_cached()


def test_the_running_cache_holds_kernels_after_a_fast_run():
    import numba

    import ssffao
    ssffao.compute_ao(ssffao.demo_gbuffer(size=(16, 9)), directions=4)
    assert Path(numba.config.CACHE_DIR) == jc.kernel_cache_dir() or jc.kernels_cached()
    assert jc.kernels_cached()
