"""LCO branches seeded from marched attractors (``wingstore.analysis.seeding``).

The default run holds the known-answer checks of the record classifier and the harmonic fit, and the
typical-section checks (freeplay in pitch, marched by event-located integration: the seeded continuation must
retrace the Hopf-started one, and a branch that no onset within the speed range reaches must be found from the
march).  The wing check (every periodic attractor of the march at 24-34 m/s on a stable branch point) and the
timing are marked ``slow``.  Each test's docstring gives the reason of its tolerance.
"""

import math

import numpy as np
import pytest

from test_branches import GAP, SECTION, _section_matrices, integrate_section, section_metrics, section_problem
from wingstore.analysis import seeding
from wingstore.analysis.branches import branches_to_dict, continue_branch, lco_branches, onset, trace_branches
from wingstore.analysis.floquet import orbit_states

KA = _section_matrices(10.0)[3]
SLIP = dict(k_lin=KA, k_gap=-KA)  # pitch spring k_α within ±δ, none beyond: it slips


def _marched(U, alpha0, t_end, **law):
    """A :class:`seeding.MarchedRun` of the continuous section (event-located integration, ``integrate_section``)
    from α(0) = ``alpha0``, all else zero; the final state in the map's layout (velocities, then displacements)."""
    t, y = integrate_section(U, [0.0, alpha0, 0.0, 0.0], t_end, **law)
    return seeding.MarchedRun(speed=U, ic=f"alpha0={alpha0 / GAP:g} gap", dt=float(t[1] - t[0]),
                              tip_over_h=y[0] / SECTION["b"], beta_deg=np.degrees(y[1]),
                              final_state=np.array([y[2, -1], y[3, -1], y[0, -1], y[1, -1]]))


# --------------------------------------------------------------------------------------------- known answers


def test_record_classifier_on_known_signals():
    """Known answers of the classifier (``seeding.periodicity``): a sine is periodic with one crossing per
    period and its period to 1e-6 (linear interpolation of the crossings of a sine sampled 200 times a
    period: error ~(Δt/T)² ≈ 2.5e-5 of a crossing spread over 50 returns); a period-doubled signal (a
    subharmonic of a tenth of the amplitude) has two crossings per period and twice the period; two
    incommensurate lines of equal weight are aperiodic; a decaying sine is transient; a constant is rest."""
    dt = 1e-3
    t = np.arange(0, 20, dt)
    f = 5.0
    sine = np.sin(2 * np.pi * f * t)
    kind, p, T, _ = seeding.periodicity(sine, None, dt)
    assert (kind, p) == ("periodic", 1) and abs(T * f - 1) < 1e-6
    pd = np.sin(2 * np.pi * f * t) + 0.1 * np.sin(np.pi * f * t + 0.3)
    kind, p, T, _ = seeding.periodicity(pd, 0.3 * np.cos(2 * np.pi * f * t), dt)
    assert (kind, p) == ("periodic", 2) and abs(T * f / 2 - 1) < 1e-5
    qp = np.sin(2 * np.pi * f * t) + np.sin(2 * np.pi * f * math.sqrt(2) * t)
    assert seeding.periodicity(qp, None, dt)[0] == "aperiodic"
    assert seeding.periodicity(np.exp(-0.2 * t) * sine, None, dt)[0] == "transient"
    assert seeding.periodicity(np.full_like(t, 0.3), None, dt)[0] == "rest"


def test_fit_recovers_the_harmonics_of_an_invariant_circle():
    """An invariant circle sampled at the steps, ξⁿ = Σ Ξ_k e^{iknθ} with θ irrational in 2π (the map's orbits
    are not periodic in steps), three periods of samples and a frequency guess 1 % off: the least-squares fit
    with ω refined must return ω to 1e-7 and every harmonic and the residual to 1e-6 (the fit is exact for the
    true ω; scipy's bounded Brent search stops at √ε ≈ 1.5e-8 relative, measured 3.6e-9, and an error δω
    shifts harmonic k by k δω t over three periods: 6π k δω/ω ≈ 3e-7 at k = 5)."""
    rng = np.random.default_rng(3)
    H, n, dt, om = 5, 3, 1e-3, 2 * np.pi * 7.3
    Xi = (rng.normal(size=(H + 1, n)) + 1j * rng.normal(size=(H + 1, n))) / (1 + np.arange(H + 1))[:, None] ** 2
    Xi[0] = Xi[0].real
    N = int(3 * 2 * np.pi / (om * dt))
    E = np.exp(1j * np.outer(np.arange(N) * om * dt, np.arange(H + 1)))
    E[:, 1:] *= 2
    x = (E @ Xi).real
    got, om_fit, res = seeding.fit_orbit(x, dt, 1.01 * om, H, np.ones(n))
    assert abs(om_fit / om - 1) < 1e-7 and res < 1e-6
    assert np.abs(got - Xi).max() < 1e-6 * np.abs(Xi).max()


# --------------------------------------------------------------------------------------------- the typical section


@pytest.fixture(scope="module")
def freeplay_section():
    """The section of ``test_branches`` (pitch freeplay ±1°) at H = 8: its Hopf-started branch from the onset
    inside the gap (12.30 m/s) up to 14 m/s, and a march at 13 m/s (above that onset the rest inside the gap is
    unstable) from α(0) = 2δ (next to its 2.03° peak) for 10 s (33 periods; after 8 s its returns still
    drift by more than 2 %)."""
    p = section_problem()
    hopf, onsets = trace_branches(p, (5.0, 14.0), 8, starts=("inside",), max_points=200, onset_range=(0.5, 200.0),
                                  stability=False)
    return p, hopf[0], onsets["inside"], _marched(13.0, 2 * GAP, 10.0)


def test_seeded_and_hopf_started_continuations_agree(freeplay_section):
    """The orbit the march settles on at 13 m/s, seeded and continued both ways in speed with nothing known,
    must retrace the Hopf-started branch: down through the fold (7.757 m/s), along the unstable lower part and
    the grazing corner to zero amplitude at the onset inside the gap.  Both solve the same balance (H = 8) by
    different routes, so they agree to the Newton tolerance, far inside the truncation (the section's H = 8
    orbit is 4e-4 from H = 40, ``test_branches``): the fold to 1e-6 m/s, the lower end to 1e-3 m/s (the last
    point before the amplitude changes sign: a step of at most 1e-3 m/s on that vertical segment), and the
    seeded orbits at five speeds of the upper and lower parts (off the vertical segment of linear orbits at the
    onset, where the speed does not tell orbits apart) are orbits of the Hopf branch (Newton from its
    interpolated point gives the same features to 1e-6).  Given the Hopf branch as known, the seed is
    recognised on it and nothing new is continued.  Measured: fold 4.4e-13 m/s apart, lower end 1.1e-8 m/s from
    the onset, features ≤ 2.2e-13."""
    p, hopf, ons, run = freeplay_section
    kind, _, T, _ = seeding.periodicity(run.tip_over_h, run.beta_deg, run.dt)
    assert kind == "periodic"
    hb, y, msg = seeding.seed_orbit(p, run.speed, run.final_state, T, 8)
    assert y is not None, msg
    assert seeding.same_orbit_on(hopf, hb, y) is not None
    new, orbits, _ = seeding.seeded_branches(p, [run], 8, (5.0, 14.0), known=[hopf], stability=False)
    assert new == [] and orbits[0].branch == 0 and not orbits[0].seeded
    br = seeding.continue_both_ways(hb, y, (5.0, 14.0), max_points=200)
    assert br.stop_reason == "lower end: zero_amplitude; upper end: speed_range", br.stop_reason
    assert len(br.folds) == len(hopf.folds) == 1
    assert abs(hb.speed(br.folds[0].y) - hopf.hb.speed(hopf.folds[0].y)) < 1e-6
    assert abs(br.speeds[0] - ons.speed) < 1e-3
    k = br.folds[0].iterations
    assert k > 12
    for i in (k - 10, k - 3, k + 10, k + 30, len(br.points) - 5):  # off the vertical segment of linear orbits
        assert seeding.same_orbit_on(hopf, hb, br.points[i].y) is not None, i


def test_seeded_dataset_and_cli_view(freeplay_section):
    """``lco_branches(..., seed=True, seed_runs=...)`` on a :class:`BranchProblem`: the Dataset has the marched
    records (their class and the branch they lie on) beside the branches, every variable with units and
    long_name; the CLI's view lists them (the orbit at H = 4 within 2 % of the march's rms: the truncation at
    H = 4 with the freeplay kink, ~1e-2 relative, ``test_branches``); a problem without runs is refused with
    the parameter named."""
    p, _, _, run = freeplay_section
    ds = lco_branches(p, 0.0, (5.0, 14.0), 4, starts=("inside",), stability=False, seed=True, seed_runs=[run],
                      onset_range=(0.5, 200.0))
    for name, var in ds.variables.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    assert list(ds.marched_kind.values) == ["periodic"] and int(ds.marched_branch[0]) == 0
    assert list(ds.branch_start.values) == ["inside"]
    d = branches_to_dict(ds)
    assert d["marched"][0]["branch"] == 0 and d["bands"] == []
    assert abs(d["marched"][0]["hb_w_tip_rms_over_h"] / d["marched"][0]["w_tip_rms_over_h"] - 1) < 0.02
    with pytest.raises(ValueError, match="seed_runs"):
        lco_branches(p, 0.0, (5.0, 14.0), 4, starts=("inside",), stability=False, seed=True,
                     onset_range=(0.5, 200.0), max_points=3)


def test_branch_out_of_reach_of_the_onsets_is_found_from_the_march():
    """A constructed section whose pitch spring slips: stiffness k_α within ±δ, none beyond (the freeplay
    law's complement).  Its only onset is that of the linear system, at 20.32 m/s; below it the rest state is
    stable, and the effective stiffness falling with amplitude makes a branch that comes down from that onset
    to a fold at 7.727 m/s and rises again with large, stable orbits.  In the speed range 5–11 m/s no onset
    starts a branch (the Hopf-started continuation leaves the range at once), but the march at 9.5 m/s from
    α(0) = 25δ settles on an orbit (25 s, 50 periods: the amplitude grows onto it at 0.16 1/s); seeded (H = 10), the branch is continued down to the fold and back up,
    both ends leaving the range at 11 m/s.  The fold must be that of the continuation from the onset over
    5–40 m/s (the same balance by another route: 1e-6 m/s), the marched orbit stable by Hill's method, and
    the seeded orbit at 10.5 m/s must match the event-located integration started 0.5 % off it after 25
    periods to 1 % in α rms and frequency, its cycle peaks constant to 1e-3 (``test_branches``'s criterion: the map's O((ωΔt)²) ≈ 1e-4, the
    truncation at H = 10 and the transient left by a multiplier of |ρ| = 0.92 per period).  Measured: fold
    1.3e-12 m/s from the wide continuation's, growth -0.16 1/s, α rms 4.3e-4 and frequency 1.0e-5 off the
    integration, cycle peaks constant to 8e-5."""
    p = section_problem(**SLIP)
    o = onset(p, "inside", (0.5, 60.0))
    assert abs(o.speed - 20.318) < 1e-2
    # the onset's continuation kept to the range (lco_branches traces it from outside the range into it; here
    # the seeding alone must find the branch)
    hopf = [continue_branch(p, o, 10, (5.0, 11.0))]
    assert all(b.stop_reason == "speed_range" and len(b.points) <= 2 for b in hopf)
    run = _marched(9.5, 25 * GAP, 25.0, **SLIP)
    new, orbits, bands = seeding.seeded_branches(p, [run], 10, (5.0, 11.0), known=hopf, stability=True,
                                                 stability_every=10)
    assert len(new) == 1 and orbits[0].seeded and orbits[0].floquet_growth < 0 and bands == []
    br = new[0]
    assert br.stop_reason == "lower end: speed_range; upper end: speed_range"
    assert br.speeds.max() > 11.0 and len(br.folds) == 1
    wide = continue_branch(p, onset(p, "inside", (0.5, 60.0)), 10, (5.0, 40.0), max_points=110)
    assert abs(br.hb.speed(br.folds[0].y) - wide.hb.speed(wide.folds[0].y)) < 1e-6
    assert abs(br.hb.speed(br.folds[0].y) - 7.727) < 1e-2
    U = 10.5
    i = int(np.argmin(np.abs(br.speeds - U) + 1e3 * (np.arange(len(br.points)) < br.folds[0].iterations + 1)))
    y = br.solve(br.points[i].y, U)
    out = br.hb.outputs(y)
    x0 = orbit_states(br.hb, y, [0.0])[0] * 1.005
    T = 1 / out["frequency_hz"]
    t, yy = integrate_section(U, [x0[2], x0[3], x0[0], x0[1]], 35 * T, **SLIP)
    a_rms, f, cv = section_metrics(t, yy, 25 * T)
    assert abs(math.degrees(a_rms) / out["beta_rms_deg"] - 1) < 0.01
    assert abs(f / out["frequency_hz"] - 1) < 0.01
    assert cv < 1e-3


# --------------------------------------------------------------------------------------------- the wing (slow)


@pytest.mark.slow
@pytest.mark.parametrize("d", [0.5, 1.0])
def test_every_marched_attractor_lies_on_a_stable_branch_point(model_068, d):
    """y_s/c = 0.68, paper model, d = 0.5 and 1.0: the march at 24, 25, …, 34 m/s from I.C.1–3 (20 s) and the
    branches at H = 15 (Hopf-started and seeded).  Every periodic attractor of the march must lie on a branch
    point at its speed within 3 % in w_tip rms and 1.5 % in frequency (the required accuracy; the march's own rms over
    its last 5 s against the balance's orbit, which the march has not quite reached where the multipliers are
    near 1), and that point must be stable by Hill's method (growth ≤ 0.05 1/s, the flutter criterion); at least
    20 of the 33 records are periodic (else the check is empty).  Measured (2-core machine, heavily shared: 805 s
    and 532 s): d = 0.5, 27 periodic records (24–25 m/s: I.C.1–2 come to rest, I.C.3 and every record from
    27 m/s on are on one seeded branch over the whole range, 26 m/s: I.C.1–2 aperiodic), amplitude ≤ 1.9e-3,
    frequency ≤ 1.4e-5, all stable (growth ≤ +0.030 1/s at 27–29 m/s, ≤ −0.13 elsewhere); d = 1.0, 24 periodic
    records (rest at 24–25 m/s, the onset-started branch at 26 m/s, the seeded one from 28 m/s; 27 m/s chaotic,
    λ = 5.1–6.3 1/s), amplitude ≤ 3.0e-3, frequency ≤ 1.1e-5; at H = 15 Hill's method gives the three records
    at 29 m/s -0.234 1/s, in the marginal band, so their stability is that of the refinement
    (``branches.stability.refined_floquet``): -0.234 1/s at H = 20 and 25, converged; all 24 stable (before the
    shifted copies of the trivial multiplier were recognised, H = 15 read such a copy there, ρ = 1.006, +0.052
    1/s)."""
    ds = lco_branches(model_068, d, (18.0, 36.0), 15, seed=True, seed_speeds=np.arange(24.0, 34.01, 1.0),
                      stability=True, stability_every=1000, max_points=200)
    rows = [r for r in branches_to_dict(ds)["marched"] if r["kind"] == "periodic"]
    assert len(rows) >= 20
    for r in rows:
        assert r["branch"] >= 0, r
        assert abs(r["hb_w_tip_rms_over_h"] / r["w_tip_rms_over_h"] - 1) < 0.03, r
        assert abs(r["hb_frequency_hz"] / r["frequency_hz"] - 1) < 0.015, r
    for r in rows:
        assert r["floquet_growth_1_s"] <= 0.05, r
    if d == 1.0:  # the refinement decides at 29 m/s (H = 15 reads -0.234 1/s there, inside the band)
        at29 = [r for r in rows if r["speed_m_s"] == 29.0]
        assert at29 and all(r["floquet_harmonics"] > 15 for r in at29), at29


@pytest.mark.slow
def test_marched_orbit_at_29_m_s_is_stable_with_more_harmonics(model_068):
    """The marginal point of the wing check (d = 1.0, 29 m/s), solved directly at more harmonics (the reference
    of the refinement there): the orbit is stable, as the march says: at H = 20 and 25 the largest growth is
    -0.234 1/s (the same to 1e-6 1/s, converged; measured) with the orbit's rms unchanged to 1e-6.  Seeded at
    H = 15 it read a spurious ρ ≈ 1.006 ± 0.001i (+0.052 1/s, above the 0.05 1/s criterion) until the shifted
    copies of the trivial multiplier (μ = e^{∓iθ}, ``floquet._trivial_copies``) were recognised: now -0.2341 1/s
    there too (measured).  The test: stable at H = 15, 20 and 25 (growth < -0.1 1/s) and the growths within
    1e-3 1/s."""
    from wingstore.analysis.branches import wing_problem
    from wingstore.analysis.floquet import floquet_multipliers

    p = wing_problem(model_068, 1.0, True)
    run = seeding.march_wing(model_068, 1.0, [29.0], (3,), 20.0)[0]
    kind, _, T, _ = seeding.periodicity(run.tip_over_h, run.beta_deg, run.dt)
    assert kind == "periodic"
    growth = []
    for H in (15, 20, 25):
        hb, y, msg = seeding.seed_orbit(p, 29.0, run.final_state, T, H)
        assert y is not None, msg
        fr = floquet_multipliers(hb, y)
        growth.append(float(np.log(np.abs(fr.nontrivial())).max() * hb.omega(y) / (2 * np.pi)))
    assert max(growth) < -0.1 and np.ptp(growth) < 1e-3, growth


@pytest.mark.slow
def test_seeded_branch_of_100_points_takes_at_most_10_s():
    """The performance target: a seeded branch of 100 points at H = 15 (50 each way from the orbit the march
    finds at 27 m/s, y_s/c = 0.68, d = 0.5, with the Hopf-started branch as known, so the same-orbit checks are
    in the time) in ≤ 10 s of continuation, in a fresh process (numba's spinning threads after a march slow a
    process down)."""
    import subprocess
    import sys

    code = """
import time, numpy as np
from wingstore.config import ModelConfig
from wingstore.model import build_model
from wingstore.analysis.branches import wing_problem, onset, continue_branch
from wingstore.analysis import seeding
m = build_model(ModelConfig().with_store_span(0.68))
p = wing_problem(m, 0.5, True)
run = seeding.march_wing(m, 0.5, [27.0], (1,), 20.0)[0]
kind, _, T, _ = seeding.periodicity(run.tip_over_h, run.beta_deg, run.dt)
hb, y, msg = seeding.seed_orbit(p, 27.0, run.final_state, T, 15)
hopf = continue_branch(p, onset(p), 15, (12.0, 40.0), max_points=100)
seeding.continue_both_ways(hb, y, (12.0, 40.0), max_points=3)  # warm
t = time.perf_counter()
br = seeding.continue_both_ways(hb, y, (12.0, 40.0), max_points=51, known=[hopf])
print(len(br.points), time.perf_counter() - t)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    n, seconds = out.split()
    assert int(n) >= 90  # 101 unless the upper end leaves the range first (measured 95)
    assert float(seconds) <= 10.0, out


def test_cli_branches_has_the_seed_option():
    """``wingstore branches --seed`` is the command line's way to seeding (the run itself marches the wing, so
    it is exercised by the slow wing check through the library; here: the option exists and says what it
    does)."""
    from click.testing import CliRunner

    from wingstore.cli import cli

    r = CliRunner().invoke(cli, ["branches", "--help"])
    assert r.exit_code == 0 and "--seed / --no-seed" in r.output and "periodic attractor" in r.output
    assert "--refine-levels" in r.output  # the re-check's cap (test_stability_refinement.py)
    r = CliRunner().invoke(cli, ["branches", "--refine-levels", "11"])
    assert r.exit_code == 2 and "refine-levels" in r.output
