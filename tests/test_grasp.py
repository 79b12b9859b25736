import numpy as np
import pytest

import graspopt as go


def test_cone_orientation_rule_of_the_design():
    # n = z: least aligned axis is x, t1 = unit(z x x) = y, t2 = z x y = -x
    forces = go.grasp.cone_forces([0.0, 0.0, 1.0], mu=0.5, cone_edges=4)
    expected = np.array([[0, 0.5, 1], [0.5, 0, 1], [0, -0.5, 1], [-0.5, 0, 1]])
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    t1, t2 = np.array([0, 1.0, 0]), np.array([-1.0, 0, 0])
    ring = [np.cos(t) * t1 + np.sin(t) * t2 for t in 2 * np.pi * np.arange(4) / 4]
    manual = np.array([r * 0.5 + [0, 0, 1] for r in ring])
    np.testing.assert_allclose(forces, manual / np.linalg.norm(manual, axis=1, keepdims=True), atol=1e-12)
    # ties go to the lower index: n = (1, 1, 0)/sqrt(2) has least aligned axis z
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    first = go.grasp.cone_forces(n, mu=1.0, cone_edges=3)[0]
    t1 = np.cross(n, [0, 0, 1.0])
    t1 /= np.linalg.norm(t1)
    np.testing.assert_allclose(first, (n + t1) / np.linalg.norm(n + t1))


def test_primitive_forces_are_unit_vectors_on_the_cone_boundary(rng):
    normals = rng.normal(size=(50, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    forces = go.grasp.cone_forces(normals, mu=0.3, cone_edges=7)
    np.testing.assert_allclose(np.linalg.norm(forces, axis=-1), 1.0)
    cosine = np.einsum("nsi,ni->ns", forces, normals)
    np.testing.assert_allclose(cosine, 1 / np.sqrt(1 + 0.3**2))


def test_2d_cone_edges():
    forces = go.grasp.cone_forces([1.0, 0.0], mu=0.5)
    t = np.array([0.0, 1.0])
    expected = np.array([[1, 0] + 0.5 * t, [1, 0] - 0.5 * t])
    np.testing.assert_allclose(forces, expected / np.linalg.norm(expected, axis=1, keepdims=True))


def test_clamp_has_two_opposite_jaws(rng):
    g = go.Grasp(rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), cone_edges=5)
    forces = g.primitive_forces()
    assert forces.shape == (3, 2, 5, 3)
    np.testing.assert_allclose(forces[:, 0].mean(axis=1) @ np.eye(3), -forces[:, 1].mean(axis=1), atol=1e-12)


def test_primitive_wrench_torques(rng):
    pts, normals = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    center = np.array([0.1, 0.2, 0.3])
    g = go.Grasp(pts, normals, cone_edges=6, center=center)
    w = g.primitive_wrenches(torque_scale=2.0).reshape(4, 12, 6)
    forces = g.primitive_forces().reshape(4, 12, 3)
    np.testing.assert_allclose(w[..., :3], forces)
    np.testing.assert_allclose(w[..., 3:], np.cross((pts - center)[:, None] / 2.0, forces))
    # 2D: tz = x fy - y fx
    g2 = go.Grasp([[1.0, 2.0], [-1.0, 0.5]], [[0.0, -1.0], [1.0, 0.0]], contact="point", mu=0.2)
    w2 = g2.primitive_wrenches(torque_scale=1.0)
    f2 = g2.primitive_forces().reshape(-1, 2)
    arm = np.repeat(g2.points - g2.points.mean(axis=0), 2, axis=0)
    np.testing.assert_allclose(w2[:, 2], arm[:, 0] * f2[:, 1] - arm[:, 1] * f2[:, 0])


def test_grasp_matrix_blocks(rng):
    pts = rng.normal(size=(3, 3))
    g = go.Grasp(pts, rng.normal(size=(3, 3)), center=np.zeros(3))
    matrix = g.grasp_matrix(torque_scale=1.0)
    f = rng.normal(size=9)
    forces = f.reshape(3, 3)
    expected = np.r_[forces.sum(axis=0), np.cross(pts, forces).sum(axis=0)]
    np.testing.assert_allclose(matrix @ f, expected)
    g2 = go.Grasp([[1.0, 0.0], [0.0, 2.0]], [[1.0, 0.0], [0.0, 1.0]], center=np.zeros(2))
    np.testing.assert_allclose(g2.grasp_matrix(torque_scale=1.0) @ [1, 2, 3, 4], [4, 6, 1 * 2 - 0 - 2 * 3])


def test_batched_grasp_indexing(rng):
    g = go.Grasp(rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 3)), mu=0.7)
    assert len(g) == 5 and g.batch_shape == (5,)
    single = g[2]
    assert single.batch_shape == () and single.mu == 0.7
    np.testing.assert_allclose(g.primitive_wrenches()[2], single.primitive_wrenches())
    with pytest.raises(TypeError):
        len(single)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(points=[[0, 0, np.nan], [1, 0, 0]]), "points"),
        (dict(points=[[0, 0, 0]], normals=[[0, 0, 1]]), "at least 2"),
        (dict(points=[[0, 0, 0, 0], [1, 0, 0, 0]], normals=[[0, 0, 1, 0]] * 2), "points"),
        (dict(normals=[[0, 0, 1]]), "normals"),
        (dict(normals=[[0, 0, 0], [0, 0, 1]]), "zero-length"),
        (dict(normals=[[0, 0, np.inf], [0, 0, 1]]), "normals"),
        (dict(mu=-0.1), "mu"),
        (dict(mu=np.nan), "mu"),
        (dict(mu="x"), "mu"),
        (dict(mu=None), "mu"),
        (dict(cone_edges=None), "cone_edges"),
        (dict(cone_edges="eight"), "cone_edges"),
        (dict(faces=[1]), "faces"),
        (dict(faces=[1, 2, 3]), "faces"),
        (dict(faces=[1.5, 2]), "faces"),
        (dict(faces=["a", "b"]), "faces"),
        (dict(barycentric=[[1, 0, 0]]), "barycentric"),
        (dict(barycentric=[[1, 0], [0, 1]]), "barycentric"),
        (dict(barycentric=[[1, 0, 0], [0, np.nan, 1]]), "barycentric"),
        (dict(cone_edges=2), "cone_edges"),
        (dict(cone_edges=4.5), "cone_edges"),
        (dict(contact="finger"), "contact"),
        (dict(center=[0, 0]), "center"),
    ],
)
def test_grasp_errors(kwargs, match):
    arguments = dict(points=[[0, 0, 0], [1, 0, 0]], normals=[[0, 0, 1], [0, 0, 1]])
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=match):
        go.Grasp(**arguments)


def test_faces_and_barycentric_follow_the_contacts():
    points = np.zeros((4, 3, 3)) + np.arange(3)[:, None]
    normals = np.tile([0.0, 0, 1], (4, 3, 1))
    g = go.Grasp(points, normals, faces=np.arange(12.0).reshape(4, 3), barycentric=np.full((4, 3, 3), 1 / 3))
    assert g.faces.dtype == np.int64 and g[1].faces.tolist() == [3, 4, 5]
    assert g[2:].barycentric.shape == (2, 3, 3)
    with pytest.raises(ValueError, match="faces"):
        go.Grasp(points, normals, faces=[[1, 2, 3]])  # one grasp's faces for a batch of four
    with pytest.raises(ValueError, match="faces"):
        go.Grasp(points[0], normals[0], faces=[1, 2])


def test_torque_scale_errors():
    g = go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2)
    with pytest.raises(ValueError, match="torque_scale"):
        g.primitive_wrenches(torque_scale="diameter")
    with pytest.raises(ValueError, match="torque_scale"):
        g.grasp_matrix(torque_scale=0.0)


def test_friction_bounds_are_enforced_on_every_path(tmp_path):
    from graspopt._checks import MU_MAX, MU_MIN

    points, normals = [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3
    for mu in (0.0, MU_MIN, 0.5, MU_MAX):
        assert go.Grasp(points, normals, mu=mu).mu == mu
        assert go.ContactModel(mu=mu).mu == mu
    for mu in (1e-9, MU_MIN / 2, MU_MAX * 2, 1e308, True, "0.5", None):
        with pytest.raises(go.GraspoptError, match="^mu: "):
            go.ContactModel(mu=mu)
        with pytest.raises(go.GraspoptError, match="^mu: "):
            go.Grasp(points, normals, mu=mu)
        with pytest.raises(go.GraspoptError, match="plan.json: mu: "):
            go.Grasp.from_dict({"points": points, "normals": normals, "mu": mu}, "plan.json")
    with pytest.raises(go.GraspoptError, match="mu: "):
        go.grasp.cone_forces([0.0, 0.0, 1.0], mu=1e-12)
    with pytest.raises(go.GraspoptError, match="mu: "):
        go.Grasp(points, normals).replace(mu=1e9)


def test_cone_edges_limit_is_enforced_on_every_path():
    points, normals = [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3
    limit = go.grasp.MAX_CONE_EDGES
    assert go.Grasp(points, normals, cone_edges=limit).cone_edges == limit
    for path in (
        lambda: go.ContactModel(cone_edges=10_000_000),
        lambda: go.Grasp(points, normals, cone_edges=limit + 1),
        lambda: go.Grasp.from_dict({"points": points, "normals": normals, "cone_edges": 10_000_000}, "plan.json"),
        lambda: go.grasp.cone_forces([0.0, 0.0, 1.0], mu=0.5, cone_edges=10_000_000),
    ):
        with pytest.raises(go.GraspoptError, match=f"cone_edges: .*limit of {limit}"):
            path()


def test_batch_shaped_json_points_name_the_field():
    # was: raw JSON points with a batch shape gave a TypeError somewhere later
    with pytest.raises(go.GraspoptError, match="normals: expected shape"):
        go.Grasp.from_dict({"points": [[[0, 0, 0], [1, 0, 0]]], "normals": [[0, 0, 1]] * 2}, "grasp.json")
    with pytest.raises(go.GraspoptError, match="grasp.json: points: "):
        go.Grasp.from_dict({"points": [[0, 0, 0], [1, 0]], "normals": [[0, 0, 1]] * 2}, "grasp.json")
    with pytest.raises(go.GraspoptError, match="grasp.json: points: "):
        go.Grasp.from_dict({"points": [[0, 0, 10**400], [1, 0, 0]], "normals": [[0, 0, 1]] * 2}, "grasp.json")


import json  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fuzz import FUZZ_EXAMPLES  # noqa: E402
from graspopt import _files  # noqa: E402

_json_leaf = st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats(allow_nan=False) | st.text(max_size=4)
_json_any = st.recursive(_json_leaf, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=3), c, max_size=3), max_leaves=16)
_grasp_field = st.sampled_from(list(go.Grasp._FIELDS) + ["extra"])
_good_points = st.sampled_from([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[[0, 0], [1, 0]]], [[0, 0], [1, 0]], [[0, 0, 1e308], [1, 0, 0]]])


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(data=st.dictionaries(_grasp_field, _json_any | _good_points, max_size=6))
def test_fuzz_grasp_json_raises_only_graspopt_errors(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("json") / "grasp.json"
    path.write_text(json.dumps(data))
    try:
        with _files.reading(str(path)):
            grasp = go.Grasp.from_dict(_files.read_json(path, expect=dict), str(path))
    except go.GraspoptError:
        return
    assert grasp.mu == 0 or go.grasp.MU_MIN <= grasp.mu <= go.grasp.MU_MAX
    assert np.all(np.isfinite(grasp.points)) and np.all(np.isfinite(grasp.normals))


def test_normals_of_any_finite_size_are_normalised():
    # found by the JSON fuzz test: a normal of 1e308 overflowed the norm and became zero
    points = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    grasp = go.Grasp(points, [[1e308, 0, 0], [0, 1e-11, 0], [0, 0, -3.0]])
    np.testing.assert_allclose(grasp.normals, [[1, 0, 0], [0, 1, 0], [0, 0, -1]])
    with pytest.raises(go.GraspoptError, match="normals: contains a zero-length normal"):
        go.Grasp(points, [[1e-13, 0, 0], [0, 1, 0], [0, 0, 1]])
