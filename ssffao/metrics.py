"""Error metrics against a reference (SPEC 7) and error images.

``e_A`` is the mean absolute AO error over the evaluated pixels; ``e_<5%`` (``e_5``) the
share of pixels whose absolute error is below 0.05. Both are returned as fractions.
By default the evaluated pixels are the non-sky ones: pass ``mask`` (True = evaluate),
e.g. ``np.isfinite(depth_inner)``. AO and obscurance give the same errors (``|1-a - (1-b)|``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["mean_abs_error", "share_below", "bias", "error_summary", "error_image",
           "error_heatmap", "save_png"]


def _prepare(ao_true, ao_test, mask):
    a = np.asarray(ao_true, np.float64)
    b = np.asarray(ao_test, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"ao_true and ao_test must have the same shape, got {a.shape} and "
                         f"{b.shape}")
    if mask is None:
        mask = np.ones(a.shape, bool)
    else:
        mask = np.asarray(mask, bool)
        if mask.shape != a.shape:
            raise ValueError(f"mask must have shape {a.shape}, got {mask.shape}")
    if not mask.any():
        raise ValueError("no pixels to evaluate (mask is empty)")
    bad = mask & ~(np.isfinite(a) & np.isfinite(b))
    if bad.any():
        raise ValueError(f"{int(bad.sum())} evaluated pixels are NaN or infinite")
    return a[mask], b[mask]


def mean_abs_error(ao_true, ao_test, *, mask=None) -> float:
    """``e_A = mean |ao_test - ao_true|`` over ``mask``."""
    a, b = _prepare(ao_true, ao_test, mask)
    return float(np.mean(np.abs(b - a)))


def share_below(ao_true, ao_test, *, mask=None, threshold: float = 0.05) -> float:
    """``e_<5%``: the share of pixels with ``|ao_test - ao_true| < threshold``."""
    a, b = _prepare(ao_true, ao_test, mask)
    return float(np.mean(np.abs(b - a) < threshold))


def bias(ao_true, ao_test, *, mask=None) -> float:
    """Mean signed error ``mean(ao_test - ao_true)``."""
    a, b = _prepare(ao_true, ao_test, mask)
    return float(np.mean(b - a))


def error_summary(ao_true, ao_test, *, mask=None) -> dict:
    """``{"e_A", "e_5", "bias", "max", "pixels"}`` as plain floats."""
    a, b = _prepare(ao_true, ao_test, mask)
    err = b - a
    return {"e_A": float(np.mean(np.abs(err))), "e_5": float(np.mean(np.abs(err) < 0.05)),
            "bias": float(np.mean(err)), "max": float(np.max(np.abs(err))),
            "pixels": int(err.size)}


def error_image(ao_true, ao_test, *, mask=None, gain: float = 5.0) -> np.ndarray:
    """The slides' "error x 5" picture: ``1 - gain |error|`` clipped to [0, 1]
    (white = no error, black = error of ``1 / gain`` or more). Masked-out pixels are
    white. Float ``(H, W)``."""
    a = np.asarray(ao_true, np.float64)
    b = np.asarray(ao_test, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} and {b.shape}")
    err = np.abs(b - a)
    img = np.clip(1 - gain * err, 0, 1)
    if mask is not None:
        img = np.where(mask, img, 1.0)
    return img


def error_heatmap(ao_true, ao_test, *, mask=None, limit: float = 0.2) -> np.ndarray:
    """Signed error as RGB ``(H, W, 3)`` in [0, 1]: red = too dark (over-occluded in
    visibility terms: ``ao_test < ao_true``), blue = too bright, white = 0, saturating at
    ``limit``. Masked-out pixels are grey."""
    a = np.asarray(ao_true, np.float64)
    b = np.asarray(ao_test, np.float64)
    e = np.clip((b - a) / limit, -1, 1)
    rgb = np.ones(a.shape + (3,))
    neg, pos = np.clip(-e, 0, 1), np.clip(e, 0, 1)
    rgb[..., 1] -= neg + pos
    rgb[..., 2] -= neg
    rgb[..., 0] -= pos
    rgb = np.clip(rgb, 0, 1)
    if mask is not None:
        rgb[~np.asarray(mask, bool)] = 0.5
    return rgb


def save_png(path, image) -> None:
    """Write a float image in [0, 1] (``(H, W)`` or ``(H, W, 3)``) as an 8-bit PNG."""
    import imageio.v3 as iio

    img = np.nan_to_num(np.asarray(image, np.float64), nan=0.0)
    iio.imwrite(path, np.round(np.clip(img, 0, 1) * 255).astype(np.uint8))
