r"""Large-deflection modal model of the plate: geometrically exact Kirchhoff–Love kinematics reduced to q.

Why
---
The von Kármán model of :mod:`wingstore.structure.vonkarman` keeps only the membrane stretching of a
moderately rotated plate and drops in-plane inertia.  The cantilevered delta plate is nearly inextensional
(its converged von Kármán limit cycles reach 48–56 h, 7–8 cm of tip motion, w/c ≈ 0.2), and for a cantilever
the terms von Kármán drops are the leading ones: the nonlinear curvature and the inertia of the slaved
in-plane ("shortening") motion (inextensible-beam theory, Crespo da Silva & Glynn, J. Struct. Mech. 6, 1978;
its plate analogues in Tang, Zhao & Dowell's inextensible beam/plate papers).

Formulation chosen, and why
---------------------------
*Structure*: the geometrically exact Kirchhoff–Love plate of :mod:`wingstore.structure.kirchhoff_love`
(large rotations, small strains, exact Green membrane strain and curvature, all three displacement
components in the Argyris space of the transverse modes).  It contains von Kármán (its leading terms), the
inextensible beam (its limit h/L → 0, ν = 0 on a strip: the exact elastica within 3e-6 in the tests) and
membrane-dominated plates alike, so no constraint has to be imposed by hand, and it is checked against the
exact elastica directly.

*Reduction*: the transverse displacement is the modal expansion the time-marching engine uses,

.. math::  w(x, y, t) = Σ_k ψ_k(x, y)\, q_k(t)\qquad(\text{mass-normalised, } q_k \text{ in m√kg}),

and the in-plane displacement u = (u₁, u₂) is slaved to it: in-plane frequencies are O(L/h) ≈ 260 times the
bending ones, so u follows q quasi-statically, u = u*(q) = argmin_u Π(u, Φq) (static condensation — the
"implicit condensation" of the in-plane field; it is exactly what makes the beam inextensible in the limit).
The reduced potential and kinetic energy are

.. math::

    V(q) = \min_u Π_{int}(u, Φq) = ½ q^TΩ^2q + V_4(q) + V_6(q) + O(q^8),\qquad
    T = ½ ρh ∫ (ẇ^2 + |u̇|^2)\,dA = ½ \dot q^T\bigl(I + ΔM(q)\bigr)\dot q + O(q^4 \dot q^2).

Rather than fit V from static solves (ICE), its Taylor coefficients are computed *exactly* (no fit, no load
cases): u* is even in q, u* = u₂(q) + O(q⁴), and because u* minimises Π, an O(q⁴) error in u changes V only
at O(q⁸); so V₄ and V₆ are the q⁴ and q⁶ parts of Π(u₂(q), Φq), with u₂ from one linear solve per quadratic
monomial, K_uu u₂ = −f₂(q) (K_uu the membrane stiffness, f₂ the in-plane force of Φq at u = 0: the von Kármán
term ∫ A C(½∇w⊗∇w):ε(δu) and the curvature term −∫ D (C b₁)·(w_{,γ} δu_{γ,αβ})).

Expansion (X scaled by c, û = u/c, ŵ = w/c; Voigt 𝐄 = (E₁₁, E₂₂, 2E₁₂), 𝐛 = (b₁₁, b₂₂, 2b₁₂)).  With the
exact measures E = sym∇u + ½∇uᵀ∇u + ½∇w⊗∇w and b = r_{,αβ}·ã/J, J² = det(I + 2E) = 1 + 2 tr E + 4 det E,
and ã = a₁×a₂ = (−w_{,1} + c₁, −w_{,2} + c₂, 1 + t₂ + t₄), where, for u = u₂ (order 2) and w = Φq (order 1),

.. math::

    E_2 = \operatorname{sym}∇u + ½∇w⊗∇w,\quad E_4 = ½∇u^T∇u,\quad t_2 = \operatorname{tr}∇u,\quad
    t_4 = \det ∇u,\quad c_1 = u_{2,1}w_{,2} − w_{,1}u_{2,2},\quad c_2 = w_{,1}u_{1,2} − u_{1,1}w_{,2},

the curvature numerator s = r_{,αβ}·ã and 1/J expand as s₁ = w_{,αβ}, s₃ = w_{,αβ}t₂ − u_{γ,αβ}w_{,γ},
s₅ = w_{,αβ}t₄ + u_{γ,αβ}c_γ and 1/J = 1 + j₂ + j₄ with j₂ = −tr E₂,
j₄ = −tr E₄ + (3/2)(tr E₂)² − 2 det E₂, so b₁ = s₁, b₃ = s₃ + j₂s₁ = −½|∇w|²w_{,αβ} − u_{γ,αβ}w_{,γ}
(the beam's ½w'²w''), b₅ = s₅ + j₂s₃ + j₄s₁, and

.. math::

    V_4 = ∫ ½A\,E_2^TCE_2 + D\,b_1^TCb_3\;dA,\qquad
    V_6 = ∫ A\,E_2^TCE_4 + ½D\,b_3^TCb_3 + D\,b_1^TCb_5\;dA .

The first term of V₄ is exactly the von Kármán energy (the existing exact condensation, here with an
Argyris instead of a P2 in-plane space); the second is the nonlinear-curvature energy (for a beam
½EI∫w'²w''² — Crespo da Silva & Glynn's stiffness term).  Every integrand is a sum of products of two
polynomial fields of q of degrees (2, 2), (1, 3), (3, 3) or (2, 4), so each coefficient is one GEMM over the
quadrature points; the fields are kept in the monomial basis of q.

*Kinetic energy*: u̇ = Σ_p U_p η̇_p with η_p = q_i q_j (i ≤ j) and U_p the DOF vectors of u₂, so
T_NL = ½ η̇ᵀ G η̇ with G_pr = ρh ∫ U_p·U_r dA (PSD).  With G = RᵀR and symmetric N×N matrices S_m such that
qᵀS_m q = Σ_p R_mp η_p (S_m,ii = R_m,(ii), S_m,ij = S_m,ji = R_m,(ij)/2):

.. math::

    T_{NL} = 2 Σ_m (\dot q^T S_m q)^2,\qquad ΔM(q) = 4 Σ_m (S_m q)(S_m q)^T,

    \frac{d}{dt}\frac{∂T_{NL}}{∂\dot q} − \frac{∂T_{NL}}{∂q}
        = ΔM(q)\,\ddot q + 4 Σ_m (S_m q)(\dot q^T S_m \dot q),

so the equations of motion are (I + ΔM(q)) q̈ + 4 Σ_m (S_m q)(q̇ᵀS_m q̇) + Ω²q + F(q) = Q.  The mass is
quadratic in q (its next terms, O(q⁴), would need u₄ and are dropped, consistently with the cubic inertia
terms of inextensible-beam theory).

*Why the transverse complement is not condensed* (w = Φq exactly, the engine's Galerkin ansatz).  Slaving
the transverse modes beyond the N kept would add −½[gᵀK⁻¹g − (Φᵀg)ᵀΩ⁻²(Φᵀg)] to V₆ (g the cubic
transverse residual).  On the delta plate that term is ~100× V₆ itself: letting w relax the membrane strain
scales like A w′²/D = 12 (c/h)² w′², so the Taylor series of a transverse condensation converges only for
w′ ≲ h/c — the same reason a von Kármán plate turns membrane-dominated at w ~ h — and cannot be truncated.
(The in-plane condensation has no such problem: its expansion parameter is w′ itself.)  The price is the
N-mode restriction of w: against the full FE (no reduction) the 10-mode model is −1.2 % (mesh 12) /
−1.8 % (default mesh) stiff at a static tip deflection of 0.2 c, −0.38 % with 15 modes (mesh 12), while
the polynomial reproduces the exact, unexpanded reduction w = Φq to 0.016 % there (``galerkin_static``).

Validation (``tests/test_large_deflection.py``): the FE reproduces the exact elastica within 3e-6 at
PL²/EI ≤ 2 (von Kármán misses by +2.8/+10.5/+35 %); the strip ROM gives the published inextensible
cantilever coefficients (mode 1 α₁ = 40.440, α₂ = 4.5968; mode 2 13417, 144.73) within 0.02 %; it equals
the von Kármán backbone of Woinowsky-Krieger's stretched strip within 1e-5.

The polynomial layout of the model's arrays is that of ``wingstore.structure.polynomials`` (its docstring);
the nonlinear force, its Jacobians and the energies are evaluated by the one compiled law of
``wingstore.forcelaws`` (:meth:`LargeDeflectionROM.plate_law`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..config import Plate, check_theory
from ..forcelaws import PlateLaw, plate_energies, plate_force, plate_jacobians, plate_law
from .backbone import backbone, galerkin_static, static_response
from .kirchhoff_love import KirchhoffLovePlate, QuadratureData, edge_dofs, factorize, nested_dissection, quadrature_data
from .plate import CLAMPED_DOFS, PlateModes, probe_matrices
from .polynomials import _gram, _integ, _Poly, _product_table, _psum, monomial_index, monomials

__all__ = [
    "LargeDeflectionROM",
    "large_deflection_model",
    "large_deflection_rom",
    "von_karman_model",
    "backbone",
    "monomials",
    "delta_plate_shell",
    "static_response",
    "galerkin_static",
    "cubic_to_rom",
    "mesh_modes",
    "backbone_table",
]

log = logging.getLogger(__name__)


# ------------------------------------------------------------------------------------------------
# the reduced model
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True, eq=False)
class LargeDeflectionROM:
    """Nonlinear modal model: V_NL(q) (quartic + sextic), ΔM(q) (quadratic); see the module docstring.

    Equations of motion: (I + ΔM(q)) q̈ + c(q, q̇) + Ω² q + F(q) = Q with
    c = 4 Σ_m (S_m q)(q̇ᵀ S_m q̇) and F = ∇V_NL; ``inertia_force`` is ΔM q̈ + c.

    Arrays (N modes, n_d = C(N+d−1, d)):

    ``omega`` (N,) [rad/s]; ``gram4`` (n₂, n₂) [J/(m√kg)⁴]; ``gram6`` (n₃, n₃) [J/(m√kg)⁶];
    ``quartic`` (n₄,), ``sextic`` (n₆,) the same polynomials' coefficients on ``monomials(N, 4)``,
    ``monomials(N, 6)``; ``mass_factor`` S (rank, N, N) [1/(m√kg)]; ``tip`` (N,) ψ_k at the wing tip [1/√kg];
    ``inplane`` (2, n_scalar, n₂): the DOF vectors (scaled, û = u/c) of u₂ per quadratic monomial, for
    post-processing; ``thickness`` h [m].
    """

    omega: np.ndarray
    gram4: np.ndarray
    gram6: np.ndarray
    quartic: np.ndarray
    sextic: np.ndarray
    mass_factor: np.ndarray
    tip: np.ndarray
    thickness: float
    length_scale: float
    theory: str = "large-deflection"  #: the plate theory (``wingstore.config.PLATE_THEORIES``)
    inplane: np.ndarray | None = None
    build_seconds: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        """Number of plate modes of the reduced model."""
        return self.omega.size

    # -- the compiled law ---------------------------------------------------------------------------
    def plate_law(self, tol: float = 0.0, sextic_modes: int | None = None) -> PlateLaw:
        """The model as a compiled plate law (``wingstore.forcelaws``), its small components dropped.

        The quartic Gram matrix is split into eigencomponents, V₄ = ½ Σ λ_m s_m² with s = Pw η (those with |λ|
        below ``tol`` of the largest dropped); the sextic's likewise on the triples of the first ``sextic_modes``
        modes (default all); the mass factor's components whose norm is below ``tol`` of the largest dropped.
        ``tol = 0`` keeps the whole model.
        """
        N = self.n_modes
        lam, vec = np.linalg.eigh(self.gram4)
        keep = np.abs(lam) >= tol * np.abs(lam).max()
        Pw, lam4 = vec[:, keep].T, 2.0 * lam[keep]
        n6 = N if sextic_modes is None else min(int(sextic_modes), N)
        tri = monomials(N, 3)
        sel = np.flatnonzero(tri.max(axis=1) < n6)
        P6 = mu = None
        if sel.size and np.any(self.gram6):
            l6, v6 = np.linalg.eigh(self.gram6[np.ix_(sel, sel)])
            k6 = np.abs(l6) >= tol * max(np.abs(l6).max(), 1e-300)
            P6, mu = v6[:, k6].T, 2.0 * l6[k6]
        S = np.asarray(self.mass_factor)
        norms = np.einsum("mij,mij->m", S, S)
        S = S[norms >= tol * norms.max()] if norms.size and norms.max() > 0 else None
        return plate_law(N, Pw=Pw, lam=lam4, P6=P6, mu=mu, tri=tri[sel] if P6 is not None else None, S=S)

    @cached_property
    def law(self) -> PlateLaw:
        """The whole model as the compiled law its methods evaluate (:meth:`plate_law` with nothing dropped)."""
        return self.plate_law()

    # -- potential ---------------------------------------------------------------------------------
    def potential(self, q) -> np.ndarray:
        """V_NL(q) = V₄ + V₆ [J]; q (..., N) -> (...)."""
        return plate_energies(self.law, q)[0]

    def force(self, q) -> np.ndarray:
        """F(q) = ∂V_NL/∂q, the restoring force beyond Ω²q; (..., N)."""
        return -plate_force(self.law, q)

    def jacobian(self, q) -> np.ndarray:
        """∂F/∂q (..., N, N)."""
        return -plate_jacobians(self.law, q)[0]

    # -- inertia -----------------------------------------------------------------------------------
    def mass(self, q) -> np.ndarray:
        """ΔM(q) = 4 Σ_m (S_m q)(S_m q)ᵀ, the configuration-dependent modal mass [kg/kg = 1]; (..., N, N)
        (minus the derivative of the law's inertia force by q̈)."""
        return -plate_jacobians(self.law, q)[2]

    def kinetic(self, q, qdot) -> np.ndarray:
        """T_NL = ½ q̇ᵀ ΔM(q) q̇ = 2 Σ_m (q̇ᵀ S_m q)² [J]."""
        return plate_energies(self.law, q, qdot)[1]

    def inertia_force(self, q, qdot, qddot) -> np.ndarray:
        """d/dt(∂T_NL/∂q̇) − ∂T_NL/∂q = ΔM(q) q̈ + 4 Σ_m (S_m q)(q̇ᵀ S_m q̇); (..., N).

        Minus the law's inertia force, from its derivatives: it is linear in q̈ and quadratic in q̇, so it equals
        ∂f/∂q̈ q̈ + ½ ∂f/∂q̇ q̇ (exactly, without the cancellation against the far larger elastic force)."""
        _, Jv, Ja = plate_jacobians(self.law, q, qdot)
        qdot, qddot = np.asarray(qdot, float), np.asarray(qddot, float)
        return -(np.einsum("...ij,...j->...i", Ja, qddot) + 0.5 * np.einsum("...ij,...j->...i", Jv, qdot))

    # -- single-mode quantities ----------------------------------------------------------------------
    def single_mode(self, k: int) -> tuple[float, float, float]:
        """(c₄, c₆, μ): V_NL(q e_k) = c₄ q⁴ + c₆ q⁶ and ΔM_kk(q e_k) = μ q²."""
        n = self.n_modes
        i4 = int(monomial_index(np.full((1, 4), k), n)[0])
        i6 = int(monomial_index(np.full((1, 6), k), n)[0])
        mu = 4.0 * float(np.sum(self.mass_factor[:, k, k] ** 2)) if self.mass_factor.size else 0.0
        return float(self.quartic[i4]), float(self.sextic[i6]) if self.sextic.size else 0.0, mu

    def restrict(self, modes) -> "LargeDeflectionROM":
        """The model on a subset of its modes (indices): the polynomials restricted.

        Identical to building on that subset (u₂ of a monomial involves only its own modes).
        """
        modes = np.asarray(modes, int)
        n = self.n_modes
        nn = modes.size

        def sub(coef, d):
            if coef.size == 0:
                return coef
            mono = monomials(nn, d)
            return coef[monomial_index(modes[mono], n)]

        q4, q6 = sub(self.quartic, 4), sub(self.sextic, 6)
        return LargeDeflectionROM(
            omega=self.omega[modes], gram4=_gram(q4, nn, 4), gram6=_gram(q6, nn, 6), quartic=q4, sextic=q6,
            mass_factor=self.mass_factor[:, modes][:, :, modes], tip=self.tip[modes], thickness=self.thickness,
            length_scale=self.length_scale, theory=self.theory, inplane=None, info=dict(self.info))


# ------------------------------------------------------------------------------------------------
# builders
# ------------------------------------------------------------------------------------------------
def _membrane_stiffness(quad: QuadratureData, membrane: float, nu: float) -> sp.csr_matrix:
    """c²A ∫ ε(δû)ᵀ C ε(û) on the two in-plane Argyris blocks (2 n_s)²."""
    W = sp.diags(quad.dx.ravel())
    Dx, Dy = quad.ops[1], quad.ops[2]
    xx = Dx.T @ W @ Dx
    yy = Dy.T @ W @ Dy
    xy = Dx.T @ W @ Dy
    g = 0.5 * (1.0 - nu)
    K11 = xx + g * yy
    K22 = yy + g * xx
    K12 = nu * xy + g * xy.T
    return membrane * sp.bmat([[K11, K12], [K12.T, K22]]).tocsr()


def large_deflection_rom(basis, vectors: np.ndarray, omega: np.ndarray, plate: Plate, length_scale: float,
                         fixed_inplane, tip: np.ndarray | None = None, order: int = 6, chunk: int = 6000,
                         quad: QuadratureData | None = None, theory: str = "large-deflection") -> LargeDeflectionROM:
    """Reduce the geometrically exact plate onto given transverse shapes (any mesh and in-plane supports).

    Parameters
    ----------
    basis
        Argyris ``Basis`` on the mesh scaled by ``length_scale`` c [m].
    vectors
        (n_scalar, N) DOF vectors of the mass-normalised modes ψ_k [1/√kg] (w = Σ ψ_k q_k in metres).
    omega
        (N,) their circular frequencies [rad/s] (the linear part, Ω²).
    plate
        Material; ``thickness`` h, ``youngs_modulus``, ``poisson``, ``density``.
    fixed_inplane
        (fixed û₁ DOFs, fixed û₂ DOFs) of the in-plane Argyris blocks (supports of the in-plane motion).
    tip
        (N,) ψ_k at the reference point used by :func:`backbone` (default zeros).
    order
        4: quartic potential only; 6: quartic and sextic.
    chunk
        Quadrature points per block (memory ~ 2000 × chunk doubles).
    theory
        ``"large-deflection"`` (default) or ``"von-karman"``: the von Kármán energy in the same (Argyris) in-plane
        space — V₄ = ½A∫E₂ᵀCE₂ only, no sextic, no in-plane inertia — for comparisons.
    """
    vk = check_theory(theory) == "von-karman"
    if vk:
        order = 4
    t0 = time.perf_counter()
    c = float(length_scale)
    quad = quad or quadrature_data(basis)
    ns = quad.n_scalar
    vectors = np.asarray(vectors, float)
    n = vectors.shape[1]
    nu = plate.poisson
    C = np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])
    A = plate.youngs_modulus * plate.thickness / (1.0 - nu**2)
    Am = c**2 * A
    D = plate.bending_stiffness
    w = quad.dx.ravel()
    phi = vectors / c  # ŵ per unit q

    def P1(i):  # degree-1 field: kind-i derivative of ŵ
        return _Poly(quad.ops[i] @ phi, 1, n)

    W1 = {k: P1(i) for i, k in ((1, "x"), (2, "y"), (3, "xx"), (4, "xy"), (5, "yy"))}
    b1 = [W1["xx"], W1["yy"], 2.0 * W1["xy"]]

    def Cv(vec):  # C·(Voigt vector of fields); C has zeros, skip them
        return [_psum([C[v, u] * vec[u] for u in range(3) if C[v, u] != 0.0]) for v in range(3)]

    Cb1 = Cv(b1)
    # ---- in-plane force of order 2 and the solve for u₂ -------------------------------------------
    Ew = [0.5 * (W1["x"] * W1["x"]), 0.5 * (W1["y"] * W1["y"]), W1["x"] * W1["y"]]
    CEw = Cv(Ew)
    kinds = (3, 5, 4)  # Voigt rows of the curvature: xx, yy, 2·xy
    kfac = (1.0, 1.0, 2.0)

    def load(i, field):  # Σ_q N_kind-i(x_q) field_q w_q -> (ns, n2)
        return quad.ops[i].T @ (field.a * w[:, None])

    f_u = []
    for gamma, wg in ((0, W1["x"]), (1, W1["y"])):
        # membrane: c²A [(CE)₁ δu₁,ₓ + (CE)₃ δu₁,ᵧ] (γ = 1); c²A [(CE)₂ δu₂,ᵧ + (CE)₃ δu₂,ₓ] (γ = 2)
        fm = load(1, CEw[0]) + load(2, CEw[2]) if gamma == 0 else load(2, CEw[1]) + load(1, CEw[2])
        # curvature: −D (C b₁)_v w_{,γ} δ(∇∇u_γ)_v
        fb = sum(kfac[v] * load(kinds[v], Cb1[v] * wg) for v in range(3))
        f_u.append(Am * fm - (0.0 if vk else D) * fb)
    f_u = np.vstack(f_u)  # (2 ns, n2)
    Kuu = _membrane_stiffness(quad, Am, nu)
    fixed = np.concatenate([np.asarray(fixed_inplane[0], int), ns + np.asarray(fixed_inplane[1], int)])
    mask = np.ones(2 * ns, bool)
    mask[fixed] = False
    order_nd = (nested_dissection(basis)[:, None] + ns * np.arange(2)[None, :]).ravel()
    free = order_nd[mask[order_nd]]
    lu = factorize(Kuu[free][:, free])
    U = np.zeros((2 * ns, f_u.shape[1]))
    U[free] = lu.solve(-np.ascontiguousarray(f_u[free]))
    t_solve = time.perf_counter() - t0
    # ---- in-plane modal mass ----------------------------------------------------------------------
    V0 = [quad.ops[0] @ U[:ns], quad.ops[0] @ U[ns:]]
    G = plate.mass_per_area * c**4 * sum((v * w[:, None]).T @ v for v in V0)
    G = 0.5 * (G + G.T)
    if vk:
        G = np.zeros_like(G)
    lam, vec = np.linalg.eigh(G)
    keep = lam > max(lam.max(), 1e-300) * 1e-13
    R = (vec[:, keep] * np.sqrt(lam[keep])).T  # (rank, n2)
    m2 = monomials(n, 2)
    S = np.zeros((R.shape[0], n, n))
    diag = m2[:, 0] == m2[:, 1]
    S[:, m2[diag, 0], m2[diag, 1]] = R[:, diag]
    S[:, m2[~diag, 0], m2[~diag, 1]] = 0.5 * R[:, ~diag]
    S[:, m2[~diag, 1], m2[~diag, 0]] = 0.5 * R[:, ~diag]
    # ---- energy coefficients, by blocks of quadrature points --------------------------------------------
    n4 = monomials(n, 4).shape[0]
    n6 = monomials(n, 6).shape[0]
    c4 = np.zeros(n4)
    c6 = np.zeros(n6)
    nq = w.size
    for s0 in range(0, nq, chunk):
        sl = slice(s0, min(nq, s0 + chunk))
        ws = w[sl]
        d1 = {k: v[sl] for k, v in W1.items()}
        b1s = [b[sl] for b in b1]
        Cb1s = [b[sl] for b in Cb1]
        # degree-2 in-plane fields
        u = {}
        for comp, off in ((1, 0), (2, ns)):
            for i, k in ((1, "x"), (2, "y"), (3, "xx"), (4, "xy"), (5, "yy")):
                u[f"{comp}{k}"] = _Poly(quad.ops[i][sl] @ U[off:off + ns], 2, n)
        Ew_s = [e[sl] for e in Ew]
        E2 = [u["1x"] + Ew_s[0], u["2y"] + Ew_s[1], u["1y"] + u["2x"] + Ew_s[2]]
        CE2 = Cv(E2)
        grad2 = d1["x"] * d1["x"] + d1["y"] * d1["y"]
        Hu = {1: [u["1xx"], u["1yy"], 2.0 * u["1xy"]], 2: [u["2xx"], u["2yy"], 2.0 * u["2xy"]]}
        wg = {1: d1["x"], 2: d1["y"]}
        inner = [Hu[1][v] * wg[1] + Hu[2][v] * wg[2] for v in range(3)]  # u_γ,αβ w_,γ
        b3 = [-0.5 * (grad2 * b1s[v]) - inner[v] for v in range(3)]
        # V4 = ∫ ½ c²A E2ᵀCE2 + D b1ᵀCb3
        for v in range(3):
            c4 += 0.5 * Am * _integ(E2[v], CE2[v], ws)
            if not vk:
                c4 += D * _integ(Cb1s[v], b3[v], ws)
        if order < 6:
            continue
        # degree-4 fields
        E4 = [0.5 * (u["1x"] * u["1x"] + u["2x"] * u["2x"]),
              0.5 * (u["1y"] * u["1y"] + u["2y"] * u["2y"]),
              u["1x"] * u["1y"] + u["2x"] * u["2y"]]
        t2 = u["1x"] + u["2y"]
        t4 = u["1x"] * u["2y"] - u["1y"] * u["2x"]
        trE2 = E2[0] + E2[1]
        detE2 = E2[0] * E2[1] - 0.25 * (E2[2] * E2[2])
        j2 = -trE2
        j4 = -(E4[0] + E4[1]) + 1.5 * (trE2 * trE2) - 2.0 * detE2
        # membrane: c²A E2ᵀ C E4 ;  ½ D b3ᵀ C b3
        Cb3 = Cv(b3)
        for v in range(3):
            c6 += Am * _integ(CE2[v], E4[v], ws)
            c6 += 0.5 * D * _integ(b3[v], Cb3[v], ws)
        # D b1ᵀ C b5,  b5 = s5 + j2 s3 + j4 s1,  s5 = b1 t4 + Σ_γ ∇∇u_γ c_γ,  s3 = b1 t2 − u_γ,αβ w_,γ
        cg = {1: u["2x"] * d1["y"] - u["2y"] * d1["x"], 2: u["1y"] * d1["x"] - u["1x"] * d1["y"]}
        s3 = [t2 * b1s[v] - inner[v] for v in range(3)]
        b1Cb1 = _psum([b1s[v] * Cb1s[v] for v in range(3)])
        for gam in (1, 2):
            bCH = _psum([Hu[gam][v] * Cb1s[v] for v in range(3)])
            c6 += D * _integ(bCH, cg[gam], ws)
        for v in range(3):
            c6 += D * _integ(j2 * Cb1s[v], s3[v], ws)
        c6 += D * _integ(b1Cb1, t4 + j4, ws)
    if order < 6:
        c6 = np.zeros(n6)
    if tip is None:
        tip = np.zeros(n)
    seconds = time.perf_counter() - t0
    log.info("large-deflection ROM: %d modes, in-plane solve %.2f s, total %.2f s", n, t_solve, seconds)
    U2 = U.reshape(2, ns, -1)
    for arr in (c4, c6, S, U2):
        arr.setflags(write=False)
    return LargeDeflectionROM(
        omega=np.asarray(omega, float).copy(), gram4=_gram(c4, n, 4), gram6=_gram(c6, n, 6), quartic=c4, sextic=c6,
        mass_factor=S, tip=np.asarray(tip, float).copy(), thickness=plate.thickness, length_scale=c,
        theory=theory, inplane=U2, build_seconds=seconds,
        info={"inplane_solve_s": t_solve, "order": order, "in_plane_space": "argyris"})


def _clamp_facets(modes: PlateModes):
    mesh = modes.basis.mesh
    a, b = modes.mesh.clamp
    return mesh.facets_satisfying(lambda x: (np.abs(x[1]) < 1e-9) & (x[0] > a - 1e-9) & (x[0] < b + 1e-9))


def large_deflection_model(modes: PlateModes, n_modes: int | None = None, order: int = 6,
                           theory: str = "large-deflection") -> LargeDeflectionROM:
    """The large-deflection modal model of the partially clamped delta plate.

    The in-plane displacements vanish on the root clamp (as for the von Kármán condensation); every
    other edge is free.

    Parameters
    ----------
    modes
        Mass-normalised transverse modes (:func:`wingstore.structure.plate.plate_modes`).
    n_modes
        Number of modes kept (default all of ``modes``).
    order
        Degree of the potential: 6 (default) or 4.
    theory
        ``"large-deflection"`` (default); ``"von-karman"`` gives von Kármán's energy in the same in-plane space.
    """
    n = modes.n_modes if n_modes is None else int(n_modes)
    basis = modes.basis
    fu = edge_dofs(basis, _clamp_facets(modes), "x", "value")
    return large_deflection_rom(basis, modes.vectors[:, :n], modes.omega[:n], modes.plate,
                                modes.planform.root_chord, (fu, fu), tip=modes.tip_displacement[:n], order=order,
                                theory=theory)


def von_karman_model(modes: PlateModes, n_modes: int | None = None, plate: Plate | None = None) -> LargeDeflectionROM:
    """The existing von Kármán force (``von_karman_force``, exact condensation by default) in this layout.

    V_NL = ½ Σ_m (qᵀP_m q)² is put into ``quartic``/``gram4``; no sextic terms and no nonlinear mass.
    """
    from dataclasses import replace

    from .vonkarman import von_karman_force

    n = modes.n_modes if n_modes is None else int(n_modes)
    plate = plate or replace(modes.plate, condensation="exact", in_plane_modes=None)
    return cubic_to_rom(von_karman_force(modes, plate), modes.omega[:n], modes.tip_displacement[:n],
                        modes.plate.thickness, modes.planform.root_chord, info={"condensation": plate.condensation})


def cubic_to_rom(cubic, omega: np.ndarray, tip: np.ndarray, thickness: float, length_scale: float,
                 info: dict | None = None) -> LargeDeflectionROM:
    """A :class:`~wingstore.structure.vonkarman.CubicPlateForce` (first ``len(omega)`` modes) as a ROM of the
    von Kármán theory (``info``: how it was made, e.g. its condensation)."""
    n = len(omega)
    P = cubic.factor[:, :n, :n]
    m2 = monomials(n, 2)
    mult = np.where(m2[:, 0] == m2[:, 1], 1.0, 2.0)
    Pu = P[:, m2[:, 0], m2[:, 1]] * mult[None, :]  # qᵀP_m q = Σ_p Pu_mp η_p
    H = 0.5 * Pu.T @ Pu
    c4 = np.bincount(_product_table(n, 2, 2).ravel(), weights=H.ravel(), minlength=monomials(n, 4).shape[0])
    return LargeDeflectionROM(
        omega=np.asarray(omega, float).copy(), gram4=_gram(c4, n, 4), gram6=np.zeros((monomials(n, 3).shape[0],) * 2),
        quartic=c4, sextic=np.zeros(monomials(n, 6).shape[0]), mass_factor=np.zeros((0, n, n)),
        tip=np.asarray(tip, float).copy(), thickness=thickness, length_scale=length_scale, theory="von-karman",
        info=dict(info or {}))


def mesh_modes(basis, plate: Plate, length_scale: float, fixed_transverse, n_modes: int,
               positive_at: np.ndarray | None = None):
    """Mass-normalised transverse modes of any Argyris mesh (as :func:`plate.plate_modes` does for the wing).

    Returns (omega (n,) [rad/s], vectors (n_scalar, n) [1/√kg], Φᵀ M Φ = I with M = ρh c² M̃).
    ``positive_at``: a scaled point (2,) where every mode not vanishing there is made positive.
    """
    from scipy.sparse.linalg import eigsh

    from .plate import arpack_start, bending_matrices

    K, M, _ = bending_matrices(basis.mesh, plate.poisson)
    c = float(length_scale)
    free = basis.complement_dofs(np.asarray(fixed_transverse, int))
    lam, vec = eigsh(K[free][:, free], k=n_modes, M=M[free][:, free], sigma=-1e-3, which="LM",
                     v0=arpack_start(free.size))
    o = np.argsort(lam)
    lam, vec = lam[o], vec[:, o]
    vec = vec / np.sqrt(np.einsum("ik,ik->k", vec, M[free][:, free] @ vec))[None, :]
    full = np.zeros((basis.N, n_modes))
    full[free] = vec / np.sqrt(plate.mass_per_area * c**2)
    if positive_at is not None:
        v = (probe_matrices(basis, np.asarray(positive_at, float).reshape(2, 1))[0] @ full)[0]
        full *= np.where(np.abs(v) > 1e-9 * np.abs(full).max(axis=0), np.sign(v), 1.0)[None, :]
    omega = np.sqrt(np.maximum(lam, 0.0) * plate.bending_stiffness / (plate.mass_per_area * c**4))
    return omega, full


def backbone_table(modes: PlateModes, amplitudes_tip_over_h=(1, 5, 10, 20, 50), mode_indices=(0, 1, 2),
                   model: LargeDeflectionROM | None = None, von_karman: LargeDeflectionROM | None = None) -> dict:
    """ω_NL/ω_L of modes 1–3 (single-mode reductions) for the large-deflection and von Kármán models.

    Returns {"amplitudes_tip_over_h": (n_a,), "modes": (n_m,) 1-based, "large_deflection": (n_m, n_a),
    "von_karman": (n_m, n_a)} — for the CLI.
    """
    model = model or large_deflection_model(modes)
    von_karman = von_karman or von_karman_model(modes)
    amps = np.asarray(amplitudes_tip_over_h, float)
    return {
        "amplitudes_tip_over_h": amps,
        "modes": np.asarray(mode_indices) + 1,
        "large_deflection": np.array([backbone(model, k, amps) for k in mode_indices]),
        "von_karman": np.array([backbone(von_karman, k, amps) for k in mode_indices]),
    }


def delta_plate_shell(modes: PlateModes, theory: str = "large-deflection") -> KirchhoffLovePlate:
    """The full geometrically nonlinear FE model of the delta plate (same mesh, clamp and material)."""
    basis = modes.basis
    facets = _clamp_facets(modes)
    fw = basis.get_dofs(facets).all(CLAMPED_DOFS)
    fu = edge_dofs(basis, facets, "x", "value")
    return KirchhoffLovePlate(basis, modes.plate, modes.planform.root_chord, (fu, fu, fw), theory=theory)
