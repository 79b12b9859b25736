"""How long a 5,000-face plan report takes to open in headless Chromium: the page before issue 19 and now.

    python examples/benchmark_report.py [--faces 5000] [--repeat 3] [--baseline ceb32df] [--keep DIR]

Plans a generated sheet (``graspopt.shapes.sheet``, about 5,000 faces, four clamps, the stress
analysis on: six load cases of von Mises stress and sag), builds its report data once and
renders it with two page modules: this checkout's ``graspopt.report.page`` and the one of the
``--baseline`` commit (default: the last commit before issue 19's changes, read with ``git
show``; the report data is the same). Each page is opened ``--repeat`` times, alternating,
each time in a new headless Chromium (Debian's /usr/bin/chromium, playwright, networking off),
timed as ``report_screenshot.py`` does: from ``goto`` of the file URL until
``body[data-rendered='1']`` (set once ``Plotly.newPlot`` has resolved). Prints the size of
both pages, the min and median open time of each, their ratio and the machine's load average
(the machine is shared: compare the two pages of one run, not runs of different days).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import graspopt as go
from graspopt.report import render_html, report_data
from report_screenshot import CHROMIUM, FLAGS

REPOSITORY = Path(__file__).resolve().parent.parent

#: The last commit whose report page inlined plotly's full bundle (before issue 19).
BASELINE = "ceb32df"


def baseline_renderer(revision):
    """``render_html`` of ``graspopt/report/page.py`` at ``revision`` (imported against this checkout's data)."""
    source = subprocess.run(["git", "-C", str(REPOSITORY), "show", f"{revision}:graspopt/report/page.py"],
                            capture_output=True, text=True, check=True).stdout
    module = types.ModuleType("graspopt.report._page_baseline")
    module.__package__ = "graspopt.report"
    exec(compile(source, f"{revision}:graspopt/report/page.py", "exec"), module.__dict__)
    return module.render_html


def open_seconds(playwright, html):
    """Seconds from goto to ``body[data-rendered='1']`` in a new headless Chromium, networking off."""
    browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
    try:
        page = browser.new_context(offline=True, viewport={"width": 1400, "height": 1000}).new_page()
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        start = time.perf_counter()
        page.goto(Path(html).resolve().as_uri())
        page.wait_for_selector("body[data-rendered='1']", timeout=60_000)
        seconds = time.perf_counter() - start
        if errors:
            raise RuntimeError(f"{html}: {errors}")
    finally:
        browser.close()
    return seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, default=5000, help="faces of the generated sheet (default 5000)")
    parser.add_argument("--repeat", type=int, default=3, help="openings of each page (default 3)")
    parser.add_argument("--baseline", default=BASELINE, help=f"commit of the old page (default {BASELINE})")
    parser.add_argument("--keep", type=Path, default=None, help="write the two pages to this folder (default a temporary one)")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    part = go.Part(go.shapes.sheet(n_faces=args.faces), thickness=0.002, name=f"sheet-{args.faces}")
    plan = go.plan(part, n_clamps=4, method="sample", m=20, seed=0)
    data = report_data(plan, part=part)
    out = args.keep or Path(tempfile.mkdtemp(prefix="graspopt-report-benchmark-"))
    out.mkdir(parents=True, exist_ok=True)
    pages = {f"old ({args.baseline})": out / "old.html", "new": out / "new.html"}
    pages[f"old ({args.baseline})"].write_text(baseline_renderer(args.baseline)(data), encoding="utf-8")
    pages["new"].write_text(render_html(data), encoding="utf-8")
    print(f"{len(part.mesh.faces)}-face part, {len(data['cases'])} load cases, {plan.grasp.n_contacts} clamps; "
          f"pages in {out}")

    times = {name: [] for name in pages}
    load_before = os.getloadavg()
    with sync_playwright() as playwright:
        for _ in range(args.repeat):
            for name, html in pages.items():  # alternating: both pages see the same load
                times[name].append(open_seconds(playwright, html))
    load_after = os.getloadavg()

    print(f"{'page':16s} {'size':>8s} {'min':>7s} {'median':>7s}  all [s]")
    for name, html in pages.items():
        print(f"{name:16s} {html.stat().st_size / 1e6:6.2f} MB {min(times[name]):6.2f}s {statistics.median(times[name]):6.2f}s  "
              + " ".join(f"{t:.2f}" for t in times[name]))
    old, new = (times[name] for name in pages)
    print(f"new / old: {min(new) / min(old):.2f} (min), {statistics.median(new) / statistics.median(old):.2f} (median); "
          f"load average {load_before[0]:.1f} -> {load_after[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    sys.exit(main())
