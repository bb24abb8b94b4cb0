"""Wall time of ``wingstore reproduce``: the quick run warm and on a fresh install, and (``--full``) the full run.

    python benchmarks/reproduce.py [--json] [--full] [--no-fresh]

- ``quick_fresh_seconds``: ``reproduce --quick`` in a new process with an empty numba cache and an empty model
  cache (what a first run after ``pip install .`` costs: the kernel compiled, every wing model built);
- ``quick_warm_seconds``: the same again, both caches warm;
- ``full_warm_seconds`` (``--full``): ``reproduce`` at the paper's resolution, caches warm;
- ``paper_study_seconds``: the paper's nonlinear study (``benchmarks/run.py``'s ``paper_study``: 1,800 cases x 10 s)
  in a new process, warm, measured in the same run (``--no-paper`` skips it), and each time above over it
  (``*_over_paper_study``): machines differ by 1.5x in speed, the ratios are the budget.

Each with the run's own stage timings (``summary.json``: linear, aerodynamics and static, the sweeps and histories
of each model, branches and transitions, the beta(0) thresholds, basins, figures).  One run each, and the machine's
load average at the start and the end of the run (``load_average``): on a shared machine compare ratios only.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_reproduce(out: Path, env: dict, quick: bool) -> dict:
    cmd = [sys.executable, "-m", "wingstore.cli", "reproduce", "--out", str(out)] + (["--quick"] if quick else [])
    t = time.perf_counter()
    subprocess.run(cmd, env={**os.environ, **env}, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t
    stages = json.loads((out / "summary.json").read_text())["timings"]
    return {"seconds": wall, "stages": stages}


PAPER_STUDY = """
import importlib.util, json, sys, time
spec = importlib.util.spec_from_file_location("bench_run", sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
mod.paper_study(0.05)  # the kernel compiled (or loaded) and the models built, outside the timing
print(json.dumps({"seconds": mod.paper_study(10.0)[0]}))
"""


def paper_study_seconds(env: dict) -> float:
    """The paper study of ``benchmarks/run.py`` in a new process with the caches ``env`` (its kernel compiled and
    its models built by a first short call, outside the timing)."""
    path = Path(__file__).with_name("run.py")
    out = subprocess.run([sys.executable, "-c", PAPER_STUDY, str(path)], env={**os.environ, **env}, check=True,
                         capture_output=True, text=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--full", action="store_true", help="also time the full run (several minutes)")
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-install run")
    ap.add_argument("--no-paper", action="store_true", help="skip the paper study (and the ratios)")
    ap.add_argument("--keep", metavar="DIR", help="write the runs' outputs into DIR (kept) instead of a temporary one")
    args = ap.parse_args()
    res = {"load_average": [os.getloadavg()[0]]}
    with tempfile.TemporaryDirectory() as d:
        d = Path(args.keep) if args.keep else Path(d)
        caches = {}  # with --no-fresh the caches of the environment, taken as warm
        if not args.no_fresh:
            caches = {"NUMBA_CACHE_DIR": str(d / "numba"), "WINGSTORE_CACHE_DIR": str(d / "models")}
            res["quick_fresh"] = timed_reproduce(d / "fresh", caches, quick=True)
        # the same caches again: warm (the fresh run filled them), whatever the environment's hold
        res["quick_warm"] = timed_reproduce(d / "warm", caches, quick=True)
        if args.full:
            res["full_warm"] = timed_reproduce(d / "full", caches, quick=False)
        if not args.no_paper:  # with the runs' caches, warm
            res["paper_study_seconds"] = paper = paper_study_seconds(caches)
            for name in ("quick_fresh", "quick_warm", "full_warm"):
                if name in res:
                    res[f"{name}_over_paper_study"] = res[name]["seconds"] / paper
    res["load_average"].append(os.getloadavg()[0])
    if args.json:
        print(json.dumps(res, indent=2))
        return
    for name, r in res.items():
        if isinstance(r, dict):
            print(f"{name + '_seconds':24s} {r['seconds']:.1f}")
            print("    " + ", ".join(f"{k} {v:.1f}" for k, v in r["stages"].items()))
        else:
            print(f"{name:24s} {r}")


if __name__ == "__main__":
    main()
