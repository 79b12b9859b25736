import numpy as np
import pytest

import graspopt as go


def random_clamp_grasps(rng, count):
    """Random clamp grasps with many degenerate ones: collinear, coincident, two clamps, mu = 0."""
    grasps = []
    for k in range(count):
        kind = k % 6
        n = int(rng.integers(3, 6))
        normals = rng.normal(size=(n, 3))
        if kind == 0:  # collinear contacts
            direction = rng.normal(size=3)
            points = rng.normal(size=3) + rng.normal(size=(n, 1)) * direction
        elif kind == 1:  # two clamps
            n = 2
            points, normals = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
        elif kind == 2:  # coincident pairs collapsing to a line
            base = rng.normal(size=(2, 3))
            points = base[rng.integers(0, 2, size=n)]
        elif kind == 3:  # flat sheet
            points = np.c_[rng.normal(size=(n, 2)), np.zeros(n)]
            normals = np.tile([0.0, 0.0, 1.0], (n, 1))
        else:
            points = rng.normal(size=(n, 3))
        grasps.append(go.Grasp(points, normals, mu=float(rng.uniform(0.05, 1.0)), cone_edges=int(rng.integers(3, 9))))
    return grasps


def test_theorem_agrees_with_lp_on_random_clamp_grasps(rng):
    grasps = random_clamp_grasps(rng, 1020)
    theorem = np.array([go.is_force_closure(g, method="theorem") for g in grasps])
    lp = np.array([go.is_force_closure(g, method="lp") for g in grasps])
    np.testing.assert_array_equal(theorem, lp)
    assert 0.3 < theorem.mean() < 0.8  # both outcomes well represented


def test_hull_method_agrees_with_lp(rng):
    grasps = random_clamp_grasps(rng, 120)
    hull = [go.is_force_closure(g, method="hull") for g in grasps]
    lp = [go.is_force_closure(g, method="lp") for g in grasps]
    assert hull == lp
    assert 0 < sum(lp) < len(lp)  # both outcomes occur, so the agreement means something


def test_frictionless_clamps_use_the_lp():
    # flat sheet, mu = 0: all forces along z, never closure
    flat = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3, mu=0.0)
    assert not go.is_force_closure(flat)
    # bilateral normal forces on the six faces' directions of a cube can hold it
    pts = np.array([[1, 0.3, 0], [-1, -0.3, 0], [0, 1, 0.3], [0, -1, -0.3], [0.3, 0, 1], [-0.3, 0, -1]], float)
    normals = np.array([[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1]], float)
    g = go.Grasp(pts, normals, mu=0.0)
    # bilateral jaws: closure exactly when the normal wrenches (n, p x n) span R^6
    assert np.linalg.matrix_rank(np.c_[normals, np.cross(pts, normals)]) == 6
    assert go.is_force_closure(g) is True
    assert go.is_force_closure(g, method="lp") is True
    assert go.lbw(g) > 0
    with pytest.raises(ValueError, match="friction"):
        go.clamp_theorem(g)


def test_batched_closure(rng):
    pts = rng.normal(size=(10, 3, 3))
    pts[3] = [[0, 0, 0], [1, 1, 1], [2, 2, 2]]
    g = go.Grasp(pts, rng.normal(size=(10, 3, 3)))
    result = go.is_force_closure(g)
    assert result.shape == (10,) and result.dtype == bool
    assert not result[3] and result.sum() == 9
    np.testing.assert_array_equal(go.is_force_closure(g, method="lp"), result)


def test_point_contact_closure_known_2d_examples():
    # two antipodal fingers with friction hold a disc; without friction they do not
    assert go.is_force_closure(go.Grasp([[-1, 0], [1, 0]], [[1, 0], [-1, 0]], contact="point", mu=0.3))
    assert not go.is_force_closure(go.Grasp([[-1, 0], [1, 0]], [[1, 0], [-1, 0]], contact="point", mu=0.0))
    # the line between the contacts leaves the friction cones: not closure
    assert not go.is_force_closure(go.Grasp([[-1, 0.0], [1, 0.9]], [[1, 0], [-1, 0]], contact="point", mu=0.3))
    # frictionless pinwheel on a square: closure (the four wrenches sum to zero, rank 3)
    pinwheel = go.Grasp([[-1, 0.5], [1, -0.5], [0.5, -1], [-0.5, 1]], [[1, 0], [-1, 0], [0, 1], [0, -1]],
                        contact="point", mu=0.0)
    assert go.is_force_closure(pinwheel)
    # frictionless fingers at mid-sides: no torque, rank 2
    mid = go.Grasp([[-1, 0], [1, 0], [0, -1], [0, 1]], [[1, 0], [-1, 0], [0, 1], [0, -1]], contact="point", mu=0.0)
    assert not go.is_force_closure(mid)


def test_theorem_errors():
    with pytest.raises(ValueError, match="clamp"):
        go.clamp_theorem(go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3, contact="point"))
    with pytest.raises(ValueError, match="method"):
        go.is_force_closure(go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2), method="qp")
    with pytest.raises(ValueError, match="grasp"):
        go.is_force_closure([[0, 0, 0]])


@pytest.mark.parametrize("mu", [go.grasp.MU_MIN, 1e-2, 0.5, 10.0, go.grasp.MU_MAX])
def test_every_closure_test_agrees_with_lbw_over_the_whole_friction_range(mu):
    # was: for mu <= 1e-9 or >= 1e9 the theorem said True while LBW, VGW, the LP and the hull said no
    rng = np.random.default_rng(int(mu * 1e4))
    for trial in range(40):
        n = int(rng.integers(2, 6))
        points = rng.normal(size=(n, 3))
        if trial % 3 == 0:
            points[:, 2] = 0.0
        if trial % 5 == 0 and n >= 3:
            points[2] = points[0] + 1e-3 * rng.normal() * (points[1] - points[0])
        grasp = go.Grasp(points, rng.normal(size=(n, 3)), mu=mu)
        verdicts = {method: go.is_force_closure(grasp, method=method) for method in ("auto", "lp", "hull")}
        verdicts["lbw > 0"] = go.lbw(grasp) > 0
        verdicts["vgw > 0"] = go.vgw(grasp) > 0
        assert len(set(verdicts.values())) == 1, (n, trial, verdicts)
