"""Tests of graspopt.report: the data of the HTML plan report, the page, and the page in a real browser."""

import copy
import dataclasses
import io
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from graspopt.cli import main
from graspopt.constraints import Feasibility, Violation
from graspopt.plans import LayoutSummary, StressFields, StressSummary, TradeoffPoint
from graspopt.report import (PLOTLY_JS_VERSION, REPORT_FORMAT, case_names, escape, plotly_js, render_html, report_data,
                             write_report)

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def sheet_plan(faces=509, n_clamps=3):
    part = go.Part(go.shapes.sheet(n_faces=faces), thickness=0.002, name="sheet")
    return go.plan(part, n_clamps=n_clamps, method="sample", m=20, stress=False), part


@pytest.fixture(scope="module")
def planned():
    return sheet_plan()


def synthetic_stress(plan, part, seed=0):
    """A plan with a stress summary and the per-face / per-vertex fields of six load cases."""
    rng = np.random.default_rng(seed)
    von_mises = rng.uniform(1e5, 5e6, (6, len(part.mesh.faces))).astype(np.float32)
    sag = rng.uniform(0, 1e-4, (6, len(part.mesh.vertices))).astype(np.float32)
    fields = StressFields(tuple(case_names(6)), von_mises, sag)
    top = von_mises.max(axis=1).astype(float)
    stress = StressSummary(tuple(case_names(6)), top, part.face_centroids[von_mises.argmax(axis=1)], top,
                           sag.max(axis=1).astype(float), part.face_centroids[:6], float(top.max()), 50.0, 250e6,
                           "shell", 1.0, "self-weight in six directions", fields)
    return dataclasses.replace(plan, stress=stress), fields


# -- the data -------------------------------------------------------------------------------
def test_data_holds_every_clamp_with_its_numbers_and_body(planned):
    plan, part = planned
    data = report_data(plan, part=part)
    assert data["format"] == REPORT_FORMAT
    assert [c["label"] for c in data["clamps"]] == [f"clamp {i}" for i in range(plan.grasp.n_contacts)]
    for i, clamp in enumerate(data["clamps"]):
        assert np.allclose(clamp["position"], plan.grasp.points[i])
        assert clamp["closing_force"] == pytest.approx(plan.closing[i])
        assert clamp["short_label"] == go.figures.clamp_labels(plan.closing)[i]  # as in the PNG figure
        assert np.isclose(np.linalg.norm(clamp["approach"]), 1.0, atol=1e-5)
        assert abs(np.dot(clamp["approach"], clamp["normal"])) < 1e-5
        assert len(clamp["body"]["vertices"]) == 8 * len(go.constraints.CLAMP_BOXES)  # the five posed boxes
        assert clamp["clearance"] == pytest.approx(plan.feasibility.clearances[i])
    # the bodies are the same geometry as the PNG / GLB scene
    scene = go.clamp_scene(part, plan.grasp, plan.constraints)
    assert np.allclose(data["clamps"][1]["body"]["vertices"], scene.geometry["clamp_1"].vertices, atol=1e-6)
    assert data["part"]["mesh"]["decimated_from"] is None
    assert len(data["part"]["mesh"]["faces"]) == len(part.mesh.faces)
    text = json.dumps(data, allow_nan=False)  # JSON-ready: no numpy types, no NaN
    assert render_html(json.loads(text)) == render_html(data)  # the page can be made from the JSON alone


def test_data_holds_every_load_case_and_its_fields(planned):
    part = planned[1]
    plan, fields = synthetic_stress(*planned)
    data = report_data(plan, part=part, fields=fields)
    assert [c["name"] for c in data["cases"]] == ["weight +x", "weight -x", "weight +y", "weight -y", "weight +z", "weight -z"]
    for i, case in enumerate(data["cases"]):
        assert case["max_von_mises"] == pytest.approx(plan.stress.max_von_mises[i])
        assert len(case["von_mises"]) == len(part.mesh.faces)
        assert len(case["sag"]) == len(part.mesh.vertices)
        assert np.allclose(case["von_mises"], fields.von_mises[i], rtol=1e-3)
    page = render_html(data)
    for case in data["cases"]:  # one menu entry per case and field
        assert f"von Mises: {case['name']}" in page and f"sag: {case['name']}" in page


def test_the_report_shows_the_plans_own_verdict(planned):
    plan, part = planned
    verdict = report_data(plan, part=part)["verdict"]
    assert verdict["status"] == plan.verdict.status and verdict["line"] == plan.verdict.line()
    assert verdict["margin"] == pytest.approx(plan.margin) and verdict["required_safety_factor"] == 2.0
    assert [c["name"] for c in verdict["criteria"]] == [c.name for c in plan.verdict.criteria]
    assert verdict["governing_clamp"] == str(plan.verdict.governing_clamp)
    case = plan.verdict.governing_case
    assert verdict["governing_case"] == f"{case} ({plan.load_cases.names[case]})"


def test_violations_are_marked_on_their_clamps(planned):
    plan, part = planned
    violation = Violation(clamp=1, kind="reach", clearance=0.004)
    failed = dataclasses.replace(plan, feasibility=Feasibility(False, (violation,), plan.feasibility.clearances, 0.0))
    data = report_data(failed, part=part)
    assert data["violations"] == [{"clamp": 1, "kind": "reach", "clearance": 0.004, "other": None,
                                   "position": plan.grasp.points[1].tolist()}]
    assert data["clamps"][1]["violations"] == ["reach"] and data["clamps"][0]["violations"] == []
    assert data["verdict"]["status"] == plan.verdict.status  # the report never judges again
    page = render_html(data)
    assert '"name":"violations"' in page


def test_keep_out_and_obstacles_are_in_the_scene(planned):
    plan, part = planned
    table = go.shapes.sheet(width=2.0)  # any mesh
    cons = go.Constraints(obstacles=[table], keep_out=[go.SphereRegion([0.5, 0.3, 0.0], 0.05), [0, 1, 2]])
    data = report_data(plan, part=part, constraints=cons)
    assert len(data["obstacles"]) == 1 and len(data["keep_out"]) == 1
    assert len(data["keep_out_faces"]["faces"]) == 3
    page = render_html(data)
    assert "obstacle 0" in page and "keep-out 0" in page and "keep-out faces" in page


def test_tradeoff_is_drawn_only_when_the_plan_holds_it(planned):
    plan, part = planned
    assert report_data(plan, part=part)["tradeoff"] is None
    assert 'id="view-tradeoff"' not in render_html(report_data(plan, part=part))
    points = (TradeoffPoint(0.3, 2e-4, None, False, 1), TradeoffPoint(0.28, 1e-4, None, True, 0))
    layout = LayoutSummary("deflection", 10, 50, 0.1, points, (), 1e-4, 1e6, True)
    data = report_data(dataclasses.replace(plan, search=dataclasses.replace(plan.search, layout=layout)), part=part)
    assert data["tradeoff"] == [{"sdqm": 0.3, "max_deflection": 2e-4, "chosen": False},
                                {"sdqm": 0.28, "max_deflection": 1e-4, "chosen": True}]
    assert 'id="view-tradeoff"' in render_html(data) and "layout search for the least sag" in data["header"]


def test_report_from_json_matches_the_report_from_the_plan(tmp_path, planned):
    part = planned[1]
    plan, fields = synthetic_stress(*planned)
    direct = report_data(plan, part=part)
    path = tmp_path / "plan.json"
    plan.to_json(path)
    loaded = report_data(str(path), part=part)
    for key in ("verdict", "qualities", "cases", "violations"):
        assert loaded[key] == direct[key]
    assert [c["position"] for c in loaded["clamps"]] == [c["position"] for c in direct["clamps"]]


def test_without_a_part_the_page_says_why_and_still_lists_the_clamps(planned):
    plan, part = planned
    data = report_data(plan)
    assert data["part"]["mesh"] is None and data["clamps"][0]["body"] is None
    assert any("3D part not shown" in note for note in data["notes"])
    assert "clamp 2" in render_html(data)
    # a part with another mesh than the planned one is not drawn
    other = report_data(plan, part=go.Part(go.shapes.sheet(n_faces=100), thickness=0.002))
    assert other["part"]["mesh"] is None and any(str(len(part.mesh.faces)) in note for note in other["notes"])


def test_large_meshes_are_decimated_and_their_fields_follow(planned):
    plan, _ = planned
    part = go.Part(go.shapes.sheet(n_faces=4000), thickness=0.002)
    rng = np.random.default_rng(1)
    fields = {"von_mises": rng.uniform(0, 1, (1, len(part.mesh.faces))).tolist(),
              "sag": rng.uniform(0, 1, (1, len(part.mesh.vertices))).tolist()}
    stress = StressSummary(("case 0",), np.ones(1), np.zeros((1, 3)), np.ones(1), np.ones(1), np.zeros((1, 3)), 1.0,
                           1.0, 1.0, "shell", 1.0, "one case")
    stressed = dataclasses.replace(plan, stress=stress, constraints=None,
                                   part_summary=dataclasses.replace(plan.part_summary, faces=len(part.mesh.faces)))
    data = report_data(stressed, part=part, fields=fields, max_faces=800)
    mesh = data["part"]["mesh"]
    assert mesh["decimated_from"] == len(part.mesh.faces) and len(mesh["faces"]) <= 800
    assert len(data["cases"][0]["von_mises"]) == len(mesh["faces"])
    assert len(data["cases"][0]["sag"]) == len(mesh["vertices"])
    assert max(data["cases"][0]["von_mises"]) <= max(fields["von_mises"][0])
    assert np.max(mesh["faces"]) < len(mesh["vertices"])


def test_missing_plotly_names_the_extra(monkeypatch, planned):
    plan, part = planned
    data = report_data(plan, part=part)
    monkeypatch.setitem(sys.modules, "plotly", None)
    with pytest.raises(ImportError, match=r"graspopt\[report\]"):
        render_html(data)


def test_page_is_self_contained(planned):
    plan, part = planned
    import plotly.offline

    page = plan.to_html(part=part)
    assert page.startswith("<!DOCTYPE html>")
    bundle = plotly_js()  # the vendored gl3d partial bundle, not plotly.offline's full one
    assert page.count(bundle) == 1  # inlined once
    assert plotly.offline.get_plotlyjs() not in page
    page = page.replace(bundle, "")
    for remote in ("cdn.plot.ly", "<script src=", "<link ", "https://cdn", "mathjax.org"):
        assert remote not in page
    assert "Plotly.newPlot" in page and 'id="verdict"' in page


def test_vendored_plotly_js_is_the_gl3d_bundle_with_its_licence():
    from graspopt.report import page as page_module

    vendor = Path(page_module.__file__).parent / "vendor"
    assert plotly_js().startswith(f"/**\n* plotly.js (gl3d - minified) v{PLOTLY_JS_VERSION}\n")
    assert "MIT License" in (vendor / "LICENSE-plotly.js").read_text()
    assert PLOTLY_JS_VERSION in (vendor / "README.md").read_text()
    for trace in ("mesh3d", "scatter3d", "scatter"):  # every trace type the report draws
        assert f'name:"{trace}"' in plotly_js()
    assert "</script" not in plotly_js().lower()


def test_page_carries_each_field_once_as_float32(planned):
    """The menu's fields travel as base64 float32, one per entry, decoded by the page (not number lists)."""
    import base64
    import re

    part = planned[1]
    plan, fields = synthetic_stress(*planned)
    data = report_data(plan, part=part)
    page = render_html(data)
    script = page[page.rindex("var fields = "):]
    encoded = json.loads(re.match(r"var fields = (\[.*?\])\.map", script).group(1))
    assert len(encoded) == 12  # von Mises and sag of six cases
    decoded = [np.frombuffer(base64.b64decode(text), dtype="<f4") for text in encoded]
    for i, case in enumerate(data["cases"]):
        assert np.allclose(decoded[i], np.array(case["von_mises"]) / 1e6, rtol=1e-6)
        assert np.allclose(decoded[6 + i], np.array(case["sag"]) * 1e3, rtol=1e-6)
    spec = json.loads(re.search(r"var specs = (\{.*?\});\n", page).group(1))["view-3d"]
    assert "intensity" not in spec["data"][0]
    assert all("intensity" not in b["args"][0] for b in spec["layout"]["updatemenus"][0]["buttons"])
    assert [a["text"].split(":")[0] for a in spec["layout"]["scene"]["annotations"][:3]] == ["0", "1", "2"]


def test_cli_plan_report_and_report_subcommand(tmp_path):
    out, html_path, again = tmp_path / "plan.json", tmp_path / "plan.html", tmp_path / "again.html"
    code = main(["plan", "sheet", "--clamps", "3", "--method", "sample", "--m", "20", "--no-stress", "--quiet",
                 "--out", str(out), "--report", str(html_path)])
    assert code == 0 and html_path.stat().st_size > 1e6
    assert json.loads(out.read_text())["part_summary"]["source"]["target"] == "sheet"
    assert main(["report", str(out), "-o", str(again), "--quiet"]) == 0
    assert again.read_text() == html_path.read_text()
    assert main(["report", str(tmp_path / "missing.json"), "-o", str(again)]) == 2
    assert main(["report", str(out), "-o", str(tmp_path)]) == 2


def test_cli_without_plotly_refuses_report_before_planning(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "plotly", None)
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "plotly" else real(name, *a))
    assert main(["plan", "sheet", "--report", str(tmp_path / "plan.html")]) == 2
    assert "pip install graspopt[report]" in capsys.readouterr().err
    assert not (tmp_path / "plan.html").exists()


# -- the page in a real browser ------------------------------------------------------------------
def test_report_opens_in_a_real_browser(tmp_path):
    """Headless Chromium, networking off: the 3D view renders, no console errors, labels in the DOM.

    Fails (does not skip) without /usr/bin/chromium or playwright: .ci/run installs chromium.
    """
    assert Path(CHROMIUM).exists() or shutil.which("chromium"), \
        "chromium is missing: apt-get install -y chromium (.ci/run does this)"
    from PIL import Image
    from playwright.sync_api import sync_playwright

    # a 5,000-face part with six stress and sag cases
    plan, part = sheet_plan(faces=5000, n_clamps=4)
    assert 4500 <= len(part.mesh.faces) <= 5500
    plan, fields = synthetic_stress(plan, part)
    path = tmp_path / "plan.html"
    write_report(path, plan, part=part, fields=fields)
    size = path.stat().st_size
    print(f"\nreport of a {len(part.mesh.faces)}-face part: {size / 1e6:.2f} MB")
    assert size < 10e6

    messages, requests = [], []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True)
        try:
            context = browser.new_context(offline=True, viewport={"width": 1400, "height": 900})
            page = context.new_page()
            page.on("console", lambda message: messages.append((message.type, message.text)))
            page.on("pageerror", lambda error: messages.append(("pageerror", str(error))))
            page.on("request", lambda request: requests.append(request.url))
            start = time.perf_counter()
            page.goto(path.as_uri())
            page.wait_for_selector("body[data-rendered='1']", timeout=60_000)
            page.wait_for_selector("#view-3d canvas", timeout=10_000)
            opened = time.perf_counter() - start
            print(f"opened and rendered in {opened:.2f} s")
            shot = page.locator("#view-3d").screenshot()
            page.screenshot(path=str(tmp_path / "page.png"), full_page=True)
            text = page.inner_text("body")
            verdict = page.inner_text("#verdict")
            # hovering the part reads its stress; the menu switches the colour to another case's sag
            box = page.locator("#view-3d").bounding_box()
            hovered = []
            for fx, fy in ((0.5, 0.55), (0.45, 0.5), (0.55, 0.6), (0.4, 0.6), (0.6, 0.5)):
                page.mouse.move(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
                page.wait_for_timeout(300)
                hovered += page.evaluate("Array.from(document.querySelectorAll('.hovertext')).map(e => e.textContent)")
            page.locator(".updatemenu-header-group").click()
            page.locator(".updatemenu-item-text", has_text="sag: weight -z").click()
            page.wait_for_timeout(300)
            mode = page.evaluate("document.getElementById('view-3d').data[0].intensitymode")
            # the axes are drawn on demand: the button shows their ticks and titles
            ticks_before = page.evaluate("document.getElementById('view-3d')._fullLayout.scene.xaxis.showticklabels")
            page.click("#axes-toggle")
            page.wait_for_timeout(300)
            ticks_after = page.evaluate("document.getElementById('view-3d')._fullLayout.scene.xaxis.showticklabels")
            axis_title = page.evaluate("document.getElementById('view-3d')._fullLayout.scene.xaxis.title.text")
        finally:
            browser.close()

    errors = [m for m in messages if m[0] in ("error", "pageerror")]
    assert errors == []
    assert [url for url in requests if not url.startswith("file:")] == []  # fetched nothing
    pixels = np.asarray(Image.open(io.BytesIO(shot)).convert("L"), dtype=float)
    assert pixels.std() > 10.0, "the 3D view is blank"
    # the part's colours: a Viridis field is not grey
    rgb = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float)
    assert (np.ptp(rgb, axis=2) > 60).mean() > 0.01
    for i in range(plan.grasp.n_contacts):
        assert f"clamp {i}" in text
    assert verdict in ("PASS", "FAIL", "n/a")
    assert "Quality measures" in text and "weight -z" in text
    assert any("MPa" in h or "clamp" in h for h in hovered), hovered
    assert mode == "vertex"  # the sag is per vertex
    assert (ticks_before, ticks_after, axis_title) == (False, True, "x [m]")


def test_a_stress_plan_colours_the_part_with_its_own_fem_fields():
    plan = go.plan("sheet", 3, method="sample", m=30, seed=1, stress_top_k=2, constraints=None)
    part = go.load_problem("sheet").part
    # the kept StressResult is the chosen grasp's (the stress-aware choice may pick the second)
    assert np.allclose(plan.stress_result.max_von_mises, plan.stress.max_von_mises)
    data = report_data(plan, part=part)
    # the exact worst orientation (the default): three governing cases (von Mises, over the sheet, sag)
    assert len(data["cases"]) == len(plan.stress.cases) == 3 and not [note for note in data["notes"] if "stress" in note]
    for case in data["cases"]:
        assert len(case["von_mises"]) == len(part.mesh.faces) and len(case["sag"]) == len(part.mesh.vertices)
        # each face holds the largest stress of the FEM triangles on it: pads included, so above the maximum outside
        assert max(case["von_mises"]) >= 0.999 * case["max_von_mises"]
        assert max(case["sag"]) == pytest.approx(case["max_sag"], rel=0.05)
    # the JSON of `graspopt plan --out` carries the fields: the report needs no new FEM solve
    assert report_data(plan.to_dict(), part=part)["cases"] == data["cases"]
    # the stress-aware choice is a trade-off: each candidate's SDQM and sag, the chosen one marked
    choice = plan.search.stress_choice
    assert len(data["tradeoff"]) == choice.candidates == 2
    assert [t["chosen"] for t in data["tradeoff"]].count(True) == 1
    chosen = next(t for t in data["tradeoff"] if t["chosen"])
    assert chosen["max_deflection"] == pytest.approx(max(plan.stress.max_deflection))
    assert 'id="view-tradeoff"' in render_html(data)


# -- untrusted strings: a shared plan JSON cannot inject markup or script -------------------------
PAYLOAD = ('</script><script>window.__injected = 1</script><!--<script><img src=x onerror="window.__injected = 2">'
           "\u2028\u2029&amp;'\"")


def _string_leaves(value, path=()):
    """Paths of every string in a JSON value (values and the keys of objects), each key before what it holds."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield path + (("key", key),)
            yield from _string_leaves(item, path + (key,))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _string_leaves(item, path + (i,))
    elif isinstance(value, str):
        yield path


def _inject(raw, path, text):
    """A copy of ``raw`` with the string at ``path`` (or the key ``("key", k)``) replaced by ``text``."""
    raw = copy.deepcopy(raw)
    holder = raw
    for step in path[:-1]:
        holder = holder[step]
    last = path[-1]
    if isinstance(last, tuple):  # rename a key, keeping the order
        items = [(text if key == last[1] else key, value) for key, value in holder.items()]
        holder.clear()
        holder.update(items)
    else:
        holder[last] = text
    return raw


@pytest.fixture(scope="module")
def injected(planned):
    """A plan JSON with markup and script in every string (value or key) that the plan reader accepts.

    Returns the JSON, the part, and the paths accepted and refused (a refused string is an
    enumeration the reader checks: the report refuses the plan rather than showing it).
    """
    plan, part = planned
    plan, _ = synthetic_stress(plan, part)
    raw = json.loads(plan.to_json())  # the stress fields travel inside it (stress.fields)
    accepted, refused = [], []
    for path in reversed(list(_string_leaves(raw))):  # children before their key is renamed
        trial = _inject(raw, path, PAYLOAD + f" #{len(accepted)}")
        try:
            report_data(trial, part=part)
        except go.GraspoptError:
            refused.append(path)
            continue
        accepted.append(path)
        raw = trial
    return raw, part, accepted, refused


def test_markup_in_every_string_of_a_plan_is_shown_as_text(injected):
    """Every string of a plan JSON (values and keys) carries markup and script; the page escapes all of it."""
    raw, part, accepted, refused = injected
    # the plan's own free text is accepted (and escaped): name, method, the case names of its fields
    assert ("name",) in accepted and ("search", "method") in accepted, accepted
    assert any(p[:3] == ("stress", "fields", "cases") for p in accepted), accepted
    assert len(accepted) >= 20, (len(accepted), len(refused))
    page = render_html(report_data(raw, part=part))
    assert page.count("<script") == 4  # the page's own four: WebGL probe, plotly.js, the data, the view
    assert "<img" not in page and "<!--<script" not in page and "window.__injected = 1</script>" not in page
    assert escape(PAYLOAD) in page  # shown, not dropped


def test_injected_plan_opens_in_a_real_browser_runs_no_script_and_still_draws(tmp_path, injected):
    """The plan with markup in every string it accepts, opened in headless Chromium (issue 32)."""
    assert Path(CHROMIUM).exists() or shutil.which("chromium"), \
        "chromium is missing: apt-get install -y chromium (.ci/run does this)"
    from PIL import Image
    from playwright.sync_api import sync_playwright

    raw, part, _, _ = injected
    assert raw["name"].startswith(PAYLOAD) and raw["search"]["method"].startswith(PAYLOAD)
    path = tmp_path / "injected.html"
    path.write_text(render_html(report_data(raw, part=part)), encoding="utf-8")
    messages, dialogs = [], []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True)
        try:
            context = browser.new_context(offline=True, viewport={"width": 1400, "height": 900})
            page = context.new_page()
            page.on("pageerror", lambda error: messages.append(str(error)))
            page.on("dialog", lambda dialog: (dialogs.append(dialog.message), dialog.dismiss()))
            page.goto(path.as_uri())
            page.wait_for_selector("body[data-rendered='1']", timeout=60_000)
            page.wait_for_selector("#view-3d canvas", timeout=10_000)
            page.wait_for_timeout(500)
            injected = page.evaluate("window.__injected === undefined ? null : window.__injected")
            images = page.evaluate("document.images.length")
            scripts = page.evaluate("document.scripts.length")
            title = page.title()
            heading = page.inner_text("h1")
            text = page.inner_text("body")
            shot = page.locator("#view-3d").screenshot()
        finally:
            browser.close()
    assert injected is None and dialogs == [] and messages == []
    assert images == 0 and scripts == 4
    # the markup is shown as the text it is, in the title, the heading and the part's paragraph
    assert title.startswith("graspopt plan: " + PAYLOAD[:40]) and PAYLOAD[:40] in heading
    assert "onerror=" in text and "</script>" in text
    pixels = np.asarray(Image.open(io.BytesIO(shot)).convert("L"), dtype=float)
    assert pixels.std() > 10.0, "the 3D view is blank"
