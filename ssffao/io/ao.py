"""AO results: visibility ``1 - A`` in ``[0, 1]`` of the inner image.

:func:`save_ao` writes float32 ``.npy`` / ``.npz`` (key ``"ao"``) / ``.pfm`` / ``.exr``
(``half=True`` for float16) / ``.tif`` or a PNG (8-bit, ``bits=16`` for 16).
:func:`load_ao` reads those and what other renderers write: any grey PNG, an RGB(A) PNG,
a colour EXR (one channel taken: ``channel=``, or any one when they are all equal), a
float TIFF as stored, an integer TIFF as ``code / (2^bits - 1)`` like a PNG.
"""

from __future__ import annotations

import os

import numpy as np

from ._common import IMAGE_EXTENSIONS, TIFF_EXTENSIONS, ext, unsupported
from .images import read_image, read_npz, write_image
from .png import check_ao, read_png, write_ao_png, write_picture_png

__all__ = ["AO_EXTENSIONS", "save_ao", "load_ao", "save_bent_normals"]

AO_EXTENSIONS = IMAGE_EXTENSIONS
_RGBA = "RGBA"


def save_ao(path, ao, **opts) -> None:
    """Save an AO result (visibility in ``[0, 1]``) atomically.

    ``.npy`` / ``.npz`` (key ``"ao"``) / ``.pfm`` / ``.exr`` / ``.tif`` store float32
    (``.exr`` accepts ``half=True``); ``.png`` is an 8-bit picture (``bits=16`` for more).

    Parameters
    ----------
    path : str or os.PathLike
    ao : array_like of shape (H, W)
    **opts
        Format options (``bits`` for ``.png``; ``half``, ``compression``, ``metadata``
        for ``.exr``; ``compressed`` for ``.npz``).
    """
    e = ext(path)
    if e not in AO_EXTENSIONS:
        raise unsupported(path, AO_EXTENSIONS)
    a = check_ao(ao, f"cannot save AO {os.fspath(path)}")
    if e == ".png":
        write_ao_png(path, a, **opts)
        return
    a = np.clip(a, 0, 1).astype(np.float32)
    if e == ".npz":
        opts.setdefault("key", "ao")
    write_image(path, a, **opts)


def _one_channel(stack, names, channel, where):
    """One channel of ``stack`` (..., C) named ``names``; any of them if all are equal."""
    if channel is not None:
        if isinstance(channel, str) and channel.upper() in names:
            return stack[..., names.index(channel.upper())]
        raise ValueError(f"{where}: no channel {channel!r} (channels: {', '.join(names)})")
    colour = stack[..., :3] if stack.shape[-1] >= 3 else stack[..., :1]
    if np.all(colour == colour[..., :1]):
        return colour[..., 0]
    raise ValueError(f"{where}: its colour channels differ; pass channel= (--channel "
                     f"{'|'.join(names)}) to say which one holds the AO")


def load_ao(path, *, channel: str | None = None) -> np.ndarray:
    """Load an AO image (visibility, 1 = unoccluded).

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy``, ``.npz`` (key ``"ao"``, else the only array), ``.pfm``, ``.exr``,
        ``.png``, ``.tif`` or ``.tiff``. PNG codes and integer TIFF samples are divided by
        ``2^bits - 1``.
    channel : str, optional
        For colour images (RGB(A) PNG, EXR, 3-channel PFM): the channel holding the AO
        (``"R"``, ``"G"``, ``"B"``, ``"A"``, or an EXR channel name). By default a colour
        image must have equal colour channels, and one of them is taken.

    Returns
    -------
    ndarray of float32, shape (H, W), values in [0, 1]
    """
    e = ext(path)
    spath = os.fspath(path)
    where = f"invalid AO file {spath}"
    if e == ".png":
        codes, text, bits, colour = read_png(path, what="AO PNG")
        if text.get("ssffao:kind", "ao") != "ao":
            raise ValueError(f"{where}: it holds {text['ssffao:kind']!r}, not AO")
        if codes.ndim == 3:
            names = list({"RGB": "RGB", "RGBA": "RGBA", "grey + alpha": "YA"}[colour])
            codes = _one_channel(codes, names, channel, where)
        a = codes.astype(np.float64) / ((1 << bits) - 1)
    elif e == ".exr":
        from .exr import read_exr_channels
        chans = read_exr_channels(path)
        if channel is not None and channel in chans:
            a = chans[channel]
        elif channel is None and "Y" in chans:
            a = chans["Y"]
        elif len(chans) == 1 and channel is None:
            a = next(iter(chans.values()))
        elif set("RGB") <= set(chans):
            names = [c for c in _RGBA if c in chans]
            a = _one_channel(np.stack([chans[c] for c in names], -1), names, channel, where)
        else:
            raise ValueError(f"{where}: pass channel= (--channel NAME) to say which channel "
                             f"holds the AO (channels: {', '.join(sorted(chans))})")
        with np.errstate(invalid="ignore"):  # a signalling NaN is refused below, quietly
            a = a.astype(np.float64)
    elif e == ".npz":
        a = read_npz(path, None, prefer=("ao",))
    elif e in TIFF_EXTENSIONS:
        from .tiff import read_tiff
        a = read_tiff(path)
        if a.dtype.kind in "iub":
            if a.dtype.kind == "i" and a.min() < 0:
                raise ValueError(f"{where}: negative integer samples")
            a = a.astype(np.float64) / float(np.iinfo(a.dtype).max if a.dtype != bool else 1)
    elif e in AO_EXTENSIONS:
        a = read_image(path)
    else:
        raise unsupported(path, AO_EXTENSIONS)
    if a.ndim == 3:
        a = _one_channel(a, list("RGB"), channel, where)
    with np.errstate(invalid="ignore"):
        a = check_ao(a, where)
    return np.clip(a, 0, 1).astype(np.float32)


def save_bent_normals(path, normals, **opts) -> None:
    """Save bent normals ``(H, W, 3)`` (unit view-space vectors; sky 0) atomically.

    ``.npy`` / ``.npz`` (key ``"bent_normals"``) / ``.pfm`` / ``.exr`` (channels R, G, B
    = x, y, z; ``half=True`` for float16) / ``.tif`` store the vectors as float32; ``.png``
    stores the usual normal-map encoding, 8-bit RGB ``round(255 (n + 1) / 2)`` (sky: mid
    grey).
    """
    e = ext(path)
    if e not in AO_EXTENSIONS:
        raise unsupported(path, AO_EXTENSIONS)
    n = np.asarray(normals)
    where = f"cannot save bent normals {os.fspath(path)}"
    if n.ndim != 3 or n.shape[2] != 3 or n.dtype.kind != "f":
        raise ValueError(f"{where}: expected a float array (H, W, 3), got {n.dtype} {n.shape}")
    if not np.all(np.isfinite(n)):
        raise ValueError(f"{where}: non-finite values")
    if e == ".png":
        if opts:
            raise ValueError(f"{where}: a PNG takes no options, got {', '.join(opts)}")
        write_picture_png(path, (np.clip(n, -1, 1) + 1) / 2)
        return
    if e == ".npz":
        opts.setdefault("key", "bent_normals")
    write_image(path, n.astype(np.float32), **opts)
