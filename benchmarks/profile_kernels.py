"""Where the compiled kernels spend their time: a sampling profile with ``perf``.

    python benchmarks/profile_kernels.py                      # Sponza if present, 640x360
    python benchmarks/profile_kernels.py --scene courtyard --size 320x180 --frames 3

Numba's machine code has no symbols that ``perf`` can read, so a child process compiles
the kernels afresh (a temporary ``NUMBA_CACHE_DIR``: cached kernels carry no addresses to
map), writes ``/tmp/perf-PID.map`` with every compiled function's address, dumps the
machine code of the largest ones, and runs ``--frames`` frames of ours N=16 under
``perf record``. Only the samples taken during those frames are counted. The report
gives each function's share of the samples and, for the three largest kernels, their
hottest instruction blocks (``objdump``), which shows whether a kernel waits on loads,
divisions or square roots. Needs Linux ``perf`` and ``objdump`` (binutils); the frame
itself is the same as ``ssffao ao``'s with default settings.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

_CHILD = r"""
import ctypes, os, sys, time
from numba.core.registry import CPUDispatcher
from ssffao.evaluation import scene_gbuffer
from ssffao.settings import Settings
from ssffao.fast.combine import ambient_obscurance
scene, size, frames, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
w, h = (int(x) for x in size.split("x"))
g = scene_gbuffer(scene, size=(w, h), guard=0.1)
s = Settings(radius=g.radius)
ambient_obscurance(g, s)                       # compiles: addresses exist from here on
ents = {}
for name, mod in list(sys.modules.items()):
    if not name.startswith("ssffao"):
        continue
    for obj in list(vars(mod).values()):
        if isinstance(obj, CPUDispatcher):
            for cres in obj.overloads.values():
                lib = cres.library
                for f in lib._final_module.functions:
                    if f.is_declaration:
                        continue
                    addr = lib.get_pointer_to_function(f.name)
                    if addr:
                        ents[addr] = f.name
addrs = sorted(ents)
with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
    for i, a in enumerate(addrs):
        size_ = min((addrs[i + 1] - a) if i + 1 < len(addrs) else 4096, 1 << 20)
        fh.write(f"{a:x} {size_:x} {ents[a]}\n")
        if size_ > 4096 and not ents[a].startswith(("cfunc", "_ZN7cpython")):
            open(os.path.join(out, f"{a:x}.bin"), "wb").write(ctypes.string_at(a, size_))
t0 = time.clock_gettime(time.CLOCK_MONOTONIC)
for _ in range(frames):
    ambient_obscurance(g, s)
t1 = time.clock_gettime(time.CLOCK_MONOTONIC)
print(f"{t0:.6f} {t1:.6f} {os.getpid()}")
"""


def _short(sym: str) -> str:
    """``_ZN6ssffao4fast7combine4_farB3v70...`` -> ``ssffao.fast.combine._far`` (the
    length-prefixed names of an Itanium-mangled symbol, up to the first non-name)."""
    if not sym.startswith("_ZN"):
        return sym.split("(")[0][:60]
    parts, i = [], 3
    while i < len(sym) and sym[i].isdigit():
        j = i
        while j < len(sym) and sym[j].isdigit():
            j += 1
        k = int(sym[i:j])
        parts.append(sym[j:j + k])
        i = j + k
    return ".".join(parts) or sym[:60]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--freq", type=int, default=999, help="samples per second")
    ap.add_argument("--blocks", type=int, default=3, help="hot blocks shown per kernel")
    args = ap.parse_args(argv)
    from ssffao.evaluation import scene_names
    scene = args.scene or ("sponza" if "sponza" in scene_names() else "courtyard")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "kernels"))
        data = os.path.join(tmp, "perf.data")
        child = subprocess.run(
            ["perf", "record", "-q", "-k", "CLOCK_MONOTONIC", "-F", str(args.freq), "-o", data,
             sys.executable, "-c", _CHILD, scene, args.size, str(args.frames), tmp],
            env=env, capture_output=True, text=True, check=True)
        t0, t1, pid = child.stdout.split()[-3:]
        script = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym",
                                 "--time", f"{t0},{t1}"],
                                capture_output=True, text=True, check=True).stdout
        ips, syms = collections.Counter(), collections.Counter()
        for line in script.splitlines():
            p = line.split(None, 1)
            if len(p) == 2:
                ips[int(p[0], 16)] += 1
                syms[_short(p[1].strip())] += 1
        total = sum(syms.values())
        print(f"{scene} {args.size}, ours N=16, {args.frames} frames, {total} samples "
              f"({args.freq} Hz)\n")
        print("| function | share |\n|---|---|")
        for name, c in syms.most_common(15):
            print(f"| `{name}` | {100 * c / total:.1f}% |")
        dumps = []
        for f in Path(tmp).glob("*.bin"):
            a = int(f.stem, 16)
            n = sum(c for ip, c in ips.items() if a <= ip < a + f.stat().st_size)
            dumps.append((n, a, f))
        names = {int(line.split()[0], 16): line.split()[2]
                 for line in open(f"/tmp/perf-{pid}.map")}
        for n, a, f in sorted(dumps, reverse=True)[:3]:
            dis = subprocess.run(["objdump", "-D", "-b", "binary", "-mi386:x86-64", str(f)],
                                 capture_output=True, text=True).stdout
            rows = []
            for line in dis.splitlines():
                m = re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(.*)", line)
                if m and m.group(2):
                    off = int(m.group(1), 16)
                    rows.append((ips.get(a + off, 0), off, m.group(2)))
            print(f"\n### `{_short(names.get(a, '?'))}`: {100 * n / total:.1f}% of the "
                  "samples; hottest blocks of 16 instructions\n")
            blocks = sorted(((sum(r[0] for r in rows[i:i + 16]), i)
                             for i in range(0, len(rows), 16)), reverse=True)
            for c, i in blocks[:args.blocks]:
                print(f"```\n{100 * c / max(n, 1):.1f}% of this kernel")
                for k, off, ins in rows[i:i + 16]:
                    print(f"{k:6d} {off:6x}  {ins}")
                print("```")
        os.remove(f"/tmp/perf-{pid}.map")


if __name__ == "__main__":
    main()
