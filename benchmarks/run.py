"""Throughput of the batched engine vs the per-case reference loop and the machine's GEMM rate.

    python benchmarks/run.py [--json] [--steps-duration 0.5] [--paper-duration 10] [--repeats 3]

All figures are measured in this one run on this machine; each throughput and the GEMM rate is the best of
``--repeats`` repetitions (timeit's convention: the machine is shared and slower runs are interference), and
``engine_share_of_gemm_median`` gives the same ratio from the medians.  Engines: ``numba`` (the default: compiled per-case
loops, cases in parallel) and ``numpy`` (batched arrays); the reference is ``simulate_reference``, a plain per-case
NumPy loop.  ``engine_gflops`` counts the kernel's actual work from its own counters (``kernel_flops``).  ``paper_study_seconds`` marches the paper's whole
nonlinear study (4 store locations x 5 gaps x 30 speeds x 3 initial conditions) for ``--paper-duration`` seconds
of simulated time (10 s is the paper's; smaller values give a proportionally smaller job).
"""

from __future__ import annotations

import argparse
import json
import os
import logging
import time

import wingstore  # noqa: F401, I001  (before NumPy: it chooses single-threaded BLAS, see its docstring)
import numpy as np

from wingstore.analysis.flutter import flutter_speed
from wingstore.analysis.simulate import Case, InitialCondition, paper_ic, simulate, simulate_reference
from wingstore.config import ModelConfig
from wingstore.coupling import discrete_system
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


def kernel_flops(model, hist) -> float:
    """Floating-point operations the numba kernel did for ``hist``, from its own counters.

    Per step: Φx (2n²) and the update with Γf (2 n nd); per force evaluation the midpoint
    (2 nd²), the von Kármán force (R (2N² + 4N)) and the spring (4 nd); per Jacobian
    R (6N² + 2N) and the Newton matrix and solve (2 nd³ + 2/3 nd³ + 2 nd²).
    """
    from wingstore.nonlinear import truncate_cubic

    s = discrete_system(model, 20.0)
    n, nd = s.layout.size, s.layout.n_dof
    R = truncate_cubic(model.wing.cubic, 1e-4).factor.shape[0]
    N = model.wing.n_modes
    steps = sum(len(t) - 1 for t in hist.time) * hist.record_every
    evals, jacs = hist.work.sum(axis=0)
    return (steps * (2 * n * n + 2 * n * nd) + evals * (2 * nd * nd + R * (2 * N * N + 4 * N) + 4 * nd)
            + jacs * (R * (6 * N * N + 2 * N) + 2 * nd**3 + 2 * nd**3 / 3 + 2 * nd * nd))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps-duration", type=float, default=0.5, help="simulated seconds per throughput case")
    ap.add_argument("--paper-duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3,
                    help="repetitions of each throughput and GEMM measurement; the best is reported (the median "
                         "share too)")
    args = ap.parse_args()
    logging.getLogger("skfem").setLevel(logging.WARNING)
    cfg = ModelConfig()
    model = build_model(cfg.with_store_span(0.68))
    _ = model.wing.cubic
    U = 25.0
    steps = int(np.ceil(args.steps_duration * U / model.wing.lattice.geometry.dx))
    simulate([Case(store_span=0.68, speed=U)], duration=0.05)  # compile / load the numba kernel
    gemm_runs, threads = gemm_gflops(reps=args.repeats)
    gemm = max(gemm_runs)
    res = {"gemm_gflops": gemm, "gemm_gflops_runs": gemm_runs, "gemm_threads": threads, "steps": steps,
           "repeats": args.repeats}

    def batch_cases(batch):  # one speed (one linear system), gaps and initial amplitudes varied
        return [Case(store_span=0.68, speed=U, gap_ratio=(k % 5) * 0.5, ic=InitialCondition(tip_over_h=0.001 + 1e-4 * k))
                for k in range(batch)]

    for engine in ("numba", "numpy"):
        for batch in (1, 100, 1000):
            cases = batch_cases(batch)
            times = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                hist = simulate(cases, duration=args.steps_duration, engine=engine)
                times.append(time.perf_counter() - t)
            dt = min(times)
            res[f"{engine}_case_steps_per_s_batch{batch}"] = batch * steps / dt
            if engine == "numba":
                flops = kernel_flops(model, hist)
                res[f"engine_gflops_batch{batch}"] = flops / dt / 1e9
                if batch == 1000:
                    res["engine_gflops_batch1000_runs"] = [flops / t / 1e9 for t in times]
    t = time.perf_counter()
    n_ref = 3
    for k in range(n_ref):
        simulate_reference(Case(store_span=0.68, speed=U, gap_ratio=0.5, ic=paper_ic(1)), args.steps_duration)
    ref_rate = n_ref * steps / (time.perf_counter() - t)
    res["reference_case_steps_per_s"] = ref_rate
    res["engine_case_steps_per_s_batch1000"] = res["numba_case_steps_per_s_batch1000"]
    res["speedup_vs_loop_batch1000"] = res["numba_case_steps_per_s_batch1000"] / ref_rate
    res["numpy_speedup_vs_loop_batch1000"] = res["numpy_case_steps_per_s_batch1000"] / ref_rate
    res["engine_gflops"] = res["engine_gflops_batch1000"]
    res["engine_share_of_gemm"] = res["engine_gflops"] / gemm
    # the same ratio from the medians of the repetitions (this machine is shared; runs vary by ~±15 %)
    res["engine_share_of_gemm_median"] = float(np.median(res["engine_gflops_batch1000_runs"]) / np.median(gemm_runs))
    # the paper's study
    spans = (0.29, 0.42, 0.55, 0.68)
    cases = []
    for s in spans:
        uf = flutter_speed(build_model(cfg.with_store_span(s))).speed
        for ratio in np.linspace(0.5, 1.5, 30):
            for d in (0.0, 0.5, 1.0, 1.5, 2.0):
                for ic in (1, 2, 3):
                    cases.append(Case(store_span=s, speed=float(ratio * uf), gap_ratio=d, ic=paper_ic(ic)))
    t = time.perf_counter()
    for s in spans:  # one batch per store location keeps the records in memory
        simulate([c for c in cases if c.store_span == s], duration=args.paper_duration, record_every=2)
    res["paper_study_seconds"] = time.perf_counter() - t
    res["paper_study_case_steps_per_s"] = sum(
        np.ceil(args.paper_duration * c.speed / model.wing.lattice.geometry.dx) for c in cases) / res["paper_study_seconds"]
    res["paper_study_cases"] = len(cases)
    res["paper_study_duration_s"] = args.paper_duration
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            if isinstance(v, list):
                v = ", ".join(f"{x:.4g}" for x in v)
            print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")


if __name__ == "__main__":
    main()
