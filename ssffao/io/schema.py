"""A small declarative validator for JSON objects: each key has a :class:`Field` (its
kind and range), an object may come in several :class:`Form` s (alternative sets of
keys), and one function checks an object against them with messages that name the key.

Used for the camera JSON (:mod:`ssffao.io.camera_json`); any other JSON object of the
package (camera paths, orbits) can be described and checked the same way.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from .. import validation as V

__all__ = ["Field", "Form", "check_fields", "pick_form"]


@dataclass(frozen=True)
class Field:
    """What one key may hold.

    kind : {"number", "integer", "string", "vector", "matrix", "integers"}
        ``"vector"``: ``n`` numbers; ``"matrix"``: a ``shape`` matrix as a nested list
        or flat, row-major; ``"integers"``: ``n`` integers.
    lo, hi, lo_open, hi_open : range of numbers and integers.
    choices : allowed values of a string (compared in lower case) or number.
    doc : one line for messages and documentation.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    n: int = 3
    shape: tuple = ()
    doc: str = ""

    def parse(self, value, name):
        """The value, checked and converted (float, int, str, tuple, ndarray)."""
        if self.kind == "number":
            v = V.real(value, name, lo=self.lo, hi=self.hi, lo_open=self.lo_open,
                       hi_open=self.hi_open)
            if self.choices and v not in self.choices:
                raise ValueError(f"{name} must be one of "
                                 f"{', '.join(f'{c:g}' for c in self.choices)}, got {v:g}")
            return v
        if self.kind == "integer":
            return V.integer(value, name, lo=self.lo, hi=self.hi)
        if self.kind == "string":
            if not isinstance(value, str):
                raise TypeError(f"{name} must be one of {', '.join(map(repr, self.choices))}, "
                                f"got {value!r}")
            return V.choice(value.lower() if self.choices else value, name, self.choices) \
                if self.choices else value
        if self.kind == "vector":
            if not isinstance(value, list):
                raise TypeError(f"{name} must be a list of {self.n} numbers, got {value!r}")
            return V.vector(value, name, self.n)
        if self.kind == "integers":
            if not isinstance(value, list) or len(value) != self.n:
                raise TypeError(f"{name} must be a list of {self.n} integers, got {value!r}")
            return tuple(V.integer(x, name, lo=self.lo, hi=self.hi) for x in value)
        if self.kind == "matrix":
            return _matrix(value, name, self.shape)
        raise AssertionError(self.kind)  # pragma: no cover


def _matrix(value, name, shape):
    rows, cols = shape
    flat = value
    if isinstance(value, list) and len(value) == rows and all(isinstance(r, list)
                                                               for r in value):
        if any(len(r) != cols for r in value):
            raise ValueError(f"{name} must be a {rows}x{cols} matrix, got rows of lengths "
                             f"{[len(r) for r in value]}")
        flat = [x for r in value for x in r]
    if not isinstance(flat, list) or len(flat) != rows * cols:
        raise TypeError(f"{name} must be a list of {rows * cols} numbers (row-major "
                        f"{rows}x{cols} matrix) or {rows} rows of {cols}, got {value!r}")
    for x in flat:
        try:
            V.real(x, name)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must hold {rows * cols} finite numbers, got "
                             f"{x!r}") from None
    return np.array([float(x) for x in flat], dtype=np.float64).reshape(shape)


@dataclass(frozen=True)
class Form:
    """One way of giving an object: ``identify`` are the keys whose presence selects it,
    ``keys`` every key it owns (``identify`` included), ``required`` those it needs."""

    name: str
    identify: tuple
    keys: tuple
    required: tuple = ()
    tag: str | None = None  # e.g. the camera type the form implies


def check_fields(obj, fields: dict, *, comment_prefix: str = "_") -> dict:
    """Check every key of ``obj`` against ``fields``; return ``{key: parsed value}``.

    Keys starting with ``comment_prefix`` are comments and skipped; an unknown key is an
    error that suggests the closest known one.
    """
    if not isinstance(obj, dict):
        raise ValueError(f"top level must be a JSON object, got {_json_type(obj)}")
    unknown = sorted(k for k in obj if k not in fields and not k.startswith(comment_prefix))
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(k, list(fields), n=1, cutoff=0.6)
            hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise ValueError(f"unknown key(s) {', '.join(hints)}; known keys: "
                         f"{', '.join(sorted(fields))} (keys starting with "
                         f"{comment_prefix!r} are comments)")
    out = {}
    for k, v in obj.items():
        if k in fields:
            try:
                out[k] = fields[k].parse(v, f"key {k!r}")
            except TypeError as exc:
                raise ValueError(str(exc)) from None
    return out


def pick_form(values: dict, forms, *, what: str = "camera") -> Form:
    """The one form whose keys ``values`` uses; errors for none, several, or a form's
    missing or foreign keys."""
    present = [f for f in forms if any(k in values for k in f.identify)]
    if len(present) > 1:
        f1, f2 = present[:2]
        k1 = next(k for k in f1.identify if k in values)
        k2 = next(k for k in f2.identify if k in values)
        raise ValueError(f"conflicting {what} forms: {k1!r} ({f1.name}) and {k2!r} "
                         f"({f2.name}); give exactly one of "
                         f"{', '.join(f.name for f in forms)}")
    if not present:
        need = "; ".join(f"{', '.join(f.required or f.identify)} ({f.name})" for f in forms)
        raise ValueError(f"no {what} given: need {need}")
    form = present[0]
    owned = {k for f in forms for k in f.keys}
    foreign = [k for k in values if k in owned and k not in form.keys]
    if foreign:
        owner = next(f for f in forms if foreign[0] in f.keys)
        raise ValueError(f"key {foreign[0]!r} belongs to the {owner.name} form, but the "
                         f"{what} is given in the {form.name} form")
    return form


def _json_type(obj) -> str:
    if isinstance(obj, list):
        return "a list"
    if obj is None:
        return "null"
    return {str: "a string", bool: "a boolean", int: "a number", float: "a number"}.get(
        type(obj), type(obj).__name__)
