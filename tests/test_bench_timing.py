"""The ray tracer's full-frame time in the benchmark: its per-frame cost plus the frame's
rays at the rate measured on the rays alone (no timing is checked against a clock)."""

import types

import numpy as np
import pytest

from ssffao.bench import timing
from ssffao.bench.timing import time_raytrace
from ssffao.evaluation import scene_gbuffer
from ssffao.falloff import make_falloff
from ssffao.raytrace import TraceStats, screen_space_reference


@pytest.fixture(scope="module")
def boxes():
    g = scene_gbuffer("boxes", size=(48, 27))
    f = make_falloff("rational", g.radius)
    rows, cols = np.nonzero(np.isfinite(g.depth[g.inner]))
    return g, f, rows[::7][:100], cols[::7][:100]


def test_tracer_values_are_the_subsets_and_its_rate_counts_the_repeats(boxes):
    """The values are the tracer's at the subset with the given seed (the timing runs
    after it change nothing), and the subset is traced again until ``timed_rays``."""
    g, f, rows, cols = boxes
    values, seconds, st = time_raytrace(g, f, 8, rows, cols, seed=5, cores=2, timed_rays=5000)
    expect = screen_space_reference(g, f, rays=8, seed=5, pixels=(rows, cols), processes=1)
    np.testing.assert_array_equal(values, expect)
    # 800 rays a pass: the subset once, then 6 times more (5600 >= 5000)
    assert st["rays_timed"] == 5600 and st["receivers_timed"] == 100
    assert st["receivers"] == int(np.isfinite(g.depth[g.inner]).sum())
    assert st["fixed_seconds"] > 0 and st["rays_per_second"] > 0
    assert seconds == pytest.approx(st["fixed_seconds"] + st["receivers"] * 8
                                    / (2 * st["rays_per_second"]))
    _, _, once = time_raytrace(g, f, 8, rows, cols, seed=5, timed_rays=800)
    assert once["rays_timed"] == 800


def test_trace_stats_time_the_build_apart_from_the_rays(boxes):
    g, f, rows, cols = boxes
    _, st = screen_space_reference(g, f, rays=4, pixels=(rows, cols), processes=1,
                                   return_stats=True)
    assert st.rays == 400 and st.setup_seconds > 0 and st.trace_seconds > 0
    assert st.setup_seconds + st.trace_seconds <= st.seconds * (1 + 1e-9)


def test_tracer_time_is_per_frame_cost_plus_frame_rays_at_the_rays_rate(boxes, monkeypatch):
    """With a tracer whose calls take 2 s plus 1 ms a ray on a fake clock (the second
    call's per-frame cost 3 s), the estimate is 2 s + the frame's rays at 1000 rays/s over
    the cores: the rate from the rays' time alone, the smaller per-frame cost."""
    g, f, rows, cols = boxes
    clock = [0.0]
    calls = []

    def fake_reference(gbuffer, falloff, *, rays, seed, pixels, processes, return_stats):
        n = len(pixels[0])
        fixed = 2.0 if not calls else 3.0
        calls.append(n)
        clock[0] += fixed + 1e-3 * n * rays
        st = TraceStats(rays=n * rays, seconds=fixed + 1e-3 * n * rays, processes=1,
                        setup_seconds=fixed, trace_seconds=1e-3 * n * rays)
        return np.zeros(n), st

    import ssffao.raytrace
    monkeypatch.setattr(ssffao.raytrace, "screen_space_reference", fake_reference)
    monkeypatch.setattr(timing, "time", types.SimpleNamespace(perf_counter=lambda: clock[0]))
    _, seconds, st = time_raytrace(g, f, 8, rows, cols, cores=4, timed_rays=2000)
    assert calls == [100, 200]                      # 800 rays, then 1600 more
    assert st["rays_timed"] == 2400
    assert st["rays_per_second"] == pytest.approx(1000.0)
    assert st["fixed_seconds"] == pytest.approx(2.0)
    assert seconds == pytest.approx(2.0 + st["receivers"] * 8 / (1000.0 * 4))


def test_tracer_time_of_no_receivers_is_its_per_frame_cost(boxes):
    g, f, _, _ = boxes
    empty = np.zeros(0, np.int64)
    values, seconds, st = time_raytrace(g, f, 8, empty, empty, timed_rays=100)
    assert values.shape == (0,) and st["rays_timed"] == 0
    assert np.isfinite(seconds) and seconds == pytest.approx(st["fixed_seconds"])


def test_tracer_timed_rays_is_an_option_and_must_be_positive():
    from ssffao.bench import config_from_options, quick_config
    assert quick_config().tracer_timed_rays == timing.TIMED_RAYS
    assert config_from_options("quick", tracer_timed_rays="5000").tracer_timed_rays == 5000
    with pytest.raises(ValueError, match="tracer_timed_rays"):
        quick_config(tracer_timed_rays=0)
    # the CLI's help states the default without importing the benchmark (a literal there)
    from ssffao.cli_bench import bench
    help_text = next(p.help for p in bench.params if p.name == "tracer_timed_rays")
    assert f"default {timing.TIMED_RAYS})" in help_text
