"""Compiled kernels (numba) for the hot loops that numpy cannot vectorise without huge temporaries.

Importing this module imports numba; callers import it lazily. Every kernel is compiled with
``cache=True``, so only the first run on a machine pays the compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["segment_distances"]


@njit(cache=True, parallel=True)
def _segment_distances(points, start, delta, length_sq, distance, offset):
    for p in prange(points.shape[0]):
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
    _segment_distances(points, start, delta, length_sq, distance, offset)
    return distance, offset
