"""Tests of graspopt.fem.layout: the exact batched layout evaluator (the search: tests/test_layouts.py)."""

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.fem.layout import LayoutEvaluator

@pytest.fixture(scope="module")
def sheet():
    return go.load_problem("sheet").part


@pytest.fixture(scope="module")
def evaluator(sheet):
    return LayoutEvaluator(sheet, np.arange(0, len(sheet.mesh.faces), 7))


def _random_layouts(count, n_sites, n, seed):
    rng = np.random.default_rng(seed)
    return np.stack([rng.choice(n_sites, n, replace=False) for _ in range(count)])


def test_evaluator_equals_stress_on_the_same_mesh(sheet, evaluator):
    layouts = _random_layouts(4, len(evaluator.points), 4, seed=3)
    result = evaluator.evaluate(layouts)
    size = evaluator.element_size
    for row, layout in enumerate(layouts):
        grasp = sheet.grasp(evaluator.faces[layout])
        exact = go.stress(sheet, grasp, element_size=size, pad_element_size=size)
        assert np.array_equal(np.flatnonzero(exact.held), np.unique(np.concatenate([evaluator.held[i] for i in layout])))
        np.testing.assert_allclose(result.max_deflection[row], exact.max_deflection, rtol=1e-7)
        np.testing.assert_allclose(result.max_von_mises[row], exact.max_von_mises, rtol=1e-7)
        np.testing.assert_allclose(result.max_von_mises_sheet[row], exact.max_von_mises_sheet, rtol=1e-7)


def test_evaluator_field_is_the_stress_field(sheet, evaluator):
    layout = np.array([0, 20, 40, 60])
    displacement, valid = evaluator.displacements(layout[None])
    size = evaluator.element_size
    exact = go.stress(sheet, sheet.grasp(evaluator.faces[layout]), element_size=size, pad_element_size=size)
    translation = displacement[:, 0].reshape(-1, 6, 6)[:, :3].transpose(2, 0, 1)
    assert valid.all()
    np.testing.assert_allclose(translation, exact.displacement, atol=1e-9 * np.abs(exact.displacement).max())


def test_batch_equals_loop(evaluator):
    layouts = _random_layouts(11, len(evaluator.points), 3, seed=5)
    batched = evaluator.evaluate(layouts, batch=4)
    for row, layout in enumerate(layouts):
        single = evaluator.evaluate(layout)
        np.testing.assert_allclose(batched.max_deflection[row], single.max_deflection[0], rtol=1e-10)
        np.testing.assert_allclose(batched.max_von_mises[row], single.max_von_mises[0], rtol=1e-10)
    sag_only = evaluator.evaluate(layouts, stress=False, batch=64)
    np.testing.assert_allclose(sag_only.max_deflection, batched.max_deflection, rtol=1e-10)
    assert np.isnan(sag_only.max_von_mises).all()


def test_invariant_under_rotation_of_part_and_candidates(sheet):
    rotation = trimesh.transformations.rotation_matrix(0.7, [0.3, -0.5, 0.8])[:3, :3]
    moved = sheet.mesh.copy()
    moved.vertices = moved.vertices @ rotation.T
    rotated = go.Part(moved, thickness=sheet.thickness, material=sheet.material)
    faces = np.arange(0, len(sheet.mesh.faces), 9)
    points = np.asarray(sheet.face_centroids)[faces]
    normals = np.asarray(sheet.mesh.face_normals)[faces]
    accelerations = go.GRAVITY * np.array([[0, 0, -1.0], [1.0, 0, 0], [0, 0.6, 0.8]])
    # no refinement: scikit-fem's refinement of tie-length edges can fall differently once rotated
    size = 1.01 * sheet.mesh.edges_unique_length.max()
    here = LayoutEvaluator(sheet, points, normals=normals, accelerations=accelerations, element_size=size)
    there = LayoutEvaluator(rotated, points @ rotation.T, normals=normals @ rotation.T,
                            accelerations=accelerations @ rotation.T, element_size=size)
    layouts = _random_layouts(6, len(points), 4, seed=2)
    a, b = here.evaluate(layouts), there.evaluate(layouts)
    np.testing.assert_allclose(a.max_deflection, b.max_deflection, rtol=1e-6)
    np.testing.assert_allclose(a.max_von_mises, b.max_von_mises, rtol=1e-6)


def test_a_layout_missing_a_piece_is_invalid_not_a_crash():
    square = trimesh.creation.box(extents=[0.2, 0.2, 0.0])
    plate = trimesh.Trimesh([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0], [0, 0.2, 0]], [[0, 1, 2], [0, 2, 3]])
    other = plate.copy()
    other.vertices = other.vertices + [0.5, 0, 0]
    part = go.Part(trimesh.util.concatenate([plate, other]), thickness=0.002)
    sites = np.array([[0.03, 0.03, 0], [0.17, 0.17, 0], [0.53, 0.03, 0], [0.67, 0.17, 0.0]])
    evaluator = LayoutEvaluator(part, sites, normals=np.tile([0, 0, 1.0], (4, 1)), element_size=0.05)
    result = evaluator.evaluate([[0, 1], [0, 2], [2, 3]])
    assert result.valid.tolist() == [False, True, False]
    assert np.isinf(result.max_deflection[0]).all() and np.isfinite(result.max_deflection[1]).all()
    del square


def test_bounded_pads_are_exact_for_the_nodes_they_hold(sheet, evaluator):
    bounded = LayoutEvaluator(sheet, evaluator.faces, pad_nodes=40)
    union = np.unique(np.concatenate(bounded.held))
    assert bounded.pad_nodes == 40 and len(union) <= 40
    for few, whole, point in zip(bounded.held, evaluator.held, bounded.points):
        near = np.linalg.norm(bounded.mesh.vertices[few] - point, axis=1) <= bounded.pad_radius * (1 + 1e-9)
        assert len(few) >= 1 and (np.isin(few, whole).all() if near.all() else len(few) == 1)
    # against a direct solve of the same mesh with those vertices held (all six unknowns each)
    layouts = _random_layouts(3, len(bounded.points), 4, seed=7)
    result = bounded.evaluate(layouts, stress=False)
    mesh = bounded.mesh
    for row, layout in enumerate(layouts):
        held = np.zeros((len(mesh.vertices), 6), dtype=bool)
        held[np.concatenate([bounded.held[i] for i in layout])] = True
        displacement, _ = bounded.model.solve(mesh, held.ravel(), bounded._forces)
        sag = np.linalg.norm(displacement.reshape(-1, 6, displacement.shape[1])[:, :3], axis=1).max(axis=0)
        np.testing.assert_allclose(result.max_deflection[row], sag, rtol=1e-7)
    # "auto" leaves pads that fit whole, and bounds them on a fine mesh
    coarse = LayoutEvaluator(sheet, evaluator.faces[:20], pad_nodes="auto")
    assert coarse.pad_nodes is None and all(np.array_equal(a, b) for a, b in zip(coarse.held, evaluator.held))
    tile = go.Part(trimesh.Trimesh([[0, 0, 0], [0.08, 0, 0], [0.08, 0.08, 0], [0, 0.08, 0]], [[0, 1, 2], [0, 2, 3]]),
                   thickness=0.002)
    fine = LayoutEvaluator(tile, np.array([[0.02, 0.02, 0], [0.06, 0.05, 0]]), normals=[[0, 0, 1.0]] * 2,
                           pad_nodes="auto", element_size=0.004)
    # the whole patches, as go.stress holds them on the same mesh
    whole = go.stress(tile, go.Grasp(fine.points, fine.normals), element_size=0.004, pad_element_size=0.004).held
    assert whole.sum() > 2 * 24 and fine.pad_nodes is not None
    union = np.unique(np.concatenate(fine.held))
    assert len(union) <= fine.pad_nodes and len(union) < whole.sum() and whole[union].all()
    with pytest.raises(ValueError, match="pad_nodes"):
        LayoutEvaluator(sheet, evaluator.faces[:5], pad_nodes="some")
