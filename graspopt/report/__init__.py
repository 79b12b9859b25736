"""The plan report a person opens: one self-contained, offline HTML page with interactive 3D.

A report is built in two steps, so that the page can also be made from a plan JSON file:

1. :func:`report_data` gathers everything the page shows into plain JSON-ready data (lists,
   numbers, strings): the part's mesh, its stress and sag fields per load case, the posed clamp
   bodies (from :func:`graspopt.figures.clamp_scene`, the same geometry as the PNG figures),
   keep-out regions and obstacles, the verdict, the quality measures, the clamp table, the
   violations and, when the plan holds it, the SDQM-vs-sag trade-off.
2. :func:`render_html` turns that data into one HTML file with plotly.js inlined (the
   vendored gl3d partial bundle, :func:`plotly_js`): it fetches nothing from the network.

*Where the data comes from.* Everything comes from the :class:`graspopt.Plan` and the part:
a plan stores no mesh, so pass the part for the 3D view
(:func:`graspopt.problems.load_source` loads it again from ``plan.part_summary.source``, as
``graspopt report plan.json`` does). Without a part the page still shows the verdict, the
measures and the clamps (as points), and says why the 3D part is missing. The stress and sag
*fields* on the part's faces and vertices are the plan's (``plan.stress.fields``, written by
the planner, base64 float32 in the plan JSON), or ``fields=``.

*The verdict* is the plan's :class:`graspopt.plans.Verdict`, computed once by the planner: the
page shows its status, its line, every criterion with value and limit, the reasons, the
diagnosis of a FAIL, the margins (the real safety factor) and every clamp's margin, and opens
the colour map on the stress case that governs. It never judges again.

Every string of a plan reaches the page through :func:`escape` (HTML text, attributes, and
JSON inside ``<script>``): a shared plan JSON cannot put markup or script into the page.

Meshes with more than ``max_faces`` faces are decimated (vertex clustering, each merged face
keeps the largest stress of the faces it replaces), so that the page stays small.

plotly (the Python package, which builds the figures) is imported only inside :func:`render_html`
(``pip install graspopt[report]``).
"""

from .data import MAX_FACES, REPORT_FORMAT, case_names, report_data, stress_fields
from .page import PLOTLY_JS_VERSION, escape, plotly_js, render_html, write_report

__all__ = ["REPORT_FORMAT", "MAX_FACES", "PLOTLY_JS_VERSION", "report_data", "render_html", "write_report", "plotly_js",
           "stress_fields", "case_names", "escape"]
