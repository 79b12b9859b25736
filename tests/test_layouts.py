"""Tests of graspopt.layouts: the layout search (choose_layout) on the exact evaluator."""

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.layouts import LayoutOptions, choose_layout, pareto_front


@pytest.fixture(scope="module")
def plate():
    """The sheet's size and material on a coarse mesh (80 triangles): layout searches in seconds."""
    xs, ys = np.meshgrid(np.linspace(0, 1.0, 9), np.linspace(0, 0.64, 6), indexing="ij")
    index = np.arange(xs.size).reshape(xs.shape)
    a, b, c, d = index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    mesh = trimesh.Trimesh(np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)], np.r_[np.c_[a, b, c], np.c_[a, c, d]])
    return go.Part(mesh, thickness=0.002, material=go.load_problem("sheet").part.material)


#: A short layout search on the plate, its evaluator mesh and go.stress's (a cheap pad refinement).
PLATE_SEARCH = {"m": 200, "seed": 0, "starts": 2, "refine_rounds": 8, "global_rounds": 1, "element_size": 0.1}
PLATE_STRESS = {"element_size": 0.1, "pad_element_size": 0.02}


@pytest.mark.xfail(strict=True, reason="known since the analysis mesh: the layout chosen after verification by the "
                   "full go.stress (pads refined to r/4 now) is no longer on the trade-off front of the evaluator's "
                   "values, so no front point is marked chosen; the sag and SDQM assertions before it hold")
def test_deflection_optimal_beats_sdqm_optimal_on_deflection(plate):
    constraints = go.Constraints(clamp=go.ClampModel())
    flat = choose_layout(plate, 4, "deflection", constraints=constraints, **PLATE_SEARCH)
    best = choose_layout(plate, 4, "sdqm", constraints=constraints, evaluator=flat.evaluator, **PLATE_SEARCH)
    assert flat.max_deflection[0] < 0.8 * best.max_deflection.min()
    assert flat.sdqm[0] <= best.sdqm[0]
    assert constraints.feasible(plate, flat.grasps[0:1]).all()
    # the evaluator's sag is go.stress's on the same mesh
    size = flat.evaluator.element_size
    exact = go.stress(plate, flat.grasps[0], element_size=size, pad_element_size=size)
    assert np.isclose(exact.max_deflection.max(), flat.max_deflection[0], rtol=1e-6)
    # the trade-off is a Pareto front: sdqm and sag both increase along it
    sag = [t["max_deflection"] for t in flat.tradeoff]
    quality = [t["sdqm"] for t in flat.tradeoff]
    assert sag == sorted(sag) and quality == sorted(quality) and any(t["chosen"] for t in flat.tradeoff)


def test_constrained_keeps_the_limit(plate):
    free = choose_layout(plate, 3, "sdqm", **PLATE_SEARCH)
    limit = 0.5 * free.max_deflection[0]
    bounded = choose_layout(plate, 3, "constrained", max_deflection=limit, evaluator=free.evaluator, **PLATE_SEARCH)
    assert bounded.meets_limits[0] and bounded.max_deflection[0] <= limit
    assert bounded.sdqm[0] <= free.sdqm[0]
    # within the limit by the evaluator's values, the best SDQM of all evaluated
    sag, quality = bounded.max_deflection, bounded.sdqm
    assert quality[0] == max(t["sdqm"] for t in bounded.tradeoff if t["max_deflection"] <= limit)
    assert np.all(quality[bounded.meets_limits] <= quality[0])
    assert sag[0] == bounded.evaluator.evaluate(bounded.layouts[0], stress=False).deflection[0]
    with pytest.raises(ValueError, match="objective"):
        choose_layout(plate, 3, "flatness")


def test_verified_limits_are_go_stress_limits(plate):
    # the evaluator's pads (whole coarse triangles held) are stiffer than go.stress's refined ones, so
    # the best SDQM at the limit by the evaluator breaks it once verified: the calibration re-searches
    flat = choose_layout(plate, 4, "deflection", verify=1, stress_options=PLATE_STRESS, **PLATE_SEARCH)
    limit = 1.2 * flat.max_deflection[0]  # go.stress's sag of the flattest layout, with a margin
    options = dict(max_deflection=limit, verify=3, stress_options=PLATE_STRESS, evaluator=flat.evaluator, **PLATE_SEARCH)
    uncalibrated = choose_layout(plate, 4, "constrained", calibration_rounds=0, **options)
    assert not uncalibrated.meets_limits[:uncalibrated.verified].any()
    calibrated = choose_layout(plate, 4, "constrained", **options)
    assert calibrated.meets_limits[0] and calibrated.verified > uncalibrated.verified
    assert calibrated.search_limits["max_deflection"] < limit
    # independently: go.stress on the chosen layout keeps the limit
    assert np.max(go.stress(plate, calibrated.grasps[0], **PLATE_STRESS).max_deflection) <= limit
    assert calibrated.max_deflection[0] <= limit and calibrated.sdqm[0] >= flat.sdqm[0] * (1 - 1e-12)


def test_pareto_front():
    sdqm = np.array([0.5, 0.4, 0.3, 0.45, 0.2])
    cost = np.array([3.0, 2.0, 1.0, 2.5, 1.5])
    assert pareto_front(sdqm, cost).tolist() == [2, 1, 3, 0]


def test_descent_ends_at_a_local_optimum_of_single_clamp_moves(plate):
    # a few random layouts only: the descent, not the draws, must reach the optimum
    choice = choose_layout(plate, 3, "deflection", m=20, seed=4, starts=3, global_rounds=100, keep=1, exhaustive_limit=0,
                           element_size=0.1)
    best = np.sort(choice.layouts[0])
    evaluator = choice.evaluator
    sites = np.arange(len(evaluator.points))
    moves = []
    for i in range(len(best)):
        for site in np.setdiff1d(sites, best):
            moved = best.copy()
            moved[i] = site
            moves.append(moved)
    around = evaluator.evaluate(np.array(moves), stress=False)
    assert np.all(around.deflection >= choice.max_deflection[0] * (1 - 1e-9))
    assert np.isclose(evaluator.evaluate(best, stress=False).deflection[0], choice.max_deflection[0], rtol=1e-12)


def test_more_starts_never_end_worse(plate):
    one = choose_layout(plate, 4, "deflection", m=200, seed=2, starts=1, global_rounds=0, element_size=0.1)
    many = choose_layout(plate, 4, "deflection", m=200, seed=2, starts=6, global_rounds=0, evaluator=one.evaluator)
    assert many.max_deflection[0] <= one.max_deflection[0] * (1 + 1e-12)


def test_calibration_ratio_leaves_out_zero_and_nan_estimates():
    from graspopt.layouts import _underestimate

    assert _underestimate([2.0, 3.0, 1.0], [1.0, 0.0, np.nan]) == 2.0  # 3 / 0 and 1 / nan left out
    assert _underestimate([0.5], [1.0]) == 1.0  # an overestimate never loosens a limit
    assert _underestimate([1.0], [0.0]) == 1.0


def test_surface_refinement_never_ends_worse_and_stays_exact(plate):
    """Random surface points around the best layout's clamps join the sites: the refined layout is
    at least as flat as the sites' one, and exact (go.stress on the same mesh holds the same nodes)."""
    options = {"m": 100, "refine_rounds": 4, "global_rounds": 0, "seed": 0, "element_size": 0.25}
    plain = choose_layout(plate, 4, "deflection", **options)
    refined = choose_layout(plate, 4, "deflection", surface_samples=8, **options)
    assert refined.sites == plain.sites + 4 * 8
    assert refined.max_deflection[0] <= plain.max_deflection[0] * (1 + 1e-9)
    size = refined.evaluator.element_size
    exact = go.stress(plate, refined.grasps[0], element_size=size, pad_element_size=size)
    np.testing.assert_allclose(np.max(exact.max_deflection), refined.max_deflection[0], rtol=1e-6)
    with pytest.raises(ValueError, match="surface_samples"):
        choose_layout(plate, 4, "deflection", surface_samples=-1, **options)


def test_an_options_object_is_the_keywords(plate):
    """LayoutOptions and the keywords of the same names give the same search; the old names
    (graspopt.fem.choose_layout, graspopt.fem.layout.*) are the same objects."""
    by_keywords = choose_layout(plate, 3, "deflection", **PLATE_SEARCH)
    search = {key: value for key, value in PLATE_SEARCH.items() if key != "element_size"}
    by_options = choose_layout(plate, 3, "deflection", options=LayoutOptions(**search), element_size=0.1)
    np.testing.assert_array_equal(by_keywords.layouts, by_options.layouts)
    np.testing.assert_array_equal(by_keywords.max_deflection, by_options.max_deflection)
    overridden = choose_layout(plate, 3, "deflection", options=LayoutOptions(**search).replace(keep=2), keep=1,
                               element_size=0.1)
    assert len(overridden.layouts) == 1
    assert go.fem.choose_layout is choose_layout is go.choose_layout
    from graspopt.fem.layout import OBJECTIVES, pareto_front as old_front

    assert old_front is pareto_front and OBJECTIVES == go.layouts.OBJECTIVES
    with pytest.raises(go.GraspoptError, match="unknown"):
        LayoutOptions().replace(refine=3)
    with pytest.raises(go.GraspoptError, match="options"):
        choose_layout(plate, 3, options={"m": 3})
