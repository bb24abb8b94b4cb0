"""Figures and the ``clearance.html`` page of a clearance (matplotlib; imported only to write them)."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..io.files import atomic_write_text, save_figure

__all__ = ["make_figures", "write_html"]


def _band(ax, x, est, lo, hi, label, colour):
    x = np.asarray(x, float)
    ax.plot(x, est, "o-", color=colour, label=label)
    ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)


def make_figures(summary: dict, out_dir) -> list[dict]:
    """Exceedance probability vs speed (with 95 % bands), amplitude quantiles vs speed, allowable gap vs speed,
    Sobol bars; PNG files under ``out_dir/figures``; returns their names and captions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fdir = Path(out_dir) / "figures"
    u = summary["speeds_m_s"]
    figs = []
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _band(ax, u, summary["p_lco"], summary["p_lco_ci_low"], summary["p_lco_ci_high"], "LCO", "k")
    for k, (name, lim) in enumerate(summary["limits"].items()):
        _band(ax, u, lim["probability"], lim["ci_low"], lim["ci_high"], f"{name} > {lim['threshold']:g}",
              colours[k % len(colours)])
    ax.set_xlabel("U [m/s]")
    ax.set_ylabel("probability")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_figure(fig, fdir / "exceedance.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    figs.append({"file": "figures/exceedance.png", "caption": "Probability of an LCO (w_tip rms/h above "
                 f"{summary['lco_floor_w_tip_rms_over_h']:g}) and of exceeding each limit against airspeed, with "
                 f"95 % bands ({summary['ci_method']})."})

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    q = summary["quantiles"]["w_tip_rms_over_h"]
    for k, key in enumerate(("p50", "p90", "p99")):
        v = np.array([np.nan if x is None else x for x in q[key]], float)
        ax.plot(u, v, "o-", color=colours[k], label=key.upper())
    ax.set_xlabel("U [m/s]")
    ax.set_ylabel("w_tip rms / h")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_figure(fig, fdir / "quantiles.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    figs.append({"file": "figures/quantiles.png", "caption": "Quantiles of the wing-tip LCO amplitude against "
                 "airspeed (a failed sample counts as infinite: a quantile that falls on one is not drawn)."})

    ag = summary.get("allowable_gap_ratio")
    if ag:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        v = np.array([np.nan if x is None else x for x in ag["value"]], float)
        lo = np.array([np.nan if x is None else x for x in ag["ci_low"]], float)
        hi = np.array([np.nan if x is None else x for x in ag["ci_high"]], float)
        _band(ax, u, v, lo, hi, f"P(exceed) < {ag['p_star']:g} ({ag['method']})", "C0")
        ax.set_xlabel("U [m/s]")
        ax.set_ylabel("allowable gap ratio d = delta/h")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        save_figure(fig, fdir / "allowable_gap.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs.append({"file": "figures/allowable_gap.png", "caption": "Allowable freeplay against airspeed: the "
                     f"largest gap whose probability of exceeding any limit stays below {ag['p_star']:g}, with "
                     f"its 95 % band (method: {ag['method']})."})

    for s, r in (summary.get("sobol") or {}).items():
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        x = np.arange(len(r["inputs"]))
        ax.bar(x - 0.2, r["S1"], 0.4, yerr=r["S1_conf"], label="S1", capsize=3)
        ax.bar(x + 0.2, r["ST"], 0.4, yerr=r["ST_conf"], label="ST", capsize=3)
        ax.set_xticks(x, r["inputs"], rotation=20, fontsize=8)
        ax.set_ylabel("Sobol index")
        ax.set_title(f"U = {r['speed_m_s']:g} m/s", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        name = f"figures/sobol_{s}.png"
        save_figure(fig, Path(out_dir) / name, dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs.append({"file": name, "caption": f"First-order and total Sobol indices of the wing-tip amplitude at "
                     f"U = {r['speed_m_s']:g} m/s (Saltelli's design, SALib; bars: 95 % intervals)."})
    return figs


def _num(v) -> str:
    return "&ndash;" if v is None else f"{v:.4g}"


def write_html(path, summary: dict, figures: list[dict]) -> Path:
    """``clearance.html``: the inputs, the table per speed, the figures (the report's style)."""
    from ..report.html import _CSS, _SCRIPT

    e = html.escape
    rows = []
    for s, u in enumerate(summary["speeds_m_s"]):
        cells = [f"{u:.4g}", f"{_num(summary['p_lco'][s])} [{_num(summary['p_lco_ci_low'][s])}, "
                             f"{_num(summary['p_lco_ci_high'][s])}]"]
        for lim in summary["limits"].values():
            cells.append(f"{_num(lim['probability'][s])} [{_num(lim['ci_low'][s])}, {_num(lim['ci_high'][s])}]")
        q = summary["quantiles"]["w_tip_rms_over_h"]
        cells += [_num(q["p50"][s]), _num(q["p90"][s]), _num(q["p99"][s]), _num(summary["share_irregular"][s])]
        ag = summary.get("allowable_gap_ratio")
        if ag:
            cells.append(f"{_num(ag['value'][s])} [{_num(ag['ci_low'][s])}, {_num(ag['ci_high'][s])}]")
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    head = ["U [m/s]", "P(LCO)"] + [f"P({e(n)} &gt; {lim['threshold']:g})" for n, lim in summary["limits"].items()]
    head += ["P50", "P90", "P99", "chaotic / quasi-periodic"]
    if summary.get("allowable_gap_ratio"):
        head.append(f"allowable d (P &lt; {summary['allowable_gap_ratio']['p_star']:g})")
    inputs = "".join(f"<li><code>{e(i['name'])}</code>: {e(i['dist'])} "
                     + ", ".join(f"{e(k)} = {v:g}" for k, v in i.items() if k not in ("name", "dist")) + "</li>"
                     for i in summary["inputs"]) or "<li>none: the deterministic case</li>"
    failed = summary["failed_runs"]
    figs = "".join(f'<figure><img src="{e(f["file"])}" alt="{e(f["file"])}"><figcaption>{e(f["caption"])}'
                   "</figcaption></figure>" for f in figures)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>wingstore clearance</title><style>{_CSS}</style></head>
<body>
<h1>Freeplay clearance ({e(summary['model'])} model)</h1>
<p>{summary['n_samples']} samples ({e(summary['sampler'])}, seed {summary['seed']}, {summary['replicates']}
replicate(s)), {summary['n_runs']} runs of {summary['duration_s']:g} s. Response homogeneous in the gap:
{'yes (one run per sample and speed gives every gap)' if summary['homogeneous_in_gap'] else 'no'}.
95 % intervals: {e(summary['ci_method'])}. An LCO is a sustained oscillation with w_tip rms/h above
{summary['lco_floor_w_tip_rms_over_h']:g}. {failed} run(s) diverged, kept growing or left the model's validity:
each counts as exceeding every limit (listed in <code>summary.json</code>).</p>
<h2>Uncertain inputs</h2><ul>{inputs}</ul>
<h2>Per speed</h2>
<table><tr>{''.join(f'<th>{h}</th>' for h in head)}</tr>{''.join(rows)}</table>
{figs}
<script>{_SCRIPT}</script>
</body></html>
"""
    return atomic_write_text(path, page)
