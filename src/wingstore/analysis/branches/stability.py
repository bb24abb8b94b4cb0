"""Floquet stability, bifurcations and grazing of a traced branch (:func:`analyse_branch`).

Stability: ``wingstore.analysis.floquet`` (Hill's method for maps; with a ``rate_force``
its tangent map has velocity columns, derived there), at every point
or every ``stability_every``-th; changes of the number of unstable multipliers are
classified (branch point, period doubling, Neimark–Sacker, or grazing when the
contact set changes there) and located by secant iteration; grazing of ±δ (the
orbit's x_s extremum touching a gap edge) is located the same way.

Marginal multipliers checked under refinement (:func:`refined_floquet`)
------------------------------------------------------------------------
Hill's method at H harmonics resolves the genuine multipliers of a well-resolved orbit
to far better than the criterion (the marched orbit at y_s/c = 0.68, d = 1.0, 29 m/s,
paper model: -0.234145 1/s at H = 15, -0.234136 at 20 and 25), but the truncation
can also leave a spurious eigenvalue next to the unit circle (a shifted copy of the
trivial multiplier is one, which ``wingstore.analysis.floquet`` recognises and drops:
there it read ρ = 1.006 - 0.001i at H = 15, growth +0.052 1/s, before it was recognised)
and near a bifurcation the genuine critical multiplier itself is what a low H gets
wrong (the typical section with pitch freeplay at 8.4 m/s, in its Neimark–Sacker
window: -0.163 1/s at H = 3, +0.224 at 8, +0.198 at 13, +0.201 at 30).  Both read
near |ρ| = 1, where the verdict is fragile.  So a point whose largest non-trivial
growth lies in the *marginal band* |growth| ≤ :data:`MARGINAL_BAND` × ``growth_tol``
(5 × 0.05 = 0.25 1/s: both cases above, and the band where a multiplier is within
e^{±0.25 T} of the unit circle, 3 % per period at the wing's 8 Hz) is re-solved at the
same speed with H + 5, H + 10, H + 15 harmonics (Newton on the balance from the orbit
carried over, ``floquet.resize``; Hill's method at H_s + 5, …) until two successive
levels (the caller's H the first) agree within :data:`AGREE` × ``growth_tol`` (a
tenth of the criterion: the verdict cannot change between them unless the growth is
that close to it); the finer of the two gives the point's stability.  Without
agreement at H + 15 the finest level is kept and the point marked not converged; a
re-solve that fails (past a fold of the truncated balance) ends the refinement
there.  Each point's result records the H that gave it (``balance_harmonics``), the
levels tried and whether they converged.  Points outside the band are not refined:
their verdict would need a truncation error of more than 0.2 1/s to change — except
an orbit the march found as an attractor (``attractor``: the records of
``seeded_branches``), whose every reading above the band's lower edge is refined,
since the march says it is stable: at the report's H = 8 the marched attractors at
y_s/c = 0.68, d = 1.0, 1.25 and 1.35 Uf read +2.57 and +0.48 1/s, far outside the
band, and -3.43 and -4.30 1/s at H = 18 and 23 (converged); spurious readings come
and go with H (1.10 Uf: -0.080 at H = 8, +0.090 at 13, -0.080 at 18 and 23), hence
the agreement of two successive levels.  Branch points are not refined outside the
band (50 of the 70 analysed points of that diagram are unstable: checking them all
would cost several times the diagram), so an unstable reading of a branch point
at H = 8 far from the band is the truncation's verdict, unchecked.  The growth that decides is that of the
non-trivial multipliers off the unit circle (:data:`NEUTRAL`): a structurally neutral one — the pair of a free
rotation (a massless store's pitch held by nothing), the onset's own ρ = 1 at zero amplitude — sits on the circle
at every H and would otherwise send every such point through the refinement.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import replace

import numpy as np

from ..floquet import FloquetResult, floquet_multipliers, resize
from .continuation import Branch, BranchPoint, _locate, _newton, _phase_gradient
from .harmonic import HarmonicBalance
from .problem import GROWTH_TOL, one_blas_thread

__all__ = ["analyse_branch", "refined_floquet", "MARGINAL_BAND", "AGREE", "REFINE_STEP", "REFINE_LEVELS"]

MARGINAL_BAND = 5.0  #: × growth_tol: |growth| within it is re-checked with more harmonics (module docstring)
AGREE = 0.1  #: × growth_tol: two successive harmonic levels agree when their largest growths are this close
REFINE_STEP = 5  #: harmonics added per level
REFINE_LEVELS = 3  #: at most H + 15

_BALANCES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # hb -> {H: the refined balance}


def _balance(hb: HarmonicBalance, H: int) -> HarmonicBalance:
    """``hb``'s problem, scaling and force evaluation with H harmonics (sample counts scaled when ``hb``'s were
    set above their minimum)."""
    cache = _BALANCES.setdefault(hb, {})
    if H not in cache:
        r = H / hb.H
        cache[H] = HarmonicBalance(hb.problem, H, hb.omega_ref, hb.speed_ref, n_time=int(np.ceil(hb.Nt * r)),
                                   freeplay=hb.freeplay, n_grid=int(np.ceil(hb.n_grid * r)))
    return cache[H]


def refined_floquet(hb: HarmonicBalance, y: np.ndarray, harmonics: int | None = None, *,
                    growth_tol: float = GROWTH_TOL, band: float = MARGINAL_BAND, agree: float = AGREE,
                    step: int = REFINE_STEP, levels: int = REFINE_LEVELS, newton_tol: float = 1e-10,
                    max_iter: int = 20, fr: FloquetResult | None = None, attractor: bool = False) -> FloquetResult:
    """Floquet multipliers of the orbit y of ``hb``, re-checked with more harmonics when marginal (module
    docstring).

    Parameters
    ----------
    hb, y
        The harmonic balance (H harmonics) and its orbit.
    harmonics
        H_s of Hill's method at the caller's H (None: H); each refined level adds ``step`` to both.
    growth_tol
        The stability criterion [1/s]; the band and the agreement are multiples of it.
    band, agree, step, levels
        Refine when |largest growth| ≤ ``band`` × ``growth_tol``; stop when two successive levels agree within
        ``agree`` × ``growth_tol`` [1/s]; ``levels`` refined levels at most, ``step`` harmonics apart.
    fr
        The multipliers at the caller's H when already computed.
    attractor
        The orbit is known to attract (a periodic record of the march, the independent check): every reading
        above the band's lower edge is refined too, not only those inside it (module docstring).

    Returns
    -------
    FloquetResult
        That of the level that decided (``balance_harmonics``), with ``levels`` ((H, growth), …) and
        ``converged``.
    """
    fr = floquet_multipliers(hb, y, harmonics) if fr is None else fr
    g = _marginal_growth(fr)
    hist = [(hb.H, g)]
    if not (abs(g) <= band * growth_tol or (attractor and g > -band * growth_tol)):
        return replace(fr, levels=tuple(hist))
    Hs = fr.harmonics
    best, prev, conv = fr, g, False
    U = hb.speed(y)
    for j in range(1, int(levels) + 1):
        h2 = _balance(hb, hb.H + j * step)
        y2 = resize(hb, y, h2)
        e = np.zeros(y2.size)
        e[-1] = 1.0
        y2, ok, _, _ = _newton(h2, y2, _phase_gradient(h2, y2), e, U / h2.speed_ref, newton_tol, max_iter)
        if not ok:
            break
        f2 = floquet_multipliers(h2, y2, Hs + j * step)
        g2 = _marginal_growth(f2)
        hist.append((h2.H, g2))
        best = f2
        if abs(g2 - prev) <= agree * growth_tol:
            conv = True
            break
        prev = g2
    return replace(best, levels=tuple(hist), converged=conv)


#: per period: a non-trivial multiplier with |ln|ρ|| below this is structurally neutral (a free rotation's pair, as a
#: massless store's pitch held by nothing; a symmetry), on the unit circle at every H, not a truncation artefact
NEUTRAL = 1e-8


def _marginal_growth(fr) -> float:
    """The largest Floquet growth [1/s] among the non-trivial multipliers that are not structurally neutral
    (:data:`NEUTRAL`): what decides whether a point is marginal.  -inf when every one is neutral."""
    rho = fr.nontrivial()
    keep = np.abs(np.log(np.abs(rho))) > NEUTRAL
    ex = np.delete(fr.exponent.real, fr.trivial)
    return float(ex[keep].max()) if keep.any() else -np.inf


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
               every: int = 1, refine: bool = True, levels: int = REFINE_LEVELS):
    """Floquet multipliers at every ``every``-th point (and the last), marginal ones re-checked with more
    harmonics (``refine``: at most ``levels`` levels, :func:`refined_floquet`); stability changes between analysed
    points classified and located where the growth crosses ``growth_tol``."""
    t0 = time.perf_counter()
    hb, W = branch.hb, branch.weights

    def fl(p):
        if p.floquet is None:
            p.floquet = (refined_floquet(hb, p.y, harmonics, growth_tol=growth_tol, newton_tol=tol, levels=levels)
                         if refine
                         else floquet_multipliers(hb, p.y, harmonics))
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
                   max_iter: int, stability_every: int, refine: bool = True,
                   refine_levels: int = REFINE_LEVELS) -> None:
    """A traced branch's grazing points and, with ``stability``, its Floquet stability (folds carry none;
    ``refine``: marginal points re-checked with more harmonics, at most ``refine_levels`` levels of
    :data:`REFINE_STEP`, :func:`refined_floquet`)."""
    _grazing(br, locate, tol, max_iter)
    if stability:
        _stability(br, stability_harmonics, growth_tol, locate, tol, max_iter, stability_every, refine,
                   refine_levels)
        for f in br.folds:
            f.floquet = None
