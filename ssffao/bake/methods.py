"""What computes a frame's AO: a screen-space method of :func:`ssffao.api.compute_ao`, or
the object-space tracer for mesh frames; and the radius each frame uses.

``"object-space"`` traces cosine-weighted rays from every inner pixel against the mesh
itself (:func:`ssffao.raytrace.object_space_reference`, Embree): what a path tracer's AO
pass (Cycles, for example) gives, with no screen-space approximation -- no halos behind
objects, occluders outside the view counted -- at the cost of Monte Carlo noise that
shrinks as ``1 / sqrt(rays)``. Its result depends only on the mesh, the camera, the
falloff, ``rays`` and ``seed``: each receiver draws its directions from its own seeded
stream, so the number of tracing processes does not change a bit of it.
"""

from __future__ import annotations

import multiprocessing
import os
import time

import numpy as np

from .. import validation as V
from ..api import IMPLS, compute_ao, default_radius
from ..falloff import Falloff
from ..settings import METHODS, Settings

__all__ = ["OBJECT_SPACE", "BAKE_METHODS", "DEFAULT_RAYS"]

OBJECT_SPACE = "object-space"
#: Every method ``bake`` offers: the screen-space ones of :data:`ssffao.settings.METHODS`
#: and the object-space tracer (mesh inputs only).
BAKE_METHODS = METHODS + (OBJECT_SPACE,)
DEFAULT_RAYS = 256


def _check_method(method, impl, rays, seed):
    if method not in BAKE_METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(BAKE_METHODS)}")
    if impl not in IMPLS:
        raise ValueError(f"unknown impl {impl!r}; choose one of {', '.join(IMPLS)}")
    V.integer(rays, "rays", lo=1)
    V.integer(seed, "seed", lo=0)


def _with_radius(settings: Settings, radius: float) -> Settings:
    """``settings`` whose falloff has radius ``radius`` and whose ``radius`` field says so.

    A :class:`~ssffao.falloff.Falloff` object carries its own radius, which the kernels
    use whatever ``settings.radius`` says; it is scaled (:meth:`Falloff.scaled`, the
    same shape at another scale) so that both agree on ``radius``.
    """
    f = settings.falloff
    if isinstance(f, Falloff):
        if f.radius != radius:
            f = f.scaled(radius / f.radius)
        return settings.replace(falloff=f, radius=radius)
    return settings.replace(radius=radius)


def _used(settings: Settings) -> Settings:
    """``settings`` with its ``radius`` field set to the radius its falloff really uses."""
    return _with_radius(settings, settings.falloff_fn.radius)


def _falloff_key(settings: Settings) -> dict:
    """The falloff as it acts: its kind, radius and support, and a user function's table."""
    f = settings.falloff_fn
    key = {"name": f.name, "code": f.code, "radius": f.radius, "support": repr(f.support)}
    if f.table.size > 1:
        key["table"] = f.table_digest()
    return key


def _frame_radius(gbuffer):
    """The radius ``ssffao ao`` would pick without ``--radius``
    (:func:`ssffao.api.default_radius`) and where it came from (for the manifest)."""
    return default_radius(gbuffer), "gbuffer" if gbuffer.radius is not None else "median"


def _numba_threads(threads):
    """``threads`` capped at what this process's Numba allows (None: Numba's setting)."""
    if threads is None:
        return None
    import numba
    return max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))


def _processes(threads):
    """Tracing processes: ``threads``, else the CPU count; 1 inside a daemonic process (a
    Dask worker), which may not start processes of its own."""
    if multiprocessing.current_process().daemon:
        return 1
    return threads or os.cpu_count() or 1


def _compute(frame, gbuffer, method, settings, impl, *, threads, rays, seed,
             bent_normals=False):
    """``(visibility, seconds, stats, impl_used, bent)`` of one frame (``bent``: the bent
    normals, or None)."""
    if method != OBJECT_SPACE:
        res = compute_ao(gbuffer, method=method, settings=settings, impl=impl,
                         threads=_numba_threads(threads), bent_normals=bent_normals)
        return res.visibility, res.seconds, res.stats, res.impl, res.bent_normals
    from ..raytrace import object_space_reference
    from ..scenes.render import mesh_to_view
    t0 = time.perf_counter()
    mesh, _ = frame.mesh_source()
    traced = object_space_reference(gbuffer, mesh_to_view(mesh, gbuffer.view_matrix),
                                    settings.falloff_fn, rays=rays, seed=seed,
                                    processes=_processes(threads), return_stats=True,
                                    bent_normals=bent_normals)
    a, trace = traced[0], traced[-1]
    bent = traced[1].astype(np.float32) if bent_normals else None
    # the rounding of compute_ao's visibility
    a = np.clip(a, 0, 1).astype(np.float32)
    seconds = time.perf_counter() - t0
    return ((1 - a).astype(np.float32), seconds,
            {"rays": trace.rays, "processes": trace.processes}, None, bent)
