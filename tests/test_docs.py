"""The documentation builds with no warning (``sphinx-build -W``), quickly: without executing the
tutorials (``GRASPOPT_DOCS_EXECUTE=0``; tests/test_tutorials.py runs them), every page, every
API page (autosummary) and every docstring as Sphinx reads them.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_sphinx_builds_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb", reason="the docs extra: pip install -e '.[docs]'")
    env = dict(os.environ, GRASPOPT_DOCS_EXECUTE="0", PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))))
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "-d",
                           str(tmp_path / "doctrees"), str(ROOT / "docs"), str(tmp_path / "html")],
                          capture_output=True, text=True, env=env, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-4000:]
    assert (tmp_path / "html" / "api" / "generated" / "graspopt.plan.html").is_file()  # one page per public object
