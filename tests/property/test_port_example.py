"""The example of a port behind a subprocess (``port_example.py``) keeps working: with the
stand-in port every check passes, a port that returns 0 everywhere fails every check with a
positive answer (and passes the plane's), and a port that exits with an error is reported
with its message."""

import sys

import numpy as np
import pytest

import port_example

ZERO_PORT = """\
import sys
import numpy as np
z = np.load(sys.argv[1])
h, w = z["depth"].shape
np.save(sys.argv[3], np.zeros((h - 2 * int(z["gy"]), w - 2 * int(z["gx"]))))
"""

CHECKS = ["a plane is unoccluded", "the step profile's exact answer",
          "with unit bins, the dense estimator", "the NumPy reference on random buffers"]


def _run_example(capsys, *command):
    rc = port_example.main(list(command))
    status = {}
    for line in capsys.readouterr().out.splitlines():
        word, rest = line.split(" ", 1)
        status[rest.strip().split(":")[0]] = word
    return rc, status


def test_the_stand_in_port_passes_every_check(capsys):
    rc, status = _run_example(capsys)
    assert rc == 0 and status == dict.fromkeys(CHECKS, "ok"), status


def test_a_port_that_returns_zero_fails_the_known_answers(tmp_path, capsys):
    zero = tmp_path / "zero_port.py"
    zero.write_text(ZERO_PORT)
    rc, status = _run_example(capsys, sys.executable, str(zero))
    assert rc == 1
    assert status == {CHECKS[0]: "ok", **dict.fromkeys(CHECKS[1:], "FAIL")}


def test_a_port_that_exits_with_an_error_is_reported():
    from ssffao.testing import step_profile
    g, s = step_profile(size=8, column=5)
    crash = port_example.subprocess_ao(
        [sys.executable, "-c", "import sys; sys.exit('no device found')"])
    with pytest.raises(RuntimeError, match="exited with status 1: no device found"):
        crash(g, s)
    echo = port_example.subprocess_ao(
        [sys.executable, "-c", "import sys, numpy as np; "
                               "np.save(sys.argv[3], np.full((8, 8), 0.25))"])
    np.testing.assert_array_equal(echo(g, s), np.full((8, 8), 0.25))
