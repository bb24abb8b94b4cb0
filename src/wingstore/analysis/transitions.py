"""The paper's transitions read from the LCO branches: Up, the jump speeds and the β(0) thresholds.

The marched study (``wingstore.analysis.lco``: :func:`~wingstore.analysis.lco.transition_speed`,
:func:`~wingstore.analysis.lco.jump`) samples these on a grid of speeds or initial conditions, so
they are known to a grid step.  The continuation (``wingstore.analysis.branches``, seeded from
marched attractors by ``wingstore.analysis.seeding``) gives the branches themselves, with their
Floquet stability, folds and bifurcations; the transitions are read from them here, each with the
interval it is known to (docs/conventions.md defines the marched estimates they stand beside).

Stability along a branch
------------------------
A point's stability is known where its Floquet multipliers were computed (``n_unstable`` ≥ 0); the
points between two analysed points take their status when both agree and no fold or located
bifurcation lies between them; otherwise the change lies between the two analysed points and is
placed at the located event (a fold, a bifurcation) between them when there is one, else at the
middle of the two, with half their distance as its uncertainty.

Up
--
The stable large-amplitude set is the stable points with w_tip rms ≥ ``large`` (1 h,
``wingstore.analysis.lco.LARGE_AMPLITUDE``: the plate-limited LCO).  Its lowest-speed point U_lo lies
on one stable stretch of one branch.  Followed down in speed:

* when the stretch ends there — a fold, a loss of stability or the end of the branch — the large LCO
  exists (or is stable) down to U_lo only: Up = U_lo (the fold's speed when a fold ends it), known to
  the end's location;
* when the stretch goes on, stable, below ``large`` (the amplitude falls continuously, as from a
  supercritical Hopf point), Up is the large branch extrapolated to zero amplitude: the chord of A(U)
  through the large points within ``fit_span`` (× Uf) above U_lo, kept between U_lo and the lowest speed
  of the stretch (the marched rule's bounds: a flat, saturated branch would otherwise extrapolate far below
  both); its uncertainty is half the spread of the chords over half and twice
  ``fit_span``.

Jump
----
A march from a small initial condition (I.C.1) stays on a small attractor while one exists: the rest
state below the onset of the linearisation about it (``onset_speed_m_s``) and the stable branch points
below ``large``.  Their speed intervals, joined where they overlap or touch (within ``join`` × Uf),
form the small set reached from the lowest speed; the jump is its upper end, provided a stable large
LCO exists just above it (else no jump is found).  Along the march's path (:func:`march_path`) a switch whose
small stable stretch ends (a fold, a loss of stability) is not placed at that end when a march is given: past it
the march may be on an attractor that no periodic branch point represents, so the switch is marched between the
two marched records.  A switch so bisected is marched again from perturbed copies of the initial condition
(``copies``), and where they disagree about the side it is given the interval they span, not the bisection's
bracket (:func:`march_path`): which side an aperiodic record near 1 h reads is decided by the last bits.

β(0) threshold
--------------
The basin boundary along the β(0) axis (``wingstore.analysis.basins``: initial conditions β(0), all
else zero): the first β(0) from which the march reaches the plate-limited LCO (w_tip rms ≥ ``large``),
refined by bisection from a marched bracket, each round marching ``per_round`` values inside the
bracket at once (one batch of the engine), until the bracket is narrower than ``tol``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .lco import LARGE_AMPLITUDE
from .roundoff import roundoff_interval, upper_side

__all__ = ["Transition", "point_stability", "stable_stretches", "up_from_branches", "jump_from_branches", "march_path",
           "path_transitions", "seeded_wing_branches", "march_speeds", "beta0_threshold"]


@dataclass(frozen=True, kw_only=True)
class Transition:
    """A transition with the interval it is known to.

    ``value`` (None: none found) lies in [``low``, ``high``]; ``how`` says what fixes it (``fold``,
    ``stability``, ``branch end``, ``extrapolated``, ``onset``, ``bisection`` or why none was found).
    """

    value: float | None
    low: float = math.nan
    high: float = math.nan
    how: str = ""

    @property
    def uncertainty(self) -> float:
        """Half the width of [low, high] (NaN when none was found)."""
        return 0.5 * (self.high - self.low) if self.value is not None else math.nan

    def scaled(self, factor: float) -> "Transition":
        """The same transition with ``value``, ``low`` and ``high`` times ``factor`` (e.g. 1/Uf)."""
        if self.value is None:
            return self
        return Transition(value=self.value * factor, low=self.low * factor, high=self.high * factor, how=self.how)


@dataclass(frozen=True, kw_only=True)
class _End:
    speed: float
    low: float
    high: float
    how: str
    amplitude: float = math.nan  #: w_tip rms / h of the last point before the end


def _events(ds, b: int):
    """(speed, amplitude, kind) of the folds and located bifurcations of branch ``b``."""
    out = []
    for name, kind in (("fold", "fold"), ("bifurcation", "stability")):
        if f"{name}_branch" not in ds:
            continue
        sel = np.asarray(ds[f"{name}_branch"].values) == b
        for u, a in zip(np.asarray(ds[f"{name}_speed_m_s"].values)[sel],
                        np.asarray(ds[f"{name}_w_tip_rms_over_h"].values)[sel]):
            out.append((float(u), float(a), kind))
    return out


def _between(U, A, i: int, j: int, events):
    """The events lying between points i < j of a branch: amplitude between theirs and speed within the speed
    travelled along the points from i to j (a fold is a speed extremum, beyond both points' speeds), with a
    margin of a tenth; the nearest to the chord's midpoint first."""
    travel = float(np.abs(np.diff(U[i: j + 1])).sum())
    lo_a, hi_a = sorted((A[i], A[j]))
    mu, ma = max(0.1 * travel, 1e-9), max(0.1 * (hi_a - lo_a), 1e-12)
    lo_u, hi_u = min(U[i], U[j]) - travel, max(U[i], U[j]) + travel
    found = [e for e in events if lo_u - mu <= e[0] <= hi_u + mu and lo_a - ma <= e[1] <= hi_a + ma]
    mid = 0.5 * (U[i] + U[j])
    return sorted(found, key=lambda e: abs(e[0] - mid))


def point_stability(ds, b: int) -> np.ndarray:
    """Status of every point of branch ``b``: 1 stable, 0 unstable, -1 unknown (module docstring)."""
    n = int(ds["n_points"].values[b])
    U = np.asarray(ds["speed_m_s"].values[b, :n], float)
    A = np.asarray(ds["w_tip_rms_over_h"].values[b, :n], float)
    known = np.asarray(ds["n_unstable"].values[b, :n]) >= 0
    st = np.where(known, np.asarray(ds["stable"].values[b, :n]).astype(int), -1)
    ev = _events(ds, b)
    idx = np.flatnonzero(known)
    if idx.size == 0:
        return st
    for i, j in zip(idx[:-1], idx[1:]):
        if j > i + 1 and st[i] == st[j] and not _between(U, A, i, j, ev):
            st[i + 1: j] = st[i]
    for lo, hi, ref in ((0, idx[0], idx[0]), (idx[-1] + 1, n, idx[-1])):  # the ends: the nearest analysed point
        if hi > lo and not _between(U, A, min(lo, ref), max(hi - 1, ref), ev):
            st[lo:hi] = st[ref]
    return st


def _end_of(U, A, st, k: int, step: int, ev, stop_reason: str) -> _End:
    """How the stable stretch ending at point ``k`` (going in direction ``step`` along the branch) ends."""
    n = U.size
    j = k + step
    if j < 0 or j >= n:
        return _End(speed=U[k], low=U[k], high=U[k], how=f"branch end ({stop_reason})" if stop_reason else
                    "branch end")
    while 0 <= j < n and st[j] == -1:
        j += step
    if j < 0 or j >= n:  # unknown to the end: between the last stable point and the branch's end
        j -= step
    i0, i1 = sorted((k, j))
    e = _between(U, A, i0, i1, ev)
    if e:
        u, _, kind = e[0]
        return _End(speed=u, low=u, high=u, how=kind)
    lo, hi = sorted((U[k], U[j]))
    return _End(speed=0.5 * (lo + hi), low=lo, high=hi, how="stability")


def _small_end(U, A, st, top: int, stretch, seg, ev, stop) -> _End:
    """How a run ``seg`` of small stable points (inside the stable ``stretch``) ends at its fastest point."""
    i, j = stretch
    if top in (i, j):  # the stable stretch ends there: a fold, a loss of stability or the branch's end
        if i == j:
            step = 1 if top + 1 < U.size and (top == 0 or U[top + 1] >= U[top - 1]) else -1
        else:
            step = 1 if top == j else -1
        end = _end_of(U, A, st, top, step, ev, stop)
        if end.how.startswith("branch end") or end.speed < U[top]:
            return _End(speed=U[top], low=U[top], high=max(end.high, U[top]), how=end.how)
        return end
    k, m = seg
    if (top == m and m < j) or (top == k and k > i):  # rises on, stable, onto the large branch: no jump
        return _End(speed=U[top], low=U[top], high=U[top], how="continuous rise")
    folds = [e[0] for e in ev if e[2] == "fold"]  # it turns back in speed inside the stable stretch: a fold
    if folds:
        u = min(folds, key=lambda v: abs(v - U[top]))
        if abs(u - U[top]) <= abs(U[min(top + 1, U.size - 1)] - U[max(top - 1, 0)]) + 1e-12:
            return _End(speed=u, low=min(u, U[top]), high=max(u, U[top]), how="fold")
    return _End(speed=U[top], low=U[top], high=U[top], how="fold")


def stable_stretches(ds, b: int):
    """Maximal runs of stable points of branch ``b``: [(first, last)] point indices along the branch."""
    st = point_stability(ds, b)
    out, k = [], 0
    while k < st.size:
        if st[k] != 1:
            k += 1
            continue
        j = k
        while j + 1 < st.size and st[j + 1] == 1:
            j += 1
        out.append((k, j))
        k = j + 1
    return out


def _branch(ds, b):
    n = int(ds["n_points"].values[b])
    return (np.asarray(ds["speed_m_s"].values[b, :n], float), np.asarray(ds["w_tip_rms_over_h"].values[b, :n], float),
            str(ds["stop_reason"].values[b]) if "stop_reason" in ds else "")


def up_from_branches(ds, flutter_speed: float, large: float = LARGE_AMPLITUDE, fit_span: float = 0.1) -> Transition:
    """Up [m/s] from the branches of :func:`~wingstore.analysis.branches.lco_branches` (module docstring).

    ``flutter_speed`` [m/s] scales ``fit_span`` (a fraction of Uf).  Returns a :class:`Transition` in m/s
    (``value`` None when no stable point reaches ``large``).
    """
    best = None
    for b in range(ds.sizes.get("branch", 0)):
        U, A, stop = _branch(ds, b)
        for i, j in stable_stretches(ds, b):
            big = [k for k in range(i, j + 1) if A[k] >= large]
            if big:
                k = min(big, key=lambda q: U[q])
                if best is None or U[k] < best[2]:
                    best = (b, (i, j), U[k], k)
    if best is None:
        return Transition(value=None, how=f"no stable LCO reaches {large:g} h")
    b, (i, j), u_lo, k = best
    U, A, stop = _branch(ds, b)
    ev = _events(ds, b)
    st = point_stability(ds, b)
    # which way along the branch the speed falls from k
    down = [s for s in (-1, 1) if 0 <= k + s < U.size and U[k + s] < U[k]]
    if not down:
        end = _end_of(U, A, st, k, -1 if k == i else 1, ev, stop) if k in (i, j) else \
            _End(speed=u_lo, low=u_lo, high=u_lo, how="branch end")
        return Transition(value=u_lo, low=min(end.low, u_lo), high=u_lo, how=end.how)
    s = down[0]
    nxt = k + s
    if not (i <= nxt <= j):  # the stable stretch ends below U_lo's point: its end is the transition
        end = _end_of(U, A, st, k, s, ev, stop)
        v = min(end.speed, u_lo) if end.how in ("fold", "stability") else u_lo
        return Transition(value=v, low=min(end.low, v), high=max(min(end.high, u_lo), v), how=end.how)
    # the stretch continues, stable, below `large`: extrapolate the large branch to A = 0
    q = nxt
    while i <= q + s <= j:
        q += s
    floor = float(U[min(range(min(q, nxt), max(q, nxt) + 1), key=lambda r: U[r])])
    other = -s  # the large points, going up in speed from k

    def chord(span):
        pts = [k]
        r = k + other
        while i <= r <= j and U[r] <= u_lo + span * flutter_speed and A[r] >= large:
            pts.append(r)
            r += other
        if len(pts) < 2 and i <= k + other <= j:
            pts.append(k + other)
        if len(pts) < 2:
            return u_lo
        uu, aa = U[pts], A[pts]
        slope, icpt = np.polyfit(uu, aa, 1)
        x = -icpt / slope if slope > 0 else u_lo
        return float(min(max(x, floor), u_lo))

    vals = [chord(f * fit_span) for f in (0.5, 1.0, 2.0)]
    spread = 0.5 * (max(vals) - min(vals))
    v = vals[1]
    return Transition(value=v, low=v - spread, high=v + spread, how="extrapolated")


def jump_from_branches(ds, flutter_speed: float, large: float = LARGE_AMPLITUDE, join: float = 0.01,
                       speed_min: float | None = None) -> Transition:
    """The jump speed [m/s]: the upper end of the small attractors reached from the lowest speed (module
    docstring), or ``value`` None when no stable large LCO lies above it.  ``speed_min`` [m/s]: the lowest speed
    (default the Dataset's ``speed_min_m_s``); ``join`` × ``flutter_speed``: the gap across which two intervals
    of small attractors count as one."""
    lo_range = float(ds.attrs.get("speed_min_m_s", np.nan)) if speed_min is None else float(speed_min)
    intervals = []  # (lo, hi, End at hi)
    onset = float(ds["onset_speed_m_s"]) if "onset_speed_m_s" in ds else math.nan
    if math.isfinite(onset):
        intervals.append((-math.inf, onset, _End(speed=onset, low=onset, high=onset, how="onset")))
    large_stable = []
    for b in range(ds.sizes.get("branch", 0)):
        U, A, stop = _branch(ds, b)
        ev = _events(ds, b)
        st = point_stability(ds, b)
        for i, j in stable_stretches(ds, b):
            large_stable += [U[k] for k in range(i, j + 1) if A[k] >= large]
            # runs of small points within the stretch
            k = i
            while k <= j:
                if A[k] >= large:
                    k += 1
                    continue
                m = k
                while m + 1 <= j and A[m + 1] < large:
                    m += 1
                seg = np.arange(k, m + 1)
                top = int(seg[np.argmax(U[seg])])
                ulo = float(U[seg].min())
                end = _small_end(U, A, st, top, (i, j), (k, m), ev, stop)
                intervals.append((ulo, float(U[top]), end))
                k = m + 1
    if not intervals:
        return Transition(value=None, how="no small attractor")
    intervals.sort(key=lambda t: t[0])
    reach = lo_range if math.isfinite(lo_range) else intervals[0][0]
    end = None
    tol = join * flutter_speed
    for lo, hi, e in intervals:
        if lo <= reach + tol and (end is None or hi > reach):
            end, reach = e, hi
    if end is None:
        return Transition(value=None, how="no small attractor at the lowest speed")
    if not any(u >= end.speed - tol for u in large_stable):
        return Transition(value=None, how="no stable large LCO above the small attractors")
    return Transition(value=end.speed, low=end.low, high=end.high, how=end.how)


def seeded_wing_branches(model, gap_ratio: float, speed_range, seed_speeds, harmonics: int = 4, *,
                         max_points: int = 60, duration: float = 20.0, ics=(1,), runs=None):
    """Branches seeded from a march of the wing ``model`` only (no Hopf-started branch, no Floquet stability):
    what :func:`march_path` needs, at a fraction of :func:`~wingstore.analysis.branches.lco_branches`' cost.

    The march at ``seed_speeds`` [m/s] from the paper's ``ics`` (``seeding.march_wing``), each periodic
    attractor refined and continued both ways within ``speed_range`` (``seeding.seeded_branches``, at most
    ``max_points`` points each way), the onset of the rest point (``branches.onset``); returns the Dataset of
    ``lco_branches`` (``branches.branches_dataset`` with the marched records, ``seeding.add_march``).  ``runs``:
    that march, done already (``seeding.marched_runs``; e.g. several wings' in one batch)."""
    from .branches import branches_dataset, onset, wing_problem
    from .seeding import add_march, march_wing, seeded_branches

    problem = wing_problem(model, gap_ratio)
    lo, hi = (float(v) for v in speed_range)
    onsets = {"engaged": onset(problem, "engaged")}
    if runs is None:
        runs = march_wing(model, gap_ratio, seed_speeds, ics, duration)
    new, orbits, bands = seeded_branches(problem, runs, harmonics, (lo, hi), stability=False, max_points=max_points)
    for br in new:  # the points inside the range (as lco_branches keeps them)
        br.points = [p for p in br.points if lo <= br.hb.speed(p.y) <= hi]
        br.folds = [f for f in br.folds if lo <= br.hb.speed(f.y) <= hi]
    ds = branches_dataset(problem, new, onsets)
    ds.attrs.update(speed_min_m_s=lo, speed_max_m_s=hi)
    return add_march(ds, orbits, bands)


def march_speeds(config, *, store_span: float, gap_ratio: float, ic: int = 1, duration: float = 10.0):
    """The ``march`` callable of :func:`march_path` for the wing: w_tip rms / h (``wingstore.analysis.lco``, the
    sweep's metric) of records from the paper's I.C. ``ic`` at the given speeds [m/s], marched in one batch;
    ``perturbation`` (one per speed) scales the initial condition by 1 + it (the round-off check's copies)."""
    from ..config import Case, InitialCondition
    from .lco import lco_metrics
    from .simulate import simulate

    base = InitialCondition.paper(ic)

    def march(speeds, perturbation=None):
        eps = np.zeros(len(speeds)) if perturbation is None else np.asarray(perturbation, float)
        ics = [base if e == 0 else base.scaled(1 + e) for e in eps]
        cases = [Case(store_span=store_span, speed=float(u), gap_ratio=gap_ratio, ic=c) for u, c in zip(speeds, ics)]
        return lco_metrics(simulate(cases, config=config, duration=duration)).w_tip_rms_over_h

    return march


def beta0_threshold(config, *, store_span: float, speed: float, gap_ratio: float, bracket, tol: float = 0.01,
                    per_round: int = 7, duration: float = 10.0, large: float = LARGE_AMPLITUDE,
                    max_rounds: int = 6) -> Transition:
    """The first β(0) [deg] (all else zero) from which the march reaches the plate-limited LCO, refined inside
    ``bracket`` = (β_lo, β_hi) — a small-attractor β(0) and a large-attractor one, e.g. the marched grid's jump
    interval (module docstring).  Returns a :class:`Transition` in degrees: ``value`` the bracket's middle,
    [``low``, ``high``] the final bracket (the last small and the first large value)."""
    from ..config import Case, InitialCondition
    from .lco import lco_metrics
    from .simulate import simulate

    lo, hi = (float(v) for v in bracket)
    if not lo < hi:
        raise ValueError(f"bracket: need lo < hi (got {lo:g}, {hi:g})")
    rounds = 0
    while hi - lo > tol and rounds < max_rounds:
        betas = np.linspace(lo, hi, per_round + 2)[1:-1]
        cases = [Case(store_span=store_span, speed=speed, gap_ratio=gap_ratio,
                      ic=InitialCondition(beta_deg=float(b), name=f"beta0={b:g}")) for b in betas]
        a = np.nan_to_num(lco_metrics(simulate(cases, config=config, duration=duration)).w_tip_rms_over_h)
        big = np.flatnonzero(a >= large)
        if big.size:  # the first large value and the small one before it
            k = int(big[0])
            hi = float(betas[k])
            if k > 0:
                lo = float(betas[k - 1])
        else:
            lo = float(betas[-1])
        rounds += 1
    return Transition(value=0.5 * (lo + hi), low=lo, high=hi, how="bisection")


# --------------------------------------------------------------------------------------------- the marched path


def _nearest_point(U, A, u0, a0) -> int:
    return int(np.nanargmin(np.abs(U - u0) / max(abs(u0), 1e-9) + np.abs(np.log((A + 1e-6) / (a0 + 1e-6)))))


def _reach(ds, b: int, u0: float, a0: float, up: bool) -> _End:
    """:func:`_reach_end` with the amplitude of the stretch's last point."""
    e, q = _reach_end(ds, b, u0, a0, up)
    return replace(e, amplitude=float(_branch(ds, b)[1][q]))


def _reach_end(ds, b: int, u0: float, a0: float, up: bool):
    """How far in speed (``up`` or down) the stable stretch of branch ``b`` through the point nearest (u0, a0)
    goes: a fold (the speed turns back), a loss of stability or the branch's end."""
    U, A, stop = _branch(ds, b)
    st = point_stability(ds, b)
    ev = _events(ds, b)
    k = _nearest_point(U, A, u0, a0)
    steps = [s for s in (-1, 1) if 0 <= k + s < U.size and (U[k + s] > U[k]) == up]
    if not steps:
        return _End(speed=U[k], low=U[k], high=U[k], how=f"branch end ({stop})" if stop else "branch end"), k
    s = steps[0]
    q = k
    while 0 <= q + s < U.size and st[q + s] != 0 and ((U[q + s] > U[q]) == up):
        q += s
    if 0 <= q + s < U.size and st[q + s] != 0:  # the speed turns back: a fold
        folds = [e[0] for e in ev if e[2] == "fold"]
        u = min(folds, key=lambda v: abs(v - U[q])) if folds else U[q]
        if abs(u - U[q]) > abs(U[q + s] - U[q - s if 0 <= q - s < U.size else q]) + 1e-12:
            u = U[q]
        return _End(speed=u, low=min(u, U[q]), high=max(u, U[q]), how="fold"), q
    return _end_of(U, A, st, q, s, ev, stop), q


def _branch_bracket(ds, lower, upper, gap: float):
    """The switch between two marched records (speed, amplitude, branch) read off the branches alone (no march):
    from where the lower record's stable stretch ends (going up; the rest state's onset) to where the upper record's
    begins (going down), or, across a gap wider than ``gap`` [m/s] between the two, from the first up to the upper
    record (:func:`march_path`).  Returns (low, high, how)."""
    (u1, a1, b1), (u2, a2, b2) = lower, upper
    lo, hi, how = u1, u2, "between marched speeds"
    if b1 >= 0:
        e = _reach(ds, b1, u1, a1, up=True)
        if e.speed < hi:
            hi, how = max(e.high, lo), e.how
    elif a1 == 0.0 and "onset_speed_m_s" in ds and u1 <= float(ds["onset_speed_m_s"]) < hi:
        hi, how = float(ds["onset_speed_m_s"]), "onset"
    if b2 >= 0:
        e = _reach(ds, b2, u2, a2, up=False)
        if e.speed > lo:
            if e.low > hi + gap:
                # a gap: the lower record's attractor stops (at hi) below where the upper record's orbit becomes
                # stable; in between the march is on another attractor (a torus or chaos past a Neimark-Sacker
                # point, or an orbit no seed refined), whose class decides: the switch lies from hi up to u2
                lo, hi, how = hi, u2, "between marched speeds"
            else:
                lo = min(e.low, hi)
    return lo, hi, how


def march_path(ds, flutter_speed: float, ic: str = "IC1", march=None, large: float = LARGE_AMPLITUDE,
               tol: float = 0.002, per_round: int = 5, max_rounds: int = 3, copies: int = 0,
               factor: float = 3.0):
    """The attractor a march from ``ic`` reaches at each speed, from the seeded branches' marched records
    (``lco_branches(..., seed=True)``: dimension ``marched``) and the branches between them.

    At each marched speed the record lies on a branch (``marched_branch``, its refined amplitude) or on none
    (rest, or an attractor no seed refined: the record's amplitude; diverged records are left out).  Where two
    neighbouring records differ as the marched rules see it (one below ``large`` and one above, or a threefold
    change onto a large LCO), the switch lies between the speed where the lower record's stable stretch ends (going
    up) and where the upper record's begins (going down), within the two speeds.  When the first ends below the
    second by more than ``tol`` (a gap: neither orbit is stable in between, so the march is on another attractor
    there, quasi-periodic or chaotic past a Neimark–Sacker point, or an orbit no seed refined), the switch lies
    anywhere from the first's end up to the upper record's speed.  That is the bracket without a ``march``; with
    one, the switch is marched over the two records' whole interval, since the branches can place it wrongly either
    way.  Past the lower stretch's end the march may go on, on such an attractor, even where the upper orbit is
    stable — measured on the wing, I.C.1, the full run's seeds: converged model, y_s/c = 0.68, d = 0.5, the small
    LCO loses stability at 1.002 Uf and the large one is stable from ~1.02 Uf; at d = 1.0 the small branch folds at
    1.002 Uf, where the large one is stable; in both the march stays on a small non-periodic motion (0.25–0.31 h
    and 0.5–0.6 h, in 10 s and in 40 s records) up to 1.030 Uf and is on the large LCO from 1.035 Uf.  And below
    that end the lower branch itself may cross ``large``: paper model, 0.68, d = 2.0, the march's amplitude rises
    through 1 h at 1.055 Uf on the branch of the 1.05 Uf record, which stays stable to ~1.09 Uf.
    ``march(speeds) -> w_tip rms / h``
    of a march from ``ic`` at those speeds, when given, narrows it by bisection (``per_round`` speeds a round, at
    most ``max_rounds`` rounds, until narrower than ``tol`` × ``flutter_speed``), each speed counted on the side
    whose amplitude it is nearer (in log).

    Round-off check of a bisected switch (``copies`` > 0, with a ``march`` that takes ``perturbation``): the switch
    is marched again from perturbed copies of the initial condition, and where they disagree about the side it is
    given the interval their readings span (``how`` "bisection (march), round-off sensitive"), its value staying
    the bisection's (``wingstore.analysis.roundoff``).

    Returns (records, switches): records [(speed, amplitude, branch)] by speed and, between records i and i+1 on
    different attractors, ``switches[i]`` a :class:`Transition` of the switch speed [m/s].
    """
    sel = np.asarray(ds["marched_ic"].values).astype(str) == ic
    U = np.asarray(ds["marched_speed_m_s"].values, float)[sel]
    kind = np.asarray(ds["marched_kind"].values).astype(str)[sel]
    br = np.asarray(ds["marched_branch"].values, int)[sel]
    a_rec = np.asarray(ds["marched_w_tip_rms_over_h"].values, float)[sel]
    a_hb = np.asarray(ds["marched_hb_w_tip_rms_over_h"].values, float)[sel]
    o = np.argsort(U)
    recs = []
    for k in o:
        if kind[k] == "diverged":  # stopped by the engine: no attractor to place on the path
            continue
        b = int(br[k]) if kind[k] == "periodic" and br[k] >= 0 else -1
        a = a_hb[k] if b >= 0 and math.isfinite(a_hb[k]) else (0.0 if kind[k] == "rest" else np.nan_to_num(a_rec[k]))
        recs.append((float(U[k]), float(a), b))
    switches = {}
    for i in range(len(recs) - 1):
        (u1, a1, b1), (u2, a2, b2) = recs[i], recs[i + 1]
        # a switch that the marched rules see: across `large`, or a threefold change onto a large LCO (records
        # of one attractor family may lie on separately continued branches)
        hi_a, lo_a = max(a1, a2), min(a1, a2)
        if (a1 < large) == (a2 < large) and not (hi_a >= large and hi_a >= 3.0 * max(lo_a, 1e-300)):
            continue
        if march is None:
            lo, hi, how = _branch_bracket(ds, (u1, a1, b1), (u2, a2, b2), tol * flutter_speed)
        else:
            # the march decides over the two records' whole interval: past the lower stretch's end it may go on, on
            # an attractor that no branch point represents (a torus past a Neimark-Sacker point, chaos, a small
            # motion about the gap), and below it the lower branch itself may cross `large`
            lo, hi, how = u1, u2, "between marched speeds"
        first = None  # the speeds of the bisection's first round
        if march is not None and hi - lo > tol * flutter_speed:
            for _ in range(max_rounds):
                us = np.linspace(lo, hi, per_round + 2)[1:-1]
                first = us if first is None else first
                k2 = np.flatnonzero(upper_side(march(us), a1, a2, large))
                if k2.size:
                    hi = float(us[k2[0]])
                    lo = float(us[k2[0] - 1]) if k2[0] > 0 else lo
                else:
                    lo = float(us[-1])
                how = "bisection (march)"
                if hi - lo <= tol * flutter_speed:
                    break
        value = 0.5 * (lo + hi) if how not in ("fold", "stability", "onset") else hi
        if first is not None and copies > 0:  # the bisection's value, the interval its round-off check finds
            lo, hi, how = roundoff_interval(recs, i, lo, hi, first, march, copies, large, factor)
        switches[i] = Transition(value=value, low=lo, high=hi, how=how)
    return recs, switches


def path_transitions(ds, flutter_speed: float, ic: str = "IC1", march=None, large: float = LARGE_AMPLITUDE,
                     fit_span: float = 2 / 29, factor: float = 3.0, tol: float = 0.002, copies: int = 0) -> dict:
    """Up and the jump [m/s] by the marched rules (``wingstore.analysis.lco``, docs/conventions.md) applied to
    the continuous path of :func:`march_path` instead of a grid.

    * Up: the path's run of speeds, contiguous up to the highest, with amplitude ≥ ``large``.  When it starts
      at a switch (the march jumps onto it), Up is that switch; when its branch crosses ``large`` continuously,
      Up is the branch's chord over ``fit_span`` × Uf above the crossing (the full grid's three points)
      extrapolated to zero amplitude, kept between the crossing and the lowest speed the path is on that
      branch (the marched rule's bounds), with half the spread of the chords over half and twice the span as
      its uncertainty.
    * The jump: the first switch onto an amplitude ≥ ``large`` and ≥ ``factor`` times the one before.

    ``tol``, ``march`` and ``copies`` (the round-off check of each bisected switch): as :func:`march_path`.
    Returns {"up": Transition, "jump": Transition, "records": ..., "switches": ...} (speeds in m/s).
    """
    recs, sw = march_path(ds, flutter_speed, ic, march, large, tol=tol, copies=copies, factor=factor)
    out = {"records": recs, "switches": sw}
    jump = Transition(value=None, how="no jump onto a large LCO")
    for i in range(len(recs) - 1):
        a1, a2 = recs[i][1], recs[i + 1][1]
        if i in sw and a2 >= large and a2 >= factor * max(a1, 1e-300):
            jump = sw[i]
            break
    out["jump"] = jump
    if not recs or recs[-1][1] < large:
        out["up"] = Transition(value=None, how="the march is not on a large LCO at the highest speed")
        return out
    s = len(recs) - 1
    while s > 0 and recs[s - 1][1] >= large:  # the large run up to the top (rises within it do not end it)
        s -= 1
    if s > 0 and (s - 1) in sw and recs[s][2] >= 0:
        e = _reach(ds, recs[s][2], recs[s][0], recs[s][1], up=False)
        # a continuous rise: the record below is on the same branch, or the branch ends (going down) below 1 h
        # between the two records; otherwise the march jumps onto the large LCO at the switch
        continuous = recs[s - 1][2] == recs[s][2] or (e.amplitude < large and e.speed >= recs[s - 1][0] - 1e-9)
        if not continuous:
            out["up"] = sw[s - 1]
            return out
    elif s > 0 and (s - 1) in sw:
        out["up"] = sw[s - 1]
        return out
    # on one branch across `large` (or from the lowest speed): extrapolate that branch
    b = recs[s][2]
    if b < 0:
        out["up"] = Transition(value=recs[s][0], low=recs[max(s - 1, 0)][0], high=recs[s][0],
                               how="no branch through the record")
        return out
    U, A, _ = _branch(ds, b)
    st = point_stability(ds, b)
    k = _nearest_point(U, A, recs[s][0], recs[s][1])
    lo_end = _reach(ds, b, recs[s][0], recs[s][1], up=False)
    floor = lo_end.speed
    # the stable points of the branch below and above the record, ordered by speed
    pts = [q for q in range(U.size) if st[q] != 0 and U[q] >= floor - 1e-9]
    run = _contiguous(pts, k)
    uu, aa = U[run], A[run]
    o = np.argsort(uu)
    uu, aa = uu[o], aa[o]
    big = aa >= large
    if not big.any():
        out["up"] = Transition(value=recs[s][0], low=recs[s][0], high=recs[s][0], how="extrapolated")
        return out
    u_cross = float(uu[np.argmax(big)])

    def chord(span):
        m = big & (uu <= u_cross + span * flutter_speed)
        if m.sum() < 2:
            m = big & (uu <= np.sort(uu[big])[:2].max())
        if m.sum() < 2:
            return u_cross
        slope, icpt = np.polyfit(uu[m], aa[m], 1)
        x = -icpt / slope if slope > 0 else u_cross
        return float(min(max(x, floor), u_cross))

    vals = [chord(f * fit_span) for f in (0.5, 1.0, 2.0)]
    spread = 0.5 * (max(vals) - min(vals))
    out["up"] = Transition(value=vals[1], low=vals[1] - spread, high=vals[1] + spread, how="extrapolated")
    return out


def _contiguous(indices, k):
    """The run of consecutive integers in ``indices`` that holds ``k`` (or the nearest)."""
    if not indices:
        return [k]
    idx = sorted(indices)
    k = min(idx, key=lambda q: abs(q - k))
    lo = hi = idx.index(k)
    while lo > 0 and idx[lo - 1] == idx[lo] - 1:
        lo -= 1
    while hi + 1 < len(idx) and idx[hi + 1] == idx[hi] + 1:
        hi += 1
    return idx[lo: hi + 1]
