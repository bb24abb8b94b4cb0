"""Independent references for the general-planform tests (written for them; no wingstore numerics).

``ritz_cantilever``
    Rayleigh–Ritz solution of the Kirchhoff plate clamped along its whole root y = 0, on a
    straight-edged planform (rectangle or swept trapezoid), with global polynomials in the
    physical coordinates: w = (y/b)² P_i(ξ) P_j(η), P Legendre, ξ and η the bounding box
    mapped to [-1, 1].  The factor (y/b)² makes every function clamped at the root; the
    other edges are free (natural conditions).  The energy integrals are Gauss–Legendre on
    the planform mapped to the unit square (exact for these polynomials once the order is
    high enough).  Thickness may vary linearly in y: D ∝ h³, ρh ∝ h.

``ring_vlm_lift_slope``
    Steady vortex-ring lattice (Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed. 2001,
    §12.3): trapezoidal panels following the true (swept, tapered) edges, each ring's
    leading segment on its panel's quarter chord, collocation at the three-quarter chord
    mid-panel, the trailing-edge rings' wake carried to x = +∞ (a long last segment),
    straight-segment Biot–Savart in 3-D, the root plane y = 0 a mirror, cosine spacing
    in span.  Nothing is shared with ``wingstore.aero.lattice``: other panels, other
    vortex elements, other kernel.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numpy.polynomial import legendre as leg


def _legendre_table(t: np.ndarray, p: int):
    """P_k, P_k', P_k'' (k = 0..p) at t; each (p+1, len(t))."""
    out = []
    for der in range(3):
        rows = []
        for k in range(p + 1):
            cfs = np.zeros(k + 1)
            cfs[k] = 1.0
            rows.append(leg.legval(t, leg.legder(cfs, der) if der else cfs))
        out.append(np.array(rows))
    return out


def ritz_cantilever(root_chord: float, tip_chord: float, semi_span: float, sweep_deg: float, poisson: float,
                    degree: int = 12, thickness_ratio: float = 1.0, n_eig: int = 6) -> np.ndarray:
    """λ_k = ω_k b² √(ρh_root/D_root) of the root-clamped plate; the lowest ``n_eig``."""
    c, ct, b = root_chord, tip_chord, semi_span
    xt = b * np.tan(np.radians(sweep_deg))
    xmin, xmax = min(0.0, xt), max(c, xt + ct)
    ng = degree + 10
    g, wg = leg.leggauss(ng)
    u, wu = 0.5 * (g + 1), 0.5 * wg  # chord fraction in [0, 1]
    eta01, we = 0.5 * (g + 1), 0.5 * wg  # y / b in [0, 1]
    Y = b * eta01[None, :] * np.ones((ng, 1))  # (nu, ne)
    chord = c + (ct - c) * eta01
    X = xt * eta01[None, :] + u[:, None] * chord[None, :]
    W = (wu[:, None] * we[None, :]) * chord[None, :] * b  # dA
    r = 1.0 + (thickness_ratio - 1.0) * Y / b
    xi = 2 * (X - xmin) / (xmax - xmin) - 1
    dxi = 2 / (xmax - xmin)
    et = 2 * Y / b - 1
    p = degree
    Px, dPx, ddPx = (a.reshape(p + 1, -1) for a in _legendre_table(xi.ravel(), p))
    Py, dPy, ddPy = (a.reshape(p + 1, -1) for a in _legendre_table(et.ravel(), p))
    y = Y.ravel()
    s = (y / b) ** 2
    gy = s * Py
    gy1 = (2 * y / b**2) * Py + s * dPy * (2 / b)
    gy2 = (2 / b**2) * Py + 2 * (2 * y / b**2) * dPy * (2 / b) + s * ddPy * (4 / b**2)
    f = (Px[:, None] * gy[None, :]).reshape(-1, y.size)
    fxx = (ddPx[:, None] * dxi**2 * gy[None, :]).reshape(-1, y.size)
    fyy = (Px[:, None] * gy2[None, :]).reshape(-1, y.size)
    fxy = (dPx[:, None] * dxi * gy1[None, :]).reshape(-1, y.size)
    wD = (W.ravel() * r.ravel() ** 3)
    wm = W.ravel() * r.ravel()
    nu = poisson
    K = ((fxx + fyy) * wD) @ (fxx + fyy).T - (1 - nu) * (
        (fxx * wD) @ fyy.T + (fyy * wD) @ fxx.T - 2 * (fxy * wD) @ fxy.T)
    M = (f * wm) @ f.T
    # orthonormal basis of the mass metric (drops the numerically dependent combinations)
    mu, V = np.linalg.eigh(M)
    keep = mu > mu.max() * 1e-13
    T = V[:, keep] / np.sqrt(mu[keep])
    lam = sla.eigvalsh(T.T @ K @ T)[:n_eig]
    return np.sqrt(lam) * b**2


def _segment_velocity(P, A, B, core: float = 1e-10):
    """Velocity at points P (n, 3) of unit-strength straight segments A -> B (m, 3): (n, m, 3)."""
    r1 = P[:, None, :] - A[None, :, :]
    r2 = P[:, None, :] - B[None, :, :]
    r0 = B - A
    cr = np.cross(r1, r2)
    cr2 = np.einsum("nmk,nmk->nm", cr, cr)
    n1 = np.linalg.norm(r1, axis=-1)
    n2 = np.linalg.norm(r2, axis=-1)
    dot = np.einsum("mk,nmk->nm", r0, r1 / np.maximum(n1, core)[..., None] - r2 / np.maximum(n2, core)[..., None])
    k = np.where(cr2 > core**2, dot / (4 * np.pi * np.maximum(cr2, core**2)), 0.0)
    return k[..., None] * cr


def ring_vlm_lift_slope(root_chord: float, tip_chord: float, semi_span: float, sweep_deg: float,
                        n_chord: int, n_span: int, wake_length: float = 1e4) -> tuple[float, np.ndarray, np.ndarray]:
    """Lift slope C_Lα [1/rad] of the full wing on its area, and the span loading (y, c c_l / (c̄ C_L)).

    ``n_chord`` × ``n_span`` panels on the half wing, uniform in chord, cosine in span.
    """
    c, ct, b = root_chord, tip_chord, semi_span
    xt = b * np.tan(np.radians(sweep_deg))
    th = np.linspace(0, np.pi / 2, n_span + 1)
    ys = b * np.sin(th)  # cosine spacing clustered at the tip
    yc = b * np.sin(0.5 * (th[1:] + th[:-1]))  # collocation at the mid-angle stations

    def xle(y):
        return xt * y / b

    def ch(y):
        return c + (ct - c) * y / b

    def grid(u, y):  # point at chord fraction u, span y
        return np.stack([xle(y) + u * ch(y), y, np.zeros_like(y)], -1)

    uf = np.linspace(0, 1, n_chord + 1)
    # ring corners: chordwise positions shifted by a quarter panel; the last ring's aft edge goes to "infinity"
    ur = uf + 0.25 / n_chord
    rings, colloc, normals_area = [], [], []
    for j in range(n_span):
        ya, yb = ys[j], ys[j + 1]
        for i in range(n_chord):
            a1, a2 = grid(ur[i], np.array(ya)), grid(ur[i], np.array(yb))
            if i == n_chord - 1:  # wake: trailing legs far downstream (steady)
                b1 = a1 + np.array([wake_length, 0, 0])
                b2 = a2 + np.array([wake_length, 0, 0])
            else:
                b1, b2 = grid(ur[i + 1], np.array(ya)), grid(ur[i + 1], np.array(yb))
            rings.append((a1, a2, b2, b1))
            um = uf[i] + 0.75 / n_chord
            colloc.append(grid(np.array(um), np.array(yc[j])))
    rings = np.array(rings)  # (n, 4, 3): corners in order a1 -> a2 -> b2 -> b1 (circulation sense)
    C = np.array(colloc)
    n = len(rings)
    Amat = np.zeros((n, n))
    for mirror in (1.0, -1.0):
        R = rings.copy()
        R[..., 1] *= mirror
        for k in range(4):
            A_ = R[:, k]
            B_ = R[:, (k + 1) % 4]
            if mirror < 0:  # the mirrored ring runs the other way round
                A_, B_ = B_, A_
            Amat += _segment_velocity(C, A_, B_)[..., 2]
    alpha = 1.0
    G = np.linalg.solve(Amat, -alpha * np.ones(n))  # flow (cos α, 0, sin α) linearised: w_induced = -α
    G = G.reshape(n_span, n_chord)
    # lift per span strip: ρU Γ across each bound segment = ρ U (G_i - G_{i-1}) Δy (the front ring's bound is G_0)
    dy = np.diff(ys)
    strip_gamma = G[:, -1]  # sum of the bound-segment jumps along the chord = the last ring's circulation
    lift = 2 * (strip_gamma * dy).sum()  # full wing, per ρU (U = 1)
    S = 2 * 0.5 * (c + ct) * b
    cla = 2 * lift / S  # C_L = L / (½ ρ U² S) with α = 1
    ym = 0.5 * (ys[1:] + ys[:-1])
    cbar = S / (2 * b)
    return cla, ym, 2 * strip_gamma / (cbar * cla)
