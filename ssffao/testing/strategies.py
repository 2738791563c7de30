"""Hypothesis strategies: random cameras, depth buffers, G-buffers, settings, ``(gbuffer,
settings)`` cases, raised height fields and malformed depth buffers. Hypothesis is
imported on first use, so the rest of the kit needs NumPy alone."""

from __future__ import annotations

import math

import numpy as np

from ..camera import Camera, OrthographicCamera, PerspectiveCamera
from ..falloff import FALLOFF_NAMES
from ..gbuffer import GBuffer
from ..settings import Settings
from .scenes import (_corner_rays, _unit, plane_depth, plane_normal_visible, scene_scale,
                     with_normals)

DEPTH_KINDS = ("smooth", "stepped", "noisy", "plane", "decades")
SKY_KINDS = ("none", "holes", "region")
CAMERA_KINDS = ("perspective", "orthographic")


def _st():
    try:
        from hypothesis import strategies
    except ImportError as exc:  # pragma: no cover
        raise ImportError("ssffao.testing strategies need hypothesis "
                          "(pip install 'ssffao[test]')") from exc
    return strategies


def _as_strategy(st, x):
    return x if isinstance(x, st.SearchStrategy) else st.just(x)


def cameras(shape=(32, 32), *, kinds=CAMERA_KINDS, scale: float = 1.0,
            symmetric: bool = False, fov_deg=(20.0, 100.0), aspect=(0.6, 1.6)):
    """Cameras for an ``(H, W)`` buffer (guard band included).

    Perspective: vertical field of view ``fov_deg`` (20..100 degrees) over the buffer,
    ``fx / fy`` in ``aspect`` (default ``[0.6, 1.6]``), principal point off-centre by up to 30% of the buffer.
    Orthographic: pixel size ``scale * 10^[-2.5, -0.5]`` with ``sx / sy`` in ``[0.6, 1.6]``
    and the same off-centre principal point. ``symmetric`` forces ``fx = fy`` (``sx = sy``)
    and ``cx = cy`` (for transposition tests; then ``H`` must equal ``W``).
    """
    st = _st()
    h, w = shape

    @st.composite
    def build(draw):
        kind = draw(st.sampled_from(tuple(kinds)))
        ratio = 1.0 if symmetric else draw(st.floats(*aspect))
        ox = draw(st.floats(-0.3, 0.3))
        oy = ox if symmetric else draw(st.floats(-0.3, 0.3))
        cx, cy = w / 2 + ox * w, h / 2 + oy * h
        if symmetric:
            cy = cx
        if kind == "perspective":
            fov = draw(st.floats(*fov_deg))
            fy = (h / 2) / math.tan(math.radians(fov) / 2)
            return PerspectiveCamera(fy * ratio, fy, cx, cy)
        px = scale * 10 ** draw(st.floats(-2.5, -0.5))
        return OrthographicCamera(px * ratio, px, cx, cy)

    return build()


def _smooth_field(rng_params, x, y):
    """Sum of low-frequency sines, roughly in [-1, 1]."""
    out = np.zeros_like(x)
    for amp, fx, fy, ph in rng_params:
        out += amp * np.sin(2 * np.pi * (fx * x + fy * y) + ph)
    total = sum(abs(p[0]) for p in rng_params) or 1.0
    return out / total


def depth_buffers(camera: Camera, shape, *, kinds=DEPTH_KINDS, sky=SKY_KINDS,
                  dtypes=("float32", "float64"), log10_depth=(-4.0, 6.0),
                  min_grazing_deg: float | None = None):
    """Linear depth buffers ``(H, W)`` for ``camera``.

    ``kinds``: ``smooth`` (a sum of 1-4 low-frequency sines, relief 0.1%-50% of the base
    depth), ``stepped`` (piecewise-constant: half-plane steps of any orientation and
    boxes, so discontinuities of every direction), ``noisy`` (smooth plus per-pixel noise
    of 0.01%-10%), ``plane`` (a plane of any orientation facing the camera; sky beyond its
    horizon; see ``min_grazing_deg``), ``decades`` (log-depth smooth, spanning up to ten
    decades inside one buffer). The base depth is ``10^log10_depth`` (default 1e-4..1e6).

    ``sky``: ``none``, ``holes`` (isolated sky pixels) or ``region`` (a sky half-plane or
    disc); a plane keeps its own horizon sky and gets no extra sky. ``dtypes``: the
    array's float type. ``min_grazing_deg`` (plane only): the plane is seen everywhere
    at least this far above grazing (orthographic: its normal within ``90 - min`` of the
    view axis), so no pixel is sky.
    """
    st = _st()
    h, w = shape

    sines = st.lists(st.tuples(st.floats(0.2, 1.0), st.floats(-2.5, 2.5), st.floats(-2.5, 2.5),
                               st.floats(0, 2 * np.pi)), min_size=1, max_size=4)

    @st.composite
    def build(draw):
        kind = draw(st.sampled_from(tuple(kinds)))
        d0 = 10.0 ** draw(st.floats(*log10_depth))
        seed = draw(st.integers(0, 2 ** 32 - 1))
        rng = np.random.default_rng(seed)
        u, v = camera.pixel_grid(h, w)
        x, y = u / w, v / h
        if kind == "smooth":
            rel = 10 ** draw(st.floats(-3.0, math.log10(0.5)))
            d = d0 * (1 + rel * _smooth_field(draw(sines), x, y))
        elif kind == "noisy":
            rel = 10 ** draw(st.floats(-3.0, math.log10(0.3)))
            noise = 10 ** draw(st.floats(-4.0, -1.0))
            d = d0 * (1 + rel * _smooth_field(draw(sines), x, y))
            d *= 1 + noise * np.clip(rng.standard_normal((h, w)), -3, 3)
        elif kind == "stepped":
            d = np.full((h, w), d0)
            for _ in range(draw(st.integers(1, 4))):
                ang = draw(st.floats(0, 2 * np.pi))
                px, py = draw(st.floats(0, 1)), draw(st.floats(0, 1))
                dh = d0 * draw(st.floats(-0.6, 0.6))
                d += np.where(np.cos(ang) * (x - px) + np.sin(ang) * (y - py) > 0, dh, 0.0)
            for _ in range(draw(st.integers(0, 3))):
                x0, y0 = draw(st.floats(0, 0.9)), draw(st.floats(0, 0.9))
                bw, bh = draw(st.floats(0.05, 0.5)), draw(st.floats(0.05, 0.5))
                inside = (x >= x0) & (x < x0 + bw) & (y >= y0) & (y < y0 + bh)
                d = np.where(inside, d0 * draw(st.floats(0.3, 1.5)), d)
            d = np.maximum(d, 0.05 * d0)
        elif kind == "decades":
            lo = draw(st.floats(log10_depth[0], log10_depth[1]))
            hi = draw(st.floats(lo, log10_depth[1]))
            d = 10.0 ** (lo + (hi - lo) * (0.5 + 0.5 * _smooth_field(draw(sines), x, y)))
        elif kind == "plane":
            d = _draw_plane(draw, st, camera, shape, d0, min_grazing_deg)
        else:
            raise ValueError(f"unknown depth kind {kind!r}")
        if kind != "plane":
            sk = draw(st.sampled_from(tuple(sky)))
            if sk == "holes":
                p = draw(st.floats(0.005, 0.2))
                d = np.where(rng.random((h, w)) < p, np.inf, d)
            elif sk == "region":
                if draw(st.booleans()):
                    ang = draw(st.floats(0, 2 * np.pi))
                    off = draw(st.floats(0.1, 0.6))
                    m = np.cos(ang) * (x - 0.5) + np.sin(ang) * (y - 0.5) > off - 0.5
                else:
                    cx_, cy_ = draw(st.floats(0, 1)), draw(st.floats(0, 1))
                    rad = draw(st.floats(0.05, 0.4))
                    m = (x - cx_) ** 2 + (y - cy_) ** 2 < rad ** 2
                d = np.where(m, np.inf, d)
        dtype = np.dtype(draw(st.sampled_from(tuple(dtypes))))
        return d.astype(dtype)

    return build()


def _draw_plane(draw, st, camera, shape, d0, min_grazing_deg):
    phi = draw(st.floats(0, 2 * np.pi))
    frac = draw(st.floats(0, 1))
    if not camera.is_perspective:
        g = 1.0 if min_grazing_deg is None else min_grazing_deg
        theta = frac * math.radians(90 - g)
        n = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                      math.cos(theta)])
        return plane_depth(camera, shape, n, d0)
    if min_grazing_deg is None:
        theta = frac * math.radians(89.0)
        n = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                      math.cos(theta)])
        return plane_depth(camera, shape, n, d0)
    # rotate away from the mean corner direction, as far as the grazing limit allows
    rays = _corner_rays(camera, shape)
    centre = _unit(-rays.sum(axis=0))
    e1 = _unit(np.cross(centre, [0.0, 1.0, 0.0] if abs(centre[1]) < 0.9 else [1.0, 0, 0]))
    e2 = np.cross(centre, e1)
    tdir = math.cos(phi) * e1 + math.sin(phi) * e2

    def normal(t):
        return _unit(centre + t * tdir)

    if not plane_normal_visible(camera, shape, centre, min_grazing_deg):
        from hypothesis import assume
        assume(False)
    lo, hi = 0.0, 1.0
    while plane_normal_visible(camera, shape, normal(hi), min_grazing_deg) and hi < 1e6:
        lo, hi = hi, 2 * hi
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if plane_normal_visible(camera, shape, normal(mid),
                                                   min_grazing_deg) else (lo, mid)
    n = normal(frac * lo)
    return plane_depth(camera, shape, n, d0, horizon_deg=0.0)


def gbuffers(*, inner=(12, 40), guard=(0, 6), square: bool = False, kinds=DEPTH_KINDS,
             camera_kinds=CAMERA_KINDS, sky=SKY_KINDS, dtypes=("float32", "float64"),
             symmetric_camera: bool = False, min_grazing_deg: float | None = None,
             log10_depth=(-4.0, 6.0), normals: bool = False, aspect=(0.6, 1.6)):
    """G-buffers: inner size ``inner`` (min, max) pixels per side, guard band ``guard``
    (min, max) per side, a camera of :func:`cameras` (``fx / fy`` in ``aspect``) for the
    whole buffer and a depth of
    :func:`depth_buffers`. ``square`` (and ``symmetric_camera``, which implies equal
    guards) for transposition tests; ``normals`` attaches the reconstructed normals
    explicitly (as a renderer would)."""
    st = _st()

    @st.composite
    def build(draw):
        iw = draw(st.integers(*inner))
        ih = iw if square or symmetric_camera else draw(st.integers(*inner))
        gx = draw(st.integers(*guard))
        gy = gx if symmetric_camera else draw(st.integers(*guard))
        shape = (ih + 2 * gy, iw + 2 * gx)
        cam = draw(cameras(shape, kinds=camera_kinds, symmetric=symmetric_camera,
                           aspect=aspect))
        if not cam.is_perspective:
            # orthographic: the scene's depth scale is relative to the pixel size
            exp = draw(st.floats(*log10_depth))
            sx_rel = cam.sx / cam.sy
            px = 10 ** exp * 10 ** draw(st.floats(-2.0, -0.5))
            cam = OrthographicCamera(px * sx_rel, px, cam.cx, cam.cy)
            depth = draw(depth_buffers(cam, shape, kinds=kinds, sky=sky, dtypes=dtypes,
                                       log10_depth=(exp, exp),
                                       min_grazing_deg=min_grazing_deg))
        else:
            depth = draw(depth_buffers(cam, shape, kinds=kinds, sky=sky, dtypes=dtypes,
                                       log10_depth=log10_depth,
                                       min_grazing_deg=min_grazing_deg))
        g = GBuffer(depth, cam, gx, gy)
        if normals:
            g = with_normals(g)
        return g

    return build()


def settings(*, scale: float = 1.0, radius_rel=(0.01, 3.0), falloffs=FALLOFF_NAMES,
             directions=(4, 8, 16), **fixed):
    """Random valid :class:`~ssffao.settings.Settings`: ``directions`` from {4, 8, 16},
    ``b0`` 1..16, 1 or 2 views (tilt 5..45 degrees), LOD on/off, ``near_radius`` 0..16,
    ``sector_scale`` 0..2, ``lod_split`` 0 or 1..3, ``far_spacing`` 0.5..1.25 (see below), ``near_step`` 0.5..2, exact near field
    on/off, far-only on/off, ``falloffs`` by name, radius ``scale * 10^[log10 radius_rel]``
    (pass :func:`scene_scale` of the buffer), quadrature 1..8 nodes, midpoint or closed-form
    piece integral, segment / endpoint falloff distance, every skip on/off. Keyword ``fixed`` fields override (a value or a
    strategy), e.g. ``settings(views=2, falloff=st.sampled_from(["linear", "constant"]))``.

    ``far_spacing`` is drawn from ``[0.5, 1.25]`` by default, around its default 0.8 and
    the paper's 1. Wider spacings, where ``far_spacing * 2 pi / N >= 2`` and every LOD
    level's bin length fits the spacing from the far field's first bin on, are valid: the
    reach skip caps the level at the levels built, and
    ``tests/property/test_prop_skips.py::test_wide_far_spacing_with_finite_falloff``
    checks such a case (finite-support falloff, skip on equals off). Pass
    ``far_spacing=...`` to draw them here.
    """
    st = _st()
    lo, hi = (math.log10(r) for r in radius_rel)
    base = dict(
        directions=st.sampled_from(tuple(directions)),
        b0=st.integers(1, 16),
        views=st.sampled_from((1, 2)),
        view_tilt_deg=st.floats(5.0, 45.0),
        lod=st.booleans(),
        far_spacing=st.floats(0.5, 1.25),
        sector_scale=st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 2.0)),
        lod_split=st.one_of(st.just(0.0), st.just(1.2), st.floats(1.0, 3.0)),
        near_radius=st.one_of(st.integers(0, 16).map(float), st.floats(0.0, 16.0)),
        near_step=st.sampled_from((0.5, 1.0, 1.5, 2.0)),
        near_exact=st.booleans(),
        far_only=st.booleans(),
        falloff=st.sampled_from(tuple(falloffs)),
        radius=st.floats(lo, hi).map(lambda e: scale * 10.0 ** e),
        quadrature=st.sampled_from((1, 2, 4, 8)),
        piece_integral=st.sampled_from(("midpoint", "closed_form")),
        falloff_distance=st.sampled_from(("segment", "endpoint")),
        skip_sky=st.booleans(),
        skip_unreachable=st.booleans(),
        skip_converged=st.booleans(),
    )
    unknown = set(fixed) - {f for f in Settings.__dataclass_fields__ if not f.startswith("_")}
    if unknown:
        raise TypeError(f"unknown Settings fields {sorted(unknown)}")
    for k, v in fixed.items():
        base[k] = _as_strategy(st, v)
    return st.fixed_dictionaries(base).map(lambda kw: Settings(**kw))


OCCLUDER_KINDS = ("pit", "box", "step")

OCCLUDED_RADIUS_REL = (0.2, 3.0)
"""The falloff radius, relative to :func:`scene_scale`, of :func:`occluded_cases`."""

FAR_ONLY_REACH = 4
"""The largest ``near_radius`` and ``b0`` of a far-only draw of :func:`occluded_cases`: its
far field starts within ``2 * FAR_ONLY_REACH`` pixels of the receiver."""


def with_occluder(gbuffer: GBuffer, *, kinds=OCCLUDER_KINDS):
    """``gbuffer`` with an occluder of ``kinds`` stamped around one of its finite inner
    pixels, the pivot:

    * ``pit``: a rectangle around the pivot (half-sizes 2..H/4 and 2..W/4 of the inner
      size) moved away from the camera: the receivers on its floor face walls on every
      side;
    * ``box``: the rectangle moved toward the camera: its surround faces it;
    * ``step``: a half-plane of any orientation, bounded by a line through the pivot,
      moved toward the camera.

    Depth there is scaled about the camera by ``1 + k`` (pit) or ``1 - k`` (box, step),
    ``k`` in ``[0.3, 0.8]``, so a plane stays a plane and sky stays sky. The pivot is at
    least 2 pixels inside the inner border where there is room (a receiver on the
    buffer's edge reconstructs its normal from its one neighbour, the occluder, and its
    hemisphere then lies along the wall) and no farther than the median depth (where a
    perspective pixel spans no more than at the depth the radius is drawn relative to).
    The dtype is kept, and explicit normals are reconstructed from the new depth. A
    buffer without a finite inner pixel is returned as it is."""
    st = _st()

    @st.composite
    def build(draw):
        d = np.asarray(gbuffer.depth, np.float64)
        rs, cs = gbuffer.inner
        fin = np.isfinite(d[rs, cs])
        if not fin.any():
            return gbuffer
        inside = np.zeros_like(fin)
        inside[2:-2, 2:-2] = fin[2:-2, 2:-2]
        pick = inside if inside.any() else fin
        near = pick & (d[rs, cs] <= np.median(d[rs, cs][fin]))
        finite = np.argwhere(near if near.any() else pick)
        kind = draw(st.sampled_from(tuple(kinds)))
        r0, c0 = finite[draw(st.integers(0, len(finite) - 1))]
        r0, c0 = r0 + rs.start, c0 + cs.start
        ih, iw = gbuffer.inner_shape
        r, c = np.mgrid[0:d.shape[0], 0:d.shape[1]]
        if kind == "step":
            ang = draw(st.floats(0, 2 * np.pi))
            m = np.cos(ang) * (c - c0) + np.sin(ang) * (r - r0) > 0
        else:
            hy = draw(st.integers(2, max(2, ih // 4)))
            hx = draw(st.integers(2, max(2, iw // 4)))
            m = (np.abs(r - r0) <= hy) & (np.abs(c - c0) <= hx)
        k = draw(st.floats(0.3, 0.8))
        d = np.where(m, d * ((1 + k) if kind == "pit" else (1 - k)), d)
        out = GBuffer(d.astype(gbuffer.depth.dtype), gbuffer.camera, gbuffer.gx, gbuffer.gy)
        return with_normals(out) if gbuffer.normals is not None else out

    return build()


def occluded_cases(*, gbuffer_kwargs=None, settings_kwargs=None, kinds=OCCLUDER_KINDS):
    """``(gbuffer, settings)`` pairs that see occlusion: :func:`settings` for a
    :func:`gbuffers` draw, with the radius in :data:`OCCLUDED_RADIUS_REL` of its
    :func:`scene_scale` (so that the falloff reaches across several pixels), and the
    buffer with an occluder of ``kinds`` stamped into it (:func:`with_occluder`). A
    far-only draw gets a near radius and ``b0`` of at most :data:`FAR_ONLY_REACH`, so that
    the far field starts next to the walls. ``settings_kwargs`` override all of these
    (``radius_rel``, ``far_only``, ``near_radius``, ``b0``) and can then draw cases that
    see nothing."""
    st = _st()
    gk = dict(gbuffer_kwargs or {})
    sk = dict(settings_kwargs or {})
    sk.setdefault("radius_rel", OCCLUDED_RADIUS_REL)

    @st.composite
    def build(draw):
        g = draw(gbuffers(**gk))
        kw = dict(sk)
        if "far_only" not in kw:
            kw["far_only"] = draw(st.booleans())
            if kw["far_only"]:
                kw.setdefault("near_radius", st.floats(0.0, float(FAR_ONLY_REACH)))
                kw.setdefault("b0", st.integers(1, FAR_ONLY_REACH))
        s = draw(settings(scale=scene_scale(g), **kw))
        return draw(with_occluder(g, kinds=kinds)), s

    return build()


def ao_cases(*, gbuffer_kwargs=None, settings_kwargs=None, occluders=OCCLUDER_KINDS):
    """``(gbuffer, settings)`` pairs: a :func:`gbuffers` draw and :func:`settings` with
    the radius relative to that buffer's :func:`scene_scale`.

    So that the examples can fail, each draw is one of :func:`occluded_cases`, with an
    occluder of ``occluders`` (a pit, a box or a step) stamped into the buffer and the
    settings drawn to see it. ``occluders=()`` draws the buffer and the settings as
    :func:`gbuffers` and :func:`settings` alone draw them (where a plane, a faint relief,
    a tiny radius or a far field past the buffer can give ``A = 0`` everywhere)."""
    st = _st()
    gk = dict(gbuffer_kwargs or {})
    sk = dict(settings_kwargs or {})
    kinds = tuple(occluders)
    if kinds:
        return occluded_cases(gbuffer_kwargs=gk, settings_kwargs=sk, kinds=kinds)

    @st.composite
    def build(draw):
        g = draw(gbuffers(**gk))
        return g, draw(settings(scale=scene_scale(g), **sk))

    return build()


def raised_depths(gbuffer: GBuffer):
    """Depths of ``gbuffer`` with some finite pixels moved toward the camera (``0 < d' <=
    d``, sky unchanged): a random set (a box, a half-plane or scattered pixels) lowered by
    a factor in ``[0.05, 1)``, in float64."""
    st = _st()
    h, w = gbuffer.shape

    @st.composite
    def build(draw):
        d = np.asarray(gbuffer.depth, np.float64)
        seed = draw(st.integers(0, 2 ** 32 - 1))
        rng = np.random.default_rng(seed)
        how = draw(st.sampled_from(("box", "halfplane", "scatter")))
        u, v = gbuffer.camera.pixel_grid(h, w)
        x, y = u / w, v / h
        if how == "box":
            x0, y0 = draw(st.floats(0, 0.9)), draw(st.floats(0, 0.9))
            bw, bh = draw(st.floats(0.05, 0.6)), draw(st.floats(0.05, 0.6))
            m = (x >= x0) & (x < x0 + bw) & (y >= y0) & (y < y0 + bh)
        elif how == "halfplane":
            ang, off = draw(st.floats(0, 2 * np.pi)), draw(st.floats(-0.4, 0.4))
            m = np.cos(ang) * (x - 0.5) + np.sin(ang) * (y - 0.5) > off
        else:
            m = rng.random((h, w)) < draw(st.floats(0.01, 0.5))
        factor = draw(st.floats(0.05, 0.99))
        jitter = draw(st.booleans())
        f = factor * (rng.uniform(0.8, 1.0, (h, w)) if jitter else 1.0)
        out = np.where(m & np.isfinite(d), d * np.minimum(f, 0.99), d)
        return out

    return build()


def bad_depths():
    """``(depth, expected_word)``: malformed depth buffers and a word the error must
    mention: NaN (``"NaN"``), zero / negative / ``-inf`` (``"positive"``), wrong number of
    dimensions (``"2-D"``), fewer than 2 x 2 pixels (``"at least 2 x 2"``)."""
    st = _st()

    @st.composite
    def build(draw):
        h, w = draw(st.integers(2, 12)), draw(st.integers(2, 12))
        d = np.full((h, w), 10 ** draw(st.floats(-3, 3)))
        dtype = draw(st.sampled_from(("float32", "float64")))
        problem = draw(st.sampled_from(("nan", "zero", "negative", "-inf", "1d", "3d",
                                        "tiny")))
        r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        if problem == "nan":
            d[r, c] = np.nan
            return d.astype(dtype), "NaN"
        if problem == "zero":
            d[r, c] = 0.0
            return d.astype(dtype), "positive"
        if problem == "negative":
            d[r, c] = -draw(st.floats(1e-6, 1e6))
            return d.astype(dtype), "positive"
        if problem == "-inf":
            d[r, c] = -np.inf
            return d.astype(dtype), "positive"
        if problem == "1d":
            return d.ravel().astype(dtype), "2-D"
        if problem == "3d":
            return d[..., None].repeat(3, axis=-1).astype(dtype), "2-D"
        return np.full((1, w), 1.0, dtype), "at least 2 x 2"

    return build()
