"""Throughput of the quality measures, measured in one run on this machine.

Prints batched SDQM throughput for n = 3, 5, 7, 20 clamps against a per-grasp loop over
``numpy.linalg.svd`` (the textbook way to get the PCA deviations), and the per-grasp time
of LBW, VGW, MSV and AGP. Run: ``python examples/benchmark_measures.py [--quick]``.
"""

import argparse
import time

import numpy as np

import graspopt as go


def best_time(function, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def loop_sdqm(points, lengths):
    out = np.empty(len(points))
    b = np.sort(lengths)[::-1]
    for i, p in enumerate(points):
        deviations = np.linalg.svd(p - p.mean(axis=0), compute_uv=False) / np.sqrt(len(p))
        out[i] = np.mean(deviations / b)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small sizes, for CI")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    lengths = np.array([4.0, 2.0, 0.5])
    batch = 20_000 if args.quick else 1_000_000
    loop_count = 2_000 if args.quick else 20_000
    repeat = 2 if args.quick else 5

    print("Batched SDQM throughput vs a per-grasp numpy.linalg.svd loop")
    print(f"{'clamps':>6} {'batched grasps/s':>18} {'loop grasps/s':>15} {'ratio':>8}")
    for n in (3, 5, 7, 20):
        points = rng.normal(size=(batch, n, 3))
        batched = best_time(lambda: go.sdqm(points, lengths), repeat)
        looped = best_time(lambda: loop_sdqm(points[:loop_count], lengths), 1)
        np.testing.assert_allclose(go.sdqm(points[:loop_count], lengths), loop_sdqm(points[:loop_count], lengths),
                                   rtol=1e-9)
        rate, loop_rate = batch / batched, loop_count / looped
        print(f"{n:>6} {rate:>18,.0f} {loop_rate:>15,.0f} {rate / loop_rate:>7.1f}x")

    print("\nPer-grasp time of every measure (300 random clamp grasps, batched call)")
    print(f"{'clamps':>6} " + " ".join(f"{name:>10}" for name in ("sdqm", "agp", "msv", "lbw", "vgw")) + "   [us/grasp]")
    for n in (3, 5, 7):
        g = go.Grasp(rng.normal(size=(300, n, 3)), rng.normal(size=(300, n, 3)), mu=0.5, cone_edges=8)
        row = []
        for name in ("sdqm", "agp", "msv", "lbw", "vgw"):
            seconds = best_time(lambda: go.evaluate(name, g, lengths), 1 if name in ("lbw", "vgw") else repeat)
            row.append(seconds / 300 * 1e6)
        print(f"{n:>6} " + " ".join(f"{t:>10.2f}" for t in row))


if __name__ == "__main__":
    main()
