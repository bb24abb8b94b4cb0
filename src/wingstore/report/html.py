"""The ``report.html``: the comparison table, why the two models differ, and every figure with its caption.

Images are referenced relatively (``figures/*.png``) so the directory can be moved
or served as is.  A small script records, once the page has loaded, how many
images decoded (``data-images-loaded`` / ``data-images-total`` on ``<body>``) —
what the headless-browser test reads.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..io.files import atomic_write_text

__all__ = ["write_report"]

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 3px 8px; font-size: 0.85em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.unresolved { color: #888; font-style: italic; }
figure { margin: 2em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; }
.card { border: 1px dashed #999; padding: 1em; margin: 2em 0; color: #555; }
.models { background: #f6f6f0; padding: 0.5em 1.2em; border-left: 4px solid #b90; }
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }
  document.body.setAttribute('data-images-loaded', ok);
  document.body.setAttribute('data-images-total', imgs.length);
});
"""

_HEAD = (("quantity", "quantity"), ("unit", "unit"), ("paper", "paper"), ("paper_method", "ours: paper method"),
         ("difference_paper_method", "difference"), ("converged", "ours: converged"),
         ("difference_converged", "difference"), ("large_deflection", "ours: large-deflection"),
         ("difference_large_deflection", "difference"), ("note", "note"))

_MODELS = """
<div class="models" id="models">
<h2>Two models: the paper's method and the converged one</h2>
<p><b>paper</b> is the method as published: the von K&aacute;rm&aacute;n membrane field truncated to mxy = 200
in-plane modes (eqs 1&ndash;2, 21&ndash;22) and the aerodynamic eigenmode ROM with the quasi-static correction of
eq 34. It is the reference to check another code against. <b>converged</b> keeps every physical assumption but
removes the two discretisation errors: the in-plane field is condensed exactly in the finite-element space, and the
ROM carries the first-order (rate) term of the same expansion, which brings its generalised forces within 1 % of
the full lattice up to k = 0.75 where eq 34 misses by up to 5 %.</p>
<p>The difference that matters is the plate. A truncated in-plane field cannot relax the membrane strains the
bending shapes induce, so the plate is far too stiff in stretching: along the first mode the truncation's membrane
energy is {ratio1} times the exact one (along modes 2 and 3, {ratio2} and {ratio3} times), and the figure below
shows the consequence &mdash; the same pressure
deflects the truncated plate a fraction of what it deflects the exactly condensed one, and the truncation converges
only slowly as mxy grows. This cantilevered plate is nearly inextensional: its converged von K&aacute;rm&aacute;n
stiffening is weak, so its limit cycles grow to tens of plate thicknesses before anything limits them, where the
paper's method finds &ldquo;a few h&rdquo;. Those large amplitudes also lie outside what von K&aacute;rm&aacute;n
theory supports (moderate rotations): such results are flagged below. For a user: compare your own implementation
of the paper with the <i>paper</i> column; use the <i>converged</i> column for what this theory actually predicts,
and treat large-amplitude results of either as beyond the theory's validity. The <i>large-deflection</i> column
replaces von K&aacute;rm&aacute;n's plate by a geometrically exact one (large rotations, nonlinear curvature, the
inertia of the slaved in-plane motion): the higher-order structural model the paper's conclusion asks for.</p>
{figure}
</div>
"""


def _models_section(summary: dict, static: list[dict]) -> str:
    r = summary.get("truncation_energy_ratio_mxy200") or [float("nan")] * 3
    text = _MODELS
    for k, v in enumerate(r[:3], start=1):
        text = text.replace(f"{{ratio{k}}}", f"{v:.0f}")
    return text.replace("{figure}", "".join(_figure(f) for f in static))


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def _figure(f: dict) -> str:
    if not f.get("png"):
        return f'<div class="card" id="{f["name"]}">{html.escape(f["caption"])}</div>'
    pdf = f' (<a href="{html.escape(f["pdf"])}">PDF</a>)' if f.get("pdf") else ""
    return (f'<figure id="{f["name"]}"><img src="{html.escape(f["png"])}" alt="{html.escape(f["caption"])}">'
            f'<figcaption>{html.escape(f["caption"])}{pdf}</figcaption></figure>')


def _readings_section(rows: list[dict] | None) -> str:
    """The readings of the paper's in-plane expansion side by side (``report.readings.readings_table``)."""
    if not rows:
        return ""
    readings = list(dict.fromkeys(r["reading"] for r in rows))
    quantities = list(dict.fromkeys((r["quantity"], r["unit"], r["paper"]) for r in rows))
    by = {(r["reading"], r["quantity"]): r for r in rows}
    head = "<tr><th>quantity</th><th>unit</th><th>paper</th>" + "".join(
        f"<th>ours: {html.escape(m)}</th><th>difference</th>" for m in readings) + "</tr>"
    body = []
    for q, unit, ref in quantities:
        cells = [f"<td>{_cell(q)}</td><td>{_cell(unit)}</td><td>{_cell(ref)}</td>"]
        for m in readings:
            r = by.get((m, q), {})
            d = r.get("difference")
            cells.append(f"<td>{_cell(r.get('ours'))}</td><td>{'' if d is None else f'{d:+.1%}'}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<h2 id="inplane-readings">Readings of the paper\'s in-plane expansion</h2>\n<p>The <i>paper</i> model '
            f"with <code>[plate] inplane_basis</code> set to each reading of eqs 1&ndash;2 (<code>docs/model.md</code>"
            f"): {', '.join(html.escape(m) for m in readings)}; differences relative to the paper's value (the "
            f"energy's: the exact condensation). Nothing is fitted.</p>\n<table>{head}{''.join(body)}</table>")


def write_report(path, figures: list[dict], rows: list[dict], summary: dict) -> Path:
    """Write ``report.html``: the comparison table, the figures with their captions and the run's facts."""
    from .. import __version__

    path = Path(path)
    table = ["<table><tr>" + "".join(f"<th>{label}</th>" for _, label in _HEAD) + "</tr>"]
    for r in rows:
        cells = []
        for key, _ in _HEAD:
            if not r.get("resolved", True) and key in ("paper_method", "converged", "large_deflection"):
                cells.append('<td class="unresolved">not resolved</td>')
            else:
                cells.append(f"<td>{_cell(r.get(key, ''))}</td>")
        table.append("<tr>" + "".join(cells) + "</tr>")
    table.append("</table>")
    static = [f for f in figures if f["name"] == "models_static_deflection"]
    others = [f for f in figures if f["name"] != "models_static_deflection"]
    data = "".join(f'<li><a href="{html.escape(d)}">{html.escape(d)}</a></li>' for d in summary.get("data", []))
    t = summary.get("timings", {})
    timing = ", ".join(f"{k.removesuffix('_s')} {v:.1f} s" for k, v in t.items())
    mode = "quick (fewer cases, the same record lengths)" if summary.get("quick") else "full (the paper's resolution)"
    doc = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>wingstore report</title><style>{_CSS}</style>
<script>{_SCRIPT}</script></head>
<body>
<h1>wingstore: Tang &amp; Dowell (2006) reproduced</h1>
<p>wingstore {html.escape(__version__)}; run: {mode}; {html.escape(timing)}.
Models: <b>paper</b> (the embedded default; <code>wingstore config --print</code>), <b>converged</b>
(<code>--model converged</code>) and <b>large-deflection</b> (<code>--model large-deflection</code>: the converged
model with a geometrically exact plate theory); every data file names its model in its <code>model</code>
attribute.</p>
<h2>Our numbers against the paper's</h2>
{''.join(table)}
<p>Differences are reported, not tuned away; <code>docs/validation.md</code> explains each.
A row "not resolved" needs the full run's grids (see its note).</p>
{_models_section(summary, static)}
{_readings_section(summary.get("inplane_readings"))}
<h2>Figures</h2>
{''.join(_figure(f) for f in others)}
<h2>Data (NetCDF, open with <code>xarray.open_dataset</code>)</h2>
<ul>{data}</ul>
</body></html>
"""
    return atomic_write_text(path, doc)
