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
piecewise-linear spring solved exactly, vectorised over the cases), behind :func:`sweep` and :func:`basins`,
and :func:`clearance`.

The pieces: :mod:`.aircraft_map` (the map, Δt and the branch problem), :mod:`.aircraft_march` (the batched march,
its metrics, sweeps and basins), :mod:`.aircraft_clearance` (clearance); this module the branches and every name
of the three, so that ``wingstore.nastran.studies`` is the one place to import them from
(:func:`wingstore.nastran.summary.study_summary` is what ``wingstore freeplay-study`` runs).
"""

from __future__ import annotations

import numpy as np

from ..config import ConfigError
from .aircraft_clearance import clearance
from .aircraft_map import STEPS_PER_PERIOD, aircraft_problem, discrete_system, time_step
from .aircraft_march import (MAX_SPRING_OVER_GAP, AircraftMarch, _initial, basins, lco_record_metrics, march_cases,
                             sweep)

__all__ = ["time_step", "discrete_system", "aircraft_problem", "branches_hb", "AircraftMarch", "march_cases",
           "lco_record_metrics", "sweep", "basins", "clearance", "STEPS_PER_PERIOD",
           "MAX_SPRING_OVER_GAP"]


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

    from ..analysis.branches.dataset import MAX_HARMONICS, branches_dataset, clip_to_range, trace_branches
    from ..config import check_speed_range

    t0 = time.perf_counter()
    lo, hi = check_speed_range(speed_range)
    if not (isinstance(harmonics, (int, np.integer)) and 1 <= int(harmonics) <= MAX_HARMONICS):
        raise ConfigError(f"harmonics: an integer in [1, {MAX_HARMONICS}] (got {harmonics!r})")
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
    clip_to_range(branches, lo, hi)  # the points inside the range asked for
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
