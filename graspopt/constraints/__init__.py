"""Physical feasibility of clamp grasps: clamp geometry, collision, reachability, keep-out.

A small package by layer:

* :mod:`.clamp`: the clamp model, its presets and its pose on a part;
* :mod:`.collision`: fcl objects and exact clamp-pair distances;
* :mod:`.checker`: :class:`Constraints`, its results and regions.

A grasp that scores well is worthless if the clamps cannot get there. This module models a
sheet-metal clamp (:class:`ClampModel`) and checks every clamp of a grasp against the part,
the other clamps and the cell (:class:`Constraints`), with python-fcl doing the geometry.

Model
-----
A clamp lives in its own frame: the origin at the contact on the sheet's mid-surface, ``z``
along the surface normal and ``x`` the approach direction, from the nearest free edge inward
(``y = z x x``). Five boxes make it (:data:`CLAMP_BOXES`): two jaw pads touching the two skins
of the sheet, two arms running back from the pads to the throat at ``x = -throat_depth``, and
the throat body beyond the edge. The sheet is the mid-surface thickened by half the part
thickness on each side, so every clearance to the part is the fcl distance to the
mid-surface mesh minus ``thickness / 2``.

Checks, and the violation kinds they report (:data:`VIOLATION_KINDS`):

``"reach"``
    The contact is farther than ``throat_depth`` from a free edge (``Part.edge_distance``).
``"keep_out"``
    The contact lies on a keep-out face or inside a keep-out region.
``"workspace"``
    The clamp's mount (the back face of the body) lies outside the workspace, or the straight
    link from a robot base (the centre of a :class:`SphereRegion` workspace) to the mount,
    a capsule of ``link_radius``, hits the part or an obstacle.
``"collision_part"``
    An arm or the body comes closer than ``min_clearance`` to the sheet. The pads are meant to
    touch it and are left out of the part checks.
``"approach"``
    The clamp in its pose is clear, but the path is not: the clamp slides in along ``x`` from
    where its pads have just left the sheet (a travel of ``edge distance + pad_size / 2``).
    A box translated along one of its own axes sweeps exactly a longer box, so the swept
    boxes are checked with fcl, exactly and without sampling the path.
``"collision_obstacle"``
    Any box of the clamp (pads included) comes closer than ``min_clearance`` to an obstacle.
``"collision_clamp"``
    Two clamps of the grasp come closer than ``min_clearance`` to each other.

Obstacles are trimesh meshes; a convex one (a table, a robot base as a box) is a solid
:class:`fcl.Convex`, so a clamp buried inside it is a collision; a non-convex one is a
triangle soup (:class:`fcl.BVHModel`), so pass non-convex solids as convex pieces.

Performance: fcl objects are built lazily in the process that uses them (never pickled); the
part's BVH is built once per :class:`graspopt.Part` and cached by a weak reference. A clamp's
pose depends only on its contact, so :meth:`Constraints.feasible` evaluates reach, keep-out
and workspace vectorised over all grasps, runs fcl only for the contacts of the surviving
grasps, once per distinct contact (cached across calls), and checks clamp pairs only where
bounding spheres overlap, each pair once.
"""

from .checker import VIOLATION_KINDS, BoxRegion, Clearances, Constraints, Feasibility, SphereRegion, Violation
from .clamp import CLAMP_BOXES, ClampModel, approach_directions
from .collision import box_pair_distance, clamp_pair_distance

__all__ = [
    "CLAMP_BOXES",
    "VIOLATION_KINDS",
    "ClampModel",
    "BoxRegion",
    "SphereRegion",
    "Violation",
    "Feasibility",
    "Clearances",
    "Constraints",
    "approach_directions",
    "box_pair_distance",
    "clamp_pair_distance",
]
