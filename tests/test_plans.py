"""Tests of graspopt.plans: the plan record, its schema, and one verdict rendered everywhere."""

import dataclasses
import html
import json
import re
import typing

import jsonschema
import numpy as np
import pytest

import graspopt as go
from graspopt import plans
from graspopt.plans import PLAN_FORMAT, Plan, plan_schema
from graspopt.report import render_html, report_data


def validate(plan):
    jsonschema.validate(json.loads(plan.to_json()), plan_schema(), cls=jsonschema.Draft202012Validator)


def test_the_schema_is_valid_and_names_every_field_of_every_record():
    schema = plan_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["properties"]["format"]["const"] == PLAN_FORMAT
    records = [Plan] + [getattr(plans, name) for name in plans.__all__
                        if isinstance(getattr(plans, name), type) and dataclasses.is_dataclass(getattr(plans, name))]
    for record in records:
        stored = {f.name for f in dataclasses.fields(record) if f.metadata.get("serialise", True)}
        properties = schema["properties"] if record is Plan else schema["$defs"][record.__name__]["properties"]
        assert set(properties) - {"format"} == stored, record.__name__


@pytest.fixture(scope="module")
def bundled_plans():
    """A plan of every bundled sheet problem, with its stress, sag limit and fields."""
    return {name: go.plan(name, 3, method="sample", m=30, seed=0, max_deflection=0.01)
            for name in go.list_problems(planar=False)}


def test_every_bundled_problems_plan_matches_the_schema(bundled_plans):
    assert len(bundled_plans) >= 6
    for name, plan in bundled_plans.items():
        validate(plan)
        assert plan.stress is not None and plan.stress.fields is not None, name
        assert Plan.from_json(plan.to_json()).to_json() == plan.to_json(), name


def test_the_schema_refuses_what_is_not_a_plan(bundled_plans):
    data = json.loads(bundled_plans["sheet"].to_json())
    schema = plan_schema()
    for broken in ({**data, "format": "graspopt-plan/1"}, {**data, "margin": 2.0},
                   {**data, "verdict": {**data["verdict"], "status": 1}}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(broken, schema, cls=jsonschema.Draft202012Validator)


# -- one verdict, five renderings -----------------------------------------------------------------
@pytest.fixture(scope="module")
def five_verdicts():
    """A PASS, a FAIL on forces, on stress, on sag, and an infeasible plan."""
    sheet = go.load_problem("sheet").part
    free = go.plan("sheet", 3, method="sample", m=40, seed=2)
    sag = free.stress.max_sag
    soft = dataclasses.replace(go.MATERIALS["steel"], yield_strength=0.5 * free.stress.worst * 2.0, name="soft steel")
    soft_part = go.Part(sheet.mesh, thickness=sheet.thickness, material=soft, name="soft sheet")
    tiny = go.Constraints(clamp=go.ClampModel(throat_depth=0.001))
    return {
        "pass": free,
        "forces": go.plan("sheet", 3, method="sample", m=40, seed=2, max_force=1e-3),
        "stress": go.plan(soft_part, 3, method="sample", m=40, seed=2),
        "sag": go.plan("sheet", 3, method="sample", m=40, seed=2, max_deflection=0.5 * sag),
        "infeasible": go.plan("ellipse", 3, method="sample", m=40, constraints=tiny, stress=False),
    }


def _numbers(text):
    return re.findall(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)


def test_five_verdicts_render_the_same_status_reasons_and_numbers(five_verdicts, tmp_path):
    expected_failing = {"pass": None, "forces": "forces", "stress": "stress", "sag": "sag", "infeasible": "feasibility"}
    for kind, plan in five_verdicts.items():
        verdict = plan.verdict
        assert verdict.status == ("PASS" if kind == "pass" else "FAIL"), (kind, verdict.line())
        if expected_failing[kind] is not None:
            assert verdict.failed[0].name == expected_failing[kind], (kind, verdict.line())
        line = verdict.line()
        summary = plan.summary()
        assert summary.splitlines()[-1] == line and line.startswith(verdict.status)
        for criterion in verdict.failed:  # the failing criteria first, each with its numbers
            assert criterion.text() in line
        if verdict.failed:
            assert line.index(verdict.failed[0].text()) == len(verdict.status) + 2
        data = report_data(plan)
        page = render_html(data)
        again = Plan.from_json(plan.to_json())
        for rendering in (data["verdict"], report_data(again)["verdict"]):
            assert rendering["status"] == verdict.status and rendering["line"] == line
            assert rendering["reasons"] == list(verdict.reasons)
            assert [c["text"] for c in rendering["criteria"]] == [c.text() for c in verdict.criteria]
            assert rendering["margin"] == pytest.approx(verdict.margin)
        assert f'class="verdict {verdict.status}">{verdict.status}<' in page
        assert html.escape(line) in page
        for reason in verdict.reasons:
            assert html.escape(reason) in page and reason in summary
        for number in _numbers(line):
            assert number in page
        assert plan.title().endswith(verdict.status)
        if plan.diagnosis is not None:
            assert html.escape(plan.diagnosis.message) in page and plan.diagnosis.message in summary


def test_a_fail_line_names_what_failed_not_what_passed(five_verdicts):
    sag = five_verdicts["sag"].verdict
    assert sag.line().startswith("FAIL: sag ") and " > limit " in sag.line()
    forces = five_verdicts["forces"].verdict
    assert forces.line().startswith("FAIL: the clamps cannot hold 2 x the loads within max_force=0.001 N")


def test_each_clamp_margin_is_its_closing_force_over_what_it_carries(five_verdicts):
    plan = five_verdicts["pass"]
    margins = plan.verdict.clamp_margins
    assert margins.shape == (plan.grasp.n_contacts,) and np.all(margins >= plan.verdict.required_safety_factor * (1 - 1e-4))
    assert [c.margin for c in plan.clamps] == list(margins)
    governing = plan.verdict.governing_clamp
    assert margins[governing] == pytest.approx(plan.verdict.required_safety_factor, rel=1e-4)
    data = report_data(plan)
    assert [c["margin"] for c in data["clamps"]] == pytest.approx(list(margins))
    assert np.all(np.isnan(five_verdicts["forces"].verdict.clamp_margins))  # nothing held


def test_the_header_says_the_method_truly_used():
    flat = go.plan("sheet", 3, method="sample", m=30, objective="deflection", stress=False,
                   layout_options={"m": 200, "verify": 2})
    assert "layout search for the least sag" in flat.summary().splitlines()[0]
    assert "by optimize" not in flat.summary() and "layout search" in report_data(flat)["header"]


def test_the_report_opens_on_the_governing_stress_case(five_verdicts):
    plan = five_verdicts["sag"]
    case = plan.verdict.governing_stress_case
    assert case == int(np.argmax(plan.stress.max_deflection))
    page = render_html(report_data(plan, part=go.load_problem("sheet").part))
    spec = json.loads(re.search(r"var specs = (\{.*?\});\n", page).group(1))["view-3d"]
    first = spec["layout"]["updatemenus"][0]["buttons"][0]["label"]
    assert first == f"sag: {plan.stress.cases[case]}"


def test_records_are_frozen_and_annotated():
    plan_fields = typing.get_type_hints(Plan)
    assert "verdict" in plan_fields and plan_fields["verdict"] is plans.Verdict
    with pytest.raises(dataclasses.FrozenInstanceError):
        plans.Criterion("sag", 1.0, 2.0, True).passed = False


#: The modules the type check covers (strict for the first three, see pyproject.toml [tool.mypy]).
TYPED_MODULES = ["graspopt/plans.py", "graspopt/planner.py", "graspopt/_records.py", "graspopt/_checks.py",
                 "graspopt/report/data.py", "graspopt/problems.py", "graspopt/quality.py", "graspopt/cli.py"]


def test_the_public_plan_modules_type_check():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(go.__file__).parent.parent
    assert (root / "graspopt" / "py.typed").exists()
    done = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(root / "pyproject.toml"),
                           *TYPED_MODULES], capture_output=True, text=True, cwd=root)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Success: no issues found" in done.stdout
