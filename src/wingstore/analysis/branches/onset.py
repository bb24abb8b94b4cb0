"""Rest points of the map and the oscillatory onsets of their linearisations (the branches' starts).

Starts.  The first oscillatory onset of the linearisation about the rest point (with
a ``rate_force`` that linearisation has the velocity and acceleration derivatives too:
the tangent map of ``wingstore.analysis.floquet``'s docstring with constant Jacobians):
for d = 0 the Hopf point of the linear system (= the linear flutter speed; the
large-deflection plate has no linear force and ΔM(0) = 0, so the same speed); for
d > 0 the store is pushed onto a gap edge by the Munk moment, and the start is an
oscillation about the offset rest point ξ* of the spring-engaged system (the DC
harmonic Ξ_0 = ξ*): without the von Kármán term the engaged system *is* the
linear system shifted, so the branch leaves the linear flutter speed as a
vertical segment (any amplitude up to grazing ±δ) and bends off after grazing.
``starts=("inside",)`` also starts from the onset of the spring-free system about
ξ = 0 inside the gap.  ``lco_branches(..., seed=True)`` adds branches continued both ways
from the periodic attractors of a coarse march (``wingstore.analysis.branches.seeding``).

Several stores.  Each store's spring has its own gap, so a rest point is a combination of sides: every gapped
spring engaged on its +δ_s or -δ_s edge, or free inside its gap (:func:`rest_point` with one side per spring).
The force is odd, so ξ* and -ξ* pair up and one of each pair is kept (:func:`side_patterns`: the first gapped
spring's side +1).  With every spring engaged and no plate term the engaged system is again the linear system
(every spring in K) shifted, so each all-engaged combination's onset is the linear flutter speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .problem import GROWTH_TOL, BranchProblem, dynamic_stiffness, free_dofs, one_blas_thread

__all__ = ["Onset", "onset", "rest_point", "sides_of", "side_patterns", "pattern_name"]


def _static_stiffness(problem: BranchProblem, speed: float) -> np.ndarray:
    """D_0: the static (z = 1) dynamic stiffness on ξ at ``speed``."""
    sy = problem.system(speed)
    one = np.ones(1, complex)
    try:
        D = dynamic_stiffness(sy, one, one, problem.displacement)[1][0]
    except np.linalg.LinAlgError:
        D = np.full((problem.n_dof,) * 2, np.nan)
    if not np.all(np.isfinite(D)):
        raise ValueError("store: a degree of freedom without any static stiffness (a store of zero spring, mass "
                         "and body: a free rotation) has no isolated rest point or orbit; give it a spring")
    return D.real


def sides_of(problem: BranchProblem, side) -> tuple:
    """The side of every spring (+1 / -1: engaged beyond ±δ_s, 0: inside its gap) of ``side``: an int for every
    gapped spring alike, or one value per spring (:attr:`BranchProblem.springs`); a spring without a gap is 0."""
    springs = problem.springs
    if np.ndim(side) == 0:
        side = (int(side),) * len(springs)
    side = tuple(int(v) for v in side)
    if len(side) != len(springs) or any(v not in (-1, 0, 1) for v in side):
        raise ValueError(f"side: one of -1, 0, 1 per spring ({len(springs)}), got {side!r}")
    return tuple(v if sp.gap > 0 else 0 for v, sp in zip(side, springs))


def rest_point(problem: BranchProblem, speed: float, side=1) -> np.ndarray | None:
    """Static equilibrium ξ* of the map at ``speed``: D_0 ξ = f(ξ).

    ``side`` +1 / -1: the spring engaged beyond +δ / -δ (None when no such rest point
    exists); 0: the symmetric rest point ξ = 0 (inside the gap, or d = 0).  With several springs
    ``side`` is one such value for every gapped spring, or a tuple of one per spring (:func:`sides_of`): the
    rest point with each spring engaged on its side or inside its gap (None when that combination has none).
    """
    n = problem.n_dof
    sides = sides_of(problem, side)
    if not any(sides):
        return np.zeros(n)
    D0 = _static_stiffness(problem, speed)
    # start: the engaged springs taken linear about their edge, the free ones off
    A, b = D0.copy(), np.zeros(n)
    for sg, sp in zip(sides, problem.springs):
        if sg or sp.gap == 0:  # engaged, or without a gap (a linear spring, always on)
            A += sp.stiffness * np.outer(sp.vector, sp.vector)
        if sg:
            b += sg * sp.stiffness * sp.gap * sp.vector
    free = free_dofs(problem, D0)  # held by nothing: pinned at 0 (``problem.free_dofs``)
    A[free] = 0.0
    A[free, free] = 1.0
    b[free] = 0.0
    xi = np.linalg.solve(A, b)
    for _ in range(50):
        R = D0 @ xi - problem.force(xi)
        Jn = D0 - problem.jacobian(xi)
        Jn[free], R[free] = 0.0, 0.0
        Jn[free, free] = 1.0
        dx = np.linalg.solve(Jn, -R)
        xi = xi + dx
        if np.abs(dx).max() <= 1e-14 * np.abs(xi).max():
            break
    for sg, sp in zip(sides, problem.springs):
        x = sp.vector @ xi
        if (sg and sg * x <= sp.gap) or (not sg and sp.gap > 0 and abs(x) >= sp.gap):
            return None
    return xi


def side_patterns(problem: BranchProblem, kind: str) -> list:
    """The spring-side combinations of a start ``kind`` (one of each mirror pair ξ ↔ -ξ, the first gapped spring's
    side taken +1 or, for ``"inside"``, the all-inside one): ``"engaged"`` every gapped spring engaged,
    ``"inside"`` none, ``"mixed"`` some of each.  One store: [(+1,)] and [(0,)] as before, no mixed ones."""
    import itertools

    g = problem.gapped
    out = []
    for combo in itertools.product((1, -1, 0), repeat=len(g)):
        n_in = combo.count(0)
        if kind == "engaged" and n_in:
            continue
        if kind == "inside" and n_in != len(g):
            continue
        if kind == "mixed" and not 0 < n_in < len(g):
            continue
        first = next((v for v in combo if v), 1)
        if first < 0:  # the mirror image of another combination
            continue
        sides = [0] * len(problem.springs)
        for j, v in zip(g, combo):
            sides[j] = v
        out.append(tuple(sides))
    return out


def pattern_name(problem: BranchProblem, sides: tuple) -> str:
    """The start's name of a spring-side combination: ``engaged`` (every gapped spring on its + edge), ``inside``
    (none engaged), else ``sides <signs>`` over the gapped springs (e.g. ``sides +-``, ``sides +0``)."""
    g = problem.gapped
    vals = [sides[j] for j in g]
    if all(v == 1 for v in vals):
        return "engaged"
    if all(v == 0 for v in vals):
        return "inside"
    return "sides " + "".join({1: "+", -1: "-", 0: "0"}[v] for v in vals)


def _tangent_roots(problem: BranchProblem, speed: float, J, vectors: bool = False):
    """Eigenvalues z (and vectors) of the tangent map about a rest point with force Jacobian J (with a
    ``rate_force``: the triple (Jq, Jv, Ja), module docstring of ``floquet``)."""
    sy = problem.system(speed)
    SJ = np.zeros_like(sy.L1)
    if problem.rates:
        Jq, Jv, Ja = J
        SJ[:, problem.displacement] = 0.5 * sy.S @ Jq
        SB, SC = SJ.copy(), SJ
        SB[:, problem.velocity] += sy.S @ (0.5 * Jv + Ja / sy.dt)
        SC[:, problem.velocity] += sy.S @ (0.5 * Jv - Ja / sy.dt)
        A = np.linalg.solve(sy.L1 - SB, sy.L0 + SC)
    else:
        SJ[:, problem.displacement] = 0.5 * sy.S @ J
        A = np.linalg.solve(sy.L1 - SJ, sy.L0 + SJ)
    if vectors:
        z, V = np.linalg.eig(A)
        return z, V, sy.dt
    return np.linalg.eigvals(A), None, sy.dt


@dataclass(frozen=True, kw_only=True, eq=False)
class Onset:
    """Oscillatory onset (|z| = 1 of a complex root) of the linearisation about a rest point."""

    #: "engaged" (offset rest point, spring on), "inside" (ξ = 0, spring off), "linear" (d = 0), or with several
    #: gapped springs "sides +-", "sides +0", … (:func:`pattern_name`)
    about: str
    speed: float | None  #: [m/s]
    frequency_hz: float | None
    rest: np.ndarray | None = None  #: ξ* at the onset
    vector: np.ndarray | None = None  #: critical eigenvector (state)
    z: complex | None = None
    diverged_below: bool = False  #: a real root > 1 (static divergence) at the onset speed
    message: str = ""
    sides: tuple = ()  #: each spring's side at the rest point (+1 / -1 engaged on ±δ_s, 0 inside its gap)


def _about(problem: BranchProblem, about, sides=None):
    springs = problem.springs
    if sides is None:
        if about == "engaged":
            sides = 1
        elif about == "inside":
            sides = 0
        else:
            raise ValueError("about: 'engaged' or 'inside'")
    sides = sides_of(problem, sides)
    off = [sp for sg, sp in zip(sides, springs) if not sg and sp.gap > 0]  # inside their gaps: spring off

    def lin(U):
        xi = rest_point(problem, U, sides)
        if xi is None:
            return None, None
        if problem.rates:
            Jq, Jv, Ja = problem.jacobians(xi)
            for sp in off:
                Jq = Jq - sp.jacobian(xi)  # spring off inside the gap
            return xi, (Jq, Jv, Ja)
        J = problem.jacobian(xi)
        for sp in off:
            J = J - sp.jacobian(xi)  # spring off inside the gap
        return xi, J

    return lin, sides


@one_blas_thread
def onset(problem: BranchProblem, about: str = "engaged", speed_range=(2.0, 60.0), step: float = 1.0,
          growth_tol: float = GROWTH_TOL, min_frequency_hz: float = 0.05, sides=None) -> Onset:
    """The lowest speed where an oscillatory root of the linearisation about the rest point crosses |z| = 1.

    The rest point is ``about`` = ``"engaged"`` (every gapped spring on its + edge) or ``"inside"`` (ξ = 0), or,
    with ``sides`` (one of -1, 0, 1 per spring, :func:`rest_point`), any combination of engaged and free springs
    (several stores; the onset's ``about`` is then :func:`pattern_name`).

    Like ``flutter.flutter_speed``: scan for σ > ``growth_tol`` (σ = Re ln z / Δt), bracket,
    then the tracked root's σ = 0 by Brent's method.  Real roots (static divergence,
    e.g. the store pitch inside the gap, pushed by the Munk moment) are not onsets.
    """
    lin, sides = _about(problem, about, sides)
    name = pattern_name(problem, sides) if problem.gapped else "linear" if about == "engaged" else about

    def sigma(U, target=None):
        xi, J = lin(U)
        if J is None:
            return None
        z, _, dt = _tangent_roots(problem, U, J)
        lam = np.log(z.astype(complex)) / dt
        osc = lam.imag > 2 * np.pi * min_frequency_hz
        if not osc.any():
            return -np.inf
        lam = lam[osc]
        if target is None:
            return float(lam.real.max())
        return float(lam[np.argmin(np.abs(lam.imag - target))].real)

    lo, hi = map(float, speed_range)
    grid = np.arange(lo, hi + 0.5 * step, step)
    prev = None
    for U in grid:
        g = sigma(U)
        if g is None:
            prev = None
            continue
        if g > growth_tol:
            if prev is None:
                return Onset(about=name, speed=None, frequency_hz=None, sides=sides,
                             message=f"already unstable at {U:g} m/s (the lowest speed with this rest point)")
            break
        prev = U
    else:
        return Onset(about=name, speed=None, frequency_hz=None, sides=sides,
                     message=f"no onset between {lo:g} and {hi:g} m/s")
    u_tol = brentq(lambda s: sigma(s) - growth_tol, prev, U, xtol=1e-6)
    xi, J = lin(u_tol)
    z, _, dt = _tangent_roots(problem, u_tol, J)
    lam = np.log(z.astype(complex)) / dt
    lam = lam[lam.imag > 2 * np.pi * min_frequency_hz]
    target = lam[np.argmax(lam.real)].imag
    # the tracked root's σ = 0: step down from u_tol until it is negative (it grows slowly for some systems)
    b = u_tol + 1e-3
    a = u_tol
    uf = u_tol
    try:
        fb = sigma(b, target)
        fa = sigma(a, target)
        while fa is not None and fa >= 0 and a > lo:
            a = max(lo, a - 0.25 * step)
            fa = sigma(a, target)
        if fa is not None and fa < 0 < fb:
            uf = brentq(lambda s: sigma(s, target), a, b, xtol=1e-10, rtol=1e-13)
    except (ValueError, TypeError):
        pass
    xi, J = lin(uf)
    z, V, dt = _tangent_roots(problem, uf, J, vectors=True)
    lam = np.log(z.astype(complex)) / dt
    j = int(np.argmin(np.abs(lam.imag - target) + 1e6 * (lam.imag <= 0)))
    real_div = bool(np.any((np.abs(lam.imag) < 1e-9) & (lam.real > growth_tol)))
    return Onset(about=name, speed=float(uf), frequency_hz=float(lam[j].imag / (2 * np.pi)), rest=xi,
                 vector=V[:, j], z=complex(z[j]), diverged_below=real_div, sides=sides,
                 message=f"onset ({name}) at {uf:.4f} m/s, {lam[j].imag / (2 * np.pi):.4f} Hz")
