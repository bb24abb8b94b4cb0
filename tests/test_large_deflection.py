"""Large-deflection plate model: geometrically exact Kirchhoff–Love FE and its modal reduction.

Every tolerance's reason is in its test's docstring.  The default run (mesh-12 delta plate, beam strips,
the default-mesh build) takes well under a minute and a half on 2 cores; the default-mesh full-FE comparison
is marked ``slow``.
"""

import logging
import time
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc
from skfem import MeshTri

from wingstore.config import Planform, Plate
from wingstore.structure.kirchhoff_love import KirchhoffLovePlate, density, edge_dofs
from wingstore.structure.large_deflection import (
    backbone,
    backbone_table,
    cubic_to_rom,
    delta_plate_shell,
    galerkin_static,
    large_deflection_model,
    large_deflection_rom,
    mesh_modes,
    monomials,
    static_response,
    von_karman_model,
)
from wingstore.structure.plate import argyris_basis, bending_matrices, plate_modes, probe_matrices
from wingstore.structure.vonkarman import membrane_condensation

log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------------------------------
# exact elastica (Bisshopp & Drucker 1945)
# ---------------------------------------------------------------------------------------------------
def elastica_tip(alpha: float) -> tuple[float, float]:
    """Cantilever under a dead vertical tip load, α = PL²/EI: (δ_v/L, δ_h/L), exact.

    K. E. Bisshopp & D. C. Drucker, "Large deflection of cantilever beams", Q. Appl. Math. 3 (1945) 272–275:
    with k² = (1 + sin θ₀)/2 (θ₀ the tip rotation) and sin φ₁ = 1/(k√2),
    √α = K(k) − F(φ₁, k), δ_v/L = 1 − 2[E(k) − E(φ₁, k)]/√α, (L − δ_h)/L = √(2 sin θ₀ / α).
    """
    def f(k):
        return ellipk(k * k) - ellipkinc(np.arcsin(1.0 / (k * np.sqrt(2.0))), k * k) - np.sqrt(alpha)

    k = brentq(f, 1.0 / np.sqrt(2.0) + 1e-14, 1.0 - 1e-15, xtol=1e-15)
    m = k * k
    phi1 = np.arcsin(1.0 / (k * np.sqrt(2.0)))
    dv = 1.0 - 2.0 * (ellipe(m) - ellipeinc(phi1, m)) / np.sqrt(alpha)
    dh = 1.0 - np.sqrt(2.0 * (2.0 * m - 1.0) / alpha)
    return dv, dh


#: Published (δ_v/L, δ_h/L) for the tip-loaded cantilever, as tabulated to five digits by K. Mattiasson,
#: "Numerical results from large deflection beam and frame problems analysed by means of elliptic
#: integrals", IJNME 17 (1981) 145–153 (the Bisshopp–Drucker problem), at PL²/EI = 1 and 2.
PUBLISHED_ELASTICA = {1.0: (0.30172, 0.05643), 2.0: (0.49346, 0.16064)}

#: Inextensible cantilever, single-mode Galerkin equation (Crespo da Silva & Glynn 1978 theory)
#: ü + ω²u + α₁u³ + α₂(u u̇² + u²ü) = 0, nondimensional (s/L, t√(EI/mL⁴), w/L, ∫φ² = 1):
#: (ω², α₁, α₂) for modes 1 and 2 as published by Malatkar & Nayfeh (Nonlinear Dyn. 31, 2003, 225–242;
#: P. Malatkar, PhD thesis, Virginia Tech 2003) and Nayfeh & Pai, "Linear and Nonlinear Structural
#: Mechanics" (2004): α₁ = 2∫φ'²φ''², α₂ = ∫(∫₀ˢφ'²)².
PUBLISHED_CANTILEVER = {0: (12.362, 40.44, 4.597), 1: (485.52, 13418.0, 144.7)}


# ---------------------------------------------------------------------------------------------------
# fixtures
# ---------------------------------------------------------------------------------------------------
class Strip:
    """A cantilevered narrow plate strip, ν = 0 (so the plate is exactly a beam: EI = D b)."""

    def __init__(self, nx=8, L=0.3, h=1.0e-3, n_modes=6):
        self.L, self.b = L, L / nx
        self.plate = Plate(thickness=h, youngs_modulus=3.0e9, poisson=0.0, density=1190.0)
        mesh = MeshTri.init_tensor(np.linspace(0, 1, nx + 1), np.linspace(0, self.b / L, 2))
        self.basis = argyris_basis(mesh)
        root = mesh.facets_satisfying(lambda x: x[0] < 1e-9)
        self.fixed_w = edge_dofs(self.basis, root, "y", "clamp_w")
        self.fixed_u = edge_dofs(self.basis, root, "y", "value")
        self.tip_xy = np.array([[1.0], [0.5 * self.b / L]])
        om, vec = mesh_modes(self.basis, self.plate, L, self.fixed_w, n_modes, positive_at=self.tip_xy[:, 0])
        P, _, Py = probe_matrices(self.basis, self.tip_xy)
        tip, dy = (P @ vec)[0], (Py @ vec)[0]
        bend = np.flatnonzero(np.abs(dy) < 1e-2 * np.abs(tip))  # cylindrical (bending) modes only
        self.omega, self.vectors, self.tip = om[bend], vec[:, bend], tip[bend]
        self.EI = self.plate.bending_stiffness * self.b
        self.m = self.plate.mass_per_area * self.b  # mass per length
        g, wg = np.polynomial.legendre.leggauss(6)
        self.edge_pts = np.vstack([np.ones(6), 0.5 * (g + 1) * self.b / L])
        self.edge_w = 0.5 * wg

    def shell(self, theory="large-deflection"):
        return KirchhoffLovePlate(self.basis, self.plate, self.L, (self.fixed_u, self.fixed_u, self.fixed_w),
                                  theory=theory)

    def rom(self):
        return large_deflection_rom(self.basis, self.vectors, self.omega, self.plate, self.L,
                                    (self.fixed_u, self.fixed_u), tip=self.tip)

    def von_karman(self):
        plate = replace(self.plate, condensation="exact", in_plane_modes=None)
        root = self.basis.mesh.facets_satisfying(lambda x: x[0] < 1e-9)
        cubic = membrane_condensation(self.basis, self.vectors, root, plate, self.L)
        return cubic_to_rom(cubic, self.omega, self.tip, self.plate.thickness, self.L)

    def tip_load(self, alpha):
        """Modal load and FE load of a tip force P = α EI/L², spread uniformly over the tip edge."""
        P = alpha * self.EI / self.L**2
        Pv = probe_matrices(self.basis, self.edge_pts)[0]
        return (Pv @ self.vectors).T @ (self.edge_w * P), P


@pytest.fixture(scope="module")
def strip():
    return Strip()


@pytest.fixture(scope="module")
def strip_rom(strip):
    return strip.rom()


@pytest.fixture(scope="module")
def delta12():
    """The delta plate on a 12-division mesh: modes, ROM, von Kármán ROM, full shell FE."""
    modes = plate_modes(Planform(), Plate(mesh_divisions=12))
    return modes, large_deflection_model(modes), von_karman_model(modes), delta_plate_shell(modes)


# ---------------------------------------------------------------------------------------------------
# the FE model
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("theory", ["large-deflection", "von-karman"])
def test_local_density_derivatives_match_finite_differences(theory):
    """Hand-derived ∂W/∂z and ∂²W/∂z² against central differences at random large-rotation states.

    Tolerance 1e-7 (relative to the largest entry): central differences with step 1e-6 have truncation
    error ~1e-12 and round-off ~1e-10 here; a wrong term would show at O(1).
    """
    rng = np.random.default_rng(0)
    z = rng.normal(size=(6, 5, 3)) * 0.3
    W, g, H = density(z, 3.0, 0.7, 0.3, theory)
    eps = 1e-6
    gfd, Hfd = np.zeros((6, 15)), np.zeros((6, 15, 15))
    for k in range(15):
        dz = np.zeros(15)
        dz[k] = eps
        dz = dz.reshape(5, 3)
        Wp, gp = density(z + dz, 3.0, 0.7, 0.3, theory, order=1)
        Wm, gm = density(z - dz, 3.0, 0.7, 0.3, theory, order=1)
        gfd[:, k] = (Wp - Wm) / (2 * eps)
        Hfd[:, :, k] = ((gp - gm) / (2 * eps)).reshape(6, 15)
    assert np.abs(gfd - g.reshape(6, 15)).max() < 1e-7 * np.abs(g).max()
    assert np.abs(Hfd - H).max() < 1e-7 * np.abs(H).max()
    assert np.abs(H - np.swapaxes(H, 1, 2)).max() < 1e-14 * np.abs(H).max()


def test_global_tangent_matches_finite_differences(strip):
    """The assembled tangent K(x) equals the directional derivative of the assembled internal force.

    State: the strip bent to a tip rotation of ~0.6 rad with in-plane noise.  Tolerance 1e-6 relative:
    central differences (step 1e-6 of |x|) of a smooth force; assembly errors would be O(1).
    """
    shell = strip.shell()
    rng = np.random.default_rng(1)
    ns = shell.n_scalar
    x = np.zeros(shell.n_dofs)
    # a large bending state: ŵ = 0.3 X² (tip slope 0.6) projected on the basis, plus in-plane noise
    x[2 * ns:] = strip.basis.project(lambda p: 0.3 * p[0] ** 2)
    x[shell.free] += 1e-4 * rng.normal(size=shell.free.size)
    x[np.setdiff1d(np.arange(shell.n_dofs), shell.free)] = 0.0
    K = shell.tangent(x)
    v = np.zeros(shell.n_dofs)
    v[shell.free] = rng.normal(size=shell.free.size)
    eps = 1e-6 * np.linalg.norm(x) / np.linalg.norm(v)
    fd = (shell.gradient(x + eps * v) - shell.gradient(x - eps * v))[shell.free] / (2 * eps)
    Kv = K @ v[shell.free]
    assert np.linalg.norm(Kv - fd) < 1e-6 * np.linalg.norm(Kv)


def test_elastica_exact_and_published_and_von_karman_misses(strip):
    """Tip-loaded cantilever strip at PL²/EI = 0.5, 1, 2: the exact-kinematics FE vs the exact elastica.

    Reference: the elliptic-integral solution (Bisshopp & Drucker 1945), computed here, and the published
    five-digit table values (Mattiasson 1981) at PL²/EI = 1, 2 (they agree with our elliptic values to
    their last digit, 5e-6).  Beam limit: a 1 × 1/8 strip (8 × 1 Argyris cells), ν = 0, so D b = EI
    exactly and there is no anticlastic curvature; h/L = 1/300, so extensibility changes the
    deflections by O(α h²/12L²) ≈ 1e-6.  Tolerance: the required 1 % is asserted, and 1e-4 (measured
    1e-6 … 3e-6) to guard the kinematics.  von Kármán theory on the same mesh (``theory="von-karman"``)
    is the linear beam for a cantilever (its in-plane field makes the strip inextensible and the curvature
    stays w''): δ_v = α/3, δ_h = α²/15; it misses by +2.8/+10.5/+35 % (vertical) and +4.7/+18/+66 %
    (horizontal) — asserted above 2 %, 10 %, 30 % vertical.  The ROM (the strip's 4 bending modes,
    sextic potential) is within 0.5 % for PL²/EI ≤ 1 and 2.5 % at 2 (tip rotation 45°, where a polynomial
    in the transverse modal coordinates must degrade): asserted at 1 % / 3 %.
    """
    for a, (dv, dh) in PUBLISHED_ELASTICA.items():
        ev, eh = elastica_tip(a)
        assert abs(ev - dv) < 6e-6 and abs(eh - dh) < 6e-6
    alphas = [0.5, 1.0, 2.0]
    P1 = strip.EI / strip.L**2
    Pv = probe_matrices(strip.basis, strip.tip_xy)[0]
    results = {}
    for theory in ("large-deflection", "von-karman"):
        shell = strip.shell(theory)
        load = shell.point_loads(strip.edge_pts, strip.edge_w * P1)
        xs = shell.solve(load, alphas)
        ns = shell.n_scalar
        results[theory] = [((Pv @ x[2 * ns:])[0], -(Pv @ x[:ns])[0]) for x in xs]
    rom = strip.rom()
    for a, (fe_v, fe_h), (vk_v, vk_h) in zip(alphas, results["large-deflection"], results["von-karman"]):
        dv, dh = elastica_tip(a)
        log.info("elastica α=%.1f exact %.5f/%.5f  FE %+.2e/%+.2e  vK %+.3f/%+.3f", a, dv, dh,
                 fe_v / dv - 1, fe_h / dh - 1, vk_v / dv - 1, vk_h / dh - 1)
        assert abs(fe_v / dv - 1) < 1e-4 and abs(fe_h / dh - 1) < 1e-4
        assert abs(vk_v - a / 3) < 1e-6 and abs(vk_h - a * a / 15) < 1e-6
        Q, _ = strip.tip_load(a)
        q = static_response(rom, Q, np.linspace(0, 1, 9)[1:])[-1]
        err = rom.tip @ q / strip.L / dv - 1
        log.info("  ROM (4 bending modes) vertical error %+.3e", err)
        assert abs(err) < (0.01 if a <= 1 else 0.03)
    dev = [results["von-karman"][i][0] / elastica_tip(a)[0] - 1 for i, a in enumerate(alphas)]
    assert dev[0] > 0.02 and dev[1] > 0.10 and dev[2] > 0.30


# ---------------------------------------------------------------------------------------------------
# the reduction
# ---------------------------------------------------------------------------------------------------
def test_inextensible_cantilever_coefficients_and_backbone(strip, strip_rom):
    """Single-mode coefficients of the strip ROM vs the published inextensible-cantilever values.

    Mapping: w = Lφ(s)u, q = L√(mL) u, t = τ√(mL⁴/EI) turn the ROM's (1 + μq²)q̈ + μqq̇² + ω²q + 4c₄q³ = 0
    into the published form with α₁ = 4c₄ m²L⁷/EI and α₂ = μ m L³ (c₄, μ from ``single_mode``).
    Published (PUBLISHED_CANTILEVER, given to 4–5 digits): mode 1 α₁ = 40.44, α₂ = 4.597; mode 2 α₁ = 13418,
    α₂ = 144.7; ours 40.440, 4.5968, 13417, 144.73 (differences ≤ 0.02 %: the FE modes and the finite
    membrane stiffness).  Tolerance: the required 5 % on each coefficient, and 0.2 % (ten times the
    measured difference, still far below the 5 % bound) on the effective nonlinearity
    κ = 3α₁/(8ω²) − α₂/4 of the backbone ω/ω_L ≈ 1 + κ a² — a near cancellation for mode 1
    (1.2267 − 1.1492 = 0.0775; published coefficients give 0.0775), so that is the sharp test.
    Signs: mode 1 hardens, mode 2 softens (κ₂ = −25.8), as published; the exact single-mode backbones
    (with the sextic terms) show the same.
    """
    for k, (w2_pub, a1_pub, a2_pub) in PUBLISHED_CANTILEVER.items():
        c4, c6, mu = strip_rom.single_mode(k)
        a1 = 4 * c4 * strip.m**2 * strip.L**7 / strip.EI
        a2 = mu * strip.m * strip.L**3
        w2 = strip_rom.omega[k] ** 2 * strip.m * strip.L**4 / strip.EI
        log.info("mode %d: ω² %.4f (%.3f)  α₁ %.3f (%.2f)  α₂ %.4f (%.4f)", k + 1, w2, w2_pub, a1, a1_pub, a2, a2_pub)
        assert abs(w2 / w2_pub - 1) < 1e-3  # the published ω² is rounded to 5 digits; FE error ~1e-7
        assert abs(a1 / a1_pub - 1) < 0.05 and abs(a2 / a2_pub - 1) < 0.05
        kappa = 3 * a1 / (8 * w2) - a2 / 4
        kappa_pub = 3 * a1_pub / (8 * w2_pub) - a2_pub / 4
        assert abs(kappa / kappa_pub - 1) < 2e-3
    # backbones: tip amplitude in h; the single-mode orbit is exact (period quadrature)
    amps = np.array([1.0, 5.0, 10.0, 20.0, 50.0])
    b1 = backbone(strip_rom, 0, amps)
    b2 = backbone(strip_rom, 1, amps)
    assert np.all(np.diff(b1) > 0) and b1[-1] > 1.0
    assert np.all(np.diff(b2) < 0) and b2[-1] < 1.0
    # small-amplitude slope equals the effective coefficient: a = A/|ψ(tip)| ↔ u = a/(L√(mL))
    for k, b in ((0, b1), (1, b2)):
        c4, c6, mu = strip_rom.single_mode(k)
        a = amps[0] * strip.plate.thickness / abs(strip_rom.tip[k])
        kappa_q = 3 * 4 * c4 / (8 * strip_rom.omega[k] ** 2) - mu / 4
        assert abs((b[0] - 1) / (kappa_q * a * a) - 1) < 1e-2  # higher orders at A = h: O(a²) ≈ 1e-4


def test_stretching_dominated_strip_reproduces_von_karman_backbone():
    """Woinowsky-Krieger's strip (hinged, immovable ends, plane strain): the new model = von Kármán.

    Setup as tests/test_structure.py::test_von_karman_backbone_plate_strip_immovable_edges: a 1 × ½ (in
    L = 0.5 m) rectangle on 16 × 4 cells, the shape sin(πx/L), u = v = 0 at the ends, v = 0 on the sides.
    When stretching dominates, the nonlinear-curvature energy (∝ D w'²w''², relative size D/(A L²) ≈ 3e-6)
    and the in-plane inertia (T_NL/T ≈ (W/L)² ≈ 1e-5) are negligible, so the backbone must equal the
    existing von Kármán condensation's (P2 in-plane space there, Argyris here).  Tolerance: the required
    1 % at W/h ≤ 2 (measured ≤ 0.1 %), and 0.5 % against the exact elliptic Duffing backbone (the existing
    test's bound: P2/Argyris in-plane resolution of u ~ sin 2πx/L on 16 cells).
    """
    L, b = 0.5, 0.25
    plate = Plate(thickness=1.0e-3, youngs_modulus=3.0e9, poisson=0.3, density=1190.0, condensation="exact",
                  in_plane_modes=None)
    mesh = MeshTri.init_tensor(np.linspace(0, 1, 17), np.linspace(0, b / L, 5))
    wb = argyris_basis(mesh)
    shape = wb.project(lambda x: np.sin(np.pi * x[0]))
    K, M, _ = bending_matrices(mesh, plate.poisson)
    m1 = plate.mass_per_area * L**2 * float(shape @ (M @ shape))
    k1 = plate.bending_stiffness / L**2 * float(shape @ (K @ shape))
    psi = (shape / np.sqrt(m1))[:, None]
    omega = np.array([np.sqrt(k1 / m1)])
    mid = (probe_matrices(wb, np.array([[0.5], [0.25 * b / L]]))[0] @ psi)[0]
    ends = mesh.facets_satisfying(lambda x: (x[0] < 1e-9) | (x[0] > 1 - 1e-9))
    sides = mesh.facets_satisfying(lambda x: (x[1] < 1e-9) | (x[1] > b / L - 1e-9))
    fu1 = edge_dofs(wb, ends, "y", "value")
    fu2 = np.union1d(fu1, edge_dofs(wb, sides, "x", "value"))
    rom = large_deflection_rom(wb, psi, omega, plate, L, (fu1, fu2), tip=mid)

    def immovable(ub):
        return np.union1d(ub.get_dofs(ends).all(), ub.get_dofs(sides).all(["u^2"]))

    vk = cubic_to_rom(membrane_condensation(wb, psi, immovable, plate, L), omega, mid, plate.thickness, L)
    amps = np.array([0.5, 1.0, 2.0])
    ours, theirs = backbone(rom, 0, amps), backbone(vk, 0, amps)
    e = 3.0 * amps**2
    exact = np.pi * np.sqrt(1 + e) / (2 * ellipk(e / (2 * (1 + e))))
    log.info("WK strip: ours %s  vK %s  exact %s", ours, theirs, exact)
    assert np.all(np.abs(ours / theirs - 1) < 0.01)
    assert np.all(np.abs(ours / exact - 1) < 5e-3)


def test_rom_potential_is_the_taylor_expansion_of_the_shell_energy(delta12):
    """V₄, V₆ are the exact q⁴, q⁶ coefficients of the shell energy Π(u₂(q), Φq) along random rays.

    Π(t) − ½t²qᵀΩ²q = t⁴V₄ + t⁶V₆ + O(t⁸) is fitted on t = 0.1 … 0.4 (tip 0.005–0.02 c) with t⁸, t¹⁰ terms;
    the fit's own error is ~1e-7 relative (measured 1e-8 … 1e-9).  Tolerance 1e-5 on V₄ and 1e-4 on V₆.
    """
    modes, rom, _, shell = delta12
    c = modes.planform.root_chord
    rng = np.random.default_rng(1)
    ts = np.array([0.1, 0.2, 0.3, 0.4])
    for _ in range(2):
        d = rng.normal(size=rom.n_modes) / np.sqrt(np.arange(1, rom.n_modes + 1))
        d *= 0.05 * c / abs(rom.tip @ d)
        E = []
        for t in ts:
            q = t * d
            m2 = np.prod(q[monomials(rom.n_modes, 2)], axis=1)
            u = rom.inplane @ m2
            x = np.concatenate([u[0], u[1], modes.vectors @ q / c])
            E.append(shell.energy(x) - 0.5 * np.sum(rom.omega**2 * q**2))
        coef = np.linalg.solve(np.vstack([ts**4, ts**6, ts**8, ts**10]).T, np.array(E))
        v4 = rom.quartic @ np.prod(d[monomials(rom.n_modes, 4)], axis=1)
        v6 = rom.sextic @ np.prod(d[monomials(rom.n_modes, 6)], axis=1)
        assert abs(coef[0] / v4 - 1) < 1e-5
        assert abs(coef[1] / v6 - 1) < 1e-4


def _delta_static_check(modes, rom, vk, shell, tol_fe):
    """ROM, exact w = Φq reduction and von Kármán vs the full FE under uniform pressure, tip to 0.2 c."""
    c = modes.planform.root_chord
    ns = shell.n_scalar
    f = shell.pressure_load(1.0)
    Q = modes.vectors.T @ f[2 * ns:] / c  # ∫ p ψ_k dA per Pa
    lin = rom.tip @ (Q / rom.omega**2)
    tips = np.array([0.05, 0.1, 0.15, 0.2])
    ps = tips * c / lin * np.array([1.0, 1.02, 1.05, 1.09])  # the plate stiffens ~7 % by 0.2 c
    xs = shell.solve(f, ps)
    tipP = probe_matrices(modes.basis, np.array([[1.0], [1.0]]))[0]
    w_fe = np.array([(tipP @ x[2 * ns:])[0] * c for x in xs])
    w_rom = static_response(rom, Q, ps) @ rom.tip
    w_vk = static_response(vk, Q, ps) @ vk.tip
    gal = galerkin_static(shell, modes.vectors, Q, ps)
    w_gal = np.array([rom.tip @ q for _, q in gal])
    # the polynomial's error on the force itself: at an exact equilibrium of w = Φq, F_exact = λQ − Ω²q
    ferr = []
    for p, (_, q) in zip(ps, gal):
        f_ex = p * Q - rom.omega**2 * q
        ferr.append(np.linalg.norm(rom.force(q) - f_ex) / np.linalg.norm(f_ex))
    log.info("nonlinear-force error of the polynomial on the exact path: %s", np.array(ferr))
    assert max(ferr) < 0.01
    for p, a, b, g, v in zip(ps, w_fe, w_rom, w_gal, w_vk):
        log.info("p %.2f Pa: FE tip %.4f c; ROM %+.3f %%, exact w=Φq %+.3f %%, ROM vs exact w=Φq %+.4f %%, "
                 "vK %+.3f %%, linear %+.3f %%", p, a / c, 100 * (b / a - 1), 100 * (g / a - 1), 100 * (b / g - 1),
                 100 * (v / a - 1), 100 * (p * lin / a - 1))
    assert w_fe[-1] > 0.19 * c
    assert np.all(np.abs(w_rom / w_fe - 1) < tol_fe)
    assert np.all(np.abs(w_rom / w_gal - 1) < 1e-3)
    return w_fe, w_rom, w_gal, w_vk


def test_delta_plate_rom_vs_full_nonlinear_fe_coarse(delta12):
    """Delta plate (12-division mesh, partial root clamp, default material), dead uniform pressure.

    The full geometrically nonlinear FE solve (all 3 × 1359 Argyris DOFs of the shell, no reduction) is
    the reference; tip deflection at 0.05, 0.1, 0.15, 0.2 c.  Measured: ROM −0.04, −0.18, −0.54, −1.16 %;
    von Kármán −0.08, −0.38, −1.00, −1.95 %; linear +1.4 … +7.1 %.  The ROM reproduces the exact
    (unexpanded) reduction w = Φq to 0.016 % at 0.2 c (its truncation error — "the fit's error"; the quartic
    alone: 0.26 %), so the remaining −1.2 % is the 10-mode restriction of w itself (15 modes: −0.38 %).
    On the force itself the polynomial's error ‖F_ROM − F_exact‖/‖F_exact‖ along the exact path is
    7e-6, 1.3e-4, 8.4e-4, 3.3e-3 at the four loads (F_exact = λQ − Ω²q at the exact equilibria).
    Tolerances: the required 2 %; 0.1 % for ROM vs exact reduction (six times the measured 0.016 %);
    1 % on the force error.
    """
    modes, rom, vk, shell = delta12
    _delta_static_check(modes, rom, vk, shell, 0.02)


@pytest.mark.slow
def test_delta_plate_rom_vs_full_nonlinear_fe_default_mesh():
    """As the coarse test, on the default 30-division mesh (12 886 free shell DOFs; 1.5–3 min).

    Measured at 0.05/0.1/0.15/0.2 c: ROM −0.02, −0.23, −0.82, −1.78 %; ROM vs the exact w = Φq reduction
    +0.016 % at 0.2 c (force error 4.8e-3); so −1.80 % is the 10-mode restriction (15 modes −0.49 %,
    20 modes −0.11 %).  The existing von Kármán ROM is +0.61 %: the von Kármán full FE is +2.67 % more
    flexible than the exact one (large rotations stiffen) and its 10-mode ROM −2.0 % stiffer than its own
    FE — two errors that cancel here.  Tolerance: the required 2 %.
    """
    modes = plate_modes(Planform(), Plate())
    rom = large_deflection_model(modes)
    _delta_static_check(modes, rom, von_karman_model(modes), delta_plate_shell(modes), 0.02)


def test_rom_consistency(delta12):
    """F = ∇V (finite differences), J = ∂F/∂q, ΔM symmetric and I + ΔM positive definite, and the
    inertia force equals the Euler–Lagrange expression of the kinetic energy.

    Central differences with steps of 1e-5 relative: truncation ~1e-10, round-off ~1e-9 of the
    magnitudes; tolerance 1e-6.  The Euler–Lagrange check differentiates ∂T/∂q̇ along a quadratic path
    q(t) = a + b t + c t² (velocities on mode 1's time scale, 0.036 s) by central differences in t, step
    1e-5 s: truncation (Δt/T)² ≈ 1e-7; tolerance 1e-6.
    """
    modes, rom, vk, _ = delta12
    rng = np.random.default_rng(2)
    n = rom.n_modes
    q = rng.normal(size=(3, n))
    q *= (0.15 * modes.planform.root_chord / np.abs(q @ rom.tip))[:, None]
    for model in (rom, vk):
        F, J = model.force(q), model.jacobian(q)
        assert F.shape == (3, n) and J.shape == (3, n, n)
        assert np.allclose(model.force(q[0]), F[0]) and np.allclose(model.potential(q)[0], model.potential(q[0]))
        for i in range(3):
            h = 1e-5 * np.linalg.norm(q[i])
            g = np.array([(model.potential(q[i] + h * e) - model.potential(q[i] - h * e)) / (2 * h) for e in np.eye(n)])
            assert np.linalg.norm(g - F[i]) < 1e-6 * np.linalg.norm(F[i])
            Jfd = np.array([(model.force(q[i] + h * e) - model.force(q[i] - h * e)) / (2 * h) for e in np.eye(n)]).T
            assert np.linalg.norm(Jfd - J[i]) < 1e-6 * np.linalg.norm(J[i])
            assert np.abs(J[i] - J[i].T).max() < 1e-9 * np.abs(J[i]).max()
    # mass
    Mq = rom.mass(q)
    assert Mq.shape == (3, n, n)
    assert np.abs(Mq - np.swapaxes(Mq, 1, 2)).max() < 1e-14 * np.abs(Mq).max()
    assert np.all(np.linalg.eigvalsh(np.eye(n) + Mq) > 1.0 - 1e-12)  # ΔM is PSD
    assert np.abs(Mq).max() > 1e-3  # and not trivial at 0.15 c
    # kinetic energy and inertia force
    s = np.linalg.norm(q[0])  # velocities on the time scale of mode 1, 1/ω ≈ 0.036 s
    a, b, cc = q[0], rng.normal(size=n) * 30.0 * s / np.sqrt(n), rng.normal(size=n) * 900.0 * s / np.sqrt(n)

    def path(t):
        return a + b * t + cc * t * t, b + 2 * cc * t, 2 * cc

    qq, qd, qdd = path(0.0)
    assert abs(rom.kinetic(qq, qd) - 0.5 * qd @ rom.mass(qq) @ qd) < 1e-12 * abs(rom.kinetic(qq, qd))

    def dT_dqdot(t):
        x, v, _ = path(t)
        return rom.mass(x) @ v

    def dT_dq(x, v):
        h = 1e-6 * np.linalg.norm(x)
        return np.array([(rom.kinetic(x + h * e, v) - rom.kinetic(x - h * e, v)) / (2 * h) for e in np.eye(n)])

    dt = 1e-5
    el = (dT_dqdot(dt) - dT_dqdot(-dt)) / (2 * dt) - dT_dq(qq, qd)
    fi = rom.inertia_force(qq, qd, qdd)
    assert np.linalg.norm(el - fi) < 1e-6 * np.linalg.norm(fi)
    # vectorised over leading dimensions
    assert rom.inertia_force(q, q, q).shape == (3, n) and rom.kinetic(q, q).shape == (3,)
    # restriction to modes 1-3 equals the model built on modes 1-3 (round-off)
    r3, b3 = rom.restrict([0, 1, 2]), large_deflection_model(modes, n_modes=3)
    assert np.allclose(r3.quartic, b3.quartic, rtol=1e-9, atol=1e-9 * np.abs(b3.quartic).max())
    assert np.allclose(r3.sextic, b3.sextic, rtol=1e-8, atol=1e-8 * np.abs(b3.sextic).max())
    assert np.allclose(r3.mass(q[:, :3]), b3.mass(q[:, :3]), rtol=1e-9, atol=1e-12)


def test_default_delta_plate_build_time_and_backbones():
    """The default delta plate (30 divisions, 10 modes): ROM build time and the backbones of modes 1–3.

    Build: measured 8–10 s on this idle 2-core machine, up to 21 s under other load (the first call
    in a fresh environment also compiles one numba kernel, ~3 s); the required budget is about a minute, asserted with 2× margin for
    a loaded machine.  Backbones ω_NL/ω_L at 1, 5, 10, 20, 50 h (single-mode reductions, exact periodic
    orbit): mode 1 1.00004 … 1.104 (von Kármán 1.0996), mode 2 … 4.19 (vK 4.53), mode 3 … 6.36 (vK 7.00).
    Asserted: hardening of all three and agreement with von Kármán within 1 % at A ≤ 5 h, where the
    large-rotation terms are O((w/c)²) ≈ 4e-4 and the two models differ only in their in-plane spaces
    (Argyris vs P2).
    """
    modes = plate_modes(Planform(), Plate())
    t0 = time.perf_counter()
    rom = large_deflection_model(modes)
    seconds = time.perf_counter() - t0
    log.info("default ROM build %.1f s", seconds)
    assert seconds < 120.0
    assert rom.n_modes == 10 and rom.gram4.shape == (55, 55) and rom.gram6.shape == (220, 220)
    tab = backbone_table(modes, model=rom)
    log.info("backbones: %s", tab)
    ld, vk = tab["large_deflection"], tab["von_karman"]
    assert np.all(np.diff(ld, axis=1) > 0) and np.all(np.diff(vk, axis=1) > 0)
    assert np.all(np.abs(ld[:, :2] / vk[:, :2] - 1) < 0.01)
