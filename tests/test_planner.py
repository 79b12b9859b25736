import json

import numpy as np
import pytest

import graspopt as go


@pytest.fixture(scope="module")
def sheet_plan():
    return go.plan("sheet", 4, method="sample", seed=3, stress=False)


def test_plan_reports_a_feasible_held_grasp(sheet_plan):
    problem = go.load_problem("sheet")
    assert sheet_plan.feasible and sheet_plan.force_closure
    assert sheet_plan.qualities["sdqm"] == pytest.approx(go.sdqm(sheet_plan.grasp.points, problem.part.lengths))
    assert set(sheet_plan.qualities) == set(go.measure_names())
    # the forces hold every load case exactly at margin 1, and less force would not
    assert sheet_plan.margin == pytest.approx(1.0, rel=1e-4)
    weaker = go.load_margin(sheet_plan.grasp, 0.9 * sheet_plan.closing, sheet_plan.loads)
    assert weaker == pytest.approx(0.9, rel=1e-3)
    assert np.all(go.Constraints(clamp=problem.clamp_model()).feasible(problem.part, sheet_plan.grasp))


def test_plan_json_round_trip(sheet_plan, tmp_path):
    path = tmp_path / "plan.json"
    sheet_plan.to_json(path)
    again = go.Plan.from_json(path)
    np.testing.assert_allclose(again.grasp.points, sheet_plan.grasp.points)
    np.testing.assert_allclose(again.closing, sheet_plan.closing)
    assert again.qualities == pytest.approx(sheet_plan.qualities)
    assert again.summary() == sheet_plan.summary()
    assert go.lbw(again.grasp) == pytest.approx(go.lbw(sheet_plan.grasp))
    with pytest.raises(ValueError, match="plan JSON"):
        go.Plan.from_json('{"name": "x"}')


def test_problem_loads_add_process_loads_to_every_gravity_case():
    part = go.load_problem("sheet").part
    base = go.gravity_loads(part)
    force, point = np.array([3.0, 0.0, -20.0]), part.center_mass + [0.1, 0.0, 0.0]
    loads = go.problem_loads(part, point_loads=[{"force": force, "point": point}])
    expected_torque = np.cross(point - part.center_mass, force)
    np.testing.assert_allclose(loads - base, np.tile(np.r_[force, expected_torque], (6, 1)), atol=1e-12)


def test_plan_with_stress_summary():
    result = go.plan("sheet", 3, method="sample", m=50, seed=1, stress=True, constraints=None)
    assert result.stress is not None and len(result.stress["max_von_mises"]) == 6
    assert result.stress["worst"] > 0 and result.feasibility is None


def test_plan_errors():
    with pytest.raises(ValueError, match="method"):
        go.plan("sheet", 3, method="anneal")
    with pytest.raises(ValueError, match="planar"):
        go.plan("planar", 3)
    with pytest.raises(ValueError, match="constraints"):
        go.plan("sheet", 3, constraints="strict")
    with pytest.raises(ValueError, match="problem_or_part"):
        go.plan(42, 3)
    with pytest.raises(ValueError, match="measure"):
        go.plan("sheet", 3, measure="volume")
    with pytest.raises(ValueError, match="n_clamps"):
        go.plan("sheet", 2.5)
    with pytest.raises(ValueError, match="stress_options"):
        go.plan("sheet", 3, stress_options={"pad_radus": 0.01})


def test_plan_without_a_feasible_grasp_raises_no_feasible_grasp():
    tiny_clamp = go.Constraints(clamp=go.ClampModel(throat_depth=0.001))
    with pytest.raises(go.NoFeasibleGrasp, match="no feasible grasp"):
        go.plan("ellipse", 3, method="sample", constraints=tiny_clamp, stress=False)


@pytest.mark.parametrize(
    "filename, units, body",
    [("tray_bottom_plate_mm.stl", "mm", "single"), ("l_bracket_m.stl", "m", "single"),
     ("u_bracket_m.stl", "m", "single"), ("fender_3bodies_m.stl", "m", "largest")],
)
@pytest.mark.filterwarnings("ignore:kept the largest")
def test_every_real_part_plans(realparts, filename, units, body):
    part = go.Part.from_file(realparts / filename, units=units, body=body)
    result = go.plan(part, 3, method="sample", m=100, stress=False)
    assert result.feasible and result.force_closure
    assert np.all(result.closing > 0) and result.margin == pytest.approx(1.0, rel=1e-4)
    assert go.Constraints(clamp=go.ClampModel()).check(part, result.grasp).ok


def test_plan_stress_includes_the_process_loads():
    problem = go.load_problem("bracket")
    assert problem.loads["point"]
    result = go.plan(problem, 3, method="sample", m=50, seed=0)
    weight_only = go.stress(problem.part, result.grasp, "gravity", factor=problem.loads["gravity"],
                            point_loads=[{"force": [0.0, 0.0, 0.0], "point": problem.loads["point"][0]["point"]}],
                            load_exclusion=0.0)
    assert "process load" in result.stress["loads"]
    # the 200 N tool load on the lip dominates the bracket's 11 N weight
    assert result.stress["worst"] > 1.2 * weight_only.worst


def test_orientation_margin_reveals_and_any_orientation_fixes_slip_between_the_axes():
    axes = go.plan("sheet", 4, method="sample", seed=3, stress=False)
    every = go.plan("sheet", 4, method="sample", seed=3, stress=False, orientations="any")
    np.testing.assert_allclose(axes.grasp.points, every.grasp.points)
    # an independent check over random weight directions of the same closing forces
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(300, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    part = go.load_problem("sheet").part
    weights = np.hstack([part.mass * go.GRAVITY * directions, np.zeros((300, 3))])
    worst_axes = go.load_margin(axes.grasp, axes.closing, weights, center=part.center_mass)
    assert axes.margin == pytest.approx(1.0, rel=1e-4)
    assert worst_axes < 0.99  # the part slips for weights between the six axis cases
    assert axes.orientation_margin == pytest.approx(worst_axes, abs=1e-3)  # two samples of one minimum
    assert every.orientation_margin >= 1.0
    assert go.load_margin(every.grasp, every.closing, weights, center=part.center_mass) >= 1.0


def test_stress_aware_choice_among_the_top_grasps():
    best_only = go.plan("sheet", 4, method="sample", m=100, seed=2)
    aware = go.plan("sheet", 4, method="sample", m=100, seed=2, stress_top_k=3)
    choice = aware.search["stress_choice"]
    assert choice["candidates"] == 3
    assert aware.stress["worst"] == pytest.approx(min(choice["worst"]))
    assert choice["worst"][0] == pytest.approx(best_only.stress["worst"], rel=1e-9)  # rank 0 is the best grasp
    assert aware.stress["worst"] <= best_only.stress["worst"]
    assert aware.feasible and aware.margin == pytest.approx(1.0, rel=1e-4)
    with pytest.raises(ValueError, match="stress_top_k"):
        go.plan("sheet", 4, method="sample", stress=False, stress_top_k=3)


def test_plans_written_before_orientation_margins_still_load(sheet_plan):
    data = json.loads(sheet_plan.to_json())
    del data["orientation_margin"]
    old = go.Plan.from_json(json.dumps(data))
    assert np.isnan(old.orientation_margin) and old.margin == pytest.approx(sheet_plan.margin)
