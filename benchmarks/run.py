"""Throughput of the batched engine vs the per-case reference loop and the machine's GEMM rate.

    python benchmarks/run.py [--json] [--steps-duration 0.5] [--paper-duration 10]

All figures are measured in this one run on this machine.  ``paper_study_seconds`` marches the paper's whole
nonlinear study (4 store locations x 5 gaps x 30 speeds x 3 initial conditions) for ``--paper-duration`` seconds
of simulated time (10 s is the paper's; smaller values give a proportionally smaller job).
"""

from __future__ import annotations

import argparse
import json
import logging
import time

import numpy as np

from wingstore.analysis.flutter import flutter_speed
from wingstore.analysis.simulate import Case, InitialCondition, paper_ic, simulate, simulate_reference
from wingstore.config import ModelConfig
from wingstore.coupling import discrete_system
from wingstore.model import build_model


def gemm_gflops(n: int = 2000, reps: int = 3) -> float:
    a = np.random.rand(n, n)
    b = np.random.rand(n, n)
    a @ b
    t = time.perf_counter()
    for _ in range(reps):
        a @ b
    return 2 * n**3 * reps / (time.perf_counter() - t) / 1e9


def flops_per_case_step(model, corrections: int = 2) -> float:
    s = discrete_system(model, 20.0)
    n, nd = s.layout.size, s.layout.n_dof
    from wingstore.nonlinear import truncate_cubic

    r = truncate_cubic(model.wing.cubic).factor.shape[0]  # the rank the engine uses
    N = model.wing.n_modes
    cubic = 2 * N * N * r * 2 + 2 * N * N
    evals = corrections + 1
    return 2 * n * n + (evals + 1) * 2 * n * nd + evals * cubic


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps-duration", type=float, default=0.5, help="simulated seconds per throughput case")
    ap.add_argument("--paper-duration", type=float, default=10.0)
    args = ap.parse_args()
    logging.getLogger("skfem").setLevel(logging.WARNING)
    cfg = ModelConfig()
    model = build_model(cfg.with_store_span(0.68))
    _ = model.wing.cubic
    U = 25.0
    steps = int(np.ceil(args.steps_duration * U / model.wing.lattice.geometry.dx))
    fl = flops_per_case_step(model)
    gemm = gemm_gflops()
    res = {"gemm_gflops": gemm, "flops_per_case_step": fl, "steps": steps}
    for batch in (1, 100, 1000):
        cases = [Case(store_span=0.68, speed=U, gap_ratio=(k % 5) * 0.5, ic=InitialCondition(tip_over_h=0.001 + 1e-4 * k))
                 for k in range(batch)]
        t = time.perf_counter()
        simulate(cases, duration=args.steps_duration)
        dt = time.perf_counter() - t
        res[f"engine_case_steps_per_s_batch{batch}"] = batch * steps / dt
        res[f"engine_gflops_batch{batch}"] = batch * steps * fl / dt / 1e9
    t = time.perf_counter()
    n_ref = 3
    for k in range(n_ref):
        simulate_reference(Case(store_span=0.68, speed=U, gap_ratio=0.5, ic=paper_ic(1)), args.steps_duration)
    ref_rate = n_ref * steps / (time.perf_counter() - t)
    res["reference_case_steps_per_s"] = ref_rate
    res["speedup_vs_loop_batch1000"] = res["engine_case_steps_per_s_batch1000"] / ref_rate
    res["engine_gflops"] = res["engine_gflops_batch1000"]
    res["engine_share_of_gemm"] = res["engine_gflops"] / gemm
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
    res["paper_study_cases"] = len(cases)
    res["paper_study_duration_s"] = args.paper_duration
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")


if __name__ == "__main__":
    main()
