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
its metrics, sweeps and basins), :mod:`.aircraft_clearance` (clearance); this module the branches and what
``wingstore freeplay-study`` runs (:func:`study_summary`), and every name of the three, so that
``wingstore.nastran.studies`` is the one place to import them from.
"""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError
from .aircraft_clearance import clearance
from .aircraft_map import STEPS_PER_PERIOD, _check_positive, aircraft_problem, discrete_system, time_step
from .aircraft_march import (MAX_SPRING_OVER_GAP, AircraftMarch, _initial, basins, lco_record_metrics, march_cases,
                             sweep)

__all__ = ["time_step", "discrete_system", "aircraft_problem", "branches_hb", "AircraftMarch", "march_cases",
           "lco_record_metrics", "sweep", "basins", "clearance", "study_summary", "STUDIES", "STEPS_PER_PERIOD",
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
