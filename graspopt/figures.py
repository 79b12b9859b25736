"""Scenes of a grasp: the part, its clamps and the cell, as GLB (trimesh) or PNG (matplotlib).

:func:`clamp_scene` builds a :class:`trimesh.Scene` with the part, one posed
:class:`graspopt.ClampModel` per contact (green when it passes every check, red when it
violates one), the obstacles and the keep-out regions of a :class:`graspopt.Constraints`.
:func:`save_scene` writes it as ``.glb`` or renders it to ``.png``; :func:`plot_scene` draws it
on a matplotlib 3D axes and :func:`plot_clamp_model` draws the clamp model in its own frame
(the figure of the tutorial). matplotlib is imported only by the plotting functions
(a dependency of graspopt).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ._checks import GraspoptError
from .constraints import CLAMP_BOXES, ClampModel, Constraints, SphereRegion
from .grasp import Grasp
from .part import Part

__all__ = ["SCENE_COLORS", "VIEWS", "FIELDS", "principal_axes", "clamp_labels", "clamp_scene", "save_scene", "plot_scene", "plot_views", "plot_clamp_model"]

#: RGBA colours (0-255) of the scene's kinds of geometry.
SCENE_COLORS = {
    "part": (176, 186, 198, 255),
    "clamp": (46, 160, 67, 255),
    "clamp_violating": (214, 48, 49, 255),
    "obstacle": (150, 111, 51, 70),
    "keep_out": (230, 126, 34, 90),
}

_BOX_COLORS = {
    "pad_upper": (60, 60, 60, 255),
    "pad_lower": (60, 60, 60, 255),
    "arm_upper": (52, 101, 164, 255),
    "arm_lower": (52, 101, 164, 255),
    "body": (114, 159, 207, 255),
}


def clamp_labels(closing=None, n=None):
    """Labels of the clamps in pictures and reports: the index as in ``Plan.summary()``, and the force.

    Parameters
    ----------
    closing : (n,) float, optional
        Closing force of every clamp, N (NaN when unknown).
    n : int, optional
        Number of clamps when ``closing`` is None.

    Returns
    -------
    labels : list of str

    Examples
    --------
    >>> from graspopt.figures import clamp_labels
    >>> clamp_labels([232.4, float("nan")]), clamp_labels(n=2)
    (['0: 232 N', '1: n/a N'], ['0', '1'])
    """
    if closing is None:
        return [str(i) for i in range(int(n or 0))]
    return [f"{i}: {c:.3g} N" if np.isfinite(c) else f"{i}: n/a N" for i, c in enumerate(np.asarray(closing, dtype=float))]


def _pyplot_figure():
    try:
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)
    except ImportError as error:
        raise ImportError("plotting needs matplotlib, a dependency of graspopt: pip install matplotlib") from error
    return Figure


def _colored(mesh, rgba, name):
    mesh = mesh.copy()
    material = trimesh.visual.material.PBRMaterial(
        name=name, baseColorFactor=np.asarray(rgba, dtype=float) / 255.0, doubleSided=True,
        alphaMode="BLEND" if rgba[3] < 255 else "OPAQUE",
    )
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    mesh.metadata["rgba"] = tuple(int(x) for x in rgba)
    return mesh


def clamp_scene(part, grasp=None, constraints=None) -> trimesh.Scene:
    """The part, the posed clamps of a grasp and the cell as a :class:`trimesh.Scene`.

    Parameters
    ----------
    part : Part
    grasp : Grasp, optional
        A single grasp, points ``(n, 3)``.
    constraints : Constraints, optional
        Supplies the clamp model (default ``ClampModel()``), the obstacles and the keep-out
        regions; each clamp is coloured by :meth:`Constraints.check`.

    Returns
    -------
    scene : trimesh.Scene
        Geometry named ``"part"``, ``"clamp_<i>"``, ``"obstacle_<k>"``, ``"keep_out_<k>"``;
        each mesh's ``metadata["rgba"]`` holds its colour.

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.Part(go.shapes.sheet(width=1.0))
    >>> grasp = go.Grasp([[0.5, 0.05, 0.0], [0.9, 0.3, 0.0], [0.2, 0.55, 0.0]], [[0, 0, 1]] * 3)
    >>> sorted(go.clamp_scene(part, grasp).geometry)
    ['clamp_0', 'clamp_1', 'clamp_2', 'part']
    """
    if not isinstance(part, Part):
        raise GraspoptError(f"part: expected a graspopt.Part, got {type(part).__name__}")
    if constraints is None:
        constraints = Constraints()
    if not isinstance(constraints, Constraints):
        raise GraspoptError(f"constraints: expected a graspopt.Constraints, got {type(constraints).__name__}")
    scene = trimesh.Scene()
    scene.add_geometry(_colored(part.mesh, SCENE_COLORS["part"], "part"), geom_name="part")
    if grasp is not None:
        if not isinstance(grasp, Grasp) or grasp.batch_shape or grasp.dim != 3:
            raise GraspoptError("grasp: expected a single 3D graspopt.Grasp (points (n, 3))")
        violating = {v.clamp for v in constraints.check(part, grasp).violations}
        transforms, _ = constraints.clamp.poses(part, grasp.points, grasp.normals, grasp.faces)
        for i, transform in enumerate(transforms):
            boxes = constraints.clamp.meshes(transform, part.thickness)
            color = SCENE_COLORS["clamp_violating" if i in violating else "clamp"]
            mesh = trimesh.util.concatenate([boxes[name] for name in CLAMP_BOXES])
            scene.add_geometry(_colored(mesh, color, f"clamp_{i}"), geom_name=f"clamp_{i}")
    for k, obstacle in enumerate(constraints.obstacles):
        scene.add_geometry(_colored(obstacle, SCENE_COLORS["obstacle"], f"obstacle_{k}"), geom_name=f"obstacle_{k}")
    for k, region in enumerate(constraints.keep_out_regions):
        if isinstance(region, SphereRegion):
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=region.radius)
            mesh.apply_translation(region.center)
        else:
            mesh = trimesh.creation.box(
                extents=region.hi - region.lo, transform=trimesh.transformations.translation_matrix((region.lo + region.hi) / 2)
            )
        scene.add_geometry(_colored(mesh, SCENE_COLORS["keep_out"], f"keep_out_{k}"), geom_name=f"keep_out_{k}")
    return scene


def _draw_meshes(ax, meshes, edges=False):
    """All meshes in one Poly3DCollection, so that matplotlib depth-sorts their triangles together."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    light = np.array([0.3, -0.4, 0.87]) / np.linalg.norm([0.3, -0.4, 0.87])
    triangles, colors = [], []
    for mesh, rgba in meshes:
        color = np.asarray(rgba, dtype=float) / 255.0
        shade = 0.55 + 0.45 * np.abs(mesh.face_normals @ light)
        colors.append(np.column_stack([color[None, :3] * shade[:, None], np.full(len(shade), color[3])]))
        triangles.append(mesh.triangles)
    triangles = np.concatenate(triangles)
    ax.add_collection3d(
        Poly3DCollection(
            triangles, facecolors=np.concatenate(colors), edgecolors=(0, 0, 0, 0.15) if edges else "none", linewidths=0.2
        )
    )
    points = triangles.reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, span = (lo + hi) / 2, np.maximum(hi - lo, 1e-3 * (hi - lo).max())
    for setter, c, s in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), center, span):
        setter(c - s / 2, c + s / 2)
    ax.set_box_aspect(span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def plot_scene(part, grasp=None, constraints=None, ax=None, elev=35.0, azim=-60.0, labels=True, closing=None,
               clamp_alpha=None):
    """Draw :func:`clamp_scene` on a matplotlib 3D axes.

    Parameters
    ----------
    part, grasp, constraints
        As for :func:`clamp_scene`.
    labels : bool
        Number the clamps (and give their closing forces) as the HTML report does
        (:func:`clamp_labels`).
    closing : (n,) float, optional
        Closing forces for the labels, N.
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Drawn on a new figure when omitted.
    elev, azim : float
        View angles in degrees.
    clamp_alpha : float, optional
        Opacity of the clamp bodies (0 to 1), so that the part shows through them; default
        opaque.

    Returns
    -------
    ax : mpl_toolkits.mplot3d.Axes3D
    """
    Figure = _pyplot_figure()
    scene = clamp_scene(part, grasp, constraints)
    if ax is None:
        ax = Figure(figsize=(7, 5)).add_subplot(projection="3d")
    # keep-out regions and obstacles can be large: draw them first, under the part and clamps
    # matplotlib depth-sorts whole triangles: split the big ones (a table) so they sort well
    size = 0.05 * float(np.max(scene.extents))
    meshes = []
    for name in sorted(scene.geometry):
        mesh = scene.geometry[name]
        rgba = np.array(mesh.metadata["rgba"], dtype=float)
        if clamp_alpha is not None and name.startswith("clamp_"):
            rgba[3] = 255.0 * float(clamp_alpha)
        meshes.append((mesh.subdivide_to_size(size, max_iter=6) if mesh.edges_unique_length.max() > size else mesh,
                       tuple(rgba)))
    _draw_meshes(ax, meshes)
    if labels and grasp is not None:
        lift = 0.06 * float(np.max(scene.extents))
        for point, normal, text in zip(grasp.points, grasp.normals, clamp_labels(closing, grasp.n_contacts)):
            x, y, z = point + lift * np.asarray(normal) / (np.linalg.norm(normal) or 1.0)
            ax.text(x, y, z, text, fontsize=8, ha="center", zorder=10,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.3", "alpha": 0.85})
    ax.view_init(elev=elev, azim=azim)
    return ax


#: The views of :func:`plot_views`, along the part's principal axes (:func:`principal_axes`):
#: ``top`` looks along the sheet's normal (the third axis), ``front`` along the second axis,
#: ``side`` along the first, ``3d`` from above a corner (axes 1, 2 and 3 all foreshortened).
VIEWS = ("top", "front", "side", "3d")

_VIEW_TITLES = {"top": "top (along the sheet's normal, axis 3)", "front": "front (along axis 2)",
                "side": "side (along axis 1)", "3d": "3D view"}

#: ``plot_views(field=...)``: what colours the part, and its unit.
FIELDS = {"stress": ("max von Mises stress", "MPa", 1e-6), "sag": ("sag (displacement)", "mm", 1e3)}


def principal_axes(part):
    """The part's principal axes: rows e1, e2, e3 by decreasing spread of its surface.

    Area-weighted second moments of the surface about its area centroid; on a sheet e3 is the
    normal of the sheet (its least spread), so a view along e3 shows the part flat. Each
    axis points to the positive side of its largest world component, and e3 = e1 x e2.

    Parameters
    ----------
    part : Part

    Returns
    -------
    axes : (3, 3) float
        Orthonormal rows.
    center : (3,) float
        The area centroid, m.

    Examples
    --------
    >>> import graspopt as go
    >>> import trimesh
    >>> plate = trimesh.Trimesh([[0, 0, 0], [0, 0, 2.0], [0, 1.0, 2.0], [0, 1.0, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> axes, center = principal_axes(go.Part(plate, thickness=0.002))
    >>> axes.round(6) + 0.0, center.round(6) + 0.0   # a plate in the y-z plane: its normal is -x (e1 x e2)
    (array([[ 0.,  0.,  1.],
           [ 0.,  1.,  0.],
           [-1.,  0.,  0.]]), array([0. , 0.5, 1. ]))
    """
    mesh = part.mesh
    area = mesh.area_faces
    center = area @ mesh.triangles_center / area.sum()
    corners = mesh.triangles - center
    middle = corners.mean(axis=1)
    # exact second moments of each triangle: A / 12 (a a' + b b' + c c' + 9 g g'), g its centroid
    moments = np.einsum("f,fki,fkj->ij", area, corners, corners) + 9.0 * np.einsum("f,fi,fj->ij", area, middle, middle)
    covariance = moments / (12.0 * area.sum())
    values, vectors = np.linalg.eigh(covariance)
    axes = vectors[:, ::-1].T.copy()
    for row in axes[:2]:
        row *= np.sign(row[np.argmax(np.abs(row))])
    axes[2] = np.cross(axes[0], axes[1])
    return axes, center


def _view_frame(name, axes):
    """(right, up, toward the viewer) of a named view, unit rows."""
    e1, e2, e3 = axes
    if name == "top":
        return e1, e2, e3
    if name == "front":
        return e1, e3, -e2
    if name == "side":
        return e2, e3, e1
    toward = 0.42 * e1 - 0.58 * e2 + 0.70 * e3
    toward /= np.linalg.norm(toward)
    right = np.cross(e3, toward)
    right /= np.linalg.norm(right)
    return right, np.cross(toward, right), toward


def _nice_length(length):
    """A 1-2-5 length not above ``length``."""
    exponent = np.floor(np.log10(length))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10**exponent <= length:
            return mantissa * 10**exponent
    return 10**exponent


def _spread(wanted, gap, lo, hi):
    """Positions as near the wanted ones as possible, in order, at least ``gap`` apart, within [lo, hi] when they fit."""
    order = np.argsort(wanted)
    placed = np.asarray(wanted, dtype=float)[order].copy()
    for i in range(1, len(placed)):
        placed[i] = max(placed[i], placed[i - 1] + gap)
    overflow = placed[-1] - hi if len(placed) else 0.0
    if overflow > 0:
        placed -= overflow
        for i in range(len(placed) - 2, -1, -1):
            placed[i] = min(placed[i], placed[i + 1] - gap)
        if placed[0] < lo:  # they do not fit: centre the column on the range
            placed += lo - placed[0] - 0.5 * max(0.0, (placed[-1] - placed[0]) - (hi - lo))
    out = np.empty_like(placed)
    out[order] = placed
    return out


def _field_colors(field, stress_result):
    """(FEM mesh, face values in the field's unit, label) of ``plot_views(field=...)``."""
    if field not in FIELDS:
        raise GraspoptError(f"field: expected one of {', '.join(FIELDS)} or None, got {field!r}")
    if stress_result is None:
        raise GraspoptError(f"field={field!r}: needs the stress result (a plan computed with stress, or stress_result=)")
    name, unit, scale = FIELDS[field]
    mesh = stress_result.mesh
    if field == "stress":
        values = np.asarray(stress_result.field, dtype=float).max(axis=0)
    else:
        sag = np.linalg.norm(np.asarray(stress_result.displacement, dtype=float), axis=-1).max(axis=0)
        values = sag[mesh.faces].mean(axis=1)
    return mesh, values * scale, f"{name} [{unit}], worst load case"


def _draw_view(ax, name, layers, axes, center, scale, unit, grasp, approach, labels, arrow_length):
    """One orthographic view: triangles depth-sorted, clamps numbered outside the part, arrows, scale bar."""
    from matplotlib.collections import PolyCollection

    right, up, toward = _view_frame(name, axes)
    projection = np.stack([right, up])
    triangles = np.concatenate([tri for tri, _ in layers])
    colors = np.concatenate([rgba for _, rgba in layers])
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    shade = 0.6 + 0.4 * np.abs(normals @ toward)
    colors = np.column_stack([colors[:, :3] * shade[:, None], colors[:, 3]])
    flat = (triangles - center) @ projection.T * scale  # (m, 3, 2) in the run's units
    order = np.argsort((triangles @ toward).mean(axis=1), kind="stable")  # far first: painter's order
    ax.add_collection(PolyCollection(flat[order], facecolors=colors[order], edgecolors=colors[order],
                                     linewidths=0.15))
    part_flat = flat[: len(layers[0][0])].reshape(-1, 2)
    lo, hi = part_flat.min(axis=0), part_flat.max(axis=0)
    every = flat.reshape(-1, 2)
    all_lo, all_hi = every.min(axis=0), every.max(axis=0)
    size = float(max(all_hi - all_lo))
    xlim = [all_lo[0] - 0.05 * size, all_hi[0] + 0.05 * size]
    ylim = [all_lo[1] - 0.12 * size, all_hi[1] + 0.05 * size]
    if grasp is not None:
        points = (grasp.points - center) @ projection.T * scale
        ax.plot(points[:, 0], points[:, 1], "o", ms=3.5, mfc="black", mec="white", mew=0.6, zorder=5)
        for point, direction in zip(points, approach @ projection.T):
            length = np.linalg.norm(direction)
            if length > 0.25:  # the approach is (partly) in the picture's plane
                start = point - arrow_length * direction / length
                ax.annotate("", point, start, zorder=6,
                            arrowprops={"arrowstyle": "-|>", "color": "crimson", "lw": 1.4, "shrinkA": 0, "shrinkB": 3})
        if labels:
            middle = 0.5 * (lo[0] + hi[0])
            gap = 0.075 * size
            for side, chosen in ((-1, points[:, 0] < middle), (1, points[:, 0] >= middle)):
                if not chosen.any():
                    continue
                column = (all_lo[0] - 0.08 * size) if side < 0 else (all_hi[0] + 0.08 * size)
                heights = _spread(points[chosen, 1], gap, all_lo[1], all_hi[1])
                for point, height, text in zip(points[chosen], heights, np.asarray(labels, dtype=object)[chosen]):
                    ax.annotate(text, point, (column, height), ha="right" if side < 0 else "left", va="center",
                                fontsize=7.5, zorder=7,
                                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.4", "lw": 0.6},
                                arrowprops={"arrowstyle": "-", "color": "0.35", "lw": 0.7, "shrinkA": 0, "shrinkB": 2})
                    ylim = [min(ylim[0], height - gap), max(ylim[1], height + gap)]
                width = max(len(str(text)) for text in labels) * 0.02 * size + 0.04 * size
                xlim[0 if side < 0 else 1] = column + side * width
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_title(_VIEW_TITLES.get(name, name), fontsize=9)
    if name == "3d":
        ax.set_axis_off()
        origin = np.array([xlim[0] + 0.1 * size, ylim[0] + 0.12 * size])
        for k, axis in enumerate(axes):  # the principal axes' triad, sized to the view
            tip = origin + 0.1 * size * (axis @ projection.T)
            ax.annotate("", tip, origin, arrowprops={"arrowstyle": "-|>", "color": "0.25", "lw": 0.9})
            ax.text(*(origin + 0.13 * size * (axis @ projection.T)), str(k + 1), fontsize=7, ha="center", va="center")
        return
    labels_of = {"top": ("axis 1", "axis 2"), "front": ("axis 1", "axis 3"), "side": ("axis 2", "axis 3")}[name]
    ax.set_xlabel(f"{labels_of[0]} [{unit}]", fontsize=8)
    ax.set_ylabel(f"{labels_of[1]} [{unit}]", fontsize=8)
    ax.tick_params(labelsize=7)
    bar = _nice_length(0.25 * size)
    y = ylim[0] + 0.05 * size
    ax.plot([lo[0], lo[0] + bar], [y, y], color="black", lw=2.5, solid_capstyle="butt")
    ax.text(lo[0] + bar / 2, y + 0.015 * size, f"{bar:g} {unit}", ha="center", va="bottom", fontsize=7.5)


def plot_views(part, grasp=None, constraints=None, closing=None, title=None, views=VIEWS, field=None,
               stress_result=None, units="m"):
    """The part and its clamps in views along the part's principal axes, for an engineer to read.

    Each view is an orthographic projection along a principal axis of the part
    (:func:`principal_axes`; ``top`` along the sheet's normal), with axes in ``units`` measured
    from the part's area centroid and a scale bar. The part is opaque, the clamp bodies
    see-through (green, red when they violate a constraint); a red arrow shows each clamp's
    approach, and each clamp's number and closing force stand outside the part, joined to the
    contact by a leader line, spread so that no two labels overlap. ``field`` colours the part
    by the worst load case's von Mises stress or sag.

    Parameters
    ----------
    part, grasp, constraints, closing
        As for :func:`plot_scene` (clamps numbered as the plan summary numbers them).
    title : str, optional
    views : sequence of str
        Of :data:`VIEWS`.
    field : {"stress", "sag"}, optional
        Colour the part by this field of ``stress_result`` (:data:`FIELDS`), with a colour bar.
    stress_result : graspopt.fem.StressResult, optional
        Needed for ``field``.
    units : str
        Length unit of the axes and the scale bar (``"mm"``, ``"m"``, ...: :func:`graspopt.units.unit_scale`).

    Returns
    -------
    figure : matplotlib.figure.Figure

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.Part(go.shapes.sheet(width=1.0))
    >>> grasp = go.Grasp([[0.5, 0.05, 0.0], [0.9, 0.3, 0.0], [0.2, 0.55, 0.0]], [[0, 0, 1]] * 3)
    >>> figure = plot_views(part, grasp, closing=[10.0, 20.0, 30.0], units="mm")
    >>> [ax.get_title() for ax in figure.axes][:2], figure.axes[0].get_xlabel()
    (["top (along the sheet's normal, axis 3)", 'front (along axis 2)'], 'axis 1 [mm]')
    """
    from .units import unit_scale

    Figure = _pyplot_figure()
    from matplotlib.patches import Patch

    unknown = [view for view in views if view not in VIEWS]
    if unknown or not len(views):
        raise GraspoptError(f"views: expected names of {', '.join(VIEWS)}, got {list(views)!r}")
    scale = 1.0 / unit_scale(units)
    scene = clamp_scene(part, grasp, constraints)
    axes, center = principal_axes(part)
    if field is not None:
        fem, values, field_label = _field_colors(field, stress_result)
        from matplotlib import colormaps
        from matplotlib.colors import Normalize

        top = float(np.nanmax(values))
        if field == "stress":  # the pad edges' singular peak would darken the rest: the verdict's maximum tops the scale
            reported = np.asarray(stress_result.max_von_mises, dtype=float) * FIELDS["stress"][2]
            top = float(np.nanmax(reported)) if np.isfinite(reported).any() else top
        norm = Normalize(vmin=float(np.nanmin(values)), vmax=top)
        cmap = colormaps["viridis"]
        layers = [(fem.triangles, cmap(norm(np.nan_to_num(values, nan=norm.vmin))))]
    else:
        layers = [(part.mesh.triangles, np.tile(np.asarray(SCENE_COLORS["part"], float) / 255.0, (len(part.mesh.faces), 1)))]
    for name in sorted(scene.geometry):
        if name == "part":
            continue
        mesh = scene.geometry[name]
        rgba = np.asarray(mesh.metadata["rgba"], dtype=float) / 255.0
        if name.startswith("clamp_"):
            rgba[3] = 0.3
        layers.append((mesh.triangles, np.tile(rgba, (len(mesh.faces), 1))))
    approach, labels = None, None
    if grasp is not None:
        clamp = (constraints or Constraints()).clamp
        transforms, _ = clamp.poses(part, grasp.points, grasp.normals, grasp.faces)
        approach = transforms[:, :3, 0]
        labels = clamp_labels(closing, grasp.n_contacts)
    arrow_length = 0.08 * float(np.max(scene.extents)) * scale
    columns = 2 if len(views) > 2 else len(views)
    rows = int(np.ceil(len(views) / columns))
    figure = Figure(figsize=(6.0 * columns, 4.2 * rows + 0.6))
    for i, name in enumerate(views):
        ax = figure.add_subplot(rows, columns, i + 1)
        _draw_view(ax, name, layers, axes, center, scale, units, grasp, approach, labels, arrow_length)
    legend = [Patch(color=np.asarray(SCENE_COLORS["part"]) / 255.0, label="part")] if field is None else []
    legend += [Patch(color=np.asarray(SCENE_COLORS["clamp"][:3]) / 255.0, alpha=0.4, label="clamp (see-through)"),
               Patch(color=np.asarray(SCENE_COLORS["clamp_violating"][:3]) / 255.0, alpha=0.4,
                     label="clamp violating a constraint")]
    if constraints is not None and constraints.obstacles:
        legend.append(Patch(color=np.asarray(SCENE_COLORS["obstacle"]) / 255.0, label="obstacle"))
    if constraints is not None and constraints.keep_out_regions:
        legend.append(Patch(color=np.asarray(SCENE_COLORS["keep_out"]) / 255.0, label="keep-out region"))
    from matplotlib.lines import Line2D

    legend.append(Line2D([], [], color="crimson", lw=1.4, marker=">", markersize=5, label="approach of a clamp"))
    figure.legend(handles=legend, loc="lower center", ncol=len(legend), frameon=False, fontsize=8)
    if field is not None:
        from matplotlib.cm import ScalarMappable

        bar = figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=figure.add_axes([0.89, 0.3, 0.015, 0.45]),
                              extend="max" if field == "stress" else "neither")
        bar.set_label(field_label + (" (above: pad edges)" if field == "stress" else ""), fontsize=8)
        bar.ax.tick_params(labelsize=7)
    if title:
        figure.suptitle(title, fontsize=11)
    figure.subplots_adjust(left=0.06, right=0.86 if field is not None else 0.98, bottom=0.08, top=0.92,
                           wspace=0.18, hspace=0.22)
    return figure


def save_scene(path, part, grasp=None, constraints=None, elev=35.0, azim=-60.0, dpi=150):
    """Write the scene of a grasp to ``.glb`` (trimesh) or ``.png`` (matplotlib).

    Parameters
    ----------
    path : str or os.PathLike
        Ends in ``.glb`` or ``.png``.
    part, grasp, constraints
        As for :func:`clamp_scene`.
    elev, azim, dpi
        View and resolution of a PNG.

    Returns
    -------
    path : pathlib.Path
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".glb":
        clamp_scene(part, grasp, constraints).export(str(path), file_type="glb")
    elif suffix == ".png":
        ax = plot_scene(part, grasp, constraints, elev=elev, azim=azim)
        ax.figure.savefig(path, dpi=dpi, bbox_inches="tight")
    else:
        raise GraspoptError(f"path: expected a .glb or .png file name, got {path.name!r}")
    return path


def plot_clamp_model(clamp=None, thickness=0.002, edge_distance=None, path=None, dpi=150):
    """Figure of a clamp model in its own frame: side view and 3D view on a strip of sheet.

    Parameters
    ----------
    clamp : ClampModel, optional
        Default ``ClampModel()``.
    thickness : float
        Sheet thickness drawn, m.
    edge_distance : float, optional
        Distance of the contact from the sheet's free edge (default 0.7 x throat depth).
    path : str or os.PathLike, optional
        Save the figure there (PNG).
    dpi : int

    Returns
    -------
    figure : matplotlib.figure.Figure
    """
    Figure = _pyplot_figure()
    from matplotlib.patches import Rectangle

    clamp = ClampModel() if clamp is None else clamp
    if not isinstance(clamp, ClampModel):
        raise GraspoptError(f"clamp: expected a graspopt.ClampModel, got {type(clamp).__name__}")
    edge = 0.7 * clamp.throat_depth if edge_distance is None else float(edge_distance)
    centers, half = clamp.boxes(thickness)
    figure = Figure(figsize=(11, 4.2))
    side = figure.add_subplot(1, 2, 1)
    reach = clamp.throat_depth + clamp.body_size[0]
    sheet_length = edge + 1.2 * clamp.pad_size + 0.5 * reach
    side.add_patch(Rectangle((-edge, -thickness / 2), sheet_length, thickness, color="0.6", label="sheet"))
    for name, c, h in zip(CLAMP_BOXES, centers, half):
        color = np.asarray(_BOX_COLORS[name][:3]) / 255.0
        side.add_patch(Rectangle((c[0] - h[0], c[2] - h[2]), 2 * h[0], 2 * h[2], color=color, alpha=0.9))
        label = "pad" if name.startswith("pad") else name.replace("_", " ")
        side.annotate(label, (c[0], c[2]), ha="center", va="center", fontsize=6, color="white")
    top = clamp.body_size[2] / 2
    side.annotate("", (-clamp.throat_depth, top * 1.25), (0.0, top * 1.25), arrowprops={"arrowstyle": "<->"})
    side.text(-clamp.throat_depth / 2, top * 1.32, f"throat depth {clamp.throat_depth * 1e3:g} mm", ha="center", fontsize=8)
    side.annotate("", (0.0, -top * 1.25), (-edge, -top * 1.25), arrowprops={"arrowstyle": "<->"})
    side.text(-edge / 2, -top * 1.45, "edge distance", ha="center", fontsize=8)
    side.plot([0], [0], "k+", markersize=10)
    side.text(0.004, 0.004, "contact", fontsize=7)
    side.plot(*clamp.mount[[0, 2]], "ko", markersize=4)
    side.text(clamp.mount[0], 0.006, "mount", fontsize=7, ha="right")
    side.annotate("", (0.04, 0.0), (0.0, 0.0), arrowprops={"arrowstyle": "->", "color": "crimson"})
    side.text(0.042, -0.004, "x: approach", color="crimson", fontsize=7, va="top")
    side.set_aspect("equal")
    side.set_xlim(clamp.mount[0] - 0.01, sheet_length - edge + 0.01)
    side.set_ylim(-top * 1.6, top * 1.6)
    side.set_xlabel("x [m] (clamp frame)")
    side.set_ylabel("z [m] (surface normal)")
    side.set_title(f"{clamp.name}: side view (y = 0)", fontsize=10)

    ax = figure.add_subplot(1, 2, 2, projection="3d")
    width = 2.5 * max(clamp.body_size[1], clamp.jaw_width)
    strip = trimesh.creation.box(
        extents=(sheet_length, width, thickness),
        transform=trimesh.transformations.translation_matrix((sheet_length / 2 - edge, 0.0, 0.0)),
    ).subdivide_to_size(0.25 * clamp.pad_size)  # small triangles depth-sort well against the boxes
    boxes = {name: mesh.subdivide_to_size(0.5 * clamp.pad_size) for name, mesh in clamp.meshes(None, thickness).items()}
    sheet_color = SCENE_COLORS["part"][:3] + (150,)
    _draw_meshes(ax, [(strip, sheet_color)] + [(boxes[name], _BOX_COLORS[name]) for name in CLAMP_BOXES])
    ax.view_init(elev=22, azim=-58)
    ax.set_title("3D view", fontsize=10)
    figure.tight_layout()
    if path is not None:
        figure.savefig(path, dpi=dpi, bbox_inches="tight")
    return figure
