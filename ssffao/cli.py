"""The ``ssffao`` command (thin: it parses, calls the library, reports)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click
import numpy as np

from . import __version__
from .falloff import FALLOFF_NAMES
from .settings import METHODS


class SsffaoError(click.ClickException):
    """An error the user can act on: printed as one line, exit status 1."""


def _fail(exc: Exception):
    raise SsffaoError(str(exc)) from None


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


def _load_gbuffer(path):
    from .gbuffer import load_gbuffer
    try:
        return load_gbuffer(path)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        _fail(exc)


def _radius(radius, gbuffer, what="the AO radius"):
    if radius is not None:
        return radius
    if gbuffer.radius is not None:
        return gbuffer.radius
    d = gbuffer.depth[np.isfinite(gbuffer.depth)]
    if d.size == 0:
        return 1.0
    r = float(0.25 * np.median(d))
    click.echo(f"note: no --radius given and none stored in the G-buffer; using {r:.4g} "
               f"(a quarter of the median depth) as {what}", err=True)
    return r


def _save_npy(path, array):
    from .io import save_ao
    try:
        save_ao(path, array)
    except (OSError, ValueError) as exc:
        _fail(exc)


def _write_pictures(out: Path, gbuffer, visibility):
    from .metrics import save_png
    from .viz import depth_image, normals_image
    save_png(out / "ao.png", visibility)
    rs, cs = gbuffer.inner
    save_png(out / "depth.png", depth_image(gbuffer.depth[rs, cs]))
    save_png(out / "normals.png", normals_image(gbuffer.view_normals()[rs, cs]))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="ssffao")
def main():
    """Screen-Space Far-Field Ambient Obscurance (Timonen, HPG 2013).

    Start with `ssffao demo`; every command has --help.
    """


_ao_options = [
    click.option("--method", type=click.Choice(METHODS), default="ssffao", show_default=True),
    click.option("--directions", type=int, default=16, show_default=True,
                 help="N screen half-directions (16 = the paper's K = 8x2)."),
    click.option("--b0", type=int, default=10, show_default=True, help="Proxy bin length."),
    click.option("--views", type=click.IntRange(1, 2), default=1, show_default=True),
    click.option("--lod/--no-lod", default=True, show_default=True),
    click.option("--near-radius", type=float, default=16.0, show_default=True,
                 help="Dense near-field radius (pixels)."),
    click.option("--far-only", is_flag=True, help="Far-field component only."),
    click.option("--falloff", type=click.Choice(FALLOFF_NAMES), default="rational",
                 show_default=True),
    click.option("--radius", type=float, default=None,
                 help="Falloff radius R (default: the G-buffer's, else a quarter of the "
                      "median depth)."),
    click.option("--impl", type=click.Choice(["fast", "reference"]), default="fast",
                 show_default=True),
]


def ao_options(f):
    for opt in reversed(_ao_options):
        f = opt(f)
    return f


def _settings(gbuffer, directions, b0, views, lod, near_radius, far_only, falloff, radius):
    from .settings import Settings
    try:
        return Settings(directions=directions, b0=b0, views=views, lod=lod,
                        near_radius=near_radius, far_only=far_only, falloff=falloff,
                        radius=_radius(radius, gbuffer))
    except (TypeError, ValueError) as exc:
        _fail(exc)


def _run_ao(gbuffer, method, settings, impl):
    import warnings
    from .api import compute_ao
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = compute_ao(gbuffer, method=method, settings=settings, impl=impl)
        except (TypeError, ValueError) as exc:
            _fail(exc)
    for w in caught:
        click.echo(f"note: {w.message}", err=True)
    return res


@main.command()
@click.option("--out", type=click.Path(file_okay=False), default="ssffao-demo", show_default=True,
              help="Folder for the images.")
@click.option("--size", callback=_size, default="640x360", show_default=True,
              help="Inner image size WxH.")
@click.option("--scene", default="courtyard", show_default=True,
              help="Built-in procedural scene: courtyard, terrain, boxes or canyon.")
@click.option("--impl", type=click.Choice(["fast", "reference"]), default="fast",
              show_default=True)
def demo(out, size, scene, impl):
    """Render a built-in scene and write its AO, depth and normal images."""
    from .gbuffer import save_gbuffer
    from .scenes.procedural import procedural_scene
    from .scenes.render import render_scene
    from .settings import Settings
    try:
        spec = procedural_scene(scene)
    except ValueError as exc:
        _fail(exc)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    click.echo(f"rendering the {spec.name} scene at {size[0]}x{size[1]} (+10% guard band)...")
    g = render_scene(spec, size=size, guard=0.1)
    save_gbuffer(out / "gbuffer.npz", g)
    click.echo(f"computing AO (ssffao, N=16, B0=10, rational falloff, R={spec.radius:g})...")
    res = _run_ao(g, "ssffao", Settings(radius=spec.radius), impl)
    _save_npy(out / "ao.npy", res.visibility)
    _write_pictures(out, g, res.visibility)
    click.echo(f"AO in {res.seconds:.2f} s ({res.impl}); wrote {out}/ao.png, depth.png, "
               f"normals.png, ao.npy, gbuffer.npz")


@main.command()
@click.argument("mesh", nargs=-1, type=click.Path())
@click.option("--scene", default=None,
              help="Instead of MESH: a procedural scene (courtyard, terrain, boxes, canyon) or "
                   "a shared real scene (sponza, sibenik, conference, cornell-box, bunny, "
                   "dragon, terrain) as shared:NAME, with its own camera unless given.")
@click.option("--eye", callback=_triple("--eye"), default=None, help="Camera position X,Y,Z.")
@click.option("--target", callback=_triple("--target"), default=None, help="Look-at X,Y,Z.")
@click.option("--up", callback=_triple("--up"), default="0,1,0", show_default=True)
@click.option("--vfov", type=float, default=None, help="Vertical field of view of the inner "
              "image (degrees).")
@click.option("--size", callback=_size, default="320x180", show_default=True,
              help="Inner image size WxH.")
@click.option("--guard", type=float, default=0.1, show_default=True,
              help="Guard band per side, as a fraction of the inner size.")
@click.option("--radius", type=float, default=None, help="AO radius to store with the "
              "G-buffer (default: the scene's).")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="G-buffer .npz.")
def render(mesh, scene, eye, target, up, vfov, size, guard, radius, out):
    """Render MESH (several files concatenate) to a G-buffer .npz."""
    from .gbuffer import save_gbuffer
    from .scenes.render import render_gbuffer
    spec = None
    if scene is not None:
        if mesh:
            raise click.UsageError("give either MESH files or --scene, not both")
        from .scenes.mesh import shared_scene
        from .scenes.procedural import procedural_scene
        try:
            spec = (shared_scene(scene[7:]) if scene.startswith("shared:")
                    else procedural_scene(scene))
        except (ValueError, FileNotFoundError) as exc:
            _fail(exc)
        geometry = spec.mesh
        eye = eye or spec.eye
        target = target or spec.target
        vfov = vfov or spec.vfov_deg
        radius = radius or spec.radius
    else:
        if not mesh:
            raise click.UsageError("give MESH files or --scene")
        if eye is None or target is None:
            raise click.UsageError("--eye and --target are required with MESH files")
        from .scenes.mesh import load_mesh
        try:
            geometry = load_mesh(mesh)
        except (ValueError, FileNotFoundError) as exc:
            _fail(exc)
        vfov = vfov or 60.0
    if not 0 < vfov < 180:
        raise click.BadParameter("--vfov must be between 0 and 180 degrees")
    if not 0 <= guard <= 1:
        raise click.BadParameter("--guard must be a fraction between 0 and 1")
    try:
        g = render_gbuffer(geometry, eye, target, vfov_deg=vfov, size=size, guard=guard, up=up,
                           radius=radius)
        save_gbuffer(out, g)
    except (ValueError, OSError) as exc:
        _fail(exc)
    sky = float(np.mean(np.isinf(g.depth[g.inner])))
    click.echo(f"wrote {out}: {g.shape[1]}x{g.shape[0]} (inner {size[0]}x{size[1]}, guard "
               f"{g.gx}x{g.gy}), sky {100 * sky:.1f}%")


@main.command()
@click.argument("gbuffer", type=click.Path())
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="AO visibility .npy (float32, inner size).")
@click.option("--rays", type=click.IntRange(1), default=256, show_default=True,
              help="Rays per pixel.")
@click.option("--falloff", type=click.Choice(FALLOFF_NAMES), default="rational",
              show_default=True)
@click.option("--radius", type=float, default=None)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--mesh", "meshes", multiple=True, type=click.Path(),
              help="Trace these mesh files (object-space reference) instead of the depth "
                   "buffer; the G-buffer must come from `ssffao render` (it stores the view).")
@click.option("--processes", type=click.IntRange(1), default=None,
              help="Worker processes (default: all cores).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Also write the AO as a PNG.")
def reference(gbuffer, out, rays, falloff, radius, seed, meshes, processes, png):
    """Ray-traced reference AO of a G-buffer (screen-space, or object-space with --mesh)."""
    from .falloff import make_falloff
    from .raytrace import object_space_reference, screen_space_reference
    g = _load_gbuffer(gbuffer)
    try:
        f = make_falloff(falloff, _radius(radius, g))
        if meshes:
            if g.view_matrix is None:
                raise ValueError(f"{gbuffer} has no view_matrix; render it with `ssffao render` "
                                 "to use the object-space reference")
            from .scenes.mesh import load_mesh
            from .scenes.render import mesh_to_view
            mesh_view = mesh_to_view(load_mesh(meshes), g.view_matrix)
            a, stats = object_space_reference(g, mesh_view, f, rays=rays, seed=seed,
                                              processes=processes, progress=True,
                                              return_stats=True)
        else:
            a, stats = screen_space_reference(g, f, rays=rays, seed=seed, processes=processes,
                                              progress=True, return_stats=True)
    except (ValueError, FileNotFoundError) as exc:
        _fail(exc)
    vis = (1 - a).astype(np.float32)
    _save_npy(out, vis)
    if png:
        from .metrics import save_png
        save_png(png, vis)
    kind = "object-space" if meshes else "screen-space"
    click.echo(f"wrote {out}: {kind} reference, {rays} rays/pixel, {stats.rays:,} rays in "
               f"{stats.seconds:.1f} s ({stats.rays_per_second / 1e6:.2f} M rays/s on "
               f"{stats.processes} processes)")


@main.command()
@click.argument("ao", type=click.Path())
@click.argument("ref", type=click.Path())
@click.option("--gbuffer", type=click.Path(), default=None,
              help="Evaluate only its inner non-sky pixels.")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="Write the 'error x 5' image (PNG).")
@click.option("--heatmap", type=click.Path(dir_okay=False), default=None,
              help="Write a signed error heat map (PNG).")
def compare(ao, ref, gbuffer, out, heatmap):
    """Compare two AO images; print one JSON line with e_A and e_5 (fractions)."""
    from .io import load_ao
    from .metrics import error_heatmap, error_image, error_summary, save_png
    try:
        a, r = load_ao(ao), load_ao(ref)
    except (OSError, ValueError) as exc:
        _fail(exc)
    mask = None
    if gbuffer:
        g = _load_gbuffer(gbuffer)
        mask = np.isfinite(g.depth[g.inner])
        if mask.shape != a.shape:
            _fail(ValueError(f"{gbuffer} has inner size {mask.shape}, {ao} has {a.shape}"))
    try:
        summary = error_summary(r, a, mask=mask)
    except ValueError as exc:
        _fail(exc)
    if out:
        save_png(out, error_image(r, a, mask=mask))
    if heatmap:
        save_png(heatmap, error_heatmap(r, a, mask=mask))
    click.echo(json.dumps(summary))


@main.command()
@click.argument("gbuffer", type=click.Path())
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="AO visibility .npy (float32, inner size).")
@ao_options
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Also write the AO as a PNG.")
@click.option("--stats", "show_stats", is_flag=True, help="Print what was sampled and skipped.")
def ao(gbuffer, out, method, directions, b0, views, lod, near_radius, far_only, falloff,
       radius, impl, png, show_stats):
    """Compute AO of a G-buffer."""
    g = _load_gbuffer(gbuffer)
    s = _settings(g, directions, b0, views, lod, near_radius, far_only, falloff, radius)
    res = _run_ao(g, method, s, impl)
    _save_npy(out, res.visibility)
    if png:
        from .metrics import save_png
        save_png(png, res.visibility)
    click.echo(f"wrote {out}: {method} ({res.impl}), N={s.directions}, {res.seconds:.2f} s")
    if show_stats:
        click.echo(json.dumps(res.stats))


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
