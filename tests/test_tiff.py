"""TIFF images: float and integer depth as scanners and simulators write it, AO and normals,
through the readers every command uses."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tifffile
from click.testing import CliRunner

import ssffao
from ssffao import io as sio
from ssffao.camera import PerspectiveCamera
from ssffao.cli import main


def depth(rng, h=18, w=32):
    d = (4 + rng.random((h, w))).astype(np.float32)
    d[5:11, 8:16] -= 1.5                       # a box in front
    return d


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64, np.uint8, np.uint16,
                                   np.int32])
@pytest.mark.parametrize("shape", [(7, 9), (7, 9, 3)])
@pytest.mark.parametrize("suffix", [".tif", ".tiff"])
def test_round_trip(tmp_path, dtype, shape, suffix):
    rng = np.random.default_rng(1)
    a = (rng.random(shape) * 200).astype(dtype)
    p = tmp_path / f"a{suffix}"
    sio.write_image(p, a)
    b = sio.read_image(p)
    assert b.dtype == a.dtype and b.shape == a.shape
    np.testing.assert_array_equal(b, a)


def test_foreign_layouts(tmp_path):
    """Planar RGB (samples first), RGBA (alpha dropped), one sample as (H, W, 1), and a
    file Pillow wrote: all read as (H, W) or (H, W, 3), row 0 at the top."""
    rng = np.random.default_rng(2)
    rgb = rng.random((5, 6, 3)).astype(np.float32)
    tifffile.imwrite(tmp_path / "planar.tif", np.moveaxis(rgb, -1, 0).copy(),
                     photometric="rgb", planarconfig="separate")
    np.testing.assert_array_equal(sio.read_image(tmp_path / "planar.tif"), rgb)
    rgba = np.concatenate([rgb, np.ones((5, 6, 1), np.float32)], -1)
    tifffile.imwrite(tmp_path / "rgba.tif", rgba, photometric="rgb", extrasamples=[2])
    np.testing.assert_array_equal(sio.read_image(tmp_path / "rgba.tif"), rgb)
    from PIL import Image
    g = rng.random((5, 6)).astype(np.float32)
    g[0, 0] = 7.0                               # the top-left corner stays there
    Image.fromarray(g).save(tmp_path / "pil.tif")
    np.testing.assert_array_equal(sio.read_image(tmp_path / "pil.tif"), g)


def test_what_cannot_be_read_is_named(tmp_path):
    a = np.ones((4, 5), np.float32)
    p = tmp_path / "flipped.tif"
    tifffile.imwrite(p, a, extratags=[(274, "H", 1, 4, False)])  # bottom-left
    with pytest.raises(ValueError, match=r"flipped\.tif.*Orientation tag 4"):
        sio.read_image(p)
    p = tmp_path / "stack.tif"
    tifffile.imwrite(p, np.stack([a, a]))
    with pytest.raises(ValueError, match=r"stack\.tif.*2 images"):
        sio.read_image(p)
    p = tmp_path / "text.tif"
    p.write_text("not a tiff")
    with pytest.raises(ValueError, match=r"text\.tif.*not a TIFF"):
        sio.read_image(p)
    with pytest.raises(FileNotFoundError, match="missing.tif"):
        sio.read_image(tmp_path / "missing.tif")
    p = tmp_path / "five.tif"
    tifffile.imwrite(p, np.ones((4, 5, 5), np.float32), photometric="minisblack",
                     planarconfig="contig")
    with pytest.raises(ValueError, match=r"five\.tif"):
        sio.read_image(p)


def test_float_depth_tiff_gives_the_npy_g_buffer(tmp_path):
    """A float32 depth TIFF and the same depth as .npy build the same G-buffer and AO."""
    rng = np.random.default_rng(3)
    d = depth(rng)
    d[:3, :4] = 1e10                            # sky, Blender's way
    tifffile.imwrite(tmp_path / "d.tif", d)
    np.save(tmp_path / "d.npy", d)
    cam = PerspectiveCamera(30, 30, 16, 9)
    gt = sio.gbuffer_from_depth_image(tmp_path / "d.tif", camera=cam, gx=4, gy=4)
    gn = sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam, gx=4, gy=4)
    np.testing.assert_array_equal(gt.depth, gn.depth)
    assert np.isinf(gt.depth[:3, :4]).all()
    s = ssffao.Settings(radius=2.0, directions=8)
    a = ssffao.ambient_occlusion(gt, settings=s)
    assert a.min() < 0.9
    np.testing.assert_array_equal(a, ssffao.ambient_occlusion(gn, settings=s))


def test_millimetre_tiff_with_depth_scale_and_holes(tmp_path):
    """16-bit millimetres with 0 for holes: depth = code x "depth_scale", holes are sky
    (the camera JSON's "background": 0), through the API and `ssffao ao`."""
    rng = np.random.default_rng(4)
    mm = (2000 + 300 * rng.random((20, 32))).astype(np.uint16)
    mm[6:12, 10:18] = 1500
    mm[0, :5] = 0
    tifffile.imwrite(tmp_path / "mm.tif", mm)
    cam = {"fx": 30, "fy": 30, "cx": 16, "cy": 10, "guard": [4, 4], "depth_scale": 0.001,
           "background": 0}
    cj = tmp_path / "cam.json"
    cj.write_text(json.dumps(cam))
    g = sio.gbuffer_from_depth_image(tmp_path / "mm.tif", cj)
    hit = mm > 0
    np.testing.assert_array_equal(g.depth[hit], mm[hit].astype(np.float64) * 0.001)
    assert np.isinf(g.depth[~hit]).all()
    r = CliRunner().invoke(main, ["ao", str(tmp_path / "mm.tif"), "--camera", str(cj),
                                  "--out", str(tmp_path / "ao.tif"), "--radius", "0.5", "-q"])
    assert r.exit_code == 0, r.output
    ao = sio.load_ao(tmp_path / "ao.tif")
    assert ao.shape == (12, 24) and ao.dtype == np.float32 and ao.min() < 0.95
    np.testing.assert_array_equal(ao, ssffao.ambient_occlusion(
        g, settings=ssffao.Settings(radius=0.5)).astype(np.float32))
    # without the scale the codes are depth in millimetres: the same AO at a radius of 500
    cj2 = tmp_path / "mm.json"
    cj2.write_text(json.dumps({k: v for k, v in cam.items() if k != "depth_scale"}))
    g2 = sio.gbuffer_from_depth_image(tmp_path / "mm.tif", cj2)
    np.testing.assert_array_equal(g2.depth[hit], mm[hit].astype(np.float64))


def test_ao_and_normals_tiffs(tmp_path):
    """AO: a float TIFF as stored, a 16-bit one as code / 65535 (as a PNG); normals: a
    float (H, W, 3) TIFF as is, a 16-bit RGB one as 2 code / 65535 - 1."""
    rng = np.random.default_rng(5)
    v = rng.random((6, 7))
    sio.save_ao(tmp_path / "a.tif", v)
    np.testing.assert_array_equal(sio.load_ao(tmp_path / "a.tif"), v.astype(np.float32))
    codes = (v * 65535).round().astype(np.uint16)
    tifffile.imwrite(tmp_path / "a16.tif", codes)
    np.testing.assert_allclose(sio.load_ao(tmp_path / "a16.tif"), codes / 65535, atol=1e-7)
    n = rng.normal(size=(6, 7, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    tifffile.imwrite(tmp_path / "n.tif", n.astype(np.float32), photometric="rgb")
    np.testing.assert_array_equal(sio.read_normals(tmp_path / "n.tif"), n.astype(np.float32))
    nc = ((n + 1) / 2 * 65535).round().astype(np.uint16)
    tifffile.imwrite(tmp_path / "n16.tif", nc, photometric="rgb")
    np.testing.assert_allclose(sio.read_normals(tmp_path / "n16.tif"), n, atol=2e-5)
    with pytest.raises(ValueError, match="AO"):
        tifffile.imwrite(tmp_path / "neg.tif", -np.ones((3, 3), np.int16))
        sio.load_ao(tmp_path / "neg.tif")


def test_bake_finds_tiff_frames(tmp_path):
    """A folder of depth TIFFs with a camera.json bakes like any other depth images."""
    rng = np.random.default_rng(6)
    src = tmp_path / "frames"
    src.mkdir()
    for i in range(2):
        tifffile.imwrite(src / f"f{i}.tif", depth(rng))
    (src / "camera.json").write_text(json.dumps({"fx": 30, "fy": 30, "cx": 16, "cy": 9,
                                                 "guard": [4, 4]}))
    r = CliRunner().invoke(main, ["bake", str(src), "--out", str(tmp_path / "out"),
                                  "--radius", "2", "-q"])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "out").glob("*.npy")) == ["f0.npy", "f1.npy"]


def test_a_header_declaring_more_than_deflate_can_give_is_refused(tmp_path):
    """A 300-byte TIFF whose header declares 12000 x 12000 pixels is refused before
    anything is allocated (tifffile would allocate and fill 576 MB, then fail); an
    all-zero 4K image, which deflate shrinks about 900 times, still reads."""
    import io
    import struct
    import tracemalloc
    buf = io.BytesIO()
    tifffile.imwrite(buf, np.ones((4, 5), np.float32), compression="zlib")
    data = bytearray(buf.getvalue())
    with tifffile.TiffFile(io.BytesIO(bytes(data))) as t:
        at = {tag.code: tag.valueoffset for tag in t.pages[0].tags.values()}
    struct.pack_into("<I", data, at[256], 12000)          # ImageWidth
    struct.pack_into("<I", data, at[257], 12000)          # ImageLength
    (tmp_path / "bomb.tif").write_bytes(bytes(data))
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"bomb\.tif: damaged .*576,000,000 bytes"):
            sio.read_image(tmp_path / "bomb.tif")
        assert tracemalloc.get_traced_memory()[1] < 50e6
    finally:
        tracemalloc.stop()
    sio.write_image(tmp_path / "zeros.tif", np.zeros((2160, 3840), np.float32))
    assert sio.read_image(tmp_path / "zeros.tif").shape == (2160, 3840)
