"""A part catalogue in one call: plan many part files, each in its own process, resumable.

:func:`plan_many` plans every part file it is given (files, folders, globs) with the same
options, each part **in its own child process** with a time limit (killed after
``timeout`` seconds) and an address-space limit (``resource.setrlimit(RLIMIT_AS)`` in the
child), so a part that crashes, hangs or eats the memory becomes an error row with its
message and the batch goes on. Each finished part leaves in ``out``:

* ``parts/<id>.json`` (:meth:`graspopt.Plan.to_json`), ``parts/<id>.png`` (the figure) and,
  when plotly is installed, ``parts/<id>.html`` (the report);
* one line appended (and ``fsync``-ed) to ``manifest.jsonl`` *as the part finishes*, so a
  ``kill -9`` of the driver loses only the parts in flight;

and at the end ``summary.csv`` and ``index.html`` (one row per part: thumbnail, status,
reason, clamps, margin, stress, sag, time; sortable and filterable, offline).

A record is keyed by the sha256 of the file's bytes and a hash of the options (and the
graspopt version): a rerun skips the parts done with the same key, recomputes the ones whose
file or options changed, and retries error rows only with ``retry_failed=True``. An
exclusive ``fcntl.flock`` on ``out/.lock`` refuses a second batch on the same folder.

Engines: a local pool (``jobs`` parts at a time, default all cores) or a Dask cluster
(``scheduler`` = a ``distributed.Client`` or its address). Both run the same code path: one
task per part, the task runs the part in a child process with the limits and returns its
record; only the driver writes the manifest.
"""

from __future__ import annotations

import csv
import ctypes
import fcntl
import glob
import hashlib
import io
import json
import os
import resource
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._checks import GraspoptError

__all__ = ["plan_many", "part_files", "read_manifest", "options_hash", "index_html", "run_task", "PART_SUFFIXES", "BATCH_FORMAT"]

#: The file suffixes a folder or glob contributes (lower case).
PART_SUFFIXES = (".step", ".stp", ".stl", ".obj", ".ply", ".glb")

#: Version of the manifest record layout.
BATCH_FORMAT = 1

#: The options of :func:`Part.from_file` a batch takes; the rest go to :func:`graspopt.plan`.
_PART_OPTIONS = ("units", "thickness", "body", "material", "max_faces", "trust_units")

_STATUSES = ("PASS", "FAIL", "error")


def part_files(inputs) -> list[Path]:
    """The part files named by ``inputs``: files as given, folders and globs expanded.

    Parameters
    ----------
    inputs : str, os.PathLike or sequence of them
        Files (any suffix), folders (their files with a suffix of :data:`PART_SUFFIXES`,
        recursively) and glob patterns (``**`` allowed).

    Returns
    -------
    files : list of Path
        Sorted within each input, duplicates removed, in input order.

    Raises
    ------
    GraspoptError
        For an input that names nothing, or when no part file is found.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "a.stl").write_text("solid a")
    >>> _ = (folder / "notes.txt").write_text("not a part")
    >>> [p.name for p in part_files([folder])]
    ['a.stl']
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: dict[Path, None] = {}
    for given in inputs:
        path = Path(given)
        if path.is_dir():
            matches = sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in PART_SUFFIXES)
        elif path.is_file():
            matches = [path]
        else:
            matches = sorted(Path(p) for p in glob.glob(str(given), recursive=True)
                             if Path(p).is_file() and Path(p).suffix.lower() in PART_SUFFIXES)
            if not matches:
                raise GraspoptError(f"{given}: no such file or folder, and no part file matches it as a glob")
        for match in matches:
            found.setdefault(match.resolve(), None)
    if not found:
        raise GraspoptError(f"no part file ({', '.join(PART_SUFFIXES)}) in {[str(i) for i in inputs]}")
    return list(found)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def options_hash(options: dict) -> str:
    """The 16-hex-digit hash of a part's options (and the graspopt version) keying its record.

    Examples
    --------
    >>> options_hash({"units": "mm"}) == options_hash({"units": "mm"}) != options_hash({"units": "m"})
    True
    """
    from ._version import __version__

    text = json.dumps({"options": options, "graspopt": __version__}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_manifest(out) -> list[dict]:
    """Every record of ``out/manifest.jsonl``, in the order written (a torn last line skipped).

    Examples
    --------
    >>> import tempfile
    >>> read_manifest(tempfile.mkdtemp())
    []
    """
    path = Path(out) / "manifest.jsonl"
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:  # the driver was killed mid-line: that part is redone
            continue
    return records


# -- the child process ---------------------------------------------------------------------
def _write_atomic(path: Path, data) -> None:
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(temporary, "wb") as file:
        file.write(data.encode() if isinstance(data, str) else data)
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)


def _plan_part(task: dict) -> dict:
    """Plan one part in this process and write its files; the record's result fields."""
    import importlib.util

    from .meshfile import MeshWarning
    from .part import Part
    from .planner import plan

    path = Path(task["path"])
    part_options = {k: v for k, v in task["options"].items() if k in _PART_OPTIONS}
    plan_options = {k: v for k, v in task["options"].items() if k not in _PART_OPTIONS}
    n_clamps = plan_options.pop("n_clamps", None)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MeshWarning)
        part = Part.from_file(path, **part_options)
    for warning in caught:
        if "implausible" in str(warning.message):
            raise GraspoptError(f"{path.name}: {warning.message} (check the units)")
    source = {"target": str(path), "units": part_options.get("units"), "thickness": part_options.get("thickness"),
              "body": part_options.get("body", "auto"), "material": part_options.get("material", "steel")}
    with np.errstate(all="ignore"):
        result = plan(part, n_clamps, progress=False, source=source, **plan_options)
    folder = Path(task["out"]) / "parts"
    stem = folder / task["id"]
    files = {"json": f"parts/{task['id']}.json", "png": f"parts/{task['id']}.png"}
    _write_atomic(stem.with_suffix(".json"), result.to_json())
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = result.figure(part)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=80, bbox_inches="tight")
    plt.close(figure)
    _write_atomic(stem.with_suffix(".png"), buffer.getvalue())
    if importlib.util.find_spec("plotly") is not None:
        from .report import render_html, report_data

        _write_atomic(stem.with_suffix(".html"), render_html(report_data(result, part=part)))
        files["html"] = f"parts/{task['id']}.html"
    verdict = result.verdict
    stress = result.stress
    return {"status": verdict.status, "reason": "" if verdict.passed else "; ".join(verdict.reasons) or verdict.line(),
            "clamps": int(len(result.clamps)), "margin": _number(result.margin),
            "stress_mpa": None if stress is None else _number(stress.worst / 1e6),
            "sag_mm": None if stress is None else _number(stress.max_sag * 1e3),
            "plan_seconds": round(time.perf_counter() - start, 3), "files": files}


def _number(value):
    value = float(value)
    return value if np.isfinite(value) else None


def _child_main() -> int:
    """The child's entry point: a task as JSON on stdin, its result as one JSON line on stdout."""
    task = json.loads(sys.stdin.read())
    try:
        result = _plan_part(task)
    except MemoryError:
        result = {"status": "error", "reason": f"out of memory: MemoryError under a memory limit of {task.get('max_memory')} MB"}
    except Exception as error:  # noqa: BLE001 - every failure of one part is that part's error row
        result = {"status": "error", "reason": f"{type(error).__name__}: {error}"}
    sys.stdout.write("\n" + json.dumps(result) + "\n")
    sys.stdout.flush()
    return 0


def _limits(max_memory_mb):
    """preexec_fn of the child: die with the task's thread, cap the address space."""

    def apply():
        try:  # PR_SET_PDEATHSIG: the child is killed when the thread that started it dies
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
        except OSError:
            pass
        if max_memory_mb is not None:
            limit = int(max_memory_mb * 2**20)
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


def run_task(task: dict) -> dict:
    """Run one part in a child process with the task's limits; its full record (never raises).

    The task is a dict with ``path``, ``id``, ``out``, ``options``, ``timeout`` (s or None)
    and ``max_memory`` (MB or None). This is what the pool or the Dask worker runs.
    """
    start = time.perf_counter()
    command = [sys.executable, "-c", "import sys; from graspopt.batch import _child_main; sys.exit(_child_main())"]
    environment = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    try:
        finished = subprocess.run(command, input=json.dumps(task), capture_output=True, text=True,
                                  timeout=task.get("timeout"), preexec_fn=_limits(task.get("max_memory")),
                                  env=environment)
    except subprocess.TimeoutExpired:
        result = {"status": "error", "reason": f"timeout: killed after {task['timeout']:g} s"}
    else:
        lines = [line for line in finished.stdout.splitlines() if line.startswith("{")]
        if finished.returncode == 0 and lines:
            result = json.loads(lines[-1])
        else:
            code = finished.returncode
            how = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
            tail = [line for line in finished.stderr.strip().splitlines() if line.strip()][-1:]
            if task.get("max_memory") is not None:
                how += f" under a memory limit of {task['max_memory']:g} MB"
            result = {"status": "error", "reason": f"crashed: {how}" + (f": {tail[0][:300]}" if tail else "")}
    return {"format": BATCH_FORMAT, "id": task["id"], "file": task["path"], "sha256": task["sha256"],
            "options_hash": task["options_hash"], "key": task["key"], "clamps": None, "margin": None,
            "stress_mpa": None, "sag_mm": None, "files": {}, **result,
            "seconds": round(time.perf_counter() - start, 3), "host": os.uname().nodename, "finished": time.time()}


# -- the driver ----------------------------------------------------------------------------
class _Lock:
    """An exclusive ``flock`` on ``out/.lock`` held for the whole batch."""

    def __init__(self, out: Path):
        self.path = out / ".lock"
        self.file = open(self.path, "a+")
        try:
            fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.close()
            raise GraspoptError(f"{out}: another batch is writing this folder (it holds {self.path}); wait for it "
                                f"to finish or give another --out") from None
        self.file.seek(0)
        self.file.truncate()
        self.file.write(f"{os.getpid()}\n")
        self.file.flush()

    def release(self):
        fcntl.flock(self.file, fcntl.LOCK_UN)
        self.file.close()


def _units_for(path: Path, units):
    if units is None or isinstance(units, str):
        return units
    for key in (str(path), path.name):
        if key in units:
            return units[key]
    return None


class _LocalEngine:
    def __init__(self, jobs):
        from concurrent.futures import ThreadPoolExecutor

        self.pool = ThreadPoolExecutor(max_workers=jobs)  # each thread waits on its part's child process

    def submit(self, task):
        return self.pool.submit(run_task, task)

    def as_completed(self, futures):
        from concurrent.futures import as_completed

        return as_completed(futures)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class _DaskEngine:
    def __init__(self, scheduler):
        try:
            from distributed import Client
        except ImportError:
            raise GraspoptError("scheduler: a Dask cluster needs dask.distributed: "
                                "pip install graspopt[distributed]") from None
        self.own = not isinstance(scheduler, Client)
        self.client = Client(scheduler) if self.own else scheduler

    def submit(self, task):
        return self.client.submit(run_task, task, pure=False, key=f"graspopt-part-{task['key']}-{time.time_ns()}")

    def as_completed(self, futures):
        from distributed import as_completed

        for future in as_completed(futures):
            yield future

    def close(self):
        if self.own:
            self.client.close()


def _progress_bar(total, enabled):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="part", file=sys.stderr, dynamic_ncols=True, desc="graspopt batch")


def plan_many(paths, out, scheduler=None, jobs=None, timeout=None, max_memory=None, retry_failed=False,
              progress=True, units=None, **plan_options) -> list[dict]:
    """Plan every part file of ``paths`` into the folder ``out``; one record per part.

    Parameters
    ----------
    paths : str, os.PathLike or sequence of them
        Part files, folders or globs (:func:`part_files`).
    out : str or os.PathLike
        The batch folder (created): ``parts/``, ``manifest.jsonl``, ``summary.csv``,
        ``index.html``, ``.lock``.
    scheduler : distributed.Client or str, optional
        A Dask cluster (a client, or a scheduler address such as ``"tcp://host:8786"``);
        default a local pool.
    jobs : int, optional
        Parts at a time on the local pool; default all cores (``os.cpu_count()``).
    timeout : float, optional
        Seconds a part may take before its process is killed (an error row).
    max_memory : float, optional
        Address-space limit of a part's process, MB (an error row when it is hit).
    retry_failed : bool
        Plan the error rows (crash, timeout, memory, unreadable file) of earlier runs again;
        PASS and FAIL rows with the same key are always kept.
    progress : bool
        A progress bar on stderr (done, failed, remaining, rate).
    units : str or dict, optional
        The length unit of the mesh files, one for all, or ``{file name or path: unit}``
        (STEP files declare their own; files not in the dict get :meth:`graspopt.Part.from_file`'s default).
    **plan_options
        ``thickness``, ``body``, ``material``, ``max_faces``, ``trust_units`` (:meth:`graspopt.Part.from_file`),
        ``n_clamps`` and any JSON-serialisable option of :func:`graspopt.plan`.

    Returns
    -------
    records : list of dict
        One per part file, in the order of :func:`part_files`: ``status`` (PASS, FAIL or
        error), ``reason``, ``clamps``, ``margin``, ``stress_mpa``, ``sag_mm``, ``seconds``,
        ``files`` (paths relative to ``out``), ``key``, ``sha256``, ``cached`` (True when
        taken from an earlier run).

    Raises
    ------
    GraspoptError
        For inputs that name no part file, options that are not JSON-serialisable, or a
        folder another batch is writing.

    Examples
    --------
    >>> import tempfile, graspopt as go
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = go.shapes.sheet(width=0.2, n_faces=200).export(folder / "plate.stl")
    >>> records = go.plan_many(folder, folder / "batch", n_clamps=3, method="sample", m=40, stress=False,
    ...                        progress=False)
    >>> [(r["status"], r["clamps"]) for r in records]
    [('PASS', 3)]
    >>> go.plan_many(folder, folder / "batch", n_clamps=3, method="sample", m=40, stress=False,
    ...              progress=False)[0]["cached"]
    True
    """
    files = part_files(paths)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "parts").mkdir(exist_ok=True)
    try:
        json.dumps(plan_options)
    except TypeError as error:
        raise GraspoptError(f"plan_many: options must be JSON-serialisable (they key the records): {error}") from None
    lock = _Lock(out)
    try:
        return _run(files, out, scheduler, jobs, timeout, max_memory, retry_failed, progress, units, plan_options)
    finally:
        lock.release()


def _tasks(files, out, timeout, max_memory, units, plan_options):
    tasks = []
    for path in files:
        options = dict(plan_options)
        unit = _units_for(path, units)
        if unit is not None:
            options["units"] = unit
        sha, opts = _sha256(path), options_hash(options)
        tasks.append({"path": str(path), "id": f"{path.stem}-{sha[:8]}-{opts[:6]}", "out": str(out), "options": options,
                      "sha256": sha, "options_hash": opts, "key": f"{sha}:{opts}", "timeout": timeout,
                      "max_memory": max_memory})
    return tasks


def _run(files, out, scheduler, jobs, timeout, max_memory, retry_failed, progress, units, plan_options):
    tasks = _tasks(files, out, timeout, max_memory, units, plan_options)
    done = {record["key"]: record for record in read_manifest(out)}
    records: dict[str, dict] = {}
    todo = []
    for task in tasks:
        earlier = done.get(task["key"])
        if earlier is not None and (earlier["status"] != "error" or not retry_failed):
            records[task["key"]] = {**earlier, "file": task["path"], "cached": True}
        else:
            todo.append(task)
    bar = _progress_bar(len(todo), progress)
    failed = 0
    if todo:
        engine = _DaskEngine(scheduler) if scheduler is not None else _LocalEngine(jobs or os.cpu_count() or 1)
        try:
            futures = [engine.submit(task) for task in todo]
            with open(out / "manifest.jsonl", "a") as manifest:
                for future in engine.as_completed(futures):
                    record = future.result()
                    manifest.write(json.dumps(record) + "\n")
                    manifest.flush()
                    os.fsync(manifest.fileno())
                    records[record["key"]] = {**record, "cached": False}
                    failed += record["status"] == "error"
                    if bar is not None:
                        bar.set_postfix(failed=failed, remaining=bar.total - bar.n - 1, refresh=False)
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
            engine.close()
    elif bar is not None:
        bar.close()
    rows = [records[task["key"]] for task in tasks]
    _write_atomic(out / "summary.csv", _summary_csv(rows, out))
    _write_atomic(out / "index.html", index_html(rows, out))
    return rows


# -- the summary ---------------------------------------------------------------------------
_COLUMNS = ("file", "status", "reason", "clamps", "margin", "stress_mpa", "sag_mm", "seconds")


def _summary_csv(rows, out) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(_COLUMNS + ("json", "png", "html", "sha256", "options_hash"))
    for row in rows:
        files = row.get("files") or {}
        writer.writerow([Path(row["file"]).name] + [_cell(row.get(c)) for c in _COLUMNS[1:]]
                        + [files.get("json", ""), files.get("png", ""), files.get("html", ""), row["sha256"],
                           row["options_hash"]])
    return buffer.getvalue()


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return value


def _text(value) -> str:
    from .report import escape

    return escape(value)


def _attribute(value) -> str:
    from .report import escape

    return escape(value, "attribute")


_INDEX_SCRIPT = """
const table = document.getElementById('parts'), body = table.tBodies[0];
document.querySelectorAll('#parts th').forEach((th, column) => th.addEventListener('click', () => {
  const ascending = th.dataset.order !== 'asc';
  document.querySelectorAll('#parts th').forEach(h => delete h.dataset.order);
  th.dataset.order = ascending ? 'asc' : 'desc';
  const numeric = th.dataset.type === 'number';
  const key = row => {
    const text = row.cells[column].dataset.value ?? row.cells[column].textContent;
    return numeric ? (text === '' ? -Infinity : parseFloat(text)) : text.toLowerCase();
  };
  const rows = Array.from(body.rows).sort((a, b) => {
    const x = key(a), y = key(b);
    const order = numeric ? (x === y ? 0 : (x < y ? -1 : 1)) : x.localeCompare(y);
    return ascending ? order : -order;
  });
  rows.forEach(row => body.appendChild(row));
}));
document.getElementById('filter').addEventListener('input', event => {
  const words = event.target.value.toLowerCase();
  Array.from(body.rows).forEach(row => { row.hidden = !row.textContent.toLowerCase().includes(words); });
});
"""

_INDEX_STYLE = """
body{font-family:sans-serif;margin:1.5em} table{border-collapse:collapse} th,td{border:1px solid #ccc;padding:4px 8px}
th{cursor:pointer;background:#eee} th[data-order=asc]::after{content:' \\25B2'} th[data-order=desc]::after{content:' \\25BC'}
td.PASS{color:#070;font-weight:bold} td.FAIL{color:#b00;font-weight:bold} td.error{color:#850;font-weight:bold}
img{max-width:160px;max-height:120px} td.reason{max-width:40em;font-size:90%}
"""


def index_html(rows, out) -> str:
    """The batch's index page: one row per part, sortable (click a header) and filterable.

    Parameters
    ----------
    rows : list of dict
        Records of :func:`plan_many`.
    out : Path
        The batch folder (links are relative to it).

    Examples
    --------
    >>> page = index_html([{"file": "a<b>.stl", "status": "error", "reason": "bad", "files": {}}], Path("."))
    >>> "a&lt;b&gt;.stl" in page and "<script>" in page
    True
    """
    counts = {status: sum(row.get("status") == status for row in rows) for status in _STATUSES}
    lines = ["<!DOCTYPE html>", '<html><head><meta charset="utf-8"><title>graspopt batch</title>',
             f"<style>{_INDEX_STYLE}</style></head><body>", "<h1>graspopt batch</h1>",
             "<p>" + ", ".join(f"{_text(k)}: {v}" for k, v in counts.items()) + f", all: {len(rows)}</p>",
             '<p><input id="filter" placeholder="filter rows" size="40"></p>',
             '<table id="parts"><thead><tr>' + "".join(
                 f'<th data-type="{kind}">{heading}</th>' for heading, kind in (
                     ("figure", "text"), ("file", "text"), ("status", "text"), ("reason", "text"), ("clamps", "number"),
                     ("margin", "number"), ("stress MPa", "number"), ("sag mm", "number"), ("time s", "number")))
             + "</tr></thead><tbody>"]
    for row in rows:
        files = row.get("files") or {}
        name = Path(row["file"]).name
        figure = (f'<a href="{_attribute(files.get("html", files["png"]))}"><img src="{_attribute(files["png"])}" '
                  f'alt="{_attribute(name)}" loading="lazy"></a>') if "png" in files else ""
        link = f'<a href="{_attribute(files["json"])}">{_text(name)}</a>' if "json" in files else _text(name)
        status = row.get("status", "")
        cells = ['<td data-value="">' + figure + "</td>", f'<td data-value="{_attribute(name)}">{link}</td>',
                 f'<td class="{_attribute(status)}">{_text(status)}</td>',
                 f'<td class="reason">{_text(row.get("reason") or "")}</td>']
        for column in ("clamps", "margin", "stress_mpa", "sag_mm", "seconds"):
            value = row.get(column)
            cells.append(f'<td data-value="{"" if value is None else _attribute(value)}">{_text(_cell(value))}</td>')
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines += ["</tbody></table>", f"<script>{_INDEX_SCRIPT}</script>", "</body></html>"]
    return "\n".join(lines) + "\n"
