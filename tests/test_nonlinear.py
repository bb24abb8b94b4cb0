"""Nonlinear march and LCO analysis."""

import dataclasses

import numpy as np
import pytest

from wingstore.analysis.flutter import flutter_speed
from wingstore.analysis.lco import dominant_frequency, lco_metrics
from wingstore.analysis.simulate import simulate, simulate_reference
from wingstore.config import Air, Case, Freeplay, InitialCondition, Integrator, ModelConfig
from wingstore.coupling import structural_matrices
from wingstore.model import build_model
from wingstore.nonlinear import FreeplayLaw, forces_of

H = 1.47e-3


@pytest.fixture(scope="module")
def uf029(model_029):
    return flutter_speed(model_029)


def test_freeplay_law_and_describing_function():
    law = FreeplayLaw(stiffness=2.0)
    x = np.linspace(-3, 3, 13)
    assert np.allclose(law.force(x, 1.0), 2.0 * (x - np.clip(x, -1, 1)))
    assert np.all(law.force(np.array([-0.5, 0.5]), 1.0) == 0)
    lit = FreeplayLaw(stiffness=2.0, law="literal")
    assert lit.force(np.array([1.5]), 1.0)[0] == 3.0
    # describing function vs numerical first-harmonic projection
    t = np.linspace(0, 2 * np.pi, 20001)[:-1]
    for A in (1.2, 2.0, 5.0):
        f = law.force(A * np.sin(t), 1.0) / 2.0
        num = 2 * np.mean(f * np.sin(t)) / A
        assert abs(law.describing_function(A, 1.0) - num) < 1e-4


#: the midpoint equation solved to round-off (Newton's residual 1e-12): every correct solver then gives the same
#: discrete solution, so the engine and the plain loop must agree to the records' float32 precision
TIGHT = Integrator(newton_tol=1e-12)


def test_batched_engine_equals_reference_loop():
    """The compiled engine (lanes of several linear systems in one work unit, batched Newton, BLAS for the small
    products) and the plain per-case NumPy loop march the same scheme: with the step solved to round-off they
    agree to float32 record precision (1e-6 of each record's amplitude) for a mix of store spans, speeds, gaps
    and I.C.s, the three models (the large-deflection plate's velocity- and acceleration-dependent inertia
    included), a supercritical LCO where Newton steps occur, and divergence stops at the same step.  Records of
    0.5 s (the LCO case's first Newton step comes before 0.5 s) and 1 s for the divergence (it stops at 0.39 s):
    the plain loop's cost is its length, and longer records check nothing more."""
    cases = [Case(store_span=s, speed=U, gap_ratio=d, ic=InitialCondition.paper(i)) for s, U, d, i in
             [(0.29, 15.0, 0.5, 2), (0.29, 15.0, 1.0, 1), (0.29, 21.0, 0.0, 1), (0.29, 21.0, 2.0, 3),
              (0.68, 31.0, 0.5, 1), (0.68, 31.0, 2.0, 3), (0.68, 20.0, 0.0, 1)]]
    for cfg in (ModelConfig(), ModelConfig.preset("converged"), ModelConfig.preset("large-deflection")):
        hist = simulate(cases, config=cfg, integrator=TIGHT, duration=0.5)
        assert hist.work[4, 1] > 0  # Newton ran for the LCO case
        for k, c in enumerate(cases):
            ref = simulate_reference(c, 0.5, config=cfg, integrator=TIGHT)
            assert hist.status[k] == "ok" and len(hist.tip_over_h[k]) == len(ref)
            assert np.allclose(hist.tip_over_h[k], ref, rtol=0, atol=1e-6 * np.abs(ref).max())
    # divergence (no plate nonlinearity above flutter) is stopped at the same step by both
    it = Integrator(plate_nonlinearity=False, newton_tol=1e-12)
    div = [Case(store_span=0.29, speed=40.0, ic=InitialCondition.paper(1)),
           Case(store_span=0.29, speed=12.0, ic=InitialCondition.paper(1))]
    a = simulate(div, integrator=it, duration=1.0)
    assert a.status == ["diverged", "ok"]
    for k, c in enumerate(div):
        ref = simulate_reference(c, 1.0, integrator=it)
        assert len(a.tip_over_h[k]) == len(ref)
        assert np.allclose(a.tip_over_h[k], ref, rtol=0, atol=1e-6 * np.abs(ref).max())


def test_default_solve_tolerance_is_converged():
    """The default stopping rule (force change <= 1e-6 of its scale, then Newton) changes the LCO metrics of a
    10 s record by less than 1e-3 against the step solved to round-off (measured ~1e-5): the solve error is
    far below the scheme's own O(Δt²) error (frequency warping (ωΔt)²/12 ≈ 3e-5 at 9 Hz, 1 ms)."""
    cases = [Case(store_span=0.68, speed=1.22 * 25.65, gap_ratio=d, ic=InitialCondition.paper(1)) for d in (0.0, 0.5)]
    cfg = ModelConfig.preset("converged")
    a = lco_metrics(simulate(cases, config=cfg, duration=10.0))
    b = lco_metrics(simulate(cases, config=cfg, integrator=TIGHT, duration=10.0))
    assert a.classification == b.classification
    assert np.all(np.abs(a.w_tip_rms_over_h / b.w_tip_rms_over_h - 1) < 1e-3)
    assert np.all(np.abs(a.frequency_hz / b.frequency_hz - 1) < 1e-3)


@pytest.mark.parametrize("name", ["paper", "large-deflection"])
def test_energy_conserved_without_air_and_damping(name):
    """Implicit midpoint with the plate's nonlinear force and freeplay: energy error bounded, O(Δt²) — for the
    paper's stiffer truncated von Kármán plate and for the large-deflection plate, whose energy includes the kinetic
    energy of the slaved in-plane motion (its configuration-dependent mass).  The energy is that of the
    (truncated) law the march uses."""
    base = ModelConfig.preset(name).with_store_span(0.29)
    cfg = dataclasses.replace(base, air=Air(density=1e-12), freeplay=Freeplay())
    m = build_model(cfg)
    plate = forces_of(m, True, Integrator().plate_law_tol).plate
    drift = []
    for U in (20.0, 40.0):
        case = Case(store_span=0.29, speed=U, gap_ratio=0.5, ic=InitialCondition(tip_over_h=10.0, beta_deg=1.0))
        _, X = simulate_reference(case, 0.5, config=cfg, integrator=Integrator(corrections=6), return_states=True)
        from wingstore.coupling import StateLayout

        r = X.shape[1] - 2 * m.n_dof
        lay = StateLayout(n_aero=r, n_modes=m.wing.n_modes, has_store=True)
        M, _, K = structural_matrices(m, U, linear_spring=False)
        v, d = X[:, lay.velocity], X[:, lay.displacement]
        N = m.wing.n_modes
        law = FreeplayLaw(stiffness=m.structure.store.spring)
        E = (0.5 * np.einsum("ti,ij,tj->t", v, M, v) + 0.5 * np.einsum("ti,ij,tj->t", d, K, d)
             + plate.energy(d[:, :N]) + plate.kinetic(d[:, :N], v[:, :N])
             + law.energy(d @ m.structure.spring_vector, 0.5 * H))
        drift.append(np.abs(E / E[0] - 1).max())
    print(name, drift)
    assert drift[0] < 0.05  # bounded (a 10 h tip amplitude: strongly nonlinear)
    assert drift[1] < drift[0] / 2.5  # second order: ~4x when Δt halves


def test_no_freeplay_decays_below_and_lco_above_flutter(uf029):
    uf, ff = uf029.speed, uf029.frequency_hz
    cases = [Case(store_span=0.29, speed=r * uf, gap_ratio=0.0, ic=InitialCondition.paper(1)) for r in (0.8, 1.15)]
    met = lco_metrics(simulate(cases, duration=8.0))
    assert met.classification[0] == "decayed"
    assert met.w_tip_rms_over_h[0] < 1e-4
    assert met.classification[1] in ("periodic", "quasi-periodic/chaotic")
    assert 0.1 < met.w_tip_rms_over_h[1] < 100  # finite: limited by the plate nonlinearity
    assert abs(met.frequency_hz[1] / ff - 1) < 0.15


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_store_rests_near_gap_edge(uf029, ratio):
    """d = 0.5 at y/c = 0.29, I.C.1: inside the gap the Munk moment is unopposed, so the store drifts
    to a gap edge and vibrates about a rest point near ±δ/e2 = 0.42° (paper: 0.428°); 15 %."""
    hist = simulate([Case(store_span=0.29, speed=ratio * uf029.speed, gap_ratio=0.5, ic=InitialCondition.paper(1))],
                    duration=8.0)
    met = lco_metrics(hist)
    rest = np.degrees(0.5 * H / 0.1)
    assert abs(abs(met.beta_mean_deg[0]) / rest - 1) < 0.15


def test_paper_model_lco_is_a_few_h_and_the_converged_one_far_larger(model_068):
    """y_s/c = 0.68, U/Uf = 1.22, d = 0.5, I.C.1, 10 s (the paper's Fig. 10 point): with the paper's method the LCO
    is "a few h" (1–8 h; measured 2.6 h), with the exact condensation far beyond it (> 20 h; measured 56 h) — the
    in-plane truncation, not the rest of the model, makes the paper's amplitudes."""
    rms = {}
    for name, model in (("paper", model_068), ("converged", build_model(ModelConfig.preset("converged")
                                                                        .with_store_span(0.68)))):
        uf = flutter_speed(model).speed
        hist = simulate([Case(store_span=0.68, speed=1.22 * uf, gap_ratio=0.5, ic=InitialCondition.paper(1))],
                        config=model.config, duration=10.0)
        assert hist.model == name
        rms[name] = float(lco_metrics(hist).w_tip_rms_over_h[0])
    assert 1.0 <= rms["paper"] <= 8.0, rms
    assert rms["converged"] > 20.0, rms


def test_divergence_is_a_status_not_nan():
    hist = simulate([Case(store_span=0.29, speed=40.0, ic=InitialCondition.paper(1))], duration=3.0,
                    integrator=Integrator(plate_nonlinearity=False))
    assert hist.status[0] == "diverged"
    assert np.all(np.isfinite(hist.tip_over_h[0]))
    assert np.abs(hist.tip_over_h[0]).max() <= 100.0  # the record ends before the bound is crossed


def test_dominant_frequency_interpolates():
    dt = 1e-3
    t = np.arange(5000) * dt
    assert abs(dominant_frequency(np.sin(2 * np.pi * 9.3 * t), dt) - 9.3) < 0.02


def _hist(signals, dt=1e-3, first_mode_hz=4.0):
    from wingstore.analysis.simulate import TimeHistories

    n = len(signals)
    z = [np.zeros_like(s) for s in signals]
    return TimeHistories(cases=tuple(Case(store_span=0.29, speed=20.0) for _ in range(n)), model="paper",
                         integrator=Integrator(), time=[np.arange(s.size) * dt for s in signals],
                         tip_over_h=list(signals), tip_rate_over_h=z, beta_deg=z, beta_rate_deg=z, accel=z,
                         status=["ok"] * n, dt=np.full(n, dt), record_every=1, first_mode_hz=np.full(n, first_mode_hz),
                         thickness=H, chord=0.381)


def test_classification_rule_on_known_signals():
    t = np.arange(20000) * 1e-3
    sine = 5.0 * np.sin(2 * np.pi * 9.0 * t)
    decaying = np.exp(-0.5 * t) * np.sin(2 * np.pi * 9.0 * t)
    growing = 1e-3 * np.exp(0.5 * t) * np.sin(2 * np.pi * 9.0 * t)
    settling = (5.0 + 20.0 * np.exp(-1.0 * t)) * np.sin(2 * np.pi * 9.0 * t)  # overshoot, then an LCO
    beats = np.sin(2 * np.pi * 9.0 * t) + 0.6 * np.sin(2 * np.pi * 9.0 * np.sqrt(2) * t)
    met = lco_metrics(_hist([sine, decaying, growing, settling, beats]))
    assert met.classification == ["periodic", "decayed", "growing", "periodic", "quasi-periodic/chaotic"]
    assert abs(met.w_tip_rms_over_h[0] - 5 / np.sqrt(2)) < 0.01
    assert abs(met.frequency_hz[0] - 9.0) < 0.01


def test_validity_range_follows_the_plate_theory():
    """A 40 h peak tip (0.154 c) lies beyond von Kármán's moderate rotations (0.1 c) but inside the range over
    which the large-deflection plate was checked against a full nonlinear solve (0.2 c); 60 h (0.23 c) lies
    beyond both.  The theory travels with the records (``TimeHistories.plate_theory``)."""
    t = np.arange(20000) * 1e-3
    hist = _hist([40.0 * np.sin(2 * np.pi * 9.0 * t), 60.0 * np.sin(2 * np.pi * 9.0 * t)])
    vk = lco_metrics(hist).validity
    ld = lco_metrics(dataclasses.replace(hist, plate_theory="large-deflection")).validity
    assert "von Karman" in vk[0] and "von Karman" in vk[1]
    assert ld[0] == "ok" and "verified range" in ld[1]


def test_transition_speed_and_jump_on_a_hopf_branch():
    """A supercritical branch A = 20 sqrt(U/Uf - 1.1) above a freeplay-level response of 0.05 h: Up lies within
    one grid step of 1.1; a step from 0.05 to 5 h between 1.2 and 1.25 is the jump."""
    from wingstore.analysis.lco import jump, transition_speed

    r = np.round(np.arange(0.5, 1.51, 0.05), 3)
    a = np.where(r > 1.1, 20 * np.sqrt(np.clip(r - 1.1, 0, None)), 0.05)
    up = transition_speed(r, a)
    assert 1.1 - 1e-9 <= up <= 1.15 + 1e-9
    assert jump(r, a) == (1.1, 1.15)
    step = np.where(r >= 1.25, 5.0, 0.05)
    assert jump(r, step) == (1.2, 1.25)
    assert transition_speed(r, np.full(r.size, 0.05)) is None  # no large branch: no Up
    # records that diverged at the highest speeds (no amplitude: inf, as the report's table passes them) are on the
    # large branch, which the finite points below them still extrapolate: the same Up
    a_div = np.where(r >= 1.45, np.inf, a)
    assert transition_speed(r, a_div) == up
    assert transition_speed(r, np.where(r >= 1.15, np.inf, 0.05)) == 1.15  # nothing finite to fit: its first speed
    assert transition_speed(r, np.where(r >= 1.45, np.nan, a)) is None  # an undefined top point is no branch


def test_up_without_freeplay_extrapolates_from_the_first_sustained_record():
    """Without freeplay (d = 0) the branch rises from the Hopf point: A = 3 sqrt(U/Uf - 1) on the full report's grid
    (U/Uf = 0.5 + k/29, decayed records 1e-5 h below Uf) reaches 1 h only at 1.11 Uf.  The report's table
    (``report.summary.transition_table``) reads Up from every record that does not come to rest
    (``lco.ONSET_AMPLITUDE``), within one grid step of Uf; the 1-h rule, which must keep a gap's small LCO off
    the branch, would read 1.086 (its extrapolation clamped at the last speed below 1 h).  With a gap
    (d = 0.5: a 0.3 h gap-limited LCO below the same branch) the table keeps the 1-h rule."""
    import xarray as xr

    from wingstore.analysis.lco import transition_speed
    from wingstore.report.summary import transition_table

    r = 0.5 + np.arange(30) / 29
    smooth = np.where(r > 1.0, 3 * np.sqrt(np.clip(r - 1.0, 0, None)), 1e-5)
    gapped = np.where(r > 1.0, smooth, 0.3)
    n = r.size
    ds = xr.Dataset({"store_span": ("case", np.full(2 * n, 0.68)), "gap_ratio": ("case", np.repeat([0.0, 0.5], n)),
                     "ic": ("case", np.full(2 * n, "IC1")), "speed_ratio": ("case", np.tile(r, 2)),
                     "w_tip_rms_over_h": ("case", np.concatenate([smooth, gapped])),
                     "status": ("case", np.full(2 * n, "ok"))})
    up = transition_table(ds)["up_over_uf"]
    assert abs(float(up.sel(store_span=0.68, gap_ratio=0.0)) - 1.0) <= 1 / 29
    assert transition_speed(r, smooth) > 1 + 2 / 29  # the 1-h rule on the same records: 1.086
    assert float(up.sel(store_span=0.68, gap_ratio=0.5)) == transition_speed(r, gapped)


def test_the_grid_estimates_get_the_interval_their_perturbed_copies_span(monkeypatch):
    """The round-off check of the grid's Up and jump (``transition_table(..., study=, copies=)``): on the full
    report's grid with a 0.3 h gap-limited LCO below a large branch from 1.0 Uf (d = 0.5), the first large record
    reads small when marched again from copies of its initial condition perturbed by 2e-12 or more (a round-off
    draw, as the large-deflection model's at y_s/c = 0.42, d = 1.5, 1.052 Uf), so Up and the jump are known only to
    the interval between the grid's estimates with either reading, each taken by ``lco.transition_speed`` and
    ``lco.jump`` on the records so changed; the copies re-march only the records within two grid steps of the
    estimates, from I.C.1 scaled by 1 + 0, 1e-12, 2e-12, 3e-12.  Without freeplay (d = 0, no reading
    perturbation-dependent) the interval is the estimate itself."""
    import xarray as xr

    import wingstore.sweep.cases as sc
    from wingstore.analysis.lco import jump, transition_speed
    from wingstore.config import InitialCondition
    from wingstore.report.summary import transition_table

    r = 0.5 + np.arange(30) / 29
    smooth = np.where(r > 1.0, 3 * np.sqrt(np.clip(r - 1.0, 0, None)), 1e-5)
    gapped = np.where(r > 1.0, np.maximum(smooth, 1.5), 0.3)
    first = int(np.argmax(gapped >= 1.0))  # the first large record of d = 0.5 (r = 1.017)
    n = r.size
    ic1 = InitialCondition.paper(1)
    cols = {"store_span": np.full(2 * n, 0.68), "gap_ratio": np.repeat([0.0, 0.5], n), "ic": np.full(2 * n, "IC1"),
            "speed_ratio": np.tile(r, 2), "speed": 20.0 * np.tile(r, 2), "flutter_speed": np.full(2 * n, 20.0),
            "beta0": np.full(2 * n, ic1.beta_deg), "tip0_over_h": np.full(2 * n, ic1.tip_over_h),
            "w_tip_rms_over_h": np.concatenate([smooth, gapped]), "status": np.full(2 * n, "ok")}
    ds = xr.Dataset({k: ("case", v) for k, v in cols.items()})
    asked = []

    def run_batch(study, rows):
        asked.extend(rows)
        eps = np.array([x["tip0_over_h"] / ic1.tip_over_h - 1 for x in rows])
        case = np.array([x["case"] for x in rows])
        amp = ds["w_tip_rms_over_h"].values[case].copy()
        amp[(case == n + first) & (eps > 1.5e-12)] = 0.3
        return {"status": np.full(len(rows), "ok"), "w_tip_rms_over_h": amp}

    monkeypatch.setattr(sc, "run_batch", run_batch)
    t = transition_table(ds, study=object(), copies=4)
    assert t.attrs["roundoff_copies"] == 4
    e = sorted({round(x["tip0_over_h"] / ic1.tip_over_h - 1, 15) for x in asked})
    assert np.allclose(e, [0, 1e-12, 2e-12, 3e-12], rtol=0, atol=1e-16)
    assert all(x["beta0"] == pytest.approx(ic1.beta_deg * x["tip0_over_h"] / ic1.tip_over_h, rel=1e-15, abs=0)
               for x in asked)
    assert all(abs(int(x["case"]) % n - first) <= 3 for x in asked if x["gap_ratio"] == 0.5)  # the window only
    drawn = gapped.copy()
    drawn[first] = 0.3
    g = t.sel(store_span=0.68, gap_ratio=0.5)
    up0, up1 = transition_speed(r, gapped), transition_speed(r, drawn)
    assert up1 > up0 + 0.5 / 29  # the draw moves the estimate by a grid step
    assert float(g["up_over_uf"]) == up0
    assert (float(g["up_roundoff_low"]), float(g["up_roundoff_high"])) == (up0, up1)
    assert (float(g["jump_high_roundoff_low"]), float(g["jump_high_roundoff_high"])) == (jump(r, gapped)[1],
                                                                                           jump(r, drawn)[1])
    c = t.sel(store_span=0.68, gap_ratio=0.0)
    assert float(c["up_roundoff_low"]) == float(c["up_roundoff_high"]) == float(c["up_over_uf"])


def test_continuation_agrees_with_the_grid_within_a_step_of_its_round_off_interval():
    """``report.summary.continuation_agreement``: a continuation value 0.04 above the grid's estimate is beyond one
    grid step (1/29) of it, but within a step of the estimate's round-off interval when the grid's copies reach
    0.02 higher; rows without a marched estimate (the quick run) and string values ("none found") are no pair."""
    from wingstore.report.summary import continuation_agreement

    step = 1 / 29
    rows = [{"quantity": "Up/Uf, a", "paper_method": 1.092, "converged": 1.0, "large_deflection": "none found",
             "marched": {"paper_method": 1.052, "converged": 1.0, "large_deflection": 1.1}},
            {"quantity": "Up/Uf, b", "paper_method": 1.092, "converged": 1.2, "large_deflection": None,
             "marched": {"paper_method": 1.052, "converged": 1.1, "large_deflection": None},
             "marched_roundoff": {"paper_method": [1.052, 1.072], "converged": None, "large_deflection": None}},
            {"quantity": "Up/Uf, quick", "paper_method": 1.0, "marched": {"paper_method": None}}]
    a = continuation_agreement(rows, step)
    assert (a["pairs"], a["within_step"]) == (4, 2)
    assert [(b["quantity"], b["model"]) for b in a["beyond"]] == [("Up/Uf, a", "paper"), ("Up/Uf, b", "converged")]
    assert a["beyond"][0]["beyond_step"] == pytest.approx(0.04 - step, abs=1e-4)


def test_poincare_section_of_a_limit_cycle():
    from wingstore.analysis.lco import poincare_points

    t = np.arange(20000) * 1e-3
    w = 3.0 * np.sin(2 * np.pi * 9.0 * t)
    wd = np.gradient(w, 1e-3)
    pw, _ = poincare_points(w, wd, wd)
    assert pw.size >= 80 and np.allclose(pw, 3.0, rtol=1e-3)


@pytest.mark.parametrize("kms", [(10, 15), pytest.param((15, 20), marks=pytest.mark.slow)], ids=["10-15", "15-20"])
def test_lco_under_lattice_refinement(kms):
    """km = 15 -> 20 refines the lattice and the time step (Δt = Δx/U) together (converged model).  At y/c = 0.68,
    U = 1.1 Uf (each
    lattice its own Uf), d = 0 and 0.5: measured amplitude changes 2.5/2.2 % (km 10 -> 15) and 2.1/1.8 % (15 -> 20),
    frequency 0.8 % and 0.7 %.  The bounds (5 %, 2 %) hold the default lattice to that level; the changes shrink
    slowly, like the lattice's own convergence (CLα 3.409, 3.388, 3.377 for km = 10, 15, 20).  The step 15 -> 20
    (a km = 20 lattice to build) is slow; the default run checks the step 10 -> 15 into the default lattice
    (``[10-15]``) against the same bounds."""
    out = {}
    for km in kms:
        base = ModelConfig.preset("converged")
        cfg = dataclasses.replace(base, lattice=dataclasses.replace(base.lattice, km=km))
        uf = flutter_speed(build_model(cfg.with_store_span(0.68))).speed
        cases = [Case(store_span=0.68, speed=1.1 * uf, gap_ratio=d, ic=InitialCondition.paper(1)) for d in (0.0, 0.5)]
        out[km] = lco_metrics(simulate(cases, config=cfg, duration=10.0))
    a, b = out[kms[0]], out[kms[1]]
    assert a.classification == b.classification == ["periodic", "periodic"]
    assert np.all(np.abs(b.w_tip_rms_over_h / a.w_tip_rms_over_h - 1) < 0.05)
    assert np.all(np.abs(b.frequency_hz / a.frequency_hz - 1) < 0.02)
