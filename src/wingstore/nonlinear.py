"""Nonlinear forces: the store freeplay and the von Kármán plate force, as objects.

One object owns each force law's parameters (stiffness, gap law, spring vector,
von Kármán factor), batched over cases (arrays (..., n_dof)); the law itself is
written once, compiled, in ``wingstore.forcelaws``, and both these objects and the
time-marching engine call it — so the march, harmonic balance and any static or
describing-function analysis use the same physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numba import vectorize

from .forcelaws import (PlateLaw, force_work, freeplay_force, freeplay_slope, jacobian_work, nonlinear_force_rows,
                        nonlinear_jacobian_row, plate_energies, plate_jacobians, plate_law)
from .structure.vonkarman import CubicPlateForce

__all__ = ["FreeplayLaw", "NonlinearForces", "PlateNonlinearity", "plate_nonlinearity", "truncate_cubic",
           "forces_of"]

#: the compiled freeplay law and its slope as NumPy ufuncs (the same definitions as the engine's)
_freeplay_ufunc = vectorize(cache=True)(freeplay_force.py_func)
_freeplay_slope_ufunc = vectorize(cache=True)(freeplay_slope.py_func)


@dataclass(frozen=True, kw_only=True)
class FreeplayLaw:
    """Aft-attachment spring with a freeplay gap δ (``docs/model.md``, freeplay).

    ``continuous`` (default): f = k (x - δ sign x) for |x| > δ, 0 inside; its rest
    points are x = ±δ, i.e. β = ±δ/e2 on a rigid wing.  ``literal``: eq 20 read
    literally, f = k x for |x| ≥ δ, 0 inside (a force jump of k δ at the gap edge).
    """

    stiffness: float  #: k_s [N/m]
    law: str = "continuous"

    @property
    def literal(self) -> bool:
        """Whether the law is the paper's literal eq 20 (spring switched) rather than the continuous one."""
        return self.law == "literal"

    def force(self, x: np.ndarray, gap: np.ndarray | float) -> np.ndarray:
        """Spring force f(x_s) [N] for relative deflection x [m] and gap δ [m]."""
        return _freeplay_ufunc(np.asarray(x, float), np.asarray(gap, float), float(self.stiffness), self.literal)

    def slope(self, x: np.ndarray, gap: np.ndarray | float) -> np.ndarray:
        """df/dx [N/m] (the kink taken one-sided: 0 at |x| = δ)."""
        return _freeplay_slope_ufunc(np.asarray(x, float), np.asarray(gap, float), float(self.stiffness))

    def energy(self, x: np.ndarray, gap: np.ndarray | float) -> np.ndarray:
        """Potential ∫f dx [J] (continuous law)."""
        e = np.maximum(np.abs(x) - gap, 0.0)
        return 0.5 * self.stiffness * e * e

    def describing_function(self, amplitude: np.ndarray, gap: float) -> np.ndarray:
        """Equivalent stiffness N(A)/k of the continuous law for x = A sin ωt."""
        a = np.asarray(amplitude, float)
        r = np.clip(gap / np.maximum(a, 1e-300), 0.0, 1.0)
        return 1.0 - (2.0 / np.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r))


def truncate_cubic(cubic: CubicPlateForce, rel_tol: float = 1e-6) -> CubicPlateForce:
    """Drop factor components whose energy share is below ``rel_tol``.

    The condensed H = Pᵀ P has rapidly decaying eigenvalues; keeping those above
    rel_tol × the largest changes F_N by < ~√rel_tol relative and cuts the
    per-step cost of the force by the same ratio as the rank.
    """
    P = cubic.factor
    norms = np.einsum("mij,mij->m", P, P)
    keep = norms >= rel_tol * norms.max()
    f = P[keep].copy()
    f.setflags(write=False)
    return CubicPlateForce(factor=f, condensation=cubic.condensation, in_plane_modes=cubic.in_plane_modes,
                           inplane_basis=cubic.inplane_basis)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlateNonlinearity:
    """The plate's nonlinearity as the march uses it: the compiled law (``wingstore.forcelaws.PlateLaw``, already
    truncated) and its energies.  ``theory``: ``"von-karman"`` or ``"large-deflection"``."""

    law: PlateLaw
    theory: str

    @property
    def n_modes(self) -> int:
        """Number of plate modes the law acts on."""
        return self.law.N

    def energy(self, q) -> np.ndarray:
        """Nonlinear potential V(q) [J] (½ Σ λ s² + ½ Σ μ t²); q (..., N)."""
        return plate_energies(self.law, q)[0]

    def kinetic(self, q, qdot) -> np.ndarray:
        """Kinetic energy of the slaved in-plane motion T_NL = 2 Σ_m (q̇ᵀ S_m q)² [J]."""
        return plate_energies(self.law, q, qdot)[1]

    def mass(self, q) -> np.ndarray:
        """The configuration-dependent modal mass ΔM(q) = 4 Σ_m (S_m q)(S_m q)ᵀ; (..., N, N)."""
        return -plate_jacobians(self.law, q)[2]


def plate_nonlinearity(plate, tol: float = 1e-4, sextic_modes: int = 4) -> PlateNonlinearity:
    """The march's law of a plate model, its small components dropped.

    ``plate`` is a :class:`~wingstore.structure.vonkarman.CubicPlateForce` (its factor components below ``tol``
    of the largest energy share are dropped, :func:`truncate_cubic`) or a
    :class:`~wingstore.structure.large_deflection.LargeDeflectionROM`: its quartic Gram matrix is split into
    eigencomponents (those with |λ| below ``tol`` of the largest dropped), its sextic kept among the first
    ``sextic_modes`` plate modes (the sextic changes the static tip deflection by 0.3 % at 0.2 c, almost all of
    it through the lowest modes), and its mass factor components below ``tol`` of the largest dropped.
    """
    if isinstance(plate, CubicPlateForce):
        return PlateNonlinearity(law=truncate_cubic(plate, tol).layout, theory="von-karman")
    return PlateNonlinearity(law=plate.plate_law(tol, sextic_modes), theory="large-deflection")


@dataclass(frozen=True, kw_only=True, eq=False)
class NonlinearForces:
    """f_NL on ξ = [q, β_1 … β_S] for a batch of cases: the plate's nonlinear force − Σ_s a_s f_s(a_sᵀξ).

    ``freeplays`` holds each store's freeplay law and ``spring_vectors`` (S, n_dof) their a_s (x_s = a_sᵀξ, eq 20),
    both empty for the wing alone; ``plate`` None switches the plate nonlinearity off.  The large-deflection
    plate's inertia makes the force depend on the velocities and accelerations too (zero when not given).
    """

    n_modes: int
    n_dof: int
    plate: PlateNonlinearity | None
    freeplays: tuple = ()  #: FreeplayLaw of each store
    spring_vectors: np.ndarray | None = None  #: (S, n_dof)

    @cached_property
    def law(self) -> PlateLaw:
        """The compiled plate law (an empty one without the plate's nonlinearity)."""
        return self.plate.law if self.plate is not None else plate_law(self.n_modes)

    @property
    def n_stores(self) -> int:
        """Number of stores (freeplay springs)."""
        return len(self.freeplays)

    def _one(self, what: str):
        if self.n_stores > 1:
            from .config import ConfigError

            raise ConfigError(f"store: this analysis carries one store's freeplay spring ({what}); the model has "
                              f"{self.n_stores} stores (the time march, flutter and modes take several)")
        return self.n_stores == 1

    @property
    def freeplay(self) -> FreeplayLaw | None:
        """The freeplay law of the one store (``None`` without a store; several stores: a ConfigError)."""
        return self.freeplays[0] if self._one("its law") else None

    @property
    def spring_vector(self) -> np.ndarray | None:
        """a of the one store (``None`` without a store; several stores: a ConfigError)."""
        return self.spring_vectors[0] if self._one("its spring vector") else None

    @property
    def stiffnesses(self) -> np.ndarray:
        """(S,) the stores' spring stiffnesses [N/m]."""
        return np.array([float(f.stiffness) for f in self.freeplays])

    @property
    def literals(self) -> np.ndarray:
        """(S,) whether each store's law is eq 20 read literally."""
        return np.array([f.literal for f in self.freeplays], dtype=np.bool_)

    @property
    def stiffness(self) -> float:
        """Stiffness of the (one) store's freeplay spring [N/m] (0 without a store)."""
        return float(self.freeplay.stiffness) if self.freeplay is not None else 0.0

    def _rows(self, xi, gap, spring_vector, velocity, acceleration):
        """Writable C-contiguous copies (the types the engine's kernel uses, so the law compiles once)."""
        xi = np.asarray(xi, float)
        k = int(np.prod(xi.shape[:-1], dtype=np.int64))
        S = max(self.n_stores, 1)
        rows = np.array(xi.reshape(k, self.n_dof), order="C")
        a = self.spring_vectors if spring_vector is None else np.asarray(spring_vector, float)
        a = np.zeros((S, self.n_dof)) if a is None or a.size == 0 else a
        if spring_vector is not None and self.n_stores <= 1 and a.shape[-2:] != (1, self.n_dof):
            a = a[..., None, :]  # one store: (..., n_dof) is its vector
        A = np.array(np.broadcast_to(a, xi.shape[:-1] + (S, self.n_dof)).reshape(k, S, self.n_dof), order="C")
        g = np.asarray(gap, float)
        if self.n_stores <= 1 and g.shape[-1:] != (1,):
            g = g[..., None]
        gaps = np.array(np.broadcast_to(g, xi.shape[:-1] + (S,)).reshape(k, S), order="C")
        vd = [np.zeros_like(rows) if v is None else np.array(np.broadcast_to(np.asarray(v, float), xi.shape)
                                                               .reshape(k, self.n_dof), order="C")
              for v in (velocity, acceleration)]
        return xi, rows, A, gaps, vd[0], vd[1]

    def _springs(self):
        S = max(self.n_stores, 1)
        k = np.zeros(S) if not self.n_stores else self.stiffnesses
        lit = np.zeros(S, dtype=np.bool_) if not self.n_stores else self.literals
        return k, lit

    def __call__(self, xi: np.ndarray, gap, spring_vector: np.ndarray | None = None, velocity=None,
                 acceleration=None) -> np.ndarray:
        """xi (..., n_dof), gap (...) or, per store, (..., S) [m] -> generalised force (..., n_dof).

        ``spring_vector`` (..., S, n_dof) — (..., n_dof) with one store — overrides the a_s per case (a batch
        of store locations); ``velocity`` and ``acceleration`` (..., n_dof) enter the large-deflection
        plate's inertia only.
        """
        xi, rows, A, gaps, vel, acc = self._rows(xi, gap, spring_vector, velocity, acceleration)
        out = np.empty_like(rows)
        k_s, lit = self._springs()
        nonlinear_force_rows(rows, vel, acc, A, gaps, self.law, k_s, lit, self.plate is not None,
                             self.n_stores > 0, out, force_work(self.law, rows.shape[0]))
        return out.reshape(xi.shape)

    def jacobian(self, xi: np.ndarray, gap, spring_vector: np.ndarray | None = None, velocity=None,
                 acceleration=None, *, all_three: bool = False):
        """∂f_NL/∂ξ, (..., n_dof, n_dof) (the freeplay kink taken as one-sided); with ``all_three`` also the
        derivatives with respect to the velocities and the accelerations."""
        xi, rows, A, gaps, vel, acc = self._rows(xi, gap, spring_vector, velocity, acceleration)
        nd = self.n_dof
        J = np.empty((3, rows.shape[0], nd, nd))
        work = jacobian_work(self.law)
        k_s, _ = self._springs()
        for k in range(rows.shape[0]):
            nonlinear_jacobian_row(rows[k], vel[k], acc[k], A[k], gaps[k], self.law, k_s,
                                   self.plate is not None, self.n_stores > 0, J[0, k], J[1, k], J[2, k], work)
        J = J.reshape((3,) + xi.shape + (nd,))
        return (J[0], J[1], J[2]) if all_three else J[0]


def forces_of(model, plate_nonlinearity: bool = True, plate_law_tol: float | None = None, *,
              cubic_tol: float | None = None) -> NonlinearForces:
    """The nonlinear forces of an :class:`~wingstore.model.AeroelasticModel`: each store's freeplay law (its own
    ``freeplay_law``, else ``[freeplay] law``) and its plate nonlinearity (``plate_nonlinearity``; von Kármán or
    large-deflection, as the model's ``[plate] theory`` says), small components dropped at ``plate_law_tol``
    (default :attr:`~wingstore.config.Integrator.plate_law_tol`'s; ``cubic_tol`` is its deprecated name)."""
    from .config.compat import plate_law_tolerance

    tol = plate_law_tolerance(plate_law_tol, cubic_tol, "forces_of")
    st = model.structure
    fp = model.config.freeplay
    return NonlinearForces(
        n_modes=model.wing.n_modes,
        n_dof=model.n_dof,
        plate=_plate_of(model, tol) if plate_nonlinearity else None,
        freeplays=tuple(FreeplayLaw(stiffness=s.spring, law=s.law(fp.law)) for s in st.stores),
        spring_vectors=st.spring_vectors if st.has_store else None,
    )


def _plate_of(model, tol: float) -> PlateNonlinearity:
    return _plate_cached(model.plate_model, tol)


@lru_cache(maxsize=16)
def _plate_cached(plate, tol: float) -> PlateNonlinearity:
    """Memoised on the plate model object (frozen, hashed by identity) and the tolerance."""
    return plate_nonlinearity(plate, tol)
