"""Time per grasp of the minimal clamp closing forces: the +-load symmetry, direct Clarabel, cvxpy.

First, for 4 clamps and the six gravity cases (+-x, +-y, +-z), the direct path with the
+-load symmetry (three cases solved, their negatives rebuilt by the jaw swap) against the
full-case baseline (all six cases in the program, ``forces._LOAD_SYMMETRY = False``),
measured in the same run, interleaved: milliseconds per grasp for a batch (``--grasps``,
one call for all) and for one call per grasp (``--calls`` of them), min and median of
``--repeat`` runs, the ratio baseline / new, and the largest relative difference of the
objectives. Goals (issue 16): <= 0.5 ms per grasp batched, <= 1 ms for one call.

Then, for 3, 4, 5 and 7 clamps on a random sheet-metal part with its six gravity load
cases, solves the same random grasps with

- ``go.clamp_forces(batch, loads)``: the direct path, one call for the whole batch;
- ``go.clamp_forces(grasp, loads)`` called once per grasp (what a batch saves);
- ``go.clamp_forces(batch, loads, backend="cvxpy")``: the reference cvxpy model;

checks that the objectives agree (where both solved; "solved d/c" counts the grasps each
path solved to full accuracy), and prints milliseconds per grasp and the speed-up, all
measured in this run.

Run: ``python examples/benchmark_forces.py [--grasps 300] [--calls 50] [--reference 20] [--quick]``
"""

import argparse
import time
import warnings

import numpy as np

import graspopt as go
from graspopt import forces, shapes


def per_grasp(function, count, repeat=3):
    """Best of ``repeat`` timings, seconds per grasp."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best / count


def timed(function):
    """(wall, CPU) seconds of one run: on a machine shared with other jobs the process's CPU
    time is what the code costs, the wall time what it took there."""
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return np.array([time.perf_counter() - wall, time.process_time() - cpu])


def symmetry_table(part, loads, args):
    """4 clamps, the six gravity cases: the +-load symmetry against every case solved."""
    faces, barycentric = part.sample_surface((args.grasps, 4), seed=args.seed + 4)
    grasps = part.grasp(faces, barycentric, mu=0.5)
    calls = min(args.calls, args.grasps)
    singles = [grasps[g] for g in range(calls)]  # indexed before the clock starts
    paths = {"new (+-L symmetry)": True, "baseline (6 cases)": False}
    kinds = {
        "batched": lambda: go.clamp_forces(grasps, loads),
        "one call": lambda: [go.clamp_forces(one, loads) for one in singles],
    }
    count = {"batched": args.grasps, "one call": calls}
    measured = {(name, kind): [] for name in paths for kind in kinds}
    results = {}
    try:
        for name, symmetric in paths.items():  # warm up imports and program caches
            forces._LOAD_SYMMETRY = symmetric
            results[name] = go.clamp_forces(grasps, loads)
            go.clamp_forces(singles[0], loads)
        for _ in range(args.repeat):  # interleaved, so that both see the same machine load
            for name, symmetric in paths.items():
                forces._LOAD_SYMMETRY = symmetric
                for kind, run in kinds.items():
                    measured[name, kind].append(timed(run) / count[kind])
    finally:
        forces._LOAD_SYMMETRY = True
    new, base = (results[name] for name in paths)
    both = new.ok & base.ok
    diff = np.max(np.abs(new.objective[both] / base.objective[both] - 1)) if both.any() else np.nan
    print(f"4 clamps, {len(loads)} gravity cases: ms per grasp, min / median of {args.repeat} runs, wall and CPU "
          f"(batched: {args.grasps} grasps in one call; one call: {calls} calls of one grasp)")
    print(f"{'':>20} {'batched wall':>17} {'batched CPU':>17} {'one call wall':>17} {'one call CPU':>17}")
    stats = {}
    for name in paths:
        row = []
        for kind in kinds:
            times = np.array(measured[name, kind]) * 1e3  # (repeat, wall/CPU)
            for clock in (0, 1):
                row.append((times[:, clock].min(), np.median(times[:, clock])))
        stats[name] = row
        print(f"{name:>20} " + " ".join(f"{a:>8.3f} /{b:>7.3f}" for a, b in row))
    ratio = [(b[0] / a[0], b[1] / a[1]) for a, b in zip(*stats.values())]
    print(f"{'baseline / new':>20} " + " ".join(f"{a:>7.2f}x /{b:>6.2f}x" for a, b in ratio))
    print(f"objectives: max rel. diff {diff:.1e} over {both.sum()} grasps solved by both; "
          f"status equal on {(new.status == base.status).sum()}/{len(new.status)}")
    print("goals (issue 16): <= 0.5 ms per grasp batched, <= 1 ms one call\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=300, help="grasps per size on the direct path")
    parser.add_argument("--calls", type=int, default=50, help="one-grasp calls timed for the symmetry table")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of the symmetry table")
    parser.add_argument("--reference", type=int, default=20, help="grasps per size through cvxpy")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="few grasps, for CI")
    args = parser.parse_args()
    if args.quick:
        args.grasps, args.calls, args.reference = 10, 5, 2
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")  # counted below

    part = go.Part(shapes.random_part(args.seed), thickness=0.002)
    loads = go.gravity_loads(part)
    print(f"{part!r}\nload cases: {len(loads)} (weight along +-x, +-y, +-z)\n")
    symmetry_table(part, loads, args)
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
