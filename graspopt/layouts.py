"""Where the clamps go for a flat (or little stressed) sheet: the layout search.

:func:`choose_layout` decides; the finite element side (:class:`graspopt.fem.LayoutEvaluator`)
gives each layout's exact sag and stress on a fixed mesh. The search draws or enumerates
candidate layouts on the sites that can hold a clamp, keeps those the clamp constraints
accept, and descends from the best by single-clamp moves (:class:`LayoutSearch`); with
``verify`` it re-checks its winners with :func:`graspopt.stress` and calibrates the limits it
ranks by. Its options are a :class:`LayoutOptions`.

Moved here from ``graspopt.fem.layout`` (the synthesis layer decides, fem evaluates);
``graspopt.fem.choose_layout``, ``graspopt.fem.pareto_front`` and ``graspopt.fem.layout``'s
names still resolve to these.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from . import _checks
from ._checks import GraspoptError

__all__ = ["choose_layout", "LayoutChoice", "LayoutOptions", "LayoutSearch", "pareto_front", "OBJECTIVES",
           "CALIBRATION_ROUNDS"]

#: The objectives of :func:`choose_layout` (and ``plan(objective=...)``).
OBJECTIVES = ("sdqm", "deflection", "stress", "constrained")

#: Default most re-searches with calibrated limits (:func:`choose_layout`, ``calibration_rounds``).
CALIBRATION_ROUNDS = 3

#: The :func:`graspopt.stress` options the verifying solves take from the evaluator's options.
_STRESS_KEYS = ("accelerations", "factor", "pad_radius", "exclusion", "element_size", "point_loads", "load_radius",
                "load_exclusion", "max_unknowns")


@dataclass(frozen=True)
class LayoutOptions:
    """The search options of :func:`choose_layout` (each also a keyword of it).

    Attributes
    ----------
    m : int
        Random layouts drawn when exhaustive enumeration is too large.
    seed : int
    keep : int
        Layouts returned, best first.
    exhaustive_limit : int
        Every combination of sites is tried when there are at most this many.
    refine_rounds, neighbours, starts, global_rounds : int
        Steps of the nearest-site descent, nearest sites per clamp, its starting layouts, and
        steps of the any-site descent (0 skips it).
    verify : int
        Layouts re-evaluated with :func:`graspopt.stress` (see :func:`choose_layout`).
    calibration_rounds : int
        Most re-searches with limits tightened by the verified / evaluated ratios.
    surface_samples : int
        Random surface points per clamp added as sites around the best layout (0: none).
    stress_options : dict, optional
        Keyword arguments of the verifying :func:`graspopt.stress` calls.
    grasp_kwargs : dict, optional
        Contact model of the grasps (``contact``, ``mu``, ``cone_edges``).

    Examples
    --------
    >>> LayoutOptions(m=300).replace(starts=2).starts
    2
    """

    m: int = 2000
    seed: int = 0
    keep: int = 20
    exhaustive_limit: int = 20_000
    refine_rounds: int = 30
    neighbours: int = 8
    starts: int = 8
    global_rounds: int = 3
    verify: int = 0
    calibration_rounds: int = CALIBRATION_ROUNDS
    surface_samples: int = 0
    stress_options: dict | None = field(default=None, compare=False)
    grasp_kwargs: dict | None = field(default=None, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "calibration_rounds", _checks.count("calibration_rounds", self.calibration_rounds, 0))
        object.__setattr__(self, "surface_samples", _checks.count("surface_samples", self.surface_samples, 0))

    def replace(self, **changes) -> "LayoutOptions":
        """A copy with some options changed (unknown names are an error)."""
        unknown = sorted(set(changes) - set(self.names()))
        if unknown:
            raise GraspoptError(f"layout options: unknown {unknown}; expected any of {self.names()}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> tuple:
        """The option names, in order."""
        return tuple(f.name for f in dataclasses.fields(cls))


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


class LayoutSearch:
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


class _Sites:
    """The candidate sites of a layout search: faces, barycentric coordinates, points, normals.

    ``faces_ok`` are the faces that can hold a clamp (the surface samples are drawn on them).
    The arrays are replaced when sites are dropped (:func:`_evaluator_on`) or added
    (:func:`_refine_on_surface`); the layouts index them.
    """

    def __init__(self, part, constraints, include, grasp_kwargs):
        faces = np.arange(len(part.mesh.faces))
        if constraints is not None and hasattr(constraints, "contact_feasible"):
            faces = faces[np.asarray(constraints.contact_feasible(part, faces), dtype=bool)]
        self.part, self.constraints, self.grasp_kwargs, self.faces_ok = part, constraints, grasp_kwargs, faces
        self.set(*_site_table(part, faces, include))
        self.extra = 0 if include is None or include.faces is None else int(np.asarray(include.faces).size)

    def set(self, faces, barycentric, points=None, normals=None):
        self.faces, self.barycentric = faces, barycentric
        self.points = np.asarray(self.part.point_at(faces, barycentric), dtype=float) if points is None else points
        self.normals = np.asarray(self.part.normal_at(faces), dtype=float) if normals is None else normals

    def __len__(self):
        return len(self.faces)

    def grasps(self, rows):
        return self.part.grasp(self.faces[rows], self.barycentric[rows], **self.grasp_kwargs)

    def feasible(self, rows):
        """(B,) bool: the clamp constraints' verdict on (B, n) layouts."""
        if self.constraints is None or len(rows) == 0:
            return np.ones(len(rows), dtype=bool)
        return np.asarray(self.constraints.feasible(self.part, self.grasps(rows)), dtype=bool).reshape(-1)

    def nearest(self, neighbours):
        """(s, neighbours) int: each site's nearest other sites, and the (s, s) distances."""
        distances = np.linalg.norm(self.points[:, None] - self.points[None], axis=2)
        return np.argsort(distances, axis=1)[:, 1:neighbours + 1], distances


def _split_options(options, keywords):
    """(LayoutOptions, evaluator options) of :func:`choose_layout`'s ``options`` and keywords."""
    if options is None:
        options = LayoutOptions()
    if not isinstance(options, LayoutOptions):
        raise GraspoptError(f"options: expected a LayoutOptions, got {type(options).__name__}")
    names = set(LayoutOptions.names())
    options = options.replace(**{k: v for k, v in keywords.items() if k in names})
    return options, {"pad_nodes": "auto", **{k: v for k, v in keywords.items() if k not in names}}


def _evaluator_on(part, sites, n, evaluator_options):
    """A :class:`LayoutEvaluator` on the sites; when their pads are too many for the dense
    compliance, on a well-spread subset of the face sites (the included contacts kept)."""
    from .fem.layout import LayoutEvaluator, TooManyUnknowns, farthest_points

    while True:
        try:
            return LayoutEvaluator(part, sites.points, normals=sites.normals, **evaluator_options)
        except TooManyUnknowns:
            faces_only = len(sites) - sites.extra
            if faces_only <= 2 * n:
                raise
            subset = farthest_points(sites.points[:faces_only], max(2 * n, int(0.6 * faces_only)))
            subset = np.r_[subset, np.arange(faces_only, len(sites))]
            sites.set(sites.faces[subset], sites.barycentric[subset], sites.points[subset], sites.normals[subset])


def _first_layouts(n_sites, n, include, options, rng):
    """(B, n) sorted distinct layouts: every combination, or ``m`` random ones, and ``include``'s."""
    from .search import combination_chunks, count_combinations

    if count_combinations(n_sites, n) <= options.exhaustive_limit:
        layouts = np.concatenate(list(combination_chunks(n_sites, n)))
    else:
        layouts = np.sort(np.stack([rng.choice(n_sites, n, replace=False) for _ in range(options.m)]), axis=1)
    if include is not None and include.faces is not None:
        size = np.asarray(include.faces).size
        included = n_sites - np.asarray(include.faces).reshape(-1, n).shape[0] * n + np.arange(size).reshape(-1, n)
        layouts = np.r_[included, layouts]
    return np.unique(layouts, axis=0)


def _refine_on_surface(part, search, sites, options, evaluator_options, rng):
    """Surface samples around the best layout's clamps join the sites; the nearest-site descent
    runs again on an evaluator over all of them. Returns the search and nearest sites in use."""
    from .fem.layout import LayoutEvaluator, TooManyUnknowns

    nearest, distances = sites.nearest(options.neighbours)
    ranked = search.ranked()[0]
    clamps = ranked[0]
    new_faces, new_bary = _surface_samples(part, sites.faces_ok, sites.points[clamps],
                                           distances[clamps, nearest[clamps, 0]], options.surface_samples, rng)
    if not len(new_faces):
        return search, nearest
    points = np.r_[sites.points, part.point_at(new_faces, new_bary)]
    normals = np.r_[sites.normals, part.normal_at(new_faces)]
    try:  # the sites so far keep their indices: the samples are appended
        evaluator = LayoutEvaluator(part, points, normals=normals, **evaluator_options)
    except TooManyUnknowns:
        return search, nearest  # no room for more pads in the dense compliance: the site layouts stand
    sites.set(np.r_[sites.faces, new_faces], np.r_[sites.barycentric, new_bary], points, normals)
    search = LayoutSearch(evaluator, search.sdqm, search.feasible, search.n, search.objective, search.max_deflection,
                          search.max_stress, search.need_stress)
    search.evaluate(ranked[:max(options.keep, options.starts)])
    nearest = sites.nearest(options.neighbours)[0]
    search.descend(nearest, options.starts, options.refine_rounds, 0)
    return search, nearest


def _verify(part, search, sites, nearest, options, stress_options, max_deflection, max_stress):
    """go.stress's [sdqm, deflection, worst] of the best ``verify`` layouts, by layout; with
    limits, re-searches under limits calibrated by the verified / evaluated ratios."""
    from .fem.analysis import stress as full_stress

    checked = {}
    limited = max_deflection is not None or max_stress is not None
    for round_ in range(options.calibration_rounds + 1 if limited else 1):
        rows, values, _ = search.ranked()
        fresh = [(r, v) for r, v in zip(rows[:options.verify], values[:options.verify]) if tuple(r) not in checked]
        for r, v in fresh:
            result = full_stress(part, sites.grasps(r[None])[0], **stress_options)
            checked[tuple(r)] = [v[0], float(np.max(result.max_deflection)), float(result.worst)]
        done, exact = _checked_arrays(checked, search.n)
        _, _, kept = _score(search.objective, exact[:, 0], exact[:, 1], exact[:, 2], max_deflection, max_stress)
        _, _, believed = search.order_key(done)
        if kept.any() or not believed.any() or not fresh or round_ == options.calibration_rounds:
            break  # (nothing within the limits by the evaluator either: the descent minimised the excess)
        # calibrate: the limits the verified layouts break, in the evaluator's terms
        estimated = search.values(done)
        if max_deflection is not None and np.any(exact[:, 1] > max_deflection):
            search.max_deflection = max_deflection / _underestimate(exact[:, 1], estimated[:, 1])
        if max_stress is not None and np.any(exact[:, 2] > max_stress):
            search.max_stress = max_stress / _underestimate(exact[:, 2], estimated[:, 2])
        search.descend(nearest, options.starts, options.refine_rounds, options.global_rounds)
    return checked


def _checked_arrays(checked, n):
    """(layouts (c, n) int, values (c, 3) float) of the verified layouts."""
    return (np.array(list(checked), dtype=np.int64).reshape(-1, n),
            np.array(list(checked.values()), dtype=float).reshape(-1, 3))


def _top(search, checked, keep, max_deflection, max_stress):
    """The ``keep`` best layouts, their values and whether each meets the limits: the verified
    first (ranked by go.stress's values against the limits given), then the evaluator's best."""
    rows, values, meets = search.ranked()
    if not search.need_stress:  # stress of the kept ones and of the fronts, for the report
        search.evaluate(rows[:keep], True)
        every = search.feasible_rows()
        every_values = search.values(every)
        search.evaluate(every[pareto_front(every_values[:, 0], every_values[:, 1])], True)
        rows, values, meets = search.ranked()
    top, top_values, top_meets = rows[:keep], values[:keep], meets[:keep]
    if checked:
        done, exact = _checked_arrays(checked, search.n)
        key, excess, kept = _score(search.objective, exact[:, 0], exact[:, 1], exact[:, 2], max_deflection, max_stress)
        order = np.lexsort((excess, key))
        others = np.array([tuple(r) not in checked for r in top], dtype=bool)
        top = np.r_[done[order], top[others]][:max(keep, len(checked))]
        top_values = np.r_[exact[order], top_values[others]][:len(top)]
        top_meets = np.r_[kept[order], top_meets[others]][:len(top)]
    return top, top_values, top_meets


def _fronts(search, top):
    """The SDQM/sag and SDQM/stress Pareto fronts of every feasible layout evaluated, as rows."""
    rank_of = {tuple(r): i for i, r in enumerate(top)}
    every = search.feasible_rows()
    every_values = search.values(every)

    def front_list(cost_column):
        cost = np.nan_to_num(every_values[:, cost_column], nan=np.inf)
        return [{"sdqm": float(every_values[i, 0]), "max_deflection": float(every_values[i, 1]),
                 "max_von_mises": None if np.isnan(every_values[i, 2]) else float(every_values[i, 2]),
                 "chosen": rank_of.get(tuple(every[i])) == 0, "rank": rank_of.get(tuple(every[i]))}
                for i in pareto_front(every_values[:, 0], cost)]

    return front_list(1), front_list(2)


def choose_layout(part, n_clamps, objective="deflection", constraints=None, max_deflection=None, max_stress=None,
                  include=None, evaluator=None, options=None, **keywords) -> LayoutChoice:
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

    The search options (``m``, ``seed``, ``keep``, ``exhaustive_limit``, ``refine_rounds``,
    ``neighbours``, ``starts``, ``global_rounds``, ``verify``, ``calibration_rounds``,
    ``surface_samples``, ``stress_options``, ``grasp_kwargs``) are a :class:`LayoutOptions`
    (``options``), each also a keyword; the other keywords go to the evaluator.

    Parameters
    ----------
    part : Part
    n_clamps : int
    objective : {"deflection", "stress", "constrained", "sdqm"}
        Minimise the largest sag, minimise the largest von Mises stress, or maximise the
        SDQM (``"constrained"``: subject to ``max_deflection`` and ``max_stress``; ``"sdqm"``
        ranks by SDQM alone, within any limits given).
    constraints : Constraints, optional
    max_deflection : float, optional
        Largest allowed sag, m.
    max_stress : float, optional
        Largest allowed von Mises stress, Pa (e.g. yield / safety factor).
    include : Grasp, optional
        Contacts added to the sites (with ``faces``), and their layout to the evaluated ones.
    evaluator : LayoutEvaluator, optional
        Reuse one built on the same sites.
    options : LayoutOptions, optional
        The search options (default ``LayoutOptions()``); keywords of the same names override them.
    m, seed, keep, exhaustive_limit : int
        Random layouts drawn when exhaustive enumeration is too large (every combination is
        tried when there are at most ``exhaustive_limit``), their seed, layouts returned.
    refine_rounds, neighbours, starts, global_rounds : int
        Steps of the nearest-site descent, nearest sites per clamp, its starting layouts, and
        steps of the any-site descent (0 skips it).
    grasp_kwargs : dict, optional
        Contact model of the grasps (``contact``, ``mu``, ``cone_edges``).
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
    **keywords
        The options above, and the others passed to :class:`LayoutEvaluator` (``accelerations``, ``factor``, ``element_size``,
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
    >>> flat = go.choose_layout(part, 4, "deflection", m=300, refine_rounds=1, global_rounds=0)
    >>> best = go.choose_layout(part, 4, "sdqm", m=300, refine_rounds=1, global_rounds=0, evaluator=flat.evaluator)
    >>> bool(flat.max_deflection[0] < best.max_deflection[0]), bool(flat.sdqm[0] <= best.sdqm[0])
    (True, True)
    """
    from .quality import sdqm as sdqm_measure

    start = time.perf_counter()
    if objective not in OBJECTIVES:
        raise GraspoptError(f"objective: expected one of {OBJECTIVES}, got {objective!r}")
    n = _checks.count("n_clamps", n_clamps, 1)
    if objective == "constrained" and max_deflection is None and max_stress is None:
        raise GraspoptError("objective='constrained' needs max_deflection or max_stress")
    options, evaluator_options = _split_options(options, keywords)
    sites = _Sites(part, constraints, include, dict(options.grasp_kwargs or {}))
    if len(sites) < n:
        raise GraspoptError(f"n_clamps: {n} clamps but only {len(sites)} candidate sites can hold a clamp")
    given_evaluator = evaluator
    if evaluator is None:
        evaluator = _evaluator_on(part, sites, n, evaluator_options)
    rng = np.random.default_rng(options.seed)
    layouts = _first_layouts(len(sites), n, include, options, rng)
    need_stress = objective in ("stress", "constrained") or max_stress is not None
    search = LayoutSearch(evaluator, lambda contacts: sdqm_measure(contacts, part.lengths), sites.feasible, n,
                          objective, max_deflection, max_stress, need_stress)
    search.evaluate(layouts)
    if len(search.feasible_rows()) == 0:
        raise GraspoptError(f"constraints: none of the {len(layouts)} candidate {n}-clamp layouts is feasible")
    nearest = sites.nearest(options.neighbours)[0]
    search.descend(nearest, options.starts, options.refine_rounds, options.global_rounds)
    if options.surface_samples and given_evaluator is None:
        search, nearest = _refine_on_surface(part, search, sites, options, evaluator_options, rng)
    checked = {}
    if options.verify:
        stress_options = (dict(options.stress_options) if options.stress_options is not None else
                          {key: value for key, value in evaluator_options.items() if key in _STRESS_KEYS})
        checked = _verify(part, search, sites, nearest, options, stress_options, max_deflection, max_stress)
    top, top_values, top_meets = _top(search, checked, options.keep, max_deflection, max_stress)
    tradeoff, stress_front = _fronts(search, top)
    return LayoutChoice(
        grasps=sites.grasps(top), sdqm=top_values[:, 0], max_deflection=top_values[:, 1],
        max_von_mises=top_values[:, 2], meets_limits=top_meets, layouts=top, tradeoff=tradeoff,
        stress_front=stress_front, evaluated=len(search.table), seconds=time.perf_counter() - start,
        evaluator=search.evaluator, objective=objective, sites=len(sites), verified=len(checked),
        search_limits={key: None if value is None else float(value)
                       for key, value in (("max_deflection", search.max_deflection), ("max_stress", search.max_stress))},
    )
