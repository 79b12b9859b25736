"""Compiled recovery of the shell's surface von Mises stress at element corners (private).

:meth:`graspopt.fem.LayoutEvaluator.evaluate` recovers the stresses of many displacement
fields at once; numpy's version (gather the element unknowns, a stacked matmul by the
corner stress operator, the von Mises formula) writes two arrays of ``36 x`` the field size.
This kernel does the three per element and keeps only the corner values. Importing this
module imports numba; the evaluator imports it lazily. Compiled with ``cache=True``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["corner_von_mises"]


@njit(cache=True, parallel=True)
def _corner_von_mises(operator, dofs, fields, out):
    n_faces, m = operator.shape[0], fields.shape[0]
    for f in prange(n_faces):
        local = np.empty((18, m))
        for a in range(18):
            dof = dofs[f, a]
            for j in range(m):
                local[a, j] = fields[j, dof]
        tensors = np.zeros((36, m))
        for row in range(36):
            for a in range(18):
                weight = operator[f, row, a]
                if weight != 0.0:
                    for j in range(m):
                        tensors[row, j] += weight * local[a, j]
        for surface in range(2):
            for corner in range(3):
                q = 3 * surface + corner
                for j in range(m):
                    xx, yy, zz = tensors[q, j], tensors[6 + q, j], tensors[12 + q, j]
                    xy, yz, zx = tensors[18 + q, j], tensors[24 + q, j], tensors[30 + q, j]
                    out[3 * f + corner, surface * m + j] = np.sqrt(
                        0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy**2 + yz**2 + zx**2))


def corner_von_mises(operator, dofs, fields):
    """(3 e, 2 m) von Mises stress at the corners of each element, bottom then top surface.

    Parameters
    ----------
    operator : (e, 36, 18) float
        Corner stress tensors of each element from its 18 unknowns (rows: component
        ``xx, yy, zz, xy, yz, zx`` x surface x corner).
    dofs : (e, 18) int
        The element's unknowns in the field.
    fields : (m, N) float
        ``m`` displacement fields, one per row.

    Returns
    -------
    corner : (3 e, 2 m) float
        Row ``3 f + c`` (element f, corner c), column ``s m + j`` (surface s, field j).

    Examples
    --------
    >>> operator = np.zeros((1, 36, 18)); operator[0, 0, 0] = 1.0   # xx at the bottom first corner = u_0
    >>> corner_von_mises(operator, np.arange(18)[None], np.eye(18)[:1] * 2.0)[:, 0]
    array([2., 0., 0.])
    """
    operator = np.ascontiguousarray(operator, dtype=float)
    fields = np.ascontiguousarray(fields, dtype=float)
    out = np.empty((3 * operator.shape[0], 2 * fields.shape[0]))
    _corner_von_mises(operator, np.ascontiguousarray(dofs, dtype=np.int64), fields, out)
    return out
