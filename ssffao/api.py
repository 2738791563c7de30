"""The public entry point: AO of a G-buffer by any method, in either implementation."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .gbuffer import GBuffer
from .settings import METHODS, Settings

__all__ = ["AOResult", "ambient_occlusion", "compute_ao", "IMPLS"]

IMPLS = ("fast", "reference")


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


def _apply_guard(gbuffer: GBuffer, settings: Settings) -> GBuffer:
    if settings.guard is None or settings.guard == (gbuffer.gx, gbuffer.gy):
        return gbuffer
    gx, gy = settings.guard
    return GBuffer(gbuffer.depth, gbuffer.camera, gx, gy, gbuffer.normals)


def _with_threads(threads, fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` with ``threads`` Numba threads (``None``: unchanged)."""
    if threads is None:
        return fn(*args, **kwargs)
    import numba
    if isinstance(threads, bool) or not isinstance(threads, int):
        raise TypeError(f"threads must be an integer, got {threads!r}")
    if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
        raise ValueError(f"threads must be between 1 and {numba.config.NUMBA_NUM_THREADS}, "
                         f"got {threads}")
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return fn(*args, **kwargs)
    finally:
        numba.set_num_threads(before)


def compute_ao(gbuffer: GBuffer, *, method: str = "ssffao", settings: Settings | None = None,
               impl: str = "fast", progress=None, threads: int | None = None,
               **overrides) -> AOResult:
    """AO of ``gbuffer`` by ``method`` with all outputs (see :class:`AOResult`).

    Parameters
    ----------
    gbuffer : GBuffer
    method : {"ssffao", "mipmap", "sparse", "dense"}
    settings : Settings, optional
        Defaults to ``Settings()``; keyword ``overrides`` replace single fields
        (``compute_ao(g, directions=32, radius=3.0)``).
    impl : {"fast", "reference"}
        The Numba path or the NumPy reference.
    progress : callable, optional
        ``progress(done, total)`` after each sweep orientation (fast path only).
    threads : int, optional
        Numba threads for this call (default: Numba's setting, all cores unless
        ``NUMBA_NUM_THREADS`` says otherwise); restored afterwards.
    """
    if not isinstance(gbuffer, GBuffer):
        raise TypeError(f"gbuffer must be a GBuffer, got {type(gbuffer).__name__}")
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
    t0 = time.perf_counter()
    stats = {}
    if impl == "fast":
        try:
            from .fast.combine import ambient_obscurance as fast_ao
        except ImportError:
            fast_ao = None
        if fast_ao is None:
            warnings.warn("the fast path is not available; using the NumPy reference",
                          RuntimeWarning, stacklevel=2)
            impl = "reference"
        else:
            res = _with_threads(threads, fast_ao, gbuffer, settings, method=method,
                                progress=progress)
            stats = dict(res.stats)
    if impl == "reference":
        from .reference.combine import ambient_obscurance as ref_ao
        res = ref_ao(gbuffer, settings, method=method)
    seconds = time.perf_counter() - t0
    a = np.clip(res.obscurance, 0, 1).astype(np.float32)
    return AOResult(visibility=(1 - a).astype(np.float32), obscurance=a,
                    far=np.clip(res.far, 0, 1).astype(np.float32), sky=res.sky, method=method,
                    impl=impl, settings=settings, seconds=seconds, stats=stats)


def ambient_occlusion(gbuffer: GBuffer, *, method: str = "ssffao",
                      settings: Settings | None = None, impl: str = "fast",
                      **overrides) -> np.ndarray:
    """AO visibility ``1 - A`` of the inner image, float32 ``(H - 2 gy, W - 2 gx)``.

    The one obvious call; :func:`compute_ao` returns every output.

    >>> import ssffao
    >>> g = ssffao.demo_gbuffer(size=(64, 36))              # doctest: +SKIP
    >>> ao = ssffao.ambient_occlusion(g, radius=3.0)        # doctest: +SKIP
    """
    return compute_ao(gbuffer, method=method, settings=settings, impl=impl,
                      **overrides).visibility
