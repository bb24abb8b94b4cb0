"""Basins of attraction: which initial condition leads to which attractor, at one speed.

A grid of initial conditions — β(0) × w_tip(0) (the tip displacement given to the first plate
mode, everything else zero, as the paper's I.C.s) — is marched at once by the batched engine
(one linear system: every case shares the store location and the speed), each run is described
by the metrics of ``wingstore.analysis.lco`` over the second half of its record, and runs are
matched into attractors:

* ``diverged`` — the engine stopped the run;
* ``unclassified`` — the record is too short to tell (class ``too-short`` of
  ``wingstore.analysis.lco``: fewer than ``MIN_PERIODS`` periods of the first mode after the
  transient); it has no metrics, so no rest point or amplitude is claimed for it;
* ``rest`` — the wing at rest (w_tip rms < :data:`REST_TIP`) with the store still or
  chattering at a gap edge (β's rms about its mean below :data:`REST_PITCH` of δ/e2);
* ``freeplay LCO about one rest point`` — small wing motion (w_tip rms below 1 h), the store
  oscillating about one gap edge without crossing the gap (|β mean| > β's rms about its mean);
* ``freeplay LCO about two rest points`` — the store swinging across the gap;
* ``plate-limited LCO`` — w_tip rms ≥ 1 h (the plate's stiffening, not the gap, limits it);
* ``quasi-periodic/chaotic`` — any of these whose record is not periodic.

Within a kind, runs are the same attractor when their wing-tip rms agree within 10 %, their
dominant frequencies within 2 % and their rest points (the sign of β's mean) are the same; each
attractor gets a label naming its kind, rest side, amplitude and frequency.

Several stores: the β(0) axis is the pitch of the store ``beta0_store`` names (its name, or its output name
``beta_<name>``; default the first), every other store starting at β = 0; the kinds are judged on that store's
pitch against its own gap δ_s/e2_s, and runs are one attractor only when every store rests on the same side
(the signs of all the stores' mean pitches).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..config import Case, InitialCondition, Integrator, ModelConfig
from .lco import LARGE_AMPLITUDE, MIN_PERIODS, lco_metrics
from .simulate import simulate

__all__ = ["basin_map", "basins_to_dict", "KINDS", "REST_TIP", "REST_PITCH"]

#: wing-tip rms [h] below which the wing is at rest
REST_TIP = 1e-3
#: store pitch rms about its mean, as a fraction of δ/e2, below which the store rests (or chatters) at a gap edge
REST_PITCH = 0.05
KINDS = ("diverged", "unclassified", "rest", "freeplay LCO about one rest point", "freeplay LCO about two rest points",
         "plate-limited LCO", "quasi-periodic/chaotic")


def _kind(cls, w_rms, b_mean, b_std, gap_angle) -> str:
    if cls == "diverged":
        return "diverged"
    if cls == "too-short":
        return "unclassified"
    if cls in ("quasi-periodic/chaotic", "chaotic", "quasi-periodic", "growing"):
        return "quasi-periodic/chaotic"
    if w_rms >= LARGE_AMPLITUDE:
        return "plate-limited LCO"
    if w_rms < REST_TIP and b_std <= REST_PITCH * max(gap_angle, 1e-12):
        return "rest"
    if abs(b_mean) > b_std:
        return "freeplay LCO about one rest point"
    return "freeplay LCO about two rest points"


def _match(kinds, w, f, side):
    """Attractor index of every run: same kind, same rest side, rms within 10 %, frequency within 2 %."""
    reps: list[tuple] = []
    out = np.empty(len(kinds), dtype=np.int64)
    order = np.argsort(-np.nan_to_num(w, nan=0.0), kind="stable")  # biggest first: stable representatives
    for i in order:
        for a, (k, wr, fr, sd) in enumerate(reps):
            if k != kinds[i] or sd != side[i]:
                continue
            if k in ("diverged", "unclassified", "quasi-periodic/chaotic", "rest"):
                out[i] = a
                break
            if abs(w[i] - wr) <= 0.1 * max(wr, 1e-12) and abs(f[i] - fr) <= 0.02 * max(fr, 1e-12):
                out[i] = a
                break
        else:
            reps.append((kinds[i], w[i], f[i], side[i]))
            out[i] = len(reps) - 1
    return out, reps


def basin_map(config: ModelConfig | None = None, *, store_span: float = 0.68, speed: float = 26.0,
              gap_ratio: float = 0.5, beta0_deg=(-2.0, 2.0), tip0_over_h=(-5.0, 5.0), grid: int = 32,
              duration: float = 10.0, integrator: Integrator | None = None, progress=None, transient: float = 0.5,
              beta0_store: str | None = None):
    """Attractor of every initial condition of a ``grid`` x ``grid`` set over ``beta0_deg`` x ``tip0_over_h``.

    ``beta0_store`` names the store whose initial pitch is the β(0) axis (several stores: its name or
    ``beta_<name>``; default the first store).

    Returns an xarray Dataset: ``attractor`` (beta0, tip0) indices into the ``attractor`` table (``label``,
    ``kind``, ``count``, ``w_tip_rms_over_h``, ``beta_mean_deg``, ``frequency_hz``) and each run's metrics.
    """
    from ..config import check_range, check_value
    from ..io.results import provenance, table_dataset

    config = check_value("config", config, "ModelConfig | None") or ModelConfig()
    integrator = check_value("integrator", integrator, "Integrator | None") or Integrator(record_every=2)
    grid = check_value("grid", grid, "int", 2, 256)
    store_span = check_value("store_span", store_span, "float", 0, 1, hi_open=True, why=" (a basin map needs a store)")
    beta0_deg = check_range("beta0_deg", beta0_deg, -90, 90, why=" deg")
    tip0_over_h = check_range("tip0_over_h", tip0_over_h, -1e4, 1e4)
    duration = check_value("duration", duration, "float", 0, 3600, lo_open=True, why=" s")
    transient = check_value("transient", transient, "float", 0, 1, hi_open=True)
    if progress is not None and not callable(progress):
        from ..config import ConfigError

        raise ConfigError(f"progress: expected a callable or None, got {type(progress).__name__}")
    config.with_store_span(store_span)  # the store must fit on the wing (ModelConfig's check)
    Case(store_span=store_span, speed=speed, gap_ratio=gap_ratio)  # the speed and gap limits of every run
    axis = _axis_store(config.with_store_span(store_span), beta0_store)
    b0 = np.linspace(*beta0_deg, grid)
    w0 = np.linspace(*tip0_over_h, grid)
    n_st = len(config.stores)

    def ic(b, w):
        if n_st <= 1:
            return InitialCondition(beta_deg=float(b), tip_over_h=float(w), name="grid")
        betas = [0.0] * n_st
        betas[axis] = float(b)
        return InitialCondition(store_betas_deg=tuple(betas), tip_over_h=float(w), name="grid")

    cases = [Case(store_span=store_span, speed=speed, gap_ratio=gap_ratio, ic=ic(b, w)) for b in b0 for w in w0]
    t0 = time.perf_counter()
    hist = simulate(cases, config=config, integrator=integrator, duration=duration, progress=progress)
    seconds = time.perf_counter() - t0
    met = lco_metrics(hist, transient=transient)
    stores = config.with_store_span(store_span).stores
    st = stores[axis] if stores else None
    gap_angle = math.degrees(st.gap(gap_ratio, config.plate.thickness) / st.e2 if st is not None else
                             gap_ratio * config.plate.thickness)
    names = config.store_names if len(stores) > 1 else ()
    b_mean = met.named[f"beta_mean_{names[axis]}_deg"] if names else met.beta_mean_deg
    b_rms = met.named[f"beta_rms_{names[axis]}_deg"] if names else met.beta_rms_deg
    b_std = np.sqrt(np.maximum(np.nan_to_num(b_rms) ** 2 - np.nan_to_num(b_mean) ** 2, 0.0))
    kinds = [_kind(c, w, m, s, gap_angle) for c, w, m, s in
             zip(met.classification, np.nan_to_num(met.w_tip_rms_over_h), np.nan_to_num(b_mean), b_std)]
    # the rest side: the sign of the axis store's mean pitch (with several stores, of every store's)
    means = [np.nan_to_num(met.named[f"beta_mean_{n}_deg"]) for n in names] or [np.nan_to_num(b_mean)]
    side = [0 if k in ("freeplay LCO about two rest points", "diverged", "unclassified", "quasi-periodic/chaotic")
            else (int(np.sign(ms[0])) if len(ms) == 1 else tuple(int(np.sign(v)) for v in ms))
            for k, ms in zip(kinds, zip(*means))]
    idx, reps = _match(kinds, np.nan_to_num(met.w_tip_rms_over_h), np.nan_to_num(met.frequency_hz), side)
    n = len(reps)
    counts = np.bincount(idx, minlength=n)
    def mean(v, a):  # over the attractor's runs that have the metric (none for unclassified or diverged runs)
        v = v[(idx == a) & np.isfinite(v)]
        return float(v.mean()) if v.size else math.nan

    labels, wr, bm, fr = [], [], [], []
    for a, (k, _, _, sd) in enumerate(reps):
        wr.append(mean(met.w_tip_rms_over_h, a))
        bm.append(mean(b_mean, a))
        fr.append(mean(met.frequency_hz, a))
        where = {1: " (+ rest point)", -1: " (- rest point)"}.get(sd, "") if not isinstance(sd, tuple) else (
            " (rest sides " + "".join("+" if v > 0 else "-" if v < 0 else "0" for v in sd) + ")")
        detail = "" if k in ("diverged", "quasi-periodic/chaotic") else f", {wr[-1]:.3g} h, {fr[-1]:.3g} Hz"
        if k == "unclassified":
            labels.append(f"unclassified: records too short to classify (fewer than {MIN_PERIODS:g} periods of "
                          f"the first mode after the transient); lengthen duration")
        elif k == "rest":
            labels.append(f"rest at beta = {bm[-1]:+.3f} deg")
        else:
            labels.append(f"{k}{where}{detail}")
    shape = (grid, grid)
    dims = ("beta0", "tip0")
    ds = table_dataset("attractor", {
        "label": (np.array(labels, dtype=object), "1", "attractor"),
        "kind": (np.array([r[0] for r in reps], dtype=object), "1", "attractor kind (wingstore.analysis.basins)"),
        "count": (counts, "1", "initial conditions of the grid that reach it"),
        "attractor_w_tip_rms_over_h": (np.array(wr), "1", "mean LCO rms of w_tip/h of its runs"),
        "attractor_beta_mean_deg": (np.array(bm), "degree", "mean store pitch of its runs"),
        "attractor_frequency_hz": (np.array(fr), "Hz", "mean dominant frequency of its runs"),
        "basin": (dims, idx.reshape(shape), "1", "attractor reached from each initial condition"),
        "w_tip_rms_over_h": (dims, met.w_tip_rms_over_h.reshape(shape), "1", "LCO rms of w_tip/h"),
        "beta_mean_deg": (dims, np.asarray(b_mean).reshape(shape), "degree", "mean pitch of the axis store"),
        "beta_rms_deg": (dims, np.asarray(b_rms).reshape(shape), "degree", "rms pitch of the axis store"),
        "frequency_hz": (dims, met.frequency_hz.reshape(shape), "Hz", "dominant frequency of w_tip"),
        "classification": (dims, np.array(met.classification, dtype=object).reshape(shape), "1", "class of each run"),
    }, coords={"attractor": (np.arange(n), "1", "attractor index"),
               "beta0": (("beta0",), b0, "degree", "initial store pitch beta(0)"),
               "tip0": (("tip0",), w0, "1", "initial tip displacement w(0)/h (first plate mode)")},
        attrs=provenance(config) | {"store_span": store_span, "speed_m_s": speed, "gap_ratio": gap_ratio,
                                    "duration_s": duration, "seconds": seconds, "n_cases": len(cases),
                                    "beta0_store": config.store_names[axis] if stores else ""})
    return ds


def _axis_store(config: ModelConfig, beta0_store) -> int:
    """The index of the store whose initial pitch is the β(0) axis (``beta0_store``: its name or ``beta_<name>``)."""
    if beta0_store is None:
        return 0
    from ..config import ConfigError

    names = config.store_names
    name = str(beta0_store)
    if name not in names and name.startswith("beta_") and name[5:] in names:
        name = name[5:]
    if name not in names:
        raise ConfigError(f"beta0_store: no store named {beta0_store!r} (the stores: {', '.join(names) or 'none'})")
    return names.index(name)


def basins_to_dict(ds) -> dict:
    """The CLI's view of a :func:`basin_map` Dataset: its settings and one dict per attractor."""
    return {"store_span": ds.attrs["store_span"], "speed_m_s": ds.attrs["speed_m_s"],
            "gap_ratio": ds.attrs["gap_ratio"], "n_cases": int(ds.attrs["n_cases"]),
            "seconds": float(ds.attrs["seconds"]),
            "attractors": [{"label": str(ds["label"].values[a]), "kind": str(ds["kind"].values[a]),
                            "count": int(ds["count"].values[a]),
                            "w_tip_rms_over_h": float(ds["attractor_w_tip_rms_over_h"].values[a]),
                            "beta_mean_deg": float(ds["attractor_beta_mean_deg"].values[a]),
                            "frequency_hz": float(ds["attractor_frequency_hz"].values[a])}
                           for a in range(ds.sizes["attractor"])]}
