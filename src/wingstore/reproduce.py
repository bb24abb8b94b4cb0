"""``wingstore reproduce``: every study of the paper, with its method and with the converged one.

Two named models (``wingstore.config.MODELS``) run side by side: ``paper`` — the
method as published (in-plane truncation to mxy = 200 modes, the eq 34 static
ROM) — runs every study; ``converged`` — exact membrane condensation,
rate-corrected ROM — runs the flutter boundary and the nonlinear studies again.
Every number the paper reports (``wingstore.paper``) gets one table row: the
paper's value, ours with each model, the differences, and whether the run's
resolution resolves it.

Pipeline (each stage writes its NetCDF file into the output directory; files of
the converged model carry ``_converged``):

1. ``frequencies.nc`` (Fig. 3), ``modes.nc`` (plate mode shapes);
2. ``flutter_boundary[_converged].nc`` (Fig. 4; the span of minimum and maximum Uf is
   refined by Brent's method, so it does not depend on the grid), ``vg_029.nc``,
   ``vg_068.nc``; ``aero_checks.nc`` (ROM vs full lattice; the full run adds Uf vs
   the aerodynamic model, α and the wake length);
3. ``sweep[_converged]/sweep.nc`` — the nonlinear study (Figs. 5, 8–10, 17–20, 25–26);
4. ``histories[_converged].nc`` — Figs. 6, 7, 11–16 and the theory of Figs. 23–24;
5. ``rest_angles[_converged].nc`` — the freeplay rest angles (Fig. 6a), 10 s records;
6. ``beta0_sweep[_converged].nc`` — LCO amplitude vs β(0) (Fig. 21);
7. ``transition[_converged].nc`` — Up/Uf and jump speeds (Fig. 17) marched; ``branches/`` — the bifurcation
   diagrams of every model (seeded continuation); ``transitions_continuation[_converged].nc`` — Up/Uf, the jumps
   and the beta(0) thresholds from continuation, each with its interval (``wingstore.analysis.transitions``);
8. ``static_deflection.nc`` — tip deflection vs uniform pressure for the exact
   condensation, the paper's truncation at mxy = 50/200/800 and the linear plate;
9. figures (PNG + PDF), ``summary.json`` and ``report.html``.

``quick=True`` runs fewer cases with the same record lengths: Up, the jumps and the
β(0) thresholds come from continuation in both runs (their rows carry the marched
estimate beside, None where the quick grid does not resolve it); a quantity only a
grid gives (the Uf sensitivities) is not computed; every other row equals the full
run's.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import logging
import os
import time
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr

from . import paper
from .config import InitialCondition, ModelConfig, Study, Sweep
from .io.files import atomic_write_text, check_writable
from .io.results import (histories_dataset, jsonable, mode_shapes_dataset, provenance, table_dataset, vg_dataset,
                         write_dataset)

__all__ = ["Plan", "plan", "reproduce", "MODEL_NAMES"]

log = logging.getLogger(__name__)

#: the models of the report: the reproduction, then the converged model and the large-deflection plate beside it
MODEL_NAMES = ("paper", "converged", "large-deflection")
#: the table's column of each model
COLUMNS = {"paper": "paper_method", "converged": "converged", "large-deflection": "large_deflection"}


@dataclass(frozen=True, kw_only=True)
class Plan:
    """Resolution of every study."""

    spans_linear: int  #: store locations for Figs. 3–4 over [0, 0.7]
    sweep: Sweep
    history_duration: float  #: [s]
    beta0_points: int  #: β(0) values over [0, 2]°
    beta0_duration: float  #: [s]
    vg_speeds: int
    #: Uf under α / wake-length changes and with the full lattice (the GAF errors of the ROM forms are
    #: always computed, they take milliseconds)
    aero_sensitivity: bool = False
    #: the grids resolve Up, the jumps and the β(0) interval (the paper's resolution)
    resolves_grids: bool = True
    label: str = "full"
    #: H of the bifurcation diagrams: orbit error ≈ 4e-4 with freeplay, 1e-6 without (``analysis.branches``); the
    #: Floquet multipliers (Hill's method, the cost of a diagram) cost ~ H³
    branch_harmonics: int = 8
    branch_stability_every: int = 4  #: Floquet multipliers at every k-th branch point
    branch_max_points: int = 200  #: most points of one branch
    #: the (store span, gap) of the bifurcation diagrams (every model; seeded from marches at I.C.1-3)
    branch_cases: tuple = ((0.29, 0.0), (0.29, 0.5), (0.29, 1.0), (0.68, 0.0), (0.68, 0.5), (0.68, 1.0))
    basin_grid: int = 32  #: the basin map's initial conditions per axis
    #: the (store span, gap) whose Up and jump come from continuation (``analysis.transitions``; every model):
    #: the comparison table's
    transition_cases: tuple = tuple((s, d) for s in (0.42, 0.55, 0.68) for d in paper.GAPS)
    #: U/Uf range of the branches and step of the march that seeds them (I.C.1; I.C.1-3 for the diagrams)
    branch_range: tuple = (0.9, 1.6)
    seed_step: float = 0.05
    seed_duration: float = 20.0  #: [s] of each seeding record (its last quarter is classified)
    transition_tol: float = 0.002  #: U/Uf: the switches between attractors bisected by marching to this
    beta0_tol: float = 0.01  #: [deg]: the beta(0) threshold bisected by marching to this
    #: the paper's truncations of the static study (in-plane modes mxy; 200 is the paper model's)
    static_mxy: tuple = (50, 200, 800)


def plan(quick: bool = False) -> Plan:
    """The paper's resolution, or (``quick``) fewer cases with the same record lengths."""
    if quick:
        ratios = (0.6, 0.9, 1.05, 1.2, 1.5)
        return Plan(spans_linear=15, sweep=Sweep(speed_ratios=ratios, batch_size=120), history_duration=10.0,
                    beta0_points=9, beta0_duration=10.0, vg_speeds=30, resolves_grids=False, label="quick",
                    branch_harmonics=4, branch_stability_every=10, branch_max_points=40, basin_grid=12,
                    seed_step=0.1, transition_tol=0.005)
    return Plan(spans_linear=36, sweep=Sweep(), history_duration=10.0, beta0_points=41, beta0_duration=10.0,
                vg_speeds=80, aero_sensitivity=True)


def _bar(total: int, desc: str, enabled: bool):
    from .io.terminal import progress_bar

    return progress_bar(total, desc, enabled)


def _progress(bar):
    return lambda f: bar.update(int(100 * f) - bar.n)


# --- linear studies -------------------------------------------------------------------------------

def linear_studies(cfg: ModelConfig, spans: np.ndarray, progress: bool = False, frequencies: bool = True):
    """Fig. 3 (frequencies) and Fig. 4 (flutter boundary) over ``spans``, plus the wing alone; the spans of
    minimum and maximum Uf refined by Brent's method (bounded) around the grid's extremes."""
    from scipy.optimize import minimize_scalar

    from .analysis.flutter import flutter_speed
    from .model import build_model

    def uf_at(s):
        r = flutter_speed(build_model(cfg.with_store_span(float(s))))
        return (r.speed, r.frequency_hz) if r.speed is not None else (np.nan, np.nan)

    n_freq = 4
    freqs = np.full((spans.size, n_freq), np.nan)
    uf = np.full(spans.size, np.nan)
    ff = np.full(spans.size, np.nan)
    with _bar(spans.size, f"flutter boundary ({cfg.model_name})", progress) as bar:
        for i, s in enumerate(spans):
            if frequencies:
                freqs[i] = build_model(cfg.with_store_span(float(s))).structure.natural_frequencies()[0][:n_freq]
            uf[i], ff[i] = uf_at(s)
            bar.update()
    alone = flutter_speed(build_model(cfg.with_store_span(None)))
    extremes = {}
    ok = np.isfinite(uf)
    for name, sign in (("min", 1.0), ("max", -1.0)):
        k = int(np.argmin(sign * np.where(ok, uf, np.inf * sign)))
        lo, hi = spans[max(k - 1, 0)], spans[min(k + 1, spans.size - 1)]
        res = minimize_scalar(lambda s: sign * uf_at(s)[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-3})
        extremes[name] = (float(res.x), float(sign * res.fun))
    coords = {"store_span": (spans, "1", "store location y_s/c")}
    attrs = provenance(cfg)
    fr = table_dataset("store_span", {"frequency": (("store_span", "mode"), freqs, "Hz",
                                                    "wing/store natural frequency (zero airspeed)")},
                       coords=coords | {"mode": (("mode",), np.arange(1, n_freq + 1), "1", "mode number")},
                       attrs=attrs)
    fb = table_dataset("store_span", {
        "flutter_speed": (uf, "m/s", "linear flutter speed Uf"),
        "flutter_frequency": (ff, "Hz", "flutter frequency"),
        "wing_alone_flutter_speed": ((), alone.speed if alone.speed is not None else np.nan, "m/s",
                                     "flutter speed of the wing without store"),
        "wing_alone_flutter_frequency": ((), alone.frequency_hz if alone.speed is not None else np.nan, "Hz",
                                         "flutter frequency of the wing without store"),
        "span_of_min_flutter_speed": ((), extremes["min"][0], "1", "y_s/c of minimum Uf (Brent, 1e-3)"),
        "min_flutter_speed": ((), extremes["min"][1], "m/s", "minimum Uf over the store span"),
        "span_of_max_flutter_speed": ((), extremes["max"][0], "1", "y_s/c of maximum Uf (Brent, 1e-3)"),
        "max_flutter_speed": ((), extremes["max"][1], "m/s", "maximum Uf over the store span"),
    }, coords=coords, attrs=attrs)
    return fr, fb


ALPHAS = (0.95, 0.99, 0.999)
WAKE_ROWS = (25, 35, 50)
AERO_FORMS = ("rate", "static", "none")


def aero_study(cfg: ModelConfig, sensitivity: bool, uf: dict, progress: bool = False):
    """ROM vs full-lattice GAF error vs k per correction form and, with ``sensitivity``, Uf at y_s/c = 0.29,
    0.68 for the full lattice and each ROM form, each wake relaxation α and each wake length (each searched
    in 0.85–1.15 of that span's Uf)."""
    from .analysis.flutter import flutter_speed
    from .analysis.rom_accuracy import FLUTTER_K, gaf_errors, wake_sensitivity
    from .model import build_model, build_wing

    err = gaf_errors(build_wing(cfg), cfg.rom, FLUTTER_K, AERO_FORMS)
    data = {"gaf_error": (("aero_form", "reduced_frequency"), np.array([err[k] for k in AERO_FORMS]), "1",
                          "relative GAF error vs the full lattice, first three plate modes (Frobenius)")}
    coords = {"aero_form": (("aero_form",), np.array(AERO_FORMS), "1",
                            "[rom] correction: rate = Ra modes + static + rate correction, static = the paper's "
                            "eq 34, none = truncation only"),
              "reduced_frequency": (("reduced_frequency",), np.array(FLUTTER_K), "1", "k = omega b / U, b = c/2")}
    if sensitivity:
        spans = (0.29, 0.68)
        rng = {s: (0.85 * uf[s], 1.15 * uf[s]) for s in spans}
        with _bar(2, "aero sensitivity", progress) as bar:
            forms = ("full", "rate", "static")

            def one(form, s):
                m = build_model(replace(cfg, rom=replace(cfg.rom, correction="rate" if form == "full" else form))
                                .with_store_span(s))
                r = flutter_speed(m, rng[s], step=0.5, full_lattice=form == "full")
                return np.nan if r.speed is None else r.speed

            ufs = np.array([[one(a, s) for s in spans] for a in forms], dtype=float)
            bar.update()
            ws = wake_sensitivity(cfg, spans, ALPHAS, WAKE_ROWS, speed_ranges=[rng[s] for s in spans])
            bar.update()
        data |= {"flutter_speed_by_form": (("flutter_form", "sens_span"), ufs, "m/s", "Uf by aerodynamic model"),
                 "flutter_speed_by_alpha": (("alpha", "sens_span"), ws["alpha"], "m/s", "Uf vs wake relaxation alpha"),
                 "flutter_speed_by_wake_rows": (("wake_rows", "sens_span"), ws["wake_rows"], "m/s",
                                                "Uf vs number of wake rows")}
        coords |= {"flutter_form": (("flutter_form",), np.array(("full lattice", "rate", "static")), "1",
                                    "aerodynamic model"),
                   "sens_span": (("sens_span",), np.array(spans), "1", "store location y_s/c"),
                   "alpha": (("alpha",), np.array(ALPHAS), "1", "wake relaxation of the last wake element"),
                   "wake_rows": (("wake_rows",), np.array(WAKE_ROWS), "1", "wake rows per strip")}
    return table_dataset("reduced_frequency", data, coords=coords, attrs=provenance(cfg))


def static_study(cfg: ModelConfig, mxy=(50, 200, 800), n_loads: int = 25):
    """Tip deflection vs uniform pressure: exact condensation, the paper's truncation at each mxy, linear."""
    from . import cache
    from .analysis.static import static_tip_deflection
    from .model import build_wing, plate_force
    from .structure.vonkarman import CubicPlateForce, truncation_family

    conv = ModelConfig.preset("converged", cfg)
    wing = build_wing(cfg)
    exact = plate_force(wing, conv.plate)
    # one cache entry per truncation (an entry is one object of a cached class); the missing ones built together
    keys = {m: cache.cache_key("truncation", {"wing": wing.config, "mxy": m}) for m in mxy}
    family = {m: cache.load(keys[m], CubicPlateForce) for m in mxy}
    missing = tuple(m for m in mxy if family[m] is None)
    if missing:
        built = truncation_family(wing.modes, cfg.plate, missing)
        for m in missing:
            family[m] = built[m]
            cache.store(keys[m], built[m])
    h = cfg.plate.thickness
    # loads up to the pressure that deflects the exact plate 60 h
    p = np.linspace(0.0, 1.0, n_loads)
    lin1 = static_tip_deflection(wing.modes, wing.psi_tip, [1.0])[0]
    p_max = 60 * h / abs(lin1)
    for _ in range(30):
        if abs(static_tip_deflection(wing.modes, wing.psi_tip, p * p_max, exact)[-1]) >= 60 * h:
            break
        p_max *= 1.5
    loads = p * p_max
    names = ["exact", *[f"mxy={m}" for m in mxy], "linear"]
    forces = [exact, *[family[m] for m in mxy], None]
    tip = np.array([static_tip_deflection(wing.modes, wing.psi_tip, loads, f) / h for f in forces])
    # membrane energy along plate modes 1-3 relative to the exact condensation (V_N is quartic: any amplitude)
    unit = np.eye(wing.n_modes)[:3]
    ratio = np.array([[f.energy(e) / exact.energy(e) for e in unit] if f is not None else [0.0] * 3 for f in forces])
    return table_dataset("pressure", {
        "tip_over_h": (("condensation", "pressure"), tip, "1", "static tip deflection over h under a uniform pressure"),
        "membrane_energy_ratio": (("condensation", "plate_mode"), ratio, "1",
                                  "von Karman membrane energy along a plate mode over the exact condensation's"),
    }, coords={"pressure": (loads, "Pa", "uniform pressure"),
               "condensation": (("condensation",), np.array(names), "1",
                                "von Karman in-plane condensation (exact FE space, the paper's mxy-mode truncation)"
                                " or the linear plate"),
               "plate_mode": (("plate_mode",), np.arange(1, 4), "1", "plate mode number")},
        attrs=provenance(cfg))


# --- nonlinear studies ----------------------------------------------------------------------------

def history_cases(uf: dict):
    """The cases of the paper's time-history figures (Figs. 6, 7, 11–16 at I.C.1; 23–24 at their I.C.)."""
    from .config import Case

    cases, figs = [], []
    for fig, span, ratio, gaps in paper.HISTORY_FIGURES:
        for d in gaps:
            cases.append(Case(store_span=span, speed=ratio * uf[span], gap_ratio=d, ic=InitialCondition.paper(1)))
            figs.append(fig)
    for fig, span, speed, d, ic in paper.EXPERIMENT_FIGURES:
        cases.append(Case(store_span=span, speed=speed, gap_ratio=d, ic=InitialCondition.paper(ic)))
        figs.append(fig)
    return cases, np.array(figs)


def histories_study(cfg: ModelConfig, uf: dict, duration: float, progress: bool = False, lyapunov: bool = False):
    """The single runs of the paper's history figures (Figs. 6-7, 11-16) and their metrics."""
    from .analysis.lco import lco_metrics
    from .analysis.simulate import simulate

    cases, figs = history_cases(uf)
    with _bar(100, f"time histories ({cfg.model_name})", progress) as bar:
        hist = simulate(cases, config=cfg, duration=duration, progress=_progress(bar), lyapunov=lyapunov)
    h = histories_dataset(hist, cfg)
    met = lco_metrics(hist)
    h = h.assign_coords(figure=("case", figs, {"units": "1", "long_name": "paper figure the case reproduces"}))
    for name, values, units, long in (
            ("lco_frequency_hz", met.frequency_hz, "Hz", "dominant frequency of w_tip"),
            ("beta_frequency_hz", met.beta_frequency_hz, "Hz", "dominant frequency of beta"),
            ("accel_frequency_hz", _accel_frequency(hist), "Hz", "dominant frequency of the acceleration at (c, c/2)"),
            ("w_tip_rms", met.w_tip_rms_over_h, "1", "LCO rms of w_tip/h"),
            ("accel_rms", met.accel_rms, "m/s2", "rms acceleration at (c, c/2)"),
            ("validity", np.array(met.validity), "1", "ok, or why the response lies outside the model's validity"),
            ("classification", np.array(met.classification), "1", "class of the response (wingstore.analysis.lco)"),
            ("lyapunov_per_s", met.lyapunov, "1/s", "largest Lyapunov exponent (NaN: not computed)"),
            ("lyapunov_error_per_s", met.lyapunov_error, "1/s", "standard error of the Lyapunov exponent"),
            ("flutter_speed", np.array([uf[c.store_span] for c in cases]), "m/s", "linear flutter speed Uf")):
        h[name] = ("case", values, {"units": units, "long_name": long})
    return h


def _accel_frequency(hist) -> np.ndarray:
    from .analysis.lco import dominant_frequency

    out = []
    for i in range(len(hist)):
        a = hist.accel[i]
        out.append(dominant_frequency(a[a.size // 2:], hist.dt[i] * hist.record_every))
    return np.array(out)


#: the ensemble of the experiment comparison: members, record length [s], start of the analysis [s], Welch segment [s]
EXPERIMENT_ENSEMBLE = {"members": 8, "duration": 40.0, "transient": 10.0, "segment": 8.0, "spread": 1e-9}


def experiment_spectrum_study(cfg: ModelConfig, progress: bool = False):
    """The acceleration spectrum at the experiment's LCO point (y_s/c = 0.68, 26.3 m/s, d = 0.5, I.C.2) as an
    ensemble statistic.

    The response there is chaotic (a positive Lyapunov exponent, 4–6 s⁻¹ for the paper's model), so the dominant
    line of one 10 s record is not a property of the model: runs whose β(0) differ by 1e-9 (or whose batches
    round differently) give 6.75–8.0 Hz.  The ensemble — :data:`EXPERIMENT_ENSEMBLE` members with β(0)
    perturbed by ``spread`` relative, each marched 40 s — is analysed after 10 s by Welch's method (8 s Hann
    segments, half overlap); the peak of the members' mean spectrum (refined by a parabola through the three
    highest bins) and its centroid are converged statistics (the members' own Welch peaks and centroids are kept
    to show the spread).  Measured: two ensembles with different perturbations (1e-9, 3e-9) give mean-spectrum
    peaks 7.26 / 7.47 Hz (paper's model) and 7.40 / 7.47 Hz (converged), centroids 8.67 / 8.69 and 9.13 / 9.19 Hz;
    every member is chaotic (λ = 5–6.6 ± 0.2–0.6 s⁻¹).  The same ensemble is marched in the quick and the full run.
    """
    from scipy.signal import welch

    from .analysis.lco import lco_metrics
    from .analysis.simulate import simulate
    from .config import Case

    e, x = EXPERIMENT_ENSEMBLE, paper.EXPERIMENT_LCO
    ic = InitialCondition.paper(2)
    cases = [Case(store_span=0.68, speed=x["speed_m_s"], gap_ratio=x["gap_ratio"],
                  ic=replace(ic, beta_deg=ic.beta_deg * (1.0 + k * e["spread"]))) for k in range(e["members"])]
    with _bar(100, f"experiment ensemble ({cfg.model_name})", progress) as bar:
        hist = simulate(cases, config=cfg, duration=e["duration"], progress=_progress(bar), lyapunov=True)
    met = lco_metrics(hist)
    dt = hist.dt[0] * hist.record_every
    psd, peaks, cents = [], [], []
    for a in hist.accel:
        a = np.asarray(a, float)[int(round(e["transient"] / dt)):]
        f, P = welch(a - a.mean(), fs=1.0 / dt, nperseg=int(round(e["segment"] / dt)))
        psd.append(P)
        peaks.append(f[np.argmax(P)])
        cents.append(float((f * P).sum() / P.sum()))
    mean = np.mean(psd, axis=0)
    k = int(np.clip(np.argmax(mean), 1, mean.size - 2))
    y0, y1, y2 = np.log(mean[k - 1: k + 2])
    df = f[1] - f[0]
    peak = float(f[k] + 0.5 * df * (y0 - y2) / (y0 - 2 * y1 + y2))
    ds = xr.Dataset(
        {"mean_psd": ("frequency", mean, {"units": "m2/s4/Hz", "long_name": "members' mean Welch spectrum of the "
                                                                             "acceleration at (c, c/2)"}),
         "member_peak_hz": ("member", np.array(peaks), {"units": "Hz", "long_name": "each member's Welch peak"}),
         "member_centroid_hz": ("member", np.array(cents), {"units": "Hz", "long_name": "each member's spectral "
                                                                                          "centroid"}),
         "lyapunov_per_s": ("member", met.lyapunov, {"units": "1/s", "long_name": "largest Lyapunov exponent"}),
         "lyapunov_error_per_s": ("member", met.lyapunov_error, {"units": "1/s", "long_name": "its standard error"}),
         "classification": ("member", np.array(met.classification), {"units": "1", "long_name": "class of the "
                                                                                               "response"}),
         "accel_rms": ("member", met.accel_rms, {"units": "m/s2", "long_name": "rms acceleration at (c, c/2)"})},
        coords={"frequency": ("frequency", f, {"units": "Hz", "long_name": "frequency"}),
                "member": ("member", np.arange(len(cases)), {"units": "1", "long_name": "ensemble member"})},
        attrs={"peak_hz": peak, "centroid_hz": float((f * mean).sum() / mean.sum()),
               **{k_: float(v) for k_, v in e.items()}, **provenance(cfg)})
    return ds


def rest_angle_study(cfg: ModelConfig, uf: dict, duration: float):
    """The freeplay rest angles: |mean β| at y_s/c = 0.29, U/Uf = 0.5, I.C.1, each gap of the paper."""
    from .analysis.lco import lco_metrics
    from .analysis.simulate import simulate
    from .config import Case

    st = paper.REST_ANGLE_STUDY
    gaps = tuple(paper.REST_ANGLE_DEG)
    speed = st["speed_ratio"] * uf[st["store_span"]]
    cases = [Case(store_span=st["store_span"], speed=speed, gap_ratio=d, ic=InitialCondition.paper(st["ic"]))
             for d in gaps]
    met = lco_metrics(simulate(cases, config=cfg, duration=duration))
    return table_dataset("gap_ratio", {
        "rest_angle_deg": (np.abs(met.beta_mean_deg), "degree", "|mean store pitch| (the rest angle)"),
        "beta_rms_deg": (met.beta_rms_deg, "degree", "rms store pitch"),
    }, coords={"gap_ratio": (np.array(gaps), "1", "freeplay gap d")},
        attrs=provenance(cfg) | {"store_span": st["store_span"], "speed_ratio": st["speed_ratio"],
                                 "speed_m_s": speed})


def beta0_study(cfg: ModelConfig, points: int, duration: float, progress: bool = False):
    """Fig. 21: LCO amplitudes vs β(0) (everything else zero) at 26 m/s, y_s/c = 0.68."""
    from .analysis.lco import lco_metrics
    from .analysis.simulate import simulate
    from .config import Case, InitialCondition

    st = paper.BETA0_STUDY
    gaps = st["gaps"]
    betas = np.linspace(*st["beta0_range_deg"], points)
    cases = [Case(store_span=st["store_span"], speed=st["speed_m_s"], gap_ratio=d,
                  ic=InitialCondition(beta_deg=float(b), name=f"beta0={b:g}")) for d in gaps for b in betas]
    with _bar(100, f"beta(0) sweep ({cfg.model_name})", progress) as bar:
        hist = simulate(cases, config=cfg, duration=duration, progress=_progress(bar))
    met = lco_metrics(hist)
    shape = (len(gaps), points)
    return table_dataset("gap_ratio", {
        "w_tip_rms_over_h": (("gap_ratio", "beta0"), met.w_tip_rms_over_h.reshape(shape), "1", "LCO rms of w_tip/h"),
        "beta_rms_deg": (("gap_ratio", "beta0"), met.beta_rms_deg.reshape(shape), "degree", "LCO rms of beta"),
        "lco_frequency_hz": (("gap_ratio", "beta0"), met.frequency_hz.reshape(shape), "Hz", "dominant frequency of w_tip"),
    }, coords={"gap_ratio": (np.array(gaps), "1", "freeplay gap d"),
               "beta0": (("beta0",), betas, "degree", "initial store pitch beta(0)")},
        attrs=provenance(cfg) | {"speed_m_s": st["speed_m_s"], "store_span": st["store_span"]})


def _seed_ratios(p: "Plan") -> np.ndarray:
    """U/Uf of the marches that seed the branches (the plan's branch range, its seed step)."""
    lo, hi = p.branch_range
    return np.round(np.arange(lo, hi + 1e-9, p.seed_step), 6)


def seed_marches(cfg: ModelConfig, jobs: dict, p: "Plan") -> dict:
    """The marches that seed the branches of one model, every (span, gap) of ``jobs`` ({(span, gap): (Uf,
    ics)}) in one batch of the engine (``simulate``, the modes recorded for the seeds' fits): {(span, gap):
    [MarchedRun]} in the order of ``seeding.march_wing`` (speeds, then initial conditions)."""
    from .analysis.branches.seeding import marched_runs
    from .analysis.simulate import simulate
    from .config import Case, InitialCondition

    cases, keys = [], []
    for (s, d), (uf, ics) in jobs.items():
        for u in _seed_ratios(p) * uf:
            for i in ics:
                cases.append(Case(store_span=s, speed=float(u), gap_ratio=d, ic=InitialCondition.paper(i)))
                keys.append((s, d))
    runs = marched_runs(simulate(cases, config=cfg, duration=p.seed_duration, record_modes=True))
    out = {k: [] for k in jobs}
    for k, r in zip(keys, runs):
        out[k].append(r)
    return out


def _branch_case(cfg: ModelConfig, span: float, gap: float, uf: float, p: "Plan", diagram: bool, transitions: bool,
                 runs=None):
    """One (model, span, gap) of :func:`branch_studies` (top level so a worker process can run it): the branches
    seeded from a march over the plan's U/Uf range (``runs``, or marched here; with Floquet stability for a
    diagram) and, for a transition case, Up and the jump from them (``analysis.transitions.path_transitions``,
    switches bisected by marching I.C.1 for the sweep's record length)."""
    from .analysis.branches import lco_branches
    from .analysis.transitions import march_speeds, path_transitions, seeded_wing_branches
    from .model import build_model

    lo, hi = p.branch_range
    ratios = _seed_ratios(p)
    model = build_model(cfg.with_store_span(span))
    if diagram:
        ds = lco_branches(model, gap, (lo * uf, hi * uf), p.branch_harmonics, stability_every=p.branch_stability_every,
                          max_points=p.branch_max_points, seed=True, seed_speeds=ratios * uf, seed_ics=(1, 2, 3),
                          seed_duration=p.seed_duration, seed_lyapunov=False, seed_runs=runs)
    else:  # what the transitions need: the branches through the march's attractors (I.C.1), no stability
        ds = seeded_wing_branches(model, gap, (lo * uf, hi * uf), ratios * uf, p.branch_harmonics,
                                  max_points=p.branch_max_points, duration=p.seed_duration, runs=runs)
    ds.attrs.update(provenance(cfg))
    res = None
    if transitions:
        t = path_transitions(ds, uf, march=march_speeds(cfg, store_span=span, gap_ratio=gap,
                                                        duration=p.sweep.duration), tol=p.transition_tol)
        res = {k: t[k].scaled(1.0 / uf) for k in ("up", "jump")}
    return ds, res


def branch_studies(cfgs: dict, uf: dict, p: Plan, progress: bool = False, workers: int = 0):
    """The bifurcation diagrams (LCO branches with their stability at the plan's ``branch_cases``, seeded from
    marched attractors: ``wingstore.analysis.branches``, ``wingstore.analysis.seeding``) and the transitions
    from continuation at its ``transition_cases``, for every model of ``cfgs``, in ``workers`` local processes
    (0: this one).

    Returns ({model: {(span, gap): Dataset}} of the diagrams, {model: {(span, gap): {"up", "jump"}}} of the
    transitions in U/Uf).  The harmonic balance and Hill's method run on one core each (small dense matrices: a
    second BLAS thread slows them down), so the cases are spread over processes instead: the full run's six
    diagrams took 131 s in this process and 79 s in two on 2 cores."""
    from .sweep import _executor, _stop_executor

    pairs = list(dict.fromkeys([*p.branch_cases, *p.transition_cases]))
    out = {}
    executor, _ = _executor(min(workers, len(cfgs) * len(pairs)), None)
    abandon = True
    try:
        with _bar(len(cfgs) * len(pairs), "LCO branches and transitions", progress) as bar:
            futures = {}
            for m, cfg in cfgs.items():
                # the seeding marches of the model's every case in one batch here (the engine is efficient at
                # large batches), while the workers continue the branches of the models marched before
                runs = seed_marches(cfg, {(s, d): (uf[m][s], (1, 2, 3) if (s, d) in p.branch_cases else (1,))
                                          for s, d in pairs}, p)
                for s, d in pairs:  # the diagrams (the dearer cases) first
                    args = (cfg, s, d, uf[m][s], p, (s, d) in p.branch_cases, (s, d) in p.transition_cases,
                            runs.pop((s, d)))
                    if executor is None:
                        out[(m, s, d)] = _branch_case(*args)
                        bar.update()
                    else:
                        futures[executor.submit(_branch_case, *args)] = (m, s, d)
            for fut in cf.as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
        abandon = False
    finally:
        _stop_executor(executor, None, abandon)
    diagrams = {m: {(s, d): out[(m, s, d)][0] for s, d in p.branch_cases} for m in cfgs}
    trans = {m: {(s, d): out[(m, s, d)][1] for s, d in p.transition_cases} for m in cfgs}
    return diagrams, trans


def transition_dataset(trans: dict, beta0: dict, config: ModelConfig):
    """The transitions from continuation of one model (Up/Uf and the jump U/Uf by span and gap, the beta(0)
    thresholds by gap), each with its interval and what fixes it (``analysis.transitions``)."""
    import xarray as xr

    keys = sorted(trans)
    spans = np.array(sorted({s for s, _ in keys}), float)
    gaps = np.array(sorted({d for _, d in keys}), float)
    shape = (spans.size, gaps.size)
    data = {}
    for name in ("up", "jump"):
        v, lo, hi = (np.full(shape, np.nan) for _ in range(3))
        how = np.full(shape, "", dtype=object)
        for (s, d), t in trans.items():
            i, j = int(np.argmin(np.abs(spans - s))), int(np.argmin(np.abs(gaps - d)))
            tt = t[name]
            how[i, j] = tt.how
            if tt.value is not None:
                v[i, j], lo[i, j], hi[i, j] = tt.value, tt.low, tt.high
        label = "Up/Uf" if name == "up" else "jump U/Uf"
        dims = ("store_span", "gap_ratio")
        data |= {f"{name}_over_uf": (dims, v, {"units": "1", "long_name": f"{label} from continuation"}),
                 f"{name}_low": (dims, lo, {"units": "1", "long_name": f"lower end of the interval of {label}"}),
                 f"{name}_high": (dims, hi, {"units": "1", "long_name": f"upper end of the interval of {label}"}),
                 f"{name}_how": (dims, how, {"units": "1", "long_name": f"what fixes {label} (fold, stability, "
                                                                         "onset, bisection (march), extrapolated) "
                                                                         "or why none was found"})}
    bg = np.array(sorted(beta0), float)
    bv = np.array([np.nan if beta0[d].value is None else beta0[d].value for d in bg])
    blo = np.array([beta0[d].low for d in bg])
    bhi = np.array([beta0[d].high for d in bg])
    data |= {"beta0_threshold_deg": ("beta0_gap", bv, {"units": "degree", "long_name": "first beta(0) (all else "
                                                                                       "zero) reaching the "
                                                                                       "plate-limited LCO, 26 m/s, "
                                                                                       "y_s/c 0.68 (bisection)"}),
             "beta0_threshold_low_deg": ("beta0_gap", blo, {"units": "degree", "long_name": "last beta(0) below "
                                                                                             "it marched"}),
             "beta0_threshold_high_deg": ("beta0_gap", bhi, {"units": "degree", "long_name": "first beta(0) "
                                                                                              "above it marched"})}
    return xr.Dataset(data, coords={
        "store_span": ("store_span", spans, {"units": "1", "long_name": "store location y_s/c"}),
        "gap_ratio": ("gap_ratio", gaps, {"units": "1", "long_name": "freeplay gap d"}),
        "beta0_gap": ("beta0_gap", bg, {"units": "1", "long_name": "freeplay gap d of the beta(0) threshold"})},
        attrs=provenance(config))


def beta0_thresholds(cfg: ModelConfig, beta0_ds, p: Plan) -> dict:
    """The beta(0) thresholds of Fig. 21 (``analysis.transitions.beta0_threshold``), bisected from the marched
    grid's jump interval, one per gap of the paper's interval (a Transition without value where the grid has
    no jump)."""
    from .analysis.lco import jump
    from .analysis.transitions import Transition, beta0_threshold

    st = paper.BETA0_STUDY
    out = {}
    for d in paper.BETA0_JUMP_DEG:
        jj = jump(beta0_ds["beta0"].values, _sel(beta0_ds, "gap_ratio", d)["w_tip_rms_over_h"].values)
        out[d] = Transition(value=None, how="no jump on the marched grid") if jj is None else beta0_threshold(
            cfg, store_span=st["store_span"], speed=st["speed_m_s"], gap_ratio=d, bracket=jj, tol=p.beta0_tol,
            duration=p.beta0_duration)
    return out


def orbit(ds, branch: int, point: int, n: int = 256) -> np.ndarray:
    """The displacements ξ(ψ) (n, n_dof) over one period of a branch point (from its harmonics)."""
    X = ds["xi_real"].values[branch, point] + 1j * ds["xi_imag"].values[branch, point]
    full = np.zeros((n // 2 + 1, X.shape[1]), complex)
    full[: X.shape[0]] = X * n
    return np.fft.irfft(full, n=n, axis=0)


def basin_study(cfg: ModelConfig, p: Plan, branches: dict | None, progress: bool = False):
    """One basin map (y_s/c = 0.68, 26 m/s, d = 0.5: where the paper's Fig. 21 jumps), with the unstable LCOs of the
    branch at that speed as (β, w_tip) orbits (``orbit_*`` variables)."""
    from .analysis.basins import basin_map
    from .model import build_model

    st = paper.BETA0_STUDY
    with _bar(100, "basins", progress) as bar:
        ds = basin_map(cfg, store_span=st["store_span"], speed=st["speed_m_s"], gap_ratio=0.5, grid=p.basin_grid,
                       duration=10.0, progress=_progress(bar))
    br = (branches or {}).get((0.68, 0.5))
    if br is not None:
        m = build_model(cfg.with_store_span(st["store_span"]))
        h = cfg.plate.thickness
        curves = []
        for b in range(br.sizes["branch"]):
            n = int(br["n_points"].values[b])
            U = br["speed_m_s"].values[b, :n]
            stab = br["stable"].values[b, :n]
            known = br["n_unstable"].values[b, :n] >= 0
            for j in range(n - 1):
                if (U[j] - st["speed_m_s"]) * (U[j + 1] - st["speed_m_s"]) <= 0:
                    k = j if abs(U[j] - st["speed_m_s"]) <= abs(U[j + 1] - st["speed_m_s"]) else j + 1
                    if known[k] and not stab[k]:
                        xi = orbit(br, b, k)
                        curves.append((np.degrees(xi[:, -1]), xi[:, : m.wing.n_modes] @ m.wing.psi_tip / h))
        if curves:
            nc = len(curves)
            ds["orbit_beta_deg"] = (("orbit", "orbit_sample"), np.array([c[0] for c in curves]),
                                    {"units": "degree", "long_name": "store pitch along an unstable LCO at this speed"})
            ds["orbit_tip_over_h"] = (("orbit", "orbit_sample"), np.array([c[1] for c in curves]),
                                      {"units": "1", "long_name": "w_tip/h along an unstable LCO at this speed"})
            ds = ds.assign_coords(orbit=("orbit", np.arange(nc), {"units": "1", "long_name": "unstable LCO"}),
                                  orbit_sample=("orbit_sample", np.arange(256),
                                                {"units": "1", "long_name": "phase sample over one period"}))
    return ds


def _close(values, target, tol: float = 1e-6) -> np.ndarray:
    return np.abs(np.asarray(values, float) - target) <= tol * max(1.0, abs(target))


def transition_table(sweep_ds, ic: str = "IC1", config: ModelConfig | None = None):
    """Up/Uf (section IV.B.1 of the paper) and the jump interval of every (span, gap) from the sweep table."""
    from .analysis.lco import jump, transition_speed

    spans = np.unique(sweep_ds["store_span"].values)
    gaps = np.unique(sweep_ds["gap_ratio"].values)
    up = np.full((spans.size, gaps.size), np.nan)
    jlo = np.full_like(up, np.nan)
    jhi = np.full_like(up, np.nan)
    for i, s in enumerate(spans):
        for j, d in enumerate(gaps):
            sel = _close(sweep_ds["store_span"].values, s) & _close(sweep_ds["gap_ratio"].values, d) & \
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


# --- the comparison table -------------------------------------------------------------------------

def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if np.isfinite(v) else None


def _diff(paper_value, ours) -> str:
    if isinstance(paper_value, (int, float)) and ours is not None and paper_value:
        return f"{100 * (ours - paper_value) / paper_value:+.1f} %"
    return ""


def _sel(ds, dim, value):
    """``ds`` at the coordinate value nearest ``value`` along ``dim`` (no float equality)."""
    k = int(np.argmin(np.abs(ds[dim].values - value)))
    return ds.isel({dim: k})


def summarise(ds: dict, p: Plan, modes_hz: np.ndarray, cfg: ModelConfig) -> list[dict]:
    """Rows of the report's table: quantity, unit, the paper's value, ours with each model, the differences,
    whether this run resolves the quantity (and why not), and a note."""
    rows = []
    unresolved_grid = "not resolved at quick resolution: the U/Uf grid of the quick sweep (5 speeds) is too " \
                      "coarse for this quantity; run without --quick"

    def add(quantity, paper_value, ours: dict, unit="", note="", resolved=True, reason="", kind="nonlinear"):
        row = {"quantity": quantity, "kind": kind, "unit": unit, "paper": paper_value}
        for m in MODEL_NAMES:
            v = ours.get(m)
            v = v if isinstance(v, str) else _num(v)
            col = COLUMNS[m]
            row[col] = v if resolved else None
            row[f"difference_{col}"] = _diff(paper_value, v) if resolved and not isinstance(v, str) else ""
        rows.append(row | {"resolved": bool(resolved), "note": note if resolved else reason})

    same = {m: None for m in MODEL_NAMES}
    for k, (pv, o) in enumerate(zip(paper.PLATE_FREQUENCIES_HZ, modes_hz)):
        add(f"plate-alone frequency f{k + 1}", pv, {m: round(float(o), 3) for m in same}, "Hz",
            "f1 calibrated (E); the structure is the same in both models" if k == 0 else "", kind="linear")
    add("store pitch frequency, rigid wing", paper.STORE_PITCH_FREQUENCY_HZ,
        {m: round(cfg.store.pitch_frequency_hz, 3) for m in same}, "Hz", "sqrt(k_s e2^2 / J_beta) from the paper's data", kind="linear")
    fb = {m: ds[f"flutter_boundary{_suffix(m)}"] for m in MODEL_NAMES}  # the large-deflection plate's is converged's
    for s, pv in paper.FLUTTER_SPEED.items():
        add(f"flutter speed, y_s/c = {s}", pv, {m: round(float(_sel(fb[m], "store_span", s)["flutter_speed"]), 2)
                                                for m in MODEL_NAMES}, "m/s", kind="linear")
    add("flutter speed, y_s/c = 0.68, vs the experiment", paper.FLUTTER_SPEED_EXPERIMENT,
        {m: round(float(_sel(fb[m], "store_span", 0.68)["flutter_speed"]), 2) for m in MODEL_NAMES}, "m/s",
        "measured in the Duke wind tunnel (section V)", kind="linear")
    add("y_s/c of minimum Uf", paper.SPAN_OF_MIN_FLUTTER_SPEED,
        {m: round(float(fb[m]["span_of_min_flutter_speed"]), 3) for m in MODEL_NAMES}, "", "Brent-refined", kind="linear")
    add("y_s/c of maximum Uf", paper.SPAN_OF_MAX_FLUTTER_SPEED,
        {m: round(float(fb[m]["span_of_max_flutter_speed"]), 3) for m in MODEL_NAMES}, "", "Brent-refined", kind="linear")
    ends = {m: (_sel(fb[m], "store_span", 0.0)["flutter_frequency"].item(),
                _sel(fb[m], "store_span", 0.7)["flutter_frequency"].item()) for m in MODEL_NAMES}
    add("flutter frequency root -> tip", "falls", {m: f"{a:.2f} -> {b:.2f} Hz" for m, (a, b) in ends.items()}, "",
        "falls in both models" if all(b < a for a, b in ends.values()) else "does not fall in every model", kind="linear")
    ra = {m: ds[f"rest_angles{_suffix(m)}"] for m in MODEL_NAMES}
    for d, pv in paper.REST_ANGLE_DEG.items():
        add(f"freeplay rest angle, d = {d} (y_s/c 0.29, U/Uf 0.5, I.C.1)", pv,
            {m: round(float(_sel(ra[m], "gap_ratio", d)["rest_angle_deg"]), 3) for m in MODEL_NAMES}, "deg",
            f"delta/e2 = {np.degrees(d * cfg.plate.thickness / cfg.store.e2):.3f} deg")
    tr = {m: ds[f"transition{_suffix(m)}"] for m in MODEL_NAMES}
    tc = {m: ds.get(f"transitions_continuation{_suffix(m)}") for m in MODEL_NAMES}

    def cont(m, name, s, d):
        """(value, low, high, how) from continuation, or None where this run did not compute it."""
        c = tc[m]
        if c is None or not (_close(c["store_span"].values, s).any() and _close(c["gap_ratio"].values, d).any()):
            return None
        c = _sel(_sel(c, "store_span", s), "gap_ratio", d)
        return tuple(float(c[f"{name}_{k}"]) for k in ("over_uf", "low", "high")) + (str(c[f"{name}_how"].values),)

    def continued(quantity, pv, name, s, d, marched: dict):
        vals, marks, unc, hows = {}, {}, {}, {}
        for m in MODEL_NAMES:
            c = cont(m, name, s, d)
            if c is None:
                break
            v, lo, hi, how = c
            vals[m] = round(v, 3) if np.isfinite(v) else "none found"
            unc[COLUMNS[m]] = round(0.5 * (hi - lo), 4) if np.isfinite(v) else None
            hows[m] = how
        else:
            for m in MODEL_NAMES:
                mv = marched[m]
                marks[COLUMNS[m]] = (mv if isinstance(mv, str) else round(mv, 3)) if p.resolves_grids else None
            note = ("from continuation (analysis.transitions): " + "; ".join(
                f"{m}: {hows[m]}" + (f", +/- {unc[COLUMNS[m]]:.3f}" if unc[COLUMNS[m]] is not None else "")
                for m in MODEL_NAMES) + ". Marched estimate (the sweep's grid): " + (
                ", ".join(f"{m} {marks[COLUMNS[m]]}" for m in MODEL_NAMES) if p.resolves_grids else
                "not resolved at quick resolution (5 speeds)"))
            add(quantity, pv, vals, "", note)
            rows[-1] |= {"uncertainty": unc, "marched": marks}
            return
        add(quantity, pv, {m: marched[m] for m in MODEL_NAMES}, "", resolved=p.resolves_grids,
            reason=unresolved_grid)

    for s, vals in paper.UP_OVER_UF.items():
        for d, pv in zip(paper.GAPS, vals):
            continued(f"Up/Uf, y_s/c = {s}, d = {d}", pv, "up", s, d,
                      {m: float(_sel(_sel(tr[m], "store_span", s), "gap_ratio", d)["up_over_uf"])
                       for m in MODEL_NAMES})
    for d, pv in paper.JUMP_SPEED_RATIO_068.items():
        vals = {}
        for m in MODEL_NAMES:
            hi = float(_sel(_sel(tr[m], "store_span", 0.68), "gap_ratio", d)["jump_high"])
            vals[m] = hi if np.isfinite(hi) else "none found"
        continued(f"jump U/Uf, y_s/c = 0.68, d = {d}", pv, "jump", 0.68, d, vals)
    hs = {m: ds[f"histories{_suffix(m)}"] for m in MODEL_NAMES}

    def fig_case(m, fig, gap):
        h = hs[m]
        sel = np.flatnonzero((h["figure"].values == fig) & _close(h["gap_ratio"].values, gap))
        return h.isel(case=int(sel[0]))

    for d, pv in paper.LCO_FREQUENCY_068_AT_122.items():
        add(f"LCO frequency, y_s/c 0.68, U/Uf 1.22, d = {d}", pv,
            {m: round(float(fig_case(m, 16, d)["lco_frequency_hz"]), 2) for m in MODEL_NAMES}, "Hz")
    amp = {m: fig_case(m, 16, 0.5) for m in MODEL_NAMES}
    add("LCO wing-tip rms, y_s/c 0.68, U/Uf 1.22, d = 0.5", "a few h",
        {m: round(float(amp[m]["w_tip_rms"]), 2) for m in MODEL_NAMES}, "h",
        "; ".join(f"{m}: {str(amp[m]['validity'].values)}" for m in MODEL_NAMES if str(amp[m]["validity"].values) != "ok")
        or "within the models' validity")
    exp = paper.EXPERIMENT_LCO
    ens = {m: ds[f"experiment{_suffix(m)}"] for m in MODEL_NAMES}

    def ens_note(m):
        e = ens[m]
        lam, err = e["lyapunov_per_s"].values, e["lyapunov_error_per_s"].values
        return (f"{m}: members' peaks {e['member_peak_hz'].values.min():.2f}-{e['member_peak_hz'].values.max():.2f} "
                f"Hz, centroid {e.attrs['centroid_hz']:.2f} Hz, Lyapunov {np.nanmedian(lam):+.2f} "
                f"(+/- {np.nanmedian(err):.2f}) 1/s")

    add(f"dominant acceleration frequency at {exp['speed_m_s']} m/s, d = {exp['gap_ratio']} (I.C.2; peak of the "
        f"mean spectrum of an ensemble of {EXPERIMENT_ENSEMBLE['members']} runs)",
        exp["theory_hz"], {m: round(float(ens[m].attrs["peak_hz"]), 2) for m in MODEL_NAMES}, "Hz",
        f"the paper's theory; the experiment measured {exp['measured_hz']} Hz. The response is chaotic, so one "
        "record's dominant line moves with rounding: the row is an ensemble statistic (β(0) perturbed by 1e-9, "
        f"{EXPERIMENT_ENSEMBLE['duration']:g} s each, Welch after {EXPERIMENT_ENSEMBLE['transient']:g} s). "
        + "; ".join(ens_note(m) for m in MODEL_NAMES))
    from .analysis.lco import jump

    b0 = {m: ds[f"beta0{_suffix(m)}"] for m in MODEL_NAMES}
    for d, (lo, hi) in paper.BETA0_JUMP_DEG.items():
        vals, marks, unc = {}, {}, {}
        for m in MODEL_NAMES:
            jj = jump(b0[m]["beta0"].values, _sel(b0[m], "gap_ratio", d)["w_tip_rms_over_h"].values)
            marks[COLUMNS[m]] = (f"{jj[0]:.2f}-{jj[1]:.2f}" if jj else "none found") if p.resolves_grids else None
            c = tc[m]
            if c is not None and _close(c["beta0_gap"].values, d).any():
                c = _sel(c, "beta0_gap", d)
                v = float(c["beta0_threshold_deg"])
                vals[m] = round(v, 3) if np.isfinite(v) else "none found"
                unc[COLUMNS[m]] = round(0.5 * float(c["beta0_threshold_high_deg"] - c["beta0_threshold_low_deg"]),
                                        4) if np.isfinite(v) else None
        q = f"beta(0) of the jump, 26 m/s, y_s/c 0.68, d = {d}"
        if len(vals) == len(MODEL_NAMES):
            add(q, f"{lo}-{hi}", vals, "deg",
                "the basin boundary on the beta(0) axis, bisected by marching from the marched grid's interval to "
                f"{p.beta0_tol:g} deg (analysis.transitions): " + "; ".join(
                    f"{m} +/- {unc[COLUMNS[m]]}" for m in MODEL_NAMES if unc[COLUMNS[m]] is not None)
                + ". Marched interval (the grid of Fig. 21): " + (", ".join(f"{m} {marks[COLUMNS[m]]}" for m in
                                                                      MODEL_NAMES) if p.resolves_grids else
                                                            "not resolved at quick resolution (0.25 deg apart)"))
            rows[-1] |= {"uncertainty": unc, "marched": marks}
        else:
            vals = {m: marks[COLUMNS[m]] for m in MODEL_NAMES}
            add(q, f"{lo}-{hi}", vals, "deg", resolved=p.resolves_grids,
                reason="not resolved at quick resolution: the quick beta(0) grid (9 values, 0.25 deg apart) is "
                       "coarser than the interval; run without --quick")
    return rows


def _suffix(model: str) -> str:
    return "" if model == "paper" else "_" + model.replace("-", "_")


# --- the pipeline ---------------------------------------------------------------------------------

def reproduce(out_dir, quick: bool = False, progress: bool = True, workers: int | None = 0,
              resolution: Plan | None = None) -> dict:
    """Run every study, write data, figures and ``report.html`` into ``out_dir``; returns the summary.

    ``workers``: local worker processes for the sweeps and the bifurcation diagrams; 0 (default) runs everything
    in this process; ``None`` (the command line's default) runs the sweeps here (the engine already uses every
    core; two workers measured no faster) and the diagrams in one process per core — worker processes are
    started by ``spawn``, so a script that asks for them needs the ``if __name__ == "__main__":`` guard.
    ``resolution`` overrides the grids of :func:`plan` (the tests use a tiny one).
    """
    from .analysis.flutter import vg_sweep
    from .model import build_model
    from .report.figures import make_figures
    from .report.html import write_report
    from .sweep import run_sweep

    out = check_writable(out_dir, what="out", directory=True)
    p = resolution or plan(quick)
    t0 = time.perf_counter()
    timings = {}
    ds = {}
    cfgs = {m: ModelConfig.preset(m) for m in MODEL_NAMES}
    cfg = cfgs["paper"]

    model = build_model(cfg)
    ds["modes"] = mode_shapes_dataset(model.wing.modes, config=cfg)
    spans = np.round(np.linspace(0.0, 0.7, p.spans_linear), 4)
    spans = np.unique(np.concatenate([spans, paper.STORE_SPANS]))
    uf = {}
    for m in ("paper", "converged"):  # the large-deflection plate has the converged model's linear system
        fr, ds[f"flutter_boundary{_suffix(m)}"] = linear_studies(cfgs[m], spans, progress, frequencies=m == "paper")
        if m == "paper":
            ds["frequencies"] = fr
        fb = ds[f"flutter_boundary{_suffix(m)}"]
        uf[m] = {s: float(_sel(fb, "store_span", s)["flutter_speed"]) for s in paper.STORE_SPANS}
    ds[f"flutter_boundary{_suffix('large-deflection')}"] = ds[f"flutter_boundary{_suffix('converged')}"]
    uf["large-deflection"] = uf["converged"]
    for s in (0.29, 0.68):
        speeds = np.linspace(2.0, 1.5 * uf["paper"][s], p.vg_speeds)
        ds[f"vg_{int(round(100 * s)):03d}"] = vg_dataset(vg_sweep(build_model(cfg.with_store_span(s)), speeds), cfg)
    timings["linear_s"] = time.perf_counter() - t0

    t = time.perf_counter()
    ds["aero"] = aero_study(cfg, p.aero_sensitivity, uf["paper"], progress)
    ds["static"] = static_study(cfg, p.static_mxy)
    timings["aero_and_static_s"] = time.perf_counter() - t

    for m in MODEL_NAMES:
        sfx = _suffix(m)
        t = time.perf_counter()
        # the models beside the paper's: I.C.1 only (what their rows and overlays use: the nonlinear study's
        # amplitudes, Up and the jumps, the I.C.1 overlays of Figs. 5, 8-10, 17, 25-26)
        sweep = p.sweep if m == "paper" else replace(p.sweep, initial_conditions=(1,))
        study = Study(model=cfgs[m], sweep=sweep)
        ds[f"sweep{sfx}"] = run_sweep(study, out / f"sweep{sfx}", workers=workers or 0, progress=progress,
                                      uf={s: uf[m][s] for s in sweep.store_spans}, replace=True)
        ds[f"transition{sfx}"] = transition_table(ds[f"sweep{sfx}"], config=cfgs[m])
        timings[f"sweep_{m}_s"] = time.perf_counter() - t
        t = time.perf_counter()
        ds[f"histories{sfx}"] = histories_study(cfgs[m], uf[m], p.history_duration, progress, lyapunov=m == "paper")
        ds[f"rest_angles{sfx}"] = rest_angle_study(cfgs[m], uf[m], p.history_duration)
        ds[f"experiment{sfx}"] = experiment_spectrum_study(cfgs[m], progress)
        ds[f"beta0{sfx}"] = beta0_study(cfgs[m], p.beta0_points, p.beta0_duration, progress)
        timings[f"histories_{m}_s"] = time.perf_counter() - t

    t = time.perf_counter()
    diagrams, trans = branch_studies(cfgs, uf, p, progress,
                                     workers=(os.cpu_count() or 1) if workers is None else workers)
    branches = diagrams["paper"]
    for m in MODEL_NAMES:
        ds[f"branches{_suffix(m)}"] = diagrams[m]
    timings["branches_s"] = time.perf_counter() - t
    t = time.perf_counter()
    for m in MODEL_NAMES:
        ds[f"transitions_continuation{_suffix(m)}"] = transition_dataset(
            trans[m], beta0_thresholds(cfgs[m], ds[f"beta0{_suffix(m)}"], p), cfgs[m])
    timings["beta0_thresholds_s"] = time.perf_counter() - t
    t = time.perf_counter()
    ds["basins"] = basin_study(cfg, p, branches, progress)
    timings["basins_s"] = time.perf_counter() - t

    files = {"modes": "modes.nc", "frequencies": "frequencies.nc", "vg_029": "vg_029.nc", "vg_068": "vg_068.nc",
             "aero": "aero_checks.nc", "static": "static_deflection.nc", "basins": "basins_068_d05_26ms.nc"}
    for m in MODEL_NAMES:
        sfx = _suffix(m)
        files |= {f"transition{sfx}": f"transition{sfx}.nc", f"histories{sfx}": f"histories{sfx}.nc",
                  f"transitions_continuation{sfx}": f"transitions_continuation{sfx}.nc",
                  f"rest_angles{sfx}": f"rest_angles{sfx}.nc", f"beta0{sfx}": f"beta0_sweep{sfx}.nc",
                  f"experiment{sfx}": f"experiment_ensemble{sfx}.nc"}
        if m != "large-deflection":
            files[f"flutter_boundary{sfx}"] = f"flutter_boundary{sfx}.nc"
    for key, name in files.items():
        write_dataset(ds[key], out / name)
    branch_files = []
    for m in MODEL_NAMES:
        for (s, d), b in diagrams[m].items():
            name = f"branches/branches{_suffix(m)}_{int(round(100 * s)):03d}_d{str(d).replace('.', '')}.nc"
            write_dataset(b, out / name)
            branch_files.append(name)

    t = time.perf_counter()
    figures = make_figures(ds, out / "figures", pdf=not quick)
    timings["figures_s"] = time.perf_counter() - t
    rows = summarise(ds, p, model.wing.modes.frequencies_hz, cfg)
    timings["total_s"] = time.perf_counter() - t0
    st = ds["static"]
    summary = {"quick": quick, "resolution": p.label, "models": list(MODEL_NAMES), "comparison": rows,
               "truncation_energy_ratio_mxy200": [float(v) for v in
                                                  st["membrane_energy_ratio"].sel(condensation="mxy=200").values],
               "timings": timings, "data": sorted([*files.values(), *branch_files,
                                                   *(f"sweep{_suffix(m)}/sweep.nc" for m in MODEL_NAMES)]),
               "figures": [f["png"] for f in figures if f.get("png")]}
    atomic_write_text(out / "summary.json", json.dumps(jsonable(summary), indent=2, allow_nan=False))
    write_report(out / "report.html", figures, rows, summary)
    return summary
