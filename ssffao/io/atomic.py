"""Atomic writes: a temporary file in the destination folder, flushed to disk, renamed
over the destination with :func:`os.replace`.

Readers never see a half-written file, and a failed write leaves the old file (if any)
and no temporary behind. The temporary is created with mode ``0o666`` so the process
umask gives the result the usual permissions of a new file (no umask is read or changed).
Every writer of the package goes through :func:`atomic_target`.
"""

from __future__ import annotations

import contextlib
import os
import secrets

__all__ = ["atomic_target", "atomic_write_bytes", "atomic_write_text", "check_output_path"]


def _folder_of(path: str) -> str:
    return os.path.dirname(os.path.abspath(path))


def check_output_path(path, *, extensions=None, what: str = "output") -> str:
    """Fail early, with a one-line message, where a write to ``path`` would fail later.

    Checks that ``path`` is a file name (not a folder), that its folder exists and is
    writable, and, with ``extensions``, that its (case-insensitive) extension is one of
    them. Returns ``path`` as a string.
    """
    spath = os.fspath(path)
    if not spath or os.path.basename(spath) in ("", ".", ".."):
        raise ValueError(f"cannot write {what} {spath!r}: not a file name")
    if extensions is not None:
        e = os.path.splitext(spath)[1].lower()
        if e not in extensions:
            raise ValueError(f"cannot write {what} {spath}: the extension must be one of "
                             f"{', '.join(extensions)}, got {e or '(none)'!r}")
    if os.path.isdir(spath):
        raise IsADirectoryError(f"cannot write {what} {spath}: it is a folder")
    folder = _folder_of(spath)
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"cannot write {what} {spath}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"cannot write {what} {spath}: folder {folder} is not writable")
    return spath


@contextlib.contextmanager
def atomic_target(path, *, keep_extension: bool = False):
    """Yield a temporary path beside ``path``; when the block succeeds, fsync it and
    rename it over ``path``. The temporary is removed whatever happens. With
    ``keep_extension`` the temporary ends in ``path``'s extension (``.x.npy.<hex>.tmp.npy``),
    for writers that pick the format by the name."""
    path = os.fspath(path)
    name = os.path.basename(path)
    if not path or name in ("", ".", ".."):
        raise ValueError(f"cannot write {path!r}: not a file name")
    if os.path.isdir(path):
        raise IsADirectoryError(f"cannot write {path}: it is a folder")
    folder = _folder_of(path)
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"cannot write {path}: folder {folder} does not exist")
    while True:
        tmp = os.path.join(folder, f".{name[:100]}.{secrets.token_hex(6)}.tmp"
                                   f"{os.path.splitext(name)[1] if keep_extension else ''}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
        except OSError as exc:
            raise type(exc)(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        _fsync_folder(folder)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)


def _fsync_folder(folder):
    # the rename itself is durable only once the folder entry is on disk
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename)."""
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))
