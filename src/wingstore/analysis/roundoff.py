"""The round-off check of a switch between attractors bisected by marching (:func:`roundoff_interval`).

Where a march from the paper's I.C.1 is aperiodic or passes near a basin boundary, which side of the large-LCO
threshold a record reads can change with the last bits of the arithmetic, so the bracket a bisection narrows
(``wingstore.analysis.transitions.march_path``, ±0.001 U/Uf in the full report) is not what the switch is known
to.  Measured on the wing, the paper model at y_s/c = 0.68, d = 1.5 (records of 0.95 and 0.98 h at 1.05 and
1.10 Uf, aperiodic): three full runs that differ only in the engine's order of arithmetic placed the switch at
1.110, 1.056 and 1.113 Uf, each with a bracket of ±0.001.

So each bisected switch is marched again from ``copies`` initial conditions that differ from the record's by
relative perturbations of 0, 1e-12, 2e-12, … (:data:`ROUNDOFF_PERTURBATION`), in one batch: at the final
bracket's two ends, at the bisection's first-round speeds, and at the two records and their neighbours whose
amplitudes lie within ``factor`` of the threshold (the jump rule's threefold change: records nearer the threshold
than that, contiguous with the switch).  The switch is known to lie above the highest speed up to which every
reading (copies and bisection) is on the lower side, and below the lowest from which every reading is on the upper
side.  When that interval is wider than the bracket it is the switch's [low, high] ("bisection (march), round-off
sensitive"), the value staying the bisection's (the middle of its bracket: the middle of the wider interval would
move with where the first round's speeds happen to fall around the bracket, by up to 0.02 U/Uf on the wing); else
the bracket stands.

The marched grid's estimates (Up from the extrapolated large-LCO records, the jump from the first threefold rise)
have the same check (:func:`grid_window`, :func:`grid_interval`): the records within two grid steps of an estimate
are marched again from the same copies, and the estimate is taken again with each copy's readings; its round-off
interval is the spread of those estimates.  Measured on the full report's grid, the large-deflection plate at y_s/c
= 0.42, d = 1.5: the grid's Up 1.052 Uf, its copies' 1.052–1.072.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ROUNDOFF_PERTURBATION", "GRID_WINDOW", "upper_side", "roundoff_interval", "grid_window", "grid_interval"]


#: relative perturbation of the initial condition between the copies of the round-off check:
#: far above the round-off of one step (1e-16) and far below any physical change of the initial condition
ROUNDOFF_PERTURBATION = 1e-12


def upper_side(amplitudes, a1: float, a2: float, large: float) -> np.ndarray:
    """Which marched amplitudes lie on the side of the upper record (amplitude a2) of a switch from a1: across
    ``large`` the class, else the nearer amplitude in log."""
    aa = np.nan_to_num(np.asarray(amplitudes, float))
    if (a1 < large) != (a2 < large):
        return (aa >= large) == (a2 >= large)
    return np.abs(np.log((aa + 1e-3) / (a2 + 1e-3))) < np.abs(np.log((aa + 1e-3) / (a1 + 1e-3)))


def roundoff_interval(recs, i: int, lo: float, hi: float, first, march, copies: int, large: float, factor: float):
    """The round-off check of the switch between records i and i+1 of ``recs`` [(speed, amplitude, branch)] bisected
    to [lo, hi] (``transitions.march_path``; ``first`` the speeds of the bisection's first round, ``march(speeds,
    perturbation=…)`` the march, ``copies`` its copies per speed): (lo, hi, how), widened to the interval where the
    perturbed copies disagree about the side (module docstring)."""
    how = "bisection (march)"
    (u1, a1, _), (u2, a2, _) = recs[i], recs[i + 1]
    near = lambda a: large / factor <= a <= large * factor  # noqa: E731
    speeds = [lo, hi, u1, u2, *first]
    j = i - 1
    while j >= 0 and near(recs[j][1]) and near(recs[j + 1][1]):
        speeds.append(recs[j][0])
        j -= 1
    j = i + 2
    while j < len(recs) and near(recs[j][1]) and near(recs[j - 1][1]):
        speeds.append(recs[j][0])
        j += 1
    speeds = np.array(sorted(set(speeds)))
    eps = ROUNDOFF_PERTURBATION * np.arange(int(copies))
    us = np.repeat(speeds, eps.size)
    upper = upper_side(march(us, perturbation=np.tile(eps, speeds.size)), a1, a2, large).reshape(speeds.size, -1)
    all_low, all_up = ~upper.any(axis=1), upper.all(axis=1)
    all_up[speeds == lo] = False  # the bisection's own readings: lo on the lower side, hi on the upper
    all_low[speeds == hi] = False
    # below the switch every reading lower, above it every reading upper: the speeds where that holds
    n_low = int(np.argmin(all_low)) if not all_low.all() else speeds.size  # leading all-lower speeds
    n_up = int(np.argmin(all_up[::-1])) if not all_up.all() else speeds.size  # trailing all-upper speeds
    low = float(speeds[n_low - 1]) if n_low else float(speeds[0])
    high = float(speeds[speeds.size - n_up]) if n_up else float(speeds[-1])
    if low >= lo and high <= hi:
        return lo, hi, how
    return min(lo, low), max(hi, high), "bisection (march), round-off sensitive"


#: grid steps either side of a grid estimate whose records its round-off check re-marches (:func:`grid_window`): Up
#: reads the last record below the large branch and the branch's first three (``lco.transition_speed``), the jump
#: the two records of its rise, and the estimate lies within half a step of one of them
GRID_WINDOW = 2


def grid_window(speeds, estimates, window: int = GRID_WINDOW) -> np.ndarray:
    """Indices of the (sorted) grid ``speeds`` within ``window`` grid steps of any finite value of ``estimates``:
    the records whose reading a marched grid estimate (:func:`grid_interval`) depends on."""
    u = np.asarray(speeds, float)
    keep = np.zeros(u.size, bool)
    for e in np.atleast_1d(np.asarray(estimates, float)):
        if np.isfinite(e):
            k = int(np.argmin(np.abs(u - e)))
            keep[max(0, k - window): k + window + 1] = True
    return np.flatnonzero(keep)


def grid_interval(speeds, amplitudes, indices, readings, estimate):
    """The round-off interval of a marched grid estimate: ``estimate(speeds, amplitudes)`` (a float or None) of the
    grid as marched and of each copy, the copy's ``readings`` (copies, len(indices)) replacing the records at
    ``indices``; returns (low, high, n_none): the extremes of the finite estimates (NaN when there is none) and how
    many of the grid and its copies gave none.

    Why.  A grid estimate (``wingstore.analysis.lco.transition_speed``: where the extrapolated large-LCO branch of
    the I.C.1 records meets zero; ``jump``: the first threefold rise onto it) reads one record per speed, and near a
    basin boundary or on an aperiodic motion which side that record lands on is a round-off draw (module
    docstring), so the grid's step is not what the estimate is known to: its copies, marched from perturbed
    initial conditions, give the spread that the arithmetic alone leaves.
    """
    u = np.asarray(speeds, float)
    a = np.asarray(amplitudes, float)
    idx = np.asarray(indices, int)
    vals = [estimate(u, a)]
    for r in np.atleast_2d(np.asarray(readings, float)):
        ac = a.copy()
        ac[idx] = r
        vals.append(estimate(u, ac))
    fin = np.array([v for v in vals if v is not None and np.isfinite(v)], float)
    n_none = len(vals) - fin.size
    if not fin.size:
        return np.nan, np.nan, n_none
    return float(fin.min()), float(fin.max()), n_none
