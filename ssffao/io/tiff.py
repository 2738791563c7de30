"""TIFF images (``.tif``, ``.tiff``) through `tifffile`_.

Float depth from scanners, photogrammetry and simulators often comes as a TIFF: one
sample per pixel, float32 (sometimes float16 or float64), or 16-bit integers in stored
units (millimetres: a camera JSON's ``"depth_scale"`` converts them).

Read: the file's first image, one sample per pixel ``(H, W)`` or three or four
``(H, W, 3)`` (a fourth, alpha, is dropped), stored interleaved or planar; any
compression tifffile decodes without extra codecs (none, deflate, PackBits). Row 0 is
the top row: a file whose ``Orientation`` tag says otherwise is refused rather than
guessed. A file with several images (a stack or pages) is refused: which one is depth
is not ours to guess. Values are returned as stored (float or integer codes).

Write: ``(H, W)`` or ``(H, W, 3)`` arrays as they are, deflate-compressed, Orientation
top-left.

.. _tifffile: https://github.com/cgohlke/tifffile
"""

from __future__ import annotations

import io as _io
import logging
import os

import numpy as np

from ._common import as_image_array, read_bytes
from .atomic import atomic_write_bytes

__all__ = ["read_tiff", "write_tiff"]

# more values than this in one image is a damaged or hostile header, not a depth buffer
# (3840 x 2160 x 4 is 33 M); refused before anything is decoded
_MAX_VALUES = 1 << 28
# deflate expands a stream at most about 1032 times (PackBits 64 times): a header that
# declares more pixel bytes than this many times the bytes it stores is damaged, and
# decoding it would allocate (and fill) the declared image for nothing
_MAX_EXPANSION = 1100


def read_tiff(path) -> np.ndarray:
    """Read a TIFF image (rules in the module docstring).

    Returns
    -------
    ndarray of shape (H, W) or (H, W, 3)
        Row 0 is the top row; the stored dtype (float16/32/64 or an integer type).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Not a TIFF, damaged, several images, an orientation other than top-left, more or
        fewer samples than 1, 3 or 4, a compression that needs a codec not installed.
    """
    import tifffile

    path = os.fspath(path)
    data = read_bytes(path, "TIFF file")
    where = f"cannot read TIFF file {path}"
    # tifffile reports some damage through its logger as well as by raising; the raised
    # error is what the caller gets, so the logger is kept quiet while it reads
    log = logging.getLogger("tifffile")
    level, log.level = log.level, logging.CRITICAL + 1
    try:
        with tifffile.TiffFile(_io.BytesIO(data)) as tif:
            series = tif.series
            if len(series) != 1 or len(tif.pages) != 1:
                raise ValueError(f"{where}: it holds {len(tif.pages)} images; a depth, AO "
                                 "or normal image must be the file's only one")
            s = series[0]
            shape, axes = tuple(int(n) for n in s.shape), s.axes
            values = int(np.prod(shape, dtype=object))
            if values > _MAX_VALUES:
                raise ValueError(f"{where}: its header declares {shape} values, more than "
                                 "an image ssffao reads")
            stored = sum(int(n) for n in tif.pages[0].databytecounts)
            need = values * np.dtype(s.dtype).itemsize
            if stored > len(data) or need > _MAX_EXPANSION * stored:
                raise ValueError(f"{where}: damaged (its header declares {need:,} bytes of "
                                 f"pixels in {stored:,} stored bytes, and the file holds "
                                 f"{len(data):,})")
            orient = tif.pages[0].tags.get("Orientation")
            if orient is not None and int(orient.value) != 1:
                raise ValueError(f"{where}: Orientation tag {int(orient.value)} (only 1, "
                                 "top-left, is read; re-save the image top-left)")
            a = s.asarray()
    except ValueError as exc:
        if str(exc).startswith(where):
            raise
        raise ValueError(f"{where}: {exc}") from None
    except (MemoryError, RecursionError):
        raise ValueError(f"{where}: damaged (it declares more data than it can hold)") \
            from None
    except Exception as exc:  # tifffile's TiffFileError, KeyError (codec), struct errors
        raise ValueError(f"{where}: damaged or not a TIFF ({type(exc).__name__}: {exc})") \
            from None
    finally:
        log.level = level
    a = np.asarray(a)
    if axes == "SYX":
        a, axes = np.moveaxis(a, 0, -1), "YXS"
    if a.ndim != len(axes) or axes not in ("YX", "YXS"):
        raise ValueError(f"{where}: expected an image (H, W) or (H, W, samples), got axes "
                         f"{axes!r} of shape {a.shape}")
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{where}: samples of type {a.dtype} (expected integers or floats)")
    if a.ndim == 3:
        if a.shape[2] == 1:
            a = a[..., 0]
        elif a.shape[2] in (3, 4):
            a = a[..., :3]
        else:
            raise ValueError(f"{where}: {a.shape[2]} samples per pixel (1, 3 or 4 are read)")
    if 0 in a.shape:
        raise ValueError(f"{where}: the image is empty (shape {a.shape})")
    return np.ascontiguousarray(a)


def write_tiff(path, array) -> None:
    """Write ``array`` ``(H, W)`` or ``(H, W, 3)`` as a deflate-compressed TIFF, atomically
    (dtype kept; booleans as ``uint8``)."""
    import tifffile

    a = as_image_array(array, path)
    if a.dtype == bool:
        a = a.astype(np.uint8)
    buf = _io.BytesIO()
    tifffile.imwrite(buf, np.ascontiguousarray(a), compression="zlib",
                     photometric="rgb" if a.ndim == 3 else "minisblack")
    atomic_write_bytes(path, buf.getvalue())
