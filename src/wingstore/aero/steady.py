"""Steady and indicial responses of the lattice: lift slope and Wagner's problem."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .lattice import VortexLattice

__all__ = ["steady_lift_slope", "indicial_lift"]


def _lift(lat: VortexLattice, g_new: np.ndarray, g_old: np.ndarray) -> float:
    """Total lift / (ρU²) at t+½ from eq 25 (Kutta–Joukowski + apparent mass)."""
    geo = lat.geometry
    nw = geo.n_wing
    kj = geo.dx * geo.width * 0.5 * (g_new[:nw] + g_old[:nw])
    am = geo.area * (lat.strip_cumsum @ (g_new[:nw] - g_old[:nw]))
    return float(kj.sum() + am.sum())


def indicial_lift(lat: VortexLattice, n_steps: int, incidence: float = 1.0, mask: np.ndarray | None = None) -> np.ndarray:
    """Lift history /(ρU²) after a step in incidence at t = 0 (Wagner's problem).

    ``mask`` (n_wing,) selects the elements whose lift is summed (default all).
    """
    geo = lat.geometry
    w = -incidence * np.ones(geo.n_wing)  # nose-up incidence: ŵ = -α
    lu = sla.lu_factor(lat.A)
    rhs = lat.input_matrix @ w
    g = np.zeros(lat.n)
    out = np.empty(n_steps)
    m = np.ones(geo.n_wing) if mask is None else mask.astype(float)
    nw = geo.n_wing
    for k in range(n_steps):
        gn = sla.lu_solve(lu, rhs - lat.B @ g)
        kj = geo.dx * geo.width * 0.5 * (gn[:nw] + g[:nw])
        am = geo.area * (lat.strip_cumsum @ (gn[:nw] - g[:nw]))
        out[k] = float(((kj + am) * m).sum())
        g = gn
    return out


def steady_lift_slope(lat: VortexLattice, area: float, march: bool = True, tol: float = 1e-10,
                      max_steps: int = 20000) -> float:
    """C_Lα [1/rad] on reference ``area``: a rigid wing at a small angle marched to
    steady state (``march=False``: the direct steady solve (A + B)γ̂ = ŵ)."""
    geo = lat.geometry
    w = -np.ones(geo.n_wing)
    if not march:
        g = np.linalg.solve(lat.A + lat.B, lat.input_matrix @ w)
        return float(2 * (geo.dx * geo.width * g[: geo.n_wing]).sum() / area)
    lu = sla.lu_factor(lat.A)
    rhs = lat.input_matrix @ w
    g = np.zeros(lat.n)
    for _ in range(max_steps):
        gn = sla.lu_solve(lu, rhs - lat.B @ g)
        done = np.abs(gn - g).max() < tol * np.abs(gn).max()
        g = gn
        if done:
            break
    return float(2 * _lift(lat, g, g) / area)
