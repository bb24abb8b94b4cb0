"""The paper's figures from the reproduce datasets (matplotlib, PNG and PDF).

Each function draws one figure from data only (no model calls) and returns the
matplotlib Figure; :func:`make_figures` saves them all and returns, per figure,
its files and a caption naming the paper's figure it reproduces.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.lco import poincare_points, spectrum  # noqa: E402

__all__ = ["make_figures"]

GAP_COLOURS = {0.0: "k", 0.5: "tab:blue", 1.0: "tab:orange", 1.5: "tab:green", 2.0: "tab:red"}
IC_STYLES = {"IC1": "o-", "IC2": "s--", "IC3": "^:"}


def _colour(d):
    return GAP_COLOURS.get(float(d), None)


def fig3_frequencies(fr):
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for m in fr["mode"].values:
        ax.plot(fr["store_span"], fr["frequency"].sel(mode=m), "o-", ms=3, label=f"mode {m}")
    ax.set_xlabel("store span location $y_s/c$")
    ax.set_ylabel("natural frequency [Hz]")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def fig4_flutter(fb):
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    a1.plot(fb["store_span"], fb["flutter_speed"], "o-", ms=3, label="wing/store")
    a1.axhline(float(fb["wing_alone_flutter_speed"]), color="grey", ls="--", label="wing alone")
    a1.plot([0.29, 0.68], [20.0, 24.6], "r*", ms=10, label="paper")
    a1.set_xlabel("store span location $y_s/c$")
    a1.set_ylabel("flutter speed $U_f$ [m/s]")
    a1.legend()
    a2.plot(fb["store_span"], fb["flutter_frequency"], "o-", ms=3)
    a2.axhline(float(fb["wing_alone_flutter_frequency"]), color="grey", ls="--")
    a2.set_xlabel("store span location $y_s/c$")
    a2.set_ylabel("flutter frequency [Hz]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _select(sw, **kw):
    sel = np.ones(sw.sizes["case"], bool)
    for k, v in kw.items():
        sel &= sw[k].values == v
    return sel


def _amplitude_panels(curves, xlabel):
    """Two log panels, w_tip rms / h and β rms, from [(x, w, beta, style, colour, label)]."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for x, w, b, style, colour, label in curves:
        o = np.argsort(x)
        a1.plot(x[o], w[o], style, ms=3, color=colour, label=label)
        a2.plot(x[o], b[o], style, ms=3, color=colour)
    a1.set_ylabel("wing-tip rms $w/h$")
    a2.set_ylabel(r"store pitch rms $\beta$ [deg]")
    for a in (a1, a2):
        a.set_xlabel(xlabel)
        a.set_yscale("log")
        a.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _curve(sw, sel, x_name):
    return sw[x_name].values[sel], sw["w_tip_rms_over_h"].values[sel], sw["beta_rms_deg"].values[sel]


def fig_amplitude(sw, span, ic="IC1"):
    """Figs. 5, 8–10: LCO rms of w_tip/h and β vs U/Uf, one curve per gap."""
    curves = []
    for d in np.unique(sw["gap_ratio"].values):
        sel = _select(sw, store_span=span, gap_ratio=d, ic=ic)
        if sel.any():
            curves.append((*_curve(sw, sel, "speed_ratio"), "o-", _colour(d), f"d = {d:g}"))
    return _amplitude_panels(curves, "$U/U_f$")


def fig17_transition(tr):
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for s in tr["store_span"].values:
        ax.plot(tr["gap_ratio"], tr["up_over_uf"].sel(store_span=s), "o-", label=f"$y_s/c$ = {s:g}")
    ax.set_xlabel("freeplay gap $d = \\delta/h$")
    ax.set_ylabel("transition velocity $U_p/U_f$")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def fig_initial_conditions(sw, span, gap):
    """Figs. 18–20: amplitude vs U for I.C.1–3 at one span and gap."""
    curves = []
    for ic, style in IC_STYLES.items():
        sel = _select(sw, store_span=span, gap_ratio=gap, ic=ic)
        if sel.any():
            curves.append((*_curve(sw, sel, "speed"), style, None, ic.replace("IC", "I.C.")))
    return _amplitude_panels(curves, "flow velocity $U$ [m/s]")


def fig21_beta0(b0):
    curves = [(b0["beta0"].values, b0["w_tip_rms_over_h"].sel(gap_ratio=d).values,
               b0["beta_rms_deg"].sel(gap_ratio=d).values, "o-", _colour(d), f"d = {d:g}") for d in b0["gap_ratio"].values]
    return _amplitude_panels(curves, r"initial store pitch $\beta(0)$ [deg]")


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
        row[0].plot(t, b, lw=0.6, color=_colour(d))
        row[0].set_ylabel(r"$\beta$ [deg]")
        status = str(c["status"].values)
        note = f" (diverged: stopped at t = {t[-1]:.2f} s)" if status == "diverged" else ""
        row[0].set_title(f"d = {d:g}{note}", fontsize=9, loc="left")
        row[1].plot(t, w, lw=0.6, color=_colour(d))
        row[1].set_ylabel("$w_{tip}/h$")
        f, X = spectrum(w, float(c["dt"]))
        row[2].semilogy(f, X + 1e-300, lw=0.7, color=_colour(d))
        row[2].set_xlim(0, 40)
        row[2].set_ylabel("|FFT| of $w/h$")
        row[3].plot(w[w.size // 2:], wd[w.size // 2:], lw=0.5, color=_colour(d))
        pw, pb = poincare_points(w, wd, wd)
        row[3].plot(pw, pb, "k.", ms=3)
        row[3].set_ylabel(r"$\dot w/h$ [1/s]")
        row[3].set_xlabel("$w/h$ (last half; dots: Poincaré)")
        inset = row[0].inset_axes([0.72, 0.62, 0.27, 0.36])
        inset.plot(b[b.size // 2:], bd[b.size // 2:], lw=0.4, color=_colour(d))
        inset.set_xticks([])
        inset.set_yticks([])
    for a in axes[-1, :2]:
        a.set_xlabel("time [s]")
    axes[-1, 2].set_xlabel("frequency [Hz]")
    fig.tight_layout()
    return fig


FORM_LABELS = {"rom": "Ra = 9 + static + rate correction (default)", "rom-static": "Ra = 9 + static correction (eq 34)",
               "rom-nocorr": "Ra = 9, no correction"}


def fig_rom_accuracy(aero):
    """ROM vs full-lattice GAF error vs k; with the sensitivity data, Uf vs α and wake rows."""
    sens = "flutter_speed_by_alpha" in aero
    fig, axes = plt.subplots(1, 3 if sens else 1, figsize=(13 if sens else 5.5, 3.8), squeeze=False)
    a = axes[0, 0]
    for form in aero["aero_form"].values:
        a.semilogy(aero["reduced_frequency"], 100 * aero["gaf_error"].sel(aero_form=form), "o-", ms=3,
                   label=FORM_LABELS.get(str(form), str(form)))
    a.axhline(2.0, color="grey", ls="--", lw=0.8)
    a.set_xlabel("reduced frequency $k = \\omega b/U$")
    a.set_ylabel("GAF error vs full lattice [%]")
    a.legend(fontsize=7)
    a.grid(alpha=0.3, which="both")
    if sens:
        for ax, var, coord, label in ((axes[0, 1], "flutter_speed_by_alpha", "alpha", "wake relaxation $\\alpha$"),
                                      (axes[0, 2], "flutter_speed_by_wake_rows", "wake_rows", "wake rows per strip")):
            for s in aero["sens_span"].values:
                ax.plot(aero[coord], aero[var].sel(sens_span=s), "o-", label=f"$y_s/c$ = {s:g}")
            ax.set_xlabel(label)
            ax.set_ylabel("flutter speed $U_f$ [m/s]")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    return fig


def make_figures(ds: dict, out_dir) -> list[dict]:
    """Draw and save every figure; returns [{"name", "png", "pdf", "caption"}]."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    hs = ds["histories"]
    sw = ds["sweep"]
    specs = [
        ("fig03_frequencies", lambda: fig3_frequencies(ds["frequencies"]),
         "Reproduces Fig. 3: wing/store natural frequencies vs store span location y_s/c, first four modes."),
        ("fig04_flutter", lambda: fig4_flutter(ds["flutter_boundary"]),
         "Reproduces Fig. 4: flutter speed and frequency vs store span location (no freeplay); "
         "dashed: wing alone; stars: the paper's 20 m/s (0.29) and 24.6 m/s (0.68)."),
    ]
    for fig_no, span in ((5, 0.29), (8, 0.42), (9, 0.55), (10, 0.68)):
        if np.any(sw["store_span"].values == span):
            specs.append((f"fig{fig_no:02d}_amplitude_{int(round(span * 100)):03d}",
                          lambda span=span: fig_amplitude(sw, span),
                          f"Reproduces Fig. {fig_no}: LCO rms of the wing-tip displacement w/h and store pitch "
                          f"vs U/Uf at y_s/c = {span} for several freeplay gaps d (I.C.1)."))
    titles = {6: "U/Uf = 0.5, y_s/c = 0.29", 7: "U/Uf = 0.9, y_s/c = 0.29", 11: "U/Uf = 1.1, y_s/c = 0.29",
              12: "U/Uf = 1.3, y_s/c = 0.29", 13: "U/Uf = 0.23, y_s/c = 0.68", 14: "U/Uf = 1.05, y_s/c = 0.68",
              15: "U/Uf = 1.2, d = 0.5, y_s/c = 0.68", 16: "U/Uf = 1.22, y_s/c = 0.68"}
    for fig_no, text in titles.items():
        if np.any(hs["figure"].values == fig_no):
            specs.append((f"fig{fig_no:02d}_history", lambda n=fig_no: fig_history(hs, n),
                          f"Reproduces Fig. {fig_no}: time histories of store pitch and wing-tip response, FFT of "
                          f"w/h and phase planes (inset: beta-dot vs beta) for {text} (I.C.1)."))
    specs.append(("fig17_transition", lambda: fig17_transition(ds["transition"]),
                  "Reproduces Fig. 17: transition velocity Up/Uf vs freeplay gap for several store locations."))
    for fig_no, gap in ((18, 0.0), (19, 0.5), (20, 1.0)):
        specs.append((f"fig{fig_no:02d}_initial_conditions", lambda g=gap: fig_initial_conditions(sw, 0.68, g),
                      f"Reproduces Fig. {fig_no}: LCO amplitudes vs flow velocity at y_s/c = 0.68, d = {gap:g}, "
                      "for I.C.1-3."))
    specs.append(("fig21_beta0", lambda: fig21_beta0(ds["beta0"]),
                  "Reproduces Fig. 21: LCO amplitudes vs initial store pitch beta(0) (all else zero) at 26 m/s, "
                  "y_s/c = 0.68."))
    if "aero" in ds:
        specs.append(("aero_rom_accuracy", lambda: fig_rom_accuracy(ds["aero"]),
                      "Beyond the paper: the eigenmode ROM against the full lattice (GAF error of the first three "
                      "plate modes vs k; dashed: 2 %) and, in the full run, Uf vs the wake relaxation alpha and the "
                      "wake length."))
    done = []
    for name, draw, caption in specs:
        fig = draw()
        fig.suptitle(caption.split(":")[0], fontsize=9, x=0.01, ha="left")
        fig.tight_layout(rect=(0, 0, 1, 0.97))
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        fig.savefig(png, dpi=110)
        fig.savefig(pdf)
        plt.close(fig)
        done.append({"name": name, "png": str(png.relative_to(out.parent)), "pdf": str(pdf.relative_to(out.parent)),
                     "caption": caption})
    return done
