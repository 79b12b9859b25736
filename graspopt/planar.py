"""Planar parts: the polygon of Section 4.2 grasped by point fingers, and polygon helpers.

A :class:`PlanarPart` is the 2D object of the paper's planar experiments: boundary points
with inward normals (the candidate finger contacts) and a corner mask. The ring helpers here
(orientation, area, point-in-polygon, simplicity) are shared with the flat patterns of
:mod:`graspopt.shapes`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import _checks
from ._checks import GraspoptError
from .grasp import Grasp

__all__ = [
    "PLANAR_OUTLINE",
    "PlanarPart",
    "planar_polygon",
    "as_ring",
    "signed_area",
    "oriented",
    "inside",
    "segment_distance",
    "is_simple",
]


#: Largest |coordinate| of an outline, in its own units: far beyond any part (1000 km in m,
#: 1 km in mm) and far inside the range where areas and squared lengths stay finite.
MAX_COORDINATE = 1.0e6

#: Most boundary points of :func:`planar_polygon` (the paper uses 355): a planar search
#: evaluates pairs and triples of them, and 100,000 points are already 8 MB of coordinates.
MAX_POINTS = 100_000


def as_ring(name, points):
    """``points`` as a (k, 2) polygon ring (a repeated last point dropped), or an error naming ``name``."""
    try:
        ring = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise GraspoptError(f"{name}: expected an (k, 2) array of numbers") from None
    if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3:
        raise GraspoptError(f"{name}: expected an (k, 2) array with k >= 3, got shape {ring.shape}")
    if not np.all(np.isfinite(ring)):
        raise GraspoptError(f"{name}: contains NaN or infinite coordinates")
    largest = float(np.abs(ring).max())
    if largest > MAX_COORDINATE:
        raise GraspoptError(
            f"{name}: a coordinate of {largest:.3g} is beyond the limit of {MAX_COORDINATE:g} "
            "(graspopt.planar.MAX_COORDINATE); use larger units"
        )
    if np.allclose(ring[0], ring[-1]):
        ring = ring[:-1]
    if signed_area(ring) == 0.0:
        raise GraspoptError(f"{name}: the polygon has zero area")
    return ring


# -- planar geometry -----------------------------------------------------------------------
def signed_area(ring):
    """Shoelace area of a (k, 2) ring: positive when counter-clockwise."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def oriented(ring, ccw):
    """The ring, reversed if needed to run counter-clockwise (``ccw``) or clockwise."""
    return ring if (signed_area(ring) > 0) == ccw else ring[::-1]


def inside(points, ring):
    """Even-odd point-in-polygon test, (p,) bool."""
    points = np.atleast_2d(points)
    a, b = ring, np.roll(ring, -1, axis=0)
    px, py = points[:, 0:1], points[:, 1:2]
    straddles = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.sum(straddles & (px < x_cross), axis=1) % 2) == 1


def segment_distance(points, ring):
    """Distance from points (p, 2) to the closed polyline ``ring``, (p,)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    d = b - a
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * d, axis=-1).min(axis=1)


def is_simple(ring):
    """True when no two non-adjacent edges of the closed polygon intersect."""
    a, b = ring, np.roll(ring, -1, axis=0)
    k = len(ring)

    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    i, j = np.triu_indices(k, 2)
    keep = ~((i == 0) & (j == k - 1))
    i, j = i[keep], j[keep]
    o1 = orient(a[i], b[i], a[j])
    o2 = orient(a[i], b[i], b[j])
    o3 = orient(a[j], b[j], a[i])
    o4 = orient(a[j], b[j], b[i])
    return not np.any((o1 * o2 < 0) & (o3 * o4 < 0))


#: The planar polygon of Section 4.2 (Fig. 2a): an irregular non-convex outline, metres.
PLANAR_OUTLINE = np.array(
    [
        [0.00, 0.00],
        [0.30, 0.00],
        [0.42, 0.10],
        [0.50, 0.06],
        [0.56, 0.22],
        [0.40, 0.34],
        [0.28, 0.26],
        [0.14, 0.38],
        [0.02, 0.27],
        [0.08, 0.14],
    ]
)


@dataclass(frozen=True, eq=False)
class PlanarPart:
    """A planar object given by its boundary, discretised into candidate contact points.

    Parameters
    ----------
    outline : (k, 2) float
        Polygon corners, counter-clockwise, m.
    points : (n, 2) float
        Boundary points, m.
    normals : (n, 2) float
        Unit inward normals at the points (the push direction of a finger).
    corner : (n,) bool
        Points on a corner, where the normal is undefined; they are not contact candidates
        (Section 4.2 excludes them; points *near* corners are allowed).
    name : str
        Name used in reports.
    """

    outline: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    corner: np.ndarray
    name: str = "planar"

    @property
    def candidates(self) -> np.ndarray:
        """(c,) int: indices of the points allowed as contacts (not corners)."""
        return np.flatnonzero(~self.corner)

    @cached_property
    def area(self) -> float:
        """Area enclosed by the outline, m^2."""
        return signed_area(self.outline)

    @cached_property
    def center_mass(self) -> np.ndarray:
        """(2,) float: centroid of the enclosed region, m."""
        x, y = self.outline[:, 0], self.outline[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * self.area)

    @cached_property
    def frame(self) -> np.ndarray:
        """(2, 2) float: principal axes of the region's second moment of area, as rows, by decreasing spread."""
        p = self.outline - self.center_mass
        x, y = p[:, 0], p[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        ixx = ((x * x + x * xn + xn * xn) * cross).sum() / 12.0
        iyy = ((y * y + y * yn + yn * yn) * cross).sum() / 12.0
        ixy = ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / 24.0
        _, vectors = np.linalg.eigh(np.array([[ixx, ixy], [ixy, iyy]]))
        axes = vectors[:, ::-1].T
        if np.linalg.det(axes) < 0:
            axes[1] *= -1.0
        return axes

    @cached_property
    def lengths(self) -> np.ndarray:
        """(2,) float: characteristic lengths, descending: extents of the outline in :attr:`frame`, m."""
        local = (self.outline - self.center_mass) @ self.frame.T
        return np.sort(local.max(axis=0) - local.min(axis=0))[::-1]

    def grasp(self, indices, mu=0.5):
        """A point-contact :class:`graspopt.Grasp` at boundary points.

        Parameters
        ----------
        indices : (..., n) int
            Indices into :attr:`points`; a leading shape gives a batch of grasps.
        mu : float
            Friction coefficient.

        Returns
        -------
        grasp : Grasp
            Torques about :attr:`center_mass`, the outline as torque reference.

        Examples
        --------
        >>> import graspopt as go
        >>> planar = go.shapes.planar_polygon()
        >>> planar.grasp(planar.candidates[[0, 100, 200]]).points.shape
        (3, 2)
        """
        indices = np.asarray(indices, dtype=np.int64)
        if np.any(indices < 0) or np.any(indices >= len(self.points)):
            raise GraspoptError(f"indices: must lie in [0, {len(self.points)})")
        return Grasp(
            self.points[indices],
            self.normals[indices],
            contact="point",
            mu=mu,
            center=self.center_mass,
            reference_points=self.outline,
        )

    def scaled(self, factor) -> PlanarPart:
        """The same object with lengths multiplied by ``factor`` (a unit conversion)."""
        factor = _checks.positive("factor", factor)
        return PlanarPart(self.outline * factor, self.points * factor, self.normals, self.corner, self.name)

    def __repr__(self):
        b = ", ".join(f"{x:.4g}" for x in self.lengths)
        return (
            f"<PlanarPart {self.name!r}: {len(self.points)} boundary points "
            f"({int(self.corner.sum())} corners), lengths=({b}) m>"
        )


def planar_polygon(vertices=None, n_points=355):
    """The planar object of Section 4.2: a polygon uniformly discretised along its boundary.

    Each edge gets a share of the ``n_points`` proportional to its length (largest
    remainders), starting at its first corner, so the spacing is uniform to within one point
    per edge and every corner is a boundary point, marked in :attr:`PlanarPart.corner`.

    Parameters
    ----------
    vertices : (k, 2) float, optional
        Polygon corners (either orientation, simple). Default :data:`PLANAR_OUTLINE`.
    n_points : int
        Number of boundary points (355 in the paper), at most :data:`MAX_POINTS`.

    Returns
    -------
    planar : PlanarPart

    Examples
    --------
    >>> import graspopt as go
    >>> planar = go.shapes.planar_polygon()
    >>> planar.points.shape, planar.normals.shape, int(planar.corner.sum())
    ((355, 2), (355, 2), 10)
    """
    outline = oriented(as_ring("vertices", PLANAR_OUTLINE if vertices is None else vertices), ccw=True)
    if not is_simple(outline):
        raise GraspoptError("vertices: the polygon's edges cross each other")
    n_points = _checks.count("n_points", n_points, 2 * len(outline), MAX_POINTS)
    edges = np.roll(outline, -1, axis=0) - outline
    lengths = np.linalg.norm(edges, axis=1)
    if np.any(lengths == 0):
        raise GraspoptError("vertices: the polygon has repeated corners")
    share = n_points * lengths / lengths.sum()
    counts = np.floor(share).astype(int)
    counts[np.argsort(counts - share)[: n_points - counts.sum()]] += 1
    steps = [np.arange(k) / k for k in counts]
    edge = np.repeat(np.arange(len(outline)), counts)
    t = np.concatenate(steps)
    points = outline[edge] + t[:, None] * edges[edge]
    tangents = edges / lengths[:, None]
    inward = np.c_[-tangents[:, 1], tangents[:, 0]]  # left of a counter-clockwise edge
    normals = inward[edge]
    corner = t == 0.0
    bisector = inward[edge[corner]] + inward[edge[corner] - 1]
    normals[corner] = bisector / np.linalg.norm(bisector, axis=1, keepdims=True)
    # a "corner" between collinear edges is no corner
    before, after = tangents[edge[corner] - 1], tangents[edge[corner]]
    turn = np.abs(before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0])
    corner[np.flatnonzero(corner)[turn < 1e-12]] = False
    return PlanarPart(outline, points, normals, corner)
