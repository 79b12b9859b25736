"""Compile the numba kernels once, before the test workers start (``conftest.py`` runs it).

On a clean clone every pytest-xdist worker would otherwise compile the same kernels at the
same time (tens of seconds of CPU each, for the same cached machine code). A few processes
compile disjoint groups instead, each kernel once; the workers then load them from numba's
cache. Run as ``python tests/kernel_warmup.py G`` (G a group of :data:`PARTS`): tiny inputs
of the very types the package passes (C-contiguous float64 points, int64 indices), serial and
parallel twins.
"""

import sys

import numpy as np



def _sdqm_inputs(n, d=3, m=4):
    rng = np.random.default_rng(0)
    points = rng.random((m * n, d))
    combos = np.arange(m * n, dtype=np.int64).reshape(m, n)
    lengths = np.sort(rng.random(d) + 1.0)[::-1].copy()
    return points, combos, lengths


def _deviations():
    from graspopt import _kernels

    for n in (3, 5):
        points, combos, _ = _sdqm_inputs(n)
        _kernels._deviations_batch(points, combos, len(combos), n, 3)
        _kernels._deviations_parallel(points, combos, len(combos), n, 3, 2)


def _general_sdqm():
    from graspopt import _kernels

    points, combos, lengths = _sdqm_inputs(5)
    _kernels._sdqm_batch(points, combos, len(combos), 5, 3, lengths)
    _kernels._sdqm_parallel(points, combos, len(combos), 5, 3, lengths, 2)


def _three_clamp_sdqm_and_search():
    from graspopt import _kernels, _search_kernels

    points, combos, lengths = _sdqm_inputs(3)
    _kernels._sdqm_batch(points, combos, len(combos), 3, 3, lengths)
    _kernels._sdqm3_parallel(points, combos, len(combos), lengths, 2)
    _kernels.distinct_rows(combos)
    centred = points - points.mean(axis=0)
    order = np.argsort(-np.linalg.norm(centred, axis=1)).astype(np.int64)
    X = np.ascontiguousarray(centred[order])
    w = np.ascontiguousarray(X[:, 2])
    for parallel in (False, True):
        _search_kernels.exhaustive_sdqm(points[order], order, X, w, 3, lengths, 2, -np.inf, 0.0, 2, parallel=parallel)


def _distances():
    from graspopt import _distances

    rng = np.random.default_rng(0)
    for count in (4, 300):  # below and above the serial threshold
        _distances.segment_distances(rng.random((count, 3)), rng.random((256, 2, 3)))
        rotations = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
        _distances.box_pair_distances(rng.random((count, 3)), rotations, np.full((count, 3), 0.1),
                                      rng.random((count, 3)) + 1.0, rotations, np.full((count, 3), 0.1))


def _constraint_checks():
    """The clamp checks' compiled proofs, poses and pair kernels: a flat sheet and a folded
    sheet on a table (obstacle boxes), a few grasps and many, and one grasp's full report."""
    import trimesh

    import graspopt as go

    rng = np.random.default_rng(0)
    table = trimesh.creation.box(extents=(6.0, 4.0, 0.1), transform=trimesh.transformations.translation_matrix([0, 0, -0.1]))
    settings = ((go.Part(go.shapes.sheet(n_faces=100), thickness=0.002), go.Constraints()),
                (go.Part(go.shapes.ellipse(), thickness=0.002), go.Constraints(obstacles=[table], min_clearance=0.005)))
    for part, constraints in settings:
        faces = len(part.mesh.faces)
        for m in (6, 2000):
            keys = rng.random((m, faces))
            grasps = part.grasp(np.argpartition(keys, 3, axis=1)[:, :3], rng.dirichlet(np.ones(3), size=(m, 3)))
            constraints.feasible(part, grasps, return_kinds=True)
        constraints.check(part, grasps[0])
        constraints.clearances(part, grasps[0])


def _wrench_depth():
    """LBW's expanding polytope, serial (small batches) and parallel."""
    import graspopt as go

    part = go.Part(go.shapes.sheet(n_faces=100), thickness=0.002)
    rng = np.random.default_rng(0)
    for m in (2, 64):
        go.lbw(part.grasp(np.argpartition(rng.random((m, len(part.mesh.faces))), 3, axis=1)[:, :3]))


#: Disjoint groups of about equal compile time on a cold cache (21, 24 and 16 s of CPU), one
#: process each: about 30 s on 2 cores, where every worker compiling everything took about 60.
PARTS = ((_deviations, _general_sdqm, _three_clamp_sdqm_and_search), (_distances, _constraint_checks),
         (_wrench_depth,))


GROUPS = len(PARTS)


def main(group):
    for compile_part in PARTS[group]:
        compile_part()


if __name__ == "__main__":
    main(int(sys.argv[1]))
