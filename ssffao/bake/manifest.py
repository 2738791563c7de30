"""The manifest (one JSON row per frame and run), the settings hash and the resume rule."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .. import __version__
from ..settings import Settings
from .frames import Frame
from .methods import DEFAULT_RAYS, OBJECT_SPACE, _falloff_key, _used, _with_radius
from .outputs import _file_sha256, output_names

__all__ = ["MANIFEST_NAME", "ROW_FIELDS", "settings_hash", "read_manifest"]

MANIFEST_NAME = "manifest.jsonl"

#: Every field of a manifest row (and of a sidecar), with its meaning. Rows of failed
#: frames lack the output fields; rows of skipped frames repeat the record they trust.
ROW_FIELDS = {
    "frame": "frame name (file stem, or <stem>_<index> for mesh frames); outputs are "
             "<frame>.npy|.exr, <frame>.png, <frame>.json",
    "index": "position of the frame in the batch (0-based)",
    "kind": "'gbuffer', 'depth' or 'mesh'",
    "input": "the input file (absolute path), or the mesh sources joined by '+'",
    "camera": "depth frames: the camera JSON; mesh frames: {eye, target, up, vfov_deg}; "
              "otherwise null",
    "status": "'ok', 'skipped' (resume found finished outputs) or 'failed'",
    "error": "failed frames only: '<ExceptionType>: <message>'",
    "settings_hash": "settings_hash(): what the outputs depend on besides the input",
    "method": "AO method ('ssffao', 'mipmap', 'sparse', 'dense' or 'object-space')",
    "impl": "implementation asked for ('fast' or 'reference'; null for 'object-space')",
    "impl_used": "only if it differs from impl (the fast path was unavailable)",
    "settings": "Settings.to_dict() as used (radius resolved; 'object-space': falloff and "
                "radius only)",
    "radius": "the falloff radius used (a Falloff object's own, scaled to the per-frame "
              "radius when there is one)",
    "radius_source": "'settings', 'gbuffer' (stored with the input or scene) or "
                     "'median' (a quarter of the median depth)",
    "shape": "[height, width] of the AO (the inner image)",
    "guard": "[gx, gy] guard band of the G-buffer",
    "outputs": "{'ao': file, 'preview': file} relative to the output folder",
    "sha256": "{'ao': hex, 'preview': hex} of the output files",
    "seconds": "AO computation time (compute_ao, or the tracing)",
    "load_seconds": "reading (or rendering) the input",
    "write_seconds": "writing the outputs",
    "total_seconds": "the whole frame, on the machine that ran it",
    "stats": "compute_ao's stats: what the fast path sampled and skipped; "
             "'object-space': rays traced and tracing processes",
    "rays": "'object-space' only: rays per pixel",
    "seed": "'object-space' only: seed of the ray directions",
    "finished_by": "skipped frames only: the run that wrote the outputs",
    "worker": "'<host>:<pid>' of the process that ran the frame",
    "run": "id of the bake invocation that wrote the row",
    "time": "UTC time the row was made (ISO 8601)",
    "version": "ssffao version",
}


def settings_hash(frame: Frame, settings: Settings, method: str = "ssffao",
                  impl: str = "fast", *, auto_radius: bool = False,
                  rays: int = DEFAULT_RAYS, seed: int = 0, bent_normals: bool = False) -> str:
    """Hash of everything a frame's outputs depend on besides its input file.

    For the screen-space methods ``settings.digest(method, impl)``; for
    ``"object-space"`` the tracer's ``rays`` and ``seed`` (its other settings are the
    falloff's). Then, for every method: the falloff as it acts (kind, radius, support, a
    user function's table), with the radius left out when ``auto_radius`` (then it is a
    function of the input), ``auto_radius`` itself, :meth:`Frame.render_key` (mesh
    frames: mesh, camera, size, guard band), and ``bent_normals`` when set (a bake
    without them keeps the key it always had).
    """
    base = _with_radius(settings, 1.0) if auto_radius else _used(settings)
    if method == OBJECT_SPACE:
        d = {"trace": {"rays": int(rays), "seed": int(seed)}}
    else:
        d = {"ao": base.digest(method, impl)}
    d.update(method=method, falloff=_falloff_key(base), auto_radius=bool(auto_radius),
             render=frame.render_key())
    if bent_normals:
        d["bent_normals"] = True
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _now():
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _worker_id():
    return f"{socket.gethostname()}:{os.getpid()}"


def _json_value(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {str(k): _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def _base_row(frame, key, method, impl):
    return {"frame": frame.name, "index": frame.index, "kind": frame.kind,
            "input": frame.source, "camera": frame.camera_record(), "status": None,
            "settings_hash": key, "method": method, "impl": impl}


def _failed_row(frame, key, method, impl, run, exc, t0=None):
    row = _base_row(frame, key, method, impl)
    row["status"] = "failed"
    row["error"] = f"{type(exc).__name__}: {exc}"
    if t0 is not None:
        row["total_seconds"] = time.perf_counter() - t0
    row.update(worker=_worker_id(), run=run, time=_now(), version=__version__)
    return row


# -- manifest and resume --------------------------------------------------------------

def read_manifest(path) -> list[dict]:
    """The rows of a manifest (JSON lines); unreadable lines (a torn last line after a
    crash, bytes that are not UTF-8, JSON too deep to parse) are left out, so a damaged
    manifest costs only the frames of its damaged lines (they are baked again on
    resume). A missing file gives ``[]``; a folder or an unreadable file, a ValueError
    naming it."""
    rows = []
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return rows
    except OSError as exc:
        raise ValueError(f"cannot read manifest {os.fspath(path)}: "
                         f"{exc.strerror or exc}") from None
    for line in data.split(b"\n"):
        with contextlib.suppress(UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            obj = json.loads(line.decode("utf-8"))
            if isinstance(obj, dict):
                rows.append(obj)
    return rows


class _Manifest:
    """Appends rows to ``manifest.jsonl``: one ``write`` per row, then ``fsync``.

    A fresh manifest replaces the old one; an appended one first ends a torn last line
    (a row cut short by a crash), which would otherwise swallow the first new row.
    """

    def __init__(self, path: Path, *, append: bool):
        flags = os.O_RDWR | os.O_CREAT | os.O_APPEND | (0 if append else os.O_TRUNC)
        self.fd = os.open(path, flags, 0o666)
        size = os.fstat(self.fd).st_size
        if size and os.pread(self.fd, 1, size - 1) != b"\n":
            self._write(b"\n")

    def _write(self, data: bytes) -> None:
        while data:
            n = os.write(self.fd, data)
            data = data[n:]
        os.fsync(self.fd)

    def write(self, row: dict) -> None:
        self._write((json.dumps(row) + "\n").encode("utf-8"))

    def close(self):
        os.close(self.fd)


def _finished_record(frame, key, fmt, out_dir: Path, manifest_rows):
    """The record proving ``frame`` is done with hash ``key``, or None (resume rule).

    A frame whose last manifest row is a failure is not done, whatever its sidecar says.
    """
    names = output_names(frame.name, fmt)
    mine = [r for r in manifest_rows if r.get("frame") == frame.name]
    if mine and mine[-1].get("status") == "failed":
        return None
    record = None
    with contextlib.suppress(OSError, ValueError):
        with open(out_dir / names["sidecar"], encoding="utf-8") as f:
            record = json.load(f)
        if not isinstance(record, dict):
            record = None
    if record is None:
        for row in reversed(mine):
            if row.get("status") in ("ok", "skipped"):
                record = row
                break
    if record is None or record.get("settings_hash") != key:
        return None
    outputs, sums = record.get("outputs"), record.get("sha256")
    if not isinstance(outputs, dict) or not isinstance(sums, dict):
        return None
    if outputs.get("ao") != names["ao"] or outputs.get("preview") != names["preview"]:
        return None
    for k, name in outputs.items():
        p = out_dir / name
        try:
            if not p.is_file() or _file_sha256(p) != sums.get(k):
                return None
        except OSError:
            return None
    return record


def _skipped_row(frame, record, run):
    row = _base_row(frame, record["settings_hash"], record.get("method"),
                    record.get("impl"))
    row["status"] = "skipped"
    for k in ("radius", "radius_source", "shape", "guard", "outputs", "sha256"):
        if k in record:
            row[k] = record[k]
    row["finished_by"] = record.get("run")
    row.update(worker=_worker_id(), run=run, time=_now(), version=__version__)
    return row


