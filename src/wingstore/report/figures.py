"""The paper's figures from the reproduce datasets (matplotlib, PNG and PDF).

Each function draws one figure from data only (no model calls) and returns the
matplotlib Figure; :func:`make_figures` saves them all (atomically) and returns,
per figure, its files and a caption naming the paper's figure it reproduces.  The
``paper`` model is drawn as the reproduction; the ``converged`` model is overlaid
(dashed) where the two differ.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogFormatter, NullFormatter  # noqa: E402

from .. import paper  # noqa: E402
from ..analysis.lco import poincare_points, spectrum  # noqa: E402
from ..io.files import save_figure  # noqa: E402
from ..plotting import gap_colour  # noqa: E402

__all__ = ["make_figures"]

IC_STYLES = {"IC1": "o-", "IC2": "s--", "IC3": "^:"}
CONVERGED = dict(ls="--", lw=1.0, alpha=0.55)
LARGE_DEFLECTION = dict(ls=":", lw=1.3, alpha=0.8)
#: the models drawn beside the paper's method: (dataset-key suffix, line style, legend tag)
OVERLAYS = (("_converged", CONVERGED, " (converged)"), ("_large_deflection", LARGE_DEFLECTION, " (large-deflection)"))
#: most points drawn per trace (min/max-preserving decimation keeps peaks and envelopes)
MAX_POINTS = 2000


def _log_y(ax) -> None:
    """A log y axis with plain-text decade labels and unlabelled minor ticks (mathtext tick labels and minor
    labels made text layout 60 % of the report's drawing time)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))
    ax.yaxis.set_minor_formatter(NullFormatter())


_colour = gap_colour


def _thin(t, *ys):
    """Decimate long traces for drawing, keeping each bin's extremes."""
    n = t.size
    if n <= MAX_POINTS:
        return (t, *ys)
    k = int(np.ceil(n / (MAX_POINTS / 2)))
    m = (n // k) * k
    out_t = np.repeat(t[:m].reshape(-1, k)[:, 0], 2)
    outs = []
    for y in ys:
        b = y[:m].reshape(-1, k)
        outs.append(np.column_stack([b.min(axis=1), b.max(axis=1)]).ravel())
    return (out_t, *outs)


def _close(values, target) -> np.ndarray:
    return np.abs(np.asarray(values, float) - target) <= 1e-6 * max(1.0, abs(target))


def _select(sw, **kw):
    sel = np.ones(sw.sizes["case"], bool)
    for k, v in kw.items():
        vals = sw[k].values
        sel &= (vals == v) if isinstance(v, str) else _close(vals, v)
    return sel


def fig3_frequencies(fr):
    """Fig. 3: wing/store natural frequencies against the store location."""
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for m in fr["mode"].values:
        ax.plot(fr["store_span"], fr["frequency"].sel(mode=m), "o-", ms=3, label=f"mode {m}")
    ax.set_xlabel("store span location $y_s/c$")
    ax.set_ylabel("natural frequency [Hz]")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def fig4_flutter(fb, fbc=None):
    """Fig. 4: flutter speed and frequency against the store location (overlay: the converged model)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    a1.plot(fb["store_span"], fb["flutter_speed"], "o-", ms=3, label="wing/store (paper method)")
    a2.plot(fb["store_span"], fb["flutter_frequency"], "o-", ms=3)
    if fbc is not None:
        a1.plot(fbc["store_span"], fbc["flutter_speed"], color="tab:purple", label="converged", **CONVERGED)
        a2.plot(fbc["store_span"], fbc["flutter_frequency"], color="tab:purple", **CONVERGED)
    a1.axhline(float(fb["wing_alone_flutter_speed"]), color="grey", ls=":", label="wing alone")
    spans, speeds = zip(*paper.FLUTTER_SPEED.items())
    a1.plot(spans, speeds, "r*", ms=10, label="paper")
    a1.plot([0.68], [paper.FLUTTER_SPEED_EXPERIMENT], "kD", ms=6, label="experiment")
    a1.set_xlabel("store span location $y_s/c$")
    a1.set_ylabel("flutter speed $U_f$ [m/s]")
    a1.legend(fontsize=7)
    a2.axhline(float(fb["wing_alone_flutter_frequency"]), color="grey", ls=":")
    a2.set_xlabel("store span location $y_s/c$")
    a2.set_ylabel("flutter frequency [Hz]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    return fig


def _amplitude_panels(curves, xlabel, overlays=(), model="paper method"):
    """Two log panels, w_tip rms / h and β rms, from [(x, w, beta, style, colour, label)] of ``model`` and
    overlays [(curves, line style, model tag)] of the other models.  Colours are the gaps (or initial
    conditions); the legend names every model by its line style."""
    from matplotlib.lines import Line2D

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for group, kw in ((curves, {}), *((c, k) for c, k, _ in overlays)):
        for x, w, b, style, colour, label in group:
            o = np.argsort(x)
            fmt = () if kw else (style,)
            a1.plot(x[o], w[o], *fmt, ms=3, color=colour, label=None if kw else label, **kw)
            a2.plot(x[o], b[o], *fmt, ms=3, color=colour, **kw)
    a1.set_ylabel("wing-tip rms $w/h$")
    a2.set_ylabel(r"store pitch rms $\beta$ [deg]")
    for a in (a1, a2):
        a.set_xlabel(xlabel)
        _log_y(a)
        a.grid(alpha=0.3, which="major")
    handles, labels = a1.get_legend_handles_labels()
    if overlays:
        handles.append(Line2D([], [], color="grey", marker="o", ms=3))
        labels.append(model)
        for _, kw, tag in overlays:
            handles.append(Line2D([], [], color="grey", **kw))
            labels.append(tag.strip(" ()"))
    a1.legend(handles, labels, fontsize=7, ncol=2)
    return fig


def _curve(sw, sel, x_name):
    return sw[x_name].values[sel], sw["w_tip_rms_over_h"].values[sel], sw["beta_rms_deg"].values[sel]


def fig_amplitude(ds, span, ic="IC1"):
    """Figs. 5, 8–10: LCO rms of w_tip/h and β vs U/Uf, one curve per gap (overlays: the other models)."""
    def curves(sw, tag):
        out = []
        for d in np.unique(sw["gap_ratio"].values):
            sel = _select(sw, store_span=span, gap_ratio=d, ic=ic)
            if sel.any():
                out.append((*_curve(sw, sel, "speed_ratio"), "o-", _colour(d), f"d = {d:g}{tag}"))
        return out

    over = [(curves(ds[f"sweep{sfx}"], ""), kw, tag) for sfx, kw, tag in OVERLAYS if f"sweep{sfx}" in ds]
    return _amplitude_panels(curves(ds["sweep"], ""), "$U/U_f$", over)


def fig17_transition(ds):
    """Fig. 17: the transition speed Up/Uf against the gap, per store location, with the paper's values."""
    tr = ds["transition"]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, s in enumerate(tr["store_span"].values):
        line, = ax.plot(tr["gap_ratio"], tr["up_over_uf"].isel(store_span=k), "o-", label=f"$y_s/c$ = {s:g}")
        for sfx, kw, _ in OVERLAYS:
            if f"transition{sfx}" in ds:
                o = ds[f"transition{sfx}"]
                ax.plot(o["gap_ratio"], o["up_over_uf"].isel(store_span=k), color=line.get_color(), **kw)
        if s in paper.UP_OVER_UF:
            ax.plot(paper.GAPS, paper.UP_OVER_UF[s], "*", color=line.get_color(), ms=8)
        tc = ds.get("transitions_continuation")
        if tc is not None and np.any(_close(tc["store_span"].values, s)):
            c = tc.isel(store_span=int(np.argmin(np.abs(tc["store_span"].values - s))))
            v = c["up_over_uf"].values
            err = np.vstack([v - c["up_low"].values, c["up_high"].values - v])
            ax.errorbar(c["gap_ratio"].values, v, yerr=np.nan_to_num(err), fmt="D", ms=4, mfc="none",
                        color=line.get_color(), capsize=2)
    ax.set_xlabel("freeplay gap $d = \\delta/h$")
    ax.set_ylabel("transition velocity $U_p/U_f$")
    ax.legend(fontsize=7, title="solid: paper method; dashed: converged; dotted: large-deflection; stars: paper;\n"
                                "diamonds: from continuation (paper method)", title_fontsize=6)
    ax.grid(alpha=0.3)
    return fig


def fig_initial_conditions(sw, span, gap):
    """Figs. 18–20: amplitude vs U for I.C.1–3 at one span and gap."""
    curves = []
    for ic, style in IC_STYLES.items():
        sel = _select(sw, store_span=span, gap_ratio=gap, ic=ic)
        if sel.any():
            curves.append((*_curve(sw, sel, "speed"), style, None, ic.replace("IC", "I.C.") + " (paper method)"))
    return _amplitude_panels(curves, "flow velocity $U$ [m/s]")


def fig21_beta0(ds):
    """Fig. 21: LCO amplitude against the initial store pitch β(0), one curve per gap."""
    def curves(b0, tag):
        return [(b0["beta0"].values, b0["w_tip_rms_over_h"].isel(gap_ratio=k).values,
                 b0["beta_rms_deg"].isel(gap_ratio=k).values, "o-", _colour(d), f"d = {d:g}{tag}")
                for k, d in enumerate(b0["gap_ratio"].values)]

    over = [(curves(ds[f"beta0{sfx}"], ""), kw, tag) for sfx, kw, tag in OVERLAYS if f"beta0{sfx}" in ds]
    fig = _amplitude_panels(curves(ds["beta0"], ""), r"initial store pitch $\beta(0)$ [deg]", over)
    for d, (lo, hi) in paper.BETA0_JUMP_DEG.items():
        fig.axes[0].axvspan(lo, hi, color=_colour(d), alpha=0.12)
    return fig


def fig_history(hs, figure):
    """Figs. 6, 7, 11–16: β(t), w/h(t), FFT of w and the phase planes, one row per gap."""
    idx = np.flatnonzero(hs["figure"].values == figure)
    fig, axes = plt.subplots(len(idx), 4, figsize=(13, 2.3 * len(idx)), squeeze=False)
    for row, i in zip(axes, idx):
        c = hs.isel(case=i)
        ok = np.isfinite(c["time"].values)
        t = c["time"].values[ok]
        w = c["w_tip_over_h"].values[ok]
        wd = c["w_tip_rate_over_h"].values[ok]
        b = c["beta"].values[ok]
        bd = c["beta_rate"].values[ok]
        d = float(c["gap_ratio"])
        tt, bb, ww = _thin(t, b, w)
        row[0].plot(tt, bb, lw=0.6, color=_colour(d), rasterized=True)
        row[0].set_ylabel(r"$\beta$ [deg]")
        status = str(c["status"].values)
        note = f" (diverged: stopped at t = {t[-1]:.2f} s)" if status == "diverged" else ""
        val = str(c["validity"].values) if "validity" in c else "ok"
        note += "" if val == "ok" else " [outside validity]"
        if "lyapunov_per_s" in c and np.isfinite(float(c["lyapunov_per_s"])):
            note += (f"; largest Lyapunov exponent {float(c['lyapunov_per_s']):+.2f} ± "
                     f"{float(c['lyapunov_error_per_s']):.2f} 1/s ({str(c['classification'].values)})")
        row[0].set_title(f"d = {d:g}{note}", fontsize=8, loc="left")
        row[1].plot(tt, ww, lw=0.6, color=_colour(d), rasterized=True)
        row[1].set_ylabel("$w_{tip}/h$")
        f, X = spectrum(w, float(c["dt"]))
        row[2].plot(f, X + 1e-300, lw=0.7, color=_colour(d))
        _log_y(row[2])
        row[2].set_xlim(0, 40)
        row[2].set_ylabel("|FFT| of $w/h$")
        h2 = w.size // 2
        row[3].plot(*_thin(w[h2:], wd[h2:]), lw=0.5, color=_colour(d), rasterized=True)
        pw, pb = poincare_points(w, wd, wd)
        row[3].plot(pw, pb, "k.", ms=3)
        row[3].set_ylabel(r"$\dot w/h$ [1/s]")
        row[3].set_xlabel("$w/h$ (last half; dots: Poincaré)")
        inset = row[0].inset_axes([0.72, 0.62, 0.27, 0.36])
        inset.plot(*_thin(b[b.size // 2:], bd[b.size // 2:]), lw=0.4, color=_colour(d))
        inset.set_xticks([])
        inset.set_yticks([])
    for a in axes[-1, :2]:
        a.set_xlabel("time [s]")
    axes[-1, 2].set_xlabel("frequency [Hz]")
    return fig


def fig_experiment_history(dsets, figure):
    """Figs. 23–24 (theory): acceleration at the trailing-edge mid-span and store pitch, with their spectra."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.6))
    runs = [(dsets["histories"], {}, "paper method")]
    runs += [(dsets[f"histories{sfx}"], kw, tag.strip(" ()")) for sfx, kw, tag in OVERLAYS if f"histories{sfx}" in dsets]
    for ds, kw, tag in runs:
        i = int(np.flatnonzero(ds["figure"].values == figure)[0])
        c = ds.isel(case=i)
        ok = np.isfinite(c["time"].values)
        t, a, b = c["time"].values[ok], c["accel"].values[ok], c["beta"].values[ok]
        dt = float(c["dt"])
        sel = t >= t[-1] - 2.0
        kw = {"lw": 0.6, **kw}
        axes[0, 0].plot(*_thin(t[sel], a[sel]), label=tag, **kw)
        axes[1, 0].plot(*_thin(t[sel], b[sel]), **kw)
        for ax, y in ((axes[0, 1], a), (axes[1, 1], b)):
            f, X = spectrum(y, dt)
            ax.plot(f, X + 1e-300, **kw)
            _log_y(ax)
    exp = paper.EXPERIMENT_LCO
    for ax in axes[:, 1]:
        ax.set_xlim(0, 40)
        if figure == 23:
            ax.axvline(exp["measured_hz"], color="r", ls=":", lw=1, label=f"experiment {exp['measured_hz']} Hz")
            ax.axvline(exp["theory_hz"], color="grey", ls=":", lw=1, label=f"paper's theory {exp['theory_hz']:g} Hz")
    axes[0, 0].set_ylabel("acceleration at (c, c/2) [m/s$^2$]")
    axes[1, 0].set_ylabel(r"$\beta$ [deg]")
    axes[1, 0].set_xlabel("time [s] (last 2 s)")
    axes[1, 1].set_xlabel("frequency [Hz]")
    axes[0, 1].set_ylabel("|FFT| of acceleration")
    axes[1, 1].set_ylabel(r"|FFT| of $\beta$")
    axes[0, 0].legend(fontsize=7)
    if figure == 23:
        axes[0, 1].legend(fontsize=7)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    return fig


def fig_accel_rms(dsets, gaps, with_pitch: bool):
    """Figs. 25–26 (theory): acceleration rms at (c, c/2) [and store pitch rms] vs U for I.C.1–3."""
    cols = len(gaps) + int(with_pitch)
    fig, axes = plt.subplots(1, cols, figsize=(4.6 * cols, 3.8), squeeze=False)
    span = paper.EXPERIMENT_STORE_SPAN
    runs = [(dsets["sweep"], {}, " (paper method)")] + [(dsets[f"sweep{sfx}"], kw, tag) for sfx, kw, tag in OVERLAYS
                                         if f"sweep{sfx}" in dsets]
    for k, d in enumerate(gaps):
        ax = axes[0, k]
        for ds, kw, tag in runs:
            for ic, style in IC_STYLES.items():
                sel = _select(ds, store_span=span, gap_ratio=d, ic=ic)
                if not sel.any():
                    continue
                u, a = ds["speed"].values[sel], ds["accel_rms_m_s2"].values[sel]
                o = np.argsort(u)
                fmt = () if kw else (style,)
                ax.plot(u[o], a[o], *fmt, ms=3, label=ic.replace("IC", "I.C.") + tag, **kw)
                if with_pitch and k == 0:
                    axes[0, -1].plot(u[o], ds["beta_rms_deg"].values[sel][o], *fmt, ms=3, **kw)
        ax.axvline(paper.FLUTTER_SPEED_EXPERIMENT, color="r", ls=":", lw=1, label="experiment: flutter 24.4 m/s")
        ax.set_title(f"d = {d:g}", fontsize=9, loc="left")
        ax.set_ylabel("acceleration rms at (c, c/2) [m/s$^2$]")
    if with_pitch:
        axes[0, -1].set_ylabel(r"store pitch rms [deg]")
    for ax in axes.ravel():
        ax.set_xlabel("flow velocity $U$ [m/s]")
        _log_y(ax)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6)
    return fig


#: the models of the bifurcation diagrams: (dataset-key suffix, row title)
DIAGRAM_MODELS = (("", "paper method"), ("_converged", "converged"), ("_large_deflection", "large-deflection"))


def _harmonics(ds: dict, span) -> str:
    """The harmonics H of the paper model's diagrams at ``span`` (from their datasets), as text."""
    hs = sorted({int(b.attrs["harmonics"]) for (s, _), b in ds["branches"].items() if abs(s - span) < 1e-9})
    return "/".join(str(h) for h in hs)


def fig_branches(ds: dict, span):
    """Beyond the paper: the bifurcation diagrams at one store span for d = 0, 0.5, 1.0, one row per model — LCO
    branches (harmonic balance, Hopf-started and seeded from marched attractors) with their stability (solid:
    stable, dashed: unstable, thin: not analysed), folds (x), bifurcations (triangles), the marched sweep's
    I.C.1-3 points and the seeding march's records (+)."""
    from .. import plotting

    rows = [(sfx, tag) for sfx, tag in DIAGRAM_MODELS if f"branches{sfx}" in ds]
    gaps = [d for (s, d) in ds["branches"] if abs(s - span) < 1e-9]
    fig, axes = plt.subplots(len(rows), len(gaps), figsize=(4.6 * len(gaps), 3.3 * len(rows)), squeeze=False)
    for r, (sfx, tag) in enumerate(rows):
        sw = ds.get(f"sweep{sfx}")
        for ax, d in zip(axes[r], gaps):
            br = ds[f"branches{sfx}"][(span, d)]
            plotting.branches(br, ax=ax)
            if sw is not None:
                for ic, mk in (("IC1", "o"), ("IC2", "s"), ("IC3", "^")):
                    sel = _select(sw, store_span=span, gap_ratio=d, ic=ic)
                    if sel.any():
                        ax.plot(sw["speed"].values[sel], sw["w_tip_rms_over_h"].values[sel], mk, ms=3, color="k",
                                alpha=0.5, mfc="none", label=f"sweep, {ic.replace('IC', 'I.C.')}")
            if "marched_speed_m_s" in br:
                ax.plot(br["marched_speed_m_s"].values, br["marched_w_tip_rms_over_h"].values, "+", ms=4,
                        color="tab:green", label="seeding march (20 s, I.C.1-3)")
            ax.set_title(f"{tag}, d = {d:g}", fontsize=9, loc="left")
            if r < len(rows) - 1:
                ax.set_xlabel("")
    axes[0, 0].legend(fontsize=6)
    return fig


def fig_basins(bs):
    """Beyond the paper: the basins of attraction at one speed (each initial condition coloured by the attractor it
    reaches), with the unstable LCOs at that speed projected onto the (β, w_tip) plane."""
    from .. import plotting

    fig = plt.figure(figsize=(12, 5))
    plotting.basins(bs, ax=fig.add_axes((0.06, 0.12, 0.5, 0.8)))
    return fig


FORM_LABELS = {"rate": "Ra = 9 + static + rate correction (converged)", "static": "Ra = 9 + static correction "
               "(eq 34, the paper's)", "none": "Ra = 9, no correction"}


def fig_rom_accuracy(aero):
    """ROM vs full-lattice GAF error vs k; with the sensitivity data, Uf vs α and wake rows."""
    sens = "flutter_speed_by_alpha" in aero
    fig, axes = plt.subplots(1, 3 if sens else 1, figsize=(13 if sens else 5.5, 3.8), squeeze=False)
    a = axes[0, 0]
    for k, form in enumerate(aero["aero_form"].values):
        a.plot(aero["reduced_frequency"], 100 * aero["gaf_error"].isel(aero_form=k), "o-", ms=3,
               label=FORM_LABELS.get(str(form), str(form)))
    _log_y(a)
    a.axhline(2.0, color="grey", ls="--", lw=0.8)
    a.set_xlabel("reduced frequency $k = \\omega b/U$")
    a.set_ylabel("GAF error vs full lattice [%]")
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
    if sens:
        for ax, var, coord, label in ((axes[0, 1], "flutter_speed_by_alpha", "alpha", "wake relaxation $\\alpha$"),
                                      (axes[0, 2], "flutter_speed_by_wake_rows", "wake_rows", "wake rows per strip")):
            for k, s in enumerate(aero["sens_span"].values):
                ax.plot(aero[coord], aero[var].isel(sens_span=k), "o-", label=f"$y_s/c$ = {s:g}")
            ax.set_xlabel(label)
            ax.set_ylabel("flutter speed $U_f$ [m/s]")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    return fig


def fig_static(st):
    """Why the models differ: static tip deflection vs uniform pressure for each in-plane condensation."""
    fig, ax = plt.subplots(figsize=(6, 4.2))
    styles = {"exact": ("k", "-", "exact condensation (converged)"), "linear": ("grey", ":", "linear plate")}
    for k, name in enumerate(st["condensation"].values):
        name = str(name)
        colour, ls, label = styles.get(name, (None, "--", f"paper's truncation, {name}"))
        if name == "mxy=200":
            label += " (the paper's)"
        ax.plot(st["pressure"], st["tip_over_h"].isel(condensation=k), color=colour, ls=ls, label=label)
    ax.set_xlabel("uniform pressure [Pa]")
    ax.set_ylabel("static tip deflection $w_{tip}/h$")
    ax.set_ylim(0, float(st["tip_over_h"].sel(condensation="exact").max()) * 1.1)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return fig


#: margins and gaps of the fixed layout [in]: left (tick labels and y label), right, bottom (x label), top (the
#: caption's title and each panel's title), between columns, between rows
LAYOUT_IN = dict(left=0.85, right=0.2, bottom=0.55, top=0.5, wspace=0.85, hspace=0.7)


def _fixed_layout(fig) -> None:
    """Place the grid of Axes with margins fixed in inches (``LAYOUT_IN``) from the figure's size: nothing
    measured (matplotlib's tight layout measured every text, half the report's drawing time); figures placed by
    hand (no grid) keep their layout."""
    specs = [ax.get_subplotspec() for ax in fig.axes if ax.get_subplotspec() is not None]
    if not specs:
        return
    nr, nc = specs[0].get_gridspec().get_geometry()
    w, h = fig.get_size_inches()
    m = LAYOUT_IN
    aw = (w - m["left"] - m["right"] - (nc - 1) * m["wspace"]) / nc
    ah = (h - m["bottom"] - m["top"] - (nr - 1) * m["hspace"]) / nr
    fig.subplots_adjust(left=m["left"] / w, right=1 - m["right"] / w, bottom=m["bottom"] / h, top=1 - m["top"] / h,
                        wspace=m["wspace"] / aw, hspace=m["hspace"] / ah)


def make_figures(ds: dict, out_dir, pdf: bool = True) -> list[dict]:
    """Draw and save every figure (PNG, and PDF with ``pdf``); returns [{"name", "png", "pdf", "caption"}]
    (Fig. 22: a card, no files)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    hs = ds["histories"]
    sw = ds["sweep"]
    over = "dashed: the converged model; dotted: the large-deflection plate"
    specs = [
        ("fig03_frequencies", lambda: fig3_frequencies(ds["frequencies"]),
         "Reproduces Fig. 3: wing/store natural frequencies vs store span location y_s/c, first four modes."),
        ("fig04_flutter", lambda: fig4_flutter(ds["flutter_boundary"], ds.get("flutter_boundary_converged")),
         "Reproduces Fig. 4: flutter speed and frequency vs store span location (no freeplay); dashed: the "
         "converged model (the large-deflection plate has the same linear system); dotted: wing alone; stars: the "
         "paper's 20 m/s (0.29) and 24.6 m/s (0.68); diamond: the experiment's 24.4 m/s."),
    ]
    for fig_no, span in paper.AMPLITUDE_FIGURES:
        if np.any(_close(sw["store_span"].values, span)):
            specs.append((f"fig{fig_no:02d}_amplitude_{int(round(span * 100)):03d}",
                          lambda span=span: fig_amplitude(ds, span),
                          f"Reproduces Fig. {fig_no}: LCO rms of the wing-tip displacement w/h and store pitch "
                          f"vs U/Uf at y_s/c = {span} for several freeplay gaps d (I.C.1); {over}."))
    titles = {6: "U/Uf = 0.5, y_s/c = 0.29", 7: "U/Uf = 0.9, y_s/c = 0.29", 11: "U/Uf = 1.1, y_s/c = 0.29",
              12: "U/Uf = 1.3, y_s/c = 0.29", 13: "U/Uf = 0.23, y_s/c = 0.68", 14: "U/Uf = 1.05, y_s/c = 0.68",
              15: "U/Uf = 1.2, d = 0.5, y_s/c = 0.68", 16: "U/Uf = 1.22, y_s/c = 0.68"}
    for fig_no, text in titles.items():
        if np.any(hs["figure"].values == fig_no):
            specs.append((f"fig{fig_no:02d}_history", lambda n=fig_no: fig_history(hs, n),
                          f"Reproduces Fig. {fig_no}: time histories of store pitch and wing-tip response, FFT of "
                          f"w/h and phase planes (inset: beta-dot vs beta) for {text} (I.C.1, paper method); each "
                          "row's title gives the largest Lyapunov exponent with its standard error."))
    specs.append(("fig17_transition", lambda: fig17_transition(ds),
                  f"Reproduces Fig. 17: transition velocity Up/Uf vs freeplay gap for several store locations "
                  f"(lines: the marched sweep's estimate); {over}; stars: the paper's values; diamonds with bars: "
                  "Up from continuation with its interval (paper method)."))
    for fig_no, ic_span, gap in paper.INITIAL_CONDITION_FIGURES:
        specs.append((f"fig{fig_no:02d}_initial_conditions", lambda g=gap, s=ic_span: fig_initial_conditions(sw, s, g),
                      f"Reproduces Fig. {fig_no}: LCO amplitudes vs flow velocity at y_s/c = {ic_span}, d = {gap:g}, "
                      "for I.C.1-3 (paper method)."))
    specs.append(("fig21_beta0", lambda: fig21_beta0(ds),
                  "Reproduces Fig. 21: LCO amplitudes vs initial store pitch beta(0) (all else zero) at 26 m/s, "
                  f"y_s/c = 0.68; {over}; shaded: the paper's jump intervals."))
    for fig_no, span, speed, d, ic in paper.EXPERIMENT_FIGURES:
        specs.append((f"fig{fig_no}_experiment_history", lambda n=fig_no: fig_experiment_history(ds, n),
                      f"Reproduces Fig. {fig_no} (theory side): acceleration at the trailing-edge mid-span and store "
                      f"pitch at {speed} m/s, d = {d:g}, I.C.{ic}, y_s/c = {span}, with their spectra (last half of "
                      f"10 s); {over}; dotted lines: the experiment's dominant 8.8 Hz and the paper's theory's 10 Hz "
                      "(Fig. 23)."))
    specs.append(("fig25_accel_rms_d0", lambda: fig_accel_rms(ds, paper.ACCELERATION_FIGURES[0][2], True),
                  "Reproduces Fig. 25 (theory side): acceleration rms at the trailing-edge mid-span and store pitch "
                  f"rms vs U for d = 0, I.C.1-3, y_s/c = 0.68; {over} (I.C.1); red dotted: the experiment's "
                  "flutter speed."))
    specs.append(("fig26_accel_rms_freeplay", lambda: fig_accel_rms(ds, paper.ACCELERATION_FIGURES[1][2], False),
                  "Reproduces Fig. 26 (theory side): acceleration rms at the trailing-edge mid-span vs U for "
                  f"d = 0.5 and 1.0, I.C.1-3, y_s/c = 0.68; {over} (I.C.1)."))
    for span in (0.29, 0.68):
        if any(abs(s - span) < 1e-9 for s, _ in ds.get("branches", {})):
            specs.append((f"branches_{int(round(100 * span)):03d}", lambda s=span: fig_branches(ds, s),
                          f"Beyond the paper: bifurcation diagrams at y_s/c = {span}, one row per model (paper method, "
                          "converged, large-deflection) — LCO branches by harmonic balance, started at the rest "
                          "states' onsets and seeded from every periodic attractor of a march (I.C.1-3), with their "
                          "Floquet stability (solid blue: stable, dashed red: unstable), folds (x), bifurcations "
                          "(triangles), the marched sweep's points (I.C.1-3) and the seeding march's records (+). "
                          f"Stability by Hill's method at the diagram's H = {_harmonics(ds, span)} harmonics; points "
                          "within the marginal band and the marched orbits are re-checked with more harmonics, the "
                          "other points are not, and at this H a stable orbit can read unstable "
                          "(docs/validation.md, marginal multipliers): the marched points are the attractors."))
    if "basins" in ds:
        specs.append(("basins_068", lambda: fig_basins(ds["basins"]),
                      "Beyond the paper: basins of attraction at y_s/c = 0.68, 26 m/s, d = 0.5 (paper method; where "
                      "Fig. 21 jumps): the attractor each initial condition beta(0) x w(0) reaches after 10 s, with "
                      "the unstable LCOs at this speed projected onto the plane."))
    if "aero" in ds:
        specs.append(("aero_rom_accuracy", lambda: fig_rom_accuracy(ds["aero"]),
                      "Beyond the paper: the eigenmode ROM against the full lattice (GAF error of the first three "
                      "plate modes vs k; dashed: 2 %) and, in the full run, Uf vs the wake relaxation alpha and the "
                      "wake length."))
    if "static" in ds:
        specs.append(("models_static_deflection", lambda: fig_static(ds["static"]),
                      "Why the two models differ: static tip deflection under a uniform pressure for the exact "
                      "in-plane condensation, the paper's truncation to mxy in-plane modes and the linear plate."))
    done = [{"name": "fig22_photograph", "png": None, "pdf": None,
             "caption": "Fig. 22 of the paper is a photograph of the experimental store model: not reproducible."}]
    for name, draw, caption in specs:
        fig = draw()
        fig.suptitle(caption.split(":")[0], fontsize=9, x=0.01, ha="left")
        _fixed_layout(fig)
        png = out / f"{name}.png"
        save_figure(fig, png, dpi=110)
        pdf_path = None
        if pdf:
            pdf_path = out / f"{name}.pdf"
            save_figure(fig, pdf_path)
        plt.close(fig)
        done.append({"name": name, "png": str(png.relative_to(out.parent)),
                     "pdf": str(pdf_path.relative_to(out.parent)) if pdf_path else None, "caption": caption})
    return sorted(done, key=lambda f: (not f["name"].startswith("fig"), f["name"]))
