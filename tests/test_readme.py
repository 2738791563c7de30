"""The README cannot rot: every shell line of its ``bash`` blocks runs (at a small size),
its Python block runs, and its camera JSON examples parse.

Lines are shrunk before they run: ``--size WxH`` becomes ``48x27``, ``--orbit-frames N``
at most 2, ``ssffao demo`` gets ``--size 48x27``. Skipped, with the reason: ``pip``
(the package is installed), ``python -m pytest`` (this suite), a Dask scheduler at a
placeholder address, and lines that need the shared real scenes when ``../shared/scenes``
is absent (with every later line that reads their outputs). The files the examples name
(``render.exr``, ``camera.json``, ``depth.npy``, ``scene.obj``) are made first: a
Blender-style multilayer EXR with a world-space normal pass and its camera.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

README = Path(__file__).resolve().parents[1] / "README.md"
SMALL = (48, 27)


def blocks(language):
    text = README.read_text(encoding="utf-8")
    return [m.group(1) for m in re.finditer(rf"```{language}\n(.*?)```", text, re.S)]


def shell_lines(block):
    """Commands of a shell block: continuations joined, comments dropped, ``&&`` split."""
    joined = re.sub(r"\s*\\\n\s*", " ", block)
    out = []
    for line in joined.splitlines():
        line = line.split(" #")[0].strip()
        if line and not line.startswith("#"):
            out += [part.strip() for part in line.split("&&")]
    return out


def _shrunk(args):
    args = list(args)
    for i, a in enumerate(args[:-1]):
        if a == "--size":
            args[i + 1] = f"{SMALL[0]}x{SMALL[1]}"
        elif a == "--orbit-frames":
            args[i + 1] = str(min(int(args[i + 1]), 2))
    if args and args[0] == "demo" and "--size" not in args:
        args += ["--size", f"{SMALL[0]}x{SMALL[1]}"]
    return args


def _outputs(args):
    return {args[i + 1].rstrip("/") for i, a in enumerate(args[:-1]) if a in ("--out", "--png")}


def _skip_reason(args, unavailable, have_shared):
    if args[0] == "pip":
        return "the package is installed"
    if args[:3] == ["python", "-m", "pytest"]:
        return "this suite"
    if args[0] != "ssffao":
        return None
    if "--dask-scheduler" in args:
        return "needs a Dask scheduler"
    if not have_shared and any("shared:" in a for a in args):
        return "needs ../shared/scenes"
    if any(a.rstrip("/") in unavailable for a in args[1:] if a not in _outputs(args)):
        return "reads the output of a skipped line"
    return None


@pytest.fixture
def example_files(tmp_path, monkeypatch):
    """The files the README's examples read, at the small size."""
    import OpenEXR
    import trimesh

    import ssffao
    from ssffao.scenes.procedural import procedural_scene
    from ssffao.scenes.render import render_scene
    monkeypatch.chdir(tmp_path)
    spec = procedural_scene("courtyard")
    g = render_scene(spec, size=SMALL, guard=0.1)
    cam_to_world = np.linalg.inv(g.view_matrix)
    z = np.where(np.isinf(g.depth), 1e10, g.depth).astype(np.float32)
    n_world = g.normals @ cam_to_world[:3, :3].T
    chans = {"ViewLayer.Combined.R": z * 0, "ViewLayer.Depth.Z": z}
    chans.update({f"ViewLayer.Normal.{c}": np.ascontiguousarray(n_world[..., i], np.float32)
                  for i, c in enumerate("XYZ")})
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(hdr, chans) as f:
        f.write("render.exr")
    sensor = 36.0  # the lens that gives the render's focal length, Blender style
    (tmp_path / "camera.json").write_text(json.dumps({
        "lens_mm": g.camera.fx * sensor / SMALL[0], "sensor_width_mm": sensor,
        "width": SMALL[0], "height": SMALL[1], "guard": [g.gx, g.gy],
        "camera_to_world": cam_to_world.tolist()}))
    d = ssffao.demo_gbuffer(size=SMALL, guard=0.1).depth
    np.save("depth.npy", d)
    trimesh.creation.box(extents=(2, 1, 2)).export("scene.obj")
    return tmp_path


SHELL_BLOCKS = blocks("bash")


@pytest.mark.parametrize("block", SHELL_BLOCKS, ids=[f"bash-{i}" for i in range(len(SHELL_BLOCKS))])
def test_readme_shell_lines_run(block, example_files):
    from ssffao.cli import main
    from ssffao.scenes.mesh import shared_scenes_dir
    have_shared = shared_scenes_dir() is not None
    unavailable, ran, skipped = set(), 0, []
    for line in shell_lines(block):
        args = shlex.split(line)
        reason = _skip_reason(args, unavailable, have_shared)
        if reason:
            skipped.append(f"{line}: {reason}")
            unavailable |= _outputs(args)
            continue
        assert args[0] == "ssffao", f"the README runs {args[0]!r}, which this test cannot: {line}"
        r = CliRunner().invoke(main, _shrunk(args[1:]), catch_exceptions=False)
        assert r.exit_code == 0, f"{line}\n{r.output}"
        ran += 1
    if not ran:
        pytest.skip("; ".join(skipped))


def test_readme_python_block_runs(example_files):
    code = "\n".join(blocks("python"))
    assert code, "the README has no Python example"
    code = re.sub(r"\b320\b", str(SMALL[0]), re.sub(r"\b180\b", str(SMALL[1]), code))
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert namespace["ao"].shape == (SMALL[1], SMALL[0])
    assert (example_files / "ao.png").exists()


def test_readme_camera_json_examples_parse():
    from ssffao.io import parse_camera
    examples = blocks("json")
    assert len(examples) >= 2
    for text in examples:
        spec = parse_camera(json.loads(text), size=SMALL)
        assert spec["camera"].is_perspective and spec["form"]


def test_readme_lines_are_shrunk():
    assert _shrunk(["demo"]) == ["demo", "--size", "48x27"]
    assert _shrunk(["bake", "x", "--orbit-frames", "100", "--size", "320x180"]) == \
        ["bake", "x", "--orbit-frames", "2", "--size", "48x27"]
    assert shell_lines("a \\\n  b && c  # note\n# comment\n") == ["a b", "c"]
