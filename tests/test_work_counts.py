"""The fast path does the work the method prescribes, no more and no less.

A sample that does not raise the horizon changes no obscurance, so the fast == reference
tests would not notice a fast path that took extra samples (or lost a skip of
them): only its time would. Timing belongs in benchmarks; the count of samples does not.
The scalar reference's far march (:func:`ssffao.reference.one_receiver.far_march`) lists
every far-field sample it takes in its ``trace``, and both of its marches call
``raise_interval`` once per sample; over every receiver and half-direction of a frame
the near- and far-field counts must be the fast path's ``stats["near_samples"]`` and
``stats["far_samples"]``.

The reach skip (``skip_unreachable``, finite-support falloffs) ends the fast march where
the reference marches on through samples that add nothing, so it is off here; what it
saves is checked in ``tests/property/test_prop_skips.py``.
"""

import dataclasses
from unittest import mock

from hypothesis import given, settings as hsettings, strategies as st

from ssffao import testing as T
from ssffao.evaluation import scene_gbuffer
from ssffao.fast.combine import ambient_obscurance
from ssffao.gbuffer import unit_scale
from ssffao.reference import one_receiver as O
from ssffao.reference.receivers import receivers
from ssffao.settings import Settings


def reference_samples(g, s):
    """``(near, far)``: the scalar reference's near- and far-field samples over every
    receiver of ``g``. Its marches raise (or test) the horizon once per sample, valid or
    not (``raise_interval``); the far march lists its samples in its ``trace``."""
    proxies = O.proxies_for(g, s)
    rec = receivers(unit_scale(g, s)[0])
    calls = [0]
    raise_interval = O.raise_interval

    def counted(*args, **kwargs):
        calls[0] += 1
        return raise_interval(*args, **kwargs)

    far = 0
    with mock.patch.object(O, "raise_interval", counted):
        for row, col in zip(rec.rows, rec.cols):
            trace = {}
            O.receiver_obscurance(g, s, row=int(row), col=int(col), proxies=proxies,
                                  trace=trace)
            far += sum(len(samples) for samples in trace.values())
    return calls[0] - far, far


def _check(g, s):
    fast = ambient_obscurance(g, s).stats
    near, far = reference_samples(g, s)
    assert (fast["near_samples"], fast["far_samples"]) == (near, far), (
        f"(near, far) samples: fast {fast['near_samples'], fast['far_samples']}, "
        f"reference {near, far} ({s})")
    return fast


@hsettings(max_examples=8, deadline=None)
@given(data=st.data())
def test_the_fast_path_takes_the_references_samples(data):
    g = data.draw(T.gbuffers(inner=(6, 12), guard=(0, 4)))
    s = data.draw(T.settings(scale=T.scene_scale(g), directions=(4, 8)))
    _check(g, dataclasses.replace(s, skip_unreachable=False))


def test_a_frame_with_depth_jumps_takes_the_references_samples():
    """A fixed case with samples to spare: the boxes scene's depth jumps split bins (a
    split bin's leaves are samples too), its floor reaches far, and the near field ends
    at 3.5 px, inside a bin."""
    g = scene_gbuffer("boxes", size=(24, 14), guard=0.25)
    for near_radius in (16.0, 3.5):
        s = Settings(radius=g.radius, directions=8, near_radius=near_radius,
                     skip_unreachable=False)
        fast = _check(g, s)
        assert fast["far_samples"] > 0 and fast["split_tests"] > 0
