"""The plan report a person opens: one self-contained, offline HTML page with interactive 3D.

A report is built in two steps, so that the page can also be made from a plan JSON file:

1. :func:`report_data` gathers everything the page shows into plain JSON-ready data (lists,
   numbers, strings): the part's mesh, its stress and sag fields per load case, the posed clamp
   bodies (from :func:`graspopt.figures.clamp_scene`, the same geometry as the PNG figures),
   keep-out regions and obstacles, the verdict, the quality measures, the clamp table, the
   violations and, when the plan holds it, the SDQM-vs-sag trade-off.
2. :func:`render_html` turns that data into one HTML file with plotly's offline bundle inlined:
   it fetches nothing from the network.

*Where the data comes from.* A :class:`graspopt.Plan` stores no mesh, so the report needs
the part: pass it, or let the report load it again from ``source`` (a problem name, a problem
TOML or a mesh file with its options; ``graspopt plan --out`` records it in the plan JSON), or
from the plan's name when that is a bundled problem. Without a part the page still shows the verdict, the measures and
the clamps (as points), and says why the 3D part is missing.

The stress and sag *fields* come, in this order, from ``fields=`` (the output of
:func:`stress_fields`), from a ``fields`` entry of the plan (attribute or JSON key: the data
hook, ``{"cases": [names], "von_mises": (k, faces) Pa, "sag": (k, vertices) m}`` on the part's
own mesh), or from the plan's ``stress_result`` (the :class:`graspopt.fem.StressResult` of the
planned grasp, kept in memory by :func:`graspopt.plan`). ``graspopt plan --out`` writes the
fields into the JSON, so ``graspopt report plan.json`` colours the part without a new FEM solve.

Verdict fields that a plan may or may not carry (``verdict``, ``safety_factor``, ``passed``,
``governing_case``, ``governing_clamp``; as attributes or JSON keys) are read when present and
shown as ``n/a`` otherwise. A plan that is infeasible or cannot hold its loads is a FAIL
whatever else it says; that verdict is marked "derived".

Meshes with more than ``max_faces`` faces are decimated (vertex clustering, each merged face
keeps the largest stress of the faces it replaces), so that the page stays small.

plotly is imported only inside :func:`render_html` (``pip install graspopt[report]``).
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path

import numpy as np

from ._checks import GraspoptError
from ._files import write_atomic
from .constraints import ClampModel, Constraints, approach_directions
from .figures import clamp_labels, clamp_scene
from .part import Part
from .problems import list_problems, load_problem
from .plans import Plan

__all__ = ["REPORT_FORMAT", "MAX_FACES", "report_data", "render_html", "write_report", "stress_fields",
           "case_names", "resolve_part"]

#: Value of the ``format`` key of :func:`report_data` output.
REPORT_FORMAT = "graspopt-report/1"

#: Faces above which the part's mesh is decimated for the page.
MAX_FACES = 50_000

_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")
_NA = "n/a"


def _plotly():
    try:
        import plotly
        import plotly.graph_objects  # noqa: F401
        import plotly.offline  # noqa: F401
    except ImportError as error:
        raise ImportError("the HTML report needs plotly: pip install graspopt[report]") from error
    return plotly


# -- small helpers ------------------------------------------------------------------------------
def _get(obj, key, default=None):
    """``obj.key`` or ``obj[key]``, else ``default``."""
    if obj is None:
        return default
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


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


def _clean(value):
    """JSON-ready: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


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
def resolve_part(source=None, name=None):
    """The part (and the problem, if any) a plan was made on, loaded again.

    Parameters
    ----------
    source : str or dict, optional
        A bundled problem name, a problem TOML or a mesh file; as a dict ``{"target": ...,
        "units", "thickness", "body", "material"}`` (what ``graspopt plan --out`` records).
    name : str, optional
        The plan's name, tried as a bundled problem when ``source`` is None.

    Returns
    -------
    part : Part or None
    problem : Problem or None
    note : str
        Empty when found, else why not.

    Examples
    --------
    >>> from graspopt.report import resolve_part
    >>> part, problem, note = resolve_part(name="sheet")
    >>> problem.name, note
    ('sheet', '')
    """

    if source is None:
        if name is not None and name in list_problems():
            source = name
        else:
            return None, None, "the plan names no part to load (pass part=, or --part)"
    options = dict(source) if isinstance(source, dict) else {"target": str(source)}
    target = str(options.pop("target", ""))
    path = Path(target)
    try:
        if path.suffix.lower() == ".toml" or (not path.exists() and target in list_problems()):
            problem = load_problem(target)
            return problem.part, problem, ""
        if not path.exists():
            return None, None, f"part {target!r} not found"
        kwargs = {k: options[k] for k in ("units", "thickness", "material", "body") if options.get(k) is not None}
        return Part.from_file(path, **kwargs), None, ""
    except (ValueError, OSError) as error:
        return None, None, f"part {target!r} could not be loaded: {error}"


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


def stress_fields(part, result, digits=4):
    """The stress and sag of a :class:`graspopt.fem.StressResult` on the part's own mesh.

    The FEM solves on a refined copy of the mid-surface; each face of the part gets the
    largest von Mises stress of the FEM triangles lying on it, each vertex the displacement
    magnitude of the nearest FEM vertex.

    Parameters
    ----------
    part : Part
    result : graspopt.fem.StressResult
    digits : int
        Significant digits kept (the fields are for the eye).

    Returns
    -------
    fields : dict
        ``cases`` (k names), ``von_mises`` (k, faces) Pa, ``sag`` (k, vertices) m, as lists.
    """
    from scipy.spatial import cKDTree

    fem = result.mesh
    _, _, triangle = part.mesh.nearest.on_surface(fem.triangles_center)
    field = np.asarray(result.field, dtype=float)
    von_mises = np.full((field.shape[0], len(part.mesh.faces)), np.nan)
    for k in range(field.shape[0]):
        np.fmax.at(von_mises[k], triangle, field[k])
    _, nearest = cKDTree(fem.vertices).query(part.mesh.vertices)
    sag = np.linalg.norm(np.asarray(result.displacement, dtype=float), axis=-1)[:, nearest]
    names = []
    for acceleration in np.asarray(result.loads, dtype=float):
        axis = int(np.argmax(np.abs(acceleration)))
        unit = acceleration / (np.linalg.norm(acceleration) or 1.0)
        names.append(f"weight {'+-'[int(unit[axis] < 0)]}{'xyz'[axis]}" if abs(unit[axis]) > 1 - 1e-9 else
                     "weight (" + ", ".join(f"{u:.2f}" for u in unit) + ")")
    return {"cases": names, "von_mises": _list(von_mises, digits), "sag": _list(sag, digits)}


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
def _numpy_default(value):
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _as_plan(plan):
    """A Plan and the raw dict it came from (JSON text, path or dict), or the Plan itself."""
    if isinstance(plan, Plan):
        return plan, {}
    if isinstance(plan, dict):
        return Plan.from_json(json.dumps(plan, default=_numpy_default)), plan
    if isinstance(plan, (str, os.PathLike)):
        text = str(plan)
        if not text.lstrip().startswith("{"):
            text = Path(plan).read_text()
        raw = json.loads(text)
        if not isinstance(raw, dict):
            raise GraspoptError("plan JSON: expected an object")
        return Plan.from_json(text), raw
    raise GraspoptError(f"plan: expected a graspopt.Plan, a plan dict or a plan JSON path, got {type(plan).__name__}")


def _extra(plan, raw, key, default=None):
    value = getattr(plan, key, None)
    if value is None:
        value = raw.get(key)
    return default if value is None else value


def _verdict(plan, raw, load_cases):
    verdict = _extra(plan, raw, "verdict", {}) or {}
    if isinstance(verdict, str):
        verdict = {"status": verdict}

    def pick(*keys):
        for key in keys:
            for holder in (verdict, plan, raw):
                value = _get(holder, key)
                if value is not None and not callable(value):
                    return value
        return None

    status = pick("status", "result")
    passed = pick("passed", "ok", "pass_")
    if status is None and isinstance(passed, bool):
        status = "PASS" if passed else "FAIL"
    source = "plan" if status is not None else None
    reasons = []
    if not plan.feasible:
        reasons.append("violates " + ", ".join(sorted(plan.feasibility.kinds)))
    if not plan.holds:
        reasons.append("the clamps cannot hold the loads" + (f" ({plan.forces.message})" if plan.forces is not None and plan.forces.message else ""))
    status = None if status is None else str(status).upper()
    if status in ("TRUE", "FALSE"):
        status = "PASS" if status == "TRUE" else "FAIL"
    if reasons and status != "FAIL":  # infeasible or not held: a FAIL whatever the plan says
        status, source = "FAIL", "derived"
    status = _NA if status is None else status
    governing_case = pick("governing_case", "governing_load_case")
    if isinstance(governing_case, (int, np.integer)) and 0 <= governing_case < len(load_cases):
        governing_case = f"{int(governing_case)} ({load_cases[int(governing_case)]})"
    return {
        "status": status,
        "source": source,
        "reasons": reasons,
        "margin": _num(pick("margin")),
        "orientation_margin": _num(plan.orientation_margin),
        "safety_factor": _num(pick("safety_factor")),
        "required_safety_factor": _num(pick("required_safety_factor", "required")),
        "stress_safety_factor": _num(_get(plan.stress, "safety_factor")),
        "governing_case": None if governing_case is None else str(governing_case),
        "governing_clamp": None if pick("governing_clamp") is None else str(pick("governing_clamp")),
        "feasible": bool(plan.feasible),
        "holds": bool(plan.holds),
        "force_closure": bool(plan.force_closure),
        "max_von_mises": _num(_get(plan.stress, "worst")),
    }


def _scene_geometry(part, grasp, constraints):
    """Posed clamps, obstacles and keep-out regions from :func:`graspopt.figures.clamp_scene`."""

    scene = clamp_scene(part, grasp, constraints)
    approach, edge = approach_directions(part, grasp.points, grasp.normals, grasp.faces)

    def mesh(name):
        m = scene.geometry[name]
        return {"vertices": _list(m.vertices, 7), "faces": np.asarray(m.faces).tolist(),
                "rgba": list(m.metadata["rgba"])}

    clamps = [mesh(f"clamp_{i}") for i in range(grasp.n_contacts)]
    obstacles = [mesh(n) for n in sorted(scene.geometry) if n.startswith("obstacle_")]
    keep_out = [mesh(n) for n in sorted(scene.geometry) if n.startswith("keep_out_")]
    return clamps, approach, edge, obstacles, keep_out


def report_data(plan, part=None, constraints=None, fields=None, source=None, max_faces=MAX_FACES) -> dict:
    """Everything the report page shows, as JSON-ready data.

    Parameters
    ----------
    plan : Plan, dict or str
        A plan, its :meth:`~graspopt.Plan.to_dict` data (or a plan JSON dict with the extra
        ``source``/``fields``/``tradeoff`` keys), or a plan JSON path or text.
    part : Part, optional
        The planned part; default loaded again from ``source`` (else the plan's name).
    constraints : Constraints, optional
        Clamp model, obstacles, keep-out regions; default the plan's, else the problem's clamp.
    fields : dict, optional
        Stress and sag per face / vertex of the part (:func:`stress_fields`); default the
        plan's (module docstring).
    source : str or dict, optional
        Where to load the part from (:func:`resolve_part`); default the plan's ``source``.
    max_faces : int
        Decimate larger meshes to about this many faces.

    Returns
    -------
    data : dict
        ``format``, ``title``, ``verdict``, ``qualities``, ``part`` (summary and ``mesh`` or
        None), ``cases`` (one per stress load case: name, maxima, and ``von_mises`` per face /
        ``sag`` per vertex or None), ``clamps`` (one per clamp: ``label``, ``position``,
        ``approach``, ``closing_force``, ``clearance``, ``violations``, ``body``), ``violations``,
        ``obstacles``, ``keep_out``, ``tradeoff`` (or None), ``notes``.

    Examples
    --------
    >>> import graspopt as go
    >>> from graspopt.report import report_data
    >>> plan = go.plan("sheet", n_clamps=3, method="sample", m=20, stress=False)
    >>> data = report_data(plan)
    >>> [c["label"] for c in data["clamps"]], data["verdict"]["status"] in ("PASS", "FAIL", "n/a")
    (['clamp 0', 'clamp 1', 'clamp 2'], True)
    """
    plan, raw = _as_plan(plan)
    notes = []
    problem = None
    if part is None:
        part, problem, note = resolve_part(source if source is not None else _extra(plan, raw, "source"), plan.name)
        planned_faces = (plan.part_summary or {}).get("faces")
        if part is not None and planned_faces is not None and len(part.mesh.faces) != int(planned_faces):
            note = (f"the part loaded again has {len(part.mesh.faces)} faces, the planned part had "
                    f"{int(planned_faces)} (pass part=, or --part)")
            part = problem = None
        if note:
            notes.append(f"3D part not shown: {note}")
    if constraints is None:
        constraints = plan.constraints
    if constraints is None and part is not None and getattr(plan, "clamp_model", None):
        clamp = dict(plan.clamp_model)
        clamp["body_size"] = tuple(clamp.get("body_size", ClampModel().body_size))
        constraints = Constraints(clamp=ClampModel(**clamp))  # the clamp the plan was made with
    if constraints is None and part is not None:
        if problem is not None:
            constraints = Constraints(clamp=problem.clamp_model())
        else:
            constraints = Constraints(clamp=ClampModel())
            notes.append("clamp bodies drawn with the default clamp model (the plan holds none)")

    # stress and sag fields
    if fields is None:
        fields = _extra(plan, raw, "fields")
    if fields is None and part is not None and getattr(plan, "stress_result", None) is not None:
        fields = stress_fields(part, plan.stress_result)
    stress = plan.stress or {}
    k_stress = len(np.atleast_1d(stress.get("max_von_mises", []))) if stress else 0
    k_fields = len(fields["von_mises"]) if fields is not None and fields.get("von_mises") is not None else 0
    k = max(k_stress, k_fields)
    names = case_names(k, (fields or {}).get("cases") or stress.get("cases"))

    mesh, mapping = (None, None)
    if part is not None:
        mesh, mapping = _mesh_data(part, max_faces)
        if mesh["decimated_from"]:
            notes.append(f"part mesh decimated from {mesh['decimated_from']} to {len(mesh['faces'])} faces for the page")
    n_faces = None if part is None else len(part.mesh.faces)
    n_vertices = None if part is None else len(part.mesh.vertices)
    if fields is not None and part is not None:
        vm = fields.get("von_mises")
        sg = fields.get("sag")
        if vm is not None and np.shape(vm)[-1] != n_faces or sg is not None and np.shape(sg)[-1] != n_vertices:
            notes.append("stress field not shown: it does not match the part's mesh")
            fields = None
    elif fields is not None:
        fields = None
    if fields is None and k_stress:
        notes.append("stress field per face n/a (maxima only): the plan holds no field")

    def at(array, i):
        return None if array is None else np.asarray(array, dtype=float)[i]

    cases = []
    max_vm = np.atleast_1d(stress.get("max_von_mises", [])) if stress else []
    max_sag = np.atleast_1d(stress.get("max_displacement", stress.get("max_deflection", []))) if stress else []
    locations = stress.get("location") if stress else None
    for i in range(k):
        von_mises = _map_face_field(at((fields or {}).get("von_mises"), i), mapping)
        sag = _map_vertex_field(at((fields or {}).get("sag"), i), mapping)
        cases.append({
            "index": i,
            "name": names[i],
            "max_von_mises": _num(max_vm[i]) if i < len(max_vm) else None,
            "max_sag": _num(max_sag[i]) if i < len(max_sag) else None,
            "location": _list(locations[i]) if locations is not None and i < len(locations) else None,
            "von_mises": None if von_mises is None else _list(von_mises, 4),
            "sag": None if sag is None else _list(sag, 4),
        })

    grasp = plan.grasp
    closing = plan.closing
    clearances = (np.full(grasp.n_contacts, np.nan) if plan.feasibility is None
                  else np.asarray(plan.feasibility.clearances, dtype=float))
    violations_by_clamp = {}
    for v in (plan.feasibility.violations if plan.feasibility is not None else ()):
        violations_by_clamp.setdefault(int(v.clamp), []).append(v.kind)
    bodies, approach, edge, obstacles, keep_out = [None] * grasp.n_contacts, None, None, [], []
    if part is not None:
        bodies, approach, edge, obstacles, keep_out = _scene_geometry(part, grasp, constraints)
    clamp_margins = _get(_extra(plan, raw, "verdict", {}), "clamp_margins")
    short = clamp_labels(closing)
    clamps = []
    for i in range(grasp.n_contacts):
        clamps.append({
            "index": i,
            "label": f"clamp {i}",
            "short_label": short[i],
            "position": _list(grasp.points[i]),
            "normal": _list(grasp.normals[i]),
            "approach": None if approach is None else _list(approach[i], 6),
            "edge_distance": None if edge is None else _num(edge[i]),
            "face": None if grasp.faces is None else int(np.asarray(grasp.faces)[i]),
            "closing_force": _num(closing[i]),
            "clearance": _num(clearances[i]),
            "margin": None if clamp_margins is None else _num(clamp_margins[i]),
            "violations": violations_by_clamp.get(i, []),
            "body": bodies[i],
        })
    violations = [
        {"clamp": int(v.clamp), "kind": v.kind, "clearance": _num(v.clearance),
         "other": None if v.other is None else int(v.other), "position": _list(grasp.points[int(v.clamp)])}
        for v in (plan.feasibility.violations if plan.feasibility is not None else ())
    ]
    keep_out_faces = []
    if constraints is not None and part is not None and len(constraints.keep_out_faces):
        faces = np.asarray(constraints.keep_out_faces)
        faces = faces[faces < len(part.mesh.faces)]
        # lifted off both skins' mid-surface a little, so that it is not hidden in the part's own faces
        lift = max(0.6 * float(part.thickness), 2e-3 * float(np.max(part.mesh.extents)))
        vertices = part.mesh.vertices + lift * part.mesh.vertex_normals
        keep_out_faces = {"vertices": _list(vertices, 7), "faces": part.mesh.faces[faces].tolist()}

    tradeoff = _extra(plan, raw, "tradeoff")
    choice = (plan.search or {}).get("stress_choice") or {}
    if tradeoff is None and choice.get("quality") is not None and choice.get("max_deflection") is not None:
        # the stress-aware choice: the measure and the sag of each candidate it solved
        ranks = list(choice.get("ranks", range(len(choice["quality"]))))
        tradeoff = [{"sdqm": q, "max_deflection": d, "chosen": rank == choice.get("chosen_rank")}
                    for q, d, rank in zip(choice["quality"], choice["max_deflection"], ranks)]
    if tradeoff is not None:
        tradeoff = [{"sdqm": _num(_get(t, "sdqm", _get(t, "quality"))), "max_deflection": _num(_get(t, "max_deflection")),
                     "chosen": bool(_get(t, "chosen", False))} for t in tradeoff]
        tradeoff = [t for t in tradeoff if t["sdqm"] is not None and t["max_deflection"] is not None] or None

    summary = dict(plan.part_summary or {})
    return _clean({
        "format": REPORT_FORMAT,
        "title": f"graspopt plan: {plan.name}",
        "name": plan.name,
        "method": plan.method,
        "measure": plan.measure,
        "contact": {"model": grasp.contact, "mu": _num(grasp.mu), "cone_edges": int(grasp.cone_edges)},
        "verdict": _verdict(plan, raw, case_names(len(plan.loads), getattr(plan, "load_cases", None) or None)),
        "qualities": {name: _num(value) for name, value in plan.qualities.items()},
        "part": {"summary": summary, "mesh": mesh, "clamp_model": None if constraints is None else constraints.clamp.name},
        "cases": cases,
        "stress_loads": stress.get("loads") if stress else None,
        "clamps": clamps,
        "violations": violations,
        "obstacles": obstacles,
        "keep_out": keep_out,
        "keep_out_faces": keep_out_faces or None,
        "tradeoff": tradeoff,
        "search": {key: value for key, value in (plan.search or {}).items() if not isinstance(value, (dict, list))},
        "notes": notes,
    })


# -- the page -----------------------------------------------------------------------------------
def _fmt(value, unit="", scale=1.0, digits=4):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return _NA
    return f"{value * scale:.{digits}g}{(' ' + unit) if unit else ''}"


def _mesh3d(go, mesh, **kwargs):
    v = np.asarray(mesh["vertices"], dtype=float)
    f = np.asarray(mesh["faces"], dtype=np.int64).reshape(-1, 3)
    # plotly drops the normals of small faces (below its epsilons) and draws them black: parts are in metres
    lighting = {"facenormalsepsilon": 0.0, "vertexnormalsepsilon": 0.0, **kwargs.pop("lighting", {})}
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], lighting=lighting, **kwargs)


def _rgba(rgba, alpha=None):
    r, g, b, a = rgba
    return f"rgba({r},{g},{b},{(a / 255.0) if alpha is None else alpha:.3f})"


def _clamp_hover(clamp):
    return (f"<b>{clamp['label']}</b><br>position {_xyz(clamp['position'], 1e3)} mm<br>"
            f"approach {_xyz(clamp['approach'])}<br>closing force {_fmt(clamp['closing_force'], 'N')}<br>"
            f"clearance {_fmt(clamp['clearance'], 'mm', 1e3)}<br>margin {_fmt(clamp['margin'])}"
            + (f"<br>violates {', '.join(clamp['violations'])}" if clamp["violations"] else ""))


def _scene_figure(data):
    import plotly.graph_objects as go

    traces, buttons = [], []
    mesh = data["part"]["mesh"]
    cases = data["cases"]
    options = []  # (label, values, mode, colour bar title, top of the scale)
    for case in cases:
        if case["von_mises"] is not None:
            values = np.array([np.nan if x is None else x / 1e6 for x in case["von_mises"]], dtype=float)
            # the pads hold stress singularities: scale to the maximum outside them (values above saturate)
            top = case["max_von_mises"] / 1e6 if case["max_von_mises"] else None
            options.append((f"von Mises: {case['name']}", values, "cell", "von Mises<br>[MPa]", top))
    for case in cases:
        if case["sag"] is not None:
            values = np.array([np.nan if x is None else x * 1e3 for x in case["sag"]], dtype=float)
            options.append((f"sag: {case['name']}", values, "vertex", "sag<br>[mm]", None))
    if mesh is not None:
        part_kwargs = dict(name="part", flatshading=True, hoverinfo="skip", showlegend=True,
                           lighting={"ambient": 0.55, "diffuse": 0.7, "specular": 0.1})
        if options:
            for label, values, mode, title, top in options:
                finite = values[np.isfinite(values)]
                top = top or (float(finite.max()) if len(finite) else 0.0) or 1.0
                unit = "MPa" if mode == "cell" else "mm"
                style = {"intensity": np.nan_to_num(values, nan=0.0).tolist(), "intensitymode": mode,
                         "cmin": 0.0, "cmax": top, "colorbar.title.text": title, "hoverinfo": "all",
                         "hovertemplate": f"{label}<br>%{{intensity:.4g}} {unit}<extra></extra>"}
                buttons.append({"label": label, "method": "restyle",
                                "args": [{**style, "intensity": [style["intensity"]]}, [0]]})
            first = buttons[0]["args"][0]
            traces.append(_mesh3d(go, mesh, intensity=first["intensity"][0], intensitymode=first["intensitymode"],
                                  colorscale="Viridis", cmin=0.0, cmax=first["cmax"],
                                  colorbar={"title": {"text": first["colorbar.title.text"]}, "x": 1.0, "len": 0.7},
                                  **{**part_kwargs, "hoverinfo": "all", "hovertemplate": first["hovertemplate"]}))
        else:
            traces.append(_mesh3d(go, mesh, color=_rgba((176, 186, 198, 255)), **part_kwargs))
    bodies = [c for c in data["clamps"] if c["body"] is not None]
    if bodies:  # one trace for all clamp bodies: each WebGL trace costs start-up time
        vertices, faces, colors, texts = [], [], [], []
        offset = 0
        for clamp in bodies:
            v = np.asarray(clamp["body"]["vertices"], dtype=float)
            f = np.asarray(clamp["body"]["faces"], dtype=np.int64).reshape(-1, 3)
            vertices.append(v)
            faces.append(f + offset)
            offset += len(v)
            colors += [_rgba(clamp["body"]["rgba"], 1.0)] * len(f)
            texts += [_clamp_hover(clamp)] * len(v)
        v, f = np.concatenate(vertices), np.concatenate(faces)
        traces.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], facecolor=colors,
                                lighting={"facenormalsepsilon": 0.0, "vertexnormalsepsilon": 0.0},
                                opacity=0.6, flatshading=True, name="clamp bodies", text=texts,
                                hovertemplate="%{text}<extra></extra>", showlegend=True))
    if data["clamps"]:
        points = np.array([c["position"] for c in data["clamps"]], dtype=float)
        normals = np.array([c["normal"] for c in data["clamps"]], dtype=float)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        extent = np.ptp(np.asarray(mesh["vertices"], dtype=float), axis=0).max() if mesh is not None else 0.0
        lift = np.full(len(points), 0.06 * extent)
        for i, clamp in enumerate(data["clamps"]):  # above the clamp's upper arm, where no body hides the label
            if clamp["body"] is not None:
                height = (np.asarray(clamp["body"]["vertices"], dtype=float) - points[i]) @ normals[i]
                lift[i] = height.max() + 0.03 * extent
        labels = points + lift[:, None] * normals
        traces.append(go.Scatter3d(
            x=labels[:, 0], y=labels[:, 1], z=labels[:, 2], mode="markers+text", name="clamp labels",
            text=[c["short_label"] for c in data["clamps"]], textposition="top center",
            textfont={"size": 14, "color": "black"},
            marker={"size": 5, "color": ["#d63031" if c["violations"] else "#2ea043" for c in data["clamps"]],
                    "line": {"width": 1, "color": "black"}},
            hovertemplate=[_clamp_hover(c) + "<extra></extra>" for c in data["clamps"]]))
    for k, obstacle in enumerate(data["obstacles"]):
        traces.append(_mesh3d(go, obstacle, color=_rgba(obstacle["rgba"], 0.25), opacity=0.25, name=f"obstacle {k}", showlegend=True,
                              hovertemplate=f"obstacle {k}<extra></extra>"))
    for k, region in enumerate(data["keep_out"]):
        traces.append(_mesh3d(go, region, color=_rgba(region["rgba"], 0.3), opacity=0.3, name=f"keep-out {k}", showlegend=True,
                              hovertemplate=f"keep-out region {k}<extra></extra>"))
    if data.get("keep_out_faces"):
        traces.append(_mesh3d(go, data["keep_out_faces"], color="rgb(230,126,34)", opacity=0.8, name="keep-out faces", showlegend=True,
                              hovertemplate="keep-out faces<extra></extra>"))
    if data["violations"]:
        points = np.array([v["position"] for v in data["violations"]], dtype=float)
        traces.append(go.Scatter3d(
            x=points[:, 0], y=points[:, 1], z=points[:, 2], mode="markers", name="violations",
            marker={"size": 12, "symbol": "x", "color": "#d63031"},
            hovertemplate=[f"<b>clamp {v['clamp']}: {v['kind']}</b><br>clearance {_fmt(v['clearance'], 'mm', 1e3)}"
                           "<extra></extra>" for v in data["violations"]]))
    hot = [c for c in data["cases"] if c["location"] is not None and c["max_von_mises"] is not None]
    if hot:
        worst = max(hot, key=lambda c: c["max_von_mises"])
        x, y, z = worst["location"]
        traces.append(go.Scatter3d(x=[x], y=[y], z=[z], mode="markers", name="max von Mises",
                                   marker={"size": 6, "symbol": "diamond", "color": "#e17055"},
                                   hovertemplate=f"max von Mises {_fmt(worst['max_von_mises'], 'MPa', 1e-6)}"
                                                 f"<br>{worst['name']}<extra></extra>"))
    layout = {
        "scene": {"aspectmode": "data", "xaxis": {"title": {"text": "x [m]"}}, "yaxis": {"title": {"text": "y [m]"}},
                  "zaxis": {"title": {"text": "z [m]"}}},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
        "legend": {"x": 0.0, "y": 1.0, "bgcolor": "rgba(255,255,255,0.7)"},
        "height": 600,
        "uirevision": "keep",
    }
    if buttons:
        # top left: plotly's tool bar takes the top right when the pointer is over the view
        layout["updatemenus"] = [{"type": "dropdown", "buttons": buttons, "x": 0.0, "xanchor": "left", "y": 1.0,
                                  "yanchor": "top", "showactive": True, "active": 0, "name": "colour"}]
        layout["legend"]["y"] = 0.9
    return go.Figure(data=traces, layout=layout)


def _tradeoff_figure(data):
    import plotly.graph_objects as go

    points = data["tradeoff"]
    x = [p["sdqm"] for p in points]
    y = [p["max_deflection"] * 1e3 for p in points]
    traces = [go.Scatter(x=x, y=y, mode="markers", name="candidates", marker={"size": 8, "color": "#3465a4"},
                         hovertemplate="quality %{x:.4g}<br>max sag %{y:.4g} mm<extra></extra>")]
    chosen = [p for p in points if p["chosen"]]
    if chosen:
        traces.append(go.Scatter(x=[p["sdqm"] for p in chosen], y=[p["max_deflection"] * 1e3 for p in chosen],
                                 mode="markers", name="chosen", marker={"size": 14, "symbol": "star", "color": "#d63031"}))
    measure = "SDQM" if data.get("measure") == "sdqm" else str(data.get("measure", "quality")).upper()
    return go.Figure(data=traces, layout={"xaxis": {"title": {"text": measure}}, "yaxis": {"title": {"text": "max sag [mm]"}},
                                          "height": 380, "margin": {"l": 60, "r": 20, "t": 20, "b": 50}})


def _xyz(values, scale=1.0):
    if values is None:
        return _NA
    return "(" + ", ".join(_fmt(None if v is None else (0.0 if abs(v) < 1e-12 else v), scale=scale, digits=4)
                           for v in values) + ")"


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#1d2329;background:#f6f7f9}
header{padding:14px 24px;background:#fff;border-bottom:1px solid #dde1e6;display:flex;gap:24px;align-items:center;flex-wrap:wrap}
h1{font-size:20px;margin:0} h2{font-size:16px;margin:18px 0 8px}
.verdict{font-weight:700;font-size:22px;padding:4px 14px;border-radius:6px;color:#fff;background:#6c757d}
.verdict.PASS{background:#2ea043}.verdict.FAIL{background:#d63031}
main{display:grid;grid-template-columns:minmax(0,1.35fr) minmax(380px,1fr);gap:16px;padding:16px 24px}
section{background:#fff;border:1px solid #dde1e6;border-radius:8px;padding:10px 14px;overflow-x:auto}
table{border-collapse:collapse;font-size:12px;width:100%} th,td{padding:3px 8px;border-bottom:1px solid #eef0f2;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left} tr.bad td{color:#b02a2a;font-weight:600}
.facts{display:flex;gap:18px;flex-wrap:wrap;font-size:14px} .facts span b{font-weight:600}
.note{font-size:12px;color:#5c6670} .wide{grid-column:1/-1} #view-3d{height:600px}
"""


def _table(header, rows, classes=None):
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = []
    for r, row in enumerate(rows):
        cls = f' class="{classes[r]}"' if classes and classes[r] else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _json_script(value):
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def render_html(data) -> str:
    """The report page of :func:`report_data` output: one self-contained HTML document.

    plotly's JavaScript bundle is inlined (about 4.6 MB), so the page works offline.

    Parameters
    ----------
    data : dict
        From :func:`report_data` (or the same read back from JSON).

    Returns
    -------
    html : str

    Raises
    ------
    ImportError
        Without plotly (``pip install graspopt[report]``).

    Examples
    --------
    >>> import graspopt as go
    >>> from graspopt.report import report_data, render_html
    >>> plan = go.plan("sheet", n_clamps=3, method="sample", m=20, stress=False)
    >>> page = render_html(report_data(plan))
    >>> page.startswith("<!DOCTYPE html>"), "clamp 2" in page, "<script src=" in page
    (True, True, False)
    """
    plotly = _plotly()
    if not isinstance(data, dict) or data.get("format") != REPORT_FORMAT:
        raise GraspoptError(f"data: expected report_data() output (format {REPORT_FORMAT!r})")
    verdict = data["verdict"]
    figures = {"view-3d": _scene_figure(data)}
    if data.get("tradeoff"):
        figures["view-tradeoff"] = _tradeoff_figure(data)
    config = {"displaylogo": False, "responsive": True, "modeBarButtonsToRemove": ["sendDataToCloud"]}
    specs = {key: json.loads(fig.to_json()) for key, fig in figures.items()}

    status = verdict["status"]
    facts = [
        ("margin", _fmt(verdict["margin"])),
        ("safety factor", _fmt(verdict["safety_factor"])),
        ("required", _fmt(verdict["required_safety_factor"])),
        ("governing case", verdict["governing_case"] or _NA),
        ("governing clamp", verdict["governing_clamp"] or _NA),
        ("worst-orientation margin", _fmt(verdict["orientation_margin"])),
        ("max von Mises", _fmt(verdict["max_von_mises"], "MPa", 1e-6)),
        ("yield / max stress", _fmt(verdict["stress_safety_factor"])),
        ("feasible", "yes" if verdict["feasible"] else "NO"),
        ("holds the loads", "yes" if verdict["holds"] else "NO"),
        ("force closure", "yes" if verdict["force_closure"] else "no"),
    ]
    fact_html = "".join(f'<span>{html.escape(k)}: <b>{html.escape(v)}</b></span>' for k, v in facts)
    reasons = "".join(f"<li>{html.escape(r)}</li>" for r in verdict["reasons"])
    ok_text = "<li>no violation; the clamps hold every load case</li>" if verdict["feasible"] and verdict["holds"] else ""
    if status == _NA:
        ok_text += "<li>PASS/FAIL n/a: the plan carries no verdict against a required safety factor</li>"
    source_note = " (derived: the plan carries no verdict)" if verdict["source"] == "derived" else ""

    clamp_rows, clamp_classes = [], []
    for c in data["clamps"]:
        clamp_rows.append([
            c["label"], _xyz(c["position"], 1e3), _xyz(c["approach"]), _fmt(c["closing_force"], "N"),
            _fmt(c["clearance"], "mm", 1e3), _fmt(c["edge_distance"], "mm", 1e3), _fmt(c["margin"]),
            ", ".join(c["violations"]) or "none",
        ])
        clamp_classes.append("bad" if c["violations"] else "")
    clamp_table = _table(["clamp", "position [mm]", "approach", "closing force", "clearance", "edge distance",
                          "margin", "violations"], clamp_rows, clamp_classes)
    quality_table = _table(["measure", "value"], [[k + (" (searched)" if k == data["measure"] else ""), _fmt(v)]
                                                  for k, v in data["qualities"].items()])
    case_table = _table(["load case", "max von Mises", "max sag"],
                        [[c["name"], _fmt(c["max_von_mises"], "MPa", 1e-6), _fmt(c["max_sag"], "mm", 1e3)]
                         for c in data["cases"]]) if data["cases"] else '<p class="note">no stress analysis in this plan: n/a</p>'
    violation_table = _table(["clamp", "violation", "clearance", "other"],
                             [[f"clamp {v['clamp']}", v["kind"], _fmt(v["clearance"], "mm", 1e3),
                               _NA if v["other"] is None else v["other"]] for v in data["violations"]],
                             ["bad"] * len(data["violations"])) if data["violations"] else "<p>none</p>"
    summary = data["part"]["summary"]
    part_facts = ", ".join(x for x in (
        f"{summary['faces']} faces" if summary.get("faces") is not None else "",
        f"lengths {_xyz(summary.get('lengths'), 1e3)} mm" if summary.get("lengths") is not None else "",
        f"thickness {_fmt(summary.get('thickness'), 'mm', 1e3)}" if summary.get("thickness") is not None else "",
        f"mass {_fmt(summary.get('mass'), 'kg')}" if summary.get("mass") is not None else "",
        str(summary.get("material") or "")) if x)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in data["notes"])
    measure_name = "SDQM" if data["measure"] == "sdqm" else html.escape(str(data["measure"]).upper())
    tradeoff = (f'<section><h2>Trade-off: {measure_name} vs sag</h2><div id="view-tradeoff"></div>'
                '<p class="note">Each candidate the plan analysed; the star is the one it chose.</p></section>'
                if "view-tradeoff" in specs else "")
    title = html.escape(data["title"])
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="graspopt {REPORT_FORMAT}">
<style>{_CSS}</style>
<script>{plotly.offline.get_plotlyjs()}</script>
</head><body>
<header><h1>{title}</h1><span id="verdict" class="verdict {html.escape(status)}">{html.escape(status)}</span>
<div class="facts">{fact_html}</div></header>
<main>
<div>
<section><div id="view-3d"></div>
<p class="note">Drag to turn the part, scroll to zoom; hover a clamp or the part for its numbers. The menu at the top left
switches the colour between load cases and between stress and sag. Clamps are numbered as in
<code>plan.summary()</code>; red ones violate a constraint.</p></section>
{tradeoff}
</div>
<div>
<section><h2>Verdict: {html.escape(status)}{html.escape(source_note)}</h2><ul>{reasons or ok_text}</ul></section>
<section><h2>Quality measures</h2>{quality_table}</section>
<section><h2>Load cases</h2>{case_table}<p class="note">{html.escape(data.get('stress_loads') or '')}</p></section>
<section><h2>Part</h2><p class="note">{html.escape(data['name'])}: {html.escape(part_facts)}; {data['method']} search
maximising {html.escape(data['measure'])}; clamp model {html.escape(str(data['part']['clamp_model']))}.</p>
<ul class="note">{notes}</ul></section>
</div>
<section class="wide"><h2>Clamps</h2>{clamp_table}</section>
<section class="wide"><h2>Violations</h2>{violation_table}</section>
</main>
<script id="report-data" type="application/json">{_json_script({k: v for k, v in data.items() if k not in ("part", "cases", "clamps", "obstacles", "keep_out", "keep_out_faces")})}</script>
<script>
(function() {{
  var specs = {_json_script(specs)};
  var config = {_json_script(config)};
  var pending = Object.keys(specs).map(function(key) {{
    var spec = specs[key];
    return Plotly.newPlot(key, spec.data, spec.layout, config);
  }});
  Promise.all(pending).then(function() {{ document.body.setAttribute("data-rendered", "1"); }});
}})();
</script>
</body></html>
"""
    return page


def write_report(path, plan, **kwargs):
    """Write the HTML report of a plan (atomically).

    Parameters
    ----------
    path : str or os.PathLike
    plan : Plan, dict or str
        As for :func:`report_data`.
    **kwargs
        Passed to :func:`report_data` (``part``, ``constraints``, ``fields``, ...).

    Returns
    -------
    path : pathlib.Path
    """
    page = render_html(report_data(plan, **kwargs))
    write_atomic(path, page)
    return Path(path)
