"""Running a batch: one frame (:func:`run_frame`), all of them locally or on Dask
(:func:`bake`)."""

from __future__ import annotations

import contextlib
import json
import time
import uuid
from pathlib import Path

import numpy as np

from .. import __version__
from ..api import IMPLS, compute_ao
from ..settings import METHODS, Settings
from .frames import Frame, discover_frames
from .manifest import (MANIFEST_NAME, _Manifest, _base_row, _failed_row, _finished_record,
                       _json_value, _now, _skipped_row, _worker_id, read_manifest,
                       settings_hash)
from .outputs import FORMATS, _atomic_write_text, _write_outputs, output_names

__all__ = ["run_frame", "bake"]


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

