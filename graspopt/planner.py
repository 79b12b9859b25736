"""The fixture planner: where the clamps go, how hard they close, and what the sheet feels.

:func:`plan` runs the whole flow on a problem or a part: a constrained search (the
continuous optimizer by default), every quality measure and force closure of the result,
the minimal clamp closing forces for the problem's loads with their safety margin, and
(when scikit-fem is installed) the stress and sag of the held sheet, and the verdict: PASS
only when the grasp is feasible, the closing forces hold ``safety_factor`` times every load
case within the clamp rating, and the sheet stays within yield / safety factor (and the sag
limit). It chooses the clamp that fits (``clamp="auto"``) and the number of clamps
(``n_clamps="auto"``), and when nothing passes it says why (:attr:`Plan.diagnosis`).
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import _checks
from ._checks import GraspoptError
from .units import GRAVITY, METHODS, UNITS, unit_scale

# The planning stack (trimesh, fcl, scipy's solvers, the kernels) is imported by the functions
# that use it, so that ``import graspopt.planner`` (and the CLI's start) costs little more than
# numpy: tests/test_planner.py checks that it loads no scipy.optimize, trimesh or numba.

__all__ = ["plan", "CLAMP_PRESETS", "clamp_preset"]

#: The clamp presets of ``clamp=``, largest first.
CLAMP_PRESETS = ("large", "medium", "small")

#: How many of the search's best grasps are tried, in quality order, when the best one needs
#: more closing force than the clamp rating.
FORCE_CANDIDATES = 20

#: Random grasps drawn to find out which constraint rejects the grasps of an infeasible plan.
DIAGNOSIS_GRASPS = 2000

#: Relative slack on the verdict's comparisons (the programs are solved to about 1e-8).
_VERDICT_TOLERANCE = 1e-6

_ADVICE = {
    "reach": "a clamp with a deeper throat (clamp='large', --clamp large) or fewer clamps",
    "pad_overhang": "a clamp with smaller pads (clamp='small', --clamp small, or a FILE.toml with a smaller pad_size)",
    "keep_out": "a smaller keep-out region",
    "workspace": "a larger workspace or a robot base closer to the part",
    "collision_part": "a smaller clamp (clamp='small', --clamp small)",
    "approach": "a smaller clamp (clamp='small', --clamp small), whose path in is clear",
    "collision_obstacle": "moving the obstacles or a smaller clamp (clamp='small', --clamp small)",
    "collision_clamp": "fewer clamps (n_clamps, --clamps) or a smaller clamp (clamp='small', --clamp small)",
}


def clamp_preset(name) -> ClampModel:
    """A clamp preset by name: ``"small"`` (50 mm throat), ``"medium"`` (100 mm, the
    :class:`ClampModel` defaults) or ``"large"`` (250 mm).

    Examples
    --------
    >>> clamp_preset("small").throat_depth
    0.05
    """
    from .constraints import ClampModel
    if name == "small":
        return ClampModel.small()
    if name == "medium":
        return ClampModel(name="medium clamp")
    if name == "large":
        return ClampModel.large()
    raise GraspoptError(f"clamp: unknown preset {name!r}; expected one of {CLAMP_PRESETS}, 'auto', a ClampModel or a .toml file")


def _jaws_fit(clamp, part) -> bool:
    """A clamp fits a part when its pad covers at most a quarter, and its jaws at most half,
    of the part's middle characteristic length."""
    middle = float(part.lengths[1])
    return clamp.pad_size <= 0.25 * middle and clamp.jaw_width <= 0.5 * middle


def _clamp_choices(clamp, problem, part):
    """The clamp models to try, in order."""
    from .constraints import ClampModel
    from .problems import load_clamp
    if isinstance(clamp, ClampModel):
        return [clamp]
    if isinstance(clamp, (str, os.PathLike)) and str(clamp) != "auto":
        if str(clamp) in CLAMP_PRESETS:
            return [clamp_preset(str(clamp))]
        if str(clamp).lower().endswith(".toml") or Path(clamp).is_file():
            return [load_clamp(clamp)]
        clamp_preset(str(clamp))  # raises, naming the choices
    if clamp != "auto":
        raise GraspoptError(f"clamp: expected 'auto', one of {CLAMP_PRESETS}, a ClampModel or a .toml file, got {clamp!r}")
    if problem is not None and problem.clamp:
        return [problem.clamp_model()]
    presets = [clamp_preset(name) for name in CLAMP_PRESETS]
    fitting = [i for i, preset in enumerate(presets) if _jaws_fit(preset, part)]
    return presets[fitting[0]:] if fitting else presets[-1:]


def _axis_names(prefix=""):
    return [f"{prefix}weight {sign}{axis}" for axis in "xyz" for sign in "+-"]


def _load_cases(part, factor, point_loads, orientations, loads):
    """(k, 6) load cases about the centre of mass and a name for each."""
    from .loads import problem_loads
    if loads is not None:
        loads = _checks.finite_array("loads", loads)
        loads = np.atleast_2d(loads)
        if loads.ndim != 2 or loads.shape[1] != 6:
            raise GraspoptError(f"loads: expected (k, 6) wrenches about the centre of mass, got shape {loads.shape}")
        return loads, [f"case {i}" for i in range(len(loads))]
    loads = problem_loads(part, factor, point_loads=point_loads, orientations=orientations)
    if orientations == "axes":
        names = _axis_names()
    else:
        directions = loads[:, :3] - sum((np.asarray(p["force"], dtype=float) for p in point_loads), np.zeros(3))
        unit = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        names = [f"weight along ({u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f})" for u in unit]
    if point_loads:
        names = [f"{name} + {len(point_loads)} process load(s)" for name in names]
    return loads, names


def _stress_accelerations(part, orientations):
    """The stress and sag cases at 1 g: the weight along + and - the part's principal axes
    (``"any"``: they turn with the part, so the result does not depend on how the file is
    oriented, and the normal of a flat sheet, its worst bending case, is one of them) or along
    the world axes (``"axes"``, the paper's six)."""
    from .loads import gravity_accelerations
    return gravity_accelerations(1.0, part.frame if orientations == "any" else None)


def _stress_summary(result, factor, point_loads):
    from .loads import acceleration_names
    along = ("the world axes" if np.allclose(np.abs(result.accelerations[::2]) / np.abs(result.accelerations).max(),
                                              np.eye(3), atol=1e-9) else "the part's principal axes")
    return {
        "cases": acceleration_names(result.accelerations),
        "max_von_mises": result.max_von_mises,
        "location": result.location,
        "max_von_mises_sheet": result.max_von_mises_sheet,
        "max_deflection": result.max_deflection,
        "deflection_location": result.deflection_location,
        "worst": result.worst,
        "safety_factor": float(np.nanmin(result.safety_factor)),
        "yield_strength": result.yield_strength,
        "model": result.model,
        "factor": factor,
        "loads": f"self-weight along + and - {along}" + (f" plus {len(point_loads)} process load(s)"
                                                         if point_loads else ""),
    }


def _resolve_part(problem_or_part):
    from .part import Part
    from .problems import Problem, load_problem
    if isinstance(problem_or_part, (str, os.PathLike)):
        problem_or_part = load_problem(problem_or_part)
    if isinstance(problem_or_part, Problem):
        problem = problem_or_part
        if problem.planar:
            raise GraspoptError("problem: plan() needs a 3D sheet-metal part; planar problems are for the measure studies")
        return problem.part, problem
    if isinstance(problem_or_part, Part):
        return problem_or_part, None
    raise GraspoptError(f"problem_or_part: expected a Problem, a Part or a problem name/path, got {type(problem_or_part).__name__}")


def _clamp_poses(part, grasp, clamp, closing):
    """Per clamp: contact, approach, jaw axis, rotation and transform (the clamp frame)."""
    from .constraints import ClampModel
    model = clamp if clamp is not None else ClampModel()
    transforms, edge = model.poses(part, grasp.points, grasp.normals, grasp.faces)
    scale = unit_scale(_units_of(part))
    return [
        {
            "index": i,
            "point": transforms[i, :3, 3],
            "point_in_units": transforms[i, :3, 3] / scale,
            "approach": transforms[i, :3, 0],
            "jaw_axis": transforms[i, :3, 2],
            "rotation": transforms[i, :3, :3],
            "transform": transforms[i],
            "closing_force": float(closing[i]),
            "edge_distance": float(edge[i]),
        }
        for i in range(grasp.n_contacts)
    ]


def _units_of(part):
    units = (getattr(part, "info", None) or {}).get("units", "m")
    return units if units in UNITS else "m"


def _governing(forces, grasp, closing):
    """The clamp closing hardest, and the load case that needs its full closing force."""
    if not np.all(np.isfinite(closing)) or len(closing) == 0:
        return None, None
    clamp = int(np.argmax(closing))
    jaws = np.asarray(forces.jaw_forces)[:, clamp]  # (k, jaws, d)
    normal = grasp.jaw_normals()[clamp]  # (jaws, d)
    pressing = np.einsum("kjd,jd->kj", jaws, normal).max(axis=1)
    return clamp, int(np.argmax(pressing))


def _diagnose(part, constraints, n, seed, grasp_kwargs):
    """Which constraint rejects the grasps, over random grasps, and the best near-feasible one."""
    from .constraints import ClampModel, VIOLATION_KINDS
    from .search import sample
    draws = sample(part, n, m=DIAGNOSIS_GRASPS, seed=seed, **grasp_kwargs)
    ok, kinds = constraints.feasible(part, draws.grasps, return_kinds=True)
    counts = {kind: int(np.sum(kinds == kind)) for kind in VIOLATION_KINDS}
    counts = {kind: count for kind, count in counts.items() if count}
    holding = int(np.sum(constraints.contact_feasible(part, np.arange(len(part.mesh.faces)))))
    binding = max(counts, key=counts.get) if counts else None
    clamp = constraints.clamp
    if holding < n:
        message = (f"only {holding} of {len(part.mesh.faces)} faces can hold the {clamp.name} at all "
                   f"(throat {clamp.throat_depth * 1e3:.4g} mm); {n} clamps need {n}")
    else:
        rejected = ", ".join(f"{kind} {count}" for kind, count in sorted(counts.items(), key=lambda kv: -kv[1]))
        message = (f"of {len(kinds)} random {n}-clamp grasps with the {clamp.name}, {int(ok.sum())} are feasible; "
                   f"rejected by {rejected}")
    if binding is not None:
        advice = _ADVICE[binding]
        if "clamp='small'" in advice and clamp.jaw_width <= ClampModel.small().jaw_width:
            advice = "fewer clamps (n_clamps, --clamps) or a clamp smaller than the presets (--clamp FILE.toml)"
        if binding == "pad_overhang" and clamp.pad_size <= ClampModel.small().pad_size:
            advice = "a clamp with pads smaller than the presets' (--clamp FILE.toml with a smaller pad_size)"
        if binding == "reach" and clamp.throat_depth >= ClampModel.large().throat_depth:
            advice = ("a clamp with a deeper throat than the presets (clamp='FILE.toml', --clamp FILE.toml), "
                      "fewer clamps, or a part with free edges (a closed solid has none)")
        message += f"; binding: {binding}: try {advice}"
    order = np.argsort(-draws.qualities, kind="stable")
    nearest = draws.grasps[int(order[0])]
    return {"message": message, "rejected": counts, "binding": binding, "grasps_tried": int(len(kinds)),
            "feasible_grasps": int(ok.sum()), "faces_that_can_hold": holding, "clamp": clamp.name}, nearest


def _search(part, n, method, measure, seed, m, constraints, grasp_kwargs):
    from .optimizer import optimize
    from .search import exhaustive, sample
    if method == "optimize":
        return optimize(part, n, constraints=constraints, seed=seed, measure=measure, m=m, **grasp_kwargs)
    if method == "sample":
        return sample(part, n, m=m, measure=measure, seed=seed, constraints=constraints, **grasp_kwargs)
    return exhaustive(part, n, measure=measure, constraints=constraints, **grasp_kwargs)


def _ranked_candidates(result, part, constraints):
    """The search's feasible grasps, best first (at most FORCE_CANDIDATES), as a batch."""
    if result.grasps is not None and len(result.qualities):
        candidates, qualities = result.top(FORCE_CANDIDATES)
    else:
        candidates = result.grasp.replace(
            points=result.grasp.points[None], normals=result.grasp.normals[None],
            faces=None if result.grasp.faces is None else result.grasp.faces[None],
            barycentric=None if result.grasp.barycentric is None else result.grasp.barycentric[None],
        )
        qualities = np.array([result.quality])
    if constraints is not None:
        ok = np.asarray(constraints.feasible(part, candidates), dtype=bool)
        ok[0] = ok[0] or bool(result.feasible)  # the search's own (exact) verdict on its best
        index = np.flatnonzero(ok)
        if len(index) == 0:
            index = np.array([0])
        candidates, qualities = candidates[index], qualities[index]
    return candidates, qualities


def _attempt(part, n, constraints, method, measure, seed, m, grasp_kwargs, loads, safety_factor, force_norm,
             max_force, progress, layout=None):
    """One search with one set of constraints and clamp count: the best grasp whose forces stay within the rating."""
    from .forces import ForceResult, clamp_forces
    from .quality import evaluate
    clamp = None if constraints is None else constraints.clamp
    label = "no constraints" if clamp is None else clamp.name
    start = time.perf_counter()
    result = _search(part, n, method, measure, seed, m, constraints, grasp_kwargs)
    found = result.grasp is not None and (constraints is None or result.feasible)
    attempt = {"n": n, "clamp": clamp, "constraints": constraints, "result": result, "diagnosis": None,
               "search_time": time.perf_counter() - start}
    progress(f"{n} clamps, {label}: search {attempt['search_time']:.1f} s, "
             + ("found a feasible grasp" if found else "no feasible grasp"))
    start = time.perf_counter()
    if not found:
        attempt["diagnosis"], attempt["grasp"] = _diagnose(part, constraints, n, seed, grasp_kwargs)
        attempt["quality"] = float(evaluate(measure, attempt["grasp"], part.lengths))
        attempt["forces"] = clamp_forces(attempt["grasp"], safety_factor * loads, norm=force_norm,
                                         max_force=max_force, center=part.center_mass)
        attempt["force_time"] = time.perf_counter() - start
        return attempt
    candidates, qualities = _ranked_candidates(result, part, constraints)
    if layout is not None:  # rank by sag / stress (graspopt.fem.layout), see _layout_candidates
        candidates, qualities, attempt["layout"] = _layout_candidates(part, n, constraints, candidates, measure,
                                                                      seed, m, grasp_kwargs, layout, progress)
    batch = clamp_forces(candidates, safety_factor * loads, norm=force_norm, max_force=max_force, center=part.center_mass)
    held = np.flatnonzero(np.atleast_1d(batch.ok))
    chosen = int(held[0]) if len(held) else 0
    attempt["grasp"], attempt["quality"] = candidates[chosen], float(qualities[chosen])
    attempt["candidates"], attempt["candidate_qualities"], attempt["held"] = candidates, qualities, held
    pick = {name: np.asarray(getattr(batch, name))[chosen] for name in ForceResult.__dataclass_fields__}
    attempt["forces"] = ForceResult(str(pick["status"]), pick["closing"], pick["jaw_forces"], float(pick["objective"]),
                                    float(pick["residual"]), str(pick["message"]))
    attempt["rank"] = chosen
    attempt["force_time"] = time.perf_counter() - start
    return attempt


def _progress_printer(progress):
    if progress is None or progress is False:
        return lambda message: None
    if progress is True:
        return lambda message: print(f"graspopt: {message}", file=sys.stderr, flush=True)
    if callable(progress):
        return progress
    raise GraspoptError(f"progress: expected None, a bool or a callable taking a message, got {progress!r}")

# -- layouts that keep the sheet flat (graspopt.fem.layout) -------------------------------------

#: Layouts the sag/stress objectives draw (or fewer when all combinations are tried).
LAYOUT_DRAWS = 2000

#: The best layouts re-ranked by a full go.stress solve (the evaluator's mesh is coarse at the pads).
LAYOUT_VERIFIED = 10

#: The search options ``plan(layout_options=...)`` passes to :func:`choose_layout` (:class:`LayoutOptions` fields).
LAYOUT_SEARCH_OPTIONS = ("m", "verify", "starts", "refine_rounds", "global_rounds", "neighbours", "exhaustive_limit",
                         "keep", "calibration_rounds", "surface_samples")


def _layout_options(objective, max_deflection, max_stress, safety_factor, part, problem, stress_options,
                    auto=False, orientations="axes", search=None):
    """None for ``objective="sdqm"`` without ``max_stress``, else the options of :func:`choose_layout`.

    ``auto`` (``n_clamps="auto"``): with a limit given, the clamp count is chosen from the layout
    trade-off, so the layout choice runs (``"sdqm"`` becomes the best SDQM within the limits) and
    the stress limit defaults to the verdict's yield / safety factor. ``orientations`` sets the
    load cases as for the plan's stress (:func:`_stress_accelerations`); ``search``, the
    ``layout_options`` of :func:`plan`, are checked against :data:`LAYOUT_SEARCH_OPTIONS`.
    """
    from .layouts import OBJECTIVES
    search = dict(search or {})
    unknown = sorted(set(search) - set(LAYOUT_SEARCH_OPTIONS))
    if unknown:
        raise GraspoptError(f"layout_options: unknown {unknown}; expected any of {LAYOUT_SEARCH_OPTIONS}")
    if objective not in OBJECTIVES:
        raise GraspoptError(f"objective: expected one of {OBJECTIVES}, got {objective!r}")
    if max_stress is not None:
        max_stress = _checks.positive("max_stress", max_stress)
    limited = max_deflection is not None or max_stress is not None
    if objective == "sdqm" and max_stress is None and not (auto and limited):
        return None
    if (objective == "constrained" or (auto and limited)) and max_stress is None:
        max_stress = part.material.yield_strength / safety_factor
        max_stress = max_stress if np.isfinite(max_stress) else None
    if objective == "constrained" and max_stress is None and max_deflection is None:
        raise GraspoptError("objective='constrained' needs max_deflection or max_stress (or a material yield strength)")
    options = {key: value for key, value in (stress_options or {}).items()
               if key in ("pad_radius", "exclusion", "element_size", "load_radius", "max_unknowns")}
    options["factor"] = problem.loads.get("gravity", 1.0) if problem is not None else 1.0
    options["accelerations"] = _stress_accelerations(part, orientations)  # the plan's stress cases
    options["point_loads"] = tuple(problem.loads.get("point", ())) if problem is not None else ()
    # the layouts are verified by the plan's own stress analysis
    search["stress_options"] = {"load_exclusion": 0.0, **(stress_options or {}),
                                **{key: options[key] for key in ("factor", "accelerations", "point_loads")}}
    return {"objective": "constrained" if objective == "sdqm" else objective, "max_deflection": max_deflection,
            "max_stress": max_stress, "options": options, "auto": bool(auto and limited), "search": search}


def _layout_candidates(part, n, constraints, candidates, measure, seed, m, grasp_kwargs, layout, progress):
    """The feasible layouts best for ``layout["objective"]``, best first, with the search's best among the sites."""
    from .layouts import choose_layout
    from .quality import evaluate
    start = time.perf_counter()
    search = {"m": max(m, LAYOUT_DRAWS), "verify": LAYOUT_VERIFIED, **layout["search"]}
    choice = choose_layout(part, n, layout["objective"], constraints=constraints, seed=seed,
                           max_deflection=layout["max_deflection"], max_stress=layout["max_stress"],
                           include=candidates[0] if candidates.faces is not None else None, grasp_kwargs=grasp_kwargs,
                           **search, **layout["options"])
    progress(f"{n} clamps: {choice.evaluated} layouts by {layout['objective']} in {time.perf_counter() - start:.1f} s")
    return choice.grasps, np.asarray(evaluate(measure, choice.grasps, part.lengths), dtype=float), choice


def _with_tradeoff(chosen, search_info, planned):
    """The plan with the SDQM/sag trade-off of the layout choice (``plan.tradeoff``, ``plan.search["layout"]``)."""
    choice = chosen.get("layout")
    if choice is None:
        return planned
    rank = chosen.get("rank", 0)
    tradeoff = [dict(t, chosen=t["rank"] == rank) for t in choice.tradeoff]
    stress_front = [dict(t, chosen=t["rank"] == rank) for t in choice.stress_front]
    planned = dataclasses.replace(planned, tradeoff=tradeoff)
    search_info["layout"] = {"objective": choice.objective, "evaluated": choice.evaluated, "sites": choice.sites,
                             "seconds": choice.seconds, "tradeoff": tradeoff, "stress_tradeoff": stress_front,
                             "max_deflection": float(choice.max_deflection[rank]),
                             "max_von_mises": float(choice.max_von_mises[rank]),
                             "meets_limits": bool(choice.meets_limits[rank])}
    return planned



def plan(problem_or_part, n_clamps=None, method=None, measure=None, constraints="default", clamp="auto", seed=None,
         m=None, safety_factor=2.0, orientations="any", loads=None, max_force=None, force_norm="l2",
         max_deflection=None, stress=None, stress_options=None, stress_top_k=None, max_clamps=8, contact=None,
         mu=None, cone_edges=None, progress=None, objective="sdqm", max_stress=None, layout_options=None) -> Plan:
    """Plan a fixture: place the clamps, prove the grasp holds with a safety reserve, size the forces.

    Parameters
    ----------
    problem_or_part : Problem, Part or str
        A problem, a part, or a bundled problem name / TOML path.
    n_clamps : int or "auto", optional
        Default the problem's ``[search] n_clamps`` (else 4). ``"auto"``: the fewest clamps
        from 3 to ``max_clamps`` whose plan passes. With ``max_deflection`` or ``max_stress``
        given, the count comes from the layout trade-off: for each count in turn the layouts
        are chosen by :func:`graspopt.choose_layout` (``objective="sdqm"`` becomes the best
        SDQM within the limits, the stress limit defaulting to yield / ``safety_factor``), a
        count whose best layout (re-checked by :func:`graspopt.stress`) exceeds a limit is
        skipped, and the first whose plan passes is kept; each attempt's ``within_limits`` is
        in ``plan.search["attempts"]``. Without limits, clamps are added until the verdict
        passes.
    method : {"optimize", "sample", "exhaustive"}, optional
        Default the problem's ``[search] method`` (else ``"optimize"``).
    measure : str, optional
        Measure to maximise; default the problem's ``[search] measure`` (else ``"sdqm"``).
    constraints : "default", Constraints or None
        ``"default"``: collision and reach checks with the clamp of ``clamp``; a
        :class:`Constraints` as given (its clamp); None plans without constraints.
    clamp : "auto", "small", "medium", "large", ClampModel or path
        The clamp (with ``constraints="default"``). ``"auto"``: the problem's ``[clamp]`` if
        it has one, else the largest preset whose jaws fit the part (pad at most a quarter,
        jaws at most half of the part's middle length), then the smaller presets in turn
        when no feasible grasp exists with it (a clamp's size changes where it fits, not
        the forces or the stress). A path names a TOML file of :class:`ClampModel` keys.
    seed : int, optional
        Seed of the search; default the problem's ``[search] seed`` (else 0).
    m : int, optional
        Grasps drawn by ``"sample"`` (and starts drawn for ``"optimize"``); default the
        problem's ``[search] m`` (else 300).
    safety_factor : float
        Closing forces are sized to hold ``safety_factor`` times every load case (>= 1); the
        verdict passes only with at least that margin, the stress within yield / safety factor.
    orientations : {"any", "axes"}
        Default load cases: the weight in every orientation of the handled part (cases whose
        hull holds the weight in any direction, :func:`graspopt.gravity_loads`), or along the
        six axes only (the paper's cases), each with the problem's process loads. The stress
        and sag are computed for the weight along + and - the part's principal axes
        (``Part.frame``) with ``"any"``, so that they do not depend on how the CAD file is
        oriented (a flat sheet's normal, its worst bending case, is one of them; orientations
        between the axes are not searched), and along the world axes with ``"axes"``.
    loads : (k, 6) float, optional
        Explicit load cases about the centre of mass (N, N m) instead.
    max_force : float, optional
        Clamp rating, N: no closing force above it. When the best grasp needs more, the next
        best feasible grasps of the search are tried, then (``n_clamps="auto"``) more clamps.
    force_norm : {"l2", "sum", "max"}
        What the closing forces minimise (:func:`graspopt.clamp_forces` ``norm``).
    max_deflection : float, optional
        Largest allowed sag of the sheet under the stress load cases, m (checked by the verdict).
    stress : bool, optional
        Run the FEM stress and sag analysis (default True).
    stress_options : dict, optional
        Keyword arguments of :func:`graspopt.stress` (the load cases follow ``orientations``:
        not ``accelerations`` or ``factor``).
    stress_top_k : int, optional
        Stress-aware choice: among the ``k`` best feasible grasps that hold the loads, keep the
        least stressed (one FEM solve each).
    max_clamps : int
        Most clamps ``n_clamps="auto"`` tries.
    contact, mu, cone_edges : optional
        Contact model; default the problem's.
    progress : bool or callable, optional
        ``True`` prints a line per stage to stderr; a callable receives each message.
    objective : {"sdqm", "deflection", "stress", "constrained"}
        What chooses among the feasible layouts: the search's measure (default); the least
        sag or the least von Mises stress under the weight cases; or the best SDQM with sag
        at most ``max_deflection`` and stress at most ``max_stress``. The last three evaluate
        every (or ``LAYOUT_DRAWS`` random) feasible layout of face-centroid sites plus the
        search's best grasp exactly with :class:`graspopt.fem.LayoutEvaluator`
        (:func:`graspopt.choose_layout`), re-rank the best ``LAYOUT_VERIFIED`` with a full
        :func:`graspopt.stress` solve each, and put the Pareto front of SDQM against sag in
        ``plan.tradeoff`` (and ``plan.search["layout"]``).
    max_stress : float, optional
        Largest allowed von Mises stress for the layout choice, Pa; with
        ``objective="constrained"`` the default is yield / ``safety_factor``.
    layout_options : dict, optional
        Search options of the layout choice, passed to :func:`graspopt.choose_layout`:
        any of ``m`` (default ``LAYOUT_DRAWS``), ``verify`` (default ``LAYOUT_VERIFIED``),
        ``starts``, ``refine_rounds``, ``global_rounds``, ``neighbours``, ``exhaustive_limit``,
        ``keep``, ``calibration_rounds``, ``surface_samples`` (continuous refinement off the
        face centroids). Checked always, used only where a layout search runs
        (not for the default ``objective="sdqm"`` without ``max_stress``, nor ``n_clamps="auto"``
        without a limit), so one set of options can serve several plans.

    Returns
    -------
    plan : Plan
        Always a plan: ``plan.passed`` (and ``plan.verdict``) say whether it holds; a plan with
        no feasible grasp carries the best near-feasible grasp, its violations and a
        ``diagnosis`` naming the binding constraint and what to change.

    Raises
    ------
    GraspoptError
        For bad arguments, named.

    Examples
    --------
    >>> import graspopt as go
    >>> result = go.plan("sheet", n_clamps=3, method="sample", m=50, stress=False)
    >>> result.verdict["status"], result.margin >= 2.0 * (1 - 1e-6)
    ('PASS', True)
    """
    from .closure import is_force_closure
    from .constraints import Constraints
    from .fem import stress as stress_analysis
    from .forces import FORCE_NORMS, clamp_forces, load_margin
    from .grasp import ContactModel
    from .loads import point_load, sphere_directions
    from .plans import ORIENTATION_SAMPLES, Plan, verdict_line
    from .quality import evaluate, measure_names
    part, problem = _resolve_part(problem_or_part)
    defaults = {key: value for key, value in (problem.search if problem is not None else {}).items() if value is not None}
    method = defaults.get("method", "optimize") if method is None else method
    measure = defaults.get("measure", "sdqm") if measure is None else measure
    seed = defaults.get("seed", 0) if seed is None else seed
    if method not in METHODS:
        raise GraspoptError(f"method: expected one of {METHODS}, got {method!r}")
    if measure not in measure_names():
        raise GraspoptError(f"measure: unknown measure {measure!r}; expected one of {measure_names()}")
    max_clamps = _checks.count("max_clamps", max_clamps, 3, _checks.MAX_CLAMPS)
    if n_clamps == "auto":
        counts = list(range(3, max_clamps + 1))
    else:
        n_default = defaults.get("n_clamps", 4) if n_clamps is None else n_clamps
        counts = [_checks.count("n_clamps", n_default, 2, _checks.MAX_CLAMPS)]
    m = _checks.count("m", defaults.get("m", 300) if m is None else m, 1, _checks.MAX_SAMPLES)
    safety_factor = _checks.finite_number("safety_factor", safety_factor)
    if safety_factor < 1:
        raise GraspoptError(f"safety_factor: must be >= 1 (forces are sized for safety_factor x the loads), got {safety_factor!r}")
    if max_force is not None:
        max_force = _checks.positive("max_force", max_force)
    if max_deflection is not None:
        max_deflection = _checks.positive("max_deflection", max_deflection)
    if orientations not in ("any", "axes"):
        raise GraspoptError(f"orientations: expected 'any' or 'axes', got {orientations!r}")
    if force_norm not in FORCE_NORMS:
        raise GraspoptError(f"force_norm: expected one of {FORCE_NORMS}, got {force_norm!r}")
    say = _progress_printer(progress)
    layout = _layout_options(objective, max_deflection, max_stress, safety_factor, part, problem, stress_options,
                             auto=n_clamps == "auto", orientations=orientations, search=layout_options)
    stress = True if stress is None else bool(stress)
    if not stress and (max_deflection is not None or max_stress is not None):
        raise GraspoptError("max_deflection / max_stress: the limits need the stress analysis (stress=True)")
    if stress_top_k is not None:
        stress_top_k = _checks.count("stress_top_k", stress_top_k, 1)
        if not stress:
            raise GraspoptError("stress_top_k: the stress-aware choice needs the stress analysis (stress=True)")
    factor = problem.loads.get("gravity", 1.0) if problem is not None else 1.0
    point_loads = tuple(problem.loads.get("point", ())) if problem is not None else ()
    stress_options = dict(stress_options or {})
    if stress_options:
        try:
            inspect.signature(stress_analysis).bind_partial(part, None, **stress_options)
        except TypeError as error:
            raise GraspoptError(f"stress_options: {error}") from None
        owned = sorted(set(stress_options) & {"accelerations", "factor", "point_loads"})
        if owned:
            raise GraspoptError(f"stress_options: {', '.join(owned)} come from the plan's load cases (orientations, "
                                "the problem's [loads]); not accepted here")
    _, model = ContactModel.of(problem if problem is not None else part, contact, mu, cone_edges)
    grasp_kwargs = model.kwargs()
    if isinstance(constraints, Constraints):
        if clamp != "auto":
            raise GraspoptError("clamp: give either constraints=Constraints(clamp=...) or clamp=, not both")
        choices = [constraints]  # the user's, obstacles, keep-out and workspace included
    elif constraints is None:
        choices = [None]
    elif constraints == "default":
        choices = [Constraints(clamp=model) for model in _clamp_choices(clamp, problem, part)]
    else:
        raise GraspoptError(f"constraints: expected a Constraints, 'default' or None, got {constraints!r}")
    explicit_loads = loads
    loads, case_names = _load_cases(part, factor, point_loads, orientations, loads)
    stress_cases = _stress_accelerations(part, orientations)

    attempts, timings = [], {"search": 0.0, "forces": 0.0}
    geometry_failed = set()

    def finish(chosen):
        """The plan of one attempt: stress, measures, margins and the verdict."""
        constraints = chosen["constraints"]
        grasp, forces = chosen["grasp"], chosen["forces"]
        result = chosen["result"]
        search_info = {"quality": chosen["quality"], "evaluated": result.evaluated, "drawn": result.drawn,
                       "feasible": chosen["diagnosis"] is None, "message": result.message, "rank": chosen.get("rank", 0),
                       "attempts": [{"n_clamps": a["n"], "clamp": None if a["clamp"] is None else a["clamp"].name,
                                     "feasible": a["diagnosis"] is None, "held": bool(a["diagnosis"] is None and len(a["held"])),
                                     "seconds": a["search_time"] + a["force_time"],
                                     **({"within_limits": a["within_limits"]} if "within_limits" in a else {})}
                                    for a in attempts]}
        if max_force is not None and chosen.get("rank", 0) > 0:
            search_info["message"] = (f"the best grasp needs more than max_force={max_force:g} N; "
                                      f"kept the search's grasp of rank {chosen['rank']}")

        stress_summary = stress_result = None
        if stress and chosen["diagnosis"] is None:
            options = {"point_loads": point_loads, "load_exclusion": 0.0, **stress_options}
            say(f"stress and sag of the held sheet: {len(part.mesh.faces)} faces, "
                f"{1 if stress_top_k is None else min(stress_top_k, len(chosen['held']))} grasp(s)...")
            start = time.perf_counter()
            if stress_top_k is not None and len(chosen["held"]) > 1:
                held = chosen["held"][:stress_top_k]
                results = [stress_analysis(part, chosen["candidates"][int(i)], accelerations=stress_cases, factor=factor,
                                           **options) for i in held]
                worst = np.array([r.worst for r in results], dtype=float)
                sag = np.array([np.nanmax(r.max_deflection) for r in results], dtype=float)
                pick = int(np.nanargmin(worst)) if np.isfinite(worst).any() else 0
                rank = int(held[pick])
                grasp = chosen["candidates"][rank]
                forces = clamp_forces(grasp, safety_factor * loads, norm=force_norm, max_force=max_force,
                                      center=part.center_mass)
                stress_result = results[pick]
                search_info["quality"] = float(chosen["candidate_qualities"][rank])
                search_info["stress_choice"] = {"candidates": len(results), "chosen_rank": rank, "ranks": held,
                                                "worst": worst, "quality": chosen["candidate_qualities"][held],
                                                "max_deflection": sag}
            else:
                stress_result = stress_analysis(part, grasp, accelerations=stress_cases, factor=factor, **options)
            stress_summary = _stress_summary(stress_result, factor, point_loads)
            timings["stress"] = time.perf_counter() - start
            say(f"stress and sag ({stress_result.model} model): {timings['stress']:.1f} s")

        start = time.perf_counter()
        qualities = {name: float(evaluate(name, grasp, part.lengths)) for name in measure_names()}
        closure = bool(is_force_closure(grasp))
        feasibility = None if constraints is None else constraints.check(part, grasp)
        timings["evaluate"] = time.perf_counter() - start

        start = time.perf_counter()
        closing = np.asarray(forces.closing, dtype=float)
        margin = orientation_margin = 0.0
        if forces.ok:
            margin = float(load_margin(grasp, closing, loads, center=part.center_mass))
            weight = part.mass * GRAVITY * factor * sphere_directions(ORIENTATION_SAMPLES)
            every_orientation = np.hstack([weight, np.zeros_like(weight)])
            for load in point_loads:
                every_orientation = every_orientation + point_load(load["force"], load["point"], part.center_mass)
            orientation_margin = float(load_margin(grasp, closing, every_orientation, center=part.center_mass))
        timings["forces"] += time.perf_counter() - start

        governing_clamp, governing_case = _governing(forces, grasp, closing) if forces.ok else (None, None)
        reasons = []
        if feasibility is not None and not feasibility.ok:
            reasons.append("the clamps violate " + ", ".join(sorted(feasibility.kinds)))
        if not forces.ok:
            reasons.append(f"the clamps cannot hold {safety_factor:g} x the loads"
                           + (f" within max_force={max_force:g} N" if max_force is not None else "")
                           + (": try more clamps (n_clamps='auto', --clamps auto)" if n_clamps != "auto" else ""))
        elif margin < safety_factor * (1 - _VERDICT_TOLERANCE):
            reasons.append(f"load margin {margin:.4g} is below the safety factor {safety_factor:g}")
        if (forces.ok and explicit_loads is None and orientations == "any"
                and orientation_margin < safety_factor * (1 - _VERDICT_TOLERANCE)):
            reasons.append(f"the weight in its worst orientation leaves a margin of {orientation_margin:.4g}")
        material = part.material
        allowable = material.yield_strength / safety_factor
        if stress_summary is not None:
            if not np.isfinite(stress_summary["worst"]):
                reasons.append("the stress could not be evaluated outside the pad exclusion zones (they cover the "
                               "sheet): pass a smaller stress_options exclusion")
            if np.isfinite(allowable) and stress_summary["worst"] > allowable:
                reasons.append(f"max von Mises stress {stress_summary['worst'] / 1e6:.4g} MPa exceeds yield / "
                               f"{safety_factor:g} = {allowable / 1e6:.4g} MPa")
            if max_stress is not None and stress_summary["worst"] > max_stress:
                reasons.append(f"max von Mises stress {stress_summary['worst'] / 1e6:.4g} MPa exceeds max_stress="
                               f"{max_stress / 1e6:.4g} MPa")
            sag = float(np.nanmax(stress_summary["max_deflection"]))
            if max_deflection is not None and sag > max_deflection:
                reasons.append(f"max sag {sag * 1e3:.4g} mm exceeds max_deflection={max_deflection * 1e3:.4g} mm")
        elif max_deflection is not None:
            reasons.append("max_deflection was given but the sag was not computed (stress=False or no scikit-fem)")
        verdict = {
            "status": "FAIL" if reasons else "PASS",
            "margin": margin,
            "required_safety_factor": safety_factor,
            "orientation_margin": orientation_margin,
            "governing_clamp": governing_clamp,
            "governing_case": governing_case,
            "governing_case_name": None if governing_case is None else case_names[governing_case],
            "reasons": reasons,
            "stress_allowable": allowable,
            "deflection_limit": max_deflection,
        }
        say(verdict_line(verdict))
        clamp_used = None if constraints is None else constraints.clamp
        return _with_tradeoff(chosen, search_info, Plan(
            name=problem.name if problem is not None else part.name,
            method=method,
            measure=measure,
            grasp=grasp,
            qualities=qualities,
            force_closure=closure,
            feasibility=feasibility,
            forces=forces,
            margin=margin,
            orientation_margin=orientation_margin,
            loads=loads,
            stress=stress_summary,
            search=search_info,
            timings=timings,
            part_summary={"name": part.name, "faces": int(len(part.mesh.faces)), "lengths": part.lengths,
                          "thickness": part.thickness, "mass": part.mass, "material": part.material.name},
            verdict=verdict,
            clamps=_clamp_poses(part, grasp, clamp_used, closing),
            clamp_model=None if clamp_used is None else dataclasses.asdict(clamp_used),
            load_cases=case_names,
            units=_units_of(part),
            diagnosis=chosen["diagnosis"],
            constraints=constraints,
            stress_result=stress_result,
        ))

    planned = None
    for n in counts:
        attempt = None
        for index, choice in enumerate(choices):
            if index in geometry_failed:
                continue  # more clamps cannot make a clamp that fits nowhere fit
            candidate = _attempt(part, n, choice, method, measure, seed, m, grasp_kwargs, loads, safety_factor,
                                 force_norm, max_force, say, layout=layout)
            timings["search"] += candidate["search_time"]
            timings["forces"] += candidate["force_time"]
            attempts.append(candidate)
            if candidate["diagnosis"] is None:
                attempt = candidate
                break
            geometry_failed.add(index)
        if attempt is not None and layout is not None and layout["auto"] and "layout" in attempt:
            # n_clamps="auto" with limits: the fewest clamps whose layout trade-off reaches them
            attempt["within_limits"] = bool(attempt["layout"].meets_limits[attempt["rank"]])
            say(f"{n} clamps: the best layout within the limits: " + ("found" if attempt["within_limits"] else
                "none (sag / stress over the limits), trying more clamps"))
            if not attempt["within_limits"] and n != counts[-1]:
                continue
        if attempt is not None:
            planned = finish(attempt)
            if planned.passed:
                break
    return planned if planned is not None else finish(attempts[0])
