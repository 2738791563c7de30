"""Tests of the seeded procedural scenes (ssffao.scenes.procedural)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
import trimesh
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

from ssffao.scenes.procedural import PROCEDURAL, procedural_scene
from ssffao.scenes.spec import SceneSpec

NAMES = sorted(PROCEDURAL)
MAX_TRIANGLES = 150_000  # budget for the default detail
MIN_TRIANGLES = 1_000  # anything smaller is not a useful test scene
CAMERA_SEEDS = [0, 1, 2]  # seeds whose camera placement is checked


@lru_cache(maxsize=None)
def _scene(name: str, seed: int) -> SceneSpec:
    """A scene at default detail, built once per test session."""
    return PROCEDURAL[name](seed)


@pytest.fixture(scope="module")
def scenes() -> dict:
    """Every scene at seed 0 and default detail."""
    return {name: _scene(name, 0) for name in NAMES}


def _caster(mesh: trimesh.Trimesh):
    """A function ``(origins, dirs) -> first-hit distance`` (``inf`` on a miss)."""
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, mesh.vertices.astype(np.float32), mesh.faces.astype(np.int32))

    def cast(origins, dirs):
        dirs = np.asarray(dirs, np.float64).reshape(-1, 3)
        dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        origins = np.broadcast_to(np.asarray(origins, np.float64), dirs.shape)
        t = scene.run(
            np.ascontiguousarray(origins, np.float32),
            np.ascontiguousarray(dirs, np.float32),
            query="DISTANCE",
        )
        t = np.asarray(t, np.float64)
        return np.where(t > 1e30, np.inf, t)  # embree reports misses as 1e37

    return cast


def _frame_dirs(spec: SceneSpec, width: int = 64, height: int = 36) -> np.ndarray:
    """World-space ray directions through a coarse 16:9 frame, row-major, top row first."""
    eye, target = np.array(spec.eye), np.array(spec.target)
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, spec.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    tan_v = np.tan(np.radians(spec.vfov_deg) / 2)
    tan_h = tan_v * width / height
    x = ((np.arange(width) + 0.5) / width * 2 - 1) * tan_h
    y = (1 - (np.arange(height) + 0.5) / height * 2) * tan_v
    X, Y = np.meshgrid(x, y)
    d = fwd + X[..., None] * right + Y[..., None] * up
    return d.reshape(-1, 3)


# --- registry --------------------------------------------------------------------


def test_registry_names():
    assert set(PROCEDURAL) == {"courtyard", "terrain", "boxes", "canyon", "colonnade"}


def test_unknown_name_lists_valid_choices():
    with pytest.raises(ValueError) as err:
        procedural_scene("nope")
    for name in NAMES:
        assert name in str(err.value)


def test_procedural_scene_dispatches():
    spec = procedural_scene("boxes", seed=3, detail=0.2)
    direct = PROCEDURAL["boxes"](3, detail=0.2)
    assert spec.name == "boxes"
    np.testing.assert_array_equal(spec.mesh.vertices, direct.mesh.vertices)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("detail", [0.0, -1.0, float("nan")])
def test_bad_detail_rejected(name, detail):
    with pytest.raises(ValueError):
        PROCEDURAL[name](0, detail=detail)


# --- meshes ----------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_builds_valid_mesh(scenes, name):
    spec = scenes[name]
    assert isinstance(spec, SceneSpec)
    assert spec.name == name
    mesh = spec.mesh
    assert isinstance(mesh, trimesh.Trimesh)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    assert v.ndim == 2 and v.shape[1] == 3 and f.ndim == 2 and f.shape[1] == 3
    assert np.all(np.isfinite(v))
    assert np.issubdtype(f.dtype, np.integer)
    assert f.min() >= 0 and f.max() < len(v)
    assert MIN_TRIANGLES <= len(f) <= MAX_TRIANGLES
    # No degenerate triangles: repeated indices or (near) zero area.
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    diag = np.linalg.norm(np.ptp(v, axis=0))
    assert mesh.area_faces.min() > 1e-12 * diag**2


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_per_seed(scenes, name):
    again = PROCEDURAL[name](0)
    np.testing.assert_array_equal(again.mesh.vertices, scenes[name].mesh.vertices)
    np.testing.assert_array_equal(again.mesh.faces, scenes[name].mesh.faces)
    assert (again.eye, again.target, again.radius) == (
        scenes[name].eye,
        scenes[name].target,
        scenes[name].radius,
    )
    other = _scene(name, 1)
    same_shape = other.mesh.vertices.shape == again.mesh.vertices.shape
    assert not (same_shape and np.array_equal(other.mesh.vertices, again.mesh.vertices))


@pytest.mark.parametrize("name", NAMES)
def test_detail_scales_triangle_count(scenes, name):
    low = PROCEDURAL[name](0, detail=0.25)
    assert 0 < len(low.mesh.faces) < len(scenes[name].mesh.faces)
    assert np.all(np.isfinite(low.mesh.vertices))


# --- camera and radius -----------------------------------------------------------


@pytest.mark.parametrize("seed", CAMERA_SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_target_inside_bounds_and_radius(name, seed):
    spec = _scene(name, seed)
    lo, hi = spec.mesh.bounds
    target = np.array(spec.target)
    assert np.all(target >= lo) and np.all(target <= hi)
    diag = np.linalg.norm(hi - lo)
    assert 0 < spec.radius < diag
    assert 10 < spec.vfov_deg < 120
    assert np.linalg.norm(target - np.array(spec.eye)) > 0


@pytest.mark.parametrize("seed", CAMERA_SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_eye_outside_geometry(name, seed):
    spec = _scene(name, seed)
    cast = _caster(spec.mesh)
    eye = np.array(spec.eye)
    # Every scene is outdoors: straight up from the eye is open sky, so the eye is
    # not enclosed by any solid.
    assert np.isinf(cast(eye, [[0.0, 1.0, 0.0]])[0])
    # ... and it keeps a clearance from all surfaces around it (26 directions).
    g = np.array([-1.0, 0.0, 1.0])
    dirs = np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3)
    dirs = dirs[np.any(dirs != 0, axis=1)]
    assert cast(eye, dirs).min() > 0.1 * spec.radius


@pytest.mark.parametrize("seed", CAMERA_SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_view_ray_hits_scene(name, seed):
    spec = _scene(name, seed)
    cast = _caster(spec.mesh)
    eye, target = np.array(spec.eye), np.array(spec.target)
    t = cast(eye, [target - eye])[0]
    assert np.isfinite(t)
    assert t > 0.1 * np.linalg.norm(target - eye)  # not blocked right in front of the eye


@pytest.mark.parametrize("seed", CAMERA_SEEDS)
@pytest.mark.parametrize(
    "name, min_sky, max_sky",
    [
        ("courtyard", 0.01, 0.4),  # open sky above the courtyard
        ("canyon", 0.005, 0.25),  # a narrow strip of sky
        ("terrain", 0.0, 0.4),
        ("boxes", 0.0, 0.4),
        ("colonnade", 0.005, 0.3),  # the open strip above the nave
    ],
)
def test_frame_composition(name, min_sky, max_sky, seed):
    spec = _scene(name, seed)
    width, height = 64, 36
    t = _caster(spec.mesh)(np.array(spec.eye), _frame_dirs(spec, width, height))
    sky = np.isinf(t).reshape(height, width)
    assert min_sky <= sky.mean() <= max_sky
    # Any sky is at the top of the frame, not at the bottom.
    assert not sky[-height // 4 :].any()
    if min_sky > 0:
        assert sky[: height // 2].any()
