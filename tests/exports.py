"""One part exported twice: a bent plate with a hole, tessellated coarse (with slivers) and fine.

The stand-in for "the same CAD part exported by two systems": the analysis must not depend on
which file it was given. Both meshes are exact triangulations of the same flat pattern (a
300 x 200 mm plate, a 60 mm hole, bent by 90 degrees about x = 200 mm with a 5 mm inner
radius), bent isometrically by :func:`graspopt.shapes._bend`; they differ only in how the
pattern was triangulated:

* ``"coarse"``: Triangle's constrained Delaunay triangulation of the outline, the 240-gon
  hole and four bend lines, no quality constraint: long slivers fanning out from the hole to
  the plate's corners (minimum angle well under a degree), ~300 triangles;
* ``"fine"``: Triangle with a 30 degree minimum angle and 2.5 mm triangles, ~20,000 triangles.
"""

import numpy as np
import triangle
import trimesh

from graspopt.shapes import _bend

__all__ = ["bent_plate_with_hole", "PLATE", "HOLE_CENTER", "HOLE_RADIUS", "BEND"]

#: Flat pattern outline (m), hole and bend (x, angle_deg, inner radius).
PLATE = (0.3, 0.2)
HOLE_CENTER, HOLE_RADIUS = (0.1, 0.1), 0.03
BEND = (0.2, 90.0, 0.005)


def _pattern(hole_segments, bend_lines):
    width, height = PLATE
    x, angle, radius = BEND
    half = 0.5 * radius * np.radians(angle)
    lines = np.linspace(x - half, x + half, bend_lines)
    outline = [[0, 0]] + [[xi, 0] for xi in lines] + [[width, 0], [width, height]] + [[xi, height] for xi in lines[::-1]] + [[0, height]]
    outline = np.array(outline, dtype=float)
    n = len(outline)
    segments = [[i, (i + 1) % n] for i in range(n)]
    for k in range(bend_lines):  # bottom vertex 1 + k, top vertex n - 2 - k
        segments.append([1 + k, n - 2 - k])
    theta = 2 * np.pi * np.arange(hole_segments) / hole_segments
    hole = np.c_[HOLE_CENTER[0] + HOLE_RADIUS * np.cos(theta), HOLE_CENTER[1] + HOLE_RADIUS * np.sin(theta)]
    segments += [[n + i, n + (i + 1) % hole_segments] for i in range(hole_segments)]
    return {"vertices": np.r_[outline, hole], "segments": np.array(segments), "holes": np.array([HOLE_CENTER])}


def bent_plate_with_hole(resolution):
    """The plate's mid-surface as a :class:`trimesh.Trimesh` (m), ``"coarse"`` or ``"fine"``."""
    if resolution == "coarse":
        flat = triangle.triangulate(_pattern(240, 4), "pQ")
    elif resolution == "fine":
        flat = triangle.triangulate(_pattern(96, 12), f"pq30a{np.sqrt(3) / 4 * 0.0025**2:.10g}Q")
    else:
        raise ValueError(f"resolution: 'coarse' or 'fine', got {resolution!r}")
    return trimesh.Trimesh(_bend(flat["vertices"], [BEND]), flat["triangles"], process=False)
