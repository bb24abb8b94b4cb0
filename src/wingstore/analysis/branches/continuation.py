"""Pseudo-arclength continuation of an LCO branch in the flight speed (:func:`continue_branch`).

Continuation: pseudo-arclength in the scaled unknowns (Ξ / (ℓ s_dof), ω/ω_ref,
U/U_ref, with ℓ = δ when there is a gap, else h), Newton corrector, step control
on the iteration count, the tangent's turning angle and ΔU.  Folds are where dU/ds
changes sign, located by secant iteration on the arclength.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .harmonic import HarmonicBalance
from .onset import Onset
from .problem import BranchProblem, one_blas_thread

__all__ = ["BranchPoint", "Branch", "ContinuationError", "continue_branch"]


@dataclass(kw_only=True, eq=False)
class BranchPoint:
    """One converged orbit of a branch (scaled unknowns y of its :class:`HarmonicBalance`)."""

    y: np.ndarray
    tangent: np.ndarray  #: unit tangent (W-norm), oriented along the branch
    iterations: int = 0
    kind: str = "regular"  #: "regular", or "fold" for a located fold
    floquet: object = None  #: ``floquet.FloquetResult`` once computed


@dataclass(kw_only=True, eq=False)
class Branch:
    """A continued branch: its points, located folds and why it ended."""

    hb: HarmonicBalance
    start: Onset
    points: list
    folds: list  #: BranchPoint of each located fold
    stop_reason: str
    weights: np.ndarray  #: the arclength metric W (diagonal)
    seconds: float = 0.0
    newton_iterations: int = 0
    bifurcations: list = field(default_factory=list)  #: dicts: kind, point (BranchPoint), multiplier
    grazing: list = field(default_factory=list)  #: dicts: edge, point
    stability_seconds: float = 0.0

    @property
    def speeds(self) -> np.ndarray:
        """Flight speed U [m/s] of each point of the branch."""
        return np.array([self.hb.speed(p.y) for p in self.points])

    @one_blas_thread
    def solve(self, y0: np.ndarray, speed: float | None = None, phase_ref: np.ndarray | None = None,
              tol: float = 1e-10, max_iter: int = 20):
        """Newton on the orbit at a fixed ``speed`` (default: that of y0) from the guess ``y0``."""
        hb = self.hb
        U = hb.speed(y0) if speed is None else float(speed)
        e = np.zeros(y0.size)
        e[-1] = 1.0
        y, ok, it, _ = _newton(hb, y0, _phase_gradient(hb, phase_ref if phase_ref is not None else y0), e,
                               U / hb.speed_ref, tol, max_iter)
        return y if ok else None

    def at_speed(self, speed: float, index: int | None = None) -> np.ndarray | None:
        """The orbit at ``speed`` on the segment of the branch around point ``index`` (default: the first
        segment that brackets the speed), by Newton from the linear interpolation."""
        U = self.speeds
        if index is None:
            seg = np.flatnonzero((U[:-1] - speed) * (U[1:] - speed) <= 0)
            if seg.size == 0:
                return None
            index = int(seg[0])
        a, b = self.points[index].y, self.points[index + 1].y
        t = (speed - U[index]) / (U[index + 1] - U[index]) if U[index + 1] != U[index] else 0.5
        return self.solve(a + t * (b - a), speed)


def _phase_gradient(hb: HarmonicBalance, y_ref: np.ndarray) -> np.ndarray:
    """Gradient of the integral phase condition Σ_k k Im(conj(Ξ_k,ref) Ξ_k) in the unknowns u (unit norm)."""
    a = y_ref[: hb.size].reshape(2 * hb.H + 1, hb.n)
    g = np.zeros_like(a)
    k = hb.k[1:, None]
    g[1::2] = -k * a[2::2]
    g[2::2] = k * a[1::2]
    g = g.ravel()
    nrm = np.linalg.norm(g)
    out = np.zeros(hb.size + 2)
    out[: hb.size] = g / nrm if nrm > 0 else g
    return out


def _newton(hb: HarmonicBalance, y: np.ndarray, g: np.ndarray, c: np.ndarray, c0: float, tol: float,
            max_iter: int):
    """Newton on R(y) = 0, gᵀy = 0, cᵀy = c0.  Returns (y, converged, iterations, last Jacobian)."""
    y = y.copy()
    scale = max(1.0, np.abs(y).max())
    J = None
    for it in range(1, max_iter + 1):
        if not (y[-1] > 0 and y[-2] > 0):  # a non-positive speed or frequency: no orbit here
            return y, False, it, J
        try:
            R, Jr = hb.jacobian(y)
        except (ValueError, np.linalg.LinAlgError):
            return y, False, it, J
        J = np.vstack([Jr, g, c])
        F = np.concatenate([R, [g @ y, c @ y - c0]])
        try:
            dy = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            return y, False, it, J
        if not np.all(np.isfinite(dy)):
            return y, False, it, J
        y += dy
        step = np.abs(dy).max()
        if step <= tol * scale:
            return y, True, it, J
        if step > 1e3 * scale:
            return y, False, it, J
    return y, False, max_iter, J


def _tangent(J: np.ndarray, t_prev: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Unit tangent (W-norm) from the converged Jacobian rows [R; phase] and the previous tangent."""
    A = J.copy()
    A[-1] = W * t_prev
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    return t / np.sqrt(t @ (W * t))


def _amplitude(hb: HarmonicBalance, y: np.ndarray) -> float:
    """Norm of the oscillating part of the scaled unknowns (k ≥ 1)."""
    return float(np.linalg.norm(y[hb.n: hb.size]))


class ContinuationError(RuntimeError):
    """The continuation could not start or go on (a numerical failure, reported in one line)."""


@one_blas_thread
def continue_branch(problem: BranchProblem, start: Onset, harmonics: int = 15, speed_range=(18.0, 34.0), *,
                    max_points: int = 200, ds_max: float = 0.05, ds_min: float = 1e-6, first_amplitude: float | None = None,
                    max_amplitude_over_h: float = 100.0, n_time: int | None = None, freeplay: str = "exact",
                    newton_tol: float = 1e-10, max_iter: int = 10, target_iterations: int = 4,
                    max_turn: float = 0.3, locate_folds: bool = True) -> Branch:
    """Pseudo-arclength continuation of the LCO branch born at ``start`` (:func:`onset`).

    The metric W weighs the scaled unknowns u by 1/A² (A: the largest oscillation norm
    met so far, at least 1 gap or thickness), ω by (1/0.2)² and U by (U_ref/ΔU_range)²,
    so a step ds moves the point by about ds of the speed range or of the amplitude.
    """
    t0 = time.perf_counter()
    if start.speed is None:
        raise ValueError(f"start: no onset ({start.message})")
    lo, hi = map(float, speed_range)
    omega0 = 2 * np.pi * start.frequency_hz
    hb = HarmonicBalance(problem, harmonics, omega0, start.speed, n_time=n_time, freeplay=freeplay)
    H, n = hb.H, hb.n
    # the linear solution: Ξ_0 = ξ*, Ξ_1 ∝ P v, at the onset
    Xi = np.zeros((H + 1, n), complex)
    Xi[0] = start.rest
    V = start.vector[problem.displacement]
    V = V / np.abs(V / hb.s).max()  # largest scaled component of unit size (s ∝ ℓ: scale-invariant)
    Xi1 = V.copy()
    base = hb.to_y(Xi, omega0, start.speed)
    Xi[1] = Xi1
    direction = hb.to_y(Xi, omega0, start.speed) - base
    if first_amplitude is None:
        first_amplitude = 0.01
        # each gapped spring's distance of x_s* from its gap edge bounds the first amplitude (engaged: beyond
        # the edge, inside: within the gap), so the first orbit keeps the onset's contact set
        sides = start.sides or ((1 if start.about == "engaged" else 0,) * len(problem.springs))
        if start.about not in ("linear", "seeded") and start.rest is not None:
            for sg, sp in zip(sides, problem.springs):
                if sp.gap <= 0:
                    continue
                margin = abs(sp.vector @ start.rest) - sp.gap if sg else sp.gap
                xs1 = 2 * abs(sp.vector @ V)
                if xs1 > 0:
                    first_amplitude = min(first_amplitude, 0.25 * margin / xs1)
    A = 1.0
    W = np.concatenate([np.full(hb.size, 1.0 / A**2), [1 / 0.2**2, (start.speed / (hi - lo)) ** 2]])
    t = direction / np.sqrt(direction @ (W * direction))
    y_guess = base + first_amplitude * direction
    g = _phase_gradient(hb, direction)
    y, ok, it, J = _newton(hb, y_guess, g, W * t, (W * t) @ y_guess, newton_tol, 3 * max_iter)
    if not ok:
        raise ContinuationError("continuation: the first orbit next to the onset did not converge (the onset's "
                                "linearisation does not lead onto a branch here)")
    t = _tangent(J, t, W)
    if t @ (W * direction) < 0:
        t = -t
    amp0 = _amplitude(hb, y)
    points, folds, stop, n_it = _advance(hb, BranchPoint(y=y, tangent=t, iterations=it), W, (lo, hi),
                                         max_points=max_points, ds_max=ds_max, ds_min=ds_min,
                                         max_amplitude_over_h=max_amplitude_over_h, newton_tol=newton_tol,
                                         max_iter=max_iter, target_iterations=target_iterations, max_turn=max_turn,
                                         locate_folds=locate_folds, min_amplitude=0.5 * amp0)
    total_it = it + n_it
    return Branch(hb=hb, start=start, points=points, folds=folds, stop_reason=stop, weights=W.copy(),
                  seconds=time.perf_counter() - t0, newton_iterations=total_it)


def _advance(hb: HarmonicBalance, first: BranchPoint, W: np.ndarray, speed_range, *, max_points: int = 200,
             ds_max: float = 0.05, ds_min: float = 1e-6, max_amplitude_over_h: float = 100.0,
             newton_tol: float = 1e-10, max_iter: int = 10, target_iterations: int = 4, max_turn: float = 0.3,
             locate_folds: bool = True, min_amplitude: float = 0.0, watch: Callable | None = None):
    """The stepping loop of the pseudo-arclength continuation from the converged point ``first`` along its
    tangent (the metric ``W`` is updated in place with the amplitude met).

    Stops when ``max_points`` are reached, the step falls below ``ds_min``, the speed leaves ``speed_range``,
    the tip rms exceeds ``max_amplitude_over_h``, the oscillation norm falls below ``min_amplitude`` (after
    three points: a rest state is reached), or ``watch(point)`` returns a reason (a string).
    Returns (points, folds, stop_reason, Newton iterations).
    """
    lo, hi = map(float, speed_range)
    points = [first]
    folds = []
    total_it = 0
    A = max(1.0, _amplitude(hb, first.y))
    ds = ds_max / 4
    stop = "max_points"
    dU_max = (hi - lo) / 20
    while len(points) < max_points:
        cur = points[-1]
        W[: hb.size] = 1.0 / A**2
        tW = cur.tangent / np.sqrt(cur.tangent @ (W * cur.tangent))
        # bound the speed step
        dv = abs(tW[-1]) * hb.speed_ref
        step = min(ds, dU_max / dv) if dv > 0 else ds
        y_pred = cur.y + step * tW
        g = _phase_gradient(hb, cur.y)
        y, ok, it, J = _newton(hb, y_pred, g, W * tW, (W * tW) @ y_pred, newton_tol, max_iter)
        total_it += it
        if ok:
            t_new = _tangent(J, tW, W)
            turn = math.acos(max(-1.0, min(1.0, t_new @ (W * tW))))
            if turn > max_turn and ds > 10 * ds_min:
                ok = False
        if not ok:
            ds *= 0.5
            if ds < ds_min:
                stop = "step_too_small"
                break
            continue
        new = BranchPoint(y=y, tangent=t_new, iterations=it)
        noise = 1e-6 / math.sqrt(W[-1])  # |dU/ds| below this is round-off (a vertical segment)
        if locate_folds and cur.tangent[-1] * t_new[-1] < 0 and min(abs(cur.tangent[-1]), abs(t_new[-1])) > noise:
            f = _locate(hb, cur, new, W, lambda p: p.tangent[-1], newton_tol, max_iter)
            if f is not None:
                f.kind = "fold"
                f.iterations = len(points) - 1  # the fold lies after this point
                folds.append(f)
        points.append(new)
        A = max(A, _amplitude(hb, y))
        ds = min(ds_max, ds * (1.6 if it <= target_iterations - 1 else 1.0 if it <= target_iterations + 1 else 0.6))
        U = hb.speed(y)
        if not (lo <= U <= hi):
            stop = "speed_range"
            break
        if hb.tip_rms(y) > max_amplitude_over_h:
            stop = "max_amplitude"
            break
        if len(points) > 3 and _amplitude(hb, y) < min_amplitude:
            stop = "zero_amplitude"
            break
        if watch is not None:
            why = watch(new)
            if why:
                stop = why
                break
    return points, folds, stop, total_it


def _point_at(hb: HarmonicBalance, a: BranchPoint, sigma: float, W: np.ndarray, tol: float, max_iter: int):
    """The branch point at arclength σ (W-metric, along a's tangent) from a."""
    y_pred = a.y + sigma * a.tangent
    g = _phase_gradient(hb, a.y)
    y, ok, it, J = _newton(hb, y_pred, g, W * a.tangent, (W * a.tangent) @ y_pred, tol, max_iter)
    if not ok:
        return None
    return BranchPoint(y=y, tangent=_tangent(J, a.tangent, W), iterations=it)


def _locate(hb: HarmonicBalance, a: BranchPoint, b: BranchPoint, W: np.ndarray, fun, tol: float, max_iter: int,
            fun_tol: float = 1e-9, iterations: int = 12):
    """Zero of ``fun(point)`` between the branch points a and b (Illinois regula falsi in the arclength)."""
    s0, s1 = 0.0, float(a.tangent @ (W * (b.y - a.y)))
    f0, f1 = fun(a), fun(b)
    if not (f0 * f1 < 0):
        return None
    best = None
    side = 0
    for _ in range(iterations):
        s = s1 - f1 * (s1 - s0) / (f1 - f0)
        p = _point_at(hb, a, s, W, tol, max_iter)
        if p is None:
            return best
        fs = fun(p)
        best = p
        if abs(fs) < fun_tol:
            break
        if fs * f1 < 0:
            s0, f0 = s1, f1
            side = 0
        else:
            f0 = f0 * 0.5 if side == 1 else f0
            side = 1
        s1, f1 = s, fs
    return best
