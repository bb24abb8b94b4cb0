"""LCO branches and their stability (``wingstore.analysis.branches``, ``wingstore.analysis.floquet``).

Each test's docstring gives the reason of its tolerance.  The default run (~1 min on 2 cores) holds the
exactness checks of the formulation and the typical-section comparison with an event-located
integration; the comparisons with long marches of the wing/store and the timing are marked ``slow``.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wingstore.analysis.branches import (
    GROWTH_TOL, Branch, BranchProblem, GapSpring, HarmonicBalance, LinearSystem, branches_dataset, branches_to_dict,
    continue_branch, lco_branches, onset, trace_branches, wing_problem,
)
from wingstore.analysis.branches.stability import MARGINAL_BAND
from wingstore.analysis.floquet import floquet_multipliers, march, orbit_states, resize
from wingstore.analysis.flutter import flutter_speed

# --------------------------------------------------------------------------------------------- helpers


def _solve_at(branch: Branch, speed: float, harmonics: int, y=None):
    """The orbit of ``branch``'s problem at ``speed`` with ``harmonics``, from the branch's solution ``y``."""
    hb = HarmonicBalance(branch.hb.problem, harmonics, branch.hb.omega_ref, branch.hb.speed_ref)
    other = Branch(hb=hb, start=branch.start, points=[], folds=[], stop_reason="", weights=branch.weights)
    return hb, other.solve(resize(branch.hb, y, hb), speed)


def _orbit_on(branch: Branch, speed: float, first: int = 0, last: int = 10**9, amp=(0.0, np.inf)):
    """The orbit at ``speed`` on the first segment of the branch between points ``first`` and ``last``
    whose w_tip rms / h lies in ``amp``."""
    U = branch.speeds
    A = np.array([branch.hb.tip_rms(p.y) for p in branch.points])
    seg = np.flatnonzero((U[:-1] - speed) * (U[1:] - speed) <= 0)
    seg = seg[(seg >= first) & (seg < last) & (A[seg] >= amp[0]) & (A[seg + 1] <= amp[1])]
    assert seg.size, f"no branch segment through {speed} m/s in points {first}..{last}, amplitude {amp}"
    y = branch.at_speed(speed, int(seg[0]))
    assert y is not None
    return y


def _growth(hb: HarmonicBalance, y) -> float:
    """Largest non-trivial Floquet growth ln|ρ|/T [1/s] of the orbit y."""
    fr = floquet_multipliers(hb, y)
    return float(np.log(np.abs(fr.nontrivial())).max() * hb.omega(y) / (2 * np.pi))


# ---- a 2-DOF typical section with freeplay in pitch, quasi-steady aerodynamics
#
# Plunge h (down), pitch α (nose up) about the elastic axis a·b aft of mid-chord; lift L = 2πρU²b α_eff
# with α_eff = α + ḣ/U + (½ - a) b α̇/U at the quarter chord, (½ + a) b ahead of the axis.  With a = -0.6
# the axis lies ahead of the aerodynamic centre: inside the gap the pitch keeps the aerodynamic stiffness
# (no divergence), the textbook freeplay problem.  Marched by the same trapezoidal/midpoint scheme as the
# wing (L1, L0, S) with Δt = 1/2000 s (≥ 400 steps per period of any mode): the map's orbits differ from
# the continuous ones by O((ωΔt)²) ≈ 1e-4.

SECTION = dict(b=0.15, rho=1.225, m=20.0, xa=0.2, ra2=0.25, fh=2.0, fa=5.0, a=-0.6, zeta=0.01)
GAP = math.radians(1.0)
DT = 1.0 / 2000


def _section_matrices(U, p=SECTION):
    b, m = p["b"], p["m"]
    Sa, Ia = m * p["xa"] * b, m * p["ra2"] * b * b
    kh, ka = m * (2 * np.pi * p["fh"]) ** 2, Ia * (2 * np.pi * p["fa"]) ** 2
    M = np.array([[m, Sa], [Sa, Ia]])
    K = np.diag([kh, 0.0])  # the pitch spring acts through the freeplay law
    C = np.diag([2 * p["zeta"] * math.sqrt(kh * m), 2 * p["zeta"] * math.sqrt(ka * Ia)])
    q = 2 * np.pi * p["rho"] * U * U * b
    Bv = np.array([-1.0, (0.5 + p["a"]) * b])  # generalised force of the lift
    K = K - np.outer(Bv, [0.0, q])
    C = C - np.outer(Bv, [q / U, q * (0.5 - p["a"]) * b / U])
    return M, C, K, ka


def section_problem(gap=GAP, k_lin=0.0, k_gap=None, p=SECTION, more=()) -> BranchProblem:
    """The section; ``k_lin`` adds a linear pitch stiffness, ``k_gap`` replaces the freeplay spring's (default
    k_α; a negative one with ``k_lin = k_α`` makes a spring that slips beyond ±δ); ``p`` the section's
    parameters; ``more``: further freeplay springs in pitch, ((stiffness, gap), …)."""
    def system_at(U):
        M, C, K, _ = _section_matrices(U, p)
        K = K + np.diag([0.0, k_lin])
        v, d = slice(0, 2), slice(2, 4)
        L1, L0 = np.zeros((4, 4)), np.zeros((4, 4))
        L1[v, v], L1[v, d] = M + 0.5 * DT * C, 0.5 * DT * K
        L0[v, v], L0[v, d] = M - 0.5 * DT * C, -0.5 * DT * K
        L1[d, d], L1[d, v] = np.eye(2), -0.5 * DT * np.eye(2)
        L0[d, d], L0[d, v] = np.eye(2), 0.5 * DT * np.eye(2)
        S = np.zeros((4, 2))
        S[v] = DT * np.eye(2)
        return LinearSystem(speed=U, dt=DT, L1=L1, L0=L0, S=S)

    ka = _section_matrices(10.0, p)[3]
    return BranchProblem(n_dof=2, state_size=4, displacement=np.array([2, 3]), system_at=system_at,
                         spring=GapSpring(stiffness=ka if k_gap is None else k_gap, vector=np.array([0.0, 1.0]),
                                          gap=gap),
                         other_springs=tuple(GapSpring(stiffness=k, vector=np.array([0.0, 1.0]), gap=g)
                                             for k, g in more),
                         tip=np.array([1.0, 0.0]), beta_index=1, length=p["b"],
                         dof_scale=np.array([1.0 / p["b"], 1.0]))


def integrate_section(U, y0, t_end, gap=GAP, k_lin=0.0, k_gap=None, p=SECTION, more=()):
    """The continuous section by solve_ivp (DOP853, rtol 1e-10), each linear piece ended exactly at the
    events α = ±δ (of every spring); sampled every 0.2 ms from the dense output (``k_lin``, ``k_gap``, ``p``,
    ``more``: as ``section_problem``)."""
    M, C, K, ka = _section_matrices(U, p)
    K = K + np.diag([0.0, k_lin])
    laws = tuple((float(k), float(g)) for k, g in ((ka if k_gap is None else k_gap, gap),) + tuple(more))
    Mi = np.linalg.inv(M)
    # y' = A y + Mi (0, -f_spring): the linear part as one matrix, the springs' pitch moment on Python floats
    # (the right-hand side is the integration's cost: ~10^5 calls per record)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    col = np.concatenate([np.zeros(2), Mi[:, 1]])

    def rhs(t, y):
        a = float(y[1])
        s = 0.0
        for k, g in laws:
            s += k * (a - min(max(a, -g), g))
        return A @ y - s * col

    events = []
    for lev in [s * g for _, g in laws for s in (1, -1)]:
        ev = (lambda lev: lambda t, y: y[1] - lev)(lev)
        ev.terminal = True
        events.append(ev)
    t, y, ts, ys, dt_out = 0.0, np.array(y0, float), [], [], 2e-4
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=1e-10, atol=1e-14, events=events,
                        dense_output=True)
        tg = np.arange(math.ceil(t / dt_out) * dt_out, sol.t[-1], dt_out)
        if tg.size:
            ts.append(tg)
            ys.append(sol.sol(tg))
        if sol.status != 1:
            break
        te = min(e[0] for e in sol.t_events if len(e))
        y = sol.sol(te)
        y = y + 1e-12 * rhs(te, y)  # off the switching surface, along the motion
        t = te + 1e-12
    return np.concatenate(ts), np.concatenate(ys, axis=1)


def section_metrics(t, y, t_from):
    """α rms over whole periods after ``t_from`` (upward mean crossings), the frequency, and the
    coefficient of variation of the cycle peaks (0 on an LCO, > 0 on a torus)."""
    sel = t >= t_from
    tt, aa = t[sel], y[1][sel]
    m = aa.mean()
    up = np.flatnonzero((aa[:-1] < m) & (aa[1:] >= m))
    tc = tt[up] + (m - aa[up]) * (tt[up + 1] - tt[up]) / (aa[up + 1] - aa[up])
    seg = aa[up[0]: up[-1] + 1]
    peaks = np.array([aa[i:j].max() for i, j in zip(up[:-1], up[1:])])
    return float(np.sqrt(np.mean(seg * seg))), float(1.0 / np.diff(tc).mean()), float(peaks.std() / peaks.mean())


@pytest.fixture(scope="module")
def section_branch():
    p = section_problem()
    branches, onsets = trace_branches(p, (5.0, 30.0), 15, starts=("inside",), max_points=200,
                                      onset_range=(0.5, 200.0))
    return branches_dataset(p, branches, onsets), branches[0]


@pytest.fixture(scope="module")
def vk_branch_d0(model_068):
    """The von Kármán branch at y_s/c = 0.68, d = 0 (H = 15, from the onset to 34 m/s: 50 points, at most 120),
    continued once for the tests that read it (the continuation does not look ahead: its first 30 points are
    those of a 30-point run, bit for bit)."""
    p = wing_problem(model_068, 0.0, True)
    return p, continue_branch(p, onset(p), 15, (18.0, 34.0), max_points=120)


# --------------------------------------------------------------------------------------------- the formulation


def test_linear_system_branch_is_the_flutter_onset(model_068):
    """With the nonlinear forces switched off (linear spring: d = 0, no von Kármán term) the harmonic
    balance has solutions only at the flutter speed: the branch is the vertical line U = Uf of linear
    oscillations, and every point of it must give the flutter speed and frequency of
    ``flutter.flutter_speed`` (root-finding on the eigenvalues of Φ, an independent computation).  Required
    0.1 %; measured 1e-9 (both solve |z| = 1 of the same discrete system; flutter_speed's Brent
    tolerance is 1e-5 m/s)."""
    uf = flutter_speed(model_068)
    ds = lco_branches(model_068, 0.0, plate_nonlinearity=False, harmonics=5, max_points=8, stability=False)
    assert abs(float(ds.onset_speed_m_s) / uf.speed - 1) < 1e-3
    assert abs(float(ds.onset_frequency_hz) / uf.frequency_hz - 1) < 1e-3
    n = int(ds.n_points[0])
    U, f, A = ds.speed_m_s.values[0, :n], ds.frequency_hz.values[0, :n], ds.w_tip_rms_over_h.values[0, :n]
    assert n == 8 and A[-1] > 10 * A[0] > 0  # a real family of growing amplitude
    assert np.abs(U / uf.speed - 1).max() < 1e-3
    assert np.abs(f / uf.frequency_hz - 1).max() < 1e-3
    assert abs(float(ds.flutter_speed_m_s) - uf.speed) < 1e-9


@pytest.mark.parametrize("H, gap, seed", [(4, 0.4, 1), (8, 0.25, 2), (15, 0.6, 3), (6, 5.0, 4), (6, 0.0, 5)])
def test_contact_integrals_match_quadrature(H, gap, seed):
    """The freeplay's contact sets (``branches.contact``, compiled): χ^±_p = (1/2π) ∫_{x ≷ ±δ} e^{-ipψ} dψ of a
    random trigonometric polynomial x of degree H, against the midpoint rule on n = 2^18 points of the indicator
    (an independent quadrature written here) — cases with up to four contact intervals per edge, none (δ beyond
    the orbit: χ = 0) and δ = 0 (the two sets complementary).  The midpoint rule errs by at most half a cell per
    crossing, (π/n)/(2π) = 1/(2n) each; tolerance twice that bound.  x_min, x_max: the extremes refined by Newton,
    against the fine grid's, which lie inside them by at most its sampling error (Δψ)² max|x''|/8 ≤ (Δψ)² Σ k²|w_k|/8
    (1e-9 … 1.8e-8 here; measured 1e-12 … 1e-9)."""
    from wingstore.analysis.branches.contact import _contact

    rng = np.random.default_rng(seed)
    s = (rng.normal(size=H + 1) + 1j * rng.normal(size=H + 1)) / np.arange(1, H + 2)
    s[0] = 0.2 * s[0].real
    chp, chm, x_min, x_max = _contact(s, gap, max(256, 16 * (H + 1)), extremes=True)
    n = 2**18
    X = np.zeros(n // 2 + 1, complex)
    X[: H + 1] = n * s * np.exp(1j * np.pi * np.arange(H + 1) / n)  # samples at the midpoints 2π(j + ½)/n
    x = np.fft.irfft(X, n=n)
    z = np.exp(-2j * np.pi * (np.arange(n) + 0.5) / n)
    for chi, inside in ((chp, x > gap), (chm, x < -gap)):
        crossings = np.count_nonzero(inside != np.roll(inside, 1))
        zi, power, ref = z[inside], np.ones(np.count_nonzero(inside), complex), np.zeros(2 * H + 1, complex)
        for q in range(2 * H + 1):  # p = q ≥ 0; χ_{-p} = conj(χ_p) (a real indicator)
            ref[q] = power.sum() / n
            power *= zi
        assert np.abs(chi[2 * H:] - ref).max() <= max(crossings, 1) / n
        assert np.abs(chi[: 2 * H + 1] - ref[::-1].conj()).max() <= max(crossings, 1) / n
    sampling = (2 * np.pi / n) ** 2 * np.sum(np.arange(H + 1) ** 2 * np.abs(np.r_[s[0].real, 2 * s[1:]])) / 8
    assert -1e-12 <= x_max - x.max() <= sampling and -1e-12 <= x.min() - x_min <= sampling
    if gap == 0.0:
        assert abs(chp[2 * H] + chm[2 * H] - 1) < 1e-12  # the two sets cover the period
    if gap > np.abs(x).max():
        assert not chp.any() and not chm.any()


def test_freeplay_branch_is_homogeneous_in_the_gap(model_068):
    """Freeplay alone (no von Kármán term) is homogeneous of degree one in (ξ, δ): amplitude/δ along the
    branch must not depend on δ.  The continuation works in unknowns scaled by δ, so independent
    continuations for d = 0.5, 0.7 and 1.5 (ratios that are not powers of two, which would scale exactly in
    floating point) give the same sequence of points through the grazing corner and the folds (one and two in
    the 60 points); 1e-6 against a measured 5e-11 at H = 6 (1.5e-10 at H = 8; 9e-10 over 120 points: round-off
    through Newton's tolerance of 1e-10).  The property holds at any H: H = 6 costs 5.6 CPU-s against 7.1 at 8."""
    out = {}
    for d in (0.5, 0.7, 1.5):
        ds = lco_branches(model_068, d, plate_nonlinearity=False, harmonics=6, max_points=60, stability=False,
                          starts=("engaged",))
        n = int(ds.n_points[0])
        out[d] = (ds.speed_m_s.values[0, :n], ds.w_tip_rms_over_h.values[0, :n] / d,
                  ds.beta_rms_deg.values[0, :n] / d, ds.frequency_hz.values[0, :n])
        assert ds.sizes["fold"] >= 1 and ds.sizes["grazing"] >= 1  # through the corner and a fold
    ref = out[0.5]
    assert ref[0].size == 60 and np.ptp(ref[1]) > 0.1 * ref[1].max()  # the branch goes somewhere
    for d in (0.7, 1.5):
        for a, b in zip(out[d], ref):
            assert a.shape == b.shape
            assert np.abs(a - b).max() <= 1e-6 * np.abs(b).max()


def test_orbit_is_an_invariant_circle_of_the_march(vk_branch_d0):
    """The harmonic balance is of the discrete map itself (aerodynamic states eliminated exactly per
    harmonic, the half-step phase z^{1/2} and cos(kθ/2) factors): marching the map from a point of the HB
    orbit must stay on the orbit, K(φ + nθ).  At d = 0 with the von Kármán term (smooth, exponential
    convergence) H = 15 leaves ~1e-10 of truncation; 1e-8 over three periods (measured 3e-13 at 0.9 h,
    5e-9 at 2.6 h; the orbit: the 30th point of the branch)."""
    p, br = vk_branch_d0
    hb, y = br.hb, br.points[29].y
    theta = hb.omega(y) * p.system(hb.speed(y)).dt
    n = int(3 * 2 * np.pi / theta)
    X = march(p, hb.speed(y), orbit_states(hb, y, [0.0])[0], n)
    K = orbit_states(hb, y, np.arange(n + 1) * theta)
    d = p.displacement
    assert np.abs(X[:, d] - K[:, d]).max() <= 1e-8 * np.abs(K[:, d]).max()


def test_trivial_multiplier_is_one(model_068):
    """Hill's method for maps uses the harmonic balance's own Galerkin (alias-free AFT of the cubic,
    exact contact integrals of the freeplay), whose Jacobian has the phase shift as an exact null vector:
    with H_s = H the trivial multiplier is 1 to round-off (measured 1e-13…2e-12); 1e-6 is the bound required.
    The AFT alternative for the freeplay (N_t = 16(H+1) samples) breaks the equivariance by its aliasing:
    its trivial multiplier is off by ~1e-3 (measured 3e-4…4e-3), which is why it is not the default."""
    for d, plate in ((0.0, True), (0.5, False), (0.5, True)):
        p = wing_problem(model_068, d, plate)
        br = continue_branch(p, onset(p), 8, (18.0, 34.0), max_points=25)
        for pt in (br.points[10], br.points[-1]):
            assert floquet_multipliers(br.hb, pt.y).trivial_error < 1e-6
    p = wing_problem(model_068, 0.5, False)
    br = continue_branch(p, onset(p), 8, (18.0, 34.0), max_points=25, freeplay="aft")
    assert floquet_multipliers(br.hb, br.points[-1].y).trivial_error > 1e-5



def _nearest(a, b) -> float:
    """The largest distance from a multiplier of ``a`` to the nearest of ``b``, relative to max(1, |ρ|)."""
    return max(float(np.abs(b - x).min()) / max(1.0, abs(x)) for x in a)


def test_half_wave_symmetric_orbits_split_hill_by_parity(vk_branch_d0, section_branch, ld_branches, monkeypatch):
    """A half-wave symmetric orbit (odd harmonics only) has a Jacobian of even harmonics only, so its Hill matrices
    are block diagonal in the parity of the harmonic (``floquet._eig``).  Where its even harmonics are zero (the
    von Kármán branch at d = 0, H = 15; the typical section's branch about the centred gap, with the exact contact
    integrals; the large-deflection plate at d = 0, with its velocity and acceleration columns) the two blocks are
    solved apart, and the multipliers equal those of the whole matrix (``PARITY_TOL`` below zero forces it) to
    round-off: 1e-9 of max(1, |ρ|), the trivial one included; measured 1e-12 … 1.3e-11.  An orbit with even
    harmonics (the large-deflection branch at d = 0.5, engaged on one gap edge) is not split."""
    import wingstore.analysis.floquet as fq

    cases = [(vk_branch_d0[1], True), (section_branch[1], True), (ld_branches[0.0], True), (ld_branches[0.5], False)]
    for br, symmetric in cases:
        pt = br.points[len(br.points) // 2]
        X = br.hb.xi(pt.y)
        assert (np.abs(X[0::2]).max() <= 1e-12 * np.abs(X).max()) == symmetric  # the orbits are what they say
        a = floquet_multipliers(br.hb, pt.y)
        with monkeypatch.context() as m:
            m.setattr(fq, "PARITY_TOL", -1.0)
            b = floquet_multipliers(br.hb, pt.y)
        assert a.parity_split == symmetric and not b.parity_split
        assert a.rho.size == b.rho.size
        assert max(_nearest(a.rho, b.rho), _nearest(b.rho, a.rho)) <= 1e-9
        assert abs(a.rho[a.trivial] - b.rho[b.trivial]) <= 1e-9

def test_shifted_copies_of_the_trivial_multiplier_are_not_multipliers(model_068):
    """At a low truncation the phase shift moved by one harmonic (μ = e^{∓iθ}) is perturbed off the unit circle but
    stays centred: on the Hopf-started branch at y_s/c = 0.68, d = 0.5, H = 4, at 25.79 m/s, it read ρ = 0.995
    (growth -0.045 1/s, inside the marginal band, so every such point went through the refinement) as a multiplier
    of its own.  It is no multiplier: the orbit re-solved at H = 15 has no non-trivial ρ within 1e-2 of 1 (the
    nearest 0.277 from 1, as at H = 12 and 20), and there the largest growth is -1.690 1/s (-1.6894 / -1.6906 at
    H = 12 / 20).  Checked: at H = 4 no non-trivial ρ within 1e-2 of 1 either, the largest growth below the band
    (the H = 4 value of the genuine one, -2.03 1/s: 0.34 1/s of truncation error, measured), and the same verdict
    as at H = 15."""
    p = wing_problem(model_068, 0.5, True)
    br = continue_branch(p, onset(p), 4, (18.0, 34.0), max_points=40)
    y = _orbit_on(br, 25.794)
    band = MARGINAL_BAND * GROWTH_TOL
    h15 = HarmonicBalance(p, 15, br.hb.omega_ref, br.hb.speed_ref)
    z = Branch(hb=h15, start=None, points=[], folds=[], stop_reason="", weights=None).solve(resize(br.hb, y, h15))
    assert z is not None
    growth = []
    for hb, yy in ((br.hb, y), (h15, z)):
        fr = floquet_multipliers(hb, yy)
        assert np.abs(fr.nontrivial() - 1).min() > 1e-2
        growth.append(float(np.log(np.abs(fr.nontrivial())).max() * hb.omega(yy) / (2 * np.pi)))  # as _growth
        assert growth[-1] < -band
    assert abs(growth[0] - growth[1]) < 0.5


def test_harmonic_convergence_is_monotone(model_068, vk_branch_d0):
    """The error of the whole orbit (all displacement harmonics, relative to the oscillation) against a
    reference with many harmonics falls monotonically with H: exponentially for d = 0 (smooth cubic; the
    symmetric orbit has odd harmonics only, so H = 2k-1 and 2k give the same orbit and the test takes odd
    H; round-off below 1e-12), algebraically ~H^-3.8 with the freeplay kink (measured 4.6e-2 at H = 2,
    1.2e-5 at H = 15, 2.9e-7 at H = 40).  Strictly monotone down to 1e-11 is the test."""

    def errors(d, plate, U, Hs, Href, first=0, last=10**9):
        if (d, plate) == (0.0, True):
            br = vk_branch_d0[1]
        else:
            p = wing_problem(model_068, d, plate)
            # the orbit read is on the segment after point 84 (90 points, not 120: the test 8.6 → 6.1 s alone)
            br = continue_branch(p, onset(p), 15, (18.0, 34.0), max_points=90)
        y15 = _orbit_on(br, U, first, last)
        hr, yr = _solve_at(br, U, Href, y15)
        ref = hr.xi(yr) / hr.s
        out = []
        for H in Hs:
            hb, y = _solve_at(br, U, H, y15)
            X = np.zeros_like(ref)
            X[: H + 1] = hb.xi(y) / hb.s
            out.append(np.sqrt(np.sum(np.abs(X - ref) ** 2) / np.sum(np.abs(ref[1:]) ** 2)))
        return np.array(out)

    e = errors(0.0, True, 30.0, (1, 3, 5, 7, 9, 11, 13), 30)
    e = e[e > 1e-11]
    assert e.size >= 5 and np.all(np.diff(e) < 0)
    e = errors(0.5, False, 25.5, (2, 3, 4, 6, 8, 10, 12, 15, 20, 25), 40, 60, 120)
    assert np.all(np.diff(e) < 0) and e[-1] < 1e-5


# --------------------------------------------------------------------------------------------- typical section


def test_typical_section_branch_and_stability_match_event_located_integration(section_branch):
    """The 2-DOF section with pitch freeplay (written here, marched by the same scheme with Δt = 0.5 ms):
    the branch starts at the onset of the spring-free system inside the gap (a vertical segment of linear
    orbits up to grazing ±δ), turns back to a fold, and its upper part is stable up to the engaged flutter
    speed, but for a Neimark–Sacker window above the fold.  At three speeds of the stable part (its lower
    end next to the fold, its middle, its top: the integrations are the test's cost, and 11 and 15 m/s lay within
    the same measured bounds) the HB orbit (H = 15) must match solve_ivp with events at ±δ started 0.5 % off it,
    after 50 periods, to 1 % in α rms and frequency: measured ≤ 2e-4 (the map's O((ωΔt)²) ≈ 1e-4 and the
    transient left by multipliers up to 0.98), and the cycle peaks constant to 1e-3 (measured 1e-6 … 1.1e-4,
    the last at 9.5 m/s, where |ρ| = 0.96 leaves ~0.2 % of the 0.5 % start after 50 periods).  Orbits the Floquet
    analysis calls unstable must not be held: started on them the integration leaves — the rms off by
    > 10 % before the fold (|ρ| = 27: measured 42 %), or, in the Neimark–Sacker window (a complex pair,
    |ρ| = 1.13 at 8.3 m/s), a torus grows: cycle peaks varying by > 5e-3 after 40 periods (measured 2e-2)."""
    ds, br = section_branch
    d = branches_to_dict(ds)
    assert [f["speed_m_s"] for f in d["folds"]] == pytest.approx([7.757], abs=2e-3)
    kinds = {b["kind"]: b["speed_m_s"] for b in d["bifurcations"]}
    assert kinds["grazing"] == pytest.approx(float(ds.onset_inside_speed_m_s), abs=1e-6)
    assert kinds["neimark_sacker"] == pytest.approx(8.626, abs=5e-3)
    hb = br.hb
    n = int(ds.n_points[0])
    U, st = ds.speed_m_s.values[0, :n], ds.stable.values[0, :n]
    k = br.folds[0].iterations + 1  # the first point after the fold
    for speed in (9.5, 13.0, 17.0):
        y = _orbit_on(br, speed, first=k)  # the upper branch
        j = int(np.argmin(np.abs(U[k:] - speed))) + k
        assert st[j]
        out = hb.outputs(y)
        x0 = orbit_states(hb, y, [0.0])[0] * 1.005
        T = 1 / out["frequency_hz"]
        t, yy = integrate_section(speed, [x0[2], x0[3], x0[0], x0[1]], 80 * T)
        a_rms, f, cv = section_metrics(t, yy, 50 * T)
        assert abs(math.degrees(a_rms) / out["beta_rms_deg"] - 1) < 0.01
        assert abs(f / out["frequency_hz"] - 1) < 0.01
        assert cv < 1e-3
    for speed, first, last in ((10.0, 0, k), (8.3, k, n)):  # before the fold; the NS window
        y = _orbit_on(br, speed, first, last)
        assert _growth(hb, y) > 0.05
        out = hb.outputs(y)
        x0 = orbit_states(hb, y, [0.0])[0]
        T = 1 / out["frequency_hz"]
        t, yy = integrate_section(speed, [x0[2], x0[3], x0[0], x0[1]], 60 * T)
        a_rms, _, cv = section_metrics(t, yy, 40 * T)
        assert abs(math.degrees(a_rms) / out["beta_rms_deg"] - 1) > 0.1 or cv > 5e-3


def test_dataset_and_cli_view(section_branch):
    """Every variable carries units and long_name; the CLI's dict has equal-length lists per branch and the
    folds; the Dataset writes to NetCDF (h5netcdf, as the package writes its results) and reads back."""
    import xarray as xr

    ds, _ = section_branch
    for name, var in ds.variables.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    d = branches_to_dict(ds)
    for b in d["branches"]:
        lens = {len(b[k]) for k in ("speed_m_s", "w_tip_rms_over_h", "beta_rms_deg", "frequency_hz", "stable")}
        assert len(lens) == 1 and lens.pop() == int(ds.n_points[0])
        assert all(isinstance(s, bool) for s in b["stable"])
    assert d["folds"] and set(d["folds"][0]) == {"branch", "speed_m_s", "w_tip_rms_over_h"}
    back = xr.open_dataset(ds.to_netcdf(engine="h5netcdf"), engine="h5netcdf")
    assert np.allclose(back.speed_m_s.values, ds.speed_m_s.values, equal_nan=True)
    assert list(back.branch_start.values) == list(ds.branch_start.values)


# --------------------------------------------------------------------------------------------- the wing against the march


def _march_metrics(span, d, cases_orbits, duration, config=None):
    """Long runs of the package's march (model ``config``, default the paper's) from the displacements of
    each HB orbit at its tip maximum."""
    from wingstore.analysis.lco import lco_metrics
    from wingstore.analysis.simulate import simulate
    from wingstore.config import Case, InitialCondition, Integrator

    cases = []
    for (p, hb, y) in cases_orbits:
        X = orbit_states(hb, y, np.linspace(0, 2 * np.pi, 721)[:-1])[:, p.displacement]
        xi = X[int(np.argmax(X @ p.tip))]
        cases.append(Case(store_span=span, speed=hb.speed(y), gap_ratio=d,
                          ic=InitialCondition(q=tuple(xi[:-1]), beta_deg=math.degrees(xi[-1]))))
    return lco_metrics(simulate(cases, config=config, duration=duration,
                                integrator=Integrator(plate_nonlinearity=True)))


@pytest.mark.slow
@pytest.mark.parametrize("span, d, segments", [
    (0.68, 0.0, [((26.0, 27.0, 28.0, 29.0, 29.5), (0, np.inf)), ((31.6, 32.0, 32.5, 33.0, 33.5), (0, np.inf))]),
    (0.29, 0.0, [((19.0, 20.5, 22.0, 23.5, 25.0, 26.0), (0, np.inf))]),
    (0.68, 0.5, [((25.68, 25.69, 25.70, 25.715, 25.73), (0.1, 0.225)),
                 ((25.74, 25.76, 25.77, 25.80, 25.82), (0.27, 0.34))]),
])
def test_wing_stable_branches_match_long_marches(span, d, segments, request):
    """At ≥ 5 speeds of each stable piece of the branch (H = 15), the package's march (numba engine,
    60 s) started from the HB orbit's displacements at its tip maximum (velocities and aerodynamic states
    zero: "near the orbit") must settle on it: 2 % in w_tip rms and 1 % in frequency (the required accuracy).
    Measured ≤ 8e-4 and ≤ 1.3e-4: the same map, its Newton tolerance 1e-6, an FFT frequency over 30 s.
    The pieces at d = 0.5 are short: stable orbits coexist there (at 25.70 m/s two of them, A = 0.174 h
    and 0.264 h; the second piece's speeds start at 25.74 m/s, where the march from the tip maximum
    stays in its basin), and next to the onset the orbit is almost neutral (growth -0.04 1/s at
    25.66 m/s: not settled in 60 s, so the first speed is 25.68)."""
    model = request.getfixturevalue(f"model_0{int(round(span * 100))}")
    p = wing_problem(model, d, True)
    br = continue_branch(p, onset(p), 15, (12.0, 34.0), max_points=300)
    for speeds, amp in segments:
        orbits = [(p, br.hb, _orbit_on(br, U, amp=amp)) for U in speeds]
        for _, hb, y in orbits:
            assert _growth(hb, y) < 0.05
        met = _march_metrics(span, d, orbits, 60.0)
        for k, (_, hb, y) in enumerate(orbits):
            out = hb.outputs(y)
            assert abs(met.w_tip_rms_over_h[k] / out["w_tip_rms_over_h"] - 1) < 0.02
            assert abs(met.frequency_hz[k] / out["frequency_hz"] - 1) < 0.01


@pytest.mark.slow
def test_unstable_orbits_are_left_by_the_march_at_the_floquet_rate(model_068):
    """Started exactly on unstable HB orbits (full state from the eliminated harmonics) the march of the
    same map leaves them; the deviation grows per period by the largest |ρ| of Hill's method.  Measured
    ratios 4.59–4.74 for ρ = 4.76, 4.13–4.25 for 3.97, 2.75–2.85 for 2.75 (d = 0.5, y_s/c = 0.68).  The
    rate is fitted over the last (up to six) periods from the third on in which the deviation lies between
    1e-5 and 3e-2 (still linear; the first periods carry the subdominant multipliers of the deviation the
    HB truncation seeds — for a mildly unstable orbit, ρ ≈ 1.3 against a pair of |ρ| = 0.75, they fade
    only after ~15 periods, hence 24 periods there); 10 %.  The
    orbits: among every third point of the branch's start whose dominant multiplier is real and positive,
    the first with 1.2 < ρ < 2.5 and the most unstable one."""
    _assert_unstable_orbits_are_left_at_the_floquet_rate(wing_problem(model_068, 0.5, True))


def _assert_unstable_orbits_are_left_at_the_floquet_rate(p):
    """The check of the two departure tests (their docstrings): orbits, march and fit."""
    br = continue_branch(p, onset(p), 15, (12.0, 34.0), max_points=300)
    hb = br.hb
    scan = []
    for p_ in br.points[:70:3]:
        r = floquet_multipliers(hb, p_.y).nontrivial()[0]  # the dominant one
        if abs(r.imag) < 1e-6 and r.real > 0:  # real: the deviation grows monotonically, period by period
            scan.append((float(r.real), p_.y))
    mild = [c for c in scan if 1.2 < c[0] < 2.5]
    strong = max(scan, key=lambda c: c[0])
    assert mild and strong[0] > 3
    for (rho, y), periods in ((mild[0], 24), (strong, 8)):
        theta = floquet_multipliers(hb, y).theta
        Np = 2 * np.pi / theta
        X = march(p, hb.speed(y), orbit_states(hb, y, [0.0])[0], int(periods * Np))
        K = orbit_states(hb, y, np.arange(X.shape[0]) * theta)
        e = np.linalg.norm((X[:, p.displacement] - K[:, p.displacement]) / hb.s, axis=1)
        per = np.array([e[int(k * Np): int((k + 1) * Np)].max() for k in range(periods)])
        lin = np.flatnonzero((per > 1e-5) & (per < 3e-2) & (np.arange(periods) >= 2))[-6:]
        assert lin.size >= 2
        rate = math.exp(np.polyfit(lin, np.log(per[lin]), 1)[0])
        assert abs(rate / rho - 1) < 0.1


@pytest.mark.slow
def test_march_sweep_jumps_at_the_fold(model_029):
    """y_s/c = 0.29, d = 0: the supercritical branch is stable up to a fold at 26.39 m/s.  An up-sweep of
    the march (the full state carried from speed to speed, 20 s each) stays on the branch (w_tip rms within
    1 % of the HB orbit) and jumps (β rms more than doubles) between the two speeds around the fold.  The
    grid puts the first speed 0.1 m/s above the fold: closer, the passage past the fold's ghost outlasts the
    run.  (The down-sweep from the jumped state stays on a large-β motion to 21.8 m/s at least: the
    upper branch there is unstable by Hill's method, |ρ| = 1.035 at 24.5 m/s, confirmed by the march
    leaving it at 0.48 1/s; it is not an LCO of this branch, so no fold ends it.)"""
    p = wing_problem(model_029, 0.0, True)
    br = continue_branch(p, onset(p), 15, (12.0, 34.0), max_points=300)
    hb = br.hb
    fold = hb.speed(br.folds[0].y)
    assert fold == pytest.approx(26.393, abs=5e-3)
    speeds = (25.5, 25.8, 26.1, 26.3, 26.5, 26.8)
    x = orbit_states(hb, _orbit_on(br, speeds[0]), [0.0])[0]
    beta = []
    for U in speeds:
        n = int(20.0 / p.system(U).dt)
        X = march(p, U, x, n)
        x = X[-1]
        w = X[n // 2:, p.displacement] @ p.tip / p.length
        beta.append(math.degrees(np.sqrt(np.mean(X[n // 2:, -1] ** 2))))
        if U < fold:
            assert abs(np.sqrt(np.mean(w * w)) / hb.outputs(_orbit_on(br, U))["w_tip_rms_over_h"] - 1) < 0.01
    k = int(np.flatnonzero(np.array(speeds) > fold)[0])
    assert beta[k] > 1.5 * beta[k - 1] and beta[-1] > 2 * beta[k - 1]


@pytest.mark.slow
def test_branch_of_100_points_takes_at_most_10_s(model_068):
    """The performance target: a branch of 100 points at H = 15 (continuation: analytic Jacobian of the
    AFT part, finite differences for ω and U) in ≤ 10 s on the 2-core machine.  Measured 4–7 s (d = 0.5
    with freeplay and seven located folds), 1.6 s (d = 0, 68 points to 40 m/s).  The Floquet analysis is
    not part of it (≈ 1 s per point at H = 15: a dense eigenproblem of order 31·31)."""
    import subprocess
    import sys

    code = """
import time, numpy as np
from wingstore.config import ModelConfig
from wingstore.model import build_model
from wingstore.analysis.branches import wing_problem, onset, continue_branch
m = build_model(ModelConfig().with_store_span(0.68))
for d in (0.0, 0.5):
    p = wing_problem(m, d, True); o = onset(p)
    continue_branch(p, o, 15, (12.0, 40.0), max_points=3)  # warm: first calls compile the force law
    t = time.perf_counter()
    br = continue_branch(p, o, 15, (12.0, 40.0), max_points=100)
    print(d, len(br.points), br.stop_reason, time.perf_counter() - t)
"""
    # a fresh process: after the march, numba's spinning worker threads slow a process down by 1.5-2x
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    for line in out.strip().splitlines():
        d, n, reason, seconds = line.split()
        assert int(n) == 100 or reason != "max_points"
        assert float(seconds) <= 10.0, line


# ------------------------------------------------------------------------------------------- the large-deflection plate


@pytest.fixture(scope="module")
def model_ld_068():
    from wingstore.config import ModelConfig
    from wingstore.model import build_model

    return build_model(ModelConfig.preset("large-deflection").with_store_span(0.68))


@pytest.fixture(scope="module")
def ld_branches(model_ld_068):
    """The large-deflection model's branches at y_s/c = 0.68 (H = 8): d = 0 up to 29.5 m/s (supercritical,
    stable throughout, 2.7 h at 26 m/s to 18 h at 29 m/s) and the first 40 points at d = 0.5 (through the
    first two folds to the stable piece at 0.23–0.29 h)."""
    out = {}
    for d, speeds, points in ((0.0, (12.0, 29.5), 150), (0.5, (12.0, 34.0), 40)):
        p = wing_problem(model_ld_068, d, True)
        out[d] = continue_branch(p, onset(p), 8, speeds, max_points=points)
    return out


def _ld_variant(problem, forces, inertia=True, sextic=True):
    """``problem`` with the large-deflection law of ``forces`` less its inertia and/or its sextic (the same
    compiled law, assembled without those parts)."""
    import dataclasses

    from wingstore.forcelaws import plate_law
    from wingstore.nonlinear import PlateNonlinearity

    L = forces.plate.law
    law = plate_law(L.N, Pw=L.Pw, lam=L.lam, P6=L.P6 if sextic else None, mu=L.mu if sextic else None,
                    tri=L.tri if sextic else None, S=L.S2.reshape(-1, L.N, L.N) if inertia else None)
    f = dataclasses.replace(forces, plate=PlateNonlinearity(law=law, theory="large-deflection"))
    return f, dataclasses.replace(
        problem, rate_force=lambda x, v, a: f(x, np.inf, velocity=v, acceleration=a),
        rate_jacobian=lambda x, v, a: f.jacobian(x, np.inf, velocity=v, acceleration=a, all_three=True),
        rate_degree=5 if sextic else 3)


@pytest.mark.parametrize("d, speeds, amp", [
    (0.0, (26.0, 27.0, 28.0, 29.0), (0.0, np.inf)),
    (0.5, (25.665, 25.67, 25.68, 25.69), (0.225, 0.29)),
])
def test_large_deflection_orbits_match_the_march(ld_branches, d, speeds, amp):
    """The large-deflection plate's force depends on the step's midpoint velocity and acceleration (the
    slaved in-plane inertia) and has a sextic potential; the balance carries both as the march evaluates
    them.  At four stable speeds of each branch (H = 8; every non-trivial Floquet growth < 0) the package's
    march (numba engine, 60 s) started from the HB orbit's displacements at its tip maximum must settle on
    it: 5e-3 in w_tip rms and 1e-3 in frequency.  Measured at d = 0 (2.7–18 h): 2.2e-4, 4.9e-5, 1.9e-4,
    2.4e-3 in rms (the last is H = 8's own truncation at 18 h: 2.3e-3 against H = 40) and ≤ 2.7e-4 in
    frequency (an FFT frequency over 30 s); at d = 0.5 ≤ 5.3e-4 and ≤ 7e-5 (after 30 s one of them is still
    3.6 % off: the march from zero velocities passes near the coexisting orbits first).  The tolerance
    discriminates: at 29 m/s
    leaving the inertia out of the balance moves the rms by 4.8 %, leaving the sextic out by 4.0 % (1.3 % and
    0.3 % at 28 m/s).  At d = 0.5 the speeds are those of the stable piece above the second fold where the
    march from the tip maximum stays in the orbit's basin (at 25.63–25.65 m/s it falls to the coexisting
    lower orbit)."""
    from wingstore.config import ModelConfig

    br = ld_branches[d]
    p, hb = br.hb.problem, br.hb
    orbits = [(p, hb, _orbit_on(br, U, amp=amp)) for U in speeds]
    for _, _, y in orbits:
        assert _growth(hb, y) < 0
    met = _march_metrics(0.68, d, orbits, 60.0, config=ModelConfig.preset("large-deflection"))
    for k, (_, _, y) in enumerate(orbits):
        out = hb.outputs(y)
        assert abs(met.w_tip_rms_over_h[k] / out["w_tip_rms_over_h"] - 1) < 5e-3
        assert abs(met.frequency_hz[k] / out["frequency_hz"] - 1) < 1e-3


def test_large_deflection_trivial_multiplier_is_one(ld_branches):
    """Hill's method with the large-deflection force: the tangent map of the step carries the midpoint
    force's derivatives in the displacement, the midpoint velocity and the acceleration (the velocity
    columns of the eigenproblem), and at μ = 1 it is the linearisation of the full-state balance, whose null
    vector is the phase shift — but only if both use the same, alias-free force harmonics (N_t = 6H + 2 for
    the quintic force) and the same three Jacobian blocks.  So the trivial multiplier is 1 to round-off:
    measured 2e-13 … 5e-11 along both branches (H = 8; the largest next to folds); 1e-9."""
    for d in (0.0, 0.5):
        br = ld_branches[d]
        for pt in br.points[5::12]:
            assert floquet_multipliers(br.hb, pt.y).trivial_error < 1e-9


def test_large_deflection_orbit_is_an_invariant_circle_of_the_map(ld_branches):
    """The balance is of the discrete map itself: marching the map with the force at the step's midpoint
    displacement, midpoint velocity and acceleration (``floquet.march``, Newton on the force as in the
    engine) from a point of the H = 15 orbit at 26 m/s (d = 0, 2.7 h; truncation ~1e-14) must stay on it,
    K(φ + nθ), over three periods: 1e-8 (measured 3e-13).  The velocity harmonics the force is sampled with
    come from the receptances (V_k = Gv_k D_k Ξ_k); for the trapezoidal kinematic rows they must equal
    (2i/Δt) tan(kθ/2) Ξ_k (measured 1.3e-14 relative)."""
    br = ld_branches[0.0]
    hb, y = _solve_at(br, 26.0, 15, br.at_speed(26.0))
    p = hb.problem
    sy = p.system(hb.speed(y))
    _, theta, (Cv, _) = hb.transfer(hb.omega(y), hb.speed(y), rates=True)
    kin = (2j / sy.dt * np.sin(0.5 * hb.k * theta))[:, None, None] * np.eye(p.n_dof)
    assert np.abs(Cv - kin).max() <= 1e-10 * np.abs(kin).max()
    n = int(3 * 2 * np.pi / theta)
    X = march(p, hb.speed(y), orbit_states(hb, y, [0.0])[0], n)
    K = orbit_states(hb, y, np.arange(n + 1) * theta)
    d = p.displacement
    assert np.abs(X[:, d] - K[:, d]).max() <= 1e-8 * np.abs(K[:, d]).max()


def test_large_deflection_jacobian_is_the_residual_derivative(ld_branches):
    """Newton's analytic Jacobian of the balance — the Toeplitz blocks of the three force-Jacobian harmonics
    with the per-harmonic velocity and acceleration factors c_l T_l, s_l T_l and their conjugates for l < 0 —
    against central differences of the residual at an orbit of 18 h (29 m/s, d = 0, H = 8, where the
    inertia and the sextic both matter): 1e-6 of the largest entry (measured 6e-13; the differences'
    truncation and round-off)."""
    br = ld_branches[0.0]
    hb, y = br.hb, br.at_speed(29.0)
    _, J = hb.jacobian(y)
    h = 1e-6
    fd = np.empty((hb.size, hb.size))
    for j in range(hb.size):
        e = np.zeros_like(y)
        e[j] = h
        fd[:, j] = (hb.residual(y + e) - hb.residual(y - e)) / (2 * h)
    assert np.abs(J[:, : hb.size] - fd).max() <= 1e-6 * np.abs(fd).max()


def test_large_deflection_without_inertia_and_sextic_is_the_cubic_path(model_ld_068):
    """A consistency check of the velocity/acceleration path: the large-deflection law with its inertia and
    sextic removed is a cubic force of the displacements alone, which the von Kármán path (``cubic_force``,
    N_t = 4H + 2) balances too.  Through the rate path, sampled as for the full law (N_t = 6H + 2, the three
    Jacobian blocks, the last two zero), both continuations (d = 0.5, with the exact freeplay integration,
    H = 6, 25 points through two folds) must give the same onset, the same points (1e-9 relative; measured
    5.6e-11: both samplings are alias-free, so only round-off through Newton's tolerance differs) and the same
    Floquet multipliers at the last point (1e-8; measured 2.3e-10, compared as sorted sets: the order of a
    conjugate pair is the eigensolver's).  Sampled at N_t = 4H + 2 the two paths agree exactly."""
    import dataclasses

    from wingstore.nonlinear import forces_of

    p = wing_problem(model_ld_068, 0.5, True)
    f, p_rate = _ld_variant(p, forces_of(model_ld_068), inertia=False, sextic=False)
    p_rate = dataclasses.replace(p_rate, rate_degree=5)
    p_cubic = dataclasses.replace(p, rate_force=None, rate_jacobian=None, cubic_force=lambda x: f(x, np.inf),
                                  cubic_jacobian=lambda x: f.jacobian(x, np.inf))
    o_rate, o_cubic = onset(p_rate), onset(p_cubic)
    assert abs(o_rate.speed / o_cubic.speed - 1) < 1e-9
    a = continue_branch(p_rate, o_rate, 6, (12.0, 34.0), max_points=25)
    b = continue_branch(p_cubic, o_cubic, 6, (12.0, 34.0), max_points=25)
    assert a.hb.rates and not b.hb.rates and (a.hb.Nt, b.hb.Nt) == (38, 26)
    assert len(a.points) == len(b.points) == 25 and len(a.folds) == len(b.folds) >= 2
    Ya, Yb = np.array([q.y for q in a.points]), np.array([q.y for q in b.points])
    assert np.abs(Ya - Yb).max() <= 1e-9 * np.abs(Yb).max()
    ra = np.sort_complex(floquet_multipliers(a.hb, a.points[-1].y).rho)
    rb = np.sort_complex(floquet_multipliers(b.hb, b.points[-1].y).rho)
    assert np.abs(ra - rb).max() <= 1e-8 * np.abs(rb).max()


@pytest.mark.slow
def test_large_deflection_unstable_orbits_are_left_at_the_floquet_rate(model_ld_068):
    """The non-trivial multipliers with the velocity columns of the tangent map: started exactly on unstable
    HB orbits of the large-deflection model (d = 0.5, y_s/c = 0.68, H = 15), the map marched with the force
    at the step's midpoint velocity and acceleration (``floquet.march``) leaves them at the rate of the
    dominant multiplier per period.  Measured: 1.2021 for ρ = 1.2034 (0.1 %), 3.75 for ρ = 3.95 (5 %: three
    periods in the linear range; the von Kármán test's 4.59–4.74 for 4.76 likewise); 10 %.  Orbits and fit
    as in the von Kármán test (every third of the first 70 points, real positive dominant multiplier)."""
    _assert_unstable_orbits_are_left_at_the_floquet_rate(wing_problem(model_ld_068, 0.5, True))


def test_cli_branches_large_deflection():
    """``wingstore branches --model large-deflection`` runs (it was refused before the balance carried the
    velocity- and acceleration-dependent force) and gives a supercritical branch from the linear flutter
    speed, the converged model's (25.650 m/s), stable where analysed."""
    import json

    from click.testing import CliRunner

    from wingstore.cli import cli

    r = CliRunner().invoke(cli, ["branches", "--model", "large-deflection", "--harmonics", "4", "--speed-range",
                                 "24", "27", "--stability-every", "20", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["model"] == "large-deflection"
    assert d["onset_speed_m_s"] == pytest.approx(d["flutter_speed_m_s"], rel=1e-6)
    b = d["branches"][0]
    assert b["stop_reason"] == "speed_range" and b["w_tip_rms_over_h"][-1] > 3
    assert all(s for s in b["stable"] if s is not None)
