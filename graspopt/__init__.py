"""graspopt: clamp grasp planning for sheet-metal parts.

Plans where n clamps go on a sheet-metal part, scores the grasp with the measures of Sintov &
Shapiro (SDQM, AGP, MSV, LBW, VGW), proves force closure, computes the minimal clamp closing
forces and the stress of the grasped sheet.

>>> import graspopt as go
>>> go.sdqm([[0, 0], [1, 0], [0, 1], [1, 1]], lengths=[1, 1])
0.5
"""

from . import closure, constraints, fem, figures, forces, grasp, meshfile, optimizer, part, planner, problems, quality, search, shapes
from .closure import *  # noqa: F401,F403
from .constraints import *  # noqa: F401,F403
from .fem import *  # noqa: F401,F403
from .figures import *  # noqa: F401,F403
from .forces import *  # noqa: F401,F403
from .grasp import *  # noqa: F401,F403
from .meshfile import *  # noqa: F401,F403
from .optimizer import *  # noqa: F401,F403
from .part import *  # noqa: F401,F403
from .planner import *  # noqa: F401,F403
from .problems import *  # noqa: F401,F403
from .quality import *  # noqa: F401,F403
from .search import *  # noqa: F401,F403

__version__ = "0.1.0"

_public_modules = (closure, constraints, fem, figures, forces, grasp, meshfile, optimizer, part, planner, problems, quality, search)
__all__ = sorted({name for module in _public_modules for name in module.__all__})
