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

__all__ = ["SCENE_COLORS", "VIEWS", "clamp_labels", "clamp_scene", "save_scene", "plot_scene", "plot_views", "plot_clamp_model"]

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


#: The views of :func:`plot_views`: (title, elevation, azimuth) in degrees.
VIEWS = (("view", 35.0, -60.0), ("from above", 90.0, -90.0), ("from the front", 0.0, -90.0))


def plot_views(part, grasp=None, constraints=None, closing=None, title=None, views=VIEWS):
    """The scene of a grasp in several views side by side, with a legend of the colours.

    Parameters
    ----------
    part, grasp, constraints, closing
        As for :func:`plot_scene` (clamps numbered as the plan summary numbers them).
    title : str, optional
    views : sequence of (str, float, float)
        Title, elevation and azimuth of each view (default :data:`VIEWS`).

    Returns
    -------
    figure : matplotlib.figure.Figure

    Examples
    --------
    >>> import graspopt as go
    >>> part = go.Part(go.shapes.sheet(width=1.0))
    >>> grasp = go.Grasp([[0.5, 0.05, 0.0], [0.9, 0.3, 0.0], [0.2, 0.55, 0.0]], [[0, 0, 1]] * 3)
    >>> len(plot_views(part, grasp).axes)
    3
    """
    Figure = _pyplot_figure()
    from matplotlib.patches import Patch

    figure = Figure(figsize=(5.0 * len(views), 5.0))
    for i, (name, elev, azim) in enumerate(views):
        ax = figure.add_subplot(1, len(views), i + 1, projection="3d")
        plot_scene(part, grasp, constraints, ax=ax, elev=elev, azim=azim, closing=closing, clamp_alpha=0.35)
        ax.set_title(name, fontsize=10)
        if i:
            ax.set_axis_off()  # the first view carries the axes
    legend = [("part", "part"), ("clamp", "clamp"), ("clamp_violating", "clamp violating a constraint")]
    if constraints is not None and constraints.obstacles:
        legend.append(("obstacle", "obstacle"))
    if constraints is not None and constraints.keep_out_regions:
        legend.append(("keep_out", "keep-out region"))
    figure.legend(handles=[Patch(color=np.asarray(SCENE_COLORS[key]) / 255.0, label=label) for key, label in legend],
                  loc="lower center", ncol=len(legend), frameon=False)
    if title:
        figure.suptitle(title)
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
