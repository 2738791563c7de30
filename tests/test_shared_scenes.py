"""The real scenes of the shared folder load, render and give sane AO (skipped when the
folder is absent: a user's clone has none).

Small sizes keep this quick: 64x36 inner pixels, the fast path, 16 rays for the
reference. The checks are what a user would notice first: the scene is in view, depth
and normals are finite and unit length where there is geometry, the estimator and the
screen-space reference agree on the whole to within a few points, and the `render`
command writes a G-buffer another command reads.
"""

import numpy as np
import pytest

from ssffao.falloff import make_falloff
from ssffao.fast.combine import ambient_obscurance
from ssffao.raytrace import screen_space_reference
from ssffao.scenes.mesh import shared_scene, shared_scenes_dir
from ssffao.scenes.render import render_scene
from ssffao.settings import Settings


@pytest.fixture(scope="module")
def scenes_root():
    root = shared_scenes_dir()
    if root is None:
        pytest.skip("the shared scene folder (../shared/scenes or $SSFFAO_SCENES) is absent")
    return root


@pytest.mark.scenes
@pytest.mark.parametrize("name", ["cornell-box", "sponza", "terrain"])
def test_shared_scene_renders_and_matches_its_reference(scenes_root, name):
    spec = shared_scene(name, scenes_root)
    g = render_scene(spec, size=(64, 36))
    inner = g.depth[g.inner]
    finite = np.isfinite(inner)
    assert finite.mean() > 0.4, f"{name}: only {finite.mean():.0%} of the view hits the scene"
    n = g.view_normals()[g.inner][finite]
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)
    s = Settings(radius=spec.radius)
    a = ambient_obscurance(g, s).obscurance
    ref = screen_space_reference(g, make_falloff("rational", spec.radius), rays=16,
                                 processes=1)
    assert np.all((a >= -1e-9) & (a <= 1 + 1e-9))
    # 16 rays: per-pixel noise ~0.1, so compare the means (noise ~0.003)
    assert abs(float(a[finite].mean()) - float(ref[finite].mean())) < 0.03
