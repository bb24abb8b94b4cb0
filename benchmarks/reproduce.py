"""Wall time of ``wingstore reproduce``: the quick run warm and on a fresh install, and (``--full``) the full run.

    python benchmarks/reproduce.py [--json] [--full] [--no-fresh]

- ``quick_fresh_seconds``: ``reproduce --quick`` in a new process with an empty numba cache and an empty model
  cache (what a first run after ``pip install .`` costs: the kernel compiled, every wing model built);
- ``quick_warm_seconds``: the same again, both caches warm;
- ``full_warm_seconds`` (``--full``): ``reproduce`` at the paper's resolution, caches warm.

Each with the run's own stage timings (``summary.json``: linear, aerodynamics and static, the sweeps and histories
of each model, branches, basins, figures).  One run each: the stages are long enough that the machine's noise is a
few per cent of them, and the point is the budget, not a ratio.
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--full", action="store_true", help="also time the full run (several minutes)")
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-install run")
    args = ap.parse_args()
    res = {}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        if not args.no_fresh:
            fresh = {"NUMBA_CACHE_DIR": str(d / "numba"), "WINGSTORE_CACHE_DIR": str(d / "models")}
            res["quick_fresh"] = timed_reproduce(d / "fresh", fresh, quick=True)
        res["quick_warm"] = timed_reproduce(d / "warm", {}, quick=True)
        if args.full:
            res["full_warm"] = timed_reproduce(d / "full", {}, quick=False)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    for name, r in res.items():
        print(f"{name + '_seconds':24s} {r['seconds']:.1f}")
        print("    " + ", ".join(f"{k} {v:.1f}" for k, v in r["stages"].items()))


if __name__ == "__main__":
    main()
