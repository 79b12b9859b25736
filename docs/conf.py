"""Sphinx configuration: MyST markdown pages, numpydoc API reference, furo theme."""

import graspopt

project = "graspopt"
author = "graspopt developers"
release = graspopt.__version__
extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
myst_enable_extensions = ["dollarmath", "colon_fence"]
numpydoc_show_class_members = False
autosummary_generate = False
html_theme = "furo"
html_static_path = ["_static"]
exclude_patterns = ["_build"]
