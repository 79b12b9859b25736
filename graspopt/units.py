"""Units and the package's physical constants and defaults.

Everything inside graspopt is SI (m, kg, N, Pa); ``units=`` arguments convert at the boundary.
"""

from __future__ import annotations

from ._checks import GraspoptError

__all__ = ["UNITS", "unit_scale", "GRAVITY", "DEFAULT_THICKNESS", "METHODS"]

#: Standard gravity, m/s^2.
GRAVITY = 9.80665

#: Thickness in metres given to an open surface when none is stated (a 2 mm sheet).
DEFAULT_THICKNESS = 2.0e-3

#: The grasp search methods, as ``method=`` of :func:`graspopt.plan` and a problem's
#: ``[search] method``: the continuous optimizer, best-of-m sampling, the exhaustive optimum.
METHODS = ("optimize", "sample", "exhaustive")

#: Length units accepted by ``units=`` arguments, as metres per unit.
UNITS = {"m": 1.0, "cm": 1.0e-2, "mm": 1.0e-3, "in": 0.0254, "inch": 0.0254, "ft": 0.3048}


def unit_scale(units: str) -> float:
    """Metres per unit of a length unit name.

    Parameters
    ----------
    units : str
        One of ``"m"``, ``"cm"``, ``"mm"``, ``"in"``, ``"ft"``.

    Returns
    -------
    scale : float
        Metres per unit.

    Examples
    --------
    >>> unit_scale("mm")
    0.001
    """
    try:
        return UNITS[str(units).lower()]
    except KeyError:
        raise GraspoptError(f"units: unknown unit {units!r}; expected one of {sorted(UNITS)}") from None
