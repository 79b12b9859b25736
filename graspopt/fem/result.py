"""What a stress analysis reports: :class:`StressResult`, and how maxima are taken."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from .mesh import DEFAULT_PAD_RADIUS

__all__ = ["StressResult", "masked_maximum"]


@dataclass(frozen=True)
class StressResult:
    """Stress and sag of a grasped sheet under k load cases.

    Attributes
    ----------
    max_von_mises : (k,) float
        Largest von Mises stress of each load case outside the exclusion zones around the
        pads and load points, on either face of the sheet, Pa (``nan`` if the zones cover
        the whole part).
    location : (k, 3) float
        Where each ``max_von_mises`` occurs (on a face of the sheet), m.
    max_von_mises_sheet : (k,) float
        Largest von Mises stress over the whole sheet, pads included, Pa. The pad edge is a
        singularity of the elastic solution, so this value depends on the mesh there; it
        says where the sheet is stressed most, ``max_von_mises`` how much.
    location_sheet : (k, 3) float
        Where each ``max_von_mises_sheet`` occurs, m.
    max_deflection : (k,) float
        Largest displacement magnitude of the mid-surface, m.
    deflection_location : (k, 3) float
        The (undeformed) mid-surface point where it occurs, m.
    surface_von_mises : (k, 2, v) float
        Von Mises stress on the bottom (``-normal``, index 0) and top (``+normal``, index 1)
        face at each vertex of ``mesh``, Pa.
    field : (k, e) float
        Largest von Mises stress in each triangle of ``mesh`` (either face), Pa, pads included.
    mesh : trimesh.Trimesh
        The mid-surface the results live on (v vertices, e triangles; consistently wound, so
        "top" is the side its face normals point to), m.
    excluded : (e,) bool
        Triangles of ``mesh`` lying wholly within an exclusion zone.
    accelerations : (k, 3) float
        The accelerations of the load cases, m/s^2 (``factor`` applied).
    displacement : (k, v, 3) float
        Displacement of the mid-surface at the vertices of ``mesh``, m.
    reaction_force : (k, 3) float
        Total force the clamps exert on the sheet, N; in equilibrium it balances the weight
        and the point loads.
    point_loads : tuple of dict
        The process loads added to every case: ``{"force": (3,) N, "point": (3,) m}``.
    pad_radius, exclusion : float
        Radius of the clamped disc, and the distance beyond it left out of the maxima, m.
    load_radius, load_exclusion : float
        Radius over which each point load is spread, and the distance beyond it left out of
        ``max_von_mises``, m.
    n_dofs : int
        Unknowns of the finite element system (after the clamps).
    yield_strength : float
        Of the part's material, Pa (``nan`` if unknown).
    model : str
        ``"shell"`` or ``"solid"``.
    held : (v,) bool
        Vertices of ``mesh`` the pads hold.
    worst_case : WorstCase or None
        With ``orientations="any"`` or a handling envelope (:mod:`graspopt.fem.orientation`):
        the worst orientation and acceleration, with the direction attaining each maximum; the
        three load cases are then those governing accelerations.
    element_size : float
        Target edge of the analysis mesh the model used away from the pads, m (``nan`` for
        the solid model).
    notes : tuple of str
        What the model chose by itself, e.g. a size raised to stay within ``max_unknowns``.
    """

    max_von_mises: np.ndarray
    location: np.ndarray
    max_deflection: np.ndarray
    field: np.ndarray
    mesh: trimesh.Trimesh = field(repr=False)
    excluded: np.ndarray = field(repr=False)
    accelerations: np.ndarray = field(repr=False)
    displacement: np.ndarray = field(repr=False)
    reaction_force: np.ndarray = field(repr=False)
    max_von_mises_sheet: np.ndarray = field(repr=False, default=None)
    location_sheet: np.ndarray = field(repr=False, default=None)
    deflection_location: np.ndarray = field(repr=False, default=None)
    surface_von_mises: np.ndarray = field(repr=False, default=None)
    held: np.ndarray = field(repr=False, default=None)
    point_loads: tuple = ()
    pad_radius: float = DEFAULT_PAD_RADIUS
    exclusion: float = 2.0 * DEFAULT_PAD_RADIUS
    load_radius: float = DEFAULT_PAD_RADIUS
    load_exclusion: float = 2.0 * DEFAULT_PAD_RADIUS
    n_dofs: int = 0
    yield_strength: float = float("nan")
    model: str = "shell"
    worst_case: object = field(repr=False, default=None)
    element_size: float = float("nan")
    notes: tuple = ()

    @property
    def max_displacement(self) -> np.ndarray:
        """(k,) float: the same as ``max_deflection`` (the older name)."""
        return self.max_deflection

    @property
    def loads(self) -> np.ndarray:
        """(k, 3) float: the same as ``accelerations`` (the older name)."""
        return self.accelerations

    @property
    def worst(self) -> float:
        """Largest ``max_von_mises`` over the load cases, Pa (``nan`` if all are)."""
        finite = self.max_von_mises[np.isfinite(self.max_von_mises)]
        return float(finite.max()) if len(finite) else float("nan")

    def on_part(self, part):
        """The fields at the vertices of the part as loaded (its own mesh), for figures and reports.

        Linear interpolation on ``mesh`` at the point of it nearest each of the part's vertices.

        Parameters
        ----------
        part : Part
            The part the result was computed for.

        Returns
        -------
        fields : dict
            ``von_mises`` (k, v) Pa: the larger of the two faces' values; ``displacement``
            (k, v, 3) m; v is ``len(part.mesh.vertices)``.

        Examples
        --------
        >>> import trimesh, graspopt as go
        >>> plate = trimesh.Trimesh([[0, 0, 0], [0.3, 0, 0], [0.3, 0.2, 0], [0, 0.2, 0]], [[0, 1, 2], [0, 2, 3]])
        >>> part = go.Part(plate, thickness=0.002)
        >>> grasp = go.Grasp([[0.03, 0.03, 0], [0.27, 0.03, 0], [0.27, 0.17, 0], [0.03, 0.17, 0]], [[0, 0, 1]] * 4)
        >>> fields = go.stress(part, grasp).on_part(part)
        >>> fields["von_mises"].shape, fields["displacement"].shape
        ((6, 4), (6, 4, 3))
        """
        from ..remesh import AnalysisMesh

        vertices = np.asarray(self.mesh.vertices, dtype=float)
        faces = np.asarray(self.mesh.faces)
        located = AnalysisMesh(vertices, faces, 0.0, 0.0, False, np.zeros(0, int), np.zeros((0, 3)), np.zeros(0, int))
        points = np.asarray(part.mesh.vertices, dtype=float)
        per_vertex = self.surface_von_mises.max(axis=1)  # (k, v)
        return {"von_mises": located.interpolate(per_vertex, points),
                "displacement": located.interpolate(self.displacement, points)}

    @property
    def safety_factor(self) -> np.ndarray:
        """(k,) float: yield strength over ``max_von_mises`` per load case."""
        return self.yield_strength / self.max_von_mises


def masked_maximum(values, points, counted):
    """Largest value per case over the counted points, and where.

    Parameters
    ----------
    values : (k, n) float
    points : (n, 3) float
    counted : (n,) bool

    Returns
    -------
    maximum : (k,) float
        ``nan`` where nothing is counted.
    location : (k, 3) float

    Examples
    --------
    >>> m, at = masked_maximum(np.array([[1.0, 5.0, 2.0]]), np.eye(3), np.array([True, False, True]))
    >>> m, at
    (array([2.]), array([[0., 0., 1.]]))
    """
    masked = np.where(counted[None], values, -np.inf)
    top = masked.max(axis=1, keepdims=True)
    # near-ties (top and bottom face of a stretched sheet, mirror-symmetric parts) go to the
    # lowest index, so that rounding does not move the location when the part is moved
    best = (masked >= top - 1e-9 * np.abs(top)).argmax(axis=1)
    maximum = masked[np.arange(len(best)), best]
    location = points[best].astype(float)
    none = ~np.isfinite(maximum)
    maximum[none] = np.nan
    location[none] = np.nan
    return maximum, location
