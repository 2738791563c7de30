"""The benchmark's targets (data) are evaluated as their bounds say (no timing is run)."""

import pytest

from ssffao.bench import TARGETS, Target, check_targets

ALL = ("ours N=16", "ours N=32", "mipmap N=16", "dense N=32", "ray-traced 64 rpp")


def _rows(scene="s", **by_method):
    base = dict(ms=10.0, e_A=0.005, e_5=0.995)
    return [dict(scene=scene, size="64x36", falloff="rational", method=m,
                 **{**base, **by_method.get(m, {})}) for m in ALL]


def _by_target(entries):
    return {e["target"]: e for e in entries}


def test_every_target_is_checked_once_per_case_in_table_order():
    entries = check_targets(_rows("a") + _rows("b"))
    assert [e["target"] for e in entries] == [t.name for t in TARGETS] * 2
    assert [e["scene"] for e in entries] == ["a"] * len(TARGETS) + ["b"] * len(TARGETS)


def test_a_target_needs_both_of_its_methods():
    rows = [r for r in _rows() if r["method"] != "mipmap N=16"]
    names = {e["target"] for e in check_targets(rows)}
    assert not any("mipmap16" in n for n in names)
    assert "ours32 >= 20x faster than dense32" in names


@pytest.mark.parametrize("ours_ms, passed", [(12.9, True), (13.0, True), (13.1, False)])
def test_time_ratio_is_at_most_its_bound(ours_ms, passed):
    rows = _rows(**{"ours N=16": dict(ms=ours_ms)})
    e = _by_target(check_targets(rows))["ours16 time <= 1.3 x mipmap16"]
    assert e["value"] == pytest.approx(ours_ms / 10.0) and e["passed"] is passed
    assert ("over the bound" in e["detail"]) is not passed


@pytest.mark.parametrize("dense_ms, passed", [(21.0, True), (19.0, False)])
def test_speedup_is_at_least_its_bound(dense_ms, passed):
    rows = _rows(**{"ours N=32": dict(ms=1.0), "dense N=32": dict(ms=dense_ms)})
    e = _by_target(check_targets(rows))["ours32 >= 20x faster than dense32"]
    assert e["value"] == pytest.approx(dense_ms) and e["passed"] is passed
    assert ("short by" in e["detail"]) is not passed


def test_error_gaps_strict_and_within():
    # equal e_A: "below" fails (strict), "within 0.2 points" passes
    t = _by_target(check_targets(_rows()))
    assert t["ours16 e_A < mipmap16 e_A"]["passed"] is False
    assert t["ours32 e_A within 0.2 points of dense32"]["passed"] is True
    worse = _rows(**{"ours N=32": dict(e_A=0.0075)})  # 0.25 points worse than dense
    e = _by_target(check_targets(worse))["ours32 e_A within 0.2 points of dense32"]
    assert e["value"] == pytest.approx(0.25) and not e["passed"]
    assert "the tracer's own" in t["ours16 e_A < ray-traced 64 rpp e_A"]["detail"]


def test_absolute_bounds_in_percent():
    rows = _rows(**{"ours N=16": dict(e_A=0.011, e_5=0.98)})
    t = _by_target(check_targets(rows))
    assert t["ours16 e_A <= 1.0%"]["value"] == pytest.approx(1.1)
    assert not t["ours16 e_A <= 1.0%"]["passed"] and t["ours32 e_A <= 0.8%"]["passed"]
    assert not t["ours16 e<5% >= 99%"]["passed"] and t["ours32 e<5% >= 99%"]["passed"]


def test_targets_as_data_can_be_replaced():
    mine = (Target("ours16 twice as fast as ours32", "speedup", "ours N=16", "ours N=32", 2.0),)
    rows = _rows(**{"ours N=32": dict(ms=30.0)})
    (e,) = check_targets(rows, mine)
    assert e["passed"] and e["value"] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="unknown target kind"):
        check_targets(rows, (Target("x", "typo", "ours N=16", None, 1.0),))
