"""Sheet-metal parts to plan on: the paper's benchmark shapes and a random part generator.

Every generator is deterministic and returns an open :class:`trimesh.Trimesh` mid-surface
(lengths in metres, or in whatever unit the caller reads them in) with roughly uniform,
well-shaped triangles, so that picking faces uniformly is close to picking area uniformly:

- :func:`sheet`: a flat sheet with an irregular outline, 509 triangles (Fig. 7a-b);
- :func:`ellipse`: an elliptical sheet folded along its long axis, 4 m x 2 m (Fig. 7c, 5.4);
- :func:`bowl`: a spherical dish (Fig. 7d);
- :func:`tube`: a long open-ended tube (Fig. 7e);
- :func:`bracket`: a Z-profile bracket with mounting holes, a slot and a stiffening lip;
- :func:`random_part`: varied plausible parts for studies (Section 5.3);
- :func:`graspopt.planar.planar_polygon`: the planar object of Section 4.2 (a
  :class:`graspopt.planar.PlanarPart`, listed here so problem files can name it);
- :func:`flat_pattern`: the builder behind most of them: a flat outline with holes, meshed
  with Shewchuk's Triangle under a minimum-angle and a maximum-area constraint, then bent
  isometrically along straight bend lines.

:data:`GENERATORS` maps names to generators; the problem loader (:mod:`graspopt.problems`)
only calls generators from it.
"""

from __future__ import annotations

import numpy as np
import trimesh

from . import _checks
from ._checks import GraspoptError
from .meshfile import MAX_FACES
from .part import Part
from .planar import as_ring, inside, oriented, planar_polygon, segment_distance, signed_area

__all__ = [
    "GENERATORS",
    "bowl",
    "bracket",
    "ellipse",
    "flat_pattern",
    "random_part",
    "sheet",
    "tube",
]

#: Smallest angle Triangle is asked to guarantee in the flat mesh, degrees (it is proven to
#: terminate up to about 33.8 degrees).
MIN_ANGLE = 30.0

#: Smallest and largest length a generator takes, in its own units (m, or mm in a TOML with
#: ``units = "mm"``): beyond them areas and spacings leave the float range (``width = 1e300``
#: used to fail with "cannot convert float NaN to integer").
MIN_LENGTH, MAX_LENGTH = 1.0e-6, 1.0e6

#: Generators make at most :data:`graspopt.meshfile.MAX_FACES` (200,000) triangles, the cap of
#: a mesh file (``n_faces = 100000000`` used to run 85 s and take 5.8 GB before failing).
GENERATOR_MAX_FACES = MAX_FACES


def _length(name, value):
    """A generator's length: positive, finite, within [MIN_LENGTH, MAX_LENGTH]."""
    length = _checks.positive(name, value)
    if not MIN_LENGTH <= length <= MAX_LENGTH:
        raise GraspoptError(
            f"{name}: {value!r} is outside the generators' range [{MIN_LENGTH:g}, {MAX_LENGTH:g}] "
            "(graspopt.shapes.MIN_LENGTH, MAX_LENGTH); use other units"
        )
    return length


_EQUILATERAL_AREA = np.sqrt(3.0) / 4.0  # area of an equilateral triangle of unit side


def _circle(center, radius, segments):
    t = 2.0 * np.pi * np.arange(segments) / segments
    return np.asarray(center, float) + radius * np.c_[np.cos(t), np.sin(t)]


def _slot(center, length, width, segments):
    """Obround (stadium) hole, long axis along y, ``segments`` points in all."""
    r = width / 2.0
    half = max(segments // 2, 3)
    t = np.linspace(0.0, np.pi, half)
    top = np.c_[r * np.cos(t), (length / 2.0 - r) + r * np.sin(t)]
    return np.asarray(center, float) + np.vstack([top, -top])


def _resample_ring(ring, spacing):
    """Split every edge into equal pieces no longer than ``spacing``; also return which of
    the points are true corners (turning by more than 15 degrees)."""
    incoming = ring - np.roll(ring, 1, axis=0)
    outgoing = np.roll(ring, -1, axis=0) - ring
    cos_turn = (incoming * outgoing).sum(1) / (np.linalg.norm(incoming, axis=1) * np.linalg.norm(outgoing, axis=1))
    sharp = cos_turn < np.cos(np.radians(15.0))
    out, corner = [], []
    for p, q, is_sharp in zip(ring, np.roll(ring, -1, axis=0), sharp):
        pieces = max(1, int(np.ceil(np.linalg.norm(q - p) / spacing - 1e-9)))
        out.append(p + np.linspace(0.0, 1.0, pieces, endpoint=False)[:, None] * (q - p))
        corner += [bool(is_sharp)] + [False] * (pieces - 1)
    return np.vstack(out), np.array(corner)


def _insert_crossings(ring, corner, lines, spacing):
    """Put a ring vertex where the ring crosses each vertical line x = c.

    A crossing close to a resampled (non-corner) vertex moves that vertex onto the line
    along the ring instead of adding a point, so no tiny boundary edge (and no tiny
    triangle) appears.
    """
    ring = ring.copy()
    inserted = {}
    for c in lines:
        nxt = np.roll(ring, -1, axis=0)
        hit = np.flatnonzero(((ring[:, 0] < c) != (nxt[:, 0] < c)) & (ring[:, 0] != nxt[:, 0]))
        for i in hit:
            p, q = ring[i], nxt[i]
            t = (c - p[0]) / (q[0] - p[0])
            point = p + t * (q - p)
            j = (i + 1) % len(ring)
            near_p = np.linalg.norm(point - p) < 0.3 * spacing
            near_q = np.linalg.norm(point - q) < 0.3 * spacing
            if near_p and not corner[i]:
                ring[i] = point
            elif near_q and not corner[j]:
                ring[j] = point
            elif 1e-9 < t < 1.0 - 1e-9:
                inserted.setdefault(i, []).append((t, point))
    out = []
    for i, p in enumerate(ring):
        out.append(p)
        out += [point for _, point in sorted(inserted.get(i, []), key=lambda item: item[0])]
    return np.asarray(out)


def _chords(rings, c):
    """Segments of the line x = c inside the region bounded by ``rings`` (even-odd), as (y0, y1)."""
    ys = []
    for ring in rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        hit = (a[:, 0] < c) != (b[:, 0] < c)
        t = (c - a[hit, 0]) / (b[hit, 0] - a[hit, 0])
        ys.extend(a[hit, 1] + t * (b[hit, 1] - a[hit, 1]))
    ys = np.sort(ys)
    return ys.reshape(-1, 2) if len(ys) % 2 == 0 else np.empty((0, 2))


def _interior_point(ring):
    import triangle

    n = len(ring)
    tri = triangle.triangulate({"vertices": ring, "segments": np.c_[np.arange(n), (np.arange(n) + 1) % n]}, "pQ")
    return tri["vertices"][tri["triangles"][0]].mean(axis=0)


def _triangulate(outline, holes, lines, spacing, max_area, min_angle, area_scale=None):
    """Quality mesh of the region; ``area_scale(points)`` optionally varies the maximum area."""
    import triangle

    rings = [_insert_crossings(*_resample_ring(ring, spacing), lines, spacing) for ring in (outline, *holes)]
    vertices, segments = [], []
    offset = 0
    for ring in rings:
        n = len(ring)
        vertices.append(ring)
        segments.append(offset + np.c_[np.arange(n), (np.arange(n) + 1) % n])
        offset += n
    boundary = np.vstack(vertices)
    for c in lines:
        for y0, y1 in _chords(rings, c):
            pieces = max(1, int(np.ceil((y1 - y0) / spacing - 1e-9)))
            ys = np.linspace(y0, y1, pieces + 1)
            # the chord's end points are ring vertices already (inserted crossings)
            ends = [int(np.argmin(np.linalg.norm(boundary - [c, y], axis=1))) for y in (y0, y1)]
            inner = np.c_[np.full(pieces - 1, c), ys[1:-1]]
            ids = [ends[0], *range(offset, offset + len(inner)), ends[1]]
            vertices.append(inner)
            offset += len(inner)
            segments.append(np.c_[ids[:-1], ids[1:]])
    data = {"vertices": np.vstack(vertices), "segments": np.vstack(segments)}
    if holes:
        data["holes"] = np.array([_interior_point(h) for h in holes])
    # Triangle's switch parser reads plain decimals only (no exponent)
    area = np.format_float_positional(max_area, precision=17, unique=False, trim="-")
    if area_scale is None:
        tri = triangle.triangulate(data, f"pq{min_angle:g}a{area}Q")
    else:  # refinement only adds points: start coarse, then refine to the varying areas
        tri = triangle.triangulate(data, f"pq{min_angle:g}Q")
        centroids = tri["vertices"][tri["triangles"]].mean(axis=1)
        tri["triangle_max_area"] = (max_area * area_scale(centroids))[:, None]
        tri = triangle.triangulate(tri, f"rpq{min_angle:g}aQ")
    return tri["vertices"], tri["triangles"].astype(np.int64)


def _mesh_to_count(build, spacing, n_faces):
    """Run ``build(spacing) -> (vertices, triangles)``, rescaling the spacing until the count
    is within 1 % of ``n_faces`` (the count goes like 1 / spacing^2); the closest of 8 tries."""
    best = None
    for _ in range(8):
        vertices, triangles = build(spacing)
        if best is None or abs(len(triangles) - n_faces) < abs(len(best[1]) - n_faces):
            best = (vertices, triangles)
        if abs(len(triangles) - n_faces) <= 0.01 * n_faces:
            break
        spacing *= np.sqrt(len(triangles) / n_faces)
    return best


def _bend_pieces(bends):
    """Breakpoints, curvatures, start headings and start positions of a bend profile."""
    bends = sorted(bends, key=lambda bend: bend[0])
    breaks, curvature, heading, start = [], [], [], []
    phi, pos = 0.0, None
    for x, angle, radius in bends:
        theta = np.radians(angle)
        half = 0.5 * radius * abs(theta)
        lo, hi = x - half, x + half
        if breaks and lo < breaks[-1]:
            raise GraspoptError(f"bends: the bend zones at x={breaks[-1]:g} and x={x:g} overlap")
        if pos is None:
            pos = np.array([lo, 0.0])
        else:  # straight run from the previous zone to this one
            pos = pos + (lo - breaks[-1]) * np.array([np.cos(phi), np.sin(phi)])
        kappa = theta / (hi - lo) if hi > lo else 0.0
        breaks += [lo, hi]
        curvature += [kappa, 0.0]
        heading += [phi, phi + theta]
        start.append(pos)
        pos = pos + (_arc(hi - lo, kappa, phi) if hi > lo else 0.0)
        start.append(pos)
        phi += theta
    return np.array(breaks), np.array(curvature), np.array(heading), np.array(start).reshape(-1, 2)


def _arc(s, kappa, phi):
    """Displacement (.., 2) after arc length s from heading phi on a curve of curvature kappa."""
    s, kappa, phi = np.broadcast_arrays(np.asarray(s, float), np.asarray(kappa, float), np.asarray(phi, float))
    straight = np.abs(kappa * s) < 1e-12
    k = np.where(straight, 1.0, kappa)
    dx = np.where(straight, s * np.cos(phi), (np.sin(phi + k * s) - np.sin(phi)) / k)
    dz = np.where(straight, s * np.sin(phi), (np.cos(phi) - np.cos(phi + k * s)) / k)
    return np.stack([dx, dz], axis=-1)


def _bend(vertices, bends):
    """Map flat (x, y) to 3D by bending about the lines x = const (arc-length preserving)."""
    if not bends:
        return np.c_[vertices, np.zeros(len(vertices))]
    breaks, curvature, heading, start = _bend_pieces(bends)
    x = vertices[:, 0]
    piece = np.searchsorted(breaks, x, side="right") - 1
    before = piece < 0
    piece = np.maximum(piece, 0)
    xz = start[piece] + _arc(x - breaks[piece], curvature[piece], heading[piece])
    xz[before] = np.c_[x[before], np.zeros(before.sum())]
    return np.c_[xz[:, 0], vertices[:, 1], xz[:, 1]]


def _fold_lines(x, angle, radius, spacing):
    """Constraint lines of the flat mesh for one bend, so no triangle straddles a fold: a
    bend narrower than a triangle is one fold line; a tight bend (radius below the triangle
    size) is bounded by two lines; a gentle bend needs none (triangles follow the arc)."""
    width = radius * abs(np.radians(angle))
    if width < spacing:
        return [x]
    return [x - width / 2.0, x + width / 2.0] if radius < spacing else []


def _bend_lines(bends, spacing):
    return [line for bend in bends for line in _fold_lines(*bend, spacing)]


def _check_bends(bends):
    checked = []
    for i, bend in enumerate(bends):
        try:
            x, angle, radius = (float(v) for v in bend)
        except (TypeError, ValueError):
            raise GraspoptError(f"bends[{i}]: expected (x, angle_deg, radius), got {bend!r}") from None
        if not (np.isfinite(x) and np.isfinite(angle) and np.isfinite(radius)) or radius < 0:
            raise GraspoptError(f"bends[{i}]: x and angle must be finite and radius >= 0, got {bend!r}")
        if abs(x) > MAX_LENGTH or radius > MAX_LENGTH:
            raise GraspoptError(f"bends[{i}]: x and radius must be at most {MAX_LENGTH:g} (graspopt.shapes.MAX_LENGTH)")
        if not 0 < abs(angle) <= 180:
            raise GraspoptError(f"bends[{i}]: angle must lie in [-180, 0) or (0, 180] degrees, got {angle!r}")
        checked.append((x, angle, radius))
    return checked


# -- generic builder -----------------------------------------------------------------------
def flat_pattern(outline, holes=(), bends=(), n_faces=500, min_angle=MIN_ANGLE):
    """Mesh a flat sheet-metal pattern and bend it along lines of constant x.

    The outline (with holes) is meshed in the plane with Shewchuk's Triangle (minimum angle
    ``min_angle``, a maximum area tuned to reach about ``n_faces`` triangles, boundary resampled
    at the matching edge length), the bend lines are built into the mesh so that no triangle
    straddles a sharp fold, and the flat mesh is bent isometrically: lengths, angles and
    areas of the flat triangles are kept.

    Parameters
    ----------
    outline : (k, 2) float
        Outer boundary of the flat pattern (either orientation).
    holes : sequence of (h, 2) float
        Hole boundaries, inside the outline and disjoint.
    bends : sequence of (x, angle_deg, radius)
        Bend lines ``x = const`` of the flat pattern. The part beyond the line (larger x)
        turns by ``angle_deg`` about the line (positive folds towards +z), over an arc of
        inner ``radius`` (0 for a sharp fold) centred on the line. Zones must not overlap.
    n_faces : int
        Approximate number of triangles (within a few percent).
    min_angle : float
        Smallest triangle angle of the flat mesh, degrees, at most 33.

    Returns
    -------
    mesh : trimesh.Trimesh
        Open surface; the flat part before the first bend keeps z = 0 and normal +z.

    Examples
    --------
    >>> import graspopt as go
    >>> mesh = go.shapes.flat_pattern([[0, 0], [0.3, 0], [0.3, 0.2], [0, 0.2]], bends=[(0.2, 90, 0)], n_faces=200)
    >>> mesh.bounds.round(3)
    array([[0. , 0. , 0. ],
           [0.2, 0.2, 0.1]])
    >>> bool(abs(mesh.area - 0.06) < 1e-9)   # bending keeps the area
    True
    """
    outline = oriented(as_ring("outline", outline), ccw=True)
    holes = [oriented(as_ring(f"holes[{i}]", h), ccw=False) for i, h in enumerate(holes)]
    bends = _check_bends(bends)
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    min_angle = float(min_angle)
    if not 0 < min_angle <= 33:
        raise GraspoptError(f"min_angle: must lie in (0, 33] degrees, got {min_angle!r}")
    for i, hole in enumerate(holes):
        if not np.all(inside(hole, outline)):
            raise GraspoptError(f"holes[{i}]: the hole is not inside the outline")
    area = signed_area(outline) + sum(signed_area(h) for h in holes)
    # Boundary spacing h and maximum area (that of an equilateral triangle of side h) are
    # scaled together, which keeps the triangles near one size.
    def build(spacing):
        lines = _bend_lines(bends, spacing)
        return _triangulate(outline, holes, lines, spacing, _EQUILATERAL_AREA * spacing**2, min_angle)

    vertices, triangles = _mesh_to_count(build, np.sqrt(area / n_faces / _EQUILATERAL_AREA), n_faces)
    return trimesh.Trimesh(_bend(vertices, bends), triangles, process=False)


# -- the paper's shapes --------------------------------------------------------------------
#: Outline of the simple sheet, in units of its width (x from 0 to 1).
_SHEET_OUTLINE = np.array(
    [
        [0.00, 0.00],
        [0.58, 0.00],
        [0.66, 0.09],
        [1.00, 0.09],
        [1.00, 0.52],
        [0.86, 0.64],
        [0.47, 0.64],
        [0.40, 0.55],
        [0.14, 0.55],
        [0.00, 0.40],
    ]
)


def sheet(width=1.0, n_faces=509):
    """Flat sheet with an irregular outline (the simple sheet of Fig. 7a-b).

    A ten-sided outline with a stepped edge, a notch and cut corners, ``width`` by
    0.64 ``width``, meshed to about 509 triangles as in the paper.

    Parameters
    ----------
    width : float
        Extent along x, m.
    n_faces : int
        Approximate number of triangles.

    Returns
    -------
    mesh : trimesh.Trimesh
        In the plane z = 0, normal +z.

    Examples
    --------
    >>> import graspopt as go
    >>> mesh = go.shapes.sheet()
    >>> 450 <= len(mesh.faces) <= 600, mesh.extents.round(2).tolist()
    (True, [1.0, 0.64, 0.0])
    """
    width = _length("width", width)
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    return flat_pattern(_SHEET_OUTLINE * width, n_faces=n_faces)


def ellipse(length=4.0, width=2.0, fold_deg=60.0, bend_radius=0.25, n_faces=800):
    """Elliptical sheet folded along its long axis (the folded ellipse of Fig. 7c).

    The flat ellipse is folded into a shallow V about its major axis by ``fold_deg`` (each
    half turns by half of it) over an arc of ``bend_radius``. Its minor semi-axis is chosen so
    that the *folded* part spans ``width`` across the fold: by symmetry the principal axes
    are the fold axis, the across direction and the depth, so the PCA extents are
    ``(length, width, depth)``.

    Parameters
    ----------
    length : float
        Extent along the fold (the major axis), m.
    width : float
        Extent across the fold after folding, m.
    fold_deg : float
        Total fold angle in degrees, in [0, 120); 0 gives a flat ellipse.
    bend_radius : float
        Inner radius of the fold, m.
    n_faces : int
        Approximate number of triangles.

    Returns
    -------
    mesh : trimesh.Trimesh
        Long axis along x, fold line on the x axis, opening towards +z.

    Examples
    --------
    >>> import graspopt as go
    >>> go.Part(go.shapes.ellipse()).lengths.round(2)
    array([4.  , 2.  , 0.54])
    """
    length, width = _length("length", length), _length("width", width)
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    bend_radius = float(bend_radius)
    if not np.isfinite(bend_radius) or bend_radius < 0:
        raise GraspoptError(f"bend_radius: must be finite and >= 0, got {bend_radius!r}")
    fold = float(fold_deg)
    if not 0 <= fold < 120:
        raise GraspoptError(f"fold_deg: must lie in [0, 120) degrees, got {fold_deg!r}")
    phi = np.radians(fold / 2.0)
    arc = bend_radius * phi  # developed half-width of the bend zone
    if phi > 0:
        # half width after folding: r sin(phi) + (b - r phi) cos(phi), solved for b
        semi_minor = (width / 2.0 - bend_radius * np.sin(phi)) / np.cos(phi) + arc
    else:
        semi_minor = width / 2.0
    if semi_minor <= arc:
        raise GraspoptError(f"bend_radius: {bend_radius!r} is too large for a part {width!r} wide")
    # outline resampled at the mesh spacing; the points at the four apexes are kept exactly
    spacing = np.sqrt(np.pi * semi_minor * length / 2.0 / n_faces / _EQUILATERAL_AREA)
    quarter = max(4, int(np.ceil(np.pi * (semi_minor + length / 2.0) / 4.0 / spacing)))
    t = 2.0 * np.pi * np.arange(4 * quarter) / (4 * quarter)
    outline = np.c_[semi_minor * np.cos(t), length / 2.0 * np.sin(t)]
    # one bend at the fold line turns the x > 0 half by the full angle; turning the whole
    # part back by half of it makes the V symmetric
    mesh = flat_pattern(outline, bends=[(0.0, fold, bend_radius)] if phi > 0 else [], n_faces=n_faces)
    c, s = np.cos(phi), np.sin(phi)
    vertices = np.asarray(mesh.vertices) @ np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    # centre the mirror plane of the V on x = 0 (the middle of the x-range, by symmetry);
    # the fold is the lowest line, z >= 0
    vertices = vertices - [(vertices[:, 0].max() + vertices[:, 0].min()) / 2.0, 0.0, vertices[:, 2].min()]
    # long axis along x: rotate by -90 degrees about z
    vertices = vertices[:, [1, 0, 2]] * [1.0, -1.0, 1.0]
    return trimesh.Trimesh(vertices, mesh.faces, process=False)


def bowl(diameter=1.0, depth=0.25, n_faces=600):
    """Spherical dish (the bowl of Fig. 7d).

    A disc of the dish's developed radius is meshed flat and wrapped onto the sphere by the
    azimuthal equidistant map (geodesic distance from the bottom is kept), which shortens
    circumferential lengths by at most ``sin(psi)/psi`` at the rim's polar angle ``psi``.

    Parameters
    ----------
    diameter : float
        Rim diameter, m.
    depth : float
        Depth of the dish, m, at most ``diameter / 2`` (a hemisphere).
    n_faces : int
        Approximate number of triangles.

    Returns
    -------
    mesh : trimesh.Trimesh
        Bottom at the origin, opening towards +z, normals inward (+z at the bottom).

    Examples
    --------
    >>> import graspopt as go
    >>> go.shapes.bowl().extents.round(3).tolist()
    [1.0, 1.0, 0.25]
    """
    diameter, depth = _length("diameter", diameter), _length("depth", depth)
    rim = diameter / 2.0
    if depth > rim * (1 + 1e-12):
        raise GraspoptError(f"depth: at most diameter / 2 = {rim!r} (a hemisphere), got {depth!r}")
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    radius = (rim**2 + depth**2) / (2.0 * depth)
    psi_rim = np.arctan2(rim, radius - depth)
    developed = radius * psi_rim

    def shrink(rho):  # circumferential (and areal) scale of the map at flat radius rho
        psi = rho / radius
        return np.where(psi > 1e-8, np.sin(psi) / np.where(psi > 1e-8, psi, 1.0), 1.0)

    rim_scale = float(shrink(developed))

    def build(spacing):
        # flat triangles grow by 1 / shrink towards the rim, so the wrapped ones are one size
        segments = max(12, int(np.ceil(2 * np.pi * developed * np.sqrt(rim_scale) / spacing)))
        segments += (-segments) % 4  # rim points at 0, 90, 180, 270 degrees: exact extents
        ring = _circle((0.0, 0.0), developed, segments)
        return _triangulate(
            ring, [], [], spacing / np.sqrt(rim_scale), _EQUILATERAL_AREA * spacing**2, MIN_ANGLE,
            area_scale=lambda points: 1.0 / shrink(np.linalg.norm(points, axis=1)),
        )

    area = 2.0 * np.pi * radius * depth  # of the spherical cap
    flat, triangles = _mesh_to_count(build, np.sqrt(area / n_faces / _EQUILATERAL_AREA), n_faces)
    rho = np.linalg.norm(flat, axis=1)
    psi = rho / radius
    vertices = np.c_[flat * (radius * shrink(rho) / radius)[:, None], radius * (1.0 - np.cos(psi))]
    return trimesh.Trimesh(vertices, triangles, process=False)


def tube(length=3.0, diameter=0.3, n_faces=800):
    """Long tube with open ends (the tube of Fig. 7e).

    A structured mesh of staggered rings: ring spacing ``sqrt(3)/2`` of the ring's chord, so
    the triangles are close to equilateral and all of one area.

    Parameters
    ----------
    length : float
        Length along x, m.
    diameter : float
        Outer diameter, m.
    n_faces : int
        Approximate number of triangles (``2 x segments x rows``).

    Returns
    -------
    mesh : trimesh.Trimesh
        Axis along x from 0 to ``length``, normals outward; the two end circles are free
        edges.

    Examples
    --------
    >>> import graspopt as go
    >>> mesh = go.shapes.tube()
    >>> mesh.extents.round(3).tolist(), len(mesh.faces)
    ([3.0, 0.3, 0.3], 740)
    """
    length, diameter = _length("length", length), _length("diameter", diameter)
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    r = diameter / 2.0
    # n_faces = 2 n rows, rows = length / (sqrt(3)/2 * 2 r sin(pi/n))  =>  solve for n
    segments = max(6, int(round(np.sqrt(n_faces * np.sqrt(3.0) * np.pi * r / (2.0 * length)))))
    segments += segments % 2  # even: the rings have points at 0 and 180 degrees
    chord = 2.0 * r * np.sin(np.pi / segments)
    rows = max(1, int(round(length / (np.sqrt(3.0) / 2.0 * chord))))
    ring = np.arange(segments)
    theta = 2.0 * np.pi * (ring[None, :] + 0.5 * (np.arange(rows + 1)[:, None] % 2)) / segments
    x = np.repeat(np.linspace(0.0, length, rows + 1), segments)
    vertices = np.c_[x, r * np.cos(theta).ravel(), r * np.sin(theta).ravel()]
    triangles = []
    for k in range(rows):
        a, b = k * segments + ring, (k + 1) * segments + ring
        a1, b1 = k * segments + (ring + 1) % segments, (k + 1) * segments + (ring + 1) % segments
        if k % 2 == 0:  # row b sits half a step ahead of row a
            triangles += [np.c_[a, b, a1], np.c_[a1, b, b1]]
        else:
            triangles += [np.c_[a, b1, a1], np.c_[a, b, b1]]
    # the windings above give inward normals (x along the axis, theta counter-clockwise)
    triangles = np.vstack(triangles)[:, ::-1]
    return trimesh.Trimesh(vertices, triangles, process=False)


def bracket(base=0.12, height=0.15, width=0.2, lip=0.03, hole_diameter=0.02, bend_radius=0.004, n_faces=900):
    """Bracket with two mounting holes, a slot in the upright and a stiffening lip (a Z profile).

    The flat pattern: a base flange (``base`` deep, ``width`` wide, chamfered outer corners,
    two holes), a 90 degree bend, an upright tapering to 60 % of the width with a slot, and a
    narrow lip turned outward by 90 degrees at the top (a Z profile). Narrow flanges, holes and a lip make clamp
    placement harder than on the paper's shapes.

    Parameters
    ----------
    base, height, width, lip : float
        Flange depths along the flat pattern and the width of the part, m.
    hole_diameter : float
        Diameter of the mounting holes and width of the slot, m.
    bend_radius : float
        Inner radius of both bends, m.
    n_faces : int
        Approximate number of triangles.

    Returns
    -------
    mesh : trimesh.Trimesh
        Base flange in z = 0 (normal +z) spanning x in [-base, 0]; the upright rises along +z.

    Examples
    --------
    >>> import graspopt as go
    >>> mesh = go.shapes.bracket()
    >>> mesh.extents.round(3).tolist()
    [0.155, 0.2, 0.155]
    """
    base, height, width = _length("base", base), _length("height", height), _length("width", width)
    lip, hole_diameter = _length("lip", lip), _length("hole_diameter", hole_diameter)
    n_faces = _checks.count("n_faces", n_faces, 2, GENERATOR_MAX_FACES)
    bend_radius = float(bend_radius)
    if not np.isfinite(bend_radius) or bend_radius < 0:
        raise GraspoptError(f"bend_radius: must be finite and >= 0, got {bend_radius!r}")
    if hole_diameter > 0.4 * min(base, width / 2.0, height):
        raise GraspoptError(f"hole_diameter: {hole_diameter!r} is too large for the flanges")
    # developed length of a 90 degree bend at the inner radius, centred on each bend line
    zone = bend_radius * np.pi / 2.0
    top = height + zone / 2.0
    narrow = 0.2 * width
    chamfer = 0.25 * base
    outline = np.array(
        [
            [-base, chamfer],
            [-base + chamfer, 0.0],
            [0.0, 0.0],
            [top, narrow],
            [top + lip + zone / 2.0, narrow],
            [top + lip + zone / 2.0, width - narrow],
            [top, width - narrow],
            [0.0, width],
            [-base + chamfer, width],
            [-base, width - chamfer],
        ]
    )
    spacing = np.sqrt(0.9 * base * width / n_faces / _EQUILATERAL_AREA)
    segments = max(8, int(np.ceil(np.pi * hole_diameter / spacing)))
    r = hole_diameter / 2.0
    holes = [
        _circle((-0.55 * base, 0.22 * width), r, segments),
        _circle((-0.55 * base, 0.78 * width), r, segments),
        _slot((0.5 * height, width / 2.0), 0.3 * width, hole_diameter, 2 * segments),
    ]
    return flat_pattern(outline, holes, bends=[(0.0, 90.0, bend_radius), (top, -90.0, bend_radius)], n_faces=n_faces)


# -- random parts --------------------------------------------------------------------------
def _fold_lines_ok(x, angle, radius, outline, spacing):
    """True when the fold lines of a bend at x cross the outline steeply and away from its
    corners: a line grazing an edge, or passing next to a corner, cuts off a thin wedge that
    only tiny triangles can fill."""
    a, b = outline, np.roll(outline, -1, axis=0)
    d = b - a
    steep = np.abs(d[:, 0]) >= np.sin(np.radians(35.0)) * np.linalg.norm(d, axis=1)
    half = radius * abs(np.radians(angle)) / 2.0
    for line in (x - half, x, x + half):  # every line the mesh may use, whatever its final size
        crossing = (a[:, 0] < line) != (b[:, 0] < line)
        if not np.all(steep[crossing]) or np.abs(outline[:, 0] - line).min() < 0.5 * spacing:
            return False
    return True


def random_part(seed, n_faces=500, size_range=(0.1, 4.0), holes=True):
    """A random plausible sheet-metal part, for studies over many parts (Section 5.3).

    The flat pattern is a random star-shaped outline (5 to 12 corners on an ellipse of
    aspect 0.3 to 1, radii jittered); with ``holes``, up to three round holes or slots are
    punched away from the edges and the bends. The pattern is then, at random, left flat,
    bent once or twice (each 20 to 100 degrees, sharp or with a radius), rolled into a
    cylindrical section (30 to 180 degrees) or pressed into a shallow dome (slope <= 0.4).
    Finally it is scaled so that its largest PCA extent is log-uniform in ``size_range``.

    Parameters
    ----------
    seed : int
        Random seed; the same seed gives the same part.
    n_faces : int
        Approximate number of triangles.
    size_range : (2,) float
        Range of the largest PCA extent, m.
    holes : bool
        Allow holes.

    Returns
    -------
    mesh : trimesh.Trimesh

    Examples
    --------
    >>> import graspopt as go
    >>> a, b = go.shapes.random_part(7), go.shapes.random_part(7)
    >>> bool((a.vertices == b.vertices).all()), bool(0.1 <= go.Part(a).lengths[0] <= 4.0)
    (True, True)
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GraspoptError(f"seed: expected a non-negative integer, got {seed!r}")
    n_faces = _checks.count("n_faces", n_faces, 20, GENERATOR_MAX_FACES)
    lo, hi = (_length("size_range", v) for v in size_range)
    if lo > hi:
        raise GraspoptError(f"size_range: expected (low, high) with low <= high, got {size_range!r}")
    rng = np.random.default_rng([int(seed), 0x5EED])

    corners = int(rng.integers(5, 13))
    aspect = rng.uniform(0.3, 1.0)
    # angles with a minimum gap so no edge is tiny; radii jittered inward
    gaps = rng.uniform(0.5, 1.0, corners)
    angles = 2 * np.pi * np.cumsum(gaps) / gaps.sum() + rng.uniform(0, 2 * np.pi)
    radii = rng.uniform(0.7, 1.0, corners)
    outline = np.c_[radii * np.cos(angles), aspect * radii * np.sin(angles)]
    turn = rng.uniform(0, 2 * np.pi)  # random bend direction relative to the outline
    c, s = np.cos(turn), np.sin(turn)
    outline = outline @ np.array([[c, s], [-s, c]])
    area = signed_area(outline)
    spacing = np.sqrt(area / n_faces / _EQUILATERAL_AREA)
    x_lo, x_hi = outline[:, 0].min(), outline[:, 0].max()
    span = x_hi - x_lo

    kind = rng.choice(["flat", "bent", "rolled", "dome"], p=[0.2, 0.45, 0.2, 0.15])
    bends = []
    if kind == "bent":
        for _ in range(int(rng.integers(1, 3))):
            angle = rng.uniform(20, 100) * rng.choice([-1.0, 1.0])
            radius = 0.0 if rng.random() < 0.5 else rng.uniform(0.5, 3.0) * spacing
            for _ in range(20):
                x = x_lo + span * rng.uniform(0.25, 0.75)
                apart = all(abs(x - other[0]) > 0.25 * span for other in bends)
                if apart and _fold_lines_ok(x, angle, radius, outline, spacing):
                    bends.append((x, angle, radius))
                    break
    elif kind == "rolled":
        angle = rng.uniform(30, 180) * rng.choice([-1.0, 1.0])
        width = 1.001 * span
        bends = [((x_lo + x_hi) / 2.0, angle, width / np.radians(abs(angle)))]

    placed, hole_rings = [], []  # (centre, reach) of the holes so far, and their rings
    if holes:
        zones = [(x, r * np.radians(abs(a)) / 2.0) for x, a, r in bends] if kind == "bent" else []
        for _ in range(int(rng.integers(0, 4))):
            radius = rng.uniform(1.5, 4.0) * spacing
            slot = rng.random() < 0.3
            reach = radius * (3.0 if slot else 1.0)
            y_lo, y_hi = outline[:, 1].min(), outline[:, 1].max()
            center = np.array([rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi)])
            edge_gap = segment_distance(center[None], outline)[0]
            clear_edge = inside(center, outline)[0] and edge_gap > reach + 2 * spacing
            clear_bends = all(abs(center[0] - x) > half + reach + spacing for x, half in zones)
            clear_holes = all(np.linalg.norm(center - c) > reach + r + 2 * spacing for c, r in placed)
            if clear_edge and clear_bends and clear_holes:
                segments = max(8, int(np.ceil(2 * np.pi * radius / spacing)))
                placed.append((center, reach))
                if slot:
                    hole_rings.append(_slot(center, 2 * reach, 2 * radius, 2 * segments))
                else:
                    hole_rings.append(_circle(center, radius, segments))

    mesh = flat_pattern(outline, hole_rings, bends=bends, n_faces=n_faces)
    vertices = np.asarray(mesh.vertices)
    if kind == "dome":
        slope = rng.uniform(0.15, 0.4)
        half = np.abs(vertices[:, :2]).max(axis=0)
        weights = rng.uniform(0.0, 1.0, 2)
        weights /= weights.max()
        # z = sum w_i slope x_i^2 / (2 half_i): largest slope on the rim equals `slope`
        vertices = np.c_[vertices[:, :2], (weights * slope * vertices[:, :2] ** 2 / (2 * half)).sum(axis=1)]
    size = np.exp(rng.uniform(np.log(lo), np.log(hi)))
    largest = Part(trimesh.Trimesh(vertices, mesh.faces, process=False)).lengths[0]
    return trimesh.Trimesh(vertices * (size / largest), mesh.faces, process=False)


#: Generators by name, as the problem files refer to them.
GENERATORS = {
    "sheet": sheet,
    "ellipse": ellipse,
    "bowl": bowl,
    "tube": tube,
    "bracket": bracket,
    "random_part": random_part,
    "planar_polygon": planar_polygon,
    "flat_pattern": flat_pattern,
}
