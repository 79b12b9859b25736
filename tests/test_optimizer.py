import numpy as np
import pytest
import trimesh
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import graspopt as go
from graspopt.optimizer import SurfaceWalker


# -- meshes -----------------------------------------------------------------------------------
def grid_sheet(cells=8, size=1.0):
    """A size x size square in z = 0 split into 2 * cells^2 triangles."""
    x = np.linspace(0.0, size, cells + 1)
    u, v = np.meshgrid(x, x, indexing="ij")
    vertices = np.column_stack([u.ravel(), v.ravel(), np.zeros(u.size)])
    index = np.arange(u.size).reshape(u.shape)
    a, b, c, d = index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return go.Part(trimesh.Trimesh(vertices, faces, process=False), thickness=0.002)


def prism(sides=12, radius=0.2, length=1.0, rings=9):
    """An open regular prism around the z axis (a faceted tube), side faces split into triangles."""
    angle = 2 * np.pi * np.arange(sides) / sides
    z = np.linspace(0.0, length, rings)
    vertices = np.array([[radius * np.cos(t), radius * np.sin(t), h] for h in z for t in angle])
    faces = []
    for r in range(rings - 1):
        for s in range(sides):
            a, b = r * sides + s, r * sides + (s + 1) % sides
            faces += [[a, b, b + sides], [a, b + sides, a + sides]]
    return go.Part(trimesh.Trimesh(vertices, np.array(faces), process=False), thickness=0.002)


def point_on_prism(sides, radius, arc, height):
    """The point at perimeter distance ``arc`` (from vertex 0, counter-clockwise) and height z."""
    angle = 2 * np.pi * np.arange(sides + 1) / sides
    corners = radius * np.stack([np.cos(angle), np.sin(angle)], 1)
    side = 2 * radius * np.sin(np.pi / sides)
    arc = arc % (sides * side)
    k = int(arc // side)
    xy = corners[k] + (arc - k * side) / side * (corners[k + 1] - corners[k])
    return np.array([xy[0], xy[1], height])


def locate(part, point):
    """(face, barycentric) of a point on the mesh, by trimesh (independent of the walker)."""
    _, _, face = trimesh.proximity.closest_point(part.mesh, [point])
    bary = trimesh.triangles.points_to_barycentric(part.triangles[face], [point])[0]
    return int(face[0]), bary


# -- SDQM gradient ----------------------------------------------------------------------------
def central_difference(points, lengths, h=1e-6):
    gradient = np.zeros_like(points)
    for index in np.ndindex(points.shape):
        plus, minus = points.copy(), points.copy()
        plus[index] += h
        minus[index] -= h
        gradient[index] = (go.sdqm(plus, lengths) - go.sdqm(minus, lengths)) / (2 * h)
    return gradient


def well_separated(points):
    sigma = go.principal_deviations(points)
    return sigma[-1] > 0.05 * sigma[0] and np.all(np.diff(sigma) < -0.05 * sigma[0])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.sampled_from([4, 5, 7, 10]))
def test_sdqm_gradient_matches_central_differences(seed, n):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n, 3)) * [2.0, 1.0, 0.5]
    lengths = rng.uniform(0.5, 3.0, size=3)
    assume(well_separated(points))  # away from repeated or zero deviations, where SDQM has kinks
    quality, gradient = go.optimizer.sdqm_gradient(points, lengths)
    assert quality == pytest.approx(go.sdqm(points, lengths), rel=1e-12)
    np.testing.assert_allclose(gradient, central_difference(points, lengths), rtol=1e-5, atol=1e-8)


def test_sdqm_gradient_is_batched_and_2d():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(6, 5, 2))
    quality, gradient = go.optimizer.sdqm_gradient(points, [2.0, 1.0])
    np.testing.assert_allclose(quality, go.sdqm(points, [2.0, 1.0]), rtol=1e-12)
    for g in range(6):
        np.testing.assert_allclose(gradient[g], central_difference(points[g], [2.0, 1.0]), rtol=1e-5, atol=1e-8)


def test_sdqm_gradient_on_flat_contacts_is_the_in_plane_derivative():
    """A flat sheet: the third deviation is 0 and stays 0 in the plane, so its term is 0."""
    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(size=(6, 2)), np.zeros(6)])
    lengths = [1.0, 0.7, 0.002]
    _, gradient = go.optimizer.sdqm_gradient(points, lengths)
    numeric = central_difference(points, lengths)
    np.testing.assert_allclose(gradient[:, :2], numeric[:, :2], rtol=1e-5, atol=1e-8)
    np.testing.assert_array_equal(gradient[:, 2], 0.0)
    # three contacts are always coplanar: every direction, also out of their plane, agrees
    triangle = rng.normal(size=(3, 3))
    np.testing.assert_allclose(go.optimizer.sdqm_gradient(triangle, lengths)[1], central_difference(triangle, lengths),
                               rtol=1e-5, atol=1e-8)


def test_sdqm_gradient_at_tied_deviations_is_the_central_derivative():
    """At sigma_1 = sigma_2 with different weights SDQM has a kink: the mean-weight gradient is
    what a central difference measures (the average of the two one-sided slopes)."""
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    lengths = [2.0, 1.0]
    _, gradient = go.optimizer.sdqm_gradient(square, lengths)
    rng = np.random.default_rng(0)
    h = 1e-7  # the odd part of the kink leaves an O(h) error in the central difference
    for _ in range(5):
        e = rng.normal(size=square.shape)
        value = go.sdqm(square, lengths)
        forward = (go.sdqm(square + h * e, lengths) - value) / h
        backward = (value - go.sdqm(square - h * e, lengths)) / h
        scale = np.linalg.norm(gradient) * np.linalg.norm(e)
        assert abs(forward - backward) > 1e-3 * scale  # a real kink along e
        assert (gradient * e).sum() == pytest.approx(0.5 * (forward + backward), abs=1e-6 * scale)


def test_register_gradient_validates():
    with pytest.raises(ValueError, match="name"):
        go.optimizer.register_gradient("nonsense", go.optimizer.sdqm_gradient)
    with pytest.raises(ValueError, match="name"):
        go.optimizer.register_gradient("lbw", go.optimizer.sdqm_gradient)
    with pytest.raises(ValueError, match="function"):
        go.optimizer.register_gradient("sdqm", None)


# -- walking ----------------------------------------------------------------------------------
def test_walk_on_a_flat_grid_is_a_straight_line():
    part = grid_sheet(cells=10)
    walker = SurfaceWalker(part)
    start = np.array([0.13, 0.21, 0.0])
    face, bary = locate(part, start)
    step = np.array([0.61, 0.47, 0.0])
    faces, b, stopped, length = walker.walk([face], [bary], [step])
    np.testing.assert_allclose(part.point_at(faces, b)[0], start + step, atol=1e-12)
    assert not stopped[0] and length[0] == pytest.approx(np.linalg.norm(step), rel=1e-12)


def test_long_helical_walk_around_a_prism_matches_the_unrolled_strip():
    sides, radius = 12, 0.2
    part = prism(sides, radius, length=1.0, rings=9)
    walker = SurfaceWalker(part)
    side = 2 * radius * np.sin(np.pi / sides)
    # start on the first side face, a quarter way along its bottom ring of faces
    start_arc, start_z = 0.3 * side, 0.1
    start = point_on_prism(sides, radius, start_arc, start_z)
    face, bary = locate(part, start)
    # 1.4 turns around while climbing 0.7 m: dozens of faces
    around, climb = 1.4 * sides * side, 0.7
    tangent = np.cross(part.face_normals[face], [0.0, 0.0, 1.0])
    tangent *= np.sign(tangent @ np.array([-start[1], start[0], 0.0]))  # counter-clockwise
    step = around * tangent / np.linalg.norm(tangent) + [0.0, 0.0, climb]
    faces, b, stopped, length, paths = walker.walk([face], [bary], [step], return_path=True)
    assert not stopped[0]
    assert np.all(b >= 0) and b.sum() == pytest.approx(1.0, abs=1e-12)
    landed = part.point_at(faces, b)[0]
    np.testing.assert_allclose(landed, point_on_prism(sides, radius, start_arc + around, start_z + climb), atol=1e-9)
    path = paths[0]
    assert len(path) > 2 * sides  # it really crossed many faces
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() == pytest.approx(np.hypot(around, climb), rel=1e-9)
    assert length[0] == pytest.approx(np.hypot(around, climb), rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_walks_on_a_curved_mesh_stay_on_the_surface(seed):
    part = _bowl()
    walker = SurfaceWalker(part)
    rng = np.random.default_rng(seed)
    faces, bary = part.sample_surface(8, seed=rng)
    steps = rng.normal(size=(8, 3)) * 0.4  # up to about a metre on a 1 m bowl: many faces
    new_faces, new_bary, stopped, length, paths = walker.walk(faces, bary, steps, return_path=True)
    assert np.all(new_bary >= 0) and np.allclose(new_bary.sum(1), 1.0, atol=1e-12)
    assert np.all((new_faces >= 0) & (new_faces < len(part.mesh.faces)))
    tangent = walker.tangent(faces, steps)
    for k, path in enumerate(paths):
        walked = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
        assert walked == pytest.approx(length[k], rel=1e-9, abs=1e-12)
        if not stopped[k]:
            assert walked == pytest.approx(np.linalg.norm(tangent[k]), rel=1e-9)
        else:
            assert walked <= np.linalg.norm(tangent[k]) * (1 + 1e-9)
            # it stopped on a free edge
            assert part.edge_distance(path[-1:])[0] < 1e-9
        # every vertex of the path is on the mesh
        _, distance, _ = trimesh.proximity.closest_point(part.mesh, path)
        assert distance.max() < 1e-9


_BOWL = []


def _bowl():
    if not _BOWL:
        _BOWL.append(go.load_problem("bowl").part)
    return _BOWL[0]


def test_walk_stops_at_blocked_faces_and_validates():
    part = grid_sheet(cells=4)
    blocked = np.flatnonzero(part.face_centroids[:, 0] > 0.5)
    walker = SurfaceWalker(part, blocked_faces=blocked)
    face = int(np.argmin(np.linalg.norm(part.face_centroids - [0.1, 0.4, 0.0], axis=1)))
    faces, b, stopped, _ = walker.walk([face], [[1 / 3] * 3], [[2.0, 0.0, 0.0]])
    assert stopped[0] and part.point_at(faces, b)[0, 0] == pytest.approx(0.5, abs=1e-12)
    with pytest.raises(ValueError, match="steps"):
        walker.walk([face], [[1 / 3] * 3], [[np.nan, 0.0, 0.0]])
    with pytest.raises(ValueError, match="faces"):
        walker.walk([len(part.mesh.faces)], [[1 / 3] * 3], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="blocked_faces"):
        SurfaceWalker(part, blocked_faces=[-1])


# -- the optimiser ----------------------------------------------------------------------------
def corners_found(points, corners, tol):
    distance = np.linalg.norm(points[:, None, :2] - np.asarray(corners)[None, :, :2], axis=-1)
    return np.all(distance.min(axis=0) < tol) and np.all(distance.min(axis=1) < tol)


def test_four_clamps_on_a_unit_square_go_to_the_corners():
    """sigma_1 + sigma_2 <= sqrt(2 trace C) <= 1 on the unit square, with equality only at the
    four corners: the known maximiser, SDQM = 1/3 with lengths (1, 1, t)."""
    part = grid_sheet(cells=8)
    result = go.optimize(part, 4, seed=0, inset=0.0)
    assert result.method == "optimize" and result.feasible
    assert corners_found(result.grasp.points, [[0, 0], [1, 0], [1, 1], [0, 1]], 1e-3)
    assert result.quality == pytest.approx(1 / 3, abs=1e-4)
    assert result.quality == pytest.approx(go.sdqm(result.grasp.points, part.lengths), rel=1e-12)
    history = [h["quality"] for h in result.history]
    assert all(b >= a for a, b in zip(history, history[1:]))


def test_a_keep_out_corner_is_avoided():
    part = grid_sheet(cells=8)
    keep_out = go.SphereRegion([1.0, 1.0, 0.0], 0.25)
    constraints = go.Constraints(keep_out=[keep_out])
    result = go.optimize(part, 4, constraints=constraints, seed=0)
    assert result.feasible and constraints.check(part, result.grasp).ok
    assert np.all(keep_out.signed_distance(result.grasp.points) > 0)
    inset = 0.5 * constraints.clamp.pad_size - constraints.max_pad_overhang  # the pads stay on the sheet
    assert corners_found(result.grasp.points[np.argsort(-keep_out.signed_distance(result.grasp.points))[:3]],
                         [[inset, inset], [1 - inset, inset], [inset, 1 - inset]], 0.01)
    assert result.quality < 1 / 3
    # faces as keep-out: the walker cannot enter them
    faces = np.flatnonzero(np.linalg.norm(part.face_centroids - [1.0, 1.0, 0.0], axis=1) < 0.3)
    by_face = go.optimize(part, 4, constraints=go.Constraints(keep_out=[faces]), seed=0)
    assert by_face.feasible and not np.isin(by_face.grasp.faces, faces).any()


@pytest.mark.parametrize("name, n", [("bowl", 4), ("tube", 5)])
def test_result_is_feasible_and_beats_its_starts(name, n):
    part = go.load_problem(name).part
    constraints = go.Constraints()
    result = go.optimize(part, n, constraints=constraints, seed=3)
    assert result.feasible and go.Constraints().check(part, result.grasp).ok
    starts = go.sample(part, n, m=300, constraints=go.Constraints(), seed=3)
    assert result.quality > starts.quality
    again = go.optimize(part, n, constraints=go.Constraints(), seed=3)
    np.testing.assert_array_equal(again.grasp.faces, result.grasp.faces)
    np.testing.assert_array_equal(again.grasp.barycentric, result.grasp.barycentric)


def test_an_impossible_problem_is_reported_infeasible():
    part = grid_sheet(cells=4)
    everywhere = go.Constraints(keep_out=[go.BoxRegion([-1, -1, -1], [2, 2, 1])])
    empty = go.optimize(part, 3, constraints=everywhere, seed=0)
    assert empty.grasp is None and not empty.feasible and "no feasible start" in empty.message
    start = part.grasp([0, 10, 20])
    stuck = go.optimize(part, 3, constraints=everywhere, start=start)
    assert not stuck.feasible and "infeasible" in stuck.message
    assert not everywhere.check(part, stuck.grasp).ok


class CentroidsOnly(go.Constraints):
    """Constraints whose exact check accepts only face-centroid grasps (the batch check is lenient)."""

    def check(self, part, grasp):
        report = super().check(part, grasp)
        at_centroids = grasp.barycentric is None or np.allclose(grasp.barycentric, 1 / 3)
        return go.Feasibility(report.ok and at_centroids, report.violations, report.clearances, report.clearance)


def test_a_final_grasp_failing_the_exact_check_falls_back_to_the_best_start():
    part = grid_sheet(cells=8)
    result = go.optimize(part, 3, constraints=CentroidsOnly(), seed=0)
    assert result.feasible and "best feasible start" in result.message
    np.testing.assert_allclose(result.grasp.barycentric, 1 / 3)
    best_start = go.sample(part, 3, m=300, constraints=go.Constraints(), seed=0)
    assert result.quality == pytest.approx(best_start.quality, rel=1e-12)


def test_user_start_is_improved():
    part = grid_sheet(cells=8)
    start = part.grasp([5, 40, 77, 100], np.full((4, 3), 1 / 3))
    result = go.optimize(part, 4, start=start, inset=0.0)
    assert result.quality > go.sdqm(start.points, part.lengths)
    assert result.drawn == 0 and len(result.qualities) == 1


def test_optimize_validates_its_arguments():
    part = grid_sheet(cells=2)
    with pytest.raises(ValueError, match="measure"):
        go.optimize(part, 3, measure="lbw")
    with pytest.raises(ValueError, match="n_clamps"):
        go.optimize(part, 1)
    with pytest.raises(ValueError, match="start"):
        go.optimize(part, 3, start=part.grasp([0, 1]))
    with pytest.raises(ValueError, match="start"):
        go.optimize(part, 2, start=go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2))
    with pytest.raises(ValueError, match="constraints"):
        go.optimize(part, 3, constraints="default")
    with pytest.raises(ValueError, match="step"):
        go.optimize(part, 3, step=-1.0)


def test_an_infeasible_user_start_that_sdqm_pushes_outward_becomes_feasible():
    part = grid_sheet(cells=8)
    constraints = go.Constraints()  # 0.1 m throat: the centre of the square is out of reach
    centre = int(np.argmin(np.linalg.norm(part.face_centroids - [0.5, 0.5, 0.0], axis=1)))
    corners = [int(np.argmin(np.linalg.norm(part.face_centroids - c, axis=1)))
               for c in ([0, 0, 0], [1, 0, 0], [0, 1, 0])]
    start = part.grasp(corners + [centre], np.full((4, 3), 1 / 3))
    assert not constraints.check(part, start).ok
    result = go.optimize(part, 4, constraints=constraints, start=start)
    assert result.feasible and constraints.check(part, result.grasp).ok


def test_a_start_far_out_of_reach_is_repaired():
    """On the 3 m tube only faces within 0.1 m of the open ends can hold a clamp: a start in
    the middle is 1.5 m out of reach and must walk to the ends first."""
    part = go.load_problem("tube").part
    constraints = go.Constraints()
    middle = np.argsort(np.abs(part.face_centroids[:, 0] - part.center_mass[0]))[[0, 7, 15, 22]]
    start = part.grasp(middle, np.full((4, 3), 1 / 3))
    assert part.edge_distance(start.points).min() > 1.0
    result = go.optimize(part, 4, constraints=constraints, start=start, max_iter=200)
    assert result.feasible and constraints.check(part, result.grasp).ok
    assert np.all(part.edge_distance(result.grasp.points) <= constraints.clamp.throat_depth)


def test_a_coarse_mesh_whose_centroids_cannot_hold_the_pads_starts_from_surface_points():
    """A fan of triangles (a 0.2 m square, one centre vertex): every centroid lies L/6 = 33 mm
    from the edge, too near for 90 mm pads (36 mm at least), while points inside the faces can
    hold them; the optimizer starts from random surface points and keeps the pads on the sheet."""
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * 0.2
    boundary = np.concatenate([corners[i] + np.linspace(0, 1, 4, endpoint=False)[:, None] * (corners[(i + 1) % 4] - corners[i])
                               for i in range(4)])
    vertices = np.c_[np.r_[[[0.1, 0.1]], boundary], np.zeros(len(boundary) + 1)]
    faces = np.array([[0, 1 + i, 1 + (i + 1) % len(boundary)] for i in range(len(boundary))])
    part = go.Part(trimesh.Trimesh(vertices, faces, process=False), thickness=0.002)
    constraints = go.Constraints(clamp=go.ClampModel(pad_size=0.09, jaw_width=0.03))
    assert not constraints.contact_feasible(part, np.arange(len(faces))).any()
    assert go.sample(part, 2, m=50, seed=0, constraints=constraints).grasp is None
    result = go.optimize(part, 2, constraints=constraints, seed=0, m=50)
    assert result.feasible and constraints.check(part, result.grasp).ok
    assert result.grasp.barycentric is not None
    overhang = go.constraints.pad_overhang(part, result.grasp.points, constraints.clamp)
    assert np.all(overhang <= constraints.max_pad_overhang + 1e-12)
