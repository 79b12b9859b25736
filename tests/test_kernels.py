"""The compiled SDQM kernels agree with the numpy reference and keep the measure's invariances."""

import itertools

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

import graspopt as go
from graspopt import _kernels, quality
from graspopt._deviations import principal_deviations_numpy
from graspopt.quality import _sdqm_numpy

LENGTHS = np.array([4.0, 2.0, 0.5])


def assert_deviations_close(actual, expected, rtol=1e-9, points=None):
    """Equal to ``rtol`` relative, each deviation measured against its grasp's largest one.

    With ``points``, rounding noise of eps times the coordinates is allowed too (coincident
    contacts: the centred coordinates are that noise).
    """
    actual, expected = np.asarray(actual), np.asarray(expected)
    scale = np.abs(expected).max(axis=-1, keepdims=True)
    if points is not None:
        scale = scale + 1e-4 * np.abs(points).max(axis=(-2, -1))[..., None]
    error = np.abs(actual - expected)
    bad = error > rtol * scale
    assert not np.any(bad), f"{bad.sum()} deviations differ, worst relative {(error / (scale + 1e-300)).max():.3g}"


def svd_deviations(points):
    centered = points - points.mean(axis=-2, keepdims=True)
    singular = np.linalg.svd(centered, compute_uv=False) / np.sqrt(points.shape[-2])
    d = points.shape[-1]
    return np.pad(singular, [(0, 0)] * (singular.ndim - 1) + [(0, d - singular.shape[-1])])


def rotated(points, seed):
    return points @ Rotation.random(random_state=seed).as_matrix().T


def degenerate_sets(rng, n):
    """Flat, thin, collinear, coincident and symmetric contact sets of n points, (k, n, 3)."""
    flat = rng.normal(size=(200, n, 3)) * [1.0, 0.5, 0.0]
    thin = rng.normal(size=(200, n, 3)) * [1.0, 0.5, 1e-6]
    line = rng.normal(size=(200, n, 1)) * [1.0, 0.0, 0.0]
    needle = rng.normal(size=(200, n, 3)) * [1.0, 1e-7, 1e-7]
    coincident = np.repeat(rng.normal(size=(20, 1, 3)), n, axis=1)
    pair = np.concatenate([np.zeros((20, n - 1, 3)), rng.normal(size=(20, 1, 3))], axis=1)
    angles = 2 * np.pi * np.arange(n) / n
    regular = np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1)[None]
    sets = [flat, thin, line, needle, coincident, pair, regular]
    if n == 8:
        sets.append(np.array(list(itertools.product([-1.0, 1.0], repeat=3)))[None])  # cube: isotropic
    if n == 4:
        sets.append(np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)[None])
    sets = np.concatenate(sets)
    return np.concatenate([sets, rotated(sets.reshape(-1, 3), 7).reshape(sets.shape) + [0.3, -2.0, 5.0]])


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7, 8, 20])
def test_kernel_equals_numpy_reference_on_random_sets(rng, n):
    points = rng.normal(size=(3000, n, 3)) * rng.uniform(0.1, 10, size=(3000, 1, 3))
    assert_deviations_close(go.principal_deviations(points), principal_deviations_numpy(points))
    np.testing.assert_allclose(go.sdqm(points, LENGTHS), _sdqm_numpy(points, LENGTHS), rtol=1e-9)
    assert_deviations_close(go.principal_deviations(points), svd_deviations(points))


@pytest.mark.parametrize("n", [3, 4, 5, 7, 8, 20])
def test_kernel_equals_numpy_reference_on_degenerate_sets(rng, n):
    points = degenerate_sets(rng, n)
    kernel = go.principal_deviations(points)
    assert_deviations_close(kernel, principal_deviations_numpy(points))
    assert_deviations_close(kernel, svd_deviations(points))
    np.testing.assert_allclose(go.sdqm(points, LENGTHS), _sdqm_numpy(points, LENGTHS), rtol=1e-9, atol=1e-300)


def test_small_deviations_keep_their_relative_accuracy(rng):
    # axis-aligned thin sets are exact in floating point: every deviation to 1e-9 relative,
    # including the smallest (1e-6 of the largest) and the middle one of needles
    for n in (4, 5, 7, 20):
        for shape in ([1.0, 0.5, 1e-6], [1.0, 0.03, 1e-6], [1.0, 0.01, 1e-7], [1e-6, 1.0, 0.02], [1.0, 0.5, 3e-7],
                      [1.0, 0.1, 1e-7], [1.0, 0.05, 3e-8]):
            thin = rng.normal(size=(500, n, 3)) * shape
            np.testing.assert_allclose(go.principal_deviations(thin), svd_deviations(thin), rtol=1e-9)
    needles = rng.normal(size=(500, 3, 3)) * [1.0, 1e-6, 0.0]
    np.testing.assert_allclose(go.principal_deviations(needles)[:, :2], svd_deviations(needles)[:, :2], rtol=1e-9)


def test_nearly_equilateral_triangles_keep_full_precision():
    # the textbook T/2 + sqrt(T^2/4 - product) loses half the digits here (errors ~1e-8)
    angles = 2 * np.pi * np.arange(3) / 3
    triangle = np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], axis=1)
    points = np.stack([rotated(triangle * (1 + 1e-9 * k * np.eye(3)[0]), k) for k in range(50)])
    expected = svd_deviations(points)
    np.testing.assert_allclose(go.principal_deviations(points), expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(principal_deviations_numpy(points), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("scale", [1e-310, 1e-150, 1e-120, 1e-30, 1e30, 1e150, 1e200])
@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_kernel_at_extreme_length_scales(rng, scale, n):
    points = np.concatenate([rng.normal(size=(100, n, 3)), degenerate_sets(rng, max(n, 3))[:, :n]])
    kernel = go.principal_deviations(points * scale) / scale
    assert_deviations_close(kernel, principal_deviations_numpy(points), points=points)
    assert_deviations_close(kernel, svd_deviations(points), points=points)
    # (subnormal coordinates, 1e-310, keep only ~13 digits)
    np.testing.assert_allclose(go.sdqm(points * scale, LENGTHS * scale), go.sdqm(points, LENGTHS), rtol=1e-9,
                               atol=1e-14)


@pytest.mark.parametrize("n", [2, 3, 5, 9])
def test_planar_kernel_equals_numpy_reference(rng, n):
    points = rng.normal(size=(2000, n, 2)) * rng.uniform(0.1, 10, size=(2000, 1, 2))
    points = np.concatenate([points, points * [1.0, 0.0], points * [1.0, 1e-7], np.zeros((5, n, 2))])
    assert_deviations_close(go.principal_deviations(points), principal_deviations_numpy(points))
    np.testing.assert_allclose(go.sdqm(points, [3.0, 1.0]), _sdqm_numpy(points, [3.0, 1.0]), rtol=1e-9, atol=1e-300)


def test_batch_shapes_small_batches_and_layouts(rng):
    points = rng.normal(size=(4, 5, 6, 3))
    values = go.sdqm(points, LENGTHS)
    assert values.shape == (4, 5)
    np.testing.assert_allclose(values, _sdqm_numpy(points, LENGTHS), rtol=1e-12)
    assert go.principal_deviations(points).shape == (4, 5, 3)
    assert isinstance(go.sdqm(points[0, 0], LENGTHS), float)
    # non-contiguous input, a large (parallel) batch and an empty batch
    strided = rng.normal(size=(5000, 3, 6))[:, :, ::2]
    np.testing.assert_allclose(go.sdqm(strided, LENGTHS), _sdqm_numpy(strided, LENGTHS), rtol=1e-12)
    assert go.sdqm(np.empty((0, 4, 3)), LENGTHS).shape == (0,)
    # batched lengths take the deviations route
    lengths = rng.uniform(0.5, 4, size=(4, 5, 3))
    np.testing.assert_allclose(go.sdqm(points, lengths), _sdqm_numpy(points, lengths), rtol=1e-12)


def test_indexed_kernel_equals_gathered_points(rng):
    candidates = rng.normal(size=(40, 3))
    for n in (3, 4, 6):
        combos = np.array([rng.choice(40, n, replace=False) for _ in range(3000)])
        np.testing.assert_array_equal(_kernels.sdqm_indexed(candidates, combos, LENGTHS),
                                      go.sdqm(candidates[combos], LENGTHS))


def test_kernel_reports_non_finite_contacts(rng):
    points = rng.normal(size=(5000, 3, 3))
    for bad in (np.nan, np.inf, -np.inf):
        for n, d in [(3, 3), (5, 3), (4, 2), (3, 2), (2, 3)]:
            p = rng.normal(size=(5000, n, d))
            p[1234, 1, d - 1] = bad
            with pytest.raises(ValueError, match="points: contains NaN or infinite"):
                go.sdqm(p, LENGTHS[:d])
            with pytest.raises(ValueError, match="points: contains NaN or infinite"):
                go.principal_deviations(p[1230:1240])
    assert np.all(np.isfinite(go.sdqm(points, LENGTHS)))
    # finite coordinates whose sum overflows are not reported as non-finite
    huge = np.array([[1e308, 0, 0], [1.7e308, 0, 0], [-1e308, 1, 0], [0, 0, 1]])
    go.sdqm(huge, LENGTHS)


def test_numpy_fallback_gives_the_same_values(rng, monkeypatch):
    points = rng.normal(size=(300, 5, 3))
    compiled = go.sdqm(points, LENGTHS)
    monkeypatch.setattr(quality, "_KERNELS", None)
    np.testing.assert_allclose(go.sdqm(points, LENGTHS), compiled, rtol=1e-12)
    with pytest.raises(ValueError, match="points"):
        go.sdqm([[0, 0, np.nan], [1, 0, 0]], LENGTHS)


# ------------------------------------------------------------------------ normalize option
def test_half_edges_give_one_at_rectangle_corners_and_exactly_twice_edges(rng):
    b = np.array([2.0, 1.0])
    corners = [[0, 0], [2, 0], [2, 1], [0, 1]]
    assert go.sdqm(corners, b, normalize="half-edges") == 1.0
    assert go.sdqm(corners, b) == 0.5
    box = np.array([3.0, 2.0, 1.0])
    corners3 = np.array(list(itertools.product(*[(-x / 2, x / 2) for x in box])))
    assert go.sdqm(corners3, box, normalize="half-edges") == pytest.approx(1.0, rel=1e-15)
    for n in (3, 5):
        points = rng.normal(size=(1000, n, 3))
        np.testing.assert_array_equal(go.sdqm(points, LENGTHS, normalize="half-edges"), 2 * go.sdqm(points, LENGTHS))
    assert go.evaluate("sdqm", corners, b, normalize="half-edges") == 1.0


def test_normalize_is_validated():
    with pytest.raises(ValueError, match="normalize: expected 'edges' or 'half-edges', got 'half'"):
        go.sdqm([[0, 0], [1, 0]], [1, 1], normalize="half")


# ---------------------------------------------------------------- properties (hypothesis)
finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
point_sets = st.integers(2, 9).flatmap(lambda n: arrays(float, (n, 3), elements=finite))
scales = st.sampled_from([1e-100, 1e-3, 1.0, 1e4, 1e120])


@settings(max_examples=150, deadline=None)
@given(point_sets, scales)
@example(np.full((6, 3), 1.4254866e-34), 1e4)  # found in CI: six coincident contacts
def test_kernel_equals_numpy_reference_property(points, scale):
    points = points * scale
    # coincident contacts centre to rounding noise of eps times the coordinates (the mean of equal
    # numbers is not always exactly them), which no deviation can resolve: allowed, as elsewhere
    assert_deviations_close(go.principal_deviations(points), principal_deviations_numpy(points), points=points)
    noise = 1e-13 * np.abs(points).max() / np.min(LENGTHS)
    assert go.sdqm(points, LENGTHS) == pytest.approx(_sdqm_numpy(points, LENGTHS), rel=1e-9, abs=max(noise, 1e-300))


@settings(max_examples=150, deadline=None)
@given(point_sets, st.integers(0, 2**31 - 1))
def test_kernel_rotation_translation_permutation_invariance(points, seed):
    rng = np.random.default_rng(seed)
    moved = rotated(points, seed) + rng.normal(size=3) * 5
    moved = moved[rng.permutation(len(points))]
    size = np.abs(points - points.mean(axis=0)).max()
    # a rigid motion perturbs the coordinates by ~eps * (size + offset); deviations follow
    tolerance = 1e-12 * (size + 20.0)
    np.testing.assert_allclose(go.principal_deviations(moved), go.principal_deviations(points), atol=tolerance,
                               rtol=1e-9)
    # the batch of both equals the two singles
    both = go.principal_deviations(np.stack([points, moved]))
    np.testing.assert_array_equal(both[0], go.principal_deviations(points))


def test_importing_graspopt_does_not_import_numba():
    import subprocess
    import sys
    from pathlib import Path

    code = "import sys, graspopt; assert 'numba' not in sys.modules, 'numba imported eagerly'"
    root = Path(__file__).resolve().parent.parent
    completed = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr[-2000:]
