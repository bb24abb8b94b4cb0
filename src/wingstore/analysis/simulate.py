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

import logging
import math
from dataclasses import dataclass, field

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


@dataclass
class _Group:
    model: AeroelasticModel
    system: DiscreteSystem
    index: list  # case indices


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
    """
    cases = tuple(cases)
    if not cases:
        raise ValueError("cases: need at least one case")
    if duration <= 0:
        raise ValueError("duration: must be positive")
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
    n = sizes.pop()
    m = max(len(g.index) for g in glist)
    G = len(glist)
    lay = glist[0].system.layout
    nd = lay.n_dof
    Phi = np.stack([g.system.Phi for g in glist])
    Gam = np.stack([g.system.Gamma for g in glist])
    X = np.zeros((G, n, m))
    gaps = np.zeros((G, m))
    steps = np.zeros((G, m), dtype=np.int64)
    for gi, g in enumerate(glist):
        for j, ci in enumerate(g.index):
            X[gi, :, j] = _initial_state(g.model, g.system, cases[ci].ic)
            gaps[gi, j] = cases[ci].gap_ratio * h
            steps[gi, j] = int(math.ceil(duration / g.system.dt))
    forces = [_forces(g.model, plate_nonlinearity, cubic_tol) for g in glist]
    # the force law differs between groups only through the store location (a, ψ):
    # stack spring vectors and evaluate all groups at once when the plate force is shared
    A = np.stack([f.spring_vector if f.spring_vector is not None else np.zeros(nd) for f in forces])  # (G, nd)
    cubic = forces[0].cubic
    law = forces[0].freeplay
    N = lay.n_modes
    psi_tip = np.stack([g.model.wing.psi_tip for g in glist])  # (G, N)
    psi_acc = np.stack([g.model.wing.psi_accel for g in glist])
    dts = np.array([g.system.dt for g in glist])
    n_max = int(steps.max())
    n_rec = n_max // record_every + 1
    rec = np.zeros((5, G, m, n_rec), dtype=np.float32)
    alive = np.ones((G, m), bool)
    last_ok = np.full((G, m), n_rec - 1)
    d_sl = lay.displacement
    b, bd = lay.beta, lay.beta_dot

    def fnl(xi):  # xi (G, m, nd) -> (G, m, nd)
        out = np.zeros_like(xi)
        if cubic is not None:
            out[..., :N] = -cubic.force(xi[..., :N])
        if law is not None:
            xs = np.einsum("gmd,gd->gm", xi, A)
            out -= law.force(xs, gaps)[..., None] * A[:, None, :]
        return out

    def record(k, X, Xprev):
        q = X[:, lay.q, :]
        qd = X[:, lay.q_dot, :]
        rec[0, :, :, k] = np.einsum("gn,gnm->gm", psi_tip, q) / h
        rec[1, :, :, k] = np.einsum("gn,gnm->gm", psi_tip, qd) / h
        if b is not None:
            rec[2, :, :, k] = np.degrees(X[:, b, :])
            rec[3, :, :, k] = np.degrees(X[:, bd, :])
        if Xprev is not None:
            qdd = (qd - Xprev[:, lay.q_dot, :]) / dts[:, None, None]
            rec[4, :, :, k] = np.einsum("gn,gnm->gm", psi_acc, qdd)

    def jac(xi, sel):  # Jacobian of fnl for the selected cases: (k, nd, nd)
        J = np.zeros(xi.shape[:-1] + (nd, nd))
        if cubic is not None:
            J[..., :N, :N] = -cubic.jacobian(xi[..., :N])
        if law is not None:
            a = A[sel[0]]
            xs = np.einsum("kd,kd->k", xi, a)
            active = np.abs(xs) > gaps[sel]
            J -= (law.stiffness * active)[:, None, None] * a[:, :, None] * a[:, None, :]
        return J

    Gd = Gam[:, d_sl, :]  # (G, nd, nd): displacement rows of Γ
    eye = np.eye(nd)

    def newton(sel, X, Xlin, mid):
        """Newton on ξ_mid = ½(ξⁿ + L + Γ_d f(ξ_mid)) for the cases ``sel``."""
        gi, j = sel
        xm = mid[gi, :, j]  # (k, nd)
        base = 0.5 * (X[gi, d_sl, j] + Xlin[gi, d_sl, j])
        Gs = Gd[gi]
        for _ in range(20):
            fk = fnl_sel(xm, sel)
            R = xm - base - 0.5 * np.einsum("kab,kb->ka", Gs, fk)
            if np.all(np.abs(R) <= 1e-12 * (np.abs(xm) + 1e-12).max()):
                break
            Jm = eye - 0.5 * np.einsum("kab,kbc->kac", Gs, jac(xm, sel))
            xm = xm - np.linalg.solve(Jm, R[..., None])[..., 0]
        return fnl_sel(xm, sel)

    def fnl_sel(xi, sel):
        out = np.zeros_like(xi)
        if cubic is not None:
            out[..., :N] = -cubic.force(xi[..., :N])
        if law is not None:
            a = A[sel[0]]
            xs = np.einsum("kd,kd->k", xi, a)
            out -= law.force(xs, gaps[sel])[:, None] * a
        return out

    record(0, X, None)
    xi = np.swapaxes(X[:, d_sl, :], 1, 2)
    f_prev = fnl(xi)
    check = max(1, 50 // record_every) * record_every
    for step in range(1, n_max + 1):
        Xlin = Phi @ X
        f = f_prev
        for _ in range(max(1, corrections) + 1):
            f_old = f
            Xn = Xlin + Gam @ np.swapaxes(f, 1, 2)
            mid = 0.5 * (X[:, d_sl, :] + Xn[:, d_sl, :])
            f = fnl(np.swapaxes(mid, 1, 2))
        # cases where the fixed point has not converged (large amplitude): Newton
        scale = np.abs(f).max(axis=2) + 1e-30
        slow = np.abs(f - f_old).max(axis=2) > newton_tol * scale
        if slow.any():
            sel = np.nonzero(slow & alive)
            if sel[0].size:
                f[sel] = newton(sel, X, Xlin, mid)
        Xn = Xlin + Gam @ np.swapaxes(f, 1, 2)
        f_prev = f
        if step % record_every == 0:
            record(step // record_every, Xn, X)
        X = Xn
        if step % check == 0:
            k = step // record_every
            bad = (np.abs(rec[0, :, :, k]) > max_tip_over_h) | ~np.isfinite(rec[0, :, :, k])
            if b is not None:
                bad |= np.abs(rec[2, :, :, k]) > max_beta_deg
            newly = bad & alive
            if newly.any():
                last_ok[newly] = max(0, k - check // record_every)
                alive &= ~newly
                for gi, j in zip(*np.nonzero(newly)):
                    X[gi, :, j] = 0.0
                    f_prev[gi, j] = 0.0
            if progress is not None:
                progress(step / n_max)
    if progress is not None:
        progress(1.0)
    out = {k: [] for k in ("time", "tip", "tipd", "beta", "betad", "acc", "status")}
    dt_case = np.zeros(len(cases))
    order = [None] * len(cases)
    for gi, g in enumerate(glist):
        for j, ci in enumerate(g.index):
            order[ci] = (gi, j)
    for ci, (gi, j) in enumerate(order):
        n_keep = steps[gi, j] // record_every + 1
        status = "ok"
        if not alive[gi, j]:
            n_keep = min(n_keep, last_ok[gi, j] + 1)
            status = "diverged"
        t = np.arange(n_keep) * dts[gi] * record_every
        out["time"].append(t)
        out["tip"].append(rec[0, gi, j, :n_keep].astype(float))
        out["tipd"].append(rec[1, gi, j, :n_keep].astype(float))
        out["beta"].append(rec[2, gi, j, :n_keep].astype(float))
        out["betad"].append(rec[3, gi, j, :n_keep].astype(float))
        out["acc"].append(rec[4, gi, j, :n_keep].astype(float))
        out["status"].append(status)
        dt_case[ci] = dts[gi]
    return TimeHistories(
        cases=cases,
        time=out["time"],
        tip_over_h=out["tip"],
        tip_rate_over_h=out["tipd"],
        beta_deg=out["beta"],
        beta_rate_deg=out["betad"],
        accel=out["acc"],
        status=out["status"],
        dt=dt_case,
        record_every=record_every,
    )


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
    f_prev = forces(x[lay.displacement], gap)
    states = np.empty((n + 1, x.size)) if return_states else None
    if return_states:
        states[0] = x
    for k in range(1, n + 1):
        xlin = system.Phi @ x
        f = f_prev
        for _ in range(max(1, corrections) + 1):
            f_old = f
            xn = xlin + system.Gamma @ f
            mid = 0.5 * (x[lay.displacement] + xn[lay.displacement])
            f = forces(mid, gap)
        if np.abs(f - f_old).max() > newton_tol * (np.abs(f).max() + 1e-30):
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
        f_prev = f
        x = xn
        out[k] = model.wing.psi_tip @ x[lay.q] / h
        if return_states:
            states[k] = x
    return (out, states) if return_states else out
