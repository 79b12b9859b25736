"""Read a tutorial page (MyST Markdown with ``python`` fences) as a notebook for myst-nb.

The tutorials stay plain Markdown, run as written by ``tests/test_tutorials.py``; this reader
(``nb_custom_formats`` in ``conf.py``) turns every ``python`` fence into a code cell that
myst-nb executes at build time, so the pages show their printed outputs and figures. The
text between fences becomes Markdown cells. A plain ``python`` fence starts a fresh
namespace, as in the tests: a hidden ``%reset`` cell precedes it; a ``python continuation``
fence goes on in the namespace before it. A hidden first cell makes matplotlib figures that
end a cell display as PNG.
"""

import re

import nbformat

FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```[ \t]*$", re.S | re.M)

SETUP = ("from IPython.core.pylabtools import select_figure_formats\n"
         "select_figure_formats(get_ipython(), {'png'}, dpi=100, bbox_inches='tight')")


def _hidden(source):
    return nbformat.v4.new_code_cell(source, metadata={"tags": ["remove-cell"]})


def read(text):
    """The notebook of a Markdown page (only Markdown cells when it has no ``python`` fence)."""
    cells, position, first = [], 0, True
    for match in FENCE.finditer(text):
        prose = text[position:match.start()].strip("\n")
        if prose.strip():
            cells.append(nbformat.v4.new_markdown_cell(prose))
        if first:
            cells.append(_hidden(SETUP))
        elif "continuation" not in match.group(1).split():
            cells.append(_hidden("%reset -f"))
        cells.append(nbformat.v4.new_code_cell(match.group(2).rstrip("\n")))
        first, position = False, match.end()
    rest = text[position:].strip("\n")
    if rest.strip():
        cells.append(nbformat.v4.new_markdown_cell(rest))
    notebook = nbformat.v4.new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    notebook.metadata["language_info"] = {"name": "python"}
    return notebook
