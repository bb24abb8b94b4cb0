"""Branches of a problem traced from its onsets, and their Dataset (:func:`lco_branches`, the public API)."""

from __future__ import annotations

import time

import numpy as np

from ...config.checks import check_speed_range, check_value
from .continuation import continue_branch
from .onset import onset, pattern_name, side_patterns
from .problem import GROWTH_TOL, BranchProblem, wing_problem
from .seeded import add_march, march_to_dict, seeded_branches, wing_lyapunov
from .seeding import march_wing
from .stability import REFINE_LEVELS, _period, analyse_branch

__all__ = ["trace_branches", "lco_branches", "branches_dataset", "branches_to_dict", "clip_to_range", "MAX_HARMONICS"]


def trace_branches(problem: BranchProblem, speed_range=(18.0, 34.0), harmonics: int = 15, *,
                   starts=("engaged",), stability: bool = True, stability_harmonics: int | None = None,
                   stability_every: int = 1, growth_tol: float = GROWTH_TOL, locate: bool = True,
                   onset_range=(2.0, 60.0), refine_levels: int = REFINE_LEVELS,
                   **continuation) -> tuple[list, dict]:
    """Onsets, branches, stability and events of ``problem`` (the objects behind :func:`lco_branches`).

    Returns (branches, onsets) with ``onsets`` the :class:`Onset` of each kind in ``("engaged",
    "inside")`` that applies.  With several gapped springs (several stores) every combination of sides of the
    kinds in ``starts`` (:func:`~wingstore.analysis.branches.onset.side_patterns`; ``"mixed"``: some springs
    engaged, some inside their gaps) has its onset, keyed by its name (``engaged`` for every spring on its + edge,
    ``inside``, ``sides +-``, …), and each gives a branch.
    """
    several = len(problem.gapped) > 1
    if not several:
        onsets = {"engaged": onset(problem, "engaged", onset_range, growth_tol=growth_tol)}
        if problem.gapped:
            onsets["inside"] = onset(problem, "inside", onset_range, growth_tol=growth_tol)
        keys = {st: [st] for st in starts}
    else:
        onsets, keys = {}, {}
        for kind in ("engaged", "inside", "mixed"):
            if kind == "mixed" and kind not in starts:
                continue
            keys[kind] = []
            for sides in side_patterns(problem, kind):
                name = pattern_name(problem, sides)
                onsets[name] = onset(problem, "engaged", onset_range, growth_tol=growth_tol, sides=sides)
                keys[kind].append(name)
    branches = []
    for o in (onsets[k] for st in starts for k in keys.get(st, ()) if k in onsets):
        if o.speed is None:
            continue
        lo, hi = map(float, speed_range)  # from the onset, which may lie outside the range, into it
        br = continue_branch(problem, o, harmonics, (min(lo, o.speed), max(hi, o.speed)), **continuation)
        tol = continuation.get("newton_tol", 1e-10)
        it = continuation.get("max_iter", 10)
        analyse_branch(br, stability, stability_harmonics, growth_tol, locate, tol, it, stability_every,
                       refine_levels=refine_levels)
        branches.append(br)
    return branches, onsets


_VARS = {
    "speed_m_s": ("m/s", "flight speed U"),
    "w_tip_rms_over_h": ("1", "wing-tip displacement rms over the period (about zero) / plate thickness h"),
    "w_tip_peak_over_h": ("1", "largest |wing-tip displacement| over the period / h"),
    "w_tip_mean_over_h": ("1", "mean wing-tip displacement (DC harmonic) / h"),
    "beta_rms_deg": ("deg", "store pitch rms over the period (about zero)"),
    "beta_mean_deg": ("deg", "mean store pitch (DC harmonic)"),
    "beta_peak_deg": ("deg", "largest |store pitch| over the period"),
    "frequency_hz": ("Hz", "LCO frequency omega/2pi"),
    "x_min_over_gap": ("1", "smallest spring deflection x_s = a.xi at the half steps / gap delta"),
    "x_max_over_gap": ("1", "largest spring deflection x_s at the half steps / gap delta"),
    "tail_share": ("1", "share of the oscillation energy in the top third of the harmonics (truncation indicator)"),
}


def _store_vars(problem: BranchProblem) -> dict:
    """The per-store variables of several stores (the first store's are the plain ``beta_*`` and ``x_*``)."""
    out = {}
    if len(problem.beta_indices) > 1:
        for name in problem.store_names[1:]:
            out[f"beta_rms_{name}_deg"] = ("deg", f"store {name}'s pitch rms over the period (about zero)")
            out[f"beta_mean_{name}_deg"] = ("deg", f"store {name}'s mean pitch (DC harmonic)")
            out[f"beta_peak_{name}_deg"] = ("deg", f"largest |pitch| of store {name} over the period")
    for j, name in enumerate(problem.spring_names[1:], start=1):
        if problem.springs[j].gap > 0:
            out[f"x_min_over_gap_{name}"] = ("1", f"smallest spring deflection of store {name} / its gap")
            out[f"x_max_over_gap_{name}"] = ("1", f"largest spring deflection of store {name} / its gap")
    return out


def _attrs(units, long_name, **extra):
    return dict(units=units, long_name=long_name, **extra)


def clip_to_range(branches, lo: float, hi: float) -> None:
    """Keep, in place, each branch's points, folds, bifurcations and grazings whose speed lies in [lo, hi] [m/s]
    (the range asked for: a branch traced from an onset outside it, or seeded, runs past it)."""
    for br in branches:
        def inside(y, hb=br.hb):
            return lo <= hb.speed(y) <= hi

        br.points = [p for p in br.points if inside(p.y)]
        br.folds = [f for f in br.folds if inside(f.y)]
        br.bifurcations = [b for b in br.bifurcations if inside(b["point"].y)]
        br.grazing = [g for g in br.grazing if inside(g["point"].y)]


def lco_branches(model_or_problem, gap_ratio: float = 0.0, speed_range=(18.0, 34.0), harmonics: int = 15, *,
                 plate_nonlinearity: bool = True, plate_law_tol: float | None = None, cubic_tol: float | None = None,
                 starts=("engaged", "inside"),
                 stability: bool = True,
                 stability_harmonics: int | None = None, stability_every: int = 1, growth_tol: float = GROWTH_TOL,
                 locate: bool = True, n_multipliers: int = 6, keep_harmonics: bool = True, seed: bool = False,
                 seed_speeds=None, seed_ics=(1, 2, 3), seed_duration: float = 20.0, seed_runs=None,
                 seed_lyapunov: bool = True, refine_levels: int = REFINE_LEVELS, **continuation):
    """LCO branches in the flight speed, with stability, folds and bifurcations, as an xarray Dataset.

    Parameters
    ----------
    model_or_problem
        An ``AeroelasticModel`` (through :func:`wing_problem` with ``gap_ratio`` and
        ``plate_nonlinearity``) or a :class:`BranchProblem`.
    plate_nonlinearity, plate_law_tol
        The plate's nonlinear force and the truncation of its law (``[integrator]`` keys of the same names; None:
        ``Integrator``'s default).  ``cubic_tol`` is the deprecated name of ``plate_law_tol``.
    speed_range
        (U_min, U_max) [m/s]: every point returned lies in it (a branch is continued from its onset, which may
        lie outside, and ends when it leaves the range).  With a model, both ends must be speeds its discrete
        system represents (``wingstore.analysis.simulate.check_speed``: Mach 0.3, the time step's resolution).
    harmonics
        H: harmonics 0…H of the displacements.
    starts
        ``"engaged"`` (the onset about the rest point: offset on a gap edge for d > 0) and
        ``"inside"`` (the oscillatory onset of the spring-free system about ξ = 0, d > 0 only; on the
        wing its orbits are unstable, the gap interior being statically divergent).  One branch each.  With
        several stores (each with its own gap) ``"engaged"`` is every combination of edges (one of each mirror
        pair: ``engaged``, ``sides +-``, …), ``"inside"`` every store inside its gap, and ``"mixed"`` the
        combinations of some engaged and some free (``wingstore.analysis.branches.onset.side_patterns``).
    stability
        Floquet multipliers of every point (Hill's method for maps, ``wingstore.analysis.floquet``),
        with ``stability_harmonics`` H_s ≤ H (default H: the trivial multiplier is then exactly 1),
        at every ``stability_every``-th point (the others get ``n_unstable`` = -1).
    growth_tol
        A point is stable when every non-trivial Floquet growth ln|ρ|/T ≤ this [1/s] (the
        flutter criterion of ``wingstore.analysis.flutter``); a change of the number of unstable
        multipliers between analysed points that no fold explains is a bifurcation, classified by
        the crossing multiplier and located where its growth crosses ``growth_tol``.
    refine_levels
        A point whose largest growth is marginal (within ``stability.MARGINAL_BAND`` × ``growth_tol`` of 0) is
        re-solved with 5, 10, … more harmonics until two levels agree, at most this many levels (0: never;
        ``wingstore.analysis.branches.stability.refined_floquet``).
    seed
        Also continue, both ways in speed, every periodic attractor of a coarse march that lies on no branch
        yet (``wingstore.analysis.branches.seeding``): the march at ``seed_speeds`` [m/s] (default: every 1 m/s of
        ``speed_range``) × the paper's initial conditions ``seed_ics``, ``seed_duration`` s each, or the
        given ``seed_runs`` (:class:`~wingstore.analysis.branches.seeding.MarchedRun`; needed for a
        :class:`BranchProblem`).  Speeds with no periodic attractor are marched again with the Lyapunov
        exponent (``seed_lyapunov``) and marked as bands.  The Dataset then also has the dimensions
        ``marched`` (every record, its class and the branch it lies on) and ``band``.
    continuation
        Passed to :func:`continue_branch` (``max_points``, ``ds_max``, ``freeplay``, ``n_time``, …).

    Returns
    -------
    xarray.Dataset with dimensions ``branch``, ``point``, ``multiplier``, ``fold``,
    ``bifurcation``, ``grazing`` (and ``harmonic``, ``dof``); every variable carries ``units`` and
    ``long_name``.  With a model, ``validity`` (branch, point) judges every point by the rule of a time march
    (``wingstore.analysis.lco.validity``: tip deflection and store pitch within the theories' ranges).
    :func:`branches_to_dict` gives the CLI's view.
    """
    from ...config import Freeplay
    from ...config.compat import plate_law_tolerance

    t0 = time.perf_counter()
    _check_branch_arguments(model_or_problem, gap_ratio, speed_range, harmonics, plate_nonlinearity, starts,
                            stability, stability_harmonics, stability_every, growth_tol, locate, n_multipliers,
                            keep_harmonics)
    check_value("refine_levels", refine_levels, "int", 0, 10)
    lo, hi = check_speed_range(speed_range)
    model = None
    if isinstance(model_or_problem, BranchProblem):
        problem = model_or_problem
    else:
        from ..simulate import check_speed

        model = model_or_problem
        Freeplay(gap_ratio=gap_ratio)  # the gap's limits, named as everywhere
        for u in (lo, hi):
            check_speed(model, u, "speed_range")
        tol = plate_law_tolerance(plate_law_tol, cubic_tol, "lco_branches")
        problem = wing_problem(model, gap_ratio, plate_nonlinearity, tol)
    branches, onsets = trace_branches(problem, (lo, hi), harmonics, starts=starts, stability=stability,
                                      stability_harmonics=stability_harmonics, stability_every=stability_every,
                                      growth_tol=growth_tol, locate=locate, refine_levels=refine_levels,
                                      **continuation)
    orbits = bands = None
    if seed:
        runs, lyap = seed_runs, None
        if runs is None:
            if isinstance(model_or_problem, BranchProblem):
                raise ValueError("seed_runs: seeding a BranchProblem needs its marched runs (seeding.march_problem)")
            lo, hi = map(float, speed_range)
            speeds = np.arange(lo, hi + 1e-9, 1.0) if seed_speeds is None else np.asarray(seed_speeds, float)
            runs = march_wing(model_or_problem, gap_ratio, speeds, seed_ics, seed_duration, plate_nonlinearity)
            if seed_lyapunov:
                lyap = wing_lyapunov(model_or_problem, gap_ratio, seed_duration, plate_nonlinearity)
        new, orbits, bands = seeded_branches(problem, runs, harmonics, speed_range, known=branches,
                                             stability=stability, stability_harmonics=stability_harmonics,
                                             stability_every=stability_every, growth_tol=growth_tol, locate=locate,
                                             lyapunov=lyap, refine_levels=refine_levels, **continuation)
        branches = branches + new
    clip_to_range(branches, lo, hi)
    ds = branches_dataset(problem, branches, onsets, growth_tol=growth_tol, n_multipliers=n_multipliers,
                          keep_harmonics=keep_harmonics)
    ds.attrs.update(speed_min_m_s=lo, speed_max_m_s=hi)
    if model is not None:
        from ..lco import validity

        cfg = model.config
        val = np.full(ds["speed_m_s"].shape, "", dtype=object)
        for i in range(ds.sizes.get("branch", 0)):
            for j in range(int(ds["n_points"][i])):
                val[i, j] = validity(float(ds["w_tip_peak_over_h"][i, j]), float(ds["beta_peak_deg"][i, j]),
                                     cfg.plate.thickness, cfg.planform.root_chord, cfg.plate.theory)
        ds["validity"] = (("branch", "point"), val,
                          _attrs("1", "ok, or why the orbit lies outside the model's validity (tip deflection, store "
                                      "pitch; wingstore.analysis.lco.validity); empty past the branch's points"))
    if orbits is not None:
        add_march(ds, orbits, bands)
    ds.attrs["seconds"] = time.perf_counter() - t0
    return ds


#: most harmonics of a branch (the command line's bound: the balance grows like H² per Newton step)
MAX_HARMONICS = 60


def _check_branch_arguments(model_or_problem, gap_ratio, speed_range, harmonics, plate_nonlinearity, starts,
                            stability, stability_harmonics, stability_every, growth_tol, locate, n_multipliers,
                            keep_harmonics) -> None:
    """:func:`lco_branches`' arguments, checked before any work (``wingstore.config.check_value``)."""
    from ...config import MAX_GAP_RATIO, MAX_SPEED, ConfigError, check_range, check_value
    from ...model import AeroelasticModel

    if not isinstance(model_or_problem, (AeroelasticModel, BranchProblem)):
        raise ConfigError(f"model_or_problem: expected an AeroelasticModel or a BranchProblem, got "
                          f"{type(model_or_problem).__name__}")
    check_value("gap_ratio", gap_ratio, "float", 0, MAX_GAP_RATIO)
    check_range("speed_range", speed_range, 0, MAX_SPEED, why=" m/s (incompressible lattice: Mach <= 0.3)")
    check_value("harmonics", harmonics, "int", 1, MAX_HARMONICS)
    for name, v in (("plate_nonlinearity", plate_nonlinearity), ("stability", stability), ("locate", locate),
                    ("keep_harmonics", keep_harmonics)):
        check_value(name, v, "bool")
    starts = check_value("starts", (starts,) if isinstance(starts, str) else starts, "tuple[str, ...]")
    if not starts or any(x not in ("engaged", "inside", "mixed") for x in starts):
        raise ConfigError(f"starts: expected 'engaged', 'inside' and/or 'mixed' (got {starts!r})")
    check_value("stability_harmonics", stability_harmonics, "int | None", 1, harmonics,
                why=" (at most the branch's harmonics)")
    check_value("stability_every", stability_every, "int", 1, 10**6)
    check_value("growth_tol", growth_tol, "float", 0, None)
    check_value("n_multipliers", n_multipliers, "int", 1, 10**4)


def branches_dataset(problem: BranchProblem, branches: list, onsets: dict, growth_tol: float = GROWTH_TOL,
                     n_multipliers: int = 6, keep_harmonics: bool = True):
    """The Dataset of :func:`lco_branches` from the objects of :func:`trace_branches`."""
    import xarray as xr

    H = branches[0].hb.H if branches else 0
    harmonics = H
    stability = any(p.floquet is not None for b in branches for p in b.points)
    stability_harmonics = next((p.floquet.harmonics for b in branches for p in b.points if p.floquet is not None),
                               None)
    nb = len(branches)
    npt = max([len(b.points) for b in branches], default=0)
    n = problem.n_dof
    VARS = dict(_VARS) | _store_vars(problem)
    data = {k: np.full((nb, npt), np.nan) for k in VARS}
    stable = np.zeros((nb, npt), bool)
    n_unst = np.full((nb, npt), -1, np.int64)
    growth = np.full((nb, npt), np.nan)
    triv = np.full((nb, npt), np.nan)
    st_h = np.full((nb, npt), -1, np.int64)
    refined = np.zeros((nb, npt), bool)
    mre = np.full((nb, npt, n_multipliers), np.nan)
    mim = np.full((nb, npt, n_multipliers), np.nan)
    xre = np.full((nb, npt, H + 1, n), np.nan)
    xim = np.full((nb, npt, H + 1, n), np.nan)
    folds, bifs, grz = [], [], []
    for i, br in enumerate(branches):
        hb = br.hb
        for j, p in enumerate(br.points):
            o = hb.outputs(p.y)
            for k in VARS:
                data[k][i, j] = o.get(k, np.nan)
            if keep_harmonics:
                X = hb.xi(p.y)
                xre[i, j], xim[i, j] = X.real, X.imag
            if p.floquet is not None:
                fr = p.floquet
                T = _period(hb, p)
                r = fr.nontrivial()[:n_multipliers]
                mre[i, j, : r.size], mim[i, j, : r.size] = r.real, r.imag
                gr = np.log(np.abs(fr.nontrivial())) / T
                growth[i, j] = gr.max()
                n_unst[i, j] = int(np.sum(gr > growth_tol))
                stable[i, j] = n_unst[i, j] == 0
                triv[i, j] = fr.trivial_error
                st_h[i, j], refined[i, j] = fr.balance_harmonics, fr.refined
        for f in br.folds:
            o = hb.outputs(f.y)
            folds.append((i, o["speed_m_s"], o["w_tip_rms_over_h"], o["frequency_hz"], o["beta_rms_deg"]))
        for b in br.bifurcations:
            o = hb.outputs(b["point"].y)
            bifs.append((i, b["kind"], o["speed_m_s"], o["w_tip_rms_over_h"], o["frequency_hz"], b["multiplier"]))
        for g in br.grazing:
            o = hb.outputs(g["point"].y)
            grz.append((i, g["edge"], o["speed_m_s"], o["w_tip_rms_over_h"], o["frequency_hz"]))
    bp = ("branch", "point")
    ds = xr.Dataset()
    for k, (u, ln) in VARS.items():
        ds[k] = (bp, data[k], _attrs(u, ln))
    ds["stable"] = (bp, stable, _attrs("1", f"all non-trivial Floquet growth rates ln|rho|/T <= {growth_tol:g} 1/s "
                                          "(False where not computed: see n_unstable)"))
    ds["n_unstable"] = (bp, n_unst, _attrs("1", "non-trivial Floquet multipliers with growth above the tolerance "
                                                "(-1: not computed)"))
    ds["floquet_growth_1_s"] = (bp, growth, _attrs("1/s", "largest non-trivial Floquet growth rate ln|rho|/T"))
    ds["trivial_multiplier_error"] = (bp, triv, _attrs("1", "|rho_trivial - 1| of Hill's method"))
    ds["stability_harmonics"] = (bp, st_h, _attrs("1", "H of the balance whose Floquet multipliers gave the "
                                                      "stability (more than harmonics where refined; -1: none)"))
    ds["stability_refined"] = (bp, refined, _attrs("1", "largest growth in the marginal band: re-solved with more "
                                                        "harmonics until two levels agreed "
                                                        "(stability.refined_floquet)"))
    ds["multiplier_real"] = (bp + ("multiplier",), mre, _attrs("1", "real part of the non-trivial per-period "
                                                                    "Floquet multipliers rho, by |rho| descending"))
    ds["multiplier_imag"] = (bp + ("multiplier",), mim, _attrs("1", "imaginary part of the same multipliers"))
    if keep_harmonics:
        hd = bp + ("harmonic", "dof")
        ds["xi_real"] = (hd, xre, _attrs("m sqrt(kg) | rad", "real part of the displacement harmonics Xi_k "
                                         "(w(phi) = Xi_0 + 2 Re sum_k Xi_k e^{ik phi}; states at the steps)"))
        ds["xi_imag"] = (hd, xim, _attrs("m sqrt(kg) | rad", "imaginary part of the displacement harmonics"))
    ds["n_points"] = ("branch", np.array([len(b.points) for b in branches], np.int64),
                      _attrs("1", "points of the branch (the rest of the point axis is NaN)"))
    ds["branch_start"] = ("branch", np.array([b.start.about for b in branches], object),
                          _attrs("1", "onset the branch starts from: linear (d = 0), engaged (about the offset "
                                      "rest point on a gap edge), inside (about xi = 0 in the gap) or seeded "
                                      "(from a marched attractor, continued both ways)"))
    ds["stop_reason"] = ("branch", np.array([b.stop_reason for b in branches], object),
                         _attrs("1", "why the continuation ended"))
    ds["branch_seconds"] = ("branch", np.array([b.seconds for b in branches]), _attrs("s", "continuation time"))
    ds["stability_seconds"] = ("branch", np.array([b.stability_seconds for b in branches]),
                               _attrs("s", "Floquet analysis time"))
    for name, rows, cols in (
        ("fold", folds, [("branch", "1", "branch index", int), ("speed_m_s", "m/s", "speed of the fold", float),
                         ("w_tip_rms_over_h", "1", "wing-tip rms / h at the fold", float),
                         ("frequency_hz", "Hz", "LCO frequency at the fold", float),
                         ("beta_rms_deg", "deg", "store pitch rms at the fold", float)]),
        ("bifurcation", bifs, [("branch", "1", "branch index", int),
                               ("kind", "1", "branch_point | period_doubling | neimark_sacker | grazing "
                                             "(a stability change at a contact-set change)", object),
                               ("speed_m_s", "m/s", "speed of the bifurcation (|rho| = 1)", float),
                               ("w_tip_rms_over_h", "1", "wing-tip rms / h there", float),
                               ("frequency_hz", "Hz", "LCO frequency there", float),
                               ("multiplier", "1", "the critical multiplier", complex)]),
        ("grazing", grz, [("branch", "1", "branch index", int),
                          ("edge", "1", "which extremum of x_s touches which gap edge", object),
                          ("speed_m_s", "m/s", "speed of the grazing orbit", float),
                          ("w_tip_rms_over_h", "1", "wing-tip rms / h there", float),
                          ("frequency_hz", "Hz", "LCO frequency there", float)]),
    ):
        for c, (key, u, ln, typ) in enumerate(cols):
            vals = np.array([r[c] for r in rows], dtype=typ if typ is not complex else complex)
            if typ is complex:
                ds[f"{name}_multiplier_real"] = (name, vals.real, _attrs(u, ln + " (real part)"))
                ds[f"{name}_multiplier_imag"] = (name, vals.imag, _attrs(u, ln + " (imaginary part)"))
            else:
                ds[f"{name}_{key}"] = (name, vals, _attrs(u, f"{name}: {ln}"))
    for key, val, u, ln in (
        ("flutter_speed_m_s", problem.flutter_speed, "m/s", "linear flutter speed (wingstore.analysis.flutter)"),
        ("flutter_frequency_hz", problem.flutter_frequency_hz, "Hz", "linear flutter frequency"),
        ("onset_speed_m_s", onsets["engaged"].speed, "m/s",
         "onset of the linearisation about the rest point (offset on a gap edge for d > 0)"),
        ("onset_frequency_hz", onsets["engaged"].frequency_hz, "Hz", "frequency at that onset"),
        ("onset_inside_speed_m_s", onsets["inside"].speed if "inside" in onsets else None, "m/s",
         "oscillatory onset of the spring-free system inside the gap (about xi = 0)"),
        ("onset_inside_frequency_hz", onsets["inside"].frequency_hz if "inside" in onsets else None, "Hz",
         "frequency at that onset"),
    ):
        ds[key] = ((), float("nan") if val is None else float(val), _attrs(u, ln))
    if len(problem.springs) > 1:  # several stores: every combination's onset
        names = list(onsets)
        ds["onset_about"] = ("onset", np.array(names, object),
                             _attrs("1", "rest point of the onset: engaged (every store's spring on its + edge), "
                                         "inside (every store inside its gap) or sides <s> (each gapped store's "
                                         "side: + / - edge, 0 inside)"))
        for key, attr, u, ln in (("onset_speeds_m_s", "speed", "m/s", "onset speed of that rest point"),
                                 ("onset_frequencies_hz", "frequency_hz", "Hz", "frequency at that onset")):
            vals = [getattr(onsets[k], attr) for k in names]
            ds[key] = ("onset", np.array([np.nan if v is None else v for v in vals], float), _attrs(u, ln))
    ds.attrs.update({k: v for k, v in problem.attrs.items()})
    ds.attrs.update(harmonics=harmonics, stability_harmonics=int(stability_harmonics or 0) if stability else 0,
                    growth_tol_1_s=growth_tol, freeplay_method=branches[0].hb.freeplay if branches else "exact",
                    n_time=branches[0].hb.Nt if branches else 0,
                    method="harmonic balance of the discrete-time map (exact elimination of the aerodynamic "
                           "states per harmonic), pseudo-arclength continuation, Hill's method for maps")
    return ds


def branches_to_dict(ds) -> dict:
    """The CLI's view of :func:`lco_branches`: ``branches`` (dicts of equal-length lists) and ``folds``."""
    out = {k: (None if not np.isfinite(float(ds[k])) else float(ds[k])) for k in
           ("flutter_speed_m_s", "flutter_frequency_hz", "onset_speed_m_s", "onset_frequency_hz",
            "onset_inside_speed_m_s")}
    brs = []
    for i in range(ds.sizes.get("branch", 0)):
        n = int(ds["n_points"][i])
        d = {"start": str(ds["branch_start"].values[i]), "stop_reason": str(ds["stop_reason"].values[i])}
        more = [k for k in ds.data_vars if k.startswith("beta_rms_") and k != "beta_rms_deg"]  # further stores
        for k in ("speed_m_s", "w_tip_rms_over_h", "beta_rms_deg", "frequency_hz", *more):
            d[k] = [float(v) for v in ds[k].values[i, :n]]
        computed = ds["n_unstable"].values[i, :n] >= 0
        d["stable"] = [bool(s) if c else None for s, c in zip(ds["stable"].values[i, :n], computed)]
        if "validity" in ds:
            d["validity"] = [str(v) for v in ds["validity"].values[i, :n]]
        brs.append(d)
    out["branches"] = brs
    out["folds"] = [{"branch": int(ds["fold_branch"][j]), "speed_m_s": float(ds["fold_speed_m_s"][j]),
                     "w_tip_rms_over_h": float(ds["fold_w_tip_rms_over_h"][j])} for j in range(ds.sizes.get("fold", 0))]
    out["bifurcations"] = [{"branch": int(ds["bifurcation_branch"][j]), "kind": str(ds["bifurcation_kind"].values[j]),
                            "speed_m_s": float(ds["bifurcation_speed_m_s"][j]),
                            "w_tip_rms_over_h": float(ds["bifurcation_w_tip_rms_over_h"][j])}
                           for j in range(ds.sizes.get("bifurcation", 0))]
    out.update(march_to_dict(ds))
    return out
