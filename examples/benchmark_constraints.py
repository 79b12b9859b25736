"""Feasibility checks per second for 4-clamp grasps on the folded ellipse (issue 5).

Run: ``python examples/benchmark_constraints.py [--m 20000] [--quick]``

The part is the folded ellipse of the paper (4 m x 2 m, 60 degree fold) standing on a table,
with the default clamp (100 mm throat) and a 5 mm minimum clearance. Grasps are drawn two
ways: from all face centroids, as ``go.sample`` draws them (nearly all fail the reach check
and are rejected without fcl), and from the faces within the throat depth of a free edge (the
realistic load, where fcl, the approach sweep and the clamp pairs do the work).

Measured in the same run:

- baseline: ``Constraints.check`` one grasp at a time (the exact per-grasp report, no
  batching, no reuse) on a subset;
- ``Constraints.feasible`` one grasp at a time on a fresh object (batching off, caching off);
- ``Constraints.feasible`` on the whole batch, cold (a fresh object: every distinct candidate
  is checked with fcl once) and warm (a new batch on the same part: verdicts reused).

The answers of all the methods are compared on the subset.
"""

import argparse
import time
from collections import Counter

import numpy as np
import trimesh

import graspopt as go

TARGET = 5000.0  # grasps per second, issue 5


def draw(rng, pool, m, n):
    """m grasps of n distinct faces from pool."""
    keys = rng.random((m, len(pool)))
    return pool[np.argpartition(keys, n, axis=1)[:, :n]]


def make_constraints():
    table = trimesh.creation.box(extents=(6.0, 4.0, 0.1), transform=trimesh.transformations.translation_matrix([0, 0, -0.1]))
    return go.Constraints(clamp=go.ClampModel(), obstacles=[table], min_clearance=0.005)


def rate(count, seconds):
    return count / seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--m", type=int, default=20000, help="grasps per batch")
    parser.add_argument("--baseline", type=int, default=200, help="grasps for the one-by-one baselines")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="small batches, for CI")
    args = parser.parse_args()
    if args.quick:
        args.m, args.baseline = 1000, 10

    part = go.Part(go.shapes.ellipse(), thickness=0.002)
    cons = make_constraints()
    distance = part.edge_distance(part.face_centroids)
    pools = {
        "all faces": np.arange(len(part.mesh.faces)),
        "reachable faces": np.flatnonzero(distance <= cons.clamp.throat_depth),
    }
    print(f"{part}; {len(pools['reachable faces'])} faces within the {cons.clamp.throat_depth:g} m throat of an edge")
    print(f"4-clamp grasps, batches of {args.m}; target {TARGET:,.0f} grasps/s\n")
    rng = np.random.default_rng(args.seed)
    worst = np.inf
    for name, pool in pools.items():
        faces = draw(rng, pool, args.m, 4)
        grasps = part.grasp(faces)
        subset = min(args.baseline, args.m)

        start = time.perf_counter()
        reference = np.array([cons.check(part, grasps[i]).ok for i in range(subset)])
        baseline = rate(subset, time.perf_counter() - start)

        start = time.perf_counter()
        single = np.array([make_constraints().feasible(part, grasps[i : i + 1])[0] for i in range(subset)])
        one_by_one = rate(subset, time.perf_counter() - start)

        fresh = make_constraints()
        start = time.perf_counter()
        ok, kinds = fresh.feasible(part, grasps, return_kinds=True)
        cold = rate(args.m, time.perf_counter() - start)
        again = part.grasp(draw(rng, pool, args.m, 4))
        start = time.perf_counter()
        fresh.feasible(part, again)
        warm = rate(args.m, time.perf_counter() - start)

        agree = np.array_equal(reference, single) and np.array_equal(reference, ok[:subset])
        worst = min(worst, cold)
        counts = Counter(k or "feasible" for k in kinds)
        print(f"{name}: {ok.mean():.1%} feasible; first violation found: " + ", ".join(f"{k} {v}" for k, v in counts.most_common()))
        print(f"  baseline check() one by one   {baseline:>10,.0f} grasps/s")
        print(f"  feasible() one by one, fresh  {one_by_one:>10,.0f} grasps/s  x{one_by_one / baseline:,.1f}")
        print(f"  feasible() batch, cold        {cold:>10,.0f} grasps/s  x{cold / baseline:,.1f}")
        print(f"  feasible() batch, warm        {warm:>10,.0f} grasps/s  x{warm / baseline:,.1f}")
        print(f"  answers agree on {subset} grasps: {agree}\n")
    print(f"slowest cold batch {worst:,.0f} grasps/s: target {'met' if worst >= TARGET else 'NOT met'}")


if __name__ == "__main__":
    main()
