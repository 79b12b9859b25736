"""graspopt: clamp grasp planning for sheet-metal parts.

Plans where n clamps go on a sheet-metal part, scores the grasp with the measures of Sintov &
Shapiro (SDQM, AGP, MSV, LBW, VGW), proves force closure, computes the minimal clamp closing
forces and the stress of the grasped sheet.

The names here are the user's API (what the README and the tutorials use); every helper stays
reachable from its module, e.g. ``graspopt.constraints.approach_directions``.

>>> import graspopt as go
>>> go.sdqm([[0, 0], [1, 0], [0, 1], [1, 1]], lengths=[1, 1])
0.5
"""

from . import (
    closure,
    constraints,
    executor,
    fem,
    figures,
    forces,
    grasp,
    loads,
    meshfile,
    optimizer,
    part,
    planar,
    planner,
    plans,
    problems,
    quality,
    report,
    search,
    shapes,
    units,
)
from ._checks import GraspoptError
from .closure import clamp_theorem, is_force_closure
from .constraints import BoxRegion, ClampModel, Constraints, Feasibility, SphereRegion, Violation
from .fem import StressResult, stress
from .figures import clamp_scene, plot_clamp_model, plot_scene, save_scene
from .forces import ForceResult, clamp_forces, load_margin
from .grasp import DEFAULT_CONTACT, ContactModel, Grasp
from .loads import gravity_accelerations, gravity_loads, point_load, problem_loads, sphere_directions
from .meshfile import MeshWarning
from .optimizer import optimize
from .part import MATERIALS, Material, Part, describe_mesh
from .planar import PlanarPart
from .planner import plan
from .plans import Plan
from .problems import Problem, list_problems, load_problem
from .quality import MEASURES, agp, evaluate, lbw, measure_names, msv, principal_deviations, sdqm, vgw
from .search import SearchResult, count_combinations, exhaustive, sample
from .units import DEFAULT_THICKNESS, GRAVITY, unit_scale

from ._version import __version__  # noqa: E402

__all__ = [
    # parts and problems
    "Part", "Material", "MATERIALS", "PlanarPart", "describe_mesh", "MeshWarning",
    "Problem", "load_problem", "list_problems", "shapes",
    # grasps and their quality
    "Grasp", "ContactModel", "DEFAULT_CONTACT",
    "sdqm", "agp", "msv", "lbw", "vgw", "principal_deviations", "evaluate", "measure_names", "MEASURES",
    "is_force_closure", "clamp_theorem",
    # synthesis under constraints
    "sample", "exhaustive", "optimize", "SearchResult", "count_combinations",
    "ClampModel", "Constraints", "Feasibility", "Violation", "BoxRegion", "SphereRegion",
    # loads, forces, stress
    "gravity_loads", "gravity_accelerations", "point_load", "problem_loads", "sphere_directions",
    "clamp_forces", "load_margin", "ForceResult", "stress", "StressResult",
    # plans and pictures
    "plan", "Plan", "clamp_scene", "plot_scene", "save_scene", "plot_clamp_model",
    # units and errors
    "GRAVITY", "DEFAULT_THICKNESS", "unit_scale", "GraspoptError",
]
