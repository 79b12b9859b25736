"""Time of the stress stage: the shell model against the solid reference, measured in one run.

Cases (5 g in the six directions +x, -x, +y, -y, +z, -z, one factorisation for all six):

1. a random ~500-triangle sheet-metal part held by its best 4-clamp SDQM grasp (of 300):
   ``go.stress(part, grasp)`` (shell, first call: meshing and assembly included), the same
   grasp again and a second grasp on the cached :class:`~graspopt.fem.ShellModel`, and
   ``model="solid"``, the baseline. Targets: shell <= 0.2 s and >= 8x faster than the solid.
2. a random ~5,000-triangle part: shell <= 2 s.
3. a real part, ``benchmarks/realparts/files/l_bracket_m.stl`` of the corpus: shell <= 1 s.

Also the sparse solvers on the case-1 system: CHOLMOD (scikit-sparse, when installed),
SuperLU in symmetric mode (the fallback) and ``scipy.sparse.linalg.spsolve``.

Run: ``python examples/benchmark_stress.py [--seed 3] [--repeat 3] [--quick]`` (``--quick``:
a 150-triangle part, one timing each, no large or real part, for CI).
"""

import argparse
import os
import time
from pathlib import Path

import numpy as np

import graspopt as go
from graspopt import shapes

REAL_PART = str(Path(__file__).resolve().parents[1] / "benchmarks" / "realparts" / "files" / "l_bracket_m.stl")


def best_time(function, repeat):
    """Best of ``repeat`` runs: (seconds, last result)."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def fresh_shell(part, grasp, loads):
    """A first call: no cached model of the part."""
    from graspopt.fem import shell

    shell._CACHE.clear()
    return go.stress(part, grasp, accelerations=loads)


def solvers(part, grasp, loads, repeat):
    """Seconds of each sparse solver on the reduced shell system of one grasp."""
    import scipy.sparse as sparse
    from scipy.sparse.linalg import spsolve, splu

    from graspopt.fem.mesh import held_vertices
    from graspopt.fem.shell import ShellModel

    model = ShellModel(part)
    mesh = model.mesh_for(grasp)
    held = np.repeat(held_vertices(mesh.vertices, mesh.faces, mesh.normals, mesh.labels, grasp.points,
                                   grasp.normals, model.pad_radius), 6)  # fmt: skip
    free = np.flatnonzero(~held)
    matrix = sparse.csc_matrix(mesh.stiffness[free][:, free])
    rhs = model.load_vectors(mesh, loads)[free]
    timings = {}
    try:
        from sksparse.cholmod import cholesky

        timings["CHOLMOD (scikit-sparse)"] = best_time(lambda: cholesky(matrix)(rhs), repeat)[0]
    except ImportError:
        timings["CHOLMOD (scikit-sparse)"] = float("nan")
    options = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    timings["SuperLU, symmetric mode"] = best_time(lambda: splu(matrix, **options).solve(rhs), repeat)[0]
    timings["scipy spsolve"] = best_time(lambda: spsolve(matrix, rhs), repeat)[0]
    return matrix.shape[0], timings


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3, help="seed of the random parts")
    parser.add_argument("--repeat", type=int, default=3, help="timings per path (the best is kept)")
    parser.add_argument("--quick", action="store_true", help="a small part, one timing each (CI)")
    args = parser.parse_args()
    faces, repeat = (150, 1) if args.quick else (500, args.repeat)
    loads = go.gravity_accelerations(5.0)

    part = go.Part(shapes.random_part(args.seed, n_faces=faces, size_range=(0.3, 1.0)), thickness=0.002)
    search = go.sample(part, 4, m=300, measure="sdqm", seed=args.seed)
    grasp = search.grasp
    print(part)
    shell_time, shell = best_time(lambda: fresh_shell(part, grasp, loads), repeat)
    again_time, _ = best_time(lambda: go.stress(part, grasp, accelerations=loads), repeat)
    second = search.top(2)[0][1]
    other_time, _ = best_time(lambda: go.stress(part, second, accelerations=loads), repeat)
    solid_time, solid = best_time(lambda: go.stress(part, grasp, accelerations=loads, model="solid"), repeat)
    print(f"shell: {len(shell.mesh.faces)} triangles, {shell.n_dofs} unknowns; "
          f"solid: {len(solid.mesh.faces)} triangles, {solid.n_dofs} unknowns")
    print("max von Mises per case (MPa), shell:", np.array2string(shell.max_von_mises / 1e6, precision=3))
    print("                              solid:", np.array2string(solid.max_von_mises / 1e6, precision=3))
    print(f"max deflection (mm), shell {shell.max_deflection.max() * 1e3:.4f}, solid {solid.max_deflection.max() * 1e3:.4f}")
    print(f"shell, first call (mesh + assembly)  : {shell_time:7.3f} s   (target <= 0.2 s)")
    print(f"shell, same grasp, cached model      : {again_time:7.3f} s")
    print(f"shell, another grasp, cached model   : {other_time:7.3f} s")
    print(f"solid (baseline)                     : {solid_time:7.3f} s")
    agree = abs(shell.worst / solid.worst - 1) < 0.10
    print(f"speed-up                             : {solid_time / shell_time:7.1f} x   (shell vs solid, target >= 8 x; "
          f"results agree: {agree}, worst stress within 10 %)")

    n, timings = solvers(part, grasp, loads, repeat)
    baseline = timings["SuperLU, symmetric mode"]
    print(f"sparse solvers on the {n}-unknown shell system (factorise + 6 solves):")
    for name, seconds in timings.items():
        print(f"  {name:26s}: {seconds:7.3f} s   ({baseline / seconds:5.2f} x SuperLU)")
    if args.quick:
        return

    large = go.Part(shapes.random_part(args.seed, n_faces=5000, size_range=(0.3, 1.0)), thickness=0.002)
    large_grasp = go.sample(large, 4, m=300, measure="sdqm", seed=args.seed).grasp
    large_time, large_result = best_time(lambda: fresh_shell(large, large_grasp, loads), 1)
    print(f"{len(large.mesh.faces)}-triangle part, shell ({large_result.n_dofs} unknowns): "
          f"{large_time:7.3f} s   (target <= 2 s; {large_time / shell_time:.1f} x the 500-triangle part)")
    if os.path.exists(REAL_PART):
        real = go.Part.from_file(REAL_PART)
        real_grasp = go.sample(real, 4, m=300, measure="sdqm", seed=args.seed).grasp
        real_time, real_result = best_time(lambda: fresh_shell(real, real_grasp, loads), 1)
        print(f"{os.path.basename(REAL_PART)} ({len(real.mesh.faces)} triangles), shell "
              f"({real_result.n_dofs} unknowns): {real_time:7.3f} s   (target <= 1 s; "
              f"{real_time / shell_time:.1f} x the 500-triangle part); worst {real_result.worst / 1e6:.3g} MPa")


if __name__ == "__main__":
    main()
