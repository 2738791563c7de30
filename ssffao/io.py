"""Image, depth and camera file formats.

Everything ssffao reads or writes from disk, other than the G-buffer ``.npz`` of
:mod:`ssffao.gbuffer`, goes through this module. Conventions are those of
:mod:`ssffao.camera`: linear depth ``d = -z_view > 0`` with ``+inf`` for sky, row 0 is
the **top** row of the image, and a buffer includes its guard band (``gx`` columns and
``gy`` rows on each side); AO results are float32 visibility in ``[0, 1]`` of the inner
size ``(H - 2 gy) x (W - 2 gx)``.

Every reader raises :class:`FileNotFoundError` for a missing file and :class:`ValueError`
naming the file and the problem for an unreadable or malformed one (never a bare
exception from the underlying library). Every writer is atomic: it writes a temporary
file (``.<name>.<random>.tmp``) in the destination folder, flushes it to disk, then
renames it over the destination with :func:`os.replace`, so readers never see a
half-written file and a failed write leaves nothing behind.

Image formats
-------------
:func:`read_image` / :func:`write_image` dispatch on the (case-insensitive) extension;
arrays are ``(H, W)`` scalars (depth, AO) or ``(H, W, 3)`` vectors (normals):

``.npy``
    Any real dtype, stored as is (``allow_pickle=False``).
``.npz``
    One array. Written under ``key`` (default ``"depth"`` for 2-D arrays and
    ``"normals"`` for 3-D ones). Read: ``key`` if given, else ``"depth"``, else
    ``"ao"``, else the only array in the file.
``.pfm``
    Portable float map, own implementation: ``Pf`` (grey) or ``PF`` (RGB) header,
    ``W H``, scale (negative = little-endian, written as ``-1.0``; its magnitude is
    ignored on read), then float32 rows stored **bottom to top**; the reader and writer
    flip rows, so row 0 stays the top row. Values, including ``inf`` and NaN payloads,
    are preserved bit-exactly as float32 (wider inputs are rounded to float32).
``.exr``
    OpenEXR through the ``OpenEXR`` package (v3 API), single part, scanline, lossless
    compression (``compression="zip"`` default; ``"none"``, ``"rle"``, ``"zips"``,
    ``"piz"``). 2-D arrays go to one channel ``"Y"``, ``(H, W, 3)`` arrays to channels
    ``"R"``, ``"G"``, ``"B"``. Stored as float32, or float16 with ``half=True`` (finite
    values beyond the float16 range are refused rather than silently turned into sky).
    ``inf`` and NaN are preserved. On read a file with ``"Y"``, with ``"R"``, ``"G"``,
    ``"B"``, or with exactly one channel of any name is accepted (or pass
    ``channel=``); the stored dtype (float32, float16 or uint32) is returned.
    ``metadata={"name": "text"}`` adds string header attributes
    (see :func:`read_metadata`).
``.png``
    Read: a PNG written by :func:`write_depth_png` is decoded to float64 linear depth,
    one written by :func:`write_ao_png` to float32 visibility; any other 8/16-bit grey or
    8-bit RGB PNG comes back as its raw ``uint8`` / ``uint16`` values. Write: ``uint8``
    or ``uint16`` 2-D arrays (and ``uint8`` ``(H, W, 3)``) are stored as is, float 2-D
    arrays as 16-bit depth (:func:`write_depth_png`, the options are passed on).
    16-bit colour PNGs are not supported (Pillow cannot write them and reads them as
    8-bit).

16-bit PNG depth encoding
-------------------------
:func:`write_depth_png` stores depth as 16-bit grey codes: ``0`` is sky (``+inf``),
finite depth maps to ``1 .. 65535`` (``N = 65534`` steps) between ``near`` and ``far``
(defaults: the minimum and maximum finite depth):

* ``encoding="linear"``: ``code = 1 + round(N (d - near) / (far - near))``, decoded as
  ``d = near + (code - 1) (far - near) / N``. Absolute error at most
  ``(far - near) / (2 N)``.
* ``encoding="inverse"``: linear in ``1/d`` (more precision near the camera, like a
  hardware depth buffer): ``code = 1 + round(N (1/near - 1/d) / (1/near - 1/far))``,
  decoded as ``d = 1 / (1/near - (code - 1) (1/near - 1/far) / N)``. The error in
  ``1/d`` is at most ``(1/near - 1/far) / (2 N)``, i.e. about
  ``d^2 (1/near - 1/far) / (2 N)`` in depth.

The PNG stores how to decode it in ``tEXt`` chunks: ``ssffao:kind`` = ``depth``,
``ssffao:encoding`` = ``linear`` | ``inverse``, ``ssffao:near`` and ``ssffao:far``
(Python ``repr`` of the float64 values, so they round-trip exactly), ``ssffao:sky`` =
``0``, plus a human-readable ``Description``. :func:`read_depth_png` decodes with them;
a PNG without them is an error unless the caller passes ``encoding``, ``near`` and
``far``. :func:`write_ao_png` stores visibility as ``round(v (2^bits - 1))``
(``bits=8`` default, or 16) with ``ssffao:kind`` = ``ao``.

Camera JSON
-----------
:func:`read_camera_json` / :func:`write_camera_json`. A JSON object with:

``"type"`` (required)
    ``"perspective"`` or ``"orthographic"``.

Exactly one camera form:

* intrinsics of the **whole buffer** (guard band included), in pixels:
  ``"fx", "fy", "cx", "cy"`` (perspective) or ``"sx", "sy", "cx", "cy"``
  (orthographic, view-space units per pixel), with optional ``"width", "height"`` of
  the whole buffer;
* field of view of the **inner** image: perspective ``"vfov_deg"`` (optional
  ``"hfov_deg"``, else square pixels) with ``"width", "height"`` of the inner image
  (:meth:`PerspectiveCamera.from_fov`); orthographic ``"view_height"`` (view-space
  height spanned by the inner image, square pixels) with inner ``"width", "height"``
  (:meth:`OrthographicCamera.from_extent`); the principal point is the centre of the
  inner image;
* ``"projection"``: 16 numbers, row-major, of an OpenGL-style 4x4 projection matrix
  (column-vector convention, ``clip = P @ (x, y, z, 1)``; a nested 4x4 list is also
  accepted) with ``"width", "height"`` of the **whole buffer**
  (:func:`camera_from_projection`); its last row must match ``"type"``.

Optional:

``"guard": [gx, gy]``
    Guard band columns / rows per side (non-negative integers; default ``[0, 0]``).
``"guard_fraction": f``
    Alternative to ``"guard"``: guard per side as a fraction ``f >= 0`` of the inner
    size, rounded half up: ``gx = floor(f w + 1/2)``, ``gy = floor(f h + 1/2)``. In the
    field-of-view forms ``w, h`` are the given inner ``width, height``; in the
    intrinsics and projection forms, whose ``width, height`` are the whole buffer
    ``W, H``, the inner size is taken as ``w = W / (1 + 2 f)`` (and likewise ``h``).
    Needs ``"width"`` and ``"height"``.
``"depth"``
    How depth images that go with this camera are stored: ``"linear"`` (default,
    ``d = -z_view``), ``"ray_length"`` (distance along the pixel's ray),
    ``"gl_window"`` (OpenGL window depth in ``[0, 1]``) or ``"ndc"`` (NDC depth of the
    projection matrix). ``"gl_window"`` and ``"ndc"`` need the ``"projection"`` form.
``"background"``
    A stored depth value that marks sky (e.g. ``1.0`` window depth of a finite far
    plane, or ``0`` in a linear depth render); such pixels become ``+inf``.

Keys starting with ``"_"`` are comments and ignored; any other key is an error, as are
missing keys, non-finite or non-positive values, non-integer sizes, duplicate keys and
conflicting forms (e.g. both ``"fx"`` and ``"vfov_deg"``). Each raises a
:class:`ValueError` naming the key and the file.

Example (a 640 x 480 image rendered with a 16-pixel guard band, 60 degree vertical
field of view; the depth images are 672 x 512)::

    {
      "type": "perspective",
      "vfov_deg": 60.0,
      "width": 640,
      "height": 480,
      "guard": [16, 16],
      "depth": "linear"
    }

The same camera in intrinsics form (as :func:`write_camera_json` writes it)::

    {"type": "perspective", "fx": 415.69219381653056, "fy": 415.69219381653056,
     "cx": 336.0, "cy": 256.0, "width": 672, "height": 512, "guard": [16, 16],
     "depth": "linear"}

:func:`read_camera_json` returns ``{"camera": Camera, "gx": int, "gy": int,
"size": (W, H) or None, "projection": 4x4 ndarray or None, "depth_kind": str,
"background": float or None}`` where ``size`` is always the whole buffer (guard band
included), i.e. the shape a depth image for this camera must have.
"""

from __future__ import annotations

import contextlib
import io as _io
import json
import math
import os
import re
import struct
import tempfile
import zlib

import numpy as np

from .camera import (
    Camera,
    OrthographicCamera,
    PerspectiveCamera,
    camera_from_projection,
    linear_depth_from_ndc,
    linear_depth_from_ray_length,
    linear_depth_from_window,
)
from .gbuffer import GBuffer

__all__ = [
    "IMAGE_EXTENSIONS",
    "atomic_write_bytes",
    "atomic_write_text",
    "DEPTH_KINDS",
    "read_image",
    "write_image",
    "read_metadata",
    "read_pfm",
    "write_pfm",
    "read_exr",
    "write_exr",
    "read_depth_png",
    "write_depth_png",
    "read_ao_png",
    "write_ao_png",
    "read_camera_json",
    "write_camera_json",
    "gbuffer_from_depth_image",
    "save_ao",
    "load_ao",
]

IMAGE_EXTENSIONS = (".npy", ".npz", ".pfm", ".exr", ".png")
DEPTH_KINDS = ("linear", "ray_length", "gl_window", "ndc")
PNG_DEPTH_ENCODINGS = ("linear", "inverse")

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_NPY_MAGIC = b"\x93NUMPY"
_DEPTH_STEPS = 65534  # finite depth codes 1 .. 65535

# umask, read once (os.umask can only be read by setting it); temporary files from
# mkstemp are 0600, the renamed result should get the usual permissions.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


# -- helpers ------------------------------------------------------------------------

def _ext(path) -> str:
    return os.path.splitext(os.fspath(path))[1].lower()


def _read_bytes(path, what: str) -> bytes:
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            return f.read()
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise ValueError(f"cannot read {what} {path}: it is a directory") from None
    except OSError as exc:
        raise ValueError(f"cannot read {what} {path}: {exc.strerror or exc}") from None


def _check_exists(path, what: str) -> str:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{what} not found: {path}")
    if os.path.isdir(path):
        raise ValueError(f"cannot read {what} {path}: it is a directory")
    return path


@contextlib.contextmanager
def _atomic_target(path):
    """Yield a temporary path next to ``path``; on success rename it over ``path``."""
    path = os.fspath(path)
    if not path or os.path.basename(path) == "":
        raise ValueError(f"cannot write {path!r}: not a file name")
    directory = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)[:100]}.",
                                   suffix=".tmp")
    except FileNotFoundError:
        raise FileNotFoundError(f"cannot write {path}: folder {directory} does not exist") \
            from None
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, usual permissions,
    rename)."""
    with _atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


_write_bytes = atomic_write_bytes


def _as_image_array(array, path, *, what="image") -> np.ndarray:
    a = np.asarray(array)
    if a.dtype == object or a.dtype.kind not in "biuf":
        raise TypeError(f"cannot write {what} {os.fspath(path)}: array must be real-valued, "
                        f"got dtype {a.dtype}")
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
        raise ValueError(f"cannot write {what} {os.fspath(path)}: array must be (H, W) or "
                         f"(H, W, 3), got shape {a.shape}")
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"cannot write {what} {os.fspath(path)}: array is empty "
                         f"(shape {a.shape})")
    return a


def _check_read_array(a, path, what) -> np.ndarray:
    if a.dtype == object or a.dtype.kind not in "biuf":
        raise ValueError(f"invalid {what} {path}: array has dtype {a.dtype}, expected real "
                         "numbers")
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
        raise ValueError(f"invalid {what} {path}: expected an (H, W) or (H, W, 3) array, got "
                         f"shape {a.shape}")
    return a


def _unsupported(path):
    return ValueError(f"unsupported image format {_ext(path) or '(no extension)'!r} for "
                      f"{os.fspath(path)}; supported: {', '.join(IMAGE_EXTENSIONS)}")


# -- generic dispatch ---------------------------------------------------------------

def read_image(path, *, key: str | None = None, channel: str | None = None) -> np.ndarray:
    """Read an image file, dispatching on its extension.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.npy``, ``.npz``, ``.pfm``, ``.exr`` or ``.png`` file.
    key : str, optional
        ``.npz`` only: the array to read (default ``"depth"``, else ``"ao"``, else the
        only array).
    channel : str, optional
        ``.exr`` only: the channel to read (default ``"Y"``, else ``R, G, B``, else the
        only channel).

    Returns
    -------
    ndarray of shape (H, W) or (H, W, 3)
        Row 0 is the top row. See the module docstring for the dtype of each format;
        a ``.png`` written by :func:`write_depth_png` / :func:`write_ao_png` is decoded.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Unsupported extension, or the file is unreadable or malformed.
    """
    ext = _ext(path)
    if ext == ".npy":
        return _read_npy(path)
    if ext == ".npz":
        return _read_npz(path, key)
    if ext == ".pfm":
        return read_pfm(path)
    if ext == ".exr":
        return read_exr(path, channel=channel)
    if ext == ".png":
        return _read_png_any(path)
    raise _unsupported(path)


def write_image(path, array, **opts) -> None:
    """Write an image file atomically, dispatching on its extension.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; ``.npy``, ``.npz``, ``.pfm``, ``.exr`` or ``.png``.
    array : array_like of shape (H, W) or (H, W, 3)
        Row 0 is the top row.
    **opts
        Format options: ``.npz``: ``key``, ``compressed=True``; ``.exr``: ``half``,
        ``compression``, ``metadata`` (:func:`write_exr`); ``.png``: float arrays go
        through :func:`write_depth_png` (``encoding``, ``near``, ``far``,
        ``metadata``), ``uint8``/``uint16`` arrays are stored raw (``metadata``).

    Raises
    ------
    TypeError, ValueError
        The array does not suit the format, or an option is unknown.
    """
    ext = _ext(path)
    if ext == ".npy":
        _no_opts(path, opts)
        a = _as_image_array(array, path)
        buf = _io.BytesIO()
        np.save(buf, a, allow_pickle=False)
        _write_bytes(path, buf.getvalue())
    elif ext == ".npz":
        a = _as_image_array(array, path)
        key = opts.pop("key", "depth" if a.ndim == 2 else "normals")
        compressed = opts.pop("compressed", True)
        _no_opts(path, opts)
        if not isinstance(key, str) or not key.isidentifier():
            raise ValueError(f"cannot write {os.fspath(path)}: npz key must be an identifier, "
                             f"got {key!r}")
        buf = _io.BytesIO()
        (np.savez_compressed if compressed else np.savez)(buf, **{key: a})
        _write_bytes(path, buf.getvalue())
    elif ext == ".pfm":
        _no_opts(path, opts)
        write_pfm(path, array)
    elif ext == ".exr":
        write_exr(path, array, **opts)
    elif ext == ".png":
        a = np.asarray(array)
        if a.dtype.kind == "f":
            write_depth_png(path, a, **opts)
        else:
            metadata = opts.pop("metadata", None)
            _no_opts(path, opts)
            _write_png_raw(path, a, metadata)
    else:
        raise _unsupported(path)


def _no_opts(path, opts):
    if opts:
        raise TypeError(f"unknown option(s) {', '.join(sorted(opts))} for writing "
                        f"{os.fspath(path)}")


def read_metadata(path) -> dict:
    """String metadata stored in a ``.png`` (text chunks) or ``.exr`` (string header
    attributes) file; ``{}`` for formats without metadata.

    Returns
    -------
    dict of str to str
    """
    ext = _ext(path)
    if ext == ".png":
        return dict(_parse_png(path)[1])
    if ext == ".exr":
        header = _open_exr(path, header_only=True)
        return {k: v for k, v in header.items() if isinstance(v, str)}
    if ext in IMAGE_EXTENSIONS:
        _check_exists(path, "image")
        return {}
    raise _unsupported(path)


# -- npy / npz ------------------------------------------------------------------------

def _read_npy(path) -> np.ndarray:
    path = os.fspath(path)
    data = _read_bytes(path, "image")
    if not data.startswith(_NPY_MAGIC):
        raise ValueError(f"cannot read {path}: not a .npy file (bad magic bytes)")
    try:
        a = np.load(_io.BytesIO(data), allow_pickle=False)
    except Exception as exc:  # ValueError (truncated, object dtype), EOFError, ...
        raise ValueError(f"cannot read {path}: malformed or truncated .npy file ({exc})") \
            from None
    return _check_read_array(a, path, "image")


def _read_npz(path, key=None, prefer=("depth", "ao")) -> np.ndarray:
    path = os.fspath(path)
    data = _read_bytes(path, "image")
    if not data.startswith((b"PK\x03\x04", b"PK\x05\x06")):
        raise ValueError(f"cannot read {path}: not a .npz file (not a zip archive)")
    names = []
    try:
        with np.load(_io.BytesIO(data), allow_pickle=False) as z:
            names = list(z.files)
            if key is not None:
                if key not in names:
                    raise KeyError(key)
                name = key
            else:
                name = next((k for k in prefer if k in names), None)
                if name is None:
                    if len(names) != 1:
                        raise LookupError(names)
                    name = names[0]
            a = z[name]
    except KeyError:
        raise ValueError(f"cannot read {path}: no array {key!r} in the .npz (arrays: "
                         f"{', '.join(names) or 'none'})") from None
    except LookupError:
        raise ValueError(f"cannot read {path}: .npz holds {len(names)} arrays "
                         f"({', '.join(names) or 'none'}) and none is named "
                         f"{' or '.join(map(repr, prefer))}; pass key=") from None
    except Exception as exc:  # BadZipFile, zlib.error, ValueError, EOFError, ...
        raise ValueError(f"cannot read {path}: malformed or truncated .npz file ({exc})") \
            from None
    return _check_read_array(a, path, "image")


# -- PFM --------------------------------------------------------------------------------

_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d+)\s+(\d+)\s+(\S+)\s")


def read_pfm(path) -> np.ndarray:
    """Read a portable float map (``Pf`` grey or ``PF`` RGB, either byte order).

    Returns
    -------
    ndarray of float32, shape (H, W) or (H, W, 3)
        Row 0 is the top row (PFM stores rows bottom to top); values bit-exact.
    """
    path = os.fspath(path)
    data = _read_bytes(path, "PFM file")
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
    a = _as_image_array(array, path, what="PFM file")
    if a.dtype.kind != "f":
        raise TypeError(f"cannot write PFM file {os.fspath(path)}: array must be floating "
                        f"point, got dtype {a.dtype}")
    h, w = a.shape[:2]
    header = b"%s\n%d %d\n-1.0\n" % (b"PF" if a.ndim == 3 else b"Pf", w, h)
    with np.errstate(over="ignore"):
        body = np.ascontiguousarray(a[::-1], dtype="<f4").tobytes()
    _write_bytes(path, header + body)


# -- EXR --------------------------------------------------------------------------------

_EXR_COMPRESSION = {
    "none": "NO_COMPRESSION",
    "rle": "RLE_COMPRESSION",
    "zips": "ZIPS_COMPRESSION",
    "zip": "ZIP_COMPRESSION",
    "piz": "PIZ_COMPRESSION",
}


def _openexr(path):
    try:
        import OpenEXR
    except ImportError as exc:  # pragma: no cover - OpenEXR is installed in the project
        raise ValueError(f"cannot handle {os.fspath(path)}: the OpenEXR package is not "
                         f"available ({exc}); install 'OpenEXR>=3.3'") from None
    return OpenEXR


def _open_exr(path, *, header_only=False):
    """Return the first part's header (header_only) or (header, channels) of an EXR."""
    OpenEXR = _openexr(path)
    path = _check_exists(path, "EXR file")
    # OpenEXR reports pixel-data failures with a print() on stdout (and the C library
    # on stderr) and returns a File with no parts: capture the message, raise our own.
    captured = _io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            f = OpenEXR.File(path, separate_channels=True, header_only=header_only)
        with f:
            if len(f.parts) == 0:
                raise RuntimeError(captured.getvalue().strip().removeprefix("Warning: ")
                                   or "no readable part")
            part = f.parts[0]
            header = dict(part.header)
            channels = None if header_only else dict(part.channels)
    except Exception as exc:
        raise ValueError(f"cannot read EXR file {path}: malformed or truncated file ({exc})") \
            from None
    return header if header_only else (header, channels)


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
    _, channels = _open_exr(path)
    names = sorted(channels)

    def pixels(name):
        ch = channels[name]
        if getattr(ch, "xSampling", 1) != 1 or getattr(ch, "ySampling", 1) != 1:
            raise ValueError(f"cannot read EXR file {path}: channel {name!r} is subsampled, "
                             "which is not supported")
        return np.array(ch.pixels)

    if channel is not None:
        if channel not in channels:
            raise ValueError(f"cannot read EXR file {path}: no channel {channel!r} (channels: "
                             f"{', '.join(names)})")
        a = pixels(channel)
    elif "Y" in channels:
        a = pixels("Y")
    elif {"R", "G", "B"} <= set(channels):
        a = np.stack([pixels(c) for c in "RGB"], axis=-1)
    elif len(channels) == 1:
        a = pixels(names[0])
    else:
        raise ValueError(f"cannot read EXR file {path}: channels {', '.join(names)} include "
                         "neither 'Y' nor 'R', 'G', 'B'; pass channel=")
    if a.ndim not in (2, 3):
        raise ValueError(f"cannot read EXR file {path}: unexpected pixel array shape "
                         f"{a.shape}")
    return a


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
    a = _as_image_array(array, path, what="EXR file")
    if a.dtype.kind != "f":
        raise TypeError(f"cannot write EXR file {os.fspath(path)}: array must be floating "
                        f"point, got dtype {a.dtype}")
    if compression not in _EXR_COMPRESSION:
        raise ValueError(f"cannot write EXR file {os.fspath(path)}: compression must be one "
                         f"of {', '.join(_EXR_COMPRESSION)}, got {compression!r}")
    dtype = np.float16 if half else np.float32
    with np.errstate(over="ignore"):
        stored = a.astype(dtype)
    if half:
        overflow = np.isinf(stored) & np.isfinite(a)
        if overflow.any():
            raise ValueError(f"cannot write EXR file {os.fspath(path)} as half: "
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
            raise TypeError(f"cannot write EXR file {os.fspath(path)}: metadata must map "
                            f"non-empty str to str, got {k!r}: {v!r}")
        if k in header or k in ("channels", "dataWindow", "displayWindow", "lineOrder",
                                "pixelAspectRatio", "screenWindowCenter",
                                "screenWindowWidth"):
            raise ValueError(f"cannot write EXR file {os.fspath(path)}: metadata key {k!r} "
                             "is a reserved EXR attribute")
        header[k] = v
    with _atomic_target(path) as tmp:
        try:
            with OpenEXR.File(header, channels) as f:
                f.write(tmp)
        except Exception as exc:
            raise ValueError(f"cannot write EXR file {os.fspath(path)}: {exc}") from None


# -- PNG ----------------------------------------------------------------------------------

def _parse_png(path):
    """Check a PNG's chunk structure and CRCs; return (bytes, text, (bitdepth, colortype))."""
    path = os.fspath(path)
    data = _read_bytes(path, "PNG file")
    if not data.startswith(_PNG_SIGNATURE):
        raise ValueError(f"cannot read {path}: not a PNG file (bad signature)")
    pos, ihdr, text, iend = len(_PNG_SIGNATURE), None, {}, False
    while pos < len(data):
        if pos + 8 > len(data):
            break
        length, ctype = struct.unpack(">I4s", data[pos:pos + 8])
        end = pos + 12 + length
        if end > len(data):
            break
        body = data[pos + 8:end - 4]
        if zlib.crc32(data[pos + 4:end - 4]) != struct.unpack(">I", data[end - 4:end])[0]:
            raise ValueError(f"cannot read {path}: corrupt PNG file (CRC mismatch in chunk "
                             f"{ctype.decode('latin-1')!r} at byte {pos})")
        if ctype == b"IHDR":
            if length != 13:
                raise ValueError(f"cannot read {path}: corrupt PNG file (bad IHDR chunk)")
            ihdr = (body[8], body[9])
        elif ctype == b"tEXt" and b"\0" in body:
            k, v = body.split(b"\0", 1)
            text[k.decode("latin-1")] = v.decode("latin-1")
        elif ctype == b"IEND":
            iend = True
            break
        pos = end
    if not iend:
        raise ValueError(f"cannot read {path}: truncated PNG file (no IEND chunk; the file "
                         f"ends at byte {len(data)})")
    if ihdr is None:
        raise ValueError(f"cannot read {path}: corrupt PNG file (no IHDR chunk)")
    return data, text, ihdr


def _decode_png(path, data) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(_io.BytesIO(data), formats=["PNG"]) as im:
            im.load()
            a = np.array(im)
    except Exception as exc:  # UnidentifiedImageError, OSError, zlib errors, ...
        raise ValueError(f"cannot read {os.fspath(path)}: malformed PNG file ({exc})") \
            from None
    return a


def _read_png_grey(path, what):
    """(codes as uint8/uint16 2-D array, text, bits) of a grey 8/16-bit PNG."""
    path = os.fspath(path)
    data, text, (bits, ctype) = _parse_png(path)
    if ctype != 0 or bits not in (8, 16):
        raise ValueError(f"cannot read {what} {path}: expected an 8- or 16-bit greyscale PNG, "
                         f"got colour type {ctype} with bit depth {bits}")
    a = _decode_png(path, data)
    if a.ndim != 2:
        raise ValueError(f"cannot read {what} {path}: decoded PNG has shape {a.shape}, "
                         "expected (H, W)")
    return a.astype(np.uint16 if bits == 16 else np.uint8), text, bits


def _read_png_any(path) -> np.ndarray:
    path = os.fspath(path)
    data, text, (bits, ctype) = _parse_png(path)
    kind = text.get("ssffao:kind")
    if kind == "depth":
        return read_depth_png(path)
    if kind == "ao":
        return read_ao_png(path)
    if ctype == 0 and bits in (8, 16):
        return _read_png_grey(path, "PNG file")[0]
    if ctype == 2 and bits == 8:
        a = _decode_png(path, data)
        if a.shape[-1:] == (3,):
            return a.astype(np.uint8)
    raise ValueError(f"cannot read {path}: unsupported PNG layout (colour type {ctype}, bit "
                     "depth "f"{bits}); expected 8/16-bit grey or 8-bit RGB")


def _png_info(path, text: dict):
    from PIL import PngImagePlugin

    info = PngImagePlugin.PngInfo()
    for k, v in text.items():
        if not isinstance(k, str) or not isinstance(v, str) or not (1 <= len(k) <= 79):
            raise TypeError(f"cannot write {os.fspath(path)}: PNG metadata must map keys of "
                            f"1 to 79 characters to str, got {k!r}: {v!r}")
        try:
            k.encode("latin-1")
            v.encode("latin-1")
        except UnicodeEncodeError:
            raise ValueError(f"cannot write {os.fspath(path)}: PNG text metadata must be "
                             f"Latin-1, got {k!r}: {v!r}") from None
        info.add_text(k, v)
    return info


def _write_png_codes(path, codes: np.ndarray, text: dict) -> None:
    from PIL import Image

    buf = _io.BytesIO()
    codes = np.ascontiguousarray(codes)
    if codes.dtype == np.uint16:
        im = Image.frombytes("I;16", (codes.shape[1], codes.shape[0]),
                             codes.astype("<u2").tobytes())
    else:
        im = Image.fromarray(codes)
    info = _png_info(path, text)
    try:
        im.save(buf, format="PNG", pnginfo=info)
    except Exception as exc:  # pragma: no cover - Pillow encoder failure
        raise ValueError(f"cannot write {os.fspath(path)}: PNG encoding failed ({exc})") \
            from None
    _write_bytes(path, buf.getvalue())


def _write_png_raw(path, a, metadata) -> None:
    a = _as_image_array(a, path, what="PNG file")
    ok = (a.ndim == 2 and a.dtype in (np.uint8, np.uint16)) or \
        (a.ndim == 3 and a.dtype == np.uint8)
    if not ok:
        raise TypeError(f"cannot write PNG file {os.fspath(path)}: raw PNG arrays must be "
                        f"uint8 or uint16 (H, W) or uint8 (H, W, 3), got {a.dtype} "
                        f"{a.shape}; float depth goes through write_depth_png, AO through "
                        "write_ao_png")
    _write_png_codes(path, a, dict(metadata or {}))


def _float_param(name, value, path):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: PNG depth {name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{path}: PNG depth {name} must be finite and positive, got {v}")
    return v


def _check_near_far(encoding, near, far, path):
    if encoding not in PNG_DEPTH_ENCODINGS:
        raise ValueError(f"{path}: PNG depth encoding must be 'linear' or 'inverse', got "
                         f"{encoding!r}")
    near = _float_param("near", near, path)
    far = _float_param("far", far, path)
    if far < near:
        raise ValueError(f"{path}: PNG depth far ({far}) must not be below near ({near})")
    return near, far


def write_depth_png(path, depth, *, encoding: str = "linear", near: float | None = None,
                    far: float | None = None, metadata: dict | None = None) -> None:
    """Write linear depth as a 16-bit greyscale PNG with its decoding stored inside.

    Sky (``+inf``) becomes code 0; finite depth maps to codes ``1 .. 65535``, linearly
    in ``d`` (``encoding="linear"``) or in ``1/d`` (``"inverse"``) between ``near`` and
    ``far`` (see the module docstring for the formulas and error bounds).

    Parameters
    ----------
    path : str or os.PathLike
    depth : array_like of shape (H, W)
        Linear depth, positive, ``+inf`` for sky; NaN, zero, negative values are errors.
    encoding : {"linear", "inverse"}
    near, far : float, optional
        The depth range; default the minimum / maximum finite depth. Depth outside
        ``[near, far]`` is an error.
    metadata : dict of str to str, optional
        Extra PNG text chunks.
    """
    spath = os.fspath(path)
    d = np.asarray(depth)
    if d.dtype.kind not in "iuf" or d.ndim != 2 or 0 in d.shape:
        raise ValueError(f"cannot write depth PNG {spath}: depth must be a non-empty real "
                         f"(H, W) array, got dtype {d.dtype} shape {d.shape}")
    d = d.astype(np.float64)
    if np.isnan(d).any():
        raise ValueError(f"cannot write depth PNG {spath}: depth contains "
                         f"{int(np.isnan(d).sum())} NaN values")
    if (d <= 0).any():
        raise ValueError(f"cannot write depth PNG {spath}: depth must be positive (+inf for "
                         f"sky); {int((d <= 0).sum())} values are <= 0 or -inf")
    finite = np.isfinite(d)
    lo = float(d[finite].min()) if finite.any() else 1.0
    hi = float(d[finite].max()) if finite.any() else lo
    near = lo if near is None else near
    far = hi if far is None else far
    near, far = _check_near_far(encoding, near, far, f"cannot write depth PNG {spath}")
    if finite.any() and (lo < near or hi > far):
        raise ValueError(f"cannot write depth PNG {spath}: finite depth spans [{lo}, {hi}], "
                         f"outside the encoding range near={near}, far={far}")
    codes = np.zeros(d.shape, np.uint16)
    df = d[finite]
    if far > near:
        if encoding == "linear":
            t = (df - near) / (far - near)
        else:
            t = (1 / near - 1 / df) / (1 / near - 1 / far)
        q = 1 + np.rint(np.clip(t, 0.0, 1.0) * _DEPTH_STEPS)
    else:
        q = np.ones(df.shape)
    codes[finite] = q.astype(np.uint16)
    if encoding == "linear":
        desc = (f"ssffao linear depth: code 0 = sky (+inf), else d = near + (code - 1) * "
                f"(far - near) / {_DEPTH_STEPS}")
    else:
        desc = (f"ssffao depth, linear in 1/d: code 0 = sky (+inf), else 1/d = 1/near - "
                f"(code - 1) * (1/near - 1/far) / {_DEPTH_STEPS}")
    text = dict(metadata or {})
    text.update({"ssffao:kind": "depth", "ssffao:encoding": encoding,
                 "ssffao:near": repr(near), "ssffao:far": repr(far), "ssffao:sky": "0",
                 "Description": desc, "Software": "ssffao"})
    _write_png_codes(path, codes, text)


def read_depth_png(path, *, encoding: str | None = None, near: float | None = None,
                   far: float | None = None) -> np.ndarray:
    """Read a 16-bit depth PNG written by :func:`write_depth_png`.

    Parameters
    ----------
    path : str or os.PathLike
    encoding, near, far : optional
        Override the values stored in the PNG; all three are needed for a PNG that
        does not store them.

    Returns
    -------
    ndarray of float64, shape (H, W)
        Linear depth, ``+inf`` where the code is 0 (sky).
    """
    spath = os.fspath(path)
    codes, text, bits = _read_png_grey(path, "depth PNG")
    if text.get("ssffao:kind", "depth") != "depth" and encoding is None:
        raise ValueError(f"cannot read depth PNG {spath}: it holds "
                         f"{text['ssffao:kind']!r}, not depth")
    if bits != 16:
        raise ValueError(f"cannot read depth PNG {spath}: expected a 16-bit PNG, got "
                         f"{bits}-bit")
    given = {"encoding": encoding, "near": near, "far": far}
    missing = []
    for k in given:
        if given[k] is None:
            if f"ssffao:{k}" in text:
                given[k] = text[f"ssffao:{k}"]
            else:
                missing.append(f"ssffao:{k}")
    if missing:
        raise ValueError(f"cannot read depth PNG {spath}: it does not store its depth encoding "
                         f"(missing text chunks {', '.join(missing)}); pass encoding=, near=, "
                         "far= explicitly")
    near_v, far_v = _check_near_far(given["encoding"], given["near"], given["far"],
                                    f"cannot read depth PNG {spath}")
    c = codes.astype(np.float64)
    t = (c - 1) / _DEPTH_STEPS
    if given["encoding"] == "linear":
        d = near_v + t * (far_v - near_v)
    else:
        d = 1 / (1 / near_v - t * (1 / near_v - 1 / far_v))
    return np.where(codes == 0, np.inf, d)


def write_ao_png(path, ao, *, bits: int = 8, metadata: dict | None = None) -> None:
    """Write AO visibility in ``[0, 1]`` as an 8- or 16-bit greyscale PNG (for viewing).

    Stored codes are ``round(v (2^bits - 1))``; values within ``1e-6`` outside
    ``[0, 1]`` are clipped, NaN or values further outside are errors.

    Parameters
    ----------
    path : str or os.PathLike
    ao : array_like of shape (H, W)
    bits : {8, 16}
    metadata : dict of str to str, optional
        Extra PNG text chunks.
    """
    if bits not in (8, 16) or isinstance(bits, bool):
        raise ValueError(f"cannot write AO PNG {os.fspath(path)}: bits must be 8 or 16, got "
                         f"{bits!r}")
    v = _check_ao(ao, f"cannot write AO PNG {os.fspath(path)}")
    scale = (1 << bits) - 1
    codes = np.rint(np.clip(v.astype(np.float64), 0, 1) * scale)
    codes = codes.astype(np.uint16 if bits == 16 else np.uint8)
    text = dict(metadata or {})
    text.update({"ssffao:kind": "ao", "ssffao:bits": str(bits),
                 "Description": f"ssffao ambient occlusion visibility = code / {scale}",
                 "Software": "ssffao"})
    _write_png_codes(path, codes, text)


def read_ao_png(path) -> np.ndarray:
    """Read an AO PNG: any 8/16-bit greyscale PNG, visibility = ``code / (2^bits - 1)``.

    Returns
    -------
    ndarray of float32, shape (H, W), values in [0, 1]
    """
    codes, text, bits = _read_png_grey(path, "AO PNG")
    if text.get("ssffao:kind", "ao") != "ao":
        raise ValueError(f"cannot read AO PNG {os.fspath(path)}: it holds "
                         f"{text['ssffao:kind']!r}, not AO")
    return (codes.astype(np.float64) / ((1 << bits) - 1)).astype(np.float32)


def _check_ao(ao, prefix) -> np.ndarray:
    a = np.asarray(ao)
    if a.dtype.kind not in "iuf" or a.ndim != 2 or 0 in a.shape:
        raise ValueError(f"{prefix}: AO must be a non-empty real (H, W) array, got dtype "
                         f"{a.dtype} shape {a.shape}")
    if a.dtype.kind != "f":
        a = a.astype(np.float64)
    if np.isnan(a).any():
        raise ValueError(f"{prefix}: AO contains {int(np.isnan(a).sum())} NaN values")
    bad = (a < -1e-6) | (a > 1 + 1e-6)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{prefix}: AO visibility must lie in [0, 1]; {int(bad.sum())} values "
                         f"do not (first {a[r, c]} at row {r}, column {c})")
    return a


# -- AO results ------------------------------------------------------------------------

def save_ao(path, ao, **opts) -> None:
    """Save an AO result (visibility in ``[0, 1]``) atomically.

    ``.npy`` / ``.npz`` (key ``"ao"``) / ``.pfm`` / ``.exr`` store float32 (``.exr``
    accepts ``half=True``); ``.png`` is an 8-bit preview (``bits=16`` for more).

    Parameters
    ----------
    path : str or os.PathLike
    ao : array_like of shape (H, W)
    **opts
        Format options (``bits`` for ``.png``; ``half``, ``compression``, ``metadata``
        for ``.exr``; ``compressed`` for ``.npz``).
    """
    ext = _ext(path)
    if ext not in IMAGE_EXTENSIONS:
        raise _unsupported(path)
    a = _check_ao(ao, f"cannot save AO {os.fspath(path)}")
    if ext == ".png":
        write_ao_png(path, a, **opts)
        return
    a = np.clip(a, 0, 1).astype(np.float32)
    if ext == ".npz":
        opts.setdefault("key", "ao")
    write_image(path, a, **opts)


def load_ao(path) -> np.ndarray:
    """Load an AO result saved by :func:`save_ao` (or any 2-D visibility image).

    Returns
    -------
    ndarray of float32, shape (H, W), values in [0, 1]
    """
    ext = _ext(path)
    spath = os.fspath(path)
    if ext == ".png":
        return read_ao_png(path)
    if ext == ".npz":
        a = _read_npz(path, None, prefer=("ao",))
    elif ext in IMAGE_EXTENSIONS:
        a = read_image(path)
    else:
        raise _unsupported(path)
    if a.ndim != 2:
        raise ValueError(f"invalid AO file {spath}: expected an (H, W) array, got shape "
                         f"{a.shape}")
    a = _check_ao(a, f"invalid AO file {spath}")
    return np.clip(a, 0, 1).astype(np.float32)


# -- camera JSON ---------------------------------------------------------------------

_FORMS = {
    "perspective": (("intrinsics", ("fx", "fy", "cx", "cy")),
                    ("field of view", ("vfov_deg", "hfov_deg")),
                    ("projection", ("projection",))),
    "orthographic": (("intrinsics", ("sx", "sy", "cx", "cy")),
                     ("extent", ("view_height",)),
                     ("projection", ("projection",))),
}
_OTHER_TYPE_KEYS = {"perspective": ("sx", "sy", "view_height"),
                    "orthographic": ("fx", "fy", "vfov_deg", "hfov_deg")}
_COMMON_KEYS = ("type", "width", "height", "guard", "guard_fraction", "depth", "background")
_ALL_KEYS = set(_COMMON_KEYS) | {k for forms in _FORMS.values() for _, ks in forms for k in ks}


class _JSONError(ValueError):
    pass


def _reject_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _JSONError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def read_camera_json(path) -> dict:
    """Read and validate a camera JSON file (schema in the module docstring).

    Returns
    -------
    dict
        ``camera`` (:class:`PerspectiveCamera` or :class:`OrthographicCamera`, whole
        buffer), ``gx``, ``gy`` (int), ``size`` (``(W, H)`` of the whole buffer or
        None), ``projection`` (4x4 float ndarray or None), ``depth_kind`` (str),
        ``background`` (float or None).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Invalid JSON or schema; the message names the file and the offending key.
    """
    spath = os.fspath(path)
    data = _read_bytes(path, "camera JSON")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"camera JSON {spath}: not UTF-8 text ({exc})") from None
    try:
        obj = json.loads(text, object_pairs_hook=_reject_duplicates)
    except _JSONError as exc:
        raise ValueError(f"camera JSON {spath}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"camera JSON {spath}: invalid JSON ({exc.msg} at line {exc.lineno}, "
                         f"column {exc.colno})") from None
    except RecursionError:
        raise ValueError(f"camera JSON {spath}: invalid JSON (nested too deeply)") from None
    try:
        return _camera_from_json(obj)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"camera JSON {spath}: {exc}") from None


def _camera_from_json(obj) -> dict:
    if not isinstance(obj, dict):
        raise ValueError(f"top level must be a JSON object, got {type(obj).__name__}")
    unknown = sorted(k for k in obj if k not in _ALL_KEYS and not k.startswith("_"))
    if unknown:
        raise ValueError(f"unknown key(s) {', '.join(map(repr, unknown))} (known: "
                         f"{', '.join(sorted(_ALL_KEYS))}; keys starting with '_' are "
                         "comments)")
    if "type" not in obj:
        raise ValueError("missing key 'type' ('perspective' or 'orthographic')")
    ctype = obj["type"]
    if not isinstance(ctype, str) or ctype not in _FORMS:
        raise ValueError(f"key 'type' must be 'perspective' or 'orthographic', got {ctype!r}")
    wrong = [k for k in _OTHER_TYPE_KEYS[ctype] if k in obj]
    if wrong:
        other = "orthographic" if ctype == "perspective" else "perspective"
        raise ValueError(f"key {wrong[0]!r} belongs to {other} cameras, but 'type' is "
                         f"{ctype!r}")

    present = [(name, [k for k in keys if k in obj]) for name, keys in _FORMS[ctype]]
    present = [(name, ks) for name, ks in present if ks]
    if len(present) > 1:
        (n1, k1), (n2, k2) = present[:2]
        raise ValueError(f"conflicting camera forms: {k1[0]!r} ({n1}) and {k2[0]!r} ({n2}); "
                         "give exactly one of intrinsics, "
                         f"{'field of view' if ctype == 'perspective' else 'extent'} or "
                         "projection")
    if not present:
        if ctype == "perspective":
            need = ("fx, fy, cx, cy; or vfov_deg, width, height; or projection, width, "
                    "height")
        else:
            need = ("sx, sy, cx, cy; or view_height, width, height; or projection, width, "
                    "height")
        raise ValueError(f"no camera given: need {need}")
    form = present[0][0]

    def number(key, *, positive=False):
        if key not in obj:
            raise ValueError(f"missing key {key!r}")
        v = obj[key]
        if not _is_number(v):
            raise ValueError(f"key {key!r} must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"key {key!r} must be finite, got {v}")
        if positive and v <= 0:
            raise ValueError(f"key {key!r} must be positive, got {v}")
        return v

    def integer(key, value, *, minimum):
        if not _is_number(value) or not math.isfinite(value) or int(value) != value:
            raise ValueError(f"key {key!r} must be an integer, got {value!r}")
        if value < minimum:
            raise ValueError(f"key {key!r} must be >= {minimum}, got {value!r}")
        return int(value)

    # sizes
    has_w, has_h = "width" in obj, "height" in obj
    if form != "intrinsics" or has_w or has_h:
        for k, has in (("width", has_w), ("height", has_h)):
            if not has:
                why = "with 'width'" if form == "intrinsics" else f"in the {form} form"
                raise ValueError(f"missing key {k!r} (needed {why})")
        width = integer("width", obj["width"], minimum=1)
        height = integer("height", obj["height"], minimum=1)
    else:
        width = height = None
    inner_given = form in ("field of view", "extent")

    # guard band
    if "guard" in obj and "guard_fraction" in obj:
        raise ValueError("conflicting keys 'guard' and 'guard_fraction'; give at most one")
    gx = gy = 0
    if "guard" in obj:
        g = obj["guard"]
        if not isinstance(g, list) or len(g) != 2:
            raise ValueError(f"key 'guard' must be a list [gx, gy] of two integers, got {g!r}")
        gx = integer("guard", g[0], minimum=0)
        gy = integer("guard", g[1], minimum=0)
    elif "guard_fraction" in obj:
        f = number("guard_fraction")
        if f < 0:
            raise ValueError(f"key 'guard_fraction' must be >= 0, got {f}")
        if width is None:
            raise ValueError("key 'guard_fraction' needs 'width' and 'height'")
        if inner_given:
            gx, gy = math.floor(f * width + 0.5), math.floor(f * height + 0.5)
        else:
            gx = math.floor(f * width / (1 + 2 * f) + 0.5)
            gy = math.floor(f * height / (1 + 2 * f) + 0.5)

    # camera
    projection = None
    if form == "intrinsics":
        if ctype == "perspective":
            camera = PerspectiveCamera(number("fx", positive=True), number("fy", positive=True),
                                       number("cx"), number("cy"))
        else:
            camera = OrthographicCamera(number("sx", positive=True),
                                        number("sy", positive=True), number("cx"),
                                        number("cy"))
    elif form == "field of view":
        vfov = number("vfov_deg", positive=True)
        if vfov >= 180:
            raise ValueError(f"key 'vfov_deg' must be below 180 degrees, got {vfov}")
        hfov = None
        if "hfov_deg" in obj:
            hfov = number("hfov_deg", positive=True)
            if hfov >= 180:
                raise ValueError(f"key 'hfov_deg' must be below 180 degrees, got {hfov}")
        camera = PerspectiveCamera.from_fov(vfov, width, height, gx=gx, gy=gy, hfov_deg=hfov)
    elif form == "extent":
        camera = OrthographicCamera.from_extent(number("view_height", positive=True), width,
                                                height, gx=gx, gy=gy)
    else:
        projection = _parse_matrix(obj["projection"])
        try:
            camera = camera_from_projection(projection, width, height)
        except ValueError as exc:
            raise ValueError(f"key 'projection': {exc}") from None
        kind = "perspective" if camera.is_perspective else "orthographic"
        if kind != ctype:
            raise ValueError(f"key 'projection' is an {kind} matrix, but 'type' is {ctype!r}")

    size = None
    if width is not None:
        size = (width + 2 * gx, height + 2 * gy) if inner_given else (width, height)
        if 2 * gx >= size[0] or 2 * gy >= size[1]:
            raise ValueError(f"guard band gx={gx}, gy={gy} leaves no inner pixels in a "
                             f"{size[0]} x {size[1]} buffer")

    depth_kind = obj.get("depth", "linear")
    if not isinstance(depth_kind, str) or depth_kind not in DEPTH_KINDS:
        raise ValueError(f"key 'depth' must be one of {', '.join(map(repr, DEPTH_KINDS))}, "
                         f"got {depth_kind!r}")
    if depth_kind in ("gl_window", "ndc") and projection is None:
        raise ValueError(f"key 'depth' = {depth_kind!r} needs the 'projection' camera form "
                         "(the matrix decodes the depth)")
    background = number("background") if "background" in obj else None
    return {"camera": camera, "gx": gx, "gy": gy, "size": size, "projection": projection,
            "depth_kind": depth_kind, "background": background}


def _parse_matrix(value) -> np.ndarray:
    flat = value
    if isinstance(value, list) and len(value) == 4 and all(isinstance(r, list) for r in value):
        flat = [x for r in value for x in r]
    if not isinstance(flat, list) or len(flat) != 16:
        raise ValueError("key 'projection' must be a list of 16 numbers (row-major 4x4 "
                         f"matrix), got {value!r}")
    for x in flat:
        if not _is_number(x) or not math.isfinite(x):
            raise ValueError(f"key 'projection' must hold 16 finite numbers, got {x!r}")
    return np.array(flat, dtype=np.float64).reshape(4, 4)


def write_camera_json(path, camera: Camera, *, gx: int = 0, gy: int = 0, size=None,
                      projection=None, depth_kind: str = "linear",
                      background: float | None = None) -> None:
    """Write a camera JSON file atomically (read back by :func:`read_camera_json`).

    Without ``projection`` the intrinsics form is written; with it the projection form
    (``camera`` must then match the matrix).

    Parameters
    ----------
    path : str or os.PathLike
    camera : PerspectiveCamera or OrthographicCamera
        Intrinsics of the whole buffer, guard band included.
    gx, gy : int
        Guard band per side.
    size : (W, H), optional
        Whole-buffer size (needed with ``projection``).
    projection : array_like of shape (4, 4), optional
        OpenGL-style projection matrix (needed for ``depth_kind`` ``"gl_window"`` or
        ``"ndc"``).
    depth_kind : {"linear", "ray_length", "gl_window", "ndc"}
    background : float, optional
        Stored depth value that marks sky.
    """
    spath = os.fspath(path)
    if not isinstance(camera, Camera):
        raise TypeError(f"cannot write camera JSON {spath}: camera must be a "
                        f"PerspectiveCamera or OrthographicCamera, got {type(camera).__name__}")
    def as_int(name, v):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer, float)) \
                or not math.isfinite(v) or int(v) != v:
            raise ValueError(f"cannot write camera JSON {spath}: {name} must be an integer, "
                             f"got {v!r}")
        return int(v)

    gx, gy = as_int("gx", gx), as_int("gy", gy)
    obj = {"type": "perspective" if camera.is_perspective else "orthographic"}
    if projection is not None:
        p = np.asarray(projection, dtype=np.float64)
        if p.shape != (4, 4) or not np.all(np.isfinite(p)):
            raise ValueError(f"cannot write camera JSON {spath}: projection must be a finite "
                             f"4x4 matrix, got shape {p.shape}")
        if size is None:
            raise ValueError(f"cannot write camera JSON {spath}: projection needs size=(W, H)")
        obj["projection"] = [float(x) for x in p.ravel()]
    else:
        obj.update({k: float(v) for k, v in camera.to_dict().items()})
    if size is not None:
        try:
            w, h = size
        except (TypeError, ValueError):
            raise ValueError(f"cannot write camera JSON {spath}: size must be (W, H), got "
                             f"{size!r}") from None
        obj["width"], obj["height"] = as_int("width", w), as_int("height", h)
    obj["guard"] = [gx, gy]
    obj["depth"] = depth_kind
    if background is not None:
        obj["background"] = float(background)
    try:
        result = _camera_from_json(json.loads(json.dumps(obj)))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"cannot write camera JSON {spath}: {exc}") from None
    if projection is not None:
        got, want = result["camera"], camera
        if type(got) is not type(want) or not all(
                math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
                for a, b in zip(got.to_dict().values(), want.to_dict().values())):
            raise ValueError(f"cannot write camera JSON {spath}: camera {want} does not match "
                             f"the projection matrix (which gives {got})")
    _write_bytes(path, (json.dumps(obj, indent=2) + "\n").encode("utf-8"))


# -- depth image -> G-buffer ---------------------------------------------------------

def gbuffer_from_depth_image(depth_path, camera_json_path=None, *, camera: Camera | None = None,
                             gx: int = 0, gy: int = 0) -> GBuffer:
    """Build a :class:`~ssffao.gbuffer.GBuffer` from a depth image and its camera.

    Parameters
    ----------
    depth_path : str or os.PathLike
        Depth image in any supported format (``.png`` through :func:`read_depth_png`,
        so it must store its encoding); the whole buffer, guard band included.
    camera_json_path : str or os.PathLike, optional
        Camera JSON; its ``"depth"`` kind says how the image is encoded
        (``ray_length`` / ``gl_window`` / ``ndc`` are converted to linear depth), its
        guard band and size apply.
    camera : Camera, optional
        Instead of a camera JSON: the whole-buffer camera of a linear depth image.
    gx, gy : int
        Guard band per side; with a camera JSON they must be 0 or equal the JSON's.

    Returns
    -------
    GBuffer

    Raises
    ------
    ValueError
        Both or neither of ``camera_json_path`` / ``camera``, an unreadable file, a
        size that does not match the camera JSON, or invalid depth values.
    """
    dpath = os.fspath(depth_path)
    if (camera_json_path is None) == (camera is None):
        raise ValueError("give exactly one of camera_json_path and camera")
    projection, kind, background, size = None, "linear", None, None
    if camera_json_path is not None:
        cam = read_camera_json(camera_json_path)
        if (gx, gy) != (0, 0) and (gx, gy) != (cam["gx"], cam["gy"]):
            raise ValueError(f"guard band gx={gx}, gy={gy} conflicts with the camera JSON "
                             f"{os.fspath(camera_json_path)} (guard [{cam['gx']}, "
                             f"{cam['gy']}]); set it in the JSON")
        camera, gx, gy = cam["camera"], cam["gx"], cam["gy"]
        projection, kind = cam["projection"], cam["depth_kind"]
        background, size = cam["background"], cam["size"]
    elif not isinstance(camera, Camera):
        raise TypeError(f"camera must be a PerspectiveCamera or OrthographicCamera, got "
                        f"{type(camera).__name__}")

    if _ext(dpath) == ".png":
        raw = read_depth_png(dpath)
    elif _ext(dpath) == ".npz":
        raw = _read_npz(dpath, None, prefer=("depth",))
    else:
        raw = read_image(dpath)
    if raw.ndim != 2:
        raise ValueError(f"depth image {dpath} must be single-channel (H, W), got shape "
                         f"{raw.shape}")
    if size is not None and (raw.shape[1], raw.shape[0]) != tuple(size):
        raise ValueError(f"depth image {dpath} is {raw.shape[1]} x {raw.shape[0]} (W x H) but "
                         f"camera JSON {os.fspath(camera_json_path)} describes a "
                         f"{size[0]} x {size[1]} buffer (guard band included)")
    if raw.dtype.kind == "f" and raw.dtype != np.float64 and kind != "linear":
        raw = raw.astype(np.float64)
    try:
        if kind == "linear" or kind == "ray_length":
            d = raw
            if background is not None:
                if d.dtype.kind != "f":
                    d = d.astype(np.float64)
                d = np.where(d == background, np.inf, d)
            if kind == "ray_length":
                d = linear_depth_from_ray_length(d, camera)
        elif kind == "gl_window":
            d = linear_depth_from_window(raw, projection, background=background)
        else:
            d = linear_depth_from_ndc(raw, projection, background=background)
        return GBuffer(d, camera, gx, gy)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"depth image {dpath} ({kind} depth): {exc}") from None
