"""The data of a plan report: everything the page shows, as plain JSON-ready data.

:func:`report_data` gathers the part's mesh, its stress and sag fields per load case, the posed
clamp bodies, keep-out regions and obstacles, the verdict, the measures, the clamp table and
the trade-off; :func:`stress_fields` maps a stress result onto the part's own mesh;
:func:`resolve_part` loads the planned part again from a plan's source.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from .._checks import GraspoptError
from .._files import json_ready
from ..constraints import ClampModel, Constraints, approach_directions
from ..figures import clamp_labels, clamp_scene
from ..loads import acceleration_names
from ..part import Part
from ..plans import Plan
from ..problems import list_problems, load_problem

__all__ = ["REPORT_FORMAT", "MAX_FACES", "NA", "report_data", "stress_fields", "case_names", "resolve_part"]

#: Value of the ``format`` key of :func:`report_data` output.
REPORT_FORMAT = "graspopt-report/1"

#: Faces above which the part's mesh is decimated for the page.
MAX_FACES = 50_000

#: What the page shows for a value the plan does not carry.
NA = "n/a"

_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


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
    largest von Mises stress of the FEM triangles nearest to it (:func:`_nearest_faces`: every
    FEM triangle counts for one face, so the field's maximum is kept), each vertex the
    displacement magnitude of the nearest FEM vertex.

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
    triangle = _nearest_faces(part, fem.triangles_center)
    field = np.asarray(result.field, dtype=float)
    von_mises = np.full((field.shape[0], len(part.mesh.faces)), np.nan)
    for k in range(field.shape[0]):
        np.fmax.at(von_mises[k], triangle, field[k])
    _, nearest = cKDTree(fem.vertices).query(part.mesh.vertices)
    sag = np.linalg.norm(np.asarray(result.displacement, dtype=float), axis=-1)[:, nearest]
    return {"cases": acceleration_names(result.loads), "von_mises": _list(von_mises, digits),
            "sag": _list(sag, digits)}


def _nearest_faces(part, points, candidates=8):
    """For each point, the nearest of the part's faces whose centroids are closest to it.

    Exact point-to-triangle distances on the candidates; the FEM mesh is the part's mesh refined
    (near the pads) and oriented, so a point's own face is almost always a candidate, and every
    point is given to some face (no FEM value is lost from the picture).
    """
    import trimesh
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float)
    k = min(candidates, len(part.mesh.faces))
    _, near = cKDTree(part.face_centroids).query(points, k=k)
    near = near.reshape(len(points), k)
    triangles = np.asarray(part.mesh.triangles)[near].reshape(-1, 3, 3)
    closest = trimesh.triangles.closest_point(triangles, np.repeat(points, k, axis=0)).reshape(len(points), k, 3)
    best = np.linalg.norm(closest - points[:, None], axis=2).argmin(axis=1)
    return near[np.arange(len(points)), best]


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
    status = NA if status is None else status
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
        unknown = sorted(set(clamp) - {f.name for f in dataclasses.fields(ClampModel)})
        if unknown:
            raise GraspoptError(f"plan: clamp_model: unknown key {unknown[0]!r}; expected keys of graspopt.ClampModel")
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
    max_sag = np.atleast_1d(stress.get("max_deflection", stress.get("max_displacement", []))) if stress else []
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
    return json_ready({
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
    }, non_finite="null")
