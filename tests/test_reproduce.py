"""``wingstore reproduce`` end to end on a tiny grid: data, figures, report.html in a headless browser."""

import os
import re
import shutil
import subprocess

import pytest
import xarray as xr

from wingstore.config import Sweep
from wingstore.io.results import missing_metadata
from wingstore import paper
from wingstore.report.plan import COLUMNS
from wingstore.reproduce import Plan, reproduce

TINY = Plan(spans_linear=4, sweep=Sweep(speed_ratios=(0.5, 0.9, 1.1, 1.3), gap_ratios=(0.0, 0.5, 1.0), duration=2.0,
                                         batch_size=500),
            history_duration=2.0, beta0_points=4, beta0_duration=2.0, vg_speeds=8, resolves_grids=False, label="tiny",
            branch_harmonics=4, branch_stability_every=10, branch_max_points=30, branch_cases=((0.68, 0.5),),
            branch_refine_levels=1,  # the re-check's levels at H + 10 and + 15: 34 of the diagrams' 74 CPU-s
            basin_grid=4, transition_cases=((0.68, 0.5),), branch_range=(0.95, 1.35), seed_step=0.2,
            seed_duration=5.0, transition_tol=0.02, beta0_tol=0.1, static_mxy=(50, 200),  # mxy = 800: 28 CPU-s
            experiment_ensemble=(("members", 2), ("duration", 20.0)))  # the report's 8 x 40 s: ~20 CPU-s


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    summary = reproduce(out, progress=False, resolution=TINY, workers=None)  # the command line's default
    return out, summary


def test_outputs_present(report):
    out, summary = report
    assert (out / "report.html").exists()
    for name in summary["data"]:
        assert (out / name).exists(), name
    pngs = sorted((out / "figures").glob("fig*.png"))
    assert (out / "figures" / "aero_rom_accuracy.png").exists()
    assert (out / "figures" / "models_static_deflection.png").exists()
    assert (out / "figures" / "branches_068.png").exists() and (out / "figures" / "basins_068.png").exists()
    # Figs. 3, 4, 5-10 (4 amplitude + 6 history), 11-16, 17, 18-21, 23-26 (22 is a photograph: a card)
    numbers = {int(re.match(r"fig(\d+)_", p.name).group(1)) for p in pngs}
    assert numbers == set(range(3, 27)) - {22}
    assert "fig22_photograph" in (out / "report.html").read_text()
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
    row = rows["flutter speed, y_s/c = 0.29"]
    assert row["paper"] == paper.FLUTTER_SPEED[0.29]
    assert abs(row["paper_method"] - 18.33) < 0.01 and abs(row["converged"] - 17.48) < 0.01
    for r in summary["comparison"]:
        assert {"quantity", "unit", "paper", "paper_method", "converged", "large_deflection", "resolved"} <= set(r)
    # Up from continuation where the plan computes it, the marched estimate beside it (None: the tiny grid does
    # not resolve it); elsewhere the tiny grids cannot resolve Up: said so, not printed
    up = rows["Up/Uf, y_s/c = 0.68, d = 0.5"]
    assert up["resolved"] is True and "continuation" in up["note"] and set(up["marched"].values()) == {None}
    assert all(isinstance(up[k], (float, str)) for k in ("paper_method", "converged", "large_deflection"))
    # a switch bisected by marching carries the round-off sensitivity of such switches, not only its bracket
    from wingstore.report.summary import MARCH_SWITCH_ROUNDOFF

    for m, col in COLUMNS.items():
        if f"{m}: bisection (march)" in up["note"]:
            assert up["uncertainty"][col] >= MARCH_SWITCH_ROUNDOFF, (m, up["uncertainty"])
    assert "bisection (march)" in up["note"]  # the tiny plan bisects this row for at least one model
    up = rows["Up/Uf, y_s/c = 0.42, d = 0.5"]
    assert up["resolved"] is False and up["paper_method"] is None and "not resolved" in up["note"]
    text = (out / "report.html").read_text()
    assert "ours: paper method" in text and "ours: converged" in text and "ours: large-deflection" in text
    import json

    models = json.loads((out / "summary.json").read_text(), parse_constant=_no_constant)["models"]
    assert models == ["paper", "converged", "large-deflection"]


def _no_constant(name):
    raise ValueError(f"non-JSON constant {name}")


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


@pytest.mark.slow
def test_quick_report_matches_the_full_one(tmp_path):
    """Every row of the quick report is within 3 % (linear rows) or 5 % (nonlinear rows) of the full run's, or is
    marked not resolved at quick resolution with the reason: the quick run uses fewer cases, never shorter
    records.  (~5 minutes on 2 cores: both runs, both models.)"""
    quick = reproduce(tmp_path / "quick", quick=True, progress=False)
    full = reproduce(tmp_path / "full", progress=False)
    rows = {r["quantity"]: r for r in full["comparison"]}
    for r in quick["comparison"]:
        f = rows[r["quantity"]]
        if not r["resolved"]:
            assert "not resolved at quick resolution" in r["note"]
            continue
        tol = 0.03 if r["kind"] == "linear" else 0.05
        for key in ("paper_method", "converged", "large_deflection"):
            a, b = r[key], f[key]
            if isinstance(a, (int, float)) and isinstance(b, (int, float)):
                assert abs(a - b) <= tol * max(abs(b), 1e-12), (r["quantity"], key, a, b)
            else:
                assert a == b, (r["quantity"], key, a, b)
