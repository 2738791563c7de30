"""The ``ssffao`` command (thin: it parses, calls the library, reports).

Every command shares the output options (:func:`output_options`): ``-q/--quiet`` (errors
only), ``--no-progress`` (no progress bars; there are none anyway when stderr is not a
terminal) and ``--json`` (one JSON object on stdout and nothing else there; notes go to
stderr). Errors are one line on stderr with exit status 1; ``SSFFAO_DEBUG=1`` shows the
traceback instead. Every output path is checked (extension, folder, not one of the
command's inputs) before any work starts.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import click
import numpy as np

from . import __version__
from . import validation as V
from .falloff import FALLOFF_NAMES
from .settings import METHODS, Settings

AO_OUT_HELP = (".npy, .npz, .pfm, .exr, .tif (float32 visibility of the inner image) or .png "
               "(8-bit, --bits 16)")


class SsffaoError(click.ClickException):
    """An error the user can act on: printed as one line, exit status 1."""


# what a command may raise for bad input or a bad environment: shown as one line
_USER_ERRORS = (OSError, ValueError, TypeError, KeyError, MemoryError, RecursionError,
                OverflowError, ImportError)


class _Group(click.Group):
    """Turns a failure of any command into a one-line error (unless SSFFAO_DEBUG is set)."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except _USER_ERRORS as exc:
            if os.environ.get("SSFFAO_DEBUG"):
                raise
            if isinstance(exc, MemoryError):
                raise SsffaoError(f"out of memory: {exc or 'the input is too large'}") \
                    from None
            if isinstance(exc, RecursionError):
                raise SsffaoError("the input is nested too deeply") from None
            if isinstance(exc, KeyError) and exc.args:
                raise SsffaoError(str(exc.args[0])) from None
            raise SsffaoError(str(exc) or type(exc).__name__) from None


# -- output: notes, progress, results ------------------------------------------------

class Output:
    """Where a command's words go: notes and progress on stderr, the result on stdout
    (a human line, or one JSON object with ``--json``)."""

    def __init__(self, quiet=False, progress=True, as_json=False):
        self.quiet = quiet
        self.as_json = as_json
        self.progress = progress and not quiet and _stderr_is_terminal()

    def note(self, message: str) -> None:
        if not self.quiet:
            click.echo(f"note: {message}", err=True)

    def status(self, message: str) -> None:
        """A line about what is happening now (stderr, not with --quiet)."""
        if not self.quiet:
            click.echo(message, err=True)

    def result(self, line: str, payload: dict) -> None:
        if self.as_json:
            from .io.jsonfile import jsonable
            click.echo(json.dumps(jsonable(payload)))
        elif not self.quiet:
            click.echo(line)

    def bar(self, desc: str, unit: str = "step"):
        """A ``progress(done, total)`` callback drawing a bar (or doing nothing), and the
        bar's ``close``."""
        if not self.progress:
            return None, lambda: None
        from tqdm import tqdm
        state = {}

        def update(done, total):
            bar = state.get("bar")
            if bar is None:  # made at the first report, when the total is known
                bar = state["bar"] = tqdm(total=total, desc=desc, unit=unit, leave=False,
                                          file=sys.stderr)
            bar.update(done - bar.n)

        def close():
            if "bar" in state:
                state["bar"].close()

        return update, close


def _stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def output_options(f):
    """``-q/--quiet``, ``--no-progress`` and ``--json``, passed as one ``out``
    (see :func:`_output`)."""
    f = click.option("--json", "as_json", is_flag=True,
                     help="Print one JSON object on stdout (and nothing else there).")(f)
    f = click.option("--no-progress", "no_progress", is_flag=True,
                     help="No progress bars (there are none when stderr is not a terminal).")(f)
    f = click.option("-q", "--quiet", is_flag=True, help="Print only errors.")(f)
    return f


def _output(quiet, no_progress, as_json) -> Output:
    return Output(quiet=quiet, progress=not no_progress, as_json=as_json)


# -- option parsing --------------------------------------------------------------------

def _triple(name):
    def parse(ctx, param, value):
        if value is None:
            return None
        try:
            parts = [float(x) for x in value.split(",")]
        except ValueError:
            raise click.BadParameter(f"{name} must be three numbers X,Y,Z, got {value!r}")
        if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
            raise click.BadParameter(f"{name} must be three finite numbers X,Y,Z, got {value!r}")
        return tuple(parts)
    return parse


def _size(ctx, param, value):
    if value is None:
        return None
    try:
        w, h = (int(x) for x in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"size must be WxH (e.g. 320x180), got {value!r}")
    if w < 2 or h < 2:
        raise click.BadParameter(f"size must be at least 2x2, got {value!r}")
    return w, h


def _fraction(ctx, param, value):
    """A threshold given as a fraction (0.02) or a percentage (2%)."""
    if value is None:
        return None
    try:
        v = float(value[:-1]) / 100 if value.endswith("%") else float(value)
    except ValueError:
        raise click.BadParameter(f"must be a number such as 0.02 or 2%, got {value!r}")
    try:
        return V.real(v, param.opts[0], lo=0.0)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def _positive(name):
    def check(ctx, param, value):
        if value is None:
            return None
        try:
            return V.positive(value, name)
        except ValueError as exc:
            raise click.BadParameter(str(exc)) from None
    return check


# -- inputs and outputs ------------------------------------------------------------------

def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _check_outputs(outputs, inputs):
    """``outputs``: (option, path, extensions or None); every one must be writable, a new
    name or an old output, never one of ``inputs`` nor another output."""
    from .io import check_output_path
    seen = []
    for option, path, exts in outputs:
        if path is None:
            continue
        check_output_path(path, extensions=exts, what=option)
        for i in inputs:
            if i is not None and os.path.exists(i) and _same_file(path, i):
                raise ValueError(f"{option} {path} is one of the command's inputs; write the "
                                 "result elsewhere")
        for other_option, other in seen:
            if _same_file(path, other):
                raise ValueError(f"{option} and {other_option} are the same file ({path})")
        seen.append((option, path))


def depth_input_options(f):
    """How to read a depth image (any format) instead of a G-buffer ``.npz``."""
    opts = [
        click.option("--camera", type=click.Path(dir_okay=False), default=None,
                     help="Camera JSON of a depth image (intrinsics, field of view, lens_mm + "
                          "sensor_width_mm, K, or projection; default: a camera.json beside "
                          "the image)."),
        click.option("--channel", "depth_channel", default=None,
                     help="EXR channel (or .npz array) holding the depth (default: Z, "
                          "*.Depth.Z, depth.V, Y or the only one)."),
        click.option("--background", type=float, default=None,
                     help="Depth at or beyond which a pixel is sky (default 1e10, Blender's "
                          "background; 'inf' keeps every finite depth)."),
        click.option("--normals", "normals_path", type=click.Path(dir_okay=False),
                     default=None, help="A normal pass for the depth image (EXR, PFM, .npy, "
                                        "RGB PNG)."),
        click.option("--normals-channel", default=None,
                     help="EXR layer of the normals (default: *.Normal, N, XYZ or RGB)."),
        click.option("--normals-space", type=click.Choice(["view", "world"]), default="view",
                     show_default=True,
                     help="world: rotate by the camera JSON's camera_to_world (Blender's "
                          "normal pass is world-space)."),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


def _load_input(path, out: Output, *, camera=None, depth_channel=None, background=None,
                normals_path=None, normals_channel=None, normals_space="view"):
    """The G-buffer of a command's input: a G-buffer ``.npz``, or a depth image with its
    camera JSON."""
    from .gbuffer import load_gbuffer
    from .io import BLENDER_BACKGROUND, gbuffer_from_depth_image, read_camera_json
    from .io.images import open_npz
    spath = os.fspath(path)
    is_npz = spath.lower().endswith(".npz")
    is_gbuffer = False
    if is_npz and os.path.isfile(spath):
        with open_npz(spath, "input") as z:
            is_gbuffer = {"cx", "cy"} <= set(z.files)
            if not is_gbuffer and camera is None and "depth" in z.files:
                raise ValueError(f"{spath} holds a depth array without a camera: pass "
                                 "--camera CAM.json (or save a G-buffer with its camera)")
    depth_opts = {"--channel": depth_channel, "--background": background,
                  "--normals": normals_path}
    if is_gbuffer or (is_npz and camera is None):
        given = [k for k, v in depth_opts.items() if v is not None]
        if camera is not None or given:
            raise ValueError(f"{spath} is a G-buffer with its own camera; "
                             f"{', '.join(['--camera'] * (camera is not None) + given)} "
                             "apply to depth images")
        return load_gbuffer(spath)
    if not os.path.exists(spath):
        raise FileNotFoundError(f"input not found: {spath}")
    if os.path.isdir(spath):
        raise ValueError(f"{spath} is a folder: this command takes one G-buffer or depth "
                         "image (`ssffao bake FOLDER --out DIR` takes a folder of them)")
    if camera is None:
        beside = os.path.join(os.path.dirname(os.path.abspath(spath)), "camera.json")
        if not os.path.isfile(beside):
            raise ValueError(f"{spath} is a depth image: pass its camera with --camera CAM.json "
                             "(or put a camera.json beside it); G-buffers are .npz files")
        camera = beside
    spec = read_camera_json(camera)
    cam = spec["camera"]
    params = ", ".join(f"{k}={v:.6g}" for k, v in cam.to_dict().items())
    out.note(f"camera {camera}: {spec['form']} form, "
             f"{'perspective' if cam.is_perspective else 'orthographic'} {params}, guard "
             f"{spec['gx']}x{spec['gy']}, {spec['depth_kind']} depth")
    notes = []
    g = gbuffer_from_depth_image(
        spath, camera, channel=depth_channel,
        background=BLENDER_BACKGROUND if background is None else background,
        normals=normals_path, normals_channel=normals_channel, normals_space=normals_space,
        notes=notes)
    for n in notes:
        out.note(n)
    return g


def _radius_note(g, radius, out: Output):
    from .api import default_radius
    if radius is not None:
        return radius
    r = default_radius(g)
    source = ("stored with the G-buffer" if g.radius is not None
              else "a quarter of the median depth")
    out.note(f"no --radius given: R = {r:.4g} ({source}; the rule is in the README)")
    return r


# -- the commands ----------------------------------------------------------------------

@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="ssffao")
def main():
    """Screen-Space Far-Field Ambient Obscurance (Timonen, HPG 2013).

    Start with `ssffao demo`; every command has --help.
    """


_ao_options = [
    click.option("--method", type=click.Choice(METHODS), default="ssffao", show_default=True),
    click.option("--directions", type=int, default=16, show_default=True,
                 help="N screen half-directions (16 = the paper's K = 8x2)."),
    click.option("--b0", type=int, default=Settings.b0, show_default=True,
                 help="Proxy bin length."),
    click.option("--views", type=click.IntRange(1, 2), default=1, show_default=True),
    click.option("--lod/--no-lod", default=True, show_default=True),
    click.option("--near-radius", type=float, default=Settings.near_radius, show_default=True,
                 help="Dense near-field radius (pixels)."),
    click.option("--far-only", is_flag=True, help="Far-field component only."),
    click.option("--falloff", type=click.Choice(FALLOFF_NAMES), default="rational",
                 show_default=True),
    click.option("--radius", type=float, default=None, callback=_positive("--radius"),
                 help="Falloff radius R (default: the G-buffer's, else a quarter of the "
                      "median depth)."),
    click.option("--impl", type=click.Choice(["fast", "reference"]), default="fast",
                 show_default=True),
]


def ao_options(f):
    for opt in reversed(_ao_options):
        f = opt(f)
    return f


def _settings(directions, b0, views, lod, near_radius, far_only, falloff, radius):
    from .settings import Settings
    return Settings(directions=directions, b0=b0, views=views, lod=lod,
                    near_radius=near_radius, far_only=far_only, falloff=falloff,
                    radius=radius)


COMPILE_NOTE = "compiling kernels (first run only, about a minute on two cores)"


def _compile_note(method: str) -> str:
    """What ``ssffao ao`` / ``demo`` / ``bake`` say before a run that compiles."""
    if method == "ssffao":
        return COMPILE_NOTE
    return (f"compiling the {method} method's kernels (its first run only, about a minute "
            "on two cores)")


def _run_ao(gbuffer, method, settings, impl, out: Output, threads=None, bent_normals=False):
    """``compute_ao`` with the compile note, the progress bar and warnings as notes;
    ``res.compiled`` says whether this run compiled the kernels (its time includes it)."""
    import warnings
    from ._jitcache import kernels_cached, mark_compiled
    from .api import compute_ao
    compiling = impl == "fast" and not kernels_cached(method)
    if compiling:
        out.status(_compile_note(method))
    update, close = out.bar(f"AO ({method})", unit="orientation")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = compute_ao(gbuffer, method=method, settings=settings, impl=impl,
                             progress=update, threads=threads, bent_normals=bent_normals)
        finally:
            close()
    for w in caught:
        out.note(str(w.message))
    if compiling:
        mark_compiled(method)
    res.compiled = compiling
    return res


def _seconds(res) -> str:
    """``res.seconds`` for people: a run that compiled says so."""
    return f"{res.seconds:.2f} s" + (" (including the first run's compile)"
                                     if getattr(res, "compiled", False) else "")


def _write_pictures(folder: Path, gbuffer, visibility):
    from .metrics import save_png
    from .viz import depth_image, normals_image
    save_png(folder / "ao.png", visibility)
    rs, cs = gbuffer.inner
    save_png(folder / "depth.png", depth_image(gbuffer.depth[rs, cs]))
    save_png(folder / "normals.png", normals_image(gbuffer.view_normals()[rs, cs]))


_threads_option = click.option("--threads", type=click.IntRange(1), default=None,
                               help="Numba threads (default: all cores).")


@main.command()
@click.option("--out", type=click.Path(file_okay=False), default="ssffao-demo", show_default=True,
              help="Folder for the images.")
@click.option("--size", callback=_size, default="640x360", show_default=True,
              help="Inner image size WxH.")
@click.option("--scene", default="courtyard", show_default=True,
              help="Built-in procedural scene: courtyard, terrain, boxes, canyon or colonnade.")
@click.option("--impl", type=click.Choice(["fast", "reference"]), default="fast",
              show_default=True)
@_threads_option
@output_options
def demo(out, size, scene, impl, threads, quiet, no_progress, as_json):
    """Render a built-in scene and write its AO, depth and normal images."""
    from .gbuffer import save_gbuffer
    from .scenes.procedural import procedural_scene
    from .scenes.render import render_scene
    from .settings import Settings
    o = _output(quiet, no_progress, as_json)
    spec = procedural_scene(scene)
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--out {folder} exists and is not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    o.status(f"rendering the {spec.name} scene at {size[0]}x{size[1]} (+10% guard band)")
    update, close = o.bar("rendering", unit="row")
    try:
        g = render_scene(spec, size=size, guard=0.1, progress=update)
    finally:
        close()
    save_gbuffer(folder / "gbuffer.npz", g)
    o.status(f"computing AO (ssffao, N=16, B0={Settings.b0}, rational falloff, "
             f"R={spec.radius:g})")
    res = _run_ao(g, "ssffao", Settings(radius=spec.radius), impl, o, threads)
    from .io import save_ao
    save_ao(folder / "ao.npy", res.visibility)
    _write_pictures(folder, g, res.visibility)
    files = ["ao.png", "depth.png", "normals.png", "ao.npy", "gbuffer.npz"]
    o.result(f"AO in {_seconds(res)} ({res.impl}); wrote {folder}/{', '.join(files)}",
             {"out": str(folder), "files": files, "scene": spec.name, "size": list(size),
              "impl": res.impl, "radius": res.settings.radius, "seconds": res.seconds,
              "compiled": res.compiled})


@main.command()
@click.argument("mesh", nargs=-1, type=click.Path())
@click.option("--scene", default=None,
              help="Instead of MESH: a procedural scene (courtyard, terrain, boxes, canyon, "
                   "colonnade) or a shared real scene (sponza, sibenik, conference, "
                   "cornell-box, bunny, dragon, terrain) as shared:NAME, with its own camera "
                   "unless given.")
@click.option("--camera", type=click.Path(dir_okay=False), default=None,
              help="Camera JSON: {\"eye\": [..], \"target\": [..], \"vfov_deg\": 60} or any "
                   "camera form with eye/target or camera_to_world (instead of --eye, "
                   "--target, --vfov).")
@click.option("--eye", callback=_triple("--eye"), default=None, help="Camera position X,Y,Z.")
@click.option("--target", callback=_triple("--target"), default=None, help="Look-at X,Y,Z.")
@click.option("--up", callback=_triple("--up"), default=None,
              help="Up vector X,Y,Z (default 0,1,0).")
@click.option("--vfov", type=float, default=None, help="Vertical field of view of the inner "
              "image (degrees; default the scene's, else 60).")
@click.option("--size", callback=_size, default="320x180", show_default=True,
              help="Inner image size WxH.")
@click.option("--guard", type=float, default=0.1, show_default=True,
              help="Guard band per side, as a fraction of the inner size.")
@click.option("--radius", type=float, default=None, callback=_positive("--radius"),
              help="AO radius to store with the G-buffer (default: the scene's).")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="G-buffer .npz.")
@output_options
def render(mesh, scene, camera, eye, target, up, vfov, size, guard, radius, out, quiet,
           no_progress, as_json):
    """Render MESH (several files concatenate) to a G-buffer .npz."""
    import time
    from .gbuffer import save_gbuffer
    from .scenes.render import render_gbuffer
    o = _output(quiet, no_progress, as_json)
    _check_outputs([("--out", out, (".npz",))], list(mesh) + [camera])
    if vfov is not None and not 0 < vfov < 180:
        raise click.BadParameter("--vfov must be between 0 and 180 degrees")
    if not 0 <= guard <= 1:
        raise click.BadParameter("--guard must be a fraction between 0 and 1")
    if camera is not None:
        given = [k for k, v in (("--eye", eye), ("--target", target), ("--up", up),
                                ("--vfov", vfov)) if v is not None]
        if given:
            raise click.UsageError(f"--camera gives the view; drop {', '.join(given)}")
    spec = None
    t0 = time.perf_counter()
    if scene is not None:
        if mesh:
            raise click.UsageError("give either MESH files or --scene, not both")
        from .scenes.mesh import shared_scene
        from .scenes.procedural import procedural_scene
        o.status(f"loading {scene}")
        spec = (shared_scene(scene[7:]) if scene.startswith("shared:")
                else procedural_scene(scene))
        geometry = spec.mesh
        if camera is None:
            eye = eye or spec.eye
            target = target or spec.target
            up = up or spec.up
            vfov = spec.vfov_deg if vfov is None else vfov
        radius = spec.radius if radius is None else radius
    else:
        if not mesh:
            raise click.UsageError("give MESH files or --scene")
        if camera is None and (eye is None or target is None):
            raise click.UsageError("--eye and --target (or --camera) are required with MESH "
                                   "files")
        from .scenes.mesh import load_mesh
        o.status(f"loading {', '.join(mesh)}")
        geometry = load_mesh(mesh)
        vfov = 60.0 if vfov is None else vfov
    update, close = o.bar("rendering", unit="row")
    try:
        if camera is not None:
            g = _render_from_camera_json(geometry, camera, size, guard, radius, update, o)
        else:
            g = render_gbuffer(geometry, eye, target, vfov_deg=vfov, size=size, guard=guard,
                               up=up or (0.0, 1.0, 0.0), radius=radius, progress=update)
    finally:
        close()
    save_gbuffer(out, g)
    h, w = g.inner_shape
    sky = float(np.mean(np.isinf(g.depth[g.inner])))
    o.result(f"wrote {out}: {g.shape[1]}x{g.shape[0]} (inner {w}x{h}, guard "
             f"{g.gx}x{g.gy}), sky {100 * sky:.1f}%",
             {"out": out, "shape": [g.shape[1], g.shape[0]], "inner": [w, h],
              "guard": [g.gx, g.gy], "sky": sky, "radius": g.radius,
              "seconds": time.perf_counter() - t0})


def _render_from_camera_json(geometry, camera, size, guard, radius, progress, out: Output):
    from .io import read_camera_json
    from .scenes.render import guard_from_fraction, render_camera
    spec = read_camera_json(camera, size=size)
    if spec["view_matrix"] is None:
        raise ValueError(f"camera JSON {camera}: a render needs the camera's placement "
                         "('eye' and 'target', 'camera_to_world' or 'world_to_view')")
    gx, gy, cam, whole = spec["gx"], spec["gy"], spec["camera"], spec["size"]
    if whole is None:
        raise ValueError(f"camera JSON {camera}: give 'width' and 'height' of the whole "
                         f"buffer for the {spec['form']} form")
    if spec["form"] in ("field of view", "lens", "extent") and (gx, gy) == (0, 0):
        # the JSON describes the inner image: --guard adds pixels around it at the same
        # focal length
        gx, gy = guard_from_fraction(whole[0], whole[1], guard)
        cam = cam.with_offset(-gx, -gy)
        whole = (whole[0] + 2 * gx, whole[1] + 2 * gy)
    out.note(f"camera {camera}: {spec['form']} form")
    return render_camera(geometry, spec["view_matrix"], cam, whole, gx=gx, gy=gy,
                         radius=radius, progress=progress)


@main.command()
@click.argument("gbuffer", metavar="INPUT", type=click.Path())
@click.option("--out", type=click.Path(dir_okay=False), required=True, help=AO_OUT_HELP)
@depth_input_options
@click.option("--rays", type=click.IntRange(1), default=256, show_default=True,
              help="Rays per pixel.")
@click.option("--falloff", type=click.Choice(FALLOFF_NAMES), default="rational",
              show_default=True)
@click.option("--radius", type=float, default=None, callback=_positive("--radius"),
              help="Falloff radius R (default: the G-buffer's, else a quarter of the median "
                   "depth).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--mesh", "meshes", multiple=True, type=click.Path(),
              help="Trace these mesh files (object-space reference) instead of the depth "
                   "buffer; needs the view (a G-buffer from `ssffao render`, or a camera JSON "
                   "with eye/target or camera_to_world).")
@click.option("--processes", type=click.IntRange(1), default=None,
              help="Worker processes (default: all cores).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Also write the AO as a PNG.")
@click.option("--bits", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="Bits per pixel of PNG outputs.")
@output_options
def reference(gbuffer, out, camera, depth_channel, background, normals_path, normals_channel,
              normals_space, rays, falloff, radius, seed, meshes, processes, png, bits, quiet,
              no_progress, as_json):
    """Ray-traced reference AO of a G-buffer or depth image (screen-space, or object-space
    with --mesh)."""
    from .falloff import make_falloff
    from .io import AO_EXTENSIONS
    from .raytrace import object_space_reference, screen_space_reference
    o = _output(quiet, no_progress, as_json)
    _check_outputs([("--out", out, AO_EXTENSIONS), ("--png", png, (".png",))],
                   [gbuffer, camera, normals_path, *meshes])
    _check_bits(bits, [out, png])
    g = _load_input(gbuffer, o, camera=camera, depth_channel=depth_channel,
                    background=background, normals_path=normals_path,
                    normals_channel=normals_channel, normals_space=normals_space)
    f = make_falloff(falloff, _radius_note(g, radius, o))
    if meshes:
        if g.view_matrix is None:
            raise ValueError(f"{gbuffer} has no view matrix; render it with `ssffao render`, or "
                             "give the camera JSON eye/target or camera_to_world, to use the "
                             "object-space reference")
        from .scenes.mesh import load_mesh
        from .scenes.render import mesh_to_view
        mesh_view = mesh_to_view(load_mesh(meshes), g.view_matrix)
        a, stats = object_space_reference(g, mesh_view, f, rays=rays, seed=seed,
                                          processes=processes, progress=o.progress,
                                          return_stats=True)
    else:
        a, stats = screen_space_reference(g, f, rays=rays, seed=seed, processes=processes,
                                          progress=o.progress, return_stats=True)
    vis = (1 - a).astype(np.float32)
    _save_ao(out, vis, bits)
    if png:
        _save_ao(png, vis, bits)
    kind = "object-space" if meshes else "screen-space"
    o.result(f"wrote {out}: {kind} reference, {rays} rays/pixel, {stats.rays:,} rays in "
             f"{stats.seconds:.1f} s ({stats.rays_per_second / 1e6:.2f} M rays/s on "
             f"{stats.processes} process{'es' if stats.processes != 1 else ''})",
             {"out": out, "png": png, "kind": kind, "rays_per_pixel": rays,
              "rays": stats.rays, "seconds": stats.seconds, "processes": stats.processes,
              "radius": f.radius, "falloff": falloff})


def _save_ao(path, visibility, bits):
    from .io import save_ao
    opts = {"bits": int(bits)} if os.fspath(path).lower().endswith(".png") else {}
    save_ao(path, visibility, **opts)


def _check_bits(bits, paths):
    if bits != "8" and not any(p is not None and p.lower().endswith(".png") for p in paths):
        raise click.BadParameter("--bits applies to PNG outputs (--out X.png or --png)")


@main.command()
@click.argument("ao", type=click.Path())
@click.argument("ref", type=click.Path())
@click.option("--gbuffer", type=click.Path(), default=None,
              help="G-buffer (or depth image with --camera) of the frame: evaluate its inner "
                   "non-sky pixels.")
@click.option("--camera", type=click.Path(dir_okay=False), default=None,
              help="Camera JSON when --gbuffer is a depth image.")
@click.option("--background", type=float, default=None,
              help="With a depth image: depth at or beyond which a pixel is sky (1e10).")
@click.option("--depth-channel", default=None,
              help="With a depth image: the EXR channel (or .npz array) of the depth "
                   "(default: Z, *.Depth.Z, depth.V, Y or the only one).")
@click.option("--channel", default=None,
              help="Channel of AO holding the AO, for RGB(A) PNG or EXR output (R, G, B, A or "
                   "an EXR channel name; default: any, when they are equal).")
@click.option("--flip-y", is_flag=True,
              help="Flip AO upside down first (glReadPixels captures are bottom-up).")
@click.option("--include-sky", is_flag=True,
              help="Without --gbuffer, count every pixel (default: pixels where REF is "
                   "exactly 1, i.e. sky, are left out).")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="Write the 'error x 5' image (PNG).")
@click.option("--heatmap", type=click.Path(dir_okay=False), default=None,
              help="Write a signed error heat map with its colour bar (PNG).")
@click.option("--max-e-a", "max_e_a", default=None, callback=_fraction,
              help="Exit with status 1 when e_A exceeds this (0.02 or 2%), for a port's CI.")
@output_options
def compare(ao, ref, gbuffer, camera, background, depth_channel, channel, flip_y, include_sky,
            out, heatmap, max_e_a, quiet, no_progress, as_json):
    """Compare AO against a reference REF; print one JSON line with e_A (the mean absolute
    difference), e_5 (the share of pixels within 0.05 of the reference: higher is
    better), bias (the mean signed difference), max and pixels, all as fractions."""
    from .io import load_ao
    from .metrics import error_image, error_summary, save_error_heatmap, save_png
    o = _output(quiet, no_progress, as_json)
    _check_outputs([("--out", out, (".png",)), ("--heatmap", heatmap, (".png",))],
                   [ao, ref, gbuffer, camera])
    a, r = load_ao(ao, channel=channel), load_ao(ref)
    if flip_y:
        a = a[::-1]
    if a.shape != r.shape:
        raise ValueError(f"{ao} is {a.shape[1]}x{a.shape[0]}, {ref} is "
                         f"{r.shape[1]}x{r.shape[0]}")
    excluded = 0
    if gbuffer:
        if include_sky:
            raise click.UsageError("--include-sky applies without --gbuffer")
        g = _load_input(gbuffer, o, camera=camera, background=background,
                        depth_channel=depth_channel)
        mask = np.isfinite(g.depth[g.inner])
        if mask.shape != a.shape:
            raise ValueError(f"{gbuffer} has inner size {mask.shape[1]}x{mask.shape[0]}, {ao} "
                             f"is {a.shape[1]}x{a.shape[0]}")
    elif depth_channel is not None or background is not None or camera is not None:
        raise click.UsageError("--camera, --background and --depth-channel apply to "
                               "--gbuffer")
    elif include_sky:
        mask = None
    else:
        mask = r < 1.0
        excluded = int(mask.size - mask.sum())
        if excluded:
            o.note(f"left out {excluded:,} pixels where {ref} is exactly 1 (sky); pass "
                   "--gbuffer for the exact sky mask or --include-sky to count them")
        if not mask.any():
            raise ValueError(f"{ref} is 1 everywhere: nothing to compare (pass --include-sky)")
    summary = error_summary(r, a, mask=mask)
    if not flip_y and summary["e_A"] > 0.02:
        flipped = error_summary(r, a[::-1], mask=mask)["e_A"]
        if flipped < 0.5 * summary["e_A"]:
            o.note(f"{ao} looks upside down (e_A {100 * summary['e_A']:.2f}%, flipped "
                   f"{100 * flipped:.2f}%): pass --flip-y for a bottom-up capture such as "
                   "glReadPixels")
    if out:
        save_png(out, error_image(r, a, mask=mask))
    if heatmap:
        save_error_heatmap(heatmap, r, a, mask=mask,
                           title=f"{os.path.basename(ao)} against {os.path.basename(ref)}: "
                                 f"e_A {100 * summary['e_A']:.2f}%")
    payload = dict(summary, excluded=excluded, flip_y=flip_y)
    if not o.quiet or o.as_json:
        click.echo(json.dumps(payload if o.as_json else summary))
    if max_e_a is not None and summary["e_A"] > max_e_a:
        click.echo(f"e_A {summary['e_A']:.6g} exceeds --max-e-a {max_e_a:g}", err=True)
        sys.exit(1)


@main.command()
@click.argument("gbuffer", metavar="INPUT", type=click.Path())
@click.option("--out", type=click.Path(dir_okay=False), required=True, help=AO_OUT_HELP)
@depth_input_options
@ao_options
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Also write the AO as a PNG.")
@click.option("--bits", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="Bits per pixel of PNG outputs.")
@click.option("--bent-normals", "bent_out", type=click.Path(dir_okay=False), default=None,
              help="Also write the bent normals (unit view-space vectors, the mean "
                   "unoccluded direction): .npy, .npz, .pfm, .exr, .tif (float32 x, y, z) or .png "
                   "(8-bit RGB (n + 1) / 2).")
@_threads_option
@click.option("--stats", "show_stats", is_flag=True, help="Print what was sampled and skipped.")
@output_options
def ao(gbuffer, out, camera, depth_channel, background, normals_path, normals_channel,
       normals_space, method, directions, b0, views, lod, near_radius, far_only, falloff,
       radius, impl, png, bits, bent_out, threads, show_stats, quiet, no_progress, as_json):
    """Compute AO of INPUT: a G-buffer (.npz), or a depth image (any format) with
    --camera."""
    from .io import AO_EXTENSIONS
    o = _output(quiet, no_progress, as_json)
    _check_outputs([("--out", out, AO_EXTENSIONS), ("--png", png, (".png",)),
                    ("--bent-normals", bent_out, AO_EXTENSIONS)],
                   [gbuffer, camera, normals_path])
    _check_bits(bits, [out, png])
    s = _settings(directions, b0, views, lod, near_radius, far_only, falloff, None)
    g = _load_input(gbuffer, o, camera=camera, depth_channel=depth_channel,
                    background=background, normals_path=normals_path,
                    normals_channel=normals_channel, normals_space=normals_space)
    s = s.replace(radius=_radius_note(g, radius, o))
    res = _run_ao(g, method, s, impl, o, threads, bent_normals=bent_out is not None)
    _save_ao(out, res.visibility, bits)
    if png:
        _save_ao(png, res.visibility, bits)
    if bent_out:
        from .io.ao import save_bent_normals
        save_bent_normals(bent_out, res.bent_normals)
    line = (f"wrote {out}: {method} ({res.impl}), N={s.directions}, R={s.radius:.4g}, "
            f"{_seconds(res)}")
    if bent_out:
        line += f"; bent normals to {bent_out}"
    if show_stats and not o.as_json:
        line += "\n" + "\n".join(f"  {k}: {v}" for k, v in res.stats.items())
    payload = {"out": out, "png": png, "bent_normals": bent_out, "method": method,
               "impl": res.impl,
               "directions": s.directions, "radius": s.radius, "seconds": res.seconds,
               "compiled": res.compiled, "shape": list(res.visibility.shape),
               "mean_visibility": float(res.visibility.mean())}
    if show_stats or o.as_json:
        payload["stats"] = res.stats
    o.result(line, payload)


@main.group()
def vectors():
    """Golden vectors of every stage, for checking a port (docs/ALGORITHM.md)."""


@vectors.command("export")
@click.argument("folder", type=click.Path(file_okay=False))
@click.option("--case", "cases", multiple=True, help="Only this case (repeat).")
@output_options
def vectors_export(folder, cases, quiet, no_progress, as_json):
    """Regenerate the golden vectors from the NumPy reference into FOLDER
    (<case>.npz per case and manifest.json)."""
    from .porting import golden
    o = _output(quiet, no_progress, as_json)
    names = list(cases or golden.CASES)
    out = golden.write(folder, cases=list(cases) or None)
    o.result(f"wrote {', '.join(names)} to {out}", {"folder": str(out), "cases": names})


@vectors.command("check")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.argument("port_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--case", "cases", multiple=True, help="Only this case (repeat).")
@click.option("--float32", "float32", is_flag=True,
              help="A float32 port: compare only ao_far and ao, by their mean difference "
                   "and worst pixel (docs/ALGORITHM.md, \"Precision\").")
@output_options
def vectors_check(folder, port_dir, cases, float32, quiet, no_progress, as_json):
    """Compare a port's outputs PORT_DIR/<case>.npz with the golden vectors in FOLDER
    (as written by `ssffao vectors export`), stage by stage; exit 1 naming the first
    stage, case, array and index that differ (on stderr; with --json, a JSON object with
    "ok" and "problems" on stdout)."""
    from .porting import golden
    o = _output(quiet, no_progress, as_json)
    if not (Path(folder) / "manifest.json").is_file():
        raise click.ClickException(f"{folder} has no manifest.json: write the golden "
                                   "vectors with `ssffao vectors export FOLDER`")
    checked = list(cases) or list(golden.load_manifest(folder)["cases"])
    problems = golden.check_port(port_dir, data_dir=folder, cases=list(cases) or None,
                                 float32=float32)
    if problems:
        if o.as_json:
            o.result("", {"ok": False, "cases": checked, "problems": problems})
        else:
            click.echo(f"FAIL: {len(problems)} problem(s), the first failing stage first:",
                       err=True)
            for msg in problems:
                click.echo("  " + msg, err=True)
        sys.exit(1)
    o.result("OK: " + ("ao_far and ao agree with the golden vectors within float32's "
                       "bounds" if float32 else
                       "every provided array agrees with the golden vectors"),
             {"ok": True, "cases": checked, "problems": []})


def _register_optional_commands():
    """Commands that live in their own modules: a missing third-party dependency of one
    only disables that command; an error of the package itself is raised."""
    for module, name in (("ssffao.cli_bake", "bake"), ("ssffao.cli_bench", "bench")):
        try:
            mod = __import__(module, fromlist=[name])
        except ModuleNotFoundError as exc:
            if (exc.name or "ssffao").split(".")[0] == "ssffao":
                raise
            continue
        main.add_command(getattr(mod, name))


_register_optional_commands()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
