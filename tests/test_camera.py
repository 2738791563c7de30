import math

import numpy as np
import pytest

from ssffao.camera import (OrthographicCamera, PerspectiveCamera, camera_from_dict,
                           camera_from_projection, linear_depth_from_ndc,
                           linear_depth_from_ray_length, linear_depth_from_window, look_at,
                           ndc_from_linear_depth, orthographic_projection_matrix,
                           perspective_projection_matrix, ray_length_from_linear_depth,
                           window_from_linear_depth)

CAMERAS = [PerspectiveCamera(300.0, 280.0, 161.0, 92.5), OrthographicCamera(0.02, 0.03, 160.0, 90.0)]


@pytest.mark.parametrize("cam", CAMERAS, ids=["perspective", "orthographic"])
def test_project_unproject_round_trip(cam, rng):
    u = rng.uniform(0, 320, 500)
    v = rng.uniform(0, 180, 500)
    d = rng.uniform(0.1, 1e4, 500)
    p = cam.unproject(u, v, d)
    u2, v2, d2 = cam.project(p)
    np.testing.assert_allclose(u2, u, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(v2, v, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(d2, d, rtol=1e-12)
    assert np.all(p[..., 2] < 0)  # in front: -z


def test_conventions_pixel_centre_and_axes():
    cam = PerspectiveCamera(100.0, 100.0, 50.0, 40.0)
    # pixel (r, c) = (39, 49) has centre (49.5, 39.5): right of and below the centre
    p = cam.unproject(49.5 + 1, 39.5 + 1, 2.0)
    assert p[0] > 0 and p[1] < 0 and p[2] == -2.0
    v = cam.view_dirs(50.0, 40.0)
    np.testing.assert_allclose(v, [0, 0, 1])


def test_from_fov_matches_scene_readme_formula():
    cam = PerspectiveCamera.from_fov(60, 1280, 720, gx=128, gy=72)
    assert math.isclose(cam.fy, 360 / math.tan(math.radians(30)))
    assert cam.fx == cam.fy
    assert (cam.cx, cam.cy) == (640 + 128, 360 + 72)


@pytest.mark.parametrize("cam", CAMERAS, ids=["perspective", "orthographic"])
def test_dict_round_trip(cam):
    assert camera_from_dict(cam.to_dict()) == cam


@pytest.mark.parametrize("convention", ["gl", "d3d"])
@pytest.mark.parametrize("reversed_z", [False, True])
@pytest.mark.parametrize("far", [50.0, math.inf])
def test_perspective_ndc_round_trip(convention, reversed_z, far, rng):
    p = perspective_projection_matrix(300, 300, 160, 90, 320, 180, 0.1, far,
                                      convention=convention, reversed_z=reversed_z)
    cam = camera_from_projection(p, 320, 180)
    assert cam.fx == pytest.approx(300) and cam.cx == pytest.approx(160)
    assert cam.cy == pytest.approx(90)
    d = rng.uniform(0.1, 49.0, 1000)
    z = ndc_from_linear_depth(d, p)
    lo, hi = (-1, 1) if convention == "gl" else (0, 1)
    assert np.all((z >= lo - 1e-12) & (z <= hi + 1e-12))
    np.testing.assert_allclose(linear_depth_from_ndc(z, p), d, rtol=1e-9)
    # near maps to the near end of the range, reversed-Z flips it
    near_val = ndc_from_linear_depth(0.1, p)
    assert near_val == pytest.approx(hi if reversed_z else lo)


def test_float32_reversed_z_infinite_far_keeps_precision(rng):
    p = perspective_projection_matrix(300, 300, 160, 90, 320, 180, 0.01, math.inf,
                                      convention="d3d", reversed_z=True)
    d = rng.uniform(0.01, 1e5, 10000)
    z = ndc_from_linear_depth(d, p).astype(np.float32)
    back = linear_depth_from_ndc(z, p)
    assert np.max(np.abs(back - d) / d) < 1e-6


def test_infinite_far_sky_value_becomes_inf():
    p = perspective_projection_matrix(300, 300, 160, 90, 320, 180, 0.1, math.inf,
                                      convention="d3d", reversed_z=True)
    d = linear_depth_from_ndc(np.array([0.0, 0.5]), p)
    assert np.isinf(d[0]) and d[1] == pytest.approx(0.2)


def test_gl_window_round_trip(rng):
    p = perspective_projection_matrix(300, 300, 160, 90, 320, 180, 0.5, 100.0)
    d = rng.uniform(0.5, 99, 200)
    np.testing.assert_allclose(linear_depth_from_window(window_from_linear_depth(d, p), p), d,
                               rtol=1e-9)


def test_orthographic_projection_round_trip(rng):
    p = orthographic_projection_matrix(0.02, 0.03, 160, 90, 320, 180, 1.0, 11.0)
    cam = camera_from_projection(p, 320, 180)
    assert isinstance(cam, OrthographicCamera)
    assert cam.sx == pytest.approx(0.02) and cam.sy == pytest.approx(0.03)
    assert cam.cx == pytest.approx(160) and cam.cy == pytest.approx(90)
    d = rng.uniform(1, 11, 100)
    np.testing.assert_allclose(linear_depth_from_ndc(ndc_from_linear_depth(d, p), p), d)


@pytest.mark.parametrize("cam", CAMERAS, ids=["perspective", "orthographic"])
def test_ray_length_round_trip(cam, rng):
    d = rng.uniform(0.5, 10, (18, 32))
    length = ray_length_from_linear_depth(d, cam)
    if cam.is_perspective:
        assert np.all(length >= d)
    np.testing.assert_allclose(linear_depth_from_ray_length(length, cam), d)


def test_ray_length_matches_geometry():
    cam = PerspectiveCamera(50.0, 50.0, 16.0, 9.0)
    d = np.full((18, 32), 3.0)
    p = cam.positions(d)
    np.testing.assert_allclose(ray_length_from_linear_depth(d, cam), np.linalg.norm(p, axis=-1))


def test_look_at_is_a_rigid_transform_to_the_convention():
    m = look_at((1, 2, 3), (4, 2, -1))
    r = m[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    target_view = m[:3, :3] @ np.array([4, 2, -1]) + m[:3, 3]
    np.testing.assert_allclose(target_view[:2], 0, atol=1e-12)
    assert target_view[2] < 0


@pytest.mark.parametrize("kwargs, match", [
    (dict(fx=float("nan"), fy=1, cx=0, cy=0), "fx must be finite"),
    (dict(fx=-1, fy=1, cx=0, cy=0), "fx must be positive"),
    (dict(fx=1, fy=1, cx=float("inf"), cy=0), "cx must be finite"),
    (dict(fx="a", fy=1, cx=0, cy=0), "fx must be a number"),
    (dict(fx="2", fy=1, cx=0, cy=0), "fx must be a number"),
    (dict(fx=True, fy=1, cx=0, cy=0), "fx must be a number"),
])
def test_bad_camera_parameters_are_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        PerspectiveCamera(**kwargs)


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="vfov_deg"):
        PerspectiveCamera.from_fov(180, 10, 10)
    with pytest.raises(ValueError, match="4x4"):
        camera_from_projection(np.eye(3), 10, 10)
    with pytest.raises(ValueError, match="neither perspective"):
        camera_from_projection(np.ones((4, 4)), 10, 10)
    with pytest.raises(ValueError, match="NaN"):
        linear_depth_from_ndc(np.array([np.nan]), perspective_projection_matrix(1, 1, 0, 0, 2, 2, 0.1))
    with pytest.raises(ValueError, match="behind the camera"):
        linear_depth_from_ndc(np.array([5.0]), perspective_projection_matrix(1, 1, 0, 0, 2, 2, 0.1, 10))
    with pytest.raises(ValueError, match="far"):
        perspective_projection_matrix(1, 1, 0, 0, 2, 2, 1.0, 0.5)
    with pytest.raises(ValueError, match="eye and target"):
        look_at((0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="up vector"):
        look_at((0, 0, 0), (0, 1, 0))
    with pytest.raises(ValueError, match="either fx"):
        camera_from_dict({"cx": 1, "cy": 1})
