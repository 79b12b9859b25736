"""Fig. 14 of the paper: how many random grasps does a best-of-m SDQM search need?

On the folded ellipse (Fig. 7c, problem ``ellipse``), for 3 and 5 clamps and each m in
10, 30, 70, 100, 300, 1000, 3000: 300 trials, each drawing m random grasps of distinct face
centroids and keeping the best SDQM. Reported: the mean and standard deviation over the
trials of that best, as a fraction of the exhaustive optimum over every 3-face combination
(3 clamps; ``go.exhaustive``) or of the best grasp seen in the whole study (5 clamps, where
C(800, 5) = 2.7e12 combinations cannot be enumerated). Also the time of one ``go.sample``
call for each m (synthesis including sampling).

The paper's claims: the best reaches the average with low variance at m = 300 (a plateau),
and m = 70 gives 77-84 % of the best grasp quality.

Run: ``python examples/best_of_m.py [--quick] [--out DIR]``. Writes ``best_of_m.md``,
``best_of_m.png`` and ``best_of_m.json`` (finished cells are reused on a rerun).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import Stopwatch, load_json, markdown_table, parser, pyplot, save_figure, save_json, atomic_write  # noqa: E402

M_VALUES = (10, 30, 70, 100, 300, 1000, 3000)
CLAMPS = (3, 5)
PAPER_CLAIMS = {
    70: "77-84 % of the best",
    300: "plateau: reaches the average with low variance",
}
#: Grasps scored per batch (bounds memory at m = 3000 x 300 trials).
BATCH = 200_000



def _against_m(axes, ylabel, title):
    """A panel of Fig. 14: m on a log axis, the grid and the legend."""
    axes.set_xscale("log")
    axes.set_xlabel("m, random grasps per trial")
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(loc="lower right", fontsize=7)

def distinct_rows(rng, n_candidates, n, count) -> np.ndarray:
    """``count`` rows of ``n`` distinct indices in ``range(n_candidates)``, uniform over ordered draws."""
    rows = np.empty((0, n), dtype=np.int64)
    while len(rows) < count:
        draw = rng.integers(0, n_candidates, size=(int(1.1 * (count - len(rows))) + 16, n))
        ordered = np.sort(draw, axis=1)
        rows = np.concatenate([rows, draw[np.all(ordered[:, 1:] != ordered[:, :-1], axis=1)]])
    return rows[:count]


def best_of_m(points, lengths, n, m, trials, rng) -> np.ndarray:
    """Best SDQM of each of ``trials`` independent draws of m grasps, in batches."""
    best = np.empty(trials)
    per_batch = max(1, BATCH // m)
    for lo in range(0, trials, per_batch):
        k = min(per_batch, trials - lo)
        rows = distinct_rows(rng, len(points), n, k * m)
        best[lo : lo + k] = go.sdqm(points[rows], lengths).reshape(k, m).max(axis=1)
    return best


def sample_time_ms(part, candidates, n, m, repeat) -> float:
    """Mean wall time of one best-of-m ``go.sample`` call (sampling included), ms."""
    if candidates is not None:
        return float("nan")  # go.sample draws from all faces; the quick run uses a subset
    go.sample(part, n, m=m, seed=0)  # warm-up
    times = []
    for seed in range(repeat):
        start = time.perf_counter()
        go.sample(part, n, m=m, seed=seed + 1)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.mean(times))


def _ms(value) -> str:
    return "–" if value is None or np.isnan(value) else f"{value:.2f}"


def main(argv=None):
    args = parser(__doc__.split("\n\n")[0]).parse_args(argv)
    quick = args.quick
    trials = 40 if quick else 300
    m_values = M_VALUES[:5] if quick else M_VALUES
    out = args.out
    json_path = out / "best_of_m.json"
    settings = {"trials": trials, "quick": quick, "seed": args.seed}
    state = load_json(json_path, args.fresh, settings)

    problem = go.load_problem("ellipse")
    part = problem.part
    n_faces = len(part.mesh.faces)
    # --quick: a fixed random subset of 120 faces, so that the 3-clamp enumeration takes a second
    subset = np.sort(np.random.default_rng(args.seed).choice(n_faces, 120, replace=False)) if quick else None
    centroids = part.face_centroids if subset is None else part.face_centroids[subset]
    lengths = part.lengths
    print(f"ellipse: {n_faces} faces, lengths {np.round(lengths, 3)} m; candidates: {len(centroids)}; "
          f"{trials} trials per m")

    if "exhaustive" not in state:
        with Stopwatch() as clock:
            optimum = go.exhaustive(part, 3, "sdqm", candidates="faces" if subset is None else subset, top_k=1)
        state["exhaustive"] = {"quality": optimum.quality, "combinations": optimum.evaluated,
                               "seconds": clock.seconds, "faces": optimum.grasp.faces.tolist()}
        save_json(json_path, state)
    exhaustive = state["exhaustive"]
    print(f"exhaustive 3-clamp optimum: SDQM {exhaustive['quality']:.4f} over {exhaustive['combinations']:,} "
          f"combinations in {exhaustive['seconds']:.1f} s")

    cells = state.setdefault("cells", {})
    for n in CLAMPS:
        for m in m_values:
            key = f"{n}/{m}"
            if key in cells:
                continue
            rng = np.random.default_rng([args.seed, n, m])
            with Stopwatch() as clock:
                best = best_of_m(centroids, lengths, n, m, trials, rng)
            cells[key] = {"best": best.tolist(), "seconds": clock.seconds,
                          "sample_ms": sample_time_ms(part, subset, n, m, 5 if quick else 30)}
            save_json(json_path, state)
            print(f"  {n} clamps, m = {m:>4}: mean best SDQM {best.mean():.4f} ({clock.seconds:.2f} s)")

    reference = {3: exhaustive["quality"],
                 5: max(max(cells[f"5/{m}"]["best"]) for m in m_values)}
    state["reference"] = {str(n): value for n, value in reference.items()}
    save_json(json_path, state)

    rows, fractions = [], {}
    # the paper's own reading of "the best": the average best at m = 300, where it says the
    # curve reaches its plateau (it had no exhaustive optimum)
    plateau = {n: float(np.mean(cells[f"{n}/300"]["best"])) for n in CLAMPS}
    state["plateau"] = {str(n): value for n, value in plateau.items()}
    save_json(json_path, state)
    plateau_rows = []
    for m in m_values:
        row = [m]
        plateau_row = [m]
        for n in CLAMPS:
            best = np.asarray(cells[f"{n}/{m}"]["best"])
            fraction = best / reference[n]
            fractions[n, m] = fraction
            row += [f"{100 * fraction.mean():.1f} ± {100 * fraction.std():.1f}", f"{100 * fraction.min():.1f}",
                    _ms(cells[f"{n}/{m}"]["sample_ms"])]
            of_plateau = best / plateau[n]
            plateau_row += [f"{best.mean():.4f} ± {best.std():.4f}",
                            f"{100 * of_plateau.mean():.1f} ± {100 * of_plateau.std():.1f}"]
        row.append(PAPER_CLAIMS.get(m, ""))
        plateau_row.append(PAPER_CLAIMS.get(m, ""))
        rows.append(row)
        plateau_rows.append(plateau_row)
    headers = ["m", "3 clamps: % of optimum (mean ± std)", "3: worst trial %", "3: go.sample ms",
               "5 clamps: % of best seen (mean ± std)", "5: worst trial %", "5: go.sample ms", "paper (Fig. 14, Sec. 5.4)"]
    table = markdown_table(headers, rows)
    plateau_table = markdown_table(
        ["m", "3 clamps: best SDQM (mean ± std)", "3: % of the mean best at m = 300",
         "5 clamps: best SDQM (mean ± std)", "5: % of the mean best at m = 300", "paper (Fig. 14, Sec. 5.4)"],
        plateau_rows)
    notes = (
        f"Folded ellipse, {n_faces} faces, {len(centroids)} candidate face centroids, {trials} trials per m, "
        f"seed {args.seed}. 3-clamp reference: exhaustive optimum SDQM {reference[3]:.4f} over "
        f"{exhaustive['combinations']:,} combinations ({exhaustive['seconds']:.1f} s). 5-clamp reference: best "
        f"SDQM seen in the study, {reference[5]:.4f}. go.sample ms: one best-of-m call, sampling included, "
        "mean of repeated calls (blank in --quick runs, which sample a face subset).\n"
    )
    setup = (
        f"Setup: for every m, {trials} independent trials, each drawing m grasps afresh (so the "
        "trials of one m share nothing and the spread over them is the spread of a best-of-m search). "
        "The paper \"performed 300 grasp search trials and in each trial we generated m random grasps ... "
        "in each trial we increased m\", which can also be read as one trial per m on a rising m; it does "
        "not say which, nor what \"the best\" of its 77-84 % is. Two readings of that fraction follow.\n"
    )
    text = (
        "# Best of m random grasps (Fig. 14)\n\n" + notes + "\n" + setup
        + "\n## Reading 1: fraction of the optimum (3 clamps: exhaustive; 5 clamps: best seen)\n\n" + table
        + "\n## Reading 2: fraction of the mean best at m = 300 (the paper's plateau)\n\n"
        + f"Mean best at m = 300: {plateau[3]:.4f} (3 clamps), {plateau[5]:.4f} (5 clamps).\n\n" + plateau_table
    )
    atomic_write(out / "best_of_m.md", text)
    print("\n" + table + "\n" + plateau_table)

    plt = pyplot()
    figure, (values_axes, axes) = plt.subplots(1, 2, figsize=(11.5, 4.2))
    for n, marker in zip(CLAMPS, "os"):
        best = [np.asarray(cells[f"{n}/{m}"]["best"]) for m in m_values]
        values_axes.errorbar(m_values, [b.mean() for b in best], yerr=[b.std() for b in best], marker=marker,
                             capsize=3, label=f"{n} clamps: best SDQM of a trial")
        values_axes.axhline(reference[n], color=f"C{CLAMPS.index(n)}", linestyle="--", linewidth=1,
                            label=f"{n} clamps: {'exhaustive optimum' if n == 3 else 'best seen'} {reference[n]:.3f}")
    _against_m(values_axes, "SDQM (the paper's axis)", "SDQM value (mean ± std over the trials)")
    for n, marker in zip(CLAMPS, "os"):
        mean = np.array([100 * fractions[n, m].mean() for m in m_values])
        std = np.array([100 * fractions[n, m].std() for m in m_values])
        label = f"{n} clamps (% of {'exhaustive optimum' if n == 3 else 'best seen'})"
        axes.errorbar(m_values, mean, yerr=std, marker=marker, capsize=3, label=label)
    axes.axvline(70, color="grey", linestyle=":", linewidth=1)
    axes.axvline(300, color="grey", linestyle="--", linewidth=1)
    axes.axhspan(77, 84, color="tab:green", alpha=0.12, label="paper: m = 70 gives 77-84 %")
    _against_m(axes, "best SDQM of a trial [%]", "Percentage of the reference")
    figure.suptitle(f"Best of m on the folded ellipse ({trials} trials per m)")
    save_figure(figure, out / "best_of_m.png")
    print(f"wrote {out / 'best_of_m.md'}, {out / 'best_of_m.png'}")


if __name__ == "__main__":
    main()
