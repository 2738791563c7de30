"""OpenEXR files through the ``OpenEXR`` package (v3 API).

Written: single part, scanline, lossless compression (``compression="zip"`` default;
``"none"``, ``"rle"``, ``"zips"``, ``"piz"``). 2-D arrays go to one channel ``"Y"``,
``(H, W, 3)`` arrays to channels ``"R"``, ``"G"``, ``"B"``. Stored as float32, or float16
with ``half=True`` (finite values beyond the float16 range are refused rather than
silently turned into sky). ``inf`` and NaN are preserved. ``metadata={"name": "text"}``
adds string header attributes.

Read: the first part. :func:`read_exr` returns ``channel=`` if given, else ``"Y"``, else
``"R"``, ``"G"``, ``"B"`` stacked, else the only channel; the stored dtype (float32,
float16 or uint32) is kept. Depth and normal passes (Blender's ``Z``,
``ViewLayer.Depth.Z``, ...) are found by :mod:`ssffao.io.depth`.
"""

from __future__ import annotations

import contextlib
import io as _io
import os
import sys
import tempfile

import numpy as np

from ._common import as_image_array, check_exists
from .atomic import atomic_target

__all__ = ["read_exr", "write_exr", "read_exr_channels", "exr_header"]

_EXR_COMPRESSION = {
    "none": "NO_COMPRESSION",
    "rle": "RLE_COMPRESSION",
    "zips": "ZIPS_COMPRESSION",
    "zip": "ZIP_COMPRESSION",
    "piz": "PIZ_COMPRESSION",
}
_RESERVED = ("channels", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
             "screenWindowCenter", "screenWindowWidth")


def _openexr(path):
    try:
        import OpenEXR
    except ImportError as exc:  # pragma: no cover - OpenEXR is a dependency
        raise ValueError(f"cannot handle {os.fspath(path)}: the OpenEXR package is not "
                         f"available ({exc}); install 'OpenEXR>=3.3'") from None
    return OpenEXR


@contextlib.contextmanager
def _held_stderr():
    """Hold back what is written to file descriptor 2 meanwhile: OpenEXR's C library
    reports a damaged file there, a line per attempt (a dozen for one truncated file,
    which ``-q`` cannot silence), before the exception that becomes our one-line error.
    Yields a list that receives the held lines."""
    lines: list = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):        # no file descriptor 2: nothing to hold back
        yield lines
        return
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            lines += held.read(1 << 16).decode("utf-8", "replace").splitlines()


def _open_exr(path, *, header_only=False):
    """``(header, channels or None)`` of the first part of an EXR file."""
    OpenEXR = _openexr(path)
    path = check_exists(path, "EXR file")
    # OpenEXR reports pixel-data failures with a print() on stdout (and the C library
    # on stderr) and returns a File with no parts: capture the messages, raise our own.
    captured = _io.StringIO()
    held: list = []
    try:
        with contextlib.redirect_stdout(captured), _held_stderr() as held:
            f = OpenEXR.File(path, separate_channels=True, header_only=header_only)
        with f:
            if len(f.parts) == 0:
                raise RuntimeError(captured.getvalue().strip().removeprefix("Warning: ")
                                   or "no readable part")
            part = f.parts[0]
            header = dict(part.header)
            channels = None if header_only else dict(part.channels)
    except Exception as exc:
        said = held[-1].removeprefix(f"{path}: ").strip() if held else ""
        raise ValueError(f"cannot read EXR file {path}: malformed or truncated file ({exc})"
                         + (f"; OpenEXR: {said[:200]}" if said else "")) from None
    return header, channels


def exr_header(path) -> dict:
    """The header attributes of the first part."""
    return _open_exr(path, header_only=True)[0]


def read_exr_channels(path) -> dict:
    """Every channel of the first part, ``{name: (H, W) ndarray}`` (stored dtype)."""
    path = os.fspath(path)
    _, channels = _open_exr(path)
    out = {}
    for name, ch in channels.items():
        if getattr(ch, "xSampling", 1) != 1 or getattr(ch, "ySampling", 1) != 1:
            continue  # subsampled (chroma) channels are not pixels of the image
        a = np.array(ch.pixels)
        if a.ndim != 2 or 0 in a.shape:
            raise ValueError(f"cannot read EXR file {path}: channel {name!r} has pixel array "
                             f"shape {a.shape}")
        out[name] = a
    if not out:
        raise ValueError(f"cannot read EXR file {path}: no full-resolution channel "
                         f"(channels: {', '.join(sorted(channels)) or 'none'})")
    return out


def read_exr(path, *, channel: str | None = None) -> np.ndarray:
    """Read the first part of an OpenEXR file.

    Parameters
    ----------
    path : str or os.PathLike
    channel : str, optional
        The channel to read. Default: ``"Y"``; else ``"R", "G", "B"`` stacked to
        ``(H, W, 3)``; else the file's only channel.

    Returns
    -------
    ndarray of shape (H, W) or (H, W, 3)
        float32, float16 or uint32 as stored; ``inf``/NaN preserved.
    """
    path = os.fspath(path)
    channels = read_exr_channels(path)
    names = sorted(channels)
    if channel is not None:
        if channel not in channels:
            raise ValueError(f"cannot read EXR file {path}: no channel {channel!r} (channels: "
                             f"{', '.join(names)})")
        return channels[channel]
    if "Y" in channels:
        return channels["Y"]
    if {"R", "G", "B"} <= set(channels):
        return np.stack([channels[c] for c in "RGB"], axis=-1)
    if len(channels) == 1:
        return channels[names[0]]
    raise ValueError(f"cannot read EXR file {path}: channels {', '.join(names)} include "
                     "neither 'Y' nor 'R', 'G', 'B'; pass channel=")


def write_exr(path, array, *, half: bool = False, compression: str = "zip",
              metadata: dict | None = None) -> None:
    """Write an OpenEXR file atomically.

    Parameters
    ----------
    path : str or os.PathLike
    array : array_like of shape (H, W) or (H, W, 3)
        Floating point (float64 is stored as float32). 2-D goes to channel ``"Y"``,
        3-channel to ``"R", "G", "B"``.
    half : bool
        Store float16 instead of float32. Finite values beyond the float16 range
        (``|x| > 65504``) raise :class:`ValueError` instead of becoming ``inf``.
    compression : {"zip", "none", "rle", "zips", "piz"}
        Lossless compression.
    metadata : dict of str to str, optional
        Extra string header attributes.
    """
    OpenEXR = _openexr(path)
    spath = os.fspath(path)
    a = as_image_array(array, path, what="EXR file")
    if a.dtype.kind != "f":
        raise TypeError(f"cannot write EXR file {spath}: array must be floating point, got "
                        f"dtype {a.dtype}")
    if compression not in _EXR_COMPRESSION:
        raise ValueError(f"cannot write EXR file {spath}: compression must be one of "
                         f"{', '.join(_EXR_COMPRESSION)}, got {compression!r}")
    dtype = np.float16 if half else np.float32
    with np.errstate(over="ignore"):
        stored = a.astype(dtype)
    if half:
        overflow = np.isinf(stored) & np.isfinite(a)
        if overflow.any():
            raise ValueError(f"cannot write EXR file {spath} as half: "
                             f"{int(overflow.sum())} finite values exceed the float16 range "
                             "(|x| > 65504) and would become inf; use half=False")
    # OpenEXR quirks: it silently writes garbage for non-contiguous arrays (views such
    # as a[::-1] or a[..., 0]) and it adds dataWindow/displayWindow to the header dict it
    # is given, so pass contiguous copies and a fresh dict.
    if stored.ndim == 2:
        channels = {"Y": np.ascontiguousarray(stored)}
    else:
        channels = {c: np.ascontiguousarray(stored[..., i]) for i, c in enumerate("RGB")}
    header = {"compression": getattr(OpenEXR, _EXR_COMPRESSION[compression]),
              "type": OpenEXR.scanlineimage}
    for k, v in (metadata or {}).items():
        if not isinstance(k, str) or not isinstance(v, str) or not k:
            raise TypeError(f"cannot write EXR file {spath}: metadata must map non-empty str "
                            f"to str, got {k!r}: {v!r}")
        if k in header or k in _RESERVED:
            raise ValueError(f"cannot write EXR file {spath}: metadata key {k!r} is a "
                             "reserved EXR attribute")
        header[k] = v
    with atomic_target(path) as tmp:
        try:
            with OpenEXR.File(header, channels) as f:
                f.write(tmp)
        except Exception as exc:
            raise ValueError(f"cannot write EXR file {spath}: {exc}") from None
