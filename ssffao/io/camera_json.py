"""Camera JSON: the camera of a depth image (or of a mesh render) in the forms renderers
and DCC tools state it.

:func:`read_camera_json` / :func:`parse_camera` accept one JSON object; the keys are
checked by the schema :data:`CAMERA_FIELDS` (:mod:`ssffao.io.schema`), the camera must be
given in exactly one of these forms (:data:`CAMERA_FORMS`), and the result says which one
was read (``"form"``):

``intrinsics``
    ``fx, fy`` and ``cx, cy`` in pixels of the **whole buffer** (guard band included);
    ``cx, cy`` default to the centre of ``width x height`` when those are given.
``K matrix``
    ``"K"``: the 3x3 intrinsic matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` of the whole
    buffer (nested or 9 numbers row-major; no skew).
``field of view``
    ``vfov_deg`` and/or ``hfov_deg`` (one alone: square pixels) of the **inner** image of
    ``width x height``; the principal point is the centre of the inner image.
``lens``
    ``lens_mm`` with ``sensor_width_mm`` (and ``sensor_height_mm`` for a vertical fit),
    as Blender and most DCC tools state a camera, for the inner image of
    ``width x height``. ``sensor_fit``: ``"auto"`` (default: the sensor width spans the
    larger image dimension), ``"horizontal"`` or ``"vertical"``, as in Blender; optional
    ``shift_x, shift_y`` (Blender's lens shift, in units of the fitted dimension).
``projection``
    16 numbers, row-major (or a nested 4x4 list), of an OpenGL-style projection matrix
    (``clip = P @ (x, y, z, 1)``) with ``width, height`` of the **whole buffer**
    (:func:`ssffao.camera.camera_from_projection`); perspective or orthographic.
``orthographic intrinsics``
    ``sx, sy`` (view-space units per pixel) and ``cx, cy`` of the whole buffer.
``extent``
    Orthographic: ``view_height`` (view-space height of the inner image) or
    ``ortho_scale`` (Blender's: the extent of the larger image dimension), square pixels,
    for the inner image of ``width x height``.

``"type"`` (``"perspective"`` or ``"orthographic"``) is optional: every form but
``projection`` implies it, and the matrix tells for ``projection``; when given it must
agree. ``pixel_center`` (intrinsics and K forms): the image coordinate of the first pixel's
centre, ``0.5`` (default; ssffao, COLMAP) or ``0`` (OpenCV calibrations).

Optional keys of every form:

``"guard": [gx, gy]``
    Guard band columns / rows per side (non-negative integers; default ``[0, 0]``).
``"guard_fraction": f``
    Instead of ``"guard"``: the guard per side as a fraction ``f >= 0`` of the inner size,
    rounded half up: ``gx = floor(f w + 1/2)``. In the inner-image forms ``w, h`` are the
    given ``width, height``; in the whole-buffer forms the inner size is
    ``w = W / (1 + 2 f)``.
``"depth"``
    How depth images for this camera are stored: ``"linear"`` (default, ``d = -z_view``),
    ``"ray_length"`` (distance along the pixel's ray), ``"gl_window"`` (OpenGL window depth
    in ``[0, 1]``) or ``"ndc"`` (NDC depth of the projection matrix); the last two need
    the ``projection`` form.
``"background"``
    A stored depth value that marks sky exactly (``1.0`` window depth of a finite far
    plane, ``0`` in a linear render); such pixels become ``+inf``.
``"depth_scale"``
    View units per stored unit of a ``"linear"`` or ``"ray_length"`` depth image stored
    as integers: ``0.001`` for a 16-bit depth PNG in millimetres (Kinect, RealSense, Open3D
    write these; with ``"background": 0`` for their holes). A PNG with this key is read as
    its plain 16-bit codes; without it, only a depth PNG that ssffao wrote (which stores
    its own encoding) is read.
``"eye", "target", "up"`` or ``"camera_to_world"`` or ``"world_to_view"``
    Where the camera is (world space): a look-at (``up`` defaults to ``[0, 1, 0]``), or a
    rigid 4x4 matrix (row-major): ``camera_to_world`` is Blender's ``camera.matrix_world``
    (Blender's camera space is ssffao's view space). Needed for world-space normals, the
    object-space reference and ``ssffao render --camera``.

Keys starting with ``"_"`` are comments; any other key is an error (with the closest known
key suggested), as are missing keys, non-finite or non-positive values, non-integer
sizes, duplicate keys and conflicting forms. Each error names the key and the file.

For a mesh, a single ``{"eye": [..], "target": [..], "vfov_deg": 60}`` object is a
complete camera once the render size is known (``size=``).

Example (a 640 x 480 image rendered with a 16-pixel guard band, 60 degree vertical field of
view; the depth images are 672 x 512)::

    {"vfov_deg": 60.0, "width": 640, "height": 480, "guard": [16, 16]}

About the same camera from Blender's lens settings (36 mm sensor, sensor fit auto, so
the sensor width spans the 640 pixels: ``fx = 23.383 / 36 * 640``)::

    {"lens_mm": 23.383, "sensor_width_mm": 36, "width": 640, "height": 480,
     "guard": [16, 16]}

and in intrinsics form, as :func:`write_camera_json` writes it::

    {"type": "perspective", "fx": 415.69219381653056, "fy": 415.69219381653056,
     "cx": 336.0, "cy": 256.0, "width": 672, "height": 512, "guard": [16, 16],
     "depth": "linear"}
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .. import validation as V
from ..constants import CAMERA_MATCH_TOL, RIGID_ATOL
from ..camera import Camera, OrthographicCamera, PerspectiveCamera, camera_from_projection, \
    look_at
from .atomic import atomic_write_text
from .jsonfile import read_json
from .schema import Field, Form, check_fields, pick_form

__all__ = ["DEPTH_KINDS", "CAMERA_FIELDS", "CAMERA_FORMS", "read_camera_json",
           "parse_camera", "write_camera_json"]

DEPTH_KINDS = ("linear", "ray_length", "gl_window", "ndc")
SENSOR_FITS = ("auto", "horizontal", "vertical")

_POS = dict(lo=0.0, lo_open=True)
_ANGLE = dict(lo=0.0, lo_open=True, hi=180.0, hi_open=True)

CAMERA_FIELDS = {
    "type": Field("string", choices=("perspective", "orthographic")),
    "fx": Field("number", **_POS), "fy": Field("number", **_POS),
    "sx": Field("number", **_POS), "sy": Field("number", **_POS),
    "cx": Field("number"), "cy": Field("number"),
    "K": Field("matrix", shape=(3, 3)),
    "pixel_center": Field("number", choices=(0.0, 0.5)),
    "vfov_deg": Field("number", **_ANGLE), "hfov_deg": Field("number", **_ANGLE),
    "lens_mm": Field("number", **_POS),
    "sensor_width_mm": Field("number", **_POS), "sensor_height_mm": Field("number", **_POS),
    "sensor_fit": Field("string", choices=SENSOR_FITS),
    "shift_x": Field("number"), "shift_y": Field("number"),
    "view_height": Field("number", **_POS), "ortho_scale": Field("number", **_POS),
    "projection": Field("matrix", shape=(4, 4)),
    "width": Field("integer", lo=1), "height": Field("integer", lo=1),
    "guard": Field("integers", n=2, lo=0), "guard_fraction": Field("number", lo=0.0),
    "depth": Field("string", choices=DEPTH_KINDS),
    "background": Field("number"),
    "depth_scale": Field("number", **_POS),
    "eye": Field("vector"), "target": Field("vector"), "up": Field("vector"),
    "camera_to_world": Field("matrix", shape=(4, 4)),
    "world_to_view": Field("matrix", shape=(4, 4)),
}

_LENS_KEYS = ("lens_mm", "sensor_width_mm", "sensor_height_mm", "sensor_fit", "shift_x",
              "shift_y")
CAMERA_FORMS = (
    Form("intrinsics", ("fx", "fy"), ("fx", "fy", "cx", "cy", "pixel_center"), ("fx", "fy"),
         "perspective"),
    Form("K matrix", ("K",), ("K", "pixel_center"), ("K",), "perspective"),
    Form("field of view", ("vfov_deg", "hfov_deg"), ("vfov_deg", "hfov_deg"),
         ("width", "height"), "perspective"),
    Form("lens", ("lens_mm",), _LENS_KEYS, ("lens_mm", "sensor_width_mm", "width", "height"),
         "perspective"),
    Form("projection", ("projection",), ("projection",), ("projection", "width", "height")),
    Form("orthographic intrinsics", ("sx", "sy"), ("sx", "sy", "cx", "cy", "pixel_center"),
         ("sx", "sy"), "orthographic"),
    Form("extent", ("view_height", "ortho_scale"), ("view_height", "ortho_scale"),
         ("width", "height"), "orthographic"),
)
_INNER_FORMS = ("field of view", "lens", "extent")


def read_camera_json(path, *, size=None) -> dict:
    """Read and validate a camera JSON file (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
    size : (int, int), optional
        Inner ``(width, height)`` for the field-of-view, lens and extent forms when the
        file gives none (a render's size).

    Returns
    -------
    dict
        As :func:`parse_camera`.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Invalid JSON or schema; the message names the file and the offending key.
    """
    spath = os.fspath(path)
    obj = read_json(path, "camera JSON")
    try:
        return parse_camera(obj, size=size)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"camera JSON {spath}: {exc}") from None


def parse_camera(obj, *, size=None) -> dict:
    """A camera from a parsed camera JSON object (a dict).

    Returns
    -------
    dict
        ``camera`` (:class:`~ssffao.camera.PerspectiveCamera` or
        :class:`~ssffao.camera.OrthographicCamera` of the whole buffer), ``gx``, ``gy``,
        ``size`` (``(W, H)`` of the whole buffer, the shape a depth image must have, or
        None), ``form`` (the form read, e.g. ``"lens"``), ``projection`` (4x4 ndarray or
        None), ``depth_kind``, ``background`` (float or None), ``view_matrix``
        (world-to-view 4x4 ndarray or None).
    """
    if not isinstance(obj, dict):
        hint = (" (a list of cameras is a camera path: give it to `ssffao bake --camera` "
                "with a mesh)" if isinstance(obj, list) else "")
        raise ValueError(f"a camera JSON is an object {{...}}, got {_kind(obj)}{hint}")
    v = check_fields(obj, CAMERA_FIELDS)
    ctype = v.get("type")
    forms = CAMERA_FORMS
    if ctype is not None:
        forms = tuple(f for f in CAMERA_FORMS if f.tag in (ctype, None))
        others = {k for f in CAMERA_FORMS if f not in forms for k in f.keys}
        mine = {k for f in forms for k in f.keys}
        wrong = [k for k in v if k in others and k not in mine]
        if wrong:
            other = "orthographic" if ctype == "perspective" else "perspective"
            raise ValueError(f"key {wrong[0]!r} belongs to {other} cameras, but 'type' is "
                             f"{ctype!r}")
    form = pick_form(v, forms)
    inner = form.name in _INNER_FORMS
    if inner and size is not None:
        v.setdefault("width", V.integer(size[0], "width", lo=1))
        v.setdefault("height", V.integer(size[1], "height", lo=1))
    for k in form.required:
        if k not in v:
            raise ValueError(f"missing key {k!r} (the {form.name} form needs "
                             f"{', '.join(form.required)})")
    has_w, has_h = "width" in v, "height" in v
    if has_w != has_h:
        raise ValueError(f"missing key {'height' if has_w else 'width'!r} (width and height "
                         "come together)")
    width, height = v.get("width"), v.get("height")

    if "guard" in v and "guard_fraction" in v:
        raise ValueError("conflicting keys 'guard' and 'guard_fraction'; give at most one")
    gx, gy = v.get("guard", (0, 0))
    if "guard_fraction" in v:
        f = v["guard_fraction"]
        if width is None:
            raise ValueError("key 'guard_fraction' needs 'width' and 'height'")
        if inner:
            gx, gy = math.floor(f * width + 0.5), math.floor(f * height + 0.5)
        else:
            gx = math.floor(f * width / (1 + 2 * f) + 0.5)
            gy = math.floor(f * height / (1 + 2 * f) + 0.5)

    camera, projection = _camera(form.name, v, width, height, gx, gy)
    if ctype is not None and form.name == "projection":
        kind = "perspective" if camera.is_perspective else "orthographic"
        if kind != ctype:
            raise ValueError(f"key 'projection' is an {kind} matrix, but 'type' is {ctype!r}")

    size_out = None
    if width is not None:
        size_out = (width + 2 * gx, height + 2 * gy) if inner else (width, height)
        if 2 * gx >= size_out[0] or 2 * gy >= size_out[1]:
            raise ValueError(f"guard band gx={gx}, gy={gy} leaves no inner pixels in a "
                             f"{size_out[0]} x {size_out[1]} buffer")
    depth_kind = v.get("depth", "linear")
    if depth_kind in ("gl_window", "ndc") and projection is None:
        raise ValueError(f"key 'depth' = {depth_kind!r} needs the 'projection' camera form "
                         "(the matrix decodes the depth)")
    if "depth_scale" in v and depth_kind in ("gl_window", "ndc"):
        raise ValueError(f"key 'depth_scale' applies to 'linear' and 'ray_length' depth, not "
                         f"{depth_kind!r} (the projection decodes it)")
    return {"camera": camera, "gx": int(gx), "gy": int(gy), "size": size_out,
            "form": form.name, "projection": projection, "depth_kind": depth_kind,
            "background": v.get("background"), "view_matrix": _view_matrix(v),
            "depth_scale": v.get("depth_scale")}


def _camera(form, v, width, height, gx, gy):
    """``(camera of the whole buffer, projection matrix or None)`` of one form."""
    half = 0.5 - v.get("pixel_center", 0.5)  # to ssffao's pixel centres at c + 0.5
    if form in ("intrinsics", "orthographic intrinsics"):
        cx, cy = v.get("cx"), v.get("cy")
        if (cx is None or cy is None) and width is None:
            raise ValueError(f"missing key {'cx' if cx is None else 'cy'!r} (needed without "
                             "'width' and 'height')")
        cx = width / 2 if cx is None else cx + half
        cy = height / 2 if cy is None else cy + half
        if form == "intrinsics":
            return PerspectiveCamera(v["fx"], v["fy"], cx, cy), None
        return OrthographicCamera(v["sx"], v["sy"], cx, cy), None
    if form == "K matrix":
        k = v["K"]
        if not (np.array_equal(k[2], [0, 0, 1]) and k[1, 0] == 0):
            raise ValueError(f"key 'K' must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got "
                             f"{k.tolist()}")
        if k[0, 1] != 0:
            raise ValueError(f"key 'K' has skew {k[0, 1]:g}: skewed pixels are not supported")
        if not (k[0, 0] > 0 and k[1, 1] > 0):
            raise ValueError("key 'K' must have positive focal lengths (K[0][0], K[1][1]), "
                             f"got {k[0, 0]:g}, {k[1, 1]:g}")
        return PerspectiveCamera(k[0, 0], k[1, 1], k[0, 2] + half, k[1, 2] + half), None
    if form == "field of view":
        vfov, hfov = v.get("vfov_deg"), v.get("hfov_deg")
        if vfov is None:  # horizontal only: square pixels
            fx = (width / 2) / math.tan(math.radians(hfov) / 2)
            return PerspectiveCamera(fx, fx, width / 2 + gx, height / 2 + gy), None
        return PerspectiveCamera.from_fov(vfov, width, height, gx=gx, gy=gy,
                                          hfov_deg=hfov), None
    if form == "lens":
        fit = v.get("sensor_fit", "auto")
        if fit == "auto":
            fit = "horizontal" if width >= height else "vertical"
            sensor = v["sensor_width_mm"]  # Blender: the width spans the larger side
        elif fit == "horizontal":
            sensor = v["sensor_width_mm"]
        else:
            if "sensor_height_mm" not in v:
                raise ValueError("missing key 'sensor_height_mm' (needed with sensor_fit "
                                 "'vertical')")
            sensor = v["sensor_height_mm"]
        span = width if fit == "horizontal" else height
        f = v["lens_mm"] / sensor * span
        cx = width / 2 + gx - v.get("shift_x", 0.0) * span
        cy = height / 2 + gy + v.get("shift_y", 0.0) * span
        return PerspectiveCamera(f, f, cx, cy), None
    if form == "extent":
        if "view_height" in v and "ortho_scale" in v:
            raise ValueError("conflicting keys 'view_height' and 'ortho_scale'; give one")
        extent = v.get("view_height")
        if extent is None:
            extent = v["ortho_scale"] * height / max(width, height)
        return OrthographicCamera.from_extent(extent, width, height, gx=gx, gy=gy), None
    p = v["projection"]
    try:
        return camera_from_projection(p, width, height), p
    except (ValueError, TypeError) as exc:
        raise ValueError(f"key 'projection': {exc}") from None


def _rigid(m, key):
    r = m[:3, :3]
    if not (np.allclose(m[3], [0, 0, 0, 1]) and np.allclose(r @ r.T, np.eye(3), atol=RIGID_ATOL)
            and np.linalg.det(r) > 0):
        raise ValueError(f"key {key!r} must be a rigid transform (a rotation and a "
                         "translation, last row 0 0 0 1; scale the scene, not the camera)")
    return m


def _view_matrix(v):
    given = [k for k in ("eye", "camera_to_world", "world_to_view") if k in v]
    if "target" in v and "eye" not in v:
        raise ValueError("missing key 'eye' (needed with 'target')")
    if "up" in v and "eye" not in v:
        raise ValueError("key 'up' goes with 'eye' and 'target'")
    if len(given) > 1:
        raise ValueError(f"conflicting keys {given[0]!r} and {given[1]!r}: give the camera's "
                         "placement once")
    if not given:
        return None
    if given[0] == "eye":
        if "target" not in v:
            raise ValueError("missing key 'target' (needed with 'eye')")
        try:
            return look_at(v["eye"], v["target"], v.get("up", (0.0, 1.0, 0.0)))
        except ValueError as exc:
            raise ValueError(f"keys 'eye', 'target', 'up': {exc}") from None
    if given[0] == "camera_to_world":
        return np.linalg.inv(_rigid(v["camera_to_world"], "camera_to_world"))
    return _rigid(v["world_to_view"], "world_to_view")


def _kind(obj):
    if isinstance(obj, list):
        return "a list"
    return "null" if obj is None else f"a {type(obj).__name__}"


def write_camera_json(path, camera: Camera, *, gx: int = 0, gy: int = 0, size=None,
                      projection=None, depth_kind: str = "linear",
                      background: float | None = None) -> None:
    """Write a camera JSON file atomically (read back by :func:`read_camera_json`).

    Without ``projection`` the intrinsics form is written; with it the projection form
    (``camera`` must then match the matrix).

    Parameters
    ----------
    path : str or os.PathLike
    camera : PerspectiveCamera or OrthographicCamera
        Intrinsics of the whole buffer, guard band included.
    gx, gy : int
        Guard band per side.
    size : (W, H), optional
        Whole-buffer size (needed with ``projection``).
    projection : array_like of shape (4, 4), optional
        OpenGL-style projection matrix (needed for ``depth_kind`` ``"gl_window"`` or
        ``"ndc"``).
    depth_kind : {"linear", "ray_length", "gl_window", "ndc"}
    background : float, optional
        Stored depth value that marks sky.
    """
    spath = os.fspath(path)
    where = f"cannot write camera JSON {spath}"
    if not isinstance(camera, Camera):
        raise TypeError(f"{where}: camera must be a PerspectiveCamera or OrthographicCamera, "
                        f"got {type(camera).__name__}")
    try:
        gx, gy = V.integer(gx, "gx"), V.integer(gy, "gy")
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    obj = {"type": "perspective" if camera.is_perspective else "orthographic"}
    if projection is not None:
        p = np.asarray(projection, dtype=np.float64)
        if p.shape != (4, 4) or not np.all(np.isfinite(p)):
            raise ValueError(f"{where}: projection must be a finite 4x4 matrix, got shape "
                             f"{p.shape}")
        if size is None:
            raise ValueError(f"{where}: projection needs size=(W, H)")
        obj["projection"] = [float(x) for x in p.ravel()]
    else:
        obj.update({k: float(x) for k, x in camera.to_dict().items()})
    if size is not None:
        try:
            w, h = size
            obj["width"], obj["height"] = V.integer(w, "width"), V.integer(h, "height")
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: size must be (W, H) integers, got {size!r} "
                             f"({exc})") from None
    obj["guard"] = [gx, gy]
    obj["depth"] = depth_kind
    if background is not None:
        obj["background"] = float(background)
    try:
        result = parse_camera(json.loads(json.dumps(obj)))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None
    if projection is not None:
        got, want = result["camera"], camera
        if type(got) is not type(want) or not all(
                math.isclose(a, b, rel_tol=CAMERA_MATCH_TOL, abs_tol=CAMERA_MATCH_TOL)
                for a, b in zip(got.to_dict().values(), want.to_dict().values())):
            raise ValueError(f"{where}: camera {want} does not match the projection matrix "
                             f"(which gives {got})")
    atomic_write_text(path, json.dumps(obj, indent=2) + "\n")
