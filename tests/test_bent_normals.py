"""Bent normals: the cosine-weighted mean unoccluded direction, in both paths, against
the ray tracer's, and as an output of the API and of ``ssffao ao``."""

import math

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings as hsettings, strategies as st

import ssffao
from ssffao import testing as T
from ssffao.api import compute_ao, default_radius
from ssffao.cli import main
from ssffao.fast.combine import ambient_obscurance as fast_ao
from ssffao.gbuffer import save_gbuffer
from ssffao.io.ao import save_bent_normals
from ssffao.raytrace import screen_space_reference
from ssffao.reference.combine import ambient_obscurance as ref_ao
from ssffao.reference.slices import bent_normal
from ssffao.settings import Settings
from ssffao.testing import ortho_profile
from synthetic import plane_gbuffer

METHODS = ("ssffao", "mipmap", "sparse", "dense")


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


@pytest.mark.parametrize("method", METHODS)
@hsettings(max_examples=8)
@given(data=st.data())
def test_fast_bent_normals_equal_the_reference(method, data):
    g = data.draw(T.gbuffers(inner=(8, 20), guard=(0, 4)))
    s = data.draw(T.settings(scale=T.scene_scale(g), radius_rel=(0.05, 2.0),
                             directions=(4, 8)))
    f = fast_ao(g, s, method=method, bent_normals=True)
    r = ref_ao(g, s, method=method, bent_normals=True)
    # a tie of the horizon test or of a bin's maximum may resolve differently (the
    # property suite's proxy tolerance)
    atol = 1e-6 if method in ("ssffao", "mipmap") else T.AO_ATOL
    T.check_close(f.bent, r.bent, atol=atol, what=f"{method} bent normals, fast vs reference")
    receivers = ~r.sky
    np.testing.assert_allclose(np.linalg.norm(r.bent[receivers], axis=-1), 1.0, atol=1e-12)
    assert np.all(r.bent[r.sky] == 0.0)


def test_asking_for_bent_normals_leaves_the_obscurance_bit_for_bit():
    g = ssffao.demo_gbuffer(size=(48, 27))
    s = Settings(directions=8, radius=default_radius(g))
    for method in METHODS:
        a = fast_ao(g, s, method=method)
        b = fast_ao(g, s, method=method, bent_normals=True)
        assert a.bent is None
        assert np.array_equal(a.obscurance, b.obscurance), method


@pytest.mark.parametrize("impl", ["fast", "reference"])
def test_on_a_plane_the_bent_normal_is_the_normal(impl):
    """Nothing occludes a plane: the bent normal is the normal, to the azimuthal
    discretisation of the moment (which shrinks with N)."""
    g = plane_gbuffer((0.3, 0.2, 1.0), inner=(32, 18), guard=(4, 3))
    worst = []
    for n in (8, 32):
        res = compute_ao(g, impl=impl, directions=n, radius=1.0, bent_normals=True)
        assert res.obscurance.max() < 1e-5
        worst.append(_angle_deg(res.bent_normals, g.view_normals()[g.inner]).max())
    assert worst[0] < 2.5 and worst[1] < 0.1 * worst[0], worst       # measured 1.6 and 0.054


@pytest.mark.filterwarnings("ignore::ssffao.api.GuardBandWarning")
def test_the_bent_normal_leans_away_from_a_wall():
    """Receivers on the floor of a trench (orthographic, seen from above; floor normal
    +z towards the camera) next to its right wall lean left (-x), next to its left wall
    right (+x), and the middle of a symmetric trench not at all."""
    g = ortho_profile(lambda x: np.where(np.abs(x) > 4, 6.0, 0.0), width=33, height=9)
    res = compute_ao(g, directions=16, radius=4.0, bent_normals=True)
    row = res.bent_normals[4]
    x = np.arange(33) + 0.5 - 16.5                     # view-space x of each column
    floor = np.abs(x) < 4
    right, left, middle = floor & (x > 2), floor & (x < -2), np.abs(x) < 0.6
    assert np.all(row[right, 0] < -0.05) and np.all(row[left, 0] > 0.05)
    assert np.all(np.abs(row[middle, 0]) < 1e-9)
    assert np.all(res.obscurance[4, floor] > 0.05)


def test_the_bent_normal_is_the_tracers():
    """Against the screen-space tracer's mean unoccluded direction (2048 rays) on 200
    pixels of the demo frame: ours N=16 agrees to a median of about half a degree (the
    tracer's own noise included), where the plain normal is off by about ten."""
    g = ssffao.demo_gbuffer(size=(64, 36))
    s = Settings(directions=16, radius=default_radius(g))
    res = fast_ao(g, s, bent_normals=True)
    rng = np.random.default_rng(3)
    rows, cols = np.nonzero(~res.sky)
    pick = rng.choice(len(rows), 200, replace=False)
    rows, cols = rows[pick], cols[pick]
    a_t, b_t = screen_space_reference(g, s.falloff_fn, rays=2048, pixels=(rows, cols),
                                      processes=1, bent_normals=True)
    ours = _angle_deg(res.bent[rows, cols], b_t)
    plain = _angle_deg(g.view_normals()[rows + g.gy, cols + g.gx], b_t)
    assert np.median(ours) < 1.5, np.median(ours)
    assert np.median(plain) > 4 * np.median(ours), (np.median(plain), np.median(ours))
    assert np.percentile(ours, 90) < 0.5 * np.percentile(plain, 90)


def test_nothing_visible_gives_the_normal():
    normals = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]])
    moments = np.zeros((4, 2, 3))
    np.testing.assert_array_equal(bent_normal(moments, np.ones((4, 2)), normals), normals)
    moments[:, 1] = [0.0, 1.0, 0.0]
    np.testing.assert_allclose(bent_normal(moments, np.ones((4, 2)), normals)[1], [0, 1, 0])


def test_saving_bent_normals(tmp_path):
    n = np.zeros((4, 5, 3))
    n[..., 2] = 1.0
    n[0, 0] = [0.6, -0.8, 0.0]
    for name in ("b.npy", "b.exr", "b.npz", "b.pfm"):
        save_bent_normals(tmp_path / name, n)
    np.testing.assert_array_equal(np.load(tmp_path / "b.npy"), n.astype(np.float32))
    assert np.load(tmp_path / "b.npz")["bent_normals"].shape == (4, 5, 3)
    save_bent_normals(tmp_path / "b.png", n)
    from PIL import Image
    with Image.open(tmp_path / "b.png") as im:
        codes = np.array(im)
    assert codes.shape == (4, 5, 3) and codes.dtype == np.uint8
    assert tuple(codes[0, 0]) == (204, 25, 128) and tuple(codes[1, 1]) == (128, 128, 255)
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        save_bent_normals(tmp_path / "c.npy", n[..., 0])
    with pytest.raises(ValueError, match="non-finite"):
        save_bent_normals(tmp_path / "c.npy", n * np.nan)
    with pytest.raises(ValueError, match="unsupported image format"):
        save_bent_normals(tmp_path / "c.jpg", n)


def test_ao_writes_bent_normals(tmp_path):
    g = ssffao.demo_gbuffer(size=(32, 18))
    save_gbuffer(tmp_path / "g.npz", g)
    runner = CliRunner()
    r = runner.invoke(main, ["ao", str(tmp_path / "g.npz"), "--out", str(tmp_path / "a.npy"),
                             "--bent-normals", str(tmp_path / "b.npy"), "-q", "--directions",
                             "8"])
    assert r.exit_code == 0, r.output
    b = np.load(tmp_path / "b.npy")
    want = compute_ao(g, directions=8, bent_normals=True).bent_normals
    np.testing.assert_allclose(b, want, atol=1e-6)
    r = runner.invoke(main, ["ao", str(tmp_path / "g.npz"), "--out", str(tmp_path / "a.npy"),
                             "--bent-normals", str(tmp_path / "b.jpg")])
    assert r.exit_code != 0 and "--bent-normals" in r.output
    assert not math.isnan(float(b[~np.isnan(b)].sum()))
