"""A job compiles each kernel once: one signature per Numba dispatcher.

A second signature of a kernel is a second compilation on the first run (seconds to
tens of seconds each): a float32 or non-contiguous array, an int32 index array or a
literal argument reaching a kernel. Each check runs in a fresh process, because
dispatchers keep the signatures of everything the process ran before.
"""

import json
import subprocess
import sys

import pytest

_PROBE = r"""
import json, sys
import numba
import ssffao
from ssffao.settings import Settings
from ssffao.fast import combine

methods = sys.argv[1].split(",")
g = ssffao.demo_gbuffer(size=(32, 18))
for method in methods:
    ssffao.compute_ao(g, method=method, directions=4)
seen = {}
for name, mod in list(sys.modules.items()):
    if not (name.startswith("ssffao.fast") or name == "ssffao.falloff"):
        continue
    for attr, obj in vars(mod).items():
        if isinstance(obj, numba.core.dispatcher.Dispatcher) and obj.signatures:
            seen[f"{obj.py_func.__module__}.{obj.py_func.__name__}"] = [
                str(s) for s in obj.signatures]
print(json.dumps(seen))
"""


def _signatures(methods):
    out = subprocess.run([sys.executable, "-c", _PROBE, ",".join(methods)], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_the_default_job_compiles_each_kernel_with_one_signature():
    seen = _signatures(["ssffao"])
    assert "ssffao.fast.combine._sample_orientation" in seen
    several = {k: v for k, v in seen.items() if len(v) != 1}
    assert not several, f"kernels with several signatures after one job: {several}"


@pytest.mark.slow
def test_every_method_adds_only_its_own_sampling_kernel():
    # the sampling kernel is specialised per far field (ours, point samples, none) and
    # the raise on its constant clip flag (proxy bins clip, point samples do not; the
    # raise is seen only where this process compiled it, not loaded its callers);
    # every other kernel serves all four methods with one signature
    seen = _signatures(["ssffao", "mipmap", "sparse", "dense"])
    assert len(seen.pop("ssffao.fast.combine._sample_orientation")) == 3
    assert len(seen.pop("ssffao.fast.slices.raise_interval", [])) <= 2
    several = {k: v for k, v in seen.items() if len(v) != 1}
    assert not several, f"kernels with several signatures after four methods: {several}"
