import re

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.path import Path as PolygonPath

import graspopt as go
from graspopt import shapes

# A triangle is well shaped when its smallest angle is at least 20 degrees (the classic
# quality bound of Delaunay refinement); slivers have a few degrees.
MIN_ANGLE_DEG = 20.0


def shoelace(ring):
    x, y = np.asarray(ring, float).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def boundary_loops(mesh):
    edges = mesh.edges_sorted
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    free = unique[counts == 1]
    if len(free) == 0:
        return 0
    nodes, inverse = np.unique(free, return_inverse=True)
    inverse = inverse.reshape(-1, 2)
    graph = scipy.sparse.coo_matrix((np.ones(len(free)), (inverse[:, 0], inverse[:, 1])), shape=(len(nodes),) * 2)
    return scipy.sparse.csgraph.connected_components(graph, directed=False)[0]


def assert_good_mesh(mesh):
    """Valid open surface, no slivers, near-uniform areas so face sampling is area-fair."""
    assert isinstance(mesh, trimesh.Trimesh)
    assert len(mesh.faces) > 0 and np.all(np.isfinite(mesh.vertices))
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    assert counts.max() <= 2, "non-manifold edge"
    assert mesh.is_winding_consistent
    assert boundary_loops(mesh) >= 1, "a sheet-metal mid-surface is open"
    assert len(mesh.split(only_watertight=False)) == 1, "one connected body"
    angles = np.degrees(trimesh.triangles.angles(mesh.triangles))
    assert angles.min() >= MIN_ANGLE_DEG
    areas = mesh.area_faces
    assert areas.min() > 0
    assert areas.std() / areas.mean() <= 0.5
    # picking faces uniformly (their centroids) must not bias the sample's centre
    bias = np.linalg.norm(mesh.triangles_center.mean(axis=0) - go.Part(mesh).center_mass)
    assert bias <= 0.02 * mesh.extents.max()


@pytest.mark.parametrize("name", ["sheet", "ellipse", "bowl", "tube", "bracket"])
def test_generators_make_good_meshes_deterministically(name):
    mesh = shapes.GENERATORS[name]()
    assert_good_mesh(mesh)
    again = shapes.GENERATORS[name]()
    assert np.array_equal(mesh.vertices, again.vertices) and np.array_equal(mesh.faces, again.faces)


def test_sheet_is_flat_with_the_paper_face_count_and_its_outline_area():
    mesh = shapes.sheet(width=2.0)
    assert 450 <= len(mesh.faces) <= 600
    assert np.all(mesh.vertices[:, 2] == 0)
    assert np.all(mesh.face_normals[:, 2] > 0.999)
    assert mesh.area == pytest.approx(4.0 * shoelace(shapes._SHEET_OUTLINE), rel=1e-12)
    assert mesh.extents[:2] == pytest.approx([2.0, 1.28])
    assert boundary_loops(mesh) == 1


@pytest.mark.parametrize("faces", [200, 509, 2000])
def test_face_count_follows_the_request(faces):
    assert abs(len(shapes.sheet(n_faces=faces).faces) - faces) <= 0.05 * faces


def test_ellipse_has_the_paper_extents_and_the_folded_depth():
    fold, radius, width = 60.0, 0.25, 2.0
    part = go.Part(shapes.ellipse(length=4.0, width=width, fold_deg=fold, bend_radius=radius))
    phi = np.radians(fold / 2)
    # half width after the fold r sin(phi) + (b - r phi) cos(phi) = width / 2, solved for b
    b = (width / 2 - radius * np.sin(phi)) / np.cos(phi) + radius * phi
    depth = radius * (1 - np.cos(phi)) + (b - radius * phi) * np.sin(phi)
    assert part.lengths == pytest.approx([4.0, 2.0, depth], rel=0.01)
    # folding is isometric: the area is the flat ellipse's (less the polygon's chord loss)
    assert part.area == pytest.approx(np.pi * 2.0 * b, rel=0.01)


def test_flat_ellipse_is_planar():
    mesh = shapes.ellipse(fold_deg=0.0)
    assert np.ptp(mesh.vertices[:, 2]) == 0
    assert mesh.extents[:2] == pytest.approx([4.0, 2.0])


def test_bowl_lies_on_its_sphere():
    diameter, depth = 1.2, 0.3
    mesh = shapes.bowl(diameter=diameter, depth=depth)
    rim = diameter / 2
    radius = (rim**2 + depth**2) / (2 * depth)  # sphere through the bottom and the rim
    distance = np.linalg.norm(mesh.vertices - [0, 0, radius], axis=1)
    assert distance == pytest.approx(np.full(len(distance), radius), rel=1e-12)
    assert mesh.extents[:2] == pytest.approx([diameter, diameter], rel=1e-12)
    # the lowest vertex sits within one triangle's sag h^2 / 2R of the bottom (h: 2 x edge)
    edge = np.sqrt(mesh.area_faces.mean() / (np.sqrt(3) / 4))
    assert mesh.extents[2] == pytest.approx(depth, abs=(2 * edge) ** 2 / (2 * radius))
    # spherical cap area 2 pi R h; inscribed flat triangles lose a little
    assert mesh.area == pytest.approx(2 * np.pi * radius * depth, rel=0.02)
    assert boundary_loops(mesh) == 1
    assert_good_mesh(mesh)


def test_hemisphere_is_allowed_and_deeper_is_refused():
    assert_good_mesh(shapes.bowl(diameter=1.0, depth=0.5, n_faces=400))
    with pytest.raises(ValueError, match="depth"):
        shapes.bowl(diameter=1.0, depth=0.6)


def test_tube_is_an_open_cylinder_with_outward_normals():
    length, diameter = 2.0, 0.4
    mesh = shapes.tube(length=length, diameter=diameter, n_faces=600)
    radial = np.linalg.norm(mesh.vertices[:, 1:], axis=1)
    assert radial == pytest.approx(np.full(len(radial), diameter / 2), rel=1e-12)
    assert mesh.vertices[:, 0].min() == 0 and mesh.vertices[:, 0].max() == pytest.approx(length)
    centers = mesh.triangles_center
    assert np.all(np.einsum("ij,ij->i", mesh.face_normals[:, 1:], centers[:, 1:]) > 0)
    assert boundary_loops(mesh) == 2
    part = go.Part(mesh)
    free_x = part.free_edge_segments[..., 0]
    assert np.all((free_x == 0) | np.isclose(free_x, length))
    assert mesh.area == pytest.approx(np.pi * diameter * length, rel=0.05)


def test_flat_pattern_keeps_area_and_folds_by_the_angle():
    outline = [[0, 0], [0.3, 0], [0.3, 0.2], [0, 0.2]]
    hole = shapes._circle((0.1, 0.1), 0.03, 16)
    mesh = shapes.flat_pattern(outline, [hole], bends=[(0.2, 90.0, 0.0)], n_faces=400)
    assert mesh.area == pytest.approx(0.06 - shoelace(hole), rel=1e-12)
    # the base keeps +z, the flange beyond the fold line turns up: its normal is -x
    base = np.isclose(mesh.face_normals, [0, 0, 1]).all(axis=1)
    flange = np.isclose(mesh.face_normals, [-1, 0, 0]).all(axis=1)
    assert np.all(base | flange) and base.any() and flange.any()
    assert np.all(mesh.triangles_center[base, 0] < 0.2) and np.all(mesh.triangles_center[flange, 2] > 0)
    assert mesh.bounds == pytest.approx(np.array([[0, 0, 0], [0.2, 0.2, 0.1]]))
    assert boundary_loops(mesh) == 2
    assert_good_mesh(mesh)


def test_a_u_bend_of_radius_r_closes_at_height_2r():
    radius = 0.05
    zone = np.pi * radius
    outline = [[0, 0], [0.6, 0], [0.6, 0.2], [0, 0.2]]
    mesh = shapes.flat_pattern(outline, bends=[(0.3, 180.0, radius)], n_faces=600)
    far = mesh.vertices[mesh.vertices[:, 2] > 2 * radius - 1e-9]
    assert mesh.vertices[:, 2].max() == pytest.approx(2 * radius)
    # the returning flange is 0.3 - zone / 2 long, from the arc's end back towards x = 0
    assert far[:, 0].min() == pytest.approx(0.0, abs=1e-12)
    assert mesh.vertices[:, 0].max() == pytest.approx(0.3 - zone / 2 + radius)
    # flat triangles on the arc are chords: an edge spanning the angle d = edge / r loses
    # at most d^2 / 24 of its length, only inside the zone (of area zone x 0.2)
    edge = 2 * np.sqrt(mesh.area_faces.mean() / (np.sqrt(3) / 4))
    loss = (zone * 0.2 / 0.12) * (edge / radius) ** 2 / 24
    assert 0.12 * (1 - loss) <= mesh.area <= 0.12


def test_bracket_flanges_are_perpendicular_and_holes_are_free_edges():
    mesh = shapes.bracket()
    normals = mesh.face_normals
    flat = np.isclose(normals[:, 2], 1.0)
    upright = np.isclose(normals[:, 0], -1.0)
    assert flat.sum() > 0.2 * len(normals) and upright.sum() > 0.2 * len(normals)
    assert boundary_loops(mesh) == 4  # outline, two holes, slot
    assert mesh.extents[1] == pytest.approx(0.2)


@pytest.mark.parametrize(
    "call, key",
    [
        (lambda: shapes.sheet(width=-1.0), "width"),
        (lambda: shapes.sheet(width="wide"), "width"),
        (lambda: shapes.sheet(n_faces=1.5), "n_faces"),
        (lambda: shapes.ellipse(fold_deg=150.0), "fold_deg"),
        (lambda: shapes.ellipse(bend_radius=-0.1), "bend_radius"),
        (lambda: shapes.tube(diameter=0.0), "diameter"),
        (lambda: shapes.bracket(hole_diameter=0.1), "hole_diameter"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0]]), "outline"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [2, 0]]), "outline"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [np.nan, 1]]), "outline"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [1, 1]], holes=[shapes._circle((3, 3), 0.1, 8)]), "holes"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [1, 1], [0, 1]], bends=[(0.4, 90, 0.1), (0.5, 90, 0.1)]), "bends"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [1, 1], [0, 1]], bends=[(0.5, 0, 0.0)]), "bends"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [1, 1], [0, 1]], bends=[(0.5, 90)]), "bends"),
        (lambda: shapes.flat_pattern([[0, 0], [1, 0], [1, 1], [0, 1]], min_angle=40), "min_angle"),
        (lambda: shapes.random_part(-1), "seed"),
        (lambda: shapes.random_part(1.5), "seed"),
        (lambda: shapes.random_part(0, size_range=(2.0, 1.0)), "size_range"),
        (lambda: shapes.planar_polygon([[0, 0], [1, 1], [1, 0], [0, 1]]), "vertices"),
        (lambda: shapes.planar_polygon(n_points=5), "n_points"),
    ],
)
def test_bad_arguments_name_the_argument(call, key):
    with pytest.raises(ValueError, match=key):
        call()


# -- random parts ---------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_random_part_is_a_valid_part_in_the_size_range(seed):
    mesh = shapes.random_part(seed)
    assert_good_mesh(mesh)
    largest = go.Part(mesh).lengths[0]
    assert 0.1 * (1 - 1e-9) <= largest <= 4.0 * (1 + 1e-9)
    assert abs(len(mesh.faces) - 500) <= 50


def test_random_part_is_deterministic_per_seed():
    for seed in (0, 1, 12345):
        a, b = shapes.random_part(seed), shapes.random_part(seed)
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)


def test_random_parts_vary_across_seeds():
    meshes = [shapes.random_part(seed) for seed in range(40)]
    sizes = np.array([go.Part(m).lengths[0] for m in meshes])
    assert len(np.unique(sizes.round(6))) == len(meshes)
    assert sizes.min() < 0.3 and sizes.max() > 2.0  # log-uniform over 0.1 .. 4 m
    loops = np.array([boundary_loops(m) for m in meshes])
    assert (loops == 1).any() and (loops > 1).any()  # with and without holes
    # flat ones (planar) and formed ones (bent, rolled, domed)
    depth = np.array([np.ptp((m.vertices - m.vertices.mean(0)) @ go.Part(m).frame[2]) for m in meshes])
    relative = depth / sizes
    assert (relative < 1e-9).any() and (relative > 0.05).any()
    # several kinds of forming: normals all parallel (flat), or spread
    spread = np.array([np.linalg.eigvalsh(np.cov(m.face_normals.T)).max() for m in meshes])
    assert (spread < 1e-12).any() and (spread > 0.05).any()


def test_random_part_options():
    mesh = shapes.random_part(3, n_faces=200, size_range=(1.0, 1.0), holes=False)
    assert go.Part(mesh).lengths[0] == pytest.approx(1.0)
    assert boundary_loops(mesh) == 1
    assert abs(len(mesh.faces) - 200) <= 20


# -- the planar object ----------------------------------------------------------------------
def test_planar_polygon_has_355_uniform_boundary_points_with_inward_normals():
    planar = shapes.planar_polygon()
    outline = planar.outline
    assert planar.points.shape == (355, 2) and planar.normals.shape == (355, 2)
    assert np.linalg.norm(planar.normals, axis=1) == pytest.approx(np.ones(355))
    # on the boundary
    a, b = outline, np.roll(outline, -1, axis=0)
    rel = planar.points[:, None] - a[None]
    d = b - a
    t = np.clip((rel * d).sum(-1) / (d * d).sum(-1), 0, 1)
    distance = np.linalg.norm(rel - t[..., None] * d, axis=-1).min(axis=1)
    assert distance.max() < 1e-12
    # inward: a small step along the normal enters the polygon, a step against it leaves
    path = PolygonPath(outline)
    step = 1e-4
    assert path.contains_points(planar.points + step * planar.normals).all()
    assert not path.contains_points(planar.points - step * planar.normals).any()
    # uniform: the spacing along the boundary varies by less than one point per edge
    gaps = np.linalg.norm(np.roll(planar.points, -1, axis=0) - planar.points, axis=1)
    perimeter = np.linalg.norm(b - a, axis=1).sum()
    assert gaps.max() / gaps.min() < 1.15
    assert gaps.mean() == pytest.approx(perimeter / 355, rel=0.01)


def test_planar_corners_are_excluded_exactly_at_the_polygon_corners():
    planar = shapes.planar_polygon()
    corners = planar.points[planar.corner]
    assert len(corners) == len(planar.outline)
    assert np.all(np.min(np.linalg.norm(corners[:, None] - planar.outline[None], axis=-1), axis=1) == 0)
    assert set(planar.candidates) == set(np.flatnonzero(~planar.corner))
    assert len(planar.candidates) == 355 - len(planar.outline)


def test_collinear_vertices_are_not_corners():
    square_with_midpoint = [[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]]
    planar = shapes.planar_polygon(square_with_midpoint, n_points=40)
    assert planar.corner.sum() == 4


def test_planar_mass_properties_match_closed_forms_and_are_rotation_invariant():
    rectangle = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float)
    planar = shapes.planar_polygon(rectangle, n_points=100)
    assert planar.area == pytest.approx(4.0)
    assert planar.center_mass == pytest.approx([2.0, 0.5])
    assert planar.lengths == pytest.approx([4.0, 1.0])
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    default = shapes.planar_polygon()
    turned = shapes.planar_polygon(default.outline @ rotation.T + [3.0, -1.0])
    assert turned.lengths == pytest.approx(default.lengths)
    assert turned.area == pytest.approx(default.area)
    assert turned.center_mass == pytest.approx(rotation @ default.center_mass + [3.0, -1.0])


def test_planar_grasp_is_a_batch_of_point_contacts():
    planar = shapes.planar_polygon()
    indices = planar.candidates[[[0, 100, 200], [10, 120, 300]]]
    grasp = planar.grasp(indices, mu=0.4)
    assert grasp.points.shape == (2, 3, 2)
    assert grasp.contact == "point" and grasp.mu == 0.4
    assert np.allclose(grasp.normals, planar.normals[indices])
    with pytest.raises(ValueError, match="indices"):
        planar.grasp([0, 1, 400])


def test_planar_scaled_changes_lengths_not_normals():
    planar = shapes.planar_polygon()
    cm = planar.scaled(100.0)
    assert cm.lengths == pytest.approx(100 * planar.lengths)
    assert np.array_equal(cm.normals, planar.normals)


# -- bounds on what a user can ask a generator for (issue 18) ------------------------------


GENERATOR_CALLS = {
    "sheet": go.shapes.sheet,
    "ellipse": go.shapes.ellipse,
    "bowl": go.shapes.bowl,
    "tube": go.shapes.tube,
    "bracket": go.shapes.bracket,
    "random_part": lambda **kw: go.shapes.random_part(0, **kw),
}


@pytest.mark.parametrize("name", sorted(GENERATOR_CALLS))
def test_face_counts_beyond_the_mesh_file_cap_are_refused_at_once(name):
    # was: n_faces = 100000000 ran 85 s and took 5.8 GB before a RuntimeError
    limit = go.meshfile.MAX_FACES
    with pytest.raises(go.GraspoptError, match=f"n_faces: 100000000 is more than the limit of {limit}"):
        GENERATOR_CALLS[name](n_faces=100_000_000)


def test_flat_pattern_face_cap():
    with pytest.raises(go.GraspoptError, match="n_faces: .*limit of 200000"):
        go.shapes.flat_pattern([[0, 0], [1, 0], [1, 1]], n_faces=200_001)


@pytest.mark.parametrize("value", [1e300, 1e7, 1e-300, 1e-7])
def test_lengths_outside_the_generator_range_name_the_argument(value):
    # was: width = 1e300 gave "cannot convert float NaN to integer"
    with pytest.raises(go.GraspoptError, match=r"width: .* outside the generators' range \[1e-06, 1e\+06\]"):
        go.shapes.sheet(width=value)
    with pytest.raises(go.GraspoptError, match="length: .*outside"):
        go.shapes.tube(length=value)
    with pytest.raises(go.GraspoptError, match="diameter: .*outside"):
        go.shapes.bowl(diameter=value)
    with pytest.raises(go.GraspoptError, match="bends\\[0\\]: x and radius must be at most"):
        go.shapes.flat_pattern([[0, 0], [1, 0], [1, 1]], bends=[(0.5, 90, 1e300)])


def test_generators_work_at_the_ends_of_the_length_range():
    for width in (1e-5, 1e5):
        mesh = go.shapes.sheet(width=width, n_faces=100)
        assert np.isclose(mesh.extents.max(), width, rtol=1e-9)


def test_planar_polygon_point_and_coordinate_limits():
    from graspopt.planar import MAX_COORDINATE, MAX_POINTS, planar_polygon

    with pytest.raises(go.GraspoptError, match=f"n_points: 1000000000.0 is more than the limit of {MAX_POINTS}"):
        planar_polygon(n_points=1e9)  # was: MemoryError
    assert len(planar_polygon(n_points=MAX_POINTS).points) == MAX_POINTS
    message = f"vertices: a coordinate of 1e+300 is beyond the limit of {MAX_COORDINATE:g}"
    with pytest.raises(go.GraspoptError, match=re.escape(message)):
        planar_polygon([[0, 0], [1e300, 0], [0, 1]])
