"""The fast path does the far-field work the method prescribes, no more and no less.

A sample that does not raise the horizon changes no obscurance, so the fast == reference
tests would not notice a fast path that took extra far-field samples (or lost a skip of
them): only its time would. Timing belongs in benchmarks; the count of samples does not.
The scalar reference's far march (:func:`ssffao.reference.one_receiver.far_march`) lists
every far-field sample it takes in its ``trace``; over every receiver and half-direction
of a frame their number must be the fast path's ``stats["far_samples"]``.

The reach skip (``skip_unreachable``, finite-support falloffs) ends the fast march where
the reference marches on through samples that add nothing, so it is off here; what it
saves is checked in ``tests/property/test_prop_skips.py``.
"""

import dataclasses

from hypothesis import given, settings as hsettings, strategies as st

from ssffao import testing as T
from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.gbuffer import unit_scale
from ssffao.reference import one_receiver as O
from ssffao.reference.receivers import receivers
from ssffao.settings import Settings


def reference_far_samples(g, s):
    """Far-field samples of the scalar reference over every receiver of ``g``, summed."""
    proxies = O.proxies_for(g, s)
    rec = receivers(unit_scale(g, s)[0])
    total = 0
    for row, col in zip(rec.rows, rec.cols):
        trace = {}
        O.receiver_obscurance(g, s, row=int(row), col=int(col), proxies=proxies,
                              trace=trace)
        total += sum(len(samples) for samples in trace.values())
    return total


@hsettings(max_examples=8, deadline=None)
@given(data=st.data())
def test_the_fast_path_takes_the_references_far_field_samples(data):
    g = data.draw(T.gbuffers(inner=(6, 12), guard=(0, 4)))
    s = data.draw(T.settings(scale=T.scene_scale(g), directions=(4, 8)))
    s = dataclasses.replace(s, skip_unreachable=False)
    fast = ambient_obscurance(g, s).stats
    assert fast["far_samples"] == reference_far_samples(g, s), (
        f"far-field samples: fast {fast['far_samples']}, reference "
        f"{reference_far_samples(g, s)} ({s})")


def test_a_frame_with_depth_jumps_takes_the_references_far_field_samples():
    """A fixed case with far-field samples to spare: the boxes scene's depth jumps split
    bins (a split bin's leaves are samples too) and its floor reaches far."""
    g = scene_gbuffer("boxes", size=(24, 14), guard=0.25)
    s = Settings(radius=g.radius, directions=8, skip_unreachable=False)
    fast = ambient_obscurance(g, s).stats
    assert fast["far_samples"] > 0 and fast["split_tests"] > 0
    assert fast["far_samples"] == reference_far_samples(g, s)
