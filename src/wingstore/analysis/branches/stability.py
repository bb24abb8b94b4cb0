"""Floquet stability, bifurcations and grazing of a traced branch (:func:`analyse_branch`).

Stability: ``wingstore.analysis.floquet`` (Hill's method for maps; with a ``rate_force``
its tangent map has velocity columns, derived there), at every point
or every ``stability_every``-th; changes of the number of unstable multipliers are
classified (branch point, period doubling, Neimark–Sacker, or grazing when the
contact set changes there) and located by secant iteration; grazing of ±δ (the
orbit's x_s extremum touching a gap edge) is located the same way.
"""

from __future__ import annotations

import time

import numpy as np

from ..floquet import floquet_multipliers
from .continuation import Branch, BranchPoint, _locate
from .harmonic import HarmonicBalance
from .problem import one_blas_thread

__all__ = ["analyse_branch"]


def _period(hb: HarmonicBalance, p: BranchPoint) -> float:
    return 2 * np.pi / hb.omega(p.y)


def _unstable(hb: HarmonicBalance, p: BranchPoint, growth_tol: float) -> int:
    """Non-trivial multipliers with Floquet growth ln|ρ|/T above ``growth_tol`` [1/s]."""
    g = np.log(np.abs(p.floquet.nontrivial())) / _period(hb, p)
    return int(np.sum(g > growth_tol))


def _kind(rho: complex) -> str:
    if abs(rho.imag) <= 1e-3 * abs(rho):
        return "branch_point" if rho.real > 0 else "period_doubling"
    return "neimark_sacker"


def _stability(branch: Branch, harmonics: int | None, growth_tol: float, locate: bool, tol: float, max_iter: int,
               every: int = 1):
    """Floquet multipliers at every ``every``-th point (and the last); stability changes between analysed
    points classified and located where the growth crosses ``growth_tol``."""
    t0 = time.perf_counter()
    hb, W = branch.hb, branch.weights

    def fl(p):
        if p.floquet is None:
            p.floquet = floquet_multipliers(hb, p.y, harmonics)
        return p.floquet

    idx = sorted(set(range(0, len(branch.points), max(1, int(every)))) | {len(branch.points) - 1})
    for i in idx:
        fl(branch.points[i])
    fold_after = {f.iterations for f in branch.folds}
    pts = [branch.points[i] for i in idx]

    def growth(p):
        return np.log(np.abs(fl(p).nontrivial())) / _period(hb, p)

    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        ga, gb = growth(a), growth(b)
        na, nb = int(np.sum(ga > growth_tol)), int(np.sum(gb > growth_tol))
        if na == nb:
            continue
        nfold = len(fold_after & set(range(idx[i] - 1, idx[i + 1] + 1)))
        if nfold and abs(na - nb) <= nfold:
            continue  # the fold is the stability change: a real multiplier through +1 (at growth_tol: ±1 point)
        # the multiplier that crossed: on the side with more unstable ones, the least unstable of them
        r_side, g_side = (b.floquet.nontrivial(), gb) if nb > na else (a.floquet.nontrivial(), ga)
        above = np.flatnonzero(g_side > growth_tol)
        rc = complex(r_side[above[np.argmin(g_side[above])]])

        def g(p, rc=rc):
            r = fl(p).nontrivial()
            j = int(np.argmin(np.abs(r - rc)))
            return float(np.log(np.abs(r[j])) / _period(hb, p) - growth_tol)

        q = _locate(hb, a, b, W, g, tol, max_iter, fun_tol=1e-3 * growth_tol, iterations=6) if locate else None
        if q is None:
            q = b
        r = fl(q).nontrivial()
        rq = complex(r[np.argmin(np.abs(r - rc))])
        kind = _kind(rq)
        if any(g_["after"] in range(idx[i] - 1, idx[i + 1] + 1) for g_ in branch.grazing):
            kind = "grazing"  # the contact set changes: the branch has a corner there, not a smooth bifurcation
        branch.bifurcations.append(dict(kind=kind, point=q, multiplier=rq, after=idx[i]))
    branch.stability_seconds = time.perf_counter() - t0


def _grazing(branch: Branch, locate: bool, tol: float, max_iter: int):
    """Where a spring deflection x_s just touches ±δ_s (its max or min crosses a gap edge), for each store's
    spring with a gap (the edges of the first named as before, the others ``<store>: max=+gap`` …)."""
    hb = branch.hb
    p = hb.problem
    if not p.gapped:
        return
    names = p.spring_names
    tests = {}
    for j in p.gapped:
        key = "" if j == 0 else f"_{names[j]}"
        pre = "" if j == 0 else f"{names[j]}: "
        for edge, ext, lvl in (("max=+gap", "x_max", 1), ("max=-gap", "x_max", -1), ("min=+gap", "x_min", 1),
                               ("min=-gap", "x_min", -1)):
            tests[pre + edge] = lambda o, k=f"{ext}_over_gap{key}", lvl=lvl: o[k] - lvl
    outs = [hb.outputs(q.y) for q in branch.points]
    for i in range(len(outs) - 1):
        for edge, fun in tests.items():
            fa, fb = fun(outs[i]), fun(outs[i + 1])
            if fa * fb < 0:
                q = _locate(hb, branch.points[i], branch.points[i + 1], branch.weights,
                            lambda pt, fun=fun: fun(hb.outputs(pt.y)), tol, max_iter, fun_tol=1e-8) if locate else None
                branch.grazing.append(dict(edge=edge, point=q if q is not None else branch.points[i + 1], after=i))


@one_blas_thread
def analyse_branch(br: Branch, stability: bool, stability_harmonics, growth_tol: float, locate: bool, tol: float,
                   max_iter: int, stability_every: int) -> None:
    """A traced branch's grazing points and, with ``stability``, its Floquet stability (folds carry none)."""
    _grazing(br, locate, tol, max_iter)
    if stability:
        _stability(br, stability_harmonics, growth_tol, locate, tol, max_iter, stability_every)
        for f in br.folds:
            f.floquet = None
