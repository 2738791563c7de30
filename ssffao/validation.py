"""Scalar and small-vector validators: one place for "must be a finite number", "must be
an integer", "must be between", so every module names a bad value the same way.

Each validator takes the value and the name to quote (``"camera parameter fx"``,
``"key 'width'"``, ``"guard band gx"``), returns the value as a plain Python type, and
raises :class:`TypeError` when the value is of the wrong kind (a string, a bool, an
array of several values) or :class:`ValueError` when it is of the right kind but out of
range (NaN, infinite, negative, 1.7 for an integer). Nothing is coerced before it is
checked: ``"2"`` is not a number, ``1.7`` is not an integer, ``True`` is neither.

Accepted as numbers: Python ``int`` and ``float``, NumPy integer and floating scalars,
and 0-d (or one-element) NumPy arrays of those dtypes (what ``np.load`` returns for a
scalar member of an ``.npz``).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["real", "positive", "integer", "boolean", "vector", "choice"]


def _unwrap(value, name):
    """A Python int/float from a number or a one-element numeric array; TypeError else."""
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise TypeError(f"{name} must be a single number, got an array of shape "
                            f"{value.shape}")
        if value.dtype.kind not in "iuf":
            raise TypeError(f"{name} must be a number, got an array of dtype {value.dtype}")
        value = value.reshape(()).item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if isinstance(value, numbers.Integral):
        return int(value)
    return float(value)


def real(value, name: str, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, hi_open: bool = False, finite: bool = True) -> float:
    """``value`` as a float, checked against ``[lo, hi]`` (open ends with ``lo_open`` /
    ``hi_open``); non-finite values are refused unless ``finite=False``."""
    v = _unwrap(value, name)
    try:
        v = float(v)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"{name} must be finite, got an integer of {len(str(v))} "
                         "digits") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise ValueError(f"{name} must be finite, got {v}")
    _check_range(v, name, lo, hi, lo_open, hi_open)
    return v


def positive(value, name: str, *, hi: float | None = None, hi_open: bool = False) -> float:
    """A finite float ``> 0`` (and below ``hi`` when given)."""
    return real(value, name, lo=0.0, lo_open=True, hi=hi, hi_open=hi_open)


def integer(value, name: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int: an integer, or a float with an integral value (``2.0``), in
    ``[lo, hi]``."""
    v = _unwrap(value, name)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be an integer, got {v}")
        if not v.is_integer():
            raise ValueError(f"{name} must be an integer, got {v!r}")
        v = int(v)
    _check_range(v, name, lo, hi, False, False)
    return v


def boolean(value, name: str) -> bool:
    """``True`` or ``False`` (a NumPy bool too); nothing else."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype == bool:
        value = bool(value)
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def vector(value, name: str, n: int = 3) -> tuple:
    """``n`` finite numbers (a list, a tuple or a 1-D array) as a tuple of floats."""
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
        raise TypeError(f"{name} must be a list of {n} numbers, got {value!r}")
    if len(value) != n:
        raise ValueError(f"{name} must be a list of {n} numbers, got {len(value)}: "
                         f"{value!r}")
    return tuple(real(x, f"{name}[{i}]") for i, x in enumerate(value))


def choice(value, name: str, options) -> str:
    """One of the strings ``options``."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}, got "
                         f"{value!r}")
    return value


def _check_range(v, name, lo, hi, lo_open, hi_open):
    below = lo is not None and (v < lo or (lo_open and v == lo))
    above = hi is not None and (v > hi or (hi_open and v == hi))
    if not (below or above):
        return
    if lo is not None and hi is not None and not (lo_open or hi_open):
        raise ValueError(f"{name} must be between {_bound(lo)} and {_bound(hi)}, got {v}")
    if below:
        if lo == 0 and lo_open:
            raise ValueError(f"{name} must be positive, got {v}")
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {v}")
    raise ValueError(f"{name} must be {'below' if hi_open else '<='} {hi:g}, got {v}")


def _bound(x) -> str:
    """A range bound as written: ints whole (``1048576``), floats short (``1e+06``)."""
    return str(x) if isinstance(x, int) else f"{x:g}"
