"""Grasp quality measures of Sintov & Shapiro: SDQM, AGP, MSV, LBW and VGW.

Every measure takes a leading batch axis: ``m`` grasps of ``n`` contacts are evaluated
together. :func:`sdqm`, :func:`agp` and :func:`msv` are fully vectorised; :func:`lbw` and
:func:`vgw` build all wrench sets at once. :func:`lbw` then grows, per grasp in a compiled
kernel, only the part of the wrench hull the origin's depth needs (exact: certified by the
support function, :mod:`graspopt._wrench_depth`); :func:`vgw` needs the whole hull, one Qhull
call per grasp, built on a thread pool for large batches and kept for the next call.

``MEASURES`` names them for the search functions, e.g. ``evaluate("lbw", grasp, lengths)``.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from . import _checks
from ._compile import kernel_mode, numpy_until_warm, prepare_kernels
from ._checks import GraspoptError
from ._deviations import principal_deviations_numpy, trig_eigenvalues
from .grasp import Grasp

__all__ = [
    "sdqm",
    "agp",
    "msv",
    "lbw",
    "vgw",
    "principal_deviations",
    "symmetric_eigenvalues",
    "hull_area_2d",
    "wrench_rank_full",
    "robust_hull",
    "hull_measures",
    "Measure",
    "MEASURES",
    "evaluate",
    "measure_names",
]

#: Relative tolerance under which a singular value counts as zero (rank tests).
RANK_TOLERANCE = 1e-9


def _points_array(points, name="points", finite=True) -> np.ndarray:
    if isinstance(points, Grasp):
        return points.points
    if finite or not isinstance(points, np.ndarray) or points.dtype != np.float64:
        array = _checks.finite_array(name, points)
    else:
        array = points  # a compiled kernel checks finiteness on the way
    if array.ndim < 2 or array.shape[-1] not in (2, 3):
        raise GraspoptError(f"{name}: expected shape (..., n, d) with d in (2, 3), got {array.shape}")
    if array.shape[-2] < 2:
        raise GraspoptError(f"{name}: a grasp needs at least 2 contacts, got {array.shape[-2]}")
    return array


def as_grasp(grasp) -> Grasp:
    """``grasp`` itself, or a ValueError naming the argument if it is not a :class:`Grasp`."""
    if not isinstance(grasp, Grasp):
        raise GraspoptError(f"grasp: expected a graspopt.Grasp, got {type(grasp).__name__}")
    return grasp


def symmetric_eigenvalues(matrices) -> np.ndarray:
    """Eigenvalues of symmetric 2x2 or 3x3 matrices, in closed form, descending.

    Vectorised replacement for ``numpy.linalg.eigvalsh`` on many small matrices, by
    Smith's trigonometric solution. Near a repeated eigenvalue that formula loses half the
    digits, so those matrices are handed to LAPACK; every eigenvalue is then accurate to
    machine epsilon times the matrix norm.

    Parameters
    ----------
    matrices : (..., d, d) float
        Symmetric, d in {2, 3}.

    Returns
    -------
    eigenvalues : (..., d) float
        Sorted in descending order.

    Examples
    --------
    >>> symmetric_eigenvalues([[2.0, 1.0], [1.0, 2.0]])
    array([3., 1.])
    """
    a = np.asarray(matrices, dtype=float)
    d = a.shape[-1]
    if d == 2:
        mean = 0.5 * (a[..., 0, 0] + a[..., 1, 1])
        half_gap = np.hypot(0.5 * (a[..., 0, 0] - a[..., 1, 1]), a[..., 0, 1])
        return np.stack([mean + half_gap, mean - half_gap], axis=-1)
    if d != 3:
        raise GraspoptError(f"matrices: expected 2x2 or 3x3 matrices, got {a.shape}")
    eigenvalues, near_repeated = trig_eigenvalues(
        a[..., 0, 0], a[..., 1, 1], a[..., 2, 2], a[..., 0, 1], a[..., 0, 2], a[..., 1, 2]
    )
    if np.any(near_repeated):
        eigenvalues[near_repeated] = np.linalg.eigvalsh(a[near_repeated])[..., ::-1]
    return eigenvalues


def _covariance(points: np.ndarray) -> np.ndarray:
    centered = points - points.mean(axis=-2, keepdims=True)
    return np.einsum("...ni,...nj->...ij", centered, centered) / points.shape[-2]


def principal_deviations(points) -> np.ndarray:
    """PCA standard deviations of contact sets (eq. 18), descending.

    Closed forms throughout, with the accuracy of an SVD of the centred contacts: three
    contacts are coplanar, so their third deviation is exactly 0 and the other two come from
    the triangle; larger sets use Smith's eigenvalues and, for nearly flat, collinear or
    symmetric sets, variances measured along closed-form axes. Float batches run in a
    compiled kernel, parallel over grasps (:mod:`graspopt._kernels`); the numpy reference
    computes the same values (to 1e-9 relative, usually to a few ulps).

    Parameters
    ----------
    points : (..., n, d) float
        Contacts, d in {2, 3}.

    Returns
    -------
    deviations : (..., d) float
        Square roots of the eigenvalues of the 1/n covariance, descending.

    Examples
    --------
    >>> principal_deviations([[-1.0, 0.0], [1.0, 0.0]])
    array([1., 0.])
    """
    p = _points_array(points, finite=False)
    kernels = compiled_kernels()
    if kernels is None:
        return principal_deviations_numpy(_checks.finite_array("points", p))
    batch, (n, d) = p.shape[:-2], p.shape[-2:]
    deviations, bad = kernels.principal_deviations(p.reshape((-1, n, d)))
    if bad:
        raise GraspoptError("points: contains NaN or infinite values")
    return deviations.reshape(batch + (d,))


#: ``sdqm(normalize=...)``: what the principal deviations are divided by.
NORMALIZATIONS = ("edges", "half-edges")


def compiled_kernels():
    """The compiled kernel module, imported on first use, or None: without numba, when the
    environment variable GRASPOPT_KERNELS is 0, or while a first run on a cold numba cache
    compiles them in the background (:mod:`graspopt._compile`: the numpy paths give the same
    values meanwhile)."""
    global _KERNELS
    if _KERNELS is False:
        _KERNELS = None
        if kernel_mode() != "0":
            prepare_kernels()
            try:
                from . import _kernels as module
            except ImportError:  # pragma: no cover - numba is a dependency
                module = None
            _KERNELS = module
    if _KERNELS is not None and numpy_until_warm():
        return None
    return _KERNELS


_KERNELS = False


def sdqm(points, lengths, normalize="edges") -> np.ndarray | float:
    """Standard deviation based quality measure (eq. 20).

    The principal standard deviations of the contacts (1/n normalisation), sorted
    descending, each divided by the matching characteristic length sorted descending, and
    averaged. Invariant to rotations, translations and the order of the contacts. Float
    batches run in a compiled kernel, parallel over grasps.

    Parameters
    ----------
    points : (..., n, d) float or Grasp
        Contact points, d in {2, 3}; a leading batch shape gives one value per grasp.
    lengths : (d,) or (..., d) float
        Characteristic lengths of the object (``Part.lengths``), any order, positive.
    normalize : {"edges", "half-edges"}
        What the deviations are divided by: the characteristic lengths themselves
        (``"edges"``, the default), or half of them (``"half-edges"``: the paper's "bounding
        lengths" read as half-extents, exactly twice the value, so that the corners of a
        rectangle score 1).

    Returns
    -------
    quality : float or (...) float

    Examples
    --------
    >>> round(sdqm([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], lengths=[2, 1, 0.002]), 12)
    0.333333333333
    >>> round(sdqm([[0, 0], [2, 0], [2, 1], [0, 1]], lengths=[2, 1], normalize="half-edges"), 12)
    1.0
    """
    if normalize not in NORMALIZATIONS:
        raise GraspoptError(f"normalize: expected 'edges' or 'half-edges', got {normalize!r}")
    p = _points_array(points, finite=False)
    b = sdqm_divisors(lengths, p.shape[-1], normalize)
    kernels = compiled_kernels()
    if kernels is None or b.ndim != 1:
        quality = (principal_deviations(p) / b).mean(axis=-1)
    else:
        batch, (n, d) = p.shape[:-2], p.shape[-2:]
        quality, bad = kernels.sdqm(p.reshape((-1, n, d)), b)
        if bad:
            raise GraspoptError("points: contains NaN or infinite values")
        quality = quality.reshape(batch)
    return float(quality) if quality.ndim == 0 else quality


def sdqm_divisors(lengths, d, normalize="edges") -> np.ndarray:
    """What :func:`sdqm` divides the sorted deviations by: the lengths sorted descending (halved
    for ``normalize="half-edges"``), validated.

    Parameters
    ----------
    lengths : (d,) or (..., d) float
    d : int
        Dimension of the points.
    normalize : {"edges", "half-edges"}

    Returns
    -------
    divisors : (d,) or (..., d) float
    """
    if normalize not in NORMALIZATIONS:
        raise GraspoptError(f"normalize: expected 'edges' or 'half-edges', got {normalize!r}")
    if isinstance(lengths, np.ndarray) and lengths.shape == (d,) and lengths.dtype == np.float64:
        values = sorted(lengths.tolist(), reverse=True)  # the common case, without numpy overheads
        if all(math.isfinite(v) and v > 0 for v in values):
            half = 0.5 if normalize == "half-edges" else 1.0
            return np.array([half * v for v in values])
    try:
        b = np.asarray(lengths, dtype=float)
    except (TypeError, ValueError):
        raise GraspoptError(f"lengths: expected {d} positive characteristic lengths, got {lengths!r}") from None
    if b.shape[-1:] != (d,):
        raise GraspoptError(f"lengths: expected shape ({d},) to match {d}D points, got {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise GraspoptError("lengths: characteristic lengths must be positive and finite")
    b = -np.sort(-b, axis=-1)
    return 0.5 * b if normalize == "half-edges" else b


def _sdqm_numpy(points, lengths, normalize="edges") -> np.ndarray | float:
    """Reference :func:`sdqm` on :func:`principal_deviations_numpy` (tests and benchmarks)."""
    b = -np.sort(-np.asarray(lengths, dtype=float), axis=-1)
    if normalize == "half-edges":
        b = 0.5 * b
    quality = (principal_deviations_numpy(_points_array(points)) / b).mean(axis=-1)
    return float(quality) if quality.ndim == 0 else quality


def hull_area_2d(points) -> np.ndarray | float:
    """Area of the convex hull of small planar point sets, vectorised over sets.

    An edge (i, j) is a counter-clockwise hull edge when no point lies to its right and
    no collinear point lies beyond its ends; the shoelace sum over those edges is the area.
    Costs O(n^3) per set, which for the contact counts of a grasp beats a Qhull call.

    Parameters
    ----------
    points : (..., n, 2) float

    Returns
    -------
    area : float or (...) float
        0 for collinear or coincident points.

    Examples
    --------
    >>> hull_area_2d([[0, 0], [2, 0], [1, 0.5], [2, 1], [0, 1]])
    2.0
    """
    p = np.asarray(points, dtype=float)
    batch = p.shape[:-2]
    n = p.shape[-2]
    flat = p.reshape(-1, n, 2)
    flat = flat - flat.mean(axis=1, keepdims=True)
    area = np.empty(len(flat))
    chunk = max(1, 4_000_000 // max(n**3, 1))
    for lo in range(0, len(flat), chunk):
        area[lo : lo + chunk] = _hull_area_block(flat[lo : lo + chunk])
    shaped = area.reshape(batch)
    return float(shaped) if shaped.ndim == 0 else shaped


def _hull_area_block(p: np.ndarray) -> np.ndarray:
    scale_sq = np.maximum((p**2).sum(axis=2).max(axis=1), 1e-300)
    tol = 1e-12 * scale_sq[:, None, None, None]
    edge = rel = p[:, None, :, :] - p[:, :, None, :]  # edge[m, i, j] = p_j - p_i, rel[m, i, k] = p_k - p_i
    cross = edge[:, :, :, None, 0] * rel[:, :, None, :, 1] - edge[:, :, :, None, 1] * rel[:, :, None, :, 0]
    length_sq = (edge**2).sum(axis=3)  # (m, i, j)
    along = (edge[:, :, :, None, :] * rel[:, :, None, :, :]).sum(axis=4)  # (m, i, j, k)
    collinear = np.abs(cross) <= tol
    beyond = (along < -tol) | (along > length_sq[..., None] + tol)
    valid = np.all((cross >= -tol) & ~(collinear & beyond), axis=3)
    # an endpoint coinciding with an earlier point would count its edges twice
    coincident = (rel**2).sum(axis=3) <= tol[:, :, :, 0]
    shadowed = np.any(np.tril(coincident.transpose(0, 2, 1), k=-1), axis=2)  # (m, n)
    valid &= length_sq > tol[..., 0]
    valid &= ~shadowed[:, :, None] & ~shadowed[:, None, :]
    shoelace = p[:, :, None, 0] * p[:, None, :, 1] - p[:, :, None, 1] * p[:, None, :, 0]
    return 0.5 * np.where(valid, shoelace, 0.0).sum(axis=(1, 2))


def _plane_frame_pca(p: np.ndarray) -> np.ndarray:
    """(..., 2, 3) orthonormal in-plane axes of each contact set's best-fit plane."""
    _, vectors = np.linalg.eigh(_covariance(p))
    return np.stack([vectors[..., :, 2], vectors[..., :, 1]], axis=-2)


def agp(points, plane="pca", seed=None) -> np.ndarray | float:
    """Area of the grasp polygon (eqs. 10-12).

    Three contacts give the triangle's area. More contacts give the area of the convex hull
    of the contacts in the plane (2D) or projected onto a plane (3D):

    * ``plane="pca"``: the contacts' best-fit plane (frame invariant; ours);
    * ``plane="random"``: the plane of three randomly chosen contacts (the paper's choice
      after Supuk et al.), seeded by ``seed``. A collinear triple defines no plane; such a
      grasp falls back to the best-fit plane.

    Parameters
    ----------
    points : (..., n, d) float or Grasp
    plane : {"pca", "random"}
    seed : int or numpy.random.Generator, optional
        For ``plane="random"``.

    Returns
    -------
    area : float or (...) float
        In squared units of ``points``; 0 for two contacts or collinear contacts.

    Raises
    ------
    GraspoptError
        More than :data:`MAX_AGP_CONTACTS` contacts, or an area beyond the float range.

    Examples
    --------
    >>> agp([[0, 0, 0], [2, 0, 0], [0, 1, 0]])
    1.0
    >>> agp([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]])
    2.0
    """
    p = _points_array(points)
    if plane not in ("pca", "random"):
        raise GraspoptError(f"plane: expected 'pca' or 'random', got {plane!r}")
    n, d = p.shape[-2], p.shape[-1]
    if n > MAX_AGP_CONTACTS:
        raise GraspoptError(
            f"points: {n} contacts is more than the limit of {MAX_AGP_CONTACTS} for agp "
            "(graspopt.quality.MAX_AGP_CONTACTS); pass fewer contacts"
        )
    # in units of a power of two of the largest coordinate: exact, and neither the squares of
    # 1e150 m nor of 1e-200 m leave the float range before the area is scaled back
    p, scale = _unit_scaled(p)
    if n == 2:
        area = np.zeros(p.shape[:-2])
    elif n == 3:
        e1, e2 = p[..., 1, :] - p[..., 0, :], p[..., 2, :] - p[..., 0, :]
        if d == 2:
            area = 0.5 * np.abs(e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0])
        else:
            area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=-1)
    elif d == 2:
        area = np.asarray(_polygon_area(p))
    else:
        frame = _plane_frame_pca(p)
        if plane == "random":
            frame = _random_plane_frames(p, frame, _checks.generator(seed))
        local = np.einsum("...ni,...ki->...nk", p - p.mean(axis=-2, keepdims=True), frame)
        area = np.asarray(_polygon_area(local))
    with np.errstate(over="ignore"):
        area = area * scale**2
    if not np.all(np.isfinite(area)):
        raise GraspoptError(
            "points: the grasp polygon's area is beyond the float range (coordinates near 1e154 or more); "
            "use larger units"
        )
    return float(area) if np.ndim(area) == 0 else area


#: Most contacts per grasp :func:`agp` accepts. Up to :data:`_SMALL_HULL` contacts the
#: vectorised O(n^3) hull is used, beyond it Qhull per grasp (O(n log n) time, O(n) memory).
MAX_AGP_CONTACTS = 100_000
_SMALL_HULL = 32


def _unit_scaled(p):
    """``p / s`` and ``s`` (...), with ``s`` the power of two at or above each set's largest |coordinate|."""
    largest = np.abs(p).max(axis=(-2, -1))
    _, exponent = np.frexp(np.where(largest > 0, largest, 1.0))
    scale = np.ldexp(1.0, exponent)
    return p / scale[..., None, None], scale


def _polygon_area(p):
    """Convex-hull area of planar sets (..., n, 2): vectorised for small n, Qhull beyond."""
    n = p.shape[-2]
    if n <= _SMALL_HULL:
        return hull_area_2d(p)
    from scipy.spatial import ConvexHull, QhullError

    flat = p.reshape(-1, n, 2)
    area = np.zeros(len(flat))
    for g, points in enumerate(flat):  # large contact sets only: one hull each
        spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if spread[1] <= 1e-12 * max(spread[0], 1e-300):
            continue  # collinear or coincident: area 0
        try:
            area[g] = ConvexHull(points).volume
        except QhullError:
            area[g] = 0.0
    area = area.reshape(p.shape[:-2])
    return float(area) if area.ndim == 0 else area


def _random_plane_frames(p, fallback, rng):
    batch, n = p.shape[:-2], p.shape[-2]
    keys = rng.random(batch + (n,))
    triple = np.argsort(keys, axis=-1)[..., :3]
    chosen = np.take_along_axis(p, triple[..., None], axis=-2)
    e1 = chosen[..., 1, :] - chosen[..., 0, :]
    normal = np.cross(e1, chosen[..., 2, :] - chosen[..., 0, :])
    normal_len = np.linalg.norm(normal, axis=-1)
    scale_sq = (np.linalg.norm(p - p.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)) ** 2
    ok = normal_len > 1e-12 * np.maximum(scale_sq, 1e-300)
    e1 = e1 / np.where(np.linalg.norm(e1, axis=-1, keepdims=True) > 0, np.linalg.norm(e1, axis=-1, keepdims=True), 1.0)
    unit_normal = normal / np.where(ok, normal_len, 1.0)[..., None]
    e2 = np.cross(unit_normal, e1)
    frame = np.stack([e1, e2], axis=-2)
    return np.where(ok[..., None, None], frame, fallback)


def msv(grasp, center=None, torque_scale="radius") -> np.ndarray | float:
    """Minimum singular value of the grasp matrix (eq. 13).

    Parameters
    ----------
    grasp : Grasp
        Single or batched; one ``[I; skew(p - center) / L]`` block per contact.
    center : (d,) float, optional
        Torque reference (default: the grasp's centre, see :meth:`Grasp.wrench_center`).
    torque_scale : "radius" or float
        Torque length L; ``"radius"`` makes the value unit invariant.

    Returns
    -------
    value : float or (...) float
        0 when the grasp matrix is rank deficient (e.g. two or collinear contacts): singular
        values below :data:`RANK_TOLERANCE` times the largest count as zero, as in
        :func:`wrench_rank_full`.

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]], [[0, 0, 1]] * 3)
    >>> round(go.msv(g), 4)
    1.2247
    """
    g = as_grasp(grasp)
    matrix = g.grasp_matrix(center, torque_scale)
    rows, columns = matrix.shape[-2:]
    singular = np.linalg.svd(matrix, compute_uv=False)
    if columns < rows:  # fewer force components than wrench dimensions: never full rank
        value = np.zeros(singular.shape[:-1])
    else:
        smallest = singular[..., -1]
        value = np.where(smallest > RANK_TOLERANCE * singular[..., 0], smallest, 0.0)
    return float(value) if value.ndim == 0 else value


def wrench_rank_full(wrenches) -> np.ndarray:
    """Whether wrench sets span the whole wrench space.

    Parameters
    ----------
    wrenches : (..., h, w) float

    Returns
    -------
    full : (...) bool
        True where the smallest singular value exceeds :data:`RANK_TOLERANCE` times the
        largest.
    """
    w = np.asarray(wrenches, dtype=float)
    singular = np.linalg.svd(w, compute_uv=False)
    return singular[..., -1] > RANK_TOLERANCE * singular[..., 0]


#: Qhull options tried in turn: the defaults, then a search of all points for the initial
#: simplex ("Qs"), then joggled input ("QJ", facets accurate to about 1e-11 of the input).
HULL_OPTIONS = (None, "Qs", "QJ")


def robust_hull(points):
    """The Qhull convex hull of full-rank points, retrying on precision errors.

    Thin but valid wrench sets (a narrow triangle of clamps) can make Qhull's default
    options fail; the retries in :data:`HULL_OPTIONS` recover them rather than reporting
    a force-closure grasp as degenerate.

    Parameters
    ----------
    points : (h, w) float

    Returns
    -------
    hull : scipy.spatial.ConvexHull or None
        None when every attempt failed (a flat set).
    """
    for options in HULL_OPTIONS:
        try:
            return ConvexHull(points, qhull_options=options)
        except QhullError:
            continue
    return None


#: Wrench sets per batch above which the hulls are built on a thread pool (Qhull releases the GIL).
THREADED_HULLS = 8
#: How many recent batches of hull results are kept (see :func:`hull_measures`).
_HULL_CACHE_SIZE = 8
_hull_cache: OrderedDict = OrderedDict()
_hull_cache_lock = threading.Lock()


def _one_hull(wrenches: np.ndarray) -> tuple[float, float]:
    """(distance from the origin to the nearest facet or 0, volume) of one full-rank wrench set."""
    hull = robust_hull(wrenches)
    if hull is None:
        return 0.0, 0.0
    offsets = hull.equations[:, -1]
    scale = np.abs(wrenches).max()
    inside = bool(np.all(offsets < -RANK_TOLERANCE * scale))
    return (float(-offsets.max()) if inside else 0.0), float(hull.volume)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _hull_quantities(wrenches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth of the origin (the full-hull LBW) and volume (VGW) of a batch of wrench sets
    (..., h, w), from one Qhull hull each.

    :func:`vgw` uses the volume; the depth is the reference for :func:`lbw`'s expansion (tests
    and benchmarks) and its fallback. The batch's results are kept for the next call on the
    same wrenches: a small cache keyed by the bytes of the wrench array, so equal input gives
    the very same output.
    """
    wrenches = np.ascontiguousarray(wrenches, dtype=float)
    key = (wrenches.shape, hashlib.blake2b(wrenches.tobytes(), digest_size=16).digest())
    with _hull_cache_lock:
        if key in _hull_cache:
            _hull_cache.move_to_end(key)
            distance, volume = _hull_cache[key]
            return distance.copy(), volume.copy()
    batch = wrenches.shape[:-2]
    flat = wrenches.reshape((-1,) + wrenches.shape[-2:])
    full = np.flatnonzero(wrench_rank_full(flat)) if len(flat) else np.zeros(0, dtype=int)
    distance = np.zeros(len(flat))
    volume = np.zeros(len(flat))
    workers = min(_cores(), len(full) // THREADED_HULLS)
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            results = list(pool.map(_one_hull, flat[full], chunksize=max(1, len(full) // (4 * workers))))
    else:
        results = [_one_hull(flat[index]) for index in full]
    if results:
        distance[full], volume[full] = np.array(results).T
    distance, volume = distance.reshape(batch), volume.reshape(batch)
    with _hull_cache_lock:
        _hull_cache[key] = (distance, volume)
        while len(_hull_cache) > _HULL_CACHE_SIZE:
            _hull_cache.popitem(last=False)
    return distance.copy(), volume.copy()


def _depth_kernels():
    """:mod:`graspopt._wrench_depth`, imported on first use (None when the compiled kernels are
    off, see :func:`compiled_kernels`)."""
    if compiled_kernels() is None:
        return None
    from . import _wrench_depth

    return _wrench_depth


def _lbw_values(wrenches: np.ndarray) -> np.ndarray:
    """LBW of a batch of wrench sets (..., h, w): the expanding-polytope depth of the origin,
    the full hull's (:func:`_one_hull`) for the sets the expansion cannot certify."""
    wrenches = np.asarray(wrenches, dtype=float)
    batch = wrenches.shape[:-2]
    flat = wrenches.reshape((-1,) + wrenches.shape[-2:])
    value = np.zeros(len(flat))
    full = np.flatnonzero(wrench_rank_full(flat)) if len(flat) else np.zeros(0, dtype=int)
    kernels = _depth_kernels()
    if kernels is None:
        failed = full
    else:
        value[full], missed = kernels.origin_depth(flat[full], RANK_TOLERANCE)
        failed = full[missed]
    if len(failed):  # the threaded full hulls (and their cache)
        value[failed] = _hull_quantities(flat[failed])[0]
    return value.reshape(batch)


def hull_measures(grasp, center=None, torque_scale="radius") -> tuple:
    """LBW and VGW together: :func:`lbw` and :func:`vgw` of one wrench computation.

    LBW comes from its own exact expansion, not from the full hull VGW builds, so that its
    value does not depend on which measure was asked for first; the expansion costs a few
    per cent of the hull.

    Parameters
    ----------
    grasp : Grasp
        Single or batched.
    center : (d,) float, optional
    torque_scale : "radius" or float

    Returns
    -------
    lbw : float or (...) float
        As :func:`lbw`.
    vgw : float or (...) float
        As :func:`vgw`.

    Examples
    --------
    >>> import graspopt as go
    >>> from graspopt.quality import hull_measures
    >>> g = go.Grasp([[1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]], [[0, 0, 1]] * 3)
    >>> ball, volume = hull_measures(g)
    >>> ball == go.lbw(g) and volume == go.vgw(g)
    True
    """
    g = as_grasp(grasp)
    wrenches = g.primitive_wrenches(center, torque_scale)
    hull_distance, volume = _hull_quantities(wrenches)
    distance = hull_distance if _depth_kernels() is None else _lbw_values(wrenches)
    if distance.ndim == 0:
        return float(distance), float(volume)
    return distance, volume


def lbw(grasp, center=None, torque_scale="radius") -> np.ndarray | float:
    """Largest ball in wrench space: the Ferrari-Canny epsilon quality (eq. 14).

    Radius of the largest origin-centred ball inside the convex hull of the primitive
    wrenches (the L1 grasp wrench space): the smallest distance from the origin to a facet,
    ``min over unit u of max_i <w_i, u>``. Exact without the full hull: an inner polytope of
    some of the wrenches grows at its facet nearest the origin until the support value of
    all wrenches along that facet's normal equals the facet's offset (upper and lower bound
    meet, to 1e-13 of the largest wrench coordinate), in a compiled kernel parallel over
    grasps (:mod:`graspopt._wrench_depth`; the full Qhull hull's value to 1e-12 relative in
    the tests, except where Qhull must joggle its input and is itself 1e-10 off). Wrench sets
    it cannot certify (nearly flat ones), and every set when the compiled kernels are off
    (``GRASPOPT_KERNELS=0``), get the full hull.

    Parameters
    ----------
    grasp : Grasp
        Single or batched.
    center : (d,) float, optional
    torque_scale : "radius" or float

    Returns
    -------
    value : float or (...) float
        0 when the grasp is not force closure (rank-deficient wrench set or origin outside).

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]], [[0, 0, 1]] * 3)
    >>> round(go.lbw(g), 4)
    0.4132
    >>> go.lbw(go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2))
    0.0
    """
    g = as_grasp(grasp)
    value = _lbw_values(g.primitive_wrenches(center, torque_scale))
    return float(value) if value.ndim == 0 else value


def vgw(grasp, center=None, torque_scale="radius") -> np.ndarray | float:
    """Volume of the grasp wrench space: the hull of the primitive wrenches (eq. 15).

    Parameters
    ----------
    grasp : Grasp
        Single or batched.
    center : (d,) float, optional
    torque_scale : "radius" or float

    Returns
    -------
    value : float or (...) float
        0 for a flat (rank-deficient) wrench set.

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]], [[0, 0, 1]] * 3)
    >>> go.vgw(g) > 0
    True
    """
    g = as_grasp(grasp)
    value = _hull_quantities(g.primitive_wrenches(center, torque_scale))[1]
    return float(value) if value.ndim == 0 else value


@dataclass(frozen=True)
class Measure:
    """A named quality measure for the search functions.

    Attributes
    ----------
    name : str
    function : callable
        ``function(grasp, lengths, **options) -> (...) float``; larger is better.
    vectorised : bool
        False when the measure needs a hull per grasp (Qhull, or LBW's expansion).
    points_only : bool
        True when the measure depends on the contact points alone, so that ``function``
        also takes a ``(..., n, d)`` array in place of a grasp.
    description : str
    """

    name: str
    function: Callable
    vectorised: bool
    points_only: bool
    description: str


MEASURES = {
    "sdqm": Measure("sdqm", lambda g, lengths, normalize="edges": sdqm(g, lengths, normalize), True, True,
                    "standard deviation based quality (distribution of the contacts)"),
    "agp": Measure("agp", lambda g, lengths, **kw: agp(g, **kw), True, True,
                   "area of the grasp polygon"),
    "msv": Measure("msv", lambda g, lengths, **kw: msv(g, **kw), True, False,
                   "minimum singular value of the grasp matrix"),
    "lbw": Measure("lbw", lambda g, lengths, **kw: lbw(g, **kw), False, False,
                   "largest ball in wrench space (Ferrari-Canny epsilon)"),
    "vgw": Measure("vgw", lambda g, lengths, **kw: vgw(g, **kw), False, False,
                   "volume of the grasp wrench space"),
}


def measure_names() -> list[str]:
    """Names of the registered measures.

    Examples
    --------
    >>> measure_names()
    ['agp', 'lbw', 'msv', 'sdqm', 'vgw']
    """
    return sorted(MEASURES)


def evaluate(measure, grasp, lengths=None, **options) -> np.ndarray:
    """Evaluate a measure named by string on a (batched) grasp.

    Parameters
    ----------
    measure : str
        One of :func:`measure_names`.
    grasp : Grasp or (..., n, d) float
        Contact points suffice for the measures with ``points_only``.
    lengths : (d,) float, optional
        Characteristic lengths, needed by ``"sdqm"``.
    **options
        Passed to the measure (e.g. ``plane=`` for AGP, ``torque_scale=`` for MSV).

    Returns
    -------
    values : (...) float
        Batch shape of ``grasp``; larger is better.

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3)
    >>> float(go.evaluate("agp", g))
    0.5
    """
    try:
        entry = MEASURES[str(measure).lower()]
    except KeyError:
        raise GraspoptError(f"measure: unknown measure {measure!r}; expected one of {measure_names()}") from None
    if not entry.points_only:
        grasp = as_grasp(grasp)
    if entry.name == "sdqm" and lengths is None:
        raise GraspoptError("lengths: the sdqm measure needs the characteristic lengths (Part.lengths)")
    if options:
        function = {"sdqm": sdqm, "agp": agp, "msv": msv, "lbw": lbw, "vgw": vgw}.get(entry.name)
        accepted = ({"normalize"} if entry.name == "sdqm" else
                    None if function is None else set(inspect.signature(function).parameters) - {"grasp", "points"})
        if accepted is not None and set(options) - accepted:
            raise GraspoptError(f"{entry.name}: unknown option(s) {sorted(set(options) - accepted)}; "
                                f"expected some of {sorted(accepted)}")
    return np.asarray(entry.function(grasp, lengths, **options), dtype=float)
