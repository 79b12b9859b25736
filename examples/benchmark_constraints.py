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

Baseline, measured in the same run: the reference path
(``graspopt.constraints.checker._reference``: one new fcl object per query, the clamp boxes
recomputed per contact, as in 0.1.0) with the compiled distance kernels always parallel (as
before ``graspopt._distances.SERIAL_BELOW``). Every figure is min and median of 3 repeats; the
answers of the two paths are compared on every batch. Goals (issue 16): >= 20 k grasps/s on
the fresh batch, >= 200 k/s on large batches.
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
def baseline_kernels():
    """The compiled kernels as before this change: parallel for any size."""
    saved = _distances.SERIAL_BELOW
    _distances.SERIAL_BELOW = 0
    try:
        yield
    finally:
        _distances.SERIAL_BELOW = saved


def run_fresh(make, part, batches, reference):
    """grasps/s of one pass over the fresh batches (one Constraints for all: no contact repeats) and the answers."""
    cons = _reference(make()) if reference else make()
    cons.feasible(part, batches[0][:1])  # the part's BVH and the kernels' first call outside the timing
    start = time.perf_counter()
    answers = [cons.feasible(part, g, return_kinds=True) for g in batches]
    seconds = time.perf_counter() - start
    return sum(len(g.points) for g in batches) / seconds, answers


def run_large(make, part, grasps, reference):
    """grasps/s of one cold check of the large batch and the answers."""
    cons = _reference(make()) if reference else make()
    cons.feasible(part, grasps[:1])  # BVH and kernels warm; the verdict caches of the batch stay cold
    cons = _reference(make()) if reference else make()
    start = time.perf_counter()
    answers = cons.feasible(part, grasps, return_kinds=True)
    return len(grasps.points) / (time.perf_counter() - start), answers


def same(a, b):
    return all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) for x, y in zip(a, b))


def measure(run, repeats):
    """min, median grasps/s (of the repeats' times) and the last answers, for the baseline and the fast path."""
    rates = {False: [], True: []}
    answers = {}
    for _ in range(repeats):  # interleaved, so that a busy spell of the machine hits both
        for reference in (True, False):
            with baseline_kernels() if reference else contextlib.nullcontext():
                rate, answers[reference] = run(reference)
            rates[reference].append(rate)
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
    print("grasps/s, min | median of 3 repeats' rates (baseline: new fcl objects per query, parallel kernels)\n")
    verdicts = []
    for label, part, make in settings():
        throat = make().clamp.throat_depth
        batches = fresh_batches(part, throat, rng, args.calls)
        grasps = large_batch(part, rng, args.m)
        print(f"{label}: {part}")
        for name, run in (("fresh batch", lambda r: run_fresh(make, part, batches, r)),
                          ("large batch", lambda r: run_large(make, part, grasps, r))):
            rates, answers = measure(run, args.repeats)
            agree = same(answers[True], answers[False]) if name == "fresh batch" else same([answers[True]], [answers[False]])
            old, new = (np.array(rates[r]) for r in (True, False))
            goal = GOALS[name]
            verdicts.append((label, name, float(np.median(new)), goal))
            size = "6 x 3 fresh contacts" if name == "fresh batch" else f"{args.m:,} x 3 face centroids, cold"
            print(f"  {name} ({size}):")
            print(f"    baseline   {old.min():>10,.0f} | {np.median(old):>10,.0f}")
            print(f"    fast path  {new.min():>10,.0f} | {np.median(new):>10,.0f}   "
                  f"median ratio x{np.median(new) / np.median(old):.1f}, goal {goal:,.0f}: "
                  f"{'met' if np.median(new) >= goal else 'NOT met'}; same answers: {agree}")
        print()
    if args.profile:
        label, part, make = settings()[0]
        batches = fresh_batches(part, make().clamp.throat_depth, rng, args.calls)
        for reference in (True, False):
            profile = cProfile.Profile()
            with baseline_kernels() if reference else contextlib.nullcontext():
                profile.runcall(run_fresh, make, part, batches, reference)
            print(f"profile, fresh batches on {label}, {'baseline' if reference else 'fast path'}:")
            pstats.Stats(profile).sort_stats("tottime").print_stats(12)
    missed = [f"{label} / {name}" for label, name, rate, goal in verdicts if rate < goal]
    print("goals met" if not missed else "goals NOT met: " + "; ".join(missed))


if __name__ == "__main__":
    main()
