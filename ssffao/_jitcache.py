"""Where Numba caches compiled kernels.

Numba's on-disk cache checks only the source file of each compiled function, not the
files of the functions it calls, so a kernel could run stale inlined code after an
upgrade. Unless ``NUMBA_CACHE_DIR`` is set by the user, the cache goes to a folder keyed
by a hash of every source file with compiled code, so any change starts a fresh cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCES = ["falloff.py"] + sorted(f"fast/{p.name}" for p in (_HERE / "fast").glob("*.py"))


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba
    h = hashlib.sha1()
    for rel in _SOURCES:
        try:
            h.update((_HERE / rel).read_bytes())
        except OSError:
            pass
    base = Path(os.environ.get("SSFFAO_CACHE") or Path.home() / ".cache" / "ssffao")
    folder = base / "numba" / h.hexdigest()[:16]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # read-only home: numba falls back to __pycache__
    numba.config.CACHE_DIR = str(folder)
