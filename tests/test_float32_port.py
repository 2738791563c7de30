"""benchmarks/float32_port.py, the float32 translation of the scalar reference, and
``ssffao.testing.check_close_float32``, the check a float32 port is held to with it."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from ssffao import testing as T
from ssffao.reference import one_receiver
from ssffao.settings import Settings
from ssffao.testing import scenes

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def port():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location(
            "float32_port", ROOT / "benchmarks" / "float32_port.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return mod


def _case():
    from ssffao.gbuffer import GBuffer
    from ssffao.camera import PerspectiveCamera
    h, w = 30, 40
    y, x = np.mgrid[0:h, 0:w]
    d = 6.0 + 0.4 * np.sin(x / 3.0) * np.cos(y / 4.0)
    d[10:18, 14:22] -= 1.5                     # a box in front: far-field occlusion
    g = GBuffer(d, PerspectiveCamera(36.0, 36.0, w / 2, h / 2), 5, 4)
    return g, Settings(radius=2.0, directions=8, near_radius=4.0, b0=2)


def test_the_float32_translation_is_float32_and_close(port):
    """The float64 translation is the module bit for bit; the float32 one holds every
    value as float32 (its results are float32 scalars) and passes the float32 check
    against the module on a small frame; a float16 translation (planted: too few digits)
    does not."""
    g, s = _case()
    m64, m32 = port.translated("float64"), port.translated("float32")
    proxies = one_receiver.proxies_for(g, s)
    seen = set()
    raise_interval = m32.raise_interval

    def spy(hz, sample, *args, **kw):      # what the march holds, at every sample (an
        # exact 0 it starts from may stay a Python float: nothing was rounded)
        seen.update(type(x) for x in (hz.p[0], hz.v[0], hz.t[0], hz.c, hz.h[0], sample[0])
                    if x != 0)
        raise_interval(hz, sample, *args, **kw)
        seen.update(type(x) for x in (hz.h[0], hz.integral, hz.moment[0], hz.prev[0])
                    if x != 0)
    m32.raise_interval = spy
    pix = [(r, c) for r in range(g.gy, g.shape[0] - g.gy, 3)
           for c in range(g.gx, g.shape[1] - g.gx, 3)]
    ref, a32 = [], []
    with np.errstate(all="ignore"):
        for r, c in pix:
            a = one_receiver.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)
            assert m64.receiver_obscurance(g, s, row=r, col=c, proxies=proxies) == a
            b = m32.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)
            assert all(isinstance(x, np.float32) for x in b)
            ref.append(a)
            a32.append(b)
    assert seen == {np.float32}, seen
    ref, a32 = np.array(ref), np.array(a32, np.float64)
    assert ref[:, 1].max() > 0.05                        # the far field counts here
    assert np.abs(a32 - ref).max() > 1e-9                # float32, not float64
    T.check_close_float32(a32[:, 0], ref[:, 0])
    m16 = port.translated("float32")
    m16._M = type("F16", (port._Float32Math,), {"inf": np.float16(np.inf),
                                                  "nan": np.float16(np.nan),
                                                  "pi": np.float16(np.pi)})
    m16._F = np.float16
    with np.errstate(all="ignore"):
        a16 = np.array([m16.receiver_obscurance(g, s, row=r, col=c, proxies=proxies)[0]
                        for r, c in pix[:40]], np.float64)
    with pytest.raises(AssertionError):
        T.check_close_float32(a16, ref[:40, 0])


def test_check_close_float32_bounds():
    """Rounding noise and a few flipped decisions pass; a bias spread over the image, a
    wild pixel and a NaN each fail, naming what."""
    rng = np.random.default_rng(0)
    ref = rng.random(5000)
    noise = ref + rng.normal(0, 1e-6, ref.size)
    mean, worst = T.check_close_float32(noise, ref)
    assert mean < 1e-5 and worst < 1e-5
    flips = noise.copy()
    flips[:100] += rng.choice([-1, 1], 100) * 1e-2       # 2% of the pixels flipped
    T.check_close_float32(flips, ref)
    with pytest.raises(AssertionError, match="mean"):
        T.check_close_float32(ref + 2e-3, ref)
    with pytest.raises(AssertionError, match="largest"):
        T.check_close_float32(np.where(np.arange(ref.size) == 3, ref + 0.1, noise), ref)
    with pytest.raises(AssertionError, match="non-finite"):
        T.check_close_float32(np.where(np.arange(ref.size) == 3, np.nan, noise), ref)


@pytest.mark.parametrize("case", ["unit_bins", "ortho_bumps"])
def test_vectors_check_float32_takes_the_float32_translation(port, tmp_path, case):
    """The float32 translation's AO of a golden case (the two with the most decisions
    one rounding from a tie) fails the float64 check and passes `vectors check
    --float32`; the same AO with a planted porting bug (A 3% too large, as from a slice
    weight off by that much) fails it too."""
    from click.testing import CliRunner
    from ssffao.cli import main
    from ssffao.porting import golden
    g, s = golden.case_inputs(case)
    m32 = port.translated("float32")
    proxies = one_receiver.proxies_for(g, s)
    h, w = g.inner_shape
    ao, far = np.zeros((h, w)), np.zeros((h, w))
    with np.errstate(all="ignore"):
        for r in range(h):
            for c in range(w):
                ao[r, c], far[r, c] = m32.receiver_obscurance(
                    g, s, row=r + g.gy, col=c + g.gx, proxies=proxies)
    gold = tmp_path / "gold"
    assert CliRunner().invoke(main, ["vectors", "export", str(gold), "--case", case,
                                     "-q"]).exit_code == 0
    for name, a, f in (("port", ao, far), ("bug", 1.03 * ao, 1.03 * far)):
        (tmp_path / name).mkdir()
        np.savez(tmp_path / name / f"{case}.npz", ao=a.astype(np.float32),
                 ao_far=f.astype(np.float32))
    args = ["vectors", "check", str(gold), str(tmp_path / "port"), "--case", case]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1 and "array 'ao" in r.stderr          # float64's tolerance
    r = CliRunner().invoke(main, args + ["--float32"])
    assert r.exit_code == 0, r.output
    assert "float32" in r.stdout
    r = CliRunner().invoke(main, ["vectors", "check", str(gold), str(tmp_path / "bug"),
                                  "--case", case, "--float32"])
    assert r.exit_code == 1 and "(float32)" in r.stderr and "mean |diff|" in r.stderr
