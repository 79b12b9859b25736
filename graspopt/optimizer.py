"""Continuous grasp optimisation: clamps slide over the mesh to a local optimum of a measure.

:func:`optimize` is graspopt's own step beyond the paper's best-of-m sampling: it takes the
best feasible grasps of a random run as starts and moves every clamp continuously over the
surface, uphill in the quality measure (SDQM by default), while keeping the grasp feasible.

Parametrisation
    Each clamp is a (face, barycentric) pair. A step is a displacement in the tangent plane of
    the clamp's face; :class:`SurfaceWalker` carries it across shared edges into the
    neighbouring faces, unfolding the rest of the step into each new face's plane about the
    shared edge (a straight line in the unfolded strip, so lengths are kept), until the step is
    consumed. At a free edge (or the edge of a keep-out face) the walk stops on the edge.
    Nothing is ever re-projected onto the mesh from 3D.

Objective
    :func:`sdqm_gradient` gives SDQM and its analytic gradient with respect to the contacts,
    from the eigen-decomposition of the contact covariance. Other measures can be optimised
    once a gradient is registered with :func:`register_gradient`.

Constraints: a feasible-direction (gradient projection) method
    Every accepted iterate passes :meth:`graspopt.Constraints.feasible`, the exact check, so a
    start that is feasible stays feasible and the result never relies on a linearisation. The
    step direction is the measure's gradient projected, clamp by clamp, onto the cone of
    tangent directions that do not decrease any nearly active constraint margin (the free
    edges a clamp sits on, reach ``throat_depth - edge distance``, keep-out regions, and the
    fcl clearance of the clamp whose nearest points give the direction), which is Rosen's
    gradient projection; a step that fails the exact check or does not improve the measure is
    halved. Compared with penalties or an augmented Lagrangian this needs no multiplier or
    penalty tuning and cannot end in a slightly infeasible grasp; compared with SLSQP in local
    charts it needs no smooth constraint functions, which the clamp model (approach direction
    switching with the nearest edge, swept boxes) does not have.

    An infeasible start (a user's) is repaired first: its clamps out of reach head for their
    nearest free edge, those in a keep-out region out of it, and a step is taken when it reduces
    that violation or makes the grasp feasible.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .constraints import Constraints, clamp_pair_distance
from ._checks import GraspoptError
from .grasp import ContactModel, Grasp
from .part import Part
from .quality import MEASURES, evaluate
from . import _checks
from .search import SearchResult, sample

__all__ = [
    "SurfaceWalker",
    "walk",
    "sdqm_gradient",
    "GRADIENTS",
    "register_gradient",
    "optimize",
    "OptimizeOptions",
]

#: Relative size under which a principal deviation counts as zero (its gradient term is 0).
ZERO_DEVIATION = 1e-7
#: Relative gap under which two principal deviations count as equal (their weights are averaged).
TIED_DEVIATION = 1e-9

# -- walking on the mesh ----------------------------------------------------------------------


class SurfaceWalker:
    """Moves points over a triangle mesh by tangent steps, unfolding across shared edges.

    Local edge ``k`` of a face is the edge opposite its vertex ``k``. An edge shared by exactly
    two faces is crossed; a free edge, a non-manifold edge or an edge into a blocked face stops
    the walk on it.

    Parameters
    ----------
    part : Part
    blocked_faces : (k,) int, optional
        Faces a walk may not enter (e.g. keep-out faces).

    Examples
    --------
    >>> import trimesh, graspopt as go
    >>> plate = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> walker = go.optimizer.SurfaceWalker(go.Part(plate))
    >>> faces, bary, stopped, length = walker.walk([0], [[0.5, 0.25, 0.25]], [[-1.0, 1.0, 0.0]])
    >>> faces, walker.part.point_at(faces, bary).round(3), stopped, length.round(3)   # stops on x = 0
    (array([1]), array([[0.  , 0.75, 0.  ]]), array([ True]), array([0.707]))
    """

    def __init__(self, part, blocked_faces=()):
        if not isinstance(part, Part):
            raise GraspoptError(f"part: expected a graspopt.Part, got {type(part).__name__}")
        self.part = part
        faces = np.asarray(part.mesh.faces, dtype=np.int64)
        f = len(faces)
        self.blocked = np.zeros(f, dtype=bool)
        blocked_faces = np.asarray(blocked_faces, dtype=np.int64).reshape(-1)
        if np.any((blocked_faces < 0) | (blocked_faces >= f)):
            raise GraspoptError(f"blocked_faces: indices must lie in [0, {f})")
        self.blocked[blocked_faces] = True
        tri = part.triangles
        normals = part.face_normals
        # barycentric change per displacement: db_k = dual[f, k] . d for d in the face plane
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        gram = np.stack([np.stack([(e1 * e1).sum(1), (e1 * e2).sum(1)], -1),
                         np.stack([(e1 * e2).sum(1), (e2 * e2).sum(1)], -1)], -2)
        rows = np.linalg.solve(gram, np.stack([e1, e2], 1))  # (f, 2, 3)
        self.dual = np.concatenate([-(rows[:, :1] + rows[:, 1:]), rows], axis=1)
        self.dual_norm = np.linalg.norm(self.dual, axis=2)
        # edges: local k joins vertices (k+1)%3 and (k+2)%3
        ends_a, ends_c = faces[:, [1, 2, 0]], faces[:, [2, 0, 1]]
        keys = np.sort(np.stack([ends_a, ends_c], -1).reshape(-1, 2), axis=1)
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.reshape(-1)
        self.neighbor = np.full((f, 3), -1, dtype=np.int64)
        self.neighbor_edge = np.full((f, 3), -1, dtype=np.int64)
        shared = np.flatnonzero(counts[inverse] == 2)
        order = shared[np.argsort(inverse[shared], kind="stable")]
        first, second = order[0::2], order[1::2]
        for one, other in ((first, second), (second, first)):
            self.neighbor[one // 3, one % 3] = other // 3
            self.neighbor_edge[one // 3, one % 3] = other % 3
        # in-plane unit vectors: along each edge, and out of the face across it
        va, vc = tri[:, [1, 2, 0]], tri[:, [2, 0, 1]]
        self.along = _checks.unit_vectors(vc - va)[0]
        out = np.cross(self.along, normals[:, None, :])
        side = np.einsum("fki,fki->fk", out, va - tri)
        self.outward = np.where((side < 0)[..., None], -out, out)
        # where the two end vertices of edge k of f sit in the neighbour
        self.neighbor_slots = np.full((f, 3, 2), -1, dtype=np.int64)
        has = self.neighbor >= 0
        nb_faces = faces[np.where(has, self.neighbor, 0)]  # (f, 3, 3)
        for slot, ends in enumerate((ends_a, ends_c)):
            match = nb_faces == ends[..., None]
            self.neighbor_slots[..., slot] = np.where(has, match.argmax(-1), -1)
        self.barrier = ~has | self.blocked[np.where(has, self.neighbor, 0)]

    def tangent(self, faces, vectors):
        """(..., 3) float: vectors with their component along the faces' normals removed."""
        normals = self.part.face_normals[faces]
        return vectors - (vectors * normals).sum(-1, keepdims=True) * normals

    def barrier_cones(self, faces, barycentric, inset=0.0, tol=1e-9):
        """Outward normals of the barrier edges each point lies on (or within ``inset`` of).

        Returns
        -------
        normals : (..., 3, 3) float
            One row per local edge; a step ``s`` may not have ``s . normal > 0`` where ``mask``.
        mask : (..., 3) bool
        """
        faces = np.asarray(faces, dtype=np.int64)
        mask = (np.asarray(barycentric) <= inset * self.dual_norm[faces] + tol) & self.barrier[faces]
        return self.outward[faces], mask

    def walk(self, faces, barycentric, steps, inset=0.0, max_crossings=None, return_path=False):
        """Move points by tangent steps over the surface.

        Parameters
        ----------
        faces : (k,) int
        barycentric : (k, 3) float
        steps : (k, 3) float
            Displacements, m; their component along the start face's normal is dropped.
        inset : float
            Stop this far (m) short of a barrier edge instead of on it (a point already
            closer stays where it is).
        max_crossings : int, optional
            Edge crossings allowed per point (default: the number of faces); a walk that needs
            more stops where it is (``stopped`` True).
        return_path : bool
            Also return each walk's polyline (start, every edge crossing, end).

        Returns
        -------
        faces : (k,) int
        barycentric : (k, 3) float
            Non-negative, summing to one.
        stopped : (k,) bool
            True where the walk ended on a barrier edge before the step was consumed.
        length : (k,) float
            Distance walked along the surface, m (the step's length unless stopped).
        paths : list of (j, 3) float, optional
        """
        faces = np.array(faces, dtype=np.int64).reshape(-1)
        bary = np.array(barycentric, dtype=float).reshape(-1, 3)
        steps = np.asarray(steps, dtype=float).reshape(-1, 3)
        if not (len(faces) == len(bary) == len(steps)):
            raise GraspoptError(f"steps: expected {len(faces)} steps matching faces, got {len(steps)}")
        if np.any((faces < 0) | (faces >= len(self.neighbor))):
            raise GraspoptError(f"faces: indices must lie in [0, {len(self.neighbor)})")
        if not np.all(np.isfinite(steps)):
            raise GraspoptError("steps: contains NaN or infinite values")
        bary = np.clip(bary, 0.0, None)
        bary /= bary.sum(1, keepdims=True)
        d = self.tangent(faces, steps)
        stopped = np.zeros(len(faces), dtype=bool)
        length = np.zeros(len(faces))
        active = np.linalg.norm(d, axis=1) > 0
        max_crossings = len(self.neighbor) if max_crossings is None else int(max_crossings)
        paths = [[p] for p in self.part.point_at(faces, bary)] if return_path else None
        for _ in range(max_crossings + 1):
            idx = np.flatnonzero(active)
            if len(idx) == 0:
                break
            f, b, step = faces[idx], bary[idx], d[idx]
            norm = np.linalg.norm(step, axis=1)
            db = np.einsum("kvi,ki->kv", self.dual[f], step)
            leaving = db < -1e-12 * norm[:, None] * self.dual_norm[f]
            keep = inset * self.dual_norm[f] * self.barrier[f]  # barycentric height of the inset
            with np.errstate(divide="ignore", invalid="ignore"):
                t_edge = np.where(leaving, np.maximum(b - keep, 0.0) / np.where(leaving, -db, 1.0), np.inf)
            exit_edge = t_edge.argmin(1)
            t = np.minimum(t_edge[np.arange(len(idx)), exit_edge], 1.0)
            moved = b + t[:, None] * db
            inside = t >= 1.0
            rest = np.flatnonzero(~inside)
            moved[rest, exit_edge[rest]] = keep[rest, exit_edge[rest]]
            moved = np.clip(moved, 0.0, None)
            moved /= moved.sum(1, keepdims=True)
            length[idx] += t * norm
            bary[idx] = moved
            if return_path:
                for j, p in zip(idx, self.part.point_at(f, moved)):
                    paths[j].append(p)
            active[idx[inside]] = False
            if len(rest) == 0:
                continue
            i, k = idx[rest], exit_edge[rest]
            fi = faces[i]
            wall = self.barrier[fi, k]
            stopped[i[wall]] = True
            active[i[wall]] = False
            i, k, fi = i[~wall], k[~wall], fi[~wall]
            if len(i) == 0:
                continue
            remaining = (1.0 - t[rest][~wall])[:, None] * d[i]
            g, kg = self.neighbor[fi, k], self.neighbor_edge[fi, k]
            along = self.along[fi, k]
            unfolded = ((remaining * along).sum(1, keepdims=True) * along
                        - (remaining * self.outward[fi, k]).sum(1, keepdims=True) * self.outward[g, kg])
            new = np.zeros((len(i), 3))
            slots = self.neighbor_slots[fi, k]
            rows = np.arange(len(i))
            new[rows, slots[:, 0]] = bary[i, (k + 1) % 3]
            new[rows, slots[:, 1]] = bary[i, (k + 2) % 3]
            faces[i], bary[i], d[i] = g, new, unfolded
        stopped |= active
        if return_path:
            return faces, bary, stopped, length, [np.array(p) for p in paths]
        return faces, bary, stopped, length


_WALKERS: "weakref.WeakKeyDictionary[Part, dict]" = weakref.WeakKeyDictionary()


def _walker(part, blocked_faces=()) -> SurfaceWalker:
    key = tuple(np.unique(np.asarray(blocked_faces, dtype=np.int64)).tolist())
    cache = _WALKERS.setdefault(part, {})
    if key not in cache:
        cache[key] = SurfaceWalker(part, key)
    return cache[key]


def walk(part, faces, barycentric, steps, blocked_faces=()):
    """Move surface points by tangent steps (see :meth:`SurfaceWalker.walk`); the walker is cached per part.

    Parameters
    ----------
    part : Part
    faces : (k,) int
    barycentric : (k, 3) float
    steps : (k, 3) float
    blocked_faces : (j,) int, optional

    Returns
    -------
    faces : (k,) int
    barycentric : (k, 3) float
    stopped : (k,) bool
    length : (k,) float

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.load_problem("tube").part
    >>> faces, bary, stopped, length = go.optimizer.walk(part, [0], [[1/3, 1/3, 1/3]], [[0.0, 0.0, 0.0]])
    >>> bool(stopped[0]), float(length[0])
    (False, 0.0)
    """
    return _walker(part, blocked_faces).walk(faces, barycentric, steps)


# -- measure gradients ------------------------------------------------------------------------
def sdqm_gradient(points, lengths):
    """SDQM and its gradient with respect to the contact points.

    With the 1/n covariance ``C = sum_i c_i c_i^T / n`` of the centred contacts
    ``c_i = p_i - mean`` and its eigenpairs ``(lambda_k, v_k)``, each principal deviation has
    ``d sqrt(lambda_k) / d p_i = v_k (v_k . c_i) / (n sqrt(lambda_k))`` (the mean's dependence
    cancels since ``sum_i c_i = 0``). SDQM averages ``sqrt(lambda_k) / b_k`` with both sorted
    descending. Two degenerate cases:

    - a zero deviation (coplanar contacts: every flat sheet, every 3-contact grasp): all
      ``c_i`` are orthogonal to ``v_k``, the numerator vanishes with the denominator, and the
      term is set to 0. That is the exact derivative along every motion that keeps the
      deviation zero (all tangent motions on a flat sheet) and the minimal-norm element of the
      subdifferential otherwise. Deviations under ``ZERO_DEVIATION`` times the largest count
      as zero: below that, eigenvector rounding dominates the numerator.
    - tied deviations with different weights ``1 / b_k``: SDQM has a kink there and the
      eigenvectors of the tied space are arbitrary, so the tied terms get their mean weight,
      which makes the gradient basis independent (the mid-point of the one-sided gradients).

    Each term is bounded by ``1 / (b_k sqrt(n))`` however small ``lambda_k``, because
    ``(v_k . c_i)^2 <= n lambda_k``.

    Parameters
    ----------
    points : (..., n, d) float
        Contacts, d in {2, 3}.
    lengths : (d,) float
        Characteristic lengths, any order.

    Returns
    -------
    quality : (...) float
    gradient : (..., n, d) float

    Examples
    --------
    >>> q, g = sdqm_gradient([[0, 0], [1, 0], [0, 1], [1, 1]], [1, 1])
    >>> float(q), g.round(3).tolist()
    (0.5, [[-0.125, -0.125], [0.125, -0.125], [-0.125, 0.125], [0.125, 0.125]])
    """
    p = np.asarray(points, dtype=float)
    if p.ndim < 2 or p.shape[-1] not in (2, 3) or p.shape[-2] < 2:
        raise GraspoptError(f"points: expected shape (..., n, d) with n >= 2 and d in (2, 3), got {p.shape}")
    n, d = p.shape[-2], p.shape[-1]
    b = np.asarray(lengths, dtype=float)
    if b.shape != (d,) or not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise GraspoptError(f"lengths: expected {d} positive characteristic lengths, got {lengths!r}")
    weights = 1.0 / (d * np.sort(b)[::-1])
    centered = p - p.mean(-2, keepdims=True)
    covariance = np.einsum("...ni,...nj->...ij", centered, centered) / n
    eigenvalues, vectors = np.linalg.eigh(covariance)
    eigenvalues, vectors = eigenvalues[..., ::-1], vectors[..., ::-1]
    sigma = np.sqrt(np.clip(eigenvalues, 0.0, None))
    # tied deviations share the mean of their weights (clusters of consecutive equal sigmas)
    tied = np.abs(np.diff(sigma, axis=-1)) <= TIED_DEVIATION * sigma[..., :1]
    cluster = np.concatenate([np.zeros(sigma.shape[:-1] + (1,), int), np.cumsum(~tied, axis=-1)], axis=-1)
    same = cluster[..., :, None] == cluster[..., None, :]
    w = (same * weights).sum(-1) / same.sum(-1)
    zero = sigma <= ZERO_DEVIATION * sigma[..., :1]
    coefficient = np.where(zero, 0.0, w / (n * np.where(zero, 1.0, sigma)))
    projections = np.einsum("...ni,...ik->...nk", centered, vectors)
    gradient = np.einsum("...nk,...ik,...k->...ni", projections, vectors, coefficient)
    return (sigma * weights).sum(-1), gradient


#: Measures with a gradient: name -> ``function(points, lengths) -> (quality, gradient)``.
GRADIENTS: dict[str, Callable] = {"sdqm": sdqm_gradient}


def register_gradient(name, function):
    """Make a registered measure optimisable by :func:`optimize`.

    Parameters
    ----------
    name : str
        A name of :data:`graspopt.MEASURES` that depends on the contact points only.
    function : callable
        ``function(points (..., n, 3), lengths (3,)) -> (quality (...), gradient (..., n, 3))``.

    Examples
    --------
    >>> register_gradient("sdqm", sdqm_gradient)
    >>> sorted(GRADIENTS)
    ['sdqm']
    """
    key = str(name).lower()
    if key not in MEASURES:
        raise GraspoptError(f"name: {name!r} is not a registered measure (graspopt.MEASURES)")
    if not MEASURES[key].points_only:
        raise GraspoptError(f"name: {name!r} depends on more than the contact points; optimize moves points only")
    if not callable(function):
        raise GraspoptError("function: expected a callable (points, lengths) -> (quality, gradient)")
    GRADIENTS[key] = function


# -- feasible starts --------------------------------------------------------------------------
def _clamp_pair_clearances(constraints, part, faces, bary, cutoff):
    """Each clamp's clearance to its nearest other clamp, and the direction it grows along.

    Only pairs closer than ``cutoff`` are measured (exactly, by
    :func:`graspopt.constraints.clamp_pair_distance`); farther ones report ``inf``.

    faces : (s, n); bary : (s, n, 3) -> minimum (s, n), direction (s, n, 3).
    """
    s, n = faces.shape
    points = part.point_at(faces, bary).reshape(-1, 3)
    normals = part.face_normals[faces].reshape(-1, 3)
    transforms = constraints.clamp.poses(part, points, normals, faces.reshape(-1))[0].reshape(s, n, 4, 4)
    i, j = np.triu_indices(n, k=1)
    g, q = np.divmod(np.arange(s * len(i)), len(i))
    a, b = i[q], j[q]
    d, _, _, towards_a = clamp_pair_distance(constraints.clamp, transforms[g, a], transforms[g, b], part.thickness,
                                             cutoff=cutoff)
    grasp_of, clamp_of = np.concatenate([g, g]), np.concatenate([a, b])
    distance_of = np.concatenate([d, d])
    direction_of = np.concatenate([towards_a, -towards_a])
    key = grasp_of * n + clamp_of
    order = np.lexsort((distance_of, key))
    first = order[np.r_[True, key[order][1:] != key[order][:-1]]]
    minimum = np.full((s, n), np.inf)
    direction = np.zeros((s, n, 3))
    minimum[grasp_of[first], clamp_of[first]] = distance_of[first]
    direction[grasp_of[first], clamp_of[first]] = np.where(np.isfinite(distance_of[first])[:, None], direction_of[first], 0.0)
    return minimum, direction


def _project_cone(step, normals, mask):
    """Euclidean projection of tangent steps onto the cones ``{s : s . a_j <= 0 where mask_j}``.

    In a 2D tangent plane the projection onto a polyhedral cone is the step itself, its
    projection onto one constraint's boundary line, or zero: take the closest feasible one.

    step : (k, 3); normals : (k, j, 3); mask : (k, j) bool.
    """
    if normals.shape[1] == 0:
        return step
    sq = np.maximum((normals**2).sum(-1), 1e-300)
    onto = step[:, None, :] - ((step[:, None, :] * normals).sum(-1) / sq)[..., None] * normals  # (k, j, 3)
    candidates = np.concatenate([step[:, None], onto, np.zeros_like(step[:, None])], axis=1)  # (k, j+2, 3)
    slack = np.einsum("kci,kji->kcj", candidates, normals)
    tol = 1e-12 * np.linalg.norm(step, axis=1)[:, None, None] * np.sqrt(sq)[:, None, :]
    ok = np.all((slack <= tol) | ~mask[:, None, :], axis=2)
    ok[:, 1:-1] &= mask  # only active constraints' lines are candidates
    distance = np.where(ok, ((candidates - step[:, None]) ** 2).sum(-1), np.inf)
    return candidates[np.arange(len(step)), distance.argmin(1)]


def _region_margins(constraints, points, h):
    """(k, r) signed distances to keep-out regions and (k, r, 3) central-difference gradients."""
    regions = constraints.keep_out_regions
    margins = np.stack([r.signed_distance(points) for r in regions], axis=1)
    gradient = np.zeros(margins.shape + (3,))
    for axis in range(3):
        offset = np.zeros(3)
        offset[axis] = h
        plus = np.stack([r.signed_distance(points + offset) for r in regions], axis=1)
        minus = np.stack([r.signed_distance(points - offset) for r in regions], axis=1)
        gradient[..., axis] = (plus - minus) / (2.0 * h)
    return margins, gradient


def _cheap_margins(constraints, part, points, h):
    """Reach, pad and keep-out region margins of contacts (k, 3), with their gradients.

    Returns the reach margin ``throat_depth - edge distance`` (k,), the direction along which
    it shrinks (k, 3), and the other margins (k, r) with their gradients (k, r, 3): first the
    pad's on the sheet, ``edge distance - (pad_size / 2 - max_pad_overhang)``, which grows
    away from the edge, then the keep-out regions'.
    """
    distance, away = part.edge_distance(points, return_direction=True)
    pad = distance - (0.5 * constraints.clamp.pad_size - constraints.max_pad_overhang)
    regions, region_grad = pad[:, None], away[:, None, :]
    if constraints.keep_out_regions:
        margins, gradient = _region_margins(constraints, points, h)
        regions, region_grad = np.concatenate([regions, margins], 1), np.concatenate([region_grad, gradient], 1)
    return constraints.clamp.throat_depth - distance, away, regions, region_grad


def _violation(reach, regions):
    """Total violation of reach and keep-out regions per contact, m."""
    return np.maximum(-reach, 0.0) + np.maximum(-regions, 0.0).sum(-1)


def _as_starts(part, start, n):
    if not isinstance(start, Grasp):
        raise GraspoptError(
            f"start: expected a graspopt.Grasp from part.grasp(faces, barycentric), got {type(start).__name__}"
        )
    if start.faces is None:
        raise GraspoptError("start: the grasp has no faces; build it with part.grasp(faces, barycentric)")
    if start.n_contacts != n:
        raise GraspoptError(f"start: has {start.n_contacts} contacts but n_clamps={n}")
    faces = start.faces.reshape(-1, n)
    if np.any((faces < 0) | (faces >= len(part.mesh.faces))):
        raise GraspoptError(f"start: face indices must lie in [0, {len(part.mesh.faces)})")
    if start.barycentric is None:
        bary = np.full(faces.shape + (3,), 1.0 / 3.0)
    else:
        bary = np.asarray(start.barycentric, dtype=float).reshape(-1, n, 3)
        if np.any(bary < -1e-9) or not np.allclose(bary.sum(-1), 1.0, atol=1e-9):
            raise GraspoptError("start: barycentric coordinates must be non-negative and sum to one")
    return faces.copy(), np.clip(bary, 0.0, None)


@dataclass(frozen=True)
class OptimizeOptions:
    """The tuning options of :func:`optimize` (its keyword arguments), with their defaults.

    Examples
    --------
    >>> OptimizeOptions(max_iter=10).starts
    6
    """

    starts: int = 6
    m: int = 300
    max_iter: int = 60
    step: float | None = None
    tol: float | None = None
    inset: float | None = None
    contact: str | None = None
    mu: float | None = None
    cone_edges: int | None = None


@dataclass(frozen=True)
class _Run:
    """What one optimisation works with: the part, the measure, the constraints and the lengths."""

    part: Part
    n: int
    name: str
    constraints: Constraints | None
    kwargs: dict
    step: float
    tol: float
    inset: float
    scale: float
    walker: SurfaceWalker

    def grasps(self, faces: np.ndarray, bary: np.ndarray) -> Grasp:
        return self.part.grasp(faces, bary, **self.kwargs)

    def feasibility(self, faces: np.ndarray, bary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.constraints is None:
            return np.ones(len(faces), bool), np.full(len(faces), "", dtype=object)
        return self.constraints.feasible(self.part, self.grasps(faces, bary), return_kinds=True)

    def quality(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(evaluate(self.name, points, self.part.lengths), dtype=float)


@dataclass
class _State:
    """The iterates of every start (arrays updated in place by :func:`_iterate`)."""

    faces: np.ndarray
    bary: np.ndarray
    points: np.ndarray
    quality: np.ndarray
    feasible: np.ndarray
    alpha: np.ndarray
    live: np.ndarray
    fresh: np.ndarray  # fcl directions computed at the current iterate
    fcl_normals: np.ndarray  # clearance constraints: slot 0 the nearest other clamp, slot 1 the part or an obstacle
    fcl_active: np.ndarray
    evaluated: int

    @classmethod
    def start(cls, run: _Run, faces: np.ndarray, bary: np.ndarray) -> _State:
        s, n = len(faces), run.n
        points = run.part.point_at(faces, bary)
        feasible, _ = run.feasibility(faces, bary)
        return cls(faces, bary, points, run.quality(points), feasible, np.full(s, run.step), np.ones(s, bool),
                   np.zeros(s, bool), np.zeros((s, n, 2, 3)), np.zeros((s, n, 2), bool), s)

    def copy(self) -> _State:
        return _State(**{key: value.copy() if isinstance(value, np.ndarray) else value
                         for key, value in vars(self).items()})


def _run_of(part: object, n_clamps: int, constraints: Constraints | None, measure: str,
            options: OptimizeOptions) -> _Run:
    """The checked arguments of :func:`optimize`."""
    part, model = ContactModel.of(part, options.contact, options.mu, options.cone_edges)
    if not isinstance(part, Part):
        raise GraspoptError(f"part: expected a graspopt.Part or a 3D Problem, got {type(part).__name__}")
    _checks.count("n_clamps", n_clamps, 2, _checks.MAX_CLAMPS)
    name = str(measure).lower()
    if name not in GRADIENTS:
        raise GraspoptError(f"measure: {measure!r} has no registered gradient; expected one of {sorted(GRADIENTS)}")
    if constraints is not None and not isinstance(constraints, Constraints):
        raise GraspoptError(f"constraints: expected a graspopt.Constraints or None, got {type(constraints).__name__}")
    for label, value in (("starts", options.starts), ("m", options.m), ("max_iter", options.max_iter)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise GraspoptError(f"{label}: expected an integer >= 1, got {value!r}")
    scale = float(part.lengths[0])
    step = 0.05 * scale if options.step is None else float(options.step)
    tol = 1e-4 * scale if options.tol is None else float(options.tol)
    inset = 1e-3 * scale if options.inset is None else float(options.inset)
    if not (np.isfinite(inset) and inset >= 0):
        raise GraspoptError(f"inset: expected a length >= 0, got {inset!r}")
    if constraints is not None:  # the walker keeps the pads on the sheet (Constraints' "pad_overhang")
        inset = max(inset, 0.5 * constraints.clamp.pad_size - constraints.max_pad_overhang)
    if not (np.isfinite(step) and step > 0):
        raise GraspoptError(f"step: expected a positive length, got {step!r}")
    if not (np.isfinite(tol) and 0 < tol <= step):
        raise GraspoptError(f"tol: expected a positive length <= step, got {tol!r}")
    blocked = () if constraints is None else constraints.keep_out_faces
    return _Run(part, int(n_clamps), name, constraints, model.kwargs(), step, tol, inset, scale, _walker(part, blocked))


def _directions(run: _Run, state: _State, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The projected ascent direction of each live start (gradient, barrier cones, margins); the
    starts that cannot move are retired. Returns the moving rows, their directions and largest norms."""
    n, constraints = run.n, run.constraints
    f, b, p = state.faces[rows], state.bary[rows], state.points[rows]
    _, grad = GRADIENTS[run.name](p, run.part.lengths)
    flat_f, flat_b = f.reshape(-1), b.reshape(-1, 3)
    direction = grad.reshape(-1, 3)
    cone_normals, cone_mask = run.walker.barrier_cones(flat_f, flat_b, run.inset)
    extra_normals, extra_mask = [cone_normals], [cone_mask]
    reach_radius = np.repeat(state.alpha[rows], n)
    if constraints is not None:
        margin, away, regions, region_grad = _cheap_margins(constraints, run.part, p.reshape(-1, 3), 1e-6 * run.scale)
        extra_normals.append(away[:, None, :])  # moving along `away` shrinks the margin
        extra_mask.append((margin < reach_radius)[:, None])
        # restoration: in an infeasible grasp, a clamp out of reach or inside a keep-out
        # region heads for the edge or out of the region first
        restoring = (~state.feasible[rows]).repeat(n) & (_violation(margin, regions) > 0)
        active = regions < reach_radius[:, None]
        active[:, 0] &= ~restoring  # (the pad's margin, column 0, must not stop a clamp heading for its edge)
        extra_normals.append(-region_grad)
        extra_mask.append(active)
        repair = -away * (margin < 0)[:, None] + (region_grad * (regions <= 0)[..., None]).sum(1)
        direction = np.where(restoring[:, None], repair, direction)
        extra_normals.append(-state.fcl_normals[rows].reshape(-1, 2, 3))
        extra_mask.append(state.fcl_active[rows].reshape(-1, 2))
    normals = run.walker.tangent(flat_f[:, None], np.concatenate(extra_normals, axis=1))
    mask = np.concatenate(extra_mask, axis=1) & (np.linalg.norm(normals, axis=-1) > 1e-12)
    direction = run.walker.tangent(flat_f, direction)
    size = np.linalg.norm(direction, axis=-1).reshape(len(rows), n).max(-1)
    direction = _project_cone(direction, normals, mask).reshape(len(rows), n, 3)
    largest = np.linalg.norm(direction, axis=-1).max(-1)
    stuck = largest <= 1e-12 * size
    state.live[rows[stuck]] = False
    moving = np.flatnonzero(~stuck)
    return rows[moving], direction[moving], largest[moving]


def _step(run: _Run, state: _State, rows: np.ndarray, direction: np.ndarray, largest: np.ndarray) -> int:
    """Walk each moving start one step and keep the steps that improve it (or repair it); the
    step lengths grow on success, shrink on failure. Returns the number of steps accepted."""
    n, constraints = run.n, run.constraints
    steps = direction * (state.alpha[rows] / largest)[:, None, None]
    new_f, new_b, _, _ = run.walker.walk(state.faces[rows].reshape(-1), state.bary[rows].reshape(-1, 3),
                                         steps.reshape(-1, 3), run.inset)
    new_f, new_b = new_f.reshape(-1, n), new_b.reshape(-1, n, 3)
    new_p = run.part.point_at(new_f, new_b)
    new_q = run.quality(new_p)
    new_ok, kinds = run.feasibility(new_f, new_b)
    state.evaluated += len(rows)
    # a feasible grasp must stay feasible and improve; an infeasible one (a user's start) takes a
    # step that makes it feasible, reduces its violation, or improves it without increasing the violation
    improves = new_q > state.quality[rows]
    accept = improves & new_ok
    if constraints is not None and not state.feasible[rows].all():
        h = 1e-6 * run.scale
        before = _violation(*_cheap_margins(constraints, run.part, state.points[rows].reshape(-1, 3), h)[::2])
        after = _violation(*_cheap_margins(constraints, run.part, new_p.reshape(-1, 3), h)[::2])
        before, after = before.reshape(-1, n).sum(1), after.reshape(-1, n).sum(1)
        repaired = new_ok | (after < before) | (improves & (after <= before))
        accept = np.where(state.feasible[rows], accept, repaired)
    acc = rows[accept]
    state.faces[acc], state.bary[acc] = new_f[accept], new_b[accept]
    state.points[acc], state.quality[acc] = new_p[accept], new_q[accept]
    state.feasible[acc] |= new_ok[accept]
    state.alpha[acc] = np.minimum(state.alpha[acc] * 1.5, run.step * 4.0)
    state.fresh[acc], state.fcl_active[acc] = False, False
    blocked = ~accept & ~new_ok & ~state.fresh[rows] & state.feasible[rows]
    refreshed = _refresh_clearances(run, state, rows[blocked], kinds[blocked])
    shrink = rows[~accept & ~np.isin(rows, refreshed)]
    state.alpha[shrink] *= 0.5
    state.live[rows[state.alpha[rows] < run.tol]] = False
    return int(accept.sum())


def _refresh_clearances(run: _Run, state: _State, rows: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """A step blocked by a collision: measure the clearances at the current grasp once, so that the
    next direction slides along them instead of into them. Returns the rows refreshed."""
    constraints = run.constraints
    by_clamp = rows[kinds == "collision_clamp"]
    if len(by_clamp):
        assert constraints is not None
        cutoff = constraints.min_clearance + 2.0 * float(state.alpha[by_clamp].max())
        minimum, away = _clamp_pair_clearances(constraints, run.part, state.faces[by_clamp], state.bary[by_clamp], cutoff)
        state.fcl_normals[by_clamp, :, 0] = away
        state.fcl_active[by_clamp, :, 0] = minimum - constraints.min_clearance < 2.0 * state.alpha[by_clamp, None]
    by_body = rows[np.isin(kinds, ("collision_part", "collision_obstacle"))]
    for r in by_body:  # fcl distance queries, one grasp at a time
        assert constraints is not None
        clear = constraints.clearances(run.part, run.grasps(state.faces[r], state.bary[r]))
        state.fcl_normals[r, :, 1] = clear.direction
        state.fcl_active[r, :, 1] = clear.minimum - constraints.min_clearance < 2.0 * state.alpha[r]
    refreshed = np.concatenate([by_clamp, by_body])
    state.fresh[refreshed] = True
    return refreshed


def _result(run: _Run, state: _State, first: _State, drawn: int, notes: list[str], history: list[dict],
            starts: int, given_start: bool) -> SearchResult:
    """The best final grasp that passes :meth:`Constraints.check` (else the best feasible start)."""
    s = len(state.faces)
    final = run.grasps(state.faces, state.bary)
    order = np.lexsort((np.arange(s), -state.quality, ~state.feasible))  # feasible first, then by quality
    chosen_state, best, chosen_ok = state, int(order[0]), True
    if run.constraints is not None:
        passing = (int(r) for r in order[state.feasible[order]] if run.constraints.check(run.part, final[r]).ok)
        chosen = next(passing, None)
        if chosen is None:
            good = np.flatnonzero(first.feasible)
            good = good[np.argsort(-first.quality[good], kind="stable")]
            chosen = next((int(r) for r in good
                           if run.constraints.check(run.part, run.grasps(first.faces[r], first.bary[r])).ok), None)
            if chosen is not None:
                chosen_state = first
                notes.append("the optimised grasps failed Constraints.check; returning the best feasible start")
            else:
                chosen_ok = False
                notes.append("no optimised grasp or start passes Constraints.check: the result is infeasible")
        best = best if chosen is None else chosen
    if not given_start and s < starts:
        notes.append(f"only {s} feasible starts")
    grasps = run.grasps(chosen_state.faces, chosen_state.bary)
    quality = chosen_state.quality
    return SearchResult(grasps[best], float(quality[best]), quality.copy(), bool(chosen_ok), run.name,
                        "optimize", grasps=grasps, drawn=drawn, evaluated=state.evaluated, message="; ".join(notes),
                        history=history)


def optimize(part: object, n_clamps: int, constraints: Constraints | None = None, start: Grasp | None = None,
             seed: object = None, measure: str = "sdqm", options: OptimizeOptions | None = None,
             **settings: object) -> SearchResult:
    """Slide the clamps over the surface to a local optimum of a measure, keeping the grasp feasible.

    Starts are the ``starts`` best feasible grasps of a best-of-``m`` random run
    (:func:`graspopt.sample`, face centroids) or the ``start`` grasp(s). All starts are
    optimised together, vectorised: each iteration computes the measure's gradient
    (:data:`GRADIENTS`), projects it per clamp onto the tangent directions that keep every
    nearly active constraint margin from decreasing (gradient projection, see the module
    docstring), normalises it so that the clamp moving most moves by the start's step length,
    walks the clamps over the mesh (:class:`SurfaceWalker`) and accepts the new grasp only if
    it improves the measure and passes :meth:`Constraints.feasible` (an infeasible start is
    repaired first, see the module docstring). An accepted step grows the
    step length by 1.5, a rejected one halves it; a start stops when its step length falls
    under ``tol``. The best final grasp is re-checked with :meth:`Constraints.check`.

    Parameters
    ----------
    part : Part or Problem
    n_clamps : int
    constraints : Constraints, optional
        None optimises the measure alone (no clamp geometry).
    start : Grasp, optional
        A grasp (or a batch of grasps) from ``part.grasp(faces, barycentric)``; replaces the
        sampled starts.
    seed : int or numpy.random.Generator, optional
        Seed of the start sampling; the optimiser itself is deterministic.
    measure : str
        A measure with a registered gradient (:data:`GRADIENTS`).
    starts : int
        Number of sampled starts.
    m : int
        Feasible random grasps drawn for the starts.
    max_iter : int
        Iterations (each one step of every live start).
    step : float, optional
        Initial step length, m (default 5 % of the part's largest characteristic length).
    tol : float, optional
        Smallest step length, m (default 1e-4 of the largest characteristic length).
    inset : float, optional
        How far clamps stay from free edges (and keep-out faces), m; default 1e-3 of the largest
        characteristic length. On the edge itself a clamp's approach direction (from the
        nearest edge) is undefined and the clamp model falls back to an arbitrary one.
    contact, mu, cone_edges : optional
        Contact model; defaults from a Problem, else ``"clamp"``, 0.5, 8.
    options : OptimizeOptions, optional
        ``starts`` ... ``cone_edges`` as one record; keyword arguments override its fields (an
        unknown name is an error).

    Returns
    -------
    result : SearchResult
        ``method="optimize"``. ``grasp``/``quality`` the best final grasp; ``grasps`` and
        ``qualities`` the final grasp of every start; ``feasible`` from
        :meth:`Constraints.check`; ``history`` one dict per iteration (``iteration``,
        ``quality``: best so far, ``qualities``: per start, ``step``: per-start step lengths,
        ``accepted``: steps accepted); ``message`` says when a fallback or failure happened.

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.load_problem("sheet").part
    >>> result = go.optimize(part, 3, seed=0)
    >>> best_of_300 = go.sample(part, 3, m=300, seed=0).quality
    >>> result.method, bool(result.quality > best_of_300), result.feasible
    ('optimize', True, True)
    """
    try:
        chosen = dataclasses.replace(options or OptimizeOptions(), **settings)
    except TypeError:
        unknown = sorted(set(settings) - {f.name for f in dataclasses.fields(OptimizeOptions)})
        raise GraspoptError(f"optimize: unknown option(s) {unknown}; expected some of "
                            f"{[f.name for f in dataclasses.fields(OptimizeOptions)]}") from None
    run = _run_of(part, n_clamps, constraints, measure, chosen)
    drawn = 0
    if start is not None:
        faces, bary = _as_starts(run.part, start, run.n)
    else:
        pool = sample(run.part, run.n, m=chosen.m, constraints=constraints, measure=run.name, seed=seed, **run.kwargs)
        drawn = pool.drawn
        if pool.grasps is None and constraints is not None:
            # a coarse tessellation: no face centroid may hold a pad on the sheet while points
            # inside the faces can; start from random surface points instead
            pool = sample(run.part, run.n, m=chosen.m, constraints=constraints, measure=run.name, seed=seed,
                          candidates="surface", **run.kwargs)
            drawn += pool.drawn
        if pool.grasps is None:
            return SearchResult(None, float("nan"), np.empty(0), False, run.name, "optimize", drawn=drawn,
                                message=f"no feasible start: {pool.message}")
        top, _ = pool.top(chosen.starts)
        faces = top.faces.copy()
        bary = (np.full(faces.shape + (3,), 1.0 / 3.0) if top.barycentric is None
                else np.asarray(top.barycentric, dtype=float).copy())
    state = _State.start(run, faces, bary)
    first = state.copy()
    history = []
    for iteration in range(int(chosen.max_iter)):
        rows = np.flatnonzero(state.live)
        if len(rows) == 0:
            break
        rows, direction, largest = _directions(run, state, rows)
        if len(rows) == 0:
            break
        accepted = _step(run, state, rows, direction, largest)
        history.append({"iteration": iteration,
                        "quality": float(np.max(np.where(state.feasible, state.quality, -np.inf))),
                        "qualities": state.quality.copy(), "step": state.alpha.copy(), "accepted": accepted})
    return _result(run, state, first, drawn, [], history, chosen.starts, start is not None)
