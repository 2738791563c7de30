"""The stability matrix: extreme but valid inputs, one cell per axis of the input space.

Each cell is a list of :class:`Case` objects. A case builds a G-buffer and settings
(building may be what fails: an out-of-range camera is refused by its constructor) and
says what must hold:

* the obscurance is finite and in ``[0, 1]`` (always);
* fast == reference within :data:`FAST_REF_ATOL` of the method (where the NumPy reference
  is affordable: ``reference=True``);
* the result equals another case's (``same_as``, a scaled or re-encoded scene) within
  ``same_tol`` (0: bit for bit);
* the plane receives no occlusion beyond ``plane_tol``;
* or a clear error: ``error = (exception type, regex of the message)``.

:func:`run_cell` runs a cell and returns what it measured, so the test
(``test_matrix.py``) and the measurement script (``benchmarks/stability_matrix.py``,
which writes the table of docs/stability.md) check and report the same thing.

Profiles: ``SSFFAO_STRESS=ci`` (default: small buffers, about a minute on two cores) or
``SSFFAO_STRESS=nightly`` (larger buffers, more seeds, every method).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from ssffao.camera import (OrthographicCamera, PerspectiveCamera, linear_depth_from_ndc,
                           ndc_from_linear_depth, perspective_projection_matrix)
from ssffao.falloff import FALLOFF_NAMES, Falloff
from ssffao.fast import combine as fcombine
from ssffao.gbuffer import GBuffer
from ssffao.reference import combine as rcombine
from ssffao.settings import Settings

PROFILES = ("ci", "nightly")


def profile() -> str:
    """The stress profile chosen by ``SSFFAO_STRESS`` (``ci`` or ``nightly``)."""
    p = os.environ.get("SSFFAO_STRESS", "ci").strip().lower() or "ci"
    if p not in PROFILES:
        raise ValueError(f"SSFFAO_STRESS must be one of {', '.join(PROFILES)}, got {p!r}")
    return p


def hypothesis_examples() -> int:
    """Examples of the combined-extremes property: 25 (ci), 400 (nightly)."""
    return 400 if profile() == "nightly" else 25


# fast against reference, per pixel (tests/property/test_prop_fast_reference.py): the
# proxy methods may pick a different sample at an exact tie of bin maxima
FAST_REF_ATOL = {"dense": 1e-9, "sparse": 1e-9, "ssffao": 1e-6, "mipmap": 1e-6}
# a scene scaled by a factor that is not a power of two is a different scene by one
# rounding of every depth; the proxy methods may then break a tie differently
ROUNDED_SCALE_ATOL = {"dense": 1e-9, "sparse": 1e-9, "ssffao": 1e-6, "mipmap": 1e-6}
# float32 hardware depth read back to linear depth, AO against the exact linear depth
# (docs/stability.md has the measured worst; these bounds have headroom): reversed-Z
# keeps ~7 significant digits of depth at every distance, the classic mappings lose
# them with distance from the near plane
REVERSED_Z_ATOL = 1e-5
CLASSIC_Z_ATOL = 3e-2
#: The classic mappings on the nightly profile's larger buffer (64 x 36 inner: a pixel
#: spans less depth, so the quantised depth's steps weigh more): measured 0.27 (D3D) and
#: 0.43 (OpenGL) with every method; they are the contrast to reversed-Z, not a bound on it.
CLASSIC_Z_ATOL_NIGHTLY = 0.5

METHODS = ("ssffao", "mipmap", "sparse", "dense")


@dataclass
class Case:
    """One input of a cell. ``build() -> (GBuffer, Settings)``."""

    label: str
    build: object
    method: str = "ssffao"
    reference: bool = True
    same_as: str | None = None
    same_tol: float = 0.0
    plane_tol: float | None = None
    error: tuple | None = None
    extra_atol: float = 0.0     # fast vs reference, on top of FAST_REF_ATOL (user tables)


@dataclass
class Measured:
    """What one cell measured: the worst of each deviation over its cases (None: not
    measured in this cell) and the cases run."""

    cell: str
    cases: int = 0
    errors: int = 0
    fast_ref: float | None = None
    same: float | None = None
    plane: float | None = None
    ao_min: float = 1.0
    ao_max: float = 0.0
    labels: list = field(default_factory=list)
    details: dict = field(default_factory=dict)     # label -> deviation from same_as

    def worst(self, name, value):
        old = getattr(self, name)
        setattr(self, name, value if old is None else max(old, value))


# ---------------------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------------------

def bumpy(h, w, seed=0, base=4.0, relief=1.0):
    """A small scene with occlusion at every scale: smooth hills, a step, noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / max(h, w, 1)
    k = rng.uniform(2, 9, 4)
    p = rng.uniform(0, 2 * math.pi, 4)
    hills = (np.sin(k[0] * x + p[0]) * np.cos(k[1] * y + p[1])
             + 0.5 * np.sin(k[2] * (x + y) + p[2]))
    step = np.where(x > 0.5 + 0.2 * np.sin(k[3] * y + p[3]), 0.6, 0.0)
    noise = rng.random((h, w))
    return base + relief * (0.4 * hills + step + 0.15 * noise)


def perspective(h, w, vfov=60.0):
    return PerspectiveCamera.from_fov(vfov, w, h)


def orthographic(h, w, extent=4.0):
    s = extent / max(h, w)
    return OrthographicCamera(s, s, w / 2, h / 2)


def small_settings(**kw):
    """Settings that reach the far field on small buffers (a near field of 3 px, bins of
    3 steps) unless a case says otherwise."""
    base = dict(directions=8, b0=3, near_radius=3.0, radius=1.0)
    base.update(kw)
    return Settings(**base)


def plane_scene(h, w, angle_deg, *, persp, azimuth_deg=30.0, depth=4.0):
    """A plane whose normal is ``angle_deg`` from the view vector (at the centre pixel,
    perspective) with its exact normals. Perspective pixels whose rays miss the plane
    are sky."""
    cam = perspective(h, w) if persp else orthographic(h, w)
    u, v = cam.pixel_grid(h, w)
    th, ph = math.radians(angle_deg), math.radians(azimuth_deg)
    # the normal in a frame whose z is the view vector V of the centre pixel
    local = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
    if persp:
        vc = cam.view_dirs(w / 2, h / 2)
        e1 = np.cross([0.0, 1.0, 0.0], vc)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(vc, e1)
        n = local[0] * e1 + local[1] * e2 + local[2] * vc
        # plane through the centre pixel's point at ``depth``
        rcx, rcy = cam.ray_xy(w / 2, h / 2)
        p0 = np.array([rcx * depth, rcy * depth, -depth])
        rx, ry = cam.ray_xy(u, v)
        den = n[0] * rx + n[1] * ry - n[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            d = (n @ p0) / den
        d = np.where((den < 0) & (d > 0) & np.isfinite(d), d, np.inf)
    else:
        n = local
        rx, ry = cam.ray_xy(u, v)
        d = (n[0] * rx + n[1] * ry) / n[2]
        d = d - d.min() + depth
    normals = np.broadcast_to(n, (h, w, 3)).copy()
    return GBuffer(d, cam, normals=normals)


# ---------------------------------------------------------------------------------------
# running a case
# ---------------------------------------------------------------------------------------

def _check_range(a, what):
    if not np.all(np.isfinite(a)):
        raise AssertionError(f"{what}: {int((~np.isfinite(a)).sum())} non-finite values")
    if a.size and (a.min() < 0.0 or a.max() > 1.0):
        raise AssertionError(f"{what}: outside [0, 1] ({a.min()!r} .. {a.max()!r})")


def _max_diff(a, b):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise AssertionError(f"shapes differ: {a.shape} != {b.shape}")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def run_case(case: Case, results: dict, m: Measured):
    """Run ``case``; check what it says; record deviations in ``m`` and the obscurance
    (fast, reference or None) in ``results[case.label, case.method]`` (``same_as`` names
    a case of the same method; where both ran the reference, it is compared too)."""
    where = f"{m.cell} / {case.label} ({case.method})"
    m.cases += 1
    m.labels.append(case.label)
    if case.error is not None:
        exc_type, pattern = case.error
        try:
            g, s = case.build()
            fcombine.ambient_obscurance(g, s, method=case.method)
        except exc_type as exc:
            if not re.search(pattern, str(exc)):
                raise AssertionError(f"{where}: {exc_type.__name__} without {pattern!r} in "
                                     f"its message: {exc}") from None
            m.errors += 1
            return
        raise AssertionError(f"{where}: expected {exc_type.__name__} matching {pattern!r}, "
                             "got a result")
    g, s = case.build()
    fast = fcombine.ambient_obscurance(g, s, method=case.method)
    a = fast.obscurance
    _check_range(a, f"{where}: fast obscurance")
    _check_range(fast.far, f"{where}: fast far field")
    if a.size:
        m.ao_min = min(m.ao_min, float(a.min()))
        m.ao_max = max(m.ao_max, float(a.max()))
    if not np.array_equal(fast.sky, ~np.isfinite(g.depth[g.inner])):
        raise AssertionError(f"{where}: sky mask is not the inner sky")
    if np.any(a[fast.sky] != 0.0):
        raise AssertionError(f"{where}: a sky pixel has obscurance")
    ref = None
    if case.reference:
        ref = rcombine.ambient_obscurance(g, s, method=case.method)
        _check_range(ref.obscurance, f"{where}: reference obscurance")
        diff = max(_max_diff(a, ref.obscurance), _max_diff(fast.far, ref.far))
        m.worst("fast_ref", diff)
        tol = FAST_REF_ATOL[case.method] + case.extra_atol
        if diff > tol:
            raise AssertionError(f"{where}: fast differs from the reference by {diff:.3g} "
                                 f"(tolerance {tol:g})")
    if case.same_as is not None:
        key = (case.same_as, case.method)
        if key not in results:
            raise AssertionError(f"{where}: case {case.same_as!r} must run first")
        diff = _max_diff(a, results[key][0])
        if ref is not None and results[key][1] is not None:
            # the reference must be as invariant as the fast path
            diff = max(diff, _max_diff(ref.obscurance, results[key][1]))
        m.worst("same", diff)
        m.details[f"{case.label} ({case.method})"] = diff
        if diff > case.same_tol:
            raise AssertionError(f"{where}: differs from {case.same_as!r} by {diff:.3g} "
                                 f"(tolerance {case.same_tol:g})")
    if case.plane_tol is not None:
        worst = float(a.max()) if a.size else 0.0
        m.worst("plane", worst)
        if worst > case.plane_tol:
            raise AssertionError(f"{where}: a plane receives A = {worst:.3g} (tolerance "
                                 f"{case.plane_tol:g})")
    results[case.label, case.method] = (a, None if ref is None else ref.obscurance)


def run_cell(name: str, prof: str | None = None) -> Measured:
    """Every case of cell ``name`` in profile ``prof``; raises AssertionError on the first
    case that breaks its property."""
    prof = prof or profile()
    m = Measured(name)
    results = {}
    for case in CELLS[name](prof):
        run_case(case, results, m)
    return m


# ---------------------------------------------------------------------------------------
# the cells
# ---------------------------------------------------------------------------------------

def _pick(prof, ci, nightly):
    return nightly if prof == "nightly" else ci


def _methods(prof, ci=("ssffao", "dense")):
    return _pick(prof, ci, METHODS)


def cell_depth_range(prof):
    """Per-pixel log-uniform depth over twelve decades (1e-6 .. 1e6) in one buffer."""
    h, w = _pick(prof, (12, 16), (54, 96))
    out = []
    for seed in _pick(prof, (0, 1), (0, 1, 2, 3)):
        for kind in ("perspective", "orthographic"):
            for method in _methods(prof):
                def build(seed=seed, kind=kind):
                    rng = np.random.default_rng(seed)
                    d = 10.0 ** rng.uniform(-6, 6, (h, w))
                    cam = perspective(h, w) if kind == "perspective" else orthographic(h, w)
                    return GBuffer(d, cam), small_settings(radius=1.0)
                out.append(Case(f"seed {seed}, {kind}", build, method))

    def beyond():
        rng = np.random.default_rng(300)
        return (GBuffer(10.0 ** rng.uniform(-300, 300, (h, w)), perspective(h, w)),
                small_settings(radius=1.0))
    out.append(Case("1e-300 .. 1e300 (refused)", beyond,
                    error=(ValueError, r"depth spans .* more decades than float64")))

    def sixteen():
        rng = np.random.default_rng(38)
        return (GBuffer(10.0 ** rng.uniform(-8, 8, (h, w)), perspective(h, w)),
                small_settings(radius=1.0))
    out.append(Case("1e-8 .. 1e8 (refused: fast and reference once differed by 0.3)",
                    sixteen, error=(ValueError, r"depth spans .* \(1[56]\.\d decades\)")))
    big = _pick(prof, (45, 80), (270, 480))

    def build_big():
        rng = np.random.default_rng(7)
        return (GBuffer(10.0 ** rng.uniform(-6, 6, big), perspective(*big)),
                small_settings(directions=8))
    out.append(Case(f"{big[1]}x{big[0]}, fast only", build_big, reference=False))
    return out


def cell_scene_scale(prof):
    """A whole scene scaled by 1e-30 .. 1e30 (with the radius and an orthographic pixel):
    a power-of-two factor gives the same AO bit for bit, any other factor to a rounding
    of every depth."""
    h, w = _pick(prof, (10, 14), (36, 64))
    factors = _pick(prof, (2.0 ** -100, 1e-30, 3.7e-7, 1e10, 1e30, 2.0 ** 99),
                    (2.0 ** -100, 1e-30, 1e-20, 3.7e-7, 1e-3, 1e3, 1e10, 1e20, 1e30,
                     2.0 ** 99))
    out = []
    for kind in ("perspective", "orthographic"):
        for method in _methods(prof):
            base = f"{kind} x 1"

            def build(f=1.0, kind=kind):
                d = bumpy(h, w, 3)
                if kind == "perspective":
                    cam = perspective(h, w)
                else:
                    c = orthographic(h, w)
                    cam = OrthographicCamera(c.sx * f, c.sy * f, c.cx, c.cy)
                return GBuffer(d * f, cam), small_settings(radius=1.2 * f)
            out.append(Case(base, build, method))
            for f in factors:
                exact = math.frexp(f)[0] == 0.5
                tol = 0.0 if exact else ROUNDED_SCALE_ATOL[method]
                out.append(Case(f"{kind} x {f:.3g}", lambda f=f, b=build: b(f), method,
                                reference=f in (2.0 ** -100, 1e-30, 1e30), same_as=base,
                                same_tol=tol))
    return out


def cell_focal_length(prof):
    """Perspective focal lengths 1e-3 .. 1e8 pixels (fields of view from nearly 180
    degrees to 1e-7 degrees), and the limits of :data:`ssffao.camera.FOCAL_RANGE`."""
    h, w = _pick(prof, (9, 12), (27, 48))
    out = []
    for f in _pick(prof, (1e-6, 1e-3, 0.1, 10.0, 1e3, 1e5, 1e8, 1e12),
                   (1e-6, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6,
                    1e8, 1e10, 1e12)):
        for method in _methods(prof):
            def build(f=f):
                return (GBuffer(bumpy(h, w, 4), PerspectiveCamera(f, f, w / 2, h / 2)),
                        small_settings(radius=1.0))
            out.append(Case(f"fx = fy = {f:g}", build, method))
    for f in (5e-7, 2e12):
        out.append(Case(f"fx = {f:g} (refused)",
                        lambda f=f: (GBuffer(bumpy(h, w), PerspectiveCamera(f, f, 0, 0)),
                                     small_settings()),
                        error=(ValueError, r"fx must be between")))
    return out


def cell_anisotropy(prof):
    """Non-square pixels: fx / fy (sx / sy) from 0.25 to 4; beyond 1000x refused."""
    h, w = _pick(prof, (10, 14), (36, 64))
    ratios = _pick(prof, (0.25, 1 / 1.6, 1.6, 4.0), (0.25, 0.4, 1 / 1.6, 0.8, 1.25, 1.6,
                                                     2.5, 4.0))
    out = []
    for r in ratios:
        for kind in ("perspective", "orthographic"):
            for method in _methods(prof, ("ssffao", "sparse")):
                def build(r=r, kind=kind):
                    if kind == "perspective":
                        c = perspective(h, w)
                        cam = PerspectiveCamera(c.fx * r, c.fy, c.cx, c.cy)
                    else:
                        c = orthographic(h, w)
                        cam = OrthographicCamera(c.sx * r, c.sy, c.cx, c.cy)
                    return GBuffer(bumpy(h, w, 5), cam), small_settings(b0=2, radius=0.8)
                out.append(Case(f"{kind} fx/fy = {r:g}", build, method))
    out.append(Case("fx/fy = 2000 (refused)",
                    lambda: (GBuffer(bumpy(h, w), PerspectiveCamera(2000.0, 1.0, 0, 0)),
                             small_settings()),
                    error=(ValueError, r"within 1000x")))
    return out


def cell_orthographic_pixel(prof):
    """Orthographic pixels of 1e-9 .. 1e9 view-space units at depth ~4 (a scene from a
    needle to a pancake), the same with depth scaled alike (the same AO), and a pixel
    beyond :data:`ssffao.gbuffer.ORTHO_PIXEL_RANGE` times the depth (refused)."""
    h, w = _pick(prof, (9, 12), (27, 48))
    sizes = _pick(prof, (1e-9, 1e-4, 1.0, 1e4, 1e9), (1e-9, 1e-7, 1e-5, 1e-3, 0.1, 1.0,
                                                      10.0, 1e3, 1e5, 1e7, 1e9))
    out = []
    for method in _methods(prof):
        base = "pixel 0.3, depth ~4"

        def build(sx=0.3, scale=1.0):
            return (GBuffer(bumpy(h, w, 6) * scale, OrthographicCamera(sx, sx, w / 2, h / 2)),
                    small_settings(radius=1.0 * scale))
        out.append(Case(base, build, method))
        for sx in sizes:
            out.append(Case(f"pixel {sx:g}, depth ~4", lambda sx=sx, b=build: b(sx), method))
            k = sx / 0.3
            exact = math.frexp(k)[0] == 0.5
            out.append(Case(f"pixel {sx:g}, depth x {k:.3g}",
                            lambda sx=sx, k=k, b=build: b(sx, k), method,
                            reference=sx in (1e-9, 1e9), same_as=base,
                            same_tol=0.0 if exact else ROUNDED_SCALE_ATOL[method]))
    out.append(Case("pixel 1e13 x depth (refused)",
                    lambda: (GBuffer(bumpy(h, w), OrthographicCamera(4e13, 4e13, 0, 0)),
                             small_settings()),
                    error=(ValueError, r"orthographic pixel size")))
    return out


def cell_principal_point(prof):
    """The principal point off the image: left of, right of, above and far beyond the
    buffer (a crop of a much larger image, or a shifted lens)."""
    h, w = _pick(prof, (9, 12), (27, 48))
    offsets = _pick(prof, ((-3.0, 0.5), (1.5, -2.0), (10.0, 10.0)),
                    ((-3.0, 0.5), (-0.5, -0.5), (1.5, -2.0), (0.5, 4.0), (10.0, 10.0),
                     (-100.0, 50.0)))
    out = []
    for ox, oy in offsets:
        for kind in ("perspective", "orthographic"):
            for method in _methods(prof, ("ssffao", "mipmap")):
                def build(ox=ox, oy=oy, kind=kind):
                    if kind == "perspective":
                        c = perspective(h, w)
                        cam = PerspectiveCamera(c.fx, c.fy, ox * w, oy * h)
                    else:
                        c = orthographic(h, w)
                        cam = OrthographicCamera(c.sx, c.sy, ox * w, oy * h)
                    return GBuffer(bumpy(h, w, 8), cam), small_settings()
                out.append(Case(f"{kind} c = ({ox:g} W, {oy:g} H)", build, method))
    return out


def cell_grazing_planes(prof):
    """Planes seen up to 89.999 degrees from the view vector: no occlusion. Dense and
    sparse are exact to rounding on a plane at any angle; the proxy methods have a
    bounded false occlusion at grazing angles (measured, docs/stability.md)."""
    h, w = _pick(prof, (10, 14), (36, 64))
    angles = _pick(prof, (0.0, 60.0, 89.0, 89.99, 89.999),
                   (0.0, 30.0, 60.0, 80.0, 85.0, 89.0, 89.9, 89.99, 89.999))
    tol = {"dense": 1e-9, "sparse": 1e-9, "ssffao": 3e-3, "mipmap": 1e-1}
    out = []
    for ang in angles:
        for persp in (False, True):
            for method in _methods(prof, ("ssffao", "dense")):
                def build(ang=ang, persp=persp):
                    return (plane_scene(h, w, ang, persp=persp),
                            small_settings(near_radius=8.0, radius=2.0))
                kind = "perspective" if persp else "orthographic"
                plane_tol = tol[method]
                if method == "mipmap" and persp and ang >= 89.9:
                    # a known limit of the baseline (docs/stability.md): its average-depth
                    # texels on a plane seen within 0.1 degree of edge-on occlude it
                    # (measured A 0.40, 0.98, 0.99 at 89.9, 89.99, 89.999 degrees)
                    plane_tol = None
                out.append(Case(f"{kind} {ang:g} deg", build, method, plane_tol=plane_tol))
    return out


def cell_radius(prof):
    """Falloff radius from a hundredth of a pixel's footprint to 1e6 x the scene."""
    h, w = _pick(prof, (9, 12), (27, 48))
    cam = perspective(h, w)
    foot = 4.0 / cam.fx                       # a pixel's width at the scene's depth
    radii = _pick(prof, (foot / 100, foot / 2, 1.0, 40.0, 4e6),
                  (foot / 1e4, foot / 100, foot / 2, foot * 2, 1.0, 4.0, 40.0, 4e3, 4e6))
    out = []
    for r in radii:
        for falloff in ("rational", "constant"):
            for method in _methods(prof):
                def build(r=r, falloff=falloff):
                    return GBuffer(bumpy(h, w, 9), cam), small_settings(radius=r,
                                                                      falloff=falloff)
                out.append(Case(f"R = {r:.3g} ({falloff})", build, method))
    return out


def cell_directions(prof):
    """N = 4 .. 1024 half-directions (large N on tiny buffers); odd or > 1024 refused."""
    shapes = _pick(prof, {4: (9, 12), 6: (9, 12), 64: (6, 8), 256: (4, 5), 1024: (3, 3)},
                   {4: (27, 48), 6: (27, 48), 10: (27, 48), 64: (18, 24), 256: (9, 12),
                    1024: (6, 8)})
    out = []
    for n, (h, w) in shapes.items():
        methods = _methods(prof) if n <= 64 else ("ssffao",)
        for method in methods:
            def build(n=n, h=h, w=w):
                return GBuffer(bumpy(h, w, 10), perspective(h, w)), small_settings(
                    directions=n, b0=1, near_radius=1.0)
            out.append(Case(f"N = {n} on {w}x{h}", build, method))
    for n, pattern in ((5, r"even"), (1026, r"directions must be between")):
        out.append(Case(f"N = {n} (refused)",
                        lambda n=n: (GBuffer(bumpy(4, 4), perspective(4, 4)),
                                     small_settings(directions=n)),
                        error=(ValueError, pattern)))
    return out


def cell_b0(prof):
    """Bin length B0 = 1 .. 64 (longer than the buffer), with and without LOD, one and
    two views; mipmap (whose texels are B0 wide) with one view."""
    h, w = _pick(prof, (10, 16), (36, 64))
    out = []
    for b0 in _pick(prof, (1, 2, 5, 64), (1, 2, 3, 5, 8, 16, 32, 64)):
        for lod in (True, False):
            for views in (1, 2):
                if prof == "ci" and not lod and views == 2:
                    continue
                def build(b0=b0, lod=lod, views=views):
                    return (GBuffer(bumpy(h, w, 11), perspective(h, w)),
                            small_settings(b0=b0, lod=lod, views=views, near_radius=2.0))
                out.append(Case(f"B0 = {b0}, lod {lod}, {views} view(s)", build, "ssffao"))
                if views == 1:
                    out.append(Case(f"B0 = {b0}, lod {lod}, mipmap", build, "mipmap"))
    out.append(Case("B0 = 0 (refused)", lambda: (None, small_settings(b0=0)),
                    error=(ValueError, r"b0 must be between")))
    return out


def cell_buffer_size(prof):
    """Buffers from 2 x 2 (the smallest accepted) up; 1 x N refused."""
    ref_shapes = _pick(prof, ((2, 2), (2, 3), (5, 2), (2, 9), (8, 8), (27, 48)),
                       ((2, 2), (2, 3), (3, 2), (5, 2), (2, 9), (9, 2), (8, 8), (27, 48),
                        (54, 96)))
    fast_shapes = _pick(prof, ((90, 160), (180, 320)),
                        ((180, 320), (720, 1280), (1080, 1920), (2160, 3840)))
    out = []
    for (h, w) in ref_shapes:
        for method in _methods(prof):
            def build(h=h, w=w):
                return GBuffer(bumpy(h, w, 12), perspective(h, w)), small_settings()
            out.append(Case(f"{w}x{h}", build, method))
    for (h, w) in fast_shapes:
        def build(h=h, w=w):
            return (GBuffer(bumpy(h, w, 12), perspective(h, w)),
                    Settings(directions=8, radius=1.0))
        out.append(Case(f"{w}x{h}, default settings, fast only", build, reference=False))
    out.append(Case("1x5 (refused)", lambda: (GBuffer(np.ones((1, 5)), perspective(1, 5)),
                                              small_settings()),
                    error=(ValueError, r"at least 2 x 2")))
    return out


def cell_guard_band(prof):
    """Guard band from 0 to its maximum (one inner pixel left), and one too many."""
    h, w = _pick(prof, (11, 15), (27, 48))
    gmax = ((w - 1) // 2, (h - 1) // 2)
    bands = _pick(prof, ((0, 0), (1, 1), (3, 2), (gmax[0], 0), (0, gmax[1]), gmax),
                  ((0, 0), (1, 1), (2, 3), (5, 5), (gmax[0], 0), (0, gmax[1]),
                   (gmax[0] - 1, gmax[1] - 1), gmax))
    out = []
    for gx, gy in bands:
        for method in _methods(prof):
            def build(gx=gx, gy=gy):
                return (GBuffer(bumpy(h, w, 13), perspective(h, w), gx, gy),
                        small_settings())
            out.append(Case(f"gx, gy = {gx}, {gy}", build, method))
    out.append(Case("guard leaves no inner pixel (refused)",
                    lambda: (GBuffer(bumpy(h, w), perspective(h, w), gmax[0] + 1, 0),
                             small_settings()),
                    error=(ValueError, r"leaves no inner pixels")))
    return out


def cell_sky(prof):
    """Sky from 0 to 100% of the buffer: random holes, one region, sky only in the guard
    band, one finite pixel among sky."""
    h, w = _pick(prof, (10, 14), (36, 64))
    out = []
    fractions = _pick(prof, (0.0, 0.3, 0.9, 0.99, 1.0), (0.0, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9,
                                                         0.99, 1.0))
    for frac in fractions:
        for pattern in ("holes", "region"):
            for method in _methods(prof):
                def build(frac=frac, pattern=pattern):
                    d = bumpy(h, w, 14)
                    rng = np.random.default_rng(15)
                    if pattern == "holes":
                        sky = rng.random((h, w)) < frac
                    else:
                        sky = (np.arange(w)[None, :] + 0.5 * np.arange(h)[:, None]
                               < frac * 1.5 * w)
                    return GBuffer(np.where(sky, np.inf, d), perspective(h, w), 1, 1), \
                        small_settings()
                out.append(Case(f"{100 * frac:g}% sky ({pattern})", build, method))
    for method in _methods(prof):
        def guard_sky():
            d = bumpy(h, w, 16)
            d[:2], d[-2:], d[:, :2], d[:, -2:] = np.inf, np.inf, np.inf, np.inf
            return GBuffer(d, perspective(h, w), 2, 2), small_settings()

        def lone():
            d = np.full((h, w), np.inf)
            d[h // 2, w // 2] = 3.0
            return GBuffer(d, perspective(h, w)), small_settings()
        def ortho_all_sky():
            # nothing to judge a pixel size against: no error, no obscurance
            return (GBuffer(np.full((h, w), np.inf), OrthographicCamera(1e-40, 1e-40, 0, 0)),
                    small_settings())
        out.append(Case("sky filling the guard band", guard_sky, method))
        out.append(Case("all sky, orthographic pixel 1e-40", ortho_all_sky, method))
        out.append(Case("one finite pixel", lone, method))
    return out


def cell_dtype(prof):
    """float16 / float32 / float64 depth and normals holding the same values give the
    same AO bit for bit (float16 is promoted to float32, then every stage is float64);
    integer depth is read as float64; other dtypes are refused."""
    h, w = _pick(prof, (9, 12), (27, 48))
    values = bumpy(h, w, 17).astype(np.float16)      # representable in every dtype

    def normals_of(dtype):
        from ssffao.gbuffer import normals_from_depth
        return normals_from_depth(values.astype(np.float64),
                                  perspective(h, w)).astype(np.float16).astype(dtype)
    out = []
    for method in _methods(prof):
        base = "float64"
        for dt in ("float64", "float32", "float16"):
            out.append(Case(dt, lambda dt=dt: (GBuffer(values.astype(dt), perspective(h, w)),
                                               small_settings()),
                            method, reference=dt == "float16",
                            same_as=None if dt == base else base))
        nbase = "normals float64"
        for dt in ("float64", "float32", "float16"):
            out.append(Case(f"normals {dt}",
                            lambda dt=dt: (GBuffer(values.astype(np.float32), perspective(h, w),
                                                   normals=normals_of(dt)), small_settings()),
                            method, reference=dt == "float16",
                            same_as=None if dt == "float64" else nbase))
    out.append(Case("int32 depth", lambda: (GBuffer(np.round(values * 4).astype(np.int32),
                                                    perspective(h, w)),
                                            small_settings(radius=4.0))))
    for bad, pattern in ((np.complex128, r"real-valued"), (np.bool_, r"real-valued")):
        out.append(Case(f"{np.dtype(bad).name} depth (refused)",
                        lambda bad=bad: (GBuffer(np.ones((h, w), bad), perspective(h, w)),
                                         small_settings()),
                        error=(TypeError, pattern)))
    return out


def hardware_depth(depth, camera, shape, *, near, far=math.inf, reversed_z=True,
                   convention="d3d", dtype=np.float32):
    """Linear ``depth`` written as a renderer would store it (NDC depth of the camera's
    projection in ``dtype``; sky at the far value), and read back with
    :func:`ssffao.camera.linear_depth_from_ndc`. Returns ``(stored, linear)``."""
    h, w = shape
    p = perspective_projection_matrix(camera.fx, camera.fy, camera.cx, camera.cy, w, h, near,
                                      far, convention=convention, reversed_z=reversed_z)
    z = ndc_from_linear_depth(np.where(np.isfinite(depth), depth, np.inf), p)
    stored = z.astype(dtype)
    bg = float(np.asarray(ndc_from_linear_depth(np.inf, p), dtype))
    return stored, linear_depth_from_ndc(stored, p, background=bg)


def cell_hardware_depth(prof):
    """float32 hardware depth -- reversed-Z with an infinite or a far far plane, the
    classic D3D and OpenGL mappings for contrast -- read with
    :func:`ssffao.camera.linear_depth_from_ndc`, against the exact linear depth. A
    scene from 1 to 1000 units with near = 0.01; reversed-Z keeps about 7 significant
    digits everywhere."""
    h, w = _pick(prof, (12, 16), (36, 64))
    cam = perspective(h, w)
    d = bumpy(h, w, 18, base=1.0, relief=0.6) ** 3 * 40
    d[0, :3] = np.inf
    classic = _pick(prof, CLASSIC_Z_ATOL, CLASSIC_Z_ATOL_NIGHTLY)
    out = []
    for method in _methods(prof):
        base = "linear float64"
        out.append(Case(base, lambda: (GBuffer(d, cam), small_settings(radius=20.0)),
                        method))
        for label, kw, tol in (
                ("reversed-Z, infinite far", dict(reversed_z=True), REVERSED_Z_ATOL),
                ("reversed-Z, far 1e4", dict(reversed_z=True, far=1e4), REVERSED_Z_ATOL),
                ("D3D [0, 1], far 1e4", dict(reversed_z=False, far=1e4), classic),
                ("OpenGL [-1, 1], far 1e4", dict(reversed_z=False, far=1e4,
                                                 convention="gl"), classic)):
            def build(kw=kw):
                _, lin = hardware_depth(d, cam, (h, w), near=0.01, **kw)
                return GBuffer(lin, cam), small_settings(radius=20.0)
            out.append(Case(f"float32 {label}", build, method, reference=False,
                            same_as=base, same_tol=tol))
    return out


def user_falloff(radius):
    """A user falloff (a Gaussian) through :meth:`Falloff.from_function`."""
    return Falloff.from_function(lambda x: np.exp(-(x / radius) ** 2), radius, name="gauss")


def cell_falloffs(prof):
    """Every named falloff and a user function, every method; the scene scaled by a power
    of two (2^-600 .. 2^600: the same AO bit for bit) and by 1e-100 / 1e200."""
    h, w = _pick(prof, (9, 12), (27, 48))
    out = []
    for name in FALLOFF_NAMES + ("user",):
        for method in _methods(prof, ("ssffao", "sparse")):
            base = f"{name}"

            def build(f=1.0, name=name):
                fo = user_falloff(1.5 * f) if name == "user" else name
                return (GBuffer(bumpy(h, w, 19) * f, perspective(h, w)),
                        small_settings(falloff=fo, radius=1.5 * f))
            extra = 2 * user_falloff(1.5).table_error if name == "user" else 0.0
            out.append(Case(base, build, method, extra_atol=extra))
            for f in (2.0 ** -600, 2.0 ** -300, 2.0 ** 300, 2.0 ** 600, 1e-100, 1e200):
                exact = math.frexp(f)[0] == 0.5
                out.append(Case(f"{name} x {f:.3g}", lambda f=f, b=build: b(f), method,
                                reference=f in (2.0 ** -600, 2.0 ** 600), same_as=base,
                                same_tol=0.0 if exact else ROUNDED_SCALE_ATOL[method],
                                extra_atol=extra))
    return out


def cell_normals(prof):
    """Given normals: any finite length (1e-300 .. 1e200) is a direction; infinite, NaN
    and zero normals at a receiver are refused by pixel; normals perpendicular to the
    view ray and facing away from the camera give a finite AO in [0, 1] that both
    implementations agree on (the integral of the given hemisphere, docs/stability.md)."""
    h, w = _pick(prof, (9, 12), (27, 48))
    d = bumpy(h, w, 20)
    from ssffao.gbuffer import normals_from_depth
    n0 = normals_from_depth(d, perspective(h, w))
    view = perspective(h, w).view_dirs(*perspective(h, w).pixel_grid(h, w))
    out = []
    for method in _methods(prof):
        base = "unit"
        out.append(Case(base, lambda: (GBuffer(d, perspective(h, w), normals=n0),
                                       small_settings()), method))
        for k in (1e-300, 1e-20, 1e20, 1e200):
            out.append(Case(f"length {k:g}",
                            lambda k=k: (GBuffer(d, perspective(h, w), normals=n0 * k),
                                         small_settings()),
                            method, reference=False, same_as=base, same_tol=1e-12))
        perp = np.cross(view, [0.0, 1.0, 0.0])
        out.append(Case("perpendicular to V",
                        lambda: (GBuffer(d, perspective(h, w), normals=perp),
                                 small_settings()), method))
        out.append(Case("sky pixels' normals NaN",
                        lambda: (GBuffer(np.where(d > 4.6, np.inf, d), perspective(h, w),
                                         normals=np.where((d > 4.6)[..., None], np.nan, n0)),
                                 small_settings()), method))
    for label, value, pattern in (("infinite", np.inf, r"NaN or infinite"),
                                  ("NaN", np.nan, r"NaN or infinite"),
                                  ("zero", 0.0, r"zero-length")):
        def build(value=value):
            n = n0.copy()
            n[2, 3] = value
            return GBuffer(d, perspective(h, w), normals=n), small_settings()
        out.append(Case(f"{label} normal (refused)", build,
                        error=(ValueError, pattern + r".*row 2, column 3")))
    return out


def cell_degenerate(prof):
    """Degenerate pixels: depth steps of 1e12 between neighbours, subnormal and near
    float64's largest depths, a checkerboard of sky, a one-pixel-wide buffer strip."""
    h, w = _pick(prof, (9, 12), (27, 48))
    out = []

    def steps():
        d = bumpy(h, w, 21)
        d[:, ::2] *= 1e12
        return GBuffer(d, perspective(h, w)), small_settings(radius=1e6)

    def checker():
        d = bumpy(h, w, 22)
        d[(np.add.outer(np.arange(h), np.arange(w)) % 2) == 1] = np.inf
        return GBuffer(d, perspective(h, w)), small_settings()

    def subnormal():
        return (GBuffer(bumpy(h, w, 23) * 2.0 ** -1060, perspective(h, w)),
                small_settings(radius=2.0 ** -1060))

    def huge():
        # (Settings refuses a radius above 1e300)
        return (GBuffer(bumpy(h, w, 23) * 2.0 ** 990, perspective(h, w)),
                small_settings(radius=2.0 ** 990))

    def spike():
        d = np.full((h, w), 5.0)
        d[h // 2, w // 2] = 1e-6
        return GBuffer(d, perspective(h, w)), small_settings()
    for method in _methods(prof):
        out += [Case("depth steps of 1e12", steps, method),
                Case("checkerboard sky", checker, method),
                Case("subnormal depth (2^-1060)", subnormal, method),
                Case("depth 2^990", huge, method),
                Case("a 1e-6 spike in a wall at 5", spike, method)]
    return out


CELLS = {
    "depth range": cell_depth_range,
    "scene scale": cell_scene_scale,
    "focal length": cell_focal_length,
    "anisotropy": cell_anisotropy,
    "orthographic pixel": cell_orthographic_pixel,
    "principal point": cell_principal_point,
    "grazing planes": cell_grazing_planes,
    "radius": cell_radius,
    "directions": cell_directions,
    "B0": cell_b0,
    "buffer size": cell_buffer_size,
    "guard band": cell_guard_band,
    "sky": cell_sky,
    "dtype": cell_dtype,
    "hardware depth": cell_hardware_depth,
    "falloffs": cell_falloffs,
    "normals": cell_normals,
    "degenerate pixels": cell_degenerate,
}
