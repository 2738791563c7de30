"""Error metrics against a reference and error images.

``e_A`` is the mean absolute AO error over the evaluated pixels; ``e_<5%`` (``e_5``) the
share of pixels whose absolute error is below 0.05. Both are returned as fractions.
``mask`` (True = evaluate) chooses the pixels; without one every pixel counts, so pass
the non-sky pixels (``np.isfinite(depth_inner)``, what ``ssffao compare --gbuffer``
does) to keep sky, where every method is exact, from diluting the error. Without a
G-buffer, ``ssffao compare`` leaves out the pixels where the reference is exactly 1:
sky, and any pixel that every reference ray left unoccluded. AO and obscurance give the
same errors (``|1-a - (1-b)|``).

The heat map uses matplotlib's diverging ``RdBu`` colour map (red = too dark, blue = too
bright) and :func:`save_error_heatmap` draws it with its colour bar.
"""

from __future__ import annotations

import numpy as np

__all__ = ["mean_abs_error", "share_below", "bias", "error_summary", "error_image",
           "error_heatmap", "save_error_heatmap", "save_png"]

HEATMAP_CMAP = "RdBu"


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


def _signed_error(ao_true, ao_test, mask):
    a = np.asarray(ao_true, np.float64)
    b = np.asarray(ao_test, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} and {b.shape}")
    err = np.ma.masked_invalid(b - a)
    if mask is not None:
        err = np.ma.masked_where(~np.asarray(mask, bool), err)
    return err


def _heatmap_cmap():
    import matplotlib

    # masked-out pixels: grey
    return matplotlib.colormaps[HEATMAP_CMAP].with_extremes(bad=(0.5, 0.5, 0.5))


def error_heatmap(ao_true, ao_test, *, mask=None, limit: float = 0.2) -> np.ndarray:
    """Signed error ``ao_test - ao_true`` as RGB ``(H, W, 3)`` in [0, 1] through the
    ``RdBu`` colour map: red = too dark (over-occluded in visibility terms), blue = too
    bright, white = 0, saturating at ``limit``. Masked-out pixels are grey."""
    from matplotlib.colors import Normalize

    err = _signed_error(ao_true, ao_test, mask)
    rgba = _heatmap_cmap()(Normalize(-limit, limit, clip=True)(err))
    return rgba[..., :3]


def save_error_heatmap(path, ao_true, ao_test, *, mask=None, limit: float = 0.2,
                       title: str | None = None) -> None:
    """Write the heat map of :func:`error_heatmap` as a PNG figure with its colour bar
    (error in visibility, ``-limit .. +limit``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .io.png import write_png

    err = _signed_error(ao_true, ao_test, mask)
    h, w = err.shape
    dpi = 100
    scale = max(1.0, 480 / w)  # small images are enlarged so the bar stays readable
    fig = Figure(figsize=(w * scale / dpi + 1.8, max(h * scale / dpi, 2.6) + 0.5), dpi=dpi,
                 layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(err, cmap=_heatmap_cmap(), vmin=-limit, vmax=limit,
                   interpolation="nearest")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    bar = fig.colorbar(im, ax=ax, shrink=0.9, extend="both")
    bar.set_label("AO error (test - reference)\nred: too dark, blue: too bright", fontsize=8)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    write_png(path, np.ascontiguousarray(rgba[..., :3]))


def save_png(path, image, *, bits: int = 8) -> None:
    """Write a float image in [0, 1] (``(H, W)`` or ``(H, W, 3)``) as a PNG, 8-bit or
    (grey) 16-bit, atomically (:func:`ssffao.io.png.write_picture_png`)."""
    from .io.png import write_picture_png

    write_picture_png(path, image, bits=bits)
