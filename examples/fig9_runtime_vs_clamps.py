"""Fig. 9 of the paper: runtime per grasp of each measure against the number of clamps.

On the simple sheet (Fig. 7a), draw random clamp grasps at face centroids for 3 to 8 clamps
and time every measure per grasp: one ``go.evaluate`` call per grasp (the paper's MATLAB
loop; its SDQM is "relatively constant at about 121 micro-seconds" and AGP, faster at 3
clamps, "ascends over the SDQM" from 4 clamps on) and one batched call (the library's way).
Median over repeats, the fastest repeat in brackets.

Run: ``python examples/fig9_runtime_vs_clamps.py [--quick] [--out DIR]``. Writes
``fig9_runtime_vs_clamps.md``, ``.png`` and ``.json`` (finished cells are reused).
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

CLAMPS = (3, 4, 5, 6, 7, 8)
HULL = ("lbw", "vgw")
#: Section 5.2: SDQM about 121 µs per grasp whatever the number of clamps.
PAPER_SDQM_US = 121.0


def main(argv=None):
    args = parser(__doc__.split("\n\n")[0]).parse_args(argv)
    clamps = (3, 4, 5) if args.quick else CLAMPS
    if args.quick:
        batch = {"fast": 30, "hull": 5}
        single = {"fast": 10, "hull": 3}
        repeats = 2
    else:
        batch = {"fast": 300, "hull": 30}
        single = {"fast": 100, "hull": 10}
        repeats = 5
    settings = {"batch": batch, "single": single, "repeats": repeats, "seed": args.seed}
    json_path = args.out / "fig9_runtime_vs_clamps.json"
    state = load_json(json_path, args.fresh, settings)
    cells = state.setdefault("cells", {})
    problem = go.load_problem("sheet")
    lengths = problem.part.lengths
    for n in clamps:
        if str(n) in cells:
            continue
        grasps = go.sample(problem, n, m=batch["fast"], seed=[args.seed, n]).grasps
        go.evaluate("sdqm", grasps[:2], lengths)  # warm-up
        kind = {name: "hull" if name in HULL else "fast" for name in MEASURE_ORDER}
        cells[str(n)] = time_per_grasp(grasps, lengths, MEASURE_ORDER, {x: batch[kind[x]] for x in kind},
                                       {x: single[kind[x]] for x in kind}, repeats)
        cells[str(n)]["load"] = load_note()
        save_json(json_path, state)
        print(f"{n} clamps: " + ", ".join(f"{LABELS[x]} {np.median(cells[str(n)][x]['single_us']):.3g} µs"
                                          for x in MEASURE_ORDER), flush=True)
    headers = ["measure"] + [f"{n} clamps" for n in clamps]
    single_rows = [[LABELS[x]] + [median_us(cells[str(n)][x]["single_us"]) for n in clamps] for x in MEASURE_ORDER]
    batched_rows = [[LABELS[x]] + [median_us(cells[str(n)][x]["batched_us"]) for n in clamps] for x in MEASURE_ORDER]
    crossing = [n for n in clamps
                if np.median(cells[str(n)]["agp"]["single_us"]) > np.median(cells[str(n)]["sdqm"]["single_us"])]
    loads = sorted({cells[str(n)]["load"] for n in clamps})
    text = (
        "# Runtime per grasp against the number of clamps (Fig. 9)\n\n"
        f"{problem.description}; measured: PCA box {lengths[0]:.3g} m x {lengths[1]:.3g} m, "
        f"{len(problem.part.mesh.faces)} faces. Random clamp grasps at face centroids, seed {args.seed}"
        f"{' (--quick run)' if args.quick else ''}. One call per grasp: {single['fast']} grasps "
        f"({single['hull']} for LBW/VGW); batched: {batch['fast']} grasps per call ({batch['hull']} for LBW/VGW); "
        f"{repeats} repeats. Machine: {load_range(loads)}. The paper (MATLAB, i7-2620M): SDQM flat at about "
        f"{PAPER_SDQM_US:.0f} µs; AGP below SDQM at 3 clamps and above it from 4 clamps on; LBW, VGW, MSV "
        "high and growing.\n\n"
        "## One `go.evaluate` call per grasp (the paper's setting), µs per grasp\n\n"
        + markdown_table(headers, single_rows)
        + "\n## Batched over the sample, µs per grasp\n\n"
        + markdown_table(headers, batched_rows)
        + "\nAGP slower than SDQM (one call per grasp, medians) at: "
        + (", ".join(f"{n} clamps" for n in crossing) or "no clamp count") + ".\n"
    )
    atomic_write(args.out / "fig9_runtime_vs_clamps.md", text)
    print(text)
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(11.5, 3.8), sharey=True)
    for ax, mode, title in zip(axes, ("single_us", "batched_us"), ("one call per grasp", "batched")):
        for name in MEASURE_ORDER:
            ax.errorbar(clamps, [np.median(cells[str(n)][name][mode]) for n in clamps],
                        yerr=[np.std(cells[str(n)][name][mode], ddof=1) for n in clamps], marker="o", capsize=2,
                        label=LABELS[name])
        ax.axhline(PAPER_SDQM_US, color="0.4", linestyle="--", linewidth=1, label="paper SDQM ~121 µs")
        ax.set(xlabel="clamps", yscale="log", title=f"Fig. 9, ours: {title}")
    axes[0].set_ylabel("µs per grasp (median of repeats, bar: SD)")
    axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    figure.tight_layout()
    save_figure(figure, args.out / "fig9_runtime_vs_clamps.png")
    print(f"wrote {args.out / 'fig9_runtime_vs_clamps.md'}")


if __name__ == "__main__":
    main()
