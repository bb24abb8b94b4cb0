"""LCO branches seeded from the attractors of a coarse march (``wingstore.analysis.branches``).

Why.  Continuation from the Hopf points of the rest states finds only the branches
connected to them.  Branches that are not — orbits born elsewhere in speed, isolated
branches, period-multiplied orbits, the orbits the march actually lands on after a
jump — are found by marching: every periodic attractor of the march is a point of
some branch, and continuing it both ways in speed traces that branch.

What is done (:func:`seeded_branches`)
--------------------------------------
1. *March.*  Cases at a grid of speeds × initial conditions are marched (the
   package's batched ``simulate`` for the wing; the map itself, ``floquet.march``,
   for any other :class:`~wingstore.analysis.branches.BranchProblem`).  The last
   quarter of each record is classified: ``rest`` (no oscillation left: w_tip
   ptp < 1e-4 h and β ptp < 1e-4°), ``periodic`` (the Poincaré sequence at the
   upward mean-crossings of w_tip — the peak and trough of w_tip and β at the
   crossing — repeats after p crossings to :data:`PERIODIC_TOL` of its range, and
   so does the return time; p = 1…4 is the number of crossings per period, so
   period-doubled orbits are recognised with their own period), ``transient``
   (the peak-to-trough heights follow a linear trend — R² > 0.8 — that changes
   them by more than 1.5 :data:`PERIODIC_TOL` over the window: not settled), ``diverged``, or ``aperiodic``.
2. *Seed.*  The last :data:`FIT_PERIODS` periods of a periodic record, one step per
   sample (the wing's march records every displacement: ``simulate(...,
   record_modes=True)``; a record without them is marched on from its final state by
   the same map), read back in time from the record's final state, so that the
   harmonics have the phase of that state; the period is that of the
   record's returns, refined by least squares: the displacement samples ξⁿ are
   fitted by Ξ_0 + 2 Re Σ_{k≤H} Ξ_k e^{iknθ}, θ = ωΔt, and ω is the minimiser of the
   fit's residual within ±2 % (the harmonics of the record are these Fourier
   coefficients of the invariant circle at the steps, the unknowns of the harmonic
   balance).  Newton on the harmonic balance at the fixed speed refines them; a seed
   is accepted when Newton converges to an orbit within :data:`SEED_TOL` (relative,
   amplitude and frequency) of the fit, so that it is the marched orbit and not a
   neighbour.
3. *Same orbit.*  Two orbits at one speed are the same when their phase-invariant
   features (Ξ_0 and |Ξ_k| per DOF, and ω) agree to 1e-6 after Newton from one onto
   the other's branch: a candidate segment of a branch is one bracketing the speed
   whose linearly interpolated features lie within 5 % (1 % in ω); it is confirmed by
   Newton at that speed from the interpolated point.  The wing's force is odd
   (freeplay, von Kármán and large-deflection forces), so ξ(φ) → -ξ(φ) maps orbits
   onto orbits: every seed is taken with the sign that puts its mean spring
   deflection a·Ξ_0 ≥ 0 (the rest point the Hopf-started "engaged" branch is about),
   and each branch stands for its mirror image too.
4. *Continue.*  A seed on no branch yet (Hopf-started ones first, then the seeded
   ones in order of speed) is continued both ways in speed by the package's
   pseudo-arclength continuation (``continuation._advance``) until it leaves the speed
   range, reaches zero amplitude (a Hopf point of a rest state), runs onto an earlier
   branch (``joins branch i``: the two are one family, the later one stops there), or
   returns to its seed (``closed``: an isola).  Both halves are joined into one
   branch, folds and all; grazing and Floquet stability follow as for the
   Hopf-started branches.
5. *Bands.*  Speeds of the grid where no initial condition gives a periodic attractor
   and some do not come to rest (aperiodic or transient records) are marched again with the largest Lyapunov
   exponent (``wingstore.analysis.lyapunov``) and classified by
   ``wingstore.analysis.lco``'s rule: ``chaotic`` (λ > 2σ and the floor),
   ``quasi-periodic`` (λ ≈ 0 and incommensurate lines) or ``quasi-periodic/chaotic``;
   consecutive such speeds form a band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from .continuation import Branch, _newton, _phase_gradient
from .harmonic import HarmonicBalance
from .problem import BranchProblem, one_blas_thread

__all__ = ["MarchedRun", "MarchedOrbit", "Band", "periodicity", "fit_orbit", "seed_orbit", "same_orbit_on",
           "march_wing", "marched_runs", "march_problem", "PERIODIC_TOL", "FIT_PERIODS", "SEED_TOL", "SAME_TOL"]

#: relative spread of the Poincaré returns (peaks, troughs, β at the crossing, return time) below which a record
#: is periodic: the required amplitude check is 3 %, and a record whose returns still drift by more is not settled
PERIODIC_TOL = 0.02
#: periods of the fundamental marched one step per sample for the fit of the harmonics
FIT_PERIODS = 3
#: largest relative difference in amplitude (w_tip rms) and frequency between the fit and the Newton-refined orbit
#: for the seed to count as the marched orbit
SEED_TOL = 0.05
#: phase-invariant features of two orbits at one speed that agree to this (relative) are the same orbit
SAME_TOL = 1e-6


@dataclass(frozen=True, kw_only=True, eq=False)
class MarchedRun:
    """One marched case: speed, initial condition and the record's tip and β histories."""

    speed: float
    ic: str
    dt: float  #: step of the records [s]
    tip_over_h: np.ndarray
    beta_deg: np.ndarray | None
    final_state: np.ndarray | None
    status: str = "ok"  #: "ok" | "diverged"
    #: (samples, n_dof) the displacements ξ at the record's last samples (step ``dt``), ending at
    #: ``final_state``: the fit of a seed's harmonics reads them instead of marching on (None: it marches)
    xi: np.ndarray | None = None


@dataclass(kw_only=True, eq=False)
class MarchedOrbit:
    """A classified march record and, when periodic, its seed and the branch it lies on."""

    run: MarchedRun
    kind: str  #: "rest" | "periodic" | "transient" | "aperiodic" | "diverged"
    crossings: int = 0  #: upward mean-crossings of w_tip per period (periodic)
    period: float = math.nan  #: [s]
    w_tip_rms_over_h: float = math.nan  #: of the record's last quarter, about zero
    frequency_hz: float = math.nan  #: 1 / period
    hb: HarmonicBalance | None = None  #: the seed's balance
    y: np.ndarray | None = None  #: the Newton-refined seed (None: not seeded)
    message: str = ""
    branch: int = -1  #: index of the branch it lies on
    seeded: bool = False  #: whether that branch was continued from this orbit
    floquet_growth: float = math.nan  #: largest non-trivial Floquet growth of the orbit [1/s]
    floquet_harmonics: int = -1  #: H of the balance that gave it (more than the seed's when refined)
    floquet_refined: bool = False  #: marginal, re-solved with more harmonics (``stability.refined_floquet``)
    lyapunov: float = math.nan  #: [1/s] (aperiodic records)
    lyapunov_error: float = math.nan
    classification: str = ""  #: ``lco`` class of the Lyapunov run (aperiodic records)


@dataclass(frozen=True, kw_only=True)
class Band:
    """Consecutive grid speeds with no periodic attractor."""

    speed_lo: float
    speed_hi: float
    kind: str  #: "chaotic" | "quasi-periodic" | "quasi-periodic/chaotic"
    lyapunov_max: float  #: largest exponent met [1/s]


# --------------------------------------------------------------------------------------------- records


def periodicity(tip: np.ndarray, beta: np.ndarray | None, dt: float, window: float = 0.25,
                tol: float = PERIODIC_TOL, max_crossings: int = 4):
    """Classify the last ``window`` of a record (module docstring, step 1).

    Returns (kind, crossings per period, period [s], w_tip rms / h of the window).
    """
    tip = np.asarray(tip, float)
    s = int((1 - window) * tip.size)
    w = tip[s:]
    b = None if beta is None else np.asarray(beta, float)[s:]
    if w.size < 16:
        return "aperiodic", 0, math.nan, math.nan
    rms = float(np.sqrt(np.mean(w * w)))
    amp = float(np.ptp(w))
    if amp < 1e-4 and (b is None or np.ptp(b) < 1e-4):
        return "rest", 0, math.nan, rms
    x = w - w.mean()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if up.size < 4:
        return "aperiodic", 0, math.nan, rms
    tc = up + (-x[up]) / (x[up + 1] - x[up])
    seq = [np.array([x[i:j].max() for i, j in zip(up[:-1], up[1:])]) / amp,
           np.array([x[i:j].min() for i, j in zip(up[:-1], up[1:])]) / amp]
    if b is not None and np.ptp(b) > 0:
        bc = b[up] + (tc - up) * (b[up + 1] - b[up])
        seq.append(bc[:-1] / np.ptp(b))
    # still decaying or growing: the peak-to-trough heights follow a trend (a straight line explaining 80 % of
    # their variance) that changes them by 1.5 tol over the window
    pk = seq[0] - seq[1]
    if pk.size >= 4:
        j = np.arange(pk.size)
        c1, c0 = np.polyfit(j, pk, 1)
        var = float(np.var(pk))
        r2 = 1 - float(np.var(pk - (c1 * j + c0))) / var if var > 0 else 0.0
        trending = abs(c1) * (pk.size - 1) > 1.5 * tol * abs(pk.mean()) and r2 > 0.8
    else:
        trending = False
    if trending:
        return "transient", 0, math.nan, rms
    for p in range(1, max_crossings + 1):
        if seq[0].size < 3 * p:
            break
        ret = tc[p:] - tc[:-p]
        if max(float(np.abs(q[p:] - q[:-p]).max()) for q in seq) < tol and np.ptp(ret) < tol * ret.mean():
            return "periodic", p, float(ret.mean() * dt), rms
    return "aperiodic", 0, math.nan, rms


def march_wing(model, gap_ratio: float, speeds, ics=(1, 2, 3), duration: float = 20.0,
               plate_nonlinearity: bool = True, lyapunov: bool = False):
    """March the wing/store ``model`` at ``speeds`` × the paper's initial conditions ``ics`` (the package's
    batched ``simulate``); returns the :class:`MarchedRun` list (and the ``lco`` metrics with ``lyapunov``)."""
    from ...config import Case, InitialCondition, Integrator
    from ..simulate import simulate

    span = float(model.config.store.span_fraction) if model.has_store else None
    cases = [Case(store_span=span, speed=float(U), gap_ratio=gap_ratio, ic=InitialCondition.paper(i))
             for U in speeds for i in ics]
    hist = simulate(cases, config=model.config, integrator=Integrator(plate_nonlinearity=plate_nonlinearity),
                    duration=duration, lyapunov=lyapunov, record_modes=True)
    runs = marched_runs(hist)
    if lyapunov:
        from ..lco import lco_metrics

        return runs, lco_metrics(hist)
    return runs


def marched_runs(hist, tail: float = 0.25) -> list:
    """The :class:`MarchedRun` of each record of ``hist`` (``simulate(..., record_modes=True)``), with the
    displacements ξ (the modes', then the stores' pitches) over the last ``tail`` of each record (the part a
    record is classified on, :func:`periodicity`), from which a seed's harmonics are fitted."""
    N = hist.n_modal_channels
    runs = []
    for k, c in enumerate(hist.cases):
        xi = None
        n = np.asarray(hist.tip_over_h[k]).size
        if N and n > 1:
            m = max(int(n * tail), 2)
            rows = [np.asarray(hist.sensor_w[k][-N:, n - m:], float)]
            if hist.betas_deg is not None:
                rows.append(np.radians(np.asarray(hist.betas_deg[k][:, n - m:], float)))
            xi = np.vstack(rows).T
        runs.append(MarchedRun(speed=c.speed, ic=c.ic.name, dt=float(hist.dt[k]) * hist.record_every,
                               tip_over_h=np.asarray(hist.tip_over_h[k]), beta_deg=np.asarray(hist.beta_deg[k]),
                               final_state=np.asarray(hist.final_state[k]), status=hist.status[k], xi=xi))
    return runs


def march_problem(problem: BranchProblem, speeds, initial_displacements, duration: float, names=None):
    """March any :class:`BranchProblem` by its map (``floquet.march``) from rest with the given displacements ξ(0)
    (one tuple per initial condition, velocities and aerodynamic states zero)."""
    from ..floquet import march

    runs = []
    names = names or [f"x{j + 1}" for j in range(len(initial_displacements))]
    for U in speeds:
        sy = problem.system(float(U))
        n = int(math.ceil(duration / sy.dt))
        for name, xi0 in zip(names, initial_displacements):
            x0 = np.zeros(problem.state_size)
            x0[problem.displacement] = xi0
            X = march(problem, float(U), x0, n)
            ok = bool(np.all(np.isfinite(X)))
            xi = X[:, problem.displacement]
            tip = xi @ problem.tip / problem.length
            beta = np.degrees(xi[:, problem.beta_index]) if problem.beta_index is not None else None
            runs.append(MarchedRun(speed=float(U), ic=name, dt=sy.dt, tip_over_h=tip, beta_deg=beta,
                                   final_state=X[-1] if ok else None, status="ok" if ok else "diverged"))
    return runs


# --------------------------------------------------------------------------------------------- seeds


def _design(n_samples: int, theta: float, H: int) -> np.ndarray:
    ph = np.arange(n_samples)[:, None] * theta * np.arange(1, H + 1)[None, :]
    E = np.empty((n_samples, 2 * H + 1))
    E[:, 0] = 1.0
    E[:, 1::2] = np.cos(ph)
    E[:, 2::2] = np.sin(ph)
    return E


def fit_orbit(xi: np.ndarray, dt: float, omega: float, H: int, scale: np.ndarray, search: float = 0.02):
    """Harmonics Ξ_k (H+1, n) and ω of samples ξⁿ (N, n) at the steps, by least squares with ω refined (module
    docstring, step 2); the phase is that of the first sample (``dt`` < 0: samples going back in time from it).
    Returns (Ξ, ω, relative rms residual)."""
    Z = xi / scale

    def resid(om):
        E = _design(Z.shape[0], om * dt, H)
        c, *_ = np.linalg.lstsq(E, Z, rcond=None)
        return float(np.linalg.norm(E @ c - Z)), c

    r = minimize_scalar(lambda om: resid(om)[0] ** 2, bounds=(omega * (1 - search), omega * (1 + search)),
                        method="bounded", options=dict(xatol=1e-12 * omega))
    om = float(r.x)
    res, c = resid(om)
    Xi = np.empty((H + 1, Z.shape[1]), complex)
    Xi[0] = c[0]
    Xi[1:] = 0.5 * (c[1::2] - 1j * c[2::2])
    osc = np.linalg.norm(Z - Z.mean(axis=0))
    return Xi * scale, om, res / osc if osc > 0 else math.inf


def _odd(problem: BranchProblem) -> bool:
    """Whether the nonlinear force is odd, f(-ξ, -ξ̇, -ξ̈) = -f(ξ, ξ̇, ξ̈) (then ξ → -ξ maps orbits onto orbits)."""
    rng = np.random.default_rng(1)
    xi, v, a = (rng.normal(size=problem.n_dof) / problem.dof_scale * problem.length for _ in range(3))
    if problem.gap > 0:
        xi = xi * (3 * problem.gap / problem.length)
    f1, f2 = problem.force(xi, v, a), problem.force(-xi, -v, -a)
    return bool(np.abs(f1 + f2).max() <= 1e-9 * max(np.abs(f1).max(), 1e-300))


def _canonical(hb: HarmonicBalance, y: np.ndarray, odd: bool) -> np.ndarray:
    """The mirror image of y with a·Ξ_0 ≥ 0 (a: the spring vector, else the tip) when the force is odd."""
    if not odd:
        return y
    p = hb.problem
    a = p.spring.vector if p.spring is not None else p.tip
    if float(hb.xi(y)[0].real @ a) < 0:
        y = y.copy()
        y[: hb.size] *= -1
    return y


@one_blas_thread
def seed_orbit(problem: BranchProblem, speed: float, state: np.ndarray, period: float, harmonics: int, *,
               fit_periods: int = FIT_PERIODS, newton_tol: float = 1e-10, max_iter: int = 30, n_time=None,
               freeplay: str = "exact", samples=None):
    """The harmonic-balance orbit of the marched attractor through the full ``state`` at ``speed`` (module
    docstring, step 2).  ``samples`` (ξ at the steps up to ``state``, ``MarchedRun.xi``): fitted when they span
    ``fit_periods`` periods, else the orbit is marched on from ``state`` by the problem's map.  Returns
    (hb, y, message): y None when the seed is not accepted."""
    from ..floquet import march

    sy = problem.system(speed)
    n = int(math.ceil(fit_periods * period / sy.dt)) + 1
    if samples is not None and len(samples) >= n:  # the record's last steps, read backwards in time from
        xi, dt = np.asarray(samples, float)[::-1][:n], -sy.dt  # ``state``: the phase of the orbit at ``state``
    else:
        xi, dt = march(problem, speed, state, n)[:, problem.displacement], sy.dt
    hb0 = HarmonicBalance(problem, harmonics, 2 * np.pi / period, speed, n_time=n_time, freeplay=freeplay)
    Xi, om, res = fit_orbit(xi, dt, 2 * np.pi / period, harmonics, hb0.s)
    hb = HarmonicBalance(problem, harmonics, om, speed, n_time=n_time, freeplay=freeplay)
    y0 = hb.to_y(Xi, om, speed)
    e = np.zeros(y0.size)
    e[-1] = 1.0
    y, ok, it, _ = _newton(hb, y0, _phase_gradient(hb, y0), e, speed / hb.speed_ref, newton_tol, max_iter)
    if not ok:
        return hb, None, f"Newton did not converge from the fit (fit residual {res:.1e})"
    a0, a1 = hb.tip_rms(y0), hb.tip_rms(y)
    d_amp = abs(a1 / a0 - 1) if a0 > 0 else math.inf
    d_om = abs(hb.omega(y) / om - 1)
    if d_amp > SEED_TOL or d_om > SEED_TOL:
        return hb, None, (f"Newton went to another orbit: amplitude {d_amp:.1%}, frequency {d_om:.1%} off the fit "
                          f"(fit residual {res:.1e})")
    return hb, y, f"seeded in {it} Newton iterations (fit residual {res:.1e}, amplitude {d_amp:.1e}, " \
                  f"frequency {d_om:.1e} from the fit)"


def _features(hb: HarmonicBalance, y: np.ndarray) -> np.ndarray:
    """Phase-invariant features of the orbit y: Ξ_0 and |Ξ_k| per DOF, scaled (the same scale for every balance
    of one problem)."""
    Z = hb.unpack(y[: hb.size])
    return np.concatenate([Z[0].real, np.abs(Z[1:]).ravel()])


@dataclass(kw_only=True, eq=False)
class _Known:
    """A branch with its features precomputed (for :func:`same_orbit_on`)."""

    branch: Branch
    index: int = -1  #: its index among the branches of the result
    U: np.ndarray = field(init=False)
    om: np.ndarray = field(init=False)
    F: np.ndarray = field(init=False)

    def __post_init__(self):
        hb = self.branch.hb
        self.U = np.array([hb.speed(p.y) for p in self.branch.points])
        self.om = np.array([hb.omega(p.y) for p in self.branch.points])
        self.F = np.array([_features(hb, p.y) for p in self.branch.points])


def same_orbit_on(known, hb: HarmonicBalance, y: np.ndarray, cand_tol: float = 0.05, tol: float = SAME_TOL):
    """Whether the orbit y lies on the branch ``known`` (a :class:`Branch` or its precomputed form), module
    docstring step 3.  Returns the branch's orbit there (its ``hb``'s unknowns) or None."""
    k = known if isinstance(known, _Known) else _Known(branch=known)
    if k.U.size < 2 or k.branch.hb.H != hb.H:
        return None
    U, om, F = hb.speed(y), hb.omega(y), _features(hb, y)
    nF = max(np.linalg.norm(F), 1e-300)
    seg = np.flatnonzero((k.U[:-1] - U) * (k.U[1:] - U) <= 0)
    for i in seg:
        den = k.U[i + 1] - k.U[i]
        t = (U - k.U[i]) / den if den != 0 else 0.5
        Fi = k.F[i] + t * (k.F[i + 1] - k.F[i])
        oi = k.om[i] + t * (k.om[i + 1] - k.om[i])
        if np.linalg.norm(Fi - F) > cand_tol * nF or abs(oi / om - 1) > 0.2 * cand_tol:
            continue
        a, b = k.branch.points[i].y, k.branch.points[i + 1].y
        z = k.branch.solve(a + t * (b - a), U)
        if z is None:
            continue
        hz = k.branch.hb
        if np.linalg.norm(_features(hz, z) - F) <= tol * nF and abs(hz.omega(z) / om - 1) <= tol:
            return z
    return None
