import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

import graspopt as go
from graspopt.quality import symmetric_eigenvalues


finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
point_sets = st.integers(3, 9).flatmap(lambda n: arrays(float, (n, 3), elements=finite))


def spread(points):
    centered = points - points.mean(axis=0)
    return np.linalg.svd(centered, compute_uv=False)


# ---------------------------------------------------------------------------------- SDQM
def test_sdqm_rectangle_corners_by_hand():
    # corners of a 2 x 1 rectangle: deviations (1, 0.5, 0), lengths (2, 1, t)
    corners = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]]
    assert go.sdqm(corners, [2, 1, 0.001]) == pytest.approx((1 / 2 + 0.5 / 1 + 0) / 3)


def test_sdqm_equilateral_triangle_by_hand():
    # three points on a circle of radius r: covariance r^2/2 in the plane
    r = 0.7
    angles = 2 * np.pi * np.arange(3) / 3
    pts = np.stack([r * np.cos(angles), r * np.sin(angles), np.zeros(3)], axis=1)
    expected = (r / math.sqrt(2) / 2.0 + r / math.sqrt(2) / 1.0 + 0) / 3
    assert go.sdqm(pts, [1.0, 2.0, 0.5]) == pytest.approx(expected)  # lengths get sorted


def test_sdqm_2d_square_and_segment():
    assert go.sdqm([[0, 0], [1, 0], [0, 1], [1, 1]], [1, 1]) == pytest.approx(0.5)
    # two points at distance 2 along x: deviations (1, 0)
    assert go.sdqm([[-1, 5], [1, 5]], [4, 1]) == pytest.approx((1 / 4) / 2)


def test_sdqm_maximum_is_one_for_corner_grasp_of_box_diagonal_pairs():
    # 8 corners of a box with extents b: deviation b/2 along each axis, so SDQM = 1/2
    b = np.array([3.0, 2.0, 1.0])
    corners = np.array(list(itertools.product(*[(-x / 2, x / 2) for x in b])))
    assert go.sdqm(corners, b) == pytest.approx(0.5)


@settings(max_examples=60, deadline=None)
@given(point_sets, st.integers(0, 2**31 - 1))
def test_sdqm_rotation_translation_permutation_invariance(points, seed):
    rng = np.random.default_rng(seed)
    rotation = Rotation.random(random_state=seed).as_matrix()
    moved = points @ rotation.T + rng.normal(size=3) * 5
    moved = moved[rng.permutation(len(points))]
    lengths = np.array([20.0, 10.0, 5.0])
    scale = max(spread(points)[0], 1e-3)
    # absolute accuracy of a principal deviation is ~sqrt(eps) * scale (eigenvalue error eps * scale^2)
    assert go.sdqm(moved, lengths) == pytest.approx(go.sdqm(points, lengths), abs=1e-7 * scale + 1e-12)


def test_sdqm_batch_equals_loop(rng):
    pts = rng.normal(size=(200, 5, 3))
    lengths = np.array([3.0, 2.0, 1.0])
    batch = go.sdqm(pts, lengths)
    loop = np.array([go.sdqm(p, lengths) for p in pts])
    np.testing.assert_allclose(batch, loop, rtol=1e-12)
    assert batch.shape == (200,)
    assert go.sdqm(pts.reshape(20, 10, 5, 3), lengths).shape == (20, 10)


def test_sdqm_matches_lapack_svd(rng):
    pts = rng.normal(size=(500, 4, 3)) * rng.uniform(0.1, 10, size=(500, 1, 3))
    lengths = np.array([4.0, 2.0, 1.0])
    centered = pts - pts.mean(axis=1, keepdims=True)
    deviations = np.linalg.svd(centered, compute_uv=False) / np.sqrt(4)
    expected = (deviations / lengths).mean(axis=1)
    np.testing.assert_allclose(go.sdqm(pts, lengths), expected, rtol=1e-9)


def test_symmetric_eigenvalues_match_lapack(rng):
    a = rng.normal(size=(1000, 3, 3))
    sym = a + np.swapaxes(a, 1, 2)
    np.testing.assert_allclose(symmetric_eigenvalues(sym), np.linalg.eigvalsh(sym)[:, ::-1], atol=1e-12)
    # repeated and zero eigenvalues
    np.testing.assert_allclose(symmetric_eigenvalues(np.diag([2.0, 2.0, 0.0])), [2, 2, 0], atol=1e-14)
    np.testing.assert_allclose(symmetric_eigenvalues(np.zeros((3, 3))), [0, 0, 0])
    sym2 = sym[:, :2, :2]
    np.testing.assert_allclose(symmetric_eigenvalues(sym2), np.linalg.eigvalsh(sym2)[:, ::-1], atol=1e-12)


def test_sdqm_errors():
    with pytest.raises(ValueError, match="points"):
        go.sdqm([[0, 0, np.nan], [1, 0, 0]], [1, 1, 1])
    with pytest.raises(ValueError, match="points"):
        go.sdqm([[0, 0, 0]], [1, 1, 1])
    with pytest.raises(ValueError, match="points"):
        go.sdqm([[0, 0, 0, 0], [1, 0, 0, 0]], [1, 1, 1])
    with pytest.raises(ValueError, match="lengths"):
        go.sdqm([[0, 0, 0], [1, 0, 0]], [1, 1])
    with pytest.raises(ValueError, match="lengths"):
        go.sdqm([[0, 0, 0], [1, 0, 0]], [1, 0, 1])
    with pytest.raises(ValueError, match="lengths"):
        go.sdqm([[0, 0, 0], [1, 0, 0]], lengths="abc")
    with pytest.raises(ValueError, match="seed"):
        go.agp([[0, 0, 0], [1, 0, 0], [0, 1, 1], [1, 1, 0]], plane="random", seed="a")


# ----------------------------------------------------------------------------------- AGP
def test_agp_triangle_and_planar_hull():
    assert go.agp([[0, 0, 0], [3, 0, 0], [0, 4, 0]]) == pytest.approx(6.0)
    assert go.agp([[0, 0], [3, 0], [0, 4]]) == pytest.approx(6.0)
    # interior point does not change the hull area; collinear points on edges neither
    square = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [1, 0], [2, 1]]
    assert go.agp(square) == pytest.approx(4.0)


def test_agp_degenerate_cases_are_zero():
    assert go.agp([[0, 0, 0], [1, 1, 1]]) == 0.0
    assert go.agp([[0, 0, 0], [1, 0, 0], [2, 0, 0]]) == 0.0
    assert go.agp([[0, 0], [1, 1], [2, 2], [3, 3]]) == pytest.approx(0.0, abs=1e-12)
    assert go.agp([[0, 0], [0, 0], [0, 0], [0, 0]]) == 0.0
    # coincident points do not double count
    assert go.agp([[0, 0], [1, 0], [1, 0], [0, 1], [0, 1]]) == pytest.approx(0.5)


def test_hull_area_matches_qhull(rng):
    for n in (4, 5, 7, 12):
        pts = rng.normal(size=(100, n, 2))
        expected = np.array([ConvexHull(p).volume for p in pts])
        np.testing.assert_allclose(go.quality.hull_area_2d(pts), expected, rtol=1e-10)


def test_agp_pca_plane_is_frame_invariant_and_exact_for_planar_sets(rng):
    pts2 = rng.normal(size=(50, 6, 2))
    pts3 = np.concatenate([pts2, np.zeros((50, 6, 1))], axis=2)
    rotation = Rotation.random(random_state=3).as_matrix()
    moved = pts3 @ rotation.T + [1.0, -2.0, 3.0]
    np.testing.assert_allclose(go.agp(moved), go.quality.hull_area_2d(pts2), rtol=1e-9)


def test_agp_random_plane_is_seeded_and_uses_a_contact_triple(rng):
    pts = rng.normal(size=(30, 5, 3))
    a = go.agp(pts, plane="random", seed=7)
    np.testing.assert_array_equal(a, go.agp(pts, plane="random", seed=7))
    # for coplanar contacts every triple spans the same plane
    flat = pts.copy()
    flat[..., 2] = 0.0
    np.testing.assert_allclose(go.agp(flat, plane="random", seed=1), go.agp(flat), rtol=1e-9)
    with pytest.raises(ValueError, match="plane"):
        go.agp(pts, plane="best")


def test_agp_batch_equals_loop(rng):
    pts = rng.normal(size=(40, 6, 3))
    np.testing.assert_allclose(go.agp(pts), [go.agp(p) for p in pts], rtol=1e-12)


# ----------------------------------------------------------------------------------- MSV
def explicit_grasp_matrix(points, center, length):
    blocks = []
    for p in points:
        r = (p - center) / length
        s = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        blocks.append(np.vstack([np.eye(3), s]))
    return np.hstack(blocks)


def test_msv_equals_explicit_smallest_singular_value(rng):
    for n in (3, 4, 7):
        pts = rng.normal(size=(n, 3))
        g = go.Grasp(pts, rng.normal(size=(n, 3)))
        center = pts.mean(axis=0)
        length = np.linalg.norm(pts - center, axis=1).max()
        expected = np.linalg.svd(explicit_grasp_matrix(pts, center, length), compute_uv=False)[-1]
        assert go.msv(g) == pytest.approx(expected, rel=1e-9)
        raw = np.linalg.svd(explicit_grasp_matrix(pts, center, 1.0), compute_uv=False)[-1]
        assert go.msv(g, torque_scale=1.0) == pytest.approx(raw, rel=1e-9)


def test_msv_of_two_or_collinear_clamps_is_zero():
    assert go.msv(go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2)) == 0.0
    assert go.msv(go.Grasp([[0, 0, 0], [1, 0, 0], [3, 0, 0]], [[0, 0, 1]] * 3)) == 0.0



def test_msv_of_random_collinear_grasps_far_from_the_origin_is_zero(rng):
    # collinear contacts cannot resist a torque about their line: G has rank 5 exactly, and
    # round-off in a base offset up to 100 must not leak through as a small positive MSV
    for n in (2, 3, 4, 5):
        count = 500
        base = rng.uniform(-100, 100, size=(count, 1, 3))
        direction = rng.normal(size=(count, 1, 3))
        direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
        t = rng.uniform(-2, 2, size=(count, n, 1))
        g = go.Grasp(base + t * direction, rng.normal(size=(count, n, 3)))
        assert np.all(go.msv(g) == 0.0), n
        assert np.all(go.msv(g, torque_scale=1.0) == 0.0), n
    # the same grasps moved off their line a little are full rank again
    bent = g.points.copy()
    bent[:, 0] += 0.1 * np.cross(direction[:, 0], rng.normal(size=(count, 3)))
    assert np.all(go.msv(go.Grasp(bent, g.normals)) > 0)

def test_msv_batch_equals_loop(rng):
    g = go.Grasp(rng.normal(size=(30, 4, 3)), rng.normal(size=(30, 4, 3)))
    np.testing.assert_allclose(go.msv(g), [go.msv(g[i]) for i in range(30)], rtol=1e-12)


# ----------------------------------------------------------------------------- LBW / VGW
def independent_hull_metrics(wrenches, qhull_options="Qt"):
    """Facet distances and volume from a triangulated hull, without Qhull's equations."""
    hull = ConvexHull(wrenches, qhull_options=qhull_options)
    inside = wrenches.mean(axis=0)
    distances, volume = [], 0.0
    for simplex in hull.simplices:
        vertices = wrenches[simplex]
        system = np.hstack([vertices, np.ones((len(vertices), 1))])
        _, singular, basis = np.linalg.svd(system)
        if singular[-1] < 1e-9 * singular[0]:  # degenerate piece of a triangulated facet
            continue
        plane = basis[-1]  # a.x + b = 0 through the facet
        a, b = plane[:-1], plane[-1]
        if a @ inside + b > 0:
            a, b = -a, -b
        distances.append(-b / np.linalg.norm(a))
        volume += abs(np.linalg.det(vertices - inside)) / math.factorial(wrenches.shape[1])
    return min(distances), volume


def clamp_grasp(rng, n, batch=()):
    return go.Grasp(rng.normal(size=batch + (n, 3)), rng.normal(size=batch + (n, 3)), mu=0.4, cone_edges=6)


def test_lbw_and_vgw_equal_independent_hull_computation(rng):
    for n in (3, 4):
        g = clamp_grasp(rng, n)
        distance, volume = independent_hull_metrics(g.primitive_wrenches())
        assert go.lbw(g) == pytest.approx(distance, rel=1e-7)
        assert go.vgw(g) == pytest.approx(volume, rel=1e-7)


def test_point_contact_lbw_matches_independent_2d(rng):
    # three fingers on a triangle, inward normals
    pts = np.array([[0.0, -1.0], [1.0, 0.8], [-1.0, 0.8]])
    normals = -pts / np.linalg.norm(pts, axis=1, keepdims=True)
    g = go.Grasp(pts, normals, contact="point", mu=0.5)
    distance, volume = independent_hull_metrics(g.primitive_wrenches())
    assert go.lbw(g) == pytest.approx(distance, rel=1e-9)
    assert go.vgw(g) == pytest.approx(volume, rel=1e-9)


def test_lbw_below_support_function_bound(rng):
    g = clamp_grasp(rng, 4)
    w = g.primitive_wrenches()
    u = rng.normal(size=(20000, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    support = (u @ w.T).max(axis=1)
    value = go.lbw(g)
    assert 0 < value <= support.min() + 1e-12
    # the ball of that radius is inside the hull: every direction's support reaches it
    assert np.all(support >= value - 1e-12)


def test_lbw_zero_for_non_closure():
    assert go.lbw(go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2)) == 0.0
    assert go.lbw(go.Grasp([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 1]] * 3)) == 0.0
    assert go.vgw(go.Grasp([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 1]] * 3)) == 0.0
    # frictionless clamps on a flat sheet: forces along z only
    flat = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3, mu=0.0)
    assert go.lbw(flat) == 0.0 and go.vgw(flat) == 0.0
    # two point contacts not antipodal: origin outside the hull
    g = go.Grasp([[-1, 0], [1, 0.5]], [[1, 0], [0, -1]], contact="point", mu=0.1)
    assert go.lbw(g) == 0.0


def test_units_invariance_of_wrench_measures(rng):
    pts = rng.normal(size=(4, 3))
    normals = rng.normal(size=(4, 3))
    metres = go.Grasp(pts, normals)
    millimetres = go.Grasp(pts * 1000.0, normals)
    for measure in (go.msv, go.lbw, go.vgw):
        assert measure(millimetres) == pytest.approx(measure(metres), rel=1e-9)


def test_lbw_vgw_batch_equals_loop(rng):
    g = clamp_grasp(rng, 3, batch=(8,))
    np.testing.assert_allclose(go.lbw(g), [go.lbw(g[i]) for i in range(8)], rtol=1e-12)
    np.testing.assert_allclose(go.vgw(g), [go.vgw(g[i]) for i in range(8)], rtol=1e-12)


def test_threaded_shared_hulls_equal_one_by_one(rng, monkeypatch):
    from graspopt import quality

    g = clamp_grasp(rng, 3, batch=(24,))
    g = g.replace(points=np.where(np.arange(24)[:, None, None] % 7 == 0, 0.0, g.points))  # some flat sets
    quality._hull_cache.clear()
    monkeypatch.setattr(quality, "THREADED_HULLS", 1)  # 24 sets on every core available
    ball, volume = quality.hull_measures(g)
    for i in range(24):  # one grasp at a time: one thread, separate hulls for the two measures
        hull = quality.robust_hull(g[i].primitive_wrenches()) if quality.wrench_rank_full(
            g[i].primitive_wrenches()) else None
        assert volume[i] == (0.0 if hull is None else hull.volume)
        assert ball[i] == pytest.approx(go.lbw(g[i]), rel=1e-12, abs=0)
    assert (ball == 0).sum() >= 4 and (ball > 0).sum() >= 12  # both outcomes occur
    quality._hull_cache.clear()
    monkeypatch.setattr(quality, "THREADED_HULLS", 10**9)  # one thread
    np.testing.assert_array_equal(go.lbw(g), ball)
    np.testing.assert_array_equal(go.vgw(g), volume)


def test_hull_cache_returns_equal_copies_and_tells_batches_apart(rng):
    from graspopt import quality

    g = clamp_grasp(rng, 3, batch=(5,))
    first = go.lbw(g)
    first[:] = -1.0  # the caller's array is its own
    again = go.lbw(g)
    assert np.all(again >= 0)
    np.testing.assert_allclose(again, [go.lbw(g[i]) for i in range(5)], rtol=1e-12)
    moved = g.replace(points=g.points + rng.normal(scale=0.3, size=g.points.shape))  # not the cached results
    np.testing.assert_allclose(go.vgw(moved), [go.vgw(moved[i]) for i in range(5)], rtol=1e-12)
    assert not np.allclose(go.vgw(moved), go.vgw(g))
    assert len(quality._hull_cache) <= quality._HULL_CACHE_SIZE


# ------------------------------------------------------------------------------ registry
def test_registry_evaluates_every_measure(rng):
    g = clamp_grasp(rng, 3, batch=(5,))
    lengths = np.array([3.0, 2.0, 1.0])
    for name in go.measure_names():
        values = go.evaluate(name, g, lengths)
        assert values.shape == (5,)
        assert np.all(values >= 0)
    np.testing.assert_allclose(go.evaluate("SDQM", g, lengths), go.sdqm(g.points, lengths))
    with pytest.raises(ValueError, match="unknown measure 'foo'"):
        go.evaluate("foo", g, lengths)
    with pytest.raises(ValueError, match="lengths"):
        go.evaluate("sdqm", g)
    with pytest.raises(ValueError, match="grasp"):
        go.lbw(np.zeros((3, 3)))


def test_thin_closure_grasp_that_breaks_default_qhull_options():
    # a narrow clamp triangle on the sheet on which Qhull's default options raise a precision
    # error; it is force closure (positive LP margin), so LBW must not fall to 0
    part = go.load_problem("sheet").part
    grasp = go.sample(part, 3, m=15000, seed=[0, 1]).grasps[7126]
    wrenches = grasp.primitive_wrenches()
    assert go.closure.closure_margin(wrenches) > 0
    distance, volume = independent_hull_metrics_joggled(wrenches)
    assert go.lbw(grasp) == pytest.approx(distance, rel=1e-6)
    assert go.vgw(grasp) == pytest.approx(volume, rel=1e-6)
    assert go.is_force_closure(grasp, method="hull")


def independent_hull_metrics_joggled(wrenches):
    hull = ConvexHull(wrenches, qhull_options="QJ")
    return -hull.equations[:, -1].max(), hull.volume


@pytest.mark.parametrize("scale", [1e-120, 1e-30, 1e30, 1e150])
def test_sdqm_at_extreme_length_scales(rng, scale):
    for n in (2, 3, 5):
        pts = rng.normal(size=(n, 3))
        centered = pts - pts.mean(axis=0)
        expected = np.linalg.svd(centered, compute_uv=False) / np.sqrt(n)
        expected = np.pad(expected, (0, 3 - len(expected)))  # two points have two singular values
        np.testing.assert_allclose(go.principal_deviations(pts * scale) / scale, expected, rtol=1e-9, atol=1e-12)


# -- agp at its limits (issue 18) ----------------------------------------------------------


def test_agp_on_many_contacts_uses_a_hull_of_linear_memory():
    # was: 3,000 contacts built (3000, 3000, 3000) arrays (memory ~ n^3)
    angle = np.linspace(0, 2 * np.pi, 3000, endpoint=False)
    circle = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    inside = 0.5 * np.random.default_rng(0).uniform(-1, 1, (3000, 3)) * [1, 1, 0]
    area = go.agp(np.concatenate([circle, inside]))
    polygon = 0.5 * 3000 * np.sin(2 * np.pi / 3000)
    np.testing.assert_allclose(area, polygon, rtol=1e-12)
    with pytest.raises(go.GraspoptError, match=r"points: 100001 contacts is more than the limit of 100000"):
        go.agp(np.zeros((100_001, 2)))


def test_agp_small_and_large_paths_agree(rng):
    from graspopt import quality

    for n in (quality._SMALL_HULL, quality._SMALL_HULL + 1, 50):
        points = rng.normal(size=(4, n, 3))
        fast = go.agp(points)
        slow = np.array([quality._polygon_area(np.einsum(
            "ni,ki->nk", p - p.mean(axis=0), quality._plane_frame_pca(p))) if n > quality._SMALL_HULL
            else quality.hull_area_2d(np.einsum("ni,ki->nk", p - p.mean(axis=0), quality._plane_frame_pca(p)))
            for p in points])
        np.testing.assert_allclose(fast, slow, rtol=1e-12)
    # collinear and coincident large sets have no area
    line = np.zeros((40, 3))
    line[:, 0] = np.arange(40)
    assert go.agp(line) == 0.0 and go.agp(np.ones((40, 3))) == 0.0


@pytest.mark.parametrize("scale", [1e-150, 1e-100, 1.0, 1e100, 1e150])
def test_agp_scales_exactly_over_the_float_range(scale):
    # was: inf near 1e150 (the squares overflowed)
    square = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [1, 0.5, 0]], dtype=float)
    np.testing.assert_allclose(go.agp(square * scale), 2.0 * scale**2, rtol=1e-12)
    np.testing.assert_allclose(go.agp(square[:3, :2] * scale), 1.0 * scale**2, rtol=1e-12)


def test_agp_beyond_the_float_range_is_refused():
    with pytest.raises(go.GraspoptError, match="points: .*area is beyond the float range"):
        go.agp(np.array([[0, 0], [2, 0], [2, 1], [0, 1]]) * 1e160)


# -- fuzz: measures on degenerate grasps (issue 18) ----------------------------------------

from fuzz import FUZZ_EXAMPLES  # noqa: E402


@st.composite
def degenerate_grasps(draw):
    n = draw(st.integers(2, 6))
    d = draw(st.sampled_from([2, 3]))
    base = draw(arrays(float, (n, d), elements=st.floats(-1, 1)))
    shape = draw(st.sampled_from(["general", "coincident", "collinear", "planar"]))
    if shape == "coincident":
        base[:] = base[0]
    elif shape == "collinear":
        base = base[:1] + np.linspace(0, 1, n)[:, None] * (base[-1:] - base[:1])
    elif shape == "planar" and d == 3:
        base[:, 2] = 0.0
    scale = draw(st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e6]))
    normals = draw(arrays(float, (n, d), elements=st.floats(-1, 1)))
    normals[np.linalg.norm(normals, axis=1) < 1e-3] = np.eye(d)[0]
    if draw(st.booleans()):
        normals[:] = normals[0]
    mu = draw(st.sampled_from([0.0, go.grasp.MU_MIN, 0.5, go.grasp.MU_MAX]))
    contact = "point" if d == 2 else draw(st.sampled_from(["clamp", "point"]))
    return go.Grasp(base * scale, normals, contact=contact, mu=mu, cone_edges=draw(st.sampled_from([3, 4, 8])))


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(grasp=degenerate_grasps())
def test_fuzz_measures_on_degenerate_grasps_are_finite_and_consistent(grasp):
    values = {
        "agp": go.agp(grasp),
        "msv": go.msv(grasp),
        "lbw": go.lbw(grasp),
        "vgw": go.vgw(grasp),
    }
    for name, value in values.items():
        assert np.isfinite(value) and value >= 0, (name, value)
    closure = go.is_force_closure(grasp, method="lp")
    assert closure == go.is_force_closure(grasp, method="hull") == (values["lbw"] > 0)
    if grasp.contact == "clamp" and grasp.mu > 0:
        assert go.is_force_closure(grasp) == closure


# -- LBW by an expanding inner polytope (issue 16), checked against the full hull ---------------
def full_hull_lbw(grasp):
    """The reference: the nearest facet of the full Qhull hull of every wrench set."""
    from graspopt import quality

    return quality._hull_quantities(grasp.primitive_wrenches())[0]


def assert_equals_full_hull(value, reference):
    np.testing.assert_allclose(value, reference, rtol=1e-9, atol=0)  # so 0 exactly where the hull says 0


def lbw_families(rng):
    """(label, batched grasp): clamps on random and real parts, flat and ill-scaled wrench sets,
    point contacts (most not force closure) in 3D and 2D."""
    random = lambda n, m=30, **kw: go.Grasp(rng.normal(size=(m, n, 3)), rng.normal(size=(m, n, 3)), **kw)
    flat = rng.normal(size=(30, 4, 3)) * [1.0, 0.6, 0.0]
    planar = rng.normal(size=(40, 4, 2))
    yield from ((f"{n} random clamps", random(n, mu=0.5, cone_edges=8)) for n in range(2, 8))
    sheet = go.load_problem("sheet").part
    for n in (3, 4, 6):
        faces = np.argsort(rng.random((30, len(sheet.mesh.faces))), axis=1)[:, :n]
        yield f"{n} clamps on the sheet", sheet.grasp(faces)
    yield "flat clamps, normals along z", go.Grasp(flat, np.broadcast_to([0.0, 0.0, 1.0], flat.shape), mu=0.3)
    yield "flat clamps, random normals", go.Grasp(flat, rng.normal(size=flat.shape), mu=0.3)
    yield "mu = 1e-3", random(3, mu=go.grasp.MU_MIN)
    yield "mu = 1000", random(4, mu=go.grasp.MU_MAX)
    yield "3 and 16 cone edges", random(3, cone_edges=3)
    yield "16 cone edges", random(3, cone_edges=16)
    for scale in (1e-150, 1e-6, 1e6, 1e150):  # with a unit torque length the forces and torques differ by 1/scale
        grasp = random(3, mu=0.5)
        yield f"torques at {scale:g} x forces", grasp.replace(points=grasp.points * scale)
    yield "4 point contacts", random(4, contact="point", mu=0.7)
    yield "7 point contacts", random(7, contact="point", mu=0.7)
    yield "2D: 3 point contacts", go.Grasp(planar[:, :3], -planar[:, :3] + 0.5 * rng.normal(size=(40, 3, 2)),
                                           contact="point", mu=0.5)
    yield "2D: 4 clamps", go.Grasp(planar, rng.normal(size=planar.shape), mu=0.5)


def test_lbw_equals_the_full_hulls_on_every_family(rng):
    from graspopt import _wrench_depth, quality

    outcomes = []
    for label, grasp in lbw_families(rng):
        options = {"torque_scale": 1.0} if label.startswith("torques") else {}
        wrenches = grasp.primitive_wrenches(**options)
        value = go.lbw(grasp, **options)
        reference = quality._hull_quantities(wrenches)[0]
        assert_equals_full_hull(value, reference)
        full = quality.wrench_rank_full(wrenches)
        failed = _wrench_depth.origin_depth(wrenches[full], quality.RANK_TOLERANCE)[1]
        assert not failed.any(), label  # certified by the expansion, not the full-hull fallback
        assert go.lbw(grasp[0], **options) == pytest.approx(value[0], rel=1e-12, abs=0)  # one grasp alone
        outcomes.append(((value > 0).sum(), (value == 0).sum()))
    positive, zero = np.sum(outcomes, axis=0)
    assert positive > 500 and zero > 100  # both force closure and not


def test_a_wrong_stopping_rule_fails_the_full_hull_check(rng, monkeypatch):
    # the kernel's Python twin, stopped after its first inner hull (the tolerance the size of the
    # set), returns that hull's depth: not the LBW. The check above catches it; the true rule passes
    from graspopt import _wrench_depth

    grasp = clamp_grasp(rng, 3, batch=(6,))
    wrenches, reference = grasp.primitive_wrenches(), full_hull_lbw(grasp)
    twin = _wrench_depth.depth_one.py_func
    assert_equals_full_hull([twin(w, go.quality.RANK_TOLERANCE)[0] for w in wrenches], reference)
    monkeypatch.setattr(_wrench_depth, "_TOLERANCE", 1.0)
    with pytest.raises(AssertionError):
        assert_equals_full_hull([twin(w, go.quality.RANK_TOLERANCE)[0] for w in wrenches], reference)


def test_lbw_falls_back_to_the_full_hull(rng, monkeypatch):
    from graspopt import _wrench_depth, quality

    # full linear rank on the affine hyperplane x0 = 1: the expansion has no simplex to start from
    flat = np.hstack([np.ones((40, 1)), rng.normal(size=(40, 5))])
    assert quality.wrench_rank_full(flat) and _wrench_depth.origin_depth(flat[None], quality.RANK_TOLERANCE)[1][0]
    assert quality._lbw_values(flat) == quality._hull_quantities(flat)[0] == 0.0
    shifted = flat - [[0.98, 0, 0, 0, 0, 0]]  # a valid set, certified: the same value both ways
    assert quality._lbw_values(shifted) == pytest.approx(quality._hull_quantities(shifted)[0], rel=1e-9)
    grasp = clamp_grasp(rng, 4, batch=(5,))
    fast = go.lbw(grasp)
    monkeypatch.setattr(quality, "_KERNELS", None)  # GRASPOPT_KERNELS=0: every set gets the full hull
    np.testing.assert_array_equal(go.lbw(grasp), full_hull_lbw(grasp))
    assert_equals_full_hull(fast, go.lbw(grasp))


@st.composite
def wrench_grasps(draw):
    d = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(2, 6))
    points = draw(arrays(float, (n, d), elements=st.floats(-1, 1)))
    normals = draw(arrays(float, (n, d), elements=st.floats(-1, 1)))
    normals[np.linalg.norm(normals, axis=1) < 1e-3] = np.eye(d)[-1]
    contact = draw(st.sampled_from(["clamp", "point"]))
    return go.Grasp(points, normals, contact=contact, mu=draw(st.sampled_from([go.grasp.MU_MIN, 0.2, 0.5, 3.0])),
                    cone_edges=draw(st.integers(3, 10)))


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(grasp=st.one_of(wrench_grasps(), degenerate_grasps()))
def test_fuzz_lbw_equals_the_full_hull_and_bounds_the_support_function(grasp):
    value = go.lbw(grasp)
    assert_equals_full_hull(value, full_hull_lbw(grasp))
    wrenches = grasp.primitive_wrenches()
    directions = np.random.default_rng(0).normal(size=(2000, wrenches.shape[1]))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    if value > 0:  # the ball lies inside the hull: no direction's support falls short of it
        assert value <= (directions @ wrenches.T).max(axis=1).min() + 1e-12 * np.abs(wrenches).max()


@pytest.mark.parametrize("depth", [1e-10, 1e-9, 1e-8, 1e-6])
def test_lbw_interior_threshold_is_the_full_hulls(depth):
    # the cross-polytope |x|_1 <= 1 moved along x0 until the origin is `depth` inside: the origin
    # counts as interior when deeper than RANK_TOLERANCE times the largest coordinate (about 2)
    from graspopt import quality

    shift = 1.0 - depth * math.sqrt(6)
    wrenches = np.vstack([np.eye(6), -np.eye(6)]) + shift * np.eye(6)[0]
    value, reference = quality._lbw_values(wrenches), quality._hull_quantities(wrenches)[0]
    expected = depth if depth > quality.RANK_TOLERANCE * (1 + shift) else 0.0
    assert value == pytest.approx(expected, rel=1e-6, abs=0)
    assert value == pytest.approx(reference, rel=1e-9, abs=0)


def test_lbw_where_qhull_must_joggle_is_the_unjoggled_hulls():
    # 7 clamps on the folded ellipse on which only joggled Qhull ("QJ") succeeds: the joggle moves
    # the full hull's nearest facet by 1e-11 to 1e-10 relative; the expansion keeps the exact
    # wrenches, and equals the joggled hull's facets recomputed from the unjoggled wrenches
    from scipy.spatial import QhullError

    from graspopt import quality

    part = go.load_problem("ellipse").part
    grasps = part.grasp(np.array([[636, 260, 682, 543, 109, 229, 485], [641, 235, 753, 588, 774, 102, 682]]))
    for wrenches, value in zip(grasps.primitive_wrenches(), go.lbw(grasps)):
        for options in quality.HULL_OPTIONS[:-1]:
            with pytest.raises(QhullError):
                ConvexHull(wrenches, qhull_options=options)
        distance, _ = independent_hull_metrics(wrenches, qhull_options="QJ")
        assert value == pytest.approx(distance, rel=1e-13)


@pytest.mark.parametrize("measure", ["sdqm", "agp", "msv", "lbw", "vgw"])
def test_evaluate_refuses_unknown_options(measure):
    grasp = go.Grasp([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3)
    with pytest.raises(go.GraspoptError, match=r"unknown option\(s\) \['typo_option'\]"):
        go.evaluate(measure, grasp, [1.0, 1.0, 1.0], typo_option=3)

def test_measures_are_scale_invariant_over_the_float_range_and_agree_with_closure():
    """Coordinates of 1e-200 gave LBW = MSV = VGW = 0 while is_force_closure was True (issue 32)."""
    from graspopt._checks import MAX_COORDINATE, MIN_SPREAD

    rng = np.random.default_rng(3)
    points, normals = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    unit = go.Grasp(points, normals, mu=0.5)
    reference = [go.lbw(unit), go.msv(unit), go.vgw(unit)]
    assert go.is_force_closure(unit) and min(reference) > 0
    for scale in (1e-290, 1e-200, 1e-160, 1e-50, 1e50, 1e160, 1e200, 1e290):  # the same values, closure agrees
        grasp = go.Grasp(points * scale, normals, mu=0.5)
        assert go.is_force_closure(grasp) and go.is_force_closure(grasp, method="lp")
        np.testing.assert_allclose([go.lbw(grasp), go.msv(grasp), go.vgw(grasp)], reference, rtol=1e-9)
    with pytest.raises(go.GraspoptError, match=f"points: .* below the limit of {MIN_SPREAD:g}"):
        go.Grasp(points * 1e-305, normals, mu=0.5)  # subnormal differences
    with pytest.raises(go.GraspoptError, match="points: .* beyond the limit of 1e.300"):
        go.Grasp(points * 1e305, normals, mu=0.5)
    assert MAX_COORDINATE == 1e300
    coincident = go.Grasp(np.ones((3, 3)) * 1e-200, normals[:3])  # no spread at all: degenerate data, no error
    assert go.lbw(coincident) == 0 and not go.is_force_closure(coincident)


def test_booleans_are_not_coordinates_or_faces():
    with pytest.raises(go.GraspoptError, match="points: expected numbers, got a boolean"):
        go.Grasp([[True, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 2)
    with pytest.raises(go.GraspoptError, match="normals: expected numbers, got a boolean"):
        go.Grasp([[0, 0, 0], [1, 0, 0]], [[0, 0, True], [0, 0, 1]])
    part = go.load_problem("sheet").part
    with pytest.raises(go.GraspoptError, match="faces: expected integer indices, got a boolean"):
        part.grasp([True, 5, 9])
