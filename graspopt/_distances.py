"""Compiled distance kernels (numba): points to segments (free-edge distances) and box pairs
(clamp-clamp clearances), loops that numpy cannot vectorise without huge temporaries.

Importing this module imports numba; callers import it lazily. Every kernel is compiled with
``cache=True``, so only the first run on a machine pays the compile time. Each parallel
kernel has a serial twin running the same loop body (so the same bits); inputs smaller than
:data:`SERIAL_BELOW` work items take the serial one.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["segment_distances", "box_pair_distances", "SERIAL_BELOW"]

#: Work items (point-segment or box pairs x 256) below which a kernel runs on one thread: a
#: parallel launch costs ~10 us on an idle machine and milliseconds when the other cores are
#: busy (its threads wait for a time slice), far more than a small batch's work. The serial
#: and parallel kernels run the same loop body, so they return the same bits.
SERIAL_BELOW = 1 << 16


@njit(cache=True)
def _segment_one(points, p, start, delta, length_sq, distance, offset):
    """The nearest segment to point p (the loop body of both segment kernels)."""
    px, py, pz = points[p, 0], points[p, 1], points[p, 2]
    best, bx, by, bz = np.inf, 0.0, 0.0, 0.0
    for s in range(start.shape[0]):
        rx, ry, rz = px - start[s, 0], py - start[s, 1], pz - start[s, 2]
        t = (rx * delta[s, 0] + ry * delta[s, 1] + rz * delta[s, 2]) / length_sq[s]
        t = min(max(t, 0.0), 1.0)
        ox, oy, oz = rx - t * delta[s, 0], ry - t * delta[s, 1], rz - t * delta[s, 2]
        d = ox * ox + oy * oy + oz * oz
        if d < best:
            best, bx, by, bz = d, ox, oy, oz
    distance[p] = np.sqrt(best)
    offset[p, 0], offset[p, 1], offset[p, 2] = bx, by, bz


@njit(cache=True, parallel=True)
def _segment_distances(points, start, delta, length_sq, distance, offset):
    for p in prange(points.shape[0]):
        _segment_one(points, p, start, delta, length_sq, distance, offset)


@njit(cache=True)
def _segment_distances_serial(points, start, delta, length_sq, distance, offset):
    for p in range(points.shape[0]):
        _segment_one(points, p, start, delta, length_sq, distance, offset)


def segment_distances(points, segments):
    """Distance from every point to the nearest of a set of segments, and the offset to it.

    Parameters
    ----------
    points : (p, 3) float
    segments : (e, 2, 3) float
        End points; e >= 1.

    Returns
    -------
    distance : (p,) float
    offset : (p, 3) float
        From the nearest point of the nearest segment to the point (the first of equal ones).

    Examples
    --------
    >>> d, o = segment_distances(np.array([[0.5, 2.0, 0.0]]), np.array([[[0.0, 0, 0], [1.0, 0, 0]]]))
    >>> d, o
    (array([2.]), array([[0., 2., 0.]]))
    """
    points = np.ascontiguousarray(points, dtype=float)
    start = np.ascontiguousarray(segments[:, 0], dtype=float)
    delta = np.ascontiguousarray(segments[:, 1] - segments[:, 0], dtype=float)
    length_sq = np.maximum((delta**2).sum(axis=1), 1e-300)
    distance = np.empty(len(points))
    offset = np.empty((len(points), 3))
    kernel = _segment_distances if len(points) * len(start) >= SERIAL_BELOW else _segment_distances_serial
    kernel(points, start, delta, length_sq, distance, offset)
    return distance, offset


_BOX_CORNERS = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
_BOX_EDGES = np.array(
    [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(_BOX_CORNERS[i] != _BOX_CORNERS[j]) == 1], dtype=np.int64
)


@njit(cache=True)
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@njit(cache=True)
def _onto_box(p, center, rotation, half, out):
    """The point of the box nearest to p (clamped local coordinates), into out."""
    for i in range(3):
        out[i] = center[i]
    for m in range(3):
        local = 0.0
        for i in range(3):
            local += rotation[i, m] * (p[i] - center[i])
        local = min(max(local, -half[m]), half[m])
        for i in range(3):
            out[i] += rotation[i, m] * local


@njit(cache=True)
def _segment_pair(p1, q1, p2, q2, out1, out2):
    """Closest points of segments p1-q1 and p2-q2 (Ericson's method, as the numpy reference)."""
    a = e = b = c = f = 0.0
    for i in range(3):
        d1, d2, r = q1[i] - p1[i], q2[i] - p2[i], p1[i] - p2[i]
        a += d1 * d1
        e += d2 * d2
        b += d1 * d2
        c += d1 * r
        f += d2 * r
    denom = a * e - b * b
    if denom > 1e-14 * max(a * e, 1e-300):
        s = min(max((b * f - c * e) / denom, 0.0), 1.0)
    else:
        s = 0.0
    t = (b * s + f) / e
    if t < 0:
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1:
        s = min(max((b - c) / a, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    for i in range(3):
        out1[i] = p1[i] + s * (q1[i] - p1[i])
        out2[i] = p2[i] + t * (q2[i] - p2[i])


@njit(cache=True)
def _box_pair_one(k, ca, ra, ha, cb, rb, hb, cutoff, corners, edges, distance, point_a, point_b, direction):
    """Box pair k (the loop body of both box-pair kernels)."""
    # separating axes: the 3 + 3 face normals and the 9 edge cross products
    best, best_along = -np.inf, 0.0
    best_axis = np.zeros(3)
    axis = np.zeros(3)
    for l in range(15):
        if l < 3:
            for i in range(3):
                axis[i] = ra[k, i, l]
        elif l < 6:
            for i in range(3):
                axis[i] = rb[k, i, l - 3]
        else:
            p, q = (l - 6) // 3, (l - 6) % 3
            axis[0] = ra[k, 1, p] * rb[k, 2, q] - ra[k, 2, p] * rb[k, 1, q]
            axis[1] = ra[k, 2, p] * rb[k, 0, q] - ra[k, 0, p] * rb[k, 2, q]
            axis[2] = ra[k, 0, p] * rb[k, 1, q] - ra[k, 1, p] * rb[k, 0, q]
        length = np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
        if length <= 1e-9:
            continue
        for i in range(3):
            axis[i] /= length
        radius_a = radius_b = along = 0.0
        for m in range(3):
            dot_a = dot_b = 0.0
            for i in range(3):
                dot_a += axis[i] * ra[k, i, m]
                dot_b += axis[i] * rb[k, i, m]
            radius_a += ha[k, m] * abs(dot_a)
            radius_b += hb[k, m] * abs(dot_b)
        for i in range(3):
            along += axis[i] * (cb[k, i] - ca[k, i])
        gap = abs(along) - radius_a - radius_b
        if gap > best:
            best, best_along = gap, along
            for i in range(3):
                best_axis[i] = axis[i]
    if best >= cutoff:
        distance[k] = np.inf
        return
    if best <= 0:  # overlapping: minus the penetration depth along the best axis
        flip = -_sign(best_along if best_along != 0 else 1.0)
        for i in range(3):
            best_axis[i] *= flip
        for i in range(3):
            support_a = ca[k, i]
            support_b = cb[k, i]
            for m in range(3):
                proj_a = proj_b = 0.0
                for j in range(3):
                    proj_a += ra[k, j, m] * best_axis[j]
                    proj_b += rb[k, j, m] * best_axis[j]
                support_a -= ra[k, i, m] * ha[k, m] * _sign(proj_a)
                support_b += rb[k, i, m] * hb[k, m] * _sign(proj_b)
            point_a[k, i] = point_b[k, i] = 0.5 * (support_a + support_b)
            direction[k, i] = best_axis[i]
        distance[k] = best
        return
    corner_a = np.empty((8, 3))
    corner_b = np.empty((8, 3))
    for v in range(8):
        for i in range(3):
            corner_a[v, i] = ca[k, i]
            corner_b[v, i] = cb[k, i]
            for m in range(3):
                corner_a[v, i] += ra[k, i, m] * corners[v, m] * ha[k, m]
                corner_b[v, i] += rb[k, i, m] * corners[v, m] * hb[k, m]
    nearest = np.inf
    pa, pb = np.empty(3), np.empty(3)
    qa, qb = np.empty(3), np.empty(3)
    for v in range(8):  # corners of a onto b
        _onto_box(corner_a[v], cb[k], rb[k], hb[k], qb)
        d = (corner_a[v, 0] - qb[0]) ** 2 + (corner_a[v, 1] - qb[1]) ** 2 + (corner_a[v, 2] - qb[2]) ** 2
        if d < nearest:
            nearest = d
            pa[:] = corner_a[v]
            pb[:] = qb
    for v in range(8):  # corners of b onto a
        _onto_box(corner_b[v], ca[k], ra[k], ha[k], qa)
        d = (qa[0] - corner_b[v, 0]) ** 2 + (qa[1] - corner_b[v, 1]) ** 2 + (qa[2] - corner_b[v, 2]) ** 2
        if d < nearest:
            nearest = d
            pa[:] = qa
            pb[:] = corner_b[v]
    for ea in range(12):
        for eb in range(12):
            _segment_pair(corner_a[edges[ea, 0]], corner_a[edges[ea, 1]], corner_b[edges[eb, 0]], corner_b[edges[eb, 1]], qa, qb)
            d = (qa[0] - qb[0]) ** 2 + (qa[1] - qb[1]) ** 2 + (qa[2] - qb[2]) ** 2
            if d < nearest:
                nearest = d
                pa[:] = qa
                pb[:] = qb
    distance[k] = np.sqrt(nearest)
    norm = distance[k]
    for i in range(3):
        point_a[k, i], point_b[k, i] = pa[i], pb[i]
        direction[k, i] = (pa[i] - pb[i]) / norm if norm > 0 else 0.0


@njit(cache=True, parallel=True)
def _box_pairs(ca, ra, ha, cb, rb, hb, cutoff, corners, edges, distance, point_a, point_b, direction):
    for k in prange(ca.shape[0]):
        _box_pair_one(k, ca, ra, ha, cb, rb, hb, cutoff, corners, edges, distance, point_a, point_b, direction)


@njit(cache=True)
def _box_pairs_serial(ca, ra, ha, cb, rb, hb, cutoff, corners, edges, distance, point_a, point_b, direction):
    for k in range(ca.shape[0]):
        _box_pair_one(k, ca, ra, ha, cb, rb, hb, cutoff, corners, edges, distance, point_a, point_b, direction)


def box_pair_distances(center_a, rotation_a, half_a, center_b, rotation_b, half_b, cutoff=np.inf):
    """Exact signed distances between pairs of oriented boxes (see
    :func:`graspopt.constraints.box_pair_distance`), compiled; pairs whose separating axis
    shows them at least ``cutoff`` apart report ``inf`` without the exact distance.

    Returns
    -------
    distance : (k,) float
    point_a, point_b, direction : (k, 3) float
    """
    arrays = [np.ascontiguousarray(x, dtype=float) for x in (center_a, rotation_a, half_a, center_b, rotation_b, half_b)]
    k = len(arrays[0])
    distance = np.empty(k)
    point_a, point_b, direction = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros((k, 3))
    kernel = _box_pairs if 256 * k >= SERIAL_BELOW else _box_pairs_serial
    kernel(*arrays, float(cutoff), _BOX_CORNERS, _BOX_EDGES, distance, point_a, point_b, direction)
    return distance, point_a, point_b, direction
