"""The correlation gaps against the paper's Tables 2, 5, 6: what the wrench's torque form does.

Our Pearson correlations differ from the paper's by more than 0.1 on some pairs involving
MSV, LBW and VGW (planar SDQM-MSV, AGP-MSV, MSV-VGW; ellipse SDQM-MSV, SDQM-LBW, MSV-VGW;
tube SDQM-MSV, MSV-VGW). The three measures depend on how torques enter the wrench
``(f, (p - c) x f / L)``; SDQM and AGP do not. This script recomputes those correlations on
the same random grasps as ``compare_measures.py`` (the first ``--grasps`` of them) under:

* the torque length L: ``"radius"`` (ours, the default), 1 m (the paper's raw ``p x f``
  in metres), 0.1, 0.01 and 0.001 m (raw torques in dm, cm, mm: torques weigh more);
* the torque centre c: the centre of mass (ours), the origin of the part's coordinates
  (the paper's ``p x f`` taken literally), the centre of the bounding box, and the
  centroid of each grasp's contacts.

If the torque form were the cause, one of these variants would bring our correlations to
the paper's. The table says how far each variant moves each gap.

Run: ``python examples/correlation_gaps.py [--quick] [--grasps N] [--out DIR]``. Writes
``correlation_gaps.md`` and ``correlation_gaps.json`` (finished cells are reused).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import (  # noqa: E402
    LABELS, MEASURE_ORDER, atomic_write, load_json, markdown_table, parser, refuse_with_report_only,
    run_main, save_json,
)
from compare_measures import PAPER_CORRELATIONS, PROBLEMS, draw_grasps  # noqa: E402

#: The gaps > 0.1 of the issue: problem -> pairs.
GAPS = {
    "planar": (("sdqm", "msv"), ("agp", "msv"), ("msv", "vgw")),
    "ellipse": (("sdqm", "msv"), ("sdqm", "lbw"), ("msv", "vgw")),
    "tube": (("sdqm", "msv"), ("msv", "vgw")),
}
#: Variants: label -> (torque_scale, centre rule).
VARIANTS = {
    "L = radius, c = centre of mass (ours)": ("radius", "mass"),
    "L = 1 m (raw), c = centre of mass": (1.0, "mass"),
    "L = 0.1 m": (0.1, "mass"),
    "L = 0.01 m": (0.01, "mass"),
    "L = 0.001 m (raw, in mm)": (0.001, "mass"),
    "L = radius, c = origin of the coordinates": ("radius", "origin"),
    "L = 1 m, c = origin (the paper's p x f literally)": (1.0, "origin"),
    "L = radius, c = bounding-box centre": ("radius", "box"),
    "L = radius, c = centroid of the contacts": ("radius", "contacts"),
}
WRENCH_MEASURES = ("msv", "lbw", "vgw")


def centre(problem, grasps, rule):
    if rule == "mass":
        return None
    d = grasps.points.shape[-1]
    if rule == "origin":
        return np.zeros(d)
    if rule == "box":
        points = problem.part.points if problem.planar else problem.part.mesh.vertices
        return (points.min(axis=0) + points.max(axis=0)) / 2
    return grasps.points.mean(axis=-2)


def paper_r(name, a, b):
    i, j = sorted((MEASURE_ORDER.index(a), MEASURE_ORDER.index(b)))
    return PAPER_CORRELATIONS[name][1][i][j]


def main(argv=None):
    arguments = parser(__doc__.split("\n\n")[0])
    arguments.add_argument("--grasps", type=int, help="grasps per 3D problem (default 1000; planar: 15,000)")
    arguments.add_argument("--report-only", action="store_true",
                           help="write the report from the finished cells, compute nothing")
    args = arguments.parse_args(argv)
    refuse_with_report_only(arguments, args, ("fresh",))
    count_3d = args.grasps or (40 if args.quick else 1000)
    count_planar = 60 if args.quick else 15_000
    variants = dict(list(VARIANTS.items())[:3]) if args.quick else VARIANTS
    json_path = args.out / "correlation_gaps.json"
    state = load_json(json_path, args.fresh, {"grasps_3d": count_3d, "grasps_planar": count_planar, "seed": args.seed})
    cells = state.setdefault("cells", {})
    for name in [] if args.report_only else GAPS:
        problem = go.load_problem(name)
        count = count_planar if problem.planar else count_3d
        grasps = draw_grasps(problem, count_planar if problem.planar else 15_000,
                             [args.seed, PROBLEMS.index(name)]).grasps[:count]
        fixed = {x: np.asarray(go.evaluate(x, grasps, problem.part.lengths)) for x in ("sdqm", "agp")}
        for label, (scale, rule) in variants.items():
            key = f"{name}/{label}"
            if key in cells:
                continue
            values = dict(fixed)
            c = centre(problem, grasps, rule)
            for x in WRENCH_MEASURES:
                values[x] = np.asarray(go.evaluate(x, grasps, torque_scale=scale, center=c))
            r = np.corrcoef(np.stack([values[x] for x in MEASURE_ORDER]))
            cells[key] = {"grasps": count, "r": np.round(r, 4).tolist()}
            save_json(json_path, state)
            print(f"{name:>8} {label}: " + ", ".join(
                f"{LABELS[a]}-{LABELS[b]} {r[MEASURE_ORDER.index(a), MEASURE_ORDER.index(b)]:.2f}"
                for a, b in GAPS[name]), flush=True)
    sections = []
    for name in GAPS:
        pairs = GAPS[name]
        rows = []
        done = [label for label in variants if f"{name}/{label}" in cells]
        if next(iter(variants)) not in done:
            sections.append(f"## {name}\n\nNot computed yet.\n")
            continue
        missing = len(variants) - len(done)
        for label in done:
            r = np.asarray(cells[f"{name}/{label}"]["r"])
            rows.append([label] + [f"{r[MEASURE_ORDER.index(a), MEASURE_ORDER.index(b)]:.2f}" for a, b in pairs])
        rows.append(["paper"] + [f"{paper_r(name, a, b):.2f}" for a, b in pairs])
        base = np.asarray(cells[f"{name}/{next(iter(variants))}"]["r"])
        closed = []
        for k, (a, b) in enumerate(pairs):
            i, j = MEASURE_ORDER.index(a), MEASURE_ORDER.index(b)
            gap = base[i, j] - paper_r(name, a, b)
            moves = [np.asarray(cells[f"{name}/{label}"]["r"])[i, j] - base[i, j] for label in done]
            best = min(moves, key=lambda move: abs(base[i, j] + move - paper_r(name, a, b)))
            closed.append(f"{LABELS[a]}-{LABELS[b]}: gap {gap:+.2f}, the best variant moves it by {best:+.2f} "
                          f"(the distance to the paper's value shrinks by {100 * (abs(gap) - abs(gap + best)) / abs(gap):.0f} %)" if gap else f"{LABELS[a]}-{LABELS[b]}: no gap")
        count = cells[f"{name}/{next(iter(variants))}"]["grasps"]
        sections.append(f"## {name} ({count:,} grasps)\n\n"
                        + (f"PARTIAL: {missing} of the {len(variants)} variants not computed yet "
                           "(rerun the script to finish them).\n\n" if missing else "")
                        + markdown_table(["variant"] + [f"{LABELS[a]}-{LABELS[b]}" for a, b in pairs], rows)
                        + "\n" + "; ".join(closed) + ".\n")
    text = ("# Correlation gaps against the paper: the torque form\n\n"
            f"Pearson r of the pairs that differ from the paper by more than 0.1, on the first grasps of "
            f"`compare_measures.py`'s samples (seed {args.seed}{', --quick run' if args.quick else ''}), "
            "recomputed with other torque lengths L and centres c of the wrench (f, (p - c) x f / L). "
            "SDQM and AGP do not depend on either.\n\n" + "\n".join(sections))
    atomic_write(args.out / "correlation_gaps.md", text)
    print(text)


if __name__ == "__main__":
    run_main(main)
