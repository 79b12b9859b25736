"""Sizes of the fuzz tests, and the generated corpus of bad inputs of the command line.

Sizes
-----
CI runs every fuzz test with ``FUZZ_EXAMPLES`` (default 100) examples, all of them together in
well under a minute; ``GRASPOPT_FUZZ_EXAMPLES=2000 pytest tests -k fuzz`` is the local run.

The corpus
----------
:func:`corpus` generates the bad-input families of issue 32 as :class:`Case` records: files to
write (meshes, problem TOMLs, grasp and plan JSONs), the command line to run on them, the
*expected class* of the outcome and the words its message must hold:

* ``"error"``: a clean refusal, exit 2, whose message names every word of ``names`` (the file,
  the key, the option): anything else is *silent wrong* (exit 0 or 1) or *misleading* (exit 2
  without the name);
* ``"result"``: exit 0 or 1 (a PASS or a FAIL plan, a report, the measures);
* ``"any"``: random mutations whose validity is not known in advance: a result, or a clean
  refusal naming the file.

Every family has fixed cases (each known bad input, with the key it must name) and seeded
random mutations of valid files, ``size`` cases in all (at least the fixed ones).
``tests/test_fuzz.py`` runs them; the outcomes it counts are tracebacks, crashes (the run
dies), hangs (longer than :data:`CASE_TIMEOUT`), silent wrong and misleading.
"""

from __future__ import annotations

import dataclasses
import json
import os
import random

FUZZ_EXAMPLES = int(os.environ.get("GRASPOPT_FUZZ_EXAMPLES", "100"))

#: Seconds after which a case counts as a hang.
CASE_TIMEOUT = 120

__all__ = ["FUZZ_EXAMPLES", "CASE_TIMEOUT", "Case", "corpus", "PLAN_ARGS"]

#: The plan whose JSON the plan-JSON family mutates (written once by the test).
PLAN_ARGS = ["plan", "sheet", "--clamps", "3", "--method", "sample", "--m", "10", "--no-stress", "--quiet"]


@dataclasses.dataclass
class Case:
    """One run of the command line on generated files.

    ``files`` maps a file name to its bytes (``None``: a directory, ``"fifo"``: a named pipe);
    ``argv`` and ``names`` may hold ``{dir}``, the folder the files are written in.
    """

    family: str
    label: str
    files: dict
    argv: list
    expect: str
    names: tuple = ()


# -- meshes -------------------------------------------------------------------------------------
def _obj(vertices, faces):
    lines = [f"v {x} {y} {z}" for x, y, z in vertices] + [f"f {a} {b} {c}" for a, b, c in faces]
    return ("\n".join(lines) + "\n").encode()


_SQUARE = [(0, 0, 0), (0.3, 0, 0), (0.3, 0.2, 0), (0, 0.2, 0), (0.15, 0.1, 0)]
_SQUARE_FACES = [(1, 2, 5), (2, 3, 5), (3, 4, 5), (4, 1, 5)]


def _scaled(scale):
    return [(x * scale, y * scale, z * scale) for x, y, z in _SQUARE]


def _mesh_cases():
    good = _obj(_SQUARE, _SQUARE_FACES)
    bad = {
        "empty.obj": b"",
        "text.stl": b"solid x\nendsolid x\n",
        "truncated.stl": b"\0" * 80 + (100).to_bytes(4, "little") + b"\0" * 60,
        "nan.obj": _obj([(float("nan"), 0, 0)] + _SQUARE[1:], _SQUARE_FACES),
        "huge.obj": _obj(_scaled(1e20), _SQUARE_FACES),
        "tiny.obj": _obj(_scaled(1e-200), _SQUARE_FACES),
        "index.obj": _obj(_SQUARE, [(1, 2, 99)]),
        "binary.ply": bytes(range(256)) * 4,
        "unknown.xyz": good,
        "one_face.obj": _obj(_SQUARE[:3], [(1, 1, 2)]),
    }
    for name, content in bad.items():
        yield Case("mesh", name, {name: content}, ["info", "{dir}/" + name], "error", (name,))
    for name, content in (("adir.stl", None), ("pipe.stl", "fifo")):
        yield Case("mesh", name, {name: content}, ["info", "{dir}/" + name], "error", (name,))
    yield Case("mesh", "missing", {}, ["info", "{dir}/missing.stl"], "error", ("missing.stl",))
    # a part of 300 mm read as metres: the advice in the command line's words, not Python's units=
    yield Case("mesh", "mm read as m", {"mm.obj": _obj(_scaled(1000), _SQUARE_FACES)}, ["info", "{dir}/mm.obj"],
               "error", ("mm.obj", "--units mm"))
    yield Case("mesh", "good.obj", {"good.obj": good}, ["info", "{dir}/good.obj"], "result")
    yield Case("mesh", "latin-1 comment", {"l.obj": "# caf\xe9\n".encode("latin-1") + good}, ["info", "{dir}/l.obj"],
               "result")  # a comment's bytes are not read
    yield Case("mesh", "good mm", {"good.obj": _obj(_scaled(1000), _SQUARE_FACES)},
               ["info", "{dir}/good.obj", "--units", "mm"], "result")


def _mesh_mutations(rng, count):
    good = _obj(_SQUARE, _SQUARE_FACES)
    for k in range(count):
        data = bytearray(good)
        for _ in range(rng.randint(1, 8)):
            position = rng.randrange(len(data))
            choice = rng.random()
            if choice < 0.4:
                data[position] = rng.choice(b"0123456789.-e nfv/\n")
            elif choice < 0.7:
                del data[position:position + rng.randint(1, 6)]
            else:
                data[position:position] = rng.choice([b"1e308", b"nan", b"-0", b"f 1 1 1\n", b"v 1e-300 0 0\n", b"\0"])
        name = f"mutated{k}.obj"
        yield Case("mesh", name, {name: bytes(data)}, ["info", "{dir}/" + name], "any", (name,))


# -- problem TOMLs ------------------------------------------------------------------------------
_TOML = """description = "fuzz"
[part]
generator = "sheet"
thickness = 0.002
{part_extra}
[part.params]
width = 0.5
n_faces = 120
{tables}
"""

#: (label, TOML text put in the part table / as extra tables, the words the message must name)
_TOML_BAD = [
    ("yield -1", "", "[part.material]\ndensity = 7850\nyoungs_modulus = 2e11\npoisson_ratio = 0.3\nyield_strength = -1",
     ("yield_strength", "1e+11")),
    ("E 1e-300", "", "[part.material]\ndensity = 7850\nyoungs_modulus = 1e-300\npoisson_ratio = 0.3",
     ("youngs_modulus", "1e+13")),
    ("density true", "", "[part.material]\ndensity = true\nyoungs_modulus = 2e11\npoisson_ratio = 0.3", ("density",)),
    ("poisson 0.7", "", "[part.material]\ndensity = 7850\nyoungs_modulus = 2e11\npoisson_ratio = 0.7", ("poisson_ratio",)),
    ("clamp 1e-100", "", "[clamp]\nthroat_depth = 1e-100", ("throat_depth", "0.0001")),
    ("clamp 1e15", "", "[clamp]\njaw_width = 1e15", ("jaw_width", "10 m")),
    ("gravity 1e300", "", "[loads]\ngravity = 1e300", ("gravity", "1000")),
    ("force 1e300", "", "[[loads.point]]\nforce = [1e300, 0, 0]\npoint = [0, 0, 0]", ("force", "1e+09")),
    ("force true", "", "[[loads.point]]\nforce = [true, 0, 0]\npoint = [0, 0, 0]", ("force",)),
    ("gravity -1", "", "[loads]\ngravity = -1", ("gravity",)),
    ("n_clamps 1000", "", "[search]\nn_clamps = 1000", ("n_clamps",)),
    ("m 0", "", "[search]\nm = 0", ("[search] m",)),
    ("mu -1", "", "[contact]\nmu = -1", ("mu",)),
    ("mu 1e-9", "", "[contact]\nmu = 1e-9", ("mu",)),
    ("cone_edges 1", "", "[contact]\ncone_edges = 1", ("cone_edges",)),
    ("unknown key", "colour = 1", "", ("colour",)),
    ("thickness string", "", "", ()),  # filled below
    ("thickness -1", "", "", ()),
    ("width 1e-300", "", "", ()),
    ("nan", "", "[loads]\ngravity = nan", ("gravity",)),
    ("inf", "", "[loads]\ngravity = inf", ("gravity",)),
    ("method", "", "[search]\nmethod = \"magic\"", ("method",)),
    ("material preset", 'material = "cheese"', "", ("material",)),
]


def _toml_text(part_extra="", tables=""):
    return _TOML.format(part_extra=part_extra, tables=tables)


def _toml_cases():
    for label, part_extra, tables, names in _TOML_BAD:
        text = _toml_text(part_extra, tables)
        if label == "thickness string":
            text, names = text.replace("thickness = 0.002", 'thickness = "2 mm"'), ("thickness",)
        elif label == "thickness -1":
            text, names = text.replace("thickness = 0.002", "thickness = -1"), ("thickness",)
        elif label == "width 1e-300":
            text, names = text.replace("width = 0.5", "width = 1e-300"), ("width",)
        name = "p.toml"
        yield Case("toml", label, {name: text.encode()}, ["info", "{dir}/" + name], "error", (name, *names))
    good = _toml_text().encode()
    yield Case("toml", "good", {"p.toml": good}, ["info", "{dir}/p.toml"], "result")
    yield Case("toml", "byte-order mark", {"p.toml": b"\xef\xbb\xbf" + good}, ["info", "{dir}/p.toml"], "result")
    yield Case("toml", "not UTF-8", {"p.toml": good.replace(b"fuzz", b"caf\xe9")}, ["info", "{dir}/p.toml"], "error",
               ("p.toml", "UTF-8"))
    yield Case("toml", "invalid", {"p.toml": good + b"\n[part\n"}, ["info", "{dir}/p.toml"], "error", ("p.toml",))
    yield Case("toml", "a directory", {"d.toml": None}, ["info", "{dir}/d.toml"], "error", ("d.toml",))
    yield Case("toml", "mesh it names is missing", {"p.toml": b'description = "x"\n[part]\nfile = "gone.stl"\n'},
               ["info", "{dir}/p.toml"], "error", ("p.toml", "file", "gone.stl"))


def _toml_mutations(rng, count):
    lines = _toml_text("", "[loads]\ngravity = 1.0\n[contact]\nmu = 0.5\n[search]\nn_clamps = 3\nm = 10").splitlines()
    values = ["-1", "0", "1e300", "1e-300", "nan", "true", '"x"', "[]", "{}", "[1, 2]", "-0.0", "3"]
    for k in range(count):
        mutated = list(lines)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(mutated))
            if "=" in mutated[i] and not mutated[i].startswith("description"):
                key = mutated[i].split("=")[0].strip()
                mutated[i] = f"{key} = {rng.choice(values)}"
        yield Case("toml", f"mutated {k}", {"p.toml": "\n".join(mutated).encode()}, ["info", "{dir}/p.toml"], "any",
                   ("p.toml",))


# -- JSON: grasps for `measures`, plans for `report` -------------------------------------------
_GRASP = {"points": [[0, 0, 0], [0.3, 0, 0], [0, 0.2, 0]], "normals": [[0, 0, 1]] * 3, "mu": 0.5}


def _grasp_cases():
    bad = {
        "bool point": ({**_GRASP, "points": [[True, 0, 0], [0.3, 0, 0], [0, 0.2, 0]]}, ("points", "boolean")),
        "bool normal": ({**_GRASP, "normals": [[0, 0, True]] * 3}, ("normals", "boolean")),
        "bool face": ({"problem": "sheet", "faces": [True, 5, 9]}, ("faces", "boolean")),
        "ragged": ({**_GRASP, "points": [[0, 0], [0.3, 0, 0], [0, 0.2, 0]]}, ("points",)),
        "missing normals": ({"points": _GRASP["points"]}, ("normals",)),
        "string mu": ({**_GRASP, "mu": "0.5"}, ("mu",)),
        "mu 1e9": ({**_GRASP, "mu": 1e9}, ("mu",)),
        "zero normal": ({**_GRASP, "normals": [[0, 0, 0]] * 3}, ("normals",)),
        "coordinates 1e-305": ({**_GRASP, "points": [[x * 1e-305 for x in p] for p in _GRASP["points"]]}, ("points",)),
        "coordinates 1e305": ({**_GRASP, "points": [[x * 1e305 for x in p] for p in _GRASP["points"]]}, ("points",)),
        # the grasp polygon's area (AGP) is 1e400: beyond the float range, refused naming the points
        "coordinates 1e200": ({**_GRASP, "points": [[x * 1e200 for x in p] for p in _GRASP["points"]]}, ("points",)),
        "face out of range": ({"problem": "sheet", "faces": [1, 2, 10**6]}, ("faces",)),
        "unknown problem": ({"problem": "nothing", "faces": [1, 2, 3]}, ("nothing",)),
        "a list": ([1, 2, 3], ("g.json",)),
    }
    for label, (data, names) in bad.items():
        yield Case("json", label, {"g.json": json.dumps(data).encode()}, ["measures", "{dir}/g.json"], "error",
                   ("g.json", *names) if label != "a list" else names)
    for label, data in (("good", _GRASP),
                        ("coordinates 1e-200", {**_GRASP, "points": [[x * 1e-200 for x in p] for p in _GRASP["points"]]})):
        yield Case("json", label, {"g.json": json.dumps(data).encode()}, ["measures", "{dir}/g.json", "--json"], "result")
    yield Case("json", "NaN", {"g.json": b'{"points": [[NaN, 0, 0], [1, 0, 0]], "normals": [[0, 0, 1], [0, 0, 1]]}'},
               ["measures", "{dir}/g.json"], "error", ("g.json",))
    yield Case("json", "deep", {"g.json": b"[" * 5000 + b"]" * 5000}, ["measures", "{dir}/g.json"], "error", ("g.json",))


def _plan_mutations(rng, count, plan):
    """Mutations of a real plan JSON for ``report``: keys deleted, values of the wrong type or out of range."""
    paths = []

    def walk(value, path):
        if isinstance(value, dict):
            for key, item in value.items():
                paths.append(path + (key,))
                walk(item, path + (key,))
        elif isinstance(value, list) and value and len(path) < 4:
            paths.append(path + (0,))
            walk(value[0], path + (0,))

    walk(plan, ())
    values = [None, True, -1, 1e300, "x", [], {}, [[1, 2]], "nan", 0]
    for k in range(count):
        data = json.loads(json.dumps(plan))
        for _ in range(rng.randint(1, 3)):
            path = rng.choice(paths)
            holder = data
            try:
                for step in path[:-1]:
                    holder = holder[step]
                if rng.random() < 0.3 and isinstance(holder, dict):
                    holder.pop(path[-1], None)
                else:
                    holder[path[-1]] = rng.choice(values)
            except (KeyError, IndexError, TypeError):
                continue
        yield Case("plan json", f"mutated {k}", {"plan.json": json.dumps(data).encode()},
                   ["report", "{dir}/plan.json", "-o", "{dir}/out.html", "--quiet"], "any", ("plan.json",))


def _plan_cases(plan):
    for label, data, names in (
        ("not an object", [1], ("plan.json",)),
        ("no grasp", {"name": "x"}, ("plan.json", "grasp")),
        ("grasp a list", {**plan, "grasp": [1, 2]}, ("plan.json",)),
        ("clamp_model unknown key", {**plan, "clamp_model": {**plan.get("clamp_model", {}), "colour": 1}},
         ("plan.json", "colour")),
        ("points bool", {**plan, "grasp": {**plan["grasp"], "points": [[True, 0, 0]] * 3}}, ("plan.json", "points")),
    ):
        yield Case("plan json", label, {"plan.json": json.dumps(data).encode()},
                   ["report", "{dir}/plan.json", "-o", "{dir}/out.html"], "error", names)
    yield Case("plan json", "good", {"plan.json": json.dumps(plan).encode()},
               ["report", "{dir}/plan.json", "-o", "{dir}/out.html", "--quiet"], "result")


# -- output paths --------------------------------------------------------------------------------
def _output_cases(plan):
    files = {"plan.json": json.dumps(plan).encode()}
    report = ["report", "{dir}/plan.json", "-o"]
    for label, extra, target, names in (
        ("a directory", {"adir": None}, "{dir}/adir", ("adir", "directory")),
        ("a FIFO", {"pipe": "fifo"}, "{dir}/pipe", ("pipe", "FIFO")),
        ("a device", {}, "/dev/full", ("/dev/full", "device")),
        ("no folder", {}, "{dir}/missing/out.html", ("missing",)),
        ("the plan itself", {}, "{dir}/plan.json", ("plan.json", "input")),
        ("empty name", {}, "", ("empty",)),
        ("read-only", {"ro.html": "readonly"}, "{dir}/ro.html", ("ro.html", "read-only")),
    ):
        yield Case("output", label, {**files, **extra}, report + [target], "error", names)
    yield Case("output", "plan --out over its mesh", {"m.obj": _obj(_SQUARE, _SQUARE_FACES)},
               ["plan", "{dir}/m.obj", "--out", "{dir}/m.obj"], "error", ("--out", "m.obj", "input"))
    for option in (["--max-deflection", "1"], ["--max-stress", "100"], ["--objective", "deflection"]):
        yield Case("output", f"--no-stress {option[0]}", {}, ["plan", "sheet", "--no-stress", *option,
                   "--out", "{dir}/p.json"], "error", (option[0], "--no-stress"))
    yield Case("output", "plan: two outputs one file", {},
               ["plan", "sheet", "--out", "{dir}/x", "--figure", "{dir}/x"], "error", ("--figure",))


# -- the corpus ----------------------------------------------------------------------------------
def corpus(size, plan, seed=0):
    """The generated corpus: every fixed case, then seeded random mutations up to ``size`` cases.

    Parameters
    ----------
    size : int
        Cases in all (never fewer than the fixed ones).
    plan : dict
        A plan JSON written by ``graspopt plan --out`` (:data:`PLAN_ARGS`), mutated by the plan family.
    seed : int

    Returns
    -------
    cases : list of Case
    """
    fixed = [*_mesh_cases(), *_toml_cases(), *_grasp_cases(), *_plan_cases(plan), *_output_cases(plan)]
    rng = random.Random(seed)
    extra = max(0, size - len(fixed))
    share = [extra // 3, extra // 3, extra - 2 * (extra // 3)]
    return fixed + [*_mesh_mutations(rng, share[0]), *_toml_mutations(rng, share[1]),
                    *_plan_mutations(rng, share[2], plan)]
