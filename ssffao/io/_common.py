"""Helpers every reader shares: the extension, reading a whole file, naming failures."""

from __future__ import annotations

import os

TIFF_EXTENSIONS = (".tif", ".tiff")
IMAGE_EXTENSIONS = (".npy", ".npz", ".pfm", ".exr", ".png") + TIFF_EXTENSIONS


def ext(path) -> str:
    """The lower-case extension of ``path`` (``""`` without one)."""
    return os.path.splitext(os.fspath(path))[1].lower()


def read_bytes(path, what: str) -> bytes:
    """The whole file; :class:`FileNotFoundError` or a :class:`ValueError` naming it."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            return f.read()
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise ValueError(f"cannot read {what} {path}: it is a folder") from None
    except OSError as exc:
        raise ValueError(f"cannot read {what} {path}: {exc.strerror or exc}") from None


def check_exists(path, what: str) -> str:
    """``path`` as a string if it names an existing file (errors as :func:`read_bytes`)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{what} not found: {path}")
    if os.path.isdir(path):
        raise ValueError(f"cannot read {what} {path}: it is a folder")
    return path


def unsupported(path, extensions=IMAGE_EXTENSIONS) -> ValueError:
    return ValueError(f"unsupported image format {ext(path) or '(no extension)'!r} for "
                      f"{os.fspath(path)}; supported: {', '.join(extensions)}")


def as_image_array(array, path, *, what="image"):
    """``array`` as an ndarray an image writer can store: real, (H, W) or (H, W, 3)."""
    import numpy as np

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


def check_read_array(a, path, what):
    """A read array that is real and (H, W) or (H, W, 3), else a ValueError naming it."""
    if a.dtype == object or a.dtype.kind not in "biuf":
        raise ValueError(f"invalid {what} {path}: array has dtype {a.dtype}, expected real "
                         "numbers")
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
        raise ValueError(f"invalid {what} {path}: expected an (H, W) or (H, W, 3) array, got "
                         f"shape {a.shape}")
    if 0 in a.shape:
        raise ValueError(f"invalid {what} {path}: the image is empty (shape {a.shape})")
    return a


def no_opts(path, opts):
    if opts:
        raise TypeError(f"unknown option(s) {', '.join(sorted(opts))} for writing "
                        f"{os.fspath(path)}")
