"""The frames of a batch: what each one is, and how the inputs become frames."""

from __future__ import annotations

import glob
import os
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .. import validation as V
from ..io._common import TIFF_EXTENSIONS
from ..io.jsonfile import read_json
from .paths import (DEFAULT_UP, ORBIT_PLACEMENT, _free_orbit, _is_camera_path, _orbit_of,
                    _scene_defaults, _vec3, _vfov, orbit_cameras, read_camera_path)

__all__ = ["Frame", "discover_frames", "GBUFFER_SUFFIXES", "DEPTH_SUFFIXES"]

GBUFFER_SUFFIXES = (".npz",)
DEPTH_SUFFIXES = (".npy", ".pfm", ".exr", ".png") + TIFF_EXTENSIONS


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
    depth_channel : str, optional
        Depth frames: the EXR channel (or ``.npz`` member) of the depth (default: found by
        name, :func:`ssffao.io.read_depth`).
    background : float, optional
        Depth frames: the depth at or beyond which a pixel is sky (default
        :data:`ssffao.io.BLENDER_BACKGROUND`).
    normals : str, optional
        Depth frames: the normal pass (absolute path; it may be the depth image itself,
        a multilayer EXR, with ``normals_channel``).
    normals_channel : str, optional
        Depth frames: the EXR layer of the normals.
    normals_space : {"view", "world"}
        Depth frames: the normal pass's space (world: rotated by the camera JSON's
        ``camera_to_world``).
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
    depth_channel: str | None = None
    background: float | None = None
    normals: str | None = None
    normals_channel: str | None = None
    normals_space: str = "view"

    def load(self):
        """The frame's :class:`~ssffao.gbuffer.GBuffer` (read, converted or rendered)."""
        if self.kind == "gbuffer":
            from ..gbuffer import load_gbuffer
            return load_gbuffer(self.source)
        if self.kind == "depth":
            from ..io import BLENDER_BACKGROUND, gbuffer_from_depth_image
            return gbuffer_from_depth_image(
                self.source, self.camera_json, channel=self.depth_channel,
                background=BLENDER_BACKGROUND if self.background is None else self.background,
                normals=self.normals, normals_channel=self.normals_channel,
                normals_space=self.normals_space)
        if self.kind == "mesh":
            from ..scenes.render import render_gbuffer
            mesh, radius = self.mesh_source()
            guard = tuple(self.guard) if isinstance(self.guard, (list, tuple)) else self.guard
            return render_gbuffer(mesh, self.eye, self.target, vfov_deg=self.vfov_deg,
                                  size=self.size, guard=guard, up=self.up, radius=radius)
        raise ValueError(f"frame {self.name}: unknown kind {self.kind!r}")

    def mesh_source(self):
        """Mesh frames: ``(world-space mesh, the scene's AO radius or None)``, loaded once
        per process."""
        if self.kind != "mesh":
            raise ValueError(f"frame {self.name} is a {self.kind} frame, not a mesh frame")
        return _load_mesh_source(_mesh_cache_key(self.mesh))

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
        mesh sources, camera, size and guard band; depth frames: how the image is read,
        when not the defaults; nothing for G-buffers)."""
        if self.kind == "depth":
            how = {"channel": self.depth_channel, "background": self.background,
                   "normals": (os.path.basename(self.normals) if self.normals else None),
                   "normals_channel": self.normals_channel,
                   "normals_space": self.normals_space if self.normals else None}
            # the defaults keep the key a depth frame always had (an earlier bake resumes)
            return {k: v for k, v in how.items() if v is not None}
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
    from ..scenes.mesh import load_mesh
    return load_mesh(sources), None


@lru_cache(maxsize=4)
def _scene_spec(source: str):
    """The :class:`~ssffao.scenes.spec.SceneSpec` of ``scene:NAME`` / ``shared:NAME``
    (cached per process)."""
    kind, name = source.split(":", 1)
    if kind == "scene":
        from ..scenes.procedural import procedural_scene
        return procedural_scene(name)
    from ..scenes.mesh import shared_scene
    return shared_scene(name)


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
    from ..scenes.mesh import MESH_SUFFIXES
    if ext in MESH_SUFFIXES + (".hgt",):
        return "mesh"
    return None


def discover_frames(inputs, *, camera=None, orbit: dict | None = None, size=(320, 180),
                    guard=0.1, out_dir=None, view_defaults: dict | None = None,
                    depth_options: dict | None = None) -> list[Frame]:
    """The frames of a batch, in order (see the module docstring for the rules).

    Parameters
    ----------
    inputs : iterable of str or os.PathLike
        Files, folders, glob patterns, ``scene:NAME`` or ``shared:NAME``.
    camera : str, os.PathLike, list or dict, optional
        A camera JSON for depth images, or a camera path (list of cameras, one camera
        ``{"eye", "target", ...}`` or ``{"orbit": ...}``, a file or its content) for a
        mesh.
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
    depth_options : dict, optional
        How depth images are read: ``channel``, ``background``, ``normals``,
        ``normals_channel``, ``normals_space`` (the :class:`Frame` fields). ``normals``
        is a path template: ``{stem}`` stands for each depth image's file name without
        its extension, and a relative path is relative to the image's folder
        (``"{stem}.exr"`` with ``normals_channel`` reads a multilayer EXR's own normal
        pass); without ``{stem}`` it names one file, for a batch of one depth image.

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
        obj = camera if isinstance(camera, (list, dict)) else read_json(camera, "camera JSON")
        if _is_camera_path(obj):
            path_obj = camera
        elif isinstance(camera, (list, dict)):
            raise ValueError("camera= as an object must be a camera path (a list of "
                             "cameras, one {\"eye\", \"target\"} camera or {\"orbit\": "
                             "...}); pass a camera JSON for depth images as a file")
        else:
            from ..io import read_camera_json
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
        images.append((kind, Path(os.path.abspath(p)), explicit))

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

    images = _drop_strays(images, camera_json, bool(meshes or scenes))
    depth = _depth_options(depth_options)
    n_depth = sum(kind == "depth" for kind, _, _ in images)
    template = depth.pop("normals", None)
    if template is not None and "{stem}" not in template and n_depth > 1:
        raise ValueError(f"normals {template!r} names one file for {n_depth} depth images: "
                         "use {stem} for each image's name (e.g. '{stem}.normals.exr')")
    if depth and not n_depth or template is not None and not n_depth:
        given = sorted({"depth_channel": "channel"}.get(k, k) for k in depth) + (
            ["normals"] if template is not None else [])
        raise ValueError(f"{', '.join(given)} apply to depth images, and the inputs hold "
                         "none")
    frames: list[Frame] = []
    for kind, p, _ in images:
        cam = None
        if kind == "depth":
            cam = _camera_for(p, camera_json)
            if cam is None:
                raise ValueError(f"depth image {p} needs a camera JSON: pass camera= "
                                 "(--camera CAM.json) or put a camera.json beside it")
        extra = {}
        if kind == "depth":
            extra = dict(depth)
            if template is not None:
                extra["normals"] = os.path.abspath(
                    p.parent / template.replace("{stem}", p.stem))
        frames.append(Frame(name=p.stem, index=len(frames), kind=kind, source=str(p),
                            camera_json=cam, **extra))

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


def _camera_for(p: Path, camera_json):
    if camera_json is not None:
        return camera_json
    return str(p.parent / "camera.json") if (p.parent / "camera.json").is_file() else None


def _drop_strays(images, camera_json, other_frames: bool):
    """``images`` without the depth-image candidates that a folder or a glob found but
    that are not frames, each with a warning (``bake`` prints it as a note): a file whose
    stem is a G-buffer's of the same folder (``f.npy`` beside ``f.npz``: an AO written
    beside its input), and, where the batch has other frames, one without a camera JSON
    (an ``ao.npy`` in a folder of G-buffers). A file named explicitly is always kept, so
    it gets its error."""
    gbuffers = {(p.parent, p.stem) for kind, p, _ in images if kind == "gbuffer"}
    kept, camera_less = [], []
    for kind, p, explicit in images:
        found = kind == "depth" and not explicit
        if found and (p.parent, p.stem) in gbuffers:
            warnings.warn(f"skipped {p}: it has the name of the G-buffer {p.stem}.npz beside "
                          "it (an output, not a depth image); name it to bake it",
                          stacklevel=3)
        elif found and _camera_for(p, camera_json) is None:
            camera_less.append((kind, p, explicit))
        else:
            kept.append((kind, p, explicit))
    if not (kept or other_frames):
        return camera_less           # nothing else to bake: these frames get their error
    for _, p, _ in camera_less:
        warnings.warn(f"skipped {p}: a {p.suffix} without a camera JSON beside G-buffers or "
                      "other frames is not taken for a depth image (pass --camera "
                      "CAM.json, or put a camera.json beside it)", stacklevel=3)
    return kept


def _depth_options(options) -> dict:
    """The given depth-image options, checked (None: the default)."""
    options = {k: v for k, v in (options or {}).items() if v is not None}
    unknown = sorted(set(options) - {"channel", "background", "normals", "normals_channel",
                                     "normals_space"})
    if unknown:
        raise ValueError(f"depth_options: unknown key(s) {', '.join(unknown)} (known: "
                         "channel, background, normals, normals_channel, normals_space)")
    out = {}
    for key in ("channel", "normals_channel"):
        if key in options:
            if not isinstance(options[key], str) or not options[key]:
                raise ValueError(f"depth_options {key} must be a non-empty string, got "
                                 f"{options[key]!r}")
            out["depth_channel" if key == "channel" else key] = options[key]
    if "background" in options:
        out["background"] = V.real(options["background"], "background", lo=0.0,
                                   lo_open=True, finite=False)
    if "normals" in options:
        out["normals"] = os.fspath(options["normals"])
    space = options.get("normals_space", "view")
    if space not in ("view", "world"):
        raise ValueError(f"normals_space must be 'view' or 'world', got {space!r}")
    if "normals_space" in options:
        if "normals" not in out:
            raise ValueError("normals_space applies to a normal pass: give normals too")
        out["normals_space"] = space
    if "normals_channel" in out and "normals" not in out:
        raise ValueError("normals_channel applies to a normal pass: give normals too "
                         "(the depth image itself: '{stem}' plus its extension)")
    return out


def _mesh_frames(sources, path_obj, orbit, size, guard, view_defaults, *, start):
    scene = sources[0] if sources[0].startswith(("scene:", "shared:")) else None
    defaults = {}
    if scene:
        spec = _scene_spec(scene)
        defaults = _scene_defaults(spec)
        given = orbit if orbit is not None else _orbit_of(path_obj)
        if isinstance(given, dict) and all(given.get(k) is None for k in ORBIT_PLACEMENT):
            defaults = _free_orbit(spec.mesh, spec.eye, defaults)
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
    if isinstance(size, (str, bytes)) or not hasattr(size, "__len__") or len(size) != 2:
        raise ValueError(f"size must be (width, height), got {size!r}")
    width, height = (V.integer(v, f"size {n}", lo=2) for v, n in zip(size, ("width", "height")))
    if isinstance(guard, (list, tuple)):
        if len(guard) != 2:
            raise ValueError(f"guard must be a fraction or (gx, gy) >= 0, got {guard!r}")
        guard = tuple(V.integer(g, f"guard {n}", lo=0) for g, n in zip(guard, ("gx", "gy")))
    else:
        guard = V.real(guard, "guard fraction", lo=0.0, hi=1.0)
    stem = scene.split(":", 1)[1] if scene else Path(sources[0]).stem
    digits = max(4, len(str(len(cams) - 1)))
    return [Frame(name=f"{stem}_{i:0{digits}d}", index=start + i, kind="mesh",
                  source="+".join(sources), mesh=tuple(sources), eye=c["eye"],
                  target=c["target"], up=c["up"], vfov_deg=c["vfov_deg"],
                  size=(width, height), guard=guard)
            for i, c in enumerate(cams)]


