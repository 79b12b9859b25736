"""The page of a plan report: one self-contained HTML file with plotly.js inlined.

The page inlines the vendored plotly.js *gl3d* partial bundle (``vendor/plotly-gl3d.min.js``,
:data:`PLOTLY_JS_VERSION`, MIT, see ``vendor/README.md``): it holds every trace type the report
draws (mesh3d, scatter3d, scatter) in 1.75 MB instead of the 4.8 MB of the full bundle, which
headless Chromium takes about a second longer to parse and compile. The stress and sag fields
travel as base64 float32 arrays that the page decodes before plotting (one array per menu
entry, none repeated), and the clamp numbers are scene annotations (SVG text) rather than
text in the WebGL scene, which plotly would vectorise glyph by glyph. How long the page takes
to open in headless Chromium: ``examples/benchmark_report.py``.
"""

from __future__ import annotations

import base64
import functools
import html
import json
import re
from pathlib import Path

import numpy as np

from .._checks import GraspoptError
from .._files import write_atomic
from .data import NA, REPORT_FORMAT, report_data

__all__ = ["render_html", "write_report", "plotly_js", "escape", "PLOTLY_JS_VERSION"]

#: Version of the vendored plotly.js bundle the page inlines.
PLOTLY_JS_VERSION = "4.1.1"

_BUNDLE = Path(__file__).resolve().parent / "vendor" / "plotly-gl3d.min.js"


def _plotly():
    try:
        import plotly
        import plotly.graph_objects  # noqa: F401  (builds the figures; the page inlines plotly_js())
    except ImportError as error:
        raise ImportError("the HTML report needs plotly: pip install graspopt[report]") from error
    return plotly


@functools.lru_cache(maxsize=1)
def plotly_js() -> str:
    """The JavaScript the page inlines: plotly.js's gl3d partial bundle, vendored (no network).

    Returns
    -------
    source : str

    Examples
    --------
    >>> from graspopt.report import plotly_js, PLOTLY_JS_VERSION
    >>> f"plotly.js (gl3d - minified) v{PLOTLY_JS_VERSION}" in plotly_js()[:200]
    True
    """
    return _BUNDLE.read_text(encoding="utf-8")


def _floats(values) -> str:
    """Base64 of little-endian float32 (what the page decodes into a Float32Array)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode("ascii")


# -- escaping ---------------------------------------------------------------------------------
_SCRIPT_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def escape(value, into="text") -> str:
    """Every string of a plan on its way into the page: the one escaping function of the report.

    A plan JSON is a file people share, so each of its strings is untrusted text.

    Parameters
    ----------
    value : object
        For ``"text"`` and ``"attribute"``: shown as ``str(value)``. For ``"script"``: any
        JSON-ready value (dicts, lists, strings, numbers).
    into : {"text", "attribute", "script"}
        Where it goes: HTML text (also plotly's labels, which read HTML entities), an HTML
        attribute value (quoted with ``"``), or JSON inside a ``<script>`` element. In a script
        ``<``, ``>``, ``&``, U+2028 and U+2029 become ``\\u003c``, ``\\u003e``, ``\\u0026``,
        ``\\u2028``, ``\\u2029``: the JSON means the same, and no ``</script>`` or ``<!--``
        (which puts the HTML parser in the double-escaped script state) is left in the page.

    Returns
    -------
    text : str

    Examples
    --------
    >>> from graspopt.report import escape
    >>> escape('<b x="1">&')
    '&lt;b x=&quot;1&quot;&gt;&amp;'
    >>> escape({"name": "<!--<script>"}, into="script")
    '{"name":"\\\\u003c!--\\\\u003cscript\\\\u003e"}'
    """
    if into in ("text", "attribute"):
        return html.escape(str(value), quote=True)
    if into == "script":
        text = json.dumps(value, separators=(",", ":"))
        return re.sub("[<>&\u2028\u2029]", lambda match: _SCRIPT_ESCAPES[match.group()], text)
    raise GraspoptError(f"into: expected 'text', 'attribute' or 'script', got {into!r}")


# -- the page -----------------------------------------------------------------------------------
def _fmt(value, unit="", scale=1.0, digits=4):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return NA
    return f"{value * scale:.{digits}g}{(' ' + unit) if unit else ''}"


def _mesh3d(go, mesh, **kwargs):
    v = np.asarray(mesh["vertices"], dtype=float)
    f = np.asarray(mesh["faces"], dtype=np.int64).reshape(-1, 3)
    # plotly drops the normals of small faces (below its epsilons) and draws them black: parts are in metres
    lighting = {"facenormalsepsilon": 0.0, "vertexnormalsepsilon": 0.0, **kwargs.pop("lighting", {})}
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], lighting=lighting, **kwargs)


def _rgba(rgba, alpha=None):
    r, g, b, a = rgba
    return f"rgba({r},{g},{b},{(a / 255.0) if alpha is None else alpha:.3f})"


def _clamp_hover(clamp):
    return (f"<b>{escape(clamp['label'])}</b><br>position {_xyz(clamp['position'], 1e3)} mm<br>"
            f"approach {_xyz(clamp['approach'])}<br>closing force {_fmt(clamp['closing_force'], 'N')}<br>"
            f"clearance {_fmt(clamp['clearance'], 'mm', 1e3)}<br>margin {_fmt(clamp['margin'])}"
            + (f"<br>violates {escape(', '.join(clamp['violations']))}" if clamp["violations"] else ""))


def _scene_figure(data):
    """The 3D view: a plotly figure, the colour fields of its menu (base64 float32, in menu order) and
    the relayouts that show and hide its axes.

    The part's trace carries no intensity and the menu's buttons none either: the page puts the
    decoded fields in (the first one on the part), so that each field is in the page once.
    """
    import plotly.graph_objects as go

    traces, buttons, fields, annotations = [], [], [], []
    mesh = data["part"]["mesh"]
    cases = data["cases"]
    options = []  # (label, values, mode, colour bar title, top of the scale)
    for case in cases:
        if case["von_mises"] is not None:
            values = np.array([np.nan if x is None else x / 1e6 for x in case["von_mises"]], dtype=float)
            # the pads hold stress singularities: scale to the maximum outside them (values above saturate)
            top = case["max_von_mises"] / 1e6 if case["max_von_mises"] else None
            options.append((f"von Mises: {escape(case['name'])}", values, "cell", "von Mises<br>[MPa]", top))
    for case in cases:
        if case["sag"] is not None:
            values = np.array([np.nan if x is None else x * 1e3 for x in case["sag"]], dtype=float)
            options.append((f"sag: {escape(case['name'])}", values, "vertex", "sag<br>[mm]", None))
    opening = data["verdict"].get("governing_stress_case")
    if opening is not None and opening < len(cases):  # the menu opens on the field that governs the verdict
        sag_fails = any(c["name"] == "sag" and not c["passed"] for c in data["verdict"]["criteria"])
        label = f"{'sag' if sag_fails else 'von Mises'}: {escape(cases[opening]['name'])}"
        options.sort(key=lambda option: option[0] != label)
    if mesh is not None:
        part_kwargs = dict(name="part", flatshading=True, hoverinfo="skip", showlegend=True,
                           lighting={"ambient": 0.55, "diffuse": 0.7, "specular": 0.1})
        if options:
            for label, values, mode, title, top in options:
                finite = values[np.isfinite(values)]
                top = top or (float(finite.max()) if len(finite) else 0.0) or 1.0
                unit = "MPa" if mode == "cell" else "mm"
                fields.append(_floats(np.nan_to_num(values, nan=0.0)))
                style = {"intensitymode": mode, "cmin": 0.0, "cmax": top, "colorbar.title.text": title,
                         "hoverinfo": "all", "hovertemplate": f"{label}<br>%{{intensity:.4g}} {unit}<extra></extra>"}
                buttons.append({"label": label, "method": "restyle", "args": [style, [0]]})  # + "intensity" in the page
            first = buttons[0]["args"][0]
            traces.append(_mesh3d(go, mesh, intensitymode=first["intensitymode"],
                                  colorscale="Viridis", cmin=0.0, cmax=first["cmax"],
                                  colorbar={"title": {"text": first["colorbar.title.text"]}, "x": 1.0, "len": 0.7},
                                  **{**part_kwargs, "hoverinfo": "all", "hovertemplate": first["hovertemplate"]}))
        else:
            traces.append(_mesh3d(go, mesh, color=_rgba((176, 186, 198, 255)), **part_kwargs))
    bodies = [c for c in data["clamps"] if c["body"] is not None]
    if bodies:  # one trace for all clamp bodies: each WebGL trace costs start-up time
        vertices, faces, colors, texts = [], [], [], []
        offset = 0
        for clamp in bodies:
            v = np.asarray(clamp["body"]["vertices"], dtype=float)
            f = np.asarray(clamp["body"]["faces"], dtype=np.int64).reshape(-1, 3)
            vertices.append(v)
            faces.append(f + offset)
            offset += len(v)
            colors += [_rgba(clamp["body"]["rgba"], 1.0)] * len(f)
            texts += [_clamp_hover(clamp)] * len(v)
        v, f = np.concatenate(vertices), np.concatenate(faces)
        traces.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], facecolor=colors,
                                lighting={"facenormalsepsilon": 0.0, "vertexnormalsepsilon": 0.0},
                                opacity=0.6, flatshading=True, name="clamp bodies", text=texts,
                                hovertemplate="%{text}<extra></extra>", showlegend=True))
    if data["clamps"]:
        points = np.array([c["position"] for c in data["clamps"]], dtype=float)
        normals = np.array([c["normal"] for c in data["clamps"]], dtype=float)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        extent = np.ptp(np.asarray(mesh["vertices"], dtype=float), axis=0).max() if mesh is not None else 0.0
        lift = np.full(len(points), 0.06 * extent)
        for i, clamp in enumerate(data["clamps"]):  # above the clamp's upper arm, where no body hides the label
            if clamp["body"] is not None:
                height = (np.asarray(clamp["body"]["vertices"], dtype=float) - points[i]) @ normals[i]
                lift[i] = height.max() + 0.03 * extent
        labels = points + lift[:, None] * normals
        colours = ["#d63031" if c["violations"] else "#2ea043" for c in data["clamps"]]
        if mesh is not None:
            # the numbers as scene annotations: SVG text that follows the view; text in the WebGL scene
            # (a scatter3d trace) is vectorised glyph by glyph and compiles another set of shaders
            for c, (x, y, z), colour in zip(data["clamps"], labels, colours):
                annotations.append({"x": float(x), "y": float(y), "z": float(z), "text": escape(c["short_label"]),
                                    "showarrow": True, "arrowhead": 6, "arrowcolor": colour, "arrowwidth": 1.5,
                                    "ax": 0, "ay": -22, "font": {"size": 14, "color": "black"},
                                    "bgcolor": "rgba(255,255,255,0.8)", "bordercolor": colour, "borderwidth": 1.5,
                                    "borderpad": 2, "hovertext": _clamp_hover(c)})
        else:  # no part: the clamps are the only 3D content
            traces.append(go.Scatter3d(
                x=labels[:, 0], y=labels[:, 1], z=labels[:, 2], mode="markers+text", name="clamp labels",
                text=[escape(c["short_label"]) for c in data["clamps"]], textposition="top center",
                textfont={"size": 14, "color": "black"},
                marker={"size": 5, "color": colours, "line": {"width": 1, "color": "black"}},
                hovertemplate=[_clamp_hover(c) + "<extra></extra>" for c in data["clamps"]]))
    for k, obstacle in enumerate(data["obstacles"]):
        traces.append(_mesh3d(go, obstacle, color=_rgba(obstacle["rgba"], 0.25), opacity=0.25, name=f"obstacle {k}", showlegend=True,
                              hovertemplate=f"obstacle {k}<extra></extra>"))
    for k, region in enumerate(data["keep_out"]):
        traces.append(_mesh3d(go, region, color=_rgba(region["rgba"], 0.3), opacity=0.3, name=f"keep-out {k}", showlegend=True,
                              hovertemplate=f"keep-out region {k}<extra></extra>"))
    if data.get("keep_out_faces"):
        traces.append(_mesh3d(go, data["keep_out_faces"], color="rgb(230,126,34)", opacity=0.8, name="keep-out faces", showlegend=True,
                              hovertemplate="keep-out faces<extra></extra>"))
    if data["violations"]:
        points = np.array([v["position"] for v in data["violations"]], dtype=float)
        traces.append(go.Scatter3d(
            x=points[:, 0], y=points[:, 1], z=points[:, 2], mode="markers", name="violations",
            marker={"size": 12, "symbol": "x", "color": "#d63031"},
            hovertemplate=[f"<b>clamp {v['clamp']}: {escape(v['kind'])}</b><br>clearance {_fmt(v['clearance'], 'mm', 1e3)}"
                           "<extra></extra>" for v in data["violations"]]))
    hot = [c for c in data["cases"] if c["location"] is not None and c["max_von_mises"] is not None]
    if hot:
        worst = max(hot, key=lambda c: c["max_von_mises"])
        x, y, z = worst["location"]
        text = f"max von Mises {_fmt(worst['max_von_mises'], 'MPa', 1e-6)}<br>{escape(worst['name'])}"
        if mesh is not None:  # the worst spot: a diamond, as an annotation like the clamp numbers
            annotations.append({"x": x, "y": y, "z": z, "text": "\u25c6", "showarrow": False,
                                "font": {"size": 18, "color": "#e17055"}, "hovertext": text})
        else:
            traces.append(go.Scatter3d(x=[x], y=[y], z=[z], mode="markers", name="max von Mises",
                                       marker={"size": 6, "symbol": "diamond", "color": "#e17055"},
                                       hovertemplate=text + "<extra></extra>"))
    if mesh is not None:
        triad, labels = _triad(np.asarray(mesh["vertices"], dtype=float))
        traces.append(triad)
        annotations += labels
    # the axes (grid, ticks, titles) start hidden, a button of the page shows them: plotly draws their tick labels as
    # WebGL text, each vectorised on a canvas read back from the GPU, and compiles their shaders under
    # SwiftShader, ~0.5 s of the time the page takes to open (the triad shows the directions meanwhile)
    shown, hidden = {}, {}
    for axis in "xyz":  # shown: plotly's defaults (null resets an attribute) and the title
        hidden |= {f"scene.{axis}axis.{key}": value for key, value in _HIDDEN_AXIS.items()}
        shown |= {f"scene.{axis}axis.{key}": None for key in _HIDDEN_AXIS}
        shown[f"scene.{axis}axis.title.text"] = f"{axis} [m]"
    layout = {
        "scene": {"aspectmode": "data", "annotations": annotations,
                  **{f"{axis}axis": {**{k: v for k, v in _HIDDEN_AXIS.items() if k != "title.text"},
                                     "title": {"text": _HIDDEN_AXIS["title.text"]}} for axis in "xyz"}},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
        "legend": {"x": 0.0, "y": 0.9, "bgcolor": "rgba(255,255,255,0.7)"},
        "height": 600,
        "uirevision": "keep",
        "updatemenus": [],
    }
    if buttons:  # top left: plotly's tool bar takes the top right when the pointer is over the view
        layout["updatemenus"].append({"type": "dropdown", "buttons": buttons, "x": 0.0, "xanchor": "left", "y": 1.0,
                                      "yanchor": "top", "showactive": True, "active": 0, "name": "colour"})
    return go.Figure(data=traces, layout=layout), fields, {"show": shown, "hide": hidden}


#: A scene axis until the page's "show axes" button: nothing drawn, no ticks, a blank title (the one
#: text vectorised; ``visible: False`` would still vectorise the default ticks and titles).
_HIDDEN_AXIS = {"showgrid": False, "zeroline": False, "showline": False, "showticklabels": False,
                "showbackground": False, "showaxeslabels": False, "ticks": "", "tickmode": "array", "tickvals": [],
                "title.text": " "}


def _triad(vertices):
    """Three small arrows (boxes) along +x, +y, +z off a corner of the part, and their letters.

    One mesh3d trace: it reuses the part's shaders, so it costs next to nothing when the page opens.
    """
    import plotly.graph_objects as go

    extent = float(np.ptp(vertices, axis=0).max()) or 1.0
    # off the corner of largest x and y: the corner nearest plotly's default camera, in front of the part
    lo = np.array([*(vertices[:, :2].max(axis=0) + 0.04 * extent), vertices[:, 2].min()])
    length, width = 0.12 * extent, 0.008 * extent
    unit = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    cube = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    colours = ("#d62728", "#2ca02c", "#1f77b4")
    points, faces, facecolor, labels = [], [], [], []
    for axis, colour in enumerate(colours):
        size = np.full(3, width)
        size[axis] = length
        points.append(lo - width / 2 + unit * size)
        faces.append(cube + 8 * axis)
        facecolor += [colour] * len(cube)
        tip = lo.copy()
        tip[axis] += 1.2 * length
        labels.append({"x": float(tip[0]), "y": float(tip[1]), "z": float(tip[2]), "text": f"<b>{'xyz'[axis]}</b>",
                       "showarrow": False, "font": {"size": 13, "color": colour}})
    v, f = np.concatenate(points), np.concatenate(faces)
    triad = go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], facecolor=facecolor,
                      flatshading=True, name="x, y, z", showlegend=False, hoverinfo="skip",
                      lighting={"facenormalsepsilon": 0.0, "vertexnormalsepsilon": 0.0})
    return triad, labels


def _tradeoff_figure(data):
    import plotly.graph_objects as go

    points = data["tradeoff"]
    x = [p["sdqm"] for p in points]
    y = [p["max_deflection"] * 1e3 for p in points]
    traces = [go.Scatter(x=x, y=y, mode="markers", name="candidates", marker={"size": 8, "color": "#3465a4"},
                         hovertemplate="quality %{x:.4g}<br>max sag %{y:.4g} mm<extra></extra>")]
    chosen = [p for p in points if p["chosen"]]
    if chosen:
        traces.append(go.Scatter(x=[p["sdqm"] for p in chosen], y=[p["max_deflection"] * 1e3 for p in chosen],
                                 mode="markers", name="chosen", marker={"size": 14, "symbol": "star", "color": "#d63031"}))
    measure = "SDQM" if data.get("measure") == "sdqm" else escape(str(data.get("measure", "quality")).upper())
    return go.Figure(data=traces, layout={"xaxis": {"title": {"text": measure}}, "yaxis": {"title": {"text": "max sag [mm]"}},
                                          "height": 380, "margin": {"l": 60, "r": 20, "t": 20, "b": 50}})


def _xyz(values, scale=1.0):
    if values is None:
        return NA
    return "(" + ", ".join(_fmt(None if v is None else (0.0 if abs(v) < 1e-12 else v), scale=scale, digits=4)
                           for v in values) + ")"


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#1d2329;background:#f6f7f9}
header{padding:14px 24px;background:#fff;border-bottom:1px solid #dde1e6;display:flex;gap:24px;align-items:center;flex-wrap:wrap}
h1{font-size:20px;margin:0} h2{font-size:16px;margin:18px 0 8px}
.verdict{font-weight:700;font-size:22px;padding:4px 14px;border-radius:6px;color:#fff;background:#6c757d}
.verdict.PASS{background:#2ea043}.verdict.FAIL{background:#d63031}
main{display:grid;grid-template-columns:minmax(0,1.35fr) minmax(380px,1fr);gap:16px;padding:16px 24px}
section{background:#fff;border:1px solid #dde1e6;border-radius:8px;padding:10px 14px;overflow-x:auto}
table{border-collapse:collapse;font-size:12px;width:100%} th,td{padding:3px 8px;border-bottom:1px solid #eef0f2;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left} tr.bad td{color:#b02a2a;font-weight:600}
.facts{display:flex;gap:18px;flex-wrap:wrap;font-size:14px} .facts span b{font-weight:600}
.note{font-size:12px;color:#5c6670} .wide{grid-column:1/-1} #view-3d{height:600px}
"""


#: Before plotly.js: on software WebGL (SwiftShader, llvmpipe: headless browsers, machines without a GPU)
#: the scene's WebGL context is made without multisample antialiasing, which the CPU would otherwise
#: draw 4x over (about 0.3-0.5 s of the page's opening in headless Chromium); with a GPU nothing changes.
_SOFTWARE_WEBGL = """(function() {
  var probe = document.createElement("canvas").getContext("webgl");
  if (!probe) return;
  var info = probe.getExtension("WEBGL_debug_renderer_info");
  var renderer = String(probe.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : probe.RENDERER));
  var lose = probe.getExtension("WEBGL_lose_context");
  if (lose) lose.loseContext();
  if (!/swiftshader|llvmpipe|softpipe|software/i.test(renderer)) return;
  var getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function(type, options) {
    if (/webgl/.test(type)) options = Object.assign({}, options, {antialias: false});
    return getContext.call(this, type, options);
  };
  document.documentElement.setAttribute("data-software-webgl", renderer);
})();"""


def _table(header, rows, classes=None):
    head = "".join(f"<th>{escape(str(h))}</th>" for h in header)
    body = []
    for r, row in enumerate(rows):
        cls = f' class="{classes[r]}"' if classes and classes[r] else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{escape(str(c))}</td>" for c in row) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def render_html(data) -> str:
    """The report page of :func:`report_data` output: one self-contained HTML document.

    plotly.js is inlined (the vendored gl3d bundle, 1.75 MB), so the page works offline.

    Parameters
    ----------
    data : dict
        From :func:`report_data` (or the same read back from JSON).

    Returns
    -------
    html : str

    Raises
    ------
    ImportError
        Without plotly (``pip install graspopt[report]``).

    Examples
    --------
    >>> import graspopt as go
    >>> from graspopt.report import report_data, render_html
    >>> plan = go.plan("sheet", n_clamps=3, method="sample", m=20, stress=False)
    >>> page = render_html(report_data(plan))
    >>> page.startswith("<!DOCTYPE html>"), "clamp 2" in page, "<script src=" in page
    (True, True, False)
    """
    _plotly()
    if not isinstance(data, dict) or data.get("format") != REPORT_FORMAT:
        raise GraspoptError(f"data: expected report_data() output (format {REPORT_FORMAT!r})")
    verdict = data["verdict"]
    scene, fields, axes = _scene_figure(data)
    figures = {"view-3d": scene}
    if data.get("tradeoff"):
        figures["view-tradeoff"] = _tradeoff_figure(data)
    config = {"displaylogo": False, "responsive": True, "modeBarButtonsToRemove": ["sendDataToCloud"]}
    specs = {key: json.loads(fig.to_json()) for key, fig in figures.items()}

    status = verdict["status"]
    facts = [
        ("safety factor reached", _fmt(verdict["margin"])),
        ("required", _fmt(verdict["required_safety_factor"])),
        ("governing case", verdict["governing_case"] or NA),
        ("governing clamp", verdict["governing_clamp"] or NA),
        ("worst-orientation margin", _fmt(verdict["orientation_margin"])),
        ("max von Mises", _fmt(verdict["max_von_mises"], "MPa", 1e-6)),
        ("yield / max stress", _fmt(verdict["stress_safety_factor"])),
        ("feasible", "yes" if verdict["feasible"] else "NO"),
        ("holds the loads", "yes" if verdict["holds"] else "NO"),
        ("force closure", "yes" if verdict["force_closure"] else "no"),
    ]
    fact_html = "".join(f'<span>{escape(k)}: <b>{escape(v)}</b></span>' for k, v in facts)
    criteria = "".join(f'<li class="{"" if c["passed"] else "bad"}">{escape(c["text"])}</li>'
                       for c in verdict["criteria"])
    reasons = "".join(f"<li>{escape(r)}</li>" for r in verdict["reasons"])
    diagnosis = (f'<p id="diagnosis"><b>why:</b> {escape(verdict["diagnosis"])}</p>'
                 if verdict["diagnosis"] else "")
    tried = (f'<p class="note">tried: {escape("; ".join(verdict["tried"]))}</p>' if verdict["tried"] else "")

    clamp_rows, clamp_classes = [], []
    for c in data["clamps"]:
        clamp_rows.append([
            c["label"], _xyz(c["position"], 1e3), _xyz(c["approach"]), _fmt(c["closing_force"], "N"),
            _fmt(c["clearance"], "mm", 1e3), _fmt(c["edge_distance"], "mm", 1e3), _fmt(c["margin"]),
            ", ".join(c["violations"]) or "none",
        ])
        clamp_classes.append("bad" if c["violations"] else "")
    clamp_table = _table(["clamp", "position [mm]", "approach", "closing force", "clearance", "edge distance",
                          "margin", "violations"], clamp_rows, clamp_classes)
    quality_table = _table(["measure", "value"], [[k + (" (searched)" if k == data["measure"] else ""), _fmt(v)]
                                                  for k, v in data["qualities"].items()])
    case_table = _table(["load case", "max von Mises", "max sag"],
                        [[c["name"], _fmt(c["max_von_mises"], "MPa", 1e-6), _fmt(c["max_sag"], "mm", 1e3)]
                         for c in data["cases"]]) if data["cases"] else '<p class="note">no stress analysis in this plan: n/a</p>'
    violation_table = _table(["clamp", "violation", "clearance", "other"],
                             [[f"clamp {v['clamp']}", v["kind"], _fmt(v["clearance"], "mm", 1e3),
                               NA if v["other"] is None else v["other"]] for v in data["violations"]],
                             ["bad"] * len(data["violations"])) if data["violations"] else "<p>none</p>"
    summary = data["part"]["summary"]
    part_facts = ", ".join(x for x in (
        f"{summary['faces']} faces" if summary.get("faces") is not None else "",
        f"lengths {_xyz(summary.get('lengths'), 1e3)} mm" if summary.get("lengths") is not None else "",
        f"thickness {_fmt(summary.get('thickness'), 'mm', 1e3)}" if summary.get("thickness") is not None else "",
        f"mass {_fmt(summary.get('mass'), 'kg')}" if summary.get("mass") is not None else "",
        str(summary.get("material") or "")) if x)
    notes = "".join(f"<li>{escape(n)}</li>" for n in data["notes"])
    measure_name = "SDQM" if data["measure"] == "sdqm" else escape(str(data["measure"]).upper())
    tradeoff = (f'<section><h2>Trade-off: {measure_name} vs sag</h2><div id="view-tradeoff"></div>'
                '<p class="note">Each candidate the plan analysed; the star is the one it chose.</p></section>'
                if "view-tradeoff" in specs else "")
    title = escape(data["title"])
    triad_note = (" The arrows off the part's corner point along +x (red), +y (green) and +z (blue)."
                  if data["part"]["mesh"] is not None else "")
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="graspopt {REPORT_FORMAT}">
<style>{_CSS}</style>
<script>{_SOFTWARE_WEBGL}</script>
<script>{plotly_js()}</script>
</head><body>
<header><h1>{title}</h1><span id="verdict" class="verdict {escape(status, into="attribute")}">{escape(status)}</span>
<div class="facts">{fact_html}</div></header>
<main>
<div>
<section><div id="view-3d"></div>
<p class="note">Drag to turn the part, scroll to zoom; hover a clamp or the part for its numbers. The menu at the top left
switches the colour between load cases and between stress and sag. Clamps are numbered as in
<code>plan.summary()</code>; red ones violate a constraint.{triad_note} <button type="button" id="axes-toggle">show axes</button>
draws the axes with their ticks in metres.</p></section>
{tradeoff}
</div>
<div>
<section><h2>Verdict: {escape(status)}</h2><p id="verdict-line">{escape(verdict["line"])}</p>
<ul>{criteria}</ul>{f"<p><b>reasons:</b></p><ul>{reasons}</ul>" if reasons else ""}{diagnosis}{tried}</section>
<section><h2>Quality measures</h2>{quality_table}</section>
<section><h2>Load cases</h2>{case_table}<p class="note">{escape(data.get('stress_loads') or '')}</p></section>
<section><h2>Part</h2><p class="note">{escape(data['name'])}: {escape(part_facts)}; {escape(data['header'])};
clamp model {escape(str(data['part']['clamp_model']))}.</p>
<ul class="note">{notes}</ul></section>
</div>
<section class="wide"><h2>Clamps</h2>{clamp_table}</section>
<section class="wide"><h2>Violations</h2>{violation_table}</section>
</main>
<script id="report-data" type="application/json">{escape({k: v for k, v in data.items() if k not in ("part", "cases", "clamps", "obstacles", "keep_out", "keep_out_faces")}, into="script")}</script>
<script>
(function() {{
  function floats(text) {{  // base64 of little-endian float32 -> Float32Array
    var bytes = atob(text), n = bytes.length, out = new Uint8Array(n);
    for (var i = 0; i < n; i++) out[i] = bytes.charCodeAt(i);
    return new Float32Array(out.buffer);
  }}
  var specs = {escape(specs, into="script")};
  var config = {escape(config, into="script")};
  var fields = {escape(fields, into="script")}.map(floats);
  if (fields.length) {{  // the colour of the part: the menu's first entry, the others on its buttons
    var scene = specs["view-3d"];
    scene.data[0].intensity = fields[0];
    scene.layout.updatemenus[0].buttons.forEach(function(button, n) {{ button.args[0].intensity = [fields[n]]; }});
  }}
  var pending = Object.keys(specs).map(function(key) {{
    var spec = specs[key];
    return Plotly.newPlot(key, spec.data, spec.layout, config);
  }});
  var axes = {escape(axes, into="script")}, toggle = document.getElementById("axes-toggle");
  toggle.addEventListener("click", function() {{  // drawn on demand: their tick labels are slow to draw
    var show = toggle.textContent === "show axes";
    Plotly.relayout("view-3d", show ? axes.show : axes.hide);
    toggle.textContent = show ? "hide axes" : "show axes";
  }});
  Promise.all(pending).then(function() {{ document.body.setAttribute("data-rendered", "1"); }});
}})();
</script>
</body></html>
"""
    return page


def write_report(path, plan, **kwargs):
    """Write the HTML report of a plan (atomically).

    Parameters
    ----------
    path : str or os.PathLike
    plan : Plan, dict or str
        As for :func:`report_data`.
    **kwargs
        Passed to :func:`report_data` (``part``, ``constraints``, ``fields``, ...).

    Returns
    -------
    path : pathlib.Path
    """
    page = render_html(report_data(plan, **kwargs))
    write_atomic(path, page)
    return Path(path)
