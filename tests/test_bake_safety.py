"""What a bake folder must survive: a second bake, a foreign writer, failures after
success, torn manifests, killed processes, a change of format, inputs among the outputs."""

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ssffao
from bakekit import (SETTINGS, one_numba_thread, orbit_gbuffers, rows_by_frame, run_cli,
                     statuses, write_gbuffers)  # noqa: F401 (fixture)
from ssffao import bake as bk
from ssffao.bake.lock import LOCK_NAME
from ssffao.io import write_camera_json, write_exr, write_pfm


@pytest.fixture
def src(tmp_path):
    return write_gbuffers(tmp_path / "in", orbit_gbuffers(), 3)


def bake(inputs, out, **kw):
    return bk.bake(inputs, out, settings=kw.pop("settings", SETTINGS), progress=False, **kw)


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def python(code, *args, **kw):
    """Run ``code`` in a fresh interpreter that imports this tree's ssffao."""
    env = dict(os.environ)
    root = str(Path(ssffao.__file__).parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")])
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], env=env,
                            stdout=subprocess.PIPE, text=True, **kw)


# -- the folder lock ----------------------------------------------------------------------

HOLD_LOCK = """
import sys, time
from ssffao.bake.lock import folder_lock
with folder_lock(sys.argv[1], "holder-run"):
    print("locked", flush=True)
    time.sleep(120)
"""


def test_a_second_bake_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over(
        tmp_path, src):
    out = tmp_path / "out"
    bake([src], out)
    before = (out / bk.MANIFEST_NAME).read_bytes()
    holder = python(HOLD_LOCK, out)
    try:
        assert holder.stdout.readline().strip() == "locked"
        expected = f"process {holder.pid} on {socket.gethostname()}, run holder-run"
        with pytest.raises(bk.FolderInUseError, match=expected):
            bake([src], out)
        r = run_cli(src, "--out", out, "--radius", 3.0, "--no-progress")
        assert r.exit_code == 1 and "in use by another bake" in r.output
        assert str(holder.pid) in r.output
        # the refused runs touched nothing: the first run's manifest is whole
        assert (out / bk.MANIFEST_NAME).read_bytes() == before
    finally:
        holder.kill()
        holder.wait()
    # SIGKILL left the lock file behind; the lock itself died with its process
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == holder.pid
    assert statuses(bake([src], out, resume=True)) == ["skipped"] * 3
    assert not (out / LOCK_NAME).exists()


# -- checksums ----------------------------------------------------------------------------

def test_checksums_are_of_the_bytes_this_run_wrote(tmp_path, src, monkeypatch):
    frame = src / "f_000.npz"
    clean = tmp_path / "clean"
    bake([frame], clean)
    mine = sha256(clean / "f_000.npy")

    out = tmp_path / "out"
    foreign = tmp_path / "foreign.npy"
    np.save(foreign, np.zeros((18, 32), np.float32))
    real = ssffao.io.write_ao_png

    def intruder_then_preview(path, ao, **kw):
        # another writer replaces the AO while this frame writes its preview
        os.replace(foreign, out / "f_000.npy")
        real(path, ao, **kw)

    monkeypatch.setattr(ssffao.io, "write_ao_png", intruder_then_preview)
    [row] = bake([frame], out)
    monkeypatch.undo()
    assert row["status"] == "ok" and row["sha256"]["ao"] == mine
    assert sha256(out / "f_000.npy") != mine
    # so the record does not vouch for the foreign file, and resume bakes the frame again
    assert statuses(bake([frame], out, resume=True)) == ["ok"]
    assert sha256(out / "f_000.npy") == mine


# -- failures -----------------------------------------------------------------------------

def test_a_frame_that_fails_loses_its_old_record_and_outputs(tmp_path, src):
    out = tmp_path / "out"
    assert statuses(bake([src], out)) == ["ok"] * 3
    good = (src / "f_001.npz").read_bytes()
    (src / "f_001.npz").write_bytes(b"PK\x03\x04 broken")
    rows = bake([src], out)
    assert statuses(rows) == ["ok", "failed", "ok"]
    assert [p.name for p in out.glob("f_001*")] == []
    (src / "f_001.npz").write_bytes(good)
    r = run_cli(src, "--out", out, "--directions", 8, "--radius", 3.0, "--resume",
                "--no-progress")
    assert r.exit_code == 0 and "1 done, 2 skipped, 0 failed" in r.output


def test_a_failure_in_the_manifest_outweighs_a_sidecar_left_behind(tmp_path, src):
    """A worker that died mid-frame cleaned nothing up: the manifest's failure row alone
    must make resume bake the frame again."""
    out = tmp_path / "out"
    bake([src], out)
    kept = {p.name: p.read_bytes() for p in out.glob("f_002.*")}
    good = (src / "f_002.npz").read_bytes()
    (src / "f_002.npz").write_bytes(b"broken")
    assert statuses(bake([src], out)) == ["ok", "ok", "failed"]
    for name, data in kept.items():
        (out / name).write_bytes(data)
    (src / "f_002.npz").write_bytes(good)
    assert statuses(bake([src], out, resume=True)) == ["skipped", "skipped", "ok"]
    assert statuses(bake([src], out, resume=True)) == ["skipped"] * 3


# -- the manifest -------------------------------------------------------------------------

def test_a_torn_last_line_does_not_swallow_the_next_row(tmp_path, src):
    out = tmp_path / "out"
    bake([src / "f_000.npz", src / "f_001.npz"], out)
    with open(out / bk.MANIFEST_NAME, "ab") as f:
        f.write(b'{"frame": "f_001", "status": "o')  # a crash in the middle of a row
    rows = bake([src], out, resume=True)
    assert statuses(rows) == ["skipped", "skipped", "ok"]
    manifest, _ = rows_by_frame(out)
    assert [(r["frame"], r["status"]) for r in manifest] == [
        ("f_000", "ok"), ("f_001", "ok"),
        ("f_000", "skipped"), ("f_001", "skipped"), ("f_002", "ok")]


# -- killed processes -----------------------------------------------------------------------

KILLED_MID_WRITE = """
import os, signal, sys
from ssffao import Settings
from ssffao.bake import bake
real = os.replace
def replace(src, dst):
    if str(dst).endswith(".tmp.npy"):  # the AO is half way to its final name
        os.kill(os.getpid(), signal.SIGKILL)
    real(src, dst)
os.replace = replace
bake([sys.argv[1]], sys.argv[2], settings=Settings(directions=8, radius=3.0),
     impl="reference", progress=False)
"""


def test_temporary_files_of_a_killed_bake_are_removed(tmp_path, src):
    out = tmp_path / "out"
    killed = python(KILLED_MID_WRITE, src, out)
    assert killed.wait() == -signal.SIGKILL
    left = sorted(p.name for p in out.iterdir() if p.name.startswith(".f_000"))
    assert left and all(".tmp" in n for n in left)
    (out / "notes.tmp").write_text("a user's file")
    (out / ".keep").write_text("")
    assert statuses(bake([src], out, resume=True)) == ["ok"] * 3
    hidden = sorted(p.name for p in out.iterdir() if p.name.startswith("."))
    assert hidden == [".keep"]
    assert (out / "notes.tmp").exists()


# -- formats and inputs ---------------------------------------------------------------------

def test_switching_format_leaves_no_stale_outputs(tmp_path, src):
    out = tmp_path / "out"
    bake([src], out)
    bake([src], out, fmt="exr")
    assert sorted(p.suffix for p in out.glob("f_000.*")) == [".exr", ".json", ".png"]
    assert json.loads((out / "f_000.json").read_text())["outputs"]["ao"] == "f_000.exr"
    assert statuses(bake([src], out, fmt="npy", resume=True)) == ["ok"] * 3
    assert list(out.glob("*.exr")) == []


def test_outputs_never_replace_an_input(tmp_path):
    g = orbit_gbuffers()[0]
    folder = tmp_path / "renders"
    folder.mkdir()
    cam = folder / "cam.json"
    write_camera_json(cam, g.camera, gx=g.gx, gy=g.gy, size=(g.shape[1], g.shape[0]))
    write_exr(folder / "d.exr", g.depth)
    write_pfm(folder / "cam.pfm", g.depth)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    # d.npy would do, but the stale-format cleaning would remove d.exr, the input
    with pytest.raises(ValueError, match="would replace the input .*d.exr"):
        bake([folder / "d.exr"], folder, camera=cam)
    # frame "cam" has the sidecar cam.json: the camera JSON
    with pytest.raises(ValueError, match="would replace the input .*cam.json"):
        bake([folder / "cam.pfm"], folder, camera=cam)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    frame = bk.discover_frames([folder / "d.exr"], camera=cam)[0]
    row = bk.run_frame(frame, SETTINGS, out_dir=folder)
    assert row["status"] == "failed" and "would replace the input" in row["error"]
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_sidecars_and_outputs_get_the_usual_permissions(tmp_path, src):
    out = tmp_path / "out"
    bake([src / "f_000.npz"], out)
    umask = os.umask(0)
    os.umask(umask)
    for name in ("f_000.npy", "f_000.png", "f_000.json", bk.MANIFEST_NAME):
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~umask, name


def test_no_frame_replaces_another_frames_input(tmp_path):
    """Frame "camera" (from another folder) has the sidecar camera.json, which is the
    camera JSON of frame "b" in the output folder."""
    g = orbit_gbuffers()[0]
    for folder in (tmp_path / "renders", tmp_path / "other"):
        folder.mkdir()
        write_camera_json(folder / "camera.json", g.camera, gx=g.gx, gy=g.gy,
                          size=(g.shape[1], g.shape[0]))
    write_pfm(tmp_path / "renders" / "b.pfm", g.depth)
    write_pfm(tmp_path / "other" / "camera.pfm", g.depth)
    before = (tmp_path / "renders" / "camera.json").read_bytes()
    with pytest.raises(ValueError, match="frame 'camera' .* would replace the input "
                                         ".*renders/camera.json"):
        bake([tmp_path / "other" / "camera.pfm", tmp_path / "renders" / "b.pfm"],
             tmp_path / "renders")
    assert (tmp_path / "renders" / "camera.json").read_bytes() == before


def test_a_manifest_with_damaged_bytes_keeps_its_good_rows(tmp_path):
    """A manifest line that is not UTF-8 (a disk error, a bad copy) or JSON nested too deep
    is left out like a torn line: the other rows are kept (it once raised a
    UnicodeDecodeError that named no file, and the whole resume failed); a folder in its
    place is an error naming it."""
    from ssffao.bake.manifest import read_manifest
    p = tmp_path / "manifest.jsonl"
    good = [{"frame": "a", "status": "done"}, {"frame": "b", "status": "done"}]
    p.write_bytes(json.dumps(good[0]).encode() + b"\n\x80\xff{\"frame\"\n"
                  + b"[" * 100000 + b"\n" + json.dumps(good[1]).encode() + b"\n")
    assert read_manifest(p) == good
    (tmp_path / "folder.jsonl").mkdir()
    with pytest.raises(ValueError, match="folder.jsonl"):
        read_manifest(tmp_path / "folder.jsonl")
