"""Transitions read from LCO branches (``wingstore.analysis.transitions``).

The default run holds the known-answer checks on synthetic branches (the fold and end detection, the
stability filled in between analysed points, Up by extrapolation); the comparison with the marched estimates
on the wing (continuation against a sweep at the full run's U/Uf step) is marked ``slow``.
"""

import math

import numpy as np
import pytest
import xarray as xr

from wingstore.analysis import transitions as tr


def _dataset(branches, folds=(), bifurcations=(), onset=20.0, speed_min=18.0):
    """A Dataset with the variables of ``lco_branches`` that the transitions read: ``branches`` is a list of
    (U, A, n_unstable, stop_reason); ``folds`` and ``bifurcations`` (branch, U, A)."""
    nb, npt = len(branches), max(len(b[0]) for b in branches)
    U = np.full((nb, npt), np.nan)
    A = np.full((nb, npt), np.nan)
    nu = np.full((nb, npt), -1)
    for k, (u, a, n, _) in enumerate(branches):
        U[k, : len(u)], A[k, : len(u)], nu[k, : len(u)] = u, a, n
    ds = xr.Dataset({
        "speed_m_s": (("branch", "point"), U), "w_tip_rms_over_h": (("branch", "point"), A),
        "n_unstable": (("branch", "point"), nu), "stable": (("branch", "point"), nu == 0),
        "n_points": ("branch", np.array([len(b[0]) for b in branches])),
        "stop_reason": ("branch", np.array([b[3] for b in branches], object)),
        "onset_speed_m_s": ((), onset)})
    for name, rows in (("fold", folds), ("bifurcation", bifurcations)):
        ds[f"{name}_branch"] = (name, np.array([r[0] for r in rows], int))
        ds[f"{name}_speed_m_s"] = (name, np.array([r[1] for r in rows], float))
        ds[f"{name}_w_tip_rms_over_h"] = (name, np.array([r[2] for r in rows], float))
    ds.attrs["speed_min_m_s"] = speed_min
    return ds


def _s_curve(every=1):
    """A branch with two folds (the freeplay jump's hysteresis): from the onset at 20 m/s small and stable up to
    a fold at 24 m/s (0.5 h), unstable back to a fold at 22 m/s (1.5 h), stable and large up to 30 m/s (8 h).
    Stability analysed at every ``every``-th point (the rest unknown, -1), the folds located exactly."""
    s = np.linspace(0.0, 1.0, 121)
    # piecewise: 0 -> 0.4 small stretch, 0.4 -> 0.6 back, 0.6 -> 1 large
    U = np.where(s < 0.4, 20 + 10 * s, np.where(s < 0.6, 24 - 10 * (s - 0.4), 22 + 20 * (s - 0.6)))
    A = np.where(s < 0.4, 0.05 + 1.125 * s, np.where(s < 0.6, 0.5 + 5 * (s - 0.4), 1.5 + 16.25 * (s - 0.6)))
    nu = np.where((s > 0.4) & (s < 0.6), 1, 0)
    known = np.arange(s.size) % every == 0
    nu = np.where(known, nu, -1)
    return _dataset([(U, A, nu, "left the speed range")], folds=[(0, 24.0, 0.5), (0, 22.0, 1.5)])


def test_a_switch_across_a_gap_between_stable_stretches_is_marched():
    """The lower record's branch loses stability going up (21 m/s: a Neimark–Sacker point) below the speed where
    the upper record's branch becomes stable going down (23 m/s).  Between them neither periodic orbit attracts, so
    the march is on another attractor (the wing's converged model at y_s/c = 0.68, d = 0.5: a small non-periodic
    motion up to 1.030 Uf, the small LCO unstable from 1.002 Uf, the large one stable from ~1.02 Uf).  The switch
    is where the march says — here a stub that stays small below 24 m/s — and not the small stretch's end; without
    a march it is the whole bracket from that end to the upper record.  Before, the bracket collapsed onto the
    stretch's end (21 m/s, "stability") and no march was asked."""
    U0 = np.linspace(18.0, 26.0, 81)
    U1 = np.linspace(22.0, 30.0, 81)
    ds = _dataset([(U0, np.full(U0.size, 0.3), np.where(U0 <= 21.0, 0, 2), "left the speed range"),
                   (U1, 5.0 + (U1 - 22.0), np.where(U1 >= 23.0, 0, 1), "left the speed range")])
    ds["marched_ic"] = ("marched", np.array(["IC1", "IC1"]))
    ds["marched_speed_m_s"] = ("marched", np.array([20.0, 25.0]))
    ds["marched_kind"] = ("marched", np.array(["periodic", "periodic"]))
    ds["marched_branch"] = ("marched", np.array([0, 1]))
    ds["marched_w_tip_rms_over_h"] = ("marched", np.array([0.3, 8.0]))
    ds["marched_hb_w_tip_rms_over_h"] = ("marched", np.array([0.3, 8.0]))
    asked = []

    def march(us):
        asked.extend(us)
        return np.where(np.asarray(us) < 24.0, 0.3, 8.0)

    j = tr.path_transitions(ds, 20.0, march=march, tol=0.002)["jump"]
    assert j.how == "bisection (march)" and j.low <= 24.0 <= j.high and j.high - j.low <= 0.002 * 20.0 + 1e-9, j
    assert min(asked) < 22.0 and max(asked) > 24.0  # the march was asked over the whole gap
    j = tr.path_transitions(ds, 20.0)["jump"]
    assert j.how == "between marched speeds" and 21.0 <= j.low <= 21.1 and j.high == 25.0, j


def _with_records(ds, speeds, branches, amplitudes):
    """``ds`` with I.C.1 marched records (periodic, on the given branches) as ``lco_branches(..., seed=True)``
    writes them."""
    n = len(speeds)
    ds["marched_ic"] = ("marched", np.array(["IC1"] * n))
    ds["marched_speed_m_s"] = ("marched", np.asarray(speeds, float))
    ds["marched_kind"] = ("marched", np.array(["periodic"] * n))
    ds["marched_branch"] = ("marched", np.asarray(branches, int))
    ds["marched_w_tip_rms_over_h"] = ("marched", np.asarray(amplitudes, float))
    ds["marched_hb_w_tip_rms_over_h"] = ("marched", np.asarray(amplitudes, float))
    return ds


@pytest.mark.parametrize("leaves", [24.0, 25.5])
def test_a_switch_past_a_fold_is_where_the_march_leaves(leaves):
    """The S-curve (small and stable up to its fold at 24 m/s, large and stable from 22 m/s), I.C.1 records at
    21 (small) and 27 m/s (large).  A march that leaves the small orbit at its fold (24 m/s) gives the fold; one
    that stays on a small motion past it (to 25.5 m/s: on the wing, the converged model at y_s/c = 0.68, d = 1.0,
    stays on a small non-periodic motion from the fold at 1.002 Uf to 1.030 Uf) gives where it leaves — within the
    bisection's tolerance either way (0.002 × 20 m/s)."""
    ds = _with_records(_s_curve(), [21.0, 27.0], [0, 0], [0.1, 4.0])
    j = tr.path_transitions(ds, 20.0, march=lambda us: np.where(np.asarray(us) < leaves, 0.5, 4.0))["jump"]
    assert j.how == "bisection (march)" and j.low - 1e-9 <= leaves <= j.high + 1e-9, j
    assert j.high - j.low <= 0.002 * 20.0 + 1e-9
    j = tr.path_transitions(ds, 20.0)["jump"]  # no march: the fold, as the branches say
    assert j.how == "fold" and j.value == pytest.approx(24.0), j


def test_a_switch_on_the_lower_branch_itself_is_where_it_crosses_large():
    """The lower record's branch rises through 1 h (at 20.5 m/s) well below the end of its stable stretch (24 m/s),
    the upper record lies on another branch, stable from 20 m/s (the paper model at y_s/c = 0.68, d = 2.0: the march
    through 1 h at 1.055 Uf on the 1.05 Uf record's branch, stable to ~1.09 Uf).  A march that follows the lower
    branch switches class where it crosses 1 h, not past the stretch's end."""
    U0 = np.linspace(18.0, 26.0, 81)
    U1 = np.linspace(19.0, 27.0, 81)
    ds = _dataset([(U0, 0.5 + (U0 - 18.0) / 5.0, np.where(U0 <= 24.0, 0, 2), "left the speed range"),
                   (U1, np.full(U1.size, 1.3), np.where(U1 >= 20.0, 0, 1), "left the speed range")])
    ds = _with_records(ds, [19.0, 25.0], [0, 1], [0.7, 1.3])
    march = lambda us: np.where(np.asarray(us) < 24.0, 0.5 + (np.asarray(us) - 18.0) / 5.0, 1.3)  # noqa: E731
    s = tr.march_path(ds, 20.0, march=march, tol=0.002)[1][0]
    assert s.how == "bisection (march)" and s.low - 1e-9 <= 20.5 <= s.high + 1e-9, s



def _two_attractors():
    """A small stable branch (0.5 h, 18-26 m/s) and a large one (4 h, 18-30 m/s), I.C.1 records at 20 m/s (small)
    and 25 m/s (large): the march decides the switch between them."""
    U = np.linspace(18.0, 30.0, 121)
    ds = _dataset([(U[U <= 26.0], np.full(int((U <= 26.0).sum()), 0.5), 0, "left the speed range"),
                   (U, np.full(U.size, 4.0), 0, "left the speed range")])
    return _with_records(ds, [20.0, 25.0], [0, 1], [0.5, 4.0])


def test_a_copy_of_the_round_off_check_scales_every_part_of_the_initial_condition():
    """``InitialCondition.scaled`` (the one definition of the round-off check's copies, used by the bisection's
    marches and the grid's re-marches): every displacement and angle times the factor, the name kept; the paper's
    I.C.1 times 1 + 1e-12 is its tip times exactly that (the arithmetic the copies did before)."""
    from wingstore.config import InitialCondition

    ic = InitialCondition(tip_over_h=0.2, beta_deg=1.5, q=(1e-3, -2e-3), store_betas_deg=(1.0, -0.5), name="x")
    c = ic.scaled(2.0)
    assert (c.tip_over_h, c.beta_deg, c.q, c.store_betas_deg, c.name) == (0.4, 3.0, (2e-3, -4e-3), (2.0, -1.0), "x")
    one = InitialCondition.paper(1)
    assert one.scaled(1 + 1e-12).tip_over_h == one.tip_over_h * (1 + 1e-12) != one.tip_over_h
    assert InitialCondition(tip_over_h=0.2).scaled(3.0).q is None


@pytest.mark.parametrize("hover", [False, True])
def test_a_round_off_sensitive_switch_is_given_the_interval_its_copies_span(hover):
    """The round-off check of a bisected switch (``copies``): perturbed copies of the march re-read the bracket's
    ends, the bisection's first round and the records.  Where the march reads small below 22 and large above 23 m/s
    and in between a side that the perturbation decides (an aperiodic motion hovering at 1 h, as the paper model's
    at y_s/c = 0.68, d = 1.5 between 1.10 and 1.15 Uf), the switch is known only to lie between the first-round
    speeds around that window (bisection from 20 to 25 m/s: 21.67 and 23.33 m/s), and the Transition says so, its
    value the bisection's own (inside the window); a clean switch (22.3 m/s, no reading perturbation-dependent)
    keeps its bracket."""
    asked = []

    def march(us, perturbation=None):
        u = np.asarray(us, float)
        e = np.zeros(u.size) if perturbation is None else np.asarray(perturbation, float)
        asked.append(perturbation is not None)
        if not hover:
            return np.where(u < 22.3, 0.5, 4.0)
        # inside [22, 23]: large or small by a pseudo-random function of the speed and the perturbation
        side = np.mod(10.0 * u + 0.37e12 * e, 2.0) < 1.0
        return np.where(u < 22.0, 0.5, np.where(u > 23.0, 4.0, np.where(side, 4.0, 0.5)))

    sw = tr.march_path(_two_attractors(), 20.0, march=march, tol=0.002, copies=4)[1][0]
    assert any(asked) and not all(asked)  # the bisection and one batch of copies
    plain = tr.march_path(_two_attractors(), 20.0, march=march, tol=0.002)[1][0]  # copies=0: the bisection alone
    if hover:
        assert sw.how == "bisection (march), round-off sensitive", sw
        assert sw.low == pytest.approx(20.0 + 5.0 * 2 / 6) and sw.high == pytest.approx(20.0 + 5.0 * 4 / 6), sw
        assert sw.value == plain.value and 22.0 <= sw.value <= 23.0  # the bisection's, unchanged by the check
    else:
        assert sw.how == "bisection (march)" and sw.low <= 22.3 <= sw.high, sw
        assert sw.high - sw.low <= 0.002 * 20.0 + 1e-9
    assert plain.how == "bisection (march)" and plain.high - plain.low <= 0.002 * 20.0 + 1e-9

@pytest.mark.parametrize("every", [1, 7])
def test_folds_end_the_stable_stretches(every):
    """The S-curve's large stable stretch ends at the lower fold (Up = 22 m/s, exactly: the fold is located) and
    the small one at the upper fold (the jump at 24 m/s), whether stability is known at every point or at every
    7th (the unknown points between analysed ones of the same status take it unless a fold lies between; those
    of the two brackets holding a fold stay unknown)."""
    ds = _s_curve(every)
    up = tr.up_from_branches(ds, 20.0)
    assert up.how == "fold" and up.value == pytest.approx(22.0, abs=1e-12) and up.uncertainty == 0
    j = tr.jump_from_branches(ds, 20.0)
    assert j.how == "fold" and j.value == pytest.approx(24.0, abs=1e-12)
    st = tr.point_stability(ds, 0)
    s = np.linspace(0.0, 1.0, 121)
    truth = np.where((s > 0.4) & (s < 0.6), 0, 1)
    assert ((st == truth) | (st == -1)).all()
    unknown = np.flatnonzero(st == -1)  # only in the brackets of analysed points holding a fold (48 and 72)
    assert all(min(abs(k - 48), abs(k - 72)) < every for k in unknown)
    assert unknown.size == (0 if every == 1 else 2 * (every - 1))


def test_unlocated_stability_loss_is_bracketed():
    """A small stable branch that loses stability (no fold, not located) between analysed points 10 apart
    (0.2 m/s): the jump is the bracket's middle and its uncertainty half the bracket; a large branch stable
    from 26 m/s to the range end (its lower end a stability change at the same resolution) gives Up there."""
    U1 = np.linspace(20.0, 25.0, 51)
    A1 = 0.1 + 0.1 * (U1 - 20)
    n1 = np.full(51, -1)
    n1[::10] = 0
    n1[40:] = np.where(np.arange(40, 51) % 10 == 0, 1, -1)
    n1[30] = 0  # 23 m/s stable, 24 m/s unstable: the change lies between
    U2 = np.linspace(25.0, 30.0, 51)
    A2 = 2 + (U2 - 25)
    n2 = np.where(np.arange(51) % 10 == 0, np.where(U2 < 25.9, 1, 0), -1)
    ds = _dataset([(U1, A1, n1, "left the speed range"), (U2, A2, n2, "left the speed range")])
    j = tr.jump_from_branches(ds, 20.0)
    assert j.how == "stability" and j.value == pytest.approx(23.5) and j.uncertainty == pytest.approx(0.5)
    up = tr.up_from_branches(ds, 20.0)
    assert up.how == "stability" and up.value == pytest.approx(25.5) and (up.low, up.high) == pytest.approx((25, 26))


def test_supercritical_branch_extrapolates_to_its_hopf_point():
    """A stable branch rising linearly from zero amplitude at 20 m/s (a supercritical Hopf point, d = 0): Up is
    the large part's chord extrapolated to A = 0 — 20 m/s exactly for a straight line, with no spread between
    chords — and the amplitude rises continuously from the onset: a "continuous rise", not a fold."""
    U = np.linspace(20.0, 30.0, 101)
    A = 2.0 * (U - 20.0)
    ds = _dataset([(U, A, np.zeros(101, int), "left the speed range")])
    up = tr.up_from_branches(ds, 20.0)
    assert up.how == "extrapolated" and up.value == pytest.approx(20.0, abs=1e-9) and up.uncertainty < 1e-9
    j = tr.jump_from_branches(ds, 20.0)
    assert j.how == "continuous rise" and j.value == pytest.approx(20.4)  # the last point below 1 h


def test_no_large_stable_lco_gives_none():
    """Only small LCOs: no Up and no jump, each saying why."""
    U = np.linspace(20.0, 30.0, 11)
    ds = _dataset([(U, 0.1 + 0.01 * U, np.zeros(11, int), "left the speed range")])
    assert tr.up_from_branches(ds, 20.0).value is None
    j = tr.jump_from_branches(ds, 20.0)
    assert j.value is None and "large" in j.how
    assert math.isnan(j.uncertainty)


@pytest.mark.slow
@pytest.mark.parametrize("gap", [0.0, 0.5, 1.0])
def test_continuation_agrees_with_the_march_within_a_grid_step(gap):
    """The paper model at y_s/c = 0.68: Up and the jump from the seeded branches (``path_transitions``, switches
    bisected by marching) against the marched rules (``lco.transition_speed``, ``lco.jump``) on I.C.1 records at
    the full run's U/Uf step (1/29, 10 s each) over 0.9-1.6 Uf.  The marched estimates are known to one grid step
    (docs/conventions.md: the sample on each side of the transition), so the two must agree within ±0.035 U/Uf.
    At d = 0 the LCO rises continuously from the Hopf point (Uf) and reaches 1 h only at ~1.06 Uf, so the marched
    rule takes every record that does not come to rest (``lco.branch_amplitude``); with the 1-h threshold of the
    gapped cases it returned the last grid speed below 1 h (1.038, from 10, 20, 40 and 80 s records alike),
    against the continuation's Hopf point, 1.000 (the paper's value).  (~1 minute on 2 cores per gap.)"""
    from wingstore.analysis.branches import lco_branches
    from wingstore.analysis.flutter import flutter_speed
    from wingstore.analysis.lco import branch_amplitude, jump, transition_speed
    from wingstore.config import ModelConfig
    from wingstore.model import build_model

    cfg = ModelConfig.preset("paper")
    model = build_model(cfg.with_store_span(0.68))
    uf = flutter_speed(model).speed
    ratios = 0.9 + np.arange(22) / 29
    a = np.asarray(tr.march_speeds(cfg, store_span=0.68, gap_ratio=gap)(ratios * uf))
    up_m, jump_m = transition_speed(ratios, a, large=branch_amplitude(gap)), jump(ratios, a)
    ds = lco_branches(model, gap, (0.9 * uf, 1.6 * uf), 4, starts=("engaged",), stability=False, max_points=80,
                      seed=True, seed_speeds=np.arange(0.9, 1.601, 0.05) * uf, seed_ics=(1,), seed_lyapunov=False)
    res = tr.path_transitions(ds, uf, march=tr.march_speeds(cfg, store_span=0.68, gap_ratio=gap))
    up = res["up"].scaled(1 / uf)
    assert up_m is not None and up.value is not None
    assert abs(up.value - up_m) <= 0.035, (up, up_m)
    if jump_m is not None:
        j = res["jump"].scaled(1 / uf)
        assert j.value is not None and jump_m[0] - 0.035 <= j.value <= jump_m[1] + 0.035, (j, jump_m)
