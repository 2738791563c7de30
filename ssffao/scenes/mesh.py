"""Meshes from files (OBJ, PLY, glTF/GLB, STL through trimesh; SRTM ``.hgt`` terrain)
and the catalogue of real scenes in the shared scene folder.

The real scenes (Sponza, Sibenik, conference room, ...) are *not* part of the package:
several are licensed for non-commercial use only. They are found in the folder named by
the environment variable ``SSFFAO_SCENES``, or in a ``shared/scenes`` folder beside the
checkout. :func:`shared_scenes_dir` returns ``None`` when there is none, and tests that
need them skip.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..constants import GROUND_OFFSET
from .spec import SceneSpec

__all__ = ["load_mesh", "load_hgt", "hgt_mesh", "shared_scenes_dir", "shared_scene",
           "SHARED_SCENES", "ground_plane"]

MESH_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".stl", ".off")


def load_mesh(paths, *, hgt_exaggeration: float = 3.0):
    """Load one or several mesh files and concatenate them into one ``trimesh.Trimesh``.

    Formats: whatever trimesh reads (OBJ, PLY, glTF/GLB, STL, OFF) plus SRTM ``.hgt``
    height grids (:func:`hgt_mesh`). Errors name the file that failed.
    """
    import trimesh

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no mesh files given")
    parts = []
    for p in paths:
        if not p.exists():
            raise FileNotFoundError(f"mesh file not found: {p}")
        if p.suffix.lower() == ".hgt":
            parts.append(hgt_mesh(load_hgt(p), exaggeration=hgt_exaggeration))
            continue
        if p.suffix.lower() not in MESH_SUFFIXES:
            raise ValueError(f"unsupported mesh format {p.suffix!r} for {p}; use one of "
                             f"{', '.join(MESH_SUFFIXES + ('.hgt',))}")
        try:
            m = trimesh.load(str(p), force="mesh", process=False)
        except Exception as exc:
            raise ValueError(f"cannot read mesh {p}: {exc}") from None
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            raise ValueError(f"mesh {p} contains no triangles")
        if not np.all(np.isfinite(m.vertices)):
            raise ValueError(f"mesh {p} has non-finite vertex coordinates")
        parts.append(trimesh.Trimesh(m.vertices, m.faces, process=False))
    return parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)


def load_hgt(path) -> np.ndarray:
    """An SRTM ``.hgt`` tile as float heights in metres, voids filled from neighbours.

    The file is a square grid of big-endian int16 (1201 x 1201 for SRTM3, 3601 x 3601 for
    SRTM1), row 0 at the north edge; -32768 marks a void.
    """
    path = Path(path)
    raw = np.fromfile(path, dtype=">i2")
    n = int(round(np.sqrt(raw.size)))
    if n * n != raw.size or n < 2:
        raise ValueError(f"{path} is not a square SRTM grid ({raw.size} samples)")
    h = raw.reshape(n, n).astype(np.float64)
    void = raw.reshape(n, n) == -32768
    if void.all():
        raise ValueError(f"{path} has no valid heights")
    if void.any():
        from scipy import ndimage
        # nearest valid neighbour
        _, (ri, ci) = ndimage.distance_transform_edt(void, return_indices=True)
        h = h[ri, ci]
    return h


def hgt_mesh(heights, *, exaggeration: float = 3.0, dx: float = 61.4, dz: float = 92.7):
    """Y-up grid mesh of a height grid: ``x = column dx``, ``y = height * exaggeration``,
    ``z = (row - (n - 1)) dz`` (row 0 is north, ``z = -north``)."""
    import trimesh

    h = np.asarray(heights, np.float64)
    nr, nc = h.shape
    c, r = np.meshgrid(np.arange(nc), np.arange(nr))
    verts = np.stack([c * dx, h * exaggeration, (r - (nr - 1)) * dz], -1).reshape(-1, 3)
    idx = np.arange(nr * nc).reshape(nr, nc)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    cc, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, cc, b], 1), np.stack([b, cc, d], 1)])
    return trimesh.Trimesh(verts, faces, process=False)


def ground_plane(mesh, *, margin: float = 3.0, offset: float = 0.0):
    """A square ground quad under ``mesh`` (at its lowest y minus ``offset``) extending
    ``margin`` times the mesh's horizontal size."""
    import trimesh

    lo, hi = mesh.bounds
    cx, cz = (lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2
    half = margin * max(hi[0] - lo[0], hi[2] - lo[2])
    y = lo[1] - offset
    v = np.array([[cx - half, y, cz - half], [cx + half, y, cz - half],
                  [cx + half, y, cz + half], [cx - half, y, cz + half]])
    return trimesh.Trimesh(v, [[0, 2, 1], [0, 3, 2]], process=False)


def _is_scene_folder(c: Path) -> bool:
    return (c / "README.md").exists() or any(c.glob("*/SOURCE.txt"))


def shared_scenes_dir() -> Path | None:
    """The shared real-scene folder, or ``None`` if there is none.

    ``SSFFAO_SCENES`` names it; when it is set but does not name a scene folder (one with
    a ``README.md`` or ``*/SOURCE.txt``) that is an error, not a silent fall-back.
    Without it, ``shared/scenes`` beside the checkout or the working folder is used.
    """
    env = os.environ.get("SSFFAO_SCENES")
    if env:
        if not _is_scene_folder(Path(env)):
            raise FileNotFoundError(f"SSFFAO_SCENES is set to {env}, which is not a scene "
                                    "folder (it has no README.md and no */SOURCE.txt); fix "
                                    "or unset it")
        return Path(env)
    here = Path(__file__).resolve()
    candidates = [here.parents[3] / "shared" / "scenes", Path.cwd().parent / "shared" / "scenes",
                  Path.cwd() / "shared" / "scenes"]
    for c in candidates:
        if _is_scene_folder(c):
            return c
    return None


# name: (files, eye, target, vfov, R, ground, description)
SHARED_SCENES = {
    "sponza": (["sponza-dabrovic/sponza.ply"], (-12.5, 1.5, -4.8), (6, 3, -2), 60, 3.0, False,
               "Sponza atrium (Dabrovic 2002), CC BY-NC"),
    "sibenik": (["sibenik/sibenik.ply"], (-16, -13.3, 2.5), (8, -10.5, -1), 60, 3.0, False,
                "Sibenik cathedral, CC BY-NC"),
    "conference": (["conference/conference_part1.ply", "conference/conference_part2.ply"],
                   (1200, 430, 380), (-500, 80, -500), 60, 150.0, False,
                   "conference room (credit required)"),
    "cornell-box": (["cornell-box/CornellBox-Original.obj"], (0, 1, 3.9), (0, 1, 0), 40, 0.5,
                    False, "original Cornell box, public domain"),
    "bunny": (["stanford-bunny/stanford-bunny.obj"], (-0.017, 0.13, 0.32), (-0.017, 0.108, 0),
              28, 0.03, True, "Stanford bunny on a ground plane"),
    "dragon": (["stanford-dragon/dragon.obj"], (0, 7, 22), (0, 4.8, 0), 30, 2.0, True,
               "Stanford dragon on a ground plane"),
    "terrain": (["terrain-srtm-N48E009/N48E009.hgt"], (29000, 5000, -66800),
                (34380, 1500, -61160), 50, 3000.0, False,
                "SRTM3 tile N48E009 (Swabian Alb), 3x vertical exaggeration, public domain"),
}


def shared_scene(name: str, root: Path | None = None) -> SceneSpec:
    """A real scene from the shared folder with the camera and radius of its README."""
    if name not in SHARED_SCENES:
        raise ValueError(f"unknown shared scene {name!r}; choose one of "
                         f"{', '.join(SHARED_SCENES)}")
    root = root or shared_scenes_dir()
    if root is None:
        raise FileNotFoundError(f"shared:{name} needs the shared real scenes, which are not "
                                "installed (looked for shared/scenes beside the checkout "
                                "and the working folder); set SSFFAO_SCENES to their folder, "
                                "or use a procedural scene: courtyard, terrain, boxes, "
                                "canyon, colonnade")
    files, eye, target, vfov, radius, ground, desc = SHARED_SCENES[name]
    mesh = load_mesh([root / f for f in files])
    if ground:
        import trimesh
        # a hair below the lowest point, so the model rests on the plane without z-fighting
        size = float(np.ptp(mesh.bounds, axis=0).max())
        mesh = trimesh.util.concatenate([mesh, ground_plane(mesh, offset=GROUND_OFFSET * size)])
    return SceneSpec(name, mesh, tuple(map(float, eye)), tuple(map(float, target)),
                     float(vfov), radius, description=desc)
