"""Stress and deflection of the grasped sheet by the finite element method."""

from .solid import *  # noqa: F401,F403
from .solid import __all__
