"""Golden vectors: small G-buffers with their settings and the NumPy reference's output of
every stage, shipped with the package (``ssffao/porting/data``) for a port to compare its
own stages against, stage by stage.

Cases
-----
``CASES`` maps each case's name to the function that builds it; the function's
docstring says what the case exercises (camera, scene, views, LOD, falloff, nodes),
and so do ``python -m ssffao.porting.golden --list`` and the manifest's
``description`` (both from that docstring). Each case sets ``b0`` and ``far_spacing``
itself (most at the paper's ``far_spacing`` 1), so that the vectors do not move when a
default of :class:`~ssffao.settings.Settings` does.

Every case has ``N = 8`` half-directions and stores the proxy of every orientation
``k = 0 .. 3``: orientation ``k = 3`` (``alpha = 135`` degrees, whose sweep grid starts
at a negative line and a negative step, so that its first bin index ``floor(m0 / B0)``
catches a truncating division) under the names below, the others (``alpha = 0``: lines
along the rows, where the sheet sampler's edge rules decide; 45 and 90 degrees) under
the same names with the prefix ``k{K}_`` (``k0_grid``, ``k0_proxy0_valid``, ...). Median
depths lie in ``[0.5, 1)``, so the reference's power-of-two unit scaling is the identity
and the stored arrays are in the stored units.

Arrays (``<case>.npz``)
-----------------------
``n`` receivers are the inner non-sky pixels in row-major order; ``j`` indexes the
half-directions ``alpha_j = 2 pi j / N``.

* inputs: ``depth (H, W)`` float64 (``inf``: sky; guard band included) and ``normals
  (H, W, 3)`` (the normals the reference used, reconstructed from depth: a port may take
  them as given normals and so test its stages apart from its normal reconstruction).
  Camera, guard band and settings are in ``manifest.json``.
* stage 1: ``rec_rows, rec_cols (n,)`` int64 (whole-buffer pixel indices).
* stage 2: ``frame_c, frame_s (N, n)``: the normal's in-plane components ``c = n . V``,
  ``s = n . t``; ``weights (N, n)``: the azimuthal widths ``W_j``.
* stage 4 (orientation ``k = 3``; the others prefixed ``k{K}_``): ``grid`` =
  ``(line0, n_lines, m0, n_steps)``,
  ``proxy_k0 (L,)`` and per level ``l``: ``proxy{l}_valid (n_lines, nb)``,
  ``proxy{l}_points (n_lines, nb, 2)`` (compared where valid), ``proxy{l}_support``
  (two views), ``proxy{l}_sums (n_lines + 1, nb, 2)``, ``proxy{l}_counts (n_lines + 1,
  nb)``.
* stage 3: ``integral_near (N, n)``: ``I_j`` after the near field.
* stage 5a: the far field's samples. ``far_count (N, n)`` int64: how many samples
  receiver ``i`` takes along ``j``; then, flat (``m = far_count.sum()``; half-direction
  by half-direction, receivers in order, each receiver's samples in march order, split
  leaves included): ``far_level (m,)``, ``far_bin (m,)`` int64 (the absolute bin index),
  ``far_valid (m,)`` bool (the sector window had data), ``far_point (m, 2)`` (the sample
  as the horizon sees it: ``a`` mirrored for ``sigma = -1``; compared where valid),
  ``far_integral (m,)`` (``I_j`` after the sample). A problem in them is located by
  half-direction, receiver pixel and rank; where ``far_count`` differs the flat arrays
  are not compared.
* stage 5: ``integral (N, n)``: ``I_j`` after the far field (the total); ``moment (N, n,
  2)``: the bent normal's occluded moment of each half-slice in its ``(V, t)`` frame
  (docs/ALGORITHM.md 6.1; optional for a port).
* stage 6: ``ao_far``, ``ao (H', W')``: ``A_far`` and ``A``; ``bent_normals (H', W', 3)``:
  the bent normals, view space, sky 0 (optional for a port).

Tolerances (``manifest.json``, per array): receivers, grid, valid flags and counts exact;
frames and weights ``1e-12``; proxy points, supports, sums and far-field sample points
``1e-10`` absolute plus ``1e-10`` relative; integrals and AO ``1e-9``
(``GOLDEN_FRAME_ATOL``, ``GOLDEN_PROXY_TOL``, ``AO_ATOL`` of :mod:`ssffao.constants`).
They are for a float64 port. A float32 port differs at up to a tenth of the pixels
where a decision one rounding from a tie flips, so its intermediate arrays cannot be
held to any per-entry tolerance; compare its ``ao`` with
:func:`ssffao.testing.check_close_float32` (the mean difference and the worst pixel,
bounds measured by a float32 translation of the scalar reference: docs/ALGORITHM.md,
"Precision").

Comparing a port
----------------
The port writes any of these arrays, under the same names and shapes, to
``PORT_DIR/<case>.npz`` (``ao`` at least), then::

    python -m ssffao.porting.golden --check PORT_DIR

or calls :func:`check_port` (or :func:`check_arrays` with a dict). Stages are compared in
pipeline order (receivers, slices, proxy, near field, far-field samples, far field,
combination); the report
names, for the first array out of tolerance, its case, stage and array, the first index
that differs and both values, and the command exits with status 1. ``--list`` prints the
cases; ``--write`` regenerates the data from the reference (deterministic).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..camera import OrthographicCamera, PerspectiveCamera, camera_from_dict
from ..constants import AO_ATOL, GOLDEN_FRAME_ATOL, GOLDEN_PROXY_TOL
from ..gbuffer import GBuffer, unit_scale
from ..io.atomic import atomic_target, atomic_write_text
from ..settings import Settings

__all__ = ["DATA_DIR", "CASES", "ORIENTATION", "description", "case_inputs", "record",
           "write", "load", "load_manifest", "stored_inputs", "check_arrays", "check_port",
           "fast_arrays", "main"]

DATA_DIR = Path(__file__).with_name("data")
ORIENTATION = 3
_FORMAT = 1


def _grid(shape):
    h, w = shape
    r, c = np.mgrid[0:h, 0:w].astype(np.float64)
    return c + 0.5, r + 0.5


def _plane():
    """perspective, anisotropic focal lengths, tilted plane; one view, LOD, rational"""
    from ..testing import plane_depth
    cam = PerspectiveCamera(17.0, 15.0, 9.4, 7.7)
    n = np.array([0.35, -0.25, 1.0])
    depth = plane_depth(cam, (16, 18), n / np.linalg.norm(n), 0.75)
    s = Settings(directions=8, b0=3, near_radius=4.0, falloff="rational", radius=0.4,
                 far_spacing=1.0)
    return depth, cam, (2, 2), s


def _step():
    """perspective, diagonal step and a box; two views, linear falloff, wide sectors"""
    cam = PerspectiveCamera(16.0, 16.0, 9.0, 9.0)
    u, v = _grid((18, 18))
    depth = np.where(0.6 * u + 0.8 * v > 11.0, 0.55, 0.8)
    depth[4:9, 11:16] = 0.45
    s = Settings(directions=8, b0=2, views=2, view_tilt_deg=20.0, near_radius=3.0,
                 falloff="linear", radius=0.5, sector_scale=1.5, far_spacing=1.0)
    return depth, cam, (2, 2), s


def _ortho_bumps():
    """orthographic, anisotropic pixels, bumpy patch; LOD off, uniform near field,
    smoothstep falloff, 2 nodes"""
    cam = OrthographicCamera(0.04, 0.05, 10.3, 8.2)
    u, v = _grid((16, 20))
    depth = 0.75 + 0.08 * np.sin(0.7 * u) * np.cos(0.5 * v) + 0.05 * np.sin(0.3 * (u + v))
    s = Settings(directions=8, b0=2, lod=False, near_radius=2.5, near_exact=False,
                 near_step=1.5, falloff="smoothstep", radius=0.3, quadrature=2,
                 far_spacing=1.0)
    return depth, cam, (1, 1), s


def _sky_edge():
    """perspective, slanted sky edge and sky holes; near_radius 0 (near field to the
    first bin boundary), exponential falloff, far_spacing 0.8"""
    cam = PerspectiveCamera(14.0, 14.0, 8.5, 7.5)
    u, v = _grid((16, 16))
    depth = 0.7 + 0.1 * v / 16
    depth[3:7, 4:8] = 0.5
    depth = np.where(u + 0.5 * v > 17.0, np.inf, depth)
    depth[5, 11] = depth[10, 3] = np.inf
    s = Settings(directions=8, b0=2, near_radius=0.0, falloff="exponential", radius=0.3,
                 far_spacing=0.8)
    return depth, cam, (2, 2), s


def _pit():
    """perspective, square pit; far field only (from 1 px), constant falloff, endpoint
    distance, 8 nodes"""
    cam = PerspectiveCamera(15.0, 15.0, 8.0, 8.0)
    depth = np.full((16, 16), 0.6)
    depth[5:11, 5:11] = 0.95
    s = Settings(directions=8, b0=2, far_only=True, near_radius=1.0, falloff="constant",
                 radius=10.0,
                 quadrature=8, falloff_distance="endpoint", far_spacing=1.0)
    return depth, cam, (2, 2), s


def _boxes():
    """perspective, two boxes on a sloped floor; rational falloff by the midpoint rule
    (4 nodes)"""
    cam = PerspectiveCamera(15.0, 16.0, 9.0, 8.0)
    u, v = _grid((16, 18))
    depth = 0.9 - 0.01 * v
    depth[3:8, 3:7] = 0.55
    depth[9:14, 10:15] = 0.65
    s = Settings(directions=8, b0=2, near_radius=2.0, falloff="rational", radius=0.35,
                 piece_integral="midpoint", far_spacing=1.0)
    return depth, cam, (2, 2), s


def _colonnade():
    """perspective, columns before a far wall over a floor (coarse bins split at the
    depth jumps); rational falloff in closed form"""
    cam = PerspectiveCamera(16.0, 16.0, 10.0, 8.0)
    u, v = _grid((16, 20))
    depth = np.where(v > 11.0, 0.95 - 0.08 * (v - 11.0), 0.95)    # a far wall, a floor
    depth = np.where((np.mod(u, 5.0) < 2.0) & (v < 12.5), 0.62, depth)   # columns
    s = Settings(directions=8, b0=2, near_radius=2.0, falloff="rational", radius=0.4,
                 far_spacing=1.0)
    return depth, cam, (2, 2), s


def _ortho_views2():
    """orthographic, two views (tilt 15), a block on tilted rippled ground, a sky
    corner; rational falloff"""
    cam = OrthographicCamera(0.05, 0.05, 9.0, 8.0)
    u, v = _grid((16, 18))
    depth = 0.8 - 0.015 * u + 0.04 * np.cos(0.9 * v)
    depth[6:10, 6:10] = 0.6
    depth[:3, 12:] = np.inf
    s = Settings(directions=8, b0=2, views=2, view_tilt_deg=15.0, near_radius=2.0,
                 falloff="rational", radius=0.3, far_spacing=1.0)
    return depth, cam, (1, 1), s


def _unit_bins():
    """perspective, fx / fy = 1.6; unit bins (B0 = 1), near radius 1 px, constant
    falloff of small radius"""
    cam = PerspectiveCamera(24.0, 15.0, 8.0, 7.0)
    u, v = _grid((14, 16))
    depth = 0.7 + 0.02 * u
    depth[4:9, 5:9] = 0.5
    s = Settings(directions=8, b0=1, near_radius=1.0, falloff="constant", radius=0.3,
                 far_spacing=1.0)
    return depth, cam, (2, 2), s


def _grazing():
    """perspective, a floor towards its horizon with sky above and a box on it; linear
    falloff, far_spacing 1.5"""
    cam = PerspectiveCamera(14.0, 14.0, 8.0, 5.0)
    u, v = _grid((16, 16))
    depth = np.where(v > 5.5, 0.3 * 14.0 / np.where(v > 5.5, v - 5.0, 1.0), np.inf)  # a floor
    depth[9:12, 6:9] = depth[11, 7]          # a box standing on it, facing the viewer
    s = Settings(directions=8, b0=2, near_radius=3.0, falloff="linear", radius=0.5,
                 far_spacing=1.5)
    return depth, cam, (2, 2), s


CASES = {"plane": _plane, "step": _step, "ortho_bumps": _ortho_bumps, "sky_edge": _sky_edge,
         "pit": _pit, "boxes": _boxes, "colonnade": _colonnade,
         "ortho_views2": _ortho_views2, "unit_bins": _unit_bins, "grazing": _grazing}


def description(name: str) -> str:
    """What case ``name`` exercises: its function's docstring, on one line."""
    if name not in CASES:
        raise ValueError(f"unknown golden case {name!r}; choose one of {', '.join(CASES)}")
    return " ".join(CASES[name].__doc__.split())


def case_inputs(name: str):
    """``(GBuffer, Settings)`` of case ``name``, built from its formulas (normals
    reconstructed from depth and attached explicitly)."""
    if name not in CASES:
        raise ValueError(f"unknown golden case {name!r}; choose one of {', '.join(CASES)}")
    depth, cam, (gx, gy), s = CASES[name]()
    g = GBuffer(np.asarray(depth, np.float64), cam, gx, gy)
    return GBuffer(g.depth, cam, gx, gy, g.view_normals()), s


def record(gbuffer: GBuffer, settings: Settings, orientation: int = ORIENTATION) -> dict:
    """The reference's arrays of every stage (see the module docstring) for
    ``method="ssffao"``; the proxy of every orientation, ``orientation``'s unprefixed."""
    from ..reference.farfield import far_field
    from ..reference.nearfield import near_field
    from ..reference.dense import start_state
    from ..reference.proxy import build_proxy
    from ..reference.receivers import receivers
    from ..reference.combine import view_moment
    from ..reference.slices import (bent_normal, directions, obscurance, receiver_frame,
                                    slice_weights)
    g2, _ = unit_scale(gbuffer, settings)
    if g2 is not gbuffer:
        raise ValueError("golden cases need a median depth in [0.5, 1) (no unit scaling)")
    cam = gbuffer.camera
    rec = receivers(gbuffer)
    n = settings.directions
    alphas = directions(n)
    out = {"depth": np.asarray(gbuffer.depth, np.float64),
           "normals": np.asarray(gbuffer.view_normals(), np.float64),
           "rec_rows": rec.rows.astype(np.int64), "rec_cols": rec.cols.astype(np.int64)}
    fc = np.zeros((n, len(rec)))
    fs = np.zeros((n, len(rec)))
    for j in range(n):
        *_, fc[j], fs[j] = receiver_frame(cam, alphas[j], rec.u, rec.v, rec.depth, rec.normal)
    out["frame_c"], out["frame_s"] = fc, fs
    out["weights"] = slice_weights(cam, rec.u, rec.v, n)
    near = np.zeros((n, len(rec)))
    total = np.zeros((n, len(rec)))
    moment = np.zeros((n, len(rec), 2))
    view = np.zeros((n, len(rec), 3))
    traces = [None] * n
    for k in range(n // 2):
        proxy = build_proxy(gbuffer, settings, alphas[k])
        out.update(_proxy_arrays(proxy, "" if k == orientation else f"k{k}_"))
        for j in (k, k + n // 2):
            state = start_state(gbuffer, rec, alphas[j], from_receiver=not settings.far_only)
            if not settings.far_only:
                near_field(gbuffer, rec, j, state, settings)
            near[j] = state.integral
            traces[j] = []
            far_field(gbuffer, rec, j, state, proxy, settings, trace=traces[j])
            total[j] = state.integral
            moment[j] = state.moment
            view[j] = view_moment(gbuffer, rec, alphas[j], state)
    out["integral_near"], out["integral"], out["moment"] = near, total, moment
    out.update(_sample_arrays(traces, len(rec)))
    out["ao_far"] = rec.scatter(obscurance(total - near, out["weights"]), gbuffer)
    out["ao"] = rec.scatter(obscurance(total, out["weights"]), gbuffer)
    bent = np.zeros(gbuffer.inner_shape + (3,))
    bent[rec.rows - gbuffer.gy, rec.cols - gbuffer.gx] = bent_normal(view, out["weights"],
                                                                     rec.normal)
    out["bent_normals"] = bent
    return out


def _sample_arrays(traces, n_rec: int) -> dict:
    """The far field's samples, flat: half-direction by half-direction, receiver by
    receiver (the order of ``rec_rows``), each receiver's samples in march order;
    ``far_count[j, i]`` of them for receiver ``i`` along ``j`` (from
    :func:`~ssffao.reference.farfield.far_field`'s ``trace``)."""
    count = np.zeros((len(traces), n_rec), np.int64)
    cols = {"far_level": [], "far_bin": [], "far_valid": [], "far_point": [],
            "far_integral": []}
    for j, events in enumerate(traces):
        if not events:
            continue
        who = np.concatenate([e[0] for e in events])
        # a stable sort by receiver keeps each receiver's samples in march order
        order = np.argsort(who, kind="stable")
        count[j] = np.bincount(who, minlength=n_rec)
        for key, pos in (("far_level", 1), ("far_bin", 2), ("far_point", 3), ("far_valid", 4),
                         ("far_integral", 5)):
            cols[key].append(np.concatenate([e[pos] for e in events])[order])
    out = {"far_count": count}
    shapes = {"far_point": (0, 2)}
    dtypes = {"far_level": np.int64, "far_bin": np.int64, "far_valid": bool}
    for key, parts in cols.items():
        dt = dtypes.get(key, np.float64)
        out[key] = (np.concatenate(parts).astype(dt) if parts
                    else np.zeros(shapes.get(key, (0,)), dt))
    return out


def _proxy_arrays(proxy, prefix: str = "") -> dict:
    g = proxy.grid
    out = {prefix + "grid": np.array([g.line0, g.n_lines, g.m0, g.n_steps], np.int64),
           prefix + "proxy_k0": np.array([lv.k0 for lv in proxy.levels], np.int64)}
    for lv in proxy.levels:
        p = f"{prefix}proxy{lv.level}_"
        out[p + "valid"] = np.asarray(lv.valid, bool)
        out[p + "points"] = np.asarray(lv.points, np.float64)
        if lv.support is not None:
            out[p + "support"] = np.asarray(lv.support, np.float64)
        out[p + "sums"] = np.asarray(lv.sums, np.float64)
        out[p + "counts"] = np.asarray(lv.counts, np.int64)
    return out


def fast_arrays(gbuffer: GBuffer, settings: Settings, orientation: int = ORIENTATION) -> dict:
    """The arrays the Numba fast path exposes, in the golden layout: receivers, weights,
    the proxy of every orientation (``orientation``'s unprefixed), ``ao`` and ``ao_far``
    (its per-direction integrals stay inside the kernel)."""
    from ..fast.combine import ambient_obscurance
    from ..fast.proxy import build_proxy
    from ..fast.slices import slice_weights
    from ..reference.receivers import receivers
    from ..reference.slices import directions
    rec = receivers(gbuffer)
    n = settings.directions
    out = {"rec_rows": rec.rows.astype(np.int64), "rec_cols": rec.cols.astype(np.int64),
           "weights": slice_weights(gbuffer.camera, rec.u, rec.v, n)}
    for k in range(n // 2):
        out.update(_proxy_arrays(build_proxy(gbuffer, settings, directions(n)[k]),
                                 "" if k == orientation else f"k{k}_"))
    res = ambient_obscurance(gbuffer, settings, bent_normals=True)
    out["ao"], out["ao_far"], out["bent_normals"] = res.obscurance, res.far, res.bent
    return out


# -- tolerances and stage order ---------------------------------------------------------

def _unprefixed(key):
    """``key`` without an orientation prefix ``k{K}_`` (the proxy of another orientation)."""
    if key[:1] == "k" and "_" in key and key[1:key.index("_")].isdigit():
        return key[key.index("_") + 1:]
    return key


def _orientation_of(key) -> int:
    """The orientation of a proxy array: its prefix's, else :data:`ORIENTATION`."""
    return int(key[1:key.index("_")]) if _unprefixed(key) != key else ORIENTATION


def _tolerance(key):
    key = _unprefixed(key)
    if key.startswith(("rec_", "grid", "proxy_k0")) or key.endswith(("_valid", "_counts")) or (
            key in ("far_count", "far_level", "far_bin")):
        return {"atol": 0.0, "rtol": 0.0}
    if key == "far_point":
        return {"atol": GOLDEN_PROXY_TOL, "rtol": GOLDEN_PROXY_TOL}
    if key.startswith(("frame_", "weights")):
        return {"atol": GOLDEN_FRAME_ATOL, "rtol": 0.0}
    if key.startswith("proxy"):
        return {"atol": GOLDEN_PROXY_TOL, "rtol": GOLDEN_PROXY_TOL}
    return {"atol": AO_ATOL, "rtol": 0.0}


def _stage(key):
    key = _unprefixed(key)
    if key in ("depth", "normals"):
        return "0 input"
    if key.startswith("rec_"):
        return "1 receivers"
    if key.startswith(("frame_", "weights")):
        return "2 slices"
    if key.startswith(("grid", "proxy")):
        return "4 proxy"
    if key == "integral_near":
        return "3 near field"
    if key.startswith("far_"):
        return "5a far-field samples"
    if key in ("integral", "moment"):
        return "5 far field"
    return "6 combination"


_STAGE_ORDER = ("1 receivers", "2 slices", "4 proxy", "3 near field",
                "5a far-field samples", "5 far field", "6 combination")

# the far field's per-sample arrays, in the order they are compared
_SAMPLE_KEYS = ("far_count", "far_level", "far_bin", "far_valid", "far_point", "far_integral")


def _ordered(keys):
    """Keys in pipeline order (within the proxy: level by level, valid flags first)."""
    kind = {"valid": 0, "points": 1, "support": 2, "sums": 3, "counts": 4}

    def rank(k):
        st = _STAGE_ORDER.index(_stage(k))
        base = _unprefixed(k)
        if base.startswith("proxy") and base != "proxy_k0":
            lv, what = base[5:].split("_", 1)
            return (st, _orientation_of(k), 2, int(lv), kind[what])
        if base in ("grid", "proxy_k0"):
            return (st, _orientation_of(k), 1, 0, 0)
        if k in _SAMPLE_KEYS:
            return (st, 0, 0, 0, _SAMPLE_KEYS.index(k))
        return (st, 0, 0, 0, sorted(keys).index(k))
    return sorted((k for k in keys if _stage(k) != "0 input"), key=rank)


# -- files --------------------------------------------------------------------------------

def _camera_dict(cam):
    d = {"kind": "perspective" if cam.is_perspective else "orthographic"}
    d.update({k: float(v) for k, v in cam.to_dict().items()})
    return d


def write(out_dir=None, *, cases=None) -> Path:
    """Regenerate the golden vectors (``<case>.npz`` and ``manifest.json``) into
    ``out_dir`` (default: the package's data folder). Returns the folder."""
    out = Path(out_dir) if out_dir is not None else DATA_DIR
    out.mkdir(parents=True, exist_ok=True)
    names = list(cases or CASES)
    manifest = {
        "format": _FORMAT,
        "generator": "python -m ssffao.porting.golden --write",
        "method": "ssffao",
        "orientation": ORIENTATION,
        "orientations": "every k = 0 .. N/2 - 1; k = orientation unprefixed, the others "
                        "as k{K}_grid, k{K}_proxy_k0, k{K}_proxy{l}_*",
        "conventions": {
            "pixel_centre": "u = col + 1/2, v = row + 1/2; v grows downward",
            "directions": "alpha_j = 2 pi j / N, turning from +u toward +v",
            "receivers": "inner non-sky pixels, row-major (rec_rows, rec_cols)",
            "sky": "depth = inf",
            "units": "depth and orthographic pixel sizes in view units; pixels on screen",
        },
        "cases": {},
    }
    old = out / "manifest.json"
    if cases and old.exists():
        # regenerating some cases keeps the others' entries
        kept = json.loads(old.read_text()).get("cases", {})
        manifest["cases"] = {k: v for k, v in kept.items() if k in CASES and k not in names}
    for name in names:
        g, s = case_inputs(name)
        arrays = record(g, s)
        with atomic_target(out / f"{name}.npz", keep_extension=True) as tmp:
            np.savez_compressed(tmp, **arrays)
        manifest["cases"][name] = {
            "description": description(name),
            "shape": list(g.shape), "guard": [g.gx, g.gy], "camera": _camera_dict(g.camera),
            "settings": s.to_dict(),
            "arrays": {k: {"shape": list(v.shape), "dtype": str(v.dtype), "stage": _stage(k),
                           **_tolerance(k)} for k, v in arrays.items()},
        }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True)
                      + "\n")
    return out




def load_manifest(data_dir=None) -> dict:
    """The manifest of the golden vectors in ``data_dir`` (default: the package's)."""
    path = Path(data_dir or DATA_DIR) / "manifest.json"
    with open(path) as f:
        return json.load(f)


def load(case: str, data_dir=None) -> dict:
    """The stored arrays of ``case``."""
    path = Path(data_dir or DATA_DIR) / f"{case}.npz"
    if not path.exists():
        raise FileNotFoundError(f"no golden vectors for case {case!r} at {path}")
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def stored_inputs(case: str, data_dir=None):
    """``(GBuffer, Settings)`` of ``case`` as stored (depth, normals, camera, settings)."""
    m = load_manifest(data_dir)["cases"][case]
    arrays = load(case, data_dir)
    cam = camera_from_dict({k: v for k, v in m["camera"].items() if k != "kind"})
    gx, gy = m["guard"]
    sd = dict(m["settings"])
    if sd.get("guard") is not None:
        sd["guard"] = tuple(sd["guard"])
    return GBuffer(arrays["depth"], cam, gx, gy, arrays["normals"]), Settings(**sd)


# -- comparison ---------------------------------------------------------------------------

def _compare_one(case, key, got, exp, tol, mask=None, locate=None):
    """``None`` or a message naming the first differing index (and, with ``locate``, what
    ``locate(index)`` says of it)."""
    stage = _stage(key)
    got = np.asarray(got)
    exp = np.asarray(exp)
    where = f"case {case!r}, stage '{stage}', array {key!r}"
    if got.shape != exp.shape:
        return f"{where}: shape {got.shape}, expected {exp.shape}"
    if exp.dtype.kind in "biu":
        bad = got != exp
    else:
        a = got.astype(np.float64)
        b = exp.astype(np.float64)
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        with np.errstate(invalid="ignore"):
            diff = np.where(same, 0.0, np.abs(a - b))
        diff = np.nan_to_num(diff, nan=np.inf)
        bound = tol["atol"] + tol["rtol"] * np.nan_to_num(np.abs(b), posinf=0.0)
        bad = diff > bound
    if mask is not None:
        bad &= np.broadcast_to(mask, bad.shape)
    if not bad.any():
        return None
    first = tuple(int(i) for i in np.argwhere(bad)[0])
    return (f"{where}: {int(bad.sum())} of {bad.size} entries differ "
            f"(atol={tol['atol']:g}, rtol={tol['rtol']:g}); first at index {first}: "
            f"port {got[first].item()!r} vs reference {exp[first].item()!r}"
            + (locate(first) if locate is not None else ""))


FLOAT32_ARRAYS = ("ao_far", "ao")


def _check_float32(case, arrays, exp) -> list:
    """``ao_far`` and ``ao`` of a float32 port, each held to
    :func:`ssffao.testing.check_close_float32` over the receivers."""
    from ..testing import check_close_float32
    problems = []
    for key in FLOAT32_ARRAYS:
        if key not in arrays:
            continue
        got, ref = np.asarray(arrays[key]), exp[key]
        try:
            check_close_float32(got, ref, what=f"case {case!r}, stage '6 combination', "
                                f"array {key!r} (float32)")
        except AssertionError as exc:
            problems.append(str(exc))
    return problems


def check_arrays(case: str, arrays: dict, *, data_dir=None, expected=None,
                 float32: bool = False) -> list:
    """Compare a port's ``arrays`` of ``case`` with the golden vectors, in pipeline order.

    Returns the list of problems, the first failing stage first (empty: every provided
    array agrees). Arrays not provided are skipped; ``ao`` is required; unknown names are
    reported. ``expected`` overrides the stored arrays (for tests). ``float32``: a
    float32 port, whose intermediate arrays no per-entry tolerance holds (a decision one
    rounding from a tie flips at up to a tenth of its pixels): only ``ao_far`` and
    ``ao`` are compared, by :func:`ssffao.testing.check_close_float32`."""
    exp = expected if expected is not None else load(case, data_dir)
    problems = []
    unknown = sorted(set(arrays) - set(exp))
    if unknown:
        problems.append(f"case {case!r}: unknown arrays {unknown} (known: see manifest.json)")
    if "ao" not in arrays:
        problems.append(f"case {case!r}: array 'ao' is required")
    if float32:
        return problems + _check_float32(case, arrays, exp)
    counts_differ = False
    for key in _ordered(exp):
        if key not in arrays or (counts_differ and key in _SAMPLE_KEYS):
            continue
        mask = None
        if _unprefixed(key).startswith("proxy") and key.endswith(("_points", "_support")):
            mask = exp[key.rsplit("_", 1)[0] + "_valid"][..., None]
        if key == "far_point":
            mask = exp["far_valid"][:, None]
        locate = None
        if key in _SAMPLE_KEYS and key != "far_count":
            def locate(first):
                return _sample_location(exp, first[0])
        msg = _compare_one(case, key, arrays[key], exp[key], _tolerance(key), mask, locate)
        if msg and key == "far_count":
            # the flat per-sample arrays cannot be aligned: they are not compared
            counts_differ = True
            msg += " (the other per-sample arrays are not compared)"
        if msg:
            problems.append(msg)
    return problems


def _sample_location(exp, t: int) -> str:
    """Where flat far-field sample ``t`` belongs: its half-direction, receiver and rank."""
    ends = np.cumsum(exp["far_count"].ravel())
    flat = int(np.searchsorted(ends, t, side="right"))
    j, i = divmod(flat, exp["far_count"].shape[1])
    rank = t - (int(ends[flat - 1]) if flat else 0)
    return (f" (half-direction j={j}, receiver {i} at row {int(exp['rec_rows'][i])}, "
            f"col {int(exp['rec_cols'][i])}, its far-field sample {rank})")


def check_port(port_dir, *, data_dir=None, cases=None, float32: bool = False) -> list:
    """:func:`check_arrays` for every ``PORT_DIR/<case>.npz`` (every case must be
    there unless ``cases`` names the ones to check; ``float32`` as there)."""
    port_dir = Path(port_dir)
    problems = []
    for case in (cases or load_manifest(data_dir)["cases"]):
        path = port_dir / f"{case}.npz"
        if not path.exists():
            problems.append(f"case {case!r}: {path} is missing")
            continue
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        problems += check_arrays(case, arrays, data_dir=data_dir, float32=float32)
    return problems


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ssffao.porting.golden",
                                description="Golden vectors of every stage of ssffao.")
    p.add_argument("--list", action="store_true", help="print the cases")
    p.add_argument("--write", action="store_true",
                   help="regenerate the golden vectors from the reference")
    p.add_argument("--out", default=None, help="folder for --write (default: the package's)")
    p.add_argument("--check", metavar="PORT_DIR", default=None,
                   help="compare PORT_DIR/<case>.npz with the golden vectors")
    p.add_argument("--case", action="append", default=None, help="only this case (repeat)")
    args = p.parse_args(argv)
    if args.write:
        out = write(args.out, cases=args.case)
        print(f"wrote {', '.join(args.case or CASES)} to {out}")
    if args.list:
        for name, c in load_manifest().get("cases", {}).items():
            print(f"{name:12s} {c['description']}")
    if args.check:
        problems = check_port(args.check, cases=args.case)
        if problems:
            print(f"FAIL: {len(problems)} problem(s), the first failing stage first:")
            for msg in problems:
                print("  " + msg)
            return 1
        print("OK: every provided array agrees with the golden vectors")
    if not (args.write or args.list or args.check):
        p.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
