"""Fast exact stress and sag of many clamp layouts: :class:`LayoutEvaluator`, :func:`choose_layout`.

A layout's sag and stress under the load cases depend only on which vertices the pads hold,
so everything that does not depend on the layout is computed once per part and candidate set,
and a layout costs a small dense solve plus one batched back-substitution.

Formulation (the FETI form of a floating structure; exact for the shell model)
------------------------------------------------------------------------------
The free sheet's stiffness ``K`` (``N = 6 v`` unknowns, mesh independent of the layout) is
singular: its null space is spanned by the rigid motions ``R`` (``N x 6`` per connected
piece, known in closed form). Fixing six well-spread translation unknowns per piece (chosen
by a column-pivoted QR of the translation rows of ``R``) leaves a nonsingular ``K_ff``;
``K+ = [[K_ff^-1, 0], [0, 0]]`` is then a generalised inverse of ``K`` (``K K+ b = b`` for every
self-equilibrated ``b``). A layout holding the unknowns ``D`` (the pads' vertices, all six
unknowns each, as :func:`graspopt.stress` holds them) has the reactions ``lambda`` on ``D``
and the displacement

    u = K+ (f + E_D lambda) + R alpha

with ``E_D^T u = 0`` (the pads do not move) and ``R^T (f + E_D lambda) = 0`` (the reactions
balance the loads), i.e. the small symmetric system

    [[W_DD, R_D], [R_D^T, 0]] [lambda; alpha] = [-(K+ f)_D; -R^T f],   W = E_C^T K+ E_C,

of size ``|D| + 6 p``. ``W`` (the compliance between the union ``C`` of all candidate pads'
unknowns) and ``K+ f`` are computed once: one sparse Cholesky factorisation and ``|C|``
back-substitutions. Per batch of layouts: the gathered systems are solved with one batched
``numpy.linalg.solve``, the field ``u`` is recovered with one multi-right-hand-side
back-substitution of the scattered reactions, and the stresses with the shell's own
recovery (:meth:`ShellModel.surface_von_mises`). Nothing is approximated beyond round-off.

Where it differs from :func:`graspopt.stress`
---------------------------------------------
The mesh must not depend on the layout, so the evaluator uses the shell's *base* mesh
(refined to ``element_size`` only); :func:`graspopt.stress` by default refines each grasp's
pad edges to ``pad_element_size``. The two agree to solver precision when ``go.stress`` is
given ``pad_element_size=element_size`` (the same mesh and the same held vertices); with its
default pad refinement the stress near the pads differs by the discretisation of the pad
edge (a pad is a patch of held mesh vertices: on a coarse base mesh, the corners of the
triangle under the contact plus the vertices within ``pad_radius``). On the sheet the
evaluator's sag is about 20 % under go.stress's; :func:`choose_layout` with ``verify`` re-checks
its best layouts with go.stress and, when limits are given, calibrates them by the measured
ratio (see there).

On a fine mesh (CAD tessellations: a 10 mm pad over 100-400 vertices) ``pad_nodes`` bounds the
pads: each holds only the vertices of one farthest-point sample of the mesh within its disc
(about six), a few point clamps instead of the whole patch. That is the one approximation of
the model beyond the mesh (exact for those held nodes, less stiff than the patch), so the
winners must be verified with :func:`graspopt.stress` on the real mesh.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sparse
import trimesh

from .._checks import GraspoptError
from .. import _checks
from .loading import as_accelerations
from .mesh import DEFAULT_PAD_RADIUS, PAD_NORMAL_COS, TIE
from .shell import DEFAULT_MAX_UNKNOWNS, _factorize, _plane_stress, shell_model
from ._layout_search import _LayoutSearch, _score, _site_table, _spread, _surface_samples

__all__ = ["LayoutEvaluator", "LayoutResult", "LayoutChoice", "choose_layout", "pareto_front", "OBJECTIVES"]

#: The objectives of :func:`choose_layout` (and ``go.plan(objective=...)``).
OBJECTIVES = ("sdqm", "deflection", "stress", "constrained")

#: Largest number of condensed unknowns (the dense compliance ``W`` is its square, 8 bytes each).
MAX_CONDENSED = 7000
#: Memory the Green's functions of the condensed unknowns may take, bytes: on a fine mesh
#: this, not :data:`MAX_CONDENSED`, bounds the pads (and :func:`choose_layout` keeps fewer sites).
MAX_GREEN_BYTES = 2e9
#: ``pad_nodes="auto"`` bounds the pads when one holds more vertices than this (its layouts'
#: dense systems grow as the cube of the held unknowns).
MAX_PAD_VERTICES = 24
#: ``pad_nodes="auto"``: about this many pad nodes per pad disc (the sample's density).
PAD_NODES_PER_PAD = 6
#: Right-hand sides per solve while the Green's functions are built.
GREEN_BLOCK = 256
#: Most re-searches of :func:`choose_layout` with limits calibrated by its verified layouts.
CALIBRATION_ROUNDS = 3


class _TooManyUnknowns(GraspoptError):
    """The candidates' pads hold more unknowns than the dense compliance may take (``limit``)."""

    def __init__(self, limit, message):
        super().__init__(message)
        self.limit = limit


class LayoutResult:
    """Sag and stress of a batch of layouts.

    Attributes
    ----------
    max_deflection : (B, k) float
        Largest displacement magnitude over the sheet per layout and load case, m.
    max_von_mises : (B, k) float
        Largest surface von Mises stress outside the pad (and load) exclusion zones, Pa,
        as :attr:`graspopt.StressResult.max_von_mises` (``nan`` when not computed).
    max_von_mises_sheet : (B, k) float
        Largest over the whole sheet, Pa.
    valid : (B,) bool
        Layouts that hold every connected piece of the sheet (the others are ``inf``).
    """

    def __init__(self, max_deflection, max_von_mises, max_von_mises_sheet, valid):
        self.max_deflection = max_deflection
        self.max_von_mises = max_von_mises
        self.max_von_mises_sheet = max_von_mises_sheet
        self.valid = valid

    @property
    def deflection(self) -> np.ndarray:
        """(B,) float: the largest sag over the load cases, m."""
        return self.max_deflection.max(axis=1)

    @property
    def worst(self) -> np.ndarray:
        """(B,) float: the largest ``max_von_mises`` over the load cases, Pa."""
        return np.nanmax(np.where(np.isnan(self.max_von_mises), -np.inf, self.max_von_mises), axis=1)


def _rigid_modes(vertices, vertex_piece, n_pieces):
    """(6 v, 6 p) orthonormal rigid motions of each piece (translations and rotations)."""
    n = len(vertices)
    modes = np.zeros((n, 6, n_pieces, 6))
    for piece in range(n_pieces):
        mine = vertex_piece == piece
        x = vertices[mine]
        center = x.mean(axis=0)
        scale = max(float(np.abs(x - center).max()), 1e-12)
        block = np.zeros((len(x), 6, 6))
        for j in range(3):
            block[:, j, j] = 1.0
            axis = np.zeros(3)
            axis[j] = 1.0
            block[:, :3, 3 + j] = np.cross(axis, (x - center) / scale)
            block[:, 3 + j, 3 + j] = 1.0 / scale
        modes[mine, :, piece, :] = block
    modes = modes.reshape(6 * n, 6 * n_pieces)
    q, _ = np.linalg.qr(modes)
    return q


def _stress_operator(model, mesh):
    """(e, 36, 18): corner stress tensors of each triangle from its 18 unknowns.

    Rows ``(component xx, yy, zz, xy, yz, zx) x (surface bottom, top) x (corner)``; the same
    arithmetic as :meth:`ShellModel.corner_stresses`, applied to the identity.
    """
    elements = mesh.elements
    n_faces = len(mesh.faces)
    on_elements = np.broadcast_to(np.eye(18).reshape(1, 3, 2, 3, 18), (n_faces, 3, 2, 3, 18))
    local = elements.rotation[:, None, None] @ on_elements
    membrane = local[:, :, [0, 0, 1], [0, 1, 2]].reshape(n_faces, 9, 18)
    bending = local[:, :, [0, 1, 1], [2, 0, 1]].reshape(n_faces, 9, 18)
    strain = elements.membrane_strain.reshape(n_faces, 9, 9) @ membrane
    curvature = elements.curvature.reshape(n_faces, 9, 9) @ bending
    half = 0.5 * model.part.thickness
    surfaces = np.stack([strain - half * curvature, strain + half * curvature]).reshape(2, n_faces, 3, 3, 18)
    material = model.part.material
    plane = _plane_stress(material.youngs_modulus, material.poisson_ratio) @ surfaces  # (2, e, c, 3, 18)
    e1, e2 = elements.rotation[:, 0], elements.rotation[:, 1]
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (2, 0)]
    basis = np.stack(
        [np.stack([e1[:, i] * e1[:, j], e2[:, i] * e2[:, j], e1[:, i] * e2[:, j] + e2[:, i] * e1[:, j]], axis=1)
         for i, j in pairs],
        axis=1,
    )  # (e, 6, 3)
    tensors = basis[None, :, None] @ plane  # (2, e, c, 6, 18)
    return np.ascontiguousarray(tensors.transpose(1, 3, 0, 2, 4).reshape(n_faces, 36, 18))


class LayoutEvaluator:
    """Exact sag and stress of any layout of clamps chosen among candidate sites, batched.

    Precomputes, once per part and candidate set, the layout-independent part of the shell
    model (see :mod:`graspopt.fem.layout` for the formulation); then :meth:`evaluate` gives
    the largest deflection and von Mises stress of thousands of layouts per second, equal to
    ``go.stress(part, grasp, element_size=e, pad_element_size=e)`` on the same layout to
    solver precision.

    Parameters
    ----------
    part : Part
    candidates : "faces", (c,) int or (c, 3) float
        The candidate clamp sites: every face centroid of ``part.mesh`` (default), the
        centroids of the given faces, or points on the surface (then ``normals`` is needed).
    normals : (c, 3) float, optional
        Clamp normals of point candidates (default: the faces' normals).
    accelerations : "gravity" or (k, 3) float
        Load cases as in :func:`graspopt.stress`.
    factor : float
        Multiplies the accelerations.
    pad_radius, exclusion, point_loads, load_radius, load_exclusion
        As in :func:`graspopt.stress`.
    element_size : float, optional
        Largest triangle edge of the (layout-independent) mesh, m; default the shell's
        ``part.lengths[0] / 15``.
    max_unknowns : int
        As in :func:`graspopt.stress`.
    pad_nodes : int or "auto", optional
        Bound the held vertices of all pads together: the pads hold only vertices of a
        farthest-point sample of this many mesh vertices (those within ``pad_radius`` of a
        site, or the nearest one). An approximation for fine meshes, where a pad would hold
        hundreds of vertices: each pad becomes a few point clamps (all six unknowns held)
        spread over its disc, less stiff than the whole patch; verify the winners with
        :func:`graspopt.stress` (:func:`choose_layout` ``verify``). ``"auto"``: bounded only
        when the whole patches would hold more unknowns than the dense compliance may take
        (:data:`MAX_CONDENSED`, :data:`MAX_GREEN_BYTES`) or a pad more than
        :data:`MAX_PAD_VERTICES` vertices, then to about :data:`PAD_NODES_PER_PAD` per pad disc.
        Default (None): every vertex of the patch (exact).

    Attributes
    ----------
    points, normals : (c, 3) float
        The candidate sites.
    faces : (c,) int or None
        Their faces of ``part.mesh`` (face candidates).
    model : ShellModel
    held : list of (h_i,) int
        Mesh vertices each site's pad holds.

    Examples
    --------
    >>> import numpy as np, trimesh, graspopt as go
    >>> plate = trimesh.Trimesh([[0, 0, 0], [0.3, 0, 0], [0.3, 0.2, 0], [0, 0.2, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> part = go.Part(plate, thickness=0.002)
    >>> sites = [[0.03, 0.03, 0], [0.27, 0.03, 0], [0.27, 0.17, 0], [0.03, 0.17, 0], [0.15, 0.1, 0]]
    >>> evaluator = go.fem.LayoutEvaluator(part, np.array(sites), normals=[[0, 0, 1.0]] * 5, element_size=0.03)
    >>> result = evaluator.evaluate([[0, 1, 2, 3], [0, 1, 2, 4]])
    >>> result.max_deflection.shape
    (2, 6)
    >>> grasp = go.Grasp(np.array(sites)[:4], [[0, 0, 1.0]] * 4)
    >>> exact = go.stress(part, grasp, element_size=0.03, pad_element_size=0.03)
    >>> bool(np.allclose(result.max_deflection[0], exact.max_deflection, rtol=1e-6))
    True
    """

    def __init__(self, part, candidates="faces", normals=None, accelerations="gravity", factor=1.0,
                 pad_radius=DEFAULT_PAD_RADIUS, exclusion=None, element_size=None, point_loads=(), load_radius=None,
                 load_exclusion=None, max_unknowns=DEFAULT_MAX_UNKNOWNS, pad_nodes=None):
        pad_radius = _checks.positive("pad_radius", pad_radius)
        element_size = part.lengths[0] / 15.0 if element_size is None else _checks.positive("element_size", element_size)
        self.part = part
        self.accelerations = as_accelerations(accelerations, factor)
        self.element_size = element_size
        self.pad_radius = pad_radius
        self.exclusion = 2.0 * pad_radius if exclusion is None else _checks.nonnegative("exclusion", exclusion)
        self.model = shell_model(part, element_size=element_size, pad_radius=pad_radius, pad_element_size=element_size,
                                 point_loads=point_loads, load_radius=load_radius, max_unknowns=max_unknowns)
        model = self.model
        self.load_exclusion = self.exclusion if load_exclusion is None else _checks.nonnegative("load_exclusion", load_exclusion)
        self.points, self.normals, self.faces = self._sites(part, candidates, normals)
        mesh = self.mesh = model.base
        vertices, faces = mesh.vertices, mesh.faces
        n_vertices = len(vertices)
        # pieces of the sheet, per vertex
        n_pieces = int(mesh.labels.max()) + 1
        vertex_piece = np.zeros(n_vertices, dtype=np.int64)
        vertex_piece[faces.ravel()] = np.repeat(mesh.labels, 3)
        self.n_pieces = n_pieces
        # the vertices each site holds (the rule of graspopt.fem.mesh.held_vertices, per clamp)
        contact_faces = self._contact_faces(mesh)
        # the Green's functions of the condensed unknowns: (|C|, N) floats, one and a half copies
        limit = min(MAX_CONDENSED, int(MAX_GREEN_BYTES / (1.5 * 8 * 6 * n_vertices)))
        whole = None
        if isinstance(pad_nodes, str):
            if pad_nodes != "auto":
                raise GraspoptError(f"pad_nodes: expected None, 'auto' or a positive int, got {pad_nodes!r}")
            whole = self._held(mesh, vertex_piece, contact_faces)
            union = np.unique(np.concatenate(whole[0]))
            # bounded only where the whole patches do not fit, or would make each layout's system large
            if 6 * len(union) > limit or max(len(h) for h in whole[0]) > MAX_PAD_VERTICES:
                density = PAD_NODES_PER_PAD * mesh.elements.area.sum() / (np.pi * pad_radius**2)
                pad_nodes = max(1, min(int(0.9 * limit / 6), int(np.ceil(density))))
            else:
                pad_nodes = None
        elif pad_nodes is not None:
            pad_nodes = _checks.count("pad_nodes", pad_nodes, 1)
        self.pad_nodes = pad_nodes
        if pad_nodes is None and whole is not None:
            self.held, self.site_piece = whole
        else:
            anchors = None if pad_nodes is None else _spread(vertices, min(pad_nodes, n_vertices))
            self.held, self.site_piece = self._held(mesh, vertex_piece, contact_faces, anchors)
        n_sites = len(self.points)
        width = max(len(h) for h in self.held)
        self._site_vertices = np.full((n_sites, width), -1, dtype=np.int64)
        for i, h in enumerate(self.held):
            self._site_vertices[i, :len(h)] = h
        union = np.unique(np.concatenate(self.held))
        self.condensed = 6 * len(union)
        if self.condensed > limit:
            raise _TooManyUnknowns(limit,
                f"candidates: the pads of the {n_sites} candidate sites hold {len(union)} mesh vertices "
                f"({self.condensed} unknowns, more than {limit} for a mesh of {n_vertices} vertices); "
                "pass fewer candidates or a larger element_size"
            )
        self._vertex_position = np.full(n_vertices, -1, dtype=np.int64)
        self._vertex_position[union] = np.arange(len(union))
        condensed_dofs = (6 * union[:, None] + np.arange(6)).ravel()
        # the generalised inverse: six well-spread translation unknowns fixed per piece
        modes = _rigid_modes(vertices, vertex_piece, n_pieces)
        fixed = []
        for piece in range(n_pieces):
            translation = (6 * np.flatnonzero(vertex_piece == piece)[:, None] + np.arange(3)).ravel()
            block = modes[translation][:, 6 * piece:6 * piece + 6]
            _, _, pivots = scipy.linalg.qr(block.T, mode="economic", pivoting=True)
            fixed.append(translation[pivots[:6]])
        fixed = np.sort(np.concatenate(fixed))
        size = 6 * n_vertices
        free = np.setdiff1d(np.arange(size), fixed)
        solve = _factorize(mesh.stiffness[free][:, free])
        self._free, self._solve, self._modes = free, solve, modes
        forces = model.load_vectors(mesh, self.accelerations)  # (N, k)
        self._forces = forces
        self._base = self._pseudo_solve(forces)  # K+ f, (N, k)
        # K+ E_C by blocks of columns, stored transposed, (|C|, N): K+ is symmetric
        self._green = np.empty((len(condensed_dofs), size))
        for start in range(0, len(condensed_dofs), GREEN_BLOCK):
            columns = condensed_dofs[start:start + GREEN_BLOCK]
            unit = np.zeros((size, len(columns)))
            unit[columns, np.arange(len(columns))] = 1.0
            self._green[start:start + len(columns)] = self._pseudo_solve(unit).T
        compliance = self._green[:, condensed_dofs]  # W transposed, (|C|, |C|)
        self._compliance = 0.5 * (compliance + compliance.T)
        self._translations = (6 * np.arange(n_vertices)[:, None] + np.arange(3)).ravel()
        self._green_translations = np.ascontiguousarray(self._green[:, self._translations])
        self._stress_operator = _stress_operator(model, mesh)  # (e, 36, 18)
        self._modes_c = modes[condensed_dofs]  # (|C|, 6p)
        self._base_c = self._base[condensed_dofs]  # (|C|, k)
        self._load_balance = modes.T @ forces  # R^T f, (6p, k)
        # exclusion zones of max_von_mises
        radius = (self.pad_radius + self.exclusion) * (1.0 + TIE)
        self._near = np.linalg.norm(vertices[None] - self.points[:, None], axis=2) <= radius  # (c, v)
        load_points = model._load_points
        if len(load_points):
            load_near = np.linalg.norm(vertices[None] - load_points[:, None], axis=2) <= (
                model.load_radius + self.load_exclusion) * (1.0 + TIE)
            self._load_counted = ~load_near.any(axis=0)
        else:
            self._load_counted = np.ones(n_vertices, dtype=bool)

    # -- set-up ------------------------------------------------------------------------------

    @staticmethod
    def _sites(part, candidates, normals):
        if isinstance(candidates, str):
            if candidates != "faces":
                raise GraspoptError(f"candidates: expected 'faces', (c,) face indices or (c, 3) points, got {candidates!r}")
            candidates = np.arange(len(part.mesh.faces))
        candidates = np.asarray(candidates)
        if candidates.ndim == 1 and np.issubdtype(candidates.dtype, np.integer):
            if len(candidates) == 0 or candidates.min() < 0 or candidates.max() >= len(part.mesh.faces):
                raise GraspoptError(f"candidates: face indices must lie in [0, {len(part.mesh.faces)})")
            faces = candidates.astype(np.int64)
            points = np.asarray(part.face_centroids, dtype=float)[faces]
            site_normals = np.asarray(part.mesh.face_normals, dtype=float)[faces] if normals is None else normals
        else:
            points = _checks.finite_array("candidates", candidates)
            if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
                raise GraspoptError(f"candidates: expected (c, 3) points, got shape {points.shape}")
            if normals is None:
                raise GraspoptError("normals: point candidates need their (c, 3) clamp normals")
            faces, site_normals = None, normals
        site_normals = _checks.finite_array("normals", site_normals).reshape(-1, 3)
        if len(site_normals) != len(points):
            raise GraspoptError(f"normals: expected {len(points)} normals, got {len(site_normals)}")
        site_normals = site_normals / np.linalg.norm(site_normals, axis=1, keepdims=True)
        return points, site_normals, faces

    def _contact_faces(self, mesh):
        """(c,) int: the triangle of the mesh under each site (checked within ``pad_radius``)."""
        triangles = mesh.vertices[mesh.faces]
        found = []
        chunk = max(1, 200_000 // len(triangles))
        for start in range(0, len(self.points), chunk):
            points = self.points[start:start + chunk]
            nearest = trimesh.triangles.closest_point(np.tile(triangles, (len(points), 1, 1)),
                                                      np.repeat(points, len(triangles), axis=0))
            gaps = np.linalg.norm(nearest - np.repeat(points, len(triangles), axis=0), axis=1).reshape(len(points), -1)
            for i in range(len(points)):
                face = int(np.argmin(gaps[i]))
                if gaps[i, face] > self.pad_radius:
                    raise GraspoptError(f"candidates[{start + i}] lies {gaps[i, face]:.3g} m from the part's surface, "
                                        f"farther than pad_radius={self.pad_radius:.3g} m")
                found.append(face)
        return np.array(found, dtype=np.int64)

    def _held(self, mesh, vertex_piece, contact_faces, anchors=None):
        """The vertices each site's pad holds (the whole patch, or only ``anchors``), and its piece.

        The patch: the vertices within ``pad_radius`` facing the clamp on the contact's piece,
        and the corners of the triangle under the contact. With ``anchors``: those of the patch
        that are anchors, or else the nearest anchor facing the clamp on the piece.
        """
        vertices, faces = mesh.vertices, mesh.faces
        allowed = np.ones(len(vertices), dtype=bool)
        if anchors is not None:
            allowed[:] = False
            allowed[anchors] = True
        held = []
        pieces = mesh.labels[contact_faces]
        for i, (point, normal, face, piece) in enumerate(zip(self.points, self.normals, contact_faces, pieces)):
            distance = np.linalg.norm(vertices - point, axis=1)
            compatible = (np.abs(mesh.normals @ normal) >= PAD_NORMAL_COS) & (vertex_piece == piece) & allowed
            keep = (distance <= self.pad_radius * (1.0 + TIE)) & compatible
            if anchors is None:
                keep[faces[face]] = True
            elif not keep.any():
                if not compatible.any():
                    raise GraspoptError(f"candidates[{i}]: no pad node on its piece faces its normal; raise pad_nodes")
                keep[np.flatnonzero(compatible)[np.argmin(distance[compatible])]] = True
            held.append(np.flatnonzero(keep))
        return held, np.asarray(pieces, dtype=np.int64)

    def _pseudo_solve(self, right):
        """``K+ right`` for (N, m) right-hand sides."""
        out = np.zeros_like(right, dtype=float)
        if right.shape[1]:
            out[self._free] = self._solve(np.ascontiguousarray(right[self._free]))
        return out

    def _surface_von_mises(self, displacement):
        """(2, v, m) von Mises stress on the bottom and top faces at the vertices (as
        :meth:`ShellModel.surface_von_mises`) of (N, m) displacement fields."""
        mesh = self.mesh
        n_faces, m = len(mesh.faces), displacement.shape[1]
        on_elements = displacement[mesh.dofs]  # (e, 18, m)
        tensors = np.matmul(self._stress_operator, on_elements).reshape(n_faces, 6, 6, m)  # (e, component, surface x corner, m)
        xx, yy, zz, xy, yz, zx = (tensors[:, i] for i in range(6))
        corner = np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy**2 + yz**2 + zx**2))
        corner = corner.reshape(n_faces, 2, 3, m).transpose(0, 2, 1, 3).reshape(3 * n_faces, 2 * m)
        return np.asarray(mesh.averaging @ corner).reshape(-1, 2, m).transpose(1, 0, 2)

    # -- evaluation --------------------------------------------------------------------------

    def _layouts(self, layouts):
        layouts = np.asarray(layouts)
        if layouts.ndim == 1:
            layouts = layouts[None]
        if layouts.ndim != 2 or not np.issubdtype(layouts.dtype, np.integer):
            raise GraspoptError(f"layouts: expected (B, n) int site indices, got shape {layouts.shape}")
        if layouts.size and (layouts.min() < 0 or layouts.max() >= len(self.points)):
            raise GraspoptError(f"layouts: site indices must lie in [0, {len(self.points)})")
        return layouts.astype(np.int64)

    def displacements(self, layouts, outputs=None):
        """Displacements of a batch of layouts on the evaluator's mesh.

        Parameters
        ----------
        layouts : (B, n) int
            Site indices of each layout.
        outputs : (o,) int, optional
            Only these unknowns of the field (default all ``N = 6 v``).

        Returns
        -------
        displacement : (N, B, k) float
            (``(o, B, k)`` with ``outputs``.) All six unknowns of every mesh vertex (``N = 6 v``), per layout and load case.
        valid : (B,) bool
            Layouts holding every connected piece (the others' fields are ``nan``).
        """
        layouts = self._layouts(layouts)
        batch, k = len(layouts), self.accelerations.shape[0]
        n_modes = 6 * self.n_pieces
        vertices = self._site_vertices[layouts].reshape(batch, -1)  # (B, n h), -1 padded
        vertices = np.sort(vertices, axis=1)
        vertices[:, 1:][vertices[:, 1:] == vertices[:, :-1]] = -1  # drop repeats (overlapping pads)
        vertices = -np.sort(-vertices, axis=1)  # held vertices first, padding last
        vertices = vertices[:, :max(1, int((vertices >= 0).sum(axis=1).max(initial=0)))]  # pad to this batch's largest
        present = vertices >= 0
        covered = np.zeros((batch, self.n_pieces), dtype=bool)
        np.put_along_axis(covered, self.site_piece[layouts], True, axis=1)
        valid = covered.all(axis=1)
        position = np.where(present, self._vertex_position[np.maximum(vertices, 0)], 0)
        index = (6 * position[:, :, None] + np.arange(6)).reshape(batch, -1)  # into C
        mask = np.repeat(present, 6, axis=1) & valid[:, None]
        size = index.shape[1]
        system = np.zeros((batch, size + n_modes, size + n_modes))
        block = self._compliance[index[:, :, None], index[:, None, :]]
        system[:, :size, :size] = np.where(mask[:, :, None] & mask[:, None, :], block, 0.0)
        diagonal = np.arange(size)
        system[:, diagonal, diagonal] += ~mask  # padding: lambda = 0
        coupling = np.where(mask[:, :, None], self._modes_c[index], 0.0)
        system[:, :size, size:] = coupling
        system[:, size:, :size] = np.swapaxes(coupling, 1, 2)
        system[~valid, size:, size:] = np.eye(n_modes)
        right = np.zeros((batch, size + n_modes, k))
        right[:, :size] = -np.where(mask[:, :, None], self._base_c[index], 0.0)
        right[:, size:] = -self._load_balance[None]
        right[~valid] = 0.0
        solution = np.linalg.solve(system, right)
        reactions, alpha = solution[:, :size], solution[:, size:]
        # the field: u = K+ f + K+ E_D lambda + R alpha, with K+ E_C precomputed (rows C of K+)
        rows = np.broadcast_to(np.arange(batch)[:, None, None] * k + np.arange(k)[None, None], reactions.shape)
        columns = np.broadcast_to(index[:, :, None], reactions.shape)
        full = np.broadcast_to(mask[:, :, None], reactions.shape)
        scattered = sparse.csr_matrix((reactions[full], (rows[full], columns[full])), shape=(batch * k, len(self._green)))
        if outputs is None:
            green, base, modes = self._green, self._base, self._modes
        elif outputs is self._translations:
            green, base, modes = self._green_translations, self._base[outputs], self._modes[outputs]
        else:
            green, base, modes = self._green[:, outputs], self._base[outputs], self._modes[outputs]
        displacement = np.asarray(scattered @ green).reshape(batch, k, -1).transpose(2, 0, 1)
        displacement += base[:, None, :] + np.einsum("nm,bmk->nbk", modes, alpha)
        displacement[:, ~valid] = np.nan
        return displacement, valid

    def evaluate(self, layouts, stress=True, batch=32):
        """Largest sag and von Mises stress of each layout under every load case.

        Parameters
        ----------
        layouts : (B, n) int
            Site indices of each layout (a single (n,) layout is a batch of one).
        stress : bool
            Also compute the von Mises stresses (else they are ``nan``; about 3x faster).
        batch : int
            Layouts per vectorised step (bounds the memory to about ``batch * 40 * N * k``
            bytes).

        Returns
        -------
        result : LayoutResult
            ``max_deflection``, ``max_von_mises``, ``max_von_mises_sheet`` (B, k), ``valid`` (B,).

        Examples
        --------
        >>> import numpy as np, graspopt as go
        >>> part = go.load_problem("sheet").part
        >>> evaluator = go.fem.LayoutEvaluator(part, np.arange(0, len(part.mesh.faces), 25))
        >>> rng = np.random.default_rng(0)
        >>> layouts = np.stack([rng.choice(len(evaluator.points), 4, replace=False) for _ in range(10)])
        >>> result = evaluator.evaluate(layouts)
        >>> result.max_deflection.shape, result.max_von_mises.shape
        ((10, 6), (10, 6))
        """
        layouts = self._layouts(layouts)
        batch = _checks.count("batch", batch, 1)
        total, k = len(layouts), self.accelerations.shape[0]
        deflection = np.full((total, k), np.inf)
        von_mises = np.full((total, k), np.nan)
        sheet = np.full((total, k), np.nan)
        valid = np.zeros(total, dtype=bool)
        n_vertices = len(self.mesh.vertices)
        # layouts in order of how many vertices they hold, so that a batch pads its systems little
        sizes = np.array([len(h) for h in self.held])[layouts].sum(axis=1) if total else np.zeros(0, dtype=np.int64)
        by_size = np.argsort(sizes, kind="stable")
        for start in range(0, total, batch):
            rows = by_size[start:start + batch]
            chunk = layouts[rows]
            b = len(chunk)
            displacement, ok = self.displacements(chunk, None if stress else self._translations)
            valid[rows] = ok
            translation = displacement.reshape(n_vertices, 6, b, k)[:, :3] if stress else displacement.reshape(n_vertices, 3, b, k)
            magnitude = np.sqrt(np.einsum("vibk,vibk->vbk", translation, translation))
            deflection[rows] = np.where(ok[:, None], magnitude.max(axis=0), np.inf)
            if not stress or not ok.any():
                continue
            good = np.flatnonzero(ok)
            surface = self._surface_von_mises(displacement[:, good].reshape(len(displacement), -1))
            surface = surface.reshape(2, n_vertices, len(good), k).transpose(2, 3, 0, 1).reshape(len(good), k, -1)
            counted = ~self._near[chunk[good]].any(axis=1) & self._load_counted[None]  # (g, v)
            counted = np.concatenate([counted, counted], axis=1)[:, None]
            masked = np.where(counted, surface, -np.inf).max(axis=2)
            von_mises[rows[good]] = np.where(np.isfinite(masked), masked, np.nan)
            sheet[rows[good]] = surface.max(axis=2)
        return LayoutResult(deflection, von_mises, sheet, valid)


def pareto_front(sdqm, cost):
    """Indices of the layouts no other beats on both SDQM (higher) and cost (lower).

    Parameters
    ----------
    sdqm, cost : (m,) float

    Returns
    -------
    front : (f,) int
        Sorted by increasing cost.

    Examples
    --------
    >>> pareto_front(np.array([0.5, 0.4, 0.3, 0.45]), np.array([3.0, 2.0, 1.0, 2.5])).tolist()
    [2, 1, 3, 0]
    """
    sdqm, cost = np.asarray(sdqm, float), np.asarray(cost, float)
    order = np.lexsort((-sdqm, cost))
    front, best = [], -np.inf
    for i in order:
        if np.isfinite(cost[i]) and sdqm[i] > best:
            front.append(int(i))
            best = sdqm[i]
    return np.array(front, dtype=np.int64)


class LayoutChoice:
    """The layouts :func:`choose_layout` ranks, best first, with the evidence.

    Attributes
    ----------
    grasps : Grasp
        Batch of the ``r`` best layouts that satisfy the clamp constraints, best first.
    sdqm, max_deflection, max_von_mises : (r,) float
        Their SDQM, largest sag over the load cases (m) and largest von Mises stress (Pa,
        outside the pad exclusion zones; ``nan`` where not computed), on the evaluator's mesh.
    meets_limits : (r,) bool
        Within ``max_deflection`` and ``max_stress`` (all True without limits).
    tradeoff : list of dict
        The Pareto front of SDQM against the largest sag over every feasible layout
        evaluated: ``{"sdqm", "max_deflection", "max_von_mises", "chosen", "rank"}``, by
        increasing sag; ``rank`` is the layout's place in ``grasps`` (None if not kept).
    stress_front : list of dict
        The Pareto front of SDQM against the largest stress, likewise.
    evaluated : int
        Layouts evaluated (sag; stress for the ones that needed it).
    verified : int
        How many layouts :func:`graspopt.stress` re-evaluated (``verify``, over the
        calibration rounds); they come first, ranked by go.stress's values.
    search_limits : dict
        ``{"max_deflection", "max_stress"}`` the evaluator's values were ranked by: the limits
        given, or tighter after the calibration (:func:`choose_layout`).
    seconds : float
    """

    def __init__(self, **fields):
        self.__dict__.update(fields)


def _underestimate(verified, estimated):
    """The largest verified / estimated ratio, at least 1; pairs without a finite positive
    ratio (a zero or NaN estimate) are left out."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(verified, dtype=float) / np.asarray(estimated, dtype=float)
    ratio = ratio[np.isfinite(ratio) & (ratio > 0)]
    return max(1.0, float(ratio.max())) if len(ratio) else 1.0


def choose_layout(part, n_clamps, objective="deflection", constraints=None, m=2000, seed=0, max_deflection=None,
                  max_stress=None, include=None, keep=20, exhaustive_limit=20_000, refine_rounds=30, neighbours=8, starts=8,
                  global_rounds=3, grasp_kwargs=None, evaluator=None, verify=0, calibration_rounds=CALIBRATION_ROUNDS,
                  stress_options=None, surface_samples=0, **evaluator_options) -> LayoutChoice:
    """The clamp layouts that keep the sheet flattest (or least stressed), among feasible ones.

    Candidate sites are the face centroids of ``part.mesh`` that can hold a clamp
    (:meth:`Constraints.contact_feasible`), plus the contacts of ``include`` (e.g. the SDQM
    search's best grasp); when their pads hold more than :data:`MAX_CONDENSED` unknowns, a
    well-spread subset of the face sites (farthest-point sampling) is kept. Every combination of ``n_clamps`` sites is tried when there are at
    most ``exhaustive_limit`` of them, else ``m`` random ones; those the clamp constraints
    reject (:meth:`Constraints.feasible`) are dropped, the rest evaluated exactly with a
    :class:`LayoutEvaluator`; then a multi-start descent: from each of the ``starts`` best
    distinct layouts (differing in at least two sites), one clamp at a time moves to one of its
    ``neighbours`` nearest sites while that improves the layout (at most ``refine_rounds``
    steps), then from the best, one clamp moves to any site while that improves it (the whole
    one-swap neighbourhood, at most ``global_rounds`` steps). The result is a local optimum for
    single-clamp moves, not a certified global one. While no layout is within the limits the
    descent minimises the excess over them (a feasibility phase), so a limit one clamp layout
    can keep is reached from any start.

    With ``verify`` and limits, the limits are on :func:`graspopt.stress`'s values: the
    evaluator's mesh is coarser at the pads, its sag and stress differ from go.stress's (on
    the sheet its sag is about 20 % lower), and the best SDQM within a limit sits on the limit,
    so its verified value is over it. When none of the verified layouts keeps the limits, the
    limits the search ranks by are divided by the largest ratio verified / evaluated seen so
    far and the descent runs again from the best layouts within them, the new best verified
    (at most ``calibration_rounds`` times).

    Parameters
    ----------
    part : Part
    n_clamps : int
    objective : {"deflection", "stress", "constrained", "sdqm"}
        Minimise the largest sag, minimise the largest von Mises stress, or maximise the
        SDQM (``"constrained"``: subject to ``max_deflection`` and ``max_stress``; ``"sdqm"``
        ranks by SDQM alone, within any limits given).
    constraints : Constraints, optional
    m : int
        Random layouts drawn when exhaustive enumeration is too large.
    seed : int
    max_deflection : float, optional
        Largest allowed sag, m.
    max_stress : float, optional
        Largest allowed von Mises stress, Pa (e.g. yield / safety factor).
    include : Grasp, optional
        Contacts added to the sites (with ``faces``), and their layout to the evaluated ones.
    keep : int
        Layouts returned, best first.
    exhaustive_limit : int
    refine_rounds, neighbours, starts, global_rounds : int
        Steps of the nearest-site descent, nearest sites per clamp, its starting layouts, and
        steps of the any-site descent (0 skips it).
    grasp_kwargs : dict, optional
        Contact model of the grasps (``contact``, ``mu``, ``cone_edges``).
    evaluator : LayoutEvaluator, optional
        Reuse one built on the same sites.
    verify : int
        Re-evaluate this many of the best layouts with :func:`graspopt.stress` on its own
        (pad-refined) mesh and rank those by the verified values (their ``max_deflection``
        and ``max_von_mises`` are then go.stress's). Useful when the evaluator's mesh is
        coarse next to the pads (its pad is the patch of mesh vertices it holds).
    calibration_rounds : int
        Most re-searches with limits tightened by the verified / evaluated ratios (with
        ``verify`` and limits; 0: none).
    surface_samples : int
        Continuous refinement on the surface (0: none): this many random surface points (any
        barycentric position, on the faces within one site spacing of each clamp of the best
        layout) per clamp join the sites, a new evaluator is built on all of them and the
        nearest-site descent runs again from the best layouts, so clamps may leave the face
        centroids. Not with a given ``evaluator``.
    stress_options : dict, optional
        Keyword arguments of the verifying :func:`graspopt.stress` calls (default: those of
        ``evaluator_options`` it takes, the evaluator's ``element_size`` included).
    **evaluator_options
        Passed to :class:`LayoutEvaluator` (``accelerations``, ``factor``, ``element_size``,
        ``pad_radius``, ``point_loads``, ``pad_nodes``, ...); ``pad_nodes`` defaults to
        ``"auto"``: on a fine mesh the pads are a bounded sample of held nodes (then verify
        the winners, ``verify``).

    Returns
    -------
    choice : LayoutChoice

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.load_problem("sheet").part
    >>> flat = go.fem.choose_layout(part, 4, "deflection", m=300, refine_rounds=1, global_rounds=0)
    >>> best = go.fem.choose_layout(part, 4, "sdqm", m=300, refine_rounds=1, global_rounds=0, evaluator=flat.evaluator)
    >>> bool(flat.max_deflection[0] < best.max_deflection[0]), bool(flat.sdqm[0] <= best.sdqm[0])
    (True, True)
    """
    import time

    from ..quality import sdqm as sdqm_measure
    from ..search import combination_chunks, count_combinations

    start = time.perf_counter()
    if objective not in OBJECTIVES:
        raise GraspoptError(f"objective: expected one of {OBJECTIVES}, got {objective!r}")
    n = _checks.count("n_clamps", n_clamps, 1)
    if objective == "constrained" and max_deflection is None and max_stress is None:
        raise GraspoptError("objective='constrained' needs max_deflection or max_stress")
    calibration_rounds = _checks.count("calibration_rounds", calibration_rounds, 0)
    grasp_kwargs = dict(grasp_kwargs or {})
    faces = np.arange(len(part.mesh.faces))
    if constraints is not None and hasattr(constraints, "contact_feasible"):
        faces = faces[np.asarray(constraints.contact_feasible(part, faces), dtype=bool)]
    site_faces, site_bary = _site_table(part, faces, include)
    n_sites = len(site_faces)
    if n_sites < n:
        raise GraspoptError(f"n_clamps: {n} clamps but only {n_sites} candidate sites can hold a clamp")
    points = np.asarray(part.point_at(site_faces, site_bary), dtype=float)
    normals = np.asarray(part.normal_at(site_faces), dtype=float)
    extra = 0 if include is None or include.faces is None else int(np.asarray(include.faces).size)
    evaluator_options = {"pad_nodes": "auto", **evaluator_options}
    given_evaluator = evaluator
    while evaluator is None:
        try:
            evaluator = LayoutEvaluator(part, points, normals=normals, **evaluator_options)
        except _TooManyUnknowns:
            if len(points) - extra <= 2 * n:
                raise
            # too many pads for the dense compliance: keep a well-spread subset of the sites
            subset = _spread(points[:len(points) - extra], max(2 * n, int(0.6 * (len(points) - extra))))
            subset = np.r_[subset, np.arange(len(points) - extra, len(points))]
            site_faces, site_bary = site_faces[subset], site_bary[subset]
            points, normals = points[subset], normals[subset]
    n_sites = len(site_faces)
    rng = np.random.default_rng(seed)
    if count_combinations(n_sites, n) <= exhaustive_limit:
        layouts = np.concatenate(list(combination_chunks(n_sites, n)))
    else:
        layouts = np.sort(np.stack([rng.choice(n_sites, n, replace=False) for _ in range(m)]), axis=1)
    if include is not None and include.faces is not None:
        included = n_sites - np.asarray(include.faces).reshape(-1, n).shape[0] * n + np.arange(
            np.asarray(include.faces).size).reshape(-1, n)
        layouts = np.r_[included, layouts]
    layouts = np.unique(layouts, axis=0)

    def grasps_of(rows):
        return part.grasp(site_faces[rows], site_bary[rows], **grasp_kwargs)

    def feasible(rows):
        if constraints is None or len(rows) == 0:
            return np.ones(len(rows), dtype=bool)
        return np.asarray(constraints.feasible(part, grasps_of(rows)), dtype=bool).reshape(-1)

    need_stress = objective in ("stress", "constrained") or max_stress is not None
    search = _LayoutSearch(evaluator, lambda contacts: sdqm_measure(contacts, part.lengths), feasible, n, objective,
                           max_deflection, max_stress, need_stress)
    search.evaluate(layouts)
    if len(search.feasible_rows()) == 0:
        raise GraspoptError(f"constraints: none of the {len(layouts)} candidate {n}-clamp layouts is feasible")
    distances = np.linalg.norm(points[:, None] - points[None], axis=2)
    nearest = np.argsort(distances, axis=1)[:, 1:neighbours + 1]
    search.descend(nearest, starts, refine_rounds, global_rounds)
    if _checks.count("surface_samples", surface_samples, 0) and given_evaluator is None:
        ranked = search.ranked()[0]
        clamps = ranked[0]
        new_faces, new_bary = _surface_samples(part, faces, points[clamps], distances[clamps, nearest[clamps, 0]],
                                               surface_samples, rng)
        refined = np.r_[points, part.point_at(new_faces, new_bary)]
        refined_normals = np.r_[normals, part.normal_at(new_faces)]
        try:  # the sites so far keep their indices: the samples are appended
            evaluator = LayoutEvaluator(part, refined, normals=refined_normals, **evaluator_options) if len(
                new_faces) else None
        except _TooManyUnknowns:
            evaluator = None  # no room for more pads in the dense compliance: the site layouts stand
        if evaluator is None:
            evaluator = search.evaluator
        else:
            site_faces, site_bary = np.r_[site_faces, new_faces], np.r_[site_bary, new_bary]
            points, normals = refined, refined_normals
            search = _LayoutSearch(evaluator, search.sdqm, feasible, n, objective, max_deflection, max_stress,
                                   need_stress)
            search.evaluate(ranked[:max(keep, starts)])
            distances = np.linalg.norm(points[:, None] - points[None], axis=2)
            nearest = np.argsort(distances, axis=1)[:, 1:neighbours + 1]
            search.descend(nearest, starts, refine_rounds, 0)
    checked = {}  # layout -> go.stress's [sdqm, deflection, worst]
    if verify:
        from .analysis import stress as full_stress

        options = dict(stress_options) if stress_options is not None else {
            key: value for key, value in evaluator_options.items()
            if key in ("accelerations", "factor", "pad_radius", "exclusion", "element_size", "point_loads", "load_radius",
                       "load_exclusion", "max_unknowns")}
        limited = max_deflection is not None or max_stress is not None
        for round_ in range(calibration_rounds + 1 if limited else 1):
            rows, values, _ = search.ranked()
            fresh = [(r, v) for r, v in zip(rows[:verify], values[:verify]) if tuple(r) not in checked]
            for r, v in fresh:
                result = full_stress(part, grasps_of(r[None])[0], **options)
                checked[tuple(r)] = [v[0], float(np.max(result.max_deflection)), float(result.worst)]
            done = np.array(list(checked), dtype=np.int64).reshape(-1, n)
            exact = np.array(list(checked.values()), dtype=float).reshape(-1, 3)
            _, _, kept = _score(objective, exact[:, 0], exact[:, 1], exact[:, 2], max_deflection, max_stress)
            _, _, believed = search.order_key(done)
            if kept.any() or not believed.any() or not fresh or round_ == calibration_rounds:
                break  # (nothing within the limits by the evaluator either: the descent minimised the excess)
            # calibrate: the limits the verified layouts break, in the evaluator's terms
            estimated = search.values(done)
            if max_deflection is not None and np.any(exact[:, 1] > max_deflection):
                search.max_deflection = max_deflection / _underestimate(exact[:, 1], estimated[:, 1])
            if max_stress is not None and np.any(exact[:, 2] > max_stress):
                search.max_stress = max_stress / _underestimate(exact[:, 2], estimated[:, 2])
            search.descend(nearest, starts, refine_rounds, global_rounds)
    rows, values, meets = search.ranked()
    if not need_stress:  # stress of the kept ones and of the fronts, for the report
        search.evaluate(rows[:keep], True)
        every = search.feasible_rows()
        every_values = search.values(every)
        search.evaluate(every[pareto_front(every_values[:, 0], every_values[:, 1])], True)
        rows, values, meets = search.ranked()
    top, top_values, top_meets = rows[:keep], values[:keep], meets[:keep]
    verified = len(checked)
    if verified:  # the verified first, ranked by go.stress's values against the limits given
        done = np.array(list(checked), dtype=np.int64).reshape(-1, n)
        exact = np.array(list(checked.values()), dtype=float).reshape(-1, 3)
        key, excess, kept = _score(objective, exact[:, 0], exact[:, 1], exact[:, 2], max_deflection, max_stress)
        order = np.lexsort((excess, key))
        others = np.array([tuple(r) not in checked for r in top], dtype=bool)
        top = np.r_[done[order], top[others]][:max(keep, verified)]
        top_values = np.r_[exact[order], top_values[others]][:len(top)]
        top_meets = np.r_[kept[order], top_meets[others]][:len(top)]
    rank_of = {tuple(r): i for i, r in enumerate(top)}
    every = search.feasible_rows()
    every_values = search.values(every)

    def front_list(cost_column):
        cost = np.nan_to_num(every_values[:, cost_column], nan=np.inf)
        return [{"sdqm": float(every_values[i, 0]), "max_deflection": float(every_values[i, 1]),
                 "max_von_mises": None if np.isnan(every_values[i, 2]) else float(every_values[i, 2]),
                 "chosen": rank_of.get(tuple(every[i])) == 0, "rank": rank_of.get(tuple(every[i]))}
                for i in pareto_front(every_values[:, 0], cost)]

    return LayoutChoice(
        grasps=grasps_of(top), sdqm=top_values[:, 0], max_deflection=top_values[:, 1], max_von_mises=top_values[:, 2],
        meets_limits=top_meets, layouts=top, tradeoff=front_list(1), stress_front=front_list(2),
        evaluated=len(search.table), seconds=time.perf_counter() - start, evaluator=evaluator, objective=objective,
        sites=len(points), verified=verified,
        search_limits={key: None if value is None else float(value)
                       for key, value in (("max_deflection", search.max_deflection), ("max_stress", search.max_stress))},
    )
