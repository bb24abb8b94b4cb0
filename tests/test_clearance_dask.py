"""A clearance on a real Dask cluster (scheduler and worker processes reached by address) gives the local result:
the samples run through the same batch machinery as sweeps, so scale-out changes where they run, not what they
give (docs/model.md, freeplay clearance)."""

import json

import numpy as np
import pytest

from wingstore.clearance import loads_clearance, run_clearance

from conftest import run_cli
from dask_cluster import dask_cluster

CASE = """
[store]
span_fraction = 0.68
[integrator]
plate_nonlinearity = false
[uncertain]
"freeplay.gap_ratio" = { dist = "uniform", low = 0.2, high = 2.0 }
"store.spring" = { dist = "uniform", low = 5500.0, high = 6500.0 }
[clearance]
speeds = [24.0]
limits = { w_tip_rms_over_h = 0.05, beta_rms_deg = 2.0 }
samples = 8
sampler = "random"
seed = 4
duration = 1.0
allowable_gap = "off"
batch_size = 3
"""


def test_clearance_on_a_dask_cluster_gives_the_local_result(tmp_path):
    pytest.importorskip("distributed")
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    with dask_cluster() as addr:  # the command in this process (run_cli), the samples in the cluster's worker
        r = run_cli("clearance", case, "--out", tmp_path / "dask", "--scheduler", addr, "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    remote = json.loads(r.stdout)
    local = run_clearance(loads_clearance(CASE), tmp_path / "local", figures=False)
    assert remote["n_samples"] == local["n_samples"] == 8
    # the batches are the same cases marched by the same compiled step, only elsewhere: equal bit for bit
    for key in ("p_lco",):
        assert remote[key] == local[key]
    for name in ("w_tip_rms_over_h", "beta_rms_deg"):
        assert remote["limits"][name] == json.loads(json.dumps(local["limits"][name]))
    import xarray as xr

    with xr.open_dataset(tmp_path / "dask" / "clearance.nc") as ds:
        for name in ds.data_vars:
            if np.issubdtype(ds[name].dtype, np.number):
                np.testing.assert_array_equal(ds[name].values, local.dataset[name].values, err_msg=name)
