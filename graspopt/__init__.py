"""graspopt: clamp grasp planning for sheet-metal parts.

Plans where n clamps go on a sheet-metal part, scores the grasp with the measures of Sintov &
Shapiro (SDQM, AGP, MSV, LBW, VGW), proves force closure, computes the minimal clamp closing
forces and the stress of the grasped sheet.

>>> import graspopt as go
>>> go.sdqm([[0, 0], [1, 0], [0, 1], [1, 1]], lengths=[1, 1])
0.5
"""

from . import closure, constraints, forces, grasp, meshio, part, problems, quality, relax, scene, search, shapes
from .closure import *  # noqa: F401,F403
from .constraints import *  # noqa: F401,F403
from .forces import *  # noqa: F401,F403
from .grasp import *  # noqa: F401,F403
from .meshio import *  # noqa: F401,F403
from .part import *  # noqa: F401,F403
from .problems import *  # noqa: F401,F403
from .quality import *  # noqa: F401,F403
from .relax import *  # noqa: F401,F403
from .scene import *  # noqa: F401,F403
from .search import *  # noqa: F401,F403
from . import plan as _plan_module  # the name `plan` is the function
from .plan import *  # noqa: F401,F403
from . import stress as _stress_module  # the name `stress` is the function below
from .stress import *  # noqa: F401,F403

__version__ = "0.1.0"

_public_modules = (closure, constraints, forces, grasp, meshio, part, problems, quality, relax, scene, search, _plan_module, _stress_module)
__all__ = sorted({name for module in _public_modules for name in module.__all__})
