"""The per-grasp cores of the compiled SDQM kernels (numba): principal variances of one contact
set, scalar and in SIMD lanes. :mod:`graspopt._kernels` drives them over batches; the
algorithm is described there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["NO_INDEX", "deviations_range", "score", "sdqm3_range", "sdqm_range"]


_THIRD = 1.0 / 3.0
_SQRT3 = math.sqrt(3.0)
_LIFT = 2.0**600


@njit(cache=True, error_model="numpy")
def _row(C, g, n, i):
    """Row of P holding contact i of grasp g: ``C[g, i]`` for index rows, ``g * n + i`` when C is empty."""
    if C.shape[0] == 0:
        return g * n + i
    return C[g, i]


@njit(cache=True, error_model="numpy")
def _sort3(a, b, c):
    """(a, b, c) sorted descending."""
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return a, b, c


@njit(cache=True, error_model="numpy")
def _center_scale(P, C, g, n, d):
    """Mean and unit scale (largest absolute centred coordinate, 1 if 0) of the rows of grasp g.

    The scale is NaN when the mean is not finite; the callers then return NaN variances.
    """
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        m0 += P[r, 0]
        m1 += P[r, 1]
        if d == 3:
            m2 += P[r, 2]
    m0 /= n  # divided (not times 1/n) so that coincident contacts centre to 0 exactly
    m1 /= n
    m2 /= n
    if not math.isfinite(m0 + m1 + m2):  # a NaN or infinite coordinate (or an overflowing sum)
        return m0, m1, m2, np.nan
    s = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        s = max(s, abs(P[r, 0] - m0), abs(P[r, 1] - m1))
        if d == 3:
            s = max(s, abs(P[r, 2] - m2))
    if not s > 0.0:
        s = 1.0
    return m0, m1, m2, s


@njit(cache=True, error_model="numpy")
def _inverse(s):
    """1 / s, or 0 when that overflows (subnormal s): :func:`_scaled` then divides."""
    return 1.0 / s if s > 1e-300 else 0.0


@njit(cache=True, error_model="numpy")
def _scaled(v, s, inv):
    """v / s, as a multiplication by inv = _inverse(s) where that is finite."""
    return v * inv if inv != 0.0 else v / s


@njit(cache=True, error_model="numpy")
def _rotation_2d(a, d, b):
    """cos and sin of theta = atan2(2 b, a - d) / 2, without trigonometric calls."""
    h = math.sqrt((a - d) * (a - d) + 4.0 * b * b)  # unit scale: no overflow
    if h == 0.0:
        return 1.0, 0.0
    c2 = (a - d) / h
    s2 = 2.0 * b / h
    if c2 >= 0.0:
        c = math.sqrt(0.5 * (1.0 + c2))
        return c, s2 / (2.0 * c)
    s = math.sqrt(0.5 * (1.0 - c2))
    if s2 < 0.0:
        s = -s
    return s2 / (2.0 * s), s


@njit(cache=True, error_model="numpy")
def _variances2(P, C, g, n):
    """Principal variances (descending, unit scale) and the scale of planar the contacts of grasp g."""
    m0, m1, _, s = _center_scale(P, C, g, n, 2)
    if s != s:
        return np.nan, np.nan, s
    inv = _inverse(s)
    a = 0.0
    d = 0.0
    b = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        u = _scaled(P[r, 0] - m0, s, inv)
        v = _scaled(P[r, 1] - m1, s, inv)
        a += u * u
        d += v * v
        b += u * v
    c, sn = _rotation_2d(a / n, d / n, b / n)
    first = 0.0
    second = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        u = _scaled(P[r, 0] - m0, s, inv)
        v = _scaled(P[r, 1] - m1, s, inv)
        x = c * u + sn * v
        y = c * v - sn * u
        first += x * x
        second += y * y
    first /= n
    second /= n
    if first < second:
        first, second = second, first
    return first, second, s


@njit(cache=True, error_model="numpy")
def _variances3(P, C, g, n):
    """Principal variances (descending, in units of the returned scale squared) and that scale,
    of the contacts of grasp g in 3D."""
    if n <= 3:
        m0, m1, m2, s = _center_scale(P, C, g, n, 3)
        if s != s:
            return np.nan, np.nan, np.nan, s
        if n == 3:
            return _triangle(P, C, g, n, m0, m1, m2, s)
        inv = _inverse(s)
        r = _row(C, g, n, 0)
        x = _scaled(P[r, 0] - m0, s, inv)
        y = _scaled(P[r, 1] - m1, s, inv)
        z = _scaled(P[r, 2] - m2, s, inv)
        return x * x + y * y + z * z, 0.0, 0.0, s
    # moments of the centred contacts as they are (scale 1) when their size is moderate, which
    # saves a pass; sets of extreme size (second moments outside 1e-100..1e100, where fourth
    # and sixth powers in the eigen solution would under- or overflow) work at unit scale
    m0, m1, m2 = _mean3(P, C, g, n)
    if not math.isfinite(m0 + m1 + m2):
        return np.nan, np.nan, np.nan, np.nan
    s = 1.0
    a00, a11, a22, a01, a02, a12 = _moments3(P, C, g, n, m0, m1, m2, s, 1.0)
    trace = a00 + a11 + a22
    if not (1e-100 <= trace <= 1e100):  # (0 too: tiny sets underflow)
        _, _, _, s = _center_scale(P, C, g, n, 3)
        a00, a11, a22, a01, a02, a12 = _moments3(P, C, g, n, m0, m1, m2, s, _inverse(s))
    return _eigen3(P, C, g, n, m0, m1, m2, s, a00, a11, a22, a01, a02, a12)


@njit(cache=True, error_model="numpy", inline="always")
def _cos_third_acos(r):
    """cos(acos(r) / 3) for r in [-1, 1]: the root in [1/2, 1] of 4 c^3 - 3 c = r.

    Newton from 1/2 + sqrt((1 + r) / 8) (exact at r = -1 and r = 1), four steps: within 3e-14
    wherever |r| <= 1 - 1e-6 (closer to -1 the root itself is that ill-conditioned, and the
    eigenvalues are refined anyway). No library call, so loops over it vectorise.
    """
    c = 0.5 + 0.5 * math.sqrt(0.5 * (1.0 + r))
    for _ in range(4):
        slope = 12.0 * c * c - 3.0
        c -= ((4.0 * c * c - 3.0) * c - r) / (slope if slope != 0.0 else 1.0)
    return c


@njit(cache=True, error_model="numpy", inline="always")
def _smith(a00, a11, a22, a01, a02, a12):
    """Smith's closed-form eigenvalues (largest, middle, smallest) of a symmetric 3x3 matrix,
    with r = det(B) / 2 (B = (C - q I) / p) and p; branch free."""
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    safe_p = p if p > 0.0 else 1.0
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    rr = det / (2.0 * safe_p * safe_p * safe_p)
    rr = -1.0 if rr < -1.0 else rr
    rr = 1.0 if rr > 1.0 else rr
    c = _cos_third_acos(rr)  # cos(phi), phi = acos(r) / 3 in [0, pi / 3]
    one_minus = 1.0 - c * c
    sn = math.sqrt(one_minus if one_minus > 0.0 else 0.0)
    largest = q + 2.0 * p * c
    # cos(phi + 2 pi / 3) = -cos(phi) / 2 - sqrt(3) sin(phi) / 2
    smallest = q - p * (c + _SQRT3 * sn)
    middle = 3.0 * q - largest - smallest
    return largest, middle, smallest, rr, p


@njit(cache=True, error_model="numpy")
def _eigen3(P, C, g, n, m0, m1, m2, s, a00, a11, a22, a01, a02, a12):
    """The variances of :func:`_variances3` from the mean, scale and 1/n second moments."""
    # Flat sets (the usual case on sheet metal): det(C) <= 1e-13 trace e2 with e2 >= 2e-3 trace^2
    # (e2 the sum of the principal 2x2 minors) puts the smallest eigenvalue below ~1e-12 trace and
    # the middle one above ~1e-3 trace, so the null vector of C itself is the thin axis to ~1e-10
    # relative accuracy of the variances measured along it: no trigonometric eigenvalues needed.
    trace = a00 + a11 + a22
    e2 = (a00 * a11 - a01 * a01) + (a00 * a22 - a02 * a02) + (a11 * a22 - a12 * a12)
    det0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02) + a02 * (a01 * a12 - a11 * a02)
    if trace > 0.0 and e2 >= 2e-3 * trace * trace and abs(det0) <= 1e-13 * trace * e2:
        return _refine(P, C, g, n, m0, m1, m2, s, a00, a11, a22, a01, a02, a12, trace, e2 / trace, 0.0)
    largest, middle, smallest, rr, p = _smith(a00, a11, a22, a01, a02, a12)
    near_repeated = abs(rr) > 1.0 - 1e-6 and p > 0.0
    if not (near_repeated or smallest < 1e-4 * largest):
        return largest, middle, smallest, s
    return _refine(P, C, g, n, m0, m1, m2, s, a00, a11, a22, a01, a02, a12, largest, middle, smallest)


@njit(cache=True, error_model="numpy")
def _mean3(P, C, g, n):
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        m0 += P[r, 0]
        m1 += P[r, 1]
        m2 += P[r, 2]
    return m0 / n, m1 / n, m2 / n  # divided (not times 1/n): coincident contacts centre to 0 exactly


@njit(cache=True, error_model="numpy")
def _moments3(P, C, g, n, m0, m1, m2, s, inv):
    """The 1/n second moments (a00, a11, a22, a01, a02, a12) of the contacts centred at m, over s."""
    a00 = 0.0
    a11 = 0.0
    a22 = 0.0
    a01 = 0.0
    a02 = 0.0
    a12 = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        x = _scaled(P[r, 0] - m0, s, inv)
        y = _scaled(P[r, 1] - m1, s, inv)
        z = _scaled(P[r, 2] - m2, s, inv)
        a00 += x * x
        a11 += y * y
        a22 += z * z
        a01 += x * y
        a02 += x * z
        a12 += y * z
    inv_n = 1.0 / n
    return a00 * inv_n, a11 * inv_n, a22 * inv_n, a01 * inv_n, a02 * inv_n, a12 * inv_n


@njit(cache=True, error_model="numpy")
def _triangle(P, C, g, n, m0, m1, m2, s):
    """Variances of three contacts: (largest, middle, 0) from the triangle in its plane.

    Centred, the three contacts span a plane with all pairwise cross products equal to
    c = x0 x x1. In the in-plane frame (e1 along the farthest contact x_a, e2 = unit(c) x e1)
    the other two contacts have coordinates (g_i / |x_a|, +-|c| / |x_a|), g_i = x_a . x_i,
    so the half gap of the 2x2 covariance is sqrt((A / 2)^2 + |c|^2 (g1 - g2)^2) / (3 q_a)
    with A = q_a^2 + g1^2 + g2^2 - 2 |c|^2: no cancellation when the two variances nearly
    coincide (the classic T/2 + sqrt(T^2/4 - product) keeps only half the digits there).
    The middle variance is product / largest, accurate for needle triangles.
    """
    inv = _inverse(s)
    r0, r1, r2 = _row(C, g, n, 0), _row(C, g, n, 1), _row(C, g, n, 2)
    x0 = _scaled(P[r0, 0] - m0, s, inv)
    y0 = _scaled(P[r0, 1] - m1, s, inv)
    z0 = _scaled(P[r0, 2] - m2, s, inv)
    x1 = _scaled(P[r1, 0] - m0, s, inv)
    y1 = _scaled(P[r1, 1] - m1, s, inv)
    z1 = _scaled(P[r1, 2] - m2, s, inv)
    x2 = _scaled(P[r2, 0] - m0, s, inv)
    y2 = _scaled(P[r2, 1] - m1, s, inv)
    z2 = _scaled(P[r2, 2] - m2, s, inv)
    q0 = x0 * x0 + y0 * y0 + z0 * z0
    q1 = x1 * x1 + y1 * y1 + z1 * z1
    q2 = x2 * x2 + y2 * y2 + z2 * z2
    total = (q0 + q1 + q2) / 3.0
    cx = y0 * z1 - z0 * y1
    cy = z0 * x1 - x0 * z1
    cz = x0 * y1 - y0 * x1
    cross_sq = cx * cx + cy * cy + cz * cz
    if not cross_sq > 0.0:
        return total, 0.0, 0.0, s
    g01 = x0 * x1 + y0 * y1 + z0 * z1
    g02 = x0 * x2 + y0 * y2 + z0 * z2
    g12 = x1 * x2 + y1 * y2 + z1 * z2
    if q0 >= q1 and q0 >= q2:
        qa, g1, g2 = q0, g01, g02
    elif q1 >= q2:
        qa, g1, g2 = q1, g01, g12
    else:
        qa, g1, g2 = q2, g02, g12
    half_a = 0.5 * (qa * qa + g1 * g1 + g2 * g2 - 2.0 * cross_sq)
    gap = g1 - g2
    largest = 0.5 * total + math.sqrt(half_a * half_a + cross_sq * gap * gap) / (3.0 * qa)
    return largest, cross_sq / 3.0 / largest, 0.0, s


@njit(cache=True, error_model="numpy")
def _refine(P, C, g, n, m0, m1, m2, s, a00, a11, a22, a01, a02, a12, largest, middle, smallest):
    """Variances measured on the data along closed-form principal axes (flat, collinear, symmetric sets)."""
    inv = _inverse(s)
    # flat sets: the thin axis is well separated (middle >= 1e-3 largest), so its eigenvector is
    # accurate, and so are the in-plane variances taken from C: one short pass over the data
    flat = smallest < 1e-4 * largest and middle >= 1e-3 * largest
    lam = smallest if flat or (middle - smallest) >= (largest - middle) else largest
    b00 = a00 - lam
    b11 = a11 - lam
    b22 = a22 - lam
    # eigenvector: the largest cross product of two rows of C - lambda I
    best = -1.0
    ax = ay = az = 0.0
    for k in range(3):
        if k == 0:  # row 0 x row 1
            cx, cy, cz = a01 * a12 - a02 * b11, a02 * a01 - b00 * a12, b00 * b11 - a01 * a01
        elif k == 1:  # row 0 x row 2
            cx, cy, cz = a01 * b22 - a02 * a12, a02 * a02 - b00 * b22, b00 * a12 - a01 * a02
        else:  # row 1 x row 2
            cx, cy, cz = b11 * b22 - a12 * a12, a12 * a02 - a01 * b22, a01 * a12 - b11 * a02
        norm = cx * cx + cy * cy + cz * cz
        if norm > best:
            best = norm
            ax, ay, az = cx, cy, cz
    if not best > 0.0:
        # C - lambda I has rank <= 1: lambda is (numerically) a repeated eigenvalue and every
        # vector orthogonal to the nonzero row (if any) is an eigenvector
        rx, ry, rz = b00, a01, a02
        if b11 * b11 + a01 * a01 + a12 * a12 > rx * rx + ry * ry + rz * rz:
            rx, ry, rz = a01, b11, a12
        if b22 * b22 + a02 * a02 + a12 * a12 > rx * rx + ry * ry + rz * rz:
            rx, ry, rz = a02, a12, b22
        if rx * rx + ry * ry + rz * rz > 0.0:
            # r x (axis least aligned with r)
            if abs(rx) <= abs(ry) and abs(rx) <= abs(rz):
                ax, ay, az = 0.0, rz, -ry
            elif abs(ry) <= abs(rz):
                ax, ay, az = -rz, 0.0, rx
            else:
                ax, ay, az = ry, -rx, 0.0
        else:
            ax, ay, az = 1.0, 0.0, 0.0
    unit = 1.0 / max(math.sqrt(ax * ax + ay * ay + az * az), 1e-300)
    ax *= unit
    ay *= unit
    az *= unit
    # e1 = unit(axis x e_least), e_least the coordinate axis least aligned with axis
    if abs(ax) <= abs(ay) and abs(ax) <= abs(az):
        ux, uy, uz = 0.0, az, -ay
    elif abs(ay) <= abs(az):
        ux, uy, uz = -az, 0.0, ax
    else:
        ux, uy, uz = ay, -ax, 0.0
    unit = 1.0 / max(math.sqrt(ux * ux + uy * uy + uz * uz), 1e-300)
    ux *= unit
    uy *= unit
    uz *= unit
    vx = ay * uz - az * uy
    vy = az * ux - ax * uz
    vz = ax * uy - ay * ux
    along = 0.0
    if flat:
        # in-plane variances from the 2x2 in-plane covariance in closed form: both are at least
        # 1e-3 of the largest, so its absolute accuracy (eps times the largest) is enough; only
        # the thin variance is measured on the data, along the axis
        a = a00 * ux * ux + a11 * uy * uy + a22 * uz * uz + 2.0 * (a01 * ux * uy + a02 * ux * uz + a12 * uy * uz)
        d = a00 * vx * vx + a11 * vy * vy + a22 * vz * vz + 2.0 * (a01 * vx * vy + a02 * vx * vz + a12 * vy * vz)
        b = (a00 * ux * vx + a11 * uy * vy + a22 * uz * vz + a01 * (ux * vy + uy * vx) + a02 * (ux * vz + uz * vx)
             + a12 * (uy * vz + uz * vy))
        half_gap = math.sqrt(0.25 * (a - d) * (a - d) + b * b)
        for i in range(n):
            r = _row(C, g, n, i)
            t = (_scaled(P[r, 0] - m0, s, inv) * ax + _scaled(P[r, 1] - m1, s, inv) * ay
                 + _scaled(P[r, 2] - m2, s, inv) * az)
            along += t * t
        v0, v1, v2 = _sort3(along / n, 0.5 * (a + d) + half_gap, 0.5 * (a + d) - half_gap)
        return v0, v1, v2, s
    a = 0.0
    d = 0.0
    b = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        x = _scaled(P[r, 0] - m0, s, inv)
        y = _scaled(P[r, 1] - m1, s, inv)
        z = _scaled(P[r, 2] - m2, s, inv)
        t = x * ax + y * ay + z * az
        p1 = x * ux + y * uy + z * uz
        p2 = x * vx + y * vy + z * vz
        along += t * t
        a += p1 * p1
        d += p2 * p2
        b += p1 * p2
    c, sn = _rotation_2d(a / n, d / n, b / n)
    first = 0.0
    second = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        x = _scaled(P[r, 0] - m0, s, inv)
        y = _scaled(P[r, 1] - m1, s, inv)
        z = _scaled(P[r, 2] - m2, s, inv)
        p1 = x * ux + y * uy + z * uz
        p2 = x * vx + y * vy + z * vz
        f1 = c * p1 + sn * p2
        f2 = c * p2 - sn * p1
        first += f1 * f1
        second += f2 * f2
    v0, v1, v2 = _sort3(along / n, first / n, second / n)
    return v0, v1, v2, s


@njit(cache=True, error_model="numpy")
def _quality3(P, C, g, b0, b1):
    """SDQM of a grasp of three contacts in 3D; NaN when a coordinate is not finite."""
    return _quality3_rows(P, _row(C, g, 3, 0), _row(C, g, 3, 1), _row(C, g, 3, 2), b0, b1)


@njit(cache=True, error_model="numpy")
def _quality3_rows(P, r0, r1, r2, b0, b1):
    """SDQM of the three contacts in rows r0, r1, r2 of P (see :func:`_quality3_values`)."""
    return _quality3_values(P[r0, 0], P[r0, 1], P[r0, 2], P[r1, 0], P[r1, 1], P[r1, 2], P[r2, 0], P[r2, 1], P[r2, 2],
                            b0, b1)


@njit(cache=True, error_model="numpy", inline="always")
def _quality3_values(px0, py0, pz0, px1, py1, pz1, px2, py2, pz2, b0, b1):
    """SDQM of three contacts given by their coordinates, branch free (loops over it vectorise).

    The same closed form as :func:`_triangle`, with the two largest lengths ``b0``, ``b1``
    (the third deviation of three contacts is 0); every special case (non-finite input,
    coincident or collinear contacts, subnormal scale) is a select, not a branch.
    """
    check = (px0 - px0) + (py0 - py0) + (pz0 - pz0) + (px1 - px1) + (py1 - py1) + (pz1 - pz1) \
        + (px2 - px2) + (py2 - py2) + (pz2 - pz2)
    m0 = (px0 + px1 + px2) / 3.0  # divided (not times 1/3) so that coincident contacts centre to 0 exactly
    m1 = (py0 + py1 + py2) / 3.0
    m2 = (pz0 + pz1 + pz2) / 3.0
    x0, y0, z0 = px0 - m0, py0 - m1, pz0 - m2
    x1, y1, z1 = px1 - m0, py1 - m1, pz1 - m2
    x2, y2, z2 = px2 - m0, py2 - m1, pz2 - m2
    s = _fmax(_fmax(_fmax(abs(x0), abs(y0)), _fmax(abs(z0), abs(x1))),
              _fmax(_fmax(abs(y1), abs(z1)), _fmax(_fmax(abs(x2), abs(y2)), abs(z2))))
    # unit scale; a subnormal scale is first lifted by an exact power of two (1 / s would overflow)
    lift = _LIFT if s < 1e-300 else 1.0
    lifted = s * lift
    inv = 1.0 / (lifted if lifted > 0.0 else 1.0)
    x0, y0, z0 = x0 * lift * inv, y0 * lift * inv, z0 * lift * inv
    x1, y1, z1 = x1 * lift * inv, y1 * lift * inv, z1 * lift * inv
    x2, y2, z2 = x2 * lift * inv, y2 * lift * inv, z2 * lift * inv
    q0 = x0 * x0 + y0 * y0 + z0 * z0
    q1 = x1 * x1 + y1 * y1 + z1 * z1
    q2 = x2 * x2 + y2 * y2 + z2 * z2
    total = (q0 + q1 + q2) * _THIRD
    cx = y0 * z1 - z0 * y1
    cy = z0 * x1 - x0 * z1
    cz = x0 * y1 - y0 * x1
    cross_sq = cx * cx + cy * cy + cz * cz
    g01 = x0 * x1 + y0 * y1 + z0 * z1
    g02 = x0 * x2 + y0 * y2 + z0 * z2
    g12 = x1 * x2 + y1 * y2 + z1 * z2
    first = (q0 >= q1) & (q0 >= q2)
    second = q1 >= q2
    qa = q0 if first else (q1 if second else q2)
    g1 = g01 if (first | second) else g02
    g2 = g02 if first else g12
    planar = cross_sq > 0.0  # else collinear or coincident: one deviation
    half_a = 0.5 * (qa * qa + g1 * g1 + g2 * g2 - 2.0 * cross_sq)
    gap = g1 - g2
    largest = 0.5 * total + math.sqrt(half_a * half_a + cross_sq * gap * gap) / (3.0 * (qa if planar else 1.0))
    middle = cross_sq * _THIRD / (largest if planar else 1.0)
    value = (math.sqrt(largest) * s / b0 + math.sqrt(middle) * s / b1) * _THIRD
    value = value if planar else math.sqrt(total) * s / b0 * _THIRD
    return value if check == 0.0 else np.nan


#: Grasps per gathered block of the 3-clamp SIMD loop.
_LANES_BLOCK = 256


@njit(cache=True, error_model="numpy")
def _quality3_lanes(X, k, b0, b1, out):
    """:func:`_quality3_values` of the first k columns of X (9, block): a loop LLVM vectorises."""
    for j in range(k):
        out[j] = _quality3_values(X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j], X[6, j], X[7, j], X[8, j],
                                  b0, b1)


@njit(cache=True, error_model="numpy", inline="always")
def _fmax(a, b):
    return a if a > b else b


@njit(cache=True, error_model="numpy")
def _deviations(P, C, g, n, d):
    """Principal standard deviations (descending) of the contacts of grasp g; the third is 0 in 2D."""
    if d == 2:
        v0, v1, s = _variances2(P, C, g, n)
        v2 = 0.0
    else:
        v0, v1, v2, s = _variances3(P, C, g, n)
    return math.sqrt(max(v0, 0.0)) * s, math.sqrt(max(v1, 0.0)) * s, math.sqrt(max(v2, 0.0)) * s


@njit(cache=True, error_model="numpy")
def _quality(P, C, g, n, d, b):
    """SDQM of the contacts of grasp g with descending characteristic lengths ``b``."""
    s0, s1, s2 = _deviations(P, C, g, n, d)
    if d == 2:
        return (s0 / b[0] + s1 / b[1]) / 2.0
    return (s0 / b[0] + s1 / b[1] + s2 / b[2]) / 3.0


NO_INDEX = np.empty((0, 0), dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _finite_rows(P, C, g, n, d):
    """Whether every coordinate of grasp g is finite (x - x is 0 for finite x, NaN otherwise)."""
    t = 0.0
    for i in range(n):
        r = _row(C, g, n, i)
        for k in range(d):
            t += P[r, k] - P[r, k]
    return t == 0.0


@njit(cache=True, error_model="numpy")
def deviations_range(P, C, n, d, out, lo, hi):
    """Deviations of grasps lo..hi-1 into ``out``; the number of grasps with non-finite coordinates."""
    bad = 0
    for g in range(lo, hi):
        s0, s1, s2 = _deviations(P, C, g, n, d)
        out[g, 0] = s0
        out[g, 1] = s1
        if d == 3:
            out[g, 2] = s2
        if s0 != s0 and not _finite_rows(P, C, g, n, d):
            bad += 1
    return bad


@njit(cache=True, error_model="numpy")
def score(P, C, g, n, d, b):
    """SDQM of grasp g: the unrolled 3-clamp kernel or the general core (one definition for all callers)."""
    if n == 3 and d == 3:
        return _quality3(P, C, g, b[0], b[1])
    return _quality(P, C, g, n, d, b)


@njit(cache=True, error_model="numpy")
def sdqm3_range(P, C, b, out, lo, hi):
    """:func:`sdqm_range` for three contacts in 3D (compiled on its own: a 3-clamp run compiles
    only this)."""
    bad = 0
    n = 3
    d = 3
    # gather blocks of grasps into coordinate rows (structure of arrays), where the
    # branch-free closed form runs in SIMD lanes; same operations, bit-identical values
    X = np.empty((9, _LANES_BLOCK))
    values = np.empty(_LANES_BLOCK)
    for start in range(lo, hi, _LANES_BLOCK):
        k = min(_LANES_BLOCK, hi - start)
        for j in range(k):
            g = start + j
            for i in range(3):
                r = _row(C, g, 3, i)
                X[3 * i, j] = P[r, 0]
                X[3 * i + 1, j] = P[r, 1]
                X[3 * i + 2, j] = P[r, 2]
        _quality3_lanes(X, k, b[0], b[1], values)
        for j in range(k):
            out[start + j] = values[j]
    for g in range(lo, hi):
        if out[g] != out[g] and not _finite_rows(P, C, g, n, d):
            bad += 1
    return bad


@njit(cache=True, error_model="numpy")
def sdqm_range(P, C, n, d, b, out, lo, hi):
    """SDQM of grasps lo..hi-1 into ``out``; the number of grasps with non-finite coordinates.

    Three contacts in 3D: see :func:`sdqm3_range`.
    """
    bad = 0
    if d == 3 and n >= 4:
        # blocks in SIMD lanes: flat grasps take the lane code (the same operations as the
        # scalar flat path, so the same bits); the others the scalar core
        X = np.empty((3 * n, _LANES_BLOCK))
        S = np.empty((_LANE_ROWS, _LANES_BLOCK))
        for start in range(lo, hi, _LANES_BLOCK):
            k = min(_LANES_BLOCK, hi - start)
            for j in range(k):
                g = start + j
                for i in range(n):
                    r = _row(C, g, n, i)
                    X[3 * i, j] = P[r, 0]
                    X[3 * i + 1, j] = P[r, 1]
                    X[3 * i + 2, j] = P[r, 2]
            _lanes(X, n, k, b[0], b[1], b[2], S)
            for j in range(k):
                g = start + j
                if S[_FLAT, j] != 0.0:
                    out[g] = S[_VALUE, j]
                    continue
                if S[_TRIG, j] != 0.0:
                    out[g] = S[_TRIG_VALUE, j]
                    continue
                trace = S[_A00, j] + S[_A11, j] + S[_A22, j]
                if not (1e-100 <= trace <= 1e100):  # extreme size or not finite: the full scalar core
                    out[g] = _quality(P, C, g, n, d, b)
                    continue
                # the scalar core from the lane's moments (the same values it would compute)
                v0, v1, v2, s = _eigen3(P, C, g, n, S[_M0, j], S[_M1, j], S[_M2, j], 1.0, S[_A00, j], S[_A11, j],
                                        S[_A22, j], S[_A01, j], S[_A02, j], S[_A12, j])
                s0 = math.sqrt(max(v0, 0.0)) * s
                s1 = math.sqrt(max(v1, 0.0)) * s
                s2 = math.sqrt(max(v2, 0.0)) * s
                out[g] = (s0 / b[0] + s1 / b[1] + s2 / b[2]) / 3.0
    else:
        for g in range(lo, hi):
            out[g] = _quality(P, C, g, n, d, b)
    for g in range(lo, hi):
        if out[g] != out[g] and not _finite_rows(P, C, g, n, d):
            bad += 1
    return bad


# rows of the lane scratch of _lanes
_M0, _M1, _M2, _A00, _A11, _A22, _A01, _A02, _A12, _AX, _AY, _AZ, _ALONG, _FLAT, _VALUE, _TRIG, _TRIG_VALUE = range(17)
_LANE_ROWS = 17


@njit(cache=True, error_model="numpy")
def _lanes(X, n, k, b0, b1, b2, S):
    """SDQM of the grasps in the first k columns of X (3n, block) that need no refinement, in SIMD lanes.

    Mirrors, operation for operation, the scalar path of a flat set of moderate size in
    :func:`_variances3` (moments at scale 1, null vector of C, in-plane closed form, thin
    variance measured on the data) and :func:`_quality`, so the values are bit-identical.
    ``S[_FLAT, j]`` is 1 where grasp j is such a set (its value in ``S[_VALUE, j]``), else 0;
    likewise ``S[_TRIG, j]`` and ``S[_TRIG_VALUE, j]`` for the sets whose Smith eigenvalues
    are accurate as they are. The rest (refinement, extreme sizes) go to the scalar core.
    Every loop runs over the lanes j innermost, with selects instead of branches.
    """
    for j in range(k):
        S[_M0, j] = 0.0
        S[_M1, j] = 0.0
        S[_M2, j] = 0.0
    for i in range(n):
        for j in range(k):
            S[_M0, j] += X[3 * i, j]
            S[_M1, j] += X[3 * i + 1, j]
            S[_M2, j] += X[3 * i + 2, j]
    for j in range(k):
        S[_M0, j] = S[_M0, j] / n
        S[_M1, j] = S[_M1, j] / n
        S[_M2, j] = S[_M2, j] / n
        S[_A00, j] = 0.0
        S[_A11, j] = 0.0
        S[_A22, j] = 0.0
        S[_A01, j] = 0.0
        S[_A02, j] = 0.0
        S[_A12, j] = 0.0
    for i in range(n):
        for j in range(k):
            x = X[3 * i, j] - S[_M0, j]
            y = X[3 * i + 1, j] - S[_M1, j]
            z = X[3 * i + 2, j] - S[_M2, j]
            S[_A00, j] += x * x
            S[_A11, j] += y * y
            S[_A22, j] += z * z
            S[_A01, j] += x * y
            S[_A02, j] += x * z
            S[_A12, j] += y * z
    inv_n = 1.0 / n
    for j in range(k):
        a00 = S[_A00, j] * inv_n
        a11 = S[_A11, j] * inv_n
        a22 = S[_A22, j] * inv_n
        a01 = S[_A01, j] * inv_n
        a02 = S[_A02, j] * inv_n
        a12 = S[_A12, j] * inv_n
        S[_A00, j] = a00
        S[_A11, j] = a11
        S[_A22, j] = a22
        S[_A01, j] = a01
        S[_A02, j] = a02
        S[_A12, j] = a12
        trace = a00 + a11 + a22
        e2 = (a00 * a11 - a01 * a01) + (a00 * a22 - a02 * a02) + (a11 * a22 - a12 * a12)
        det0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02) + a02 * (a01 * a12 - a11 * a02)
        ok = (1e-100 <= trace) & (trace <= 1e100) & (e2 >= 2e-3 * trace * trace) & (abs(det0) <= 1e-13 * trace * e2)
        # the thin axis: the largest cross product of two rows of C (first of equals), as in _refine
        cx0, cy0, cz0 = a01 * a12 - a02 * a11, a02 * a01 - a00 * a12, a00 * a11 - a01 * a01
        cx1, cy1, cz1 = a01 * a22 - a02 * a12, a02 * a02 - a00 * a22, a00 * a12 - a01 * a02
        cx2, cy2, cz2 = a11 * a22 - a12 * a12, a12 * a02 - a01 * a22, a01 * a12 - a11 * a02
        n0 = cx0 * cx0 + cy0 * cy0 + cz0 * cz0
        n1 = cx1 * cx1 + cy1 * cy1 + cz1 * cz1
        n2 = cx2 * cx2 + cy2 * cy2 + cz2 * cz2
        take1 = n1 > n0
        best = n1 if take1 else n0
        ax = cx1 if take1 else cx0
        ay = cy1 if take1 else cy0
        az = cz1 if take1 else cz0
        take2 = n2 > best
        best = n2 if take2 else best
        ax = cx2 if take2 else ax
        ay = cy2 if take2 else ay
        az = cz2 if take2 else az
        ok = ok & (best > 0.0)
        length = math.sqrt(ax * ax + ay * ay + az * az)
        unit = 1.0 / (length if length > 1e-300 else 1e-300)
        S[_AX, j] = ax * unit
        S[_AY, j] = ay * unit
        S[_AZ, j] = az * unit
        S[_FLAT, j] = 1.0 if ok else 0.0
        S[_ALONG, j] = 0.0
    for i in range(n):
        for j in range(k):
            t = ((X[3 * i, j] - S[_M0, j]) * S[_AX, j] + (X[3 * i + 1, j] - S[_M1, j]) * S[_AY, j]
                 + (X[3 * i + 2, j] - S[_M2, j]) * S[_AZ, j])
            S[_ALONG, j] += t * t
    for j in range(k):
        a00 = S[_A00, j]
        a11 = S[_A11, j]
        a22 = S[_A22, j]
        a01 = S[_A01, j]
        a02 = S[_A02, j]
        a12 = S[_A12, j]
        ax = S[_AX, j]
        ay = S[_AY, j]
        az = S[_AZ, j]
        # e1 = unit(axis x e_least), e_least the coordinate axis least aligned with the axis
        pick_x = (abs(ax) <= abs(ay)) & (abs(ax) <= abs(az))
        pick_y = abs(ay) <= abs(az)
        ux = 0.0 if pick_x else (-az if pick_y else ay)
        uy = az if pick_x else (0.0 if pick_y else -ax)
        uz = -ay if pick_x else (ax if pick_y else 0.0)
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        unit = 1.0 / (length if length > 1e-300 else 1e-300)
        ux *= unit
        uy *= unit
        uz *= unit
        vx = ay * uz - az * uy
        vy = az * ux - ax * uz
        vz = ax * uy - ay * ux
        a = a00 * ux * ux + a11 * uy * uy + a22 * uz * uz + 2.0 * (a01 * ux * uy + a02 * ux * uz + a12 * uy * uz)
        d = a00 * vx * vx + a11 * vy * vy + a22 * vz * vz + 2.0 * (a01 * vx * vy + a02 * vx * vz + a12 * vy * vz)
        b = (a00 * ux * vx + a11 * uy * vy + a22 * uz * vz + a01 * (ux * vy + uy * vx) + a02 * (ux * vz + uz * vx)
             + a12 * (uy * vz + uz * vy))
        half_gap = math.sqrt(0.25 * (a - d) * (a - d) + b * b)
        v0 = S[_ALONG, j] / n
        v1 = 0.5 * (a + d) + half_gap
        v2 = 0.5 * (a + d) - half_gap
        # _sort3 with selects
        swap = v0 < v1
        v0, v1 = (v1 if swap else v0), (v0 if swap else v1)
        swap = v1 < v2
        v1, v2 = (v2 if swap else v1), (v1 if swap else v2)
        swap = v0 < v1
        v0, v1 = (v1 if swap else v0), (v0 if swap else v1)
        s0 = math.sqrt(v0 if v0 > 0.0 else 0.0) * 1.0
        s1 = math.sqrt(v1 if v1 > 0.0 else 0.0) * 1.0
        s2 = math.sqrt(v2 if v2 > 0.0 else 0.0) * 1.0
        S[_VALUE, j] = (s0 / b0 + s1 / b1 + s2 / b2) / 3.0
    # the other sets of moderate size: Smith's eigenvalues where they are accurate (as _eigen3)
    for j in range(k):
        largest, middle, smallest, rr, p = _smith(S[_A00, j], S[_A11, j], S[_A22, j], S[_A01, j], S[_A02, j],
                                                  S[_A12, j])
        trace = S[_A00, j] + S[_A11, j] + S[_A22, j]
        separated = (abs(rr) <= 1.0 - 1e-6) | (p <= 0.0)  # not near a repeated eigenvalue
        ok = (S[_FLAT, j] == 0.0) & (1e-100 <= trace) & (trace <= 1e100) & separated \
            & (smallest >= 1e-4 * largest)  # (NaN sets fail the trace test)
        s0 = math.sqrt(largest if largest > 0.0 else 0.0) * 1.0
        s1 = math.sqrt(middle if middle > 0.0 else 0.0) * 1.0
        s2 = math.sqrt(smallest if smallest > 0.0 else 0.0) * 1.0
        S[_TRIG, j] = 1.0 if ok else 0.0
        S[_TRIG_VALUE, j] = (s0 / b0 + s1 / b1 + s2 / b2) / 3.0
