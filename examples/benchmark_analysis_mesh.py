"""The FEM on the analysis mesh against the tessellation-bound FEM, measured in one run.

For every part (the shared real parts when present, else the bundled ``l_bracket``): one grasp
(the best of 300 random 3-clamp grasps by SDQM, seed 0, no constraints), then
``go.stress(part, grasp)`` (six weight cases along the part's axes) twice: with this tree
(analysis mesh, sizes from the physics) and with a baseline tree (``--baseline``, default the
main checkout: the part's own triangles refined at the pads) in a subprocess, the same grasp.
Printed per part: faces of the file, analysis-mesh triangles and build time, unknowns, FEM
wall and CPU time (first call: meshing and assembly included), worst stress and largest sag
of both, and the ratios.

Run: ``python examples/benchmark_analysis_mesh.py [--baseline /work/main] [--quick] [--out FILE]``
(``--quick``: the bundled l_bracket only).
"""

import argparse
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REALPARTS = Path(os.environ.get("GRASPOPT_REALPARTS", "/work/shared/realparts"))

#: Run by the baseline interpreter: load the part, solve the given grasp, print JSON.
BASELINE = r"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import numpy as np, graspopt as go
from graspopt.loads import gravity_accelerations
spec = json.loads(sys.argv[1])
part = go.load_problem(spec["path"]).part if spec["problem"] else go.Part.from_file(spec["path"], units=spec["units"], body="all")
grasp = go.Grasp(np.array(spec["points"]), np.array(spec["normals"]))
wall, cpu = time.perf_counter(), time.process_time()
try:
    r = go.stress(part, grasp, accelerations=gravity_accelerations(1.0, part.frame))
    out = {"n_dofs": r.n_dofs, "worst": r.worst, "sag": float(r.max_deflection.max())}
except Exception as error:
    out = {"error": str(error)[:120]}
out.update(wall=time.perf_counter() - wall, cpu=time.process_time() - cpu)
print(json.dumps(out))
"""


def parts(quick):
    if quick or not (REALPARTS / "SOURCES.md").is_file():
        return [("l_bracket", "l_bracket", True, "m")]
    return [(p.stem, str(p), False, "mm" if p.stem.endswith("_mm") else "m") for p in sorted(REALPARTS.glob("*.stl"))]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="/work/main", help="a graspopt tree to compare with")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per baseline solve")
    parser.add_argument("--out", help="write the table here too")
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore")
    import graspopt as go
    from graspopt.loads import gravity_accelerations

    lines = [f"{'part':34} {'faces':>6} {'mesh':>6} {'mesh s':>6} | {'unknowns':>8} {'wall s':>7} {'cpu s':>6}"
             f" {'MPa':>7} {'sag mm':>7} | baseline: {'unknowns':>8} {'wall s':>7} {'cpu s':>6} {'MPa':>7} {'sag mm':>7}"
             f" | cpu ratio"]
    print(lines[0], flush=True)
    for name, path, problem, units in parts(args.quick):
        part = go.load_problem(path).part if problem else go.Part.from_file(path, units=units, body="all")
        grasp = go.sample(part, 3, m=300, seed=0).grasp
        wall, cpu = time.perf_counter(), time.process_time()
        mesh = part.analysis_mesh()
        mesh_time = time.perf_counter() - wall
        try:
            result = go.stress(part, grasp, accelerations=gravity_accelerations(1.0, part.frame))
        except ValueError as error:  # e.g. a grasp leaving pieces of a multi-body file unheld
            print(f"{name:34} {len(part.mesh.faces):6d} {len(mesh.faces):6d}  skipped: {str(error)[:90]}", flush=True)
            continue
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        spec = json.dumps({"path": path, "problem": problem, "units": units, "points": grasp.points.tolist(),
                           "normals": grasp.normals.tolist()})
        env = dict(os.environ, PYTHONPATH=args.baseline)
        if not (Path(args.baseline) / "graspopt" / "fem").is_dir():
            base = {"error": f"no baseline tree at {args.baseline}", "cpu": np.nan, "wall": np.nan}
        else:
            base = None
        try:
            if base is not None:
                raise LookupError
            run = subprocess.run([sys.executable, "-c", BASELINE, spec], capture_output=True, text=True, env=env, cwd=args.baseline,
                                 timeout=args.timeout)
            base = json.loads(run.stdout.strip().splitlines()[-1])
        except LookupError:
            pass
        except subprocess.TimeoutExpired:
            base = {"error": f"over {args.timeout:g} s", "cpu": np.nan, "wall": args.timeout}
        except (IndexError, json.JSONDecodeError):
            base = {"error": run.stderr.strip().splitlines()[-1][:100] if run.stderr.strip() else "no output",
                    "cpu": np.nan, "wall": np.nan}
        if "error" in base:
            baseline = f"refused/failed: {base['error']}"
        else:
            baseline = (f"{base['n_dofs']:8d} {base['wall']:7.2f} {base['cpu']:6.2f} {base['worst'] / 1e6:7.3f}"
                        f" {base['sag'] * 1e3:7.4f} | {base['cpu'] / cpu:6.1f}x")
        line = (f"{name:34} {len(part.mesh.faces):6d} {len(mesh.faces):6d} {mesh_time:6.2f} | {result.n_dofs:8d}"
                f" {wall:7.2f} {cpu:6.2f} {result.worst / 1e6:7.3f} {result.max_deflection.max() * 1e3:7.4f} | "
                f"baseline: {baseline}")
        print(line, flush=True)
        lines.append(line)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
