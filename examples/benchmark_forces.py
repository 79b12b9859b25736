"""Time per grasp of the minimal clamp closing forces: direct Clarabel against the cvxpy model.

For 3, 4, 5 and 7 clamps on a random sheet-metal part with its six gravity load cases, solves
the same random grasps with

- ``go.clamp_forces(batch, loads)``: the direct path, one call for the whole batch;
- ``go.clamp_forces(grasp, loads)`` called once per grasp (what a batch saves);
- ``go.clamp_forces(batch, loads, backend="cvxpy")``: the reference cvxpy model;

checks that the objectives agree (where both solved; "solved d/c" counts the grasps each
path solved to full accuracy), and prints milliseconds per grasp and the speed-up, all
measured in this run. Target: <= 2 ms per 4-clamp grasp direct, >= 5x faster than cvxpy.

Run: ``python examples/benchmark_forces.py [--grasps 200] [--reference 20] [--quick]``
"""

import argparse
import time
import warnings

import numpy as np

import graspopt as go
from graspopt import shapes


def per_grasp(function, count, repeat=3):
    """Best of ``repeat`` timings, seconds per grasp."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best / count


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=200, help="grasps per size on the direct path")
    parser.add_argument("--reference", type=int, default=20, help="grasps per size through cvxpy")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="few grasps, for CI")
    args = parser.parse_args()
    if args.quick:
        args.grasps, args.reference = 10, 2
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")  # counted below

    part = go.Part(shapes.random_part(args.seed), thickness=0.002)
    loads = go.gravity_loads(part)
    print(f"{part!r}\nload cases: {len(loads)} (weight along +-x, +-y, +-z)\n")
    print(
        f"{'clamps':>6} {'direct ms':>10} {'per-call ms':>12} {'cvxpy ms':>9} {'cvxpy/direct':>13} "
        f"{'max rel. diff':>14} {'solved d/c':>11}"
    )
    for n in (3, 4, 5, 7):
        faces, barycentric = part.sample_surface((args.grasps, n), seed=args.seed + n)
        grasps = part.grasp(faces, barycentric, mu=0.5)
        few = grasps[: args.reference]
        go.clamp_forces(grasps[:2], loads)  # warm up imports and caches
        go.clamp_forces(grasps[:2], loads, backend="cvxpy")
        direct = per_grasp(lambda: go.clamp_forces(grasps, loads), args.grasps)
        calls = per_grasp(lambda: [go.clamp_forces(few[g], loads) for g in range(args.reference)], args.reference)
        reference = per_grasp(lambda: go.clamp_forces(few, loads, backend="cvxpy"), args.reference, repeat=1)
        a = go.clamp_forces(few, loads)
        b = go.clamp_forces(few, loads, backend="cvxpy")
        both = a.ok & b.ok
        diff = np.max(np.abs(a.objective[both] / b.objective[both] - 1)) if both.any() else np.nan
        print(
            f"{n:>6} {direct * 1e3:>10.3f} {calls * 1e3:>12.3f} {reference * 1e3:>9.2f} "
            f"{reference / direct:>12.1f}x {diff:>14.1e} "
            f"{(a.status == 'optimal').sum():>5}/{(b.status == 'optimal').sum()}"
        )


if __name__ == "__main__":
    main()
