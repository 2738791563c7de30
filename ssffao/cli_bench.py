"""``ssffao bench``: accuracy per millisecond of every method (see :mod:`ssffao.bench`).

Registered by :func:`ssffao.cli._register_optional_commands`.
"""

from __future__ import annotations

import click

# ``ssffao.cli`` registers this module's ``bench`` when it is imported; if this module is
# imported first, that registration finds this placeholder, and the real command replaces
# it at the end of the module (as in :mod:`ssffao.cli_bake`).
bench = click.Command("bench", help="(loading)")

from .cli import _output, main, output_options  # noqa: E402

__all__ = ["bench"]


@click.command("bench")
@click.option("--quick/--full", "quick", default=True, show_default=True,
              help="Quick: procedural scenes at 320x180, six methods, 2 repeats, a "
                   "512-ray ground truth (a few minutes on two cores). Full: the whole "
                   "grid on the real scenes at 1280x720 and 1920x1080 (days on two cores).")
@click.option("--out", type=click.Path(file_okay=False), default="ssffao-bench",
              show_default=True, help="Output folder.")
@click.option("--scenes", default=None,
              help="Comma-separated scene names, or 'all' for every scene found "
                   "(default: the mode's).")
@click.option("--sizes", default=None, help="Inner sizes WxH[,WxH...] (default: the mode's).")
@click.option("--falloffs", default=None, help="Comma-separated falloff names.")
@click.option("--methods", default=None,
              help="Method names of the full grid, separated by commas (or by ';' when a "
                   "name holds a comma, as 'ours N=16, 2 views' does); 'ours N=16*' takes "
                   "every name starting so (see --list-methods).")
@click.option("--repeats", type=click.IntRange(0), default=None,
              help="Timed runs per method after the warm-up (the median is reported); 0 times the warm-up run itself.")
@click.option("--truth-rays", type=click.IntRange(1), default=None,
              help="Rays per receiver and seed of the ground truth.")
@click.option("--tracer-timed-rays", type=click.IntRange(1), default=None,
              help="Rays the ray tracer's rate is measured on, at least (the subset is "
                   "traced again until then; default 4194304).")
@click.option("--cache", type=click.Path(file_okay=False), default=None,
              help="Cache of G-buffers and references (default: $SSFFAO_CACHE or "
                   "~/.cache/ssffao/data).")
@click.option("--scaling/--no-scaling", default=True, show_default=True,
              help="Run the scaling checks (radius, resolution, threads, skips).")
@click.option("--threads", type=click.IntRange(1), default=None,
              help="Numba threads of every timed run but the thread check, and the cores "
                   "the ray tracer's time is divided by (default: all cores).")
@click.option("--list-methods", is_flag=True, help="Print the method grid and exit.")
@output_options
def bench(quick, out, scenes, sizes, falloffs, methods, repeats, truth_rays, tracer_timed_rays,
          cache, scaling, threads, list_methods, quiet, no_progress, as_json):
    """Time every method against its error; write tables, a CSV and plots to --out.

    Progress lines go to stdout (to stderr with --json, nowhere with --quiet).
    """
    from .bench import FULL_METHODS, QUICK_METHODS, config_from_options, run_benchmark
    o = _output(quiet, no_progress, as_json)
    if list_methods:
        quick_names = {m.name for m in QUICK_METHODS}
        o.result("\n".join(f"{m.name}{'  (quick)' if m.name in quick_names else ''}"
                           for m in FULL_METHODS),
                 {"methods": [{"name": m.name, "family": m.family,
                               "quick": m.name in quick_names} for m in FULL_METHODS]})
        return
    try:
        config = config_from_options("quick" if quick else "full", scenes=scenes, sizes=sizes,
                                     falloffs=falloffs, methods=methods, repeats=repeats,
                                     cache=cache, scaling=scaling, truth_rays=truth_rays,
                                     run_threads=threads,
                                     tracer_timed_rays=tracer_timed_rays)
    except (TypeError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    if o.quiet:
        def log(line):
            pass
    else:
        def log(line):
            click.echo(line, err=o.as_json)
    result = run_benchmark(config, out, log=log)
    targets = result.targets
    o.result(f"tables: {out}/results.md, {out}/results.csv ({len(result.rows)} rows, "
             f"{result.seconds / 60:.1f} min)",
             {"out": out, "results": f"{out}/results.md", "csv": f"{out}/results.csv",
              "rows": result.rows, "truths": result.truths, "targets": targets,
              "targets_passed": sum(t["passed"] for t in targets),
              "targets_checked": len(targets), "scaling": result.scaling,
              "machine": result.machine, "seconds": result.seconds,
              "files": [str(f) for f in result.files]})


main.add_command(bench)
