"""The coupled discrete-time aeroelastic system (eqs 29–34).

State layout (owned by :class:`StateLayout`; nobody else slices the state):

    x = [ s (aerodynamic states) | ξ̇ = (q̇_1..q̇_N, β̇_1..β̇_S) | ξ = (q_1..q_N, β_1..β_S) ]

(S stores, each with its own pitch β_s; S = 1 is the paper's store, S = 0 the wing alone).

Time step Δt = Δx/U (a wake vortex moves one element per step).  Structure:
trapezoidal rule (Crank–Nicolson / Newmark average acceleration), second order,
A-stable and energy conserving for the undamped linear structure:

    M (ξ̇ⁿ⁺¹ - ξ̇ⁿ) + Δt/2 C (ξ̇ⁿ⁺¹ + ξ̇ⁿ) + Δt/2 K (ξⁿ⁺¹ + ξⁿ) = Δt (Q^{n+½} + f_NL^{n+½})
    ξⁿ⁺¹ - ξⁿ = Δt/2 (ξ̇ⁿ⁺¹ + ξ̇ⁿ)

with the wing loads of eq 25 at t+½ (Q = ρU² (Fp γ̂ⁿ⁺¹ + Fm γ̂ⁿ)), the slender-body
added mass, gyroscopic and Munk terms in M, C, K, and the lattice advanced by
its own recursion (full, or eq 34 in the consistent form of ``aero.rom``, whose
rate correction adds a feedthrough ρU² (Fp + Fm) R (ŵⁿ⁺¹ - ŵⁿ) to the loads) with
ŵ = E (ξ̇, ξ) (eq 30): ŵ = ψ_c ξ̇/U + ∂ψ_c/∂x ξ at the collocation points.

Written as L1 xⁿ⁺¹ = L0 xⁿ + S Δt f_NL, the system is xⁿ⁺¹ = Φ xⁿ + Γ f_NL^{n+½}.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .aero.slender_body import slender_body_matrices
from .model import AeroelasticModel

__all__ = ["StateLayout", "DiscreteSystem", "discrete_system", "discrete_systems", "dynamic_stiffness",
           "structural_matrices"]


@dataclass(frozen=True, kw_only=True)
class StateLayout:
    """Positions of the state blocks in x."""

    n_aero: int
    n_modes: int  #: N plate modes
    has_store: bool = False  #: one store (``n_stores`` = 1) when ``n_stores`` is not given
    n_stores: int = -1  #: S stores, each with its pitch β_s (-1: ``int(has_store)``)

    def __post_init__(self) -> None:
        if self.n_stores < 0:
            object.__setattr__(self, "n_stores", int(self.has_store))
        object.__setattr__(self, "has_store", self.n_stores > 0)

    @property
    def n_dof(self) -> int:
        """Structural degrees of freedom: plate modes and the stores' pitches."""
        return self.n_modes + self.n_stores

    @property
    def size(self) -> int:
        """Length of the state vector: aerodynamic states, velocities, displacements."""
        return self.n_aero + 2 * self.n_dof

    @property
    def aero(self) -> slice:
        """Slice of the aerodynamic states."""
        return slice(0, self.n_aero)

    @property
    def velocity(self) -> slice:
        """Slice of the structural velocities (modal rates, then the store's pitch rate)."""
        return slice(self.n_aero, self.n_aero + self.n_dof)

    @property
    def displacement(self) -> slice:
        """Slice of the structural displacements (modal amplitudes, then the store's pitch)."""
        return slice(self.n_aero + self.n_dof, self.size)

    @property
    def q(self) -> slice:
        """Slice of the plate's modal amplitudes."""
        s = self.n_aero + self.n_dof
        return slice(s, s + self.n_modes)

    @property
    def q_dot(self) -> slice:
        """Slice of the plate's modal rates."""
        return slice(self.n_aero, self.n_aero + self.n_modes)

    @property
    def beta(self) -> int | None:
        """Index of the (first) store's pitch β (``None`` without a store)."""
        return self.size - self.n_stores if self.has_store else None

    @property
    def beta_dot(self) -> int | None:
        """Index of the (first) store's pitch rate (``None`` without a store)."""
        return self.n_aero + self.n_modes if self.has_store else None

    @property
    def betas(self) -> slice:
        """Slice of every store's pitch β_1 … β_S."""
        return slice(self.size - self.n_stores, self.size)

    @property
    def beta_dots(self) -> slice:
        """Slice of every store's pitch rate."""
        return slice(self.n_aero + self.n_modes, self.n_aero + self.n_dof)


def structural_matrices(model: AeroelasticModel, speed: float, linear_spring: bool = True):
    """M, C, K on ξ including slender-body terms and modal damping.

    ``linear_spring=False`` removes the aft spring k_s a aᵀ (the nonlinear march
    applies it through the freeplay law instead).
    """
    cfg = model.config
    st = model.structure
    M = st.mass.copy()
    K = st.stiffness.copy()
    if not linear_spring:
        K -= st.linear_spring()
    n = st.n_modes
    C = np.zeros_like(M)
    C[np.arange(n), np.arange(n)] = 2.0 * cfg.damping.plate_ratio * model.wing.modes.omega
    for s, store in enumerate(st.stores):  # each store's slender body on its own [Z1, β_s]
        # [Z1, β_s] = T ξ with Z1 = ψ(p1_s)·q
        T = np.zeros((2, st.n_dof))
        T[0, :n] = st.psi_fore[s]
        T[1, n + s] = 1.0
        Ms, Cs, Ks = slender_body_matrices(store, cfg.air.density, speed)
        M += T.T @ Ms @ T
        C += T.T @ Cs @ T
        K += T.T @ Ks @ T
        wb = 2 * np.pi * store.pitch_frequency_hz
        C[n + s, n + s] += 2.0 * cfg.damping.store_ratio * wb * store.pitch_inertia
    return M, C, K


@dataclass(frozen=True, kw_only=True, eq=False)
class DiscreteSystem:
    """The linear map of one airspeed, L1 xⁿ⁺¹ = L0 xⁿ + S f^{n+½}, i.e. xⁿ⁺¹ = Φ xⁿ + Γ f^{n+½}; f acts on ξ.

    The one linear system of the package: :func:`discrete_system` builds it for the wing/store; the branch code
    (``wingstore.analysis.branches``) takes any system in this form (the implicit form for frequency-domain
    work, Φ = L1⁻¹L0 and Γ = L1⁻¹S for the march), e.g. a typical section given by its L1, L0, S alone.
    """

    speed: float  #: U [m/s]
    dt: float  #: Δt [s]
    L1: np.ndarray  #: (n, n)
    L0: np.ndarray  #: (n, n)
    S: np.ndarray  #: (n, n_dof) the force's columns (Δt on the momentum rows)
    Phi: np.ndarray | None = None  #: Φ = L1⁻¹L0 (n, n); computed from L1, L0 when not given
    Gamma: np.ndarray | None = None  #: Γ = L1⁻¹S (n, n_dof); computed with Φ
    layout: StateLayout | None = None  #: the wing/store state layout (None for a system given by its matrices)
    linear_spring: bool | None = None  #: whether the aft spring is in K (None: not built from a model)

    def __post_init__(self) -> None:
        if self.Phi is None or self.Gamma is None:
            # one LU for both right-hand sides
            n = self.L1.shape[0]
            PG = np.linalg.solve(self.L1, np.hstack([self.L0, self.S]))
            object.__setattr__(self, "Phi", np.ascontiguousarray(PG[:, :n]))
            object.__setattr__(self, "Gamma", np.ascontiguousarray(PG[:, n:]))

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues z of the one-step map Φ."""
        return np.linalg.eigvals(self.Phi)

    @cached_property
    def continuous_eigenvalues(self) -> np.ndarray:
        """λ = ln z / Δt [1/s]."""
        return np.log(self.eigenvalues().astype(complex)) / self.dt


def discrete_system(model: AeroelasticModel, speed: float, linear_spring: bool = True,
                    full_lattice: bool = False) -> DiscreteSystem:
    """Assemble Φ and Γ of the coupled system at airspeed ``speed`` [m/s].

    The aerodynamics is the model's ROM (``[rom]``), or the whole lattice with ``full_lattice``.
    ``linear_spring=False`` leaves the aft spring out (the nonlinear march applies it through the
    freeplay law).
    """
    _check_speed(speed)
    L1, L0, S, lay, dt = _assemble(model, speed, linear_spring, _coupling_blocks(model, speed, full_lattice))
    return _frozen(DiscreteSystem(speed=speed, dt=dt, L1=L1, L0=L0, S=S, layout=lay, linear_spring=linear_spring))


def discrete_systems(models, speed: float, linear_spring: bool = True,
                     full_lattice: bool = False) -> list[DiscreteSystem]:
    """:func:`discrete_system` of each of ``models`` at one airspeed, built as a batch: equal to the one-by-one
    build bit for bit.

    The models may differ in what a march lets differ per case — the stores' mass, inertia, spring and
    geometry, the air and the damping (``wingstore.analysis.simulate``) — over one wing and ROM.  What depends
    only on the wing, the ROM, the speed and the air density (the downwash operator E and the aerodynamic
    products G₁E, G₀E, ρU²Δt Fp C, … of the aerodynamic and momentum rows, most of a build's arithmetic) is
    formed once per density, by the same expressions; only the structural blocks (M, C, K, each store's slender
    body) are formed per model; and every L1 Φ = L0, L1 Γ = S is solved in one stacked LAPACK call
    (``np.linalg.solve`` over the stack: the same ``gesv`` per system as one solve, hence the same bits).

    Why not a low-rank update of one shared factorisation: the store's mass and inertia do enter L1 through a
    rank-2 change of the momentum rows (M₁ψ(p₁)ψ(p₁)ᵀ ⊕ J_β, and J_β in the store's damping), so Woodbury's
    identity L1⁻¹ = L1₀⁻¹ − Z (I + D H)⁻¹ D Wᵀ L1₀⁻¹ (W = the two directions in the momentum rows, D their
    changes, Z = L1₀⁻¹W, H = WᵀZ) gives Φ = Φ₀ + Z Qᵀ and Γ = Γ₀ + Z Rᵀ with Q, R of two columns — but a
    31 × 31 LU costs about 0.2 ms, less than the Python of one model, so the update would save nothing
    measurable and would change every Φ in its last bits (and the air density and the plate damping enter
    with rank N + S, where no update is cheap).
    """
    _check_speed(speed)
    models = list(models)
    blocks: dict = {}
    parts = []
    for m in models:
        key = (id(m.wing), m.n_dof, m.config.rom, m.config.air.density)
        if key not in blocks:
            blocks[key] = _coupling_blocks(m, speed, full_lattice)
        parts.append(_assemble(m, speed, linear_spring, blocks[key]))
    if not parts:
        return []
    out = []
    for size in sorted({p[3].size for p in parts}):  # one stack per state size (models with other store counts)
        idx = [k for k, p in enumerate(parts) if p[3].size == size]
        L1 = np.stack([parts[k][0] for k in idx])
        rhs = np.stack([np.hstack([parts[k][1], parts[k][2]]) for k in idx])
        PG = np.linalg.solve(L1, rhs)
        for j, k in enumerate(idx):
            L1k, L0k, Sk, lay, dt = parts[k]
            out.append((k, DiscreteSystem(speed=speed, dt=dt, L1=L1k, L0=L0k, S=Sk, layout=lay,
                                          linear_spring=linear_spring,
                                          Phi=np.ascontiguousarray(PG[j, :, :size]),
                                          Gamma=np.ascontiguousarray(PG[j, :, size:]))))
    return [_frozen(sys_) for _, sys_ in sorted(out, key=lambda t: t[0])]


def _check_speed(speed: float) -> None:
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed: must be a positive finite number (got {speed!r})")


def _frozen(system: DiscreteSystem) -> DiscreteSystem:
    for a in (system.L1, system.L0, system.S):
        a.setflags(write=False)
    return system


def _coupling_blocks(model: AeroelasticModel, speed: float, full_lattice: bool) -> dict:
    """The parts of L1, L0 that depend on the wing, the ROM, the speed and the air density only (eqs 25, 30, 34):
    the aerodynamic rows and the aerodynamic terms of the momentum rows, on ξ of ``model``'s size."""
    wing = model.wing
    ss = model.aero(full_lattice)
    g = wing.lattice.geometry
    dt = g.dx / speed
    rho = model.config.air.density
    n = model.n_dof
    N = wing.n_modes
    # downwash: ŵ = E1 ξ̇ + E0 ξ
    E1 = np.zeros((g.n_wing, n))
    E0 = np.zeros((g.n_wing, n))
    E1[:, :N] = wing.psi_colloc / speed
    E0[:, :N] = wing.dpsi_dx_colloc
    E = np.hstack([E1, E0])  # on θ = [ξ̇, ξ]
    # loads on ξ: Q = ρU² (Fp γ̂ⁿ⁺¹ + Fm γ̂ⁿ), γ̂ = C s + D E θ
    Fp = np.zeros((n, wing.lattice.n))
    Fm = np.zeros_like(Fp)
    Fp[:N], Fm[:N] = wing.load_plus, wing.load_minus
    q = rho * speed**2
    out = {"n": n, "r": ss.n_states, "N": N, "dt": dt, "Z": ss.Z,
           "G1E": -ss.G1 @ E, "G0E": ss.G0 @ E,
           "FpC": dt * q * Fp @ ss.C, "FpDE": dt * q * Fp @ ss.D @ E,
           "FmC": dt * q * Fm @ ss.C, "FmDE": dt * q * Fm @ ss.D @ E, "Kc": None}
    if ss.R is not None:  # rate correction: Q_c^{n+½} = ρU² (Fp + Fm) R (ŵⁿ⁺¹ - ŵⁿ)
        out["Kc"] = dt * q * (Fp + Fm) @ ss.R @ E
    return out


def _assemble(model: AeroelasticModel, speed: float, linear_spring: bool, b: dict):
    """L1, L0, S, the layout and Δt of ``model`` at ``speed`` from its :func:`_coupling_blocks` ``b``."""
    n, r, N, dt = b["n"], b["r"], b["N"], b["dt"]
    lay = StateLayout(n_aero=r, n_modes=N, n_stores=model.n_stores)
    M, C, K = structural_matrices(model, speed, linear_spring)
    size = lay.size
    L1 = np.zeros((size, size))
    L0 = np.zeros((size, size))
    a, v, d = lay.aero, lay.velocity, lay.displacement
    th = slice(r, size)
    # aerodynamic rows
    L1[a, a] = np.eye(r)
    L1[a, th] = b["G1E"]
    L0[a, a] = b["Z"]
    L0[a, th] = b["G0E"]
    # momentum rows (× Δt)
    L1[v, v] = M + 0.5 * dt * C
    L1[v, d] = 0.5 * dt * K
    L0[v, v] = M - 0.5 * dt * C
    L0[v, d] = -0.5 * dt * K
    L1[v, a] -= b["FpC"]
    L1[v, th] -= b["FpDE"]
    L0[v, a] += b["FmC"]
    L0[v, th] += b["FmDE"]
    if b["Kc"] is not None:
        L1[v, th] -= b["Kc"]
        L0[v, th] -= b["Kc"]
    # kinematic rows
    L1[d, d] = np.eye(n)
    L1[d, v] = -0.5 * dt * np.eye(n)
    L0[d, d] = np.eye(n)
    L0[d, v] = 0.5 * dt * np.eye(n)
    S = np.zeros((size, n))
    S[v] = dt * np.eye(n)
    return L1, L0, S, lay, dt


def dynamic_stiffness(system: DiscreteSystem, z: np.ndarray, half: np.ndarray, displacement: np.ndarray):
    """(X, D) per harmonic: the states and forces of unit displacement harmonics, (z L1 - L0) X = z^{1/2} S F with
    P X = Ξ, i.e. F = D Ξ and X = Xb Ξ (D = G⁻¹ of the receptance G = z^{1/2} P (z L1 - L0)⁻¹ S;
    ``wingstore.analysis.branches.harmonic``'s docstring), z, half = z^{1/2} (K,).  Solved as one bordered
    system [[z L1 - L0, -z^{1/2} S], [P, 0]] per harmonic, so a degree of freedom whose only stiffness is a freeplay spring (left out of the linear map: a
    store of zero mass and body, whose z = 1 matrix z L1 - L0 is singular) still has its D (a zero row there).
    Returns Xb (K, n_state, n) and D (K, n, n)."""
    L1, L0, S = system.L1, system.L0, system.S
    ns, n = L1.shape[0], len(displacement)
    A = z[:, None, None] * L1 - L0
    a_scale = float(np.abs(A).max())
    sigma = float(np.abs(S).max()) / a_scale  # the border's columns and rows scaled like A's
    B = np.zeros((z.size, ns + n, ns + n), complex)
    B[:, :ns, :ns] = A
    B[:, :ns, ns:] = -(half / sigma)[:, None, None] * S
    B[:, ns + np.arange(n), np.asarray(displacement)] = a_scale
    rhs = np.zeros((ns + n, n), complex)
    rhs[ns:] = a_scale * np.eye(n)
    Y = np.linalg.solve(B, np.broadcast_to(rhs, (z.size,) + rhs.shape))
    return Y[:, :ns], Y[:, ns:] / sigma
