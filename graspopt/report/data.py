"""The data of a plan report: everything the page shows, as plain JSON-ready data.

:func:`report_data` gathers from a :class:`graspopt.Plan` and its part the part's mesh, its
stress and sag fields per load case, the posed clamp bodies, keep-out regions and obstacles,
the plan's own verdict, the measures, the clamp table and the trade-off. It judges nothing
and loads nothing.
"""

from __future__ import annotations

import os

import numpy as np

from .._checks import GraspoptError
from .._files import json_ready
from ..constraints import ClampModel, Constraints
from ..figures import clamp_labels, clamp_scene
from ..plans import Plan, StressFields, stress_fields

__all__ = ["REPORT_FORMAT", "MAX_FACES", "NA", "report_data", "stress_fields", "case_names"]

#: Value of the ``format`` key of :func:`report_data` output.
REPORT_FORMAT = "graspopt-report/2"

#: Faces above which the part's mesh is decimated for the page.
MAX_FACES = 50_000

#: What the page shows for a value the plan does not carry.
NA = "n/a"

_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


# -- small helpers ------------------------------------------------------------------------------
def _num(value):
    """A finite float, else None (JSON null, shown as n/a)."""
    try:
        value = float(str(value).replace("Infinity", "inf")) if isinstance(value, str) else float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def _list(array, digits=None):
    array = np.asarray(array, dtype=float)
    if digits is not None:
        array = _round_significant(array, digits)
    out = array.tolist()
    if not np.all(np.isfinite(array)):
        out = _nulls(out)
    return out


def _nulls(value):
    if isinstance(value, list):
        return [_nulls(v) for v in value]
    return value if np.isfinite(value) else None


def _round_significant(array, digits):
    array = np.asarray(array, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(np.isfinite(array) & (array != 0), 10.0 ** (digits - 1 - np.floor(np.log10(np.abs(array)))), 1.0)
        return np.where(np.isfinite(array), np.round(array * scale) / scale, array)


def case_names(k, labels=None):
    """Names of k load cases: the weight along the six axes for the standard six, else numbered.

    Parameters
    ----------
    k : int
    labels : sequence of str, optional
        Names to use when given (one per case).

    Returns
    -------
    names : list of str

    Examples
    --------
    >>> from graspopt.report import case_names
    >>> case_names(6)[:2], case_names(3)
    (['weight +x', 'weight -x'], ['case 0', 'case 1', 'case 2'])
    """
    if labels is not None and len(labels) == k:
        return [str(x) for x in labels]
    return [f"weight {a}" for a in _AXES] if k == 6 else [f"case {i}" for i in range(k)]


# -- the part -----------------------------------------------------------------------------------
def _decimate(vertices, faces, max_faces):
    """Vertex clustering to about ``max_faces`` faces.

    Returns vertices, faces and, per new face, the indices of the old faces it replaces
    (``source``: (F_old,) new face index or -1 for a dropped face).
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    span = float(np.max(hi - lo)) or 1.0
    cell = span / np.sqrt(max_faces / 2.0)
    for _ in range(30):
        keys = np.floor((vertices - lo) / cell).astype(np.int64)
        _, cluster = np.unique(keys, axis=0, return_inverse=True)
        cluster = cluster.ravel()
        new_faces = cluster[faces]
        good = (new_faces[:, 0] != new_faces[:, 1]) & (new_faces[:, 1] != new_faces[:, 2]) & (new_faces[:, 0] != new_faces[:, 2])
        unique, inverse = np.unique(np.sort(new_faces[good], axis=1), axis=0, return_inverse=True)
        if len(unique) <= max_faces:
            break
        cell *= 1.25
    counts = np.bincount(cluster)
    new_vertices = np.zeros((len(counts), 3))
    np.add.at(new_vertices, cluster, vertices)
    new_vertices /= counts[:, None]
    # keep the first orientation of each merged face
    first = np.full(len(unique), -1)
    order = np.flatnonzero(good)
    first[inverse.ravel()[::-1]] = order[::-1]
    source = np.full(len(faces), -1)
    source[good] = inverse.ravel()
    return new_vertices, new_faces[first], source, cluster


def _mesh_data(part, max_faces):
    vertices = np.asarray(part.mesh.vertices, dtype=float)
    faces = np.asarray(part.mesh.faces, dtype=np.int64)
    data = {"vertices": _list(vertices, 7), "faces": faces.tolist(), "decimated_from": None}
    mapping = None
    if len(faces) > max_faces:
        vertices2, faces2, source, cluster = _decimate(vertices, faces, max_faces)
        data = {"vertices": _list(vertices2, 7), "faces": faces2.tolist(), "decimated_from": int(len(faces))}
        mapping = (source, cluster, len(faces2), len(vertices2))
    return data, mapping


def _map_face_field(values, mapping, reduce="max"):
    if mapping is None or values is None:
        return values
    source, _, n_new, _ = mapping
    values = np.asarray(values, dtype=float)
    out = np.full(n_new, np.nan)
    keep = source >= 0
    np.fmax.at(out, source[keep], values[keep])
    return out


def _map_vertex_field(values, mapping):
    if mapping is None or values is None:
        return values
    _, cluster, _, n_new = mapping
    out = np.full(n_new, np.nan)
    np.fmax.at(out, cluster, np.asarray(values, dtype=float))
    return out


# -- the data of the page ------------------------------------------------------------------------
def _as_plan(plan):
    """A Plan from a Plan, its :meth:`~graspopt.Plan.to_dict` data, or a plan JSON text or path."""
    if isinstance(plan, Plan):
        return plan
    if isinstance(plan, dict):
        return Plan.from_dict(plan)
    if isinstance(plan, (str, os.PathLike)):
        return Plan.from_json(plan)
    raise GraspoptError(f"plan: expected a graspopt.Plan, a plan dict or a plan JSON path, got {type(plan).__name__}")


def _criterion_data(criterion):
    return {"name": criterion.name, "value": _num(criterion.value), "limit": _num(criterion.limit),
            "passed": bool(criterion.passed), "quantity": criterion.quantity, "text": criterion.text(),
            "message": criterion.message}


def _verdict(plan):
    """The plan's own :class:`~graspopt.plans.Verdict`, as data: nothing is judged again here."""
    verdict = plan.verdict
    case = verdict.governing_case
    stress = plan.stress
    diagnosis = verdict.diagnosis
    return {
        "status": verdict.status,
        "line": verdict.line(),
        "criteria": [_criterion_data(c) for c in verdict.criteria],
        "reasons": list(verdict.reasons),
        "margin": _num(verdict.margin),
        "orientation_margin": _num(verdict.orientation_margin),
        "required_safety_factor": _num(verdict.required_safety_factor),
        "stress_safety_factor": None if stress is None else _num(stress.safety_factor),
        "stress_allowable": _num(verdict.stress_allowable),
        "deflection_limit": _num(verdict.deflection_limit),
        "governing_case": None if case is None else f"{case} ({verdict.governing_case_name})",
        "governing_clamp": None if verdict.governing_clamp is None else str(verdict.governing_clamp),
        "governing_stress_case": verdict.governing_stress_case,
        "diagnosis": None if diagnosis is None else diagnosis.message,
        "tried": list(verdict.tried),
        "feasible": bool(plan.feasible),
        "holds": bool(plan.holds),
        "force_closure": bool(plan.force_closure),
        "max_von_mises": None if stress is None else _num(stress.worst),
        "max_sag": None if stress is None else _num(stress.max_sag),
    }


def _scene_geometry(part, grasp, constraints):
    """Posed clamps, obstacles and keep-out regions from :func:`graspopt.figures.clamp_scene`."""

    scene = clamp_scene(part, grasp, constraints)

    def mesh(name):
        m = scene.geometry[name]
        return {"vertices": _list(m.vertices, 7), "faces": np.asarray(m.faces).tolist(),
                "rgba": list(m.metadata["rgba"])}

    clamps = [mesh(f"clamp_{i}") for i in range(grasp.n_contacts)]
    obstacles = [mesh(n) for n in sorted(scene.geometry) if n.startswith("obstacle_")]
    keep_out = [mesh(n) for n in sorted(scene.geometry) if n.startswith("keep_out_")]
    return clamps, obstacles, keep_out


def report_data(plan, part=None, constraints=None, fields=None, max_faces=MAX_FACES) -> dict:
    """Everything the report page shows, as JSON-ready data.

    The verdict is the plan's own (:class:`graspopt.plans.Verdict`): the page renders it and
    never judges again. Nothing is loaded here: without ``part`` the page shows the verdict,
    the measures and the clamps (as points) and says why the 3D part is missing.

    Parameters
    ----------
    plan : Plan, dict or str
        A plan, its :meth:`~graspopt.Plan.to_dict` data, or a plan JSON path or text.
    part : Part, optional
        The planned part, for the 3D view (:func:`graspopt.problems.load_source` loads it
        again from ``plan.part_summary.source``).
    constraints : Constraints, optional
        Clamp model, obstacles, keep-out regions; default the plan's (its clamp model).
    fields : StressFields or dict, optional
        Stress and sag per face / vertex of the part; default the plan's
        (``plan.stress.fields``).
    max_faces : int
        Decimate larger meshes to about this many faces.

    Returns
    -------
    data : dict
        ``format``, ``title``, ``header`` (the method truly used), ``verdict`` (status, line,
        criteria, reasons, margins, governing case and clamp, the stress case the page opens
        on, diagnosis, what was tried), ``qualities``, ``part`` (summary and ``mesh`` or None),
        ``cases`` (one per stress load case: name, maxima, and ``von_mises`` per face / ``sag``
        per vertex or None), ``clamps`` (one per clamp: ``label``, ``position``, ``approach``,
        ``closing_force``, ``margin``, ``clearance``, ``violations``, ``body``), ``violations``,
        ``obstacles``, ``keep_out``, ``tradeoff`` (or None), ``notes``.

    Examples
    --------
    >>> import graspopt as go
    >>> from graspopt.report import report_data
    >>> plan = go.plan("sheet", n_clamps=3, method="sample", m=20, stress=False)
    >>> data = report_data(plan)
    >>> [c["label"] for c in data["clamps"]], data["verdict"]["status"] == plan.verdict.status
    (['clamp 0', 'clamp 1', 'clamp 2'], True)
    """
    plan = _as_plan(plan)
    notes = []
    if part is not None and len(part.mesh.faces) != plan.part_summary.faces:
        notes.append(f"3D part not shown: the part given has {len(part.mesh.faces)} faces, the planned part had "
                     f"{plan.part_summary.faces}")
        part = None
    elif part is None:
        notes.append("3D part not shown: no part given (pass part=, or --part)")
    if constraints is None:
        constraints = plan.posed_constraints()
    if constraints is None and part is not None:
        constraints = Constraints(clamp=ClampModel())
        notes.append("clamp bodies drawn with the default clamp model (the plan holds none)")

    stress = plan.stress
    if fields is None and stress is not None:
        fields = stress.fields
    if isinstance(fields, StressFields):
        fields = {"cases": list(fields.cases), "von_mises": fields.von_mises, "sag": fields.sag}
    k = 0 if stress is None else len(stress.max_von_mises)
    if fields is not None and fields.get("von_mises") is not None:
        k = max(k, len(fields["von_mises"]))
    names = case_names(k, (fields or {}).get("cases") or (None if stress is None else list(stress.cases)))

    mesh, mapping = (None, None)
    if part is not None:
        mesh, mapping = _mesh_data(part, max_faces)
        if mesh["decimated_from"]:
            notes.append(f"part mesh decimated from {mesh['decimated_from']} to {len(mesh['faces'])} faces for the page")
    if fields is not None and part is not None:
        vm, sg = fields.get("von_mises"), fields.get("sag")
        if vm is not None and np.shape(vm)[-1] != len(part.mesh.faces) or sg is not None and np.shape(sg)[-1] != len(part.mesh.vertices):
            notes.append("stress field not shown: it does not match the part's mesh")
            fields = None
    elif fields is not None:
        fields = None
    if fields is None and k:
        notes.append("stress field per face n/a (maxima only): the plan holds no field")

    def at(array, i):
        return None if array is None else np.asarray(array, dtype=float)[i]

    cases = []
    for i in range(k):
        von_mises = _map_face_field(at((fields or {}).get("von_mises"), i), mapping)
        sag = _map_vertex_field(at((fields or {}).get("sag"), i), mapping)
        cases.append({
            "index": i,
            "name": names[i],
            "max_von_mises": None if stress is None or i >= len(stress.max_von_mises) else _num(stress.max_von_mises[i]),
            "max_sag": None if stress is None or i >= len(stress.max_deflection) else _num(stress.max_deflection[i]),
            "location": None if stress is None or i >= len(stress.location) else _list(stress.location[i]),
            "von_mises": None if von_mises is None else _list(von_mises, 4),
            "sag": None if sag is None else _list(sag, 4),
        })

    grasp = plan.grasp
    closing = plan.closing
    clearances = (np.full(grasp.n_contacts, np.nan) if plan.feasibility is None
                  else np.asarray(plan.feasibility.clearances, dtype=float))
    violations_by_clamp: dict[int, list[str]] = {}
    for v in (plan.feasibility.violations if plan.feasibility is not None else ()):
        violations_by_clamp.setdefault(int(v.clamp), []).append(v.kind)
    bodies, obstacles, keep_out = [None] * grasp.n_contacts, [], []
    if part is not None:
        bodies, obstacles, keep_out = _scene_geometry(part, grasp, constraints)
    short = clamp_labels(closing)
    clamps = []
    for i in range(grasp.n_contacts):
        placed = plan.clamps[i] if i < len(plan.clamps) else None
        clamps.append({
            "index": i,
            "label": f"clamp {i}",
            "short_label": short[i],
            "position": _list(grasp.points[i]),
            "normal": _list(grasp.normals[i]),
            "approach": None if placed is None else _list(placed.approach, 6),
            "edge_distance": None if placed is None else _num(placed.edge_distance),
            "face": None if grasp.faces is None else int(np.asarray(grasp.faces)[i]),
            "closing_force": _num(closing[i]),
            "clearance": _num(clearances[i]),
            "margin": None if placed is None else _num(placed.margin),
            "violations": violations_by_clamp.get(i, []),
            "body": bodies[i],
        })
    violations = [
        {"clamp": int(v.clamp), "kind": v.kind, "clearance": _num(v.clearance),
         "other": None if v.other is None else int(v.other), "position": _list(grasp.points[int(v.clamp)])}
        for v in (plan.feasibility.violations if plan.feasibility is not None else ())
    ]
    keep_out_faces: dict | None = None
    if constraints is not None and part is not None and len(constraints.keep_out_faces):
        faces = np.asarray(constraints.keep_out_faces)
        faces = faces[faces < len(part.mesh.faces)]
        # lifted off both skins' mid-surface a little, so that it is not hidden in the part's own faces
        lift = max(0.6 * float(part.thickness), 2e-3 * float(np.max(part.mesh.extents)))
        vertices = part.mesh.vertices + lift * part.mesh.vertex_normals
        keep_out_faces = {"vertices": _list(vertices, 7), "faces": part.mesh.faces[faces].tolist()}

    summary = plan.part_summary
    return json_ready({
        "format": REPORT_FORMAT,
        "title": f"graspopt plan: {plan.name}",
        "header": f"{grasp.n_contacts} clamps by {plan.search.describe()}",
        "name": plan.name,
        "method": plan.method,
        "measure": plan.measure,
        "contact": {"model": grasp.contact, "mu": _num(grasp.mu), "cone_edges": int(grasp.cone_edges)},
        "verdict": _verdict(plan),
        "qualities": {name: _num(value) for name, value in plan.qualities.items()},
        "part": {"summary": {"name": summary.name, "faces": summary.faces, "lengths": summary.lengths,
                             "thickness": summary.thickness, "mass": summary.mass, "material": summary.material},
                 "mesh": mesh, "clamp_model": None if constraints is None else constraints.clamp.name},
        "cases": cases,
        "stress_loads": None if stress is None else stress.loads,
        "clamps": clamps,
        "violations": violations,
        "obstacles": obstacles,
        "keep_out": keep_out,
        "keep_out_faces": keep_out_faces,
        "tradeoff": _tradeoff(plan),
        "search": {"method": plan.search.method, "measure": plan.search.measure, "objective": plan.search.objective,
                   "quality": plan.search.quality, "evaluated": plan.search.evaluated, "drawn": plan.search.drawn,
                   "feasible": plan.search.feasible, "message": plan.search.message, "rank": plan.search.rank},
        "notes": notes,
    }, non_finite="null")


def _tradeoff(plan):
    """The SDQM-vs-sag points the page draws: the layout front, or the stress-aware choice's candidates."""
    if plan.tradeoff:
        points = [{"sdqm": _num(t.sdqm), "max_deflection": _num(t.max_deflection), "chosen": bool(t.chosen)}
                  for t in plan.tradeoff]
    elif plan.search.stress_choice is not None:
        choice = plan.search.stress_choice
        points = [{"sdqm": _num(q), "max_deflection": _num(d), "chosen": rank == choice.chosen_rank}
                  for q, d, rank in zip(choice.quality, choice.max_deflection, choice.ranks)]
    else:
        return None
    return [t for t in points if t["sdqm"] is not None and t["max_deflection"] is not None] or None
