import numpy as np
import pytest

from ssffao.camera import OrthographicCamera, PerspectiveCamera
from ssffao.gbuffer import GBuffer, load_gbuffer, normals_from_depth, save_gbuffer
from synthetic import perspective, plane_gbuffer


def test_npz_round_trip_keeps_everything(tmp_path, rng):
    cam = perspective(32, 18, 3, 2)
    d = rng.uniform(1, 5, (22, 38)).astype(np.float32)
    d[0, 0] = np.inf
    n = rng.normal(size=(22, 38, 3))
    g = GBuffer(d, cam, 3, 2, n, np.eye(4), 2.5)
    save_gbuffer(tmp_path / "g.npz", g)
    h = load_gbuffer(tmp_path / "g.npz")
    assert h.depth.dtype == np.float32
    np.testing.assert_array_equal(h.depth, d)
    np.testing.assert_array_equal(h.normals, n)
    assert h.camera == cam and (h.gx, h.gy) == (3, 2) and h.radius == 2.5
    np.testing.assert_array_equal(h.view_matrix, np.eye(4))
    assert not list(tmp_path.glob("*.tmp*"))


def test_orthographic_round_trip(tmp_path):
    cam = OrthographicCamera(0.5, 0.5, 8, 8)
    g = GBuffer(np.ones((16, 16)), cam)
    save_gbuffer(tmp_path / "o.npz", g)
    assert load_gbuffer(tmp_path / "o.npz").camera == cam


@pytest.mark.parametrize("depth, match", [
    (np.array([[1.0, np.nan], [1, 1]]), "NaN"),
    (np.array([[1.0, 0.0], [1, 1]]), "positive"),
    (np.array([[1.0, -2.0], [1, 1]]), "positive"),
    (np.array([[1.0, -np.inf], [1, 1]]), "positive"),
    (np.ones(5), "2-D"),
    (np.ones((1, 5)), "at least 2 x 2"),
    (np.array([["a", "b"], ["c", "d"]]), "real-valued"),
])
def test_bad_depth_is_named(depth, match):
    with pytest.raises((ValueError, TypeError), match=match):
        GBuffer(depth, PerspectiveCamera(1, 1, 1, 1))


def test_bad_guard_normals_camera():
    cam = PerspectiveCamera(1, 1, 1, 1)
    with pytest.raises(ValueError, match="leaves no inner pixels"):
        GBuffer(np.ones((10, 10)), cam, 5, 0)
    with pytest.raises(ValueError, match=">= 0"):
        GBuffer(np.ones((10, 10)), cam, -1, 0)
    with pytest.raises(ValueError, match="normals must have shape"):
        GBuffer(np.ones((10, 10)), cam, normals=np.ones((10, 10)))
    with pytest.raises(TypeError, match="camera"):
        GBuffer(np.ones((10, 10)), "camera")
    with pytest.raises(ValueError, match="view_matrix"):
        GBuffer(np.ones((10, 10)), cam, view_matrix=np.eye(3))


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_gbuffer(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match="bad.npz"):
        load_gbuffer(bad)
    np.savez(tmp_path / "nodepth.npz", fx=1.0)
    with pytest.raises(ValueError, match="missing array 'depth'"):
        load_gbuffer(tmp_path / "nodepth.npz")
    np.savez(tmp_path / "nocam.npz", depth=np.ones((4, 4)))
    with pytest.raises(ValueError, match="missing camera scalar 'cx'"):
        load_gbuffer(tmp_path / "nocam.npz")


@pytest.mark.parametrize("normal", [(0, 0, 1), (0.3, 0.5, 0.8), (-0.6, 0.2, 0.5), (0, 0.95, 0.3)])
def test_normals_from_depth_on_planes(normal):
    g = plane_gbuffer(normal)
    n = normals_from_depth(g.depth, g.camera)
    expected = np.asarray(normal, float) / np.linalg.norm(normal)
    finite = np.isfinite(g.depth)
    np.testing.assert_allclose(n[finite], np.broadcast_to(expected, n[finite].shape), atol=1e-6)


def test_normals_stay_clean_at_a_discontinuity():
    # two fronto-parallel planes at depth 2 and 10: every pixel keeps (0, 0, 1)
    cam = PerspectiveCamera(20, 20, 8, 8)
    d = np.full((16, 16), 2.0)
    d[:, 8:] = 10.0
    n = normals_from_depth(d, cam)
    np.testing.assert_allclose(n, np.broadcast_to([0, 0, 1.0], n.shape), atol=1e-9)


def test_normals_face_the_camera_and_sky_is_zero(rng):
    cam = PerspectiveCamera(20, 20, 8, 8)
    d = rng.uniform(1, 3, (16, 16))
    d[3, 3] = np.inf
    n = normals_from_depth(d, cam)
    v = cam.view_dirs(*cam.pixel_grid(16, 16))
    finite = np.isfinite(d)
    assert np.all(np.sum(n * v, axis=-1)[finite] > 0)
    np.testing.assert_array_equal(n[3, 3], 0)
    np.testing.assert_allclose(np.linalg.norm(n[finite], axis=-1), 1)


def _npz_with(tmp_path, name="g.npz", **members):
    base = {"depth": np.ones((4, 6)), "fx": 5.0, "fy": 5.0, "cx": 3.0, "cy": 2.0}
    base.update(members)
    base = {k: v for k, v in base.items() if v is not None}
    np.savez(tmp_path / name, **base)
    return tmp_path / name


@pytest.mark.parametrize("members, message", [
    (dict(gx=1.7), "'gx' must be an integer, got 1.7"),
    (dict(gx=np.inf), "'gx' must be an integer, got inf"),
    (dict(gy=-1), "'gy' must be >= 0"),
    (dict(gx=np.array("2")), "'gx' must be a number"),
    (dict(fx=np.array("2")), "'fx' must be a number"),
    (dict(fx=np.array([1.0, 2.0])), "'fx' must be a single number"),
    (dict(cx=np.nan), "'cx' must be finite"),
    (dict(radius=0.0), "'radius' must be positive"),
    (dict(gx=True), "'gx' must be a number"),
])
def test_scalars_are_checked_before_they_are_used(tmp_path, members, message):
    p = _npz_with(tmp_path, **members)
    with pytest.raises(ValueError) as exc:
        load_gbuffer(p)
    assert message in str(exc.value) and "g.npz" in str(exc.value)


def test_integral_float_guard_is_accepted(tmp_path):
    g = load_gbuffer(_npz_with(tmp_path, gx=1.0, gy=np.int32(1)))
    assert (g.gx, g.gy) == (1, 1) and isinstance(g.gx, int)


def test_a_text_file_named_npz_is_not_a_zip(tmp_path):
    p = tmp_path / "notes.npz"
    p.write_text("depth = 1, 2, 3\n")
    with pytest.raises(ValueError) as exc:
        load_gbuffer(p)
    msg = str(exc.value)
    assert "notes.npz" in msg and "not a valid .npz file" in msg and "pickle" not in msg


def test_members_that_are_not_used_are_not_decompressed(tmp_path):
    import zipfile
    p = _npz_with(tmp_path)
    with zipfile.ZipFile(p, "a") as z:  # a member that fails the moment it is decoded
        z.writestr("extra.npy", b"\x93NUMPY garbage that is not an array header")
    with np.load(p) as z, pytest.raises(ValueError):
        z["extra"]
    g = load_gbuffer(p)
    assert g.depth.shape == (4, 6)


def test_save_is_atomic_and_durable(tmp_path, monkeypatch):
    import os
    from ssffao.io import atomic
    synced = []
    real = atomic.os.fsync
    monkeypatch.setattr(atomic.os, "fsync", lambda fd: (synced.append(fd), real(fd)))
    g = GBuffer(np.ones((4, 4)), PerspectiveCamera(1, 1, 2, 2))
    save_gbuffer(tmp_path / "g.npz", g)
    assert synced and sorted(os.listdir(tmp_path)) == ["g.npz"]
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(tmp_path / "g.npz").st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(TypeError, match="GBuffer"):
        save_gbuffer(tmp_path / "h.npz", {"depth": 1})


def test_normals_of_a_ramp_do_not_depend_on_rounding():
    """A depth ramp has equal left and right differences: the central difference is
    taken, so scaling the depth by 1.0000001 (which flips the rounding of the two
    differences at about a third of the pixels) leaves the normals unchanged."""
    cam = PerspectiveCamera(30.0, 30.0, 16.0, 14.0)
    u = np.arange(32)[None, :] + 0.5
    v = np.arange(28)[:, None] + 0.5
    d = 2.0 + 0.05 * u + 0.02 * v
    a = normals_from_depth(d, cam)
    b = normals_from_depth(d * 1.0000001, cam)
    np.testing.assert_allclose(a, b, atol=1e-6)


@pytest.mark.parametrize("factor", [1e150, 1e-150, 1e300, 5e-300])
def test_normals_from_depth_are_scale_invariant_at_extreme_scales(factor):
    cam = PerspectiveCamera(20, 20, 8, 8)
    d = np.random.default_rng(3).uniform(1, 3, (16, 16))
    n = normals_from_depth(d, cam)
    m = normals_from_depth(d * factor, cam)
    assert np.all(np.isfinite(m))
    np.testing.assert_allclose(m, n, atol=1e-9)


def test_given_normals_any_length_but_finite():
    cam = PerspectiveCamera(20, 20, 4, 4)
    d = np.full((8, 8), 2.0)
    nrm = np.zeros((8, 8, 3))
    nrm[..., 2] = 1e-300                      # tiny but a direction
    nrm[0, 0] = (0.0, 1e200, 1e200)           # huge
    n = GBuffer(d, cam, normals=nrm).view_normals()
    np.testing.assert_allclose(n[1:, 1:], np.broadcast_to([0, 0, 1.0], n[1:, 1:].shape))
    np.testing.assert_allclose(n[0, 0], [0, 2 ** -0.5, 2 ** -0.5])
    nrm[2, 3] = (np.inf, 0.0, 1.0)
    with pytest.raises(ValueError, match="infinite components at 1 non-sky pixels .*row 2, column 3"):
        GBuffer(d, cam, normals=nrm).view_normals()
    nrm[2, 3] = 0.0
    with pytest.raises(ValueError, match="zero-length at 1 non-sky"):
        GBuffer(d, cam, normals=nrm).view_normals()


def test_a_depth_range_beyond_float64_is_refused_whatever_the_median():
    """Depths 1e-300 .. 1e300 in one buffer: refused whether or not the median is near 1
    (a median near 1 once skipped the check, and both paths returned NaN everywhere);
    1e-6 .. 1e6 (the ratio limit) computes, finite."""
    from ssffao.fast.combine import ambient_obscurance
    from ssffao.gbuffer import unit_scale
    from ssffao.settings import Settings
    cam = PerspectiveCamera.from_fov(60, 24, 16)
    rng = np.random.default_rng(0)
    d = 10.0 ** rng.uniform(-1, 1, (16, 24))        # the median near 1: no scale to apply
    d[3, 5], d[9, 17] = 1e-300, 1e300
    with pytest.raises(ValueError, match="more decades than float64"):
        unit_scale(GBuffer(d, cam), Settings(radius=1.0))
    d[3, 5], d[9, 17] = 1e-6, 1e6
    a = ambient_obscurance(GBuffer(d, cam), Settings(directions=8, radius=1.0)).obscurance
    assert np.all(np.isfinite(a)) and a.min() >= 0 and a.max() <= 1
