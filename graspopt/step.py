"""STEP files (``.step``, ``.stp``) through gmsh's OpenCASCADE kernel.

STEP is what sheet-metal CAD really exchanges: exact B-rep solids, not triangles.
:func:`read_step` imports the file's shapes with OpenCASCADE (in metres: a STEP file states
its unit, :func:`step_length_unit` reads it), meshes their surfaces with gmsh and returns one
surface triangulation, shared vertices on shared curves, so the solids come out watertight.
:func:`graspopt.meshfile.load_mesh` then treats it like any mesh: a STEP of a sheet part is a
closed thin solid, reduced to its mid-surface.

**Sizes from the part, never a runaway.** The largest triangle edge is :data:`STEP_SIZE_RATIO`
of the bounding-box diagonal; circles and arcs (holes, bends) get
:data:`STEP_ELEMENTS_PER_CIRCLE` segments per turn; gmsh's curvature-based sizing and the
spreading of small boundary sizes into the faces are off (together they meshed a 214-face
sheet-metal export into 4.6 million triangles). The curves are meshed first, the triangle
count is estimated from them and the B-rep's area, and the sizes are coarsened until the
estimate is within :data:`STEP_MAX_TRIANGLES`, before any surface is meshed. The generated
channel of :func:`sheet_metal_step` (44 B-rep faces) meshes into about 9,000 triangles in
about half a second of CPU, where the old settings (curvature sizing, 24 per turn) made over
200,000 (``examples/benchmark_step.py``).

gmsh is the optional extra ``graspopt[cad]`` (``pip install graspopt[cad]``); it is imported
only when a STEP file is read.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ._checks import GraspoptError

__all__ = [
    "STEP_ELEMENTS_PER_CIRCLE",
    "STEP_MAX_TRIANGLES",
    "STEP_SIZE_RATIO",
    "read_step",
    "sheet_metal_step",
    "step_length_unit",
]

#: Triangles per full turn of a curved face (holes, bends): the curvature-based size.
STEP_ELEMENTS_PER_CIRCLE = 12

#: Largest triangle edge as a fraction of the part's bounding-box diagonal.
STEP_SIZE_RATIO = 1.0 / 40.0

#: Most triangles a STEP file is meshed into: estimated from the curves' mesh and the B-rep's
#: area before the surfaces are meshed, and the sizes coarsened until the estimate fits.
STEP_MAX_TRIANGLES = 100_000

#: Area of a triangle of edge h, over h^2 (equilateral): the element-count estimate's constant.
_TRIANGLE_AREA = math.sqrt(3.0) / 4.0

#: SI prefixes of STEP's ``SI_UNIT(prefix, .METRE.)``.
_PREFIXES = {"$": 1.0, ".MILLI.": 1e-3, ".CENTI.": 1e-2, ".DECI.": 1e-1, ".MICRO.": 1e-6, ".KILO.": 1e3,
             ".NANO.": 1e-9, ".DECA.": 1e1, ".HECTO.": 1e2}

#: Our names of the units a STEP file may state, by metres per unit.
_UNIT_NAMES = {1.0: "m", 1e-2: "cm", 1e-3: "mm", 0.0254: "in", 0.3048: "ft", 1e-6: "um"}


def _gmsh():
    try:
        import gmsh
    except ImportError as error:
        raise ImportError(
            "reading STEP files needs gmsh: pip install 'graspopt[cad]' (or pip install gmsh)"
        ) from error
    return gmsh


def _write_quietly(gmsh, path):
    """``gmsh.write``, without OpenCASCADE's transfer statistics on the process's stdout."""
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as sink:
            os.dup2(sink.fileno(), 1)
            gmsh.write(str(path))
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def step_length_unit(path):
    """The length unit a STEP file states (its ``LENGTH_UNIT`` entity).

    Parameters
    ----------
    path : str or os.PathLike
        A STEP file.

    Returns
    -------
    name : str or None
        ``"mm"``, ``"m"``, ``"in"``, ... (a unit :func:`graspopt.units.unit_scale` knows, or
        the file's own name of a conversion-based unit); ``None`` when the file states none.
    scale : float or None
        Metres per unit.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "unit.step")
    >>> _ = open(path, "w").write("#7=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );")
    >>> step_length_unit(path)
    ('mm', 0.001)
    """
    text = Path(path).read_bytes().decode("latin-1")
    entities = {}
    for match in re.finditer(r"#(\d+)\s*=\s*(.*?);", text, flags=re.S):
        entities[match.group(1)] = re.sub(r"\s+", "", match.group(2)).upper()

    def scale_of(body, depth=0):
        si = re.search(r"SI_UNIT\(([^,]*),\.METRE\.\)", body)
        if si:
            return _PREFIXES.get(si.group(1)), None
        converted = re.search(r"CONVERSION_BASED_UNIT\('([^']*)',#(\d+)\)", body)
        if converted and depth < 4:
            measure = entities.get(converted.group(2), "")
            factor = re.search(r"LENGTH_MEASURE\(([-+0-9.EeD]+)\),#(\d+)\)", measure)
            if factor:
                base, _ = scale_of(entities.get(factor.group(2), ""), depth + 1)
                if base is not None:
                    return float(factor.group(1).replace("D", "E")) * base, converted.group(1)
        return None, None

    for body in entities.values():
        if "LENGTH_UNIT()" in body:
            scale, own_name = scale_of(body)
            if scale is not None:
                known = next((n for s, n in _UNIT_NAMES.items() if math.isclose(s, scale, rel_tol=1e-6)), None)
                return known or (own_name or f"{scale:g} m").lower(), scale
    return None, None


def _estimate_triangles(gmsh, area, size):
    """Triangles the 2D mesh will have, from the 1D mesh already made: the faces' interiors at
    ``size`` plus a fan of about three triangles per boundary segment (within ~10 % on the
    channels of :func:`sheet_metal_step`)."""
    segments = sum(len(nodes) // 2 for nodes in gmsh.model.mesh.getElements(1)[2])
    return area / (_TRIANGLE_AREA * size**2) + 3 * segments


class _MeshingFailed(Exception):
    """gmsh could not mesh the surfaces (its message in ``args[0]``)."""


#: OpenCASCADE's shape healing, for a second try at a file gmsh cannot mesh as given.
_HEALING = ("OCCFixDegenerated", "OCCFixSmallEdges", "OCCFixSmallFaces", "OCCSewFaces")


def _import_and_mesh(gmsh, path, mesh_size, heal):
    """Import the STEP file into a new model and mesh its surfaces; the largest size used."""
    for option in _HEALING:
        gmsh.option.setNumber(f"Geometry.{option}", int(heal))
    gmsh.model.add(f"graspopt-{path.stem}")
    try:
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
    except Exception as error:  # gmsh raises a bare Exception carrying OCC's message
        raise GraspoptError(f"{path.name}: not a readable STEP file ({error})") from None
    if not gmsh.model.getEntities(2):
        raise GraspoptError(f"{path.name}: the STEP file holds no surfaces")
    box = np.array(gmsh.model.getBoundingBox(-1, -1), dtype=float)
    size = STEP_SIZE_RATIO * float(np.linalg.norm(box[3:] - box[:3])) if mesh_size is None else float(mesh_size)
    area = sum(gmsh.model.occ.getMass(2, tag) for _, tag in gmsh.model.getEntities(2))
    circle_points = STEP_ELEMENTS_PER_CIRCLE
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)  # small holes stay local
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)  # a STEP's point sizes are the CAD's
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.Algorithm", 5)  # Delaunay: the fastest here, well-shaped
    try:
        for _ in range(6):
            gmsh.option.setNumber("Mesh.MeshSizeMax", size)
            gmsh.option.setNumber("Mesh.MinimumCirclePoints", circle_points)
            gmsh.model.mesh.generate(1)
            estimate = _estimate_triangles(gmsh, area, size)
            if estimate <= STEP_MAX_TRIANGLES:
                break
            gmsh.model.mesh.clear()
            size *= max(1.5, math.sqrt(estimate / STEP_MAX_TRIANGLES))
            circle_points = max(6, circle_points - 2)
        else:
            raise GraspoptError(
                f"{path.name}: the STEP file's {len(gmsh.model.getEntities(1))} curves would mesh into about "
                f"{estimate:.0f} triangles even with {size * 1e3:.3g} mm edges (limit STEP_MAX_TRIANGLES = "
                f"{STEP_MAX_TRIANGLES}); export the part without its small features, or as a mesh"
            )
        gmsh.model.mesh.generate(2)
    except GraspoptError:
        raise
    except Exception as error:
        raise _MeshingFailed(str(error)) from None
    return size


def read_step(path, mesh_size=None, max_faces=None):
    """Surface triangulation of the solids of a STEP file, in metres.

    The sizes come from the part (the module notes say how); the curves are meshed first, the
    triangle count is estimated from them and the B-rep's area, and the sizes are coarsened
    until the estimate is within :data:`STEP_MAX_TRIANGLES`, all before the surfaces are
    meshed: no tessellation runs away. A file gmsh cannot mesh as given is imported again with
    OpenCASCADE's shape healing and meshed again.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.step`` or ``.stp`` file.
    mesh_size : float, optional
        Largest triangle edge, metres. Default :data:`STEP_SIZE_RATIO` times the bounding-box
        diagonal. Circles and arcs (holes, bends) get at least :data:`STEP_ELEMENTS_PER_CIRCLE`
        segments per turn; gmsh's curvature-based sizing is off (it is what made real
        sheet-metal exports mesh into millions of triangles).
    max_faces : int, optional
        Refuse a triangulation of more triangles (after meshing; the estimate makes it
        unreachable in practice). Default: no limit here (:func:`graspopt.meshfile.load_mesh`
        checks its own).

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

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "channel.step")
    >>> expected = sheet_metal_step(path)
    >>> vertices, faces = read_step(path)
    >>> bool(1000 < len(faces) < 20_000), round(float(np.ptp(vertices[:, 2])), 3)
    (True, 0.3)
    """
    gmsh = _gmsh()
    path = Path(path)
    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        # OpenCASCADE converts to metres; the unit is process-wide in OCC (gmsh 4.15 applies it
        # once), so other gmsh sessions of the process then read and write in metres too
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        try:
            size = _import_and_mesh(gmsh, path, mesh_size, heal=False)
        except _MeshingFailed:
            # some real exports have faces gmsh cannot mesh as given ("Impossible to mesh periodic
            # surface"); OpenCASCADE's shape healing (degenerate and small edges and faces, sewing)
            # repairs them: imported again, healed
            gmsh.model.remove()
            try:
                size = _import_and_mesh(gmsh, path, mesh_size, heal=True)
            except _MeshingFailed as error:
                raise GraspoptError(f"{path.name}: gmsh could not mesh the STEP surfaces, even healed "
                                    f"({error.args[0]})") from None
        tags, coordinates, _ = gmsh.model.mesh.getNodes()
        types, _, nodes = gmsh.model.mesh.getElements(2)
        triangles = [np.asarray(n, dtype=np.int64).reshape(-1, 3) for t, n in zip(types, nodes) if t == 2]
        if not triangles:
            raise GraspoptError(f"{path.name}: gmsh made no triangles of the STEP surfaces")
        count = sum(len(t) for t in triangles)
        if max_faces is not None and count > max_faces:
            raise GraspoptError(
                f"{path.name}: the STEP surfaces meshed into {count} triangles, more than max_faces = {max_faces} "
                f"(largest edge {size * 1e3:.3g} mm); pass a larger max_faces (--max-faces)"
            )
        tags = np.asarray(tags, dtype=np.int64)
        order = np.argsort(tags)
        faces = order[np.searchsorted(tags[order], np.vstack(triangles))]
        vertices = np.asarray(coordinates, dtype=float).reshape(-1, 3)
        return vertices, faces
    finally:
        if started:
            gmsh.finalize()
        else:
            for option in _HEALING:
                gmsh.option.setNumber(f"Geometry.{option}", 0)
            gmsh.model.remove()


def sheet_metal_step(path, length=300.0, width=120.0, height=60.0, thickness=2.0, radius=3.0, hole=8.0,
                     holes=(6, 3), units="mm"):
    """Write a sheet-metal part as a STEP file: a U-channel with bends and holes.

    A base ``width`` wide with two flanges ``height`` high, bent up through 90 degrees with
    inner radius ``radius``, ``length`` long (along z), with a grid of round holes through the
    base and a row through each flange: a few hundred B-rep faces, as a real sheet-metal
    export. For tests, benchmarks and tutorials.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.step`` file to write.
    length, width, height, thickness, radius, hole : float
        Sizes of the part, mm: outer width and height of the channel, inner bend radius, hole
        diameter.
    holes : (2,) int
        Holes of the base along the length and across it; each flange gets a row of
        ``holes[0]``.
    units : {"mm", "m", "in"}
        The length unit the file states; its coordinates are written in it, so the same part
        gives different numbers in the file.

    Returns
    -------
    expected : dict
        ``area`` (m^2, of the mid-surface) and ``thickness`` (m) of the part written.

    Examples
    --------
    >>> import os, tempfile
    >>> expected = sheet_metal_step(os.path.join(tempfile.mkdtemp(), "u.step"))
    >>> round(expected["area"], 5), expected["thickness"]
    (0.06826, 0.002)
    """
    from .units import unit_scale

    scale = unit_scale(units)
    if units not in ("mm", "m", "in"):
        raise GraspoptError(f"units: expected 'mm', 'm' or 'in', got {units!r}")
    gmsh = _gmsh()
    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    # the model is built in metres (OCC's unit is process-wide: graspopt reads in metres) and
    # gmsh writes STEP in millimetres, numbers = 1000 x the model's; so for a file in another
    # unit the model is built at 1 mm / unit of its size and the unit entity is relabelled
    m = 1e-3 * (1e-3 / scale)
    L, W, H, t, r, d = (x * m for x in (length, width, height, thickness, radius, hole))
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.add("graspopt-sheet-metal")
        occ = gmsh.model.occ
        big = r + t
        base = occ.addBox(big, 0, 0, W - 2 * big, t, L)
        left = occ.addBox(0, big, 0, t, H - big, L)
        right = occ.addBox(W - t, big, 0, t, H - big, L)
        bends = []
        for cx, turn in ((big, math.pi), (W - big, 1.5 * math.pi)):
            outer = occ.addCylinder(cx, big, 0, 0, 0, L, big, angle=math.pi / 2)
            occ.rotate([(3, outer)], cx, big, 0, 0, 0, 1, turn)
            inner = occ.addCylinder(cx, big, 0, 0, 0, L, r)
            bend, _ = occ.cut([(3, outer)], [(3, inner)])
            bends += bend
        sheet, _ = occ.fuse([(3, base)], [(3, left), (3, right)] + bends)
        along, across = holes
        drills = []
        zs = [(k + 0.5) * L / along for k in range(along)]
        xs = [big + (k + 0.5) * (W - 2 * big) / across for k in range(across)]
        for z in zs:
            for x in xs:
                drills.append((3, occ.addCylinder(x, -t, z, 0, 3 * t, 0, d / 2)))
            for x in (-t, W - 2 * t):
                drills.append((3, occ.addCylinder(x, big + (H - big) / 2, z, 3 * t, 0, 0, d / 2)))
        occ.cut(sheet, drills)
        occ.synchronize()
        _write_quietly(gmsh, path)
    finally:
        if started:
            gmsh.finalize()
        else:
            gmsh.model.remove()
    if units != "mm":
        text = Path(path).read_text()
        target = "SI_UNIT(.MILLI.,.METRE.)"
        if units == "m":
            text = text.replace(f"LENGTH_UNIT() NAMED_UNIT(*) {target}", "LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.)")
        else:
            last = max(int(n) for n in re.findall(r"^#(\d+)", text, flags=re.M))
            unit = re.search(r"^#(\d+) = \( LENGTH_UNIT\(\) NAMED_UNIT\(\*\) SI_UNIT\(\.MILLI\.,\.METRE\.\) \);",
                             text, flags=re.M)
            mm, exponents, measure = last + 1, last + 2, last + 3
            extra = (f"#{mm} = ( LENGTH_UNIT() NAMED_UNIT(*) {target} );\n"
                     f"#{exponents} = DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);\n"
                     f"#{measure} = LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#{mm});\n")
            text = text.replace(unit.group(0), f"#{unit.group(1)} = ( CONVERSION_BASED_UNIT('INCH',#{measure}) "
                                               f"LENGTH_UNIT() NAMED_UNIT(#{exponents}) );\n" + extra.rstrip("\n"))
        Path(path).write_text(text)
    L, W, H, t, r, d = (x * 1e-3 for x in (length, width, height, thickness, radius, hole))
    big = r + t
    mid_length = (W - 2 * big) + 2 * (H - big) + 2 * (math.pi / 2) * (r + t / 2)
    hole_count = holes[0] * (holes[1] + 2)
    return {"area": mid_length * L - hole_count * math.pi * (d / 2) ** 2, "thickness": t}
