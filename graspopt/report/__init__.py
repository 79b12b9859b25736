"""The plan report a person opens: one self-contained, offline HTML page with interactive 3D.

A report is built in two steps, so that the page can also be made from a plan JSON file:

1. :func:`report_data` gathers everything the page shows into plain JSON-ready data (lists,
   numbers, strings): the part's mesh, its stress and sag fields per load case, the posed clamp
   bodies (from :func:`graspopt.figures.clamp_scene`, the same geometry as the PNG figures),
   keep-out regions and obstacles, the verdict, the quality measures, the clamp table, the
   violations and, when the plan holds it, the SDQM-vs-sag trade-off.
2. :func:`render_html` turns that data into one HTML file with plotly.js inlined (the
   vendored gl3d partial bundle, :func:`plotly_js`): it fetches nothing from the network.

*Where the data comes from.* A :class:`graspopt.Plan` stores no mesh, so the report needs
the part: pass it, or let the report load it again from ``source`` (a problem name, a problem
TOML or a mesh file with its options; ``graspopt plan --out`` records it in the plan JSON), or
from the plan's name when that is a bundled problem. Without a part the page still shows the verdict, the measures and
the clamps (as points), and says why the 3D part is missing.

The stress and sag *fields* come, in this order, from ``fields=`` (the output of
:func:`stress_fields`), from a ``fields`` entry of the plan (attribute or JSON key: the data
hook, ``{"cases": [names], "von_mises": (k, faces) Pa, "sag": (k, vertices) m}`` on the part's
own mesh), or from the plan's ``stress_result`` (the :class:`graspopt.fem.StressResult` of the
planned grasp, kept in memory by :func:`graspopt.plan`). ``graspopt plan --out`` writes the
fields into the JSON, so ``graspopt report plan.json`` colours the part without a new FEM solve.

Verdict fields that a plan may or may not carry (``verdict``, ``safety_factor``, ``passed``,
``governing_case``, ``governing_clamp``; as attributes or JSON keys) are read when present and
shown as ``n/a`` otherwise. A plan that is infeasible or cannot hold its loads is a FAIL
whatever else it says; that verdict is marked "derived".

Every string of a plan reaches the page through :func:`escape` (HTML text, attributes, and
JSON inside ``<script>``): a shared plan JSON cannot put markup or script into the page.

Meshes with more than ``max_faces`` faces are decimated (vertex clustering, each merged face
keeps the largest stress of the faces it replaces), so that the page stays small.

plotly (the Python package, which builds the figures) is imported only inside :func:`render_html`
(``pip install graspopt[report]``).
"""

from .data import MAX_FACES, REPORT_FORMAT, case_names, report_data, resolve_part, stress_fields
from .page import PLOTLY_JS_VERSION, escape, plotly_js, render_html, write_report

__all__ = ["REPORT_FORMAT", "MAX_FACES", "PLOTLY_JS_VERSION", "report_data", "render_html", "write_report", "plotly_js", "stress_fields",
           "case_names", "resolve_part", "escape"]
