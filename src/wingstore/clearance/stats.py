"""Sampling designs and the statistics of a clearance (``docs/model.md``, freeplay clearance).

Designs (:func:`unit_samples`), points u in the unit cube mapped through each input's quantile function:

* ``random`` — independent uniform points (NumPy's PCG64 from the seed);
* ``lhs`` — a Latin hypercube (``scipy.stats.qmc.LatinHypercube``);
* ``sobol`` — R independently scrambled Sobol sequences of N/R points each (randomised quasi-Monte Carlo,
  ``scipy.stats.qmc.Sobol``, Owen scrambling); N/R a power of two.

95 % confidence intervals of a probability (:func:`probability`):

* ``random``: Wilson's score interval on the N samples;
* ``lhs``: Wilson's interval on N − 1 samples — a Latin hypercube of N points is never worse than plain sampling
  with N − 1 (Owen 1997), so the interval is conservative;
* ``sobol``: Student's t interval on the R replicate estimates (each an unbiased estimate, independent by
  their scrambles).  Where every replicate gives the same value (s = 0, e.g. no exceedance at all) the t
  interval would have zero width; the Wilson interval on all N samples is given there instead.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["unit_samples", "wilson", "probability", "quantiles", "exceedance_curve", "crossing", "saltelli", "sobol_indices", "Z95"]

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054


def unit_samples(n: int, d: int, sampler: str, seed: int, replicates: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(n, d) points in [0, 1) and the (n,) replicate number of each (0 unless ``sobol``)."""
    from scipy.stats import qmc

    d_eff = max(d, 1)
    if sampler == "random":
        u = np.random.default_rng(seed).random((n, d_eff))
        rep = np.zeros(n, dtype=np.int64)
    elif sampler == "lhs":
        u = qmc.LatinHypercube(d=d_eff, seed=np.random.default_rng(seed)).random(n)
        rep = np.zeros(n, dtype=np.int64)
    elif sampler == "sobol":
        m = n // replicates
        seeds = np.random.SeedSequence(seed).spawn(replicates)
        u = np.vstack([qmc.Sobol(d=d_eff, scramble=True, seed=np.random.default_rng(s)).random_base2(
            int(round(math.log2(m)))) for s in seeds])
        rep = np.repeat(np.arange(replicates), m)
    else:  # pragma: no cover - validated by Clearance
        raise ValueError(f"sampler: {sampler!r}")
    return u[:, :d], rep


def wilson(k, n: int, z: float = Z95):
    """Wilson's score interval of a binomial proportion k/n (k may be an array)."""
    k = np.asarray(k, float)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(np.maximum(p * (1 - p), 0.0) / n + z * z / (4 * n * n)) / den
    return np.maximum(0.0, centre - half), np.minimum(1.0, centre + half)


def _bounds(k, n: int, sampler: str, k_rep=None, m_rep=None):
    """(estimate, low, high) of P from the hit count k of n samples (arrays over the last axis of ``k_rep``:
    (R, ...) hit counts of the replicates of sizes ``m_rep``)."""
    k = np.asarray(k, float)
    if sampler == "sobol" and k_rep is not None:
        from scipy.stats import t

        pr = np.asarray(k_rep, float) / np.asarray(m_rep, float).reshape((-1,) + (1,) * (np.ndim(k_rep) - 1))
        R = pr.shape[0]
        mean = pr.mean(axis=0)
        sd = pr.std(axis=0, ddof=1)
        half = float(t.ppf(0.975, R - 1)) * sd / math.sqrt(R)
        wl, wh = wilson(k, n)
        lo = np.where(sd > 0, np.maximum(0.0, mean - half), wl)
        hi = np.where(sd > 0, np.minimum(1.0, mean + half), wh)
        return mean, lo, hi
    if sampler == "lhs" and n > 1:
        lo, hi = wilson(k * (n - 1) / n, n - 1)
        return k / n, lo, hi
    lo, hi = wilson(k, n)
    return k / n, lo, hi


def probability(hit: np.ndarray, sampler: str, replicate: np.ndarray | None = None) -> tuple[float, float, float]:
    """Estimate and 95 % interval of P(hit) from the samples' indicators (method in the module docstring)."""
    hit = np.asarray(hit, bool)
    k_rep = m_rep = None
    if sampler == "sobol" and replicate is not None:
        reps = np.unique(replicate)
        k_rep = np.array([hit[replicate == r].sum() for r in reps])
        m_rep = np.array([(replicate == r).sum() for r in reps])
    return tuple(float(v) for v in _bounds(hit.sum(), hit.size, sampler, k_rep, m_rep))


def quantiles(x: np.ndarray, qs=(0.5, 0.9, 0.99)) -> list:
    """Empirical quantiles (``inf`` entries — diverged samples — count as the largest; None where the quantile
    is one of them)."""
    x = np.sort(np.asarray(x, float))
    out = []
    for q in qs:
        v = float(np.quantile(x, q, method="inverted_cdf"))
        out.append(v if math.isfinite(v) else None)
    return out


def exceedance_curve(thresholds: np.ndarray, gaps: np.ndarray, sampler: str,
                     replicate: np.ndarray | None = None):
    """(estimate, low, high) of P(g_i* < g) at each gap of ``gaps``, from the samples' critical gaps g_i*."""
    g = np.asarray(thresholds, float)
    gaps = np.asarray(gaps, float)
    k = np.searchsorted(np.sort(g), gaps, side="left")  # #{g_i* < g}
    k_rep = m_rep = None
    if sampler == "sobol" and replicate is not None:
        reps = np.unique(replicate)
        k_rep = np.array([np.searchsorted(np.sort(g[replicate == r]), gaps, side="left") for r in reps])
        m_rep = np.array([(replicate == r).sum() for r in reps])
    return _bounds(k, g.size, sampler, k_rep, m_rep)


def crossing(thresholds: np.ndarray, sampler: str, replicate: np.ndarray | None, p_star: float) -> dict:
    """The largest gap g with P(g_i* < g) < p*, and its band, from the samples' critical gaps g_i*.

    Sample i exceeds a limit at gap g iff g > g_i* (homogeneity: its response at g is g times that at d = 1);
    P(g) is a non-decreasing step function, constant between the g_i*.  ``value`` = sup{g: P̂(g) < p*};
    ``ci_low`` = sup{g: upper bound of P(g) < p*}; ``ci_high`` = sup{g: lower bound of P(g) < p*} (None:
    beyond every sample's critical gap).
    """
    g = np.asarray(thresholds, float)
    cand = np.unique(g[np.isfinite(g)])
    if cand.size == 0:
        return {"value": None, "ci_low": None, "ci_high": None}
    est = exceedance_curve(g, np.nextafter(cand, np.inf), sampler, replicate)  # P just above each candidate

    def sup(curve):
        k = np.flatnonzero(curve >= p_star)
        return float(cand[k[0]]) if k.size else None

    return {"value": sup(est[0]), "ci_low": sup(est[2]), "ci_high": sup(est[1])}


def saltelli(n: int, d: int, seed: int) -> np.ndarray:
    """Saltelli's design (SALib, first and total orders): (n (d + 2), d) points in (0, 1)."""
    from SALib.sample import sobol as sobol_sample

    problem = {"num_vars": d, "names": [f"x{k}" for k in range(d)], "bounds": [[0.0, 1.0]] * d}
    u = sobol_sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    return np.clip(u, 1e-12, 1 - 1e-12)  # scrambled points are never 0 or 1; the clip only guards the quantiles


def sobol_indices(y: np.ndarray, names, seed: int) -> dict:
    """First-order and total Sobol indices of ``y`` on Saltelli's design (SALib), with their 95 % intervals
    (SALib's bootstrap)."""
    import warnings

    from SALib.analyze import sobol as sobol_analyze

    d = len(names)
    problem = {"num_vars": d, "names": list(names), "bounds": [[0.0, 1.0]] * d}
    y = np.asarray(y, float)
    if np.ptp(y) == 0:  # constant output: no variance to apportion
        z = [0.0] * d
        return {"inputs": list(names), "S1": z, "S1_conf": z, "ST": z, "ST_conf": z, "constant_output": True}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = sobol_analyze.analyze(problem, y, calc_second_order=False, conf_level=0.95, seed=seed)
    return {"inputs": list(names), "S1": [float(v) for v in r["S1"]], "S1_conf": [float(v) for v in r["S1_conf"]],
            "ST": [float(v) for v in r["ST"]], "ST_conf": [float(v) for v in r["ST_conf"]],
            "constant_output": False}
