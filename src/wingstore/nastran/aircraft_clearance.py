"""Freeplay clearance of an imported aircraft's spring: the clearance package's designs and estimators with the
aircraft's batched march as the evaluator (docs/nastran.md, freeplay studies on an imported aircraft)."""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError
from .aircraft_map import _check_positive, time_step
from .aircraft_march import _initial, lco_record_metrics, march_cases

__all__ = ["clearance"]


def _as_distribution(name: str, value):
    from ..clearance.spec import Distribution

    if isinstance(value, Distribution):
        return value
    v = _check_positive(name, value)
    return Distribution(name="uniform", params=(("low", v), ("high", v)))


def clearance(sysm, gap, limit: float, *, speeds=None, speed=None, samples: int = 32, sampler: str = "lhs",
              seed: int = 0, p_star: float = 0.05, x0_over_gap: float = 5.0, duration: float = 20.0,
              dt: float | None = None, density: float | None = None, window: float = 0.25):
    """Freeplay clearance of the aircraft's spring: the probability of an LCO above ``limit`` and the allowable
    freeplay, as an xarray Dataset — the sampling designs and estimators of ``wingstore.clearance.stats`` with
    the aircraft's march (:func:`march_cases`) as the evaluator.

    Parameters
    ----------
    gap : Distribution or float
        The freeplay gap δ [m or rad] (``wingstore.clearance.spec.Distribution``; a number: a point mass).
    limit : float
        The largest acceptable LCO amplitude of the spring deflection (half its peak-to-peak) [m or rad].
    speeds : array_like, optional
        Flight speeds [m/s], each a column of its own (the samples' gaps the same at every speed); or
    speed : Distribution, optional
        an uncertain flight speed, drawn with the gap (one column).
    samples, sampler, seed
        The design (``wingstore.clearance.stats.unit_samples``: ``lhs``, ``random`` or ``sobol``).
    p_star : float
        The allowable freeplay is the largest gap g with P(LCO amplitude > limit at gap g) < p_star.
    x0_over_gap, duration, window
        Each sample marches from the spring deflected ``x0_over_gap`` gaps, ``duration`` s, measured over the last
        ``window`` of its record (:func:`lco_record_metrics`). A record still growing or diverged counts as
        above any limit; one decaying or at rest as no LCO.

    Notes
    -----
    The freeplay law is homogeneous of degree one in (x_s, δ) and the start is given in gaps, so a sample's
    amplitude over its gap does not depend on the gap: sample i exceeds the limit at gap g iff g > g_i* =
    limit / (its amplitude over the gap), and the allowable freeplay is ``wingstore.clearance.stats.crossing`` of
    the g_i* (as ``wingstore clearance``'s ``allowable = "homogeneity"``).
    """
    import xarray as xr

    from ..clearance.spec import SAMPLERS
    from ..clearance.stats import crossing, probability, unit_samples

    limit = _check_positive("limit", limit)
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler: unknown sampler {sampler!r} (known: {', '.join(SAMPLERS)})")
    if not (isinstance(samples, (int, np.integer)) and samples >= 2):
        raise ConfigError(f"samples: an integer >= 2 (got {samples!r})")
    if not 0 < float(p_star) < 1:
        raise ConfigError(f"p_star: must lie in (0, 1) (got {p_star!r})")
    if (speeds is None) == (speed is None):
        raise ConfigError("speeds: give the fixed speeds or an uncertain speed (one of them)")
    gap_d = _as_distribution("gap", gap)
    if gap_d.support()[0] <= 0:
        raise ConfigError("gap: the distribution must stay positive (its support reaches 0)")
    replicates = 1
    if sampler == "sobol":
        replicates = 4
        if samples % replicates or (samples // replicates) & (samples // replicates - 1):
            raise ConfigError(f"samples: with sobol a multiple of 4 with a power of two a replicate (got {samples})")
    if speed is not None:
        speed_d = _as_distribution("speed", speed)
        if speed_d.support()[0] <= 0:
            raise ConfigError("speed: the distribution must stay positive")
        u, rep = unit_samples(int(samples), 2, sampler, int(seed), replicates)
        g = gap_d.ppf(u[:, 0])
        cols = [speed_d.ppf(u[:, 1])]
        col_names = np.array([math.nan])
    else:
        fixed = np.atleast_1d(np.asarray(speeds, float))
        if fixed.size == 0 or not np.all(np.isfinite(fixed) & (fixed > 0)):
            raise ConfigError(f"speeds: every value must be positive (got {fixed.tolist()!r})")
        u, rep = unit_samples(int(samples), 1, sampler, int(seed), replicates)
        g = gap_d.ppf(u[:, 0])
        cols = [np.full(g.size, v) for v in fixed]
        col_names = fixed
    dt = time_step(sysm) if dt is None else _check_positive("dt", dt)
    n = g.size
    S = np.concatenate(cols)
    G = np.tile(g, len(cols))
    run = march_cases(sysm, S, G, _initial(sysm, np.full(S.size, float(x0_over_gap)), G), duration,
                      dt=dt, density=density)
    amp = np.full(S.size, np.nan)
    kind = np.empty(S.size, dtype=object)
    for c in range(S.size):
        if run.status[c] != "ok":
            kind[c] = "diverged"
            continue
        m = lco_record_metrics(run.spring[c] / G[c], dt, window)
        kind[c], amp[c] = m["kind"], m["amplitude"]
    unbounded = np.isin(kind, ("growing", "diverged", "aperiodic"))
    none = np.isin(kind, ("rest", "decaying"))
    amp_over_gap = np.where(unbounded, np.inf, np.where(none, 0.0, amp))
    critical = np.where(amp_over_gap > 0, limit / np.where(amp_over_gap > 0, amp_over_gap, 1.0), np.inf)
    critical = np.where(np.isinf(amp_over_gap), 0.0, critical)
    hit = amp_over_gap * G > limit
    shape = (len(cols), n)
    p = np.array([probability(h, sampler, rep) for h in hit.reshape(shape)])
    allow = [crossing(c, sampler, rep, float(p_star)) for c in critical.reshape(shape)]
    nan = lambda v: math.nan if v is None else float(v)  # noqa: E731
    ds = xr.Dataset(coords={"column": ("column", col_names, dict(units="m/s", long_name="fixed flight speed of "
                                                                 "the column (NaN: the speed is uncertain)")),
                            "sample": ("sample", np.arange(n), dict(units="1", long_name="sample index"))})
    cs = ("column", "sample")
    ds["gap_m"] = ("sample", g, dict(units="m", long_name="the sample's freeplay gap delta (m or rad)"))
    ds["speed_m_s"] = (cs, S.reshape(shape), dict(units="m/s", long_name="the sample's flight speed"))
    ds["replicate"] = ("sample", rep, dict(units="1", long_name="scrambled Sobol replicate (0 otherwise)"))
    ds["amplitude_over_gap"] = (cs, amp_over_gap.reshape(shape),
                                dict(units="1", long_name="settled LCO amplitude (half the peak-to-peak) of the "
                                     "spring deflection / gap (0: none, inf: growing or diverged)"))
    ds["amplitude_m"] = (cs, (amp_over_gap * G).reshape(shape),
                         dict(units="m", long_name="settled LCO amplitude of the spring deflection (m or rad)"))
    ds["kind"] = (cs, kind.reshape(shape).astype(str), dict(units="1", long_name="what the record settled to "
                                                             "(lco_record_metrics)"))
    ds["critical_gap_m"] = (cs, critical.reshape(shape), dict(units="m", long_name="smallest gap at which the "
                                                              "sample's LCO exceeds the limit (homogeneity)"))
    for j, (key, what) in enumerate((("probability", "estimate"), ("probability_ci_low", "95 % interval, low"),
                                     ("probability_ci_high", "95 % interval, high"))):
        ds[key] = ("column", p[:, j], dict(units="1", long_name=f"P(LCO amplitude > limit): {what}"))
    for key in ("value", "ci_low", "ci_high"):
        ds[f"allowable_gap_{key}_m"] = ("column", np.array([nan(a[key]) for a in allow]),
                                        dict(units="m", long_name=f"allowable freeplay: the largest gap with P < "
                                                                  f"p_star ({key}; NaN: beyond every sample)"))
    ds.attrs.update(limit=limit, p_star=float(p_star), sampler=sampler, seed=int(seed), samples=int(samples),
                    gap_distribution=f"{gap_d.name} {dict(gap_d.params)}", x0_over_gap=float(x0_over_gap),
                    duration_s=float(duration), dt_s=dt, n_modes=int(sysm.M.shape[0]),
                    density_kg_m3=float(density or sysm.rhoref))
    if speed is not None:
        ds.attrs["speed_distribution"] = f"{speed_d.name} {dict(speed_d.params)}"
    return ds
