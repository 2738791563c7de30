"""Depth images (and normal passes) with their camera, into a G-buffer.

A depth image is any image file :func:`~ssffao.io.images.read_image` reads, holding the
whole buffer (guard band included), with a camera: a camera JSON
(:mod:`ssffao.io.camera_json`), its parsed object, or a
:class:`~ssffao.camera.Camera`.

Finding the depth
-----------------
In an EXR the depth channel is found by name (:func:`depth_channel`): ``channel=`` if
given; else ``Z`` (Blender's single-layer files: ``R, G, B, A, Z``); else one channel
called ``<layer>.Depth.Z`` (Blender's multilayer files: ``ViewLayer.Depth.Z``) or
``depth.Z`` / ``depth.V``; else ``Y`` (as ssffao writes depth); else the only channel.
Half-float depth is widened to float32 before anything else touches it. A ``.png`` must
be an ssffao depth PNG (:func:`~ssffao.io.png.write_depth_png`), which stores its
encoding. Other formats hold one channel (a colour array is accepted when its channels
are equal). A TIFF of integer samples (16-bit millimetres, as depth sensors write) is
depth in stored units, times the camera JSON's ``"depth_scale"`` when it has one.

Sky
---
A stored value that marks sky exactly (the camera JSON's ``"background"``) becomes
``+inf``; then every linear depth at or beyond ``background`` (default
:data:`BLENDER_BACKGROUND`, ``1e10``: Blender writes it where a ray hits nothing) is
sky too. ``background=None`` keeps every finite depth.

Normals
-------
:func:`read_normals` reads a normal pass: an EXR's ``<layer>.Normal.X/Y/Z``,
``N.X/Y/Z``, ``X, Y, Z`` or ``R, G, B`` channels (``channel=`` names the layer); a float
``(H, W, 3)`` image as is; an 8/16-bit RGB PNG or integer RGB TIFF decoded as
``n = 2 code / max - 1``.
``normals_space="view"`` (default) takes them as ssffao view-space normals (Blender's and
OpenGL's camera space: x right, y up, the camera looking along -z);
``"world"`` rotates them into view space with the camera's placement (the camera JSON's
``camera_to_world``, ``world_to_view`` or ``eye``/``target``), as Blender's normal pass
needs. A pass whose normals mostly face away from the camera is refused: it is in
another space or convention.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..camera import Camera, linear_depth_from_ndc, linear_depth_from_ray_length, \
    linear_depth_from_window
from ..gbuffer import GBuffer
from ._common import TIFF_EXTENSIONS, ext
from .camera_json import parse_camera, read_camera_json
from .images import read_image, read_npz

__all__ = ["BLENDER_BACKGROUND", "NORMAL_SPACES", "depth_channel", "read_depth",
           "read_normals", "camera_spec", "gbuffer_from_depth", "gbuffer_from_depth_image"]

BLENDER_BACKGROUND = 1e10
NORMAL_SPACES = ("view", "world")
# share of non-sky pixels whose normal faces away from the camera beyond which a normal
# pass cannot be view-space normals of this image (silhouettes give a few percent)
_AWAY_LIMIT = 0.5
# share of non-sky pixels whose normal is not a unit vector (off by more than
# _LENGTH_TOL) beyond which a pass is not a normal pass (a colour pass read as normals:
# lengths 0 .. 1.7; anti-aliased silhouettes and 8-bit codes stay far below it)
_LENGTH_OFF_LIMIT = 0.25
_LENGTH_TOL = 0.1

_DEPTH_NAME = re.compile(r"(^|.*\.)depth\.[zv]$", re.IGNORECASE)


def depth_channel(names, path="") -> str:
    """The depth channel among an EXR's channel ``names`` (rules in the module docstring)."""
    names = list(names)
    if "Z" in names:
        return "Z"
    layered = [n for n in names if _DEPTH_NAME.match(n)]
    if len(layered) == 1:
        return layered[0]
    if len(layered) > 1:
        raise ValueError(f"cannot read depth from EXR file {path}: several depth channels "
                         f"({', '.join(sorted(layered))}); pass channel= (--channel NAME)")
    if "Y" in names:
        return "Y"
    if len(names) == 1:
        return names[0]
    raise ValueError(f"cannot read depth from EXR file {path}: no depth channel among "
                     f"{', '.join(sorted(names))} (a depth pass is called 'Z' or "
                     "'ViewLayer.Depth.Z'); pass channel= (--channel NAME)")


def _single(a, where):
    if a.ndim == 3:
        if np.array_equal(a[..., 0], a[..., 1], equal_nan=True) and \
                np.array_equal(a[..., 0], a[..., 2], equal_nan=True):
            return a[..., 0]
        raise ValueError(f"{where} must be single-channel (H, W), got shape {a.shape} with "
                         "differing channels")
    return a


def _widen(a):
    """float16 to float32 and integers to float64 (scikit-image's dtype policy), so no
    comparison or conversion overflows in half precision."""
    with np.errstate(invalid="ignore"):  # signalling NaNs: refused by the depth checks
        if a.dtype == np.float16:
            return a.astype(np.float32)
        if a.dtype.kind in "iub":
            return a.astype(np.float64)
    return a


def read_depth(path, *, channel: str | None = None, notes: list | None = None,
               png_codes: bool = False) -> np.ndarray:
    """The stored depth of a depth image, ``(H, W)`` float32 or float64 (not yet linear:
    see the camera JSON's ``"depth"``). ``png_codes``: a PNG is read as its plain 16-bit
    codes (integer depth in stored units, the camera JSON's ``"depth_scale"``), not as
    a depth PNG of ssffao's encoding."""
    dpath = os.fspath(path)
    e = ext(dpath)
    if e == ".exr":
        from .exr import read_exr_channels
        chans = read_exr_channels(dpath)
        name = channel if channel is not None else depth_channel(chans, dpath)
        if name not in chans:
            raise ValueError(f"cannot read EXR file {dpath}: no channel {name!r} (channels: "
                             f"{', '.join(sorted(chans))})")
        if notes is not None and len(chans) > 1:
            notes.append(f"{dpath}: depth from EXR channel {name!r}")
        raw = chans[name]
    elif e == ".png":
        from .png import read_depth_png, read_png_codes
        raw = read_png_codes(dpath) if png_codes else read_depth_png(dpath)
    elif e == ".npz":
        raw = read_npz(dpath, channel, prefer=("depth",))
    else:
        if channel is not None:
            raise ValueError(f"channel= applies to EXR and .npz depth images, not {dpath}")
        raw = read_image(dpath)
    return _widen(_single(raw, f"depth image {dpath}"))


_NORMAL_TRIPLES = (("Normal.X", "Normal.Y", "Normal.Z"), ("N.X", "N.Y", "N.Z"),
                   ("X", "Y", "Z"), ("R", "G", "B"))


def read_normals(path, *, channel: str | None = None, notes: list | None = None) -> np.ndarray:
    """A normal pass as float ``(H, W, 3)`` (rules in the module docstring); ``notes``
    receives which EXR channels were read."""
    npath = os.fspath(path)
    e = ext(npath)
    if e == ".exr":
        from .exr import read_exr_channels
        chans = read_exr_channels(npath)
        lower = {n.lower(): n for n in chans}
        if channel is not None:
            prefix = channel.rstrip(".")
            triples = [tuple(f"{prefix}.{c}" for c in s) for s in ("XYZ", "RGB")]
        else:
            triples = []
            for t in _NORMAL_TRIPLES:
                hits = {n[:-len(t[0])] for n in chans if n.lower().endswith(t[0].lower())}
                triples += [tuple(p + c for c in t) for p in sorted(hits)]
        found = [t for t in triples if all(c.lower() in lower for c in t)]
        if not found:
            raise ValueError(f"cannot read normals from EXR file {npath}: no X, Y, Z channel "
                             f"triple (channels: {', '.join(sorted(chans))}); pass the layer "
                             "with channel= (--normals-channel, e.g. ViewLayer.Normal)")
        t = found[0]
        a = np.stack([chans[lower[c.lower()]] for c in t], -1)
        if notes is not None:
            notes.append(f"{npath}: normals from EXR channels "
                         f"{', '.join(lower[c.lower()] for c in t)}")
    elif e == ".png":
        from .png import read_png
        codes, _, bits, colour = read_png(npath, what="normals PNG")
        if colour not in ("RGB", "RGBA"):
            raise ValueError(f"cannot read normals from {npath}: expected an RGB PNG, got "
                             f"{colour}")
        return 2 * codes[..., :3].astype(np.float64) / ((1 << bits) - 1) - 1
    else:
        a = read_npz(npath, channel, prefer=("normals",)) if e == ".npz" else read_image(npath)
        if e in TIFF_EXTENSIONS and a.ndim == 3 and a.dtype.kind == "u":
            return 2 * a.astype(np.float64) / np.iinfo(a.dtype).max - 1
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype.kind != "f":
            raise ValueError(f"normals {npath} must be a float (H, W, 3) image, got dtype "
                             f"{a.dtype} shape {a.shape}")
    with np.errstate(invalid="ignore"):  # signalling NaNs: the G-buffer refuses NaN normals
        return a.astype(np.float64)


def camera_spec(camera, *, gx=None, gy=None, size=None) -> dict:
    """The camera of a depth buffer in the form :func:`~ssffao.io.camera_json.parse_camera`
    returns, from a camera JSON path, a parsed camera JSON object (dict) or a
    :class:`~ssffao.camera.Camera` (with ``gx``, ``gy``)."""
    if isinstance(camera, Camera):
        spec = {"camera": camera, "gx": gx or 0, "gy": gy or 0, "size": None,
                "form": "Camera object", "projection": None, "depth_kind": "linear",
                "background": None, "view_matrix": None, "depth_scale": None}
        return spec
    if isinstance(camera, dict):
        spec = parse_camera(camera, size=size)
        where = "the camera"
    elif isinstance(camera, (str, os.PathLike)):
        spec = read_camera_json(camera, size=size)
        where = f"the camera JSON {os.fspath(camera)}"
    else:
        raise TypeError("camera must be a Camera, a camera JSON object (dict) or the path of "
                        f"a camera JSON file, got {type(camera).__name__}")
    given = (gx or 0, gy or 0)
    if given != (0, 0) and given != (spec["gx"], spec["gy"]):
        raise ValueError(f"guard band gx={given[0]}, gy={given[1]} conflicts with {where} "
                         f"(guard [{spec['gx']}, {spec['gy']}]); set it in one place")
    return spec


def gbuffer_from_depth(depth, camera, *, gx: int | None = None, gy: int | None = None,
                       normals=None, normals_space: str = "view",
                       background: float | None = BLENDER_BACKGROUND,
                       notes: list | None = None, where: str = "depth") -> GBuffer:
    """A :class:`~ssffao.gbuffer.GBuffer` from a stored depth array and its camera.

    Parameters
    ----------
    depth : ndarray of shape (H, W)
        The whole buffer, guard band included, stored as the camera says
        (``"depth"`` of a camera JSON; linear for a :class:`~ssffao.camera.Camera`).
    camera : Camera, dict or str or os.PathLike
        See :func:`camera_spec`.
    gx, gy : int, optional
        Guard band per side (with a camera JSON: only if it agrees).
    normals : ndarray of shape (H, W, 3), optional
        A normal pass in ``normals_space``.
    normals_space : {"view", "world"}
    background : float or None
        Linear depth at or beyond which a pixel is sky (default ``1e10``, Blender's
        background); None keeps every finite depth.
    notes : list, optional
        Receives one-line notes for people (how many pixels became sky, ...).
    where : str
        How messages name the depth.
    """
    spec = camera_spec(camera, gx=gx, gy=gy)
    return _build(np.asarray(depth), spec, normals=normals, normals_space=normals_space,
                  background=background, notes=notes, where=where)


def _build(depth, spec, *, normals, normals_space, background, notes, where):
    cam, gx, gy = spec["camera"], spec["gx"], spec["gy"]
    raw = _widen(_single(depth, where))
    if raw.ndim != 2:
        raise ValueError(f"{where} must be a 2-D (H, W) array, got shape {raw.shape}")
    size = spec["size"]
    if size is not None and (raw.shape[1], raw.shape[0]) != tuple(size):
        raise ValueError(f"{where} is {raw.shape[1]} x {raw.shape[0]} (W x H) but the camera "
                         f"describes a {size[0]} x {size[1]} buffer (guard band included)")
    kind, stored_bg, projection = spec["depth_kind"], spec["background"], spec["projection"]
    if raw.dtype.kind == "f" and np.isnan(raw).any():  # before any comparison touches it
        raise ValueError(f"{where} contains {int(np.isnan(raw).sum())} NaN values")
    try:
        if kind in ("linear", "ray_length"):
            d = raw
            if stored_bg is not None:
                d = np.where(d == np.float64(stored_bg), np.inf, d)
            if spec.get("depth_scale") is not None:
                d = np.asarray(d, np.float64) * float(spec["depth_scale"])
            if kind == "ray_length":
                d = linear_depth_from_ray_length(d, cam)
        elif kind == "gl_window":
            d = linear_depth_from_window(raw, projection, background=stored_bg)
        else:
            d = linear_depth_from_ndc(raw, projection, background=stored_bg)
        if background is not None:
            far = np.isfinite(d) & (d >= np.float64(background))
            if far.any():
                d = np.where(far, np.inf, d)
                if notes is not None:
                    notes.append(f"{where}: {int(far.sum()):,} pixels at depth >= "
                                 f"{background:g} are sky (Blender's background is 1e10; "
                                 "--background sets the threshold)")
        n = None
        if normals is not None:
            n = _view_normals(normals, d, cam, spec["view_matrix"], normals_space, where)
        return GBuffer(d, cam, gx, gy, n, spec["view_matrix"])
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where} ({kind} depth): {exc}") from None


def _view_normals(normals, depth, camera, view_matrix, space, where):
    n = np.asarray(normals, dtype=np.float64)
    if n.shape != depth.shape + (3,):
        raise ValueError(f"the normals have shape {n.shape}, the depth {depth.shape}")
    if space not in NORMAL_SPACES:
        raise ValueError(f"normals_space must be 'view' or 'world', got {space!r}")
    if space == "world":
        if view_matrix is None:
            raise ValueError("world-space normals need the camera's placement: "
                             "'camera_to_world', 'world_to_view' or 'eye' and 'target' in "
                             "the camera JSON")
        n = n @ view_matrix[:3, :3].T
    sky = ~np.isfinite(depth)
    n = np.where(sky[..., None], 0.0, n)
    if (~sky).any():
        with np.errstate(invalid="ignore", over="ignore"):
            length = np.linalg.norm(n[~sky], axis=-1)
        off = float(np.mean(~(np.abs(length - 1.0) <= _LENGTH_TOL)))
        if off > _LENGTH_OFF_LIMIT:
            finite = length[np.isfinite(length)]
            span = (f"lengths {finite.min():.3g} .. {finite.max():.3g}, median "
                    f"{np.median(finite):.3g}" if finite.size else "no finite lengths")
            raise ValueError(f"{100 * off:.0f}% of the non-sky normals are not unit vectors "
                             f"({span}): this is not a normal pass (a colour pass has lengths "
                             "0 .. 1.7; pick the normal layer with --normals-channel / "
                             "normals_channel=, or normalise the vectors first)")
    view = camera.view_dirs(*camera.pixel_grid(*depth.shape))
    facing = np.sum(n * view, axis=-1)
    away = float(np.mean(facing[~sky] < 0)) if (~sky).any() else 0.0
    if away > _AWAY_LIMIT:
        hint = ("are they world-space normals (--normals-space world)?" if space == "view"
                else "is the camera placement right?")
        raise ValueError(f"{100 * away:.0f}% of the non-sky normals face away from the "
                         f"camera: {hint} ssffao's view space has x right, y up and the "
                         "camera looking along -z")
    return n


def gbuffer_from_depth_image(depth_path, camera_json_path=None, *, camera=None,
                             gx: int = 0, gy: int = 0, channel: str | None = None,
                             background: float | None = BLENDER_BACKGROUND,
                             normals=None, normals_channel: str | None = None,
                             normals_space: str = "view",
                             notes: list | None = None) -> GBuffer:
    """Build a :class:`~ssffao.gbuffer.GBuffer` from a depth image and its camera.

    Parameters
    ----------
    depth_path : str or os.PathLike
        Depth image in any supported format (module docstring), the whole buffer.
    camera_json_path : str or os.PathLike, optional
        Camera JSON; its ``"depth"`` kind says how the image is encoded
        (``ray_length`` / ``gl_window`` / ``ndc`` are converted to linear depth), its
        guard band and size apply.
    camera : Camera or dict, optional
        Instead of a camera JSON file: a whole-buffer camera of a linear depth image, or
        a parsed camera JSON object.
    gx, gy : int
        Guard band per side; with a camera JSON they must be 0 or equal the JSON's.
    channel : str, optional
        The EXR channel (or ``.npz`` member) holding the depth.
    background : float or None
        Linear depth at or beyond which a pixel is sky (default ``1e10``).
    normals : str or os.PathLike or ndarray, optional
        A normal pass (file or array) in ``normals_space``.
    normals_channel : str, optional
        The EXR layer of the normals (e.g. ``"ViewLayer.Normal"``).
    normals_space : {"view", "world"}
    notes : list, optional
        Receives one-line notes for people.

    Raises
    ------
    ValueError
        Both or neither of ``camera_json_path`` / ``camera``, an unreadable file, a
        size that does not match the camera, or invalid depth values.
    """
    dpath = os.fspath(depth_path)
    if (camera_json_path is None) == (camera is None):
        raise ValueError("give exactly one of camera_json_path and camera")
    spec = camera_spec(camera_json_path if camera is None else camera, gx=gx, gy=gy)
    raw = read_depth(dpath, channel=channel, notes=notes,
                     png_codes=spec.get("depth_scale") is not None)
    where = f"depth image {dpath}"
    if spec["size"] is not None and (raw.shape[1], raw.shape[0]) != tuple(spec["size"]):
        src = (f"camera JSON {os.fspath(camera_json_path)}" if camera_json_path is not None
               else "the camera")
        raise ValueError(f"{where} is {raw.shape[1]} x {raw.shape[0]} (W x H) but {src} "
                         f"describes a {spec['size'][0]} x {spec['size'][1]} buffer (guard "
                         "band included)")
    n = None
    if normals is not None:
        if isinstance(normals, (str, os.PathLike)):
            n = read_normals(normals, channel=normals_channel, notes=notes)
            where_n = f"normals {os.fspath(normals)}"
        else:
            n, where_n = np.asarray(normals), "normals"
        if n.shape[:2] != raw.shape:
            raise ValueError(f"{where_n} are {n.shape[1]} x {n.shape[0]}, {where} is "
                             f"{raw.shape[1]} x {raw.shape[0]}")
    return _build(raw, spec, normals=n, normals_space=normals_space, background=background,
                  notes=notes, where=where)
