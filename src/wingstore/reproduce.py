"""``wingstore reproduce``: every study of the paper on the embedded default, then the report.

Pipeline (each stage writes its NetCDF file into the output directory):

1. ``frequencies.nc`` — wing/store natural frequencies vs store span (Fig. 3);
   ``modes.nc`` — plate mode shapes.
2. ``flutter_boundary.nc`` — Uf and flutter frequency vs store span, and the wing
   alone (Fig. 4); ``vg_029.nc``, ``vg_068.nc`` — V-g / V-f data;
   ``aero_checks.nc`` — ROM vs full-lattice GAF errors and (full run) Uf vs the
   aerodynamic model, the wake relaxation α and the wake length.
3. ``sweep/sweep.nc`` — the nonlinear study, spans x gaps x U/Uf x I.C.1–3
   (Figs. 5, 8–10, 17–20); restartable (``wingstore.sweep``).
4. ``histories.nc`` — the time histories of Figs. 6, 7, 11–16.
5. ``beta0_sweep.nc`` — LCO amplitude vs β(0) at 26 m/s, y_s/c = 0.68 (Fig. 21).
6. ``transition.nc`` — Up/Uf and jump speeds per span and gap (Fig. 17).
7. figures (PNG + PDF), ``summary.json`` and ``report.html``.

``quick=True`` keeps every study but on coarser grids and shorter records (a few
minutes on two cores); the full set is the paper's resolution.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import ModelConfig, Study, Sweep
from .io.results import histories_dataset, mode_shapes_dataset, provenance, table_dataset, vg_dataset, write_dataset

__all__ = ["Plan", "plan", "reproduce", "PAPER"]

log = logging.getLogger(__name__)

#: The numbers the paper reports (SPEC §9).
PAPER = {
    "plate_frequencies_hz": [4.39, 17.84, 20.62, 42.21, 51.87],
    "store_pitch_frequency_hz": 14.63,
    "flutter_speed_029": 20.0,
    "flutter_speed_068": 24.6,
    "flutter_speed_068_experiment": 24.4,
    "span_of_min_flutter_speed": 0.28,
    "span_of_max_flutter_speed": 0.53,
    "rest_angle_deg": {0.5: 0.428, 1.0: 0.856, 1.5: 1.28, 2.0: 1.71},
    "up_over_uf": {0.42: [1, 1.06, 1.08, 1.09, 1.095], 0.55: [1, 1.18, 1.22, 1.45, 1.8],
                   0.68: [1, 1.077, 1.09, 1.17, 1.16]},
    "up_gaps": [0.0, 0.5, 1.0, 1.5, 2.0],
    "jump_068": {0.5: 1.22, 1.0: 1.54},
    "lco_frequency_068_122": {0.0: 9.22, 0.5: 10.37, 2.0: 10.37},
    "beta0_jump_deg": {0.5: (0.47, 0.55), 1.0: (0.95, 1.2)},
}

#: (figure, store span, U/Uf, gaps) of the paper's time-history figures
HISTORY_FIGURES = [
    (6, 0.29, 0.5, (0.0, 0.5, 1.0, 2.0)),
    (7, 0.29, 0.9, (0.0, 0.5, 1.0, 2.0)),
    (11, 0.29, 1.1, (0.0, 0.5, 1.0, 2.0)),
    (12, 0.29, 1.3, (0.0, 0.5, 1.0, 2.0)),
    (13, 0.68, 0.23, (0.0, 0.5, 1.0, 2.0)),
    (14, 0.68, 1.05, (0.0, 0.5, 1.0, 2.0)),
    (15, 0.68, 1.2, (0.5,)),
    (16, 0.68, 1.22, (0.0, 0.5, 2.0)),
]


@dataclass(frozen=True, kw_only=True)
class Plan:
    """Resolution of every study."""

    spans_linear: int  #: store locations for Figs. 3–4 over [0, 0.7]
    sweep: Sweep
    history_duration: float  #: [s]
    beta0_points: int  #: β(0) values over [0, 2]°
    beta0_duration: float  #: [s]
    vg_speeds: int
    #: Uf under α / wake-length changes and with the full lattice (≈ 40 s; the GAF
    #: errors of the ROM forms are always computed, they take milliseconds)
    aero_sensitivity: bool = False


def plan(quick: bool = False) -> Plan:
    """The paper's resolution, or (``quick``) a coarser one that keeps every study."""
    if quick:
        ratios = tuple(round(r, 4) for r in np.linspace(0.6, 1.5, 10))
        return Plan(spans_linear=15, sweep=Sweep(speed_ratios=ratios, duration=3.0, batch_size=120),
                    history_duration=4.0, beta0_points=11, beta0_duration=3.0, vg_speeds=30)
    return Plan(spans_linear=36, sweep=Sweep(), history_duration=10.0, beta0_points=41, beta0_duration=10.0,
                vg_speeds=80, aero_sensitivity=True)


def _bar(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, leave=False)


def linear_studies(cfg: ModelConfig, spans: np.ndarray, progress: bool = False):
    """Fig. 3 (frequencies) and Fig. 4 (flutter boundary) over ``spans``, plus the wing alone."""
    from .analysis.flutter import flutter_speed
    from .model import build_model

    n_freq = 4
    freqs = np.full((spans.size, n_freq), np.nan)
    uf = np.full(spans.size, np.nan)
    ff = np.full(spans.size, np.nan)
    with _bar(spans.size, "flutter boundary", progress) as bar:
        for i, s in enumerate(spans):
            model = build_model(cfg.with_store_span(float(s)))
            freqs[i] = model.structure.natural_frequencies()[0][:n_freq]
            r = flutter_speed(model)
            if r.speed is not None:
                uf[i], ff[i] = r.speed, r.frequency_hz
            bar.update()
    alone = flutter_speed(build_model(cfg.with_store_span(None)))
    coords = {"store_span": (spans, "1", "store location y_s/c")}
    fr = table_dataset("store_span", {"frequency": (("store_span", "mode"), freqs, "Hz",
                                                    "wing/store natural frequency (zero airspeed)")},
                       coords=coords | {"mode": (("mode",), np.arange(1, n_freq + 1), "1", "mode number")},
                       attrs=provenance(cfg))
    fb = table_dataset("store_span", {
        "flutter_speed": (uf, "m/s", "linear flutter speed Uf"),
        "flutter_frequency": (ff, "Hz", "flutter frequency"),
        "wing_alone_flutter_speed": ((), alone.speed if alone.speed is not None else np.nan, "m/s",
                                     "flutter speed of the wing without store"),
        "wing_alone_flutter_frequency": ((), alone.frequency_hz if alone.speed is not None else np.nan, "Hz",
                                         "flutter frequency of the wing without store"),
    }, coords=coords, attrs=provenance(cfg))
    return fr, fb


ALPHAS = (0.95, 0.99, 0.999)
WAKE_ROWS = (25, 35, 50)
AERO_FORMS = ("rom", "rom-static", "rom-nocorr")


def aero_study(cfg: ModelConfig, sensitivity: bool, progress: bool = False):
    """Issue-3 checks as data: ROM GAF error vs k per correction form and, with
    ``sensitivity``, Uf at y_s/c = 0.29, 0.68 for the full lattice, the paper's static-only
    ROM, each wake relaxation α and each wake length."""
    from .analysis.flutter import flutter_speed
    from .analysis.rom_accuracy import FLUTTER_K, gaf_errors, wake_sensitivity
    from .model import build_model, build_wing

    err = gaf_errors(build_wing(cfg), FLUTTER_K, AERO_FORMS)
    data = {"gaf_error": (("aero_form", "reduced_frequency"), np.array([err[k] for k in AERO_FORMS]), "1",
                          "relative GAF error vs the full lattice, first three plate modes (Frobenius)")}
    coords = {"aero_form": (("aero_form",), np.array(AERO_FORMS), "1",
                            "ROM form: rom = Ra modes + static + rate correction, rom-static = paper's eq 34, "
                            "rom-nocorr = truncation only"),
              "reduced_frequency": (("reduced_frequency",), np.array(FLUTTER_K), "1", "k = omega b / U, b = c/2")}
    if sensitivity:
        spans = (0.29, 0.68)
        with _bar(2, "aero sensitivity", progress) as bar:
            forms = ("full", "rom", "rom-static")
            uf = np.array([[flutter_speed(build_model(cfg.with_store_span(s)), (5.0, 40.0), aero=a).speed for s in spans]
                           for a in forms], dtype=float)
            bar.update()
            ws = wake_sensitivity(cfg, spans, ALPHAS, WAKE_ROWS)
            bar.update()
        data |= {"flutter_speed_by_form": (("flutter_form", "sens_span"), uf, "m/s", "Uf by aerodynamic model"),
                 "flutter_speed_by_alpha": (("alpha", "sens_span"), ws["alpha"], "m/s", "Uf vs wake relaxation alpha"),
                 "flutter_speed_by_wake_rows": (("wake_rows", "sens_span"), ws["wake_rows"], "m/s",
                                                "Uf vs number of wake rows")}
        coords |= {"flutter_form": (("flutter_form",), np.array(forms), "1", "aerodynamic model"),
                   "sens_span": (("sens_span",), np.array(spans), "1", "store location y_s/c"),
                   "alpha": (("alpha",), np.array(ALPHAS), "1", "wake relaxation of the last wake element"),
                   "wake_rows": (("wake_rows",), np.array(WAKE_ROWS), "1", "wake rows per strip")}
    return table_dataset("reduced_frequency", data, coords=coords, attrs=provenance(cfg))


def history_cases(uf: dict):
    from .analysis.simulate import Case, paper_ic

    cases, figs = [], []
    for fig, span, ratio, gaps in HISTORY_FIGURES:
        for d in gaps:
            cases.append(Case(store_span=span, speed=ratio * uf[span], gap_ratio=d, ic=paper_ic(1)))
            figs.append(fig)
    return cases, np.array(figs)


def beta0_study(cfg: ModelConfig, points: int, duration: float, progress: bool = False):
    """Fig. 21: LCO amplitudes vs β(0) (everything else zero) at 26 m/s, y_s/c = 0.68."""
    from .analysis.lco import lco_metrics
    from .analysis.simulate import Case, InitialCondition, simulate

    gaps = (0.5, 1.0)
    betas = np.linspace(0.0, 2.0, points)
    cases = [Case(store_span=0.68, speed=26.0, gap_ratio=d, ic=InitialCondition(beta_deg=float(b), name=f"beta0={b:g}"))
             for d in gaps for b in betas]
    with _bar(100, "beta(0) sweep", progress) as bar:
        hist = simulate(cases, duration=duration, config=cfg, progress=lambda f: bar.update(int(100 * f) - bar.n))
    met = lco_metrics(hist)
    shape = (len(gaps), points)
    return table_dataset("gap_ratio", {
        "w_tip_rms_over_h": (("gap_ratio", "beta0"), met.w_tip_rms_over_h.reshape(shape), "1", "LCO rms of w_tip/h"),
        "beta_rms_deg": (("gap_ratio", "beta0"), met.beta_rms_deg.reshape(shape), "degree", "LCO rms of beta"),
        "lco_frequency_hz": (("gap_ratio", "beta0"), met.frequency_hz.reshape(shape), "Hz", "dominant frequency of w_tip"),
    }, coords={"gap_ratio": (np.array(gaps), "1", "freeplay gap d"),
               "beta0": (("beta0",), betas, "degree", "initial store pitch beta(0)")},
        attrs=provenance(cfg) | {"speed_m_s": 26.0, "store_span": 0.68})


def transition_table(sweep_ds, ic: str = "IC1", config: ModelConfig | None = None):
    """Up/Uf (SPEC §8) and the jump interval of every (span, gap) from the sweep table."""
    from .analysis.lco import jump, transition_speed

    spans = np.unique(sweep_ds["store_span"].values)
    gaps = np.unique(sweep_ds["gap_ratio"].values)
    up = np.full((spans.size, gaps.size), np.nan)
    jlo = np.full_like(up, np.nan)
    jhi = np.full_like(up, np.nan)
    for i, s in enumerate(spans):
        for j, d in enumerate(gaps):
            sel = (sweep_ds["store_span"].values == s) & (sweep_ds["gap_ratio"].values == d) & \
                  (sweep_ds["ic"].values == ic)
            if not sel.any():
                continue
            r = sweep_ds["speed_ratio"].values[sel]
            a = sweep_ds["w_tip_rms_over_h"].values[sel]
            u = transition_speed(r, a)
            up[i, j] = np.nan if u is None else u
            jj = jump(r, a)
            if jj is not None:
                jlo[i, j], jhi[i, j] = jj
    dims = ("store_span", "gap_ratio")
    return table_dataset("store_span", {
        "up_over_uf": (dims, up, "1", "transition velocity Up/Uf (extrapolated supercritical amplitude meets zero)"),
        "jump_low": (dims, jlo, "1", "U/Uf just below the amplitude jump"),
        "jump_high": (dims, jhi, "1", "U/Uf just above the amplitude jump"),
    }, coords={"store_span": (spans, "1", "store location y_s/c"),
               "gap_ratio": (("gap_ratio",), gaps, "1", "freeplay gap d")},
        attrs={**provenance(config), "initial_condition": ic})


def _nearest(arr, value):
    return int(np.argmin(np.abs(np.asarray(arr) - value)))


def summarise(datasets: dict, modes_hz: np.ndarray, cfg: ModelConfig) -> list[dict]:
    """Rows (quantity, paper, ours, difference) of the report's comparison table."""
    fb, sw, tr, hs, b0 = (datasets[k] for k in ("flutter_boundary", "sweep", "transition", "histories", "beta0"))
    rows = []

    def add(quantity, paper, ours, unit="", note=""):
        diff = ""
        if isinstance(paper, (int, float)) and isinstance(ours, (int, float)) and paper and np.isfinite(ours):
            diff = f"{100 * (ours - paper) / paper:+.1f} %"
        rows.append({"quantity": quantity, "paper": paper, "ours": ours, "unit": unit, "difference": diff,
                     "note": note})

    for k, (p, o) in enumerate(zip(PAPER["plate_frequencies_hz"], modes_hz)):
        add(f"plate-alone frequency f{k + 1}", p, round(float(o), 3), "Hz", "f1 calibrated (E)" if k == 0 else "")
    add("store pitch frequency, rigid wing", PAPER["store_pitch_frequency_hz"],
        round(cfg.store.pitch_frequency_hz, 3), "Hz", "sqrt(k_s e2^2 / J_beta) from the paper's data")
    spans = fb["store_span"].values
    uf = fb["flutter_speed"].values
    for s, key in ((0.29, "flutter_speed_029"), (0.68, "flutter_speed_068")):
        i = _nearest(spans, s)
        add(f"flutter speed, y_s/c = {spans[i]:.2f}", PAPER[key], round(float(uf[i]), 2), "m/s",
            "experiment 24.4 m/s" if s == 0.68 else "")
    aero = datasets.get("aero")
    if aero is not None and "flutter_speed_by_form" in aero:
        for s, key in ((0.29, "flutter_speed_029"), (0.68, "flutter_speed_068")):
            for form, note in (("full", "full lattice (no reduction)"), ("rom-static", "paper's static-only ROM")):
                add(f"flutter speed, y_s/c = {s:.2f}, {note}", PAPER[key],
                    round(float(aero["flutter_speed_by_form"].sel(flutter_form=form, sens_span=s)), 2), "m/s")
    ok = np.isfinite(uf)
    inner = ok & (spans <= 0.7)
    add("y_s/c of minimum Uf", PAPER["span_of_min_flutter_speed"], round(float(spans[inner][np.argmin(uf[inner])]), 3))
    add("y_s/c of maximum Uf", PAPER["span_of_max_flutter_speed"], round(float(spans[inner][np.argmax(uf[inner])]), 3))
    ff = fb["flutter_frequency"].values[ok]
    add("flutter frequency root -> tip", "falls", f"{ff[0]:.2f} -> {ff[-1]:.2f} Hz", "",
        "falls" if ff[-1] < ff[0] else "does not fall")
    # rest angle: |mean beta| at y_s/c = 0.29, U/Uf nearest 0.5, I.C.1
    for d, p in PAPER["rest_angle_deg"].items():
        sel = (sw["store_span"].values == 0.29) & (sw["gap_ratio"].values == d) & (sw["ic"].values == "IC1")
        if sel.any():
            r = sw["speed_ratio"].values[sel]
            j = _nearest(r, 0.5)
            add(f"freeplay rest angle, d = {d} (y_s/c 0.29, U/Uf {r[j]:.2f})", p,
                round(abs(float(sw["beta_mean_deg"].values[sel][j])), 3), "deg", "delta/e2 = %.3f deg" %
                math.degrees(d * cfg.plate.thickness / cfg.store.e2))
    for s, vals in PAPER["up_over_uf"].items():
        if s not in tr["store_span"].values:
            continue
        for d, p in zip(PAPER["up_gaps"], vals):
            if d in tr["gap_ratio"].values:
                add(f"Up/Uf, y_s/c = {s}, d = {d}", p, round(float(tr["up_over_uf"].sel(store_span=s, gap_ratio=d)), 3))
    for d, p in PAPER["jump_068"].items():
        if 0.68 in tr["store_span"].values and d in tr["gap_ratio"].values:
            hi = float(tr["jump_high"].sel(store_span=0.68, gap_ratio=d))
            add(f"jump U/Uf, y_s/c = 0.68, d = {d}", p, round(hi, 3) if np.isfinite(hi) else "none found")
    for d, p in PAPER["lco_frequency_068_122"].items():
        sel = (hs["figure"].values == 16) & (hs["gap_ratio"].values == d)
        if sel.any():
            add(f"LCO frequency, y_s/c 0.68, U/Uf 1.22, d = {d}", p,
                round(float(hs["lco_frequency_hz"].values[sel][0]), 2), "Hz")
    from .analysis.lco import jump

    for d, (lo, hi) in PAPER["beta0_jump_deg"].items():
        jj = jump(b0["beta0"].values, b0["w_tip_rms_over_h"].sel(gap_ratio=d).values)
        ours = f"{jj[0]:.2f}-{jj[1]:.2f}" if jj else "none found"
        add(f"beta(0) of the jump, 26 m/s, d = {d}", f"{lo}-{hi}", ours, "deg")
    return rows


def reproduce(out_dir, quick: bool = False, progress: bool = True, workers: int = 0, resolution: Plan | None = None) -> dict:
    """Run every study, write data, figures and ``report.html`` into ``out_dir``; returns the summary.

    ``resolution`` overrides the grids of :func:`plan` (the tests use a tiny one).
    """
    from .analysis.lco import lco_metrics
    from .analysis.simulate import simulate
    from .analysis.flutter import vg_sweep
    from .model import build_model
    from .report.figures import make_figures
    from .report.html import write_report
    from .sweep import run_sweep

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = ModelConfig()
    p = resolution or plan(quick)
    t0 = time.perf_counter()
    timings = {}
    ds = {}

    model = build_model(cfg)
    ds["modes"] = mode_shapes_dataset(model.wing.modes, config=cfg)
    spans = np.round(np.linspace(0.0, 0.7, p.spans_linear), 4)
    spans = np.unique(np.concatenate([spans, [0.29, 0.42, 0.55, 0.68]]))
    ds["frequencies"], ds["flutter_boundary"] = linear_studies(cfg, spans, progress)
    uf = {s: float(ds["flutter_boundary"]["flutter_speed"].sel(store_span=s)) for s in (0.29, 0.42, 0.55, 0.68)}
    for s in (0.29, 0.68):
        speeds = np.linspace(2.0, 1.5 * uf[s], p.vg_speeds)
        ds[f"vg_{int(round(100 * s)):03d}"] = vg_dataset(vg_sweep(build_model(cfg.with_store_span(s)), speeds), cfg)
    timings["linear_s"] = time.perf_counter() - t0

    t = time.perf_counter()
    ds["aero"] = aero_study(cfg, p.aero_sensitivity, progress)
    timings["aero_s"] = time.perf_counter() - t

    t = time.perf_counter()
    study = Study(model=cfg, sweep=p.sweep)
    ds["sweep"] = run_sweep(study, out / "sweep", workers=workers, progress=progress,
                            uf={s: uf[s] for s in p.sweep.store_spans})
    ds["transition"] = transition_table(ds["sweep"], config=cfg)
    timings["sweep_s"] = time.perf_counter() - t

    t = time.perf_counter()
    cases, figs = history_cases(uf)
    with _bar(100, "time histories", progress) as bar:
        hist = simulate(cases, duration=p.history_duration, config=cfg,
                        progress=lambda f: bar.update(int(100 * f) - bar.n))
    h = histories_dataset(hist, cfg)
    met = lco_metrics(hist)
    h = h.assign_coords(figure=("case", figs, {"units": "1", "long_name": "paper figure the case reproduces"}))
    h["lco_frequency_hz"] = ("case", met.frequency_hz, {"units": "Hz", "long_name": "dominant frequency of w_tip"})
    h["w_tip_rms"] = ("case", met.w_tip_rms_over_h, {"units": "1", "long_name": "LCO rms of w_tip/h"})
    h["flutter_speed"] = ("case", np.array([uf[c.store_span] for c in cases]),
                          {"units": "m/s", "long_name": "linear flutter speed Uf"})
    ds["histories"] = h
    timings["histories_s"] = time.perf_counter() - t

    t = time.perf_counter()
    ds["beta0"] = beta0_study(cfg, p.beta0_points, p.beta0_duration, progress)
    timings["beta0_s"] = time.perf_counter() - t

    files = {"modes": "modes.nc", "frequencies": "frequencies.nc", "flutter_boundary": "flutter_boundary.nc",
             "vg_029": "vg_029.nc", "vg_068": "vg_068.nc", "transition": "transition.nc",
             "histories": "histories.nc", "beta0": "beta0_sweep.nc", "aero": "aero_checks.nc"}
    for key, name in files.items():
        write_dataset(ds[key], out / name)

    t = time.perf_counter()
    figures = make_figures(ds, out / "figures")
    timings["figures_s"] = time.perf_counter() - t
    rows = summarise(ds, model.wing.modes.frequencies_hz, cfg)
    timings["total_s"] = time.perf_counter() - t0
    summary = {"quick": quick, "comparison": rows, "timings": timings,
               "data": sorted([*files.values(), "sweep/sweep.nc"]), "figures": [f["png"] for f in figures]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    write_report(out / "report.html", figures, rows, summary)
    return summary

