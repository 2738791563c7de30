"""Tests of ssffao.io: image, depth PNG, AO and camera JSON file formats."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from ssffao import io as sio
from ssffao.camera import (
    OrthographicCamera,
    PerspectiveCamera,
    orthographic_projection_matrix,
    perspective_projection_matrix,
    ray_length_from_linear_depth,
    window_from_linear_depth,
    ndc_from_linear_depth,
)

FLOAT_EXTS = [".npy", ".npz", ".pfm", ".exr"]


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def special_array(rng, shape=(5, 7)):
    """A non-symmetric float32 array with inf, -inf, NaNs (one with a payload)."""
    a = (rng.random(shape) * 10).astype(np.float32)
    a[0, 0] = np.inf
    a[0, 1] = -np.inf
    a[1, 2] = np.nan
    a.view(np.uint32)[2, 3] = 0x7FC00123  # NaN with a payload
    a.view(np.uint32)[3, 1] = 0xFFC00000  # negative quiet NaN
    a[-1, -1] = 1e-40  # a denormal
    return a


def no_temp_files(folder):
    return [n for n in os.listdir(folder) if n.endswith(".tmp") or n.startswith(".")]


# -- float formats ----------------------------------------------------------------------

@pytest.mark.parametrize("ext", FLOAT_EXTS)
def test_float_round_trip_bit_exact(tmp_path, ext):
    rng = np.random.default_rng(1)
    a = special_array(rng)
    p = tmp_path / f"img{ext}"
    sio.write_image(p, a)
    b = sio.read_image(p)
    assert b.dtype == np.float32 and b.shape == a.shape
    np.testing.assert_array_equal(bits(b), bits(a))
    assert no_temp_files(tmp_path) == []


@pytest.mark.parametrize("ext", FLOAT_EXTS)
def test_orientation_top_row_stays_top(tmp_path, ext):
    h, w = 4, 6
    a = (np.arange(h * w, dtype=np.float32).reshape(h, w) * 10 + 1)
    a[0, :] += 1000  # a marked top row
    p = tmp_path / f"o{ext}"
    sio.write_image(p, a)
    b = sio.read_image(p)
    np.testing.assert_array_equal(b, a)
    assert b[0, 0] == a[0, 0] and b[0, -1] == a[0, -1] and b[-1, 0] == a[-1, 0]


@pytest.mark.parametrize("ext", FLOAT_EXTS + [".png"])
def test_non_contiguous_input_keeps_orientation(tmp_path, ext):
    """Views (flipped, transposed, strided) are written as the array they show."""
    base = np.arange(48, dtype=np.float32).reshape(6, 8) + 1
    views = [base[::-1], base.T, base[::2, 1::3], np.asfortranarray(base)]
    for v in views:
        p = tmp_path / f"v{ext}"
        if ext == ".png":
            sio.write_image(p, v.astype(np.uint16))
        else:
            sio.write_image(p, v)
        np.testing.assert_array_equal(sio.read_image(p), v)
    n = np.arange(2 * 3 * 3, dtype=np.float32).reshape(3, 2, 3).transpose(1, 0, 2)
    if ext != ".png":
        sio.write_image(tmp_path / f"n{ext}", n)
        np.testing.assert_array_equal(sio.read_image(tmp_path / f"n{ext}"), n)


@pytest.mark.parametrize("ext", FLOAT_EXTS)
def test_three_channel_round_trip(tmp_path, ext):
    rng = np.random.default_rng(2)
    n = rng.normal(size=(3, 5, 3)).astype(np.float32)
    n[0, 0, 1] = np.inf
    n[1, 1, 2] = np.nan
    p = tmp_path / f"normals{ext}"
    sio.write_image(p, n)
    b = sio.read_image(p)
    assert b.shape == (3, 5, 3) and b.dtype == np.float32
    np.testing.assert_array_equal(bits(b), bits(n))


@pytest.mark.parametrize("ext", [".npy", ".npz"])
def test_numpy_formats_keep_dtype(tmp_path, ext):
    rng = np.random.default_rng(3)
    for dtype in (np.float64, np.float16, np.uint16, np.int32):
        a = (rng.random((4, 3)) * 100).astype(dtype)
        p = tmp_path / f"a{ext}"
        sio.write_image(p, a)
        b = sio.read_image(p)
        assert b.dtype == dtype
        np.testing.assert_array_equal(b, a)


def test_float64_is_stored_as_float32_in_pfm_and_exr(tmp_path):
    a = np.array([[1.0, 1 / 3], [np.inf, 2.5]])
    for ext in (".pfm", ".exr"):
        sio.write_image(tmp_path / f"f{ext}", a)
        b = sio.read_image(tmp_path / f"f{ext}")
        assert b.dtype == np.float32
        np.testing.assert_array_equal(b, a.astype(np.float32))


def test_npz_keys(tmp_path):
    a = np.arange(6.0).reshape(2, 3)
    p = tmp_path / "k.npz"
    np.savez(p, ao=a, other=a + 1)
    np.testing.assert_array_equal(sio.read_image(p), a)  # "ao" preferred
    np.testing.assert_array_equal(sio.read_image(p, key="other"), a + 1)
    np.savez(p, depth=a + 5, ao=a)
    np.testing.assert_array_equal(sio.read_image(p), a + 5)  # "depth" first
    np.savez(p, x=a)
    np.testing.assert_array_equal(sio.read_image(p), a)  # the only array
    np.savez(p, x=a, y=a)
    with pytest.raises(ValueError, match="key="):
        sio.read_image(p)
    with pytest.raises(ValueError, match="no array 'z'"):
        sio.read_image(p, key="z")
    sio.write_image(p, a, key="ao", compressed=False)
    with np.load(p) as z:
        assert z.files == ["ao"]


def test_pfm_file_layout(tmp_path):
    """Rows are stored bottom to top, little-endian, with a negative scale."""
    a = np.array([[1, 2, 3], [4, 5, 6]], np.float32)
    p = tmp_path / "l.pfm"
    sio.write_pfm(p, a)
    data = p.read_bytes()
    assert data.startswith(b"Pf\n3 2\n-1.0\n")
    body = np.frombuffer(data[len(b"Pf\n3 2\n-1.0\n"):], "<f4")
    np.testing.assert_array_equal(body, [4, 5, 6, 1, 2, 3])
    sio.write_pfm(p, np.stack([a, a, a], -1))
    assert p.read_bytes().startswith(b"PF\n3 2\n-1.0\n")


def test_pfm_big_endian_foreign_file(tmp_path):
    rows_bottom_up = np.array([[4, 5, 6], [1, 2, np.nan]], ">f4")
    p = tmp_path / "be.pfm"
    p.write_bytes(b"Pf\n3 2\n1.0\n" + rows_bottom_up.tobytes())
    b = sio.read_pfm(p)
    assert b.dtype == np.float32 and b.dtype.isnative
    np.testing.assert_array_equal(b, [[1, 2, np.nan], [4, 5, 6]])


def test_exr_layout_and_options(tmp_path):
    OpenEXR = pytest.importorskip("OpenEXR")

    rng = np.random.default_rng(4)
    a = special_array(rng, (6, 4))
    p = tmp_path / "y.exr"
    sio.write_exr(p, a, compression="piz", metadata={"ssffao:kind": "depth"})
    with OpenEXR.File(str(p), separate_channels=True) as f:
        chans = f.channels()
        assert list(chans) == ["Y"]
        y = chans["Y"].pixels
        assert y.dtype == np.float32
        np.testing.assert_array_equal(bits(y), bits(a))  # row 0 = top
    assert sio.read_metadata(p)["ssffao:kind"] == "depth"
    sio.write_exr(p, np.dstack([a, 2 * a, 3 * a]))
    with OpenEXR.File(str(p), separate_channels=True) as f:
        assert sorted(f.channels()) == ["B", "G", "R"]
        np.testing.assert_array_equal(f.channels()["G"].pixels, (2 * a).astype(np.float32))
    with pytest.raises(ValueError, match="compression"):
        sio.write_exr(p, a, compression="dwaa")


def test_exr_half(tmp_path):
    a = np.array([[0.5, np.inf], [np.nan, 100.25]], np.float32)
    p = tmp_path / "h.exr"
    sio.write_image(p, a, half=True)
    b = sio.read_image(p)
    assert b.dtype == np.float16
    np.testing.assert_array_equal(b, a.astype(np.float16))
    with pytest.raises(ValueError, match="float16 range"):
        sio.write_exr(p, np.array([[1.0, 70000.0]]), half=True)


def test_exr_foreign_channels(tmp_path):
    OpenEXR = pytest.importorskip("OpenEXR")

    z = np.arange(6, dtype=np.float32).reshape(2, 3)
    p = tmp_path / "z.exr"
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {"Z": z}) as f:
        f.write(str(p))
    np.testing.assert_array_equal(sio.read_image(p), z)  # the only channel
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {"Z": z, "A": z + 1}) as f:
        f.write(str(p))
    with pytest.raises(ValueError, match="channel="):
        sio.read_image(p)
    np.testing.assert_array_equal(sio.read_exr(p, channel="A"), z + 1)
    with pytest.raises(ValueError, match="no channel 'Q'"):
        sio.read_exr(p, channel="Q")


def test_png_raw_round_trip(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(5)
    cases = [rng.integers(0, 65536, (5, 7)).astype(np.uint16),
             rng.integers(0, 256, (5, 7)).astype(np.uint8),
             rng.integers(0, 256, (5, 7, 3)).astype(np.uint8)]
    for a in cases:
        p = tmp_path / "raw.png"
        sio.write_image(p, a, metadata={"note": "hello"})
        b = sio.read_image(p)
        assert b.dtype == a.dtype and b.shape == a.shape
        np.testing.assert_array_equal(b, a)
        with Image.open(p) as im:  # orientation as other tools see it
            np.testing.assert_array_equal(np.asarray(im), a)
        assert sio.read_metadata(p)["note"] == "hello"
    with pytest.raises(TypeError, match="uint8 or uint16"):
        sio.write_image(tmp_path / "bad.png", np.zeros((2, 2), np.int64))
    with pytest.raises(TypeError, match="uint8 or uint16"):
        sio.write_image(tmp_path / "bad.png", np.zeros((2, 2, 3), np.uint16))


def test_write_validation(tmp_path):
    with pytest.raises(ValueError, match="unsupported image format '.jpg'"):
        sio.write_image(tmp_path / "a.jpg", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="unsupported image format"):
        sio.read_image(tmp_path / "a.bmp")
    with pytest.raises(ValueError, match=r"\(H, W\) or"):
        sio.write_image(tmp_path / "a.npy", np.zeros((2, 2, 4)))
    with pytest.raises(TypeError, match="floating point"):
        sio.write_image(tmp_path / "a.pfm", np.zeros((2, 2), np.int32))
    with pytest.raises(TypeError, match="floating point"):
        sio.write_image(tmp_path / "a.exr", np.zeros((2, 2), np.int32))
    with pytest.raises(TypeError, match="unknown option"):
        sio.write_image(tmp_path / "a.pfm", np.zeros((2, 2)), half=True)
    assert os.listdir(tmp_path) == []


def test_extension_is_case_insensitive(tmp_path):
    a = np.arange(4.0, dtype=np.float32).reshape(2, 2)
    for ext in (".NPY", ".Pfm", ".EXR", ".TIF"):
        sio.write_image(tmp_path / f"u{ext}", a)
        np.testing.assert_array_equal(sio.read_image(tmp_path / f"u{ext}"), a)


# -- 16-bit depth PNG ------------------------------------------------------------------

def depth_with_sky(rng, shape=(24, 32), lo=0.5, hi=80.0):
    d = rng.uniform(lo, hi, shape)
    d[0, :5] = np.inf
    d[7, 9] = np.inf
    d[-1, -1] = lo
    d[-1, -2] = hi
    return d


@pytest.mark.parametrize("encoding", ["linear", "inverse"])
def test_depth_png_round_trip_within_quantisation(tmp_path, encoding):
    from PIL import Image

    rng = np.random.default_rng(6)
    d = depth_with_sky(rng)
    p = tmp_path / "d.png"
    sio.write_depth_png(p, d, encoding=encoding)
    with Image.open(p) as im:
        assert im.mode == "I;16"
        codes = np.asarray(im)
    assert (codes[np.isinf(d)] == 0).all() and (codes[np.isfinite(d)] >= 1).all()
    e = sio.read_depth_png(p)
    assert e.dtype == np.float64 and e.shape == d.shape
    sky = np.isinf(d)
    np.testing.assert_array_equal(np.isinf(e), sky)
    assert np.isposinf(e[sky]).all()
    near, far = d[~sky].min(), d[~sky].max()
    meta = sio.read_metadata(p)
    assert meta["ssffao:encoding"] == encoding
    assert float(meta["ssffao:near"]) == near and float(meta["ssffao:far"]) == far
    n = 65534
    if encoding == "linear":
        step = (far - near) / n
        err = np.abs(e[~sky] - d[~sky])
    else:
        step = (1 / near - 1 / far) / n
        err = np.abs(1 / e[~sky] - 1 / d[~sky])
    assert err.max() <= step / 2 * (1 + 1e-6)
    assert err.max() > 0  # it really is quantised
    # the range ends are exact
    assert e[-1, -1] == pytest.approx(near, rel=1e-12)
    assert e[-1, -2] == pytest.approx(far, rel=1e-12)
    # read_image decodes depth PNGs too
    np.testing.assert_array_equal(sio.read_image(p), e)


def test_read_image_decodes_an_ssffao_png_once(tmp_path, monkeypatch):
    """``read_image`` of a depth or AO PNG reads and decodes the file once (it once
    decoded it a second time to apply the encoding), with the readers' own results."""
    import ssffao.io.png as png
    rng = np.random.default_rng(3)
    d = 1 + rng.random((6, 8))
    sio.write_depth_png(tmp_path / "d.png", d)
    sio.write_ao_png(tmp_path / "a.png", rng.random((6, 8)))
    calls = []
    real = png.read_png
    monkeypatch.setattr(png, "read_png", lambda *a, **k: calls.append(a) or real(*a, **k))
    for name, reader in (("d.png", png.read_depth_png), ("a.png", png.read_ao_png)):
        calls.clear()
        got = sio.read_image(tmp_path / name)
        assert len(calls) == 1
        np.testing.assert_array_equal(got, reader(tmp_path / name))


def test_depth_png_inverse_is_finer_near_the_camera(tmp_path):
    d = np.array([[1.0, 1.0001, 50.0, 100.0]])
    errs = {}
    for enc in ("linear", "inverse"):
        sio.write_depth_png(tmp_path / f"{enc}.png", d, encoding=enc)
        errs[enc] = np.abs(sio.read_depth_png(tmp_path / f"{enc}.png") - d)
    assert errs["inverse"][0, 1] < errs["linear"][0, 1]


def test_depth_png_explicit_range_and_errors(tmp_path):
    rng = np.random.default_rng(7)
    d = depth_with_sky(rng, lo=2.0, hi=10.0)
    p = tmp_path / "r.png"
    sio.write_depth_png(p, d, near=1.0, far=20.0)
    meta = sio.read_metadata(p)
    assert (meta["ssffao:near"], meta["ssffao:far"]) == ("1.0", "20.0")
    e = sio.read_depth_png(p)
    sky = np.isinf(d)
    np.testing.assert_array_equal(np.isinf(e), sky)
    assert np.abs(e[~sky] - d[~sky]).max() <= 19 / 65534 / 2 * 1.000001
    with pytest.raises(ValueError, match="outside the encoding range"):
        sio.write_depth_png(p, d, near=3.0)
    with pytest.raises(ValueError, match="NaN"):
        sio.write_depth_png(p, np.array([[1.0, np.nan]]))
    with pytest.raises(ValueError, match="positive"):
        sio.write_depth_png(p, np.array([[1.0, 0.0]]))
    with pytest.raises(ValueError, match="positive"):
        sio.write_depth_png(p, np.array([[1.0, -np.inf]]))
    with pytest.raises(ValueError, match="encoding must be"):
        sio.write_depth_png(p, d, encoding="log")
    with pytest.raises(ValueError, match="far"):
        sio.write_depth_png(p, d, near=5.0, far=4.0)


def test_depth_png_constant_and_all_sky(tmp_path):
    p = tmp_path / "c.png"
    for enc in ("linear", "inverse"):
        sio.write_depth_png(p, np.full((3, 4), 7.5), encoding=enc)
        np.testing.assert_array_equal(sio.read_depth_png(p), 7.5)
    sio.write_depth_png(p, np.full((3, 4), np.inf))
    assert np.isposinf(sio.read_depth_png(p)).all()


def test_depth_png_without_metadata(tmp_path):
    p = tmp_path / "plain.png"
    codes = np.array([[0, 1, 65535], [100, 200, 300]], np.uint16)
    sio.write_image(p, codes)
    with pytest.raises(ValueError, match=r"ssffao:encoding.*encoding=") as exc:
        sio.read_depth_png(p)
    assert str(p) in str(exc.value)
    d = sio.read_depth_png(p, encoding="linear", near=1.0, far=2.0)
    assert d[0, 0] == np.inf and d[0, 1] == 1.0 and d[0, 2] == 2.0
    # explicit arguments override stored values
    sio.write_depth_png(p, np.array([[1.0, 3.0]]))
    np.testing.assert_allclose(sio.read_depth_png(p, near=2.0, far=4.0), [[2.0, 4.0]])
    # an 8-bit PNG is not a depth PNG
    sio.write_image(p, codes.astype(np.uint8))
    with pytest.raises(ValueError, match="16-bit"):
        sio.read_depth_png(p, encoding="linear", near=1.0, far=2.0)


# -- AO ----------------------------------------------------------------------------------

@pytest.mark.parametrize("nbits", [8, 16])
def test_ao_png_round_trip(tmp_path, nbits):
    from PIL import Image

    rng = np.random.default_rng(8)
    ao = rng.random((9, 11))
    ao[0, 0], ao[0, 1] = 0.0, 1.0
    p = tmp_path / "ao.png"
    sio.write_ao_png(p, ao, bits=nbits)
    with Image.open(p) as im:
        assert im.mode == ("L" if nbits == 8 else "I;16")
    b = sio.read_ao_png(p)
    assert b.dtype == np.float32 and b.shape == ao.shape
    assert np.abs(b - ao).max() <= 0.5 / (2 ** nbits - 1) + 1e-7
    assert b[0, 0] == 0 and b[0, 1] == 1
    assert sio.read_metadata(p)["ssffao:kind"] == "ao"
    np.testing.assert_array_equal(sio.read_image(p), b)
    with pytest.raises(ValueError, match="not depth"):
        sio.read_depth_png(p)


def test_ao_png_validation(tmp_path):
    p = tmp_path / "ao.png"
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        sio.write_ao_png(p, np.array([[0.5, 1.5]]))
    with pytest.raises(ValueError, match="NaN"):
        sio.write_ao_png(p, np.array([[0.5, np.nan]]))
    with pytest.raises(ValueError, match="bits"):
        sio.write_ao_png(p, np.array([[0.5, 0.5]]), bits=12)
    sio.write_ao_png(p, np.array([[-1e-9, 1 + 1e-9]]))  # rounding noise is clipped
    np.testing.assert_array_equal(sio.read_ao_png(p), [[0, 1]])


@pytest.mark.parametrize("ext", [".npy", ".npz", ".pfm", ".exr", ".png"])
def test_save_load_ao(tmp_path, ext):
    rng = np.random.default_rng(9)
    ao = rng.random((6, 10))
    p = tmp_path / f"ao{ext}"
    sio.save_ao(p, ao)
    b = sio.load_ao(p)
    assert b.dtype == np.float32 and b.shape == ao.shape
    tol = 0.5 / 255 + 1e-7 if ext == ".png" else 0
    np.testing.assert_allclose(b, ao.astype(np.float32), atol=tol, rtol=0)
    if ext == ".npz":
        with np.load(p) as z:
            assert z.files == ["ao"]
    assert no_temp_files(tmp_path) == []


def test_save_ao_exr_half_and_png16(tmp_path):
    ao = np.linspace(0, 1, 12).reshape(3, 4)
    sio.save_ao(tmp_path / "a.exr", ao, half=True)
    np.testing.assert_allclose(sio.load_ao(tmp_path / "a.exr"), ao, atol=1e-3)
    sio.save_ao(tmp_path / "a.png", ao, bits=16)
    np.testing.assert_allclose(sio.load_ao(tmp_path / "a.png"), ao, atol=1e-5)


def test_load_ao_rejects_bad_values(tmp_path):
    p = tmp_path / "bad.npy"
    np.save(p, np.array([[0.5, 2.0]]))
    with pytest.raises(ValueError, match="bad.npy"):
        sio.load_ao(p)
    np.save(p, np.stack([np.zeros((2, 2)), np.ones((2, 2)), np.zeros((2, 2))], -1))
    with pytest.raises(ValueError, match="channels differ"):
        sio.load_ao(p)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        sio.save_ao(tmp_path / "x.npy", np.array([[0.5, -0.5]]))


# -- camera JSON -----------------------------------------------------------------------

def write_json(tmp_path, obj, name="cam.json"):
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


def assert_camera_equal(a, b):
    assert type(a) is type(b)
    for k, v in a.to_dict().items():
        assert b.to_dict()[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


@pytest.mark.parametrize("camera", [PerspectiveCamera(500.0, 480.5, 321.25, 239.75),
                                    OrthographicCamera(0.01, 0.02, 64.0, 32.5)])
def test_camera_json_intrinsics_round_trip(tmp_path, camera):
    p = tmp_path / "c.json"
    sio.write_camera_json(p, camera, gx=8, gy=4, size=(660, 500), depth_kind="ray_length")
    r = sio.read_camera_json(p)
    assert r["camera"] == camera  # floats are written exactly
    assert (r["gx"], r["gy"], r["size"]) == (8, 4, (660, 500))
    assert r["projection"] is None and r["depth_kind"] == "ray_length"
    assert r["background"] is None
    obj = json.loads(p.read_text())
    assert obj["type"] == ("perspective" if camera.is_perspective else "orthographic")
    assert obj["guard"] == [8, 4]
    # defaults: no size, no guard
    sio.write_camera_json(p, camera)
    r = sio.read_camera_json(p)
    assert r["camera"] == camera and (r["gx"], r["gy"], r["size"]) == (0, 0, None)
    assert r["depth_kind"] == "linear"
    assert no_temp_files(tmp_path) == []


def test_camera_json_fov_form(tmp_path):
    p = write_json(tmp_path, {"type": "perspective", "vfov_deg": 60.0, "width": 640,
                              "height": 480, "guard": [16, 12]})
    r = sio.read_camera_json(p)
    assert_camera_equal(r["camera"], PerspectiveCamera.from_fov(60.0, 640, 480, gx=16, gy=12))
    assert r["camera"].cx == 336 and r["camera"].cy == 252
    assert r["camera"].fy == pytest.approx(240 / math.tan(math.radians(30)))
    assert (r["gx"], r["gy"], r["size"]) == (16, 12, (672, 504))
    p = write_json(tmp_path, {"type": "perspective", "vfov_deg": 45, "hfov_deg": 70,
                              "width": 320, "height": 200})
    r = sio.read_camera_json(p)
    assert_camera_equal(r["camera"], PerspectiveCamera.from_fov(45, 320, 200, hfov_deg=70))
    assert r["size"] == (320, 200)


def test_camera_json_ortho_extent_form(tmp_path):
    p = write_json(tmp_path, {"type": "orthographic", "view_height": 4.0, "width": 200,
                              "height": 100, "guard_fraction": 0.1, "_comment": "ignored"})
    r = sio.read_camera_json(p)
    assert (r["gx"], r["gy"]) == (20, 10)
    assert_camera_equal(r["camera"], OrthographicCamera.from_extent(4.0, 200, 100, gx=20, gy=10))
    assert r["size"] == (240, 120)


def test_camera_json_guard_fraction_rounding(tmp_path):
    p = write_json(tmp_path, {"type": "perspective", "vfov_deg": 50, "width": 101,
                              "height": 75, "guard_fraction": 0.05})
    r = sio.read_camera_json(p)
    assert (r["gx"], r["gy"]) == (5, 4)  # 5.05 -> 5, 3.75 -> 4
    # whole-buffer forms: inner size W / (1 + 2 f)
    p = write_json(tmp_path, {"type": "perspective", "fx": 100, "fy": 100, "cx": 60,
                              "cy": 60, "width": 120, "height": 120, "guard_fraction": 0.1})
    r = sio.read_camera_json(p)
    assert (r["gx"], r["gy"], r["size"]) == (10, 10, (120, 120))


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_camera_json_projection_form(tmp_path, kind):
    w, h = 96, 64
    if kind == "perspective":
        cam = PerspectiveCamera(80.0, 82.0, 47.5, 33.0)
        proj = perspective_projection_matrix(80.0, 82.0, 47.5, 33.0, w, h, 0.1, 100.0)
    else:
        cam = OrthographicCamera(0.05, 0.05, 48.0, 32.0)
        proj = orthographic_projection_matrix(0.05, 0.05, 48.0, 32.0, w, h, 0.5, 20.0)
    p = write_json(tmp_path, {"type": kind, "projection": proj.ravel().tolist(), "width": w,
                              "height": h, "guard": [4, 2], "depth": "gl_window"})
    r = sio.read_camera_json(p)
    assert_camera_equal(r["camera"], cam)
    np.testing.assert_array_equal(r["projection"], proj)
    assert (r["gx"], r["gy"], r["size"], r["depth_kind"]) == (4, 2, (w, h), "gl_window")
    # nested 4x4 lists are accepted too
    p = write_json(tmp_path, {"type": kind, "projection": proj.tolist(), "width": w,
                              "height": h, "depth": "ndc", "background": 1.0})
    r = sio.read_camera_json(p)
    np.testing.assert_array_equal(r["projection"], proj)
    assert r["background"] == 1.0
    # write_camera_json writes the projection form and reads it back
    sio.write_camera_json(tmp_path / "w.json", cam, gx=4, gy=2, size=(w, h), projection=proj,
                          depth_kind="ndc", background=1.0)
    obj = json.loads((tmp_path / "w.json").read_text())
    assert len(obj["projection"]) == 16 and "fx" not in obj and "sx" not in obj
    r = sio.read_camera_json(tmp_path / "w.json")
    assert_camera_equal(r["camera"], cam)
    np.testing.assert_array_equal(r["projection"], proj)
    assert (r["depth_kind"], r["background"]) == ("ndc", 1.0)


def test_write_camera_json_validation(tmp_path):
    cam = PerspectiveCamera(80.0, 82.0, 47.5, 33.0)
    proj = perspective_projection_matrix(80.0, 82.0, 47.5, 33.0, 96, 64, 0.1, 100.0)
    p = tmp_path / "c.json"
    with pytest.raises(ValueError, match="does not match the projection"):
        sio.write_camera_json(p, PerspectiveCamera(70.0, 82.0, 47.5, 33.0), size=(96, 64),
                              projection=proj)
    with pytest.raises(ValueError, match="size"):
        sio.write_camera_json(p, cam, projection=proj)
    with pytest.raises(ValueError, match="'depth'"):
        sio.write_camera_json(p, cam, depth_kind="gl_window")
    with pytest.raises(ValueError, match="'depth'"):
        sio.write_camera_json(p, cam, depth_kind="zbuffer")
    with pytest.raises(ValueError, match="gx"):
        sio.write_camera_json(p, cam, gx=1.5)
    with pytest.raises(ValueError, match="no inner pixels"):
        sio.write_camera_json(p, cam, gx=48, size=(96, 64))
    with pytest.raises(TypeError, match="camera"):
        sio.write_camera_json(p, {"fx": 1})
    assert not p.exists() and os.listdir(tmp_path) == []
    sio.write_camera_json(p, cam, gx=np.int64(3), size=(np.int64(96), 64))
    assert sio.read_camera_json(p)["gx"] == 3


P_OK = {"type": "perspective", "fx": 100.0, "fy": 100.0, "cx": 50.0, "cy": 40.0}
FOV_OK = {"type": "perspective", "vfov_deg": 60.0, "width": 100, "height": 80}
PROJ = perspective_projection_matrix(100, 100, 50, 40, 100, 80, 0.1, 10.0).ravel().tolist()
ORTHO_PROJ = orthographic_projection_matrix(1, 1, 50, 40, 100, 80, 0.1, 10.0).ravel().tolist()

MALFORMED = [
    ({**P_OK, "type": "fisheye"}, "'type' must be one of 'perspective', 'orthographic'"),
    ({k: v for k, v in P_OK.items() if k != "cy"}, "missing key 'cy'"),
    ({**P_OK, "fx": -100.0}, "'fx' must be positive"),
    ({**P_OK, "fy": 0}, "'fy' must be positive"),
    ('{"type": "perspective", "fx": NaN, "fy": 1, "cx": 0, "cy": 0}', "'fx' must be finite"),
    ('{"type": "perspective", "fx": 1, "fy": Infinity, "cx": 0, "cy": 0}',
     "'fy' must be finite"),
    ({**P_OK, "cx": "50"}, "'cx' must be a number"),
    ({**P_OK, "fx": True}, "'fx' must be a number"),
    ({**P_OK, "vfov_deg": 60.0, "width": 10, "height": 10}, "conflicting camera forms: 'fx'"),
    ({**FOV_OK, "projection": PROJ}, "conflicting camera forms: 'vfov_deg'"),
    ({**P_OK, "sx": 1.0}, "'sx' belongs to orthographic"),
    ({"type": "orthographic", "fx": 1, "fy": 1, "cx": 0, "cy": 0}, "'fx' belongs to perspective"),
    ({"type": "perspective"}, "no camera given"),
    ({"type": "orthographic", "guard": [1, 1]}, "no camera given"),
    ({**FOV_OK, "vfov_deg": 190.0}, "'vfov_deg' must be below 180"),
    ({**FOV_OK, "hfov_deg": -5}, "'hfov_deg' must be positive"),
    ({k: v for k, v in FOV_OK.items() if k != "width"}, "missing key 'width'"),
    ({**FOV_OK, "width": 100.5}, "'width' must be an integer"),
    ({**FOV_OK, "height": 0}, "'height' must be >= 1"),
    ({**P_OK, "width": 100}, "missing key 'height'"),
    ({"type": "orthographic", "view_height": -1.0, "width": 10, "height": 10},
     "'view_height' must be positive"),
    ({**FOV_OK, "guard": [1]}, "'guard' must be a list"),
    ({**FOV_OK, "guard": [1, -2]}, "'guard' must be >= 0"),
    ({**FOV_OK, "guard": [1, 2.5]}, "'guard' must be an integer"),
    ({**FOV_OK, "guard": [1, 1], "guard_fraction": 0.1}, "'guard' and 'guard_fraction'"),
    ({**FOV_OK, "guard_fraction": -0.1}, "'guard_fraction' must be >= 0"),
    ({**P_OK, "guard_fraction": 0.1}, "'guard_fraction' needs 'width' and 'height'"),
    ({**P_OK, "width": 100, "height": 80, "guard": [50, 0]}, "no inner pixels"),
    ({**FOV_OK, "depth": "zbuffer"}, "'depth' must be one of"),
    ({**FOV_OK, "depth": "ndc"}, "needs the 'projection'"),
    ({**P_OK, "depth": "gl_window"}, "needs the 'projection'"),
    ({"type": "perspective", "projection": PROJ[:15], "width": 100, "height": 80},
     "'projection' must be a list of 16"),
    ({"type": "perspective", "projection": PROJ[:15] + [None], "width": 100, "height": 80},
     "'projection' must hold 16 finite numbers"),
    ({"type": "perspective", "projection": ORTHO_PROJ, "width": 100, "height": 80},
     "'projection' is an orthographic matrix"),
    ({"type": "perspective", "projection": [1] * 16, "width": 100, "height": 80},
     "'projection': projection matrix is neither"),
    ({"type": "perspective", "projection": PROJ}, "missing key 'width'"),
    ({**FOV_OK, "background": "sky"}, "'background' must be a number"),
    ({**P_OK, "fov": 60}, "unknown key(s) 'fov'"),
    ('{"type": "perspective", "fx": 1, "fx": 2, "fy": 1, "cx": 0, "cy": 0}',
     "duplicate key 'fx'"),
    ('{"type": "perspective", "fx": 1,', "invalid JSON"),
    ("[1, 2, 3]", "a camera JSON is an object"),
    ({**P_OK, "type": ["perspective"]}, "'type' must be one of 'perspective', 'orthographic'"),
    ({**FOV_OK, "depth": ["ndc"]}, "'depth' must be one of"),
]


@pytest.mark.parametrize("obj, message", MALFORMED, ids=[m for _, m in MALFORMED])
def test_camera_json_malformed(tmp_path, obj, message):
    p = write_json(tmp_path, obj)
    with pytest.raises(ValueError) as exc:
        sio.read_camera_json(p)
    assert message in str(exc.value)
    assert str(p) in str(exc.value)


def test_camera_json_not_utf8_and_missing(tmp_path):
    p = tmp_path / "bin.json"
    p.write_bytes(b"\xff\xfe\x00garbage\x80")
    with pytest.raises(ValueError, match="bin.json"):
        sio.read_camera_json(p)
    with pytest.raises(FileNotFoundError, match="nope.json"):
        sio.read_camera_json(tmp_path / "nope.json")


# -- depth image -> G-buffer --------------------------------------------------------------

def scene_depth(rng, h=20, w=28):
    d = 5.0 + 3 * rng.random((h, w))
    d[:3, :4] = np.inf
    return d


def test_gbuffer_from_linear_depth(tmp_path):
    rng = np.random.default_rng(10)
    d = scene_depth(rng)
    sio.write_image(tmp_path / "d.npy", d)
    cam = PerspectiveCamera(30.0, 30.0, 14.0, 10.0)
    sio.write_camera_json(tmp_path / "c.json", cam, gx=3, gy=2, size=(28, 20))
    g = sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json")
    np.testing.assert_array_equal(g.depth, d)
    assert g.camera == cam and (g.gx, g.gy) == (3, 2) and g.inner_shape == (16, 22)
    g = sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam, gx=1, gy=1)
    assert (g.gx, g.gy) == (1, 1)
    # guard given twice, consistently: fine; inconsistently: error
    assert sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json", gx=3,
                                        gy=2).gx == 3
    with pytest.raises(ValueError, match="conflicts with the camera JSON"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json", gx=1, gy=1)
    with pytest.raises(ValueError, match="exactly one"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy")
    with pytest.raises(ValueError, match="exactly one"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json", camera=cam)


@pytest.mark.parametrize("ext", [".pfm", ".exr", ".npz", ".png"])
def test_gbuffer_from_depth_each_format(tmp_path, ext):
    rng = np.random.default_rng(11)
    d = scene_depth(rng).astype(np.float32)
    p = tmp_path / f"d{ext}"
    sio.write_image(p, d)
    cam = OrthographicCamera(0.1, 0.1, 14.0, 10.0)
    g = sio.gbuffer_from_depth_image(p, camera=cam)
    tol = 3.0 / 65534 if ext == ".png" else 0
    np.testing.assert_allclose(g.depth, d, atol=tol, rtol=0)
    assert np.isposinf(g.depth[:3, :4]).all()


def test_gbuffer_from_ray_length(tmp_path):
    rng = np.random.default_rng(12)
    d = scene_depth(rng)
    cam = PerspectiveCamera.from_fov(70, 24, 16, gx=2, gy=2)
    sio.write_image(tmp_path / "L.exr", ray_length_from_linear_depth(d, cam).astype(np.float32))
    sio.write_camera_json(tmp_path / "c.json", cam, gx=2, gy=2, size=(28, 20),
                          depth_kind="ray_length")
    g = sio.gbuffer_from_depth_image(tmp_path / "L.exr", tmp_path / "c.json")
    np.testing.assert_allclose(g.depth, d, rtol=1e-6)
    assert np.isposinf(g.depth[:3, :4]).all()


@pytest.mark.parametrize("kind", ["gl_window", "ndc"])
def test_gbuffer_from_hardware_depth(tmp_path, kind):
    rng = np.random.default_rng(13)
    d = scene_depth(rng)
    w, h = 28, 20
    proj = perspective_projection_matrix(30, 30, 14, 10, w, h, 0.5, 50.0)
    enc = window_from_linear_depth if kind == "gl_window" else ndc_from_linear_depth
    z = enc(d, proj)
    z[np.isinf(d)] = 1.0  # cleared to the far plane: window depth 1 / NDC 1
    sio.write_image(tmp_path / "z.npy", z)
    (tmp_path / "c.json").write_text(json.dumps(
        {"type": "perspective", "projection": proj.ravel().tolist(), "width": w, "height": h,
         "depth": kind, "background": 1.0}))
    g = sio.gbuffer_from_depth_image(tmp_path / "z.npy", tmp_path / "c.json")
    sky = np.isinf(d)
    np.testing.assert_allclose(g.depth[~sky], d[~sky], rtol=1e-9)
    assert np.isposinf(g.depth[sky]).all()
    assert_camera_equal(g.camera, PerspectiveCamera(30, 30, 14, 10))


def test_gbuffer_linear_background_and_bad_values(tmp_path):
    d = np.full((6, 8), 4.0)
    d[0, 0] = 0.0  # renderer's sky marker
    np.save(tmp_path / "d.npy", d)
    cam = PerspectiveCamera(10, 10, 4, 3)
    with pytest.raises(ValueError, match=r"d\.npy.*positive"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam)
    (tmp_path / "c.json").write_text(json.dumps({**cam.to_dict(), "type": "perspective",
                                                 "background": 0}))
    g = sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json")
    assert g.depth[0, 0] == np.inf and g.depth[1, 1] == 4.0
    np.save(tmp_path / "n.npy", np.dstack([d, d + 1, d]))
    with pytest.raises(ValueError, match="single-channel"):
        sio.gbuffer_from_depth_image(tmp_path / "n.npy", camera=cam)


def test_gbuffer_size_mismatch_names_both_shapes(tmp_path):
    np.save(tmp_path / "d.npy", np.ones((20, 30)))
    (tmp_path / "c.json").write_text(json.dumps(
        {"type": "perspective", "vfov_deg": 60, "width": 32, "height": 24, "guard": [2, 2]}))
    with pytest.raises(ValueError) as exc:
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", tmp_path / "c.json")
    msg = str(exc.value)
    assert "30 x 20" in msg and "36 x 28" in msg and "d.npy" in msg and "c.json" in msg


def test_gbuffer_png_needs_encoding(tmp_path):
    sio.write_image(tmp_path / "raw.png", np.ones((4, 4), np.uint16))
    with pytest.raises(ValueError, match="does not store its depth encoding"):
        sio.gbuffer_from_depth_image(tmp_path / "raw.png",
                                     camera=PerspectiveCamera(1, 1, 2, 2))


# -- corrupt, truncated and missing files ----------------------------------------------------

def _valid_file(tmp_path, ext):
    rng = np.random.default_rng(14)
    p = tmp_path / f"valid{ext}"
    if ext == ".json":
        sio.write_camera_json(p, PerspectiveCamera(1, 1, 2, 2), size=(4, 4))
    elif ext == ".png":
        sio.write_depth_png(p, 1 + rng.random((64, 64)))
    else:
        sio.write_image(p, rng.random((64, 64)).astype(np.float32))
    return p


READERS = [
    (".npy", sio.read_image), (".npz", sio.read_image), (".pfm", sio.read_image),
    (".exr", sio.read_image), (".png", sio.read_image), (".png", sio.read_depth_png),
    (".png", sio.read_ao_png), (".npy", sio.load_ao), (".exr", sio.load_ao),
    (".pfm", sio.read_pfm), (".exr", sio.read_exr), (".png", sio.read_metadata),
    (".exr", sio.read_metadata), (".json", sio.read_camera_json),
]
READER_IDS = [f"{fn.__name__}{ext}" for ext, fn in READERS]


@pytest.mark.parametrize("ext, reader", READERS, ids=READER_IDS)
def test_random_bytes_raise_value_error(tmp_path, ext, reader):
    rng = np.random.default_rng(15)
    p = tmp_path / f"junk{ext}"
    p.write_bytes(rng.bytes(300))
    with pytest.raises(ValueError) as exc:
        reader(p)
    assert str(p) in str(exc.value)


@pytest.mark.parametrize("ext, reader", READERS, ids=READER_IDS)
def test_truncated_file_raises_value_error(tmp_path, ext, reader, capfd):
    src = _valid_file(tmp_path, ext)
    data = src.read_bytes()
    for n in (len(data) // 2, len(data) - 3, 10):
        p = tmp_path / f"trunc{ext}"
        p.write_bytes(data[:n])
        if reader is sio.read_metadata and ext == ".exr" and n > 10:
            continue  # a header-only read does not touch the pixel data
        with pytest.raises(ValueError) as exc:
            reader(p)
        assert str(p) in str(exc.value)
    # nothing else reaches the terminal: the OpenEXR C library's own reports on file
    # descriptor 2 (a dozen lines for one truncated file, which -q could not silence) are
    # held back, and the last of them joins the error message
    assert capfd.readouterr().err == ""


def test_empty_file_raises_value_error(tmp_path):
    for ext in (".npy", ".npz", ".pfm", ".exr", ".png", ".json"):
        p = tmp_path / f"empty{ext}"
        p.write_bytes(b"")
        reader = sio.read_camera_json if ext == ".json" else sio.read_image
        with pytest.raises(ValueError, match=f"empty{ext}"):
            reader(p)


def test_corrupt_png_crc(tmp_path):
    p = _valid_file(tmp_path, ".png")
    data = bytearray(p.read_bytes())
    data[60] ^= 0xFF
    p.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="corrupt PNG"):
        sio.read_depth_png(p)


def test_pfm_malformed_headers(tmp_path):
    p = tmp_path / "h.pfm"
    p.write_bytes(b"Pf\n2 2\n0\n" + bytes(16))
    with pytest.raises(ValueError, match="scale"):
        sio.read_pfm(p)
    p.write_bytes(b"Pf\n2 2\n-1.0\n" + bytes(20))
    with pytest.raises(ValueError, match="unexpected bytes"):
        sio.read_pfm(p)
    p.write_bytes(b"P6\n2 2\n255\n" + bytes(12))
    with pytest.raises(ValueError, match="not a PFM"):
        sio.read_pfm(p)


@pytest.mark.parametrize("ext, reader", READERS + [(".npy", sio.gbuffer_from_depth_image)],
                         ids=READER_IDS + ["gbuffer_from_depth_image"])
def test_missing_file_raises_file_not_found(tmp_path, ext, reader):
    p = tmp_path / f"missing{ext}"
    with pytest.raises(FileNotFoundError) as exc:
        if reader is sio.gbuffer_from_depth_image:
            reader(p, camera=PerspectiveCamera(1, 1, 1, 1))
        else:
            reader(p)
    assert str(p) in str(exc.value)


def test_npy_object_array_rejected(tmp_path):
    p = tmp_path / "obj.npy"
    np.save(p, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="obj.npy"):
        sio.read_image(p)


# -- atomic writes ----------------------------------------------------------------------------

def test_atomic_writes_leave_no_temporaries(tmp_path):
    rng = np.random.default_rng(16)
    a = rng.random((8, 9)).astype(np.float32)
    for ext in FLOAT_EXTS:
        sio.write_image(tmp_path / f"a{ext}", a)
        sio.write_image(tmp_path / f"a{ext}", a * 2)  # overwrite in place
        np.testing.assert_array_equal(sio.read_image(tmp_path / f"a{ext}"), a * 2)
    sio.write_depth_png(tmp_path / "d.png", 1 + a)
    sio.write_ao_png(tmp_path / "ao.png", a)
    sio.save_ao(tmp_path / "ao.npy", a)
    sio.write_camera_json(tmp_path / "c.json", PerspectiveCamera(1, 1, 1, 1))
    assert no_temp_files(tmp_path) == []
    assert sorted(os.listdir(tmp_path)) == sorted(
        [f"a{e}" for e in FLOAT_EXTS] + ["d.png", "ao.png", "ao.npy", "c.json"])
    mode = os.stat(tmp_path / "a.npy").st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


@pytest.mark.parametrize("ext", FLOAT_EXTS + [".png"])
def test_failed_write_keeps_old_file_and_no_temporaries(tmp_path, monkeypatch, ext):
    p = tmp_path / f"keep{ext}"
    old = np.ones((3, 3), np.float32)
    sio.write_image(p, old)
    before = p.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(sio.atomic.os, "replace", broken_replace)
    with pytest.raises(OSError, match="simulated"):
        sio.write_image(p, old * 3)
    monkeypatch.undo()
    assert p.read_bytes() == before
    assert no_temp_files(tmp_path) == []


def test_write_into_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sio.write_image(tmp_path / "no" / "such" / "a.npy", np.zeros((2, 2)))


def test_atomic_writes_follow_the_umask_without_changing_it(tmp_path, monkeypatch):
    old = os.umask(0o027)
    try:
        monkeypatch.setattr(sio.atomic.os, "umask",
                            lambda *a: pytest.fail("the writer must not touch the umask"))
        sio.atomic_write_text(tmp_path / "a.txt", "x")
        sio.save_ao(tmp_path / "a.npy", np.zeros((2, 2)))
    finally:
        monkeypatch.undo()
        os.umask(old)
    assert os.stat(tmp_path / "a.txt").st_mode & 0o777 == 0o640
    assert os.stat(tmp_path / "a.npy").st_mode & 0o777 == 0o640


def test_io_import_leaves_the_umask_alone():
    import subprocess
    import sys
    code = ("import os; os.umask(0o077); import ssffao.io; "
            "print(oct(os.umask(0)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "0o77"


def test_check_output_path(tmp_path):
    assert sio.check_output_path(tmp_path / "a.npy", extensions=(".npy",))
    with pytest.raises(ValueError, match="extension must be one of .npy"):
        sio.check_output_path(tmp_path / "a.tif", extensions=(".npy",))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sio.check_output_path(tmp_path / "no" / "a.npy")
    with pytest.raises(IsADirectoryError, match="it is a folder"):
        sio.check_output_path(tmp_path)
    with pytest.raises(IsADirectoryError):
        sio.atomic_write_text(tmp_path, "x")


def test_npz_findings_of_the_fuzzer(tmp_path):
    """Regressions from fuzzing: a member that is not a .npy (np.load hands back its
    bytes), and a broken zip (np.load left its file open)."""
    import warnings
    import zipfile
    p = tmp_path / "d.npz"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("depth.npy", b"not an array")
    with pytest.raises(ValueError, match="member 'depth' is not a NumPy array"):
        sio.read_image(p)
    p.write_bytes(b"PK\x03\x04")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ValueError, match="d.npz"):
            sio.read_image(p)
        import gc
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]


def test_signalling_nans_are_refused_without_warnings(tmp_path):
    """A fuzzing finding: converting a float32 signalling NaN warns ('invalid value
    encountered in cast') before the NaN check refuses it."""
    import warnings
    a = np.full((4, 6), 0.5, np.float32)
    a.view(np.uint32)[1, 2] = 0x7F800001  # a signalling NaN
    sio.write_pfm(tmp_path / "s.pfm", a)
    sio.write_exr(tmp_path / "s.exr", a)  # OpenEXR keeps the NaN's bits
    sio.write_pfm(tmp_path / "n.pfm", np.dstack([a, a, a]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for ext in (".pfm", ".exr"):
            with pytest.raises(ValueError, match="NaN"):
                sio.load_ao(tmp_path / f"s{ext}")
        with pytest.raises(ValueError, match="NaN"):
            sio.gbuffer_from_depth_image(tmp_path / "s.pfm", camera=PerspectiveCamera(1, 1, 3, 2))
        assert np.isnan(sio.read_normals(tmp_path / "n.pfm")[1, 2]).all()
