import numpy as np
import pytest

from ssffao.metrics import (bias, error_heatmap, error_image, error_summary, mean_abs_error,
                            share_below)


def test_known_values():
    a = np.array([[0.5, 0.5], [0.5, 0.5]])
    b = np.array([[0.5, 0.6], [0.52, 0.4]])
    assert mean_abs_error(a, b) == pytest.approx((0 + 0.1 + 0.02 + 0.1) / 4)
    assert share_below(a, b) == pytest.approx(0.5)
    assert bias(a, b) == pytest.approx((0 + 0.1 + 0.02 - 0.1) / 4)
    m = np.array([[True, False], [True, False]])
    assert mean_abs_error(a, b, mask=m) == pytest.approx(0.01)
    s = error_summary(a, b, mask=m)
    assert s["pixels"] == 2 and s["e_5"] == 1.0


def test_images():
    a = np.zeros((4, 4))
    b = np.full((4, 4), 0.1)
    img = error_image(a, b)
    np.testing.assert_allclose(img, 0.5)
    heat = error_heatmap(a, b, limit=0.1)
    assert heat.shape == (4, 4, 3)
    np.testing.assert_allclose(heat[0, 0], [0, 0, 1])   # too bright -> blue


def test_bad_input():
    with pytest.raises(ValueError, match="same shape"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="empty"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((2, 2)), mask=np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="NaN"):
        mean_abs_error(np.zeros((2, 2)), np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="mask"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((2, 2)), mask=np.ones(3, bool))
