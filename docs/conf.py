"""Sphinx configuration: MyST pages, tutorials executed by myst-nb, numpydoc API pages (autosummary), furo.

``GRASPOPT_DOCS_EXECUTE=0`` builds without running the tutorials (the quick build of the test
suite: every page, every warning, no outputs; the tests run the tutorials themselves).
"""

import os
import sys
from pathlib import Path

import graspopt

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "graspopt"
author = "graspopt developers"
release = graspopt.__version__
extensions = [
    "myst_nb",  # MyST Markdown (myst-parser) and executed notebooks
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
]
myst_enable_extensions = ["dollarmath", "colon_fence"]
# every .md page is read by docs/_ext/tutorial_notebook.py: the tutorials' python fences become
# code cells that run at build time; the other pages have none and are not executed
nb_custom_formats = {".md": "tutorial_notebook.read"}
nb_execution_mode = "force" if os.environ.get("GRASPOPT_DOCS_EXECUTE", "1") != "0" else "off"
nb_execution_excludepatterns = ["index.md", "api/*", "results/*"]
nb_execution_timeout = 1800
nb_execution_raise_on_error = True  # a tutorial that fails fails the build
nb_merge_streams = True
numpydoc_show_class_members = False
autosummary_generate = True
autosummary_ignore_module_all = False  # a module's __all__ is its public API
templates_path = ["_templates"]
html_theme = "furo"
html_static_path = ["_static"]
exclude_patterns = ["_build", "_ext", "_templates", "jupyter_execute"]
# the user's API (graspopt.Part) and its modules (graspopt.part.Part) document the same objects under
# two names: a short name in a docstring's types ("part : Part") finds both pages of one object
suppress_warnings = ["ref.python"]
