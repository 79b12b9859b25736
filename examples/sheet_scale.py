"""Table 3's scale: the sheet size at which our best AGP is the paper's, and the rest at that size.

The paper never states its sheet's size (the "1.0 m x 0.64 m" of our problem is ours). AGP
is an area, so scaling the sheet by ``k`` multiplies it by ``k**2``: ``k = sqrt(0.025 / ours)``
makes the AGP of our best-by-AGP grasp (``compare_measures.py``'s 15,000-grasp sample) the
paper's 0.025 (Fig. 8b). Nothing else is fitted: this script then scores the same grasps on
the sheet scaled by ``k`` under our torque form (``L`` = radius about the centre of mass, unit
invariant) and the paper's raw form (``L`` = 1 m, about the centre of mass and about the
origin of the coordinates), and also the best of the first ``--grasps`` grasps by every
measure at that size (the raw form's ranking depends on the size).

Run: ``python examples/sheet_scale.py [--quick] [--grasps N] [--out DIR]``. Writes
``sheet_scale.json`` and ``sheet_scale.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import LABELS, MEASURE_ORDER, atomic_write, load_json, markdown_table, parser, run_main, save_json  # noqa: E402
from compare_measures import PAPER_BEST, PROBLEMS, draw_grasps  # noqa: E402

FORMS = {"ours: L = radius, c = centre of mass": ("radius", "mass"),
         "raw: L = 1 m, c = centre of mass": (1.0, "mass"),
         "raw: L = 1 m, c = origin (p x f literally)": (1.0, "origin")}


def scaled(grasps, k):
    return grasps.replace(points=k * grasps.points, center=k * grasps.center,
                          reference_points=k * grasps.reference_points)


def scores(grasps, lengths, form):
    scale, rule = form
    centre = None if rule == "mass" else np.zeros(3)
    values = {x: np.atleast_1d(np.asarray(go.evaluate(x, grasps, lengths), float)) for x in ("sdqm", "agp")}
    values["sdqm"] = 2 * values["sdqm"]  # the "half-edges" reading of the paper's Table 3
    for x in ("msv", "lbw", "vgw"):
        values[x] = np.atleast_1d(np.asarray(go.evaluate(x, grasps, torque_scale=scale, center=centre), float))
    return values


def main(argv=None):
    arguments = parser(__doc__.split("\n\n")[0])
    arguments.add_argument("--grasps", type=int, help="grasps rescored at the fitted size (default 500; --quick 10)")
    args = arguments.parse_args(argv)
    count = args.grasps or (10 if args.quick else 500)
    problem = go.load_problem("sheet")
    sample = draw_grasps(problem, 15_000, [args.seed, PROBLEMS.index("sheet")]).grasps
    agp = np.asarray(go.evaluate("agp", sample))
    best_agp = int(np.argmax(agp))
    paper = dict((label, values) for label, _, values in PAPER_BEST["sheet"][1])
    k = float(np.sqrt(paper["8b"]["agp"] / agp[best_agp]))
    lengths = k * problem.part.lengths
    state = {"k": k, "size_m": (k * problem.part.lengths[:2]).tolist(), "best_by_agp_index": best_agp,
             "grasps_rescored": count, "forms": {}}
    subset = scaled(sample[:count], k)
    rows = []
    for label, form in FORMS.items():
        at_best = {x: float(v[0]) for x, v in scores(scaled(sample[best_agp:best_agp + 1], k), lengths, form).items()}
        values = scores(subset, lengths, form)
        best = {x: float(np.nanmax(values[x])) for x in MEASURE_ORDER}
        state["forms"][label] = {"at_best_by_agp": at_best, f"best_of_first_{count}": best}
        rows.append([label, "our best-by-AGP grasp"] + [f"{at_best[x]:.3g}" for x in MEASURE_ORDER])
        rows.append([label, f"best of the first {count}, each by itself"] + [f"{best[x]:.3g}" for x in MEASURE_ORDER])
    rows.append(["paper", "Fig. 8b (best by SDQM = AGP)"] + [f"{paper['8b'][x]:.3g}" for x in MEASURE_ORDER])
    save_json(args.out / "sheet_scale.json", state)
    text = ("# Table 3's scale: the sheet size that matches the paper's AGP\n\n"
            "The paper gives no size for its sheet. Our sheet (PCA box "
            f"{problem.part.lengths[0]:.3f} m x {problem.part.lengths[1]:.3f} m) scaled by k = {k:.3f} "
            f"({state['size_m'][0]:.3f} m x {state['size_m'][1]:.3f} m) gives our best-by-AGP grasp "
            f"(index {best_agp} of 15,000, seed {args.seed}{', --quick run' if args.quick else ''}) the paper's AGP "
            "0.025; nothing else is fitted. SDQM in the \"half-edges\" reading (2 x `go.sdqm`).\n\n"
            + markdown_table(["torque form", "grasp"] + [LABELS[x] for x in MEASURE_ORDER], rows))
    atomic_write(args.out / "sheet_scale.md", text)
    print(text)


if __name__ == "__main__":
    run_main(main)
