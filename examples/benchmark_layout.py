"""Layouts that keep the sheet flat: the exact layout evaluator and the sag-aware planner, measured in one run.

1. Throughput: :class:`graspopt.fem.LayoutEvaluator` on the 507-face ``sheet`` (every face
   centroid a candidate site), random 4-clamp layouts, sag and stress under the six gravity
   cases, against the same layouts solved one by one with ``go.stress`` on the same mesh
   (``pad_element_size=element_size``), the baseline; the two must agree.
2. Plans: ``go.plan(objective="deflection")`` against ``go.plan(objective="sdqm")`` (the SDQM
   optimiser), 4 clamps, on sheet, ellipse, bowl and two real parts; the sag of both is
   ``go.stress``'s (default mesh, pad refinement). Target: sag <= 0.6 x, both feasible.
3. A metaheuristic baseline: a small genetic algorithm whose fitness is one full
   ``go.stress`` solve per layout (infeasible layouts penalised), given as many solves as
   ``choose_layout`` evaluated layouts; both results re-checked with ``go.stress``.

Run: ``python examples/benchmark_layout.py [--quick] [--seed 0] [--section 1 ...]`` (``--quick``: seconds, for CI).
A full run writes each section's output to ``docs/results/benchmark_layout_<section>.md``.

The real parts of section 2 are the two single-body SI-unit brackets of ``benchmarks/realparts``
that plan with every default (no ``--units``, no ``--body``): ``l_bracket_m`` (one bend) and
``u_bracket_m`` (two bends); the others need ``--units mm`` or ``--body``, or have 38 faces.
Their fine tessellation puts 100-400 mesh vertices under a pad, so the layout search holds
each pad by a bounded sample of nodes (``pad_nodes="auto"``); the table's sag is go.stress's
on the real mesh either way. ``--quick`` runs a short layout search (``QUICK_SEARCH``) on the
sheet only.
"""

import argparse
import os
import time
from pathlib import Path

import numpy as np

import graspopt as go
from graspopt.fem.layout import LayoutEvaluator, choose_layout

from _common import RESULTS_DIR, atomic_write, load_note

_LINES = []


def say(line=""):
    """Print a line and keep it for the section's results file."""
    print(line, flush=True)
    _LINES.append(line)

#: The two real parts: CAD exports of the corpus in ``benchmarks/realparts`` of the repository
#: (not shipped with the package; left out, with a line saying so, where it is missing).
REALPARTS = Path(__file__).resolve().parents[1] / "benchmarks" / "realparts" / "files"
REAL_PARTS = [str(REALPARTS / "l_bracket_m.stl"), str(REALPARTS / "u_bracket_m.stl")]


def throughput(quick, seed):
    part = go.load_problem("sheet").part
    start = time.perf_counter()
    evaluator = LayoutEvaluator(part, np.arange(0, len(part.mesh.faces), 4) if quick else "faces")
    setup = time.perf_counter() - start
    rng = np.random.default_rng(seed)
    count = 64 if quick else 1024
    layouts = np.stack([rng.choice(len(evaluator.points), 4, replace=False) for _ in range(count)])
    start = time.perf_counter()
    result = evaluator.evaluate(layouts)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    sag_only = evaluator.evaluate(layouts, stress=False, batch=128)
    batched_sag = time.perf_counter() - start
    size = evaluator.element_size
    loop = 5 if quick else 40
    go.stress(part, part.grasp(evaluator.faces[layouts[0]]), element_size=size, pad_element_size=size)  # model built
    start = time.perf_counter()
    exact = [go.stress(part, part.grasp(evaluator.faces[layout]), element_size=size, pad_element_size=size)
             for layout in layouts[:loop]]
    one_by_one = (time.perf_counter() - start) / loop
    error = max(max(np.abs(result.max_deflection[i] / e.max_deflection - 1).max(),
                    np.abs(result.max_von_mises[i] / e.max_von_mises - 1).max()) for i, e in enumerate(exact))
    agree = error < 1e-6 and np.allclose(sag_only.max_deflection, result.max_deflection, rtol=1e-9)
    say(f"## 1. evaluator throughput, 4 clamps on the {len(part.mesh.faces)}-face sheet "
          f"({len(evaluator.points)} sites, {len(evaluator.mesh.vertices)} mesh vertices, {evaluator.condensed} condensed unknowns)")
    say(f"set-up (once)           : {setup:.2f} s")
    say(f"go.stress one by one    : {1 / one_by_one:8.0f} layouts/s  (baseline, {loop} layouts)")
    say(f"evaluator, sag + stress : {count / batched:8.0f} layouts/s  {one_by_one * count / batched:6.1f}x")
    say(f"evaluator, sag only     : {count / batched_sag:8.0f} layouts/s  {one_by_one * count / batched_sag:6.1f}x")
    say(f"results agree: {agree} (largest relative difference {error:.1e})")


PARTS = ["sheet", "ellipse", "bowl"] + REAL_PARTS
#: ``--quick``: a short layout search (``go.plan(layout_options=...)``, ``choose_layout`` options).
QUICK_SEARCH = {"m": 100, "verify": 2, "starts": 2, "refine_rounds": 4, "global_rounds": 0}


def parts(quick, only=None):
    names = ["sheet"] if quick else PARTS
    if only:
        names = [name for name in names if os.path.basename(name).removesuffix(".stl") in only]
    for name in names:
        if name.endswith(".stl"):
            if os.path.exists(name):
                yield os.path.basename(name)[:-4], go.Part.from_file(name)
            else:
                say(f"(left out: {name} is not there)")
        else:
            yield name, go.load_problem(name)


def plans(quick, only=None):
    say("\n## 2. deflection-optimal vs SDQM-optimal plans, 4 clamps (sag by go.stress)")
    say(f"{'part':14s} {'sag sdqm mm':>11s} {'sag defl mm':>11s} {'ratio':>6s} {'SDQM sdqm':>9s} {'SDQM defl':>9s} "
          f"{'loss':>6s} {'feasible':>8s} {'verdict':>9s} {'s sdqm':>6s} {'s defl':>6s}")
    options = {"method": "sample", "m": 50, "layout_options": QUICK_SEARCH} if quick else {}
    ratios = []
    for name, problem in parts(quick, only):
        row = {}
        for objective in ("sdqm", "deflection"):
            row[objective] = go.plan(problem, n_clamps=4, objective=objective, **options)
        a, b = row["sdqm"], row["deflection"]
        sag_a, sag_b = np.max(a.stress.max_deflection), np.max(b.stress.max_deflection)
        qa, qb = a.qualities["sdqm"], b.qualities["sdqm"]
        ratios.append(sag_b / sag_a)
        say(f"{name:14s} {sag_a * 1e3:11.4g} {sag_b * 1e3:11.4g} {sag_b / sag_a:6.3f} {qa:9.4f} {qb:9.4f} "
              f"{1 - qb / qa:6.1%} {str(a.feasible and b.feasible):>8s} {a.verdict.status + '/' + b.verdict.status:>9s} "
              f"{a.timings['total']:6.1f} {b.timings['total']:6.1f}")
    say(f"largest sag ratio: {max(ratios):.3f} (target <= 0.6)")


def genetic(part, constraints, budget, seed, n=4):
    """A small GA over face-centroid layouts; fitness = the largest sag of one go.stress solve."""
    rng = np.random.default_rng(seed)
    faces = np.flatnonzero(constraints.contact_feasible(part, np.arange(len(part.mesh.faces))))
    population = 16 if budget >= 64 else 4
    cache = {}

    def fitness(layout):
        key = tuple(sorted(layout))
        if key not in cache:
            if len(set(key)) < n or not constraints.feasible(part, part.grasp(faces[list(key)][None])).all():
                cache[key] = np.inf  # infeasible: no FEM solve
            else:
                cache[key] = float(np.max(go.stress(part, part.grasp(faces[list(key)])).max_deflection))
        return cache[key]

    pool = [rng.choice(len(faces), n, replace=False) for _ in range(population)]
    solves = lambda: sum(np.isfinite(v) for v in cache.values())  # noqa: E731
    scores = [fitness(x) for x in pool]
    while solves() < budget and len(cache) < 50 * budget:
        children = []
        for _ in range(population):
            i, j = (min(rng.choice(population, 2, replace=False), key=lambda k: scores[k]) for _ in range(2))
            cut = rng.integers(1, n)
            child = np.r_[pool[i][:cut], pool[j][cut:]]
            mutate = rng.random(n) < 0.3
            child[mutate] = rng.choice(len(faces), mutate.sum())
            children.append(child)
        child_scores = [fitness(x) for x in children]
        merged = sorted(zip(scores + child_scores, pool + children), key=lambda t: t[0])[:population]
        scores, pool = [s for s, _ in merged], [x for _, x in merged]
    best = pool[int(np.argmin(scores))]
    return part.grasp(faces[np.sort(best)]), solves()


def metaheuristic(quick, seed):
    say("\n## 3. against a genetic algorithm with the same number of full FEM solves (sheet, 4 clamps)")
    part = go.load_problem("sheet").part
    constraints = go.Constraints(clamp=go.ClampModel.large())
    m = 100 if quick else 2000
    constraints.feasible(part, part.grasp(np.arange(4)[None]))  # warm the collision caches for both
    start = time.perf_counter()
    search = {**QUICK_SEARCH, "refine_rounds": 2} if quick else {"m": m, "verify": 10, "refine_rounds": 30}
    choice = choose_layout(part, 4, "deflection", constraints=constraints, seed=seed, **search)
    ours = time.perf_counter() - start
    budget = 8 if quick else choice.evaluated
    start = time.perf_counter()
    ga_grasp, solves = genetic(part, constraints, budget, seed)
    theirs = time.perf_counter() - start
    sag_ours = np.max(go.stress(part, choice.grasps[0]).max_deflection)
    sag_ga = np.max(go.stress(part, ga_grasp).max_deflection)
    say(f"choose_layout : {choice.evaluated} layouts evaluated exactly, {ours:7.1f} s, sag {sag_ours * 1e3:.4g} mm")
    say(f"GA (go.stress): {solves} full FEM solves, {theirs:7.1f} s, sag {sag_ga * 1e3:.4g} mm")
    say(f"time ratio    : {theirs / ours:.1f}x faster; layout equal or better: {bool(sag_ours <= sag_ga * (1 + 1e-6))}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="seconds: fewer layouts, the sheet only (CI)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--section", type=int, choices=(1, 2, 3), action="append",
                        help="run only these sections (repeatable; default all)")
    parser.add_argument("--parts", nargs="+", metavar="NAME",
                        help="section 2 on these parts only (sheet, ellipse, bowl, l_bracket_m, u_bracket_m)")
    args = parser.parse_args()
    sections = args.section or (1, 2, 3)
    names = {1: ("throughput", lambda: throughput(args.quick, args.seed)), 2: ("plans", lambda: plans(args.quick, args.parts)),
             3: ("metaheuristic", lambda: metaheuristic(args.quick, args.seed))}
    for section in sections:
        name, run = names[section]
        _LINES.clear()
        start = time.perf_counter()
        run()
        if not args.quick:
            text = "\n".join([f"# benchmark_layout.py, section {section} ({name})", "",
                               f"`python examples/benchmark_layout.py --section {section} --seed {args.seed}"
                               + (f" --parts {' '.join(args.parts)}" if args.parts and section == 2 else "") + "`; "
                               f"{time.perf_counter() - start:.0f} s, {load_note()} at the end", "", "```"]
                              + [line.lstrip("\n") for line in _LINES] + ["```", ""])
            atomic_write(RESULTS_DIR / f"benchmark_layout_{name}.md", text)


if __name__ == "__main__":
    main()
