"""Evaluation plumbing shared by the accuracy table and the benchmark: standard scenes as
G-buffers, and ray-traced references cached on disk.

References are keyed by a hash of everything that determines them (depth, normals,
camera, guard band, falloff, radius, rays, seed, receiver subset), so a cache entry is
never stale. The cache folder is ``$SSFFAO_CACHE``, else ``~/.cache/ssffao/data``
(``$XDG_CACHE_HOME/ssffao/data``, beside the kernels' ``numba`` folder, so that clearing
one leaves the other); it is never inside the shared scene folder. Compiled kernels
are cached apart from it (``SSFFAO_KERNEL_CACHE``, :mod:`ssffao._jitcache`). Entries are
written atomically, so two processes filling the cache never see half a file.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

from .falloff import Falloff
from .gbuffer import GBuffer, load_gbuffer, save_gbuffer
from .io.atomic import atomic_write_bytes

__all__ = ["cache_dir", "scene_names", "scene_gbuffer", "gbuffer_key", "cached_reference",
           "reference_noise"]

PROCEDURAL_SCENES = ("courtyard", "terrain", "boxes", "canyon", "colonnade")
SHARED_SCENES = ("sponza", "sibenik", "conference", "cornell-box", "bunny", "dragon",
                 "srtm-terrain")


def cache_dir(path=None) -> Path:
    """The data cache folder (``path``, else ``$SSFFAO_CACHE``, else
    ``~/.cache/ssffao/data``), created if needed."""
    from ._jitcache import cache_root
    p = Path(path or os.environ.get("SSFFAO_CACHE") or cache_root() / "data")
    p.mkdir(parents=True, exist_ok=True)
    return p


def scene_names(include_shared: bool = True) -> list:
    """Procedural scenes, then the shared real scenes that are present."""
    names = list(PROCEDURAL_SCENES)
    if include_shared:
        from .scenes.mesh import shared_scenes_dir
        if shared_scenes_dir() is not None:
            names += list(SHARED_SCENES)
    return names


def _spec(name: str):
    from .scenes.mesh import shared_scene
    from .scenes.procedural import procedural_scene
    if name in PROCEDURAL_SCENES:
        return procedural_scene(name)
    return shared_scene("terrain" if name == "srtm-terrain" else name)


def scene_gbuffer(name: str, size=(320, 180), guard: float = 0.1, *, cache=None) -> GBuffer:
    """The G-buffer of a standard scene from its own camera (cached on disk)."""
    from .scenes.render import render_scene
    path = cache_dir(cache) / f"gbuffer-{name}-{size[0]}x{size[1]}-g{guard:g}.npz"
    if path.exists():
        return load_gbuffer(path)
    g = render_scene(_spec(name), size=size, guard=guard)
    save_gbuffer(path, g)
    return g


def gbuffer_key(gbuffer: GBuffer) -> str:
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(gbuffer.depth, np.float64).tobytes())
    h.update(np.ascontiguousarray(gbuffer.view_normals(), np.float64).tobytes())
    h.update(json.dumps([gbuffer.camera.to_dict(), gbuffer.gx, gbuffer.gy],
                        sort_keys=True).encode())
    return h.hexdigest()[:20]


def _falloff_key(f: Falloff) -> str:
    return f"{f.name}-{f.radius:.9g}-" + f.table_digest()[:8]


def cached_reference(gbuffer: GBuffer, falloff: Falloff, *, rays: int = 1024, seed: int = 0,
                     pixels=None, cache=None, processes=None, progress=False) -> np.ndarray:
    """Screen-space ray-traced obscurance (:func:`ssffao.raytrace.screen_space_reference`),
    computed once and cached."""
    from .raytrace import screen_space_reference
    if not isinstance(falloff, Falloff):
        raise TypeError("falloff must be a Falloff")
    sub = "all"
    if pixels is not None:
        rows, cols = (np.asarray(a, np.int64) for a in pixels)
        sub = hashlib.sha1(rows.tobytes() + cols.tobytes()).hexdigest()[:10]
    key = f"ref-{gbuffer_key(gbuffer)}-{_falloff_key(falloff)}-r{rays}-s{seed}-{sub}.npy"
    path = cache_dir(cache) / key
    if path.exists():
        return np.load(path, allow_pickle=False)
    a = screen_space_reference(gbuffer, falloff, rays=rays, seed=seed, pixels=pixels,
                               processes=processes, progress=progress)
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    atomic_write_bytes(path, buf.getvalue())
    return a


def reference_noise(a0, a1, mask=None) -> float:
    """Monte Carlo noise of a reference: ``e_A`` between two seeds, divided by sqrt(2)
    (the expected error of one of them against the exact value)."""
    a0, a1 = np.asarray(a0), np.asarray(a1)
    if mask is not None:
        a0, a1 = a0[mask], a1[mask]
    return float(np.mean(np.abs(a0 - a1)) / np.sqrt(2))
