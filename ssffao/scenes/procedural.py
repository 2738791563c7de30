"""Seeded procedural test scenes.

Five generators, each ``NAME(seed=0, *, detail=1.0) -> SceneSpec``. World space is
Y-up; every scene is deterministic for a given ``seed`` (all randomness comes from
``np.random.default_rng(seed)``), and ``detail`` scales tessellation and feature counts
so that the triangle count grows roughly in proportion to it (the defaults stay below
~150k triangles and build in well under a second). Cameras are placed for a 16:9
inner image (e.g. 1280x720) with the scene's vertical field of view.

``courtyard`` (metres)
    An open courtyard in the spirit of the Sponza atrium, 14 m x 28 m of open floor.
    Both long sides carry a two-storey arcade: cylindrical columns with capitals and
    plinths carrying real, thick walls with semicircular arches, a covered gallery
    behind each arcade, and tall buildings behind the galleries. The two short ends
    are closed by buildings; the far one has an arched portal and steps. A fountain,
    crates, planters and benches stand on the ground. The camera stands at eye height
    (1.7 m) near one end, looking along the courtyard: columns, arches, corners and
    the open sky are all in view.

``fractal_terrain`` (metres)
    A 4 km x 4 km height field (up to ~600 m of relief) on a regular grid: spectral
    fBm (a band-limited random Fourier series with a power-law spectrum) plus a ridged
    component, which gives sharp ridge crests and broad valleys. The surface is a fixed
    trigonometric polynomial of the seed, so ``detail`` changes only how densely it
    is sampled (frequencies the grid cannot represent are dropped). The camera hovers
    800 m above the highest peak over the near part, looking down ~40 degrees; the far
    edge and a band of sky show at the top of the frame.

``scattered_boxes`` (metres)
    Hundreds of boxes on a ground plane with sizes drawn log-uniformly from 4 cm
    pebbles to 16 m blocks (2.6 orders of magnitude). Some are axis-aligned, most are
    turned about the vertical, some small ones are tumbled in 3-D (and sunk a little
    into the ground so they rest on it), some are stacked on others and some are
    placed touching a neighbour side by side. Big boxes are kept away from the camera
    (a box's size is limited by its distance to the eye), so the near field shows
    pebbles and the far field buildings. Oblique camera at 7 m height.

``canyon`` (metres)
    A meandering slot canyon 400 m long, 50 m deep and 12-18 m wide, built as one
    continuous swept surface: a cross-section (rim plateau, steep wall, floor, wall,
    rim plateau) swept along the canyon axis and displaced along its normal by fBm
    noise and by sedimentary ledges, closed by walls at both ends. A few boulders lie
    on the floor. The camera stands inside the canyon looking along it and up, so the
    walls converge and a narrow strip of sky shows at the top of the frame; the
    meander hides the canyon's far end.

``colonnade`` (metres)
    A nave between two rows of cylindrical columns, each row carrying a beam and a
    clerestory wall, with covered aisles behind the columns closed by tall aisle
    walls, and an end wall; open sky above the nave. The camera stands at eye height
    in the nave looking along it, so that each row of columns is seen in front of its
    aisle wall: most proxy bins beside a column hold both the column and the wall
    several metres behind it. It isolates the over-occlusion measured on the Sibenik
    cathedral's nave (docs/accuracy.md).

Use :data:`PROCEDURAL` or :func:`procedural_scene` to pick a scene by name.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from .. import validation as V
from ..constants import DEGENERATE_AREA, WALL_SLACK
from .spec import SceneSpec

__all__ = [
    "courtyard",
    "fractal_terrain",
    "scattered_boxes",
    "canyon",
    "colonnade",
    "PROCEDURAL",
    "procedural_scene",
]

#: Human eye height (m).
_EYE_HEIGHT = 1.7


# ---------------------------------------------------------------------------------
# Small mesh helpers
# ---------------------------------------------------------------------------------


def _check_detail(detail: float) -> float:
    """Validate ``detail`` (a positive finite scale factor)."""
    return V.positive(detail, "detail")


def _scaled(n: float, detail: float, minimum: int) -> int:
    """``n * detail`` rounded, but at least ``minimum``."""
    return max(int(minimum), int(round(n * detail)))


def _mesh(vertices, faces) -> trimesh.Trimesh:
    """A ``Trimesh`` from raw arrays without any processing (keeps vertex order)."""
    return trimesh.Trimesh(
        vertices=np.asarray(vertices, np.float64), faces=np.asarray(faces, np.int64), process=False
    )


def _concat(parts) -> trimesh.Trimesh:
    """Concatenate meshes into one ``Trimesh`` (no merging, no processing)."""
    out = trimesh.util.concatenate(list(parts))
    return _mesh(out.vertices, out.faces)


def _rot_y(angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` radians about +Y."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _transform(rotation=None, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 homogeneous transform from a 3x3 rotation and a translation."""
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = rotation
    m[:3, 3] = translation
    return m


def _box(extents, center, rotation=None) -> trimesh.Trimesh:
    """A box with full side lengths ``extents`` centred at ``center``."""
    return trimesh.creation.box(extents=extents, transform=_transform(rotation, center))


def _box_corners(a, b) -> trimesh.Trimesh:
    """An axis-aligned box spanning two opposite corners ``a`` and ``b`` (any order)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return _box(np.abs(b - a), (a + b) / 2)


def _vcylinder(x: float, z: float, y0: float, y1: float, radius: float, sections: int):
    """A vertical (Y-axis) capped cylinder from height ``y0`` to ``y1``."""
    return trimesh.creation.cylinder(
        radius=radius, segment=[[x, y0, z], [x, y1, z]], sections=sections
    )


def _random_rotation(rng) -> np.ndarray:
    """A uniformly random 3x3 rotation (from a normalised Gaussian quaternion)."""
    q = rng.standard_normal(4)
    return trimesh.transformations.quaternion_matrix(q / np.linalg.norm(q))[:3, :3]


#: Unit cube (side 1, centred at the origin) used by :func:`_many_boxes`.
_UNIT_BOX = trimesh.creation.box()


def _many_boxes(centers, extents, rotations) -> trimesh.Trimesh:
    """Many boxes at once: ``centers`` (n,3), ``extents`` (n,3), ``rotations`` (n,3,3)."""
    centers, extents = np.asarray(centers, float), np.asarray(extents, float)
    n = len(centers)
    local = _UNIT_BOX.vertices[None, :, :] * extents[:, None, :]  # (n, 8, 3)
    verts = np.einsum("nij,nkj->nki", rotations, local) + centers[:, None, :]
    faces = _UNIT_BOX.faces[None, :, :] + 8 * np.arange(n)[:, None, None]
    return _mesh(verts.reshape(-1, 3), faces.reshape(-1, 3))


def _grid_faces(n_rows: int, n_cols: int) -> np.ndarray:
    """Two triangles per cell of a row-major ``n_rows x n_cols`` vertex grid."""
    r, c = np.meshgrid(np.arange(n_rows - 1), np.arange(n_cols - 1), indexing="ij")
    i00 = (r * n_cols + c).ravel()
    i01, i10, i11 = i00 + 1, i00 + n_cols, i00 + n_cols + 1
    return np.concatenate(
        [np.stack([i00, i01, i11], axis=1), np.stack([i00, i11, i10], axis=1)], axis=0
    )


def _nyquist(x: np.ndarray, period: float) -> float:
    """Cycles per ``period`` that samples ``x`` resolve: ``period / (2 h)``, h = min spacing."""
    step = float(np.min(np.diff(np.sort(x)))) if x.size > 1 else period
    return period / (2.0 * step)


def _fbm(rng, u, v, period_u, period_v, kmax, beta, kmin=1.0) -> np.ndarray:
    """Band-limited spectral fBm sampled on the grid ``u x v``.

    The field is the real part of a random Fourier series
    ``sum_k C_k exp(2 pi i (ku u / period_u + kv v / period_v))`` with integer
    frequencies ``|ku|, |kv| <= kmax``, complex Gaussian ``C_k`` and amplitude
    ``max(|k|, kmin)^-beta`` (``beta`` ~ 1.5-2.5 gives natural-looking terrain; ``kmin``
    flattens the spectrum below that frequency so that the few longest waves do not
    dominate) and no constant term. It is normalised to unit variance from the
    coefficients, so the same seed gives the same function whatever the sampling;
    frequencies above the Nyquist limit of the sampling are dropped.

    Parameters
    ----------
    rng : numpy.random.Generator
    u, v : array_like, 1-D
        Sample coordinates along the two axes.
    period_u, period_v : float
        Periods of the series along ``u`` and ``v``.
    kmax : int
        Highest integer frequency drawn (the coefficients drawn do not depend on
        the sampling, so determinism holds across ``detail``).
    beta : float
        Spectral amplitude exponent.
    kmin : float
        Frequency below which the amplitude stays at ``kmin^-beta``.

    Returns
    -------
    numpy.ndarray, shape (len(v), len(u))
    """
    u, v = np.asarray(u, float), np.asarray(v, float)
    k = np.arange(-kmax, kmax + 1)
    coeff = rng.standard_normal((k.size, k.size)) + 1j * rng.standard_normal((k.size, k.size))
    kv, ku = np.meshgrid(k, k, indexing="ij")
    kk = np.hypot(ku, kv)
    amp = np.where(kk > 0, np.maximum(kk, kmin) ** -beta, 0.0)
    # Drop frequencies the sampling cannot resolve; the drawn coefficients stay the same.
    keep = (np.abs(ku) < _nyquist(u, period_u)) & (np.abs(kv) < _nyquist(v, period_v))
    norm = math.sqrt(0.5 * float(np.sum(amp**2)))  # std of Re(sum C a e^{i.}) over space
    c = np.where(keep, coeff * amp, 0.0) / norm
    eu = np.exp(2j * np.pi * np.outer(u / period_u, k))  # (nu, nk)
    ev = np.exp(2j * np.pi * np.outer(v / period_v, k))  # (nv, nk)
    return np.real(ev @ c @ eu.T)


# ---------------------------------------------------------------------------------
# Courtyard
# ---------------------------------------------------------------------------------


def _arch_wall(u0, u1, y_spring, y_top, thickness, half_column, segments) -> trimesh.Trimesh:
    """One bay of an arcade wall: a closed prism above a semicircular opening.

    Built in a local frame where the arcade runs along +x, y is up and the wall's
    thickness is along z (centred on z = 0). The bay spans column centre ``u0`` to
    column centre ``u1``; the opening runs between the column faces
    (``u0 + half_column`` .. ``u1 - half_column``) and is topped by a semicircle
    springing at ``y_spring``. The wall is solid from the opening's outline up to
    ``y_top``.
    """
    r = 0.5 * (u1 - u0) - half_column
    mid = 0.5 * (u0 + u1)
    theta = np.linspace(math.pi, 0.0, segments + 1)
    us = np.concatenate([[u0], mid + r * np.cos(theta), [u1]])
    bottom = np.concatenate([[y_spring], y_spring + r * np.sin(theta), [y_spring]])
    n = us.size
    z0, z1 = -0.5 * thickness, 0.5 * thickness
    # Vertex blocks: front-bottom, front-top, back-bottom, back-top (n each).
    verts = np.concatenate(
        [
            np.stack([us, bottom, np.full(n, z0)], 1),
            np.stack([us, np.full(n, y_top), np.full(n, z0)], 1),
            np.stack([us, bottom, np.full(n, z1)], 1),
            np.stack([us, np.full(n, y_top), np.full(n, z1)], 1),
        ]
    )
    fb, ft, bb, bt = 0, n, 2 * n, 3 * n
    i = np.arange(n - 1)
    quads = [
        np.stack([fb + i, fb + i + 1, ft + i + 1, ft + i], 1),  # front face
        np.stack([bb + i, bt + i, bt + i + 1, bb + i + 1], 1),  # back face
        np.stack([fb + i, bb + i, bb + i + 1, fb + i + 1], 1),  # intrados (arch soffit)
        np.stack([ft + i, ft + i + 1, bt + i + 1, bt + i], 1),  # top
        np.array([[fb, ft, bt, bb], [fb + n - 1, bb + n - 1, bt + n - 1, ft + n - 1]]),  # ends
    ]
    q = np.concatenate(quads)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    # The flat spring segments over the columns have zero length when half_column is 0;
    # drop the resulting zero-area triangles.
    m = _mesh(verts, faces)
    return _mesh(verts, faces[m.area_faces > DEGENERATE_AREA])


def _arcade(n_bays, pitch, storeys, thickness, column_radius, sections, segments):
    """A multi-storey arcade in the local frame of :func:`_arch_wall`.

    ``storeys`` is a sequence of ``(y_base, y_spring, y_top)``. Each storey gets
    ``n_bays + 1`` columns (plinth, shaft, capital) and ``n_bays`` arched wall bays.
    """
    parts = []
    plinth = 2.6 * column_radius  # square plinth/capital side, wider than the shaft
    for y_base, y_spring, y_top in storeys:
        for i in range(n_bays + 1):
            x = i * pitch
            parts.append(_box((plinth, 0.3, plinth), (x, y_base + 0.15, 0.0)))  # plinth 0.3 m
            parts.append(_vcylinder(x, 0.0, y_base + 0.3, y_spring - 0.25, column_radius, sections))
            parts.append(_box((plinth, 0.25, plinth), (x, y_spring - 0.125, 0.0)))  # capital
        for i in range(n_bays):
            parts.append(
                _arch_wall(
                    i * pitch, (i + 1) * pitch, y_spring, y_top, thickness, column_radius, segments
                )
            )
        # Cornice: a thin band overhanging the wall top on both sides.
        parts.append(
            _box((n_bays * pitch, 0.2, thickness + 0.3), (0.5 * n_bays * pitch, y_top + 0.1, 0.0))
        )
    return _concat(parts)


def courtyard(seed: int = 0, *, detail: float = 1.0) -> SceneSpec:
    """A Sponza-like courtyard with two-storey arcades (units: metres).

    Parameters
    ----------
    seed : int
        Seeds the placement of the objects on the ground (crates, planters, benches)
        and small variations of the buildings' heights.
    detail : float
        Scales the number of sides of the columns and segments of the arches.

    Returns
    -------
    SceneSpec
    """
    detail = _check_detail(detail)
    rng = np.random.default_rng(seed)
    sections = _scaled(24, detail, 6)  # sides per column / fountain cylinder
    segments = _scaled(16, detail, 3)  # segments per semicircular arch

    half_w = 7.0  # open floor spans x in [-7, 7]
    n_bays, pitch = 7, 4.0  # 7 bays of 4 m along z: the courtyard is 28 m long
    half_l = 0.5 * n_bays * pitch
    gallery = 3.0  # depth of the covered gallery behind each arcade
    wall_x = half_w + gallery  # inner face of the side buildings
    col_r = 0.3  # column radius
    thick = 2 * col_r  # arcade wall thickness equals the column diameter
    # (y_base, y_spring, y_top) of the two storeys: ground floor arches rise to
    # 3.2 + 1.7 = 4.9 m, the upper floor sits on the ground floor's cornice.
    storeys = [(0.0, 3.2, 5.8), (6.0, 8.4, 10.2)]
    slab = 0.3  # gallery ceiling slab thickness

    parts = [_box_corners((-40, -1.0, -40), (40, 0.0, 40))]  # ground slab, top at y = 0

    arcade = _arcade(n_bays, pitch, storeys, thick, col_r, sections, segments)
    for side in (-1.0, 1.0):
        # Local +x (arcade direction) maps to world +z; local z (thickness) to world -x.
        rot = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
        a = arcade.copy()
        a.apply_transform(_transform(rot, (side * half_w, 0.0, -half_l)))
        parts.append(a)
        # Gallery ceilings (one per storey), from the arcade back to the building wall.
        for _, _, y_top in storeys:
            parts.append(
                _box_corners(
                    (side * (half_w - col_r), y_top - slab, -half_l),
                    (side * (wall_x + 0.1), y_top, half_l),  # 0.1 m into the wall
                )
            )
        # Side building behind the gallery (4 m deep, 12-14 m tall).
        height = 12.0 + 2.0 * rng.random()
        parts.append(
            _box_corners(
                (side * wall_x, 0.0, -half_l - 4.0), (side * (wall_x + 4.0), height, half_l + 4.0)
            )
        )
        # 0.9 m parapet standing on the upper cornice (cornice top is y_top + 0.2).
        parapet_y = storeys[-1][2] + 0.2 + 0.45
        parts.append(_box((thick, 0.9, 2 * half_l), (side * half_w, parapet_y, 0.0)))

    # End buildings closing the short sides (they overlap the side buildings).
    for side in (-1.0, 1.0):
        height = 13.0 + 3.0 * rng.random()
        parts.append(
            _box_corners(
                (-wall_x - 4.0, 0.0, side * half_l), (wall_x + 4.0, height, side * (half_l + 4.0))
            )
        )

    # Far end: an arched portal against the end wall (a 4 m opening springing at 3 m,
    # in a 1 m deep, 7 m tall frame with 1 m piers), with three steps in front of it.
    span, pier, spring, top, p_depth = 4.0, 1.0, 3.0, 7.0, 1.0
    half_out = span / 2 + pier
    portal = _concat(
        [
            _arch_wall(-half_out, half_out, spring, top, p_depth, pier, 2 * segments),
            _box((pier, spring, p_depth), (-(span + pier) / 2, spring / 2, 0.0)),  # left pier
            _box((pier, spring, p_depth), ((span + pier) / 2, spring / 2, 0.0)),  # right pier
        ]
    )
    # Sink the portal 5 cm into the end wall so that no crack shows between them.
    portal.apply_transform(_transform(None, (0.0, 0.0, half_l - 0.5 * p_depth + 0.05)))
    parts.append(portal)
    step_h, step_d = 0.15, 0.35  # riser height and tread depth (m)
    for k in range(3):
        d = step_d * (3 - k)
        h = step_h * (k + 1)
        parts.append(_box((span + 2.0, h, d), (0.0, 0.5 * h, half_l - p_depth - d / 2)))

    # Fountain in the middle of the near half: basin drum, pedestal and bowl.
    fz = 2.0
    parts.append(_vcylinder(0.0, fz, 0.0, 0.6, 2.0, sections * 2))  # basin, 2 m radius
    parts.append(_vcylinder(0.0, fz, 0.6, 1.6, 0.3, sections))  # pedestal
    parts.append(_vcylinder(0.0, fz, 1.6, 1.8, 0.9, sections))  # bowl

    # Objects along the arcades: crates, planters and benches, seeded. They stay at
    # z >= -8, clear of the camera (z = -11.5).
    for _ in range(_scaled(10, detail, 3)):
        side = rng.choice([-1.0, 1.0])
        z = rng.uniform(-8.0, half_l - 3.0)
        x = side * rng.uniform(half_w - 2.5, half_w - 1.0)
        kind = rng.integers(3)
        if kind == 0:  # crate (0.5-1.1 m), turned about the vertical
            s = rng.uniform(0.5, 1.1)
            parts.append(_box((s, s, s), (x, s / 2, z), _rot_y(rng.uniform(0, math.pi / 2))))
        elif kind == 1:  # planter with a "bush" drum on it
            r = rng.uniform(0.35, 0.6)
            parts.append(_vcylinder(x, z, 0.0, 0.7, r, sections))
            parts.append(_vcylinder(x, z, 0.7, 1.5, r * 1.3, sections))
        else:  # bench: seat slab on two legs, parallel to the arcade
            seat = 1.8
            parts.append(_box((0.45, 0.08, seat), (x, 0.46, z)))
            for dz in (-0.7, 0.7):
                parts.append(_box((0.4, 0.42, 0.08), (x, 0.21, z + dz)))

    mesh = _concat(parts)
    # Camera 2.5 m in front of the near end wall, a little off-centre, at eye height,
    # looking along the courtyard at a point 5 m up, 2 m before the far end wall.
    eye = (1.2, _EYE_HEIGHT, -half_l + 2.5)
    target = (-0.6, 5.0, half_l - 2.0)
    return SceneSpec(
        name="courtyard",
        mesh=mesh,
        eye=eye,
        target=target,
        vfov_deg=60.0,
        radius=3.0,  # ~1/5 of the courtyard width, ~1/10 of its length
        description=(
            "Sponza-like courtyard (metres): 14 m x 28 m open floor between two-storey "
            "arcades with galleries, end buildings with an arched portal, fountain and "
            "ground objects; camera at eye height looking along the courtyard."
        ),
        meta={"units": "m", "seed": int(seed), "detail": detail},
    )


# ---------------------------------------------------------------------------------
# Fractal terrain
# ---------------------------------------------------------------------------------


def fractal_terrain(seed: int = 0, *, detail: float = 1.0) -> SceneSpec:
    """A 4 km x 4 km fBm + ridged height-field terrain (units: metres).

    Parameters
    ----------
    seed : int
        Seeds the Fourier coefficients of both noise components.
    detail : float
        Scales the number of grid cells (the cells per side scale with
        ``sqrt(detail)``, so the triangle count scales with ``detail``).

    Returns
    -------
    SceneSpec
    """
    detail = _check_detail(detail)
    rng = np.random.default_rng(seed)
    size = 4000.0  # side of the square terrain (m)
    relief = 600.0  # height range (m)
    cells = _scaled(256, math.sqrt(detail), 8)  # 256 x 256 cells: 131k triangles
    x = np.linspace(-size / 2, size / 2, cells + 1)
    z = x.copy()
    # Take the series over 4/3 of the terrain so that it does not visibly repeat.
    period = 4.0 / 3.0 * size
    kmax = 64  # highest frequency: 64 cycles per period = 83 m wavelength
    # fBm detail with H ~ 1 (amplitude ~ f^-2, flat below 4 cycles per period), and a
    # ridged component whose zero crossings, made into sharp crests by 1 - |n|, form
    # long sinuous ridge lines with broad valleys between them; the ridged field is
    # band-limited to 3-20 cycles per period (wavelengths 270 m - 1.8 km).
    base = _fbm(rng, x, z, period, period, kmax, beta=2.0, kmin=4.0)  # (nz, nx)
    ridged = 1.0 - np.abs(_fbm(rng, x, z, period, period, 20, beta=2.0, kmin=3.0))
    h = 0.4 * base + 0.6 * ridged
    h = (h - h.min()) / (h.max() - h.min())
    h = relief * h**1.6  # exponent > 1 widens valley floors and sharpens peaks

    X, Z = np.meshgrid(x, z)
    verts = np.stack([X.ravel(), h.ravel(), Z.ravel()], axis=1)
    mesh = _mesh(verts, _grid_faces(cells + 1, cells + 1))

    # Camera above the near part, looking across the terrain ~40 degrees down so
    # that only a band of sky beyond the far edge shows at the top of the frame.
    ez = -0.25 * size
    tz = 0.1 * size
    t_idx = np.argmin(np.abs(z - tz)), np.argmin(np.abs(x - 0.0))
    t_h = float(h[t_idx])
    eye = (0.0, relief + 800.0, ez)  # 800 m above the highest peak
    target = (0.0, t_h, tz)
    return SceneSpec(
        name="terrain",
        mesh=mesh,
        eye=eye,
        target=target,
        vfov_deg=50.0,
        radius=250.0,  # ~1/10 of the ~2.5 km seen across the middle of the frame
        description=(
            "4 km x 4 km fBm + ridged fractal terrain (metres, ~600 m relief) seen "
            "obliquely from 800 m above its highest peak."
        ),
        meta={"units": "m", "seed": int(seed), "detail": detail},
    )


# ---------------------------------------------------------------------------------
# Scattered boxes
# ---------------------------------------------------------------------------------


def scattered_boxes(seed: int = 0, *, detail: float = 1.0) -> SceneSpec:
    """Boxes from 4 cm to 16 m scattered, stacked and abutted on a ground plane (metres).

    Parameters
    ----------
    seed : int
        Seeds sizes, positions, orientations and the stacking.
    detail : float
        Scales the number of boxes (1500 at ``detail=1``, 12 triangles each).

    Returns
    -------
    SceneSpec
    """
    detail = _check_detail(detail)
    rng = np.random.default_rng(seed)
    n_boxes = _scaled(1500, detail, 10)
    s_min, s_max = 0.04, 16.0  # box size range (m): 2.6 orders of magnitude
    # Oblique camera 7 m up at the near edge of the scatter area, looking ~10 degrees
    # down at a ground point 40 m ahead.
    eye = np.array([0.0, 7.0, -22.0])
    target = np.array([0.0, 0.0, 18.0])
    x_range, z_range = (-45.0, 45.0), (-16.0, 75.0)  # scatter area on the ground
    max_size_per_dist = 0.2  # a box's size may be at most 0.2 x its distance to the eye

    centers, extents, rots = [], [], []
    bases = []  # indices of upright boxes that others may be stacked on / abut
    tries = 0
    while len(centers) < n_boxes and tries < 50 * n_boxes:
        tries += 1
        s = s_min * (s_max / s_min) ** rng.random()  # log-uniform size
        aspect = np.exp(rng.uniform(np.log(0.5), np.log(2.0), 3))  # per-axis 0.5x-2x
        ext = s * aspect
        yaw = 0.0 if rng.random() < 0.3 else rng.uniform(0.0, math.pi)  # 30% axis-aligned
        rot = _rot_y(yaw)
        mode = rng.random()
        if bases and mode < 0.2:
            # Stack on top of an existing upright box, no larger than its footprint.
            b = bases[rng.integers(len(bases))]
            bc, be, br = centers[b], extents[b], rots[b]
            ext = np.minimum(ext, 0.9 * be)
            ext[1] = min(s * aspect[1], 1.5 * be[1])
            off = rng.uniform(-0.25, 0.25, 2) * be[[0, 2]]  # stay near the base's middle
            c = bc + br @ np.array([off[0], 0.5 * be[1] + 0.5 * ext[1], off[1]])
            rot = br @ _rot_y(rng.normal(0.0, 0.3))
        elif bases and mode < 0.35:
            # Abut an existing upright box on the ground, face to face.
            b = bases[rng.integers(len(bases))]
            bc, be, br = centers[b], extents[b], rots[b]
            sign = rng.choice([-1.0, 1.0])
            slide = rng.uniform(-0.3, 0.3) * be[2]  # offset along the shared face
            c = bc + br @ np.array([sign * 0.5 * (be[0] + ext[0]), 0.0, slide])
            c[1] = 0.5 * ext[1]
            rot = br
        else:
            c = np.array([rng.uniform(*x_range), 0.5 * ext[1], rng.uniform(*z_range)])
        tumbled = False
        if mode >= 0.35 and s < 1.0 and rng.random() < 0.3:
            # Tumbled pebble: random 3-D rotation, sunk so 5% of its size is underground.
            rot = _random_rotation(rng)
            corners = (_UNIT_BOX.vertices * ext) @ rot.T
            c[1] = -corners[:, 1].min() - 0.05 * s
            tumbled = True
        # Keep big boxes away from the camera (and every box off the eye).
        radius = 0.5 * np.linalg.norm(ext)
        dist = math.hypot(c[0] - eye[0], c[2] - eye[2])
        too_tall = c[1] + radius > 60.0  # keep stacks below 60 m
        if radius > max_size_per_dist * dist or too_tall:
            continue
        centers.append(c)
        extents.append(ext)
        rots.append(rot)
        if not tumbled:
            bases.append(len(centers) - 1)

    boxes = _many_boxes(np.array(centers), np.array(extents), np.array(rots))
    ground = _box_corners((-100.0, -1.0, -100.0), (100.0, 0.0, 100.0))  # top at y = 0
    mesh = _concat([ground, boxes])
    return SceneSpec(
        name="boxes",
        mesh=mesh,
        eye=tuple(eye),
        target=tuple(target),
        vfov_deg=55.0,
        radius=6.0,  # ~1/10 of the ~60 m of ground seen across the frame
        description=(
            f"{len(centers)} boxes, 4 cm to 16 m (log-uniform), axis-aligned, turned, "
            "tumbled, stacked and abutting, on a ground plane (metres); oblique camera."
        ),
        meta={"units": "m", "seed": int(seed), "detail": detail, "n_boxes": len(centers)},
    )


# ---------------------------------------------------------------------------------
# Canyon
# ---------------------------------------------------------------------------------


def _canyon_profile(depth, floor_half, top_half, rim, n_rim, n_wall, n_floor):
    """Cross-section polyline (x, y) from the left rim to the right rim.

    Returns the points, their unit normals (pointing into the open air) and a weight
    in [0, 1] that is 1 on the walls and 0 on the floor and rim plateaus.
    """
    def seg(x0, x1, y0, y1, n, last=False):
        t = np.linspace(0.0, 1.0, n + 1 if last else n, endpoint=last)
        return np.stack([x0 + (x1 - x0) * t, y0 + (y1 - y0) * t], 1)

    left_rim = seg(-top_half - rim, -top_half, depth, depth, n_rim)
    left_wall = seg(-top_half, -floor_half, depth, 0.0, n_wall)
    floor = seg(-floor_half, floor_half, 0.0, 0.0, n_floor)
    right_wall = seg(floor_half, top_half, 0.0, depth, n_wall)
    right_rim = seg(top_half, top_half + rim, depth, depth, n_rim, last=True)
    pts = np.concatenate([left_rim, left_wall, floor, right_wall, right_rim])
    tangent = np.gradient(pts, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], 1)  # left of the direction of travel
    # Walls: strictly between rim and floor heights; the weight ramps up over the top
    # and bottom 8% of the wall so the displacement fades in at the rim and floor.
    frac = pts[:, 1] / depth
    wall = np.clip(np.minimum(frac, 1.0 - frac) / 0.08, 0.0, 1.0)
    on_wall = np.abs(pts[:, 0]) < top_half + WALL_SLACK
    on_wall &= np.abs(pts[:, 0]) > floor_half - WALL_SLACK
    return pts, normal, np.where(on_wall, wall, 0.0)


def canyon(seed: int = 0, *, detail: float = 1.0) -> SceneSpec:
    """A narrow, deep, meandering canyon with rough stratified walls (units: metres).

    Parameters
    ----------
    seed : int
        Seeds the wall noise, the meander's direction and wavelength, the ledges and
        the boulders.
    detail : float
        Scales the grid resolution of the swept surface (both directions with
        ``sqrt(detail)``) and the number of boulders.

    Returns
    -------
    SceneSpec
    """
    detail = _check_detail(detail)
    rng = np.random.default_rng(seed)
    length = 400.0  # along +z, from -200 to 200
    depth = 50.0  # floor at y = 0, rim at y = 50
    floor_half, top_half = 6.0, 9.0  # floor 12 m wide, rim 18 m apart
    rim = 40.0  # width of each rim plateau
    # Meander: the canyon axis is x = amp sin(2 pi (z - ez) / wavelength), with the
    # camera at z = ez, 60 m from the near end, on an inflection of the meander, where
    # the canyon is straightest, so the view along it reaches ~60 m before it bends
    # out of sight. The seed picks the bend's direction and a wavelength of 200-240 m.
    ez = -length / 2 + 60.0
    meander_amp = 6.0 * rng.choice([-1.0, 1.0])
    meander_len = rng.uniform(200.0, 240.0)
    q = math.sqrt(detail)
    n_z = _scaled(420, q, 16)  # samples along the canyon
    n_wall = _scaled(60, q, 4)  # profile samples per wall (~0.85 m apart)
    n_floor = _scaled(12, q, 2)  # ... across the floor (1 m apart)
    n_rim = _scaled(10, q, 2)  # ... across each rim plateau (4 m apart)

    pts, normal, wall_w = _canyon_profile(depth, floor_half, top_half, rim, n_rim, n_wall, n_floor)
    # Arc length along the profile is the noise's first coordinate.
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    z = np.linspace(-length / 2, length / 2, n_z)
    # fBm over (s, z) with periods 1.5x the profile length (~290 m) and 1.35x the
    # canyon length (540 m): wavelengths down to ~3 m across and ~5 m along.
    noise = _fbm(rng, s, z, 1.5 * s[-1], 1.35 * length, kmax=100, beta=1.6)  # (n_z, n_s)
    # Soft-limit the unit-variance noise to +-2.2 (2.2 tanh(n / 2.2)) so that the walls
    # can never close the canyon.
    noise = 2.2 * np.tanh(noise / 2.2)
    amp_wall, amp_flat = 1.8, 0.3  # displacement amplitude on walls / floor and rim (m)
    amp = amp_flat + (amp_wall - amp_flat) * wall_w
    # Sedimentary ledges: strata 2-7 m thick, each pushing the wall out by 0.3-1.2 m
    # at its bottom and tapering back towards its top (a sawtooth in height).
    n_layers = int(depth / 2.0) + 2  # enough 2 m+ layers to cover the wall
    tops = np.cumsum(rng.uniform(2.0, 7.0, n_layers)) - rng.uniform(0.0, 2.0)
    bottoms = np.concatenate([[tops[0] - 7.0], tops[:-1]])
    jut = rng.uniform(0.3, 1.2, n_layers)
    k = np.searchsorted(tops, pts[:, 1])  # layer of each profile point
    frac = (pts[:, 1] - bottoms[k]) / (tops[k] - bottoms[k])
    ledge = jut[k] * (1.0 - frac) * wall_w
    disp = amp[None, :] * noise + ledge[None, :]  # (n_z, n_s)

    axis_x = meander_amp * np.sin(2 * math.pi * (z - ez) / meander_len)
    X = axis_x[:, None] + pts[None, :, 0] + disp * normal[None, :, 0]
    Y = pts[None, :, 1] + disp * normal[None, :, 1]
    Z = np.broadcast_to(z[:, None], X.shape)
    verts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    surface = _mesh(verts, _grid_faces(n_z, pts.shape[0]))

    def axis(zz):
        return meander_amp * math.sin(2 * math.pi * (zz - ez) / meander_len)

    # Camera: 5 m above the floor on the canyon axis, looking 50 m along it and
    # 20 degrees up, so that the strip of sky sits in the top part of the frame.
    look, eye_h = 50.0, 5.0
    tz = ez + look
    eye = (axis(ez), eye_h, ez)
    target = (axis(tz), eye_h + look * math.tan(math.radians(20.0)), tz)

    # Boulders on the floor (tumbled boxes), kept at least 8 m from the eye along
    # the canyon.
    boulders_c, boulders_e, boulders_r = [], [], []
    for _ in range(_scaled(25, detail, 2)):
        bz = rng.uniform(-length / 2 + 5.0, length / 2 - 5.0)
        if abs(bz - ez) < 8.0:
            continue
        e = rng.uniform(0.4, 2.5, 3)  # boulder extents (m)
        bx = axis(bz) + rng.uniform(-1.0, 1.0) * (floor_half - 1.5)
        # Centre 1/6 of the smallest side above the floor: partly buried, resting.
        boulders_c.append((bx, e.min() / 6.0, bz))
        boulders_e.append(e)
        boulders_r.append(_random_rotation(rng))
    # End walls closing both ends of the canyon, so that no line of sight along a
    # straight stretch escapes through them: 4 m thick slabs reaching 1 m into the
    # swept surface, from below the floor's noise to above the rim's.
    half_x = top_half + rim + abs(meander_amp) + 5.0  # beyond the rim plateaus' edges
    parts = [surface]
    for side in (-1.0, 1.0):
        parts.append(
            _box_corners(
                (-half_x, -5.0, side * (length / 2 - 1.0)),
                (half_x, depth + 5.0, side * (length / 2 + 3.0)),
            )
        )
    if boulders_c:
        parts.append(_many_boxes(np.array(boulders_c), np.array(boulders_e), np.array(boulders_r)))
    mesh = _concat(parts)
    return SceneSpec(
        name="canyon",
        mesh=mesh,
        eye=eye,
        target=target,
        vfov_deg=65.0,
        radius=8.0,  # about the canyon's half width at the floor plus the wall roughness
        description=(
            "Meandering slot canyon (metres): 400 m long, 50 m deep, 12-18 m wide, "
            "noise-displaced stratified walls, boulders; camera inside looking along it "
            "with a strip of sky at the top."
        ),
        meta={"units": "m", "seed": int(seed), "detail": detail},
    )


# ---------------------------------------------------------------------------------
# Colonnade
# ---------------------------------------------------------------------------------


def colonnade(seed: int = 0, *, detail: float = 1.0) -> SceneSpec:
    """A nave between two colonnades with covered aisles behind them (units: metres).

    Parameters
    ----------
    seed : int
        Seeds the column radius, the bay pitch and the depth of the aisles.
    detail : float
        Scales the number of sides of the columns.

    Returns
    -------
    SceneSpec
    """
    detail = _check_detail(detail)
    rng = np.random.default_rng(seed)
    sections = _scaled(32, detail, 6)
    col_r = 0.45 * rng.uniform(0.9, 1.1)
    pitch = 4.5 * rng.uniform(0.95, 1.05)
    n_bays = 9
    half_nave = 5.0                      # column axes at x = +-5
    aisle = 4.0 * rng.uniform(0.9, 1.15)  # column axis to aisle wall
    wall_x = half_nave + aisle
    z0, z1 = -6.0, n_bays * pitch + 4.0   # the floor's and walls' extent along the nave
    y_beam0, y_beam1, y_clere, y_aisle = 7.0, 8.0, 14.0, 11.0

    parts = [_box_corners((-wall_x - 2.0, -1.0, z0 - 2.0), (wall_x + 2.0, 0.0, z1 + 2.0))]
    for side in (-1.0, 1.0):
        x = side * half_nave
        for k in range(n_bays + 1):
            z = k * pitch
            parts.append(_box((2.6 * col_r, 0.4, 2.6 * col_r), (x, 0.2, z)))          # plinth
            parts.append(_vcylinder(x, z, 0.4, y_beam0 - 0.5, col_r, sections))      # shaft
            parts.append(_box((2.4 * col_r, 0.5, 2.4 * col_r), (x, y_beam0 - 0.25, z)))  # capital
        # The beam on the columns and the clerestory wall standing on it.
        parts.append(_box_corners((x - 0.6, y_beam0, z0), (x + 0.6, y_beam1, z1)))
        parts.append(_box_corners((x - 0.4, y_beam1, z0), (x + 0.4, y_clere, z1)))
        # The aisle: a ceiling from the beam to the aisle wall, and the aisle wall.
        lo, hi = sorted((x, side * (wall_x + 0.1)))
        parts.append(_box_corners((lo, y_beam1 - 0.3, z0), (hi, y_beam1, z1)))
        lo, hi = sorted((side * wall_x, side * (wall_x + 1.0)))
        parts.append(_box_corners((lo, 0.0, z0), (hi, y_aisle, z1)))
    # The end walls across the nave and the aisles.
    parts.append(_box_corners((-wall_x - 1.0, 0.0, z1), (wall_x + 1.0, y_clere, z1 + 1.0)))
    parts.append(_box_corners((-wall_x - 1.0, 0.0, z0 - 1.0), (wall_x + 1.0, y_clere, z0)))
    # Three steps up to a raised floor before the far end wall.
    for k in range(3):
        d = 0.4 * (3 - k)
        parts.append(_box((2 * half_nave - 1.0, 0.15 * (k + 1), d),
                          (0.0, 0.075 * (k + 1), z1 - 3.0 - d / 2)))
    parts.append(_box_corners((-half_nave + 0.5, 0.0, z1 - 3.0), (half_nave - 0.5, 0.45, z1)))

    mesh = _concat(parts)
    eye = (1.0, _EYE_HEIGHT, -3.5)
    target = (-1.0, 4.0, 0.6 * z1)
    return SceneSpec(
        name="colonnade",
        mesh=mesh,
        eye=eye,
        target=target,
        vfov_deg=60.0,
        radius=3.0,  # as the Sibenik cathedral's: a third of the nave's width
        description=(
            f"nave between two rows of {n_bays + 1} columns (radius {col_r:.2f} m, pitch "
            f"{pitch:.2f} m) with covered aisles and aisle walls {aisle:.1f} m behind "
            "them (metres); camera at eye height looking along the nave."
        ),
        meta={"units": "m", "seed": int(seed), "detail": detail},
    )


# ---------------------------------------------------------------------------------
# Registry
# ---------------------------------------------------------------------------------

#: Name -> generator for every procedural scene.
PROCEDURAL = {
    "courtyard": courtyard,
    "terrain": fractal_terrain,
    "boxes": scattered_boxes,
    "canyon": canyon,
    "colonnade": colonnade,
}


def procedural_scene(name: str, seed: int = 0, **kw) -> SceneSpec:
    """Build the procedural scene called ``name``.

    Parameters
    ----------
    name : str
        One of the keys of :data:`PROCEDURAL`.
    seed : int
    **kw
        Passed on to the generator (``detail``).

    Returns
    -------
    SceneSpec

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid ones.
    """
    try:
        gen = PROCEDURAL[name]
    except (KeyError, TypeError):
        from .mesh import SHARED_SCENES
        valid = ", ".join(sorted(PROCEDURAL))
        hint = (f"; {name!r} is a shared real scene: use shared:{name}"
                if name in SHARED_SCENES else "")
        raise ValueError(f"unknown procedural scene {name!r}; valid names: {valid}{hint}") \
            from None
    return gen(seed, **kw)
