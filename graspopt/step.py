"""STEP files (``.step``, ``.stp``) through gmsh's OpenCASCADE kernel.

STEP is what sheet-metal CAD really exchanges: exact B-rep solids, not triangles.
:func:`read_step` imports the file's shapes with OpenCASCADE (in metres: a STEP file states
its unit), meshes their surfaces with gmsh and returns one surface triangulation, shared
vertices on shared curves, so the solids come out watertight. :func:`graspopt.meshfile.load_mesh`
then treats it like any mesh: a STEP of a sheet part is a closed thin solid, reduced to its
mid-surface.

gmsh is the optional extra ``graspopt[cad]`` (``pip install graspopt[cad]``); it is imported
only when a STEP file is read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._checks import GraspoptError

__all__ = ["STEP_ELEMENTS_PER_CIRCLE", "STEP_SIZE_RATIO", "read_step"]

#: Triangles per full turn of a curved face (holes, bends): the curvature-based size.
STEP_ELEMENTS_PER_CIRCLE = 24

#: Largest triangle edge as a fraction of the part's bounding-box diagonal.
STEP_SIZE_RATIO = 1.0 / 40.0


def _gmsh():
    try:
        import gmsh
    except ImportError as error:
        raise ImportError(
            "reading STEP files needs gmsh: pip install 'graspopt[cad]' (or pip install gmsh)"
        ) from error
    return gmsh


def read_step(path, mesh_size=None):
    """Surface triangulation of the solids of a STEP file, in metres.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.step`` or ``.stp`` file.
    mesh_size : float, optional
        Largest triangle edge, metres. Default :data:`STEP_SIZE_RATIO` times the bounding-box
        diagonal; curved faces are refined to :data:`STEP_ELEMENTS_PER_CIRCLE` triangles per
        turn, and short edges (the rim, one thickness wide) get at least one triangle across.

    Returns
    -------
    vertices : (v, 3) float
        Metres.
    faces : (f, 3) int
        Triangles, each oriented by its CAD face (:func:`graspopt.meshfile.load_mesh` makes
        the winding consistent and outward).

    Raises
    ------
    ImportError
        gmsh is missing (the message names the ``graspopt[cad]`` extra).
    GraspoptError
        The file is not a readable STEP file or holds no surfaces.
    """
    gmsh = _gmsh()
    path = Path(path)
    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(f"graspopt-{path.stem}")
        # OpenCASCADE converts to metres; the unit is process-wide in OCC (gmsh 4.15 applies it
        # once), so other gmsh sessions of the process then read and write in metres too
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        try:
            gmsh.model.occ.importShapes(str(path))
            gmsh.model.occ.synchronize()
        except Exception as error:  # gmsh raises a bare Exception carrying OCC's message
            raise GraspoptError(f"{path.name}: not a readable STEP file ({error})") from None
        if not gmsh.model.getEntities(2):
            raise GraspoptError(f"{path.name}: the STEP file holds no surfaces")
        box = np.array(gmsh.model.getBoundingBox(-1, -1), dtype=float)
        diagonal = float(np.linalg.norm(box[3:] - box[:3]))
        size = STEP_SIZE_RATIO * diagonal if mesh_size is None else float(mesh_size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", STEP_ELEMENTS_PER_CIRCLE)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: well-shaped triangles
        try:
            gmsh.model.mesh.generate(2)
        except Exception as error:
            raise GraspoptError(f"{path.name}: gmsh could not mesh the STEP surfaces ({error})") from None
        tags, coordinates, _ = gmsh.model.mesh.getNodes()
        types, _, nodes = gmsh.model.mesh.getElements(2)
        triangles = [np.asarray(n, dtype=np.int64).reshape(-1, 3) for t, n in zip(types, nodes) if t == 2]
        if not triangles:
            raise GraspoptError(f"{path.name}: gmsh made no triangles of the STEP surfaces")
        tags = np.asarray(tags, dtype=np.int64)
        order = np.argsort(tags)
        faces = order[np.searchsorted(tags[order], np.vstack(triangles))]
        vertices = np.asarray(coordinates, dtype=float).reshape(-1, 3)
        return vertices, faces
    finally:
        if started:
            gmsh.finalize()
        else:
            gmsh.model.remove()
