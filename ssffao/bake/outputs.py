"""The output files of a frame: names, atomic writes and checksums."""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["FORMATS", "output_names"]

FORMATS = ("npy", "exr")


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
    from ..io import save_ao, write_ao_png
    names = output_names(name, fmt)
    save_ao(out_dir / names["ao"], visibility)
    write_ao_png(out_dir / names["preview"], visibility)
    row["outputs"] = {"ao": names["ao"], "preview": names["preview"]}
    row["sha256"] = {k: _sha256(out_dir / v) for k, v in row["outputs"].items()}


