"""PNG files through Pillow: 16-bit depth with its decoding inside, AO visibility,
pictures for people, raw 8/16-bit codes.

Reading verifies the file with Pillow (chunk structure and CRCs) before decoding it, and
takes the text chunks (``tEXt``, ``zTXt``, ``iTXt``) from Pillow. One writer,
:func:`write_png`, stores every PNG of the package (atomically).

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

The PNG stores how to decode it in text chunks: ``ssffao:kind`` = ``depth``,
``ssffao:encoding`` = ``linear`` | ``inverse``, ``ssffao:near`` and ``ssffao:far``
(Python ``repr`` of the float64 values, so they round-trip exactly), ``ssffao:sky`` =
``0``, plus a human-readable ``Description``. :func:`read_depth_png` decodes with them;
a PNG without them is an error unless the caller passes ``encoding``, ``near`` and
``far``. :func:`write_ao_png` stores visibility as ``round(v (2^bits - 1))``
(``bits=8`` default, or 16) with ``ssffao:kind`` = ``ao``.

16-bit colour PNGs are not supported (Pillow reads them as 8-bit).
"""

from __future__ import annotations

import io as _io
import os
import warnings

import numpy as np

from .. import validation as V
from ..constants import AO_SLACK
from ._common import as_image_array, ext, read_bytes
from .atomic import atomic_write_bytes

__all__ = ["PNG_DEPTH_ENCODINGS", "read_png", "write_png", "write_picture_png",
           "read_depth_png", "read_png_codes", "write_depth_png", "read_ao_png", "write_ao_png"]

PNG_DEPTH_ENCODINGS = ("linear", "inverse")

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# the last chunk of every PNG is always these 12 bytes (length 0, "IEND", its CRC); Pillow
# does not check that the end chunk is complete
_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_DEPTH_STEPS = 65534  # finite depth codes 1 .. 65535
# colour type of the IHDR chunk (PNG specification, table 11.1)
_COLOUR_TYPES = {0: "grey", 2: "RGB", 3: "palette", 4: "grey + alpha", 6: "RGBA"}


def read_png(path, *, what: str = "PNG file"):
    """Verify and decode a PNG.

    Returns
    -------
    (codes, text, bits, colour)
        ``codes``: ndarray ``(H, W)`` or ``(H, W, C)`` of uint8 / uint16 as stored;
        ``text``: dict of the text chunks; ``bits``: the bit depth of a sample;
        ``colour``: ``"grey"``, ``"RGB"``, ``"RGBA"``, ``"grey + alpha"`` or
        ``"palette"`` (palette images are expanded to RGB(A)).
    """
    from PIL import Image

    path = os.fspath(path)
    data = read_bytes(path, what)
    if not data.startswith(_PNG_SIGNATURE):
        raise ValueError(f"cannot read {path}: not a PNG file (bad signature)")
    if len(data) < 33 or data[12:16] != b"IHDR":
        raise ValueError(f"cannot read {path}: corrupt PNG file (no IHDR chunk)")
    if _IEND not in data:
        raise ValueError(f"cannot read {path}: truncated PNG file (no complete IEND chunk; "
                         f"the file ends at byte {len(data)})")
    # IHDR is the first chunk, at a fixed place: bit depth, then colour type
    bits, ctype = data[24], data[25]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(_io.BytesIO(data), formats=["PNG"]) as im:
                im.verify()  # every chunk's CRC, up to IEND
            with Image.open(_io.BytesIO(data), formats=["PNG"]) as im:
                im.load()
                if im.mode == "P":
                    im = im.convert("RGBA" if "transparency" in im.info else "RGB")
                text = {str(k): str(v) for k, v in getattr(im, "text", {}).items()}
                codes = np.array(im)
    except Image.DecompressionBombError as exc:
        raise ValueError(f"cannot read {path}: {exc}") from None
    except Exception as exc:  # UnidentifiedImageError, SyntaxError, OSError, zlib, ...
        reason = "unreadable header" if isinstance(exc, Image.UnidentifiedImageError) \
            else exc
        raise ValueError(f"cannot read {path}: corrupt PNG file ({reason})") \
            from None
    if codes.dtype == bool:
        codes = codes.astype(np.uint8)
    if ctype not in _COLOUR_TYPES or codes.dtype not in (np.uint8, np.uint16) \
            or codes.ndim not in (2, 3) or 0 in codes.shape:
        raise ValueError(f"cannot read {path}: unsupported PNG layout (colour type {ctype}, "
                         f"bit depth {bits})")
    if bits == 16 and codes.ndim == 3:
        raise ValueError(f"cannot read {path}: 16-bit {_COLOUR_TYPES[ctype]} PNGs are not "
                         "supported (Pillow reads them as 8-bit); store 16-bit grey")
    colour = _COLOUR_TYPES[ctype]
    if ctype == 3:  # expanded to 8-bit colour above
        colour, bits = ("RGB" if codes.shape[-1] == 3 else "RGBA"), 8
    return codes, text, int(bits), colour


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


def write_png(path, codes, *, text: dict | None = None) -> None:
    """Write raw codes as a PNG atomically: ``uint8`` or ``uint16`` ``(H, W)`` grey,
    ``uint8`` ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA; ``text`` adds text chunks."""
    from PIL import Image

    spath = os.fspath(path)
    if ext(path) != ".png":
        raise ValueError(f"cannot write {spath}: a PNG file name ends in .png")
    a = np.asarray(codes)
    ok = (a.ndim == 2 and a.dtype in (np.uint8, np.uint16)) or \
        (a.ndim == 3 and a.shape[2] in (3, 4) and a.dtype == np.uint8)
    if not ok:
        raise TypeError(f"cannot write PNG file {spath}: raw PNG arrays must be uint8 or "
                        f"uint16 (H, W) or uint8 (H, W, 3|4), got {a.dtype} {a.shape}; float "
                        "depth goes through write_depth_png, AO through write_ao_png")
    if 0 in a.shape:
        raise ValueError(f"cannot write PNG file {spath}: array is empty (shape {a.shape})")
    info = _png_info(path, dict(text or {}))
    buf = _io.BytesIO()
    try:
        Image.fromarray(np.ascontiguousarray(a)).save(buf, format="PNG", pnginfo=info)
    except Exception as exc:  # pragma: no cover - Pillow encoder failure
        raise ValueError(f"cannot write {spath}: PNG encoding failed ({exc})") from None
    atomic_write_bytes(path, buf.getvalue())


def write_picture_png(path, image, *, bits: int = 8, text: dict | None = None) -> None:
    """Write a picture for people: floats in ``[0, 1]``, ``(H, W)`` grey or
    ``(H, W, 3|4)`` colour, as an 8-bit (or, grey, 16-bit) PNG. Values are clipped to
    ``[0, 1]``; NaN becomes 0."""
    spath = os.fspath(path)
    if bits not in (8, 16) or isinstance(bits, bool):
        raise ValueError(f"cannot write {spath}: bits must be 8 or 16, got {bits!r}")
    img = np.asarray(image, dtype=np.float64)
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] in (3, 4))):
        raise ValueError(f"cannot write {spath}: a picture is (H, W) or (H, W, 3|4), got "
                         f"shape {img.shape}")
    if bits == 16 and img.ndim == 3:
        raise ValueError(f"cannot write {spath}: 16-bit PNGs are grey only")
    scale = (1 << bits) - 1
    codes = np.rint(np.clip(np.nan_to_num(img, nan=0.0), 0, 1) * scale)
    write_png(path, codes.astype(np.uint16 if bits == 16 else np.uint8), text=text)


def _float_param(name, value, where):
    """A positive depth bound, given as a number or as the text a PNG stores."""
    label = f"PNG depth {name}"
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"{where}: {label} must be a number, got {value!r}") from None
    try:
        return V.positive(value, label)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _check_near_far(encoding, near, far, where):
    if encoding not in PNG_DEPTH_ENCODINGS:
        raise ValueError(f"{where}: PNG depth encoding must be 'linear' or 'inverse', got "
                         f"{encoding!r}")
    near = _float_param("near", near, where)
    far = _float_param("far", far, where)
    if far < near:
        raise ValueError(f"{where}: PNG depth far ({far}) must not be below near ({near})")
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
    write_png(path, codes, text=text)


def _grey(path, codes, bits, colour, what):
    if colour != "grey" or bits not in (8, 16):
        raise ValueError(f"cannot read {what} {os.fspath(path)}: expected an 8- or 16-bit "
                         f"greyscale PNG, got {colour} with bit depth {bits}")
    return codes


def read_png_codes(path) -> np.ndarray:
    """The plain codes of a 16-bit greyscale PNG as float64 ``(H, W)``: integer depth in
    stored units (a camera JSON's ``"depth_scale"`` converts them), no encoding applied."""
    codes, _, bits, colour = read_png(path, what="depth PNG")
    codes = _grey(path, codes, bits, colour, "depth PNG")
    if bits != 16:
        raise ValueError(f"cannot read depth PNG {os.fspath(path)}: expected a 16-bit PNG, "
                         f"got {bits}-bit")
    return codes.astype(np.float64)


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
    return _decode_depth(path, *read_png(path, what="depth PNG"), encoding, near, far)


def _decode_depth(path, codes, text, bits, colour, encoding=None, near=None, far=None):
    """:func:`read_depth_png` of a PNG already decoded by :func:`read_png`."""
    spath = os.fspath(path)
    codes = _grey(path, codes, bits, colour, "depth PNG")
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
                         f"(missing text chunks {', '.join(missing)}); for integer depth such "
                         "as a Kinect's or a RealSense's millimetres, give the camera JSON "
                         "\"depth_scale\": 0.001 (and \"background\": 0 for its holes); in "
                         "Python, read_depth_png also takes encoding=, near=, far=")
    near_v, far_v = _check_near_far(given["encoding"], given["near"], given["far"],
                                    f"cannot read depth PNG {spath}")
    c = codes.astype(np.float64)
    t = (c - 1) / _DEPTH_STEPS
    if given["encoding"] == "linear":
        d = near_v + t * (far_v - near_v)
    else:
        with np.errstate(divide="ignore"):
            d = 1 / (1 / near_v - t * (1 / near_v - 1 / far_v))
    return np.where(codes == 0, np.inf, d)


def check_ao(ao, prefix) -> np.ndarray:
    """``ao`` as a real (H, W) array of visibility in ``[0, 1]`` (``1e-6`` slack)."""
    a = np.asarray(ao)
    if a.dtype.kind not in "iuf" or a.ndim != 2 or 0 in a.shape:
        raise ValueError(f"{prefix}: AO must be a non-empty real (H, W) array, got dtype "
                         f"{a.dtype} shape {a.shape}")
    if a.dtype.kind != "f":
        a = a.astype(np.float64)
    if np.isnan(a).any():
        raise ValueError(f"{prefix}: AO contains {int(np.isnan(a).sum())} NaN values")
    bad = (a < -AO_SLACK) | (a > 1 + AO_SLACK)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{prefix}: AO visibility must lie in [0, 1]; {int(bad.sum())} values "
                         f"do not (first {a[r, c]} at row {r}, column {c})")
    return a


def write_ao_png(path, ao, *, bits: int = 8, metadata: dict | None = None) -> None:
    """Write AO visibility in ``[0, 1]`` as an 8- or 16-bit greyscale PNG.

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
    v = check_ao(ao, f"cannot write AO PNG {os.fspath(path)}")
    scale = (1 << bits) - 1
    text = dict(metadata or {})
    text.update({"ssffao:kind": "ao", "ssffao:bits": str(bits),
                 "Description": f"ssffao ambient occlusion visibility = code / {scale}",
                 "Software": "ssffao"})
    write_picture_png(path, v, bits=bits, text=text)


def read_ao_png(path) -> np.ndarray:
    """Read an AO PNG: any 8/16-bit greyscale PNG, visibility = ``code / (2^bits - 1)``.

    Returns
    -------
    ndarray of float32, shape (H, W), values in [0, 1]
    """
    return _decode_ao(path, *read_png(path, what="AO PNG"))


def _decode_ao(path, codes, text, bits, colour):
    """:func:`read_ao_png` of a PNG already decoded by :func:`read_png`."""
    codes = _grey(path, codes, bits, colour, "AO PNG")
    if text.get("ssffao:kind", "ao") != "ao":
        raise ValueError(f"cannot read AO PNG {os.fspath(path)}: it holds "
                         f"{text['ssffao:kind']!r}, not AO")
    return (codes.astype(np.float64) / ((1 << bits) - 1)).astype(np.float32)


def read_png_any(path) -> np.ndarray:
    """:func:`read_image` for ``.png``: ssffao depth and AO PNGs decoded, any other
    8/16-bit grey or 8-bit RGB PNG as its raw codes (the file is read and decoded once)."""
    codes, text, bits, colour = read_png(path)
    kind = text.get("ssffao:kind")
    if kind == "depth":
        return _decode_depth(path, codes, text, bits, colour)
    if kind == "ao":
        return _decode_ao(path, codes, text, bits, colour)
    if (colour == "grey" and bits in (8, 16)) or (colour == "RGB" and bits == 8):
        return codes
    raise ValueError(f"cannot read {os.fspath(path)}: unsupported PNG layout ({colour}, "
                     f"bit depth {bits}); expected 8/16-bit grey or 8-bit RGB")


def write_png_image(path, a, metadata=None) -> None:
    """:func:`write_image` for ``.png`` with integer arrays: raw codes."""
    a = as_image_array(a, path, what="PNG file")
    write_png(path, a, text=metadata)
