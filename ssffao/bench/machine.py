"""What the times were measured on: every output of the benchmark names the machine."""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path

import numpy as np


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def machine_info() -> dict:
    """What the times were measured on: processor, cores, Numba threads, versions, date
    and the load average (a loaded machine is a noisy one)."""
    import numba
    try:
        load = tuple(round(x, 2) for x in os.getloadavg())
    except (OSError, AttributeError):
        load = None
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet
        layer = None
    return {"processor": platform.processor() or platform.machine(),
            "cpu_model": _cpu_model(), "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(), "threading_layer": layer,
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
            "system": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "loadavg": load}


def machine_line(info: dict) -> str:
    """One line naming the machine, for every output."""
    cpu = info.get("cpu_model") or info.get("processor") or "unknown CPU"
    load = info.get("loadavg")
    load = f", load average {load[0]:g}" if load else ""
    end = info.get("loadavg_end")
    load += f" at the start, {end[0]:g} at the end" if end and load else ""
    layer = info.get("threading_layer")
    layer = f" ({layer})" if layer else ""
    if info.get("omp_wait_policy"):
        layer += f", OMP_WAIT_POLICY={info['omp_wait_policy']}"
    return (f"{cpu} ({info.get('processor')}), {info.get('cpu_count')} cores, "
            f"{info.get('numba_threads')} Numba threads{layer}, Python {info.get('python')}, "
            f"Numba {info.get('numba')}, {info.get('date')}{load}")
