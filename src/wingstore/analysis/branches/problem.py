"""The problem the branch code solves, and its adapter to the wing/store model.

:class:`BranchProblem` holds everything the harmonic balance, the continuation and the Floquet analysis need:
the linear map of one speed (``wingstore.coupling.DiscreteSystem``: L1 xⁿ⁺¹ = L0 xⁿ + S f^{n+½}), the nonlinear
force on the structural displacements ξ (a :class:`GapSpring`, a cubic plate force, or a force of the step's
velocity and acceleration) and the outputs.  :func:`wing_problem` builds it for the wing/store; it is the only
function of ``wingstore.analysis.branches`` that touches the rest of the package.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from ...coupling import DiscreteSystem, dynamic_stiffness
from ...threads import one_blas_thread as _one_blas_thread

__all__ = ["LinearSystem", "GapSpring", "BranchProblem", "wing_problem", "one_blas_thread", "GROWTH_TOL",
           "dynamic_stiffness", "free_dofs"]

GROWTH_TOL = 0.05  #: 1/s, the flutter criterion of ``wingstore.analysis.flutter`` (docs/conventions.md)


def one_blas_thread(fun):
    """Decorator: run ``fun`` with BLAS held to one thread (``wingstore.threads``; the matrices here are small,
    and a threaded BLAS call next to numba's thread pool ran 10–50× slower: a 343² solve 69 ms instead of
    1.9 ms, a 961² eigenproblem 9 s instead of 0.75 s)."""
    return _one_blas_thread()(fun)  # the context manager is also a decorator


#: the linear part of the map at one speed, L1 xⁿ⁺¹ = L0 xⁿ + S f^{n+½}: the package's one linear system
#: (a typical section is given by ``LinearSystem(speed=, dt=, L1=, L0=, S=)``; Φ and Γ follow)
LinearSystem = DiscreteSystem


def free_dofs(problem, D0: np.ndarray) -> np.ndarray:
    """Indices of the displacements that nothing holds: a zero row and column of the static stiffness D0 and of
    every force (each spring's k a aᵀ, the force Jacobian at a random ξ) — the pitch of a store of zero mass,
    body and spring, a free rotation whose mean is arbitrary.  The harmonic balance and the rest points pin their
    DC harmonic to 0 (where the march, started at rest, keeps them); their oscillating harmonics stay unknowns."""
    M = np.abs(np.asarray(D0))
    for sp in problem.springs:
        M = M + sp.stiffness * np.abs(np.outer(sp.vector, sp.vector))
    xi = np.random.default_rng(0).normal(size=problem.n_dof) * (problem.length / problem.dof_scale)
    M = M + np.abs(problem.jacobian(xi))
    tol = 1e-12 * max(float(M.max()), 1e-300)
    return np.flatnonzero((M.max(axis=0) <= tol) & (M.max(axis=1) <= tol))


@dataclass(frozen=True, kw_only=True, eq=False)
class GapSpring:
    """Spring with a freeplay gap (the continuous law of ``wingstore.nonlinear.FreeplayLaw``): f = -a f_s(aᵀξ)."""

    stiffness: float  #: k [N/m]
    vector: np.ndarray  #: a (n_dof,)
    gap: float  #: δ [m]; 0 makes the spring linear

    @cached_property
    def law(self):
        """The freeplay law of the package (``wingstore.nonlinear.FreeplayLaw``) with this stiffness."""
        from ...nonlinear import FreeplayLaw

        return FreeplayLaw(stiffness=self.stiffness)

    def force(self, xi: np.ndarray) -> np.ndarray:
        """f = -a f_s(aᵀξ) [N] on ξ (..., n_dof)."""
        return -self.law.force(xi @ self.vector, self.gap)[..., None] * self.vector

    def jacobian(self, xi: np.ndarray) -> np.ndarray:
        """∂f/∂ξ (..., n_dof, n_dof) (the kink taken one-sided)."""
        slope = self.law.slope(xi @ self.vector, self.gap) if self.gap > 0 else np.full(np.shape(xi)[:-1],
                                                                                         self.stiffness)
        return -np.asarray(slope)[..., None, None] * np.outer(self.vector, self.vector)


@dataclass(frozen=True, kw_only=True, eq=False)
class BranchProblem:
    """Everything the branch code needs; :func:`wing_problem` builds it for the wing/store.

    The nonlinear force on ξ is ``Σ_s springs[s].force(ξ) + cubic_force(ξ) + rate_force(ξ, ξ̇, ξ̈)``
    (at the step's midpoint displacement, midpoint velocity and acceleration, ``harmonic``'s
    docstring), ``springs`` = (``spring``,) + ``other_springs``: one freeplay spring per store, each with its
    own vector, stiffness and gap; ``cubic_force`` must be a polynomial of degree ≤ 3 in ξ, ``rate_force`` one
    of degree ≤ ``rate_degree`` in (ξ, ξ̇, ξ̈) together (their AFT evaluations are then
    exact).  ``rate_force`` needs ``velocity``, the indices of ξ̇ in the state.
    """

    n_dof: int
    state_size: int
    displacement: np.ndarray  #: indices of ξ in the state x (n_dof,)
    system_at: Callable[[float], LinearSystem]  #: U [m/s] -> LinearSystem
    spring: GapSpring | None = None
    other_springs: tuple = ()  #: GapSpring of each further store (several stores; ``spring`` is the first's)
    cubic_force: Callable | None = None  #: ξ (..., n) -> f (..., n)
    cubic_jacobian: Callable | None = None  #: ξ (..., n) -> ∂f/∂ξ (..., n, n)
    rate_force: Callable | None = None  #: (ξ, ξ̇, ξ̈) (..., n) each -> f (..., n)
    rate_jacobian: Callable | None = None  #: (ξ, ξ̇, ξ̈) -> (∂f/∂ξ, ∂f/∂ξ̇, ∂f/∂ξ̈), each (..., n, n)
    rate_degree: int = 5  #: polynomial degree of ``rate_force`` in (ξ, ξ̇, ξ̈)
    velocity: np.ndarray | None = None  #: indices of ξ̇ in the state x (n_dof,), needed with ``rate_force``
    tip: np.ndarray  #: w_tip = tip · ξ [m]
    beta_index: int | None = None  #: ξ index of the (first) store pitch [rad]
    beta_indices: tuple = ()  #: ξ index of every store's pitch (several stores; the first is ``beta_index``)
    store_names: tuple = ()  #: every store's output name (several stores: ``beta_rms_<name>_deg``, …)
    length: float  #: h [m]: amplitudes are reported over it
    dof_scale: np.ndarray  #: displacement of each DOF that moves the outputs by one length unit
    flutter_speed: float | None = None  #: the linear flutter speed of the package's flutter search [m/s]
    flutter_frequency_hz: float | None = None
    attrs: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False)
    _dts: dict = field(default_factory=dict, repr=False)

    def system(self, speed: float) -> LinearSystem:
        """The linear map at ``speed`` [m/s] (``system_at``, memoised per speed)."""
        key = float(speed)
        s = self._cache.get(key)
        if s is None:
            if len(self._cache) > 256:
                self._cache.clear()
            s = self._cache[key] = self.system_at(key)
            if len(self._dts) > 100_000:
                self._dts.clear()
            self._dts[key] = s.dt
        return s

    def time_step(self, speed: float) -> float:
        """Δt [s] of the linear map at ``speed`` [m/s]: remembered for every speed whose map was built (a branch's
        points, once their maps have left the memo of :meth:`system`, need no rebuild for it)."""
        dt = self._dts.get(float(speed))
        return self.system(speed).dt if dt is None else dt

    def __post_init__(self):
        if self.other_springs and self.spring is None:
            raise ValueError("other_springs: further springs need a first one (spring)")

    @property
    def springs(self) -> tuple:
        """Every freeplay spring: (``spring``,) + ``other_springs`` (empty without a spring)."""
        return () if self.spring is None else (self.spring,) + tuple(self.other_springs)

    @property
    def gap(self) -> float:
        """The (first) freeplay gap δ [m] (0 without a spring)."""
        return self.spring.gap if self.spring is not None else 0.0

    @property
    def gapped(self) -> tuple:
        """Indices into :attr:`springs` of the springs with a gap (δ > 0)."""
        return tuple(j for j, s in enumerate(self.springs) if s.gap > 0)

    @property
    def spring_names(self) -> tuple:
        """A name per spring: the stores' names where given (``store_names``), else ``spring1``, ``spring2``, …"""
        n = len(self.springs)
        return tuple(self.store_names[:n]) if len(self.store_names) >= n else tuple(f"spring{j + 1}" for j in range(n))

    @property
    def rates(self) -> bool:
        """Whether the force depends on the step's velocity and acceleration (``rate_force``)."""
        return self.rate_force is not None

    def force(self, xi: np.ndarray, velocity=None, acceleration=None) -> np.ndarray:
        """The nonlinear force at ξ (and, for ``rate_force``, the velocity and acceleration; zero if not
        given: a rest point)."""
        xi = np.asarray(xi, float)
        out = np.zeros_like(xi)
        for sp in self.springs:
            out += sp.force(xi)
        if self.cubic_force is not None:
            out += self.cubic_force(xi)
        if self.rate_force is not None:
            z = np.zeros_like(xi)
            out += self.rate_force(xi, z if velocity is None else velocity, z if acceleration is None else acceleration)
        return out

    def jacobian(self, xi: np.ndarray) -> np.ndarray:
        """∂f/∂ξ at ξ (velocity and acceleration zero)."""
        return self.jacobians(xi)[0] if self.rates else self._jacobian(xi)

    def _jacobian(self, xi):
        xi = np.asarray(xi, float)
        out = np.zeros(xi.shape + (self.n_dof,))
        for sp in self.springs:
            out += sp.jacobian(xi)
        if self.cubic_jacobian is not None:
            out += self.cubic_jacobian(xi)
        return out

    def jacobians(self, xi: np.ndarray, velocity=None, acceleration=None):
        """(∂f/∂ξ, ∂f/∂ξ̇, ∂f/∂ξ̈) at (ξ, ξ̇, ξ̈) (zero rates if not given); the last two zero without
        ``rate_force``."""
        xi = np.asarray(xi, float)
        Jq = self._jacobian(xi)
        shape = xi.shape + (self.n_dof,)
        if self.rate_jacobian is None:
            return Jq, np.zeros(shape), np.zeros(shape)
        z = np.zeros_like(xi)
        q, v, a = self.rate_jacobian(xi, z if velocity is None else velocity,
                                     z if acceleration is None else acceleration)
        return Jq + q, np.asarray(v), np.asarray(a)


def wing_problem(model, gap_ratio: float = 0.0, plate_nonlinearity: bool = True, plate_law_tol: float | None = None,
                 *, cubic_tol: float | None = None) -> BranchProblem:
    """The adapter: a :class:`BranchProblem` for the wing/store ``model`` from the package's API.

    The only function of this module that touches the rest of ``wingstore``: the
    coupled discrete system with the aft spring left out of K, as the march has it
    (``coupling.discrete_system(model, U, linear_spring=False)``), the march's nonlinear force law (``nonlinear.forces_of``, the
    same truncation ``plate_law_tol``, deprecated name ``cubic_tol``; its plate part is the law evaluated with an
    infinite gap: ``cubic_force`` for the von Kármán plate, ``rate_force`` with the step's velocity
    and acceleration for the large-deflection one) and the linear flutter speed
    (``flutter.flutter_speed``).  Every store carries its own freeplay spring: its vector a_s, stiffness and
    gap δ_s = ``Store.gap(gap_ratio, h)`` (its own ``gap_ratio``, else the argument), as in the march.
    """
    from ...config.compat import plate_law_tolerance
    from ...coupling import discrete_system
    from ..flutter import flutter_speed
    from ...nonlinear import forces_of

    if not gap_ratio >= 0:
        raise ValueError("gap_ratio: freeplay gap must be non-negative")
    h = float(model.config.plate.thickness)
    tol = plate_law_tolerance(plate_law_tol, cubic_tol, "wing_problem")
    forces = forces_of(model, plate_nonlinearity, tol)
    N = model.wing.n_modes
    lay = discrete_system(model, 20.0, linear_spring=False).layout
    n = lay.n_dof
    springs = []
    for s, law, a in zip(model.config.stores, forces.freeplays, forces.spring_vectors if forces.n_stores else ()):
        if law.law != "continuous":
            raise ValueError("freeplay.law: the branch code needs the continuous law (the literal one jumps)")
        springs.append(GapSpring(stiffness=float(law.stiffness), vector=np.array(a, float),
                                 gap=float(s.gap(float(gap_ratio), h))))
    cubic_force = cubic_jacobian = rate_force = rate_jacobian = None
    plate = forces.plate
    degree = 3
    if plate is not None and getattr(plate, "theory", "von-karman") != "von-karman":
        # the large-deflection plate: quartic + sextic potential and the slaved in-plane inertia, at the
        # step's midpoint velocity and acceleration (``harmonic``'s docstring)
        degree = 5 if plate.law.has_sextic else 3

        def rate_force(xi, xd, xa):
            return forces(xi, np.inf, velocity=xd, acceleration=xa)

        def rate_jacobian(xi, xd, xa):
            return forces.jacobian(xi, np.inf, velocity=xd, acceleration=xa, all_three=True)
    elif plate is not None:
        def cubic_force(xi):
            return forces(xi, np.inf)

        def cubic_jacobian(xi):
            return forces.jacobian(xi, np.inf)

    def system_at(U):
        return discrete_system(model, U, linear_spring=False)

    tip = np.zeros(n)
    tip[:N] = model.wing.psi_tip
    ref = np.abs(tip)
    for sp in springs:
        ref = np.maximum(ref, np.abs(sp.vector))
    ref = np.maximum(ref, 1e-3 * ref.max())
    uf = flutter_speed(model)
    return BranchProblem(
        n_dof=n, state_size=lay.size, displacement=np.arange(lay.size)[lay.displacement], system_at=system_at,
        spring=springs[0] if springs else None, other_springs=tuple(springs[1:]), cubic_force=cubic_force, cubic_jacobian=cubic_jacobian, rate_force=rate_force,
        rate_jacobian=rate_jacobian, rate_degree=degree, velocity=np.arange(lay.size)[lay.velocity], tip=tip,
        beta_index=N if model.has_store else None, beta_indices=tuple(range(N, n)),
        store_names=tuple(model.config.store_names),
        length=h, dof_scale=1.0 / ref, flutter_speed=uf.speed, flutter_frequency_hz=uf.frequency_hz,
        attrs=dict(store_span=float(model.config.store.span_fraction) if model.has_store else float("nan"),
                   gap_ratio=float(gap_ratio), plate_nonlinearity=int(bool(plate_nonlinearity)), plate_law_tol=tol,
                   cubic_tol=tol),  # cubic_tol: the deprecated name, beside it for one release
    )
