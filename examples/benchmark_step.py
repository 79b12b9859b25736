"""STEP meshing: sizes from the part against gmsh's curvature-based sizing, in one run.

For the generated sheet-metal channel (:func:`graspopt.step.sheet_metal_step`, a U-profile
with two bends and rows of holes) at three hole counts, and for every STEP file of the
folders given (e.g. the corpus ``benchmarks/realparts/files``), it times
:func:`graspopt.step.read_step` (sizes from the part, curvature sizing off, the triangle
estimate before meshing), in CPU seconds, and the baseline graspopt used before: the same largest size, no
smallest size, 24 triangles per turn from curvature, sizes spread from the boundary. The
baseline runs in a child process stopped after ``--baseline-timeout`` CPU seconds (it took 500 s
and 2.6 GB on a real 214-face panel). Then :func:`graspopt.meshfile.load_mesh` on the new
mesh (CPU seconds of the whole load: meshing again, bodies, thin solid): kind, thickness and
area found. Prints one row per file and the ratio of the meshing times.

    python examples/benchmark_step.py --quick
    python examples/benchmark_step.py benchmarks/realparts/files --baseline-timeout 120
"""

from __future__ import annotations

import argparse
import multiprocessing
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def baseline_triangles(path, queue, cpu_limit):
    """The old settings: curvature-based sizes (24 per turn), no smallest size, Frontal-Delaunay."""
    import resource

    import gmsh

    limit = int(np.ceil(cpu_limit))
    resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 5))  # SIGXCPU stops a runaway
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setString("Geometry.OCCTargetUnit", "M")
    started = time.process_time()
    gmsh.model.occ.importShapes(str(path))
    gmsh.model.occ.synchronize()
    box = np.array(gmsh.model.getBoundingBox(-1, -1), dtype=float)
    gmsh.option.setNumber("Mesh.MeshSizeMax", np.linalg.norm(box[3:] - box[:3]) / 40.0)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 24)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    try:
        gmsh.model.mesh.generate(2)
    except Exception:  # gmsh could not mesh it: no count, the time it took to fail
        queue.put(("failed", time.process_time() - started))
        return
    count = sum(len(nodes) // 3 for nodes in gmsh.model.mesh.getElements(2)[2])
    queue.put((count, time.process_time() - started))
    gmsh.finalize()


def run_baseline(path, timeout):
    """(triangles, CPU seconds) of the baseline, or (None, timeout) when stopped at ``timeout``
    CPU seconds (or at 50 x that in wall time, on a crowded machine)."""
    queue = multiprocessing.get_context("spawn").Queue()
    process = multiprocessing.get_context("spawn").Process(target=baseline_triangles, args=(path, queue, timeout))
    process.start()
    process.join(50 * timeout)
    if process.is_alive():
        process.kill()
        process.join()
    try:
        return queue.get(timeout=1.0)
    except Exception:  # stopped by its CPU limit (SIGXCPU) or killed: no result
        return None, timeout


def brep_faces(path):
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        return len(gmsh.model.getEntities(2))
    finally:
        gmsh.finalize()


def measure(path, timeout):
    from graspopt import step
    from graspopt.meshfile import load_mesh

    started = time.process_time()
    _, faces = step.read_step(path)
    seconds = time.process_time() - started
    started = time.process_time()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = load_mesh(path, body="auto")
        found = (f"{loaded.info['kind']}, {loaded.info['bodies']} bodies, "
                 + (f"t {loaded.thickness * 1e3:.3g} mm, " if loaded.thickness else "")
                 + f"area {loaded.mesh.area:.4g} m^2")
    except ValueError as error:
        found = f"refused: {str(error)[:90]}"
    load_seconds = time.process_time() - started
    old_count, old_seconds = run_baseline(path, timeout)
    return brep_faces(path), len(faces), seconds, load_seconds, old_count, old_seconds, found


def main(argv=None):
    from graspopt import step

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="*", type=Path, help="folders whose .step/.stp files to mesh too")
    parser.add_argument("--quick", action="store_true", help="the smallest generated channel only, short baseline")
    parser.add_argument("--baseline-timeout", type=float, default=60.0, metavar="S",
                        help="stop the baseline after S CPU seconds (default 60)")
    args = parser.parse_args(argv)
    timeout = min(args.baseline_timeout, 5.0) if args.quick else args.baseline_timeout
    work = Path(tempfile.mkdtemp(prefix="graspopt-step-"))
    files = []
    for holes in [(6, 3)] if args.quick else [(6, 3), (12, 4), (30, 5)]:
        path = work / f"channel_{holes[0] * (holes[1] + 2)}holes.step"
        expected = step.sheet_metal_step(path, holes=holes, hole=8.0 if holes[0] <= 12 else 5.0)
        files.append((path, expected))
    for folder in args.folders:
        files += [(p, None) for p in sorted(folder.iterdir()) if p.suffix.lower() in (".step", ".stp")]
    print("CPU seconds (this process, all threads): robust to a shared machine, unlike wall time")
    print(f"{'file':<44} {'B-rep':>5} {'triangles':>9} {'mesh s':>7} {'load s':>7} {'baseline':>9} "
          f"{'base s':>7} {'ratio':>7}  found")
    ratios = []
    for path, expected in files:
        brep, count, seconds, load_seconds, old_count, old_seconds, found = measure(path, timeout)
        stopped = old_count is None
        ratio = old_seconds / seconds
        if old_count != "failed":
            ratios.append(ratio)
        if expected is not None:
            found += f" (expected t 2 mm, area {expected['area']:.4g} m^2)"
        print(f"{path.name[:44]:<44} {brep:>5} {count:>9} {seconds:>7.2f} {load_seconds:>7.2f} "
              f"{'stopped' if stopped else old_count:>9} {('>' if stopped else '') + f'{old_seconds:.1f}':>7} "
              f"{('>' if stopped else '') + f'{ratio:.1f}x':>7}  {found}")
    print(f"\nmedian time ratio baseline / sizes from the part: {np.median(ratios):.1f}x over {len(ratios)} files")


if __name__ == "__main__":
    main()
