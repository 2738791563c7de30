"""Batch AO baking: many frames in, AO files and a manifest out; resumable, local or Dask.

Inputs
------
:func:`discover_frames` turns the command line's inputs into frames (:class:`Frame`), in
a deterministic order with one name per frame (the file stem):

* G-buffer ``.npz`` files (:func:`ssffao.gbuffer.load_gbuffer`);
* depth images (``.npy``, ``.pfm``, ``.exr``, ``.png``) with a camera JSON
  (:func:`ssffao.io.read_camera_json`): the one given as ``camera=``, else a
  ``camera.json`` in the image's folder; converted by
  :func:`ssffao.io.gbuffer_from_depth_image`;
* folders (their G-buffers and depth images, not recursive, hidden files skipped) and
  glob patterns, each expanded in sorted (lexicographic) order; the inputs keep the
  order in which they are given; files inside the output folder are never picked up by
  a folder or a glob;
* a mesh: one or several mesh files (concatenated, as ``ssffao render`` does), or a
  built-in scene ``scene:NAME`` (procedural: courtyard, terrain, boxes, canyon) or
  ``shared:NAME`` (a real scene of the shared folder), seen along a camera path.
  Mesh frames are rendered (:func:`ssffao.scenes.render.render_gbuffer`, inner
  ``size`` plus ``guard``) inside the frame's task and named ``<stem>_0000``,
  ``<stem>_0001``, ... (the first mesh file's stem, or the scene's name).

A camera path is a JSON list of cameras, each
``{"eye": [x, y, z], "target": [x, y, z], "up"?: [x, y, z], "vfov_deg"?: v}``
(``up`` defaults to ``[0, 1, 0]``, ``vfov_deg`` to the scene's or 60), or an orbit
``{"orbit": {"target": [..], "radius": r, "height": h, "frames": n, "vfov_deg"?: v,
"start_deg"?: a, "up"?: [..]}}``: frame ``i`` looks at ``target`` from
``target + (r cos t, h, r sin t)``, ``t = a + 360 i / n`` degrees. The same orbit can be
given as a dict (``orbit=``, the CLI's ``--orbit-*`` options). For ``scene:`` and
``shared:`` scenes the orbit's target, radius, height, start angle and field of view
default to the scene's own camera (so frame 0 is that camera), and without any camera
path the scene is baked once from its own camera.

Outputs
-------
For each frame, in the output folder: ``<name>.npy`` (float32 visibility ``1 - A`` of the
inner image; or ``<name>.exr``, one float32 channel ``Y``), ``<name>.png`` (8-bit preview)
and ``<name>.json`` (the sidecar: the frame's manifest row, written after the outputs).
Every file is written atomically (a temporary file in the same folder, flushed, then
:func:`os.replace`), so a crash never leaves a half-written output under a final name.

The manifest ``manifest.jsonl`` holds one JSON object per line, one per frame and run,
appended (one ``write``, then flush and ``fsync``) by the driver as each frame finishes;
a fresh run starts a new manifest, a resumed run appends to it. :data:`ROW_FIELDS`
documents every field.

Resume
------
With ``resume=True`` a frame is skipped (status ``"skipped"``) when

1. its record -- the sidecar ``<name>.json``, or, when that is missing or unreadable, the
   frame's last ``"ok"`` / ``"skipped"`` row in the manifest -- has the same
   ``settings_hash`` as this run (:func:`settings_hash`: the AO settings, method and
   implementation, whether the radius is per frame, and for mesh frames the mesh
   sources, camera, size and guard band), and
2. every output the record lists exists with the SHA-256 the record gives (so an output
   rewritten by a later, interrupted run with other settings is not mistaken for a
   finished one).

The sidecar makes resume independent of the manifest (which may be lost, or belong to
another run); the checksums make it independent of the order in which files were
written. Inputs themselves are not hashed: after changing input files, bake again
without ``resume``.

Execution
---------
Locally (the default) frames run one after another, each using all cores through
Numba. With ``client=`` (a :class:`distributed.Client`) or ``scheduler=`` (its address)
every frame is one Dask task (:func:`run_frame`, ``pure=False``): workers read the inputs
and write the outputs into the output folder themselves (shared storage: the same
absolute paths must work on every worker) and return the row; the driver writes the
manifest as tasks complete. Both run the same :func:`run_frame` on the same inputs, so
outputs are identical byte for byte (given a deterministic AO implementation). ``dask``
and ``distributed`` are optional: they are imported only for a client or scheduler.

Overlap of I/O and compute (measured; not kept)
-----------------------------------------------
A pipelined local loop -- one thread loading the next frame's input while the current
frame computes, another writing the previous frame's outputs and manifest row -- was
measured against the plain loop on the 2-core AMD EPYC development machine, with other
work sharing the CPUs (load average 5 to 7). Frames: 320 x 180 inner (+10% guard band)
G-buffer ``.npz`` files of a courtyard orbit, ``ssffao`` method, default settings with
radius 3, fast path. Per frame: loading 7 ms, writing the ``.npy``, ``.png`` and sidecar
27 ms (one fsync each), the manifest row 4 ms, the AO 3.7 s; I/O is about 1% of a
frame, so 12 frames could gain at most about 0.5 s. Two rounds of 12 frames, alternating:
sequential 13.8 and 17.5 frames/min, pipelined 13.9 and 21.3 frames/min, outputs
identical. The second round's gap (7.5 s) is fifteen times what overlap could save,
i.e. load from other processes, and the first round shows no gain: no measurable
benefit, so the loop stays sequential. Dask workers overlap one frame's I/O with
another's compute anyway.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import math
import os
import socket
import tempfile
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import __version__
from .api import IMPLS, compute_ao
from .settings import METHODS, Settings

__all__ = [
    "Frame",
    "MANIFEST_NAME",
    "FORMATS",
    "ROW_FIELDS",
    "discover_frames",
    "read_camera_path",
    "orbit_cameras",
    "settings_hash",
    "output_names",
    "run_frame",
    "bake",
    "read_manifest",
]

MANIFEST_NAME = "manifest.jsonl"
FORMATS = ("npy", "exr")
GBUFFER_SUFFIXES = (".npz",)
DEPTH_SUFFIXES = (".npy", ".pfm", ".exr", ".png")
DEFAULT_VFOV = 60.0
DEFAULT_UP = (0.0, 1.0, 0.0)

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
    "method": "AO method",
    "impl": "implementation asked for ('fast' or 'reference')",
    "impl_used": "only if it differs from impl (the fast path was unavailable)",
    "settings": "Settings.to_dict() as used (radius resolved)",
    "radius": "the falloff radius used",
    "radius_source": "'settings', 'gbuffer' (stored with the input or scene) or "
                     "'median' (a quarter of the median depth)",
    "shape": "[height, width] of the AO (the inner image)",
    "guard": "[gx, gy] guard band of the G-buffer",
    "outputs": "{'ao': file, 'preview': file} relative to the output folder",
    "sha256": "{'ao': hex, 'preview': hex} of the output files",
    "seconds": "AO computation time (compute_ao)",
    "load_seconds": "reading (or rendering) the input",
    "write_seconds": "writing the outputs",
    "total_seconds": "the whole frame, on the machine that ran it",
    "stats": "compute_ao's stats: what the fast path sampled and skipped",
    "finished_by": "skipped frames only: the run that wrote the outputs",
    "worker": "'<host>:<pid>' of the process that ran the frame",
    "run": "id of the bake invocation that wrote the row",
    "time": "UTC time the row was made (ISO 8601)",
    "version": "ssffao version",
}


# -- frames ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Frame:
    """One frame of a batch: its name and how to load its G-buffer.

    Small and picklable (paths and numbers only), so it travels to Dask workers; the
    worker loads (or renders) the G-buffer itself.

    Attributes
    ----------
    name : str
        Frame name; the stem of every output file.
    index : int
        Position in the batch.
    kind : {"gbuffer", "depth", "mesh"}
    source : str
        The input file (absolute path), or for mesh frames the mesh sources joined by
        ``"+"``.
    camera_json : str, optional
        Depth frames: the camera JSON (absolute path).
    mesh : tuple of str
        Mesh frames: mesh files (absolute paths), or one ``"scene:NAME"`` /
        ``"shared:NAME"``.
    eye, target, up : tuple of 3 floats, optional
        Mesh frames: the camera placement.
    vfov_deg : float, optional
        Mesh frames: vertical field of view of the inner image.
    size : (int, int), optional
        Mesh frames: inner image ``(width, height)``.
    guard : float or (int, int), optional
        Mesh frames: guard band, a fraction of the inner size or ``(gx, gy)`` pixels.
    """

    name: str
    index: int
    kind: str
    source: str
    camera_json: str | None = None
    mesh: tuple = ()
    eye: tuple | None = None
    target: tuple | None = None
    up: tuple = DEFAULT_UP
    vfov_deg: float | None = None
    size: tuple | None = None
    guard: object = None

    def load(self):
        """The frame's :class:`~ssffao.gbuffer.GBuffer` (read, converted or rendered)."""
        if self.kind == "gbuffer":
            from .gbuffer import load_gbuffer
            return load_gbuffer(self.source)
        if self.kind == "depth":
            from .io import gbuffer_from_depth_image
            return gbuffer_from_depth_image(self.source, self.camera_json)
        if self.kind == "mesh":
            from .scenes.render import render_gbuffer
            mesh, radius = _load_mesh_source(_mesh_cache_key(self.mesh))
            guard = tuple(self.guard) if isinstance(self.guard, (list, tuple)) else self.guard
            return render_gbuffer(mesh, self.eye, self.target, vfov_deg=self.vfov_deg,
                                  size=self.size, guard=guard, up=self.up, radius=radius)
        raise ValueError(f"frame {self.name}: unknown kind {self.kind!r}")

    def camera_record(self):
        """The ``camera`` field of the frame's manifest rows."""
        if self.kind == "depth":
            return self.camera_json
        if self.kind == "mesh":
            return {"eye": list(self.eye), "target": list(self.target), "up": list(self.up),
                    "vfov_deg": self.vfov_deg}
        return None

    def render_key(self) -> dict:
        """What, besides the AO settings, determines this frame's outputs (mesh frames:
        mesh sources, camera, size and guard band; nothing for file inputs)."""
        if self.kind != "mesh":
            return {}
        guard = list(self.guard) if isinstance(self.guard, (list, tuple)) else self.guard
        return {"mesh": [_mesh_label(m) for m in self.mesh], "eye": list(self.eye),
                "target": list(self.target), "up": list(self.up), "vfov_deg": self.vfov_deg,
                "size": list(self.size), "guard": guard}


def _mesh_label(source: str) -> str:
    """A mesh source as the hash sees it: scene names as is, files by their name (so a
    moved output folder, or a mesh folder mounted elsewhere, still resumes)."""
    return source if source.startswith(("scene:", "shared:")) else os.path.basename(source)


def _mesh_cache_key(sources) -> tuple:
    """``sources`` with each file's size and modification time, so the per-process mesh
    cache notices a changed file."""
    key = []
    for s in sources:
        if s.startswith(("scene:", "shared:")):
            key.append((s, None, None))
        else:
            try:
                st = os.stat(s)
                key.append((s, st.st_size, st.st_mtime_ns))
            except OSError:
                key.append((s, None, None))  # load_mesh names the missing file
    return tuple(key)


@lru_cache(maxsize=4)
def _load_mesh_source(key):
    """``(mesh, suggested AO radius or None)`` of mesh sources; cached per process, so a
    worker loads (or builds) a scene once for all its frames."""
    sources = [k[0] for k in key]
    if len(sources) == 1 and sources[0].startswith(("scene:", "shared:")):
        spec = _scene_spec(sources[0])
        return spec.mesh, spec.radius
    from .scenes.mesh import load_mesh
    return load_mesh(sources), None


@lru_cache(maxsize=4)
def _scene_spec(source: str):
    """The :class:`~ssffao.scenes.spec.SceneSpec` of ``scene:NAME`` / ``shared:NAME``
    (cached per process)."""
    kind, name = source.split(":", 1)
    if kind == "scene":
        from .scenes.procedural import procedural_scene
        return procedural_scene(name)
    from .scenes.mesh import shared_scene
    return shared_scene(name)


# -- camera paths ---------------------------------------------------------------------

def _vec3(value, what):
    try:
        a = [float(x) for x in value]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a list of 3 numbers, got {value!r}") from None
    if len(a) != 3 or not all(math.isfinite(x) for x in a):
        raise ValueError(f"{what} must be 3 finite numbers, got {value!r}")
    return tuple(a)


def _number(value, what, *, lo=None, hi=None, lo_open=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, got {value!r}")
    if integer:
        if v != int(v):
            raise ValueError(f"{what} must be an integer, got {value!r}")
        v = int(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{what} must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and not v < hi:
        raise ValueError(f"{what} must be below {hi}, got {value!r}")
    return v


def _vfov(value, what):
    return _number(value, what, lo=0.0, hi=180.0, lo_open=True)


_CAMERA_KEYS = ("eye", "target", "up", "vfov_deg")
_ORBIT_KEYS = ("target", "radius", "height", "frames", "vfov_deg", "start_deg", "up")


def _check_keys(obj: dict, known, what: str):
    """Unknown keys of a camera or orbit object are an error (``_``-prefixed ones are
    comments)."""
    unknown = sorted(k for k in obj if k not in known and not k.startswith("_"))
    if unknown:
        raise ValueError(f"{what}: unknown key(s) {', '.join(map(repr, unknown))} "
                         f"(known: {', '.join(known)})")


def orbit_cameras(orbit: dict, *, defaults: dict | None = None) -> list[dict]:
    """Cameras of an orbit around a target.

    Parameters
    ----------
    orbit : dict
        ``frames`` (n >= 1), ``target`` (3 numbers), ``radius`` (> 0), optional
        ``height`` (0), ``vfov_deg`` (60), ``start_deg`` (0) and ``up`` ([0, 1, 0]).
        Frame ``i`` looks at the target from ``target + (r cos t, h, r sin t)`` with
        ``t = start_deg + 360 i / n`` degrees.
    defaults : dict, optional
        Values for keys ``orbit`` leaves out (or sets to ``None``), e.g. from a scene's
        own camera.

    Returns
    -------
    list of dict
        ``{"eye", "target", "up", "vfov_deg"}`` per frame.
    """
    if not isinstance(orbit, dict):
        raise ValueError(f"orbit must be a JSON object, got {type(orbit).__name__}")
    _check_keys(orbit, _ORBIT_KEYS, "orbit")
    o = dict(defaults or {})
    o.update({k: v for k, v in orbit.items() if v is not None})
    for key in ("frames", "target", "radius"):
        if key not in o:
            raise ValueError(f"orbit: missing {key!r}")
    n = _number(o["frames"], "orbit 'frames'", lo=1, integer=True)
    target = _vec3(o["target"], "orbit 'target'")
    radius = _number(o["radius"], "orbit 'radius'", lo=0.0, lo_open=True)
    height = _number(o.get("height", 0.0), "orbit 'height'")
    vfov = _vfov(o.get("vfov_deg", DEFAULT_VFOV), "orbit 'vfov_deg'")
    start = _number(o.get("start_deg", 0.0), "orbit 'start_deg'")
    up = _vec3(o.get("up", DEFAULT_UP), "orbit 'up'")
    cams = []
    for i in range(n):
        t = math.radians(start + 360.0 * i / n)
        eye = (target[0] + radius * math.cos(t), target[1] + height,
               target[2] + radius * math.sin(t))
        cams.append({"eye": eye, "target": target, "up": up, "vfov_deg": vfov})
    return cams


def read_camera_path(path_or_obj, *, defaults: dict | None = None) -> list[dict]:
    """Cameras of a camera path: a JSON list of cameras or an ``{"orbit": {...}}``.

    Parameters
    ----------
    path_or_obj : str, os.PathLike, list or dict
        A JSON file, or its parsed content.
    defaults : dict, optional
        ``vfov_deg`` (and for an orbit: any orbit key) to use where the path gives none.

    Returns
    -------
    list of dict
        ``{"eye", "target", "up", "vfov_deg"}`` per frame.

    Raises
    ------
    ValueError
        A malformed path; the message names the file, the camera and the key.
    """
    where = "camera path"
    obj = path_or_obj
    if isinstance(path_or_obj, (str, os.PathLike)):
        where = f"camera path {os.fspath(path_or_obj)}"
        obj = _read_json(path_or_obj, "camera path")
    defaults = dict(defaults or {})
    try:
        if isinstance(obj, dict):
            if "orbit" not in obj:
                raise ValueError("a camera path is a list of cameras or {\"orbit\": {...}}")
            extra = sorted(k for k in obj if k != "orbit" and not k.startswith("_"))
            if extra:
                raise ValueError(f"unknown key(s) {', '.join(map(repr, extra))} beside 'orbit'")
            return orbit_cameras(obj["orbit"], defaults=defaults)
        if not isinstance(obj, list) or not obj:
            raise ValueError("a camera path is a non-empty list of cameras or "
                             "{\"orbit\": {...}}")
        cams = []
        for i, c in enumerate(obj):
            if not isinstance(c, dict):
                raise ValueError(f"camera {i} must be an object, got {type(c).__name__}")
            _check_keys(c, _CAMERA_KEYS, f"camera {i}")
            for key in ("eye", "target"):
                if key not in c:
                    raise ValueError(f"camera {i}: missing {key!r}")
            cam = {"eye": _vec3(c["eye"], f"camera {i} 'eye'"),
                   "target": _vec3(c["target"], f"camera {i} 'target'"),
                   "up": _vec3(c.get("up", defaults.get("up", DEFAULT_UP)), f"camera {i} 'up'"),
                   "vfov_deg": _vfov(c.get("vfov_deg", defaults.get("vfov_deg", DEFAULT_VFOV)),
                                     f"camera {i} 'vfov_deg'")}
            if cam["eye"] == cam["target"]:
                raise ValueError(f"camera {i}: eye and target must differ")
            cams.append(cam)
        return cams
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _read_json(path, what):
    spath = os.fspath(path)
    try:
        with open(spath, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} not found: {spath}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read {what} {spath}: {exc}") from None


def _is_camera_path(obj) -> bool:
    return isinstance(obj, list) or (isinstance(obj, dict) and "orbit" in obj)


def _scene_defaults(spec) -> dict:
    """Orbit and path defaults from a scene's own camera (so orbit frame 0 is it)."""
    eye, target = np.asarray(spec.eye, float), np.asarray(spec.target, float)
    dx, dz = eye[0] - target[0], eye[2] - target[2]
    return {"target": tuple(target), "radius": float(math.hypot(dx, dz)) or 1.0,
            "height": float(eye[1] - target[1]),
            "start_deg": float(math.degrees(math.atan2(dz, dx))),
            "vfov_deg": float(spec.vfov_deg), "up": tuple(spec.up)}


# -- discovery ------------------------------------------------------------------------

def _has_magic(s: str) -> bool:
    return any(ch in s for ch in "*?[")


def _inside(path: Path, folder: Path | None) -> bool:
    if folder is None:
        return False
    try:
        path.resolve().relative_to(folder)
        return True
    except ValueError:
        return False


def _image_kind(path: Path):
    ext = path.suffix.lower()
    if ext in GBUFFER_SUFFIXES:
        return "gbuffer"
    if ext in DEPTH_SUFFIXES:
        return "depth"
    from .scenes.mesh import MESH_SUFFIXES
    if ext in MESH_SUFFIXES + (".hgt",):
        return "mesh"
    return None


def discover_frames(inputs, *, camera=None, orbit: dict | None = None, size=(320, 180),
                    guard=0.1, out_dir=None, view_defaults: dict | None = None) -> list[Frame]:
    """The frames of a batch, in order (see the module docstring for the rules).

    Parameters
    ----------
    inputs : iterable of str or os.PathLike
        Files, folders, glob patterns, ``scene:NAME`` or ``shared:NAME``.
    camera : str, os.PathLike, list or dict, optional
        A camera JSON for depth images, or a camera path (list of cameras or
        ``{"orbit": ...}``, a file or its content) for a mesh.
    orbit : dict, optional
        An orbit for a mesh (keys of :func:`orbit_cameras`); not with a camera path.
    size : (int, int)
        Mesh frames: inner image ``(width, height)``.
    guard : float or (int, int)
        Mesh frames: guard band, a fraction of the inner size per side or pixels.
    out_dir : str or os.PathLike, optional
        The output folder: folders and globs never yield files inside it.
    view_defaults : dict, optional
        ``vfov_deg`` and ``up`` for the cameras of a path or orbit that give none
        (before the scene's own and the built-in 60 degrees and ``[0, 1, 0]``).

    Returns
    -------
    list of Frame

    Raises
    ------
    FileNotFoundError
        A named input, or a glob, matches nothing.
    ValueError
        No inputs, duplicate frame names, a depth image without camera JSON, a mesh
        without camera path, an invalid camera path, ...
    """
    out = Path(out_dir).resolve() if out_dir is not None else None
    camera_json, path_obj = None, None
    if camera is not None:
        obj = camera if isinstance(camera, (list, dict)) else _read_json(camera, "camera JSON")
        if _is_camera_path(obj):
            path_obj = camera
        elif isinstance(camera, (list, dict)):
            raise ValueError("camera= as an object must be a camera path (a list of cameras "
                             "or {\"orbit\": ...}); pass a camera JSON for depth images as a "
                             "file")
        else:
            from .io import read_camera_json
            read_camera_json(camera)  # validate once, before any frame runs
            camera_json = os.path.abspath(os.fspath(camera))
    if path_obj is not None and orbit is not None:
        raise ValueError("give either a camera path or orbit options, not both")

    images, meshes, scenes = [], [], []

    def add_file(p: Path, explicit: bool):
        kind = _image_kind(p)
        if kind is None:
            if explicit:
                raise ValueError(f"unsupported input {p} (G-buffers: .npz; depth images: "
                                 f"{', '.join(DEPTH_SUFFIXES)}; meshes; camera JSON files go "
                                 f"to camera=/--camera)")
            return
        if kind == "mesh":
            if explicit:
                meshes.append(os.path.abspath(p))
            return  # folders and globs hold frames, not mesh parts
        if not explicit and _inside(p, out):
            return
        images.append((kind, Path(os.path.abspath(p))))

    def add_folder(d: Path):
        for p in sorted(d.iterdir()):
            if p.name.startswith(".") or not p.is_file():
                continue
            add_file(p, explicit=False)

    for item in inputs:
        s = os.fspath(item)
        if s.startswith(("scene:", "shared:")) and not os.path.exists(s):
            scenes.append(s)
            continue
        p = Path(s)
        if p.is_dir():
            if out is not None and p.resolve() == out:
                raise ValueError(f"input folder {p} is the output folder")
            add_folder(p)
        elif p.exists():
            add_file(p, explicit=True)
        elif _has_magic(s):
            matches = sorted(glob.glob(s))
            if not matches:
                raise FileNotFoundError(f"no files match {s!r}")
            for m in matches:
                mp = Path(m)
                if mp.is_dir():
                    if not _inside(mp, out):
                        add_folder(mp)
                elif not mp.name.startswith("."):
                    add_file(mp, explicit=False)
        else:
            raise FileNotFoundError(f"input not found: {s}")

    frames: list[Frame] = []
    for kind, p in images:
        cam = None
        if kind == "depth":
            cam = camera_json
            if cam is None and (p.parent / "camera.json").is_file():
                cam = str(p.parent / "camera.json")
            if cam is None:
                raise ValueError(f"depth image {p} needs a camera JSON: pass camera= "
                                 "(--camera CAM.json) or put a camera.json beside it")
        frames.append(Frame(name=p.stem, index=len(frames), kind=kind, source=str(p),
                            camera_json=cam))

    if meshes and scenes or len(scenes) > 1:
        raise ValueError("give one mesh per batch: mesh files (they concatenate) or one "
                         "scene:NAME / shared:NAME")
    if meshes or scenes:
        frames.extend(_mesh_frames(tuple(meshes or scenes), path_obj, orbit, size, guard,
                                   view_defaults or {}, start=len(frames)))
    elif path_obj is not None or orbit is not None:
        raise ValueError("a camera path or orbit needs a mesh input (mesh files, scene:NAME "
                         "or shared:NAME)")

    if not frames:
        raise ValueError("no frames: the inputs hold no G-buffers, depth images or meshes")
    seen = {}
    for f in frames:
        if f.name in seen:
            raise ValueError(f"two inputs give the frame name {f.name!r}: {seen[f.name]} and "
                             f"{f.source} (frame names are file stems and must be unique)")
        seen[f.name] = f.source
    return frames


def _mesh_frames(sources, path_obj, orbit, size, guard, view_defaults, *, start):
    scene = sources[0] if sources[0].startswith(("scene:", "shared:")) else None
    defaults = _scene_defaults(_scene_spec(scene)) if scene else {}
    unknown = sorted(set(view_defaults) - {"vfov_deg", "up"})
    if unknown:
        raise ValueError(f"view_defaults: unknown key(s) {', '.join(unknown)} (known: "
                         "vfov_deg, up)")
    defaults.update(view_defaults)
    if path_obj is not None:
        cams = read_camera_path(path_obj, defaults=defaults)
    elif orbit is not None:
        cams = orbit_cameras(orbit, defaults=defaults)
    elif scene is not None:
        spec = _scene_spec(scene)
        cams = [{"eye": tuple(spec.eye), "target": tuple(spec.target),
                 "up": _vec3(defaults["up"], "up"),
                 "vfov_deg": _vfov(defaults["vfov_deg"], "vfov_deg")}]
    else:
        raise ValueError("a mesh needs a camera path (camera=, --camera PATH.json) or an "
                         "orbit (--orbit-frames ...)")
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height), got {size!r}") from None
    if width < 2 or height < 2:
        raise ValueError(f"size must be at least 2 x 2, got {size!r}")
    if isinstance(guard, (list, tuple)):
        guard = tuple(int(g) for g in guard)
        if len(guard) != 2 or min(guard) < 0:
            raise ValueError(f"guard must be a fraction or (gx, gy) >= 0, got {guard!r}")
    else:
        guard = _number(guard, "guard", lo=0.0)
        if guard > 1:
            raise ValueError(f"guard fraction must be at most 1, got {guard}")
    stem = scene.split(":", 1)[1] if scene else Path(sources[0]).stem
    digits = max(4, len(str(len(cams) - 1)))
    return [Frame(name=f"{stem}_{i:0{digits}d}", index=start + i, kind="mesh",
                  source="+".join(sources), mesh=tuple(sources), eye=c["eye"],
                  target=c["target"], up=c["up"], vfov_deg=c["vfov_deg"],
                  size=(width, height), guard=guard)
            for i, c in enumerate(cams)]


# -- one frame ------------------------------------------------------------------------

def settings_hash(frame: Frame, settings: Settings, method: str = "ssffao",
                  impl: str = "fast", *, auto_radius: bool = False) -> str:
    """Hash of everything a frame's outputs depend on besides its input file.

    ``settings.digest(method, impl)`` (with the radius left out when ``auto_radius``:
    then it is a function of the input), ``auto_radius`` itself, and
    :meth:`Frame.render_key` (mesh frames: mesh, camera, size, guard band).
    """
    base = settings.replace(radius=1.0) if auto_radius else settings
    d = {"ao": base.digest(method, impl), "auto_radius": bool(auto_radius),
         "render": frame.render_key()}
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _frame_radius(gbuffer):
    """The radius ``ssffao ao`` would pick without ``--radius``: the G-buffer's, else a
    quarter of the median finite depth (1 for an all-sky frame)."""
    if gbuffer.radius is not None:
        return float(gbuffer.radius), "gbuffer"
    d = gbuffer.depth[np.isfinite(gbuffer.depth)]
    if d.size == 0:
        return 1.0, "median"
    return float(0.25 * np.median(d)), "median"


@contextlib.contextmanager
def _numba_threads(n):
    """Run the block with ``n`` Numba threads (for this thread only; None: unchanged)."""
    if n is None:
        yield
        return
    import numba
    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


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


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, fsync it, rename it over."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)


def output_names(name: str, fmt: str = "npy") -> dict:
    """The output files of frame ``name``: ``{"ao", "preview", "sidecar"}``."""
    return {"ao": f"{name}.{fmt}", "preview": f"{name}.png", "sidecar": f"{name}.json"}


def _write_outputs(out_dir: Path, name: str, fmt: str, visibility, row: dict) -> None:
    """Write the float AO and the preview; fill ``row``'s ``outputs`` and ``sha256``."""
    from .io import save_ao, write_ao_png
    names = output_names(name, fmt)
    save_ao(out_dir / names["ao"], visibility)
    write_ao_png(out_dir / names["preview"], visibility)
    row["outputs"] = {"ao": names["ao"], "preview": names["preview"]}
    row["sha256"] = {k: _sha256(out_dir / v) for k, v in row["outputs"].items()}


def run_frame(frame: Frame, settings: Settings | None = None, method: str = "ssffao",
              impl: str = "fast", out_dir=".", *, fmt: str = "npy", auto_radius: bool = False,
              threads: int | None = None, run: str | None = None) -> dict:
    """Load one frame, compute its AO and write its outputs; never raises for a bad frame.

    This is the unit of work of :func:`bake`, locally and as a Dask task.

    Parameters
    ----------
    frame : Frame
    settings : Settings, optional
        AO settings (default ``Settings()``).
    method : {"ssffao", "mipmap", "sparse", "dense"}
    impl : {"fast", "reference"}
    out_dir : str or os.PathLike
        Existing output folder (shared storage for Dask workers).
    fmt : {"npy", "exr"}
        Format of the float AO file.
    auto_radius : bool
        Ignore ``settings.radius`` and use the frame's own: the one stored with its
        G-buffer (or scene), else a quarter of its median depth (as ``ssffao ao``).
    threads : int, optional
        Numba threads for this frame (default: Numba's setting, all cores).
    run : str, optional
        Id of the batch, recorded in the row.

    Returns
    -------
    dict
        The manifest row (:data:`ROW_FIELDS`): ``status`` ``"ok"``, or ``"failed"`` with
        ``error`` (``"<ExceptionType>: <message>"``) for an unreadable or invalid input,
        a camera mismatch, a failed write, ... (any :class:`Exception`;
        ``KeyboardInterrupt`` still interrupts).
    """
    t0 = time.perf_counter()
    settings = settings or Settings()
    key = None
    try:
        if fmt not in FORMATS:
            raise ValueError(f"unknown output format {fmt!r}; choose one of "
                             f"{', '.join(FORMATS)}")
        key = settings_hash(frame, settings, method, impl, auto_radius=auto_radius)
        out = Path(out_dir)
        row = _base_row(frame, key, method, impl)
        g = frame.load()
        t_load = time.perf_counter()
        if auto_radius:
            radius, source = _frame_radius(g)
            s = settings.replace(radius=radius)
        else:
            s, source = settings, "settings"
        with _numba_threads(threads):
            res = compute_ao(g, method=method, settings=s, impl=impl)
        t_ao = time.perf_counter()
        _write_outputs(out, frame.name, fmt, res.visibility, row)
        t_end = time.perf_counter()
        row["status"] = "ok"
        if res.impl != impl:
            row["impl_used"] = res.impl
        row.update(settings=_json_value(s.to_dict()), radius=s.radius, radius_source=source,
                   shape=list(res.visibility.shape), guard=[g.gx, g.gy],
                   seconds=res.seconds, load_seconds=t_load - t0,
                   write_seconds=t_end - t_ao, total_seconds=t_end - t0,
                   stats=_json_value(res.stats), worker=_worker_id(), run=run, time=_now(),
                   version=__version__)
        _atomic_write_text(out / output_names(frame.name, fmt)["sidecar"],
                           json.dumps(row, indent=1) + "\n")
        return row
    except Exception as exc:  # a bad frame is a row, never an exception
        return _failed_row(frame, key, method, impl, run, exc, t0)


# -- manifest and resume --------------------------------------------------------------

def read_manifest(path) -> list[dict]:
    """The rows of a manifest (JSON lines); unreadable lines (a torn last line after a
    crash) are left out. A missing file gives ``[]``."""
    rows = []
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                with contextlib.suppress(json.JSONDecodeError):
                    obj = json.loads(line)
                    if isinstance(obj, dict):
                        rows.append(obj)
    except FileNotFoundError:
        pass
    return rows


class _Manifest:
    """Appends rows to ``manifest.jsonl``: one ``write`` per row, then ``fsync``."""

    def __init__(self, path: Path, *, append: bool):
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | (0 if append else os.O_TRUNC)
        self.fd = os.open(path, flags, 0o666)

    def write(self, row: dict) -> None:
        data = (json.dumps(row) + "\n").encode("utf-8")
        while data:
            n = os.write(self.fd, data)
            data = data[n:]
        os.fsync(self.fd)

    def close(self):
        os.close(self.fd)


def _finished_record(frame, key, fmt, out_dir: Path, manifest_rows):
    """The record proving ``frame`` is done with hash ``key``, or None (resume rule)."""
    names = output_names(frame.name, fmt)
    record = None
    with contextlib.suppress(OSError, ValueError):
        with open(out_dir / names["sidecar"], encoding="utf-8") as f:
            record = json.load(f)
        if not isinstance(record, dict):
            record = None
    if record is None:
        for row in reversed(manifest_rows):
            if row.get("frame") == frame.name and row.get("status") in ("ok", "skipped"):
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
            if not p.is_file() or _sha256(p) != sums.get(k):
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


# -- the batch ------------------------------------------------------------------------

def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ImportError("baking on Dask needs the optional packages dask and distributed "
                          "(pip install 'ssffao[dask]'); without a client or scheduler, bake "
                          "runs locally") from None
    return distributed


def _progress_bar(total, initial, enabled):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc="bake", unit="frame", disable=not enabled,
                dynamic_ncols=True)


def bake(inputs, out_dir, *, settings: Settings | None = None, method: str = "ssffao",
         impl: str = "fast", resume: bool = False, client=None, scheduler: str | None = None,
         progress: bool = True, camera=None, orbit: dict | None = None, size=(320, 180),
         guard=0.1, view_defaults: dict | None = None, fmt: str = "npy",
         auto_radius: bool = False, threads: int | None = None) -> list[dict]:
    """Bake AO for every frame of ``inputs`` into ``out_dir``.

    Parameters
    ----------
    inputs : iterable of str, os.PathLike or Frame
        Inputs for :func:`discover_frames`, or frames it made.
    out_dir : str or os.PathLike
        Output folder (created). For Dask: on storage every worker sees at the same path.
    settings : Settings, optional
        AO settings (default ``Settings()``).
    method : {"ssffao", "mipmap", "sparse", "dense"}
    impl : {"fast", "reference"}
    resume : bool
        Skip frames already finished with the same settings (module docstring) and append
        to the manifest; otherwise every frame runs and the manifest starts afresh.
    client : distributed.Client, optional
        Run one Dask task per frame on this client's cluster.
    scheduler : str, optional
        Instead of ``client``: a scheduler address (``tcp://host:8786``) to connect to
        for this call.
    progress : bool
        Show a progress bar (frames done, rate, ETA) on stderr.
    camera, orbit, size, guard, view_defaults
        See :func:`discover_frames`.
    fmt : {"npy", "exr"}
        Format of the float AO files.
    auto_radius : bool
        Each frame uses its own radius (see :func:`run_frame`) instead of
        ``settings.radius``.
    threads : int, optional
        Numba threads per frame (default: Numba's, all cores of the machine running it;
        give 1 for Dask workers that run one single-threaded frame per core).

    Returns
    -------
    list of dict
        One row per frame (``"ok"``, ``"skipped"`` or ``"failed"``), in frame order.

    Raises
    ------
    ValueError, FileNotFoundError
        Invalid method, implementation, format or inputs (before any frame runs).
    ImportError
        ``client``/``scheduler`` without ``distributed`` installed.
    KeyboardInterrupt
        Passed on; the manifest holds every frame finished before it.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if impl not in IMPLS:
        raise ValueError(f"unknown impl {impl!r}; choose one of {', '.join(IMPLS)}")
    if fmt not in FORMATS:
        raise ValueError(f"unknown output format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if client is not None and scheduler is not None:
        raise ValueError("give either client or scheduler, not both")
    settings = settings or Settings()
    if not isinstance(settings, Settings):
        raise TypeError(f"settings must be a Settings, got {type(settings).__name__}")
    inputs = list(inputs)
    out = Path(out_dir).absolute()
    if inputs and all(isinstance(f, Frame) for f in inputs):
        frames = inputs
    else:
        frames = discover_frames(inputs, camera=camera, orbit=orbit, size=size, guard=guard,
                                 out_dir=out, view_defaults=view_defaults)
    distributed = _import_distributed() if (client is not None or scheduler) else None
    out.mkdir(parents=True, exist_ok=True)
    run = uuid.uuid4().hex[:12]
    manifest_path = out / MANIFEST_NAME
    old_rows = read_manifest(manifest_path) if resume else []
    keys = {f.index: settings_hash(f, settings, method, impl, auto_radius=auto_radius)
            for f in frames}

    rows: dict[int, dict] = {}
    pending = []
    manifest = _Manifest(manifest_path, append=resume)
    try:
        for f in frames:
            record = _finished_record(f, keys[f.index], fmt, out, old_rows) if resume else None
            if record is None:
                pending.append(f)
            else:
                rows[f.index] = _skipped_row(f, record, run)
                manifest.write(rows[f.index])
        task = dict(settings=settings, method=method, impl=impl, out_dir=str(out), fmt=fmt,
                    auto_radius=auto_radius, threads=threads, run=run)
        with _progress_bar(len(frames), len(rows), progress) as bar:
            failed = 0

            def finish(row):
                nonlocal failed
                rows[row["index"]] = row
                manifest.write(row)
                failed += row["status"] == "failed"
                bar.update(1)
                if failed:
                    bar.set_postfix(failed=failed, refresh=False)

            if distributed is None:
                for f in pending:
                    finish(run_frame(f, **task))
            elif pending:
                own = client is None
                if own:
                    client = distributed.Client(scheduler)
                try:
                    _run_on_dask(distributed, client, pending, task, keys, finish)
                finally:
                    if own:
                        client.close()
    finally:
        manifest.close()
    return [rows[f.index] for f in frames if f.index in rows]


def _run_on_dask(distributed, client, frames, task, keys, finish):
    """One task per frame; manifest rows as they complete."""
    futures = client.map(run_frame, frames, pure=False, **task)
    by_key = {fut.key: f for fut, f in zip(futures, frames)}
    try:
        for fut in distributed.as_completed(futures):
            frame = by_key[fut.key]
            try:
                row = fut.result()
            except Exception as exc:  # the worker died, the task was cancelled, ...
                row = _failed_row(frame, keys[frame.index], task["method"], task["impl"],
                                  task["run"], exc)
            finish(row)
            fut.release()
    except BaseException:
        client.cancel(futures)
        raise

