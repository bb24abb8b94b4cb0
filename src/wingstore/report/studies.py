"""The report's studies of one model: the linear ones (Figs. 3-4, the aerodynamic and static checks) and the
nonlinear records (the time histories, the experiment's ensemble, the rest angles, the beta(0) sweep), with the
progress bars of the run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import xarray as xr

from .. import paper
from ..config import InitialCondition, ModelConfig
from ..io.results import histories_dataset, provenance, table_dataset


def _bar(total: int, desc: str, enabled: bool):
    from ..io.terminal import progress_bar

    return progress_bar(total, desc, enabled)


def _progress(bar):
    return lambda f: bar.update(int(100 * f) - bar.n)



# --- linear studies -------------------------------------------------------------------------------

def linear_studies(cfg: ModelConfig, spans: np.ndarray, progress: bool = False, frequencies: bool = True):
    """Fig. 3 (frequencies) and Fig. 4 (flutter boundary) over ``spans``, plus the wing alone; the spans of
    minimum and maximum Uf refined by Brent's method (bounded) around the grid's extremes."""
    from scipy.optimize import minimize_scalar

    from ..analysis.flutter import flutter_speed
    from ..model import build_model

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
    from ..analysis.flutter import flutter_speed
    from ..analysis.rom_accuracy import FLUTTER_K, gaf_errors, wake_sensitivity
    from ..model import build_model, build_wing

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
    from .. import cache
    from ..analysis.static import static_tip_deflection
    from ..model import build_wing, plate_force
    from ..structure.vonkarman import CubicPlateForce, truncation_family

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
    from ..config import Case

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
    from ..analysis.lco import lco_metrics
    from ..analysis.simulate import simulate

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
    from ..analysis.lco import dominant_frequency

    out = []
    for i in range(len(hist)):
        a = hist.accel[i]
        out.append(dominant_frequency(a[a.size // 2:], hist.dt[i] * hist.record_every))
    return np.array(out)


#: the ensemble of the experiment comparison: members, record length [s], start of the analysis [s], Welch segment [s]
EXPERIMENT_ENSEMBLE = {"members": 8, "duration": 40.0, "transient": 10.0, "segment": 8.0, "spread": 1e-9}


def experiment_spectrum_study(cfg: ModelConfig, progress: bool = False, ensemble=()):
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

    ``ensemble``: (key, value) pairs replacing entries of :data:`EXPERIMENT_ENSEMBLE` (the tests' small plan marches
    fewer, shorter members); the values used are the Dataset's attributes.
    """
    from scipy.signal import welch

    from ..analysis.lco import lco_metrics
    from ..analysis.simulate import simulate
    from ..config import Case

    e, x = EXPERIMENT_ENSEMBLE | dict(ensemble), paper.EXPERIMENT_LCO
    unknown = set(e) - set(EXPERIMENT_ENSEMBLE)
    if unknown:
        raise ValueError(f"ensemble: unknown keys {sorted(unknown)} (known: {sorted(EXPERIMENT_ENSEMBLE)})")
    ic = InitialCondition.paper(2)
    cases = [Case(store_span=0.68, speed=x["speed_m_s"], gap_ratio=x["gap_ratio"],
                  ic=replace(ic, beta_deg=ic.beta_deg * (1.0 + k * e["spread"]))) for k in range(int(e["members"]))]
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
    from ..analysis.lco import lco_metrics
    from ..analysis.simulate import simulate
    from ..config import Case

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
    from ..analysis.lco import lco_metrics
    from ..analysis.simulate import simulate
    from ..config import Case, InitialCondition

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
