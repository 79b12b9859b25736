"""graspopt.batch: a catalogue of parts, each planned in its own process, resumable, with an index page."""

import collections
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import graspopt as go
from graspopt.batch import _Lock, part_files, plan_many, read_manifest
from graspopt.cli import main

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "benchmarks" / "realparts" / "files" / "bracket_horizontal_small_m.stl"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Quick plans: sampling, no FEM; a 50 N clamp rating holds a 0.2 m plate, not a 1 m one (16 kg).
OPTIONS = {"n_clamps": 3, "method": "sample", "m": 40, "stress": False, "max_force": 50.0}


def _parts(folder):
    folder.mkdir(parents=True, exist_ok=True)
    go.shapes.sheet(width=0.2, n_faces=200).export(folder / "plate_small.stl")
    go.shapes.sheet(width=1.0, n_faces=200).export(folder / "plate_big.stl")  # FAILs: 50 N cannot hold it
    (folder / "broken.stl").write_text("solid nonsense\nfacet garbage\n")
    (folder / "notes.txt").write_text("not a part")
    return folder


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    folder = _parts(tmp_path_factory.mktemp("parts"))
    shutil.copy(BUNDLED, folder / BUNDLED.name)
    out = tmp_path_factory.mktemp("batch")
    records = plan_many(folder, out, jobs=2, progress=False, **OPTIONS)
    return folder, out, records


def test_every_part_has_a_row_the_broken_one_an_error(batch):
    folder, out, records = batch
    by_name = {Path(r["file"]).name: r for r in records}
    assert sorted(by_name) == ["bracket_horizontal_small_m.stl", "broken.stl", "plate_big.stl", "plate_small.stl"]
    assert by_name["broken.stl"]["status"] == "error" and "broken.stl" in by_name["broken.stl"]["reason"]
    assert by_name["plate_big.stl"]["status"] == "FAIL" and "max_force" in by_name["plate_big.stl"]["reason"]
    assert by_name["plate_small.stl"]["status"] == "PASS" and by_name["plate_small.stl"]["clamps"] == 3
    assert by_name["plate_small.stl"]["margin"] >= 2.0 * (1 - 1e-6)
    for name in ("plate_small.stl", "plate_big.stl", "bracket_horizontal_small_m.stl"):
        files = by_name[name]["files"]
        written = go.Plan.from_json(out / files["json"])  # the per-part JSON is a plan
        assert written.verdict.status == by_name[name]["status"]
        assert (out / files["png"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        if "html" in files:
            assert (out / files["html"]).read_text().lstrip().lower().startswith("<!doctype html")
    lines = (out / "summary.csv").read_text().splitlines()
    assert len(lines) == 1 + 4 and lines[0].startswith("file,status,reason,clamps,margin,stress_mpa,sag_mm")
    assert len(read_manifest(out)) == 4
    assert not any(r["cached"] for r in records)


def test_rerun_skips_what_is_done_and_recomputes_what_changed(batch, tmp_path):
    folder, out, records = batch
    again = plan_many(folder, out, progress=False, **OPTIONS)
    assert all(r["cached"] for r in again)
    assert [r["status"] for r in again] == [r["status"] for r in records]
    assert len(read_manifest(out)) == 4  # nothing planned twice
    # changed options: every part is planned again (into a copy, to leave the fixture alone)
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    small = folder / "plate_small.stl"
    changed = plan_many([small, folder / "broken.stl"], copy, progress=False, **{**OPTIONS, "seed": 1})
    assert [r["cached"] for r in changed] == [False, False]
    # a changed file: only that one is planned again; errors only with retry_failed
    edited = tmp_path / "edited"
    shutil.copytree(folder, edited)
    (edited / "broken.stl").write_text("solid still nonsense\n")
    (edited / "plate_big.stl").unlink()
    (edited / BUNDLED.name).unlink()
    rows = plan_many(edited, copy, progress=False, **OPTIONS)
    assert {Path(r["file"]).name: r["cached"] for r in rows} == {"broken.stl": False, "plate_small.stl": True}
    assert plan_many(edited / "broken.stl", copy, progress=False, **OPTIONS)[0]["cached"] is True
    retried = plan_many(edited / "broken.stl", copy, progress=False, retry_failed=True, **OPTIONS)
    assert retried[0]["cached"] is False and retried[0]["status"] == "error"


def test_local_cluster_gives_the_local_pool_results(batch, tmp_path):
    distributed = pytest.importorskip("distributed")
    folder, out, records = batch
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        # the address, as --scheduler passes it: plan_many opens (and closes) its own client
        on_dask = plan_many(folder, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False, **OPTIONS)
    fields = ("file", "key", "status", "reason", "clamps", "margin", "stress_mpa", "sag_mm")
    assert [[r[f] for f in fields] for r in on_dask] == [[r[f] for f in fields] for r in records]
    assert {Path(r["files"]["json"]).name for r in on_dask if r["files"]} == \
        {Path(r["files"]["json"]).name for r in records if r["files"]}


def test_a_second_batch_on_the_same_folder_is_refused(tmp_path):
    _parts(tmp_path / "parts")
    (tmp_path / "out").mkdir()
    lock = _Lock(tmp_path / "out")  # as a running batch holds it
    try:
        with pytest.raises(go.GraspoptError, match="another batch is writing"):
            plan_many(tmp_path / "parts", tmp_path / "out", progress=False, **OPTIONS)
    finally:
        lock.release()


def test_timeout_and_memory_limit_are_error_rows_and_the_batch_goes_on(tmp_path):
    folder = _parts(tmp_path / "parts")
    timed = plan_many(folder / "plate_small.stl", tmp_path / "t", timeout=1.0, progress=False, **OPTIONS)
    assert timed[0]["status"] == "error" and timed[0]["reason"] == "timeout: killed after 1 s"
    starved = plan_many([folder / "plate_small.stl", folder / "broken.stl"], tmp_path / "m", max_memory=64,
                        progress=False, **OPTIONS)
    assert [r["status"] for r in starved] == ["error", "error"]
    assert all("memory limit of 64 MB" in r["reason"] for r in starved)


def test_resume_after_kill_9_of_the_driver_loses_no_part_and_plans_none_twice(tmp_path):
    folder = tmp_path / "parts"
    folder.mkdir()
    for index in range(3):  # unreadable files: each a full child process, quick to plan
        (folder / f"broken_{index}.stl").write_text(f"solid nonsense {index}\n")
    go.shapes.sheet(width=0.2, n_faces=200).export(folder / "plate_small.stl")
    out = tmp_path / "out"
    script = (f"import graspopt as go; go.plan_many({str(folder)!r}, {str(out)!r}, jobs=1, progress=False, "
              f"**{OPTIONS!r})")
    driver = subprocess.Popen([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 300
    while len(read_manifest(out)) < 1 and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert driver.poll() is None, "the driver ended before it could be killed"
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    before = collections.Counter(r["key"] for r in read_manifest(out))
    assert 1 <= sum(before.values()) < 4
    records = plan_many(folder, out, jobs=1, progress=False, **OPTIONS)  # the lock died with the driver
    counts = collections.Counter(r["key"] for r in read_manifest(out))
    assert sorted(Path(r["file"]).name for r in records) == ["broken_0.stl", "broken_1.stl", "broken_2.stl",
                                                               "plate_small.stl"]
    assert set(counts) == {r["key"] for r in records} and set(counts.values()) == {1}
    assert sum(r["cached"] for r in records) == sum(before.values())


def test_cli_batch_reads_the_same_records(batch, capsys):
    folder, out, records = batch
    code = main(["batch", str(folder), "--out", str(out), "--clamps", "3", "--method", "sample", "--m", "40",
                 "--no-stress", "--max-force", "50", "--quiet"])
    assert code == 1  # a FAIL and an error in the catalogue
    assert len(read_manifest(out)) == 4  # the same options' key: nothing planned again
    assert main(["batch", str(folder / "nothing*.stl"), "--out", str(out)]) == 2
    assert "no part file matches" in capsys.readouterr().err


def test_part_files_expands_folders_and_globs(tmp_path):
    folder = _parts(tmp_path / "parts")
    assert [p.name for p in part_files(folder)] == ["broken.stl", "plate_big.stl", "plate_small.stl"]
    assert [p.name for p in part_files([str(folder / "plate_*.stl"), folder / "plate_big.stl"])] == \
        ["plate_big.stl", "plate_small.stl"]
    with pytest.raises(go.GraspoptError, match="no such file"):
        part_files(tmp_path / "missing")


def test_index_page_in_a_real_browser(batch):
    """Headless Chromium, offline: no console errors, a header click sorts, the thumbnails load."""
    assert Path(CHROMIUM).exists(), "chromium is missing: apt-get install -y chromium"
    from playwright.sync_api import sync_playwright

    folder, out, records = batch
    messages = []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True)
        try:
            page = browser.new_context(offline=True).new_page()
            page.on("console", lambda message: messages.append((message.type, message.text)))
            page.on("pageerror", lambda error: messages.append(("pageerror", str(error))))
            page.goto((out / "index.html").as_uri())
            page.wait_for_load_state("load")
            column = "#parts tbody tr td:nth-child(2)"
            page.click("#parts th:nth-child(2)")  # file, ascending
            names = page.locator(column).all_inner_texts()
            assert names == sorted(names, key=str.lower) and len(names) == 4
            page.click("#parts th:nth-child(2)")  # descending
            assert page.locator(column).all_inner_texts() == names[::-1]
            page.click("#parts th:nth-child(6)")  # margin, numbers ascending, blanks first
            margins = [float(t) for t in page.locator("#parts tbody tr td:nth-child(6)").all_inner_texts() if t]
            assert margins == sorted(margins) and len(margins) == 3
            widths = page.eval_on_selector_all("#parts img", "images => images.map(i => i.naturalWidth)")
            assert len(widths) == 3 and all(w > 0 for w in widths)
            page.fill("#filter", "plate_big")
            visible = page.eval_on_selector_all("#parts tbody tr", "rows => rows.filter(r => !r.hidden).length")
            assert visible == 1
            page.fill("#filter", "")
            page.screenshot(path=str(out / "screenshot.png"), full_page=True)
        finally:
            browser.close()
    assert not [m for m in messages if m[0] in ("error", "pageerror")], messages


def test_index_page_escapes_every_string():
    from graspopt.batch import index_html

    hostile = '"><script>alert(1)</script><b x=\''
    page = index_html([{"file": f"/tmp/{hostile}.stl", "status": "error", "reason": hostile, "clamps": None,
                        "files": {"png": f"parts/{hostile}.png", "json": f"parts/{hostile}.json"}}], Path("."))
    assert "<script>alert" not in page and page.count("<script>") == 1
    assert "<b x=" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert page.count("<img ") == 1 and page.count("<a ") == 2  # no tag of the file name's
