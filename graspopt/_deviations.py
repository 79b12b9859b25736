"""Principal deviations of contact sets in vectorised numpy: the compiled kernels' reference.

:func:`graspopt.quality.principal_deviations` runs the compiled kernels of
:mod:`graspopt._kernels`; this module holds the same closed forms in numpy, used where the
kernels are not available, as the tests' reference and as the benchmarks' baseline.
"""

from __future__ import annotations

import numpy as np

from . import _checks

__all__ = ["principal_deviations_numpy", "trig_eigenvalues"]


def trig_eigenvalues(a00, a11, a22, a01, a02, a12):
    """Smith's closed-form eigenvalues of symmetric 3x3 matrices given by their entries.

    Returns the eigenvalues (descending, stacked on the last axis) and a mask of the
    matrices near a repeated eigenvalue, where ``arccos`` is ill-conditioned and the
    formula keeps only half the digits.
    """
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    safe_p = np.where(p > 0, p, 1.0)
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = np.clip(det / (2.0 * safe_p**3), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    largest = q + 2.0 * p * np.cos(phi)
    smallest = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    eigenvalues = np.stack([largest, 3.0 * q - largest - smallest, smallest], axis=-1)
    return eigenvalues, (np.abs(r) > 1.0 - 1e-6) & (p > 0)


def _principal_variances_2d(u1, u2):
    """Principal variances of planar data given by coordinates (..., n), measured on the data."""
    a, d, b = (u1 * u1).mean(axis=-1), (u2 * u2).mean(axis=-1), (u1 * u2).mean(axis=-1)
    theta = 0.5 * np.arctan2(2.0 * b, a - d)
    cos, sin = np.cos(theta)[..., None], np.sin(theta)[..., None]
    first = (cos * u1 + sin * u2) ** 2
    second = (cos * u2 - sin * u1) ** 2
    return first.mean(axis=-1), second.mean(axis=-1)


def _eigenvector(entries, eigenvalue):
    """Unit eigenvector of a simple eigenvalue: the largest cross product of two rows of C - lambda I."""
    a00, a11, a22, a01, a02, a12 = entries
    b00, b11, b22 = a00 - eigenvalue, a11 - eigenvalue, a22 - eigenvalue
    candidates = np.stack([
        a01 * a12 - a02 * b11, a02 * a01 - b00 * a12, b00 * b11 - a01 * a01,  # row 0 x row 1
        a01 * b22 - a02 * a12, a02 * a02 - b00 * b22, b00 * a12 - a01 * a02,  # row 0 x row 2
        b11 * b22 - a12 * a12, a12 * a02 - a01 * b22, a01 * a12 - b11 * a02,  # row 1 x row 2
    ], axis=-1).reshape(eigenvalue.shape + (3, 3))
    best = np.einsum("...ij,...ij->...i", candidates, candidates).argmax(axis=-1)
    return _checks.unit_vectors(np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :])[0]


def _accurate_variances_3d(centered, entries, eigenvalues):
    """Principal variances measured on the data along closed-form principal axes.

    The eigenvector of the best separated extreme eigenvalue comes from cross products of
    the rows of ``C - lambda I``; the other two axes from a 2D rotation in the orthogonal
    plane. Variances are then computed from the projected data, so that small ones (flat
    or collinear contacts) are accurate to machine precision relative to the data rather
    than to the largest eigenvalue.
    """
    use_smallest = (eigenvalues[..., 1] - eigenvalues[..., 2]) >= (eigenvalues[..., 0] - eigenvalues[..., 1])
    axis = _eigenvector(entries, np.where(use_smallest, eigenvalues[..., 2], eigenvalues[..., 0]))
    least = np.argmin(np.abs(axis), axis=-1)
    e1 = _checks.unit_vectors(np.cross(axis, np.eye(3)[least]))[0]
    frame = np.stack([axis, e1, np.cross(axis, e1)], axis=-2)
    projected = np.einsum("...ni,...ki->...nk", centered, frame)
    first, second = _principal_variances_2d(projected[..., 1], projected[..., 2])
    along = (projected[..., 0] ** 2).mean(axis=-1)
    return -np.sort(-np.stack([along, first, second], axis=-1), axis=-1)


def _triangle_variances(centered):
    """(..., 3) variances of centred triangles (..., 3, 3): largest, middle, 0.

    All pairwise cross products of centred triangle vertices equal c = x0 x x1, so in the
    in-plane frame with e1 along the farthest vertex x_a the others sit at
    (g_i / |x_a|, +-|c| / |x_a|), g_i = x_a . x_i. The half gap of the in-plane covariance is
    then sqrt((A / 2)^2 + |c|^2 (g1 - g2)^2) / (3 q_a), A = q_a^2 + g1^2 + g2^2 - 2 |c|^2,
    with no cancellation for (nearly) equilateral triangles, where the textbook
    T/2 + sqrt(T^2/4 - product) keeps only half the digits; the middle variance is
    product / largest, accurate for needles.
    """
    x0, x1, x2 = centered[..., 0, :], centered[..., 1, :], centered[..., 2, :]
    q = (centered**2).sum(axis=-1)
    total = q.sum(axis=-1) / 3.0
    cross_sq = (np.cross(x0, x1) ** 2).sum(axis=-1)
    g01, g02, g12 = (x0 * x1).sum(axis=-1), (x0 * x2).sum(axis=-1), (x1 * x2).sum(axis=-1)
    first = (q[..., 0] >= q[..., 1]) & (q[..., 0] >= q[..., 2])
    second = ~first & (q[..., 1] >= q[..., 2])
    qa = np.where(first, q[..., 0], np.where(second, q[..., 1], q[..., 2]))
    g1 = np.where(first | second, g01, g02)
    g2 = np.where(first, g02, g12)
    half_a = 0.5 * (qa * qa + g1 * g1 + g2 * g2 - 2.0 * cross_sq)
    flat = ~(cross_sq > 0)
    safe_qa = np.where(flat, 1.0, qa)
    largest = np.where(flat, total, 0.5 * total + np.sqrt(half_a**2 + cross_sq * (g1 - g2) ** 2) / (3.0 * safe_qa))
    middle = np.where(flat, 0.0, cross_sq / 3.0 / np.where(flat, 1.0, largest))
    return np.stack([largest, middle, np.zeros_like(largest)], axis=-1)


def principal_deviations_numpy(points) -> np.ndarray:
    """Reference implementation of :func:`graspopt.principal_deviations` in vectorised numpy.

    The compiled kernels (:mod:`graspopt._kernels`) follow the same algorithm and are held
    to it by the tests; the benchmarks use it as their baseline. ``points`` (..., n, d) must
    be finite floats with n >= 2 (the public functions check).
    """
    p = np.asarray(points, dtype=float)
    n, d = p.shape[-2], p.shape[-1]
    centered = p - p.mean(axis=-2, keepdims=True)
    # work at unit scale: second moments of 1e-120 m or 1e150 m contact sets under- or overflow
    scale = np.abs(centered).max(axis=(-2, -1))
    scale = np.where(scale > 0, scale, 1.0)
    centered = centered / scale[..., None, None]
    if d == 2:
        first, second = _principal_variances_2d(centered[..., 0], centered[..., 1])
        variances = -np.sort(-np.stack([first, second], axis=-1), axis=-1)
    elif n == 2:
        zero = np.zeros(p.shape[:-2])
        variances = np.stack([(centered[..., 0, :] ** 2).sum(axis=-1), zero, zero], axis=-1)
    elif n == 3:
        variances = _triangle_variances(centered)
    else:
        x, y, z = centered[..., 0], centered[..., 1], centered[..., 2]
        entries = ((x * x).mean(-1), (y * y).mean(-1), (z * z).mean(-1),
                   (x * y).mean(-1), (x * z).mean(-1), (y * z).mean(-1))
        variances, near_repeated = trig_eigenvalues(*entries)
        refine = near_repeated | (variances[..., 2] < 1e-4 * variances[..., 0])
        if np.any(refine):
            variances[refine] = _accurate_variances_3d(
                centered[refine], tuple(e[refine] for e in entries), variances[refine]
            )
    return np.sqrt(np.clip(variances, 0.0, None)) * scale[..., None]
