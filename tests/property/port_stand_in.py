"""A stand-in for a port's executable, for ``port_example.py``: it does what a C++, CUDA or
shader port's command-line driver would do, with the NumPy reference inside.

    python tests/property/port_stand_in.py GBUFFER.npz SETTINGS.json OUT.npy

* ``GBUFFER.npz``: the package's G-buffer layout (``ssffao/gbuffer.py``): ``depth (H, W)``
  float32 or float64 with ``inf`` for sky, guard band included; ``normals (H, W, 3)``
  float64 view-space unit normals facing the camera (present when the caller attached
  them); the scalars ``fx, fy, cx, cy`` (perspective) or ``sx, sy, cx, cy`` (orthographic)
  and ``gx, gy`` (guard band per side);
* ``SETTINGS.json``: ``Settings.to_dict()``, one key per field of ``ssffao.Settings``
  (``guard`` a list or null, ``falloff`` a name);
* ``OUT.npy``: the obscurance ``A`` of the inner image, ``(H - 2 gy, W - 2 gx)`` float64,
  0 at sky pixels.

Exit status 0 on success; anything else (with a message on stderr) is a failure the
caller reports.
"""

import json
import sys

import numpy as np


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    from ssffao.gbuffer import load_gbuffer
    from ssffao.reference.combine import ambient_obscurance
    from ssffao.settings import Settings
    gbuffer_path, settings_path, out_path = argv
    gbuffer = load_gbuffer(gbuffer_path)
    with open(settings_path) as f:
        fields = json.load(f)
    if fields.get("guard") is not None:
        fields["guard"] = tuple(fields["guard"])
    ao = ambient_obscurance(gbuffer, Settings(**fields)).obscurance
    np.save(out_path, np.asarray(ao, np.float64))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
