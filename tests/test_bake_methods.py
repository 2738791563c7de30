"""What a bake computes: the object-space tracer beside the screen-space methods, the
radius of a Falloff object, and the default orbit of a scene."""

import numpy as np
import pytest

from bakekit import (GUARD, SETTINGS, SIZE, npy_bytes, one_numba_thread, orbit_gbuffers,
                     run_cli, statuses, write_gbuffers)  # noqa: F401 (fixture)
from ssffao import Settings, compute_ao
from ssffao import bake as bk
from ssffao.falloff import Falloff
from ssffao.io import load_ao
from ssffao.raytrace import object_space_reference
from ssffao.scenes.render import mesh_to_view


def bake(inputs, out, **kw):
    kw.setdefault("settings", SETTINGS)
    return bk.bake(inputs, out, progress=False, **kw)


def courtyard(out, frames=2, **kw):
    return bake(["scene:courtyard"], out, orbit={"frames": frames}, size=SIZE, guard=GUARD,
                **kw)


# -- the object-space tracer ---------------------------------------------------------------

def test_object_space_gives_the_tracers_ao_in_the_same_files(tmp_path):
    rows = courtyard(tmp_path / "rt", method="object-space", rays=16)
    courtyard(tmp_path / "ours")
    assert statuses(rows) == ["ok"] * 2
    names = lambda folder: sorted(p.name for p in folder.iterdir())  # noqa: E731
    assert names(tmp_path / "rt") == names(tmp_path / "ours")
    for row, frame in zip(rows, bk.discover_frames(["scene:courtyard"], orbit={"frames": 2},
                                                   size=SIZE, guard=GUARD)):
        assert row["method"] == "object-space" and row["impl"] is None
        assert row["rays"] == 16 and row["seed"] == 0 and row["radius"] == 3.0
        g = frame.load()
        mesh, _ = frame.mesh_source()
        a = object_space_reference(g, mesh_to_view(mesh, g.view_matrix),
                                   SETTINGS.falloff_fn, rays=16, seed=0, processes=1)
        expected = (1 - np.clip(a, 0, 1).astype(np.float32)).astype(np.float32)
        got = load_ao(tmp_path / "rt" / row["outputs"]["ao"])
        assert got.dtype == np.float32 and np.array_equal(got, expected)
        assert row["stats"]["rays"] == 16 * int(np.isfinite(g.depth[g.inner]).sum())


def test_object_space_resume_follows_what_the_tracer_uses(tmp_path):
    out = tmp_path / "rt"

    def again(**kw):
        return statuses(courtyard(out, method="object-space", resume=True,
                                  **{"rays": 4, **kw}))

    assert statuses(courtyard(out, method="object-space", rays=4)) == ["ok"] * 2
    assert again() == ["skipped"] * 2
    # screen-space settings do not touch the tracer ...
    assert again(settings=SETTINGS.replace(directions=16, b0=4)) == ["skipped"] * 2
    # ... its rays, seed and falloff do
    assert again(rays=9) == ["ok"] * 2
    assert again(rays=9, seed=1) == ["ok"] * 2
    assert again(rays=9, seed=1, settings=SETTINGS.replace(radius=1.0)) == ["ok"] * 2
    # and switching to a screen-space method bakes again
    assert statuses(courtyard(out, resume=True)) == ["ok"] * 2


def test_object_space_needs_a_mesh(tmp_path):
    src = write_gbuffers(tmp_path / "in", orbit_gbuffers(), 1)
    with pytest.raises(ValueError, match="needs mesh inputs.*gbuffer input"):
        bake([src], tmp_path / "out", method="object-space")
    r = run_cli(src, "--out", tmp_path / "out", "--method", "object-space", "--radius", 1)
    assert r.exit_code == 1 and "needs mesh inputs" in r.output
    r = run_cli("scene:courtyard", "--out", tmp_path / "out", "--rays", 4)
    assert r.exit_code == 2 and "--rays need --method object-space" in r.output
    with pytest.raises(ValueError, match="rays must be >= 1, got 0"):
        bake(["scene:courtyard"], tmp_path / "out", method="object-space", rays=0)
    with pytest.raises(ValueError, match="unknown method 'raytrace'"):
        bake(["scene:courtyard"], tmp_path / "out", method="raytrace")


def test_cli_object_space(tmp_path):
    r = run_cli("scene:courtyard", "--orbit-frames", 2, "--size", "32x18", "--method",
                "object-space", "--rays", 4, "--seed", 3, "--out", tmp_path / "rt",
                "--no-progress")
    assert r.exit_code == 0 and "2 done" in r.output, r.output
    row = bk.read_manifest(tmp_path / "rt" / bk.MANIFEST_NAME)[0]
    assert (row["method"], row["rays"], row["seed"]) == ("object-space", 4, 3)


# -- the radius of a Falloff object -----------------------------------------------------------

def test_a_falloff_objects_radius_is_the_one_used_recorded_and_hashed(tmp_path):
    src = write_gbuffers(tmp_path / "in", orbit_gbuffers(), 2)
    wide = Settings(directions=8, falloff=Falloff("rational", 5.0))
    narrow = Settings(directions=8, falloff=Falloff("rational", 0.2))
    frame = bk.discover_frames([src])[0]
    assert bk.settings_hash(frame, wide) != bk.settings_hash(frame, narrow)

    out = tmp_path / "out"
    rows = bake([src], out, settings=wide)
    assert [(r["radius"], r["settings"]["radius"]) for r in rows] == [(5.0, 5.0)] * 2
    rows = bake([src], out, settings=narrow, resume=True)
    assert statuses(rows) == ["ok"] * 2 and rows[0]["radius"] == 0.2
    named = bake([src], tmp_path / "named", settings=Settings(directions=8, radius=0.2))
    assert npy_bytes(out) == npy_bytes(tmp_path / "named") and named[0]["radius"] == 0.2

    # the per-frame radius scales the object's falloff (the G-buffers store radius 3)
    rows = bake([src], tmp_path / "auto", settings=wide, auto_radius=True)
    assert [(r["radius"], r["radius_source"]) for r in rows] == [(3.0, "gbuffer")] * 2
    bake([src], tmp_path / "three", settings=Settings(directions=8, radius=3.0))
    assert npy_bytes(tmp_path / "auto") == npy_bytes(tmp_path / "three")


def test_a_user_falloff_is_scaled_to_the_per_frame_radius(tmp_path):
    src = write_gbuffers(tmp_path / "in", orbit_gbuffers(), 1)

    def gauss(scale):
        return Falloff.from_function(lambda d: np.exp(-(d / scale) ** 2), scale)

    rows = bake([src], tmp_path / "auto", settings=Settings(directions=8, falloff=gauss(1.0)),
                auto_radius=True)
    assert rows[0]["radius"] == 3.0
    g = orbit_gbuffers()[0]
    expected = compute_ao(g, settings=Settings(directions=8, falloff=gauss(3.0))).visibility
    np.testing.assert_allclose(load_ao(tmp_path / "auto" / "f_000.npy"), expected, atol=1e-6)


# -- the default orbit of a scene ------------------------------------------------------------

def room_scene():
    """A closed 10 x 4 x 6 room with a pillar, seen from one end toward the other: the
    orbit of its camera about the target (radius 8) runs through the walls."""
    import trimesh
    from ssffao.scenes.spec import SceneSpec
    room = trimesh.creation.box(extents=(10, 4, 6))
    room.apply_translation((0, 2, 0))
    pillar = trimesh.creation.box(extents=(0.5, 4, 0.5))
    pillar.apply_translation((1.5, 2, 1.5))
    mesh = trimesh.util.concatenate([room, pillar])
    return SceneSpec("room", mesh, (-4.0, 1.5, 0.5), (4.0, 1.0, -0.5), 60.0, 1.0)


def open_scene():
    """A cube on a large ground plane, seen from outside: its orbit is free."""
    import trimesh
    from ssffao.scenes.spec import SceneSpec
    ground = trimesh.creation.box(extents=(200, 0.2, 200))
    cube = trimesh.creation.box(extents=(2, 2, 2))
    cube.apply_translation((0, 1.1, 0))
    mesh = trimesh.util.concatenate([ground, cube])
    return SceneSpec("open", mesh, (8.0, 4.0, 6.0), (0.0, 1.0, 0.0), 50.0, 1.0)


@pytest.fixture
def scenes(monkeypatch):
    table = {"scene:room": room_scene(), "scene:open": open_scene()}
    real = bk.frames._scene_spec
    monkeypatch.setattr(bk.frames, "_scene_spec", lambda s: table.get(s) or real(s))
    return table


def test_the_default_orbit_of_an_interior_stays_inside_and_sees_the_room(scenes):
    spec = scenes["scene:room"]
    frames = bk.discover_frames(["scene:room"], orbit={"frames": 12}, size=(32, 18))
    assert frames[0].eye == pytest.approx(spec.eye)
    lo, hi = spec.mesh.bounds
    for f in frames:
        assert np.all((lo < f.eye) & (f.eye < hi)), f.eye
        g = f.load()
        rs, cs = g.inner
        # no sky (the camera is inside), and the view is not blocked right in front of it
        assert np.all(np.isfinite(g.depth))
        centre = g.depth[g.shape[0] // 2, g.shape[1] // 2]
        assert centre >= 0.5 * np.linalg.norm(np.subtract(f.target, f.eye)) * 0.99
    # every frame looks at one point: the orbit's centre
    assert len({f.target for f in frames}) == 1
    # an orbit placed by hand is left alone
    given = bk.discover_frames(["scene:room"], orbit={"frames": 4, "radius": 8.0})
    assert [np.hypot(f.eye[0] - 4.0, f.eye[2] + 0.5) for f in given] == pytest.approx([8] * 4)


def test_a_free_default_orbit_is_the_scene_cameras_own(scenes):
    spec = scenes["scene:open"]
    frames = bk.discover_frames(["scene:open"], orbit={"frames": 6})
    expected = bk.orbit_cameras({"frames": 6}, defaults=bk.paths._scene_defaults(spec))
    assert [f.eye for f in frames] == [c["eye"] for c in expected]
    assert {f.target for f in frames} == {spec.target}


def test_the_readme_orbit_of_sponza_sees_the_atrium(tmp_path):
    from ssffao.scenes.mesh import shared_scenes_dir
    if shared_scenes_dir() is None or not (shared_scenes_dir() / "sponza-dabrovic").is_dir():
        pytest.skip("the shared scenes are not here")
    rows = bake(["shared:sponza"], tmp_path / "orbit", orbit={"frames": 6}, size=(64, 36),
                settings=Settings(radius=3.0))
    spec = bk.frames._scene_spec("shared:sponza")
    lo, hi = spec.mesh.bounds
    for row in rows:
        assert np.all((lo < row["camera"]["eye"]) & (row["camera"]["eye"] < hi))
        ao = load_ao(tmp_path / "orbit" / row["outputs"]["ao"])
        # occlusion over most of every frame (outside the building: 1.0 almost everywhere)
        assert np.mean(ao < 0.98) > 0.5 and ao.mean() < 0.9, row["frame"]


# -- bent normals ------------------------------------------------------------------------

def test_bent_normals_are_baked_beside_the_ao_and_follow_resume(tmp_path, gbuffers_small):
    src = gbuffers_small
    out = tmp_path / "out"
    rows = bake([src], out, bent_normals=True)
    assert statuses(rows) == ["ok"] * 2
    for row in rows:
        name = row["outputs"]["bent_normals"]
        assert name == f"{row['frame']}.bent.npy"
        b = np.load(out / name)
        g = bk.discover_frames([src / f"{row['frame']}.npz"])[0].load()
        want = compute_ao(g, settings=SETTINGS, bent_normals=True).bent_normals
        np.testing.assert_array_equal(b, want)
        assert row["sha256"]["bent_normals"]
    # resume with them: skipped; without them: computed again, and the stale file removed
    assert statuses(bake([src], out, bent_normals=True, resume=True)) == ["skipped"] * 2
    rows = bake([src], out, resume=True)
    assert statuses(rows) == ["ok"] * 2
    assert "bent_normals" not in rows[0]["outputs"]
    assert not list(out.glob("*.bent.*"))
    # EXR: the float AO and the bent normals both in EXR, and only those
    rows = bake([src], out, bent_normals=True, fmt="exr")
    assert sorted(p.name for p in out.glob(f"{rows[0]['frame']}.*")) == [
        f"{rows[0]['frame']}.{x}" for x in ("bent.exr", "exr", "json", "png")]


def test_object_space_bakes_the_tracers_bent_normals(tmp_path):
    rows = courtyard(tmp_path / "rt", frames=1, method="object-space", rays=16,
                     bent_normals=True)
    assert statuses(rows) == ["ok"]
    b = np.load(tmp_path / "rt" / rows[0]["outputs"]["bent_normals"])
    frame = bk.discover_frames(["scene:courtyard"], orbit={"frames": 1}, size=SIZE,
                               guard=GUARD)[0]
    g = frame.load()
    mesh, _ = frame.mesh_source()
    _, want = object_space_reference(g, mesh_to_view(mesh, g.view_matrix),
                                     SETTINGS.falloff_fn, rays=16, seed=0, processes=1,
                                     bent_normals=True)
    np.testing.assert_allclose(b, want, atol=1e-6)
    sky = ~np.isfinite(g.depth[g.inner])
    assert np.all(b[sky] == 0)
    np.testing.assert_allclose(np.linalg.norm(b[~sky], axis=-1), 1.0, atol=1e-5)


def test_the_cli_bakes_bent_normals(tmp_path, gbuffers_small):
    out = tmp_path / "cli"
    r = run_cli(gbuffers_small, "--out", out, "--directions", 8, "--radius", 3.0,
                "--bent-normals", "--no-progress")
    assert r.exit_code == 0, r.output
    assert len(list(out.glob("*.bent.npy"))) == 2


@pytest.fixture
def gbuffers_small(tmp_path):
    return write_gbuffers(tmp_path / "in", orbit_gbuffers()[:2], 2)
