"""How Numba runs here: where it caches compiled kernels, and how its threads wait.

Two caches, kept apart so each can be moved or cleared alone:

``SSFFAO_KERNEL_CACHE``
    Compiled Numba kernels (default ``$XDG_CACHE_HOME/ssffao/numba``, i.e.
    ``~/.cache/ssffao/numba``). Numba's on-disk cache checks only the source file of each
    compiled function, not the files of the functions it calls, so a kernel could run
    stale inlined code after an upgrade: the kernels go to a subfolder keyed by a hash of
    every source file with compiled code, and any change starts a fresh cache. A user's
    own ``NUMBA_CACHE_DIR`` is used as it is.
``SSFFAO_CACHE``
    Data: rendered G-buffers and ray-traced references of the evaluation
    (:mod:`ssffao.evaluation`; default ``~/.cache/ssffao/data``, a sibling of the
    kernels' folder: removing either leaves the other).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCES = ["constants.py", "falloff.py", "geometry.py"] + sorted(f"fast/{p.name}" for p in (_HERE / "fast").glob("*.py"))


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/ssffao`` (``~/.cache/ssffao`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ssffao"


def kernel_cache_dir() -> Path:
    """The folder Numba caches this version's compiled kernels in."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    h = hashlib.sha1()
    for rel in _SOURCES:
        try:
            h.update((_HERE / rel).read_bytes())
        except OSError:
            pass
    base = Path(os.environ.get("SSFFAO_KERNEL_CACHE") or cache_root() / "numba")
    return base / h.hexdigest()[:16]


def _cache_folder() -> Path:
    import numba
    return Path(numba.config.CACHE_DIR or kernel_cache_dir())


def kernels_cached(method: str | None = None) -> bool:
    """Whether the kernel cache of the current sources holds compiled kernels (if not,
    the first AO of the fast path compiles them; docs/performance.md, "Cold compile",
    has the time). With ``method``: whether that method's kernels were compiled into
    it (:func:`mark_compiled`; ``"ssffao"``, the default job, also counts as compiled
    when any kernel is cached). Each method compiles its own far field the first time it
    runs, so a first mipmap, sparse or dense run compiles too."""
    folder = _cache_folder()
    try:
        if method not in (None, "ssffao"):
            return (folder / f"compiled-{method}").is_file()
        return any(folder.rglob("*.nbc"))
    except OSError:
        return False


def mark_compiled(method: str) -> None:
    """Record in the kernel cache that ``method``'s kernels are compiled (a marker file;
    the cache folder is per source version, so a new version starts without them)."""
    folder = _cache_folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"compiled-{method}").touch()
    except OSError:
        pass  # a read-only cache: the note is shown again, nothing else changes


def configure() -> None:
    # OpenMP threads that spin while idle steal the cores from everything else on a small
    # machine (docs/performance.md, "Threads", has the measurement); a user's own setting
    # wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba
    folder = kernel_cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # read-only home: numba falls back to __pycache__
    numba.config.CACHE_DIR = str(folder)
