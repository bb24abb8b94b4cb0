"""The aircraft's batched march on its implicit-midpoint map, and the sweeps and basin maps made of it
(docs/nastran.md, freeplay studies on an imported aircraft; the map is :mod:`wingstore.nastran.aircraft_map`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config import ConfigError
from .aircraft_map import _check_positive, discrete_system, time_step

__all__ = ["AircraftMarch", "march_cases", "lco_record_metrics", "sweep", "basins", "MAX_SPRING_OVER_GAP"]

#: a march whose spring deflection exceeds this many gaps is stopped as diverged
MAX_SPRING_OVER_GAP = 1e3


@dataclasses.dataclass(frozen=True, eq=False)
class AircraftMarch:
    """Marched cases: ``spring`` (n_cases, n_samples) the spring deflection x_s [m] every ``every`` steps of
    ``dt`` [s], from t = 0; ``status`` per case ("ok" or "diverged": |x_s| above ``MAX_SPRING_OVER_GAP`` gaps or
    not finite, its record NaN from there); ``final`` (n_cases, state) the last state; ``speed``, ``gap`` per case."""

    spring: np.ndarray
    dt: float
    every: int
    status: np.ndarray
    final: np.ndarray
    speed: np.ndarray
    gap: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return np.arange(self.spring.shape[1]) * self.dt * self.every


def _solve_spring(s_lin, c, k, gap):
    """s + c f_s(s) = s_lin for the continuous freeplay law f_s (``FreeplayLaw``'s: k (s − δ) above δ, 0 inside,
    k (s + δ) below −δ), exactly, piece by piece (1 + c k > 0: one root)."""
    ck = c * k
    up = (s_lin + ck * gap) / (1 + ck)
    dn = (s_lin - ck * gap) / (1 + ck)
    return np.where(s_lin > gap, up, np.where(s_lin < -gap, dn, s_lin))


def march_cases(sysm, speeds, gaps, eta0, duration: float, *, dt: float | None = None, density: float | None = None,
                every: int = 1, systems=None) -> AircraftMarch:
    """March many cases of ``sysm`` at once by the implicit-midpoint map of :func:`discrete_system`.

    The step is ``wingstore.analysis.scheme.MidpointStep``'s, xⁿ⁺¹ = Φxⁿ + Γf with f = −a f_s(s) at the midpoint
    spring deflection s = a·½(ηⁿ + ηⁿ⁺¹): f lies along a, so the step is the scalar equation s + c f_s(s) = s_lin
    (c = ½ a·Γ_d a, s_lin the midpoint deflection of the linear step), solved exactly on the law's linear pieces —
    the same discrete solution as the reference step solved to round-off. Cases are grouped by speed (one Φ
    each), every case one (1, N) × (N, N) product a step, stacked: a case's result does not depend on the
    cases marched beside it, bit for bit.

    Parameters
    ----------
    speeds, gaps : array_like (n_cases,)
        Flight speed [m/s] and freeplay gap δ [m] of each case (broadcast together with ``eta0``'s rows).
    eta0 : array_like (n_cases, n_modes) or (n_modes,)
        Initial modal displacements (velocities and lag states zero).
    duration : float
        [s]; ``every``: keep every n-th sample.
    systems : dict, optional
        {speed: DiscreteSystem} already built (else built here with ``dt`` and ``density``).
    """
    from ..nonlinear import FreeplayLaw

    duration = _check_positive("duration", duration)
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    n = sysm.M.shape[0]
    eta0 = np.atleast_2d(np.asarray(eta0, float))
    speeds, gaps = np.broadcast_arrays(np.asarray(speeds, float).ravel(), np.asarray(gaps, float).ravel())
    m = max(speeds.size, eta0.shape[0])
    speeds, gaps = np.broadcast_to(speeds, (m,)).copy(), np.broadcast_to(gaps, (m,)).copy()
    eta0 = np.broadcast_to(eta0, (m, n))
    for name, v in (("speed", speeds), ("gap", gaps)):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise ConfigError(f"{name}: every value must be positive (got {v[~(np.isfinite(v) & (v > 0))][0]!r})")
    if eta0.shape[1] != n:
        raise ConfigError(f"eta0: {n} modal displacements a case (got {eta0.shape[1]})")
    k = float(sysm.stiffness)
    law = FreeplayLaw(stiffness=k)  # the law the branches use (GapSpring's); _solve_spring inverts it
    a = np.asarray(sysm.a, float)
    n_steps = int(math.ceil(duration / dt))
    every = int(every)
    n_rec = n_steps // every + 1
    size = n * (2 + len(sysm.rfa.lags))
    rec = np.full((m, n_rec), np.nan)
    final = np.full((m, size), np.nan)
    status = np.full(m, "ok", dtype=object)
    dis = slice(n, 2 * n)
    systems = {} if systems is None else dict(systems)
    for U in np.unique(speeds):
        idx = np.flatnonzero(speeds == U)
        sy = systems.get(float(U)) or discrete_system(sysm, float(U), dt, density)
        Phi, Gam = sy.Phi, sy.Gamma
        Ga = Gam @ a  # the state's response to a unit force along a
        c = 0.5 * float(a @ Ga[dis])
        if not 1 + c * k > 0:
            raise ConfigError(f"dt: the step's spring equation has no unique root at {U:g} m/s (1 + c k <= 0)")
        PhiT = np.ascontiguousarray(Phi.T)
        g = gaps[idx]
        X = np.zeros((idx.size, size))
        X[:, dis] = eta0[idx]
        alive = np.ones(idx.size, bool)

        def spring(X):  # x_s = a·η of each case (a row-wise sum: the same bits whatever the batch)
            return np.sum(X[:, dis] * a, axis=1)

        rec[idx, 0] = spring(X)
        for step in range(1, n_steps + 1):
            # one (1, N) @ (N, N) product a case, stacked: each case's bits do not depend on the batch's size
            Xl = np.matmul(X[:, None, :], PhiT)[:, 0]
            s_lin = 0.5 * (spring(X) + spring(Xl))
            s = _solve_spring(s_lin, c, k, g)
            fs = law.force(s, g)
            X = Xl - fs[:, None] * Ga[None, :]
            if step % every == 0:
                xs = spring(X)
                bad = ~(np.isfinite(xs) & (np.abs(xs) <= MAX_SPRING_OVER_GAP * g)) & alive
                if bad.any():
                    alive &= ~bad
                    X[bad] = 0.0
                rec[idx[alive], step // every] = xs[alive]
        final[idx[alive]] = X[alive]
        status[idx[~alive]] = "diverged"
    return AircraftMarch(spring=rec, dt=dt, every=every, status=status, final=final, speed=speeds, gap=gaps)


def lco_record_metrics(x_over_gap: np.ndarray, dt: float, window: float = 0.25) -> dict:
    """What a march's record of the spring deflection (over the gap) settles to: over its last ``window``, the
    class of ``wingstore.analysis.branches.seeding.periodicity`` (rest, periodic, aperiodic; its transient told
    apart as decaying or growing by the swing of the window before),
    the amplitude (half the peak-to-peak), the mean, the rms about the mean and the frequency [Hz] from the
    mean crossings."""
    from ..analysis.branches.seeding import periodicity

    x = np.asarray(x_over_gap, float)
    x = x[np.isfinite(x)]
    if x.size < 16:
        return dict(kind="diverged", amplitude=math.nan, mean=math.nan, rms=math.nan, frequency_hz=math.nan)
    kind, _, period, _ = periodicity(x, None, dt, window)
    start = int((1 - window) * x.size)
    w = x[start:]
    if kind == "transient":  # which way: the last window's swing against the one before it
        before = x[max(0, start - w.size):start]
        kind = "decaying" if np.ptp(w) < np.ptp(before) else "growing"
    y = w - w.mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if up.size >= 2:
        tc = up + (-y[up]) / (y[up + 1] - y[up])
        f = float((up.size - 1) / ((tc[-1] - tc[0]) * dt))
    else:
        f = math.nan
    return dict(kind=kind, amplitude=0.5 * float(np.ptp(w)), mean=float(w.mean()), rms=float(np.sqrt(np.mean(y * y))),
                frequency_hz=f if kind != "rest" else math.nan)


def _initial(sysm, x0_over_gap, gap):
    """The minimum-norm modal displacement with the spring deflected x0 gaps (as ``freeplay-lco --x0``)."""
    a = np.asarray(sysm.a, float)
    return (np.asarray(x0_over_gap, float) * gap)[:, None] * (a / float(a @ a))[None, :]


def sweep(sysm, speeds, gaps, x0_over_gap=(5.0,), duration: float = 20.0, *, dt: float | None = None,
          density: float | None = None, window: float = 0.25):
    """A sweep of the aircraft's march over speeds × gaps × initial deflections, as an xarray Dataset.

    Each case starts from the spring deflected ``x0_over_gap`` gaps along its participation (the minimum-norm
    modal displacement that gives it), marches ``duration`` [s] (:func:`march_cases`, all cases at once) and is
    measured over the last ``window`` of its record (:func:`lco_record_metrics`). Dimensions ``speed``, ``gap``,
    ``ic``; every variable has ``units`` and ``long_name``.
    """
    import xarray as xr

    speeds = np.atleast_1d(np.asarray(speeds, float))
    gaps = np.atleast_1d(np.asarray(gaps, float))
    x0 = np.atleast_1d(np.asarray(x0_over_gap, float))
    for name, v in (("speeds", speeds), ("gaps", gaps)):
        if v.size == 0 or not np.all(np.isfinite(v) & (v > 0)):
            raise ConfigError(f"{name}: every value must be positive (got {v.tolist()!r})")
    if x0.size == 0 or not np.all(np.isfinite(x0)):
        raise ConfigError(f"x0_over_gap: finite values (got {x0.tolist()!r})")
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    S, G, X = np.meshgrid(speeds, gaps, x0, indexing="ij")
    eta0 = _initial(sysm, X.ravel(), G.ravel())
    run = march_cases(sysm, S.ravel(), G.ravel(), eta0, duration, dt=dt, density=density)
    shape = S.shape
    out = {k: np.full(shape, np.nan) for k in ("amplitude", "mean", "rms", "frequency_hz")}
    kind = np.empty(shape, dtype=object)
    for i, idx in enumerate(np.ndindex(shape)):
        if run.status[i] != "ok":
            kind[idx] = "diverged"
            continue
        mtr = lco_record_metrics(run.spring[i] / G.ravel()[i], dt, window)
        kind[idx] = mtr.pop("kind")
        for k2, v in mtr.items():
            out[k2][idx] = v
    dims = ("speed", "gap", "ic")
    ds = xr.Dataset(coords={"speed": ("speed", speeds, dict(units="m/s", long_name="flight speed")),
                            "gap": ("gap", gaps, dict(units="m", long_name="freeplay gap delta")),
                            "ic": ("ic", x0, dict(units="1", long_name="initial spring deflection / gap"))})
    ds["amplitude_over_gap"] = (dims, out["amplitude"], dict(units="1", long_name="spring deflection: half the "
                                                             "peak-to-peak over the last window / gap"))
    ds["mean_over_gap"] = (dims, out["mean"], dict(units="1", long_name="mean spring deflection / gap"))
    ds["rms_over_gap"] = (dims, out["rms"], dict(units="1", long_name="spring deflection rms about its mean / gap"))
    ds["frequency_hz"] = (dims, out["frequency_hz"], dict(units="Hz", long_name="frequency from the mean crossings"))
    ds["status"] = (dims, kind.astype(str), dict(units="1", long_name="rest | periodic | decaying | growing | "
                                                 "aperiodic | diverged (wingstore.analysis.branches.seeding."
                                                 "periodicity)"))
    ds.attrs.update(duration_s=float(duration), dt_s=dt, window=float(window), n_modes=int(sysm.M.shape[0]),
                    density_kg_m3=float(density or sysm.rhoref), spring_stiffness=float(sysm.stiffness),
                    scheme="implicit midpoint, exact piecewise-linear spring (wingstore.nastran.studies)")
    return ds


def basins(sysm, speed: float, gap: float, amplitudes, modes=None, duration: float = 20.0, *,
           dt: float | None = None, density: float | None = None, window: float = 0.25, same_tol: float = 0.02):
    """The attractor reached from each point of a grid of initial amplitudes of two modes, as an xarray Dataset.

    ``modes`` (i, j): the two modal coordinates set at t = 0 (default the two in which the spring participates
    most), each over ``amplitudes`` × δ/|a_i| (so a unit amplitude of either deflects the spring by one gap);
    every point is marched ``duration`` s (:func:`march_cases`, the grid at once) and classed: ``rest``, an
    attractor index (``attractor`` ≥ 0: periodic records whose amplitude and frequency agree within
    ``same_tol`` relative are the same attractor, numbered by amplitude), or -1 (decaying, growing,
    aperiodic, diverged: ``kind`` says which).
    """
    import xarray as xr

    speed, gap = _check_positive("speed", speed), _check_positive("gap", gap)
    amp = np.atleast_1d(np.asarray(amplitudes, float))
    if amp.size == 0 or not np.all(np.isfinite(amp)):
        raise ConfigError(f"amplitudes: finite values (got {amp.tolist()!r})")
    a = np.asarray(sysm.a, float)
    n = a.size
    if modes is None:
        modes = tuple(int(i) for i in np.argsort(-np.abs(a))[:2])
    if len(modes) != 2 or not all(0 <= int(i) < n for i in modes) or modes[0] == modes[1]:
        raise ConfigError(f"modes: two distinct mode indices in [0, {n - 1}] (got {modes!r})")
    i, j = (int(v) for v in modes)
    if a[i] == 0 or a[j] == 0:
        raise ConfigError(f"modes: the spring does not deflect in mode {i if a[i] == 0 else j}")
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    A1, A2 = np.meshgrid(amp, amp, indexing="ij")
    eta0 = np.zeros((A1.size, n))
    eta0[:, i] = A1.ravel() * gap / abs(a[i])
    eta0[:, j] = A2.ravel() * gap / abs(a[j])
    run = march_cases(sysm, speed, gap, eta0, duration, dt=dt, density=density)
    kinds, amps, freqs = [], np.full(A1.size, np.nan), np.full(A1.size, np.nan)
    for c in range(A1.size):
        if run.status[c] != "ok":
            kinds.append("diverged")
            continue
        mtr = lco_record_metrics(run.spring[c] / gap, dt, window)
        kinds.append(mtr["kind"])
        amps[c], freqs[c] = mtr["amplitude"], mtr["frequency_hz"]
    att = np.full(A1.size, -1, np.int64)
    found = []  # (amplitude, frequency) of each attractor
    for c in np.flatnonzero(np.array(kinds) == "periodic"):
        for q, (fa, ff) in enumerate(found):
            if abs(amps[c] / fa - 1) <= same_tol and abs(freqs[c] / ff - 1) <= same_tol:
                att[c] = q
                break
        else:
            found.append((amps[c], freqs[c]))
            att[c] = len(found) - 1
    order = np.argsort([f[0] for f in found]) if found else np.array([], int)
    remap = np.full(len(found) + 1, -1)
    remap[order] = np.arange(len(found))
    att = np.where(att >= 0, remap[att], -1)
    kind_arr = np.array(kinds, dtype=object)
    att = np.where(kind_arr == "rest", -2, att)
    shape = A1.shape
    dims = ("amplitude_1", "amplitude_2")
    ds = xr.Dataset(coords={
        "amplitude_1": ("amplitude_1", amp, dict(units="1",
                                                 long_name=f"initial mode {i} displacement x |a_{i}| / gap")),
        "amplitude_2": ("amplitude_2", amp, dict(units="1",
                                                 long_name=f"initial mode {j} displacement x |a_{j}| / gap"))})
    ds["attractor"] = (dims, att.reshape(shape), dict(units="1", long_name="attractor index by amplitude (>= 0), "
                                                      "-2 rest, -1 none settled (see kind)"))
    ds["kind"] = (dims, kind_arr.reshape(shape).astype(str), dict(units="1", long_name="rest | periodic | "
                                                                  "decaying | growing | aperiodic | diverged"))
    ds["amplitude_over_gap"] = (dims, amps.reshape(shape), dict(units="1", long_name="settled spring deflection, "
                                                                "half the peak-to-peak / gap"))
    ds["frequency_hz"] = (dims, freqs.reshape(shape), dict(units="Hz", long_name="settled frequency"))
    srt = [found[q] for q in order]
    ds["attractor_amplitude_over_gap"] = ("attractor_index", np.array([f[0] for f in srt], float),
                                          dict(units="1", long_name="each attractor's amplitude / gap"))
    ds["attractor_frequency_hz"] = ("attractor_index", np.array([f[1] for f in srt], float),
                                    dict(units="Hz", long_name="each attractor's frequency"))
    ds.attrs.update(speed_m_s=speed, gap_m=gap, modes=[i, j], duration_s=float(duration), dt_s=dt,
                    n_modes=int(n), density_kg_m3=float(density or sysm.rhoref))
    return ds
