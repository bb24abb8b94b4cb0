r"""Geometrically exact Kirchhoff–Love plate (large rotations, small strains) on Argyris elements.

Kinematics (total Lagrangian, flat reference plane, SI units)
-------------------------------------------------------------
A material point X = (x, y) of the mid-plane moves to r(X) = X + u₁ e₁ + u₂ e₂ + w e₃.  The convected base
vectors and the unit normal are

.. math::

    a_α = e_α + ∂_α(u₁, u₂, w),\qquad ã = a_1 × a_2,\qquad J = |ã| = \sqrt{\det a_{αβ}},\qquad n = ã / J,

and the strain measures are the exact Green membrane strain and the change of curvature (Koiter's
measures for a flat reference, e.g. Kiendl et al., CMAME 198, 2009)

.. math::

    E_{αβ} = ½ (a_α·a_β − δ_{αβ}),\qquad b_{αβ} = r_{,αβ}·n .

No assumption on the size of the rotations is made; the strains are assumed small, so the constitutive law is
the linear isotropic plate law in the reference metric (Kirchhoff, St Venant):

.. math::

    Π_{int} = ∫_Ω ½ A\,\mathbf E^T C \mathbf E + ½ D\,\mathbf b^T C \mathbf b\; dA,\qquad
    A = \frac{E h}{1-ν^2},\; D = \frac{E h^3}{12(1-ν^2)},\;
    C = \begin{pmatrix}1&ν&0\\ν&1&0\\0&0&(1-ν)/2\end{pmatrix},

in Voigt form 𝐄 = (E₁₁, E₂₂, 2E₁₂), 𝐛 = (b₁₁, b₂₂, 2b₁₂).  Since the energy involves second derivatives of *all
three* displacement components (through b), every component lives in the C¹ Argyris space (scikit-fem's
``ElementTriArgyris``, quintic), the space of the transverse modes of :mod:`wingstore.structure.plate`.

``theory="von-karman"`` replaces the measures by von Kármán's, E = sym∇u + ½∇w⊗∇w and b = ∇∇w, for
comparisons on the same mesh.

Scaling.  The mesh is in X̂ = X/c and the unknowns are the dimensionless û = u/c, ŵ = w/c, so that
E is unchanged, b = b̂/c, dA = c² dÂ and

.. math::

    Π_{int} = ∫ \bigl[½ c^2 A\,\hat{\mathbf E}^T C\hat{\mathbf E}
              + ½ D\,\hat{\mathbf b}^T C\hat{\mathbf b}\bigr]\,d\hat A
    \quad [\mathrm J].

Discretisation.  At each quadrature point the energy density is a function of 15 local variables
z = (a₁, a₂, r_{,11}, r_{,12}, r_{,22}) (five 3-vectors); z is linear in the element DOFs, z = B x_e + z₀.
Internal force and tangent are f = Σ Bᵀ ∂W/∂z w_q, K = Σ Bᵀ (∂²W/∂z²) B w_q; the local gradient and
Hessian are derived by hand below (:func:`density`) and checked against finite differences in
``tests/test_large_deflection.py``.  With δã = δa₁×a₂ + a₁×δa₂, P = I − nnᵀ and m = P r_{,αβ}/J:

.. math::

    δb = m·δã,\qquad
    Δδb = m·Δδã − \frac{(n·δã)(m·Δã) + (m·δã)(n·Δã)}{J} − \frac{b}{J^2}\,δã·PΔã,

and ∂b/∂r_{,αβ} = n, ∂²b/∂r_{,αβ}∂a = ∂n/∂a = P ∂ã/∂a / J.

Solution: Newton's method with load continuation (:meth:`KirchhoffLovePlate.solve`); the tangent is
assembled directly in a geometric nested-dissection order and factored by SuperLU without reordering
(default delta mesh: 12 886 free DOFs, tangent 0.5–0.8 s, factorisation 0.4 s per iteration).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..config import Plate, check_theory

__all__ = [
    "nested_dissection",
    "factorize",
    "QuadratureData",
    "quadrature_data",
    "density",
    "KirchhoffLovePlate",
    "edge_dofs",
    "NewtonError",
]

log = logging.getLogger(__name__)

#: derivative kinds stored per basis function: value, ∂x, ∂y, ∂xx, ∂xy, ∂yy (scaled coordinates)
KINDS = ("value", "x", "y", "xx", "xy", "yy")


class NewtonError(RuntimeError):
    """Newton's method did not converge."""


@dataclass(frozen=True, eq=False)
class QuadratureData:
    """Argyris basis functions and derivatives at the quadrature points.

    ``N`` (nel, nqp, 6, nb) holds value, ∂x, ∂y, ∂xx, ∂xy, ∂yy of the nb = 21 element basis functions;
    ``dofs`` (nel, nb) their global scalar DOF indices; ``dx`` (nel, nqp) the quadrature weights times the
    Jacobians (scaled area); ``ops[k]`` the sparse map (nel·nqp, n_scalar) from a scalar DOF vector to the
    kind-k derivative at all quadrature points.
    """

    N: np.ndarray
    dofs: np.ndarray
    dx: np.ndarray
    n_scalar: int
    ops: tuple

    @property
    def nq(self) -> int:
        """Number of quadrature points."""
        return self.dx.size

    def at_points(self, v: np.ndarray, kind: int) -> np.ndarray:
        """Kind-``kind`` derivative of DOF vector(s) v (n_scalar, ...) at all points: (nq, ...)."""
        return self.ops[kind] @ v


def quadrature_data(basis) -> QuadratureData:
    """Collect the Argyris basis data of a scikit-fem ``Basis`` (any C¹ scalar element)."""
    nb = basis.Nbfun
    nel, nqp = basis.dx.shape
    N = np.empty((nel, nqp, 6, nb))
    for a in range(nb):
        f = basis.basis[a][0]
        N[:, :, 0, a] = f.value
        N[:, :, 1, a] = f.grad[0]
        N[:, :, 2, a] = f.grad[1]
        N[:, :, 3, a] = f.hess[0][0]
        N[:, :, 4, a] = f.hess[0][1]
        N[:, :, 5, a] = f.hess[1][1]
    dofs = np.ascontiguousarray(basis.element_dofs.T)
    rows = np.repeat(np.arange(nel * nqp), nb)
    cols = np.repeat(dofs[:, None, :], nqp, axis=1).ravel()
    ops = tuple(
        sp.csr_matrix((N[:, :, k, :].ravel(), (rows, cols)), shape=(nel * nqp, basis.N)) for k in range(6)
    )
    return QuadratureData(N=N, dofs=dofs, dx=np.asarray(basis.dx, float).copy(), n_scalar=basis.N, ops=ops)


def edge_dofs(basis, facets, tangent: str, kind: str) -> np.ndarray:
    """Argyris DOFs fixed on straight edges ``facets`` along the x or y axis.

    ``kind="clamp_w"``: w and its slopes vanish (all DOFs but the second derivative along the edge,
    as in :data:`wingstore.structure.plate.CLAMPED_DOFS`); ``kind="value"``: the function vanishes along
    the edge (value and tangential first and second derivatives; the normal derivatives stay free), the
    condition for an in-plane displacement held by a clamp or for a hinged w.
    """
    t = tangent
    if kind == "clamp_w":
        names = ["u", "u_x", "u_y", "u_xy", "u_n", f"u_{t}{t}"]
    elif kind == "value":
        names = ["u", f"u_{t}", f"u_{t}{t}"]
    else:
        raise ValueError(kind)
    return basis.get_dofs(facets).all(names)


def nested_dissection(basis, min_size: int = 64) -> np.ndarray:
    """Fill-reducing order of the scalar Argyris DOFs: geometric nested dissection.

    The DOF locations are bisected recursively at the median of their longer extent; the DOFs of one
    half that share an element with the other half form the separator, numbered last.  On the default
    delta mesh this gives SuperLU (natural order, symmetric mode) a factor with 4.4 M entries in 0.4 s,
    where its own COLAMD gives 9.3 M in 1.4–4 s and MMD(AᵀA + A) 77 M in 140 s.
    """
    d = basis.element_dofs
    nb = d.shape[0]
    rows = np.repeat(d, nb, axis=0).ravel()
    cols = np.tile(d, (nb, 1)).ravel()
    adj = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(basis.N, basis.N))
    xy = np.asarray(basis.doflocs, float)

    def rec(nodes):
        if nodes.size <= min_size:
            return [nodes]
        pts = xy[:, nodes]
        ax = int(np.argmax(pts.max(1) - pts.min(1)))
        left = pts[ax] <= np.median(pts[ax])
        L, R = nodes[left], nodes[~left]
        if L.size == 0 or R.size == 0:
            return [nodes]
        touch = np.asarray(adj[L][:, R].sum(axis=1)).ravel() > 0
        return rec(L[~touch]) + rec(R) + [L[touch]]

    return np.concatenate(rec(np.arange(basis.N)))


def factorize(K: sp.spmatrix):
    """LU of a symmetric matrix already in a fill-reducing order (SuperLU, no reordering, diagonal pivots)."""
    return splu(sp.csc_matrix(K), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))


def _constitutive(nu: float) -> np.ndarray:
    return np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    """[v]ₓ with [v]ₓ y = v × y; v (..., 3) -> (..., 3, 3)."""
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def density(z: np.ndarray, membrane: float, bending: float, nu: float, theory: str = "large-deflection",
            order: int = 2):
    """Energy density W(z) per scaled area [J], its gradient and Hessian in the local variables.

    Parameters
    ----------
    z
        (..., 5, 3): rows a₁ − e₁, a₂ − e₂, r_{,11}, r_{,12}, r_{,22} (the displacement's derivatives,
        scaled coordinates), columns the components (u₁, u₂, w).
    membrane, bending
        c² A and D [N m].
    theory
        ``"large-deflection"`` (the exact measures) or ``"von-karman"`` (``wingstore.config.PLATE_THEORIES``).
    order
        0: W; 1: (W, ∂W/∂z (..., 5, 3)); 2: also ∂²W/∂z² (..., 15, 15) in the flattened (5, 3) order.
    """
    check_theory(theory)
    C = _constitutive(nu)
    sh = z.shape[:-2]
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, 1.0, 0.0])
    a1 = z[..., 0, :] + e1
    a2 = z[..., 1, :] + e2
    H = z[..., 2:, :]  # (..., 3, 3): r_11, r_12, r_22
    # Voigt "H": r_11, r_22, 2 r_12 so that b_v = Hv · n
    Hv = np.stack([H[..., 0, :], H[..., 2, :], 2.0 * H[..., 1, :]], -2)
    hslot = (2, 4, 3)  # local row of each Voigt component's H
    hcoef = (1.0, 1.0, 2.0)
    # dE/dz, dB/dz as (..., 3 voigt, 5, 3)
    dE = np.zeros(sh + (3, 5, 3))
    dB = np.zeros(sh + (3, 5, 3))
    if theory == "large-deflection":
        g1, g2 = z[..., 0, :], z[..., 1, :]  # E from the displacement gradients (no a·a − 1 cancellation)
        E = np.stack(
            [g1[..., 0] + 0.5 * np.einsum("...i,...i", g1, g1), g2[..., 1] + 0.5 * np.einsum("...i,...i", g2, g2),
             g1[..., 1] + g2[..., 0] + np.einsum("...i,...i", g1, g2)], -1)
        dE[..., 0, 0, :] = a1
        dE[..., 1, 1, :] = a2
        dE[..., 2, 0, :] = a2
        dE[..., 2, 1, :] = a1
        at = np.cross(a1, a2)
        J = np.sqrt(np.einsum("...i,...i", at, at))
        n = at / J[..., None]
        b = np.einsum("...vi,...i->...v", Hv, n)
        m = (Hv - b[..., None] * n[..., None, :]) / J[..., None, None]  # (..., 3, 3)
        dB[..., :, 0, :] = np.cross(a2[..., None, :], m)
        dB[..., :, 1, :] = np.cross(m, a1[..., None, :])
        for v in range(3):
            dB[..., v, hslot[v], :] = hcoef[v] * n
    else:  # von Kármán's
        g1, g2 = z[..., 0, :], z[..., 1, :]
        E = np.stack([g1[..., 0] + 0.5 * g1[..., 2] ** 2, g2[..., 1] + 0.5 * g2[..., 2] ** 2,
                      g1[..., 1] + g2[..., 0] + g1[..., 2] * g2[..., 2]], -1)
        dE[..., 0, 0, 0] = 1.0
        dE[..., 0, 0, 2] = g1[..., 2]
        dE[..., 1, 1, 1] = 1.0
        dE[..., 1, 1, 2] = g2[..., 2]
        dE[..., 2, 0, 1] = 1.0
        dE[..., 2, 1, 0] = 1.0
        dE[..., 2, 0, 2] = g2[..., 2]
        dE[..., 2, 1, 2] = g1[..., 2]
        b = Hv[..., 2]
        for v in range(3):
            dB[..., v, hslot[v], 2] = hcoef[v]
    Nm = membrane * np.einsum("ij,...j->...i", C, E)
    Mb = bending * np.einsum("ij,...j->...i", C, b)
    W = 0.5 * np.einsum("...i,...i", Nm, E) + 0.5 * np.einsum("...i,...i", Mb, b)
    if order == 0:
        return W
    g = np.einsum("...v,...vkj->...kj", Nm, dE) + np.einsum("...v,...vkj->...kj", Mb, dB)
    if order == 1:
        return W, g
    dEf = dE.reshape(sh + (3, 15))
    dBf = dB.reshape(sh + (3, 15))
    Hs = membrane * np.einsum("...vk,vw,...wl->...kl", dEf, C, dEf, optimize=True)
    Hs += bending * np.einsum("...vk,vw,...wl->...kl", dBf, C, dBf, optimize=True)
    Hs = Hs.reshape(sh + (5, 3, 5, 3))
    I3 = np.eye(3)
    if theory == "large-deflection":
        Hs[..., 0, :, 0, :] += Nm[..., 0, None, None] * I3
        Hs[..., 1, :, 1, :] += Nm[..., 1, None, None] * I3
        Hs[..., 0, :, 1, :] += Nm[..., 2, None, None] * I3
        Hs[..., 1, :, 0, :] += Nm[..., 2, None, None] * I3
        # curvature second derivatives, weighted by the moments
        X1 = _cross_matrix(a1)
        X2 = _cross_matrix(a2)
        P = np.eye(3) - n[..., :, None] * n[..., None, :]
        dn1 = -np.einsum("...ij,...jk->...ik", P, X2) / J[..., None, None]  # ∂n/∂a1
        dn2 = np.einsum("...ij,...jk->...ik", P, X1) / J[..., None, None]  # ∂n/∂a2
        # A = ∂ã/∂(a1, a2) (3 x 6); Aᵀn, Aᵀm, AᵀPA
        A = np.concatenate([-X2, X1], axis=-1)
        An = np.einsum("...ij,...i->...j", A, n)  # (..., 6)
        APA = np.einsum("...ij,...ik,...kl->...jl", A, P, A, optimize=True)
        Qaa = np.zeros(sh + (6, 6))
        for v in range(3):
            mv = m[..., v, :]
            Am_ = np.einsum("...ij,...i->...j", A, mv)
            Xm = _cross_matrix(mv)
            Q = np.zeros(sh + (6, 6))
            Q[..., 0:3, 3:6] = -Xm
            Q[..., 3:6, 0:3] = Xm
            Q -= (An[..., :, None] * Am_[..., None, :] + Am_[..., :, None] * An[..., None, :]) / J[..., None, None]
            Q -= (b[..., v] / J**2)[..., None, None] * APA
            Qaa += Mb[..., v, None, None] * Q
            # mixed (H slot, a): ∂n_i/∂a_γj times the H coefficient
            s, cf = hslot[v], hcoef[v]
            w_ = (Mb[..., v] * cf)[..., None, None]
            Hs[..., s, :, 0, :] += w_ * dn1
            Hs[..., s, :, 1, :] += w_ * dn2
            Hs[..., 0, :, s, :] += w_ * np.swapaxes(dn1, -1, -2)
            Hs[..., 1, :, s, :] += w_ * np.swapaxes(dn2, -1, -2)
        Hs[..., 0, :, 0, :] += Qaa[..., 0:3, 0:3]
        Hs[..., 0, :, 1, :] += Qaa[..., 0:3, 3:6]
        Hs[..., 1, :, 0, :] += Qaa[..., 3:6, 0:3]
        Hs[..., 1, :, 1, :] += Qaa[..., 3:6, 3:6]
    else:
        Hs[..., 0, 2, 0, 2] += Nm[..., 0]
        Hs[..., 1, 2, 1, 2] += Nm[..., 1]
        Hs[..., 0, 2, 1, 2] += Nm[..., 2]
        Hs[..., 1, 2, 0, 2] += Nm[..., 2]
    return W, g, Hs.reshape(sh + (15, 15))


class KirchhoffLovePlate:
    """Finite-element model of the geometrically exact (or von Kármán) plate; DOFs x = [û₁ | û₂ | ŵ].

    Each block is an Argyris DOF vector of the scaled displacement (û = u/c) on ``basis`` (coordinates
    scaled by ``length_scale`` c [m]).  Energies are in J, generalised forces conjugate to x in J.

    Parameters
    ----------
    basis
        scikit-fem Argyris ``Basis`` on the scaled mesh.
    plate
        Material (``thickness``, ``youngs_modulus``, ``poisson``).
    length_scale
        c [m].
    fixed
        Three arrays of fixed scalar DOFs (indices into one Argyris block) for û₁, û₂, ŵ.
    theory
        ``"large-deflection"`` (large rotations) or ``"von-karman"``.
    """

    def __init__(self, basis, plate: Plate, length_scale: float, fixed, theory: str = "large-deflection",
                 quad: QuadratureData | None = None):
        self.basis = basis
        self.plate = plate
        self.c = float(length_scale)
        self.theory = check_theory(theory)
        self.quad = quad or quadrature_data(basis)
        ns = self.quad.n_scalar
        self.n_scalar = ns
        self.n_dofs = 3 * ns
        A = plate.youngs_modulus * plate.thickness / (1.0 - plate.poisson**2)
        self.membrane = self.c**2 * A
        self.bending = plate.bending_stiffness
        fixed_all = np.concatenate([np.asarray(f, dtype=np.int64) + i * ns for i, f in enumerate(fixed)])
        mask = np.ones(self.n_dofs, bool)
        mask[fixed_all] = False
        # free DOFs in a fill-reducing order: scalar nested dissection, the three components interleaved
        order = (nested_dissection(basis)[:, None] + ns * np.arange(3)[None, :]).ravel()
        #: free DOFs (global indices) in the order of the tangent's rows
        self.free = order[mask[order]]
        self._pattern = None

    # -- fields ----------------------------------------------------------------------------------
    def local(self, x: np.ndarray) -> np.ndarray:
        """Local variables z (nel, nqp, 5, 3) of DOF vector x (n_dofs,)."""
        ns, q = self.n_scalar, self.quad
        X = np.asarray(x, float).reshape(3, ns)
        xe = X[:, q.dofs]  # (3, nel, nb)
        return np.einsum("eqka,iea->eqki", q.N[:, :, 1:, :], xe, optimize=True)

    def energy(self, x: np.ndarray) -> float:
        """Internal energy Π_int(x) [J]."""
        W = density(self.local(x), self.membrane, self.bending, self.plate.poisson, self.theory, order=0)
        return float(np.sum(W * self.quad.dx))

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """Internal force ∂Π_int/∂x (n_dofs,) [J]."""
        _, g = density(self.local(x), self.membrane, self.bending, self.plate.poisson, self.theory, order=1)
        return self._assemble_vector(g)

    def _assemble_vector(self, g: np.ndarray) -> np.ndarray:
        q = self.quad
        fe = np.einsum("eqka,eqki,eq->iea", q.N[:, :, 1:, :], g, q.dx, optimize=True)  # (3, nel, nb)
        out = np.zeros((3, self.n_scalar))
        for i in range(3):
            np.add.at(out[i], q.dofs, fe[i])
        return out.ravel()

    def _build_pattern(self):
        q = self.quad
        ns = self.n_scalar
        nel, nb = q.dofs.shape
        g = (np.arange(3)[None, :, None] * ns + q.dofs[:, None, :]).reshape(nel, 3 * nb)  # (nel, 63)
        loc = -np.ones(self.n_dofs, dtype=np.int64)
        loc[self.free] = np.arange(self.free.size)
        gl = loc[g]
        r = np.repeat(gl[:, :, None], 3 * nb, axis=2)
        cidx = np.repeat(gl[:, None, :], 3 * nb, axis=1)
        keep = (r >= 0) & (cidx >= 0)
        nf = self.free.size
        key = r.astype(np.int64) * nf + cidx
        key = np.where(keep, key, -1).ravel()
        sel = np.flatnonzero(key >= 0)
        uniq, inv = np.unique(key[sel], return_inverse=True)
        rows = uniq // nf
        cols = uniq % nf
        indptr = np.searchsorted(rows, np.arange(nf + 1))
        self._pattern = (sel, inv, uniq.size, indptr, cols.astype(np.int32))

    def tangent(self, x: np.ndarray, with_gradient: bool = False):
        """Tangent stiffness ∂²Π_int/∂x² on the free DOFs (CSR, n_free²) [J]; optionally the full gradient."""
        q = self.quad
        W, g, S = density(self.local(x), self.membrane, self.bending, self.plate.poisson, self.theory, order=2)
        nel, nqp = q.dx.shape
        nb = q.N.shape[-1]
        Nl = q.N[:, :, 1:, :]  # (nel, nqp, 5, nb)
        S = S.reshape(nel, nqp, 5, 3, 5, 3) * q.dx[:, :, None, None, None, None]
        SN = np.einsum("eqkilj,eqlb->eqkijb", S, Nl, optimize=True)  # (nel, nqp, 5, 3, 3, nb)
        Ke = np.einsum("eqka,eqkijb->eiajb", Nl, SN, optimize=True).reshape(nel, 3 * nb * 3 * nb)
        if self._pattern is None:
            self._build_pattern()
        sel, inv, nnz, indptr, cols = self._pattern
        data = np.bincount(inv, weights=Ke.ravel()[sel], minlength=nnz)
        nf = self.free.size
        K = sp.csr_matrix((data, cols, indptr), shape=(nf, nf))
        if with_gradient:
            return K, self._assemble_vector(g), float(np.sum(W * q.dx))
        return K

    # -- loads -------------------------------------------------------------------------------------
    def pressure_load(self, pressure: float) -> np.ndarray:
        """Dead uniform load p [Pa] along +z: generalised force p c³ ∫ N_a dÂ on the ŵ block."""
        f = np.zeros(self.n_dofs)
        f[2 * self.n_scalar:] = pressure * self.c**3 * (self.quad.ops[0].T @ self.quad.dx.ravel())
        return f

    def point_loads(self, xy: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Dead vertical forces [N] at scaled points xy (2, n): generalised force c Σ F_j N_a(x_j)."""
        from .plate import probe_matrices

        P = probe_matrices(self.basis, np.asarray(xy, float))[0]
        f = np.zeros(self.n_dofs)
        f[2 * self.n_scalar:] = self.c * (P.T @ np.asarray(forces, float))
        return f

    # -- static solution ------------------------------------------------------------------------------
    def solve(self, load: np.ndarray, levels, x0: np.ndarray | None = None, tol: float = 1e-9,
              max_iter: int = 25, callback=None):
        """Equilibrium ∂Π_int/∂x = λ load for each λ in ``levels`` (increasing), by Newton's method.

        Each level starts from the previous solution extrapolated linearly; the step is halved
        (bisected) when Newton fails.  Returns the list of DOF vectors, one per level.

        Convergence: ‖r_free‖ ≤ tol λ‖load_free‖, or a correction at round-off level (see ``_newton``).
        """
        fr = self.free
        x = np.zeros(self.n_dofs) if x0 is None else np.array(x0, float)
        out = []
        lam_prev, x_prev, x_prev2, lam_prev2 = 0.0, x.copy(), None, None
        fnorm = np.linalg.norm(load[fr])
        for lam_target in levels:
            lam_start = lam_prev
            lam = lam_target
            while True:
                if x_prev2 is not None and lam_prev != lam_prev2:
                    guess = x_prev + (x_prev - x_prev2) * (lam - lam_prev) / (lam_prev - lam_prev2)
                else:
                    guess = x_prev.copy()
                try:
                    x_new = self._newton(guess, lam * load, fnorm * max(abs(lam), 1e-30), tol, max_iter)
                except NewtonError:
                    lam = 0.5 * (lam_prev + lam)
                    if abs(lam - lam_prev) < 1e-6 * abs(lam_target - lam_start):
                        raise
                    continue
                x_prev2, lam_prev2 = x_prev, lam_prev
                x_prev, lam_prev = x_new, lam
                if lam == lam_target:
                    break
                lam = lam_target
            out.append(x_prev.copy())
            if callback is not None:
                callback(lam_target, x_prev)
        return out

    def _newton(self, x, f, fscale, tol, max_iter):
        """Newton iterations; converged when ‖r‖ ≤ tol·‖f‖, or when the correction has reached round-off
        (‖dx‖ ≤ 1e-10 ‖x‖) with ‖r‖ ≤ 1e-6 ‖f‖ (the residual's floor is ~1e-9 on the default mesh)."""
        fr = self.free
        x = x.copy()
        for it in range(max_iter):
            K, g, _ = self.tangent(x, with_gradient=True)
            r = g[fr] - f[fr]
            rn = np.linalg.norm(r) / fscale
            if not np.isfinite(rn):
                raise NewtonError("non-finite residual")
            if rn <= tol:
                return x
            dx = factorize(K).solve(-r)
            x[fr] += dx
            dn = np.linalg.norm(dx) / max(np.linalg.norm(x[fr]), 1e-300)
            log.debug("newton it %d |r|/|f| %.3e |dx|/|x| %.3e", it, rn, dn)
            if dn <= 1e-10 and rn <= 1e-6:
                return x
        raise NewtonError(f"Newton did not converge in {max_iter} iterations: |r|/|f| = {rn:.3e}")
