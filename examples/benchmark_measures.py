"""Throughput of the quality measures, measured in one run on this machine.

Prints the compiled SDQM kernel (``go.sdqm``) against the vectorised numpy reference
(``graspopt.quality._sdqm_numpy``) for 3, 5 and 7 clamps, on random contacts and on the
face centroids of the flat ``sheet`` part (where numpy needs its slow refinement path), as
min and median of 3 runs and their ratios; then batched SDQM for n = 3, 5, 7, 20 against a
per-grasp loop over ``numpy.linalg.svd`` (the textbook way to get the PCA deviations), and
the per-grasp time of LBW, VGW, MSV and AGP; LBW by its exact expanding polytope (``go.lbw``)
against the full Qhull hull of every wrench set (the path before it, and its reference), with
their largest relative difference; and LBW + VGW (the expansion and one threaded hull) against
one Qhull call per measure and grasp. The machine may be shared: only ratios
measured in the same run mean much. Run: ``python examples/benchmark_measures.py [--quick]``.
"""

import argparse
import time

import numpy as np

import graspopt as go
from graspopt import quality


def best_time(function, repeat):
    return timings(function, repeat)[0]


def timings(function, repeat=3):
    """(min, median) seconds of ``repeat`` runs."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times), float(np.median(times))


def kernel_vs_numpy(batch, rng):
    """The compiled kernel against the numpy reference, in one run: M grasps/s and ratios."""
    from graspopt.quality import _sdqm_numpy

    sheet = go.load_problem("sheet").part
    centroids = sheet.face_centroids
    print("SDQM: compiled kernel vs numpy reference (M grasps/s, min | median of 3)")
    print(f"{'contacts':>14} {'clamps':>6} {'kernel':>17} {'numpy':>15} {'ratio (min | median)':>22}")
    for label in ("random", "flat sheet"):
        for n in (3, 5, 7):
            if label == "random":
                points, lengths = rng.normal(size=(batch, n, 3)), np.array([4.0, 2.0, 0.5])
            else:
                faces = np.argsort(rng.random((batch, len(centroids))), axis=1)[:, :n] if batch <= 20_000 else \
                    rng.integers(0, len(centroids), size=(batch, n))
                points, lengths = centroids[faces], sheet.lengths
            go.sdqm(points[:10], lengths)  # compile or load the kernel outside the timing
            np.testing.assert_allclose(go.sdqm(points[:20_000], lengths), _sdqm_numpy(points[:20_000], lengths),
                                       rtol=1e-9)
            fast = timings(lambda: go.sdqm(points, lengths))
            slow = timings(lambda: _sdqm_numpy(points, lengths))
            rates = [batch / t / 1e6 for t in fast + slow]
            print(f"{label:>14} {n:>6} {rates[0]:>8.2f} | {rates[1]:<6.2f} {rates[2]:>6.2f} | {rates[3]:<6.2f} "
                  f"{slow[0] / fast[0]:>8.1f}x | {slow[1] / fast[1]:.1f}x")
    print()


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
    kernel_vs_numpy(20_000 if args.quick else 1_000_000, rng)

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

    count = 10 if args.quick else 300
    print(f"\nPer-grasp time of every measure ({count} random clamp grasps, batched call)")
    print(f"{'clamps':>6} " + " ".join(f"{name:>10}" for name in ("sdqm", "agp", "msv", "lbw", "vgw")) + "   [us/grasp]")
    for n in (3, 5, 7):
        g = go.Grasp(rng.normal(size=(count, n, 3)), rng.normal(size=(count, n, 3)), mu=0.5, cone_edges=8)
        row = []
        for name in ("sdqm", "agp", "msv", "lbw", "vgw"):
            quality._hull_cache.clear()  # each measure pays for its own hulls here
            go.evaluate(name, g[:2], lengths)  # compile or load a kernel outside the timing
            seconds = best_time(lambda: go.evaluate(name, g, lengths), 1 if name == "vgw" else repeat)
            row.append(seconds / count * 1e6)
        print(f"{n:>6} " + " ".join(f"{t:>10.2f}" for t in row))
    lbw_expansion_vs_full_hull(rng, count)
    hulls_vs_one_by_one(rng, count)


def lbw_expansion_vs_full_hull(rng, count):
    """``go.lbw`` (the expansion) against the full hull of each wrench set, both from the grasp."""
    print(f"\nLBW of {count} random clamp grasps, batched: exact expansion (go.lbw) vs the full Qhull hull "
          "(ms/grasp, min | median of 3)")
    print(f"{'clamps':>6} {'expansion':>17} {'full hull':>17} {'ratio (min | median)':>22} {'max rel. diff':>14}")
    for n in (3, 5, 7):
        g = go.Grasp(rng.normal(size=(count, n, 3)), rng.normal(size=(count, n, 3)), mu=0.5, cone_edges=8)

        def full_hull():
            quality._hull_cache.clear()
            return quality._hull_quantities(g.primitive_wrenches())[0]

        go.lbw(g[:2])  # compile or load the kernel outside the timing
        new, old = go.lbw(g), full_hull()
        closure = old > 0
        difference = np.max(np.abs(new - old)[closure] / old[closure]) if closure.any() else 0.0
        assert np.array_equal(new > 0, closure) and difference < 1e-9
        fast, slow = timings(lambda: go.lbw(g)), timings(full_hull)
        ms = [t / count * 1e3 for t in fast + slow]
        print(f"{n:>6} {ms[0]:>8.3f} | {ms[1]:<6.3f} {ms[2]:>8.2f} | {ms[3]:<6.2f} "
              f"{slow[0] / fast[0]:>8.1f}x | {slow[1] / fast[1]:.1f}x {difference:>14.1e}")


def hulls_vs_one_by_one(rng, count):
    """LBW and VGW of one sample (go.lbw's expansion, go.vgw's hulls on threads) against 0.1.0's
    two serial passes of one Qhull hull per measure and grasp."""
    from scipy.spatial import ConvexHull

    print(f"\nLBW + VGW of {count} 4-clamp grasps of the sheet: expansion + hulls on {quality._cores()} threads vs "
          "one Qhull call per measure and grasp on one thread (ms/grasp, min | median of 3)")
    sheet = go.load_problem("sheet").part
    faces = np.stack([rng.choice(len(sheet.mesh.faces), 4, replace=False) for _ in range(count)])
    g = sheet.grasp(faces)
    wrenches = g.primitive_wrenches()

    def shared():
        quality._hull_cache.clear()
        return go.lbw(g), go.vgw(g)

    def one_by_one():
        ball = [quality._one_hull(w)[0] if quality.wrench_rank_full(w) else 0.0 for w in wrenches]
        volume = [ConvexHull(w).volume if quality.wrench_rank_full(w) else 0.0 for w in wrenches]
        return np.array(ball), np.array(volume)

    new, old = shared(), one_by_one()
    np.testing.assert_allclose(new, old, rtol=1e-12)
    fast, slow = timings(shared), timings(one_by_one)
    print(f"expansion+threads {fast[0] / count * 1e3:.2f} | {fast[1] / count * 1e3:.2f}   "
          f"one by one {slow[0] / count * 1e3:.2f} | {slow[1] / count * 1e3:.2f}   "
          f"ratio {slow[0] / fast[0]:.2f}x | {slow[1] / fast[1]:.2f}x")


if __name__ == "__main__":
    main()
