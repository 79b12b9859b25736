import contextlib
import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import graspopt as go
from graspopt.cli import main


def run_process(*args, cwd=None):
    """The command line as a user starts it: a new interpreter running ``python -m graspopt.cli``."""
    return subprocess.run([sys.executable, "-m", "graspopt.cli", *args], capture_output=True, text=True, cwd=cwd)


def run(*args, cwd=None):
    """The command line's ``main`` in this process (the start-up of a new interpreter proves nothing
    more than :func:`run_process` does once); the same fields as a finished subprocess."""
    stdout, stderr = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                code = main(list(args))
            except SystemExit as exit_:  # argparse's usage errors
                code = exit_.code if isinstance(exit_.code, int) else 2
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["graspopt", *args], code, stdout.getvalue(), stderr.getvalue())


def check_plan_json(path, part, n_clamps):
    data = json.loads(path.read_text())
    assert data["feasible"] is True and data["force_closure"] is True
    points = np.array(data["grasp"]["points"])
    assert points.shape == (n_clamps, 3)
    assert data["qualities"]["sdqm"] == pytest.approx(go.sdqm(points, part.lengths), rel=1e-9)
    closing = np.array(data["forces"]["closing"])
    assert data["forces"]["status"].startswith("optimal") and np.all(closing >= 0) and closing.max() > 0
    # the default verdict: forces sized for twice the weight in any orientation
    assert data["margin"] == pytest.approx(2.0, rel=1e-4) and data["verdict"]["status"] == "PASS"
    assert len(data["clamps"]) == n_clamps and data["clamp_model"]["name"]
    return data


def test_plan_bundled_problem_end_to_end(tmp_path):
    out, figure = tmp_path / "plan.json", tmp_path / "plan.png"
    done = run_process("plan", "sheet", "--clamps", "4", "--out", str(out), "--figure", str(figure), "--no-stress")
    assert done.returncode == 0, done.stderr
    assert "closing force" in done.stdout
    check_plan_json(out, go.load_problem("sheet").part, 4)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_real_mesh_end_to_end(tmp_path, realparts):
    out = tmp_path / "bracket.json"
    mesh = realparts / "l_bracket_m.stl"
    done = run("plan", str(mesh), "--clamps", "3", "--method", "sample", "--out", str(out), "--no-stress")
    assert done.returncode == 0, done.stderr
    check_plan_json(out, go.Part.from_file(mesh), 3)


def test_measures_of_a_written_plan(tmp_path):
    out = tmp_path / "plan.json"
    assert main(["plan", "sheet", "--clamps", "3", "--method", "sample", "--out", str(out), "--no-stress", "--quiet"]) == 0
    done = run("measures", str(out), "--json")
    assert done.returncode == 0, done.stderr
    values = json.loads(done.stdout)
    plan = go.Plan.from_json(out)
    assert values["sdqm"] == pytest.approx(plan.qualities["sdqm"])
    assert values["lbw"] == pytest.approx(go.lbw(plan.grasp))
    assert values["force_closure"] is True


def test_measures_of_hand_written_grasps(tmp_path, capsys):
    grasp = tmp_path / "grasp.json"
    grasp.write_text(json.dumps({"points": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "normals": [[0, 0, 1]] * 3,
                                 "lengths": [1, 1, 0.002]}))
    assert main(["measures", str(grasp), "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    assert values["agp"] == pytest.approx(0.5)
    faces = tmp_path / "faces.json"
    faces.write_text(json.dumps({"problem": "sheet", "faces": [1, 100, 300]}))
    assert main(["measures", str(faces)]) == 0


def test_problems_and_info(realparts, capsys):
    assert main(["problems"]) == 0
    assert "ellipse" in capsys.readouterr().out
    assert main(["info", str(realparts / "tray_bottom_plate_mm.stl"), "--units", "mm"]) == 0
    assert "thin" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, message",
    [
        (["plan", "no_such_part.stl", "--clamps", "3"], "no_such_part.stl"),
        (["plan", "ellipsoid", "--clamps", "3"], "not a bundled problem"),
        (["plan", "sheet", "--clamps", "1"], "--clamps"),
        (["plan", "sheet", "--clamps", "3", "--measure", "best"], "measure"),
        (["measures", "missing.json"], "missing.json"),
    ],
)
def test_bad_input_exits_2_and_names_it(tmp_path, args, message):
    out = tmp_path / "plan.json"
    done = run(*args, "--out", str(out)) if args[0] == "plan" else run(*args)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_mesh_in_wrong_units_exits_2(tmp_path, realparts):
    out = tmp_path / "plan.json"
    done = run("plan", str(realparts / "l_bracket_m.stl"), "--units", "mm", "--clamps", "3", "--out", str(out))
    assert done.returncode == 2
    assert "units" in done.stderr and "l_bracket_m.stl" in done.stderr
    assert not list(tmp_path.iterdir())


def test_malformed_grasp_json_exits_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert run("measures", str(bad)).returncode == 2
    bad.write_text(json.dumps({"points": [[0, 0, 0], [1, 0, 0]]}))
    done = run("measures", str(bad))
    assert done.returncode == 2 and "normals" in done.stderr


def test_no_feasible_grasp_exits_1(tmp_path):
    problem = tmp_path / "tiny.toml"
    problem.write_text(
        'name = "tiny"\ndescription = "a sheet too large for a tiny clamp"\n'
        '[part]\ngenerator = "sheet"\n[clamp]\nthroat_depth = 0.001\n'
    )
    out = tmp_path / "plan.json"
    done = run("plan", str(problem), "--clamps", "3", "--method", "sample", "--no-stress", "--out", str(out))
    assert done.returncode == 1, done.stderr
    assert "no feasible grasp" in done.stderr and "Traceback" not in done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith("FAIL") and "reach" in last
    assert "binding: reach" in done.stdout and "deeper throat" in done.stdout  # what to change
    written = json.loads(out.read_text())  # the nearest grasp, to look at, marked as failed
    assert written["verdict"]["status"] == "FAIL" and written["feasible"] is False
    assert written["diagnosis"]["binding"] == "reach"


def test_clamps_that_cannot_hold_the_loads_exit_1(tmp_path):
    out = tmp_path / "plan.json"
    done = run("plan", "sheet", "--clamps", "3", "--method", "sample", "--no-stress", "--max-force", "0.001",
               "--out", str(out))
    assert done.returncode == 1
    assert "cannot hold" in done.stderr
    assert json.loads(out.read_text())["forces"]["status"].startswith("infeasible")


@pytest.mark.parametrize("option", [["--units", "mm"], ["--thickness", "1"], ["--material", "unobtainium"],
                                    ["--body", "largest"]])
def test_mesh_options_are_refused_for_problems(option):
    done = run("plan", "sheet", "--clamps", "3", *option)
    assert done.returncode == 2 and option[0] in done.stderr


def test_missing_output_folder_is_refused_before_planning(tmp_path):
    done = run("plan", "sheet", "--clamps", "3", "--out", str(tmp_path / "no" / "such" / "plan.json"))
    assert done.returncode == 2 and "--out" in done.stderr and "does not exist" in done.stderr


@pytest.mark.parametrize(
    "content, message",
    [("3", "JSON object"), ('{"points": [[0,0,0],[1,0,0]], "normals": [[0,0,1],[0,0,1]], "cone_edges": null}',
                            "cone_edges"),
     ('{"problem": 5, "faces": [1, 2, 3]}', "problem")],
)
def test_malformed_measures_input_exits_2(tmp_path, content, message):
    bad = tmp_path / "grasp.json"
    bad.write_text(content)
    done = run("measures", str(bad))
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr


def test_measures_on_the_planar_problem(tmp_path, capsys):
    grasp = tmp_path / "planar.json"
    grasp.write_text(json.dumps({"problem": "planar", "faces": [5, 120, 240]}))
    assert main(["measures", str(grasp), "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    planar = go.load_problem("planar").part
    assert values["sdqm"] == pytest.approx(go.sdqm(planar.points[[5, 120, 240]], planar.lengths))


def test_output_path_that_is_a_folder_is_refused_before_planning(tmp_path):
    done = run("plan", "sheet", "--clamps", "3", "--out", str(tmp_path))
    assert done.returncode == 2 and "is a directory" in done.stderr and "Traceback" not in done.stderr


def test_an_output_never_replaces_an_input_or_a_device(tmp_path, realparts):
    mesh = tmp_path / "part.stl"
    mesh.write_bytes((realparts / "l_bracket_m.stl").read_bytes())
    before = mesh.read_bytes()
    done = run("plan", str(mesh), "--clamps", "3", "--out", str(mesh))
    assert done.returncode == 2 and "input" in done.stderr and mesh.read_bytes() == before
    done = run("plan", "sheet", "--clamps", "3", "--out", str(tmp_path / "x"), "--figure", str(tmp_path / "x"))
    assert done.returncode == 2 and "--figure" in done.stderr and not (tmp_path / "x").exists()
    done = run("plan", "sheet", "--clamps", "3", "--out", "/dev/null")
    assert done.returncode == 2 and "/dev/null" in done.stderr
    import stat, os

    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_auto_clamps_small_clamp_and_quiet(tmp_path, realparts):
    out = tmp_path / "plan.json"
    done = run("plan", str(realparts / "l_bracket_m.stl"), "--clamps", "auto", "--clamp", "small", "--method", "sample",
               "--no-stress", "--quiet", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""  # --quiet: nothing but errors
    data = json.loads(out.read_text())
    assert data["clamp_model"]["name"] == "small clamp" and len(data["clamps"]) == 3  # the fewest: 3
    assert data["units"] == "m" and data["verdict"]["status"] == "PASS"
    loud = run("plan", "sheet", "--clamps", "3", "--method", "sample", "--no-stress")
    assert "graspopt: 3 clamps" in loud.stderr and loud.stdout.strip().splitlines()[-1].startswith("PASS")


def test_several_bodies_in_command_line_words(realparts):
    done = run("plan", str(realparts / "camera_bracket_2bodies_mm.stl"), "--units", "mm", "--clamps", "3")
    assert done.returncode == 2 and "--body" in done.stderr and "body=" not in done.stderr
    done = run("plan", str(realparts / "camera_bracket_2bodies_mm.stl"), "--units", "mm", "--body", "largest")
    assert done.returncode == 2 and "ambiguous" in done.stderr
    listed = run("info", str(realparts / "fender_3bodies_m.stl"))
    assert listed.returncode == 0 and all(f"   {i}  " in listed.stdout for i in range(3))
    done = run("plan", str(realparts / "fender_3bodies_m.stl"), "--body", "all", "--clamps", "3", "--method",
               "sample", "--no-stress")
    assert done.returncode == 0, done.stderr


def test_version_from_a_new_interpreter():
    done = run_process("--version")
    assert done.returncode == 0 and done.stdout.startswith("graspopt ") and done.stdout.split()[1][0].isdigit()


def test_listing_the_problems_imports_no_mesh_or_collision_library():
    """``graspopt problems`` reads the bundled files only: trimesh, fcl and scipy.spatial stay unloaded."""
    code = ("import sys; from graspopt.cli import main; main(['problems']); "
            "print(sorted(m for m in ('trimesh', 'fcl', 'scipy.spatial', 'numba') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "planar (point fingers" in done.stdout and "sheet" in done.stdout
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_a_limit_that_looks_like_si_units_is_warned_about():
    # warned before any planning (here the plan then stops on m = 0, exit 2)
    done = run("plan", "sheet", "--clamps", "3", "--method", "sample", "--m", "0", "--max-deflection", "0.001")
    assert "warning: --max-deflection 0.001 mm is tiny; the option is in mm" in done.stderr
    done = run("plan", "sheet", "--clamps", "3", "--method", "sample", "--m", "0", "--max-stress", "200e-6")
    assert "warning: --max-stress 0.0002 MPa is tiny; the option is in MPa" in done.stderr
    done = run("plan", "sheet", "--clamps", "3", "--method", "sample", "--m", "0", "--max-deflection", "2")
    assert "warning" not in done.stderr and done.returncode == 2


def test_figure_coloured_by_stress(tmp_path):
    figure = tmp_path / "plan.png"
    done = run("plan", "sheet", "--clamps", "3", "--figure", str(figure), "--figure-field", "stress", "--quiet")
    assert done.returncode == 0, done.stderr
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    done = run("plan", "sheet", "--clamps", "3", "--figure", str(figure), "--figure-field", "sag", "--no-stress")
    assert done.returncode == 2 and "--figure-field" in done.stderr
