import re

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import graspopt as go


def plate(width=2.0, height=1.0, divisions=4):
    xs, ys = np.meshgrid(np.linspace(0, width, divisions + 1), np.linspace(0, height, divisions + 1))
    vertices = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    faces = []
    k = divisions + 1
    for i in range(divisions):
        for j in range(divisions):
            a = i * k + j
            faces += [[a, a + 1, a + k + 1], [a, a + k + 1, a + k]]
    return trimesh.Trimesh(vertices, faces, process=False)


def test_plate_mass_properties():
    part = go.Part(plate(), thickness=0.003, material="aluminium")
    assert part.area == pytest.approx(2.0)
    assert part.mass == pytest.approx(2.0 * 0.003 * 2700.0)
    np.testing.assert_allclose(part.center_mass, [1.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(part.lengths, [2.0, 1.0, 0.003])
    assert part.radius == pytest.approx(np.hypot(1.0, 0.5))
    np.testing.assert_allclose(np.abs(part.frame), np.eye(3), atol=1e-12)


def test_lengths_are_rotation_and_unit_invariant():
    mesh = plate(3.0, 1.0)
    rotation = Rotation.random(random_state=4).as_matrix()
    moved = trimesh.Trimesh(mesh.vertices @ rotation.T + [5, -2, 1], mesh.faces, process=False)
    reference = go.Part(mesh, thickness=0.002)
    np.testing.assert_allclose(go.Part(moved, thickness=0.002).lengths, reference.lengths, rtol=1e-9)
    in_mm = trimesh.Trimesh(mesh.vertices * 1000.0, mesh.faces, process=False)
    part_mm = go.Part(in_mm, thickness=2.0, units="mm")
    np.testing.assert_allclose(part_mm.lengths, reference.lengths, rtol=1e-12)
    assert part_mm.mass == pytest.approx(reference.mass)


def test_point_and_normal_at():
    part = go.Part(plate())
    faces = np.array([[0, 3], [5, 7]])
    bary = np.full((2, 2, 3), 1 / 3)
    np.testing.assert_allclose(part.point_at(faces, bary), part.face_centroids[faces])
    np.testing.assert_allclose(np.abs(part.normal_at(faces)[..., 2]), 1.0)
    with pytest.raises(ValueError, match="barycentric"):
        part.point_at([0, 1], [[1, 0, 0]])
    with pytest.raises(ValueError, match="faces"):
        part.point_at([99], [[1, 0, 0]])
    # coordinates outside the face would give points off the surface
    for bary in ([2, -1, 0], [0.5, 0.5, 0.5], [0.2, 0.2, 0.2], [1 + 1e-6, 0, -1e-6], [np.nan, 0.5, 0.5]):
        with pytest.raises(ValueError, match="barycentric"):
            part.point_at(0, bary)
    # within round-off of the simplex is accepted
    corner = part.point_at(0, [1 + 1e-12, -1e-12, 0])
    np.testing.assert_allclose(corner, part.triangles[0, 0], atol=1e-11)
    with pytest.raises(ValueError, match="faces"):
        part.point_at(1.5, [1, 0, 0])
    with pytest.raises(ValueError, match="faces"):
        part.normal_at([0, 99])


def test_part_grasp_refuses_non_integer_faces():
    part = go.Part(plate())
    for faces in ([1.7, 2.2, 3.9], [1, 2, np.nan], [True, False, True], ["a", "b", "c"]):
        with pytest.raises(ValueError, match="faces"):
            part.grasp(faces)
        with pytest.raises(ValueError, match="faces"):
            part.grasp(faces, np.full((3, 3), 1 / 3))
    # integral values of a float array are exact, not truncated
    np.testing.assert_array_equal(part.grasp([1.0, 2.0, 3.0]).faces, [1, 2, 3])
    with pytest.raises(ValueError, match="barycentric"):
        part.grasp([1, 2, 3], [[2, -1, 0]] * 3)
    with pytest.raises(ValueError, match="seed"):
        part.sample_surface(3, seed="a")


def test_sample_surface_is_area_uniform():
    # two triangles with areas 1 and 3
    mesh = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 2, 0], [3, 0, 0], [0, 0, 2]], [[0, 1, 2], [0, 3, 4]],
                           process=False)
    part = go.Part(mesh)
    faces, bary = part.sample_surface(40000, seed=1)
    share = np.bincount(faces, minlength=2) / 40000
    expected = mesh.area_faces / mesh.area
    np.testing.assert_allclose(share, expected, atol=0.01)
    assert np.all(bary >= 0) and np.allclose(bary.sum(axis=1), 1.0)
    f2, b2 = part.sample_surface(10, seed=1)
    np.testing.assert_array_equal(faces[:10], f2)


def test_edge_distance_matches_brute_force(rng):
    part = go.Part(plate(2.0, 1.0))
    points = np.c_[rng.uniform(0, 2, 300), rng.uniform(0, 1, 300), np.zeros(300)]
    expected = np.minimum.reduce([points[:, 0], 2 - points[:, 0], points[:, 1], 1 - points[:, 1]])
    distance, direction = part.edge_distance(points, return_direction=True)
    np.testing.assert_allclose(distance, expected, atol=1e-12)
    # the direction points from the nearest edge into the sheet
    nearest = np.argmin(np.c_[points[:, 0], 2 - points[:, 0], points[:, 1], 1 - points[:, 1]], axis=1)
    inward = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])[nearest]
    np.testing.assert_allclose(direction, inward, atol=1e-9)
    assert len(part.free_edges) == 16


def test_part_grasp_uses_center_of_mass():
    part = go.Part(plate())
    g = part.grasp([[0, 10, 20], [1, 11, 21]])
    assert g.batch_shape == (2,)
    np.testing.assert_allclose(g.wrench_center(), np.tile(part.center_mass, (2, 1)))
    assert g.torque_length()[0] == pytest.approx(part.radius)


def test_part_errors():
    with pytest.raises(ValueError, match="empty"):
        go.Part(trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), int)))
    bad = plate()
    vertices = np.array(bad.vertices)
    vertices[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        go.Part(trimesh.Trimesh(vertices, bad.faces, process=False))
    with pytest.raises(ValueError, match="thickness"):
        go.Part(plate(), thickness=-1.0)
    with pytest.raises(ValueError, match="units"):
        go.Part(plate(), units="furlong")
    with pytest.raises(ValueError, match="material"):
        go.Part(plate(), material="unobtainium")
    with pytest.raises(ValueError, match="mesh"):
        go.Part("not a mesh")
    with pytest.raises(ValueError, match="poisson"):
        go.Material("x", 1000.0, 1e9, 0.7)


def test_material_constants_outside_their_physical_range_are_refused_with_the_limits():
    """yield_strength = -1 gave "exceeds yield / 2 = -5e-07 MPa"; youngs_modulus = 1e-300 a traceback (issue 32)."""
    from graspopt._checks import MATERIAL_RANGES

    good = {"name": "x", "density": 7850.0, "youngs_modulus": 2e11, "poisson_ratio": 0.3, "yield_strength": 2.5e8}
    for key, bad in (("yield_strength", -1.0), ("yield_strength", 0.0), ("youngs_modulus", 1e-300),
                     ("youngs_modulus", 1e30), ("density", 1e-9), ("density", 1e9), ("density", True)):
        low, high, unit = MATERIAL_RANGES[key]
        with pytest.raises(go.GraspoptError, match=fr"material\.{key}: .*" + re.escape(f"[{low:g}, {high:g}] {unit}")):
            go.Material(**{**good, key: bad})
    assert np.isnan(go.Material(**{**good, "yield_strength": float("nan")}).yield_strength)  # unknown
    for material in ("steel", "stainless", "aluminium"):  # the presets are inside
        go.Material(**vars(go.part.MATERIALS[material]))


def test_parts_beyond_the_coordinate_range_are_refused():
    mesh = go.shapes.sheet(width=1.0, n_faces=50)
    for scale, message in ((1e-9, r"below the limit of 1e-06 m"), (1e7, r"beyond the limit of 1e\+06 m")):
        moved = mesh.copy()
        moved.vertices *= scale
        with pytest.raises(go.GraspoptError, match=message):
            go.Part(moved, thickness=0.002 * min(scale, 1.0))
