"""Batch baking (ssffao.bake, `ssffao bake`) on tiny frames: failures, resume, meshes,
Dask against local."""

import json
import sys

import numpy as np
import pytest

from bakekit import (GUARD, SETTINGS, SIZE, npy_bytes, one_numba_thread, orbit_gbuffers,
                     rows_by_frame, run_cli, write_gbuffers)  # noqa: F401 (fixture)
from ssffao import bake as bk
from ssffao.io import load_ao, read_ao_png, write_camera_json, write_pfm

# Byte-identity checks run on the NumPy reference and on the fast path (both deterministic).
IMPLS = ["reference", "fast"]


@pytest.fixture(scope="module")
def gbuffers():
    return orbit_gbuffers()


# -- failures ---------------------------------------------------------------------------

def test_batch_with_failures_keeps_outputs_and_reports_errors(tmp_path, gbuffers):
    src = write_gbuffers(tmp_path / "in", gbuffers, 48)
    (src / "f_010.npz").write_bytes(b"PK\x03\x04 this is no zip file")
    g = gbuffers[20]
    bad = g.to_npz_dict()
    bad["depth"] = bad["depth"].copy()
    bad["depth"][5, 7] = np.nan
    np.savez(src / "f_020.npz", **bad)
    bad = gbuffers[30].to_npz_dict()
    bad["normals"] = bad["normals"][:-1]
    np.savez(src / "f_030.npz", **bad)
    # two depth images with their camera: one matches it, one has the wrong size
    depth = tmp_path / "depth"
    depth.mkdir()
    g = gbuffers[40]
    write_camera_json(depth / "camera.json", g.camera, gx=g.gx, gy=g.gy,
                      size=(g.shape[1], g.shape[0]))
    write_pfm(depth / "d_000.pfm", g.depth)
    write_pfm(depth / "d_001.pfm", g.depth[:-2])

    out = tmp_path / "out"
    r = run_cli(src, depth, "--out", out, "--directions", 8, "--radius", 3.0,
                "--no-progress")
    assert r.exit_code == 1, r.output
    assert "46 done, 0 skipped, 4 failed" in r.output

    rows, by = rows_by_frame(out)
    assert len(rows) == 50 and len(by) == 50
    failed = {f: by[f]["error"] for f in by if by[f]["status"] == "failed"}
    assert set(failed) == {"f_010", "f_020", "f_030", "d_001"}
    assert "not a valid .npz" in failed["f_010"]
    assert "NaN" in failed["f_020"]
    assert "normals" in failed["f_030"]
    assert "camera JSON" in failed["d_001"] and failed["d_001"].startswith("ValueError: ")
    for name in failed:
        assert not (out / f"{name}.npy").exists()
        assert by[name]["settings_hash"]
    for name, row in by.items():
        if name in failed:
            continue
        assert row["status"] == "ok"
        ao = load_ao(out / row["outputs"]["ao"])
        assert ao.shape == (18, 32) and ao.dtype == np.float32
        assert np.abs(read_ao_png(out / row["outputs"]["preview"]) - ao).max() <= 0.5 / 255 + 1e-6
        assert json.loads((out / f"{name}.json").read_text())["sha256"] == row["sha256"]
    # frames after a failure were not lost, and rows come in frame order
    assert by["f_011"]["status"] == "ok" and by["d_000"]["status"] == "ok"
    returned = bk.bake([src], tmp_path / "again", settings=SETTINGS, progress=False)
    assert [r["frame"] for r in returned] == sorted(p.stem for p in src.glob("*.npz"))


def test_run_frame_never_raises_for_a_bad_frame(tmp_path):
    frame = bk.Frame(name="missing", index=0, kind="gbuffer", source=str(tmp_path / "no.npz"))
    row = bk.run_frame(frame, SETTINGS, "ssffao", "fast", tmp_path)
    assert row["status"] == "failed" and row["error"].startswith("FileNotFoundError: ")
    row = bk.run_frame(frame, SETTINGS, "ssffao", "fast", tmp_path, fmt="tiff")
    assert row["status"] == "failed" and "format" in row["error"]


# -- resume -----------------------------------------------------------------------------

@pytest.mark.parametrize("impl", IMPLS)
def test_interrupted_then_resumed_matches_uninterrupted(tmp_path, gbuffers, monkeypatch, impl):
    src = write_gbuffers(tmp_path / "in", gbuffers, 6)
    full = tmp_path / "full"
    rows = bk.bake([src], full, settings=SETTINGS, impl=impl, progress=False)
    assert [r["status"] for r in rows] == ["ok"] * 6

    part = tmp_path / "part"
    real = bk.methods.compute_ao
    calls = []

    def interrupt_on_fourth(*args, **kw):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(bk.methods, "compute_ao", interrupt_on_fourth)
    with pytest.raises(KeyboardInterrupt):
        bk.bake([src], part, settings=SETTINGS, impl=impl, progress=False)
    monkeypatch.setattr(bk.methods, "compute_ao", real)
    rows, _ = rows_by_frame(part)
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert len(list(part.glob("*.npy"))) == 3

    rows = bk.bake([src], part, settings=SETTINGS, impl=impl, resume=True, progress=False)
    assert [r["status"] for r in rows] == ["skipped"] * 3 + ["ok"] * 3
    manifest, _ = rows_by_frame(part)
    assert [r["status"] for r in manifest] == ["ok"] * 3 + ["skipped"] * 3 + ["ok"] * 3
    assert npy_bytes(part) == npy_bytes(full)
    assert {p.name for p in part.glob("*.png")} == {p.name for p in full.glob("*.png")}


def test_cli_interrupted(tmp_path, gbuffers, monkeypatch):
    src = write_gbuffers(tmp_path / "in", gbuffers, 2)

    def interrupt(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(bk.methods, "compute_ao", interrupt)
    r = run_cli(src, "--out", tmp_path / "out", "--radius", 3.0, "--no-progress")
    assert r.exit_code == 130 and "--resume" in r.output


def test_resume_rule(tmp_path, gbuffers):
    src = write_gbuffers(tmp_path / "in", gbuffers, 3)
    out = tmp_path / "out"
    bk.bake([src], out, settings=SETTINGS, progress=False)

    def statuses(**kw):
        rows = bk.bake([src], out, resume=True, progress=False, **{"settings": SETTINGS, **kw})
        return [r["status"] for r in rows]

    assert statuses() == ["skipped"] * 3
    # the manifest lost: the sidecars suffice
    (out / bk.MANIFEST_NAME).unlink()
    assert statuses() == ["skipped"] * 3
    # a sidecar lost: the manifest's last good row suffices
    (out / "f_001.json").unlink()
    assert statuses() == ["skipped"] * 3
    # an output that no longer matches its record is baked again
    (out / "f_002.npy").write_bytes(b"garbage")
    assert statuses() == ["skipped", "skipped", "ok"]
    assert load_ao(out / "f_002.npy").shape == (18, 32)
    # other settings (and the per-frame radius) change the hash
    assert statuses(settings=SETTINGS.replace(directions=4)) == ["ok"] * 3
    assert statuses() == ["ok"] * 3
    assert statuses(auto_radius=True) == ["ok"] * 3
    assert statuses(auto_radius=True, settings=SETTINGS.replace(radius=7.0)) == ["skipped"] * 3
    # another output format
    assert statuses(fmt="exr") == ["ok"] * 3
    # without resume everything runs and the manifest starts afresh
    rows = bk.bake([src], out, settings=SETTINGS, progress=False)
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert len(bk.read_manifest(out / bk.MANIFEST_NAME)) == 3


# -- inputs -----------------------------------------------------------------------------

def test_mesh_orbit_and_camera_paths(tmp_path):
    out = tmp_path / "orbit"
    rows = bk.bake(["scene:courtyard"], out, orbit={"frames": 4}, size=SIZE, guard=GUARD,
                   settings=SETTINGS, progress=False)
    assert [r["frame"] for r in rows] == [f"courtyard_{i:04d}" for i in range(4)]
    assert all(r["status"] == "ok" for r in rows)
    assert len(list(out.glob("*.npy"))) == 4 and len(list(out.glob("*.png"))) == 4
    eyes = [tuple(r["camera"]["eye"]) for r in rows]
    assert len(set(eyes)) == 4
    from ssffao.scenes.procedural import procedural_scene
    assert np.allclose(eyes[0], procedural_scene("courtyard").eye)  # frame 0: the scene's camera

    # mesh files with a camera path JSON (a list) and an orbit JSON
    import trimesh
    ground = trimesh.creation.box(extents=(8, 0.2, 8))
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0, 0.6, 0))
    ground.export(tmp_path / "ground.stl")
    cube.export(tmp_path / "cube.obj")
    path = tmp_path / "path.json"
    path.write_text(json.dumps([{"eye": [4, 3, 4], "target": [0, 0, 0]},
                                {"eye": [-4, 3, 4], "target": [0, 0, 0], "vfov_deg": 50}]))
    rows = bk.bake([tmp_path / "ground.stl", tmp_path / "cube.obj"], tmp_path / "path",
                   camera=path, size=SIZE, guard=GUARD, settings=SETTINGS, progress=False)
    assert [(r["frame"], r["status"]) for r in rows] == [("ground_0000", "ok"),
                                                         ("ground_0001", "ok")]
    assert rows[1]["camera"]["vfov_deg"] == 50
    orbit = tmp_path / "orbit.json"
    orbit.write_text(json.dumps({"orbit": {"target": [0, 0, 0], "radius": 5, "height": 3,
                                           "frames": 3}}))
    r = run_cli(tmp_path / "cube.obj", tmp_path / "ground.stl", "--camera", orbit, "--out",
                tmp_path / "cli", "--size", "32x18", "--radius", 1.0, "--directions", 8,
                "--no-progress")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "cli").glob("*.npy")) == [
        "cube_0000.npy", "cube_0001.npy", "cube_0002.npy"]
    # one camera object, as `ssffao render --camera` takes it: a path of one frame
    one = tmp_path / "view.json"
    one.write_text(json.dumps({"eye": [4, 3, 4], "target": [0, 0, 0], "vfov_deg": 50}))
    r = run_cli(tmp_path / "cube.obj", "--camera", one, "--out", tmp_path / "one", "--size",
                "32x18", "--radius", 1.0, "--directions", 8, "--no-progress")
    assert r.exit_code == 0, r.output
    assert [p.name for p in (tmp_path / "one").glob("*.npy")] == ["cube_0000.npy"]
    _, by = rows_by_frame(tmp_path / "one")
    assert by["cube_0000"]["camera"]["vfov_deg"] == 50


def test_discovery(tmp_path, gbuffers):
    src = write_gbuffers(tmp_path / "in", gbuffers, 3)
    (src / "notes.txt").write_text("not a frame")
    (src / ".hidden.npz").write_bytes(b"")
    frames = bk.discover_frames([src])
    assert [f.name for f in frames] == ["f_000", "f_001", "f_002"]
    assert [f.index for f in frames] == [0, 1, 2] and {f.kind for f in frames} == {"gbuffer"}
    globbed = bk.discover_frames([str(src / "f_00[12].npz"), src / "f_000.npz"])
    assert [f.name for f in globbed] == ["f_001", "f_002", "f_000"]
    # files in the output folder are not taken for inputs
    bk.bake([src / "f_000.npz"], tmp_path / "out", settings=SETTINGS, progress=False)
    assert [f.name for f in bk.discover_frames([str(tmp_path / "*")],
                                               out_dir=tmp_path / "out")] == [
        "f_000", "f_001", "f_002"]
    with pytest.raises(ValueError, match="is the output folder"):
        bk.discover_frames([src], out_dir=src)
    with pytest.raises(ValueError, match="frame name 'f_000'"):
        bk.discover_frames([src, tmp_path / "in" / "f_000.npz"])
    with pytest.raises(FileNotFoundError, match="input not found"):
        bk.discover_frames([tmp_path / "nope.npz"])
    with pytest.raises(FileNotFoundError, match="no files match"):
        bk.discover_frames([str(tmp_path / "*.pfm")])
    write_pfm(tmp_path / "lonely.pfm", gbuffers[0].depth)
    with pytest.raises(ValueError, match="needs a camera JSON"):
        bk.discover_frames([tmp_path / "lonely.pfm"])
    # a folder of G-buffers with AO outputs beside them: the .npy files are not frames
    # (each skipped with a warning); named explicitly, one still gets its error
    mixed = write_gbuffers(tmp_path / "mixed", gbuffers, 2)
    np.save(mixed / "f_000.npy", np.ones((4, 4), np.float32))     # f_000's AO
    np.save(mixed / "ao.npy", np.ones((4, 4), np.float32))
    with pytest.warns(UserWarning) as caught:
        frames = bk.discover_frames([mixed])
    assert [f.name for f in frames] == ["f_000", "f_001"]
    said = " ".join(str(w.message) for w in caught)
    assert "f_000.npy" in said and "G-buffer f_000.npz" in said
    assert "ao.npy" in said and "camera JSON" in said
    with pytest.warns(UserWarning):
        assert [f.name for f in bk.discover_frames([str(mixed / "*")])] == ["f_000", "f_001"]
    with pytest.raises(ValueError, match="needs a camera JSON"), pytest.warns(UserWarning):
        bk.discover_frames([mixed, mixed / "ao.npy"])
    r = run_cli(mixed, "--out", tmp_path / "mixed_out", "--radius", 3.0, "--directions", 8,
                "--no-progress")
    assert r.exit_code == 0, r.output
    assert "note: skipped" in r.stderr and "ao.npy" in r.stderr
    assert sorted(p.name for p in (tmp_path / "mixed_out").glob("*.npy")) == [
        "f_000.npy", "f_001.npy"]
    # a folder of depth images alone, without any camera: the error, not a warning
    lone = tmp_path / "lone"
    lone.mkdir()
    np.save(lone / "d.npy", gbuffers[0].depth)
    with pytest.raises(ValueError, match="needs a camera JSON"):
        bk.discover_frames([lone])
    import trimesh
    trimesh.creation.box().export(tmp_path / "box.stl")
    with pytest.raises(ValueError, match="needs a camera path"):
        bk.discover_frames([tmp_path / "box.stl"])
    with pytest.raises(ValueError, match="not both"):
        bk.discover_frames([tmp_path / "box.stl"], orbit={"frames": 2}, camera=[
            {"eye": [0, 1, 0], "target": [1, 1, 1]}])
    with pytest.raises(ValueError, match="one mesh per batch"):
        bk.discover_frames([tmp_path / "box.stl", "scene:boxes"], orbit={"frames": 2})


def test_camera_path_validation(tmp_path):
    cams = bk.read_camera_path({"orbit": {"target": [0, 0, 0], "radius": 2, "height": 1,
                                          "frames": 4, "start_deg": 90}})
    assert len(cams) == 4 and np.allclose(cams[0]["eye"], (0, 1, 2))
    assert np.allclose(cams[1]["eye"], (-2, 1, 0))
    for bad, msg in [([], "non-empty list"), ([{"eye": [0, 0, 0]}], "missing 'target'"),
                     ([{"eye": [0, 0], "target": [1, 1, 1]}], "'eye' must be a list of 3 numbers"),
                     ([{"eye": [0, 0, "a"], "target": [1, 1, 1]}], r"'eye'\[2\] must be a number"),
                     ({"orbit": {"target": [0, 0, 0], "radius": True, "frames": 2}},
                      "'radius' must be a number"),
                     ([{"eye": [0, 0, 1], "target": [0, 0, 0], "fov": 3}], "unknown key"),
                     ({"orbit": {"target": [0, 0, 0], "frames": 3}}, "missing 'radius'"),
                     ({"orbit": {"target": [0, 0, 0], "radius": 1, "frames": 0}}, "frames"),
                     ({"cameras": []}, "list of cameras"),
                     ({"eye": [0, 0, 1], "target": [0, 0, 0], "fx": 3}, "one camera")]:
        with pytest.raises(ValueError, match=msg):
            bk.read_camera_path(bad)
    p = tmp_path / "p.json"
    p.write_text("[{")
    with pytest.raises(ValueError, match="camera path .*p.json: invalid JSON"):
        bk.read_camera_path(p)
    p.write_text('{"orbit": {"frames": 2, "frames": 3}}')
    with pytest.raises(ValueError, match="duplicate key 'frames'"):
        bk.read_camera_path(p)


# -- the command ------------------------------------------------------------------------

def test_cli_depth_images_exr_and_resume(tmp_path, gbuffers):
    depth = tmp_path / "depth"
    depth.mkdir()
    g = gbuffers[0]
    cam = tmp_path / "cam.json"
    write_camera_json(cam, g.camera, gx=g.gx, gy=g.gy, size=(g.shape[1], g.shape[0]))
    for i in range(3):
        np.save(depth / f"frame_{i}.npy", gbuffers[i].depth)
    out = tmp_path / "out"
    args = (depth, "--camera", cam, "--out", out, "--format", "exr", "--directions", 8,
            "--threads", 1)
    r = run_cli(*args)
    assert r.exit_code == 0, r.output
    assert "3 done, 0 skipped, 0 failed" in r.output and "frames/min" in r.output
    assert "no --radius given" in r.output  # the per-frame radius note
    rows, by = rows_by_frame(out)
    assert by["frame_1"]["radius_source"] == "median" and by["frame_1"]["outputs"]["ao"] == \
        "frame_1.exr"
    assert load_ao(out / "frame_1.exr").shape == (18, 32)
    r = run_cli(*args, "--resume")
    assert r.exit_code == 0 and "0 done, 3 skipped, 0 failed" in r.output
    r = run_cli(depth, "--out", tmp_path / "o2", "--orbit-radius", 3)
    assert r.exit_code == 2 and "--orbit-frames" in r.output
    r = run_cli(tmp_path / "missing", "--out", tmp_path / "o3")
    assert r.exit_code == 1 and "input not found" in r.output


def test_bake_reads_a_camera_json_with_a_byte_order_mark(tmp_path, gbuffers):
    """A camera JSON saved by a Windows editor starts with a UTF-8 BOM: read_camera_json
    accepts it, and so does bake, given as --camera and as a camera.json beside the
    images (bake once refused what read_camera_json accepted)."""
    depth = tmp_path / "depth"
    depth.mkdir()
    g = gbuffers[0]
    write_camera_json(depth / "camera.json", g.camera, gx=g.gx, gy=g.gy,
                      size=(g.shape[1], g.shape[0]))
    text = (depth / "camera.json").read_text()
    (depth / "camera.json").write_bytes(b"\xef\xbb\xbf" + text.encode())
    (tmp_path / "cam.json").write_bytes(b"\xef\xbb\xbf" + text.encode())
    np.save(depth / "frame_0.npy", g.depth)
    for extra in ((), ("--camera", tmp_path / "cam.json")):
        out = tmp_path / f"out{len(extra)}"
        r = run_cli(depth, *extra, "--out", out, "--directions", 8, "--radius", 3.0,
                    "--no-progress")
        assert r.exit_code == 0, r.output
        assert (out / "frame_0.npy").is_file()


def test_cli_quiet_json_and_threads(tmp_path, gbuffers):
    """--quiet prints only errors (a failed frame's line; exit status 1); --json prints one
    JSON object on stdout with the counts and the failures, notes going to stderr; the
    old --progress flag is still accepted."""
    src = write_gbuffers(tmp_path / "in", gbuffers, 2)
    (src / "f_001.npz").write_bytes(b"PK\x03\x04 this is no zip file")
    args = (src, "--directions", 8, "--threads", 1)
    r = run_cli(*args, "--out", tmp_path / "q", "--quiet")
    assert r.exit_code == 1
    assert r.stdout == "" and "failed: f_001" in r.stderr and "note:" not in r.stderr
    assert (tmp_path / "q" / "f_000.npy").exists()
    r = run_cli(*args, "--out", tmp_path / "j", "--json")
    assert r.exit_code == 1
    payload = json.loads(r.stdout)
    assert (payload["frames"], payload["done"], payload["failed"]) == (2, 1, 1)
    assert payload["failures"][0]["frame"] == "f_001" and payload["failures"][0]["error"]
    assert "no --radius given" in r.stderr
    r = run_cli(*args, "--out", tmp_path / "j", "--resume", "--progress", "--json")
    assert r.exit_code == 1 and json.loads(r.stdout)["skipped"] == 1


def test_missing_dask_is_a_clear_error(tmp_path, gbuffers, monkeypatch):
    src = write_gbuffers(tmp_path / "in", gbuffers, 1)
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match="optional packages dask and distributed"):
        bk.bake([src], tmp_path / "out", scheduler="tcp://127.0.0.1:1", progress=False)
    r = run_cli(src, "--out", tmp_path / "out", "--dask-scheduler", "tcp://127.0.0.1:1")
    assert r.exit_code == 1 and "pip install" in r.output


# -- Dask ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed", reason="distributed is not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1",
                                  env={"NUMBA_NUM_THREADS": "1"}) as cluster, \
            distributed.Client(cluster) as client:
        yield client


@pytest.mark.parametrize("impl", IMPLS)
def test_dask_matches_local(tmp_path, gbuffers, dask_client, impl):
    import numba
    src = write_gbuffers(tmp_path / "in", gbuffers, 4)
    (src / "f_broken.npz").write_bytes(b"broken")
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # local: all cores
    local = bk.bake([src], tmp_path / "local", settings=SETTINGS, impl=impl, progress=False)
    rows = bk.bake([src], tmp_path / "dask", settings=SETTINGS, impl=impl, client=dask_client,
                   progress=False)
    assert [r["frame"] for r in rows] == [r["frame"] for r in local]
    assert [r["status"] for r in rows] == ["ok"] * 4 + ["failed"]
    assert rows[-1]["error"] == local[-1]["error"]
    assert rows[1]["worker"] != local[1]["worker"]
    manifest, _ = rows_by_frame(tmp_path / "dask")
    assert sorted(r["frame"] for r in manifest) == sorted(r["frame"] for r in rows)
    assert npy_bytes(tmp_path / "dask") == npy_bytes(tmp_path / "local")


def test_cli_dask_scheduler(tmp_path, gbuffers, dask_client):
    src = write_gbuffers(tmp_path / "in", gbuffers, 3)
    args = ("--directions", 8, "--radius", 3.0, "--impl", "reference", "--no-progress")
    r = run_cli(src, "--out", tmp_path / "local", *args)
    assert r.exit_code == 0, r.output
    r = run_cli(src, "--out", tmp_path / "dask", "--dask-scheduler",
                dask_client.scheduler.address, *args)
    assert r.exit_code == 0 and "3 done, 0 skipped, 0 failed" in r.output, r.output
    assert npy_bytes(tmp_path / "dask") == npy_bytes(tmp_path / "local")
    r = run_cli(src, "--out", tmp_path / "dask", "--dask-scheduler",
                dask_client.scheduler.address, "--resume", *args)
    assert r.exit_code == 0 and "0 done, 3 skipped" in r.output, r.output


def test_dask_object_space_matches_local(tmp_path, dask_client):
    kw = dict(orbit={"frames": 3}, size=SIZE, guard=GUARD, settings=SETTINGS,
              method="object-space", rays=8, progress=False)
    local = bk.bake(["scene:courtyard"], tmp_path / "local", **kw)
    rows = bk.bake(["scene:courtyard"], tmp_path / "dask", client=dask_client, **kw)
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert {r["worker"] for r in rows}.isdisjoint(r["worker"] for r in local)
    assert npy_bytes(tmp_path / "dask") == npy_bytes(tmp_path / "local")
