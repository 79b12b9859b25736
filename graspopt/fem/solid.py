"""Stress of the grasped sheet: linear elasticity by the finite element method.

:func:`stress` loads the part by body forces (its own weight, or any acceleration field that
is uniform over the part) and by process point loads (a tool pressing on the sheet) while the
clamps hold it, and reports the largest von Mises stress of each load case outside the
immediate surroundings of the jaw pads and of the load points.

Formulation
-----------
The mid-surface is extruded by ``+- thickness / 2`` along the vertex normals into one layer of
prisms, each split into three tetrahedra (the split of every quadrilateral side face is chosen
from the global vertex numbers, so neighbouring prisms conform), with **quadratic** (P2)
tetrahedra of scikit-fem. Why this, and not a shell element:

* A quadratic displacement field through the thickness reproduces pure bending exactly, with
  the Poisson coupling of the 3D solution, so one layer suffices and there is no shear locking
  of the kind linear wedges or tetrahedra suffer at the aspect ratios of sheet metal (element
  size / thickness of 5 to 20). The validation in ``tests/test_stress.py`` measures this: a
  cantilever strip under self-weight against beam theory, mesh refinement of a flat plate and
  of a cylindrical shell.
* It needs no shell theory: folds, flanges and curved sheets are handled alike, the clamp is
  the plain 3D condition "both faces held", and the stress is the full 3D tensor (its maximum
  lies on a face of the sheet, at a vertex of a tetrahedron, where P2 strains are evaluated).
* scikit-fem ships it (``ElementVector(ElementTetP2())``, ``linear_elasticity``); scikit-fem
  has no shell element, and a facet shell would mean writing an assembler.

The cost is about three times the unknowns of a quadratic shell; a 4-clamp, 500-triangle part
has ~33 000 unknowns and takes about 1.5 s, six load cases included
(``examples/benchmark_stress.py``).

The mesh
--------
The part's triangles are refined (conforming red-green-blue refinement of scikit-fem) until
every triangle is no longer than ``element_size`` and, in a band of width
``2 * pad_element_size`` around each pad's edge, no longer than ``pad_element_size``, the size
growing with the distance from that band (slope 1). Likewise the whole disc of radius
``load_radius`` around each load point, and a band ``pad_element_size`` wide around it, gets
triangles no longer than ``min(pad_element_size, load_radius / 2)``. Resolving the pad edge is what matters:
the stress near a pad depends on the pad's effective size, which the mesh sets. Refinement only adds vertices
on the part's own facets; the geometry is the part's mesh.

Clamps
------
Each clamp holds the sheet rigidly (zero displacement, both faces and through the thickness)
over a disc of radius ``pad_radius`` around its contact point, measured in space from the
mid-surface, restricted to the sheet whose normal is within 45 degrees of the clamp's normal
(a jaw does not reach around a fold). The disc is resolved to the mesh: every node of the
triangles whose vertices all lie in it, and always the triangle under the contact point. A
single clamp with a finite pad holds a sheet rigidly (a cantilever); the grasp is refused
with a ``ValueError`` only when some connected piece of the sheet is held by no pad, which
would leave its rigid motion free.

The pad edge is a singularity of the elastic solution (the stress there grows without bound
under refinement), so ``max_von_mises`` and ``location`` are taken only at points farther than
``pad_radius + exclusion`` from every clamp point; the default ``exclusion = 2 * pad_radius``
reports the stress beyond three pad radii (60 mm across for the default 20 mm pad), where, by
Saint-Venant's principle, the details of the jaw no longer matter and the maximum converges
under refinement. ``field`` holds the whole solution, pads included, for plotting.

Loads
-----
Loads are uniform *accelerations* ``b`` (m/s^2) acting on the mass: the body force per unit
volume is ``density * b``. ``"gravity"`` stands for the six cases ``factor * g`` along
``+x, -x, +y, -y, +z, -z`` (the paper's "5 g in six directions" is ``factor=5``), the same
order as :func:`graspopt.gravity_loads`. Resultant wrenches such as those of
``gravity_loads`` do not define how a load is spread over the sheet, so they are not accepted.

Process loads ``point_loads`` (forces ``F`` in N at points ``p`` on the sheet, the structure of
``Problem.loads["point"]``) act together with the weight: their sum is added to *every*
acceleration case (as :func:`graspopt.problem_loads` does for the wrenches), and ``factor``
does not scale them. Each is spread as a uniform body force over the sheet material near
``p``: the prisms whose mid-surface triangle has its centroid within ``load_radius`` of ``p``
(measured in space, so a load next to a fold also loads the sheet across it), always
including the triangle nearest ``p``; its consistent load vector (the shape-function integrals
over those elements) is scaled so that the total is exactly ``F``. Its resultant acts at the
centroid of that material, within ``load_radius`` of ``p``. A point farther than
``load_radius`` from the mid-surface is refused. The stress under the loaded patch depends on
how the real tool spreads the load, which the model does not know, so like the pads the load
points are left out of ``max_von_mises``: it is taken farther than ``load_radius +
load_exclusion`` from every load point (default ``load_exclusion = exclusion``; ``field``
still holds the local stress). That zone can also hide stress the weight causes there, so a
load point near the most stressed region lowers the reported maximum unless
``load_exclusion`` is made small (``0`` leaves out only the loaded patch, which is not a
singularity).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from ..loads import gravity_accelerations

__all__ = [
    "StressResult",
    "stress",
    "DEFAULT_PAD_RADIUS",
]

#: Default radius of a clamp's jaw pad, m (a 20 mm round pad).
DEFAULT_PAD_RADIUS = 0.010

#: A pad only holds sheet whose normal is within this angle of the clamp's normal.
_PAD_NORMAL_COS = np.cos(np.radians(45.0))


#: Growth of the element size with the distance beyond the fine zone around the clamps.
_GRADING = 1.0

#: Relative tolerance of distance comparisons, so that ties (common on regular meshes) fall
#: the same way however the part is placed or rotated.
_TIE = 1e-9


def _skfem():
    try:
        import skfem
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "graspopt.stress needs scikit-fem; install it with `pip install graspopt[stress]`"
        ) from error
    return skfem


def _as_accelerations(loads, factor) -> np.ndarray:
    if loads is None or (isinstance(loads, str) and loads == "gravity"):
        return gravity_accelerations(factor)
    if isinstance(loads, str):
        raise ValueError(f"loads: expected 'gravity' or a (k, 3) array of accelerations, got {loads!r}")
    try:
        accelerations = np.asarray(loads, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("loads: expected 'gravity' or a (k, 3) array of accelerations in m/s^2") from None
    if accelerations.shape == (3,):
        accelerations = accelerations[None]
    if accelerations.ndim != 2 or accelerations.shape[1] != 3 or len(accelerations) == 0:
        shape = accelerations.shape
        hint = " (wrenches are not accepted: give accelerations)" if shape[-1:] == (6,) else ""
        raise ValueError(f"loads: expected a (k, 3) array of accelerations in m/s^2, got shape {shape}{hint}")
    if not np.all(np.isfinite(accelerations)):
        raise ValueError("loads: contains NaN or infinite values")
    return accelerations * float(factor)


@dataclass(frozen=True)
class StressResult:
    """Stress of a grasped sheet under k load cases.

    Attributes
    ----------
    max_von_mises : (k,) float
        Largest von Mises stress of each load case outside the pad exclusion zones, Pa
        (``nan`` if the zones cover the whole part).
    location : (k, 3) float
        Where each maximum occurs (on a face of the sheet), m.
    max_displacement : (k,) float
        Largest displacement magnitude anywhere, m.
    displacement : (k, v, 3) float
        Displacement of the mid-surface at the v vertices of ``mesh``, m.
    reaction_force : (k, 3) float
        Total force the clamps exert on the sheet, N; in equilibrium it balances the weight
        and the point loads.
    field : (k, e) float
        Largest von Mises stress in each triangle of ``mesh`` (through the thickness), Pa,
        pads included.
    mesh : trimesh.Trimesh
        The refined mid-surface the field lives on (e triangles), m.
    excluded : (e,) bool
        Triangles of ``mesh`` lying wholly within an exclusion zone.
    loads : (k, 3) float
        The accelerations of the load cases, m/s^2 (``factor`` applied).
    point_loads : tuple of dict
        The process loads added to every case: ``{"force": (3,) N, "point": (3,) m}``.
    pad_radius, exclusion : float
        Radius of the clamped disc, and the distance beyond it left out of the maxima, m.
    load_radius, load_exclusion : float
        Radius over which each point load is spread, and the distance beyond it left out of
        the maxima, m.
    n_dofs : int
        Unknowns of the finite element system (after the clamps).
    yield_strength : float
        Of the part's material, Pa (``nan`` if unknown).
    """

    max_von_mises: np.ndarray
    location: np.ndarray
    max_displacement: np.ndarray
    field: np.ndarray
    mesh: trimesh.Trimesh = field(repr=False)
    excluded: np.ndarray = field(repr=False)
    loads: np.ndarray = field(repr=False)
    displacement: np.ndarray = field(repr=False)
    reaction_force: np.ndarray = field(repr=False)
    point_loads: tuple = ()
    pad_radius: float = DEFAULT_PAD_RADIUS
    exclusion: float = 2.0 * DEFAULT_PAD_RADIUS
    load_radius: float = DEFAULT_PAD_RADIUS
    load_exclusion: float = 2.0 * DEFAULT_PAD_RADIUS
    n_dofs: int = 0
    yield_strength: float = float("nan")

    @property
    def worst(self) -> float:
        """Largest ``max_von_mises`` over the load cases, Pa (``nan`` if all are)."""
        finite = self.max_von_mises[np.isfinite(self.max_von_mises)]
        return float(finite.max()) if len(finite) else float("nan")

    @property
    def safety_factor(self) -> np.ndarray:
        """(k,) float: yield strength over ``max_von_mises`` per load case."""
        return self.yield_strength / self.max_von_mises


def _refine_mid_surface(skfem, vertices, faces, zones, element_size):
    """Refine the part's triangles to the finest target of the zones.

    Each zone ``(centers (m, 3), (lo, hi), size)`` asks for triangles no longer than ``size``
    at distances in ``[lo, hi]`` from one of its centers, graded away from that band.
    """
    mesh = skfem.MeshTri1(np.ascontiguousarray(vertices.T), np.ascontiguousarray(faces.T))
    for _ in range(40):
        p, t = mesh.p, mesh.t
        corners = p[:, t]  # (3, 3, T)
        edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=0).max(axis=0)
        centroids = corners.mean(axis=1).T
        target = np.full(len(centroids), element_size)
        for centers, (lo, hi), size in zones:
            if len(centers) == 0:
                continue
            distance = np.linalg.norm(centroids[:, None] - centers[None], axis=2).min(axis=1)
            outside = np.maximum(distance - hi, lo - distance)
            target = np.minimum(target, np.clip(size + _GRADING * outside, size, element_size))
        marked = np.flatnonzero(edges > target * (1.0 + _TIE))
        if len(marked) == 0:
            return p.T.copy(), t.T.copy()
        mesh = mesh.refined(marked)
    raise RuntimeError("mesh refinement did not converge")  # pragma: no cover


def _oriented(vertices, faces):
    """Faces wound consistently (fix_winding), vertex normals, and connected components."""
    mid = trimesh.Trimesh(vertices, faces, process=False)
    trimesh.repair.fix_winding(mid)
    faces = np.asarray(mid.faces)
    face_normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    summed = np.zeros_like(vertices)
    np.add.at(summed, faces.ravel(), np.repeat(face_normals, 3, axis=0))
    incident = np.zeros(len(vertices))
    np.add.at(incident, faces.ravel(), np.repeat(np.linalg.norm(face_normals, axis=1), 3))
    norm = np.linalg.norm(summed, axis=1)
    if np.any(norm < 0.25 * incident):
        raise ValueError(
            "part.mesh: the sheet folds back on itself or is not orientable at some vertex; "
            "it cannot be given a thickness"
        )
    labels = trimesh.graph.connected_component_labels(mid.face_adjacency, node_count=len(faces))
    return faces, summed / norm[:, None], labels


def _prism_tets(faces, n_vertices):
    """Split each prism (face, face + n_vertices) into three tetrahedra, conforming across faces."""
    a, b, c = np.sort(faces, axis=1).T
    top = n_vertices
    return np.concatenate(
        [
            np.stack([a, b, c, a + top], axis=1),
            np.stack([b, c, a + top, b + top], axis=1),
            np.stack([c, a + top, b + top, c + top], axis=1),
        ]
    )


def _held_nodes(vertices, faces, normals, labels, edges, clamp_points, clamp_normals, pad_radius):
    """Which P2 nodes of the solid the pads hold: (2 n_vertices,) vertex and (n_edges,) edge masks.

    A mid-surface vertex is held when it lies within ``pad_radius`` of a clamp point, on the
    clamp's piece of sheet, facing the clamp; the triangle under the clamp point always is.
    Every node above and below a held vertex, and on an edge between held vertices, is held.
    """
    n_vertices = len(vertices)
    held = np.zeros(n_vertices, dtype=bool)
    triangles = vertices[faces]
    for i, (point, normal) in enumerate(zip(clamp_points, clamp_normals)):
        nearest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], len(faces), axis=0))
        gaps = np.linalg.norm(nearest - point, axis=1)
        face = int(np.argmin(gaps))
        if gaps[face] > pad_radius:
            raise ValueError(
                f"grasp.points[{i}] lies {gaps[face]:.3g} m from the part's surface, farther than "
                f"pad_radius={pad_radius:.3g} m"
            )
        in_disc = np.linalg.norm(vertices - point, axis=1) <= pad_radius * (1.0 + _TIE)
        aligned = np.abs(normals @ normal) >= _PAD_NORMAL_COS
        same_piece = np.isin(np.arange(n_vertices), faces[labels == labels[face]])
        held |= in_disc & aligned & same_piece
        held[faces[face]] = True
    pieces = np.unique(labels)
    unheld = [piece for piece in pieces if not held[faces[labels == piece]].any()]
    if unheld:
        raise ValueError(
            f"grasp: {len(unheld)} of the {len(pieces)} connected pieces of the sheet are held by no "
            "clamp pad, so their rigid motion is free; put a clamp on every piece"
        )
    held_vertices = np.concatenate([held, held])
    return held_vertices, held_vertices[edges].all(axis=0)


def stress(
    part,
    grasp,
    loads=None,
    factor=1.0,
    pad_radius=DEFAULT_PAD_RADIUS,
    exclusion=None,
    element_size=None,
    pad_element_size=None,
    point_loads=(),
    load_radius=None,
    load_exclusion=None,
) -> StressResult:
    """Von Mises stress of a sheet held by clamps under body-force and point load cases.

    Linear elasticity of the sheet (mid-surface ``part.mesh``, ``part.thickness``,
    ``part.material``) with quadratic tetrahedra through the thickness, clamped over the jaw
    pads; the stiffness is factorised once and all load cases solved together. See the module
    docstring for the formulation and its validation.

    Parameters
    ----------
    part : Part
        The sheet.
    grasp : Grasp
        One grasp (no batch shape) of ``contact="clamp"`` contacts on the part.
    loads : "gravity" or (k, 3) float, optional
        Uniform accelerations of the load cases, m/s^2 (body force ``density * loads``).
        Default ``"gravity"``: the six cases ``g`` along +x, -x, +y, -y, +z, -z.
    factor : float
        Multiplies the loads (``factor=5`` is the paper's 5 g).
    pad_radius : float
        Radius of the disc each clamp holds, m.
    exclusion : float, optional
        Distance beyond the pad edge left out of ``max_von_mises``, m; default
        ``2 * pad_radius`` (the maxima are taken farther than ``3 * pad_radius`` from every
        clamp point).
    element_size : float, optional
        Largest triangle edge away from the clamps, m; default ``part.lengths[0] / 15``.
    pad_element_size : float, optional
        Largest triangle edge at the pad edges, m; default ``pad_radius / 2``.
    point_loads : sequence of dict
        Process loads ``{"force": (3,) N, "point": (3,) m}`` (as ``Problem.loads["point"]``),
        all added to every acceleration case and not scaled by ``factor``; each is spread
        uniformly over the sheet within ``load_radius`` of its point (module docstring).
    load_radius : float, optional
        Radius over which a point load is spread, m; default ``pad_radius``.
    load_exclusion : float, optional
        Distance beyond ``load_radius`` left out of ``max_von_mises`` around every load
        point, m; default ``exclusion``. ``0`` leaves out only the loaded patch itself (the
        patch load is not singular, so the stress next to it converges under refinement).

    Returns
    -------
    result : StressResult

    Raises
    ------
    ValueError
        For a batch of grasps, point contacts, a clamp off the part, a piece of the sheet
        held by no clamp, bad loads, or a point load that is malformed, not finite, or
        farther than ``load_radius`` from the part.

    Examples
    --------
    >>> import trimesh, graspopt as go
    >>> plate = trimesh.Trimesh([[0, 0, 0], [0.3, 0, 0], [0.3, 0.2, 0], [0, 0.2, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> part = go.Part(plate, thickness=0.002)
    >>> corners = [[0.03, 0.03, 0], [0.27, 0.03, 0], [0.27, 0.17, 0], [0.03, 0.17, 0]]
    >>> grasp = go.Grasp(corners, [[0, 0, 1]] * 4)
    >>> result = go.stress(part, grasp, element_size=0.05, pad_element_size=0.01)
    >>> result.max_von_mises.shape, result.location.shape
    ((6,), (6, 3))
    >>> bool(result.max_von_mises[5] > 10 * result.max_von_mises[0])   # bending >> membrane
    True

    A 50 N tool pressing down in the middle, together with the weight in each direction:

    >>> tool = [{"force": [0, 0, -50.0], "point": [0.15, 0.1, 0]}]
    >>> pressed = go.stress(part, grasp, element_size=0.05, pad_element_size=0.01, point_loads=tool)
    >>> bool(np.all(pressed.max_von_mises > result.max_von_mises))
    True
    >>> weight = part.mass * go.GRAVITY   # case 0: the weight along +x
    >>> bool(np.allclose(pressed.reaction_force[0], [-weight, 0, 50]))   # the clamps carry both
    True
    """
    skfem = _skfem()

    if grasp.batch_shape:
        raise ValueError(f"grasp: expected a single grasp, got a batch of shape {grasp.batch_shape}")
    if grasp.dim != 3:
        raise ValueError("grasp: stress needs a 3D grasp")
    if grasp.contact != "clamp":
        raise ValueError(f"grasp: stress models clamps holding the sheet, got contact={grasp.contact!r}")
    pad_radius = _positive("pad_radius", pad_radius)
    exclusion = 2.0 * pad_radius if exclusion is None else _non_negative("exclusion", exclusion)
    element_size = part.lengths[0] / 15.0 if element_size is None else _positive("element_size", element_size)
    pad_element_size = pad_radius / 2.0 if pad_element_size is None else _positive("pad_element_size", pad_element_size)
    pad_element_size = min(pad_element_size, element_size)
    accelerations = _as_accelerations(loads, factor)
    load_radius = pad_radius if load_radius is None else _positive("load_radius", load_radius)
    load_exclusion = exclusion if load_exclusion is None else _non_negative("load_exclusion", load_exclusion)
    point_loads = _as_point_loads(point_loads, part.mesh, load_radius)
    load_points = np.array([load["point"] for load in point_loads]).reshape(-1, 3)
    clamp_points, clamp_normals = grasp.points, grasp.normals

    vertices, faces = _refine_mid_surface(
        skfem,
        np.asarray(part.mesh.vertices, dtype=float),
        np.asarray(part.mesh.faces, dtype=np.int64),
        [
            (clamp_points, (pad_radius - pad_element_size, pad_radius + pad_element_size), pad_element_size),
            (load_points, (0.0, load_radius + pad_element_size), min(pad_element_size, load_radius / 2.0)),
        ],
        element_size,
    )
    faces, normals, labels = _oriented(vertices, faces)
    n_vertices = len(vertices)
    half = 0.5 * part.thickness * normals
    solid = skfem.MeshTet1(
        np.ascontiguousarray(np.concatenate([vertices - half, vertices + half]).T),
        np.ascontiguousarray(_prism_tets(faces, n_vertices).T),
    )
    scalar = skfem.Basis(solid, skfem.ElementTetP2(), intorder=2)
    material = part.material
    lam, mu = _lame(material)
    stiffness, volumes = _elasticity_system(skfem, scalar, lam, mu)
    n_nodes = scalar.N
    # unknown (node i, component c) is c * n_nodes + i; body force density * b_c on it
    body_forces = np.kron(material.density * accelerations.T, volumes[:, None])  # (3 n_nodes, k)
    body_forces += _point_load_vector(skfem, solid, vertices, faces, point_loads, load_radius)[:, None]

    held_vertices, held_edges = _held_nodes(
        vertices, faces, normals, labels, solid.edges, clamp_points, clamp_normals, pad_radius
    )
    held_nodes = np.concatenate([scalar.nodal_dofs[0, held_vertices], scalar.edge_dofs[0, held_edges]])
    free_nodes = np.setdiff1d(np.arange(n_nodes), held_nodes)
    # interleaved (node-major) order: 3x3 nodal blocks make supernodes for the factorisation
    free = (free_nodes[:, None] + n_nodes * np.arange(3)[None]).ravel()

    from scipy.sparse.linalg import splu

    reduced = stiffness[free][:, free].tocsc()
    displacement = np.zeros((3 * n_nodes, len(accelerations)))
    displacement[free] = splu(
        reduced, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    ).solve(body_forces[free])
    if not np.all(np.isfinite(displacement)):
        raise ValueError("grasp: the clamped sheet is singular (rigid motion free); check the pads")
    held = np.setdiff1d(np.arange(3 * n_nodes), free)
    reactions = stiffness[held] @ displacement - body_forces[held]  # (held unknowns, k)
    reaction_force = np.stack([reactions[held // n_nodes == c].sum(axis=0) for c in range(3)], axis=1)
    displacement = displacement.reshape(3, n_nodes, -1)  # (component, node, case)

    von_mises = _vertex_von_mises(skfem, solid, displacement, lam, mu)  # (k, 4, n_tets)
    mid_of_corner = solid.t % n_vertices  # (4, n_tets)
    counted_vertices = _farther(vertices, clamp_points, pad_radius + exclusion) & _farther(
        vertices, load_points, load_radius + load_exclusion
    )
    counted = counted_vertices[mid_of_corner]  # (4, n_tets)
    masked = np.where(counted[None], von_mises, -np.inf).reshape(len(accelerations), -1)
    best = masked.argmax(axis=1)
    max_von_mises = masked[np.arange(len(best)), best]
    location = solid.p[:, solid.t.ravel()[best]].T
    none_counted = ~np.isfinite(max_von_mises)
    max_von_mises[none_counted] = np.nan
    location[none_counted] = np.nan

    n_faces = len(faces)
    per_tet = von_mises.max(axis=1)  # (k, n_tets)
    per_face = per_tet.reshape(len(accelerations), 3, n_faces).max(axis=1)
    excluded = ~counted.reshape(4, 3, n_faces).any(axis=(0, 1))
    nodal = displacement[:, scalar.nodal_dofs[0]]  # (3, n_vertices, k)
    # the mid-surface point of a vertex is the P2 node on the edge joining its two faces
    edge_keys = solid.edges[0] * (2 * n_vertices) + solid.edges[1]
    through = np.searchsorted(edge_keys, np.arange(n_vertices) * (2 * n_vertices + 1) + n_vertices)
    mid_surface = displacement[:, scalar.edge_dofs[0, through]]  # (3, n_vertices, k)
    return StressResult(
        max_von_mises=max_von_mises,
        location=location,
        max_displacement=np.linalg.norm(nodal, axis=0).max(axis=0),
        field=per_face,
        mesh=trimesh.Trimesh(vertices, faces, process=False),
        excluded=excluded,
        loads=accelerations,
        displacement=mid_surface.transpose(2, 1, 0),
        reaction_force=reaction_force,
        point_loads=point_loads,
        pad_radius=pad_radius,
        exclusion=exclusion,
        load_radius=load_radius,
        load_exclusion=load_exclusion,
        n_dofs=len(free),
        yield_strength=material.yield_strength,
    )


def _as_point_loads(point_loads, mesh, load_radius):
    """Validated point loads as a tuple of {"force": (3,), "point": (3,)} float arrays."""
    if point_loads is None:
        return ()
    if isinstance(point_loads, (dict, str, bytes)) or not hasattr(point_loads, "__iter__"):
        raise ValueError(
            'point_loads: expected a sequence of {"force": (3,) N, "point": (3,) m} dicts, '
            f"got {type(point_loads).__name__}"
        )
    validated = []
    triangles = np.asarray(mesh.triangles, dtype=float)
    for i, load in enumerate(point_loads):
        name = f"point_loads[{i}]"
        if not hasattr(load, "keys") or set(load.keys()) != {"force", "point"}:
            keys = sorted(load.keys()) if hasattr(load, "keys") else type(load).__name__
            raise ValueError(f'{name}: expected a dict with the keys "force" and "point", got {keys}')
        entry = {}
        for key in ("force", "point"):
            try:
                value = np.asarray(load[key], dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name}[{key!r}]: expected 3 numbers, got {load[key]!r}") from None
            if value.shape != (3,):
                raise ValueError(f"{name}[{key!r}]: expected shape (3,), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name}[{key!r}]: contains NaN or infinite values")
            entry[key] = value
        nearest = trimesh.triangles.closest_point(triangles, np.repeat(entry["point"][None], len(triangles), axis=0))
        gap = np.linalg.norm(nearest - entry["point"], axis=1).min()
        if gap > load_radius:
            raise ValueError(
                f"{name}: the point lies {gap:.3g} m from the part's surface, farther than "
                f"load_radius={load_radius:.3g} m"
            )
        validated.append(entry)
    return tuple(validated)


def _point_load_vector(skfem, solid, vertices, faces, point_loads, load_radius):
    """(3 n_nodes,) consistent nodal forces of the point loads, each totalling its force.

    A load is a uniform body force on the prisms whose mid-surface triangle has its centroid
    within ``load_radius`` of the point, and on the prism under the point.
    """
    n_faces = len(faces)
    triangles = vertices[faces]
    centroids = triangles.mean(axis=1)
    forces = np.zeros(3 * solid.nvertices + 3 * solid.nedges)
    for load in point_loads:
        point = load["point"]
        loaded = np.linalg.norm(centroids - point, axis=1) <= load_radius * (1.0 + _TIE)
        nearest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], n_faces, axis=0))
        loaded[np.argmin(np.linalg.norm(nearest - point, axis=1))] = True
        prisms = np.flatnonzero(loaded)
        tets = (prisms[None] + n_faces * np.arange(3)[:, None]).ravel()  # the order of _prism_tets
        basis = skfem.Basis(solid, skfem.ElementTetP2(), intorder=2, elements=tets)
        weights = _shape_integral(skfem).assemble(basis)
        forces += np.kron(load["force"], weights / weights.sum())
    return forces


def _farther(points, centers, radius):
    """(n,) bool: points farther than radius from every center (all, if there are none)."""
    if len(centers) == 0:
        return np.ones(len(points), dtype=bool)
    return np.linalg.norm(points[:, None] - centers[None], axis=2).min(axis=1) > radius * (1.0 + _TIE)


def _lame(material):
    """Lame parameters (lambda, mu) of the material, Pa."""
    e, nu = material.youngs_modulus, material.poisson_ratio
    return e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu))


def _elasticity_system(skfem, scalar, lam, mu):
    """Stiffness of isotropic linear elasticity and the integrals of the shape functions.

    Assembled from the six scalar matrices ``G_cd[i, j] = int d_c phi_i d_d phi_j`` of
    scikit-fem (far cheaper than the vector form, which evaluates full 3x3 tensors for every
    pair of vector shape functions):
    ``K[(i, c), (j, d)] = lam G_cd + mu G_dc + mu delta_cd sum_a G_aa``,
    the unknown (node i, component c) numbered ``c * n + i``.
    """
    import scipy.sparse as sparse

    g = {}
    for c in range(3):
        for d in range(c, 3):
            g[c, d] = _gradient_pair(skfem, c, d).assemble(scalar)
            g[d, c] = g[c, d].T
    laplace = g[0, 0] + g[1, 1] + g[2, 2]
    blocks = [[lam * g[c, d] + mu * g[d, c] + (mu * laplace if c == d else 0) for d in range(3)] for c in range(3)]
    volumes = _shape_integral(skfem).assemble(scalar)
    return sparse.bmat(blocks, format="csr"), volumes


def _gradient_pair(skfem, c, d):
    @skfem.BilinearForm
    def form(u, v, w):
        return v.grad[c] * u.grad[d]

    return form


def _shape_integral(skfem):
    @skfem.LinearForm
    def form(v, w):
        return v

    return form


def _vertex_von_mises(skfem, solid, displacement, lam, mu):
    """(k, 4, n_tets) von Mises stress at the corners of every tetrahedron.

    ``displacement`` is (3, n_nodes, k). P2 strains are linear in a tetrahedron, so their
    corner values are their extremes; on a sheet the largest lie on its faces.
    """
    corners = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    at_corners = skfem.Basis(solid, skfem.ElementTetP2(), quadrature=(corners, np.full(4, 1.0 / 24.0)))
    result = []
    for case in np.moveaxis(displacement, 2, 0):
        gradient = np.stack([at_corners.interpolate(component).grad for component in case])  # (3, 3, t, 4)
        strain = 0.5 * (gradient + gradient.transpose(1, 0, 2, 3))
        trace = strain[0, 0] + strain[1, 1] + strain[2, 2]
        deviator = strain - np.eye(3)[:, :, None, None] * (trace / 3.0)
        # von Mises = sqrt(3/2 s:s) with the deviatoric stress s = 2 mu dev(strain)
        result.append((2.0 * mu) * np.sqrt(1.5 * np.einsum("ij...,ij...->...", deviator, deviator)).T)
    return np.stack(result)


def _positive(name, value):
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _non_negative(name, value):
    value = float(value)
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return value
