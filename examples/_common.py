"""Shared helpers of the comparison scripts: arguments, Markdown tables, atomic writes, plots.

Every script reproducing a table or figure of the paper takes ``--quick`` (CI: seconds) and
``--out DIR`` (default ``docs/results``), writes its tables as Markdown and its figures as PNG
there, and keeps the raw numbers of finished cells in a JSON file so that an interrupted full
run resumes where it stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

#: Where full runs write their results (committed to the repository).
RESULTS_DIR = Path(__file__).resolve().parent.parent / "docs" / "results"

#: Display names of the measures, in the paper's column order.
MEASURE_ORDER = ("sdqm", "agp", "msv", "lbw", "vgw")
LABELS = {"sdqm": "SDQM", "agp": "AGP", "msv": "MSV", "lbw": "LBW", "vgw": "VGW"}


class _ResultsParser(argparse.ArgumentParser):
    """Parses ``--out`` so that only full runs write to the committed ``docs/results``."""

    def parse_args(self, args=None, namespace=None):
        parsed = super().parse_args(args, namespace)
        if parsed.out is None:
            if parsed.quick:
                parsed.out = Path(tempfile.mkdtemp(prefix="graspopt-quick-"))
                print(f"--quick without --out: writing to {parsed.out} (docs/results keeps the full run)")
            else:
                parsed.out = RESULTS_DIR
        return parsed


def parser(description) -> argparse.ArgumentParser:
    """An argument parser with the options every comparison script shares.

    ``--out`` defaults to ``docs/results`` for full runs; a ``--quick`` run without ``--out``
    writes to a new temporary folder and says where, so it never overwrites the committed
    full-run results with quick-run numbers.
    """
    parser = _ResultsParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="small sizes for CI (seconds); results are not the paper's")
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for the Markdown tables, PNGs and JSON (default docs/results; "
                             "a temporary folder with --quick)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random stream (default 0)")
    parser.add_argument("--fresh", action="store_true", help="ignore finished cells in an existing JSON and recompute")
    return parser


def refuse_with_report_only(arguments, args, computing):
    """``--report-only`` computes nothing: refuse the options that only change the computation.

    ``--fresh --report-only`` would delete the finished cells and then report nothing; ``--jobs``
    or ``--scheduler`` would silently do nothing. ``computing`` names them (argparse dests).
    """
    if not getattr(args, "report_only", False):
        return
    given = ["--" + name.replace("_", "-") for name in computing if getattr(args, name) != arguments.get_default(name)]
    if given:
        arguments.error(f"--report-only computes nothing, so {', '.join(given)} would have no effect "
                        "(--fresh would delete the finished results); drop them, or drop --report-only")


def run_main(main):
    """Run a script's ``main``; graspopt's own errors (a study's lock, other settings in its file,
    bad input) and operating-system errors (a full disk) are printed as one line and exit 2,
    without a traceback."""
    import sys

    from graspopt import GraspoptError

    try:
        main()
    except GraspoptError as error:
        print(f"{Path(sys.argv[0]).name}: error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    except OSError as error:  # a full disk, a folder that went away: the file and the reason, no traceback
        where = f"{error.filename}: " if error.filename else ""
        print(f"{Path(sys.argv[0]).name}: error: {where}{error.strerror or error}", file=sys.stderr)
        raise SystemExit(2) from None


def atomic_write(path, data):
    """Write text or bytes to ``path`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb" if isinstance(data, bytes) else "w") as stream:
            stream.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp creates 0600; give the usual permissions
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise


def save_json(path, data):
    atomic_write(path, json.dumps(data, indent=1, sort_keys=True, default=_json_default) + "\n")


def _json_default(value):
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def load_json(path, fresh=False, settings=None) -> dict:
    """Finished cells of an earlier run (empty when absent, unreadable or ``fresh``).

    With ``settings``, cells from a run with other settings are dropped too, and the
    returned state records the new ones under ``"settings"``.
    """
    path = Path(path)
    state = {}
    if not fresh and path.exists():
        try:
            state = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            state = {}
    if settings is not None and state.get("settings") != settings:
        state = {"settings": settings}
    return state


def markdown_table(headers, rows, align=None) -> str:
    """A GitHub-flavoured Markdown table; cells are converted with ``str``."""
    align = align or ["left"] + ["right"] * (len(headers) - 1)
    rule = {"left": ":---", "right": "---:", "center": ":---:"}
    lines = ["| " + " | ".join(map(str, headers)) + " |", "| " + " | ".join(rule[a] for a in align) + " |"]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    try:
        import matplotlib
    except ImportError:
        raise ImportError("the figures need matplotlib: pip install graspopt[viz]") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, path, dpi=110):
    """Save a matplotlib figure as PNG atomically and close it."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    pyplot().close(figure)
    atomic_write(path, buffer.getvalue())


def mean_std(values, digits=3) -> str:
    values = np.asarray(values, dtype=float)
    return f"{values.mean():.{digits}f} ± {values.std():.{digits}f}"


class Stopwatch:
    """Wall-clock seconds of a ``with`` block, in ``.seconds``."""

    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start
        return False


def draw_part(axes, part, grasps=None, colors=None, labels=None, elev=35, azim=-60):
    """Draw a part's mesh on 3D axes with the contacts of some grasps.

    Parameters
    ----------
    axes : mpl_toolkits.mplot3d.Axes3D
    part : graspopt.Part
    grasps : list of (n, 3) float, optional
        Contact points of each grasp to mark.
    colors, labels : list of str, optional
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    triangles = part.triangles
    mesh = Poly3DCollection(triangles, facecolor=(0.78, 0.80, 0.84, 0.55), edgecolor=(0.4, 0.4, 0.45, 0.35),
                            linewidth=0.2)
    axes.add_collection3d(mesh)
    lo, hi = part.mesh.bounds
    # true proportions, but a flat part keeps some depth so that it stays visible
    middle, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 0.1 * (hi - lo).max())
    axes.set_xlim(middle[0] - half[0], middle[0] + half[0])
    axes.set_ylim(middle[1] - half[1], middle[1] + half[1])
    axes.set_zlim(middle[2] - half[2], middle[2] + half[2])
    axes.set_box_aspect(tuple(half), zoom=1.05)
    axes.view_init(elev=elev, azim=azim)
    axes.set_axis_off()
    for index, points in enumerate(grasps or []):
        points = np.asarray(points)
        color = colors[index] if colors else None
        closed = np.vstack([points, points[:1]])
        axes.plot(*closed.T, color=color, linewidth=1.2, alpha=0.8)
        axes.scatter(*points.T, color=color, s=28, depthshade=False,
                     label=labels[index] if labels else None, edgecolor="black", linewidth=0.4)


def time_per_grasp(grasps, lengths, measures, batch_counts, single_counts, repeats=3):
    """Microseconds per grasp of each measure, batched and one grasp per call.

    Parameters
    ----------
    grasps : Grasp
        A batch of grasps (shape ``(m,)``).
    lengths : (d,) float
        Characteristic lengths for SDQM.
    measures : sequence of str
    batch_counts, single_counts : dict
        Per measure, how many grasps go into one batched ``go.evaluate`` call, and how many
        grasps are scored one ``go.evaluate`` call each (the paper's MATLAB loop).
    repeats : int
        Repeats of each timing; the per-grasp times of every repeat are returned.

    Returns
    -------
    times : dict
        ``{measure: {"batched_us": [...], "single_us": [...]}}``, one value per repeat.
    """
    import graspopt as go

    times = {}
    for name in measures:
        batched, single = [], []
        for _ in range(repeats):
            count = min(batch_counts[name], len(grasps))
            start = time.perf_counter()
            go.evaluate(name, grasps[:count], lengths)
            batched.append(1e6 * (time.perf_counter() - start) / count)
            count = min(single_counts[name], len(grasps))
            start = time.perf_counter()
            for index in range(count):
                go.evaluate(name, grasps[index], lengths)
            single.append(1e6 * (time.perf_counter() - start) / count)
        times[name] = {"batched_us": batched, "single_us": single}
    return times


def load_note() -> str:
    """The machine's 1-minute load average and core count, for the header of a timing table."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        return f"{os.cpu_count()} cores"
    return f"load average {load:.1f} on {os.cpu_count()} cores"


def median_us(values) -> str:
    """Median over the repeats, and the fastest repeat (a loaded machine only slows a timing down)."""
    values = np.asarray(values)
    return f"{np.median(values):,.3g} ({values.min():,.3g})"


def load_range(notes) -> str:
    """The range of the load averages recorded with the cells."""
    values = [float(note.split()[2]) for note in notes if note.startswith("load average")]
    if not values:
        return "; ".join(notes)
    return f"load average {min(values):.1f}-{max(values):.1f} on {notes[0].split()[-2]} cores while timing"

