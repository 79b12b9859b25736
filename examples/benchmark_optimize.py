"""Continuous optimisation against random and exhaustive search, under the default clamp model.

For the sheet, ellipse, bowl and tube problems and 3, 4, 5 and 7 clamps, with
``go.Constraints()`` (the default ``ClampModel``: 0.1 m throat), runs

- ``go.optimize(part, n, constraints, seed=0)``: the continuous relaxation (timed, with a fresh
  ``Constraints`` so that no fcl verdict is cached from an earlier run);
- the best of 300 and of 10,000 feasible random face-centroid grasps (``go.sample``, seed 1:
  rejection sampling under the same constraints, drawing only faces that pass the per-clamp
  checks of ``Constraints.contact_feasible``);
- for 3 clamps, the exhaustive optimum over the face centroids under the same constraints
  (``go.exhaustive`` over the faces that pass ``contact_feasible``: a face failing it is in
  no feasible grasp, so this is the constrained optimum over all centroids);

re-checks the optimiser's grasp with ``Constraints.check`` and prints the qualities, the ratios
opt / best-of-10,000 and opt / exhaustive, and the times, all measured in this run.
Targets: feasible, ratios >= 1, optimiser time <= 2 s.

Run: ``python examples/benchmark_optimize.py [--quick]`` (``--quick``: sheet and tube, 3 and 4
clamps, best of 1,000, exhaustive search only where it is small (the tube): for CI).
"""

import argparse
import time

import numpy as np

import graspopt as go


def timed(function):
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small run for CI")
    parser.add_argument("--problems", default=None, help="comma-separated problem names")
    parser.add_argument("--clamps", default=None, help="comma-separated clamp counts")
    args = parser.parse_args()
    problems = ("sheet", "tube") if args.quick else ("sheet", "ellipse", "bowl", "tube")
    clamps = (3, 4) if args.quick else (3, 4, 5, 7)
    if args.problems:
        problems = tuple(args.problems.split(","))
    if args.clamps:
        clamps = tuple(int(x) for x in args.clamps.split(","))
    many = 1_000 if args.quick else 10_000
    exhaustive = not args.quick

    header = (f"{'problem':>8} {'n':>2} {'opt s':>6} {'opt':>7} {'check':>5} {'best300':>8} "
              f"{f'best{many}':>9} {'exhaust':>8} {'opt/best':>8} {'opt/exh':>7} {'s best':>6} {'s exh':>6}")
    print(header)
    worst_ratio, slowest, all_feasible = np.inf, 0.0, True
    for name in problems:
        part = go.load_problem(name).part
        go.optimize(part, 3, constraints=go.Constraints(), seed=0, max_iter=1)  # warm imports and mesh caches
        for n in clamps:
            result, t_opt = timed(lambda: go.optimize(part, n, constraints=go.Constraints(), seed=0))
            constraints = go.Constraints()
            feasible = result.grasp is not None and constraints.check(part, result.grasp).ok and result.feasible
            few = go.sample(part, n, m=300, constraints=constraints, seed=1)
            best, t_best = timed(lambda: go.sample(part, n, m=many, constraints=constraints, seed=1))
            q_exh, t_exh = float("nan"), float("nan")
            allowed = np.flatnonzero(constraints.contact_feasible(part, np.arange(len(part.mesh.faces))))
            if n == 3 and (exhaustive or go.count_combinations(len(allowed), 3) <= 200_000):
                full, t_exh = timed(lambda: go.exhaustive(part, 3, candidates=allowed, constraints=constraints))
                q_exh = full.quality
            ratio_best = result.quality / best.quality
            ratio_exh = result.quality / q_exh
            print(f"{name:>8} {n:>2} {t_opt:6.2f} {result.quality:7.4f} {str(feasible):>5} {few.quality:8.4f} "
                  f"{best.quality:9.4f} {q_exh:8.4f} {ratio_best:8.3f} {ratio_exh:7.3f} {t_best:6.1f} {t_exh:6.1f}",
                  flush=True)
            if best.evaluated < many:
                print(f"{'':>12}note: {best.message}")
            if result.message:
                print(f"{'':>12}optimize: {result.message}")
            worst_ratio = min(worst_ratio, ratio_best, ratio_exh if np.isfinite(ratio_exh) else np.inf)
            slowest = max(slowest, t_opt)
            all_feasible &= bool(feasible)
    print(f"\nall feasible: {all_feasible}; worst quality ratio (opt / baseline): {worst_ratio:.3f}; "
          f"slowest optimize run: {slowest:.2f} s")


if __name__ == "__main__":
    main()
