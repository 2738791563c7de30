"""ssffao.constants: every tolerance in one place, each with its row in the module's table
(value, unit, float32 counterpart), and no tolerance written as a bare literal elsewhere."""

from __future__ import annotations

import re
import tokenize
from pathlib import Path

import numpy as np
import pytest

import ssffao
from ssffao import constants as C

PACKAGE = Path(ssffao.__file__).resolve().parent

# files whose small literals are not tolerances of the code
_NOT_TOLERANCES = {
    "bench/plots.py": "the y axis of an empty plot still spans something",
    "testing/strategies.py": "ranges of generated inputs",
    "testing/tolerances.py": "false occlusion measured per method (measurements)",
}


def _table_rows():
    """``{name: (value, unit, float32)}`` of the module docstring's table (continuation
    lines joined)."""
    rows, name = {}, None
    lines = C.__doc__.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("name "))
    cols = [m.start() for m in re.finditer(r"=+", lines[start - 1])]
    for line in lines[start + 2:]:
        if not line.strip() or line.startswith(("=", "-", "**")):
            continue
        cells = [line[a:b].strip() for a, b in zip(cols, cols[1:] + [None])]
        if cells[0]:
            name = cells[0].strip("`")
            rows[name] = cells[1:]
        else:
            rows[name] = [(old + " " + new).strip() for old, new in zip(rows[name], cells[1:])]
    return rows


def test_every_constant_has_its_row_with_its_value():
    rows = _table_rows()
    assert set(rows) == set(C.__all__)
    for name in C.__all__:
        value, unit, f32 = rows[name]
        assert unit and f32, name
        written = eval(value.strip("`"), {"sin": np.sin})
        assert written == getattr(C, name), (name, value)


def test_every_constant_has_a_reason():
    src = (PACKAGE / "constants.py").read_text()
    for name in C.__all__:
        m = re.search(rf"((?:#: .*\n)+){name} = ", src)
        assert m, f"{name} has no #: comment saying why it is there"


@pytest.mark.parametrize("module, names", [
    ("ssffao.geometry", ["HULL_TOL"]),
    ("ssffao.gbuffer", ["TIE_RTOL", "ORTHO_PIXEL_RANGE"]),
    ("ssffao.reference.slices", ["CLIP_EPS", "NARROW_INTERVAL", "NARROW_SIN", "K2_NEGLIGIBLE"]),
    ("ssffao.fast.slices", ["CLIP_EPS", "NARROW_SIN", "K2_NEGLIGIBLE"]),
    ("ssffao.camera", ["FOCAL_RANGE", "ASPECT_LIMIT"]),
    ("ssffao.raytrace", ["ORIGIN_OFFSET", "INSIDE_PROBE"]),
    ("ssffao.testing", ["AO_ATOL"]),
])
def test_old_names_are_the_constants(module, names):
    import importlib
    mod = importlib.import_module(module)
    for name in names:
        assert getattr(mod, name) is getattr(C, name), (module, name)


def test_no_tolerance_literal_outside_the_module():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel == "constants.py" or rel in _NOT_TOLERANCES:
            continue
        with open(path, encoding="utf-8") as f:
            for tok in tokenize.generate_tokens(f.readline):
                if tok.type == tokenize.NUMBER and re.fullmatch(r"1e-\d+", tok.string.lower()):
                    found.append(f"{rel}:{tok.start[0]}: {tok.string}")
    assert not found, "tolerances belong in ssffao/constants.py: " + ", ".join(found)


def test_no_sheet_point_lies_exactly_at_the_edge_tolerance(rng):
    """The sheet sampler's edge tests compare a coordinate's distance to a pixel-centre
    column, row or diagonal, ``|x - round(x)|``, with ``<= HULL_TOL``. Inside the hull a
    coordinate ``x = u - 1/2`` is a multiple of 2^-54 px, and so is that distance (an
    exact difference of such numbers), while ``HULL_TOL`` is not: no point lies exactly
    at it, and ``<`` and ``<=`` decide alike (docs/ALGORITHM.md, section 8). A tolerance
    that were a multiple would make the comparison's strictness part of the answer,
    which no test pins down."""
    tol = C.HULL_TOL
    assert 0 < tol < 0.25
    assert np.ldexp(tol, 54) % 1 != 0
    # the premise, on screen coordinates u of every size within a few tolerances of a
    # pixel centre: the distance of x = u - 1/2 (and of a difference x - y, the diagonal
    # test's) to the lattice is a multiple of 2^-54, so never the tolerance itself
    centre = np.floor(np.concatenate([rng.uniform(0, 4, 20000), rng.uniform(4, 1e4, 20000)]))
    u = centre + 0.5 + rng.choice([1.0, -1.0, 0.5, -0.5, 2.0, 0.999, 1.001], centre.size) * tol
    x = u - 0.5
    for d in (x, x - x[::-1]):
        dist = np.abs(d - np.round(d))
        assert np.all(np.ldexp(dist, 54) % 1 == 0)
        assert np.all(dist <= 4.01 * tol) and not np.any(dist == tol)
