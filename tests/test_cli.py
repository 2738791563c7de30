"""The commands, end to end on tiny inputs."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import ssffao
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


# -- the first hour: depth images, cameras, flags, messages --------------------------------

def invoke(*args):
    """Run a command; stdout and stderr apart (click's runner keeps both)."""
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    """A demo G-buffer, and the same frame as a Blender-style EXR with a camera JSON."""
    import OpenEXR
    from ssffao.gbuffer import load_gbuffer
    d = tmp_path_factory.mktemp("frame")
    r = run("demo", "--out", d / "demo", "--size", "48x27", "-q")
    assert r.exit_code == 0, r.output
    g = load_gbuffer(d / "demo" / "gbuffer.npz")
    z = np.where(np.isinf(g.depth), 1e10, g.depth).astype(np.float32)
    rgb = np.zeros_like(z)
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {"R": rgb, "G": rgb, "B": rgb, "A": rgb + 1, "Z": z}) as f:
        f.write(str(d / "single.exr"))
    with OpenEXR.File(hdr, {"ViewLayer.Combined.R": rgb, "ViewLayer.Depth.Z": z}) as f:
        f.write(str(d / "multi.exr"))
    h, w = g.shape
    cam = {"fx": g.camera.fx, "fy": g.camera.fy, "cx": g.camera.cx, "cy": g.camera.cy,
           "width": w, "height": h, "guard": [g.gx, g.gy]}
    (d / "cam.json").write_text(json.dumps(cam))
    np.save(d / "normals.npy", g.normals)
    return {"dir": d, "g": g, "gbuffer": d / "demo" / "gbuffer.npz", "ao": d / "demo" / "ao.npy"}


@pytest.mark.parametrize("image", ["single.exr", "multi.exr"])
def test_ao_of_a_blender_exr_with_a_camera(frame, image):
    d = frame["dir"]
    out = d / f"{image}.npy"
    r = invoke("ao", d / image, "--camera", d / "cam.json", "--out", out, "--radius", "3",
               "--normals", d / "normals.npy")
    assert r.exit_code == 0, r.output
    assert "intrinsics form" in r.stderr and "sky" in r.stderr
    # the same frame as the G-buffer gives the same AO (the EXR holds float32 depth)
    np.testing.assert_allclose(np.load(out), np.load(frame["ao"]), atol=1e-3)


def test_ao_of_a_depth_image_with_channel_and_background(frame, tmp_path):
    """`ao --channel` picks one of two view layers' depth (the error names the option
    without it); `--background` moves the sky threshold: the wall beyond it is sky
    (visibility 1, not a receiver) and the rest equals the G-buffer whose sky it is."""
    import OpenEXR
    g = frame["g"]
    z = np.where(np.isinf(g.depth), 1e10, g.depth).astype(np.float32)
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {"A.Depth.Z": z, "B.Depth.Z": z + 1}) as f:
        f.write(str(tmp_path / "layers.exr"))
    cam = frame["dir"] / "cam.json"
    args = ("ao", tmp_path / "layers.exr", "--camera", cam, "--radius", "3")
    r = invoke(*args, "--out", tmp_path / "x.npy")
    assert r.exit_code == 1 and "--channel" in r.stderr
    r = invoke(*args, "--channel", "A.Depth.Z", "--out", tmp_path / "a.npy")
    assert r.exit_code == 0, r.output
    finite = z[np.isfinite(g.depth)]
    cut = float(np.quantile(finite, 0.7))
    r = invoke(*args, "--channel", "A.Depth.Z", "--background", str(cut), "--out",
               tmp_path / "b.npy")
    assert r.exit_code == 0, r.output
    from ssffao.gbuffer import GBuffer
    d = np.where(z >= cut, np.inf, z).astype(np.float64)
    expected = ssffao.ambient_occlusion(GBuffer(d, g.camera, g.gx, g.gy),
                                        settings=ssffao.Settings(radius=3.0))
    b = np.load(tmp_path / "b.npy")
    np.testing.assert_array_equal(b, expected)
    assert (b == 1).sum() > (np.load(tmp_path / "a.npy") == 1).sum()


def test_depth_image_needs_a_camera(frame, tmp_path):
    r = invoke("ao", frame["dir"] / "single.exr", "--out", tmp_path / "a.npy")
    assert r.exit_code == 1 and "--camera" in r.stderr
    np.save(tmp_path / "d.npy", frame["g"].depth)
    r = invoke("ao", tmp_path / "d.npy", "--out", tmp_path / "a.npy")
    assert r.exit_code == 1 and "--camera" in r.stderr
    r = invoke("ao", frame["gbuffer"], "--camera", frame["dir"] / "cam.json",
               "--out", tmp_path / "a.npy")
    assert r.exit_code == 1 and "own camera" in r.stderr


def test_no_command_writes_over_its_input(frame, tmp_path):
    import shutil
    g = tmp_path / "g.npz"
    shutil.copy(frame["gbuffer"], g)
    before = g.read_bytes()
    for args in (["ao", g, "--out", g], ["ao", g, "--out", tmp_path / "a.npy", "--png", g],
                 ["reference", g, "--out", g, "--rays", "1"],
                 ["compare", frame["ao"], frame["ao"], "--out", frame["ao"]],
                 ["ao", g, "--out", tmp_path / "x.png", "--png", tmp_path / "x.png"]):
        r = invoke(*args)
        assert r.exit_code == 1, args
        assert any(w in r.stderr for w in ("input", "same file", "extension")), r.stderr
    assert g.read_bytes() == before
    assert not (tmp_path / "a.npy").exists()


@pytest.mark.parametrize("args, message", [
    (["--out", "a.jpg"], "extension must be one of .npy, .npz, .pfm, .exr, .png, .tif, .tiff"),
    (["--out", "a.npy", "--png", "a.jpg"], "extension must be one of .png"),
    (["--out", "no/such/folder/a.npy"], "does not exist"),
    (["--out", "a.npy", "--png", "no/such/a.png"], "does not exist"),
    (["--out", "a.npy", "--bits", "16"], "--bits applies to PNG outputs"),
    (["--out", "a.npy", "--threads", "0"], "--threads"),
    (["--out", "a.npy", "--radius", "0"], "--radius must be positive"),
])
def test_outputs_are_checked_before_computing(frame, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    import ssffao.api
    monkeypatch.setattr(ssffao.api, "compute_ao", lambda *a, **k: pytest.fail("computed"))
    r = invoke("ao", frame["gbuffer"], *args)
    assert r.exit_code != 0 and message in r.output
    assert "Traceback" not in r.output and sorted(p.name for p in tmp_path.iterdir()) == []


def test_png_outputs(frame, tmp_path):
    from PIL import Image
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.png", "--bits", "16", "-q")
    assert r.exit_code == 0 and r.output == ""
    with Image.open(tmp_path / "a.png") as im:
        assert im.mode == "I;16"
    ao = np.load(frame["ao"])
    from ssffao.io import load_ao
    np.testing.assert_allclose(load_ao(tmp_path / "a.png"), ao, atol=0.5 / 65535 + 1e-7)


def test_json_is_pure_and_quiet_is_quiet(frame, tmp_path):
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--json", "--stats")
    assert r.exit_code == 0
    payload = json.loads(r.stdout)
    assert payload["radius"] == 3.0 and payload["stats"]["receivers"] > 0
    assert "note:" in r.stderr  # the notes go to stderr, never into the JSON
    for args in (["ao", frame["gbuffer"], "--out", tmp_path / "b.npy"],
                 ["render", "--scene", "boxes", "--size", "16x9", "--out", tmp_path / "b.npz"],
                 ["reference", frame["gbuffer"], "--out", tmp_path / "r.npy", "--rays", "2",
                  "--processes", "1"],
                 ["compare", frame["ao"], frame["ao"]],
                 ["demo", "--size", "16x9", "--out", tmp_path / "demo"]):
        r = invoke(*args, "-q")
        assert r.exit_code == 0 and r.output == "", (args, r.output)
        r = invoke(*args, "--json", "--no-progress")
        assert r.exit_code == 0
        assert isinstance(json.loads(r.stdout), dict), args


def test_progress_bars_only_on_a_terminal(frame, tmp_path, monkeypatch):
    import ssffao.cli as cli
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy")
    assert "orientation" not in r.stderr  # the runner's stderr is not a terminal
    monkeypatch.setattr(cli, "_stderr_is_terminal", lambda: True)
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy")
    assert "AO (ssffao)" in r.stderr and "orientation" in r.stderr
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--no-progress")
    assert "orientation" not in r.stderr
    r = invoke("render", "--scene", "boxes", "--size", "16x9", "--out", tmp_path / "b.npz")
    assert "row" in r.stderr


def test_compile_note_when_the_kernel_cache_is_cold(frame, tmp_path, monkeypatch):
    """A run that compiles says so before (stderr) and after (its time includes the
    compile, also in --json); -q silences the note."""
    import json
    import ssffao._jitcache as jc
    monkeypatch.setattr(jc, "kernels_cached", lambda method=None: False)
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy")
    assert "compiling kernels (first run only, about a minute on two cores)" in r.stderr
    assert "(including the first run's compile)" in r.stdout
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--method", "mipmap")
    assert "compiling the mipmap method's kernels (its first run only" in r.stderr
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "-q")
    assert r.output == ""
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--json")
    assert json.loads(r.stdout)["compiled"] is True
    monkeypatch.setattr(jc, "kernels_cached", lambda method=None: True)
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy")
    assert "compiling" not in r.stderr and "first run's compile" not in r.stdout
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--json")
    assert json.loads(r.stdout)["compiled"] is False


def test_each_method_is_marked_compiled_after_its_first_run(frame, tmp_path, monkeypatch):
    """The default job's kernels say nothing of mipmap's or dense's far fields: each
    method is noted once, then marked in the kernel cache."""
    import ssffao._jitcache as jc
    cache = tmp_path / "kernels"
    monkeypatch.setattr(jc, "_cache_folder", lambda: cache)
    assert not jc.kernels_cached("dense")
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--method", "dense")
    assert r.exit_code == 0 and "compiling the dense method's kernels" in r.stderr
    assert jc.kernels_cached("dense") and not jc.kernels_cached("mipmap")
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--method", "dense")
    assert "compiling" not in r.stderr


def test_threads(frame, tmp_path):
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--threads", "1")
    assert r.exit_code == 0, r.output
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), np.load(frame["ao"]))
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--threads", "4096")
    assert r.exit_code == 1 and "threads must be between" in r.stderr


def test_the_guard_band_warning_reaches_the_user(frame, tmp_path):
    from ssffao.gbuffer import save_gbuffer
    save_gbuffer(tmp_path / "crop.npz", frame["g"].crop_inner())
    r = invoke("ao", tmp_path / "crop.npz", "--out", tmp_path / "a.npy")
    assert r.exit_code == 0 and "no guard band" in r.stderr and "gx=5" in r.stderr
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy")
    assert "guard band" not in r.stderr


# -- compare for GPU output ----------------------------------------------------------------

def _gpu_capture(ao, path, *, flip=False, rgba=True):
    codes = np.rint(np.clip(ao, 0, 1) * 255).astype(np.uint8)
    if flip:
        codes = codes[::-1]
    img = np.dstack([codes, codes, codes, np.full_like(codes, 255)]) if rgba else codes
    from ssffao.io import write_png
    write_png(path, img)


def test_compare_an_rgba_capture_upside_down(frame, tmp_path):
    ao = np.load(frame["ao"])
    _gpu_capture(ao, tmp_path / "gl.png", flip=True)
    r = invoke("compare", tmp_path / "gl.png", frame["ao"])
    assert r.exit_code == 0
    bad = json.loads(r.stdout)
    assert bad["e_A"] > 0.02 and "--flip-y" in r.stderr
    r = invoke("compare", tmp_path / "gl.png", frame["ao"], "--flip-y")
    good = json.loads(r.stdout)
    assert good["e_A"] < 0.5 / 255 + 1e-6 and "upside down" not in r.stderr
    # differing channels need --channel
    codes = np.rint(ao * 255).astype(np.uint8)
    from ssffao.io import write_png
    write_png(tmp_path / "rg.png", np.dstack([codes, 255 - codes, codes]))
    r = invoke("compare", tmp_path / "rg.png", frame["ao"])
    assert r.exit_code == 1 and "--channel" in r.stderr
    r = invoke("compare", tmp_path / "rg.png", frame["ao"], "--channel", "B")
    assert r.exit_code == 0 and json.loads(r.stdout)["e_A"] < 0.5 / 255 + 1e-6


def test_compare_an_rgba_exr_capture(frame, tmp_path):
    """A float RGBA EXR, as a GPU port writes its AO target: equal channels read as one,
    upside down with --flip-y, differing channels need --channel (an EXR channel name)."""
    import OpenEXR
    ao = np.load(frame["ao"]).astype(np.float32)
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    up = np.ascontiguousarray(ao[::-1])
    with OpenEXR.File(hdr, {"R": up, "G": up, "B": up, "A": np.ones_like(up)}) as f:
        f.write(str(tmp_path / "gpu.exr"))
    r = invoke("compare", tmp_path / "gpu.exr", frame["ao"], "--flip-y")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["e_A"] < 1e-6
    r = invoke("compare", tmp_path / "gpu.exr", frame["ao"])
    assert json.loads(r.stdout)["e_A"] > 0.02 and "--flip-y" in r.stderr
    other = np.ascontiguousarray(1.0 - ao)
    with OpenEXR.File(hdr, {"R": other, "G": np.ascontiguousarray(ao)}) as f:
        f.write(str(tmp_path / "two.exr"))
    r = invoke("compare", tmp_path / "two.exr", frame["ao"])
    assert r.exit_code == 1 and "--channel" in r.stderr
    r = invoke("compare", tmp_path / "two.exr", frame["ao"], "--channel", "G")
    assert r.exit_code == 0 and json.loads(r.stdout)["e_A"] < 1e-6


def test_compare_reads_a_named_depth_channel_for_the_sky(frame, tmp_path):
    """--gbuffer as a multilayer EXR with two view layers: --depth-channel picks one (the
    error names the option otherwise); the depth options need --gbuffer."""
    import OpenEXR
    g = frame["g"]
    z = np.where(np.isinf(g.depth), 1e10, g.depth).astype(np.float32)
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {"A.Depth.Z": z, "B.Depth.Z": np.full_like(z, 3.0)}) as f:
        f.write(str(tmp_path / "layers.exr"))
    args = ("compare", frame["ao"], frame["ao"], "--gbuffer", tmp_path / "layers.exr",
            "--camera", frame["dir"] / "cam.json")
    r = invoke(*args)
    assert r.exit_code == 1 and "several depth channels" in r.stderr
    r = invoke(*args, "--depth-channel", "A.Depth.Z")
    sky = np.isinf(g.depth[g.inner])
    assert r.exit_code == 0 and json.loads(r.stdout)["pixels"] == int((~sky).sum())
    r = invoke(*args, "--depth-channel", "B.Depth.Z")
    assert json.loads(r.stdout)["pixels"] == sky.size
    r = invoke("compare", frame["ao"], frame["ao"], "--depth-channel", "Z")
    assert r.exit_code == 2 and "apply to --gbuffer" in r.output


def test_compare_leaves_sky_out_by_default(frame, tmp_path):
    ao = np.load(frame["ao"])
    g = frame["g"]
    sky = np.isinf(g.depth[g.inner])
    test = np.clip(ao - 0.05 * ~sky, 0, 1)
    np.save(tmp_path / "t.npy", test)
    by_ref = json.loads(invoke("compare", tmp_path / "t.npy", frame["ao"]).stdout)
    by_gbuffer = json.loads(invoke("compare", tmp_path / "t.npy", frame["ao"], "--gbuffer",
                                   frame["gbuffer"]).stdout)
    with_sky = json.loads(invoke("compare", tmp_path / "t.npy", frame["ao"],
                                 "--include-sky").stdout)
    assert by_ref["pixels"] == by_gbuffer["pixels"] == int((~sky).sum())
    assert by_ref["e_A"] == pytest.approx(by_gbuffer["e_A"])
    assert with_sky["pixels"] == sky.size and with_sky["e_A"] < by_ref["e_A"]
    # the sky mask from a depth image and its camera
    r = invoke("compare", tmp_path / "t.npy", frame["ao"], "--gbuffer",
               frame["dir"] / "single.exr", "--camera", frame["dir"] / "cam.json")
    assert json.loads(r.stdout)["pixels"] == by_gbuffer["pixels"]


def test_compare_max_e_a_and_pictures(frame, tmp_path):
    from PIL import Image
    ao = np.load(frame["ao"])
    np.save(tmp_path / "t.npy", np.clip(ao + 0.03, 0, 1))
    r = invoke("compare", tmp_path / "t.npy", frame["ao"], "--max-e-a", "2%",
               "--heatmap", tmp_path / "h.png", "--out", tmp_path / "e.png")
    assert r.exit_code == 1 and "exceeds --max-e-a 0.02" in r.stderr
    assert json.loads(r.stdout)["e_A"] > 0.02
    r = invoke("compare", tmp_path / "t.npy", frame["ao"], "--max-e-a", "0.05")
    assert r.exit_code == 0
    with Image.open(tmp_path / "h.png") as im:
        assert im.size[0] > 2 * ao.shape[1]  # the map and its colour bar
    for opt, name in (("--out", "no/such/e.png"), ("--heatmap", "x.txt")):
        r = invoke("compare", tmp_path / "t.npy", frame["ao"], opt, tmp_path / name)
        assert r.exit_code == 1 and "Traceback" not in r.output and opt in r.stderr


# -- render ----------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--scene", "boxes", "--vfov", "0"], "--vfov must be between 0 and 180"),
    (["--scene", "boxes", "--radius", "0"], "--radius must be positive"),
    (["--scene", "boxes", "--size", "100000x100000"], "too large"),
    (["--scene", "sponza"], "use shared:sponza"),
    (["--scene", "boxes", "--out", "g.npy"], "extension must be one of .npz"),
])
def test_render_errors_are_one_line(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    if "--out" not in args:
        args = args + ["--out", "g.npz"]
    r = invoke("render", *args)
    assert r.exit_code != 0 and message in r.output and "Traceback" not in r.output


def test_render_with_a_camera_json(tmp_path):
    import trimesh
    from ssffao.gbuffer import load_gbuffer
    box = trimesh.creation.box(extents=(2, 1, 2))
    box.export(tmp_path / "box.obj")
    (tmp_path / "view.json").write_text(json.dumps({"eye": [3, 3, 3], "target": [0, 0, 0],
                                                    "vfov_deg": 50}))
    r = invoke("render", tmp_path / "box.obj", "--camera", tmp_path / "view.json", "--size",
               "40x30", "--out", tmp_path / "a.npz")
    assert r.exit_code == 0, r.output
    r = invoke("render", tmp_path / "box.obj", "--eye", "3,3,3", "--target", "0,0,0",
               "--vfov", "50", "--size", "40x30", "--out", tmp_path / "b.npz")
    a, b = load_gbuffer(tmp_path / "a.npz"), load_gbuffer(tmp_path / "b.npz")
    np.testing.assert_array_equal(a.depth, b.depth)
    assert a.camera == b.camera and (a.gx, a.gy) == (b.gx, b.gy) == (4, 3)
    r = invoke("render", tmp_path / "box.obj", "--camera", tmp_path / "view.json", "--eye",
               "1,1,1", "--out", tmp_path / "c.npz")
    assert r.exit_code != 0 and "drop --eye" in r.output


def test_camera_json_problems_are_one_line(frame, tmp_path):
    np.save(tmp_path / "d.npy", frame["g"].depth)
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "huge.json").write_text('{"fx": ' + "1" * 5000 + "}")
    for cam in ("deep.json", "huge.json"):
        r = invoke("ao", tmp_path / "d.npy", "--camera", tmp_path / cam, "--out",
                   tmp_path / "a.npy")
        assert r.exit_code == 1 and cam in r.stderr and "Traceback" not in r.output


def test_scene_folder_that_is_not_one(tmp_path, monkeypatch):
    monkeypatch.setenv("SSFFAO_SCENES", str(tmp_path / "nowhere"))
    r = invoke("render", "--scene", "shared:sponza", "--out", tmp_path / "s.npz")
    assert r.exit_code == 1 and "SSFFAO_SCENES is set to" in r.stderr
    from ssffao.scenes.mesh import shared_scenes_dir
    with pytest.raises(FileNotFoundError, match="not a scene folder"):
        shared_scenes_dir()


def test_reference_of_a_depth_image(frame, tmp_path):
    d = frame["dir"]
    r = invoke("reference", d / "multi.exr", "--camera", d / "cam.json", "--out",
               tmp_path / "r.npy", "--rays", "4", "--processes", "1", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["rays_per_pixel"] == 4
    assert np.load(tmp_path / "r.npy").shape == frame["g"].inner_shape


def test_png_into_an_unwritable_folder_is_refused_before_computing(frame, tmp_path,
                                                                     monkeypatch):
    """``ao --png`` into a folder that cannot be written: one line naming it, exit 1, and
    nothing written (not the .npy either: every output is checked before the AO runs).
    The suite runs as root, where every folder is writable, so the folder's check is
    told so."""
    import os
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if os.fspath(p) ==
                        os.fspath(ro) else real(p, mode, **kw))
    r = invoke("ao", frame["gbuffer"], "--out", tmp_path / "a.npy", "--png", ro / "a.png",
               "--directions", "8")
    assert r.exit_code == 1
    assert "not writable" in r.stderr and str(ro) in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "a.npy").exists() and list(ro.iterdir()) == []


def test_first_hour_messages(frame, tmp_path):
    """What a new user's first hour tripped on: a folder given to `ao` is named as a
    folder (not "a depth image without a camera"); compare's help says what e_5 is; the
    reference's summary counts one process in the singular; a mesh orbit without a
    target names the options; the API's default_radius says what it takes."""
    r = invoke("ao", frame["dir"], "--out", tmp_path / "a.npy")
    assert r.exit_code == 1 and "is a folder" in r.stderr and "ssffao bake" in r.stderr
    r = invoke("compare", "--help")
    assert "e_5 (the share of pixels within 0.05" in " ".join(r.output.split())
    r = invoke("reference", frame["gbuffer"], "--rays", "4", "--processes", "1", "--out",
               tmp_path / "r.npy")
    assert r.exit_code == 0, r.output
    assert "on 1 process)" in r.output
    import trimesh
    trimesh.creation.box().export(tmp_path / "box.stl")
    r = invoke("bake", tmp_path / "box.stl", "--orbit-frames", "2", "--out", tmp_path / "b")
    assert r.exit_code != 0 and "--target X,Y,Z" in r.output and "--orbit-radius" in r.output
    with pytest.raises(TypeError, match="default_radius takes a GBuffer"):
        ssffao.default_radius(np.ones((4, 4)))
