"""What a far-field sample costs, by taking the far field apart: far-only frames of variants
of the kernels, each a copy of this checkout's ``ssffao`` with one edit, timed in fresh
processes in turn (forward, then backward), process CPU time per frame (each process keeps
the faster of two frames after a warm-up; a row is the mean over its processes).

    python benchmarks/far_anatomy.py                  # Sponza if present, 1280x720, 2 rounds
    python benchmarks/far_anatomy.py --scene courtyard --size 640x360 --rounds 4

Variants (ours N=16, far field only, default settings otherwise):

* ``default``: the code as it is (the segment distance, the closed-form integral);
* ``endpoint``: ``falloff_distance="endpoint"`` (no clip, no split, no piece integral:
  the falloff at the raising sample);
* ``no integral``: every raise is taken (the horizon test's coefficients move, the end
  point is formed) but ``raise_interval`` is not called;
* ``no raise``: the horizon test is computed and never passes;
* ``deferred``: the raises are recorded (end point, previous sample, its kind, the
  near-edge ray) in a buffer of 64 per block and integrated after the march, in the same
  order (A is bit-identical): the integral leaves the march's branch.

The edits are text replacements on ``ssffao/fast/farfield.py`` and
``ssffao/fast/combine.py``; one whose text is no longer there stops the script with the
name of the variant (the kernels changed: update the edit). Each copy compiles once into
its own kernel cache under ``--work`` (default: a temporary folder); the two variants
without edits share one copy. The figures are per far-field sample of the frame (the
frame's ``stats``), so the difference of two rows is what the part removed costs; the
frame's other stages (setup, proxy, slice weights) are in every row.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from _baseline import in_turn  # benchmarks/, the script's folder

ROOT = Path(__file__).resolve().parents[1]

_TEST = """                    if (sum_a * ta + sum_b * tb > cnt * p_t
                            and sum_a * ga + sum_b * gb > cnt * p_g):"""
_CALL = """                        di, hc, hs, wd, meas = raise_interval(
                            fr, hc, hs, sample_a, sample_b, wa * va + wb * vb,
                            wa * ta + wb * tb, kind, qa, qb, True, ea, eb, persp, mc.endpoint,
                            fo, mc.quad_depth)"""
# a condition the compiler cannot fold and that is never true (lod_split >= 0)
_NEVER = "mc.split < -1.0"

_FLUSH = '''

EV = 6          # a recorded raise: sample_a, sample_b, kind, qa, qb, ea


@numba.njit(**IR_INLINE)
def _flush(buf, n_ev, fr, hc, hs, eb, persp, mc, fo):
    pa, pb, va, vb, ta, tb, c, s = fr
    d_int = 0.0
    m_v = m_t = 0.0
    wide = 0
    for i in range(n_ev):
        o = EV * i
        sample_a, sample_b = buf[o], buf[o + 1]
        kind = np.int64(buf[o + 2])
        wa, wb = sample_a - pa, sample_b - pb
        hc0, hs0 = hc, hs
        di, hc, hs, wd, meas = raise_interval(
            fr, hc, hs, sample_a, sample_b, wa * va + wb * vb, wa * ta + wb * tb, kind,
            buf[o + 3], buf[o + 4], True, buf[o + 5], eb, persp, mc.endpoint, fo,
            mc.quad_depth)
        d_int += di
        if mc.bent and meas > 0.0:
            gc, gs = bent_moment(c, s, hc0, hs0, hc, hs)
            m_v += di / meas * gc
            m_t += di / meas * gs
        wide += wd
    return d_int, m_v, m_t, wide, hc, hs

'''
_DEFER_RAISE_OLD = """                        ea = rho0 + (ahead_b + 0.5) * tlen
                        eb = kappa if persp else 1.0
                        hc0, hs0 = hc, hs
""" + _CALL + """
                        d_int += di
                        if mc.bent and meas > 0.0:
                            gc, gs = bent_moment(c, s, hc0, hs0, hc, hs)
                            m_v += di / meas * gc
                            m_t += di / meas * gs
                        raises += 1
                        wide += wd
"""
_DEFER_RAISE_NEW = """                        o = EV * n_ev
                        buf[o] = sample_a
                        buf[o + 1] = sample_b
                        buf[o + 2] = kind
                        buf[o + 3] = qa
                        buf[o + 4] = qb
                        buf[o + 5] = rho0 + (ahead_b + 0.5) * tlen
                        n_ev += 1
                        if n_ev * EV == buf.shape[0]:
                            di, mv_, mt_, wd, hc, hs = _flush(buf, n_ev, fr, hc, hs, eb, persp,
                                                              mc, fo)
                            d_int += di
                            m_v += mv_
                            m_t += mt_
                            wide += wd
                            n_ev = 0
                        raises += 1
"""
_FF = "ssffao/fast/farfield.py"
_CB = "ssffao/fast/combine.py"
VARIANTS = {
    "default": ("segment", []),
    "endpoint": ("endpoint", []),
    "no integral": ("segment", [
        (_FF, _CALL, f"                        if {_NEVER}:\n"
         + "\n".join("    " + ln for ln in _CALL.splitlines())
         + "\n                        else:\n"
         "                            di, wd, meas = 0.0, False, 0.0")]),
    "no raise": ("segment", [(_FF, _TEST, _TEST[:-1] + f" and {_NEVER}:")]),
    "deferred": ("segment", [
        (_FF, "\n\n@numba.njit(**IR_INLINE)\ndef far_march(",
         _FLUSH + "\n@numba.njit(**IR_INLINE)\ndef far_march("),
        (_FF, "              x, r_reach):", "              x, r_reach, buf):"),
        (_FF, _DEFER_RAISE_OLD, _DEFER_RAISE_NEW),
        (_FF, "    q_n = 1\n    done = False\n",
         "    q_n = 1\n    done = False\n    n_ev = 0\n    eb = kappa if persp else 1.0\n"),
        (_FF, "    if lazy:\n        qa, qb = q_a / q_n, q_b / q_n\n    return",
         "    if n_ev > 0:\n"
         "        di, mv_, mt_, wd, hc, hs = _flush(buf, n_ev, fr, hc, hs, eb, persp, mc, fo)\n"
         "        d_int += di\n        m_v += mv_\n        m_t += mt_\n        wide += wd\n"
         "    if lazy:\n        qa, qb = q_a / q_n, q_b / q_n\n    return"),
        (_CB, "    for j in range(st.shape[0]):\n        e = st[j]\n        if e.done:\n"
              "            continue\n        fr = (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s)\n"
              "        r_win = math.inf",
         "    buf = np.empty(6 * 64)\n"
         "    for j in range(st.shape[0]):\n        e = st[j]\n        if e.done:\n"
         "            continue\n        fr = (e.pa, e.pb, e.va, e.vb, e.ta, e.tb, e.c, e.s)\n"
         "        r_win = math.inf"),
        (_CB, "e.s_p, e.line, x0, r_win)", "e.s_p, e.line, x0, r_win, buf)"),
    ]),
}

_CHILD = r"""
import json, sys, time
from ssffao.evaluation import scene_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
scene, size, fd = sys.argv[1], sys.argv[2], sys.argv[3]
w, h = (int(x) for x in size.split("x"))
g = scene_gbuffer(scene, size=(w, h), guard=0.1)
s = Settings(radius=g.radius, directions=16, far_only=True, falloff_distance=fd)
ambient_obscurance(g, s)
runs = []
for _ in range(2):
    c0, w0 = time.process_time(), time.perf_counter()
    r = ambient_obscurance(g, s)
    runs.append((time.process_time() - c0, time.perf_counter() - w0))
print(json.dumps(dict(cpu=min(c for c, _ in runs), wall=min(x for _, x in runs),
                      far=r.stats["far_samples"], raises=r.stats["far_raises"],
                      mean_a=float(r.obscurance[~r.sky].mean()),
                      module=__import__("ssffao").__file__)))
"""


def make_variant(name: str, work: Path) -> Path:
    """A copy of this checkout's ``ssffao`` with the variant's edits, under ``work``; the
    variants without edits (``default``, ``endpoint``) share one copy and its kernels."""
    tree = work / (name.replace(" ", "_") if VARIANTS[name][1] else "unedited")
    if tree.exists():
        shutil.rmtree(tree / "ssffao")
    shutil.copytree(ROOT / "ssffao", tree / "ssffao",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for rel, old, new in VARIANTS[name][1]:
        p = tree / rel
        text = p.read_text()
        if text.count(old) != 1:
            sys.exit(f"variant {name!r}: the text to replace in {rel} is not there once "
                     f"(found {text.count(old)} times); the kernels changed, update the edit")
        p.write_text(text.replace(old, new))
    return tree


def run_variant(name, tree, scene, size):
    cache = tree / "kernel-cache"
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache),
               SSFFAO_KERNEL_CACHE=str(cache))
    out = subprocess.run([sys.executable, "-c", _CHILD, scene, size, VARIANTS[name][0]],
                         env=env, cwd=str(tree), capture_output=True, text=True)
    if out.returncode:
        sys.exit(f"variant {name!r} failed:\n{out.stderr[-3000:]}")
    d = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(d["module"]).resolve().is_relative_to(tree.resolve()):
        sys.exit(f"variant {name!r} imported {d['module']}, not its own copy")
    return d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None, help="default: sponza if present, else courtyard")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--work", default=None, help="folder for the copies and their caches")
    args = ap.parse_args(argv)
    from ssffao.evaluation import scene_names
    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    names = [x.strip() for x in args.variants.split(",") if x.strip()]
    for n in names:
        if n not in VARIANTS:
            sys.exit(f"unknown variant {n!r}; known: {', '.join(VARIANTS)}")
    tmp = None if args.work else tempfile.TemporaryDirectory(prefix="ssffao-anatomy-")
    work = Path(args.work or tmp.name)
    copies, trees = {}, {}
    for n in names:
        key = n if VARIANTS[n][1] else None       # the unedited variants share a copy
        if key not in copies:
            copies[key] = make_variant(n, work)
        trees[n] = copies[key]
    res = {n: [] for n in names}
    for n in in_turn(names, args.rounds):
        d = run_variant(n, trees[n], scene, args.size)
        res[n].append(d)
        print(f"  {n}: CPU {d['cpu']:.2f} s, wall {d['wall']:.2f} s", flush=True)
    print(f"\n{scene} {args.size}, ours N=16 far-only, {args.rounds} runs each "
          f"(fresh processes, in turn)\n")
    print("| variant | CPU s per frame (runs) | ns of CPU per far-field sample | far-field "
          "raises | mean A |")
    print("|---|---|---|---|---|")
    for n in names:
        cpu = [d["cpu"] for d in res[n]]
        d = res[n][0]
        print(f"| {n} | {sum(cpu) / len(cpu):.2f} ({', '.join(f'{c:.2f}' for c in cpu)}) | "
              f"{sum(cpu) / len(cpu) / d['far'] * 1e9:.1f} | {d['raises'] / 1e6:.1f} M | "
              f"{d['mean_a']:.6f} |")
    if tmp:
        tmp.cleanup()


if __name__ == "__main__":
    main()
