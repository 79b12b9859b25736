"""Constraint checks per second: the two figures of issue 16, item 5, beside the 0.1.0 way.

Run: ``python examples/benchmark_constraints.py [--quick] [--profile]``

The part is the bundled ``sheet`` (507 faces, 1 m x 0.64 m, 2 mm) with the default
``Constraints()`` (the default ``ClampModel``: 100 mm throat) and, in a second setting, the
folded ellipse (800 faces) on a table with a 5 mm minimum clearance. Two loads:

- **fresh batch**: ``Constraints.feasible`` on batches of 6 grasps of 3 clamps whose
  contacts are all new (random surface points on faces within the throat of an edge: every
  contact passes the reach check and goes to fcl), as the optimiser's iterations with its 6
  starts call it; grasps/s over many such calls;
- **large batch**: 10,000 3-clamp grasps of face centroids drawn as ``go.sample`` draws them
  (all faces), on a fresh ``Constraints`` (cold: every face that passes the cheap checks is
  checked with fcl once).

Measured in the same run, interleaved:

- baseline: the reference path (``graspopt.constraints.checker._reference``: one new fcl
  object per query, the clamp boxes recomputed per contact, as in 0.1.0) with the compiled
  distance kernels always parallel (as before ``graspopt._distances.SERIAL_BELOW``);
- the same reference path with the kernels serial on small inputs (what the kernels' dispatch
  alone gives: a parallel launch costs milliseconds when the machine's cores are busy);
- the fast path (the default, ``graspopt.constraints._fast``): clamp boxes proven clear, or
  proven to cut the sheet, by compiled separating-axis tests over a grid of the part's
  triangles, fcl only for the clamps the proofs leave unsettled, poses, contact dedupe and
  clamp pairs in compiled loops.

Every figure is min and median of 3 repeats, wall clock and, because this machine is shared,
also per second of the process's CPU time; the answers of the paths are compared on every
batch. Goals (issue 16): >= 20 k grasps/s on the fresh batch, >= 200 k/s on large batches.
"""

import argparse
import contextlib
import cProfile
import pstats
import time

import numpy as np
import trimesh

import graspopt as go
from graspopt import _distances
from graspopt.constraints.checker import _reference

GOALS = {"fresh batch": 20_000.0, "large batch": 200_000.0}


def settings():
    """(label, part, constraints) of the two settings."""
    sheet = go.load_problem("sheet").part
    ellipse = go.Part(go.shapes.ellipse(), thickness=0.002)
    table = trimesh.creation.box(extents=(6.0, 4.0, 0.1), transform=trimesh.transformations.translation_matrix([0, 0, -0.1]))
    return [
        ("sheet, Constraints()", sheet, lambda: go.Constraints()),
        ("ellipse, table, 5 mm clearance", ellipse,
         lambda: go.Constraints(obstacles=[table], min_clearance=0.005)),
    ]


def fresh_batches(part, throat, rng, calls, m=6, n=3):
    """``calls`` batches of m grasps of n new surface contacts on faces within the throat of an edge."""
    reachable = np.flatnonzero(part.edge_distance(part.face_centroids) <= throat)
    keys = rng.random((calls * m, len(reachable)))
    faces = reachable[np.argpartition(keys, n, axis=1)[:, :n]].reshape(calls, m, n)
    bary = rng.dirichlet(np.ones(3), size=(calls, m, n))
    return [part.grasp(f, b) for f, b in zip(faces, bary)]


def large_batch(part, rng, m=10_000, n=3):
    """m grasps of n distinct face centroids, drawn as ``go.sample`` draws them."""
    keys = rng.random((m, len(part.mesh.faces)))
    return part.grasp(np.argpartition(keys, n, axis=1)[:, :n])


@contextlib.contextmanager
def kernels(serial_below):
    """The compiled kernels' dispatch for a path: 0 is always parallel, as before this change."""
    saved = _distances.SERIAL_BELOW
    _distances.SERIAL_BELOW = serial_below
    try:
        yield
    finally:
        _distances.SERIAL_BELOW = saved


#: label, reference path?, kernels' SERIAL_BELOW
PATHS = (("baseline", True, 0), ("reference fcl, serial kernels", True, _distances.SERIAL_BELOW),
         ("fast path", False, _distances.SERIAL_BELOW))


def run_fresh(make, part, batches, reference):
    """Wall and CPU seconds of one pass over the fresh batches (one Constraints: no contact repeats), answers."""
    cons = _reference(make()) if reference else make()
    cons.feasible(part, batches[0][:1])  # the part's BVH and the kernels' first call outside the timing
    wall, cpu = time.perf_counter(), time.process_time()
    answers = [cons.feasible(part, g, return_kinds=True) for g in batches]
    return time.perf_counter() - wall, time.process_time() - cpu, answers


def run_large(make, part, grasps, reference):
    """Wall and CPU seconds of one cold check of the large batch, answers."""
    cons = _reference(make()) if reference else make()
    cons.feasible(part, grasps[:1])  # BVH and kernels warm; the verdict caches of the batch stay cold
    cons = _reference(make()) if reference else make()
    wall, cpu = time.perf_counter(), time.process_time()
    answers = [cons.feasible(part, grasps, return_kinds=True)]
    return time.perf_counter() - wall, time.process_time() - cpu, answers


def same(a, b):
    return all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) for x, y in zip(a, b))


def measure(run, count, repeats):
    """Per path: wall and CPU grasps/s of each repeat, and the last answers."""
    rates = {label: ([], []) for label, _, _ in PATHS}
    answers = {}
    for _ in range(repeats):  # interleaved, so that a busy spell of the machine hits every path
        for label, reference, serial_below in PATHS:
            with kernels(serial_below):
                wall, cpu, answers[label] = run(reference)
            rates[label][0].append(count / wall)
            rates[label][1].append(count / cpu)
    return rates, answers


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300, help="fresh batches per repeat")
    parser.add_argument("--m", type=int, default=10_000, help="grasps in the large batch")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="small sizes, for CI")
    parser.add_argument("--profile", action="store_true", help="cProfile both paths on the first setting")
    args = parser.parse_args()
    if args.quick:
        args.calls, args.m = 20, 1000
    rng = np.random.default_rng(args.seed)
    print(f"grasps/s, min | median of {args.repeats} repeats; wall clock, then per CPU second of the process\n")
    verdicts = []
    for label, part, make in settings():
        throat = make().clamp.throat_depth
        batches = fresh_batches(part, throat, rng, args.calls)
        grasps = large_batch(part, rng, args.m)
        print(f"{label}: {part}")
        for name, run, count in (("fresh batch", lambda r: run_fresh(make, part, batches, r), 6 * len(batches)),
                                 ("large batch", lambda r: run_large(make, part, grasps, r), args.m)):
            rates, answers = measure(run, count, args.repeats)
            agree = all(same(answers["baseline"], answers[other]) for other, _, _ in PATHS[1:])
            size = "6 x 3 fresh contacts per call" if name == "fresh batch" else f"{args.m:,} x 3 face centroids, cold"
            print(f"  {name} ({size}), same answers on every path: {agree}")
            base_wall, base_cpu = (np.median(x) for x in rates["baseline"])
            for path, _, _ in PATHS:
                wall, cpu = (np.array(x) for x in rates[path])
                print(f"    {path:<31} wall {wall.min():>9,.0f} | {np.median(wall):>9,.0f}  x{np.median(wall) / base_wall:<5.1f}"
                      f"  cpu {cpu.min():>9,.0f} | {np.median(cpu):>9,.0f}  x{np.median(cpu) / base_cpu:.1f}")
            fast = float(np.median(rates["fast path"][0]))
            goal = GOALS[name]
            verdicts.append((label, name, fast, goal))
            print(f"    goal {goal:,.0f} grasps/s (wall, median): {'met' if fast >= goal else 'NOT met'}")
        print()
    if args.profile:
        label, part, make = settings()[0]
        batches = fresh_batches(part, make().clamp.throat_depth, rng, args.calls)
        for path, reference, serial_below in (PATHS[0], PATHS[-1]):
            profile = cProfile.Profile()
            with kernels(serial_below):
                profile.runcall(run_fresh, make, part, batches, reference)
            print(f"profile, fresh batches on {label}, {path}:")
            pstats.Stats(profile).sort_stats("tottime").print_stats(15)
    missed = [f"{label} / {name}" for label, name, rate, goal in verdicts if rate < goal]
    print("goals met" if not missed else "goals NOT met: " + "; ".join(missed))


if __name__ == "__main__":
    main()
