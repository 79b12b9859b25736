"""Plan every file of the public real-part corpus with the command line's defaults.

The corpus is ``benchmarks/realparts/``: real CAD exports (STEP, STL, OBJ, PLY, GLB) from public
repositories, listed with their sources, licences and units in ``benchmarks/realparts/MANIFEST.toml``.
They are a sample of what users bring: nothing in graspopt may special-case a file, a repository
or an exporter.

"The command line's defaults" means: ``graspopt plan FILE --out PLAN.json``, run as a new process
per file, with no planning option at all, except ``--units`` for a mesh file whose manifest units
are not metres (the command line's default unit); a STEP file declares its own units, so it never
gets ``--units``. ``--out`` only writes the plan JSON (for the thickness found and the stage
timings); it changes nothing in the plan.

Per file it records the faces and bodies of the file (read here, independently of graspopt:
triangles and connected pieces of a mesh; B-rep faces and solids of a STEP file), the thickness
and faces graspopt kept (from the plan JSON), the result (PASS; FAIL with the verdict's reason;
refused with the first line of the message; crash: a traceback or a signal; timeout), the exit
code, the wall and CPU time, the plan's own stage timings when its JSON has ``timings``, and the
peak memory (``ru_maxrss`` of the child process, from ``os.wait4``). A file that runs past
``--timeout`` seconds is killed and recorded as a timeout, so one runaway file cannot stop the run.

Results are appended to ``docs/results/realparts.jsonl`` as each file finishes (an interrupted run
resumes: files already recorded for the same graspopt commit and file hash are not run again;
``--fresh`` runs all), and ``docs/results/realparts.md`` is rendered from them with the totals at
the top.

Run: ``nice -n 10 python examples/benchmark_realparts.py [--jobs 2] [--timeout 120] [--quick]``
(``--quick``: every eighth file of the manifest, written to a temporary folder unless ``--out``).
Times depend on the machine's load: run on an idle machine for numbers to compare.
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures
import hashlib
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CORPUS = REPO / "benchmarks" / "realparts"
RESULTS_DIR = REPO / "docs" / "results"
STEP_SUFFIXES = (".step", ".stp")
#: The command line, run from this checkout (not whatever graspopt is installed).
CLI = [sys.executable, "-c", "import sys; from graspopt.cli import main; sys.exit(main())"]


def load_manifest(corpus=CORPUS):
    """The manifest's parts, each a dict with its ``file`` path resolved under ``files/``."""
    with open(corpus / "MANIFEST.toml", "rb") as handle:
        parts = tomllib.load(handle)["part"]
    for part in parts:
        part["path_on_disk"] = corpus / "files" / part["file"]
    return parts


def file_counts(path):
    """(faces, bodies) of a file read without graspopt: triangles and connected pieces of a
    mesh (vertices merged, as an exporter's shared corners), B-rep faces and solids of a STEP."""
    if path.suffix.lower() in STEP_SUFFIXES:
        text = path.read_text(errors="replace")
        solids = len(re.findall(r"\b(?:MANIFOLD_SOLID_BREP|BREP_WITH_VOIDS)\s*\(", text))
        shells = len(re.findall(r"\bSHELL_BASED_SURFACE_MODEL\s*\(", text))
        return len(re.findall(r"\bADVANCED_FACE\s*\(", text)), solids + shells
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    return int(len(mesh.faces)), int(mesh.body_count)


def command(part, plan_json):
    """The command line of one file: no option but ``--units`` where the file needs it."""
    args = [*CLI, "plan", str(part["path_on_disk"]), "--out", str(plan_json)]
    if part["path_on_disk"].suffix.lower() not in STEP_SUFFIXES and part["units"] != "m":
        args += ["--units", part["units"]]
    return args


def _first_line(text):
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("warning"):
            return line
    return ""


def classify(returncode, stdout, stderr, timed_out):
    """(result, reason): PASS, FAIL (the verdict's reason), refused (the message's first line),
    crash (a traceback or a signal) or timeout."""
    if timed_out:
        return "timeout", "killed after the time limit"
    if "Traceback (most recent call last)" in stderr or returncode < 0 or returncode not in (0, 1, 2):
        lines = [line for line in stderr.strip().splitlines() if line.strip()]
        if returncode < 0:
            return "crash", f"signal {signal.Signals(-returncode).name}"
        return "crash", lines[-1] if lines else f"exit {returncode}"
    if returncode == 0:
        return "PASS", next((line for line in stdout.splitlines() if line.startswith("PASS")), "")
    if returncode == 1:
        verdicts = [line for line in stdout.splitlines() if line.startswith("FAIL")]
        return "FAIL", verdicts[-1] if verdicts else _first_line(stderr)
    errors = [line for line in stderr.splitlines() if re.match(r"(?:graspopt[\w ]*: )?error:", line)]
    return "refused", errors[0] if errors else _first_line(stderr)


def run_one(part, timeout, commit):
    """Plan one file in a new process; its record."""
    path = part["path_on_disk"]
    faces, bodies = file_counts(path)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
               MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(prefix="graspopt-realparts-") as work:
        plan_json = Path(work) / "plan.json"
        args = command(part, plan_json)
        out_path, err_path = Path(work) / "stdout", Path(work) / "stderr"
        with open(out_path, "w") as out, open(err_path, "w") as err:
            start = time.perf_counter()
            process = subprocess.Popen(args, cwd=work, env=env, stdout=out, stderr=err, start_new_session=True)
            timed_out = False
            while True:
                pid, status, usage = os.wait4(process.pid, os.WNOHANG)
                if pid:
                    break
                if time.perf_counter() - start > timeout:
                    timed_out = True
                    os.killpg(process.pid, signal.SIGKILL)
                    pid, status, usage = os.wait4(process.pid, 0)
                    break
                time.sleep(0.05)
            wall = time.perf_counter() - start
        returncode = os.waitstatus_to_exitcode(status)
        process.returncode = returncode  # reaped by os.wait4 above
        stdout, stderr = out_path.read_text(errors="replace"), err_path.read_text(errors="replace")
        plan = json.loads(plan_json.read_text()) if plan_json.is_file() else None
    result, reason = classify(returncode, stdout, stderr, timed_out)
    record = {
        "file": part["file"], "format": part["format"], "kind": part["kind"], "sheet": part["sheet"],
        "repository": part["repository"], "units": part["units"], "sha256": part["sha256"], "commit": commit,
        "command": " ".join(["graspopt", *args[len(CLI):]]).replace(str(path), part["file"])
        .replace(str(plan_json), "plan.json"),
        "file_faces": faces, "file_bodies": bodies, "result": result, "reason": reason,
        "exit_code": returncode, "wall_s": round(wall, 3),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 3), "peak_mb": round(usage.ru_maxrss / 1024, 1),
        "stderr_tail": stderr.strip().splitlines()[-3:] if result in ("crash", "refused", "timeout") else [],
    }
    if plan is not None:
        planned_part = plan.get("part_summary") or plan.get("part") or {}
        record["thickness_mm"] = _mm(planned_part.get("thickness"), plan)
        record["planned_faces"] = planned_part.get("faces")
        timings = plan.get("timings")
        if isinstance(timings, dict):
            record["timings_s"] = {stage: round(float(seconds), 3) for stage, seconds in timings.items()
                                   if isinstance(seconds, (int, float))}
    return record


def _mm(thickness, plan):
    """A plan's thickness in mm (plans are in SI metres)."""
    return None if thickness is None else round(1000 * float(thickness), 3)


def git_commit():
    """The version of graspopt measured: the git tree of the package folder (unchanged by commits
    that touch only docs, examples or the corpus), ``+dirty`` with uncommitted changes in it."""
    try:
        done = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD:graspopt"], capture_output=True,
                              text=True)
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "graspopt"], capture_output=True,
                               text=True).stdout.strip()
        return done.stdout.strip() + ("+dirty" if dirty else "") if done.returncode == 0 else "unknown"
    except OSError:
        return "unknown"


def read_records(path):
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _seconds(value):
    return "" if value is None else f"{value:.1f}"


def category(record):
    """A short name of why a file did not PASS: the reason with numbers and names taken out."""
    text = record["reason"]
    if " -- " in text:  # a FAIL verdict: what failed comes after the margins
        text = text.split(" -- ", 1)[1]
    text = re.sub(r"^(?:graspopt \w+: )?error:\s*", "", text)
    text = re.sub(r"\S*\.(?:stl|step|stp|obj|ply|glb)\b:?", "FILE", text, flags=re.IGNORECASE)
    text = re.sub(r"[-+]?\d[\d.,e+-]*", "#", text)
    text = re.sub(r"\(.*?\)", "", text)
    return " ".join(text.split())[:110]


def render(records, parts, path, timeout, commit):
    """``realparts.md``: the totals, the reasons by category, then one row per file."""
    order = {part["file"]: index for index, part in enumerate(parts)}
    records = sorted(records, key=lambda record: order.get(record["file"], len(order)))
    counts = collections.Counter(record["result"] for record in records)
    walls = [record["wall_s"] for record in records]
    memory = [record["peak_mb"] for record in records]
    sheet = [record for record in records if record["sheet"]]
    lines = [
        "# Real parts: the public corpus planned with the command line's defaults",
        "",
        f"{len(records)} files of `benchmarks/realparts/` (see its `MANIFEST.toml` for sources, licences and units),",
        "each planned by `graspopt plan FILE` in a new process with no option but `--units` for a mesh",
        "file not in metres (STEP files declare their own units), a time limit of "
        f"{timeout:g} s a file; graspopt package tree `{commit}` (`git rev-parse HEAD:graspopt`).",
        "Made by `nice -n 10 python examples/benchmark_realparts.py`; times are of a machine shared with",
        "other work at the time, so compare them only with a run on the same machine and load.",
        "",
        "## Totals",
        "",
        "| result | files | sheet-metal parts | borderline parts |",
        "|---|---:|---:|---:|",
    ]
    for result in ("PASS", "FAIL", "refused", "crash", "timeout"):
        in_sheet = sum(record["result"] == result for record in sheet)
        lines.append(f"| {result} | {counts.get(result, 0)} | {in_sheet} | {counts.get(result, 0) - in_sheet} |")
    lines += [
        f"| all | {len(records)} | {len(sheet)} | {len(records) - len(sheet)} |",
        "",
        f"- wall time a file: median {statistics.median(walls):.1f} s, max {max(walls):.1f} s"
        if walls else "- no file was run",
        f"- CPU time a file: median {statistics.median(r['cpu_s'] for r in records):.1f} s,"
        f" max {max(r['cpu_s'] for r in records):.1f} s" if records else "",
        f"- peak memory a file: median {statistics.median(memory):.0f} MB, max {max(memory):.0f} MB" if memory else "",
        "",
        "Borderline parts (`sheet = false` in the manifest) are thick machined or moulded parts, solid",
        "blocks and frames that users also bring: they should be refused or FAIL for a physical reason.",
        "",
        "## Why files did not PASS",
        "",
        "| result | reason (numbers and file names left out) | files | example |",
        "|---|---|---:|---|",
    ]
    groups = collections.defaultdict(list)
    for record in records:
        if record["result"] != "PASS":
            groups[(record["result"], category(record))].append(record["file"])
    for (result, reason), files in sorted(groups.items(), key=lambda item: (-len(item[1]), item[0])):
        lines.append(f"| {result} | {_cell(reason)} | {len(files)} | `{files[0]}` |")
    lines += [
        "",
        "## Every file",
        "",
        "faces and bodies are those of the file (triangles and connected pieces of a mesh, B-rep faces and",
        "solids of a STEP); thickness is the one graspopt found (from the plan JSON, when one was written);",
        "stages are the plan's own timings in seconds.",
        "",
        "| file | kind | units | faces | bodies | thickness mm | result | exit | wall s | CPU s | MB | stages s | reason |",
        "|---|---|---|---:|---:|---:|---|---:|---:|---:|---:|---|---|",
    ]
    for record in records:
        stages = ", ".join(f"{stage} {seconds:.1f}" for stage, seconds in record.get("timings_s", {}).items())
        kind = record["kind"] + ("" if record["sheet"] else " (borderline)")
        thickness = record.get("thickness_mm")
        lines.append(
            f"| `{record['file']}` | {kind} | {record['units']} | {record['file_faces']} | {record['file_bodies']} "
            f"| {'' if thickness is None else f'{thickness:.3g}'} | {record['result']} | {record['exit_code']} "
            f"| {_seconds(record['wall_s'])} | {_seconds(record['cpu_s'])} | {record['peak_mb']:.0f} | {stages} "
            f"| {_cell(record['reason'])} |")
    path.write_text("\n".join(lines) + "\n")


def _cell(text):
    return text.replace("|", "\\|").replace("\n", " ")[:300]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="every eighth file of the manifest")
    parser.add_argument("--only", nargs="+", metavar="FILE", help="just these files of the manifest")
    parser.add_argument("--jobs", type=int, default=1, help="files planned at once (default 1)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds a file before it is killed (default 120)")
    parser.add_argument("--out", type=Path, help="directory of realparts.jsonl and realparts.md "
                                                 "(default docs/results; a temporary folder with --quick)")
    parser.add_argument("--fresh", action="store_true", help="run every file again, ignoring recorded results")
    parser.add_argument("--render", action="store_true", help="only render realparts.md from the recorded results")
    args = parser.parse_args(argv)
    if args.jobs < 1 or args.timeout <= 0:
        parser.error("--jobs must be at least 1 and --timeout positive")
    out = args.out or (Path(tempfile.mkdtemp(prefix="graspopt-realparts-")) if args.quick else RESULTS_DIR)
    out.mkdir(parents=True, exist_ok=True)
    parts = load_manifest()
    for part in parts:
        digest = hashlib.sha256(part["path_on_disk"].read_bytes()).hexdigest()
        if digest != part["sha256"]:
            raise SystemExit(f"{part['file']}: its sha256 is not the manifest's: the corpus keeps files as exported")
    chosen = parts[::8] if args.quick else parts
    if args.only:
        unknown = set(args.only) - {part["file"] for part in parts}
        if unknown:
            parser.error(f"not in the manifest: {', '.join(sorted(unknown))}")
        chosen = [part for part in parts if part["file"] in args.only]
    commit = git_commit()
    jsonl = out / "realparts.jsonl"
    if args.render:
        records = read_records(jsonl)
        commits = sorted({record["commit"] for record in records})
        render(records, parts, out / "realparts.md", args.timeout, ", ".join(commits) or commit)
        print(f"wrote {out / 'realparts.md'} from {len(records)} recorded files")
        return
    records = [] if args.fresh else read_records(jsonl)
    done = {(record["file"], record["sha256"]) for record in records if record["commit"] == commit}
    records = [record for record in records if (record["file"], record["sha256"]) in done
               or record["file"] not in {part["file"] for part in chosen}]
    todo = [part for part in chosen if (part["file"], part["sha256"]) not in done]
    jsonl.write_text("".join(json.dumps(record) + "\n" for record in records))
    print(f"{len(todo)} of {len(chosen)} files to plan ({len(chosen) - len(todo)} recorded already), "
          f"{args.jobs} at once, {args.timeout:g} s each at most; results in {out}")
    lock = threading.Lock()
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run_one, part, args.timeout, commit): part for part in todo}
        for future in concurrent.futures.as_completed(futures):
            record = future.result()
            with lock:
                records.append(record)
                with open(jsonl, "a") as handle:
                    handle.write(json.dumps(record) + "\n")
                print(f"{record['result']:8s} {record['wall_s']:6.1f} s {record['peak_mb']:6.0f} MB  {record['file']}: "
                      f"{record['reason'][:120]}", flush=True)
    chosen_files = {part["file"] for part in chosen}
    render([record for record in records if record["file"] in chosen_files], parts, out / "realparts.md",
           args.timeout, commit)
    print(f"wrote {out / 'realparts.md'}")


if __name__ == "__main__":
    main()
