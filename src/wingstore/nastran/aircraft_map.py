"""The imported aircraft as the project's one linear system: the implicit-midpoint map of its modal equations with a
named spring, and its :class:`~wingstore.analysis.branches.BranchProblem` (docs/nastran.md, freeplay studies on an
imported aircraft; :mod:`wingstore.nastran.studies` has the formulation and the studies on it)."""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError

__all__ = ["time_step", "discrete_system", "aircraft_problem", "STEPS_PER_PERIOD"]

#: time steps in the period of the highest structural frequency kept (the midpoint rule's phase error
#: (ωΔt)²/12 is 2e-3 there, and (f/f_max)² of that at a lower frequency f)
STEPS_PER_PERIOD = 40


def _check_positive(name: str, value) -> float:
    """``value`` as a positive finite float, else a ConfigError naming ``name``."""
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
