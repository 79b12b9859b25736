"""Time of the stress of one grasp: six load cases on one factorisation against one each.

A random ~500-triangle sheet-metal part held by its best 4-clamp SDQM grasp (of 300) is
loaded by 5 g in the six directions +x, -x, +y, -y, +z, -z:

- ``go.stress(part, grasp, factor=5)``: one mesh, one assembly, one factorisation, six
  right-hand sides solved together;
- the baseline: ``go.stress`` called once per load case (its own mesh, assembly and
  factorisation each time), what a loop over load cases would cost.

Checks that both give the same stresses, and prints seconds and the ratio, measured in this
run. Target: <= 3 s for the shared path on this machine.

Run: ``python examples/benchmark_stress.py [--seed 3] [--repeat 3] [--quick]`` (``--quick``:
a 150-triangle part, one timing each, for CI).
"""

import argparse
import time

import numpy as np

import graspopt as go
from graspopt import shapes


def best_time(function, repeat):
    """Best of ``repeat`` runs: (seconds, last result)."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3, help="seed of the random part")
    parser.add_argument("--repeat", type=int, default=3, help="timings per path (the best is kept)")
    parser.add_argument("--quick", action="store_true", help="a small part, one timing each (CI)")
    args = parser.parse_args()
    faces, repeat = (150, 1) if args.quick else (500, args.repeat)

    part = go.Part(shapes.random_part(args.seed, n_faces=faces, size_range=(0.3, 1.0)), thickness=0.002)
    grasp = go.sample(part, 4, m=300, measure="sdqm", seed=args.seed).grasp
    loads = go.gravity_accelerations(5.0)
    print(part)

    shared_time, shared = best_time(lambda: go.stress(part, grasp, loads=loads), repeat)
    single_time, singles = best_time(
        lambda: [go.stress(part, grasp, loads=load[None]) for load in loads], repeat
    )
    separate = np.concatenate([result.max_von_mises for result in singles])
    agree = np.allclose(shared.max_von_mises, separate, rtol=1e-9)

    print(f"mesh: {len(shared.mesh.faces)} triangles, {shared.n_dofs} unknowns")
    print("max von Mises per case (MPa):", np.array2string(shared.max_von_mises / 1e6, precision=3))
    print(f"shared factorisation, 6 cases : {shared_time:7.2f} s   (target <= 3 s)")
    print(f"one factorisation per case    : {single_time:7.2f} s")
    print(f"speed-up                      : {single_time / shared_time:7.1f} x   (results agree: {agree})")


if __name__ == "__main__":
    main()
