"""graspopt: clamp grasp planning for sheet-metal parts.

Plans where n clamps go on a sheet-metal part, scores the grasp with the measures of Sintov &
Shapiro (SDQM, AGP, MSV, LBW, VGW), proves force closure, computes the minimal clamp closing
forces and the stress of the grasped sheet.
"""

from . import grasp as _grasp
from . import part as _part
from .grasp import *  # noqa: F401,F403
from .part import *  # noqa: F401,F403

__version__ = "0.1.0"

__all__ = sorted(set(_grasp.__all__) | set(_part.__all__))
