"""The robot cell from text: keep-out zones and obstacles as the command line and TOML give them.

The Python API takes :class:`graspopt.Constraints` with ``keep_out=`` regions and
``obstacles=`` meshes; this module reads the same from strings (``graspopt plan --keep-out``,
``--obstacle``, a problem's ``[constraints]`` table):

* ``box:X0,Y0,Z0,X1,Y1,Z1`` - an axis-aligned box (:class:`~graspopt.constraints.BoxRegion`);
* ``sphere:X,Y,Z,R`` - a ball (:class:`~graspopt.constraints.SphereRegion`);
* a mesh file (STL, OBJ, PLY, OFF, GLB) - a closed volume: the part's faces whose centroid
  lies inside it are kept out (an open mesh is refused);

and an obstacle is a mesh file (a fixture base, a robot flange) in the part's frame.
Coordinates and mesh files are in the length unit of the part (``units``), converted to m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ._checks import GraspoptError
from .constraints import BoxRegion, SphereRegion
from .units import unit_scale

__all__ = ["keep_out_region", "obstacle_mesh", "cell_constraints"]


def _numbers(spec, text, count):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise GraspoptError(f"keep-out {spec!r}: expected {count} comma-separated numbers") from None
    if len(values) != count or not np.all(np.isfinite(values)):
        raise GraspoptError(f"keep-out {spec!r}: expected {count} finite comma-separated numbers, got {len(values)}")
    return np.array(values)


def _closed_mesh(path, units, what):
    path = Path(path)
    if not path.is_file():
        raise GraspoptError(f"{what}: no such mesh file: {str(path)!r}")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as error:  # trimesh raises many kinds for unreadable files
        raise GraspoptError(f"{what}: {path.name} is not a readable mesh ({type(error).__name__}: {error})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise GraspoptError(f"{what}: {path.name} has no faces")
    mesh.apply_scale(unit_scale(units))
    return mesh


def keep_out_region(spec, part=None, units="m", base=None):
    """A keep-out zone from its text: a box, a sphere, or the faces of ``part`` inside a mesh.

    Parameters
    ----------
    spec : str
        ``"box:x0,y0,z0,x1,y1,z1"``, ``"sphere:x,y,z,r"`` or a mesh file's path.
    part : Part, optional
        Needed for a mesh file (its faces inside the volume are returned).
    units : str
        Length unit of the numbers and the mesh file.
    base : path, optional
        Directory a relative mesh path is relative to (a problem file's).

    Returns
    -------
    region : BoxRegion, SphereRegion or (k,) int
        A region, or the indices of the part's faces to keep clamps off.

    Examples
    --------
    >>> keep_out_region("box:0,0,0,10,20,5", units="mm").hi.tolist()
    [0.01, 0.02, 0.005]
    >>> keep_out_region("sphere:0.1,0,0,0.05").radius
    0.05
    """
    if not isinstance(spec, str) or not spec.strip():
        raise GraspoptError(f"keep-out: expected 'box:...', 'sphere:...' or a mesh file, got {spec!r}")
    scale = unit_scale(units)
    kind, _, rest = spec.partition(":")
    if kind.lower() == "box" and rest:
        values = _numbers(spec, rest, 6) * scale
        try:
            return BoxRegion(values[:3], values[3:])
        except ValueError as error:
            raise GraspoptError(f"keep-out {spec!r}: {error}") from None
    if kind.lower() == "sphere" and rest:
        values = _numbers(spec, rest, 4) * scale
        try:
            return SphereRegion(values[:3], values[3])
        except ValueError as error:
            raise GraspoptError(f"keep-out {spec!r}: {error}") from None
    path = Path(spec) if base is None or Path(spec).is_absolute() else Path(base) / spec
    if part is None:
        raise GraspoptError(f"keep-out {spec!r}: a mesh keep-out needs the part (its faces inside the volume)")
    volume = _closed_mesh(path, units, f"keep-out {spec!r}")
    if not volume.is_watertight:
        raise GraspoptError(f"keep-out {spec!r}: the mesh is not closed, so it has no inside; give a closed mesh, "
                            "a box:... or a sphere:...")
    centroids = np.asarray(part.mesh.triangles_center, dtype=float)
    return np.flatnonzero(volume.contains(centroids)).astype(np.int64)


def obstacle_mesh(path, units="m", base=None):
    """An obstacle of the cell from a mesh file, in metres.

    Parameters
    ----------
    path : path
        STL, OBJ, PLY, OFF or GLB file, in the part's frame.
    units : str
    base : path, optional
        Directory a relative path is relative to.

    Returns
    -------
    mesh : trimesh.Trimesh
    """
    path = Path(path)
    path = path if base is None or path.is_absolute() else Path(base) / path
    return _closed_mesh(path, units, f"obstacle {str(path)!r}")


def cell_constraints(keep_out=(), obstacles=(), part=None, units="m", base=None, clamp=None):
    """:class:`graspopt.Constraints` of a cell given as text (``--keep-out``, ``--obstacle``).

    Parameters
    ----------
    keep_out : sequence of str
        :func:`keep_out_region` specs.
    obstacles : sequence of path
        :func:`obstacle_mesh` files.
    part : Part, optional
    units : str
    base : path, optional
    clamp : ClampModel, optional
        Passed on (default: ``Constraints``' default; the planner chooses the clamp itself
        when given ``constraints=`` and ``clamp="auto"``).

    Returns
    -------
    constraints : Constraints or None
        ``None`` when there is neither a keep-out nor an obstacle.

    Examples
    --------
    >>> cell_constraints(["box:0,0,0,1,1,1", "sphere:2,0,0,0.5"])
    <Constraints clamp throat=0.1 m, 0 obstacles, 2 keep-out regions, 0 keep-out faces, workspace=NoneType, min_clearance=0 m, max_pad_overhang=0.002 m>
    """
    from .constraints import Constraints

    keep_out, obstacles = list(keep_out or ()), list(obstacles or ())
    if not keep_out and not obstacles:
        return None
    regions = [keep_out_region(spec, part, units, base) for spec in keep_out]
    meshes = [obstacle_mesh(path, units, base) for path in obstacles]
    return Constraints(clamp=clamp, obstacles=meshes, keep_out=regions)
