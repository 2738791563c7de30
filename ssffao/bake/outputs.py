"""The output files of a frame: names, atomic writes with their checksums, and cleaning.

Every frame ``name`` owns these files in the output folder: ``<name>.npy`` or
``<name>.exr`` (the float AO, one of :data:`FORMATS`), ``<name>.png`` (the preview),
``<name>.json`` (the sidecar, its record) and, when asked for, ``<name>.bent.npy`` or
``<name>.bent.exr`` (the bent normals). After a frame finishes, the folder holds
exactly the files its record lists (an AO file of the other format is removed); after it
fails, none of them (the record and the outputs of an earlier run are removed, so that
nothing in the folder claims a result this run could not confirm).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
from pathlib import Path

from ..io.atomic import atomic_target

__all__ = ["FORMATS", "output_names"]

FORMATS = ("npy", "exr")

# The temporary files of atomic writes: ``.<final name>.<random>.tmp`` (ssffao.io) and
# ``.<final name>.<random>.tmp.<ext>`` (:func:`_write_hashed`, whose writers choose the
# format by the extension).
_TEMP_RE = re.compile(r"^\..+\.tmp(\.[A-Za-z0-9]+)?$")


def output_names(name: str, fmt: str = "npy") -> dict:
    """The output files of frame ``name``: ``{"ao", "preview", "sidecar", "bent_normals"}``
    (the last only written when asked for)."""
    return {"ao": f"{name}.{fmt}", "preview": f"{name}.png", "sidecar": f"{name}.json",
            "bent_normals": f"{name}.bent.{fmt}"}


def _all_names(name: str) -> list[str]:
    """Every file frame ``name`` may own, in any format."""
    return sorted({n for fmt in FORMATS for n in output_names(name, fmt).values()})


def _file_sha256(path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _write_hashed(path: Path, write) -> str:
    """Write ``path`` atomically with ``write(tmp)`` and return the SHA-256 of what was
    written.

    ``write`` (one of :mod:`ssffao.io`'s writers, which pick the format by the extension
    and write atomically themselves) fills a temporary file of a random name beside
    ``path`` (:func:`ssffao.io.atomic.atomic_target`, keeping the extension); its bytes
    are hashed before that file is renamed over ``path``. So the checksum is of this
    call's own bytes, whoever else writes ``path`` meanwhile.
    """
    with atomic_target(path, keep_extension=True) as tmp:
        write(tmp)
        digest = _file_sha256(tmp)
    return digest


def _write_outputs(out_dir: Path, name: str, fmt: str, visibility,
                   bent=None) -> tuple[dict, dict]:
    """Write the float AO, the preview and, if given, the bent normals: ``(outputs,
    sha256)`` for the frame's row."""
    from ..io import save_ao, write_ao_png
    from ..io.ao import save_bent_normals
    names = output_names(name, fmt)
    sums = {"ao": _write_hashed(out_dir / names["ao"], lambda p: save_ao(p, visibility)),
            "preview": _write_hashed(out_dir / names["preview"],
                                     lambda p: write_ao_png(p, visibility))}
    outputs = {"ao": names["ao"], "preview": names["preview"]}
    if bent is not None:
        sums["bent_normals"] = _write_hashed(out_dir / names["bent_normals"],
                                             lambda p: save_bent_normals(p, bent))
        outputs["bent_normals"] = names["bent_normals"]
    return outputs, sums


def _write_sidecar(out_dir: Path, name: str, text: str) -> None:
    from ..io import atomic_write_text
    atomic_write_text(out_dir / output_names(name)["sidecar"], text)


def _remove(out_dir: Path, names) -> None:
    for n in names:
        with contextlib.suppress(FileNotFoundError):
            os.remove(out_dir / n)


def _remove_other_formats(out_dir: Path, name: str, fmt: str, bent: bool = False) -> None:
    """Remove the frame's AO file of the formats other than ``fmt``, and its bent normals
    of those formats (of every format without ``bent``): stale outputs of an earlier
    run."""
    names = [output_names(name, f)["ao"] for f in FORMATS if f != fmt]
    names += [output_names(name, f)["bent_normals"] for f in FORMATS if f != fmt or not bent]
    _remove(out_dir, names)


def _invalidate(out_dir: Path, frame) -> None:
    """Remove the record and every output of ``frame`` (after it failed), but never one
    of its inputs."""
    keep = _input_index(_clashes(frame, out_dir))
    names = [n for n in _all_names(frame.name)
             if os.path.abspath(out_dir / n) not in keep
             and os.path.realpath(out_dir / n) not in keep]
    # the sidecar first: a crash in between leaves outputs without a record, which resume
    # never trusts, rather than a record without its outputs
    sidecar = output_names(frame.name)["sidecar"]
    _remove(out_dir, [n for n in names if n == sidecar])
    _remove(out_dir, names)


def _clean_temporaries(out_dir: Path) -> list[str]:
    """Remove the temporary files that killed writers left in ``out_dir`` (not
    recursive); returns their names. Only safe while the folder's lock is held."""
    removed = []
    with os.scandir(out_dir) as it:
        for entry in it:
            if _TEMP_RE.match(entry.name) and entry.is_file(follow_symlinks=False):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(entry.path)
                    removed.append(entry.name)
    return sorted(removed)


def _inputs(frame) -> list[str]:
    """The files ``frame`` reads: its image or G-buffer, camera JSON, normal pass or mesh
    files."""
    return [p for p in (frame.source, frame.camera_json, frame.normals, *frame.mesh)
            if p and not p.startswith(("scene:", "shared:"))]


def _input_index(paths) -> dict:
    """``{path as written or resolved: path}`` of input files, for :func:`_clashes`."""
    index = {}
    for p in paths:
        index[os.path.abspath(p)] = p
        index[os.path.realpath(p)] = p
    return index


def _clashes(frame, out_dir: Path, inputs: dict | None = None) -> list[str]:
    """The input files (an :func:`_input_index`; default: the frame's own) that one of
    ``frame``'s output names would write over or remove."""
    if inputs is None:
        inputs = _input_index(_inputs(frame))
    folders = {os.path.abspath(out_dir), os.path.realpath(out_dir)}
    hits = {inputs[q] for d in folders for n in _all_names(frame.name)
            if (q := os.path.join(d, n)) in inputs}
    return sorted(hits)
