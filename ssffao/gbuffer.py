"""The G-buffer: linear depth (guard band included), optional normals, camera.

The ``.npz`` interchange format holds

* ``depth``: ``(H, W)`` float32 or float64, linear, ``inf`` for sky, guard band included;
* ``normals`` (optional): ``(H, W, 3)`` view-space unit normals facing the camera;
* ``fx, fy, cx, cy`` (perspective) or ``sx, sy, cx, cy`` (orthographic): float scalars;
* ``gx, gy``: int scalars, guard band per side (columns, rows);
* optional extras written by ``ssffao render``: ``view_matrix`` (4 x 4 world-to-view, needed
  by the object-space reference) and ``radius`` (the scene's suggested AO radius).

Every command reads this format; :func:`load_gbuffer` validates it and names the problem
when a file is malformed.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from . import validation as V
from .constants import (BENT_NORMAL_MIN, DEPTH_RATIO_LIMIT, ORTHO_PIXEL_RANGE,  # noqa: F401
                        TIE_RTOL)
from .camera import Camera, OrthographicCamera, PerspectiveCamera, camera_from_dict

__all__ = ["GBuffer", "load_gbuffer", "save_gbuffer", "normals_from_depth", "validate_depth"]


def validate_depth(depth, *, name: str = "depth") -> np.ndarray:
    """Check a linear depth buffer and return it as a float array.

    Accepts float32/float64 (float16 is promoted to float32, integers to float64 as in
    scikit-image). Rejects NaN, zero, negative and ``-inf`` values, and anything not 2-D.
    """
    d = np.asarray(depth)
    if d.dtype == object or not (np.issubdtype(d.dtype, np.floating)
                                 or np.issubdtype(d.dtype, np.integer)):
        raise TypeError(f"{name} must be a real-valued array, got dtype {d.dtype}")
    if d.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (H, W), got shape {d.shape}")
    if d.shape[0] < 2 or d.shape[1] < 2:
        raise ValueError(f"{name} must be at least 2 x 2 pixels, got shape {d.shape}")
    if d.dtype == np.float16:
        d = d.astype(np.float32)
    elif np.issubdtype(d.dtype, np.integer):
        d = d.astype(np.float64)
    nan = np.isnan(d)
    if nan.any():
        r, c = np.argwhere(nan)[0]
        raise ValueError(f"{name} contains {int(nan.sum())} NaN values (first at row {r}, "
                         f"column {c})")
    bad = ~(d > 0)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{name} must be positive (linear depth, +inf for sky); "
                         f"{int(bad.sum())} values are <= 0 or -inf (first {d[r, c]} at row "
                         f"{r}, column {c})")
    return d


def _validate_normals(normals, shape) -> np.ndarray:
    n = np.asarray(normals)
    if not np.issubdtype(n.dtype, np.floating):
        raise TypeError(f"normals must be floating point, got dtype {n.dtype}")
    if n.shape != tuple(shape) + (3,):
        raise ValueError(f"normals must have shape {tuple(shape) + (3,)} to match depth, "
                         f"got {n.shape}")
    return n


@dataclass(frozen=True)
class GBuffer:
    """A depth buffer with its camera and guard band.

    Parameters
    ----------
    depth : ndarray of shape (H, W)
        Linear depth ``d = -z_view``, ``inf`` for sky, guard band included.
    camera : PerspectiveCamera or OrthographicCamera
        Intrinsics of the whole buffer.
    gx, gy : int
        Guard band columns / rows on each side; AO is produced for the inner
        ``(H - 2 gy) x (W - 2 gx)`` pixels.
    normals : ndarray of shape (H, W, 3), optional
        View-space unit normals; reconstructed from depth when absent.
    view_matrix : ndarray of shape (4, 4), optional
        World-to-view transform of the camera (for the object-space reference).
    radius : float, optional
        A suggested AO radius for this scene (used when a command gets none).
    """

    depth: np.ndarray
    camera: Camera
    gx: int = 0
    gy: int = 0
    normals: np.ndarray | None = None
    view_matrix: np.ndarray | None = None
    radius: float | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        d = validate_depth(self.depth)
        object.__setattr__(self, "depth", d)
        if not isinstance(self.camera, Camera):
            raise TypeError(f"camera must be a PerspectiveCamera or OrthographicCamera, got "
                            f"{type(self.camera).__name__}")
        for name in ("gx", "gy"):
            object.__setattr__(self, name, V.integer(getattr(self, name), f"guard band {name}",
                                                     lo=0))
        h, w = d.shape
        if 2 * self.gx >= w or 2 * self.gy >= h:
            raise ValueError(f"guard band (gx={self.gx}, gy={self.gy}) leaves no inner pixels "
                             f"in a {h} x {w} buffer")
        if self.normals is not None:
            n = _validate_normals(self.normals, d.shape)
            object.__setattr__(self, "normals", n)
        if self.view_matrix is not None:
            m = np.asarray(self.view_matrix, np.float64)
            if m.shape != (4, 4) or not np.all(np.isfinite(m)):
                raise ValueError(f"view_matrix must be a finite 4 x 4 matrix, got shape {m.shape}")
            object.__setattr__(self, "view_matrix", m)
        if self.radius is not None:
            object.__setattr__(self, "radius", V.positive(self.radius, "radius"))

    # -- geometry ---------------------------------------------------------------------
    @property
    def shape(self):
        return self.depth.shape

    @property
    def inner_shape(self):
        h, w = self.depth.shape
        return h - 2 * self.gy, w - 2 * self.gx

    @property
    def inner(self):
        """Slices selecting the inner (non-guard) pixels."""
        h, w = self.depth.shape
        return slice(self.gy, h - self.gy), slice(self.gx, w - self.gx)

    @property
    def sky(self) -> np.ndarray:
        """Boolean mask of sky pixels (``depth == inf``)."""
        return np.isinf(self.depth)

    def positions(self) -> np.ndarray:
        """View-space position of every pixel centre, ``(H, W, 3)`` (sky: non-finite)."""
        if "positions" not in self._cache:
            self._cache["positions"] = self.camera.positions(self.depth)
        return self._cache["positions"]

    def view_normals(self) -> np.ndarray:
        """The given normals, or normals reconstructed from depth
        (:func:`normals_from_depth`), as float64 ``(H, W, 3)``."""
        if "normals" not in self._cache:
            if self.normals is not None:
                n = np.asarray(self.normals, np.float64)
                finite = np.isfinite(self.depth)
                bad = finite & ~np.all(np.isfinite(n), axis=-1)
                if bad.any():
                    r, c = np.argwhere(bad)[0]
                    raise ValueError(f"normals contain NaN or infinite components at "
                                     f"{int(bad.sum())} non-sky pixels (first at row {r}, "
                                     f"column {c}: {n[r, c].tolist()})")
                # scale by the largest component first: a normal of length 1e-300 or
                # 1e200 is a direction like any other
                with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                    big = np.max(np.abs(n), axis=-1, keepdims=True)
                    n = n / big
                    length = np.linalg.norm(n, axis=-1, keepdims=True)
                    zero = finite & ~(big[..., 0] > 0)
                    if zero.any():
                        r, c = np.argwhere(zero)[0]
                        raise ValueError(f"normals are zero-length at {int(zero.sum())} "
                                         f"non-sky pixels (first at row {r}, column {c})")
                    n = np.where(finite[..., None], n / length, 0.0)
                n = _face_the_viewer(n, self.camera)
            else:
                n = normals_from_depth(self.depth, self.camera)
            self._cache["normals"] = n
        return self._cache["normals"]

    def scaled(self, k: int) -> "GBuffer":
        """The same scene scaled by ``2^k`` (exact): depth, an orthographic camera's pixel
        size and the stored radius; normals (scale free) are kept, computed once."""
        if k == 0:
            return self
        cam = self.camera
        if not cam.is_perspective:
            cam = OrthographicCamera(math.ldexp(cam.sx, k), math.ldexp(cam.sy, k),
                                     cam.cx, cam.cy)
        radius = None if self.radius is None else math.ldexp(self.radius, k)
        out = GBuffer(np.ldexp(self.depth, k), cam, self.gx, self.gy, self.normals, None,
                      radius)
        if self.normals is None and "normals" in self._cache:
            out._cache["normals"] = self._cache["normals"]
        return out

    def crop_inner(self) -> "GBuffer":
        """The inner image as a G-buffer without guard band."""
        rs, cs = self.inner
        n = None if self.normals is None else self.normals[rs, cs]
        return GBuffer(self.depth[rs, cs], self.camera.with_offset(self.gx, self.gy), 0, 0, n,
                       self.view_matrix, self.radius)

    def to_npz_dict(self) -> dict:
        out = {"depth": self.depth, "gx": np.int64(self.gx), "gy": np.int64(self.gy)}
        out.update({k: np.float64(v) for k, v in self.camera.to_dict().items()})
        if self.normals is not None:
            out["normals"] = self.normals
        if self.view_matrix is not None:
            out["view_matrix"] = self.view_matrix
        if self.radius is not None:
            out["radius"] = np.float64(self.radius)
        return out


# the members load_gbuffer reads; others in a file are neither decompressed nor kept
_NPZ_MEMBERS = ("depth", "normals", "fx", "fy", "sx", "sy", "cx", "cy", "gx", "gy",
                "view_matrix", "radius")


def save_gbuffer(path, gbuffer: GBuffer) -> None:
    """Write a G-buffer ``.npz`` atomically (:mod:`ssffao.io.atomic`)."""
    from .io.atomic import atomic_target
    if not isinstance(gbuffer, GBuffer):
        raise TypeError(f"gbuffer must be a GBuffer, got {type(gbuffer).__name__}")
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **gbuffer.to_npz_dict())


def load_gbuffer(path) -> GBuffer:
    """Read and validate a G-buffer ``.npz``; errors name the file and the problem.

    Only the members of the format are read (others are not decompressed); each scalar is
    checked before it is used (``gx = 1.7`` or ``"2"`` is an error, not 1 or 2).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Not a ``.npz`` (zip) file, a member that cannot be read, a missing or invalid
        member.
    """
    from .io.images import npz_member, open_npz
    path = os.fspath(path)
    with open_npz(path, "G-buffer file") as z:
        data = {k: npz_member(z, k, path) for k in _NPZ_MEMBERS if k in z.files}
    try:
        return gbuffer_from_dict(data)
    except (KeyError, ValueError, TypeError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        raise ValueError(f"invalid G-buffer {path}: {msg}") from None


def gbuffer_from_dict(data) -> GBuffer:
    """G-buffer from a mapping with the ``.npz`` keys of the module docstring."""
    if "depth" not in data:
        raise ValueError(f"missing array 'depth' (members: {', '.join(sorted(data)) or 'none'})")
    cam_keys = {k: _scalar(data[k], k) for k in ("fx", "fy", "sx", "sy", "cx", "cy") if k in data}
    for k in ("cx", "cy"):
        if k not in cam_keys:
            raise ValueError(f"missing camera scalar '{k}'")
    camera = camera_from_dict(cam_keys)
    gx = V.integer(data["gx"], "'gx'", lo=0) if "gx" in data else 0
    gy = V.integer(data["gy"], "'gy'", lo=0) if "gy" in data else 0
    normals = data["normals"] if "normals" in data else None
    view = np.asarray(data["view_matrix"]) if "view_matrix" in data else None
    radius = V.positive(data["radius"], "'radius'") if "radius" in data else None
    return GBuffer(np.asarray(data["depth"]), camera, gx, gy, normals, view, radius)


def _scalar(value, name):
    return V.real(value, f"'{name}'")


def _face_the_viewer(n, camera: Camera) -> np.ndarray:
    """Given normals facing away from the viewer (``n . V < 0``: a normal-mapped or
    interpolated normal near a silhouette; no visible surface faces away) are bent into
    view: ``n + max(0, -n . V) V``, renormalised (``n . V = 0``; ``-V`` becomes ``V``).
    Both implementations read normals through here, so they agree on such pixels."""
    h, w = n.shape[:2]
    view = camera.view_dirs(*camera.pixel_grid(h, w))
    nv = np.sum(n * view, axis=-1, keepdims=True)
    away = nv[..., 0] < 0
    if not away.any():
        return n
    bent = n + np.maximum(0.0, -nv) * view
    length = np.linalg.norm(bent, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        bent = np.where(length > BENT_NORMAL_MIN, bent / length, view)
    return np.where(away[..., None], bent, n)


def scale_exponent(depth) -> int:
    """``k`` with ``depth / 2^k`` of median about 1 over the finite pixels (0 if none)."""
    d = np.asarray(depth)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return 0
    return int(np.frexp(float(np.median(d)))[1])


def unit_scale(gbuffer: GBuffer, settings):
    """``(gbuffer, settings)`` scaled by a power of two so that the median finite depth is
    about 1, with the falloff radius scaled alike.

    Obscurance is scale invariant (depth, radius and an orthographic pixel size times the
    same factor leave it unchanged) and a power-of-two factor is exact in floating point,
    so this changes no result; it keeps squares and cross products inside float64 for
    scenes modelled at 1e-150 or 1e150. Both implementations call it first. A user
    falloff function keeps its values at every distance: it is called with the distance
    scaled back (exactly), and its table is the same. An orthographic pixel more than
    :data:`ORTHO_PIXEL_RANGE` times larger or smaller than the median depth is refused,
    and so is a buffer whose farthest finite depth is more than
    :data:`~ssffao.constants.DEPTH_RATIO_LIMIT` times its nearest, where float64 no
    longer decides whether a near occluder raises a far receiver's horizon."""
    k = scale_exponent(gbuffer.depth)
    cam = gbuffer.camera
    finite = np.isfinite(gbuffer.depth)
    if not finite.any():
        return gbuffer, settings        # all sky: no receiver, no occluder, nothing to scale
    if not cam.is_perspective:
        ratio = max(cam.sx, cam.sy) / math.ldexp(1.0, k)
        if not 1.0 / ORTHO_PIXEL_RANGE <= ratio <= ORTHO_PIXEL_RANGE:
            raise ValueError(f"the orthographic pixel size ({max(cam.sx, cam.sy):g}) is "
                             f"{ratio:.3g} times the scene's median depth: at most "
                             f"{ORTHO_PIXEL_RANGE:g} times larger or smaller is supported")
    d = gbuffer.depth[finite]
    lo, hi = float(d.min()), float(d.max())
    if not hi <= lo * DEPTH_RATIO_LIMIT:       # lo > 0: GBuffer refuses depth <= 0
        decades = math.log10(hi) - math.log10(lo)
        raise ValueError(f"the depth spans {lo:g} .. {hi:g} ({decades:.1f} decades): more "
                         f"decades than float64 resolves in one buffer (a ratio of at most "
                         f"{DEPTH_RATIO_LIMIT:g}; beyond about 1e15 a near occluder's offset "
                         "from a far receiver's view ray is lost in the rounding of the "
                         "receiver's depth). Mark the farthest pixels as sky (background=, "
                         "--background) or drop the nearest")
    if k == 0 or settings.radius is None:
        return gbuffer, settings
    f = settings.falloff_fn
    if f._func is not None:
        return gbuffer.scaled(-k), settings.replace(falloff=_scaled_user_falloff(f, k),
                                                    radius=math.ldexp(f.radius, -k))
    return gbuffer.scaled(-k), settings.replace(radius=math.ldexp(settings.radius, -k))


def _scaled_user_falloff(f, k: int):
    """User falloff ``f`` for the scene scaled by ``2^-k``: ``F'(d) = F(d 2^k)`` (exact)."""
    from .falloff import Falloff
    func = f._func
    support = None if math.isinf(f.support) else math.ldexp(f.support, -k)
    return Falloff(f.name, math.ldexp(f.radius, -k), func=lambda d: func(np.ldexp(d, k)),
                   support=support)


def normals_from_depth(depth, camera: Camera) -> np.ndarray:
    """View-space normals reconstructed from a depth buffer.

    Per axis, the tangent is taken toward the neighbour whose depth differs least
    (left or right, up or down), so a pixel next to a depth discontinuity uses the
    surface it belongs to; where the two differ by the same amount (relative
    :data:`TIE_RTOL`: a ramp) the central difference is used. Computed at depth scaled
    by a power of two to a median of about 1 (exact; normals do not depend on scale). ``n = normalize(t_v x t_u)`` oriented to face the camera
    (``n . V > 0``). A pixel with no finite neighbour along an axis, and every sky
    pixel, gets the view vector ``V`` (sky: zeros).

    Returns
    -------
    ndarray of shape (H, W, 3), float64
    """
    depth = validate_depth(depth).astype(np.float64)
    # the normal does not depend on the scene's scale: scale depth by a power of two
    # (exact) to about 1 so that the tangents' cross products neither overflow nor
    # underflow at depths like 1e150 or 1e-150 (an orthographic pixel scales with it)
    k = scale_exponent(depth)
    depth = np.ldexp(depth, -k)
    if not camera.is_perspective:
        camera = type(camera)(math.ldexp(camera.sx, -k), math.ldexp(camera.sy, -k),
                              camera.cx, camera.cy)
    p = camera.positions(depth)
    h, w = depth.shape
    finite = np.isfinite(depth)

    def tangent(axis):
        # forward and backward differences along one axis; inf where a neighbour is sky
        fwd = np.full((h, w, 3), np.nan)
        bwd = np.full((h, w, 3), np.nan)
        dfw = np.full((h, w), np.inf)
        dbw = np.full((h, w), np.inf)
        sl_a = [slice(None)] * 2
        sl_b = [slice(None)] * 2
        sl_a[axis] = slice(0, -1)
        sl_b[axis] = slice(1, None)
        a, b = tuple(sl_a), tuple(sl_b)
        ok = finite[a] & finite[b]
        with np.errstate(invalid="ignore"):
            diff = p[b] - p[a]
            dd = np.abs(depth[b] - depth[a])
        fwd[a] = np.where(ok[..., None], diff, np.nan)
        dfw[a] = np.where(ok, dd, np.inf)
        bwd[b] = np.where(ok[..., None], diff, np.nan)
        dbw[b] = np.where(ok, dd, np.inf)
        # ties (a ramp: both sides differ by the same amount, to rounding) take the
        # central difference, so that rounding never decides which side is used
        with np.errstate(invalid="ignore"):
            tie = (np.isfinite(dfw) & np.isfinite(dbw)
                   & (np.abs(dfw - dbw) <= TIE_RTOL * np.maximum(dfw, dbw)))
        use_fwd = dfw < dbw
        t = np.where(use_fwd[..., None], fwd, bwd)
        t = np.where(tie[..., None], 0.5 * (fwd + bwd), t)
        valid = np.isfinite(np.minimum(dfw, dbw))
        return t, valid

    tu, ok_u = tangent(1)
    tv, ok_v = tangent(0)
    u, v = camera.pixel_grid(h, w)
    view = camera.view_dirs(u, v)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.cross(tv, tu)
        length = np.linalg.norm(n, axis=-1, keepdims=True)
        n = n / length
    good = ok_u & ok_v & (length[..., 0] > 0) & np.all(np.isfinite(n), axis=-1)
    n = np.where(good[..., None], n, view)
    flip = np.sum(n * view, axis=-1) < 0
    n[flip] *= -1
    n[~finite] = 0.0
    return n
