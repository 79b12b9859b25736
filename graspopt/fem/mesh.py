"""The mid-surface mesh of the finite element models: refinement, orientation, held vertices.

Shared by the shell (:mod:`graspopt.fem.shell`) and the solid (:mod:`graspopt.fem.solid`)
models.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
import trimesh
from scipy.sparse.csgraph import connected_components

from .._checks import GraspoptError

__all__ = [
    "DEFAULT_PAD_RADIUS",
    "PAD_NORMAL_COS",
    "TIE",
    "refine_mid_surface",
    "orient_faces",
    "vertex_normals",
    "held_vertices",
    "farther_than",
    "loaded_faces",
]

#: Default radius of a clamp's jaw pad, m (a 20 mm round pad).
DEFAULT_PAD_RADIUS = 0.010

#: A pad only holds sheet whose normal is within this angle (45 degrees) of the clamp's normal.
PAD_NORMAL_COS = float(np.cos(np.radians(45.0)))

#: Relative tolerance of distance comparisons, so that ties (common on regular meshes) fall
#: the same way however the part is placed or rotated.
TIE = 1e-9

#: Growth of the element size with the distance beyond a fine zone.
_GRADING = 1.0


def refine_mid_surface(vertices, faces, zones, element_size):
    """Refine triangles (conforming red-green-blue refinement of scikit-fem) to size targets.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int
    zones : sequence of ((m, 3) float, (float, float), float)
        Each ``(centers, (lo, hi), size)`` asks for triangles no longer than ``size`` at
        distances in ``[lo, hi]`` from one of its centers, graded (slope 1) away from that band.
    element_size : float
        Largest edge anywhere, m (``numpy.inf``: only the zones are refined).

    Returns
    -------
    vertices : (v', 3) float
        The original vertices first, then the new ones (on the original facets).
    faces : (f', 3) int

    Examples
    --------
    >>> v, f = refine_mid_surface(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]), [], 0.3)
    >>> bool(np.linalg.norm(v[f] - v[f][:, [1, 2, 0]], axis=2).max() <= 0.3), len(f) > 16
    (True, True)
    """
    try:
        import skfem
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "graspopt.stress needs scikit-fem; reinstall graspopt (`pip install graspopt`: scikit-fem is a dependency)"
        ) from error
    mesh = skfem.MeshTri1(np.ascontiguousarray(np.asarray(vertices, dtype=float).T), np.ascontiguousarray(np.asarray(faces).T))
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
        marked = np.flatnonzero(edges > target * (1.0 + TIE))
        if len(marked) == 0:
            return p.T.copy(), t.T.copy()
        mesh = mesh.refined(marked)
    raise RuntimeError("mesh refinement did not converge")  # pragma: no cover


def _edge_pairs(faces):
    """Interior edges shared by exactly two faces: (m,) face a, (m,) face b, (m,) bool same direction."""
    n_faces = len(faces)
    directed = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)  # (3f, 2) i -> j
    owner = np.repeat(np.arange(n_faces), 3)
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    key = lo * (int(faces.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    key, owner, forward = key[order], owner[order], (directed[order, 0] == lo[order])
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])
    pair = starts[counts == 2]
    return owner[pair], owner[pair + 1], forward[pair] == forward[pair + 1]


def orient_faces(vertices, faces):
    """Wind the faces of each connected piece consistently, and label the pieces.

    Two faces sharing an edge are consistent when they run along it in opposite directions.
    A graph with two nodes per face (kept, flipped) joins the kept/flipped states that make
    each shared edge consistent; its connected components are the orientations of the pieces
    (or, when a face meets its own flip, a non-orientable piece). Each piece keeps the winding
    of its lowest-numbered face. Only edges with exactly two faces are used; pieces are
    connected through such edges.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int

    Returns
    -------
    faces : (f, 3) int
        Consistently wound.
    labels : (f,) int
        The connected piece of each face, numbered from 0.

    Raises
    ------
    ValueError
        If a piece is not orientable (a Moebius strip).

    Examples
    --------
    >>> square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    >>> faces, labels = orient_faces(square, np.array([[0, 1, 2], [1, 2, 3]]))  # both run 1 -> 2
    >>> faces.tolist(), labels.tolist()
    ([[0, 1, 2], [1, 3, 2]], [0, 0])
    """
    faces = np.asarray(faces, dtype=np.int64)
    n = len(faces)
    a, b, same = _edge_pairs(faces)
    # same direction along the shared edge -> one of the two must flip
    rows = np.r_[a, a + n]
    cols = np.r_[np.where(same, b + n, b), np.where(same, b, b + n)]
    graph = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * n, 2 * n))
    _, state = connected_components(graph, directed=False)
    if np.any(state[:n] == state[n:]):
        raise GraspoptError("part.mesh: the sheet is not orientable (a Moebius strip); it cannot be given a thickness")
    pieces = np.minimum(state[:n], state[n:])  # the same for a face and its flip
    _, labels = np.unique(pieces, return_inverse=True)
    first = np.full(labels.max() + 1, n)
    np.minimum.at(first, labels, np.arange(n))
    flip = state[:n] != state[first[labels]]
    faces = faces.copy()
    faces[flip] = faces[flip][:, [0, 2, 1]]
    return faces, labels.reshape(-1)


def vertex_normals(vertices, faces, check=True):
    """Area-weighted unit vertex normals of consistently wound faces.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int
    check : bool
        Refuse a sheet folding back on itself at a vertex (the normals nearly cancel).

    Returns
    -------
    normals : (v, 3) float

    Examples
    --------
    >>> vertex_normals(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))[0]
    array([0., 0., 1.])
    """
    face_normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    flat = faces.ravel()
    summed = np.stack([np.bincount(flat, np.repeat(face_normals[:, c], 3), len(vertices)) for c in range(3)], axis=1)
    incident = np.bincount(flat, np.repeat(np.linalg.norm(face_normals, axis=1), 3), len(vertices))
    norm = np.linalg.norm(summed, axis=1)
    if check and np.any(norm < 0.25 * incident):
        raise GraspoptError(
            "part.mesh: the sheet folds back on itself or is not orientable at some vertex; "
            "it cannot be given a thickness"
        )
    return summed / np.maximum(norm, np.finfo(float).tiny)[:, None]


def held_vertices(vertices, faces, normals, labels, clamp_points, clamp_normals, pad_radius):
    """Which mid-surface vertices the clamp pads hold.

    A vertex is held when it lies within ``pad_radius`` of a clamp point (in space), on the
    clamp's connected piece of sheet, with its normal within 45 degrees of the clamp's normal
    (either sign: a jaw does not reach around a fold); the corners of the triangle under the
    clamp point always are.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int
    normals : (v, 3) float
        Unit vertex normals.
    labels : (f,) int
        Connected piece of each face.
    clamp_points, clamp_normals : (n, 3) float
    pad_radius : float

    Returns
    -------
    held : (v,) bool

    Raises
    ------
    ValueError
        If a clamp point is farther than ``pad_radius`` from the sheet, or a connected piece
        of the sheet is held by no clamp (its rigid motion would be free).

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    >>> f = np.array([[0, 1, 2], [1, 3, 2]])
    >>> held_vertices(v, f, np.tile([0, 0, 1.0], (4, 1)), np.zeros(2, int), [[0.9, 0.9, 0]], [[0, 0, 1]], 0.2)
    array([False,  True,  True,  True])
    """
    n_vertices = len(vertices)
    held = np.zeros(n_vertices, dtype=bool)
    triangles = vertices[faces]
    for i, (point, normal) in enumerate(zip(np.asarray(clamp_points, float), np.asarray(clamp_normals, float))):
        nearest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], len(faces), axis=0))
        gaps = np.linalg.norm(nearest - point, axis=1)
        face = int(np.argmin(gaps))
        if gaps[face] > pad_radius:
            raise GraspoptError(
                f"grasp.points[{i}] lies {gaps[face]:.3g} m from the part's surface, farther than "
                f"pad_radius={pad_radius:.3g} m"
            )
        in_disc = np.linalg.norm(vertices - point, axis=1) <= pad_radius * (1.0 + TIE)
        aligned = np.abs(normals @ normal) >= PAD_NORMAL_COS
        same_piece = np.zeros(n_vertices, dtype=bool)
        same_piece[faces[labels == labels[face]]] = True
        held |= in_disc & aligned & same_piece
        held[faces[face]] = True
    pieces = np.unique(labels)
    unheld = [piece for piece in pieces if not held[faces[labels == piece]].any()]
    if unheld:
        raise GraspoptError(
            f"grasp: {len(unheld)} of the {len(pieces)} connected pieces of the sheet are held by no "
            "clamp pad, so their rigid motion is free; put a clamp on every piece"
        )
    return held


def farther_than(points, centers, radius):
    """Points farther than ``radius`` from every center (all, if there are none).

    Parameters
    ----------
    points : (n, 3) float
    centers : (m, 3) float
    radius : float

    Returns
    -------
    farther : (n,) bool

    Examples
    --------
    >>> farther_than(np.array([[0, 0, 0], [2, 0, 0.0]]), np.zeros((1, 3)), 1.0)
    array([False,  True])
    """
    if len(centers) == 0:
        return np.ones(len(points), dtype=bool)
    return np.linalg.norm(points[:, None] - centers[None], axis=2).min(axis=1) > radius * (1.0 + TIE)


def loaded_faces(vertices, faces, point, load_radius):
    """The triangles a point load is spread over.

    Those whose centroid lies within ``load_radius`` of ``point`` (in space), and always the
    triangle nearest the point.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int
    point : (3,) float
    load_radius : float

    Returns
    -------
    loaded : (f,) bool

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    >>> loaded_faces(v, np.array([[0, 1, 2], [1, 3, 2]]), np.array([0.9, 0.9, 0]), 0.1)
    array([False,  True])
    """
    triangles = vertices[faces]
    loaded = np.linalg.norm(triangles.mean(axis=1) - point, axis=1) <= load_radius * (1.0 + TIE)
    nearest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], len(faces), axis=0))
    loaded[np.argmin(np.linalg.norm(nearest - point, axis=1))] = True
    return loaded
