"""Aerodynamic eigenmode reduction with static correction (eqs 32–34).

Derivation of the consistent form (eq 34 as printed has typesetting faults).
With (z A + B) x = 0, right/left eigenvectors X, Y biorthonormalised so that
Yᵀ A X = I (hence Yᵀ B X = -Z), split γ̂ = γ̂_s + X γ_d with the quasi-static part
γ̂_s = (A + B)⁻¹ P ŵ.  Substituting in A γ̂ⁿ⁺¹ + B γ̂ⁿ = P ŵⁿ⁺¹,

    A X γ_dⁿ⁺¹ + B X γ_dⁿ = [I - A(A+B)⁻¹] P ŵⁿ⁺¹ - B (A+B)⁻¹ P ŵⁿ = B (A+B)⁻¹ P (ŵⁿ⁺¹ - ŵⁿ),

because I - A(A+B)⁻¹ = B(A+B)⁻¹.  Projecting with Y_Rᵀ and using
Yᵀ(A + B) = (I - Z) Yᵀ A, i.e. Yᵀ B (A+B)⁻¹ = -Z (I - Z)⁻¹ Yᵀ:

    γ_dⁿ⁺¹ = Z_R γ_dⁿ - Z_R (I - Z_R)⁻¹ Y_Rᵀ P (ŵⁿ⁺¹ - ŵⁿ),
    γ̂ⁿ     = X_R γ_dⁿ + (A + B)⁻¹ P ŵⁿ.

A constant downwash thus leaves γ_d at rest: the static part is exact in steady
flow, and the retained modes carry only the dynamics (the printed eq 34 lacks the
sign that makes its two right-hand blocks a difference).

Rate correction (first order of the same expansion; ``correction="rate"``, the
default).  With u = 1 - z⁻¹ the full transfer γ̂ = H(z) ŵ is

    H = (A + B - u B)⁻¹ P = H0 + u H1 + O(u²),   H0 = (A+B)⁻¹ P,  H1 = (A+B)⁻¹ B (A+B)⁻¹ P,

and the retained modes contribute u C_R (I - Z_R)⁻¹ G1_R + O(u²).  The static
correction matches H0 (the truncated modes at zero frequency) but leaves the
truncated modes' first-order term R = H1 - C_R (I - Z_R)⁻¹ G1_R out.  Keeping it,
γ̂_c = R u ŵ ≈ R (ŵⁿ⁺¹ - ŵⁿ) at the half step, adds to the loads

    Q_c^{n+½}/(ρU²) = (Fp + Fm) R (ŵⁿ⁺¹ - ŵⁿ),

a feedthrough on the structural step with no extra state (the rate of the
downwash, i.e. an aerodynamic damping and added-mass term of the truncated
modes).  The ROM then matches the lattice's transfer at z = 1 to second order
(two moments instead of one).  The terms dropped are O(u²) with u ≈ iωΔt =
2ik/km: at the paper's km = 15 and k = 0.75, |u| = 0.1.  ``docs/validation.md``
gives the GAF errors of all three forms (none, static, rate).

Numerics (``docs/model.md``, reduced-order aerodynamics): the full eigenvector matrix is nearly defective (the wake is a
shift chain) and is never inverted; left and right eigenvectors come from one
``scipy.linalg.eig(..., left=True)`` call and only retained pairs are
biorthonormalised.  Modes are retained nearest z = 1 first (smallest |1 - z|:
the slow dynamics that a quasi-static correction cannot represent), skipping the
one-per-strip wake-truncation artefacts at exactly z = α, which "slowest first"
would pick (their loads are ~1e-4 of the others').  Complex pairs are kept
together in a real 2×2 block form.  ``docs/validation.md`` compares this choice
with the alternatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .lattice import VortexLattice

__all__ = ["CORRECTIONS", "LatticeEigen", "lattice_eigen", "AeroStateSpace", "full_state_space", "reduced_state_space"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LatticeEigen:
    """Eigen-decomposition of the lattice's free-wake map: eigenvalues z, right and left eigenvectors."""

    z: np.ndarray  #: eigenvalues (n_v,)
    X: np.ndarray  #: right eigenvectors (n_v, n_v)
    YT: np.ndarray  #: left eigenvectors as rows, unnormalised (n_v, n_v)


def lattice_eigen(lattice: VortexLattice) -> LatticeEigen:
    """Eigen-decomposition of the free lattice; valid for every speed (Δt = Δx/U)."""
    z, vl, vr = sla.eig(-lattice.B, lattice.A, left=True, right=True)
    return LatticeEigen(z=z, X=vr, YT=vl.conj().T)


@dataclass(frozen=True, kw_only=True, eq=False)
class AeroStateSpace:
    """Discrete lattice dynamics with downwash input (speed independent):

    sⁿ⁺¹ = Z sⁿ + G1 ŵⁿ⁺¹ + G0 ŵⁿ,    γ̂ⁿ = C sⁿ + D ŵⁿ,

    plus the rate correction R of the truncated modes, which acts on the loads of
    the step n → n+1 only: Q_c^{n+½}/(ρU²) = (Fp + Fm) R (ŵⁿ⁺¹ - ŵⁿ) (zero for the
    full lattice and the static-only forms).
    """

    Z: np.ndarray
    G1: np.ndarray
    G0: np.ndarray
    C: np.ndarray
    D: np.ndarray
    kind: str
    eigenvalues: np.ndarray  #: retained z (complex)
    R: np.ndarray | None = None  #: rate correction (n_v, n_wing); None = none

    @property
    def n_states(self) -> int:
        """Number of aerodynamic states of this model (ROM modes, or every vortex)."""
        return self.Z.shape[0]

    def frequency_response(self, theta: np.ndarray, w_hat: np.ndarray) -> np.ndarray:
        """γ̂ for ŵⁿ = w_hat e^{iθn}; (n_θ, n_v, ...)."""
        out = []
        n = self.n_states
        for th in np.atleast_1d(theta):
            z = np.exp(1j * th)
            s = np.linalg.solve(z * np.eye(n) - self.Z, (z * self.G1 + self.G0) @ w_hat) if n else 0.0
            out.append(self.C @ s + self.D @ w_hat if n else self.D @ w_hat)
        return np.array(out)

    def generalised_forces(self, theta: np.ndarray, w_hat: np.ndarray, Fp: np.ndarray, Fm: np.ndarray) -> np.ndarray:
        """Q/(ρU²) = Fp γ̂ⁿ⁺¹ + Fm γ̂ⁿ (+ the rate correction) for ŵⁿ = w_hat e^{iθn}.

        ``w_hat`` (n_wing, M) holds M input shapes; returns (n_θ, N, M) with N the
        rows of Fp.  The loads are referred to the half step, as in the march.
        """
        theta = np.atleast_1d(theta)
        g = self.frequency_response(theta, w_hat)
        z = np.exp(1j * theta)[:, None, None]
        Q = z * (Fp @ g) + Fm @ g
        if self.R is not None:
            Q = Q + (z - 1) * ((Fp + Fm) @ self.R @ w_hat)
        return Q


def full_state_space(lattice: VortexLattice) -> AeroStateSpace:
    """The whole lattice as a state space (γ̂ itself is the state)."""
    lu = sla.lu_factor(lattice.A)
    Z = -sla.lu_solve(lu, lattice.B)
    G1 = sla.lu_solve(lu, lattice.input_matrix)
    n = lattice.n
    return AeroStateSpace(
        Z=Z,
        G1=G1,
        G0=np.zeros_like(G1),
        C=np.eye(n),
        D=np.zeros((n, lattice.geometry.n_wing)),
        kind="full",
        eigenvalues=np.array([]),
    )


def wake_artefacts(eig: LatticeEigen, alpha: float, tol: float = 1e-6) -> np.ndarray:
    """Mask of the wake-truncation eigenvalues z = α (one per strip: the relaxed last wake element)."""
    return np.abs(eig.z - alpha) < tol


def retention_order(eig: LatticeEigen, alpha: float) -> np.ndarray:
    """Modes nearest z = 1 first (they carry the low-reduced-frequency dynamics that
    the static correction cannot), wake-truncation artefacts at z = α last."""
    score = np.abs(1.0 - eig.z) + 10.0 * wake_artefacts(eig, alpha)
    return np.argsort(score, kind="stable")


CORRECTIONS = ("rate", "static", "none")


def reduced_state_space(
    lattice: VortexLattice,
    eig: LatticeEigen,
    n_modes: int,
    correction: str = "rate",
) -> AeroStateSpace:
    """Ra retained eigenmodes plus a correction for the rest, as a real state space.

    Parameters
    ----------
    n_modes
        Ra, the number of real states (a complex pair counts two; if the next
        dominant mode is a pair that would exceed Ra, the next real one is taken).
    correction
        ``"rate"`` (static + first-order term, the default), ``"static"`` (the
        paper's quasi-static correction, eq 34) or ``"none"`` (truncation only).
    """
    if correction not in CORRECTIONS:
        raise ValueError(f"correction: must be one of {', '.join(CORRECTIONS)} (got {correction!r})")
    static_correction = correction != "none"
    if static_correction and lattice.geometry.alpha >= 1.0:
        raise ValueError("alpha: the ROM's corrections need alpha < 1 (with alpha = 1 the steady wake problem "
                         "A + B is singular); use correction='none' or the full lattice")
    nw = lattice.geometry.n_wing
    if n_modes > lattice.n:
        raise ValueError(f"n_modes: Ra = {n_modes} exceeds the lattice size {lattice.n}")
    z = eig.z
    order = retention_order(eig, lattice.geometry.alpha)
    chosen, used, dim = [], np.zeros(z.size, bool), 0
    for j in order:
        if dim >= n_modes:
            break
        if used[j]:
            continue
        if abs(z[j].imag) > 1e-10:
            # conjugate partner
            k = np.argmin(np.abs(z - z[j].conj()) + used * 1e9 + (np.arange(z.size) == j) * 1e9)
            if dim + 2 > n_modes:
                continue
            used[[j, k]] = True
            chosen.append((j, True))
            dim += 2
        else:
            used[j] = True
            chosen.append((j, False))
            dim += 1
    zs = []
    Zr = np.zeros((dim, dim))
    G1 = np.zeros((dim, nw))
    Cr = np.zeros((lattice.n, dim))
    i = 0
    for j, pair in chosen:
        x = eig.X[:, j]
        if not pair:  # real eigenvalue: rotate the solver's arbitrary phase away
            x = x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))
        y = eig.YT[j]
        y = y / (y @ lattice.A @ x)  # biorthonormal: yᵀ A x = 1
        zj = z[j]
        beta = (-zj / (1 - zj) if static_correction else 1.0) * y[:nw]
        if pair:
            Zr[i : i + 2, i : i + 2] = [[zj.real, -zj.imag], [zj.imag, zj.real]]
            G1[i], G1[i + 1] = beta.real, beta.imag
            Cr[:, i], Cr[:, i + 1] = 2 * x.real, -2 * x.imag
            zs += [zj, zj.conj()]
            i += 2
        else:
            Zr[i, i] = zj.real
            G1[i] = beta.real
            Cr[:, i] = x.real
            zs.append(zj)
            i += 1
    R = None
    if static_correction:
        G0 = -G1
        D = lattice.static_inverse
        if correction == "rate":
            # R = H1 - C_R (I - Z_R)⁻¹ G1_R (module docstring)
            R = lattice.static_rate - Cr @ np.linalg.solve(np.eye(dim) - Zr, G1)
    else:
        G0 = np.zeros_like(G1)
        D = np.zeros((lattice.n, nw))
    kind = {"rate": "rom", "static": "rom-static", "none": "rom-nocorr"}[correction]
    return AeroStateSpace(Z=Zr, G1=G1, G0=G0, C=Cr, D=D, kind=kind, eigenvalues=np.array(zs), R=R)
