"""Argument validators shared by every module: one rule each, errors that name the argument.

Every check raises :class:`GraspoptError` (a ``ValueError``) whose message starts with the
name of the offending argument, so a user can catch the package's own errors and read which
input to fix.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = [
    "GraspoptError",
    "BadInputError",
    "InfeasibleDemandError",
    "ResourceLimitError",
    "finite_array",
    "finite_number",
    "positive",
    "nonnegative",
    "count",
    "index_array",
    "generator",
    "vector3",
    "unit_vectors",
    "friction",
    "MU_MIN",
    "MU_MAX",
    "MAX_SAMPLES",
    "MAX_EXTENT",
    "MAX_CLAMPS",
    "in_range",
    "MATERIAL_RANGES",
    "MIN_PART_EXTENT",
    "MAX_COORDINATE",
    "MIN_SPREAD",
]

#: Smallest nonzero Coulomb friction coefficient accepted (0 itself is the frictionless
#: model). Measured: 3 clamps on a triangle holding an in-plane load (closing force
#: W / (2 mu n)) are exact to 1e-9 down to mu = 1e-5 and lose the solution at 1e-6; but 200
#: random 3-clamp grasps under 6 random load cases leave an equilibrium error of up to
#: 1.6e-4 of the load at mu = 1e-4 (3 % not solved), 2.6e-8 at 1e-3 and 3e-11 at 0.5. So
#: 1e-3: far below any real pair of materials (PTFE on steel is about 0.04).
MU_MIN = 1.0e-3

#: Largest Coulomb friction coefficient accepted. Measured as for :data:`MU_MIN` (the force
#: programs scale forces by load / mu for mu > 1, where friction carries loads at ~load / mu):
#: exact to 2e-8 up to mu = 1e4 on the triangle; 200 random grasps all solve at 1e3
#: (equilibrium error 4e-13) but 10 % fail at 1e4, and at 1e5 even a normal load fails. Real
#: pads stay below about 3, so mu > 1e3 only ever meant "infinite friction".
MU_MAX = 1.0e3

#: Largest coordinate, m, of anything placed in a collision scene (part, obstacles, clamps):
#: fcl is exact and fast to 1e12 m but segfaults near 1e14 m and runs for minutes near 1e15 m;
#: 1000 km is far beyond any cell and far below both.
MAX_EXTENT = 1.0e6

#: Largest number of grasps a search may sample or evaluate (``m`` of ``graspopt.sample`` and
#: ``--m``): 10 million grasps of 3 clamps are about 1 GB of points and hours of measures.
MAX_SAMPLES = 10_000_000

#: Most clamps (contacts) of one grasp a search may place: every measure, the force program
#: (6 load cases x n clamps x 2 jaws cones) and the stress model grow with it.
MAX_CLAMPS = 100


#: Physical ranges of a material's constants, ``{key: (low, high, unit)}``, inclusive. Density:
#: from foams (~10 kg/m^3) to osmium (22,600) with margins. Young's modulus: from soft rubber
#: (~1 MPa) to diamond (1.2 TPa). Yield strength: from lead (~5 MPa) to the strongest steels and
#: ceramics (a few GPa), with margins; NaN means unknown. Outside them the number is a typing or
#: unit error (``yield_strength = -1``, ``youngs_modulus = 1e-300``), not a material.
MATERIAL_RANGES = {
    "density": (1.0, 1.0e5, "kg/m^3"),
    "youngs_modulus": (1.0e5, 1.0e13, "Pa"),
    "yield_strength": (1.0e4, 1.0e11, "Pa"),
}

#: Smallest largest extent of a part, m (a micrometre; the shape generators' MIN_LENGTH).
MIN_PART_EXTENT = 1.0e-6

#: Largest magnitude of a contact coordinate of a grasp, and smallest nonzero spread of its
#: contacts about their centroid (either unit): the arithmetic guards of the measures. The
#: torque length is computed on coordinates divided by their largest one, so the measures are
#: scale invariant between them. Measured on random 4-clamp grasps scaled by 1e-300 ... 1e300:
#: LBW, MSV and VGW equal those of scale 1 to 1e-15 and closure agrees (before, at 1e-200 or
#: 1e200 the torque length's squares underflowed or overflowed and LBW = MSV = VGW = 0 while
#: the grasp was force closure); beyond them coordinates are subnormal or their sums overflow.
MAX_COORDINATE = 1.0e300
MIN_SPREAD = 1.0e-300


class GraspoptError(ValueError):
    """Base of graspopt's own errors; raised as itself, it means bad input, named.

    Subclasses ``ValueError`` so existing ``except ValueError`` code keeps working. The command
    line exits 2 for it (and :class:`BadInputError`), 1 for :class:`InfeasibleDemandError` and
    :class:`ResourceLimitError`, and 3 for any other exception (an internal error).
    """


class BadInputError(GraspoptError):
    """An argument, file or value the user can fix (the message names it)."""


class InfeasibleDemandError(GraspoptError):
    """A well-formed demand that no plan can meet (the physical reason named)."""


class ResourceLimitError(GraspoptError):
    """A computation refused for its size (unknowns, faces, bytes): the limit and how to change it named."""


def _real(name, value, expected):
    """``value`` as a float if it is a real number (not a bool, not a string), else an error."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise GraspoptError(f"{name}: expected {expected}, got {value!r}")
    try:
        return float(value)
    except OverflowError:
        raise GraspoptError(f"{name}: expected {expected}, got a number too large for a float") from None


def _has_bool(value) -> bool:
    """Whether a nested list/tuple holds a bool (JSON ``true``/``false``): not a number."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (bool, np.bool_)):
            return True
        if isinstance(item, (list, tuple)):
            stack.extend(item)
    return False


def finite_array(name, value) -> np.ndarray:
    """``value`` as a float array, or an error naming ``name`` if it is not numbers or not finite.

    Booleans (``True``, JSON ``true``) are not numbers: an array holding one is refused.
    """
    if (isinstance(value, np.ndarray) and value.dtype == bool) or (
            isinstance(value, (list, tuple, bool, np.bool_)) and _has_bool(value)):
        raise GraspoptError(f"{name}: expected numbers, got a boolean (true/false)")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise GraspoptError(f"{name}: expected an array of numbers (equal-length rows)") from None
    if not np.all(np.isfinite(array)):
        raise GraspoptError(f"{name}: contains NaN or infinite values")
    return array


def finite_number(name, value) -> float:
    """``value`` as a float, or an error naming ``name`` unless it is a finite real number."""
    number = _real(name, value, "a finite number")
    if not np.isfinite(number):
        raise GraspoptError(f"{name}: expected a finite number, got {value!r}")
    return number


def positive(name, value) -> float:
    """``value`` as a float, or an error naming ``name`` unless it is a finite number > 0."""
    number = _real(name, value, "a positive finite number")
    if not np.isfinite(number) or number <= 0:
        raise GraspoptError(f"{name}: must be a positive finite number, got {value!r}")
    return number


def nonnegative(name, value) -> float:
    """``value`` as a float, or an error naming ``name`` unless it is a finite number >= 0."""
    number = _real(name, value, "a finite number >= 0")
    if not np.isfinite(number) or number < 0:
        raise GraspoptError(f"{name}: must be a finite number >= 0, got {value!r}")
    return number


def count(name, value, minimum, maximum=None) -> int:
    """``value`` as an int, or an error naming ``name`` unless it is an integer in [minimum, maximum].

    Integral floats (``3.0``) are accepted; ``2.5``, bools and strings are refused.
    """
    valid = False
    if not isinstance(value, (bool, np.bool_, str)):
        try:
            valid = int(value) == value and value >= minimum
        except (TypeError, ValueError, OverflowError):
            valid = False
    if not valid:
        raise GraspoptError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise GraspoptError(f"{name}: {value!r} is more than the limit of {maximum}")
    return int(value)


def in_range(name, value, low, high, unit="") -> float:
    """``value`` as a float, or an error naming ``name`` and the limits unless ``low <= value <= high``.

    Examples
    --------
    >>> in_range("material.density", 7850, 1.0, 1e5, "kg/m^3")
    7850.0
    >>> in_range("material.yield_strength", -1, 1e4, 1e11, "Pa")
    Traceback (most recent call last):
    ...
    graspopt._checks.GraspoptError: material.yield_strength: -1 Pa is outside the physical range [10000, 1e+11] Pa
    """
    unit_text = f" {unit}" if unit else ""
    number = _real(name, value, f"a number in [{low:g}, {high:g}]{unit_text}")
    if not (low <= number <= high):  # NaN fails too
        raise GraspoptError(f"{name}: {value!r}{unit_text} is outside the physical range [{low:g}, {high:g}]{unit_text}")
    return number


def friction(name, value) -> float:
    """``value`` as a float, or an error naming ``name`` unless it is 0 or in [MU_MIN, MU_MAX].

    Examples
    --------
    >>> friction("mu", 0.5), friction("mu", 0)
    (0.5, 0.0)
    >>> friction("mu", 1e-9)
    Traceback (most recent call last):
    ...
    graspopt._checks.GraspoptError: mu: 1e-09 is outside the supported friction range: ...
    """
    number = _real(name, value, f"a friction coefficient, 0 or in [{MU_MIN:g}, {MU_MAX:g}]")
    if number == 0:
        return 0.0
    if not (MU_MIN <= number <= MU_MAX):  # NaN fails too
        raise GraspoptError(
            f"{name}: {value!r} is outside the supported friction range: use 0 (frictionless) or a value in "
            f"[{MU_MIN:g}, {MU_MAX:g}] (graspopt._checks.MU_MIN, MU_MAX); the force programs are not "
            "accurate beyond it"
        )
    return number


def index_array(name, value) -> np.ndarray:
    """``value`` as an int64 array, or an error naming ``name`` unless every entry is an integer.

    Integral floats (``2.0``) are accepted; ``1.7`` and booleans are refused rather than converted.
    """
    if isinstance(value, (list, tuple, bool, np.bool_)) and _has_bool(value):
        raise GraspoptError(f"{name}: expected integer indices, got a boolean (true/false)")
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):
        raise GraspoptError(f"{name}: expected integer indices") from None
    if array.dtype == bool or not (np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.floating)):
        raise GraspoptError(f"{name}: expected integer indices, got values of type {array.dtype}")
    if np.issubdtype(array.dtype, np.floating):
        bad = ~np.isfinite(array) | (array != np.round(array)) | (np.abs(array) > 2**62)
        if np.any(bad):
            raise GraspoptError(f"{name}: expected integer indices, got {array[bad].ravel()[0]!r}")
    return array.astype(np.int64)


def generator(seed) -> np.random.Generator:
    """``numpy.random.default_rng(seed)``, or an error naming ``seed`` for a bad seed."""
    if isinstance(seed, (bool, np.bool_)):
        raise GraspoptError(f"seed: expected None, a non-negative integer or a numpy.random.Generator, got {seed!r}")
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError):
        raise GraspoptError(
            f"seed: expected None, a non-negative integer or a numpy.random.Generator, got {seed!r}"
        ) from None


def vector3(name, value) -> np.ndarray:
    """``value`` as a (3,) float array, or an error naming ``name`` unless it is 3 finite numbers."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise GraspoptError(f"{name}: expected 3 numbers, got {value!r}") from None
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise GraspoptError(f"{name}: expected 3 finite numbers, got {value!r}")
    return array


def unit_vectors(vectors) -> tuple[np.ndarray, np.ndarray]:
    """Vectors scaled to unit length (zero vectors stay zero) and their lengths.

    Parameters
    ----------
    vectors : (..., d) float

    Returns
    -------
    units : (..., d) float
    lengths : (...) float
    """
    vectors = np.asarray(vectors, dtype=float)
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.where(norm > 0, norm, 1.0), norm[..., 0]
