"""The report of the tutorial: plan the bundled Z-bracket, write its HTML report, screenshot it.

    python examples/report_screenshot.py [--out docs/_static]

Writes ``report_bracket.html`` (the download of docs/tutorials/report.md), ``report_bracket.png``
(the matplotlib figure of the same plan, numbered and labelled as the report) and
``report.png``, a screenshot of the page taken by headless Chromium (Debian's /usr/bin/chromium,
driven by playwright, networking off). Prints the page's size and the time it took to open.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import graspopt as go
from graspopt.report import write_report

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def screenshot(html, png, width=1400, height=1000):
    """Open ``html`` offline in headless Chromium, wait for the 3D view, save a screenshot; returns seconds."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        try:
            page = browser.new_context(offline=True, viewport={"width": width, "height": height}).new_page()
            start = time.perf_counter()
            page.goto(Path(html).resolve().as_uri())
            page.wait_for_selector("body[data-rendered='1']", timeout=60_000)
            seconds = time.perf_counter() - start
            page.wait_for_timeout(300)
            page.screenshot(path=str(png), full_page=True)
        finally:
            browser.close()
    return seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "docs" / "_static"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    problem = go.load_problem("bracket")
    plan = go.plan(problem)  # with the stress analysis when scikit-fem is installed
    print(plan.summary())
    html = write_report(out / "report_bracket.html", plan, part=problem.part)
    plan.figure(problem.part, path=out / "report_bracket.png")
    seconds = screenshot(html, out / "report.png")
    print(f"{html}: {html.stat().st_size / 1e6:.2f} MB, opened in {seconds:.2f} s")


if __name__ == "__main__":
    main()
