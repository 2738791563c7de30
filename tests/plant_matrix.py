"""Which check of the kit catches which planted porting bug (the columns of
docs/ALGORITHM.md 13's table but the golden one, which ``tests/test_golden.py`` asserts);
not a test.

    python tests/plant_matrix.py

Plants each bug of ``plants.PLANTS`` in the NumPy reference, runs every check on small
fixed scenes and prints a Markdown table: a cell lists one result per scene.

* plane: ``check_plane_unoccluded`` (ssffao, one view, tolerance ``PLANE_TOLERANCE``) on
  the golden ``plane`` case (perspective) and an orthographic plane, near field 8 px;
* scale: ``check_scale_invariance`` (ssffao, factor 3) on the golden ``step`` and
  ``ortho_bumps`` cases;
* monotone: ``check_monotone_heightfield`` (``F = 1``, the box and a patch of the
  ``step`` case raised) for the dense estimator and ssffao;
* transpose: ``check_transpose`` of the dense estimator on the ``step`` case;
* step: ``check_step_profile`` at its defaults (the rational falloff in closed form),
  with the midpoint rule, and with the smoothstep falloff;
* unit bins: ``check_unit_bins`` on the ``step`` and ``ortho_bumps`` cases.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from plants import PLANTS, plant  # noqa: E402
from ssffao import GBuffer, testing as T  # noqa: E402
from ssffao.camera import OrthographicCamera  # noqa: E402
from ssffao.porting import golden as G  # noqa: E402

SSFFAO, DENSE = T.reference_ao("ssffao"), T.reference_ao("dense")


def _scenes():
    g_plane, s_plane = G.case_inputs("plane")
    s_plane = s_plane.replace(near_radius=8.0)
    cam = OrthographicCamera(0.05, 0.05, 9.0, 9.0)
    n = np.array([0.3, 0.2, 1.0])
    g_ortho = GBuffer(T.plane_depth(cam, (18, 18), n / np.linalg.norm(n), 0.75), cam, 2, 2)
    step = G.case_inputs("step")
    raised = step[0].depth.copy()
    raised[4:9, 11:16] *= 0.85
    raised[12:15, 3:7] *= 0.9
    return {"planes": [(g_plane, s_plane), (g_ortho, s_plane)],
            "scenes": [step, G.case_inputs("ortho_bumps")], "step": step, "raised": raised}


def _result(check):
    try:
        check()
    except AssertionError:
        return "**caught**"
    return "pass"


def row(sc):
    g, s = sc["step"]
    unit = T.unit_falloff_settings(s, g)
    cells = [
        [_result(lambda: T.check_plane_unoccluded(SSFFAO, gp, sp,
                                                  tol=T.PLANE_TOLERANCE["ssffao", 1]))
         for gp, sp in sc["planes"]],
        [_result(lambda: T.check_scale_invariance(SSFFAO, gs, ss, 3.0))
         for gs, ss in sc["scenes"]],
        [_result(lambda: T.check_monotone_heightfield(fn, g, unit, sc["raised"]))
         for fn in (DENSE, SSFFAO)],
        [_result(lambda: T.check_transpose(DENSE, g, s))],
        [_result(lambda: T.check_step_profile(SSFFAO, **kw))
         for kw in ({}, {"piece_integral": "midpoint"}, {"falloff": "smoothstep"})],
        [_result(lambda: T.check_unit_bins(SSFFAO, DENSE, gs, ss)) for gs, ss in sc["scenes"]],
    ]
    return [" / ".join(c) for c in cells]


def main():
    sc = _scenes()
    print("| planted bug | plane | scale | monotone | transpose | step | unit bins |")
    print("|---|---|---|---|---|---|---|")
    for bug, (sites, _) in PLANTS.items():
        with pytest.MonkeyPatch.context() as mp:
            for site in sites:
                plant(mp, *site)
            print(f"| {bug} | " + " | ".join(row(sc)) + " |", flush=True)


if __name__ == "__main__":
    main()
