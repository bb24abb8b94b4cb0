"""The report's comparison table: the marched transitions of a sweep and every row of the paper's numbers beside
the three models'."""

from __future__ import annotations

import numpy as np

from .. import paper
from ..config import ModelConfig
from ..io.results import provenance, table_dataset
from .plan import COLUMNS, MODEL_NAMES, Plan


#: U/Uf: how far a switch bisected by marching (a row fixed by "bisection (march)") moves with the arithmetic's
#: round-off where I.C.1's march lies near a basin boundary: up to 0.017 measured between two runs that differ only
#: in the engine's order of arithmetic (docs/validation.md, the round-off sensitivity of the march-bisected
#: switches).  Such a row's uncertainty is the larger of this and the distance from its value to the farther end of
#: its interval: the final bracket, or where the round-off check of ``analysis.transitions.march_path`` found
#: perturbed copies of the march disagreeing ("round-off sensitive"), the interval they span.
MARCH_SWITCH_ROUNDOFF = 0.02


def _close(values, target, tol: float = 1e-6) -> np.ndarray:
    return np.abs(np.asarray(values, float) - target) <= tol * max(1.0, abs(target))


def transition_table(sweep_ds, ic: str = "IC1", config: ModelConfig | None = None, *, study=None, copies: int = 0,
                     spans=None):
    """Up/Uf (section IV.B.1 of the paper) and the jump interval of every (span, gap) from the sweep table.

    With ``study`` (the sweep's :class:`~wingstore.config.Study`) and ``copies`` > 0, each estimate of the
    ``spans`` given (default all) gets its round-off interval (``up_roundoff_low`` / ``_high``,
    ``jump_high_roundoff_low`` / ``_high``; ``analysis.roundoff.grid_interval``): the records within two grid
    steps of it are marched again, in one batch by the sweep's own ``run_batch``, from ``copies`` copies of their
    initial condition at relative perturbations 0, 1e-12, 2e-12, …, and the estimate is taken again from each copy.
    """
    from ..analysis.lco import branch_amplitude, jump, transition_speed
    from ..analysis.roundoff import ROUNDOFF_PERTURBATION, grid_interval, grid_window

    spans_all = np.unique(sweep_ds["store_span"].values)
    gaps = np.unique(sweep_ds["gap_ratio"].values)
    up = np.full((spans_all.size, gaps.size), np.nan)
    jlo, jhi = np.full_like(up, np.nan), np.full_like(up, np.nan)
    rnd = {k: np.full_like(up, np.nan) for k in ("up_lo", "up_hi", "jump_lo", "jump_hi")}
    checks = []
    for i, s in enumerate(spans_all):
        for j, d in enumerate(gaps):
            sel = np.flatnonzero(_close(sweep_ds["store_span"].values, s) & _close(sweep_ds["gap_ratio"].values, d)
                                 & (sweep_ds["ic"].values == ic))
            if not sel.size:
                continue
            sel = sel[np.argsort(sweep_ds["speed_ratio"].values[sel], kind="stable")]
            r = sweep_ds["speed_ratio"].values[sel]
            a = sweep_ds["w_tip_rms_over_h"].values[sel]
            if "status" in sweep_ds:  # a diverged record has no LCO amplitude, but it left every bound: large
                a = np.where(sweep_ds["status"].values[sel] == "diverged", np.inf, a)
            u = transition_speed(r, a, large=branch_amplitude(d))
            up[i, j] = np.nan if u is None else u
            jj = jump(r, a)
            if jj is not None:
                jlo[i, j], jhi[i, j] = jj
            if study is not None and copies > 0 and (spans is None or _close(spans, s).any()):
                idx = grid_window(r, [up[i, j], jhi[i, j]])
                if idx.size:
                    checks.append((i, j, d, r, a, sel[idx], idx))
    if checks:
        eps = ROUNDOFF_PERTURBATION * np.arange(int(copies))
        rows = [_perturbed_row(sweep_ds, int(c), e) for *_, cases, _ in checks for c in cases for e in eps]
        from ..sweep.cases import run_batch

        res = run_batch(study, rows)
        amp = np.where(res["status"] == "diverged", np.inf, res["w_tip_rms_over_h"])
        k = 0
        for i, j, d, r, a, cases, idx in checks:
            readings = amp[k: k + cases.size * eps.size].reshape(cases.size, eps.size).T
            k += cases.size * eps.size
            rnd["up_lo"][i, j], rnd["up_hi"][i, j], _ = grid_interval(
                r, a, idx, readings, lambda uu, aa, d=d: transition_speed(uu, aa, large=branch_amplitude(d)))
            rnd["jump_lo"][i, j], rnd["jump_hi"][i, j], _ = grid_interval(
                r, a, idx, readings, lambda uu, aa: (jump(uu, aa) or (None, None))[1])
    dims = ("store_span", "gap_ratio")
    data = {
        "up_over_uf": (dims, up, "1", "transition velocity Up/Uf (extrapolated supercritical amplitude meets zero)"),
        "jump_low": (dims, jlo, "1", "U/Uf just below the amplitude jump"),
        "jump_high": (dims, jhi, "1", "U/Uf just above the amplitude jump"),
    }
    if checks:
        for name, lo, hi, what in (("up", "up_lo", "up_hi", "Up/Uf"), ("jump_high", "jump_lo", "jump_hi",
                                                                        "the jump's upper U/Uf")):
            for end, key in (("low", lo), ("high", hi)):
                data[f"{name}_roundoff_{end}"] = (dims, rnd[key], "1", f"{end}est estimate of {what} over the grid "
                                                  "and its perturbed copies near it (round-off check; NaN: none)")
    return table_dataset("store_span", data, coords={"store_span": (spans_all, "1", "store location y_s/c"),
                                                     "gap_ratio": (("gap_ratio",), gaps, "1", "freeplay gap d")},
                         attrs={**provenance(config), "initial_condition": ic,
                                "roundoff_copies": int(copies) if checks else 0})


def _perturbed_row(sweep_ds, case: int, eps: float) -> dict:
    """The sweep's row ``case`` (:data:`~wingstore.sweep.cases.CASE_COLUMNS`) with its initial condition scaled by
    1 + ``eps`` (a copy of the round-off check, ``InitialCondition.scaled``)."""
    from ..config import InitialCondition
    from ..sweep.cases import CASE_COLUMNS

    row = {k: sweep_ds[k].values[case].item() for k in CASE_COLUMNS}
    ic = InitialCondition(tip_over_h=row["tip0_over_h"], beta_deg=row["beta0"]).scaled(1 + eps)
    return row | {"tip0_over_h": ic.tip_over_h, "beta0": ic.beta_deg, "case": case}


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

    def grid_roundoff(m, var, s, d):
        """The round-off interval [low, high] of a marched grid estimate (``transition_table``), or None."""
        t = tr[m]
        if f"{var}_roundoff_low" not in t:
            return None
        t = _sel(_sel(t, "store_span", s), "gap_ratio", d)
        lo, hi = float(t[f"{var}_roundoff_low"]), float(t[f"{var}_roundoff_high"])
        return [round(lo, 4), round(hi, 4)] if np.isfinite(lo) else None

    def mark(m, value, interval):
        text = f"{m} {value}"
        if interval is not None and interval[0] < interval[1]:
            text += f" (round-off copies {interval[0]:.3f}-{interval[1]:.3f})"
        return text

    def continued(quantity, pv, name, s, d, marched: dict):
        var = {"up": "up", "jump": "jump_high"}[name]
        vals, marks, unc, hows = {}, {}, {}, {}
        for m in MODEL_NAMES:
            c = cont(m, name, s, d)
            if c is None:
                break
            v, lo, hi, how = c
            vals[m] = round(v, 3) if np.isfinite(v) else "none found"
            half = 0.5 * (hi - lo)
            if how.startswith("bisection (march)"):  # to the farther end: a round-off check widens it unevenly
                half = max(v - lo, hi - v, MARCH_SWITCH_ROUNDOFF)
            unc[COLUMNS[m]] = round(half, 4) if np.isfinite(v) else None
            hows[m] = how
        else:
            spread = {}
            for m in MODEL_NAMES:
                mv = marched[m]
                marks[COLUMNS[m]] = (mv if isinstance(mv, str) else round(mv, 3)) if p.resolves_grids else None
                spread[COLUMNS[m]] = grid_roundoff(m, var, s, d) if p.resolves_grids else None
            note = ("from continuation (analysis.transitions): " + "; ".join(
                f"{m}: {hows[m]}" + (f", +/- {unc[COLUMNS[m]]:.3f}" if unc[COLUMNS[m]] is not None else "")
                for m in MODEL_NAMES) + ". Marched estimate (the sweep's grid): " + (
                ", ".join(mark(m, marks[COLUMNS[m]], spread[COLUMNS[m]]) for m in MODEL_NAMES) if p.resolves_grids
                else "not resolved at quick resolution (5 speeds)"))
            add(quantity, pv, vals, "", note)
            rows[-1] |= {"uncertainty": unc, "marched": marks}
            if any(v is not None for v in spread.values()):
                rows[-1]["marched_roundoff"] = spread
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
        f"mean spectrum of an ensemble of {ens['paper'].attrs['members']:g} runs)",
        exp["theory_hz"], {m: round(float(ens[m].attrs["peak_hz"]), 2) for m in MODEL_NAMES}, "Hz",
        f"the paper's theory; the experiment measured {exp['measured_hz']} Hz. The response is chaotic, so one "
        "record's dominant line moves with rounding: the row is an ensemble statistic (β(0) perturbed by 1e-9, "
        f"{ens['paper'].attrs['duration']:g} s each, Welch after {ens['paper'].attrs['transient']:g} s). "
        + "; ".join(ens_note(m) for m in MODEL_NAMES))
    from ..analysis.lco import jump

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


def continuation_agreement(rows: list[dict], step: float) -> dict:
    """Up and the jump speeds from continuation against the marched grid's estimates of the same rows: each pair of
    a model's value and its marched estimate agrees when the value lies within one grid ``step`` (U/Uf) of the
    estimate, or of its round-off interval where the grid's copies gave one (``transition_table``'s check: the
    grid's reading itself a round-off draw).  Returns the counts and the pairs beyond."""
    pairs, beyond = 0, []
    for r in rows:
        if not r.get("marched"):
            continue
        for m, col in COLUMNS.items():
            v, g = r.get(col), r["marched"].get(col)
            if not (isinstance(v, (int, float)) and isinstance(g, (int, float))):
                continue
            lo, hi = (r.get("marched_roundoff") or {}).get(col) or (g, g)
            pairs += 1
            miss = max(lo - v, v - hi, 0.0)
            if miss > step + 1e-9:
                beyond.append({"quantity": r["quantity"], "model": m, "continuation": v, "marched": g,
                               "marched_roundoff": [lo, hi], "beyond_step": round(miss - step, 4)})
    return {"grid_step": step, "pairs": pairs, "within_step": pairs - len(beyond), "beyond": beyond}
