"""Validation of graspopt.stress against beam theory, refinement, and invariances."""

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import graspopt as go
from graspopt.forces import GRAVITY
from graspopt.fem import gravity_accelerations

skfem = pytest.importorskip("skfem")


def grid_sheet(length, width, nx, ny, height=None):
    """Triangulated rectangle [0, length] x [0, width]; height(x, y) bends it."""
    x, y = np.meshgrid(np.linspace(0, length, nx + 1), np.linspace(0, width, ny + 1), indexing="ij")
    z = np.zeros_like(x) if height is None else height(x, y)
    vertices = np.c_[x.ravel(), y.ravel(), z.ravel()]
    index = np.arange(len(vertices)).reshape(nx + 1, ny + 1)
    a, b, c, d = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
    faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
    return trimesh.Trimesh(vertices, faces, process=False)


def cylinder_patch(radius, angle, length, n_around, n_along):
    """Part of a cylinder about the x axis, the arc centred on -z."""
    x, theta = np.meshgrid(
        np.linspace(0, length, n_along + 1), np.linspace(-angle / 2, angle / 2, n_around + 1), indexing="ij"
    )
    vertices = np.c_[x.ravel(), radius * np.sin(theta).ravel(), -radius * np.cos(theta).ravel()]
    index = np.arange(len(vertices)).reshape(n_along + 1, n_around + 1)
    a, b, c, d = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
    faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
    return trimesh.Trimesh(vertices, faces, process=False)


def corner_grasp(part, inset):
    """Four clamps inset from the corners of the part's bounding box, on the surface."""
    lo, hi = part.mesh.bounds
    corners = np.array(
        [[lo[0] + inset, lo[1] + inset], [hi[0] - inset, lo[1] + inset], [hi[0] - inset, hi[1] - inset], [lo[0] + inset, hi[1] - inset]]
    )
    rays = np.c_[corners, np.full(4, hi[2] + 1.0)]
    points, _, faces = part.mesh.ray.intersects_location(rays, np.tile([0.0, 0.0, -1.0], (4, 1)), multiple_hits=False)
    return go.Grasp(points, part.mesh.face_normals[faces])


# -- beam theory ---------------------------------------------------------------------------
def test_cantilever_strip_matches_beam_theory():
    length, width, thickness = 0.3, 0.02, 0.002
    part = go.Part(grid_sheet(length, width, 15, 2), thickness=thickness)
    # two pads on the root edge clamp the whole width (x up to ~11 mm)
    grasp = go.Grasp([[0.0, 0.005, 0.0], [0.0, 0.015, 0.0]], [[0.0, 0.0, 1.0]] * 2)
    result = go.stress(part, grasp, loads=[[0.0, 0.0, -GRAVITY]], pad_radius=0.012)
    x = result.location[0, 0]
    # statically determinate: M(x) = q (L - x)^2 / 2 with q = rho g w t, sigma = 6 M / (w t^2)
    rho = part.material.density
    beam = 3.0 * rho * GRAVITY * (length - x) ** 2 / thickness
    assert result.max_von_mises[0] == pytest.approx(beam, rel=0.10)
    # the maximum is at the root, just outside the exclusion zone, on a face of the sheet
    assert 0.036 <= x <= 0.05
    assert abs(abs(result.location[0, 2]) - thickness / 2) < 1e-9
    # tip deflection of the beam clamped at the pad edge (x0 ~ 11 mm): q l^4 / (8 E I)
    free = length - 0.0115
    inertia = width * thickness**3 / 12
    tip = rho * GRAVITY * width * thickness * free**4 / (8 * part.material.youngs_modulus * inertia)
    assert result.max_displacement[0] == pytest.approx(tip, rel=0.10)


def test_single_clamp_holds_sheet_as_cantilever():
    part = go.Part(grid_sheet(0.2, 0.05, 8, 2), thickness=0.002)
    grasp = go.Grasp([[0.0, 0.025, 0.0], [0.0, 0.025, 0.0]], [[0.0, 0.0, 1.0]] * 2)  # one pad, twice
    result = go.stress(part, grasp, loads=[[0.0, 0.0, -GRAVITY]])
    assert np.isfinite(result.max_von_mises).all() and result.max_von_mises[0] > 0


# -- mesh refinement -----------------------------------------------------------------------
def refinement_change(part, grasp, coarse_size=None):
    """Relative change of the worst case when every element is halved (pads quartered)."""
    coarse = go.stress(part, grasp, element_size=coarse_size)
    fine = go.stress(part, grasp, element_size=(coarse_size or part.lengths[0] / 15) / 2, pad_element_size=0.0025)
    assert fine.n_dofs > 2 * coarse.n_dofs
    return abs(fine.worst - coarse.worst) / fine.worst


def test_flat_plate_converges_under_refinement():
    part = go.Part(grid_sheet(0.15, 0.1, 6, 4), thickness=0.002)
    assert refinement_change(part, corner_grasp(part, 0.02)) < 0.05  # default mesh


def test_cylindrical_shell_converges_under_refinement():
    # facets of 3.75 degrees: the part's kinks are part of its geometry, so they must be small
    part = go.Part(cylinder_patch(0.1, np.pi / 2, 0.15, 24, 6), thickness=0.002)
    theta = np.array([-1, 1, 1, -1]) * np.pi / 4 * 0.7
    points = np.c_[[0.02, 0.02, 0.13, 0.13], 0.1 * np.sin(theta), -0.1 * np.cos(theta)]
    normals = np.c_[np.zeros(4), -np.sin(theta), np.cos(theta)]
    assert refinement_change(part, go.Grasp(points, normals), coarse_size=0.02) < 0.05


# -- exact properties ----------------------------------------------------------------------
#: A coarse mesh: the exact properties below hold on any mesh.
COARSE = dict(element_size=0.04, pad_element_size=0.01)


@pytest.fixture(scope="module")
def plate_case():
    part = go.Part(grid_sheet(0.16, 0.12, 4, 3), thickness=0.002, material="aluminium")
    return part, corner_grasp(part, 0.0213)


def test_fully_clamped_part_has_no_stress(plate_case):
    part, grasp = plate_case
    held_everywhere = go.stress(part, grasp, pad_radius=0.5, exclusion=0.0, **COARSE)
    assert np.all(held_everywhere.field == 0.0)
    assert np.all(held_everywhere.max_displacement == 0.0)
    assert np.all(np.isnan(held_everywhere.max_von_mises))  # nothing lies outside the pads


def test_zero_load_gives_zero_stress(plate_case):
    part, grasp = plate_case
    result = go.stress(part, grasp, loads=np.zeros((2, 3)), **COARSE)
    assert np.all(result.field == 0.0) and np.all(result.max_von_mises == 0.0)


def test_stress_is_linear_in_the_load(plate_case):
    part, grasp = plate_case
    loads = np.array([[1.0, 2.0, -9.0], [0.0, 0.0, 3.0]])
    single = go.stress(part, grasp, loads=loads, **COARSE)
    doubled = go.stress(part, grasp, loads=loads, factor=2.0, **COARSE)
    np.testing.assert_allclose(doubled.max_von_mises, 2 * single.max_von_mises, rtol=1e-9)
    np.testing.assert_allclose(doubled.field, 2 * single.field, rtol=1e-9, atol=1e-9 * single.field.max())
    # opposite loads give the same von Mises field
    np.testing.assert_allclose(single.field, go.stress(part, grasp, loads=-loads, **COARSE).field, rtol=1e-9)


def test_six_gravity_cases_are_the_default(plate_case):
    part, grasp = plate_case
    by_name = go.stress(part, grasp, loads="gravity", factor=5.0, **COARSE)
    by_array = go.stress(part, grasp, loads=gravity_accelerations(5.0), **COARSE)
    np.testing.assert_allclose(by_name.max_von_mises, by_array.max_von_mises)
    np.testing.assert_allclose(go.stress(part, grasp, **COARSE).max_von_mises * 5, by_name.max_von_mises, rtol=1e-9)
    assert by_name.loads.shape == (6, 3)
    # bending (out of plane) stresses the plate far more than the in-plane cases
    assert by_name.max_von_mises[4] > 10 * by_name.max_von_mises[:4].max()


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_rotating_everything_leaves_stress_unchanged(plate_case, seed):
    part, grasp = plate_case
    rotation = Rotation.random(random_state=seed).as_matrix()
    loads = np.array([[0.0, 0.0, -9.81], [3.0, -1.0, 0.5]])
    moved = go.Part(
        trimesh.Trimesh(part.mesh.vertices @ rotation.T, part.mesh.faces, process=False),
        thickness=part.thickness,
        material=part.material,
    )
    moved_grasp = go.Grasp(grasp.points @ rotation.T, grasp.normals @ rotation.T)
    before = go.stress(part, grasp, loads=loads, **COARSE)
    after = go.stress(moved, moved_grasp, loads=loads @ rotation.T, **COARSE)
    np.testing.assert_allclose(after.max_von_mises, before.max_von_mises, rtol=1e-6)
    np.testing.assert_allclose(after.location, before.location @ rotation.T, atol=1e-9)


def test_stiffness_matches_scikit_fem_vector_form():
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from graspopt.fem.solid import _elasticity_system

    mesh = skfem.MeshTet().refined(1).with_defaults()
    lam, mu = lame_parameters(200e9, 0.3)
    scalar = skfem.Basis(mesh, skfem.ElementTetP2(), intorder=2)
    blocked, _ = _elasticity_system(skfem, scalar, lam, mu)
    vector = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()), intorder=2)
    reference = linear_elasticity(lam, mu).assemble(vector)
    # vector-basis dof (node i, component c) -> blocked index c * n + i
    order = np.empty(vector.N, dtype=int)
    order[vector.nodal_dofs.T.ravel()] = (np.arange(3)[None] * scalar.N + scalar.nodal_dofs[0][:, None]).ravel()
    order[vector.edge_dofs.T.ravel()] = (np.arange(3)[None] * scalar.N + scalar.edge_dofs[0][:, None]).ravel()
    difference = blocked[order][:, order] - reference
    assert abs(difference).max() <= 1e-9 * abs(reference).max()


# -- bad input -----------------------------------------------------------------------------
def test_bad_input_is_refused_clearly(plate_case):
    part, grasp = plate_case
    with pytest.raises(ValueError, match="single grasp"):
        go.stress(part, go.Grasp(np.stack([grasp.points] * 2), np.stack([grasp.normals] * 2)))
    with pytest.raises(ValueError, match="clamps"):
        go.stress(part, go.Grasp(grasp.points, grasp.normals, contact="point"))
    with pytest.raises(ValueError, match="accelerations"):
        go.stress(part, grasp, loads=np.zeros((6, 6)))
    with pytest.raises(ValueError, match="loads"):
        go.stress(part, grasp, loads="wind")
    with pytest.raises(ValueError, match="pad_radius"):
        go.stress(part, grasp, pad_radius=0.0)
    with pytest.raises(ValueError, match=r"points\[1\]"):
        go.stress(part, go.Grasp(grasp.points + [[0, 0, 0], [0, 0, 0.5], [0, 0, 0], [0, 0, 0]], grasp.normals))


def test_piece_without_clamp_is_refused():
    sheet = grid_sheet(0.1, 0.1, 2, 2)
    apart = trimesh.Trimesh(sheet.vertices + [0.3, 0.0, 0.0], sheet.faces)
    part = go.Part(trimesh.util.concatenate([sheet, apart]))
    grasp = go.Grasp([[0.02, 0.02, 0.0], [0.08, 0.08, 0.0]], [[0.0, 0.0, 1.0]] * 2)
    with pytest.raises(ValueError, match="held by no clamp"):
        go.stress(part, grasp)


# -- process point loads -------------------------------------------------------------------
def test_point_load_vector_totals_the_force_near_the_point():
    from graspopt.fem.solid import _point_load_vector, _prism_tets

    sheet = grid_sheet(0.1, 0.06, 10, 6)
    vertices, faces = np.asarray(sheet.vertices), np.asarray(sheet.faces)
    half = np.tile([0.0, 0.0, 0.001], (len(vertices), 1))
    solid = skfem.MeshTet1(np.r_[vertices - half, vertices + half].T, _prism_tets(faces, len(vertices)).T)
    scalar = skfem.Basis(solid, skfem.ElementTetP2(), intorder=2)
    point, force, radius = np.array([0.043, 0.031, 0.0]), np.array([3.0, -4.0, 12.0]), 0.012
    loads = _point_load_vector(skfem, solid, vertices, faces, [{"force": force, "point": point}], radius)
    nodal = loads.reshape(3, scalar.N)
    np.testing.assert_allclose(nodal.sum(axis=1), force, rtol=1e-12)
    # a uniform spread: every component is the same weighting of the nodes, centred near the point
    weights = nodal[2] / force[2]
    np.testing.assert_allclose(nodal, np.outer(force, weights), atol=1e-12 * abs(force).max())
    centroid = scalar.doflocs @ weights
    assert np.linalg.norm(centroid - point) < radius
    loaded = np.flatnonzero(weights)
    assert np.linalg.norm(scalar.doflocs[:, loaded].T - point, axis=1).max() < radius + 0.015  # one element


def test_clamps_balance_weight_and_point_loads(plate_case):
    part, grasp = plate_case
    accelerations = np.array([[0.0, 0.0, -9.81], [4.0, -2.0, 1.0]])
    tools = [
        {"force": np.array([0.0, 0.0, -30.0]), "point": np.array([0.08, 0.06, 0.0])},
        {"force": np.array([5.0, 2.0, 0.0]), "point": np.array([0.12, 0.03, 0.0005])},
    ]
    result = go.stress(part, grasp, loads=accelerations, point_loads=tools, **COARSE)
    applied = part.mass * accelerations + tools[0]["force"] + tools[1]["force"]
    np.testing.assert_allclose(result.reaction_force, -applied, atol=1e-6 * abs(applied).max())
    assert len(result.point_loads) == 2 and result.load_radius == result.pad_radius
    np.testing.assert_array_equal(result.point_loads[1]["point"], tools[1]["point"])


def test_cantilever_with_tip_load_matches_beam_theory():
    length, width, thickness, force = 0.3, 0.02, 0.002, 2.0
    part = go.Part(grid_sheet(length, width, 15, 2), thickness=thickness)
    grasp = go.Grasp([[0.0, 0.005, 0.0], [0.0, 0.015, 0.0]], [[0.0, 0.0, 1.0]] * 2)
    tip = 0.295
    result = go.stress(
        part, grasp, loads=np.zeros((1, 3)), pad_radius=0.012, load_radius=0.005,
        point_loads=[{"force": [0.0, 0.0, -force], "point": [tip, width / 2, 0.0]}],
    )  # fmt: skip
    # statically determinate: M(x) = F (x_F - x), sigma = 6 M / (w t^2) on the faces
    def beam(x):
        return 6.0 * force * (tip - x) / (width * thickness**2)

    # sections between the root exclusion and the tip: each triangle's largest stress is at
    # its corner nearest the root
    section_x = result.mesh.triangles[:, :, 0].min(axis=1)
    between = (section_x > 0.06) & (section_x < 0.22)
    assert between.sum() >= 30
    np.testing.assert_allclose(result.field[0, between], beam(section_x[between]), rtol=0.10)
    x = result.location[0, 0]
    assert 0.036 <= x <= 0.05  # at the root, just outside the exclusion zone
    assert result.max_von_mises[0] == pytest.approx(beam(x), rel=0.10)
    # tip deflection of the beam clamped at the pad edge (x0 ~ 11.5 mm): F l^3 / (3 E I)
    free = tip - 0.0115
    deflection = force * free**3 / (3 * part.material.youngs_modulus * width * thickness**3 / 12)
    assert -result.displacement[0, :, 2].min() == pytest.approx(deflection, rel=0.10)
    np.testing.assert_allclose(result.reaction_force[0], [0.0, 0.0, force], atol=1e-6)


def test_point_loads_superpose_on_every_case(plate_case):
    part, grasp = plate_case
    accelerations = np.array([[0.0, 0.0, -9.81], [3.0, 0.0, 2.0]])
    point = [0.09, 0.05, 0.0]
    tool = [{"force": [1.0, -2.0, -20.0], "point": point}]
    # a zero force at the same point gives the same mesh, so the fields can be added node by node
    no_tool = [{"force": [0.0, 0.0, 0.0], "point": point}]
    weight_only = go.stress(part, grasp, loads=accelerations, point_loads=no_tool, **COARSE)
    tool_only = go.stress(part, grasp, loads=np.zeros((1, 3)), point_loads=tool, **COARSE)
    together = go.stress(part, grasp, loads=accelerations, point_loads=tool, **COARSE)
    np.testing.assert_array_equal(together.mesh.vertices, weight_only.mesh.vertices)
    scale = abs(together.displacement).max()
    assert abs(tool_only.displacement).max() > 0.5 * scale  # the tool dominates: a real test
    expected = weight_only.displacement + tool_only.displacement[0]
    np.testing.assert_allclose(together.displacement, expected, rtol=0, atol=1e-9 * scale)
    # factor scales the accelerations, not the process loads
    doubled = go.stress(part, grasp, loads=accelerations, factor=2.0, point_loads=tool, **COARSE)
    expected = 2.0 * weight_only.displacement + tool_only.displacement[0]
    np.testing.assert_allclose(doubled.displacement, expected, rtol=0, atol=1e-9 * scale)
    # the neighbourhood of the load point is left out of the maxima, like the pads
    reach = together.load_radius + together.load_exclusion
    assert together.load_exclusion == together.exclusion
    assert np.all(np.linalg.norm(together.location - point, axis=1) > reach)
    centroids = together.mesh.triangles_center
    assert together.excluded[np.linalg.norm(centroids - point, axis=1) < reach - 0.02].all()
    patch_only = go.stress(part, grasp, loads=accelerations, point_loads=tool, load_exclusion=0.0, **COARSE)
    np.testing.assert_array_equal(patch_only.field, together.field)  # the same solution
    assert np.all(patch_only.max_von_mises >= together.max_von_mises)
    assert np.linalg.norm(patch_only.location - point, axis=1).min() < reach  # now counted


def test_bad_point_loads_are_refused_clearly(plate_case):
    part, grasp = plate_case
    good = {"force": [0.0, 0.0, -1.0], "point": [0.08, 0.06, 0.0]}
    cases = [
        ([good, {"force": [np.nan, 0.0, 0.0], "point": [0.08, 0.06, 0.0]}], r"point_loads\[1\]\['force'\].*NaN"),
        ([{"force": [0.0, 0.0, -1.0], "point": [0.08, 0.06, 0.3]}], r"point_loads\[0\]: the point lies 0.3 m"),
        ([{"force": [0.0, -1.0], "point": [0.08, 0.06, 0.0]}], r"point_loads\[0\]\['force'\].*shape \(3,\)"),
        ([{"force": [0.0, 0.0, -1.0], "point": [[0.08, 0.06, 0.0]]}], r"point_loads\[0\]\['point'\].*shape"),
        ([{"force": [0.0, 0.0, -1.0]}], r"point_loads\[0\].*keys"),
        ([{"force": "down", "point": [0.08, 0.06, 0.0]}], r"point_loads\[0\]\['force'\]"),
        ([[0.0, 0.0, -1.0]], r"point_loads\[0\].*keys"),
        (good, r"point_loads: expected a sequence"),
    ]
    for point_loads, message in cases:
        with pytest.raises(ValueError, match=message):
            go.stress(part, grasp, point_loads=point_loads, **COARSE)
    with pytest.raises(ValueError, match="load_radius"):
        go.stress(part, grasp, point_loads=[good], load_radius=-1.0, **COARSE)
    with pytest.raises(ValueError, match="load_exclusion"):
        go.stress(part, grasp, point_loads=[good], load_exclusion=np.nan, **COARSE)
