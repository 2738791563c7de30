import numpy as np
import pytest

from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.geometry import sample_sheet, sheet_mesh
from synthetic import perspective, plane_depth


@pytest.mark.parametrize("cam", [perspective(), OrthographicCamera(0.1, 0.1, 40, 30)],
                         ids=["perspective", "orthographic"])
@pytest.mark.parametrize("normal", [(0.2, -0.2, 0.95), (0.45, 0.1, 0.85)])
def test_sheet_of_a_plane_is_the_plane(cam, normal, rng):
    shape = (60, 80)
    d = plane_depth(normal, cam, shape, offset=5.0)
    assert np.all(np.isfinite(d))
    u = rng.uniform(0.5, 79.5, 1000)
    v = rng.uniform(0.5, 59.5, 1000)
    expected = plane_depth(normal, cam, shape, offset=5.0)  # same plane, sampled anywhere
    rx, ry = cam.ray_xy(u, v)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    if cam.is_perspective:
        exact = 5.0 / -(n[0] * rx + n[1] * ry - n[2])
    else:
        exact = (5.0 + n[0] * rx + n[1] * ry) / n[2]
    np.testing.assert_allclose(sample_sheet(d, cam, u, v), exact, rtol=1e-10)
    del expected


def test_sheet_at_pixel_centres_is_the_depth(rng):
    cam = perspective(20, 10, 0, 0)
    d = rng.uniform(1, 9, (10, 20))
    u, v = cam.pixel_grid(10, 20)
    np.testing.assert_allclose(sample_sheet(d, cam, u, v), d)


def test_sheet_triangles_split_on_the_main_diagonal():
    cam = OrthographicCamera(1, 1, 1, 1)
    d = np.array([[1.0, 2.0], [3.0, 5.0]])
    # centre of the quad lies on the diagonal (0,0)-(1,1): mean of d00 and d11
    assert sample_sheet(d, cam, 1.0, 1.0) == pytest.approx(3.0)
    # lower triangle (fx >= fy) uses d01; upper uses d10
    assert sample_sheet(d, cam, 1.5, 0.5) == pytest.approx(2.0)
    assert sample_sheet(d, cam, 0.5, 1.5) == pytest.approx(3.0)


def test_sky_and_outside_are_empty():
    cam = OrthographicCamera(1, 1, 2, 2)
    d = np.ones((4, 4))
    d[0, 0] = np.inf
    assert np.isinf(sample_sheet(d, cam, 0.9, 0.8))     # triangle with the sky vertex
    assert np.isfinite(sample_sheet(d, cam, 2.0, 2.0))
    assert np.isinf(sample_sheet(d, cam, 0.2, 2.0))     # outside the hull of centres
    assert np.isinf(sample_sheet(d, cam, 2.0, 3.7))


def test_transposing_a_square_buffer_transposes_the_sheet(rng):
    cam = PerspectiveCamera(30, 30, 8, 8)
    d = rng.uniform(1, 3, (16, 16))
    u = rng.uniform(0.5, 15.5, 300)
    v = rng.uniform(0.5, 15.5, 300)
    np.testing.assert_allclose(sample_sheet(d.T, cam, v, u), sample_sheet(d, cam, u, v),
                               rtol=1e-12)


def test_sheet_mesh_and_skirts():
    cam = PerspectiveCamera(10, 10, 3, 3)
    d = np.full((6, 6), 2.0)
    verts, faces, n_sheet = sheet_mesh(d, cam)
    assert n_sheet == 2 * 5 * 5 and len(faces) == n_sheet   # no sky, no skirts
    d[2:4, 2:4] = np.inf
    verts, faces, n_sheet = sheet_mesh(d, cam)
    assert len(faces) > n_sheet                               # skirts close the hole
    assert np.all(np.isfinite(verts))
    skirt = verts[faces[n_sheet:]].reshape(-1, 3)
    assert skirt[:, 2].min() < -10                            # extruded away from the camera
    # every skirt vertex lies on a view ray of a sheet vertex: x/z, y/z preserved
    ratio = skirt[:, :2] / skirt[:, 2:]
    finite = np.isfinite(d).ravel()
    sheet_ratio = verts[:36][finite, :2] / verts[:36][finite, 2:]
    for r in ratio:
        assert np.min(np.linalg.norm(sheet_ratio - r, axis=1)) < 1e-9
