"""LCO branches of the discrete-time aeroelastic system and their stability.

What is computed
----------------
The nonlinear march of ``wingstore.analysis.simulate`` is the map

    L1 xⁿ⁺¹ = L0 xⁿ + S f(ξ^{n+½}),     ξ^{n+½} = ½ P (xⁿ + xⁿ⁺¹),

(P selects the structural displacements ξ from the state x; Φ = L1⁻¹L0, Γ = L1⁻¹S;
Δt = Δx/U).  Its limit cycles are invariant circles x = K(φ), φ ↦ φ + θ, with the
rotation θ = ωΔt (irrational in general, so the march's orbit is not periodic in
steps; it fills the circle).  This package traces them as branches in the flight
speed U, from the flutter onset through folds, with their Floquet multipliers.

The pipeline, one module per stage:

* :mod:`.problem` — :class:`BranchProblem` (the linear map of each speed, the nonlinear force, the outputs) and
  :func:`wing_problem`, its adapter to the wing/store model;
* :mod:`.contact` — the freeplay spring's exact Fourier integrals along an orbit;
* :mod:`.harmonic` — :class:`HarmonicBalance`, the harmonic balance of the map (the formulation is derived in
  its docstring);
* :mod:`.onset` — rest points and the oscillatory onsets of their linearisations (the starts);
* :mod:`.continuation` — :func:`continue_branch`, pseudo-arclength continuation in the flight speed;
* :mod:`.stability` — :func:`analyse_branch`: Floquet stability (``wingstore.analysis.floquet``), bifurcations
  and grazing;
* :mod:`.seeding`, :mod:`.seeded` — branches through the periodic attractors of a coarse march;
* :mod:`.dataset` — :func:`trace_branches` and :func:`lco_branches` (the public API) and the Dataset.

Several stores: one freeplay spring per store (``BranchProblem.springs``, each with its own gap), rest points and
onsets per combination of the stores' sides (``onset.side_patterns``), each store's pitch in the outputs by name.

Cost (2 cores, BLAS held to one thread — threaded BLAS next to numba's pool ran
10–50× slower): a 100-point branch at H = 15 in 6.5 s (d = 0.5, 512 Newton
iterations of 12.6 ms, seven folds located) or 1.6 s (d = 0, 68 points); Hill's
method 0.22 / 0.5 / 1.0 s per point at H = 8 / 10 / 15 (a dense real eigenproblem
of order 31(2H+1)).  The large-deflection model against the converged model's von
Kármán plate (same machine, same session; the machine shared): 100 points at H = 15
in 4.8 vs 3.8 s (d = 0) and 9.5 vs 7.4 s (d = 0.5), 14 vs 10.5 and 19.5 vs 15 ms per
Newton iteration (N_t = 92 instead of 62 samples, three Jacobian blocks, one compiled
call per sample for them); at H = 8 6.7 vs 5.1 and 9.1 vs 8.6 ms; Hill's method the same
(0.2 s at H = 8, ~1 s at H = 15).
"""

from .continuation import Branch, BranchPoint, ContinuationError, continue_branch  # noqa: F401
from .dataset import MAX_HARMONICS, branches_dataset, branches_to_dict, lco_branches, trace_branches  # noqa: F401
from .harmonic import HarmonicBalance
from .onset import Onset, onset, rest_point
from .problem import GROWTH_TOL, BranchProblem, GapSpring, LinearSystem, one_blas_thread, wing_problem  # noqa: F401
from .stability import analyse_branch  # noqa: F401

__all__ = [
    "LinearSystem", "GapSpring", "BranchProblem", "wing_problem", "HarmonicBalance", "Onset", "onset",
    "rest_point", "BranchPoint", "Branch", "continue_branch", "trace_branches", "lco_branches", "branches_dataset",
    "branches_to_dict", "one_blas_thread",
]
