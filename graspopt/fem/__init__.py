"""Stress and deflection of the grasped sheet by the finite element method.

:func:`stress` (in :mod:`graspopt.fem.analysis`) with a shell model (:mod:`graspopt.fem.shell`,
the default) or a solid reference (:mod:`graspopt.fem.solid`); the mid-surface mesh
(:mod:`graspopt.fem.mesh`), the load cases (:mod:`graspopt.fem.loading`) and the
:class:`StressResult` (:mod:`graspopt.fem.result`) are shared. :class:`LayoutEvaluator`
(:mod:`graspopt.fem.layout`) gives the exact sag and stress of many clamp layouts; the search
that chooses among them is :func:`graspopt.layouts.choose_layout`.
"""

from .analysis import stress
from .layout import LayoutEvaluator, LayoutResult, TooManyUnknowns
from .mesh import DEFAULT_PAD_RADIUS
from .orientation import WorstCase
from .result import StressResult
from .shell import ShellModel

__all__ = ["stress", "StressResult", "WorstCase", "DEFAULT_PAD_RADIUS", "ShellModel", "LayoutEvaluator", "LayoutResult",
           "TooManyUnknowns"]


def __getattr__(name):
    """``graspopt.fem.choose_layout`` and ``pareto_front``: the layout search, now :mod:`graspopt.layouts`."""
    if name in ("choose_layout", "pareto_front", "LayoutChoice", "LayoutOptions"):
        from .. import layouts

        return getattr(layouts, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
