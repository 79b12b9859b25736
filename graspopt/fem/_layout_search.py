"""The search machinery of :func:`graspopt.fem.layout.choose_layout` (private).

:class:`_LayoutSearch` keeps the table of every layout evaluated (SDQM, sag, stress, clamp
feasibility), ranks them for an objective within limits, and runs the multi-start descent of
single-clamp moves. Its limits are attributes, so that :func:`choose_layout` can tighten the
limits it searches by once full solves have measured how far the evaluator's values are from
:func:`graspopt.stress`'s (the calibration described there).
"""

from __future__ import annotations

import numpy as np

__all__ = []


def _site_table(part, faces, extra):
    """Faces and barycentric coordinates of the sites: face centroids, then ``extra`` contacts."""
    barycentric = np.full((len(faces), 3), 1.0 / 3.0)
    if extra is not None and extra.faces is not None:
        extra_faces = np.asarray(extra.faces).reshape(-1)
        extra_bary = (np.full((len(extra_faces), 3), 1.0 / 3.0) if extra.barycentric is None
                      else np.asarray(extra.barycentric, float).reshape(-1, 3))
        faces = np.r_[faces, extra_faces]
        barycentric = np.r_[barycentric, extra_bary]
    return np.asarray(faces, dtype=np.int64), barycentric


def _surface_samples(part, faces, centres, radius, count, rng):
    """(faces, barycentric) of ``count`` random surface points (any barycentric position) on the
    ``faces`` whose centroids lie within ``radius`` of each centre (one centre per clamp)."""
    centroids = part.face_centroids[faces]
    sampled = []
    for centre, reach in zip(centres, radius):
        near = faces[np.linalg.norm(centroids - centre, axis=1) <= reach]
        if len(near):
            sampled.append((rng.choice(near, count), rng.dirichlet(np.ones(3), count)))
    if not sampled:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    return np.concatenate([f for f, _ in sampled]).astype(np.int64), np.concatenate([b for _, b in sampled])


def _spread(points, count):
    """Indices of ``count`` well-spread points (farthest-point sampling from the first)."""
    chosen = [0]
    distance = np.linalg.norm(points - points[0], axis=1)
    for _ in range(count - 1):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return np.sort(np.unique(chosen))


def _score(objective, sdqm, deflection, worst, max_deflection, max_stress):
    """Sort keys (lower is better) of layouts, their excess over the limits, and whether each meets them."""
    worst = np.nan_to_num(worst, nan=np.inf)
    meets = np.ones(len(sdqm), dtype=bool)
    excess = np.zeros(len(sdqm))
    if max_deflection is not None:
        meets &= deflection <= max_deflection
        excess += np.maximum(deflection / max_deflection - 1.0, 0.0)
    if max_stress is not None:
        meets &= worst <= max_stress
        excess += np.maximum(worst / max_stress - 1.0, 0.0)
    if objective == "deflection":
        key = deflection
    elif objective == "stress":
        key = worst
    else:  # sdqm, constrained: the best SDQM among those within the limits
        key = -sdqm
    # layouts within the limits first (by key); among the others, the least excess
    return np.where(meets, key, np.inf), excess, meets


class _LayoutSearch:
    """Layouts evaluated so far and the descent over single-clamp moves.

    Parameters
    ----------
    evaluator : LayoutEvaluator
    sdqm : callable
        ``sdqm(points)`` of (B, n, 3) contact points, (B,) float.
    feasible : callable
        ``feasible(rows)`` of (B, n) site indices, (B,) bool (the clamp constraints).
    n : int
    objective : str
    max_deflection, max_stress : float or None
        The limits the ranking uses (attributes, changed by the calibration).
    need_stress : bool
        Evaluate the stresses of every layout (else the sag only, stresses on request).
    """

    def __init__(self, evaluator, sdqm, feasible, n, objective, max_deflection, max_stress, need_stress):
        self.evaluator, self.sdqm, self.feasible, self.n = evaluator, sdqm, feasible, n
        self.objective, self.max_deflection, self.max_stress = objective, max_deflection, max_stress
        self.need_stress = need_stress
        self.table = {}  # layout (sorted tuple) -> [sdqm, deflection, worst, feasible]

    def evaluate(self, rows, stress=None):
        """Add (B, n) layouts to the table (stresses too with ``stress``, default ``need_stress``)."""
        stress = self.need_stress if stress is None else stress
        table, n = self.table, self.n
        rows = np.sort(np.asarray(rows, dtype=np.int64).reshape(-1, n), axis=1)
        rows = np.unique(rows, axis=0) if len(rows) else rows
        new = np.array([r for r in rows if tuple(r) not in table or (stress and np.isnan(table[tuple(r)][2]))],
                       dtype=np.int64).reshape(-1, n)
        if not len(new):
            return
        ok = self.feasible(new)
        for r in new[~ok]:
            table[tuple(r)] = [np.nan, np.inf, np.nan, False]
        good = new[ok]
        if len(good):
            result = self.evaluator.evaluate(good, stress=stress)
            quality = np.asarray(self.sdqm(self.evaluator.points[good]), dtype=float)
            worst = result.worst if stress else np.full(len(good), np.nan)
            for r, q, d, w in zip(good, quality, result.deflection, worst):
                table[tuple(r)] = [float(q), float(d), float(w), True]

    def values(self, rows):
        """(B, 3) float: SDQM, sag and stress of layouts in the table (infeasible: nan, inf, nan)."""
        return np.array([self.table[tuple(r)][:3] if self.table[tuple(r)][3] else [np.nan, np.inf, np.nan]
                         for r in rows], dtype=float).reshape(-1, 3)

    def feasible_rows(self):
        """(B, n) int: every clamp-feasible layout evaluated."""
        return np.array([r for r, v in self.table.items() if v[3]], dtype=np.int64).reshape(-1, self.n)

    def order_key(self, rows):
        """(key, excess, meets) of layouts in the table under the current limits."""
        values = self.values(rows)
        key, excess, meets = _score(self.objective, values[:, 0], values[:, 1], values[:, 2], self.max_deflection,
                                    self.max_stress)
        infeasible = np.array([not self.table[tuple(r)][3] for r in rows], dtype=bool)
        return np.where(infeasible, np.inf, key), excess, meets & ~infeasible

    def ranked(self):
        """Feasible layouts best first (within the limits by key, then the least excess), values, meets."""
        rows = self.feasible_rows()
        key, excess, meets = self.order_key(rows)
        order = np.lexsort((excess, key))
        return rows[order], self.values(rows[order]), meets[order]

    def _swaps(self, layout, choices):
        """(t, n) sorted layouts: one clamp of ``layout`` moved to each of ``choices[clamp]``."""
        n = self.n
        trial = np.repeat(layout[None], n * choices.shape[1], axis=0).reshape(n, choices.shape[1], n)
        for i in range(n):
            trial[i, :, i] = choices[i]
        trial = np.sort(trial.reshape(-1, n), axis=1)
        return trial[np.all(trial[:, 1:] != trial[:, :-1], axis=1)]

    def _descend(self, current, sites_of, rounds):
        current = np.array(current, dtype=np.int64).reshape(-1, self.n)
        for _ in range(rounds):
            trials = [self._swaps(c, sites_of(c)) for c in current]
            self.evaluate(np.concatenate(trials))
            moved = False
            c_key, c_excess, _ = self.order_key(current)
            for j, trial in enumerate(trials):
                if not len(trial):
                    continue
                key, excess, _ = self.order_key(trial)
                best = np.lexsort((excess, key))[0]
                if key[best] < c_key[j] or (key[best] == c_key[j] and excess[best] < c_excess[j]):
                    current[j], moved = trial[best], True
            if not moved:
                break
        return current

    def descend(self, nearest, starts, refine_rounds, global_rounds):
        """The multi-start descent from the current ranking.

        From each of the ``starts`` best distinct layouts (differing in at least two sites), one
        clamp at a time moves to one of its ``nearest`` sites ((c, s) int) while that improves the
        layout (at most ``refine_rounds`` steps); then from the best, one clamp moves to any site
        while that improves it (at most ``global_rounds`` steps).
        """
        rows, _, _ = self.ranked()
        starting = []
        for r in rows:
            if len(starting) == starts:
                break
            if all(np.setdiff1d(r, s).size >= 2 for s in starting):
                starting.append(r)
        self._descend(starting, lambda layout: nearest[layout], refine_rounds)
        rows, _, _ = self.ranked()
        every_site = np.arange(len(nearest))
        self._descend(rows[:1], lambda layout: np.broadcast_to(every_site, (self.n, len(every_site))), global_rounds)
