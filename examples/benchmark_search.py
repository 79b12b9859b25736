"""Grasp synthesis with the compiled SDQM kernels against the numpy path, measured in one run.

The figures of issue 16, each printed beside its numpy baseline measured in the same run
(min and median of 3 runs, and their ratios):

* best-of-300 synthesis, ``go.sample(sheet, n, m=300)``, for 3, 5 and 7 clamps;
* exhaustive search, ``go.exhaustive(sheet, 3)``: all 21,592,285 combinations of the face
  centroids of the ``sheet`` problem, the certified top 100;
* exhaustive search with 4 clamps (2,720,627,910 combinations). The numpy path would take
  hours here, so its time is extrapolated from its rate on the first combinations.

The baseline is the same call with the kernels switched off (``graspopt.quality._KERNELS =
None``): numpy SDQM through the chunked enumeration, and the Grasp batch built as the search
did before (it is now built only when read). Results are checked to agree. The machine may be
shared with other work: only ratios measured in the same run mean much.

Run: ``python examples/benchmark_search.py [--quick]`` (``--quick``: candidate subsets, seconds).
"""

import argparse
import contextlib
import time

import numpy as np

import graspopt as go
from graspopt import quality


def timings(function, repeat=3):
    """(min, median) seconds of ``repeat`` runs, and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return (min(times), float(np.median(times))), result


@contextlib.contextmanager
def numpy_path():
    """The searches as they ran before the kernels: numpy SDQM, grasps built eagerly."""
    saved = quality.compiled_kernels()
    quality._KERNELS = None
    try:
        yield
    finally:
        quality._KERNELS = saved


def eager(result):
    result.grasp, result.grasps  # the old searches always built these
    return result


def row(label, fast, slow, scale=1e3, note=""):
    print(f"{label:<34} {fast[0] * scale:>9.3f} | {fast[1] * scale:<9.3f} {slow[0] * scale:>10.3f} | "
          f"{slow[1] * scale:<10.3f} {slow[0] / fast[0]:>7.1f}x | {slow[1] / fast[1]:.1f}x{note}")


def header(unit):
    print(f"{'':<34} {'kernel (min | median)':>21} {'numpy (min | median)':>23} {'ratio (min | median)':>20}  [{unit}]")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="candidate subsets, for CI (seconds)")
    args = parser.parse_args(argv)
    part = go.load_problem("sheet").part
    faces = len(part.mesh.faces)

    print("Best-of-300 synthesis on 'sheet' (go.sample, m=300)")
    header("ms")
    go.sample(part, 3, m=300, seed=0)  # load the compiled kernels outside the timings
    repeat = 3 if args.quick else 20
    for n in (3, 5, 7):
        seeds = iter(range(10_000))
        fast, result = timings(lambda: go.sample(part, n, m=300, seed=next(seeds)), repeat)
        with numpy_path():
            seeds = iter(range(10_000))
            slow, reference = timings(lambda: eager(go.sample(part, n, m=300, seed=next(seeds))), repeat)
        np.testing.assert_allclose(result.qualities, reference.qualities, rtol=1e-9)
        row(f"{n} clamps", fast, slow, note=f"   (min/median over {repeat} seeded runs)" if n == 3 else "")

    subset3 = np.arange(0, faces, 5) if args.quick else None
    subset4 = np.arange(0, faces, 10) if args.quick else None
    print("\nExhaustive SDQM on 'sheet' (go.exhaustive, top_k=100)")
    header("s")
    for n, subset in ((3, subset3), (4, subset4)):
        candidates = "faces" if subset is None else subset
        count = go.count_combinations(faces if subset is None else len(subset), n)
        go.exhaustive(part, n, candidates=np.arange(12))  # warm up
        fast, result = timings(lambda: go.exhaustive(part, n, candidates=candidates))
        label = f"{n} clamps, {count:,} combinations"
        extrapolate = not args.quick and n == 4
        with numpy_path():
            if extrapolate:
                (seconds, _), done = timings(lambda: _numpy_rate(part, n, 2_000_000), 1)
                slow = (seconds * count / done, seconds * count / done)
            else:
                slow, reference = timings(lambda: eager(go.exhaustive(part, n, candidates=candidates)))
        if not extrapolate:
            np.testing.assert_allclose(result.qualities, reference.qualities, rtol=1e-12)
            assert np.array_equal(np.sort(result.grasp.faces), np.sort(reference.grasp.faces))
        row(label, fast, slow, scale=1.0, note="   (numpy extrapolated from 2e6 combinations)"
            if extrapolate else "")
        print(f"{'':<34} best SDQM {result.quality:.12f} at faces {np.sort(result.grasp.faces).tolist()}; "
              f"{result.message.split(';')[0]}")


def _numpy_rate(part, n, combinations):
    """Score the first ``combinations`` combinations the way the numpy exhaustive path does
    (chunks of 1,000,000, SDQM, the top 100 of each chunk)."""
    done = 0
    for combos in go.search.combination_chunks(len(part.mesh.faces), n, chunk=1_000_000):
        values = go.sdqm(part.face_centroids[combos], part.lengths)
        np.argpartition(-values, 99)[:100]
        done += len(combos)
        if done >= combinations:
            break
    return done


if __name__ == "__main__":
    main()
