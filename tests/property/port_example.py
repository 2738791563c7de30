"""Run the property kit against a port behind a subprocess (an example, small enough to
copy; ``tests/property/test_port_example.py`` runs it so that it keeps working).

    python tests/property/port_example.py                   # the stand-in port
    python tests/property/port_example.py ./my_port --gpu   # your executable and its flags

The port is a program called as ``COMMAND GBUFFER.npz SETTINGS.json OUT.npy``: it reads a
G-buffer and the settings and writes the obscurance ``A`` of the inner image
(``port_stand_in.py`` documents the three files and plays the port by default).
:func:`subprocess_ao` wraps such a program as the callable ``ao_fn(gbuffer, settings) ->
A`` that every ``check_*`` of :mod:`ssffao.testing` takes; :func:`main` runs a few checks
on tiny buffers, one line per check, and exits 1 when one fails.
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, Phase, assume, given, settings as hsettings

from ssffao import testing as T
from ssffao.camera import PerspectiveCamera
from ssffao.gbuffer import GBuffer, save_gbuffer
from ssffao.settings import Settings

STAND_IN = [sys.executable, str(Path(__file__).with_name("port_stand_in.py"))]

# the agreement asked of the port against the NumPy reference: float64's; a float32 port
# measures its own (docs/ALGORITHM.md, "Precision")
ATOL = T.AO_ATOL


def subprocess_ao(command, *, timeout=300):
    """``ao_fn(gbuffer, settings)`` that runs ``command GBUFFER.npz SETTINGS.json OUT.npy``
    in a fresh temporary folder and returns the ``.npy`` it wrote. A program that exits
    with an error raises :class:`RuntimeError` with its stderr."""
    command = [str(c) for c in command]

    def ao(gbuffer, settings):
        with tempfile.TemporaryDirectory() as tmp:
            g, s, out = (Path(tmp) / name for name in ("gbuffer.npz", "settings.json",
                                                       "ao.npy"))
            save_gbuffer(g, gbuffer)
            s.write_text(json.dumps(settings.to_dict()))
            run = subprocess.run([*command, str(g), str(s), str(out)], capture_output=True,
                                 text=True, timeout=timeout)
            if run.returncode != 0:
                err = run.stderr.strip().splitlines() or ["(no message)"]
                raise RuntimeError(f"{' '.join(command)} exited with status {run.returncode}: "
                                   + "\n".join([err[-1], *err[-40:-1]]))
            return np.load(out)

    ao.__name__ = "subprocess_ao"
    return ao


def _scenes():
    cam = PerspectiveCamera(16.0, 16.0, 8.0, 8.0)
    n = np.array([0.3, -0.2, 1.0])
    plane = GBuffer(T.plane_depth(cam, (16, 16), n / np.linalg.norm(n), 0.8), cam, 2, 2)
    depth = np.full((16, 16), 0.8)
    depth[5:11, 5:11] = 0.6                       # a box on a floor
    box = GBuffer(depth, cam, 2, 2)
    s = Settings(directions=8, b0=2, near_radius=8.0, radius=0.3)
    return plane, box, s


def matches_reference(port, *, examples=2):
    """Hypothesis: the port equals the NumPy reference within :data:`ATOL` on random tiny
    G-buffers and settings (``examples`` draws, derandomized), counting only draws whose
    reference has some occlusion (an all-zero answer would pass a port that returns 0)."""
    reference = T.reference_ao("ssffao")

    # no shrinking: every call starts a process (add Phase.shrink for a smaller failing
    # buffer, at the cost of many more calls)
    @hsettings(max_examples=examples, deadline=None, database=None, derandomize=True,
               phases=(Phase.explicit, Phase.generate), suppress_health_check=list(HealthCheck))
    @given(case=T.ao_cases(gbuffer_kwargs={"inner": (12, 16), "guard": (0, 2)}))
    def prop(case):
        g, s = case
        expected = reference(g, s)
        assume(expected.max() > 1e-3)
        T.check_close(port(g, s), expected, atol=ATOL, what="AO vs the NumPy reference")

    prop()


def checks(port):
    """``(name, check)`` pairs; each check raises :class:`AssertionError` when the port
    fails it."""
    plane, box, s = _scenes()
    dense = T.reference_ao("dense")
    return [
        ("a plane is unoccluded", lambda: T.check_plane_unoccluded(
            port, plane, s, tol=T.PLANE_TOLERANCE["ssffao", 1])),
        # the midpoint rule: the closed form would not see a wrong quadrature integrand
        ("the step profile's exact answer", lambda: T.check_step_profile(
            port, piece_integral="midpoint")),
        ("with unit bins, the dense estimator", lambda: T.check_unit_bins(port, dense, box, s)),
        ("the NumPy reference on random buffers", lambda: matches_reference(port)),
    ]


def main(argv=None):
    command = (sys.argv[1:] if argv is None else list(argv)) or STAND_IN
    port = subprocess_ao(command)
    failed = 0
    for name, check in checks(port):
        try:
            check()
        except (AssertionError, RuntimeError) as exc:
            failed += 1
            print(f"FAIL {name}: {str(exc).strip().splitlines()[0]}", flush=True)
        else:
            print(f"ok   {name}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
