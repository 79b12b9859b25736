"""Stress and deflection of the grasped sheet by the finite element method.

:func:`stress` (in :mod:`graspopt.fem.analysis`) with a shell model (:mod:`graspopt.fem.shell`,
the default) or a solid reference (:mod:`graspopt.fem.solid`); the mid-surface mesh
(:mod:`graspopt.fem.mesh`), the load cases (:mod:`graspopt.fem.loading`) and the
:class:`StressResult` (:mod:`graspopt.fem.result`) are shared.
"""

from .analysis import stress
from .layout import LayoutEvaluator, LayoutResult, choose_layout, pareto_front
from .mesh import DEFAULT_PAD_RADIUS
from .orientation import WorstCase
from .result import StressResult
from .shell import ShellModel

__all__ = ["stress", "StressResult", "WorstCase", "DEFAULT_PAD_RADIUS", "ShellModel", "LayoutEvaluator", "LayoutResult", "choose_layout",
           "pareto_front"]
