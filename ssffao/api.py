"""The public entry points: AO of a G-buffer or of a depth array by any method, in either
implementation; a mesh rendered to a G-buffer.

The radius rule
---------------
``Settings.radius`` defaults to ``None``: automatic, one rule for the API, ``ssffao ao``
and ``ssffao bake`` (:func:`default_radius`): the radius stored with the G-buffer
(``ssffao render`` stores the scene's suggested one), else a quarter of the median finite
depth of the buffer, else 1 (an all-sky buffer). The radius used is in
``AOResult.settings.radius``.

The guard band
--------------
AO near the border of an image misses the occluders outside it, so the result is too
bright there. :func:`compute_ao` warns (:class:`GuardBandWarning`) when the guard band is
below :data:`GUARD_FRACTION` of the inner size on either axis, and says what the error
budget needs; ``docs/guard_band.md`` has the measurements behind both
(``benchmarks/guard_band.py``).
"""

from __future__ import annotations

import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import validation as V
from .gbuffer import GBuffer
from .settings import METHODS, Settings

__all__ = ["AOResult", "ambient_occlusion", "compute_ao", "default_radius", "render",
           "GuardBandWarning", "GUARD_FRACTION", "BUDGET_GUARD_FRACTIONS", "IMPLS"]

IMPLS = ("fast", "reference")

# Guard band per side, as a fraction of the inner size: the least a buffer should have
# (the paper's; ssffao render's default): it removes most of the border's error.
GUARD_FRACTION = 0.1
# What keeping the border's extra e_A within the budget of docs/guard_band.md (0.1
# percentage points) needed on the measured scenes: the first for a radius small against
# the scene depth, the second for a large one.
BUDGET_GUARD_FRACTIONS = (0.2, 0.3)


class GuardBandWarning(UserWarning):
    """The depth buffer's guard band is too small for the error budget."""


@dataclass
class AOResult:
    """AO of the inner image.

    Attributes
    ----------
    visibility : ndarray (H', W') float32
        ``1 - A`` in [0, 1], 1 = unoccluded (sky pixels: 1).
    obscurance : ndarray (H', W') float32
        ``A``.
    far : ndarray (H', W') float32
        The far field's part of ``A`` (all of it with ``far_only``).
    sky : ndarray (H', W') bool
    method, impl : str
    settings : Settings
    seconds : float
        Wall time of the computation.
    stats : dict
        What the fast path skipped and sampled (empty for the reference).
    bent_normals : ndarray (H', W', 3) float32 or None
        With ``bent_normals=True``: the bent normals, unit view-space vectors (the
        cosine-weighted mean unoccluded direction; sky pixels: 0); else None.
    """

    visibility: np.ndarray
    obscurance: np.ndarray
    far: np.ndarray
    sky: np.ndarray
    method: str
    impl: str
    settings: Settings
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)
    bent_normals: np.ndarray | None = None


def default_radius(gbuffer: GBuffer) -> float:
    """The automatic AO radius of a G-buffer (the module docstring's rule)."""
    if not isinstance(gbuffer, GBuffer):
        raise TypeError(f"default_radius takes a GBuffer, got {type(gbuffer).__name__} (for a "
                        "depth array: ssffao.io.gbuffer_from_depth(depth, camera), or "
                        "ambient_occlusion(depth, camera=...), which picks it itself)")
    if gbuffer.radius is not None:
        return float(gbuffer.radius)
    d = gbuffer.depth[np.isfinite(gbuffer.depth)]
    if d.size == 0:
        return 1.0
    return float(0.25 * np.median(d))


def _apply_guard(gbuffer: GBuffer, settings: Settings) -> GBuffer:
    if settings.guard is None or settings.guard == (gbuffer.gx, gbuffer.gy):
        return gbuffer
    gx, gy = settings.guard
    return GBuffer(gbuffer.depth, gbuffer.camera, gx, gy, gbuffer.normals,
                   gbuffer.view_matrix, gbuffer.radius)


def _guard_band_note(gbuffer: GBuffer) -> str | None:
    """Why ``gbuffer``'s guard band is too small for the error budget, or None."""
    h, w = gbuffer.inner_shape
    need = (round(GUARD_FRACTION * w), round(GUARD_FRACTION * h))
    if gbuffer.gx >= need[0] and gbuffer.gy >= need[1]:
        return None
    have = ("no guard band" if gbuffer.gx == gbuffer.gy == 0 else
            f"a guard band of only gx={gbuffer.gx}, gy={gbuffer.gy} pixels")
    lo, hi = (f"{100 * f:g}%" for f in BUDGET_GUARD_FRACTIONS)
    return (f"the depth buffer has {have}: AO near the image border misses the occluders "
            "outside it and comes out too bright there. Give it at least "
            f"{100 * GUARD_FRACTION:g}% of the inner size per side (gx={need[0]}, "
            f"gy={need[1]} for {w}x{h}); keeping the border's extra error within the budget "
            f"needed {lo} to {hi} on the measured scenes, the more the larger the AO radius "
            "is against the depth (docs/guard_band.md). Render a larger image with the same "
            "focal length and give its guard band (camera JSON \"guard\")")


def _with_threads(threads, fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` with ``threads`` Numba threads (``None``: unchanged)."""
    if threads is None:
        return fn(*args, **kwargs)
    import numba
    threads = V.integer(threads, "threads", lo=1, hi=numba.config.NUMBA_NUM_THREADS)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return fn(*args, **kwargs)
    finally:
        numba.set_num_threads(before)


def as_gbuffer(image, *, camera=None, normals=None, normals_space: str = "view") -> GBuffer:
    """``image`` as a :class:`GBuffer`: a G-buffer as it is, or a depth array with its
    ``camera`` (see :func:`compute_ao`)."""
    if isinstance(image, GBuffer):
        if camera is not None or normals is not None:
            raise TypeError("camera= and normals= go with a depth array; a GBuffer carries "
                            "its own")
        return image
    if isinstance(image, (str, os.PathLike)):
        raise TypeError(f"got a file name ({os.fspath(image)!r}): load it first "
                        "(ssffao.load_gbuffer, or ssffao.io.gbuffer_from_depth_image for a "
                        "depth image)")
    if camera is None:
        raise TypeError(f"a depth array needs camera= (a Camera, a camera JSON object or "
                        f"the path of a camera JSON file); got {type(image).__name__} without "
                        "one")
    from .io.depth import gbuffer_from_depth
    return gbuffer_from_depth(image, camera, normals=normals, normals_space=normals_space)


def compute_ao(image, *, camera=None, normals=None, method: str = "ssffao",
               settings: Settings | None = None, impl: str = "fast", progress=None,
               threads: int | None = None, bent_normals: bool = False,
               **overrides) -> AOResult:
    """AO of a G-buffer or of a depth array, with all outputs (see :class:`AOResult`).

    Parameters
    ----------
    image : GBuffer or ndarray of shape (H, W)
        A G-buffer, or linear depth (``inf`` or ``>= 1e10`` for sky) with its ``camera``.
    camera : Camera or dict or str, optional
        For a depth array: a :class:`~ssffao.camera.Camera` of the whole array, a camera
        JSON object, or the path of a camera JSON file (:mod:`ssffao.io.camera_json`:
        intrinsics, field of view, lens + sensor, K, projection matrix; its guard band
        and depth encoding apply).
    normals : ndarray of shape (H, W, 3), optional
        For a depth array: view-space normals (default: rebuilt from depth).
    method : {"ssffao", "mipmap", "sparse", "dense"}
    settings : Settings, optional
        Defaults to ``Settings()``; keyword ``overrides`` replace single fields
        (``compute_ao(g, directions=32, radius=3.0)``, ``guard=(16, 9)``). A radius of
        None is chosen per buffer (:func:`default_radius`).
    impl : {"fast", "reference"}
        The Numba path or the NumPy reference.
    progress : callable, optional
        ``progress(done, total)`` after each sweep orientation (fast path only).
    threads : int, optional
        Numba threads for this call (default: Numba's setting, all cores unless
        ``NUMBA_NUM_THREADS`` says otherwise); restored afterwards.
    bent_normals : bool
        Also compute the bent normals (:attr:`AOResult.bent_normals`; docs/ALGORITHM.md,
        "Bent normals").

    Warns
    -----
    GuardBandWarning
        The guard band is too small for the error budget.
    """
    return _compute(image, camera=camera, normals=normals, method=method, settings=settings,
                    impl=impl, progress=progress, threads=threads, overrides=overrides,
                    bent_normals=bent_normals)


def _compute(image, *, camera, normals, method, settings, impl, progress, threads, overrides,
             bent_normals=False):
    # warnings point at the caller of compute_ao / ambient_occlusion
    stacklevel = 3
    gbuffer = as_gbuffer(image, camera=camera, normals=normals)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if impl not in IMPLS:
        raise ValueError(f"unknown impl {impl!r}; choose one of {', '.join(IMPLS)}")
    settings = settings or Settings()
    if not isinstance(settings, Settings):
        raise TypeError(f"settings must be a Settings, got {type(settings).__name__}")
    if overrides:
        settings = settings.replace(**overrides)
    gbuffer = _apply_guard(gbuffer, settings)
    if settings.radius is None:
        settings = settings.replace(radius=default_radius(gbuffer))
    note = _guard_band_note(gbuffer)
    if note:
        warnings.warn(note, GuardBandWarning, stacklevel=stacklevel)
    t0 = time.perf_counter()
    stats = {}
    if impl == "fast":
        try:
            from .fast.combine import ambient_obscurance as fast_ao
        except ImportError:
            fast_ao = None
        if fast_ao is None:
            warnings.warn("the fast path is not available; using the NumPy reference",
                          RuntimeWarning, stacklevel=stacklevel)
            impl = "reference"
        else:
            res = _with_threads(threads, fast_ao, gbuffer, settings, method=method,
                                progress=progress, bent_normals=bent_normals)
            stats = dict(res.stats)
    if impl == "reference":
        from .reference.combine import ambient_obscurance as ref_ao
        res = ref_ao(gbuffer, settings, method=method, bent_normals=bent_normals)
    seconds = time.perf_counter() - t0
    a = np.clip(res.obscurance, 0, 1).astype(np.float32)
    bent = None if res.bent is None else res.bent.astype(np.float32)
    return AOResult(visibility=(1 - a).astype(np.float32), obscurance=a,
                    far=np.clip(res.far, 0, 1).astype(np.float32), sky=res.sky, method=method,
                    impl=impl, settings=settings, seconds=seconds, stats=stats,
                    bent_normals=bent)


def ambient_occlusion(image, *, camera=None, normals=None, method: str = "ssffao",
                      settings: Settings | None = None, impl: str = "fast",
                      threads: int | None = None, progress=None,
                      **overrides) -> np.ndarray:
    """AO visibility ``1 - A`` of the inner image, float32 ``(H - 2 gy, W - 2 gx)``.

    The one obvious call, array in, array out; :func:`compute_ao` describes the
    parameters and returns every output.

    >>> import ssffao
    >>> g = ssffao.demo_gbuffer(size=(64, 36))                          # doctest: +SKIP
    >>> ao = ssffao.ambient_occlusion(g)                                # doctest: +SKIP
    >>> cam = ssffao.PerspectiveCamera.from_fov(60, 64, 36)             # doctest: +SKIP
    >>> ao = ssffao.ambient_occlusion(depth, camera=cam)                # doctest: +SKIP
    """
    return _compute(image, camera=camera, normals=normals, method=method, settings=settings,
                    impl=impl, progress=progress, threads=threads,
                    overrides=overrides).visibility


def render(mesh, *, eye, target, up=(0.0, 1.0, 0.0), vfov: float = 60.0, size=(320, 180),
           guard=GUARD_FRACTION, radius: float | None = None,
           orthographic_height: float | None = None, progress=None) -> GBuffer:
    """Render ``mesh`` to a G-buffer (linear depth, view-space normals, guard band).

    Parameters
    ----------
    mesh : trimesh.Trimesh or (vertices, faces) or str or list of str
        World-space geometry, or mesh files (OBJ, PLY, glTF/GLB, STL, OFF; several are
        concatenated).
    eye, target, up : 3 floats
        Camera placement (world space, Y up by default).
    vfov : float
        Vertical field of view of the inner image, degrees.
    size : (int, int)
        Inner image ``(width, height)``.
    guard : float or (int, int)
        Guard band per side: a fraction of the inner size (default
        :data:`GUARD_FRACTION`) or ``(gx, gy)`` pixels.
    radius : float, optional
        An AO radius to store with the G-buffer (used when AO is asked with none).
    orthographic_height : float, optional
        Render orthographically, the inner image spanning this many units vertically.
    progress : callable, optional
        ``progress(done, total)`` as rows of rays are traced.
    """
    from .scenes.render import render_gbuffer
    if isinstance(mesh, (str, os.PathLike)) or (isinstance(mesh, (list, tuple)) and mesh
                                                and isinstance(mesh[0], (str, os.PathLike))):
        from .scenes.mesh import load_mesh
        mesh = load_mesh(mesh)
    return render_gbuffer(mesh, eye, target, vfov_deg=vfov, size=size, guard=guard, up=up,
                          orthographic_height=orthographic_height, radius=radius,
                          progress=progress)
