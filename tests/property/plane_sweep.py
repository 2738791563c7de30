"""Measure the false occlusion of the proxy methods on planes (the numbers behind
``ssffao.testing.PLANE_TOLERANCE``); not a test.

    python tests/property/plane_sweep.py [examples]

Draws planes from the strategy of ``test_prop_plane.py`` and, per method and view count,
three kinds of settings (fast path): any (``T.settings()``, near field 0..16 px or none),
a near field of 8..16 px, and the defaults; prints the worst A of each.
"""

import sys

import numpy as np
from hypothesis import HealthCheck, given, settings as hsettings, strategies as st

from ssffao import testing as T
from ssffao.settings import Settings

N = int(sys.argv[1]) if len(sys.argv) > 1 else 300
worst = {}


def record(key, a, s):
    v = float(np.nanmax(a)) if a.size else 0.0
    if v > worst.get(key, (0.0, None))[0]:
        worst[key] = (v, s)


planes = T.gbuffers(kinds=("plane",), dtypes=("float64",), min_grazing_deg=5.0)


@hsettings(max_examples=N, deadline=None, database=None,
           suppress_health_check=list(HealthCheck))
@given(g=planes, data=st.data())
def sweep(g, data):
    for method, views in (("ssffao", 1), ("ssffao", 2), ("mipmap", 1), ("sparse", 1)):
        s = data.draw(T.settings(scale=T.scene_scale(g), views=views))
        record((method, views, "random"), T.fast_ao(method)(g, s), s)
        s = data.draw(T.settings(scale=T.scene_scale(g), views=views, far_only=False,
                                 near_radius=st.floats(8.0, 16.0)))
        record((method, views, "near>=8"), T.fast_ao(method)(g, s), s)
        d = Settings(radius=s.radius, views=views)
        record((method, views, "default"), T.fast_ao(method)(g, d), d)


sweep()
for k in sorted(worst):
    v, s = worst[k]
    print(k, f"{v:.4g}", s if k[2] != "default" else "")
