"""Floquet multipliers of the LCOs of the discrete-time map, and the map itself.

Why Hill's method for maps.  An LCO of the march is an invariant circle x = K(φ)
of the map with the rotation θ = ωΔt, which is irrational in general: the orbit
never closes after an integer number of steps, so there is no monodromy matrix of
an N-step shooting (taking N ≈ 2π/θ steps leaves a phase mismatch of up to θ/2
and errors of that order in the multipliers).  The linearised dynamics along the
circle, δxⁿ⁺¹ = A(φ + nθ) δxⁿ with the tangent map

    A(φ) = (L1 - ½ S J P)⁻¹ (L0 + ½ S J P),   J = ∂f/∂ξ at the half step,

is reducible: δxⁿ = μⁿ V(φ + nθ), which in Fourier series V = Σ V_k e^{ikφ} gives
the *linear* generalised eigenproblem

    μ [z_k L1 V_k - ½ S Σ_l J̃_{k-l} z_l P V_l] = L0 V_k + ½ S Σ_l J̃_{k-l} P V_l,

z_k = e^{ikθ}, J̃_p the Fourier coefficients of J(m(φ + θ/2)) — exactly those of
the harmonic balance (``wingstore.analysis.branches``): the cubic's by an
alias-free AFT, the freeplay's as the contact indicator's exact coefficients.
At μ = 1 the matrix is the harmonic-balance Jacobian, whose null vector is the
phase shift (ikX_k): with the same harmonics H the trivial multiplier is 1 to
round-off and the Newton tolerance.

Forces of the velocity and acceleration (the large-deflection plate; the
``rate_force`` of ``branches.BranchProblem``).  The step's force is f(ξ_m, ξ̇_m, a)
with ξ_m = ½P(xⁿ + xⁿ⁺¹), ξ̇_m = ½Pv(xⁿ + xⁿ⁺¹), a = Pv(xⁿ⁺¹ - xⁿ)/Δt (Pv selecting
the velocity states), so its variation is linear in δxⁿ and δxⁿ⁺¹,

    δf = Jq ½P(δxⁿ + δxⁿ⁺¹) + Jv ½Pv(δxⁿ + δxⁿ⁺¹) + Ja Pv(δxⁿ⁺¹ - δxⁿ)/Δt,

(Jq, Jv, Ja = ∂f/∂ξ, ∂f/∂ξ̇, ∂f/∂ξ̈ at the half step), and L1 δxⁿ⁺¹ = L0 δxⁿ + S δf
gives the tangent map

    A(φ) = (L1 - S B)⁻¹ (L0 + S C),   B = ½ Jq P + (½ Jv + Ja/Δt) Pv,
                                       C = ½ Jq P + (½ Jv - Ja/Δt) Pv.

With B̃_p, C̃_p built from the coefficients J̃_p = z_p^{1/2} τ_p of the three blocks,

    μ [z_k L1 V_k - S Σ_l B̃_{k-l} z_l V_l] = L0 V_k + S Σ_l C̃_{k-l} V_l.

At μ = 1, B̃_{k-l} z_l + C̃_{k-l} = z_k^{1/2} (τ^q_{k-l} c_l P + τ^v_{k-l} c_l Pv +
τ^a_{k-l} s_l Pv) (using z_{k-l}^{1/2} z_l^{1/2} = z_k^{1/2}, ½(z_l + 1) = z_l^{1/2} c_l,
(z_l - 1)/Δt = z_l^{1/2} s_l): the linearisation of the full-state balance (z_k L1 -
L0) X_k = z_k^{1/2} S F_k(X), which the harmonic balance solves with the velocity and
aerodynamic states eliminated.  Its null vector is again the phase shift, so the
trivial multiplier stays 1 to round-off: measured 7e-14 … 5e-11 along the
large-deflection branches at y_s/c = 0.68 (H = 8, d = 0 and 0.5).

Each multiplier appears as copies μ e^{-ijθ} (eigenvector shifted by j
harmonics); the representative is the copy whose eigenvector is centred on k = 0
(harmonic centroid nearest 0).  The per-period multiplier is ρ = μ^{2π/θ}
(continuous-time Floquet multiplier of the sampled motion; copy-invariant), the
Floquet exponent η = ln μ / Δt [1/s].  Period doubling shows as ρ = -1 (an
eigenvector of half-integer harmonics, μ = e^{±iθ/2}·|μ|), Neimark–Sacker as a
complex pair crossing |ρ| = 1, a fold or symmetry breaking as a second ρ = +1.  The copies of the trivial
multiplier are e^{-ijθ} with the phase shift moved by j harmonics; the truncation perturbs them and can leave one
centred (measured: |μ| = 1 - 3.5e-5 at j = ±1, centroid 0.14–0.48, so ρ = 0.995, growth -0.045 1/s, at H = 4;
ρ = 1.006, +0.052 1/s, at H = 15), so they are recognised by their eigenvector instead
(:func:`_trivial_copies`) and dropped: an autonomous orbit has one trivial multiplier.

Half-wave symmetric orbits.  An orbit with odd harmonics only (x(φ + π) = -x(φ): d = 0, or crossing both gap
edges alike) has a Jacobian of even harmonics only, so the two matrices are block diagonal in the parity of the
harmonic and the eigenproblem is solved as its two blocks (:func:`_eig`, when their coupling is at round-off):
measured, the multipliers equal those of the whole matrix to 1e-12 … 1.3e-11, at 0.40 against 0.88 s per point at
y_s/c = 0.68, d = 0, H = 15.

Measured alternatives.  (1) N-step shooting with N = round(2π/θ) (the monodromy of
the tangent maps along the HB orbit): phase mismatch 0.006–0.023 rad on the wing,
trivial multiplier off by 2e-3 … 0.23 and the critical ones by 5–25 % (e.g. -2.81 vs
-3.49 at y_s/c = 0.68, d = 0.5, 25.28 m/s).  (2) Shift-invert Arnoldi at μ = 1 for
48 eigenvalues instead of the dense eigenproblem: 6–10× faster but it missed
critical multipliers (ρ = -0.85 ± 0.48i, |ρ| = 0.98; ρ = 4.6), whose well-resolved
copies lie far from μ = 1 (high-frequency content): rejected.  (3) H_s < H: the
trivial multiplier is no longer exact (2e-6 at H_s = 4, 5e-9 at 6, 1e-12 at 8 for a
smooth orbit) and with freeplay the critical ones move (1.665 at H_s = 8, 1.5613 at
11, 1.5612 at 15): the default is H_s = H.

The reference march :func:`march` advances full states by the same map (the package's
time step, ``wingstore.analysis.scheme``, solved to round-off): the independent check of
the multipliers (an orbit started on an unstable branch departs at the rate ln|ρ|/T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..config import Integrator
from ..coupling import dynamic_stiffness
from ..threads import one_blas_thread
from .scheme import MidpointStep
from .scheme import march as scheme_march

__all__ = ["FloquetResult", "floquet_multipliers", "orbit_states", "state_harmonics", "march", "problem_step", "resize"]


def orbit_states(hb, y: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """Full states K(φ) (len(phases), state_size) of the orbit y of ``hb`` (a ``HarmonicBalance``).

    X_k = (z_k L1 - L0)⁻¹ z_k^{1/2} S F_k: the aerodynamic and velocity harmonics that
    the harmonic balance eliminated.
    """
    X = state_harmonics(hb, y)
    E = np.exp(1j * np.outer(np.asarray(phases, float), hb.k))
    E[:, 1:] *= 2
    return (E @ X).real


def state_harmonics(hb, y: np.ndarray) -> np.ndarray:
    """X_k (H+1, state_size) of the orbit y: X_k = Xb_k Ξ_k, the states of the displacement harmonics
    (``wingstore.coupling.dynamic_stiffness``; equal to (z_k L1 - L0)⁻¹ z_k^{1/2} S F_k on the orbit, and defined
    also where z L1 - L0 is singular at z = 1: a degree of freedom held by a freeplay spring alone)."""
    p = hb.problem
    Xi = hb.xi(y)
    sy = p.system(hb.speed(y))
    theta = hb.omega(y) * sy.dt
    Xb, _ = dynamic_stiffness(sy, np.exp(1j * hb.k * theta), np.exp(0.5j * hb.k * theta), p.displacement)
    return np.einsum("kij,kj->ki", Xb, Xi)


@one_blas_thread()  # the matrices are small: BLAS held to one thread (``wingstore.threads``)
def march(problem, speed: float, x0: np.ndarray, n_steps: int, every: int = 1, tol: float = 1e-13,
          max_iter: int = 30) -> np.ndarray:
    """March the map from the full state x0 for ``n_steps``; returns the states (n_steps//every + 1, size).

    The step is the package's one time step (``wingstore.analysis.scheme.MidpointStep``, the scheme of
    ``wingstore.analysis.simulate``) on the problem's linear map and force, solved to round-off: one fixed-point
    correction, then Newton's method on the force until its residual is ``tol`` of the force scale (or
    ``max_iter`` iterations).
    """
    return scheme_march(problem_step(problem, speed, tol, max_iter), x0, n_steps, every)


def problem_step(problem, speed: float, tol: float = 1e-13, max_iter: int = 30) -> MidpointStep:
    """The time step of a ``BranchProblem`` (``wingstore.analysis.branches``) at ``speed``, solved to ``tol``.

    Its force scale is the spring's force at one length unit (k h), else the largest force at a tip deflection of
    one length unit."""
    sy = problem.system(speed)
    if problem.spring is not None:
        f_ref = problem.spring.stiffness * problem.length
    else:
        j = int(np.argmax(np.abs(problem.tip)))
        xi = np.zeros(problem.n_dof)
        xi[j] = problem.length / problem.tip[j]
        f_ref = float(np.abs(problem.force(xi)).max())
    integrator = Integrator(corrections=1, newton_tol=tol, newton_residual=tol, newton_iterations=max_iter)
    return MidpointStep(Phi=sy.Phi, Gamma=sy.Gamma, dt=float(sy.dt), displacement=problem.displacement,
                        velocity=problem.velocity if problem.rates else None, force=problem.force,
                        jacobians=problem.jacobians, integrator=integrator, f_ref=f_ref)


def resize(hb_from, y: np.ndarray, hb_to) -> np.ndarray:
    """The unknowns y of ``hb_from`` carried to ``hb_to`` (more or fewer harmonics, same problem)."""
    Xi = hb_from.xi(y)
    H = hb_to.H
    Xn = np.zeros((H + 1, Xi.shape[1]), complex)
    m = min(H, hb_from.H) + 1
    Xn[:m] = Xi[:m]
    return hb_to.to_y(Xn, hb_from.omega(y), hb_from.speed(y))


@dataclass(frozen=True, kw_only=True, eq=False)
class FloquetResult:
    """Multipliers of one orbit (representatives, sorted by |ρ| descending)."""

    rho: np.ndarray  #: per-period multipliers ρ = μ^{2π/θ}
    mu: np.ndarray  #: per-step multipliers (the centred copies)
    exponent: np.ndarray  #: η = ln μ / Δt [1/s]
    centroid: np.ndarray  #: harmonic centroid of each representative's eigenvector
    trivial: int  #: index of the trivial multiplier (the phase-shift direction)
    theta: float
    dt: float
    harmonics: int  #: H_s of Hill's method
    #: H of the harmonic balance whose orbit gave these multipliers (that of the caller's balance unless re-solved
    #: with more harmonics, ``wingstore.analysis.branches.stability.refined_floquet``)
    balance_harmonics: int = 0
    #: (H, largest growth [1/s] of the non-trivial multipliers off the unit circle) of each balance tried, the caller's first; one entry: not refined
    levels: tuple = ()
    #: two successive levels agreed (always True when not refined)
    converged: bool = True
    #: the Hill matrices split into their even- and odd-harmonic blocks (a half-wave symmetric orbit, :func:`_eig`)
    parity_split: bool = False

    @property
    def refined(self) -> bool:
        """Whether the stability comes from a re-solve with more harmonics (the growth fell in the marginal band)."""
        return len(self.levels) > 1

    @property
    def trivial_error(self) -> float:
        """|ρ_trivial - 1|."""
        return float(abs(self.rho[self.trivial] - 1.0))

    def nontrivial(self) -> np.ndarray:
        """The per-period multipliers ρ without the trivial one."""
        return np.delete(self.rho, self.trivial)

    def max_growth(self) -> float:
        """Largest Re η of the non-trivial multipliers [1/s]."""
        return float(np.delete(self.exponent.real, self.trivial).max())


@one_blas_thread()
def floquet_multipliers(hb, y: np.ndarray, harmonics: int | None = None) -> FloquetResult:
    """Hill's method for maps at the orbit y of ``hb`` (module docstring); ``harmonics`` H_s ≤ H
    (default H, the setting for which the trivial multiplier is exactly 1)."""
    p = hb.problem
    H = hb.H
    Hs = H if harmonics is None else int(harmonics)
    if not 1 <= Hs <= H:
        raise ValueError("harmonics: need 1 <= H_s <= H of the harmonic balance")
    Xi = hb.xi(y)
    om, U = hb.omega(y), hb.speed(y)
    sy = p.system(U)
    if hb.rates:
        _, theta, _, tau3, _ = hb.orbit_forces(Xi, om, U)  # τ of ∂f/∂ξ, ∂f/∂ξ̇, ∂f/∂ξ̈
        tau = tau3[0]
    else:
        theta = om * sy.dt
        _, tau = hb.forces(Xi, theta)  # τ_p, p = -2H…2H, at the half-step phase
    K = np.arange(-Hs, Hs + 1)
    nk = K.size
    ns = p.state_size
    d = p.displacement
    z = np.exp(1j * K * theta)
    # J̃_{k-l} (phase φ of the states) = z_{k-l}^{1/2} τ_{k-l}
    dk = K[:, None] - K[None, :]
    shift = np.exp(0.5j * dk * theta)[..., None, None]
    Jt = tau[dk + 2 * H] * shift  # (nk, nk, n, n)
    SJ = np.einsum("an,klnm->klam", sy.S, Jt)  # (nk, nk, ns, n)
    Bm = np.zeros((nk, ns, nk, ns), complex)
    Am = np.zeros((nk, ns, nk, ns), complex)
    Bm[:, :, :, d] = -0.5 * np.transpose(SJ * z[None, :, None, None], (0, 2, 1, 3))
    Am[:, :, :, d] = 0.5 * np.transpose(SJ, (0, 2, 1, 3))
    if hb.rates:
        # the velocity columns: δf = … + (½ J̃v ± J̃a/Δt) δξ̇ on δxⁿ⁺¹ (+) and δxⁿ (−) (module docstring)
        Jv, Ja = tau3[1][dk + 2 * H] * shift, tau3[2][dk + 2 * H] * shift
        SB = np.einsum("an,klnm->klam", sy.S, 0.5 * Jv + Ja / sy.dt)
        SC = np.einsum("an,klnm->klam", sy.S, 0.5 * Jv - Ja / sy.dt)
        v = p.velocity
        Bm[:, :, :, v] = -np.transpose(SB * z[None, :, None, None], (0, 2, 1, 3))
        Am[:, :, :, v] = np.transpose(SC, (0, 2, 1, 3))
    i = np.arange(nk)
    Bm[i, :, i, :] += z[:, None, None] * sy.L1
    Am[i, :, i, :] += sy.L0
    # to the real basis V = V_0 + Σ (a_k cos kφ + b_k sin kφ), V_{±k} = (a_k ∓ i b_k)/2: rows a_k = r_k + r_-k,
    # b_k = i(r_k - r_-k); columns a_l = ½(c_l + c_-l), b_l = ½ i(c_-l - c_l).  Both maps are real.
    Ar = _real_basis(Am, Hs).reshape(nk * ns, nk * ns)
    Br = _real_basis(Bm, Hs).reshape(nk * ns, nk * ns)
    mu, Vr, split = _eig(Ar, Br, Hs, ns)
    V = _complex_basis(Vr.reshape(nk, ns, -1), Hs)  # (nk, ns, modes): complex harmonics k = -Hs…Hs
    w = np.sum(np.abs(V) ** 2, axis=1)  # (nk, modes)
    w = w / w.sum(axis=0)
    cen = K @ w
    order = _representatives(V, w, cen, mu, theta, ns)
    mu_r, cen_r = mu[order], cen[order]
    logmu = np.log(mu_r.astype(complex))
    rho = np.exp(logmu * (2 * np.pi / theta))
    # the trivial one: the representative whose eigenvector best matches the phase shift (ik X_k)
    X = state_harmonics(hb, y)  # k = 0…H
    Xs = np.zeros((nk, ns), complex)
    Xs[Hs:] = 1j * np.arange(Hs + 1)[:, None] * X[: Hs + 1]
    Xs[:Hs] = np.conj(Xs[Hs + 1:][::-1])  # the derivative of a real function: V_{-k} = conj(V_k)
    vs = Xs.ravel()
    Vc = V.reshape(nk * ns, -1)[:, order]
    match = np.abs(vs.conj() @ Vc) / (np.linalg.norm(vs) * np.linalg.norm(Vc, axis=0) + 1e-300)
    triv = int(np.argmax(match))
    copies = _trivial_copies(Vc, Xs, mu_r, rho, theta, triv)
    if copies:  # shifted copies of the trivial multiplier that the truncation left centred: not multipliers
        keep = np.setdiff1d(np.arange(rho.size), copies)
        triv = int(np.flatnonzero(keep == triv)[0])
        mu_r, cen_r, rho, logmu = mu_r[keep], cen_r[keep], rho[keep], logmu[keep]
    srt = np.argsort(-np.abs(rho), kind="stable")
    return FloquetResult(rho=rho[srt], mu=mu_r[srt], exponent=logmu[srt] / sy.dt, centroid=cen_r[srt],
                         trivial=int(np.flatnonzero(srt == triv)[0]), theta=float(theta), dt=float(sy.dt),
                         harmonics=Hs, balance_harmonics=H, parity_split=split)


#: coupling between the even- and odd-harmonic blocks of the Hill matrices, relative to their largest entry, below
#: which :func:`_eig` solves the two blocks apart: far above the round-off that a half-wave symmetric orbit leaves
#: there (~1e-16) and far below any coupling that could move a multiplier by what a stability verdict reads
PARITY_TOL = 1e-12


def _eig(Ar: np.ndarray, Br: np.ndarray, Hs: int, ns: int):
    """Eigenvalues and eigenvectors of M = Br⁻¹ Ar (real basis, Hs harmonics, ns states per harmonic), and whether
    they were found from its even- and odd-harmonic blocks apart.

    A half-wave symmetric orbit, x(φ + π) = -x(φ) (odd harmonics only: the orbits about ξ = 0 of a law that is odd
    in the displacements and rates — the cubic and large-deflection plates, a freeplay spring with its gap
    centred, at d = 0 and on the branches that cross both gap edges alike), has a Jacobian J(m(φ)) even in the
    motion, so of even harmonics only: the blocks J̃_{k-l} of the Hill matrices vanish for k - l odd, and both
    matrices are block diagonal in the parity of the harmonic (the real basis keeps it: a_k, b_k combine k and
    -k).  Their eigenpairs are then those of the two blocks, each of about half the order, at about a quarter of
    the cost of the whole; each multiplier appears in both (its copies shifted by one harmonic), and the
    representatives are chosen from all of them as before.  The split is taken only when the coupling between the
    blocks is below :data:`PARITY_TOL` of the matrices' largest entry, i.e. round-off, so the eigenpairs are
    those of the whole matrix to round-off.
    """
    k = (np.arange(2 * Hs + 1) + 1) // 2  # the harmonic of each real-basis block: 0, a_1, b_1, a_2, b_2, ...
    st = np.arange(ns)
    idx = [(np.flatnonzero(k % 2 == q)[:, None] * ns + st).ravel() for q in (0, 1)]
    ie, io = idx
    scale = max(float(np.abs(Ar).max()), float(np.abs(Br).max()))
    coupling = max(float(np.abs(X[np.ix_(a, b)]).max()) for X in (Ar, Br) for a, b in ((ie, io), (io, ie)))
    if coupling > PARITY_TOL * scale:
        M = sla.lu_solve(sla.lu_factor(Br, check_finite=False), Ar, check_finite=False)
        mu, Vr = sla.eig(M, check_finite=False, overwrite_a=True)
        return mu, Vr, False
    n = Ar.shape[0]
    mu = np.empty(n, complex)
    Vr = np.zeros((n, n), complex)
    j = 0
    for ix in idx:
        sub = np.ix_(ix, ix)
        M = sla.lu_solve(sla.lu_factor(Br[sub], check_finite=False), Ar[sub], check_finite=False)
        m, V = sla.eig(M, check_finite=False, overwrite_a=True)
        mu[j: j + m.size] = m
        Vr[ix, j: j + m.size] = V
        j += m.size
    return mu, Vr, True


#: overlap (|cos| of the angle) with the phase-shift vector shifted by j harmonics above which a representative with
#: ρ ≈ 1 and μ ≈ e^{-ijθ} (j ≠ 0) is a copy of the trivial multiplier (:func:`_trivial_copies`); measured 0.94–0.96
#: for such copies and at most 0.62 between the phase-shift vector and its own shifts or a genuine multiplier's vector
TRIVIAL_COPY_OVERLAP = 0.9


def _trivial_copies(Vc: np.ndarray, Xs: np.ndarray, mu: np.ndarray, rho: np.ndarray, theta: float, trivial: int,
                    rtol: float = 0.01) -> list:
    """Representatives that are copies of the trivial multiplier: ρ within ``rtol`` of 1, μ ≈ e^{-ijθ} with j ≠ 0,
    and an eigenvector (column of ``Vc``, complex harmonics k = -H…H by state) that is the phase-shift vector ``Xs``
    (nk, ns) shifted by j harmonics (overlap ≥ :data:`TRIVIAL_COPY_OVERLAP`).

    Why.  The truncation perturbs the shifted copies of the trivial multiplier (μ = e^{-ijθ}, the phase shift moved
    by j harmonics, cut at ±H): measured on the wing at y_s/c = 0.68, d = 0.5 (paper model), |μ| = 1 - 3.5e-5 at
    j = ±1, so ρ = 0.995 (growth -0.046 1/s, inside the marginal band of the stability check), and a centroid of
    only 0.14–0.48, so :func:`_representatives` (which tells copies apart by a centroid difference of ½) kept it as a
    multiplier of its own; the same orbit re-solved with more harmonics has no multiplier there.  Such a copy is no
    Floquet multiplier of the orbit (an autonomous orbit has one trivial multiplier); a genuine second multiplier
    near 1 (a fold) has μ near 1 itself (j = 0) and is kept.
    """
    nk = Xs.shape[0]
    out = []
    for i in np.flatnonzero(np.abs(rho - 1.0) <= rtol):
        j = int(round(-np.angle(mu[i]) / theta))
        if i == trivial or j == 0 or abs(j) >= nk:
            continue
        s = np.zeros_like(Xs)
        if j > 0:
            s[j:] = Xs[:-j]
        else:
            s[:j] = Xs[-j:]
        v = s.ravel()
        ov = abs(np.vdot(v, Vc[:, i])) / (np.linalg.norm(v) * np.linalg.norm(Vc[:, i]) + 1e-300)
        if ov >= TRIVIAL_COPY_OVERLAP:
            out.append(int(i))
    return out


def _real_basis(A: np.ndarray, H: int) -> np.ndarray:
    """T⁻¹ A T for A (nk, ns, nk, ns) on complex harmonics k = -H…H (module docstring's real basis)."""
    kp = np.arange(H + 1, 2 * H + 1)  # k = 1…H
    km = H - np.arange(1, H + 1)  # k = -1…-H
    rows = np.empty_like(A)
    rows[0] = A[H]
    rows[1::2] = A[kp] + A[km]
    rows[2::2] = 1j * (A[kp] - A[km])
    out = np.empty_like(A)
    out[:, :, 0] = rows[:, :, H]
    out[:, :, 1::2] = 0.5 * (rows[:, :, kp] + rows[:, :, km])
    out[:, :, 2::2] = 0.5j * (rows[:, :, km] - rows[:, :, kp])
    return out.real


def _complex_basis(Vr: np.ndarray, H: int) -> np.ndarray:
    """Complex harmonics (k = -H…H) of vectors given in the real basis (first axis: 0, a_1, b_1, …)."""
    V = np.empty(Vr.shape, complex)
    V[H] = Vr[0]
    a, b = Vr[1::2], Vr[2::2]
    V[H + 1:] = 0.5 * (a - 1j * b)
    V[:H] = (0.5 * (a + 1j * b))[::-1]
    return V


def _representatives(V: np.ndarray, w: np.ndarray, cen: np.ndarray, mu: np.ndarray, theta: float, ns: int,
                     rtol: float = 0.01, max_centroid: float = 1.5):
    """One eigenvalue per multiplier: the most centred eigenvector of each set of copies.

    Copies μ e^{-ijθ} share the per-period multiplier ρ = μ^{2π/θ} and have eigenvectors shifted by
    j harmonics (centroids roughly j apart, not exactly: measured, the best copy of a genuine multiplier
    can sit at |centroid| ≈ 0.8, e.g. ρ = 0.944 ± 0.425i at y_s/c = 0.29, 24.5 m/s, H = 15, which a
    cut at 0.75 lost and the march found).  Candidates with |centroid| ≤ ``max_centroid`` are taken in
    the order of |centroid|; one is a copy of a kept one when their ρ agree to ``rtol`` (the spread
    that truncation leaves between copies, ≤ 1e-3 measured at H = 15 on the wing with freeplay) and
    their centroids differ by at least ½ (two distinct multipliers near ρ = 1 at a fold both have
    centred eigenvectors).  The first ``ns`` distinct ones are kept.
    """
    rho = np.exp(np.log(mu.astype(complex)) * (2 * np.pi / theta))
    cand = np.flatnonzero(np.abs(cen) <= max_centroid)
    order = cand[np.argsort(np.abs(cen[cand]), kind="stable")]
    kept: list[int] = []
    for i in order:
        if kept:
            r, c = rho[kept], cen[kept]
            if np.any((np.abs(r - rho[i]) <= rtol * np.maximum(np.abs(r), 0.05)) & (np.abs(c - cen[i]) >= 0.5)):
                continue
        kept.append(int(i))
        if len(kept) == ns:
            break
    return np.array(kept)
