"""Grasps: contact points, normals, contact model, friction cones and wrenches.

A :class:`Grasp` holds ``n`` contacts in 2D or 3D, optionally with a leading batch shape, so
that ``m`` grasps of ``n`` clamps are one object with ``points`` of shape ``(m, n, 3)`` and
every measure evaluates them together.

Contact models
--------------
``"clamp"``
    Coupled contact (Definition 1 of the paper): two jaws at the same point pushing along
    ``+normal`` and ``-normal``, each with a Coulomb cone. The sign of ``normal`` is
    irrelevant.
``"point"``
    A single frictional point contact pushing along ``normal`` (the inward surface normal),
    for planar and finger grasps.

Conventions (see ``DESIGN.md``): primitive forces are unit vectors on the boundary of the
discretised cone, ``cone_edges`` per jaw; the cone's orientation is fixed by the coordinate
axis least aligned with the normal. The wrench of a force ``f`` at ``p`` is
``(f, (p - center) x f / L)`` with ``L`` the torque scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from ._checks import GraspoptError

__all__ = [
    "Grasp",
    "ContactModel",
    "DEFAULT_CONTACT",
    "CONTACT_MODELS",
    "MAX_CONE_EDGES",
    "MU_MIN",
    "MU_MAX",
    "cone_forces",
    "skew",
]

CONTACT_MODELS = ("clamp", "point")

#: Most primitive forces per friction cone: past a few dozen the discretised cone is the
#: exact cone to better than 1e-3, and the wrench sets (and memory) grow linearly with it.
MAX_CONE_EDGES = 1024

#: Friction range: ``mu = 0`` (frictionless) or ``MU_MIN <= mu <= MU_MAX`` (1e-3 to 1000);
#: see :data:`graspopt._checks.MU_MIN` for the measurements behind the bounds.
MU_MIN, MU_MAX = _checks.MU_MIN, _checks.MU_MAX


@dataclass(frozen=True)
class ContactModel:
    """How the contacts of a grasp touch the part: the model, its friction and its cone.

    Parameters
    ----------
    contact : {"clamp", "point"}
        ``"clamp"``: two jaws at one point pushing along ``+normal`` and ``-normal``
        (Definition 1 of the paper); ``"point"``: one frictional point contact.
    mu : float
        Coulomb friction coefficient: 0 (frictionless, its own model: jaws push along their
        normals only) or in [:data:`MU_MIN`, :data:`MU_MAX`] = [1e-3, 1000]. The bounds are
        measured: inside them the clamp-force programs are exact to 1e-5 or better and
        :func:`graspopt.is_force_closure` agrees with LBW and the LP/hull tests; at
        mu = 1e-6 the programs lose the solution (closing forces 1e7 x the load), at 1e3
        the closing forces of a sliding load are 0.2 % off and at 1e4 twice too large.
        Real materials lie within 0.04 (PTFE) to about 3 (rubber pads).
    cone_edges : int
        Primitive forces per friction cone in 3D, 3 to :data:`MAX_CONE_EDGES`.

    Examples
    --------
    >>> ContactModel()
    ContactModel(contact='clamp', mu=0.5, cone_edges=8)
    >>> ContactModel(mu=0.3).kwargs()
    {'contact': 'clamp', 'mu': 0.3, 'cone_edges': 8}
    """

    contact: str = "clamp"
    mu: float = 0.5
    cone_edges: int = 8

    def __post_init__(self):
        if self.contact not in CONTACT_MODELS:
            raise GraspoptError(f"contact: expected one of {CONTACT_MODELS}, got {self.contact!r}")
        object.__setattr__(self, "mu", _checks.friction("mu", self.mu))
        object.__setattr__(self, "cone_edges", _checks.count("cone_edges", self.cone_edges, 3, MAX_CONE_EDGES))

    def kwargs(self) -> dict:
        """The model as keyword arguments of :class:`Grasp` and :meth:`graspopt.Part.grasp`."""
        return {"contact": self.contact, "mu": self.mu, "cone_edges": self.cone_edges}

    @classmethod
    def of(cls, target, contact=None, mu=None, cone_edges=None):
        """The part of a search target and its contact model; explicit arguments win.

        Parameters
        ----------
        target : Part, PlanarPart or Problem
            Anything with ``.part`` and a ``.contact`` ContactModel (a Problem) supplies
            both; otherwise the target is the part and the defaults apply.
        contact : str or ContactModel, optional
        mu : float, optional
        cone_edges : int, optional

        Returns
        -------
        part : Part or PlanarPart
        model : ContactModel
        """
        base = getattr(target, "contact", None)
        if isinstance(base, cls) and hasattr(target, "part"):
            target = target.part
        else:
            base = DEFAULT_CONTACT
        if isinstance(contact, cls):
            base, contact = contact, None
        return target, cls(
            base.contact if contact is None else contact,
            base.mu if mu is None else mu,
            base.cone_edges if cone_edges is None else cone_edges,
        )


#: The contact model used wherever none is given: clamps, mu = 0.5, 8 cone edges.
DEFAULT_CONTACT = ContactModel()



def skew(vectors: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrices.

    Parameters
    ----------
    vectors : (..., 3) float

    Returns
    -------
    matrices : (..., 3, 3) float
        ``skew(a) @ b == cross(a, b)``.

    Examples
    --------
    >>> skew([0.0, 0.0, 1.0]) @ [1.0, 0.0, 0.0]
    array([0., 1., 0.])
    """
    v = np.asarray(vectors, dtype=float)
    zero = np.zeros(v.shape[:-1])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2
    )


def cone_forces(normals, mu, cone_edges=8) -> np.ndarray:
    """Unit primitive forces on the boundary of discretised Coulomb cones.

    Parameters
    ----------
    normals : (..., d) float
        Unit normals (directions of the normal force), d in {2, 3}.
    mu : float
        Friction coefficient.
    cone_edges : int
        Edges per cone in 3D; 2D cones always have the two edges ``unit(n +- mu t)``.

    Returns
    -------
    forces : (..., s, d) float
        ``s = cone_edges`` in 3D, 2 in 2D.

    Examples
    --------
    >>> cone_forces([0.0, 1.0], mu=1.0).round(4)
    array([[-0.7071,  0.7071],
           [ 0.7071,  0.7071]])
    """
    mu = _checks.friction("mu", mu)
    n = np.asarray(normals, dtype=float)
    d = n.shape[-1]
    if d == 3:
        cone_edges = _checks.count("cone_edges", cone_edges, 3, MAX_CONE_EDGES)
    if d == 2:
        tangent = np.stack([-n[..., 1], n[..., 0]], axis=-1)
        edges = np.stack([n + mu * tangent, n - mu * tangent], axis=-2)
    else:
        axis = np.argmin(np.abs(n), axis=-1)
        basis = np.eye(3)[axis]
        t1 = np.cross(n, basis)
        t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
        t2 = np.cross(n, t1)
        theta = 2.0 * np.pi * np.arange(cone_edges) / cone_edges
        ring = np.cos(theta)[:, None] * t1[..., None, :] + np.sin(theta)[:, None] * t2[..., None, :]
        edges = n[..., None, :] + mu * ring
    return edges / np.linalg.norm(edges, axis=-1, keepdims=True)


def _check_scale(points):
    """Refuse contacts whose coordinates or spread leave the range the measures' arithmetic holds.

    See :data:`graspopt._checks.MAX_COORDINATE` and :data:`~graspopt._checks.MIN_SPREAD`:
    beyond them norms overflow or underflow, and closure and the measures would disagree.
    """
    if points.size == 0:
        return
    largest = float(np.abs(points).max())
    if largest > _checks.MAX_COORDINATE:
        raise GraspoptError(
            f"points: a coordinate of {largest:.3g} is beyond the limit of {_checks.MAX_COORDINATE:g} "
            "(graspopt._checks.MAX_COORDINATE); give the points in other units")
    spread = np.abs(points - points.mean(axis=-2, keepdims=True)).max(axis=(-2, -1))
    if np.any((spread > 0) & (spread < _checks.MIN_SPREAD)):
        tiny = float(spread[(spread > 0) & (spread < _checks.MIN_SPREAD)].ravel()[0])
        raise GraspoptError(
            f"points: the contacts are {tiny:.3g} apart, below the limit of {_checks.MIN_SPREAD:g} "
            "(graspopt._checks.MIN_SPREAD) where the measures' arithmetic underflows; give the points in other units")


class Grasp:
    """Contacts of a grasp (or of a batch of grasps) with their contact model.

    Parameters
    ----------
    points : (..., n, d) float
        Contact points, d in {2, 3}; a leading shape makes a batch of grasps.
    normals : (..., n, d) float
        Surface normals at the contacts (normalised here). For ``contact="point"`` the
        direction the finger pushes (inward).
    contact : {"clamp", "point"}
        Contact model.
    mu : float
        Coulomb friction coefficient: 0 or in [:data:`MU_MIN`, :data:`MU_MAX`] (see
        :class:`ContactModel`).
    cone_edges : int
        Primitive forces per friction cone (3D), 3 to :data:`MAX_CONE_EDGES`.
    center : (d,) float, optional
        Torque reference point; default the centroid of each grasp's contacts. Grasps made
        by :meth:`graspopt.Part.grasp` use the part's centre of mass.
    reference_points : (r, d) float, optional
        Points of the object's surface (its hull vertices) used for the ``"radius"`` torque
        scale; default the contacts themselves.
    faces : (..., n) int, optional
        Faces of the contacts when the grasp came from a part.
    barycentric : (..., n, 3) float, optional
        Barycentric coordinates of the contacts in ``faces``.

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3)
    >>> g.n_contacts, g.dim, g.primitive_wrenches().shape
    (3, 3, (48, 6))
    """

    def __init__(
        self,
        points,
        normals,
        contact=DEFAULT_CONTACT.contact,
        mu=DEFAULT_CONTACT.mu,
        cone_edges=DEFAULT_CONTACT.cone_edges,
        center=None,
        reference_points=None,
        faces=None,
        barycentric=None,
    ):
        points = _checks.finite_array("points", points)
        normals = _checks.finite_array("normals", normals)
        if points.ndim < 2 or points.shape[-1] not in (2, 3):
            raise GraspoptError(f"points: expected shape (..., n, d) with d in (2, 3), got {points.shape}")
        if normals.shape != points.shape:
            raise GraspoptError(f"normals: expected shape {points.shape} to match points, got {normals.shape}")
        if points.shape[-2] < 2:
            raise GraspoptError(f"points: a grasp needs at least 2 contacts, got {points.shape[-2]}")
        _check_scale(points)
        # divided by the largest component first, so that 1e308 neither overflows the norm
        # (which made the normal silently zero) nor 1e-200 underflows it
        largest = np.abs(normals).max(axis=-1, keepdims=True)
        extreme = (largest > 1e150) | ((largest < 1e-150) & (largest > 0))
        if np.any(extreme):  # only then: ordinary normals keep their exact rounding
            normals = normals / np.where(extreme, largest, 1.0)
        norm = np.linalg.norm(normals, axis=-1, keepdims=True)
        if np.any(largest < 1e-12):
            raise GraspoptError("normals: contains a zero-length normal")
        model = ContactModel(contact, mu, cone_edges)
        d = points.shape[-1]
        if center is not None:
            center = _checks.finite_array("center", center)
            if center.shape != (d,):
                raise GraspoptError(f"center: expected shape ({d},), got {center.shape}")
        if reference_points is not None:
            reference_points = _checks.finite_array("reference_points", reference_points)
            if reference_points.ndim != 2 or reference_points.shape[1] != d:
                raise GraspoptError(f"reference_points: expected shape (r, {d}), got {reference_points.shape}")
        if faces is not None:
            faces = _checks.index_array("faces", faces)
            if faces.shape != points.shape[:-1]:
                raise GraspoptError(f"faces: expected shape {points.shape[:-1]} (one per contact), got {faces.shape}")
        if barycentric is not None:
            barycentric = _checks.finite_array("barycentric", barycentric)
            if barycentric.shape != points.shape[:-1] + (3,):
                raise GraspoptError(
                    f"barycentric: expected shape {points.shape[:-1] + (3,)} (one triple per contact), "
                    f"got {barycentric.shape}"
                )
        self.points = points
        self.normals = normals / norm
        self.contact = model.contact
        self.mu = model.mu
        self.cone_edges = model.cone_edges
        self.center = center
        self.reference_points = reference_points
        self.faces = faces
        self.barycentric = barycentric

    # -- shape --------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return self.points.shape[-1]

    @property
    def n_contacts(self) -> int:
        """Number of contacts n per grasp."""
        return self.points.shape[-2]

    @property
    def batch_shape(self) -> tuple:
        """Leading batch shape (``()`` for a single grasp)."""
        return self.points.shape[:-2]

    @property
    def wrench_dim(self) -> int:
        """Dimension of the wrench space: 3 in 2D, 6 in 3D."""
        return 3 if self.dim == 2 else 6

    @property
    def jaws(self) -> int:
        """Forces per contact: 2 for a clamp, 1 for a point contact."""
        return 2 if self.contact == "clamp" else 1

    def __len__(self):
        if not self.batch_shape:
            raise TypeError("a single grasp has no len(); check .batch_shape")
        return self.batch_shape[0]

    def __getitem__(self, index):
        if not self.batch_shape:
            raise TypeError("a single grasp cannot be indexed; index a batch of grasps")
        return self.replace(
            points=self.points[index],
            normals=self.normals[index],
            faces=None if self.faces is None else self.faces[index],
            barycentric=None if self.barycentric is None else self.barycentric[index],
        )

    _FIELDS = ("points", "normals", "contact", "mu", "cone_edges", "center", "reference_points", "faces", "barycentric")

    @property
    def contact_model(self) -> ContactModel:
        """The grasp's :class:`ContactModel`."""
        return ContactModel(self.contact, self.mu, self.cone_edges)

    def replace(self, **changes) -> "Grasp":
        """A copy with some fields changed (validated as the constructor does).

        Parameters
        ----------
        **changes
            Any of ``points, normals, contact, mu, cone_edges, center, reference_points,
            faces, barycentric``. Changing the points drops ``faces``/``barycentric``
            unless they are given too, since they would no longer describe the points.

        Examples
        --------
        >>> g = Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3)
        >>> g.replace(mu=0.2).mu
        0.2
        """
        unknown = set(changes) - set(self._FIELDS)
        if unknown:
            raise GraspoptError(f"replace: unknown field(s) {sorted(unknown)}; expected some of {list(self._FIELDS)}")
        values = {name: getattr(self, name) for name in self._FIELDS}
        if "points" in changes:
            values["faces"] = values["barycentric"] = None
        values.update(changes)
        return Grasp(**values)

    def to_dict(self) -> dict:
        """The grasp as JSON-ready lists and numbers (``None`` fields left out).

        Examples
        --------
        >>> g = Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2, mu=0.3)
        >>> Grasp.from_dict(g.to_dict()).mu
        0.3
        """
        data = {}
        for name in self._FIELDS:
            value = getattr(self, name)
            if value is not None:
                data[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return data

    @classmethod
    def from_dict(cls, data, source="grasp") -> "Grasp":
        """A grasp from :meth:`to_dict` output (e.g. read from a plan JSON).

        Parameters
        ----------
        data : dict
            ``points`` and ``normals`` required; the other fields optional.
        source : str
            Named in error messages (a file name, or ``"grasp"``).

        Raises
        ------
        GraspoptError
            Not a dict, a missing or unknown key, or a bad value (the message names it).
        """
        if not isinstance(data, dict):
            raise GraspoptError(f"{source}: expected an object with 'points' and 'normals', got {type(data).__name__}")
        missing = [key for key in ("points", "normals") if key not in data]
        if missing:
            raise GraspoptError(f"{source}: missing {missing[0]!r}")
        unknown = set(data) - set(cls._FIELDS)
        if unknown:
            raise GraspoptError(f"{source}: unknown grasp field(s) {sorted(unknown)}; expected some of {list(cls._FIELDS)}")
        try:
            return cls(**data)
        except GraspoptError as error:
            raise GraspoptError(f"{source}: {error}") from None

    # -- reference frame ----------------------------------------------------------------
    def wrench_center(self, center=None) -> np.ndarray:
        """(..., d) float: the torque reference point of each grasp."""
        if center is not None:
            center = _checks.finite_array("center", center)
            if center.shape[-1:] != (self.dim,):
                raise GraspoptError(f"center: expected shape ({self.dim},), got {center.shape}")
            return np.broadcast_to(center, self.batch_shape + (self.dim,))
        if self.center is not None:
            return np.broadcast_to(self.center, self.batch_shape + (self.dim,))
        return self.points.mean(axis=-2)

    def torque_length(self, center=None, torque_scale="radius") -> np.ndarray:
        """(...) float: the length L dividing torques.

        ``"radius"`` is the largest distance from the centre to the object's surface
        (``reference_points``) or, without them, to the contacts: unit invariant. A number
        is used as given (``1.0`` is the paper's raw wrench).
        """
        if isinstance(torque_scale, str):
            if torque_scale != "radius":
                raise GraspoptError(f"torque_scale: expected 'radius' or a positive number, got {torque_scale!r}")
            c = self.wrench_center(center)
            if self.reference_points is not None:
                rel = self.reference_points - c[..., None, :]
            else:
                rel = self.points - c[..., None, :]
            # scaled by the largest component first: the squares of tiny or huge coordinates
            # neither underflow nor overflow (see graspopt._checks.MIN_SPREAD)
            # only for extreme scales: ordinary coordinates keep their exact rounding
            largest = np.abs(rel).max(axis=(-2, -1))
            unit = np.where((largest > 1e150) | ((largest < 1e-150) & (largest > 0)), largest, 1.0)
            length = unit * np.linalg.norm(rel / unit[..., None, None], axis=-1).max(axis=-1)
            return np.where(length > 0, length, 1.0)
        value = float(torque_scale)
        if not np.isfinite(value) or value <= 0:
            raise GraspoptError(f"torque_scale: expected 'radius' or a positive number, got {torque_scale!r}")
        return np.full(self.batch_shape, value)

    # -- forces and wrenches ------------------------------------------------------------
    def jaw_normals(self) -> np.ndarray:
        """(..., n, jaws, d) float: the normal direction of every jaw (``+n``, ``-n`` for clamps)."""
        if self.contact == "clamp":
            return np.stack([self.normals, -self.normals], axis=-2)
        return self.normals[..., None, :]

    def primitive_forces(self) -> np.ndarray:
        """(..., n, jaws, s, d) float: unit primitive forces of every jaw's friction cone."""
        return cone_forces(self.jaw_normals(), self.mu, self.cone_edges)

    def primitive_wrenches(self, center=None, torque_scale="radius") -> np.ndarray:
        """Wrenches of all primitive forces.

        Parameters
        ----------
        center : (d,) float, optional
            Torque reference; see :meth:`wrench_center`.
        torque_scale : "radius" or float
            See :meth:`torque_length`.

        Returns
        -------
        wrenches : (..., n * jaws * s, w) float
            ``w = 6`` in 3D (force, torque), 3 in 2D (fx, fy, tz).
        """
        forces = self.primitive_forces()
        c = self.wrench_center(center)
        length = self.torque_length(center, torque_scale)
        arm = (self.points - c[..., None, :]) / length[..., None, None]
        arm = arm[..., :, None, None, :]
        if self.dim == 3:
            torque = np.cross(np.broadcast_to(arm, forces.shape), forces)
        else:
            torque = (arm[..., 0] * forces[..., 1] - arm[..., 1] * forces[..., 0])[..., None]
        wrenches = np.concatenate([forces, torque], axis=-1)
        return wrenches.reshape(self.batch_shape + (-1, self.wrench_dim))

    def grasp_matrix(self, center=None, torque_scale="radius") -> np.ndarray:
        """The grasp matrix, one ``[I; skew(p - center) / L]`` block per contact.

        Returns
        -------
        G : (..., w, d * n) float
            ``w = 6`` in 3D, 3 in 2D.

        Examples
        --------
        >>> import graspopt as go
        >>> go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2).grasp_matrix(torque_scale=1.0).shape
        (6, 6)
        """
        c = self.wrench_center(center)
        length = self.torque_length(center, torque_scale)
        arm = (self.points - c[..., None, :]) / length[..., None, None]
        n, d = self.n_contacts, self.dim
        eye = np.broadcast_to(np.eye(d), self.batch_shape + (n, d, d))
        if d == 3:
            moment = skew(arm)
        else:
            moment = np.stack([-arm[..., 1], arm[..., 0]], axis=-1)[..., None, :]
        blocks = np.concatenate([eye, moment], axis=-2)  # (..., n, w, d)
        return np.moveaxis(blocks, -3, -2).reshape(self.batch_shape + (self.wrench_dim, n * d))

    def __repr__(self):
        batch = f" x {self.batch_shape}" if self.batch_shape else ""
        return f"<Grasp {self.n_contacts} {self.contact} contacts in {self.dim}D{batch}, mu={self.mu}>"
