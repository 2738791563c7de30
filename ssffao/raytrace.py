"""Ray-traced references.

Both estimate, for each receiver ``p`` with normal ``n``,

    A(p, n) = (1/pi) integral_hemisphere F(D(p, w)) (n . w) dw = E[F(D)]

with cosine-weighted directions ``w`` (so the estimate is the mean of ``F`` over the
rays). Directions are stratified per receiver (a jittered ``m x m`` grid when the ray
count is a square, otherwise a 2-D Latin hypercube) and mapped to the disk with the
concentric map, then lifted to the hemisphere (Malley's method). Each receiver draws
from its own seeded stream, so results do not depend on chunking or process count.

* :func:`screen_space_reference` traces the screen-space geometry of the depth buffer
  (the sheet and its skirts, :func:`ssffao.geometry.sheet_mesh`) -- the paper's reference.
* :func:`object_space_reference` traces the original mesh.

Ray origins sit a tiny distance (``1e-4`` relative) toward the camera along each
receiver's own view ray: the segment to the camera is free by construction, whereas an
offset along the normal can end up behind the sheet at creases. Against the
sheet, a bridging triangle at a depth discontinuity can be nearly edge-on and pass within
``1e-5`` of such an origin, closer than single-precision Embree resolves; so each ray is
also tested at a short distance ``delta`` (a twentieth of a pixel's footprint, at least
three origin offsets): a ray already behind the sheet there entered the solid and counts
as a hit at ``delta / 2``, and a hit closer than ``delta`` that this test does not confirm
(the origin lies in the plane of a skirt through its own view ray) is traced again from
``delta`` on.

Embree (through embreex) traces serially and holds the interpreter lock, so the work is
spread over worker processes (``processes``, default: the CPU count) in chunks of about
``rays_per_call`` rays.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import multiprocessing as mp

import numpy as np

from .constants import INSIDE_PROBE, ORIGIN_OFFSET
from .falloff import Falloff
from .gbuffer import GBuffer
from .geometry import sheet_mesh

__all__ = ["screen_space_reference", "object_space_reference", "cosine_directions",
           "trace_ao", "TraceStats", "ORIGIN_OFFSET"]

_MISS = 1e36


@dataclass
class TraceStats:
    """What :func:`trace_ao` traced and how long it took.

    ``seconds`` is its whole wall time (the scene's build included); with one process,
    ``setup_seconds`` is the build of the Embree scene and its BVH alone and
    ``trace_seconds`` the rays alone (with the falloff applied to their hits), so a
    tracer's rate can be measured without its per-frame cost (NaN with several
    processes, whose builds overlap their tracing).
    """

    rays: int = 0
    seconds: float = 0.0
    processes: int = 1
    setup_seconds: float = math.nan
    trace_seconds: float = math.nan

    @property
    def rays_per_second(self):
        return self.rays / self.seconds if self.seconds > 0 else float("nan")


def _strata(n_rays: int, rng, count: int):
    """``(count, n_rays, 2)`` stratified points in the unit square."""
    m = int(round(math.sqrt(n_rays)))
    if m * m == n_rays:
        i = np.arange(n_rays)
        base = np.stack([i % m, i // m], axis=-1).astype(np.float64)
        return (base[None] + rng.random((count, n_rays, 2))) / m
    # Latin hypercube: one point per row and per column stratum
    perm = np.argsort(rng.random((count, n_rays, 2)), axis=1)
    return (perm + rng.random((count, n_rays, 2))) / n_rays


def _concentric(xy):
    """Shirley-Chiu concentric map of the unit square onto the unit disk."""
    a = 2 * xy[..., 0] - 1
    b = 2 * xy[..., 1] - 1
    r = np.where(np.abs(a) > np.abs(b), a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(np.abs(a) > np.abs(b), (np.pi / 4) * (b / a),
                       np.pi / 2 - (np.pi / 4) * (a / b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return r * np.cos(phi), r * np.sin(phi)


def _basis(n):
    """Orthonormal tangents of unit normals ``n`` (Duff et al. 2017)."""
    sign = np.where(n[..., 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    t1 = np.stack([1 + sign * n[..., 0] ** 2 * a, sign * b, -sign * n[..., 0]], axis=-1)
    t2 = np.stack([b, sign + n[..., 1] ** 2 * a, -n[..., 1]], axis=-1)
    return t1, t2


def cosine_directions(normals, n_rays: int, rng) -> np.ndarray:
    """Stratified cosine-weighted unit directions around ``normals`` ``(m, 3)``:
    an array ``(m, n_rays, 3)`` (the definition, in NumPy; the tracer runs
    :func:`_directions`)."""
    normals = np.asarray(normals, np.float64)
    return _hemisphere(_strata(n_rays, rng, len(normals)), normals)


def _hemisphere(xy, normals) -> np.ndarray:
    """The directions ``(m, n, 3)`` of the points ``xy (m, n, 2)`` of the unit square: the
    concentric map onto the disk, lifted onto the hemisphere around ``normals (m, 3)``
    (what :func:`ssffao.fast.rays.cosine_directions_from` computes in Numba)."""
    x, y = _concentric(xy)
    z = np.sqrt(np.maximum(0.0, 1 - x * x - y * y))
    t1, t2 = _basis(normals)
    return (x[..., None] * t1[:, None] + y[..., None] * t2[:, None]
            + z[..., None] * normals[:, None])


def _directions(normals, n_rays: int, rng) -> np.ndarray:
    """:func:`cosine_directions` as ``(m n_rays, 3)``, from the same random numbers by the
    Numba kernel :func:`ssffao.fast.rays.cosine_directions_from` (the same directions,
    bit for bit, in a fraction of the time: docs/references.md)."""
    from .fast.rays import cosine_directions_from
    normals = np.ascontiguousarray(normals, np.float64)
    xy = np.ascontiguousarray(_strata(n_rays, rng, len(normals)), np.float64)
    out = np.empty((len(normals) * n_rays, 3))
    cosine_directions_from(xy, normals, out)
    return out


# -- the tracing worker ------------------------------------------------------------

_SCENE = None
_SHEET = None


def _init_worker(vertices, faces, sheet=None):
    global _SCENE, _SHEET
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh
    _SCENE = rtcs.EmbreeScene()
    TriangleMesh(_SCENE, np.ascontiguousarray(vertices, np.float32),
                 np.ascontiguousarray(faces, np.int32))
    # one ray commits the scene: the BVH is built here, not inside the first chunk
    _SCENE.run(np.zeros((1, 3), np.float32), np.array([[0.0, 0.0, -1.0]], np.float32),
               query="DISTANCE")
    _SHEET = None if sheet is None else _SheetProbe(*sheet)
    _directions(np.zeros((0, 3)), 1, np.random.default_rng(0))    # compile or load it here


class _SheetProbe:
    """The inside test of one worker: :func:`_inside_sheet` by the Numba kernel
    :func:`ssffao.fast.sheet.behind_sheet` (the same answers, bit for bit, at a fraction
    of the NumPy version's cost per ray: docs/references.md)."""

    def __init__(self, depth, camera):
        from .fast.constants import camera_constants
        from .fast.sheet import behind_sheet, kernel_sheet, sheet_constants
        self.kernel = behind_sheet
        self.cam = camera_constants(camera)
        self.q = kernel_sheet(depth, camera.is_perspective)    # kept alive for sh
        self.sh = sheet_constants(self.q, camera.is_perspective)
        self(np.zeros((0, 3)))      # compile or load the kernel here, in the worker's setup

    def __call__(self, points):
        out = np.empty(len(points), bool)
        self.kernel(self.sh, self.cam, np.ascontiguousarray(points, np.float64), out)
        return out


def _inside_sheet(points, depth, camera):
    """True where view-space ``points`` lie behind the sheet (inside the solid): their
    linear depth beyond the sheet's at their projection (the definition, in NumPy; the
    workers run :class:`_SheetProbe`)."""
    from .geometry import sample_sheet
    u, v, d = camera.project(points)
    return d > sample_sheet(depth, camera, u, v)


def _trace_chunk(args):
    """Hit distances (float32, ``inf`` for misses) of one chunk's rays, ``(m, rays)``.
    The falloff is applied by the caller, so any Python falloff works with processes.

    Against the sheet, a ray whose point at ``t = delta`` already lies behind the sheet
    entered the solid within ``delta``: its distance is set to ``delta / 2``. Embree's
    single-precision test loses such hits where a bridging triangle is nearly edge-on
    and passes within ~1e-5 of the origin (the receiver's own view ray almost lies in
    it)."""
    origins, normals, deltas, n_rays, seed, chunk_id = args
    rng = np.random.default_rng([seed, chunk_id])
    dirs = _directions(normals, n_rays, rng)
    orig = np.repeat(origins, n_rays, axis=0)
    dist = _SCENE.run(orig.astype(np.float32), dirs.astype(np.float32), query="DISTANCE")
    dist = np.where(dist >= _MISS, np.float32(np.inf), dist)
    if _SHEET is not None:
        delta = np.repeat(deltas, n_rays)
        probe = orig + delta[:, None] * dirs
        inside = _SHEET(probe)
        # a hit closer than delta that the inside test does not confirm is a precision
        # artefact (the origin lies in the plane of a skirt or bridging triangle through
        # its own view ray): trace again from the probe point
        again = ~inside & (dist < delta)
        if again.any():
            d2 = _SCENE.run(probe[again].astype(np.float32), dirs[again].astype(np.float32),
                            query="DISTANCE")
            d2 = np.where(d2 >= _MISS, np.inf, d2 + delta[again])
            dist[again] = d2.astype(np.float32)
        dist = np.where(inside & (dist > delta), (delta / 2).astype(np.float32), dist)
    return chunk_id, dist.reshape(len(origins), n_rays)


def trace_ao(vertices, faces, origins, normals, falloff: Falloff, *, rays: int = 256,
             seed: int = 0, processes: int | None = None, rays_per_call: int = 1 << 21,
             progress: bool = False, desc: str = "tracing", sheet=None, deltas=None,
             bent: bool = False):
    """Obscurance ``A`` at ``origins`` ``(m, 3)`` with unit ``normals`` ``(m, 3)`` against a
    triangle mesh, by ``rays`` cosine-weighted rays each. Returns ``(A (m,), TraceStats)``;
    with ``bent``, ``(A, B (m, 3), TraceStats)`` with ``B`` the bent normal, the mean of
    the rays' directions weighted by their visibility ``1 - F(D)`` (cosine-weighted by the
    sampling), normalised (the normal where no ray sees anything).

    ``sheet = (depth, camera)`` and ``deltas (m,)`` enable the inside test of the
    screen-space reference (see :func:`_trace_chunk`).
    """
    origins = np.asarray(origins, np.float64)
    normals = np.asarray(normals, np.float64)
    if origins.ndim != 2 or origins.shape[1] != 3 or normals.shape != origins.shape:
        raise ValueError(f"origins and normals must both be (m, 3), got {origins.shape} and "
                         f"{normals.shape}")
    if isinstance(rays, bool) or int(rays) != rays or rays < 1:
        raise ValueError(f"rays per receiver must be a positive integer, got {rays!r}")
    rays = int(rays)
    if not (np.all(np.isfinite(origins)) and np.all(np.isfinite(normals))):
        raise ValueError("origins and normals must be finite")
    m = len(origins)
    out = np.zeros(m)
    moment = np.zeros((m, 3))
    stats = TraceStats(rays=m * rays)
    if m == 0:
        stats.setup_seconds = stats.trace_seconds = 0.0     # nothing built, nothing traced
        return (out, moment, stats) if bent else (out, stats)
    per_chunk = max(1, rays_per_call // rays)
    if deltas is None:
        deltas = np.zeros(m)
    chunks = [(origins[i:i + per_chunk], normals[i:i + per_chunk], deltas[i:i + per_chunk],
               rays, seed, ci)
              for ci, i in enumerate(range(0, m, per_chunk))]
    if processes is None:
        processes = os.cpu_count() or 1
    processes = max(1, min(int(processes), len(chunks)))
    stats.processes = processes
    bar = _progress(len(chunks), desc) if progress else None
    t0 = time.perf_counter()
    starts = [ci * per_chunk for ci in range(len(chunks))]

    def take(ci, dist):
        f = falloff(dist)
        sl = slice(starts[ci], starts[ci] + len(dist))
        out[sl] = f.mean(axis=1)
        if bent:
            # the chunk's directions again, from the chunk's own stream (_trace_chunk)
            dirs = _directions(chunks[ci][1], rays, np.random.default_rng([seed, ci]))
            moment[sl] = np.mean((1.0 - f)[..., None] * dirs.reshape(len(f), rays, 3), axis=1)
        if bar:
            bar.update(1)

    if processes == 1:
        _init_worker(vertices, faces, sheet)
        t1 = time.perf_counter()
        stats.setup_seconds = t1 - t0
        for ci, dist in map(_trace_chunk, chunks):
            take(ci, dist)
        stats.trace_seconds = time.perf_counter() - t1
    else:
        ctx = mp.get_context("spawn")
        with ProcessPoolExecutor(processes, mp_context=ctx, initializer=_init_worker,
                                 initargs=(np.asarray(vertices, np.float32),
                                           np.asarray(faces, np.int32), sheet)) as ex:
            for ci, dist in ex.map(_trace_chunk, chunks):
                take(ci, dist)
    stats.seconds = time.perf_counter() - t0
    if bar:
        bar.close()
    if not bent:
        return out, stats
    norm = np.linalg.norm(moment, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = np.where(norm > 0, moment / norm, normals)
    return out, b, stats


def _progress(total, desc):
    from tqdm.auto import tqdm
    return tqdm(total=total, desc=desc, unit="chunk", leave=False)


def _select(gbuffer: GBuffer, pixels):
    """Receiver pixel indices: all inner non-sky pixels, or the given ``(rows, cols)``
    of the inner image."""
    rs, cs = gbuffer.inner
    if pixels is None:
        mask = np.zeros(gbuffer.shape, bool)
        mask[rs, cs] = True
        mask &= np.isfinite(gbuffer.depth)
        return np.nonzero(mask)
    rows, cols = (np.asarray(a, np.int64) for a in pixels)
    ih, iw = gbuffer.inner_shape
    if rows.shape != cols.shape or np.any((rows < 0) | (rows >= ih) | (cols < 0) | (cols >= iw)):
        raise ValueError("receiver pixels must be (rows, cols) of equal length inside the "
                         f"inner image {ih} x {iw}")
    rows, cols = rows + gbuffer.gy, cols + gbuffer.gx
    if not np.all(np.isfinite(gbuffer.depth[rows, cols])):
        raise ValueError("receiver pixels must not be sky")
    return rows, cols


def _origins(gbuffer: GBuffer, rows, cols):
    p = gbuffer.positions()[rows, cols]
    if gbuffer.camera.is_perspective:
        return p * (1 - ORIGIN_OFFSET)
    c = gbuffer.camera
    shift = ORIGIN_OFFSET * (np.abs(p[:, 2]) + max(c.sx, c.sy))
    return p + np.stack([0 * shift, 0 * shift, shift], axis=-1)


def _probe_distance(gbuffer: GBuffer, rows, cols):
    """Distance of the inside test along each ray: a twentieth of a pixel's footprint,
    and at least three times the origin offset."""
    c = gbuffer.camera
    d = gbuffer.depth[rows, cols].astype(np.float64)
    if c.is_perspective:
        footprint = d / max(c.fx, c.fy)
        offset = ORIGIN_OFFSET * np.linalg.norm(gbuffer.positions()[rows, cols], axis=-1)
    else:
        footprint = np.full(len(rows), min(c.sx, c.sy))
        offset = ORIGIN_OFFSET * (d + max(c.sx, c.sy))
    return np.maximum(INSIDE_PROBE * footprint, 3 * offset)


def _finish(gbuffer, rows, cols, a, pixels):
    if pixels is not None:
        return a
    out = np.zeros(gbuffer.inner_shape + a.shape[1:])
    out[rows - gbuffer.gy, cols - gbuffer.gx] = a
    return out


def _results(gbuffer, rows, cols, traced, pixels, bent_normals, return_stats):
    a, stats = traced[0], traced[-1]
    out = [_finish(gbuffer, rows, cols, a, pixels)]
    if bent_normals:
        out.append(_finish(gbuffer, rows, cols, traced[1], pixels))
    if return_stats:
        out.append(stats)
    return out[0] if len(out) == 1 else tuple(out)


def screen_space_reference(gbuffer: GBuffer, falloff: Falloff, *, rays: int = 256,
                           seed: int = 0, pixels=None, processes: int | None = None,
                           progress: bool = False, return_stats: bool = False,
                           bent_normals: bool = False):
    """Obscurance ``A`` by ray tracing the depth buffer's own geometry.

    Parameters
    ----------
    gbuffer : GBuffer
    falloff : Falloff
    rays : int
        Rays per receiver.
    seed : int
    pixels : (rows, cols), optional
        Inner-image pixels to evaluate (default: every inner non-sky pixel).
    processes : int, optional
        Worker processes (default: CPU count).

    Returns
    -------
    ndarray
        ``(H', W')`` obscurance of the inner image (sky: 0), or ``(m,)`` at ``pixels``;
        with ``bent_normals``, also the bent normals (``(H', W', 3)`` or ``(m, 3)``, view
        space, sky: 0; :func:`trace_ao`); with ``return_stats``, last a
        :class:`TraceStats`.
    """
    rows, cols = _select(gbuffer, pixels)
    verts, faces, _ = sheet_mesh(gbuffer.depth, gbuffer.camera)
    normals = gbuffer.view_normals()[rows, cols]
    traced = trace_ao(verts, faces, _origins(gbuffer, rows, cols), normals, falloff,
                      rays=rays, seed=seed, processes=processes, progress=progress,
                      desc="screen-space reference", sheet=(gbuffer.depth, gbuffer.camera),
                      deltas=_probe_distance(gbuffer, rows, cols), bent=bent_normals)
    return _results(gbuffer, rows, cols, traced, pixels, bent_normals, return_stats)


def object_space_reference(gbuffer: GBuffer, mesh_view, falloff: Falloff, *, rays: int = 256,
                           seed: int = 0, pixels=None, processes: int | None = None,
                           progress: bool = False, return_stats: bool = False,
                           bent_normals: bool = False):
    """Obscurance ``A`` by ray tracing the original mesh.

    ``mesh_view`` is ``(vertices (V, 3), faces (F, 3))`` in the G-buffer's view space
    (:func:`ssffao.scenes.render.mesh_to_view` gives it). Receivers and normals come from
    the G-buffer (rendered from that mesh). Same parameters and return as
    :func:`screen_space_reference`.
    """
    verts, faces = mesh_view
    verts = np.asarray(verts, np.float64)
    faces = np.asarray(faces, np.int64)
    if verts.ndim != 2 or verts.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError("mesh_view must be (vertices (V, 3), faces (F, 3))")
    rows, cols = _select(gbuffer, pixels)
    normals = gbuffer.view_normals()[rows, cols]
    traced = trace_ao(verts, faces, _origins(gbuffer, rows, cols), normals, falloff,
                      rays=rays, seed=seed, processes=processes, progress=progress,
                      desc="object-space reference", bent=bent_normals)
    return _results(gbuffer, rows, cols, traced, pixels, bent_normals, return_stats)
