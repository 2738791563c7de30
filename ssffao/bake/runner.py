"""Running a batch: one frame (:func:`run_frame`), all of them locally or on Dask
(:func:`bake`)."""

from __future__ import annotations

import contextlib
import json
import time
import uuid
from pathlib import Path

from .. import __version__
from ..settings import Settings
from .frames import Frame, discover_frames
from .lock import folder_lock
from .manifest import (MANIFEST_NAME, _Manifest, _base_row, _failed_row, _finished_record,
                       _json_value, _now, _skipped_row, _worker_id, read_manifest,
                       settings_hash)
from .methods import (DEFAULT_RAYS, OBJECT_SPACE, _check_method, _compute, _frame_radius,
                      _used, _with_radius)
from .outputs import (FORMATS, _clashes, _clean_temporaries, _input_index, _inputs,
                      _invalidate, _remove_other_formats, _write_outputs, _write_sidecar)

__all__ = ["run_frame", "bake"]


def _check_frame(frame: Frame, method: str, out: Path, inputs=None) -> None:
    """Refuse a frame the method cannot bake, or whose outputs would replace an input (of
    ``inputs``, by default its own)."""
    if method == OBJECT_SPACE and frame.kind != "mesh":
        raise ValueError(f"method {OBJECT_SPACE!r} traces the mesh itself and needs mesh "
                         f"inputs (mesh files, scene:NAME or shared:NAME); {frame.source} is "
                         f"a {frame.kind} input")
    clash = _clashes(frame, out, inputs)
    if clash:
        raise ValueError(f"the outputs of frame {frame.name!r} in {out} would replace the "
                         f"input {clash[0]}; bake into another folder")


def run_frame(frame: Frame, settings: Settings | None = None, method: str = "ssffao",
              impl: str = "fast", out_dir=".", *, fmt: str = "npy", auto_radius: bool = False,
              threads: int | None = None, run: str | None = None, rays: int = DEFAULT_RAYS,
              seed: int = 0, bent_normals: bool = False) -> dict:
    """Load one frame, compute its AO and write its outputs; never raises for a bad frame.

    This is the unit of work of :func:`bake`, locally and as a Dask task.

    Parameters
    ----------
    frame : Frame
    settings : Settings, optional
        AO settings (default ``Settings()``); ``"object-space"`` uses their falloff and
        radius only.
    method : {"ssffao", "mipmap", "sparse", "dense", "object-space"}
        ``"object-space"`` (mesh frames only) traces the mesh itself
        (:mod:`ssffao.bake.methods`).
    impl : {"fast", "reference"}
        Implementation of the screen-space methods.
    out_dir : str or os.PathLike
        Existing output folder (shared storage for Dask workers).
    fmt : {"npy", "exr"}
        Format of the float AO file.
    auto_radius : bool
        Ignore the settings' radius and use the frame's own: the one stored with its
        G-buffer (or scene), else a quarter of its median depth (as ``ssffao ao``). A
        :class:`~ssffao.falloff.Falloff` object is scaled to it.
    threads : int, optional
        Numba threads for this frame (default: Numba's setting, all cores; capped at
        what the process allows); for ``"object-space"``, tracing processes (default:
        the CPU count; 1 inside a Dask worker).
    run : str, optional
        Id of the batch, recorded in the row.
    rays, seed : int
        ``"object-space"``: rays per pixel and the seed of their directions.
    bent_normals : bool
        Also write the bent normals (``<name>.bent.<fmt>``; the object-space tracer's
        estimate for ``"object-space"``).

    Returns
    -------
    dict
        The manifest row (:data:`ROW_FIELDS`): ``status`` ``"ok"``, or ``"failed"`` with
        ``error`` (``"<ExceptionType>: <message>"``) for an unreadable or invalid input,
        a camera mismatch, a failed write, ... (any :class:`Exception`;
        ``KeyboardInterrupt`` still interrupts). A failed frame leaves no record and no
        outputs in ``out_dir`` (:mod:`ssffao.bake.outputs`).
    """
    t0 = time.perf_counter()
    settings = settings or Settings()
    impl_row = None if method == OBJECT_SPACE else impl
    out = Path(out_dir)
    key = None
    try:
        if fmt not in FORMATS:
            raise ValueError(f"unknown output format {fmt!r}; choose one of "
                             f"{', '.join(FORMATS)}")
        _check_method(method, impl, rays, seed)
        rays, seed = int(rays), int(seed)
        _check_frame(frame, method, out)
        key = settings_hash(frame, settings, method, impl, auto_radius=auto_radius,
                            rays=rays, seed=seed, bent_normals=bent_normals)
        row = _base_row(frame, key, method, impl_row)
        g = frame.load()
        t_load = time.perf_counter()
        if auto_radius:
            radius, source = _frame_radius(g)
            s = _with_radius(settings, radius)
        else:
            s, source = _used(settings), "settings"
        visibility, seconds, stats, impl_used, bent = _compute(
            frame, g, method, s, impl, threads=threads, rays=rays, seed=seed,
            bent_normals=bent_normals)
        t_ao = time.perf_counter()
        row["outputs"], row["sha256"] = _write_outputs(out, frame.name, fmt, visibility,
                                                       bent)
        _remove_other_formats(out, frame.name, fmt, bent=bent is not None)
        t_end = time.perf_counter()
        row["status"] = "ok"
        if impl_used not in (None, impl):
            row["impl_used"] = impl_used
        used = s.to_dict()
        if method == OBJECT_SPACE:  # the tracer uses the falloff alone
            used = {k: used[k] for k in ("falloff", "radius")}
        row.update(settings=_json_value(used), radius=s.falloff_fn.radius,
                   radius_source=source, shape=list(visibility.shape), guard=[g.gx, g.gy],
                   seconds=seconds, load_seconds=t_load - t0, write_seconds=t_end - t_ao,
                   total_seconds=t_end - t0, stats=_json_value(stats))
        if method == OBJECT_SPACE:
            row.update(rays=rays, seed=seed)
        row.update(worker=_worker_id(), run=run, time=_now(), version=__version__)
        _write_sidecar(out, frame.name, json.dumps(row, indent=1) + "\n")
        return row
    except Exception as exc:  # a bad frame is a row, never an exception
        with contextlib.suppress(OSError):
            _invalidate(out, frame)
        return _failed_row(frame, key, method, impl_row, run, exc, t0)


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
         auto_radius: bool = False, threads: int | None = None, rays: int = DEFAULT_RAYS,
         seed: int = 0, bent_normals: bool = False,
         depth_options: dict | None = None) -> list[dict]:
    """Bake AO for every frame of ``inputs`` into ``out_dir``.

    Parameters
    ----------
    inputs : iterable of str, os.PathLike or Frame
        Inputs for :func:`discover_frames`, or frames it made.
    out_dir : str or os.PathLike
        Output folder (created). For Dask: on storage every worker sees at the same path.
        Locked for the call (:mod:`ssffao.bake.lock`).
    settings : Settings, optional
        AO settings (default ``Settings()``).
    method : {"ssffao", "mipmap", "sparse", "dense", "object-space"}
        ``"object-space"`` traces the mesh itself (mesh inputs only; see
        :mod:`ssffao.bake.methods`).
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
    camera, orbit, size, guard, view_defaults, depth_options
        See :func:`discover_frames`.
    fmt : {"npy", "exr"}
        Format of the float AO files.
    auto_radius : bool
        Each frame uses its own radius (see :func:`run_frame`) instead of the settings'.
    threads : int, optional
        Numba threads per frame (default: Numba's, all cores of the machine running it;
        give 1 for Dask workers that run one single-threaded frame per core); tracing
        processes per frame for ``"object-space"``.
    rays, seed : int
        ``"object-space"``: rays per pixel (default 256) and the seed of their
        directions.
    bent_normals : bool
        Also write each frame's bent normals (:func:`run_frame`).

    Returns
    -------
    list of dict
        One row per frame (``"ok"``, ``"skipped"`` or ``"failed"``), in frame order.

    Raises
    ------
    ValueError, FileNotFoundError
        Invalid method, implementation, format or inputs, an input that an output would
        replace (before any frame runs).
    FolderInUseError
        Another bake is writing into ``out_dir``.
    ImportError
        ``client``/``scheduler`` without ``distributed`` installed.
    KeyboardInterrupt
        Passed on; the manifest holds every frame finished before it.
    """
    _check_method(method, impl, rays, seed)
    rays, seed = int(rays), int(seed)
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
                                 out_dir=out, view_defaults=view_defaults,
                                 depth_options=depth_options)
    read = _input_index(p for f in frames for p in _inputs(f))
    for f in frames:
        _check_frame(f, method, out, read)
    distributed = _import_distributed() if (client is not None or scheduler) else None
    out.mkdir(parents=True, exist_ok=True)
    run = uuid.uuid4().hex[:12]
    keys = {f.index: settings_hash(f, settings, method, impl, auto_radius=auto_radius,
                                   rays=rays, seed=seed, bent_normals=bent_normals)
            for f in frames}
    task = dict(settings=settings, method=method, impl=impl, out_dir=str(out), fmt=fmt,
                auto_radius=auto_radius, threads=threads, run=run, rays=rays, seed=seed,
                bent_normals=bool(bent_normals))
    rows: dict[int, dict] = {}
    with folder_lock(out, run):
        _clean_temporaries(out)
        manifest_path = out / MANIFEST_NAME
        old_rows = read_manifest(manifest_path) if resume else []
        pending = []
        manifest = _Manifest(manifest_path, append=resume)
        try:
            for f in frames:
                record = (_finished_record(f, keys[f.index], fmt, out, old_rows) if resume
                          else None)
                if record is None:
                    pending.append(f)
                else:
                    rows[f.index] = _skipped_row(f, record, run)
                    manifest.write(rows[f.index])
            with _progress_bar(len(frames), len(rows), progress) as bar:
                failed = 0

                def finish(frame, row):
                    nonlocal failed
                    if row["status"] == "failed":
                        # also when the worker died before run_frame could clean up
                        with contextlib.suppress(OSError):
                            _invalidate(out, frame)
                    rows[frame.index] = row
                    manifest.write(row)
                    failed += row["status"] == "failed"
                    bar.update(1)
                    if failed:
                        bar.set_postfix(failed=failed, refresh=False)

                if distributed is None:
                    for f in pending:
                        finish(f, run_frame(f, **task))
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
    impl = None if task["method"] == OBJECT_SPACE else task["impl"]
    try:
        for fut in distributed.as_completed(futures):
            frame = by_key[fut.key]
            try:
                row = fut.result()
            except Exception as exc:  # the worker died, the task was cancelled, ...
                row = _failed_row(frame, keys[frame.index], task["method"], impl,
                                  task["run"], exc)
            finish(frame, row)
            fut.release()
    except BaseException:
        client.cancel(futures)
        raise
