"""The commands, end to end on tiny inputs."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from ssffao.cli import main


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


def run(*args):
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r


def test_demo_writes_images(workdir):
    out = workdir / "demo"
    r = run("demo", "--out", out, "--size", "64x36")
    assert r.exit_code == 0, r.output
    for name in ("ao.png", "depth.png", "normals.png", "ao.npy", "gbuffer.npz"):
        assert (out / name).exists()
    ao = np.load(out / "ao.npy")
    assert ao.shape == (36, 64) and ao.dtype == np.float32
    assert 0 <= ao.min() and ao.max() <= 1 and ao.min() < 0.9


def test_render_reference_ao_compare(workdir):
    import trimesh
    mesh = trimesh.creation.box(extents=(4, 1, 4))
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0, 1, 0))
    p1, p2 = workdir / "ground.stl", workdir / "cube.obj"
    mesh.export(p1)
    cube.export(p2)
    g = workdir / "g.npz"
    r = run("render", p1, p2, "--eye", "3,3,3", "--target", "0,0.5,0", "--vfov", "50",
            "--size", "48x27", "--guard", "0.1", "--out", g)
    assert r.exit_code == 0, r.output
    ref = workdir / "ref.npy"
    r = run("reference", g, "--out", ref, "--rays", "16", "--radius", "1", "--processes", "1")
    assert r.exit_code == 0, r.output
    assert np.load(ref).shape == (27, 48)
    obj = workdir / "obj.npy"
    r = run("reference", g, "--out", obj, "--rays", "16", "--radius", "1", "--mesh", p1,
            "--mesh", p2, "--processes", "1")
    assert r.exit_code == 0, r.output
    ao = workdir / "ao.npy"
    r = run("ao", g, "--out", ao, "--radius", "1", "--directions", "8")
    assert r.exit_code == 0, r.output
    r = run("compare", ao, ref, "--gbuffer", g, "--out", workdir / "err.png")
    assert r.exit_code == 0, r.output
    summary = json.loads(r.output.strip().splitlines()[-1])
    assert 0 <= summary["e_A"] < 0.2 and 0 <= summary["e_5"] <= 1
    assert (workdir / "err.png").exists()


def test_render_a_procedural_scene(workdir):
    r = run("render", "--scene", "boxes", "--size", "32x18", "--out", workdir / "b.npz")
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("args, message", [
    (["ao", "missing.npz", "--out", "x.npy"], "not found"),
    (["render", "--scene", "nope", "--out", "x.npz"], "unknown procedural scene"),
    (["render", "--scene", "boxes", "--size", "10", "--out", "x.npz"], "WxH"),
    (["render", "a.obj", "--out", "x.npz"], "--eye and --target"),
])
def test_bad_input_is_named(workdir, args, message, monkeypatch):
    monkeypatch.chdir(workdir)
    r = run(*args)
    assert r.exit_code != 0
    assert message in r.output


def test_bad_settings_and_files(workdir, monkeypatch):
    monkeypatch.chdir(workdir)
    (workdir / "junk.npz").write_bytes(b"junk")
    r = run("ao", "junk.npz", "--out", "x.npy")
    assert r.exit_code == 1 and "junk.npz" in r.output
    r = run("demo", "--out", workdir / "d2", "--size", "32x18")
    r = run("ao", workdir / "d2" / "gbuffer.npz", "--out", "x.npy", "--directions", "7")
    assert r.exit_code == 1 and "even" in r.output
