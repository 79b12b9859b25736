"""Force closure: the hull/LP test of Theorem 1 and the clamp theorem (Theorem 3).

A grasp is force closure when the origin lies strictly inside the convex hull of its
primitive wrenches. A rank-deficient wrench set is never closure, so the rank is checked
first. For clamps (coupled contacts with friction) Theorem 3 of the paper decides closure
from geometry alone: at least three non-collinear clamps.
"""

from __future__ import annotations

import numpy as np

from ._checks import GraspoptError
from .quality import RANK_TOLERANCE, as_grasp, robust_hull, wrench_rank_full

__all__ = ["is_force_closure", "clamp_theorem", "closure_margin"]

CLOSURE_METHODS = ("auto", "theorem", "lp", "hull")


def clamp_theorem(grasp) -> np.ndarray | bool:
    """Theorem 3: clamps with friction at three or more non-collinear points are closure.

    With friction the condition is also necessary: collinear clamps cannot resist a torque
    about their common line. Frictionless clamps are decided by :func:`is_force_closure`.

    Parameters
    ----------
    grasp : Grasp
        Clamp grasp, single or batched.

    Returns
    -------
    closure : bool or (...) bool

    Examples
    --------
    >>> import graspopt as go
    >>> go.clamp_theorem(go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3))
    True
    >>> go.clamp_theorem(go.Grasp([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 1]] * 3))
    False
    """
    grasp = as_grasp(grasp)
    if grasp.contact != "clamp":
        raise GraspoptError("grasp: Theorem 3 applies to clamp (coupled) contacts only")
    if grasp.dim != 3:
        raise GraspoptError("grasp: Theorem 3 is stated for spatial (3D) clamp grasps")
    if grasp.mu <= 0:
        raise GraspoptError("grasp: Theorem 3 needs friction (mu > 0); use method='lp' for frictionless clamps")
    centered = grasp.points - grasp.points.mean(axis=-2, keepdims=True)
    singular = np.linalg.svd(centered, compute_uv=False)
    spread = singular[..., 1] > RANK_TOLERANCE * np.maximum(singular[..., 0], 1e-300)
    result = spread & (grasp.n_contacts >= 3)
    return bool(result) if result.ndim == 0 else result


def closure_margin(wrenches) -> float:
    """Largest t such that the origin is a convex combination of the wrenches with all weights >= t.

    Positive exactly when the origin lies in the relative interior of the hull (LP of size
    h with HiGHS).

    Parameters
    ----------
    wrenches : (h, w) float

    Returns
    -------
    margin : float
        ``-inf`` when the origin is outside the hull.
    """
    from scipy.optimize import linprog  # here, not at the top: scipy.optimize is most of a cold import

    w = np.asarray(wrenches, dtype=float)
    h, dim = w.shape
    scale = np.abs(w).max() or 1.0
    # variables: lambda (h), t ; maximise t
    cost = np.zeros(h + 1)
    cost[-1] = -1.0
    a_eq = np.zeros((dim + 1, h + 1))
    a_eq[:dim, :h] = (w / scale).T
    a_eq[dim, :h] = 1.0
    b_eq = np.zeros(dim + 1)
    b_eq[dim] = 1.0
    a_ub = np.hstack([-np.eye(h), np.ones((h, 1))])  # t - lambda_i <= 0
    result = linprog(cost, A_ub=a_ub, b_ub=np.zeros(h), A_eq=a_eq, b_eq=b_eq,
                     bounds=[(0, None)] * h + [(None, None)], method="highs")
    if result.status != 0:
        return -np.inf
    return float(-result.fun)


def _closure_lp(wrenches: np.ndarray) -> bool:
    h = wrenches.shape[0]
    return closure_margin(wrenches) > RANK_TOLERANCE / h


def _closure_hull(wrenches: np.ndarray) -> bool:
    hull = robust_hull(wrenches)
    if hull is None:
        return False
    return bool(np.all(hull.equations[:, -1] < -RANK_TOLERANCE * np.abs(wrenches).max()))


def is_force_closure(grasp, method="auto", center=None) -> np.ndarray | bool:
    """Whether a grasp is force closure.

    Parameters
    ----------
    grasp : Grasp
        Single or batched.
    method : {"auto", "theorem", "lp", "hull"}
        ``"lp"``: the origin is a strictly positive combination of the primitive wrenches
        (after the rank check); ``"hull"``: the origin is inside every facet of their Qhull
        hull; ``"theorem"``: Theorem 3 (clamps with friction only); ``"auto"``: the theorem
        for 3D clamps with friction, the LP otherwise.
    center : (d,) float, optional
        Torque reference; closure does not depend on it.

    Returns
    -------
    closure : bool or (...) bool

    Examples
    --------
    >>> import graspopt as go
    >>> g = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3)
    >>> go.is_force_closure(g), go.is_force_closure(g, method="lp")
    (True, True)
    >>> fingers = go.Grasp([[-1, 0], [1, 0]], [[1, 0], [-1, 0]], contact="point", mu=0.3)
    >>> go.is_force_closure(fingers)
    True
    """
    grasp = as_grasp(grasp)
    if method not in CLOSURE_METHODS:
        raise GraspoptError(f"method: expected one of {CLOSURE_METHODS}, got {method!r}")
    if method == "auto":
        use_theorem = grasp.contact == "clamp" and grasp.dim == 3 and grasp.mu > 0
        method = "theorem" if use_theorem else "lp"
    if method == "theorem":
        return clamp_theorem(grasp)
    wrenches = grasp.primitive_wrenches(center)
    batch = grasp.batch_shape
    flat = wrenches.reshape((-1,) + wrenches.shape[-2:])
    full = wrench_rank_full(flat)
    test = _closure_lp if method == "lp" else _closure_hull
    result = np.array([bool(ok) and test(w) for ok, w in zip(full, flat)]).reshape(batch)
    return bool(result) if result.ndim == 0 else result
