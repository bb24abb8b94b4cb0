"""Freeplay studies on an imported aircraft (docs/nastran.md, "Freeplay studies on an imported aircraft"): the BAH
wing with its tail (MSC Nastran's public example, tests/data/nastran_bah), a torsional spring with freeplay at the
wing root (R2 from grid 2 to grid 1: the root bay's twist) taken as half of that bay's torsional stiffness GJ/L, on
a reduced basis of its first two bending and first torsion modes (the body's plunge and pitch held: their
flight-mechanics root is unstable at every speed). The implicit-midpoint map of the aircraft, its harmonic-balance
branches with Floquet stability, the batched march, sweeps and basins, each against an independent computation:
the describing function, SciPy's DOP853 on the continuous equations, the project's reference time step."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from wingstore.config import ConfigError
from wingstore.nastran import studies
from wingstore.nastran.freeplay import spring_system
from wingstore.nastran.modal import import_nastran

BAH = Path(__file__).parent / "data" / "nastran_bah" / "modes_f06"
GJ_L = 70e9 / 2.6 * 2.52e-3 / 2.286  # [N m/rad]: G J / L of the root bay (CBAR 101, PBAR 201, MAT1 501)
SPRING = dict(grids=(2, 5, 1, 5), stiffness=0.5 * GJ_L)
MODES = [2, 3, 5]  # first bending, first torsion, second bending (the in-plane mode 4 has no aerodynamics)
GAP = 1e-3  # [rad]; piecewise linear: amplitudes scale with the gap
SPEED = 320.0  # [m/s]: between the spring-free onset (263.8 m/s) and the engaged flutter speed (~365 m/s)


@pytest.fixture(scope="module")
def bah():
    return import_nastran(BAH / "BAH_Plane.bdf", BAH / "BAH_Plane.f06")


@pytest.fixture(scope="module")
def sysm(bah):
    return spring_system(bah, modes=MODES, **SPRING)


def test_the_map_is_the_state_space_by_the_midpoint_rule(sysm):
    """The discrete system (spring removed from K, to be put back by its freeplay law) against the continuous
    state space of the same equations with the spring free (``timedomain.state_space``, another state order):
    the implicit midpoint maps each root λ to z = (1 + λΔt/2)/(1 − λΔt/2) exactly, so the spectra agree to
    round-off (1e-9 relative, measured 1e-13)."""
    from wingstore.nastran.timedomain import state_space

    dt = studies.time_step(sysm)
    f_max = np.sqrt(np.max(np.diag(sysm.K))) / (2 * np.pi)
    assert dt == pytest.approx(1 / (studies.STEPS_PER_PERIOD * f_max), rel=1e-12)
    K0 = sysm.K - sysm.stiffness * np.outer(sysm.a, sysm.a)
    lam = np.linalg.eigvals(state_space(sysm.M, K0, sysm.C, sysm.rfa, SPEED, sysm.rhoref).S)
    z = np.sort_complex((1 + 0.5 * dt * lam) / (1 - 0.5 * dt * lam))
    zd = np.sort_complex(studies.discrete_system(sysm, SPEED, dt).eigenvalues())
    assert np.abs(zd - z).max() < 1e-9


@pytest.fixture(scope="module")
def branch(sysm):
    from wingstore.analysis.branches import trace_branches

    out = {}
    for H in (1, 7):
        p = studies.aircraft_problem(sysm, GAP)
        brs, onsets = trace_branches(p, (250.0, 330.0), H, starts=("inside",), onset_range=(250.0, 330.0),
                                     stability=H > 1, stability_every=3, max_points=80)
        out[H] = (brs[0], onsets)
    return out


def test_harmonic_balance_at_one_harmonic_is_the_describing_function(sysm, branch):
    """At H = 1 the harmonic balance with the exact contact integrals is the describing function of the same
    law, so its orbit at 320 m/s must be the describing-function LCO of ``SpringSystem.lcos`` (the continuous
    state space of the same rational approximation): they differ by the map's O((ωΔt)²) (ωΔt = 0.054 here,
    (ωΔt)²/8 = 4e-4) and the bisection's tolerance (1e-4 in k_eq/k); bound 1e-3 in amplitude, measured 2e-5.
    The branch starts at the spring-free onset inside the gap (the linear flutter speed of the free system)."""
    br, onsets = branch[1]
    lcos = sysm.lcos(SPEED, GAP)
    assert len(lcos) == 1 and lcos[0]["stable"]
    o = br.hb.outputs(br.at_speed(SPEED))
    assert abs(o["x_max_over_gap"] / (lcos[0]["amplitude_m"] / GAP) - 1) < 1e-3
    # the inside onset: the spring-free system's flutter speed (continuous state space); the midpoint rule's map
    # z = (1 + λΔt/2)/(1 − λΔt/2) sends Re λ = 0 to |z| = 1 exactly, so the onset is the same speed (measured 1e-12)
    free = brentq(lambda v: sysm.growth(v, 0.0), 250.0, 280.0, xtol=1e-9)
    assert onsets["inside"].speed == pytest.approx(free, rel=1e-7)
    assert onsets["engaged"].speed is None  # no static load holds the spring on a gap edge


@pytest.fixture(scope="module")
def dop853(sysm):
    """SciPy's DOP853 on the continuous equations at 320 m/s from the spring deflected 3 gaps, 12 s, settled."""
    eta0 = sysm.a * (3 * GAP / float(sysm.a @ sysm.a))
    run = sysm.simulate(SPEED, GAP, eta0, 12.0)
    assert run.status == "ok"
    return eta0, studies.lco_record_metrics(run.spring / GAP, run.t[1] - run.t[0], 0.25)


def test_stable_branch_point_equals_the_dop853_march(branch, dop853):
    """At H = 7 the branch point at 320 m/s (Floquet: stable) against SciPy's DOP853 on the continuous equations
    (``SpringSystem.simulate``, rtol 1e-8), 12 s from the spring deflected 3 gaps: within 1 % in amplitude and
    frequency (the required accuracy; measured −3.6e-3 and −4.5e-4 against this 12 s record, which is still settling: 30 s give
    2.5682 δ, 3.10969 Hz, and the branch point is 2.5691 δ, 3.10894 Hz, +4e-4 / −2.4e-4: the map's O((ωΔt)²))."""
    br, _ = branch[7]
    o = br.hb.outputs(br.at_speed(SPEED))
    near = [p for p in br.points if p.floquet is not None and abs(br.hb.speed(p.y) - SPEED) < 10.0]
    assert near and all(p.floquet.max_growth() < 0.05 for p in near)
    m = dop853[1]
    assert m["kind"] == "periodic"
    assert abs(o["w_tip_peak_over_h"] / m["amplitude"] - 1) < 0.01
    assert abs(o["frequency_hz"] / m["frequency_hz"] - 1) < 0.01
    # and the one-harmonic amplitude is not the settled one to this precision: the harmonics matter here
    assert abs(branch[1][0].hb.outputs(branch[1][0].at_speed(SPEED))["x_max_over_gap"] / m["amplitude"] - 1) > 1e-3


def test_harmonic_balance_converges_at_second_order_in_the_time_step(sysm, dop853):
    """The branch point at 320 m/s (H = 3) with Δt, Δt/2, Δt/4: amplitude and frequency change by successive
    differences in the ratio 4 (the midpoint rule's second order; measured 3.97 and 4.0, as at H = 7 and 11), and the Richardson
    extrapolated frequency is DOP853's to 5e-4 (the 12 s record of the fixture, 3.11034 Hz, is not quite settled:
    30 s give 3.10969 Hz, and the extrapolation 3.10968 Hz; measured 2.1e-4 against the 12 s record)."""
    from wingstore.analysis.branches import trace_branches

    dt = studies.time_step(sysm)
    out = []
    for h in (dt, dt / 2, dt / 4):
        p = studies.aircraft_problem(sysm, GAP, dt=h)
        brs, _ = trace_branches(p, (250.0, 325.0), 3, starts=("inside",), onset_range=(250.0, 325.0),
                                stability=False, max_points=80)
        o = brs[0].hb.outputs(brs[0].at_speed(SPEED))
        out.append((o["w_tip_peak_over_h"], o["frequency_hz"]))
    A, f = np.array(out).T
    for v in (A, f):
        ratio = (v[0] - v[1]) / (v[1] - v[2])
        assert 3.5 < ratio < 4.5, ratio
    assert abs((f[2] + (f[2] - f[1]) / 3) / dop853[1]["frequency_hz"] - 1) < 5e-4


def test_batched_march_is_the_reference_midpoint_step(sysm):
    """The batched march (exact piecewise-linear solve of the step's spring equation) against the project's
    reference step (``wingstore.analysis.floquet.march``: MidpointStep, Newton to round-off) on the same map, two
    cases at two speeds at once over 600 steps through many contacts: 1e-9 of the amplitude (measured ~1e-13)."""
    from wingstore.analysis.floquet import march

    p = studies.aircraft_problem(sysm, GAP)
    dt = studies.time_step(sysm)
    eta0 = np.outer([3.0, -2.0], sysm.a * (GAP / float(sysm.a @ sysm.a)))
    run = studies.march_cases(sysm, [SPEED, 280.0], GAP, eta0, 600 * dt, dt=dt)
    for c, U in enumerate((SPEED, 280.0)):
        x0 = np.zeros(p.state_size)
        x0[p.displacement] = eta0[c]
        X = march(p, U, x0, run.spring.shape[1] - 1)
        ref = X[:, p.displacement] @ sysm.a
        assert np.abs(run.spring[c] - ref).max() < 1e-9 * np.abs(ref).max()


def test_march_against_dop853_and_its_time_step_convergence(sysm, dop853):
    """The batched march at 320 m/s from 3 gaps, 12 s, against DOP853 (as above): amplitude and frequency within
    1 % (the required accuracy; measured +3e-4, −2.4e-4), and halving Δt moves the amplitude by less than 1e-3 and toward the
    DOP853 value (the scheme's second order: +7e-5, −6e-5 with Δt/2)."""
    eta0, mr = dop853
    dt = studies.time_step(sysm)
    m = {}
    for h in (dt, dt / 2):
        r = studies.march_cases(sysm, SPEED, GAP, eta0, 12.0, dt=h)
        m[h] = studies.lco_record_metrics(r.spring[0] / GAP, h, 0.25)
        assert m[h]["kind"] == "periodic"
        assert abs(m[h]["amplitude"] / mr["amplitude"] - 1) < 0.01
        assert abs(m[h]["frequency_hz"] / mr["frequency_hz"] - 1) < 0.01
    assert abs(m[dt / 2]["amplitude"] / m[dt]["amplitude"] - 1) < 1e-3
    assert abs(m[dt / 2]["amplitude"] - mr["amplitude"]) < abs(m[dt]["amplitude"] - mr["amplitude"])


def test_sweep_over_speeds_and_gaps(sysm):
    """A sweep: below the spring-free onset (250 m/s) every case decays; at 320 m/s an LCO whose
    amplitude over the gap does not depend on the gap (the law is homogeneous of degree one in (x, δ): 1e-9,
    round-off) and equals the describing-function amplitude within 1 % (its harmonics); above the engaged
    flutter speed (400 m/s) it grows (0.1 1/s: not yet past the divergence bound of 1000 gaps in 12 s). Units and
    long names on every variable."""
    ds = studies.sweep(sysm, [250.0, SPEED, 400.0], [GAP, 2.5 * GAP], x0_over_gap=(3.0,), duration=12.0)
    st = ds["status"].values
    assert (st[0] == "decaying").all() and (st[1] == "periodic").all() and (st[2] == "growing").all()
    A = ds["amplitude_over_gap"].values[1, :, 0]
    assert abs(A[1] / A[0] - 1) < 1e-9
    assert abs(A[0] / (sysm.lcos(SPEED, GAP)[0]["amplitude_m"] / GAP) - 1) < 0.01
    for v in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs, v


def test_basins_of_the_two_most_participating_modes(sysm):
    """The basin map at 320 m/s: inside the gap the spring-free aircraft flutters, so every start but the rest
    point itself goes to the one stable LCO (the describing function has one at this speed), and the origin
    stays at rest exactly (25 s: the slowest start, one gap in mode 1, settles by then; at 12 s it still grows)."""
    ds = sysm.basins(SPEED, GAP, [0.0, 1.0, 4.0], duration=25.0)  # SpringSystem's method: studies.basins
    att = ds["attractor"].values
    assert att[0, 0] == -2 and ds["kind"].values[0, 0] == "rest"
    assert (att.ravel()[1:] == 0).all() and ds.sizes["attractor_index"] == 1
    assert list(ds.attrs["modes"]) == [1, 2]  # torsion, then second bending (|a| largest)
    assert float(ds["attractor_amplitude_over_gap"][0]) == pytest.approx(
        sysm.lcos(SPEED, GAP)[0]["amplitude_m"] / GAP, rel=0.01)


def test_bad_inputs_are_refused_before_any_work(sysm, bah):
    for call, msg in ((lambda: studies.aircraft_problem(sysm, 0.0), "gap: must be positive"),
                      (lambda: studies.discrete_system(sysm, -1.0, 1e-3), "speed: must be positive"),
                      (lambda: studies.sweep(sysm, [0.0], [GAP]), "speeds: every value must be positive"),
                      (lambda: studies.sweep(sysm, [SPEED], [-GAP]), "gaps: every value must be positive"),
                      (lambda: studies.basins(sysm, SPEED, GAP, [1.0], modes=(1, 1)), "modes: two distinct"),
                      (lambda: studies.branches_hb(sysm, GAP, (400.0, 300.0)), "speed_range: needs lo < hi"),
                      (lambda: spring_system(bah, spring=7, modes=MODES), "spring: CELAS 7 is not in the modal file"),
                      (lambda: spring_system(bah, modes=[2, 2], **SPRING), "modes: distinct indices")):
        with pytest.raises(ConfigError, match=msg):
            call()


def test_clearance_degenerate_is_the_deterministic_march_bit_for_bit(sysm):
    """A point-mass gap at one speed: every sample is the sweep's march of that case, bit for bit, P is 0 or 1 on
    either side of its amplitude, and the allowable freeplay is the gap at which that amplitude meets the limit
    (homogeneity: limit / (amplitude over the gap), to round-off)."""
    ref = studies.sweep(sysm, [SPEED], [GAP], x0_over_gap=(5.0,), duration=12.0)
    A = float(ref["amplitude_over_gap"].values[0, 0, 0])
    for limit, p in ((0.9 * A * GAP, 1.0), (1.1 * A * GAP, 0.0)):
        ds = studies.clearance(sysm, GAP, limit, speeds=[SPEED], samples=8, sampler="random", x0_over_gap=5.0,
                               duration=12.0)
        assert np.all(ds["amplitude_over_gap"].values == A)
        assert float(ds["probability"][0]) == p
        assert float(ds["allowable_gap_value_m"][0]) == pytest.approx(limit / A, rel=1e-12)


def test_clearance_with_the_gap_and_the_speed_uncertain(sysm):
    """Gap and speed drawn together (Latin hypercube): the estimate lies in its 95 % interval, every sample's
    exceedance is its amplitude against the limit, and at the allowable gap the empirical probability (the samples'
    critical gaps below it) is below p*, just above it not (``clearance.stats.crossing``'s definition)."""
    from wingstore.clearance.spec import Distribution

    gap = Distribution(name="uniform", params=(("low", 0.5 * GAP), ("high", 2.0 * GAP)))
    speed = Distribution(name="uniform", params=(("low", 280.0), ("high", 340.0)))
    ds = studies.clearance(sysm, gap, 3e-3, speed=speed, samples=8, sampler="lhs", p_star=0.25, duration=8.0)
    p, lo, hi = (float(ds[k][0]) for k in ("probability", "probability_ci_low", "probability_ci_high"))
    hit = ds["amplitude_m"].values[0] > 3e-3
    assert p == hit.mean() and lo <= p <= hi and 0 < p < 1
    g_star = float(ds["allowable_gap_value_m"][0])
    assert np.isfinite(g_star)
    crit = ds["critical_gap_m"].values[0]
    assert np.mean(crit < g_star) < 0.25 <= np.mean(crit < np.nextafter(g_star, np.inf) * (1 + 1e-12))


def test_branches_dataset_with_seeds_from_the_batched_march(sysm):
    """``branches_hb``: the Hopf-started branch (spring-free onset, H = 3) in the aircraft's names and units, every
    point stable (Floquet), and the marched attractors at 280 and 300 m/s (seeds from 3 gaps) found on that
    branch, not continued again: their march amplitude is that branch's orbit (the seeding's own 2 % match)."""
    ds = studies.branches_hb(sysm, GAP, (255.0, 305.0), 3, seed_speeds=[280.0, 300.0], seed_x0=(3.0,),
                             seed_duration=25.0)
    assert ds.sizes["branch"] == 1 and str(ds["branch_start"].values[0]) == "inside"
    n = int(ds["n_points"][0])
    assert n > 5 and bool(ds["stable"].values[0, :n].all())
    assert "spring_rms_over_gap" in ds and not any(k.startswith(("beta_", "w_tip")) for k in ds.data_vars)
    assert ds["spring_rms_over_gap"].attrs["long_name"].startswith("spring deflection")
    # the engaged flutter speed: zero growth of the continuous state space with the spring engaged
    uf = brentq(lambda v: sysm.growth(v, 1.0), 300.0, 400.0, xtol=1e-9)
    assert float(ds["flutter_speed_m_s"]) == pytest.approx(uf, rel=1e-6) and uf > 305.0
    assert list(ds["marched_kind"].values) == ["periodic", "periodic"]
    assert list(ds["marched_branch"].values) == [0, 0] and not ds["marched_seeded"].values.any()


@pytest.mark.slow
def test_all_elastic_modes_branch_and_march_against_dop853(bah):
    """The seven elastic modes (2, 3, 5-9; Δt = 0.78 ms for the 32 Hz mode) at 280 m/s: the H = 7 branch point
    (Floquet stable) and the batched march against DOP853 settled from 3 δ over 20 s, within 1 % in amplitude and
    frequency (measured: branch −0.26 %, −0.02 %; march +0.02 %, −0.01 %); the describing function is 4 % above
    them here (2.384 δ against 2.296 δ: the harmonics it leaves out). ~45 s."""
    from wingstore.analysis.branches import trace_branches

    sysm = spring_system(bah, modes=[2, 3, 5, 6, 7, 8, 9], **SPRING)
    U = 280.0
    eta0 = sysm.a * (3 * GAP / float(sysm.a @ sysm.a))
    ref = sysm.simulate(U, GAP, eta0, 20.0)
    mr = studies.lco_record_metrics(ref.spring / GAP, ref.t[1] - ref.t[0], 0.25)
    run = studies.march_cases(sysm, U, GAP, eta0, 20.0)
    m = studies.lco_record_metrics(run.spring[0] / GAP, run.dt, 0.25)
    brs, _ = trace_branches(studies.aircraft_problem(sysm, GAP), (200.0, 300.0), 7, starts=("inside",),
                            onset_range=(200.0, 300.0), stability_every=3, max_points=120)
    br = brs[0]
    o = br.hb.outputs(br.at_speed(U))
    near = [p for p in br.points if p.floquet is not None and abs(br.hb.speed(p.y) - U) < 10.0]
    assert near and all(p.floquet.max_growth() < 0.05 for p in near)
    for got in ((o["w_tip_peak_over_h"], o["frequency_hz"]), (m["amplitude"], m["frequency_hz"])):
        assert abs(got[0] / mr["amplitude"] - 1) < 0.01 and abs(got[1] / mr["frequency_hz"] - 1) < 0.01
    assert abs(sysm.lcos(U, GAP)[0]["amplitude_m"] / GAP / mr["amplitude"] - 1) > 0.02
