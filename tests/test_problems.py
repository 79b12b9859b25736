import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt import problems

BUNDLED = sorted(p.stem for p in problems.PROBLEMS_DIR.glob("*.toml"))


def write(tmp_path, text, name="x.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


MINIMAL = """
description = "a test problem"
[part]
generator = "sheet"
"""


def test_bundled_directory_is_the_repository_problems_folder():
    assert problems.PROBLEMS_DIR == Path(go.__file__).resolve().parent.parent / "problems"
    assert {"sheet", "ellipse", "bowl", "tube", "planar", "bracket"} <= set(BUNDLED)


def test_list_problems_refuses_a_planar_that_is_not_a_bool():
    with pytest.raises(go.GraspoptError, match="planar: expected None, True or False"):
        go.list_problems(planar="no")


def test_planar_generators_make_planar_parts():
    from graspopt.planar import PlanarPart
    from graspopt.shapes import GENERATORS

    for name in problems.PLANAR_GENERATORS:
        assert isinstance(GENERATORS[name](), PlanarPart)


def test_list_names_every_bundled_file_with_a_one_line_description():
    listed = go.list_problems()
    assert sorted(listed) == BUNDLED
    for description in listed.values():
        assert description and "\n" not in description


@pytest.mark.parametrize("name", BUNDLED)
def test_every_bundled_problem_loads_with_sensible_values(name):
    problem = go.load_problem(name)
    assert isinstance(problem, go.Problem)
    assert problem.name == name and problem.description == go.list_problems()[name]
    # the listing's planar flag, read from the file, is the loaded part's
    assert (name in go.list_problems(planar=True)) == problem.planar != (name in go.list_problems(planar=False))
    assert problem.contact.contact in ("clamp", "point") and problem.contact.mu >= 0
    assert problem.search["n_clamps"] >= 2 and problem.search["m"] >= 1
    part = problem.part
    if problem.planar:
        assert problem.thickness is None and problem.contact.contact == "point"
        assert np.all(part.lengths > 0)
        return
    lengths = part.lengths
    assert np.all(np.diff(lengths) <= 0) and lengths[-1] >= part.thickness
    assert 0.05 <= lengths[0] <= 5.0  # parts a clamp fixture handles
    assert 0.5e-3 <= part.thickness <= 10e-3
    assert part.mass == pytest.approx(part.area * part.thickness * part.material.density)
    assert 0.1 <= part.mass <= 500.0
    assert problem.clamp_model().throat_depth > 0


def test_load_by_path_equals_load_by_name():
    by_name = go.load_problem("tube")
    by_path = go.load_problem(problems.PROBLEMS_DIR / "tube.toml")
    assert np.array_equal(by_name.part.mesh.vertices, by_path.part.mesh.vertices)
    assert by_path.path == problems.PROBLEMS_DIR / "tube.toml"


def test_documented_sizes():
    sheet = go.load_problem("sheet").part
    assert 450 <= len(sheet.mesh.faces) <= 600
    assert sheet.mass == pytest.approx(sheet.area * 0.002 * 7850.0)
    ellipse = go.load_problem("ellipse").part
    assert ellipse.lengths[:2] == pytest.approx([4.0, 2.0], rel=0.02)
    planar = go.load_problem("planar").part
    assert planar.points.shape == (355, 2) and planar.normals.shape == (355, 2)
    assert planar.corner.sum() == len(planar.outline)


def test_bracket_is_read_in_millimetres():
    problem = go.load_problem("bracket")
    assert problem.units == "mm"
    assert problem.thickness == pytest.approx(0.003)
    assert problem.part.mesh.extents[1] == pytest.approx(0.2)
    (load,) = problem.loads["point"]
    assert load["force"] == pytest.approx([-200.0, 0.0, 0.0])  # newtons are not scaled
    assert load["point"] == pytest.approx([0.02, 0.1, 0.155])
    # the load acts on the part: within a triangle's size of its surface
    _, distance, _ = trimesh.proximity.closest_point(problem.part.mesh, load["point"][None])
    assert distance[0] < 0.01
    assert problem.clamp_model().throat_depth == pytest.approx(0.05)


def test_defaults_of_a_minimal_problem(tmp_path):
    problem = go.load_problem(write(tmp_path, MINIMAL))
    assert problem.name == "x" and problem.units == "m"
    assert problem.thickness == go.DEFAULT_THICKNESS and problem.material.name == "steel"
    assert problem.contact == go.ContactModel("clamp", 0.5, 8)
    assert problem.loads == {"gravity": 1.0, "point": ()}
    assert problem.search == {"n_clamps": 3, "method": "optimize", "measure": "sdqm", "m": 300, "seed": None}
    assert problem.clamp_model() == go.ClampModel()
    assert problem.contact.kwargs() == {"contact": "clamp", "mu": 0.5, "cone_edges": 8}


def test_units_scale_generator_lengths_thickness_and_load_points(tmp_path):
    text = """
    description = "sheet in cm"
    units = "cm"
    [part]
    generator = "sheet"
    thickness = 0.2
    [part.params]
    width = 50.0
    [[loads.point]]
    force = [0, 0, -10]
    point = [10, 20, 0]
    """
    problem = go.load_problem(write(tmp_path, text))
    assert problem.part.mesh.extents[0] == pytest.approx(0.5)
    assert problem.thickness == pytest.approx(0.002)
    assert problem.loads["point"][0]["point"] == pytest.approx([0.1, 0.2, 0.0])


def test_custom_material_table(tmp_path):
    text = MINIMAL + """
    [part.material]
    name = "titanium"
    density = 4430.0
    youngs_modulus = 114e9
    poisson_ratio = 0.34
    yield_strength = 880e6
    """
    problem = go.load_problem(write(tmp_path, text))
    assert problem.material == go.Material("titanium", 4430.0, 114e9, 0.34, 880e6)
    assert problem.part.mass == pytest.approx(problem.part.area * go.DEFAULT_THICKNESS * 4430.0)


def test_a_mesh_file_next_to_the_toml(tmp_path):
    plate = trimesh.Trimesh([[0, 0, 0], [300, 0, 0], [300, 200, 0], [0, 200, 0]], [[0, 1, 2], [0, 2, 3]])
    plate.export(tmp_path / "plate.obj")
    text = """
    description = "a plate from a file"
    units = "mm"
    [part]
    file = "plate.obj"
    thickness = 1.5
    material = "aluminium"
    """
    problem = go.load_problem(write(tmp_path, text))
    assert problem.part.area == pytest.approx(0.06)
    assert problem.thickness == pytest.approx(0.0015)
    assert problem.part.mass == pytest.approx(0.06 * 0.0015 * 2700.0)


def test_a_toml_naming_a_mesh_gets_the_same_units_checks_as_the_mesh(tmp_path):
    # a 300 x 200 x 2 mm plate in millimetres; the TOML does not say so (default m): a 300 m part
    trimesh.creation.box([300, 200, 2]).export(tmp_path / "plate.stl")
    with pytest.raises(go.meshfile.UnitsError) as direct:
        go.Part.from_file(tmp_path / "plate.stl")
    path = write(tmp_path, "description = 'd'\n[part]\nfile = 'plate.stl'\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused, not warned
        with pytest.raises(ValueError) as caught:
            go.load_problem(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: [part] file: plate.stl: read as metres this is a 2000 mm thick")
    assert direct.value.problems == ["thicker than 25 mm", "larger than 10 m"] and "larger than 10 m" in message
    assert 'probably in millimetres: pass units = "mm" (at the top of the TOML)' in message
    assert message.endswith('pass part.trust_units = true with units = "m"')
    problem = go.load_problem(write(tmp_path, "description = 'd'\nunits = 'mm'\n[part]\nfile = 'plate.stl'\n"))
    assert problem.part.thickness == pytest.approx(2e-3) and problem.part.area == pytest.approx(0.06)
    trusted = go.load_problem(write(tmp_path, "description = 'd'\nunits = 'm'\n[part]\nfile = 'plate.stl'\n"
                                              "trust_units = true\n"))
    assert trusted.part.thickness == pytest.approx(2.0)
    with pytest.raises(ValueError, match=r"\[part\] trust_units: confirms the file's units: state them"):
        go.load_problem(write(tmp_path, "description = 'd'\n[part]\nfile = 'plate.stl'\ntrust_units = true\n"))
    with pytest.raises(ValueError, match=r"\[part\] trust_units: expected true or false, got"):
        go.load_problem(write(tmp_path, "description = 'd'\nunits = 'm'\n[part]\nfile = 'plate.stl'\ntrust_units = 1\n"))
    with pytest.raises(ValueError, match=r"\[part\] trust_units: only for a mesh file"):
        go.load_problem(write(tmp_path, MINIMAL + "trust_units = true\n"))


# -- every validation path ------------------------------------------------------------------
BAD = {
    "unknown top-level key": ("colour = 'red'\n" + MINIMAL, r"x.toml: colour: unknown key"),
    "unknown contact key": (MINIMAL + "[contact]\nfriction = 0.3\n", r"\[contact\] friction: unknown key"),
    "mu not a number": (MINIMAL + "[contact]\nmu = 'abc'\n", r"x.toml: \[contact\] mu: expected a number, got 'abc'"),
    "negative mu": (MINIMAL + "[contact]\nmu = -0.1\n", r"\[contact\] mu: must be >= 0"),
    "bad contact model": (MINIMAL + "[contact]\nmodel = 'glue'\n", r"\[contact\] model: expected one of"),
    "cone edges float": (MINIMAL + "[contact]\ncone_edges = 8.5\n", r"\[contact\] cone_edges: expected an integer"),
    "cone edges too few": (MINIMAL + "[contact]\ncone_edges = 2\n", r"\[contact\] cone_edges: must be >= 3"),
    "missing description": ("[part]\ngenerator = 'sheet'\n", r"x.toml: missing field 'description'"),
    "description not a string": ("description = 3\n[part]\ngenerator = 'sheet'\n", r"description: expected a string"),
    "missing part": ("description = 'd'\n", r"x.toml: missing field 'part'"),
    "part not a table": ("description = 'd'\npart = 'sheet'\n", r"\[part\]: expected a table"),
    "neither generator nor file": ("description = 'd'\n[part]\nthickness = 0.002\n", r"\[part\] missing field: give exactly one of 'generator' or 'file'"),
    "both generator and file": (MINIMAL + "file = 'a.stl'\n", r"exactly one of 'generator' or 'file'"),
    "unknown generator": ("description = 'd'\n[part]\ngenerator = 'teapot'\n", r"\[part\] generator: unknown generator 'teapot'; known: \['bowl', 'bracket'"),
    "unknown part key": (MINIMAL + "colour = 'red'\n", r"\[part\] colour: unknown key; expected one of \['body', 'file', 'generator'"),
    "bad units": ("description = 'd'\nunits = 'furlong'\n[part]\ngenerator = 'sheet'\n", r"x.toml: units: unknown unit 'furlong'"),
    "units not a string": ("description = 'd'\nunits = 1\n[part]\ngenerator = 'sheet'\n", r"units: expected a string"),
    "thickness not a number": (MINIMAL + "thickness = 'thin'\n", r"\[part\] thickness: expected a number, got 'thin'"),
    "thickness zero": (MINIMAL + "thickness = 0.0\n", r"\[part\] thickness: must be positive"),
    "unknown material": (MINIMAL + "material = 'unobtainium'\n", r"\[part\] material: unknown preset 'unobtainium'"),
    "material missing density": (MINIMAL + "[part.material]\nyoungs_modulus = 1e9\npoisson_ratio = 0.3\n", r"\[part.material\] missing field 'density'"),
    "material bad poisson": (MINIMAL + "[part.material]\ndensity = 1e3\nyoungs_modulus = 1e9\npoisson_ratio = 0.7\n", r"\[part.material\] material.poisson_ratio"),
    "unknown generator parameter": (MINIMAL + "[part.params]\nradius = 2.0\n", r"\[part.params\] radius: unknown parameter of generator 'sheet'"),
    "generator parameter wrong type": (MINIMAL + "[part.params]\nwidth = 'wide'\n", r"\[part.params\] width: expected a number, got 'wide'"),
    "generator rejects the value": (MINIMAL + "[part.params]\nwidth = -1.0\n", r"\[part.params\] width: must be a positive"),
    "generator required parameter": ("description = 'd'\n[part]\ngenerator = 'random_part'\n", r"\[part.params\] missing field 'seed'"),
    "body for a generator": (MINIMAL + "body = 'largest'\n", r"\[part\] body: only for a mesh file"),
    "missing mesh file": ("description = 'd'\n[part]\nfile = 'nothing.stl'\n", r"\[part\] file: no such mesh file"),
    "params for a file": ("description = 'd'\n[part]\nfile = 'nothing.stl'\n[part.params]\nwidth = 1.0\n", r"\[part\] params: only for a generator"),
    "planar with thickness": ("description = 'd'\n[part]\ngenerator = 'planar_polygon'\nthickness = 0.002\n", r"\[part\] thickness: a planar part has no thickness"),
    "planar with clamps": ("description = 'd'\n[part]\ngenerator = 'planar_polygon'\n[contact]\nmodel = 'clamp'\n", r"\[contact\] model: expected one of \['point'\]"),
    "unknown clamp key": (MINIMAL + "[clamp]\njaw_length = 0.1\n", r"\[clamp\] jaw_length: unknown key"),
    "clamp value rejected": (MINIMAL + "[clamp]\nthroat_depth = -0.1\n", r"\[clamp\]: .*throat_depth"),
    "negative gravity": (MINIMAL + "[loads]\ngravity = -1.0\n", r"\[loads\] gravity: must be >= 0"),
    "point load not a list": (MINIMAL + "[loads]\npoint = 3\n", r"\[loads\] point: expected an array of tables"),
    "point load missing force": (MINIMAL + "[[loads.point]]\npoint = [0, 0, 0]\n", r"\[loads.point\[0\]\] missing field 'force'"),
    "point load short vector": (MINIMAL + "[[loads.point]]\nforce = [0, 1]\npoint = [0, 0, 0]\n", r"\[loads.point\[0\]\] force: expected a list of 3 finite numbers"),
    "point load unknown key": (MINIMAL + "[[loads.point]]\nforce = [0, 0, 1]\npoint = [0, 0, 0]\nmoment = [0, 0, 0]\n", r"\[loads.point\[0\]\] moment: unknown key"),
    "unknown search key": (MINIMAL + "[search]\nclamps = 3\n", r"\[search\] clamps: unknown key"),
    "search n_clamps float": (MINIMAL + "[search]\nn_clamps = 3.0\n", r"\[search\] n_clamps: expected an integer"),
    "search n_clamps too few": (MINIMAL + "[search]\nn_clamps = 1\n", r"\[search\] n_clamps: must be >= 2"),
    "search bad method": (MINIMAL + "[search]\nmethod = 'guess'\n", r"\[search\] method: expected one of \['optimize', 'sample', 'exhaustive'\]"),
    "search bad measure": (MINIMAL + "[search]\nmeasure = 'beauty'\n", r"\[search\] measure: expected one of"),
    "search m zero": (MINIMAL + "[search]\nm = 0\n", r"\[search\] m: must be >= 1"),
    "search seed negative": (MINIMAL + "[search]\nseed = -4\n", r"\[search\] seed: must be >= 0"),
    "search seed bool": (MINIMAL + "[search]\nseed = true\n", r"\[search\] seed: expected an integer"),
    "invalid toml": ("description = 'd\n", r"x.toml: invalid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_invalid_problem_files_name_the_bad_key(tmp_path, case):
    text, message = BAD[case]
    path = write(tmp_path, text)
    with pytest.raises(ValueError, match=message):
        go.load_problem(path)


NON_FINITE = {
    "nan in a point load": ("[[loads.point]]\nforce = [0, nan, 0]\npoint = [0, 0, 0]\n", r"\[loads.point\[0\]\] force: .*nan.* at force\[1\]"),
    "inf load point": ("[[loads.point]]\nforce = [0, 0, 1]\npoint = [inf, 0, 0]\n", r"\[loads.point\[0\]\] point: .*inf"),
    "second point load": ("[[loads.point]]\nforce = [0, 0, 1]\npoint = [0, 0, 0]\n[[loads.point]]\nforce = [-inf, 0, 1]\npoint = [0, 0, 0]\n", r"\[loads.point\[1\]\] force: "),
    "inf mu": ("[contact]\nmu = inf\n", r"\[contact\] mu: expected finite numbers, got inf"),
    "nan gravity": ("[loads]\ngravity = nan\n", r"\[loads\] gravity: .*nan"),
    "generator parameter": ("[part.params]\nwidth = -inf\n", r"\[part.params\] width: .*-inf"),
    "clamp": ("[clamp]\nthroat_depth = nan\n", r"\[clamp\] throat_depth: .*nan"),
    "clamp body size": ("[clamp]\nbody_size = [0.06, inf, 0.1]\n", r"\[clamp\] body_size: .* at body_size\[1\]"),
    "material": ("[part.material]\ndensity = nan\nyoungs_modulus = 1e9\npoisson_ratio = 0.3\n", r"\[part.material\] density: .*nan"),
}


@pytest.mark.parametrize("case", sorted(NON_FINITE))
def test_non_finite_numbers_anywhere_are_refused_naming_file_table_and_key(tmp_path, case):
    extra, message = NON_FINITE[case]
    path = write(tmp_path, MINIMAL + extra)
    with pytest.raises(ValueError, match=message) as error:
        go.load_problem(path)
    assert str(error.value).startswith(f"{path}: [")


def test_top_level_non_finite_is_refused(tmp_path):
    path = write(tmp_path, "scale = nan\n" + MINIMAL)
    with pytest.raises(ValueError, match=r"x.toml: scale: expected finite numbers"):
        go.load_problem(path)


def test_a_throat_deeper_than_the_part_warns_of_a_unit_mistake(tmp_path):
    # a 0.3 m wide sheet in mm; the clamp's 100 (meant as mm) is read as 100 m
    text = """
    description = "small sheet"
    units = "mm"
    [part]
    generator = "sheet"
    [part.params]
    width = 300.0
    [clamp]
    throat_depth = {depth}
    """
    with pytest.warns(UserWarning, match=r"\[clamp\] throat_depth: 5 m exceeds the part's largest length 0.3"):
        go.load_problem(write(tmp_path, text.format(depth=5.0)))
    # past the clamp-size limit (10 m) it is an error that says to check the units
    with pytest.raises(go.GraspoptError, match=r"\[clamp\]: throat_depth: 100.0 m is more than the limit.*check the units"):
        go.load_problem(write(tmp_path, text.format(depth=100.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        problem = go.load_problem(write(tmp_path, text.format(depth=0.1)))
    assert problem.clamp_model().throat_depth == 0.1


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_problems_load_without_warnings(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        go.load_problem(name)


def test_error_messages_start_with_the_file(tmp_path):
    path = write(tmp_path, MINIMAL + "[contact]\nmu = 'abc'\n")
    with pytest.raises(ValueError) as error:
        go.load_problem(path)
    assert str(error.value) == f"{path}: [contact] mu: expected a number, got 'abc'"


def test_a_bad_mesh_file_is_reported_with_the_key(tmp_path):
    (tmp_path / "junk.stl").write_text("not a mesh at all")
    path = write(tmp_path, "description = 'd'\n[part]\nfile = 'junk.stl'\n")
    with pytest.raises(ValueError, match=r"\[part\] file: "):
        go.load_problem(path)


def test_unknown_names_and_missing_files():
    with pytest.raises(ValueError, match=r"no such file or bundled problem; bundled: \['bowl'"):
        go.load_problem("teapot")
    with pytest.raises(ValueError, match="no such problem file"):
        go.load_problem("/nonexistent/dir/problem.toml")


# -- hostile problem files (issue 18): errors naming the file, never a traceback ----------


@pytest.mark.parametrize(
    "text, match",
    [
        ("a = " + "[" * 5000 + "]" * 5000, "nested deeper"),  # was: RecursionError
        (MINIMAL + "[loads]\ngravity = " + "9" * 400 + "\n", "too large"),  # was: OverflowError
        (MINIMAL + "[contact]\ncone_edges = 100000\n", r"\[contact\] cone_edges: .*limit of 1024"),
        (MINIMAL + "[contact]\nmu = 1e-9\n", r"\[contact\] mu: .*\[0.001, 1000\]"),
        (MINIMAL + "[contact]\nmu = 1e308\n", r"\[contact\] mu: .*friction range"),
        (MINIMAL + "[contact]\nmu = true\n", r"\[contact\] mu: expected a number, got"),
        (MINIMAL + "[search]\nm = 1000000000\n", r"\[search\] m: 1000000000 is more than the limit of 10000000"),
        (MINIMAL + "[search]\nn_clamps = 1000000\n", r"\[search\] n_clamps: .*limit of 100"),
        (MINIMAL + "[part.params]\nn_faces = 100000000\n", r"n_faces: 100000000 is more than the limit of 200000"),
        (MINIMAL + "[part.params]\nwidth = 1e300\n", r"width: 1e\+300 is outside the generators' range"),
        (MINIMAL + "thickness = 5.0\n", r"\[part\] thickness: 5.0 m is not smaller than the part itself"),
        (MINIMAL + "[clamp]\njaw_width = 1e15\n", r"\[clamp\]: jaw_width: .*limit of 10 m"),
    ],
)
def test_hostile_problem_files_are_refused_naming_the_file(tmp_path, text, match):
    path = write(tmp_path, text, name="hostile.toml")
    with pytest.raises(go.GraspoptError, match=match) as error:
        go.load_problem(path)
    assert "hostile.toml" in str(error.value)


def test_a_non_utf8_problem_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('description = "tôle"\n[part]\ngenerator = "sheet"\n'.encode("latin-1"))
    with pytest.raises(go.GraspoptError, match=r"latin1.toml: not UTF-8 .*save the file as UTF-8"):
        go.load_problem(path)


def test_planar_point_count_is_capped(tmp_path):
    text = 'description = "x"\n[part]\ngenerator = "planar_polygon"\n[part.params]\nn_points = 1e9\n'
    with pytest.raises(go.GraspoptError, match=r"hostile.toml.*n_points: .*limit of 100000"):
        go.load_problem(write(tmp_path, text, name="hostile.toml"))


def test_load_source_loads_bundled_problems_and_mesh_files(tmp_path):
    part, problem, note = problems.load_source("sheet")
    assert problem.name == "sheet" and note == ""
    path = tmp_path / "plate.stl"
    go.shapes.sheet(width=100.0).export(path)
    part, problem, note = problems.load_source({"target": str(path), "units": "mm", "thickness": 2.0})
    assert problem is None and part.mesh.extents[0] == pytest.approx(0.1)
    assert problems.load_source(str(tmp_path / "missing.stl"))[2].startswith("part")



from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fuzz import FUZZ_EXAMPLES  # noqa: E402

_TOML_VALUES = st.sampled_from(
    ["1", "-1", "0", "1e300", "-1e300", "1e-300", "nan", "inf", "true", '"x"', '""', "[]", "[1, 2]", "[1, 2, 3]",
     "[[1]]", "{}", "{ a = 1 }", "9" * 30, "0.5", "3", "100000000", "1.5", '"sheet"', '"planar_polygon"', '"point"']
)
_TOML_KEYS = st.sampled_from(
    ["description", "units", "name", "generator", "file", "thickness", "material", "mu", "cone_edges", "model",
     "throat_depth", "jaw_width", "body_size", "gravity", "n_clamps", "m", "seed", "method", "measure",
     "width", "n_faces", "n_points", "length", "force", "point", "params"]
)
_TOML_TABLES = st.sampled_from(["", "[part]", "[part.params]", "[contact]", "[clamp]", "[loads]", "[search]", "[[loads.point]]"])


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(
    lines=st.lists(st.tuples(_TOML_TABLES, _TOML_KEYS, _TOML_VALUES), max_size=6),
    noise=st.binary(max_size=20),
)
def test_fuzz_problem_files_raise_only_graspopt_errors(tmp_path_factory, lines, noise):
    text = 'description = "fuzz"\n'
    for table, key, value in lines:
        text += f"{table}\n{key} = {value}\n"
    if not lines:
        text += '[part]\ngenerator = "sheet"\n'
    path = tmp_path_factory.mktemp("toml") / "fuzz.toml"
    path.write_bytes(text.encode() + (noise if len(noise) % 3 == 0 else b""))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            problem = go.load_problem(path)
        except go.GraspoptError as error:
            assert "fuzz.toml" in str(error), error
            return
    assert problem.part is not None


def test_loads_beyond_their_physical_range_name_the_key(tmp_path):
    """gravity or a force of 1e300 was "use larger units", naming no key (issue 32)."""
    from graspopt.problems import MAX_GRAVITY, MAX_POINT_FORCE

    for table, message in (("[loads]\ngravity = 1e300\n",
                            rf"\[loads\] gravity: 1e\+300 is more than the limit of {MAX_GRAVITY:g}"),
                           ("[[loads.point]]\nforce = [0, 2e9, 0]\npoint = [0, 0, 0]\n",
                            r"\[loads.point\[0\]\] force: .* beyond the limit of 1e\+09 N")):
        path = tmp_path / "loads.toml"
        path.write_text(MINIMAL + table)
        with pytest.raises(go.GraspoptError, match=message):
            go.load_problem(path)
    assert MAX_POINT_FORCE == 1e9
