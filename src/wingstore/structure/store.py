"""Store component-mode synthesis (eqs 7–20).

The store is a rigid body pitching (β, nose up) about its fore attachment p1,
which is articulated to the wing; the aft attachment p2 meets the wing through
the spring k_s (and the freeplay gap).  Eliminating Z1, Z2 and the Lagrange
multipliers (eqs 10–17) gives eqs 18–19 on the generalised coordinates
ξ = [q_1 … q_N, β]:

    M = diag(m_k) + M1 ψ(p1)ψ(p1)ᵀ + M2 ψ(p2)ψ(p2)ᵀ ⊕ J_β
    K = diag(m_k ω_k²) ⊕ 0  +  k_s a aᵀ,     a = [-Δψ, e2]

where x_s = aᵀξ = β e2 - Σ q_k Δψ_k is the spring's relative deflection (eq 20)
and Δψ_k = ψ_k(p2) - ψ_k(p1).  The spring term k_s a aᵀ is exactly what the
freeplay force replaces in the nonlinear model (``wingstore.nonlinear``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla

from ..config import Planform, Store
from ..geometry import store_points
from .plate import PlateModes

__all__ = ["WingStoreStructure", "wing_store_structure"]


@dataclass(frozen=True, kw_only=True, eq=False)
class WingStoreStructure:
    """Linear structural matrices on ξ = [q, β] (β absent for the wing alone).

    Shapes (n, n) with n = N + 1 with a store, N without; SI units.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    psi_p1: np.ndarray | None  #: ψ_k(p1), (N,)
    psi_p2: np.ndarray | None  #: ψ_k(p2), (N,)
    spring_vector: np.ndarray | None  #: a with x_s = aᵀ ξ, (n,)
    store: Store | None
    n_modes: int

    @property
    def has_store(self) -> bool:
        """Whether the structure includes a store."""
        return self.store is not None

    @property
    def n_dof(self) -> int:
        """Structural degrees of freedom (plate modes and the store's pitch)."""
        return self.mass.shape[0]

    def linear_spring(self) -> np.ndarray:
        """k_s a aᵀ, the linear aft-attachment spring in K."""
        if not self.has_store:
            return np.zeros_like(self.stiffness)
        return self.store.spring * np.outer(self.spring_vector, self.spring_vector)

    def natural_frequencies(self) -> tuple[np.ndarray, np.ndarray]:
        """Undamped wing/store frequencies [Hz] and mass-normalised mode shapes."""
        lam, vec = sla.eigh(self.stiffness, self.mass)
        return np.sqrt(np.maximum(lam, 0)) / (2 * np.pi), vec


@lru_cache(maxsize=256)
def _attachment_modes(modes: PlateModes, pts: tuple) -> tuple[np.ndarray, np.ndarray]:
    """ψ(p1), ψ(p2) (memoised on the modes object and the points: a study of many store masses, inertias or
    springs at one location evaluates the modes there once)."""
    psi = modes.evaluate(np.array(pts))[0]  # (2, N)
    p1, p2 = psi[0].copy(), psi[1].copy()
    for a in (p1, p2):
        a.setflags(write=False)
    return p1, p2


def wing_store_structure(modes: PlateModes, planform: Planform, store: Store | None) -> WingStoreStructure:
    """Assemble eqs 18–19 for the store at ``store.span_fraction`` (or none)."""
    n = modes.n_modes
    K_plate = np.diag(modes.omega**2)
    if store is None:
        M = np.eye(n)
        return WingStoreStructure(
            mass=M, stiffness=K_plate, psi_p1=None, psi_p2=None, spring_vector=None, store=None, n_modes=n
        )
    p1, p2 = _attachment_modes(modes, tuple(map(tuple, store_points(planform, store))))
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = np.eye(n) + store.mass_store * np.outer(p1, p1) + store.mass_aft * np.outer(p2, p2)
    M[n, n] = store.pitch_inertia
    a = np.concatenate([-(p2 - p1), [store.e2]])
    K = np.zeros((n + 1, n + 1))
    K[:n, :n] = K_plate
    K += store.spring * np.outer(a, a)
    return WingStoreStructure(mass=M, stiffness=K, psi_p1=p1, psi_p2=p2, spring_vector=a, store=store, n_modes=n)
