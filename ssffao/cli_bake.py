"""The ``ssffao bake`` command: AO for many frames (see :mod:`ssffao.bake`)."""

from __future__ import annotations

import collections
import time
import warnings

import click

# ``ssffao.cli`` registers this module's ``bake`` when it is imported. If this module is
# imported first, the import of ``ssffao.cli`` below runs that registration while this
# module is still half-initialised: this placeholder is what it finds, and the real
# command replaces it at the end of the module.
bake = click.Command("bake", help="(loading)")

from .bake.methods import BAKE_METHODS, DEFAULT_RAYS, OBJECT_SPACE  # noqa: E402
from .cli import (SsffaoError, _output, _size, _triple, ao_options, main,  # noqa: E402
                  output_options)


def _bake_ao_options(f):
    """The AO options of ``ssffao ao``, with ``--method`` offering the object-space tracer
    too."""
    f = ao_options(f)
    for p in f.__click_params__:
        if p.name == "method":
            p.type = click.Choice(BAKE_METHODS)
            p.help = (f"AO method; {OBJECT_SPACE!r} (mesh inputs only) ray traces the mesh "
                      "itself, with --rays rays per pixel.")
    return f


def _bake_settings(directions, b0, views, lod, near_radius, far_only, falloff, radius):
    from .settings import Settings
    try:
        return Settings(directions=directions, b0=b0, views=views, lod=lod,
                        near_radius=near_radius, far_only=far_only, falloff=falloff,
                        radius=1.0 if radius is None else radius)
    except (TypeError, ValueError) as exc:
        raise SsffaoError(str(exc)) from None


def _warnings_as_notes(caught, o) -> None:
    """The frames' warnings (a guard band too narrow, ...) as notes, which --quiet
    silences: each message once, with how many frames gave it."""
    counts = collections.Counter(str(w.message) for w in caught)
    for message, n in counts.items():
        o.note(message + (f" ({n} frames)" if n > 1 else ""))


def _orbit(frames, radius, height, start, target, up, vfov):
    given = {"--orbit-radius": radius, "--orbit-height": height, "--orbit-start": start,
             "--target": target}
    if frames is None:
        extra = [k for k, v in given.items() if v is not None]
        if extra:
            raise click.UsageError(f"{', '.join(extra)} need --orbit-frames")
        return None
    orbit = {"frames": frames, "radius": radius, "height": height, "start_deg": start,
             "target": target, "vfov_deg": vfov, "up": up}
    return {k: v for k, v in orbit.items() if v is not None}


@click.command("bake")
@click.argument("inputs", nargs=-1, required=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output folder: <frame>.npy|.exr, <frame>.png, <frame>.json and "
                   "manifest.jsonl.")
@click.option("--camera", type=click.Path(dir_okay=False), default=None,
              help="Camera JSON of the depth images, or a camera path for a mesh (a JSON "
                   "list of {eye, target, up?, vfov_deg?}, one such object, or "
                   "{\"orbit\": {...}}).")
@click.option("--channel", "depth_channel", default=None,
              help="Depth images: the EXR channel (or .npz array) of the depth (default: Z, "
                   "*.Depth.Z, depth.V, Y or the only one).")
@click.option("--background", type=float, default=None,
              help="Depth images: the depth at or beyond which a pixel is sky (default "
                   "1e10, Blender's background; 'inf' keeps every finite depth).")
@click.option("--normals", "normals_template", default=None, metavar="TEMPLATE",
              help="Depth images: each one's normal pass, {stem} standing for the image's "
                   "name, relative to its folder ('{stem}.normals.exr'; '{stem}.exr' with "
                   "--normals-channel reads a multilayer EXR's own pass).")
@click.option("--normals-channel", default=None,
              help="EXR layer of the normals (default: *.Normal, N, XYZ or RGB).")
@click.option("--normals-space", type=click.Choice(["view", "world"]), default=None,
              help="world: rotate by the camera JSON's camera_to_world (Blender's normal "
                   "pass is world-space; default view).")
@click.option("--resume", is_flag=True,
              help="Skip frames already finished with the same settings.")
@click.option("--dask-scheduler", "scheduler", metavar="ADDR", default=None,
              help="Run one Dask task per frame on this scheduler (tcp://host:8786); the "
                   "output folder must be shared storage.")
@click.option("--orbit-frames", type=click.IntRange(1), default=None,
              help="Orbit the mesh with this many frames.")
@click.option("--orbit-radius", type=float, default=None,
              help="Orbit radius (default for scene:NAME: the circle through its own "
                   "camera, shrunk about it until clear of the scene; see docs/baking.md).")
@click.option("--orbit-height", type=float, default=None,
              help="Eye height above the target (default 0, or the scene's orbit's).")
@click.option("--orbit-start", type=float, default=None,
              help="Angle of frame 0, degrees (default 0, or the scene camera's).")
@click.option("--target", callback=_triple("--target"), default=None,
              help="Orbit target X,Y,Z (default for scene:NAME: the centre of its "
                   "orbit).")
@click.option("--up", callback=_triple("--up"), default=None, help="Up vector (0,1,0).")
@click.option("--vfov", type=float, default=None,
              help="Vertical field of view of orbit frames and of path cameras without "
                   "one (default 60, or the scene's).")
@click.option("--size", callback=_size, default="320x180", show_default=True,
              help="Inner size WxH of mesh frames.")
@click.option("--guard", type=click.FloatRange(0, 1), default=0.1, show_default=True,
              help="Guard band of mesh frames per side, as a fraction of the inner size.")
@click.option("--format", "fmt", type=click.Choice(["npy", "exr"]), default="npy",
              show_default=True, help="Format of the float AO files.")
@click.option("--threads", type=click.IntRange(1), default=None,
              help="Numba threads per frame (default: all cores); tracing processes per "
                   "frame with --method object-space.")
@click.option("--rays", type=click.IntRange(1), default=None,
              help=f"Rays per pixel of --method object-space (default {DEFAULT_RAYS}).")
@click.option("--seed", type=click.IntRange(0), default=None,
              help="Seed of the rays of --method object-space (default 0).")
@click.option("--bent-normals", "bent_normals", is_flag=True,
              help="Also write each frame's bent normals (<name>.bent.npy or .exr: unit "
                   "view-space vectors, the mean unoccluded direction).")
# the bar is on by default; --progress is still accepted (it was once the pair's other half)
@click.option("--progress", "_progress", is_flag=True, hidden=True)
@_bake_ao_options
@output_options
def bake(inputs, out_dir, camera, depth_channel, background, normals_template,
         normals_channel, normals_space, resume, scheduler, orbit_frames, orbit_radius,
         orbit_height, orbit_start, target, up, vfov, size, guard, fmt, threads, rays, seed,
         bent_normals, _progress, method, directions, b0, views, lod, near_radius, far_only,
         falloff, radius,
         impl, quiet, no_progress, as_json):
    """Bake AO for many frames: G-buffer .npz files, depth images with a camera JSON,
    folders and globs of them, or a mesh (files, scene:NAME or shared:NAME) along a
    camera path or orbit.

    Exit status 0 when every frame is done or skipped, 1 when any failed (the manifest
    has its error; each failure is also one line on stderr, with --quiet too).
    """
    from . import bake as bk
    o = _output(quiet, no_progress, as_json)
    if method != OBJECT_SPACE:
        given = [k for k, v in (("--rays", rays), ("--seed", seed)) if v is not None]
        if given:
            raise click.UsageError(f"{', '.join(given)} need --method {OBJECT_SPACE}")
    settings = _bake_settings(directions, b0, views, lod, near_radius, far_only, falloff,
                              radius)
    orbit = _orbit(orbit_frames, orbit_radius, orbit_height, orbit_start, target, up, vfov)
    if vfov is not None and not 0 < vfov < 180:
        raise click.BadParameter("--vfov must be between 0 and 180 degrees")
    view_defaults = {k: v for k, v in (("vfov_deg", vfov), ("up", up)) if v is not None}
    if radius is None:
        o.note("no --radius given; each frame uses the radius stored with its G-buffer or "
               "scene, else a quarter of its median depth (the manifest records it)")
    compiling = False
    if method != OBJECT_SPACE and impl == "fast":
        from ._jitcache import kernels_cached
        from .cli import _compile_note
        compiling = not kernels_cached(method)
        if compiling:
            o.status(_compile_note(method))
    t0 = time.perf_counter()
    caught = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rows = bk.bake(inputs, out_dir, settings=settings, method=method, impl=impl,
                           resume=resume, scheduler=scheduler, progress=o.progress, camera=camera,
                           orbit=orbit, view_defaults=view_defaults, size=size, guard=guard,
                           fmt=fmt, auto_radius=radius is None, threads=threads,
                           rays=DEFAULT_RAYS if rays is None else rays,
                           seed=0 if seed is None else seed, bent_normals=bent_normals,
                           depth_options=dict(channel=depth_channel, background=background,
                                              normals=normals_template,
                                              normals_channel=normals_channel,
                                              normals_space=normals_space))
    except KeyboardInterrupt:
        click.echo(f"interrupted; finished frames are in {out_dir}/{bk.MANIFEST_NAME}: "
                   "rerun with --resume to go on", err=True)
        raise SystemExit(130) from None
    except (ValueError, TypeError, OSError, ImportError, bk.FolderInUseError) as exc:
        raise SsffaoError(str(exc)) from None
    finally:
        _warnings_as_notes(caught, o)
    elapsed = time.perf_counter() - t0
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "skipped", "failed")}
    if compiling and counts["ok"] and not scheduler:
        from ._jitcache import mark_compiled
        mark_compiled(method)
    for r in rows:
        if r["status"] == "failed":
            click.echo(f"failed: {r['frame']}: {r['error']}", err=True)
    rate = counts["ok"] / (elapsed / 60) if elapsed > 0 else 0.0
    line = (f"baked {len(rows)} frame{'s' if len(rows) != 1 else ''} into {out_dir}: "
            f"{counts['ok']} done, {counts['skipped']} skipped, {counts['failed']} failed in "
            f"{elapsed:.1f} s ({rate:.1f} frames/min)")
    o.result(line, {"out": out_dir, "manifest": f"{out_dir}/{bk.MANIFEST_NAME}",
                    "frames": len(rows), "done": counts["ok"], "skipped": counts["skipped"],
                    "failed": counts["failed"], "seconds": elapsed,
                    "frames_per_minute": rate,
                    "failures": [{"frame": r["frame"], "error": r["error"]} for r in rows
                                 if r["status"] == "failed"]})
    if counts["failed"]:
        raise SystemExit(1)


main.add_command(bake)
