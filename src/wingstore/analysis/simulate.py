"""Batched nonlinear time marching of eq 34 (SPEC §7–8).

Scheme.  The linear part is the trapezoidal/lattice recursion of
``wingstore.coupling`` (xⁿ⁺¹ = Φ xⁿ + Γ f^{n+½}); the nonlinear generalised force
(freeplay + von Kármán) is evaluated at the midpoint ξ^{n+½} = ½(ξⁿ + ξⁿ⁺¹), which
makes the step the implicit midpoint rule: second order, symplectic, and for the
undamped structure without air its energy error stays bounded (no drift).  The
implicit equation is solved by fixed-point iteration: predictor with the previous
midpoint force, then ``corrections`` evaluations (default 2; the contraction
factor is ~(ω_eff Δt)²/4, small at moderate amplitude).  Where it has not
converged (large amplitudes stiffen the plate until the fixed point no longer
contracts) those cases finish the step with Newton's method on the midpoint.

Batching.  Cases that share one linear system (same store location and speed)
form a group; one step is a stacked GEMM (G, n, n) @ (G, n, m) plus the force
evaluation of all G·m cases at once.  Gaps and initial conditions vary freely
within a group.  Every case marches its own number of steps (Δt = Δx/U).

Divergence.  A case whose |w_tip| exceeds ``max_tip_over_h`` plate thicknesses
(default 100: far beyond where von Kármán theory holds) or |β| exceeds
``max_beta_deg`` is stopped and marked ``"diverged"``; its record is truncated,
never filled with NaN.
"""

from __future__ import annotations

import importlib.util
import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..config import ModelConfig
from ..coupling import DiscreteSystem, discrete_system
from ..model import AeroelasticModel, build_model
from ..nonlinear import FreeplayLaw, NonlinearForces, truncate_cubic

__all__ = ["Case", "InitialCondition", "TimeHistories", "simulate", "simulate_reference", "paper_ic"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class InitialCondition:
    """Initial structural state; aerodynamic states start at rest (γ(0) = 0).

    ``tip_over_h``: tip displacement w(0)/h given to the first plate mode (the
    paper's I.C.1 says "zero elsewhere", which a modal model cannot do: the first
    mode scaled to that tip value is used).  ``beta_deg``: β(0).  ``q``: explicit
    modal displacements (override ``tip_over_h``).
    """

    tip_over_h: float = 0.0
    beta_deg: float = 0.0
    q: tuple[float, ...] | None = None
    name: str = "custom"


def paper_ic(number: int) -> InitialCondition:
    """The paper's I.C.1 (w_tip/h = 0.001), I.C.2 (β = 0.5°), I.C.3 (β = 1.0°)."""
    table = {
        1: InitialCondition(tip_over_h=0.001, name="IC1"),
        2: InitialCondition(beta_deg=0.5, name="IC2"),
        3: InitialCondition(beta_deg=1.0, name="IC3"),
    }
    if number not in table:
        raise ValueError("ic: the paper's initial conditions are 1, 2 and 3")
    return table[number]


@dataclass(frozen=True, kw_only=True)
class Case:
    """One nonlinear run: store location, airspeed, gap ratio, initial condition."""

    store_span: float | None
    speed: float  #: U [m/s]
    gap_ratio: float = 0.0  #: d = δ/h
    ic: InitialCondition = field(default_factory=lambda: paper_ic(1))


@dataclass(frozen=True, kw_only=True, eq=False)
class TimeHistories:
    """Per-case records (lists, since every case has its own Δt and length)."""

    cases: tuple[Case, ...]
    time: list  #: [s] per case
    tip_over_h: list  #: w_tip/h
    tip_rate_over_h: list  #: ẇ_tip/h [1/s]
    beta_deg: list
    beta_rate_deg: list  #: [deg/s]
    accel: list  #: acceleration at (c, c/2) [m/s²]
    status: list  #: "ok" | "diverged"
    dt: np.ndarray
    record_every: int
    work: np.ndarray | None = None  #: (cases, 2) force and Jacobian evaluations (numba engine)

    def __len__(self) -> int:
        return len(self.cases)


def _initial_state(model: AeroelasticModel, system: DiscreteSystem, ic: InitialCondition) -> np.ndarray:
    lay = system.layout
    x = np.zeros(lay.size)
    h = model.config.plate.thickness
    q = np.zeros(lay.n_modes)
    if ic.q is not None:
        q[: len(ic.q)] = ic.q
    elif ic.tip_over_h:
        q[0] = ic.tip_over_h * h / model.wing.psi_tip[0]
    x[lay.q] = q
    if ic.beta_deg:
        if not lay.has_store:
            raise ValueError("ic: beta_deg needs a store")
        x[lay.beta] = math.radians(ic.beta_deg)
    return x


def _forces(model: AeroelasticModel, with_plate: bool, cubic_tol: float) -> NonlinearForces:
    st = model.structure
    fp = model.config.freeplay
    cubic = truncate_cubic(model.wing.cubic, cubic_tol) if with_plate else None
    return NonlinearForces(
        n_modes=model.wing.n_modes,
        cubic=cubic,
        freeplay=FreeplayLaw(stiffness=st.store.spring, law=fp.law) if st.has_store else None,
        spring_vector=st.spring_vector,
    )


def _force_scale(model: AeroelasticModel, forces: NonlinearForces) -> float:
    """A force [N] typical of the nonlinearity at one plate thickness of motion.

    The store spring at a deflection h (k_s h), or without a store the von Kármán
    force of the first mode at w_tip = h.  A fixed-point change below
    ``newton_tol`` times max(|f|, this) counts as converged, so a case resting
    near a freeplay edge (f ≈ 0) is not sent to Newton for a meaningless
    relative change.
    """
    h = model.config.plate.thickness
    if forces.freeplay is not None:
        return float(forces.freeplay.stiffness * h)
    if forces.cubic is not None:
        q = np.zeros(model.wing.n_modes)
        q[0] = h / model.wing.psi_tip[0]
        return float(np.abs(forces.cubic.force(q)).max())
    return 1.0


@dataclass
class _Group:
    model: AeroelasticModel
    system: DiscreteSystem
    index: list  # case indices


def _engine(name: str) -> str:
    if name not in ("auto", "numba", "numpy"):
        raise ValueError("engine: must be 'auto', 'numba' or 'numpy'")
    if name == "numpy":
        return name
    if importlib.util.find_spec("numba") is None:
        if name == "numba":
            raise ValueError("engine: numba is not installed")
        return "numpy"
    return "numba"


def simulate(
    cases,
    duration: float = 10.0,
    config: ModelConfig | None = None,
    aero: str = "rom",
    plate_nonlinearity: bool = True,
    corrections: int = 2,
    record_every: int = 1,
    max_tip_over_h: float = 100.0,
    max_beta_deg: float = 45.0,
    cubic_tol: float = 1e-4,
    newton_tol: float = 1e-6,
    progress=None,
    engine: str = "auto",
) -> TimeHistories:
    """March a batch of cases at once.

    Parameters
    ----------
    cases
        Iterable of :class:`Case`.
    duration
        Simulated time [s] of every case.
    config
        Model configuration (paper's default); the case's store span and gap
        override it.
    plate_nonlinearity
        Include the von Kármán force (default True).
    corrections
        Fixed-point corrections of the midpoint force per step; cases whose last
        correction still changed the force by more than ``newton_tol`` (relative)
        are finished by Newton's method on that step.
    record_every
        Keep every k-th step in the histories.
    progress
        Optional callable ``progress(fraction)``.
    engine
        ``"numba"`` (compiled per-case loops, cases in parallel), ``"numpy"``
        (batched arrays, one Python loop over steps) or ``"auto"`` (numba when
        installed).  Both march the same scheme; they agree to round-off.
    """
    cases = tuple(cases)
    if not cases:
        raise ValueError("cases: need at least one case")
    if duration <= 0:
        raise ValueError("duration: must be positive")
    if record_every < 1:
        raise ValueError("record_every: must be at least 1")
    engine = _engine(engine)
    config = config or ModelConfig()
    h = config.plate.thickness
    # group cases by (store span, speed)
    groups: dict = {}
    for i, c in enumerate(cases):
        if c.speed <= 0:
            raise ValueError("speed: must be positive")
        if c.gap_ratio < 0:
            raise ValueError("gap_ratio: freeplay gap must be non-negative")
        key = (c.store_span, float(c.speed))
        if key not in groups:
            model = build_model(config.with_store_span(c.store_span))
            groups[key] = _Group(model, discrete_system(model, c.speed, aero, linear_spring=False), [])
        groups[key].index.append(i)
    glist = list(groups.values())
    # all groups must share the state size (same store presence)
    sizes = {g.system.layout.size for g in glist}
    if len(sizes) != 1:
        raise ValueError("cases: mixing 'no store' with store cases in one batch is not supported")
    lay = glist[0].system.layout
    nd = lay.n_dof
    forces = [_forces(g.model, plate_nonlinearity, cubic_tol) for g in glist]
    group_of = np.zeros(len(cases), dtype=np.int64)
    slot_of = np.zeros(len(cases), dtype=np.int64)
    X0 = np.zeros((len(cases), lay.size))
    gaps = np.zeros(len(cases))
    steps = np.zeros(len(cases), dtype=np.int64)
    for gi, g in enumerate(glist):
        for j, ci in enumerate(g.index):
            group_of[ci], slot_of[ci] = gi, j
            X0[ci] = _initial_state(g.model, g.system, cases[ci].ic)
            gaps[ci] = cases[ci].gap_ratio * h
            steps[ci] = int(math.ceil(duration / g.system.dt))
    arrays = _Arrays(
        Phi=np.stack([g.system.Phi for g in glist]),
        Gam=np.stack([g.system.Gamma for g in glist]),
        # the force law differs between groups only through the store location (a, ψ)
        A=np.stack([f.spring_vector if f.spring_vector is not None else np.zeros(nd) for f in forces]),
        psi_tip=np.stack([g.model.wing.psi_tip for g in glist]),
        psi_acc=np.stack([g.model.wing.psi_accel for g in glist]),
        dts=np.array([g.system.dt for g in glist]),
        forces=forces[0],
        group=group_of,
        slot=slot_of,
        X0=X0,
        gaps=gaps,
        steps=steps,
        f_ref=_force_scale(glist[0].model, forces[0]),
    )
    limits = dict(record_every=record_every, corrections=corrections, newton_tol=newton_tol,
                  max_tip=max_tip_over_h, max_beta=max_beta_deg, h=h)
    march = _march_numba if engine == "numba" else _march_numpy
    rec, diverged, last_ok, work = march(arrays, lay, glist, progress=progress, **limits)
    if progress is not None:
        progress(1.0)
    out = {k: [] for k in ("time", "tip", "tipd", "beta", "betad", "acc", "status")}
    # the histories are views: of the float32 records (their precision) and of one time axis per group
    n_full = steps // record_every + 1
    n_keep = np.where(diverged, np.minimum(n_full, last_ok + 1), n_full)
    times = [np.arange(n_full[g.index].max()) * arrays.dts[gi] * record_every for gi, g in enumerate(glist)]
    for a in (*times, rec):
        a.setflags(write=False)  # shared by the cases' views
    for ci in range(len(cases)):
        n = n_keep[ci]
        out["time"].append(times[group_of[ci]][:n])
        for key, row in zip(("tip", "tipd", "beta", "betad", "acc"), range(5)):
            out[key].append(rec[row, ci, :n])
        out["status"].append("diverged" if diverged[ci] else "ok")
    return TimeHistories(
        cases=cases,
        time=out["time"],
        tip_over_h=out["tip"],
        tip_rate_over_h=out["tipd"],
        beta_deg=out["beta"],
        beta_rate_deg=out["betad"],
        accel=out["acc"],
        status=out["status"],
        dt=arrays.dts[group_of],
        record_every=record_every,
        work=work,
    )


#: divergence is checked every this many steps (a multiple of record_every)
_CHECK_STEPS = 50


@dataclass
class _Arrays:
    """What both engines march: per-group matrices and per-case data."""

    Phi: np.ndarray  #: (G, n, n)
    Gam: np.ndarray  #: (G, n, nd)
    A: np.ndarray  #: (G, nd) spring vectors
    psi_tip: np.ndarray  #: (G, N)
    psi_acc: np.ndarray
    dts: np.ndarray  #: (G,)
    forces: NonlinearForces  #: the nonlinear force law (shared by the groups but for the spring vector, in A)
    group: np.ndarray  #: (cases,) group index
    slot: np.ndarray  #: (cases,) position within the group
    X0: np.ndarray  #: (cases, n)
    gaps: np.ndarray  #: (cases,) [m]
    steps: np.ndarray  #: (cases,)
    f_ref: float  #: force scale [N] below which a force change counts as converged


#: cases per work unit of the numba kernel (the columns of its small GEMMs)
LANES = 64


def _march_numba(arr: _Arrays, lay, glist, *, progress, record_every, corrections, newton_tol, max_tip, max_beta, h):
    from .kernel import march

    n_rec = int(arr.steps.max()) // record_every + 1
    ncases = arr.X0.shape[0]
    rec = np.zeros((5, ncases, n_rec), dtype=np.float32)
    status = np.zeros(ncases, dtype=np.int64)
    last_ok = np.full(ncases, n_rec - 1, dtype=np.int64)
    work = np.zeros((ncases, 2), dtype=np.int64)
    N = lay.n_modes
    cubic, law = arr.forces.cubic, arr.forces.freeplay
    P = cubic.factor if cubic is not None else np.zeros((1, N, N))
    check = max(1, _CHECK_STEPS // record_every) * record_every
    # work units: up to LANES cases of one group (one linear system)
    lanes = max(1, min(LANES, max(len(g.index) for g in glist)))
    unit_group, unit_cases = [], []
    for gi, g in enumerate(glist):
        for k in range(0, len(g.index), lanes):
            chunk = g.index[k : k + lanes]
            unit_group.append(gi)
            unit_cases.append(chunk + [-1] * (lanes - len(chunk)))
    unit_group = np.array(unit_group, dtype=np.int64)
    unit_cases = np.array(unit_cases, dtype=np.int64)
    n_units = unit_group.size
    # slices of units keep progress reports coming without changing any result (one call without a callback)
    per_call = n_units if progress is None else max(1, min(n_units, 8 * (n_units // 40 + 1)))
    order = _balanced_order(arr.steps, unit_cases, per_call)
    unit_group, unit_cases = unit_group[order], unit_cases[order]
    P = np.ascontiguousarray(P)
    with _blas_controller().limit(limits=1, user_api="blas"):  # see the package docstring
        for start in range(0, n_units, per_call):
            sl = slice(start, min(n_units, start + per_call))
            march(arr.Phi, arr.Gam, unit_group[sl], unit_cases[sl], P, arr.A, arr.gaps,
                  float(law.stiffness) if law is not None else 0.0, law is not None and law.law == "literal",
                  cubic is not None, law is not None, arr.X0, arr.steps, record_every, check, arr.psi_tip,
                  arr.psi_acc, arr.dts, h, corrections, newton_tol, arr.f_ref, max_tip, max_beta, lay.n_aero, N,
                  lay.has_store, rec, status, last_ok, work)
            if progress is not None:
                progress(sl.stop / n_units)
    return rec, status.astype(bool), last_ok, work


@lru_cache(maxsize=1)
def _blas_controller():
    """One threadpoolctl controller (finding the loaded BLAS libraries takes ~0.5 ms; limiting through it 20 µs),
    made after SciPy's BLAS, which the kernel's ``np.dot`` calls, is loaded."""
    import scipy.linalg.cython_blas  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _balanced_order(steps, unit_cases, per_call):
    """An order of the work units that balances the threads of each kernel call.

    The kernel's ``prange`` gives each thread a contiguous block of units, and the
    units' work differs (steps ∝ U, more iterations and Newton steps at large
    amplitude).  Units are sorted by cost (steps × cases) and, within each call's
    slice, dealt round-robin into one block per thread.  Each unit marches on its
    own, so the order changes no result.
    """
    from numba import get_num_threads

    T = max(1, get_num_threads())
    live = unit_cases >= 0
    cost = np.where(live, steps[np.where(live, unit_cases, 0)], 0).sum(axis=1)
    by_cost = np.argsort(-cost, kind="stable")
    order = []
    for start in range(0, by_cost.size, per_call):
        chunk = by_cost[start : start + per_call]
        order.extend(np.concatenate([chunk[t::T] for t in range(T)]))
    return np.array(order, dtype=np.int64)


def _march_numpy(arr: _Arrays, lay, glist, *, progress, record_every, corrections, newton_tol, max_tip, max_beta, h):
    """Batched NumPy engine: one step is a stacked GEMM over groups plus all forces at once."""
    G = len(glist)
    m = max(len(g.index) for g in glist)
    n = lay.size
    nd = lay.n_dof
    Phi, Gam, A, dts = arr.Phi, arr.Gam, arr.A, arr.dts
    X = np.zeros((G, n, m))
    gaps = np.zeros((G, m))
    steps = np.zeros((G, m), dtype=np.int64)
    X[arr.group, :, arr.slot] = arr.X0
    gaps[arr.group, arr.slot] = arr.gaps
    steps[arr.group, arr.slot] = arr.steps
    n_max = int(steps.max())
    n_rec = n_max // record_every + 1
    rec = np.zeros((5, G, m, n_rec), dtype=np.float32)
    alive = np.ones((G, m), bool)
    last_ok = np.full((G, m), n_rec - 1)
    d_sl = lay.displacement
    b, bd = lay.beta, lay.beta_dot
    psi_tip = arr.psi_tip[:, None, :]  # (G, 1, N)
    psi_acc = arr.psi_acc[:, None, :]

    forces = arr.forces  # the law of every group; the store location enters through A

    def record(k, X, Xprev):
        rec[0, :, :, k] = (psi_tip @ X[:, lay.q, :])[:, 0] / h
        rec[1, :, :, k] = (psi_tip @ X[:, lay.q_dot, :])[:, 0] / h
        if b is not None:
            rec[2, :, :, k] = np.degrees(X[:, b, :])
            rec[3, :, :, k] = np.degrees(X[:, bd, :])
        if Xprev is not None:
            qdd = (X[:, lay.q_dot, :] - Xprev[:, lay.q_dot, :]) / dts[:, None, None]
            rec[4, :, :, k] = (psi_acc @ qdd)[:, 0]

    Gd = Gam[:, d_sl, :]  # (G, nd, nd): displacement rows of Γ
    eye = np.eye(nd)
    A_cases = np.broadcast_to(A[:, None, :], (G, m, nd))

    def newton(sel, X, Xlin, mid):
        """Newton on ξ_mid = ½(ξⁿ + L + Γ_d f(ξ_mid)) for the cases ``sel``."""
        gi, j = sel
        xm = mid[gi, :, j]  # (k, nd)
        a, gap = A[gi], gaps[sel]
        base = 0.5 * (X[gi, d_sl, j] + Xlin[gi, d_sl, j])
        Gs = Gd[gi]
        for _ in range(20):
            fk = forces(xm, gap, a)
            R = xm - base - 0.5 * np.einsum("kab,kb->ka", Gs, fk)
            if np.all(np.abs(R) <= 1e-12 * (np.abs(xm) + 1e-12).max()):
                break
            Jm = eye - 0.5 * np.einsum("kab,kbc->kac", Gs, forces.jacobian(xm, gap, a))
            xm = xm - np.linalg.solve(Jm, R[..., None])[..., 0]
        return forces(xm, gap, a)

    record(0, X, None)
    f_prev = forces(np.swapaxes(X[:, d_sl, :], 1, 2), gaps, A_cases)
    f_prev2 = f_prev
    check = max(1, _CHECK_STEPS // record_every) * record_every
    for step in range(1, n_max + 1):
        Xlin = Phi @ X
        f = 2.0 * f_prev - f_prev2
        done = np.zeros((G, m), bool)
        for _ in range(max(1, corrections) + 1):
            f_old = f
            Xn = Xlin + Gam @ np.swapaxes(f, 1, 2)
            mid = 0.5 * (X[:, d_sl, :] + Xn[:, d_sl, :])
            f_new = forces(np.swapaxes(mid, 1, 2), gaps, A_cases)
            f = np.where(done[..., None], f_old, f_new)  # converged cases keep their force
            scale = np.maximum(np.abs(f_new).max(axis=2), arr.f_ref)
            done |= np.abs(f_new - f_old).max(axis=2) <= newton_tol * scale
            if done.all():
                break
        # cases where the fixed point has not converged (large amplitude): Newton
        slow = ~done
        if slow.any():
            sel = np.nonzero(slow & alive)
            if sel[0].size:
                f[sel] = newton(sel, X, Xlin, mid)
        Xn = Xlin + Gam @ np.swapaxes(f, 1, 2)
        f_prev2, f_prev = f_prev, f
        if step % record_every == 0:
            record(step // record_every, Xn, X)
        X = Xn
        if step % check == 0:
            k = step // record_every
            bad = (np.abs(rec[0, :, :, k]) > max_tip) | ~np.isfinite(rec[0, :, :, k])
            if b is not None:
                bad |= np.abs(rec[2, :, :, k]) > max_beta
            newly = bad & alive
            if newly.any():
                last_ok[newly] = max(0, k - check // record_every)
                alive &= ~newly
                for gi, j in zip(*np.nonzero(newly)):
                    X[gi, :, j] = 0.0
                    f_prev[gi, j] = 0.0
                    f_prev2[gi, j] = 0.0
            if progress is not None:
                progress(step / n_max)
    sel = (arr.group, arr.slot)
    return rec[:, sel[0], sel[1], :], ~alive[sel], last_ok[sel], None


def simulate_reference(case: Case, duration: float, config: ModelConfig | None = None, aero: str = "rom",
                       plate_nonlinearity: bool = True, corrections: int = 2, cubic_tol: float = 1e-4,
                       newton_tol: float = 1e-6, return_states: bool = False):
    """Straightforward per-case loop (the benchmark and round-off reference).

    Returns the tip history w_tip/h at every step (and the full states with
    ``return_states``).
    """
    config = config or ModelConfig()
    model = build_model(config.with_store_span(case.store_span))
    system = discrete_system(model, case.speed, aero, linear_spring=False)
    forces = _forces(model, plate_nonlinearity, cubic_tol)
    lay = system.layout
    x = _initial_state(model, system, case.ic)
    gap = case.gap_ratio * config.plate.thickness
    n = int(math.ceil(duration / system.dt))
    out = np.empty(n + 1)
    h = config.plate.thickness
    out[0] = model.wing.psi_tip @ x[lay.q] / h
    f_ref = _force_scale(model, forces)
    f_prev = forces(x[lay.displacement], gap)
    f_prev2 = f_prev
    states = np.empty((n + 1, x.size)) if return_states else None
    if return_states:
        states[0] = x
    for k in range(1, n + 1):
        xlin = system.Phi @ x
        f = 2.0 * f_prev - f_prev2
        converged = False
        for _ in range(max(1, corrections) + 1):
            f_old = f
            xn = xlin + system.Gamma @ f
            mid = 0.5 * (x[lay.displacement] + xn[lay.displacement])
            f = forces(mid, gap)
            if np.abs(f - f_old).max() <= newton_tol * max(np.abs(f).max(), f_ref):
                converged = True
                break
        if not converged:
            base = 0.5 * (x[lay.displacement] + xlin[lay.displacement])
            Gd = system.Gamma[lay.displacement]
            for _ in range(20):
                fk = forces(mid, gap)
                R = mid - base - 0.5 * Gd @ fk
                if np.all(np.abs(R) <= 1e-12 * (np.abs(mid).max() + 1e-12)):
                    break
                mid = mid - np.linalg.solve(np.eye(lay.n_dof) - 0.5 * Gd @ forces.jacobian(mid, gap), R)
            f = forces(mid, gap)
        xn = xlin + system.Gamma @ f
        f_prev2, f_prev = f_prev, f
        x = xn
        out[k] = model.wing.psi_tip @ x[lay.q] / h
        if return_states:
            states[k] = x
    return (out, states) if return_states else out
