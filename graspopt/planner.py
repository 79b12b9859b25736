"""The fixture planner: where the clamps go, how hard they close, and what the sheet feels.

:func:`plan` runs the whole flow on a problem or a part: a constrained search (the
continuous optimizer by default), every quality measure and force closure of the result,
the minimal clamp closing forces for the problem's loads with their safety margin, and
(when scikit-fem is installed) the stress of the held sheet. A :class:`Plan` is plain data
that round-trips through JSON.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _checks
from ._checks import GraspoptError
from .closure import is_force_closure
from .constraints import ClampModel, Constraints, Feasibility, Violation
from .forces import ForceResult, clamp_forces, load_margin
from .loads import point_load, problem_loads, sphere_directions
from .units import GRAVITY
from .fem import stress as stress_analysis
from ._files import write_atomic
from .figures import clamp_scene, plot_scene
from .grasp import ContactModel, Grasp
from .part import Part
from .optimizer import METHODS, optimize
from .problems import Problem, load_problem
from .quality import evaluate, measure_names
from .search import exhaustive, sample

__all__ = ["Plan", "plan", "NoFeasibleGrasp"]

#: Weight orientations sampled for :attr:`Plan.orientation_margin`.
ORIENTATION_SAMPLES = 200


class NoFeasibleGrasp(GraspoptError):
    """The search found no grasp that satisfies the constraints."""


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if np.isfinite(value) else str(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _float(value):
    return float(value) if not isinstance(value, str) else float(value.replace("Infinity", "inf"))


@dataclass
class Plan:
    """A fixture plan: the grasp and the evidence that it holds.

    Attributes
    ----------
    name : str
        Problem or part name.
    method : str
        Search used: ``"optimize"``, ``"sample"`` or ``"exhaustive"``.
    measure : str
        Measure the search maximised.
    grasp : Grasp
        The clamps: points (n, 3), normals, faces, barycentric coordinates.
    qualities : dict
        Every measure's value for the grasp.
    force_closure : bool
    feasibility : Feasibility or None
        Constraint report (None when planned without constraints).
    forces : ForceResult or None
        Minimal closing forces for ``loads``.
    margin : float
        Safety factor of those closing forces against ``loads`` (1 at the optimum).
    orientation_margin : float
        Safety factor of those closing forces against the weight (with the process loads)
        in the worst of :data:`ORIENTATION_SAMPLES` orientations: below 1 when the part
        may slip in an orientation between the designed load cases.
    loads : (k, 6) float
        The load cases (wrenches about the centre of mass), N and N m.
    stress : dict or None
        Summary of the stress analysis: ``max_von_mises`` (k,) Pa, ``location`` (k, 3),
        ``max_displacement`` (k,) m, ``worst`` Pa, ``safety_factor``, and ``loads``, a
        description: the self-weight in six directions (times the problem's gravity factor)
        plus the problem's process loads, each acting with every weight case.
    search : dict
        Search statistics: quality, evaluated, drawn, acceptance, message.
    timings : dict
        Seconds spent in each stage.
    part_summary : dict
        Lengths, mass, thickness, faces of the part.
    constraints : Constraints or None
        The constraints planned with (not serialised; pictures pose their clamp model).
    stress_result : graspopt.fem.StressResult or None
        The stress analysis of the grasp with its fields (not serialised; the report colours
        the part with it).
    """

    name: str
    method: str
    measure: str
    grasp: Grasp
    qualities: dict
    force_closure: bool
    feasibility: Feasibility | None
    forces: ForceResult | None
    margin: float
    orientation_margin: float
    loads: np.ndarray
    stress: dict | None = None
    search: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    part_summary: dict = field(default_factory=dict)
    constraints: Constraints | None = field(default=None, repr=False)
    stress_result: object = field(default=None, repr=False, compare=False)

    @property
    def feasible(self) -> bool:
        """True when the grasp passed every constraint (or none were set)."""
        return self.feasibility is None or bool(self.feasibility.ok)

    @property
    def holds(self) -> bool:
        """True when closing forces were found that hold every load case."""
        return self.forces is not None and bool(np.all(self.forces.ok))

    @property
    def closing(self) -> np.ndarray:
        """(n,) float: closing force of every clamp, N (NaN when the loads cannot be held)."""
        return np.full(self.grasp.n_contacts, np.nan) if self.forces is None else np.asarray(self.forces.closing)

    def to_dict(self) -> dict:
        """The plan as JSON-ready data."""
        g = self.grasp
        data = {
            "name": self.name,
            "method": self.method,
            "measure": self.measure,
            "grasp": g.to_dict(),
            "qualities": self.qualities,
            "force_closure": self.force_closure,
            "feasible": self.feasible,
            "feasibility": None if self.feasibility is None else {
                "ok": self.feasibility.ok,
                "violations": [vars(v) for v in self.feasibility.violations],
                "clearances": self.feasibility.clearances,
                "clearance": self.feasibility.clearance,
            },
            "forces": None if self.forces is None else {
                "status": self.forces.status, "closing": self.forces.closing,
                "jaw_forces": self.forces.jaw_forces, "objective": self.forces.objective,
                "residual": self.forces.residual, "message": self.forces.message,
            },
            "margin": self.margin,
            "orientation_margin": self.orientation_margin,
            "loads": self.loads,
            "stress": self.stress,
            "search": self.search,
            "timings": self.timings,
            "part": self.part_summary,
        }
        return _json_ready(data)

    def to_json(self, path=None, indent=2) -> str:
        """Serialise to JSON; with ``path`` also write it (atomically).

        Returns
        -------
        text : str
        """
        text = json.dumps(self.to_dict(), indent=indent)
        if path is not None:
            write_atomic(path, text)
        return text

    @classmethod
    def from_json(cls, text_or_path) -> Plan:
        """Rebuild a plan from :meth:`to_json` output (a JSON string or a file path).

        Returns
        -------
        plan : Plan
        """
        text = str(text_or_path)
        if not text.lstrip().startswith("{"):
            text = Path(text_or_path).read_text()
        data = json.loads(text)
        try:
            g = data["grasp"]
            grasp = Grasp.from_dict({key: value for key, value in g.items() if value is not None}, "plan JSON: grasp")
            feasibility = None
            if data["feasibility"] is not None:
                f = data["feasibility"]
                feasibility = Feasibility(
                    bool(f["ok"]), tuple(Violation(**v) for v in f["violations"]),
                    np.array([_float(c) for c in f["clearances"]]), _float(f["clearance"]),
                )
            forces = None
            if data["forces"] is not None:
                f = data["forces"]
                forces = ForceResult(
                    f["status"], np.array(f["closing"], dtype=float), np.array(f["jaw_forces"], dtype=float),
                    _float(f["objective"]), _float(f["residual"]), f["message"],
                )
            return cls(
                name=data["name"], method=data["method"], measure=data["measure"], grasp=grasp,
                qualities={k: _float(v) for k, v in data["qualities"].items()},
                force_closure=bool(data["force_closure"]), feasibility=feasibility, forces=forces,
                margin=_float(data["margin"]),
                orientation_margin=_float(data.get("orientation_margin", float("nan"))),
                loads=np.array(data["loads"], dtype=float),
                stress=data["stress"], search=data["search"], timings=data["timings"],
                part_summary=data["part"],
            )
        except (KeyError, TypeError) as error:
            raise GraspoptError(f"plan JSON: missing or malformed field {error}") from None

    def figure(self, part, path=None):
        """A picture of the part with the posed clamps (matplotlib; extra ``viz``).

        Parameters
        ----------
        part : Part
            The planned part (a plan stores no mesh).
        path : str or os.PathLike, optional
            Also write it as PNG (atomically).

        Returns
        -------
        figure : matplotlib.figure.Figure
        """
        import io

        ax = plot_scene(part, self.grasp, self.constraints, closing=self.closing)
        ax.set_title(f"{self.name}: {self.grasp.n_contacts} clamps, SDQM {self.qualities.get('sdqm', float('nan')):.3f}")
        if path is not None:
            buffer = io.BytesIO()
            ax.figure.savefig(buffer, format="png", dpi=150, bbox_inches="tight")
            write_atomic(path, buffer.getvalue())
        return ax.figure

    def scene(self, part, path=None):
        """The part and the posed clamps as a :class:`trimesh.Scene`; with ``path`` also GLB.

        Returns
        -------
        scene : trimesh.Scene
        """
        scene = clamp_scene(part, self.grasp, self.constraints)
        if path is not None:
            write_atomic(path, scene.export(file_type="glb"))
        return scene

    def to_html(self, path=None, part=None, **kwargs) -> str:
        """The report a person opens: one offline HTML page with the plan in interactive 3D.

        A thin call into :mod:`graspopt.report` (extra ``report``: plotly).

        Parameters
        ----------
        path : str or os.PathLike, optional
            Also write it there (atomically).
        part : Part, optional
            The planned part; default loaded again when the plan names a bundled problem.
        **kwargs
            Passed to :func:`graspopt.report.report_data`.

        Returns
        -------
        html : str

        Examples
        --------
        >>> import graspopt as go
        >>> plan = go.plan("sheet", n_clamps=3, method="sample", m=20, stress=False)
        >>> "clamp 0" in plan.to_html()
        True
        """
        from .report import render_html, report_data  # the report layer sits above the planner

        page = render_html(report_data(self, part=part, **kwargs))
        if path is not None:
            write_atomic(path, page)
        return page

    def summary(self) -> str:
        """A human-readable report."""
        lines = [f"plan {self.name}: {self.grasp.n_contacts} clamps by {self.method} ({self.measure})"]
        lines.append("  feasible: " + ("yes" if self.feasible else "NO: " + ", ".join(
            sorted(self.feasibility.kinds))) + f"   force closure: {'yes' if self.force_closure else 'no'}")
        lines.append("  qualities: " + "  ".join(f"{k} {v:.4g}" for k, v in self.qualities.items()))
        for i, point in enumerate(self.grasp.points):
            closing = self.closing[i]
            lines.append(f"  clamp {i}: at ({', '.join(f'{x:.4f}' for x in point)}) m, closing force {closing:.4g} N")
        if self.forces is not None and not np.all(np.isfinite(self.closing)):
            lines.append(f"  forces: {self.forces.message}")
        lines.append(f"  load margin: {self.margin:.4g} on the design load cases, "
                     f"{self.orientation_margin:.4g} for the weight in its worst orientation")
        if self.stress is not None:
            worst = self.stress["worst"]
            lines.append(f"  max von Mises stress: {worst / 1e6:.4g} MPa ({self.stress.get('loads', 'load cases')})")
        return "\n".join(lines)


def _stress_summary(result, gravity, point_loads):
    return {
        "max_von_mises": result.max_von_mises,
        "location": result.location,
        "max_displacement": result.max_displacement,
        "worst": result.worst,
        "safety_factor": float(np.nanmin(result.safety_factor)),
        "factor": gravity,
        "loads": "self-weight in six directions" + (f" plus {len(point_loads)} process load(s)" if point_loads else ""),
    }


def _resolve_part(problem_or_part):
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


def plan(problem_or_part, n_clamps=None, method=None, measure=None, constraints="default", seed=None,
         m=None, loads=None, orientations="axes", max_force=None, objective="l2", stress=None,
         stress_options=None, stress_top_k=None, contact=None, mu=None, cone_edges=None) -> Plan:
    """Plan a fixture: place the clamps, prove the grasp holds, size the forces.

    Parameters
    ----------
    problem_or_part : Problem, Part or str
        A problem, a part, or a bundled problem name / TOML path.
    n_clamps : int, optional
        Default the problem's ``[search] n_clamps`` (else 4).
    method : {"optimize", "sample", "exhaustive"}, optional
        Default the problem's ``[search] method`` (else ``"optimize"``).
    measure : str, optional
        Measure to maximise; default the problem's ``[search] measure`` (else ``"sdqm"``).
    constraints : Constraints, "default" or None
        ``"default"``: the problem's clamp model (or :class:`ClampModel` defaults) with
        collision and reach checks; None plans without constraints.
    seed : int, optional
        Seed of the search; default the problem's ``[search] seed`` (else 0).
    m : int, optional
        Grasps drawn by ``"sample"`` (and starts drawn for ``"optimize"``); default the
        problem's ``search.m`` (else 300).
    loads : (k, 6) float, optional
        Load cases about the centre of mass; default :func:`problem_loads` of the problem.
    orientations : {"axes", "any"}
        Default load cases: the weight along the six axes (the paper's), or covering every
        orientation of the part (closing forces about 10 % above the worst axis case).
    max_force : float, optional
        Clamp rating, N.
    objective : {"l2", "sum", "max"}
        Closing-force objective (:func:`graspopt.clamp_forces`).
    stress : bool, optional
        Run the FEM stress analysis (default: when scikit-fem is installed).
    stress_options : dict, optional
        Keyword arguments of :func:`graspopt.stress`.
    stress_top_k : int, optional
        Stress-aware choice (the paper's future work): among the ``k`` best feasible grasps of
        the search, keep the one whose worst von Mises stress is lowest. One FEM solve per
        candidate. On 50 random parts the least stressed of the five best SDQM grasps was at
        or below the grasps of all five criteria in 86 % of the parts.
    contact, mu, cone_edges : optional
        Contact model; default the problem's.

    Returns
    -------
    plan : Plan
        ``plan.feasible`` is False (with the violations) when no feasible grasp was found.

    Raises
    ------
    NoFeasibleGrasp
        When the search found no feasible grasp (a ValueError).
    ValueError
        For bad arguments, named.
    """
    part, problem = _resolve_part(problem_or_part)
    defaults = {key: value for key, value in (problem.search if problem is not None else {}).items() if value is not None}
    method = defaults.get("method", "optimize") if method is None else method
    measure = defaults.get("measure", "sdqm") if measure is None else measure
    seed = defaults.get("seed", 0) if seed is None else seed
    if method not in METHODS:
        raise GraspoptError(f"method: expected one of {METHODS}, got {method!r}")
    if measure not in measure_names():
        raise GraspoptError(f"measure: unknown measure {measure!r}; expected one of {measure_names()}")
    n_clamps = _checks.count("n_clamps", defaults.get("n_clamps", 4) if n_clamps is None else n_clamps, 2)
    m = _checks.count("m", defaults.get("m", 300) if m is None else m, 1)
    if stress is None:
        stress = importlib.util.find_spec("skfem") is not None
    if stress_top_k is not None:
        stress_top_k = _checks.count("stress_top_k", stress_top_k, 1)
        if not stress:
            raise GraspoptError("stress_top_k: the stress-aware choice needs the stress analysis "
                             "(stress=True and scikit-fem: pip install graspopt[stress])")
    gravity = problem.loads.get("gravity", 1.0) if problem is not None else 1.0
    point_loads = tuple(problem.loads.get("point", ())) if problem is not None else ()
    stress_options = dict(stress_options or {})
    if stress_options:
        try:
            inspect.signature(stress_analysis).bind_partial(part, None, **stress_options)
        except TypeError as error:
            raise GraspoptError(f"stress_options: {error}") from None
    _, model = ContactModel.of(problem if problem is not None else part, contact, mu, cone_edges)
    grasp_kwargs = model.kwargs()
    if isinstance(constraints, str):
        if constraints != "default":
            raise GraspoptError(f"constraints: expected a Constraints, 'default' or None, got {constraints!r}")
        clamp = problem.clamp_model() if problem is not None else ClampModel()
        constraints = Constraints(clamp=clamp)
    timings = {}

    start = time.perf_counter()
    if method == "optimize":
        result = optimize(part, n_clamps, constraints=constraints, seed=seed, measure=measure, m=m, **grasp_kwargs)
    elif method == "sample":
        result = sample(part, n_clamps, m=m, measure=measure, seed=seed, constraints=constraints, **grasp_kwargs)
    else:
        result = exhaustive(part, n_clamps, measure=measure, constraints=constraints, **grasp_kwargs)
    timings["search"] = time.perf_counter() - start
    if result.grasp is None:
        raise NoFeasibleGrasp(f"no feasible grasp: {result.message or 'the search found none'}")
    grasp = result.grasp
    search_info = {"quality": result.quality, "evaluated": result.evaluated, "drawn": result.drawn,
                   "feasible": bool(result.feasible), "message": result.message}

    stress_summary = None
    if stress:
        # a process load spread over a disc is not a singularity: its neighbourhood counts
        options = {"point_loads": point_loads, "load_exclusion": 0.0, **stress_options}

        analysed_results = []

        def stress_of(candidate):
            analysed = stress_analysis(part, candidate, accelerations="gravity", factor=gravity, **options)
            analysed_results.append(analysed)
            return _stress_summary(analysed, gravity, point_loads)

        start = time.perf_counter()
        if stress_top_k is not None:
            candidates, qualities_top = result.top(stress_top_k)
            ranks = np.arange(len(qualities_top))
            if constraints is not None:  # the same exact check the searches end with
                ok = np.array([constraints.check(part, candidates[i]).ok for i in ranks], dtype=bool)
                candidates, qualities_top, ranks = candidates[ok], qualities_top[ok], ranks[ok]
            summaries = [stress_of(candidates[i]) for i in range(len(ranks))]  # one FEM each
            worst = np.array([summary["worst"] for summary in summaries], dtype=float)
            sag = np.array([np.max(summary["max_displacement"]) for summary in summaries], dtype=float)
            if np.isfinite(worst).any():
                chosen = int(np.nanargmin(worst))
                grasp, stress_summary = candidates[chosen], summaries[chosen]
                analysed_results.append(analysed_results[chosen])
                search_info["quality"] = float(qualities_top[chosen])
                search_info["stress_choice"] = {"candidates": len(summaries), "chosen_rank": int(ranks[chosen]),
                                                "ranks": ranks, "worst": worst, "quality": qualities_top,
                                                "max_deflection": sag}
            else:
                stress_summary = stress_of(grasp)
                search_info["stress_choice"] = {"candidates": len(summaries), "chosen_rank": 0, "ranks": ranks,
                                                "worst": worst, "quality": qualities_top, "max_deflection": sag,
                                                "message": "no feasible candidate with a finite "
                                                "stress: kept the search's best grasp"}
        else:
            stress_summary = stress_of(grasp)
        timings["stress"] = time.perf_counter() - start

    start = time.perf_counter()
    qualities = {name: float(evaluate(name, grasp, part.lengths)) for name in measure_names()}
    closure = bool(is_force_closure(grasp))
    feasibility = None if constraints is None else constraints.check(part, grasp)
    timings["evaluate"] = time.perf_counter() - start

    start = time.perf_counter()
    if loads is None:
        loads = problem_loads(part, gravity, point_loads=point_loads, orientations=orientations)
    loads = np.atleast_2d(np.asarray(loads, dtype=float))
    forces = clamp_forces(grasp, loads, objective=objective, max_force=max_force, center=part.center_mass)
    margin = orientation_margin = 0.0
    if forces.ok:
        margin = float(load_margin(grasp, forces.closing, loads, center=part.center_mass))
        weight = part.mass * GRAVITY * gravity * sphere_directions(ORIENTATION_SAMPLES)
        every_orientation = np.hstack([weight, np.zeros_like(weight)])
        for load in point_loads:
            every_orientation = every_orientation + point_load(load["force"], load["point"], part.center_mass)
        orientation_margin = float(load_margin(grasp, forces.closing, every_orientation, center=part.center_mass))
    timings["forces"] = time.perf_counter() - start


    return Plan(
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
        constraints=constraints,
        stress_result=analysed_results[-1] if stress else None,
    )
