"""The compiled exact exhaustive SDQM search (numba): depth first over the candidates, pruned
by certified bounds, scored by the same code as :func:`graspopt.sdqm` (:mod:`graspopt._kernels`),
so values, index sets and the order of ties equal a brute force.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._sdqm_core import score

__all__ = ["exhaustive_sdqm"]


@njit(cache=True, error_model="numpy")
def _bound(T, D, ib01, ib2):
    """Upper bound of the SDQM of a contact set with total variance <= T and variance <= D along one axis.

    With sorted variances l1 >= l2 >= l3: l1 + l2 <= T and, for b1 >= b2, sqrt(l1) / b1 +
    sqrt(l2) / b2 is largest at l1 = l2 (concave, decreasing on [s/2, s] for l1 + l2 = s),
    so it is at most sqrt(T / 2) (1/b1 + 1/b2); l3 <= min(D, T / 3) (Rayleigh quotient).
    """
    T = max(T, 0.0)
    return (math.sqrt(0.5 * T) * ib01 + math.sqrt(max(min(D, T / 3.0), 0.0)) * ib2) / 3.0


@njit(cache=True, error_model="numpy")
def _before(value, combo, t, k, vals, combos, n):
    """Whether (value, combo) ranks before entry k of task t: larger value, or equal and lexicographically first."""
    if value != vals[t, k]:
        return value > vals[t, k]
    for j in range(n):
        if combo[t, j] != combos[t, k, j]:
            return combo[t, j] < combos[t, k, j]
    return False


def exhaustive_sdqm(P, order, X, w, n, b, top_k, threshold, margin, tasks, parallel=True):
    """Top-k SDQM over every n-combination of candidates, pruned by certified bounds.

    Combinations are enumerated depth first over the candidates in ``order`` (descending
    distance from their centre, so that the bound of a prefix only falls as its last index
    grows and whole loops end early). A prefix of k contacts bounds every completion: with
    c the centre, T <= (sum_prefix |x - c|^2 + (n - k) max_rest |x - c|^2) / n and the
    variance along the candidates' thinnest axis likewise, and :func:`_bound` turns those
    into a bound of the SDQM. Full combinations are bounded by their own moments (from
    running sums) and scored exactly, with the same kernel as :func:`sdqm`, only when the
    bound reaches the current k-th best value (less ``margin``, which covers rounding).

    Parameters
    ----------
    P : (c, d) float64
        Candidate points, d = 3 (the scored coordinates).
    order : (c,) int64
        Enumeration order of the candidates (descending ``|X|``).
    X : (c, 3) float64
        Candidates in enumeration order, relative to their centre.
    w : (c,) float64
        ``X`` projected on the candidates' thinnest principal axis.
    n : int
        Contacts per grasp.
    b : (d,) float64
        Characteristic lengths, descending (already normalised).
    top_k : int
    threshold : float
        A value at most the k-th best SDQM (e.g. the k-th best of sampled combinations);
        -inf when unknown.
    margin : float
        Absolute slack of the pruning tests.
    tasks : int
        Independent tasks (first indices interleaved among them).
    parallel : bool
        Run the tasks on the worker threads (else on the calling thread: small searches,
        where waking the workers on shared cores would cost more).

    Returns
    -------
    values : (tasks, top_k) float64
        Each task's best values, descending (``-inf`` past ``filled``).
    combos : (tasks, top_k, n) int64
        Their candidate indices (into P), ascending within a row.
    filled : (tasks,) int64
    scored : (tasks,) int64
        Combinations scored exactly.
    """
    c = X.shape[0]
    R = np.empty(c + 1)  # squared distances from the centre, and suffix maxima of w^2
    W = np.empty(c + 1)
    _suffix_bounds(X, w, R, W)
    vals = np.full((tasks, top_k), -np.inf)
    combos = np.zeros((tasks, top_k, n), dtype=np.int64)
    filled = np.zeros(tasks, dtype=np.int64)
    scored = np.zeros(tasks, dtype=np.int64)
    rows = np.zeros((tasks, n), dtype=np.int64)
    shared = np.full(1, float(threshold))
    run = _exhaustive_parallel if parallel else _exhaustive_serial
    run(P, order, X, w, R, W, n, b, top_k, float(threshold), float(margin), tasks, vals, combos, filled, scored,
        rows, shared)
    return vals, combos, filled, scored


@njit(cache=True, error_model="numpy")
def _suffix_bounds(X, w, R, W):
    c = X.shape[0]
    R[c] = 0.0
    W[c] = 0.0
    for j in range(c - 1, -1, -1):
        R[j] = X[j, 0] * X[j, 0] + X[j, 1] * X[j, 1] + X[j, 2] * X[j, 2]
        W[j] = max(W[j + 1], w[j] * w[j])


@njit(cache=True, error_model="numpy", parallel=True)
def _exhaustive_parallel(P, order, X, w, R, W, n, b, top_k, threshold, margin, tasks, vals, combos, filled, scored,
                         rows, shared):
    for t in prange(tasks):  # prange's index is unsigned: cast it (one compiled task kernel, not two)
        _exhaustive_task(np.int64(t), P, order, X, w, R, W, n, b, top_k, threshold, margin, tasks, vals, combos, filled,
                         scored, rows, shared)


@njit(cache=True, error_model="numpy")
def _exhaustive_serial(P, order, X, w, R, W, n, b, top_k, threshold, margin, tasks, vals, combos, filled, scored,
                       rows, shared):
    for t in range(tasks):
        _exhaustive_task(t, P, order, X, w, R, W, n, b, top_k, threshold, margin, tasks, vals, combos, filled,
                         scored, rows, shared)


@njit(cache=True, error_model="numpy")
def _exhaustive_task(t, P, order, X, w, R, W, n, b, top_k, threshold, margin, tasks, vals, combos, filled, scored,
                     rows, shared):
    """Task t of :func:`exhaustive_sdqm`: the combinations whose first index is t, t + tasks, ..."""
    c = X.shape[0]
    d = P.shape[1]
    ib0 = 1.0 / b[0]
    ib1 = 1.0 / b[1]
    ib01 = ib0 + ib1
    ib2 = 1.0 / b[2] if n > 3 else 0.0  # two or three contacts have no third deviation
    inv_n = 1.0 / n
    relax = 1.0 - 1e-9
    idx = np.empty(n, dtype=np.int64)
    sx = np.zeros(n + 1)
    sy = np.zeros(n + 1)
    sz = np.zeros(n + 1)
    sq = np.zeros(n + 1)
    sw = np.zeros(n + 1)
    sww = np.zeros(n + 1)
    thr = threshold
    level = 0
    idx[0] = t
    while level >= 0:
        i = idx[level]
        step = tasks if level == 0 else 1
        rest = n - level - 1
        if i > c - 1 - rest:
            level -= 1
            if level >= 0:
                idx[level] += tasks if level == 0 else 1
            continue
        if level == 0:
            thr = max(thr, shared[0])
        cut = thr * relax - margin
        # every combination continuing from here draws its remaining points from i.. on,
        # all at most as far from the centre as point i: the loop at this level can end
        if _bound((sq[level] + (rest + 1) * R[i]) * inv_n, (sww[level] + (rest + 1) * W[i]) * inv_n,
                  ib01, ib2) < cut:
            level -= 1
            if level >= 0:
                idx[level] += tasks if level == 0 else 1
            continue
        sx[level + 1] = sx[level] + X[i, 0]
        sy[level + 1] = sy[level] + X[i, 1]
        sz[level + 1] = sz[level] + X[i, 2]
        sq[level + 1] = sq[level] + R[i]
        sw[level + 1] = sw[level] + w[i]
        sww[level + 1] = sww[level] + w[i] * w[i]
        if rest > 0:
            if _bound((sq[level + 1] + rest * R[i + 1]) * inv_n, (sww[level + 1] + rest * W[i + 1]) * inv_n,
                      ib01, ib2) < cut:
                idx[level] += step
                continue
            level += 1
            idx[level] = i + 1
            continue
        # a full combination: its own total variance and variance along the thin axis
        mx = sx[n] * inv_n
        my = sy[n] * inv_n
        mz = sz[n] * inv_n
        mw = sw[n] * inv_n
        T = sq[n] * inv_n - (mx * mx + my * my + mz * mz)
        D = sww[n] * inv_n - mw * mw
        # one-pass moments lose ~eps * (mean square) to cancellation: allow for it
        T += 1e-13 * sq[n] * inv_n
        D += 1e-13 * sww[n] * inv_n
        if not _bound(T, D, ib01, ib2) < cut:  # (a NaN bound never prunes)
            # candidate indices in ascending order: the order go.sdqm sees them in
            for j in range(n):
                v = order[idx[j]]
                k = j
                while k > 0 and rows[t, k - 1] > v:
                    rows[t, k] = rows[t, k - 1]
                    k -= 1
                rows[t, k] = v
            value = score(P, rows, t, n, d, b)
            scored[t] += 1
            f = filled[t]
            if f < top_k or _before(value, rows, t, top_k - 1, vals, combos, n):
                k = f if f < top_k else top_k - 1
                while k > 0 and _before(value, rows, t, k - 1, vals, combos, n):
                    vals[t, k] = vals[t, k - 1]
                    for j in range(n):
                        combos[t, k, j] = combos[t, k - 1, j]
                    k -= 1
                vals[t, k] = value
                for j in range(n):
                    combos[t, k, j] = rows[t, j]
                if f < top_k:
                    filled[t] = f + 1
                if filled[t] == top_k:
                    kth = vals[t, top_k - 1]
                    if kth > thr:
                        thr = kth
                        cut = thr * relax - margin
                    if kth > shared[0]:
                        shared[0] = kth
        idx[level] += step
