"""Every file reader, fuzzed on raw bytes: random bytes, a valid file's magic followed by
random bytes, and valid files with random damage (bits flipped, bytes set, cut, inserted,
deleted, a slice repeated). A reader either returns what it promises or raises a
``ValueError`` that names the file; nothing else escapes.

The suite runs a few dozen examples per reader; a longer campaign sets
``SSFFAO_FUZZ_EXAMPLES`` (and ``HYPOTHESIS_PROFILE=nightly`` for random, not
derandomized, search):

    SSFFAO_FUZZ_EXAMPLES=5000 nice -n 19 python -m pytest tests/test_fuzz_readers.py
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import warnings
import zipfile
import zlib
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ssffao.io as sio
from ssffao.bake.manifest import read_manifest
from ssffao.bake.paths import read_camera_path
from ssffao.camera import PerspectiveCamera
from ssffao.gbuffer import GBuffer, load_gbuffer, save_gbuffer

EXAMPLES = int(os.environ.get("SSFFAO_FUZZ_EXAMPLES", "30"))
_FOLDER = tempfile.mkdtemp(prefix="ssffao-fuzz-")
_CAMERA = PerspectiveCamera(8.0, 8.0, 6.0, 4.0)


@lru_cache(maxsize=None)
def valid_bytes(kind: str) -> bytes:
    """A small valid file of each kind, as bytes."""
    rng = np.random.default_rng(7)
    d = 2 + rng.random((8, 12))
    d[0, :3] = np.inf
    p = os.path.join(_FOLDER, f"seed-{kind.replace('/', '-')}")
    if kind == "gbuffer.npz":
        save_gbuffer(p + ".npz", GBuffer(d, _CAMERA, 1, 1, radius=1.5))
        p += ".npz"
    elif kind == "depth.png":
        p += ".png"
        sio.write_depth_png(p, d)
    elif kind == "ao.png":
        p += ".png"
        sio.write_ao_png(p, rng.random((8, 12)))
    elif kind == "rgba.png":
        p += ".png"
        sio.write_png(p, rng.integers(0, 256, (8, 12, 4)).astype(np.uint8))
    elif kind == "camera.json":
        p += ".json"
        p_obj = {"lens_mm": 35, "sensor_width_mm": 36, "width": 10, "height": 6,
                 "guard": [1, 1], "eye": [1, 2, 3], "target": [0, 0, 0], "_note": "x"}
        with open(p, "w") as f:
            json.dump(p_obj, f)
    elif kind == "camera_path.json":
        p += ".json"
        cams = [{"eye": [i, 1.5, 3], "target": [0, 1, 0], "vfov_deg": 50 + i} for i in range(3)]
        with open(p, "w") as f:
            json.dump(cams, f)
    elif kind == "orbit.json":
        p += ".json"
        with open(p, "w") as f:
            json.dump({"orbit": {"frames": 4, "target": [0, 1, 0], "radius": 3,
                                 "height": 1.5}}, f)
    elif kind == "manifest.jsonl":
        p += ".jsonl"
        with open(p, "w") as f:
            for i in range(3):
                f.write(json.dumps({"frame": f"f_{i:03d}", "status": "done", "outputs":
                                    {"ao": f"f_{i:03d}.npy"}, "sha256": {"ao": "0" * 64}})
                        + "\n")
    elif kind == "multilayer.exr":
        import OpenEXR
        p += ".exr"
        hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        z = d.astype(np.float32)
        with OpenEXR.File(hdr, {"ViewLayer.Depth.Z": z, "ViewLayer.Normal.X": z,
                                "ViewLayer.Normal.Y": z, "ViewLayer.Normal.Z": z}) as f:
            f.write(p)
    else:  # depth.npy, depth.npz, depth.pfm, depth.exr, rgb.pfm, depth.tif, rgb.tif
        stem, ext = kind.split(".")
        p += "." + ext
        a = np.dstack([d, d, d]) if stem == "rgb" else d
        sio.write_image(p, a.astype(np.float32))
    with open(p, "rb") as f:
        return f.read()


_OPS = st.sampled_from(["flip", "set", "cut", "insert", "delete", "repeat"])


@st.composite
def damaged(draw, kind):
    data = bytearray(valid_bytes(kind))
    for _ in range(draw(st.integers(1, 6))):
        if not data:
            break
        op = draw(_OPS)
        i = draw(st.integers(0, len(data) - 1))
        if op == "flip":
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "set":
            data[i] = draw(st.sampled_from([0, 0xFF, 0x7F, 0x80, ord("9"), ord("-")]))
        elif op == "cut":
            del data[i:]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete":
            del data[i:i + draw(st.integers(1, 16))]
        else:
            j = draw(st.integers(i, min(len(data), i + 64)))
            data[i:i] = data[i:j]
    return bytes(data)


def _fix_png_crcs(data: bytes) -> bytes:
    """Recompute every chunk CRC, so damage reaches the decoder instead of the CRC check."""
    out, pos = bytearray(data[:8]), 8
    while pos + 12 <= len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        if pos + 12 + n > len(data):
            break
        body = data[pos + 4:pos + 8 + n]
        out += data[pos:pos + 4] + body + zlib.crc32(body).to_bytes(4, "big")
        pos += 12 + n
    return bytes(out + data[pos:])


def _rezip(members: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, b in members.items():
            z.writestr(name, b)
    return buf.getvalue()


@st.composite
def damaged_inside(draw, kind):
    """Damage past the format's checksums: PNG chunks with their CRCs redone, ``.npz``
    members damaged and zipped again."""
    data = draw(damaged(kind))
    if kind.endswith(".png"):
        return _fix_png_crcs(data)
    with zipfile.ZipFile(io.BytesIO(valid_bytes(kind))) as z:
        members = {n: z.read(n) for n in z.namelist()}
    name = draw(st.sampled_from(sorted(members)))
    b = bytearray(members[name])
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(b) - 1))
        b[i] = draw(st.integers(0, 255))
    if draw(st.booleans()):
        del b[draw(st.integers(0, len(b) - 1)):]
    members[name] = bytes(b)
    return _rezip(members)


_JSON_KEYS = ["type", "fx", "fy", "cx", "cy", "K", "vfov_deg", "hfov_deg", "lens_mm",
              "sensor_width_mm", "sensor_height_mm", "sensor_fit", "shift_x", "width",
              "height", "guard", "guard_fraction", "projection", "depth", "background", "eye",
              "target", "up", "camera_to_world", "sx", "sy", "view_height", "ortho_scale",
              "pixel_center", "_c", "x"]
_JSON_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 6, 10 ** 6),
                          st.floats(allow_nan=False), st.sampled_from(
                              ["perspective", "orthographic", "linear", "ndc", "auto", ""]))
_JSON_VALUES = st.recursive(_JSON_SCALARS, lambda c: st.lists(c, max_size=17), max_leaves=20)


def camera_objects():
    """JSON objects made of the camera keys with values of every JSON type."""
    return st.dictionaries(st.sampled_from(_JSON_KEYS), _JSON_VALUES, max_size=8).map(
        lambda d: json.dumps(d).encode())


def raw_bytes(kind):
    """Random bytes; the format's magic and random bytes; a damaged valid file (and past
    its checksums; for JSON, well-formed objects of the camera keys)."""
    magic = valid_bytes(kind)[:8]
    options = [st.binary(max_size=512), st.binary(max_size=512).map(lambda b: magic + b),
               damaged(kind)]
    if kind.endswith((".png", ".npz")):
        options.append(damaged_inside(kind))
    if kind == "camera.json":
        options.append(camera_objects())
    return st.one_of(options)


def _gbuffer_ok(g):
    assert isinstance(g, GBuffer)
    assert g.depth.ndim == 2 and np.all(~np.isnan(g.depth)) and np.all(g.depth > 0)


def _array_ok(a):
    assert isinstance(a, np.ndarray) and a.ndim in (2, 3) and a.dtype.kind in "biuf"
    assert 0 not in a.shape


def _ao_ok(a):
    assert a.dtype == np.float32 and a.ndim == 2
    assert np.all((a >= 0) & (a <= 1))


def _depth_ok(a):
    assert a.ndim == 2 and np.all(a > 0)


def _meta_ok(m):
    assert isinstance(m, dict) and all(isinstance(k, str) and isinstance(v, str)
                                       for k, v in m.items())


def _camera_ok(c):
    assert c["camera"].is_perspective in (True, False)
    assert c["gx"] >= 0 and c["gy"] >= 0


def _camera_path_ok(cams):
    assert isinstance(cams, list) and cams
    assert all(len(c["eye"]) == 3 and len(c["target"]) == 3 for c in cams)


def _manifest_ok(rows):
    assert isinstance(rows, list) and all(isinstance(r, dict) for r in rows)


def _normals_ok(n):
    assert n.ndim == 3 and n.shape[2] == 3


# (reader, the kinds of seed files it gets, extension, check of a successful result)
READERS = [
    ("read_image", sio.read_image,
     ["depth.npy", "depth.npz", "depth.pfm", "depth.exr", "depth.png", "rgba.png", "depth.tif"],
     _array_ok),
    ("load_ao", sio.load_ao,
     ["depth.npy", "depth.npz", "rgb.pfm", "depth.exr", "ao.png", "rgba.png", "rgb.tif"],
     _ao_ok),
    ("read_depth_png", sio.read_depth_png, ["depth.png"], _depth_ok),
    ("read_ao_png", sio.read_ao_png, ["ao.png"], _ao_ok),
    ("read_metadata", sio.read_metadata, ["depth.png", "depth.exr"], _meta_ok),
    ("read_camera_json", sio.read_camera_json, ["camera.json"], _camera_ok),
    ("read_json", sio.read_json, ["camera.json"], lambda obj: None),
    ("load_gbuffer", load_gbuffer, ["gbuffer.npz"], _gbuffer_ok),
    ("gbuffer_from_depth_image",
     lambda p: sio.gbuffer_from_depth_image(p, camera=_CAMERA),
     ["depth.npy", "depth.npz", "depth.pfm", "multilayer.exr", "depth.png", "depth.tif"],
     _gbuffer_ok),
    ("read_camera_path", read_camera_path, ["camera_path.json", "orbit.json"],
     _camera_path_ok),
    ("read_manifest", read_manifest, ["manifest.jsonl"], _manifest_ok),
    ("read_normals", sio.read_normals, ["multilayer.exr", "rgba.png", "rgb.pfm", "rgb.tif"],
     _normals_ok),
]
CASES = [(name, fn, kind, check) for name, fn, kinds, check in READERS for kind in kinds]


@pytest.mark.parametrize("name, reader, kind, check", CASES,
                         ids=[f"{n}-{k}" for n, _, k, _ in CASES])
def test_reader_survives_damaged_bytes(name, reader, kind, check):
    path = os.path.join(_FOLDER, f"fuzz-{name}-{kind.replace('.', '-')}.{kind.split('.')[1]}")

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(data=raw_bytes(kind))
    def run(data):
        with open(path, "wb") as f:
            f.write(data)
        with contextlib.redirect_stdout(io.StringIO()) as printed, \
                warnings.catch_warnings(record=True) as warned:
            warnings.simplefilter("always")
            try:
                result = reader(path)
            except ValueError as exc:
                assert path in str(exc), f"{name}: the message does not name the file: {exc}"
                result = None
        assert printed.getvalue() == "", f"{name} printed {printed.getvalue()!r}"
        assert not warned, f"{name} let a warning out: {warned[0].message}"
        if result is not None:
            check(result)

    run()
