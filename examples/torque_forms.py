"""The torque forms the paper may have used: a grid against Tables 1-6.

The paper writes a contact's wrench as ``(f, p x f)`` and states neither the unit of length
nor the point the torques are taken about, nor any scaling of the torque. This script scores
the same random grasps as ``compare_measures.py`` (the first ``--grasps`` of each seeded
sample) under every form of the grid

* length unit: m, cm, mm;
* torque centre: the centre of mass (``center=None``), the centroid of each grasp's contacts,
  the origin of the part's coordinates, each corner of the part's axis-aligned bounding box
  (corner ``xyz`` = min/max per axis, ``0`` = min);
* torque scale L: 1 (the raw form), the radius (largest distance from the torque centre to
  the part's surface: ours, about the centre of mass), the characteristic length (the largest
  PCA-box edge b1);

so the wrench is ``(f, s (p - c) x f / (s L))`` with ``s`` the unit's factor (100 for cm).
A radius or characteristic-length scale is in the same unit as ``p``, so the unit cancels:
only ``L = 1`` depends on it, through ``torque_scale = 1 / s`` in metres, and these nine
cells per centre are five distinct computations (the JSON says which cells are shared).
SDQM is unit-free; AGP scales with ``s**2`` (its correlations do not).

Each cell stores the Pearson matrix of the five measures, its distance to the paper's
(root mean square over the 10 pairs), and for the planar object and the sheet the values of
every measure at the best grasp of each criterion beside Tables 1 and 3 (distance: mean
``|log10(ours / paper)|`` over AGP, MSV, LBW, VGW; SDQM is torque-free and read as
"half-edges", 2 x ``go.sdqm``). The summary gives the best cells per object and the best
SINGLE form across all tables (the mean of the four correlation distances): a form chosen
per table would fit noise.

Run: ``python examples/torque_forms.py [--quick] [--grasps N] [--planar-grasps N] [--objects ...] [--out DIR]``.
Writes ``torque_forms.json`` after every computation (finished ones are reused) and
``torque_forms.md``.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import (  # noqa: E402
    LABELS, MEASURE_ORDER, atomic_write, load_json, markdown_table, parser, run_main, save_json,
)
from compare_measures import PAPER_BEST, PAPER_CORRELATIONS, PROBLEMS, draw_grasps  # noqa: E402

UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}
SCALES = ("1", "radius", "characteristic length")
WRENCH_MEASURES = ("msv", "lbw", "vgw")


def centres(problem):
    """Torque-centre rules of the grid: label -> (d,) point, None (centre of mass) or "contacts"."""
    points = problem.part.points if problem.planar else problem.part.mesh.vertices
    low, high = points.min(axis=0), points.max(axis=0)
    rules = {"centre of mass": None, "contact centroid": "contacts", "origin": np.zeros(points.shape[1])}
    for bits in itertools.product((0, 1), repeat=points.shape[1]):
        rules["corner " + "".join(map(str, bits))] = np.where(np.array(bits) == 1, high, low)
    return rules


def torque_scale(problem, scale, factor):
    """The torque length in metres for a grid cell (see the module docstring)."""
    if scale == "1":
        return 1.0 / factor
    if scale == "radius":
        return "radius"
    return float(problem.part.lengths[0])


def paper_matrix(name):
    upper = PAPER_CORRELATIONS[name][1]
    r = np.eye(5)
    for i, j in itertools.combinations(range(5), 2):
        r[i, j] = r[j, i] = upper[i][j]
    return r


def correlation_distance(r, name):
    i, j = np.triu_indices(5, 1)
    return float(np.sqrt(np.mean((np.asarray(r)[i, j] - paper_matrix(name)[i, j]) ** 2)))


def best_values(values, name, factor):
    """Per paper column of Table 1/3: every measure at our best grasp of its first criterion.

    AGP is multiplied by ``factor**2`` (the unit); its best grasp does not depend on the unit.
    """
    columns = []
    for label, criteria, paper in PAPER_BEST[name][1]:
        k = int(np.nanargmax(values[criteria[0]]))
        ours = {x: float(values[x][k]) for x in MEASURE_ORDER}
        ours["sdqm"] *= 2  # the "half-edges" reading the paper's values imply
        ours["agp"] *= factor**2
        columns.append({"column": label, "criterion": criteria[0], "ours": ours, "paper": paper})
    return columns


def values_distance(columns):
    terms = [abs(np.log10(c["ours"][x] / c["paper"][x])) for c in columns for x in ("agp", "msv", "lbw", "vgw")
             if c["ours"][x] > 0]
    return float(np.mean(terms))


def main(argv=None):
    arguments = parser(__doc__.split("\n\n")[0])
    arguments.add_argument("--grasps", type=int, help="grasps per 3D object (default 150; --quick 12)")
    arguments.add_argument("--planar-grasps", type=int, help="grasps of the planar object (default 1000; --quick 30)")
    arguments.add_argument("--objects", nargs="+", choices=PROBLEMS, default=list(PROBLEMS),
                           help="objects to compute (default all; the report covers every finished cell)")
    arguments.add_argument("--centres", nargs="+", help="torque centres to compute (labels, e.g. 'corner 111'; "
                           "default all): to share a grid between processes")
    args = arguments.parse_args(argv)
    count_3d = args.grasps or (12 if args.quick else 150)
    count_planar = args.planar_grasps or (30 if args.quick else 1000)
    json_path = args.out / "torque_forms.json"
    state = load_json(json_path, args.fresh, {"grasps_3d": count_3d, "grasps_planar": count_planar, "seed": args.seed})
    cells = state.setdefault("cells", {})
    computed = state.setdefault("computed", {})
    for name in args.objects:
        problem = go.load_problem(name)
        count = count_planar if problem.planar else count_3d
        grasps = draw_grasps(problem, count_planar if problem.planar else 15_000,
                             [args.seed, PROBLEMS.index(name)]).grasps[:count]
        fixed = {x: np.asarray(go.evaluate(x, grasps, problem.part.lengths), float) for x in ("sdqm", "agp")}
        for (centre_label, rule), scale, (unit, factor) in itertools.product(
                centres(problem).items(), SCALES, UNITS.items()):
            key = f"{name}/{unit}/{centre_label}/{scale}"
            if key in cells or (args.centres and centre_label not in args.centres):
                continue
            length = torque_scale(problem, scale, factor)
            shared = f"{name}/{centre_label}/L={length}"
            if shared not in computed:
                centre = grasps.points.mean(axis=-2) if isinstance(rule, str) else rule
                values = dict(fixed)
                for x in WRENCH_MEASURES:
                    values[x] = np.asarray(go.evaluate(x, grasps, torque_scale=length, center=centre), float)
                r = np.corrcoef(np.stack([values[x] for x in MEASURE_ORDER]))
                computed[shared] = {"r": np.round(r, 4).tolist()}
                if name in PAPER_BEST:
                    computed[shared]["best"] = best_values(values, name, 1.0)
                print(f"{shared}: distance {correlation_distance(r, name):.3f}", flush=True)
            done = computed[shared]
            cell = {"object": name, "unit": unit, "centre": centre_label, "scale": scale, "computation": shared,
                    "grasps": count, "r": done["r"], "distance": correlation_distance(done["r"], name)}
            if name in PAPER_BEST:
                cell["best"] = [{**column, "ours": {**column["ours"], "agp": column["ours"]["agp"] * factor**2}}
                                for column in done["best"]]
                cell["values_distance"] = values_distance(cell["best"])
            cells[key] = cell
            save_json(json_path, state)
    text = report(state, args)
    atomic_write(args.out / "torque_forms.md", text)
    print(text)


def report(state, args):
    cells = state["cells"]
    ours_key = "{}/m/centre of mass/radius"
    sections = []
    for name in PROBLEMS:
        mine = sorted((c for c in cells.values() if c["object"] == name), key=lambda c: c["distance"])
        if not mine:
            continue
        rows = [[c["unit"], c["centre"], c["scale"], f"{c['distance']:.3f}",
                 f"{c['values_distance']:.2f}" if "values_distance" in c else "–"] for c in mine[:5]]
        base = cells.get(ours_key.format(name))
        if base:
            rows.append(["m (ours)", base["centre"], base["scale"], f"{base['distance']:.3f}",
                         f"{base['values_distance']:.2f}" if "values_distance" in base else "–"])
        sections.append(f"## {name} ({mine[0]['grasps']:,} grasps; {PAPER_CORRELATIONS[name][0]})\n\n"
                        "The five cells closest to the paper's correlations, and ours.\n\n"
                        + markdown_table(["unit", "torque centre", "torque scale", "r distance (RMS of 10 pairs)",
                                          "Table 1/3 values distance (mean abs log10 ratio)"], rows))
    forms = {}
    for c in cells.values():
        forms.setdefault((c["unit"], c["centre"], c["scale"]), {})[c["object"]] = c
    complete = {form: by for form, by in forms.items() if len(by) == len(PROBLEMS)}
    summary = "No form is computed on every object yet.\n"
    if complete:
        ranked = sorted(complete.items(), key=lambda item: np.mean([c["distance"] for c in item[1].values()]))
        rows = []
        for form, by in ranked[:8] + [(("m", "centre of mass", "radius"), complete.get(("m", "centre of mass", "radius")))]:
            if by is None:
                continue
            rows.append(list(form) + [f"{by[n]['distance']:.3f}" for n in PROBLEMS]
                        + [f"{np.mean([by[n]['distance'] for n in PROBLEMS]):.3f}"]
                        + [f"{by[n]['values_distance']:.2f}" for n in PAPER_BEST])
        rows[-1][0] += " (ours)"
        by_values = min(complete.items(), key=lambda item: np.mean([item[1][n]["values_distance"] for n in PAPER_BEST]))
        values_form, values_by = by_values
        rows.append([f"{values_form[0]} (best by the values)", *values_form[1:]]
                    + [f"{values_by[n]['distance']:.3f}" for n in PROBLEMS]
                    + [f"{np.mean([values_by[n]['distance'] for n in PROBLEMS]):.3f}"]
                    + [f"{values_by[n]['values_distance']:.2f}" for n in PAPER_BEST])
        summary = ("The best single forms across Tables 2, 4, 5, 6 (ranked by the mean correlation distance; "
                   "corner bits are min/max per axis of the part's coordinates), ours, and last the form "
                   "closest to the best-grasp values of Tables 1 and 3 (mean of the two values distances). "
                   f"{len(complete)} forms were computed on all four objects.\n\n"
                   + markdown_table(["unit", "torque centre", "torque scale"]
                                    + [f"r distance {n}" for n in PROBLEMS] + ["mean"]
                                    + [f"values distance {n}" for n in PAPER_BEST], rows))
    solids = [n for n in PROBLEMS if n != "planar"]
    complete_3d = {form: by for form, by in forms.items() if all(n in by for n in solids)}
    if complete_3d:
        ranked = sorted(complete_3d.items(), key=lambda item: np.mean([item[1][n]["distance"] for n in solids]))
        rows = [list(form) + [f"{by[n]['distance']:.3f}" for n in solids]
                + [f"{np.mean([by[n]['distance'] for n in solids]):.3f}"] for form, by in ranked[:5]]
        base = complete_3d.get(("m", "centre of mass", "radius"))
        if base:
            rows.append(["m (ours)", "centre of mass", "radius"] + [f"{base[n]['distance']:.3f}" for n in solids]
                        + [f"{np.mean([base[n]['distance'] for n in solids]):.3f}"])
        summary += ("\nA bounding-box corner has 2 bits on the planar object and 3 on the others, so corner forms "
                    "are ranked over Tables 4-6 only (the three 3D objects):\n\n"
                    + markdown_table(["unit", "torque centre", "torque scale"] + [f"r distance {n}" for n in solids]
                                     + ["mean"], rows))
    text = ("# Torque forms against the paper's Tables 1-6\n\n"
            f"Wrench `(f, (p - c) x f / L)` on the first grasps of `compare_measures.py`'s samples "
            f"(seed {args.seed}; {state['settings']['grasps_planar']:,} planar, {state['settings']['grasps_3d']:,} per 3D object"
            f"{'; --quick run' if args.quick else ''}): every length unit x torque centre x torque scale "
            "(see `examples/torque_forms.py`). SDQM and AGP do not depend on the form; AGP's values scale "
            "with the unit squared. With so few grasps a correlation has a sampling error of about "
            "0.05-0.1, and the best grasp of a criterion is the best of this sample, not of 15,000.\n\n"
            "## The best single form\n\n" + summary + "\n" + "\n".join(sections))
    return text


if __name__ == "__main__":
    run_main(main)
