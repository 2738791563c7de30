"""Plausible porting bugs, planted in the NumPy reference for one test at a time.

Each bug is a text edit of one function's (or method's) source: :func:`plant` recompiles
the edited source and binds it where the original is bound, with pytest's ``monkeypatch``
(undone after the test; the package's files are never edited). An edit whose text is no
longer in the source fails at once, so the plants follow the code.

``PLANTS`` maps each bug of docs/ALGORITHM.md 13's table to its edits and, per golden case
(:mod:`ssffao.porting.golden`), the first stage where ``ssffao vectors check`` sees it
(``None``: that case's outputs do not change). ``tests/test_golden.py`` asserts that
column; ``tests/plant_matrix.py`` measures the other columns (the kit's checks).
"""

from __future__ import annotations

import inspect
import sys
import textwrap

from ssffao.porting import golden as G
from ssffao.reference import dense, schedule, slices

__all__ = ["plant", "PLANTS"]


def plant(monkeypatch, owner, name, old, new, count=1):
    """Plant a bug in the NumPy reference for the rest of a test: ``owner.name`` (a module's
    function or a class's method) recompiled from its own source with ``old`` replaced by
    ``new`` (``old`` must occur ``count`` times), and bound wherever the original is bound
    (the class, or every ``ssffao`` module that holds it under that name)."""
    orig = inspect.getattr_static(owner, name)
    src = textwrap.dedent(inspect.getsource(orig))
    assert src.count(old) == count, f"{orig.__qualname__}: {old!r} occurs {src.count(old)} times"
    module = sys.modules[orig.__module__]
    scope = {}
    exec(compile(src.replace(old, new), f"<planted {orig.__qualname__}>", "exec"),
         vars(module), scope)
    planted = scope[name]
    if isinstance(owner, type):
        monkeypatch.setattr(owner, name, planted)
        return
    bound = [m for m in list(sys.modules.values())
             if getattr(m, "__name__", "").startswith("ssffao")
             and getattr(m, name, None) is orig]
    assert module in bound
    for m in bound:
        monkeypatch.setattr(m, name, planted)


_NEAR, _FAR, _SLICES = "3 near field", "5a far-field samples", "2 slices"

# Each bug: the edits that plant it (owner, name, old, new, count) and, per golden case,
# the first stage the check names (None: that case does not see the bug).
PLANTS = {
    "none": ((), dict.fromkeys(G.CASES)),
    "sigma = -1 bin index without its - 1": (
        ((schedule.FarSchedule, "step",
          "k = np.floor(self.x / size + 0.5).astype(np.int64) - 1",
          "k = np.floor(self.x / size + 0.5).astype(np.int64)", 1),),
        dict.fromkeys(G.CASES, _FAR)),
    "in-plane normal component n_a negated": (
        ((slices, "receiver_frame",
          "n_a = normal[..., 0] * th[0] + normal[..., 1] * th[1]",
          "n_a = -(normal[..., 0] * th[0] + normal[..., 1] * th[1])", 1),),
        # the pit's normals all face the camera (n_a = 0)
        dict(dict.fromkeys(G.CASES, _SLICES), pit=None)),
    "sin Jacobian dropped": (
        # the measure G becomes the integral of (n . w) dtheta, and so does the quadrature
        ((slices, "_piece_measure",
          "return (c / 2 * (ub[:, 1] ** 2 - ua[:, 1] ** 2) + s / 2 * width\n"
          "            - s / 2 * (ub[:, 1] * ub[:, 0] - ua[:, 1] * ua[:, 0]))",
          "return c * (ub[:, 1] - ua[:, 1]) - s * (ub[:, 0] - ua[:, 0])", 1),
         (slices, "_piece",
          "g = np.maximum((cc * om[:, 0] + ss * om[:, 1]) * om[:, 1], 0.0)",
          "g = np.maximum(cc * om[:, 0] + ss * om[:, 1], 0.0)", 1)),
        # the plane's near field adds 0, the pit has none
        dict(dict.fromkeys(G.CASES, _NEAR), plane=_FAR, pit=_FAR)),
    "falloff at the end point instead of the segment": (
        ((slices, "horizon_update",
          "return np.where(point[sel], d_seg, np.where(skirt[sel], d_skirt, d_end[sel]))",
          "return d_end[sel]", 1),),
        # the pit already takes the end point's distance
        dict(dict.fromkeys(G.CASES, _NEAR), plane=_FAR, pit=None)),
    "footprint-edge coordinates (a, b) swapped": (
        ((schedule, "footprint_edge", "np.stack([a, b], axis=-1)",
          "np.stack([b, a], axis=-1)", 1),),
        # the pit's falloff is constant and its distance the end point's: no clip matters
        dict(dict.fromkeys(G.CASES, _FAR), pit=None)),
    "march_samples crossings + 1 -> + 2": (
        ((dense, "march_samples", "np.arange(1, int(np.floor(exact * rate)) + 1)",
          "np.arange(1, int(np.floor(exact * rate)) + 2)", 1),),
        # the pit has no near field
        dict(dict.fromkeys(G.CASES, _NEAR), plane=_FAR, pit=None)),
    "march_samples uniform start + 1 -> + 2": (
        ((dense, "march_samples", "np.arange(int(np.floor(exact / step)) + 1,",
          "np.arange(int(np.floor(exact / step)) + 2,", 1),),
        # unit_bins' near field (1 px) ends before the uniform samples begin
        dict(dict.fromkeys(G.CASES, _NEAR), plane=_FAR, pit=None, unit_bins=None)),
}
