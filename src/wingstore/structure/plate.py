"""Kirchhoff plate finite elements and the plate-alone transverse modes ψ_k (eq 3).

Kirchhoff theory is right here: h/c = 1.47 mm / 381 mm ≈ 0.004, so transverse
shear strains are O((h/λ)²) ≈ 1e-4 even for the 10th mode (wavelength λ ≈ c/3),
far below the other modelling errors.  The bending element is scikit-fem's
Argyris triangle (C¹, quintic), which brackets nothing but converges fast:
on the 30-division mesh its frequency ratios are within 0.3 % of the paper's
ANSYS values (docs/validation.md).  The partial root clamp fixes
w, w_x, w_y, w_xx, w_xy and the edge normal slope on the clamped root facets;
w_yy (the curvature across the root) stays free.

The mesh is in coordinates X = x/c; the physical matrices are
K = (D/c²) K̃ and M = ρh c² M̃, so ω² = D λ̃ / (ρ h c⁴) (root values of D and ρh
when the thickness varies along the span).  Any planform of ``wingstore.geometry``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh
from skfem import Basis, BilinearForm, ElementTriArgyris, MeshTri
from skfem.helpers import dd, ddot, eye, trace

from ..config import Planform, Plate
from ..geometry import PlateMesh, plate_mesh, tip_point

__all__ = ["PlateModes", "plate_modes", "arpack_start", "probe_matrices", "bending_matrices"]

log = logging.getLogger(__name__)

#: Argyris DOFs fixed by a clamped edge along x (w_yy stays free).
CLAMPED_DOFS = ["u", "u_x", "u_y", "u_xx", "u_xy", "u_n"]

#: Quadrature order: gradients of quintics squared times P2 strains need ~9.
INTORDER = 10


def skfem_mesh(mesh: PlateMesh) -> MeshTri:
    """The scikit-fem triangle mesh of a plate mesh."""
    return MeshTri(np.asarray(mesh.points, dtype=float), np.asarray(mesh.triangles))


def argyris_basis(mesh: MeshTri, intorder: int = INTORDER) -> Basis:
    """An Argyris (C1 quintic) basis on ``mesh`` with quadrature of order ``intorder``."""
    return Basis(mesh, ElementTriArgyris(), intorder=intorder)  # new element per Basis


def bending_matrices(mesh: MeshTri, poisson: float, intorder: int = INTORDER, taper=None):
    """Scaled bending stiffness K̃ (D = 1) and mass M̃ (ρh = 1), and the Basis.

    ``taper`` (optional) maps the scaled coordinate Y to the thickness ratio h(Y)/h_root;
    the stiffness is then weighted by its cube and the mass by it (linear-in-y thickness).
    """
    basis = argyris_basis(mesh, intorder)

    def ratio(w):
        return 1.0 if taper is None else taper(w.x[1])

    @BilinearForm
    def bending(u, v, w):
        def moment(T):
            return (1.0 - poisson) * T + poisson * eye(trace(T), 2)

        return ddot(moment(dd(u)), dd(v)) * ratio(w) ** 3

    @BilinearForm
    def mass(u, v, w):
        return u * v * ratio(w)

    return bending.assemble(basis), mass.assemble(basis), basis


def probe_matrices(basis: Basis, xy: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Sparse matrices giving a FE function's value and X, Y gradient at points.

    ``xy`` has shape (2, n) in the basis' (scaled) coordinates (points on the plate's
    boundary; a corner a rounding error outside is moved 1e-12 inwards).  This extends
    ``Basis.probes`` (values only) to first derivatives with the same element
    calls.
    """
    xy = np.asarray(xy, dtype=float)
    finder = basis.mesh.element_finder(mapping=basis.mapping)
    try:
        cells = finder(*xy)
    except ValueError:  # a point on a corner can fall a rounding error outside: move it 1e-12 inwards
        centre = basis.mesh.p.mean(axis=1)[:, None]
        xy = xy + 1e-12 * (centre - xy)
        cells = finder(*xy)
    local = basis.mapping.invF(xy[:, :, np.newaxis], tind=cells)
    vals, gx, gy = [], [], []
    for k in range(basis.Nbfun):
        f = basis.elem.gbasis(basis.mapping, local, k, tind=cells)[0]
        vals.append(f.value[:, 0])
        gx.append(f.grad[0][:, 0])
        gy.append(f.grad[1][:, 0])
    rows = np.tile(np.arange(xy.shape[1]), basis.Nbfun)
    cols = basis.element_dofs[:, cells].ravel()
    shape = (xy.shape[1], basis.N)

    def mat(data):
        return sp.coo_matrix((np.concatenate(data), (rows, cols)), shape=shape).tocsr()

    return mat(vals), mat(gx), mat(gy)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlateModes:
    """Mass-normalised transverse plate modes (Φᵀ M Φ = I, SI units).

    ``vectors`` (n_dofs, n_modes) are Argyris DOF vectors in scaled coordinates
    of the mass-normalised modes ψ_k [1/√kg]; use :meth:`evaluate` for values
    and physical slopes at points in metres.
    """

    plate: Plate
    planform: Planform
    mesh: PlateMesh
    omega: np.ndarray  #: natural circular frequencies [rad/s], shape (n_modes,)
    vectors: np.ndarray
    eigenvalues_scaled: np.ndarray  #: λ̃ = ω² ρ h c⁴ / D
    stiffness: sp.csr_matrix  #: physical K on free DOFs' full space [N/m]
    mass: sp.csr_matrix  #: physical M [kg]

    @cached_property
    def basis(self) -> Basis:
        """The Argyris basis on :attr:`mesh` (kept from the solve; rebuilt from the mesh's arrays when the modes
        come from the model cache, which stores data only)."""
        return argyris_basis(skfem_mesh(self.mesh))

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies [Hz]."""
        return self.omega / (2 * np.pi)

    @property
    def n_modes(self) -> int:
        """Number of retained modes."""
        return self.omega.size

    def evaluate(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ψ, ∂ψ/∂x, ∂ψ/∂y at points ``xy`` (2, n) [m]; each (n, n_modes)."""
        c = self.planform.root_chord
        v, gx, gy = probe_matrices(self.basis, np.asarray(xy, float) / c)
        return v @ self.vectors, (gx @ self.vectors) / c, (gy @ self.vectors) / c

    @cached_property
    def tip_displacement(self) -> np.ndarray:
        """ψ_k at the tip's trailing-edge corner (``geometry.tip_point``; (c, c) on the delta), (n_modes,)."""
        return self.evaluate(tip_point(self.planform)[:, None])[0][0]


def arpack_start(n: int) -> np.ndarray:
    """ARPACK's starting vector: fixed, so that every solve of the same matrices gives the same bits.

    ARPACK's default start is random, and the converged vectors then differ in their last bits from one
    build to the next (and with them a flutter speed's 11th digit); any fixed vector with components along
    every mode does.
    """
    return np.random.default_rng(20060301).uniform(0.5, 1.5, n)


def plate_modes(planform: Planform, plate: Plate, n_modes: int | None = None) -> PlateModes:
    """Solve K ψ = ω² M ψ for the plate clamped on the root interval of ``planform``.

    Parameters
    ----------
    planform, plate
        Geometry and material; ``plate.mesh_divisions`` sets the mesh (``geometry.plate_mesh``),
        ``plate.tip_thickness`` a thickness varying linearly in y (D ∝ h³, ρh ∝ h).
    n_modes
        Number of modes (default ``plate.n_modes``).

    Returns
    -------
    PlateModes
        Mass-normalised modes in ascending frequency.
    """
    n_modes = plate.n_modes if n_modes is None else n_modes
    pm = plate_mesh(planform, plate.mesh_divisions)
    mesh = skfem_mesh(pm)
    c = planform.root_chord
    t = plate.thickness_ratio
    taper = None if t == 1.0 else (lambda Y: 1.0 + (t - 1.0) * Y * (c / planform.half_span))
    k_s, m_s, basis = bending_matrices(mesh, plate.poisson, taper=taper)
    a, b = pm.clamp
    facets = mesh.facets_satisfying(lambda x: (np.abs(x[1]) < 1e-9) & (x[0] > a - 1e-9) & (x[0] < b + 1e-9))
    fixed = basis.get_dofs(facets).all(CLAMPED_DOFS)
    free = basis.complement_dofs(fixed)
    kf = k_s[free][:, free]
    mf = m_s[free][:, free]
    lam, vec = eigsh(kf, k=n_modes, M=mf, sigma=-1e-3, which="LM", v0=arpack_start(kf.shape[0]))
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    D, m = plate.bending_stiffness, plate.mass_per_area
    full = np.zeros((basis.N, n_modes))
    # normalise so that Φᵀ M_phys Φ = I with M_phys = m c² M̃
    vec = vec / np.sqrt(np.einsum("ik,ik->k", vec, mf @ vec))[None, :]
    full[free] = vec / np.sqrt(m * c**2)
    # deterministic signs: each mode's largest DOF of the displacement kind positive at the tip
    tip_probe = probe_matrices(basis, tip_point(planform)[:, None] / c)[0]
    tip = np.asarray(tip_probe @ full).ravel()
    sign = np.where(np.abs(tip) > 1e-9 * np.abs(full).max(axis=0), np.sign(tip), 1.0)
    full *= sign[None, :]
    for arr in (full, lam):
        arr.setflags(write=False)
    omega = np.sqrt(np.maximum(lam, 0.0) * D / (m * c**4))
    modes = PlateModes(
        plate=plate,
        planform=planform,
        mesh=pm,
        omega=omega,
        vectors=full,
        eigenvalues_scaled=lam,
        stiffness=(D / c**2) * k_s,
        mass=(m * c**2) * m_s,
    )
    modes.__dict__["basis"] = basis  # the solve's own basis (the cached_property's value)
    return modes
