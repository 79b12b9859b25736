"""Reading real part files: validation, repair, and closed thin solids.

:func:`load_mesh` reads STL, OBJ, PLY, OFF and GLB files through trimesh, checks them and
returns the surface the clamps act on, in metres. It is what :meth:`graspopt.Part.from_file`
calls.

Checks and repairs, in order:

==========================================  ================================================
problem                                     what happens
==========================================  ================================================
file missing, unknown format, not a mesh    ``ValueError`` (a missing file is also a
                                            ``FileNotFoundError``)
no faces                                    ``ValueError``
NaN or infinite vertices                    ``ValueError``
more than ``max_faces`` faces               ``ValueError`` (default :data:`MAX_FACES`)
degenerate (zero-area) or duplicate faces   dropped, :class:`MeshWarning`
several disconnected bodies                 ``ValueError`` naming the count, unless
                                            ``body="largest"`` keeps the largest by area
non-manifold edges (> 2 faces)              :class:`MeshWarning`
inconsistent winding                        fixed, :class:`MeshWarning`
closed mesh with inward normals             inverted (recorded in ``info["repairs"]``)
size implausible for ``units``              :class:`MeshWarning` with the likely unit
==========================================  ================================================

CAD exports of sheet metal are usually *closed thin solids*: two skins a thickness apart,
joined by a narrow rim. A closed mesh is recognised as one when rays cast inward from the face
centroids meet an opposite, anti-parallel face at a common short distance over most of the
area. That distance (area-weighted median) is the thickness; the faces whose ray meets the
opposite skin at about that distance are the skins, the rest is the rim. One skin is kept,
with its outward normals: the outer one (larger area: the convex side of the bends), or, when
both skins have the same area (a flat part), the one facing the positive end of the coordinate
axis nearest to the sheet normal.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ._checks import MAX_EXTENT, GraspoptError
from .units import DEFAULT_THICKNESS, unit_scale

__all__ = [
    "MESH_FORMATS",
    "MAX_FACES",
    "LoadedMesh",
    "MeshFileNotFoundError",
    "MeshWarning",
    "load_mesh",
]

#: File formats read by :func:`load_mesh` (file name suffixes).
MESH_FORMATS = ("stl", "obj", "ply", "off", "glb")

#: Default face limit of :func:`load_mesh`. Candidate search and the thin-solid analysis
#: scale with the face count (a closed 150 000-face solid takes about 10 s to load on two
#: cores, a 5 000-face one a fraction of a second); decimate larger meshes (or pass
#: ``max_faces``).
MAX_FACES = 200_000

#: Plausible range of a part's largest extent, metres; outside it the units are suspect.
PLAUSIBLE_SIZE = (5.0e-3, 50.0)

#: A closed mesh is a thin solid when the skins cover this fraction of its area ...
_MIN_SKIN_FRACTION = 0.6
#: ... and the thickness is at most this fraction of the part's middle extent.
_MAX_THICKNESS_RATIO = 0.2
#: Faces count as facing each other when their normals are within ~40 degrees of opposite (coarse bends).
_OPPOSED_COS = -0.75
#: An unpaired face continues a skin when its normal is within 30 degrees of the skin's.
_CONTINUE_COS = np.cos(np.radians(30.0))
#: A user thickness this far (relative) from the estimate gets a warning.
_THICKNESS_DISAGREEMENT = 0.25


class MeshWarning(UserWarning):
    """A mesh problem that :func:`load_mesh` repaired or could only report."""


class MeshFileNotFoundError(FileNotFoundError, GraspoptError):
    """The mesh file does not exist (both a ``FileNotFoundError`` and a ``ValueError``)."""


@dataclass(frozen=True)
class LoadedMesh:
    """A validated part surface, as returned by :func:`load_mesh`.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The surface the clamps act on, in metres: the open surface of the file, or one skin
        of a closed thin solid.
    thickness : float or None
        Sheet thickness in metres: given, or estimated from a thin solid; ``None`` for an
        open surface without a given thickness (the part then uses its default).
    name : str
        The file's stem.
    info : dict
        What was detected and done: ``kind`` (``"open_surface"``, ``"thin_solid"`` or
        ``"closed_solid"``), ``bodies``, ``skins``, ``thickness_estimate``,
        ``thickness_source``, areas, face counts, ``repairs`` and ``warnings``.
    """

    mesh: trimesh.Trimesh
    thickness: float | None
    name: str
    info: dict = field(default_factory=dict)


def load_mesh(path, units="m", thickness=None, body="single", max_faces=None) -> LoadedMesh:
    """Read, validate and repair a part file; keep one skin of a closed thin solid.

    Parameters
    ----------
    path : str or os.PathLike
        An STL, OBJ, PLY, OFF or GLB file. Scenes (GLB, multi-object OBJ) are flattened
        with their transforms applied.
    units : str
        Length unit of the file: ``"mm"``, ``"cm"``, ``"m"``, ``"in"``.
    thickness : float, optional
        Sheet thickness in ``units``. Overrides the estimate of a thin solid (with a
        :class:`MeshWarning` if they disagree by more than 25 %).
    body : {"single", "largest"}
        ``"single"`` refuses a file with several disconnected bodies; ``"largest"`` keeps
        the one of largest area.
    max_faces : int, optional
        Refuse files with more faces. Default :data:`MAX_FACES`.

    Returns
    -------
    loaded : LoadedMesh
        Surface in metres, thickness in metres (or ``None``), name and ``info``.

    Raises
    ------
    ValueError
        For a missing file, an unreadable or empty mesh, NaN vertices, too many faces,
        several bodies with ``body="single"`` or a bad argument.

    Examples
    --------
    >>> import tempfile, os, trimesh, shapely
    >>> plate = trimesh.creation.extrude_polygon(shapely.box(0, 0, 300, 200), height=3.0)
    >>> path = os.path.join(tempfile.mkdtemp(), "plate.stl")
    >>> _ = plate.export(path)
    >>> loaded = load_mesh(path, units="mm")
    >>> loaded.info["kind"], round(loaded.thickness * 1e3, 3), round(float(loaded.mesh.area), 4)
    ('thin_solid', 3.0, 0.06)
    """
    scale = unit_scale(units)
    if body not in ("single", "largest"):
        raise GraspoptError(f"body: expected 'single' or 'largest', got {body!r}")
    if max_faces is None:
        max_faces = MAX_FACES
    elif isinstance(max_faces, bool) or not isinstance(max_faces, (int, np.integer)) or max_faces < 1:
        raise GraspoptError(f"max_faces: expected a positive integer, got {max_faces!r}")
    if thickness is not None:
        thickness = float(thickness)
        if not np.isfinite(thickness) or thickness <= 0:
            raise GraspoptError(f"thickness: expected a positive finite number, got {thickness!r}")

    path = Path(path)
    notes = _Notes()
    vertices, faces = _read(path, max_faces)
    faces_read = len(faces)
    if faces_read == 0:
        raise GraspoptError(f"{path.name}: the mesh is empty (no faces)")
    if faces_read > max_faces:
        raise GraspoptError(_too_many_faces(path.name, faces_read, max_faces))
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise GraspoptError(f"{path.name}: faces reference vertices that do not exist")
    used = np.unique(faces)
    bad = ~np.isfinite(vertices[used]).all(axis=1)
    if bad.any():
        raise GraspoptError(f"{path.name}: {int(bad.sum())} vertices have NaN or infinite coordinates")
    far = np.abs(vertices[used]).max(axis=1) * scale
    if far.max() > MAX_EXTENT:
        index = int(used[np.argmax(far)])
        raise GraspoptError(
            f"{path.name}: vertex {index} at {vertices[index].tolist()} ({units}) is {far.max():.3g} m from the "
            f"origin, beyond the limit of {MAX_EXTENT:g} m (graspopt._checks.MAX_EXTENT): a stray vertex, "
            "or the wrong units; fix or remove it"
        )

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh = _drop_bad_faces(mesh, path.name, notes)
    mesh, bodies = _select_body(mesh, body, path.name, notes)

    edge_use = np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1]
    non_manifold = int((edge_use > 2).sum())
    if non_manifold:
        notes.warn(
            f"{non_manifold} non-manifold edges (shared by more than two faces); "
            "normals and free edges near them are unreliable"
        )
    if not mesh.is_winding_consistent:
        before = mesh.faces.copy()
        trimesh.repair.fix_winding(mesh)
        flipped = int((mesh.faces != before).any(axis=1).sum())
        if mesh.is_winding_consistent:
            notes.warn(f"inconsistent winding: {flipped} faces flipped to match their neighbours", repair=True)
        else:
            notes.warn("inconsistent winding that could not be fixed (non-orientable or non-manifold)")
    closed = bool(mesh.is_watertight and mesh.is_winding_consistent)
    if closed and mesh.volume < 0:
        mesh.invert()
        notes.repairs.append("inverted inward-pointing normals of the closed mesh")

    size = float(mesh.extents.max()) * scale
    _check_size(size, float(mesh.extents.max()), units, notes)

    info = {
        "path": str(path),
        "format": path.suffix.lower().lstrip("."),
        "units": str(units),
        "bodies": bodies,
        "faces_read": faces_read,
        "non_manifold_edges": non_manifold,
        "closed": closed,
        "solid_area": None,
        "rim_area": None,
        "thickness_estimate": None,
        "thickness_spread": None,
    }
    sheet = _thin_solid(mesh) if closed else None
    if sheet is not None:
        kept = sheet["skin"]
        info.update(
            kind="thin_solid",
            skins=2,
            solid_area=float(mesh.area) * scale**2,
            rim_area=sheet["rim_area"] * scale**2,
            thickness_estimate=sheet["thickness"] * scale,
            thickness_spread=[float(x) * scale for x in sheet["spread"]],
        )
        surface = trimesh.Trimesh(mesh.vertices, mesh.faces[kept], process=False)
        surface.remove_unreferenced_vertices()
        if sheet["skin_components"] > 1:
            notes.warn(f"the kept skin is in {sheet['skin_components']} disconnected pieces")
    else:
        surface = mesh
        info.update(kind="closed_solid" if closed else "open_surface", skins=1)
        if closed:
            notes.warn(
                "closed solid that is not a thin sheet: the whole closed surface is kept; "
                "it has no free edges for clamps to reach"
            )

    if thickness is not None:
        thickness_m, source = thickness * scale, "given"
        estimate = info["thickness_estimate"]
        if estimate is not None and abs(thickness_m - estimate) > _THICKNESS_DISAGREEMENT * estimate:
            notes.warn(
                f"given thickness {thickness:g} {units} differs from the estimated "
                f"{estimate / scale:.4g} {units}; using the given one"
            )
        if thickness_m >= size:
            raise GraspoptError(
                f"thickness: {thickness:g} {units} is not smaller than the part ({size / scale:.4g} {units})"
            )
    elif info["thickness_estimate"] is not None:
        thickness_m, source = info["thickness_estimate"], "estimated"
    else:
        thickness_m, source = None, "default"

    out = trimesh.Trimesh(surface.vertices * scale, surface.faces, process=False)
    edges, counts = np.unique(out.edges_sorted, axis=0, return_counts=True)
    free = edges[counts == 1]
    info.update(
        thickness=DEFAULT_THICKNESS if thickness_m is None else thickness_m,
        thickness_source=source,
        faces=len(out.faces),
        area=float(out.area),
        free_edges=len(free),
        free_edge_length=float(np.linalg.norm(np.diff(out.vertices[free], axis=1), axis=2).sum()),
        repairs=notes.repairs,
        warnings=notes.warnings,
    )
    return LoadedMesh(out, thickness_m, path.stem, info)


# -- steps -------------------------------------------------------------------------------


class _Notes:
    """Repairs done and warnings raised while loading, kept for ``info``."""

    def __init__(self):
        self.repairs: list[str] = []
        self.warnings: list[str] = []

    def warn(self, message, repair=False):
        (self.repairs if repair else self.warnings).append(message)
        warnings.warn(message, MeshWarning, stacklevel=4)


def _too_many_faces(name, count, max_faces):
    return (
        f"{name}: {count} faces is more than the limit of {max_faces} (max_faces; default "
        f"graspopt.meshfile.MAX_FACES = {MAX_FACES}); decimate the mesh, or raise the limit with "
        "max_faces= (Python) or --max-faces (command line)"
    )


#: Leading bytes of common files that are not meshes, for a message that says what they are.
_NOT_MESHES = {
    b"\x89PNG": "a PNG image",
    b"\xff\xd8\xff": "a JPEG image",
    b"GIF8": "a GIF image",
    b"%PDF": "a PDF document",
    b"PK\x03\x04": "a ZIP archive",
    b"\x1f\x8b": "a gzip archive",
}


def _sniff(path, suffix, max_faces):
    """Refuse files that are plainly not a mesh of their suffix, before trimesh guesses."""
    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(84)
    for magic, kind in _NOT_MESHES.items():
        if head.startswith(magic):
            raise GraspoptError(f"{path.name}: is {kind}, not a {suffix.upper()} mesh; give the part's mesh file")
    if suffix != "stl":
        return
    if size >= 84:
        count = int.from_bytes(head[80:84], "little")
        if size == 84 + 50 * count:  # binary STL: the header's count matches the size exactly
            if count > max_faces:
                raise GraspoptError(_too_many_faces(path.name, count, max_faces))
            return
    if head.lstrip().lower().startswith(b"solid"):
        with open(path, "rb") as handle:
            text = handle.read(1 << 16)
        try:
            text.decode("ascii")
            return  # ASCII STL (its faces are counted after reading)
        except UnicodeDecodeError:
            pass
    if size >= 84:
        count = int.from_bytes(head[80:84], "little")
        raise GraspoptError(
            f"{path.name}: not a readable STL mesh: as binary STL its header announces {count} triangles "
            f"({84 + 50 * count} bytes) but the file has {size} bytes (truncated or not an STL), and it is "
            "not ASCII STL text either; export the mesh again"
        )
    raise GraspoptError(f"{path.name}: not a readable STL mesh ({size} bytes: too short for binary STL, not ASCII STL)")


def _read(path: Path, max_faces=None):
    """Vertices and faces of a mesh file, scenes flattened with their transforms."""
    if not path.is_file():
        raise MeshFileNotFoundError(f"path: no such mesh file: {str(path)!r}")
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in MESH_FORMATS:
        raise GraspoptError(f"{path.name}: unsupported format {suffix!r}; expected one of {', '.join(MESH_FORMATS)}")
    _sniff(path, suffix, MAX_FACES if max_faces is None else max_faces)
    try:
        loaded = trimesh.load(str(path), file_type=suffix, process=False)
    except (ImportError, UnicodeDecodeError):  # trimesh guessing an encoding (charset_normalizer)
        raise GraspoptError(
            f"{path.name}: not a readable {suffix.upper()} mesh (the file is neither the binary format nor "
            "plain text); export the mesh again"
        ) from None
    except RecursionError:
        raise GraspoptError(f"{path.name}: not a readable {suffix.upper()} mesh (nested too deeply)") from None
    except Exception as error:  # trimesh raises many kinds for garbage input
        reason = f"{type(error).__name__}: {error}"
        raise GraspoptError(f"{path.name}: not a readable {suffix.upper()} mesh ({reason})") from None
    if isinstance(loaded, trimesh.Scene):
        meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
    elif isinstance(loaded, trimesh.Trimesh):
        meshes = [loaded]
    else:
        meshes = []
    if isinstance(loaded, trimesh.Scene) and not loaded.geometry:
        raise GraspoptError(f"{path.name}: the mesh is empty (no faces), or the file is not a {suffix.upper()} mesh")
    if not meshes:
        raise GraspoptError(f"{path.name}: contains no triangle mesh (read a {type(loaded).__name__})")
    try:
        offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
        vertices = np.vstack([np.asarray(m.vertices, dtype=float).reshape(-1, 3) for m in meshes])
        faces = np.vstack([np.asarray(m.faces, dtype=np.int64).reshape(-1, 3) + o for m, o in zip(meshes, offsets)])
    except (ValueError, TypeError, IndexError) as error:  # e.g. an OBJ vertex with two coordinates
        raise GraspoptError(
            f"{path.name}: not a readable {suffix.upper()} mesh (malformed vertices or faces: {error})"
        ) from None
    return vertices, faces


def _drop_bad_faces(mesh, name, notes):
    """Drop zero-area and duplicate faces (warning), then unused vertices."""
    triangles = mesh.triangles
    edges = np.roll(triangles, -1, axis=1) - triangles
    longest = np.linalg.norm(edges, axis=2).max(axis=1)
    twice_area = np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1)
    diagonal = float(np.linalg.norm(mesh.extents))
    a, b, c = mesh.faces.T
    repeated = (a == b) | (b == c) | (a == c)
    degenerate = repeated | (twice_area <= 1e-10 * diagonal * np.maximum(longest, 1e-300))
    duplicate = np.ones(len(mesh.faces), dtype=bool)
    duplicate[np.unique(np.sort(mesh.faces, axis=1), axis=0, return_index=True)[1]] = False
    duplicate &= ~degenerate
    if degenerate.any():
        notes.warn(f"dropped {int(degenerate.sum())} degenerate (zero-area) faces", repair=True)
    if duplicate.any():
        notes.warn(f"dropped {int(duplicate.sum())} duplicate faces", repair=True)
    keep = ~(degenerate | duplicate)
    if not keep.any():
        raise GraspoptError(
            f"{name}: the mesh is empty: every face is degenerate (zero area relative to the mesh's size "
            f"{diagonal:.3g}); check for stray vertices far from the part"
        )
    if keep.all():
        return mesh
    cleaned = trimesh.Trimesh(mesh.vertices, mesh.faces[keep], process=False)
    cleaned.remove_unreferenced_vertices()
    return cleaned


def _select_body(mesh, body, name, notes):
    """The mesh's single body, or its largest one; bodies are vertex-connected components."""
    faces = mesh.faces
    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(mesh.vertices),) * 2)
    count, labels = connected_components(graph, directed=False)
    if count == 1:
        return mesh, 1
    face_body = labels[faces[:, 0]]
    areas = np.bincount(face_body, weights=mesh.area_faces, minlength=count)
    if body == "single":
        listing = ", ".join(f"{a:.4g}" for a in np.sort(areas)[::-1][:5])
        raise GraspoptError(
            f"{name}: {count} disconnected bodies (areas {listing}{', ...' if count > 5 else ''} in file units^2); "
            "pass body='largest' to keep the largest, or split the file"
        )
    largest = int(areas.argmax())
    notes.warn(
        f"kept the largest of {count} bodies ({areas[largest] / areas.sum():.0%} of the area)", repair=True
    )
    kept = trimesh.Trimesh(mesh.vertices, faces[face_body == largest], process=False)
    kept.remove_unreferenced_vertices()
    return kept, int(count)


def _check_size(size_m, size_raw, units, notes):
    low, high = PLAUSIBLE_SIZE
    if low <= size_m <= high:
        return
    hint = next(
        (u for u in ("mm", "m", "in", "cm") if u != units and low * 4 <= size_raw * unit_scale(u) <= high / 5), None
    )
    message = f"the part is {size_raw:.4g} {units} = {size_m:.4g} m across, implausible for a sheet-metal part"
    if hint is not None:
        message += f"; if the file is in {hint} pass units={hint!r} ({size_raw * unit_scale(hint):.4g} m)"
    notes.warn(message)


def _first_hits(mesh, max_distance, block=20_000):
    """Nearest face hit by a segment from each face centroid along -normal, and its distance.

    Returns ``(hit, distance)``: (f,) int (-1 for none) and (f,) float (inf for none).
    Segments stop at ``max_distance`` so rays along the sheet (the rim's) stay cheap; rays
    are processed in blocks to bound the memory of the candidate pairs.
    """
    origins = mesh.triangles_center
    directions = -mesh.face_normals
    tree = mesh.triangles_tree
    hit = np.full(len(origins), -1, dtype=np.int64)
    distance = np.full(len(origins), np.inf)
    for lo in range(0, len(origins), block):
        rays = np.arange(lo, min(lo + block, len(origins)))
        ends = origins[rays] + directions[rays] * max_distance
        ids, counts = tree.intersection_v(np.minimum(origins[rays], ends), np.maximum(origins[rays], ends))
        rays = np.repeat(rays, counts.astype(np.int64))
        tris = ids.astype(np.int64)
        other = tris != rays
        rays, tris = rays[other], tris[other]
        t = _segment_hits(origins[rays], directions[rays], mesh.triangles[tris], max_distance)
        rays, tris, t = rays[t < np.inf], tris[t < np.inf], t[t < np.inf]
        order = np.lexsort((t, rays))
        rays, tris, t = rays[order], tris[order], t[order]
        first = np.r_[True, rays[1:] != rays[:-1]] if len(rays) else np.zeros(0, dtype=bool)
        hit[rays[first]] = tris[first]
        distance[rays[first]] = t[first]
    return hit, distance


def _segment_hits(origins, directions, triangles, max_distance):
    """Distance along each unit direction to its triangle (Moller-Trumbore), inf if missed."""
    v0 = triangles[:, 0]
    e1, e2 = triangles[:, 1] - v0, triangles[:, 2] - v0
    p = np.cross(directions, e2)
    det = (e1 * p).sum(axis=1)
    parallel = np.abs(det) < 1e-12 * (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
    inv = 1.0 / np.where(parallel, 1.0, det)
    s = origins - v0
    u = (s * p).sum(axis=1) * inv
    q = np.cross(s, e1)
    v = (directions * q).sum(axis=1) * inv
    t = (e2 * q).sum(axis=1) * inv
    tol = 1e-9
    ok = ~parallel & (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol) & (t > 1e-9 * max_distance) & (t <= max_distance)
    return np.where(ok, t, np.inf)


def _weighted_quantile(values, weights, q):
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return values[order][np.minimum(np.searchsorted(cumulative, q * cumulative[-1]), len(values) - 1)]


def _thin_solid(mesh):
    """Thickness and kept skin of a closed thin solid, or None if the mesh is not one."""
    centered = mesh.vertices - mesh.vertices.mean(axis=0)
    axes = np.linalg.svd(centered, full_matrices=False)[2]
    extents = np.sort(np.ptp(centered @ axes.T, axis=0))[::-1]
    max_thickness = _MAX_THICKNESS_RATIO * extents[1]
    if max_thickness <= 0:
        return None
    hit, distance = _first_hits(mesh, max_thickness)
    normals, areas = mesh.face_normals, mesh.area_faces
    facing = np.where(hit >= 0, (normals * normals[np.maximum(hit, 0)]).sum(axis=1), 1.0)
    opposed = facing < _OPPOSED_COS
    if areas[opposed].sum() < _MIN_SKIN_FRACTION * mesh.area:
        return None
    thickness = float(_weighted_quantile(distance[opposed], areas[opposed], 0.5))
    skin = opposed & (distance > 0.5 * thickness) & (distance < 1.5 * thickness)
    if areas[skin].sum() < _MIN_SKIN_FRACTION * mesh.area:
        return None
    side = _skin_sides(mesh, skin, hit)
    if side is None:
        return None
    side = _extend_skins(mesh, side)
    side_area = [areas[side == k].sum() for k in (0, 1)]
    if abs(side_area[0] - side_area[1]) > 1e-3 * max(side_area):
        keep_side = int(np.argmax(side_area))
    else:
        mean_normal = [(normals[side == k] * areas[side == k, None]).sum(axis=0) for k in (0, 1)]
        axis = int(np.argmax(np.abs(mean_normal[0] - mean_normal[1])))
        keep_side = 0 if mean_normal[0][axis] > mean_normal[1][axis] else 1
    kept = np.flatnonzero(side == keep_side)
    adjacency = mesh.face_adjacency
    inside = np.isin(adjacency, kept).all(axis=1)
    pieces = _components(adjacency[inside], len(mesh.faces), kept)
    return {
        "thickness": thickness,
        "spread": (
            _weighted_quantile(distance[skin], areas[skin], 0.1),
            _weighted_quantile(distance[skin], areas[skin], 0.9),
        ),
        "skin": kept,
        "rim_area": float(areas[side < 0].sum()),
        "skin_components": len(np.unique(pieces)),
    }


def _extend_skins(mesh, side):
    """Add to each skin the unpaired faces that continue it without a kink.

    The outer corner of a sharp fold is a strip one thickness wide whose inward rays run
    along the other flange; it belongs to the outer skin, unlike the rim, which meets the
    skins at a right angle. A face joins a skin when its normal is within
    :data:`_CONTINUE_COS` of the paired skin face it grows from.
    """
    side = side.copy()
    normals = mesh.face_normals
    reference = normals.copy()
    pairs = np.vstack([mesh.face_adjacency, mesh.face_adjacency[:, ::-1]])
    while True:
        grow = (reference[pairs[:, 0]] * normals[pairs[:, 1]]).sum(axis=1) > _CONTINUE_COS
        grow &= (side[pairs[:, 0]] >= 0) & (side[pairs[:, 1]] < 0)
        if not grow.any():
            return side
        target, first = np.unique(pairs[grow, 1], return_index=True)
        source = pairs[grow, 0][first]
        side[target] = side[source]
        reference[target] = reference[source]


def _components(pairs, count, nodes):
    """Connected-component label of each of ``nodes`` in the graph of face ``pairs``."""
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(count, count))
    return connected_components(graph, directed=False)[1][nodes]


def _skin_sides(mesh, skin, hit):
    """Side 0 or 1 of each skin face (-1 elsewhere), or None if the skins do not separate.

    Skin faces connected through skin faces lie on one side; a face and the face its inward
    ray meets lie on opposite sides. Components are 2-coloured by those opposite links,
    weighted by area, starting from the largest component.
    """
    skin_faces = np.flatnonzero(skin)
    adjacency = mesh.face_adjacency
    adjacency = adjacency[skin[adjacency].all(axis=1)]
    labels = np.full(len(mesh.faces), -1)
    labels[skin_faces] = _components(adjacency, len(mesh.faces), skin_faces)
    _, labels[skin_faces] = np.unique(labels[skin_faces], return_inverse=True)
    count = labels.max() + 1
    partner = hit[skin_faces]
    linked = skin[partner]
    a, b = labels[skin_faces[linked]], labels[partner[linked]]
    weight = mesh.area_faces[skin_faces[linked]]
    if weight[a == b].sum() > 0.05 * weight.sum():
        return None  # the two skins are connected: not a two-skinned sheet
    links = coo_matrix((weight, (a, b)), shape=(count, count)).toarray()
    links = links + links.T
    component_area = np.bincount(labels[skin_faces], weights=mesh.area_faces[skin_faces], minlength=count)
    colour = np.full(count, -1)
    colour[int(component_area.argmax())] = 0
    # grow from the coloured set along the strongest link (components are few: a handful)
    while (colour < 0).any():
        strength = np.where((colour >= 0)[:, None] & (colour < 0)[None, :], links, 0.0)
        source, target = np.unravel_index(int(strength.argmax()), strength.shape)
        if strength[source, target] <= 0:
            break
        votes = links[target] * (colour >= 0)
        opposite_of = [votes[colour == k].sum() for k in (0, 1)]
        colour[target] = 1 if opposite_of[0] >= opposite_of[1] else 0
    side = np.full(len(mesh.faces), -1)
    side[skin_faces] = colour[labels[skin_faces]]
    if not ((side == 0).any() and (side == 1).any()):
        return None
    return side
