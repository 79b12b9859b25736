"""Figure of every shape generator: docs/_static/shapes.png.

Run from the repository root (needs matplotlib: ``pip install graspopt[viz]``)::

    python examples/plot_shapes.py            # writes docs/_static/shapes.png
    python examples/plot_shapes.py out.png
"""

import argparse
from pathlib import Path

import numpy as np

from graspopt import shapes


def draw_mesh(ax, mesh, title):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    triangles = mesh.triangles
    shade = 0.55 + 0.35 * np.abs(mesh.face_normals @ np.array([0.3, -0.4, 0.87]))
    colors = np.c_[0.35 * shade, 0.55 * shade, 0.85 * shade, np.ones(len(shade))]
    ax.add_collection3d(Poly3DCollection(triangles, facecolors=colors, edgecolors="k", linewidths=0.15))
    lo, hi = mesh.bounds
    center, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set(xlim=(center[0] - half, center[0] + half), ylim=(center[1] - half, center[1] + half),
           zlim=(center[2] - half, center[2] + half))
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.set_title(f"{title}\n{len(mesh.faces)} triangles", fontsize=9)


def main(out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    meshes = [
        (shapes.sheet(), "sheet() - Fig. 7a"),
        (shapes.ellipse(), "ellipse() - Fig. 7c"),
        (shapes.bowl(), "bowl() - Fig. 7d"),
        (shapes.tube(), "tube() - Fig. 7e"),
        (shapes.bracket(), "bracket()"),
        (shapes.random_part(15), "random_part(15)"),
        (shapes.random_part(0), "random_part(0)"),
    ]
    fig = plt.figure(figsize=(12, 6.4))
    for i, (mesh, title) in enumerate(meshes):
        draw_mesh(fig.add_subplot(2, 4, i + 1, projection="3d"), mesh, title)
    planar = shapes.planar_polygon()
    ax = fig.add_subplot(2, 4, 8)
    ax.fill(*planar.outline.T, color="0.85")
    ok = ~planar.corner
    ax.plot(*planar.points[ok].T, ".", ms=2, color="C0", label="candidates")
    ax.plot(*planar.points[planar.corner].T, "x", color="C3", label="corners (excluded)")
    ax.quiver(*planar.points[ok][::12].T, *planar.normals[ok][::12].T, scale=25, width=0.004, color="C0")
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=2)
    ax.set_title(f"planar_polygon() - Fig. 2a\n{len(planar.points)} boundary points", fontsize=9)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    arguments = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    arguments.add_argument("out", nargs="?", type=Path,
                           default=Path(__file__).resolve().parent.parent / "docs" / "_static" / "shapes.png",
                           help="the PNG to write (default docs/_static/shapes.png)")
    main(arguments.parse_args().out)
