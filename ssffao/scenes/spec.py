"""A scene: a mesh with a camera and an AO radius that gives clearly visible occlusion."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SceneSpec"]


@dataclass(frozen=True)
class SceneSpec:
    """A mesh (world space, Y-up) with the camera it is meant to be seen from.

    Attributes
    ----------
    name : str
    mesh : trimesh.Trimesh
    eye, target, up : tuple of 3 floats
        Camera placement (world space).
    vfov_deg : float
        Vertical field of view of the *inner* image.
    radius : float
        AO radius R in the scene's units.
    description : str
    """

    name: str
    mesh: object
    eye: tuple
    target: tuple
    vfov_deg: float
    radius: float
    up: tuple = (0.0, 1.0, 0.0)
    description: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("eye", "target", "up"):
            a = np.asarray(getattr(self, name), float)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise ValueError(f"scene {self.name!r}: {name} must be 3 finite numbers")
            object.__setattr__(self, name, tuple(float(x) for x in a))
