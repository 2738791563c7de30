"""Camera paths and orbits of mesh frames.

A camera path is a JSON list of cameras, each
``{"eye": [x, y, z], "target": [x, y, z], "up"?: [x, y, z], "vfov_deg"?: v}``
(``up`` defaults to ``[0, 1, 0]``, ``vfov_deg`` to the scene's or 60), or an orbit
``{"orbit": {"target": [..], "radius": r, "height": h, "frames": n, "vfov_deg"?: v,
"start_deg"?: a, "up"?: [..]}}``: frame ``i`` looks at ``target`` from
``target + (r cos t, h, r sin t)``, ``t = a + 360 i / n`` degrees.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import validation as V
from ..io.jsonfile import read_json
from ..io.schema import Field, check_fields

__all__ = ["read_camera_path", "orbit_cameras", "DEFAULT_VFOV", "DEFAULT_UP"]

DEFAULT_VFOV = 60.0
DEFAULT_UP = (0.0, 1.0, 0.0)


# -- camera paths ---------------------------------------------------------------------

def _vec3(value, what):
    return V.vector(value, what, 3)


def _vfov(value, what):
    return V.positive(value, what, hi=180.0, hi_open=True)


_VECTOR = Field("vector", n=3)
_ANGLE = Field("number", lo=0.0, lo_open=True, hi=180.0, hi_open=True)
#: the keys of one camera of a path, and of an orbit (:mod:`ssffao.io.schema` fields)
CAMERA_FIELDS = {"eye": _VECTOR, "target": _VECTOR, "up": _VECTOR, "vfov_deg": _ANGLE}
ORBIT_FIELDS = {"target": _VECTOR, "radius": Field("number", lo=0.0, lo_open=True),
                "height": Field("number"), "frames": Field("integer", lo=1),
                "vfov_deg": _ANGLE, "start_deg": Field("number"), "up": _VECTOR}


def _checked(obj: dict, fields: dict, what: str) -> dict:
    """``obj``'s values parsed by ``fields`` (unknown keys are an error, ``_``-prefixed
    ones comments), the message prefixed by ``what``. Vectors may be any sequence here:
    the command line and a scene's defaults give tuples."""
    obj = {k: list(v) if isinstance(v, (tuple, np.ndarray)) else v for k, v in obj.items()}
    try:
        return check_fields(obj, fields)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None


def orbit_cameras(orbit: dict, *, defaults: dict | None = None) -> list[dict]:
    """Cameras of an orbit around a target.

    Parameters
    ----------
    orbit : dict
        ``frames`` (n >= 1), ``target`` (3 numbers), ``radius`` (> 0), optional
        ``height`` (0), ``vfov_deg`` (60), ``start_deg`` (0) and ``up`` ([0, 1, 0]).
        Frame ``i`` looks at the target from ``target + (r cos t, h, r sin t)`` with
        ``t = start_deg + 360 i / n`` degrees.
    defaults : dict, optional
        Values for keys ``orbit`` leaves out (or sets to ``None``), e.g. from a scene's
        own camera.

    Returns
    -------
    list of dict
        ``{"eye", "target", "up", "vfov_deg"}`` per frame.
    """
    if not isinstance(orbit, dict):
        raise ValueError(f"orbit must be a JSON object, got {type(orbit).__name__}")
    given = {k: v for k, v in orbit.items() if v is not None}
    _checked(given, ORBIT_FIELDS, "orbit")
    o = {"height": 0.0, "vfov_deg": DEFAULT_VFOV, "start_deg": 0.0, "up": DEFAULT_UP}
    o.update({k: v for k, v in (defaults or {}).items() if k in ORBIT_FIELDS})
    o.update(given)
    flags = {"frames": "--orbit-frames N", "target": "--target X,Y,Z",
             "radius": "--orbit-radius R"}
    missing = [k for k in ("frames", "target", "radius") if k not in o]
    if missing:
        raise ValueError(f"orbit: missing {', '.join(map(repr, missing))} (on the command "
                         f"line {', '.join(flags[k] for k in missing)}; only a scene:NAME or "
                         "shared:NAME orbit has defaults for the target and radius)")
    o = _checked(o, ORBIT_FIELDS, "orbit")
    n, target, radius, height = o["frames"], o["target"], o["radius"], o["height"]
    vfov, start, up = o["vfov_deg"], o["start_deg"], o["up"]
    cams = []
    for i in range(n):
        t = math.radians(start + 360.0 * i / n)
        eye = (target[0] + radius * math.cos(t), target[1] + height,
               target[2] + radius * math.sin(t))
        cams.append({"eye": eye, "target": target, "up": up, "vfov_deg": vfov})
    return cams


def read_camera_path(path_or_obj, *, defaults: dict | None = None) -> list[dict]:
    """Cameras of a camera path: a JSON list of cameras, an ``{"orbit": {...}}``, or one
    camera ``{"eye", "target", "up"?, "vfov_deg"?}`` (one frame).

    Parameters
    ----------
    path_or_obj : str, os.PathLike, list or dict
        A JSON file, or its parsed content.
    defaults : dict, optional
        ``vfov_deg`` (and for an orbit: any orbit key) to use where the path gives none.

    Returns
    -------
    list of dict
        ``{"eye", "target", "up", "vfov_deg"}`` per frame.

    Raises
    ------
    ValueError
        A malformed path; the message names the file, the camera and the key.
    """
    where = "camera path"
    obj = path_or_obj
    if isinstance(path_or_obj, (str, os.PathLike)):
        where = f"camera path {os.fspath(path_or_obj)}"
        obj = read_json(path_or_obj, "camera path")
    defaults = dict(defaults or {})
    try:
        if _is_one_camera(obj):
            obj = [obj]                              # one camera: a path of one frame
        if isinstance(obj, dict):
            if "orbit" not in obj:
                raise ValueError("a camera path is a list of cameras, {\"orbit\": {...}} or "
                                 "one camera {\"eye\": ..., \"target\": ...}")
            extra = sorted(k for k in obj if k != "orbit" and not k.startswith("_"))
            if extra:
                raise ValueError(f"unknown key(s) {', '.join(map(repr, extra))} beside 'orbit'")
            return orbit_cameras(obj["orbit"], defaults=defaults)
        if not isinstance(obj, list) or not obj:
            raise ValueError("a camera path is a non-empty list of cameras or "
                             "{\"orbit\": {...}}")
        cams = []
        for i, c in enumerate(obj):
            if not isinstance(c, dict):
                raise ValueError(f"camera {i} must be an object, got {type(c).__name__}")
            given = _checked(c, CAMERA_FIELDS, f"camera {i}")
            for key in ("eye", "target"):
                if key not in given:
                    raise ValueError(f"camera {i}: missing {key!r}")
            view = _checked({"up": given.get("up", defaults.get("up", DEFAULT_UP)),
                             "vfov_deg": given.get("vfov_deg",
                                                   defaults.get("vfov_deg", DEFAULT_VFOV))},
                            CAMERA_FIELDS, f"camera {i}")
            cam = {"eye": given["eye"], "target": given["target"], **view}
            if cam["eye"] == cam["target"]:
                raise ValueError(f"camera {i}: eye and target must differ")
            cams.append(cam)
        return cams
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


_ONE_CAMERA = {"eye", "target", "up", "vfov_deg"}


def _is_one_camera(obj) -> bool:
    """One mesh camera ``{"eye", "target", "up"?, "vfov_deg"?}`` and nothing else (a depth
    image's camera JSON may hold a look-at too, but always with its intrinsics)."""
    return (isinstance(obj, dict) and "eye" in obj and "target" in obj
            and {k for k in obj if not k.startswith("_")} <= _ONE_CAMERA)


def _is_camera_path(obj) -> bool:
    """A camera path for a mesh: a list of cameras, ``{"orbit": ...}``, or one camera
    (:func:`_is_one_camera`: a path of one frame)."""
    return isinstance(obj, list) or (isinstance(obj, dict) and "orbit" in obj) or (
        _is_one_camera(obj))


def _scene_defaults(spec) -> dict:
    """Orbit and path defaults from a scene's own camera (so orbit frame 0 is it); see
    :func:`_free_orbit` for the orbit a scene gets when none of its placement is given."""
    eye, target = np.asarray(spec.eye, float), np.asarray(spec.target, float)
    dx, dz = eye[0] - target[0], eye[2] - target[2]
    return {"target": tuple(target), "radius": float(math.hypot(dx, dz)) or 1.0,
            "height": float(eye[1] - target[1]),
            "start_deg": float(math.degrees(math.atan2(dz, dx))),
            "vfov_deg": float(spec.vfov_deg), "up": tuple(spec.up)}



#: Orbit keys that place the circle; a scene's default orbit is fitted only when the
#: orbit gives none of them.
ORBIT_PLACEMENT = ("target", "radius", "height")
_PATH_SAMPLES = 180     # points on the circle tested (chords within 0.02% of its radius)
_SHRINK = 0.9           # scale step of the search
_SMALLEST = 0.01        # give up below this fraction of the scene camera's orbit
_CLEAR_VIEW = 0.5       # the view ray must run this fraction of the way to the centre


def _free_orbit(mesh, eye, orbit: dict) -> dict:
    """``orbit`` (which passes through ``eye``) scaled about ``eye`` until it stays in free
    space and every camera on it looks at something.

    The orbit of a scene's own camera circles the scene's target at the camera's
    distance; in an interior (Sponza's atrium) that circle runs through the walls, and the
    cameras outside see nothing but a flat facade. Scaling the circle about ``eye`` by
    ``s`` keeps ``eye`` on it (frame 0 stays the scene's camera) and moves the centre to
    ``eye + s (target - eye)``. The largest ``s = 0.9^k`` is taken for which, at
    :data:`_PATH_SAMPLES` points of the circle, (1) the camera's path between
    consecutive points meets no triangle, and (2) the view ray toward the centre hits
    the mesh, and no nearer than :data:`_CLEAR_VIEW` of the way to the centre (no
    close-up of a column in front of the lens). A closed object seen from outside still
    shows its outside (the Cornell box from behind): only the shape of the free space is
    tested, not what the views hold.

    Returns the orbit's ``target``, ``radius`` and ``height`` (and the rest of ``orbit``
    unchanged). Raises ValueError when even ``s = 0.01`` does not fit.
    """
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    from ..scenes.render import mesh_arrays

    v, f = mesh_arrays(mesh)
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, v.astype(np.float32), f.astype(np.int32))
    eye = np.asarray(eye, np.float64)
    target = np.asarray(orbit["target"], np.float64)
    t = np.radians(orbit.get("start_deg", 0.0)
                   + 360.0 * np.arange(_PATH_SAMPLES + 1) / _PATH_SAMPLES)
    ring = np.stack([orbit["radius"] * np.cos(t), np.full_like(t, orbit.get("height", 0.0)),
                     orbit["radius"] * np.sin(t)], axis=-1)

    def first_hit(origins, ends):
        d = ends - origins
        length = np.linalg.norm(d, axis=1)
        hit = scene.run(origins.astype(np.float32),
                        (d / length[:, None]).astype(np.float32), query="DISTANCE")
        return np.asarray(hit, np.float64), length

    s = 1.0
    while s >= _SMALLEST:
        centre = eye + s * (target - eye)
        cams = centre + s * ring
        hit, length = first_hit(cams[:-1], cams[1:])
        if np.all(hit > length):
            hit, length = first_hit(cams[:-1], np.broadcast_to(centre, cams[:-1].shape))
            # a miss comes back as Embree's 1e36 (or inf)
            if np.all((hit >= _CLEAR_VIEW * length) & (hit < 1e30)):
                out = dict(orbit)
                out.update(target=tuple(float(x) for x in centre),
                           radius=s * orbit["radius"], height=s * orbit.get("height", 0.0))
                return out
        s *= _SHRINK
    raise ValueError("no orbit through the scene's camera stays in free space and sees the "
                     "scene; give the orbit's target and radius (--target, --orbit-radius)")


def _orbit_of(path_obj):
    """The orbit object of a camera path (a file or its content), or None (also for an
    unreadable file: :func:`read_camera_path` reports it)."""
    obj = path_obj
    if isinstance(path_obj, (str, os.PathLike)):
        try:
            obj = read_json(path_obj, "camera path")
        except (OSError, ValueError):
            return None
    if isinstance(obj, dict) and isinstance(obj.get("orbit"), dict):
        return obj["orbit"]
    return None
