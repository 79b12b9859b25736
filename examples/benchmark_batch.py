"""Cost of scale of ``go.plan_many``: the real-part corpus with 1 and 2 workers, and a model for N.

Plans the files of ``benchmarks/realparts/files`` (every ``--every``-th, in name order; all
with ``--every 1``) with the command line's defaults, the manifest's units for the mesh
files (STEP files state their own) and a time limit per part, once on a local pool of each
size in ``--workers``, each into a fresh folder. Prints parts per minute, the per-part wall
costs (child process start and import included) and the driver's overhead, and the model

    T(N) = max(sum(c) / N, max(c)) + o,        parts/min(N) = 60 n / T(N)

where ``c`` are the per-part costs measured with one worker and ``o`` the overhead (wall
time of the one-worker batch minus the sum of its part costs). The prediction for the other
worker counts is printed beside their measurement. On a machine with C cores, N > C gives no
more speed: a part's plan is CPU-bound, so the model holds for N <= C.

Run (the machine is shared: nice it)::

    nice -n 10 python examples/benchmark_batch.py --every 4 --workers 1 2 --timeout 120
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchmark_realparts import load_manifest  # noqa: E402

import graspopt as go  # noqa: E402


def model_seconds(costs, workers, overhead):
    """The model's wall time of a batch of parts of ``costs`` seconds on ``workers`` workers."""
    return max(sum(costs) / workers, max(costs)) + overhead


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=4, help="plan every k-th file of the corpus (default 4)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds a part (default 120, as the benchmark)")
    parser.add_argument("--json", help="write the measured records here")
    args = parser.parse_args(argv)
    parts = load_manifest()[:: args.every]
    files = [part["path_on_disk"] for part in parts]
    units = {part["file"]: part["units"] for part in parts}
    print(f"{len(files)} files of benchmarks/realparts (every {args.every}-th), timeout {args.timeout:g} s")
    runs = {}
    for workers in args.workers:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            records = go.plan_many(files, out, jobs=workers, timeout=args.timeout, units=units, progress=False)
            wall = time.perf_counter() - start
        costs = [r["seconds"] for r in records]
        statuses = {s: sum(r["status"] == s for r in records) for s in ("PASS", "FAIL", "error")}
        runs[workers] = {"wall": wall, "costs": costs, "statuses": statuses,
                         "records": [{k: r[k] for k in ("file", "status", "reason", "seconds")} for r in records]}
        print(f"{workers} worker(s): {wall:7.1f} s wall, {60 * len(files) / wall:5.2f} parts/min, "
              f"sum of part costs {sum(costs):7.1f} s, {statuses}")
    first = min(runs)
    costs = runs[first]["costs"]
    overhead = max(0.0, runs[first]["wall"] - model_seconds(costs, first, 0.0))
    print(f"per-part cost (wall, {first} worker): median {sorted(costs)[len(costs) // 2]:.1f} s, "
          f"max {max(costs):.1f} s; driver overhead o = {overhead:.1f} s")
    for workers in sorted(set(runs) | {4, 8, 16}):
        predicted = model_seconds(costs, workers, overhead)
        measured = runs.get(workers, {}).get("wall")
        shown = f"measured {measured:7.1f} s ({60 * len(files) / measured:5.2f} parts/min)" if measured else ""
        print(f"model N={workers:2d}: {predicted:7.1f} s ({60 * len(files) / predicted:5.2f} parts/min)  {shown}")
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()
