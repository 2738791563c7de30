"""The benchmark's targets, as data: what each one measures, on which methods, and its
bound; :func:`check_targets` evaluates them on the rows of a run."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Target:
    """One target of the benchmark.

    Parameters
    ----------
    name : str
        The label in the tables (states the bound).
    kind : {"time_ratio", "speedup", "e_A_below", "e_A_within", "e_A_at_most", "e_5_at_least"}
        What is measured: ``ms(method) / ms(other)`` at most ``goal``; ``ms(other) /
        ms(method)`` at least ``goal``; ``e_A(method) - e_A(other)`` in points below
        ``goal`` or at most ``goal``; ``e_A(method)`` in % at most ``goal``;
        ``e<5%(method)`` in % at least ``goal``.
    method : str
        The benchmark method measured.
    other : str or None
        The method it is compared with (None for an absolute bound).
    goal : float
    other_label : str
        How the detail sentence names ``other``'s error.
    """

    name: str
    kind: str
    method: str
    other: str | None
    goal: float
    other_label: str = ""


O16, O32, MM16, D32, RT64 = ("ours N=16", "ours N=32", "mipmap N=16", "dense N=32",
                             "ray-traced 64 rpp")

#: the targets, checked per scene, size and falloff wherever their methods were run
TARGETS = (
    Target("ours16 time <= 1.3 x mipmap16", "time_ratio", O16, MM16, 1.3),
    Target("ours16 e_A < mipmap16 e_A", "e_A_below", O16, MM16, 0.0),
    Target("ours32 >= 20x faster than dense32", "speedup", O32, D32, 20.0),
    Target("ours32 e_A within 0.2 points of dense32", "e_A_within", O32, D32, 0.2),
    Target("ours16 >= 20x faster than ray-traced 64 rpp", "speedup", O16, RT64, 20.0),
    Target("ours16 e_A < ray-traced 64 rpp e_A", "e_A_below", O16, RT64, 0.0,
           other_label="the tracer's own "),
    Target("ours16 e_A <= 1.0%", "e_A_at_most", O16, None, 1.0),
    Target("ours16 e<5% >= 99%", "e_5_at_least", O16, None, 99.0),
    Target("ours32 e_A <= 0.8%", "e_A_at_most", O32, None, 0.8),
    Target("ours32 e<5% >= 99%", "e_5_at_least", O32, None, 99.0),
)


def _measure(t: Target, r: dict, o: dict | None):
    """``(value, passed, detail)`` of target ``t`` for rows ``r`` (its method) and ``o``
    (the other method's)."""
    goal = t.goal
    if t.kind == "time_ratio":
        x = r["ms"] / o["ms"]
        return x, x <= goal, f"{x:.2f}x {_short(t.other)}'s time" + (
            "" if x <= goal else f" ({x / goal - 1:+.1%} over the bound)")
    if t.kind == "speedup":
        x = o["ms"] / r["ms"]
        return x, x >= goal, f"{x:.1f}x faster" + (
            "" if x >= goal else f" (short by {goal / x:.1f}x)")
    if t.kind in ("e_A_below", "e_A_within"):
        d = 100 * (r["e_A"] - o["e_A"])
        passed = d < goal if t.kind == "e_A_below" else d <= goal
        return d, passed, (f"e_A {100 * r['e_A']:.3f}% vs {t.other_label}"
                           f"{100 * o['e_A']:.3f}% ({d:+.3f} points)")
    if t.kind == "e_A_at_most":
        v = 100 * r["e_A"]
        return v, v <= goal, f"{v:.3f}%" + (
            "" if v <= goal else f" ({v - goal:+.3f} points over)")
    if t.kind == "e_5_at_least":
        v = 100 * r["e_5"]
        return v, v >= goal, f"{v:.2f}%" + (
            "" if v >= goal else f" ({v - goal:+.2f} points short)")
    raise ValueError(f"unknown target kind {t.kind!r}")


def _short(method: str) -> str:
    """``"mipmap N=16"`` -> ``"mipmap16"``, as the target names write methods."""
    return method.replace(" N=", "")


def check_targets(rows, targets=TARGETS) -> list:
    """The ``targets`` (default :data:`TARGETS`), per scene, size and falloff, where
    their methods were run.

    Each entry: ``target``, ``scene``, ``size``, ``falloff``, ``value`` (what was
    measured), ``goal`` (the bound), ``passed``, ``detail`` (a sentence with the margin).
    """
    cases = {}
    for r in rows:
        cases.setdefault((r["scene"], r["size"], r["falloff"]), {})[r["method"]] = r
    out = []
    for key, m in cases.items():
        for t in targets:
            r, o = m.get(t.method), m.get(t.other) if t.other else None
            if r is None or (t.other and o is None):
                continue
            value, passed, detail = _measure(t, r, o)
            out.append(dict(target=t.name, scene=key[0], size=key[1], falloff=key[2],
                            value=value, goal=t.goal, passed=bool(passed), detail=detail))
    return out
