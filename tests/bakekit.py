"""Helpers of the bake tests: tiny frames and the command line."""

from functools import lru_cache

import pytest
from click.testing import CliRunner

from ssffao import Settings
from ssffao import bake as bk
from ssffao.cli import main
from ssffao.gbuffer import save_gbuffer

SIZE, GUARD = (32, 18), (4, 2)
SETTINGS = Settings(directions=8, radius=3.0)


@pytest.fixture(autouse=True)
def one_numba_thread():
    """Tiny frames: one thread is faster than several on a busy machine (and the Dask
    test compares against other thread counts on purpose)."""
    import numba
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


@lru_cache(maxsize=1)
def orbit_gbuffers():
    """Tiny G-buffers of the courtyard along a 50-frame orbit (rendered once)."""
    frames = bk.discover_frames(["scene:courtyard"], orbit={"frames": 50}, size=SIZE,
                                guard=GUARD)
    return tuple(f.load() for f in frames)


def write_gbuffers(folder, gbuffers, n, prefix="f"):
    folder.mkdir(parents=True, exist_ok=True)
    for i, g in enumerate(gbuffers[:n]):
        save_gbuffer(folder / f"{prefix}_{i:03d}.npz", g)
    return folder


def run_cli(*args):
    return CliRunner().invoke(main, ["bake", *map(str, args)], catch_exceptions=False)


def rows_by_frame(out):
    rows = bk.read_manifest(out / bk.MANIFEST_NAME)
    return rows, {r["frame"]: r for r in rows}


def npy_bytes(out):
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.npy"))}


def statuses(rows):
    return [r["status"] for r in rows]
