"""Seeded branches: marched attractors continued both ways in speed, and the march's part of the Dataset.

Steps 4 and 5 of ``wingstore.analysis.branches.seeding``'s docstring: :func:`continue_both_ways` traces the branch
through a seed, :func:`seeded_branches` does the whole (records classified, seeds refined, continued, analysed),
:func:`add_march` and :func:`march_to_dict` put the records and bands into the branches' Dataset and its dict.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from .continuation import Branch, BranchPoint, _advance, _amplitude, _newton, _phase_gradient, _tangent
from .harmonic import HarmonicBalance
from .onset import Onset
from .problem import GROWTH_TOL, BranchProblem, one_blas_thread
from .seeding import (SAME_TOL, Band, MarchedOrbit, _canonical, _features, _Known, _odd, periodicity, same_orbit_on,
                      seed_orbit)
from .stability import REFINE_LEVELS, analyse_branch, refined_floquet

__all__ = ["continue_both_ways", "seeded_branches", "wing_lyapunov", "add_march", "march_to_dict"]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------- continuation


@one_blas_thread
def continue_both_ways(hb: HarmonicBalance, y: np.ndarray, speed_range, *, known=(), max_points: int = 200,
                       ds_max: float = 0.05, min_amplitude: float = 1e-3, newton_tol: float = 1e-10,
                       max_iter: int = 10, start: Onset | None = None, **advance) -> Branch:
    """Continue the orbit y of ``hb`` up and down in speed (``seeding``'s docstring, step 4); ``known``: earlier branches
    (or their precomputed forms) the continuation stops on.  ``max_points`` bounds each direction."""
    t0 = time.perf_counter()
    lo, hi = map(float, speed_range)
    U0 = hb.speed(y)
    e = np.zeros(y.size)
    e[-1] = 1.0
    y, ok, it0, J = _newton(hb, y, _phase_gradient(hb, y), e, U0 / hb.speed_ref, newton_tol, 3 * max_iter)
    if not ok:
        raise RuntimeError("continue_both_ways: the seed does not converge")
    A = max(1.0, _amplitude(hb, y))
    W = np.concatenate([np.full(hb.size, 1.0 / A**2), [1 / 0.2**2, (U0 / (hi - lo)) ** 2]])
    t = _tangent(J, e, W)
    known = [k if isinstance(k, _Known) else _Known(branch=k) for k in known]
    seed_F = _features(hb, y)
    seed_om = hb.omega(y)
    nF = max(np.linalg.norm(seed_F), 1e-300)

    def watcher():
        prev, count = [y], [0]

        def watch(p):
            a, prev[0] = prev[0], p.y
            count[0] += 1
            # through zero amplitude (a Hopf point of a rest state; beyond it the same orbits shifted by half a
            # period): the oscillating parts of consecutive points point opposite ways
            if float(a[hb.n: hb.size] @ p.y[hb.n: hb.size]) < 0:
                return "zero_amplitude"
            Ua, Up = hb.speed(a), hb.speed(p.y)
            # back through the seed's speed on the seed: the branch is a closed curve (an isola)
            if count[0] > 5 and (Ua - U0) * (Up - U0) <= 0 and Ua != Up:
                t_ = (U0 - Ua) / (Up - Ua)
                Fi = _features(hb, a) + t_ * (_features(hb, p.y) - _features(hb, a))
                if np.linalg.norm(Fi - seed_F) <= 0.02 * nF and abs(hb.omega(p.y) / seed_om - 1) < 0.02:
                    return "closed"
            for j, k in enumerate(known):
                if same_orbit_on(k, hb, p.y) is not None:
                    return f"joins branch {k.index if k.index >= 0 else j}"
            return None

        return watch

    halves = []
    n_total = it0
    for sign in (1.0, -1.0):
        Wd = W.copy()
        first = BranchPoint(y=y.copy(), tangent=sign * t, iterations=it0)
        pts, folds, stop, n_it = _advance(hb, first, Wd, (lo, hi), max_points=max_points, ds_max=ds_max,
                                          newton_tol=newton_tol, max_iter=max_iter, min_amplitude=min_amplitude,
                                          watch=watcher(), **advance)
        n_total += n_it
        halves.append((pts, folds, stop, Wd))
        if stop == "closed":
            break
    up_pts, up_folds, up_stop, W_up = halves[0]
    if len(halves) == 2:
        dn_pts, dn_folds, dn_stop, W_dn = halves[1]
    else:
        dn_pts, dn_folds, dn_stop, W_dn = [halves[0][0][0]], [], "closed", W_up
    nd = len(dn_pts)
    points = []
    for q in reversed(dn_pts):  # the lower half backwards, tangents turned to point up the branch
        points.append(BranchPoint(y=q.y, tangent=-q.tangent, iterations=q.iterations, kind=q.kind))
    points += up_pts[1:]
    folds = []
    for f in dn_folds:  # after down-point i  ->  after merged point nd-2-i
        folds.append(BranchPoint(y=f.y, tangent=-f.tangent, iterations=nd - 2 - f.iterations, kind="fold"))
    folds.reverse()
    for f in up_folds:
        f.iterations = nd - 1 + f.iterations
        folds.append(f)
    Wm = np.minimum(W_up, W_dn)
    if start is None:
        start = Onset(about="seeded", speed=U0, frequency_hz=seed_om / (2 * np.pi),
                      message=f"seeded at {U0:.4g} m/s, {seed_om / (2 * np.pi):.4g} Hz")
    reason = "closed" if up_stop == "closed" else f"lower end: {dn_stop}; upper end: {up_stop}"
    return Branch(hb=hb, start=start, points=points, folds=folds, stop_reason=reason, weights=Wm,
                  seconds=time.perf_counter() - t0, newton_iterations=n_total)


# --------------------------------------------------------------------------------------------- the whole


_ADVANCE_KEYS = ("ds_min", "max_amplitude_over_h", "target_iterations", "max_turn", "locate_folds")


@one_blas_thread
def seeded_branches(problem: BranchProblem, runs, harmonics: int = 15, speed_range=(18.0, 34.0), *, known=(),
                    stability: bool = True, stability_harmonics: int | None = None, stability_every: int = 1,
                    growth_tol: float | None = None, locate: bool = True, lyapunov=None, max_points: int = 200,
                    min_amplitude: float = 1e-3, refine_levels: int = REFINE_LEVELS, **continuation):
    """Branches continued from the periodic attractors of the marched ``runs`` (``seeding.MarchedRun``),
    ``seeding``'s docstring.

    Parameters
    ----------
    known
        Branches already traced (the Hopf-started ones): a seed on one of them is not continued again, and a
        seeded continuation stops where it runs onto one.
    lyapunov
        ``lyapunov(runs) -> [(λ, standard error, class), …]`` for the records of speeds with no periodic
        attractor (``wingstore.analysis.lco`` classes); None: those are marked ``quasi-periodic/chaotic``.
    refine_levels
        Most levels of the marginal re-check (``stability.refined_floquet``), on the branches and the seeds.
    continuation
        ``ds_max``, ``newton_tol``, ``max_iter``, ``n_time``, ``freeplay`` and the step controls of
        :func:`~wingstore.analysis.branches.continue_branch`.

    Returns
    -------
    (branches, orbits, bands): the new :class:`~wingstore.analysis.branches.Branch` list (start ``seeded``), the
    :class:`MarchedOrbit` of every run, the :class:`Band` list.
    """
    growth_tol = GROWTH_TOL if growth_tol is None else growth_tol
    tol = continuation.get("newton_tol", 1e-10)
    it = continuation.get("max_iter", 10)
    hb_kw = {k: continuation[k] for k in ("n_time", "freeplay") if k in continuation}
    adv = {k: continuation[k] for k in _ADVANCE_KEYS if k in continuation}
    odd = _odd(problem)
    orbits = []
    for r in runs:
        if r.status != "ok" or r.final_state is None:
            orbits.append(MarchedOrbit(run=r, kind="diverged"))
            continue
        kind, p, T, rms = periodicity(r.tip_over_h, r.beta_deg, r.dt)
        orbits.append(MarchedOrbit(run=r, kind=kind, crossings=p, period=T, w_tip_rms_over_h=rms,
                                   frequency_hz=1 / T if T > 0 else math.nan))
    known = [k if isinstance(k, _Known) else _Known(branch=k, index=i) for i, k in enumerate(known)]
    n0 = len(known)
    new = []
    for o in sorted((o for o in orbits if o.kind == "periodic"), key=lambda o: (o.run.speed, o.run.ic)):
        hb, y, msg = seed_orbit(problem, o.run.speed, o.run.final_state, o.period, harmonics, newton_tol=tol,
                                samples=o.run.xi if abs(o.run.dt - problem.system(o.run.speed).dt) <= 1e-12 * o.run.dt
                                else None, **hb_kw)
        o.message = msg
        if y is None:
            log.info("march %s at %.4g m/s: %s", o.run.ic, o.run.speed, msg)
            continue
        y = _canonical(hb, y, odd)
        o.hb, o.y = hb, y
        on = next((k.index for k in known if same_orbit_on(k, hb, y) is not None), None)
        if on is not None:
            o.branch = on
            continue
        br = continue_both_ways(hb, y, speed_range, known=known, max_points=max_points, newton_tol=tol, max_iter=it,
                                min_amplitude=min_amplitude, ds_max=continuation.get("ds_max", 0.05), **adv)
        analyse_branch(br, stability, stability_harmonics, growth_tol, locate, tol, it, stability_every,
                       refine_levels=refine_levels)
        new.append(br)
        o.branch, o.seeded = n0 + len(new) - 1, True
        known.append(_Known(branch=br, index=o.branch))
        log.info("seeded branch %d from %s at %.4g m/s: %d points, %s", o.branch, o.run.ic, o.run.speed,
                 len(br.points), br.stop_reason)
    if stability:
        done = []  # (speed, features, ω, result): records of one speed on the same orbit share its analysis
        for o in orbits:
            if o.y is not None:
                U, F, om = o.hb.speed(o.y), _features(o.hb, o.y), o.hb.omega(o.y)
                fr = next((r for u, f, w, r in done if u == U and abs(w / om - 1) <= SAME_TOL
                           and np.linalg.norm(f - F) <= SAME_TOL * max(np.linalg.norm(F), 1e-300)), None)
                if fr is None:
                    # the march found it: an unstable reading is checked
                    fr = refined_floquet(o.hb, o.y, stability_harmonics, growth_tol=growth_tol, newton_tol=tol,
                                         levels=refine_levels, attractor=True)
                    done.append((U, F, om, fr))
                o.floquet_growth = float(np.log(np.abs(fr.nontrivial())).max() * o.hb.omega(o.y) / (2 * np.pi))
                o.floquet_harmonics, o.floquet_refined = fr.balance_harmonics, fr.refined
    return new, orbits, _bands(orbits, lyapunov)


def _bands(orbits, lyapunov) -> list:
    speeds = sorted({o.run.speed for o in orbits})
    by = {U: [o for o in orbits if o.run.speed == U] for U in speeds}
    moving = ("aperiodic", "transient")
    free = [U for U in speeds if not any(o.kind == "periodic" for o in by[U]) and any(o.kind in moving
                                                                                      for o in by[U])]
    todo = [o for U in free for o in by[U] if o.kind in moving]
    if todo:
        res = lyapunov([o.run for o in todo]) if lyapunov is not None else [(math.nan, math.nan,
                                                                            "quasi-periodic/chaotic")] * len(todo)
        for o, (lam, err, cls) in zip(todo, res):
            o.lyapunov, o.lyapunov_error, o.classification = float(lam), float(err), str(cls)
    bands = []
    k = 0
    while k < len(speeds):
        if speeds[k] not in free:
            k += 1
            continue
        j = k
        while j + 1 < len(speeds) and speeds[j + 1] in free:
            j += 1
        members = [o for U in speeds[k: j + 1] for o in by[U] if o.kind in moving]
        classes = {o.classification for o in members}
        if not classes & {"chaotic", "quasi-periodic", "quasi-periodic/chaotic"}:
            k = j + 1  # the Lyapunov run settled (decayed, periodic) or stayed transient: no band
            continue
        kind = "chaotic" if "chaotic" in classes else "quasi-periodic" if "quasi-periodic" in classes else \
            "quasi-periodic/chaotic"
        lam = [o.lyapunov for o in members if math.isfinite(o.lyapunov)]
        bands.append(Band(speed_lo=speeds[k], speed_hi=speeds[j], kind=kind,
                          lyapunov_max=max(lam) if lam else math.nan))
        k = j + 1
    return bands


def wing_lyapunov(model, gap_ratio: float, duration: float, plate_nonlinearity: bool = True):
    """The ``lyapunov`` callable of :func:`seeded_branches` for the wing: the runs marched again with the exponent
    (``simulate(lyapunov=True)``, the same speeds and initial conditions) and classified by ``lco``'s rule."""
    from ...config import Case, InitialCondition, Integrator
    from ...paper import INITIAL_CONDITION_VALUES
    from ..lco import lco_metrics
    from ..simulate import simulate

    ics = {v.name: v for v in map(InitialCondition.paper, INITIAL_CONDITION_VALUES)}
    span = float(model.config.store.span_fraction) if model.has_store else None

    def run(runs):
        cases = [Case(store_span=span, speed=r.speed, gap_ratio=gap_ratio, ic=ics[r.ic]) for r in runs]
        hist = simulate(cases, config=model.config, integrator=Integrator(plate_nonlinearity=plate_nonlinearity),
                        duration=duration, lyapunov=True)
        m = lco_metrics(hist)
        return list(zip(m.lyapunov, m.lyapunov_error, m.classification))

    return run


def add_march(ds, orbits, bands):
    """The marched records (dimension ``marched``) and the bands without a periodic attractor (``band``) added to
    the Dataset of :func:`~wingstore.analysis.branches.branches_dataset`."""
    def a(u, ln):
        return dict(units=u, long_name=ln)

    def col(f, dtype=float):
        return np.array([f(o) for o in orbits], dtype=dtype)

    def hb_out(o, key):
        return o.hb.outputs(o.y)[key] if o.y is not None else math.nan

    m = ("marched",)
    ds["marched_speed_m_s"] = (m, col(lambda o: o.run.speed), a("m/s", "speed of the marched record"))
    ds["marched_ic"] = (m, col(lambda o: o.run.ic, object), a("1", "initial condition of the marched record"))
    ds["marched_kind"] = (m, col(lambda o: o.kind, object),
                          a("1", "rest | periodic | aperiodic | diverged (last quarter of the record)"))
    ds["marched_crossings"] = (m, col(lambda o: o.crossings, np.int64),
                               a("1", "upward mean-crossings of w_tip per period (periodic records)"))
    ds["marched_w_tip_rms_over_h"] = (m, col(lambda o: o.w_tip_rms_over_h),
                                      a("1", "w_tip rms / h of the record's last quarter (about zero)"))
    ds["marched_frequency_hz"] = (m, col(lambda o: o.frequency_hz),
                                  a("Hz", "1 / period of the record's Poincare returns (periodic records)"))
    ds["marched_branch"] = (m, col(lambda o: o.branch, np.int64),
                            a("1", "branch the refined orbit lies on (-1: none, not seeded)"))
    ds["marched_seeded"] = (m, col(lambda o: o.seeded, bool), a("1", "that branch was continued from this record"))
    ds["marched_hb_w_tip_rms_over_h"] = (m, col(lambda o: hb_out(o, "w_tip_rms_over_h")),
                                         a("1", "w_tip rms / h of the refined (harmonic-balance) orbit"))
    ds["marched_hb_frequency_hz"] = (m, col(lambda o: hb_out(o, "frequency_hz")),
                                     a("Hz", "frequency of the refined orbit"))
    ds["marched_floquet_growth_1_s"] = (m, col(lambda o: o.floquet_growth),
                                        a("1/s", "largest non-trivial Floquet growth of the refined orbit"))
    ds["marched_floquet_harmonics"] = (m, col(lambda o: o.floquet_harmonics, np.int64),
                                       a("1", "H of the balance that gave that growth (-1: none)"))
    ds["marched_floquet_refined"] = (m, col(lambda o: o.floquet_refined, bool),
                                     a("1", "the growth fell in the marginal band and was re-solved with more "
                                            "harmonics"))
    ds["marched_lyapunov_1_s"] = (m, col(lambda o: o.lyapunov),
                                  a("1/s", "largest Lyapunov exponent (records of speeds with no periodic attractor)"))
    ds["marched_class"] = (m, col(lambda o: o.classification, object),
                           a("1", "lco class of the Lyapunov run (records of speeds with no periodic attractor)"))
    ds["marched_message"] = (m, col(lambda o: o.message, object), a("1", "how the seed went"))
    b = ("band",)
    ds["band_speed_lo_m_s"] = (b, np.array([x.speed_lo for x in bands], float),
                               a("m/s", "lowest grid speed of a band with no periodic attractor"))
    ds["band_speed_hi_m_s"] = (b, np.array([x.speed_hi for x in bands], float), a("m/s", "highest grid speed"))
    ds["band_kind"] = (b, np.array([x.kind for x in bands], object),
                       a("1", "chaotic | quasi-periodic | quasi-periodic/chaotic (Lyapunov exponent)"))
    ds["band_lyapunov_max_1_s"] = (b, np.array([x.lyapunov_max for x in bands], float),
                                   a("1/s", "largest Lyapunov exponent in the band"))
    return ds


def march_to_dict(ds) -> dict:
    """The CLI's view of the marched records and bands (empty when the Dataset has none)."""
    if "marched_speed_m_s" not in ds:
        return {}
    rows = []
    for i in range(ds.sizes["marched"]):
        def num(k):
            v = float(ds[k].values[i])
            return v if math.isfinite(v) else None

        rows.append({"speed_m_s": num("marched_speed_m_s"), "ic": str(ds["marched_ic"].values[i]),
                     "kind": str(ds["marched_kind"].values[i]), "branch": int(ds["marched_branch"].values[i]),
                     "w_tip_rms_over_h": num("marched_w_tip_rms_over_h"), "frequency_hz": num("marched_frequency_hz"),
                     "hb_w_tip_rms_over_h": num("marched_hb_w_tip_rms_over_h"),
                     "hb_frequency_hz": num("marched_hb_frequency_hz"),
                     "floquet_growth_1_s": num("marched_floquet_growth_1_s"),
                     "floquet_harmonics": (int(ds["marched_floquet_harmonics"].values[i])
                                           if "marched_floquet_harmonics" in ds else -1),
                     "lyapunov_1_s": num("marched_lyapunov_1_s")})
    bands = [{"speed_lo_m_s": float(ds["band_speed_lo_m_s"].values[j]),
              "speed_hi_m_s": float(ds["band_speed_hi_m_s"].values[j]), "kind": str(ds["band_kind"].values[j])}
             for j in range(ds.sizes.get("band", 0))]
    return {"marched": rows, "bands": bands}
