"""Marginal Floquet multipliers checked under harmonic refinement (``branches.stability.refined_floquet``).

The typical section of ``test_branches`` (pitch freeplay ±1°): its branch turns at a fold (7.757 m/s) and has a
Neimark–Sacker window just above it (up to 8.626 m/s at H = 15, confirmed there by event-located integration).
At H = 3 the window is lost — its critical pair reads stable, inside the marginal band — which the refinement
must correct; at H = 8 the same point is unstable inside the band and must stay so.  The reference of every
growth is the balance re-solved at H = 30 (convergence: the genuine growths of this orbit change by < 3e-3 1/s
from H = 13 to 30, measured), independent of the refinement's levels.  Each test's docstring gives the reason of
its tolerance.
"""

import numpy as np
import pytest

from test_branches import _growth, _orbit_on, _solve_at, section_problem
from wingstore.analysis.branches import GROWTH_TOL, Branch, HarmonicBalance, branches_dataset, trace_branches
from wingstore.analysis.branches.stability import AGREE, MARGINAL_BAND, _marginal_growth, analyse_branch, refined_floquet
from wingstore.analysis.floquet import floquet_multipliers, resize


@pytest.fixture(scope="module")
def coarse():
    """The section's branch at H = 3 over 5-18 m/s (no stability yet; steps up to 0.1: 107 points)."""
    p = section_problem()
    brs, ons = trace_branches(p, (5.0, 18.0), 3, starts=("inside",), max_points=200, onset_range=(0.5, 200.0),
                              stability=False, ds_max=0.1)
    return p, brs[0], ons


def _upper(br, speed):
    """The orbit at ``speed`` on the branch's stable-side part (after its fold)."""
    return _orbit_on(br, speed, first=br.folds[0].iterations + 1)


def _reference(hb, y, H=30):
    """The largest growth of the orbit y of ``hb`` re-solved at H harmonics at its speed (``Branch.solve``)."""
    h2 = HarmonicBalance(hb.problem, H, hb.omega_ref, hb.speed_ref)
    z = Branch(hb=h2, start=None, points=[], folds=[], stop_reason="", weights=None).solve(resize(hb, y, h2))
    assert z is not None
    return _growth(h2, z)


def test_marginal_point_made_stable_by_a_low_truncation_is_corrected(coarse):
    """At 8.4 m/s, in the Neimark–Sacker window, H = 3 reads the critical pair as stable (growth -0.16 1/s: in
    the band |g| ≤ 0.25 1/s); refined (H = 8, 13, 18, Newton at the same speed) it must be unstable and converged
    (two successive levels within a tenth of the criterion) and equal to the H = 30 growth within that tenth
    plus the truncation change left above the last level (measured: +0.224, +0.198, +0.2005 at H = 8, 13, 18;
    +0.2009 at 30)."""
    _, br, _ = coarse
    y = _upper(br, 8.4)
    g3 = _growth(br.hb, y)
    assert -MARGINAL_BAND * GROWTH_TOL <= g3 < 0  # marginal and wrong: the premise
    fr = refined_floquet(br.hb, y)
    assert fr.refined and fr.converged and fr.balance_harmonics > 8
    assert [h for h, _ in fr.levels] == list(range(3, fr.balance_harmonics + 1, 5))
    g = fr.max_growth()
    assert g > GROWTH_TOL
    assert abs(g - _reference(br.hb, y)) <= 2 * AGREE * GROWTH_TOL


def test_unstable_point_in_the_band_stays_unstable(coarse):
    """The same point solved at H = 8: +0.22 1/s, in the band; refinement must keep it unstable (the H = 30
    growth within two tenths of the criterion, as above), and a stable point in the band whose growth is
    resolved (17 m/s: -0.1429 1/s at every H) must stay stable after one level, while a point outside the band
    (13 m/s, -0.454 1/s) is not refined at all."""
    _, br, _ = coarse
    hb, y = _solve_at(br, 8.4, 8, _upper(br, 8.4))
    g8 = _growth(hb, y)
    assert GROWTH_TOL < g8 <= MARGINAL_BAND * GROWTH_TOL
    fr = refined_floquet(hb, y)
    assert fr.refined and fr.converged and fr.max_growth() > GROWTH_TOL
    assert abs(fr.max_growth() - _reference(hb, y)) <= 2 * AGREE * GROWTH_TOL
    hb, y = _solve_at(br, 17.0, 8, _upper(br, 17.0))
    fr = refined_floquet(hb, y)
    assert fr.refined and fr.converged and len(fr.levels) == 2 and fr.max_growth() < 0
    assert abs(fr.max_growth() - _reference(hb, y)) <= AGREE * GROWTH_TOL
    hb, y = _solve_at(br, 13.0, 8, _upper(br, 13.0))
    fr = refined_floquet(hb, y)
    assert not fr.refined and fr.balance_harmonics == 8 and fr.max_growth() < -MARGINAL_BAND * GROWTH_TOL
    assert fr.max_growth() == floquet_multipliers(hb, y).max_growth()


def test_dataset_records_the_harmonics_of_each_verdict(coarse):
    """``analyse_branch`` on the H = 3 branch (every 2nd point): the Dataset's ``stability_harmonics`` is 3
    where the H = 3 growth lies outside the band and above 3 (refined) exactly where it lies inside; with the
    refinement the window above the fold has unstable points (the Neimark–Sacker pair), without it none (the
    low truncation's verdict, the premise)."""
    p, br, ons = coarse
    for refine in (False, True):
        for q in br.points:
            q.floquet = None
        br.bifurcations.clear()
        analyse_branch(br, True, None, GROWTH_TOL, False, 1e-10, 10, 2, refine=refine)
        ds = branches_dataset(p, [br], ons)
        n = int(ds.n_points[0])
        H = ds.stability_harmonics.values[0, :n]
        done = ds.n_unstable.values[0, :n] >= 0
        U = ds.speed_m_s.values[0, :n]
        k = br.folds[0].iterations + 1
        window = done & (np.arange(n) >= k) & (U > 7.96) & (U < 8.55)
        assert window.sum() >= 2
        unstable_window = int((ds.n_unstable.values[0, :n][window] > 0).sum())
        if not refine:
            assert (H[done] == 3).all() and not ds.stability_refined.values[0, :n].any()
            assert unstable_window == 0
            continue
        # the growth that decides: the non-trivial multipliers off the unit circle (the onset's own ρ = 1 at zero
        # amplitude, a free rotation's pair, are neutral at every H: stability.NEUTRAL)
        g3 = np.array([_marginal_growth(floquet_multipliers(br.hb, br.points[j].y)) for j in np.flatnonzero(done)])
        inside = np.abs(g3) <= MARGINAL_BAND * GROWTH_TOL
        assert (ds.stability_refined.values[0, :n][done] == inside).all()
        assert (H[done][inside] > 3).all() and (H[done][~inside] == 3).all()
        assert unstable_window == window.sum()


def test_an_attractors_unstable_reading_is_refined_outside_the_band(coarse):
    """``attractor=True`` (a marched record: the march says it attracts) refines every reading above the band's
    lower edge.  With the band narrowed to 1 × the criterion, the H = 8 point at 8.4 m/s (+0.22 1/s) lies above
    it: not refined as a branch point, refined as an attractor — to the H = 30 growth within two tenths of the
    criterion, as above (here the reading stands: the orbit is unstable, and no march would call it an
    attractor); the 13 m/s point (-0.45 1/s) lies below the lower edge and is not refined either way."""
    _, br, _ = coarse
    hb, y = _solve_at(br, 8.4, 8, _upper(br, 8.4))
    assert not refined_floquet(hb, y, band=1.0).refined
    fr = refined_floquet(hb, y, band=1.0, attractor=True)
    assert fr.refined and fr.converged and abs(fr.max_growth() - _reference(hb, y)) <= 2 * AGREE * GROWTH_TOL
    hb, y = _solve_at(br, 13.0, 8, _upper(br, 13.0))
    assert not refined_floquet(hb, y, attractor=True).refined


def test_refine_levels_bound_the_recheck(coarse):
    """``refine_levels`` caps the re-check: with one level every refined point of the H = 3 branch is decided at
    H = 8 (with the default three, the Neimark–Sacker window's points go on to 13 and 18: the premise), the
    points outside the band stay at 3; a count that is no whole number of levels is refused before any work."""
    from wingstore.analysis.branches import lco_branches
    from wingstore.config import ConfigError

    p, br, ons = coarse
    for levels in (None, 1):
        for q in br.points:
            q.floquet = None
        br.bifurcations.clear()
        analyse_branch(br, True, None, GROWTH_TOL, False, 1e-10, 10, 2,
                       **({} if levels is None else {"refine_levels": levels}))
        ds = branches_dataset(p, [br], ons)
        n = int(ds.n_points[0])
        H, refined = ds.stability_harmonics.values[0, :n], ds.stability_refined.values[0, :n]
        done = ds.n_unstable.values[0, :n] >= 0
        assert refined.any() and (H[done & ~refined] == 3).all()
        if levels is None:
            assert H[refined].max() > 8
        else:
            assert (H[refined] == 8).all()
    for bad in (-1, 1.5, 11):
        with pytest.raises(ConfigError, match="refine_levels"):
            lco_branches(p, 0.0, (5.0, 18.0), 3, refine_levels=bad)
