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


def finite_array(name, value) -> np.ndarray:
    """``value`` as a float array, or an error naming ``name`` if it is not numbers or not finite."""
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

    Integral floats (``2.0``) are accepted; ``1.7`` is refused rather than truncated.
    """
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
