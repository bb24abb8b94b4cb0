"""Sweeps through executors: restart after SIGKILL, and a Dask cluster on loopback."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from wingstore.casefile import loads_study
from wingstore.sweep import expand_cases, run_sweep

from conftest import run_cli
from dask_cluster import dask_cluster

# one store location, 2 gaps x 4 speeds x 1 I.C. = 8 cases; batches of 2 -> 4 batches
CASE = """
[sweep]
store_spans = [0.68]
gap_ratios = [0.0, 0.5]
speeds = [15.0, 22.0, 28.0, 31.0]
initial_conditions = [1]
duration = {duration}
batch_size = 2
"""


def _cli(*args, **kw):
    return [sys.executable, "-m", "wingstore.cli", *args]


def _case(tmp_path, duration=2.0) -> Path:
    p = tmp_path / "case.toml"
    p.write_text(CASE.format(duration=duration))
    return p


def _check_complete(out: Path, n: int):
    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf")
    cases = ds["case"].values
    assert sorted(cases.tolist()) == list(range(n)), "every case exactly once"
    assert not list((out / "batches").glob("*.part")) and not list(out.glob("*.part"))
    return ds


def test_cases_expand_in_speed_order(tmp_path):
    study = loads_study(CASE.format(duration=2.0))
    rows = expand_cases(study, uf={0.68: 25.0})
    assert len(rows) == 8 and [r["case"] for r in rows] == list(range(8))
    assert [r["speed"] for r in rows] == sorted(r["speed"] for r in rows)
    assert rows[0]["speed_ratio"] == pytest.approx(15.0 / 25.0)


def test_killed_sweep_restarts_and_loses_nothing(tmp_path):
    """SIGKILL the sweep (parent and workers) after its first batch lands; the rerun (the command in this process,
    its batches here too: which process marches a batch is not what a restart reads) finishes the rest."""
    case = _case(tmp_path, duration=3.0)
    out = tmp_path / "out"
    proc = subprocess.Popen(_cli("sweep", str(case), "--out", str(out), "--workers", "1", "--quiet"),
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "batches").glob("batch-*.nc")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first = sorted(p.name for p in (out / "batches").glob("batch-*.nc"))
    assert 1 <= len(first) < 4, f"the kill should land mid-sweep, found {first}"
    assert not (out / "sweep.nc").exists()
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "batches").glob("batch-*.nc")}
    r = run_cli("sweep", str(case), "--out", str(out), "--workers", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    assert len(list((out / "batches").glob("batch-*.nc"))) == 4
    for p, m in mtimes.items():  # finished batches were skipped, not redone
        assert p.stat().st_mtime_ns == m
    ds = _check_complete(out, 8)
    # the restarted sweep equals one run straight through in this process
    ref = run_sweep(loads_study(case.read_text()), tmp_path / "ref")
    np.testing.assert_allclose(ds["w_tip_rms_over_h"].values, ref["w_tip_rms_over_h"].values, rtol=1e-12)


def test_dask_scheduler_gives_the_local_results(tmp_path):
    """``sweep --scheduler ADDRESS`` (the command in this process, the cases in the cluster's worker process) gives
    the local results."""
    pytest.importorskip("distributed")
    case = _case(tmp_path, duration=2.0)
    with dask_cluster() as addr:
        r = run_cli("sweep", str(case), "--out", str(tmp_path / "dask"), "--scheduler", addr, "--quiet")
        assert r.returncode == 0, r.stderr
    remote = _check_complete(tmp_path / "dask", 8)
    local = run_sweep(loads_study(case.read_text()), tmp_path / "local")
    for name in ("w_tip_rms_over_h", "beta_rms_deg", "frequency_hz"):
        np.testing.assert_allclose(remote[name].values, local[name].values, rtol=1e-12, atol=0)
    assert (remote["classification"].values == local["classification"].values).all()
