"""Freeplay studies on an imported aircraft in the project's time-stepping scheme (docs/nastran.md).

The modal equations of a :class:`~wingstore.nastran.freeplay.SpringSystem` (Roger's approximation of the deck's
lattice forces, module docstring of :mod:`wingstore.nastran.timedomain`) are written as the project's one linear
system, the implicit-midpoint map L1 xⁿ⁺¹ = L0 xⁿ + S f^{n+½} (``wingstore.coupling.DiscreteSystem``), with the
state x = (η̇, η, x_1 … x_L) — velocities, modal displacements, one vector of lag states a lag:

    E ẋ = A x + B f,   E = diag(M̄, I, I …),   M̄ = M − q (b/V)² A2,
    A = [[−C̄, −K̄₀, q A_{2+1} … q A_{2+L}], [I, 0, 0 …], [I, 0, −(V/b) β_j I]],   B = [I, 0, 0]ᵀ,
    L1 = E − ½Δt A,   L0 = E + ½Δt A,   S = Δt B,

C̄ = C − q (b/V) A1 and K̄₀ = K − k a aᵀ − q A0: the named spring taken out of the modes' stiffness, and put back
through its freeplay law as the project's :class:`~wingstore.analysis.branches.GapSpring` (f = −a f_s(aᵀη),
stiffness k, gap δ) — the same force as the modes' linear spring plus
:func:`~wingstore.nastran.freeplay.freeplay_correction`. Δt is one time step for all speeds (the aerodynamics
are continuous in time here, not the built-in wing's lattice with Δt = Δx/U): :func:`time_step` puts
``steps_per_period`` (default 40) steps in the period of the highest structural frequency kept.

On this map run the built-in wing's studies: the harmonic balance of the map with pseudo-arclength continuation
and Floquet multipliers by Hill's method (:func:`branches_hb`, ``wingstore.analysis.branches``), and a time march
of many cases at once (:func:`march_cases`: the implicit-midpoint step of ``wingstore.analysis.scheme`` with the
piecewise-linear spring solved exactly, vectorised over the cases), behind :func:`sweep` and :func:`basins`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config import ConfigError

__all__ = ["time_step", "discrete_system", "aircraft_problem", "branches_hb", "AircraftMarch", "march_cases",
           "lco_record_metrics", "sweep", "basins", "clearance", "study_summary", "STUDIES", "STEPS_PER_PERIOD",
           "MAX_SPRING_OVER_GAP"]

#: time steps in the period of the highest structural frequency kept (the midpoint rule's phase error
#: (ωΔt)²/12 is 2e-3 there, and (f/f_max)² of that at a lower frequency f)
STEPS_PER_PERIOD = 40
#: a march whose spring deflection exceeds this many gaps is stopped as diverged
MAX_SPRING_OVER_GAP = 1e3


def _check_positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected a number (got {value!r})") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(f"{name}: must be positive (got {value!r})")
    return v


def time_step(sysm, steps_per_period: int = STEPS_PER_PERIOD) -> float:
    """Δt [s]: ``steps_per_period`` steps in the period of the highest natural frequency of (K, M) — the
    structure with the spring engaged, the highest mode kept."""
    import scipy.linalg as sla

    if int(steps_per_period) < 4:
        raise ConfigError(f"steps_per_period: at least 4 (got {steps_per_period})")
    w2 = sla.eigh(sysm.K, sysm.M, eigvals_only=True)
    f_max = math.sqrt(max(float(w2.max()), 0.0)) / (2 * math.pi)
    if not f_max > 0:
        raise ConfigError("steps_per_period: the modes kept have no elastic frequency to resolve")
    return 1.0 / (int(steps_per_period) * f_max)


def discrete_system(sysm, speed: float, dt: float, density: float | None = None):
    """The implicit-midpoint map of ``sysm`` at ``speed`` [m/s] (module docstring): a
    :class:`~wingstore.coupling.DiscreteSystem` given by its matrices, the named spring left out of K.

    Parameters
    ----------
    sysm : SpringSystem
        The aircraft's modal model with its spring (``wingstore.nastran.freeplay.spring_system``).
    speed : float
        Flight speed V [m/s].
    dt : float
        Time step Δt [s] (:func:`time_step`).
    density : float, optional
        Air density [kg/m³] (default the file's RHOREF).
    """
    from ..coupling import DiscreteSystem

    V = _check_positive("speed", speed)
    dt = _check_positive("dt", dt)
    rho = sysm.rhoref if density is None else _check_positive("density", density)
    rfa = sysm.rfa
    n = sysm.M.shape[0]
    L = len(rfa.lags)
    b = 0.5 * rfa.refc
    q = 0.5 * rho * V * V
    Mb = sysm.M - q * (b / V) ** 2 * rfa.A[2]
    Cb = sysm.C - q * (b / V) * rfa.A[1]
    K0 = sysm.K - sysm.stiffness * np.outer(sysm.a, sysm.a) - q * rfa.A[0]
    N = n * (2 + L)
    vel, dis = slice(0, n), slice(n, 2 * n)
    E = np.eye(N)
    E[vel, vel] = Mb
    A = np.zeros((N, N))
    A[vel, vel], A[vel, dis] = -Cb, -K0
    A[dis, vel] = np.eye(n)
    for j, beta in enumerate(rfa.lags):
        lag = slice((2 + j) * n, (3 + j) * n)
        A[vel, lag] = q * rfa.A[3 + j]
        A[lag, vel] = np.eye(n)
        A[lag, lag] = -(V / b) * float(beta) * np.eye(n)
    S = np.zeros((N, n))
    S[vel] = dt * np.eye(n)
    return DiscreteSystem(speed=V, dt=dt, L1=E - 0.5 * dt * A, L0=E + 0.5 * dt * A, S=S)


def aircraft_problem(sysm, gap: float, *, dt: float | None = None, density: float | None = None,
                     flutter_speeds=None):
    """The :class:`~wingstore.analysis.branches.BranchProblem` of ``sysm`` with its spring's freeplay gap δ [m].

    ξ = η (the modal displacements), the spring a :class:`~wingstore.analysis.branches.GapSpring` (k, a, δ); the
    outputs are the spring's deflection x_s = a·η over the gap (``tip`` = a, ``length`` = δ: the Dataset's
    ``w_tip_*_over_h`` are x_s/δ, renamed by :func:`branches_hb`). ``flutter_speeds`` [m/s], if given, are
    scanned for the linear flutter speed with the spring engaged: the first where the largest growth of the
    continuous state space (``SpringSystem.growth``) turns positive, refined to zero growth by Brent's method.
    """
    from ..analysis.branches import BranchProblem, GapSpring

    gap = _check_positive("gap", gap)
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    if density is not None:
        _check_positive("density", density)
    n = sysm.M.shape[0]
    L = len(sysm.rfa.lags)
    a = np.asarray(sysm.a, float)
    scale = float(np.abs(a).max())
    if not scale > 0:
        raise ConfigError("spring: the spring does not deflect in any mode kept (its participation is zero)")
    uf = ff = None
    if flutter_speeds is not None:
        uf, ff = _engaged_flutter(sysm, flutter_speeds, density)
    return BranchProblem(
        n_dof=n, state_size=n * (2 + L), displacement=np.arange(n, 2 * n), velocity=np.arange(n),
        system_at=lambda U: discrete_system(sysm, U, dt, density),
        spring=GapSpring(stiffness=float(sysm.stiffness), vector=a, gap=gap), tip=a, length=gap,
        dof_scale=np.full(n, 1.0 / scale), flutter_speed=uf, flutter_frequency_hz=ff,
        attrs=dict(gap_m=gap, dt_s=dt, density_kg_m3=float(density or sysm.rhoref),
                   spring_stiffness=float(sysm.stiffness), n_modes=n))


def _engaged_flutter(sysm, speeds, density):
    """(V_f [m/s], f_f [Hz]) of the spring-engaged continuous state space over ``speeds``, or (None, None)."""
    from scipy.optimize import brentq

    from .timedomain import state_space

    v = np.asarray(speeds, float)
    g = np.array([sysm.growth(float(x), 1.0, density) for x in v])
    up = np.flatnonzero((g[:-1] <= 0) & (g[1:] > 0))
    if up.size == 0:
        return None, None
    i = int(up[0])
    uf = float(brentq(lambda x: sysm.growth(x, 1.0, density), v[i], v[i + 1], xtol=1e-6))
    e = np.linalg.eigvals(state_space(sysm.M, sysm.K, sysm.C, sysm.rfa, uf, density or sysm.rhoref).S)
    return uf, float(abs(e[np.argmax(e.real)].imag) / (2 * np.pi))


#: the branch Dataset's wing names -> the aircraft's (the outputs are the spring's deflection over the gap)
_RENAME = {"w_tip_rms_over_h": "spring_rms_over_gap", "w_tip_peak_over_h": "spring_peak_over_gap",
           "w_tip_mean_over_h": "spring_mean_over_gap", "fold_w_tip_rms_over_h": "fold_spring_rms_over_gap",
           "bifurcation_w_tip_rms_over_h": "bifurcation_spring_rms_over_gap",
           "grazing_w_tip_rms_over_h": "grazing_spring_rms_over_gap"}


def branches_hb(sysm, gap: float, speed_range, harmonics: int = 9, *, dt: float | None = None,
                density: float | None = None, starts=("engaged", "inside"), stability: bool = True,
                seed_speeds=None, seed_x0=(1.5, 3.0, 6.0), seed_duration: float = 20.0, **continuation):
    """LCO branches of the aircraft's map in the flight speed, with Floquet stability, as an xarray Dataset.

    The harmonic balance of ``wingstore.analysis.branches`` on :func:`aircraft_problem`: the onsets of the rest
    points with the spring engaged on a gap edge (where a static load holds one) and inside the gap (the
    spring-free system about η = 0), each continued over ``speed_range`` (V_min, V_max) [m/s] with ``harmonics``
    H, every point's Floquet multipliers by Hill's method (the onsets scanned every 1 m/s of the range, then
    refined; the engaged flutter speed, ``flutter_speed_m_s``, scanned from V_min to 2 V_max). ``continuation`` goes
    to ``continue_branch`` (``max_points``, ``ds_max``, …).

    ``seed_speeds`` [m/s]: also continue, both ways in speed, every periodic attractor of a march at these speeds
    from the spring deflected ``seed_x0`` gaps (``seed_duration`` s each; :func:`march_cases`, all at once) that
    lies on no branch yet (``wingstore.analysis.branches.seeded``); the Dataset then has the ``marched`` records
    and the branch each lies on.

    Returns the Dataset of ``branches_dataset`` with the spring's deflection over the gap
    (``spring_rms_over_gap``, ``spring_peak_over_gap``, …) in place of the wing's tip deflection, and no store
    pitch (``beta_*`` dropped).
    """
    import time

    from ..analysis.branches import branches_dataset, trace_branches

    t0 = time.perf_counter()
    try:
        lo, hi = (float(v) for v in speed_range)
    except (TypeError, ValueError):
        raise ConfigError(f"speed_range: need two numbers (got {speed_range!r})") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ConfigError(f"speed_range: need 0 < lo < hi (got {lo:g}, {hi:g})")
    if not (isinstance(harmonics, (int, np.integer)) and 1 <= int(harmonics) <= 60):
        raise ConfigError(f"harmonics: an integer in [1, 60] (got {harmonics!r})")
    problem = aircraft_problem(sysm, gap, dt=dt, density=density, flutter_speeds=np.linspace(lo, 2 * hi, 81))
    branches, onsets = trace_branches(problem, (lo, hi), int(harmonics), starts=tuple(starts), stability=stability,
                                      onset_range=(lo, hi), **continuation)
    orbits = None
    if seed_speeds is not None:
        from ..analysis.branches.seeded import seeded_branches

        runs = _marched_runs(sysm, problem, seed_speeds, seed_x0, seed_duration, density)
        new, orbits, bands = seeded_branches(problem, runs, int(harmonics), (lo, hi), known=branches,
                                             stability=stability, **continuation)
        branches = branches + new
    for br in branches:  # the points inside the range asked for
        def inside(y, hb=br.hb):
            return lo <= hb.speed(y) <= hi

        br.points = [p for p in br.points if inside(p.y)]
        br.folds = [f for f in br.folds if inside(f.y)]
        br.bifurcations = [b for b in br.bifurcations if inside(b["point"].y)]
        br.grazing = [g for g in br.grazing if inside(g["point"].y)]
    ds = branches_dataset(problem, branches, onsets)
    if orbits is not None:
        from ..analysis.branches.seeded import add_march

        add_march(ds, orbits, bands)
        ds = ds.rename({k: k.replace("w_tip_rms_over_h", "spring_rms_over_gap") for k in ds.variables
                        if k.startswith("marched_") and "w_tip_rms_over_h" in k})
    ds = ds.drop_vars([k for k in ds.data_vars if k.startswith(("beta_", "fold_beta"))])
    ds = ds.rename({k: v for k, v in _RENAME.items() if k in ds.variables})
    for k in ("spring_rms_over_gap", "spring_peak_over_gap", "spring_mean_over_gap"):
        ds[k].attrs["long_name"] = ds[k].attrs["long_name"].replace("wing-tip displacement", "spring deflection "
                                                                    "x_s = a.eta").replace("plate thickness h", "gap")
    ds.attrs.update(speed_min_m_s=lo, speed_max_m_s=hi, seconds=time.perf_counter() - t0,
                    model="imported aircraft: Roger's approximation of the lattice forces on the file's panels, "
                          "implicit-midpoint map with a fixed time step (wingstore.nastran.studies)")
    return ds


def _marched_runs(sysm, problem, speeds, x0_over_gap, duration, density):
    """The seeds' records (``seeding.MarchedRun``) from :func:`march_cases`: every speed × initial deflection."""
    from ..analysis.branches.seeding import MarchedRun

    speeds = np.atleast_1d(np.asarray(speeds, float))
    x0 = np.atleast_1d(np.asarray(x0_over_gap, float))
    S, X = (v.ravel() for v in np.meshgrid(speeds, x0, indexing="ij"))
    gap = problem.gap
    dt = problem.system(float(speeds[0])).dt
    run = march_cases(sysm, S, gap, _initial(sysm, X, gap), duration, dt=dt, density=density)
    return [MarchedRun(speed=float(S[c]), ic=f"x0={X[c]:g}", dt=dt, tip_over_h=run.spring[c] / gap, beta_deg=None,
                       final_state=run.final[c] if run.status[c] == "ok" else None, status=str(run.status[c]))
            for c in range(S.size)]


# --------------------------------------------------------------------------------------------- the march


@dataclasses.dataclass(frozen=True, eq=False)
class AircraftMarch:
    """Marched cases: ``spring`` (n_cases, n_samples) the spring deflection x_s [m] every ``every`` steps of
    ``dt`` [s], from t = 0; ``status`` per case ("ok" or "diverged": |x_s| above ``MAX_SPRING_OVER_GAP`` gaps or
    not finite, its record NaN from there); ``final`` (n_cases, state) the last state; ``speed``, ``gap`` per case."""

    spring: np.ndarray
    dt: float
    every: int
    status: np.ndarray
    final: np.ndarray
    speed: np.ndarray
    gap: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return np.arange(self.spring.shape[1]) * self.dt * self.every


def _solve_spring(s_lin, c, k, gap):
    """s + c f_s(s) = s_lin for the continuous freeplay law f_s (``FreeplayLaw``'s: k (s − δ) above δ, 0 inside,
    k (s + δ) below −δ), exactly, piece by piece (1 + c k > 0: one root)."""
    ck = c * k
    up = (s_lin + ck * gap) / (1 + ck)
    dn = (s_lin - ck * gap) / (1 + ck)
    return np.where(s_lin > gap, up, np.where(s_lin < -gap, dn, s_lin))


def march_cases(sysm, speeds, gaps, eta0, duration: float, *, dt: float | None = None, density: float | None = None,
                every: int = 1, systems=None) -> AircraftMarch:
    """March many cases of ``sysm`` at once by the implicit-midpoint map of :func:`discrete_system`.

    The step is ``wingstore.analysis.scheme.MidpointStep``'s, xⁿ⁺¹ = Φxⁿ + Γf with f = −a f_s(s) at the midpoint
    spring deflection s = a·½(ηⁿ + ηⁿ⁺¹): f lies along a, so the step is the scalar equation s + c f_s(s) = s_lin
    (c = ½ a·Γ_d a, s_lin the midpoint deflection of the linear step), solved exactly on the law's linear pieces —
    the same discrete solution as the reference step solved to round-off. Cases are grouped by speed (one Φ
    each), every case one (1, N) × (N, N) product a step, stacked: a case's result does not depend on the
    cases marched beside it, bit for bit.

    Parameters
    ----------
    speeds, gaps : array_like (n_cases,)
        Flight speed [m/s] and freeplay gap δ [m] of each case (broadcast together with ``eta0``'s rows).
    eta0 : array_like (n_cases, n_modes) or (n_modes,)
        Initial modal displacements (velocities and lag states zero).
    duration : float
        [s]; ``every``: keep every n-th sample.
    systems : dict, optional
        {speed: DiscreteSystem} already built (else built here with ``dt`` and ``density``).
    """
    from ..nonlinear import FreeplayLaw

    duration = _check_positive("duration", duration)
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    n = sysm.M.shape[0]
    eta0 = np.atleast_2d(np.asarray(eta0, float))
    speeds, gaps = np.broadcast_arrays(np.asarray(speeds, float).ravel(), np.asarray(gaps, float).ravel())
    m = max(speeds.size, eta0.shape[0])
    speeds, gaps = np.broadcast_to(speeds, (m,)).copy(), np.broadcast_to(gaps, (m,)).copy()
    eta0 = np.broadcast_to(eta0, (m, n))
    for name, v in (("speed", speeds), ("gap", gaps)):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise ConfigError(f"{name}: every value must be positive (got {v[~(np.isfinite(v) & (v > 0))][0]!r})")
    if eta0.shape[1] != n:
        raise ConfigError(f"eta0: {n} modal displacements a case (got {eta0.shape[1]})")
    k = float(sysm.stiffness)
    law = FreeplayLaw(stiffness=k)  # the law the branches use (GapSpring's); _solve_spring inverts it
    a = np.asarray(sysm.a, float)
    n_steps = int(math.ceil(duration / dt))
    every = int(every)
    n_rec = n_steps // every + 1
    size = n * (2 + len(sysm.rfa.lags))
    rec = np.full((m, n_rec), np.nan)
    final = np.full((m, size), np.nan)
    status = np.full(m, "ok", dtype=object)
    dis = slice(n, 2 * n)
    systems = {} if systems is None else dict(systems)
    for U in np.unique(speeds):
        idx = np.flatnonzero(speeds == U)
        sy = systems.get(float(U)) or discrete_system(sysm, float(U), dt, density)
        Phi, Gam = sy.Phi, sy.Gamma
        Ga = Gam @ a  # the state's response to a unit force along a
        c = 0.5 * float(a @ Ga[dis])
        if not 1 + c * k > 0:
            raise ConfigError(f"dt: the step's spring equation has no unique root at {U:g} m/s (1 + c k <= 0)")
        PhiT = np.ascontiguousarray(Phi.T)
        g = gaps[idx]
        X = np.zeros((idx.size, size))
        X[:, dis] = eta0[idx]
        alive = np.ones(idx.size, bool)

        def spring(X):  # x_s = a·η of each case (a row-wise sum: the same bits whatever the batch)
            return np.sum(X[:, dis] * a, axis=1)

        rec[idx, 0] = spring(X)
        for step in range(1, n_steps + 1):
            # one (1, N) @ (N, N) product a case, stacked: each case's bits do not depend on the batch's size
            Xl = np.matmul(X[:, None, :], PhiT)[:, 0]
            s_lin = 0.5 * (spring(X) + spring(Xl))
            s = _solve_spring(s_lin, c, k, g)
            fs = law.force(s, g)
            X = Xl - fs[:, None] * Ga[None, :]
            if step % every == 0:
                xs = spring(X)
                bad = ~(np.isfinite(xs) & (np.abs(xs) <= MAX_SPRING_OVER_GAP * g)) & alive
                if bad.any():
                    alive &= ~bad
                    X[bad] = 0.0
                rec[idx[alive], step // every] = xs[alive]
        final[idx[alive]] = X[alive]
        status[idx[~alive]] = "diverged"
    return AircraftMarch(spring=rec, dt=dt, every=every, status=status, final=final, speed=speeds, gap=gaps)


def lco_record_metrics(x_over_gap: np.ndarray, dt: float, window: float = 0.25) -> dict:
    """What a march's record of the spring deflection (over the gap) settles to: over its last ``window``, the
    class of ``wingstore.analysis.branches.seeding.periodicity`` (rest, periodic, aperiodic; its transient told
    apart as decaying or growing by the swing of the window before),
    the amplitude (half the peak-to-peak), the mean, the rms about the mean and the frequency [Hz] from the
    mean crossings."""
    from ..analysis.branches.seeding import periodicity

    x = np.asarray(x_over_gap, float)
    x = x[np.isfinite(x)]
    if x.size < 16:
        return dict(kind="diverged", amplitude=math.nan, mean=math.nan, rms=math.nan, frequency_hz=math.nan)
    kind, _, period, _ = periodicity(x, None, dt, window)
    start = int((1 - window) * x.size)
    w = x[start:]
    if kind == "transient":  # which way: the last window's swing against the one before it
        before = x[max(0, start - w.size):start]
        kind = "decaying" if np.ptp(w) < np.ptp(before) else "growing"
    y = w - w.mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if up.size >= 2:
        tc = up + (-y[up]) / (y[up + 1] - y[up])
        f = float((up.size - 1) / ((tc[-1] - tc[0]) * dt))
    else:
        f = math.nan
    return dict(kind=kind, amplitude=0.5 * float(np.ptp(w)), mean=float(w.mean()), rms=float(np.sqrt(np.mean(y * y))),
                frequency_hz=f if kind != "rest" else math.nan)


def _initial(sysm, x0_over_gap, gap):
    """The minimum-norm modal displacement with the spring deflected x0 gaps (as ``freeplay-lco --x0``)."""
    a = np.asarray(sysm.a, float)
    return (np.asarray(x0_over_gap, float) * gap)[:, None] * (a / float(a @ a))[None, :]


def sweep(sysm, speeds, gaps, x0_over_gap=(5.0,), duration: float = 20.0, *, dt: float | None = None,
          density: float | None = None, window: float = 0.25):
    """A sweep of the aircraft's march over speeds × gaps × initial deflections, as an xarray Dataset.

    Each case starts from the spring deflected ``x0_over_gap`` gaps along its participation (the minimum-norm
    modal displacement that gives it), marches ``duration`` [s] (:func:`march_cases`, all cases at once) and is
    measured over the last ``window`` of its record (:func:`lco_record_metrics`). Dimensions ``speed``, ``gap``,
    ``ic``; every variable has ``units`` and ``long_name``.
    """
    import xarray as xr

    speeds = np.atleast_1d(np.asarray(speeds, float))
    gaps = np.atleast_1d(np.asarray(gaps, float))
    x0 = np.atleast_1d(np.asarray(x0_over_gap, float))
    for name, v in (("speeds", speeds), ("gaps", gaps)):
        if v.size == 0 or not np.all(np.isfinite(v) & (v > 0)):
            raise ConfigError(f"{name}: every value must be positive (got {v.tolist()!r})")
    if x0.size == 0 or not np.all(np.isfinite(x0)):
        raise ConfigError(f"x0_over_gap: finite values (got {x0.tolist()!r})")
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    S, G, X = np.meshgrid(speeds, gaps, x0, indexing="ij")
    eta0 = _initial(sysm, X.ravel(), G.ravel())
    run = march_cases(sysm, S.ravel(), G.ravel(), eta0, duration, dt=dt, density=density)
    shape = S.shape
    out = {k: np.full(shape, np.nan) for k in ("amplitude", "mean", "rms", "frequency_hz")}
    kind = np.empty(shape, dtype=object)
    for i, idx in enumerate(np.ndindex(shape)):
        if run.status[i] != "ok":
            kind[idx] = "diverged"
            continue
        mtr = lco_record_metrics(run.spring[i] / G.ravel()[i], dt, window)
        kind[idx] = mtr.pop("kind")
        for k2, v in mtr.items():
            out[k2][idx] = v
    dims = ("speed", "gap", "ic")
    ds = xr.Dataset(coords={"speed": ("speed", speeds, dict(units="m/s", long_name="flight speed")),
                            "gap": ("gap", gaps, dict(units="m", long_name="freeplay gap delta")),
                            "ic": ("ic", x0, dict(units="1", long_name="initial spring deflection / gap"))})
    ds["amplitude_over_gap"] = (dims, out["amplitude"], dict(units="1", long_name="spring deflection: half the "
                                                             "peak-to-peak over the last window / gap"))
    ds["mean_over_gap"] = (dims, out["mean"], dict(units="1", long_name="mean spring deflection / gap"))
    ds["rms_over_gap"] = (dims, out["rms"], dict(units="1", long_name="spring deflection rms about its mean / gap"))
    ds["frequency_hz"] = (dims, out["frequency_hz"], dict(units="Hz", long_name="frequency from the mean crossings"))
    ds["status"] = (dims, kind.astype(str), dict(units="1", long_name="rest | periodic | decaying | growing | "
                                                 "aperiodic | diverged (wingstore.analysis.branches.seeding."
                                                 "periodicity)"))
    ds.attrs.update(duration_s=float(duration), dt_s=dt, window=float(window), n_modes=int(sysm.M.shape[0]),
                    density_kg_m3=float(density or sysm.rhoref), spring_stiffness=float(sysm.stiffness),
                    scheme="implicit midpoint, exact piecewise-linear spring (wingstore.nastran.studies)")
    return ds


def basins(sysm, speed: float, gap: float, amplitudes, modes=None, duration: float = 20.0, *,
           dt: float | None = None, density: float | None = None, window: float = 0.25, same_tol: float = 0.02):
    """The attractor reached from each point of a grid of initial amplitudes of two modes, as an xarray Dataset.

    ``modes`` (i, j): the two modal coordinates set at t = 0 (default the two in which the spring participates
    most), each over ``amplitudes`` × δ/|a_i| (so a unit amplitude of either deflects the spring by one gap);
    every point is marched ``duration`` s (:func:`march_cases`, the grid at once) and classed: ``rest``, an
    attractor index (``attractor`` ≥ 0: periodic records whose amplitude and frequency agree within
    ``same_tol`` relative are the same attractor, numbered by amplitude), or -1 (decaying, growing,
    aperiodic, diverged: ``kind`` says which).
    """
    import xarray as xr

    speed, gap = _check_positive("speed", speed), _check_positive("gap", gap)
    amp = np.atleast_1d(np.asarray(amplitudes, float))
    if amp.size == 0 or not np.all(np.isfinite(amp)):
        raise ConfigError(f"amplitudes: finite values (got {amp.tolist()!r})")
    a = np.asarray(sysm.a, float)
    n = a.size
    if modes is None:
        modes = tuple(int(i) for i in np.argsort(-np.abs(a))[:2])
    if len(modes) != 2 or not all(0 <= int(i) < n for i in modes) or modes[0] == modes[1]:
        raise ConfigError(f"modes: two distinct mode indices in [0, {n - 1}] (got {modes!r})")
    i, j = (int(v) for v in modes)
    if a[i] == 0 or a[j] == 0:
        raise ConfigError(f"modes: the spring does not deflect in mode {i if a[i] == 0 else j}")
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    A1, A2 = np.meshgrid(amp, amp, indexing="ij")
    eta0 = np.zeros((A1.size, n))
    eta0[:, i] = A1.ravel() * gap / abs(a[i])
    eta0[:, j] = A2.ravel() * gap / abs(a[j])
    run = march_cases(sysm, speed, gap, eta0, duration, dt=dt, density=density)
    kinds, amps, freqs = [], np.full(A1.size, np.nan), np.full(A1.size, np.nan)
    for c in range(A1.size):
        if run.status[c] != "ok":
            kinds.append("diverged")
            continue
        mtr = lco_record_metrics(run.spring[c] / gap, dt, window)
        kinds.append(mtr["kind"])
        amps[c], freqs[c] = mtr["amplitude"], mtr["frequency_hz"]
    att = np.full(A1.size, -1, np.int64)
    found = []  # (amplitude, frequency) of each attractor
    for c in np.flatnonzero(np.array(kinds) == "periodic"):
        for q, (fa, ff) in enumerate(found):
            if abs(amps[c] / fa - 1) <= same_tol and abs(freqs[c] / ff - 1) <= same_tol:
                att[c] = q
                break
        else:
            found.append((amps[c], freqs[c]))
            att[c] = len(found) - 1
    order = np.argsort([f[0] for f in found]) if found else np.array([], int)
    remap = np.full(len(found) + 1, -1)
    remap[order] = np.arange(len(found))
    att = np.where(att >= 0, remap[att], -1)
    kind_arr = np.array(kinds, dtype=object)
    att = np.where(kind_arr == "rest", -2, att)
    shape = A1.shape
    dims = ("amplitude_1", "amplitude_2")
    ds = xr.Dataset(coords={
        "amplitude_1": ("amplitude_1", amp, dict(units="1",
                                                 long_name=f"initial mode {i} displacement x |a_{i}| / gap")),
        "amplitude_2": ("amplitude_2", amp, dict(units="1",
                                                 long_name=f"initial mode {j} displacement x |a_{j}| / gap"))})
    ds["attractor"] = (dims, att.reshape(shape), dict(units="1", long_name="attractor index by amplitude (>= 0), "
                                                      "-2 rest, -1 none settled (see kind)"))
    ds["kind"] = (dims, kind_arr.reshape(shape).astype(str), dict(units="1", long_name="rest | periodic | "
                                                                  "decaying | growing | aperiodic | diverged"))
    ds["amplitude_over_gap"] = (dims, amps.reshape(shape), dict(units="1", long_name="settled spring deflection, "
                                                                "half the peak-to-peak / gap"))
    ds["frequency_hz"] = (dims, freqs.reshape(shape), dict(units="Hz", long_name="settled frequency"))
    srt = [found[q] for q in order]
    ds["attractor_amplitude_over_gap"] = ("attractor_index", np.array([f[0] for f in srt], float),
                                          dict(units="1", long_name="each attractor's amplitude / gap"))
    ds["attractor_frequency_hz"] = ("attractor_index", np.array([f[1] for f in srt], float),
                                    dict(units="Hz", long_name="each attractor's frequency"))
    ds.attrs.update(speed_m_s=speed, gap_m=gap, modes=[i, j], duration_s=float(duration), dt_s=dt,
                    n_modes=int(n), density_kg_m3=float(density or sysm.rhoref))
    return ds


# --------------------------------------------------------------------------------------------- clearance


def _as_distribution(name: str, value):
    from ..clearance.spec import Distribution

    if isinstance(value, Distribution):
        return value
    v = _check_positive(name, value)
    return Distribution(name="uniform", params=(("low", v), ("high", v)))


def clearance(sysm, gap, limit: float, *, speeds=None, speed=None, samples: int = 32, sampler: str = "lhs",
              seed: int = 0, p_star: float = 0.05, x0_over_gap: float = 5.0, duration: float = 20.0,
              dt: float | None = None, density: float | None = None, window: float = 0.25):
    """Freeplay clearance of the aircraft's spring: the probability of an LCO above ``limit`` and the allowable
    freeplay, as an xarray Dataset — the sampling designs and estimators of ``wingstore.clearance.stats`` with
    the aircraft's march (:func:`march_cases`) as the evaluator.

    Parameters
    ----------
    gap : Distribution or float
        The freeplay gap δ [m or rad] (``wingstore.clearance.spec.Distribution``; a number: a point mass).
    limit : float
        The largest acceptable LCO amplitude of the spring deflection (half its peak-to-peak) [m or rad].
    speeds : array_like, optional
        Flight speeds [m/s], each a column of its own (the samples' gaps the same at every speed); or
    speed : Distribution, optional
        an uncertain flight speed, drawn with the gap (one column).
    samples, sampler, seed
        The design (``wingstore.clearance.stats.unit_samples``: ``lhs``, ``random`` or ``sobol``).
    p_star : float
        The allowable freeplay is the largest gap g with P(LCO amplitude > limit at gap g) < p_star.
    x0_over_gap, duration, window
        Each sample marches from the spring deflected ``x0_over_gap`` gaps, ``duration`` s, measured over the last
        ``window`` of its record (:func:`lco_record_metrics`). A record still growing or diverged counts as
        above any limit; one decaying or at rest as no LCO.

    Notes
    -----
    The freeplay law is homogeneous of degree one in (x_s, δ) and the start is given in gaps, so a sample's
    amplitude over its gap does not depend on the gap: sample i exceeds the limit at gap g iff g > g_i* =
    limit / (its amplitude over the gap), and the allowable freeplay is ``wingstore.clearance.stats.crossing`` of
    the g_i* (as ``wingstore clearance``'s ``allowable = "homogeneity"``).
    """
    import xarray as xr

    from ..clearance.spec import SAMPLERS
    from ..clearance.stats import crossing, probability, unit_samples

    limit = _check_positive("limit", limit)
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler: unknown sampler {sampler!r} (known: {', '.join(SAMPLERS)})")
    if not (isinstance(samples, (int, np.integer)) and samples >= 2):
        raise ConfigError(f"samples: an integer >= 2 (got {samples!r})")
    if not 0 < float(p_star) < 1:
        raise ConfigError(f"p_star: must lie in (0, 1) (got {p_star!r})")
    if (speeds is None) == (speed is None):
        raise ConfigError("speeds: give the fixed speeds or an uncertain speed (one of them)")
    gap_d = _as_distribution("gap", gap)
    if gap_d.support()[0] <= 0:
        raise ConfigError("gap: the distribution must stay positive (its support reaches 0)")
    replicates = 1
    if sampler == "sobol":
        replicates = 4
        if samples % replicates or (samples // replicates) & (samples // replicates - 1):
            raise ConfigError(f"samples: with sobol a multiple of 4 with a power of two a replicate (got {samples})")
    if speed is not None:
        speed_d = _as_distribution("speed", speed)
        if speed_d.support()[0] <= 0:
            raise ConfigError("speed: the distribution must stay positive")
        u, rep = unit_samples(int(samples), 2, sampler, int(seed), replicates)
        g = gap_d.ppf(u[:, 0])
        cols = [speed_d.ppf(u[:, 1])]
        col_names = np.array([math.nan])
    else:
        fixed = np.atleast_1d(np.asarray(speeds, float))
        if fixed.size == 0 or not np.all(np.isfinite(fixed) & (fixed > 0)):
            raise ConfigError(f"speeds: every value must be positive (got {fixed.tolist()!r})")
        u, rep = unit_samples(int(samples), 1, sampler, int(seed), replicates)
        g = gap_d.ppf(u[:, 0])
        cols = [np.full(g.size, v) for v in fixed]
        col_names = fixed
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    n = g.size
    S = np.concatenate(cols)
    G = np.tile(g, len(cols))
    run = march_cases(sysm, S, G, _initial(sysm, np.full(S.size, float(x0_over_gap)), G), duration,
                      dt=dt, density=density)
    amp = np.full(S.size, np.nan)
    kind = np.empty(S.size, dtype=object)
    for c in range(S.size):
        if run.status[c] != "ok":
            kind[c] = "diverged"
            continue
        m = lco_record_metrics(run.spring[c] / G[c], dt, window)
        kind[c], amp[c] = m["kind"], m["amplitude"]
    unbounded = np.isin(kind, ("growing", "diverged", "aperiodic"))
    none = np.isin(kind, ("rest", "decaying"))
    amp_over_gap = np.where(unbounded, np.inf, np.where(none, 0.0, amp))
    critical = np.where(amp_over_gap > 0, limit / np.where(amp_over_gap > 0, amp_over_gap, 1.0), np.inf)
    critical = np.where(np.isinf(amp_over_gap), 0.0, critical)
    hit = amp_over_gap * G > limit
    shape = (len(cols), n)
    p = np.array([probability(h, sampler, rep) for h in hit.reshape(shape)])
    allow = [crossing(c, sampler, rep, float(p_star)) for c in critical.reshape(shape)]
    nan = lambda v: math.nan if v is None else float(v)  # noqa: E731
    ds = xr.Dataset(coords={"column": ("column", col_names, dict(units="m/s", long_name="fixed flight speed of "
                                                                 "the column (NaN: the speed is uncertain)")),
                            "sample": ("sample", np.arange(n), dict(units="1", long_name="sample index"))})
    cs = ("column", "sample")
    ds["gap_m"] = ("sample", g, dict(units="m", long_name="the sample's freeplay gap delta (m or rad)"))
    ds["speed_m_s"] = (cs, S.reshape(shape), dict(units="m/s", long_name="the sample's flight speed"))
    ds["replicate"] = ("sample", rep, dict(units="1", long_name="scrambled Sobol replicate (0 otherwise)"))
    ds["amplitude_over_gap"] = (cs, amp_over_gap.reshape(shape),
                                dict(units="1", long_name="settled LCO amplitude (half the peak-to-peak) of the "
                                     "spring deflection / gap (0: none, inf: growing or diverged)"))
    ds["amplitude_m"] = (cs, (amp_over_gap * G).reshape(shape),
                         dict(units="m", long_name="settled LCO amplitude of the spring deflection (m or rad)"))
    ds["kind"] = (cs, kind.reshape(shape).astype(str), dict(units="1", long_name="what the record settled to "
                                                             "(lco_record_metrics)"))
    ds["critical_gap_m"] = (cs, critical.reshape(shape), dict(units="m", long_name="smallest gap at which the "
                                                              "sample's LCO exceeds the limit (homogeneity)"))
    for j, (key, what) in enumerate((("probability", "estimate"), ("probability_ci_low", "95 % interval, low"),
                                     ("probability_ci_high", "95 % interval, high"))):
        ds[key] = ("column", p[:, j], dict(units="1", long_name=f"P(LCO amplitude > limit): {what}"))
    for key in ("value", "ci_low", "ci_high"):
        ds[f"allowable_gap_{key}_m"] = ("column", np.array([nan(a[key]) for a in allow]),
                                        dict(units="m", long_name=f"allowable freeplay: the largest gap with P < "
                                                                  f"p_star ({key}; NaN: beyond every sample)"))
    ds.attrs.update(limit=limit, p_star=float(p_star), sampler=sampler, seed=int(seed), samples=int(samples),
                    gap_distribution=f"{gap_d.name} {dict(gap_d.params)}", x0_over_gap=float(x0_over_gap),
                    duration_s=float(duration), dt_s=dt, n_modes=int(sysm.M.shape[0]),
                    density_kg_m3=float(density or sysm.rhoref))
    if speed is not None:
        ds.attrs["speed_distribution"] = f"{speed_d.name} {dict(speed_d.params)}"
    return ds


# --------------------------------------------------------------------------------------------- command line

#: the studies ``wingstore freeplay-study`` runs on an aircraft
STUDIES = ("harmonic-balance", "sweep", "basins", "clearance")


def study_summary(ac, study: str, *, spring=None, grids=None, stiffness=None, gap: float, speed: float | None = None,
                  density: float | None = None, n_modes=None, modes=None, fictitious_mass: float = 0.0,
                  speed_range=None, n_speeds: int = 9, harmonics: int = 9, duration: float = 20.0,
                  x0: float = 5.0, amplitude_max: float = 5.0, n_grid: int = 5, limit: float | None = None,
                  gap_range=None, samples: int = 32, seed: int = 0, p_star: float = 0.05, out=None) -> dict:
    """What ``wingstore freeplay-study aircraft.nc STUDY ...`` runs and prints (docs/nastran.md): ``study`` one of
    :data:`STUDIES` on the aircraft's spring system (``spring_system``), its Dataset written atomically to
    ``out`` (NetCDF) if given. Every input is checked before any work.

    ``harmonic-balance``: :func:`branches_hb` over ``speed_range`` with ``harmonics``; ``sweep``: :func:`sweep`
    at ``n_speeds`` speeds over ``speed_range``, the gap ``gap``, from ``x0`` gaps; ``basins``: :func:`basins` at
    ``speed`` on an ``n_grid`` × ``n_grid`` grid of amplitudes 0…``amplitude_max``; ``clearance``:
    :func:`clearance` at ``speed`` with the gap uniform over ``gap_range`` (default ``gap``), ``samples`` Latin
    hypercube samples, the LCO amplitude ``limit`` [m or rad] and ``p_star``.
    """
    import time

    from .freeplay import spring_system

    t0 = time.perf_counter()
    if study not in STUDIES:
        raise ConfigError(f"study: unknown study {study!r} (known: {', '.join(STUDIES)})")
    gap = _check_positive("gap", gap)
    if study in ("basins", "clearance"):
        if speed is None:
            raise ConfigError(f"speed: {study} needs the airspeed [m/s]")
        speed = _check_positive("speed", speed)
    if density is not None:
        _check_positive("density", density)
    duration = _check_positive("duration", duration)
    if study in ("harmonic-balance", "sweep"):
        if speed_range is None:
            raise ConfigError(f"speed_range: {study} needs LO HI [m/s]")
        lo, hi = (float(v) for v in speed_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ConfigError(f"speed_range: need 0 < lo < hi (got {lo:g}, {hi:g})")
    if study == "harmonic-balance" and not (isinstance(harmonics, (int, np.integer)) and 1 <= harmonics <= 60):
        raise ConfigError(f"harmonics: an integer in [1, 60] (got {harmonics!r})")
    if study == "sweep" and not (isinstance(n_speeds, (int, np.integer)) and n_speeds >= 1):
        raise ConfigError(f"n_speeds: a positive integer (got {n_speeds!r})")
    if study == "basins":
        _check_positive("amplitude_max", amplitude_max)
        if not (isinstance(n_grid, (int, np.integer)) and 2 <= n_grid <= 200):
            raise ConfigError(f"n_grid: an integer in [2, 200] (got {n_grid!r})")
    gap_d = None
    if study == "clearance":
        if limit is None:
            raise ConfigError("limit: clearance needs the LCO amplitude limit [m or rad]")
        _check_positive("limit", limit)
        from ..clearance.spec import Distribution

        g_lo, g_hi = (gap, gap) if gap_range is None else (float(v) for v in gap_range)
        if not (math.isfinite(g_lo) and math.isfinite(g_hi) and 0 < g_lo <= g_hi):
            raise ConfigError(f"gap_range: need 0 < lo <= hi (got {g_lo:g}, {g_hi:g})")
        gap_d = Distribution(name="uniform", params=(("low", g_lo), ("high", g_hi)))
    if out is not None:
        from ..io.files import check_writable

        check_writable(out, what="out")
    sysm = spring_system(ac, spring, grids=grids, stiffness=stiffness, n_modes=n_modes, modes=modes,
                         fictitious_mass=fictitious_mass)
    summary = {"study": study, "modes": int(sysm.M.shape[0]), "spring_stiffness": sysm.stiffness, "gap": gap,
               "density_kg_m3": density or sysm.rhoref, "dt_s": time_step(sysm),
               "note": "implicit-midpoint map of Roger's approximation of the lattice forces on the file's panels "
                       "(no Mach number), the spring's freeplay law through its modal participation"}
    if study == "harmonic-balance":
        ds = branches_hb(sysm, gap, (lo, hi), int(harmonics), density=density)
        brs = []
        for i in range(ds.sizes.get("branch", 0)):
            n = int(ds["n_points"][i])
            brs.append({"start": str(ds["branch_start"].values[i]), "stop_reason": str(ds["stop_reason"].values[i]),
                        "speed_m_s": ds["speed_m_s"].values[i, :n].tolist(),
                        "spring_peak_over_gap": ds["spring_peak_over_gap"].values[i, :n].tolist(),
                        "frequency_hz": ds["frequency_hz"].values[i, :n].tolist(),
                        "stable": [bool(s) if u >= 0 else None for s, u in
                                   zip(ds["stable"].values[i, :n], ds["n_unstable"].values[i, :n])]})
        summary.update(harmonics=int(harmonics), branches=brs,
                       onset_inside_speed_m_s=float(ds["onset_inside_speed_m_s"]),
                       onset_engaged_speed_m_s=float(ds["onset_speed_m_s"]),
                       flutter_speed_m_s=float(ds["flutter_speed_m_s"]))
    elif study == "sweep":
        ds = sweep(sysm, np.linspace(lo, hi, int(n_speeds)), [gap], (float(x0),), duration, density=density)
        summary.update(speed_m_s=ds["speed"].values.tolist(), status=ds["status"].values[:, 0, 0].tolist(),
                       amplitude_over_gap=ds["amplitude_over_gap"].values[:, 0, 0].tolist(),
                       frequency_hz=ds["frequency_hz"].values[:, 0, 0].tolist())
    elif study == "basins":
        ds = basins(sysm, speed, gap, np.linspace(0.0, float(amplitude_max), int(n_grid)), duration=duration,
                    density=density)
        summary.update(speed_m_s=speed, modes_set=list(ds.attrs["modes"]), attractor=ds["attractor"].values.tolist(),
                       attractor_amplitude_over_gap=ds["attractor_amplitude_over_gap"].values.tolist(),
                       attractor_frequency_hz=ds["attractor_frequency_hz"].values.tolist())
    else:
        ds = clearance(sysm, gap_d, float(limit), speeds=[speed], samples=int(samples), seed=int(seed),
                       p_star=float(p_star), x0_over_gap=float(x0), duration=duration, density=density)
        summary.update(speed_m_s=speed, limit=float(limit), p_star=float(p_star), samples=int(samples),
                       probability=float(ds["probability"][0]),
                       probability_ci=[float(ds["probability_ci_low"][0]), float(ds["probability_ci_high"][0])],
                       allowable_gap_m=float(ds["allowable_gap_value_m"][0]),
                       allowable_gap_ci_m=[float(ds["allowable_gap_ci_low_m"][0]),
                                           float(ds["allowable_gap_ci_high_m"][0])])
    from .. import __version__

    ds.attrs.update(wingstore_version=__version__, study=study, source_deck=str(ac.attrs.get("source_deck", "")),
                    source_modes=str(ac.attrs.get("source_modes", "")),
                    spring=f"CELAS {spring}" if spring is not None else f"grids {list(grids)}",
                    modes_kept=str(list(modes) if modes is not None else (n_modes or "all")),
                    reference="docs/nastran.md, freeplay studies on an imported aircraft")
    if out is not None:
        from ..io.results import write_dataset

        summary["out"] = str(write_dataset(ds, out))
    summary["seconds"] = time.perf_counter() - t0
    return summary
