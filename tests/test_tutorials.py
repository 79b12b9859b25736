"""Every tutorial in docs/tutorials, and the README's Python example, runs as written.

Each file's ``python`` fences are executed once, in order: a plain ``python`` fence starts a
fresh namespace and a ``python continuation`` fence goes on in the namespace of the fences
before it (the convention of pytest-markdown-docs, without its re-execution of every
earlier fence for each later one). The working folder is a temporary one, so files the
examples write (``plan.json``) land there.
"""

import re
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))
FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```", re.S | re.M)


def fences(path):
    """(line, continuation, code) of every python fence of a Markdown file."""
    text = path.read_text()
    return [
        (text.count("\n", 0, match.start()) + 1, "continuation" in match.group(1).split(), match.group(2))
        for match in FENCE.finditer(text)
    ]


def run_fences(path):
    namespace = None
    for line, continuation, code in fences(path):
        if namespace is None or not continuation:
            namespace = {"__name__": f"tutorial_{path.stem}"}
        try:
            exec(compile(code, f"{path.name}:{line}", "exec"), namespace)
        except Exception as error:
            raise AssertionError(f"{path.name}, the python fence at line {line} failed: {error!r}") from error


def test_the_fence_parser_reads_continuations(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n```python\nx = 1\n```\n\n```python continuation\nassert x == 1\n```\n```bash\nls\n```\n")
    assert [(c, code) for _, c, code in fences(page)] == [(False, "x = 1\n"), (True, "assert x == 1\n")]
    run_fences(page)
    page.write_text("```python\nx = 1\n```\n```python\nprint(x)\n```\n")
    with pytest.raises(AssertionError, match="line 4"):
        run_fences(page)  # a plain fence starts afresh: x is gone


@pytest.mark.parametrize("path", TUTORIALS + [ROOT / "README.md"], ids=lambda p: p.name)
def test_tutorial_runs(path, tmp_path, monkeypatch):
    assert fences(path), f"{path.name} has no python example"
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    run_fences(path)


#: What the plain install (``pip install .``) brings, by import name: the dependencies of pyproject.toml.
CORE_IMPORTS = {"graspopt", "numpy", "scipy", "trimesh", "networkx", "cvxpy", "clarabel", "fcl", "triangle", "rtree",
                "numba", "matplotlib", "mpl_toolkits", "skfem", "tqdm"}
#: Imports of an extra, and the extra (a page using one must name ``graspopt[extra]``).
EXTRA_IMPORTS = {"plotly": "report", "graspopt.report": "report", "gmsh": "cad", "graspopt.step": "cad",
                 "sksparse": "fast", "joblib": "distributed", "dask": "distributed", "distributed": "distributed"}


def imported_modules(code):
    """Dotted names of the modules a piece of Python imports."""
    import ast

    names = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", TUTORIALS + [ROOT / "README.md"], ids=lambda p: p.name)
def test_tutorials_import_only_the_plain_install_or_name_the_extra(path):
    import sys

    text = path.read_text()
    for line, _, code in fences(path):
        for name in imported_modules(code):
            extra = next((EXTRA_IMPORTS[key] for key in EXTRA_IMPORTS if name == key or name.startswith(key + ".")), None)
            if extra is not None:
                assert f"graspopt[{extra}]" in text, f"{path.name}:{line} imports {name}: the page must name graspopt[{extra}]"
                continue
            top = name.split(".")[0]
            assert top in sys.stdlib_module_names or top in CORE_IMPORTS, (
                f"{path.name}:{line} imports {name}, which the plain install does not bring (a test extra?)")


def test_the_import_check_catches_a_test_extra():
    assert imported_modules("import shapely\nfrom graspopt.report import render_html\nfrom . import x") == {
        "shapely", "graspopt.report"}
