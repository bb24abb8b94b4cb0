"""Command-line interface: JSON outputs, one-line errors, NetCDF round trip."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import run_cli as run  # in this process: the entry point, its status and streams


def run_process(*args):
    return subprocess.run([sys.executable, "-m", "wingstore.cli", *args], capture_output=True, text=True, timeout=300)


def test_modes_json():
    """``python -m wingstore.cli`` in a process of its own (the other tests here call the same entry point in
    this process)."""
    r = run_process("modes", "--store-span", "0.29", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["plate_frequencies_hz"]) >= 10 and len(out["wing_store_frequencies_hz"]) >= 4
    assert abs(out["store_pitch_frequency_hz"] - 14.85) < 0.01


@pytest.mark.parametrize("args,name", [
    (("modes", "--thickness", "-1"), "thickness"),
    (("modes", "--store-span", "1.2"), "span"),
    (("modes", "--n-modes", "0"), "n_modes"),
    (("modes", "--clamp-length", "0.5"), "clamp_length"),
    (("aero", "--km", "1"), "km"),
    (("aero", "--alpha", "1.5"), "alpha"),
    (("aero", "--wake-rows", "-3"), "wake_rows"),
    (("aero", "--rom-modes", "1000"), "n_modes"),
    # a valid lattice, but the ROM corrections need A + B regular (a coarse one: the refusal is α's, and the same
    # coarse lattice with α = 0.99 is accepted)
    (("aero", "--alpha", "1", "--km", "6", "--wake-rows", "10"), "alpha"),
])
def test_bad_input_one_line(args, name):
    r = run(*args)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln]
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in r.stderr


def test_flutter_list_and_simulate_save(tmp_path):
    r = run("flutter", "--store-span", "0.68,none", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert isinstance(out, list) and out[0]["store_span"] == 0.68 and out[1]["store_span"] is None
    nc = tmp_path / "run.nc"
    r = run("simulate", "--store-span", "0.29", "--gap", "0.5", "--speed", "15", "--duration", "2", "--json",
            "--quiet", "--save", str(nc))
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    for key in ("status", "flutter_speed_m_s", "speed_m_s", "w_tip_rms_over_h", "beta_rms_deg", "beta_mean_deg",
                "frequency_hz", "lco_frequency_hz"):
        assert key in res
    assert res["lco_frequency_hz"] == res["frequency_hz"]  # the deprecated key kept beside the new one
    import xarray as xr

    ds = xr.open_dataset(nc)
    for v in ds.data_vars:
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs
    assert np.isfinite(ds.w_tip_over_h.values).any()


def test_case_file_sets_the_model_and_its_store_span(tmp_path):
    """--case: the case file's store location is the default; --store-span still overrides it."""
    case = tmp_path / "c.toml"
    case.write_text("[store]\nspan_fraction = 0.68\n")
    a = json.loads(run("flutter", "--case", str(case), "--json").stdout)
    b = json.loads(run("flutter", "--case", str(case), "--store-span", "0.29", "--json").stdout)
    assert a["store_span"] == 0.68 and abs(a["flutter_speed_m_s"] - 25.66) < 0.05 and a["model"] == "paper"
    assert b["store_span"] == 0.29 and abs(b["flutter_speed_m_s"] - 18.33) < 0.05
    c = json.loads(run("flutter", "--case", str(case), "--model", "converged", "--json").stdout)
    assert c["model"] == "converged" and abs(c["flutter_speed_m_s"] - 25.65) < 0.05
