"""Slender-body aerodynamics of the store (eqs 27–28), in z-up axes.

With the body line z = Z1 - β(x_β - e1) (x_β aft from the nose, β nose up) and a
body closed at both ends, slender-body theory gives (``docs/model.md``, store aerodynamics; the paper's eqs 27–28
carry the signs of a downward Z):

    F_up     = -ρ I0 Z̈1 + ρ U I0 β̇ + ρ I1 β̈                     (at p1)
    M_noseup =  ρ U² I0 β - ρ U I0 Ż1 + ρ I1 Z̈1 - ρ I2 β̈          (about the pitch axis)

with I0 = ∫S, I1 = ∫S(x-e1), I2 = ∫S(x-e1)².  The acceleration terms are added
mass (symmetric), the velocity terms gyroscopic, the Munk term ρU²I0 a negative
pitch stiffness.  ``slender_body_matrices`` returns them as matrices on [Z1, β].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad

from ..config import PAPER_BODY_INTEGRALS, Store

__all__ = ["BodyIntegrals", "body_integrals", "slender_body_matrices"]


@dataclass(frozen=True, kw_only=True)
class BodyIntegrals:
    """The store's slender-body integrals (eqs 27-28) and where they came from."""

    I0: float  #: ∫S dx [m³]
    I1: float  #: ∫S(x - e1) dx [m⁴]
    I2: float  #: ∫S(x - e1)² dx [m⁵]
    source: str


def body_integrals(store: Store) -> BodyIntegrals:
    """The paper's printed integrals, or those of the stated body.

    The stated body is a paraboloidal nose R/R0 = x̄², x̄ ∈ [0, 1] over
    ``nose_length`` followed by a tube of ``tube_diameter`` and ``tube_length``.
    It gives I0 ≈ 2.8e-5 m³ against the paper's 3.045e-5 m³ (``docs/validation.md``).
    """
    bi = store.body_integrals
    if bi == "paper":
        return BodyIntegrals(I0=PAPER_BODY_INTEGRALS[0], I1=PAPER_BODY_INTEGRALS[1], I2=PAPER_BODY_INTEGRALS[2], source="paper")
    if bi == "geometric":
        R0 = 0.5 * store.tube_diameter
        Ln, Lt = store.nose_length, store.tube_length

        def area(x):
            r = R0 * (x / Ln) ** 2 if x < Ln else R0
            return np.pi * r * r

        ends = (0.0, Ln, Ln + Lt)

        def integ(p):
            return sum(quad(lambda x: area(x) * (x - store.e1) ** p, a, b)[0] for a, b in zip(ends[:-1], ends[1:]))

        return BodyIntegrals(I0=integ(0), I1=integ(1), I2=integ(2), source="geometric")
    return BodyIntegrals(I0=bi[0], I1=bi[1], I2=bi[2], source="user")


def slender_body_matrices(store: Store, rho: float, speed: float):
    """Added mass, damping and stiffness on [Z1, β] such that M ẍ + C ẋ + K x = 0
    moves the slender-body loads (F_up at p1, M_noseup) to the left-hand side.
    """
    b = body_integrals(store)
    M = rho * np.array([[b.I0, -b.I1], [-b.I1, b.I2]])
    C = rho * speed * b.I0 * np.array([[0.0, -1.0], [1.0, 0.0]])
    K = -rho * speed**2 * b.I0 * np.array([[0.0, 0.0], [0.0, 1.0]])
    return M, C, K
