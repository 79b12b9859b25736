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
