"""The output folder's lock: one bake at a time per folder.

A bake holds an exclusive :func:`fcntl.flock` on ``<out>/.ssffao-bake.lock`` from before
it reads the manifest until it has written the last row. The lock file names its holder
(host, process id, run id, start time) so that a second bake can say who is in the way.
The operating system drops the lock when its process dies, however it dies (SIGKILL
included), so a lock file left by a dead process is simply taken over: a stale lock
never needs removing by hand. On NFS, Linux maps ``flock`` to NFS byte-range locks,
which the server releases when the client that held them goes away.

On platforms without :mod:`fcntl` (Windows) the folder is not locked.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from datetime import datetime, timezone
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ["LOCK_NAME", "FolderInUseError", "folder_lock"]

LOCK_NAME = ".ssffao-bake.lock"


class FolderInUseError(RuntimeError):
    """Another bake holds the output folder's lock."""


def _holder(fd) -> str:
    """Who holds the lock, as its lock file says."""
    with contextlib.suppress(OSError, ValueError, UnicodeDecodeError):
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode("utf-8"))
        return (f"process {info['pid']} on {info['host']}, run {info['run']}, started "
                f"{info['started']}")
    return "a process that has not written its name yet"


@contextlib.contextmanager
def folder_lock(folder, run: str):
    """Hold the lock of ``folder`` (an existing folder) for the ``with`` block.

    Raises
    ------
    FolderInUseError
        Another process holds it; the message names that process.
    """
    path = Path(folder) / LOCK_NAME
    if fcntl is None:  # pragma: no cover - Windows
        yield
        return
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise FolderInUseError(
                f"output folder {folder} is in use by another bake ({holder}); wait for it "
                "to finish or bake into another folder") from None
        # The holder before us removes the file on release: if it did so between our
        # open and our flock, we hold a lock on a file nobody else will see; start over.
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        info = {"host": socket.gethostname(), "pid": os.getpid(), "run": run,
                "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode("utf-8"), 0)
        yield
    finally:
        with contextlib.suppress(OSError):
            os.remove(path)
        os.close(fd)
