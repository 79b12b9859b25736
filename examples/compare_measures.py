"""Tables 1-6 and Figs. 2, 3, 8, 10 of the paper: the measures compared on random grasps.

For each problem, 15,000 random 3-contact grasps are drawn with ``go.sample`` and scored with
SDQM, AGP, MSV, LBW and VGW:

* ``planar`` (Section 4.2, Fig. 2a): 3 point fingers on the polygon's 345 non-corner boundary
  points, drawn until 15,000 are force closure (``go.is_force_closure``, hull test), as the
  paper does. Table 1 (the best grasp of each criterion, scored by all), Table 2 (Pearson
  correlations), Fig. 2 (the best grasps), Fig. 3 (SDQM against the others).
* ``sheet`` (Section 5.2, Fig. 7a): 3 clamps at face centroids. Table 3, Table 4, Figs. 8, 10.
* ``ellipse`` and ``tube`` (Figs. 7c, 7e): Tables 5 and 6 (and the same best-grasp tables and
  figures, which the paper does not show).

Every table is printed with the paper's numbers beside ours. LBW and VGW cost one Qhull call
per grasp; the script reports the time per grasp of every measure. Scores are computed in
chunks and cached (``--cache``), so an interrupted run resumes.

Run: ``python examples/compare_measures.py [--quick] [--out DIR] [--problems planar sheet ...]``.
Writes ``compare_<problem>.md``, ``compare_<problem>_best.png``, ``compare_<problem>_scatter.png``
and ``compare_measures.json``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import graspopt as go  # noqa: E402
from _common import (  # noqa: E402
    LABELS,
    MEASURE_ORDER,
    atomic_write,
    draw_part,
    load_json,
    markdown_table,
    parser,
    pyplot,
    save_figure,
    save_json,
)

PROBLEMS = ("planar", "sheet", "ellipse", "tube")
#: Grasps scored per chunk (and per cache save).
CHUNK = 500

#: The paper's Pearson correlations (upper triangles, order SDQM, AGP, MSV, LBW, VGW).
PAPER_CORRELATIONS = {
    "planar": ("Table 2", [[1.00, 0.86, 0.55, 0.36, 0.78], [None, 1.00, 0.38, 0.30, 0.71],
                           [None, None, 1.00, 0.21, 0.53], [None, None, None, 1.00, 0.40]]),
    "sheet": ("Table 4", [[1.00, 0.91, 0.72, 0.74, 0.86], [None, 1.00, 0.86, 0.88, 0.95],
                          [None, None, 1.00, 0.94, 0.86], [None, None, None, 1.00, 0.85]]),
    "ellipse": ("Table 5", [[1.00, 0.92, 0.60, 0.67, 0.86], [None, 1.00, 0.78, 0.82, 0.95],
                            [None, None, 1.00, 0.95, 0.88], [None, None, None, 1.00, 0.90]]),
    "tube": ("Table 6", [[1.00, 0.93, 0.57, 0.62, 0.89], [None, 1.00, 0.67, 0.73, 0.90],
                         [None, None, 1.00, 0.94, 0.51], [None, None, None, 1.00, 0.54]]),
}

#: The paper's best-grasp tables: column label, the criteria whose best it is, and the values.
PAPER_BEST = {
    "planar": ("Table 1 / Fig. 2", [
        ("2b", ("sdqm",), {"sdqm": 0.780, "lbw": 0.233, "msv": 1.217, "vgw": 28.056, "agp": 609.3}),
        ("2c", ("lbw",), {"sdqm": 0.583, "lbw": 0.652, "msv": 1.550, "vgw": 24.118, "agp": 318.8}),
        ("2d", ("msv",), {"sdqm": 0.594, "lbw": 0.540, "msv": 1.625, "vgw": 24.289, "agp": 311.6}),
        ("2e", ("vgw",), {"sdqm": 0.754, "lbw": 0.342, "msv": 1.115, "vgw": 30.946, "agp": 575.6}),
        ("2f", ("agp",), {"sdqm": 0.780, "lbw": 0.233, "msv": 1.217, "vgw": 28.056, "agp": 609.3}),
    ]),
    "sheet": ("Table 3 / Fig. 8", [
        ("8a", ("lbw", "vgw"), {"sdqm": 0.498, "lbw": 0.065, "msv": 0.225, "vgw": 0.0018, "agp": 0.023}),
        ("8b", ("sdqm", "agp"), {"sdqm": 0.521, "lbw": 0.059, "msv": 0.218, "vgw": 0.0015, "agp": 0.025}),
        ("8c", ("msv",), {"sdqm": 0.465, "lbw": 0.057, "msv": 0.257, "vgw": 0.0017, "agp": 0.019}),
    ]),
}

#: Row label of SDQM under the "half-edges" reading of eq. 20 (2x the "edges" value).
HALF_EDGES_LABEL = "SDQM, half-edges reading (2 x SDQM)"

COLORS = {"sdqm": "tab:blue", "agp": "tab:orange", "msv": "tab:green", "lbw": "tab:red", "vgw": "tab:purple"}


class ForceClosure:
    """Constraint object for ``go.sample``: keep force-closure grasps only (Theorem 1, hull test)."""

    def feasible(self, part, grasps):
        return np.atleast_1d(go.is_force_closure(grasps, method="hull"))


def draw_grasps(problem, count, seed):
    """``count`` random 3-contact grasps; force-closure ones only for the planar problem."""
    constraints = ForceClosure() if problem.planar else None
    return go.sample(problem, 3, m=count, seed=seed, constraints=constraints)


def score(problem, grasps, cache_path):
    """Every measure on every grasp, chunked and cached; returns values and seconds per measure."""
    count = len(grasps)
    cached = dict(np.load(cache_path)) if cache_path.exists() else {}
    values = {x: cached.get(x, np.full(count, np.nan)) for x in MEASURE_ORDER}
    seconds = {x: float(cached.get(f"{x}_seconds", 0.0)) for x in MEASURE_ORDER}
    lengths = problem.part.lengths
    for name in MEASURE_ORDER:
        todo = np.flatnonzero(np.isnan(values[name]))
        for lo in range(0, len(todo), CHUNK if name in ("lbw", "vgw") else count):
            index = todo[lo : lo + (CHUNK if name in ("lbw", "vgw") else count)]
            start = time.perf_counter()
            values[name][index] = go.evaluate(name, grasps[index], lengths)
            seconds[name] += time.perf_counter() - start
            cache_path.parent.mkdir(parents=True, exist_ok=True)
            arrays = {**values, **{f"{x}_seconds": np.array(seconds[x]) for x in MEASURE_ORDER}}
            with tempfile.NamedTemporaryFile(dir=cache_path.parent, suffix=".npz", delete=False) as stream:
                np.savez(stream, **arrays)
            Path(stream.name).replace(cache_path)
            if name in ("lbw", "vgw"):
                done = count - np.isnan(values[name]).sum()
                print(f"    {LABELS[name]}: {done}/{count} grasps, {seconds[name]:.0f} s", flush=True)
    return values, seconds


def correlation_table(correlations, paper):
    rows = []
    for i, a in enumerate(MEASURE_ORDER):
        row = [LABELS[a]]
        for j in range(len(MEASURE_ORDER)):
            if j < i:
                row.append("")
                continue
            theirs = paper[i][j] if paper is not None and i < len(paper) else None
            if theirs is None and i == j == len(MEASURE_ORDER) - 1:
                theirs = 1.0 if paper is not None else None
            row.append(f"{correlations[i, j]:.2f}" + ("" if theirs is None else f" ({theirs:.2f})"))
        rows.append(row)
    return markdown_table([""] + [LABELS[x] for x in MEASURE_ORDER], rows)


def _value(x) -> str:
    return f"{x:.4g}"


def best_table(values, best_index, paper):
    """Rows: measures; columns: the best grasp of each criterion, merged where they coincide."""
    groups = {}
    for name in MEASURE_ORDER:
        groups.setdefault(int(best_index[name]), []).append(name)
    columns = list(groups.items())
    headers = ["quality of grasp"] + ["best by " + " = ".join(LABELS[x] for x in names) for _, names in columns]
    rows = []
    for name in MEASURE_ORDER:
        rows.append([LABELS[name]] + [_value(values[name][index]) for index, _ in columns])
        if name == "sdqm":
            # the other reading of eq. 20: each deviation over *half* its box edge, exactly twice
            # the "edges" value (computed here as 2x; go.sdqm(normalize=...) is on its own branch)
            rows.append([HALF_EDGES_LABEL] + [_value(2.0 * values[name][index]) for index, _ in columns])
    ours = markdown_table(headers, rows)
    if paper is None:
        return ours, columns
    label, paper_columns = paper
    paper_headers = ["quality of grasp"] + [f"Fig. {c} (best by {' = '.join(LABELS[x] for x in names)})"
                                            for c, names, _ in paper_columns]
    paper_rows = [[LABELS[name]] + [_value(v[name]) for _, _, v in paper_columns] for name in MEASURE_ORDER]
    return ours + f"\nThe paper ({label}):\n\n" + markdown_table(paper_headers, paper_rows), columns


def plot_best(problem, grasps, columns, path, title):
    plt = pyplot()
    count = len(columns)
    if problem.planar:
        part = problem.part
        figure, axes = plt.subplots(1, count, figsize=(3.0 * count, 2.8), squeeze=False)
        for ax, (index, names) in zip(axes[0], columns):
            outline = np.vstack([part.outline, part.outline[:1]])
            ax.plot(*outline.T, color="0.3", linewidth=1)
            ax.scatter(*part.points[part.corner].T, s=8, color="0.6", marker="x")
            points, normals = grasps.points[index], grasps.normals[index]
            ax.fill(*points.T, color=COLORS[names[0]], alpha=0.15)
            ax.quiver(*points.T, *normals.T, color=COLORS[names[0]], scale=12, width=0.012)
            ax.scatter(*points.T, color=COLORS[names[0]], s=30, edgecolor="black", zorder=3)
            ax.set_title("best by " + " = ".join(LABELS[x] for x in names), fontsize=9)
            ax.set_aspect("equal")
            ax.set_axis_off()
    else:
        figure = plt.figure(figsize=(3.2 * count, 3.2))
        for k, (index, names) in enumerate(columns):
            ax = figure.add_subplot(1, count, k + 1, projection="3d")
            draw_part(ax, problem.part, [grasps.points[index]], colors=[COLORS[names[0]]])
            ax.set_title("best by " + " = ".join(LABELS[x] for x in names), fontsize=9)
    figure.suptitle(title, fontsize=10)
    save_figure(figure, path)


def plot_scatter(values, correlations, path, title):
    plt = pyplot()
    others = MEASURE_ORDER[1:]
    figure, axes = plt.subplots(1, len(others), figsize=(3.0 * len(others), 2.9))
    for ax, (j, name) in zip(axes, enumerate(others, start=1)):
        ax.scatter(values["sdqm"], values[name], s=1, alpha=0.25, color=COLORS[name], rasterized=True, linewidths=0)
        ax.set_xlabel("SDQM")
        ax.set_ylabel(LABELS[name])
        ax.set_title(f"r = {correlations[0, j]:.2f}", fontsize=9)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    save_figure(figure, path)


def run_problem(name, count, args, cache_dir, state):
    problem = go.load_problem(name)
    print(f"{name}: {problem.description}")
    start = time.perf_counter()
    result = draw_grasps(problem, count, [args.seed, PROBLEMS.index(name)])
    draw_seconds = time.perf_counter() - start
    grasps = result.grasps
    if len(grasps) < count:
        raise RuntimeError(f"{name}: only {len(grasps)} grasps drawn: {result.message}")
    tag = "quick" if args.quick else "full"
    values, seconds = score(problem, grasps, cache_dir / f"{name}_{tag}_{count}_seed{args.seed}.npz")
    matrix = np.stack([values[x] for x in MEASURE_ORDER])
    correlations = np.corrcoef(matrix)
    best_index = {x: int(np.argmax(values[x])) for x in MEASURE_ORDER}
    closure_note = ""
    if problem.planar:
        closure_note = (f"{count:,} force-closure grasps (hull test) out of {result.drawn:,} drawn "
                        f"({100 * result.acceptance:.1f} % accepted). ")
    else:
        theorem = np.asarray(go.is_force_closure(grasps))
        closure_note = (f"Theorem 3 (three non-collinear clamps) makes {theorem.sum():,} of the {count:,} grasps "
                        f"force closure; the wrench hull (LBW > 0) agrees for {(values['lbw'] > 0).sum():,}. ")
    timing = ", ".join(f"{LABELS[x]} {1e3 * seconds[x] / count:.3g} ms" for x in MEASURE_ORDER)
    paper_label, paper_matrix = PAPER_CORRELATIONS[name]
    correlation_md = correlation_table(correlations, paper_matrix)
    best_md, columns = best_table(values, best_index, PAPER_BEST.get(name))
    kind = "3 point fingers" if problem.planar else "3 clamps at face centroids"
    lengths = problem.part.lengths
    if problem.planar:
        measured = (f"Measured: {len(problem.part.points)} boundary points, PCA box "
                    f"{lengths[0]:.3g} x {lengths[1]:.3g}. ")
    else:
        measured = (f"Measured: PCA box {' x '.join(f'{b:.3g}' for b in lengths)} m, "
                    f"{len(problem.part.mesh.faces)} faces. ")
    text = (
        f"# Measures compared on `{name}` ({paper_label})\n\n{problem.description}. {measured}{count:,} random grasps of "
        f"{kind}, seed {args.seed}{' (--quick run)' if args.quick else ''}. {closure_note}"
        f"Drawing took {draw_seconds:.2f} s; scoring per grasp: {timing}.\n\n"
        f"## Pearson correlation, ours (paper's {paper_label})\n\n{correlation_md}\n"
        f"## The best grasp of each criterion, scored by every measure\n\n"
        "SDQM is shown under both readings of eq. 20: each principal deviation over its box edge "
        "(\"edges\", `go.sdqm` today) and over half of it (\"half-edges\", exactly twice the value; "
        "computed here as 2 x SDQM).\n\n"
        f"{best_md}"
    )
    atomic_write(args.out / f"compare_{name}.md", text)
    print(text)
    plot_best(problem, grasps, columns, args.out / f"compare_{name}_best.png",
              f"{name}: best of {count:,} random grasps by each criterion")
    plot_scatter(values, correlations, args.out / f"compare_{name}_scatter.png",
                 f"{name}: {count:,} random grasps")
    state[name] = {
        "grasps": count,
        "drawn": result.drawn,
        "correlations": np.round(correlations, 4).tolist(),
        "best": {x: {"index": best_index[x], "values": {y: float(values[y][best_index[x]]) for y in MEASURE_ORDER}}
                 for x in MEASURE_ORDER},
        "ms_per_grasp": {x: 1e3 * seconds[x] / count for x in MEASURE_ORDER},
        "lbw_positive": int((values["lbw"] > 0).sum()),
    }


def main(argv=None):
    arguments = parser(__doc__.split("\n\n")[0])
    arguments.add_argument("--problems", nargs="+", choices=PROBLEMS, default=list(PROBLEMS))
    arguments.add_argument("--grasps", type=int, help="random grasps per problem (default 15,000; 100 with --quick)")
    arguments.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "graspopt-examples",
                           help="directory of the cached scores (resume an interrupted run)")
    args = arguments.parse_args(argv)
    count = args.grasps or (100 if args.quick else 15_000)
    if args.fresh:
        for stale in args.cache.glob("*.npz"):
            stale.unlink()
    json_path = args.out / "compare_measures.json"
    state = load_json(json_path, args.fresh)
    for name in args.problems:
        run_problem(name, count, args, args.cache, state)
        # merge into the file as it is now: another run may have added other problems meanwhile
        save_json(json_path, {**load_json(json_path, False), name: state[name]})
    print(f"wrote {args.out}/compare_*.md, *.png and {json_path.name}")


if __name__ == "__main__":
    main()
