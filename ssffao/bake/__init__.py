"""Batch AO baking: many frames in, AO files and a manifest out; resumable, local or Dask.

The package, in the order a batch flows through it:

``frames``
    :class:`Frame` and :func:`discover_frames`: inputs (G-buffers, depth images with a
    camera JSON, folders, globs, meshes and scenes) become frames.
``paths``
    :func:`read_camera_path` and :func:`orbit_cameras`: the cameras of mesh frames.
``outputs``
    :func:`output_names` and the writing of a frame's files.
``methods``
    What computes a frame's AO (a screen-space method, or ``"object-space"``: the mesh
    traced itself) and the radius it uses.
``manifest``
    :data:`ROW_FIELDS`, :func:`read_manifest`, :func:`settings_hash` and the resume rule.
``lock``
    One bake per output folder (:class:`FolderInUseError`).
``runner``
    :func:`run_frame` (one frame, the unit of work locally and on Dask) and
    :func:`bake` (the batch).

Inputs
------
:func:`discover_frames` turns the command line's inputs into frames, in a deterministic
order with one name per frame (the file stem):

* G-buffer ``.npz`` files (:func:`ssffao.gbuffer.load_gbuffer`);
* depth images (``.npy``, ``.pfm``, ``.exr``, ``.png``, ``.tif``) with a camera JSON
  (:func:`ssffao.io.read_camera_json`): the one given as ``camera=``, else a
  ``camera.json`` in the image's folder; converted by
  :func:`ssffao.io.gbuffer_from_depth_image`;
* folders (their G-buffers and depth images, not recursive, hidden files skipped) and
  glob patterns, each expanded in sorted (lexicographic) order; the inputs keep the
  order in which they are given; files inside the output folder are never picked up by
  a folder or a glob, and neither, with a warning, is a depth-image file they find that
  cannot be a frame: one with the stem of a G-buffer beside it (``f.npy`` beside
  ``f.npz``, an AO written next to its input) or, where the batch has other frames, one
  without a camera JSON (an ``ao.npy`` in a folder of G-buffers);
* a mesh: one or several mesh files (concatenated, as ``ssffao render`` does), or a
  built-in scene ``scene:NAME`` (procedural: courtyard, terrain, boxes, canyon, colonnade) or
  ``shared:NAME`` (a real scene of the shared folder), seen along a camera path
  (:mod:`ssffao.bake.paths`). Mesh frames are rendered
  (:func:`ssffao.scenes.render.render_gbuffer`, inner ``size`` plus ``guard``) inside
  the frame's task and named ``<stem>_0000``, ``<stem>_0001``, ... (the first mesh
  file's stem, or the scene's name). For ``scene:`` and ``shared:`` scenes the orbit's
  start angle and field of view default to the scene's own camera, and so does its
  placement (target, radius, height) when the orbit gives none of it: the circle
  through the scene's camera, shrunk about that camera until the path stays in free
  space and every view looks at the scene (:func:`ssffao.bake.paths._free_orbit`).
  Frame 0 is the scene's camera; without any camera path the scene is baked once from
  it.

Outputs
-------
For each frame, in the output folder: ``<name>.npy`` (float32 visibility ``1 - A`` of the
inner image; or ``<name>.exr``, one float32 channel ``Y``), ``<name>.png`` (8-bit preview)
and ``<name>.json`` (the sidecar: the frame's manifest row, written after the outputs).
Every file is written atomically (a temporary file in the same folder, flushed, then
:func:`os.replace`), so a crash never leaves a half-written output under a final name;
the checksums in the row are of the bytes this frame wrote. A finished frame owns
exactly the files its sidecar lists (the AO file of the other format goes); a failed
one owns none (its older record and outputs go, so nothing in the folder claims a
result this run did not confirm). A bake locks its output folder, removes the
temporaries that killed writers left there, and refuses inputs that an output name
would replace.

The manifest ``manifest.jsonl`` holds one JSON object per line, one per frame and run,
appended (one ``write``, then flush and ``fsync``) by the driver as each frame finishes;
a fresh run starts a new manifest, a resumed run appends to it (after ending a torn last
line). :data:`ROW_FIELDS` documents every field.

Resume
------
With ``resume=True`` a frame is skipped (status ``"skipped"``) when

1. the frame's last row in the manifest, if any, is not a failure;
2. its record -- the sidecar ``<name>.json``, or, when that is missing or unreadable, the
   frame's last ``"ok"`` / ``"skipped"`` row in the manifest -- has the same
   ``settings_hash`` as this run (:func:`settings_hash`: the AO settings, method and
   implementation or the tracer's rays and seed, the falloff as it acts, whether the
   radius is per frame, and for mesh frames the mesh sources, camera, size and guard
   band), and
3. every output the record lists exists with the SHA-256 the record gives (so an output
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
The object-space tracer runs in one process inside a Dask worker (which may not start
processes of its own) and in ``threads`` processes locally; its result is the same.
The local loop does not overlap I/O with compute: docs/baking.md says why.
"""

from .frames import Frame, discover_frames
from .lock import FolderInUseError
from .manifest import MANIFEST_NAME, ROW_FIELDS, read_manifest, settings_hash
from .methods import BAKE_METHODS
from .outputs import FORMATS, output_names
from .paths import orbit_cameras, read_camera_path
from .runner import bake, run_frame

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
    "BAKE_METHODS",
    "FolderInUseError",
]
