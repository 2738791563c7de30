"""Depth images as renderers write them (Blender EXRs, half floats, normal passes) and
cameras as DCC tools state them, into G-buffers; the array-in API."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import ssffao
from ssffao import io as sio
from ssffao.camera import PerspectiveCamera, look_at
from ssffao.gbuffer import GBuffer

OpenEXR = pytest.importorskip("OpenEXR")


def write_exr_channels(path, channels):
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, {k: np.ascontiguousarray(v) for k, v in channels.items()}) as f:
        f.write(str(path))


def camera_file(tmp_path, obj, name="cam.json"):
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return p


def blender_depth(rng, h=18, w=32):
    """A depth pass as Blender writes it: 1e10 where nothing was hit."""
    z = (4 + rng.random((h, w))).astype(np.float32)
    z[:4, :6] = 1e10
    return z


# -- finding the depth channel -----------------------------------------------------------

def test_single_layer_blender_exr_reads_z(tmp_path):
    rng = np.random.default_rng(1)
    z = blender_depth(rng)
    rgb = rng.random(z.shape).astype(np.float32)
    p = tmp_path / "single.exr"
    write_exr_channels(p, {"R": rgb, "G": rgb, "B": rgb, "A": rgb * 0 + 1, "Z": z})
    notes = []
    g = sio.gbuffer_from_depth_image(p, camera=PerspectiveCamera(30, 30, 16, 9), notes=notes)
    assert np.isposinf(g.depth[:4, :6]).all()
    np.testing.assert_array_equal(g.depth[4:], z[4:])
    assert any("'Z'" in n for n in notes) and any("sky" in n for n in notes)


def test_multilayer_blender_exr_reads_viewlayer_depth(tmp_path):
    rng = np.random.default_rng(2)
    z = blender_depth(rng)
    rgb = rng.random(z.shape).astype(np.float32)
    p = tmp_path / "multi.exr"
    write_exr_channels(p, {"ViewLayer.Combined.R": rgb, "ViewLayer.Combined.G": rgb,
                           "ViewLayer.Combined.B": rgb, "ViewLayer.Depth.Z": z,
                           "ViewLayer.Normal.X": rgb})
    g = sio.gbuffer_from_depth_image(p, camera=PerspectiveCamera(30, 30, 16, 9))
    np.testing.assert_array_equal(g.depth[4:], z[4:])
    # two view layers: which one is ambiguous; --channel decides
    write_exr_channels(p, {"A.Depth.Z": z, "B.Depth.Z": z + 1})
    with pytest.raises(ValueError, match="several depth channels.*A.Depth.Z, B.Depth.Z"):
        sio.gbuffer_from_depth_image(p, camera=PerspectiveCamera(30, 30, 16, 9))
    g = sio.gbuffer_from_depth_image(p, camera=PerspectiveCamera(30, 30, 16, 9),
                                     channel="B.Depth.Z")
    np.testing.assert_array_equal(g.depth[4:], z[4:] + 1)


@pytest.mark.parametrize("names, picked", [
    (["R", "G", "B", "depth.V"], "depth.V"),
    (["rgba.R", "depth.Z"], "depth.Z"),
    (["Y"], "Y"),
    (["distance"], "distance"),
    (["Y", "Z"], "Z"),
])
def test_depth_channel_names(names, picked):
    assert sio.depth.depth_channel(names) == picked


def test_a_colour_exr_has_no_depth(tmp_path):
    p = tmp_path / "beauty.exr"
    write_exr_channels(p, {c: np.ones((4, 4), np.float32) for c in "RGBA"})
    with pytest.raises(ValueError, match=r"no depth channel among A, B, G, R.*--channel"):
        sio.gbuffer_from_depth_image(p, camera=PerspectiveCamera(4, 4, 2, 2))


def test_half_float_depth_without_overflow_warnings(tmp_path):
    rng = np.random.default_rng(3)
    with np.errstate(over="ignore"):  # Blender's half float: 1e10 becomes inf
        z = blender_depth(rng).astype(np.float16)
    assert np.isinf(z[0, 0])
    p = tmp_path / "half.exr"
    write_exr_channels(p, {"Z": z})
    (tmp_path / "cam.json").write_text(json.dumps({"vfov_deg": 50, "width": 32, "height": 18,
                                                   "background": 0}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = sio.gbuffer_from_depth_image(p, tmp_path / "cam.json", background=30.0)
    assert g.depth.dtype == np.float32
    assert np.isposinf(g.depth[:4, :6]).all()
    np.testing.assert_array_equal(g.depth[4:], z[4:].astype(np.float32))


def test_background_threshold(tmp_path):
    rng = np.random.default_rng(4)
    z = blender_depth(rng).astype(np.float64)
    z[10, 10] = 50.0
    cam = PerspectiveCamera(30, 30, 16, 9)
    p = tmp_path / "z.npy"
    np.save(p, z)
    g = sio.gbuffer_from_depth_image(p, camera=cam)  # default: Blender's 1e10 is sky
    assert np.isposinf(g.depth[:4, :6]).all() and g.depth[10, 10] == 50
    g = sio.gbuffer_from_depth_image(p, camera=cam, background=40.0)
    assert np.isposinf(g.depth[10, 10])
    g = sio.gbuffer_from_depth_image(p, camera=cam, background=None)
    assert g.depth[0, 0] == 1e10


# -- normal passes -----------------------------------------------------------------------

def _plane_scene():
    """A fronto-parallel wall: depth 5, view-space normal (0, 0, 1)."""
    cam = PerspectiveCamera(20, 20, 8, 6)
    d = np.full((12, 16), 5.0)
    d[0, 0] = np.inf
    n = np.zeros((12, 16, 3))
    n[..., 2] = 1
    n[0, 0] = 0
    return cam, d, n


def test_view_space_normal_pass(tmp_path):
    cam, d, n = _plane_scene()
    rot = np.array([0.3, 0.2, 0.9]) / np.linalg.norm([0.3, 0.2, 0.9])
    n[1:, :] = rot
    np.save(tmp_path / "d.npy", d)
    sio.write_exr(tmp_path / "n.exr", n)
    g = sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam,
                                     normals=tmp_path / "n.exr")
    np.testing.assert_allclose(g.normals[1:], np.broadcast_to(rot, g.normals[1:].shape),
                               atol=1e-7)
    assert not g.normals[0, 0].any()


def test_blender_world_space_normal_pass(tmp_path):
    cam, d, n_view = _plane_scene()
    eye, target = np.array([3.0, 2.0, -4.0]), np.array([0.0, 0.5, 0.0])
    view = look_at(eye, target)
    cam_to_world = np.linalg.inv(view)
    n_world = n_view @ cam_to_world[:3, :3].T
    np.save(tmp_path / "d.npy", d)
    chans = {f"ViewLayer.Normal.{c}": n_world[..., i].astype(np.float32)
             for i, c in enumerate("XYZ")}
    chans["ViewLayer.Depth.Z"] = d.astype(np.float32)
    write_exr_channels(tmp_path / "pass.exr", chans)
    cj = camera_file(tmp_path, {"fx": 20, "fy": 20, "cx": 8, "cy": 6,
                                "camera_to_world": cam_to_world.tolist()})
    g = sio.gbuffer_from_depth_image(tmp_path / "pass.exr", cj, normals=tmp_path / "pass.exr",
                                     normals_space="world")
    np.testing.assert_allclose(g.normals[1:, 1:], n_view[1:, 1:], atol=1e-6)
    np.testing.assert_allclose(g.view_matrix, view, atol=1e-12)
    # the same pass taken as view-space normals mostly faces away: refused with a hint
    with pytest.raises(ValueError, match="face away.*world-space"):
        sio.gbuffer_from_depth_image(tmp_path / "pass.exr", cj, normals=tmp_path / "pass.exr")
    # world-space normals need the placement
    cj2 = camera_file(tmp_path, {"fx": 20, "fy": 20, "cx": 8, "cy": 6}, "c2.json")
    with pytest.raises(ValueError, match="placement"):
        sio.gbuffer_from_depth_image(tmp_path / "pass.exr", cj2, normals=tmp_path / "pass.exr",
                                     normals_space="world")


def test_normals_from_an_rgb_png(tmp_path):
    cam, d, n = _plane_scene()
    codes = np.rint((n + 1) / 2 * 255).astype(np.uint8)
    sio.write_png(tmp_path / "n.png", codes)
    got = sio.read_normals(tmp_path / "n.png")
    np.testing.assert_allclose(got[1:], n[1:], atol=1 / 255)


def test_a_colour_pass_given_as_normals_is_refused(tmp_path):
    """A colour pass (R, G, B of a render) read as normals has lengths 0 .. 1.7: refused
    by name, not taken (it once gave a visibility of 0.51 instead of 0.69, silently); the
    EXR channels read for the normals are named in a note; unit normals with a few
    shortened ones at anti-aliased silhouettes pass."""
    cam, d, n = _plane_scene()
    rng = np.random.default_rng(4)
    colour = rng.random(d.shape + (3,)).astype(np.float32)
    np.save(tmp_path / "d.npy", d)
    write_exr_channels(tmp_path / "beauty.exr", {c: colour[..., i] for i, c in
                                                 enumerate("RGB")})
    with pytest.raises(ValueError, match=r"not unit vectors \(lengths .*not a normal pass"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam,
                                     normals=tmp_path / "beauty.exr")
    edge = n.copy()
    edge[::5] *= 0.7                                  # a fifth of the pixels: silhouettes
    write_exr_channels(tmp_path / "n.exr", {f"N.{c}": edge[..., i].astype(np.float32)
                                            for i, c in enumerate("XYZ")})
    notes = []
    g = sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam,
                                     normals=tmp_path / "n.exr", notes=notes)
    assert g.normals is not None
    assert any("normals from EXR channels N.X, N.Y, N.Z" in t for t in notes)


def test_normals_that_do_not_match_the_depth(tmp_path):
    cam, d, n = _plane_scene()
    np.save(tmp_path / "d.npy", d)
    np.save(tmp_path / "n.npy", n[:-1])
    with pytest.raises(ValueError, match=r"normals .*n\.npy are 16 x 11"):
        sio.gbuffer_from_depth_image(tmp_path / "d.npy", camera=cam,
                                     normals=tmp_path / "n.npy")


# -- camera JSON forms -------------------------------------------------------------------

def cam_of(tmp_path, obj, **kw):
    return sio.read_camera_json(camera_file(tmp_path, obj), **kw)


def test_lens_and_sensor_as_blender_states_them(tmp_path):
    c = cam_of(tmp_path, {"lens_mm": 50, "sensor_width_mm": 36, "width": 1920, "height": 1080})
    assert c["form"] == "lens" and c["camera"].is_perspective
    assert c["camera"].fx == pytest.approx(50 / 36 * 1920) == c["camera"].fy
    assert (c["camera"].cx, c["camera"].cy) == (960, 540) and c["size"] == (1920, 1080)
    # portrait, sensor fit auto: the sensor width spans the height
    c = cam_of(tmp_path, {"lens_mm": 50, "sensor_width_mm": 36, "width": 1080, "height": 1920})
    assert c["camera"].fy == pytest.approx(50 / 36 * 1920)
    c = cam_of(tmp_path, {"lens_mm": 50, "sensor_width_mm": 36, "sensor_height_mm": 24,
                          "sensor_fit": "VERTICAL", "width": 1920, "height": 1080})
    assert c["camera"].fy == pytest.approx(50 / 24 * 1080)
    # Blender's lens shift, in units of the fitted (larger) side, with a guard band
    c = cam_of(tmp_path, {"lens_mm": 50, "sensor_width_mm": 36, "width": 200, "height": 100,
                          "shift_x": 0.1, "shift_y": -0.05, "guard": [10, 5]})
    assert c["camera"].cx == pytest.approx(100 + 10 - 0.1 * 200)
    assert c["camera"].cy == pytest.approx(50 + 5 - 0.05 * 200)
    assert c["size"] == (220, 110)
    with pytest.raises(ValueError, match="sensor_height_mm"):
        cam_of(tmp_path, {"lens_mm": 50, "sensor_width_mm": 36, "sensor_fit": "vertical",
                          "width": 10, "height": 10})


def test_lens_form_equals_field_of_view_form(tmp_path):
    vfov = 40.0
    lens = 24 / 2 / math.tan(math.radians(vfov) / 2)  # a 24 mm high sensor
    a = cam_of(tmp_path, {"lens_mm": lens, "sensor_width_mm": 36, "sensor_height_mm": 24,
                          "sensor_fit": "vertical", "width": 300, "height": 200})
    b = cam_of(tmp_path, {"vfov_deg": vfov, "width": 300, "height": 200})
    assert a["camera"].fy == pytest.approx(b["camera"].fy)
    assert b["form"] == "field of view"


def test_k_matrix_and_pixel_centres(tmp_path):
    k = [[500.0, 0, 319.5], [0, 510.0, 239.5], [0, 0, 1]]
    c = cam_of(tmp_path, {"K": k, "pixel_center": 0, "width": 640, "height": 480})
    assert c["form"] == "K matrix"
    assert (c["camera"].fx, c["camera"].fy, c["camera"].cx, c["camera"].cy) == \
        (500, 510, 320, 240)
    c = cam_of(tmp_path, {"K": sum(k, [])})
    assert c["camera"].cx == 319.5 and c["size"] is None
    with pytest.raises(ValueError, match="skew"):
        cam_of(tmp_path, {"K": [[500, 1, 0], [0, 500, 0], [0, 0, 1]]})
    with pytest.raises(ValueError, match=r"pixel_center' must be one of 0, 0.5"):
        cam_of(tmp_path, {"K": k, "pixel_center": 1})


@pytest.mark.parametrize("obj, form, kind", [
    ({"fx": 10, "fy": 10, "cx": 5, "cy": 5}, "intrinsics", "perspective"),
    ({"fx": 10, "fy": 10, "width": 10, "height": 8}, "intrinsics", "perspective"),
    ({"hfov_deg": 90, "width": 10, "height": 8}, "field of view", "perspective"),
    ({"sx": 0.1, "sy": 0.1, "cx": 5, "cy": 5}, "orthographic intrinsics", "orthographic"),
    ({"ortho_scale": 8, "width": 10, "height": 8}, "extent", "orthographic"),
    # an OpenGL projection tells the kind itself: perspective (last row 0 0 -1 0) ...
    ({"projection": [[1.0, 0, 0, 0], [0, 1.25, 0, 0], [0, 0, -1.02, -0.202], [0, 0, -1, 0]],
      "width": 10, "height": 8}, "projection", "perspective"),
    # ... or orthographic (last row 0 0 0 1)
    ({"projection": [[0.2, 0, 0, 0], [0, 0.25, 0, 0], [0, 0, -0.02, -1.02], [0, 0, 0, 1]],
      "width": 10, "height": 8}, "projection", "orthographic"),
])
def test_type_is_optional_where_the_form_says_it(tmp_path, obj, form, kind):
    c = cam_of(tmp_path, obj)
    assert c["form"] == form
    assert c["camera"].is_perspective == (kind == "perspective")


def test_field_of_view_details(tmp_path):
    c = cam_of(tmp_path, {"hfov_deg": 90, "width": 10, "height": 8})
    assert c["camera"].fx == pytest.approx(5) == c["camera"].fy
    assert (c["camera"].cx, c["camera"].cy) == (5, 4)
    c = cam_of(tmp_path, {"fx": 10, "fy": 10, "width": 10, "height": 8})
    assert (c["camera"].cx, c["camera"].cy) == (5, 4)
    c = cam_of(tmp_path, {"ortho_scale": 8, "width": 10, "height": 8})
    assert c["camera"].sy == pytest.approx(0.8)  # 8 units over the 10-pixel width


def test_a_mesh_camera_is_one_object(tmp_path):
    c = cam_of(tmp_path, {"eye": [4, 3, 4], "target": [0, 0, 0], "vfov_deg": 45},
               size=(64, 36))
    assert c["size"] == (64, 36) and c["form"] == "field of view"
    np.testing.assert_allclose(c["view_matrix"], look_at((4, 3, 4), (0, 0, 0)))
    with pytest.raises(ValueError, match="missing key 'width'"):
        cam_of(tmp_path, {"eye": [4, 3, 4], "target": [0, 0, 0], "vfov_deg": 45})
    with pytest.raises(ValueError, match="missing key 'target'"):
        cam_of(tmp_path, {"eye": [4, 3, 4], "vfov_deg": 45, "width": 4, "height": 4})
    with pytest.raises(ValueError, match="rigid"):
        cam_of(tmp_path, {"vfov_deg": 45, "width": 4, "height": 4,
                          "camera_to_world": (2 * np.eye(4)).tolist()})


@pytest.mark.parametrize("obj, message", [
    ({"lens": 50, "width": 4, "height": 4}, "did you mean 'lens_mm'"),
    ({"type": "orthographic", "lens_mm": 50}, "'lens_mm' belongs to perspective cameras"),
    ({"vfov_deg": 50, "lens_mm": 50}, "conflicting camera forms"),
    ({"K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "cx": 3}, "'cx' belongs to the intrinsics form"),
    ({"type": "perspective", "projection": np.ones(16).tolist(), "width": 4,
      "height": 4}, "projection matrix is neither"),
    ({"type": "perspective", "projection": np.eye(4).ravel().tolist(), "width": 4,
      "height": 4}, "'projection' is an orthographic matrix"),
    ({"lens_mm": 50, "width": 4, "height": 4}, "missing key 'sensor_width_mm'"),
    ({"fx": 10, "fy": 10, "width": 4}, "missing key 'height'"),
    ({"vfov_deg": 50, "width": 4, "height": 4, "guard": [1, 2, 3]}, "list of 2 integers"),
])
def test_camera_json_mistakes_are_named(tmp_path, obj, message):
    with pytest.raises(ValueError, match=message) as exc:
        cam_of(tmp_path, obj)
    assert "cam.json" in str(exc.value)


def test_json_reader_failures_name_the_file(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"deep\.json.*nested too deeply"):
        sio.read_camera_json(p)
    p = tmp_path / "big.json"
    p.write_text('{"fx": ' + "9" * 5000 + ', "fy": 1, "cx": 0, "cy": 0}')
    with pytest.raises(ValueError, match=r"big\.json: invalid JSON"):
        sio.read_camera_json(p)
    p.write_text('{"fx": ' + "9" * 400 + ', "fy": 1, "cx": 0, "cy": 0}')
    with pytest.raises(ValueError, match=r"big\.json: key 'fx' must be finite"):
        sio.read_camera_json(p)
    p = tmp_path / "list.json"
    p.write_text("[]")
    with pytest.raises(ValueError, match=r"list\.json: a camera JSON is an object.*camera path"):
        sio.read_camera_json(p)
    p = tmp_path / "bom.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps({"vfov_deg": 60, "width": 4,
                                                 "height": 4}).encode())
    assert sio.read_camera_json(p)["form"] == "field of view"


# -- the array-in API --------------------------------------------------------------------

@pytest.fixture(scope="module")
def demo_gbuffer():
    return ssffao.demo_gbuffer(size=(48, 27))


def test_ambient_occlusion_of_a_depth_array(demo_gbuffer, tmp_path):
    g = demo_gbuffer
    expected = ssffao.ambient_occlusion(g, radius=3.0, directions=8)
    got = ssffao.ambient_occlusion(g.depth, camera=g.camera, normals=g.normals,
                                   guard=(g.gx, g.gy), radius=3.0, directions=8)
    np.testing.assert_array_equal(got, expected)
    assert got.shape == g.inner_shape and got.dtype == np.float32
    cam = {**g.camera.to_dict(), "guard": [g.gx, g.gy]}
    np.testing.assert_array_equal(ssffao.ambient_occlusion(
        g.depth, camera=cam, normals=g.normals, radius=3.0, directions=8), expected)
    path = camera_file(tmp_path, cam)
    np.testing.assert_array_equal(ssffao.ambient_occlusion(
        g.depth, camera=str(path), normals=g.normals, radius=3.0, directions=8), expected)
    rebuilt = ssffao.ambient_occlusion(g.depth, camera=cam, radius=3.0, directions=8)
    assert rebuilt.shape == expected.shape and not np.array_equal(rebuilt, expected)
    with pytest.raises(TypeError, match="needs camera="):
        ssffao.ambient_occlusion(g.depth)
    with pytest.raises(TypeError, match="load it first"):
        ssffao.ambient_occlusion("frame.npz")
    with pytest.raises(TypeError, match="GBuffer carries"):
        ssffao.ambient_occlusion(g, camera=g.camera)


def test_one_default_radius_rule(demo_gbuffer):
    g = demo_gbuffer
    assert g.radius == 3.0
    assert ssffao.compute_ao(g, directions=8).settings.radius == 3.0
    bare = GBuffer(g.depth, g.camera, g.gx, g.gy)
    r = ssffao.compute_ao(bare, directions=8).settings.radius
    assert r == pytest.approx(0.25 * np.median(g.depth[np.isfinite(g.depth)]))
    assert ssffao.default_radius(bare) == r
    assert ssffao.compute_ao(g, directions=8, radius=1.5).settings.radius == 1.5


def test_guard_band_warning(demo_gbuffer):
    g = demo_gbuffer
    with warnings.catch_warnings():
        warnings.simplefilter("error", ssffao.GuardBandWarning)
        ssffao.compute_ao(g, directions=8)  # a 10% guard band: no warning
    with pytest.warns(ssffao.GuardBandWarning, match=r"no guard band.*gx=5, gy=3.*20% to 30%"):
        ssffao.compute_ao(g.crop_inner(), directions=8)
    small = GBuffer(g.depth[1:-1, 1:-1], g.camera.with_offset(1, 1), g.gx - 1, g.gy - 1)
    with pytest.warns(ssffao.GuardBandWarning, match="only gx=4, gy=2"):
        ssffao.compute_ao(small, directions=8)


def test_progress_is_called_per_orientation(demo_gbuffer):
    calls = []
    ssffao.compute_ao(demo_gbuffer, directions=8, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(k, 4) for k in range(1, 5)]


def test_render_at_the_top_level(tmp_path):
    import trimesh
    box = trimesh.creation.box(extents=(2, 1, 2))
    g = ssffao.render(box, eye=(3, 3, 3), target=(0, 0, 0), vfov=50, size=(40, 30))
    assert g.inner_shape == (30, 40) and (g.gx, g.gy) == (4, 3)
    assert np.isfinite(g.depth).any() and np.isinf(g.depth).any()
    box.export(tmp_path / "box.obj")
    rows = []
    h = ssffao.render(str(tmp_path / "box.obj"), eye=(3, 3, 3), target=(0, 0, 0), vfov=50,
                      size=(40, 30), progress=lambda d, t: rows.append(d))
    np.testing.assert_allclose(h.depth, g.depth, rtol=1e-6)
    assert rows[-1] == g.shape[0]


# -- depth images in a bake -------------------------------------------------------------

def _box_frames(tmp_path, n_frames=2):
    """Multilayer EXRs with two view layers' depth (A, B), A's world-space normal pass and
    Blender's 1e10 background, and their camera JSON with the placement."""
    cam = PerspectiveCamera(20, 20, 10, 7)
    d = np.full((14, 20), 5.0)
    d[4:9, 6:12] = 4.0
    d[:2, :3] = 1e10
    n_view = np.zeros(d.shape + (3,))
    n_view[...] = np.array([0.5, 0.3, 1.0]) / np.linalg.norm([0.5, 0.3, 1.0])  # tilted
    view = look_at(np.array([3.0, 2.0, -4.0]), np.array([0.0, 0.5, 0.0]))
    cam_to_world = np.linalg.inv(view)
    n_world = n_view @ cam_to_world[:3, :3].T
    src = tmp_path / "frames"
    src.mkdir()
    for i in range(n_frames):
        chans = {f"A.Normal.{c}": n_world[..., j].astype(np.float32)
                 for j, c in enumerate("XYZ")}
        chans["A.Depth.Z"] = (d + 0.1 * i).astype(np.float32)
        chans["B.Depth.Z"] = (d + 1.0).astype(np.float32)
        write_exr_channels(src / f"f{i}.exr", chans)
    cj = camera_file(tmp_path, {"fx": 20, "fy": 20, "cx": 10, "cy": 7,
                                "camera_to_world": cam_to_world.tolist()})
    return src, cj


def test_bake_reads_depth_channels_background_and_normal_passes(tmp_path):
    """`ssffao bake` takes the depth-image options of `ssffao ao`: --channel picks a view
    layer's depth, --background the sky threshold, --normals a per-frame normal pass (a
    {stem} template; here each multilayer EXR's own world-space pass); each frame equals
    the API's AO of the same image, and a different option is a different frame for
    --resume."""
    from bakekit import rows_by_frame, run_cli
    from ssffao.settings import Settings
    src, cj = _box_frames(tmp_path)
    base = (src, "--camera", cj, "--directions", 8, "--radius", 1.0, "--threads", 1,
            "--no-progress")
    # two view layers: ambiguous without --channel, and the error names the option
    r = run_cli(*base, "--out", tmp_path / "o0")
    assert r.exit_code == 1
    _, by = rows_by_frame(tmp_path / "o0")
    assert "several depth channels" in by["f0"]["error"] and "--channel" in by["f0"]["error"]
    opts = ("--channel", "A.Depth.Z", "--normals", "{stem}.exr", "--normals-channel",
            "A.Normal", "--normals-space", "world")
    out = tmp_path / "o1"
    r = run_cli(*base, *opts, "--out", out)
    assert r.exit_code == 0, r.output
    s = Settings(directions=8, radius=1.0)
    for i in range(2):
        g = sio.gbuffer_from_depth_image(src / f"f{i}.exr", cj, channel="A.Depth.Z",
                                         normals=src / f"f{i}.exr", normals_channel="A.Normal",
                                         normals_space="world")
        np.testing.assert_array_equal(sio.load_ao(out / f"f{i}.npy"),
                                      ssffao.ambient_occlusion(g, settings=s))
    without = sio.gbuffer_from_depth_image(src / "f0.exr", cj, channel="A.Depth.Z")
    assert np.abs(ssffao.ambient_occlusion(without, settings=s) - sio.load_ao(out / "f0.npy")).max() > 1e-3
    # the same options resume; another channel or background is other work
    r = run_cli(*base, *opts, "--out", out, "--resume")
    assert r.exit_code == 0 and "0 done, 2 skipped" in r.output, r.output
    r = run_cli(*base, *opts[2:], "--channel", "B.Depth.Z", "--out", out, "--resume")
    assert r.exit_code == 0 and "2 done, 0 skipped" in r.output, r.output
    r = run_cli(*base, *opts, "--background", 4.5, "--out", out, "--resume")
    assert r.exit_code == 0 and "2 done, 0 skipped" in r.output, r.output
    g = sio.gbuffer_from_depth_image(src / "f0.exr", cj, channel="A.Depth.Z", background=4.5,
                                     normals=src / "f0.exr", normals_channel="A.Normal",
                                     normals_space="world")
    assert np.isinf(g.depth).sum() > 200    # the wall is sky now, the box is not
    np.testing.assert_array_equal(sio.load_ao(out / "f0.npy"), ssffao.ambient_occlusion(g, settings=s))


def test_bake_depth_options_are_checked_before_any_frame(tmp_path):
    from bakekit import rows_by_frame, run_cli
    src, cj = _box_frames(tmp_path)
    base = (src, "--camera", cj, "--out", tmp_path / "out", "--directions", 8)
    r = run_cli(*base, "--normals", "n.exr")
    assert r.exit_code == 1 and "names one file for 2 depth images" in r.output
    r = run_cli(*base, "--normals-channel", "A.Normal")
    assert r.exit_code == 1 and "give normals too" in r.output
    r = run_cli(*base, "--background", 0)
    assert r.exit_code == 1 and "background" in r.output
    r = run_cli("scene:courtyard", "--orbit-frames", 1, "--out", tmp_path / "o2",
                "--channel", "Z")
    assert r.exit_code == 1 and "apply to depth images" in r.output
    r = run_cli(*base[:-4], "--out", tmp_path / "o3", "--directions", 8, "--channel",
                "A.Depth.Z", "--normals", "{stem}.missing.exr", "--no-progress")
    assert r.exit_code == 1
    _, by = rows_by_frame(tmp_path / "o3")
    assert "f0.missing.exr" in by["f0"]["error"], by["f0"]["error"]


def test_ambient_occlusion_takes_threads_and_progress(demo_gbuffer):
    """The one-call API takes ``threads=`` and ``progress=`` as compute_ao does (they once
    fell into the settings' overrides, a TypeError)."""
    s = ssffao.Settings(directions=4, radius=1.0)
    calls = []
    one = ssffao.ambient_occlusion(demo_gbuffer, settings=s, threads=1,
                                   progress=lambda done, total: calls.append((done, total)))
    np.testing.assert_array_equal(one, ssffao.ambient_occlusion(demo_gbuffer, settings=s))
    assert calls == [(1, 2), (2, 2)]
    with pytest.raises(ValueError, match="threads must be"):
        ssffao.ambient_occlusion(demo_gbuffer, settings=s, threads=0)


def test_bake_frame_warnings_are_notes(tmp_path):
    """A frame's warning (here: no guard band) is one note for all the frames that gave
    it, and --quiet silences it (it was a raw Python warning per frame)."""
    from bakekit import run_cli
    src, cj = _box_frames(tmp_path)
    base = (src, "--camera", cj, "--channel", "A.Depth.Z", "--directions", 8, "--radius", 1.0,
            "--threads", 1, "--no-progress")
    r = run_cli(*base, "--out", tmp_path / "o1")
    assert r.exit_code == 0, r.output
    notes = [ln for ln in r.stderr.splitlines() if "guard band" in ln]
    assert len(notes) == 1 and notes[0].startswith("note: ") and notes[0].endswith("(2 frames)")
    r = run_cli(*base, "--out", tmp_path / "o2", "-q")
    assert r.exit_code == 0 and "guard band" not in r.output


def test_a_kinect_style_depth_png_in_millimetres(tmp_path):
    """A 16-bit PNG of integer millimetres with 0 for holes (Kinect, RealSense, Open3D) is
    read with the camera JSON's "depth_scale" (and "background": 0): depth = code x scale,
    holes are sky. Without the key the error says what to give."""
    from click.testing import CliRunner
    from ssffao.cli import main
    from ssffao.io import write_png
    rng = np.random.default_rng(5)
    mm = (2000 + 300 * rng.random((20, 32))).astype(np.uint16)
    mm[6:12, 10:18] = 1500                       # a box in front
    mm[0, :5] = 0                                # holes
    write_png(tmp_path / "kinect.png", mm)
    cam = {"fx": 30, "fy": 30, "cx": 16, "cy": 10, "guard": [2, 2], "depth_scale": 0.001,
           "background": 0}
    cj = camera_file(tmp_path, cam)
    g = sio.gbuffer_from_depth_image(tmp_path / "kinect.png", cj)
    finite = mm > 0
    np.testing.assert_array_equal(g.depth[finite], mm[finite].astype(np.float64) * 0.001)
    assert np.isinf(g.depth[~finite]).all()
    r = CliRunner().invoke(main, ["ao", str(tmp_path / "kinect.png"), "--camera", str(cj),
                                  "--out", str(tmp_path / "ao.npy"), "--radius", "0.5"])
    assert r.exit_code == 0, r.output
    ao = np.load(tmp_path / "ao.npy")
    assert ao.shape == (16, 28) and ao.min() < 0.95
    plain = camera_file(tmp_path, {k: v for k, v in cam.items() if k != "depth_scale"}, "p.json")
    with pytest.raises(ValueError, match="depth_scale"):
        sio.gbuffer_from_depth_image(tmp_path / "kinect.png", plain)
    with pytest.raises(ValueError, match="depth_scale.*positive|must be positive"):
        sio.gbuffer_from_depth_image(tmp_path / "kinect.png",
                                     camera_file(tmp_path, dict(cam, depth_scale=0), "z.json"))
