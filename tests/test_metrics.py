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
    r, g, bl = heat[0, 0]
    assert bl > 0.3 and bl > 2 * r   # too bright -> blue
    r, g, bl = error_heatmap(b, a, limit=0.1)[0, 0]
    assert r > 0.3 and r > 2 * bl    # too dark -> red
    np.testing.assert_allclose(error_heatmap(a, a)[0, 0], 0.97, atol=0.03)  # white
    grey = error_heatmap(a, b, mask=np.zeros((4, 4), bool))
    np.testing.assert_allclose(grey, 0.5)


def test_bad_input():
    with pytest.raises(ValueError, match="same shape"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="empty"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((2, 2)), mask=np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="NaN"):
        mean_abs_error(np.zeros((2, 2)), np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="mask"):
        mean_abs_error(np.zeros((2, 2)), np.zeros((2, 2)), mask=np.ones(3, bool))


def test_heatmap_figure_has_a_colour_bar(tmp_path):
    from PIL import Image

    from ssffao.metrics import save_error_heatmap, save_png
    rng = np.random.default_rng(3)
    a = rng.random((27, 48))
    b = np.clip(a + rng.normal(0, 0.05, a.shape), 0, 1)
    p = tmp_path / "heat.png"
    save_error_heatmap(p, a, b, title="test")
    with Image.open(p) as im:
        rgb = np.asarray(im.convert("RGB"), float) / 255
    assert rgb.shape[1] > 48 * 5   # enlarged, with room for the bar
    # the colour bar holds both ends of the colour map: saturated red and blue columns
    red = (rgb[..., 0] > 0.5) & (rgb[..., 2] < 0.3)
    blue = (rgb[..., 2] > 0.4) & (rgb[..., 0] < 0.2)
    assert red.sum() > 50 and blue.sum() > 50
    with pytest.raises(ValueError, match=".png"):
        save_png(tmp_path / "a.jpg", a)
    assert not (tmp_path / "a.jpg").exists()
