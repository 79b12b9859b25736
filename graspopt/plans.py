"""Plans as data: the :class:`Plan` record, its verdict line, JSON and pictures.

A :class:`Plan` is what :func:`graspopt.plan` returns: the grasp, the evidence that it holds
(feasibility, closing forces, margins, stress and sag), the verdict against the required
safety factor, and each clamp's pose. It round-trips through JSON (:meth:`Plan.to_json`,
:meth:`Plan.from_json`); a plan written by an older graspopt loads with the fields it has.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import _files
from ._files import read_json, reading, write_atomic
from .constraints import ClampModel, Constraints, Feasibility, Violation
from .figures import clamp_scene, plot_views
from .forces import ForceResult
from .grasp import Grasp
from .units import unit_scale

__all__ = ["Plan", "verdict_line", "ORIENTATION_SAMPLES"]


#: Weight orientations sampled for :attr:`Plan.orientation_margin`.
ORIENTATION_SAMPLES = 200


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
        ``max_deflection`` (k,) m (the sag; ``max_von_mises_sheet`` over the whole sheet), ``worst`` Pa, ``safety_factor``, and ``loads``, a
        description: the self-weight in six directions (times the problem's gravity factor)
        plus the problem's process loads, each acting with every weight case.
    search : dict
        Search statistics: quality, evaluated, drawn, acceptance, message.
    timings : dict
        Seconds spent in each stage.
    part_summary : dict
        Lengths, mass, thickness, faces of the part.
    verdict : dict
        ``status`` ("PASS" or "FAIL"), ``margin`` (the load margin reached), 
        ``required_safety_factor``, ``governing_case`` and ``governing_case_name`` (the load
        case that needs the governing clamp's full closing force), ``governing_clamp`` (the
        clamp closing hardest, the first to reach a rating), ``reasons`` (why a FAIL),
        ``stress_allowable`` (yield / safety factor, Pa) and ``deflection_limit`` (m).
    clamps : list of dict
        Each clamp's pose: ``point`` (m), ``point_in_units``, ``approach`` (the direction it
        slides in along), ``jaw_axis`` (the direction the jaws close along), ``rotation``
        (3x3, columns approach, side, jaw axis) and ``transform`` (4x4), ``closing_force``
        (N) and ``edge_distance`` (m).
    clamp_model : dict or None
        The clamp used (its :class:`ClampModel` fields), None without constraints.
    load_cases : list of str
        A name for every row of ``loads``.
    units : str
        The unit of the input part file: coordinates in the summary are printed in it.
    tradeoff : list of dict or None
        For a sag- or stress-aware plan (``objective=``): the Pareto front of SDQM against the
        largest sag, ``{"sdqm", "max_deflection", "max_von_mises", "chosen", ...}`` per layout.
    diagnosis : dict or None
        For a plan with no feasible grasp: how many grasps each constraint rejected, the
        binding one, and what to change.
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
    verdict: dict = field(default_factory=dict)
    clamps: list = field(default_factory=list)
    clamp_model: dict | None = None
    load_cases: list = field(default_factory=list)
    units: str = "m"
    diagnosis: dict | None = None
    tradeoff: list | None = None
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
    def passed(self) -> bool | None:
        """True for a PASS verdict: feasible, held with the required safety factor, within the
        allowable stress and sag; None for a plan without a verdict (an older plan JSON)."""
        if not self.verdict:
            return None
        return self.verdict.get("status") == "PASS"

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
            "verdict": self.verdict,
            "clamps": self.clamps,
            "clamp_model": self.clamp_model,
            "load_cases": self.load_cases,
            "units": self.units,
            "diagnosis": self.diagnosis,
            "tradeoff": self.tradeoff,
        }
        return _files.json_ready(data)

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
        source = "plan JSON" if text.lstrip().startswith("{") else str(text_or_path)
        data = read_json(text_or_path, source=source, text=text.lstrip().startswith("{"), expect=dict)
        with reading(source):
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
                qualities={k: _float(v) for k, v in _files.field(data, "qualities", dict, source).items()},
                force_closure=bool(data["force_closure"]), feasibility=feasibility, forces=forces,
                margin=_float(data["margin"]),
                orientation_margin=_float(data.get("orientation_margin", float("nan"))),
                loads=np.array(data["loads"], dtype=float),
                stress=_files.field(data, "stress", dict, source, required=False), search=_files.field(data, "search", dict, source),
                timings=_files.field(data, "timings", dict, source), part_summary=_files.field(data, "part", dict, source), verdict=data.get("verdict") or {}, clamps=data.get("clamps") or [],
                clamp_model=data.get("clamp_model"), load_cases=data.get("load_cases") or [],
                units=data.get("units", "m"), diagnosis=data.get("diagnosis"), tradeoff=data.get("tradeoff"),
            )

    def figure(self, part, path=None, field=None, units="m"):
        """A picture of the part with the posed clamps, numbered and labelled with their forces (matplotlib).

        Parameters
        ----------
        part : Part
            The planned part (a plan stores no mesh).
        path : str or os.PathLike, optional
            Also write it as PNG (atomically).
        field : {"stress", "sag"}, optional
            Colour the part by the plan's von Mises stress or sag (:func:`graspopt.figures.plot_views`).
        units : str
            Length unit of the axes and the scale bar.

        Returns
        -------
        figure : matplotlib.figure.Figure
            Three views (:data:`graspopt.figures.VIEWS`) with a legend.
        """
        import io

        constraints = self.constraints
        if constraints is None and self.clamp_model:
            clamp = dict(self.clamp_model, body_size=tuple(self.clamp_model["body_size"]))
            constraints = Constraints(clamp=ClampModel(**clamp))  # the clamp the plan was made with
        figure = plot_views(part, self.grasp, constraints, closing=self.closing, field=field,
                            stress_result=self.stress_result, units=units,
                            title=f"{self.name}: {self.grasp.n_contacts} clamps, SDQM "
                                  f"{self.qualities.get('sdqm', float('nan')):.3f}, {self.verdict.get('status', '')}")
        if path is not None:
            buffer = io.BytesIO()
            figure.savefig(buffer, format="png", dpi=150, bbox_inches="tight")
            write_atomic(path, buffer.getvalue())
        return figure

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
        """A human-readable report ending with the PASS/FAIL verdict line."""
        scale = unit_scale(self.units)
        unit = self.units
        lines = [f"plan {self.name}: {self.grasp.n_contacts} clamps by {self.method} ({self.measure})"]
        if self.clamp_model is not None:
            lines.append(f"  clamp: {self.clamp_model.get('name', 'clamp')} (throat {self.clamp_model['throat_depth'] * 1e3:.4g} mm, "
                         f"jaws {self.clamp_model['jaw_width'] * 1e3:.4g} mm)")
        lines.append("  feasible: " + ("yes" if self.feasible else "NO: " + ", ".join(
            sorted(self.feasibility.kinds))) + f"   force closure: {'yes' if self.force_closure else 'no'}")
        lines.append("  qualities: " + "  ".join(f"{k} {v:.4g}" for k, v in self.qualities.items()))
        for i, point in enumerate(self.grasp.points):
            where = ", ".join(f"{x / scale:.4g}" for x in point)
            line = f"  clamp {i}: at ({where}) {unit}, closing force {self.closing[i]:.4g} N"
            if i < len(self.clamps):
                approach = ", ".join(f"{x:.3f}" for x in self.clamps[i]["approach"])
                jaw = ", ".join(f"{x:.3f}" for x in self.clamps[i]["jaw_axis"])
                line += f", approach ({approach}), jaw axis ({jaw})"
            lines.append(line)
        if self.forces is not None and not np.all(np.isfinite(self.closing)):
            lines.append(f"  forces: {self.forces.message}")
        lines.append(f"  load margin: {self.margin:.4g} on the {len(self.loads)} design load cases, "
                     f"{self.orientation_margin:.4g} for the weight in its worst of {ORIENTATION_SAMPLES} orientations")
        verdict = self.verdict
        if self.stress is not None:
            worst = self.stress["worst"]
            allowable = verdict.get("stress_allowable", float("nan"))
            sag = float(np.nanmax(self.stress.get("max_deflection", self.stress.get("max_displacement", [np.nan]))))
            line = f"  max von Mises stress: {worst / 1e6:.4g} MPa (allowable {allowable / 1e6:.4g} MPa = yield / {verdict.get('required_safety_factor', float('nan')):g})"
            lines.append(line)
            limit = verdict.get("deflection_limit")
            lines.append(f"  max sag: {sag * 1e3:.4g} mm" + ("" if limit is None else f" (limit {limit * 1e3:.4g} mm)")
                         + f"   ({self.stress.get('loads', 'load cases')})")
        layout = self.search.get("layout") if isinstance(self.search, dict) else None
        if layout and self.tradeoff:
            best = max(self.tradeoff, key=lambda point: point["sdqm"])
            lines.append(f"  layout by {layout['objective']}: sag {layout['max_deflection'] * 1e3:.4g} mm, SDQM "
                         f"{self.qualities.get('sdqm', float('nan')):.4g}; the best-SDQM layout of the front: sag "
                         f"{best['max_deflection'] * 1e3:.4g} mm, SDQM {best['sdqm']:.4g} "
                         f"({layout['evaluated']} layouts evaluated)")
        if self.diagnosis is not None:
            lines.append(f"  why: {self.diagnosis['message']}")
        if verdict:
            lines.append(verdict_line(verdict))
        return "\n".join(lines)


def verdict_line(verdict) -> str:
    """The one-line PASS/FAIL verdict of a plan (the summary's last line).

    Examples
    --------
    >>> verdict_line({"status": "PASS", "margin": 2.0, "required_safety_factor": 2.0,
    ...               "governing_case_name": "weight -z", "governing_clamp": 1, "reasons": []})
    'PASS: load margin 2 >= safety factor 2; worst load case weight -z; governing clamp 1'
    """
    margin, required = verdict.get("margin", float("nan")), verdict.get("required_safety_factor", float("nan"))
    tail = []
    if verdict.get("governing_case_name") is not None:
        tail.append(f"worst load case {verdict['governing_case_name']}")
    if verdict.get("governing_clamp") is not None:
        tail.append(f"governing clamp {verdict['governing_clamp']}")
    sign = ">=" if margin >= required * (1 - 1e-6) else "<"
    text = f"{verdict.get('status', 'FAIL')}: load margin {margin:.4g} {sign} safety factor {required:g}"
    if tail:
        text += "; " + "; ".join(tail)
    if verdict.get("reasons"):
        text += " -- " + "; ".join(verdict["reasons"])
    return text
