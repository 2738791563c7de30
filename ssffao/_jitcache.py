"""How Numba runs here: where it caches compiled kernels, and how its threads wait.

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
_SOURCES = ["falloff.py", "geometry.py"] + sorted(f"fast/{p.name}" for p in (_HERE / "fast").glob("*.py"))


def configure() -> None:
    # OpenMP threads that spin while idle steal the cores from everything else on a small
    # machine (measured: a 32x18 frame took 0.64 s with 2 spinning threads, 0.024 s with
    # passive waiting, on a loaded 2-core machine); a user's own setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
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
