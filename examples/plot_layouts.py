"""The figure of docs/tutorials/keeping_the_sheet_flat.md: SDQM-optimal vs deflection-optimal layouts.

Plans the ``sheet`` problem with 4 clamps twice (``objective="sdqm"`` and
``objective="deflection"``), draws each layout on its sag field (the worst gravity case, by
``go.stress``), and the Pareto fronts of SDQM against sag and against von Mises stress the
deflection plan's layout search found (``plan.tradeoff`` and
``plan.search.layout.stress_tradeoff``).

Run: ``python examples/plot_layouts.py [OUT.png]`` (default ``docs/_static/keeping_the_sheet_flat.png``).
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import graspopt as go  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "_static" / "keeping_the_sheet_flat.png"


def sag_panel(ax, plan, title, vmax, frame):
    result = plan.stress_result
    case = int(np.argmax(result.max_deflection))
    sag = np.linalg.norm(result.displacement[case], axis=1) * 1e3
    vertices = result.mesh.vertices
    center, axes = frame
    xy = (vertices - center) @ axes[:2].T
    shading = ax.tripcolor(xy[:, 0], xy[:, 1], result.mesh.faces, sag, shading="gouraud", cmap="viridis", vmin=0, vmax=vmax)
    clamps = (np.asarray(plan.grasp.points) - center) @ axes[:2].T
    ax.plot(clamps[:, 0], clamps[:, 1], "o", ms=9, mfc="red", mec="white", mew=1.5)
    ax.set_aspect("equal")
    ax.set_xticks([]), ax.set_yticks([])
    ax.set_title(f"{title}\nSDQM {plan.qualities['sdqm']:.3f}, max sag {sag.max():.2f} mm")
    return shading


def main(argv=None):
    arguments = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    arguments.add_argument("out", nargs="?", type=Path, default=OUT,
                           help="the PNG to write (default docs/_static/keeping_the_sheet_flat.png)")
    out = arguments.parse_args(argv).out
    sdqm_plan = go.plan("sheet", n_clamps=4, objective="sdqm")
    flat_plan = go.plan("sheet", n_clamps=4, objective="deflection")
    vertices = np.asarray(sdqm_plan.stress_result.mesh.vertices)
    center = vertices.mean(axis=0)
    frame = (center, np.linalg.svd(vertices - center, full_matrices=False)[2])
    vmax = 1e3 * max(np.max(p.stress.max_deflection) for p in (sdqm_plan, flat_plan))
    figure, axes = plt.subplots(1, 4, figsize=(20, 4.2), gridspec_kw={"width_ratios": [1.2, 1.2, 1, 1]})
    sag_panel(axes[0], sdqm_plan, "SDQM-optimal (go.optimize)", vmax, frame)
    shading = sag_panel(axes[1], flat_plan, "deflection-optimal", vmax, frame)
    figure.colorbar(shading, ax=axes[:2], label="sag under the worst gravity case, mm", shrink=0.8)
    front = flat_plan.tradeoff
    axes[2].plot([t.max_deflection * 1e3 for t in front], [t.sdqm for t in front], "o-", label="Pareto front (evaluator)")
    chosen = [t for t in front if t.chosen]
    if chosen:
        axes[2].plot([t.max_deflection * 1e3 for t in chosen], [t.sdqm for t in chosen], "r*", ms=14,
                     label="chosen")
    else:  # the best layouts are re-ranked by go.stress on a pad-refined mesh: the winner may be off this front
        axes[2].text(0.03, 0.97, "chosen layout re-ranked by go.stress:\nnot on the evaluator's front",
                     transform=axes[2].transAxes, va="top", fontsize=8)
    axes[2].set_xscale("log")
    axes[2].set_xlabel("max sag, mm (base mesh)")
    axes[2].set_ylabel("SDQM")
    axes[2].legend()
    axes[2].set_title("SDQM vs sag, 4 clamps")
    stress_front = flat_plan.search.layout.stress_tradeoff
    axes[3].plot([t.max_von_mises / 1e6 for t in stress_front], [t.sdqm for t in stress_front], "o-",
                 color="tab:orange", label="Pareto front (evaluator)")
    chosen = [t for t in stress_front if t.chosen]
    axes[3].plot([t.max_von_mises / 1e6 for t in chosen], [t.sdqm for t in chosen], "r*", ms=14,
                 label="deflection-optimal layout")
    axes[3].set_xscale("log")
    for ax in axes[2:]:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[3].set_xlabel("max von Mises stress, MPa (base mesh, outside the pad zones)")
    axes[3].set_ylabel("SDQM")
    axes[3].legend()
    axes[3].set_title("SDQM vs stress, 4 clamps")
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
