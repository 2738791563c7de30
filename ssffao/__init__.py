"""ssffao: Screen-Space Far-Field Ambient Obscurance (Timonen, HPG 2013).

A readable NumPy reference of every stage (:mod:`ssffao.reference`) beside Numba-parallel
CPU versions (:mod:`ssffao.fast`), ray-traced references, metrics and batch tools.

>>> import ssffao                                                  # doctest: +SKIP
>>> g = ssffao.load_gbuffer("frame.npz")                           # doctest: +SKIP
>>> ao = ssffao.ambient_occlusion(g)                               # doctest: +SKIP
>>> ao = ssffao.ambient_occlusion(depth, camera="camera.json")     # doctest: +SKIP
>>> g = ssffao.render("scene.obj", eye=(5, 2, 5), target=(0, 0, 0), vfov=60,
...                   size=(320, 180))                             # doctest: +SKIP
"""

__version__ = "0.1.0"

from . import _jitcache

_jitcache.configure()

from .api import AOResult, GuardBandWarning, ambient_occlusion, compute_ao, default_radius, \
    render
from .camera import (OrthographicCamera, PerspectiveCamera, camera_from_projection,
                     linear_depth_from_ndc, linear_depth_from_ray_length,
                     linear_depth_from_window)
from .falloff import FALLOFF_NAMES, Falloff, make_falloff
from .gbuffer import GBuffer, load_gbuffer, normals_from_depth, save_gbuffer
from .settings import METHODS, Settings

__all__ = [
    "__version__", "AOResult", "ambient_occlusion", "compute_ao", "default_radius", "render",
    "GuardBandWarning", "OrthographicCamera",
    "PerspectiveCamera", "camera_from_projection", "linear_depth_from_ndc",
    "linear_depth_from_ray_length", "linear_depth_from_window", "FALLOFF_NAMES", "Falloff",
    "make_falloff", "GBuffer", "load_gbuffer", "normals_from_depth", "save_gbuffer", "METHODS",
    "Settings", "demo_gbuffer",
]


def demo_gbuffer(size=(320, 180), scene: str = "courtyard", guard: float = 0.1) -> GBuffer:
    """A G-buffer of a built-in procedural scene (no files needed)."""
    from .scenes.procedural import procedural_scene
    from .scenes.render import render_scene
    return render_scene(procedural_scene(scene), size=size, guard=guard)
