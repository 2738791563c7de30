"""The scalar validators every module uses (ssffao.validation)."""

import math

import numpy as np
import pytest

from ssffao import validation as V


@pytest.mark.parametrize("value", [2, 2.5, np.float32(2.5), np.int64(3), np.array(1.5),
                                   np.array([4.0]), -1e300])
def test_real_accepts_numbers(value):
    assert isinstance(V.real(value, "x"), float)


@pytest.mark.parametrize("value, error, message", [
    ("2", TypeError, "x must be a number, got '2'"),
    (True, TypeError, "x must be a number"),
    (None, TypeError, "x must be a number"),
    (np.array("2"), TypeError, "array of dtype <U1"),
    (np.ones(2), TypeError, "single number"),
    (math.nan, ValueError, "x must be finite"),
    (math.inf, ValueError, "x must be finite"),
    (10 ** 400, ValueError, "integer of 401 digits"),
])
def test_real_refuses_what_is_not_a_finite_number(value, error, message):
    with pytest.raises(error, match=message):
        V.real(value, "x")


def test_ranges_say_which_side():
    assert V.real(math.inf, "x", finite=False) == math.inf
    with pytest.raises(ValueError, match="x must be positive, got 0"):
        V.positive(0, "x")
    with pytest.raises(ValueError, match="x must be below 180, got 180"):
        V.positive(180, "x", hi=180, hi_open=True)
    with pytest.raises(ValueError, match="x must be >= 1, got 0"):
        V.integer(0, "x", lo=1)
    with pytest.raises(ValueError, match="x must be <= 4, got 5"):
        V.integer(5, "x", hi=4)
    assert V.real(0.0, "x", lo=0.0) == 0.0
    # a closed range on both sides names both ends; integer ends are written whole
    with pytest.raises(ValueError, match="x must be between 0 and 1048576, got -1"):
        V.integer(-1, "x", lo=0, hi=1 << 20)
    with pytest.raises(ValueError, match="x must be between 0 and 64, got 65.0"):
        V.real(65, "x", lo=0.0, hi=64.0)
    with pytest.raises(ValueError, match="x must be below 60, got 60.0"):
        V.positive(60, "x", hi=60.0, hi_open=True)


def test_integer():
    assert V.integer(3.0, "g") == 3 and isinstance(V.integer(np.int32(3), "g"), int)
    for bad in (1.7, math.inf, math.nan):
        with pytest.raises(ValueError, match="g must be an integer"):
            V.integer(bad, "g")
    with pytest.raises(TypeError):
        V.integer(True, "g")


def test_boolean_vector_choice():
    assert V.boolean(np.bool_(True), "b") is True
    with pytest.raises(TypeError, match="b must be True or False"):
        V.boolean(1, "b")
    assert V.vector([1, 2, 3], "v") == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="list of 3 numbers, got 2"):
        V.vector([1, 2], "v")
    with pytest.raises(ValueError, match=r"v\[1\] must be finite"):
        V.vector([1, math.nan, 3], "v")
    with pytest.raises(TypeError):
        V.vector("abc", "v")
    assert V.choice("a", "c", ("a", "b")) == "a"
    with pytest.raises(ValueError, match="c must be one of 'a', 'b', got 'z'"):
        V.choice("z", "c", ("a", "b"))
