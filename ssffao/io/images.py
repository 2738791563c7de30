"""Reading and writing images by extension, and the NumPy formats.

:func:`read_image` / :func:`write_image` dispatch on the (case-insensitive) extension;
arrays are ``(H, W)`` scalars (depth, AO) or ``(H, W, 3)`` vectors (normals):

``.npy``
    Any real dtype, stored as is (``allow_pickle=False``).
``.npz``
    One array. Written under ``key`` (default ``"depth"`` for 2-D arrays and
    ``"normals"`` for 3-D ones). Read: ``key`` if given, else ``"depth"``, else
    ``"ao"``, else the only array in the file; only that member is decompressed.
``.pfm``, ``.exr``, ``.png``
    :mod:`ssffao.io.pfm`, :mod:`ssffao.io.exr`, :mod:`ssffao.io.png`. A ``.png`` read
    here is decoded when ssffao wrote it (depth, AO) and returned as its raw
    ``uint8`` / ``uint16`` codes otherwise; a float array written to ``.png`` becomes a
    16-bit depth PNG, an integer one raw codes.
``.tif``, ``.tiff``
    :mod:`ssffao.io.tiff`: read as stored (float or integer samples), written as is.
"""

from __future__ import annotations

import contextlib
import io as _io
import os
import warnings

import numpy as np

from ._common import IMAGE_EXTENSIONS, TIFF_EXTENSIONS, as_image_array, check_exists, \
    check_read_array, ext, no_opts, read_bytes, unsupported
from .atomic import atomic_write_bytes

__all__ = ["IMAGE_EXTENSIONS", "read_image", "write_image", "read_metadata", "read_npz"]

_NPY_MAGIC = b"\x93NUMPY"


def read_image(path, *, key: str | None = None, channel: str | None = None) -> np.ndarray:
    """Read an image file, dispatching on its extension.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.npy``, ``.npz``, ``.pfm``, ``.exr``, ``.png``, ``.tif`` or ``.tiff`` file.
    key : str, optional
        ``.npz`` only: the array to read (default ``"depth"``, else ``"ao"``, else the
        only array).
    channel : str, optional
        ``.exr`` only: the channel to read (default ``"Y"``, else ``R, G, B``, else the
        only channel).

    Returns
    -------
    ndarray of shape (H, W) or (H, W, 3)
        Row 0 is the top row. A ``.png`` written by
        :func:`~ssffao.io.png.write_depth_png` / :func:`~ssffao.io.png.write_ao_png` is
        decoded.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Unsupported extension, or the file is unreadable or malformed.
    """
    e = ext(path)
    if e == ".npy":
        return read_npy(path)
    if e == ".npz":
        return read_npz(path, key)
    if e == ".pfm":
        from .pfm import read_pfm
        return read_pfm(path)
    if e == ".exr":
        from .exr import read_exr
        return read_exr(path, channel=channel)
    if e == ".png":
        from .png import read_png_any
        return read_png_any(path)
    if e in TIFF_EXTENSIONS:
        from .tiff import read_tiff
        return read_tiff(path)
    raise unsupported(path)


def write_image(path, array, **opts) -> None:
    """Write an image file atomically, dispatching on its extension.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; ``.npy``, ``.npz``, ``.pfm``, ``.exr``, ``.png``, ``.tif`` or
        ``.tiff``.
    array : array_like of shape (H, W) or (H, W, 3)
        Row 0 is the top row.
    **opts
        Format options: ``.npz``: ``key``, ``compressed=True``; ``.exr``: ``half``,
        ``compression``, ``metadata``; ``.png``: float arrays go through
        :func:`~ssffao.io.png.write_depth_png` (``encoding``, ``near``, ``far``,
        ``metadata``), ``uint8``/``uint16`` arrays are stored raw (``metadata``).

    Raises
    ------
    TypeError, ValueError
        The array does not suit the format, or an option is unknown.
    """
    e = ext(path)
    if e == ".npy":
        no_opts(path, opts)
        a = as_image_array(array, path)
        buf = _io.BytesIO()
        np.save(buf, a, allow_pickle=False)
        atomic_write_bytes(path, buf.getvalue())
    elif e == ".npz":
        a = as_image_array(array, path)
        key = opts.pop("key", "depth" if a.ndim == 2 else "normals")
        compressed = opts.pop("compressed", True)
        no_opts(path, opts)
        if not isinstance(key, str) or not key.isidentifier():
            raise ValueError(f"cannot write {os.fspath(path)}: npz key must be an identifier, "
                             f"got {key!r}")
        buf = _io.BytesIO()
        (np.savez_compressed if compressed else np.savez)(buf, **{key: a})
        atomic_write_bytes(path, buf.getvalue())
    elif e == ".pfm":
        from .pfm import write_pfm
        no_opts(path, opts)
        write_pfm(path, array)
    elif e == ".exr":
        from .exr import write_exr
        write_exr(path, array, **opts)
    elif e == ".png":
        from .png import write_depth_png, write_png_image
        a = np.asarray(array)
        if a.dtype.kind == "f":
            write_depth_png(path, a, **opts)
        else:
            metadata = opts.pop("metadata", None)
            no_opts(path, opts)
            write_png_image(path, a, metadata)
    elif e in TIFF_EXTENSIONS:
        from .tiff import write_tiff
        no_opts(path, opts)
        write_tiff(path, array)
    else:
        raise unsupported(path)


def read_metadata(path) -> dict:
    """String metadata stored in a ``.png`` (text chunks) or ``.exr`` (string header
    attributes) file; ``{}`` for formats without metadata.

    Returns
    -------
    dict of str to str
    """
    e = ext(path)
    if e == ".png":
        from .png import read_png
        return read_png(path)[1]
    if e == ".exr":
        from .exr import exr_header
        return {k: v for k, v in exr_header(path).items() if isinstance(v, str)}
    if e in IMAGE_EXTENSIONS:
        check_exists(path, "image")
        return {}
    raise unsupported(path)


def read_npy(path) -> np.ndarray:
    path = os.fspath(path)
    data = read_bytes(path, "image")
    if not data.startswith(_NPY_MAGIC):
        raise ValueError(f"cannot read {path}: not a .npy file (bad magic bytes)")
    fp = _io.BytesIO(data)
    try:
        with warnings.catch_warnings():
            # numpy warns about headers it has to repair (Python 2 files, odd escapes);
            # they load or fail all the same, and the warning would reach the user's terminal
            warnings.simplefilter("ignore")
            a = _load_npy(fp, len(data))
    except Exception as exc:  # ValueError (truncated, object dtype), EOFError, ...
        raise ValueError(f"cannot read {path}: malformed or truncated .npy file ({exc})") \
            from None
    return check_read_array(a, path, "image")


def _load_npy(fp, size):
    """``np.load`` of an in-memory ``.npy`` of ``size`` bytes, after checking that the data
    its header declares is there: a damaged header may declare a huge array, which
    ``np.load`` would allocate before it notices the data is missing."""
    fmt = np.lib.format
    version = fmt.read_magic(fp)
    header = {(1, 0): fmt.read_array_header_1_0, (2, 0): fmt.read_array_header_2_0}
    shape, _, dtype = header[version](fp) if version in header else ((0,), 0, np.dtype("u1"))
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if need > size - fp.tell():
        raise ValueError(f"the header declares {shape} {dtype} ({need:,} bytes), the file "
                         f"holds {size - fp.tell():,}")
    fp.seek(0)
    return np.load(fp, allow_pickle=False)


@contextlib.contextmanager
def open_npz(path, what: str = "image"):
    """The members of a ``.npz`` file, opened lazily (``np.load``), as a context manager;
    a ValueError naming the file when it is not a zip archive."""
    path = os.fspath(path)
    check_exists(path, what)
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise ValueError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    with f:
        if f.read(4) not in (b"PK\x03\x04", b"PK\x05\x06"):
            raise ValueError(f"cannot read {what} {path}: not a valid .npz file (not a zip "
                             "archive)")
        f.seek(0)
        try:
            z = np.load(f, allow_pickle=False)
        except Exception as exc:  # BadZipFile, ValueError, ...
            raise ValueError(f"cannot read {what} {path}: not a valid .npz file (a damaged or "
                             f"truncated zip archive: {exc})") from None
        with z:
            yield z


def npz_member(z, name, path):
    """One member of an open ``.npz``, decompressed; a ValueError naming the file and the
    member when it is unreadable."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # as in read_npy
            a = z[name]
    except Exception as exc:  # BadZipFile, zlib.error, ValueError, EOFError, ...
        raise ValueError(f"cannot read {os.fspath(path)}: member {name!r} is malformed or "
                         f"truncated ({exc})") from None
    if not isinstance(a, np.ndarray):  # np.load hands back the raw bytes of a non-.npy member
        raise ValueError(f"cannot read {os.fspath(path)}: member {name!r} is not a NumPy "
                         "array")
    return a


def read_npz(path, key=None, prefer=("depth", "ao")) -> np.ndarray:
    path = os.fspath(path)
    with open_npz(path) as z:
        names = list(z.files)
        if key is not None:
            if key not in names:
                raise ValueError(f"cannot read {path}: no array {key!r} in the .npz (arrays: "
                                 f"{', '.join(names) or 'none'})")
            name = key
        else:
            name = next((k for k in prefer if k in names), None)
            if name is None:
                if len(names) != 1:
                    raise ValueError(f"cannot read {path}: .npz holds {len(names)} arrays "
                                     f"({', '.join(names) or 'none'}) and none is named "
                                     f"{' or '.join(map(repr, prefer))}; in Python pass key=, or "
                                     "store one array per file")
                name = names[0]
        a = npz_member(z, name, path)
    return check_read_array(a, path, "image")
