import math

import numba
import numpy as np
import pytest

from ssffao.falloff import FALLOFF_NAMES, Falloff, falloff_eval, make_falloff


@pytest.mark.parametrize("name", FALLOFF_NAMES)
def test_named_falloffs_basic_properties(name):
    f = make_falloff(name, 2.0)
    d = np.linspace(0, 20, 2001)
    v = f(d)
    assert v[0] == 1.0
    assert np.all(np.diff(v) <= 1e-15)
    assert np.all((v >= 0) & (v <= 1))
    assert f(np.inf) == 0.0
    if f.finite_support:
        assert f.support == 2.0 and np.all(f(d[d >= 2.0]) == 0)
    else:
        assert math.isinf(f.support) and np.all(v > 0)


def test_named_formulas():
    d = np.array([0.0, 1.0, 3.0])
    np.testing.assert_allclose(make_falloff("rational", 2)(d), 1 / (1 + (d / 2) ** 2))
    np.testing.assert_allclose(make_falloff("linear", 2)(d), [1, 0.5, 0])
    np.testing.assert_allclose(make_falloff("smoothstep", 2)(d), [1, 0.5, 0])
    np.testing.assert_allclose(make_falloff("exponential", 2)(d), np.exp(-d / 2))
    np.testing.assert_allclose(make_falloff("constant", 2)(d), [1, 1, 0])


@pytest.mark.parametrize("name", FALLOFF_NAMES)
def test_numba_form_matches_numpy(name):
    f = make_falloff(name, 1.7)
    jf = f.jit()
    d = np.concatenate([np.linspace(0, 10, 101), [1.7, 1e6]])
    np.testing.assert_allclose([jf(x) for x in d], f(d), rtol=1e-12, atol=0)


def test_user_function_table_is_close_and_usable_in_numba():
    f = Falloff.from_function(lambda d: np.exp(-(d / 3.0) ** 2), 3.0)
    assert f.code == 5 and f.table_error < 1e-4
    d = np.linspace(0, 30, 777)
    jf = f.jit()
    np.testing.assert_allclose([jf(x) for x in d], f(d), atol=2 * f.table_error + 1e-12)

    @numba.njit
    def inside_kernel(code, radius, table, support, x):
        return falloff_eval(code, radius, table, support, x)

    assert inside_kernel(*f.kernel_args, 0.0) == pytest.approx(1.0)


def test_user_function_with_finite_support():
    f = Falloff.from_function(lambda d: np.clip(1 - d / 4, 0, 1) ** 2, 1.0, support=4.0)
    assert f.finite_support and f(5.0) == 0.0
    jf = f.jit()
    assert jf(5.0) == 0.0 and jf(2.0) == pytest.approx(0.25, abs=1e-5)


@pytest.mark.parametrize("func, match", [
    (lambda d: np.full_like(d, 0.5), "F\\(0\\) = 1"),
    (lambda d: 1 + 0.1 * np.sin(d), "\\[0, 1\\]"),
    (lambda d: np.where(d < 1, 1.0, 0.0) + np.where(d > 2, 0.5, 0.0), "non-increasing"),
    (lambda d: np.full_like(d, np.nan), "non-finite"),
])
def test_bad_user_functions_are_rejected(func, match):
    with pytest.raises(ValueError, match=match):
        Falloff.from_function(func, 1.0)


def test_bad_names_and_radii():
    with pytest.raises(ValueError, match="unknown falloff"):
        make_falloff("gaussian", 1.0)
    for r in (0, -1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="radius"):
            make_falloff("rational", r)
    with pytest.raises(TypeError):
        make_falloff(3, 1.0)


def test_scaled_falloff_is_scale_invariant():
    f = make_falloff("rational", 2.0)
    g = f.scaled(10.0)
    d = np.linspace(0, 5, 11)
    np.testing.assert_allclose(g(10 * d), f(d))
    u = Falloff.from_function(lambda d: 1 / (1 + d), 1.0)
    np.testing.assert_allclose(u.scaled(3.0)(3 * d), u(d))


def test_a_user_falloff_of_a_huge_radius_tabulates_without_a_warning():
    """The table's last node (t = 1) is inf; for a radius of 1e160 its quotient overflowed
    and NumPy warned on every such falloff (the node is inf either way)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = Falloff.from_function(lambda d: 1.0 / (1.0 + (d / 1e160) ** 2), 1e160)
    assert np.isfinite(f.table).all() and f.table[0] == 1.0
