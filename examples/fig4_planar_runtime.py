"""Fig. 4 of the paper: runtime of each measure on the planar object for 3, 4 and 5 fingers.

On the planar polygon (Section 4.2), draw force-closure grasps of 3, 4 and 5 point fingers
(``go.sample`` with the hull test, as ``compare_measures.py`` does) and time every measure
per grasp in two ways: one ``go.evaluate`` call per grasp (the paper's MATLAB loop, what its
"about 0.2 milliseconds" for SDQM measures) and one batched call over the whole sample
(the library's way; the fixed cost of a call is shared). Mean ± std over repeats.

The paper gives Fig. 4 as a bar chart; its text gives SDQM "relatively constant ... about
0.2 milliseconds" and AGP as the fastest in 2D. Those are the numbers set beside ours.

Run: ``python examples/fig4_planar_runtime.py [--quick] [--out DIR]``. Writes
``fig4_planar_runtime.md``, ``fig4_planar_runtime.png`` and ``fig4_planar_runtime.json``
(finished cells are reused on a rerun).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import (  # noqa: E402
    load_range, median_us,
    LABELS, MEASURE_ORDER, atomic_write, load_json, load_note, markdown_table, parser, pyplot, save_figure,
    save_json, time_per_grasp,
)
from compare_measures import ForceClosure  # noqa: E402

FINGERS = (3, 4, 5)
#: Section 4.2: SDQM about 0.2 ms per grasp for 3-5 fingers; AGP the fastest in the planar case.
PAPER_SDQM_MS = 0.2


def time_fingers(problem, n, m, repeats, seed, single) -> dict:
    result = go.sample(problem, n, m=m, seed=[seed, n], constraints=ForceClosure())
    grasps = result.grasps
    go.evaluate("sdqm", grasps[:2], problem.part.lengths)  # warm-up
    counts = {name: len(grasps) for name in MEASURE_ORDER}
    singles = {name: single for name in MEASURE_ORDER}
    cell = time_per_grasp(grasps, problem.part.lengths, MEASURE_ORDER, counts, singles, repeats)
    cell["grasps"] = len(grasps)
    return cell


def main(argv=None):
    args = parser(__doc__.split("\n\n")[0]).parse_args(argv)
    m, repeats, single = (30, 2, 10) if args.quick else (300, 5, 100)
    settings = {"m": m, "repeats": repeats, "single": single, "seed": args.seed}
    json_path = args.out / "fig4_planar_runtime.json"
    state = load_json(json_path, args.fresh, settings)
    cells = state.setdefault("cells", {})
    problem = go.load_problem("planar")
    for n in FINGERS:
        if str(n) not in cells:
            cells[str(n)] = time_fingers(problem, n, m, repeats, args.seed, single)
            cells[str(n)]["load"] = load_note()
            save_json(json_path, state)
    rows = []
    for name in MEASURE_ORDER:
        rows.append([LABELS[name]]
                    + [median_us(cells[str(n)][name]["single_us"]) for n in FINGERS]
                    + [median_us(cells[str(n)][name]["batched_us"]) for n in FINGERS])
    headers = (["measure"] + [f"{n} fingers: one call per grasp, µs" for n in FINGERS]
               + [f"{n} fingers: batched, µs per grasp" for n in FINGERS])
    loads = sorted({cells[str(n)]["load"] for n in FINGERS})
    text = (
        "# Runtime on the planar object (Fig. 4)\n\n"
        f"{problem.description}. Force-closure grasps of 3, 4 and 5 point fingers "
        f"({m} per finger count{', --quick run' if args.quick else ''}), seed {args.seed}; every measure timed "
        f"one `go.evaluate` call per grasp ({single} grasps) and batched over the {m}, {repeats} repeats "
        f"(median of the per-grasp time, fastest repeat in brackets). Machine: {load_range(loads)}. "
        f"The paper (MATLAB, Intel i7-2620M): SDQM about {PAPER_SDQM_MS} ms = {1e3 * PAPER_SDQM_MS:.0f} µs per grasp "
        "for 3-5 fingers, AGP the fastest, the others growing with the fingers.\n\n"
        + markdown_table(headers, rows)
    )
    atomic_write(args.out / "fig4_planar_runtime.md", text)
    print(text)
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(11.5, 3.6), sharey=True)
    width = 0.15
    for ax, mode, title in zip(axes, ("single_us", "batched_us"), ("one call per grasp", "batched")):
        for k, name in enumerate(MEASURE_ORDER):
            medians = [np.median(cells[str(n)][name][mode]) for n in FINGERS]
            spread = [np.std(cells[str(n)][name][mode], ddof=1) for n in FINGERS]
            ax.bar(np.arange(len(FINGERS)) + (k - 2) * width, medians, width, yerr=spread, capsize=2,
                   error_kw={"linewidth": 0.8}, label=LABELS[name])
        ax.axhline(1e3 * PAPER_SDQM_MS, color="0.4", linestyle="--", linewidth=1, label="paper SDQM ~200 µs")
        ax.set_xticks(np.arange(len(FINGERS)), [f"{n} fingers" for n in FINGERS])
        ax.set_yscale("log")
        ax.set_title(f"Fig. 4, ours: {title}", fontsize=10)
    axes[0].set_ylabel("µs per grasp (median of repeats, bar: SD)")
    axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    figure.tight_layout()
    save_figure(figure, args.out / "fig4_planar_runtime.png")
    print(f"wrote {args.out / 'fig4_planar_runtime.md'}")


if __name__ == "__main__":
    main()
