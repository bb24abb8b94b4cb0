"""Throughput of the engine against the per-case reference loop and the machine's GEMM rate, and how cost grows.

    python benchmarks/run.py [--json] [--steps-duration 0.5] [--paper-duration 10] [--repeats 3] [--no-scaling]
                             [--no-studies] [--clearance N]

Every figure is measured in this one run on this machine; each throughput and the GEMM rate is the best of
``--repeats`` repetitions (timeit's convention: the machine is shared and slower runs are interference).  The
engine's flop counts come from its own work counters (``wingstore.analysis.engine.counted_flops``: the work it
actually did, so extra iterations at large amplitude are counted, not held against it).  Keys:

- ``gemm_gflops``: float64 GEMM (2000³) on all cores — the machine's peak in practice;
- ``engine_gflops`` (batch 1000, one linear system) and ``engine_share_of_gemm``;
- ``speedup_vs_loop_batch1000``: engine case-steps/s over those of ``simulate_reference`` (a plain NumPy loop);
- ``paper_study_seconds``, ``paper_study_gflops`` and ``paper_study_gflops_over_batch1000_gflops``: the paper's
  whole nonlinear study (4 store locations x 5 gaps x 30 speeds x 3 initial conditions = 1800 cases, 120 linear
  systems of 15 cases) for ``--paper-duration`` seconds of simulated time;
- ``stages_batch1000``, ``stages_large_amplitude``: the kernel's time split over its stages (aerodynamics: the
  linear recursion Φx and Γf; solve: the trial states, convergence tests, Newton matrices and solves; force: the
  force law; record: the update, divergence test and records), fractions of the processor cycles, one thread,
  batch 1000 at small amplitude and the 200 large-amplitude cases of the large-deflection comparison (von Kármán
  and large-deflection plates), with the force evaluations per case-step;
- ``cold_start_seconds``: a fresh numba cache (warm model cache), a 1-case simulate in a new process, start to end,
  and ``cold_start_split``: that process's imports, its first ``simulate`` (wall and CPU seconds), the seconds of
  each outermost numba compilation (``compile_seconds``) and of each compiled function's own compilation, less the
  compilations it started on its way (``compile_seconds_own``, largest first; ``compiled_functions`` of them);
  ``cold_start_fresh_model_seconds``: the same with an empty model cache too (the model built);
- ``large_deflection_cost_over_von_karman``: cost per case-step of the large-deflection plate over the converged
  von Kármán plate's, the same 200 cases at large amplitude (tip 20 h at the start, 0.68, 30 m/s);
- ``branch_100_points_h15_seconds`` (continuation only) and ``..._with_stability_seconds`` (Floquet multipliers at
  every point): one LCO branch of 100 points at H = 15 (0.68, d = 0, converged plate);
- ``basin_map_64x64_seconds``: a 64 x 64 basin map at 0.68, 26 m/s, d = 0.5, 10 s simulated, end to end;
- ``scaling``: cost per case-step and GFLOP/s against the batch size (one system), the number of linear systems at
  fixed total cases, the number of plate modes and the lattice size, each with a fitted exponent of the cost per
  case-step (log-log slope);
- ``clearance`` (only with ``--clearance N``: N samples per study, e.g. 128, about a minute on 2 cores): the
  clearance budgets (10,000 samples at one speed <= 180 s, 10 speeds x 4,096 samples <= 600 s, on 2 cores) for the
  studies of ``benchmarks/clearance.py``, each extrapolated linearly from N samples: its core-seconds per run, their
  ratio to the paper study's core-seconds per case measured in this same run (``paper_study_cpu_seconds`` / 1,800),
  the seconds on 2 cores here, the budget here (the budget x this machine's paper study over the reference's
  44.4 core-seconds: 22.2 s on 2 cores, ``docs/validation.md``), and the seconds on the reference machine
  (ratio x the reference's 0.0247 core-s per case).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import subprocess
import sys
import tempfile
import time

import wingstore  # noqa: F401, I001  (before NumPy: it chooses single-threaded BLAS, see its docstring)
import numpy as np
from numba import get_num_threads, set_num_threads

from wingstore.analysis import engine
from wingstore.analysis.flutter import flutter_speed
from wingstore.analysis.simulate import _groups, _problem, simulate, simulate_reference
from wingstore.config import Case, InitialCondition, Integrator, ModelConfig
from wingstore.model import build_model


def gemm_gflops(n: int = 2000, reps: int = 3) -> tuple[list[float], int]:
    """The machine's float64 GEMM rate on all cores, one value per repetition (BLAS threads raised to the core
    count for this call only: importing wingstore makes BLAS single-threaded for the kernel's sake)."""
    from threadpoolctl import threadpool_limits

    threads = os.cpu_count() or 1
    a = np.random.rand(n, n)
    b = np.random.rand(n, n)
    rates = []
    with threadpool_limits(limits=threads, user_api="blas"):
        a @ b
        for _ in range(reps):
            t = time.perf_counter()
            a @ b
            rates.append(2 * n**3 / (time.perf_counter() - t) / 1e9)
    return rates, threads


def march_timed(cases, config, duration, repeats=1, integrator=None):
    """Best time of marching ``cases`` (the engine only: problem set-up outside the timer), case-steps, flops."""
    integrator = integrator or Integrator()
    best, out = np.inf, None
    for _ in range(repeats):
        glist = _groups(cases, config, integrator)
        p, s, _ = _problem(tuple(cases), glist, integrator, duration, config)
        t = time.perf_counter()
        engine.march(p, s)
        dt = time.perf_counter() - t
        steps = int(np.minimum(s.step.max(), p.steps).sum())
        if dt < best:
            best, out = dt, (steps, engine.counted_flops(p, s, steps))
    return best, out[0], out[1]


def batch_cases(batch, span=0.68, U=25.0, tip_over_h=0.001, step=1e-4):
    """Cases at speed(s) ``U`` (a number: one linear system; a sequence: dealt round-robin), gaps and initial
    tip amplitudes varied."""
    speeds = np.atleast_1d(np.asarray(U, float))
    return [Case(store_span=span, speed=float(speeds[k % speeds.size]), gap_ratio=(k % 5) * 0.5,
                 ic=InitialCondition(tip_over_h=tip_over_h + step * k)) for k in range(batch)]


def _fit(x, y) -> float:
    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(x, y, 1)[0])


def _rate(t, steps, flops) -> dict:
    return {"ns_per_case_step": 1e9 * t / steps, "gflops": flops / t / 1e9}


def _table(rows, key):
    exponent = _fit([r[key] for r in rows], [r["ns_per_case_step"] for r in rows])
    return {"rows": rows, "cost_exponent": exponent}


def scaling(duration: float, repeats: int) -> dict:
    cfg = ModelConfig()
    out = {}
    rows = []
    for batch in (1, 10, 100, 1000, 10000):
        t, steps, flops = march_timed(batch_cases(batch), cfg, duration, repeats if batch < 10000 else 1)
        rows.append({"batch": batch, **_rate(t, steps, flops)})
    out["batch_one_system"] = _table(rows, "batch")
    rows = []
    total = 1000
    for groups in (1, 10, 100, 1000):
        speeds = np.linspace(20.0, 30.0, groups) if groups > 1 else 25.0
        t, steps, flops = march_timed(batch_cases(total, U=speeds), cfg, duration, repeats)
        rows.append({"groups": groups, "cases": total, **_rate(t, steps, flops)})
    out["groups_at_1000_cases"] = _table(rows, "groups")
    rows = []
    for nxy in (5, 10, 20):
        c = dataclasses.replace(cfg, plate=dataclasses.replace(cfg.plate, n_modes=nxy))
        t, steps, flops = march_timed(batch_cases(1000), c, duration, repeats)
        rows.append({"n_modes": nxy, **_rate(t, steps, flops)})
    out["plate_modes_batch1000"] = _table(rows, "n_modes")
    rows = []
    for km in (10, 15, 20):
        c = dataclasses.replace(cfg, lattice=dataclasses.replace(cfg.lattice, km=km))
        t, steps, flops = march_timed(batch_cases(1000), c, duration, repeats)
        rows.append({"km": km, **_rate(t, steps, flops)})
    out["lattice_km_batch1000"] = _table(rows, "km")
    return out


_COLD = """
import json, sys, time
t0 = time.perf_counter()
from numba.core import event
from wingstore.config import Case
from wingstore.analysis.simulate import simulate
t1 = time.perf_counter()
c1 = time.process_time()
with event.install_recorder("numba:compile") as rec:
    simulate([Case(store_span=0.29, speed=15.0)], duration=0.1)
t2 = time.perf_counter()
c2 = time.process_time()
depth, top, start = 0, {}, 0.0
own, stack = {}, []  # each compiled function's own seconds: its compilation less those it started on its way
for ts, ev in rec.buffer:  # the outermost compilations (each includes what it compiles on its way)
    if ev.is_start:
        depth += 1
        stack.append([ts, 0.0])
        if depth == 1:
            start = ts
    else:
        depth -= 1
        name = ev.data["dispatcher"].py_func.__qualname__
        began, inner = stack.pop()
        own[name] = own.get(name, 0.0) + ts - began - inner
        if stack:
            stack[-1][1] += ts - began
        if depth == 0:
            top[name] = top.get(name, 0.0) + ts - start
own = dict(sorted(own.items(), key=lambda kv: -kv[1]))
print(json.dumps({"import_seconds": t1 - t0, "first_simulate_seconds": t2 - t1, "first_simulate_cpu_seconds": c2 - c1,
                  "compile_seconds": top, "compile_seconds_own": own, "compiled_functions": len(own)}))
"""


def cold_start(fresh_model: bool = False) -> dict:
    """A 1-case simulate (0.29, 15 m/s, 0.1 s) in a new process with an empty numba cache (and, with
    ``fresh_model``, an empty model cache), start to end; with the child's own split: its imports, its first
    ``simulate``, and the seconds of each outermost numba compilation (numba's compile events)."""
    with tempfile.TemporaryDirectory() as d, tempfile.TemporaryDirectory() as m:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        if fresh_model:
            env["WINGSTORE_CACHE_DIR"] = m
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", _COLD], env=env, check=True, capture_output=True, text=True)
        return {"seconds": time.perf_counter() - t, **json.loads(r.stdout.splitlines()[-1])}


def paper_study(duration: float):
    cfg = ModelConfig()
    cases = []
    for s in (0.29, 0.42, 0.55, 0.68):
        uf = flutter_speed(build_model(cfg.with_store_span(s))).speed
        for ratio in np.linspace(0.5, 1.5, 30):
            for d in (0.0, 0.5, 1.0, 1.5, 2.0):
                for ic in (1, 2, 3):
                    cases.append(Case(store_span=s, speed=float(ratio * uf), gap_ratio=d,
                                      ic=InitialCondition.paper(ic)))
    it = Integrator(record_every=2)
    t = time.perf_counter()
    cpu = time.process_time()
    total_steps = total_flops = 0.0
    for s in (0.29, 0.42, 0.55, 0.68):  # one batch per store location keeps the records in memory
        glist = _groups([c for c in cases if c.store_span == s], cfg, it)
        p, st, _ = _problem(tuple(c for c in cases if c.store_span == s), glist, it, duration, cfg)
        engine.march(p, st)
        steps = int(np.minimum(st.step.max(), p.steps).sum())
        total_steps += steps
        total_flops += engine.counted_flops(p, st, steps)
    return time.perf_counter() - t, len(cases), total_steps, total_flops, time.process_time() - cpu


def stage_split(cases, config, duration) -> dict:
    """Fractions of the kernel's cycles per stage (``engine.STAGES``) for ``cases``, on one thread."""
    integrator = Integrator()
    glist = _groups(cases, config, integrator)
    p, s, _ = _problem(tuple(cases), glist, integrator, duration, config)
    p = p._replace(profile=True)
    threads = get_num_threads()
    set_num_threads(1)
    try:
        engine.march(p, s)
    finally:
        set_num_threads(threads)
    steps = int(np.minimum(s.step.max(), p.steps).sum())
    out = {k: float(v) for k, v in zip(engine.STAGES, s.cycles / s.cycles.sum())}
    out["force_evaluations_per_case_step"] = float(s.work[:, 0].sum() / steps)
    out["newton_matrices_per_case_step"] = float(s.work[:, 1].sum() / steps)
    return out


def large_deflection_cost(duration: float, repeats: int) -> dict:
    """ns per case-step of the converged von Kármán and the large-deflection plates on the same large-amplitude cases."""
    cases = batch_cases(200, U=30.0, tip_over_h=20.0, step=0.01)
    out = {}
    for _ in range(max(repeats, 3)):  # interleaved, best of each: the two see the same machine
        for name in ("converged", "large-deflection"):
            t, steps, flops = march_timed(cases, ModelConfig.preset(name), duration)
            row = _rate(t, steps, flops)
            if name not in out or row["ns_per_case_step"] < out[name]["ns_per_case_step"]:
                out[name] = row
    out["ratio"] = out["large-deflection"]["ns_per_case_step"] / out["converged"]["ns_per_case_step"]
    return out


def branch_and_basin() -> dict:
    """Seconds of one 100-point branch at H = 15 (with and without stability) and of a 64 x 64 basin map."""
    from wingstore.analysis.basins import basin_map
    from wingstore.analysis.branches import continue_branch, onset, trace_branches, wing_problem

    cfg = ModelConfig.preset("converged")
    problem = wing_problem(build_model(cfg.with_store_span(0.68)), 0.0)
    start = onset(problem, "engaged")
    kw = {"max_points": 100, "max_amplitude_over_h": 1e9}
    t = time.perf_counter()
    branch = continue_branch(problem, start, 15, (18.0, 60.0), **kw)
    res = {"branch_points": len(branch.points), "branch_100_points_h15_seconds": time.perf_counter() - t}
    t = time.perf_counter()
    trace_branches(problem, (18.0, 60.0), 15, stability=True, **kw)
    res["branch_100_points_h15_with_stability_seconds"] = time.perf_counter() - t
    t = time.perf_counter()
    basin_map(cfg, store_span=0.68, speed=26.0, gap_ratio=0.5, grid=64, duration=10.0)
    res["basin_map_64x64_seconds"] = time.perf_counter() - t
    return res


#: the paper study on the reference machine: 22.2 s on its 2 cores (docs/validation.md), both busy
PAPER_STUDY_REFERENCE_CORE_S_PER_CASE = 2 * 22.2 / 1800
#: (name, runs, seconds on 2 cores) of the clearance budgets
CLEARANCE_BUDGETS = (("10,000 samples at one speed", 10_000, 180.0), ("10 speeds x 4,096 samples", 40_960, 600.0))


def clearance_budgets(samples: int, paper_core_s_per_case: float) -> list[dict]:
    """The clearance studies of ``benchmarks/clearance.py`` at ``samples`` samples each, with their budgets as
    seconds here, as a ratio to the paper study's cost per case (``paper_core_s_per_case``, this run) and as
    seconds on the reference machine."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("clearance_benchmark", os.path.join(os.path.dirname(
        os.path.abspath(__file__)), "clearance.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    speed = PAPER_STUDY_REFERENCE_CORE_S_PER_CASE / paper_core_s_per_case  # this machine's speed, reference = 1
    rows = mod.measure(samples)
    for row in rows:
        ratio = row["core_s_per_run"] / paper_core_s_per_case
        row["ratio_to_paper_study"] = ratio
        row["budgets"] = []
        for name, runs, budget in CLEARANCE_BUDGETS:
            ref = runs * ratio * PAPER_STUDY_REFERENCE_CORE_S_PER_CASE / 2
            row["budgets"].append({"name": name, "budget_s": budget, "budget_here_s": budget / speed,
                                   "seconds_here": runs * row["core_s_per_run"] / 2, "seconds_reference": ref,
                                   "met": ref <= budget})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps-duration", type=float, default=0.5, help="simulated seconds per throughput case")
    ap.add_argument("--paper-duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3, help="repetitions of each throughput and GEMM measurement; the "
                                                           "best is reported")
    ap.add_argument("--no-scaling", action="store_true", help="skip the scaling tables")
    ap.add_argument("--no-studies", action="store_true", help="skip the large-deflection, branch and basin timings")
    ap.add_argument("--clearance", type=int, default=0, metavar="N",
                    help="also the clearance budgets, from N samples per study (0: skipped)")
    args = ap.parse_args()
    logging.getLogger("skfem").setLevel(logging.WARNING)
    cfg = ModelConfig()
    simulate([Case(store_span=0.68, speed=25.0)], duration=0.05)  # compile / load the kernel, build the model
    res = {"model": cfg.model_name, "repeats": args.repeats}
    cold = cold_start()
    res["cold_start_seconds"] = cold.pop("seconds")
    res["cold_start_split"] = cold
    fresh = cold_start(fresh_model=True)
    res["cold_start_fresh_model_seconds"] = fresh.pop("seconds")
    gemm_runs, threads = gemm_gflops(reps=args.repeats)
    res |= {"gemm_gflops": max(gemm_runs), "gemm_gflops_runs": gemm_runs, "gemm_threads": threads}
    t, steps, flops = march_timed(batch_cases(1000), cfg, args.steps_duration, args.repeats)
    res["engine_case_steps_per_s_batch1000"] = steps / t
    res["engine_gflops"] = flops / t / 1e9
    res["engine_share_of_gemm"] = res["engine_gflops"] / res["gemm_gflops"]
    t0 = time.perf_counter()
    n_ref, ref_steps = 3, 0
    for _ in range(n_ref):
        case = Case(store_span=0.68, speed=25.0, gap_ratio=0.5, ic=InitialCondition.paper(1))
        ref_steps += len(simulate_reference(case, args.steps_duration)) - 1
    res["reference_case_steps_per_s"] = ref_steps / (time.perf_counter() - t0)
    res["stages_batch1000"] = stage_split(batch_cases(1000), cfg, args.steps_duration)
    res["speedup_vs_loop_batch1000"] = res["engine_case_steps_per_s_batch1000"] / res["reference_case_steps_per_s"]
    seconds, n, steps, flops, cpu = paper_study(args.paper_duration)
    res["paper_study_cpu_seconds"] = cpu  # the process's, all its threads (the march's numba threads)
    res |= {"paper_study_seconds": seconds, "paper_study_cases": n, "paper_study_duration_s": args.paper_duration,
            "paper_study_case_steps_per_s": steps / seconds, "paper_study_gflops": flops / seconds / 1e9}
    res["paper_study_gflops_over_batch1000_gflops"] = res["paper_study_gflops"] / res["engine_gflops"]
    res["paper_study_case_steps_over_batch1000"] = (res["paper_study_case_steps_per_s"]
                                                    / res["engine_case_steps_per_s_batch1000"])
    if not args.no_studies:
        ld = large_deflection_cost(args.steps_duration, args.repeats)
        res["large_deflection_cost_over_von_karman"] = ld.pop("ratio")
        res["large_amplitude_march"] = ld
        big = batch_cases(200, U=30.0, tip_over_h=20.0, step=0.01)
        res["stages_large_amplitude"] = {name: stage_split(big, ModelConfig.preset(name), args.steps_duration)
                                         for name in ("converged", "large-deflection")}
        res |= branch_and_basin()
    if not args.no_scaling:
        res["scaling"] = scaling(args.steps_duration, args.repeats)
    if args.clearance:
        res["clearance"] = clearance_budgets(args.clearance, res["paper_study_cpu_seconds"] / n
                                             * 10.0 / args.paper_duration)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    for k, v in res.items():
        if k.startswith("stages_"):
            rows = v.items() if k == "stages_large_amplitude" else [("paper", v)]
            for name, row in rows:
                print(f"{k + ', ' + name:45s} " + ", ".join(f"{a} {b:.3g}" for a, b in row.items()))
        elif k == "large_amplitude_march":
            for name, row in v.items():
                print(f"{'large amplitude, ' + name:45s} {row['ns_per_case_step']:.4g} ns/case-step, "
                      f"{row['gflops']:.3g} GFLOP/s")
        elif k == "scaling":
            for name, tab in v.items():
                print(f"\n{name}: cost per case-step ~ size^{tab['cost_exponent']:.2f}")
                for row in tab["rows"]:
                    print("   " + ", ".join(f"{a} {b:.4g}" if isinstance(b, float) else f"{a} {b}"
                                            for a, b in row.items()))
        elif k == "clearance":
            print("\nclearance budgets (extrapolated from the samples run; core-s per run over the paper study's "
                  "core-s per case in this run):")
            for row in v:
                print(f"   {row['study']} at {row['speed_m_s']:g} m/s, {row['samples']} samples (load "
                      f"{row['load_average']:.1f}): {row['core_s_per_run']:.4f} core-s/run = "
                      f"{row['ratio_to_paper_study']:.3f} x paper study")
                for b in row["budgets"]:
                    print(f"      {b['name']}: {b['seconds_here']:.0f} s here (budget here {b['budget_here_s']:.0f} s), "
                          f"{b['seconds_reference']:.0f} s on the reference machine (budget {b['budget_s']:.0f} s): "
                          f"{'met' if b['met'] else 'NOT met'}")
        elif k == "cold_start_split":
            print(f"{k:45s} imports {v['import_seconds']:.3g} s, first simulate {v['first_simulate_seconds']:.3g} s "
                  f"({v['first_simulate_cpu_seconds']:.3g} CPU-s), compiling "
                  + ", ".join(f"{a} {b:.3g} s" for a, b in v["compile_seconds"].items()))
            print(f"{'  compile seconds per function (own)':45s} {v['compiled_functions']} functions: "
                  + ", ".join(f"{a} {b:.2g}" for a, b in list(v["compile_seconds_own"].items())[:12]))
        elif isinstance(v, list):
            print(f"{k:45s} " + ", ".join(f"{x:.4g}" for x in v))
        else:
            print(f"{k:45s} {v:.4g}" if isinstance(v, float) else f"{k:45s} {v}")


if __name__ == "__main__":
    main()
