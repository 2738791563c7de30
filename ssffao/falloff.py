"""Distance falloff functions ``F(D)``.

``F(0) = 1``, ``F`` decreases to 0 and ``F(inf) = 0``. Every falloff is usable from NumPy
(``falloff(d)``) and from Numba code (``falloff.jit()`` returns an ``@njit`` function of
``d``; kernels call :func:`falloff_eval` with the falloff's ``code``, ``radius`` and
``table``). ``falloff.support`` is the distance beyond which ``F = 0`` (``inf`` for the
rational and exponential falloffs: every pixel of the buffer may occlude).

Named falloffs, with ``x = D / R``:

=============  =====================================  ===========
name           F                                      support
=============  =====================================  ===========
rational       ``1 / (1 + x^2)``                      inf
linear         ``max(0, 1 - x)``                      R
smoothstep     ``1 - (3 x^2 - 2 x^3)`` for x < 1      R
exponential    ``exp(-x)``                            inf
constant       ``1`` for ``D < R``, else 0            R
=============  =====================================  ===========

A user-supplied function is evaluated directly by the NumPy reference and through a
table (4097 nodes, linear interpolation, in ``t = D / (D + R)`` for infinite support or
``t = D / support`` otherwise) by the Numba kernels; ``Falloff.table_error`` is the
largest difference between the table and the function found at the table's midpoints.
"""

from __future__ import annotations

import hashlib
import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from . import validation as V
from .constants import (DIVISION_FLOOR, FALLOFF_ONE_TOL, FALLOFF_RANGE_SLACK,
                        FALLOFF_RISE_SLACK)

__all__ = ["Falloff", "FALLOFF_NAMES", "make_falloff", "falloff_eval"]

RATIONAL, LINEAR, SMOOTHSTEP, EXPONENTIAL, CONSTANT, TABLE = range(6)
_CODES = {"rational": RATIONAL, "linear": LINEAR, "smoothstep": SMOOTHSTEP,
          "exponential": EXPONENTIAL, "constant": CONSTANT}
FALLOFF_NAMES = tuple(_CODES)
@intrinsic
def _exp(typingctx, x):
    """``exp(x)`` through the C library's ``exp`` rather than LLVM's ``llvm.exp``
    intrinsic, which LLVM may hoist out of a branch and evaluate for every falloff, the
    rational one included (a measurable part of a frame)."""
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "exp")
        return builder.call(fn, args)
    return sig, codegen


_TABLE_SIZE = 4097
_EMPTY_TABLE = np.zeros(1)


@numba.njit(cache=True, inline="always")
def falloff_eval(code, radius, table, support, d):
    """``F(d)`` in Numba code. ``table`` and ``support`` are used by user falloffs."""
    if code == TABLE:
        return _table_value(table, radius, support, d)
    return falloff_named(code, radius, d)


@numba.njit(cache=True, inline="always")
def falloff_named(code, radius, d):
    """``F(d)`` of a named falloff (not ``TABLE``) in Numba code."""
    if code == RATIONAL:
        x = d / radius
        return 1.0 / (1.0 + x * x)
    if code == LINEAR:
        x = d / radius
        return 1.0 - x if x < 1.0 else 0.0
    if code == SMOOTHSTEP:
        x = d / radius
        if x >= 1.0:
            return 0.0
        return 1.0 - x * x * (3.0 - 2.0 * x)
    if code == EXPONENTIAL:
        return _exp(-d / radius)
    return 1.0 if d < radius else 0.0           # CONSTANT


@numba.njit(cache=True, inline="always")
def table_position(radius, support, n, d):
    """Where a user falloff's table is read at distance ``d``: ``(i, f)`` with
    ``F = table[i] + f (table[i + 1] - table[i])`` (``i = n``: the last entry; ``i < 0``:
    beyond the support, ``F = 0``). ``n + 1`` nodes in ``t = d / (d + R)`` (infinite
    support) or ``t = d / support``."""
    if d >= support:
        return -1, 0.0
    if math.isinf(support):
        t = d / (d + radius)
    else:
        t = d / support
    s = t * n
    i = int(s)
    if i >= n:
        return n, 0.0
    return i, s - i


@numba.njit(cache=True, inline="always")
def _table_value(table, radius, support, d):
    n = table.shape[0] - 1
    i, f = table_position(radius, support, n, d)
    if i < 0:
        return 0.0
    if i >= n:
        return table[n]
    return table[i] + f * (table[i + 1] - table[i])


class Falloff:
    """A falloff function of distance.

    Use :func:`make_falloff` (by name) or :meth:`Falloff.from_function` (user-supplied).
    """

    def __init__(self, name: str, radius: float, *, func=None, support=None):
        radius = _check_radius(radius)
        self.name = name
        self.radius = radius
        self._func = func
        if func is None:
            if name not in _CODES:
                raise ValueError(f"unknown falloff {name!r}; choose one of "
                                 f"{', '.join(FALLOFF_NAMES)} or pass a function")
            self.code = _CODES[name]
            self.support = math.inf if name in ("rational", "exponential") else radius
            self.table = _EMPTY_TABLE
            self.table_error = 0.0
        else:
            self.code = TABLE
            self.support = (math.inf if support is None else
                            V.real(support, "falloff support", lo=0.0, lo_open=True,
                                   finite=False))
            self.table, self.table_error = self._tabulate()

    def with_radius(self, radius: float) -> "Falloff":
        """The same falloff at another radius (a user function keeps its support)."""
        if self._func is None:
            return Falloff(self.name, radius)
        support = None if math.isinf(self.support) else self.support
        return Falloff(self.name, radius, func=self._func, support=support)

    def table_digest(self) -> str:
        """The SHA-1 (hex) of the table the kernels read: what identifies a user function's
        values (a named falloff's table is empty). Settings digests, the reference
        cache's keys and the bake's resume keys all take it from here."""
        return hashlib.sha1(np.ascontiguousarray(self.table).tobytes()).hexdigest()

    @classmethod
    def from_function(cls, func, radius: float, *, support: float | None = None,
                      name: str = "user") -> "Falloff":
        """A user falloff: ``func`` maps an ndarray of distances to ``F`` values.

        ``radius`` sets the table's scale (and is what scale-invariance tests scale);
        ``support`` (default inf) is the distance beyond which ``F`` is 0."""
        if not callable(func):
            raise TypeError(f"falloff function must be callable, got {type(func).__name__}")
        return cls(name, radius, func=func, support=support)

    def _nodes(self, t):
        if math.isinf(self.support):
            # at t = 1 the quotient overflows (or divides by the floor) for a large radius:
            # that node is inf whatever it gives
            with np.errstate(divide="ignore", over="ignore"):
                return np.where(t < 1, self.radius * t / np.maximum(1 - t, DIVISION_FLOOR), np.inf)
        return t * self.support

    def _tabulate(self):
        t = np.linspace(0.0, 1.0, _TABLE_SIZE)
        d = self._nodes(t)
        vals = self._call_user(np.where(np.isfinite(d), d, 0.0))
        vals = np.where(np.isfinite(d), vals, 0.0)
        if math.isinf(self.support):
            vals[-1] = 0.0
        if abs(vals[0] - 1.0) > FALLOFF_ONE_TOL:
            raise ValueError(f"falloff must satisfy F(0) = 1, got F(0) = {vals[0]}")
        if np.any(vals < -FALLOFF_RANGE_SLACK) or np.any(vals > 1 + FALLOFF_RANGE_SLACK):
            raise ValueError("falloff values must lie in [0, 1]")
        if np.any(np.diff(vals) > FALLOFF_RISE_SLACK):
            raise ValueError("falloff must be non-increasing in distance")
        tm = (t[:-1] + t[1:]) / 2
        dm = self._nodes(tm)
        exact = self._call_user(np.where(np.isfinite(dm), dm, 0.0))
        approx = (vals[:-1] + vals[1:]) / 2
        err = float(np.max(np.abs(exact - approx)))
        return np.ascontiguousarray(np.clip(vals, 0.0, 1.0), np.float64), err

    def _call_user(self, d):
        out = np.asarray(self._func(np.asarray(d, np.float64)), np.float64)
        if out.shape != np.shape(d):
            out = np.broadcast_to(out, np.shape(d)).astype(np.float64)
        if not np.all(np.isfinite(out)):
            raise ValueError("falloff function returned non-finite values")
        return out

    def __call__(self, d):
        """``F(d)`` for an array (or scalar) of distances, in NumPy."""
        d = np.asarray(d, np.float64)
        x = d / self.radius
        with np.errstate(over="ignore", invalid="ignore"):
            if self.code == RATIONAL:
                out = 1.0 / (1.0 + x * x)
            elif self.code == LINEAR:
                out = np.where(x < 1, 1.0 - x, 0.0)
            elif self.code == SMOOTHSTEP:
                out = np.where(x < 1, 1.0 - x * x * (3.0 - 2.0 * x), 0.0)
            elif self.code == EXPONENTIAL:
                out = np.exp(-x)
            elif self.code == CONSTANT:
                out = np.where(d < self.radius, 1.0, 0.0)
            else:
                finite = np.isfinite(d) & (d < self.support)
                out = np.zeros(d.shape)
                if np.any(finite):
                    out[finite] = np.clip(self._call_user(d[finite]), 0.0, 1.0)
        return np.where(np.isinf(d), 0.0, out)

    def scaled(self, factor: float) -> "Falloff":
        """The same falloff for a scene scaled by ``factor`` (radius and support scale)."""
        if self._func is None:
            return Falloff(self.name, self.radius * factor)
        f = self._func
        return Falloff(self.name, self.radius * factor,
                       func=lambda d: f(np.asarray(d) / factor),
                       support=self.support * factor)

    def jit(self):
        """An ``@njit`` function ``F(d) -> float`` with this falloff's parameters frozen."""
        code, radius, table, support = self.code, self.radius, self.table, self.support

        @numba.njit
        def f(d):
            return falloff_eval(code, radius, table, support, d)

        return f

    @property
    def kernel_args(self):
        """``(code, radius, table, support)`` as the fast kernels take them."""
        return self.code, self.radius, self.table, float(self.support)

    @property
    def finite_support(self) -> bool:
        return math.isfinite(self.support)

    def __repr__(self):
        s = "" if self.finite_support else ", support=inf"
        return f"Falloff({self.name!r}, radius={self.radius:g}{s})"

    def __eq__(self, other):
        return (isinstance(other, Falloff) and self.code == other.code
                and self.radius == other.radius and self.support == other.support
                and self._func is other._func)

    def __hash__(self):
        return hash((self.code, self.radius, self.support, id(self._func)))


def _check_radius(radius) -> float:
    return V.positive(radius, "falloff radius")


def make_falloff(name_or_func, radius: float, *, support: float | None = None) -> Falloff:
    """A :class:`Falloff` from a name in :data:`FALLOFF_NAMES` or a callable."""
    if isinstance(name_or_func, Falloff):
        return name_or_func
    if callable(name_or_func):
        return Falloff.from_function(name_or_func, radius, support=support)
    if not isinstance(name_or_func, str):
        raise TypeError(f"falloff must be a name or a callable, got {name_or_func!r}")
    return Falloff(name_or_func.lower(), radius)
