"""The Python API: one system object whose studies return results that save and plot themselves.

The numbers must equal the command line's (the CLI and the library are one code path); the README's
Python snippet and every gallery script run as written (the gallery at the sizes it states).
"""

import json
import math
import re
import runpy
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from conftest import run_cli  # noqa: E402
import xarray as xr  # noqa: E402

import wingstore as ws  # noqa: E402
from wingstore.io.results import missing_metadata  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def cli(*args):
    """``wingstore ARGS`` through the command line's entry point (in this process: ``conftest.run_cli``), its JSON."""
    r = run_cli(*args)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.fixture(scope="module")
def wing():
    return ws.WingStore.preset("paper", store_span=0.68)


def test_flutter_and_simulate_equal_the_cli(wing):
    f = wing.flutter()
    ref = cli("flutter", "--store-span", "0.68", "--json")
    # the same model bits (the model cache) and the same search: equal to round-off
    assert f.speed_m_s == pytest.approx(ref["flutter_speed_m_s"], rel=1e-9)
    assert f.frequency_hz == pytest.approx(ref["flutter_frequency_hz"], rel=1e-9)
    runs = wing.simulate(speed_ratio=[1.1, 1.22], gap_ratio=[0.0, 0.5], ic=1, duration=2.0)
    assert len(runs) == 4
    table = runs.metrics()
    row = table[(table.gap_ratio == 0.5) & (np.isclose(table.speed_ratio, 1.22))].iloc[0]
    ref = cli("simulate", "--store-span", "0.68", "--gap", "0.5", "--speed-ratio", "1.22", "--ic", "1",
              "--duration", "2.0", "--json")
    assert row["status"] == ref["status"]
    for key in ("w_tip_rms_over_h", "beta_rms_deg", "accel_rms_m_s2"):
        # one batch of four lanes against a batch of one: the engine's lanes are independent, so only the
        # summation order of the metrics differs
        assert row[key] == pytest.approx(ref[key], rel=1e-9), key
    assert row["frequency_hz"] == pytest.approx(ref["frequency_hz"], rel=1e-9)


def test_results_save_themselves_with_units_and_plot(wing, tmp_path):
    runs = wing.simulate(speed=[22.0, 30.0], gap_ratio=0.5, ic=2, duration=0.6)
    ds = runs.to_dataset()
    assert missing_metadata(ds) == []
    assert {"w_tip_rms_over_h", "frequency_hz", "classification", "validity", "speed_ratio"} <= set(ds.data_vars)
    path = runs.to_netcdf(tmp_path / "runs.nc")
    with xr.open_dataset(path) as back:
        np.testing.assert_array_equal(back["w_tip_over_h"].values, ds["w_tip_over_h"].values)
        assert back.attrs["model"] == "paper"
    json.dumps(runs.to_dict(), allow_nan=False)  # strict JSON
    ax = runs.plot()
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels and all("paper" in lb for lb in labels)  # every line names its model
    axes = wing.simulate(speed=30.0, duration=0.6).plot()
    assert len(axes) == 3
    assert repr(runs) == "Runs(paper, 2 cases, 0 diverged)"


def test_flutter_result_plots_vg_and_boundary(wing):
    f = wing.flutter()
    vg = f.to_dataset()
    assert missing_metadata(vg) == []
    # the V-g curves cross zero where the flutter search says
    sigma = vg["growth_rate"].values.max(axis=1)
    speeds = vg["speed"].values
    k = np.flatnonzero(np.diff(np.sign(sigma)) > 0)[0]
    assert speeds[k] <= f.speed_m_s <= speeds[k + 1]
    assert f.plot() is not None
    b = wing.flutter_boundary([0.29, None])
    assert b.speeds_m_s[0] == pytest.approx(wing.replace(store_span=0.29).flutter().speed_m_s)
    assert math.isnan(b.store_spans[1])
    assert missing_metadata(b.to_dataset()) == []


def test_modes_result_matches_cli(wing):
    m = wing.modes().to_dict()
    ref = cli("modes", "--store-span", "0.68", "--json")
    # equal to round-off: a process that rebuilds the wing instead of loading it from the model cache gets modes
    # that differ by ~1e-11 (the eigensolver's start vector)
    np.testing.assert_allclose(m["plate_frequencies_hz"], ref["plate_frequencies_hz"], rtol=1e-9)
    np.testing.assert_allclose(m["wing_store_frequencies_hz"], ref["wing_store_frequencies_hz"], rtol=1e-9)


@pytest.mark.parametrize("call,name", [
    (lambda: ws.WingStore.preset("nope"), "model"),
    (lambda: ws.WingStore.preset("paper", store_span="0.5"), "store_span"),
    (lambda: ws.WingStore.preset("paper", store_span=1.5), "span"),
    (lambda: ws.WingStore.preset("paper", gap_ratio=-1.0), "gap_ratio"),
    (lambda: ws.WingStore.preset("paper").replace(plate={"thickness": "1e-3"}), "thickness"),
    (lambda: ws.WingStore.preset("paper").replace(plate={"colour": 1}), "colour"),
    (lambda: ws.WingStore.preset("paper").replace(wing={"x": 1}), "wing"),
    (lambda: ws.WingStore.preset("paper").simulate(speed=20.0, speed_ratio=1.0), "speed"),
    (lambda: ws.WingStore.preset("paper").simulate(speed_ratio=-1.0), "speed_ratio"),
    (lambda: ws.WingStore.preset("paper").simulate(speed=500.0), "speed"),
    (lambda: ws.WingStore.preset("paper").flutter(speed_range=(30.0, 20.0)), "speed_range"),
    (lambda: ws.WingStore.preset("paper").branches(speed_range=(1.0,)), "speed_range"),
])
def test_bad_input_is_refused_naming_the_parameter(call, name):
    with pytest.raises(ws.ConfigError, match=name):
        call()


def test_replace_is_a_copy_and_validated():
    a = ws.WingStore.preset("converged", store_span=0.29)
    b = a.replace(gap_ratio=0.5, plate={"thickness": 1.2e-3})
    assert (a.gap_ratio, a.config.plate.thickness) == (0.0, 1.47e-3)
    assert (b.gap_ratio, b.config.plate.thickness, b.name) == (0.5, 1.2e-3, "converged")
    assert a.replace(store_span=None).store_span is None
    assert ws.WingStore.preset("paper") == ws.WingStore.preset("paper")  # frozen, compared by value


def test_public_names_have_docstrings():
    missing = []
    for name in ws.__all__:
        obj = getattr(ws, name)
        if not getattr(obj, "__doc__", None) and name != "__version__":
            missing.append(name)
        if isinstance(obj, type):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                func = getattr(member, "__func__", member)
                if isinstance(member, property) or callable(func):
                    if not (getattr(func, "__doc__", None) or "").strip():
                        missing.append(f"{name}.{attr}")
    assert missing == []


def _readme_snippet() -> str:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1, "the README has one Python snippet, run here as written"
    return blocks[0]


def test_readme_python_snippet_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(_readme_snippet(), "README.md", "exec"), {"__name__": "__main__"})
    with xr.open_dataset(tmp_path / "runs.nc") as ds:
        assert ds.sizes["case"] == 6


EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))


def test_gallery_has_the_studies():
    names = {p.stem for p in EXAMPLES}
    assert {"plot_flutter_boundary", "plot_lco_sweep", "plot_history", "plot_branches", "plot_basins",
            "plot_dask_sweep"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_gallery_example_runs(path, monkeypatch, tmp_path):
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(path), run_name="__main__")
    assert plt.get_fignums(), f"{path.name} draws nothing"
    plt.close("all")


def test_clearance_from_the_system_object_is_the_deterministic_run(tmp_path):
    """An empty [uncertain]: one run per speed, the system's own case — the same as its ``simulate``."""
    wing = ws.WingStore.preset("paper", store_span=0.68, gap_ratio=0.5, integrator={"plate_nonlinearity": False})
    res = wing.clearance(tmp_path / "out", clearance={"speeds": [22.0], "limits": {"beta_rms_deg": 0.1},
                                                      "samples": 16, "duration": 2.0})
    ref = wing.simulate(speed=22.0, ic=1, duration=2.0).metrics()
    assert res["deterministic"] and res["n_samples"] == 1
    assert res.dataset["beta_rms_deg"].values[0, 0] == ref["beta_rms_deg"][0]
    with pytest.raises(ws.ConfigError, match="uncertain"):
        wing.clearance(tmp_path / "bad", clearance={"speeds": [22.0]}, uncertain=[1])
