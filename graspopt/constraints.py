"""Physical feasibility of clamp grasps: clamp geometry, collision, reachability, keep-out.

A grasp that scores well is worthless if the clamps cannot get there. This module models a
sheet-metal clamp (:class:`ClampModel`) and checks every clamp of a grasp against the part,
the other clamps and the cell (:class:`Constraints`), with python-fcl doing the geometry.

Model
-----
A clamp lives in its own frame: the origin at the contact on the sheet's mid-surface, ``z``
along the surface normal and ``x`` the approach direction, from the nearest free edge inward
(``y = z x x``). Five boxes make it (:data:`CLAMP_BOXES`): two jaw pads touching the two skins
of the sheet, two arms running back from the pads to the throat at ``x = -throat_depth``, and
the throat body beyond the edge. The sheet is the mid-surface thickened by half the part
thickness on each side, so every clearance to the part is the fcl distance to the
mid-surface mesh minus ``thickness / 2``.

Checks, and the violation kinds they report (:data:`VIOLATION_KINDS`):

``"reach"``
    The contact is farther than ``throat_depth`` from a free edge (``Part.edge_distance``).
``"keep_out"``
    The contact lies on a keep-out face or inside a keep-out region.
``"workspace"``
    The clamp's mount (the back face of the body) lies outside the workspace, or the straight
    link from a robot base (the centre of a :class:`SphereRegion` workspace) to the mount,
    a capsule of ``link_radius``, hits the part or an obstacle.
``"collision_part"``
    An arm or the body comes closer than ``min_clearance`` to the sheet. The pads are meant to
    touch it and are left out of the part checks.
``"approach"``
    The clamp in its pose is clear, but the path is not: the clamp slides in along ``x`` from
    where its pads have just left the sheet (a travel of ``edge distance + pad_size / 2``).
    A box translated along one of its own axes sweeps exactly a longer box, so the swept
    boxes are checked with fcl, exactly and without sampling the path.
``"collision_obstacle"``
    Any box of the clamp (pads included) comes closer than ``min_clearance`` to an obstacle.
``"collision_clamp"``
    Two clamps of the grasp come closer than ``min_clearance`` to each other.

Obstacles are trimesh meshes; a convex one (a table, a robot base as a box) is a solid
:class:`fcl.Convex`, so a clamp buried inside it is a collision; a non-convex one is a
triangle soup (:class:`fcl.BVHModel`), so pass non-convex solids as convex pieces.

Performance: fcl objects are built lazily in the process that uses them (never pickled); the
part's BVH is built once per :class:`graspopt.Part` and cached by a weak reference. A clamp's
pose depends only on its contact, so :meth:`Constraints.feasible` evaluates reach, keep-out
and workspace vectorised over all grasps, runs fcl only for the contacts of the surviving
grasps, once per distinct contact (cached across calls), and checks clamp pairs only where
bounding spheres overlap, each pair once.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from itertools import combinations

import fcl
import numpy as np
import trimesh

from . import _checks
from .grasp import Grasp
from .part import Part

__all__ = [
    "CLAMP_BOXES",
    "VIOLATION_KINDS",
    "ClampModel",
    "BoxRegion",
    "SphereRegion",
    "Violation",
    "Feasibility",
    "Clearances",
    "Constraints",
    "approach_directions",
    "box_pair_distance",
]

#: Names of the boxes of a clamp, in the order of :meth:`ClampModel.boxes`.
CLAMP_BOXES = ("pad_upper", "pad_lower", "arm_upper", "arm_lower", "body")
#: Violation kinds, in the order :meth:`Constraints.feasible` tests them.
VIOLATION_KINDS = (
    "reach",
    "keep_out",
    "workspace",
    "collision_part",
    "approach",
    "collision_obstacle",
    "collision_clamp",
)

_PADS = np.array([True, True, False, False, False])  # pads touch the sheet: not part-checked
_DISTANCE_REQUEST = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
_CONTACT_REQUEST = fcl.CollisionRequest(num_max_contacts=64, enable_contact=True)
_COLLISION_REQUEST = fcl.CollisionRequest()






# -- the clamp --------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClampModel:
    """Geometry of a sheet-metal clamp, in its own frame.

    The frame has its origin at the contact on the mid-surface, ``z`` along the surface
    normal, ``x`` the approach direction (from the nearest free edge inward). The clamp is
    symmetric about the sheet: for a sheet of thickness ``t``

    - pads: ``pad_size x pad_size x arm_clearance`` boxes centred on the contact, from the
      skins ``z = +-t/2`` out to ``z = +-(t/2 + arm_clearance)``;
    - arms: ``jaw_width`` wide, ``arm_thickness`` thick, from the front of the pads
      ``x = pad_size/2`` back to the throat ``x = -throat_depth``, on top of the pads;
    - body: ``body_size = (length, width, height)`` from the throat back to
      ``x = -throat_depth - length``, centred on the sheet plane; its back face centre is the
      ``mount`` where a robot or fixture holds the clamp.

    Parameters
    ----------
    throat_depth : float
        How far from the free edge the jaws reach, m.
    jaw_width : float
        Width of the arms (across the approach), m.
    pad_size : float
        Side of the square jaw pads, m.
    arm_clearance : float
        Gap between each skin of the sheet and its arm (the pad height), m.
    arm_thickness : float
        Thickness of each arm, m.
    body_size : (3,) float
        Length (along the approach), width and height of the throat body, m. The height must
        cover both arms: ``height >= 2 * (arm_clearance + arm_thickness)``.
    name : str
        Used in reports.

    Examples
    --------
    >>> import graspopt as go
    >>> clamp = go.ClampModel(throat_depth=0.1)
    >>> centers, half_extents = clamp.boxes(thickness=0.002)
    >>> centers.shape, half_extents.shape
    ((5, 3), (5, 3))
    >>> float(clamp.mount[0])   # behind the throat
    -0.16
    >>> go.ClampModel.large().throat_depth > go.ClampModel.small().throat_depth
    True
    """

    throat_depth: float = 0.1
    jaw_width: float = 0.03
    pad_size: float = 0.02
    arm_clearance: float = 0.02
    arm_thickness: float = 0.012
    body_size: tuple = (0.06, 0.05, 0.1)
    name: str = "clamp"

    def __post_init__(self):
        for name in ("throat_depth", "jaw_width", "pad_size", "arm_clearance", "arm_thickness"):
            object.__setattr__(self, name, _checks.positive(name, getattr(self, name)))
        try:
            body = tuple(float(x) for x in self.body_size)
        except (TypeError, ValueError):
            raise ValueError(f"body_size: expected (length, width, height), got {self.body_size!r}") from None
        if len(body) != 3 or not all(np.isfinite(x) and x > 0 for x in body):
            raise ValueError(f"body_size: expected 3 positive finite numbers, got {self.body_size!r}")
        if body[2] < 2.0 * (self.arm_clearance + self.arm_thickness):
            raise ValueError(
                f"body_size: height {body[2]} must cover both arms, "
                f">= 2 * (arm_clearance + arm_thickness) = {2.0 * (self.arm_clearance + self.arm_thickness)}"
            )
        object.__setattr__(self, "body_size", body)

    @classmethod
    def small(cls):
        """A small hand-sized clamp: 50 mm throat, 20 mm jaws."""
        return cls(0.05, 0.02, 0.015, 0.01, 0.008, (0.04, 0.03, 0.05), name="small clamp")

    @classmethod
    def large(cls):
        """A large fixture clamp: 250 mm throat, 50 mm jaws."""
        return cls(0.25, 0.05, 0.04, 0.03, 0.02, (0.1, 0.08, 0.16), name="large clamp")

    @property
    def mount(self) -> np.ndarray:
        """(3,) float: the back-face centre of the body in the clamp frame, m."""
        return np.array([-self.throat_depth - self.body_size[0], 0.0, 0.0])

    def boxes(self, thickness=0.0):
        """The five boxes of the clamp (:data:`CLAMP_BOXES`) in the clamp frame.

        Parameters
        ----------
        thickness : float
            Sheet thickness t, m: the pads sit on the skins ``z = +-t/2``.

        Returns
        -------
        centers : (5, 3) float
        half_extents : (5, 3) float
        """
        h = 0.5 * float(thickness)
        pad, ac, at, depth = self.pad_size, self.arm_clearance, self.arm_thickness, self.throat_depth
        length, width, height = self.body_size
        arm_x = 0.5 * (0.5 * pad - depth)
        arm_z = h + ac + 0.5 * at
        centers = np.array(
            [
                [0.0, 0.0, h + 0.5 * ac],
                [0.0, 0.0, -h - 0.5 * ac],
                [arm_x, 0.0, arm_z],
                [arm_x, 0.0, -arm_z],
                [-depth - 0.5 * length, 0.0, 0.0],
            ]
        )
        half = np.array(
            [
                [0.5 * pad, 0.5 * pad, 0.5 * ac],
                [0.5 * pad, 0.5 * pad, 0.5 * ac],
                [0.5 * (0.5 * pad + depth), 0.5 * self.jaw_width, 0.5 * at],
                [0.5 * (0.5 * pad + depth), 0.5 * self.jaw_width, 0.5 * at],
                [0.5 * length, 0.5 * width, 0.5 * height],
            ]
        )
        return centers, half

    def swept_boxes(self, travel, thickness=0.0):
        """The boxes swept while the clamp slides ``travel`` along ``+x`` into its pose.

        Parameters
        ----------
        travel : float
            Distance slid, m (>= 0).
        thickness : float
            Sheet thickness, m.

        Returns
        -------
        centers, half_extents : (5, 3) float
            Each box lengthened backwards (towards ``-x``) by ``travel``.
        """
        centers, half = self.boxes(thickness)
        centers[:, 0] -= 0.5 * travel
        half[:, 0] += 0.5 * travel
        return centers, half

    def bounding_sphere(self, thickness=0.0):
        """Centre (3,) in the clamp frame and radius of a sphere enclosing the clamp."""
        centers, half = self.boxes(thickness)
        lo, hi = (centers - half).min(axis=0), (centers + half).max(axis=0)
        return 0.5 * (lo + hi), float(0.5 * np.linalg.norm(hi - lo))

    def pose(self, points, normals, approaches) -> np.ndarray:
        """Clamp-to-world transforms from contacts, normals and approach directions.

        Parameters
        ----------
        points : (..., 3) float
            Contacts on the mid-surface.
        normals : (..., 3) float
            Surface normals (the clamp's ``z``).
        approaches : (..., 3) float
            Approach directions; their component along the normal is removed (the clamp's ``x``).

        Returns
        -------
        transforms : (..., 4, 4) float

        Examples
        --------
        >>> import graspopt as go
        >>> T = go.ClampModel().pose([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
        >>> T[:3, :3].round(6)   # columns: x = approach, y = z cross x, z = normal
        array([[ 0., -1.,  0.],
               [ 1.,  0.,  0.],
               [ 0.,  0.,  1.]])
        """
        points = np.asarray(points, dtype=float)
        normals = np.broadcast_to(np.asarray(normals, dtype=float), points.shape)
        approaches = np.broadcast_to(np.asarray(approaches, dtype=float), points.shape)
        if points.shape[-1:] != (3,):
            raise ValueError(f"points: expected shape (..., 3), got {points.shape}")
        z, znorm = _checks.unit_vectors(normals)
        if np.any(znorm < 1e-12):
            raise ValueError("normals: contains a zero-length normal")
        x, xnorm = _checks.unit_vectors(approaches - (approaches * z).sum(axis=-1, keepdims=True) * z)
        if np.any(xnorm < 1e-9):
            raise ValueError("approaches: an approach direction is parallel to its normal (or zero)")
        transforms = np.zeros(points.shape[:-1] + (4, 4))
        transforms[..., :3, 0] = x
        transforms[..., :3, 1] = np.cross(z, x)
        transforms[..., :3, 2] = z
        transforms[..., :3, 3] = points
        transforms[..., 3, 3] = 1.0
        return transforms

    def meshes(self, transform=None, thickness=0.0) -> dict:
        """The boxes as trimesh meshes, posed by ``transform`` (4, 4), keyed by :data:`CLAMP_BOXES`."""
        centers, half = self.boxes(thickness)
        transform = np.eye(4) if transform is None else np.asarray(transform, dtype=float)
        out = {}
        for name, center, h in zip(CLAMP_BOXES, centers, half):
            local = np.eye(4)
            local[:3, 3] = center
            out[name] = trimesh.creation.box(extents=2.0 * h, transform=transform @ local)
        return out


# -- regions ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class BoxRegion:
    """An axis-aligned box ``lo <= p <= hi`` (a workspace or a keep-out region).

    Examples
    --------
    >>> import graspopt as go
    >>> go.BoxRegion([0, 0, 0], [1, 1, 1]).signed_distance([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5]])
    array([-0.5,  1. ])
    """

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        lo, hi = _checks.vector3("lo", self.lo), _checks.vector3("hi", self.hi)
        if np.any(hi <= lo):
            raise ValueError(f"hi: every coordinate must exceed lo, got lo={lo}, hi={hi}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def signed_distance(self, points) -> np.ndarray:
        """(...) float: distance to the box surface, negative inside."""
        points = np.asarray(points, dtype=float)
        q = np.abs(points - 0.5 * (self.lo + self.hi)) - 0.5 * (self.hi - self.lo)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return outside + np.minimum(q.max(axis=-1), 0.0)


@dataclass(frozen=True)
class SphereRegion:
    """A ball ``|p - center| <= radius``. As a workspace, ``center`` is the robot base.

    Examples
    --------
    >>> import graspopt as go
    >>> go.SphereRegion([0, 0, 0], 1.0).signed_distance([[0.0, 0.0, 0.25]])
    array([-0.75])
    """

    center: np.ndarray
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "center", _checks.vector3("center", self.center))
        object.__setattr__(self, "radius", _checks.positive("radius", self.radius))

    def signed_distance(self, points) -> np.ndarray:
        """(...) float: distance to the sphere, negative inside."""
        return np.linalg.norm(np.asarray(points, dtype=float) - self.center, axis=-1) - self.radius


_REGIONS = (BoxRegion, SphereRegion)


# -- results ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Violation:
    """One failed check of one clamp.

    Attributes
    ----------
    clamp : int
        Index of the clamp in the grasp.
    kind : str
        One of :data:`VIOLATION_KINDS`.
    clearance : float
        The measured signed margin in m: the clearance for collisions (negative when
        penetrating), ``throat_depth - edge distance`` for reach, the contact's signed distance
        to a keep-out region (``nan`` for a keep-out face), the mount's depth inside the
        workspace or the link's clearance for workspace.
    other : int or None
        The other clamp (``collision_clamp``) or obstacle index (``collision_obstacle``,
        ``approach`` against an obstacle).
    """

    clamp: int
    kind: str
    clearance: float
    other: int | None = None


@dataclass(frozen=True)
class Feasibility:
    """The result of :meth:`Constraints.check` for one grasp.

    Attributes
    ----------
    ok : bool
        No violation.
    violations : tuple of Violation
    clearances : (n,) float
        Each clamp's smallest clearance to the sheet (arms and body), the other clamps and the
        obstacles, m (``inf`` when there is nothing to hit).
    clearance : float
        The smallest of ``clearances``.
    """

    ok: bool
    violations: tuple
    clearances: np.ndarray
    clearance: float

    @property
    def kinds(self) -> set:
        """The set of violation kinds present."""
        return {v.kind for v in self.violations}

    def __bool__(self):
        return self.ok


@dataclass(frozen=True)
class Clearances:
    """Per-clamp signed clearances with nearest points (:meth:`Constraints.clearances`).

    Attributes
    ----------
    part : (n,) float
        Clearance of each clamp's arms and body to the sheet, m (negative when penetrating).
    obstacles : (n,) float
        Clearance of each clamp to the nearest obstacle (``inf`` without obstacles).
    clamps : (n, n) float
        Pairwise clamp clearances, ``inf`` on the diagonal.
    minimum : (n,) float
        The smallest of the three per clamp.
    nearest : (n, 2, 3) float
        For the minimum: the nearest point on the clamp and on the other body.
    direction : (n, 3) float
        Unit vector along which moving the clamp increases its minimum clearance (from the
        other body's nearest point to the clamp's, or fcl's contact normal when penetrating;
        zero when there is nothing to hit).
    """

    part: np.ndarray
    obstacles: np.ndarray
    clamps: np.ndarray
    minimum: np.ndarray
    nearest: np.ndarray
    direction: np.ndarray


# -- geometry helpers -------------------------------------------------------------------------
_PART_OBJECTS: "weakref.WeakKeyDictionary[Part, fcl.CollisionObject]" = weakref.WeakKeyDictionary()


def _part_object(part: Part) -> fcl.CollisionObject:
    """The part's mid-surface as an fcl BVH, built once per part (per process)."""
    obj = _PART_OBJECTS.get(part)
    if obj is None:
        mesh = part.mesh
        bvh = fcl.BVHModel()
        bvh.beginModel(len(mesh.vertices), len(mesh.faces))
        bvh.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int32))
        bvh.endModel()
        obj = fcl.CollisionObject(bvh, fcl.Transform())
        _PART_OBJECTS[part] = obj
    return obj


def _mesh_object(mesh: trimesh.Trimesh) -> fcl.CollisionObject:
    """A solid fcl.Convex for a convex mesh, a triangle-soup BVH otherwise."""
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if mesh.is_watertight and mesh.is_convex:
        flat = np.column_stack([np.full(len(faces), 3), faces]).ravel()
        geometry = fcl.Convex(vertices, len(faces), flat)
    else:
        geometry = fcl.BVHModel()
        geometry.beginModel(len(vertices), len(faces))
        geometry.addSubModel(vertices, faces.astype(np.int32))
        geometry.endModel()
    return fcl.CollisionObject(geometry, fcl.Transform())


def _box_object(half_extents, rotation, center):
    return fcl.CollisionObject(fcl.Box(*(2.0 * half_extents)), fcl.Transform(rotation, center))


def _signed_distance(other, obj):
    """Signed distance between two fcl objects, nearest points and a separating direction.

    Returns ``(distance, point_on_obj, point_on_other, direction)``; ``direction`` points from
    ``other`` towards ``obj``. When the two penetrate, the distance is minus the deepest
    penetration depth of fcl's contacts and the direction is that contact's normal.
    """
    result = fcl.DistanceResult()
    distance = fcl.distance(other, obj, _DISTANCE_REQUEST, result)
    p_other, p_obj = (np.array(p, dtype=float) for p in result.nearest_points)
    if distance > 0:
        direction, _ = _checks.unit_vectors(p_obj - p_other)
        return float(distance), p_obj, p_other, direction
    contacts = fcl.CollisionResult()
    fcl.collide(other, obj, _CONTACT_REQUEST, contacts)
    if not contacts.contacts:
        direction, _ = _checks.unit_vectors(p_obj - p_other)
        return 0.0, p_obj, p_other, direction
    deepest = max(contacts.contacts, key=lambda c: c.penetration_depth)
    position = np.array(deepest.pos, dtype=float)
    direction, _ = _checks.unit_vectors(np.array(deepest.normal, dtype=float))
    return -float(deepest.penetration_depth), position, position, direction


def _clear(other, half_extents, rotation, center, threshold):
    """True when a box's signed distance to ``other`` is >= threshold (fast conservative test first)."""
    inflated = _box_object(half_extents + max(threshold, 0.0), rotation, center)
    if not fcl.collide(other, inflated, _COLLISION_REQUEST, fcl.CollisionResult()):
        return True
    return _signed_distance(other, _box_object(half_extents, rotation, center))[0] >= threshold


_CORNERS = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
_CHUNK = 4096  # box pairs per vectorised block (bounds the (k, 12, 12, 3) edge-pair arrays)
_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(_CORNERS[i] != _CORNERS[j]) == 1])


def _segment_closest(p1, q1, p2, q2):
    """Closest points of segments p1-q1 and p2-q2 (broadcast over leading axes), Ericson's method."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    denom = a * e - b * b
    safe = denom > 1e-14 * np.maximum(a * e, 1e-300)
    s = np.where(safe, np.clip((b * f - c * e) / np.where(safe, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    return p1 + s[..., None] * d1, p2 + t[..., None] * d2


def box_pair_distance(center_a, rotation_a, half_a, center_b, rotation_b, half_b):
    """Exact signed distances between pairs of oriented boxes, with nearest points.

    Vectorised over pairs. A separating-axis test over the 15 axes decides overlap and gives
    the penetration depth (the smallest overlap over the axes, exact for boxes); separated
    boxes take the smallest corner-to-box and edge-to-edge distance, which is exact for convex
    polytopes. (fcl's GJK box-box distance is wrong for equal parallel boxes, fcl issue #508 --
    exactly two identical clamps side by side -- so clamp pairs are measured here.)

    Parameters
    ----------
    center_a, center_b : (k, 3) float
    rotation_a, rotation_b : (k, 3, 3) float
        Box axes as columns (world = R @ local).
    half_a, half_b : (k, 3) float
        Half extents.

    Returns
    -------
    distance : (k,) float
        Negative: minus the penetration depth.
    point_a, point_b : (k, 3) float
        Nearest points (for overlapping boxes, both the midpoint of the deepest supports).
    direction : (k, 3) float
        Unit vector from box b towards box a along which the distance grows.

    Examples
    --------
    >>> import numpy as np
    >>> I = np.eye(3)[None]
    >>> d, *_ = box_pair_distance(np.zeros((1, 3)), I, np.full((1, 3), 0.5), np.array([[0.0, 4.0, 0.0]]), I, np.full((1, 3), 0.5))
    >>> d
    array([3.])
    """
    k = len(center_a)
    if k == 0:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    if k > _CHUNK:
        parts = [
            box_pair_distance(*(x[lo : lo + _CHUNK] for x in (center_a, rotation_a, half_a, center_b, rotation_b, half_b)))
            for lo in range(0, k, _CHUNK)
        ]
        return tuple(np.concatenate(column) for column in zip(*parts))
    delta = center_b - center_a
    cross = np.cross(rotation_a.transpose(0, 2, 1)[:, :, None, :], rotation_b.transpose(0, 2, 1)[:, None, :, :])
    axes = np.concatenate([rotation_a.transpose(0, 2, 1), rotation_b.transpose(0, 2, 1), cross.reshape(k, 9, 3)], axis=1)
    length = np.linalg.norm(axes, axis=2)
    valid = length > 1e-9
    axes = axes / np.where(valid, length, 1.0)[..., None]
    radius_a = (half_a[:, None, :] * np.abs(np.einsum("kli,kij->klj", axes, rotation_a))).sum(axis=2)
    radius_b = (half_b[:, None, :] * np.abs(np.einsum("kli,kij->klj", axes, rotation_b))).sum(axis=2)
    along = np.einsum("kli,ki->kl", axes, delta)
    gap = np.where(valid, np.abs(along) - radius_a - radius_b, -np.inf)
    best_axis = gap.argmax(axis=1)
    rows = np.arange(k)
    separation = gap[rows, best_axis]

    corners_a = center_a[:, None] + np.einsum("kij,kvj->kvi", rotation_a, _CORNERS * half_a[:, None])
    corners_b = center_b[:, None] + np.einsum("kij,kvj->kvi", rotation_b, _CORNERS * half_b[:, None])

    def onto_box(points, center, rotation, half):
        local = np.einsum("kji,kvj->kvi", rotation, points - center[:, None])
        return center[:, None] + np.einsum("kij,kvj->kvi", rotation, np.clip(local, -half[:, None], half[:, None]))

    on_b = onto_box(corners_a, center_b, rotation_b, half_b)
    on_a = onto_box(corners_b, center_a, rotation_a, half_a)
    ea, eb = corners_a[:, _EDGES], corners_b[:, _EDGES]  # (k, 12, 2, 3)
    seg_a, seg_b = _segment_closest(
        ea[:, :, None, 0], ea[:, :, None, 1], eb[:, None, :, 0], eb[:, None, :, 1]
    )  # (k, 12, 12, 3)
    candidates_a = np.concatenate([corners_a, on_a, seg_a.reshape(k, -1, 3)], axis=1)
    candidates_b = np.concatenate([on_b, corners_b, seg_b.reshape(k, -1, 3)], axis=1)
    distances = np.linalg.norm(candidates_a - candidates_b, axis=2)
    nearest = distances.argmin(axis=1)
    point_a, point_b = candidates_a[rows, nearest], candidates_b[rows, nearest]
    direction, _ = _checks.unit_vectors(point_a - point_b)

    inside = separation <= 0
    if np.any(inside):
        axis = axes[rows, best_axis] * -np.sign(np.where(along[rows, best_axis] == 0, 1.0, along[rows, best_axis]))[:, None]
        support_a = center_a - np.einsum("kij,kj->ki", rotation_a, half_a * np.sign(np.einsum("kji,kj->ki", rotation_a, axis)))
        support_b = center_b + np.einsum("kij,kj->ki", rotation_b, half_b * np.sign(np.einsum("kji,kj->ki", rotation_b, axis)))
        middle = 0.5 * (support_a + support_b)
        point_a = np.where(inside[:, None], middle, point_a)
        point_b = np.where(inside[:, None], middle, point_b)
        direction = np.where(inside[:, None], axis, direction)
    distance = np.where(inside, separation, distances[rows, nearest])
    return distance, point_a, point_b, direction


def approach_directions(part: Part, points, normals, faces=None):
    """Approach directions of clamps at contacts, and their distances to the nearest free edge.

    The approach is the direction from the nearest free-edge point to the contact, projected
    into the tangent plane. Where that is undefined (a contact on the edge, or an edge straight
    above it), the direction from the contact to its face centroid (or, without faces, to the
    part's centre of mass) projected into the tangent plane is used instead.

    Parameters
    ----------
    part : Part
    points : (..., 3) float
        Contacts on the part.
    normals : (..., 3) float
        Surface normals at the contacts.
    faces : (...) int, optional
        Faces of the contacts.

    Returns
    -------
    approach : (..., 3) float
        Unit vectors orthogonal to the normals.
    edge_distance : (...) float
        Distance to the nearest free edge, m (``inf`` on a closed surface).

    Examples
    --------
    >>> import trimesh, graspopt as go
    >>> plate = trimesh.Trimesh([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> a, d = go.constraints.approach_directions(go.Part(plate), [[1.0, 0.1, 0.0]], [[0.0, 0.0, 1.0]])
    >>> a.round(6), d.round(6)
    (array([[0., 1., 0.]]), array([0.1]))
    """
    points = np.asarray(points, dtype=float)
    normals, _ = _checks.unit_vectors(np.broadcast_to(np.asarray(normals, dtype=float), points.shape))
    distance, direction = part.edge_distance(points, return_direction=True)

    def tangent(v):
        return _checks.unit_vectors(v - (v * normals).sum(axis=-1, keepdims=True) * normals)

    approach, size = tangent(direction)
    bad = size < 1e-9
    if np.any(bad):
        target = part.center_mass if faces is None else part.face_centroids[np.asarray(faces)]
        fallback, fsize = tangent(np.broadcast_to(target, points.shape) - points)
        axis = np.eye(3)[np.argmin(np.abs(normals), axis=-1)]
        last, _ = tangent(axis)
        fallback = np.where((fsize < 1e-9)[..., None], last, fallback)
        approach = np.where(bad[..., None], fallback, approach)
    return approach, distance


# -- the constraints --------------------------------------------------------------------------
def _as_obstacles(obstacles):
    if obstacles is None:
        return ()
    if isinstance(obstacles, trimesh.Trimesh):
        obstacles = (obstacles,)
    out = []
    for i, mesh in enumerate(obstacles):
        if not isinstance(mesh, trimesh.Trimesh):
            raise ValueError(f"obstacles[{i}]: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        if len(mesh.faces) == 0:
            raise ValueError(f"obstacles[{i}]: the mesh has no faces")
        out.append(mesh)
    return tuple(out)


def _as_keep_out(keep_out):
    if keep_out is None:
        return (), np.zeros(0, dtype=np.int64)
    if isinstance(keep_out, _REGIONS):
        keep_out = (keep_out,)
    regions, faces = [], []
    items = list(keep_out)
    if items and all(np.isscalar(x) for x in items):  # a bare list of face indices
        items = [items]
    for i, item in enumerate(items):
        if isinstance(item, _REGIONS):
            regions.append(item)
            continue
        try:
            array = np.asarray(item)
        except (TypeError, ValueError):
            array = np.zeros(0, dtype=object)
        if array.ndim != 1 or not np.issubdtype(array.dtype, np.integer):
            raise ValueError(
                f"keep_out[{i}]: expected a BoxRegion, a SphereRegion or a 1-d array of face indices, "
                f"got {type(item).__name__}"
            )
        if np.any(array < 0):
            raise ValueError(f"keep_out[{i}]: face indices must be >= 0")
        faces.append(array.astype(np.int64))
    face_set = np.unique(np.concatenate(faces)) if faces else np.zeros(0, dtype=np.int64)
    return tuple(regions), face_set


#: Verdicts a cache keeps before it starts over (bounds memory in long optimiser runs over
#: surface points, whose contacts rarely repeat).
MAX_CACHED_VERDICTS = 200_000


class _BoundedCache(dict):
    """A dict that empties itself when it reaches :data:`MAX_CACHED_VERDICTS` entries."""

    def __setitem__(self, key, value):
        if len(self) >= MAX_CACHED_VERDICTS:
            self.clear()
        super().__setitem__(key, value)


class _PartState:
    """Per-(constraints, part) caches: fcl verdicts per contact and per contact pair."""

    def __init__(self, part):
        self.part_object = _part_object(part)
        self.contacts = _BoundedCache()  # contact key -> first violation kind index, or -1 when clear
        self.pairs = _BoundedCache()  # (key, key) -> clear?


class Constraints:
    """Collision, reachability, workspace and keep-out constraints for clamp grasps.

    Parameters
    ----------
    clamp : ClampModel, optional
        The clamp used at every contact (default ``ClampModel()``).
    obstacles : sequence of trimesh.Trimesh
        Meshes of the cell (a table, a robot base) in the part's frame, m.
    keep_out : sequence of BoxRegion, SphereRegion or (k,) int face arrays
        Where no clamp may go: a contact on one of the faces or inside one of the regions is
        a violation.
    workspace : BoxRegion or SphereRegion, optional
        Region that must contain every clamp's mount. A sphere is a robot's reach about its
        base (the centre): the straight link from the base to the mount must then also be
        clear of the part and the obstacles.
    min_clearance : float
        Smallest allowed clearance (m) between a clamp's arms and body and the sheet, between
        clamps, between clamps and obstacles, and of the link.
    link_radius : float
        Radius of the capsule modelling the robot link to a sphere workspace's base, m.

    Notes
    -----
    The configuration is read-only after construction (fcl verdicts are cached per part, so
    a changed setting would otherwise give stale answers): setting ``clamp``,
    ``min_clearance`` or any other attribute raises ``AttributeError``. Build a new
    ``Constraints`` for other settings.

    Examples
    --------
    >>> import trimesh, graspopt as go
    >>> sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> part = go.Part(sheet, thickness=0.002)
    >>> cons = go.Constraints(clamp=go.ClampModel(throat_depth=0.1))
    >>> grasp = go.Grasp([[0.5, 0.05, 0], [0.95, 0.5, 0], [0.5, 0.5, 0]], [[0, 0, 1]] * 3)
    >>> report = cons.check(part, grasp)
    >>> report.ok, [(v.clamp, v.kind) for v in report.violations]   # out of reach: its body lands on the sheet
    (False, [(2, 'reach'), (2, 'collision_part')])
    >>> cons.feasible(part, go.Grasp([[[0.5, 0.05, 0], [0.95, 0.5, 0]]], [[[0, 0, 1]] * 2]))
    array([ True])
    """

    def __init__(self, clamp=None, obstacles=(), keep_out=(), workspace=None, min_clearance=0.0, link_radius=0.02):
        if clamp is None:
            clamp = ClampModel()
        if not isinstance(clamp, ClampModel):
            raise ValueError(f"clamp: expected a graspopt.ClampModel, got {type(clamp).__name__}")
        if workspace is not None and not isinstance(workspace, _REGIONS):
            raise ValueError(f"workspace: expected a BoxRegion, a SphereRegion or None, got {type(workspace).__name__}")
        min_clearance = _checks.nonnegative("min_clearance", min_clearance)
        self.clamp = clamp
        self.obstacles = _as_obstacles(obstacles)
        self.keep_out_regions, self.keep_out_faces = _as_keep_out(keep_out)
        self.workspace = workspace
        self.min_clearance = min_clearance
        self.link_radius = _checks.positive("link_radius", link_radius)
        self.keep_out_faces.setflags(write=False)
        self._reset_caches()

    def _reset_caches(self):
        self._states = weakref.WeakKeyDictionary()
        self._obstacle_objects = None

    def __setattr__(self, name, value):
        if not name.startswith("_") and "_states" in self.__dict__:
            raise AttributeError(
                f"Constraints.{name} is read-only: cached collision verdicts depend on it; "
                "build a new Constraints with the new setting"
            )
        object.__setattr__(self, name, value)

    def __delattr__(self, name):
        raise AttributeError(f"Constraints.{name} cannot be deleted: the configuration is read-only")

    # fcl objects cannot be pickled: workers rebuild them lazily.
    def __getstate__(self):
        state = dict(self.__dict__)
        del state["_states"], state["_obstacle_objects"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.keep_out_faces.setflags(write=False)
        self._reset_caches()

    def __repr__(self):
        return (
            f"<Constraints {self.clamp.name} throat={self.clamp.throat_depth:g} m, "
            f"{len(self.obstacles)} obstacles, {len(self.keep_out_regions)} keep-out regions, "
            f"{len(self.keep_out_faces)} keep-out faces, workspace={type(self.workspace).__name__}, "
            f"min_clearance={self.min_clearance:g} m>"
        )

    # -- plumbing ---------------------------------------------------------------------------
    def _state(self, part) -> _PartState:
        state = self._states.get(part)
        if state is None:
            state = _PartState(part)
            self._states[part] = state
        return state

    def _obstacles_fcl(self):
        if self._obstacle_objects is None:
            self._obstacle_objects = [_mesh_object(mesh) for mesh in self.obstacles]
        return self._obstacle_objects

    def _validate(self, part, grasp, batched):
        if not isinstance(part, Part):
            raise ValueError(f"part: expected a graspopt.Part, got {type(part).__name__}")
        if not isinstance(grasp, Grasp):
            raise ValueError(f"grasps: expected a graspopt.Grasp, got {type(grasp).__name__}")
        if grasp.dim != 3:
            raise ValueError(f"grasps: clamp constraints need 3D contacts, got {grasp.dim}D")
        if not batched and grasp.batch_shape:
            raise ValueError(
                f"grasp: expected a single grasp (points (n, 3)), got batch shape {grasp.batch_shape}; "
                "use feasible() for batches"
            )
        if len(self.keep_out_faces) and self.keep_out_faces.max() >= len(part.mesh.faces):
            raise ValueError(f"keep_out: face index {self.keep_out_faces.max()} is out of range for this part")

    def _contact_faces(self, part, grasp_faces, points):
        """(k,) faces of contacts: the grasp's own; else the nearest faces when keep-out faces need them."""
        if grasp_faces is not None:
            return grasp_faces.reshape(-1)
        if len(self.keep_out_faces) == 0:
            return None
        _, _, faces = trimesh.proximity.closest_point(part.mesh, points)
        return np.asarray(faces, dtype=np.int64)

    def _contact_frames(self, part, points, normals, faces):
        """Vectorised per-contact quantities: transforms, edge distance, reach/keep-out/workspace margins."""
        approach, distance = approach_directions(part, points, normals, faces)
        transforms = self.clamp.pose(points, normals, approach)
        reach = self.clamp.throat_depth - distance
        keep_out = np.full(len(points), np.inf)
        for region in self.keep_out_regions:
            keep_out = np.minimum(keep_out, region.signed_distance(points))
        on_keep_out_face = np.zeros(len(points), bool) if faces is None else np.isin(faces, self.keep_out_faces)
        mounts = transforms[:, :3, :3] @ self.clamp.mount + points
        workspace = np.full(len(points), np.inf) if self.workspace is None else -self.workspace.signed_distance(mounts)
        return transforms, distance, reach, keep_out, on_keep_out_face, workspace, mounts

    def _link(self, mount):
        """The capsule from the workspace's base to ``mount``, or None."""
        if not isinstance(self.workspace, SphereRegion):
            return None
        axis = mount - self.workspace.center
        length = float(np.linalg.norm(axis))
        if length < 1e-12:
            return None
        z = axis / length
        x = np.cross(z, np.eye(3)[np.argmin(np.abs(z))])
        x /= np.linalg.norm(x)
        rotation = np.column_stack([x, np.cross(z, x), z])
        return fcl.CollisionObject(
            fcl.Capsule(self.link_radius, length), fcl.Transform(rotation, self.workspace.center + 0.5 * axis)
        )

    def _contact_verdict(self, state, thickness, transform, distance):
        """Index of the first failing fcl check of one clamp (-1 when clear)."""
        rotation, point = transform[:3, :3], transform[:3, 3]
        c = self.min_clearance
        part_threshold = c + 0.5 * thickness
        centers, half = self.clamp.swept_boxes(distance + 0.5 * self.clamp.pad_size, thickness)
        world = centers @ rotation.T + point
        static_centers, static_half = self.clamp.boxes(thickness)
        static_world = static_centers @ rotation.T + point
        for k in np.flatnonzero(~_PADS):
            if not _clear(state.part_object, half[k], rotation, world[k], part_threshold):
                static_ok = _clear(state.part_object, static_half[k], rotation, static_world[k], part_threshold)
                return VIOLATION_KINDS.index("approach" if static_ok else "collision_part")
        for obstacle in self._obstacles_fcl():
            for k in range(len(CLAMP_BOXES)):
                if not _clear(obstacle, half[k], rotation, world[k], c):
                    static_ok = _clear(obstacle, static_half[k], rotation, static_world[k], c)
                    return VIOLATION_KINDS.index("approach" if static_ok else "collision_obstacle")
        link = self._link(transform[:3, :3] @ self.clamp.mount + point)
        if link is not None:
            for other, threshold in [(state.part_object, part_threshold)] + [(o, c) for o in self._obstacles_fcl()]:
                if _signed_distance(other, link)[0] < threshold:
                    return VIOLATION_KINDS.index("workspace")
        return -1

    def _pairs_clear(self, transforms, pairs, thickness):
        """(k,) bool: clamp pairs (index pairs into transforms) at least min_clearance apart.

        Box pairs whose bounding spheres are farther apart than min_clearance are skipped; the
        rest are measured exactly, vectorised, by :func:`box_pair_distance`.
        """
        centers, half = self.clamp.boxes(thickness)
        radius = np.linalg.norm(half, axis=1)
        c = self.min_clearance
        rot = transforms[:, :3, :3]
        world = np.einsum("kij,bj->kbi", rot, centers) + transforms[:, None, :3, 3]  # (u, 5, 3)
        a, b = pairs[:, 0], pairs[:, 1]
        gap = np.linalg.norm(world[a][:, :, None] - world[b][:, None, :], axis=-1)  # (k, 5, 5)
        pair, i, j = np.nonzero(gap < radius[:, None] + radius[None, :] + c)
        distance = box_pair_distance(world[a[pair], i], rot[a[pair]], half[i], world[b[pair], j], rot[b[pair]], half[j])[0]
        clear = np.ones(len(pairs), dtype=bool)
        clear[pair[distance < c]] = False
        return clear

    # -- public -----------------------------------------------------------------------------
    def contact_feasible(self, part, faces, barycentric=None) -> np.ndarray:
        """Which single contacts pass the checks that need no collision query.

        Reach, keep-out (faces and regions) and workspace, vectorised over contacts. These
        are necessary conditions: a contact failing them is in no feasible grasp, so a search
        may draw from the others without changing which grasps it accepts.

        Parameters
        ----------
        part : Part
        faces : (k,) int
            Faces of the contacts.
        barycentric : (k, 3) float, optional
            Default: the face centroids.

        Returns
        -------
        ok : (k,) bool

        Examples
        --------
        >>> import graspopt as go
        >>> part = go.load_problem("tube").part
        >>> ok = go.Constraints().contact_feasible(part, range(len(part.mesh.faces)))
        >>> bool(0 < ok.sum() < len(ok))      # only faces within the throat depth of the two ends
        True
        """
        if not isinstance(part, Part):
            raise ValueError(f"part: expected a graspopt.Part, got {type(part).__name__}")
        faces = np.asarray(faces, dtype=np.int64).reshape(-1)
        if np.any((faces < 0) | (faces >= len(part.mesh.faces))):
            raise ValueError(f"faces: indices must lie in [0, {len(part.mesh.faces)})")
        if barycentric is None:
            points = part.face_centroids[faces]
        else:
            points = part.point_at(faces, np.asarray(barycentric, dtype=float).reshape(-1, 3))
        normals = part.face_normals[faces]
        _, _, reach, keep_out, on_face, workspace, _ = self._contact_frames(part, points, normals, faces)
        return (reach >= 0) & (keep_out > 0) & ~on_face & (workspace >= 0)

    def feasible(self, part, grasps, return_kinds=False):
        """Which grasps of a batch satisfy every constraint.

        Reach, keep-out and workspace are evaluated vectorised over all contacts first; fcl
        runs only for the contacts of the surviving grasps, once per distinct contact (the
        verdicts are cached per part across calls, so repeated candidates cost nothing), then
        for the clamp pairs whose bounding spheres overlap, once per distinct pair.

        ``feasible(part, grasps)[i] == check(part, grasps[i]).ok`` for every i.

        Parameters
        ----------
        part : Part
        grasps : Grasp
            A batch with points ``(m, n, 3)`` (any leading batch shape, or a single grasp),
            e.g. ``part.grasp(faces)`` with faces ``(m, n)``.
        return_kinds : bool
            Also return, per grasp, the kind of the first failed check found (in the order
            of :data:`VIOLATION_KINDS`, ``""`` when feasible), for acceptance reports.

        Returns
        -------
        ok : (m,) bool
            Shaped like the grasps' batch shape.
        kinds : (m,) str, optional
        """
        self._validate(part, grasps, batched=True)
        batch, n = grasps.batch_shape, grasps.n_contacts
        m = int(np.prod(batch))
        rows = np.concatenate([grasps.points.reshape(-1, 3), grasps.normals.reshape(-1, 3)], axis=1)
        unique, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(m, n)
        points, normals = unique[:, :3], unique[:, 3:]
        faces = None if grasps.faces is None else grasps.faces.reshape(-1)[first]
        faces = self._contact_faces(part, faces, points)
        transforms, distance, reach, keep_out, on_face, workspace, _ = self._contact_frames(part, points, normals, faces)

        code = np.full(len(unique), -1)
        code[workspace < 0] = VIOLATION_KINDS.index("workspace")
        code[(keep_out <= 0) | on_face] = VIOLATION_KINDS.index("keep_out")
        code[reach < 0] = VIOLATION_KINDS.index("reach")

        state = self._state(part)
        grasp_code = _first_code(code[inverse])
        needed = np.unique(inverse[grasp_code < 0])
        keys = [unique[i].tobytes() for i in range(len(unique))]
        for i in needed:
            verdict = state.contacts.get(keys[i])
            if verdict is None:
                verdict = self._contact_verdict(state, part.thickness, transforms[i], distance[i])
                state.contacts[keys[i]] = verdict
            code[i] = verdict
        grasp_code = _first_code(code[inverse])

        alive = np.flatnonzero(grasp_code < 0)
        if len(alive) and n > 1:
            sphere_local, sphere_radius = self.clamp.bounding_sphere(part.thickness)
            spheres = transforms[:, :3, :3] @ sphere_local + transforms[:, :3, 3]
            index_pairs = np.array(list(combinations(range(n), 2)))
            a, b = inverse[alive][:, index_pairs[:, 0]], inverse[alive][:, index_pairs[:, 1]]
            near = np.linalg.norm(spheres[a] - spheres[b], axis=-1) < 2.0 * sphere_radius + self.min_clearance
            if near.any():
                near_pairs = np.stack([np.minimum(a, b)[near], np.maximum(a, b)[near]], axis=1)
                candidate, which = np.unique(near_pairs, axis=0, return_inverse=True)
                verdicts = np.array([state.pairs.get((keys[i], keys[j]), -1) for i, j in candidate], dtype=int)
                todo = np.flatnonzero(verdicts < 0)
                if len(todo):
                    verdicts[todo] = self._pairs_clear(transforms, candidate[todo], part.thickness)
                    for k in todo:
                        i, j = candidate[k]
                        state.pairs[(keys[i], keys[j])] = int(verdicts[k])
                blocked = alive[np.nonzero(near)[0][verdicts[which.reshape(-1)] == 0]]
                grasp_code[blocked] = VIOLATION_KINDS.index("collision_clamp")
        ok = (grasp_code < 0).reshape(batch)
        if not return_kinds:
            return ok
        names = np.array(("",) + VIOLATION_KINDS, dtype=object)
        return ok, names[grasp_code + 1].reshape(batch)

    def clearances(self, part, grasp) -> Clearances:
        """Per-clamp signed clearances and nearest points of one grasp (exact fcl distances).

        For a continuous optimiser: the part clearance is over the arms and body in the pose
        (the pads touch the sheet by design), the obstacle clearance over all boxes.

        Parameters
        ----------
        part : Part
        grasp : Grasp
            A single grasp, points ``(n, 3)``.

        Returns
        -------
        Clearances
        """
        self._validate(part, grasp, batched=False)
        faces = self._contact_faces(part, grasp.faces, grasp.points)
        transforms = self._contact_frames(part, grasp.points, grasp.normals, faces)[0]
        return self._clearances(part, transforms)

    def _clamp_objects(self, transform, thickness):
        centers, half = self.clamp.boxes(thickness)
        rotation = transform[:3, :3]
        world = centers @ rotation.T + transform[:3, 3]
        return [_box_object(h, rotation, w) for h, w in zip(half, world)]

    def _clearances(self, part, transforms):
        n = len(transforms)
        state = self._state(part)
        half_t = 0.5 * part.thickness
        objects = [self._clamp_objects(t, part.thickness) for t in transforms]
        best = [(np.inf, np.zeros(3), np.zeros(3), np.zeros(3)) for _ in range(n)]

        def keep(i, value):
            if value[0] < best[i][0]:
                best[i] = value

        part_clear = np.full(n, np.inf)
        obstacle_clear = np.full(n, np.inf)
        clamp_clear = np.full((n, n), np.inf)
        for i, boxes in enumerate(objects):
            for k in np.flatnonzero(~_PADS):
                d, p_obj, p_other, direction = _signed_distance(state.part_object, boxes[k])
                part_clear[i] = min(part_clear[i], d - half_t)
                keep(i, (d - half_t, p_obj, p_other, direction))
            for obstacle in self._obstacles_fcl():
                for box in boxes:
                    value = _signed_distance(obstacle, box)
                    obstacle_clear[i] = min(obstacle_clear[i], value[0])
                    keep(i, value)
        if n > 1:
            centers, half = self.clamp.boxes(part.thickness)
            rot = transforms[:, :3, :3]
            world = np.einsum("kij,bj->kbi", rot, centers) + transforms[:, None, :3, 3]
            pairs = np.array(list(combinations(range(n), 2)))
            ia, ib = np.repeat(pairs, 25, axis=0).T
            ka, kb = np.tile(np.repeat(np.arange(5), 5), len(pairs)), np.tile(np.arange(5), 5 * len(pairs))
            d, p_a, p_b, direction = box_pair_distance(world[ia, ka], rot[ia], half[ka], world[ib, kb], rot[ib], half[kb])
            for q, (i, j) in enumerate(pairs):
                block = slice(25 * q, 25 * (q + 1))
                r = 25 * q + int(np.argmin(d[block]))
                clamp_clear[i, j] = clamp_clear[j, i] = d[r]
                keep(i, (d[r], p_a[r], p_b[r], direction[r]))
                keep(j, (d[r], p_b[r], p_a[r], -direction[r]))
        minimum = np.array([b[0] for b in best])
        nearest = np.array([[b[1], b[2]] for b in best]).reshape(n, 2, 3)
        direction = np.array([b[3] for b in best]).reshape(n, 3)
        return Clearances(part_clear, obstacle_clear, clamp_clear, minimum, nearest, direction)

    def check(self, part, grasp) -> Feasibility:
        """Every violation of one grasp, with measured clearances.

        Parameters
        ----------
        part : Part
        grasp : Grasp
            A single grasp, points ``(n, 3)``.

        Returns
        -------
        Feasibility
        """
        self._validate(part, grasp, batched=False)
        n = grasp.n_contacts
        faces = self._contact_faces(part, grasp.faces, grasp.points)
        transforms, distance, reach, keep_out, on_face, workspace, mounts = self._contact_frames(
            part, grasp.points, grasp.normals, faces
        )
        state = self._state(part)
        thickness = part.thickness
        half_t = 0.5 * thickness
        c = self.min_clearance
        clear = self._clearances(part, transforms)
        violations = []
        for i in range(n):
            if reach[i] < 0:
                violations.append(Violation(i, "reach", float(reach[i])))
            if on_face[i]:
                violations.append(Violation(i, "keep_out", float("nan")))
            if keep_out[i] <= 0:
                violations.append(Violation(i, "keep_out", float(keep_out[i])))
            if workspace[i] < 0:
                violations.append(Violation(i, "workspace", float(workspace[i])))
            link = self._link(mounts[i])
            if link is not None:
                link_clear = min(
                    [_signed_distance(state.part_object, link)[0] - half_t]
                    + [_signed_distance(o, link)[0] for o in self._obstacles_fcl()]
                )
                if link_clear < c:
                    violations.append(Violation(i, "workspace", float(link_clear)))
            rotation, point = transforms[i, :3, :3], transforms[i, :3, 3]
            centers, half = self.clamp.swept_boxes(distance[i] + 0.5 * self.clamp.pad_size, thickness)
            swept = [_box_object(h, rotation, w) for h, w in zip(half, centers @ rotation.T + point)]
            if clear.part[i] < c:
                violations.append(Violation(i, "collision_part", float(clear.part[i])))
            else:
                swept_clear = min(_signed_distance(state.part_object, swept[k])[0] for k in np.flatnonzero(~_PADS))
                if swept_clear - half_t < c:
                    violations.append(Violation(i, "approach", float(swept_clear - half_t)))
            static = self._clamp_objects(transforms[i], thickness)
            for o, obstacle in enumerate(self._obstacles_fcl()):
                static_clear = min(_signed_distance(obstacle, box)[0] for box in static)
                if static_clear < c:
                    violations.append(Violation(i, "collision_obstacle", float(static_clear), o))
                    continue
                swept_clear = min(_signed_distance(obstacle, box)[0] for box in swept)
                if swept_clear < c:
                    violations.append(Violation(i, "approach", float(swept_clear), o))
        for i, j in combinations(range(n), 2):
            if clear.clamps[i, j] < c:
                violations.append(Violation(i, "collision_clamp", float(clear.clamps[i, j]), j))
        per_clamp = np.minimum(np.minimum(clear.part, clear.obstacles), clear.clamps.min(axis=1))
        return Feasibility(not violations, tuple(violations), per_clamp, float(per_clamp.min()))


def _first_code(codes):
    """(m,) first violation index over each grasp's contacts (the smallest code), -1 when clear."""
    shifted = np.where(codes < 0, len(VIOLATION_KINDS), codes)
    first = shifted.min(axis=1)
    return np.where(first == len(VIOLATION_KINDS), -1, first)
