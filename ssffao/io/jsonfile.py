"""The one JSON reader of the package: strict about what a hand-edited file gets wrong.

:func:`read_json` accepts UTF-8 with or without a byte-order mark and refuses duplicate
keys (JSON allows them, and the last one would win silently); every failure -- a missing
file, bad text, bad syntax, nesting deep enough to exhaust the parser, an integer of
thousands of digits -- is a one-line error naming the file.
"""

from __future__ import annotations

import json
import os

from ._common import read_bytes

__all__ = ["read_json", "loads", "jsonable"]


class _DuplicateKey(ValueError):
    pass


def _reject_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(f"duplicate key {k!r}")
        out[k] = v
    return out


def loads(text: str):
    """Parse JSON text as :func:`read_json` does; ValueError with the reason."""
    try:
        return json.loads(text, object_pairs_hook=_reject_duplicates)
    except _DuplicateKey as exc:
        raise ValueError(str(exc)) from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"invalid JSON ({exc.msg} at line {exc.lineno}, column "
                         f"{exc.colno})") from None
    except RecursionError:
        raise ValueError("invalid JSON (nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer beyond Python's digit limit
        raise ValueError(f"invalid JSON ({exc})") from None


def read_json(path, what: str = "JSON file"):
    """The parsed content of a JSON file.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        ``"<what> <path>: <reason>"`` for anything else.
    """
    spath = os.fspath(path)
    data = read_bytes(path, what)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {spath}: not UTF-8 text ({exc.reason} at byte "
                         f"{exc.start})") from None
    try:
        return loads(text)
    except ValueError as exc:
        raise ValueError(f"{what} {spath}: {exc}") from None


def jsonable(v):
    """``v`` with NumPy scalars, tuples and paths turned into what :mod:`json` writes, and
    non-finite floats into ``None`` (JSON has no NaN or infinity)."""
    import math

    import numpy as np

    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
