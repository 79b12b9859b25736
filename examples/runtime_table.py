"""Table 7 of the paper: time to score 300 random grasps with each measure.

For the sheet, the folded ellipse and the bowl (Fig. 7a, c, d) and 3, 5 and 7 clamps: draw 300
random clamp grasps at face centroids (``go.sample``) and time ``go.evaluate`` of SDQM, AGP,
LBW, VGW and MSV on that batch, repeated with fresh grasps (mean ± std). Printed beside the
paper's milliseconds (MATLAB, Intel i7-2620M), and each measure's ratio to SDQM measured in
the same run beside the paper's ratio. Also the best-of-300 SDQM synthesis time, sampling
included (one ``go.sample`` call; the issue's target is <= 1 ms).

Run: ``python examples/runtime_table.py [--quick] [--out DIR]``. Writes ``runtime_table.md``
and ``runtime_table.json`` (finished cells are reused on a rerun). Timings depend on the
machine and its load; the ratios measured in one run are the comparable numbers.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import (  # noqa: E402
    LABELS, atomic_write, load_json, load_note, markdown_table, parser, refuse_with_report_only,
    run_main, save_json,
)

PARTS = ("sheet", "ellipse", "bowl")
CLAMPS = (3, 5, 7)
#: The paper's column order.
MEASURES = ("sdqm", "agp", "lbw", "vgw", "msv")
#: Measures needing one Qhull call per grasp: fewer repeats.
HULL = ("lbw", "vgw")

#: Table 7 of the paper: mean and std of the runtime for 300 grasps, ms.
PAPER_MS = {
    ("sheet", 3): {"sdqm": (31.73, 1.66), "agp": (27.74, 2.34), "lbw": (24338, 144), "vgw": (1203, 71.9), "msv": (1537, 94.4)},
    ("sheet", 5): {"sdqm": (32.57, 4.3), "agp": (76.9, 4.2), "lbw": (65606, 3914), "vgw": (2865, 90.9), "msv": (1726, 91.2)},
    ("sheet", 7): {"sdqm": (34.19, 3.32), "agp": (81.68, 3.32), "lbw": (103790, 632), "vgw": (5027, 120), "msv": (1837, 78.3)},
    ("ellipse", 3): {"sdqm": (31.76, 2.3), "agp": (20.92, 2.12), "lbw": (20513, 1240), "vgw": (1007, 13.1), "msv": (1037, 89.2)},
    ("ellipse", 5): {"sdqm": (32.06, 2.46), "agp": (57.7, 3.21), "lbw": (51543, 631), "vgw": (2470, 47.3), "msv": (1167, 25.2)},
    ("ellipse", 7): {"sdqm": (32.5, 0.44), "agp": (58.64, 4.08), "lbw": (87709, 6150), "vgw": (4430, 64.6), "msv": (1291, 22.8)},
    ("bowl", 3): {"sdqm": (32.11, 3.6), "agp": (22.98, 2.8), "lbw": (18755, 291), "vgw": (1748, 27.6), "msv": (959, 48.28)},
    ("bowl", 5): {"sdqm": (32.24, 3.5), "agp": (54.86, 4.9), "lbw": (53450, 1641), "vgw": (4852, 19.26), "msv": (2467, 22.2)},
    ("bowl", 7): {"sdqm": (32.84, 3.7), "agp": (56.41, 4.1), "lbw": (90734, 361), "vgw": (8827, 39.2), "msv": (4516, 18.52)},
}


def time_cell(problem, n, m, repeats, seed) -> dict:
    """Evaluation times of every measure (ms) and the SDQM synthesis time, over ``repeats`` batches."""
    lengths = problem.part.lengths
    go.sample(problem, n, m=m, seed=seed)  # warm-up: caches of the part, first-call overheads
    times = {name: [] for name in MEASURES}
    synthesis = []
    for k in range(repeats["fast"]):
        start = time.perf_counter()
        result = go.sample(problem, n, m=m, seed=[seed, n, k])
        synthesis.append(1e3 * (time.perf_counter() - start))
        for name in MEASURES:
            if name in HULL and k >= repeats["hull"]:
                continue
            start = time.perf_counter()
            go.evaluate(name, result.grasps, lengths)
            times[name].append(1e3 * (time.perf_counter() - start))
    return {"ms": times, "synthesis_ms": synthesis}


def time_synthesis(problem, n, m, repeats, seed) -> dict:
    """The paper's Table 7 setting for every measure: one ``go.sample`` call that draws m grasps
    and scores them by that measure, keeping the best (generate and score), ms per call."""
    times = {}
    for name in MEASURES:
        go.sample(problem, n, m=5, measure=name, seed=seed)  # warm-up: the measure's per-part caches
        # the hull measures cost seconds per call: two calls give a mean and a spread
        count = min(2, repeats["hull"]) if name in HULL else repeats["fast"]
        times[name] = []
        for k in range(count):
            start = time.perf_counter()
            go.sample(problem, n, m=m, measure=name, seed=[seed, n, k])
            times[name].append(1e3 * (time.perf_counter() - start))
    return times


def _ms(mean, std=None) -> str:
    text = f"{mean:,.3g}" if mean < 100 else f"{mean:,.0f}"
    if std is None:
        return text
    return text + " ± " + (f"{std:,.2g}" if std < 100 else f"{std:,.0f}")


def main(argv=None):
    arguments = parser(__doc__.split("\n\n")[0])
    arguments.add_argument("--report-only", action="store_true",
                           help="write the tables from the finished cells, measure nothing")
    args = arguments.parse_args(argv)
    refuse_with_report_only(arguments, args, ("fresh",))
    quick = args.quick
    m = 20 if quick else 300
    clamps = (3, 5) if quick else CLAMPS
    repeats = {"fast": 3, "hull": 1} if quick else {"fast": 30, "hull": 3}
    out = args.out
    json_path = out / "runtime_table.json"
    settings = {"m": m, "repeats": repeats, "seed": args.seed}
    state = load_json(json_path, args.fresh, settings)
    cells = state.setdefault("cells", {})
    for part_name in PARTS:
        problem = go.load_problem(part_name)
        for n in clamps:
            key = f"{part_name}/{n}"
            if args.report_only:
                continue
            if key not in cells:
                cells[key] = time_cell(problem, n, m, repeats, args.seed)
                save_json(json_path, state)
            if "synthesis_all_ms" not in cells[key]:
                cells[key]["synthesis_all_ms"] = time_synthesis(problem, n, m, repeats, args.seed)
                cells[key]["synthesis_load"] = load_note()
                save_json(json_path, state)
            ms = cells[key]["ms"]
            print(f"{part_name:>8} {n} clamps: " + ", ".join(f"{LABELS[x]} {np.mean(ms[x]):.3g} ms" for x in MEASURES))

    time_rows, ratio_rows, synthesis_rows, whole_rows, whole_ratio_rows = [], [], [], [], []
    for part_name in PARTS:
        for n in clamps:
            cell, paper = cells[f"{part_name}/{n}"], PAPER_MS[part_name, n]
            ours = {x: np.asarray(cell["ms"][x]) for x in MEASURES}
            label = [part_name, n]
            time_rows.append(label + [f"{_ms(ours[x].mean(), ours[x].std())} ({_ms(*paper[x])})" for x in MEASURES])
            sdqm_mean = ours["sdqm"].mean()
            ratio_rows.append(label + [f"{ours[x].mean() / sdqm_mean:,.3g} ({paper[x][0] / paper['sdqm'][0]:,.3g})"
                                       for x in MEASURES[1:]])
            if "synthesis_all_ms" in cell:
                whole = {x: np.asarray(cell["synthesis_all_ms"][x]) for x in MEASURES}
                whole_rows.append(label + [f"{_ms(whole[x].mean(), whole[x].std())} ({_ms(*paper[x])})"
                                           for x in MEASURES])
                whole_ratio_rows.append(label + [
                    f"{whole[x].mean() / whole['sdqm'].mean():,.3g} ({paper[x][0] / paper['sdqm'][0]:,.3g})"
                    for x in MEASURES[1:]])
            else:
                whole_rows.append(label + [f"not measured yet ({_ms(*paper[x])})" for x in MEASURES])
                whole_ratio_rows.append(label + [f"– ({paper[x][0] / paper['sdqm'][0]:,.3g})" for x in MEASURES[1:]])
            synthesis = np.asarray(cell["synthesis_ms"])
            synthesis_rows.append(label + [_ms(synthesis.mean(), synthesis.std()), f"{np.median(synthesis):.3g}",
                                           _ms(*paper["sdqm"]), f"{paper['sdqm'][0] / synthesis.mean():,.0f}x"])
    headers = ["part", "clamps"] + [f"{LABELS[x]} ms: ours (paper)" for x in MEASURES]
    time_table = markdown_table(headers, time_rows)
    ratio_table = markdown_table(["part", "clamps"] + [f"{LABELS[x]} / SDQM: ours (paper)" for x in MEASURES[1:]],
                                 ratio_rows)
    synthesis_table = markdown_table(
        ["part", "clamps", "go.sample best-of-%d SDQM, ms (mean ± std)" % m, "median ms", "paper SDQM, ms",
         "speed-up"], synthesis_rows)
    header = (
        f"Evaluation of {m} random face-centroid clamp grasps (mu 0.5, 8 cone edges per jaw), "
        f"{repeats['fast']} batches for SDQM/AGP/MSV and {repeats['hull']} for LBW/VGW (one Qhull call per grasp), "
        f"seed {args.seed}; numpy/scipy on this machine vs the paper's MATLAB on an Intel i7-2620M. "
        "The paper's times are for its whole synthesis (generate and score 300 grasps); ours for "
        "`go.evaluate` on an already drawn batch, and the synthesis separately below.\n"
    )
    whole_table = markdown_table(headers, whole_rows)
    whole_ratio_table = markdown_table(
        ["part", "clamps"] + [f"{LABELS[x]} / SDQM: ours (paper)" for x in MEASURES[1:]], whole_ratio_rows)
    loads = [float(cells[f"{p}/{n}"]["synthesis_load"].split()[2]) for p in PARTS for n in clamps
             if "synthesis_load" in cells[f"{p}/{n}"]]
    load_text = (f"load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores" if loads
                 else "not measured yet")
    text = (
        "# Runtime of the measures (Table 7)\n\n" + header
        + "\n## The paper's setting: the whole synthesis, every measure\n\n"
        + f"One `go.sample(part, n, m={m}, measure=...)` call: draw {m} random grasps, score them by the "
        + f"measure, keep the best; mean ± std over {repeats['fast']} calls for SDQM/AGP/MSV and "
        + f"{min(2, repeats['hull'])} for LBW/VGW (ours) beside the paper's Table 7. "
        + "Measured in a later run than the evaluation tables below, while other jobs shared the machine "
        + f"({load_text}): absolute times are inflated by the load, ratios less so.\n\n"
        + whole_table + "\n### Ratio to SDQM, whole synthesis, same run\n\n" + whole_ratio_table
        + "\n## Evaluation only: milliseconds for a drawn batch\n\n" + time_table
        + "\n## Ratio to SDQM, measured in the same run\n\n" + ratio_table
        + "\n## Best-of-m SDQM synthesis, sampling included\n\n" + synthesis_table
    )
    atomic_write(out / "runtime_table.md", text)
    print("\n" + time_table + "\n" + ratio_table + "\n" + synthesis_table)
    print(f"wrote {out / 'runtime_table.md'}")


if __name__ == "__main__":
    run_main(main)
