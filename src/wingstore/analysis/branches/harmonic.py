"""Harmonic balance of the discrete-time map: residual and Jacobian (:class:`HarmonicBalance`).

Harmonic balance of the map (exact elimination of the aerodynamics)
-------------------------------------------------------------------
With K(φ) = Σ X_k e^{ikφ}, Ξ_k = P X_k and z_k = e^{ikθ}, the midpoint of the
step n → n+1 is, at the phase ψ = φ + θ/2 of the half step, m(ψ) = Σ c_k Ξ_k e^{ikψ}
with c_k = cos(kθ/2); the force sequence f(ξ^{n+½}) is the sampled periodic
function f(m(ψ)) = Σ F_k e^{ikψ}, which enters the step with z_k^{1/2}:

    (z_k L1 - L0) X_k = z_k^{1/2} S F_k.

The aerodynamic and velocity states are eliminated exactly per harmonic:
Ξ_k = G_k F_k with the receptance G_k = z_k^{1/2} P (z_k L1 - L0)⁻¹ S, and the
unknowns are the displacement harmonics only (DC and all k ≤ H, even ones
included), n_dof (2H+1) reals, plus ω and U:

    D_k(ω, U) Ξ_k - F_k(Ξ, ω) = 0,   D_k = G_k⁻¹,   k = 0 … H,

one phase condition (the integral condition Σ k Im(Ξ_kᴴ,ref Ξ_k) = 0 against the
previous point) and the pseudo-arclength equation.  As H → ∞ this is exact for the
discrete system, aliasing included: the orbit, not a continuous-time model of it.

Force harmonics.  The von Kármán force is a cubic polynomial of ξ, so its
alternating frequency–time (AFT) evaluation on N_t ≥ 4H+1 samples is *exact*
(no aliasing into k ≤ H, nor into its Jacobian's 2H harmonics).  The freeplay
spring f = -k a (x_s - clip(x_s, -δ, δ)), x_s = aᵀξ, is integrated exactly:
the crossings of x_s(ψ) = ±δ are located (grid bracketing + safeguarded Newton
on the trigonometric polynomial) and the Fourier integrals of the piecewise-linear
law are evaluated in closed form; its Jacobian is the Toeplitz matrix of the
contact indicator's Fourier coefficients (the law is continuous, so the moving
crossing points contribute nothing).  ``freeplay="aft"`` samples it instead.
Measured (y_s/c = 0.68, d = 0.5, no plate term, 25.5 m/s): both give the orbit to
its truncation error (w_tip rms vs H = 40: 3.4e-5 / 2.3e-5 at H = 8, 2.3e-6 / 3.9e-6
at H = 15) at the same cost (Jacobian 4–6 ms vs 3–5 ms), but AFT breaks the phase
equivariance by its aliasing: its trivial Floquet multiplier is off by 3e-2 (N_t =
16(H+1), H = 8) … 1.4e-3 (N_t = 64(H+1), H = 15) instead of 7e-13, and its near-1
multipliers move by the same amount, enough to flip a stability call.  Exact
integration makes the truncated equations exactly equivariant under a phase shift,
which is what makes the trivial Floquet multiplier 1 to round-off.

Forces of the velocity and acceleration (the large-deflection plate).  Its force
(``wingstore.forcelaws``) is -∂V/∂q with V quartic (indefinite weights) plus sextic (in
the first modes), and the inertia of the slaved in-plane motion, f_I = -4 Σ_m (S_m q)
[(S_m q)·q̈ + (S_m q̇)·q̇]; the march evaluates it for the step n → n+1 at

    f^{n+½} = f(½(ξⁿ + ξⁿ⁺¹), ½(ξ̇ⁿ + ξ̇ⁿ⁺¹), (ξ̇ⁿ⁺¹ - ξ̇ⁿ)/Δt),

ξ̇ = Pv x the velocity states.  On the circle their harmonics V_k = Pv X_k are linear
in the force harmonics per harmonic, like the displacements: V_k = Gv_k F_k with
Gv_k = z_k^{1/2} Pv (z_k L1 - L0)⁻¹ S (other rows of the same solve), so V_k = T_k Ξ_k
with T_k = Gv_k D_k, and the unknowns stay the displacement harmonics.  At the
half-step phase the midpoint velocity is the same average as the displacement and
the step's difference carries z_k^{1/2} - z_k^{-1/2}:

    m(ψ) = Σ c_k Ξ_k e^{ikψ},  m_v(ψ) = Σ c_k T_k Ξ_k e^{ikψ},  m_a(ψ) = Σ s_k T_k Ξ_k e^{ikψ},

s_k = (z_k^{1/2} - z_k^{-1/2})/Δt = 2i sin(kθ/2)/Δt, and F_k are the harmonics of
f(m, m_v, m_a).  (The trapezoidal kinematic rows make T_k = (2i/Δt) tan(kθ/2) I, i.e.
m_v = (ξⁿ⁺¹ - ξⁿ)/Δt; the receptances give that to 1.3e-14, measured, without the
code knowing the scheme's rows.)  The force is a polynomial of degree 5 in (m, m_v,
m_a) together (the sextic's quintic; the inertia is cubic, q q q̈ and q q̇ q̇), its
Jacobian of degree 4, so N_t ≥ 6H+1 samples make its harmonics k ≤ H and the
Jacobian's 2H exact (N_t = (g+1)H + 2 for degree g: 6H+2 here).  The Jacobian in Ξ:
with τ^q, τ^v, τ^a the harmonics of ∂f/∂ξ, ∂f/∂ξ̇, ∂f/∂ξ̈ sampled along the orbit (the
compiled law's analytic derivatives, ``NonlinearForces.jacobian(all_three=True)``),

    δF_k = Σ_{l=-H…H} (τ^q_{k-l} c_l + τ^v_{k-l} c_l T_l + τ^a_{k-l} s_l T_l) δΞ_l,

δΞ_{-l} = conj δΞ_l, and the factors of l < 0 the conjugates (T_{-l} = conj T_l for a
real system, s_{-l} = conj s_l); the freeplay's contact integrals are unchanged (they
act on the midpoint displacement).  Measured (y_s/c = 0.68, d = 0, H = 8): the orbit
against the package's march (60 s from its tip maximum) 2.2e-4, 4.9e-5, 1.9e-4,
2.4e-3 in w_tip rms at 26, 27, 28, 29 m/s (2.7 … 18 h; the last is H = 8's own
truncation, 2.3e-3 against H = 40) and ≤ 2.7e-4 in frequency; leaving the inertia
out would move the rms by 0.3, 0.6, 1.3, 4.8 %, the sextic by 0.007, 0.06, 0.3, 4.0 %.
At d = 0.5 (the stable piece at 0.26–0.28 h, 25.665–25.69 m/s) ≤ 5.3e-4 and ≤ 7e-5.
The map marched from the H = 15 orbit at 26 m/s stays on it to 3e-13 over three
periods.  Convergence (whole orbit against H = 40): 2.2e-5, 4.4e-6, 1.0e-7, 2.2e-9,
6.9e-11 at H = 3, 5, 7, 10, 12 at 26 m/s (2.7 h, odd harmonics only); at 10 h (28 m/s)
3.0e-3, 1.1e-3, 2.8e-4, 1.6e-4, 1.3e-4, 5.9e-7 at H = 3, 5, 7, 10, 12, 15, and at 18 h
(29 m/s) not monotone: 3.4e-3, 2.3e-3, 2.5e-3, 3.1e-3, 2.5e-5 at H = 7, 10, 12, 15, 20.

Convergence in H (error of the whole orbit against H = 60): exponential for d = 0
(1.8e-2, 7.9e-4, 6.6e-5, 7.8e-6, 5.4e-7, 3.0e-8, 9.7e-11 at H = 2, 3, 5, 7, 9, 12, 15;
odd harmonics only), algebraic ≈ H^-3.8 with freeplay (4.6e-2, 3.7e-3, 4.5e-4,
3.6e-4, 1.2e-5, 4.4e-6, 2.9e-7 at H = 2, 3, 6, 10, 15, 20, 40).

Jacobian: analytic for Ξ (block-diagonal D_k plus the Toeplitz blocks of the
force Jacobian's harmonics), forward differences for ω and U (D_k, c_k and Δt
depend on them).

Several stores.  Each store's spring (``BranchProblem.springs``: its own vector a_s,
stiffness k_s and gap δ_s) adds its own exact contact integrals to F_k and its own
−k_s χ_s a_s a_sᵀ Toeplitz blocks to the Jacobian (χ_s the Fourier coefficients of its
contact indicator); the unknowns are scaled by the smallest gap.  D_k is obtained from
the bordered system [[z_k L1 − L0, −z_k^{1/2} S], [P, 0]] (``problem.dynamic_stiffness``),
which also holds where z L1 − L0 is singular at z = 1 (a store held by its spring
alone, zero mass and body); a displacement held by nothing (zero spring too) has its
DC harmonic pinned to 0 (``problem.free_dofs``).
"""

from __future__ import annotations

import numpy as np

from .contact import _contact
from .problem import BranchProblem, dynamic_stiffness, free_dofs

__all__ = ["HarmonicBalance"]


class HarmonicBalance:
    """Residual and Jacobian of the harmonic balance of the map (module docstring).

    Unknowns, scaled: u = pack(Ξ_k / (ℓ s)), w = ω/ω_ref, v = U/U_ref; ``pack`` stacks
    [Ξ_0, Re Ξ_1, Im Ξ_1, …, Re Ξ_H, Im Ξ_H] (rows of n_dof).
    """

    def __init__(self, problem: BranchProblem, harmonics: int, omega_ref: float, speed_ref: float,
                 n_time: int | None = None, freeplay: str = "exact", n_grid: int | None = None):
        if harmonics < 1:
            raise ValueError("harmonics: need at least 1")
        if freeplay not in ("exact", "aft"):
            raise ValueError("freeplay: 'exact' or 'aft'")
        self.problem = p = problem
        self.H = H = int(harmonics)
        self.n = n = p.n_dof
        self.freeplay = freeplay
        if p.rates and p.velocity is None:
            raise ValueError("problem: rate_force needs the velocity indices")
        self.rates = p.rates
        # exact for a polynomial of degree g and for its Jacobian's 2H harmonics: (g + 1) H + 1 samples
        deg = max(3, int(p.rate_degree)) if p.rates else 3
        nt_min = (deg + 1) * H + 2
        if freeplay == "aft" and p.gapped:
            nt_min = max(nt_min, 16 * (H + 1))
        self.Nt = int(max(n_time or 0, nt_min))
        if self.Nt < (deg + 1) * H + 1:
            raise ValueError(f"n_time: must be at least {deg + 1}H+1")
        self.n_grid = int(n_grid or max(256, 16 * (H + 1)))
        self.k = np.arange(H + 1)
        self.omega_ref, self.speed_ref = float(omega_ref), float(speed_ref)
        # the unknowns' length: the (smallest) freeplay gap, else h
        self.ell = min(p.springs[j].gap for j in p.gapped) if p.gapped else p.length
        self.s = self.ell * p.dof_scale
        self.size = n * (2 * H + 1)
        # residual scale: the engaged static stiffness at the reference point, per DOF
        D0 = self.transfer(omega_ref, speed_ref)[0][0].real
        self.free = free_dofs(p, D0)  # held by nothing: their DC harmonic pinned to 0 (``free_dofs``)
        Jl = p.jacobian(np.zeros(n))
        for j in p.gapped:  # each gapped spring taken engaged
            Jl = Jl - p.springs[j].stiffness * np.outer(p.springs[j].vector, p.springs[j].vector)
        d = np.abs(np.diag(D0 - Jl))
        self.r = self.s * np.maximum(d, 1e-6 * d.max())
        rre = np.concatenate([[0], 2 * self.k[1:] - 1])
        self._rre, self._rim = rre, 2 * self.k[1:]

    # ---- packing
    def pack(self, Z: np.ndarray) -> np.ndarray:
        """Real unknowns [Z_0, Re Z_1, Im Z_1, …] of complex harmonics Z (H+1, n)."""
        out = np.empty((2 * self.H + 1, self.n))
        out[0] = Z[0].real
        out[1::2] = Z[1:].real
        out[2::2] = Z[1:].imag
        return out.ravel()

    def unpack(self, u: np.ndarray) -> np.ndarray:
        """Complex harmonics (H+1, n) of real unknowns u (the inverse of :meth:`pack`)."""
        a = u.reshape(2 * self.H + 1, self.n)
        Z = np.empty((self.H + 1, self.n), complex)
        Z[0] = a[0]
        Z[1:] = a[1::2] + 1j * a[2::2]
        return Z

    def xi(self, y: np.ndarray) -> np.ndarray:
        """Physical displacement harmonics Ξ_k (H+1, n) of y."""
        return self.unpack(y[: self.size]) * self.s

    def omega(self, y) -> float:
        """ω [rad/s] of the unknowns y."""
        return float(y[self.size] * self.omega_ref)

    def speed(self, y) -> float:
        """U [m/s] of the unknowns y."""
        return float(y[self.size + 1] * self.speed_ref)

    def to_y(self, Xi: np.ndarray, omega: float, speed: float) -> np.ndarray:
        """The scaled unknowns y of the displacement harmonics Ξ (H+1, n), ω [rad/s] and U [m/s]."""
        return np.concatenate([self.pack(Xi / self.s), [omega / self.omega_ref, speed / self.speed_ref]])

    # ---- linear part
    def transfer(self, omega: float, speed: float, rates: bool = False):
        """D_k = G_k⁻¹ (H+1, n, n), and θ = ωΔt; with ``rates`` also (Cv_k, Ca_k) (H+1, n, n) each, the
        harmonics of the midpoint velocity and of the step's acceleration per displacement harmonic
        (module docstring): Cv_k = c_k Gv_k D_k, Ca_k = (2i sin(kθ/2)/Δt) Gv_k D_k."""
        sy = self.problem.system(speed)
        theta = omega * sy.dt
        z = np.exp(1j * self.k * theta)
        Xb, D = dynamic_stiffness(sy, z, np.exp(0.5j * self.k * theta), self.problem.displacement)
        if not rates:
            return D, theta
        T = Xb[:, self.problem.velocity, :]  # V_k = Gv_k D_k Ξ_k
        Cv = np.cos(0.5 * self.k * theta)[:, None, None] * T
        Ca = (2j * np.sin(0.5 * self.k * theta) / sy.dt)[:, None, None] * T
        return D, theta, (Cv, Ca)

    # ---- nonlinear part
    def forces(self, Xi: np.ndarray, theta: float, jacobian: bool = True, info: dict | None = None,
               rates: tuple | None = None):
        """Force harmonics F_k (H+1, n) at the half-step phase and the force Jacobian's harmonics τ_p
        (4H+1, n, n), p = -2H…2H.

        With a ``rate_force`` (``self.rates``), ``rates`` = (Cv, Ca) of :meth:`transfer` and τ is
        (3, 4H+1, n, n): the harmonics of ∂f/∂ξ, ∂f/∂ξ̇ and ∂f/∂ξ̈ at the half step."""
        p, H, n, Nt = self.problem, self.H, self.n, self.Nt
        c = np.cos(0.5 * self.k * theta)
        M = c[:, None] * Xi
        F = np.zeros((H + 1, n), complex)
        if self.rates:
            if rates is None:
                raise ValueError("rates: the force depends on the velocity and acceleration; pass transfer's rates")
            tau3 = np.zeros((3, 4 * H + 1, n, n), complex) if jacobian else None
            tau = tau3[0] if jacobian else None
        else:
            tau = np.zeros((4 * H + 1, n, n), complex) if jacobian else None
        springs = p.springs
        aft = [sp for sp in springs if sp.gap > 0 and self.freeplay == "aft"]  # sampled with the plate force
        aft_spring = bool(aft)
        if self.rates:
            # the samples of the midpoint displacement, midpoint velocity and acceleration at ψ_j = 2πj/N_t
            Cv, Ca = rates
            X = np.zeros((3, Nt // 2 + 1, n), complex)
            X[0, : H + 1] = M * Nt
            X[1, : H + 1] = np.einsum("kij,kj->ki", Cv, Xi) * Nt
            X[2, : H + 1] = np.einsum("kij,kj->ki", Ca, Xi) * Nt
            m, mv, ma = np.fft.irfft(X, n=Nt, axis=1)
            f = p.rate_force(m, mv, ma)
            for sp in aft:
                f = f + sp.force(m)
            F += np.fft.rfft(f, axis=0)[: H + 1] / Nt
            if jacobian:
                J = np.stack(p.rate_jacobian(m, mv, ma))
                for sp in aft:
                    J[0] += sp.jacobian(m)
                Jh = np.fft.fft(J, axis=1) / Nt
                tau3 += Jh[:, np.arange(-2 * H, 2 * H + 1) % Nt]
        elif p.cubic_force is not None or aft_spring:
            X = np.zeros((Nt // 2 + 1, n), complex)
            X[: H + 1] = M * Nt
            m = np.fft.irfft(X, n=Nt, axis=0)
            f = np.zeros_like(m)
            J = np.zeros((Nt, n, n)) if jacobian else None
            if p.cubic_force is not None:
                f += p.cubic_force(m)
                if jacobian:
                    J += p.cubic_jacobian(m)
            for sp in aft:
                f += sp.force(m)
                if jacobian:
                    J += sp.jacobian(m)
            F += np.fft.rfft(f, axis=0)[: H + 1] / Nt
            if jacobian:
                Jh = np.fft.fft(J, axis=0) / Nt
                tau += Jh[np.arange(-2 * H, 2 * H + 1) % Nt]
        # each store's spring: linear (δ = 0) or its exact contact integrals against its own ±δ_s
        for j, sp in enumerate(springs):
            if sp.gap > 0 and self.freeplay == "aft":
                continue
            aa = np.outer(sp.vector, sp.vector)
            key = "" if j == 0 else f"_{j}"
            if sp.gap == 0:
                F += -sp.stiffness * (M @ sp.vector)[:, None] * sp.vector
                if jacobian:
                    tau[2 * H] += -sp.stiffness * aa
                if info is not None:
                    xs = M @ sp.vector
                    info["x_amp" + key] = float(np.abs(xs[1:]).sum() * 2)
            else:
                s = M @ sp.vector
                chp, chm, x_min, x_max = _contact(s, sp.gap, self.n_grid)
                chi = chp + chm
                sfull = np.concatenate([np.conj(s[:0:-1]), s])  # m = -H…H
                idx = self.k[:, None] - np.arange(-H, H + 1)[None, :] + 2 * H
                G = chi[idx] @ sfull - sp.gap * (chp[self.k + 2 * H] - chm[self.k + 2 * H])
                G[0] = G[0].real
                F += -sp.stiffness * G[:, None] * sp.vector
                if jacobian:
                    tau += -sp.stiffness * chi[:, None, None] * aa
                if info is not None:
                    info.update({"x_min" + key: x_min, "x_max" + key: x_max, "contact" + key: float(chi[2 * H].real)})
        return (F, tau3) if self.rates else (F, tau)

    def orbit_forces(self, Xi: np.ndarray, omega: float, speed: float, jacobian: bool = True):
        """(D, θ, F, τ, rates) of the orbit Ξ at (ω, U): :meth:`transfer` and :meth:`forces` together (rates
        None without a ``rate_force``)."""
        if self.rates:
            D, theta, rates = self.transfer(omega, speed, rates=True)
        else:
            (D, theta), rates = self.transfer(omega, speed), None
        F, tau = self.forces(Xi, theta, jacobian=jacobian, rates=rates)
        return D, theta, F, tau, rates

    # ---- residual and Jacobian
    def residual(self, y: np.ndarray) -> np.ndarray:
        """The scaled residual R(y) = (D_k Ξ_k − F_k) / r of the balance, packed."""
        Xi = self.xi(y)
        if self.rates:
            D, _, F, _, _ = self.orbit_forces(Xi, self.omega(y), self.speed(y), jacobian=False)
            return self._pin(self.pack((np.einsum("kij,kj->ki", D, Xi) - F) / self.r), y)
        D, theta = self.transfer(self.omega(y), self.speed(y))
        F, _ = self.forces(Xi, theta, jacobian=False)
        return self._pin(self.pack((np.einsum("kij,kj->ki", D, Xi) - F) / self.r), y)

    def _pin(self, R: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The DC rows of the free displacements (:func:`~.problem.free_dofs`) replaced by Ξ_0 = 0."""
        if self.free.size:
            R[self.free] = y[self.free]
        return R

    def jacobian(self, y: np.ndarray, fd_step: float = 1e-7):
        """(R, ∂R/∂y) with ∂R/∂u analytic and ∂R/∂w, ∂R/∂v by forward differences."""
        H, n = self.H, self.n
        Xi = self.xi(y)
        om, U = self.omega(y), self.speed(y)
        K = self.k
        if self.rates:
            # δF_k = Σ_l (τq_{k-l} c_l + τv_{k-l} Cv_l + τa_{k-l} Ca_l) δΞ_l over l = -H…H (module docstring)
            D, theta, F, tau, (Cv, Ca) = self.orbit_forces(Xi, om, U)
            c = np.cos(0.5 * self.k * theta)
            dm, dp = K[:, None] - K[None, :] + 2 * H, K[:, None] + K[None, :] + 2 * H
            Tm = tau[0][dm] * c[None, :, None, None]
            Tp = tau[0][dp] * c[None, :, None, None]
            for tb, C in ((tau[1], Cv), (tau[2], Ca)):
                Tm += tb[dm] @ C
                Tp += tb[dp] @ C.conj()
        else:
            D, theta = self.transfer(om, U)
            F, tau = self.forces(Xi, theta)
            c = np.cos(0.5 * self.k * theta)
            Tm = tau[K[:, None] - K[None, :] + 2 * H] * c[None, :, None, None]
            Tp = tau[K[:, None] + K[None, :] + 2 * H] * c[None, :, None, None]
        R = self._pin(self.pack((np.einsum("kij,kj->ki", D, Xi) - F) / self.r), y)
        P = Tm + Tp
        P[:, 0] = Tm[:, 0]
        Q = 1j * (Tm - Tp)
        rre, rim = self._rre, self._rim
        Jr = np.zeros((2 * H + 1, n, 2 * H + 1, n))
        Jr[rre[:, None], :, rre[None, :], :] = -P.real
        Jr[rim[:, None], :, rre[None, :], :] = -P[1:].imag
        Jr[rre[:, None], :, rim[None, :], :] = -Q[:, 1:].real
        Jr[rim[:, None], :, rim[None, :], :] = -Q[1:, 1:].imag
        Jr[0, :, 0, :] += D[0].real
        r1 = rre[1:]
        Jr[r1, :, r1, :] += D[1:].real
        Jr[r1, :, rim, :] += -D[1:].imag
        Jr[rim, :, r1, :] += D[1:].imag
        Jr[rim, :, rim, :] += D[1:].real
        Ju = Jr.reshape(self.size, self.size)
        rs = np.tile(1.0 / self.r, 2 * H + 1)
        cs = np.tile(self.s, 2 * H + 1)
        Ju = rs[:, None] * Ju * cs[None, :]
        out = np.empty((self.size, self.size + 2))
        out[:, : self.size] = Ju
        if self.free.size:
            out[self.free] = 0.0
            out[self.free, self.free] = 1.0
        for j in (0, 1):
            yy = y.copy()
            yy[self.size + j] += fd_step
            out[:, self.size + j] = (self.residual(yy) - R) / fd_step
        return R, out

    def tip_rms(self, y: np.ndarray) -> float:
        """w_tip rms / h of the orbit y."""
        w = self.xi(y) @ self.problem.tip / self.problem.length
        return float(np.sqrt(w[0].real ** 2 + 2 * np.sum(np.abs(w[1:]) ** 2)))

    def outputs(self, y: np.ndarray) -> dict:
        """Amplitudes and frequency of the orbit y (rms over the period, about zero)."""
        p = self.problem
        Xi = self.xi(y)
        om = self.omega(y)
        w = Xi @ p.tip / p.length
        rms = lambda v: float(np.sqrt(v[0].real ** 2 + 2 * np.sum(np.abs(v[1:]) ** 2)))  # noqa: E731
        n = 256
        ph = 2 * np.pi * np.arange(n) / n
        E = np.exp(1j * np.outer(ph, self.k))
        E[:, 1:] *= 2
        wt = (E @ w).real
        out = dict(speed_m_s=self.speed(y), frequency_hz=om / (2 * np.pi), w_tip_rms_over_h=rms(w),
                   w_tip_peak_over_h=float(np.abs(wt).max()), w_tip_mean_over_h=float(w[0].real))
        if p.beta_index is not None:
            b = Xi[:, p.beta_index] * (180.0 / np.pi)
            bt = (E @ b).real
            out.update(beta_rms_deg=rms(b), beta_mean_deg=float(b[0].real), beta_peak_deg=float(np.abs(bt).max()))
        else:
            out.update(beta_rms_deg=float("nan"), beta_mean_deg=float("nan"), beta_peak_deg=float("nan"))
        several = len(p.beta_indices) > 1
        for j, name in zip(p.beta_indices[1:] if several else (), p.store_names[1:]):
            b = Xi[:, j] * (180.0 / np.pi)
            out.update({f"beta_rms_{name}_deg": rms(b), f"beta_mean_{name}_deg": float(b[0].real),
                        f"beta_peak_{name}_deg": float(np.abs((E @ b).real).max())})
        if p.spring is not None:
            theta = om * p.time_step(self.speed(y))  # θ = ωΔt, as in transfer (no map built for it)
            c = np.cos(0.5 * self.k * theta)
            names = p.spring_names
            for j, sp in enumerate(p.springs):
                key = "" if j == 0 else f"_{names[j]}"
                if sp.gap > 0:
                    s = (c[:, None] * Xi) @ sp.vector
                    _, _, xmin, xmax = _contact(s, sp.gap, self.n_grid, extremes=True)
                    out.update({"x_min_over_gap" + key: xmin / sp.gap, "x_max_over_gap" + key: xmax / sp.gap})
                else:
                    out.update({"x_min_over_gap" + key: float("nan"), "x_max_over_gap" + key: float("nan")})
        # share of the motion in the harmonics above the first (a convergence indicator)
        tot = np.sum(np.abs(Xi[1:] / self.s) ** 2)
        out["higher_harmonic_share"] = float(np.sum(np.abs(Xi[2:] / self.s) ** 2) / tot) if tot > 0 else 0.0
        out["tail_share"] = float(np.sum(np.abs(Xi[-max(1, self.H // 3):] / self.s) ** 2) / tot) if tot > 0 else 0.0
        return out
