"""Exact depth of the origin in the convex hull of a wrench set (LBW), by expanding polytopes.

Private to :mod:`graspopt.quality`. The largest origin-centred ball in ``conv(W)`` has the
radius ``min over unit u of h(u)``, ``h(u) = max_i <w_i, u>``, when the origin is interior. The
full hull (thousands of facets for 48 wrenches in 6D) is not needed for it: an inner polytope
``conv(S)``, ``S`` a subset of ``W``, grows from a simplex one wrench at a time (beneath-beyond,
simplicial facets with neighbour links), always at its facet nearest the origin:

* the facet nearest the origin, with outward unit normal ``n`` and offset ``b``, gives the
  lower bound ``b`` (the facets close a surface around the origin, inside ``conv(W)``, at
  least ``b`` from it) and the support value ``h(n)`` an upper bound on the depth;
* when ``h(n) <= b + tol`` the two bounds meet and ``b`` is the depth (when ``h(n)`` is below
  the interior threshold the origin is certified not interior: 0);
* otherwise the support point of ``n`` lies beyond that facet: it joins ``S``, the facets it
  sees (found from the nearest one through the neighbour links) are replaced by the cone from
  it over their horizon.

Every step adds a new wrench, so at most ``h - w - 1`` steps follow the first simplex. The
surface stays a closed simplicial complex around the simplex's centroid (each new ridge must
meet exactly one other; a facet must leave the centroid strictly beneath it); where that
cannot be kept (flat sets, nearly degenerate facets) the grasp is reported as failed and the
caller falls back to the full Qhull hull.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["origin_depth", "MAX_WRENCHES"]

#: Most wrenches per set: ridge keys pack the indices into 15 bits each (larger sets fail over
#: to the full hull).
MAX_WRENCHES = 1 << 15

#: Visibility and stopping tolerance, relative to the largest |coordinate| of the set. A point
#: beyond a facet by less is on it (Qhull's own visibility margin is about 2e-14 for such sets).
_TOLERANCE = 1e-13

#: A pivot of a facet's edge elimination under this fraction of its largest edge coordinate
#: makes the facet degenerate (its plane is not defined to working accuracy); so does an initial
#: simplex whose next vertex lies this close (relative to the set's size) to the others' span.
_DEGENERATE = 1e-9

#: Sets per batch above which the kernel runs in parallel over sets.
PARALLEL_SETS = 64

_OK, _FAILED = 0, 1


@njit(cache=True, error_model="numpy")
def _plane(W, verts, c, normal, edges, column):
    """Outward unit normal (into ``normal``) and offset of the facet on ``verts``.

    The normal spans the null space of the w - 1 edges from the first vertex, by Gaussian
    elimination with complete pivoting. Returns (offset, margin): margin > 0 is how far the
    interior point ``c`` lies beneath the plane; a degenerate facet (a pivot under
    ``_DEGENERATE`` of the longest edge) returns margin -1.
    """
    D = W.shape[1]
    v0 = verts[0]
    longest = 0.0
    for k in range(1, D):
        for a in range(D):
            edges[k - 1, a] = W[verts[k], a] - W[v0, a]
            longest = max(longest, abs(edges[k - 1, a]))
    for j in range(D):  # column[j]: the coordinate held in column j
        column[j] = j
    for s in range(D - 1):
        pr, pc, big = s, s, -1.0
        for r in range(s, D - 1):
            for j in range(s, D):
                if abs(edges[r, j]) > big:
                    pr, pc, big = r, j, abs(edges[r, j])
        if not big > _DEGENERATE * longest:
            return 0.0, -1.0
        if pr != s:
            for j in range(D):
                edges[s, j], edges[pr, j] = edges[pr, j], edges[s, j]
        if pc != s:
            for r in range(D - 1):
                edges[r, s], edges[r, pc] = edges[r, pc], edges[r, s]
            column[s], column[pc] = column[pc], column[s]
        for r in range(s + 1, D - 1):
            factor = edges[r, s] / edges[s, s]
            for j in range(s + 1, D):
                edges[r, j] -= factor * edges[s, j]
    # back substitution with the last (free) column's coordinate set to 1
    normal[column[D - 1]] = 1.0
    for s in range(D - 2, -1, -1):
        total = edges[s, D - 1]
        for j in range(s + 1, D - 1):
            total += edges[s, j] * normal[column[j]]
        normal[column[s]] = -total / edges[s, s]
    norm = 0.0
    for a in range(D):
        norm += normal[a] * normal[a]
    norm = np.sqrt(norm)
    offset = 0.0
    centre = 0.0
    for a in range(D):
        normal[a] /= norm
        centre += normal[a] * c[a]
    for k in range(D):
        for a in range(D):
            offset += normal[a] * W[verts[k], a]
    offset /= D
    if centre > offset:
        for a in range(D):
            normal[a] = -normal[a]
        offset, centre = -offset, -centre
    return offset, offset - centre


@njit(cache=True, error_model="numpy")
def _residual(W, i, first, basis, k, residual):
    """``W[i] - W[first]`` less its components along ``basis[:k]`` (twice: re-orthogonalised)."""
    D = W.shape[1]
    for a in range(D):
        residual[a] = W[i, a] - W[first, a]
    for _ in range(2):
        for q in range(k):
            dot = 0.0
            for a in range(D):
                dot += basis[q, a] * residual[a]
            for a in range(D):
                residual[a] -= dot * basis[q, a]


@njit(cache=True, error_model="numpy")
def _initial_simplex(W, scale, chosen):
    """Fill ``chosen`` with w + 1 affinely independent wrenches, greedily of largest spread.

    Returns False when the set is flat to within ``_DEGENERATE`` of its size.
    """
    h, D = W.shape
    basis = np.zeros((D, D))
    first = 0
    best = -1.0
    for i in range(h):
        s = 0.0
        for a in range(D):
            s += W[i, a] * W[i, a]
        if s > best:
            first, best = i, s
    chosen[0] = first
    residual = np.empty(D)
    for k in range(D):
        pick, best = -1, -1.0
        for i in range(h):
            _residual(W, i, first, basis, k, residual)
            s = 0.0
            for a in range(D):
                s += residual[a] * residual[a]
            if s > best:
                pick, best = i, s
        if not np.sqrt(best) > _DEGENERATE * scale:
            return False
        chosen[k + 1] = pick
        _residual(W, pick, first, basis, k, residual)
        norm = np.sqrt((residual * residual).sum())
        for a in range(D):
            basis[k, a] = residual[a] / norm
    return True


@njit(cache=True, error_model="numpy")
def _grow(fv, fn, fb, nb, alive, capacity):
    fv2 = np.empty((capacity, fv.shape[1]), dtype=np.int64)
    fn2 = np.empty((capacity, fn.shape[1]))
    fb2 = np.empty(capacity)
    nb2 = np.empty((capacity, nb.shape[1]), dtype=np.int64)
    alive2 = np.zeros(capacity, dtype=np.bool_)
    count = fv.shape[0]
    fv2[:count] = fv
    fn2[:count] = fn
    fb2[:count] = fb
    nb2[:count] = nb
    alive2[:count] = alive
    return fv2, fn2, fb2, nb2, alive2


@njit(cache=True, error_model="numpy")
def _ridge_key(verts, skip_a, skip_b, rest):
    """The facet's vertices other than positions ``skip_a`` and ``skip_b``, sorted and packed."""
    D = verts.shape[0]
    r = 0
    for k in range(D):
        if k != skip_a and k != skip_b:
            value = verts[k]
            t = r
            while t > 0 and rest[t - 1] > value:  # insertion sort of at most w - 2 indices
                rest[t] = rest[t - 1]
                t -= 1
            rest[t] = value
            r += 1
    key = 0
    for r in range(D - 2):
        key = (key << 15) | rest[r]
    return key


@njit(cache=True, error_model="numpy")
def depth_one(W, interior):
    """(depth, status) of the origin in conv(W), W (h, w) full rank; status 0 ok, 1 failed.

    A depth not above ``interior`` times the largest |coordinate| is 0 (origin not interior).
    """
    h, D = W.shape
    scale = 0.0
    for i in range(h):
        for a in range(D):
            scale = max(scale, abs(W[i, a]))
    tol = _TOLERANCE * scale
    interior = interior * scale
    chosen = np.empty(D + 1, dtype=np.int64)
    if h > MAX_WRENCHES or not _initial_simplex(W, scale, chosen):
        return 0.0, _FAILED
    c = np.zeros(D)
    for k in range(D + 1):
        for a in range(D):
            c[a] += W[chosen[k], a] / (D + 1)
    capacity = 64 * D
    fv = np.empty((capacity, D), dtype=np.int64)
    fn = np.empty((capacity, D))
    fb = np.empty(capacity)
    nb = np.empty((capacity, D), dtype=np.int64)
    alive = np.zeros(capacity, dtype=np.bool_)
    edges = np.empty((D - 1, D))
    rest = np.empty(D - 2, dtype=np.int64)
    column = np.empty(D, dtype=np.int64)
    in_set = np.zeros(h, dtype=np.bool_)
    for k in range(D + 1):
        in_set[chosen[k]] = True
    # facet f of the simplex omits vertex f; its neighbour opposite vertex position p omits that vertex
    for f in range(D + 1):
        p = 0
        for k in range(D + 1):
            if k != f:
                fv[f, p] = chosen[k]
                nb[f, p] = k
                p += 1
        fb[f], margin = _plane(W, fv[f], c, fn[f], edges, column)
        if not margin > tol:
            return 0.0, _FAILED
        alive[f] = True
    count = D + 1
    visible = np.zeros(capacity, dtype=np.bool_)
    stack = np.empty(capacity, dtype=np.int64)
    seen = np.empty(capacity, dtype=np.int64)
    horizon_facet = np.empty(capacity * D, dtype=np.int64)
    horizon_slot = np.empty(capacity * D, dtype=np.int64)
    for _ in range(h):
        nearest, offset = -1, np.inf
        for f in range(count):
            if alive[f] and fb[f] < offset:
                nearest, offset = f, fb[f]
        support, point = -np.inf, -1
        for i in range(h):
            s = 0.0
            for a in range(D):
                s += W[i, a] * fn[nearest, a]
            if s > support:
                support, point = s, i
        if support <= interior:
            return 0.0, _OK  # a plane through (or nearly through) the origin holds every wrench
        if support <= offset + tol:
            return (offset if offset > interior else 0.0), _OK
        if in_set[point]:
            return 0.0, _FAILED  # a vertex beyond its own hull: the surface lost its way
        in_set[point] = True
        # facets that see the point, connected to the nearest one
        stack[0] = seen[0] = nearest
        visible[nearest] = True
        top = n_seen = 1
        n_horizon = 0
        while top:
            top -= 1
            f = stack[top]
            for k in range(D):
                g = nb[f, k]
                if visible[g]:
                    continue
                s = -fb[g]
                for a in range(D):
                    s += W[point, a] * fn[g, a]
                if s > tol:
                    visible[g] = True
                    stack[top] = g
                    top += 1
                    seen[n_seen] = g
                    n_seen += 1
                else:
                    horizon_facet[n_horizon] = f
                    horizon_slot[n_horizon] = k
                    n_horizon += 1
        if count + n_horizon > capacity:
            capacity = 2 * (count + n_horizon)
            fv, fn, fb, nb, alive = _grow(fv, fn, fb, nb, alive, capacity)
            visible2 = np.zeros(capacity, dtype=np.bool_)
            visible2[: visible.shape[0]] = visible
            visible = visible2
            stack = np.empty(capacity, dtype=np.int64)
            seen2 = np.empty(capacity, dtype=np.int64)
            seen2[:n_seen] = seen[:n_seen]
            seen = seen2
            horizon_facet2 = np.empty(capacity * D, dtype=np.int64)
            horizon_slot2 = np.empty(capacity * D, dtype=np.int64)
            horizon_facet2[:n_horizon] = horizon_facet[:n_horizon]
            horizon_slot2[:n_horizon] = horizon_slot[:n_horizon]
            horizon_facet, horizon_slot = horizon_facet2, horizon_slot2
        # the cone from the point over the horizon: the new facet replaces vertex k of f by the point
        keys = np.empty(n_horizon * (D - 1), dtype=np.int64)
        owner = np.empty(n_horizon * (D - 1), dtype=np.int64)
        slot = np.empty(n_horizon * (D - 1), dtype=np.int64)
        e = 0
        for r in range(n_horizon):
            f, k = horizon_facet[r], horizon_slot[r]
            g = nb[f, k]
            new = count + r
            for a in range(D):
                fv[new, a] = fv[f, a]
            fv[new, k] = point
            fb[new], margin = _plane(W, fv[new], c, fn[new], edges, column)
            if not margin > tol:
                return 0.0, _FAILED
            alive[new] = True
            visible[new] = False
            nb[new, k] = g
            for q in range(D):
                if nb[g, q] == f:
                    nb[g, q] = new
            for q in range(D):
                if q != k:  # the ridge opposite vertex q holds the point: shared with another new facet
                    keys[e] = _ridge_key(fv[new], k, q, rest)
                    owner[e], slot[e] = new, q
                    e += 1
        if e % 2:
            return 0.0, _FAILED
        order = np.argsort(keys)
        for t in range(0, e, 2):
            first, second = order[t], order[t + 1]
            if keys[first] != keys[second] or (t + 2 < e and keys[order[t + 2]] == keys[first]):
                return 0.0, _FAILED  # a ridge not shared by exactly two new facets: not a closed surface
            nb[owner[first], slot[first]] = owner[second]
            nb[owner[second], slot[second]] = owner[first]
        for t in range(n_seen):
            alive[seen[t]] = False
            visible[seen[t]] = False
        count += n_horizon
    return 0.0, _FAILED


@njit(cache=True, error_model="numpy")
def _depth_serial(W, interior, depth, status):
    for g in range(W.shape[0]):
        depth[g], status[g] = depth_one(W[g], interior)


@njit(cache=True, error_model="numpy", parallel=True)
def _depth_parallel(W, interior, depth, status):
    for g in prange(W.shape[0]):
        depth[g], status[g] = depth_one(W[g], interior)


def origin_depth(wrenches, interior):
    """Depth of the origin in the convex hull of each of a batch of full-rank wrench sets.

    Parameters
    ----------
    wrenches : (m, h, w) float
        Full-rank sets (the caller tests the rank), ``w`` in {3, 6}.
    interior : float
        Depths up to this fraction of a set's largest |coordinate| count as 0: the origin is
        not interior (:data:`graspopt.quality.RANK_TOLERANCE`).

    Returns
    -------
    depth : (m,) float
        Distance from the origin to the nearest facet of the hull, or 0.
    failed : (m,) bool
        Sets the expansion could not certify (flat or nearly degenerate); their depth is 0 and
        must come from the full hull.

    Examples
    --------
    >>> import numpy as np
    >>> cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-2, 2)], float)
    >>> depth, failed = origin_depth(cube[None], 1e-9)
    >>> float(depth[0]), bool(failed[0])
    (1.0, False)
    """
    W = np.ascontiguousarray(wrenches, dtype=np.float64)
    depth = np.zeros(len(W))
    status = np.zeros(len(W), dtype=np.int64)
    if len(W):
        (_depth_parallel if len(W) >= PARALLEL_SETS else _depth_serial)(W, float(interior), depth, status)
    return depth, status != _OK
