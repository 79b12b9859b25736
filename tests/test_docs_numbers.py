"""The reproduction page's key numbers against the committed result files.

Every number checked here is recomputed from ``docs/results/*.json`` (the data the examples
wrote), not from the markdown tables, so a page edited by hand, or a result file rerun without
the page, fails.
"""

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "tutorials" / "reproducing_the_paper.md"
RESULTS = ROOT / "docs" / "results"
sys.path.insert(0, str(ROOT / "examples"))


def _page():
    return PAGE.read_text()


def _results(name):
    return json.loads((RESULTS / name).read_text())


def _sig(x, digits=3):
    return float(f"{x:.{digits}g}")


@pytest.mark.parametrize("word", ["branch", "being added", "will land", "after they land"])
def test_page_has_no_work_in_progress_sentence(word):
    lines = [line for line in _page().splitlines() if word in line.lower()]
    assert not lines, f"stale work-in-progress sentence on the page: {lines}"


SECTION_OF_PART = {"planar": "## Best grasps and correlations on the planar object",
                   "sheet": "## The simple sheet", "ellipse": "Elliptical sheet folded",
                   "tube": "Long open tube"}


@pytest.mark.parametrize("part", sorted(SECTION_OF_PART))
def test_scoring_times_per_grasp_come_from_the_committed_run(part):
    page = _page()
    start = page.index(SECTION_OF_PART[part])
    line = next(line for line in page[start:].splitlines() if "coring per grasp" in line)
    quoted = dict(re.findall(r"(SDQM|AGP|MSV|LBW|VGW) ([0-9.]+) ms", line))
    assert set(quoted) == {"SDQM", "AGP", "MSV", "LBW", "VGW"}, line
    committed = _results("compare_measures.json")[part]["ms_per_grasp"]
    for label, text in quoted.items():
        assert float(text) == _sig(committed[label.lower()]), (part, label, text)


def test_synthesis_speedup_range_is_the_committed_tables():
    from runtime_table import PAPER_MS

    cells = _results("runtime_table.json")["cells"]
    ratios = [PAPER_MS[tuple([key.split("/")[0], int(key.split("/")[1])])][x][0]
              / np.mean(cell["synthesis_all_ms"][x])
              for key, cell in cells.items() if "synthesis_all_ms" in cell for x in ("sdqm", "agp", "msv")]
    low, high = re.search(r"syntheses are ([0-9.]+) to ([0-9,]+) times faster", _page()).groups()
    assert float(low) == float(f"{min(ratios):.2g}")
    assert float(high.replace(",", "")) == round(max(ratios))


def _grid_mean(cells, unit, centre, scale, objects):
    return np.mean([cells[f"{name}/{unit}/{centre}/{scale}"]["distance"] for name in objects])


def test_torque_grid_headline_is_the_committed_grid():
    cells = _results("torque_forms.json")["cells"]
    page = _page().replace("\n", " ")
    everything = ("planar", "sheet", "ellipse", "tube")
    forms = {(c["unit"], c["centre"], c["scale"]) for c in cells.values() if c["object"] == "planar"}
    complete = [f for f in forms if all(f"{n}/{f[0]}/{f[1]}/{f[2]}" in cells for n in everything)]
    best = min(_grid_mean(cells, *f, everything) for f in complete)
    ours = _grid_mean(cells, "m", "centre of mass", "radius", everything)
    assert f"(mean distance {best:.3f} against {ours:.3f})" in page
    solids = ("sheet", "ellipse", "tube")
    forms_3d = {(c["unit"], c["centre"], c["scale"]) for c in cells.values() if c["object"] == "tube"}
    best_3d = min(_grid_mean(cells, *f, solids) for f in forms_3d)
    assert f"gives {best_3d:.3f} against our {_grid_mean(cells, 'm', 'centre of mass', 'radius', solids):.3f}" in page


def test_the_planar_torque_cell_quoted_is_the_committed_one():
    cell = _results("torque_forms.json")["cells"]["planar/cm/corner 11/1"]
    r = np.asarray(cell["r"])
    quoted = f"gives SDQM-MSV {r[0, 2]:.2f}, AGP-MSV {r[1, 2]:.2f}, MSV-VGW {r[2, 4]:.2f}"
    assert quoted in _page().replace("\n", " ")
    best_sdqm = next(c for c in cell["best"] if c["criterion"] == "sdqm")["ours"]
    assert f"AGP {best_sdqm['agp']:.0f} vs 609.3" in _page().replace("\n", " ")


def test_sheet_scale_numbers_are_the_committed_run():
    state = _results("sheet_scale.json")
    raw = state["forms"]["raw: L = 1 m, c = centre of mass"]["at_best_by_agp"]
    page = _page().replace("\n", " ")
    assert f"scaled by k = {state['k']:.3f}" in page
    assert f"LBW {raw['lbw']:.3f} (paper, Fig. 8b: 0.059), VGW {raw['vgw']:.4f} (0.0015) and MSV {raw['msv']:.3f}" in page
