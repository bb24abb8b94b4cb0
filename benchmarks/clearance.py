"""Clearance budget: N samples x 10 s records at one speed on local processes, extrapolated to the budgets.

    python benchmarks/clearance.py --samples 128 [--workers 0] [--json]

Studies at y_s/c = 0.68, the paper's model with its plate nonlinearity on (so nothing is homogeneous and every
sample is its own run), 10 s records: ``gap`` — the gap uniform on [0, 2] and beta(0) uniform on [0.2, 1] deg
(the cases share one linear system), at 22 m/s (below flutter) and 26 m/s (above); ``store`` — the same at
26 m/s with the store spring and mass uncertain as well (every sample its own linear system).  Prints the wall
time, the CPU time of the process (all its threads: with ``--workers 0`` the march uses the cores through numba
threads), the core-seconds per run, and what that gives for 10,000 samples at one speed and for 10 speeds x
4,096 samples on 2 cores — the figure to read on a shared machine, where the wall time carries the others' load.

``store`` draws the store spring on [5,500, 6,500] N/m, 150-180 times the paper's 35.77 N/m (a store pitch
frequency near 190 Hz instead of 15 Hz, five steps a period at 26 m/s): a stiff freeplay contact, which the step
resolves with about 4.4 force evaluations per case-step against 2.8 for the paper's spring (1.5 times the march,
whatever the linear systems).  ``store_paper_spring`` is the same study with the spring uniform within 10 % of the
paper's: every sample still its own linear system, at the paper's stiffness.  ``measure`` is what
``benchmarks/run.py --clearance N`` calls.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time

CASE = """
[store]
span_fraction = 0.68
[uncertain]
"freeplay.gap_ratio" = {{ dist = "uniform", low = 0.0, high = 2.0 }}
"initial.beta0_deg" = {{ dist = "uniform", low = 0.2, high = 1.0 }}
{extra}
[clearance]
speeds = [{speed}]
limits = {{ w_tip_rms_over_h = 1.0, beta_rms_deg = 2.0 }}
samples = {n}
sampler = "random"
duration = 10.0
allowable_gap = "off"
batch_size = {batch}
"""
STORE = ('"store.spring" = { dist = "uniform", low = 5500.0, high = 6500.0 }\n'
         '"store.mass_store" = { dist = "normal", mean = 0.0328, std = 0.001 }')
STORE_PAPER_SPRING = ('"store.spring" = { dist = "uniform", low = 32.2, high = 39.35 }\n'
                      '"store.mass_store" = { dist = "normal", mean = 0.0328, std = 0.001 }')
#: (name, extra [uncertain] lines, speed [m/s])
STUDIES = (("gap", "", 22.0), ("gap", "", 26.0), ("store", STORE, 26.0), ("store_paper_spring", STORE_PAPER_SPRING, 26.0))


def measure(samples: int, workers: int = 0, studies=STUDIES) -> list[dict]:
    """Run each study of ``studies`` with ``samples`` samples; one dict per study: wall and CPU seconds (the
    process and its children), core-seconds per run and the extrapolations to the budgets on 2 cores."""
    from wingstore.clearance import loads_clearance, run_clearance

    batch = 256 if workers == 0 else max(1, samples // (4 * workers))
    rows = []
    # warm: the model build and the compiled kernel (cached), not part of the rate
    run_clearance(loads_clearance(CASE.format(extra="", n=2, batch=2, speed=22.0).replace("duration = 10.0",
                                                                                          "duration = 1.0")),
                  tempfile.mkdtemp(), figures=False)
    for name, extra, speed in studies:
        cs = loads_clearance(CASE.format(extra=extra, n=samples, batch=batch, speed=speed))
        with tempfile.TemporaryDirectory() as out:
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            p0 = time.process_time()
            t0 = time.perf_counter()
            res = run_clearance(cs, out, workers=workers, figures=False)
            wall = time.perf_counter() - t0
            cpu = time.process_time() - p0
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu += (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        per_run = cpu / samples
        rows.append({"study": name, "speed_m_s": speed, "samples": samples, "workers": workers,
                     "wall_s": wall, "cpu_s": cpu, "core_s_per_run": per_run,
                     "extrapolated_10000_on_2_cores_s": 10000 * per_run / 2,
                     "extrapolated_10x4096_on_2_cores_s": 40960 * per_run / 2, "load_average": os.getloadavg()[0],
                     "n_failed": res["n_diverged"]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=128)
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = measure(args.samples, args.workers)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['study']} at {r['speed_m_s']:g} m/s: {r['samples']} samples x 10 s: wall {r['wall_s']:.1f} s, "
                  f"CPU {r['cpu_s']:.1f} s (load {r['load_average']:.1f}); {r['core_s_per_run']:.4f} core-s/run -> "
                  f"10,000 samples {r['extrapolated_10000_on_2_cores_s']:.0f} s, 10 x 4,096 "
                  f"{r['extrapolated_10x4096_on_2_cores_s']:.0f} s on 2 cores")


if __name__ == "__main__":
    main()
