"""An isola of a typical section found from the march (``wingstore.analysis.seeding``).

A closed branch of limit cycles that no onset reaches: the section of ``test_branches`` (quasi-steady lift, the
same scheme) with a small static imbalance (x_α = 0.05), 3 % structural damping and a pitch spring that is stiff at
small and at large amplitude with a soft band between: stiffness k_α within ±δ₁ (δ₁ = 1°), none between δ₁ and
δ₂ = 5δ₁, k_α again beyond (k_α α, a freeplay spring of -k_α with gap δ₁ and one of +k_α with gap δ₂; a collar that
slips and then bottoms).  Why a closed branch: the describing-function stiffness k_eq(A) is k_α for A ≤ δ₁, falls
to 0.251 k_α at A = 5.1 δ₁ and rises back to k_α as A → ∞; the linear section flutters only for a pitch stiffness
below 0.301 k_α and then only in a speed window (the lift's pitch stiffness, ∝ U², carries the pitch mode through
the plunge mode and out again: 20.3–83.9 m/s at 0.25 k_α), so the set {(U, A): k_eq(A) inside the flutter
boundary} is bounded in U and A, and its edge, where the orbits lie, is a closed curve.  The rest state (α = 0,
stiffness k_α) is stable at every speed: no Hopf point, so no onset-started branch, exists.  Each test's docstring
gives the reason of its tolerance.
"""

import math

import numpy as np
import pytest

from test_branches import GAP, SECTION, _growth, _section_matrices, integrate_section, section_metrics, section_problem
from test_branches_seeded import _marched
from wingstore.analysis import seeding
from wingstore.analysis.branches import onset, rest_point, trace_branches
from wingstore.analysis.floquet import orbit_states

P = dict(SECTION, xa=0.05, zeta=0.03)
KA = _section_matrices(10.0, P)[3]
#: k_α within ±δ₁, none to ±5δ₁, k_α beyond: k_α α - k_α fp(α; δ₁) + k_α fp(α; 5δ₁) with the freeplay law fp
LAW = dict(k_lin=KA, k_gap=-KA, p=P, more=((KA, 5 * GAP),))
H = 10
RANGE = (5.0, 150.0)


@pytest.fixture(scope="module")
def isola():
    """The section, the onset-started branches over 5–150 m/s from every rest state (onsets searched over
    0.5–400 m/s), the march at 40 m/s from α(0) = 5.5δ₁ for 6 s (16 periods; the orbit attracts at -1.4 1/s, so
    the transient is down to e^-8) and the seeded branches at H = 10 with those onset branches as known."""
    p = section_problem(**LAW)
    hopf, onsets = trace_branches(p, RANGE, H, starts=("engaged", "inside", "mixed"), onset_range=(0.5, 400.0),
                                  stability=False)
    run = _marched(40.0, 5.5 * GAP, 6.0, **LAW)
    new, orbits, bands = seeding.seeded_branches(p, [run], H, RANGE, known=hopf, stability=True,
                                                 stability_every=10, max_points=300)
    return p, hopf, onsets, orbits, bands, new


def _orbit(br, U, upper):
    """The orbit of ``br`` at ``U`` on its upper (larger α) or lower part."""
    A = np.array([br.hb.tip_rms(q.y) for q in br.points])
    S = br.speeds
    seg = np.flatnonzero((S[:-1] - U) * (S[1:] - U) <= 0)
    assert seg.size == 2, (U, seg)  # a closed curve crosses each speed of its window twice
    j = int(seg[np.argmax(A[seg])] if upper else seg[np.argmin(A[seg])])
    return br.solve(br.at_speed(U, j), U)


def _integrate_from(br, y, U, scale, periods):
    """Event-located integration from the orbit y's state at phase 0 times ``scale``; the orbit's outputs and
    the record."""
    out = br.hb.outputs(y)
    x0 = orbit_states(br.hb, y, [0.0])[0] * scale
    T = 1 / out["frequency_hz"]
    t, yy = integrate_section(U, [x0[2], x0[3], x0[0], x0[1]], periods * T, **LAW)
    return out, T, t, yy


def test_isola_is_found_from_the_march_and_closes(isola):
    """The march at 40 m/s settles on a periodic orbit; seeded and continued (H = 10), the continuation comes
    back to the seed (stop reason ``closed``) with two folds and nothing known to join: a closed curve between
    its folds, strictly inside the speed range (it does not leave it), its amplitude bounded away from zero
    (β rms ≥ 2δ₁ everywhere: it passes no rest state).  The folds must lie within 10 % of the describing
    function's window at the smallest k_eq (20.3 and 83.9 m/s, the H = 1 truncation of the same balance: its
    error is the harmonics' share of the slipping spring's force, a few %); measured 18.94 and 86.11 m/s
    (−6.7 %, +2.6 %; at H = 8: 18.89 and 86.16).  The marched orbit is stable by Hill's method."""
    p, hopf, onsets, orbits, bands, new = isola
    assert [o.kind for o in orbits] == ["periodic"] and bands == []
    assert orbits[0].seeded and orbits[0].floquet_growth < 0
    assert len(new) == 1
    br = new[0]
    assert br.stop_reason == "closed", br.stop_reason
    assert len(br.folds) == 2
    lo, hi = sorted(br.hb.speed(f.y) for f in br.folds)
    assert RANGE[0] + 5 < br.speeds.min() and br.speeds.max() < RANGE[1] - 5
    assert abs(br.speeds.min() - lo) < 0.1 and abs(br.speeds.max() - hi) < 0.1
    assert abs(lo / 20.3 - 1) < 0.1 and abs(hi / 83.9 - 1) < 0.1, (lo, hi)
    beta = np.array([br.hb.outputs(q.y)["beta_rms_deg"] for q in br.points])
    assert beta.min() > 2 * math.degrees(GAP), beta.min()


@pytest.mark.parametrize("U", [25.0, 75.0])
def test_isola_upper_part_matches_event_located_integration(isola, U):
    """The isola's upper part at 25 and 75 m/s is stable by Hill's method, and the event-located integration of
    the continuous section started 0.5 % off it must stay on it: after 15 periods, α rms and frequency over the
    next 5 within 1 %, cycle peaks constant to 1e-3 (``test_branches``'s criterion: the map's O((ωΔt)²) ≈ 1e-4,
    the truncation at H = 10 and the transient, e^(-1.07·6) of 0.5 % at the slowest).  Measured: growth -1.07
    and -2.63 1/s, α rms 2.0e-4 and 1.4e-4 off, frequency ≤ 5.1e-6, peaks constant to 3.2e-6."""
    br = isola[-1][0]
    y = _orbit(br, U, upper=True)
    assert _growth(br.hb, y) < 0
    out, T, t, yy = _integrate_from(br, y, U, 1.005, 20)
    a_rms, f, cv = section_metrics(t, yy, 15 * T)
    assert abs(math.degrees(a_rms) / out["beta_rms_deg"] - 1) < 0.01
    assert abs(f / out["frequency_hz"] - 1) < 0.01
    assert cv < 1e-3


def test_isola_lower_part_separates_rest_from_the_upper_part(isola):
    """The lower part at 50 m/s is unstable (Hill's method: growth > 0) and is the basin boundary the
    integration shows: started 3 % inside it the section falls into the stiff linear zone and stays there
    (|α| < 0.1 δ₁ over the last 5 periods of 15 and shrinking: within ±δ₁ the section is linear with every
    eigenvalue in the left half-plane, ``test_no_onset_reaches_the_isola``, so it comes to rest), 3 % outside it
    settles on the upper orbit (α rms and frequency over the last 5 of 20 periods within 1 % of the balance's
    upper orbit, the criterion above).  Measured: growth +5.5 1/s; 0.021 δ₁ left over the last 5 periods
    (7.5e-4 δ₁ at the end), upper orbit matched to 8.6e-5 in α rms and 2.7e-6 in frequency."""
    br = isola[-1][0]
    U = 50.0
    y = _orbit(br, U, upper=False)
    assert _growth(br.hb, y) > 0
    _, T, t, yy = _integrate_from(br, y, U, 0.97, 15)
    tail = np.abs(yy[1][t > 10 * T])
    assert tail.max() < 0.1 * GAP and tail[-200:].max() < 0.5 * tail.max(), tail.max() / GAP
    up = br.hb.outputs(_orbit(br, U, upper=True))
    _, T, t, yy = _integrate_from(br, y, U, 1.03, 20)
    a_rms, f, cv = section_metrics(t, yy, 15 * T)
    assert abs(math.degrees(a_rms) / up["beta_rms_deg"] - 1) < 0.01
    assert abs(f / up["frequency_hz"] - 1) < 0.01


def test_no_onset_reaches_the_isola(isola):
    """No onset-started continuation reaches the isola because there is none: the only rest state is α = 0
    (``rest_point`` finds no other combination of spring sides at 5–400 m/s) and it has no Hopf point at any
    speed — ``onset`` over 0.5–400 m/s finds none for any start and ``trace_branches`` returns no branch; and,
    independently of the map's onset search, the continuous section's linear system about α = 0 (pitch
    stiffness k_α, every spring inside its gap) has all eigenvalues in the left half-plane on a 0.25 m/s grid
    over 0.5–400 m/s (measured max Re λ = -0.406 1/s; the quasi-steady lift only adds damping beyond)."""
    p, hopf, onsets, *_ = isola
    assert hopf == []
    assert onsets and all(o.speed is None for o in onsets.values()), onsets
    for about in ("inside", "engaged"):
        assert onset(p, about, (0.5, 400.0)).speed is None
    sides = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0)]
    for U in (5.0, 40.0, 150.0, 400.0):
        assert all(rest_point(p, U, s) is None for s in sides), U
        assert np.abs(rest_point(p, U, (0, 0))).max() == 0
    worst = -np.inf
    for U in np.arange(0.5, 400.0, 0.25):
        M, C, K, _ = _section_matrices(U, P)
        K = K + np.diag([0.0, KA])
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        worst = max(worst, float(np.linalg.eigvals(A).real.max()))
    assert worst < 0, worst
