"""Clearance budget: N samples x 10 s records at one speed on local processes, extrapolated to the budgets.

    python benchmarks/clearance.py --samples 256 --workers 2 [--json]

Two studies at U = 26 m/s, y_s/c = 0.68, the paper's model with its plate nonlinearity on (so nothing is
homogeneous and every sample is its own run): ``gap`` — the gap uniform on [0, 2] and beta(0) uniform on
[0.2, 1] deg (the cases share one linear system); ``store`` — the same with the store spring and mass uncertain
as well (every sample its own linear system).  Prints the wall time, the runs per second and the time that
rate gives for 10,000 samples at one speed and for 10 speeds x 4,096 samples.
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
speeds = [26.0]
limits = {{ w_tip_rms_over_h = 1.0, beta_rms_deg = 2.0 }}
samples = {n}
sampler = "random"
duration = 10.0
allowable_gap = "off"
batch_size = {batch}
"""
STORE = ('"store.spring" = { dist = "uniform", low = 5500.0, high = 6500.0 }\n'
         '"store.mass_store" = { dist = "normal", mean = 0.0328, std = 0.001 }')


def main() -> None:
    from wingstore.clearance import loads_clearance, run_clearance

    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    batch = max(1, args.samples // (4 * max(args.workers, 1)))
    rows = []
    # warm: the model build and the compiled kernel (cached), not part of the rate
    run_clearance(loads_clearance(CASE.format(extra="", n=2, batch=2).replace("duration = 10.0", "duration = 1.0")),
                  tempfile.mkdtemp(), figures=False)
    for name, extra in (("gap", ""), ("store", STORE)):
        cs = loads_clearance(CASE.format(extra=extra, n=args.samples, batch=batch))
        with tempfile.TemporaryDirectory() as out:
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            res = run_clearance(cs, out, workers=args.workers, figures=False)
            wall = time.perf_counter() - t0
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        rate = args.samples / wall
        rows.append({"study": name, "samples": args.samples, "workers": args.workers, "wall_s": wall,
                     "worker_cpu_s": cpu, "runs_per_s": rate, "extrapolated_10000_s": 10000 / rate,
                     "extrapolated_10x4096_s": 40960 / rate, "load_average": os.getloadavg()[0],
                     "n_failed": res["n_diverged"]})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['study']}: {r['samples']} samples x 10 s on {r['workers']} workers: {r['wall_s']:.1f} s "
                  f"(worker CPU {r['worker_cpu_s']:.1f} s, load {r['load_average']:.1f}); {r['runs_per_s']:.1f} "
                  f"runs/s -> 10,000 samples {r['extrapolated_10000_s']:.0f} s, 10 x 4,096 "
                  f"{r['extrapolated_10x4096_s']:.0f} s")


if __name__ == "__main__":
    main()
