"""The whole user path: ``graspopt plan`` with its defaults, per stage, against a baseline tree.

Run: ``python examples/benchmark_plan.py [--quick] [--repeat 3] [--baseline REV] [--targets ...]``

Every plan is one fresh process (``python -c``, the CLI's ``main(["plan", TARGET, "--out",
FILE, "--quiet"])``), so each pays what a user pays: the interpreter, the imports, the numba
kernels' cache, the part, the search, the forces, the stress and the JSON. The process
times its stages by wrapping the functions that do them (when the tree has them):

- import: ``import graspopt.cli, graspopt.planner`` (what the CLI imports before any work);
- load: the CLI's part loading (``graspopt.cli._part_or_problem``);
- search, forces, stress: the planner's ``_search``, ``clamp_forces`` and ``fem.stress``
  (wall and CPU); mesh: the plan JSON's ``timings["mesh"]`` when the tree writes one (else
  inside stress);
- writing: the JSON (``graspopt.cli._plan_json`` and ``graspopt._files.write_all``);
- whole process: wall from the parent, CPU (user + system) and peak memory from the child's
  ``getrusage``.

Targets: the bundled 3D problems, the shared real parts (``$GRASPOPT_REALPARTS``, default
``../shared/realparts``; ``--units mm`` for the ``*_mm`` files) and the corpus
``benchmarks/realparts/`` when the tree has one. The baseline is another revision of this
repository (default ``4fe4e83``, main before the speed work), checked out with ``git worktree
add --detach`` into a temporary directory and removed after; both trees run in the same
session, interleaved, each after one unmeasured warm-up plan (the kernels' compile). Every
figure is min and median of ``--repeat`` runs. Last, the import-time table: CPU seconds of
``import graspopt.planner`` (and of numpy alone, the floor) per tree, and the largest
cumulative entries of ``python -X importtime``.

The machine is shared: read CPU time beside wall time. Goals (issue 31): import of the
planner under 0.5 s of CPU, the search stage of any real part under 1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The stages, in the order of a plan.
STAGES = ("import", "load", "mesh", "search", "forces", "stress", "writing")

#: The child process: runs the CLI's plan, timing its stages; prints one JSON line.
CHILD = r'''
import json, resource, sys, time
wall0, cpu0 = time.perf_counter(), time.process_time()
stages = {}
def add(name, wall, cpu):
    entry = stages.setdefault(name, [0.0, 0.0])
    entry[0] += wall
    entry[1] += cpu
import graspopt.cli as cli
import graspopt.planner as planner
add("import", time.perf_counter() - wall0, time.process_time() - cpu0)
def timed(name, function):
    def wrapper(*args, **kwargs):
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            add(name, time.perf_counter() - wall, time.process_time() - cpu)
    return wrapper
def wrap(module, attribute, name):
    if hasattr(module, attribute):
        setattr(module, attribute, timed(name, getattr(module, attribute)))
import graspopt.fem, graspopt.forces, graspopt._files
wrap(cli, "_part_or_problem", "load")
wrap(planner, "_search", "search")
for module in (planner, graspopt.forces):
    wrap(module, "clamp_forces", "forces")
wrap(planner, "stress_analysis", "stress")
wrap(graspopt.fem, "stress", "stress")
wrap(cli, "_plan_json", "writing")
wrap(cli, "write_all", "writing")
wrap(graspopt._files, "write_all", "writing")
code = cli.main(["plan", *sys.argv[2:], "--out", sys.argv[1], "--quiet"])
usage = resource.getrusage(resource.RUSAGE_SELF)
timings = {}
try:
    timings = json.load(open(sys.argv[1])).get("timings") or {}
except Exception:
    pass
print("BENCHMARK " + json.dumps({"code": code, "stages": stages, "timings": timings,
                                 "cpu": usage.ru_utime + usage.ru_stime, "rss_mb": usage.ru_maxrss / 1024}))
'''


def targets(tree, realparts, quick):
    """(label, CLI arguments) of the plans to run in ``tree``."""
    problems = ["sheet"] if quick else ["sheet", "bowl", "bracket", "ellipse", "l_bracket", "tube"]
    found = [(name, [name]) for name in problems]
    files = sorted(Path(realparts).glob("*.stl")) if realparts and Path(realparts).is_dir() else []
    corpus = Path(tree) / "benchmarks" / "realparts"
    if corpus.is_dir() and not quick:
        files += sorted(p for p in corpus.iterdir() if p.suffix.lower() in (".stl", ".obj", ".ply", ".glb", ".step", ".stp"))
    if quick:
        files = [f for f in files if f.name.startswith("bracket_horizontal")][:1]
    for path in files:
        units = ["--units", "mm"] if path.stem.endswith("_mm") else []
        found.append((path.name, [str(path), *units]))
    return found


def run_plan(tree, arguments, timeout):
    """One plan in a fresh process: whole wall, the child's report (None when it crashed)."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "plan.json"
        env = {**os.environ, "PYTHONPATH": str(tree)}
        start = time.perf_counter()
        try:
            done = subprocess.run([sys.executable, "-c", CHILD, str(out), *arguments], capture_output=True, text=True,
                                  env=env, cwd=scratch, timeout=timeout)
        except subprocess.TimeoutExpired:
            return time.perf_counter() - start, {"code": "timeout"}
        wall = time.perf_counter() - start
    lines = [line for line in done.stdout.splitlines() if line.startswith("BENCHMARK ")]
    if not lines:
        return wall, {"code": f"crash {done.returncode}: {done.stderr.strip().splitlines()[-1:]}"}
    return wall, json.loads(lines[-1][len("BENCHMARK "):])


def stage_seconds(report):
    """{stage: (wall, cpu)} of one report; mesh from the plan's timings when it has them."""
    stages = {name: tuple(value) for name, value in report.get("stages", {}).items()}
    timings = report.get("timings") or {}
    if "mesh" in timings:
        stages["mesh"] = (float(timings["mesh"]), float("nan"))
    return stages


def summary(values):
    values = [v for v in values if v == v]
    if not values:
        return "-"
    return f"{min(values):.2f} / {statistics.median(values):.2f}"


def import_table(trees, repeat):
    """Markdown rows: CPU s of importing numpy and graspopt.planner per tree, and the top importtime entries."""
    rows = ["| tree | numpy (floor) | graspopt.planner | graspopt.cli | largest cumulative imports of graspopt.planner |",
            "|---|---|---|---|---|"]
    scratch = tempfile.mkdtemp(prefix="graspopt-imports-")  # not a tree: ``python -c`` puts the cwd first on sys.path
    for label, tree in trees:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        cpu = {}
        for module in ("numpy", "graspopt.planner", "graspopt.cli"):
            code = (f"import time; c = time.process_time(); import {module}; "
                    "import resource; u = resource.getrusage(resource.RUSAGE_SELF); print(u.ru_utime + u.ru_stime)")
            cpu[module] = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                                cwd=scratch, check=True).stdout) for _ in range(repeat)]
        profile = subprocess.run([sys.executable, "-X", "importtime", "-c", "import graspopt.planner"],
                                 capture_output=True, text=True, env=env, cwd=scratch).stderr.splitlines()
        entries = []
        for line in profile:
            parts = line.split("|")
            if len(parts) == 3 and parts[1].strip().isdigit():
                entries.append((int(parts[1]), parts[2].strip()))
        top = [name for _, name in sorted(entries, reverse=True) if not name.startswith("graspopt")][:4]
        rows.append(f"| {label} | {summary(cpu['numpy'])} | {summary(cpu['graspopt.planner'])} | "
                    f"{summary(cpu['graspopt.cli'])} | {', '.join(top)} |")
    return rows


def baseline_tree(revision):
    """A detached worktree of ``revision`` in a temporary directory (removed by the caller)."""
    path = Path(tempfile.mkdtemp(prefix="graspopt-baseline-")) / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), revision], check=True,
                   capture_output=True)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one problem and one small real part, one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", default="4fe4e83", help="git revision of the baseline tree (default 4fe4e83)")
    parser.add_argument("--no-baseline", action="store_true", help="measure this tree only")
    parser.add_argument("--targets", nargs="*", help="only the targets whose label contains one of these")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per plan")
    parser.add_argument("--imports-only", action="store_true", help="the import-time table only")
    args = parser.parse_args()
    repeat = 1 if args.quick else args.repeat
    realparts = os.environ.get("GRASPOPT_REALPARTS", str(ROOT.parent / "shared" / "realparts"))
    if not Path(realparts).is_dir():
        realparts = str(Path("/work/shared/realparts"))
    trees = [("this tree", ROOT)]
    base = None
    if not args.no_baseline:
        base = baseline_tree(args.baseline)
        trees.append((f"baseline {args.baseline}", base))
    try:
        if args.imports_only:
            print("\n".join(import_table(trees, max(repeat, 2))))
            return
        plans = targets(ROOT, realparts, args.quick)
        if args.targets:
            plans = [(label, a) for label, a in plans if any(t in label for t in args.targets)]
        results = {}  # (tree, target) -> list of (wall, report)
        for label, tree in trees:  # warm-up: the kernels' compile, not measured
            run_plan(tree, plans[0][1], args.timeout)
        for r in range(repeat):
            for target, arguments in plans:
                for label, tree in trees:
                    results.setdefault((label, target), []).append(run_plan(tree, arguments, args.timeout))
                    wall, report = results[(label, target)][-1]
                    print(f"[{r + 1}/{repeat}] {label:>18} {target:32} {wall:6.2f} s wall, exit {report.get('code')}",
                          file=sys.stderr, flush=True)
        header = "| target | tree | exit | whole wall | whole CPU | peak MB | " + " | ".join(STAGES) + " |"
        print("\nSeconds, min / median of", repeat, "runs; stages wall (CPU in brackets where measured).\n")
        print(header)
        print("|" + "---|" * (header.count("|") - 1))
        for target, _ in plans:
            for label, _ in trees:
                runs = results[(label, target)]
                codes = sorted({str(report.get("code")) for _, report in runs})
                cells = []
                for stage in STAGES:
                    seconds = [stage_seconds(report).get(stage) for _, report in runs]
                    seconds = [s for s in seconds if s is not None]
                    if not seconds:
                        cells.append("-")
                        continue
                    wall = summary([s[0] for s in seconds])
                    cpu = summary([s[1] for s in seconds])
                    cells.append(wall if cpu == "-" else f"{wall} ({cpu})")
                print(f"| {target} | {label} | {','.join(codes)} | {summary([w for w, _ in runs])} | "
                      f"{summary([rep.get('cpu', float('nan')) for _, rep in runs])} | "
                      f"{summary([rep.get('rss_mb', float('nan')) for _, rep in runs])} | " + " | ".join(cells) + " |")
        print("\nImport time (CPU s of the whole process, min / median):\n")
        print("\n".join(import_table(trees, repeat if repeat > 1 else 2)))
    finally:
        if base is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], capture_output=True)


if __name__ == "__main__":
    main()
