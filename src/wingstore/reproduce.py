"""``wingstore reproduce``: every study of the paper, with its method and with the converged one.

Two named models (``wingstore.config.MODELS``) run side by side: ``paper`` — the
method as published (in-plane truncation to mxy = 200 modes, the eq 34 static
ROM) — runs every study; ``converged`` — exact membrane condensation,
rate-corrected ROM — runs the flutter boundary and the nonlinear studies again.
Every number the paper reports (``wingstore.paper``) gets one table row: the
paper's value, ours with each model, the differences, and whether the run's
resolution resolves it.

The large-deflection plate (``large-deflection``) runs the nonlinear studies a third time.  The studies live in
``wingstore.report``: ``plan`` (the models and the grids of every study), ``studies`` (one model's linear and
nonlinear studies), ``branch_studies`` (the seeding marches, the diagrams, the transitions from continuation, the
basins) and ``summary`` (the comparison table); this module runs them in order and writes the report.

Pipeline (each stage writes its NetCDF file into the output directory; files of
the converged model carry ``_converged``, those of the large-deflection plate ``_large_deflection``):

1. ``frequencies.nc`` (Fig. 3), ``modes.nc`` (plate mode shapes);
2. ``flutter_boundary[_converged].nc`` (Fig. 4; the span of minimum and maximum Uf is
   refined by Brent's method, so it does not depend on the grid), ``vg_029.nc``,
   ``vg_068.nc``; ``aero_checks.nc`` (ROM vs full lattice; the full run adds Uf vs
   the aerodynamic model, α and the wake length);
3. ``sweep[_converged]/sweep.nc`` — the nonlinear study (Figs. 5, 8–10, 17–20, 25–26);
4. ``histories[_converged].nc`` — Figs. 6, 7, 11–16 and the theory of Figs. 23–24;
5. ``rest_angles[_converged].nc`` — the freeplay rest angles (Fig. 6a), 10 s records;
6. ``beta0_sweep[_converged].nc`` — LCO amplitude vs β(0) (Fig. 21);
7. ``transition[_converged].nc`` — Up/Uf and jump speeds (Fig. 17) marched; ``branches/`` — the bifurcation
   diagrams of every model (seeded continuation); ``transitions_continuation[_converged].nc`` — Up/Uf, the jumps
   and the beta(0) thresholds from continuation, each with its interval (``wingstore.analysis.transitions``);
8. ``static_deflection.nc`` — tip deflection vs uniform pressure for the exact
   condensation, the paper's truncation at mxy = 50/200/800 and the linear plate;
9. figures (PNG + PDF), ``summary.json`` and ``report.html``.

``quick=True`` runs fewer cases with the same record lengths: Up, the jumps and the
β(0) thresholds come from continuation in both runs (their rows carry the marched
estimate beside, None where the quick grid does not resolve it); a quantity only a
grid gives (the Uf sensitivities) is not computed; every other row equals the full
run's.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import replace

import numpy as np

from . import paper
from .config import ModelConfig, Study
from .io.files import atomic_write_text, check_writable
from .io.results import jsonable, mode_shapes_dataset, vg_dataset, write_dataset
from .report.branch_studies import basin_study, beta0_thresholds, branch_studies, transition_dataset
from .report.plan import MODEL_NAMES, Plan, plan
from .report.studies import (aero_study, beta0_study, experiment_spectrum_study, histories_study,
                             linear_studies, rest_angle_study, static_study)
from .report.summary import _sel, _suffix, continuation_agreement, summarise, transition_table

__all__ = ["Plan", "plan", "reproduce", "MODEL_NAMES"]

log = logging.getLogger(__name__)


# --- the pipeline ---------------------------------------------------------------------------------

def reproduce(out_dir, quick: bool = False, progress: bool = True, workers: int | None = 0,
              resolution: Plan | None = None) -> dict:
    """Run every study, write data, figures and ``report.html`` into ``out_dir``; returns the summary.

    ``workers``: local worker processes for the sweeps and the bifurcation diagrams; 0 (default) runs everything
    in this process; ``None`` (the command line's default) runs the sweeps here (the engine already uses every
    core; two workers measured no faster) and the diagrams in one process per core — worker processes are
    started by ``spawn``, so a script that asks for them needs the ``if __name__ == "__main__":`` guard.
    ``resolution`` overrides the grids of :func:`plan` (the tests use a tiny one).
    """
    from .analysis.flutter import vg_sweep
    from .model import build_model
    from .report.figures import make_figures
    from .report.html import write_report
    from .sweep import run_sweep

    out = check_writable(out_dir, what="out", directory=True)
    p = resolution or plan(quick)
    t0 = time.perf_counter()
    timings = {}
    ds = {}
    cfgs = {m: ModelConfig.preset(m) for m in MODEL_NAMES}
    cfg = cfgs["paper"]

    model = build_model(cfg)
    ds["modes"] = mode_shapes_dataset(model.wing.modes, config=cfg)
    spans = np.round(np.linspace(0.0, 0.7, p.spans_linear), 4)
    spans = np.unique(np.concatenate([spans, paper.STORE_SPANS]))
    uf = {}
    for m in ("paper", "converged"):  # the large-deflection plate has the converged model's linear system
        fr, ds[f"flutter_boundary{_suffix(m)}"] = linear_studies(cfgs[m], spans, progress, frequencies=m == "paper")
        if m == "paper":
            ds["frequencies"] = fr
        fb = ds[f"flutter_boundary{_suffix(m)}"]
        uf[m] = {s: float(_sel(fb, "store_span", s)["flutter_speed"]) for s in paper.STORE_SPANS}
    ds[f"flutter_boundary{_suffix('large-deflection')}"] = ds[f"flutter_boundary{_suffix('converged')}"]
    uf["large-deflection"] = uf["converged"]
    for s in (0.29, 0.68):
        speeds = np.linspace(2.0, 1.5 * uf["paper"][s], p.vg_speeds)
        ds[f"vg_{int(round(100 * s)):03d}"] = vg_dataset(vg_sweep(build_model(cfg.with_store_span(s)), speeds), cfg)
    timings["linear_s"] = time.perf_counter() - t0

    t = time.perf_counter()
    ds["aero"] = aero_study(cfg, p.aero_sensitivity, uf["paper"], progress)
    ds["static"] = static_study(cfg, p.static_mxy)
    timings["aero_and_static_s"] = time.perf_counter() - t

    for m in MODEL_NAMES:
        sfx = _suffix(m)
        t = time.perf_counter()
        # the models beside the paper's: I.C.1 only (what their rows and overlays use: the nonlinear study's
        # amplitudes, Up and the jumps, the I.C.1 overlays of Figs. 5, 8-10, 17, 25-26)
        sweep = p.sweep if m == "paper" else replace(p.sweep, initial_conditions=(1,))
        study = Study(config=cfgs[m], sweep=sweep)
        ds[f"sweep{sfx}"] = run_sweep(study, out / f"sweep{sfx}", workers=workers or 0, progress=progress,
                                      uf={s: uf[m][s] for s in sweep.store_spans}, replace=True)
        # the grid's estimates of the comparison table's rows with their round-off check (the grid resolves them)
        ds[f"transition{sfx}"] = transition_table(ds[f"sweep{sfx}"], config=cfgs[m], study=study,
                                                  copies=p.roundoff_copies if p.resolves_grids else 0,
                                                  spans=tuple(paper.UP_OVER_UF))
        timings[f"sweep_{m}_s"] = time.perf_counter() - t
        t = time.perf_counter()
        ds[f"histories{sfx}"] = histories_study(cfgs[m], uf[m], p.history_duration, progress, lyapunov=m == "paper")
        ds[f"rest_angles{sfx}"] = rest_angle_study(cfgs[m], uf[m], p.history_duration)
        ds[f"experiment{sfx}"] = experiment_spectrum_study(cfgs[m], progress, p.experiment_ensemble)
        ds[f"beta0{sfx}"] = beta0_study(cfgs[m], p.beta0_points, p.beta0_duration, progress)
        timings[f"histories_{m}_s"] = time.perf_counter() - t

    readings = None
    if p.inplane_readings:  # the readings of the paper's in-plane expansion against the paper's numbers
        from .report.readings import readings_table

        t = time.perf_counter()
        readings = readings_table(uf["paper"], p.history_duration)
        timings["inplane_readings_s"] = time.perf_counter() - t

    t = time.perf_counter()
    diagrams, trans = branch_studies(cfgs, uf, p, progress,
                                     workers=(os.cpu_count() or 1) if workers is None else workers)
    branches = diagrams["paper"]
    for m in MODEL_NAMES:
        ds[f"branches{_suffix(m)}"] = diagrams[m]
    timings["branches_s"] = time.perf_counter() - t
    t = time.perf_counter()
    for m in MODEL_NAMES:
        ds[f"transitions_continuation{_suffix(m)}"] = transition_dataset(
            trans[m], beta0_thresholds(cfgs[m], ds[f"beta0{_suffix(m)}"], p), cfgs[m])
    timings["beta0_thresholds_s"] = time.perf_counter() - t
    t = time.perf_counter()
    ds["basins"] = basin_study(cfg, p, branches, progress)
    timings["basins_s"] = time.perf_counter() - t

    files = {"modes": "modes.nc", "frequencies": "frequencies.nc", "vg_029": "vg_029.nc", "vg_068": "vg_068.nc",
             "aero": "aero_checks.nc", "static": "static_deflection.nc", "basins": "basins_068_d05_26ms.nc"}
    for m in MODEL_NAMES:
        sfx = _suffix(m)
        files |= {f"transition{sfx}": f"transition{sfx}.nc", f"histories{sfx}": f"histories{sfx}.nc",
                  f"transitions_continuation{sfx}": f"transitions_continuation{sfx}.nc",
                  f"rest_angles{sfx}": f"rest_angles{sfx}.nc", f"beta0{sfx}": f"beta0_sweep{sfx}.nc",
                  f"experiment{sfx}": f"experiment_ensemble{sfx}.nc"}
        if m != "large-deflection":
            files[f"flutter_boundary{sfx}"] = f"flutter_boundary{sfx}.nc"
    for key, name in files.items():
        write_dataset(ds[key], out / name)
    branch_files = []
    for m in MODEL_NAMES:
        for (s, d), b in diagrams[m].items():
            name = f"branches/branches{_suffix(m)}_{int(round(100 * s)):03d}_d{str(d).replace('.', '')}.nc"
            write_dataset(b, out / name)
            branch_files.append(name)

    t = time.perf_counter()
    figures = make_figures(ds, out / "figures", pdf=not quick)
    timings["figures_s"] = time.perf_counter() - t
    rows = summarise(ds, p, model.wing.modes.frequencies_hz, cfg)
    timings["total_s"] = time.perf_counter() - t0
    st = ds["static"]
    summary = {"quick": quick, "resolution": p.label, "models": list(MODEL_NAMES), "comparison": rows,
               "truncation_energy_ratio_mxy200": [float(v) for v in
                                                  st["membrane_energy_ratio"].sel(condensation="mxy=200").values],
               "timings": timings, "data": sorted([*files.values(), *branch_files,
                                                   *(f"sweep{_suffix(m)}/sweep.nc" for m in MODEL_NAMES)]),
               "figures": [f["png"] for f in figures if f.get("png")]}
    if p.resolves_grids:
        summary["continuation_vs_march"] = continuation_agreement(rows, float(np.diff(p.sweep.speed_ratios).max()))
    if readings is not None:
        summary["inplane_readings"] = readings
    atomic_write_text(out / "summary.json", json.dumps(jsonable(summary), indent=2, allow_nan=False))
    write_report(out / "report.html", figures, rows, summary)
    return summary
