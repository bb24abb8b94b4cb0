"""Limit-cycle metrics of time histories (``docs/model.md``, outputs).

Transient removal: the first ``transient`` fraction of each record (default 0.5)
is discarded.  On the rest:

* rms (the paper's amplitude: root mean square about zero), peak, and mean;
* dominant frequency: peak of the Hann-windowed FFT of the de-meaned signal,
  refined by parabolic interpolation of the log-magnitude;
* classification rule (stated, testable), with r1…r4 the rms of the window's
  four quarters:
  - ``diverged``: the engine stopped the case (or a sample is not finite): no LCO metric (NaN,
    ``null`` in JSON), and a validity that says so;
  - ``too-short``: the window holds fewer than :data:`MIN_PERIODS` periods of the
    first wing/store mode (or fewer than 16 samples): no class, and no LCO metric
    (NaN, ``null`` in JSON);
  - ``decayed``: still decaying at the end (r4 < 0.7 r3 and r3 < 0.7 r2), or the
    wing-tip rms over h < 1e-4 (a transient overshoot that settles onto a
    smaller LCO is not "decayed");
  - ``growing``: still growing (r4 > 1.4 r3 and r3 > 1.4 r2): not yet a limit cycle;
  - ``chaotic``: the largest Lyapunov exponent (when computed) is positive beyond twice its
    standard error and above ``wingstore.analysis.lyapunov.CHAOS_FLOOR``;
  - ``periodic``: upward mean-crossings (Poincaré section ẇ > 0) exist and their
    peak amplitudes vary by < 5 % (coefficient of variation);
  - ``quasi-periodic``: the exponent (when computed) is zero within its uncertainty and the
    spectrum's two strongest lines are incommensurate (no ratio p/q with q <= 6 within
    the frequency resolution);
  - ``quasi-periodic/chaotic`` otherwise (not told apart without the exponent).

Validity (:func:`validity`): von Kármán theory is for moderate rotations; a peak tip
deflection beyond :data:`MAX_TIP_OVER_CHORD` of the root chord (mode-1 slopes beyond
0.13 rad for this plate) is flagged (for the large-deflection plate: beyond
:data:`MAX_TIP_OVER_CHORD_LARGE_DEFLECTION`, the range it was checked over), and so is a store pitch beyond the slender-body
theory's small-angle range (:data:`MAX_STORE_PITCH_DEG`); a peak that is not finite is out of range.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import math

import numpy as np
import scipy.fft

from .simulate import TimeHistories

__all__ = ["LCOMetrics", "lco_metrics", "dominant_frequency", "transition_speed", "jump", "poincare_points",
           "LARGE_AMPLITUDE", "ONSET_AMPLITUDE", "branch_amplitude",
           "spectrum", "validity", "MIN_PERIODS", "MAX_TIP_OVER_CHORD", "MAX_TIP_OVER_CHORD_LARGE_DEFLECTION",
           "MAX_STORE_PITCH_DEG", "CLASSES"]

#: fewest periods of the first wing/store mode an analysis window must hold
MIN_PERIODS = 3.0
#: peak tip deflection over root chord beyond which von Kármán theory (moderate rotations) is flagged:
#: at w_tip = 0.1 c the first plate mode's largest slope is 0.13 rad (sin θ ≈ θ to 0.3 %, the dropped
#: curvature terms O(θ²) ≈ 2 %); 0.1 c is 26 h for the paper's plate
MAX_TIP_OVER_CHORD = 0.1
#: the same limit for the large-deflection plate: the range over which its sixth-order reduced model was checked
#: against a full geometrically nonlinear solve of the plate (within 1.8 % at 0.2 c); beyond it the dropped
#: O(q⁸) energy and O(q⁴) mass terms are unverified
MAX_TIP_OVER_CHORD_LARGE_DEFLECTION = 0.2
#: store pitch beyond which the slender-body theory (linear in β, attached flow) is flagged [deg]
MAX_STORE_PITCH_DEG = 10.0
#: every class :func:`lco_metrics` gives
CLASSES = ("diverged", "too-short", "decayed", "growing", "chaotic", "periodic", "quasi-periodic",
           "quasi-periodic/chaotic")


@lru_cache(maxsize=16)
def _hann(n: int) -> np.ndarray:
    """``np.hanning(n)``, kept (read-only) for the record lengths in use: a study's records share a few lengths."""
    w = np.hanning(n)
    w.setflags(write=False)
    return w


def _abs_rfft(x: np.ndarray) -> np.ndarray:
    """|rfft(x · Hann)|.  ``scipy.fft`` is the same pocketfft as ``np.fft`` (equal to the bit on every length
    checked, 8 to 10,237), faster on the records' lengths with large prime factors (5,118 = 2·3·853: Bluestein)."""
    return np.abs(scipy.fft.rfft(x * _hann(x.size)))


def dominant_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency [Hz] of the largest FFT peak of ``x`` (de-meaned, Hann window)."""
    x = np.asarray(x, float) - np.mean(x)
    if x.size < 8 or not np.any(x):
        return 0.0
    X = _abs_rfft(x)
    k = int(np.argmax(X[1:]) + 1)
    if 1 <= k < X.size - 1:
        a, b, c = np.log(X[k - 1 : k + 2] + 1e-300)
        den = a - 2 * b + c
        k = k + (0.5 * (a - c) / den if den != 0 else 0.0)
    return float(k / (x.size * dt))


def _peaks_cv(x: np.ndarray) -> float:
    x = x - x.mean()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if up.size < 4:
        return np.inf
    peaks = np.array([x[a:b].max() for a, b in zip(up[:-1], up[1:])])
    return float(peaks.std() / max(peaks.mean(), 1e-300))


@dataclass(frozen=True, kw_only=True, eq=False)
class LCOMetrics:
    """LCO metrics of a batch of marched cases, one array entry per case (SI units; angles in degrees).

    Every field is a NumPy array over the cases (``classification``, ``validity`` and ``lyapunov_note``: lists);
    :meth:`row` gives one case as plain values.
    """

    w_tip_rms_over_h: np.ndarray
    w_tip_peak_over_h: np.ndarray
    beta_rms_deg: np.ndarray
    beta_mean_deg: np.ndarray
    beta_peak_deg: np.ndarray
    accel_rms: np.ndarray  #: [m/s²]
    frequency_hz: np.ndarray  #: dominant frequency of w_tip
    beta_frequency_hz: np.ndarray
    classification: list
    validity: list  #: "ok" or the reasons the result lies outside the model's validity (:func:`validity`)
    lyapunov: np.ndarray  #: largest Lyapunov exponent [1/s] (NaN: not computed)
    lyapunov_error: np.ndarray  #: its standard error [1/s]
    #: why an exponent that was asked for is NaN (too few renormalisations), else None
    lyapunov_note: list | None = None
    #: with several stores or named sensors, their own metrics by output name (``docs/conventions.md``): each
    #: store's ``beta_rms_<name>_deg``, ``beta_mean_<name>_deg``, ``beta_peak_<name>_deg``, each sensor's
    #: ``w_rms_<name>_m`` and ``accel_rms_<name>_m_s2``; (cases,) arrays
    named: dict = field(default_factory=dict)

    def row(self, i: int) -> dict:
        """Case ``i`` as plain values (NaN as ``None``: JSON's null)."""

        def num(a):
            v = float(a[i])
            return v if math.isfinite(v) else None

        return {
            "w_tip_rms_over_h": num(self.w_tip_rms_over_h),
            "w_tip_peak_over_h": num(self.w_tip_peak_over_h),
            "beta_rms_deg": num(self.beta_rms_deg),
            "beta_mean_deg": num(self.beta_mean_deg),
            "beta_peak_deg": num(self.beta_peak_deg),
            "accel_rms_m_s2": num(self.accel_rms),
            "frequency_hz": num(self.frequency_hz),
            "beta_frequency_hz": num(self.beta_frequency_hz),
            "classification": self.classification[i],
            "validity": self.validity[i],
            "lyapunov_exponent_per_s": num(self.lyapunov),
            "lyapunov_error_per_s": num(self.lyapunov_error),
            "lyapunov_note": self.lyapunov_note[i] if self.lyapunov_note is not None else None,
            **{k: num(v) for k, v in self.named.items()},
        }


def validity(tip_peak_over_h: float, beta_peak_deg: float, thickness: float, chord: float,
             theory: str = "von-karman") -> str:
    """``"ok"``, or why a response lies outside the model's validity (peak tip deflection beyond
    :data:`MAX_TIP_OVER_CHORD` c — von Kármán's moderate rotations — or, for ``theory = "large-deflection"``,
    beyond :data:`MAX_TIP_OVER_CHORD_LARGE_DEFLECTION` c — its verified range —; store pitch beyond
    :data:`MAX_STORE_PITCH_DEG` — slender-body small angles)."""
    out = []
    if theory == "large-deflection":
        limit, why = MAX_TIP_OVER_CHORD_LARGE_DEFLECTION, "beyond the large-deflection model's verified range"
    else:
        limit, why = MAX_TIP_OVER_CHORD, "rotations beyond von Karman's moderate range"
    if not math.isfinite(tip_peak_over_h):
        out.append(f"tip deflection not finite ({tip_peak_over_h!r}): out of range")
    elif tip_peak_over_h * thickness > limit * chord:
        out.append(f"tip deflection {tip_peak_over_h * thickness / chord:.2f} c > {limit:g} c: {why}")
    if not math.isfinite(beta_peak_deg):
        out.append(f"store pitch not finite ({beta_peak_deg!r}): out of range")
    elif beta_peak_deg > MAX_STORE_PITCH_DEG:
        out.append(f"store pitch {beta_peak_deg:.1f} deg > {MAX_STORE_PITCH_DEG:g} deg: beyond slender-body "
                   "small angles")
    return "; ".join(out) if out else "ok"


def _incommensurate(x: np.ndarray, dt: float) -> bool:
    """The two strongest spectral lines of ``x`` have no ratio p/q (q <= 6) within the frequency resolution."""
    x = np.asarray(x, float) - np.mean(x)
    if x.size < 64:
        return False
    X = _abs_rfft(x)
    X[0] = 0.0
    k1 = int(np.argmax(X))
    Y = X.copy()
    Y[max(0, k1 - 3):k1 + 4] = 0.0
    k2 = int(np.argmax(Y))
    if Y[k2] < 0.05 * X[k1] or k1 == 0 or k2 == 0:
        return False
    lo, hi = sorted((k1, k2))
    r = hi / lo
    tol = 2.0 / lo  # one bin of each line
    return all(abs(r * q - round(r * q)) > tol * q for q in range(1, 7))


#: the validity of a diverged record: no limit cycle to judge
DIVERGED_VALIDITY = ("diverged: no limit cycle (the record ends where the divergence bound of [integrator] "
                     "max_tip_over_h or max_beta_deg, or a non-finite state, stopped it)")


def lco_metrics(hist: TimeHistories, transient: float = 0.5) -> LCOMetrics:
    """Metrics of every case of ``hist`` over its steady-state window.

    A diverged case (``hist.status``) has no metric (NaN), class ``diverged`` and the validity
    :data:`DIVERGED_VALIDITY`; so has a case with a non-finite sample in its window.
    """
    from ..config import ConfigError, check_value

    if not isinstance(hist, TimeHistories):
        raise ConfigError(f"hist: expected wingstore.analysis.simulate.TimeHistories, got {type(hist).__name__}")
    transient = check_value("transient", transient, "float", 0, 1, hi_open=True, why=" (a fraction of the record)")
    out = {k: [] for k in ("wr", "wp", "br", "bm", "bp", "ar", "f", "fb", "cls", "val")}
    n_cases = len(hist)
    lam = hist.lyapunov if hist.lyapunov is not None else np.full(n_cases, np.nan)
    lam_err = hist.lyapunov_error if hist.lyapunov_error is not None else np.full(n_cases, np.nan)
    from .lyapunov import CHAOS_FLOOR, rounds_note

    notes = None if hist.lyapunov_rounds is None else [rounds_note(k) for k in hist.lyapunov_rounds]

    def rms(v):
        return float(np.sqrt(np.mean(v * v))) if v.size else math.nan

    for i in range(n_cases):
        w = np.asarray(hist.tip_over_h[i], float)
        b = np.asarray(hist.beta_deg[i], float)
        a = np.asarray(hist.accel[i], float)
        dt = hist.dt[i] * hist.record_every
        s = int(transient * w.size)
        ww, bb, aa = w[s:], b[s:], a[s:]
        window = ww.size * dt
        diverged = hist.status[i] == "diverged" or not (np.isfinite(ww).all() and np.isfinite(bb).all()
                                                         and np.isfinite(aa).all())
        short = not diverged and (ww.size < 16 or window * hist.first_mode_hz[i] < MIN_PERIODS)
        if short or diverged:
            for k in ("wr", "wp", "br", "bm", "bp", "ar", "f", "fb"):
                out[k].append(math.nan)
            out["cls"].append("diverged" if diverged else "too-short")
            out["val"].append(DIVERGED_VALIDITY if diverged else "ok")
            continue
        out["wr"].append(rms(ww))
        out["wp"].append(float(np.abs(ww).max()))
        out["br"].append(rms(bb))
        out["bm"].append(float(bb.mean()))
        out["bp"].append(float(np.abs(bb).max()))
        out["ar"].append(rms(aa - aa.mean()))
        out["f"].append(dominant_frequency(ww, dt))
        out["fb"].append(dominant_frequency(bb, dt))
        out["val"].append(validity(out["wp"][-1], max(out["bp"][-1], _all_stores_peak(hist, i, s)), hist.thickness,
                                   hist.chord, hist.plate_theory))
        q = max(ww.size // 4, 1)
        r = [rms(ww[k * q:(k + 1) * q] - ww.mean()) for k in range(4)]
        chaotic = math.isfinite(lam[i]) and lam[i] > max(2.0 * lam_err[i], CHAOS_FLOOR)
        if out["wr"][-1] < 1e-4 or (r[3] < 0.7 * r[2] and r[2] < 0.7 * r[1]):
            cls = "decayed"
        elif r[3] > 1.4 * r[2] and r[2] > 1.4 * r[1]:
            cls = "growing"
        elif chaotic:
            cls = "chaotic"
        elif _peaks_cv(ww) < 0.05:
            cls = "periodic"
        elif math.isfinite(lam[i]) and abs(lam[i]) <= max(2.0 * lam_err[i], CHAOS_FLOOR) and \
                _incommensurate(ww, dt):
            cls = "quasi-periodic"
        else:
            cls = "quasi-periodic/chaotic"
        out["cls"].append(cls)
    arr = {k: np.array(v, dtype=float) for k, v in out.items() if k not in ("cls", "val")}
    named = _named_metrics(hist, transient, arr["wr"])
    return LCOMetrics(
        w_tip_rms_over_h=arr["wr"], w_tip_peak_over_h=arr["wp"], beta_rms_deg=arr["br"], beta_mean_deg=arr["bm"],
        beta_peak_deg=arr["bp"], accel_rms=arr["ar"], frequency_hz=arr["f"], beta_frequency_hz=arr["fb"],
        classification=out["cls"], validity=out["val"], lyapunov=np.asarray(lam, float),
        lyapunov_error=np.asarray(lam_err, float), lyapunov_note=notes, named=named,
    )


def _all_stores_peak(hist, i: int, start: int) -> float:
    """Peak |β| [deg] over every store of case ``i`` after sample ``start`` (0 with one store or none)."""
    b = hist.betas_deg
    if b is None or len(hist.store_names) < 2:
        return 0.0
    return float(np.abs(np.asarray(b[i], float)[:, start:]).max(initial=0.0))


def _named_metrics(hist, transient: float, w_rms: np.ndarray) -> dict:
    """Each store's pitch metrics (several stores) and each named sensor's rms, over the same window as the
    wing tip's, NaN where the tip has none (a diverged or too-short case)."""
    out: dict = {}
    n = len(hist)
    several = hist.betas_deg is not None and len(hist.store_names) > 1
    for k, name in enumerate(hist.store_names if several else ()):
        for key in ("rms", "mean", "peak"):
            out[f"beta_{key}_{name}_deg"] = np.full(n, np.nan)
    for name in hist.sensor_names:
        out[f"w_rms_{name}_m"] = np.full(n, np.nan)
        out[f"accel_rms_{name}_m_s2"] = np.full(n, np.nan)
    for i in range(n):
        if not math.isfinite(w_rms[i]):
            continue
        if several:
            b = np.asarray(hist.betas_deg[i], float)
            b = b[:, int(transient * b.shape[1]):]
            for k, name in enumerate(hist.store_names):
                out[f"beta_rms_{name}_deg"][i] = math.sqrt(float(np.mean(b[k] ** 2)))
                out[f"beta_mean_{name}_deg"][i] = float(b[k].mean())
                out[f"beta_peak_{name}_deg"][i] = float(np.abs(b[k]).max())
        for k, name in enumerate(hist.sensor_names):
            w = np.asarray(hist.sensor_w[i][k], float)
            a = np.asarray(hist.sensor_accel[i][k], float)
            w, a = w[int(transient * w.size):], a[int(transient * a.size):]
            out[f"w_rms_{name}_m"][i] = math.sqrt(float(np.mean(w * w)))
            out[f"accel_rms_{name}_m_s2"][i] = math.sqrt(float(np.mean((a - a.mean()) ** 2)))
    return out


#: w_tip rms / h from which an LCO is "large": of the order of the plate thickness, where the von Kármán
#: stiffening (not the freeplay gap) limits the motion.  Freeplay-limited LCOs below Uf stay well under it here.
LARGE_AMPLITUDE = 1.0

#: w_tip rms / h from which a record without freeplay (d = 0) is on the supercritical branch.  Without a gap the
#: system is smooth: below Uf the rest state attracts and there is no small, gap-limited LCO to tell apart, so the
#: amplitude curve that :func:`transition_speed` extrapolates starts at the first speed whose record does not come
#: to rest, not at :data:`LARGE_AMPLITUDE` (whose 1 h kept the extrapolation above the speed where the LCO reaches
#: the plate thickness: 1.05–1.09 Uf on the paper's grid, against the Hopf point at Uf).  Measured on the full
#: report's d = 0 records (three models, 4 locations × 30 speeds): decayed ones ≤ 2.2e-5 h, those still growing at
#: the record's end 0.004–2.2 h; any level from 0.02 to 0.1 gives the same readings.
ONSET_AMPLITUDE = 0.05


def branch_amplitude(gap_ratio: float) -> float:
    """The least w_tip rms / h of a record on the supercritical branch for :func:`transition_speed`:
    :data:`ONSET_AMPLITUDE` without freeplay (d = 0), :data:`LARGE_AMPLITUDE` with a gap (whose small, gap-limited
    LCO lies below the branch)."""
    return ONSET_AMPLITUDE if gap_ratio == 0 else LARGE_AMPLITUDE


def transition_speed(speeds: np.ndarray, amplitude: np.ndarray, large: float = LARGE_AMPLITUDE,
                     n_fit: int = 3) -> float | None:
    """Up: where the extrapolated supercritical amplitude curve meets A = 0 (section IV.B.1 of the paper).

    The supercritical branch is the run of speeds, contiguous up to the highest
    speed, whose amplitude is at least ``large`` (w_tip rms / h; ``inf`` for a record
    that diverged, which is on it but has no amplitude to fit); a straight line
    through its first ``n_fit`` finite points is extrapolated to A = 0, and the result
    is kept between the last speed below the branch and the first on it.
    """
    u = np.asarray(speeds, float)
    a = np.asarray(amplitude, float)
    order = np.argsort(u)
    u, a = u[order], a[order]
    big = a >= large
    if not big[-1]:
        return None
    start = len(big) - 1
    while start > 0 and big[start - 1]:
        start -= 1
    uu, aa = u[start:], a[start:]
    fin = np.isfinite(aa)
    uu, aa = uu[fin][:n_fit], aa[fin][:n_fit]
    if uu.size < 2 or not fin[0]:
        return float(u[start])
    slope, icpt = np.polyfit(uu, aa, 1)
    if slope <= 0:
        return float(uu[0])
    lower = u[start - 1] if start > 0 else -np.inf
    return float(min(max(-icpt / slope, lower), uu[0]))


def jump(x: np.ndarray, amplitude: np.ndarray, factor: float = 3.0, large: float = LARGE_AMPLITUDE):
    """A jump of an amplitude curve: the interval (x_lo, x_hi) of the first rise by ``factor`` or more
    onto a large LCO (upper amplitude at least ``large``, w_tip rms / h), or ``None``."""
    x = np.asarray(x, float)
    a = np.asarray(amplitude, float)
    order = np.argsort(x)
    x, a = x[order], a[order]
    for k in range(a.size - 1):
        lo, hi = a[k], a[k + 1]
        if hi >= large and hi >= factor * max(lo, 1e-300):
            return float(x[k]), float(x[k + 1])
    return None


def poincare_points(w: np.ndarray, w_rate: np.ndarray, other: np.ndarray, transient: float = 0.5) -> tuple:
    """Poincaré section ẇ = 0 crossed downwards (the maxima of w) after the transient.

    Returns (w, other) at the section (linear interpolation between samples).  A
    periodic LCO gives one cluster, a quasi-periodic motion a closed curve,
    chaos a scattered set.
    """
    w, wd, o = (np.asarray(v, float) for v in (w, w_rate, other))
    s = int(transient * w.size)
    w, wd, o = w[s:], wd[s:], o[s:]
    k = np.flatnonzero((wd[:-1] > 0) & (wd[1:] <= 0))
    if k.size == 0:
        return np.empty(0), np.empty(0)
    t = wd[k] / (wd[k] - wd[k + 1])
    return w[k] + t * (w[k + 1] - w[k]), o[k] + t * (o[k + 1] - o[k])


def spectrum(x: np.ndarray, dt: float, transient: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (Hann window) of ``x`` after the transient: (f [Hz], |X|)."""
    x = np.asarray(x, float)
    x = x[int(transient * x.size):]
    x = x - x.mean()
    if x.size < 2:
        return np.zeros(1), np.zeros(1)
    win = np.hanning(x.size)
    X = np.abs(np.fft.rfft(x * win)) * 2.0 / win.sum()
    return np.fft.rfftfreq(x.size, dt), X
