"""Portable float maps (``.pfm``), own implementation (the format is a few lines).

``Pf`` (grey) or ``PF`` (RGB) header, ``W H``, scale (negative = little-endian, written
as ``-1.0``; its magnitude is ignored on read), then float32 rows stored **bottom to
top**; the reader and writer flip rows, so row 0 stays the top row. Values, including
``inf`` and NaN payloads, are preserved bit-exactly as float32 (wider inputs are rounded
to float32).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from ._common import read_bytes
from .atomic import atomic_write_bytes
from ._common import as_image_array

__all__ = ["read_pfm", "write_pfm"]

_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d{1,9})\s+(\d{1,9})\s+(\S{1,64})\s")


def read_pfm(path) -> np.ndarray:
    """Read a portable float map (``Pf`` grey or ``PF`` RGB, either byte order).

    Returns
    -------
    ndarray of float32, shape (H, W) or (H, W, 3)
        Row 0 is the top row (PFM stores rows bottom to top); values bit-exact.
    """
    path = os.fspath(path)
    data = read_bytes(path, "PFM file")
    m = _PFM_HEADER.match(data[:512])
    if m is None:
        raise ValueError(f"cannot read {path}: not a PFM file (expected a 'Pf' or 'PF' header "
                         "followed by width, height and scale)")
    magic, w, h, scale = m.groups()
    w, h = int(w), int(h)
    try:
        scale = float(scale)
    except ValueError:
        raise ValueError(f"cannot read {path}: PFM scale {scale!r} is not a number") from None
    if w <= 0 or h <= 0:
        raise ValueError(f"cannot read {path}: PFM size {w} x {h} is empty")
    if not (math.isfinite(scale) and scale != 0):
        raise ValueError(f"cannot read {path}: PFM scale must be finite and non-zero, got "
                         f"{scale}")
    channels = 3 if magic == b"PF" else 1
    expected = w * h * channels * 4
    body = data[m.end():]
    if len(body) < expected:
        raise ValueError(f"cannot read {path}: truncated PFM file ({w} x {h} x {channels} "
                         f"floats need {expected} bytes of pixel data, found {len(body)})")
    if len(body) > expected:
        raise ValueError(f"cannot read {path}: malformed PFM file ({len(body) - expected} "
                         f"unexpected bytes after the {w} x {h} x {channels} pixel data)")
    dtype = "<f4" if scale < 0 else ">f4"
    a = np.frombuffer(body, dtype=dtype)
    a = a.reshape((h, w, 3) if channels == 3 else (h, w))[::-1]
    return a.astype(np.float32)  # native byte order, a copy; byte swaps keep NaN bits


def write_pfm(path, array) -> None:
    """Write a portable float map atomically (little-endian, rows bottom to top).

    Parameters
    ----------
    path : str or os.PathLike
    array : array_like of shape (H, W) or (H, W, 3)
        Floating point; stored as float32 (float32 input bit-exactly).
    """
    a = as_image_array(array, path, what="PFM file")
    if a.dtype.kind != "f":
        raise TypeError(f"cannot write PFM file {os.fspath(path)}: array must be floating "
                        f"point, got dtype {a.dtype}")
    h, w = a.shape[:2]
    header = b"%s\n%d %d\n-1.0\n" % (b"PF" if a.ndim == 3 else b"Pf", w, h)
    with np.errstate(over="ignore"):
        body = np.ascontiguousarray(a[::-1], dtype="<f4").tobytes()
    atomic_write_bytes(path, header + body)
