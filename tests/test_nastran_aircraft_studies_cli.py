"""The aircraft's freeplay studies from the command line (docs/nastran.md): ``wingstore freeplay-study aircraft.nc
harmonic-balance | sweep | basins | clearance --grids ... --out FILE.nc --json`` on the BAH wing's modal
file (the root torsion spring of tests/test_nastran_aircraft_studies.py): the Dataset written atomically and read
back equal to the library's, the JSON the same numbers, bad input refused in one line before any work."""

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from wingstore.cli import main
from wingstore.nastran.freeplay import spring_system
from wingstore.nastran.modal import import_nastran, read_modal, write_modal
from wingstore.nastran import studies

BAH = Path(__file__).parent / "data" / "nastran_bah" / "modes_f06"
K = 70e9 / 2.6 * 2.52e-3 / 2.286 * 0.5  # half the root bay's G J / L [N m/rad]
BASE = ["--grids", "2", "5", "1", "5", "--stiffness", repr(K), "--modes", "2,3,5", "--gap", "1e-3"]


@pytest.fixture(scope="module")
def bah_nc(tmp_path_factory):
    return write_modal(import_nastran(BAH / "BAH_Plane.bdf", BAH / "BAH_Plane.f06"),
                       tmp_path_factory.mktemp("bah") / "bah.nc")


def _run(capsys, argv):
    main(argv)
    return json.loads(capsys.readouterr().out)


def test_sweep_from_the_command_line_writes_its_dataset(bah_nc, tmp_path, capsys):
    """The sweep below the spring-free onset and in the LCO range (one model build: the ring lattice on both panels
    is most of it): the file written, its variables with units, and the JSON the file's numbers."""
    out = tmp_path / "sweep.nc"
    got = _run(capsys, ["freeplay-study", str(bah_nc), "sweep", *BASE, "--speed-range",
                        "150", "320", "--n-speeds", "2", "--duration", "6", "--x0", "3", "--out", str(out), "--json"])
    assert got["status"] == ["decaying", "periodic"] and got["out"] == str(out) and got["modes"] == 3
    with xr.open_dataset(out) as ds:
        assert ds["amplitude_over_gap"].attrs["units"] == "1" and ds["frequency_hz"].attrs["units"] == "Hz"
        assert ds.attrs["spring"] == "grids [2, 5, 1, 5]" and ds.attrs["source_deck"].endswith("BAH_Plane.bdf")
        assert got["amplitude_over_gap"] == ds["amplitude_over_gap"].values[:, 0, 0].tolist()
    assert not list(tmp_path.glob("*.tmp*"))


@pytest.mark.slow
def test_sweep_from_the_command_line_equals_the_library(bah_nc, tmp_path, capsys):
    """The command line only calls the library: its file equals ``studies.sweep`` on the same system bit for bit
    (two model builds, ~15 s)."""
    out = tmp_path / "sweep.nc"
    _run(capsys, ["freeplay-study", str(bah_nc), "sweep", *BASE, "--speed-range",
                  "150", "320", "--n-speeds", "2", "--duration", "6", "--x0", "3", "--out", str(out), "--json"])
    sysm = spring_system(read_modal(bah_nc), grids=(2, 5, 1, 5), stiffness=K, modes=[2, 3, 5])
    ref = studies.sweep(sysm, [150.0, 320.0], [1e-3], (3.0,), 6.0)
    with xr.open_dataset(out) as ds:
        assert np.array_equal(ds["amplitude_over_gap"].values, ref["amplitude_over_gap"].values, equal_nan=True)


@pytest.mark.slow
def test_harmonic_balance_and_basins_from_the_command_line(bah_nc, tmp_path, capsys):
    """The branch from the spring-free onset (263.8 m/s) at H = 3: every point's Floquet stability computed, the
    points in the range, and the one-attractor basin map of the library test at a coarse grid (two model builds
    and a branch, ~20 s: the library's tests are the fast ones)."""
    out = tmp_path / "hb.nc"
    got = _run(capsys, ["freeplay-study", str(bah_nc), "harmonic-balance", *BASE,
                        "--speed-range", "255", "285", "--harmonics", "3", "--out", str(out), "--json"])
    assert got["onset_inside_speed_m_s"] == pytest.approx(263.78, abs=0.05)
    br = got["branches"][0]
    assert br["start"] == "inside" and all(255 <= v <= 285 for v in br["speed_m_s"])
    assert all(s is True for s in br["stable"]) and max(br["spring_peak_over_gap"]) > 1.0  # past grazing
    with xr.open_dataset(out) as ds:
        assert "spring_rms_over_gap" in ds and "w_tip_rms_over_h" not in ds
    got = _run(capsys, ["freeplay-study", str(bah_nc), "basins", *BASE, "--speed", "320",
                        "--amplitude-max", "4", "--n-grid", "2", "--duration", "25", "--json"])
    assert got["attractor"] == [[-2, 0], [0, 0]] and len(got["attractor_amplitude_over_gap"]) == 1


@pytest.mark.parametrize("extra, message", [
    (["sweep", "--gap", "0", "--speed-range", "250", "320"], "gap: must be positive"),
    (["sweep"], "speed_range: sweep needs LO HI"),
    (["clearance", "--speed", "320"], "limit: clearance needs the LCO amplitude limit"),
    (["basins"], "speed: basins needs the airspeed"),
    (["basins", "--speed", "-3"], "speed: must be positive"),
    (["basins", "--speed", "320", "--modes", "2,x"], "modes: comma-separated integers"),
    (["basins", "--speed", "320", "--modes", "2,3,12"], "modes: distinct indices in [0, 9]"),
])
def test_bad_input_is_one_line_and_nothing_is_written(bah_nc, tmp_path, capsys, extra, message):
    out = tmp_path / "x.nc"
    with pytest.raises(SystemExit) as e:
        main(["freeplay-study", str(bah_nc), extra[0], *BASE, "--out", str(out), *extra[1:]])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.count("\n") == 0 and message in err, err
    assert not out.exists()
