"""Batched nonlinear time marching of eq 34: cases in, time histories out.

:func:`simulate` takes a batch of :class:`~wingstore.config.Case` (store span,
speed, gap, initial condition) and one :class:`~wingstore.config.Integrator`,
validates them, builds the linear system of every (store span, speed) group,
packs one :class:`~wingstore.analysis.engine.Problem` and marches it with the
compiled engine (``wingstore.analysis.engine``: the scheme, its batching and its
divergence rule are described there).  :func:`simulate_reference` marches one case
with a deliberately plain per-step NumPy loop of the same scheme: the independent
oracle of the tests and the benchmark's baseline.

What is refused, with the reason, before any work:

* a time step that does not resolve the structure: Δt = Δx/U must give at least
  :data:`STEPS_PER_PERIOD` steps per period of the fourth wing/store mode (the
  modes of the paper's Fig. 3, which carry every flutter and LCO it reports) —
  e.g. U ≥ 4.2 m/s at the paper's lattice;
* airspeeds beyond the incompressible lattice (Mach 0.3, ``wingstore.config.MAX_SPEED``);
* records that would not fit in memory (the estimate is in the message).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..config import (MAX_SPEED, Case, ConfigError, InitialCondition, Integrator, ModelConfig,
                      check_divergence_bound, check_value)
from ..coupling import DiscreteSystem, discrete_system, discrete_systems
from ..model import AeroelasticModel, build_model
from ..nonlinear import NonlinearForces, forces_of
from ..sizes import memory_limit
from ..threads import one_blas_thread
from . import engine
from .scheme import MidpointStep

__all__ = ["Case", "InitialCondition", "TimeHistories", "simulate", "simulate_reference", "STEPS_PER_PERIOD",
           "min_resolved_speed", "check_speed"]

log = logging.getLogger(__name__)

#: fewest time steps per period of the fourth wing/store mode the march accepts
STEPS_PER_PERIOD = 8


@dataclass(frozen=True, kw_only=True, eq=False)
class TimeHistories:
    """Per-case records (lists, since every case has its own Δt and length)."""

    cases: tuple[Case, ...]
    model: str  #: the named model (paper, converged) or custom
    integrator: Integrator
    time: list  #: [s] per case
    tip_over_h: list  #: w_tip/h
    tip_rate_over_h: list  #: ẇ_tip/h [1/s]
    beta_deg: list  #: the (first) store's pitch [deg]
    beta_rate_deg: list  #: [deg/s]
    accel: list  #: acceleration at (c, c/2) [m/s²]
    status: list  #: "ok" | "diverged"
    dt: np.ndarray
    record_every: int
    first_mode_hz: np.ndarray  #: (cases,) first wing/store natural frequency (the "too short" rule of the metrics)
    thickness: float  #: plate thickness h [m] (the records are over h)
    chord: float  #: root chord c [m]
    plate_theory: str = "von-karman"  #: the plate theory of the model (its validity range, ``lco.validity``)
    work: np.ndarray | None = None  #: (cases, 2) force and Jacobian evaluations
    final_state: np.ndarray | None = None  #: (cases, n) state at the end of each record
    lyapunov: np.ndarray | None = None  #: (cases,) largest Lyapunov exponent [1/s] (``wingstore.analysis.lyapunov``)
    lyapunov_error: np.ndarray | None = None  #: (cases,) its standard error [1/s]
    lyapunov_rounds: np.ndarray | None = None  #: (cases,) renormalisations the estimate used (its minimum:
    #: ``wingstore.analysis.lyapunov.MIN_ROUNDS``; fewer give NaN)
    store_names: tuple = ()  #: every store's name (``ModelConfig.store_names``), the first one's pitch is ``beta_deg``
    #: per case, (S, samples) every store's pitch [deg] and pitch rate [deg/s], in the order of ``store_names``
    betas_deg: list | None = None
    beta_rates_deg: list | None = None
    sensor_names: tuple = ()  #: the named sensors (``ModelConfig.sensors``)
    sensor_w: list | None = None  #: per case, (M, samples) displacement w at each sensor [m]
    sensor_accel: list | None = None  #: per case, (M, samples) acceleration at each sensor [m/s²]
    #: how many of the sensor channels, the last ones, are the modal displacements q1..qN (``record_modes``)
    n_modal_channels: int = 0

    def __len__(self) -> int:
        return len(self.cases)


def _initial_state(model: AeroelasticModel, system: DiscreteSystem, ic: InitialCondition) -> np.ndarray:
    lay = system.layout
    x = np.zeros(lay.size)
    h = model.config.plate.thickness
    q = np.zeros(lay.n_modes)
    if ic.q is not None:
        if len(ic.q) > lay.n_modes:
            raise ConfigError(f"ic: {len(ic.q)} modal displacements for {lay.n_modes} plate modes")
        q[: len(ic.q)] = ic.q
    elif ic.tip_over_h:
        q[0] = ic.tip_over_h * h / model.wing.psi_tip[0]
    x[lay.q] = q
    if ic.store_betas_deg is not None:  # β(0) of every store
        if len(ic.store_betas_deg) != lay.n_stores:
            raise ConfigError(f"ic: store_betas_deg gives {len(ic.store_betas_deg)} pitches for {lay.n_stores} "
                              "store(s)")
        x[lay.betas] = np.radians(ic.store_betas_deg)
    elif ic.beta_deg:  # β(0) of the first store (the others start at rest)
        if not lay.has_store:
            raise ConfigError("ic: beta_deg needs a store")
        x[lay.beta] = math.radians(ic.beta_deg)
    return x


def _force_scale(model: AeroelasticModel, forces: NonlinearForces) -> float:
    """A force [N] typical of the nonlinearity at one plate thickness of motion.

    The (stiffest) store spring at a deflection h (k_s h), or without a store the von Kármán
    force of the first mode at w_tip = h.  A fixed-point change below
    ``newton_tol`` times max(|f|, this) counts as converged, so a case resting
    near a freeplay edge (f ≈ 0) is not sent to Newton for a meaningless
    relative change.
    """
    h = model.config.plate.thickness
    if forces.n_stores and forces.stiffnesses.max() > 0:
        return float(forces.stiffnesses.max() * h)
    if forces.plate is not None:
        xi = np.zeros(model.n_dof)
        xi[0] = h / model.wing.psi_tip[0]
        return float(np.abs(forces(xi, 0.0)).max())
    return 1.0


def min_resolved_speed(model: AeroelasticModel) -> float:
    """The lowest airspeed [m/s] whose Δt = Δx/U gives :data:`STEPS_PER_PERIOD` steps per period of the fourth
    wing/store mode (or the highest one, if fewer)."""
    f = model.structure.natural_frequencies()[0]
    f4 = float(f[min(3, f.size - 1)])
    return STEPS_PER_PERIOD * model.wing.lattice.geometry.dx * f4


def check_speed(model: AeroelasticModel, speed: float, name: str = "speed") -> None:
    """Refuse an airspeed [m/s] the discrete system of ``model`` does not represent: beyond the incompressible
    lattice (Mach 0.3, :data:`~wingstore.config.MAX_SPEED`) or with Δt = Δx/U too long to resolve the structure
    (fewer than :data:`STEPS_PER_PERIOD` steps per period of the fourth wing/store mode).

    The march and the harmonic balance of ``wingstore.analysis.branches`` (the same map) apply it; ``name`` is
    the parameter the message names.
    """
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0 < speed <= MAX_SPEED):
        raise ConfigError(f"{name}: U = {speed!r} m/s must lie in (0, {MAX_SPEED:g}] m/s (the lattice is "
                          "incompressible: Mach <= 0.3)")
    u_min = min_resolved_speed(model)
    if speed < u_min:
        dt = model.wing.lattice.geometry.dx / speed
        f = model.structure.natural_frequencies()[0]
        f4 = float(f[min(3, f.size - 1)])
        raise ConfigError(f"{name}: U = {speed:g} m/s gives dt = {dt:.3g} s, {1 / (f4 * dt):.2g} steps per "
                          f"period of wing/store mode {min(4, f.size)} ({f4:.1f} Hz); the march needs >= "
                          f"{STEPS_PER_PERIOD} (U >= {u_min:.2f} m/s)")


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


@dataclass
class _Group:
    model: AeroelasticModel
    system: DiscreteSystem | None  #: set by _groups (one batch per speed)
    forces: NonlinearForces
    index: list  # case indices


def _groups(cases, config: ModelConfig, integrator: Integrator, configs=None, build=None) -> list[_Group]:
    groups: dict = {}
    for i, c in enumerate(cases):
        cfg = config if configs is None else configs[i]
        key = (c.store_span, float(c.speed), cfg)
        if key not in groups:
            model = (build or build_model)(cfg.with_store_span(c.store_span))
            check_speed(model, c.speed)
            groups[key] = _Group(model, None, forces_of(model, integrator.plate_nonlinearity,
                                                        integrator.plate_law_tol), [])
        groups[key].index.append(i)
    by_speed: dict = {}  # the linear systems, one batch per speed (the same bits as one by one)
    for key, g in groups.items():
        by_speed.setdefault(key[1], []).append(g)
    for u, gs in by_speed.items():
        for g, system in zip(gs, discrete_systems([g.model for g in gs], u, linear_spring=False)):
            g.system = system
    # by speed (so a work unit's lanes need similar numbers of steps), then store span (stable: first seen first)
    return sorted(groups.values(), key=lambda g: (g.system.speed, g.model.config.store.span_fraction
                                                  if g.model.has_store else -1.0))


def _store_gaps(cfg: ModelConfig, gap_ratio: float) -> np.ndarray:
    """(S,) each store's gap δ [m]: its own ``gap_ratio``, else the case's, times h (one zero without a store)."""
    h = cfg.plate.thickness
    return np.array([s.gap(gap_ratio, h) for s in cfg.stores] or [gap_ratio * h])


def _check_configs(config: ModelConfig, configs, n: int) -> tuple | None:
    """Per-case configurations may differ from ``config`` only where the engine keeps a value per group or per
    case: the store's mass, inertia, spring and geometry, the air, the damping and the gap (not the wing, the
    plate theory, the ROM or the freeplay law, which one march shares)."""
    if configs is None:
        return None
    configs = tuple(configs)
    if len(configs) != n:
        raise ConfigError(f"configs: {len(configs)} configurations for {n} cases")
    shared = ("planform", "plate", "lattice", "rom")
    for k, c in enumerate(configs):
        if not isinstance(c, ModelConfig):
            raise ConfigError(f"configs: expected wingstore.config.ModelConfig, got {type(c).__name__}")
        for t in shared:
            if getattr(c, t) != getattr(config, t):
                raise ConfigError(f"configs: case {k} has another [{t}] than config (one march shares the wing, "
                                  "its plate law and its ROM)")
        laws = [s.law(c.freeplay.law) for s in c.stores]
        if laws != [s.law(config.freeplay.law) for s in config.stores] or not laws and \
                c.freeplay.law != config.freeplay.law:
            raise ConfigError(f"configs: case {k} has other freeplay laws or another number of stores than config")
    return configs


def _units(glist: list[_Group], lanes: int):
    """Work units of up to ``lanes`` consecutive cases (groups in order), with their group blocks."""
    order = [(gi, ci) for gi, g in enumerate(glist) for ci in g.index]
    L = max(1, min(lanes, len(order)))
    U = -(-len(order) // L)
    unit_cases = np.full((U, L), -1, dtype=np.int64)
    lane_group = np.zeros((U, L), dtype=np.int64)
    block_start = np.zeros((U, L + 1), dtype=np.int64)
    block_group = np.zeros((U, L), dtype=np.int64)
    n_blocks = np.zeros(U, dtype=np.int64)
    for u in range(U):
        chunk = order[u * L:(u + 1) * L]
        b = 0
        for lane, (gi, ci) in enumerate(chunk):
            unit_cases[u, lane], lane_group[u, lane] = ci, gi
            if lane == 0 or gi != chunk[lane - 1][0]:
                block_start[u, b], block_group[u, b] = lane, gi
                b += 1
        block_start[u, b] = len(chunk)
        n_blocks[u] = b
    return unit_cases, lane_group, block_start, block_group, n_blocks


def _sensor_rows(model, record_modes: bool) -> tuple[np.ndarray, tuple]:
    """(M, N) ψ of the recorded sensors and their names: the named ones, then (``record_modes``) each mode."""
    psi, names = model.psi_sensors, tuple(x.name for x in model.config.sensors)
    if record_modes:
        N = model.wing.n_modes
        psi, names = np.vstack([psi, np.eye(N)]), names + tuple(f"q{i + 1}" for i in range(N))
    return psi, names


def _problem(cases, glist: list[_Group], integrator: Integrator, duration: float, config: ModelConfig,
             record_modes: bool = False):
    """The engine's :class:`~wingstore.analysis.engine.Problem` and initial :class:`~wingstore.analysis.engine.State`."""
    lay = glist[0].system.layout
    if {g.system.layout.size for g in glist} != {lay.size}:
        raise ConfigError("cases: mixing 'no store' with store cases in one batch is not supported")
    nd, n, N = lay.n_dof, lay.size, lay.n_modes
    h = config.plate.thickness
    C = len(cases)
    forces = glist[0].forces
    S = max(lay.n_stores, 1)
    A = np.zeros((C, S, nd))
    gaps = np.zeros((C, S))
    k_s = forces.stiffnesses if lay.has_store else np.zeros(1)
    steps = np.zeros(C, dtype=np.int64)
    X0 = np.zeros((C, n))
    group_of = np.zeros(C, dtype=np.int64)
    for gi, g in enumerate(glist):
        # a group whose store spring k differs from the march's k_s (per-case configurations): the freeplay law
        # is homogeneous of degree one in (x, δ), so k a f(aᵀξ; δ) = k_s a' f(a'ᵀξ; δ') with a' = c a,
        # δ' = c δ, c = √(k/k_s) — the same force, exactly, through the per-case spring vector and gap (per store;
        # a store of zero stiffness in the march keeps its own zero force, c = 1)
        cs = [math.sqrt(k / k0) if k0 > 0 else 1.0 for k, k0 in zip(g.forces.stiffnesses, k_s)] or [1.0]
        for ci in g.index:
            group_of[ci] = gi
            X0[ci] = _initial_state(g.model, g.system, cases[ci].ic)
            dg = _store_gaps(g.model.config, cases[ci].gap_ratio)
            steps[ci] = int(math.ceil(duration / g.system.dt - 1e-9))
            for r, c in enumerate(cs):
                gaps[ci, r] = dg[r] * c if c != 1.0 else dg[r]
                if g.model.has_store:
                    a = g.forces.spring_vectors[r]
                    A[ci, r] = a * c if c != 1.0 else a
    n_rec = int(steps.max()) // integrator.record_every + 1
    wing = glist[0].model.wing
    psi_s = _sensor_rows(glist[0].model, record_modes)[0]
    chans = engine.channels(lay.n_stores, psi_s.shape[0])
    need = len(chans) * 4 * C * n_rec + 8 * C * n * 4
    if need > memory_limit():
        raise ConfigError(f"duration: {C} case(s) x {n_rec} samples would need {_gib(need)} of records (limit "
                          f"{_gib(memory_limit())}, half this machine's memory); shorten duration, raise "
                          "record_every or split the batch")
    units = _units(glist, engine.LANES)
    p = engine.Problem(
        PhiT=np.ascontiguousarray(np.stack([g.system.Phi.T for g in glist])),
        GamT=np.ascontiguousarray(np.stack([g.system.Gamma.T for g in glist])),
        GsT=np.ascontiguousarray(np.stack([g.system.Gamma[lay.velocity.start:lay.displacement.stop].T for g in glist])),
        law=forces.law, A=A, gaps=gaps, steps=steps,
        unit_cases=units[0], lane_group=units[1], block_start=units[2], block_group=units[3], n_blocks=units[4],
        psi_tip=np.ascontiguousarray(wing.psi_tip), psi_acc=np.ascontiguousarray(wing.psi_accel),
        psi_sensors=np.ascontiguousarray(psi_s), dts=np.array([g.system.dt for g in glist]), n_aero=lay.n_aero,
        N=N, has_store=lay.has_store, n_stores=lay.n_stores, has_plate=forces.plate is not None,
        has_spring=lay.has_store, literal=forces.literals if lay.has_store else np.zeros(1, dtype=np.bool_),
        k_s=k_s, h=h,
        f_ref=_force_scale(glist[0].model, forces), newton_tol=integrator.newton_tol,
        newton_residual=integrator.newton_residual, max_tip=integrator.max_tip_over_h,
        max_beta=math.radians(integrator.max_beta_deg), record_every=integrator.record_every,
        corrections=integrator.corrections, newton_iterations=integrator.newton_iterations,
    )
    d = lay.displacement
    F0 = forces(X0[:, d], gaps, A, velocity=X0[:, lay.velocity])
    rec0 = np.zeros((len(chans), C))
    rec0[0] = X0[:, lay.q] @ wing.psi_tip / h
    rec0[1] = X0[:, lay.q_dot] @ wing.psi_tip / h
    if lay.has_store:
        rec0[2] = np.degrees(X0[:, lay.beta])
        rec0[3] = np.degrees(X0[:, lay.beta_dot])
        more = lay.n_stores - 1
        rec0[5:5 + more] = np.degrees(X0[:, lay.betas][:, 1:]).T
        rec0[5 + more:5 + 2 * more] = np.degrees(X0[:, lay.beta_dots][:, 1:]).T
    M_s = psi_s.shape[0]
    ch = 5 + 2 * max(lay.n_stores - 1, 0)
    rec0[ch:ch + M_s] = (X0[:, lay.q] @ psi_s.T).T  # the sensors' accelerations start at zero
    return p, engine.new_state(p, X0, F0, rec0), group_of


def _validate(cases, duration, config, integrator, lyapunov) -> tuple:
    if isinstance(cases, (str, bytes, Case)) or not hasattr(cases, "__iter__"):
        raise ConfigError(f"cases: expected an iterable of wingstore.config.Case, got {type(cases).__name__}")
    cases = tuple(cases)
    if not cases:
        raise ConfigError("cases: need at least one case")
    for c in cases:
        if not isinstance(c, Case):
            raise ConfigError(f"cases: expected wingstore.config.Case, got {type(c).__name__}")
    duration = check_value("duration", duration, "float", 0, 3600, lo_open=True, why=" s")
    config = check_value("config", config, "ModelConfig | None") or ModelConfig()
    integrator = check_value("integrator", integrator, "Integrator | None") or Integrator()
    check_value("lyapunov", lyapunov, "bool")
    check_divergence_bound(integrator, config)
    return cases, duration, config, integrator


def simulate(cases, *, config: ModelConfig | None = None, integrator: Integrator | None = None,
             duration: float = 10.0, progress=None, stop=None, lyapunov: bool = False,
             configs=None, build=None, record_modes: bool = False) -> TimeHistories:
    """March a batch of cases at once.

    Parameters
    ----------
    cases
        Iterable of :class:`~wingstore.config.Case`; a case's store span and gap override ``config``'s.
    config
        Model configuration (default: the paper's, model ``paper``).
    integrator
        Settings of the march (default :class:`~wingstore.config.Integrator`).
    duration
        Simulated time [s] of every case.
    progress
        Optional callable ``progress(fraction)``, called about four times a second.
    stop
        Optional ``threading.Event``: set it to end the march early (the records end where it stopped).
    lyapunov
        Also estimate each case's largest Lyapunov exponent (``wingstore.analysis.lyapunov``).
    configs
        Optional per-case :class:`~wingstore.config.ModelConfig` (one per case; default ``config`` for all):
        cases with different configurations go in different groups of the one march.  They may differ from
        ``config`` in ``[store]`` (mass, inertia, spring, geometry), ``[air]``, ``[damping]`` and the gap only.
    build
        Optional callable ``build(config) -> AeroelasticModel`` in place of :func:`~wingstore.model.build_model`
        (``wingstore.nastran.source.model_on_source``: the modes of a modal file).
    record_modes
        Also record every wing mode's displacement q_i [m per unit mode] as sensor channels ``q1`` … ``qN``
        after the named sensors (``TimeHistories.sensor_w``; their accelerations in ``sensor_accel``): the
        state's displacements with the stores' pitches (``betas_deg``), e.g. to fit a periodic orbit's harmonics.
    """
    cases, duration, config, integrator = _validate(cases, duration, config, integrator, lyapunov)
    check_value("record_modes", record_modes, "bool")
    for name, fun in (("progress", progress), ("stop", stop)):
        if fun is not None and not (callable(fun) if name == "progress" else hasattr(fun, "is_set")):
            raise ConfigError(f"{name}: expected {'a callable' if name == 'progress' else 'a threading.Event'} "
                              f"or None, got {type(fun).__name__}")
    with one_blas_thread():
        return _simulate(cases, config, integrator, duration, progress, stop, lyapunov,
                         _check_configs(config, configs, len(cases)), build, record_modes)


def _simulate(cases, config, integrator, duration, progress, stop, lyapunov, configs=None, build=None,
              record_modes: bool = False) -> TimeHistories:
    lam = err = rounds = None
    if lyapunov:  # each case marched with a twin (cases C..2C-1), the step solved tightly
        from .lyapunov import lyapunov_integrator, march_with_lyapunov

        integrator = lyapunov_integrator(integrator)
        glist = _groups(cases, config, integrator, configs, build)
        for g in glist:
            g.index += [ci + len(cases) for ci in g.index]
        p, s, group_of = _problem(cases + cases, glist, integrator, duration, config, record_modes)
        s, lam, err, rounds = march_with_lyapunov(p, s, glist, group_of, progress=progress, stop=stop)
    else:
        glist = _groups(cases, config, integrator, configs, build)
        p, s, group_of = _problem(cases, glist, integrator, duration, config, record_modes)
        engine.march(p, s, progress=progress, stop=stop)
    if progress is not None:
        progress(1.0)
    return _histories(cases, glist, group_of, p, s, integrator, config, lam, err, rounds)


def _histories(cases, glist, group_of, p, s, integrator, config, lam=None, err=None, rounds=None) -> TimeHistories:
    C = len(cases)
    n_keep = s.last[:C] + 1
    rec = s.rec[:, :C]
    # The samples are single precision: a state finite in double precision can still overflow a channel (or
    # a bound set beyond every physical deflection let it grow so far).  A record ends before its first
    # non-finite sample, whatever its length, and is then ``diverged`` like one the engine stopped.
    diverged = s.status[:C].astype(bool).copy()
    for ci in range(C):
        bad = np.flatnonzero(~np.isfinite(rec[:, ci, :n_keep[ci]]).all(axis=0))
        if bad.size:
            n_keep[ci] = bad[0]
            diverged[ci] = True
    times = [np.arange(n_keep[[i for i in g.index if i < C]].max()) * g.system.dt * integrator.record_every
             for g in glist]
    for a in (*times, rec):
        a.setflags(write=False)  # shared by the cases' views
    out = {k: [] for k in engine.CHANNELS}
    t_list = []
    model0 = glist[0].model
    S, M_s = model0.n_stores, p.psi_sensors.shape[0]
    more = max(S - 1, 0)
    betas, rates, sw, sa = [], [], [], []
    for ci in range(C):
        n = n_keep[ci]
        t_list.append(times[group_of[ci]][:n])
        for row, key in enumerate(engine.CHANNELS):
            out[key].append(rec[row, ci, :n])
        if S:  # every store's pitch, the first one's channel first
            betas.append(np.concatenate([rec[2:3, ci, :n], rec[5:5 + more, ci, :n]]))
            rates.append(np.concatenate([rec[3:4, ci, :n], rec[5 + more:5 + 2 * more, ci, :n]]))
        ch = 5 + 2 * more
        sw.append(rec[ch:ch + M_s, ci, :n])
        sa.append(rec[ch + M_s:ch + 2 * M_s, ci, :n])
    # the first vibration mode (a store of zero spring adds a free rotation, 0 Hz, which is no mode to count)
    f1_group = [float(next((f for f in g.model.structure.natural_frequencies()[0] if f > 1e-6), 0.0)) for g in glist]
    f1 = np.array([f1_group[group_of[ci]] for ci in range(C)])
    return TimeHistories(
        cases=cases, model=config.model_name, integrator=integrator, time=t_list, tip_over_h=out["tip"],
        tip_rate_over_h=out["tip_rate"], beta_deg=out["beta"], beta_rate_deg=out["beta_rate"], accel=out["accel"],
        status=["diverged" if diverged[ci] else "ok" for ci in range(C)],
        dt=np.array([glist[group_of[ci]].system.dt for ci in range(C)]), record_every=integrator.record_every,
        first_mode_hz=f1, thickness=config.plate.thickness, chord=config.planform.root_chord, plate_theory=config.plate.theory, work=s.work[:C].copy(),
        final_state=s.X_end[:C].copy(), lyapunov=lam, lyapunov_error=err, lyapunov_rounds=rounds,
        store_names=model0.config.store_names, betas_deg=betas if S else None, beta_rates_deg=rates if S else None,
        sensor_names=_sensor_rows(model0, M_s > model0.psi_sensors.shape[0])[1], sensor_w=sw, sensor_accel=sa,
        n_modal_channels=M_s - model0.psi_sensors.shape[0],
    )


def simulate_reference(case: Case, duration: float, config: ModelConfig | None = None,
                       integrator: Integrator | None = None, return_states: bool = False):
    """Straightforward per-case loop of the same scheme (the tests' oracle and the benchmark's baseline).

    Plain NumPy, written independently of the engine: the reference step
    (:class:`wingstore.analysis.scheme.MidpointStep`: the linear step with Φ, Γ, the predictor, the fixed-point
    corrections and Newton's method with ``np.linalg.solve``) and the same divergence rule (a non-finite state,
    |w_tip| > ``max_tip_over_h`` h or |β| > ``max_beta_deg`` ends the record before that step).  Returns the tip
    history w_tip/h at every step (and the full states with ``return_states``).
    """
    config = config or ModelConfig()
    it = integrator or Integrator()
    model = build_model(config.with_store_span(case.store_span))
    system = discrete_system(model, case.speed, linear_spring=False)
    forces = forces_of(model, it.plate_nonlinearity, it.plate_law_tol)
    lay = system.layout
    x = _initial_state(model, system, case.ic)
    gap = _store_gaps(model.config, case.gap_ratio)  # (S,): each store's own gap
    n = int(math.ceil(duration / system.dt - 1e-9))
    out = np.empty(n + 1)
    h = config.plate.thickness
    out[0] = model.wing.psi_tip @ x[lay.q] / h
    step = MidpointStep.of(system, lambda q, qv, qa: forces(q, gap, velocity=qv, acceleration=qa),
                           lambda q, qv, qa: forces.jacobian(q, gap, velocity=qv, acceleration=qa, all_three=True),
                           it, _force_scale(model, forces))
    f_prev = f_prev2 = step.start_force(x)
    states = np.empty((n + 1, x.size)) if return_states else None
    if return_states:
        states[0] = x
    for k in range(1, n + 1):
        x_new, f, _ = step(x, f_prev, f_prev2)
        tip = model.wing.psi_tip @ x_new[lay.q] / h
        beta = np.abs(x_new[lay.betas]).max() if lay.has_store else 0.0  # every store's pitch
        if not np.all(np.isfinite(x_new)) or abs(tip) > it.max_tip_over_h or beta > math.radians(it.max_beta_deg):
            out = out[:k]
            states = states[:k] if return_states else None
            break
        x = x_new
        f_prev2, f_prev = f_prev, f
        out[k] = tip
        if return_states:
            states[k] = x
    return (out, states) if return_states else out
