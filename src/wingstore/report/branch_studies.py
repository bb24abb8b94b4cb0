"""The report's continuation studies: the seeding marches, the bifurcation diagrams and the transitions from
continuation of every model (in worker processes), the beta(0) thresholds and the basin map."""

from __future__ import annotations

import concurrent.futures as cf

import numpy as np

from .. import paper
from ..config import ModelConfig
from ..io.results import provenance
from .plan import Plan
from .studies import _bar, _progress
from .summary import _sel


def _seed_ratios(p: "Plan") -> np.ndarray:
    """U/Uf of the marches that seed the branches (the plan's branch range, its seed step)."""
    lo, hi = p.branch_range
    return np.round(np.arange(lo, hi + 1e-9, p.seed_step), 6)


def seed_marches(cfg: ModelConfig, jobs: dict, p: "Plan") -> dict:
    """The marches that seed the branches of one model, every (span, gap) of ``jobs`` ({(span, gap): (Uf,
    ics)}) in one batch of the engine (``simulate``, the modes recorded for the seeds' fits): {(span, gap):
    [MarchedRun]} in the order of ``seeding.march_wing`` (speeds, then initial conditions)."""
    from ..analysis.branches.seeding import marched_runs
    from ..analysis.simulate import simulate
    from ..config import Case, InitialCondition

    cases, keys = [], []
    for (s, d), (uf, ics) in jobs.items():
        for u in _seed_ratios(p) * uf:
            for i in ics:
                cases.append(Case(store_span=s, speed=float(u), gap_ratio=d, ic=InitialCondition.paper(i)))
                keys.append((s, d))
    runs = marched_runs(simulate(cases, config=cfg, duration=p.seed_duration, record_modes=True))
    out = {k: [] for k in jobs}
    for k, r in zip(keys, runs):
        out[k].append(r)
    return out


def _branch_case(cfg: ModelConfig, span: float, gap: float, uf: float, p: "Plan", diagram: bool, transitions: bool,
                 runs=None):
    """One (model, span, gap) of :func:`branch_studies` (top level so a worker process can run it): the branches
    seeded from a march over the plan's U/Uf range (``runs``, or marched here; with Floquet stability for a
    diagram) and, for a transition case, Up and the jump from them (``analysis.transitions.path_transitions``,
    switches bisected by marching I.C.1 for the sweep's record length)."""
    from ..analysis.branches import lco_branches
    from ..analysis.transitions import march_speeds, path_transitions, seeded_wing_branches
    from ..model import build_model

    lo, hi = p.branch_range
    ratios = _seed_ratios(p)
    model = build_model(cfg.with_store_span(span))
    if diagram:
        ds = lco_branches(model, gap, (lo * uf, hi * uf), p.branch_harmonics, stability_every=p.branch_stability_every,
                          max_points=p.branch_max_points, seed=True, seed_speeds=ratios * uf, seed_ics=(1, 2, 3),
                          seed_duration=p.seed_duration, seed_lyapunov=False, seed_runs=runs,
                          **({} if p.branch_refine_levels is None else {"refine_levels": p.branch_refine_levels}))
    else:  # what the transitions need: the branches through the march's attractors (I.C.1), no stability
        ds = seeded_wing_branches(model, gap, (lo * uf, hi * uf), ratios * uf, p.branch_harmonics,
                                  max_points=p.branch_max_points, duration=p.seed_duration, runs=runs)
    ds.attrs.update(provenance(cfg))
    res = None
    if transitions:
        t = path_transitions(ds, uf, march=march_speeds(cfg, store_span=span, gap_ratio=gap,
                                                        duration=p.sweep.duration), tol=p.transition_tol,
                             copies=p.roundoff_copies)
        res = {k: t[k].scaled(1.0 / uf) for k in ("up", "jump")}
    return ds, res


def branch_studies(cfgs: dict, uf: dict, p: Plan, progress: bool = False, workers: int = 0):
    """The bifurcation diagrams (LCO branches with their stability at the plan's ``branch_cases``, seeded from
    marched attractors: ``wingstore.analysis.branches``, ``wingstore.analysis.seeding``) and the transitions
    from continuation at its ``transition_cases``, for every model of ``cfgs``, in ``workers`` local processes
    (0: this one).

    Returns ({model: {(span, gap): Dataset}} of the diagrams, {model: {(span, gap): {"up", "jump"}}} of the
    transitions in U/Uf).  The harmonic balance and Hill's method run on one core each (small dense matrices: a
    second BLAS thread slows them down), so the cases are spread over processes instead (their times: docs/validation.md)."""
    from ..sweep import _executor, _stop_executor

    pairs = list(dict.fromkeys([*p.branch_cases, *p.transition_cases]))
    out = {}
    executor, _ = _executor(min(workers, len(cfgs) * len(pairs)), None)
    abandon = True
    try:
        with _bar(len(cfgs) * len(pairs), "LCO branches and transitions", progress) as bar:
            futures = {}
            for m, cfg in cfgs.items():
                # the seeding marches of the model's every case in one batch here (the engine is efficient at
                # large batches), while the workers continue the branches of the models marched before
                runs = seed_marches(cfg, {(s, d): (uf[m][s], (1, 2, 3) if (s, d) in p.branch_cases else (1,))
                                          for s, d in pairs}, p)
                for s, d in pairs:  # the diagrams (the dearer cases) first
                    args = (cfg, s, d, uf[m][s], p, (s, d) in p.branch_cases, (s, d) in p.transition_cases,
                            runs.pop((s, d)))
                    if executor is None:
                        out[(m, s, d)] = _branch_case(*args)
                        bar.update()
                    else:
                        futures[executor.submit(_branch_case, *args)] = (m, s, d)
            for fut in cf.as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
        abandon = False
    finally:
        _stop_executor(executor, None, abandon)
    diagrams = {m: {(s, d): out[(m, s, d)][0] for s, d in p.branch_cases} for m in cfgs}
    trans = {m: {(s, d): out[(m, s, d)][1] for s, d in p.transition_cases} for m in cfgs}
    return diagrams, trans


def transition_dataset(trans: dict, beta0: dict, config: ModelConfig):
    """The transitions from continuation of one model (Up/Uf and the jump U/Uf by span and gap, the beta(0)
    thresholds by gap), each with its interval and what fixes it (``analysis.transitions``)."""
    import xarray as xr

    keys = sorted(trans)
    spans = np.array(sorted({s for s, _ in keys}), float)
    gaps = np.array(sorted({d for _, d in keys}), float)
    shape = (spans.size, gaps.size)
    data = {}
    for name in ("up", "jump"):
        v, lo, hi = (np.full(shape, np.nan) for _ in range(3))
        how = np.full(shape, "", dtype=object)
        for (s, d), t in trans.items():
            i, j = int(np.argmin(np.abs(spans - s))), int(np.argmin(np.abs(gaps - d)))
            tt = t[name]
            how[i, j] = tt.how
            if tt.value is not None:
                v[i, j], lo[i, j], hi[i, j] = tt.value, tt.low, tt.high
        label = "Up/Uf" if name == "up" else "jump U/Uf"
        dims = ("store_span", "gap_ratio")
        data |= {f"{name}_over_uf": (dims, v, {"units": "1", "long_name": f"{label} from continuation"}),
                 f"{name}_low": (dims, lo, {"units": "1", "long_name": f"lower end of the interval of {label}"}),
                 f"{name}_high": (dims, hi, {"units": "1", "long_name": f"upper end of the interval of {label}"}),
                 f"{name}_how": (dims, how, {"units": "1", "long_name": f"what fixes {label} (fold, stability, "
                                                                         "onset, bisection (march) [round-off "
                                                                         "sensitive], extrapolated) "
                                                                         "or why none was found"})}
    bg = np.array(sorted(beta0), float)
    bv = np.array([np.nan if beta0[d].value is None else beta0[d].value for d in bg])
    blo = np.array([beta0[d].low for d in bg])
    bhi = np.array([beta0[d].high for d in bg])
    data |= {"beta0_threshold_deg": ("beta0_gap", bv, {"units": "degree", "long_name": "first beta(0) (all else "
                                                                                       "zero) reaching the "
                                                                                       "plate-limited LCO, 26 m/s, "
                                                                                       "y_s/c 0.68 (bisection)"}),
             "beta0_threshold_low_deg": ("beta0_gap", blo, {"units": "degree", "long_name": "last beta(0) below "
                                                                                             "it marched"}),
             "beta0_threshold_high_deg": ("beta0_gap", bhi, {"units": "degree", "long_name": "first beta(0) "
                                                                                              "above it marched"})}
    return xr.Dataset(data, coords={
        "store_span": ("store_span", spans, {"units": "1", "long_name": "store location y_s/c"}),
        "gap_ratio": ("gap_ratio", gaps, {"units": "1", "long_name": "freeplay gap d"}),
        "beta0_gap": ("beta0_gap", bg, {"units": "1", "long_name": "freeplay gap d of the beta(0) threshold"})},
        attrs=provenance(config))


def beta0_thresholds(cfg: ModelConfig, beta0_ds, p: Plan) -> dict:
    """The beta(0) thresholds of Fig. 21 (``analysis.transitions.beta0_threshold``), bisected from the marched
    grid's jump interval, one per gap of the paper's interval (a Transition without value where the grid has
    no jump)."""
    from ..analysis.lco import jump
    from ..analysis.transitions import Transition, beta0_threshold

    st = paper.BETA0_STUDY
    out = {}
    for d in paper.BETA0_JUMP_DEG:
        jj = jump(beta0_ds["beta0"].values, _sel(beta0_ds, "gap_ratio", d)["w_tip_rms_over_h"].values)
        out[d] = Transition(value=None, how="no jump on the marched grid") if jj is None else beta0_threshold(
            cfg, store_span=st["store_span"], speed=st["speed_m_s"], gap_ratio=d, bracket=jj, tol=p.beta0_tol,
            duration=p.beta0_duration)
    return out


def orbit(ds, branch: int, point: int, n: int = 256) -> np.ndarray:
    """The displacements ξ(ψ) (n, n_dof) over one period of a branch point (from its harmonics)."""
    X = ds["xi_real"].values[branch, point] + 1j * ds["xi_imag"].values[branch, point]
    full = np.zeros((n // 2 + 1, X.shape[1]), complex)
    full[: X.shape[0]] = X * n
    return np.fft.irfft(full, n=n, axis=0)


def basin_study(cfg: ModelConfig, p: Plan, branches: dict | None, progress: bool = False):
    """One basin map (y_s/c = 0.68, 26 m/s, d = 0.5: where the paper's Fig. 21 jumps), with the unstable LCOs of the
    branch at that speed as (β, w_tip) orbits (``orbit_*`` variables)."""
    from ..analysis.basins import basin_map
    from ..model import build_model

    st = paper.BETA0_STUDY
    with _bar(100, "basins", progress) as bar:
        ds = basin_map(cfg, store_span=st["store_span"], speed=st["speed_m_s"], gap_ratio=0.5, grid=p.basin_grid,
                       duration=10.0, progress=_progress(bar))
    br = (branches or {}).get((0.68, 0.5))
    if br is not None:
        m = build_model(cfg.with_store_span(st["store_span"]))
        h = cfg.plate.thickness
        curves = []
        for b in range(br.sizes["branch"]):
            n = int(br["n_points"].values[b])
            U = br["speed_m_s"].values[b, :n]
            stab = br["stable"].values[b, :n]
            known = br["n_unstable"].values[b, :n] >= 0
            for j in range(n - 1):
                if (U[j] - st["speed_m_s"]) * (U[j + 1] - st["speed_m_s"]) <= 0:
                    k = j if abs(U[j] - st["speed_m_s"]) <= abs(U[j + 1] - st["speed_m_s"]) else j + 1
                    if known[k] and not stab[k]:
                        xi = orbit(br, b, k)
                        curves.append((np.degrees(xi[:, -1]), xi[:, : m.wing.n_modes] @ m.wing.psi_tip / h))
        if curves:
            nc = len(curves)
            ds["orbit_beta_deg"] = (("orbit", "orbit_sample"), np.array([c[0] for c in curves]),
                                    {"units": "degree", "long_name": "store pitch along an unstable LCO at this speed"})
            ds["orbit_tip_over_h"] = (("orbit", "orbit_sample"), np.array([c[1] for c in curves]),
                                      {"units": "1", "long_name": "w_tip/h along an unstable LCO at this speed"})
            ds = ds.assign_coords(orbit=("orbit", np.arange(nc), {"units": "1", "long_name": "unstable LCO"}),
                                  orbit_sample=("orbit_sample", np.arange(256),
                                                {"units": "1", "long_name": "phase sample over one period"}))
    return ds
