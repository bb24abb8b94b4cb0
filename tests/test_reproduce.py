"""``wingstore reproduce`` end to end on a tiny grid: data, figures, report.html in a headless browser."""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
import xarray as xr

from wingstore.config import Sweep
from wingstore.io.results import missing_metadata
from wingstore.reproduce import PAPER, Plan, reproduce

TINY = Plan(spans_linear=4, sweep=Sweep(speed_ratios=(0.5, 0.9, 1.1, 1.3), gap_ratios=(0.0, 0.5, 1.0), duration=1.0,
                                         batch_size=500),
            history_duration=1.0, beta0_points=4, beta0_duration=1.0, vg_speeds=8)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    summary = reproduce(out, progress=False, resolution=TINY)
    return out, summary


def test_outputs_present(report):
    out, summary = report
    assert (out / "report.html").exists()
    for name in summary["data"]:
        assert (out / name).exists(), name
    pngs = sorted((out / "figures").glob("fig*.png"))
    assert (out / "figures" / "aero_rom_accuracy.png").exists()
    # Figs. 3, 4, 5-10 (4 amplitude + 6 history), 11-16, 17, 18-21
    numbers = {int(re.match(r"fig(\d+)_", p.name).group(1)) for p in pngs}
    assert numbers == {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21}
    assert len(list((out / "figures").glob("fig*.pdf"))) == len(pngs)


def test_every_netcdf_variable_has_units_and_long_name_and_round_trips(report):
    """Plain ``xarray.open_dataset`` reads each file; every variable and coordinate is described."""
    out, summary = report
    for name in summary["data"]:
        ds = xr.open_dataset(out / name)
        assert missing_metadata(ds) == [], name
        assert "wingstore_version" in ds.attrs and "case_file" in ds.attrs
        again = out / f"again-{os.path.basename(name)}"
        from wingstore.io.results import write_dataset

        write_dataset(ds.load(), again)
        xr.testing.assert_identical(xr.open_dataset(again).load(), ds)


def test_report_lists_paper_numbers(report):
    out, summary = report
    text = (out / "report.html").read_text()
    for value in ("4.39", "14.63", "24.6", "10.37", "9.22", "1.077", "1.22"):
        assert f"<td>{value}</td>" in text, value
    rows = {r["quantity"]: r for r in summary["comparison"]}
    assert rows["flutter speed, y_s/c = 0.29"]["paper"] == PAPER["flutter_speed_029"]
    assert np.isfinite(rows["flutter speed, y_s/c = 0.29"]["ours"])


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("WINGSTORE_REQUIRE_BROWSER"):
        pytest.fail("headless Chromium required (WINGSTORE_REQUIRE_BROWSER is set) but not found")
    pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")


def test_report_images_load_in_headless_chromium(report, tmp_path):
    out, summary = report
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--allow-file-access-from-files",
           "--virtual-time-budget=10000", "--dump-dom", (out / "report.html").as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout
    loaded = re.search(r'data-images-loaded="(\d+)"', dom)
    total = re.search(r'data-images-total="(\d+)"', dom)
    assert loaded and total, dom[:500]
    assert int(total.group(1)) == len(summary["figures"]) > 0
    assert loaded.group(1) == total.group(1), "every image of the report decodes"
