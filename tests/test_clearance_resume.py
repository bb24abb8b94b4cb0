"""A clearance killed with SIGKILL and started again loses and repeats no sample (the sweep machinery)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from wingstore.clearance import loads_clearance, run_clearance

# 8 samples of distinct store springs (no two runs alike) at one speed; batches of 2 -> 4 batches
CASE = """
[store]
span_fraction = 0.68
[integrator]
plate_nonlinearity = false
[uncertain]
"store.spring" = { dist = "uniform", low = 5000.0, high = 7000.0 }
"freeplay.gap_ratio" = { dist = "uniform", low = 0.2, high = 1.0 }
[clearance]
speeds = [22.0]
limits = { w_tip_rms_over_h = 0.05 }
samples = 8
sampler = "random"
duration = 3.0
beta0_deg = 0.5
batch_size = 2
allowable_gap = "off"
"""


def test_resumed_clearance_keeps_finished_batches(tmp_path):
    """Fast counterpart of the SIGKILL test: batches lost (deleted) or half-written (truncated) are recomputed,
    the others kept untouched, and the result is that of a run straight through."""
    cs = loads_clearance(CASE)
    out = tmp_path / "out"
    ref = run_clearance(cs, out, figures=False)
    batches = sorted((out / "batches").glob("batch-*.nc"))
    assert len(batches) == 4
    batches[1].unlink()
    batches[2].write_bytes(batches[2].read_bytes()[:200])
    kept = {p: p.stat().st_mtime_ns for p in (batches[0], batches[3])}
    (out / "clearance.nc").unlink()
    again = run_clearance(cs, out, figures=False)
    for p, m in kept.items():
        assert p.stat().st_mtime_ns == m
    assert batches[1].exists() and batches[2].stat().st_size > 200
    np.testing.assert_array_equal(again.dataset["w_tip_rms_over_h"].values, ref.dataset["w_tip_rms_over_h"].values)
    assert sorted(again.runs["case"].values.tolist()) == list(range(8))


@pytest.mark.slow
def test_killed_clearance_restarts_and_loses_nothing(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "wingstore.cli", "clearance", str(case), "--out", str(out), "--workers", "1",
           "--quiet", "--json"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 180
    while time.time() < deadline and not list((out / "batches").glob("batch-*.nc")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first = sorted((out / "batches").glob("batch-*.nc"))
    assert 1 <= len(first) < 4, f"the kill should land mid-run, found {first}"
    assert not (out / "clearance.nc").exists()
    mtimes = {p: p.stat().st_mtime_ns for p in first}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(list((out / "batches").glob("batch-*.nc"))) == 4
    for p, m in mtimes.items():  # finished batches were kept, not redone
        assert p.stat().st_mtime_ns == m
    with xr.open_dataset(out / "sweep.nc", engine="h5netcdf") as runs:
        assert sorted(runs["case"].values.tolist()) == list(range(8)), "every run exactly once"
    assert not list(out.rglob("*.part"))
    summary = json.loads(r.stdout)
    ref = run_clearance(loads_clearance(CASE), tmp_path / "ref", figures=False)  # straight through, in-process
    with xr.open_dataset(out / "clearance.nc", engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["w_tip_rms_over_h"].values, ref.dataset["w_tip_rms_over_h"].values)
        np.testing.assert_array_equal(ds["input_store.spring"].values, ref.dataset["input_store.spring"].values)
    assert summary["limits"] == ref["limits"]
